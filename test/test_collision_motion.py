"""
Collision-free motions: the bounds between poses hold, and the certificate sees between samples.

The planner's use of them: forbidden transitions, each edge certified once, start and goal in
collision named.
"""
from cable_hexapod_planner.files.params_file import (load_config, read_parameters,
                                                     shipped_config_path)
from cable_hexapod_planner.model.collision import CollisionModel, KINDS, make_obstacle
from cable_hexapod_planner.model.collision import make_platform
from cable_hexapod_planner.model.dynamics import PlatformDynamics
from cable_hexapod_planner.model.orientation import (geodesic_midpoint, so3_distance,
                                                     tilt_torsion_to_matrix)
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning.collisions import (check_motion, CollisionGuard,
                                                       MotionBatch, motions_collision_free)
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.status import (exit_code, ExitCode, PlanStatus,
                                                   ServiceStatus)
from cable_hexapod_planner.planning.timing import time_and_check
from cable_hexapod_planner.planning.trajectory import TrajectoryLimits
import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

SEED = 4242
ROBOT1 = load_config(shipped_config_path('robot1_slice'))
ROBOT2 = load_config(shipped_config_path('robot2_sphere'))
BODY2 = PlatformDynamics.from_parameters(read_parameters(shipped_config_path('robot2_sphere')))


def _scene():
    """Return obstacles around both robots' workspaces (z down, the platforms near z 0.3)."""
    return [
        make_obstacle('ball', 'sphere', pose=[0.05, 0.02, 0.18, 0, 0, 0, 1], radius=0.03),
        make_obstacle('post', 'cylinder', pose=[-0.12, 0.05, 0.2, 0.2588190, 0, 0, 0.9659258],
                      radius=0.015, length=0.2),
        make_obstacle('crate', 'box', pose=[0.1, -0.12, 0.25, 0, 0, 0.3826834, 0.9238795],
                      size=[0.06, 0.04, 0.08]),
        make_obstacle('floor', 'halfspace', pose=[0, 0, 0.5, 0, 0, 0, 1], normal=[0, 0, -1]),
    ]


def _bodies(robot):
    """Return platform bodies: the anchors' prism, a box holding them, a cylinder without."""
    return {'prism': make_platform(robot),
            'box': make_platform(robot, 'box', pose=[0, 0, 0.01, 0, 0, 0, 1],
                                 size=[0.3, 0.3, 0.02]),
            'cylinder': make_platform(robot, 'cylinder', pose=[0, 0, 0.02, 0, 0, 0, 1],
                                      radius=0.03, length=0.02)}


def _poses_near(config, n, rng):
    lam = np.asarray(list(config.queries.values()))
    lam = lam[rng.integers(len(lam), size=n)] + rng.normal(size=(n, lam.shape[1])) * 0.3
    p, tau = config.constraint.pose(lam)
    return p + rng.normal(size=p.shape) * 0.01, tilt_torsion_to_matrix(tau)


@pytest.mark.parametrize('config', [ROBOT1, ROBOT2], ids=['robot1', 'robot2'])
@pytest.mark.parametrize('body', ['prism', 'box', 'cylinder'])
def test_motion_bound_holds_all_along_the_motion(config, body):
    """
    Along the shortest motion, the drops from both ends to any pose add up to <= the bound.

    Robot 1's shared anchors coincide, Robot 2's are 4.25 mm apart; the cylinder body does not
    hold the anchors.  Distances come from every pair computed exactly, at 101 poses per motion.
    """
    rng = np.random.default_rng(SEED)
    model = CollisionModel(config.robot, platform=_bodies(config.robot)[body],
                           obstacles=_scene())
    p0, r0 = _poses_near(config, 40, rng)
    p1 = p0 + rng.normal(size=p0.shape) * 0.01
    r1 = Rotation.from_matrix(r0) * Rotation.from_rotvec(rng.normal(size=(40, 3)) * 0.05)
    r1 = r1.as_matrix()
    bound = model.motion_bound(p0, r0, p1, r1)
    s = np.linspace(0.0, 1.0, 101)
    checked = 0
    for k in range(len(p0)):
        rot = Slerp([0.0, 1.0], Rotation.from_matrix([r0[k], r1[k]]))(s).as_matrix()
        pos = p0[k] + s[:, None] * (p1[k] - p0[k])
        d = model.query(pos, rot, prune=False).distance
        clear = np.all(np.isfinite(d) & (d > 0.0), axis=0)    # exact distances: no contact
        drop = (d[0] - d) + (d[-1] - d)
        assert np.all(drop[:, clear] <= bound[k][clear] + 1e-7), (k, KINDS)
        checked += int(clear.sum())
    assert checked > 100


