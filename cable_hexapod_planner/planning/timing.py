"""
From a found path to a verified trajectory: the timing, then the independent check.

The one flow of the node, ``plan`` and the benches.  :func:`time_path` times the path as
``trajectory.time_scaling`` asks (time-optimal with the inertial wrench, :mod:`.time_optimal`,
or today's quasi-static timing, :func:`.trajectory.time_cable_path`); :func:`time_and_check`
then replays it with :func:`.trajectory_check.check_trajectory`.  A trajectory comes out only
when both succeeded; otherwise the status says which failed and the message why (the worst
sample of a rejected trajectory, the limiting constraint of a failed timing).

Further checks of the replayed trajectory are :data:`.trajectory_check.SampleCheck`
functions handed to :func:`time_and_check` as ``extra_checks``: the rejection then names their
worst sample like any other limit.  With a collision model, the replayed motion (the poses the
cables impose, at >= 1 kHz) is certified collision-free all along as well
(:func:`.collisions.check_motion`): from as few of its samples as the motion bounds need, each
stretch between two evaluated samples proved clear (the same verdict as evaluating every
sample: test/test_collision_motion.py); the distances it reports are the least over the
poses evaluated.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import time

import numpy as np

from .cable_path import CablePath
from .collisions import check_motion, MotionCheck
from .status import ServiceStatus, TimingStatus
from .time_optimal import time_optimal_trajectory, TimingResult
from .trajectory import QUASI_STATIC, time_cable_path, TimedTrajectory, TrajectoryLimits
from .trajectory_check import check_trajectory, SampleCheck, TrajectoryCheck
from ..model.collision import CollisionModel
from ..model.constraints import ParametricConstraint
from ..model.dynamics import PlatformDynamics
from ..model.robot import HexapodRobot


def time_path(robot: HexapodRobot, body: PlatformDynamics, path: CablePath,
              constraint: ParametricConstraint, limits: TrajectoryLimits) -> TimingResult:
    """
    Return the timing ``limits.time_scaling`` asks for (not yet checked).

    A path of one pose is a hold: one knot at start_time, whatever the scaling.
    """
    if limits.time_scaling == QUASI_STATIC or len(path) == 1:
        t0 = time.perf_counter()
        traj = time_cable_path(path, limits)
        return TimingResult(TimingStatus.TIMED, f'timed quasi-statically in {traj.duration:.3f} s',
                            traj, stats={'seconds': time.perf_counter() - t0}, limits=limits)
    return time_optimal_trajectory(robot, body, path, constraint, limits)


@dataclass(frozen=True)
class TimedPath:
    """
    The timing of a found path and its check; :attr:`trajectory` only when both passed.

    status: a TimingStatus value, or trajectory_rejected when the check refused the timing.
    """

    status: str
    message: str
    timing: TimingResult
    check: TrajectoryCheck | None
    limits: TrajectoryLimits
    collision: MotionCheck | None = None

    @property
    def ok(self) -> bool:
        """Tell whether the trajectory is timed and verified."""
        return self.status == TimingStatus.TIMED.value

    @property
    def trajectory(self) -> TimedTrajectory | None:
        """Return the verified knots; None unless ok."""
        return self.timing.trajectory if self.ok else None

    def values(self) -> dict:
        """Return the diagnostic values of the timing and the check (SI units)."""
        out = {'time_scaling': self.limits.time_scaling,
               'timing_time': self.timing.stats.get('seconds', float('nan')),
               'timing_iterations': self.timing.stats.get('iterations', 0)}
        traj, check = self.timing.trajectory, self.check
        if traj is not None:
            out.update(trajectory_points=len(traj), trajectory_duration=traj.duration)
        if check is not None and check.replay is not None:
            out.update(peak_speed=check.peak_speed, peak_acceleration=check.peak_acceleration,
                       min_dynamic_tension_margin=check.min_tension_margin,
                       check_samples=check.samples)
        if self.timing.limiting_constraint:
            out.update(limiting_constraint=self.timing.limiting_constraint,
                       limiting_path_parameter=self.timing.path_parameter)
        if check is not None and not check.ok:
            out.update(worst_limit=check.worst_limit, worst_time=check.worst_time,
                       worst_margin=check.worst_margin)
        if self.collision is not None:
            out.update({f'trajectory_{k}': v for k, v in self.collision.summary().items()
                        if k in ('min_cable_distance', 'min_obstacle_distance')})
        return out


def time_and_check(robot: HexapodRobot, body: PlatformDynamics, path: CablePath,
                   constraint: ParametricConstraint, limits: TrajectoryLimits,
                   extra_checks: Sequence[SampleCheck] = (),
                   collision: CollisionModel | None = None) -> TimedPath:
    """Time a found path and check the result; the trajectory comes out only when verified."""
    timing = time_path(robot, body, path, constraint, limits)
    if not timing.ok:
        return TimedPath(timing.status.value, timing.message, timing, None, limits)
    check = check_trajectory(robot, body, timing.trajectory, limits, extra_checks)
    rejected = f'the {limits.time_scaling} trajectory failed the independent check: '
    if not check.ok:
        return TimedPath(ServiceStatus.TRAJECTORY_REJECTED.value, rejected + check.reason,
                         timing, check, limits)
    motion = None
    if collision is not None:
        motion = check_motion(collision, check.replay.positions, check.replay.rotations,
                              dense=False)
        if not motion.ok:
            return TimedPath(ServiceStatus.TRAJECTORY_REJECTED.value,
                             f'{rejected}the motion collides: {motion.reason}', timing, check,
                             limits, motion)
    margin = check.min_tension_margin
    return TimedPath(TimingStatus.TIMED.value,
                     f'{timing.message}, checked at {check.samples} samples (smallest dynamic '
                     f'tension margin {margin:.4g} N)' if np.isfinite(margin) else timing.message,
                     timing, check, limits, motion)
