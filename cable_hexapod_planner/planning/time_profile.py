"""
The time law s(t) of a timed path: TOPP-RA's optimum, its smoothing and the knot times.

TOPP-RA's s'' is piecewise constant; a quintic spline (the joint_trajectory_controller given
positions, velocities and accelerations) cannot follow jumps of acceleration, so s(t) is
smoothed by a triangular kernel (:meth:`PathProfile.smoothed`), and the published knots are the
times it passes the spline's knots, and more in between (:func:`knot_times`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.jit import njit


@dataclass(frozen=True)
class PathProfile:
    """
    TOPP-RA's s(t): gridpoints s_i, s'_i, s''_i (constant on segment i), times t_i from 0.

    At rest at s_0 before 0 and at s_N after the end.  :meth:`smoothed` is its convolution with
    a triangular kernel, integrated piece by piece in coordinates local to each time (running
    integrals of s would grow like s t^2 and, differenced over 20 ms, lose the position of a
    long, slow motion to rounding).
    """

    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    t: np.ndarray

    @classmethod
    def from_velocities(cls, s: np.ndarray, sd: np.ndarray) -> 'PathProfile':
        """Return the profile of s' at the gridpoints (constant s'' on each segment)."""
        ds = np.diff(s)
        dt = 2.0 * ds / (sd[:-1] + sd[1:])
        sdd = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
        return cls(s, sd, sdd, np.r_[0.0, np.cumsum(dt)])

    @property
    def duration(self) -> float:
        """Return the duration of the optimal (unsmoothed) motion [s]."""
        return float(self.t[-1])

    def smoothed(self, t: np.ndarray, window: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return s_w, s_w', s_w'' at times t of the smoothed motion (from 0, lasting T + window).

        With h = window / 2 and c = t - h: s_w = int (h - |x|) s(c + x) dx / h^2 over
        |x| <= h, s_w' = (int_0^h s(c + x) dx - int_-h^0 s(c + x) dx) / h^2 and
        s_w'' = (s(c + h) - 2 s(c) + s(c - h)) / h^2.  Each segment's quadratic is expanded
        about c and integrated in x exactly.
        """
        t = np.asarray(t, float)
        out = np.empty((3, t.size))
        _smoothed(self.t, self.s, self.sd, self.sdd, np.ascontiguousarray(t.ravel()),
                  0.5 * window, out)
        return tuple(o.reshape(t.shape) for o in out)


def passing_times(profile: PathProfile, targets: np.ndarray, window: float,
                  interval: float) -> np.ndarray:
    """
    Return the times (from 0) at which the smoothed s_w(t) passes path parameters ``targets``.

    Targets strictly inside the path: a table every interval / 4, then Newton (s_w' > 0).
    """
    total = profile.duration + window
    n = max(2, int(np.ceil(total / interval)) + 1)
    table = np.linspace(0.0, total, 4 * (n - 1) + 1)
    targets = np.asarray(targets, float)
    t = np.interp(targets, profile.smoothed(table, window)[0], table)
    # from 2.5 ms apart, two steps reach rounding (s_w'' is bounded)
    _newton(profile.t, profile.s, profile.sd, profile.sdd, t, np.ascontiguousarray(targets),
            0.5 * window, total, 2)
    return t


def knot_times(passing: np.ndarray, interval: float) -> np.ndarray:
    """
    Return the times of the published knots, from 0 to the end (duration + window) exactly.

    ``passing``: the times s_w(t) passes each knot of the pose spline, the first (0) and the
    last (the end) included (where the path's third derivative jumps, so that no quintic
    segment straddles one); knots there and in between every ``interval`` at most.
    """
    total = float(passing[-1])
    inner = np.asarray(passing, float)[1:-1]
    base = np.unique(np.r_[0.0, inner, total])
    base = base[np.r_[True, np.diff(base) > 1e-9]]
    base[-1] = total
    gaps = np.diff(base)
    per = np.maximum(1, np.ceil(gaps / interval - 1e-9)).astype(int)
    seg = np.repeat(np.arange(len(gaps)), per)
    step = np.arange(len(seg)) - np.repeat(np.cumsum(per) - per, per)
    return np.r_[base[seg] + gaps[seg] * step / per[seg], base[-1]]


@njit(cache=True, nogil=True)
def _position(t, s, sd, sdd, x):
    """Return s at time x of the profile (at rest outside the motion)."""
    k = min(max(np.searchsorted(t, x, side='right') - 1, 0), len(sdd) - 1)
    d = min(max(x, 0.0), t[-1]) - t[k]
    return s[k] + sd[k] * d + 0.5 * sdd[k] * d * d


@njit(cache=True, nogil=True)
def _smoothed_at(t, s, sd, sdd, time, h):
    """
    Return s_w and s_w' at one time (:meth:`PathProfile.smoothed`).

    Segments k: 0 at rest before the start, 1 ... G - 1 the profile's (from t[k - 1], s'' =
    sdd[k - 1]), G at rest after the end; each is expanded about the window's centre c.
    """
    g = len(t)
    c = time - h
    value = 0.0
    rate = 0.0
    first = np.searchsorted(t, c - h, side='right')
    last = np.searchsorted(t, c + h, side='right')
    for k in range(first, last + 1):
        lo_t = -np.inf if k == 0 else t[k - 1]
        hi_t = np.inf if k == g else t[k]
        j = min(max(k - 1, 0), g - 1)
        moving = 0 < k < g
        d = c - t[j]
        u = sdd[k - 1] if moving else 0.0
        v0 = sd[k - 1] if moving else 0.0
        alpha = s[j] + v0 * d + 0.5 * u * d * d     # segment k's s about c, in x
        beta = v0 + u * d
        pair_value = 0.0
        pair_rate = 0.0
        for side in (-1.0, 1.0):     # kernel h + x on [-h, 0], then h - x on [0, h]
            lo, hi = (-h, 0.0) if side < 0.0 else (0.0, h)
            x0 = min(max(lo_t - c, lo), hi)
            x1 = min(max(hi_t - c, lo), hi)
            y0, y1 = x0 * x0, x1 * x1
            p1, p2, p3, p4 = x1 - x0, y1 - y0, y1 * x1 - y0 * x0, y1 * y1 - y0 * y0
            q0 = alpha * p1 + beta * p2 / 2 + u * p3 / 6     # int s dx over the piece
            pair_value += h * q0 - side * (alpha * p2 / 2 + beta * p3 / 3 + u * p4 / 8)
            pair_rate += side * q0      # d/dc: int_0^h s - int_-h^0 s (K' = -sign x)
        value += pair_value
        rate += pair_rate
    return min(max(value / h ** 2, s[0]), s[-1]), max(rate / h ** 2, 0.0)


@njit(cache=True, nogil=True)
def _smoothed(t, s, sd, sdd, times, h, out):
    """Write s_w, s_w', s_w'' at ``times`` into out (3, n) (:meth:`PathProfile.smoothed`)."""
    for i in range(len(times)):
        c = times[i] - h
        out[0, i], out[1, i] = _smoothed_at(t, s, sd, sdd, times[i], h)
        out[2, i] = (_position(t, s, sd, sdd, c + h) - 2.0 * _position(t, s, sd, sdd, c)
                     + _position(t, s, sd, sdd, c - h)) / h ** 2


@njit(cache=True, nogil=True)
def _newton(t, s, sd, sdd, times, targets, h, total, steps):
    """Refine in place the times at which s_w passes ``targets`` by ``steps`` Newton steps."""
    for i in range(len(times)):
        x = times[i]
        for _ in range(steps):
            value, rate = _smoothed_at(t, s, sd, sdd, x, h)
            x = min(max(x - (value - targets[i]) / max(rate, 1e-12), 0.0), total)
        times[i] = x
