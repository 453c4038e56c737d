"""Tilt-and-torsion angles, quaternions and the SO(3) metric."""

from cable_hexapod_planner.model.orientation import (
    canonical_tilt_torsion,
    check_unit_quaternion,
    matrix_to_quaternion,
    matrix_to_tilt_torsion,
    quaternion_to_matrix,
    so3_distance,
    tilt_torsion_derivatives,
    tilt_torsion_to_matrix,
    wrap_angle,
)
import numpy as np
import pytest

RNG = np.random.default_rng(7)
TAUS = np.column_stack([RNG.uniform(-4, 4, 50), RNG.uniform(-4, 4, 50), RNG.uniform(-4, 4, 50)])


def _rz(a):
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def _ry(a):
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def test_definition_and_orthonormality():
    phi, theta, sigma = 0.3, 1.1, -0.7
    expected = _rz(phi) @ _ry(theta) @ _rz(sigma - phi)
    np.testing.assert_allclose(tilt_torsion_to_matrix([phi, theta, sigma]), expected, atol=1e-15)
    r = tilt_torsion_to_matrix(TAUS)
    assert r.shape == (50, 3, 3)
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape),
                               atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-14)


def test_derivatives_match_finite_differences():
    h = 1e-6
    d = tilt_torsion_derivatives(TAUS)
    assert d.shape == (50, 3, 3, 3)
    for k in range(3):
        step = np.zeros(3)
        step[k] = h
        fd = (tilt_torsion_to_matrix(TAUS + step) - tilt_torsion_to_matrix(TAUS - step)) / (2 * h)
        np.testing.assert_allclose(d[:, k], fd, atol=1e-9)


def test_matrix_round_trip_and_range():
    tau = matrix_to_tilt_torsion(tilt_torsion_to_matrix(TAUS))
    assert np.all((tau[:, 1] >= 0) & (tau[:, 1] <= np.pi))
    np.testing.assert_allclose(tilt_torsion_to_matrix(tau), tilt_torsion_to_matrix(TAUS),
                               atol=1e-12)


@pytest.mark.parametrize('theta', [0.0, 1e-14, np.pi, np.pi - 1e-14])
def test_matrix_round_trip_at_the_poles(theta):
    rot = tilt_torsion_to_matrix([0.8, theta, -2.1])
    tau = matrix_to_tilt_torsion(rot)
    np.testing.assert_allclose(tilt_torsion_to_matrix(tau), rot, atol=1e-12)


def test_double_cover_and_canonical_form():
    flipped = TAUS + np.array([np.pi, 0, 0])
    flipped[:, 1] *= -1
    np.testing.assert_allclose(tilt_torsion_to_matrix(flipped), tilt_torsion_to_matrix(TAUS),
                               atol=1e-13)
    canon = canonical_tilt_torsion(TAUS)
    assert np.all((canon[:, 1] >= 0) & (canon[:, 1] <= np.pi))
    np.testing.assert_allclose(tilt_torsion_to_matrix(canon), tilt_torsion_to_matrix(TAUS),
                               atol=1e-13)
    # theta = 0 is a representation singularity: only sigma matters
    np.testing.assert_allclose(tilt_torsion_to_matrix([1.3, 0, 0.4]), _rz(0.4), atol=1e-15)


def test_quaternion_round_trips():
    q = RNG.normal(size=(100, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    rot = quaternion_to_matrix(q)
    q2 = matrix_to_quaternion(rot)
    assert np.all(q2[:, 3] >= 0)
    np.testing.assert_allclose(np.abs(np.sum(q * q2, axis=1)), 1.0, atol=1e-12)
    np.testing.assert_allclose(quaternion_to_matrix(q2), rot, atol=1e-12)
    # rotation by a about z is (0, 0, sin a/2, cos a/2); including a = pi (w = 0)
    for a in (0.3, np.pi):
        qz = np.array([0, 0, np.sin(a / 2), np.cos(a / 2)])
        np.testing.assert_allclose(quaternion_to_matrix(qz), _rz(a), atol=1e-15)
        np.testing.assert_allclose(matrix_to_quaternion(_rz(a)) @ qz, 1.0, atol=1e-12)


@pytest.mark.parametrize(
    'q, message',
    [([0, 0, 0, 1.01], 'not unit'), ([np.nan, 0, 0, 1], 'non-finite'),
     ([0, 0, np.inf, 1], 'non-finite'), ([0, 0, 1], '4 components')],
)
def test_check_unit_quaternion_rejects(q, message):
    with pytest.raises(ValueError, match=message):
        check_unit_quaternion(q)


def test_check_unit_quaternion_accepts_small_errors():
    check_unit_quaternion([0, 0, 0, 1 + 5e-7])


def test_wrap_angle():
    np.testing.assert_allclose(wrap_angle([np.pi, -np.pi, 3 * np.pi + 0.1, 0.2]),
                               [-np.pi, -np.pi, -np.pi + 0.1, 0.2])


def test_so3_distance():
    for a in (0.0, 1e-9, 0.5, np.pi - 1e-9, np.pi):
        assert so3_distance(np.eye(3), _rz(a)) == pytest.approx(a, abs=1e-12)
    r1, r2 = tilt_torsion_to_matrix(TAUS), tilt_torsion_to_matrix(TAUS[::-1])
    d = so3_distance(r1, r2)
    assert d.shape == (50,)
    np.testing.assert_allclose(d, so3_distance(r2, r1), atol=1e-12)
    assert np.all((d >= 0) & (d <= np.pi))
