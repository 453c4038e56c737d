"""
TOPP-RA's two passes (Pham & Pham 2018, reachability analysis), compiled, on exact polygons.

The path is cut into stages i = 0 .. N-1 of length delta_i between gridpoints; on stage i
u = s'' is constant and x = s'^2 goes from x_i to x_{i+1} = x_i + 2 delta_i u.  The limits of
stage i are the rows a_i u + b_i x_i + c_i <= 0 (:func:`.path_limits.canonical_coefficients`)
and 0 <= x_i <= x_max,i: a convex polygon P_i in (u, x), the box |u| <= U_BOX clipped by each
row (:func:`_clip`, Sutherland-Hodgman on a convex polygon: exact up to rounding).

1. Backward: the controllable sets K_N = [x_end, x_end] and K_i = the x-extent of P_i within the
   strip K_{i+1,lo} <= x + 2 delta_i u <= K_{i+1,hi} (:func:`_strip_extent`, exact also for the
   strip of width 0 at the end): the velocities from which the end can still be reached.  An
   empty K_i: the path is not controllable.
2. Forward: from x_0, the largest u that keeps (u, x_i) in P_i and x_{i+1} in K_{i+1} (a 1-D LP
   over the rows at x = x_i): the time-optimal profile over the stages.

Where rounding leaves the 1-D LP empty by more than FEASIBILITY_TOLERANCE (x_i on a vertex of
K_i), x_i is lowered by RETRY_SHRINK, at most RETRIES times, as toppra does.  The answer is
TOPP-RA's (test/test_topp_ra.py compares it with toppra 0.6.10's seidel solver); the timing
checks it against the full rows and the independent check replays the result.
"""

from __future__ import annotations

import numpy as np

from ..model.jit import JIT, njit

#: half-width of the box in u = s'' that the rows clip (far beyond any winch's acceleration)
U_BOX = 1e8
#: a 1-D LP empty by at most this share of s'^2 counts as a point (rounding: the sets' corners
#: come from clipping nearly parallel rows)
FEASIBILITY_TOLERANCE = 1e-8
#: the smallest s'^2 that scales the tolerance (at rest)
TINY_X = 1e-12
#: a velocity on a corner of its controllable set is lowered by this share when rounding left
#: no admissible u, at most RETRIES times
RETRY_SHRINK = 1e-3
RETRIES = 10


def path_velocities(a: np.ndarray, b: np.ndarray, c: np.ndarray, x_max: np.ndarray,
                    deltas: np.ndarray) -> np.ndarray | None:
    """
    Return the time-optimal s' at the N + 1 gridpoints, rest to rest; None if not controllable.

    a, b, c (N + 1, k): the rows of each gridpoint's stage (the last one's are not used: the
    end is at rest); x_max (N + 1,): the bounds of s'^2; deltas (N,) > 0: the stage lengths.
    ValueError for other shapes, a value not finite or a stage length <= 0.
    """
    a, b, c, x_max, deltas = (np.ascontiguousarray(v, dtype=np.float64)
                              for v in (a, b, c, x_max, deltas))
    n = len(deltas)
    if a.shape[0] != n + 1 or b.shape != a.shape or c.shape != a.shape or len(x_max) != n + 1:
        raise ValueError('path_velocities: rows (N + 1, k), x_max (N + 1,), deltas (N,)')
    if not (all(np.all(np.isfinite(v)) for v in (a, b, c, x_max, deltas))
            and np.all(deltas > 0.0)):
        raise ValueError('path_velocities: the rows, bounds and stage lengths must be finite '
                         'and the stage lengths > 0')
    sets = np.empty((n + 1, 2))
    if _controllable_sets(a, b, c, x_max, deltas, 0.0, sets) >= 0:
        return None
    x = np.empty(n + 1)
    if not _forward(a, b, c, deltas, sets, 0.0, x):
        return None
    sd = np.sqrt(np.maximum(x, 0.0))
    sd[0] = sd[-1] = 0.0
    return sd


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
def _controllable_sets(a, b, c, x_max, deltas, x_end, sets):
    """
    Fill sets (N + 1, 2) with the controllable sets K_i (lo, hi) of s'^2, backwards from x_end.

    Return -1, or the stage whose set is empty (the path is not controllable from there).
    """
    n = len(deltas)
    rows = a.shape[1]
    poly = np.empty((2, 2, rows + 4))
    sets[n, 0] = sets[n, 1] = x_end
    for i in range(n - 1, -1, -1):
        poly[0, 0, :4] = (-U_BOX, U_BOX, U_BOX, -U_BOX)
        poly[0, 1, :4] = (0.0, 0.0, x_max[i], x_max[i])
        m, src = 4, 0
        for j in range(rows):
            k = _clip(poly, src, m, a[i, j], b[i, j], c[i, j])
            if k >= 0:
                src, m = 1 - src, k
            if m == 0:
                return i
        lo, hi = _strip_extent(poly[src], m, 2.0 * deltas[i], sets[i + 1, 0], sets[i + 1, 1])
        if lo > hi:
            return i
        sets[i, 0], sets[i, 1] = max(lo, 0.0), hi
    return -1


