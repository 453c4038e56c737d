"""
Compiled (numba) dynamic tensions: along a path for TOPP-RA's rows, at samples for the check.

:func:`path_tensions`: at each point of a pose jet (p, R, p', p'', w, w' along s,
:class:`..planning.pose_spline.PoseJet`) the cable lengths L and their s-derivatives L', L''
(Eqs. 1-2 differentiated), f0 = J^-1 w0 (Eq. 4), v_ii = |(J^-1 L_O)_i| (Eqs. 5-7), and the
tensions of the inertial wrench, J^-1 A and J^-1 B with w_in = A s'' + B s'^2
(:mod:`.dynamics`): A = w_in(omega = 0, p'' = p', alpha = w) and B = w_in(omega = w,
p'' = p'', alpha = w').  One 6 x 6 LU factorisation serves the nine right-hand sides.

:func:`motion_tensions`: :func:`.dynamics.evaluate_dynamic` at poses with their omega, p'' and
alpha (the trajectory check's samples, which it takes from the knots alone: forward kinematics
and the motion the cable rates impose), one LU for f0, K's factor and w_in.

Profiled on a 500-sample Robot 1 path (4,000 fine points), the same arithmetic in numpy took
19 ms per timing, and 17 ms for the check's 5,900 samples of a 6 s trajectory, mostly in
temporaries of (n, 6, 3) arrays.  Both kernels are tested against the numpy model
(:func:`.dynamics.evaluate_dynamic`, :func:`.dynamics.inertial_wrench`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .dynamics import dynamic_margins, DynamicFeasibility, PlatformDynamics
from .feasibility import SINGULAR_TOL
from .jit import JIT, njit
from .kernels import ellipsoid_columns, force_jacobian, pose_cables, RobotArrays
from .linalg import cross3, lu_factor, lu_solve
from .robot import HexapodRobot, ModelError, N_CABLES


@dataclass(frozen=True)
class PathTensions:
    """
    Along a pose jet (..., 6 each): L, L', L''; f0, v; fa = J^-1 A and fb = J^-1 B.

    The dynamic tensions are f = f0 + fa s'' + fb s'^2.
    """

    lengths: np.ndarray
    dl: np.ndarray
    ddl: np.ndarray
    f0: np.ndarray
    v: np.ndarray
    fa: np.ndarray
    fb: np.ndarray


@njit(**JIT)
def _matvec(m, x, out):
    for a in range(3):
        out[a] = m[a, 0] * x[0] + m[a, 1] * x[1] + m[a, 2] * x[2]


@njit(**JIT)
def _inertial(mass, rc, inertia, p, omega, acc, alpha, scratch, out):
    """w_in of dynamics.inertial_wrench at one pose (rc = R c, inertia = R I_c R^T) into out."""
    t1, t2, a_c, i_alpha, i_omega, arm = (scratch[0], scratch[1], scratch[2], scratch[3],
                                          scratch[4], scratch[5])
    cross3(alpha, rc, t1)
    cross3(omega, rc, t2)
    cross3(omega, t2, a_c)
    _matvec(inertia, alpha, i_alpha)
    _matvec(inertia, omega, i_omega)
    cross3(omega, i_omega, t2)
    for a in range(3):
        a_c[a] = -mass * (a_c[a] + acc[a] + t1[a])   # the force -m a_c
        arm[a] = p[a] + rc[a]
    cross3(arm, a_c, t1)
    for a in range(3):
        out[a] = a_c[a]
        out[3 + a] = -(i_alpha[a] + t2[a]) + t1[a]


@njit(**JIT)
def _body_in_base(r_k, com, inertia_c, rc, ri, inertia):
    """Write R c into rc and R I_c R^T into inertia (ri: scratch 3 x 3)."""
    _matvec(r_k, com, rc)
    for a in range(3):      # R I_c, then (R I_c) R^T
        for b in range(3):
            ri[a, b] = r_k[a, 0] * inertia_c[0, b] + r_k[a, 1] * inertia_c[1, b] \
                + r_k[a, 2] * inertia_c[2, b]
    for a in range(3):
        for b in range(3):
            inertia[a, b] = ri[a, 0] * r_k[b, 0] + ri[a, 1] * r_k[b, 1] + ri[a, 2] * r_k[b, 2]


@njit(**JIT)
def _path_tensions(base, plat, center, factor, load, mass, com, inertia_c, p, rot, dp, ddp, w,
                   dw, out):
    """Write L, L', L'', f0, v, fa, fb into out (7, n, 6); return the first singular k, or -1."""
    vectors = np.empty((7, 3))
    vectors[0] = 0.0
    zero, rb, rc, d1, d2, tmp, wrb = (vectors[0], vectors[1], vectors[2], vectors[3],
                                      vectors[4], vectors[5], vectors[6])
    d, u, lengths = np.empty((6, 3)), np.empty((6, 3)), np.empty(6)
    inertia = np.empty((3, 3))
    ri = np.empty((3, 3))
    jac = np.empty((6, 6))
    rhs = np.empty((6, 9))
    piv = np.empty(6, dtype=np.int64)
    w_a = np.empty(6)
    w_b = np.empty(6)
    scratch = np.empty((6, 3))
    for k in range(p.shape[0]):
        r_k = rot[k]
        pose_cables(p[k], r_k, base, plat, d, lengths, u)
        for i in range(6):
            _matvec(r_k, plat[i], rb)
            cross3(w[k], rb, wrb)
            cross3(dw[k], rb, tmp)
            cross3(w[k], wrb, d2)
            dl = 0.0
            ddl = 0.0
            n1 = 0.0
            for a in range(3):
                d1[a] = dp[k, a] + wrb[a]
                d2[a] += ddp[k, a] + tmp[a]
                dl += u[i, a] * d1[a]
                ddl += u[i, a] * d2[a]
                n1 += d1[a] * d1[a]
            length = lengths[i]
            out[0, k, i], out[1, k, i], out[2, k, i] = length, dl, ddl + (n1 - dl * dl) / length
        force_jacobian(base, u, jac)
        det = lu_factor(jac, piv)
        if not (np.isfinite(det) and det != 0.0):
            return k
        ellipsoid_columns(p[k], r_k, center, factor, load, rhs)
        _body_in_base(r_k, com, inertia_c, rc, ri, inertia)
        _inertial(mass, rc, inertia, p[k], zero, dp[k], w[k], scratch, w_a)
        _inertial(mass, rc, inertia, p[k], w[k], ddp[k], dw[k], scratch, w_b)
        for a in range(6):
            rhs[a, 7], rhs[a, 8] = w_a[a], w_b[a]
        lu_solve(jac, piv, rhs)
        for i in range(6):
            s = 0.0
            for j in range(1, 7):
                s += rhs[i, j] ** 2
            out[3, k, i], out[4, k, i] = rhs[i, 0], np.sqrt(s)
            out[5, k, i], out[6, k, i] = rhs[i, 7], rhs[i, 8]
    return -1


