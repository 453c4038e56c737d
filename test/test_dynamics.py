"""
The platform's rigid-body model and the dynamic tensions (model/dynamics.py, pose_spline.py).

Closed forms (vertical translation, rotation about a principal axis, steady spin), Newton-Euler
with the cable forces summed one by one (not through J), and finite differences of every
analytic derivative.
"""
from cable_hexapod_planner.files.params_file import load_config, read_parameters
from cable_hexapod_planner.files.params_file import shipped_config_path
from cable_hexapod_planner.model.dynamics import (evaluate_dynamic, inertial_wrench,
                                                  PlatformDynamics, weight_mismatch)
from cable_hexapod_planner.model.dynamics_kernels import motion_tensions, path_tensions
from cable_hexapod_planner.model.feasibility import evaluate
from cable_hexapod_planner.model.orientation import (quaternion_to_matrix, so3_distance,
                                                     tilt_torsion_to_matrix)
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.model.robot import ModelError
from cable_hexapod_planner.planning.cable_path import CablePath
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.pose_spline import (angular_rates, cable_jet,
                                                        PoseJet, PoseSpline)
import numpy as np
import pytest

ROBOT1 = load_config(shipped_config_path('robot1_slice'))
ROBOT2 = load_config(shipped_config_path('robot2_sphere'))
#: Robot 2 (Sec. V-B): 0.6 kg with its centre of mass at P, the shipped config's body
BODY2 = PlatformDynamics.from_parameters(read_parameters(shipped_config_path('robot2_sphere')))
#: an off-centre, non-diagonal body (to exercise every term)
SKEWED = PlatformDynamics(0.8, [0.01, -0.02, 0.03],
                          np.array([[2e-3, 1e-4, -2e-4], [1e-4, 3e-3, 3e-4],
                                    [-2e-4, 3e-4, 4e-3]]))


def _rotvec(rot):
    """Return the rotation vectors log(R) (..., 3) of small rotations."""
    axis = np.stack([rot[..., 2, 1] - rot[..., 1, 2], rot[..., 0, 2] - rot[..., 2, 0],
                     rot[..., 1, 0] - rot[..., 0, 1]], -1)
    angle = so3_distance(np.eye(3), rot)
    return axis * (0.5 * np.where(angle > 1e-12, angle / np.sin(np.maximum(angle, 1e-12)),
                                  1.0))[..., None]


def _pose(cfg, name):
    p, tau = cfg.query_pose(name)
    return p, tilt_torsion_to_matrix(tau)


# -- validation ---------------------------------------------------------------------------
@pytest.mark.parametrize('kwargs, message', [
    ({'mass': 0.0}, 'dynamics.mass must be > 0'),
    ({'mass': float('nan')}, 'dynamics.mass must be finite'),
    ({'mass': 'heavy'}, 'dynamics.mass must be numeric'),
    ({'center_of_mass': [0.0, 0.0]}, 'dynamics.center_of_mass must have 3 numbers, got 2'),
    ({'inertia': np.eye(3).ravel()[:8]}, 'dynamics.inertia must have 9 numbers, got 8'),
    ({'inertia': [[1e-3, 1e-4, 0], [0, 1e-3, 0], [0, 0, 1e-3]]}, 'must be symmetric'),
    ({'inertia': np.diag([1e-3, -1e-3, 1e-3])}, 'must be positive definite'),
    ({'inertia': np.diag([1e-3, 1e-3, 3e-3])}, "is not a rigid body's"),
])
def test_invalid_dynamics_are_refused_with_a_one_line_reason(kwargs, message):
    args = {'mass': 0.6, 'center_of_mass': [0.0, 0.0, 0.0], 'inertia': np.diag([1e-3] * 3)}
    args.update(kwargs)
    with pytest.raises(ModelError, match=message) as info:
        PlatformDynamics(**args)
    assert '\n' not in str(info.value)


