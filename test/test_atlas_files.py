"""
Atlas files from the command line and in the node: plan --save-atlas, --atlas-file, cover.

The file is the kept atlas of another process: a query in it is answered with no new chart, a
file built for something else is refused with its one-line reason (exit code 2 at start, a
refused parameter change at runtime), and ``cover`` charts a whole component so that every
query in it is answered from the file.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys

from cable_hexapod_planner.atlas.atlas_store import AtlasFileError
from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.feasibility import evaluate, margin_widths
from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning import collisions
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.status import PlanStatus
from cable_hexapod_planner.ros import node as node_module
from node_harness import harness, pose_of, request
import numpy as np
import pytest
from rclpy.parameter import Parameter
import scipy.ndimage as ndi

REPO = Path(__file__).resolve().parents[1]
ROBOT1 = load_config(shipped_config_path('robot1_slice'))
ROBOT2 = load_config(shipped_config_path('robot2_sphere'))
#: a feasible (alpha1, alpha2) of Robot 2 in another component of the sphere than q1..q3
ISLAND = np.array([1.571, -0.541])


def cli(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ,
               PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get('PYTHONPATH', '')]))
    return subprocess.run([sys.executable, '-m', 'cable_hexapod_planner.cli.main', *args],
                          capture_output=True, text=True, env=env, cwd=REPO, timeout=300)


def planner(config, **settings) -> Planner:
    return Planner(config.robot, config.constraint,
                   PlannerSettings.from_mapping({**config.planner, **settings}))


@pytest.fixture(scope='module')
def covered(tmp_path_factory):
    """Robot 2's sphere component of q2, covered by ``cover`` into a file."""
    path = tmp_path_factory.mktemp('cover') / 'sphere.npz'
    proc = cli('cover', '--start', 'q2', '--out', str(path))
    assert proc.returncode == 0, proc.stderr
    assert 'status: covered' in proc.stdout and path.exists()
    return path


def _one_error_line(proc: subprocess.CompletedProcess, fragment: str) -> None:
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('error:') and fragment in lines[0], lines


def test_a_saved_atlas_answers_the_next_process_without_a_chart(tmp_path):
    atlas, out = tmp_path / 'atlas.npz', tmp_path / 'path.json'
    first = cli('plan', '--start', 'q2', '--goal', 'q3', '--save-atlas', str(atlas))
    assert first.returncode == 0, first.stderr
    again = cli('plan', '--start', 'q3', '--goal', 'q2', '--atlas-file', str(atlas),
                '--output', str(out))
    assert again.returncode == 0, again.stderr
    stats = json.loads(out.read_text())['stats']
    assert stats['kept_atlas'] and stats['charts_created'] == 0 and stats['charts_total'] > 10


@pytest.mark.parametrize('args, fragment', [
    (['-p', 'planner.chart_radius:=0.2'], 'other atlas settings: planner.chart_radius'),
    (['-p', 'planner.margin_floor:=0.002'], 'other manifold settings: planner.margin_floor'),
    (['--constraint', 'sphere-free-torsion'], 'other pose constraint'),
    (['--config', 'config/robot1_slice.yaml'], 'other robot geometry'),
])
def test_a_file_built_for_something_else_exits_2_with_the_reason(covered, args, fragment):
    start_goal = (['--start', 'q_s', '--goal', 'q_g'] if 'robot1_slice' in ' '.join(args)
                  else ['--start', 'q2', '--goal', 'q3'])
    _one_error_line(cli('plan', *start_goal, '--atlas-file', str(covered), *args), fragment)


def test_a_corrupt_or_missing_file_exits_2_with_the_reason(tmp_path):
    bad = tmp_path / 'bad.npz'
    bad.write_bytes(b'not an atlas')
    for path in (bad, tmp_path / 'missing.npz'):
        _one_error_line(cli('plan', '--start', 'q2', '--goal', 'q3', '--atlas-file', str(path)),
                        'not a readable atlas file')