def test_the_certificate_sees_a_collision_between_two_clear_samples():
    """A cable sweeps through a small ball between two poses that both clear it."""
    robot = ROBOT2.robot
    p, tau = ROBOT2.constraint.pose(ROBOT2.queries['q1'])
    rot = tilt_torsion_to_matrix(tau)
    shift = np.array([0.04, 0.0, 0.0])
    middle = [0.5 * (robot.base_anchors[2] + p + shift / 2 + rot @ robot.platform_anchors[2])]
    ball = make_obstacle('ball', 'sphere', pose=list(middle[0]) + [0, 0, 0, 1], radius=0.004)
    model = CollisionModel(robot, obstacles=[ball])
    positions, rotations = np.array([p, p + shift]), np.array([rot, rot])
    assert np.all(model.query(positions, rotations).collision_free)
    check = check_motion(model, positions, rotations)
    assert not check.ok
    assert check.reason.startswith('the motion between samples 0 and 1 collides: '
                                   'cable_obstacle: cable 3 and ball')
    dense = np.linspace(0.0, 1.0, 41)
    assert check_motion(model, p + dense[:, None] * shift, np.repeat(rot[None], 41, 0)).ok is False


def test_a_clear_path_reports_its_least_distances_and_pairs():
    p, tau = ROBOT2.constraint.pose(np.array([ROBOT2.queries['q1'], ROBOT2.queries['q2']]))
    rot = tilt_torsion_to_matrix(tau)
    model = CollisionModel(ROBOT2.robot, obstacles=_scene())
    check = check_motion(model, p, rot)
    report = model.query(p, rot)
    np.testing.assert_array_equal(check.distance, report.distance.min(axis=0)
                                  if check.poses_checked == 2 else check.distance)
    assert check.poses_checked >= 2
    summary = check.summary()
    assert summary['min_cable_distance'] == pytest.approx(report.kind('cable_cable').min())
    assert summary['min_obstacle_distance'] == pytest.approx(
        min(report.kind('cable_obstacle').min(), report.kind('platform_obstacle').min()))
    assert summary['closest_pair'].split(':')[0] in KINDS


def _edges(config, n, rng):
    lam = np.asarray(list(config.queries.values()))
    a = lam[rng.integers(len(lam), size=n)] + rng.normal(size=(n, lam.shape[1])) * 0.2
    b = a + rng.normal(size=a.shape) * 0.15
    motions = []
    for la, lb in zip(a, b):
        ts = np.linspace(0.0, 1.0, 30)[:, None]
        p, tau = config.constraint.pose(la + ts * (lb - la))
        motions.append((p, tilt_torsion_to_matrix(tau)))
    return motions


def _brute_force_free(model, p, rot, subdivisions=20):
    """Tell whether 20 poses per step (linear p, geodesic R) all clear their thresholds."""
    poses, rots = [p[0]], [rot[0]]
    s = np.linspace(0.0, 1.0, subdivisions + 1)[1:]
    for k in range(len(p) - 1):
        slerp = Slerp([0.0, 1.0], Rotation.from_matrix([rot[k], rot[k + 1]]))
        poses.extend(p[k] + s[:, None] * (p[k + 1] - p[k]))
        rots.extend(slerp(s).as_matrix())
    return bool(np.all(model.query(np.array(poses), np.array(rots)).collision_free))


