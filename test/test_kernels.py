"""The compiled model kernels: the margins, Jacobians and singularity test of feasibility.py."""

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.manifold.conditioned_manifold import ConditionedNavigationManifold
from cable_hexapod_planner.manifold.manifold import Manifold, wrap_angles
from cable_hexapod_planner.model import kernels
from cable_hexapod_planner.model.constraints import FreeConstraint, SphereConstraint
from cable_hexapod_planner.model.feasibility import evaluate, margins_with_jacobian_many
from cable_hexapod_planner.model.orientation import so3_distance, tilt_torsion_to_matrix
from cable_hexapod_planner.model.pose_parameters import constraint_variant, convert_params
from cable_hexapod_planner.model.robot import ModelError
import numpy as np
import pytest

ROBOT1 = load_config(shipped_config_path('robot1_slice'))
ROBOT2 = load_config(shipped_config_path('robot2_sphere'))


def _poses(cfg, n=300, seed=3):
    """
    Return poses around the config's queries, feasible and not, plus two singular ones.

    The singular ones have the platform in the base plane: every u_i has u_z = 0.
    """
    rng = np.random.default_rng(seed)
    p0, _ = cfg.query_pose(next(iter(cfg.queries)))
    p = p0 + rng.normal(scale=0.03, size=(n, 3))
    tau = rng.uniform(-np.pi, np.pi, size=(n, 3))
    p[:2] = 0.0
    tau[:2] = 0.0
    return p, tau


@pytest.mark.parametrize('cfg', [ROBOT1, ROBOT2])
def test_margins_and_jacobian_equal_the_numpy_model(cfg):
    p, tau = _poses(cfg)
    model = kernels.RobotArrays(cfg.robot)
    got_m, got_d, got_ok = kernels.margins_with_jacobian_many(model, p, tau)
    want_m, want_d, want_ok = margins_with_jacobian_many(cfg.robot, p, tau)
    assert not got_ok[:2].any() and got_ok.sum() > 200
    np.testing.assert_array_equal(got_ok, want_ok)
    assert np.all(np.isnan(got_m[~got_ok])) and np.all(np.isnan(got_d[~got_ok]))
    np.testing.assert_allclose(got_m[got_ok], want_m[got_ok], rtol=1e-9, atol=1e-9)
    scale = np.abs(want_d[got_ok]).max(axis=(1, 2))[:, None, None]
    np.testing.assert_allclose(got_d[got_ok], want_d[got_ok], rtol=1e-7, atol=1e-10 * scale.max())


@pytest.mark.parametrize('cfg', [ROBOT1, ROBOT2])
def test_margins_and_det_sign_equal_evaluate(cfg):
    p, tau = _poses(cfg, seed=4)
    margins, det = kernels.margins_many(kernels.RobotArrays(cfg.robot), p, tau)
    ev = evaluate(cfg.robot, p, tilt_torsion_to_matrix(tau))
    np.testing.assert_array_equal(det != 0.0, ev.nonsingular)
    ok = ev.nonsingular
    np.testing.assert_array_equal(np.sign(det[ok]), np.sign(ev.det_J[ok]))
    np.testing.assert_allclose(det[ok], ev.det_J[ok], rtol=1e-9)
    np.testing.assert_allclose(margins[ok], ev.margins[ok], rtol=1e-9, atol=1e-9)
    # feasibility as the planner reads it: regular and every margin positive
    np.testing.assert_array_equal(ok & np.all(np.nan_to_num(margins, nan=-1.0) > 0.0, axis=1),
                                  ev.feasible)
    assert ev.feasible.any() and not ev.feasible.all()


@pytest.mark.parametrize('cfg', [ROBOT1, ROBOT2])
def test_kernel_jacobian_matches_central_differences(cfg):
    model = kernels.RobotArrays(cfg.robot)
    p, tau = _poses(cfg, n=40, seed=6)
    margins, jac, ok = kernels.margins_with_jacobian_many(model, p, tau)
    h = 1e-6
    x = np.concatenate([p, tau], axis=1)[ok]
    fd = np.empty((len(x), 24, 6))
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        plus = kernels.margins_many(model, (x + e)[:, :3], (x + e)[:, 3:])[0]
        minus = kernels.margins_many(model, (x - e)[:, :3], (x - e)[:, 3:])[0]
        fd[:, :, k] = (plus - minus) / (2 * h)
    for got, want in zip(jac[ok], fd):
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-7 * np.abs(want).max())


