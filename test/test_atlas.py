"""
Henderson's atlas (Sec. IV) on analytic manifolds with known answers.

* Coverage without holes: a breadth-first search for a goal that is not on M charts the whole
  connected component and must say so (NO_PATH, component exhausted); then every sampled point
  of M lies over the ball of some chart (|phi| <= r, within epsilon of its tangent plane) and in
  that chart's polytope up to a small tolerance, every chart is closed, the neighbour graph is
  symmetric, connected and complete, and the chart count is of the order of area / (pi r^2).
* The chart maps: psi(phi(x)) = x, exact maps on a plane, projection failures reported.
* Expansion: step shrinking for each of its reasons, border charts, search-box bounds, growth
  toward a direction, manifold dimensions 1 to 6.
* The spatial index: ``nearby`` equals a brute-force scan, also across periodic wraps.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import zlib

from analytic_manifolds import (AngleCircle, atlas_parameters, Circle, Hyperboloid, ParallelPlanes,
                                Plane, random_sphere_points, Sphere, Torus, WavyTorus)
from cable_hexapod_planner.atlas.atlas import Atlas, AtlasParameters
from cable_hexapod_planner.atlas.chart import covered_by
from cable_hexapod_planner.atlas.neighbour_kernels import near, same_sheet, tangent_cosine
from cable_hexapod_planner.manifold.manifold import wrap_angles
from cable_hexapod_planner.planning.costs import EuclideanCost
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.search import (best_first_search, SearchLimits, SearchStatus,
                                                   Strategy)
import numpy as np
import pytest

#: largest amount [fraction of r] by which a covered point may lie outside every covering
#: chart's polytope: the bisector planes of two charts live in two different tangent spaces,
#: so they meet only up to curvature terms (about 2 % of r measured for the unit sphere, r = 0.3)
POLYTOPE_LEAK = 0.03
#: the hyperboloid's sheet, more curved than the unit sphere at r = 0.3, leaks more: up to 3.5 % of
#: r over 40 random samplings of 1500 points (so a fixed seed must not decide the bound)
LEAKS = {'hyperboloid_sheet': 0.045}


# -- helpers -------------------------------------------------------------------------------------

@dataclass
class Exhaustion:
    atlas: Atlas
    status: SearchStatus
    message: str


def exhaust(manifold, start, **params) -> Exhaustion:
    """Breadth-first search for a goal off M: charts the whole component of ``start``."""
    atlas = Atlas(manifold, atlas_parameters(**params))
    chart = atlas.add_chart(np.asarray(start, float))
    goal = np.full(manifold.ambient_dim, 7.0)          # on none of the fixtures
    assert np.max(np.abs(manifold.F(goal))) > 1.0
    out = best_first_search(atlas, chart, goal, EuclideanCost(lambda x: x, manifold.difference),
                            Strategy.BFS, SearchLimits(max_charts=5000))
    return Exhaustion(atlas, out.status, out.message)


def _angle_circle_samples(n, rng):
    th = rng.uniform(-np.pi, np.pi, n)
    return np.c_[th, np.cos(th)]


def _torus_samples(torus, n, rng):
    ab = rng.uniform(-np.pi, np.pi, (n, 2))
    return np.array([torus.point(a, b) for a, b in ab])


def _wavy_samples(wavy, n, rng):
    ab = rng.uniform(-np.pi, np.pi, (n, 2))
    return np.array([wavy.point(a, b) for a, b in ab])


def _hyperboloid_samples(h, n, rng):
    pts = []
    while len(pts) < n:
        x, y = rng.uniform(-1.2, 1.2, 2)
        p = Hyperboloid.point(x, y, 1)
        if h.in_bounds(p):
            pts.append(p)
    return np.array(pts)


def _plane_samples(n, rng):
    return np.c_[rng.uniform(-1.0, 1.0, (n, 2)), np.zeros(n)]


# Cases: name -> (factory of (manifold, start, params), sampler(manifold, n, rng), order of the
# chart count: (lower bound, upper bound) or None)
def _sphere2(r):
    def make():
        return Sphere(2), [0.0, 0.0, 1.0], {'radius': r, 'epsilon': r}
    return make


def _cap_count(r):
    """
    Charts needed at least to cover the unit 2-sphere.

    That is 4 pi / area of the cap over a disk of r.
    """
    return 4.0 * np.pi / (2.0 * np.pi * (1.0 - np.sqrt(1.0 - r * r)))


def _s3_count(r):
    """Charts needed at least to cover S^3 (volume 2 pi^2) with caps of angular radius asin r."""
    a = np.arcsin(r)
    return np.pi / (a - np.sin(a) * np.cos(a))


ANGLE_CIRCLE_LENGTH = float(np.trapezoid(
    np.sqrt(1 + np.sin(np.linspace(-np.pi, np.pi, 20001)) ** 2),
    np.linspace(-np.pi, np.pi, 20001)))

CASES = {
    'sphere_r0.3': (_sphere2(0.3), lambda m, n, rng: random_sphere_points(2, n, rng),
                    (_cap_count(0.3), 4.0 * 4 * np.pi / (np.pi * 0.09))),
    'sphere_r0.15': (_sphere2(0.15), lambda m, n, rng: random_sphere_points(2, n, rng),
                     (_cap_count(0.15), 4.0 * 4 * np.pi / (np.pi * 0.0225))),
    'torus': (lambda: (Torus(1.0, 0.5), Torus(1.0, 0.5).point(0.0, 0.0),
                       {'radius': 0.2, 'epsilon': 0.2}),
              _torus_samples,
              (4 * np.pi ** 2 * 0.5 / (2 * np.pi * 0.04),
               5 * 4 * np.pi ** 2 * 0.5 / (np.pi * 0.04))),
    's3': (lambda: (Sphere(3), [0.0, 0.0, 0.0, 1.0], {'radius': 0.3, 'epsilon': 0.3}),
           lambda m, n, rng: random_sphere_points(3, n, rng),
           (_s3_count(0.3), 8.0 * _s3_count(0.3))),
    'angle_circle': (lambda: (AngleCircle(), [0.0, 1.0], {'radius': 0.3, 'epsilon': 0.3}),
                     lambda m, n, rng: _angle_circle_samples(n, rng),
                     (ANGLE_CIRCLE_LENGTH / (2 * np.arcsin(0.3)), 3 * ANGLE_CIRCLE_LENGTH / 0.3)),
    'circle': (lambda: (Circle(), [1.0, 0.0], {'radius': 0.3, 'epsilon': 0.3}),
               lambda m, n, rng: random_sphere_points(1, n, rng),
               (np.pi / np.arcsin(0.3), 3 * 2 * np.pi / 0.3)),
    'wavy_torus': (lambda: (WavyTorus(), WavyTorus().point(3.0, -3.0),
                            {'radius': 0.3, 'epsilon': 0.3}),
                   _wavy_samples,
                   (4 * np.pi ** 2 / (2 * np.pi * 0.09), 4 * 4 * np.pi ** 2 / (np.pi * 0.09))),
    'hyperboloid_sheet': (lambda: (Hyperboloid(), Hyperboloid.point(0.0, 0.0, 1),
                                   {'radius': 0.3, 'epsilon': 0.3}),
                          _hyperboloid_samples, None),
    'bounded_plane': (lambda: (Plane(half_width=1.0), [0.0, 0.0, 0.0],
                               {'radius': 0.3, 'epsilon': 0.3}),
                      lambda m, n, rng: _plane_samples(n, rng),
                      (4.0 / (np.pi * 0.09), 4 * 4.0 / (np.pi * 0.09))),
}


@functools.lru_cache(maxsize=None)
def exhausted(name: str) -> Exhaustion:
    manifold, start, params = CASES[name][0]()
    return exhaust(manifold, start, **params)


def chart_arrays(atlas):
    centers = np.array([c.center for c in atlas.charts])
    bases = np.array([c.basis for c in atlas.charts])
    return centers, bases


def polytope_excess(chart, u):
    """How far u lies outside the chart's polytope (<= 0 inside)."""
    d = chart.domain
    return float(max(np.max(np.abs(u)) - d.half_width,
                     np.max(d.normals @ u - d.offsets, initial=-np.inf)))


