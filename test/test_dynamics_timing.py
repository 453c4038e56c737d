"""Time-optimal, wrench-feasible timing with TOPP-RA (planning/time_optimal.py, timing.py)."""
import dataclasses

from cable_hexapod_planner.files.params_file import load_config, read_parameters
from cable_hexapod_planner.files.params_file import shipped_config_path
from cable_hexapod_planner.files.path_document import dumps, timing_fields
from cable_hexapod_planner.model.dynamics import (evaluate_dynamic, inertial_wrench,
                                                  PlatformDynamics)
from cable_hexapod_planner.model.feasibility import evaluate
from cable_hexapod_planner.model.orientation import quaternion_to_matrix, so3_distance
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning.path_limits import (canonical_coefficients, canonical_limits,
                                                        LIMIT_NAMES, PathLimits)
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.pose_spline import angular_rates, cable_jet
from cable_hexapod_planner.planning.status import ServiceStatus, TimingStatus
from cable_hexapod_planner.planning.time_optimal import QUINTIC_TOLERANCE, time_optimal_trajectory
from cable_hexapod_planner.planning.timing import time_and_check, time_path
from cable_hexapod_planner.planning.topp_ra import path_velocities
from cable_hexapod_planner.planning.trajectory import hermite, TrajectoryLimits
from cable_hexapod_planner.planning.trajectory_check import check_trajectory
import numpy as np
import pytest
from toppra_reference import duration, toppra_velocities

ROBOT1 = load_config(shipped_config_path('robot1_slice'))
ROBOT2 = load_config(shipped_config_path('robot2_sphere'))
BODY1 = PlatformDynamics.from_parameters(read_parameters(shipped_config_path('robot1_slice')))
BODY2 = PlatformDynamics.from_parameters(read_parameters(shipped_config_path('robot2_sphere')))
#: a massless platform: only the winch limits bind
LIGHT = PlatformDynamics(1e-6, [0.0, 0.0, 0.0], np.diag([1.5e-9, 1.5e-9, 3e-9]))
SETTINGS = TrajectoryLimits.from_parameters(read_parameters(shipped_config_path('robot2_sphere')))
VMAX, AMAX = SETTINGS.speed_limit, SETTINGS.acceleration_limit
SAFETY = SETTINGS.safety


def _plan(cfg, start, goal, **settings):
    """Return the path planned between queries (names or constraint parameters)."""
    planner = Planner(cfg.robot, cfg.constraint,
                      PlannerSettings.from_mapping({**cfg.planner, **settings}))
    result = planner.plan(*(ConstraintParams(cfg.queries[w] if isinstance(w, str) else w)
                            for w in (start, goal)))
    assert result.success, result.message
    return result.path


@pytest.fixture(scope='module')
def paths():
    """Return Robot 2's q1 -> q2 (an arc) and q2 -> q3 (corners), Robot 1's q_s'' -> q_g."""
    return {'q1-q2': (ROBOT2, BODY2, _plan(ROBOT2, 'q1', 'q2')),
            'q2-q3': (ROBOT2, BODY2, _plan(ROBOT2, 'q2', 'q3')),
            'r1': (ROBOT1, BODY1, _plan(ROBOT1, 'q_s_second', 'q_g'))}


@pytest.fixture(scope='module')
def timed(paths):
    out = {}
    for name, (cfg, body, path) in paths.items():
        result = time_optimal_trajectory(cfg.robot, body, path, cfg.constraint, SETTINGS)
        assert result.ok, result.message
        out[name] = result
    return out


def _planned_tensions(cfg, body, result, t):
    """Return f, f0 and v at times t from the timing's own path and profile (analytic)."""
    s, sd, sdd = result.path_state(t)
    jet = result.spline.jet(s)
    ev = evaluate(cfg.robot, jet.p, jet.rot)
    sd2, sdd = (sd * sd)[:, None], sdd[:, None]
    w_in = inertial_wrench(body, jet.p, jet.rot, jet.w * sd[:, None], jet.dp * sdd + jet.ddp * sd2,
                           jet.w * sdd + jet.dw * sd2)
    return ev.f0 + np.linalg.solve(ev.J, w_in[..., None])[..., 0], ev.f0, ev.v


