"""The well-conditioned navigation manifold is the literal Eq. 13 manifold in other coordinates."""

from __future__ import annotations

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.manifold.conditioned_manifold import ConditionedNavigationManifold
from cable_hexapod_planner.manifold.manifold import Manifold
from cable_hexapod_planner.manifold.navigation_manifold import NavigationManifold
from cable_hexapod_planner.model.constraints import FreeConstraint, SphereConstraint
from cable_hexapod_planner.model.feasibility import evaluate, margin_group
from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
from cable_hexapod_planner.model.robot import ModelError
import numpy as np
import pytest


def _configs():
    r1 = load_config(shipped_config_path('robot1_slice'))
    r2 = load_config(shipped_config_path('robot2_sphere'))
    sphere = r2.constraint
    free_sigma = SphereConstraint(sphere.center, sphere.radius, free_torsion=True)
    return {
        'slice': (r1.robot, r1.constraint, [r1.queries['q_s'], r1.queries['q_g']]),
        'sphere': (r2.robot, sphere, [r2.queries['q1'], r2.queries['q2'], r2.queries['q3']]),
        'sphere_free_torsion': (r2.robot, free_sigma,
                                [np.r_[r2.queries['q2'], 0.05], np.r_[r2.queries['q3'], -0.05]]),
        'free': (r2.robot, FreeConstraint(),
                 [np.concatenate(sphere.pose(r2.queries[q])) for q in ('q2', 'q3')]),
    }


CONFIGS = _configs()


@pytest.fixture(params=sorted(CONFIGS))
def case(request):
    robot, constraint, points = CONFIGS[request.param]
    return ConditionedNavigationManifold(robot, constraint), points


def test_dimension_and_residual_at_queries(case):
    m, points = case
    assert m.dim == len(m.constraint.param_names)
    for lam in points:
        x = m.lift(lam)
        assert np.max(np.abs(m.F(x))) < 1e-12
        assert m.jacobian(x).shape == (m.ambient_dim - m.dim, m.ambient_dim)
        assert np.linalg.matrix_rank(m.jacobian(x)) == m.ambient_dim - m.dim


def test_jacobian_matches_finite_differences(case):
    m, points = case
    x = m.lift(points[0])
    jac = m.jacobian(x)
    h = 1e-6
    numeric = np.empty_like(jac)
    for i in range(m.ambient_dim):
        e = np.zeros(m.ambient_dim)
        e[i] = h
        numeric[:, i] = (m.F(x + e) - m.F(x - e)) / (2 * h)
    assert np.allclose(jac, numeric, atol=1e-6 * max(1.0, np.abs(jac).max()))


def test_graph_tangent_and_projection_equal_the_generic_ones(case):
    m, points = case
    x = m.lift(points[0])
    basis = m.tangent_basis(x)
    generic = Manifold.tangent_basis(m, x)
    assert np.allclose(basis.T @ basis, np.eye(m.dim), atol=1e-12)
    assert np.max(np.abs(m.jacobian(x) @ basis)) < 1e-10
    # same subspace: principal angles all zero
    assert np.allclose(np.linalg.svd(basis.T @ generic, compute_uv=False), 1.0, atol=1e-9)
    rng = np.random.default_rng(1)
    for _ in range(5):
        u = rng.normal(size=m.dim)
        u *= 0.05 / np.linalg.norm(u)
        fast = m.project(x, basis, u, tol=1e-12)
        slow = Manifold.project(m, x, basis, u, tol=1e-12)
        assert fast.converged and slow.converged
        assert np.max(np.abs(m.difference(fast.x, slow.x))) < 1e-8
        assert np.allclose(basis.T @ m.difference(fast.x, x), u, atol=1e-10)
        assert np.max(np.abs(m.F(fast.x))) < 1e-12


