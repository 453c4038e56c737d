"""
Compiled (numba) distances of the cables to each other and to the platform, pose by pose.

Profiled: the planner certifies a chart's edges with queries of a few poses (0.3 ms each, nearly
all numpy's per-call overhead), and the check of a timed trajectory queries 1,000-7,000 poses
(52 ms for 6,648 poses, in (B, 15, 3) temporaries).  These kernels compute what
:class:`~.collision.CollisionModel` computes for its two built-in kinds with the geometry of
:mod:`.collision_geometry` (tested against it): the axis distance of every pair of cables,
trimmed at the anchors they share (Ericson's segment-segment distance), and the signed
distance to a prism body of the point of each cable ``anchor_exclusion`` beyond its platform
anchor.  Obstacles, meshes and cylindrical bodies stay with the numpy geometry.
"""

from __future__ import annotations

import numpy as np

from .collision_geometry import Prism
from .jit import JIT, njit
from .kernels import pose_cables

#: squared length [m^2] below which a segment counts as a point (as collision_geometry)
_EPS_LENGTH2 = 1e-24


@njit(**JIT)
def _clip01(t):
    return min(max(t, 0.0), 1.0)


@njit(**JIT)
def _segment_segment(p0, p1, q0, q1):
    """Distance between segments [p0, p1] and [q0, q1] (collision_geometry.segment_segment)."""
    a = e = b = c = f = 0.0
    for k in range(3):
        d1, d2, r = p1[k] - p0[k], q1[k] - q0[k], p0[k] - q0[k]
        a += d1 * d1
        e += d2 * d2
        b += d1 * d2
        c += d1 * r
        f += d2 * r
    a_ok = a > _EPS_LENGTH2
    e_ok = e > _EPS_LENGTH2
    sa = a if a_ok else 1.0
    se = e if e_ok else 1.0
    denom = a * e - b * b
    s = _clip01((b * f - c * e) / denom) if denom > 1e-12 * a * e else 0.0
    t = (b * s + f) / se
    if t < 0.0:
        s = _clip01(-c / sa)
    elif t > 1.0:
        s = _clip01((b - c) / sa)
    t = _clip01(t)
    if not a_ok:
        t = _clip01(f / se) if e_ok else 0.0
        s = 0.0
    elif not e_ok:
        t = 0.0
        s = _clip01(-c / sa)
    out = 0.0
    for k in range(3):
        g = (p0[k] - q0[k]) + s * (p1[k] - p0[k]) - t * (q1[k] - q0[k])
        out += g * g
    return np.sqrt(out)


@njit(**JIT)
def _cable_cable(base, vec, length, pair_i, pair_j, shared_base, shared_platform, exclusion,
                 out):
    p0 = np.empty(3)
    p1 = np.empty(3)
    q0 = np.empty(3)
    q1 = np.empty(3)
    for n in range(vec.shape[0]):
        for m in range(len(pair_i)):
            i, j = pair_i[m], pair_j[m]
            ci = exclusion / length[n, i]
            cj = exclusion / length[n, j]
            for k in range(3):
                cut_i = ci * vec[n, i, k]
                cut_j = cj * vec[n, j, k]
                p0[k] = base[i, k] + (cut_i if shared_base[m] else 0.0)
                p1[k] = (base[i, k] + vec[n, i, k]) - (cut_i if shared_platform[m] else 0.0)
                q0[k] = base[j, k] + (cut_j if shared_base[m] else 0.0)
                q1[k] = (base[j, k] + vec[n, j, k]) - (cut_j if shared_platform[m] else 0.0)
            out[n, m] = _segment_segment(p0, p1, q0, q1)


def cable_cable(base: np.ndarray, vec: np.ndarray, length: np.ndarray, pair_i: np.ndarray,
                pair_j: np.ndarray, shared_base: np.ndarray, shared_platform: np.ndarray,
                exclusion: float) -> np.ndarray:
    """
    Return the axis distance of every pair of cables (B, P), trimmed at shared anchors.

    Cable k runs from base[k] to base[k] + vec[:, k] (B, 6, 3), of length (B, 6); a pair that
    shares its base (platform) anchor is cut ``exclusion`` from it.
    """
    out = np.empty((len(vec), len(pair_i)))
    _cable_cable(np.ascontiguousarray(base, dtype=np.float64),
                 np.ascontiguousarray(vec, dtype=np.float64),
                 np.ascontiguousarray(length, dtype=np.float64),
                 np.ascontiguousarray(pair_i, dtype=np.int64),
                 np.ascontiguousarray(pair_j, dtype=np.int64),
                 np.ascontiguousarray(shared_base, dtype=np.bool_),
                 np.ascontiguousarray(shared_platform, dtype=np.bool_), float(exclusion), out)
    return out