@njit(**JIT)
def _motion_tensions(base, plat, center, factor, load, mass, com, inertia_c, p, rot, omega, acc,
                     alpha, lengths, jac_out, det_out, ok, wrench, f0, v, tensions):
    """Fill the outputs of :func:`motion_tensions` pose by pose (NaN where J is singular)."""
    d, u, rc = np.empty((6, 3)), np.empty((6, 3)), np.empty(3)
    inertia, ri = np.empty((3, 3)), np.empty((3, 3))
    jac, rhs, piv = np.empty((6, 6)), np.empty((6, 8)), np.empty(6, dtype=np.int64)
    w_in, scratch = np.empty(6), np.empty((6, 3))
    for k in range(p.shape[0]):
        r_k = rot[k]
        pose_cables(p[k], r_k, base, plat, d, lengths[k], u)
        scale = force_jacobian(base, u, jac)
        jac_out[k] = jac
        det = lu_factor(jac, piv)
        det_out[k] = det
        ok[k] = np.isfinite(det) and abs(det) > SINGULAR_TOL * np.sqrt(scale)
        _body_in_base(r_k, com, inertia_c, rc, ri, inertia)
        _inertial(mass, rc, inertia, p[k], omega[k], acc[k], alpha[k], scratch, w_in)
        wrench[k] = w_in
        if not ok[k]:
            f0[k], v[k], tensions[k] = np.nan, np.nan, np.nan
            continue
        ellipsoid_columns(p[k], r_k, center, factor, load, rhs)
        for a in range(6):
            rhs[a, 7] = w_in[a]
        lu_solve(jac, piv, rhs)
        for i in range(6):
            s = 0.0
            for j in range(1, 7):
                s += rhs[i, j] ** 2
            f0[k, i], v[k, i], tensions[k, i] = rhs[i, 0], np.sqrt(s), rhs[i, 0] + rhs[i, 7]