def test_compiled_lift_is_the_graph_of_the_conditioned_manifold():
    """
    Assemble x = X(lam) and dX/dlam in the compiled lift (conditioned_kernels.lift_many).

    F(x) = 0 and J_F dX/dlam = 0 with the numpy model of conditioned_manifold, and dX/dlam
    matches central differences.
    """
    m = ConditionedNavigationManifold(ROBOT2.robot, ROBOT2.constraint)
    lams = np.array([ROBOT2.queries[q] for q in ('q1', 'q2', 'q3')])
    x, dx, ok = m.lift_many_with_jacobian(lams)
    assert ok.all()
    h = 1e-6
    for xi, dxi, lam in zip(x, dx, lams):
        assert np.max(np.abs(m.F(xi))) < 1e-10
        assert np.max(np.abs(m.jacobian(xi) @ dxi)) < 1e-8
        for j in range(len(lam)):
            e = np.zeros(len(lam))
            e[j] = h
            fd = m.difference(m.lift(lam + e), m.lift(lam - e)) / (2 * h)
            np.testing.assert_allclose(dxi[:, j], fd, rtol=1e-5, atol=1e-6)
    off = m.lift_many_with_jacobian(np.array([[0.0, 0.0]]))[2]  # infeasible (test_planner)
    assert not off[0]


def _constraints():
    """Every shipped kind of pose constraint: slice, sphere (fixed and free torsion), free."""
    sphere = ROBOT2.constraint
    return [ROBOT1.constraint, sphere,
            SphereConstraint(sphere.center, sphere.radius, free_torsion=True),
            FreeConstraint()]


@pytest.mark.parametrize('constraint', _constraints(), ids=lambda c: type(c).__name__)
def test_compiled_pose_constraint_equals_constraints_py(constraint):
    """The pose blocks of the compiled lift: Omega(lam) and dOmega/dlam of constraints.py."""
    rng = np.random.default_rng(11)
    lams = rng.uniform(-np.pi, np.pi, size=(50, constraint.dim))
    m = ConditionedNavigationManifold(ROBOT2.robot, constraint)
    x, dx, _ = m.lift_many_with_jacobian(lams)  # pose rows are written on M or off it
    p, tau = m.pose(x)
    want_p, want_tau = constraint.pose(lams)
    np.testing.assert_allclose(p, want_p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (tau - want_tau))), 0.0, atol=1e-12)
    d_pose = np.concatenate([dx[:, m.blocks['position']] * m.rho, dx[:, m.blocks['angles']]],
                            axis=1)
    np.testing.assert_allclose(d_pose, constraint.pose_jacobian(lams), rtol=0, atol=1e-12)


def _manifold_and_centres(cfg):
    m = ConditionedNavigationManifold(cfg.robot, cfg.constraint)
    return m, [m.lift(np.asarray(q, float)) for q in cfg.queries.values()]


@pytest.mark.parametrize('cfg', [ROBOT1, ROBOT2])
def test_compiled_projection_lands_where_the_generic_newton_does(cfg):
    """
    The compiled psi(u) lands where the generic Newton does.

    On M, over u in the chart, and at the point the textbook Newton on
    [F(x); B^T (x - c) - u] = 0 (Manifold.project) converges to.
    """
    m, centres = _manifold_and_centres(cfg)
    rng = np.random.default_rng(5)
    agreed = 0
    for c in centres:
        basis = m.tangent_basis(c)
        for _ in range(6):
            u = rng.normal(scale=0.05, size=basis.shape[1])
            got = m.project(c, basis, u, tol=1e-11, max_iter=30, max_step=0.5)
            want = Manifold.project(m, c, basis, u, tol=1e-11, max_iter=30)
            assert got.converged == want.converged
            if got.converged:
                agreed += 1
                assert np.max(np.abs(m.F(got.x))) < 1e-9
                np.testing.assert_allclose(basis.T @ m.difference(got.x, c), u, atol=1e-10)
                np.testing.assert_allclose(m.difference(got.x, want.x), 0.0, atol=1e-8)
    assert agreed >= 3 * len(centres)


