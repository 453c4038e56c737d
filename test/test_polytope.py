"""
The chart domain (Sec. IV, Henderson [36]).

A box clipped by half-spaces, kept as vertices with their face incidences (incremental
double description).

Every check compares the vertex/incidence representation with an independent description of
the same polytope: the half-spaces it stores, a brute-force vertex enumeration (every k-subset
of planes) and, in higher dimensions, the convex hull of the vertices (qhull).
"""

from __future__ import annotations

import itertools

from cable_hexapod_planner.atlas.polytope import Ledger, Polytope
import numpy as np
import pytest
from scipy.spatial import ConvexHull

DIMS = [1, 2, 3, 4, 5, 6]
TOL = 1e-9


def halfspaces(p: Polytope) -> tuple[np.ndarray, np.ndarray]:
    """All faces of p as rows of A u <= b, in the incidence column order (box faces first)."""
    k, w = p.dim, p.half_width
    box_a, box_b = [], []
    for j in range(k):
        e = np.zeros(k)
        e[j] = 1.0
        box_a += [-e, e]          # face 2j: u_j = -w, face 2j+1: u_j = +w
        box_b += [w, w]
    a = np.vstack([np.array(box_a), p.normals]) if len(p.normals) else np.array(box_a)
    b = np.concatenate([box_b, p.offsets])
    return a, b


def brute_force_vertices(p: Polytope) -> np.ndarray:
    """Every point where k of the planes meet and all half-spaces hold."""
    a, b = halfspaces(p)
    k = p.dim
    found = []
    for rows in itertools.combinations(range(len(a)), k):
        m = a[list(rows)]
        if abs(np.linalg.det(m)) < 1e-12:
            continue
        v = np.linalg.solve(m, b[list(rows)])
        if np.all(a @ v <= b + 1e-9):
            if not any(np.linalg.norm(v - f) < 1e-8 for f in found):
                found.append(v)
    return np.array(found).reshape(-1, k)


def random_clips(p: Polytope, rng: np.random.Generator, count: int) -> int:
    """
    Clip p by ``count`` random planes at distances that keep it non-empty.

    Returns the cuts kept.
    """
    kept = 0
    for _ in range(count):
        n = rng.normal(size=p.dim)
        n /= np.linalg.norm(n)
        # an offset between 0.2 w and 1.2 w: the origin always stays inside
        if p.clip(n, rng.uniform(0.2, 1.2) * p.half_width):
            kept += 1
    return kept


def same_point_sets(a: np.ndarray, b: np.ndarray, tol: float = 1e-8) -> bool:
    if a.shape != b.shape:
        return False
    used = np.zeros(len(b), bool)
    for v in a:
        d = np.linalg.norm(b - v, axis=1)
        d[used] = np.inf
        j = int(np.argmin(d))
        if d[j] > tol:
            return False
        used[j] = True
    return True


# -- the box -------------------------------------------------------------------------------------

@pytest.mark.parametrize('k', DIMS)
def test_box_has_the_2_to_the_k_corners_each_on_k_faces(k):
    w = 0.3
    p = Polytope(k, w)
    corners = np.array(list(itertools.product([-w, w], repeat=k)))
    assert same_point_sets(p.vertices, corners)
    assert p.incidence.shape == (2 ** k, 2 * k)
    assert np.all(p.incidence.sum(axis=1) == k)
    for v, row in zip(p.vertices, p.incidence):
        for j in range(k):
            assert row[2 * j] == (v[j] < 0) and row[2 * j + 1] == (v[j] > 0)
    vertex, norm = p.farthest_vertex()
    assert norm == pytest.approx(w * np.sqrt(k))
    assert np.linalg.norm(vertex) == pytest.approx(w * np.sqrt(k))
    assert p.contains(np.zeros(k)) and p.contains(np.full(k, w))
    assert not p.contains(np.full(k, w * (1 + 1e-6)))


@pytest.mark.parametrize('k', [0, 7, -1])
def test_dimension_outside_1_to_6_is_rejected(k):
    with pytest.raises(ValueError, match='between 1 and 6'):
        Polytope(k, 1.0)


# -- random clipping: the double description stays consistent ---------------------------------

