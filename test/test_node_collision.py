"""
The node with a collision model: obstacles from the parameters file, changed at runtime.

~/plan_status reports the least distances, ~/markers draws the scene, bad obstacle values are
refused with their reason at start and at runtime (the node keeps serving).
"""
from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.ros import conversions as conv
from cable_hexapod_planner.ros.interface import full_name, MARKERS
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from test_node import BAD_PARAMETER_ERRORS, harness, request, write_params
from visualization_msgs.msg import Marker, MarkerArray

SCENE = shipped_config_path('robot2_obstacles')
CFG = load_config(SCENE)


def pose_of(name):
    from cable_hexapod_planner.model.orientation import matrix_to_quaternion
    from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
    p, tau = CFG.constraint.pose(CFG.queries[name])
    return conv.pose_to_pose_stamped(p, matrix_to_quaternion(tilt_torsion_to_matrix(tau)), 'base')


def _markers(h):
    got = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    h.tester.create_subscription(MarkerArray, full_name(MARKERS), got.append, latched)
    return got


def _namespaces(array):
    return [(m.ns, m.type) for m in array.markers if m.action == Marker.ADD]


def test_obstacles_from_the_file_are_planned_round_and_drawn():
    with harness(params_file=SCENE) as h:
        node = h.node
        assert node.get_parameter('collision.obstacles').value == ['probe', 'lamp', 'floor',
                                                                   'table']
        assert node.get_parameter('collision.probe.radius').value == pytest.approx(0.02)
        assert node._planner.collision.obstacle_names == ('probe', 'lamp', 'floor', 'table')
        markers = _markers(h)
        assert h.wait(lambda: markers, 5.0)
        assert _namespaces(markers[-1]) == [('obstacles', Marker.SPHERE)] * 2 + [
            ('obstacles', Marker.CUBE)] * 2
        assert markers[-1].markers[0].action == Marker.DELETEALL
        path, (status, message, values, _) = h.plan(request(pose_of('q2'), pose_of('q3')))
        assert status == 'found' and path.poses, message
        assert float(values['min_obstacle_distance']) > 0.002
        assert float(values['min_cable_distance']) > 0.05
        assert values['closest_pair'].startswith('cable_obstacle: cable 1 and probe')
        assert h.wait(lambda: len(markers) > 1, 5.0)
        drawn = _namespaces(markers[-1])
        assert ('path', Marker.LINE_STRIP) in drawn and ('cables', Marker.LINE_LIST) in drawn
        assert ('platform', Marker.TRIANGLE_LIST) in drawn
        cables = next(m for m in markers[-1].markers if m.ns == 'cables')
        assert len(cables.points) == 12 and len(cables.colors) == 12
        assert all(m.header.frame_id == 'base' for m in markers[-1].markers)
        # a goal in collision: refused, the pair named
        _, (status, message, _, level) = h.plan(request(pose_of('q2'), _probe_pose(h)))
        assert status == 'goal_in_collision' and level == conv.ERROR
        assert message.startswith('goal is in collision: cable_obstacle: cable 1 and probe')


def _probe_pose(h):
    """Return a pose whose cable 1 runs through the probe (on the old q2 -> q3 path)."""
    from cable_hexapod_planner.model.orientation import matrix_to_quaternion
    from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
    lam = np.array([1.5711, 1.1387])
    p, tau = CFG.constraint.pose(lam)
    report = h.node._planner.collision.query(p, tilt_torsion_to_matrix(tau))
    assert not report.collision_free
    return conv.pose_to_pose_stamped(p, matrix_to_quaternion(tilt_torsion_to_matrix(tau)),
                                     'base')


def test_obstacles_change_at_runtime_and_the_atlas_is_kept():
    with harness(params_file=SCENE) as h:
        node = h.node
        _, (status, _, values, _) = h.plan(request(pose_of('q2'), pose_of('q3')))
        assert status == 'found'
        detour = float(values['cost'])
        atlas = node._planner.atlas
        assert len(node._planner._guard) > 0
        # bad values: refused with their reason, nothing changes
        for param, reason in (
                (Parameter('collision.probe.radius', value=-0.01),
                 'collision.probe.radius out of range'),     # rclpy's check of the range
                (Parameter('collision.probe.pose', value=[0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 2.0]),
                 'collision.probe.pose: quaternion is not unit'),
                (Parameter('collision.probe.pose', value=[-0.23162, -0.13618, 0.0, 0.0, 0.0,
                                                          0.0, 1.0]),
                 'so cable 1 collides at every pose'),
                (Parameter('collision.probe.type', value='cone'),
                 'collision.probe.type must be one of'),
                (Parameter('collision.clearance', value=-1.0),
                 'collision.clearance out of range')):
            result = node.set_parameters([param])[0]
            assert not result.successful and reason in result.reason, (param.name, result.reason)
        assert node._planner.atlas is atlas
        # the probe moves away: the atlas is kept, its edges are checked again
        moved = node.set_parameters([Parameter('collision.probe.pose',
                                               value=[0.0, 0.3, 0.05, 0.0, 0.0, 0.0, 1.0])])[0]
        assert moved.successful, moved.reason
        assert node._planner.atlas is atlas and len(node._planner._guard) == 0
        _, (status, message, values, _) = h.plan(request(pose_of('q2'), pose_of('q3')))
        assert status == 'found', message
        assert float(values['cost']) < detour
        # obstacles off the list: no longer checked, their parameters wait
        assert node.set_parameters([Parameter('collision.obstacles',
                                              value=['floor', 'table'])])[0].successful
        assert node._planner.collision.obstacle_names == ('floor', 'table')
        assert node.get_parameter('collision.probe.radius').value == pytest.approx(0.02)
        _, (status, message, _, _) = h.plan(request(pose_of('q1'), pose_of('q4')))
        assert status == 'found', message        # the lamp walled q4 off
        assert node.set_parameters([Parameter('collision.obstacles', value=[
            'probe', 'lamp', 'floor', 'table'])])[0].successful
        _, (status, message, _, _) = h.plan(request(pose_of('q1'), pose_of('q4')))
        assert status == 'no_path', message