@njit(**JIT)
def _strip_extent(poly, m, two_d, lo, hi):
    """
    Return the x-extent of the convex polygon poly[:, :m] (u, x) where lo <= x + two_d u <= hi.

    Vertices inside the strip and the edges' crossings of its two lines (exact for lo = hi, the
    rest at the end); a polygon that misses the strip by rounding only touches it at its nearest
    vertex.  (inf, -inf) when the strip misses it.
    """
    x_lo, x_hi = np.inf, -np.inf
    nearest, gap = 0, np.inf
    for v in range(m):
        w = poly[1, v] + two_d * poly[0, v]
        if lo <= w <= hi:
            x_lo, x_hi = min(x_lo, poly[1, v]), max(x_hi, poly[1, v])
        off = max(lo - w, w - hi)
        if off < gap:
            nearest, gap = v, off
        q = v + 1 if v + 1 < m else 0
        wq = poly[1, q] + two_d * poly[0, q]
        for line in (lo, hi):
            if (w < line < wq) or (wq < line < w):
                x = poly[1, v] + (line - w) / (wq - w) * (poly[1, q] - poly[1, v])
                x_lo, x_hi = min(x_lo, x), max(x_hi, x)
    if x_lo > x_hi and gap <= FEASIBILITY_TOLERANCE * max(abs(lo), abs(hi), 1.0):
        x_lo = x_hi = poly[1, nearest]
    return x_lo, x_hi


@njit(**JIT)
def _largest_u(a, b, c, i, x, two_d, lo_next, hi_next):
    """
    Return the largest u of stage i at s'^2 = x with x + 2 delta u in [lo_next, hi_next].

    NaN when no u is admissible beyond FEASIBILITY_TOLERANCE (as a share of s'^2).
    """
    lo = max(-U_BOX, (lo_next - x) / two_d)
    hi = min(U_BOX, (hi_next - x) / two_d)
    slack = 0.0
    for j in range(a.shape[1]):
        rest = b[i, j] * x + c[i, j]
        if a[i, j] > 0.0:
            hi = min(hi, -rest / a[i, j])
        elif a[i, j] < 0.0:
            lo = max(lo, -rest / a[i, j])
        elif rest > 0.0:
            slack = max(slack, rest / (abs(b[i, j] * x) + abs(c[i, j])))
    # lo > hi by rounding: x_i a hair above its set, in units of s'^2 (2 delta u is one)
    if slack > FEASIBILITY_TOLERANCE or (lo - hi) * two_d > FEASIBILITY_TOLERANCE * max(
            x, hi_next, TINY_X):
        return np.nan
    return hi


@njit(**JIT)
def _forward(a, b, c, deltas, sets, x_start, x):
    """Fill x (N + 1,) with the forward pass's s'^2 from x_start; False if it cannot go on."""
    n = len(deltas)
    if x_start > sets[0, 1] * (1.0 + FEASIBILITY_TOLERANCE) or x_start < sets[0, 0]:
        return False
    x[0] = x_start
    for i in range(n):
        two_d = 2.0 * deltas[i]
        u = np.nan
        for _ in range(RETRIES + 1):
            u = _largest_u(a, b, c, i, x[i], two_d, sets[i + 1, 0], sets[i + 1, 1])
            if not np.isnan(u):
                break
            x[i] *= 1.0 - RETRY_SHRINK
        if np.isnan(u):
            return False
        x[i + 1] = min(sets[i + 1, 1], max(sets[i + 1, 0], x[i] + two_d * u))
    return True