@pytest.mark.parametrize('k', DIMS)
@pytest.mark.parametrize('seed', [0, 1, 2])
def test_random_clips_keep_vertices_feasible_and_simple(k, seed):
    rng = np.random.default_rng(100 * k + seed)
    p = Polytope(k, 0.3)
    kept = random_clips(p, rng, 4 + 2 * k)
    assert kept >= 1
    a, b = halfspaces(p)
    assert p.incidence.shape == (len(p.vertices), len(a))
    # every vertex satisfies every half-space ...
    assert np.all(a @ p.vertices.T <= b[:, None] + TOL)
    # ... lies on exactly k faces (simple polytope) and the incidence says which ones
    assert np.all(p.incidence.sum(axis=1) == k)
    on_face = np.abs(a @ p.vertices.T - b[:, None]) <= 1e-9
    assert np.array_equal(on_face.T, p.incidence)
    # no duplicate vertices
    gaps = np.linalg.norm(p.vertices[:, None, :] - p.vertices[None, :, :], axis=2)
    assert np.all(gaps[~np.eye(len(gaps), dtype=bool)] > 1e-9)
    # farthest_vertex is the vertex of largest norm
    vertex, norm = p.farthest_vertex()
    assert norm == pytest.approx(np.linalg.norm(p.vertices, axis=1).max())
    assert np.linalg.norm(vertex) == pytest.approx(norm)


@pytest.mark.parametrize('k', [1, 2, 3])
@pytest.mark.parametrize('seed', range(5))
def test_vertices_equal_brute_force_enumeration(k, seed):
    rng = np.random.default_rng(7 + 10 * seed + k)
    p = Polytope(k, 0.5)
    random_clips(p, rng, 3 + 3 * k)
    assert same_point_sets(p.vertices, brute_force_vertices(p))


def test_square_cut_by_a_diagonal_line_is_a_known_pentagon():
    p = Polytope(2, 1.0)
    assert p.clip(np.array([1.0, 1.0]), 1.0)          # x + y <= 1 cuts the corner (1, 1)
    expected = np.array([[-1, -1], [1, -1], [-1, 1], [1, 0], [0, 1]], float)
    assert same_point_sets(p.vertices, expected, tol=1e-8)
    assert p.contains(np.array([0.49, 0.49])) and not p.contains(np.array([0.51, 0.51]))
    vertex, norm = p.farthest_vertex()
    assert norm == pytest.approx(np.sqrt(2.0)) and np.allclose(vertex, [-1, -1])


@pytest.mark.parametrize('k', DIMS)
def test_contains_agrees_with_halfspaces_and_with_the_hull_of_the_vertices(k):
    rng = np.random.default_rng(42 + k)
    p = Polytope(k, 0.3)
    random_clips(p, rng, 3 + 2 * k)
    a, b = halfspaces(p)
    pts = rng.uniform(-0.35, 0.35, size=(400, k))
    slack = (a @ pts.T - b[:, None]).max(axis=0)
    pts = pts[np.abs(slack) > 1e-6]                      # stay clear of the boundary
    inside = np.array([p.contains(u) for u in pts])
    assert np.array_equal(inside, slack[np.abs(slack) > 1e-6] <= 0.0)
    assert inside.any() and (~inside).any()
    if k == 1:
        lo, hi = p.vertices.min(), p.vertices.max()
        assert np.array_equal(inside, (pts[:, 0] >= lo) & (pts[:, 0] <= hi))
    else:
        hull = ConvexHull(p.vertices)
        in_hull = np.all(hull.equations[:, :-1] @ pts.T + hull.equations[:, -1:] <= 1e-9, axis=0)
        assert np.array_equal(inside, in_hull)
        # the hull of the vertices has the polytope's volume: no vertex is missing
        assert len(hull.vertices) == len(p.vertices)


@pytest.mark.parametrize('k', DIMS)
def test_a_plane_that_removes_nothing_returns_false_and_changes_nothing(k):
    p = Polytope(k, 0.3)
    rng = np.random.default_rng(k)
    random_clips(p, rng, 2 * k)
    before_v, before_i, before_n = p.vertices.copy(), p.incidence.copy(), p.normals.copy()
    n = rng.normal(size=k)
    n /= np.linalg.norm(n)
    far = float((p.vertices @ n).max()) + 0.01
    assert p.clip(n, far) is False
    assert p.clip(3.0 * n, 3.0 * far) is False       # unnormalised normal, same plane
    assert p.clip(np.zeros(k), -1.0) is False        # degenerate normal
    assert np.array_equal(p.vertices, before_v)
    assert np.array_equal(p.incidence, before_i)
    assert np.array_equal(p.normals, before_n)


def test_unnormalised_normals_cut_the_same_plane():
    p, q = Polytope(3, 1.0), Polytope(3, 1.0)
    n = np.array([1.0, 2.0, -0.5])
    p.clip(n, 0.7)
    q.clip(5.0 * n, 3.5)
    assert same_point_sets(p.vertices, q.vertices, tol=1e-7)