def test_dynamics_from_flat_parameters_and_the_shipped_configs():
    params = {'dynamics.mass': 0.6, 'dynamics.center_of_mass': [0.0, 0.0, 0.0],
              'dynamics.inertia': [1.5e-3, 0, 0, 0, 1.5e-3, 0, 0, 0, 3e-3]}
    body = PlatformDynamics.from_parameters(params)
    np.testing.assert_array_equal(body.inertia, np.diag([1.5e-3, 1.5e-3, 3e-3]))
    assert body.mass == BODY2.mass and np.array_equal(body.inertia, BODY2.inertia)
    with pytest.raises(ModelError, match='missing parameter dynamics.inertia'):
        PlatformDynamics.from_parameters({k: v for k, v in params.items() if 'inertia' not in k})
    # both shipped robots carry a body whose weight is K's centre (Sec. V: 0.6 kg, 1 N)
    for name, cfg in (('robot1_slice', ROBOT1), ('robot2_sphere', ROBOT2)):
        shipped = PlatformDynamics.from_parameters(read_parameters(shipped_config_path(name)))
        assert weight_mismatch(shipped, cfg.robot.ellipsoid) == '', name


def test_weight_mismatch_compares_with_the_wrench_centre():
    assert weight_mismatch(BODY2, ROBOT2.robot.ellipsoid, gravity=9.81) == ''
    heavy = PlatformDynamics(6.0, [0, 0, 0], np.eye(3) * 1e-3)
    assert 'weighs' in weight_mismatch(heavy, ROBOT2.robot.ellipsoid)
    off = PlatformDynamics(1.0 / 9.81, [0, 0, 0], 4e-6 * np.eye(3))
    assert 'center_of_mass' in weight_mismatch(off, ROBOT1.robot.ellipsoid, gravity=9.81)


# -- closed forms --------------------------------------------------------------------------
@pytest.mark.parametrize('body', [BODY2, SKEWED], ids=['robot2', 'skewed'])
def test_vertical_translation_changes_the_tensions_by_J_inverse_of_m_a(body):
    """Pure translation: w_in = -[m a; r_c x m a], so f - f0 = -J^-1 [m a; r_c x m a]."""
    robot = ROBOT2.robot
    p, rot = _pose(ROBOT2, 'q2')
    zero = np.zeros(3)
    for a_z in (-2.0, 0.5, 3.0):  # z points down: a_z < 0 accelerates the platform upwards
        acc = np.array([0.0, 0.0, a_z])
        dyn = evaluate_dynamic(robot, body, p, rot, zero, acc, zero)
        r_c = p + rot @ body.center_of_mass
        expected = -np.linalg.solve(dyn.J, np.r_[body.mass * acc,
                                                 np.cross(r_c, body.mass * acc)])
        np.testing.assert_allclose(dyn.tensions - dyn.f0, expected, rtol=1e-10, atol=1e-12)
        # accelerating upwards (against gravity, -z) needs more vertical pull than hanging still
        vertical = (dyn.tensions - dyn.f0) @ evaluate(robot, p, rot).unit_vectors[:, 2]
        assert vertical == pytest.approx(-body.mass * a_z, rel=1e-9)
        np.testing.assert_array_equal(dyn.v, evaluate(robot, p, rot).v)  # K is unchanged


@pytest.mark.parametrize('axis', [0, 1, 2])
def test_rotation_about_a_principal_axis_through_the_com_needs_I_alpha(axis):
    """COM still, omega = 0, alpha along principal axis e: no force, moment -I_e alpha R e."""
    body = PlatformDynamics(0.6, [0.01, 0.02, -0.03], np.diag([1.5e-3, 2.0e-3, 3.0e-3]))
    p, rot = _pose(ROBOT2, 'q3')
    alpha = 4.0 * rot[:, axis]
    rc = rot @ body.center_of_mass
    acc_p = -np.cross(alpha, rc)  # keeps the centre of mass still
    w = inertial_wrench(body, p, rot, np.zeros(3), acc_p, alpha)
    np.testing.assert_allclose(w[:3], 0.0, atol=1e-15)
    moment_com = w[3:] - np.cross(p + rc, w[:3])
    np.testing.assert_allclose(moment_com, -body.inertia[axis, axis] * alpha, rtol=1e-12)
    # and the tensions change by J^-1 of that pure moment
    dyn = evaluate_dynamic(ROBOT2.robot, body, p, rot, np.zeros(3), acc_p, alpha)
    np.testing.assert_allclose(dyn.J @ (dyn.tensions - dyn.f0), w, atol=1e-12)


