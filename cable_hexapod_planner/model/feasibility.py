"""
Wrench feasibility of hexapod poses (Sec. III-A, Eqs. 1-9), vectorised over poses.

For a pose (p, R): cable vectors d_i = p + R b_i - a_i (Eq. 1), lengths d_i (Eq. 2), the force
Jacobian J with columns [u_i; a_i x u_i], the tensions f0 = J^-1 w0 balancing the ellipsoid
centre (Eq. 4) and the extreme vectors v_i of the tension ellipsoid (Eqs. 5-7).  With
M = J^-1 L_O (L_O L_O^T = E_O^-1) the tension ellipsoid is {f0 + M y : |y| <= 1}, so
B^-1 = M M^T, v_ii = |M_i| and v_i = B^-1 e_i / v_ii; B = J^T E_O J is never formed.

The 24 margins (Eqs. 3, 8, 9), positive when satisfied, are ordered as in MARGIN_NAMES:
tension_low = f0 - v - f_min, tension_high = f_max - f0 - v, length_low = d - d_min,
length_high = d_max - d (six cables each).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .linalg import solve_many
from .orientation import quaternion_to_matrix, tilt_torsion_derivatives, tilt_torsion_to_matrix
from .robot import cross, HexapodRobot, ModelError, N_CABLES, skew

MARGIN_GROUPS: tuple[str, ...] = ('tension_low', 'tension_high', 'length_low', 'length_high')
MARGIN_NAMES: tuple[str, ...] = tuple(f'{g}[{i + 1}]' for g in MARGIN_GROUPS
                                      for i in range(N_CABLES))
N_MARGINS = len(MARGIN_NAMES)
_TENSION = slice(0, 2 * N_CABLES)
#: |det J| / prod |J columns| (in [0, 1] by Hadamard's inequality) below which J counts as singular
SINGULAR_TOL = 1e-12


def margin_group(margins: np.ndarray, group: str) -> np.ndarray:
    """Return the six margins (..., 6) of one group of MARGIN_GROUPS."""
    k = MARGIN_GROUPS.index(group)
    return margins[..., k * N_CABLES:(k + 1) * N_CABLES]


def tension_margins(margins: np.ndarray) -> np.ndarray:
    """Return the 12 tension margins (..., 12): tension_low then tension_high (Eqs. 8-9)."""
    return margins[..., _TENSION]


def margin_widths(robot: HexapodRobot) -> np.ndarray:
    """
    Width of each margin's limit interval (24,).

    f_max - f_min for tensions, d_max - d_min for lengths.
    """
    tension = robot.tension_max - robot.tension_min
    length = robot.length_max - robot.length_min
    return np.concatenate([tension, tension, length, length])


def binding_constraint(margins: np.ndarray, robot: HexapodRobot) -> tuple[str, float]:
    """
    Name and value of the binding margin of one pose.

    The binding margin is the smallest relative to its interval (newtons and metres are not
    compared directly).
    """
    k = int(np.argmin(margins / margin_widths(robot)))
    return MARGIN_NAMES[k], float(margins[k])


@dataclass(frozen=True)
class WrenchFeasibility:
    """
    Per-pose quantities of Eqs. 1-9; leading shape (...) is that of the poses.

    tension_factor is M = J^-1 L_O: the tension ellipsoid is {f0 + M y : |y| <= 1}.
    extreme_vectors[..., i, :] is v_i, so v[..., i] = extreme_vectors[..., i, i].  Where J is
    singular (``nonsingular`` False) f0, v, M and extreme_vectors are NaN and the tension
    margins are -inf.
    """

    cable_vectors: np.ndarray
    lengths: np.ndarray
    unit_vectors: np.ndarray
    J: np.ndarray
    det_J: np.ndarray
    nonsingular: np.ndarray
    f0: np.ndarray
    v: np.ndarray
    tension_factor: np.ndarray
    margins: np.ndarray
    feasible: np.ndarray

    @property
    def extreme_vectors(self) -> np.ndarray:
        """
        Extreme vectors v_i = B^-1 e_i / sqrt(B^-1_ii) with B^-1 = M M^T (Eqs. 5-7).

        Row i is v_i; shape (..., 6, 6).
        """
        m = self.tension_factor
        return (m @ np.swapaxes(m, -1, -2)) / self.v[..., :, None]


def cables(robot: HexapodRobot, p: np.ndarray,
           rot: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eqs. 1-2: d_i (..., 6, 3), lengths (..., 6), unit vectors u_i (..., 6, 3)."""
    d = p[..., None, :] + robot.platform_anchors @ np.swapaxes(rot, -1, -2) - robot.base_anchors
    length = np.linalg.norm(d, axis=-1)
    return d, length, d / length[..., None]


