"""Wrench feasibility (Eqs. 1-9) on the paper's two robots."""

import warnings

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.feasibility import (
    binding_constraint,
    evaluate,
    evaluate_tilt_torsion,
    margin_group,
    MARGIN_GROUPS,
    MARGIN_NAMES,
    margins_with_jacobian,
    tension_margins,
)
from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
from cable_hexapod_planner.model.robot import HexapodRobot, ModelError, WrenchEllipsoid
import numpy as np
import pytest

ROBOT1 = load_config(shipped_config_path('robot1_slice'))
ROBOT2 = load_config(shipped_config_path('robot2_sphere'))


def _sample_poses(cfg, n=20, seed=0):
    """Feasible poses near the config's queries (random perturbations kept if feasible)."""
    rng = np.random.default_rng(seed)
    p, tau = [], []
    for name in cfg.queries:
        p0, t0 = cfg.query_pose(name)
        for _ in range(n):
            pi, ti = p0 + rng.normal(scale=0.005, size=3), t0 + rng.normal(scale=0.05, size=3)
            if evaluate_tilt_torsion(cfg.robot, pi, ti).feasible:
                p.append(pi)
                tau.append(ti)
    return np.array(p), np.array(tau)


@pytest.mark.parametrize(
    'cfg, query, expected',
    [(ROBOT1, 'q_s', 0.0558), (ROBOT1, 'q_g', 0.0252),
     (ROBOT2, 'q1', 1.537), (ROBOT2, 'q2', 0.379), (ROBOT2, 'q3', 0.438)],
)
def test_paper_query_margins(cfg, query, expected):
    """Smallest tension margin at the paper's queries (E in SI with moments 1e10, g = 9.81)."""
    feas = evaluate_tilt_torsion(cfg.robot, *cfg.query_pose(query))
    assert feas.feasible
    digits = len(str(expected).split('.')[1])
    assert round(float(tension_margins(feas.margins).min()), digits) == expected


def test_paper_E_read_in_si_makes_the_slice_infeasible():
    """E = 1e4 I with moments in N m leaves no feasible pose on the Sec. V-A slice."""
    r = ROBOT1.robot
    literal = HexapodRobot(r.base_anchors, r.platform_anchors, r.length_min, r.length_max,
                           r.tension_min, r.tension_max,
                           WrenchEllipsoid(r.ellipsoid.center, 1e4 * np.eye(6),
                                           r.ellipsoid.load_point))
    phi, theta = np.meshgrid(np.linspace(-np.pi, np.pi, 120), np.linspace(0, np.pi, 60))
    tau = np.stack([phi, theta, np.full_like(phi, ROBOT1.constraint.torsion)], -1)
    feas = evaluate_tilt_torsion(literal, ROBOT1.constraint.position, tau)
    assert not feas.feasible.any()
    assert evaluate_tilt_torsion(r, ROBOT1.constraint.position, tau).feasible.any()


@pytest.mark.parametrize('cfg', [ROBOT1, ROBOT2])
def test_extreme_vectors_satisfy_eqs_5_to_7(cfg):
    p, tau = _sample_poses(cfg)
    rot = tilt_torsion_to_matrix(tau)
    feas = evaluate(cfg.robot, p, rot)
    e_o = cfg.robot.ellipsoid.matrix_in_base_frame(p, rot)
    b = np.swapaxes(feas.J, -1, -2) @ e_o @ feas.J
    v = feas.extreme_vectors
    bv = np.einsum('nij,nkj->nki', b, v)  # bv[n, k] = B v_k
    np.testing.assert_allclose(np.einsum('nki,nki->nk', v, bv), 1.0, rtol=1e-8)  # Eq. 5
    scale = np.linalg.norm(b, axis=(1, 2))[:, None] * np.linalg.norm(v, axis=2)
    off = bv * (1 - np.eye(6))
    assert np.all(np.abs(off).max(axis=2) < 1e-10 * scale)  # Eq. 6
    np.testing.assert_allclose(np.diagonal(v, axis1=1, axis2=2), feas.v)
    assert np.all(feas.v > 0)  # Eq. 7


