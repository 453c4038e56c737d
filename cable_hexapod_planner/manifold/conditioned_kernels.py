"""
Compiled (numba) lift, projection and edge check of the conditioned navigation manifold.

The layout is that of :class:`~.conditioned_manifold.ConditionedNavigationManifold`
(x = (lam * scale, p / rho, tau, -w log(y)), y = margins / ranges), with the pose
Omega(lam) of :func:`~..model.kernels.constraint_pose` and the margins and their pose Jacobian
of :func:`~..model.kernels.pose_margins`, pose by pose.  The kernels take the manifold's
constants as :class:`ManifoldArrays` (the robot's, then the manifold's own).

Profiled on a proof of non-existence on Robot 1's slice (896 charts), a chart cost about 1.8
ms after the margins were compiled, most of it numpy's per-call overhead on one point: the
Newton projections (a lift per iterate: the constraint's pose, its Jacobian, the margins,
about 30 us each) and the edge checks (about 75 us for a handful of samples).  Here each is
one call: the whole Newton iteration of :meth:`~.conditioned_manifold.
ConditionedNavigationManifold.project` (the same steps, halvings and stops), and the edge
check of ``connects`` for many edges at once (stopping at an edge's first sample outside the
search box).
"""

from __future__ import annotations

import numpy as np

from .manifold import wrap_scalar
from ..model.jit import JIT, njit
from ..model.kernels import (angle, constraint_arrays, constraint_pose, pose_margins,
                             RobotArrays, rotation)
from ..model.linalg import lu_factor, lu_solve, transpose_product
from ..model.robot import HexapodRobot


class ManifoldArrays:
    """
    The constants the kernels take (``args``), in their order: the robot's, then the manifold's.

    The constraint's ``kind`` and ``prm``, ``lam_scale`` and ``periodic`` are kept by name too.
    """

    def __init__(self, robot: HexapodRobot, constraint, lam_scale: np.ndarray, rho: float,
                 ranges: np.ndarray, slack_weight: float, periodic: np.ndarray) -> None:
        kind, self.prm = constraint_arrays(constraint)
        self.kind = np.int64(kind)
        self.lam_scale = np.ascontiguousarray(lam_scale, dtype=np.float64)
        self.periodic = np.ascontiguousarray(periodic, dtype=np.bool_)
        self.args = RobotArrays(robot).args + (
            self.kind, self.prm, self.lam_scale, float(rho),
            np.ascontiguousarray(ranges, dtype=np.float64), float(slack_weight), self.periodic)


@njit(**JIT)
def _point(lam, p, tau, margins, lam_scale, rho, ranges, weight, periodic, good, x):
    """
    Write the point x (n,) over lam with pose (p, tau) and its margins (angles wrapped).

    x = (lam * scale, p / rho, tau, -w log(margins / ranges)); the slack is 0 unless ``good``.
    """
    k = lam.shape[0]
    for j in range(k):
        x[j] = lam[j] * lam_scale[j]
    for a in range(3):
        x[k + a] = p[a] / rho
        x[k + 3 + a] = tau[a]
    for i in range(24):
        x[k + 6 + i] = -weight * np.log(margins[i] / ranges[i]) if good else 0.0
    for j in range(x.shape[0]):
        if periodic[j]:
            x[j] = wrap_scalar(x[j])


@njit(**JIT)
def _lift(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind, prm, lam_scale,
          rho, ranges, weight, periodic, lam, x, dx):
    """Write X(lam) into x (n,) and dX/dlam into dx (n, k); True if lam is on M."""
    k = lam.shape[0]
    p = np.empty(3)
    tau = np.empty(3)
    d_pose = np.empty((6, k))
    constraint_pose(kind, prm, lam, p, tau, d_pose)
    margins = np.empty(24)
    dmargins = np.empty((24, 6))
    det = pose_margins(base, plat, f_min, f_max, d_min, d_max, center, factor, load, p, tau,
                       margins, dmargins, True)
    good = det != 0.0
    for i in range(24):
        if not margins[i] > 0.0:
            good = False
    _point(lam, p, tau, margins, lam_scale, rho, ranges, weight, periodic, good, x)
    dx[:, :] = 0.0
    for j in range(k):
        dx[j, j] = lam_scale[j]
        for a in range(3):
            dx[k + a, j] = d_pose[a, j] / rho
            dx[k + 3 + a, j] = d_pose[3 + a, j]
        if good:
            for i in range(24):
                s = 0.0
                for a in range(6):
                    s += dmargins[i, a] * d_pose[a, j]
                dx[k + 6 + i, j] = -weight * s / margins[i]
    return good