def force_jacobian(robot: HexapodRobot, u: np.ndarray) -> np.ndarray:
    """J (..., 6, 6) with columns [u_i; a_i x u_i]."""
    jac = np.empty(u.shape[:-2] + (6, N_CABLES))
    jac[..., :3, :] = np.swapaxes(u, -1, -2)
    jac[..., 3:, :] = np.swapaxes(cross(robot.base_anchors, u), -1, -2)
    return jac


def _is_nonsingular(jac: np.ndarray, det: np.ndarray) -> np.ndarray:
    scale = np.sqrt(np.prod(np.einsum('...ij,...ij->...j', jac, jac), axis=-1))
    return np.isfinite(det) & (np.abs(det) > SINGULAR_TOL * scale)


def _margins(robot: HexapodRobot, f0: np.ndarray, v: np.ndarray, length: np.ndarray) -> np.ndarray:
    return np.concatenate(
        [f0 - v - robot.tension_min, robot.tension_max - f0 - v,
         length - robot.length_min, robot.length_max - length],
        axis=-1,
    )


def evaluate(robot: HexapodRobot, p: np.ndarray, rot: np.ndarray) -> WrenchFeasibility:
    """Wrench feasibility of poses p (..., 3), R (..., 3, 3); never raises on singular J."""
    p = np.asarray(p, dtype=float)
    rot = np.asarray(rot, dtype=float)
    d, length, u = cables(robot, p, rot)
    jac = force_jacobian(robot, u)
    w0, l_o = robot.ellipsoid.in_base_frame(p, rot)
    sol, det = solve_many(jac, np.concatenate([w0[..., None], l_o], axis=-1))
    ok = _is_nonsingular(jac, det)
    sol = np.where(ok[..., None, None], sol, np.nan)
    f0, m = sol[..., 0], sol[..., 1:]
    v = np.sqrt(np.einsum('...ij,...ij->...i', m, m))
    margins = _margins(robot, f0, v, length)
    margins[..., _TENSION] = np.where(ok[..., None], margins[..., _TENSION], -np.inf)
    feasible = ok & np.all(margins > 0.0, axis=-1)
    return WrenchFeasibility(d, length, u, jac, det, ok, f0, v, m, margins, feasible)


def evaluate_tilt_torsion(robot: HexapodRobot, p: np.ndarray,
                          tau: np.ndarray) -> WrenchFeasibility:
    """evaluate() at poses given by tilt-and-torsion angles tau (..., 3)."""
    return evaluate(robot, p, tilt_torsion_to_matrix(tau))


