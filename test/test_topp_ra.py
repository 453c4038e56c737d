"""TOPP-RA's two passes (planning/topp_ra.py): closed forms, failures, and toppra's answers."""
from cable_hexapod_planner.planning.topp_ra import path_velocities
import numpy as np
import pytest
from toppra_reference import duration, toppra_velocities


def _stage(rows, n):
    """Return the rows (a, b, c) of a u + b x + c <= 0, the same at each of n gridpoints."""
    return tuple(np.tile([[r[k] for r in rows]], (n, 1)).astype(float) for k in range(3))


def _rows_hold(a, b, c, s, sd, x_max, rtol=1e-6):
    """
    Every stage's rows and x bound at the profile's (u_i, x_i); u from x_i+1 - x_i.

    Within rtol of the terms' size: at a corner of a controllable set the forward pass takes
    a 1-D LP left empty by rounding (by FEASIBILITY_TOLERANCE of s'^2) as a point.
    """
    x = sd * sd
    u = np.diff(x) / (2.0 * np.diff(s))
    value = a[:-1] * u[:, None] + b[:-1] * x[:-1, None] + c[:-1]
    scale = np.abs(a[:-1] * u[:, None]) + np.abs(b[:-1] * x[:-1, None]) + np.abs(c[:-1])
    return bool(np.all(value <= rtol * scale) and np.all(x <= x_max * (1 + rtol)))


def test_bounded_acceleration_and_speed_give_the_trapezoid_on_any_grid():
    # |s''| <= A, s'^2 <= X: s'^2 = min(2 A s, 2 A (L - s), X) at the gridpoints, exactly
    rng = np.random.default_rng(3)
    s = np.r_[0.0, np.cumsum(rng.uniform(0.01, 0.05, 80))]
    A, X = 2.0, 0.9
    a, b, c = _stage([(1.0, 0.0, -A), (-1.0, 0.0, -A)], len(s))
    sd = path_velocities(a, b, c, np.full(len(s), X), np.diff(s))
    expected = np.sqrt(np.minimum(np.minimum(2 * A * s, 2 * A * (s[-1] - s)), X))
    assert expected.max() == pytest.approx(np.sqrt(X))     # the cruise is reached
    np.testing.assert_allclose(sd, expected, rtol=1e-12, atol=1e-12)


def test_a_speed_row_without_u_bounds_like_the_x_bound():
    s = np.linspace(0.0, 1.0, 41)
    a, b, c = _stage([(1.0, 0.0, -1.0), (-1.0, 0.0, -1.0), (0.0, 2.0, -0.5)], len(s))
    by_row = path_velocities(a, b, c, np.full(len(s), 1e8), np.diff(s))
    by_bound = path_velocities(a[:, :2], b[:, :2], c[:, :2], np.full(len(s), 0.25), np.diff(s))
    np.testing.assert_allclose(by_row, by_bound, rtol=1e-12, atol=1e-14)
    assert by_row.max() == pytest.approx(0.5)


def test_a_stage_without_any_admissible_motion_is_not_controllable():
    s = np.linspace(0.0, 1.0, 11)
    a, b, c = _stage([(1.0, 0.0, -1.0), (-1.0, 0.0, -1.0)], len(s))
    a[4], c[4] = (-1.0, 1.0), (1.0, 1.0)      # stage 4: u >= 1 and u <= -1
    assert path_velocities(a, b, c, np.full(len(s), 1.0), np.diff(s)) is None


def test_a_last_stage_that_cannot_brake_is_not_controllable():
    # the last stage must accelerate (u >= 0.5): it cannot end at rest from any s'
    s = np.linspace(0.0, 1.0, 11)
    a, b, c = _stage([(1.0, 0.0, -1.0), (-1.0, 0.0, -1.0)], len(s))
    c[-2, 1] = 0.5                            # -u + 0.5 <= 0
    assert path_velocities(a, b, c, np.full(len(s), 1.0), np.diff(s)) is None


def test_the_shapes_and_values_are_checked():
    s = np.linspace(0.0, 1.0, 5)
    a, b, c = _stage([(1.0, 0.0, -1.0)], len(s))
    with pytest.raises(ValueError, match='N \\+ 1'):
        path_velocities(a[:-1], b[:-1], c[:-1], np.ones(len(s)), np.diff(s))
    c[2, 0] = np.nan
    with pytest.raises(ValueError, match='finite'):
        path_velocities(a, b, c, np.ones(len(s)), np.diff(s))
    c[2, 0] = -1.0
    with pytest.raises(ValueError, match='> 0'):
        path_velocities(a, b, c, np.ones(len(s)), np.r_[0.5, 0.0, 0.25, 0.25])


@pytest.mark.parametrize('seed', range(8))
def test_random_stage_rows_give_toppras_profile(seed):
    """
    Rows coupling s'' and s'^2 at random (rest always feasible) give toppra's profile.

    The profile holds them, is as fast as toppra's and equal to it within toppra's own
    shrinking of x (0.9999 per step).
    """
    rng = np.random.default_rng(seed)
    n, k = 60, 10
    s = np.r_[0.0, np.cumsum(rng.uniform(0.005, 0.03, n))]
    a = rng.normal(size=(n + 1, k))
    b = rng.normal(size=(n + 1, k)) * rng.uniform(0.0, 2.0, (n + 1, 1))
    c = -rng.uniform(0.5, 2.0, (n + 1, k))
    x_max = rng.uniform(0.5, 3.0, n + 1)
    ours = path_velocities(a, b, c, x_max, np.diff(s))
    theirs = toppra_velocities(a, b, c, x_max, s)
    assert ours is not None and np.all(np.isfinite(theirs))
    assert _rows_hold(a, b, c, s, ours, x_max)
    assert ours[1:-1].min() > 0.0
    assert duration(s, ours) <= duration(s, theirs) * (1 + 1e-9)
    assert duration(s, ours) == pytest.approx(duration(s, theirs), rel=1e-3)
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-3 * ours.max())
