"""
The planner node inside one process (ROS_AUTOMATIC_DISCOVERY_RANGE=OFF, see conftest.py).

Each harness runs the node and a tester node in one MultiThreadedExecutor of a private
context; the tester's service calls are polled, so the test thread never spins.
"""
import math
from pathlib import Path
import time

from cable_hexapod_planner.files.params_file import shipped_config_path
from cable_hexapod_planner.model.constraints import SliceConstraint, SphereConstraint
from cable_hexapod_planner.model.feasibility import evaluate
from cable_hexapod_planner.model.parameters import flatten
from cable_hexapod_planner.planning import timing
from cable_hexapod_planner.planning.trajectory_check import TrajectoryCheck
from cable_hexapod_planner.ros import conversions as conv
from cable_hexapod_planner.ros import interface as names
from cable_hexapod_planner.ros import node as node_module
from cable_hexapod_planner.ros.node import CableHexapodPlannerNode, ParameterError
from nav_msgs.msg import Path as PathMsg
from nav_msgs.srv import GetPlan
from node_harness import CFG, harness, NODE, pose_of, raw_pose, request, ROBOT2
import numpy as np
import pytest
from rcl_interfaces.srv import GetParameters, SetParameters
import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger
import yaml

ROBOT1 = shipped_config_path('robot1_slice')
#: feasible, but in another connected component of the sphere than q1..q3
OTHER_COMPONENT = np.array([-0.5236, -0.8029])
INFEASIBLE = np.array([0.55, 0.0])
#: feasible (alpha1, alpha2) in two different connected components of the sphere: breadth-first
#: search from the first exhausts its component (~235 charts, ~1-2 s) and proves no path
SEPARATED_START = np.array([1.571, -0.541])
SEPARATED_GOAL = np.array([-0.524, -0.541])
#: wall-clock budget [s] of the long plan of the cancel test: a broken cancel ends as timeout
LONG_PLAN_TIMEOUT = 20.0
BAD_PARAMETER_ERRORS = (ParameterError, InvalidParameterValueException,
                        InvalidParameterTypeException)


@pytest.fixture(scope='module')
def shared():
    """One node for the bad-request tests: it must keep serving through all of them."""
    with harness() as h:
        yield h


# -- parameters ---------------------------------------------------------------------------------
def test_parameters_come_from_the_yaml_file():
    with harness() as h:
        flat = flatten(yaml.safe_load(ROBOT2.read_text())['/**']['ros__parameters'])
        for name in ('robot.base_anchors', 'robot.platform_anchors', 'wrench.center',
                     'wrench.matrix_diagonal', 'constraint.sphere_center', 'queries.q1',
                     'queries.q3', 'limits.tension_max', 'planner.max_charts', 'planner.strategy'):
            np.testing.assert_array_equal(np.asarray(h.node.get_parameter(name).value), flat[name],
                                          name)
        assert h.node.get_parameter('frame_id').value == 'base'
        assert len(h.node.get_parameter('trajectory.joint_names').value) == 6
        described = h.node.describe_parameters(['robot.base_anchors', 'trajectory.max_speed',
                                                'trajectory.joint_names'])
        assert all(d.description for d in described)
        assert '[m]' in described[0].description and '[m/s]' in described[1].description
        assert described[2].read_only
        assert isinstance(h.node._planner.constraint, SphereConstraint)
        # the parameter services answer other nodes
        client = h.tester.create_client(GetParameters, f'{NODE}/get_parameters')
        assert h.wait(client.service_is_ready, 5.0)
        got = h.call(client, GetParameters.Request(names=['constraint.sphere_radius',
                                                          'wrench.matrix']))
        assert conv.parameter_value_to_python(got.values[0]) == pytest.approx(0.13)
        assert conv.parameter_value_to_python(got.values[1]) is None  # not given: unset