@njit(**JIT)
def _lift_batch(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind, prm,
                lam_scale, rho, ranges, weight, periodic, lams, x, dx, ok):
    for b in range(lams.shape[0]):
        ok[b] = _lift(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind, prm,
                      lam_scale, rho, ranges, weight, periodic, lams[b], x[b], dx[b])


def lift_many(arrays: ManifoldArrays,
              lams: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return points x (B, n) and tangents dx/dlam (B, n, k) of the manifold at lams (B, k).

    And which are on M (J regular, every margin positive; the slack rows of the others are 0).
    """
    lams = np.ascontiguousarray(lams, dtype=np.float64)
    batch, k = lams.shape
    x = np.empty((batch, k + 30))
    dx = np.empty((batch, k + 30, k))
    ok = np.empty(batch, dtype=np.bool_)
    _lift_batch(*arrays.args, lams, x, dx, ok)
    return x, dx, ok


@njit(**JIT)
def _project(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind, prm,
             lam_scale, rho, ranges, weight, periodic, x_c, basis, u, tol, max_iter, max_step,
             x, dx):
    """
    Run the Newton projection of ConditionedNavigationManifold.project into x and dx.

    Returns (converged, iterations, residual, lifted): lifted False when the first guess is
    off M (x is then the guess itself).
    """
    n, k = basis.shape
    lam = np.empty(k)
    for j in range(n):
        s = x_c[j]
        for a in range(k):
            s += basis[j, a] * u[a]
        x[j] = s
    for a in range(k):
        lam[a] = x[a] / lam_scale[a]
    if not _lift(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind, prm,
                 lam_scale, rho, ranges, weight, periodic, lam, x, dx):
        for j in range(n):
            s = x_c[j]
            for a in range(k):
                s += basis[j, a] * u[a]
            x[j] = s
        return False, 0, np.inf, False
    g = np.empty(k)
    lhs = np.empty((k, k))
    step = np.empty((k, 1))
    piv = np.empty(k, dtype=np.int64)
    trial = np.empty(k)
    xt = np.empty(n)
    dxt = np.empty((n, k))
    res = np.inf
    it = 0
    for it in range(max_iter + 1):
        previous = res
        res = 0.0
        for a in range(k):
            s = -u[a]
            for j in range(n):
                d = x[j] - x_c[j]
                if periodic[j]:
                    d = wrap_scalar(d)
                s += basis[j, a] * d
            g[a] = s
            res = max(res, abs(s))
        if res < tol:
            return True, it, res, True
        if it == max_iter or not res < previous:
            break
        transpose_product(basis, dx, lhs)
        for a in range(k):
            step[a, 0] = -g[a]
        if lu_factor(lhs, piv) == 0.0:
            break
        lu_solve(lhs, piv, step)
        moved = 0.0
        finite = True
        for a in range(k):
            finite = finite and np.isfinite(step[a, 0])
        for j in range(n):
            s = 0.0
            for a in range(k):
                s += dx[j, a] * step[a, 0]
            moved += s * s
        if not (finite and np.sqrt(moved) <= max_step):
            break
        lifted = False
        for _ in range(7):
            for a in range(k):
                trial[a] = lam[a] + step[a, 0]
            if _lift(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind, prm,
                     lam_scale, rho, ranges, weight, periodic, trial, xt, dxt):
                lifted = True
                break
            for a in range(k):
                step[a, 0] *= 0.5
        if not lifted:
            break
        lam[:] = trial
        x[:] = xt
        dx[:, :] = dxt
    return False, it, res, True


def project(arrays: ManifoldArrays, center: np.ndarray, basis: np.ndarray, u: np.ndarray,
            tol: float, max_iter: int,
            max_step: float) -> tuple[np.ndarray, np.ndarray, bool, int, float, bool]:
    """Return x, dx/dlam, converged, iterations, residual and lifted of :func:`_project`."""
    n, k = basis.shape
    x, dx = np.empty(n), np.empty((n, k))
    converged, iterations, residual, lifted = _project(
        *arrays.args, np.ascontiguousarray(center, dtype=np.float64),
        np.ascontiguousarray(basis, dtype=np.float64), np.ascontiguousarray(u, dtype=np.float64),
        float(tol), int(max_iter), float(max_step), x, dx)
    return x, dx, bool(converged), int(iterations), float(residual), bool(lifted)


@njit(**JIT)
def _segment(xa, xb, periodic, edge_step, delta):
    """Write xb - xa (angles wrapped) into delta; return the segment's samples, ends included."""
    length = 0.0
    for a in range(xa.shape[0]):
        d = xb[a] - xa[a]
        if periodic[a]:
            d = wrap_scalar(d)
        delta[a] = d
        length += d * d
    return int(np.ceil(np.sqrt(length) / edge_step)) + 2


@njit(**JIT)
def _box_det(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind, prm, ranges,
             floor, lam, p, tau, d_pose, margins, unused):
    """
    Write the pose of lam into p, tau and its margins; return det J, 0.0 outside the box.

    In the search box: J regular and every margin at least ``floor`` of its interval.
    """
    constraint_pose(kind, prm, lam, p, tau, d_pose)
    det = pose_margins(base, plat, f_min, f_max, d_min, d_max, center, factor, load, p, tau,
                       margins, unused, False)
    if not np.isfinite(det):
        return 0.0
    for j in range(24):
        if not margins[j] / ranges[j] >= floor:
            return 0.0
    return det


@njit(**JIT)
def _edges_in_box(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind, prm,
                  lam_scale, rho, ranges, weight, periodic, xa, xb, edge_step, floor, out):
    """out[e]: the segment xa[e] -> xb[e] in the scaled lambda is in the search box."""
    edges, k = xa.shape
    lam, delta = np.empty(k), np.empty(k)
    p, tau, d_pose, margins = np.empty(3), np.empty(3), np.empty((6, k)), np.empty(24)
    unused = np.empty((1, 1))
    for e in range(edges):
        count = _segment(xa[e], xb[e], periodic, edge_step, delta)
        ok = True
        sign = 0.0
        for i in range(count):
            t = i / (count - 1)
            for a in range(k):
                lam[a] = (xa[e, a] + t * delta[a]) / lam_scale[a]
            det = _box_det(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind,
                           prm, ranges, floor, lam, p, tau, d_pose, margins, unused)
            if det == 0.0 or (sign != 0.0 and (det > 0.0) != (sign > 0.0)):
                ok = False
                break
            sign = det
        out[e] = ok


def edges_in_box(arrays: ManifoldArrays, xa: np.ndarray, xb: np.ndarray, edge_step: float,
                 floor: float) -> np.ndarray:
    """
    Tell for each row e whether the segment in lambda from xa[e] to xb[e] is in the search box.

    xa, xb (E, k) are the lambda blocks of points (scaled, angles wrapped), sampled every
    ``edge_step`` with both ends (as :func:`edge_poses`): every sample regular with det J of
    one sign and every margin at least ``floor`` of its interval.
    """
    out = np.empty(len(xa), dtype=np.bool_)
    _edges_in_box(*arrays.args, np.ascontiguousarray(xa, dtype=np.float64),
                  np.ascontiguousarray(xb, dtype=np.float64), float(edge_step), float(floor),
                  out)
    return out


@njit(**JIT)
def _on_one_side(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind, prm,
                 lam_scale, rho, ranges, weight, periodic, la, delta, ts, floor):
    """Whether the points over la + t delta, t in ts (in that order), are all in the box."""
    k = la.shape[0]
    lam = np.empty(k)
    p, tau, d_pose, margins = np.empty(3), np.empty(3), np.empty((6, k)), np.empty(24)
    unused = np.empty((1, 1))
    sign = 0.0
    for t in ts:
        for a in range(k):
            lam[a] = la[a] + t * delta[a]
        det = _box_det(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind,
                       prm, ranges, floor, lam, p, tau, d_pose, margins, unused)
        if det == 0.0 or (sign != 0.0 and (det > 0.0) != (sign > 0.0)):
            return False
        sign = det
    return True


def on_one_side(arrays: ManifoldArrays, la: np.ndarray, delta: np.ndarray, ts: np.ndarray,
                floor: float) -> bool:
    """
    Tell whether every point over la + t delta (t in ts) is in the search box, on one side.

    In the box: every margin at least ``floor`` of its interval, J regular; one side: det J of
    one sign, as :func:`interpolate_rows` gives the sides of the same points.  The points are
    taken in the order of ts, and the first that fails ends the call.
    """
    return bool(_on_one_side(*arrays.args, np.ascontiguousarray(la, dtype=np.float64),
                             np.ascontiguousarray(delta, dtype=np.float64),
                             np.ascontiguousarray(ts, dtype=np.float64), float(floor)))


@njit(**JIT)
def _interpolate(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind, prm,
                 lam_scale, rho, ranges, weight, periodic, la, delta, ts, floor, x, side):
    """Row b of x: the point of M over la[b] + ts[b] delta[b], side[b] its sign of det J."""
    rows, k = la.shape
    lam = np.empty(k)
    p, tau, d_pose, margins = np.empty(3), np.empty(3), np.empty((6, k)), np.empty(24)
    unused = np.empty((1, 1))
    for b in range(rows):
        for a in range(k):
            lam[a] = la[b, a] + ts[b] * delta[b, a]
        det = _box_det(base, plat, f_min, f_max, d_min, d_max, center, factor, load, kind,
                       prm, ranges, floor, lam, p, tau, d_pose, margins, unused)
        side[b] = 0 if det == 0.0 else (1 if det > 0.0 else -1)
        if det == 0.0:
            x[b, :] = np.nan
            continue
        _point(lam, p, tau, margins, lam_scale, rho, ranges, weight, periodic, True, x[b])


def interpolate_rows(arrays: ManifoldArrays, la: np.ndarray, delta: np.ndarray, ts: np.ndarray,
                     floor: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the points of M over la + t delta, one row per t, and their sides.

    la, delta (B, k): constraint parameters and steps in them (angles wrapped), ts (B,).  The
    side of a point in the search box (every margin at least ``floor`` of its interval) is the
    sign of det J; outside it the side is 0 and the row NaN.  One compiled call.
    """
    la = np.ascontiguousarray(la, dtype=np.float64)
    x = np.empty((len(la), la.shape[1] + 30))
    side = np.empty(len(la), dtype=np.int64)
    _interpolate(*arrays.args, la, np.ascontiguousarray(delta, dtype=np.float64),
                 np.ascontiguousarray(ts, dtype=np.float64), float(floor), x, side)
    return x, side


@njit(**JIT)
def _edge_counts(periodic, xa, xb, edge_step, counts):
    delta = np.empty(xa.shape[1])
    for e in range(xa.shape[0]):
        counts[e] = _segment(xa[e], xb[e], periodic, edge_step, delta)


@njit(**JIT)
def _edge_poses(kind, prm, lam_scale, periodic, xa, xb, edge_step, first, p, rot, moved,
                turned):
    edges, k = xa.shape
    lam = np.empty(k)
    delta = np.empty(k)
    tau = np.empty(3)
    d_pose = np.empty((6, k))
    unused = np.empty((3, 3, 3))
    for e in range(edges):
        count = _segment(xa[e], xb[e], periodic, edge_step, delta)
        for i in range(count):
            n = first[e] + i
            t = i / (count - 1)
            for a in range(k):
                lam[a] = (xa[e, a] + t * delta[a]) / lam_scale[a]
            constraint_pose(kind, prm, lam, p[n], tau, d_pose)
            rotation(tau, rot[n], unused, False)
            if i > 0:
                gap = 0.0
                for a in range(3):
                    gap += (p[n, a] - p[n - 1, a]) ** 2
                moved[n - 1] = np.sqrt(gap)
                turned[n - 1] = angle(rot[n - 1], rot[n])
        moved[first[e] + count - 1] = 0.0
        turned[first[e] + count - 1] = 0.0


def edge_poses(arrays: ManifoldArrays, xa: np.ndarray, xb: np.ndarray, edge_step: float
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the poses of the segments xa[e] -> xb[e] sampled as :func:`edges_in_box` does.

    End to end: positions (N, 3) [m], rotations (N, 3, 3), the count per segment (E,), and per
    sample the translation [m] and the rotation angle [rad] of the step to the next sample of
    its segment (0 at a segment's last sample).
    """
    xa = np.ascontiguousarray(xa, dtype=np.float64)
    xb = np.ascontiguousarray(xb, dtype=np.float64)
    counts = np.empty(len(xa), dtype=np.int64)
    _edge_counts(arrays.periodic, xa, xb, float(edge_step), counts)
    n = int(counts.sum())
    p, rot = np.empty((n, 3)), np.empty((n, 3, 3))
    moved, turned = np.empty(n), np.empty(n)
    _edge_poses(arrays.kind, arrays.prm, arrays.lam_scale, arrays.periodic, xa, xb,
                float(edge_step), np.cumsum(counts) - counts, p, rot, moved, turned)
    return p, rot, counts, moved, turned
