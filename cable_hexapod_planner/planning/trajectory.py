"""
Cable-length trajectories for the winch controllers: the limits, the knots and today's timing.

numpy, and the controller's spline compiled (no ROS).  A :class:`TimedTrajectory` is what is
published: knots (times from start, cable lengths, speeds and, from the time-optimal timing,
accelerations) with their poses.  The controller's interpolation model (:func:`hermite`) is
that of a ros2_control joint_trajectory_controller: a quintic Hermite spline per cable between
consecutive knots when accelerations are given, a cubic one through positions and velocities
otherwise.  The time-optimal timing is :mod:`.time_optimal`, the independent check
:mod:`.trajectory_check`, the flow from a found path to a verified trajectory :mod:`.timing`.

Quasi-static timing (:func:`time_parameterize`, ``trajectory.time_scaling: quasi_static``).
The knots are the path's samples; the path parameter u is the cumulative Chebyshev length of the
cable-length steps (u_{k+1} - u_k = max_i |L_{k+1,i} - L_{k,i}|), so |dL_i/du| <= 1 and the cable
speeds are bounded by the path speed w = du/dt.  A velocity profile w(u) is chosen as in a
trapezoidal profile: w <= max_speed, w^2 <= (a/2) / kappa at each vertex (kappa: the change of
direction dL/du there, the curvature part of the acceleration), and |dw/dt| <= a/2 by a forward
and a backward pass (0 at both ends).  Knot velocities are the three-point derivative of the
lengths in time, the end velocities 0.  Finally the whole trajectory is slowed uniformly by the
exact factor that brings the cubic spline's peak speed and acceleration within the limits
(stretching time by c divides velocities by c and accelerations by c^2).  It uses the slowest
winch's limits and ignores the inertia of the platform: the check replays it with the inertial
wrench.

The first point (the start pose, velocity 0) is at ``start_time`` > 0: the controller's current
state is the implicit point at time 0, so the segment before the first point holds the start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cable_path import CablePath
from ..model.jit import JIT, njit
from ..model.orientation import matrix_to_quaternion
from ..model.robot import N_CABLES
from ..settings import RowFields, section, TRAJECTORY

#: cable-length steps at or below this [m] count as repeated samples and are dropped
DUPLICATE_TOLERANCE = 1e-12
#: share of the acceleration limit given to the change of path speed (the rest: to curvature)
TANGENTIAL_SHARE = 0.5
#: the values of trajectory.time_scaling
TIME_OPTIMAL, QUASI_STATIC = 'time_optimal', 'quasi_static'
_ROWS = section(TRAJECTORY, 'trajectory')
#: rows given per winch (one number for all, or six)
_PER_WINCH = ('max_speed', 'max_acceleration')


@dataclass(frozen=True)
class TrajectoryLimits(RowFields):
    """
    The winch limits and the knobs of the timing: the rows trajectory.<field> of settings.

    max_speed and max_acceleration are given once for every winch or per winch and kept per
    winch (six numbers); :attr:`speed_limit` and :attr:`acceleration_limit` are them as arrays.
    """

    SECTION = 'trajectory'
    max_speed: tuple[float, ...] = _ROWS['max_speed'].default
    max_acceleration: tuple[float, ...] = _ROWS['max_acceleration'].default
    start_time: float = _ROWS['start_time'].default
    time_scaling: str = _ROWS['time_scaling'].default
    smoothing_window: float = _ROWS['smoothing_window'].default
    knot_interval: float = _ROWS['knot_interval'].default
    safety: float = _ROWS['safety'].default
    max_duration: float = _ROWS['max_duration'].default
    corridor_translation: float = _ROWS['corridor_translation'].default
    corridor_rotation: float = _ROWS['corridor_rotation'].default

    def __post_init__(self) -> None:
        for name in _PER_WINCH:                     # numpy arrays are checked as lists
            value = getattr(self, name)
            if isinstance(value, np.ndarray):
                object.__setattr__(self, name, value.tolist())
        super().__post_init__()
        for name in _PER_WINCH:
            per = np.broadcast_to(np.asarray(getattr(self, name), float), (N_CABLES,))
            object.__setattr__(self, name, tuple(float(v) for v in per))
        if self.knot_interval > 0.25 * self.smoothing_window:
            raise ValueError('trajectory.knot_interval must be <= trajectory.smoothing_window '
                             f'/ 4, got {self.knot_interval:g} > {self.smoothing_window:g} / 4')

    @property
    def speed_limit(self) -> np.ndarray:
        """Return max_speed per winch (6,) [m/s]."""
        return np.array(self.max_speed)

    @property
    def acceleration_limit(self) -> np.ndarray:
        """Return max_acceleration per winch (6,) [m/s^2]."""
        return np.array(self.max_acceleration)


def hermite(times: np.ndarray, lengths: np.ndarray, velocities: np.ndarray,
            accelerations: np.ndarray | None,
            t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return lengths, velocities, accelerations (M, J) of the controller's spline at times t.

    Quintic Hermite through (L, V, A) per segment when ``accelerations`` is given, cubic through
    (L, V) otherwise; held at the first and the last knot outside [t_0, t_N].  Compiled sample
    by sample (:func:`_hermite_kernel`).
    """
    times = np.ascontiguousarray(times, dtype=np.float64)
    t = np.ascontiguousarray(t, dtype=np.float64)
    lengths = np.ascontiguousarray(lengths, dtype=np.float64)
    n, j = lengths.shape
    out = tuple(np.zeros((len(t), j)) for _ in range(3))
    if n < 2:
        out[0][:] = lengths[0]
        return out
    quintic = accelerations is not None
    acc = np.ascontiguousarray(accelerations if quintic else np.zeros_like(lengths),
                               dtype=np.float64)
    _hermite_kernel(times, lengths, np.ascontiguousarray(velocities, dtype=np.float64), acc,
                    quintic, t, *out)
    return out