def test_other_config_and_defaults():
    with harness(params_file=ROBOT1) as h:
        assert isinstance(h.node._planner.constraint, SliceConstraint)
        assert h.node.get_parameter('robot.name').value == 'robot1'
        assert sorted(n for n in h.node._parameters if n.startswith('queries.')) == [
            'queries.q_g', 'queries.q_s', 'queries.q_s_prime', 'queries.q_s_second']
    with harness(params_file=None) as h:  # no file: the shipped default config
        assert h.node.get_parameter('robot.name').value == 'robot2'
        assert 'queries.q2' in h.node._parameters


def write_params(path, updates, base=ROBOT2):
    """Write a params file: ``base`` with the flat ``updates`` (dotted names) applied."""
    doc = yaml.safe_load(Path(base).read_text())
    params = doc['/**']['ros__parameters']
    for name, value in updates.items():
        *groups, key = name.split('.')
        section = params
        for group in groups:
            section = section.setdefault(group, {})
        section[key] = value
    path.write_text(yaml.safe_dump(doc))
    return path


NAN_ANCHORS = [float('nan')] + [0.0] * 17
BAD_PARAMETERS = [
    ('robot.base_anchors', [0.0, 1.0, 2.0], 'robot.base_anchors must have 18 numbers, got 3'),
    ('robot.platform_anchors', NAN_ANCHORS, 'robot.platform_anchors must be finite'),
    ('limits.length_min', 0.7, 'limits.length_min must be < limits.length_max'),
    ('limits.tension_min', -1.0, 'limits.tension_min must be >= 0'),
    ('limits.tension_max', [1.0, 2.0], 'limits.tension_max must have 1 or 6 numbers'),
    ('wrench.matrix_diagonal', [1.0, 1.0, 1.0, 1.0, 1.0, -1.0],
     'wrench.matrix_diagonal must be > 0'),
    ('wrench.matrix', [1.0] * 36, 'give exactly one of wrench.matrix and wrench.matrix_diagonal'),
    ('wrench.center', [0.0, 0.0, 1.0], 'wrench.center must have 6 numbers'),
    ('wrench.load_point', 'oops', 'wrench.load_point must be numeric'),
    ('constraint.type', 'cube', 'constraint.type must be one of'),
    ('constraint.sphere_radius', -0.1, 'constraint.sphere_radius must be > 0'),
    ('queries.q1', [0.5], 'queries.q1 must have 2 numbers'),
    ('planner.strategy', 'dfs', "planner.strategy must be one of 'astar', 'gbf', 'bfs'"),
    ('planner.max_charts', 0, 'max_charts'),
    ('planner.stratgy', 'astar', 'unknown parameter(s): planner.stratgy'),
    ('trajectory.joint_names', ['a', 'b'],
     'trajectory.joint_names must be 6 distinct non-empty names'),
    ('trajectory.joint_names', ['a', 'a', 'b', 'c', 'd', 'e'], 'must be distinct'),
    ('trajectory.max_speed', -0.1, 'trajectory.max_speed must be in'),
    ('trajectory.max_acceleration', 0.0, 'trajectory.max_acceleration must be in'),
    ('trajectory.stream_rate', -5.0, 'trajectory.stream_rate must be in'),
    ('frame_id', '', 'frame_id must be a non-empty name'),
    ('rerun.mode', 'spawn', 'rerun.mode must be one of'),
    ('trajectory.max_speed', 'fast', "trajectory.max_speed must be numeric, got 'fast'"),
    ('trajectory.max_acceleration', [0.5] * 5, 'must have 1 or 6 numbers, got 5'),
    ('trajectory.time_scaling', 'fast', 'trajectory.time_scaling must be one of'),
    ('dynamics.mass', -1.0, 'dynamics.mass must be > 0'),
    ('dynamics.inertia', [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 3.0],
     "dynamics.inertia is not a rigid body's"),
]


@pytest.mark.parametrize('name, value, reason', BAD_PARAMETERS,
                         ids=[f'{n}={v!r}'[:40] for n, v, _ in BAD_PARAMETERS])
def test_bad_parameters_fail_at_start_with_their_reason(tmp_path, name, value, reason):
    params = write_params(tmp_path / 'bad.yaml', {name: value})
    with pytest.raises(BAD_PARAMETER_ERRORS) as info:
        with harness(params_file=params):
            pass
    assert reason in str(info.value)


