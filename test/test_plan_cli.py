"""``cable-hexapod-planner plan``: pose forms, path.json, exit codes, no progress when piped."""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.feasibility import evaluate
from cable_hexapod_planner.model.orientation import (matrix_to_quaternion, quaternion_to_matrix,
                                                     tilt_torsion_to_matrix)
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
ROBOT2 = load_config(shipped_config_path('robot2_sphere'))


def plan(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ,
               PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get('PYTHONPATH', '')]))
    return subprocess.run([sys.executable, '-m', 'cable_hexapod_planner.cli.main', 'plan', *args],
                          capture_output=True, text=True, env=env, cwd=REPO, timeout=300)


def test_path_json_in_si_units_and_the_base_frame(tmp_path):
    out = tmp_path / 'path.json'
    proc = plan('--start', 'q1', '--goal', 'q2', '--output', str(out), '--atlas')
    assert proc.returncode == 0, proc.stderr
    assert 'charts' not in proc.stderr  # no progress line when not on a terminal
    doc = json.loads(out.read_text())
    for key in ('status', 'message', 'cost', 'stats', 'poses', 'cable_lengths', 'tension_min',
                'tension_max', 'atlas', 'start', 'goal'):
        assert key in doc
    assert doc['status'] == 'found' and doc['cost'] > 0
    pos = np.array([p['position'] for p in doc['poses']])
    quat = np.array([p['orientation'] for p in doc['poses']])
    assert np.allclose(np.linalg.norm(quat, axis=1), 1.0)
    ev = evaluate(ROBOT2.robot, pos, quaternion_to_matrix(quat))
    assert ev.feasible.all()
    assert np.allclose(doc['cable_lengths'], ev.lengths, atol=1e-9)  # metres
    assert np.allclose(doc['tension_min'], ev.f0 - ev.v, atol=1e-9)  # newtons
    assert np.allclose(doc['tension_max'], ev.f0 + ev.v, atol=1e-9)
    start_p, _ = ROBOT2.constraint.pose(ROBOT2.queries['q1'])
    assert np.allclose(pos[0], start_p) and 0.17 < pos[0][2] < 0.18  # top of the sphere, in metres
    assert len(doc['atlas']['params']) == doc['stats']['charts_total']


def test_pose_forms_agree(tmp_path):
    p, tau = ROBOT2.constraint.pose(ROBOT2.queries['q3'])
    q = matrix_to_quaternion(tilt_torsion_to_matrix(tau))
    forms = {
        'name': ['q3'],
        'params': ['params', *map(str, ROBOT2.queries['q3'])],
        'tt': ['tt', *(repr(float(v)) for v in tau)],
        'pose': ['pose', *(repr(float(v)) for v in (*p, *q))],
    }
    costs = set()
    for name, goal in forms.items():
        out = tmp_path / f'{name}.json'
        proc = plan('--start', 'q2', '--goal', *goal, '--strategy', 'gbf', '--output', str(out))
        assert proc.returncode == 0, (name, proc.stderr)
        doc = json.loads(out.read_text())
        assert np.allclose(doc['poses'][-1]['position'], p)
        costs.add(round(doc['cost'], 9))
    assert len(costs) == 1


@pytest.mark.parametrize('args, fragment', [
    (['--start', 'q1', '--goal', 'params', 'nan', '0.75'], 'finite'),
    (['--start', 'q1', '--goal', 'q9'], 'unknown query or pose form'),
    (['--start', 'q1', '--goal', 'pose', '0', '0', '0.3', '0', '0', '0', '1'], 'off the'),
    (['--start', 'q1', '--goal', 'pose', '0', '0', '0.176', '0', '0', '0', '2'], 'quaternion'),
    (['--start', 'q1', '--goal', 'params', '0', '0'], 'infeasible'),
    (['--start', 'q1', '--goal', 'q2', '--strategy', 'rrt'], 'planner.strategy must be one of'),
    (['--config', '/nonexistent.yaml', '--start', 'q1', '--goal', 'q2'], 'missing file'),
])
def test_bad_input_exits_2_with_one_line(args, fragment):
    proc = plan(*args)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert 'Traceback' not in proc.stderr
    assert fragment in proc.stdout + proc.stderr