@pytest.mark.parametrize('cfg', [ROBOT1, ROBOT2])
def test_boundary_of_K_maps_inside_f0_pm_v_and_attains_the_extremes(cfg):
    rng = np.random.default_rng(3)
    p, tau = cfg.query_pose(next(iter(cfg.queries)))
    rot = tilt_torsion_to_matrix(tau)
    feas = evaluate(cfg.robot, p, rot)
    w0, l_o = cfg.robot.ellipsoid.in_base_frame(p, rot)
    y = rng.normal(size=(6, 5000))
    y /= np.linalg.norm(y, axis=0)
    wrenches = w0[:, None] + l_o @ y  # on the boundary of K
    e_o = cfg.robot.ellipsoid.matrix_in_base_frame(p, rot)
    dw = wrenches - w0[:, None]
    np.testing.assert_allclose(np.einsum('in,ij,jn->n', dw, e_o, dw), 1.0, rtol=1e-8)
    f = np.linalg.solve(feas.J, wrenches)
    dev = np.abs(f - feas.f0[:, None])
    assert np.all(dev <= feas.v[:, None] * (1 + 1e-9))
    # the wrench w0 + J v_i lies on the boundary of K and gives tensions f0 + v_i
    for i in range(6):
        w_i = w0 + feas.J @ feas.extreme_vectors[i]
        assert (w_i - w0) @ e_o @ (w_i - w0) == pytest.approx(1.0, rel=1e-8)
        np.testing.assert_allclose(np.linalg.solve(feas.J, w_i)[i], feas.f0[i] + feas.v[i],
                                   rtol=1e-10)


def test_margins_are_the_four_groups():
    cfg = ROBOT2
    p, tau = _sample_poses(cfg, n=5)
    feas = evaluate_tilt_torsion(cfg.robot, p, tau)
    r = cfg.robot
    expected = {
        'tension_low': feas.f0 - feas.v - r.tension_min,
        'tension_high': r.tension_max - feas.f0 - feas.v,
        'length_low': feas.lengths - r.length_min,
        'length_high': r.length_max - feas.lengths,
    }
    for group in MARGIN_GROUPS:
        np.testing.assert_allclose(margin_group(feas.margins, group), expected[group])
    assert len(MARGIN_NAMES) == 24 and MARGIN_NAMES[6] == 'tension_high[1]'
    np.testing.assert_array_equal(feas.feasible, np.all(feas.margins > 0, axis=-1))
    name, value = binding_constraint(feas.margins[0], r)
    relative = feas.margins[0] / np.r_[[r.tension_max - r.tension_min] * 2,
                                       [r.length_max - r.length_min] * 2].ravel()
    assert (name == MARGIN_NAMES[int(np.argmin(relative))]
            and value == feas.margins[0][np.argmin(relative)])


def test_cable_geometry_and_jacobian_columns():
    cfg = ROBOT1
    p, tau = cfg.query_pose('q_s')
    rot = tilt_torsion_to_matrix(tau)
    feas = evaluate(cfg.robot, p, rot)
    a, b = cfg.robot.base_anchors, cfg.robot.platform_anchors
    for i in range(6):
        d = p + rot @ b[i] - a[i]
        np.testing.assert_allclose(feas.cable_vectors[i], d, atol=1e-15)
        assert feas.lengths[i] == pytest.approx(np.linalg.norm(d))
        np.testing.assert_allclose(feas.J[:, i], np.r_[d, np.cross(a[i], d)] / np.linalg.norm(d))
    np.testing.assert_allclose(feas.J @ feas.f0, cfg.robot.ellipsoid.in_base_frame(p, rot)[0],
                               atol=1e-12)
    assert feas.det_J == pytest.approx(np.linalg.det(feas.J))