@njit(**JIT)
def _point_prism(x, y, z, normals, offsets, polygon, edges, lengths2, z0, z1, half):
    """Signed distance of the point (x, y, z) to the prism (collision_geometry.point_prism)."""
    if half[0] > 0.0:       # a centred, axis-aligned box
        e0, e1, e2 = abs(x) - half[0], abs(y) - half[1], abs(z) - half[2]
        if e0 > 0.0 or e1 > 0.0 or e2 > 0.0:
            return np.sqrt(max(e0, 0.0) ** 2 + max(e1, 0.0) ** 2 + max(e2, 0.0) ** 2)
        return max(e0, e1, e2)
    inside = -np.inf
    near2 = np.inf
    for k in range(len(offsets)):
        inside = max(inside, x * normals[k, 0] + y * normals[k, 1] - offsets[k])
        rx, ry = x - polygon[k, 0], y - polygon[k, 1]
        t = _clip01((rx * edges[k, 0] + ry * edges[k, 1]) / lengths2[k])
        gx, gy = rx - t * edges[k, 0], ry - t * edges[k, 1]
        near2 = min(near2, gx * gx + gy * gy)
    e_xy = inside if inside <= 0.0 else np.sqrt(near2)
    e_z = max(z0 - z, z - z1)
    if e_xy > 0.0 or e_z > 0.0:
        return np.sqrt(max(e_xy, 0.0) ** 2 + max(e_z, 0.0) ** 2)
    return max(e_xy, e_z)


@njit(**JIT)
def _beside_anchors(rot, vec, length, anchors, frame, exclusion, normals, offsets, polygon,
                    edges, lengths2, z0, z1, half, out):
    w = np.empty(3)
    x = np.empty(3)
    for n in range(vec.shape[0]):
        for k in range(vec.shape[1]):
            # the cable's direction in the body frame: frame^T R^T u
            for a in range(3):
                w[a] = (rot[n, 0, a] * vec[n, k, 0] + rot[n, 1, a] * vec[n, k, 1]
                        + rot[n, 2, a] * vec[n, k, 2]) / length[n, k]
            for a in range(3):
                x[a] = anchors[k, a] - exclusion * (frame[0, a] * w[0] + frame[1, a] * w[1]
                                                    + frame[2, a] * w[2])
            out[n, k] = _point_prism(x[0], x[1], x[2], normals, offsets, polygon, edges,
                                     lengths2, z0, z1, half)


def beside_anchors(rot: np.ndarray, vec: np.ndarray, length: np.ndarray,
                   anchors_in_body: np.ndarray, frame: np.ndarray, exclusion: float,
                   prism: Prism) -> np.ndarray:
    """
    Return the signed distance to the prism body of each cable's point beside its anchor (B, 6).

    The point is ``exclusion`` from the platform anchor (``anchors_in_body`` (6, 3), body
    frame) along the cable, away from the platform; ``frame`` is the body's rotation in the
    platform frame, rot (B, 3, 3) the platform's, vec (B, 6, 3) the cables base to tip.
    """
    half = np.zeros(3) if prism.half is None else np.asarray(prism.half, dtype=np.float64)
    out = np.empty(np.shape(length))
    args = [np.ascontiguousarray(a, dtype=np.float64) for a in (
        rot, vec, length, anchors_in_body, frame)]
    _beside_anchors(*args, float(exclusion),
                    *(np.ascontiguousarray(a, dtype=np.float64) for a in (
                        prism.edge_normals_2d, prism.edge_offsets_2d, prism.polygon,
                        prism.edges_2d, prism.edge_lengths2_2d)),
                    float(prism.z0), float(prism.z1), half, out)
    return out


@njit(**JIT)
def _keep_least(dist, pair, n, kind, value, i, j):
    """Keep value, i, j at row n of a kind if it is less (NaN is least, as in np.argmin)."""
    best = dist[n, kind]
    if best != best:
        return
    if value != value or value < best:
        dist[n, kind] = value
        pair[n, kind, 0] = i
        pair[n, kind, 1] = j