def coverage(atlas, points):
    """
    For every point: is it covered, and how far outside the polytopes.

    Returns (covered by some chart's ball, smallest polytope excess / r among those).
    """
    m, p = atlas.manifold, atlas.params
    centers, bases = chart_arrays(atlas)
    covered, excess = [], []
    for x in points:
        diff = m.difference(x[None, :], centers)
        u = np.einsum('cij,ci->cj', bases, diff)
        normal = diff - np.einsum('cij,cj->ci', bases, u)
        ok = ((np.linalg.norm(u, axis=1) <= p.radius)
              & (np.linalg.norm(normal, axis=1) <= p.epsilon))
        ids = np.flatnonzero(ok)
        covered.append(ids.size > 0)
        best = min((polytope_excess(atlas.charts[i], u[i]) for i in ids), default=np.inf)
        excess.append(best / p.radius)
        if ids.size:
            assert atlas.charts[ids[0]].covers(m, x, p.epsilon)
    return np.array(covered), np.array(excess)


def closed(chart) -> bool:
    """Geometrically closed: no domain vertex left outside the ball."""
    v = chart.domain.vertices
    return len(v) == 0 or float(np.linalg.norm(v, axis=1).max()) <= chart.radius * (1.0 + 1e-9)


def compatible(atlas, a, b) -> bool:
    m, eps = atlas.manifold, atlas.params.epsilon
    return (tangent_cosine(a.basis, b.basis) >= np.cos(atlas.params.max_tangent_angle)
            and a.distance_to_tangent(m, b.center) <= eps
            and b.distance_to_tangent(m, a.center) <= eps)


# -- coverage of full atlases ---------------------------------------------------------------------

@pytest.mark.parametrize('name', list(CASES))
def test_breadth_first_exhaustion_reports_the_component_exhausted(name):
    ex = exhausted(name)
    assert ex.status is SearchStatus.NO_PATH
    assert 'exhausted' in ex.message
    assert len(ex.atlas) > 1


@pytest.mark.parametrize('name', list(CASES))
def test_full_atlas_covers_the_manifold_without_holes(name):
    ex = exhausted(name)
    manifold = ex.atlas.manifold
    points = CASES[name][1](manifold, 1500, np.random.default_rng(zlib.crc32(name.encode())))
    assert np.max(np.abs([manifold.F(x) for x in points])) < 1e-9
    covered, excess = coverage(ex.atlas, points)
    assert covered.all(), f"{(~covered).sum()} of {len(points)} samples over no chart's ball"
    leak = LEAKS.get(name, POLYTOPE_LEAK)
    assert excess.max() <= leak, f'worst polytope excess {excess.max():.4f} r'


@pytest.mark.parametrize('name', list(CASES))
def test_every_chart_of_a_full_atlas_is_closed(name):
    atlas = exhausted(name).atlas
    assert all(c.expanded for c in atlas.charts)
    still_open = [c.index for c in atlas.charts if not closed(c)]
    assert not still_open, ('charts marked expanded with vertices outside the ball: '
                            f'{still_open[:10]}')


