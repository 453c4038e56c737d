"""
Compiled (numba) neighbour test of Henderson's atlas: whether two charts map one sheet of M.

Two charts are neighbours when their tangent spaces are within ``max_tangent_angle`` (the
cosine of their largest principal angle, the least singular value of B_a^T B_b, at least
cos_max) and each centre lies within epsilon of the other's tangent plane (Sec. IV, [36]).
Profiled on the slice's proof of non-existence (645 charts), testing a new chart against its
nearby ones cost about 0.15 ms a chart in numpy calls on arrays of a few rows (a batched SVD,
wrapped differences, einsums); here it is one call, which also returns the tangent
coordinates of each centre in the other chart (the planes :meth:`.atlas.Atlas._clip_pair`
cuts along).  Finding the charts near a point, the grid's candidates (a superset, often tens of
times the answer) are thinned in one call too, before numpy's exact distances.
"""

from __future__ import annotations

import numpy as np

from ..manifold.manifold import wrap_scalar
from ..model.jit import JIT, njit
from ..model.linalg import transpose_product


@njit(**JIT)
def _cosine(basis_a, basis_b):
    """Least singular value of basis_a^T basis_b (n, k) each: sqrt of the least eigenvalue."""
    k = basis_a.shape[1]
    m = np.empty((k, k))
    gram = np.empty((k, k))
    transpose_product(basis_a, basis_b, m)
    transpose_product(m, m, gram)
    return np.sqrt(max(np.linalg.eigvalsh(gram)[0], 0.0))


@njit(**JIT)
def _same_sheet(center, basis, centers, bases, periodic, epsilon, cos_max, mine, theirs, out):
    n, k = basis.shape
    to_other = np.empty(n)
    to_mine = np.empty(n)
    for e in range(centers.shape[0]):
        for a in range(n):
            to_other[a] = centers[e, a] - center[a]
            to_mine[a] = center[a] - centers[e, a]
            if periodic[a]:
                to_other[a], to_mine[a] = wrap_scalar(to_other[a]), wrap_scalar(to_mine[a])
        for j in range(k):
            s = 0.0
            t = 0.0
            for a in range(n):
                s += to_other[a] * basis[a, j]
                t += to_mine[a] * bases[e, a, j]
            mine[e, j] = s
            theirs[e, j] = t
        off_mine = 0.0
        off_theirs = 0.0
        for a in range(n):
            r = to_other[a]
            q = to_mine[a]
            for j in range(k):
                r -= mine[e, j] * basis[a, j]
                q -= theirs[e, j] * bases[e, a, j]
            off_mine += r * r
            off_theirs += q * q
        out[e] = (np.sqrt(off_mine) <= epsilon and np.sqrt(off_theirs) <= epsilon
                  and _cosine(basis, bases[e]) >= cos_max)


def tangent_cosine(basis_a: np.ndarray, basis_b: np.ndarray) -> float:
    """Return the cosine of the largest principal angle between two tangent spaces (n, k)."""
    return float(_cosine(np.ascontiguousarray(basis_a, dtype=np.float64),
                         np.ascontiguousarray(basis_b, dtype=np.float64)))


def same_sheet(center: np.ndarray, basis: np.ndarray, centers: np.ndarray, bases: np.ndarray,
               periodic: np.ndarray, epsilon: float,
               cos_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Tell for each chart (centres (E, n), bases (E, n, k)) whether it maps the sheet of one.

    The one is centred at ``center`` with tangent ``basis`` (n, k); periodic coordinates
    (n,) are wrapped.  Returns that mask (E,), phi of each centre in the one (E, k) and phi
    of the one's centre in each (E, k).
    """
    edges, k = len(centers), basis.shape[1]
    mine, theirs = np.empty((edges, k)), np.empty((edges, k))
    out = np.empty(edges, dtype=np.bool_)
    _same_sheet(*(np.ascontiguousarray(a, dtype=np.float64) for a in (center, basis, centers,
                                                                      bases)),
                np.ascontiguousarray(periodic, dtype=np.bool_), float(epsilon), float(cos_max),
                mine, theirs, out)
    return out, mine, theirs


@njit(**JIT)
def _near(centers, ids, x, periodic, bound, out):
    count = 0
    for i in ids:
        total = 0.0
        for a in range(x.shape[0]):
            d = centers[i, a] - x[a]
            if periodic[a]:
                d = wrap_scalar(d)
            total += d * d
            if total > bound:
                break
        if total <= bound:
            out[count] = i
            count += 1
    return count


def near(centers: np.ndarray, ids: np.ndarray, x: np.ndarray, periodic: np.ndarray,
         distance: float) -> np.ndarray:
    """
    Return the ids (rows of centers) whose centre may be within ``distance`` of x.

    Conservative: a row is dropped only when its wrapped squared distance exceeds distance^2
    by a relative 1e-9 (summed in another order than numpy's norm), so the exact test that
    follows decides every row near the bound.
    """
    out = np.empty(len(ids), dtype=np.int64)
    count = _near(centers, np.ascontiguousarray(ids, dtype=np.int64),
                  np.ascontiguousarray(x, dtype=np.float64),
                  np.ascontiguousarray(periodic, dtype=np.bool_),
                  float(distance) ** 2 * (1.0 + 1e-9), out)
    return out[:count]