@njit(**JIT)
def _hermite_kernel(times, lengths, velocities, accelerations, quintic, t, pos, vel, acc):
    """
    Fill pos, vel, acc at times t (:func:`hermite`; rows outside [t_0, t_N] held, rates 0).

    On segment k, x = (t - t_k) / h in [0, 1] and the spline is sum c_i x^i with the knots'
    values and h-scaled derivatives at both ends (c_4 = c_5 = 0 for the cubic).
    """
    n = len(times)
    for m in range(len(t)):
        if t[m] < times[0] or t[m] > times[n - 1]:
            pos[m, :] = lengths[0] if t[m] < times[0] else lengths[n - 1]
            vel[m, :] = 0.0
            acc[m, :] = 0.0
            continue
        k = min(max(np.searchsorted(times, t[m], side='right') - 1, 0), n - 2)
        h = times[k + 1] - times[k]
        x = (t[m] - times[k]) / h
        for i in range(lengths.shape[1]):
            p0, p1 = lengths[k, i], lengths[k + 1, i]
            v0, v1 = h * velocities[k, i], h * velocities[k + 1, i]
            if quintic:
                a0, a1 = h * h * accelerations[k, i], h * h * accelerations[k + 1, i]
                c2 = 0.5 * a0
                c3 = 10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
                c4 = -15 * (p1 - p0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
                c5 = 6 * (p1 - p0) - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
            else:
                c2 = 3 * (p1 - p0) - 2 * v0 - v1
                c3 = 2 * (p0 - p1) + v0 + v1
                c4 = c5 = 0.0
            pos[m, i] = p0 + x * (v0 + x * (c2 + x * (c3 + x * (c4 + x * c5))))
            vel[m, i] = (v0 + x * (2 * c2 + x * (3 * c3 + x * (4 * c4 + x * 5 * c5)))) / h
            acc[m, i] = (2 * c2 + x * (6 * c3 + x * (12 * c4 + x * 20 * c5))) / (h * h)


@dataclass(frozen=True)
class TimedTrajectory:
    """
    A cable-length trajectory: N knots, times from start, SI units, base frame.

    time_from_start (N,) [s], strictly increasing, the first > 0
    lengths         (N, 6) [m]: winch positions (the inverse kinematics of the poses)
    velocities      (N, 6) [m/s]: 0 at the first and the last knot
    accelerations   (N, 6) [m/s^2], 0 at both ends (quintic interpolation), or None (cubic)
    positions       (N, 3) [m], rotations (N, 3, 3), quaternions (N, 4) x y z w: the poses
    """

    time_from_start: np.ndarray
    lengths: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray | None
    positions: np.ndarray
    rotations: np.ndarray
    quaternions: np.ndarray

    def __len__(self) -> int:
        return len(self.time_from_start)

    @property
    def duration(self) -> float:
        """Return the time_from_start of the last knot [s]."""
        return float(self.time_from_start[-1])

    def sample(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return lengths, speeds, accelerations (..., 6) at times t as the controller moves."""
        t = np.asarray(t, float)
        out = hermite(self.time_from_start, self.lengths, self.velocities, self.accelerations,
                      t.ravel())
        return tuple(a.reshape(t.shape + (N_CABLES,)) for a in out)


def cubic_peaks(times: np.ndarray, lengths: np.ndarray,
                velocities: np.ndarray) -> tuple[float, float]:
    """
    Return the exact peak |speed| and |acceleration| of the cubic Hermite through the knots.

    The acceleration is linear on a segment (its extremes are at the knots), the velocity
    quadratic (extremes at the knots and where the acceleration vanishes).
    """
    if len(times) < 2:
        return 0.0, 0.0
    h = np.diff(times)[:, None]
    delta = np.diff(lengths, axis=0)
    m0, m1 = h * velocities[:-1], h * velocities[1:]
    acc0 = (6 * delta - 4 * m0 - 2 * m1) / h ** 2
    acc1 = (-6 * delta + 2 * m0 + 4 * m1) / h ** 2
    peak_acc = float(max(np.abs(acc0).max(), np.abs(acc1).max()))
    a = -6 * delta + 3 * m0 + 3 * m1        # velocity (a x^2 + b x + c) / h
    b = 6 * delta - 4 * m0 - 2 * m1
    with np.errstate(divide='ignore', invalid='ignore'):
        x_star = np.where(a != 0, -b / (2 * a), -1.0)
    inside = (x_star > 0) & (x_star < 1)
    v_star = np.where(inside, np.abs(a * x_star ** 2 + b * x_star + m0) / h, 0.0)
    speed = np.maximum(np.abs(velocities[:-1]), np.abs(velocities[1:]))
    return float(max(speed.max(), v_star.max())), peak_acc


def _knot_velocities(times: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Three-point (non-uniform) derivative at the interior knots, 0 at both ends."""
    vel = np.zeros_like(lengths)
    if len(times) > 2:
        h0 = (times[1:-1] - times[:-2])[:, None]
        h1 = (times[2:] - times[1:-1])[:, None]
        d0 = (lengths[1:-1] - lengths[:-2]) / h0
        d1 = (lengths[2:] - lengths[1:-1]) / h1
        vel[1:-1] = (h0 * d1 + h1 * d0) / (h0 + h1)
    return vel


def _path_speed_profile(lengths: np.ndarray, max_speed: float,
                        max_acceleration: float) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev path steps du (N-1,) and the path speed w (N,) at the knots (0 at both ends)."""
    steps = np.diff(lengths, axis=0)
    du = np.abs(steps).max(axis=1)
    n = len(lengths)
    a_t = TANGENTIAL_SHARE * max_acceleration
    cap = np.full(n, max_speed)
    if n > 2:
        tangents = steps / du[:, None]
        kappa = np.abs(np.diff(tangents, axis=0)).max(axis=1) / (0.5 * (du[:-1] + du[1:]))
        with np.errstate(divide='ignore'):
            cap[1:-1] = np.minimum(cap[1:-1], np.sqrt((1.0 - TANGENTIAL_SHARE) * max_acceleration
                                                      / kappa))
    cap[0] = cap[-1] = 0.0
    w = cap.copy()
    for k in range(n - 1):                       # forward: accelerate at most a_t
        w[k + 1] = min(w[k + 1], np.sqrt(w[k] ** 2 + 2 * a_t * du[k]))
    for k in range(n - 2, -1, -1):               # backward: decelerate at most a_t
        w[k] = min(w[k], np.sqrt(w[k + 1] ** 2 + 2 * a_t * du[k]))
    return du, w


def time_parameterize(lengths: np.ndarray, limits: TrajectoryLimits,
                      positions: np.ndarray | None = None,
                      rotations: np.ndarray | None = None) -> TimedTrajectory:
    """
    Time the cable-length path ``lengths`` (N, 6) within the speed and acceleration limits.

    ``positions`` (N, 3) and ``rotations`` (N, 3, 3) are the poses of the samples (carried
    along for the check and the messages; NaN when not given).  Repeated samples are dropped,
    the last sample is kept.  The slowest winch's limits apply to all.  ValueError on bad
    input.
    """
    max_speed, max_acceleration = min(limits.max_speed), min(limits.max_acceleration)
    lengths = np.asarray(lengths, float)
    if lengths.ndim != 2 or lengths.shape[1] != N_CABLES or len(lengths) < 1:
        raise ValueError(f'lengths must have shape (N, {N_CABLES}) with N >= 1, '
                         f'got {lengths.shape}')
    if not np.all(np.isfinite(lengths)):
        raise ValueError('lengths must be finite')
    n_in = len(lengths)
    positions = (np.full((n_in, 3), np.nan) if positions is None
                 else np.asarray(positions, float))
    rotations = (np.full((n_in, 3, 3), np.nan) if rotations is None
                 else np.asarray(rotations, float))
    if positions.shape != (n_in, 3) or rotations.shape != (n_in, 3, 3):
        raise ValueError('positions and rotations must have one pose per length sample')
    keep = [0]
    for k in range(1, n_in):
        if np.abs(lengths[k] - lengths[keep[-1]]).max() > DUPLICATE_TOLERANCE:
            keep.append(k)
    if len(keep) > 1 and keep[-1] != n_in - 1:
        keep[-1] = n_in - 1                     # end exactly on the last sample
    idx = np.array(keep)
    lengths = lengths[idx]
    n = len(lengths)
    if n == 1:
        times = np.array([limits.start_time])
        velocities = np.zeros((1, N_CABLES))
    else:
        du, w = _path_speed_profile(lengths, max_speed, max_acceleration)
        a_t = TANGENTIAL_SHARE * max_acceleration
        wsum = w[:-1] + w[1:]
        with np.errstate(divide='ignore', invalid='ignore'):
            dt = np.where(wsum > 0, 2 * du / wsum, 2 * np.sqrt(du / a_t))
        tau = np.r_[0.0, np.cumsum(dt)]
        velocities = _knot_velocities(tau, lengths)
        peak_speed, peak_acceleration = cubic_peaks(tau, lengths, velocities)
        scale = max(1.0, peak_speed / max_speed, np.sqrt(peak_acceleration / max_acceleration))
        if scale > 1.0:
            scale *= 1.0 + 1e-6
            tau = tau * scale
            velocities = velocities / scale
        times = limits.start_time + tau
    rot = rotations[idx]
    quats = (matrix_to_quaternion(rot) if np.all(np.isfinite(rot))
             else np.full((n, 4), np.nan))
    return TimedTrajectory(times, lengths, velocities, None, positions[idx], rot, quats)


def time_cable_path(path: CablePath, limits: TrajectoryLimits) -> TimedTrajectory:
    """Return the quasi-static timing (:func:`time_parameterize`) of a CablePath."""
    return time_parameterize(path.cable_lengths, limits, path.positions, path.rotations)