def test_same_poses_as_the_literal_manifold():
    """
    Feasible poses lift on both manifolds, infeasible ones on neither.

    The slack variables correspond: s = 1 / (f0 - v - f_min) = 1 / (Delta exp(-z)).
    """
    robot, constraint, _ = CONFIGS['slice']
    cond = ConditionedNavigationManifold(robot, constraint)
    literal = NavigationManifold(robot, constraint)
    rng = np.random.default_rng(7)
    lams = np.column_stack([rng.uniform(-np.pi, np.pi, 300), rng.uniform(0.0, np.pi, 300)])
    p, tau = constraint.pose(lams)
    feasible = evaluate(robot, p, tilt_torsion_to_matrix(tau)).feasible
    assert 20 < feasible.sum() < 280  # both kinds are sampled
    for lam, ok, pi, ti in zip(lams, feasible, p, tau):
        if not ok:
            assert cond.lift_with_jacobian(lam) is None
            with pytest.raises(ModelError):
                literal.lift(pi, ti, lam)
            continue
        xc = cond.lift(lam)
        xl = literal.lift(pi, ti, lam)
        assert np.max(np.abs(literal.F(xl))) < 1e-9
        margins = cond.margins(xc)
        s = literal.layout.get(xl, 's')
        t = literal.layout.get(xl, 't')
        assert np.allclose(1.0 / s, margin_group(margins, 'tension_low'), rtol=1e-9)
        assert np.allclose(1.0 / t, margin_group(margins, 'tension_high'), rtol=1e-9)
        g = literal.layout.get(xl, 'g')
        lengths = literal.layout.get(xl, 'd')
        assert np.allclose(1.0 / g, (margin_group(margins, 'length_low')
                                     * margin_group(margins, 'length_high')),
                           rtol=1e-9)
        assert np.allclose(lengths - robot.length_min, margin_group(margins, 'length_low'))


def test_tangent_spaces_project_to_the_same_pose_directions():
    """The pose components of both manifolds' tangent spaces span the same subspace."""
    robot, constraint, points = CONFIGS['sphere']
    cond = ConditionedNavigationManifold(robot, constraint)
    literal = NavigationManifold(robot, constraint)
    lam = points[1]
    p, tau = constraint.pose(lam)
    tc = cond.tangent_basis(cond.lift(lam))
    tl = literal.tangent_basis(literal.lift(p, tau, lam))
    pose_c = np.vstack([tc[cond.layout.block_slice('position')] * cond.rho,
                        tc[cond.layout.block_slice('angles')]])
    pose_l = np.vstack([tl[literal.layout.block_slice('p')],
                        tl[literal.layout.block_slice('tau')]])
    qc, _ = np.linalg.qr(pose_c)
    ql, _ = np.linalg.qr(pose_l)
    assert np.allclose(np.linalg.svd(qc.T @ ql, compute_uv=False), 1.0, atol=1e-8)


def test_margin_floor_bounds_the_slack_box():
    robot, constraint, points = CONFIGS['slice']
    m = ConditionedNavigationManifold(robot, constraint, margin_floor=0.1)
    x_goal = m.lift(points[1])  # q_g: smallest tension margin 0.0252 N = 5.6 % of 0.45 N
    assert not m.in_bounds(x_goal)
    assert ConditionedNavigationManifold(robot, constraint, margin_floor=0.01).in_bounds(
        ConditionedNavigationManifold(robot, constraint, margin_floor=0.01).lift(points[1]))
    assert np.isclose(m.clearance(x_goal)[0], np.min(m.margins(x_goal) / m.ranges))


def test_interpolation_is_on_the_manifold_and_none_off_it():
    robot, constraint, points = CONFIGS['sphere']
    m = ConditionedNavigationManifold(robot, constraint)
    xa, xb = m.lift(points[0]), m.lift(points[1])
    pts = m.interpolate_many(xa, xb, np.linspace(0, 1, 11))
    assert pts is not None
    assert all(np.max(np.abs(m.F(x))) < 1e-12 for x in pts)
    assert np.allclose(pts[0], xa) and np.allclose(pts[-1], xb)
    # q2 -> q3 in a straight line of (alpha1, alpha2) leaves the C-space (Sec. V-B)
    assert m.interpolate_many(m.lift(points[1]), m.lift(points[2]), np.linspace(0, 1, 200)) is None