def _usage(cfg, body, result, settings=SETTINGS):
    """Return per knot the speed, acceleration and tension usage (share of the static margin)."""
    traj = result.trajectory
    speed = np.abs(traj.velocities) / settings.speed_limit
    acc = np.abs(traj.accelerations) / settings.acceleration_limit
    f, f0, v = _planned_tensions(cfg, body, result, traj.time_from_start)
    robot = cfg.robot
    static = np.concatenate([f0 - v - robot.tension_min, robot.tension_max - f0 - v], 1)
    change = np.concatenate([f0 - f, f - f0], 1)
    return speed.max(1), acc.max(1), (change / static).max(1)


# -- settings --------------------------------------------------------------------------------
@pytest.mark.parametrize('kwargs, message', [
    ({'max_speed': 0.0}, r'trajectory.max_speed must be in \(0, 100\]'),
    ({'max_speed': [0.1] * 5}, 'trajectory.max_speed must have 1 or 6 numbers, got 5'),
    ({'max_acceleration': float('inf')}, 'trajectory.max_acceleration must be finite'),
    ({'time_scaling': 'fast'}, "trajectory.time_scaling must be one of 'time_optimal', "
                               "'quasi_static'"),
    ({'safety': 0.5}, 'trajectory.safety must be in'),
    ({'knot_interval': 0.02}, r'knot_interval must be <= trajectory.smoothing_window / 4'),
    ({'start_time': -1.0}, 'trajectory.start_time must be in'),
])
def test_invalid_settings_are_refused_with_a_one_line_reason(kwargs, message):
    with pytest.raises(ValueError, match=message) as info:
        TrajectoryLimits(**{'max_speed': 0.1, 'max_acceleration': 0.5, **kwargs})
    assert '\n' not in str(info.value)


def test_settings_from_parameters_per_winch():
    limits = TrajectoryLimits.from_parameters({
        'trajectory.max_speed': [0.1, 0.1, 0.1, 0.12, 0.1, 0.1],
        'trajectory.max_acceleration': 0.5, 'trajectory.time_scaling': 'quasi_static'})
    assert limits.time_scaling == 'quasi_static'
    assert limits.speed_limit[3] == 0.12 and limits.acceleration_limit.shape == (6,)
    assert limits.max_acceleration == (0.5,) * 6


# -- the trajectory --------------------------------------------------------------------------
@pytest.mark.parametrize('name', ['q1-q2', 'q2-q3', 'r1'])
def test_published_trajectory_passes_the_independent_check(paths, timed, name):
    cfg, body, path = paths[name]
    result = timed[name]
    traj = result.trajectory
    check = check_trajectory(cfg.robot, body, traj, SETTINGS)
    assert check.ok, check.reason
    assert check.samples >= 1000 * (traj.duration - traj.time_from_start[0])
    # at rest at both ends, on the path's first and last poses
    assert traj.time_from_start[0] == SETTINGS.start_time
    for k in (0, -1):
        assert np.all(traj.velocities[k] == 0) and np.all(traj.accelerations[k] == 0)
        np.testing.assert_allclose(traj.positions[k], path.positions[k], atol=1e-12)
        assert so3_distance(traj.rotations[k], path.rotations[k]) < 1e-12
    # the timing's analytic dynamic tensions agree with the check's (finite differences of the
    # forward kinematics of the quintic lengths) to a small share of the dynamic change
    replay = check.replay
    f_check = replay.dynamic.tensions[replay.knot_index]
    f_planned, f0, _ = _planned_tensions(cfg, body, result, traj.time_from_start)
    scale = np.abs(f_planned - f0).max()
    assert scale > 0 and np.abs(f_check - f_planned).max() <= 0.02 * scale + 1e-6