@pytest.mark.parametrize('name', list(CASES))
def test_neighbour_graph_is_symmetric_connected_and_complete(name):
    atlas = exhausted(name).atlas
    m, r = atlas.manifold, atlas.params.radius
    for c in atlas.charts:
        assert c.index not in c.neighbours
        for j in c.neighbours:
            assert c.index in atlas.charts[j].neighbours
            # neighbours are charts whose balls meet
            assert np.linalg.norm(m.difference(atlas.charts[j].center, c.center)) < 2 * r
    seen, todo = {0}, [0]
    while todo:
        for j in atlas.charts[todo.pop()].neighbours:
            if j not in seen:
                seen.add(j)
                todo.append(j)
    assert len(seen) == len(atlas)
    # complete: every compatible pair with overlapping balls is linked (the spatial index
    # missed none, also across periodic wraps)
    centers, _ = chart_arrays(atlas)
    for c in atlas.charts:
        gaps = np.linalg.norm(m.difference(centers, c.center), axis=1)
        for j in np.flatnonzero(gaps < 2 * r * (1 - 1e-9)):
            if j != c.index and compatible(atlas, c, atlas.charts[j]):
                assert j in c.neighbours, f'charts {c.index} and {j} overlap but are not linked'


@pytest.mark.parametrize('name', [n for n, case in CASES.items() if case[2] is not None])
def test_chart_count_is_of_the_order_of_the_area(name):
    lower, upper = CASES[name][2]
    n = len(exhausted(name).atlas)
    assert lower <= n <= upper, (lower, n, upper)


def test_full_atlas_centres_lie_on_the_manifold_in_the_search_box():
    for name in CASES:
        atlas = exhausted(name).atlas
        m = atlas.manifold
        for c in atlas.charts:
            assert np.max(np.abs(m.F(c.center))) < 1e-8
            assert m.in_bounds(c.center)
            assert np.allclose(c.basis.T @ c.basis, np.eye(m.dim), atol=1e-12)
            assert np.max(np.abs(m.jacobian(c.center) @ c.basis)) < 1e-9


def test_bounded_sheet_stays_on_its_sheet_and_has_border_charts():
    atlas = exhausted('hyperboloid_sheet').atlas
    centers, _ = chart_arrays(atlas)
    assert centers[:, 2].min() >= 1.0 - 1e-12          # never reached the other sheet
    assert any(c.border for c in atlas.charts)          # the search box cut the sheet
    inner = [c for c in atlas.charts if np.hypot(*c.center[:2]) < 0.4]
    assert inner and not any(c.border for c in inner)


# -- chart maps ----------------------------------------------------------------------------------

def _near_points(manifold, center, r, rng, count=20):
    """Points of M near ``center``: psi of random tangent coordinates inside the ball."""
    atlas = Atlas(manifold, atlas_parameters(radius=r, epsilon=r))
    chart = atlas.add_chart(center)
    out = []
    for _ in range(count):
        u = rng.normal(size=manifold.dim)
        u *= 0.9 * r * rng.uniform() / np.linalg.norm(u)
        proj = chart.psi(manifold, u, 1e-12, 50)
        assert proj.converged
        out.append((u, proj.x))
    return atlas, chart, out


MAP_CASES = [
    ('sphere1', Circle(), [0.6, 0.8]),
    ('sphere2', Sphere(2), [0.0, 0.6, 0.8]),
    ('sphere4', Sphere(4), [0.2, 0.4, 0.4, 0.2, np.sqrt(1 - 0.4)]),
    ('sphere6', Sphere(6), np.full(7, 1 / np.sqrt(7))),
    ('torus', Torus(), Torus().point(0.5, 2.0)),
    ('angle_circle_wrap', AngleCircle(), [np.pi - 0.05, np.cos(np.pi - 0.05)]),
    ('wavy_torus_wrap', WavyTorus(), WavyTorus().point(-np.pi + 0.05, np.pi - 0.05)),
]


@pytest.mark.parametrize('name,manifold,center', MAP_CASES, ids=[c[0] for c in MAP_CASES])
def test_psi_and_phi_are_inverse_near_the_centre(name, manifold, center):
    rng = np.random.default_rng(3)
    _, chart, samples = _near_points(manifold, np.asarray(center, float), 0.3, rng)
    for u, x in samples:
        assert np.max(np.abs(manifold.F(x))) < 1e-10
        assert np.allclose(chart.phi(manifold, x), u, atol=1e-10)
        # psi(phi(x)) == x, for x given in any periodic representative
        y = manifold.normalize(x)
        back = chart.psi(manifold, chart.phi(manifold, y), 1e-12, 50)
        assert back.converged
        assert np.max(np.abs(manifold.difference(back.x, y))) < 1e-10
        assert chart.psi_inverse(manifold, y) == pytest.approx(u, abs=1e-10)
    # the centre maps to 0 and back
    assert np.allclose(chart.phi(manifold, chart.center), 0.0)
    proj = chart.psi(manifold, np.zeros(manifold.dim), 1e-12, 50)
    assert proj.converged and proj.iterations == 0


