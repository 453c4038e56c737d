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
        h = 0.5 * window
        c = np.asarray(t, float) - h
        # segments: before the start, the N profile segments, after the end
        start = np.r_[-np.inf, self.t]
        end = np.r_[self.t, np.inf]
        ref = np.r_[self.t[0], self.t]
        s0 = np.r_[self.s[0], self.s]
        sd0 = np.r_[0.0, self.sd[:-1], 0.0]
        u = np.r_[0.0, self.sdd, 0.0]
        # every (time, segment) pair the window [c - h, c + h] overlaps
        first = np.searchsorted(start, c - h, side='right') - 1
        count = np.searchsorted(start, c + h, side='right') - first
        which = np.repeat(np.arange(len(c)), count)
        k = np.repeat(first - np.cumsum(count) + count, count) + np.arange(len(which))
        x_c = c[which]
        d = x_c - ref[k]
        alpha = s0[k] + sd0[k] * d + 0.5 * u[k] * d * d     # segment k's s about c, in x
        beta = sd0[k] + u[k] * d
        gamma = u[k]
        value = np.zeros(len(which))
        rate = np.zeros(len(which))
        for side, lo_, hi_ in ((-1.0, -h, 0.0), (1.0, 0.0, h)):  # kernel h + x, then h - x
            x0 = np.clip(start[k] - x_c, lo_, hi_)
            x1 = np.clip(end[k] - x_c, lo_, hi_)
            y0, y1 = x0 * x0, x1 * x1      # products: numpy's x ** 3 is 60 times slower
            p1, p2, p3, p4 = x1 - x0, y1 - y0, y1 * x1 - y0 * x0, y1 * y1 - y0 * y0
            q0 = alpha * p1 + beta * p2 / 2 + gamma * p3 / 6     # int s dx over the piece
            value += h * q0 - side * (alpha * p2 / 2 + beta * p3 / 3 + gamma * p4 / 8)
            rate += side * q0      # d/dc: int_0^h s - int_-h^0 s (by parts, K' = -sign x)
        value = np.bincount(which, value, len(c)) / h ** 2
        rate = np.bincount(which, rate, len(c)) / h ** 2
        ends = [self._position(c + x) for x in (-h, 0.0, h)]
        sdd = (ends[2] - 2.0 * ends[1] + ends[0]) / h ** 2
        return np.clip(value, self.s[0], self.s[-1]), np.maximum(rate, 0.0), sdd

    def _position(self, t: np.ndarray) -> np.ndarray:
        """Return s at times t (at rest outside the motion)."""
        k = np.clip(np.searchsorted(self.t, t, side='right') - 1, 0, len(self.sdd) - 1)
        d = np.clip(t, 0.0, self.duration) - self.t[k]
        return self.s[k] + self.sd[k] * d + 0.5 * self.sdd[k] * d * d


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
    for _ in range(2):   # from 2.5 ms apart, two steps reach rounding (s_w'' is bounded)
        s, sd, _ = profile.smoothed(t, window)
        t = np.clip(t - (s - targets) / np.maximum(sd, 1e-12), 0.0, total)
    return t


def knot_times(profile: PathProfile, path_knots: np.ndarray, window: float,
               interval: float) -> np.ndarray:
    """
    Return the times of the published knots, from 0 to the end (duration + window) exactly.

    When s_w(t) passes each knot of the pose spline (where the path's third derivative jumps,
    so that no quintic segment straddles one), and in between every ``interval`` at most.
    """
    total = profile.duration + window
    inner = passing_times(profile, np.asarray(path_knots, float)[1:-1], window, interval)
    base = np.unique(np.r_[0.0, inner, total])
    base = base[np.r_[True, np.diff(base) > 1e-9]]
    base[-1] = total
    gaps = np.diff(base)
    per = np.maximum(1, np.ceil(gaps / interval - 1e-9)).astype(int)
    seg = np.repeat(np.arange(len(gaps)), per)
    step = np.arange(len(seg)) - np.repeat(np.cumsum(per) - per, per)
    return np.r_[base[seg] + gaps[seg] * step / per[seg], base[-1]]
