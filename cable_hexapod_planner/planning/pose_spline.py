"""
A C2 geometric path through the planner's verified samples, with analytic derivatives.

The planner's path is a polyline in the constraint parameters lambda (Eq. 14), samples at most
delta apart, each verified against Eqs. 1-9.  Timing needs first and second derivatives along
the path, so the poses are interpolated by not-a-knot cubic splines of the position p and of
the unit quaternion q (x, y, z, w; one hemisphere along the path) over the arc length s of the
samples' poses (each step sqrt((|dp| / rho)^2 + angle^2), so 1 rad weighs like rho metres).
Neither choice has a singular point: the tilt-and-torsion angles do at theta = 0 (and a
sphere's parameters at its poles), where a path may turn through phi at almost no rotation
and a spline over those parameters swings far from the samples.  The spline passes through
every verified sample but those within MIN_KNOT_STEP of the last knot; between samples it
deviates from the lambda-linear path by :attr:`PoseSpline.deviation` (measured at
construction and held to the corridor by the timing).

Angular velocity.  R(s) = R(q(s) / |q(s)|), so with g = |q|^2 (world frame)
omega = 2 vec(q' q*) / g and omega' = 2 vec(q'' q*) / g - 2 (q . q') / g omega, the vector
part of q' q'* being zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from .cable_path import CablePath
from ..model.constraints import ParametricConstraint
from ..model.orientation import (matrix_to_quaternion, quaternion_to_matrix, so3_distance,
                                 tilt_torsion_to_matrix)
from ..model.robot import cross, HexapodRobot, ModelError

#: a sample at most this far (in s) past the last knot adds no knot: knots closer than this
#: make the cubic spline ill-conditioned (a GBF path of Robot 2 through its sphere's pole had
#: steps of 1e-10 beside a turn, and the spline's curvature there asked for a 2e4 s timing)
MIN_KNOT_STEP = 1e-6
#: the constraint parameters must reproduce the path's poses this closely [m, rad]
PARAMS_TOLERANCE = 1e-7
#: points per sample interval at which the deviation from the verified polyline is measured
DEVIATION_POINTS = 7


def angular_rates(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Return omega and d omega / ds (world frame, (..., 3)) of R(q(s) / |q(s)|) (docstring)."""
    g = np.sum(q * q, axis=-1, keepdims=True)
    w = 2.0 * _vector_part_times_conjugate(dq, q) / g
    dw = (2.0 * _vector_part_times_conjugate(ddq, q)
          - 2.0 * np.sum(q * dq, axis=-1, keepdims=True) * w) / g
    return w, dw