def motion_tensions(robot: HexapodRobot, body: PlatformDynamics, p: np.ndarray, rot: np.ndarray,
                    omega: np.ndarray, acceleration: np.ndarray,
                    alpha: np.ndarray) -> DynamicFeasibility:
    """
    Return :func:`.dynamics.evaluate_dynamic` of poses in motion (n, 3) / (n, 3, 3), compiled.

    The same Eqs. 1-9 with the inertial wrench, pose by pose in one call (one LU of J for f0,
    K's factor and w_in) for the thousands of samples of the trajectory check; tested equal to
    the numpy model.  Never raises: where J is singular the tensions are NaN and their margins
    -inf, as there.
    """
    args = [np.ascontiguousarray(a, dtype=np.float64) for a in (p, rot, omega, acceleration,
                                                                alpha)]
    arrays = RobotArrays(robot).args
    n = len(args[0])
    lengths, f0, v, tensions = (np.empty((n, N_CABLES)) for _ in range(4))
    jac, det, ok, wrench = (np.empty((n, 6, 6)), np.empty(n), np.empty(n, dtype=np.bool_),
                            np.empty((n, 6)))
    _motion_tensions(arrays[0], arrays[1], *arrays[6:], *_body_args(body), *args, lengths, jac,
                     det, ok, wrench, f0, v, tensions)
    margins = dynamic_margins(robot, tensions, v, lengths)
    margins[:, :12] = np.where(ok[:, None], margins[:, :12], -np.inf)
    return DynamicFeasibility(lengths, jac, det, ok, wrench, f0, tensions, v, margins)


def _body_args(body: PlatformDynamics) -> tuple[float, np.ndarray, np.ndarray]:
    """Return the body's mass, centre of mass and inertia as the kernels take them."""
    return (float(body.mass), np.ascontiguousarray(body.center_of_mass, dtype=np.float64),
            np.ascontiguousarray(body.inertia, dtype=np.float64))


def path_tensions(robot: HexapodRobot, body: PlatformDynamics, p: np.ndarray, rot: np.ndarray,
                  dp: np.ndarray, ddp: np.ndarray, w: np.ndarray,
                  dw: np.ndarray) -> PathTensions:
    """
    Return :class:`PathTensions` at points (n, 3) / (n, 3, 3) of a pose jet (module docstring).

    ModelError where J cannot be factored (singular, or a pose not finite).
    """
    args = [np.ascontiguousarray(a, dtype=np.float64) for a in (p, rot, dp, ddp, w, dw)]
    arrays = RobotArrays(robot).args
    out = np.empty((7, len(args[0]), N_CABLES))
    singular = _path_tensions(arrays[0], arrays[1], *arrays[6:], *_body_args(body), *args, out)
    if singular >= 0:
        raise ModelError('the force Jacobian is singular (or not finite) on the path')
    return PathTensions(*out)
