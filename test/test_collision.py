"""
The collision model on the shipped robots.

Symmetric poses with known answers, an independent dense check of planned paths, pruning,
obstacles and the validation of every parameter.
"""

import json
from pathlib import Path
import subprocess
import sys

from cable_hexapod_planner.cli.plan import planner_for
from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model import collision_geometry as geo
from cable_hexapod_planner.model.collision import (CollisionModel, KINDS, make_obstacle,
                                                   make_platform)
from cable_hexapod_planner.model.collision_parameters import collision_from_parameters
from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.model.robot import HexapodRobot, ModelError
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
SEED = 1234


@pytest.fixture(scope='module')
def robot1():
    return load_config(shipped_config_path('robot1_slice.yaml'))


@pytest.fixture(scope='module')
def robot2():
    return load_config(shipped_config_path('robot2_sphere.yaml'))


def _query_poses(config):
    lams = np.array(list(config.queries.values()))
    p, tau = config.constraint.pose(lams)
    return p, tilt_torsion_to_matrix(tau)


@pytest.mark.parametrize('name', ['robot1_slice', 'robot2_sphere'])
def test_shipped_queries_are_collision_free_with_the_defaults(name):
    config = load_config(shipped_config_path(name))
    model = CollisionModel(config.robot)
    report = model.query(*_query_poses(config))
    assert np.all(report.collision_free), [report.describe(b) for b in range(len(report.margin))]
    # cables of distinct anchors stay centimetres apart; nothing is checked against obstacles
    assert np.all(report.kind('cable_cable') > 0.04)
    assert np.all(np.isinf(report.kind('cable_obstacle')))


def test_shared_anchor_pairs_are_the_coincident_ones(robot1, robot2):
    m1 = CollisionModel(robot1.robot)
    pairs1 = {(i + 1, j + 1) for i, j, a, b in zip(m1.pair_i, m1.pair_j, m1.shared_base,
                                                   m1.shared_platform) if a or b}
    assert pairs1 == {(1, 6), (2, 3), (4, 5), (1, 2), (3, 4), (5, 6)}
    m2 = CollisionModel(robot2.robot)  # A1/A6, A2/A3, A4/A5 4.25 mm apart: one exit each
    base2 = {(i + 1, j + 1) for i, j, a in zip(m2.pair_i, m2.pair_j, m2.shared_base) if a}
    assert base2 == {(1, 6), (2, 3), (4, 5)}
    plat2 = {(i + 1, j + 1) for i, j, a in zip(m2.pair_i, m2.pair_j, m2.shared_platform) if a}
    assert plat2 == {(1, 2), (3, 4), (5, 6)}
    # with a 3 mm exclusion those exits are separate anchors closer than the threshold
    with pytest.raises(ModelError, match=r'cables 1 and 6 leave base anchors 4.2\d mm apart'):
        CollisionModel(robot2.robot, anchor_exclusion=0.003, clearance=0.004)
    CollisionModel(robot2.robot, anchor_exclusion=0.003, clearance=0.003)  # 4 mm < 4.25 mm


def _symmetric_robot1(config):
    """Robot 1 with its anchors exactly on 120-degree orbits (the YAML rounds them to 10 um)."""
    rb, rp = 0.23094, 0.11547
    ang_a = np.radians([210, 330, 330, 90, 90, 210])
    ang_b = np.radians([270, 270, 30, 30, 150, 150])
    base = np.column_stack([rb * np.cos(ang_a), rb * np.sin(ang_a), np.zeros(6)])
    plat = np.column_stack([rp * np.cos(ang_b), rp * np.sin(ang_b), np.zeros(6)])
    r = config.robot
    return HexapodRobot(base, plat, r.length_min, r.length_max, r.tension_min, r.tension_max,
                        r.ellipsoid, name='robot1_symmetric')


