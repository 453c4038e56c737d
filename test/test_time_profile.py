"""
The time law of a timed path (planning/time_profile.py): the smoothing and the passing times.

PathProfile.smoothed (a compiled kernel) is checked against the convolution it stands for,
integrated numerically from an independent evaluation of TOPP-RA's piecewise-quadratic s(t),
and its derivatives against finite differences.
"""
from cable_hexapod_planner.planning.time_profile import passing_times, PathProfile
import numpy as np
import pytest
from scipy.integrate import quad


def _profile(seed: int, n: int) -> PathProfile:
    rng = np.random.default_rng(seed)
    s = np.r_[0.0, np.cumsum(rng.uniform(0.002, 0.05, n - 1))]
    sd = rng.uniform(0.05, 1.0, n)
    sd[[0, -1]] = 0.0
    return PathProfile.from_velocities(s, sd)


def _s_of_t(profile: PathProfile, t: float) -> float:
    """s(t) of the unsmoothed profile, at rest outside [0, T] (constant s'' per segment)."""
    if t <= 0.0:
        return float(profile.s[0])
    if t >= profile.duration:
        return float(profile.s[-1])
    k = int(np.searchsorted(profile.t, t, side='right')) - 1
    d = t - profile.t[k]
    return float(profile.s[k] + profile.sd[k] * d + 0.5 * profile.sdd[k] * d * d)


def _convolution(profile: PathProfile, t: float, window: float) -> float:
    """s_w(t): s(c + x) weighted by the triangle (h - |x|) / h^2 over |x| <= h, c = t - h."""
    h = 0.5 * window
    c = t - h
    breaks = [x - c for x in profile.t if -h < x - c < h]
    value, _ = quad(lambda x: (h - abs(x)) / h ** 2 * _s_of_t(profile, c + x), -h, h,
                    points=breaks + [0.0], limit=400, epsabs=1e-13, epsrel=1e-13)
    return value


@pytest.mark.parametrize('seed, n, window', [(0, 40, 0.04), (1, 7, 0.2), (2, 300, 0.01)])
def test_smoothing_is_the_triangular_convolution_and_its_derivatives(seed, n, window):
    profile = _profile(seed, n)
    total = profile.duration + window
    rng = np.random.default_rng(seed + 10)
    t = np.r_[rng.uniform(0.0, total, 25), 0.0, total, 0.3 * window, total - 0.2 * window]
    s, sd, sdd = profile.smoothed(t, window)
    expected = np.array([_convolution(profile, x, window) for x in t])
    np.testing.assert_allclose(s, expected, rtol=0.0, atol=1e-11)
    h = 1e-6
    plus, minus = profile.smoothed(t + h, window), profile.smoothed(t - h, window)
    np.testing.assert_allclose(sd, (plus[0] - minus[0]) / (2 * h), rtol=0.0, atol=1e-6)
    np.testing.assert_allclose(sdd, (plus[1] - minus[1]) / (2 * h), rtol=0.0,
                               atol=1e-5 * max(1.0, np.abs(sdd).max()))
    # at rest before 0 and after T + window, at the path's ends
    rest = profile.smoothed(np.array([-0.1, 0.0, total, total + 0.1]), window)
    np.testing.assert_allclose(rest[0], profile.s[[0, 0, -1, -1]], atol=1e-12)
    np.testing.assert_allclose(rest[1], 0.0, atol=1e-12)


def test_passing_times_are_where_the_smoothed_motion_passes_its_targets():
    profile = _profile(3, 120)
    window = 0.04
    targets = np.sort(np.random.default_rng(4).uniform(profile.s[1], profile.s[-2], 200))
    t = passing_times(profile, targets, window, 0.01)
    np.testing.assert_allclose(profile.smoothed(t, window)[0], targets, rtol=0.0, atol=1e-12)
    assert np.all(np.diff(t) > 0.0) and t[0] > 0.0 and t[-1] < profile.duration + window
