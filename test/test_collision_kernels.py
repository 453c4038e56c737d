"""
The compiled cable distances (model/collision_kernels.py) against the numpy geometry.

Segment pairs with the degenerate cases of test_collision_geometry, every pair of cables of the
shipped robots (shared anchors trimmed) at random poses, and each cable's point beside its
platform anchor against a prism and a box body; the pose states and the motion bound against
their formulas in numpy.
"""
import dataclasses

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model import collision_geometry as geo
from cable_hexapod_planner.model import collision_kernels as kernels
from cable_hexapod_planner.model.collision import CollisionModel, make_platform
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from test_collision_geometry import _segments, RNG_SEED

ROBOTS = [load_config(shipped_config_path(n)).robot for n in ('robot1_slice', 'robot2_sphere')]


def _spread(robot, gap=0.004):
    """Robot 2 with its paired platform anchors ``gap`` apart (shared, but not one point)."""
    anchors = robot.platform_anchors.copy()
    anchors[1::2, 0] += gap
    return dataclasses.replace(robot, platform_anchors=anchors)


def test_segment_pairs_match_the_numpy_segment_distance_including_degenerate_cases():
    rng = np.random.default_rng(RNG_SEED)
    p0, p1, q0, q1 = _segments(rng, 400)
    expected = geo.segment_segment(p0, p1, q0, q1)[0]
    got = np.array([kernels.cable_cable(np.stack([a, c]), np.stack([b - a, d - c])[None],
                                        np.linalg.norm(np.stack([b - a, d - c]), axis=1)[None],
                                        np.array([0]), np.array([1]), np.array([False]),
                                        np.array([False]), 0.01)[0, 0]
                    for a, b, c, d in zip(p0, p1, q0, q1)])
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


def _cable_vectors(robot, p, rot):
    """Return the cables base anchor to tip (B, 6, 3)."""
    return p[:, None, :] + np.einsum('bij,kj->bki', rot, robot.platform_anchors) \
        - robot.base_anchors


def _poses(robot, rng, n):
    center, radius = robot.reach
    p = center + rng.uniform(-0.3, 0.3, (n, 3)) * radius
    return p, Rotation.from_rotvec(rng.normal(0.0, 0.4, (n, 3))).as_matrix()


@pytest.mark.parametrize('robot', ROBOTS, ids=['robot1', 'robot2'])
def test_every_pair_of_cables_matches_the_trimmed_numpy_segments(robot):
    """The pairs of cables that share an anchor are cut anchor_exclusion from it."""
    model = CollisionModel(robot, anchor_exclusion=0.01)
    rng = np.random.default_rng(3)
    p, rot = _poses(robot, rng, 500)
    vec = _cable_vectors(robot, p, rot)
    length = np.linalg.norm(vec, axis=-1)
    cut = 0.01 * vec / length[..., None]
    tip = robot.base_anchors + vec
    sb, sp = model.shared_base[:, None], model.shared_platform[:, None]
    ends = [(robot.base_anchors[k] + np.where(sb, cut[:, k], 0.0),
             tip[:, k] - np.where(sp, cut[:, k], 0.0)) for k in (model.pair_i, model.pair_j)]
    expected = geo.segment_segment(*ends[0], *ends[1])[0]
    got = kernels.cable_cable(robot.base_anchors, vec, length, model.pair_i, model.pair_j,
                              model.shared_base, model.shared_platform, 0.01)
    assert got.shape == (500, 15)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize('shape', ['prism', 'box'])
@pytest.mark.parametrize('robot', ROBOTS, ids=['robot1', 'robot2'])
def test_the_point_beside_each_platform_anchor_matches_the_numpy_body_distance(robot, shape):
    extent = 2.2 * np.abs(robot.platform_anchors).max()
    body = (make_platform(robot) if shape == 'prism' else
            make_platform(robot, 'box', size=[extent, extent, 0.01],
                          pose=[0.0, 0.0, float(robot.platform_anchors[0, 2]), 0.0, 0.0, 0.0,
                                1.0]))
    rng = np.random.default_rng(4)
    p, rot = _poses(robot, rng, 400)
    vec = _cable_vectors(robot, p, rot)
    length = np.linalg.norm(vec, axis=-1)
    anchors = (robot.platform_anchors - body.position) @ body.rotation
    for exclusion in (0.0, 0.004, 0.03):
        away = np.einsum('bji,bkj->bki', rot, vec / length[..., None]) @ body.rotation
        expected = body.point_distance(anchors - exclusion * away)
        got = kernels.beside_anchors(rot, vec, length, anchors, body.rotation, exclusion,
                                     body.prism)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)
    assert (got < 0.0).any() and (got > 0.0).any()   # points inside the body and outside


