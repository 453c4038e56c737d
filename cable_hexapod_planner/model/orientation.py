"""
Orientation parameterisations: tilt-and-torsion angles (Sec. V), unit quaternions, SO(3) metric.

Tilt-and-torsion: R = Rz(phi) Ry(theta) Rz(sigma - phi), with phi the azimuth, theta the tilt and
sigma the torsion.  {phi, theta, sigma} and {phi + pi, -theta, sigma} are the same rotation
(the double cover of Sec. V-A); on theta = 0 only sigma matters (R = Rz(sigma)) and on
theta = pi only 2 phi - sigma.  Quaternions are stored (x, y, z, w).  All functions are
vectorised over leading dimensions.
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi
#: sin(theta) below which theta counts as 0 or pi in matrix_to_tilt_torsion
_POLE_TOL = 1e-12


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Angle(s) wrapped into [-pi, pi)."""
    return (np.asarray(a, dtype=float) + np.pi) % TWO_PI - np.pi


_SKEW_Z = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


def _trig(tau: np.ndarray) -> tuple[np.ndarray, ...]:
    """cos, sin of phi, theta and psi = sigma - phi."""
    tau = np.asarray(tau, dtype=float)
    if tau.shape[-1:] != (3,):
        raise ValueError(f'tilt-and-torsion angles must have shape (..., 3), got {tau.shape}')
    psi = tau[..., 2] - tau[..., 0]
    return (np.cos(tau[..., 0]), np.sin(tau[..., 0]), np.cos(tau[..., 1]), np.sin(tau[..., 1]),
            np.cos(psi), np.sin(psi))


