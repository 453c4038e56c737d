"""
Time-optimal, wrench-feasible timing of a planned path with TOPP-RA (:mod:`.topp_ra`).

Geometric path: :class:`~.pose_spline.PoseSpline`, the C2 cubic spline through the planner's
verified samples, parameter s (its deviation from the verified lambda-linear path must stay
inside the corridor).  With u = s'' and x = s'^2 every limit is linear in (u, x): the 12
tension margins in motion (Eqs. 8-9 with the inertial wrench, :mod:`..model.dynamics`), the 12
winch accelerations and the 6 winch speeds (:mod:`.path_limits`).  TOPP-RA's stages: the
spline's knots (and the midpoint of a spline of two); each holds the rows of SUBDIVISION + 1
points of its interval, so the limits hold at every fine point.
Every limit is planned with a ``safety`` share in reserve (a tension: that share of its static
margin, so a path feasible at rest stays so).

TOPP-RA's s'' is piecewise constant; the smoothed time law (:mod:`.time_profile`) is evaluated
(:func:`_smoothed_usage`), and where it uses more than 1 - safety / 2 of a limit the segments
around it get a larger reserve and TOPP-RA runs again (ITERATIONS at most).  The published
knots (:func:`~.time_profile.knot_times`) follow the smoothed law; their quintic interpolation
stays within QUINTIC_TOLERANCE of L(s_w(t)).  :mod:`.trajectory_check` verifies the whole
before anything moves.

Failures (:class:`~.status.TimingStatus`) name the limiting constraint and carry no trajectory.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import time

import numpy as np

from .cable_path import CablePath
from .path_limits import (canonical_coefficients, canonical_limits, N_TENSION_ROWS,
                          PathLimits, SUBDIVISION)
from .pose_spline import cable_jet, PoseSpline
from .status import TimingStatus
from .time_profile import knot_times, passing_times, PathProfile
from .topp_ra import path_velocities
from .trajectory import TimedTrajectory, TrajectoryLimits
from ..model.constraints import ParametricConstraint
from ..model.dynamics import PlatformDynamics
from ..model.orientation import matrix_to_quaternion
from ..model.robot import HexapodRobot, ModelError

#: the knots' quintic interpolation stays this close to L(s_w(t)), the IK of the timed path [m]
QUINTIC_TOLERANCE = 1e-6
#: TOPP-RA runs at most
ITERATIONS = 6


@dataclass(frozen=True)
class TimingResult:
    """
    A trajectory (status TIMED) or a failure naming the limiting constraint, never both.

    spline, profile (time-optimal only): the geometric path and the optimal s(t), which with
    :meth:`path_state` give the exact timed path between the knots.
    """

    status: TimingStatus
    message: str
    trajectory: TimedTrajectory | None = None
    limiting_constraint: str = ''
    path_parameter: float = float('nan')
    stats: dict = field(default_factory=dict)
    spline: PoseSpline | None = None
    profile: PathProfile | None = None
    limits: TrajectoryLimits | None = None

    @property
    def ok(self) -> bool:
        """Tell whether the path was timed."""
        return self.status is TimingStatus.TIMED

    def path_state(self, time_from_start: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
        """Return s, s', s'' of the smoothed timing at times from start (what the knots sample)."""
        if self.profile is None or self.limits is None:
            raise ValueError(f'no time-optimal timing: {self.message}')
        window = self.limits.smoothing_window
        t = np.asarray(time_from_start, float) - self.limits.start_time
        total = self.profile.duration + window
        s, sd, sdd = self.profile.smoothed(np.clip(t, 0.0, total), window)
        rest = (t <= 0.0) | (t >= total)
        return s, np.where(rest, 0.0, sd), np.where(rest, 0.0, sdd)


def failure(status: TimingStatus, message: str, stats: dict | None = None, name: str = '',
            s: float = float('nan')) -> TimingResult:
    """Return a failed timing, without a trajectory, naming the limit ``name`` at s."""
    return TimingResult(status, message, None, name, s, stats or {})


