"""The navigation manifold of Eq. 13 with and without the pose constraints of Eqs. 14-16."""

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.manifold.manifold import Layout
from cable_hexapod_planner.manifold.navigation_manifold import NavigationManifold, VARIABLE_BLOCKS
from cable_hexapod_planner.model.constraints import (
    FixedCoordinates,
    FreeConstraint,
    ImplicitConstraint,
    SphereConstraint,
)
from cable_hexapod_planner.model.feasibility import evaluate_tilt_torsion
from cable_hexapod_planner.model.robot import ModelError
import numpy as np
import pytest

ROBOT1 = load_config(shipped_config_path('robot1_slice'))
ROBOT2 = load_config(shipped_config_path('robot2_sphere'))
SPHERE_FREE = SphereConstraint(ROBOT2.constraint.center, ROBOT2.constraint.radius,
                               free_torsion=True)
SLICE_FIXED = FixedCoordinates(['x', 'y', 'z', 'sigma'],
                               [*ROBOT1.constraint.position, ROBOT1.constraint.torsion])
#: a tilted plane z = 0.35 + 0.1 x (a generic Eq. 15 constraint)
PLANE = ImplicitConstraint(lambda p, tau: [p[2] - 0.35 - 0.1 * p[0]],
                           lambda p, tau: [[-0.1, 0.0, 1.0, 0.0, 0.0, 0.0]], size=1)

# (config, constraint, expected dimension)
MANIFOLDS = {
    'robot1 free': (ROBOT1, None, 6),
    'robot1 free-flying lambda': (ROBOT1, FreeConstraint(), 6),
    'robot1 slice': (ROBOT1, ROBOT1.constraint, 2),
    'robot1 slice implicit': (ROBOT1, SLICE_FIXED, 2),
    'robot1 plane': (ROBOT1, PLANE, 5),
    'robot2 free': (ROBOT2, None, 6),
    'robot2 sphere': (ROBOT2, ROBOT2.constraint, 2),
    'robot2 sphere sigma free': (ROBOT2, SPHERE_FREE, 3),
}


def _manifold(key):
    cfg, constraint, _ = MANIFOLDS[key]
    return cfg, NavigationManifold(cfg.robot, constraint)


def _query_points(key):
    cfg, m = _manifold(key)
    points = []
    for name in cfg.queries:
        p, tau = cfg.query_pose(name)
        if m.constraint is PLANE:
            p = np.array([0.0, 0.0, 0.35])
        points.append(m.lift(p, tau))
    return m, points


def _fd_jacobian(m, x, h=1e-7):
    fd = np.empty((m.equations.size, m.ambient_dim))
    for k in range(m.ambient_dim):
        e = np.zeros(m.ambient_dim)
        e[k] = h * max(1.0, abs(x[k]))
        fd[:, k] = (m.F(x + e) - m.F(x - e)) / (2 * e[k])
    return fd


@pytest.mark.parametrize('key', MANIFOLDS)
def test_dimension(key):
    _, m = _manifold(key)
    assert m.dim == MANIFOLDS[key][2]
    assert m.ambient_dim == 90 + (m.constraint.dim if m.parametric else 0)
    assert m.equations.size == m.ambient_dim - m.dim


@pytest.mark.parametrize('key', MANIFOLDS)
def test_lifted_queries_are_on_the_manifold(key):
    m, points = _query_points(key)
    for x in points:
        assert np.max(np.abs(m.F(x))) < 1e-10
        jac = m.jacobian(x)
        assert np.linalg.matrix_rank(jac) == m.equations.size  # smooth point: full-rank Jacobian
        assert np.all(np.diagonal(m.layout.get(x, 'v')) > 0)
        for slack in ('g', 's', 't'):
            assert np.all(m.layout.get(x, slack) > 0)


@pytest.mark.parametrize('key', MANIFOLDS)
def test_jacobian_matches_finite_differences(key):
    m, points = _query_points(key)
    rng = np.random.default_rng(11)
    for x in points[:2]:
        # on M and at a nearby point off it (F's Jacobian holds everywhere)
        for point in (x, x + 1e-3 * rng.normal(size=x.size) * np.maximum(1.0, np.abs(x))):
            jac, fd = m.jacobian(point), _fd_jacobian(m, point)
            scale = 1.0 + np.abs(fd).max(axis=1, keepdims=True)
            assert np.all(np.abs(jac - fd) <= 1e-6 * scale)