def _matrix(entries: list[np.ndarray]) -> np.ndarray:
    out = np.empty(np.shape(entries[0]) + (3, 3))
    for k, e in enumerate(entries):
        out[..., k // 3, k % 3] = e
    return out


def tilt_torsion_to_matrix(tau: np.ndarray) -> np.ndarray:
    """
    R(tau) = Rz(phi) Ry(theta) Rz(sigma - phi) for tau = (phi, theta, sigma).

    Shape (..., 3, 3).
    """
    cf, sf, ct, st, cp, sp = _trig(tau)
    return _matrix([cf * ct * cp - sf * sp, -cf * ct * sp - sf * cp, cf * st,
                    sf * ct * cp + cf * sp, cf * cp - sf * ct * sp, sf * st,
                    -st * cp, st * sp, ct])


def tilt_torsion_derivatives(tau: np.ndarray, rot: np.ndarray | None = None) -> np.ndarray:
    """
    Analytic dR/dphi, dR/dtheta, dR/dsigma stacked on axis -3: shape (..., 3, 3, 3).

    dR/dphi = [e_z]x R - R [e_z]x, dR/dsigma = R [e_z]x,
    dR/dtheta = Rz(phi) Ry'(theta) Rz(sigma - phi).
    ``rot``, if given, is R(tau), already computed by the caller.
    """
    cf, sf, ct, st, cp, sp = _trig(tau)
    if rot is None:
        rot = tilt_torsion_to_matrix(tau)
    out = np.empty(rot.shape[:-2] + (3, 3, 3))
    out[..., 2, :, :] = rot @ _SKEW_Z
    out[..., 0, :, :] = _SKEW_Z @ rot - out[..., 2, :, :]
    out[..., 1, :, :] = _matrix([-cf * st * cp, cf * st * sp, cf * ct,
                                 -sf * st * cp, sf * st * sp, sf * ct,
                                 -ct * cp, ct * sp, -st])
    return out


def matrix_to_tilt_torsion(rot: np.ndarray) -> np.ndarray:
    """
    Tilt-and-torsion angles of R with theta in [0, pi] and phi, sigma in [-pi, pi).

    At the poles the azimuth is arbitrary: phi = 0 is returned on theta = 0 (R = Rz(sigma)) and
    on theta = pi (R = Rz(2 phi - sigma) Ry(pi)).
    """
    rot = np.asarray(rot, dtype=float)
    sin_t = np.hypot(rot[..., 0, 2], rot[..., 1, 2])
    theta = np.arctan2(sin_t, rot[..., 2, 2])
    phi = np.arctan2(rot[..., 1, 2], rot[..., 0, 2])
    psi = np.arctan2(rot[..., 2, 1], -rot[..., 2, 0])  # sigma - phi
    sigma = phi + psi
    pole = sin_t < _POLE_TOL
    north = pole & (rot[..., 2, 2] > 0.0)
    south = pole & ~north
    phi = np.where(pole, 0.0, phi)
    sigma = np.where(north, np.arctan2(rot[..., 1, 0], rot[..., 0, 0]), sigma)
    sigma = np.where(south, -np.arctan2(-rot[..., 1, 0], rot[..., 1, 1]), sigma)
    return np.stack([wrap_angle(phi), theta, wrap_angle(sigma)], axis=-1)


def check_unit_quaternion(q: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """
    Return q as a float array (..., 4).

    Raises ValueError if q is non-finite or |q| differs from 1 by > tol.
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise ValueError(f'quaternion must have 4 components (x, y, z, w), got shape {q.shape}')
    if not np.all(np.isfinite(q)):
        raise ValueError('quaternion has non-finite components')
    if np.any(np.abs(q) > 1.0 + tol):   # before the norm, which could overflow
        raise ValueError(f'quaternion is not unit: a component exceeds 1 + {tol:g}')
    norm = np.linalg.norm(q, axis=-1)
    worst = float(np.max(np.abs(norm - 1.0)))
    if worst > tol:
        raise ValueError(f'quaternion is not unit: | |q| - 1 | = {worst:.3g} > {tol:g}')
    return q


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (..., 3, 3) of the quaternion(s) q = (x, y, z, w) (normalised first)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]
    return np.stack([np.stack(r, -1) for r in rows], -2)


def matrix_to_quaternion(rot: np.ndarray) -> np.ndarray:
    """Return the unit quaternion(s) (x, y, z, w), w >= 0, of R (Shepperd's method, vectorised)."""
    rot = np.asarray(rot, dtype=float)
    m00, m11, m22 = rot[..., 0, 0], rot[..., 1, 1], rot[..., 2, 2]
    trace = m00 + m11 + m22
    # four candidate (unnormalised) quaternions, each accurate where its pivot is largest
    cands = np.stack(
        [
            np.stack([rot[..., 2, 1] - rot[..., 1, 2], rot[..., 0, 2] - rot[..., 2, 0],
                      rot[..., 1, 0] - rot[..., 0, 1], 1 + trace], -1),
            np.stack([1 + m00 - m11 - m22, rot[..., 0, 1] + rot[..., 1, 0],
                      rot[..., 0, 2] + rot[..., 2, 0], rot[..., 2, 1] - rot[..., 1, 2]], -1),
            np.stack([rot[..., 0, 1] + rot[..., 1, 0], 1 - m00 + m11 - m22,
                      rot[..., 1, 2] + rot[..., 2, 1], rot[..., 0, 2] - rot[..., 2, 0]], -1),
            np.stack([rot[..., 0, 2] + rot[..., 2, 0], rot[..., 1, 2] + rot[..., 2, 1],
                      1 - m00 - m11 + m22, rot[..., 1, 0] - rot[..., 0, 1]], -1),
        ],
        axis=-2,
    )
    pivot = np.argmax(np.stack([trace, m00, m11, m22], -1), axis=-1)
    q = np.take_along_axis(cands, pivot[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0.0, -q, q)


def frame_along(u: np.ndarray) -> np.ndarray:
    """Return a rotation whose z column is the unit vector u (3,)."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, u)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])


def geodesic_midpoint(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Return the rotation(s) halfway between R1 and R2 along the geodesic (slerp at 1/2)."""
    q1, q2 = matrix_to_quaternion(r1), matrix_to_quaternion(r2)
    q2 = np.where(np.sum(q1 * q2, axis=-1, keepdims=True) < 0.0, -q2, q2)
    return quaternion_to_matrix(q1 + q2)


def so3_distance(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Geodesic distance ||log(R1^T R2)|| in [0, pi] (the rotation angle), robust near 0 and pi."""
    rel = np.swapaxes(np.asarray(r1, float), -1, -2) @ np.asarray(r2, float)
    axis = np.stack([rel[..., 2, 1] - rel[..., 1, 2], rel[..., 0, 2] - rel[..., 2, 0],
                     rel[..., 1, 0] - rel[..., 0, 1]], -1)
    cos_a = 0.5 * (np.trace(rel, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(0.5 * np.linalg.norm(axis, axis=-1), cos_a)


def canonical_tilt_torsion(tau: np.ndarray) -> np.ndarray:
    """
    Return the same rotation with theta in [0, pi], phi and sigma in [-pi, pi).

    The double cover: {phi + pi, -theta, sigma} is the same rotation as {phi, theta, sigma}.
    """
    tau = np.asarray(tau, dtype=float)
    phi, theta, sigma = tau[..., 0], wrap_angle(tau[..., 1]), tau[..., 2]
    flip = theta < 0.0
    return np.stack([wrap_angle(np.where(flip, phi + np.pi, phi)), np.abs(theta),
                     wrap_angle(sigma)], -1)
