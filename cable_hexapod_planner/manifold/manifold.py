"""
Implicitly defined manifolds M = {x : F(x) = 0}: the contract between the math and the planner.

The atlas (Sec. IV) only ever talks to this interface, in the manner of OMPL's constrained
planning: F, its Jacobian, the box that bounds the search, which coordinates are angles, and
the two chart maps.  Subclasses that know more about their structure may override
:meth:`Manifold.tangent_basis` and :meth:`Manifold.project` with faster, exact equivalents.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..model.jit import JIT, njit
from ..model.orientation import TWO_PI


@dataclass(frozen=True)
class Projection:
    """Outcome of a Newton projection onto M (never hidden: ``converged`` says if it worked)."""

    x: np.ndarray
    converged: bool
    iterations: int
    residual: float


def wrap_angles(delta: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """Wrap the periodic components of a difference vector into [-pi, pi)."""
    return _wrapped(np.array(delta, dtype=float, copy=True, order='C'), periodic)


def _wrapped(out: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """Wrap the periodic components of ``out`` (C-contiguous, made by the caller) in place."""
    if periodic.shape != out.shape[-1:]:    # the compiled loop reads periodic unchecked
        raise ValueError(f'{len(periodic)} periodic flags for vectors of {out.shape[-1:]}')
    if periodic.any():
        _wrap_rows(out.reshape(-1, out.shape[-1]), periodic)
    return out


@njit(**JIT)
def wrap_scalar(value):
    """Return one angle wrapped into [-pi, pi): orientation.wrap_angle, compiled for kernels."""
    return np.remainder(value + np.pi, TWO_PI) - np.pi


@njit(**JIT)
def _wrap_rows(rows, periodic):
    """Wrap the periodic columns of rows (m, n) in place into [-pi, pi) (one compiled call)."""
    for i in range(rows.shape[0]):
        for j in range(rows.shape[1]):
            if periodic[j]:
                rows[i, j] = wrap_scalar(rows[i, j])


class Layout:
    """Named, shaped blocks of a flat vector (the variables x or the equations F)."""

    def __init__(self, blocks: Sequence[tuple[str, tuple[int, ...]]]) -> None:
        self._blocks: dict[str, tuple[slice, tuple[int, ...]]] = {}
        start = 0
        for name, shape in blocks:
            stop = start + int(np.prod(shape, dtype=int))
            self._blocks[name] = (slice(start, stop), tuple(shape))
            start = stop
        self.size = start

    @property
    def names(self) -> tuple[str, ...]:
        """Block names in order."""
        return tuple(self._blocks)

    def block_slice(self, name: str) -> slice:
        """Flat slice of a block."""
        return self._blocks[name][0]

    def index(self, name: str) -> np.ndarray:
        """Flat indices of a block, in the block's shape."""
        sl, shape = self._blocks[name]
        return np.arange(sl.start, sl.stop).reshape(shape)

    def get(self, vec: np.ndarray, name: str) -> np.ndarray:
        """Return the block of vec (a view) in its shape."""
        sl, shape = self._blocks[name]
        return vec[sl].reshape(shape)

    def pack(self, **blocks: np.ndarray) -> np.ndarray:
        """Pack a flat vector from all blocks given by name."""
        if set(blocks) != set(self._blocks):
            raise ValueError(f'pack needs exactly the blocks {self.names}')
        out = np.empty(self.size)
        for name, value in blocks.items():
            out[self.block_slice(name)] = np.ravel(value)
        return out