def test_periodic_points_across_the_wrap_have_small_tangent_coordinates():
    m = AngleCircle()
    atlas = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.3))
    chart = atlas.add_chart(np.array([np.pi - 0.05, np.cos(np.pi - 0.05)]))
    other = np.array([-np.pi + 0.05, np.cos(-np.pi + 0.05)])       # 0.1 rad away across +-pi
    assert np.allclose(m.difference(other, chart.center), [0.1, 0.0], atol=1e-12)
    assert abs(chart.phi(m, other)[0]) == pytest.approx(0.1, abs=1e-3)
    assert chart.covers(m, other, 0.3)
    assert atlas.chart_covering(other) is chart


@pytest.mark.parametrize('shape', [(31,), (40, 31), (3, 4, 31)])
def test_wrapped_differences_are_the_floor_modulo_of_their_periodic_coordinates(shape):
    """wrap_angles and difference (one compiled call) against numpy, row and column major."""
    rng = np.random.default_rng(len(shape))
    periodic = np.zeros(31, dtype=bool)
    periodic[[2, 3, 30]] = True
    x, y = rng.uniform(-20.0, 20.0, shape), rng.uniform(-20.0, 20.0, 31)
    expected = x - y
    expected[..., periodic] = np.remainder(expected[..., periodic] + np.pi, 2 * np.pi) - np.pi
    m = AngleCircle()
    m.periodic = periodic
    for rows in (x, np.asfortranarray(x)):
        np.testing.assert_array_equal(m.difference(rows, y), expected)
        np.testing.assert_array_equal(wrap_angles(rows - y, periodic), expected)
    assert np.all((expected[..., periodic] >= -np.pi) & (expected[..., periodic] < np.pi))
    np.testing.assert_array_equal(expected[..., ~periodic], (x - y)[..., ~periodic])
    with pytest.raises(ValueError, match='periodic flags'):
        wrap_angles(x[..., :30], periodic)


def test_plane_chart_maps_are_exact():
    m = Plane(normal=(1.0, -2.0, 0.5), offset=0.7)
    c = m.normal * m.offset
    atlas = Atlas(m, atlas_parameters(radius=0.4, epsilon=0.01))
    chart = atlas.add_chart(c)
    rng = np.random.default_rng(0)
    for _ in range(10):
        u = rng.uniform(-0.4, 0.4, 2)
        proj = chart.psi(m, u, 1e-13, 5)
        assert proj.converged and proj.iterations <= 1
        assert np.allclose(proj.x, c + chart.basis @ u, atol=1e-14)
        assert np.allclose(chart.phi(m, proj.x), u, atol=1e-14)
        assert chart.distance_to_tangent(m, proj.x) < 1e-14
        assert chart.covers(m, proj.x, 1e-12) == (np.linalg.norm(u) <= 0.4)
        # a point off the plane: its distance to the tangent plane is its distance to M
        off = proj.x + 0.3 * m.normal
        assert chart.distance_to_tangent(m, off) == pytest.approx(0.3)
        assert not chart.covers(m, off, 0.01)


@pytest.mark.parametrize('u', [[3.0, 0.0], [0.0, -2.5], [1.5, 1.5]])
def test_projection_beyond_the_sphere_reports_non_convergence(u):
    m = Sphere(2)
    center = np.array([0.0, 0.0, 1.0])
    basis = m.tangent_basis(center)
    u = np.array(u)
    proj = m.project(center, basis, u, tol=1e-10, max_iter=30)
    assert proj.converged is False
    assert proj.residual > 1e-10 or not np.isfinite(proj.residual)
    # through the chart (with its step guard) as well
    atlas = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.3))
    chart = atlas.add_chart(center)
    assert chart.psi(m, u, 1e-10, 30).converged is False


def test_projection_that_converges_satisfies_both_equations():
    m = Torus()
    center = m.point(1.0, 0.5)
    basis = m.tangent_basis(center)
    u = np.array([0.2, -0.1])
    proj = m.project(center, basis, u, tol=1e-12, max_iter=30)
    assert proj.converged and 0 < proj.iterations < 30 and proj.residual < 1e-12
    assert abs(m.F(proj.x)[0]) < 1e-12
    assert np.allclose(basis.T @ (proj.x - center), u, atol=1e-12)


def test_tangent_basis_is_an_orthonormal_kernel_basis():
    rng = np.random.default_rng(5)
    for k in range(1, 7):
        m = Sphere(k)
        x = random_sphere_points(k, 1, rng)[0]
        b = m.tangent_basis(x)
        assert b.shape == (k + 1, k)
        assert np.allclose(b.T @ b, np.eye(k), atol=1e-12)
        assert np.allclose(m.jacobian(x) @ b, 0.0, atol=1e-12)


def test_tangent_cosine_is_the_cosine_of_the_largest_principal_angle():
    e = np.eye(3)
    assert tangent_cosine(e[:, :2], e[:, :2]) == pytest.approx(1.0)
    assert tangent_cosine(e[:, :2], e[:, [1, 0]]) == pytest.approx(1.0)
    assert tangent_cosine(e[:, :2], e[:, 1:]) == pytest.approx(0.0, abs=1e-12)
    a = 0.4
    tilted = np.array([[np.cos(a), 0.0], [0.0, 1.0], [np.sin(a), 0.0]])
    assert tangent_cosine(e[:, :2], tilted) == pytest.approx(np.cos(a))