def _vector_part_times_conjugate(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return the vector part of a b* for quaternions (..., 4) in the order x, y, z, w."""
    return b[..., 3:] * a[..., :3] - a[..., 3:] * b[..., :3] - cross(a[..., :3], b[..., :3])


@dataclass(frozen=True)
class PoseJet:
    """
    A pose and its first two derivatives along the path parameter s (F1, SI).

    dp = dp/ds, ddp = d2p/ds2; w = angular velocity per unit s (omega = w s'), dw = dw/ds, so
    alpha = w s'' + dw s'^2.
    """

    s: np.ndarray
    p: np.ndarray
    rot: np.ndarray
    dp: np.ndarray
    ddp: np.ndarray
    w: np.ndarray
    dw: np.ndarray


@dataclass(frozen=True)
class CableJet:
    """
    Cable lengths and their s-derivatives at a pose jet (..., 6), with the unit vectors.

    d_i = p + R b_i - a_i, d_i' = p' + w x R b_i, d_i'' = p'' + w' x R b_i + w x (w x R b_i);
    L' = u . d', L'' = u . d'' + (|d'|^2 - L'^2) / L (Eqs. 1-2 differentiated).
    """

    lengths: np.ndarray
    dl: np.ndarray
    ddl: np.ndarray
    unit_vectors: np.ndarray


def cable_jet(robot: HexapodRobot, jet: PoseJet) -> CableJet:
    """Return L, dL/ds, d2L/ds2 and u_i of a pose jet (CableJet)."""
    rb = robot.platform_anchors @ np.swapaxes(jet.rot, -1, -2)  # (..., 6, 3)
    d = jet.p[..., None, :] + rb - robot.base_anchors
    length = np.linalg.norm(d, axis=-1)
    u = d / length[..., None]
    w = jet.w[..., None, :]
    d1 = jet.dp[..., None, :] + cross(w, rb)
    d2 = jet.ddp[..., None, :] + cross(jet.dw[..., None, :], rb) + cross(w, cross(w, rb))
    dl = np.einsum('...ij,...ij->...i', u, d1)
    ddl = (np.einsum('...ij,...ij->...i', u, d2)
           + (np.einsum('...ij,...ij->...i', d1, d1) - dl * dl) / length)
    return CableJet(length, dl, ddl, u)


def _knot_samples(s: np.ndarray) -> np.ndarray:
    """
    Return the samples at arc lengths s that are knots: each > MIN_KNOT_STEP past the last.

    The last sample is one (in place of a knot too close before it); a path shorter than
    MIN_KNOT_STEP has its two ends, one of a single pose (s = 0 all along) only its start.
    """
    idx = [0]
    for k in range(1, len(s)):
        if s[k] - s[idx[-1]] > MIN_KNOT_STEP:
            idx.append(k)
    if len(idx) > 1:
        idx[-1] = len(s) - 1
    elif s[-1] > 0.0:
        idx.append(len(s) - 1)
    return np.asarray(idx)


class PoseSpline:
    """Cubic splines s -> (p(s), q(s)) through poses (module docstring); s in [0, length]."""

    def __init__(self, s: np.ndarray, positions: np.ndarray, rotations: np.ndarray) -> None:
        s = np.asarray(s, float)
        positions = np.asarray(positions, float)
        rotations = np.asarray(rotations, float)
        if (s.ndim != 1 or len(s) < 2 or positions.shape != (len(s), 3)
                or rotations.shape != (len(s), 3, 3)):
            raise ModelError('a pose spline needs N >= 2 parameters, positions (N, 3) and '
                             'rotation matrices (N, 3, 3)')
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(positions))
                and np.all(np.isfinite(rotations))):
            raise ModelError('a pose spline needs finite samples')
        if np.any(np.diff(s) <= 0.0):
            raise ModelError('pose spline parameters must be strictly increasing')
        q = matrix_to_quaternion(rotations)
        # q and -q are one rotation: keep consecutive knots in one hemisphere
        q[1:] *= np.cumprod(np.where(np.sum(q[1:] * q[:-1], axis=1) < 0.0, -1.0, 1.0))[:, None]
        self.knots = s
        self.knot_positions = positions
        self.knot_quaternions = q
        self._spline = CubicSpline(s, np.concatenate([positions, q], axis=1), axis=0)
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)
        #: largest distance [m] and rotation [rad] from the verified lambda-linear path
        self.deviation: tuple[float, float] = (0.0, 0.0)
        #: sample index (into the source CablePath) of each knot
        self.sample_indices = np.arange(len(s))

    @classmethod
    def from_cable_path(cls, path: CablePath, constraint: ParametricConstraint,
                        rho: float) -> 'PoseSpline':
        """
        Return the spline through a planned path; ``rho`` is the platform radius [m].

        A sample within MIN_KNOT_STEP of the last knot (the pose of the one before at theta = 0,
        any phi; a sweep through a sphere's pole) adds no knot; the last sample is always one.
        ModelError if the path's parameters do not reproduce its poses.
        """
        params = np.asarray(path.params, float)
        if params.ndim != 2 or params.shape[1] != constraint.dim or len(params) != len(path):
            raise ModelError("the path's parameters do not match the constraint")
        lam = params.copy()
        periodic = np.asarray(constraint.param_periodic, bool)
        lam[:, periodic] = np.unwrap(lam[:, periodic], axis=0)
        p, tau = constraint.pose(lam)
        rot = tilt_torsion_to_matrix(tau)
        err_p = float(np.abs(p - path.positions).max())
        err_r = float(so3_distance(rot, path.rotations).max())
        if max(err_p, err_r) > PARAMS_TOLERANCE:
            raise ModelError("the path's parameters do not reproduce its poses (by "
                             f'{err_p:.3g} m, {err_r:.3g} rad)')
        steps = np.hypot(np.linalg.norm(np.diff(p, axis=0), axis=1) / rho,
                         so3_distance(rot[:-1], rot[1:]))
        s = np.r_[0.0, np.cumsum(steps)]
        idx = _knot_samples(s)
        if len(idx) < 2:
            raise ModelError('the path has a single pose: nothing to time')
        spline = cls(s[idx], p[idx], rot[idx])
        spline.sample_indices = idx
        spline.deviation = spline._deviation_from_polyline(constraint, lam, s)
        return spline

    def _deviation_from_polyline(self, constraint: ParametricConstraint, lam: np.ndarray,
                                 s: np.ndarray) -> tuple[float, float]:
        """
        Return the largest position and rotation difference to Omega(lambda-linear).

        Over every interval of the samples (rows of lam at arc lengths s), those that add no
        knot included.
        """
        frac = np.arange(1, DEVIATION_POINTS + 1) / (DEVIATION_POINTS + 1)
        s_at = (s[:-1, None] + frac * np.diff(s)[:, None]).ravel()
        lam_lin = lam[:-1, None, :] + frac[None, :, None] * np.diff(lam, axis=0)[:, None, :]
        p_lin, tau_lin = constraint.pose(lam_lin.reshape(-1, lam.shape[1]))
        p, rot = self.pose(s_at)
        dp = float(np.linalg.norm(p - p_lin, axis=-1).max())
        dr = float(so3_distance(rot, tilt_torsion_to_matrix(tau_lin)).max())
        return dp, dr

    @property
    def length(self) -> float:
        """Return s at the end of the path."""
        return float(self.knots[-1])

    def _clip(self, s: np.ndarray) -> np.ndarray:
        return np.clip(np.asarray(s, float), 0.0, self.length)

    def pose(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return (p (..., 3), R (..., 3, 3)) at s (clipped to the path)."""
        y = self._spline(self._clip(s))
        return y[..., :3], quaternion_to_matrix(y[..., 3:])

    def jet(self, s: np.ndarray) -> PoseJet:
        """Return the pose, dp/ds, d2p/ds2, w and dw/ds at s (clipped to the path)."""
        s = self._clip(s)
        y, y1, y2 = self._spline(s), self._d1(s), self._d2(s)
        w, dw = angular_rates(y[..., 3:], y1[..., 3:], y2[..., 3:])
        return PoseJet(s, y[..., :3], quaternion_to_matrix(y[..., 3:]), y1[..., :3],
                       y2[..., :3], w, dw)