@pytest.mark.parametrize('name', ['q1-q2', 'q2-q3', 'r1'])
def test_quintic_knots_follow_the_timed_path(paths, timed, name):
    """The controller's quintic through the knots vs L(s_w(t)), the IK of the timed path."""
    cfg, _, _ = paths[name]
    result = timed[name]
    traj = result.trajectory
    t = np.linspace(0.0, traj.duration + 0.05, int(4000 * traj.duration))
    s, sd, sdd = result.path_state(t)
    jet = cable_jet(cfg.robot, result.spline.jet(s))
    q_len, q_vel, q_acc = traj.sample(t)
    assert np.abs(q_len - jet.lengths).max() <= QUINTIC_TOLERANCE
    assert np.abs(q_vel - jet.dl * sd[:, None]).max() <= 1e-3 * VMAX[0]
    acc = jet.dl * sdd[:, None] + jet.ddl * (sd * sd)[:, None]
    assert np.abs(q_acc - acc).max() <= 1e-2 * AMAX[0]
    # knots: at least every knot_interval and at every verified sample passed
    assert np.diff(traj.time_from_start).max() <= SETTINGS.knot_interval * (1 + 1e-9)
    s_knots = result.path_state(traj.time_from_start)[0]
    gap = np.abs(result.spline.knots[:, None] - s_knots[None, :]).min(axis=1)
    assert gap.max() <= 1e-9


@pytest.mark.parametrize('name', ['q1-q2', 'q2-q3', 'r1'])
def test_time_optimal_is_never_slower_than_quasi_static_under_the_same_limits(paths, name):
    """The winch limits only (a massless platform): TOPP-RA beats today's timing."""
    cfg, _, path = paths[name]
    fast = time_optimal_trajectory(cfg.robot, LIGHT, path, cfg.constraint, SETTINGS)
    assert fast.ok, fast.message
    slow = time_path(cfg.robot, LIGHT, path, cfg.constraint,
                     dataclasses.replace(SETTINGS, time_scaling='quasi_static'))
    assert slow.trajectory.accelerations is None  # cubic, as today
    assert fast.trajectory.duration <= slow.trajectory.duration
    # nor slower than the unsmoothed optimum by more than the smoothing window and the reserve
    motion = fast.trajectory.duration - SETTINGS.start_time
    assert motion <= fast.stats['optimal_duration'] / (1 - 2 * SAFETY) + SETTINGS.smoothing_window


def test_with_the_platforms_mass_too_where_todays_timing_holds(paths, timed):
    """On the arc q1 -> q2 the quasi-static timing passes the dynamic check: and is slower."""
    cfg, body, path = paths['q1-q2']
    quasi = time_and_check(cfg.robot, body, path, cfg.constraint,
                           dataclasses.replace(SETTINGS, time_scaling='quasi_static'))
    assert quasi.ok, quasi.message
    assert timed['q1-q2'].trajectory.duration <= quasi.trajectory.duration


def test_todays_timing_leaves_the_tension_limits_on_the_main_leg(paths):
    """The reason for the issue: q2 -> q3 timed quasi-statically, replayed with the inertia."""
    cfg, body, path = paths['q2-q3']
    quasi = time_and_check(cfg.robot, body, path, cfg.constraint,
                           dataclasses.replace(SETTINGS, time_scaling='quasi_static'))
    assert quasi.status == ServiceStatus.TRAJECTORY_REJECTED.value and quasi.trajectory is None
    assert quasi.check.worst_limit.startswith('tension_') and quasi.check.worst_margin < 0
    assert quasi.check.worst_limit in quasi.message and 'quasi_static' in quasi.message
    timed = time_and_check(cfg.robot, body, path, cfg.constraint, SETTINGS)
    assert timed.ok and timed.check.min_tension_margin > 0


