"""
Distance kernels of collision_geometry against dense brute-force sampling and known answers.

Brute force samples actual points, so a kernel's minimum may never exceed it (beyond rounding)
and may undercut it by at most the sampling resolution (signed distances are 1-Lipschitz).
"""

from cable_hexapod_planner.model import collision_geometry as geo
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

RNG_SEED = 20240917
TRIANGLE = np.array([[0.0, -0.08915], [0.07721, 0.04457], [-0.07721, 0.04457]])


def _segments(rng, n, scale=0.4):
    """Random segments with parallel, collinear, degenerate and crossing cases mixed in."""
    p0 = rng.normal(size=(n, 3)) * scale
    p1 = rng.normal(size=(n, 3)) * scale
    q0 = rng.normal(size=(n, 3)) * scale
    q1 = rng.normal(size=(n, 3)) * scale
    k = n // 8
    q1[:k] = q0[:k] + (p1[:k] - p0[:k]) * rng.uniform(-2, 2, (k, 1))          # parallel
    q0[k:2 * k] = p0[k:2 * k] + (p1[k:2 * k] - p0[k:2 * k]) * 1.5             # collinear
    q1[k:2 * k] = p0[k:2 * k] + (p1[k:2 * k] - p0[k:2 * k]) * rng.uniform(-1, 3, (k, 1))
    q1[2 * k:3 * k] = q0[2 * k:3 * k]                                          # point
    p1[3 * k:4 * k] = p0[3 * k:4 * k]
    mid = 0.5 * (p0[4 * k:5 * k] + p1[4 * k:5 * k])                          # crossing
    q1[4 * k:5 * k] = 2 * mid - q0[4 * k:5 * k]
    return p0, p1, q0, q1


def _sample(p0, p1, n):
    t = np.linspace(0.0, 1.0, n)
    return p0[..., None, :] + t[:, None] * (p1 - p0)[..., None, :]


def test_segment_segment_matches_brute_force_including_degenerate_cases():
    rng = np.random.default_rng(RNG_SEED)
    p0, p1, q0, q1 = _segments(rng, 240)
    dist, s, t = geo.segment_segment(p0, p1, q0, q1)
    n = 4001  # dense points of the first segment, each against the second exactly
    a = _sample(p0, p1, n)
    d2 = (q1 - q0)[:, None, :]
    foot = np.clip(np.sum((a - q0[:, None]) * d2, -1) / np.maximum(np.sum(d2 * d2, -1), 1e-300),
                   0.0, 1.0)
    brute = np.min(np.linalg.norm(a - q0[:, None] - foot[..., None] * d2, axis=-1), axis=1)
    res = np.linalg.norm(p1 - p0, axis=1) / (2 * (n - 1))
    assert np.all(dist <= brute + 1e-12)
    assert np.all(dist >= brute - res - 1e-12)
    witness = np.linalg.norm(p0 + s[:, None] * (p1 - p0) - q0 - t[:, None] * (q1 - q0), axis=1)
    np.testing.assert_allclose(witness, dist, atol=1e-12)
    assert np.all((s >= 0) & (s <= 1) & (t >= 0) & (t <= 1))
    assert np.all(dist[4 * 30:5 * 30] < 1e-12)  # the crossing ones meet


@pytest.mark.parametrize('p0, p1, q0, q1, expected', [
    ([-1, 0, 0], [1, 0, 0], [0, -1, 0.3], [0, 1, 0.3], 0.3),        # perpendicular, skew
    ([0, 0, 0], [1, 0, 0], [0.5, 0.2, 0], [3, 0.2, 0], 0.2),         # parallel, overlapping
    ([0, 0, 0], [1, 0, 0], [1.5, 0, 0], [3, 0, 0], 0.5),             # collinear, apart
    ([0, 0, 0], [1, 0, 0], [2, 0, 0], [2, 0, 0], 1.0),               # segment and point
    ([0, 0, 0], [0, 0, 0], [3, 4, 0], [3, 4, 0], 5.0),               # two points
    ([0, 0, 0], [1, 0, 0], [1, 1, 0], [2, 1, 0], 1.0),               # parallel, end to end
    ([0, 0, 0], [1, 0, 0], [1 + 1e-9, 1, 0], [2, 1 + 1e-9, 0], 1.0),  # nearly parallel
])
def test_segment_segment_known_answers(p0, p1, q0, q1, expected):
    dist = geo.segment_segment(*(np.array(v, float) for v in (p0, p1, q0, q1)))[0]
    assert dist == pytest.approx(expected, abs=1e-9)


