"""
Compiled (numba) lift of the conditioned navigation manifold: X(lam) and dX/dlam in one call.

The layout is that of :class:`~.conditioned_manifold.ConditionedNavigationManifold`
(x = (lam * scale, p / rho, tau, -w log(y)), y = margins / ranges); the margins and their pose
Jacobian come from :func:`~..model.kernels.pose_margins`, pose by pose.
"""

from __future__ import annotations

import numpy as np

from ..model.jit import njit
from ..model.kernels import JIT, pose_margins, RobotArrays


@njit(**JIT)
def _lift_batch(base, plat, f_min, f_max, d_min, d_max, center, factor, load, p, tau, d_pose,
                lams, lam_scale, rho, ranges, weight, periodic, x, dx, ok):
    batch, k = lams.shape
    margins = np.empty(24)
    dmargins = np.empty((24, 6))
    for b in range(batch):
        det = pose_margins(base, plat, f_min, f_max, d_min, d_max, center, factor, load,
                           p[b], tau[b], margins, dmargins, True)
        good = det != 0.0
        for i in range(24):
            if not margins[i] > 0.0:
                good = False
        ok[b] = good
        for j in range(k):
            x[b, j] = lams[b, j] * lam_scale[j]
        for a in range(3):
            x[b, k + a] = p[b, a] / rho
            x[b, k + 3 + a] = tau[b, a]
        for i in range(24):
            x[b, k + 6 + i] = -weight * np.log(margins[i] / ranges[i]) if good else 0.0
        for j in range(x.shape[1]):
            if periodic[j]:
                x[b, j] = (x[b, j] + np.pi) % (2.0 * np.pi) - np.pi
        dx[b, :, :] = 0.0
        for j in range(k):
            dx[b, j, j] = lam_scale[j]
            for a in range(3):
                dx[b, k + a, j] = d_pose[b, a, j] / rho
                dx[b, k + 3 + a, j] = d_pose[b, 3 + a, j]
            if good:
                for i in range(24):
                    s = 0.0
                    for a in range(6):
                        s += dmargins[i, a] * d_pose[b, a, j]
                    dx[b, k + 6 + i, j] = -weight * s / margins[i]


def lift_many(model: RobotArrays, p: np.ndarray, tau: np.ndarray, d_pose: np.ndarray,
              lams: np.ndarray, lam_scale: np.ndarray, rho: float, ranges: np.ndarray,
              weight: float, periodic: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return points x (B, n) and tangents dx/dlam (B, n, k) of the conditioned manifold.

    At poses (p, tau) = Omega(lam) with dOmega/dlam ``d_pose``, x = (lam * scale, p / rho, tau,
    -w log(y)), y = margins / ranges; and which are on M (J regular, every margin positive; the
    slack rows of the others are 0).
    """
    lams = np.ascontiguousarray(lams, dtype=np.float64)
    batch, k = lams.shape
    x = np.empty((batch, k + 30))
    dx = np.empty((batch, k + 30, k))
    ok = np.empty(batch, dtype=np.bool_)
    _lift_batch(*model.args, np.ascontiguousarray(p, dtype=np.float64),
                np.ascontiguousarray(tau, dtype=np.float64),
                np.ascontiguousarray(d_pose, dtype=np.float64), lams, lam_scale, float(rho),
                ranges, float(weight), periodic, x, dx, ok)
    return x, dx, ok
