"""
The independent check of a timed trajectory before anything moves (Eqs. 1-9 in motion).

Input: the published knots alone (times, cable lengths, velocities and, if given,
accelerations) and the knot poses; nothing of the timing's spline or derivative code is used.
The check replays the trajectory as the winch controller executes it (:func:`.trajectory.hermite`:
quintic when accelerations are given, cubic otherwise; the start held before the first knot and
the end after the last) at ``rate`` >= 1 kHz and at least MIN_SAMPLES_PER_INTERVAL samples
between any two knots (:func:`replay`), and at every sample:

1. the pose the cables impose: forward kinematics of the sampled lengths (Newton on the six
   lengths, J^T being their Jacobian for a twist about O);
2. the platform's angular velocity, acceleration and angular acceleration from the cable
   speeds and accelerations the winches execute, the cable-rate kinematics inverted exactly at
   those poses (:func:`platform_motion`), hence the inertial wrench and the dynamic tensions
   f = J^-1 (w0 + w_in) (:func:`..model.dynamics_kernels.motion_tensions`, compiled): the 24
   margins of f -/+ v and the lengths (:func:`model_margins`);
3. winch speeds and accelerations (the spline's derivatives) against the limits
   (:func:`winch_margins`);
4. the lengths against the inverse kinematics of reference poses interpolated independently
   between the knot poses (cubic spline in time for p, RotationSpline for R): the knots are
   dense enough to follow the planned path (:func:`corridor_margins`);
5. det J of one sign, J nonsingular, the forward kinematics converged.

Composable: every limit is a :class:`SampleMargins` family (names, margins per sample, the
widths that make them comparable) computed from the replay by a :data:`SampleCheck`;
:func:`check_trajectory` takes further families (``extra_checks``, e.g. obstacle clearances)
and names the worst sample over all of them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, RotationSpline

from .trajectory import hermite, TimedTrajectory, TrajectoryLimits
from ..model.dynamics import DynamicFeasibility, PlatformDynamics
from ..model.dynamics_kernels import motion_tensions
from ..model.feasibility import cables, MARGIN_NAMES, margin_widths
from ..model.kinematics_kernels import forward_kinematics_kernel, platform_motion_kernel
from ..model.robot import HexapodRobot, N_CABLES

#: the smallest replay rate [Hz]
MIN_RATE = 1000.0
#: samples per knot interval at least (besides the rate)
MIN_SAMPLES_PER_INTERVAL = 4
#: knot lengths must equal the inverse kinematics of the knot poses this closely [m]
KNOT_IK_TOLERANCE = 1e-9
#: the replayed lengths must equal the IK of the interpolated knot poses this closely [m]
IK_TOLERANCE = 1e-4
#: forward kinematics: converged when no length differs by more than this [m]
FK_TOLERANCE = 1e-12
#: relative slack allowed on the speed and acceleration limits (floating point)
LIMIT_RTOL = 1e-9


@dataclass(frozen=True)
class Replay:
    """
    The trajectory as the winches execute it, at the check's sample times (M,).

    lengths, speeds, accelerations (M, 6): the controller's spline; positions, rotations: the
    forward kinematics of the lengths; omega, acceleration (p''), alpha: the motion the cable
    rates impose on those poses (:func:`platform_motion`);
    ik_error (M, 6): |lengths - IK(independently interpolated knot poses)|; dynamic: the
    tensions and margins in motion (f0 = J^-1 w0 at the same poses); knot_index (N,): the
    sample of each knot; fk_residual: the largest forward-kinematics residual [m].
    """

    times: np.ndarray
    lengths: np.ndarray
    speeds: np.ndarray
    accelerations: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    omega: np.ndarray
    acceleration: np.ndarray
    alpha: np.ndarray
    ik_error: np.ndarray
    dynamic: DynamicFeasibility
    knot_index: np.ndarray
    fk_residual: float


@dataclass(frozen=True)
class SampleMargins:
    """
    One family of limits at the replay's samples: margin = limit - value, violated at <= 0.

    names (K,), margins (M, K) in the limits' units, widths (K,) the scale that makes families
    comparable (the worst sample is the smallest margin / width), slack (K,) a tolerance added
    before comparing with 0 (floating point).
    """

    names: tuple[str, ...]
    margins: np.ndarray
    widths: np.ndarray
    slack: np.ndarray | None = None


#: a family of limits computed from the replay (robot and replay in, margins out)
SampleCheck = Callable[[HexapodRobot, Replay], SampleMargins]


@dataclass(frozen=True)
class TrajectoryCheck:
    """
    Outcome of :func:`check_trajectory`; ``reason`` is empty when ``ok``.

    worst_*: the sample with the smallest relative margin over every family (violated when not
    ok): time [s], limit name (e.g. tension_low[3], speed[2], ik[1]), cable (1-6, 0 if none)
    and its margin (limit minus value, in the limit's unit).  replay: the samples (None when the
    knots were refused before replaying them).
    """

    ok: bool
    reason: str
    worst_time: float = float('nan')
    worst_limit: str = ''
    worst_cable: int = 0
    worst_margin: float = float('nan')
    min_tension_margin: float = float('nan')
    min_length_margin: float = float('nan')
    peak_speed: float = float('nan')
    peak_acceleration: float = float('nan')
    max_ik_error: float = float('nan')
    samples: int = 0
    replay: Replay | None = None


def sample_times(times: np.ndarray, rate: float) -> np.ndarray:
    """Return every knot time and, between knots, at least max(4, h * rate) even samples."""
    times = np.asarray(times, float)
    if len(times) < 2:
        return times.copy()
    h = np.diff(times)
    per = np.maximum(MIN_SAMPLES_PER_INTERVAL, np.ceil(h * rate - 1e-9)).astype(int)
    seg = np.repeat(np.arange(len(h)), per)
    step = np.arange(len(seg)) - np.repeat(np.cumsum(per) - per, per)
    return np.r_[times[seg] + h[seg] * step / per[seg], times[-1]]


def forward_kinematics(robot: HexapodRobot, lengths: np.ndarray, p: np.ndarray,
                       rot: np.ndarray, max_iterations: int = 30
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the poses (p, R) with the given cable lengths (M, 6), by Newton from (p, R).

    Residual r_i = |p + R b_i - a_i| - L_i; dr = J^T [v_O; omega] for a twist about O, so each
    step solves J^T xi = -r, rotates R by omega and moves p by v_O + omega x p.  Also returns
    the final largest |r| per pose (NaN where J^T became singular).  Compiled pose by pose
    (model/kinematics_kernels.py).
    """
    p = np.array(p, dtype=np.float64, order='C')
    rot = np.array(rot, dtype=np.float64, order='C')
    res = np.full(len(p), np.inf)
    forward_kinematics_kernel(robot.base_anchors, robot.platform_anchors,
                              np.ascontiguousarray(lengths, dtype=np.float64), p, rot,
                              FK_TOLERANCE, max_iterations, res)
    return p, rot, res


