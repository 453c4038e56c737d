"""The compiled model kernels: the margins, Jacobians and singularity test of feasibility.py."""

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.manifold.conditioned_manifold import ConditionedNavigationManifold
from cable_hexapod_planner.model import kernels
from cable_hexapod_planner.model.feasibility import evaluate, margins_with_jacobian_many
from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
import numpy as np
import pytest

ROBOT1 = load_config(shipped_config_path('robot1_slice'))
ROBOT2 = load_config(shipped_config_path('robot2_sphere'))


def _poses(cfg, n=300, seed=3):
    """
    Return poses around the config's queries, feasible and not, plus two singular ones.

    The singular ones have the platform in the base plane: every u_i has u_z = 0.
    """
    rng = np.random.default_rng(seed)
    p0, _ = cfg.query_pose(next(iter(cfg.queries)))
    p = p0 + rng.normal(scale=0.03, size=(n, 3))
    tau = rng.uniform(-np.pi, np.pi, size=(n, 3))
    p[:2] = 0.0
    tau[:2] = 0.0
    return p, tau


@pytest.mark.parametrize('cfg', [ROBOT1, ROBOT2])
def test_margins_and_jacobian_equal_the_numpy_model(cfg):
    p, tau = _poses(cfg)
    model = kernels.RobotArrays(cfg.robot)
    got_m, got_d, got_ok = kernels.margins_with_jacobian_many(model, p, tau)
    want_m, want_d, want_ok = margins_with_jacobian_many(cfg.robot, p, tau)
    assert not got_ok[:2].any() and got_ok.sum() > 200
    np.testing.assert_array_equal(got_ok, want_ok)
    assert np.all(np.isnan(got_m[~got_ok])) and np.all(np.isnan(got_d[~got_ok]))
    np.testing.assert_allclose(got_m[got_ok], want_m[got_ok], rtol=1e-9, atol=1e-9)
    scale = np.abs(want_d[got_ok]).max(axis=(1, 2))[:, None, None]
    np.testing.assert_allclose(got_d[got_ok], want_d[got_ok], rtol=1e-7, atol=1e-10 * scale.max())


@pytest.mark.parametrize('cfg', [ROBOT1, ROBOT2])
def test_margins_and_det_sign_equal_evaluate(cfg):
    p, tau = _poses(cfg, seed=4)
    margins, det = kernels.margins_many(kernels.RobotArrays(cfg.robot), p, tau)
    ev = evaluate(cfg.robot, p, tilt_torsion_to_matrix(tau))
    np.testing.assert_array_equal(det != 0.0, ev.nonsingular)
    ok = ev.nonsingular
    np.testing.assert_array_equal(np.sign(det[ok]), np.sign(ev.det_J[ok]))
    np.testing.assert_allclose(det[ok], ev.det_J[ok], rtol=1e-9)
    np.testing.assert_allclose(margins[ok], ev.margins[ok], rtol=1e-9, atol=1e-9)
    # feasibility as the planner reads it: regular and every margin positive
    np.testing.assert_array_equal(ok & np.all(np.nan_to_num(margins, nan=-1.0) > 0.0, axis=1),
                                  ev.feasible)
    assert ev.feasible.any() and not ev.feasible.all()


@pytest.mark.parametrize('cfg', [ROBOT1, ROBOT2])
def test_kernel_jacobian_matches_central_differences(cfg):
    model = kernels.RobotArrays(cfg.robot)
    p, tau = _poses(cfg, n=40, seed=6)
    margins, jac, ok = kernels.margins_with_jacobian_many(model, p, tau)
    h = 1e-6
    x = np.concatenate([p, tau], axis=1)[ok]
    fd = np.empty((len(x), 24, 6))
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        plus = kernels.margins_many(model, (x + e)[:, :3], (x + e)[:, 3:])[0]
        minus = kernels.margins_many(model, (x - e)[:, :3], (x - e)[:, 3:])[0]
        fd[:, :, k] = (plus - minus) / (2 * h)
    for got, want in zip(jac[ok], fd):
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-7 * np.abs(want).max())


def test_compiled_lift_is_the_graph_of_the_conditioned_manifold():
    """
    Assemble x = X(lam) and dX/dlam in the compiled lift (conditioned_kernels.lift_many).

    F(x) = 0 and J_F dX/dlam = 0 with the numpy model of conditioned_manifold, and dX/dlam
    matches central differences.
    """
    m = ConditionedNavigationManifold(ROBOT2.robot, ROBOT2.constraint)
    lams = np.array([ROBOT2.queries[q] for q in ('q1', 'q2', 'q3')])
    x, dx, ok = m.lift_many_with_jacobian(lams)
    assert ok.all()
    h = 1e-6
    for xi, dxi, lam in zip(x, dx, lams):
        assert np.max(np.abs(m.F(xi))) < 1e-10
        assert np.max(np.abs(m.jacobian(xi) @ dxi)) < 1e-8
        for j in range(len(lam)):
            e = np.zeros(len(lam))
            e[j] = h
            fd = m.difference(m.lift(lam + e), m.lift(lam - e)) / (2 * h)
            np.testing.assert_allclose(dxi[:, j], fd, rtol=1e-5, atol=1e-6)
    off = m.lift_many_with_jacobian(np.array([[0.0, 0.0]]))[2]  # infeasible (test_planner)
    assert not off[0]