def test_pose_rows_are_the_lifted_rows_without_their_margins(case):
    """pose_rows gives every coordinate a cost of the pose reads, as interpolate_rows does."""
    m, points = case
    xa, xb = m.lift(points[0]), m.lift(points[-1])
    ts = np.linspace(0.0, 1.0, 41)
    lifted, side = m.interpolate_rows(xa[None].repeat(41, 0), xb[None].repeat(41, 0), ts)
    rows = m.pose_rows(m.segment_params(xa[None].repeat(41, 0), xb[None].repeat(41, 0), ts))
    slack = m.blocks['slack']
    assert np.all(np.isnan(rows[:, slack]))
    rest = np.ones(m.ambient_dim, dtype=bool)
    rest[slack] = False
    inside = side != 0
    assert inside.any()
    np.testing.assert_array_equal(rows[inside][:, rest], lifted[inside][:, rest])
    assert np.all(np.isfinite(rows[:, rest]))      # off the box too: the poses exist


def test_interpolated_rows_are_the_direct_model_along_the_segment(case):
    """
    interpolate_rows (one compiled call) against Eqs. 1-9 at the constraint's poses.

    The same points with the slack of the margins (feasibility.evaluate), the sides the signs
    of det J, and NaN rows (side 0) where a margin is below the floor, beyond the segment too.
    """
    m, points = case
    xa, xb = m.lift(points[0]), m.lift(points[-1])
    ts = np.linspace(-1.0, 2.0, 121)
    starts, ends = np.repeat(xa[None], len(ts), 0), np.repeat(xb[None], len(ts), 0)
    lifted, side = m.interpolate_rows(starts, ends, ts)
    lams = m.segment_params(starts, ends, ts)
    p, tau = m.constraint.pose(lams)
    ev = evaluate(m.robot, p, tilt_torsion_to_matrix(tau))
    y = ev.margins / m.ranges
    inside = ev.nonsingular & np.all(y >= m.margin_floor, axis=1)
    assert inside.any() and not inside.all()
    np.testing.assert_array_equal(side, np.where(inside, np.sign(ev.det_J), 0))
    expected = m.pose_rows(lams[inside])
    expected[:, m.blocks['slack']] = -m.slack_weight * np.log(y[inside])
    np.testing.assert_allclose(lifted[inside], expected, rtol=1e-10, atol=1e-12)
    assert np.all(np.isnan(lifted[~inside]))


def test_a_segment_is_on_one_side_where_interpolate_rows_gives_it_one_side(case):
    """
    segment_on_one_side, which stops at its first failing point, is the sides' verdict.

    Windows of t along and beyond a segment, on M and off it (and short ones at its ends, on
    M), each in sorted and in shuffled order: True exactly where every point has the same
    non-zero side in interpolate_rows.
    """
    m, points = case
    xa, xb = m.lift(points[0]), m.lift(points[-1])
    rng = np.random.default_rng(3)
    verdicts = []
    windows = [(lo, lo + rng.uniform(0.05, 1.0)) for lo in np.linspace(-1.0, 1.5, 11)]
    windows += [(end, end + width) for end in (0.0, 1.0) for width in (0.002, -0.002)]
    for lo, hi in windows:
        ts = np.linspace(lo, hi, 17)
        _, side = m.interpolate_rows(xa[None].repeat(len(ts), 0), xb[None].repeat(len(ts), 0),
                                     ts)
        expected = bool(side[0] != 0 and np.all(side == side[0]))
        verdicts.append(expected)
        assert m.segment_on_one_side(xa, xb, ts) is expected
        assert m.segment_on_one_side(xa, xb, rng.permutation(ts)) is expected
    assert any(verdicts) and not all(verdicts)


def test_rejects_bad_settings():
    robot, constraint, _ = CONFIGS['slice']
    with pytest.raises(ValueError, match='slack_weight'):
        ConditionedNavigationManifold(robot, constraint, slack_weight=0.0)
    with pytest.raises(ValueError, match='margin_floor'):
        ConditionedNavigationManifold(robot, constraint, margin_floor=1.0)


def test_connects_checks_the_segment_not_only_its_ends():
    robot, constraint, points = CONFIGS['sphere']
    m = ConditionedNavigationManifold(robot, constraint)
    x2, x3 = m.lift(points[1]), m.lift(points[2])
    assert not m.connects(x2, x3)  # both ends feasible, the straight segment is not (Sec. V-B)
    near = m.lift(points[1] + np.array([0.02, 0.0]))
    assert m.connects(x2, near) and m.connects(near, x2)
