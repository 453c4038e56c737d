"""
Poses and the parameters lambda of a pose constraint (Eq. 14).

Conversions both ways, the constraint's relatives (sphere with sigma free, free-flying) and
representation singularities.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constraints import (finite_vector, FreeConstraint, ParametricConstraint, SliceConstraint,
                          SphereConstraint)
from .orientation import (
    check_unit_quaternion,
    matrix_to_tilt_torsion,
    quaternion_to_matrix,
    so3_distance,
    tilt_torsion_to_matrix,
)


class OffConstraintError(ValueError):
    """A pose that the pose constraint does not contain."""


def params_from_pose(constraint: ParametricConstraint, position: np.ndarray,
                     quaternion: np.ndarray) -> np.ndarray:
    """
    Return lambda of a pose given as position and quaternion (x, y, z, w).

    OffConstraintError if the pose is off the constraint.
    """
    position = finite_vector(position, 3, 'position')
    rot = quaternion_to_matrix(check_unit_quaternion(np.asarray(quaternion, float)))
    try:
        return constraint.params_from_pose(position, matrix_to_tilt_torsion(rot))
    except ValueError as exc:
        raise OffConstraintError(str(exc)) from None


def tilt_torsion_position(constraint: ParametricConstraint, tau: np.ndarray) -> np.ndarray:
    """
    Return the platform position the constraint gives an orientation.

    That is the slice's own, or the point of the sphere where the platform is tangent with
    that tilt and azimuth (Eq. 16).
    """
    tau = finite_vector(tau, 3, 'tilt-and-torsion angles')
    if isinstance(constraint, SliceConstraint):
        return constraint.position
    if isinstance(constraint, SphereConstraint):
        return constraint.pose(np.r_[tau[0] + np.pi, 0.5 * np.pi - tau[1], tau[2]][
            :len(constraint.param_names)])[0]
    raise ValueError("tilt-and-torsion angles alone do not fix the position here; use 'pose'")


def params_from_tilt_torsion(constraint: ParametricConstraint, tau: np.ndarray) -> np.ndarray:
    """Return lambda of an orientation alone, where the constraint fixes the position from it."""
    position = tilt_torsion_position(constraint, tau)
    try:
        return constraint.params_from_pose(position, np.asarray(tau, float))
    except ValueError as exc:
        raise OffConstraintError(str(exc)) from None


#: --constraint choices of the command line: what to plan on, given a config's constraint
CONSTRAINT_CHOICES = ('slice', 'sphere', 'sphere-free-torsion', 'free')


def constraint_variant(constraint: ParametricConstraint, kind: str) -> ParametricConstraint:
    """
    Return the config's constraint, or a relative: the sphere with sigma free, or no constraint.

    Table I plans q2 -> q3 on the sphere, with sigma free (3-D) and free-flying (6-D).
    """
    if kind not in CONSTRAINT_CHOICES:
        raise ValueError(f'unknown constraint {kind!r}; '
                         f"choose one of {', '.join(CONSTRAINT_CHOICES)}")
    if kind == 'free':
        return FreeConstraint()
    if kind == 'slice':
        if not isinstance(constraint, SliceConstraint):
            raise ValueError('the config defines no slice (constraint.type slice)')
        return constraint
    if not isinstance(constraint, SphereConstraint):
        raise ValueError('the config defines no sphere (constraint.type sphere)')
    return SphereConstraint(constraint.center, constraint.radius,
                            free_torsion=(kind == 'sphere-free-torsion'))


def convert_params(lam: np.ndarray, source: ParametricConstraint,
                   target: ParametricConstraint) -> np.ndarray:
    """
    Return lambda of ``source`` as parameters of ``target`` (same pose).

    OffConstraintError if the pose is off ``target``.
    """
    if type(source) is type(target) and len(source.param_names) == len(target.param_names):
        return np.asarray(lam, float)
    if isinstance(source, SphereConstraint) and isinstance(target, SphereConstraint):
        if target.free_torsion:
            return np.r_[np.asarray(lam, float)[:2], source.pose(lam)[1][2]]
    p, tau = source.pose(lam)
    try:
        return target.params_from_pose(p, tau)
    except ValueError as exc:
        raise OffConstraintError(str(exc)) from None


def align_representation(constraint: ParametricConstraint, lam: np.ndarray,
                         reference: np.ndarray) -> np.ndarray:
    """
    Return lambda with periodic parameters taken from ``reference`` where the pose allows.

    Each periodic parameter that does not change the pose is taken from ``reference``.  At a
    representation singularity (the pole alpha2 = pi/2 of the sphere, theta = 0 on a slice)
    a pose has a whole circle of parameters; the one nearest the other end of the query gives the
    shorter search.  The pose itself is unchanged (checked).
    """
    lam = np.asarray(lam, float).copy()
    p0, tau0 = constraint.pose(lam)
    r0 = tilt_torsion_to_matrix(tau0)
    for j in np.flatnonzero(np.asarray(constraint.param_periodic, bool)):
        trial = lam.copy()
        trial[j] = reference[j]
        p1, tau1 = constraint.pose(trial)
        if (np.linalg.norm(p1 - p0) < 1e-9
                and so3_distance(r0, tilt_torsion_to_matrix(tau1)) < 1e-9):
            lam = trial
    return lam


@dataclass(frozen=True)
class Pose:
    """A platform pose in the base frame: position [m] and quaternion (x, y, z, w)."""

    position: np.ndarray
    quaternion: np.ndarray


@dataclass(frozen=True)
class TiltTorsion:
    """An orientation as tilt-and-torsion angles [rad]; the constraint fixes the position."""

    angles: np.ndarray


@dataclass(frozen=True)
class ConstraintParams:
    """The pose constraint's own parameters lambda (Eq. 14)."""

    values: np.ndarray


#: a start or goal as a user, a message or a config gives it
Waypoint = Pose | TiltTorsion | ConstraintParams


def waypoint_params(constraint: ParametricConstraint, waypoint: Waypoint) -> np.ndarray:
    """
    Return lambda of a waypoint.

    OffConstraintError if the constraint does not hold it, ValueError if it is malformed
    (non-finite, non-unit quaternion, wrong number of parameters).
    """
    if isinstance(waypoint, Pose):
        return params_from_pose(constraint, waypoint.position, waypoint.quaternion)
    if isinstance(waypoint, TiltTorsion):
        return params_from_tilt_torsion(constraint, waypoint.angles)
    if isinstance(waypoint, ConstraintParams):
        return finite_vector(waypoint.values, constraint.dim,
                             f"parameters ({', '.join(constraint.param_names)})")
    raise TypeError(f'not a waypoint: {waypoint!r}')


def waypoint_pose(constraint: ParametricConstraint,
                  waypoint: Waypoint) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (position, rotation matrix) of a waypoint.

    A Pose, or angles at the position the constraint gives them, need not lie on the
    constraint.
    """
    if isinstance(waypoint, Pose):
        position = finite_vector(waypoint.position, 3, 'position')
        return position, quaternion_to_matrix(check_unit_quaternion(waypoint.quaternion))
    if isinstance(waypoint, TiltTorsion):
        return (tilt_torsion_position(constraint, waypoint.angles),
                tilt_torsion_to_matrix(waypoint.angles))
    p, tau = constraint.pose(waypoint_params(constraint, waypoint))
    return p, tilt_torsion_to_matrix(tau)