def _solve(rows: PathLimits, coefficients: tuple[np.ndarray, np.ndarray],
           reserve: np.ndarray) -> np.ndarray | None:
    """Return TOPP-RA's s' at the spline's knots (rest to rest), None if not controllable."""
    c, xbound = canonical_limits(rows, reserve)
    return path_velocities(*coefficients, c, xbound[:, 1], np.diff(rows.s[::SUBDIVISION]))


def time_optimal_trajectory(robot: HexapodRobot, body: PlatformDynamics, path: CablePath,
                            constraint: ParametricConstraint,
                            limits: TrajectoryLimits) -> TimingResult:
    """
    Return the time-optimal, wrench-feasible timing of a planned path (module docstring).

    Failures name the limiting constraint and where (path parameter s of the spline) and carry
    no trajectory.
    """
    t_start = time.perf_counter()
    stats: dict = {}
    try:
        spline = PoseSpline.from_cable_path(path, constraint, robot.platform_radius)
    except ModelError as exc:
        return failure(TimingStatus.TIMING_INVALID, str(exc), stats)
    dev_p, dev_r = spline.deviation
    # TOPP-RA's gridpoints: the knots; a spline of two gets its midpoint, since one stage that
    # starts and ends at rest could not move
    knots = spline.knots if len(spline.knots) > 2 else np.linspace(0.0, spline.length, 3)
    stats.update(corridor_deviation=[dev_p, dev_r], gridpoints=len(knots))
    if dev_p > limits.corridor_translation or dev_r > limits.corridor_rotation:
        return failure(TimingStatus.TIMING_OUTSIDE_CORRIDOR,
                       f'the spline leaves the verified corridor by {dev_p:.3g} m, '
                       f'{dev_r:.3g} rad (tolerance {limits.corridor_translation:g} m, '
                       f'{limits.corridor_rotation:g} rad)', stats)
    fine = np.r_[(knots[:-1, None] + np.diff(knots)[:, None]
                  * np.arange(SUBDIVISION) / SUBDIVISION).ravel(), knots[-1]]
    try:
        rows = PathLimits.compute(robot, body, spline, fine, limits)
    except ModelError as exc:
        return failure(TimingStatus.TIMING_INFEASIBLE, str(exc), stats)
    if rows.bound[:, :N_TENSION_ROWS].min() <= 0.0:
        name, s_at = rows.binding()
        return failure(TimingStatus.TIMING_INFEASIBLE,
                       f'{name} is violated at rest at s = {s_at:.4g}', stats, name, s_at)
    grid = fine[::SUBDIVISION]
    reserve = np.full(len(grid), limits.safety)
    coefficients = canonical_coefficients(rows)
    solves = []
    for attempt in range(ITERATIONS):
        t0 = time.perf_counter()
        sd = _solve(rows, coefficients, reserve)
        solves.append(time.perf_counter() - t0)
        stats.update(topp_ra_seconds=solves, iterations=attempt + 1)
        if sd is None:
            return failure(TimingStatus.TIMING_INFEASIBLE, 'TOPP-RA found no feasible path '
                           'velocity (the instance is not controllable)', stats)
        stuck = np.flatnonzero(sd[:-1] + sd[1:] <= 0.0)
        if stuck.size:
            name, s_at = rows.at(grid[stuck]).binding()
            return failure(TimingStatus.TIMING_TOO_SLOW, f'the platform cannot move at '
                           f's = {s_at:.4g}: {name} leaves no room', stats, name, s_at)
        profile = PathProfile.from_velocities(grid, sd)
        if profile.duration + limits.smoothing_window > limits.max_duration:
            k = int(np.argmin(sd[1:-1])) + 1
            name, s_at = rows.at(grid[k:k + 1]).binding(sd[k:k + 1], profile.sdd[k:k + 1])
            return failure(TimingStatus.TIMING_TOO_SLOW,
                           f'the timing would last {profile.duration:.4g} s > '
                           f'trajectory.max_duration {limits.max_duration:g} s; slowest at '
                           f's = {s_at:.4g}, limited by {name}', stats, name, s_at)
        t_use, usage = _smoothed_usage(rows, profile, limits)
        worst = float(usage.max())
        stats.update(optimal_duration=profile.duration, worst_usage=worst)
        over = usage > 1.0 - 0.5 * limits.safety
        if not np.any(over):
            # the fine grid's passing times (first in t_use) at the gridpoints
            traj = _knots(robot, spline, profile, limits, t_use[:len(fine):SUBDIVISION])
            stats['seconds'] = time.perf_counter() - t_start
            return TimingResult(TimingStatus.TIMED, f'timed in {traj.duration:.3f} s', traj,
                                stats=stats, spline=spline, profile=profile, limits=limits)
        over_t, over_u = t_use[over] - 0.5 * limits.smoothing_window, usage[over]
        # lower the limits of the segments averaged into each overstep, then plan again
        w = limits.smoothing_window
        near = ((profile.t[1:, None] >= over_t[None, :] - w)
                & (profile.t[:-1, None] <= over_t[None, :] + w))
        local = np.max(np.where(near, over_u[None, :], 0.0), axis=1)
        local = np.r_[local, local[-1]]  # the last gridpoint goes with the last segment
        reserve = np.where(local > 0.0, 1.0 - (1.0 - reserve) * (1.0 - limits.safety)
                           / np.maximum(local, 1e-300), reserve)
    return failure(TimingStatus.TIMING_NOT_CONVERGED,
                   f'the smoothed timing still uses {worst:.4f} of a limit after '
                   f'{ITERATIONS} TOPP-RA runs', stats)