@pytest.mark.parametrize('k', [1, 2, 3, 6])
def test_same_sheet_is_henderson_s_neighbour_test_in_numpy(k):
    """Random charts of R^(k + 4), some wrapped: the SVD cosine and the tangent offsets."""
    rng = np.random.default_rng(40 + k)
    n = k + 4
    periodic = np.zeros(n, dtype=bool)
    periodic[[0, n - 1]] = True
    center = rng.uniform(-3.0, 3.0, n)
    basis = np.linalg.qr(rng.normal(size=(n, k)))[0]
    bases = np.array([np.linalg.qr(basis + s * rng.normal(size=(n, k)))[0]
                      for s in rng.uniform(0.0, 0.6, 60)])
    centers = center + 0.12 * rng.normal(size=(60, n)) + 0.4 * np.einsum(
        'enk,ek->en', bases, rng.normal(size=(60, k)))
    centers[:, 0] += 2 * np.pi * rng.integers(-1, 2, 60)     # the same point, another turn
    eps, cos_max = 0.35, np.cos(0.5)
    ok, mine, theirs = same_sheet(center, basis, centers, bases, periodic, eps, cos_max)
    to_others = wrap_angles(centers - center, periodic)
    to_mine = wrap_angles(center - centers, periodic)
    want_mine = to_others @ basis
    want_theirs = np.einsum('en,enk->ek', to_mine, bases)
    cosines = np.linalg.svd(basis.T @ bases, compute_uv=False).min(axis=-1)
    want = ((cosines >= cos_max)
            & (np.linalg.norm(to_others - want_mine @ basis.T, axis=1) <= eps)
            & (np.linalg.norm(to_mine - np.einsum('ek,enk->en', want_theirs, bases), axis=1)
               <= eps))
    np.testing.assert_allclose(mine, want_mine, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(theirs, want_theirs, rtol=0.0, atol=1e-12)
    np.testing.assert_array_equal(ok, want)
    assert 0 < ok.sum() < len(ok)      # both verdicts occur
    assert [tangent_cosine(basis, b) for b in bases] == pytest.approx(cosines, abs=1e-12)


def test_difference_wraps_periodic_coordinates_only():
    m = WavyTorus()
    d = m.difference(np.array([np.pi - 0.1, -np.pi + 0.1, 5.0]),
                     np.array([-np.pi + 0.1, np.pi - 0.1, -5.0]))
    assert np.allclose(d, [-0.2, 0.2, 10.0])
    assert np.allclose(m.normalize(np.array([3 * np.pi, -3 * np.pi - 0.5, 9.0])),
                       [-np.pi, np.pi - 0.5, 9.0])


# -- parameters ----------------------------------------------------------------------------------

@pytest.mark.parametrize('name,value', [
    ('radius', 0.0), ('radius', -0.1), ('radius', 11.0), ('radius', float('nan')),
    ('epsilon', 0.0), ('epsilon', 20.0),
    ('max_tangent_angle', 0.0), ('max_tangent_angle', np.pi / 2), ('max_tangent_angle', 2.0),
    ('newton_tolerance', 0.0), ('newton_tolerance', 1e-2),
    ('newton_max_iterations', 0), ('newton_max_iterations', 5000),
    ('step_halvings', -1), ('step_halvings', 21),
    ('max_attempts_per_chart', 0),
])
def test_atlas_parameters_reject_out_of_range_values_naming_them(name, value):
    with pytest.raises(ValueError, match=name):
        AtlasParameters(**{name: value})


def test_atlas_parameters_defaults_are_the_planner_settings():
    """One truth: the atlas's defaults are the rows planner.chart_radius, ... of settings.py."""
    p, planner = AtlasParameters(), PlannerSettings()
    assert (p.radius, p.epsilon, p.max_tangent_angle, p.newton_tolerance,
            p.newton_max_iterations) == (planner.chart_radius, planner.epsilon,
                                         planner.max_tangent_angle, planner.newton_tolerance,
                                         planner.newton_max_iterations)
    assert planner.atlas_parameters() == p
    AtlasParameters(radius=1e-6, epsilon=10.0, max_tangent_angle=1.5, newton_tolerance=1e-3,
                    newton_max_iterations=1, step_halvings=0, max_attempts_per_chart=1)


# -- expansion -----------------------------------------------------------------------------------

def test_adding_a_neighbour_clips_both_domains_at_the_bisector():
    m = Sphere(2)
    atlas = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.3))
    a = atlas.add_chart(np.array([0.0, 0.0, 1.0]))
    xb = np.array([np.sin(0.25), 0.0, np.cos(0.25)])
    b = atlas.add_chart(xb)
    assert b.index in a.neighbours and a.index in b.neighbours
    for p, q in ((a, b), (b, a)):
        t = p.phi(m, q.center)
        assert p.domain.contains(0.49 * t) and not p.domain.contains(0.51 * t)
    far = atlas.add_chart(np.array([0.0, 0.0, -1.0]))
    assert not far.neighbours and len(far.domain.normals) == 0


def test_parallel_sheets_within_two_radii_are_not_linked():
    m = ParallelPlanes(gap=0.2)
    atlas = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.1))
    top = atlas.add_chart(np.array([0.0, 0.0, 0.1]))
    bottom = atlas.add_chart(np.array([0.05, 0.0, -0.1]))
    assert not top.neighbours and not bottom.neighbours
    out = best_first_search(atlas, top, bottom.center, EuclideanCost(lambda x: x), Strategy.BFS,
                            SearchLimits(max_charts=2000))
    assert out.status is SearchStatus.NO_PATH
    assert all(c.center[2] > 0 for c in atlas.charts if c is not bottom)


def test_step_shrinks_when_the_tangent_space_turns_too_far():
    m = Sphere(2)
    # a step of 0.6 turns the tangent space by asin(0.6) = 0.64 rad > 0.5: halved to 0.3
    atlas = Atlas(m, atlas_parameters(radius=0.6, epsilon=1.0, max_tangent_angle=0.5))
    chart = atlas.add_chart(np.array([0.0, 0.0, 1.0]))
    new = atlas.expand_once(chart)
    assert np.linalg.norm(chart.phi(m, new.center)) == pytest.approx(0.3)
    assert tangent_cosine(chart.basis, new.basis) >= np.cos(0.5)


