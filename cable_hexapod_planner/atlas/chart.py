"""
A chart of Henderson's atlas (Sec. IV).

Its centre on M, tangent basis, radius and polytope domain.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .polytope import Polytope
from ..manifold.manifold import Manifold, Projection


@dataclass
class Chart:
    """
    Local map of M around ``center``: phi = psi_inverse projects onto the tangent space, psi lifts.

    ``domain`` is the box [-r, r]^k cut by one half-space per neighbour; the chart is *closed*
    once every vertex of its domain lies inside the radius-r ball (nothing left to expand), and
    *border* when an expansion direction ran into the boundary of M or of the search box, and
    *incomplete* when its expansion was given up before it closed (the atlas then has a hole
    there, so exhausting the component proves nothing).
    """

    index: int
    center: np.ndarray
    basis: np.ndarray
    radius: float
    domain: Polytope
    border: bool = False
    expanded: bool = False
    incomplete: bool = False
    neighbours: set[int] = field(default_factory=set)

    def phi(self, manifold: Manifold, x: np.ndarray) -> np.ndarray:
        """Tangent coordinates of an ambient point (orthogonal projection on the tangent space)."""
        return self.basis.T @ manifold.difference(x, self.center)

    psi_inverse = phi

    def psi(self, manifold: Manifold, u: np.ndarray, tol: float, max_iter: int) -> Projection:
        """Return the point of M over tangent coordinates u (Newton orthogonal to this chart)."""
        return manifold.project(self.center, self.basis, u, tol=tol, max_iter=max_iter,
                                max_step=4.0 * self.radius)

    def distance_to_tangent(self, manifold: Manifold, x: np.ndarray) -> float:
        """Distance of x from the tangent plane at the centre."""
        delta = manifold.difference(x, self.center)
        return float(np.linalg.norm(delta - self.basis @ (self.basis.T @ delta)))

    def covers(self, manifold: Manifold, x: np.ndarray, epsilon: float) -> bool:
        """Whether x lies over the chart's ball and close to its tangent plane."""
        return bool(covered_by(manifold, [self], x, epsilon)[0])


def covered_by(manifold: Manifold, charts: Sequence[Chart], x: np.ndarray,
               epsilon: float) -> np.ndarray:
    """Tell for each chart whether it covers x (:meth:`Chart.covers`), in one vectorised call."""
    if not charts:
        return np.zeros(0, dtype=bool)
    delta = manifold.difference(x, np.array([c.center for c in charts]))
    bases = np.array([c.basis for c in charts])
    u = np.einsum('cnk,cn->ck', bases, delta)
    off_tangent = np.linalg.norm(delta - np.einsum('cnk,ck->cn', bases, u), axis=1)
    return ((np.linalg.norm(u, axis=1) <= np.array([c.radius for c in charts]))
            & (off_tangent <= epsilon))
