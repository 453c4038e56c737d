"""
Cable-length trajectories for the winch controllers: timing and the independent safety check.

Pure numpy (no ROS).  A planned :class:`~cable_hexapod_planner.planning.cable_path.CablePath`
is a dense sequence of poses with their cable lengths L_k (N, 6).  :func:`time_parameterize`
gives every sample a time so that no cable exceeds its maximum speed or acceleration, and
:func:`check_trajectory` verifies a timed trajectory against the robot model before it is
published.

Interpolation model.  The trajectory is what a ros2_control joint_trajectory_controller executes
when it is given positions *and* velocities: a cubic Hermite spline per cable between
consecutive points (positions L_k, velocities V_k at times t_k).  Its acceleration is linear on
each segment and its velocity quadratic, so the peak speed, peak acceleration and the extreme
lengths of the spline are computed exactly (:func:`hermite_extrema`), not sampled.

Timing.  The path parameter u is the cumulative Chebyshev length of the cable-length steps
(u_{k+1} - u_k = max_i |L_{k+1,i} - L_{k,i}|), so |dL_i/du| <= 1 and the cable speeds are bounded
by the path speed w = du/dt.  A velocity profile w(u) is chosen as in a trapezoidal profile:
w <= max_speed, w^2 <= (a/2) / kappa at each vertex (kappa: the change of direction dL/du there,
the curvature part of the acceleration), and |dw/dt| <= a/2 by a forward and a backward pass
(0 at both ends).  Knot velocities are the three-point derivative of the lengths in time, the
end velocities 0.  Finally the whole trajectory is slowed uniformly by the exact factor that
brings the spline's peak speed and acceleration within the limits (for a Hermite spline,
stretching time by c divides velocities by c and accelerations by c^2), so the result always
satisfies the limits, whatever the path.

The first point (the start pose, velocity 0) is at ``start_time`` > 0: the controller's current
state is the implicit point at time 0, so the segment before the first point holds the start.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .cable_path import CablePath
from .collisions import check_trajectory_collisions, MotionCheck
from ..model.collision import CollisionModel
from ..model.feasibility import evaluate, MARGIN_NAMES, tension_margins
from ..model.orientation import matrix_to_quaternion, quaternion_to_matrix
from ..model.robot import HexapodRobot, N_CABLES
from ..settings import section, TRAJECTORY

#: cable-length steps at or below this [m] count as repeated samples and are dropped
DUPLICATE_TOLERANCE = 1e-12
#: share of the acceleration limit given to the change of path speed (the rest: to curvature)
TANGENTIAL_SHARE = 0.5
#: relative slack allowed when comparing with the limits (floating point)
LIMIT_RTOL = 1e-9
#: knot lengths must match the inverse kinematics of the knot poses this closely [m]
IK_TOLERANCE = 1e-9


_ROWS = section(TRAJECTORY, 'trajectory')


@dataclass(frozen=True)
class TrajectoryLimits:
    """Winch limits and the time of the first point: the rows trajectory.<field> of settings."""

    max_speed: float = _ROWS['max_speed'].default
    max_acceleration: float = _ROWS['max_acceleration'].default
    start_time: float = _ROWS['start_time'].default

    def __post_init__(self) -> None:
        for f in fields(self):
            _ROWS[f.name].check(getattr(self, f.name))

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Return the field names: the parameters trajectory.<name>."""
        return tuple(f.name for f in fields(cls))


