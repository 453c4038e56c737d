"""
Every limit of a timed path, linear in (u, x) = (s'', s'^2): TOPP-RA's constraint rows.

Along the pose spline s -> pose(s), the dynamic tensions (Eqs. 8-9 in motion, see
:mod:`..model.dynamics`), the winch accelerations and the winch speeds are linear in
(s'', s'^2); :class:`PathLimits` holds their coefficients at path parameters s and
:func:`canonical_coefficients` and :func:`canonical_limits` hand them to TOPP-RA in its canonical
form a u + b x + c <= 0, enforced
at SUBDIVISION + 1 points of every sample interval.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from .pose_spline import PoseSpline
from .trajectory import TrajectoryLimits
from ..model.dynamics import PlatformDynamics
from ..model.dynamics_kernels import path_tensions
from ..model.jit import njit
from ..model.robot import HexapodRobot, N_CABLES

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
        t = path_tensions(robot, body, jet.p, jet.rot, jet.dp, jet.ddp, jet.w, jet.dw)
        n = N_CABLES
        a, b, bound = (np.empty(t.dl.shape[:-1] + (5 * n,)) for _ in range(3))
        for out, rows in ((a, (t.fa, t.dl, 0.0)), (b, (t.fb, t.ddl, t.dl * t.dl))):
            np.negative(rows[0], out=out[..., :n])
            out[..., n:2 * n] = rows[0]
            out[..., 2 * n:3 * n] = rows[1]
            np.negative(rows[1], out=out[..., 3 * n:4 * n])
            out[..., 4 * n:] = rows[2]
        np.subtract(t.f0 - t.v, robot.tension_min, out=bound[..., :n])
        np.subtract(robot.tension_max - t.f0, t.v, out=bound[..., n:2 * n])
        bound[..., 2 * n:3 * n] = bound[..., 3 * n:4 * n] = limits.acceleration_limit
        bound[..., 4 * n:] = limits.speed_limit ** 2
        return cls(np.asarray(s, float), a, b, bound)

    def at(self, s: np.ndarray) -> 'PathLimits':
        """Return the rows linearly interpolated at s (between their path parameters)."""
        s = np.clip(np.asarray(s, float), self.s[0], self.s[-1])
        k = np.clip(np.searchsorted(self.s, s, side='right') - 1, 0, len(self.s) - 2)
        w = ((s - self.s[k]) / (self.s[k + 1] - self.s[k]))[:, None]

        def lerp(v: np.ndarray) -> np.ndarray:
            return (1.0 - w) * v[k] + w * v[k + 1]

        return PathLimits(s, lerp(self.a), lerp(self.b), lerp(self.bound))

    def peak_usage(self, s: np.ndarray, sd: np.ndarray,
                   sdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the largest share of a limit used at (s, s', s'') (n,) and which (LIMIT_NAMES).

        The rows are interpolated linearly in s as :meth:`at` does (exact at their own s).  1 is
        at the limit; a tension's share is of its static margin, so 1 is a zero dynamic margin;
        a speed's is |L' s'| / v_max.
        """
        s, sd, sdd = (np.ascontiguousarray(x, dtype=np.float64) for x in (s, sd, sdd))
        usage = np.empty(len(s))
        which = np.empty(len(s), dtype=np.int64)
        _peak_usage(self.s, self.a, self.b, self.bound, s, sd, sdd, usage, which)
        return usage, which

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
            usage, which = self.peak_usage(self.s, sd, sdd)
            k = int(np.nanargmax(usage))
            j = which[k]
        return LIMIT_NAMES[j], float(self.s[k])


def _stages(v: np.ndarray) -> np.ndarray:
    """
    Return v (fine points, ...) by stage (stages, SUBDIVISION + 1, ...).

    Stage i holds the fine points of its segment, from its gridpoint to the next; the last
    stage, the path's end, holds its own point m + 1 times.
    """
    m = SUBDIVISION
    n_stage = (len(v) - 1) // m + 1
    out = np.empty((n_stage, m + 1) + v.shape[1:])
    out[:-1] = np.moveaxis(sliding_window_view(v, m + 1, axis=0)[::m], -1, 1)
    out[-1] = v[-1]
    return out