@pytest.mark.parametrize('robot', ROBOTS, ids=['robot1', 'robot2'])
def test_query_keeps_the_least_pair_and_the_least_cable_beside_its_anchor(robot):
    """The model's built-in kinds in one call: min and argmin of the kernels above, NaN kept."""
    model = CollisionModel(robot, anchor_exclusion=0.01)
    rng = np.random.default_rng(7)
    p, rot = _poses(robot, rng, 300)
    p[5] = np.nan
    report = model.query(p, rot)
    vec = _cable_vectors(robot, p, rot)
    length = np.linalg.norm(vec, axis=-1)
    r, body = model.cable_radius, model.platform
    pairs = kernels.cable_cable(robot.base_anchors, vec, length, model.pair_i, model.pair_j,
                                model.shared_base, model.shared_platform, 0.01) - 2.0 * r
    beside = kernels.beside_anchors(rot, vec, length,
                                    (robot.platform_anchors - body.position) @ body.rotation,
                                    body.rotation, 0.01, body.prism) - r
    shared = model.shared_base | model.shared_platform
    rows = np.arange(len(p))
    for kind, d, mask in ((0, pairs, ~shared), (1, pairs, shared), (2, beside, None)):
        if mask is not None and not mask.any():
            assert np.all(report.distance[:, kind] == np.inf)
            continue
        d = d if mask is None else np.where(mask, d, np.inf)
        k = np.argmin(d, axis=1)
        np.testing.assert_allclose(report.distance[:, kind], d[rows, k], rtol=1e-12, atol=1e-15)
        want = (np.stack([k, np.full_like(k, -1)], axis=1) if mask is None
                else np.stack([model.pair_i[k], model.pair_j[k]], axis=1))
        np.testing.assert_array_equal(report.pair[:, kind], want)
    assert np.isnan(report.distance[5, :2]).all() and not report.collision_free[5]
    assert report.collision_free.any() and not report.collision_free.all()


