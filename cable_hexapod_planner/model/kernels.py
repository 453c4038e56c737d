"""
Compiled (numba) kernels of the wrench-feasibility model for the planner's inner loops.

Profiled on a proof of non-existence on Robot 1's slice (852 charts, 9.1 s under cProfile),
nearly all the time went to numpy's per-call overhead on one pose or a few: 5,337 calls of
:func:`~.feasibility.margins_with_jacobian_many` (0.4 ms each, mostly for a single pose) and
5,056 segment checks through :func:`~.feasibility.evaluate`.  The same arithmetic on one pose
is a few microseconds when compiled.  These kernels compute exactly what those functions
compute (tested against them and against finite differences), pose by pose, with a 6 x 6 LU
factorisation shared by all right-hand sides.

:func:`~.feasibility.evaluate` stays the independent model that every returned path is
verified against; the kernels serve the manifold and the atlas only
(:mod:`~..manifold.conditioned_kernels` builds the lift, the projection and the edge check on
:func:`pose_margins` and :func:`constraint_pose`, the compiled Omega of the shipped pose
constraints of constraints.py, tested against them).
"""

from __future__ import annotations

import numpy as np

from .constraints import FreeConstraint, ParametricConstraint, SliceConstraint, SphereConstraint
from .feasibility import SINGULAR_TOL
from .jit import JIT, njit
from .linalg import lu_factor, lu_solve
from .robot import HexapodRobot

#: kinds of compiled pose constraint (:func:`constraint_pose`)
SLICE, SPHERE, FREE = 0, 1, 2


class RobotArrays:
    """The robot's constants as contiguous arrays, in the order the kernels take them."""

    def __init__(self, robot: HexapodRobot) -> None:
        ell = robot.ellipsoid
        self.args = tuple(np.ascontiguousarray(a, dtype=np.float64) for a in (
            robot.base_anchors, robot.platform_anchors, robot.tension_min, robot.tension_max,
            robot.length_min, robot.length_max, ell.center, ell.factor, ell.load_point))


def constraint_arrays(constraint: ParametricConstraint) -> tuple[int, np.ndarray]:
    """Return the kind and the parameters of a constraint's compiled pose (TypeError: none)."""
    if isinstance(constraint, SliceConstraint):
        return SLICE, np.r_[constraint.position, constraint.torsion].astype(np.float64)
    if isinstance(constraint, SphereConstraint):
        return SPHERE, np.r_[constraint.center, constraint.radius,
                             float(constraint.free_torsion)].astype(np.float64)
    if isinstance(constraint, FreeConstraint):
        return FREE, np.zeros(0)
    raise TypeError(f'no compiled pose for {type(constraint).__name__}')


@njit(**JIT)
def constraint_pose(kind, prm, lam, p, tau, d_pose):
    """
    Write Omega(lam) of Eq. 14 into p (3,), tau (3,) and dOmega/dlam into d_pose (6, k).

    The pose of a constraint of ``kind`` with parameters ``prm`` (:func:`constraint_arrays`),
    as ``pose`` and ``pose_jacobian`` of constraints.py compute it.
    """
    d_pose[:, :] = 0.0
    if kind == SLICE:
        for a in range(3):
            p[a] = prm[a]
        tau[0], tau[1], tau[2] = lam[0], lam[1], prm[3]
        d_pose[3, 0] = 1.0
        d_pose[4, 1] = 1.0
    elif kind == SPHERE:
        r = prm[3]
        c1, s1 = np.cos(lam[0]), np.sin(lam[0])
        c2, s2 = np.cos(lam[1]), np.sin(lam[1])
        p[0] = prm[0] + r * (c2 * c1)
        p[1] = prm[1] + r * (c2 * s1)
        p[2] = prm[2] + r * -s2
        tau[0], tau[1] = lam[0] - np.pi, 0.5 * np.pi - lam[1]
        tau[2] = lam[2] if prm[4] != 0.0 else 0.0
        d_pose[0, 0] = -r * c2 * s1
        d_pose[1, 0] = r * c2 * c1
        d_pose[0, 1] = -r * s2 * c1
        d_pose[1, 1] = -r * s2 * s1
        d_pose[2, 1] = -r * c2
        d_pose[3, 0] = 1.0
        d_pose[4, 1] = -1.0
        if prm[4] != 0.0:
            d_pose[5, 2] = 1.0
    else:
        for a in range(3):
            p[a] = lam[a]
            tau[a] = lam[3 + a]
        for a in range(6):
            d_pose[a, a] = 1.0


