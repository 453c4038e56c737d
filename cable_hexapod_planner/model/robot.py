"""
Cable-driven hexapod model (Sec. II): anchors, limits and the wrench ellipsoid K (SI units).

Frames: F1 = base (origin O), F2 = platform (origin P, pose p, R), F3 = parallel to F1 at the
load point p_m fixed in F2.  Wrenches are [force; moment]; in F1 moments are about O.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .. import settings

N_CABLES = 6
#: the four per-cable limits (Eqs. 3, 8, 9), as fields of HexapodRobot and as limits.* parameters
LIMIT_NAMES = ('length_min', 'length_max', 'tension_min', 'tension_max')


class ModelError(ValueError):
    """An invalid robot model, configuration or pose (the message names the offending field)."""


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix(es) [v]x with [v]x w = v x w, shape (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return a x b over the last axis, broadcast (cheaper than np.cross on small arrays)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _array(value: object, name: str, shape: tuple[int, ...],
           broadcast: bool = False) -> np.ndarray:
    """Return a validated finite float array of the given shape (scalars broadcast if allowed)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ModelError(f'{name} must be numeric') from exc
    if broadcast and arr.ndim == 0:
        arr = np.full(shape, float(arr))
    if arr.shape != shape:
        raise ModelError(f'{name} must have shape {shape}, got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ModelError(f'{name} must be finite')
    arr = arr.copy()
    arr.setflags(write=False)
    return arr


def _transport(r: np.ndarray) -> np.ndarray:
    """T(r) = [[I, 0], [skew(r), I]]: a wrench at point r (moment about r) to moments about O."""
    t = np.broadcast_to(np.eye(6), r.shape[:-1] + (6, 6)).copy()
    t[..., 3:, :3] = skew(r)
    return t


@dataclass(frozen=True)
class WrenchEllipsoid:
    """K = {w : (w - w0)^T E (w - w0) <= 1} expressed in F3 (Sec. II)."""

    center: np.ndarray
    matrix: np.ndarray
    load_point: np.ndarray
    #: L3 with L3 L3^T = E^-1 (inverse transpose of the Cholesky factor of E)
    factor: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        center = _array(self.center, 'center', (6,))
        matrix = _array(self.matrix, 'matrix', (6, 6))
        load_point = _array(self.load_point, 'load_point', (3,))
        if not np.allclose(matrix, matrix.T, rtol=1e-12, atol=0.0):
            raise ModelError('matrix is not symmetric')
        try:
            chol = np.linalg.cholesky(matrix)
        except np.linalg.LinAlgError as exc:
            raise ModelError('matrix is not positive definite') from exc
        factor = scipy.linalg.solve_triangular(chol, np.eye(6), lower=True).T
        factor.setflags(write=False)
        object.__setattr__(self, 'center', center)
        object.__setattr__(self, 'matrix', matrix)
        object.__setattr__(self, 'load_point', load_point)
        object.__setattr__(self, 'factor', factor)

    def load_position(self, p: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """Return r = p + R p_m, the load point in F1, shape (..., 3)."""
        return np.asarray(p, float) + np.asarray(rot, float) @ self.load_point

    def in_base_frame(self, p: np.ndarray, rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        (w0_O, L_O): centre T w0 and factor T L3 of K in F1, with L_O L_O^T = E_O^-1.

        T = [[I, 0], [skew(r), I]] adds r x force to the moments, r = p + R p_m.
        """
        r_x = skew(self.load_position(p, rot))
        w0 = np.empty(r_x.shape[:-2] + (6,))
        w0[..., :3] = self.center[:3]
        w0[..., 3:] = self.center[3:] + r_x @ self.center[:3]
        factor = np.empty(r_x.shape[:-2] + (6, 6))
        factor[..., :3, :] = self.factor[:3]
        factor[..., 3:, :] = self.factor[3:] + r_x @ self.factor[:3]
        return w0, factor

    def matrix_in_base_frame(self, p: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """E_O = T^-T E T^-1, the ellipsoid matrix in F1 (moments about O)."""
        t_inv = _transport(-self.load_position(p, rot))
        return np.swapaxes(t_inv, -1, -2) @ self.matrix @ t_inv


def _check_spread(anchors: np.ndarray, name: str) -> None:
    """
    Refuse anchors on one point or one line: J is then singular at every pose.

    Cables through one point balance no moment about it; cables all meeting one line are six
    lines of a singular linear complex, linearly dependent whatever the pose.
    """
    spread = np.linalg.svd(anchors - anchors.mean(axis=0), compute_uv=False)
    scale = max(float(np.abs(anchors).max()), 1e-300)
    if spread[0] <= 1e-9 * scale:
        raise ModelError(f'{name} are all one point: the force Jacobian J is singular at '
                         f'every pose')
    if spread[1] <= 1e-9 * spread[0]:
        raise ModelError(f'{name} are on one line: the force Jacobian J is singular at every '
                         f'pose')


@dataclass(frozen=True)
class HexapodRobot:
    """A general cable hexapod: anchors a_i (F1), b_i (F2), per-cable length and tension limits."""

    base_anchors: np.ndarray
    platform_anchors: np.ndarray
    length_min: np.ndarray
    length_max: np.ndarray
    tension_min: np.ndarray
    tension_max: np.ndarray
    ellipsoid: WrenchEllipsoid
    name: str = 'hexapod'

    def __post_init__(self) -> None:
        anchors = {n: _array(getattr(self, n), n, (N_CABLES, 3))
                   for n in ('base_anchors', 'platform_anchors')}
        limits = {n: _array(getattr(self, n), n, (N_CABLES,), broadcast=True) for n in LIMIT_NAMES}
        for n, values in limits.items():
            try:
                settings.check(f'limits.{n}', values.tolist())
            except settings.SettingError as exc:
                raise ModelError(str(exc)) from None
        for lo, hi in (('length_min', 'length_max'), ('tension_min', 'tension_max')):
            for i in range(N_CABLES):
                if not limits[lo][i] < limits[hi][i]:
                    raise ModelError(f'limits.{lo} must be < limits.{hi} for cable {i + 1}, got '
                                     f'{limits[lo][i]:g} >= {limits[hi][i]:g}')
        if not isinstance(self.ellipsoid, WrenchEllipsoid):
            raise ModelError('ellipsoid must be a WrenchEllipsoid')
        for n, v in {**anchors, **limits}.items():
            object.__setattr__(self, n, v)
        object.__setattr__(self, 'name', str(self.name))
        if not self.platform_radius > 0.0:
            raise ModelError('platform_anchors are all at the platform origin: the platform '
                             'radius is 0')
        _check_spread(self.base_anchors, 'base_anchors')
        _check_spread(self.platform_anchors, 'platform_anchors')
        for i in range(N_CABLES):
            for j in range(i):
                if np.array_equal(self.base_anchors[i], self.base_anchors[j]) and \
                        np.array_equal(self.platform_anchors[i], self.platform_anchors[j]):
                    raise ModelError(f'cables {j + 1} and {i + 1} have the same anchors at both '
                                     f'ends: the force Jacobian J is singular at every pose')

    @property
    def reach(self) -> tuple[np.ndarray, float]:
        """
        Return the ball (centre, radius [m]) holding every reachable platform origin P.

        Centred on the base anchors' centroid; no cable is longer than length_max, so P is never
        farther than the farthest base anchor plus the longest cable plus the platform radius.
        """
        center = self.base_anchors.mean(axis=0)
        radius = (float(np.max(np.linalg.norm(self.base_anchors - center, axis=1)))
                  + float(np.max(self.length_max)) + self.platform_radius)
        return center, radius

    @property
    def platform_radius(self) -> float:
        """
        Return rho, the largest distance of a platform anchor from P [m].

        A rotation of 1 rad moves the anchors by about rho: the length that weighs like one
        radian.
        """
        return float(np.max(np.linalg.norm(self.platform_anchors, axis=1)))