def test_cover_that_runs_out_of_budget_exits_1_and_writes_nothing(tmp_path):
    out = tmp_path / 'partial.npz'
    proc = cli('cover', '--start', 'q2', '--out', str(out), '--max-charts', '20')
    assert proc.returncode == 1 and 'budget_exceeded' in proc.stdout, proc.stdout
    assert not out.exists()
    infeasible = cli('cover', '--start', 'params', '0', '0', '--out', str(out))
    assert infeasible.returncode == 2 and 'start_infeasible' in infeasible.stdout
    assert not out.exists()


def _grid_component(config, query: str, floor: float):
    """
    Return the grid points (alpha1, alpha2 or phi, theta) in the component of a query.

    An independent grid of the poses whose every margin is at least ``floor`` of its interval.
    """
    con = config.constraint
    a = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    b = np.linspace(con.param_lower[1], con.param_upper[1], 180)
    lam = np.stack(np.meshgrid(a, b, indexing='ij'), -1)
    p, tau = con.pose(lam)
    ev = evaluate(config.robot, p, tilt_torsion_to_matrix(tau))
    labels, _ = ndi.label(ev.feasible & np.all(ev.margins / margin_widths(config.robot) >= floor,
                                               axis=-1))
    for j in range(labels.shape[1]):  # glue the periodic seam
        left, right = labels[0, j], labels[-1, j]
        if left and right and left != right:
            labels[labels == right] = left
    here = np.unravel_index(np.argmin(np.linalg.norm(lam - config.queries[query], axis=-1)),
                            labels.shape)
    return lam[labels == labels[here]]


@pytest.mark.parametrize('config, query', [(ROBOT2, 'q2'), (ROBOT1, 'q_g')])
def test_a_covered_component_answers_every_query_in_it_from_the_atlas(config, query,
                                                                      monkeypatch):
    """
    Answer random queries of the component from the covered atlas, and prove the others.

    Queries between random poses of the component of an independent grid (at twice the margin
    floor, so that no sample sits on the floor itself) are found with no new chart, no new
    collision check of an edge and no transition check between charts (cover certified and
    priced them all); a query to another component is proved to have no path, also without a
    chart.
    """
    p = Planner(config.robot, config.constraint, PlannerSettings.from_mapping(config.planner),
                collision=config.collision)
    assert p.collision is not None  # the shipped self-collision checks
    result = p.cover(ConstraintParams(config.queries[query]))
    assert result.status is PlanStatus.COVERED, result.message

    centres = {c.center.tobytes() for c in p.atlas.charts}
    certify = collisions.CollisionGuard._certify

    def only_new_legs(guard, edges):  # the legs from the start and to the goal are new
        assert not any(a.tobytes() in centres and b.tobytes() in centres
                       and a.tobytes() != b.tobytes() for a, b in edges)
        certify(guard, edges)
    monkeypatch.setattr(collisions.CollisionGuard, '_certify', only_new_legs)
    allowed = p._allowed

    def only_new_transitions(xa, xb):  # cover memoised every edge's cost and verdict
        assert not (xa.tobytes() in centres and xb.tobytes() in centres
                    and xa.tobytes() != xb.tobytes())
        return allowed(xa, xb)
    monkeypatch.setattr(p, '_allowed', only_new_transitions)
    charts = len(p.atlas)
    points = _grid_component(config, query, 2.0 * p.settings.margin_floor)
    rng = np.random.default_rng(5)
    for _ in range(12):
        start, goal = points[rng.integers(len(points), size=2)]
        answer = p.plan(ConstraintParams(start), ConstraintParams(goal))
        assert answer.status is PlanStatus.FOUND, answer.message
        assert answer.stats['kept_atlas'] and answer.stats['charts_created'] == 0
    assert len(p.atlas) == charts
    if config is ROBOT2:
        none = p.plan(ConstraintParams(config.queries[query]), ConstraintParams(ISLAND))
        assert none.status is PlanStatus.NO_PATH and 'exhausted' in none.message
        assert none.stats['charts_created'] == 0