@njit(**JIT)
def _self_distances(p, rot, anchors, base, pair_i, pair_j, shared_base, shared_platform,
                    exclusion, radius, cable_cable, beside, anchors_in_body, frame, normals,
                    offsets, polygon, edges, lengths2, z0, z1, half, dist, pair):
    cables, pairs = anchors.shape[0], len(pair_i)
    vec = np.empty((1, cables, 3))
    length = np.empty((1, cables))
    u = np.empty((cables, 3))
    between = np.empty((1, pairs))
    body = np.empty((1, cables))
    for n in range(p.shape[0]):
        pose_cables(p[n], rot[n], base, anchors, vec[0], length[0], u)
        if cable_cable:
            _cable_cable(base, vec, length, pair_i, pair_j, shared_base, shared_platform,
                         exclusion, between)
            for m in range(pairs):
                kind = 1 if shared_base[m] or shared_platform[m] else 0
                _keep_least(dist, pair, n, kind, between[0, m] - 2.0 * radius, pair_i[m],
                            pair_j[m])
        if beside:
            _beside_anchors(rot[n:n + 1], vec, length, anchors_in_body, frame, exclusion,
                            normals, offsets, polygon, edges, lengths2, z0, z1, half, body)
            for k in range(cables):
                _keep_least(dist, pair, n, 2, body[0, k] - radius, k, -1)


class SelfDistances:
    """
    The two built-in kinds of a collision model, compiled: its constants packed once.

    ``beside``: the platform is a prism (or box) holding every anchor, so a cable's distance
    to it is that of its point beside the anchor (:func:`beside_anchors`); otherwise the
    model computes that kind itself.
    """

    def __init__(self, anchors: np.ndarray, base: np.ndarray, pair_i: np.ndarray,
                 pair_j: np.ndarray, shared_base: np.ndarray, shared_platform: np.ndarray,
                 exclusion: float, radius: float, cable_cable: bool,
                 beside: tuple[np.ndarray, np.ndarray, Prism] | None) -> None:
        anchors_in_body, frame, prism = beside or (np.zeros((len(anchors), 3)), np.eye(3),
                                                   None)
        if prism is None:
            body = (np.zeros((1, 2)), np.zeros(1), np.zeros((1, 2)), np.zeros((1, 2)),
                    np.ones(1), 0.0, 0.0, np.zeros(3))
        else:
            body = (*(np.ascontiguousarray(a, dtype=np.float64) for a in (
                prism.edge_normals_2d, prism.edge_offsets_2d, prism.polygon, prism.edges_2d,
                prism.edge_lengths2_2d)), float(prism.z0), float(prism.z1),
                np.zeros(3) if prism.half is None else np.asarray(prism.half, np.float64))
        f64 = [np.ascontiguousarray(a, dtype=np.float64) for a in (anchors, base)]
        self.args = (*f64, np.ascontiguousarray(pair_i, dtype=np.int64),
                     np.ascontiguousarray(pair_j, dtype=np.int64),
                     np.ascontiguousarray(shared_base, dtype=np.bool_),
                     np.ascontiguousarray(shared_platform, dtype=np.bool_), float(exclusion),
                     float(radius), bool(cable_cable and len(pair_i)), prism is not None,
                     np.ascontiguousarray(anchors_in_body, dtype=np.float64),
                     np.ascontiguousarray(frame, dtype=np.float64), *body)

    def __call__(self, p: np.ndarray, rot: np.ndarray, kinds: int) -> tuple[np.ndarray, ...]:
        """
        Return the distances (B, kinds) and pairs (B, kinds, 2) of poses p (B, 3), R (B, 3, 3).

        Columns 0-2: the least axis distance of two cables sharing no anchor and of two sharing
        one, less 2 radius, and (``beside``) the least distance of a cable to the body, less
        radius, with their cables (i, j), (k, -1); +inf and -1 where nothing is computed.
        """
        dist = np.full((len(p), kinds), np.inf)
        pair = np.full((len(p), kinds, 2), -1, dtype=np.int64)
        _self_distances(np.ascontiguousarray(p, dtype=np.float64),
                        np.ascontiguousarray(rot, dtype=np.float64), *self.args, dist, pair)
        return dist, pair


@njit(**JIT)
def _pose_state(p, rot, anchors, base, pair_i, pair_j, shared_base, base_gaps, platform_gaps,
                ray_sign, length, sine, near, reach):
    d = np.empty((anchors.shape[0], 3))
    u = np.empty((anchors.shape[0], 3))
    for n in range(p.shape[0]):
        pose_cables(p[n], rot[n], base, anchors, d, length[n], u)
        far = 0.0
        for k in range(anchors.shape[0]):
            dist = 0.0
            for a in range(3):
                dist += (base[k, a] - p[n, a]) ** 2
            far = max(far, np.sqrt(dist))
        reach[n] = far
        for m in range(len(pair_i)):
            i, j = pair_i[m], pair_j[m]
            turn2 = 0.0
            gap2 = 0.0
            for a in range(3):
                turn = u[i, a] - u[j, a]
                if shared_base[m]:
                    gap = base_gaps[m, a]
                else:
                    gap = rot[n, a, 0] * platform_gaps[m, 0] + rot[n, a, 1] * platform_gaps[m, 1] \
                        + rot[n, a, 2] * platform_gaps[m, 2]
                g = gap + ray_sign[m] * turn
                turn2 += turn * turn
                gap2 += g * g
            near[n, m] = np.sqrt(gap2)
            sine[n, m] = 0.5 * np.sqrt(turn2)