@pytest.mark.parametrize('updates, reason', [
    ({'collision.probe.radius': -0.02}, 'collision.probe.radius must be in (0, 100]'),
    ({'collision.probe.pose': [0.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.5]},
     'collision.probe.pose: quaternion is not unit'),
    ({'collision.probe.type': 'mesh', 'collision.probe.file': '/nonexistent/probe.stl'},
     'collision.probe.radius is not a parameter of a mesh'),
    ({'collision.probe.size': [0.1, 0.1, 0.1]}, 'collision.probe.size is not a parameter'),
    ({'collision.tabel': {'type': 'box'}}, 'unknown parameter(s): collision.tabel.type'),
])
def test_bad_obstacles_fail_at_start_with_their_reason(tmp_path, updates, reason):
    params = write_params(tmp_path / 'bad.yaml', updates, base=SCENE)
    with pytest.raises(BAD_PARAMETER_ERRORS) as info:
        with harness(params_file=params):
            pass
    assert reason in str(info.value)


def test_a_missing_mesh_file_fails_at_start(tmp_path):
    params = write_params(tmp_path / 'mesh.yaml', {'collision.obstacles': ['frame'],
                                                   'collision.frame.type': 'mesh',
                                                   'collision.frame.pose': [0.0] * 6 + [1.0],
                                                   'collision.frame.file': '/nonexistent/f.stl'},
                          base=shipped_config_path('robot2_sphere'))
    with pytest.raises(BAD_PARAMETER_ERRORS, match='collision.frame.file: no such mesh file'):
        with harness(params_file=params):
            pass


def test_markers_follow_the_shapes_conventions(tmp_path):
    from builtin_interfaces.msg import Time
    from cable_hexapod_planner.model.collision import make_obstacle
    from cable_hexapod_planner.model.orientation import quaternion_to_matrix
    from cable_hexapod_planner.ros.markers import obstacle_marker
    obj = tmp_path / 'tri.obj'
    obj.write_text('v 1 1 0\nv 1.2 1 0\nv 1 1.2 0\nf 1 2 3\n')
    tilt = [0.0, 0.0, 0.3826834, 0.9238795]
    shapes = [make_obstacle('c', 'cylinder', pose=[0.1, 0.2, 0.3] + tilt, radius=0.05,
                            length=0.4),
              make_obstacle('b', 'box', pose=[0.0, 0.0, 0.5] + tilt, size=[0.1, 0.2, 0.3]),
              make_obstacle('h', 'halfspace', pose=[0.0, 0.0, 0.45, 0.0, 0.0, 0.0, 1.0],
                            normal=[0.0, 1.0, -1.0]),
              make_obstacle('m', 'mesh', pose=[0.0] * 6 + [1.0], file=str(obj), scale=2.0)]
    cyl, box, half, mesh = (obstacle_marker(s, k, 'base', Time()) for k, s in enumerate(shapes))
    assert (cyl.type, cyl.scale.x, cyl.scale.y, cyl.scale.z) == (Marker.CYLINDER, 0.1, 0.1, 0.4)
    assert (box.scale.x, box.scale.y, box.scale.z) == (0.1, 0.2, 0.3)
    q = box.pose.orientation
    np.testing.assert_allclose(quaternion_to_matrix(np.array([q.x, q.y, q.z, q.w])),
                               shapes[1].rotation, atol=1e-7)
    q = half.pose.orientation
    up = quaternion_to_matrix(np.array([q.x, q.y, q.z, q.w]))[:, 2]
    np.testing.assert_allclose(up, np.array([0.0, 1.0, -1.0]) / np.sqrt(2.0), atol=1e-12)
    assert half.pose.position.z == pytest.approx(0.45)
    assert mesh.type == Marker.MESH_RESOURCE and mesh.mesh_resource == f'file://{obj}'
    assert mesh.scale.x == 2.0