def _surface_points(prism, n=40):
    """Dense points on the boundary of a prism: top, bottom and side faces."""
    poly = prism.polygon
    u = np.linspace(0, 1, n)
    pts = []
    c = poly.mean(axis=0)
    for i in range(len(poly)):  # fans of the polygon for top and bottom
        a, b = poly[i], poly[(i + 1) % len(poly)]
        uu, vv = np.meshgrid(u, u)
        m = uu + vv <= 1
        xy = c + uu[m, None] * (a - c) + vv[m, None] * (b - c)
        for z in (prism.z0, prism.z1):
            pts.append(np.column_stack([xy, np.full(len(xy), z)]))
        ss, zz = np.meshgrid(u, np.linspace(prism.z0, prism.z1, n))
        xy = a + ss.ravel()[:, None] * (b - a)
        pts.append(np.column_stack([xy, zz.ravel()]))
    return np.concatenate(pts)


def _inside_prism(x, prism):
    return np.all(x @ prism.planes.T <= prism.offsets, axis=-1)


@pytest.mark.parametrize('prism', [geo.Prism.box([0.3, 0.2, 0.05]),
                                   geo.Prism(TRIANGLE, 0.0, 0.005)], ids=['box', 'triangle'])
def test_point_prism_matches_surface_sampling(prism):
    rng = np.random.default_rng(RNG_SEED + 1)
    x = rng.uniform(-0.4, 0.4, size=(300, 3)) * [1, 1, 0.3]
    surface = _surface_points(prism, 60)
    dist = np.min(np.linalg.norm(x[:, None] - surface[None], axis=-1), axis=1)
    brute = np.where(_inside_prism(x, prism), -dist, dist)
    sd = geo.point_prism(x, prism)
    spacing = 2 * max(np.ptp(prism.polygon, axis=0)) / 59
    assert np.all(sd <= brute + 1e-12) or np.all(np.abs(sd - brute) <= spacing)
    np.testing.assert_allclose(sd, brute, atol=spacing)
    outside = sd > 0
    proj = geo.project_prism(x[outside], prism)
    np.testing.assert_allclose(np.linalg.norm(proj - x[outside], axis=1), sd[outside],
                               atol=1e-12)


def test_point_cylinder_matches_surface_sampling():
    rng = np.random.default_rng(RNG_SEED + 2)
    radius, half = 0.1, 0.15
    x = rng.uniform(-0.3, 0.3, size=(120, 3))
    ang, zz = np.meshgrid(np.linspace(0, 2 * np.pi, 400), np.linspace(-half, half, 150))
    side = np.column_stack([radius * np.cos(ang.ravel()), radius * np.sin(ang.ravel()),
                            zz.ravel()])
    rr, aa = np.meshgrid(np.linspace(0, radius, 60), np.linspace(0, 2 * np.pi, 400))
    caps = [np.column_stack([rr.ravel() * np.cos(aa.ravel()), rr.ravel() * np.sin(aa.ravel()),
                             np.full(rr.size, z)]) for z in (-half, half)]
    surface = np.concatenate([side] + caps)
    dist = np.min(np.linalg.norm(x[:, None] - surface[None], axis=-1), axis=1)
    inside = (np.hypot(x[:, 0], x[:, 1]) < radius) & (np.abs(x[:, 2]) < half)
    brute = np.where(inside, -dist, dist)
    np.testing.assert_allclose(geo.point_cylinder(x, radius, half), brute, atol=2e-3)


def _shape_cases(rng, n):
    """
    Return segments around a shape of size ~0.3 m.

    Random ones, through it, touching a face, parallel to a face, lying inside, and points.
    """
    p0 = rng.uniform(-0.5, 0.5, (n, 3))
    p1 = rng.uniform(-0.5, 0.5, (n, 3))
    k = n // 6
    p1[:k] = -p0[:k]                                   # through the centre
    p0[k:2 * k, 2] = p1[k:2 * k, 2] = 0.05             # in the plane of a face (z = h)
    p0[2 * k:3 * k] *= 0.05                            # starting inside
    p1[3 * k:4 * k] = p0[3 * k:4 * k]                  # points
    p1[4 * k:5 * k, 2] = p0[4 * k:5 * k, 2]            # parallel to the xy faces
    return p0, p1


