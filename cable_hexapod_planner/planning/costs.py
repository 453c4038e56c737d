"""
Transition costs c(x_j, x_k) and heuristics h(x) for the atlas search (Secs. IV and V).

Every cost reads what it needs from an ambient point through a small accessor (the angles, a
position, a coordinate vector), so the search itself never knows what x means.  Accessors and
costs work on rows of points too (leading dimensions), so the cost of a densely sampled curve,
:meth:`Cost.along`, is one vectorised call.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..model.kernels import great_circle_distance, tilt_torsion_distance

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

    def allowed(self, xa: Vector, xb: Vector) -> bool:
        """Tell whether the transition xa -> xb may be taken (a metric forbids none)."""
        return True

    def along(self, points: np.ndarray) -> float:
        """
        Return the cost of a curve sampled densely (rows).

        That is c summed over consecutive samples: the integral of the metric along the curve
        for a length metric.
        """
        return float(sum(self(a, b) for a, b in zip(points[:-1], points[1:])))

    def along_each(self, curves: Sequence[np.ndarray]) -> np.ndarray:
        """Return :meth:`along` of each of several curves (rows of samples each)."""
        return np.array([self.along(np.asarray(c, float)) for c in curves], dtype=float)

    def many(self, x: Vector, ys: np.ndarray) -> np.ndarray:
        """Return c(x, y) for every row y of ys."""
        return np.array([self(x, y) for y in ys], dtype=float)

    def between(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Return c(x, y) for corresponding rows x of xs and y of ys."""
        return np.array([self(x, y) for x, y in zip(xs, ys)], dtype=float)

    def heuristic_many(self, xs: np.ndarray, goal: Vector) -> np.ndarray:
        """Return h(x) for every row x of xs."""
        return np.array([self.heuristic(x, goal) for x in xs], dtype=float)


class RowCost(Cost):
    """A cost given by ``steps``, vectorised over the leading dimensions of its arguments."""

    def steps(self, xa: Vector, xb: Vector) -> np.ndarray:
        """Return c between corresponding rows of xa and xb."""
        raise NotImplementedError

    def __call__(self, xa: Vector, xb: Vector) -> float:
        return float(self.steps(xa, xb))

    def along(self, points: np.ndarray) -> float:
        points = np.asarray(points, float)
        return float(np.sum(self.steps(points[:-1], points[1:])))

    def along_each(self, curves: Sequence[np.ndarray]) -> np.ndarray:
        """Return :meth:`along` of each curve, the steps of all of them in one call."""
        sizes = np.array([len(c) for c in curves])
        if len(sizes) == 0 or sizes.min() < 1:
            return super().along_each(curves)
        points = np.concatenate([np.asarray(c, float) for c in curves])
        steps = np.asarray(self.steps(points[:-1], points[1:]), float)
        first = np.cumsum(sizes) - sizes
        # each curve's own steps, summed as along sums them (the same rounding)
        return np.array([np.sum(steps[a:a + n - 1])
                         for a, n in zip(first.tolist(), sizes.tolist())])

    def many(self, x: Vector, ys: np.ndarray) -> np.ndarray:
        return np.asarray(self.steps(np.asarray(x, float)[None], np.asarray(ys, float)), float)

    def between(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        return np.asarray(self.steps(np.asarray(xs, float), np.asarray(ys, float)), float)

    def heuristic_many(self, xs: np.ndarray, goal: Vector) -> np.ndarray:
        return self.many(goal, xs)


class EuclideanCost(RowCost):
    """Plain Euclidean distance between coordinate vectors (the 6-D case)."""

    name = 'euclidean'

    def __init__(self, coordinates: Callable[[Vector], Vector],
                 difference: Callable[[Vector, Vector], Vector] | None = None) -> None:
        self.coordinates = coordinates
        self.difference = difference or (lambda a, b: a - b)

    def steps(self, xa: Vector, xb: Vector) -> np.ndarray:
        delta = self.difference(self.coordinates(xa), self.coordinates(xb))
        return np.linalg.norm(delta, axis=-1)


class SquaredEuclideanCost(EuclideanCost):
    """Squared Euclidean distance, h = ||x - x_g||^2 of the free-flying GBF run (Sec. V-B)."""

    name = 'squared_euclidean'

    def steps(self, xa: Vector, xb: Vector) -> np.ndarray:
        return super().steps(xa, xb) ** 2


class SO3GeodesicCost(RowCost):
    """
    c = ||log(R_j^T R_k)||, the rotation angle between two orientations (Sec. V-A).

    ``angles`` gives the tilt-and-torsion angles of points (..., 3); the angle between their
    rotations is one compiled call per batch (:func:`..model.kernels.tilt_torsion_distance`).
    """

    name = 'so3_geodesic'

    def __init__(self, angles: Callable[[Vector], np.ndarray]) -> None:
        self.angles = angles

    def steps(self, xa: Vector, xb: Vector) -> np.ndarray:
        return tilt_torsion_distance(self.angles(xa), self.angles(xb))


class GreatCircleCost(RowCost):
    """c = r_s atan2(||n_i x n_j||, n_i . n_j), n = p - r_c: distance on the sphere (Eq. 17)."""

    name = 'great_circle'

    def __init__(self, position: Callable[[Vector], Vector], center: Vector,
                 radius: float) -> None:
        self.position = position
        self.center = np.asarray(center, float)
        self.radius = float(radius)

    def steps(self, xa: Vector, xb: Vector) -> np.ndarray:
        return great_circle_distance(self.position(xa), self.position(xb), self.center,
                                     self.radius)


class CheckedCost(Cost):
    """
    A cost whose transitions pass a check first: a failed check is an infinite cost.

    This is how forbidden transitions enter the search (Sec. IV), whatever forbids them: the
    check returns False for a chart-to-chart transition that collides, or that the planner
    could not draw as a continuous path on M above the margin floor, and the search never
    takes it (it relaxes an edge only if ``allowed``).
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

    def heuristic_many(self, xs: np.ndarray, goal: Vector) -> np.ndarray:
        return self.base.heuristic_many(xs, goal)
