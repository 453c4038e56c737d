"""
The rows that bound each TOPP-RA stage: the others are implied, and handed over as padding.

At stage i, TOPP-RA's LPs range over the polygon P_i = {(u, x): a_i u + b_i x + c_i <= 0,
0 <= x <= x_max,i} (24 (SUBDIVISION + 1) rows, :func:`.path_limits.canonical_coefficients`).
Most rows are implied by the others (the nine fine points of a segment give nearly parallel
rows, and one or two limits bind at a time), yet seidel's incremental 2-D LP re-solves on every
row its current optimum violates: on Table I's 500-sample path the LPs took up to twice as long
as on a 460-sample one.  :func:`binding_rows` computes P_i exactly (the box clipped by each row,
a convex polygon) and keeps the rows that pass within a relative EPS of one of its vertices:
a dropped row is strictly satisfied at every vertex, so on all of the convex P_i, and the
feasible set, hence TOPP-RA's answer, does not change.  An empty P_i keeps every row (TOPP-RA
then reports the stage).  The timing still checks the full rows (the smoothed usage) and the
independent check every limit.
"""

from __future__ import annotations

import numpy as np

from ..model.jit import JIT, njit

#: a row is kept if it comes within this share of its terms' size of a vertex of P_i
EPS = 1e-9
#: half-width of the box in u = s'' clipped by the rows (TOPP-RA's own bound on variables)
U_BOX = 1e8


def binding_rows(a: np.ndarray, b: np.ndarray, c: np.ndarray,
                 xbound: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return a, b, c (stages, k) with each stage's binding rows first, padded by 0 u + 0 x - 1.

    k is the largest number of binding rows of a stage; xbound (stages, 2) as TOPP-RA's.
    """
    a, b, c = (np.ascontiguousarray(v, dtype=np.float64) for v in (a, b, c))
    keep = np.zeros(a.shape, dtype=np.bool_)
    _binding(a, b, c, np.ascontiguousarray(xbound[:, 1], dtype=np.float64), keep)
    k = max(int(keep.sum(axis=1).max()), 1)
    out = np.zeros((3, len(a), k))
    out[2] = -1.0
    _compact(a, b, c, keep, out)
    return out[0], out[1], out[2]


@njit(**JIT)
def _clip(poly, src, n, a, b, c):
    """
    Clip the convex polygon poly[src, :, :n] (u, x) by a u + b x + c <= 0; return its size.

    The clipped polygon goes to poly[1 - src] (-1: the row does not cut, poly unchanged).
    """
    cuts = False
    for i in range(n):
        if a * poly[src, 0, i] + b * poly[src, 1, i] + c > 0.0:
            cuts = True
            break
    if not cuts:
        return -1
    k = 0
    dst = 1 - src
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        ui, xi, uj, xj = poly[src, 0, i], poly[src, 1, i], poly[src, 0, j], poly[src, 1, j]
        fi = a * ui + b * xi + c
        fj = a * uj + b * xj + c
        if fi <= 0.0:
            poly[dst, 0, k] = ui
            poly[dst, 1, k] = xi
            k += 1
        if (fi < 0.0 < fj) or (fj < 0.0 < fi):
            t = fi / (fi - fj)
            poly[dst, 0, k] = ui + t * (uj - ui)
            poly[dst, 1, k] = xi + t * (xj - xi)
            k += 1
    return k


@njit(**JIT)
def _binding(a, b, c, xmax, keep):
    """Mark in keep (stages, rows) the rows within EPS of a vertex of each stage's polygon."""
    rows = a.shape[1]
    poly = np.empty((2, 2, rows + 5))
    for i in range(a.shape[0]):
        poly[0, 0, :4] = (-U_BOX, U_BOX, U_BOX, -U_BOX)
        poly[0, 1, :4] = (0.0, 0.0, xmax[i], xmax[i])
        n = 4
        src = 0
        for j in range(rows):
            m = _clip(poly, src, n, a[i, j], b[i, j], c[i, j])
            if m >= 0:
                src = 1 - src
                n = m
            if n == 0:
                break
        if n == 0:
            keep[i, :] = True    # empty: every row, for TOPP-RA to report the stage
            continue
        for j in range(rows):
            for v in range(n):
                u, x = poly[src, 0, v], poly[src, 1, v]
                value = a[i, j] * u + b[i, j] * x + c[i, j]
                if value >= -EPS * (abs(a[i, j] * u) + abs(b[i, j] * x) + abs(c[i, j])):
                    keep[i, j] = True
                    break


@njit(**JIT)
def _compact(a, b, c, keep, out):
    """Copy each stage's kept rows, in order, to the front of out (3, stages, k)."""
    for i in range(a.shape[0]):
        k = 0
        for j in range(a.shape[1]):
            if keep[i, j]:
                out[0, i, k], out[1, i, k], out[2, i, k] = a[i, j], b[i, j], c[i, j]
                k += 1