def test_no_path_exits_1_and_budget_exits_1(tmp_path):
    proc = plan('--start', 'params', '1.571', '-0.541', '--goal', 'params', '-0.524', '-0.541',
                '--strategy', 'bfs', '--output', str(tmp_path / 'none.json'))
    assert proc.returncode == 1, proc.stderr
    doc = json.loads((tmp_path / 'none.json').read_text())
    assert doc['status'] == 'no_path' and doc['poses'] == [] and doc['cost'] is None
    assert plan('--start', 'q2', '--goal', 'q3', '--max-charts', '3').returncode == 1


def test_constraint_variants_plan_the_table_one_rows():
    for variant in ('sphere-free-torsion', 'free'):
        proc = plan('--start', 'q2', '--goal', 'q3', '--constraint', variant, '--strategy', 'gbf')
        assert proc.returncode == 0, (variant, proc.stdout, proc.stderr)
    proc = plan('--start', 'q2', '--goal', 'q3', '--constraint', 'slice')
    assert proc.returncode == 2 and 'no slice' in proc.stderr


def test_path_json_holds_the_verified_time_optimal_trajectory(tmp_path):
    out = tmp_path / 'path.json'
    proc = plan('--start', 'q1', '--goal', 'q2', '--output', str(out))
    assert proc.returncode == 0, proc.stderr
    assert 'trajectory: timed' in proc.stdout
    doc = json.loads(out.read_text())
    assert doc['timing']['status'] == 'timed' and doc['timing']['time_scaling'] == 'time_optimal'
    assert doc['check']['ok'] and doc['check']['samples'] > 1000
    traj = doc['trajectory']
    t = np.array(traj['time_from_start'])
    assert t[0] > 0 and np.all(np.diff(t) > 0)
    pos = np.array([p['position'] for p in traj['poses']])
    quat = np.array([p['orientation'] for p in traj['poses']])
    ev = evaluate(ROBOT2.robot, pos, quaternion_to_matrix(quat))
    np.testing.assert_allclose(traj['cable_lengths'], ev.lengths, atol=1e-9)  # metres, IK
    speeds, acc = np.array(traj['cable_speeds']), np.array(traj['cable_accelerations'])
    assert np.abs(speeds).max() <= 0.1 + 1e-9 and np.abs(acc).max() <= 0.5 + 1e-9
    assert not np.any(speeds[[0, -1]]) and not np.any(acc[[0, -1]])  # rest to rest
    lo, hi = np.array(traj['tension_min']), np.array(traj['tension_max'])
    assert lo.min() > ROBOT2.robot.tension_min.max() and hi.max() < ROBOT2.robot.tension_max.min()
    np.testing.assert_allclose(traj['quasi_static_tension_min'], ev.f0 - ev.v, atol=1e-9)


def test_a_platform_too_heavy_exits_1_and_writes_no_trajectory(tmp_path):
    out = tmp_path / 'heavy.json'
    proc = plan('--start', 'q1', '--goal', 'q2', '-p', 'dynamics.mass:=6000',
                '-p', 'trajectory.max_duration:=10', '--output', str(out))
    assert proc.returncode == 1, proc.stderr
    assert 'timing_too_slow' in proc.stdout and 'warning: dynamics.mass weighs' in proc.stderr
    doc = json.loads(out.read_text())
    assert doc['status'] == 'found' and doc['poses']            # the path itself is planned
    assert doc['timing']['status'] == 'timing_too_slow' and 'trajectory' not in doc
    assert doc['timing']['limiting_constraint'].startswith('tension_')


def test_todays_timing_is_refused_on_the_main_leg(tmp_path):
    out = tmp_path / 'qs.json'
    proc = plan('--start', 'q2', '--goal', 'q3', '--time-scaling', 'quasi_static',
                '--output', str(out))
    assert proc.returncode == 1, proc.stderr
    doc = json.loads(out.read_text())
    assert doc['timing']['status'] == 'trajectory_rejected' and 'trajectory' not in doc
    check = doc['check']
    assert check['worst_limit'].startswith('tension_low') and check['worst_margin'] < 0


@pytest.mark.parametrize('param, fragment', [
    ('dynamics.mass:=-1', 'dynamics.mass must be > 0'),
    ('trajectory.max_speed:=[0.1,0.1]', 'trajectory.max_speed must have 1 or 6 numbers, got 2'),
    ('trajectory.joint_names:=a', 'give NAME:=VALUE with NAME one of'),
])
def test_bad_timing_settings_exit_2(param, fragment):
    proc = plan('--start', 'q1', '--goal', 'q2', '-p', param)
    assert proc.returncode == 2 and fragment in proc.stderr, proc.stderr
