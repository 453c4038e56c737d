"""The independent check of a timed trajectory before anything moves (trajectory_check.py)."""
import dataclasses

from cable_hexapod_planner.files.params_file import load_config, read_parameters
from cable_hexapod_planner.files.params_file import shipped_config_path
from cable_hexapod_planner.model.dynamics import evaluate_dynamic, PlatformDynamics
from cable_hexapod_planner.model.feasibility import evaluate, MARGIN_NAMES, margin_widths
from cable_hexapod_planner.model.orientation import so3_distance, tilt_torsion_to_matrix
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.time_optimal import time_optimal_trajectory
from cable_hexapod_planner.planning.trajectory import hermite, time_cable_path
from cable_hexapod_planner.planning.trajectory import TrajectoryLimits
from cable_hexapod_planner.planning.trajectory_check import (check_trajectory,
                                                             forward_kinematics,
                                                             MIN_SAMPLES_PER_INTERVAL,
                                                             platform_motion, replay,
                                                             sample_times, SampleMargins)
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

ROBOT2 = load_config(shipped_config_path('robot2_sphere'))
BODY2 = PlatformDynamics.from_parameters(read_parameters(shipped_config_path('robot2_sphere')))
SETTINGS = TrajectoryLimits(max_speed=0.1, max_acceleration=0.5)
VMAX, AMAX = SETTINGS.speed_limit, SETTINGS.acceleration_limit


@pytest.fixture(scope='module')
def timed():
    planner = Planner(ROBOT2.robot, ROBOT2.constraint,
                      PlannerSettings.from_mapping(ROBOT2.planner))
    result = planner.plan(ConstraintParams(ROBOT2.queries['q1']),
                          ConstraintParams(ROBOT2.queries['q2']))
    assert result.success
    timing = time_optimal_trajectory(ROBOT2.robot, BODY2, result.path, ROBOT2.constraint,
                                     SETTINGS)
    assert timing.ok, timing.message
    return result.path, timing


def test_hermite_reproduces_quintics_and_cubics_exactly():
    rng = np.random.default_rng(0)
    t = np.array([0.2, 0.5, 0.65, 1.1])
    coef = rng.normal(size=(6, 2))  # two "cables"

    def f(x, d):
        return sum(coef[k] * np.prod(np.arange(k, k - d, -1)) * x[:, None] ** (k - d)
                   for k in range(d, 6))

    x = np.linspace(0.2, 1.1, 97)
    out = hermite(t, f(t, 0), f(t, 1), f(t, 2), x)
    for d in range(3):
        np.testing.assert_allclose(out[d], f(x, d), rtol=1e-9, atol=1e-9)
    coef[4:] = 0.0  # a cubic: without accelerations the cubic Hermite is exact
    out = hermite(t, f(t, 0), f(t, 1), None, x)
    np.testing.assert_allclose(out[0], f(x, 0), rtol=1e-10, atol=1e-12)
    held = hermite(t, f(t, 0), f(t, 1), f(t, 2), np.array([0.0, 2.0]))
    np.testing.assert_allclose(held[0], f(t[[0, -1]], 0))
    assert not np.any(held[1]) and not np.any(held[2])


def test_forward_kinematics_inverts_the_inverse_kinematics():
    rng = np.random.default_rng(1)
    p0, tau0 = ROBOT2.query_pose('q2')
    tau = tau0 + rng.normal(scale=0.05, size=(30, 3))
    p = p0 + rng.normal(scale=0.005, size=(30, 3))
    rot = tilt_torsion_to_matrix(tau)
    lengths = evaluate(ROBOT2.robot, p, rot).lengths
    guess = Rotation.from_rotvec(rng.normal(scale=0.01, size=(30, 3))).as_matrix() @ rot
    p_fk, rot_fk, res = forward_kinematics(ROBOT2.robot, lengths, p + 0.002, guess)
    assert res.max() < 1e-12
    np.testing.assert_allclose(p_fk, p, atol=1e-10)
    assert so3_distance(rot_fk, rot).max() < 1e-9