def test_every_limit_is_touched_on_an_optimal_trajectory(paths, timed):
    """
    Check that speed, acceleration and tension limits are each active somewhere.

    Speed and acceleration on the arc q1 -> q2; the tension margins on Robot 1 (its path has
    millinewtons of margin) and on a 6 kg platform: each reaches its limit within 2 x safety
    somewhere, and none exceeds it (the check passed above).
    """
    cfg, body, path = paths['q1-q2']
    speed, acc, tension = _usage(cfg, body, timed['q1-q2'])
    assert speed.max() >= 1 - 2 * SAFETY and acc.max() >= 1 - 2 * SAFETY
    assert max(speed.max(), acc.max()) <= 1.0
    assert tension.max() < 0.5                  # the 0.6 kg platform has room here
    cfg1, body1, _ = paths['r1']
    assert _usage(cfg1, body1, timed['r1'])[2].max() >= 1 - 2 * SAFETY
    heavy = PlatformDynamics(6.0, [0.0, 0.0, 0.0], np.diag([1.5e-2, 1.5e-2, 3.0e-2]))
    result = time_optimal_trajectory(cfg.robot, heavy, path, cfg.constraint, SETTINGS)
    assert result.ok, result.message
    tension = _usage(cfg, heavy, result)[2]
    assert 1 - 2 * SAFETY <= tension.max() <= 1.0
    check = check_trajectory(cfg.robot, heavy, result.trajectory, SETTINGS)
    assert check.ok, check.reason
    assert result.trajectory.duration > timed['q1-q2'].trajectory.duration


def test_too_heavy_platform_is_a_typed_failure_naming_the_limit(paths):
    cfg, _, path = paths['q2-q3']
    heavy = PlatformDynamics(6e4, [0.0, 0.0, 0.0], np.diag([1.5e2, 1.5e2, 3e2]))
    timed = time_and_check(cfg.robot, heavy, path, cfg.constraint, SETTINGS)
    assert timed.status == TimingStatus.TIMING_TOO_SLOW.value
    assert timed.trajectory is None and timed.check is None
    result = timed.timing
    assert result.limiting_constraint.startswith('tension_')
    assert 0.0 < result.path_parameter < 10.0
    assert 'max_duration' in timed.message and result.limiting_constraint in timed.message
    assert timed.values()['limiting_constraint'] == result.limiting_constraint


def test_statically_infeasible_path_is_a_typed_failure(paths):
    """A path the limits forbid even at rest (f_min raised above its tensions' envelope)."""
    cfg, body, path = paths['q2-q3']
    robot = dataclasses.replace(cfg.robot, tension_min=np.full(6, 0.3))
    result = time_optimal_trajectory(robot, body, path, cfg.constraint, SETTINGS)
    assert result.status is TimingStatus.TIMING_INFEASIBLE and result.trajectory is None
    assert result.limiting_constraint.startswith('tension_low[')
    assert 'violated at rest' in result.message


def test_a_path_outside_the_corridor_is_refused(paths):
    cfg, body, path = paths['q2-q3']
    tight = dataclasses.replace(SETTINGS, corridor_translation=1e-6, corridor_rotation=1e-6)
    result = time_optimal_trajectory(cfg.robot, body, path, cfg.constraint, tight)
    assert result.status is TimingStatus.TIMING_OUTSIDE_CORRIDOR and result.trajectory is None


@pytest.mark.parametrize('start, goal', [('q_g', 'q_s_prime'), ('q_s_prime', 'q_g')])
def test_an_astar_path_along_the_pole_is_timed_within_the_corridor(start, goal):
    """
    Robot 1's A* path to or from theta = 0 runs along the pole, sweeping phi at little rotation.

    The spline keeps to it: the timing is made and passes the independent check (a spline of
    the angles over the parameters' chord left the corridor by 14-33 mrad here).
    """
    limits = TrajectoryLimits.from_parameters(read_parameters(shipped_config_path('robot1_slice')))
    timed = time_and_check(ROBOT1.robot, BODY1, _plan(ROBOT1, start, goal), ROBOT1.constraint,
                           limits)
    assert timed.ok, timed.message
    dev_p, dev_r = timed.timing.stats['corridor_deviation']
    assert dev_p == 0.0 and dev_r < limits.corridor_rotation     # the slice: one position