def test_compiled_projection_of_a_guess_off_the_c_space_fails():
    """A first guess c + B u whose lambda is off C: not converged, no iteration, x the guess."""
    m, centres = _manifold_and_centres(ROBOT1)
    c = centres[0]
    basis = m.tangent_basis(c)
    for length in np.linspace(0.1, 3.0, 30):
        u = np.array([length, 0.0])
        guess = c + basis @ u
        if not m.lift_many_with_jacobian(m.params(guess)[None])[2][0]:
            break
    else:
        pytest.fail('no guess off C found along the first tangent direction')
    out = m.project(c, basis, u, tol=1e-10, max_iter=30, max_step=np.inf)
    assert not out.converged and out.iterations == 0
    np.testing.assert_array_equal(out.x, guess)


def _edges(cfg, constraint=None, seed=8, scale=0.6):
    """Return a manifold and edges (xa, xb rows) from its queries to random points of M."""
    constraint = constraint or cfg.constraint
    m = ConditionedNavigationManifold(cfg.robot, constraint)
    rng = np.random.default_rng(seed)
    xa, xb = [], []
    for q in cfg.queries.values():
        c = m.lift(convert_params(np.asarray(q, float), cfg.constraint, constraint))
        for _ in range(15):
            lam = m.params(c) + rng.normal(scale=scale, size=m.params(c).shape)
            try:
                other = m.lift(lam)
            except ModelError:
                continue
            xa.append(c)
            xb.append(other)
    return m, np.array(xa), np.array(xb)


def _edge_lams(m, a, b):
    """Return the samples of a -> b in lambda every edge_step (scaled), both ends, in numpy."""
    lam = m.blocks['lam']
    scaled = wrap_angles(b[lam] - a[lam], m.periodic[lam])
    count = int(np.ceil(np.linalg.norm(scaled) / m.edge_step)) + 2
    return (a[lam] + (np.arange(count) / (count - 1))[:, None] * scaled) / m.lam_scale


@pytest.mark.parametrize('cfg', [ROBOT1, ROBOT2])
def test_compiled_edge_check_equals_the_numpy_model(cfg):
    """connects_many: every sample of the segment regular, det J of one sign, margins >= floor."""
    m, xa, xb = _edges(cfg)
    got = m.connects_many(xa, xb)
    want = []
    for a, b in zip(xa, xb):
        p, tau = cfg.constraint.pose(_edge_lams(m, a, b))
        ev = evaluate(cfg.robot, p, tilt_torsion_to_matrix(tau))
        regular = bool(ev.nonsingular.all()
                       and (np.all(ev.det_J > 0.0) or np.all(ev.det_J < 0.0)))
        want.append(regular and bool(np.all(ev.margins / m.ranges >= m.margin_floor)))
    np.testing.assert_array_equal(got, want)
    assert 0 < got.sum() < len(got)  # both verdicts occur
    assert m.connects(xa[0], xb[0]) == got[0]


@pytest.mark.parametrize('cfg, kind', [(ROBOT1, 'slice'), (ROBOT2, 'sphere'),
                                       (ROBOT2, 'sphere-free-torsion'), (ROBOT2, 'free')])
