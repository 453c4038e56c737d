"""Pose constraints of Eqs. 14-16."""

from cable_hexapod_planner.model.constraints import (
    FixedCoordinates,
    FreeConstraint,
    ImplicitConstraint,
    SliceConstraint,
    SphereConstraint,
)
from cable_hexapod_planner.model.orientation import (so3_distance, tilt_torsion_to_matrix,
                                                     wrap_angle)
import numpy as np
import pytest

SIGMA = 17 * np.pi / 90
SLICE = SliceConstraint([0.0, 0.0, 0.35], SIGMA)
SPHERE = SphereConstraint([0.0, 0.0, 0.306], 0.13)
SPHERE_FREE = SphereConstraint([0.0, 0.0, 0.306], 0.13, free_torsion=True)
FREE = FreeConstraint()
PARAMS = {
    'slice': (SLICE, [[-2.3, 1.6], [1.7, 1.7], [0.0, 0.0], [2.0, 0.0], [0.4, np.pi]]),
    'sphere': (SPHERE, [[0.55, np.pi / 2], [0.55, 0.75], [2.63, 0.75], [-1.0, -0.3]]),
    'sphere_free': (SPHERE_FREE, [[0.55, np.pi / 2, 0.2], [2.63, 0.75, -1.0], [-1.0, -0.3, 3.0]]),
    'free': (FREE, [[0.01, -0.02, 0.35, 0.3, 1.1, -0.4]]),
}
CASES = [(c, np.array(lam)) for c, lams in PARAMS.values() for lam in lams]


def _same_params(constraint, a, b):
    d = np.where(constraint.param_periodic, wrap_angle(a - b), a - b)
    np.testing.assert_allclose(d, 0.0, atol=1e-9)


@pytest.mark.parametrize('constraint, lam', CASES)
def test_pose_jacobian_matches_finite_differences(constraint, lam):
    h = 1e-6
    jac = constraint.pose_jacobian(lam)
    assert jac.shape == (6, constraint.dim)
    for k in range(constraint.dim):
        e = np.zeros(constraint.dim)
        e[k] = h
        fd = (constraint.pose_vector(lam + e) - constraint.pose_vector(lam - e)) / (2 * h)
        np.testing.assert_allclose(jac[:, k], fd, atol=1e-8)


@pytest.mark.parametrize('constraint, lam', CASES)
def test_params_from_pose_round_trip(constraint, lam):
    p, tau = constraint.pose(lam)
    back = constraint.params_from_pose(p, tau)
    p2, tau2 = constraint.pose(back)
    np.testing.assert_allclose(p2, p, atol=1e-12)
    assert so3_distance(tilt_torsion_to_matrix(tau2), tilt_torsion_to_matrix(tau)) < 1e-9
    # away from the representation singularities
    if 1e-6 < lam[1] < np.pi - 1e-6 or constraint is FREE:
        _same_params(constraint, back, lam)


def test_metadata():
    assert SLICE.param_names == ('phi', 'theta') and list(SLICE.param_periodic) == [True, False]
    assert (SLICE.param_lower[1], SLICE.param_upper[1]) == (0.0, np.pi)
    assert SPHERE.dim == 2 and SPHERE_FREE.dim == 3 and FREE.dim == 6
    assert list(SPHERE_FREE.param_periodic) == [True, False, True]
    assert (SPHERE.param_lower[1], SPHERE.param_upper[1]) == (-np.pi / 2, np.pi / 2)
    assert list(FREE.param_periodic) == [False, False, False, True, False, True]


def test_slice_double_cover_and_other_representations():
    lam = np.array([-2.3, 1.6])
    p, (phi, theta, sigma) = SLICE.pose(lam)
    _same_params(SLICE, SLICE.params_from_pose(p, [phi + np.pi, -theta, sigma]), lam)
    _same_params(SLICE, SLICE.params_from_pose(p, [phi + 2 * np.pi, theta, sigma - 2 * np.pi]),
                 lam)
    # on theta = pi only 2 phi - sigma matters: (phi + d, pi, sigma + 2 d) is the same rotation
    back = SLICE.params_from_pose(p, [0.4 + 0.3, np.pi, SIGMA + 0.6])
    assert so3_distance(tilt_torsion_to_matrix(SLICE.pose(back)[1]),
                        tilt_torsion_to_matrix([0.4, np.pi, SIGMA])) < 1e-9
    # on theta = 0 every azimuth is the same pose
    _same_params(SLICE, SLICE.params_from_pose(p, [2.0, 0.0, SIGMA]), np.array([2.0, 0.0]))