def test_symmetric_pose_of_robot1_has_equal_and_known_shared_anchor_distances(robot1):
    """
    Robot 1 on its axis with R = Rz(sigma) is symmetric under 120 degree turns.

    They map pairs of cables onto pairs: distances come in threes.  At sigma = 0 the cables of a
    shared base anchor are mirror images, their trimmed ends 2 l sin(gamma / 2) apart (gamma
    the angle between the cables).
    """
    robot = _symmetric_robot1(robot1)
    ell, r = 0.01, 0.0005
    model = CollisionModel(robot, cable_radius=r, anchor_exclusion=ell)
    p = np.array([0.0, 0.0, 0.35])
    report = model.query(p, np.eye(3))
    u4 = robot.platform_anchors[3] + p - robot.base_anchors[3]
    u5 = robot.platform_anchors[4] + p - robot.base_anchors[4]
    gamma = np.arccos(u4 @ u5 / np.linalg.norm(u4) / np.linalg.norm(u5))
    assert report.kind('shared_anchor') == pytest.approx(2 * ell * np.sin(gamma / 2) - 2 * r,
                                                         abs=1e-12)
    for sigma in (0.0, 0.4, -1.1):
        rot = tilt_torsion_to_matrix(np.array([0.0, 0.0, sigma]))
        d = model._cable_cable(*_cables(robot, p, rot))[0]
        for group in (model.shared_base, model.shared_platform,
                      ~(model.shared_base | model.shared_platform)):
            values = np.sort(d[group]).reshape(-1, 3)
            np.testing.assert_allclose(values, values[:, :1] * np.ones(3), atol=1e-12)
        platform = model._cable_platform(p[None], rot[None], *_cables(robot, p, rot))[0]
        np.testing.assert_allclose(np.sort(platform).reshape(-1, 3)[:, 1:],
                                   np.sort(platform).reshape(-1, 3)[:, :1] * np.ones(2),
                                   atol=1e-12)


def _cables(robot, p, rot):
    tip = p + robot.platform_anchors @ rot.T
    vec = (tip - robot.base_anchors)[None]
    return vec, np.linalg.norm(vec, axis=-1)


def test_cable_straight_up_from_a_box_body_clears_it_by_the_excluded_length(robot2):
    """
    A cable leaving a box body along its face normal clears it by anchor_exclusion.

    The body's top face holds anchor 1: the checked part starts anchor_exclusion above the face.
    """
    robot = robot2.robot
    b1 = robot.platform_anchors[0]
    body = make_platform(robot, 'box', pose=[b1[0], b1[1] + 0.02, 0.01, 0, 0, 0, 1],
                         size=[0.05, 0.05, 0.02])
    model = CollisionModel(robot, platform=body, cable_cable=False)
    p = robot.base_anchors[0] - b1 + [0.0, 0.0, 0.4]  # cable 1 vertical, platform level
    d = model._cable_platform(p[None], np.eye(3)[None], *_cables(robot, p, np.eye(3)))
    assert d[0, 0] == pytest.approx(model.anchor_exclusion, abs=1e-12)


def _dense_check(model, robot, p, rot, n=400):
    """Independent surface distances by sampling every cable at n points (B, 5)."""
    r, ell = model.cable_radius, model.anchor_exclusion
    out = np.full((len(p), 5), np.inf)
    s = np.linspace(0.0, 1.0, n)
    for b in range(len(p)):
        tip = p[b] + robot.platform_anchors @ rot[b].T
        vec = tip - robot.base_anchors
        length = np.linalg.norm(vec, axis=1)
        pts = robot.base_anchors[:, None] + s[None, :, None] * vec[:, None]
        from_base = s[None, :] * length[:, None]
        from_tip = (1 - s[None, :]) * length[:, None]
        for i, j, sb, sp in zip(model.pair_i, model.pair_j, model.shared_base,
                                model.shared_platform):
            keep_i = (~sb | (from_base[i] >= ell)) & (~sp | (from_tip[i] >= ell))
            keep_j = (~sb | (from_base[j] >= ell)) & (~sp | (from_tip[j] >= ell))
            d = np.linalg.norm(pts[i][keep_i, None] - pts[j][None, keep_j], axis=-1).min()
            k = 1 if (sb or sp) else 0
            out[b, k] = min(out[b, k], d - 2 * r)
        local = (pts - p[b]) @ rot[b]
        for i in range(6):
            keep = from_tip[i] >= ell
            out[b, 2] = min(out[b, 2], model.platform.point_distance(local[i][keep]).min() - r)
    return out, np.max(length) / (n - 1)