def test_forward_kinematics_never_reports_an_impossible_length_set_as_reached():
    """Lengths no pose can take, or a start at no pose, leave a residual or NaN (not 0)."""
    p0, tau0 = ROBOT2.query_pose('q2')
    rot = np.repeat(tilt_torsion_to_matrix(tau0)[None], 3, axis=0)
    p = np.repeat(p0[None], 3, axis=0)
    lengths = evaluate(ROBOT2.robot, p, rot).lengths
    lengths[1] *= 0.01                       # every cable a hundredth of its length
    p[2] = np.nan
    p_fk, rot_fk, res = forward_kinematics(ROBOT2.robot, lengths, p, rot)
    assert res[0] < 1e-12 and np.allclose(p_fk[0], p0, atol=1e-10)
    assert res[1] > 1e-6 and np.isnan(res[2]) and np.all(np.isnan(p_fk[2]))


def test_the_cable_rates_at_an_undefined_pose_give_nan_and_leave_the_others():
    p0, tau0 = ROBOT2.query_pose('q2')
    p = np.repeat(p0[None], 3, axis=0)
    rot = np.repeat(tilt_torsion_to_matrix(tau0)[None], 3, axis=0)
    rot[1] = np.nan
    speeds = np.full((3, 6), 0.01)
    motion = platform_motion(ROBOT2.robot, p, rot, speeds, np.zeros((3, 6)))
    for value in motion:
        assert np.all(np.isnan(value[1])) and np.all(np.isfinite(value[[0, 2]]))
        np.testing.assert_array_equal(value[0], value[2])