@pytest.mark.parametrize('robot', ROBOTS, ids=['robot1', 'robot2'])
def test_pose_state_matches_its_numpy_formulas(robot):
    """Lengths, the sines of the pairs' angles, their trimmed ends' distance, the reach."""
    model = CollisionModel(robot, anchor_exclusion=0.01)
    rng = np.random.default_rng(6)
    p, rot = _poses(robot, rng, 300)
    state = model.pose_state(p, rot)
    vec = _cable_vectors(robot, p, rot)
    length = np.linalg.norm(vec, axis=-1)
    u = vec / length[..., None]
    turn = u[:, model.pair_i] - u[:, model.pair_j]
    gap = np.where(model.shared_base[:, None], robot.base_anchors[model.pair_i]
                   - robot.base_anchors[model.pair_j],
                   np.einsum('bij,kj->bki', rot, robot.platform_anchors[model.pair_i]
                             - robot.platform_anchors[model.pair_j]))
    sign = np.where(model.shared_base, 1.0, -1.0)[:, None] * 0.01
    np.testing.assert_allclose(state.length, length, rtol=1e-13)
    np.testing.assert_allclose(state.sine, 0.5 * np.linalg.norm(turn, axis=-1), rtol=1e-12,
                               atol=1e-15)
    np.testing.assert_allclose(state.near, np.linalg.norm(gap + sign * turn, axis=-1),
                               rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(state.reach, np.linalg.norm(
        robot.base_anchors - p[:, None, :], axis=-1).max(axis=1), rtol=1e-13)
    one = model.pose_state(p[0], rot[0])       # a single pose keeps its shape
    assert one.length.shape == (6,) and one.sine.shape == (15,) and np.ndim(one.reach) == 0
    np.testing.assert_allclose(one.near, state.near[0], rtol=1e-14)


def _motion_bound_numpy(model, dp, theta, s0, s1):
    """Return the bound of CollisionModel.motion_bound in numpy, term by term (its docstring)."""
    tip_move = dp[..., None] + theta[..., None] * np.linalg.norm(model.anchors, axis=1)
    shortest = np.minimum(s0.length, s1.length) - 0.5 * tip_move
    turn = np.where(shortest > 0.0, tip_move / np.where(shortest > 0.0, shortest, 1.0), np.inf)
    ell, i, j = model.anchor_exclusion, model.pair_i, model.pair_j
    shared = model.shared_base | model.shared_platform
    gap = np.where(model.shared_base, np.linalg.norm(model.base[i] - model.base[j], axis=1),
                   np.linalg.norm(model.anchors[i] - model.anchors[j], axis=1))
    sine = np.minimum(s0.sine, s1.sine)
    eps = np.maximum(turn[..., i], turn[..., j])
    reach = np.maximum(2.0 * ell, (np.maximum(s0.near, s1.near) + gap)
                       / np.where(sine > 0.0, sine, 1.0))
    with np.errstate(invalid='ignore'):
        rays = np.where(sine > eps, reach * eps + np.where(model.shared_base, 0.0,
                                                           theta[..., None] * gap), np.inf)
    both = tip_move[..., i] + tip_move[..., j]
    out = np.empty(dp.shape + (5,))
    out[..., 0] = np.max(np.where(shared, 0.0, both), axis=-1)
    out[..., 1] = np.max(np.where(shared, np.minimum(rays, both + ell * (turn[..., i]
                                                                         + turn[..., j])), 0.0),
                         axis=-1)
    beside = ell * (turn + theta[..., None])
    on = model._anchor_in_body
    loose = np.maximum(dp + theta * (s0.reach + dp), np.max(beside, axis=-1))
    out[..., 2] = np.max(beside, axis=-1) if np.all(on) else loose
    out[..., 3] = np.max(np.maximum(tip_move, ell * turn), axis=-1)
    out[..., 4] = dp + theta * model._body_radius
    return out


def _without_rays(model, dp, theta, s0, s1):
    """Return the shared-anchor bound without the rays: the cables. own (both + ell turns)."""
    tip = dp[:, None] + theta[:, None] * np.linalg.norm(model.anchors, axis=1)
    turn = tip / (np.minimum(s0.length, s1.length) - 0.5 * tip)
    i, j = model.pair_i, model.pair_j
    value = tip[:, i] + tip[:, j] + model.anchor_exclusion * (turn[:, i] + turn[:, j])
    shared = model.shared_base | model.shared_platform
    return np.max(np.where(shared, value, 0.0), axis=1)


@pytest.mark.parametrize('body', ['prism', 'box below the anchors'])
@pytest.mark.parametrize('robot', ROBOTS + [_spread(ROBOTS[1])],
                         ids=['robot1', 'robot2', 'robot2 spread'])
def test_motion_bound_matches_its_numpy_formulas(robot, body):
    extent = 2.2 * np.abs(robot.platform_anchors).max()
    platform = (make_platform(robot) if body == 'prism' else
                make_platform(robot, 'box', size=[extent, extent, 0.01],
                              pose=[0.0, 0.0, float(robot.platform_anchors[0, 2]) - 0.03, 0.0,
                                    0.0, 0.0, 1.0]))
    model = CollisionModel(robot, anchor_exclusion=0.01, platform=platform)
    assert np.all(model._anchor_in_body) == (body == 'prism')
    rng = np.random.default_rng(8)
    p0, r0 = _poses(robot, rng, 300)
    size = np.geomspace(1e-6, 0.3, 300)[:, None]       # from tiny motions to long ones
    p1 = p0 + rng.normal(0.0, 1.0, p0.shape) * size
    r1 = Rotation.from_rotvec(rng.normal(0.0, 1.0, (300, 3)) * size).as_matrix() @ r0
    got = model.motion_bound(p0, r0, p1, r1)
    s0, s1 = model.pose_state(p0, r0), model.pose_state(p1, r1)
    dp = np.linalg.norm(p1 - p0, axis=1)
    theta = np.linalg.norm(Rotation.from_matrix(r1 @ np.swapaxes(r0, 1, 2)).as_rotvec(), axis=1)
    expected = _motion_bound_numpy(model, dp, theta, s0, s1)
    assert np.isinf(got[:, 1]).any() and np.isfinite(got[:, 1]).any()   # rays: long, short
    assert np.any(np.isfinite(got[:, 1]) & (got[:, 1] < _without_rays(model, dp, theta, s0, s1)))
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-15)
    one = model.motion_bound(p0[0], r0[0], p1[0], r1[0])
    np.testing.assert_allclose(one, expected[0], rtol=1e-9)