def test_planned_path_is_collision_free_by_an_independent_dense_check(robot2):
    planner, start, goal = planner_for(robot2, None, {'strategy': 'gbf'},
                                       robot2.queries['q2'], robot2.queries['q3'])
    result = planner.plan(ConstraintParams(start), ConstraintParams(goal))
    assert result.path is not None
    path = result.path
    model = CollisionModel(robot2.robot)
    report = model.query(path.positions, path.rotations)
    assert np.all(report.collision_free)
    idx = np.arange(0, len(path), 10)
    dense, step = _dense_check(model, robot2.robot, path.positions[idx], path.rotations[idx])
    assert np.all(dense[:, :3] > model.thresholds[:3])
    got = report.distance[idx, :3]
    assert np.all(got <= dense[:, :3] + 1e-9)      # never above what the samples show
    assert np.all(got >= dense[:, :3] - step)      # nor below by more than their spacing


def _scene(robot):
    """
    Return obstacles close to robot 2's workspace.

    The workpiece sphere, the floor, a table under the sphere, a column and a wall crossing the
    cables' region.
    """
    return [
        make_obstacle('workpiece', 'sphere', pose=[0, 0, 0.306, 0, 0, 0, 1], radius=0.1),
        make_obstacle('floor', 'halfspace', pose=[0, 0, 0.42, 0, 0, 0, 1], normal=[0, 0, -1]),
        make_obstacle('table', 'box', pose=[0, 0, 0.41, 0, 0, 0.3826834, 0.9238795],
                      size=[0.3, 0.3, 0.01]),
        make_obstacle('column', 'cylinder', pose=[0.12, 0.1, 0.15, 0.2588190, 0, 0, 0.9659258],
                      radius=0.02, length=0.25),
        make_obstacle('post', 'box', pose=[-0.1, 0.05, 0.12, 0, 0, 0, 1],
                      size=[0.02, 0.02, 0.2]),
    ]


def _random_poses(config, n, rng):
    lam = np.column_stack([rng.uniform(0, 2 * np.pi, n), rng.uniform(0.3, 1.5, n)])
    p, tau = config.constraint.pose(lam)
    p = p + rng.normal(size=p.shape) * 0.03
    return p, tilt_torsion_to_matrix(tau + rng.normal(size=tau.shape) * 0.2)


def test_pruning_does_not_change_the_least_distances(robot2):
    rng = np.random.default_rng(SEED)
    model = CollisionModel(robot2.robot, obstacles=_scene(robot2.robot))
    p, rot = _random_poses(robot2, 300, rng)
    fast, full = model.query(p, rot), model.query(p, rot, prune=False)
    clear = full.distance > 0  # overlapping bodies report a lower bound, pruning may differ
    np.testing.assert_allclose(fast.distance[clear], full.distance[clear], atol=1e-12)
    np.testing.assert_array_equal(fast.collision_free, full.collision_free)
    assert 0.05 < np.mean(fast.collision_free) < 0.95  # the scene is close enough to matter
    hits = set(fast.binding[~fast.collision_free].tolist())
    assert {KINDS.index('cable_obstacle'), KINDS.index('platform_obstacle')} <= hits


def test_obstacle_distances_match_dense_sampling(robot2):
    rng = np.random.default_rng(SEED + 1)
    robot = robot2.robot
    model = CollisionModel(robot, obstacles=_scene(robot))
    p, rot = _random_poses(robot2, 60, rng)
    rep = model.query(p, rot, prune=False)
    s = np.linspace(0, 1, 2001)
    body = model.platform.prism
    body_pts = _body_points(body)
    for b in range(len(p)):
        tip = p[b] + robot.platform_anchors @ rot[b].T
        cab = robot.base_anchors[:, None] + s[None, :, None] * (tip - robot.base_anchors)[:, None]
        world_body = p[b] + body_pts @ rot[b].T
        cab_best, body_best = np.inf, np.inf
        for ob in model.obstacles:
            cab_best = min(cab_best, _point_sd(ob, cab).min())
            body_best = min(body_best, _point_sd(ob, world_body).min())
        got_c = rep.kind('cable_obstacle')[b] + model.cable_radius
        got_b = rep.kind('platform_obstacle')[b]
        assert got_c <= cab_best + 1e-9 and got_c >= cab_best - 0.6 / 2000
        if body_best > 1e-3:
            assert 0 < got_b <= body_best + 1e-9 and got_b >= body_best - 2e-3
        elif body_best < -1e-3:
            assert got_b < 0