def test_lift_recovers_the_model_quantities():
    cfg, m = _manifold('robot2 sphere')
    p, tau = cfg.query_pose('q2')
    x = m.lift(p, tau)
    feas = evaluate_tilt_torsion(cfg.robot, p, tau)
    np.testing.assert_allclose(m.layout.get(x, 'f0'), feas.f0)
    np.testing.assert_allclose(m.layout.get(x, 'v'), feas.extreme_vectors)
    np.testing.assert_allclose(m.params(x), cfg.queries['q2'])
    p2, tau2 = m.pose(x)
    np.testing.assert_allclose(p2, p)
    np.testing.assert_allclose(tau2, tau)
    np.testing.assert_allclose(m.lift(p, tau, cfg.queries['q2']), x)


def test_lift_rejects_infeasible_and_off_constraint_poses():
    cfg, m = _manifold('robot1 slice')
    with pytest.raises(ModelError, match='not wrench-feasible'):
        m.lift(cfg.constraint.position, [0.0, 2.5, cfg.constraint.torsion])
    with pytest.raises(ModelError, match='off the'):
        m.lift(cfg.constraint.position + 0.01, [0.0, 0.3, cfg.constraint.torsion])
    _, m_plane = _manifold('robot1 plane')
    with pytest.raises(ModelError, match='implicit constraint'):
        m_plane.lift([0.0, 0.0, 0.36], [0.0, 0.3, 0.0])
    _, m_free = _manifold('robot1 free')
    with pytest.raises(ModelError, match='singular'):
        m_free.lift(np.zeros(3), np.zeros(3))


def test_periodic_mask_and_box():
    cfg, m = _manifold('robot2 sphere sigma free')
    tau, lam = m.layout.index('tau'), m.layout.index('lam')
    assert list(m.periodic[tau]) == [True, False, True]
    assert list(m.periodic[lam]) == [True, False, True]
    assert m.periodic.sum() == 4
    assert (m.lower[lam[1]], m.upper[lam[1]]) == (-np.pi / 2, np.pi / 2)
    slice_m = NavigationManifold(ROBOT1.robot, ROBOT1.constraint, restrict_tilt=True)
    assert (slice_m.lower[tau[1]], slice_m.upper[tau[1]]) == (0.0, np.pi)
    theta_param = slice_m.layout.index('lam')[1]
    assert (slice_m.lower[theta_param], slice_m.upper[theta_param]) == (0.0, np.pi)
    assert np.all(np.isinf(m.lower[m.layout.index('f0')]))


def test_newton_projection_stays_on_the_manifold():
    """A tangent step projected back by the generic Manifold machinery converges onto M."""
    for key in ('robot1 slice', 'robot2 sphere sigma free', 'robot2 free'):
        m, points = _query_points(key)
        x = points[1]
        basis = m.tangent_basis(x)
        assert basis.shape == (m.ambient_dim, m.dim)
        u = np.full(m.dim, 0.01 / np.sqrt(m.dim))
        proj = m.project(x, basis, u)
        assert proj.converged
        assert np.max(np.abs(m.F(proj.x))) < 1e-10


def test_angle_residuals_are_wrapped():
    _, m = _manifold('robot2 sphere')
    x = _query_points('robot2 sphere')[1][0]
    shifted = x.copy()
    shifted[m.layout.index('lam')[0]] += 2 * np.pi  # alpha1 + 2 pi: same pose
    assert np.max(np.abs(m.F(shifted))) < 1e-10


def test_layout_blocks_tile_the_vector():
    lay = Layout(VARIABLE_BLOCKS)
    assert lay.size == 90
    idx = np.concatenate([lay.index(n).ravel() for n in lay.names])
    np.testing.assert_array_equal(idx, np.arange(90))
    x = np.arange(90.0)
    blocks = {n: lay.get(x, n) for n in lay.names}
    assert blocks['v'].shape == (6, 6) and blocks['dvec'].shape == (6, 3)
    np.testing.assert_array_equal(lay.pack(**blocks), x)