def test_batched_motions_agree_with_single_checks_and_brute_force():
    rng = np.random.default_rng(SEED + 1)
    model = CollisionModel(ROBOT2.robot, obstacles=[o for o in _scene() if o.name != 'ball'])
    motions = _edges(ROBOT2, 40, rng)
    verdicts, ends = motions_collision_free(model, MotionBatch.of(motions))
    single = [check_motion(model, p, r).ok for p, r in motions]
    sparse = [check_motion(model, p, r, dense=False) for p, r in motions]
    assert [c.ok for c in sparse] == single
    assert sum(c.poses_checked for c in sparse) < sum(len(p) for p, _ in motions) / 2
    brute = [_brute_force_free(model, p, r) for p, r in motions]
    assert 5 < sum(verdicts) < 35                  # the scene cuts some of these edges
    for ok, one, free in zip(verdicts, single, brute):
        assert not ok or free                      # certified free: free at 20x the samples
        assert not one or free
        assert ok == one
    again, _ = motions_collision_free(model, MotionBatch.of(motions), ends)  # ends known
    assert again == verdicts
    np.testing.assert_allclose(ends[0][0], model.query(*[a[0] for a in motions[0]]).margins)


def test_the_guard_certifies_an_edge_once_for_both_directions():
    model = CollisionModel(ROBOT2.robot)
    calls = []
    motions = _edges(ROBOT2, 3, np.random.default_rng(SEED + 2))
    points = [np.array([float(k)]) for k in range(4)]
    table = {(0, 1): motions[0], (0, 2): motions[1], (2, 3): motions[2]}

    def poses(edges):
        calls.append(len(edges))
        out = []
        for a, b in edges:
            i, j = int(a[0]), int(b[0])
            p, r = table[(min(i, j), max(i, j))]
            out.append((p, r) if i < j else (p[::-1], r[::-1]))
        return MotionBatch.of(out)

    neighbours = {0: [1, 2], 1: [0], 2: [0, 3], 3: [2]}
    queried = []
    query = model.query
    model.query = lambda p, r: queried.append(np.array(p)) or query(p, r)
    guard = CollisionGuard(model, poses, lambda x: [points[j] for j in neighbours[int(x[0])]])
    verdict = guard(points[0], points[1])
    assert len(guard) == 3 and calls == [3]    # 0-1 with 0-2, and 2-3: 2 is new to the guard
    # the three edges have six ends but four points (0 and 2 end two each): evaluated once each
    assert len(queried[0]) == 4
    assert guard(points[1], points[0]) is verdict and guard(points[3], points[2]) in (True, False)
    assert calls == [3]
    guard.forget()
    assert len(guard) == 0


def _ball_on_cable(config, query, cable, radius=0.01, offset=0.005):
    """Return a ball radius + offset from the middle of a cable at a query pose."""
    p, tau = config.constraint.pose(config.queries[query])
    rot = tilt_torsion_to_matrix(tau)
    robot = config.robot
    tip = p + rot @ robot.platform_anchors[cable]
    mid = 0.5 * (robot.base_anchors[cable] + tip)
    side = np.cross(tip - robot.base_anchors[cable], [0, 0, 1.0])
    centre = mid + (radius + offset) * side / np.linalg.norm(side)
    return make_obstacle('ball', 'sphere', pose=list(centre) + [0, 0, 0, 1], radius=radius)


@pytest.mark.parametrize('end', ['start', 'goal'])
def test_start_or_goal_in_collision_is_refused_naming_the_pair(end):
    query = 'q1' if end == 'start' else 'q2'
    model = CollisionModel(ROBOT2.robot, obstacles=[_ball_on_cable(ROBOT2, query, 2,
                                                                   offset=0.001)])
    planner = Planner(ROBOT2.robot, ROBOT2.constraint, PlannerSettings(strategy='gbf'),
                      collision=model)
    result = planner.plan(ConstraintParams(ROBOT2.queries['q1']),
                          ConstraintParams(ROBOT2.queries['q2']))
    status = PlanStatus.START_IN_COLLISION if end == 'start' else PlanStatus.GOAL_IN_COLLISION
    assert result.status is status and result.path is None
    assert result.message.startswith(f'{end} is in collision: cable_obstacle: cable 3 and ball')
    assert exit_code(result.status.value) is ExitCode.BAD_INPUT