def test_step_shrinks_when_the_new_centre_is_too_far_from_the_tangent_plane():
    m = Sphere(2)
    # at |u| = 0.6 the sphere is 0.2 below the tangent plane, at 0.3 only 0.046 < epsilon = 0.05
    atlas = Atlas(m, atlas_parameters(radius=0.6, epsilon=0.05, max_tangent_angle=1.5))
    chart = atlas.add_chart(np.array([0.0, 0.0, 1.0]))
    new = atlas.expand_once(chart)
    assert np.linalg.norm(chart.phi(m, new.center)) == pytest.approx(0.3)
    assert chart.distance_to_tangent(m, new.center) <= 0.05


def test_step_shrinks_when_the_projection_fails():
    m = Sphere(2)
    # |u| = 1.5 has no point of the unit sphere over it: the projection fails, 0.75 works
    atlas = Atlas(m, atlas_parameters(radius=1.5, epsilon=1.5, max_tangent_angle=1.5))
    chart = atlas.add_chart(np.array([0.0, 0.0, 1.0]))
    new = atlas.expand_once(chart)
    assert atlas.failed_projections >= 1
    assert np.linalg.norm(chart.phi(m, new.center)) == pytest.approx(0.75)


def test_charts_at_the_search_box_stay_inside_it_and_are_border():
    m = Plane(half_width=1.0)
    basis = np.eye(3)[:, :2]
    for start in ([0.9, 0.9, 0.0], [1.0, 1.0, 0.0], [1.0, -0.2, 0.0]):
        atlas = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.3))
        chart = atlas.add_chart(np.array(start), basis=basis)
        created = atlas.expand(chart)
        assert chart.border and chart.expanded and closed(chart)
        assert created
        for c in created:
            assert m.in_bounds(c.center)


def test_a_direction_that_fails_at_every_step_is_cut_off_and_the_chart_is_border():
    """
    A search box the expansion cannot enter.

    The box is z >= 0.99999 around the north pole, invisible to the linearised box at the
    pole: every step down to r / 2^step_halvings leaves the box, so every direction is given
    up, the chart closes as a border chart and the component is the single chart.
    """
    m = Sphere(2)
    m.lower = np.array([-np.inf, -np.inf, 0.99999])
    atlas = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.3, step_halvings=4))
    chart = atlas.add_chart(np.array([0.0, 0.0, 1.0]))
    first = atlas.expand_once(chart)
    assert first is None and chart.border
    assert atlas.failed_projections == 5                  # steps r, r/2, ..., r/16
    created = atlas.expand(chart)
    assert created == [] and chart.expanded and closed(chart)
    assert len(atlas) == 1
    out = best_first_search(atlas, chart, np.array([1.0, 0.0, 0.0]), EuclideanCost(lambda x: x),
                            Strategy.ASTAR, SearchLimits())
    assert out.status is SearchStatus.NO_PATH and 'exhausted' in out.message


def test_expand_once_grows_toward_the_given_direction():
    m = Plane()
    atlas = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.3))
    chart = atlas.add_chart(np.zeros(3), basis=np.eye(3)[:, :2])
    # after a few expansions the domain has many vertices; each step goes to the best aligned one
    for toward in ([1.0, 0.2], [-0.3, 1.0], [-1.0, -1.0], [0.7, -0.2]):
        toward = np.array(toward)
        verts = chart.domain.vertices
        norms = np.linalg.norm(verts, axis=1)
        outside = norms > 0.3 * (1 + 1e-9)
        score = np.where(outside, verts @ toward / (norms * np.linalg.norm(toward)), -np.inf)
        best = verts[int(np.argmax(score))]
        new = atlas.expand_once(chart, toward=toward)
        step = chart.phi(m, new.center)
        assert np.linalg.norm(step) == pytest.approx(0.3)          # flat: no shrinking
        assert np.allclose(step / 0.3, best / np.linalg.norm(best))
        assert step @ toward > 0


@pytest.mark.parametrize('k', [1, 2, 3, 4, 5, 6])
def test_one_chart_of_a_k_sphere_expands_until_closed_and_its_ball_is_covered(k):
    m = Sphere(k)
    r = 0.3
    atlas = Atlas(m, atlas_parameters(radius=r, epsilon=r))
    x0 = np.zeros(k + 1)
    x0[-1] = 1.0
    chart = atlas.add_chart(x0)
    created = atlas.expand(chart)
    assert chart.expanded and closed(chart) and not chart.border
    assert len(created) >= 2 * min(k, 2), 'a chart must have neighbours on both sides'
    for c in created:
        assert abs(m.F(c.center)[0]) < 1e-8
        assert chart.index in c.neighbours and c.index in chart.neighbours
        assert np.linalg.norm(chart.phi(m, c.center)) <= r * (1 + 1e-9)
        assert chart.distance_to_tangent(m, c.center) <= r
    # every point over the chart's ball is in the chart's polytope or in a new chart's
    rng = np.random.default_rng(k)
    pts = []
    for _ in range(300):
        u = rng.normal(size=k)
        u *= r * rng.uniform() ** (1 / k) / np.linalg.norm(u)
        pts.append(chart.psi(m, u, 1e-12, 50).x)
    covered, excess = coverage(atlas, np.array(pts))
    assert covered.all()
    assert excess.max() <= POLYTOPE_LEAK