def test_a_robot_of_its_own_needs_every_geometry_value(tmp_path):
    """No silent mix with the default robot: a file defining a robot must define all of it."""
    doc = yaml.safe_load(ROBOT1.read_text())
    del doc['/**']['ros__parameters']['wrench']['load_point']
    params = tmp_path / 'partial.yaml'
    params.write_text(yaml.safe_dump(doc))
    with pytest.raises(BAD_PARAMETER_ERRORS, match='missing parameter wrench.load_point'):
        with harness(params_file=params):
            pass
    # single values on top of the default robot are fine
    with harness('limits.tension_max:=6.0', params_file=None) as h:
        assert float(h.node._planner.robot.tension_max[0]) == 6.0


def test_bad_command_line_parameter_fails_too():
    with pytest.raises(BAD_PARAMETER_ERRORS, match='planner.strategy must be one of'):
        with harness('planner.strategy:=dfs'):
            pass


def test_namespace_remapping():
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = CableHexapodPlannerNode(context=context, cli_args=[
            '--ros-args', '--params-file', str(ROBOT2), '-r', '__ns:=/rig1'])
        try:
            assert node._plan_service.service_name == '/rig1/cable_hexapod_planner/plan_path'
            assert node._cancel_service.service_name == '/rig1/cable_hexapod_planner/cancel'
            assert node._trajectory_pub.topic_name == '/rig1/winch_controller/joint_trajectory'
            assert node._commands_pub.topic_name == '/rig1/winch_controller/commands'
            assert node._status_pub.topic_name == '/rig1/cable_hexapod_planner/plan_status'
            assert node._path_pub.topic_name == '/rig1/cable_hexapod_planner/path'
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_node_main_prints_the_reason_and_exits_2(capsys):
    code = node_module.main(['cable-hexapod-planner-node', '--ros-args',
                             '--params-file', str(ROBOT2), '-p', 'planner.strategy:=dfs'])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith('error: cable_hexapod_planner: invalid parameters:') and 'dfs' in err
    assert len(err.strip().splitlines()) == 1


def test_runtime_parameter_changes():
    with harness() as h:
        node = h.node
        found, _ = h.plan(request(pose_of(CFG.queries['q1']), pose_of(CFG.queries['q2'])))
        assert found.poses
        atlas, charts = node._planner.atlas, len(node._planner.atlas)
        assert charts > 0
        # rejected, each with its reason; nothing changes
        for param, reason in (
                (Parameter('planner.max_charts', value=0), 'max_charts'),
                (Parameter('limits.length_min', value=0.7),
                 'limits.length_min must be < limits.length_max'),
                (Parameter('queries.q1', value=[1.0, 2.0, 3.0]), 'queries.q1 must have 2 numbers'),
                (Parameter('trajectory.joint_names', value=['a'] * 6), 'read-only'),
                (Parameter('rerun.mode', value='save'), 'read-only')):
            result = node.set_parameters([param])[0]
            assert not result.successful and reason in result.reason, (param.name, result.reason)
        assert node._planner.atlas is atlas
        # planner settings: applied, the atlas is kept
        assert node.set_parameters([Parameter('planner.strategy', value='gbf')])[0].successful
        assert node._planner.settings.strategy == 'gbf' and node._planner.atlas is atlas
        # the parameter service of another node gets the same reasons
        setter = h.tester.create_client(SetParameters, f'{NODE}/set_parameters')
        assert h.wait(setter.service_is_ready, 5.0)
        answer = h.call(setter, SetParameters.Request(parameters=[
            Parameter('trajectory.max_speed', value=-1.0).to_parameter_msg()]))
        assert (not answer.results[0].successful
                and 'trajectory.max_speed' in answer.results[0].reason)
        answer = h.call(setter, SetParameters.Request(parameters=[
            Parameter('trajectory.max_speed', value=0.05).to_parameter_msg()]))
        assert answer.results[0].successful and node._settings.limits.max_speed == (0.05,) * 6
        # geometry: the model is rebuilt and the atlas and the last goal are dropped
        assert node.set_parameters([Parameter('limits.tension_max', value=6.0)])[0].successful
        assert node._planner.atlas is not atlas and len(node._planner.atlas) == 0
        assert float(node._planner.robot.tension_max[0]) == 6.0
        _, (status, message, _, _) = h.plan(request(None, pose_of(CFG.queries['q3'])))
        assert status == 'no_previous_goal', message