def test_steady_spin_gyroscopic_moment():
    """Spin at omega = w0 (e_x + e_z) / sqrt 2 in the body: moment -w0^2 (I1 - I3) R e_y / 2."""
    i1, i2, i3 = 1.5e-3, 2.0e-3, 3.5e-3
    body = PlatformDynamics(0.6, [0.0, 0.0, 0.0], np.diag([i1, i2, i3]))
    p, rot = _pose(ROBOT2, 'q2')
    w0 = 3.0
    omega = rot @ (w0 * np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0))
    w = inertial_wrench(body, p, rot, omega, np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(w[:3], 0.0, atol=1e-15)
    np.testing.assert_allclose(w[3:], -0.5 * w0 ** 2 * (i1 - i3) * rot[:, 1], rtol=1e-12)
    spin = inertial_wrench(body, p, rot, w0 * rot[:, 2], np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(spin, 0.0, atol=1e-15)  # about a principal axis: none


def test_newton_euler_with_the_cable_forces_summed_one_by_one():
    """sum(-f_i u_i) + F0 = m a_c and the moments about the COM = I alpha + omega x I omega."""
    robot = ROBOT1.robot
    rng = np.random.default_rng(3)
    p, rot = _pose(ROBOT1, 'q_g')
    omega, acc, alpha = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    dyn = evaluate_dynamic(robot, SKEWED, p, rot, omega, acc, alpha)
    u = evaluate(robot, p, rot).unit_vectors
    forces = -dyn.tensions[:, None] * u                      # cable i pulls B_i towards A_i
    anchors = p + robot.platform_anchors @ rot.T              # B_i, on each cable's line
    w0 = robot.ellipsoid.center
    r_m = robot.ellipsoid.load_position(p, rot)
    rc = p + rot @ SKEWED.center_of_mass
    a_c = acc + np.cross(alpha, rc - p) + np.cross(omega, np.cross(omega, rc - p))
    np.testing.assert_allclose(forces.sum(0) + w0[:3], SKEWED.mass * a_c, rtol=1e-9, atol=1e-12)
    moment_com = np.cross(anchors - rc, forces).sum(0) + w0[3:] + np.cross(r_m - rc, w0[:3])
    inertia = rot @ SKEWED.inertia @ rot.T
    np.testing.assert_allclose(moment_com, inertia @ alpha + np.cross(omega, inertia @ omega),
                               rtol=1e-8, atol=1e-12)


def test_compiled_path_tensions_are_the_numpy_model_linear_in_s_ddot_and_s_dot_squared():
    """f0 + fa s'' + fb s'^2 of the kernel = J^-1 (w0 + w_in) of the numpy model, any motion."""
    rng = np.random.default_rng(2)
    robot = ROBOT2.robot
    p, rot = _pose(ROBOT2, 'q3')
    dp, ddp, w, dw = (rng.normal(size=(1, 3)) for _ in range(4))
    got = path_tensions(robot, SKEWED, p[None], rot[None], dp, ddp, w, dw)
    ev = evaluate(robot, p, rot)
    np.testing.assert_allclose(got.f0[0], ev.f0, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got.v[0], ev.v, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got.lengths[0], ev.lengths, rtol=1e-14)
    jet = PoseJet(np.zeros(1), p[None], rot[None], dp, ddp, w, dw)
    cables = cable_jet(robot, jet)
    np.testing.assert_allclose(got.dl, cables.dl, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(got.ddl, cables.ddl, rtol=1e-12, atol=1e-12)
    for sd, sdd in ((0.3, -1.2), (2.0, 0.5), (0.0, 3.0)):
        direct = inertial_wrench(SKEWED, p, rot, w[0] * sd, dp[0] * sdd + ddp[0] * sd ** 2,
                                 w[0] * sdd + dw[0] * sd ** 2)
        np.testing.assert_allclose(ev.J @ (got.fa[0] * sdd + got.fb[0] * sd ** 2), direct,
                                   rtol=1e-10, atol=1e-12)


def test_compiled_path_tensions_refuse_a_jacobian_they_cannot_factor():
    p, rot = _pose(ROBOT2, 'q3')
    p = np.stack([p, np.full(3, np.nan)])
    with pytest.raises(ModelError, match='singular'):
        path_tensions(ROBOT2.robot, SKEWED, p, np.stack([rot, rot]), *(np.zeros((2, 3)),) * 4)


@pytest.mark.parametrize('cfg,body', [(ROBOT1, SKEWED), (ROBOT2, BODY2), (ROBOT2, SKEWED)])
def test_compiled_motion_tensions_are_the_numpy_model(cfg, body):
    """Every field of evaluate_dynamic at poses in motion, and a pose J cannot be factored at."""
    rng = np.random.default_rng(4)
    names = sorted(cfg.queries)
    n = 40
    poses = [_pose(cfg, names[k % len(names)]) for k in range(n)]
    p = np.array([q[0] for q in poses]) + rng.normal(scale=0.01, size=(n, 3))
    rot = np.array([q[1] for q in poses]) @ tilt_torsion_to_matrix(
        rng.normal(scale=0.02, size=(n, 3)))
    p[7] = np.nan                                                  # nothing to factor
    omega, acc, alpha = (rng.normal(size=(n, 3)) for _ in range(3))
    got = motion_tensions(cfg.robot, body, p, rot, omega, acc, alpha)
    want = evaluate_dynamic(cfg.robot, body, p, rot, omega, acc, alpha)
    assert not got.nonsingular[7] and got.nonsingular.sum() == n - 1
    np.testing.assert_array_equal(got.nonsingular, want.nonsingular)
    for name in ('lengths', 'J', 'det_J', 'wrench', 'f0', 'v', 'tensions', 'margins'):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=1e-11,
                                   atol=1e-11, err_msg=name)
    assert np.all(got.margins[7, :12] == -np.inf)


# -- derivatives along the path, by finite differences --------------------------------------
@pytest.fixture(scope='module')
def spline():
    """Return the spline through a planned q2 -> q3 path of Robot 2 (corners included)."""
    planner = Planner(ROBOT2.robot, ROBOT2.constraint,
                      PlannerSettings.from_mapping(ROBOT2.planner))
    result = planner.plan(ConstraintParams(ROBOT2.queries['q2']),
                          ConstraintParams(ROBOT2.queries['q3']))
    assert result.success
    sp = PoseSpline.from_cable_path(result.path, ROBOT2.constraint,
                                    ROBOT2.robot.platform_radius)
    return sp, result.path


def test_spline_passes_through_the_verified_samples_and_stays_in_the_corridor(spline):
    sp, path = spline
    p, rot = sp.pose(sp.knots)
    np.testing.assert_allclose(p, path.positions[sp.sample_indices], atol=1e-12)
    assert so3_distance(rot, path.rotations[sp.sample_indices]).max() < 1e-12
    dev_p, dev_r = sp.deviation
    assert 0.0 < dev_p < 5e-4 and 0.0 < dev_r < 5e-3  # half the planner's step delta


def _path_along(cfg, lam):
    """Return the CablePath of a config's robot along constraint parameters lam (N, k)."""
    lam = np.asarray(lam, float)
    p, tau = cfg.constraint.pose(lam)
    rot = tilt_torsion_to_matrix(tau)
    return CablePath.from_feasibility(cfg.robot, lam, p, rot, evaluate(cfg.robot, p, rot))


@pytest.mark.parametrize('theta_end', [0.0058, 0.0])
def test_spline_follows_a_path_that_turns_phi_at_the_pole(theta_end):
    """
    Near theta = 0 a path may sweep phi at almost no rotation (an A* path of Robot 1 did).

    Steps of 7.5 mrad, then three of 0.36 rad in phi with theta -> theta_end; at theta = 0 the
    last samples are one pose.  The spline keeps to the verified path (the corridor's 5 mrad;
    a spline of the angles over the parameters' chord swung 33 mrad away) and passes through
    every sample.
    """
    approach = np.c_[1.5057 - 0.0102 * np.arange(7), 0.0664 - 0.0072 * np.arange(7)]
    sweep = np.c_[1.4445 - 0.3611 * np.arange(1, 4), np.linspace(0.0231, theta_end, 4)[1:]]
    lam = np.r_[approach, sweep, [[0.0, theta_end]]]
    path = _path_along(ROBOT1, lam)
    sp = PoseSpline.from_cable_path(path, ROBOT1.constraint, ROBOT1.robot.platform_radius)
    assert sp.deviation[0] == 0.0 and sp.deviation[1] < 1e-3
    p, rot = sp.pose(sp.knots)
    assert so3_distance(rot, path.rotations[sp.sample_indices]).max() < 1e-12
    assert (len(sp.knots) == len(lam)) == (theta_end > 0.0)   # one pose at the pole: one knot
    jet = sp.jet(np.linspace(0.0, sp.length, 200))
    assert np.all(np.isfinite(jet.w)) and np.all(np.isfinite(jet.dw))


def test_spline_through_a_sweep_beside_the_spheres_pole_is_the_one_at_the_pole():
    """
    Up a meridian to the sphere's pole, alpha1 swept there, down another: a turn of 140 deg.

    A sweep 1e-10 rad beside the pole makes steps of 2.5e-11 in the spline's s: those samples
    add no knot (as knots they make the spline ill-conditioned), so the spline is the one of the
    sweep exactly at the pole, and still within the corridor of every sample.
    """
    splines = []
    for offset in (0.0, 1e-10):
        pole = 0.5 * np.pi - offset
        lam = np.r_[np.c_[np.full(8, 2.9), np.linspace(1.53, pole, 8)],
                    np.c_[np.linspace(2.9, 2.2, 6)[1:], np.full(5, pole)],
                    np.c_[np.full(7, 2.2), np.linspace(pole, 1.53, 8)[1:]]]
        splines.append(PoseSpline.from_cable_path(_path_along(ROBOT2, lam), ROBOT2.constraint,
                                                  ROBOT2.robot.platform_radius))
    at_pole, beside = splines
    assert len(beside.knots) == len(at_pole.knots) == 15
    s = np.linspace(0.0, at_pole.length, 2000)
    np.testing.assert_allclose(beside.jet(s).ddp, at_pole.jet(s).ddp, atol=1e-6)
    assert beside.deviation[0] < 5e-4 and beside.deviation[1] < 5e-3


def test_spline_turns_through_half_a_turn_without_a_jump():
    """A turn about z from 0 to 4 rad passes the rotation angle pi, where q meets -q."""
    angle = np.linspace(0.0, 4.0, 41)
    rot = tilt_torsion_to_matrix(np.c_[0 * angle, 0 * angle, angle])
    sp = PoseSpline(angle, np.zeros((41, 3)), rot)
    assert so3_distance(sp.pose(angle)[1], rot).max() < 1e-12
    jet = sp.jet(np.linspace(0.0, 4.0, 400))
    np.testing.assert_allclose(jet.w, np.tile([0.0, 0.0, 1.0], (400, 1)), atol=1e-5)
    np.testing.assert_allclose(jet.dw, 0.0, atol=1e-4)


def test_angular_rates_of_a_quaternion_curve_match_finite_differences():
    """Check omega, omega' of R(q(s) / |q(s)|) for curves q(s) = q0 + s q1 + s^2 q2, not unit."""
    rng = np.random.default_rng(4)
    q0, q1, q2 = rng.normal(size=(3, 20, 4))

    def curve(t):
        return q0 + t * q1 + t * t * q2, q1 + 2 * t * q2, 2 * q2 + 0 * t

    t, h = 0.3, 1e-6
    w, dw = angular_rates(*curve(t))
    rp, rm = quaternion_to_matrix(curve(t + h)[0]), quaternion_to_matrix(curve(t - h)[0])
    np.testing.assert_allclose(w, _rotvec(rp @ np.swapaxes(rm, -1, -2)) / (2 * h), rtol=1e-6,
                               atol=1e-8)
    w_fd = (angular_rates(*curve(t + h))[0] - angular_rates(*curve(t - h))[0]) / (2 * h)
    np.testing.assert_allclose(dw, w_fd, rtol=1e-6, atol=1e-7)
    # scaling q changes neither: R(c q) = R(q)
    np.testing.assert_allclose(angular_rates(*(3.0 * c for c in curve(t)))[1], dw, rtol=1e-12)


def test_pose_jet_and_cable_jet_match_finite_differences(spline):
    sp, _ = spline
    s = np.linspace(0.01, sp.length - 0.01, 60)
    h = 1e-6
    jet, jp, jm = sp.jet(s), sp.jet(s + h), sp.jet(s - h)
    np.testing.assert_allclose(jet.dp, (jp.p - jm.p) / (2 * h), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(jet.ddp, (jp.dp - jm.dp) / (2 * h), rtol=1e-5, atol=1e-7)
    w_fd = _rotvec(jp.rot @ np.swapaxes(jm.rot, -1, -2)) / (2 * h)
    np.testing.assert_allclose(jet.w, w_fd, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(jet.dw, (jp.w - jm.w) / (2 * h), rtol=1e-5, atol=1e-6)
    robot = ROBOT2.robot
    mid, plus, minus = cable_jet(robot, jet), cable_jet(robot, jp), cable_jet(robot, jm)
    np.testing.assert_allclose(mid.lengths, evaluate(robot, jet.p, jet.rot).lengths, rtol=1e-14)
    np.testing.assert_allclose(mid.dl, (plus.lengths - minus.lengths) / (2 * h), rtol=1e-6,
                               atol=1e-9)
    np.testing.assert_allclose(mid.ddl, (plus.dl - minus.dl) / (2 * h), rtol=1e-5, atol=1e-7)


def test_dynamic_tensions_along_the_path_match_finite_differences_in_time(spline):
    """
    Check the path coefficients against a motion differentiated numerically in time.

    s(t) = s0 + c t^2: A s'' + B s'^2 gives the tensions of the inertial wrench of the
    accelerations differentiated in time.
    """
    sp, _ = spline
    robot = ROBOT2.robot
    t, h, c = 0.4, 1e-4, 0.8

    def s_of(tt):
        return 0.5 + c * tt ** 2

    poses = [sp.pose(s_of(tt)) for tt in (t - h, t, t + h)]
    acc = (poses[2][0] - 2 * poses[1][0] + poses[0][0]) / h ** 2
    w_minus = _rotvec(poses[1][1] @ poses[0][1].T) / h
    w_plus = _rotvec(poses[2][1] @ poses[1][1].T) / h
    omega, alpha = 0.5 * (w_minus + w_plus), (w_plus - w_minus) / h
    fd = evaluate_dynamic(robot, SKEWED, poses[1][0], poses[1][1], omega, acc, alpha)
    jet = sp.jet(np.array([s_of(t)]))
    got = path_tensions(robot, SKEWED, jet.p, jet.rot, jet.dp, jet.ddp, jet.w, jet.dw)
    f = got.f0[0] + got.fa[0] * 2 * c + got.fb[0] * (2 * c * t) ** 2
    np.testing.assert_allclose(fd.tensions, f, rtol=1e-5, atol=1e-7)