def test_edge_poses_are_the_poses_of_the_samples_the_edge_check_takes(cfg, kind):
    """The same samples as connects, their poses, and the steps between them within an edge."""
    constraint = constraint_variant(cfg.constraint, kind)
    m, xa, xb = _edges(cfg, constraint, seed=9, scale=0.1 if kind == 'free' else 0.6)
    p, rot, counts, (moved, turned) = m.edge_poses(xa, xb)
    lams = [_edge_lams(m, a, b) for a, b in zip(xa, xb)]
    assert len(lams) >= 5 and counts.tolist() == [len(lam) for lam in lams]
    want_p, want_tau = constraint.pose(np.concatenate(lams))
    want_rot = tilt_torsion_to_matrix(want_tau)
    np.testing.assert_allclose(p, want_p, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(rot, want_rot, rtol=0.0, atol=1e-12)
    for start, count in zip(np.cumsum(counts) - counts, counts):
        edge = slice(start, start + count)
        np.testing.assert_allclose(moved[edge][:-1],
                                   np.linalg.norm(np.diff(want_p[edge], axis=0), axis=1),
                                   rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(turned[edge][:-1],
                                   so3_distance(want_rot[edge][:-1], want_rot[edge][1:]),
                                   rtol=0.0, atol=1e-9)
        assert moved[start + count - 1] == turned[start + count - 1] == 0.0
    assert turned.max() > 0.0


def test_tilt_torsion_distance_is_the_so3_distance_of_the_angles_matrices():
    """Random pairs, pairs a hair apart and nearly half a turn apart, and broadcasting."""
    rng = np.random.default_rng(11)
    a = rng.uniform(-np.pi, np.pi, (400, 3))
    b = np.concatenate([rng.uniform(-np.pi, np.pi, (200, 3)),
                        a[200:300] + rng.normal(0.0, 1e-7, (100, 3)),
                        a[300:] + [0.0, 0.0, np.pi - 1e-6]])    # R_b = R_a Rz(pi - 1e-6)
    expected = so3_distance(tilt_torsion_to_matrix(a), tilt_torsion_to_matrix(b))
    got = kernels.tilt_torsion_distance(a, b)
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-10)
    assert got[200:300].max() < 1e-5
    np.testing.assert_allclose(got[300:], np.pi - 1e-6, atol=1e-9)
    np.testing.assert_allclose(kernels.tilt_torsion_distance(a[0], b),
                               so3_distance(tilt_torsion_to_matrix(a[0]),
                                            tilt_torsion_to_matrix(b)), rtol=0.0, atol=1e-10)
    assert np.shape(kernels.tilt_torsion_distance(a[0], b[0])) == ()


def test_compiled_step_angles_match_the_numpy_orientation():
    """The angle of each step of a rotation sequence, steps of no rotation included."""
    rng = np.random.default_rng(13)
    tau = rng.uniform(-4.0, 4.0, (2, 150, 3))
    seq = tilt_torsion_to_matrix(tau).reshape(-1, 3, 3)
    seq[1::7] = seq[0::7][:len(seq[1::7])]                # steps of no rotation at all
    steps = kernels.step_angles(seq)
    np.testing.assert_allclose(steps, so3_distance(seq[:-1], seq[1:]), rtol=0.0, atol=1e-12)
    assert np.all(steps[0::7] < 1e-7)
    assert kernels.step_angles(seq[:1]).shape == (0,)


def test_step_ratios_are_the_numpy_steps_to_the_last_bit():
    """Rotation angle and rho-scaled distance of consecutive rows over their steps, NaN kept."""
    rng = np.random.default_rng(5)
    xs = rng.normal(size=(400, 11))
    xs[:, 5:8] = rng.uniform(-np.pi, np.pi, size=(400, 3))
    xs[::7] = np.cumsum(rng.normal(scale=1e-3, size=(58, 11)), axis=0)   # small steps too
    xs[[40, 41, 200]] = np.nan
    rho, max_rotation, max_translation = 0.37, 0.01, 0.002
    turn = kernels.tilt_torsion_distance(xs[:-1, 5:8], xs[1:, 5:8]) / max_rotation
    move = np.linalg.norm(np.diff(xs[:, 1:4], axis=0), axis=1) * rho / max_translation
    got = kernels.step_ratios(xs, 5, 1, rho, max_rotation, max_translation)
    np.testing.assert_array_equal(got, np.maximum(turn, move))
    assert np.isnan(got[[39, 40, 41, 199, 200]]).all()
    assert (turn > move).any() and (move > turn).any()
    assert kernels.step_ratios(xs[:1], 5, 1, rho, max_rotation, max_translation).shape == (0,)


def test_great_circle_distance_is_the_arc_between_the_points_directions():
    rng = np.random.default_rng(12)
    center, radius = np.array([0.1, -0.2, 0.3]), 0.25
    pa, pb = center + rng.normal(size=(300, 3)), center + rng.normal(size=(300, 3))
    pb[:50] = center + 2.0 * (pa[:50] - center)           # the same direction: 0
    pb[50:100] = center - 0.5 * (pa[50:100] - center)     # opposite directions: half a turn
    na, nb = pa - center, pb - center
    angle = np.arccos(np.clip(np.sum(na * nb, -1) / np.linalg.norm(na, axis=-1)
                              / np.linalg.norm(nb, axis=-1), -1.0, 1.0))
    got = kernels.great_circle_distance(pa, pb, center, radius)
    np.testing.assert_allclose(got, radius * angle, rtol=0.0, atol=1e-7)
    np.testing.assert_allclose(got[:50], 0.0, atol=1e-12)
    np.testing.assert_allclose(got[50:100], radius * np.pi, rtol=1e-12)
    np.testing.assert_allclose(kernels.great_circle_distance(pa[0], pb, center, radius),
                               kernels.great_circle_distance(np.repeat(pa[:1], 300, 0), pb,
                                                             center, radius), rtol=1e-15)
