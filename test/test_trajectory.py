"""Timing of cable-length paths and the independent trajectory check (pure numpy, no ROS)."""
from dataclasses import replace

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.feasibility import evaluate
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.trajectory import (check_trajectory, hermite_extrema,
                                                       time_cable_path, time_parameterize,
                                                       TimedTrajectory, TrajectoryLimits)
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
    lengths, speeds = traj.sample(samples)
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
    ext = hermite_extrema(traj.time_from_start, traj.lengths, traj.velocities)
    assert ext.peak_speed <= V_MAX * (1 + 1e-9)
    assert ext.peak_acceleration <= A_MAX * (1 + 1e-9)
    np.testing.assert_array_equal(traj.lengths, lengths)  # the knots are the path's samples


def test_straight_line_is_close_to_the_trapezoid():
    lengths = _line(n=200, travel=0.2)
    traj = time_parameterize(lengths, LIMITS)
    travel = np.abs(lengths[-1] - lengths[0]).max()
    optimum = travel / V_MAX + V_MAX / A_MAX  # trapezoid of the fastest cable
    assert optimum <= traj.duration - 0.1 <= 1.5 * optimum


def test_exact_extrema_match_dense_sampling():
    traj = time_parameterize(_curve(80), LIMITS)
    ext = hermite_extrema(traj.time_from_start, traj.lengths, traj.velocities)
    speed, acc, lengths = _dense_extrema(traj)
    assert speed <= ext.peak_speed * (1 + 1e-9) and speed >= 0.98 * ext.peak_speed
    assert acc <= ext.peak_acceleration * (1 + 1e-3) and acc >= 0.95 * ext.peak_acceleration
    assert np.all(lengths.min(axis=0) >= ext.min_length - 1e-12)
    assert np.all(lengths.max(axis=0) <= ext.max_length + 1e-12)


def test_sample_hits_the_knots_and_holds_outside():
    traj = time_parameterize(_curve(60), LIMITS)
    lengths, speeds = traj.sample(traj.time_from_start)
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
    assert traj.indices[-1] == len(lengths) - 1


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


def test_planned_path_passes_the_check(planned):
    cfg, path = planned
    traj = time_cable_path(path, LIMITS)
    check = check_trajectory(cfg.robot, traj, LIMITS)
    assert check.ok, check.reason
    assert check.peak_speed <= V_MAX * (1 + 1e-9) and check.peak_acceleration <= A_MAX * (1 + 1e-9)
    assert check.min_tension_margin > 0 and check.min_length_margin > 0
    assert check.poses_checked == 2 * len(traj) - 1
    # the winch positions are the inverse kinematics of the poses
    ev = evaluate(cfg.robot, traj.positions, traj.rotations)
    np.testing.assert_allclose(traj.lengths, ev.lengths, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(traj.quaternions, axis=1), 1.0, atol=1e-12)
    _assert_controller_rules(traj)


def _modified(traj, **changes):
    return replace(traj, **changes)


def test_check_catches_each_violation(planned):
    cfg, path = planned
    robot = cfg.robot
    traj = time_cable_path(path, LIMITS)
    t = traj.time_from_start
    bad_time = t.copy()
    bad_time[5] = bad_time[4]
    bad_lengths = traj.lengths.copy()
    bad_lengths[3, 2] += 1e-4
    bad_vel = traj.velocities.copy()
    bad_vel[-1, 0] = 1e-3
    cases = {
        'faster than allowed': (robot, traj, V_MAX / 2, A_MAX, 'speed'),
        'accelerating too hard': (robot, traj, V_MAX, A_MAX / 4, 'acceleration'),
        'first point at 0': (robot, _modified(traj, time_from_start=t - t[0]), V_MAX, A_MAX,
                             '> 0'),
        'time not increasing': (robot, _modified(traj, time_from_start=bad_time), V_MAX, A_MAX,
                                'strictly increasing'),
        'lengths not the IK': (robot, _modified(traj, lengths=bad_lengths), V_MAX, A_MAX,
                               'inverse kinematics'),
        'moving at the end': (robot, _modified(traj, velocities=bad_vel), V_MAX, A_MAX,
                              'last point'),
        'tension infeasible': (replace(robot, tension_min=robot.tension_min + 1.0), traj, V_MAX,
                               A_MAX, 'wrench-feasible'),
        'length limit': (replace(robot, length_max=np.full(6, traj.lengths.max() - 1e-3)),
                         traj, V_MAX, A_MAX, 'length'),
        'NaN': (robot, _modified(traj, velocities=np.full_like(bad_vel, np.nan)), V_MAX, A_MAX,
                'non-finite'),
    }
    for name, (rob, tr, v, a, match) in cases.items():
        check = check_trajectory(rob, tr, TrajectoryLimits(v, a))
        assert not check.ok, name
        assert match in check.reason, (name, check.reason)


def test_timed_trajectory_is_a_plain_value():
    traj = time_parameterize(_line(3), LIMITS)
    assert isinstance(traj, TimedTrajectory) and len(traj) == 3