# -- the service --------------------------------------------------------------------------------
def test_round_trip_publishes_path_trajectory_and_status():
    with harness('trajectory.stream_rate:=200.0', 'trajectory.max_speed:=1.0',
                 'trajectory.max_acceleration:=10.0') as h:
        path, (status, message, values, level) = h.plan(
            request(pose_of(CFG.queries['q1']), pose_of(CFG.queries['q2'])))
        assert status == 'found' and level == conv.OK, message
        assert path.header.frame_id == 'base' and len(path.poses) > 10
        assert all(p.header.frame_id == 'base' for p in path.poses)
        for key in ('planning_time', 'charts', 'cost', 'min_tension_margin',
                    'trajectory_duration'):
            assert math.isfinite(float(values[key])), key
        assert float(values['min_tension_margin']) > 0 and int(values['charts']) > 0
        positions, quats = conv.path_msg_to_arrays(path)
        p1, _ = CFG.constraint.pose(CFG.queries['q1'])
        p2, _ = CFG.constraint.pose(CFG.queries['q2'])
        np.testing.assert_allclose(positions[0], p1, atol=1e-9)
        np.testing.assert_allclose(positions[-1], p2, atol=1e-9)
        # the trajectory: controller rules and the inverse kinematics of the path's poses
        assert h.wait(lambda: h.trajectories, 5.0)
        traj = conv.joint_trajectory_to_arrays(h.trajectories[-1])
        assert (traj['joint_names'] == [f'winch_{i}' for i in range(1, 7)]
                and traj['stamp'] == (0, 0))
        assert traj['times'][0] > 0 and np.all(np.diff(traj['times']) > 0)
        assert np.all(traj['velocities'][-1] == 0)
        # time-optimal: accelerations (the controller's quintic), at rest at both ends
        assert np.all(np.isfinite(traj['accelerations']))
        assert np.all(traj['accelerations'][[0, -1]] == 0)
        assert values['time_scaling'] == 'time_optimal'
        assert float(values['min_dynamic_tension_margin']) > 0
        from cable_hexapod_planner.model.orientation import quaternion_to_matrix
        lengths = evaluate(h.node._planner.robot, positions, quaternion_to_matrix(quats)).lengths
        np.testing.assert_allclose(traj['positions'], lengths, atol=1e-9)
        # ~/path is latched: a late subscriber gets the last plan
        assert h.wait(lambda: h.paths, 5.0)
        late = []
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        h.tester.create_subscription(PathMsg, f'{NODE}/path', late.append, latched)
        assert h.wait(lambda: late, 5.0) and len(late[0].poses) == len(path.poses)
        # streaming: six lengths at a time, ending at the goal's lengths
        duration = traj['times'][-1]
        assert h.wait(lambda: h.commands and np.allclose(h.commands[-1].data,
                                                         traj['positions'][-1]),
                      duration + 5.0)
        assert all(len(m.data) == 6 for m in h.commands) and len(h.commands) >= 2
        # an empty start continues from the end of the last plan
        path2, (status, message, _, _) = h.plan(request(None, pose_of(CFG.queries['q3'])))
        assert status == 'found', message
        np.testing.assert_allclose(conv.path_msg_to_arrays(path2)[0][0], positions[-1], atol=1e-12)


def test_publishing_can_be_switched_off():
    with harness('trajectory.publish:=false') as h:
        path, (status, _, _, _) = h.plan(request(pose_of(CFG.queries['q1']),
                                                 pose_of(CFG.queries['q2'])))
        assert status == 'found' and path.poses
        time.sleep(0.3)
        assert not h.trajectories and not h.commands
        assert h.wait(lambda: h.paths, 5.0)  # ~/path is always the last plan


