"""Analytic manifolds with known geometry, the atlas's test fixtures."""

from __future__ import annotations

from cable_hexapod_planner.atlas.atlas import AtlasParameters
from cable_hexapod_planner.manifold.manifold import Manifold
import numpy as np


def atlas_parameters(**overrides) -> AtlasParameters:
    """
    Return the continuation settings of these fixtures, overridden by keyword.

    The paper's r = epsilon = 0.15 and Newton to 1e-9 (the planner's own defaults are for its
    conditioned metric).
    """
    return AtlasParameters(**{'radius': 0.15, 'epsilon': 0.15, 'newton_tolerance': 1e-9,
                              **overrides})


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
    """
    The line theta in R (periodic) times a parabola: y = cos(theta).

    A 1-manifold with topology.
    """

    def __init__(self) -> None:
        self.ambient_dim, self.dim = 2, 1
        self.periodic = np.array([True, False])
        self.lower = np.full(2, -np.inf)
        self.upper = np.full(2, np.inf)

    def F(self, x):
        return np.array([x[1] - np.cos(x[0])])

    def jacobian(self, x):
        return np.array([[np.sin(x[0]), 1.0]])


# -- further fixtures for the atlas and search tests ---------------------------------------------

def great_circle_angle(a, b):
    """
    Angle between two points of a unit sphere of any dimension.

    In the atan2 form, accurate near 0 and pi.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    dot = float(a @ b)
    wedge = max(float(a @ a) * float(b @ b) - dot * dot, 0.0)
    return float(np.arctan2(np.sqrt(wedge), dot))


def random_sphere_points(dim, count, rng):
    """``count`` points uniformly distributed on the unit dim-sphere in R^(dim+1)."""
    p = rng.normal(size=(count, dim + 1))
    return p / np.linalg.norm(p, axis=1)[:, None]


class Circle(Sphere):
    """The unit circle in R^2 (a 1-manifold without periodic coordinates); length 2 pi."""

    def __init__(self) -> None:
        super().__init__(1)


class Plane(Manifold):
    """
    The plane n . x = d in R^3, optionally bounded by a search box: exact chart maps.

    psi(u) = c + B u and phi(x) = B^T (x - c) hold exactly, and Newton converges in one step.
    """

    def __init__(self, normal=(0.0, 0.0, 1.0), offset: float = 0.0,
                 half_width: float = np.inf) -> None:
        n = np.asarray(normal, float)
        self.normal = n / np.linalg.norm(n)
        self.offset = float(offset) / float(np.linalg.norm(n))
        self.ambient_dim, self.dim = 3, 2
        self.periodic = np.zeros(3, bool)
        self.lower = np.full(3, -half_width)
        self.upper = np.full(3, half_width)

    def F(self, x):
        return np.array([self.normal @ x - self.offset])

    def jacobian(self, x):
        return self.normal[None, :].copy()


class Hyperboloid(Manifold):
    """
    The two-sheeted hyperboloid x^2 + y^2 - z^2 = -1 (sheets z >= 1 and z <= -1).

    It is cut by the search box |x|, |y| <= ``half_width``, |z| <= ``z_max`` so that each sheet
    is a finite component.
    """

    def __init__(self, half_width: float = 1.2, z_max: float = 1.6) -> None:
        self.ambient_dim, self.dim = 3, 2
        self.periodic = np.zeros(3, bool)
        self.lower = np.array([-half_width, -half_width, -z_max])
        self.upper = np.array([half_width, half_width, z_max])

    def F(self, x):
        return np.array([x[0] ** 2 + x[1] ** 2 - x[2] ** 2 + 1.0])

    def jacobian(self, x):
        return np.array([[2.0 * x[0], 2.0 * x[1], -2.0 * x[2]]])

    @staticmethod
    def point(x, y, sheet=1):
        return np.array([x, y, sheet * np.sqrt(1.0 + x * x + y * y)])


class WavyTorus(Manifold):
    """
    A flat-ish 2-torus with two periodic coordinates: x = (a, b, z), z = h sin(a) cos(b).

    Both a and b are angles (identified modulo 2 pi), so charts near a = +-pi or b = +-pi must
    find their neighbours across the wrap.
    """

    def __init__(self, height: float = 0.3) -> None:
        self.height = float(height)
        self.ambient_dim, self.dim = 3, 2
        self.periodic = np.array([True, True, False])
        self.lower = np.full(3, -np.inf)
        self.upper = np.full(3, np.inf)

    def F(self, x):
        return np.array([x[2] - self.height * np.sin(x[0]) * np.cos(x[1])])

    def jacobian(self, x):
        h = self.height
        return np.array([[-h * np.cos(x[0]) * np.cos(x[1]), h * np.sin(x[0]) * np.sin(x[1]), 1.0]])

    def point(self, a, b):
        return np.array([a, b, self.height * np.sin(a) * np.cos(b)])


class ParallelPlanes(Manifold):
    """
    Two parallel planes z = +-gap/2 in R^3 (F = z^2 - (gap/2)^2).

    Two components close together, with the same tangent space, that only the epsilon test of
    the neighbour check keeps apart.
    """

    def __init__(self, gap: float = 0.2, half_width: float = 1.0) -> None:
        self.half = 0.5 * float(gap)
        self.ambient_dim, self.dim = 3, 2
        self.periodic = np.zeros(3, bool)
        self.lower = np.array([-half_width, -half_width, -np.inf])
        self.upper = np.array([half_width, half_width, np.inf])

    def F(self, x):
        return np.array([x[2] ** 2 - self.half ** 2])

    def jacobian(self, x):
        return np.array([[0.0, 0.0, 2.0 * x[2]]])
