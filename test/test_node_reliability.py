"""
The node under broken input and bursts: every request answered, nothing unverified published.

A property-based fuzz of the plan service (hypothesis, derandomised and bounded, so the same
examples run every time in a few seconds), concurrent calls, absurd values, parameter files and
``-p`` values that ROS cannot take, and runtime parameter changes that must either apply fully
or be refused with the truth.
"""
import math
from pathlib import Path
import warnings

from cable_hexapod_planner.planning.status import OUTCOMES, PlanStatus, ServiceStatus
from cable_hexapod_planner.ros import node as node_module
from geometry_msgs.msg import PoseStamped
from hypothesis import given, HealthCheck, settings, strategies as st
from node_harness import CFG, harness, pose_of, raw_pose, request
import numpy as np
import pytest
from rclpy.parameter import Parameter

#: a found plan's request and a goal whose trajectory the fuzz may publish
GOOD_START, GOOD_GOAL = pose_of(CFG.queries['q1']), pose_of(CFG.queries['q2'])
FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                   st.sampled_from([0.0, 0.3, -0.2, 1e15, 1e308, -1e308, 3e38, 1e-300]))
FRAMES = st.sampled_from(['base', 'base', 'base', '', 'map', 'base ', 'odom'])


@st.composite
def pose_stamped(draw):
    """Draw a PoseStamped of any content: shipped query poses, near-misses and garbage."""
    kind = draw(st.sampled_from(['query', 'query', 'raw', 'empty']))
    if kind == 'empty':
        return PoseStamped()
    if kind == 'query':
        name = draw(st.sampled_from(sorted(CFG.queries)))
        msg = pose_of(CFG.queries[name], draw(FRAMES))
        if draw(st.booleans()):
            msg.pose.position.z += draw(st.sampled_from([1e-9, 1e-3, 0.05, 1e15]))
        return msg
    position = [draw(FLOATS) for _ in range(3)]
    quaternion = [draw(FLOATS) for _ in range(4)]
    return raw_pose(position, quaternion, draw(FRAMES))


@pytest.fixture(scope='module')
def node():
    """One node for every fuzzed request: it must keep serving through all of them."""
    with harness() as h:
        yield h


def _answered(h, req):
    """Call; the answer and the final status; and whether a trajectory went out for it."""
    before = len(h.trajectories)
    path, (status, message, values, _) = h.plan(req, timeout=120.0)
    if status != PlanStatus.FOUND:
        h.wait(lambda: len(h.trajectories) > before, 0.2)   # give a stray message time
    return path, status, message, len(h.trajectories) - before


@settings(max_examples=60, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(start=pose_stamped(), goal=pose_stamped(),
       tolerance=st.one_of(st.just(0.0), FLOATS))
def test_fuzzed_requests_get_an_answer_and_a_status_and_publish_only_when_found(
        node, start, goal, tolerance):
    path, status, message, published = _answered(node, request(start, goal, tolerance))
    assert status in OUTCOMES and message
    if status == PlanStatus.FOUND:
        assert path.poses and published == 1
    else:
        assert not path.poses and published == 0, (status, message)


def test_the_node_still_plans_after_the_fuzz(node):
    path, status, message, published = _answered(node, request(GOOD_START, GOOD_GOAL))
    assert status == 'found' and path.poses and published == 1, message


def test_concurrent_calls_are_all_answered(node):
    """A burst from one caller: one plan runs, the others are refused as busy, none is lost."""
    requests = [request(GOOD_START, pose_of(CFG.queries['q3'])) for _ in range(30)]
    futures = [node.call_async(r) for r in requests]
    outcomes = [node.result(f, timeout=120.0)[1][0] for f in futures]
    assert len(outcomes) == 30
    assert set(outcomes) <= {PlanStatus.FOUND.value, ServiceStatus.BUSY.value}, outcomes
    assert PlanStatus.FOUND.value in outcomes


@pytest.mark.parametrize('position, quaternion, tolerance, fragment', [
    ([1e15, 0.0, 0.3], [0, 0, 0, 1], 0.0, 'beyond the reach of the cables'),
    ([0.0, -1e308, 0.3], [0, 0, 0, 1], 0.0, 'beyond the reach of the cables'),
    ([0.0, 0.0, 0.3], [1e308, 0, 0, 1], 0.0, 'quaternion is not unit'),
    (None, None, 3e38, 'goal tolerance 3e+38 is not below the distance'),
    (None, None, math.inf, 'goal tolerance must be finite'),
    (None, None, -1.0, 'goal tolerance must be finite and >= 0'),
])
def test_absurd_values_are_invalid_requests_without_numpy_warnings(
        node, position, quaternion, tolerance, fragment):
    goal = GOOD_GOAL if position is None else raw_pose(position, quaternion)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        path, status, message, published = _answered(node, request(GOOD_START, goal, tolerance))
    assert status == PlanStatus.INVALID_REQUEST and fragment in message, message
    assert not path.poses and not published
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)]