def canonical_coefficients(rows: PathLimits) -> tuple[np.ndarray, np.ndarray]:
    """
    Return a, b of TOPP-RA's canonical a u + b x + c <= 0 (stages, 24 (SUBDIVISION + 1)).

    The stages are every SUBDIVISION-th row (the spline's knots).  Stage i holds the rows at s_i
    and at the points s_i + q (s_{i+1} - s_i), q = 1/m, ..., 1, of the fine grid, where
    TOPP-RA's own model (u constant on the segment, x(s) = x_i + 2 (s - s_i) u) makes them
    linear in (u, x_i): the Interpolation scheme with m - 1 points inside each segment.  The
    limits c (:func:`canonical_limits`) are the only part that a reserve changes.
    """
    n_stage = (len(rows.s) - 1) // SUBDIVISION + 1
    b = _stages(rows.b[:, :_LP_ROWS])
    frac = _stages(rows.s) - rows.s[::SUBDIVISION][:, None]
    a = _stages(rows.a[:, :_LP_ROWS]) + 2.0 * frac[..., None] * b
    return a.reshape(n_stage, -1), b.reshape(n_stage, -1)


def canonical_limits(rows: PathLimits, reserve: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return c of :func:`canonical_coefficients`' rows and TOPP-RA's bounds of x (stages, 2).

    ``reserve`` (stages,): the share of each limit kept back, per segment (of a speed, of
    v_max: its bound on x is squared).  The speeds become x bounds: x is linear on a
    segment, so x_i and x_{i+1} below the smallest bound over the segment keep it below
    everywhere (seidel mishandles the nearly u-parallel rows L'^2 x <= v^2).
    """
    m = SUBDIVISION
    keep = 1.0 - np.r_[np.repeat(reserve[:-1], m), reserve[-1]]
    limit = rows.bound * keep[:, None]
    limit[:, _LP_ROWS:] *= keep[:, None]
    c = -_stages(limit[:, :_LP_ROWS]).reshape(len(reserve), -1)
    with np.errstate(divide='ignore'):
        xmax = np.min(limit[:, _LP_ROWS:] / rows.b[:, _LP_ROWS:], axis=1)
    idx = np.arange(0, len(rows.s), m)
    seg = np.minimum(np.minimum.reduceat(xmax, idx[:-1]), xmax[idx[1:]])
    xbound = np.zeros((len(idx), 2))
    xbound[:, 1] = np.minimum(np.minimum(np.r_[seg, np.inf], np.r_[np.inf, seg]), _MAX_X)
    return c, xbound


@njit(cache=True, nogil=True)
def _peak_usage(rows_s, a, b, bound, s, sd, sdd, usage, which):
    """PathLimits.peak_usage into usage, which (n,): rows lerped at s, columns to LIMIT_NAMES."""
    n = len(rows_s)
    for i in range(len(s)):
        x = min(max(s[i], rows_s[0]), rows_s[-1])
        k = min(max(np.searchsorted(rows_s, x, side='right') - 1, 0), max(n - 2, 0))
        k1 = min(k + 1, n - 1)
        span = rows_s[k1] - rows_s[k]
        w = (x - rows_s[k]) / span if span > 0.0 else 0.0
        best = -np.inf
        arg = 0
        x2 = sd[i] * sd[i]
        for j in range(a.shape[1]):
            if w == 0.0:    # at a row's own s (the fine points): the row itself
                lim = bound[k, j]
                value = a[k, j] * sdd[i] + b[k, j] * x2
            else:
                lim = (1.0 - w) * bound[k, j] + w * bound[k1, j]
                value = ((1.0 - w) * a[k, j] + w * a[k1, j]) * sdd[i] \
                    + ((1.0 - w) * b[k, j] + w * b[k1, j]) * x2
            share = value / lim if lim > 0.0 else np.inf
            if j >= _LP_ROWS:
                share = np.sqrt(max(share, 0.0))
            if share > best:
                best = share
                arg = j
        usage[i] = best
        # acceleration rows +-L'' come in two sets of six; speeds follow them in LIMIT_NAMES
        if arg >= N_TENSION_ROWS + N_CABLES:
            arg -= N_CABLES
        which[i] = arg