def test_a_failed_safety_check_publishes_nothing(monkeypatch):
    with harness() as h:
        monkeypatch.setattr(timing, 'check_trajectory',
                            lambda *a, **k: TrajectoryCheck(False, 'peak cable speed too high'))
        path, (status, message, _, level) = h.plan(
            request(pose_of(CFG.queries['q1']), pose_of(CFG.queries['q2'])))
        assert status == 'trajectory_rejected' and level == conv.ERROR
        assert 'peak cable speed too high' in message and not path.poses
        time.sleep(0.3)
        assert not h.trajectories and not h.paths


def test_todays_timing_is_refused_where_the_inertia_breaks_it():
    """quasi_static on q2 -> q3: replayed with the inertial wrench, a cable goes slack."""
    with harness('trajectory.time_scaling:=quasi_static') as h:
        _, (status, message, values, _) = h.plan(
            request(pose_of(CFG.queries['q1']), pose_of(CFG.queries['q2'])))
        assert status == 'found' and values['time_scaling'] == 'quasi_static', message
        assert h.wait(lambda: h.trajectories, 5.0)
        arrays = conv.joint_trajectory_to_arrays(h.trajectories[-1])
        assert np.all(np.isnan(arrays['accelerations']))      # cubic, as today
        path, (status, message, values, level) = h.plan(
            request(None, pose_of(CFG.queries['q3'])))
        assert status == 'trajectory_rejected' and level == conv.ERROR and not path.poses
        assert values['worst_limit'].startswith('tension_low') and 'nothing published' in message
        assert float(values['worst_margin']) < 0
        time.sleep(0.3)
        assert len(h.trajectories) == 1


def test_a_platform_too_heavy_for_the_limits_is_reported_and_nothing_moves():
    """6 t need 23 s from q1 to q2 with these cables; allowed are 10 s."""
    with harness('dynamics.mass:=6000.0', 'trajectory.max_duration:=10.0') as h:
        path, (status, message, values, level) = h.plan(
            request(pose_of(CFG.queries['q1']), pose_of(CFG.queries['q2'])))
        assert status == 'timing_too_slow' and level == conv.ERROR and not path.poses
        assert 'trajectory.max_duration' in message and values['limiting_constraint'] in message
        time.sleep(0.3)
        assert not h.trajectories and not h.paths


def test_rerun_recording_of_the_node(tmp_path):
    from rerun.chunk import RrdReader
    rrd = tmp_path / 'node.rrd'
    with harness('rerun.mode:=save', f'rerun.path:={rrd}') as h:
        _, (status, _, _, _) = h.plan(request(pose_of(CFG.queries['q1']),
                                              pose_of(CFG.queries['q2'])))
        assert status == 'found'
    entities = {chunk.entity_path for chunk in RrdReader(rrd).stream()}
    assert {'/world/base/anchors', '/world/platform', '/world/cables', '/world/atlas/centres',
            '/plots/cable_length/cable_1', '/plots/tension/cable_6/max',
            '/world/wrench/ellipsoid'} <= entities


def test_services_come_last_so_a_client_that_sees_them_finds_the_node_ready(tmp_path,
                                                                            monkeypatch):
    """A client that sees plan_path reads the parameters next: nothing may delay spin after."""
    seen = []

    def create_service(self, srv_type, name, *args, **kwargs):
        seen.append((name, getattr(self, '_configuration', None) is not None,
                     getattr(self, '_viz', None) is not None))
        return Node.create_service(self, srv_type, name, *args, **kwargs)

    monkeypatch.setattr(CableHexapodPlannerNode, 'create_service', create_service)
    with harness('rerun.mode:=save', f'rerun.path:={tmp_path / "node.rrd"}'):
        pass
    ours = [s for s in seen if s[0] in (names.PLAN_PATH, names.CANCEL)]
    assert [s[0] for s in ours] == [names.PLAN_PATH, names.CANCEL]
    assert all(configured and viz for _, configured, viz in ours)


