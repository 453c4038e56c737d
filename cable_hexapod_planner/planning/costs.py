"""
Transition costs c(x_j, x_k) and heuristics h(x) for the atlas search (Secs. IV and V).

Every cost reads what it needs from an ambient point through a small accessor (a rotation, a
position, a coordinate vector), so the search itself never knows what x means.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..model.orientation import so3_distance

Vector = np.ndarray


class Cost:
    """c(x_a, x_b) between neighbouring charts and the heuristic h(x) = c(x, x_goal)."""

    name = 'cost'

    def __call__(self, xa: Vector, xb: Vector) -> float:
        raise NotImplementedError

    def heuristic(self, x: Vector, goal: Vector) -> float:
        """Lower bound of the cost to the goal (the paper uses h = c(x, x_g))."""
        return self(x, goal)

    @property
    def unchecked(self) -> 'Cost':
        """Return the metric itself, without the checks of forbidden transitions."""
        return self


class EuclideanCost(Cost):
    """Plain Euclidean distance between coordinate vectors (the 6-D case)."""

    name = 'euclidean'

    def __init__(self, coordinates: Callable[[Vector], Vector],
                 difference: Callable[[Vector, Vector], Vector] | None = None) -> None:
        self.coordinates = coordinates
        self.difference = difference or (lambda a, b: a - b)

    def __call__(self, xa: Vector, xb: Vector) -> float:
        return float(np.linalg.norm(self.difference(self.coordinates(xa), self.coordinates(xb))))


class SquaredEuclideanCost(EuclideanCost):
    """Squared Euclidean distance, h = ||x - x_g||^2 of the free-flying GBF run (Sec. V-B)."""

    name = 'squared_euclidean'

    def __call__(self, xa: Vector, xb: Vector) -> float:
        return super().__call__(xa, xb) ** 2


class SO3GeodesicCost(Cost):
    """c = ||log(R_j^T R_k)||, the rotation angle between two orientations (Sec. V-A)."""

    name = 'so3_geodesic'

    def __init__(self, rotation: Callable[[Vector], np.ndarray]) -> None:
        self.rotation = rotation

    def __call__(self, xa: Vector, xb: Vector) -> float:
        return float(so3_distance(self.rotation(xa), self.rotation(xb)))


class GreatCircleCost(Cost):
    """c = r_s atan2(||n_i x n_j||, n_i . n_j), n = p - r_c: distance on the sphere (Eq. 17)."""

    name = 'great_circle'

    def __init__(self, position: Callable[[Vector], Vector], center: Vector,
                 radius: float) -> None:
        self.position = position
        self.center = np.asarray(center, float)
        self.radius = float(radius)

    def __call__(self, xa: Vector, xb: Vector) -> float:
        na = self.position(xa) - self.center
        nb = self.position(xb) - self.center
        return self.radius * float(np.arctan2(np.linalg.norm(np.cross(na, nb)), na @ nb))


class CheckedCost(Cost):
    """
    A cost whose transitions pass a check first: a failed check is an infinite cost.

    This is how collisions enter the search (Sec. IV): the check returns False for a
    chart-to-chart transition that collides, and the search never takes it.
    """

    def __init__(self, base: Cost, allowed: Callable[[Vector, Vector], bool]) -> None:
        self.base = base
        self.allowed = allowed
        self.name = base.name

    def __call__(self, xa: Vector, xb: Vector) -> float:
        return self.base(xa, xb) if self.allowed(xa, xb) else np.inf

    def heuristic(self, x: Vector, goal: Vector) -> float:
        return self.base.heuristic(x, goal)

    @property
    def unchecked(self) -> Cost:
        """Return the base metric."""
        return self.base