def _body_points(prism, n=25):
    lo = np.append(prism.polygon.min(axis=0), prism.z0)
    hi = np.append(prism.polygon.max(axis=0), prism.z1)
    grid = np.stack(np.meshgrid(*[np.linspace(lo[k], hi[k], n) for k in range(3)]), -1)
    grid = grid.reshape(-1, 3)
    return np.concatenate([grid[geo.point_prism(grid, prism) <= 0], prism.vertices])


def _point_sd(ob, x):
    return CollisionModel._point_sd(ob, (x - ob.position) @ ob.rotation)


def test_closest_pair_is_reported(robot2):
    robot = robot2.robot
    p, tau = robot2.constraint.pose(robot2.queries['q1'])
    rot = tilt_torsion_to_matrix(tau)
    tip = p + robot.platform_anchors[2] @ rot.T
    mid = 0.5 * (robot.base_anchors[2] + tip)
    side = np.cross(tip - robot.base_anchors[2], [0, 0, 1.0])
    side /= np.linalg.norm(side)
    ball = make_obstacle('ball', 'sphere', pose=list(mid + 0.013 * side) + [0, 0, 0, 1],
                         radius=0.01)
    model = CollisionModel(robot, obstacles=[ball])
    rep = model.query(p[None], rot[None])
    assert rep.kind('cable_obstacle')[0] == pytest.approx(0.013 - 0.01 - 0.0005, abs=1e-12)
    assert tuple(rep.pair[0, KINDS.index('cable_obstacle')]) == (2, 0)
    assert rep.describe(0) == ('cable_obstacle: cable 3 and ball 2.50 mm apart '
                               '(needs > 2.00 mm)')
    assert rep.collision_free[0]
    floor = make_obstacle('floor', 'halfspace', pose=[0, 0, 0.3, 0, 0, 0, 1], normal=[0, 0, -1])
    rep = CollisionModel(robot, obstacles=[floor]).query(p, np.eye(3))
    assert rep.kind('platform_obstacle') == pytest.approx(0.3 - p[2] - 0.005, abs=1e-12)


def _params(**extra):
    base = {'collision.cable_radius': 0.0005, 'collision.clearance': 0.002,
            'collision.obstacles': ['table'], 'collision.table.type': 'box',
            'collision.table.pose': [0, 0, 0.6, 0, 0, 0, 1],
            'collision.table.size': [0.5, 0.5, 0.02]}
    base.update(extra)
    return {k: v for k, v in base.items() if v is not None}


def test_parameters_build_the_model(robot2, tmp_path):
    obj = tmp_path / 'tri.obj'
    obj.write_text('v 1 1 0\nv 1.2 1 0\nv 1 1.2 0\nf 1 2 3\n')
    params = _params(**{'collision.obstacles': ['table', 'frame'],
                        'collision.frame.type': 'mesh', 'collision.frame.file': 'tri.obj',
                        'collision.frame.pose': [0, 0, 0, 0, 0, 0, 1],
                        'collision.platform.type': 'prism',
                        'collision.platform.thickness': 0.004})
    model = collision_from_parameters(robot2.robot, params, base_dir=tmp_path)
    assert model.obstacle_names == ('table', 'frame')
    assert model.platform.prism.z1 == pytest.approx(0.004)
    assert model.query(*_query_poses(robot2)).collision_free.all()