def test_expansion_guard_does_not_claim_an_open_chart_closed():
    """
    ``max_attempts_per_chart`` stops an expansion early.

    The chart is then flagged incomplete (not closed), and a search that runs out of charts
    says so instead of calling the component 'exhausted'.
    """
    m = Sphere(2)
    atlas = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.3, max_attempts_per_chart=1))
    chart = atlas.add_chart(np.array([0.0, 0.0, 1.0]))
    atlas.expand(chart)
    assert chart.incomplete and not closed(chart)
    fresh = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.3, max_attempts_per_chart=1))
    start = fresh.add_chart(np.array([0.0, 0.0, 1.0]))
    out = best_first_search(fresh, start, np.array([0.0, 0.0, 5.0]), EuclideanCost(lambda x: x),
                            Strategy.BFS, SearchLimits())
    assert out.status is SearchStatus.BUDGET_EXCEEDED and 'proves nothing' in out.message


# -- the spatial index ---------------------------------------------------------------------------

def brute_nearby(atlas, x, distance):
    """Scan every chart centre (no index)."""
    centers = np.array([c.center for c in atlas.charts])
    gaps = np.linalg.norm(atlas.manifold.difference(centers, x), axis=1)
    return {int(i) for i in np.flatnonzero(gaps < distance)}


def _random_atlas(manifold, points, r):
    atlas = Atlas(manifold, atlas_parameters(radius=r, epsilon=r))
    for x in points:
        atlas.add_chart(x)
    return atlas


def _nearby_cases():
    rng = np.random.default_rng(11)
    wavy = WavyTorus()
    s5 = Sphere(5)
    circ = AngleCircle()
    th = rng.uniform(-np.pi, np.pi, 150)
    return {
        'sphere_full': (exhausted('sphere_r0.3').atlas, random_sphere_points(2, 200, rng)),
        'wavy_torus_full': (exhausted('wavy_torus').atlas,
                            np.array([wavy.point(a, b) for a, b in
                                      np.r_[rng.uniform(-np.pi, np.pi, (100, 2)),
                                            np.pi - rng.uniform(0, 0.3, (50, 2)),
                                            -np.pi + rng.uniform(0, 0.3, (50, 2))]])),
        'sphere5_random': (_random_atlas(s5, random_sphere_points(5, 300, rng), 0.4),
                           random_sphere_points(5, 200, rng)),
        'angle_circle_random': (_random_atlas(circ, np.c_[th, np.cos(th)], 0.1),
                                np.array([[a, np.cos(a)] for a in
                                          np.r_[rng.uniform(-np.pi, np.pi, 50),
                                                np.pi - rng.uniform(0, 0.2, 30),
                                                -np.pi + rng.uniform(0, 0.2, 30)]])),
    }


@pytest.fixture(scope='module')
def nearby_cases():
    return _nearby_cases()


@pytest.mark.parametrize('case', ['sphere_full', 'wavy_torus_full', 'sphere5_random',
                                  'angle_circle_random'])
def test_nearby_equals_a_brute_force_scan(nearby_cases, case):
    atlas, queries = nearby_cases[case]
    r = atlas.params.radius
    hits = 0
    for x in queries:
        for d in (0.5 * r, r, 1.5 * r, 2.0 * r):
            got = [c.index for c in atlas.nearby(x, d)]
            assert len(got) == len(set(got)), 'duplicates'
            want = brute_nearby(atlas, x, d)
            assert set(got) == want, (x, d)
            hits += len(want)
    assert hits > 0


def test_near_keeps_every_row_within_the_distance_and_drops_only_rows_beyond_it():
    """The compiled thinning of the grid's candidates is conservative, periodic columns too."""
    rng = np.random.default_rng(12)
    periodic = np.array([True, False, True, False, False])
    centers = rng.uniform(-4.0, 4.0, (400, 5))
    x = rng.uniform(-1.0, 1.0, 5)
    gaps = np.linalg.norm(wrap_angles(centers - x, periodic), axis=1)
    d = float(np.sort(gaps)[40])                      # a row exactly at the distance
    ids = rng.permutation(400)[:300]
    kept = near(centers, ids, x, periodic, d)
    assert set(kept.tolist()) <= set(ids.tolist()) and len(kept) < len(ids)
    assert {i for i in ids.tolist() if gaps[i] <= d} <= set(kept.tolist())
    assert np.all(gaps[np.setdiff1d(ids, kept)] > d)
    assert near(centers, ids[:0], x, periodic, d).shape == (0,)


def test_nearby_finds_charts_across_the_periodic_wrap():
    m = WavyTorus()
    atlas = _random_atlas(m, [m.point(np.pi - 0.05, 0.0), m.point(0.0, -np.pi + 0.02),
                              m.point(1.0, 1.0)], 0.3)
    near_a = m.point(-np.pi + 0.05, 0.0)                   # 0.1 across a = +-pi
    assert {c.index for c in atlas.nearby(near_a, 0.3)} == {0}
    near_b = m.point(0.0, np.pi - 0.02)                    # 0.04 across b = +-pi
    assert {c.index for c in atlas.nearby(near_b, 0.3)} == {1}
    unnormalised = near_a + np.array([4 * np.pi, -2 * np.pi, 0.0])
    assert {c.index for c in atlas.nearby(unnormalised, 0.3)} == {0}


