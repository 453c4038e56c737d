"""
Every limit of a timed path, linear in (u, x) = (s'', s'^2): TOPP-RA's constraint rows.

Along the pose spline s -> pose(s), the dynamic tensions (Eqs. 8-9 in motion, see
:mod:`..model.dynamics`), the winch accelerations and the winch speeds are linear in
(s'', s'^2); :class:`PathLimits` holds their coefficients at path parameters s and
:func:`canonical_rows` hands them to TOPP-RA in its canonical form a u + b x + c <= 0, enforced
at SUBDIVISION + 1 points of every sample interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .pose_spline import cable_jet, PoseSpline
from .trajectory import TrajectoryLimits
from ..model.dynamics import path_wrench_coefficients, PlatformDynamics
from ..model.feasibility import force_jacobian
from ..model.robot import HexapodRobot, ModelError, N_CABLES

#: names of the limits, in the order of the constraint rows and the usage arrays
LIMIT_NAMES: tuple[str, ...] = (
    tuple(f'tension_low[{i + 1}]' for i in range(N_CABLES))
    + tuple(f'tension_high[{i + 1}]' for i in range(N_CABLES))
    + tuple(f'acceleration[{i + 1}]' for i in range(N_CABLES))
    + tuple(f'speed[{i + 1}]' for i in range(N_CABLES)))
#: fine points per spline interval at which every limit is enforced (and the smoothed timing
#: evaluated); with 4, the smoothed motion oversteps tension limits between them on Robot 1
SUBDIVISION = 8
#: upper bound of s'^2 handed to TOPP-RA besides the limits
_MAX_X = 1e8
#: rows of PathLimits handed to TOPP-RA as linear constraints (the rest, speeds, as x bounds)
_LP_ROWS = 4 * N_CABLES
#: rows of the tension margins (tension_low, then tension_high)
N_TENSION_ROWS = 2 * N_CABLES


@dataclass(frozen=True)
class PathLimits:
    """
    Every limit along the path, linear in (u, x) = (s'', s'^2), at path parameters s.

    a u + b x (..., 30) is bounded by ``bound`` (..., 30): rows 0-11 the dynamic part of the
    tensions, -df (tension_low) and +df (tension_high), against the static margins; rows 12-23
    the winch accelerations +-(L' u + L'' x) against a_max; rows 24-29 the squared winch speeds
    L'^2 x against v_max^2.
    """

    s: np.ndarray
    a: np.ndarray
    b: np.ndarray
    bound: np.ndarray

    @classmethod
    def compute(cls, robot: HexapodRobot, body: PlatformDynamics, spline: PoseSpline,
                s: np.ndarray, limits: TrajectoryLimits) -> 'PathLimits':
        """
        Return the rows at path parameters s; ModelError where J is singular.

        Near a singularity v_ii grows without bound, so the static margins (the bounds of the
        tension rows) turn negative there and the timing reports the limit violated at rest.
        """
        jet = spline.jet(s)
        cables = cable_jet(robot, jet)
        jac = force_jacobian(robot, cables.unit_vectors)
        w0, l_o = robot.ellipsoid.in_base_frame(jet.p, jet.rot)
        a_w, b_w = path_wrench_coefficients(body, jet.p, jet.rot, jet.dp, jet.ddp, jet.w, jet.dw)
        # one solve: f0 = J^-1 w0 (Eq. 4), M = J^-1 L_O (v_ii = |M_i|), J^-1 A, J^-1 B
        try:
            sol = np.linalg.solve(jac, np.concatenate([w0[..., None], l_o, a_w[..., None],
                                                       b_w[..., None]], axis=-1))
        except np.linalg.LinAlgError:
            raise ModelError('the force Jacobian is singular on the path') from None
        f0, v = sol[..., 0], np.linalg.norm(sol[..., 1:7], axis=-1)
        fa, fb = sol[..., 7], sol[..., 8]
        dl, ddl = cables.dl, cables.ddl
        amax = np.broadcast_to(limits.acceleration_limit, dl.shape)
        vmax2 = np.broadcast_to(limits.speed_limit ** 2, dl.shape)
        return cls(np.asarray(s, float), np.concatenate([-fa, fa, dl, -dl, 0.0 * dl], axis=-1),
                   np.concatenate([-fb, fb, ddl, -ddl, dl * dl], axis=-1),
                   np.concatenate([f0 - v - robot.tension_min, robot.tension_max - f0 - v,
                                   amax, amax, vmax2], axis=-1))

    def reserve_factor(self, reserve: np.ndarray) -> np.ndarray:
        """Return the share of each row's bound TOPP-RA may use: 1 - reserve (squared: speeds)."""
        keep = np.repeat((1.0 - np.asarray(reserve, float))[:, None], self.a.shape[1], axis=1)
        keep[:, _LP_ROWS:] **= 2
        return keep

    def at(self, s: np.ndarray) -> 'PathLimits':
        """Return the rows linearly interpolated at s (between their path parameters)."""
        s = np.clip(np.asarray(s, float), self.s[0], self.s[-1])
        k = np.clip(np.searchsorted(self.s, s, side='right') - 1, 0, len(self.s) - 2)
        w = ((s - self.s[k]) / (self.s[k + 1] - self.s[k]))[:, None]

        def lerp(v: np.ndarray) -> np.ndarray:
            return (1.0 - w) * v[k] + w * v[k + 1]

        return PathLimits(s, lerp(self.a), lerp(self.b), lerp(self.bound))

    def usage(self, sd: np.ndarray, sdd: np.ndarray) -> np.ndarray:
        """
        Return the share of each limit used (..., 24), in the order of LIMIT_NAMES.

        1 is at the limit; a tension's share is of its static margin, so 1 is a zero dynamic
        margin.
        """
        value = self.a * sdd[..., None] + self.b * (sd * sd)[..., None]
        with np.errstate(divide='ignore', invalid='ignore'):
            share = np.where(self.bound > 0.0, value / self.bound, np.inf)
        n = N_TENSION_ROWS
        acc = np.maximum(share[..., n:n + N_CABLES], share[..., n + N_CABLES:_LP_ROWS])
        speed = np.sqrt(np.maximum(share[..., _LP_ROWS:], 0.0))
        return np.concatenate([share[..., :n], acc, speed], axis=-1)

    def binding(self, sd: np.ndarray | None = None,
                sdd: np.ndarray | None = None) -> tuple[str, float]:
        """
        Return the most used limit over these rows and its path parameter.

        Without (sd, sdd): the smallest static tension margin.
        """
        if sd is None:
            k, j = np.unravel_index(int(np.argmin(self.bound[:, :N_TENSION_ROWS])),
                                    (len(self.s), N_TENSION_ROWS))
        else:
            usage = self.usage(sd, sdd)
            k, j = np.unravel_index(int(np.nanargmax(usage)), usage.shape)
        return LIMIT_NAMES[j], float(self.s[k])


def canonical_rows(rows: PathLimits, reserve: np.ndarray) -> tuple[np.ndarray, ...]:
    """
    Return TOPP-RA's canonical a u + b x + c <= 0 (stages, 24 (SUBDIVISION + 1)) and x bounds.

    The stages are every SUBDIVISION-th row (the spline's knots).  Stage i holds the rows at s_i
    and at the points s_i + q (s_{i+1} - s_i), q = 1/m, ..., 1, of the fine grid, where
    TOPP-RA's own model (u constant on the segment, x(s) = x_i + 2 (s - s_i) u) makes them
    linear in (u, x_i): the Interpolation scheme with m - 1 points inside each segment.  The
    speeds become x bounds: x is linear on a segment, so x_i and x_{i+1} below the smallest
    bound over the segment keep it below everywhere (seidel mishandles the nearly u-parallel
    rows L'^2 x <= v^2).  ``reserve`` (stages,): the share of each limit kept back, per
    segment.
    """
    m = SUBDIVISION
    idx = np.arange(0, len(rows.s), m)
    keep = rows.reserve_factor(np.r_[np.repeat(reserve[:-1], m), reserve[-1]])
    limit = keep * rows.bound
    n_stage = len(idx)
    a = np.empty((n_stage, (m + 1) * _LP_ROWS))
    b = np.empty_like(a)
    c = np.empty_like(a)
    for q in range(m + 1):
        j = np.minimum(idx + q, idx[-1])  # the last stage repeats its point
        frac = (rows.s[j] - rows.s[idx])[:, None]
        cols = slice(q * _LP_ROWS, (q + 1) * _LP_ROWS)
        a[:, cols] = rows.a[j, :_LP_ROWS] + 2.0 * frac * rows.b[j, :_LP_ROWS]
        b[:, cols] = rows.b[j, :_LP_ROWS]
        c[:, cols] = -limit[j, :_LP_ROWS]
    with np.errstate(divide='ignore'):
        xmax = np.min(limit[:, _LP_ROWS:] / rows.b[:, _LP_ROWS:], axis=1)
    seg = np.minimum(np.minimum.reduceat(xmax, idx[:-1]), xmax[idx[1:]])
    xbound = np.zeros((n_stage, 2))
    xbound[:, 1] = np.minimum(np.minimum(np.r_[seg, np.inf], np.r_[np.inf, seg]), _MAX_X)
    return a, b, c, xbound
