"""
Every conversion between ROS 2 messages and the planner's numpy data (and nothing else).

Poses: geometry_msgs/PoseStamped <-> (position (3,) [m], quaternion (4,) x y z w).
Paths: poses -> nav_msgs/Path and back.  Trajectories: TimedTrajectory ->
trajectory_msgs/JointTrajectory (ros2_control joint_trajectory_controller convention) and back.
Status: diagnostic_msgs/DiagnosticArray with one DiagnosticStatus.  Streaming:
std_msgs/Float64MultiArray of the six cable lengths.  Parameters: rcl_interfaces/ParameterValue
to Python values.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import math
from typing import Any

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import numpy as np
from rcl_interfaces.msg import ParameterType, ParameterValue
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..planning.status import Severity, severity
from ..planning.trajectory import TimedTrajectory

#: DiagnosticStatus levels (the message defines them as bytes)
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
_LEVELS = {Severity.OK: OK, Severity.WARN: WARN, Severity.ERROR: ERROR}


# -- time ------------------------------------------------------------------------------------
def duration_msg(seconds: float) -> Duration:
    """builtin_interfaces/Duration of a non-negative number of seconds (rounded to 1 ns)."""
    total = int(round(float(seconds) * 1e9))
    if total < 0:
        raise ValueError(f'negative duration {seconds!r}')
    return Duration(sec=total // 1_000_000_000, nanosec=total % 1_000_000_000)


def duration_to_seconds(msg: Duration) -> float:
    return msg.sec + 1e-9 * msg.nanosec


def stamp_to_str(stamp: Time) -> str:
    """'sec.nanosec' with nine digits, e.g. '12.000000345' (used to match requests to statuses)."""
    return f'{stamp.sec}.{stamp.nanosec:09d}'


# -- poses -----------------------------------------------------------------------------------
def pose_stamped_to_pose(msg: PoseStamped) -> tuple[np.ndarray, np.ndarray]:
    """(position [m], quaternion x y z w) of a PoseStamped (no validation)."""
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z], float), np.array([q.x, q.y, q.z, q.w], float)


def is_empty_pose_stamped(msg: PoseStamped) -> bool:
    """
    Tell whether a pose is unset.

    Unset: empty frame_id, position 0 and a zero (or default identity) quaternion.  A
    default-constructed PoseStamped() is empty.
    """
    p, q = pose_stamped_to_pose(msg)
    return (msg.header.frame_id == '' and not np.any(p)
            and (not np.any(q) or tuple(q) == (0.0, 0.0, 0.0, 1.0)))


def pose_to_pose_stamped(position: Sequence[float], quaternion: Sequence[float], frame_id: str,
                         stamp: Time | None = None) -> PoseStamped:
    """Return a PoseStamped from a position [m] and a quaternion (x, y, z, w)."""
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    p, q = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = map(float, position)
    q.x, q.y, q.z, q.w = map(float, quaternion)
    return msg


# -- paths -----------------------------------------------------------------------------------
def path_to_msg(positions: np.ndarray, quaternions: np.ndarray, frame_id: str,
                stamp: Time | None = None) -> Path:
    """nav_msgs/Path of N poses; header and every pose in ``frame_id``, stamped ``stamp``."""
    msg = Path()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    msg.poses = [pose_to_pose_stamped(p, q, frame_id, stamp)   # rows of Python floats (tolist)
                 for p, q in zip(np.asarray(positions, float).tolist(),
                                 np.asarray(quaternions, float).tolist())]
    return msg


def empty_path(frame_id: str, stamp: Time | None = None) -> Path:
    """Return the failure answer: a Path without poses."""
    return path_to_msg(np.zeros((0, 3)), np.zeros((0, 4)), frame_id, stamp)


def path_msg_to_arrays(msg: Path) -> tuple[np.ndarray, np.ndarray]:
    """Return positions (N, 3) and quaternions (N, 4) x y z w of a Path."""
    if not msg.poses:
        return np.zeros((0, 3)), np.zeros((0, 4))
    pairs = [pose_stamped_to_pose(p) for p in msg.poses]
    return np.array([p for p, _ in pairs]), np.array([q for _, q in pairs])


# -- winch trajectories ----------------------------------------------------------------------
def trajectory_to_joint_trajectory(traj: TimedTrajectory,
                                   joint_names: Sequence[str]) -> JointTrajectory:
    """
    Return the JointTrajectory of a TimedTrajectory.

    Positions = cable lengths [m], velocities [m/s] and, when the trajectory has them,
    accelerations [m/s^2] (the controller then interpolates quintic splines, cubic ones
    otherwise).  header.stamp is 0 ("start now"), time_from_start strictly increasing from > 0,
    velocities and accelerations 0 at the last point.
    """
    names = list(joint_names)
    if len(names) != traj.lengths.shape[1]:
        raise ValueError(f'{len(names)} joint names for {traj.lengths.shape[1]} cables')
    msg = JointTrajectory()
    msg.header.stamp = Time(sec=0, nanosec=0)
    msg.joint_names = names
    rows = [np.asarray(a, float).tolist() for a in (traj.lengths, traj.velocities)]
    rows.append(np.asarray(traj.accelerations, float).tolist()
                if traj.accelerations is not None else [[]] * len(traj))
    msg.points = [JointTrajectoryPoint(positions=pos, velocities=vel, accelerations=acc,
                                       time_from_start=duration_msg(t))
                  for t, pos, vel, acc in zip(np.asarray(traj.time_from_start, float).tolist(),
                                              *rows)]
    return msg


def joint_trajectory_to_arrays(msg: JointTrajectory) -> dict[str, Any]:
    """
    Return the arrays of a JointTrajectory (NaN where a point lacks them).

    joint_names, stamp, times (N,) [s], positions, velocities and accelerations (N, J).
    """
    n, j = len(msg.points), len(msg.joint_names)
    out = {key: np.full((n, j), np.nan) for key in ('positions', 'velocities', 'accelerations')}
    for k, point in enumerate(msg.points):
        for key, arr in out.items():
            if len(getattr(point, key)) == j:
                arr[k] = getattr(point, key)
    return {'joint_names': list(msg.joint_names),
            'stamp': (msg.header.stamp.sec, msg.header.stamp.nanosec),
            'times': np.array([duration_to_seconds(p.time_from_start) for p in msg.points]),
            **out}


def lengths_to_float64_multiarray(lengths: Sequence[float]) -> Float64MultiArray:
    """Float64MultiArray of the six cable lengths [m], in winch order."""
    values = [float(v) for v in lengths]
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='winch', size=len(values), stride=len(values))]
    msg.data = values
    return msg


# -- status ----------------------------------------------------------------------------------
def status_level(status: str) -> bytes:
    """Diagnostic level of a status value: its severity in planning.status."""
    return _LEVELS[severity(status)]


def _value_text(value: Any) -> str:
    if isinstance(value, (float, np.floating)):
        return repr(float(value)) if math.isfinite(value) else str(float(value))
    if isinstance(value, (list, tuple, np.ndarray)):
        return ' '.join(_value_text(v) for v in value)
    return str(value)


def status_array(name: str, status: str, message: str, values: Mapping[str, Any],
                 stamp: Time | None = None, hardware_id: str = '',
                 level: bytes | None = None) -> DiagnosticArray:
    """Return a DiagnosticArray with one status; ``values`` become KeyValues (``status`` first)."""
    entry = DiagnosticStatus(level=status_level(status) if level is None else level, name=name,
                             message=message, hardware_id=hardware_id)
    entry.values = [KeyValue(key='status', value=status)] + [
        KeyValue(key=str(k), value=_value_text(v)) for k, v in values.items() if k != 'status']
    msg = DiagnosticArray()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.status = [entry]
    return msg


def diagnostic_values(entry: DiagnosticStatus) -> dict[str, str]:
    """Return the KeyValues of a DiagnosticStatus as a dict."""
    return {kv.key: kv.value for kv in entry.values}


def level_name(level: bytes | int) -> str:
    value = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
    return {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}.get(value, str(value))


# -- parameters ------------------------------------------------------------------------------
def parameter_value_to_python(value: ParameterValue) -> Any:
    """Return the Python value of an rcl_interfaces/ParameterValue (None when not set)."""
    kind = value.type
    if kind == ParameterType.PARAMETER_BOOL:
        return value.bool_value
    if kind == ParameterType.PARAMETER_INTEGER:
        return value.integer_value
    if kind == ParameterType.PARAMETER_DOUBLE:
        return value.double_value
    if kind == ParameterType.PARAMETER_STRING:
        return value.string_value
    if kind == ParameterType.PARAMETER_BYTE_ARRAY:
        return list(value.byte_array_value)
    if kind == ParameterType.PARAMETER_BOOL_ARRAY:
        return list(value.bool_array_value)
    if kind == ParameterType.PARAMETER_INTEGER_ARRAY:
        return list(value.integer_array_value)
    if kind == ParameterType.PARAMETER_DOUBLE_ARRAY:
        return list(value.double_array_value)
    if kind == ParameterType.PARAMETER_STRING_ARRAY:
        return list(value.string_array_value)
    return None
