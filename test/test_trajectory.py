"""The quasi-static timing of cable-length paths and the trajectory type (pure numpy, no ROS)."""
from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.feasibility import evaluate
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.trajectory import (cubic_peaks, time_cable_path,
                                                       time_parameterize, TimedTrajectory,
                                                       TrajectoryLimits)
import numpy as np
import pytest

V_MAX, A_MAX = 0.05, 0.2
LIMITS = TrajectoryLimits(V_MAX, A_MAX)


@pytest.fixture(scope='module')
def planned():
    """Plan a q1 -> q2 path of Robot 2 on the sphere (in well under a second)."""
    cfg = load_config(shipped_config_path('robot2_sphere'))
    planner = Planner(cfg.robot, cfg.constraint, PlannerSettings.from_mapping(cfg.planner))
    result = planner.plan(ConstraintParams(cfg.queries['q1']), ConstraintParams(cfg.queries['q2']))
    assert result.success, result.message
    return cfg, result.path


def _line(n=50, travel=0.1):
    t = np.linspace(0.0, 1.0, n)[:, None]
    return 0.4 + travel * t * np.array([1.0, -0.5, 0.3, 0.0, 0.8, -1.0])


def _curve(n=300):
    s = np.linspace(0.0, 2 * np.pi, n)[:, None]
    phase = np.arange(6)[None, :]
    wiggle = 0.002 * np.sign(np.sin(40 * s))  # corners every few samples
    return 0.4 + 0.05 * np.sin(s + phase) + wiggle


def _dense_extrema(traj, per_segment=200):
    """Peak speed and acceleration by sampling (to compare with the exact ones)."""
    t = traj.time_from_start
    samples = np.concatenate([np.linspace(a, b, per_segment, endpoint=False)
                              for a, b in zip(t[:-1], t[1:])] + [t[-1:]])
    lengths, speeds, _ = traj.sample(samples)
    acc = np.diff(speeds, axis=0) / np.diff(samples)[:, None]
    return np.abs(speeds).max(), np.abs(acc).max(), lengths


def _assert_controller_rules(traj, start_time=0.1):
    t = traj.time_from_start
    assert t[0] == pytest.approx(start_time) and t[0] > 0
    assert np.all(np.diff(t) > 0)
    assert np.all(traj.velocities[0] == 0) and np.all(traj.velocities[-1] == 0)


@pytest.mark.parametrize('lengths', [_line(), _curve()], ids=['line', 'curve_with_corners'])
def test_timing_respects_speed_and_acceleration(lengths):
    traj = time_parameterize(lengths, LIMITS)
    _assert_controller_rules(traj)
    peak_speed, peak_acceleration = cubic_peaks(traj.time_from_start, traj.lengths,
                                                traj.velocities)
    assert peak_speed <= V_MAX * (1 + 1e-9)
    assert peak_acceleration <= A_MAX * (1 + 1e-9)
    np.testing.assert_array_equal(traj.lengths, lengths)  # the knots are the path's samples
    assert traj.accelerations is None                     # cubic: the controller's own spline


def test_straight_line_is_close_to_the_trapezoid():
    lengths = _line(n=200, travel=0.2)
    traj = time_parameterize(lengths, LIMITS)
    travel = np.abs(lengths[-1] - lengths[0]).max()
    optimum = travel / V_MAX + V_MAX / A_MAX  # trapezoid of the fastest cable
    assert optimum <= traj.duration - 0.1 <= 1.5 * optimum


def test_exact_peaks_match_dense_sampling():
    traj = time_parameterize(_curve(80), LIMITS)
    peak_speed, peak_acceleration = cubic_peaks(traj.time_from_start, traj.lengths,
                                                traj.velocities)
    speed, acc, _ = _dense_extrema(traj)
    assert speed <= peak_speed * (1 + 1e-9) and speed >= 0.98 * peak_speed
    assert acc <= peak_acceleration * (1 + 1e-3) and acc >= 0.95 * peak_acceleration


def test_sample_hits_the_knots_and_holds_outside():
    traj = time_parameterize(_curve(60), LIMITS)
    lengths, speeds, _ = traj.sample(traj.time_from_start)
    np.testing.assert_allclose(lengths, traj.lengths, atol=1e-12)
    np.testing.assert_allclose(speeds[1:-1], traj.velocities[1:-1], atol=1e-9)
    np.testing.assert_array_equal(traj.sample(0.0)[0], traj.lengths[0])
    np.testing.assert_array_equal(traj.sample(traj.duration + 5)[0], traj.lengths[-1])


def test_lower_limits_mean_a_slower_trajectory():
    fast = time_parameterize(_curve(), LIMITS)
    slow = time_parameterize(_curve(), TrajectoryLimits(V_MAX / 2, A_MAX / 4))
    assert slow.duration > 1.5 * fast.duration


def test_repeated_samples_are_dropped():
    lengths = np.repeat(_line(20), 2, axis=0)
    traj = time_parameterize(lengths, LIMITS)
    assert len(traj) == 20
    _assert_controller_rules(traj)
    np.testing.assert_array_equal(traj.lengths[-1], lengths[-1])


def test_a_single_sample_is_a_hold():
    traj = time_parameterize(_line(1), TrajectoryLimits(V_MAX, A_MAX, start_time=0.5))
    assert len(traj) == 1 and traj.duration == 0.5 and not np.any(traj.velocities)


@pytest.mark.parametrize('limits, match', [
    ({'max_speed': -1.0}, 'trajectory.max_speed'),
    ({'max_acceleration': 0.0}, 'trajectory.max_acceleration'),
    ({'max_speed': float('nan')}, 'trajectory.max_speed'),
    ({'start_time': 0.0}, 'trajectory.start_time'),
])
def test_bad_limits_are_rejected_naming_the_parameter(limits, match):
    with pytest.raises(ValueError, match=match):
        TrajectoryLimits(**{'max_speed': V_MAX, 'max_acceleration': A_MAX, **limits})


@pytest.mark.parametrize('lengths, match', [
    (np.full((5, 6), np.nan), 'finite'),
    (np.zeros((5, 5)), 'shape'),
])
def test_bad_lengths_are_rejected(lengths, match):
    with pytest.raises(ValueError, match=match):
        time_parameterize(lengths, LIMITS)


def test_slowest_winch_limits_apply_to_all():
    per_winch = TrajectoryLimits([V_MAX] * 5 + [V_MAX / 2], A_MAX)
    slow = time_parameterize(_curve(), per_winch)
    assert slow.duration == pytest.approx(
        time_parameterize(_curve(), TrajectoryLimits(V_MAX / 2, A_MAX)).duration)


def test_planned_path_keeps_its_poses(planned):
    cfg, path = planned
    traj = time_cable_path(path, LIMITS)
    # the winch positions are the inverse kinematics of the poses
    ev = evaluate(cfg.robot, traj.positions, traj.rotations)
    np.testing.assert_allclose(traj.lengths, ev.lengths, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(traj.quaternions, axis=1), 1.0, atol=1e-12)
    _assert_controller_rules(traj)


def test_timed_trajectory_is_a_plain_value():
    traj = time_parameterize(_line(3), LIMITS)
    assert isinstance(traj, TimedTrajectory) and len(traj) == 3