@pytest.mark.parametrize('start, goal', [
    ([2.899487228017896, 1.5516556632668062], [0.5866428746796468, 0.6313950386720187]),
    ([-1.3523937555012349, 1.5707784091475263], [2.736094542825061, 0.9177269552238546])])
def test_a_gbf_path_through_the_spheres_pole_is_timed(start, goal):
    """
    Robot 2's Greedy Best-First paths from near the sphere's pole cross it, sweeping alpha1.

    Samples there lie 1e-10 apart beside a turn; as knots they made the spline's curvature
    ask for a 2e4 s timing (or none).  Both are timed and pass the independent check.
    """
    timed = time_and_check(ROBOT2.robot, BODY2, _plan(ROBOT2, start, goal, strategy='gbf'),
                           ROBOT2.constraint, SETTINGS)
    assert timed.ok, timed.message
    assert timed.trajectory.duration < 10.0


@pytest.mark.parametrize('step, ends_only', [(5e-3, True), (5e-7, False)])
def test_a_path_of_two_knots_is_timed(step, ends_only):
    """
    A planned jog shorter than MIN_KNOT_STEP, or any path of two samples, has two knots.

    With those as TOPP-RA's only gridpoints, one stage starting and ending at rest could not
    move (the timing said "the platform cannot move at s = 0"): the midpoint is added.
    """
    path = _plan(ROBOT2, 'q2', np.asarray(ROBOT2.queries['q2']) + [step, 0.0])
    if ends_only:
        path = dataclasses.replace(path, **{f.name: getattr(path, f.name)[[0, -1]]
                                            for f in dataclasses.fields(path)})
    timed = time_and_check(ROBOT2.robot, BODY2, path, ROBOT2.constraint, SETTINGS)
    assert timed.ok, timed.message
    assert len(timed.timing.spline.knots) == 2 and timed.timing.stats['gridpoints'] == 3
    assert 0.0 < timed.trajectory.duration < 1.0


def test_a_single_pose_is_a_hold(paths):
    cfg, body, path = paths['q1-q2']
    one = dataclasses.replace(path, **{f.name: getattr(path, f.name)[:1]
                                       for f in dataclasses.fields(path)})
    timed = time_and_check(cfg.robot, body, one, cfg.constraint, SETTINGS)
    assert timed.ok, timed.message
    assert len(timed.trajectory) == 1 and timed.trajectory.duration == SETTINGS.start_time