@njit(**JIT)
def rotation(tau, rot, d_rot, with_derivatives):
    """R = Rz(phi) Ry(theta) Rz(sigma - phi) and, if asked, dR/dphi, dR/dtheta, dR/dsigma."""
    cf, sf = np.cos(tau[0]), np.sin(tau[0])
    ct, st = np.cos(tau[1]), np.sin(tau[1])
    psi = tau[2] - tau[0]
    cp, sp = np.cos(psi), np.sin(psi)
    rot[0, 0] = cf * ct * cp - sf * sp
    rot[0, 1] = -cf * ct * sp - sf * cp
    rot[0, 2] = cf * st
    rot[1, 0] = sf * ct * cp + cf * sp
    rot[1, 1] = cf * cp - sf * ct * sp
    rot[1, 2] = sf * st
    rot[2, 0] = -st * cp
    rot[2, 1] = st * sp
    rot[2, 2] = ct
    if not with_derivatives:
        return
    # dR/dsigma = R [e_z]x ; dR/dphi = [e_z]x R - R [e_z]x
    for a in range(3):
        d_rot[2, a, 0] = rot[a, 1]
        d_rot[2, a, 1] = -rot[a, 0]
        d_rot[2, a, 2] = 0.0
    for b in range(3):
        d_rot[0, 0, b] = -rot[1, b] - d_rot[2, 0, b]
        d_rot[0, 1, b] = rot[0, b] - d_rot[2, 1, b]
        d_rot[0, 2, b] = -d_rot[2, 2, b]
    d_rot[1, 0, 0] = -cf * st * cp
    d_rot[1, 0, 1] = cf * st * sp
    d_rot[1, 0, 2] = cf * ct
    d_rot[1, 1, 0] = -sf * st * cp
    d_rot[1, 1, 1] = sf * st * sp
    d_rot[1, 1, 2] = sf * ct
    d_rot[1, 2, 0] = -ct * cp
    d_rot[1, 2, 1] = ct * sp
    d_rot[1, 2, 2] = -st


@njit(**JIT)
def angle(rot_a, rot_b):
    """||log(R_a^T R_b)||, as orientation.so3_distance computes it."""
    trace = 0.0
    for k in range(3):
        for m in range(3):
            trace += rot_a[k, m] * rot_b[k, m]
    # rel = R_a^T R_b: rel[m, n] = sum_k R_a[k, m] R_b[k, n]; its axis rel - rel^T
    axis2 = 0.0
    for m, n in ((2, 1), (0, 2), (1, 0)):
        value = 0.0
        for k in range(3):
            value += rot_a[k, m] * rot_b[k, n] - rot_a[k, n] * rot_b[k, m]
        axis2 += value * value
    return np.arctan2(0.5 * np.sqrt(axis2), 0.5 * (trace - 1.0))


@njit(**JIT)
def _tilt_torsion_distance(tau_a, tau_b, out):
    rot_a = np.empty((3, 3))
    rot_b = np.empty((3, 3))
    unused = np.empty((3, 3, 3))
    for i in range(len(out)):
        rotation(tau_a[i if len(tau_a) > 1 else 0], rot_a, unused, False)
        rotation(tau_b[i if len(tau_b) > 1 else 0], rot_b, unused, False)
        out[i] = angle(rot_a, rot_b)


@njit(**JIT)
def _step_angles(rot, out):
    for i in range(len(out)):
        out[i] = angle(rot[i], rot[i + 1])


def step_angles(rotations: np.ndarray) -> np.ndarray:
    """Return the rotation angle of each step between consecutive rotations (N, 3, 3): (N - 1,)."""
    rot = np.ascontiguousarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    out = np.empty(max(len(rot) - 1, 0))
    _step_angles(rot, out)
    return out


def tilt_torsion_distance(tau_a: np.ndarray, tau_b: np.ndarray) -> np.ndarray:
    """
    Return the rotation angle ||log(R_a^T R_b)|| between tilt-and-torsion angles (..., 3).

    What orientation.so3_distance gives for the matrices of the angles, compiled (one call for
    the batch, broadcast over the leading dimensions).
    """
    a, b, out = _rows(tau_a, tau_b)
    _tilt_torsion_distance(a, b, out.reshape(-1))
    return out