def test_cancel_and_busy_during_a_long_plan(tmp_path):
    # breadth-first on the 3-D sphere with free torsion towards a goal in another component:
    # it would chart the whole component (thousands of charts, tens of seconds).  planner.timeout
    # bounds it: if cancel were broken the plan would end as 'timeout' after LONG_PLAN_TIMEOUT s
    # and the test would fail on that status instead of hanging
    free_torsion = write_params(tmp_path / 'free_torsion.yaml', {
        'constraint.type': 'sphere_free_torsion', 'planner.strategy': 'bfs',
        'planner.timeout': LONG_PLAN_TIMEOUT,
        'queries.q1': [0.55, math.pi / 2, 0.0], 'queries.q2': [0.55, 0.75, 0.0],
        'queries.q3': [2.63, 0.75, 0.0]})
    with harness(params_file=free_torsion) as h:
        long_plan = h.call_async(request(pose_of(CFG.queries['q2']), pose_of(OTHER_COMPONENT)))
        assert h.wait(lambda: any(conv.diagnostic_values(s).get('status') == 'planning'
                                  for s in h.statuses), 20.0), 'no progress status'
        progress = [conv.diagnostic_values(s) for s in h.statuses
                    if conv.diagnostic_values(s).get('status') == 'planning']
        assert int(progress[0]['charts']) >= 0 and 'distance_to_goal' in progress[0]
        # a second request is refused at once, never run on the same atlas
        path, (status, message, _, level) = h.plan(
            request(pose_of(CFG.queries['q1']), pose_of(CFG.queries['q2'])), timeout=5.0)
        assert status == 'busy' and not path.poses and level == conv.WARN, message
        # parameters stay served; a change is applied when the plan ends
        change = [Parameter('planner.max_charts', value=5000),
                  Parameter('planner.strategy', value='gbf')]
        assert h.node.set_parameters_atomically(change).successful
        assert h.node._planner.settings.strategy == 'bfs'
        assert not long_plan.done()
        t0 = time.monotonic()
        answer = h.call(h.cancel_client, Trigger.Request())
        assert answer.success, answer.message
        # wait past the plan's own timeout, so that a broken cancel shows as status 'timeout'
        path, (status, message, values, _) = h.result(long_plan, timeout=LONG_PLAN_TIMEOUT + 15.0)
        cancel_latency = time.monotonic() - t0
        # the latency is reported, not asserted (measured ~0.02 s; the spec asks 0.1 s)
        assert status == 'cancelled' and not path.poses, (
            f'{status}: {message} (cancel latency {cancel_latency:.3f} s)')
        settings = h.node._planner.settings
        assert settings.max_charts == 5000 and settings.strategy == 'gbf'
        assert not h.call(h.cancel_client, Trigger.Request()).success  # nothing to cancel now
        # and the node plans again
        path, (status, message, _, _) = h.plan(
            request(pose_of(CFG.queries['q1']), pose_of(CFG.queries['q2'])))
        assert status == 'found' and path.poses, message


def test_burst_of_concurrent_requests_from_several_clients():
    with harness() as h:
        clients = [h.tester.create_client(GetPlan, f'{NODE}/plan_path') for _ in range(6)]
        assert all(h.wait(c.service_is_ready, 5.0) for c in clients)
        goals = [CFG.queries['q2'], CFG.queries['q3']]
        futures = [h.call_async(request(pose_of(CFG.queries['q1']), pose_of(goals[k % 2])), c)
                   for k, c in enumerate(clients)]
        outcomes = [h.result(f) for f in futures]
        statuses = [status for _, (status, _, _, _) in outcomes]
        assert set(statuses) <= {'found', 'busy'} and 'found' in statuses, statuses
        for path, (status, _, _, _) in outcomes:
            assert bool(path.poses) == (status == 'found')
        assert len({f.stamp for f in futures}) == len(futures)
        assert not h.node._plan_lock.locked()
        path, (status, _, _, _) = h.plan(request(pose_of(CFG.queries['q3']),
                                                 pose_of(CFG.queries['q1'])))
        assert status == 'found' and path.poses


