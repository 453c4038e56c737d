"""
One GetPlan request, from the message to a verified, timed answer (no node, no publishing).

The request's checks (tolerance, frames, the empty start), the planner, then the timing of the
found path and its independent check (:func:`...planning.timing.time_and_check`, the flow that
``plan`` shares); the node publishes what this returns only when the status is ``found``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import time
from typing import Any

from builtin_interfaces.msg import Time
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan

from . import conversions as conv
from .parameters import NodeSettings
from ..model.pose_parameters import Pose
from ..planning.planner import Planner, PlanResult
from ..planning.status import PlanStatus, ServiceStatus
from ..planning.timing import time_and_check, TimedPath
from ..planning.trajectory import TimedTrajectory


@dataclass
class Outcome:
    """
    What one request ends with.

    A status value, its message and values, the answer path, and (found only) the verified
    timed trajectory, the planned path and the timing with its check.
    """

    status: str
    message: str
    values: dict
    path: Path
    trajectory: TimedTrajectory | None = None
    result: PlanResult | None = None
    timed: TimedPath | None = None


def refused(status: str, message: str, frame_id: str, **values: Any) -> Outcome:
    """Return an outcome without a path."""
    return Outcome(status, message, values, conv.empty_path(frame_id))


def request_start(request: GetPlan.Request, frame_id: str,
                  last_goal: Pose | None) -> Pose | Outcome:
    """
    Return the start of a request.

    That is its pose, the end of the last plan for an empty start, or the refusal (wrong frame,
    no previous goal); the planner checks the tolerance.
    """
    if request.goal.header.frame_id != frame_id:
        return refused(ServiceStatus.WRONG_FRAME.value,
                       f'goal frame_id {request.goal.header.frame_id!r} is not {frame_id!r}',
                       frame_id)
    if conv.is_empty_pose_stamped(request.start):
        if last_goal is None:
            return refused(ServiceStatus.NO_PREVIOUS_GOAL.value,
                           'empty start but no previous plan to start from', frame_id)
        return last_goal
    if request.start.header.frame_id != frame_id:
        return refused(ServiceStatus.WRONG_FRAME.value,
                       f'start frame_id {request.start.header.frame_id!r} is not {frame_id!r}',
                       frame_id)
    return Pose(*conv.pose_stamped_to_pose(request.start))


def collision_values(stats: dict) -> dict[str, Any]:
    """
    Return the least cable and obstacle distances of a plan [m] and its closest pair.

    inf where nothing of the kind is checked, NaN without a verified path.
    """
    if 'closest_pair' not in stats:
        return {'min_cable_distance': float('nan'), 'min_obstacle_distance': float('nan')}
    return {name: float('inf') if stats[name] is None else stats[name]
            for name in ('min_cable_distance', 'min_obstacle_distance')} | {
        'closest_pair': stats['closest_pair']}


def plan_request(request: GetPlan.Request, planner: Planner, settings: NodeSettings,
                 last_goal: Pose | None, cancelled: Callable[[], bool],
                 progress: Callable[[int, float], None], now: Callable[[], Time]) -> Outcome:
    """Serve one request: plan, time, check; the outcome says what may be published."""
    t_request = time.monotonic()
    frame = settings.frame_id
    start = request_start(request, frame, last_goal)
    if isinstance(start, Outcome):
        return start
    goal = Pose(*conv.pose_stamped_to_pose(request.goal))
    result = planner.plan(start, goal, cancelled=cancelled, progress=progress,
                          goal_tolerance=float(request.tolerance))
    stats = result.stats
    values = {'planning_time': stats.get('wall_time', float('nan')),
              'charts': stats.get('charts_created', 0),
              'charts_expanded': stats.get('charts_expanded', 0),
              'charts_total': stats.get('charts_total', 0), 'cost': result.cost,
              'min_tension_margin': stats.get('min_tension_margin', float('nan')),
              **collision_values(stats),
              'strategy': stats.get('strategy', planner.settings.strategy)}
    if not result.success:
        return refused(result.status.value, result.message, frame, **values)
    timed = time_and_check(planner.robot, settings.body, result.path, planner.constraint,
                           settings.limits, collision=planner.collision)
    values.update(samples=len(result.path), **timed.values())
    if not timed.ok:
        return refused(timed.status, f'{timed.message}; nothing published', frame, **values)
    traj = timed.trajectory
    values['request_time'] = time.monotonic() - t_request
    path = conv.path_to_msg(traj.positions, traj.quaternions, frame, now())
    return Outcome(PlanStatus.FOUND.value, f'{result.message}; {timed.message}', values, path,
                   traj, result, timed)