def test_tension_rows_equal_toppras_second_order_constraint(timed):
    """
    Compare the tension rows with toppra's own SecondOrderConstraint.

    Its inverse-dynamics function over the pose spline (toppra's own cubic spline through the
    same poses) gives the same a(s), b(s).
    """
    import toppra
    from toppra.constraint import SecondOrderConstraint

    result = timed['q2-q3']
    spline = result.spline
    robot = ROBOT2.robot
    pose_path = toppra.SplineInterpolator(spline.knots, np.c_[spline.knot_positions,
                                                              spline.knot_quaternions])

    def inv_dyn(q, qd, qdd):
        omega, alpha = angular_rates(q[3:], qd[3:], qdd[3:])
        dyn = evaluate_dynamic(robot, BODY2, q[:3], quaternion_to_matrix(q[3:]), omega,
                               qdd[:3], alpha)
        return dyn.tensions - dyn.f0

    def f_of(q):
        return np.vstack([np.eye(6), -np.eye(6)])

    def g_of(q):
        ev = evaluate(robot, q[:3], quaternion_to_matrix(q[3:]))
        return np.r_[robot.tension_max - ev.f0 - ev.v, ev.f0 - ev.v - robot.tension_min]

    grid = spline.knots[::7]
    con = SecondOrderConstraint(inv_dyn, f_of, g_of, dof=7, discretization_scheme=0)
    a, b, c, _, g, _, _ = con.compute_constraint_params(pose_path, grid)
    ours = PathLimits.compute(robot, BODY2, spline, grid, SETTINGS)
    np.testing.assert_allclose(a, ours.a[:, 6:12], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(b, ours.b[:, 6:12], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(c, 0.0, atol=1e-12)
    np.testing.assert_allclose(g[:, :6], ours.bound[:, 6:12], rtol=1e-10)


def test_canonical_rows_hold_every_fine_point_in_toppras_model(timed):
    """Stage i's rows at fine point q are the limits there under x(s) = x_i + 2 (s - s_i) u."""
    result = timed['r1']
    spline = result.spline
    knots = spline.knots
    m, n = 8, len(knots)
    fine = np.r_[(knots[:-1, None] + np.diff(knots)[:, None] * np.arange(m) / m).ravel(),
                 knots[-1]]
    rows = PathLimits.compute(ROBOT1.robot, BODY1, spline, fine, SETTINGS)
    rng = np.random.default_rng(5)
    reserve = rng.uniform(0.01, 0.2, n)
    a, b = canonical_coefficients(rows)
    c, xbound = canonical_limits(rows, reserve)
    assert a.shape == b.shape == c.shape == (n, 24 * (m + 1))
    u, x = rng.normal(size=(n, 1)), np.abs(rng.normal(size=(n, 1)))
    keep = 1.0 - reserve[np.minimum(np.arange(len(fine)) // m, n - 1)]  # of each fine point
    for q in range(m + 1):
        j = np.minimum(np.arange(n) * m + q, len(fine) - 1)   # the last stage: the end
        x_at = x + 2.0 * (fine[j] - knots)[:, None] * u
        value = rows.a[j, :24] * u + rows.b[j, :24] * x_at - keep[j, None] * rows.bound[j, :24]
        cols = slice(q * 24, (q + 1) * 24)
        np.testing.assert_allclose(a[:, cols] * u + b[:, cols] * x + c[:, cols], value,
                                   atol=1e-12)
    xmax = (keep[:, None] ** 2 * rows.bound[:, 24:] / rows.b[:, 24:]).min(axis=1)
    for i in (0, 17, n - 1):
        points = xmax[max(i - 1, 0) * m:min(i + 1, n - 1) * m + 1]
        assert xbound[i, 1] == pytest.approx(min(points.min(), 1e8))


def test_the_document_holds_the_trajectory_with_its_tensions(paths):
    cfg, body, path = paths['q1-q2']
    timed = time_and_check(cfg.robot, body, path, cfg.constraint, SETTINGS)
    doc = timing_fields(timed)
    assert doc['timing']['status'] == 'timed' and doc['check']['ok']
    traj = doc['trajectory']
    n = len(timed.trajectory)
    for key in ('time_from_start', 'cable_lengths', 'cable_speeds', 'cable_accelerations',
                'tensions', 'tension_min', 'tension_max', 'poses', 'f0',
                'quasi_static_tension_min', 'quasi_static_tension_max'):
        assert len(traj[key]) == n, key
    f, lo, hi = (np.array(traj[k]) for k in ('tensions', 'tension_min', 'tension_max'))
    np.testing.assert_allclose(hi - f, f - lo, atol=1e-12)  # f -/+ v
    lengths, _, _ = hermite(np.array(traj['time_from_start']), np.array(traj['cable_lengths']),
                            np.array(traj['cable_speeds']),
                            np.array(traj['cable_accelerations']),
                            np.array(traj['time_from_start']))
    np.testing.assert_allclose(lengths, traj['cable_lengths'], atol=1e-15)
    assert dumps(doc)  # valid JSON, no NaN


def test_peak_usage_is_the_largest_share_of_the_interpolated_rows(timed):
    """The compiled peak usage against the rows lerped in numpy, and the limit it names."""
    result = timed['r1']
    knots = result.spline.knots
    rows = PathLimits.compute(ROBOT1.robot, BODY1, result.spline, knots, SETTINGS)
    rng = np.random.default_rng(8)
    s = np.r_[rng.uniform(knots[0], knots[-1], 300), knots[:50]]
    sd, sdd = rng.uniform(0.0, 0.3, len(s)), rng.normal(0.0, 0.5, len(s))
    usage, which = rows.peak_usage(s, sd, sdd)
    at = rows.at(s)
    value = at.a * sdd[:, None] + at.b * (sd * sd)[:, None]
    share = np.where(at.bound > 0.0, value / at.bound, np.inf)
    named = np.c_[share[:, :12], np.maximum(share[:, 12:18], share[:, 18:24]),
                  np.sqrt(np.maximum(share[:, 24:], 0.0))]
    assert named.shape[1] == len(LIMIT_NAMES)
    np.testing.assert_allclose(usage, named.max(axis=1), rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(which, named.argmax(axis=1))
    exact = rows.peak_usage(knots[:50], sd[-50:], sdd[-50:])[0]   # at the rows' own s
    np.testing.assert_array_equal(exact, usage[-50:])


def _stage_rows(result, cfg, body, reserve_seed):
    spline = result.spline
    knots = spline.knots
    m = 8
    fine = np.r_[(knots[:-1, None] + np.diff(knots)[:, None] * np.arange(m) / m).ravel(),
                 knots[-1]]
    rows = PathLimits.compute(cfg.robot, body, spline, fine, SETTINGS)
    reserve = np.random.default_rng(reserve_seed).uniform(0.01, 0.2, len(knots))
    c, xbound = canonical_limits(rows, reserve)
    return rows, canonical_coefficients(rows), c, xbound


@pytest.mark.parametrize('name,reserve_seed', [('q2-q3', 6), ('r1', 9), ('q1-q2', 4)])
def test_topp_ra_gives_toppras_velocities_on_the_planned_paths(timed, name, reserve_seed):
    """
    The package's TOPP-RA against toppra 0.6.10 (seidel) on the same rows, reserves at random.

    The same duration within 1e-3 and s' within 1e-3 of its peak (toppra shrinks s'^2 by
    0.9999 per stage, and its LP tolerances let it pass the paths' near-stops at s' ~ 1e-4
    where ours stops: a few 1e-4 s), and every row holds at its stages.
    """
    cfg, body = {'q2-q3': (ROBOT2, BODY2), 'q1-q2': (ROBOT2, BODY2), 'r1': (ROBOT1, BODY1)}[name]
    rows, (a, b), c, xbound = _stage_rows(timed[name], cfg, body, reserve_seed)
    grid = rows.s[::8]
    ours = path_velocities(a, b, c, xbound[:, 1], np.diff(grid))
    theirs = toppra_velocities(a, b, c, xbound[:, 1], grid)
    assert ours is not None and np.all(np.isfinite(theirs)) and ours.max() > 0.0
    assert duration(grid, ours) == pytest.approx(duration(grid, theirs), rel=1e-3)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-3 * ours.max())
    x = ours * ours
    u = np.diff(x) / (2.0 * np.diff(grid))
    value = a[:-1] * u[:, None] + b[:-1] * x[:-1, None] + c[:-1]
    scale = np.abs(a[:-1] * u[:, None]) + np.abs(b[:-1] * x[:-1, None]) + np.abs(c[:-1])
    assert np.all(value <= 1e-6 * scale) and np.all(x <= xbound[:, 1] * (1 + 1e-12))