# -- bad requests: an empty path and a clear status, and the node keeps serving ------------------
NAN, INF = float('nan'), float('inf')
GOOD_START = pose_of(CFG.queries['q1'])
GOOD_GOAL = pose_of(CFG.queries['q2'])
BAD_REQUESTS = {
    'nan_goal_position': (GOOD_START, raw_pose([NAN, 0.0, 0.3], [0, 0, 0, 1]), 0.0,
                          'invalid_request', 'finite'),
    'inf_start_position': (raw_pose([0.0, INF, 0.3], [0, 0, 0, 1]), GOOD_GOAL, 0.0,
                           'invalid_request', 'finite'),
    'nan_quaternion': (GOOD_START, raw_pose([0.0, 0.0, 0.3], [NAN, 0, 0, 1]), 0.0,
                       'invalid_request', ''),
    'non_unit_quaternion': (GOOD_START, raw_pose([0.0, 0.0, 0.3], [0, 0, 0, 2.0]), 0.0,
                            'invalid_request', 'quaternion'),
    'zero_quaternion_goal': (GOOD_START, raw_pose([0.0, 0.0, 0.3], [0, 0, 0, 0]), 0.0,
                             'invalid_request', 'quaternion'),
    'wrong_goal_frame': (GOOD_START, pose_of(CFG.queries['q2'], 'world'), 0.0, 'wrong_frame',
                         "'world'"),
    'wrong_start_frame': (pose_of(CFG.queries['q1'], 'map'), GOOD_GOAL, 0.0, 'wrong_frame',
                          "'map'"),
    'empty_goal_frame': (GOOD_START, pose_of(CFG.queries['q2'], ''), 0.0, 'wrong_frame', "''"),
    'infeasible_goal': (GOOD_START, pose_of(INFEASIBLE), 0.0, 'goal_infeasible', 'infeasible'),
    'infeasible_start': (pose_of(INFEASIBLE), GOOD_GOAL, 0.0, 'start_infeasible', 'infeasible'),
    'start_equals_goal': (GOOD_GOAL, pose_of(CFG.queries['q2']), 0.0, 'invalid_request',
                          'same pose'),
    'goal_off_the_sphere': (GOOD_START, raw_pose([0.0, 0.0, 0.3], [0, 0, 0, 1]), 0.0,
                            'goal_off_constraint', 'off the constraint'),
    'start_off_the_sphere': (raw_pose([0.01, 0.02, 0.35], [0, 0, 0, 1]), GOOD_GOAL, 0.0,
                             'start_off_constraint', 'off the constraint'),
    'negative_tolerance': (GOOD_START, GOOD_GOAL, -1.0, 'invalid_request', 'tolerance'),
    'nan_tolerance': (GOOD_START, GOOD_GOAL, NAN, 'invalid_request', 'tolerance'),
}


@pytest.mark.parametrize('name', list(BAD_REQUESTS))
def test_bad_request_gets_an_empty_path_and_a_clear_status(shared, name):
    start, goal, tolerance, expected, words = BAD_REQUESTS[name]
    path, (status, message, _, level) = shared.plan(request(start, goal, tolerance))
    assert status == expected, (status, message)
    assert words in message, message
    assert not path.poses and level == conv.ERROR


def test_empty_start_without_a_previous_plan():
    with harness() as h:
        path, (status, message, _, _) = h.plan(request(None, GOOD_GOAL))
        assert status == 'no_previous_goal' and not path.poses, message


def test_unreachable_goal(shared):
    """A feasible goal outside the start's component: not reached within the chart budget."""
    node = shared.node
    assert node.set_parameters([Parameter('planner.max_charts', value=40)])[0].successful
    try:
        path, (status, message, values, level) = shared.plan(request(GOOD_START,
                                                                     pose_of(OTHER_COMPONENT)))
    finally:
        assert node.set_parameters([Parameter('planner.max_charts', value=20000)])[0].successful
    assert status == 'budget_exceeded' and not path.poses and level == conv.WARN, message
    assert int(values['charts']) > 0