def _smoothed_usage(rows: PathLimits, profile: PathProfile,
                    limits: TrajectoryLimits) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the times (from 0) and the largest share of a limit the smoothed motion uses there.

    Dense in s and in time: at every point of the fine grid (the rows exact, as TOPP-RA enforces
    them), and every knot_interval / 4 (the rows interpolated linearly in s between fine
    points), which covers the slow stretches where the fine points lie far apart in time.
    Both are needed: either alone leaves oversteps that the independent check finds (tension
    and winch acceleration, by a few mN and mm/s^2, on Table I's paths).
    """
    window = limits.smoothing_window
    total = profile.duration + window
    t_fine = np.r_[0.0, passing_times(profile, rows.s[1:-1], window, limits.knot_interval),
                   total]
    t_even = np.linspace(0.0, total, int(np.ceil(4.0 * total / limits.knot_interval)) + 1)
    t = np.r_[t_fine, t_even[1:-1]]
    s, sd, sdd = profile.smoothed(t, window)
    sd[[0, len(t_fine) - 1]] = sdd[[0, len(t_fine) - 1]] = 0.0
    s[:len(t_fine)] = rows.s    # at the fine points, their own rows: the s_w(t) pass them
    return t, rows.peak_usage(s, sd, sdd)[0]


def _knots(robot: HexapodRobot, spline: PoseSpline, profile: PathProfile,
           limits: TrajectoryLimits, passing: np.ndarray) -> TimedTrajectory:
    """Return the published knots at :func:`knot_times` of ``passing``, at rest at both ends."""
    t = knot_times(passing, limits.knot_interval)
    s, sd, sdd = profile.smoothed(t, limits.smoothing_window)
    s[[0, -1]] = profile.s[[0, -1]]
    sd[[0, -1]] = sdd[[0, -1]] = 0.0
    jet = spline.jet(s)
    cables = cable_jet(robot, jet)
    dl, ddl = cables.dl, cables.ddl
    return TimedTrajectory(limits.start_time + t, cables.lengths, dl * sd[:, None],
                           dl * sdd[:, None] + ddl * (sd * sd)[:, None], jet.p, jet.rot,
                           matrix_to_quaternion(jet.rot))