def test_frame_transform_of_K():
    """A pure force f at p_m (frame F3) is the wrench [f; r x f] about O, r = p + R p_m."""
    force = np.array([0.3, -0.2, 1.0])
    pm = np.array([0.03, 0.014, -0.021])
    ell = WrenchEllipsoid(np.r_[force, 0, 0, 0], np.diag([1e4] * 3 + [1e10] * 3), pm)
    p, rot = np.array([0.01, -0.02, 0.35]), tilt_torsion_to_matrix([0.4, 0.9, -0.3])
    r = p + rot @ pm
    w0, l_o = ell.in_base_frame(p, rot)
    np.testing.assert_allclose(w0, np.r_[force, np.cross(r, force)], atol=1e-15)
    e_o = ell.matrix_in_base_frame(p, rot)
    np.testing.assert_allclose(np.linalg.inv(l_o @ l_o.T), e_o, rtol=1e-6,
                               atol=1e-6 * np.abs(e_o).max())
    # a pure moment perturbation is unchanged by the transport, a force one gains r x df
    df, dm = np.array([0.01, 0, 0]), np.array([0, 1e-5, 0])
    t = np.block([[np.eye(3), np.zeros((3, 3))], [np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]],
                                                            [-r[1], r[0], 0]]), np.eye(3)]])
    dw3 = np.r_[df, dm]
    assert dw3 @ ell.matrix @ dw3 == pytest.approx((t @ dw3) @ e_o @ (t @ dw3), rel=1e-9)
    # vectorised over poses
    w0s, l_os = ell.in_base_frame(np.stack([p, p]), np.stack([rot, rot]))
    np.testing.assert_allclose(w0s[1], w0)
    np.testing.assert_allclose(l_os[0], l_o)


def test_vectorised_matches_single_poses():
    cfg = ROBOT1
    phi, theta = np.meshgrid(np.linspace(-3, 3, 7), np.linspace(0, 3, 5))
    tau = np.stack([phi, theta, np.full_like(phi, cfg.constraint.torsion)], -1)
    batch = evaluate_tilt_torsion(cfg.robot, cfg.constraint.position, tau)
    assert batch.margins.shape == (5, 7, 24) and batch.extreme_vectors.shape == (5, 7, 6, 6)
    for idx in [(0, 0), (2, 3), (4, 6)]:
        single = evaluate_tilt_torsion(cfg.robot, cfg.constraint.position, tau[idx])
        np.testing.assert_allclose(single.margins, batch.margins[idx])
        assert single.feasible == batch.feasible[idx]


def test_singular_jacobian_is_infeasible_without_warnings():
    """Platform in the base plane: every u_i has u_z = 0, so J is singular."""
    cfg = ROBOT1
    p = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.35]])
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        feas = evaluate(cfg.robot, p, np.stack([np.eye(3)] * 2))
    assert list(feas.nonsingular) == [False, True]
    assert not feas.feasible[0]
    assert np.all(tension_margins(feas.margins[0]) == -np.inf)
    assert np.all(np.isfinite(feas.margins[1]))
    with pytest.raises(ModelError, match='singular'):
        margins_with_jacobian(cfg.robot, p[0], np.zeros(3))


@pytest.mark.parametrize('cfg', [ROBOT1, ROBOT2])
def test_margins_with_jacobian_matches_finite_differences(cfg):
    p, tau = _sample_poses(cfg, n=3, seed=5)
    h = 1e-6
    for pi, ti in zip(p, tau):
        margins, jac = margins_with_jacobian(cfg.robot, pi, ti)
        np.testing.assert_allclose(margins, evaluate_tilt_torsion(cfg.robot, pi, ti).margins,
                                   atol=1e-12)
        x = np.r_[pi, ti]
        fd = np.empty((24, 6))
        for k in range(6):
            e = np.zeros(6)
            e[k] = h
            plus = margins_with_jacobian(cfg.robot, (x + e)[:3], (x + e)[3:])[0]
            minus = margins_with_jacobian(cfg.robot, (x - e)[:3], (x - e)[3:])[0]
            fd[:, k] = (plus - minus) / (2 * h)
        np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max())
