"""
The shipped obstacle example, config/robot2_obstacles.yaml (Robot 2 on the sphere of Eq. 16).

Today's wrench-feasible q2 -> q3 path drives cable 1 through the probe; the collision-aware
planner goes round it.  q4 is walled off by the lamp: no path, which an independent grid of the
collision-free C-space confirms.
"""
from dataclasses import replace
import functools

from cable_hexapod_planner.cli import main as cli
from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.collision import KINDS
from cable_hexapod_planner.model.cspace import (COLLISION_CABLES, COLLISION_OBSTACLE,
                                                COLLISION_PLATFORM, compute_map, FEASIBLE)
from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning import planner as planner_module
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.status import PlanStatus
import numpy as np
import pytest
from scipy import ndimage

PLAIN = load_config(shipped_config_path('robot2_sphere'))
SCENE = load_config(shipped_config_path('robot2_obstacles'))


def _plan(config, start, goal, strategy='astar', **more):
    settings = PlannerSettings.from_mapping({**config.planner, 'strategy': strategy, **more})
    planner = Planner(config.robot, config.constraint, settings, collision=config.collision)
    return planner.plan(ConstraintParams(config.queries[start]),
                        ConstraintParams(config.queries[goal]))


def _sphere_distances(config, path, samples=400):
    """Return, per obstacle sphere, the least distance of the cables' axes, by dense sampling."""
    s = np.linspace(0.0, 1.0, samples)[None, :, None]
    out = {}
    for ob in config.collision.obstacles:
        if ob.shape_type != 'sphere':
            continue
        least = np.inf
        for p, rot in zip(path.positions, path.rotations):
            tips = p + config.robot.platform_anchors @ rot.T
            base = config.robot.base_anchors[:, None, :]
            points = base + s * (tips[:, None, :] - base)
            least = min(least, np.linalg.norm(points - ob.position, axis=-1).min() - ob.radius)
        out[ob.name] = least
    return out


@pytest.fixture(scope='module')
def old_path():
    result = _plan(PLAIN, 'q2', 'q3')
    assert result.status is PlanStatus.FOUND
    return result


def test_the_old_path_drives_cable_1_through_the_probe(old_path):
    report = SCENE.collision.query(old_path.path.positions, old_path.path.rotations)
    hits = ~report.collision_free
    assert hits.any()
    assert all(report.describe(int(k)).startswith('cable_obstacle: cable 1 and probe ')
               for k in np.flatnonzero(hits))
    near = _sphere_distances(SCENE, old_path.path)['probe']
    assert near < SCENE.collision.cable_radius       # an axis inside the probe: a real crossing


@pytest.mark.parametrize('strategy', ['astar', 'gbf'])
def test_the_collision_aware_planner_goes_round_the_probe(old_path, strategy):
    result = _plan(SCENE, 'q2', 'q3', strategy)
    assert result.status is PlanStatus.FOUND, result.message
    path = result.path
    clearance = SCENE.collision.cable_radius + SCENE.collision.clearance
    dense = _sphere_distances(SCENE, path)
    assert all(d > clearance - 1e-4 for d in dense.values()), dense
    assert result.stats['min_obstacle_distance'] > SCENE.collision.clearance
    assert result.stats['closest_pair'].startswith('cable_obstacle: cable 1 and probe')
    # round it, higher on the sphere: alpha2 rises well above the old path's
    assert path.params[:, 1].max() > old_path.path.params[:, 1].max() + 0.15
    assert result.cost > old_path.cost


def _plan_spied(monkeypatch, start, goal, strategy, always_check=False):
    """Plan on the scene; return the result, each smoothing's check_collisions, the checks made."""
    rounds, checks = [], []
    shortcut, check_motion = planner_module.shortcut, planner_module.check_motion

    def spy_shortcut(legs, connect, cost, screen=None):
        rounds.append(connect.keywords['check_collisions'])
        if always_check:
            connect = functools.partial(connect, check_collisions=True)
        return shortcut(legs, connect, cost, screen)

    def spy_check(*args, **kwargs):
        report = check_motion(*args, **kwargs)
        checks.append(report.ok)
        return report

    monkeypatch.setattr(planner_module, 'shortcut', spy_shortcut)
    monkeypatch.setattr(planner_module, 'check_motion', spy_check)
    result = _plan(SCENE, start, goal, strategy)
    monkeypatch.undo()
    return result, rounds, checks


@pytest.mark.parametrize('start, goal, strategy, collides', [('q3', 'q1', 'gbf', True),
                                                             ('q2', 'q3', 'astar', False)])