@pytest.mark.parametrize('extra, message', [
    ({'collision.table.type': 'cylinder', 'collision.table.size': None,
      'collision.table.radius': -1, 'collision.table.length': 0.1},
     'collision.table.radius must be in (0, 100], got -1'),
    ({'collision.table.pose': [0, 0, 0.6, 0, 0, 0, 2]},
     'collision.table.pose: quaternion is not unit'),
    ({'collision.table.pose': [0, 0, 0.6]}, 'collision.table.pose must have 7 numbers, got 3'),
    ({'collision.table.size': [0.5, 0, 0.02]}, 'collision.table.size must be > 0'),
    ({'collision.table.type': 'cone'}, "collision.table.type must be one of 'box', 'sphere'"),
    ({'collision.table.radius': 0.3}, 'collision.table.radius is not a parameter of a box'),
    ({'collision.table.size': None}, 'collision.table.size is required for a box'),
    ({'collision.tabel.size': [1, 1, 1]}, "collision.tabel.size: 'tabel' is not listed in"),
    ({'collision.cable_radius': -0.001}, 'collision.cable_radius must be in (0, 0.1], got -0.001'),
    ({'collision.clearance': float('nan')}, 'collision.clearance must be in [0, 1], got nan'),
    ({'collision.clearence': 0.01}, 'collision.clearence: unknown parameter'),
    ({'collision.table.type': 'halfspace', 'collision.table.size': None,
      'collision.table.normal': [0, 0, 0]}, 'collision.table.normal must be a non-zero vector'),
    ({'collision.table.type': 'mesh', 'collision.table.size': None,
      'collision.table.file': '/nonexistent/frame.stl'},
     'collision.table.file: no such mesh file /nonexistent/frame.stl'),
    ({'collision.obstacles': ['table', 'table']}, 'collision.obstacles must be distinct'),
    ({'collision.obstacles': ['clearance']}, "invalid obstacle name 'clearance'"),
    ({'collision.table.pose': [0, 0, 0.0, 0, 0, 0, 1]},
     'collision.table: base anchor 1 is -10 mm from it, so cable 1 collides at every pose'),
    ({'collision.anchor_exclusion': 0.15},
     'collision.anchor_exclusion must be < half the shortest cable'),
    ({'collision.platform.type': 'box', 'collision.platform.size': [0.4, 0.4, 0.1]},
     'collision.platform: platform anchor 1 lies'),
    ({'collision.platform.thickness': 0.0},
     'collision.platform.thickness must be in (0, 1], got 0'),
    ({'collision.platform.type': 'disc'}, "collision.platform.type must be one of 'prism'"),
    ({'collision.cable_cable': 'yes'}, 'collision.cable_cable must be true or false'),
])
def test_bad_parameters_are_rejected_with_their_reason(robot2, extra, message):
    with pytest.raises(ModelError) as info:
        collision_from_parameters(robot2.robot, _params(**extra))
    assert message in str(info.value)
    assert '\n' not in str(info.value)


def test_base_structure_excludes_the_winch_exits(robot2):
    """
    A frame plate holding the base anchors collides at every pose unless it is base_structure.

    The base structure's contact near each exit is not a collision.
    """
    plate = {'pose': [0, 0, -0.005, 0, 0, 0, 1], 'size': [0.8, 0.8, 0.01]}
    with pytest.raises(ModelError, match='set base_structure'):
        CollisionModel(robot2.robot, obstacles=[make_obstacle('frame', 'box', **plate)])
    frame = make_obstacle('frame', 'box', base_structure=True, **plate)
    rep = CollisionModel(robot2.robot, obstacles=[frame]).query(*_query_poses(robot2))
    assert np.all(rep.collision_free)
    assert np.all(rep.kind('cable_obstacle') < 0.01)  # measured beyond the 10 mm exit


def test_coal_is_loaded_only_with_a_mesh():
    """Primitive obstacles and the self-collision checks run without the collision library."""
    code = ('import sys\n'
            'from cable_hexapod_planner.files.params_file import load_config, '
            'shipped_config_path\n'
            'from cable_hexapod_planner.model.collision import CollisionModel, make_obstacle\n'
            "robot = load_config(shipped_config_path('robot2_sphere')).robot\n"
            "box = make_obstacle('box', 'box', pose=[0, 0, 0.7, 0, 0, 0, 1], size=[1, 1, 0.2])\n"
            'CollisionModel(robot, obstacles=[box]).query([0, 0, 0.3], [[1, 0, 0], [0, 1, 0], '
            '[0, 0, 1]])\n'
            "assert 'coal' not in sys.modules\n")
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_report_describes_and_serialises(robot1):
    model = CollisionModel(robot1.robot)
    rep = model.query(*_query_poses(robot1))
    lines = [rep.describe(b) for b in range(len(rep.margin))]
    assert all(line.split(':')[0] in KINDS for line in lines)
    assert 'nothing checked' in rep.describe(0, 'cable_obstacle')
    json.dumps({'margin': rep.margin.tolist()})