def test_a_plane_that_removes_everything_empties_the_polytope():
    p = Polytope(2, 1.0)
    assert p.clip(np.array([1.0, 0.0]), -2.0)
    assert len(p.vertices) == 0
    assert p.farthest_vertex()[1] == 0.0
    assert np.array_equal(p.farthest_vertex()[0], np.zeros(2))
    assert not p.contains(np.zeros(2))
    assert not p.contains(np.array([-1.0, 0.0]))


@pytest.mark.parametrize('k', [2, 3, 4])
def test_many_henderson_cuts_around_the_ball_close_the_domain(k):
    """
    The chart-domain use: cuts halfway to points at distance r around the origin.

    As a neighbour at distance r clips the domain by the bisector plane of the two balls.
    Enough of them bring every vertex inside a ball a little larger than r/2 / cos(spacing).
    """
    r = 1.0
    rng = np.random.default_rng(k)
    p = Polytope(k, r)
    dirs = rng.normal(size=(60 * k, k))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    for d in dirs:
        p.clip(d, 0.5 * r)                      # bisector with a chart centred at r d
    assert np.all(p.incidence.sum(axis=1) == k)
    a, b = halfspaces(p)
    assert np.all(a @ p.vertices.T <= b[:, None] + TOL)
    # inner ball radius r/2: every vertex is at least that far, and the domain stays inside r
    norms = np.linalg.norm(p.vertices, axis=1)
    assert norms.min() >= 0.5 * r - 1e-6
    assert p.farthest_vertex()[1] < r


def test_many_compiled_clips_in_six_dimensions_keep_every_vertex_on_its_k_faces():
    """
    Keep every vertex on exactly its k faces through many random cuts of a six-dimensional box.

    Rows and edge table grow, dead rows are compacted: every vertex satisfies every constraint,
    and exactly the k faces recorded for it are tight there.
    """
    rng = np.random.default_rng(11)
    k, r = 6, 0.25
    p = Polytope(k, r)
    compactions = []
    compact = p._compact
    p._compact = lambda: compactions.append(p._n) or compact()
    for _ in range(120):
        n = rng.normal(size=k)
        p.clip(n / np.linalg.norm(n), rng.uniform(0.08, 0.22))
    assert len(compactions) >= 3
    v = p.vertices
    assert len(v) > 500
    # the edge table, renumbered at each compaction: each edge of a vertex (its faces but one)
    # holds it and one other live vertex on those k - 1 faces
    edges, live = p._edges, np.flatnonzero(p._alive[:p._n])
    for row in live[::25]:
        faces = p._faces[row]
        for i in range(k):
            key = 0
            for face in np.delete(faces, i):
                key = key * 4096 + int(face)
            holders = set(edges.slots[np.flatnonzero(edges.keys == key)[0]]) - {-1}
            assert row in holders and len(holders) == 2
            other = (holders - {row}).pop()
            assert p._alive[other] and set(np.delete(faces, i)) <= set(p._faces[other])
    a = np.vstack([np.eye(k), -np.eye(k), p.normals])
    b = np.concatenate([np.full(2 * k, p.half_width), p.offsets])
    slack = b[None, :] - v @ a.T
    assert slack.min() > -1e-9
    tight = np.abs(slack) < 1e-7
    assert np.all(tight.sum(axis=1) == k)
    # the faces recorded for each vertex are the tight ones
    box = np.concatenate([2 * np.arange(k) + 1, 2 * np.arange(k)])  # +w rows, then -w rows
    order = np.concatenate([box, 2 * k + np.arange(p.n_cuts)])
    assert np.array_equal(p.incidence[:, order], tight)


def test_a_ledger_holds_the_bytes_of_its_polytopes_through_growth_and_compaction():
    """Every clip, growth of the rows or the edge table and compaction is accounted for."""
    rng = np.random.default_rng(12)
    ledger = Ledger()
    polytopes = [Polytope(6, 0.25, ledger), Polytope(2, 0.25, ledger)]
    start = ledger.nbytes
    assert start == sum(p.nbytes for p in polytopes) > 0
    seen = set()
    for _ in range(120):
        for p in polytopes:
            n = rng.normal(size=p.dim)
            p.clip(n / np.linalg.norm(n), rng.uniform(0.08, 0.22))
            assert ledger.nbytes == sum(q.nbytes for q in polytopes)
            seen.add(len(p._coords))
    assert len(seen) > 4 and ledger.nbytes > 10 * start     # rows grew and were compacted
    state = polytopes[0].state()
    again = Polytope.from_state(6, 0.25, *state.values(), ledger=ledger)
    assert ledger.nbytes == sum(q.nbytes for q in polytopes) + again.nbytes
