"""
Compiled dense linear algebra for stacks of small matrices (numba): LU with partial pivoting.

numpy's batched ``linalg.solve`` and ``linalg.det`` call LAPACK once per matrix: for a
stack of 6 x 6 force Jacobians (Eq. 4) that per-matrix overhead is most of the cost, about
1 microsecond a matrix with one right-hand side.  :func:`solve_many` factors each matrix once
in a compiled loop, gives its determinant from the same factors, and solves for every
right-hand side.  :func:`lu_factor` and :func:`lu_solve` are the kernels' own building blocks
(one matrix, in place), and :func:`cross3` their cross product.  The algorithm is LAPACK's
(getrf: partial pivoting), so results agree with numpy's to rounding.
:func:`orthonormal_columns` is the QR of one tangent matrix, for the atlas's chart bases.
"""

from __future__ import annotations

import numpy as np

from .jit import JIT, njit


@njit(**JIT)
def cross3(a, b, out):
    """Write a x b of 3-vectors into out (no allocation)."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(**JIT)
def transpose_product(a, b, out):
    """Write a^T b of a (n, p) and b (n, q) into out (p, q), each sum in order of n."""
    for i in range(a.shape[1]):
        for j in range(b.shape[1]):
            s = 0.0
            for r in range(a.shape[0]):
                s += a[r, i] * b[r, j]
            out[i, j] = s


@njit(**JIT)
def lu_factor(a, piv):
    """In-place LU with partial pivoting of a square matrix; returns det(a) (0: singular)."""
    n = a.shape[0]
    det = 1.0
    for k in range(n):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                p = i
        piv[k] = p
        if p != k:
            det = -det
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
        det *= a[k, k]
        if a[k, k] == 0.0:
            return 0.0
        for i in range(k + 1, n):
            a[i, k] /= a[k, k]
            f = a[i, k]
            for j in range(k + 1, n):
                a[i, j] -= f * a[k, j]
    return det


@njit(**JIT)
def lu_solve(lu, piv, b):
    """Solve in place for every column of b (n, m) with the factors of :func:`lu_factor`."""
    n = lu.shape[0]
    m = b.shape[1]
    for k in range(n):
        p = piv[k]
        if p != k:
            for j in range(m):
                b[k, j], b[p, j] = b[p, j], b[k, j]
    for j in range(m):
        for i in range(1, n):
            s = b[i, j]
            for k in range(i):
                s -= lu[i, k] * b[k, j]
            b[i, j] = s
        for i in range(n - 1, -1, -1):
            s = b[i, j]
            for k in range(i + 1, n):
                s -= lu[i, k] * b[k, j]
            b[i, j] = s / lu[i, i]


@njit(**JIT)
def _solve_many(a, b, det):
    """Solve a[k] x = b[k] in place of b[k] for every k; det[k] = det a[k] (a kept)."""
    n = a.shape[1]
    lu = np.empty((n, n))
    piv = np.empty(n, dtype=np.int64)
    for k in range(a.shape[0]):
        lu[:, :] = a[k]
        det[k] = lu_factor(lu, piv)
        if det[k] != 0.0 and np.isfinite(det[k]):
            lu_solve(lu, piv, b[k])
        else:
            b[k, :, :] = np.nan


def solve_many(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return x with a x = b and det a, for matrices a (..., n, n) and right-hand sides (..., n, m).

    The leading shapes broadcast.  Where det a is 0 or not finite, x is NaN; a nearly
    singular matrix is the caller's to judge from det (e.g. feasibility.SINGULAR_TOL).
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    n, m = a.shape[-1], b.shape[-1]
    lead = np.broadcast_shapes(a.shape[:-2], b.shape[:-2])
    mats = np.ascontiguousarray(np.broadcast_to(a, lead + (n, n)).reshape(-1, n, n))
    x = np.array(np.broadcast_to(b, lead + (n, m)).reshape(-1, n, m), order='C')
    det = np.empty(len(mats))
    _solve_many(mats, x, det)
    return x.reshape(lead + (n, m)), det.reshape(lead)


@njit(**JIT)
def _orthonormal_columns(a):
    q, _ = np.linalg.qr(a)
    return q


def orthonormal_columns(a: np.ndarray) -> np.ndarray:
    """
    Return Q of the reduced QR of a (n, k), n >= k: orthonormal columns spanning a's.

    numba's ``np.linalg.qr`` (LAPACK's Householder geqrf / orgqr) in one compiled call,
    without numpy's per-call overhead (about 22 -> 2 us for a 32 x 2 tangent matrix).
    """
    return _orthonormal_columns(np.ascontiguousarray(a, dtype=np.float64))