@njit(**JIT)
def _step_ratios(xs, angles_at, position_at, rho, max_rotation, max_translation, out):
    rot_a, rot_b = np.empty((3, 3)), np.empty((3, 3))
    unused = np.empty((3, 3, 3))
    if len(out):
        rotation(xs[0, angles_at:angles_at + 3], rot_b, unused, False)
    for i in range(len(out)):
        rot_a[:, :] = rot_b
        rotation(xs[i + 1, angles_at:angles_at + 3], rot_b, unused, False)
        turn = angle(rot_a, rot_b) / max_rotation
        square = 0.0
        for a in range(3):
            step = xs[i + 1, position_at + a] - xs[i, position_at + a]
            square += step * step
        move = np.sqrt(square) * rho / max_translation
        out[i] = np.nan if turn != turn or move != move else max(turn, move)


def step_ratios(xs: np.ndarray, angles_at: int, position_at: int, rho: float,
                max_rotation: float, max_translation: float) -> np.ndarray:
    """
    Return each step between consecutive rows of xs as a ratio of the step allowed (N - 1,).

    The larger of the rotation angle between the rows' tilt-and-torsion angles (columns
    angles_at..angles_at + 2) over ``max_rotation`` and of rho times the distance between their
    positions (columns position_at.., in units of rho) over ``max_translation``; NaN where a
    row is.  What :func:`tilt_torsion_distance` and numpy's norms give, in one compiled call.
    """
    xs = np.ascontiguousarray(xs, dtype=np.float64)
    out = np.empty(max(len(xs) - 1, 0))
    _step_ratios(xs, int(angles_at), int(position_at), float(rho), float(max_rotation),
                 float(max_translation), out)
    return out


@njit(**JIT)
def _great_circle(pa, pb, center, radius, out):
    for i in range(len(out)):
        ia, ib = (i if len(pa) > 1 else 0), (i if len(pb) > 1 else 0)
        a0, a1, a2 = pa[ia, 0] - center[0], pa[ia, 1] - center[1], pa[ia, 2] - center[2]
        b0, b1, b2 = pb[ib, 0] - center[0], pb[ib, 1] - center[1], pb[ib, 2] - center[2]
        c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
        out[i] = radius * np.arctan2(np.sqrt(c0 * c0 + c1 * c1 + c2 * c2),
                                     a0 * b0 + a1 * b1 + a2 * b2)


def great_circle_distance(pa: np.ndarray, pb: np.ndarray, center: np.ndarray,
                          radius: float) -> np.ndarray:
    """
    Return r atan2(|n_a x n_b|, n_a . n_b), n = p - c: the distance on the sphere (Eq. 17).

    Points (..., 3), broadcast over the leading dimensions; one compiled call for the batch.
    """
    a, b, out = _rows(pa, pb)
    _great_circle(a, b, np.ascontiguousarray(center, dtype=np.float64), float(radius),
                  out.reshape(-1))
    return out