@pytest.mark.parametrize(
    'constraint, p, tau',
    [(SLICE, [0.0, 0.0, 0.36], [0.1, 0.2, SIGMA]),
     (SLICE, [0.0, 0.0, 0.35], [0.1, 0.2, SIGMA + 0.01]),
     (SPHERE, [0.0, 0.0, 0.306 - 0.14], [0.0, 0.0, 0.0]),
     (SPHERE, [0.0, 0.0, 0.306 - 0.13], [0.0, 0.0, 0.1]),
     (SPHERE, [0.13, 0.0, 0.306], [-np.pi, np.pi / 2 + 0.01, 0.0]),
     (SPHERE_FREE, [0.13, 0.0, 0.306], [-np.pi, np.pi / 2 - 0.01, 0.3])],
)
def test_params_from_pose_rejects_off_constraint(constraint, p, tau):
    with pytest.raises(ValueError, match='off the'):
        constraint.params_from_pose(np.array(p), np.array(tau))


def test_sphere_pose_is_tangent_with_the_platform_facing_the_centre():
    for a1, a2 in [(0.55, 0.75), (2.63, 0.75), (-1.0, -0.3), (0.55, np.pi / 2)]:
        p, tau = SPHERE.pose([a1, a2])
        n = (p - SPHERE.center) / SPHERE.radius
        assert np.linalg.norm(p - SPHERE.center) == pytest.approx(0.13)
        np.testing.assert_allclose(tilt_torsion_to_matrix(tau)[:, 2], -n, atol=1e-12)
    # the top pole (alpha2 = pi/2) is the pose straight above the centre, R = Rz(sigma) = I
    p, tau = SPHERE.pose([0.55, np.pi / 2])
    np.testing.assert_allclose(p, [0.0, 0.0, 0.306 - 0.13], atol=1e-15)
    np.testing.assert_allclose(tilt_torsion_to_matrix(tau), np.eye(3), atol=1e-15)
    _same_params(SPHERE, SPHERE.params_from_pose(p, tau), np.array([0.55, np.pi / 2]))


def test_fixed_coordinates_slice_written_implicitly():
    fixed = FixedCoordinates(['x', 'y', 'z', 'sigma'], [0.0, 0.0, 0.35, SIGMA])
    p, tau = SLICE.pose([0.3, 1.2])
    np.testing.assert_allclose(fixed.residual(p, tau), 0.0, atol=1e-15)
    # wrapped
    np.testing.assert_allclose(fixed.residual(p, tau + [0, 0, 2 * np.pi]), 0.0, atol=1e-14)
    x = np.r_[p, tau] + np.array([0.01, -0.02, 0.03, 0.4, 0.5, 0.06])
    h = 1e-6
    fd = np.column_stack([
        (fixed.residual((x + e)[:3], (x + e)[3:])
         - fixed.residual((x - e)[:3], (x - e)[3:])) / (2 * h)
        for e in h * np.eye(6)
    ])
    np.testing.assert_allclose(fixed.jacobian(x[:3], x[3:]), fd, atol=1e-9)
    with pytest.raises(ValueError):
        FixedCoordinates([0, 0], [1.0, 2.0])


def test_generic_implicit_constraint():
    """Eq. 15 with the position on a plane z = 0.35 + 0.1 x."""
    plane = ImplicitConstraint(lambda p, tau: [p[2] - 0.35 - 0.1 * p[0]],
                               lambda p, tau: [[-0.1, 0, 1, 0, 0, 0]], size=1)
    assert plane.residual(np.array([0.1, 0, 0.36]), np.zeros(3)) == pytest.approx([0.0])
    assert plane.jacobian(np.zeros(3), np.zeros(3)).shape == (1, 6)


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match='2 components'):
        SLICE.pose([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match='finite'):
        SPHERE.pose([np.nan, 0.2])
    with pytest.raises(ValueError, match='radius'):
        SphereConstraint([0, 0, 0], -1.0)


@pytest.mark.parametrize('constraint', [
    SliceConstraint(np.array([0.0, 0.0, 0.35]), 0.6),
    SphereConstraint(np.array([0.0, 0.0, 0.306]), 0.13),
    SphereConstraint(np.array([0.0, 0.0, 0.306]), 0.13, free_torsion=True),
    FreeConstraint(),
])
def test_pose_and_jacobian_are_vectorised(constraint):
    """Omega and dOmega/dlambda on a (4, 3, k) array equal the one-at-a-time results."""
    lam = np.random.default_rng(3).uniform(-1.0, 1.0, (4, 3, constraint.dim))
    p, tau = constraint.pose(lam)
    jac = constraint.pose_jacobian(lam)
    assert (p.shape == (4, 3, 3) and tau.shape == (4, 3, 3)
            and jac.shape == (4, 3, 6, constraint.dim))
    for idx in np.ndindex(4, 3):
        p1, tau1 = constraint.pose(lam[idx])
        assert np.allclose(p[idx], p1, atol=1e-15) and np.allclose(tau[idx], tau1, atol=1e-15)
        assert np.allclose(jac[idx], constraint.pose_jacobian(lam[idx]), atol=1e-15)