def test_the_cable_rates_give_back_a_known_motion():
    """
    Invert the cable-rate kinematics of a known motion.

    p = p0 + v t + a t^2 / 2 and a rotation about a fixed axis with constant alpha: the cable
    speeds and accelerations (by central differences of the inverse kinematics) give back
    omega, p'' and alpha.
    """
    p0, tau0 = ROBOT2.query_pose('q2')
    r0 = tilt_torsion_to_matrix(tau0)
    v, a = np.array([0.01, -0.02, 0.005]), np.array([0.1, 0.05, -0.2])
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    w0, alpha = 0.3, 2.0

    def pose(t):
        p = p0 + v * t + 0.5 * a * t ** 2
        return p, Rotation.from_rotvec((w0 * t + 0.5 * alpha * t ** 2) * axis).as_matrix() @ r0

    t, h = np.linspace(0.0, 0.2, 9), 1e-4
    lengths = [evaluate(ROBOT2.robot, *zip(*[pose(x + dx) for x in t])).lengths
               for dx in (-h, 0.0, h)]
    speeds = (lengths[2] - lengths[0]) / (2 * h)
    accelerations = (lengths[2] - 2 * lengths[1] + lengths[0]) / h ** 2
    p, rot = (np.array(x) for x in zip(*[pose(x) for x in t]))
    omega, p_ddot, alp = platform_motion(ROBOT2.robot, p, rot, speeds, accelerations)
    np.testing.assert_allclose(omega, (w0 + alpha * t[:, None]) * axis, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(p_ddot, np.broadcast_to(a, p_ddot.shape), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(alp, np.broadcast_to(alpha * axis, alp.shape), rtol=1e-4,
                               atol=1e-4)


def test_sampling_is_at_least_1khz_and_between_every_two_knots():
    knots = np.array([0.1, 0.1005, 0.2, 0.9])
    ts = sample_times(knots, 1000.0)
    assert np.isin(knots, ts).all()
    assert np.diff(ts).max() <= 1e-3 + 1e-12
    counts = np.histogram(ts[:-1], bins=knots)[0]
    assert counts.min() >= MIN_SAMPLES_PER_INTERVAL


def test_a_valid_trajectory_passes_and_a_slow_rate_is_refused(timed):
    _, timing = timed
    check = check_trajectory(ROBOT2.robot, BODY2, timing.trajectory, SETTINGS)
    assert check.ok, check.reason
    assert check.max_ik_error < 1e-6 and check.peak_speed <= VMAX.max()
    with pytest.raises(ValueError, match='>= 1000 Hz'):
        check_trajectory(ROBOT2.robot, BODY2, timing.trajectory, SETTINGS, rate=500.0)


def test_a_faster_replay_is_rejected_at_the_winch_that_oversteps(timed):
    """
    Compress time by 10 %: speeds x 1.11, accelerations x 1.23.

    The worst sample is where the compressed quintic (computed here by its own scaling law) is
    the most over.
    """
    _, timing = timed
    traj = timing.trajectory
    c = 0.9
    fast = dataclasses.replace(traj, time_from_start=traj.time_from_start * c,
                               velocities=traj.velocities / c,
                               accelerations=traj.accelerations / c ** 2)
    check = check_trajectory(ROBOT2.robot, BODY2, fast, SETTINGS)
    assert not check.ok
    t = np.linspace(fast.time_from_start[0], fast.time_from_start[-1], 20001)
    _, vel, acc = hermite(traj.time_from_start, traj.lengths, traj.velocities,
                          traj.accelerations, t / c)
    over = np.concatenate([np.abs(vel / c) / VMAX, np.abs(acc / c ** 2) / AMAX], axis=1)
    k, j = np.unravel_index(np.argmax(over), over.shape)
    kind = 'speed' if j < 6 else 'acceleration'
    assert check.worst_limit == f'{kind}[{j % 6 + 1}]' and check.worst_cable == j % 6 + 1
    assert check.worst_time == pytest.approx(t[k], abs=2e-3)
    assert kind in check.reason and f't = {check.worst_time:.4f}' in check.reason


def test_a_heavier_platform_than_planned_for_is_rejected_where_its_margin_is_smallest(timed):
    """The dynamic tensions: checked with 40 kg what was timed for 0.6 kg."""
    _, timing = timed
    traj = timing.trajectory
    heavy = PlatformDynamics(40.0, [0.0, 0.0, 0.0], np.diag([1e-1, 1e-1, 2e-1]))
    check = check_trajectory(ROBOT2.robot, heavy, traj, SETTINGS)
    assert not check.ok and check.worst_limit.startswith('tension_')
    # where: the timing's own path derivatives at dense times, evaluated with 40 kg
    t = np.linspace(traj.time_from_start[0], traj.time_from_start[-1], 4001)
    s, sd, sdd = timing.path_state(t)
    jet = timing.spline.jet(s)
    dyn = evaluate_dynamic(ROBOT2.robot, heavy, jet.p, jet.rot, jet.w * sd[:, None],
                           jet.dp * sdd[:, None] + jet.ddp * (sd * sd)[:, None],
                           jet.w * sdd[:, None] + jet.dw * (sd * sd)[:, None])
    rel = dyn.margins / margin_widths(ROBOT2.robot)
    k, j = np.unravel_index(np.argmin(rel), rel.shape)
    assert check.worst_limit == MARGIN_NAMES[j]
    assert check.worst_time == pytest.approx(t[k], abs=5e-3)
    assert check.worst_margin == pytest.approx(dyn.margins[k, j], rel=0.05)


def test_tampered_knots_are_rejected_with_the_knot_named(timed):
    _, timing = timed
    traj = timing.trajectory
    lengths = traj.lengths.copy()
    lengths[40, 2] += 1e-6
    check = check_trajectory(ROBOT2.robot, BODY2, dataclasses.replace(traj, lengths=lengths),
                             SETTINGS)
    assert not check.ok and 'knot 40' in check.reason and 'cable 3' in check.reason
    vel = traj.velocities.copy()
    vel[-1, 0] = 1e-3
    assert 'not at rest' in check_trajectory(
        ROBOT2.robot, BODY2, dataclasses.replace(traj, velocities=vel), SETTINGS).reason
    times = traj.time_from_start.copy()
    times[10] = times[9]
    assert 'strictly increasing' in check_trajectory(
        ROBOT2.robot, BODY2, dataclasses.replace(traj, time_from_start=times), SETTINGS).reason
    assert 'not > 0' in check_trajectory(
        ROBOT2.robot, BODY2, dataclasses.replace(traj, time_from_start=traj.time_from_start
                                                 - traj.time_from_start[0]), SETTINGS).reason
    nan = np.full_like(traj.velocities, np.nan)
    assert 'non-finite' in check_trajectory(
        ROBOT2.robot, BODY2, dataclasses.replace(traj, velocities=nan), SETTINGS).reason


def test_an_acceleration_spike_between_knots_is_found(timed):
    """A knot acceleration beyond the limit on one winch: the check names it at that knot."""
    _, timing = timed
    traj = timing.trajectory
    acc = traj.accelerations.copy()
    k = len(traj) // 2
    acc[k, 4] = 1.3 * AMAX[4]
    check = check_trajectory(ROBOT2.robot, BODY2, dataclasses.replace(traj, accelerations=acc),
                             SETTINGS)
    assert not check.ok and check.worst_limit == 'acceleration[5]'
    assert check.worst_time == pytest.approx(traj.time_from_start[k], abs=1e-3)
    assert check.worst_margin == pytest.approx(-0.3 * AMAX[4], rel=0.02)


@pytest.mark.parametrize('limit, change, name', [
    ('tension_min', 1.0, 'tension_low'), ('length_max', None, 'length_high')])
def test_each_model_limit_is_checked_in_motion(timed, limit, change, name):
    """Limits the trajectory was not timed for: a tension floor raised, a length ceiling."""
    _, timing = timed
    traj = timing.trajectory
    robot = ROBOT2.robot
    value = (getattr(robot, limit) + change if change is not None
             else np.full(6, traj.lengths.max() - 1e-3))
    check = check_trajectory(dataclasses.replace(robot, **{limit: value}), BODY2, traj,
                             SETTINGS)
    assert not check.ok and check.worst_limit.startswith(name), check.reason


def test_extra_checks_take_part_in_the_worst_sample(timed):
    """A further family of limits (here made-up bounds on the platform's height)."""
    _, timing = timed
    traj = timing.trajectory

    high, low = traj.positions[:, 2].max() + 1e-3, traj.positions[:, 2].min() + 1e-3

    def ceiling(robot, smp):
        return SampleMargins(('ceiling',), (high - smp.positions[:, 2])[:, None],
                             np.array([0.1]))

    assert check_trajectory(ROBOT2.robot, BODY2, traj, SETTINGS, extra_checks=[ceiling]).ok

    def floor(robot, smp):
        return SampleMargins(('floor',), (smp.positions[:, 2] - low)[:, None], np.array([0.1]))

    check = check_trajectory(ROBOT2.robot, BODY2, traj, SETTINGS, extra_checks=[floor])
    assert not check.ok and check.worst_limit == 'floor' and check.worst_cable == 0
    k = int(np.argmin(check.replay.positions[:, 2]))
    assert check.worst_time == pytest.approx(check.replay.times[k])
    assert 'floor violated at t =' in check.reason


def test_todays_quasi_static_timing_is_replayed_with_the_inertial_wrench(timed):
    """
    Check a quasi-static (cubic, no accelerations) trajectory as it is executed.

    Its tensions in motion differ from the quasi-static ones.
    """
    path, _ = timed
    quasi = time_cable_path(path, SETTINGS)
    assert quasi.accelerations is None
    smp = replay(ROBOT2.robot, BODY2, quasi)
    assert np.abs(smp.dynamic.tensions - smp.dynamic.f0).max() > 1e-3
    check = check_trajectory(ROBOT2.robot, BODY2, quasi, SETTINGS)
    assert check.samples == len(smp.times) and check.ok, check.reason
    assert check.peak_speed <= 0.1 * (1 + 1e-9)
    # the cubic's speeds are the derivative of its lengths (own check of hermite's cubic)
    num = np.gradient(smp.lengths, smp.times, axis=0)
    assert np.abs(num - smp.speeds)[5:-5].max() < 2e-3
    # the poses the cables impose have these lengths
    np.testing.assert_allclose(evaluate(ROBOT2.robot, smp.positions, smp.rotations).lengths,
                               smp.lengths, atol=1e-11)