def test_a_new_collision_model_is_planned_round_on_the_kept_atlas():
    """
    The kept atlas's memoised transitions follow the collision model the planner has now.

    Round the probe with it, straight without it (the transitions it forbade are allowed
    again), and round it again once it is back: always from the covered atlas.
    """
    config = load_config(shipped_config_path('robot2_obstacles'))
    p = Planner(config.robot, config.constraint, PlannerSettings.from_mapping(config.planner),
                collision=config.collision)
    assert p.cover(ConstraintParams(config.queries['q2'])).status is PlanStatus.COVERED
    q2, q3 = (ConstraintParams(config.queries[q]) for q in ('q2', 'q3'))
    costs = []
    for model in (config.collision, None, config.collision):
        p.set_collision(model)
        answer = p.plan(q2, q3)
        assert answer.status is PlanStatus.FOUND and answer.stats['kept_atlas'], answer.message
        costs.append(answer.cost)
    assert costs[1] < costs[0] - 0.01 and costs[2] == pytest.approx(costs[0], rel=1e-12)


def test_a_leg_that_cannot_be_drawn_is_searched_round_on_the_kept_atlas(monkeypatch):
    """
    A transition the planner could not draw is never searched again, also once memoised.

    After cover every edge of the atlas is priced; a leg that then fails to be drawn (here:
    every leg through a small ball about the middle of the first answer) must be written
    off, or the search would find the same chain again and again.
    """
    q1, q3 = (ConstraintParams(ROBOT2.queries[q]) for q in ('q1', 'q3'))
    first, p = None, None
    for smoothing in (False, True):  # the same cover twice: the second has drawn no leg yet
        p = planner(ROBOT2, smoothing=smoothing)
        assert p.cover(ConstraintParams(ROBOT2.queries['q2'])).status is PlanStatus.COVERED
        first = first or p.plan(q1, q3)     # its middle is on a leg between chart centres
    assert first.status is PlanStatus.FOUND and first.stats['transitions_not_drawn'] == 0
    middle = first.path.params[len(first.path.params) // 2]
    m, draws = p.manifold, []

    def above_floor_away_from_the_middle(samples):
        draws.append(1)
        assert len(draws) < 50, 'the same undrawable chain was searched again and again'
        near = np.linalg.norm(m.params(samples) - middle, axis=1).min() < 0.03
        return not near and p.settings.margin_floor <= m.clearance(samples).min()
    monkeypatch.setattr(p, '_above_floor', above_floor_away_from_the_middle)
    again = p.plan(q1, q3)
    assert again.status is PlanStatus.FOUND and again.stats['kept_atlas'], again.message
    assert again.stats['transitions_not_drawn'] >= 1 and again.stats['charts_created'] == 0


def test_the_atlas_counts_the_memory_of_its_polytopes_read_back_too(covered):
    """Atlas.memory follows every clip, growth and compaction: the sum over its charts."""
    p = planner(ROBOT2, atlas_file=str(covered))
    held = sum(c.domain.nbytes for c in p.atlas.charts)
    assert p.atlas.memory.nbytes == held > 100 * 1024
    fresh = planner(ROBOT2)
    assert fresh.plan(ConstraintParams(ROBOT2.queries['q2']),
                      ConstraintParams(ROBOT2.queries['q3'])).success
    assert fresh.atlas.memory.nbytes == sum(c.domain.nbytes for c in fresh.atlas.charts) > 0


def test_a_search_stops_at_the_memory_budget_and_the_next_request_drops_the_atlas(covered):
    """planner.max_atlas_memory: BUDGET_EXCEEDED beyond it, then a new atlas; no file beyond it."""
    budget = sum(c.domain.nbytes for c in planner(ROBOT2, atlas_file=str(covered)).atlas.charts)
    mib = round(0.5 * budget / 2 ** 20, 3)        # half of what the covered component holds
    p = planner(ROBOT2, max_atlas_memory=mib)
    out = p.cover(ConstraintParams(ROBOT2.queries['q2']))
    assert out.status is PlanStatus.BUDGET_EXCEEDED, out.message
    assert out.message.startswith(f'memory budget of {mib:g} MiB exceeded')
    assert p.atlas.memory.nbytes > mib * 2 ** 20
    again = p.plan(ConstraintParams(ROBOT2.queries['q2']), ConstraintParams(ROBOT2.queries['q3']))
    assert again.success and again.stats['charts_total'] == again.stats['charts_created']
    assert p.atlas.memory.nbytes <= mib * 2 ** 20
    with pytest.raises(AtlasFileError, match=f'more than planner.max_atlas_memory \\({mib:g} MiB'):
        planner(ROBOT2, atlas_file=str(covered), max_atlas_memory=mib)


def test_the_planner_starts_every_new_atlas_from_its_file(covered):
    p = planner(ROBOT2, atlas_file=str(covered))
    charts = len(p.atlas)
    assert charts > 100
    settings = p.settings
    # settings that would start another atlas: the file is read again and refused
    with pytest.raises(ValueError, match='other atlas settings: planner.chart_radius'):
        p.update_settings(PlannerSettings.from_mapping({**ROBOT2.planner, 'chart_radius': 0.2,
                                                        'atlas_file': str(covered)}))
    assert p.settings is settings and len(p.atlas) == charts
    # no file any more: the kept atlas stays; another strategy keeps it too
    p.update_settings(PlannerSettings.from_mapping({**ROBOT2.planner, 'strategy': 'gbf'}))
    assert len(p.atlas) == charts and p.settings.atlas_file == ''
    p.update_settings(PlannerSettings.from_mapping({**ROBOT2.planner, 'chart_radius': 0.2}))
    assert len(p.atlas) == 0


def test_the_node_refuses_a_mismatched_file_at_start_with_one_line(covered, capsys):
    code = node_module.main(['cable-hexapod-planner-node', '--ros-args', '--params-file',
                             str(ROBOT2.source), '-p', f'planner.atlas_file:={covered}',
                             '-p', 'planner.margin_floor:=0.002'])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert 'other manifold settings: planner.margin_floor' in err, err


def test_the_node_answers_from_its_atlas_file_and_refuses_a_mismatched_change(covered,
                                                                              tmp_path):
    other = tmp_path / 'other.npz'
    small = planner(ROBOT2, chart_radius=0.3, epsilon=0.3)
    assert small.plan(ConstraintParams(ROBOT2.queries['q1']),
                      ConstraintParams(ROBOT2.queries['q2'])).success
    small.save_atlas(other)
    with harness(f'planner.atlas_file:={covered}') as h:
        node = h.node
        charts = len(node._planner.atlas)
        _, (status, _, values, _) = h.plan(request(pose_of(ROBOT2.queries['q2']),
                                                   pose_of(ROBOT2.queries['q3'])))
        assert status == 'found' and int(values['charts']) == 0
        assert int(values['charts_total']) == charts
        planner_before = node._planner
        result = node.set_parameters([Parameter('planner.atlas_file', value=str(other))])[0]
        assert not result.successful
        assert 'other atlas settings: planner.chart_radius' in result.reason, result.reason
        assert node.get_parameter('planner.atlas_file').value == str(covered)
        assert node._planner is planner_before
        # the same file's settings with it: accepted, and the node plans from that atlas
        assert node.set_parameters_atomically([
            Parameter('planner.chart_radius', value=0.3), Parameter('planner.epsilon', value=0.3),
            Parameter('planner.atlas_file', value=str(other))]).successful
        assert len(node._planner.atlas) == len(small.atlas)
        _, (status, _, values, _) = h.plan(request(pose_of(ROBOT2.queries['q2']),
                                                   pose_of(ROBOT2.queries['q1'])))
        assert status == 'found' and int(values['charts']) == 0