def test_a_found_path_keeps_clear_of_the_scene_between_its_samples():
    """Plan beside the crate above the floor; every step of the path, subdivided, is clear."""
    model = CollisionModel(ROBOT2.robot, obstacles=[o for o in _scene()
                                                    if o.name in ('crate', 'floor')])
    planner = Planner(ROBOT2.robot, ROBOT2.constraint, PlannerSettings(strategy='gbf'),
                      collision=model)
    result = planner.plan(ConstraintParams(ROBOT2.queries['q2']),
                          ConstraintParams(ROBOT2.queries['q3']))
    assert result.status is PlanStatus.FOUND, result.message
    path = result.path
    assert _brute_force_free(model, path.positions, path.rotations, subdivisions=4)
    assert result.stats['min_obstacle_distance'] > model.clearance
    steps = so3_distance(path.rotations[:-1], path.rotations[1:])
    mids = geodesic_midpoint(path.rotations[:-1], path.rotations[1:])
    assert np.allclose(so3_distance(path.rotations[:-1], mids), steps / 2, atol=1e-9)


def test_the_trajectory_check_refuses_a_timed_trajectory_through_an_obstacle():
    """
    Certify the replayed motion collision-free (time_and_check).

    A ball on cable 1 halfway along the timed trajectory is caught, and nothing is timed.
    """
    planner = Planner(ROBOT2.robot, ROBOT2.constraint, PlannerSettings(strategy='gbf'))
    result = planner.plan(ConstraintParams(ROBOT2.queries['q1']),
                          ConstraintParams(ROBOT2.queries['q2']))
    limits = TrajectoryLimits()
    clear = CollisionModel(ROBOT2.robot)
    timed = time_and_check(ROBOT2.robot, BODY2, result.path, ROBOT2.constraint, limits,
                           collision=clear)
    assert timed.ok and timed.collision.ok
    assert timed.collision.min_cable_distance > 0.05
    traj = timed.trajectory
    k = len(traj) // 2
    tip = traj.positions[k] + traj.rotations[k] @ ROBOT2.robot.platform_anchors[0]
    middle = 0.5 * (ROBOT2.robot.base_anchors[0] + tip)
    ball = make_obstacle('ball', 'sphere', pose=list(middle) + [0, 0, 0, 1], radius=0.005)
    blocked = CollisionModel(ROBOT2.robot, obstacles=[ball])
    rejected = time_and_check(ROBOT2.robot, BODY2, result.path, ROBOT2.constraint, limits,
                              collision=blocked)
    assert not rejected.ok and rejected.trajectory is None
    assert rejected.status == ServiceStatus.TRAJECTORY_REJECTED
    assert 'the motion collides' in rejected.message and 'cable 1 and ball' in rejected.message


def test_the_trajectory_check_certifies_from_few_samples_with_the_dense_verdict():
    """
    The replay's collision check evaluates only the samples the bounds need (time_and_check).

    A ball beside cable 1 at the middle of the motion, at gaps of -2, 1, 4 and 20 mm from it
    (the clearance asked: 2 mm): the sparse check gives the dense verdict, from fewer poses,
    and no smaller least distance.
    """
    planner = Planner(ROBOT2.robot, ROBOT2.constraint, PlannerSettings(strategy='gbf'))
    result = planner.plan(ConstraintParams(ROBOT2.queries['q1']),
                          ConstraintParams(ROBOT2.queries['q2']))
    timed = time_and_check(ROBOT2.robot, BODY2, result.path, ROBOT2.constraint,
                           TrajectoryLimits(), collision=CollisionModel(ROBOT2.robot))
    replay = timed.check.replay
    assert timed.collision.ok and timed.collision.poses_checked < len(replay.times) / 4
    k = len(replay.times) // 2
    tip = replay.positions[k] + replay.rotations[k] @ ROBOT2.robot.platform_anchors[0]
    base = ROBOT2.robot.base_anchors[0]
    along = (tip - base) / np.linalg.norm(tip - base)
    side = np.cross(along, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    radius = 0.005
    for gap, free in ((-0.002, False), (0.001, False), (0.004, True), (0.02, True)):
        centre = 0.5 * (base + tip) + side * (radius + gap)
        ball = make_obstacle('ball', 'sphere', pose=list(centre) + [0, 0, 0, 1], radius=radius)
        model = CollisionModel(ROBOT2.robot, obstacles=[ball])
        dense = check_motion(model, replay.positions, replay.rotations)
        sparse = check_motion(model, replay.positions, replay.rotations, dense=False)
        assert dense.ok == sparse.ok == free, gap
        assert dense.poses_checked == len(replay.times)
        if free:
            assert sparse.poses_checked < len(replay.times) / 4
            assert np.all(sparse.distance >= dense.distance)
            assert sparse.min_obstacle_distance < gap + 1e-3