def test_shortcuts_are_checked_for_collisions_by_the_verification_then_one_by_one(
        monkeypatch, start, goal, strategy, collides):
    """
    Smoothing first leaves collisions to the verification of the whole path.

    Where a shortcut of it collides (GBF q3 -> q1 passes cable 1 within 1.87 mm of the probe),
    the path is smoothed again with each shortcut checked, and is then the path that checking
    every shortcut gives; where none does, one smoothing with no check of its own gives it.
    """
    result, rounds, checks = _plan_spied(monkeypatch, start, goal, strategy)
    reference, _, reference_checks = _plan_spied(monkeypatch, start, goal, strategy, True)
    assert result.status is PlanStatus.FOUND and result.stats['smoothed'], result.message
    assert rounds == ([False, True] if collides else [False])
    assert (False in checks) is collides and (False in reference_checks) is collides
    assert len(checks) == (len(reference_checks) if collides else 0) and reference_checks
    assert np.array_equal(result.path.cable_lengths, reference.path.cable_lengths)
    assert result.cost == reference.cost
    report = SCENE.collision.query(result.path.positions, result.path.rotations)
    assert report.collision_free.all()


def test_no_smoothing_is_no_smoothing_with_a_collision_model_too(monkeypatch):
    """planner.smoothing false returns the legs as the atlas drew them, the scene or not."""
    monkeypatch.setattr(planner_module, 'shortcut', lambda *args: pytest.fail('smoothed'))
    result = _plan(SCENE, 'q3', 'q1', 'gbf', smoothing=False)
    assert result.status is PlanStatus.FOUND and not result.stats['smoothed']


def _components(cmap, sign):
    """Return the labels of the 8-connected components of free cells of one det J sign."""
    free = (cmap.classes == FEASIBLE) & (np.sign(cmap.det_J) == sign)
    labels, _ = ndimage.label(free, structure=np.ones((3, 3)))
    if cmap.periodic[0]:          # join components across the seam alpha1 = -pi / pi
        for row in range(labels.shape[0]):
            for dr in (-1, 0, 1):
                other = row + dr
                if not 0 <= other < labels.shape[0]:
                    continue
                a, b = labels[row, -1], labels[other, 0]
                if a and b and a != b:
                    labels[labels == b] = a
    return labels


def test_q4_is_walled_off_no_path_as_the_grid_says():
    result = _plan(SCENE, 'q1', 'q4')
    assert result.status is PlanStatus.NO_PATH, result.message
    assert 'exhausted' in result.message
    # without the obstacles q4 is reachable
    assert _plan(replace(PLAIN, queries=SCENE.queries), 'q1', 'q4',
                 'gbf').status is PlanStatus.FOUND
    cmap = compute_map(SCENE.robot, SCENE.constraint, 720, 360, collision=SCENE.collision)
    cell = {name: cmap.cell_of(q) for name, q in SCENE.queries.items()}
    sign = np.sign(cmap.det_J[cell['q1']])
    labels = _components(cmap, sign)
    assert labels[cell['q1']] and labels[cell['q4']]
    assert labels[cell['q4']] != labels[cell['q1']]
    assert labels[cell['q2']] == labels[cell['q3']] == labels[cell['q1']]
    plain = _components(compute_map(SCENE.robot, SCENE.constraint, 720, 360,
                                    collision=PLAIN.collision), sign)
    assert plain[cell['q4']] == plain[cell['q1']]     # it is the lamp that walls q4 off


def test_the_map_has_collision_classes_where_the_model_says_so():
    cmap = compute_map(SCENE.robot, SCENE.constraint, 90, 45, collision=SCENE.collision)
    counts = cmap.counts()
    assert counts['collision: obstacle'] > 0 and counts['collision: cables'] > 0
    lam = np.stack(np.meshgrid(cmap.x, cmap.y), axis=-1).reshape(-1, 2)
    p, tau = SCENE.constraint.pose(lam)
    report = SCENE.collision.query(p, tilt_torsion_to_matrix(tau))
    classes = cmap.classes.ravel()
    wrench_feasible = np.isin(classes, [FEASIBLE, COLLISION_CABLES, COLLISION_PLATFORM,
                                        COLLISION_OBSTACLE])
    np.testing.assert_array_equal(classes[wrench_feasible] == FEASIBLE,
                                  report.collision_free[wrench_feasible])
    obstacle = classes == COLLISION_OBSTACLE
    assert np.all(np.isin(report.binding[obstacle], [KINDS.index('cable_obstacle'),
                                                     KINDS.index('platform_obstacle')]))


def test_the_map_command_draws_the_collision_class(tmp_path):
    out = tmp_path / 'map.png'
    code = cli.main(['map', '--config', str(shipped_config_path('robot2_obstacles')),
                     '--resolution', '60', '--query', 'q2', 'q3', '--straight', '--out',
                     str(out)])
    assert code == 0 and out.stat().st_size > 10_000