def margins_with_jacobian(robot: HexapodRobot, p: np.ndarray,
                          tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the 24 margins of one pose and their analytic derivative (24, 6) w.r.t. (p, tau).

    Raises ModelError if J is singular.  See :func:`margins_with_jacobian_many`.
    """
    margins, dmargins, ok = margins_with_jacobian_many(robot, np.asarray(p, float)[None],
                                                       np.asarray(tau, float)[None])
    if not ok[0]:
        raise ModelError('the force Jacobian J is singular at this pose')
    return margins[0], dmargins[0]


def margins_with_jacobian_many(robot: HexapodRobot, p: np.ndarray,
                               tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Margins (B, 24), their analytic derivatives (B, 24, 6) w.r.t. (p, tau), and J regular (B,).

    dd_i = dp + dR b_i, du_i = (I - u u^T) dd_i / d_i, df0 = J^-1 (dw0_O - dJ f0),
    dM = J^-1 (dL_O - dJ M), dv_ii = M_i . dM_i / v_ii.  Poses with a singular J get NaN.
    """
    p = np.asarray(p, dtype=float)
    tau = np.asarray(tau, dtype=float)
    rot = tilt_torsion_to_matrix(tau)
    d_rot = tilt_torsion_derivatives(tau, rot)
    ell = robot.ellipsoid
    d, length, u = cables(robot, p, rot)
    jac = force_jacobian(robot, u)
    ok = _is_nonsingular(jac, np.linalg.det(jac))
    jac = np.where(ok[:, None, None], jac, np.eye(N_CABLES))
    w0, l_o = ell.in_base_frame(p, rot)
    sol = np.linalg.solve(jac, np.concatenate([w0[..., None], l_o], axis=-1))
    f0, m = sol[..., 0], sol[..., 1:]
    v = np.linalg.norm(m, axis=-1)

    # derivatives along the 6 pose directions k (axis 1): dp_x, dp_y, dp_z, dphi, dtheta, dsigma
    batch = len(p)
    dd = np.empty((batch, 6, N_CABLES, 3))
    dd[:, :3] = np.eye(3)[:, None, :]
    dd[:, 3:] = robot.platform_anchors @ np.swapaxes(d_rot, -1, -2)
    dlen = np.einsum('bia,bkia->bki', u, dd)
    du = (dd - u[:, None] * dlen[..., None]) / length[:, None, :, None]
    d_jac = force_jacobian(robot, du)
    dr = np.empty((batch, 6, 3))
    dr[:, :3] = np.eye(3)
    dr[:, 3:] = d_rot @ ell.load_point
    d_moment = skew(dr)  # d(skew(r)): only the moment rows of T change
    rhs = np.zeros((batch, 6, N_CABLES, 1 + N_CABLES))
    rhs[..., 3:, 0] = d_moment @ ell.center[:3]
    rhs[..., 3:, 1:] = d_moment @ ell.factor[:3]
    rhs -= d_jac @ sol[:, None]
    dsol = np.linalg.solve(jac, np.swapaxes(rhs, 1, 2).reshape(batch, N_CABLES, -1))
    dsol = np.swapaxes(dsol.reshape(batch, N_CABLES, 6, 1 + N_CABLES), 1, 2)
    df0 = dsol[..., 0]
    dv = np.einsum('bil,bkil->bki', m, dsol[..., 1:]) / v[:, None]
    margins = _margins(robot, f0, v, length)
    dmargins = np.swapaxes(np.concatenate([df0 - dv, -df0 - dv, dlen, -dlen], axis=-1), 1, 2)
    margins[~ok] = np.nan
    dmargins[~ok] = np.nan
    return margins, dmargins, ok


def singular_everywhere(robot: HexapodRobot, samples: int = 64) -> bool:
    """
    Tell whether J is singular at every one of ``samples`` poses spread over the workspace.

    Positions within the cables' reach of the base anchors, rotations uniform on SO(3) (a fixed
    seed: the answer is deterministic).  A robot whose anchors make J singular everywhere (the
    geometric cases are refused by HexapodRobot itself) fails here.
    """
    rng = np.random.default_rng(20260101)
    center = robot.base_anchors.mean(axis=0)
    reach = float(np.max(robot.length_max))
    p = center + reach * rng.uniform(-1.0, 1.0, (samples, 3))
    rot = quaternion_to_matrix(rng.normal(size=(samples, 4)))   # normalised: uniform on SO(3)
    return not bool(np.any(evaluate(robot, p, rot).nonsingular))