def test_chart_covering_is_the_nearest_covering_chart():
    atlas = exhausted('sphere_r0.3').atlas
    m = atlas.manifold
    for x in random_sphere_points(2, 200, np.random.default_rng(8)):
        got = atlas.chart_covering(x)
        covering = [c for c in atlas.charts if c.covers(m, x, atlas.params.epsilon)]
        assert got is not None and got in covering
        best = min(np.linalg.norm(c.center - x) for c in covering)
        assert np.linalg.norm(got.center - x) == pytest.approx(best)
    assert atlas.chart_covering(np.array([0.0, 0.0, 2.0])) is None


def test_covered_by_is_the_ball_and_the_tangent_distance_of_each_chart():
    """All charts at once, as Chart.covers defines it: |phi(x)| <= r and near the tangent."""
    atlas = exhausted('sphere_r0.3').atlas
    m, charts = atlas.manifold, atlas.charts
    rng = np.random.default_rng(9)
    hits = 0
    for x in random_sphere_points(2, 60, rng) * rng.uniform(0.97, 1.03, (60, 1)):
        for eps in (atlas.params.epsilon, 0.02):
            got = covered_by(m, charts, x, eps)
            want = [np.linalg.norm(c.basis.T @ (x - c.center)) <= c.radius
                    and c.distance_to_tangent(m, x) <= eps for c in charts]
            assert got.tolist() == want
            hits += sum(want)
    assert hits > 60        # points off the sphere too: some charts cover them, many do not
    assert covered_by(m, [], x, 0.1).shape == (0,)


@pytest.mark.parametrize('factor', [3.0, 5.0])
def test_nearby_is_exact_beyond_two_radii_too(nearby_cases, factor):
    """
    ``Atlas.nearby(x, distance)`` promises the charts within ``distance``.

    The grid only looks at the 3^d cells around x (cells 2 r wide), so larger distances must
    widen the search (or be refused) rather than silently drop charts.
    """
    atlas, queries = nearby_cases['sphere_full']
    d = factor * atlas.params.radius
    for x in queries[:50]:
        try:
            got = {c.index for c in atlas.nearby(x, d)}
        except ValueError:
            continue
        assert got == brute_nearby(atlas, x, d)


@pytest.mark.parametrize('cell', [0.2, 0.6, 2.5, 3.0, 4.0, 7.0])
def test_spatial_index_candidates_contain_every_point_within_a_cell(cell):
    """
    Test SpatialIndex directly: one periodic and two plain coordinates.

    Cells from small to wider than half the period (one or two cells around the circle).
    """
    from cable_hexapod_planner.atlas.spatial_index import SpatialIndex

    periodic = np.array([True, False, False, True])
    index = SpatialIndex(np.array([0, 1, 3]), periodic, cell)
    rng = np.random.default_rng(int(cell * 10))
    pts = np.c_[rng.uniform(-3 * np.pi, 3 * np.pi, 400), rng.uniform(-3, 3, 400),
                rng.uniform(-1e3, 1e3, 400), rng.uniform(-np.pi, np.pi, 400)]
    for i, p in enumerate(pts):
        index.insert(i, p)
    for q in np.r_[pts[:40] + rng.normal(scale=0.5 * cell, size=(40, 4)),
                   [[np.pi - 1e-12, 0.0, 0.0, -np.pi], [-np.pi, 0.0, 0.0, np.pi - 1e-9]]]:
        got = index.candidates(q, cell)
        assert len(got) == len(set(got))
        gaps = np.linalg.norm(wrap_angles((pts - q)[:, [0, 1, 3]], periodic[[0, 1, 3]]), axis=1)
        assert set(np.flatnonzero(gaps < cell)) <= set(got)


@pytest.mark.parametrize('dims, points', [(2, 400), (6, 30), (6, 900)])
def test_spatial_index_gives_the_items_of_the_cells_in_the_ring(dims, points):
    """
    The candidates are the items of every cell at most one ring away, exactly.

    Whether the ring is enumerated (many occupied cells) or the occupied cells are scanned (a
    young index in 6-D, whose ring has 729 cells), and across the wrap of periodic coordinates.
    """
    from cable_hexapod_planner.atlas.spatial_index import SpatialIndex

    periodic = np.arange(dims) % 2 == 0
    index = SpatialIndex(np.arange(dims), periodic, 0.5)
    rng = np.random.default_rng(dims + points)
    pts = rng.uniform(-np.pi, np.pi, size=(points, dims)) * np.where(periodic, 1.0, 0.4)
    keys = []
    for i, p in enumerate(pts):
        index.insert(i, p)
        keys.append(index._key(p))
    keys = np.array(keys)
    counts = np.maximum(index.counts, 1)
    for q in np.r_[pts[:20] + rng.normal(scale=0.3, size=(20, dims)),
                   [np.where(periodic, np.pi - 1e-12, 0.0)]]:
        gap = np.abs(keys - index._key(q))
        gap = np.where(periodic, np.minimum(gap, counts - gap), gap)
        expected = set(np.flatnonzero(np.all(gap <= 1, axis=1)).tolist())
        got = index.candidates(q, 0.5)
        assert len(got) == len(set(got)) and set(got) == expected


def test_a_stop_while_clipping_a_chart_in_marks_the_atlas_inconsistent():
    from cable_hexapod_planner.atlas.atlas import AtlasInterrupted
    m = Sphere(2)
    atlas = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.3))
    first = atlas.add_chart(np.array([0.0, 0.0, 1.0]))
    atlas.expand(first)
    assert atlas.consistent and len(atlas) > 1
    near = first.psi(m, np.array([0.1, 0.05]), 1e-12, 50).x
    with pytest.raises(AtlasInterrupted):
        atlas.add_chart(near, should_stop=lambda: True)
    assert not atlas.consistent
