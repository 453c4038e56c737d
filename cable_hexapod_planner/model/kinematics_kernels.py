"""
The replay's kinematics compiled pose by pose (numba): forward kinematics and cable rates.

The trajectory check replays thousands of samples (>= 1 kHz); in numpy each Newton step and
each 6 x 6 solve over them costs a dozen temporaries.  These loops do one pose at a time with
the cables of :func:`.kernels.pose_cables` and the LU of :mod:`.linalg`;
:func:`...planning.trajectory_check.forward_kinematics` and
:func:`...planning.trajectory_check.platform_motion` are their documented entry points.
A singular J^T (det 0 or not finite) gives NaN, as :func:`.linalg.solve_many` does.
"""

from __future__ import annotations

import numpy as np

from .jit import JIT, njit
from .kernels import pose_cables
from .linalg import cross3, lu_factor, lu_solve
from .robot import N_CABLES as N


@njit(**JIT)
def _line_rows(arms, u, out, t):
    """out[i] = [u_i, arm_i x u_i] (6 x 6): J^T with arms a_i, or the rows with r_i = R b_i."""
    for i in range(N):
        cross3(arms[i], u[i], t)
        for c in range(3):
            out[i, c], out[i, 3 + c] = u[i, c], t[c]


@njit(**JIT)
def _rotate(w, rot):
    """R <- exp([w]x) R: Rodrigues, exp([w]x) = (1 - c t^2) I + s [w]x + c w w^T, t = |w|."""
    t2 = w[0] ** 2 + w[1] ** 2 + w[2] ** 2
    if t2 < 1e-8:      # series to t^2: the error is below t^4 / 120 ~ 1e-18
        s, c = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0
    else:
        t = np.sqrt(t2)
        s, c = np.sin(t) / t, (1.0 - np.cos(t)) / t2
    diag = 1.0 - c * t2
    for j in range(3):
        x, y, z = rot[0, j], rot[1, j], rot[2, j]
        wx = w[0] * x + w[1] * y + w[2] * z
        rot[0, j] = diag * x + s * (w[1] * z - w[2] * y) + c * w[0] * wx
        rot[1, j] = diag * y + s * (w[2] * x - w[0] * z) + c * w[1] * wx
        rot[2, j] = diag * z + s * (w[0] * y - w[1] * x) + c * w[2] * wx


@njit(**JIT)
def forward_kinematics_kernel(base, plat, lengths, p, rot, tol, max_iterations, res):
    """
    Newton on the six lengths for every pose, p (M, 3) and rot (M, 3, 3) updated in place.

    Each step solves J^T xi = -r (r_i = |d_i| - L_i), moves p by v_O + omega x p and rotates R
    by omega; res[k] is the last largest |r_i| (NaN if a length, the pose or J^T is
    not finite, or J^T singular).
    """
    d, length, u = np.empty((N, 3)), np.empty(N), np.empty((N, 3))
    jt, rhs, piv = np.empty((N, N)), np.empty((N, 1)), np.empty(N, dtype=np.int64)
    moment, w = np.empty(3), np.empty(3)
    for k in range(len(p)):
        for _ in range(max_iterations):
            pose_cables(p[k], rot[k], base, plat, d, length, u)
            res[k] = 0.0
            for i in range(N):
                rhs[i, 0] = lengths[k, i] - length[i]
                if not abs(rhs[i, 0]) <= res[k]:         # NaN too, and then it stays
                    res[k] = abs(rhs[i, 0]) if res[k] == res[k] else res[k]
            if not res[k] > tol:                          # converged, or NaN: no step
                break
            _line_rows(base, u, jt, moment)
            det = lu_factor(jt, piv)
            if det == 0.0 or not np.isfinite(det):
                p[k, :] = np.nan
                res[k] = np.nan
                break
            lu_solve(jt, piv, rhs)
            for c in range(3):
                w[c] = rhs[3 + c, 0]
            cross3(w, p[k], moment)
            for c in range(3):
                p[k, c] += rhs[c, 0] + moment[c]
            _rotate(w, rot[k])


@njit(**JIT)
def platform_motion_kernel(base, plat, p, rot, speeds, accelerations, omega, p_ddot, alpha):
    """
    Return omega, p'' and alpha of every pose from its cable speeds and accelerations.

    Per pose: the twist from L' = J^T [v_O; omega], then (p'', alpha) from the rows
    [u_i, r_i x u_i] (trajectory_check.platform_motion); NaN where a system is singular.
    """
    d, length, u = np.empty((N, 3)), np.empty(N), np.empty((N, 3))
    a, rhs, piv = np.empty((N, N)), np.empty((N, 1)), np.empty(N, dtype=np.int64)
    r, t, t2, p_dot = np.empty((N, 3)), np.empty(3), np.empty(3), np.empty(3)
    for k in range(len(p)):
        pose_cables(p[k], rot[k], base, plat, d, length, u)
        _line_rows(base, u, a, t)
        for i in range(N):
            rhs[i, 0] = speeds[k, i]
        det = lu_factor(a, piv)
        if det == 0.0 or not np.isfinite(det):
            omega[k, :] = np.nan
            p_ddot[k, :] = np.nan
            alpha[k, :] = np.nan
            continue
        lu_solve(a, piv, rhs)
        for c in range(3):
            omega[k, c] = rhs[3 + c, 0]
        cross3(omega[k], p[k], t)
        for c in range(3):
            p_dot[c] = rhs[c, 0] + t[c]
        for i in range(N):
            for c in range(3):
                r[i, c] = rot[k, c, 0] * plat[i, 0] + rot[k, c, 1] * plat[i, 1] \
                    + rot[k, c, 2] * plat[i, 2]
            cross3(omega[k], r[i], t)             # omega x r_i
            cross3(omega[k], t, t2)               # omega x (omega x r_i)
            dd = 0.0
            for c in range(3):
                dd += (p_dot[c] + t[c]) ** 2
            rhs[i, 0] = (accelerations[k, i] - (u[i, 0] * t2[0] + u[i, 1] * t2[1]
                                                + u[i, 2] * t2[2])
                         - (dd - speeds[k, i] ** 2) / length[i])
        _line_rows(r, u, a, t)
        det = lu_factor(a, piv)
        if det == 0.0 or not np.isfinite(det):
            p_ddot[k, :] = np.nan
            alpha[k, :] = np.nan
            continue
        lu_solve(a, piv, rhs)
        for c in range(3):
            p_ddot[k, c], alpha[k, c] = rhs[c, 0], rhs[3 + c, 0]
