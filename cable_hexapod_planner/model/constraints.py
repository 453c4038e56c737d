"""
Pose constraints stacked onto the navigation manifold (Sec. III-C, Eqs. 14-16).

A pose is (p, tau) with tau = (phi, theta, sigma) the tilt-and-torsion angles.  Parametric
constraints give [p; tau] = Omega(lambda) (Eq. 14); implicit ones C(p, tau) = 0 (Eq. 15).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Callable, Sequence

import numpy as np

from .orientation import (
    canonical_tilt_torsion,
    matrix_to_tilt_torsion,
    so3_distance,
    tilt_torsion_to_matrix,
    wrap_angle,
)

#: names of the six pose coordinates (p, tau)
POSE_NAMES: tuple[str, ...] = ('x', 'y', 'z', 'phi', 'theta', 'sigma')
#: pose coordinates identified modulo 2 pi on the manifold (phi, sigma)
POSE_PERIODIC = np.array([False, False, False, True, False, True])
#: pose coordinates that are angles (residuals on them are wrapped)
POSE_ANGULAR = np.array([False, False, False, True, True, True])
#: tolerance of params_from_pose (metres and radians)
ON_CONSTRAINT_TOL = 1e-6


def finite_vector(value: np.ndarray, size: int, name: str) -> np.ndarray:
    """Return value as a float array of ``size`` finite numbers; ValueError naming it if not."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise ValueError(f'{name} must have {size} components, got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} must be finite')
    return arr


class PoseConstraint(ABC):
    """A geometric restriction of the platform pose."""