def _check_segment_kernel(kernel, point_sd, p0, p1, n=20001, extra=0.0):
    sd, t = kernel(p0, p1)
    pts = _sample(p0, p1, n)
    brute = np.array([point_sd(pts[i]).min() for i in range(len(p0))])
    length = np.linalg.norm(p1 - p0, axis=1)
    assert np.all(sd <= brute + 1e-12)
    assert np.all(sd >= brute - length / (2 * (n - 1)) - extra - 1e-12)
    at_t = point_sd(p0 + t[:, None] * (p1 - p0))
    np.testing.assert_allclose(at_t, sd, atol=1e-9 + extra)
    return sd, brute


@pytest.mark.parametrize('prism', [geo.Prism.box([0.3, 0.2, 0.05]),
                                   geo.Prism(TRIANGLE * 2, -0.05, 0.05)], ids=['box', 'triangle'])
def test_segment_prism_matches_brute_force(prism):
    rng = np.random.default_rng(RNG_SEED + 3)
    p0, p1 = _shape_cases(rng, 180)
    sd, brute = _check_segment_kernel(lambda a, b: geo.segment_prism(a, b, prism),
                                      lambda x: geo.point_prism(x, prism), p0, p1)
    assert np.sum(sd < 0) > 20 and np.sum(sd > 0) > 20  # both penetrating and clear cases


def test_segment_cylinder_matches_brute_force_within_its_bound():
    rng = np.random.default_rng(RNG_SEED + 4)
    p0, p1 = _shape_cases(rng, 180)
    radius, half = 0.12, 0.05
    bound = np.max(np.linalg.norm(p1 - p0, axis=1)) * 2.0 ** -geo.CYLINDER_ITERATIONS
    sd, _ = _check_segment_kernel(lambda a, b: geo.segment_cylinder(a, b, radius, half),
                                  lambda x: geo.point_cylinder(x, radius, half), p0, p1,
                                  extra=bound)
    assert np.sum(sd < 0) > 20 and np.sum(sd > 0) > 20


def test_segment_cylinder_known_answers():
    # a segment parallel to the axis at distance 0.3 from it: 0.3 - R; across a cap: z gap
    radius, half = 0.1, 0.2
    cases = [([0.3, 0, -1], [0.3, 0, 1], 0.2), ([-1, 0, 0.5], [1, 0, 0.5], 0.3),
             ([-1, 0, 0], [1, 0, 0], -0.1), ([0, 0, -1], [0, 0, 1], -0.1),
             ([0.2, 0.2, 0.3], [0.2, 0.2, 0.3], np.hypot(np.hypot(0.2, 0.2) - 0.1, 0.1))]
    for a, b, expected in cases:
        sd = geo.segment_cylinder(np.array(a, float), np.array(b, float), radius, half)[0]
        assert sd == pytest.approx(expected, abs=1e-7)


def test_segment_sphere_and_halfspace_are_exact():
    rng = np.random.default_rng(RNG_SEED + 5)
    p0, p1 = _shape_cases(rng, 120)
    _check_segment_kernel(lambda a, b: geo.segment_sphere(a, b, 0.2),
                          lambda x: np.linalg.norm(x, axis=-1) - 0.2, p0, p1)
    normal = np.array([1.0, 2.0, -2.0]) / 3.0
    _check_segment_kernel(lambda a, b: geo.segment_halfspace(a, b, normal, 0.1),
                          lambda x: x @ normal - 0.1, p0, p1)


def _volume_points(prism, n=14):
    lo = np.append(prism.polygon.min(axis=0), prism.z0)
    hi = np.append(prism.polygon.max(axis=0), prism.z1)
    grid = np.stack(np.meshgrid(*[np.linspace(lo[k], hi[k], n) for k in range(3)]), -1)
    grid = grid.reshape(-1, 3)
    return grid[_inside_prism(grid, prism) | (geo.point_prism(grid, prism) <= 1e-12)]


