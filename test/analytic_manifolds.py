"""Analytic manifolds with known geometry, the atlas's test fixtures."""

from __future__ import annotations

import numpy as np

from cable_hexapod_planner.manifold import Manifold


class Sphere(Manifold):
    """The unit (k)-sphere in R^(k+1): F(x) = x.x - 1."""

    def __init__(self, dim: int = 2) -> None:
        self.ambient_dim = dim + 1
        self.dim = dim
        self.periodic = np.zeros(dim + 1, bool)
        self.lower = np.full(dim + 1, -np.inf)
        self.upper = np.full(dim + 1, np.inf)

    def F(self, x):
        return np.array([x @ x - 1.0])

    def jacobian(self, x):
        return 2.0 * x[None, :]

    @staticmethod
    def geodesic(a, b):
        return float(np.arctan2(np.linalg.norm(np.cross(a, b)), a @ b))


class Torus(Manifold):
    """Torus of radii (R, r) around the z axis: (sqrt(x^2+y^2) - R)^2 + z^2 - r^2 = 0."""

    def __init__(self, big: float = 1.0, small: float = 0.4) -> None:
        self.big, self.small = big, small
        self.ambient_dim, self.dim = 3, 2
        self.periodic = np.zeros(3, bool)
        self.lower = np.full(3, -np.inf)
        self.upper = np.full(3, np.inf)

    def F(self, x):
        rho = np.hypot(x[0], x[1])
        return np.array([(rho - self.big) ** 2 + x[2] ** 2 - self.small ** 2])

    def jacobian(self, x):
        rho = np.hypot(x[0], x[1])
        c = 2.0 * (rho - self.big) / rho
        return np.array([[c * x[0], c * x[1], 2.0 * x[2]]])

    def point(self, a, b):
        return np.array([(self.big + self.small * np.cos(b)) * np.cos(a),
                         (self.big + self.small * np.cos(b)) * np.sin(a), self.small * np.sin(b)])


class AngleCircle(Manifold):
    """The line theta in R (periodic) times a parabola: y = cos(theta); a 1-manifold with topology."""

    def __init__(self) -> None:
        self.ambient_dim, self.dim = 2, 1
        self.periodic = np.array([True, False])
        self.lower = np.full(2, -np.inf)
        self.upper = np.full(2, np.inf)

    def F(self, x):
        return np.array([x[1] - np.cos(x[0])])

    def jacobian(self, x):
        return np.array([[np.sin(x[0]), 1.0]])