class Manifold(ABC):
    """
    A smooth k-dimensional manifold in R^n given by F(x) = 0 with a full-rank Jacobian.

    Attributes set by subclasses:
      ambient_dim  n, the number of variables of x
      dim          k, the manifold dimension (n minus the number of equations)
      periodic     boolean mask (n,), variables identified modulo 2*pi
      lower, upper the box bounding the search (may hold +-inf); charts whose centre leaves it
                   are not expanded (e.g. theta in [0, pi] of Sec. V-A)
      index_dims   the coordinates the atlas's spatial index hashes (default: the first four);
                   distances on them never exceed the ambient distance
    """

    ambient_dim: int
    dim: int
    periodic: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @property
    def index_dims(self) -> np.ndarray:
        """Coordinates hashed by the atlas's spatial index: the first four by default."""
        return np.arange(min(self.ambient_dim, 4))

    @abstractmethod
    def F(self, x: np.ndarray) -> np.ndarray:
        """Residual of the defining equations, shape (n - k,)."""

    @abstractmethod
    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """Analytic Jacobian dF/dx, shape (n - k, n)."""

    def difference(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Return x - y with periodic coordinates wrapped into [-pi, pi)."""
        return _wrapped(np.subtract(x, y, dtype=float, order='C'), self.periodic)

    def normalize(self, x: np.ndarray) -> np.ndarray:
        """Return the representative of x with periodic coordinates in [-pi, pi)."""
        return wrap_angles(x, self.periodic)

    def in_bounds(self, x: np.ndarray) -> bool:
        """Whether x lies in the search box (periodic coordinates are never bounded)."""
        return bool(np.all(x >= self.lower) and np.all(x <= self.upper))

    def tangent_basis(self, x: np.ndarray) -> np.ndarray:
        """Orthonormal basis (n, k) of the kernel of the Jacobian at x (generic: full QR)."""
        jac = self.jacobian(x)
        q, _ = np.linalg.qr(jac.T, mode='complete')
        return q[:, jac.shape[0]:]

    def project(
        self,
        center: np.ndarray,
        basis: np.ndarray,
        u: np.ndarray,
        tol: float = 1e-10,
        max_iter: int = 30,
        max_step: float = np.inf,
    ) -> Projection:
        """
        psi(u): the point of M with basis^T (x - center) = u (Newton orthogonal to the chart).

        Solves [F(x); basis^T (x - center) - u] = 0 from x = center + basis u.  Steps longer than
        ``max_step`` abort the projection (it left the basin of the chart).
        """
        x = center + basis @ u
        res = np.inf
        for it in range(1, max_iter + 1):
            f = self.F(x)
            g = basis.T @ self.difference(x, center) - u
            res = float(max(np.max(np.abs(f), initial=0.0), np.max(np.abs(g), initial=0.0)))
            if res < tol:
                return Projection(x, True, it - 1, res)
            if not np.isfinite(res):
                break
            a = np.vstack([self.jacobian(x), basis.T])
            try:
                step = np.linalg.solve(a, -np.concatenate([f, g]))
            except np.linalg.LinAlgError:
                break
            if not np.all(np.isfinite(step)) or np.linalg.norm(step) > max_step:
                break
            x = x + step
        return Projection(x, False, max_iter, res)

    def connects(self, xa: np.ndarray, xb: np.ndarray) -> bool:
        """
        Whether the atlas may join two nearby points of M by an edge.

        Manifolds without an inner boundary (the analytic fixtures) always may; the navigation
        manifold checks the segment it will draw between them (see its override).
        """
        return True

    def connects_many(self, xa: np.ndarray, xb: np.ndarray) -> np.ndarray:
        """Tell for each row i whether ``connects(xa[i], xb[i])``."""
        return np.array([self.connects(a, b) for a, b in zip(xa, xb)], dtype=bool)

    def interpolate(self, xa: np.ndarray, xb: np.ndarray, t: float) -> np.ndarray | None:
        """
        Return a point of M between xa (t = 0) and xb (t = 1).

        It is psi_a(t phi_a(xb)) in the chart at xa.

        None where the projection does not converge, or where the chart at xa does not map
        phi_a(xb) back to xb itself.  Subclasses with a global parametrization
        override this with a straight line in their parameters.
        """
        basis = self.tangent_basis(xa)
        u = basis.T @ self.difference(xb, xa)
        end = self.project(xa, basis, u)
        if (not end.converged
                or np.linalg.norm(self.difference(end.x, xb)) > 1e-6 * (1 + np.linalg.norm(u))):
            return None  # xb is not over the chart at xa (e.g. the far side of a sphere)
        proj = end if t == 1.0 else self.project(xa, basis, t * u)
        return proj.x if proj.converged else None

    def interpolate_rows(self, xa: np.ndarray, xb: np.ndarray,
                         ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Return interpolate(xa[i], xb[i], ts[i]) for every row i, and the side of each.

        The side is non-zero where there is a point (subclasses tell apart the sides of a
        singular set that no path crosses), 0 where there is none (that row is NaN).
        """
        out = np.full(np.shape(xa), np.nan)
        side = np.zeros(len(ts), dtype=int)
        for i, (a, b, t) in enumerate(zip(xa, xb, ts)):
            point = self.interpolate(a, b, float(t))
            if point is not None:
                out[i], side[i] = point, 1
        return out, side

    def interpolate_many(self, xa: np.ndarray, xb: np.ndarray,
                         ts: np.ndarray) -> np.ndarray | None:
        """
        Return the points from xa to xb at every t of ``ts`` (rows), by interpolate_rows.

        None if any point fails or they do not all lie on one side.
        """
        ts = np.asarray(ts, float)
        points, side = self.interpolate_rows(np.broadcast_to(xa, (len(ts), len(xa))),
                                             np.broadcast_to(xb, (len(ts), len(xb))), ts)
        return None if len(ts) and (side[0] == 0 or np.any(side != side[0])) else points