@pytest.mark.parametrize('kind', ['box', 'cylinder'])
def test_polytope_convex_matches_brute_force(kind):
    rng = np.random.default_rng(RNG_SEED + 6)
    body = geo.Prism(TRIANGLE, 0.0, 0.02)
    if kind == 'box':
        other = geo.Prism.box([0.1, 0.05, 0.08])
        shape = ('box', other)

        def sd_other(x):
            return geo.point_prism(x, other)
    else:
        shape = ('cylinder', (0.06, 0.1))

        def sd_other(x):
            return geo.point_cylinder(x, 0.06, 0.1)
    n = 160
    rot = Rotation.random(n, random_state=RNG_SEED).as_matrix()
    centre = rng.normal(size=(n, 3)) * 0.12
    verts = centre[:, None] + body.vertices @ np.swapaxes(rot, 1, 2)
    sd = geo.polytope_convex(verts, body, shape)
    surface = _surface_points(body, 50)
    volume = _volume_points(body)
    spacing = 0.17 / 49
    checked = 0
    for i in range(n):
        brute_surface = sd_other(centre[i] + surface @ rot[i].T).min()
        brute_volume = sd_other(centre[i] + volume @ rot[i].T).min()
        if sd[i] > 0:  # claimed apart: exact distance, no sampled point of the body inside
            assert brute_volume > 0
            assert sd[i] <= brute_surface + 1e-9
            assert sd[i] >= brute_surface - spacing
            checked += 1
        elif brute_volume < -1e-9 or brute_surface < -1e-9:
            continue  # overlapping, as claimed
        else:  # claimed overlapping or touching although no sampled body point is inside:
            assert brute_surface < 1e-3  # at most a grazing contact between samples
    assert checked > 40 and np.sum(sd < 0) > 20


def test_polytope_convex_known_answers():
    box = geo.Prism.box([0.1, 0.1, 0.1])
    plate = geo.Prism.box([0.05, 0.05, 0.01])
    # face to face, 0.03 apart; edge to face after a 45 degree turn about x
    above = plate.vertices + [0.0, 0.0, 0.1 + 0.01 + 0.03]
    assert geo.polytope_convex(above, plate, ('box', box)) == pytest.approx(0.03, abs=1e-12)
    turned = plate.vertices @ Rotation.from_euler('x', 45, degrees=True).as_matrix().T
    low = turned[:, 2].min()
    edge = turned + [0.0, 0.0, 0.1 - low + 0.02]
    assert geo.polytope_convex(edge, plate, ('box', box)) == pytest.approx(0.02, abs=1e-12)
    # penetration along z by 5 mm: separating axes give exactly minus the depth
    sunk = plate.vertices + [0.0, 0.0, 0.1 + 0.01 - 0.005]
    assert geo.polytope_convex(sunk, plate, ('box', box)) == pytest.approx(-0.005, abs=1e-12)
    # a plate 2 cm beside a cylinder's side
    side = plate.vertices + [0.1 + 0.05 + 0.02, 0.0, 0.0]
    assert geo.polytope_convex(side, plate, ('cylinder', (0.1, 0.1))) == pytest.approx(
        0.02, abs=1e-7)


def test_halfspace_supports_are_exact():
    rng = np.random.default_rng(RNG_SEED + 7)
    normal = np.array([0.0, 0.6, -0.8])
    for _ in range(20):
        rot = Rotation.random(random_state=rng.integers(1 << 30)).as_matrix()
        c = rng.normal(size=3) * 0.1
        prism = geo.Prism(TRIANGLE, 0.0, 0.01)
        verts = c + prism.vertices @ rot.T
        sd = geo.polytope_halfspace(verts, normal, 0.02)
        brute = (c + _surface_points(prism, 20) @ rot.T) @ normal - 0.02
        assert sd == pytest.approx(brute.min(), abs=1e-12)
        axis = rot[:, 2]
        cyl = geo.cylinder_halfspace(c, axis, 0.05, 0.1, normal, 0.02)
        ang = np.linspace(0, 2 * np.pi, 3601)
        rim = np.stack([0.05 * np.cos(ang), 0.05 * np.sin(ang), np.zeros_like(ang)], -1)
        pts = np.concatenate([c + (rim + [0, 0, z]) @ rot.T for z in (-0.1, 0.1)])
        assert cyl == pytest.approx((pts @ normal - 0.02).min(), abs=1e-6)


def test_prism_rejects_bad_polygons():
    with pytest.raises(ValueError, match='convex and counter-clockwise'):
        geo.Prism(TRIANGLE[::-1], 0.0, 1.0)
    with pytest.raises(ValueError, match='z1 > z0'):
        geo.Prism(TRIANGLE, 1.0, 1.0)