# -- parameters that ROS cannot take, and changes that must apply fully or not at all ------------

def _bad_files(tmp):
    files = {
        'missing': (tmp / 'missing.yaml', None, 'no such file'),
        'syntax': (tmp / 'syntax.yaml', '/**:\n  ros__parameters:\n    a: [1, 2\n',
                   'is not valid YAML at line 4'),
        'tab': (tmp / 'tab.yaml', '/**:\n\tros__parameters:\n\t\ta: 1\n', "found character '\\t'"),
        'no ros__parameters': (tmp / 'noros.yaml', 'foo:\n  bar: 1\n', 'ros__parameters'),
        'mixed list': (tmp / 'mixed.yaml', '/**:\n  ros__parameters:\n    limits:\n'
                       '      length_min: [0, 0.0, 0.2, 0.2, 0.2, 0.2]\n',
                       'limits.length_min mixes integers and reals'),
        'nested list': (tmp / 'nested.yaml', '/**:\n  ros__parameters:\n    robot:\n'
                        '      base_anchors: [[0.0, 1.0], [2.0]]\n', 'nested list'),
        'binary': (tmp / 'binary.yaml', bytes(range(256)) * 2, 'not a text file'),
        'folder': (tmp / 'folder.yaml', 'folder', 'is a folder'),
    }
    for path, content, _ in files.values():
        if content == 'folder':
            path.mkdir()
        elif isinstance(content, bytes):
            path.write_bytes(content)
        elif content is not None:
            path.write_text(content)
    return files


@pytest.mark.parametrize('case', ['missing', 'syntax', 'tab', 'no ros__parameters',
                                  'mixed list', 'nested list', 'binary', 'folder'])
def test_a_parameter_file_ros_cannot_read_exits_2_with_one_line(tmp_path, capsys, case):
    path, _, fragment = _bad_files(tmp_path)[case]
    code = node_module.main(['cable-hexapod-planner-node', '--ros-args', '--params-file',
                             str(path)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith('error: cable_hexapod_planner:') and fragment in err, err


@pytest.mark.parametrize('override, fragment', [
    ('limits.length_min:=[0.2,0.2,0.2]', 'limits.length_min must have 1 or 6 numbers, got 3'),
    ('robot.platform_anchors:=[' + ','.join(['0.0'] * 18) + ']', 'platform radius is 0'),
    ('limits.length_min:=[0,0.0,0.2,0.2,0.2,0.2]', 'mixes integers and reals'),
    ('trajectory.max_speed:=fast', "trajectory.max_speed must be numeric, got 'fast'"),
    ('oops', 'give NAME:=VALUE'),
])
def test_a_bad_command_line_value_exits_2_with_one_line(capsys, override, fragment):
    code = node_module.main(['cable-hexapod-planner-node', '--ros-args', '--params-file',
                             str(Path(CFG.source)), '-p', override])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert fragment in err, err


def test_command_line_arrays_win_over_the_file():
    """The file says length_min 0.2 (a number); -p gives six: the six are in effect."""
    with harness('limits.length_min:=[0.21,0.21,0.21,0.21,0.21,0.21]') as h:
        assert list(h.node.get_parameter('limits.length_min').value) == [0.21] * 6
        assert np.all(h.node._planner.robot.length_min == 0.21)


def test_named_queries_follow_another_constraint_type():
    """-p constraint.type:=free on the sphere's file: q1..q3 become the same poses in 6-D."""
    with harness('constraint.type:=free') as h:
        queries = h.node._configuration.config.queries
        assert all(q.shape == (6,) for q in queries.values())
        for name, lam in queries.items():
            p, _ = CFG.constraint.pose(CFG.queries[name])
            np.testing.assert_allclose(lam[:3], p, atol=1e-12)


def test_a_refused_change_leaves_everything_as_it_was_and_says_why():
    with harness() as h:
        node = h.node
        robot, planner = node._planner.robot, node._planner
        before = list(node.get_parameter('robot.platform_anchors').value)
        for change, fragment in (
                (Parameter('robot.platform_anchors', value=[0.0] * 18), 'platform radius is 0'),
                (Parameter('robot.platform_anchors', value=[0.1, 0.0, 0.0] * 6),
                 'are all one point'),
                (Parameter('robot.base_anchors', value=[0.1 * i for i in range(18)]),
                 'on one line')):
            result = node.set_parameters([change])[0]
            assert not result.successful and fragment in result.reason, result.reason
            assert list(node.get_parameter('robot.platform_anchors').value) == before
            assert node._planner is planner and node._planner.robot is robot
        # an accepted change is in effect when set_parameters answers
        assert node.set_parameters([Parameter('limits.tension_max', value=6.0)])[0].successful
        assert node.get_parameter('limits.tension_max').value == 6.0
        assert float(node._planner.robot.tension_max[0]) == 6.0
