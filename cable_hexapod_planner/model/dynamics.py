"""
Rigid-body model of the platform and the dynamic cable tensions (Secs. II-III in motion, SI).

Sign convention.  u_i = d_i / |d_i| points from the base anchor A_i to the platform anchor B_i
(Eq. 1), so cable i pulls the platform with -f_i u_i and the cables apply the wrench -J f
(moments about O).  Statics, J f = w (Eq. 4), balances the external wrench w, whose centre w0
holds the weight.  In motion Newton and Euler give -J f + w0 = dh/dt, the rate of the
platform's momentum wrench about O, so

    J f = w0 + w_in,    w_in = -dh/dt = [-m a_c; -(r_c x m a_c + I alpha + omega x I omega)],

the d'Alembert (inertial) wrench: a_c is the acceleration of the centre of mass r_c = p + R c,
I = R I_c R^T the inertia about it, omega and alpha the angular velocity and acceleration (F1).
Gravity is already in w0, so w_in is the only dynamic term.  The perturbations of K do not
depend on the motion, so v_ii (Eqs. 5-7) is the quasi-static one and the dynamic margins are
those of Eqs. 8-9 with f0 replaced by f = J^-1 (w0 + w_in).

Along a path s -> (p(s), R(s)) with omega = w(s) s', the inertial wrench is linear in
(s'', s'^2): w_in = A(s) s'' + B(s) s'^2, with A = w_in(omega = 0, p'' = p', alpha = w) and
B = w_in(omega = w, p'' = p'', alpha = w') (compiled along a path in :mod:`.dynamics_kernels`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .feasibility import evaluate
from .linalg import solve_many
from .robot import cross, HexapodRobot, ModelError, WrenchEllipsoid
from .. import settings

#: standard gravity [m/s^2], for :func:`weight_mismatch` only (the model's gravity is in w0)
STANDARD_GRAVITY = 9.80665
#: relative tolerance of the symmetry of the inertia matrix
_SYMMETRY_RTOL = 1e-9
#: the parameters of the platform's dynamics, in the order of PlatformDynamics' fields
PARAMETERS = ('dynamics.mass', 'dynamics.center_of_mass', 'dynamics.inertia')


def _row_checked(value: Any, name: str) -> np.ndarray:
    """Return a dynamics value as a flat float array, checked against its settings row."""
    if isinstance(value, np.ndarray):
        value = value.ravel().tolist()
    elif isinstance(value, (list, tuple)):     # a 3 x 3 inertia may come nested
        value = np.asarray(value, dtype=object).ravel().tolist()
    try:
        settings.check(name, value)
    except settings.SettingError as exc:
        raise ModelError(str(exc)) from None
    return np.atleast_1d(np.asarray(value, dtype=float))


@dataclass(frozen=True)
class PlatformDynamics:
    """
    The moving body: mass m [kg], centre of mass c [m, F2], inertia I_c [kg m^2, F2, about c].

    Sizes, finiteness and m > 0 are the rows dynamics.*; here the inertia must also be
    symmetric, positive definite and a rigid body's (principal moments obeying the triangle
    inequality).
    """

    mass: float
    center_of_mass: np.ndarray
    inertia: np.ndarray

    def __post_init__(self) -> None:
        values = [_row_checked(getattr(self, n.split('.')[1]), n) for n in PARAMETERS]
        mass, com, inertia = float(values[0][0]), values[1], values[2].reshape(3, 3)
        scale = float(np.abs(inertia).max())
        if not np.allclose(inertia, inertia.T, rtol=0.0, atol=_SYMMETRY_RTOL * scale):
            raise ModelError('dynamics.inertia must be symmetric')
        moments = np.linalg.eigvalsh(inertia)
        if not moments[0] > 0.0:
            raise ModelError('dynamics.inertia must be positive definite (smallest principal '
                             f'moment {moments[0]:.3g} kg m^2)')
        if moments[0] + moments[1] < moments[2] * (1.0 - 1e-9):
            raise ModelError("dynamics.inertia is not a rigid body's: principal moments "
                             f'{moments[0]:.3g} + {moments[1]:.3g} < {moments[2]:.3g} kg m^2')
        for arr in (com, inertia):
            arr.setflags(write=False)
        object.__setattr__(self, 'mass', mass)
        object.__setattr__(self, 'center_of_mass', com)
        object.__setattr__(self, 'inertia', inertia)

    @classmethod
    def from_parameters(cls, params: Mapping[str, Any]) -> 'PlatformDynamics':
        """Build from the flat parameters dynamics.*; ModelError names a missing or bad one."""
        missing = [n for n in PARAMETERS if n not in params]
        if missing:
            raise ModelError(f'missing parameter {missing[0]}')
        return cls(*(params[n] for n in PARAMETERS))

    def com_offset(self, rot: np.ndarray) -> np.ndarray:
        """Return R c, the centre of mass relative to P in F1 (..., 3)."""
        return np.asarray(rot, float) @ self.center_of_mass

    def inertia_in_base(self, rot: np.ndarray) -> np.ndarray:
        """Return R I_c R^T (..., 3, 3)."""
        rot = np.asarray(rot, float)
        return rot @ self.inertia @ np.swapaxes(rot, -1, -2)


def weight_mismatch(body: PlatformDynamics, ellipsoid: WrenchEllipsoid,
                    gravity: float = STANDARD_GRAVITY, rtol: float = 0.02) -> str:
    """
    Return a one-line warning when the body and K's centre disagree ('' when they agree).

    m g differing from the force of w0 by more than ``rtol``, or the centre of mass from K's
    load point: w0 may hold more than the weight, so this is not an error.
    """
    weight = body.mass * gravity
    force = float(np.linalg.norm(ellipsoid.center[:3]))
    if abs(weight - force) > rtol * max(weight, force):
        return (f'dynamics.mass weighs {weight:.4g} N but wrench.center has a force of '
                f'{force:.4g} N')
    if np.linalg.norm(body.center_of_mass - ellipsoid.load_point) > 1e-6:
        return 'dynamics.center_of_mass differs from wrench.load_point'
    return ''


def inertial_wrench(body: PlatformDynamics, p: np.ndarray, rot: np.ndarray, omega: np.ndarray,
                    acceleration: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """
    Return the d'Alembert wrench w_in (..., 6) in F1, moments about O (module docstring).

    ``acceleration`` is p'' of the platform origin P, ``omega`` and ``alpha`` the angular
    velocity and acceleration, all in F1.  The wrench is formed at the centre of mass (force
    -m a_c, moment -(I alpha + omega x I omega)) and carried to O with T(r_c), as
    WrenchEllipsoid.in_base_frame carries w0 from the load point.
    """
    p = np.asarray(p, float)
    omega = np.asarray(omega, float)
    alpha = np.asarray(alpha, float)
    rc = body.com_offset(rot)
    a_c = np.asarray(acceleration, float) + cross(alpha, rc) + cross(omega, cross(omega, rc))
    inertia = body.inertia_in_base(rot)
    moment_c = ((inertia @ alpha[..., None])[..., 0]
                + cross(omega, (inertia @ omega[..., None])[..., 0]))
    force = -body.mass * a_c
    out = np.empty(np.broadcast_shapes(force.shape, moment_c.shape)[:-1] + (6,))
    out[..., :3] = force
    out[..., 3:] = -moment_c + cross(p + rc, force)
    return out


@dataclass(frozen=True)
class DynamicFeasibility:
    """
    Eqs. 1-9 in motion; the leading shape (...) is that of the poses.

    tensions f = J^-1 (w0 + w_in), f0 = J^-1 w0, v the ellipsoid's v_ii, margins (..., 24) in
    the order of feasibility.MARGIN_NAMES with f in place of f0 (-inf where J is singular).
    """

    lengths: np.ndarray
    J: np.ndarray
    det_J: np.ndarray
    nonsingular: np.ndarray
    wrench: np.ndarray
    f0: np.ndarray
    tensions: np.ndarray
    v: np.ndarray
    margins: np.ndarray

    @property
    def tension_min(self) -> np.ndarray:
        """Return f - v: the smallest tension over K in motion [N]."""
        return self.tensions - self.v

    @property
    def tension_max(self) -> np.ndarray:
        """Return f + v: the largest tension over K in motion [N]."""
        return self.tensions + self.v


def dynamic_margins(robot: HexapodRobot, tensions: np.ndarray, v: np.ndarray,
                    lengths: np.ndarray) -> np.ndarray:
    """Return the 24 margins of Eqs. 3, 8, 9 with the tensions f (..., 6) in place of f0."""
    return np.concatenate([tensions - v - robot.tension_min, robot.tension_max - tensions - v,
                           lengths - robot.length_min, robot.length_max - lengths], axis=-1)


def evaluate_dynamic(robot: HexapodRobot, body: PlatformDynamics, p: np.ndarray,
                     rot: np.ndarray, omega: np.ndarray, acceleration: np.ndarray,
                     alpha: np.ndarray) -> DynamicFeasibility:
    """Return the dynamic tensions and the 24 margins of poses in motion (never raises)."""
    p = np.asarray(p, float)
    rot = np.asarray(rot, float)
    ev = evaluate(robot, p, rot)
    w_in = inertial_wrench(body, p, rot, omega, acceleration, alpha)
    w_in = np.broadcast_to(w_in, ev.f0.shape).copy()
    ok = ev.nonsingular
    df = solve_many(ev.J, w_in[..., None])[0][..., 0]
    tensions = np.where(ok[..., None], ev.f0 + df, np.nan)
    margins = dynamic_margins(robot, tensions, ev.v, ev.lengths)
    margins[..., :12] = np.where(ok[..., None], margins[..., :12], -np.inf)
    return DynamicFeasibility(ev.lengths, ev.J, ev.det_J, ok, w_in, ev.f0, tensions, ev.v,
                              margins)