def pose_state(p: np.ndarray, rot: np.ndarray, anchors: np.ndarray, base: np.ndarray,
               pair_i: np.ndarray, pair_j: np.ndarray, shared_base: np.ndarray,
               base_gaps: np.ndarray, platform_gaps: np.ndarray,
               ray_sign: np.ndarray) -> tuple[np.ndarray, ...]:
    """
    Return CollisionModel.pose_state's lengths (B, 6), sines and near (B, P), reach (B,).

    Poses p (B, 3), R (B, 3, 3); per pair its base gap, platform gap (platform frame) and the
    signed anchor_exclusion along which its trimmed ends lie (``ray_sign`` (P,)).
    """
    p = np.ascontiguousarray(p, dtype=np.float64).reshape(-1, 3)
    rot = np.ascontiguousarray(rot, dtype=np.float64).reshape(-1, 3, 3)
    n, pairs = len(p), len(pair_i)
    length, sine, near, reach = (np.empty((n, len(anchors))), np.empty((n, pairs)),
                                 np.empty((n, pairs)), np.empty(n))
    _pose_state(p, rot, *(np.ascontiguousarray(a, dtype=np.float64) for a in (anchors, base)),
                np.ascontiguousarray(pair_i, dtype=np.int64),
                np.ascontiguousarray(pair_j, dtype=np.int64),
                np.ascontiguousarray(shared_base, dtype=np.bool_),
                *(np.ascontiguousarray(a, dtype=np.float64) for a in (
                    base_gaps, platform_gaps, np.ravel(ray_sign))),
                length, sine, near, reach)
    return length, sine, near, reach


@njit(**JIT)
def motion_bound(dp, theta, len0, len1, sine0, sine1, near0, near1, reach0, anchor_radius,
                 pair_i, pair_j, shared, shared_base, shared_gap, on, all_on, ell,
                 body_radius, out):
    """
    Write into out (B, 5) the bound CollisionModel's motion_bound returns, from the states.

    dp, theta (B,); the end states' lengths (B, 6), sines and near (B, P), reach (B,) of the
    start; per cable its anchor's radius and whether it lies on the body (``on``, ``all_on``);
    per pair whether it shares an anchor (``shared``), its base one, and the anchors' gap.
    Shared anchors (rays): cables leaving anchors g apart at an angle gamma have points s1, s2
    along them at least (s1 + s2) sin(gamma / 2) - g apart, each moving by at most s |du|; so
    points with s1 + s2 > K = (d + g) / sin(gamma / 2) (d the distance of the trimmed ends)
    stay farther apart than the pair is, and the distance drops by at most K max |du| (+ theta g
    for anchors on the platform); no bound (+inf) where the cables are too close to parallel.
    """
    n_cables = len(anchor_radius)
    tip = np.empty(n_cables)
    turn = np.empty(n_cables)
    for b in range(len(dp)):
        top3 = 0.0
        beside_max = 0.0
        beside_on = 0.0
        for k in range(n_cables):
            tip[k] = dp[b] + theta[b] * anchor_radius[k]
            shortest = min(len0[b, k], len1[b, k]) - 0.5 * tip[k]
            turn[k] = tip[k] / shortest if shortest > 0.0 else np.inf
            top3 = max(top3, tip[k], ell * turn[k])
            beside = ell * (turn[k] + theta[b])
            beside_max = max(beside_max, beside)
            if on[k]:
                beside_on = max(beside_on, beside)
        top0 = 0.0
        top1 = 0.0
        for m in range(len(pair_i)):
            i, j = pair_i[m], pair_j[m]
            both = tip[i] + tip[j]
            if not shared[m]:
                top0 = max(top0, both)
                continue
            # the rays of a shared anchor (the docstring)
            sine = min(sine0[b, m], sine1[b, m])
            eps = max(turn[i], turn[j])
            rays = np.inf
            if sine > eps:
                reach = max(2.0 * ell, (max(near0[b, m], near1[b, m]) + shared_gap[m])
                            / (sine if sine > 0.0 else 1.0))
                rays = reach * eps + (0.0 if shared_base[m] else theta[b] * shared_gap[m])
            top1 = max(top1, min(rays, both + ell * (turn[i] + turn[j])))
        out[b, 0] = top0
        out[b, 1] = top1
        if all_on:
            out[b, 2] = beside_on
        else:
            out[b, 2] = max(dp[b] + theta[b] * (reach0[b] + dp[b]), beside_max)
        out[b, 3] = top3
        out[b, 4] = dp[b] + theta[b] * body_radius