def _rows(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return a, b as rows (N, 3) or one row each, and the result (leading shape) to fill."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    shape = np.broadcast_shapes(a.shape[:-1], b.shape[:-1])
    rows = []
    for v in (a, b):
        if v.shape[:-1] != shape and v.size != 3:
            v = np.broadcast_to(v, shape + (3,))
        rows.append(np.ascontiguousarray(v.reshape(-1, 3)))
    return rows[0], rows[1], np.empty(shape)


@njit(**JIT)
def pose_cables(p, rot, base, plat, d, length, u):
    """d_i = p + R b_i - a_i, |d_i| and u_i of one pose (Eqs. 1-2), into d, length, u."""
    for i in range(len(base)):
        for a in range(3):
            d[i, a] = p[a] + rot[a, 0] * plat[i, 0] + rot[a, 1] * plat[i, 1] \
                + rot[a, 2] * plat[i, 2] - base[i, a]
        length[i] = np.sqrt(d[i, 0] ** 2 + d[i, 1] ** 2 + d[i, 2] ** 2)
        for a in range(3):
            u[i, a] = d[i, a] / length[i]


@njit(**JIT)
def force_jacobian(base, u, jac):
    """
    Write J (Eq. 4), columns [u_i; a_i x u_i], into jac (6, 6).

    Return the product of its squared column norms (J is singular where |det J| is at most
    SINGULAR_TOL times its square root, as in feasibility._is_nonsingular).
    """
    scale = 1.0
    for i in range(6):
        jac[0, i], jac[1, i], jac[2, i] = u[i, 0], u[i, 1], u[i, 2]
        jac[3, i] = base[i, 1] * u[i, 2] - base[i, 2] * u[i, 1]
        jac[4, i] = base[i, 2] * u[i, 0] - base[i, 0] * u[i, 2]
        jac[5, i] = base[i, 0] * u[i, 1] - base[i, 1] * u[i, 0]
        col = 0.0
        for a in range(6):
            col += jac[a, i] ** 2
        scale *= col
    return scale


@njit(**JIT)
def ellipsoid_columns(p, rot, center, factor, load, rhs):
    """
    Write [w0_O, L_O] (K's centre and factor carried to O) into rhs[:, :7].

    With the load point r = p + R p_m: [[c_f; c_m + r x c_f], [L_f; L_m + r x L_f]], as
    WrenchEllipsoid.in_base_frame.
    """
    r = np.empty(3)
    for a in range(3):
        r[a] = p[a] + rot[a, 0] * load[0] + rot[a, 1] * load[1] + rot[a, 2] * load[2]
    for j in range(7):
        if j == 0:
            fx, fy, fz = center[0], center[1], center[2]
            mx, my, mz = center[3], center[4], center[5]
        else:
            fx, fy, fz = factor[0, j - 1], factor[1, j - 1], factor[2, j - 1]
            mx, my, mz = factor[3, j - 1], factor[4, j - 1], factor[5, j - 1]
        rhs[0, j], rhs[1, j], rhs[2, j] = fx, fy, fz
        rhs[3, j] = mx + r[1] * fz - r[2] * fy
        rhs[4, j] = my + r[2] * fx - r[0] * fz
        rhs[5, j] = mz + r[0] * fy - r[1] * fx


@njit(**JIT)
def pose_margins(base, plat, f_min, f_max, d_min, d_max, center, factor, load, p, tau,
                 margins, dmargins, with_jacobian):
    """
    Compute the margins (24,) of one pose and, if asked, d margins / d(p, tau) (24, 6).

    Returns det J, or 0.0 where J is singular (|det J| at most SINGULAR_TOL times the product
    of its column norms, as in feasibility._is_nonsingular); margins are then NaN.
    """
    rot = np.empty((3, 3))
    d_rot = np.empty((3, 3, 3))
    rotation(tau, rot, d_rot, with_jacobian)
    d = np.empty((6, 3))
    length = np.empty(6)
    u = np.empty((6, 3))
    jac = np.empty((6, 6))
    pose_cables(p, rot, base, plat, d, length, u)
    scale = force_jacobian(base, u, jac)
    lu = jac.copy()
    piv = np.empty(6, dtype=np.int64)
    det = lu_factor(lu, piv)
    if not (np.isfinite(det) and abs(det) > SINGULAR_TOL * np.sqrt(scale)):
        margins[:] = np.nan
        if with_jacobian:
            dmargins[:, :] = np.nan
        return 0.0
    sol = np.empty((6, 7))
    ellipsoid_columns(p, rot, center, factor, load, sol)
    lu_solve(lu, piv, sol)
    v = np.empty(6)
    for i in range(6):
        s = 0.0
        for j in range(1, 7):
            s += sol[i, j] ** 2
        v[i] = np.sqrt(s)
        margins[i] = sol[i, 0] - v[i] - f_min[i]
        margins[6 + i] = f_max[i] - sol[i, 0] - v[i]
        margins[12 + i] = length[i] - d_min[i]
        margins[18 + i] = d_max[i] - length[i]
    if not with_jacobian:
        return det
    dd = np.empty((6, 3))
    du = np.empty((6, 3))
    dlen = np.empty(6)
    dr = np.empty(3)
    rhs = np.empty((6, 7))
    for k in range(6):
        # dd_i = dp (k < 3) or dR_k b_i; dr = dp or dR_k p_m
        for i in range(6):
            for a in range(3):
                if k < 3:
                    dd[i, a] = 1.0 if a == k else 0.0
                else:
                    dd[i, a] = d_rot[k - 3, a, 0] * plat[i, 0] + d_rot[k - 3, a, 1] * plat[i, 1] \
                        + d_rot[k - 3, a, 2] * plat[i, 2]
            dlen[i] = u[i, 0] * dd[i, 0] + u[i, 1] * dd[i, 1] + u[i, 2] * dd[i, 2]
            for a in range(3):
                du[i, a] = (dd[i, a] - u[i, a] * dlen[i]) / length[i]
        for a in range(3):
            if k < 3:
                dr[a] = 1.0 if a == k else 0.0
            else:
                dr[a] = d_rot[k - 3, a, 0] * load[0] + d_rot[k - 3, a, 1] * load[1] \
                    + d_rot[k - 3, a, 2] * load[2]
        # rhs = d[w0_O, L_O] - dJ sol, dJ columns [du_i; a_i x du_i]
        for j in range(7):
            if j == 0:
                fx, fy, fz = center[0], center[1], center[2]
            else:
                fx, fy, fz = factor[0, j - 1], factor[1, j - 1], factor[2, j - 1]
            rhs[0, j] = rhs[1, j] = rhs[2, j] = 0.0
            rhs[3, j] = dr[1] * fz - dr[2] * fy
            rhs[4, j] = dr[2] * fx - dr[0] * fz
            rhs[5, j] = dr[0] * fy - dr[1] * fx
            for i in range(6):
                s = sol[i, j]
                m0 = base[i, 1] * du[i, 2] - base[i, 2] * du[i, 1]
                m1 = base[i, 2] * du[i, 0] - base[i, 0] * du[i, 2]
                m2 = base[i, 0] * du[i, 1] - base[i, 1] * du[i, 0]
                rhs[0, j] -= du[i, 0] * s
                rhs[1, j] -= du[i, 1] * s
                rhs[2, j] -= du[i, 2] * s
                rhs[3, j] -= m0 * s
                rhs[4, j] -= m1 * s
                rhs[5, j] -= m2 * s
        lu_solve(lu, piv, rhs)
        for i in range(6):
            dv = 0.0
            for j in range(1, 7):
                dv += sol[i, j] * rhs[i, j]
            dv /= v[i]
            dmargins[i, k] = rhs[i, 0] - dv
            dmargins[6 + i, k] = -rhs[i, 0] - dv
            dmargins[12 + i, k] = dlen[i]
            dmargins[18 + i, k] = -dlen[i]
    return det


@njit(**JIT)
def _margins_batch(base, plat, f_min, f_max, d_min, d_max, center, factor, load, p, tau,
                   margins, dmargins, det, with_jacobian):
    for b in range(p.shape[0]):
        det[b] = pose_margins(base, plat, f_min, f_max, d_min, d_max, center, factor, load,
                              p[b], tau[b], margins[b], dmargins[b if with_jacobian else 0],
                              with_jacobian)


def margins_with_jacobian_many(model: RobotArrays, p: np.ndarray,
                               tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return what :func:`~.feasibility.margins_with_jacobian_many` returns, compiled.

    Margins (B, 24), their derivatives (B, 24, 6) w.r.t. (p, tau), and whether J is regular
    (B,).
    """
    p = np.ascontiguousarray(p, dtype=np.float64)
    tau = np.ascontiguousarray(tau, dtype=np.float64)
    batch = len(p)
    margins = np.empty((batch, 24))
    dmargins = np.empty((batch, 24, 6))
    det = np.empty(batch)
    _margins_batch(*model.args, p, tau, margins, dmargins, det, True)
    return margins, dmargins, det != 0.0


def margins_many(model: RobotArrays, p: np.ndarray,
                 tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Margins (B, 24) of poses (p, tau) and det J (B,), 0 where J is singular (margins NaN)."""
    p = np.ascontiguousarray(p, dtype=np.float64)
    tau = np.ascontiguousarray(tau, dtype=np.float64)
    batch = len(p)
    margins = np.empty((batch, 24))
    det = np.empty(batch)
    _margins_batch(*model.args, p, tau, margins, np.empty((1, 24, 6)), det, False)
    return margins, det