class ParametricConstraint(PoseConstraint):
    """
    Eq. 14: [p; tau] = Omega(lambda), lambda in a box.

    Some of the components of lambda are angles mod 2 pi.
    """

    param_names: tuple[str, ...]
    param_periodic: np.ndarray
    param_lower: np.ndarray
    param_upper: np.ndarray

    @property
    def dim(self) -> int:
        """Return the number of parameters k."""
        return len(self.param_names)

    @abstractmethod
    def _pose(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Omega(lambda) for a validated lambda."""

    @abstractmethod
    def _pose_jacobian(self, lam: np.ndarray) -> np.ndarray:
        """dOmega/dlambda for a validated lambda."""

    @abstractmethod
    def _candidate_params(self, p: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Parameters whose pose should equal (p, tau); verified by params_from_pose."""

    def _checked(self, lam: np.ndarray) -> np.ndarray:
        lam = np.asarray(lam, dtype=float)
        if lam.shape[-1:] != (self.dim,):
            raise ValueError(f'constraint parameters must have {self.dim} components, '
                             f'got shape {lam.shape}')
        if not np.all(np.isfinite(lam)):
            raise ValueError('constraint parameters must be finite')
        return lam

    def pose(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(p, tau) = Omega(lambda), vectorised over leading dimensions of lam (..., k)."""
        return self._pose(self._checked(lam))

    def pose_vector(self, lam: np.ndarray) -> np.ndarray:
        """Omega(lambda) as one vector [p; tau] (..., 6)."""
        return np.concatenate(self.pose(lam), axis=-1)

    def pose_jacobian(self, lam: np.ndarray) -> np.ndarray:
        """Analytic dOmega/dlambda, shape (..., 6, k)."""
        return self._pose_jacobian(self._checked(lam))

    def params_from_pose(self, p: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """
        Return lambda with Omega(lambda) the pose (p, tau).

        ValueError if the pose is off the constraint.
        """
        p = finite_vector(p, 3, 'position')
        tau = finite_vector(tau, 3, 'tilt-and-torsion angles')
        lam = self._candidate_params(p, tau)
        p_c, tau_c = self._pose(lam)
        dp = float(np.linalg.norm(p_c - p))
        dr = float(so3_distance(tilt_torsion_to_matrix(tau_c), tilt_torsion_to_matrix(tau)))
        if dp > ON_CONSTRAINT_TOL or dr > ON_CONSTRAINT_TOL:
            raise ValueError(f'pose is off the {type(self).__name__}: position error {dp:.3g} m, '
                             f'orientation error {dr:.3g} rad')
        return lam


class SliceConstraint(ParametricConstraint):
    """Constant position and torsion (Sec. V-A): lambda = (phi, theta), theta in [0, pi]."""

    param_names = ('phi', 'theta')
    param_periodic = np.array([True, False])
    param_lower = np.array([-np.inf, 0.0])
    param_upper = np.array([np.inf, np.pi])

    def __init__(self, position: np.ndarray, torsion: float) -> None:
        self.position = finite_vector(position, 3, 'slice position')
        self.torsion = float(finite_vector([torsion], 1, 'slice torsion')[0])

    def _pose(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = np.broadcast_to(self.position, lam.shape[:-1] + (3,)).copy()
        return p, np.stack([lam[..., 0], lam[..., 1], np.full(lam.shape[:-1], self.torsion)], -1)

    def _pose_jacobian(self, lam: np.ndarray) -> np.ndarray:
        jac = np.zeros(lam.shape[:-1] + (6, 2))
        jac[..., 3, 0] = jac[..., 4, 1] = 1.0
        return jac

    def _candidate_params(self, p: np.ndarray, tau: np.ndarray) -> np.ndarray:
        phi, theta, sigma = canonical_tilt_torsion(tau)
        if abs(wrap_angle(sigma - self.torsion)) > ON_CONSTRAINT_TOL:
            # another representation of the same rotation: on theta = pi only 2 phi - sigma counts
            phi, theta, sigma = matrix_to_tilt_torsion(tilt_torsion_to_matrix(tau))
            phi = wrap_angle(phi + 0.5 * (self.torsion - sigma))
        return np.array([phi, theta])


class SphereConstraint(ParametricConstraint):
    """
    Eq. 16: p on a sphere, platform tangent to it.

    lambda = (alpha1, alpha2) or (alpha1, alpha2, sigma).

    p = r_c + r_s [cos a2 cos a1, cos a2 sin a1, -sin a2], phi = a1 - pi, theta = pi/2 - a2,
    sigma = 0 (or free).
    """

    def __init__(self, center: np.ndarray, radius: float, free_torsion: bool = False) -> None:
        self.center = finite_vector(center, 3, 'sphere center')
        self.radius = float(finite_vector([radius], 1, 'sphere radius')[0])
        if self.radius <= 0.0:
            raise ValueError('sphere radius must be > 0')
        self.free_torsion = bool(free_torsion)
        extra = 1 if self.free_torsion else 0
        self.param_names = ('alpha1', 'alpha2', 'sigma')[: 2 + extra]
        self.param_periodic = np.array([True, False, True][: 2 + extra])
        self.param_lower = np.array([-np.inf, -0.5 * np.pi, -np.inf][: 2 + extra])
        self.param_upper = np.array([np.inf, 0.5 * np.pi, np.inf][: 2 + extra])

    def _pose(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a1, a2 = lam[..., 0], lam[..., 1]
        n = np.stack([np.cos(a2) * np.cos(a1), np.cos(a2) * np.sin(a1), -np.sin(a2)], -1)
        sigma = lam[..., 2] if self.free_torsion else np.zeros_like(a1)
        return self.center + self.radius * n, np.stack([a1 - np.pi, 0.5 * np.pi - a2, sigma], -1)

    def _pose_jacobian(self, lam: np.ndarray) -> np.ndarray:
        c1, s1 = np.cos(lam[..., 0]), np.sin(lam[..., 0])
        c2, s2 = np.cos(lam[..., 1]), np.sin(lam[..., 1])
        jac = np.zeros(lam.shape[:-1] + (6, self.dim))
        jac[..., 0, 0] = -self.radius * c2 * s1
        jac[..., 1, 0] = self.radius * c2 * c1
        jac[..., 0, 1] = -self.radius * s2 * c1
        jac[..., 1, 1] = -self.radius * s2 * s1
        jac[..., 2, 1] = -self.radius * c2
        jac[..., 3, 0] = 1.0
        jac[..., 4, 1] = -1.0
        if self.free_torsion:
            jac[..., 5, 2] = 1.0
        return jac

    def _candidate_params(self, p: np.ndarray, tau: np.ndarray) -> np.ndarray:
        n = p - self.center
        horizontal = np.hypot(n[0], n[1])
        a2 = np.arctan2(-n[2], horizontal)
        phi_tau = canonical_tilt_torsion(tau)[0]
        # at the poles of the sphere alpha1 is fixed by the azimuth only
        a1 = (np.arctan2(n[1], n[0]) if horizontal > ON_CONSTRAINT_TOL * 1e-3
              else wrap_angle(phi_tau + np.pi))
        if not self.free_torsion:
            return np.array([a1, a2])
        phi, theta = a1 - np.pi, 0.5 * np.pi - a2
        # R = Rz(phi) Ry(theta) Rz(sigma - phi): recover the last factor
        rest = ((tilt_torsion_to_matrix(np.array([phi, theta, phi]))).T
                @ tilt_torsion_to_matrix(tau))
        return np.array([a1, a2, wrap_angle(phi + np.arctan2(rest[1, 0], rest[0, 0]))])


class FreeConstraint(ParametricConstraint):
    """Free-flying platform: lambda = (p, tau) itself (6-D)."""

    param_names = POSE_NAMES
    param_periodic = POSE_PERIODIC
    param_lower = np.full(6, -np.inf)
    param_upper = np.full(6, np.inf)

    def _pose(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return lam[..., :3].copy(), lam[..., 3:].copy()

    def _pose_jacobian(self, lam: np.ndarray) -> np.ndarray:
        return np.broadcast_to(np.eye(6), lam.shape[:-1] + (6, 6)).copy()

    def _candidate_params(self, p: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return np.concatenate([p, tau])


class ImplicitConstraint(PoseConstraint):
    """Eq. 15: C(p, tau) = 0 with a full-rank Jacobian C_{p,tau} (size equations)."""

    def __init__(
        self,
        C: Callable[[np.ndarray, np.ndarray], np.ndarray],
        C_jacobian: Callable[[np.ndarray, np.ndarray], np.ndarray],
        size: int,
    ) -> None:
        self._c = C
        self._c_jacobian = C_jacobian
        self.size = int(size)

    def residual(self, p: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """C(p, tau), shape (size,)."""
        return np.asarray(self._c(p, tau), dtype=float).reshape(self.size)

    def jacobian(self, p: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """dC/d(p, tau), shape (size, 6)."""
        return np.asarray(self._c_jacobian(p, tau), dtype=float).reshape(self.size, 6)


class FixedCoordinates(ImplicitConstraint):
    """
    Some pose coordinates held constant.

    E.g. a slice (x, y, z, sigma) = const written implicitly.
    """

    def __init__(self, indices: Sequence[int | str], values: Sequence[float]) -> None:
        idx = np.array([POSE_NAMES.index(i) if isinstance(i, str) else int(i) for i in indices],
                       dtype=int)
        if len(set(idx.tolist())) != idx.size or np.any((idx < 0) | (idx > 5)):
            raise ValueError('fixed coordinates must be distinct pose indices 0..5 '
                             f'or names {POSE_NAMES}')
        self.indices = idx
        self.values = finite_vector(values, idx.size, 'fixed coordinate values')
        selector = np.eye(6)[idx]
        angular = POSE_ANGULAR[idx]

        def residual(p: np.ndarray, tau: np.ndarray) -> np.ndarray:
            r = np.concatenate([p, tau])[idx] - self.values
            return np.where(angular, wrap_angle(r), r)

        super().__init__(residual, lambda p, tau: selector, idx.size)