def platform_motion(robot: HexapodRobot, p: np.ndarray, rot: np.ndarray, speeds: np.ndarray,
                    accelerations: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return omega, p'' and alpha (M, 3) of poses whose cables move at the given rates (M, 6).

    The cable-rate kinematics inverted exactly (no finite differences, whose noise a heavy
    platform would turn into newtons): L' = J^T [v_O; omega] gives the twist about O, so
    p' = v_O + omega x p; with r_i = R b_i and d_i' = p' + omega x r_i,
    L_i'' = u_i . (p'' + alpha x r_i + omega x (omega x r_i)) + (|d_i'|^2 - L_i'^2) / L_i is
    linear in (p'', alpha) with the rows [u_i, r_i x u_i].  Compiled pose by pose
    (model/kinematics_kernels.py); NaN where a system is singular.
    """
    p, rot = np.ascontiguousarray(p, dtype=np.float64), np.ascontiguousarray(rot, dtype=np.float64)
    omega, p_ddot, alpha = np.empty_like(p), np.empty_like(p), np.empty_like(p)
    platform_motion_kernel(robot.base_anchors, robot.platform_anchors, p, rot,
                           np.ascontiguousarray(speeds, dtype=np.float64),
                           np.ascontiguousarray(accelerations, dtype=np.float64),
                           omega, p_ddot, alpha)
    return omega, p_ddot, alpha


def knot_problem(robot: HexapodRobot, traj: TimedTrajectory) -> str:
    """
    Return why the knots cannot be replayed ('' when they can).

    Shapes, finite values, times strictly increasing from > 0, rest at both ends, knot lengths
    equal to the inverse kinematics of the knot poses.
    """
    t = np.asarray(traj.time_from_start, float)
    n = len(t) if t.ndim == 1 else 0
    arrays = [(traj.lengths, (n, N_CABLES)), (traj.velocities, (n, N_CABLES)),
              (traj.positions, (n, 3)), (traj.rotations, (n, 3, 3))]
    if traj.accelerations is not None:
        arrays.append((traj.accelerations, (n, N_CABLES)))
    if n < 1 or any(np.shape(a) != s for a, s in arrays):
        return 'inconsistent trajectory shapes'
    if not (np.all(np.isfinite(t)) and all(np.all(np.isfinite(a)) for a, _ in arrays)):
        return 'non-finite values in the trajectory'
    if t[0] <= 0.0:
        return f'the first time_from_start is {t[0]:.6g} s, not > 0'
    if np.any(np.diff(t) <= 0.0):
        return f'time_from_start not strictly increasing at knot {int(np.argmin(np.diff(t))) + 1}'
    ends = [traj.velocities[0], traj.velocities[-1]]
    if traj.accelerations is not None:
        ends += [traj.accelerations[0], traj.accelerations[-1]]
    if any(np.any(e != 0.0) for e in ends):
        return 'the first and last knots are not at rest (velocity and acceleration 0)'
    knot_ik = np.abs(cables(robot, traj.positions, traj.rotations)[1] - traj.lengths)
    if knot_ik.max() > KNOT_IK_TOLERANCE:
        k, i = np.unravel_index(int(np.argmax(knot_ik)), knot_ik.shape)
        return (f'knot {k} (t = {t[k]:.4f} s): cable {i + 1} length differs from the inverse '
                f'kinematics of its pose by {knot_ik[k, i]:.3g} m')
    return ''


def replay(robot: HexapodRobot, body: PlatformDynamics, traj: TimedTrajectory,
           rate: float = MIN_RATE) -> Replay:
    """Execute valid knots (:func:`knot_problem`) at :func:`sample_times` (module docstring)."""
    t = np.asarray(traj.time_from_start, float)
    ts = sample_times(t, rate)
    lengths, speeds, accelerations = hermite(t, traj.lengths, traj.velocities,
                                             traj.accelerations, ts)
    if len(t) > 1:
        ref_p = CubicSpline(t, traj.positions, axis=0, bc_type='clamped')(ts)
        ref_rot = RotationSpline(t, Rotation.from_matrix(traj.rotations))(ts).as_matrix()
    else:
        ref_p, ref_rot = traj.positions[[0] * len(ts)], traj.rotations[[0] * len(ts)]
    ik_error = np.abs(cables(robot, ref_p, ref_rot)[1] - lengths)
    fk_p, fk_rot, fk_res = forward_kinematics(robot, lengths, ref_p, ref_rot)
    omega, p_ddot, alpha = platform_motion(robot, fk_p, fk_rot, speeds, accelerations)
    dyn = motion_tensions(robot, body, fk_p, fk_rot, omega, p_ddot, alpha)
    return Replay(ts, lengths, speeds, accelerations, fk_p, fk_rot, omega, p_ddot, alpha,
                  ik_error, dyn, np.searchsorted(ts, t), float(fk_res.max()))


def model_margins(robot: HexapodRobot, smp: Replay) -> SampleMargins:
    """Return the 24 margins of Eqs. 3, 8, 9 in motion (f -/+ v and the lengths)."""
    return SampleMargins(MARGIN_NAMES, smp.dynamic.margins, margin_widths(robot))


def winch_margins(limits: TrajectoryLimits) -> SampleCheck:
    """Return the check of the winch speeds and accelerations against ``limits``."""
    vmax, amax = limits.speed_limit, limits.acceleration_limit
    names = tuple(f'{kind}[{i + 1}]' for kind in ('speed', 'acceleration')
                  for i in range(N_CABLES))

    def margins(robot: HexapodRobot, smp: Replay) -> SampleMargins:
        return SampleMargins(names, np.concatenate([vmax - np.abs(smp.speeds),
                                                    amax - np.abs(smp.accelerations)], axis=1),
                             np.r_[vmax, amax], LIMIT_RTOL * np.r_[vmax, amax])

    return margins


def corridor_margins(robot: HexapodRobot, smp: Replay) -> SampleMargins:
    """Return IK_TOLERANCE minus the replayed lengths' distance from the knot poses' IK."""
    return SampleMargins(tuple(f'ik[{i + 1}]' for i in range(N_CABLES)),
                         IK_TOLERANCE - smp.ik_error, np.full(N_CABLES, IK_TOLERANCE))


def _cable(name: str) -> int:
    """Return the cable of a per-cable limit name such as speed[3] (0 if it names none)."""
    head, _, tail = name.partition('[')
    return int(tail[:-1]) if tail[:-1].isdigit() and head != name else 0


def check_trajectory(robot: HexapodRobot, body: PlatformDynamics, traj: TimedTrajectory,
                     limits: TrajectoryLimits, extra_checks: Sequence[SampleCheck] = (),
                     rate: float = MIN_RATE) -> TrajectoryCheck:
    """
    Check a timed trajectory independently and densely before it is published.

    Every family of :func:`model_margins`, :func:`winch_margins`, :func:`corridor_margins`
    and ``extra_checks`` must stay > 0 at every sample of the replay at ``rate`` >= 1 kHz, with
    det J of one sign; the worst sample is named (module docstring).
    """
    if not rate >= MIN_RATE:
        raise ValueError(f'the check replays at >= {MIN_RATE:g} Hz, got rate {rate!r}')
    why = knot_problem(robot, traj)
    if why:
        return TrajectoryCheck(False, why)
    smp = replay(robot, body, traj, rate)
    families = [f(robot, smp) for f in (model_margins, winch_margins(limits), corridor_margins,
                                        *extra_checks)]
    names = [n for f in families for n in f.names]
    raw = np.concatenate([f.margins for f in families], axis=1)
    slack = np.concatenate([np.zeros(len(f.names)) if f.slack is None else f.slack
                            for f in families])
    width = np.concatenate([f.widths for f in families])
    rel = np.where(np.isnan(raw), -np.inf, raw + slack) / width
    k, j = np.unravel_index(int(np.argmin(rel)), rel.shape)
    ts, dyn = smp.times, smp.dynamic
    info: dict[str, Any] = {
        'worst_time': float(ts[k]), 'worst_limit': names[j], 'worst_cable': _cable(names[j]),
        'worst_margin': float(raw[k, j]),
        'min_tension_margin': float(dyn.margins[:, :12].min()),
        'min_length_margin': float(dyn.margins[:, 12:].min()),
        'peak_speed': float(np.abs(smp.speeds).max()),
        'peak_acceleration': float(np.abs(smp.accelerations).max()),
        'max_ik_error': float(smp.ik_error.max()), 'samples': len(ts), 'replay': smp}
    if not smp.fk_residual <= 1e3 * FK_TOLERANCE:      # NaN too
        return TrajectoryCheck(False, 'forward kinematics did not converge (residual '
                               f'{smp.fk_residual:.3g} m)', **info)
    det = dyn.det_J
    bad = np.flatnonzero(~dyn.nonsingular | (np.sign(det) != np.sign(det[0])))
    if bad.size:
        info['worst_time'] = float(ts[bad[0]])
        what = 'is singular' if not dyn.nonsingular[bad[0]] else 'changes sign'
        return TrajectoryCheck(False, f'det J {what} at t = {ts[bad[0]]:.4f} s', **info)
    if raw[k, j] + slack[j] <= 0.0:
        cable = info['worst_cable']
        where = f'cable {cable}, ' if cable else ''
        return TrajectoryCheck(False, f'{names[j]} violated at t = {ts[k]:.4f} s ({where}'
                               f'margin {raw[k, j]:.4g})', **info)
    return TrajectoryCheck(True, '', **info)