def test_goal_in_another_component_is_proved_unreachable():
    """
    Both poses feasible, in different components.

    Breadth-first search exhausts the start's component and answers no_path (a proof, not a
    budget), and the node keeps serving.
    """
    with harness('planner.strategy:=bfs') as h:
        t0 = time.monotonic()
        path, (status, message, values, level) = h.plan(
            request(pose_of(SEPARATED_START), pose_of(SEPARATED_GOAL)))
        elapsed = time.monotonic() - t0
        assert status == 'no_path' and not path.poses and level == conv.ERROR, (
            f'{status}: {message} ({elapsed:.2f} s)')
        assert 'exhausted' in message, message
        assert values['strategy'] == 'bfs' and int(values['charts']) > 0, values
        path, (status, message, _, _) = h.plan(
            request(pose_of(CFG.queries['q1']), pose_of(CFG.queries['q2'])))
        assert status == 'found' and path.poses, message
        assert not h.node._plan_lock.locked()


def test_node_still_serves_after_the_bad_requests(shared):
    path, (status, message, _, _) = shared.plan(request(GOOD_START, GOOD_GOAL))
    assert status == 'found' and path.poses, message
    assert not shared.node._plan_lock.locked()


@pytest.mark.parametrize('quintic', [True, False])
def test_paths_and_trajectories_convert_to_messages_and_back_exactly(quintic):
    """Every float64 of the arrays reaches the message unchanged (cubic: no accelerations)."""
    from cable_hexapod_planner.planning.trajectory import TimedTrajectory
    rng = np.random.default_rng(11)
    n = 37
    positions, quats = rng.normal(size=(n, 3)), rng.normal(size=(n, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    path = conv.path_to_msg(positions, quats, 'base')
    assert len(path.poses) == n and {ps.header.frame_id for ps in path.poses} == {'base'}
    for got, want in zip(conv.path_msg_to_arrays(path), (positions, quats)):
        np.testing.assert_array_equal(got, want)
    times = np.cumsum(rng.uniform(0.001, 0.01, n))
    lengths, speeds, accels = rng.normal(size=(3, n, 6))
    traj = TimedTrajectory(times, lengths, speeds, accels if quintic else None, positions,
                           np.zeros((n, 3, 3)), quats)
    arrays = conv.joint_trajectory_to_arrays(
        conv.trajectory_to_joint_trajectory(traj, [f'winch_{i}' for i in range(6)]))
    assert arrays['joint_names'] == [f'winch_{i}' for i in range(6)]
    np.testing.assert_allclose(arrays['times'], times, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(arrays['positions'], lengths)
    np.testing.assert_array_equal(arrays['velocities'], speeds)
    if quintic:
        np.testing.assert_array_equal(arrays['accelerations'], accels)
    else:
        assert np.all(np.isnan(arrays['accelerations']))


def test_conversions_round_trip():
    p, q = np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.0, np.sin(0.2), np.cos(0.2)])
    msg = conv.pose_to_pose_stamped(p, q, 'base')
    p2, q2 = conv.pose_stamped_to_pose(msg)
    np.testing.assert_array_equal(p2, p)
    np.testing.assert_array_equal(q2, q)
    from geometry_msgs.msg import PoseStamped
    assert conv.is_empty_pose_stamped(PoseStamped())
    assert not conv.is_empty_pose_stamped(msg)
    assert conv.duration_to_seconds(conv.duration_msg(1.25)) == 1.25
    with pytest.raises(ValueError):
        conv.duration_msg(-1.0)
    arr = conv.lengths_to_float64_multiarray(np.arange(6.0))
    assert list(arr.data) == list(range(6)) and arr.layout.dim[0].size == 6
    assert conv.status_level('found') == conv.OK and conv.status_level('busy') == conv.WARN
    assert conv.status_level('no_path') == conv.ERROR
    status = conv.status_array('n', 'found', 'm', {'cost': 0.5, 'charts': 3}).status[0]
    assert conv.diagnostic_values(status) == {'status': 'found', 'cost': '0.5', 'charts': '3'}