@dataclass(frozen=True)
class TimedTrajectory:
    """
    A cable-length trajectory: N points, times from start, SI units.

    time_from_start (N,) [s], strictly increasing, the first > 0
    lengths         (N, 6) [m]: winch positions (the inverse kinematics of the poses)
    velocities      (N, 6) [m/s]: 0 at the first and the last point
    positions       (N, 3) [m], rotations (N, 3, 3), quaternions (N, 4) x y z w: the poses
    indices         (N,) sample index in the source path of each point
    """

    time_from_start: np.ndarray
    lengths: np.ndarray
    velocities: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    quaternions: np.ndarray
    indices: np.ndarray

    def __len__(self) -> int:
        return len(self.time_from_start)

    @property
    def duration(self) -> float:
        """time_from_start of the last point [s]."""
        return float(self.time_from_start[-1])

    def sample(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lengths and velocities of the Hermite spline at times t (held before and after)."""
        t = np.asarray(t, float)
        times = self.time_from_start
        flat = np.atleast_1d(t).ravel()
        lengths = np.empty((flat.size, N_CABLES))
        speeds = np.zeros((flat.size, N_CABLES))
        before, after = flat <= times[0], flat >= times[-1]
        lengths[before] = self.lengths[0]
        lengths[after] = self.lengths[-1]
        inside = ~(before | after)
        if np.any(inside):
            k = np.clip(np.searchsorted(times, flat[inside], side='right') - 1, 0, len(times) - 2)
            h = (times[k + 1] - times[k])[:, None]
            s = ((flat[inside] - times[k]) / h[:, 0])[:, None]
            p0, p1 = self.lengths[k], self.lengths[k + 1]
            m0, m1 = h * self.velocities[k], h * self.velocities[k + 1]
            s2, s3 = s * s, s * s * s
            lengths[inside] = ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0
                               + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1)
            speeds[inside] = ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * m0
                              + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * m1) / h
        shape = t.shape + (N_CABLES,)
        return lengths.reshape(shape), speeds.reshape(shape)


@dataclass(frozen=True)
class SplineExtrema:
    """Exact extremes of a cubic Hermite spline over all its segments and cables."""

    peak_speed: float           # max |dL/dt| [m/s]
    peak_acceleration: float    # max |d2L/dt2| [m/s^2]
    min_length: np.ndarray      # (6,) smallest length of each cable [m]
    max_length: np.ndarray      # (6,) largest length of each cable [m]


def hermite_extrema(times: np.ndarray, lengths: np.ndarray,
                    velocities: np.ndarray) -> SplineExtrema:
    """Peak speed and acceleration and the length range of the spline through the knots."""
    times = np.asarray(times, float)
    lengths = np.asarray(lengths, float)
    velocities = np.asarray(velocities, float)
    if len(times) < 2:
        return SplineExtrema(0.0, 0.0, lengths.min(axis=0), lengths.max(axis=0))
    h = np.diff(times)[:, None]
    delta = np.diff(lengths, axis=0)
    m0, m1 = h * velocities[:-1], h * velocities[1:]
    # acceleration is linear in s: its extremes are at the knots
    acc0 = (6 * delta - 4 * m0 - 2 * m1) / h ** 2
    acc1 = (-6 * delta + 2 * m0 + 4 * m1) / h ** 2
    peak_acc = float(max(np.abs(acc0).max(), np.abs(acc1).max()))
    # velocity (1/h) (a s^2 + b s + c): extremes at s = 0, 1 and where the acceleration vanishes
    a = -6 * delta + 3 * m0 + 3 * m1
    b = 6 * delta - 4 * m0 - 2 * m1
    c = m0
    speed = np.maximum(np.abs(velocities[:-1]), np.abs(velocities[1:]))
    with np.errstate(divide='ignore', invalid='ignore'):
        s_star = np.where(a != 0, -b / (2 * a), -1.0)
    inside = (s_star > 0) & (s_star < 1)
    v_star = np.where(inside, np.abs(a * s_star ** 2 + b * s_star + c) / h, 0.0)
    peak_speed = float(max(speed.max(), v_star.max()))
    # lengths: extremes at the knots and at the real roots of the velocity in (0, 1)
    lo = lengths.min(axis=0).copy()
    hi = lengths.max(axis=0).copy()
    disc = b * b - 4 * a * c
    with np.errstate(divide='ignore', invalid='ignore'):
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        roots = [np.where(a != 0, (-b + sq) / (2 * a), np.where(b != 0, -c / b, np.nan)),
                 np.where(a != 0, (-b - sq) / (2 * a), np.nan)]
    p0, p1 = lengths[:-1], lengths[1:]
    for s in roots:
        ok = np.isfinite(s) & (s > 0) & (s < 1)
        s = np.where(ok, s, 0.0)
        s2, s3 = s * s, s * s * s
        value = ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0
                 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1)
        lo = np.minimum(lo, np.where(ok, value, np.inf).min(axis=0))
        hi = np.maximum(hi, np.where(ok, value, -np.inf).max(axis=0))
    return SplineExtrema(peak_speed, peak_acc, lo, hi)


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
    along for the check and the messages; NaN when not given).  Repeated samples are dropped
    (``indices`` tells which were kept).  ValueError on bad input.
    """
    max_speed, max_acceleration = limits.max_speed, limits.max_acceleration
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
        ext = hermite_extrema(tau, lengths, velocities)
        scale = max(1.0, ext.peak_speed / max_speed,
                    np.sqrt(ext.peak_acceleration / max_acceleration))
        if scale > 1.0:
            scale *= 1.0 + 1e-6
            tau = tau * scale
            velocities = velocities / scale
        times = limits.start_time + tau
    rot = rotations[idx]
    quats = (matrix_to_quaternion(rot) if np.all(np.isfinite(rot))
             else np.full((n, 4), np.nan))
    return TimedTrajectory(times, lengths, velocities, positions[idx], rot, quats, idx)


def time_cable_path(path: CablePath, limits: TrajectoryLimits) -> TimedTrajectory:
    """:func:`time_parameterize` of a CablePath (its cable lengths and poses)."""
    return time_parameterize(path.cable_lengths, limits, path.positions, path.rotations)


@dataclass(frozen=True)
class TrajectoryCheck:
    """Outcome of :func:`check_trajectory`; ``reason`` is empty when ``ok``."""

    ok: bool
    reason: str
    peak_speed: float = float('nan')
    peak_acceleration: float = float('nan')
    min_tension_margin: float = float('nan')
    min_length_margin: float = float('nan')
    poses_checked: int = 0
    collision: MotionCheck | None = None


def _slerp_midpoints(rotations: np.ndarray) -> np.ndarray:
    """Rotation halfway between consecutive rotations (geodesic midpoint)."""
    q0 = matrix_to_quaternion(rotations[:-1])
    q1 = matrix_to_quaternion(rotations[1:])
    dot = np.einsum('ij,ij->i', q0, q1)
    q1 = np.where(dot[:, None] < 0, -q1, q1)
    mid = q0 + q1
    mid /= np.linalg.norm(mid, axis=1, keepdims=True)
    return quaternion_to_matrix(mid)


def check_trajectory(robot: HexapodRobot, traj: TimedTrajectory, limits: TrajectoryLimits,
                     collision: CollisionModel | None = None) -> TrajectoryCheck:
    """
    Independent check of a timed trajectory before it is sent to the winches.

    Checks: finite values and consistent shapes; times strictly increasing from > 0; velocity 0
    at the last point; the knot lengths are the inverse kinematics of the knot poses; every knot
    pose and every midpoint pose (linear position, geodesic rotation) is wrench-feasible (all 24
    margins > 0) with det J of one sign; the spline's lengths stay inside the length limits; its
    peak speed and acceleration are within the limits; with a collision model, the knots and the
    motion between them are collision-free (:func:`~.collisions.check_trajectory_collisions`).
    """
    t, L, V = traj.time_from_start, traj.lengths, traj.velocities
    n = len(t)

    def fail(reason: str, **kw) -> TrajectoryCheck:
        return TrajectoryCheck(False, reason, **kw)

    if n < 1 or L.shape != (n, N_CABLES) or V.shape != (n, N_CABLES) \
            or traj.positions.shape != (n, 3) or traj.rotations.shape != (n, 3, 3):
        return fail('inconsistent trajectory shapes')
    for name, arr in (('time_from_start', t), ('lengths', L), ('velocities', V),
                      ('poses', traj.positions), ('rotations', traj.rotations)):
        if not np.all(np.isfinite(arr)):
            return fail(f'non-finite {name}')
    if t[0] <= 0:
        return fail(f'the first time_from_start is {t[0]:.6g} s, not > 0')
    if n > 1 and np.any(np.diff(t) <= 0):
        k = int(np.argmin(np.diff(t)))
        return fail(f'time_from_start not strictly increasing at point {k + 1}')
    if np.any(V[-1] != 0.0):
        return fail('the velocity at the last point is not 0')
    ev = evaluate(robot, traj.positions, traj.rotations)
    ik_error = float(np.abs(ev.lengths - L).max())
    if ik_error > IK_TOLERANCE:
        k = int(np.argmax(np.abs(ev.lengths - L).max(axis=1)))
        return fail(f'cable lengths at point {k} differ from the inverse kinematics of its pose '
                    f'by {ik_error:.3g} m')
    poses = [ev]
    if n > 1:
        mid_p = 0.5 * (traj.positions[:-1] + traj.positions[1:])
        poses.append(evaluate(robot, mid_p, _slerp_midpoints(traj.rotations)))
    for kind, e in zip(('point', 'midpoint'), poses):
        bad = np.flatnonzero(~e.feasible)
        if bad.size:
            k = int(bad[0])
            worst = int(np.argmin(e.margins[k]))
            return fail(f'pose at {kind} {k} is not wrench-feasible '
                        f'({MARGIN_NAMES[worst]} margin {e.margins[k, worst]:.4g})')
    det = np.concatenate([e.det_J for e in poses])
    if not (np.all(det > 0) or np.all(det < 0)):
        return fail('det J changes sign along the trajectory')
    ext = hermite_extrema(t, L, V)
    max_speed, max_acceleration = limits.max_speed, limits.max_acceleration
    tension = float(min(tension_margins(e.margins).min() for e in poses))
    length_margin = float(min((ext.min_length - robot.length_min).min(),
                              (robot.length_max - ext.max_length).min()))
    info = {'peak_speed': ext.peak_speed, 'peak_acceleration': ext.peak_acceleration,
            'min_tension_margin': tension, 'min_length_margin': length_margin,
            'poses_checked': sum(len(e.det_J) for e in poses)}
    if length_margin <= 0:
        return fail('a cable length leaves its limits between points '
                    f'(margin {length_margin:.4g} m)', **info)
    if ext.peak_speed > max_speed * (1 + LIMIT_RTOL):
        return fail(f'peak cable speed {ext.peak_speed:.6g} m/s exceeds {max_speed:g} m/s', **info)
    if ext.peak_acceleration > max_acceleration * (1 + LIMIT_RTOL):
        return fail(f'peak cable acceleration {ext.peak_acceleration:.6g} m/s^2 exceeds '
                    f'{max_acceleration:g} m/s^2', **info)
    if collision is not None:
        info['collision'] = check_trajectory_collisions(collision, traj)
        if not info['collision'].ok:
            return fail(f"not collision-free: {info['collision'].reason}", **info)
    return TrajectoryCheck(True, '', **info)
