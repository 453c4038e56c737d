"""
Time-optimal, wrench-feasible timing of a planned path with TOPP-RA (toppra 0.6.10).

Geometric path: :class:`~.pose_spline.PoseSpline`, the C2 cubic spline through the planner's
verified samples, parameter s (its deviation from the verified lambda-linear path must stay
inside the corridor).  With u = s'' and x = s'^2 every limit is linear in (u, x)
(:class:`PathLimits`; Eqs. 8-9 in motion, see :mod:`..model.dynamics`):

- 12 tension margins: f = f0 + J^-1 (A u + B x), f - v > f_min, f + v < f_max; w_in = A u + B x
  is the inertial wrench (B holds omega x I omega and the centripetal terms);
- 12 winch accelerations: |L' u + L'' x| <= a_max;
- 6 winch speeds: L'^2 x <= v_max^2.

They go to ``toppra.algorithm.TOPPRA`` (seidel solver) as linear constraints giving the
canonical (a, b, c, F, g, xbound) of all gridpoints at once (:func:`canonical_rows`, in blocks
of BLOCK columns).  Gridpoints: the spline's knots (the verified samples).  Discretisation:
Interpolation extended inside each segment -- stage i holds the rows at SUBDIVISION + 1 points
of [s_i, s_{i+1}], each made linear in (u_i, x_i) by TOPP-RA's own model
x(s) = x_i + 2 (s - s_i) u_i -- so the limits hold at 8 points per sample interval, not only at
the samples; the speeds become an x bound (the smallest over the two adjacent segments: x is
linear on a segment).  Every limit is planned with a ``safety`` share in reserve (a tension:
that share of its static margin, so a path feasible at rest stays so).

Smoothing.  TOPP-RA's s'' is piecewise constant; a quintic spline (the joint_trajectory_controller
given positions, velocities and accelerations) cannot follow jumps of acceleration.  s(t) is
smoothed by a triangular kernel of support w = ``smoothing_window`` (:meth:`PathProfile.smoothed`):
s_w is monotone, rests exactly at both ends (the motion lasts T + w), s_w'' = (s(t + w/2) -
2 s(t) + s(t - w/2)) / (w/2)^2 is continuous (a weighted mean of the optimal s''), jerk <=
4 max|s''| / w.  The mean can overstep a limit where the optimum dips (corners): the smoothed
motion is evaluated (:func:`_smoothed_usage`: at every fine point, where the rows are exact, and
every knot_interval / 4 in time) and where it uses more than 1 - safety / 2 of a limit the
segments around it get a larger reserve and TOPP-RA runs again (ITERATIONS at most).

Knots (:func:`knot_times`): at every time s_w(t) passes a spline knot (the path's third
derivative jumps there, so no quintic segment straddles one) and in between at most every
``knot_interval``; their quintic interpolation stays within QUINTIC_TOLERANCE of L(s_w(t)).
:mod:`.trajectory_check` verifies the whole before anything moves.

Failures (:class:`~.status.TimingStatus`) name the limiting constraint and carry no trajectory.
toppra imports matplotlib.pyplot and takes about a second: it is imported on first use
(:func:`toppra_classes`), never when this module loads.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import time
from typing import Any

import numpy as np

from .cable_path import CablePath
from .pose_spline import cable_jet, PoseSpline
from .status import TimingStatus
from .trajectory import TimedTrajectory, TrajectoryLimits
from ..model.constraints import ParametricConstraint
from ..model.dynamics import path_wrench_coefficients, PlatformDynamics
from ..model.feasibility import force_jacobian
from ..model.orientation import matrix_to_quaternion
from ..model.robot import HexapodRobot, ModelError, N_CABLES

#: the knots' quintic interpolation stays this close to L(s_w(t)), the IK of the timed path [m]
QUINTIC_TOLERANCE = 1e-6
#: names of the limits, in the order of the constraint rows and the usage arrays
LIMIT_NAMES: tuple[str, ...] = (
    tuple(f'tension_low[{i + 1}]' for i in range(N_CABLES))
    + tuple(f'tension_high[{i + 1}]' for i in range(N_CABLES))
    + tuple(f'acceleration[{i + 1}]' for i in range(N_CABLES))
    + tuple(f'speed[{i + 1}]' for i in range(N_CABLES)))
#: TOPP-RA runs at most
ITERATIONS = 6
#: fine points per spline interval at which every limit is enforced (and the smoothed timing
#: evaluated); with 4, the smoothed motion oversteps tension limits between them on Robot 1
SUBDIVISION = 8
#: upper bound of s'^2 handed to TOPP-RA besides the limits
_MAX_X = 1e8
#: rows of PathLimits handed to TOPP-RA as linear constraints (the rest, speeds, as x bounds)
_LP_ROWS = 4 * N_CABLES
#: columns per toppra constraint: toppra's seidel wrapper multiplies each constraint's rows by
#: F^T, and OpenBLAS runs products beyond (stages x BLOCK x BLOCK) ~ 2.6e5 on every core, which
#: on a loaded machine costs 10-30 ms instead of 0.3 ms; blocks of 12 keep them single-threaded
#: up to 1800 stages
BLOCK = 12
_N_TENSION = 2 * N_CABLES


@dataclass(frozen=True)
class PathLimits:
    """
    Every limit along the path, linear in (u, x) = (s'', s'^2), at path parameters s.

    a u + b x (..., 30) is bounded by ``bound`` (..., 30): rows 0-11 the dynamic part of the
    tensions, -df (tension_low) and +df (tension_high), against the static margins; rows 12-23
    the winch accelerations +-(L' u + L'' x) against a_max; rows 24-29 the squared winch speeds
    L'^2 x against v_max^2.
    """

    s: np.ndarray
    a: np.ndarray
    b: np.ndarray
    bound: np.ndarray

    @classmethod
    def compute(cls, robot: HexapodRobot, body: PlatformDynamics, spline: PoseSpline,
                s: np.ndarray, limits: TrajectoryLimits) -> 'PathLimits':
        """
        Return the rows at path parameters s; ModelError where J is singular.

        Near a singularity v_ii grows without bound, so the static margins (the bounds of the
        tension rows) turn negative there and the timing reports the limit violated at rest.
        """
        jet = spline.jet(s)
        cables = cable_jet(robot, jet)
        jac = force_jacobian(robot, cables.unit_vectors)
        w0, l_o = robot.ellipsoid.in_base_frame(jet.p, jet.rot)
        a_w, b_w = path_wrench_coefficients(body, jet.p, jet.rot, jet.dp, jet.ddp, jet.w, jet.dw)
        # one solve: f0 = J^-1 w0 (Eq. 4), M = J^-1 L_O (v_ii = |M_i|), J^-1 A, J^-1 B
        try:
            sol = np.linalg.solve(jac, np.concatenate([w0[..., None], l_o, a_w[..., None],
                                                       b_w[..., None]], axis=-1))
        except np.linalg.LinAlgError:
            raise ModelError('the force Jacobian is singular on the path') from None
        f0, v = sol[..., 0], np.linalg.norm(sol[..., 1:7], axis=-1)
        fa, fb = sol[..., 7], sol[..., 8]
        dl, ddl = cables.dl, cables.ddl
        amax = np.broadcast_to(limits.acceleration_limit, dl.shape)
        vmax2 = np.broadcast_to(limits.speed_limit ** 2, dl.shape)
        return cls(np.asarray(s, float), np.concatenate([-fa, fa, dl, -dl, 0.0 * dl], axis=-1),
                   np.concatenate([-fb, fb, ddl, -ddl, dl * dl], axis=-1),
                   np.concatenate([f0 - v - robot.tension_min, robot.tension_max - f0 - v,
                                   amax, amax, vmax2], axis=-1))

    def reserve_factor(self, reserve: np.ndarray) -> np.ndarray:
        """Return the share of each row's bound TOPP-RA may use: 1 - reserve (squared: speeds)."""
        keep = np.repeat((1.0 - np.asarray(reserve, float))[:, None], self.a.shape[1], axis=1)
        keep[:, _LP_ROWS:] **= 2
        return keep

    def at(self, s: np.ndarray) -> 'PathLimits':
        """Return the rows linearly interpolated at s (between their path parameters)."""
        s = np.clip(np.asarray(s, float), self.s[0], self.s[-1])
        k = np.clip(np.searchsorted(self.s, s, side='right') - 1, 0, len(self.s) - 2)
        w = ((s - self.s[k]) / (self.s[k + 1] - self.s[k]))[:, None]

        def lerp(v: np.ndarray) -> np.ndarray:
            return (1.0 - w) * v[k] + w * v[k + 1]

        return PathLimits(s, lerp(self.a), lerp(self.b), lerp(self.bound))

    def usage(self, sd: np.ndarray, sdd: np.ndarray) -> np.ndarray:
        """
        Return the share of each limit used (..., 24), in the order of LIMIT_NAMES.

        1 is at the limit; a tension's share is of its static margin, so 1 is a zero dynamic
        margin.
        """
        value = self.a * sdd[..., None] + self.b * (sd * sd)[..., None]
        with np.errstate(divide='ignore', invalid='ignore'):
            share = np.where(self.bound > 0.0, value / self.bound, np.inf)
        n = _N_TENSION
        acc = np.maximum(share[..., n:n + N_CABLES], share[..., n + N_CABLES:_LP_ROWS])
        speed = np.sqrt(np.maximum(share[..., _LP_ROWS:], 0.0))
        return np.concatenate([share[..., :n], acc, speed], axis=-1)

    def binding(self, sd: np.ndarray | None = None,
                sdd: np.ndarray | None = None) -> tuple[str, float]:
        """
        Return the most used limit over these rows and its path parameter.

        Without (sd, sdd): the smallest static tension margin.
        """
        if sd is None:
            k, j = np.unravel_index(int(np.argmin(self.bound[:, :_N_TENSION])),
                                    (len(self.s), _N_TENSION))
        else:
            usage = self.usage(sd, sdd)
            k, j = np.unravel_index(int(np.nanargmax(usage)), usage.shape)
        return LIMIT_NAMES[j], float(self.s[k])


_TOPPRA: dict = {}


def toppra_classes() -> dict:
    """
    Return toppra's algorithm module and the path and constraint classes built on it.

    Imported on first use (toppra imports matplotlib.pyplot and takes about a second).
    """
    if _TOPPRA:
        return _TOPPRA
    import toppra.algorithm
    from toppra.constraint import DiscretizationType, LinearConstraint
    from toppra.interpolator import AbstractGeometricPath

    class CableLengthPath(AbstractGeometricPath):
        """s -> L(s), the cable lengths of the pose spline (toppra's geometric path)."""

        def __init__(self, robot: HexapodRobot, spline: PoseSpline) -> None:
            self.robot, self.spline = robot, spline

        @property
        def dof(self) -> int:
            return N_CABLES

        @property
        def path_interval(self) -> np.ndarray:
            return np.array([0.0, self.spline.length])

        def __call__(self, path_positions: np.ndarray, order: int = 0) -> np.ndarray:
            jet = cable_jet(self.robot, self.spline.jet(path_positions))
            return (jet.lengths, jet.dl, jet.ddl)[order]

    class RowBlock(LinearConstraint):
        """Some columns of :func:`canonical_rows` as a toppra constraint (F = I, g = 0)."""

        def __init__(self, a: np.ndarray, b: np.ndarray, c: np.ndarray,
                     xbound: np.ndarray | None) -> None:
            super().__init__()
            self.params = (a, b, c, np.eye(a.shape[1]), np.zeros(a.shape[1]), None, xbound)
            self.set_discretization_type(DiscretizationType.Interpolation)
            self.identical = True
            self.dof = N_CABLES
            self._format_string = '    cable hexapod: tensions, winch speed and acceleration\n'

        def compute_constraint_params(self, path: Any, gridpoints: np.ndarray,
                                      *args: Any, **kwargs: Any) -> tuple:
            return self.params

    _TOPPRA.update(algorithm=toppra.algorithm, path=CableLengthPath, block=RowBlock)
    return _TOPPRA


def canonical_rows(rows: PathLimits, reserve: np.ndarray) -> tuple[np.ndarray, ...]:
    """
    Return TOPP-RA's canonical a u + b x + c <= 0 (stages, 24 (SUBDIVISION + 1)) and x bounds.

    The stages are every SUBDIVISION-th row (the spline's knots).  Stage i holds the rows at s_i
    and at the points s_i + q (s_{i+1} - s_i), q = 1/m, ..., 1, of the fine grid, where
    TOPP-RA's own model (u constant on the segment, x(s) = x_i + 2 (s - s_i) u) makes them
    linear in (u, x_i): the Interpolation scheme with m - 1 points inside each segment.  The
    speeds become x bounds: x is linear on a segment, so x_i and x_{i+1} below the smallest
    bound over the segment keep it below everywhere (seidel mishandles the nearly u-parallel
    rows L'^2 x <= v^2).  ``reserve`` (stages,): the share of each limit kept back, per
    segment.
    """
    m = SUBDIVISION
    idx = np.arange(0, len(rows.s), m)
    keep = rows.reserve_factor(np.r_[np.repeat(reserve[:-1], m), reserve[-1]])
    limit = keep * rows.bound
    n_stage = len(idx)
    a = np.empty((n_stage, (m + 1) * _LP_ROWS))
    b = np.empty_like(a)
    c = np.empty_like(a)
    for q in range(m + 1):
        j = np.minimum(idx + q, idx[-1])  # the last stage repeats its point
        frac = (rows.s[j] - rows.s[idx])[:, None]
        cols = slice(q * _LP_ROWS, (q + 1) * _LP_ROWS)
        a[:, cols] = rows.a[j, :_LP_ROWS] + 2.0 * frac * rows.b[j, :_LP_ROWS]
        b[:, cols] = rows.b[j, :_LP_ROWS]
        c[:, cols] = -limit[j, :_LP_ROWS]
    with np.errstate(divide='ignore'):
        xmax = np.min(limit[:, _LP_ROWS:] / rows.b[:, _LP_ROWS:], axis=1)
    seg = np.minimum(np.minimum.reduceat(xmax, idx[:-1]), xmax[idx[1:]])
    xbound = np.zeros((n_stage, 2))
    xbound[:, 1] = np.minimum(np.minimum(np.r_[seg, np.inf], np.r_[np.inf, seg]), _MAX_X)
    return a, b, c, xbound


@dataclass(frozen=True)
class PathProfile:
    """
    TOPP-RA's s(t): gridpoints s_i, s'_i, s''_i (constant on segment i), times t_i from 0.

    At rest at s_0 before 0 and at s_N after the end.  :meth:`smoothed` is its convolution with
    a triangular kernel, integrated piece by piece in coordinates local to each time (running
    integrals of s would grow like s t^2 and, differenced over 20 ms, lose the position of a
    long, slow motion to rounding).
    """

    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    t: np.ndarray

    @classmethod
    def from_velocities(cls, s: np.ndarray, sd: np.ndarray) -> 'PathProfile':
        """Return the profile of s' at the gridpoints (constant s'' on each segment)."""
        ds = np.diff(s)
        dt = 2.0 * ds / (sd[:-1] + sd[1:])
        sdd = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
        return cls(s, sd, sdd, np.r_[0.0, np.cumsum(dt)])

    @property
    def duration(self) -> float:
        """Return the duration of the optimal (unsmoothed) motion [s]."""
        return float(self.t[-1])

    def smoothed(self, t: np.ndarray, window: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return s_w, s_w', s_w'' at times t of the smoothed motion (from 0, lasting T + window).

        With h = window / 2 and c = t - h: s_w = int (h - |x|) s(c + x) dx / h^2 over
        |x| <= h, s_w' = (int_0^h s(c + x) dx - int_-h^0 s(c + x) dx) / h^2 and
        s_w'' = (s(c + h) - 2 s(c) + s(c - h)) / h^2.  Each segment's quadratic is expanded
        about c and integrated in x exactly.
        """
        h = 0.5 * window
        c = np.asarray(t, float) - h
        # segments: before the start, the N profile segments, after the end
        start = np.r_[-np.inf, self.t]
        end = np.r_[self.t, np.inf]
        ref = np.r_[self.t[0], self.t]
        s0 = np.r_[self.s[0], self.s]
        sd0 = np.r_[0.0, self.sd[:-1], 0.0]
        u = np.r_[0.0, self.sdd, 0.0]
        # every (time, segment) pair the window [c - h, c + h] overlaps
        first = np.searchsorted(start, c - h, side='right') - 1
        count = np.searchsorted(start, c + h, side='right') - first
        which = np.repeat(np.arange(len(c)), count)
        k = np.repeat(first - np.cumsum(count) + count, count) + np.arange(len(which))
        x_c = c[which]
        d = x_c - ref[k]
        alpha = s0[k] + sd0[k] * d + 0.5 * u[k] * d * d     # segment k's s about c, in x
        beta = sd0[k] + u[k] * d
        gamma = u[k]
        value = np.zeros(len(which))
        rate = np.zeros(len(which))
        for side, lo_, hi_ in ((-1.0, -h, 0.0), (1.0, 0.0, h)):  # kernel h + x, then h - x
            x0 = np.clip(start[k] - x_c, lo_, hi_)
            x1 = np.clip(end[k] - x_c, lo_, hi_)
            y0, y1 = x0 * x0, x1 * x1      # products: numpy's x ** 3 is 60 times slower
            p1, p2, p3, p4 = x1 - x0, y1 - y0, y1 * x1 - y0 * x0, y1 * y1 - y0 * y0
            q0 = alpha * p1 + beta * p2 / 2 + gamma * p3 / 6     # int s dx over the piece
            value += h * q0 - side * (alpha * p2 / 2 + beta * p3 / 3 + gamma * p4 / 8)
            rate += side * q0      # d/dc: int_0^h s - int_-h^0 s (by parts, K' = -sign x)
        value = np.bincount(which, value, len(c)) / h ** 2
        rate = np.bincount(which, rate, len(c)) / h ** 2
        ends = [self._position(c + x) for x in (-h, 0.0, h)]
        sdd = (ends[2] - 2.0 * ends[1] + ends[0]) / h ** 2
        return np.clip(value, self.s[0], self.s[-1]), np.maximum(rate, 0.0), sdd

    def _position(self, t: np.ndarray) -> np.ndarray:
        """Return s at times t (at rest outside the motion)."""
        k = np.clip(np.searchsorted(self.t, t, side='right') - 1, 0, len(self.sdd) - 1)
        d = np.clip(t, 0.0, self.duration) - self.t[k]
        return self.s[k] + self.sd[k] * d + 0.5 * self.sdd[k] * d * d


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


def _solve(tp: dict, lpath: Any, rows: PathLimits, reserve: np.ndarray) -> np.ndarray | None:
    """Return TOPP-RA's s' at the spline's knots (rest to rest), None if not controllable."""
    a, b, c, xbound = canonical_rows(rows, reserve)
    blocks = [tp['block'](a[:, k:k + BLOCK], b[:, k:k + BLOCK], c[:, k:k + BLOCK],
                          xbound if k == 0 else None) for k in range(0, a.shape[1], BLOCK)]
    algo = tp['algorithm'].TOPPRA(blocks, lpath, gridpoints=rows.s[::SUBDIVISION],
                                  solver_wrapper='seidel', parametrizer='ParametrizeConstAccel')
    _, sd, _ = algo.compute_parameterization(0.0, 0.0)
    if sd is None or not np.all(np.isfinite(sd)):
        return None
    sd = np.maximum(np.asarray(sd, float), 0.0)
    sd[0] = sd[-1] = 0.0
    return sd


def time_optimal_trajectory(robot: HexapodRobot, body: PlatformDynamics, path: CablePath,
                            constraint: ParametricConstraint,
                            limits: TrajectoryLimits) -> TimingResult:
    """
    Return the time-optimal, wrench-feasible timing of a planned path (module docstring).

    Failures name the limiting constraint and where (path parameter s of the spline) and carry
    no trajectory.
    """
    tp = toppra_classes()   # before the clock: imported once per process
    t_start = time.perf_counter()
    stats: dict = {}
    try:
        spline = PoseSpline.from_cable_path(path, constraint, robot.platform_radius)
    except ModelError as exc:
        return failure(TimingStatus.TIMING_INVALID, str(exc), stats)
    dev_p, dev_r = spline.deviation
    stats.update(corridor_deviation=[dev_p, dev_r], gridpoints=len(spline.knots))
    if dev_p > limits.corridor_translation or dev_r > limits.corridor_rotation:
        return failure(TimingStatus.TIMING_OUTSIDE_CORRIDOR,
                       f'the spline leaves the verified corridor by {dev_p:.3g} m, '
                       f'{dev_r:.3g} rad (tolerance {limits.corridor_translation:g} m, '
                       f'{limits.corridor_rotation:g} rad)', stats)
    knots = spline.knots
    fine = np.r_[(knots[:-1, None] + np.diff(knots)[:, None]
                  * np.arange(SUBDIVISION) / SUBDIVISION).ravel(), knots[-1]]
    try:
        rows = PathLimits.compute(robot, body, spline, fine, limits)
    except ModelError as exc:
        return failure(TimingStatus.TIMING_INFEASIBLE, str(exc), stats)
    if rows.bound[:, :_N_TENSION].min() <= 0.0:
        name, s_at = rows.binding()
        return failure(TimingStatus.TIMING_INFEASIBLE,
                       f'{name} is violated at rest at s = {s_at:.4g}', stats, name, s_at)
    lpath = tp['path'](robot, spline)
    grid = fine[::SUBDIVISION]
    reserve = np.full(len(grid), limits.safety)
    solves = []
    for attempt in range(ITERATIONS):
        t0 = time.perf_counter()
        sd = _solve(tp, lpath, rows, reserve)
        solves.append(time.perf_counter() - t0)
        stats.update(toppra_seconds=solves, iterations=attempt + 1)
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
            traj = _knots(robot, spline, profile, limits)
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


def passing_times(profile: PathProfile, targets: np.ndarray, window: float,
                  interval: float) -> np.ndarray:
    """
    Return the times (from 0) at which the smoothed s_w(t) passes path parameters ``targets``.

    Targets strictly inside the path: a table every interval / 4, then Newton (s_w' > 0).
    """
    total = profile.duration + window
    n = max(2, int(np.ceil(total / interval)) + 1)
    table = np.linspace(0.0, total, 4 * (n - 1) + 1)
    targets = np.asarray(targets, float)
    t = np.interp(targets, profile.smoothed(table, window)[0], table)
    for _ in range(2):   # from 2.5 ms apart, two steps reach rounding (s_w'' is bounded)
        s, sd, _ = profile.smoothed(t, window)
        t = np.clip(t - (s - targets) / np.maximum(sd, 1e-12), 0.0, total)
    return t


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
    n = len(t_fine)
    usage = np.r_[rows.usage(sd[:n], sdd[:n]).max(axis=1),
                  rows.at(s[n:]).usage(sd[n:], sdd[n:]).max(axis=1)]
    return t, usage


def knot_times(profile: PathProfile, path_knots: np.ndarray, window: float,
               interval: float) -> np.ndarray:
    """
    Return the times of the published knots, from 0 to the end (duration + window) exactly.

    When s_w(t) passes each knot of the pose spline (where the path's third derivative jumps,
    so that no quintic segment straddles one), and in between every ``interval`` at most.
    """
    total = profile.duration + window
    inner = passing_times(profile, np.asarray(path_knots, float)[1:-1], window, interval)
    base = np.unique(np.r_[0.0, inner, total])
    base = base[np.r_[True, np.diff(base) > 1e-9]]
    base[-1] = total
    gaps = np.diff(base)
    per = np.maximum(1, np.ceil(gaps / interval - 1e-9)).astype(int)
    seg = np.repeat(np.arange(len(gaps)), per)
    step = np.arange(len(seg)) - np.repeat(np.cumsum(per) - per, per)
    return np.r_[base[seg] + gaps[seg] * step / per[seg], base[-1]]


def _knots(robot: HexapodRobot, spline: PoseSpline, profile: PathProfile,
           limits: TrajectoryLimits) -> TimedTrajectory:
    """Return the published knots at :func:`knot_times`, at rest at both ends."""
    t = knot_times(profile, spline.knots, limits.smoothing_window, limits.knot_interval)
    s, sd, sdd = profile.smoothed(t, limits.smoothing_window)
    s[[0, -1]] = profile.s[[0, -1]]
    sd[[0, -1]] = sdd[[0, -1]] = 0.0
    jet = spline.jet(s)
    cables = cable_jet(robot, jet)
    dl, ddl = cables.dl, cables.ddl
    return TimedTrajectory(limits.start_time + t, cables.lengths, dl * sd[:, None],
                           dl * sdd[:, None] + ddl * (sd * sd)[:, None], jet.p, jet.rot,
                           matrix_to_quaternion(jet.rot))
