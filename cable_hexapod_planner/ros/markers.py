"""
The robot, its scene and the last plan as RViz markers (visualization_msgs/MarkerArray).

Everything is in the node's ``frame_id`` (the base frame).  Namespaces: ``obstacles`` (one
marker per obstacle, in collision.obstacles order: CUBE, SPHERE, CYLINDER as shape_msgs and
RViz share their conventions; a half-space as a 2 m square 1 mm thick on its plane; a mesh as
MESH_RESOURCE ``file://``), ``platform`` (the body, TRIANGLE_LIST, at the end of the last
plan), ``cables`` (LINE_LIST A_i -> tip at that pose, coloured by tension margin: red at a
limit, green a quarter of the range away), ``path`` (LINE_STRIP of the platform origin along
the last plan).  Every array starts with a DELETEALL, so an obstacle taken off the list leaves.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
import numpy as np
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..model.collision import CollisionModel, Obstacle
from ..model.feasibility import margin_group
from ..model.orientation import frame_along, matrix_to_quaternion
from ..model.robot import HexapodRobot
from ..planning.cable_path import CablePath
from ..viz.colors import margin_colors

OBSTACLE_COLOUR = (0.55, 0.55, 0.6, 0.7)
PLATFORM_COLOUR = (0.2, 0.2, 0.25, 0.9)
PATH_COLOUR = (0.1, 0.65, 0.1, 1.0)
#: line widths [m]
CABLE_WIDTH, PATH_WIDTH = 0.003, 0.002
#: side of the square drawn for a half-space [m]
HALFSPACE_SIDE = 2.0


def _marker(kind: int, ns: str, index: int, frame_id: str, stamp: Time,
            colour: tuple[float, float, float, float]) -> Marker:
    marker = Marker(type=kind, ns=ns, id=index, action=Marker.ADD)
    marker.header.frame_id, marker.header.stamp = frame_id, stamp
    marker.color = ColorRGBA(r=colour[0], g=colour[1], b=colour[2], a=colour[3])
    marker.pose.orientation.w = 1.0
    return marker


def _set_pose(marker: Marker, position: np.ndarray, rotation: np.ndarray) -> None:
    q = matrix_to_quaternion(rotation)
    marker.pose.position.x, marker.pose.position.y, marker.pose.position.z = map(float, position)
    (marker.pose.orientation.x, marker.pose.orientation.y, marker.pose.orientation.z,
     marker.pose.orientation.w) = map(float, q)


def _scale(marker: Marker, x: float, y: float, z: float) -> None:
    marker.scale.x, marker.scale.y, marker.scale.z = float(x), float(y), float(z)


def _points(xyz: np.ndarray) -> list[Point]:
    return [Point(x=float(a), y=float(b), z=float(c)) for a, b, c in np.asarray(xyz)]


def obstacle_marker(obstacle: Obstacle, index: int, frame_id: str, stamp: Time) -> Marker:
    """Return the marker of one obstacle."""
    kinds = {'box': Marker.CUBE, 'sphere': Marker.SPHERE, 'cylinder': Marker.CYLINDER,
             'halfspace': Marker.CUBE, 'mesh': Marker.MESH_RESOURCE}
    marker = _marker(kinds[obstacle.shape_type], 'obstacles', index, frame_id, stamp,
                     OBSTACLE_COLOUR)
    marker.text = obstacle.name
    rotation = obstacle.rotation
    if obstacle.shape_type == 'box':
        _scale(marker, *obstacle.size)
    elif obstacle.shape_type == 'sphere':
        _scale(marker, *[2.0 * obstacle.radius] * 3)
    elif obstacle.shape_type == 'cylinder':
        _scale(marker, 2.0 * obstacle.radius, 2.0 * obstacle.radius, obstacle.length)
    elif obstacle.shape_type == 'halfspace':
        rotation = frame_along(obstacle.rotation @ obstacle.normal)
        _scale(marker, HALFSPACE_SIDE, HALFSPACE_SIDE, 0.001)
    else:
        marker.mesh_resource = f'file://{obstacle.file}'
        _scale(marker, *obstacle.scale)
    _set_pose(marker, obstacle.position, rotation)
    return marker


def _plan_markers(robot: HexapodRobot, collision: CollisionModel | None, path: CablePath,
                  frame_id: str, stamp: Time) -> list[Marker]:
    """Return the path, and the platform and cables at its end."""
    out = []
    line = _marker(Marker.LINE_STRIP, 'path', 0, frame_id, stamp, PATH_COLOUR)
    line.points = _points(path.positions)
    _scale(line, PATH_WIDTH, 0.0, 0.0)
    out.append(line)
    p, rot = path.positions[-1], path.rotations[-1]
    if collision is not None and collision.platform.shape_type != 'none':
        body = _marker(Marker.TRIANGLE_LIST, 'platform', 0, frame_id, stamp, PLATFORM_COLOUR)
        corners = collision.platform.vertices()
        body.points = _points(corners[collision.platform.triangles().ravel()])
        _scale(body, 1.0, 1.0, 1.0)
        _set_pose(body, p, rot)
        out.append(body)
    cables = _marker(Marker.LINE_LIST, 'cables', 0, frame_id, stamp, (1.0, 1.0, 1.0, 1.0))
    tips = p + robot.platform_anchors @ rot.T
    cables.points = _points(np.stack([robot.base_anchors, tips], axis=1).reshape(-1, 3))
    tension = np.minimum(margin_group(path.margins[-1], 'tension_low'),
                         margin_group(path.margins[-1], 'tension_high'))
    rgb = margin_colors(tension, 0.25 * float(np.min(robot.tension_max - robot.tension_min)))
    cables.colors = [ColorRGBA(r=c[0] / 255, g=c[1] / 255, b=c[2] / 255, a=1.0)
                     for c in np.repeat(rgb, 2, axis=0)]
    _scale(cables, CABLE_WIDTH, 0.0, 0.0)
    out.append(cables)
    return out


def scene_markers(frame_id: str, stamp: Time, robot: HexapodRobot,
                  collision: CollisionModel | None,
                  path: CablePath | None = None) -> MarkerArray:
    """Return the markers of the obstacles and, after a plan, of the plan and the robot."""
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id, clear.header.stamp = frame_id, stamp
    markers = [clear]
    if collision is not None:
        markers += [obstacle_marker(ob, k, frame_id, stamp)
                    for k, ob in enumerate(collision.obstacles)]
    if path is not None:
        markers += _plan_markers(robot, collision, path, frame_id, stamp)
    return MarkerArray(markers=markers)
