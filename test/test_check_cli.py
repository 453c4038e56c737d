"""``cable-hexapod-planner check`` and config validation."""

import json
import os
from pathlib import Path
import subprocess
import sys

from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.parameters import config_from_parameters, flatten
from cable_hexapod_planner.model.robot import ModelError
import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
ROBOT1 = shipped_config_path('robot1_slice')
ROBOT2 = shipped_config_path('robot2_sphere')
SIGMA = str(17 * np.pi / 90)


def _run(*args, module='cable_hexapod_planner.cli.main'):
    env = dict(os.environ,
               PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get('PYTHONPATH', '')]))
    return subprocess.run([sys.executable, '-m', module, *args], capture_output=True, text=True,
                          env=env, cwd=REPO, timeout=120)


def _variant(tmp_path, edit, base=ROBOT1):
    """Write a copy of a config (Robot 1's) with edit(params) applied to its ros__parameters."""
    doc = yaml.safe_load(base.read_text())
    edit(doc['/**']['ros__parameters'])
    path = tmp_path / 'variant.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def _assert_one_line_error(proc, fragment):
    assert proc.returncode == 2, proc.stderr
    assert 'Traceback' not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('error: '), proc.stderr
    assert fragment in lines[0]
    assert proc.stdout == ''


def test_json_report_of_a_feasible_pose():
    proc = _run('check', '--config', str(ROBOT1), '--tt', '-2.3', '1.6', SIGMA, '--json')
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert set(out) == {'feasible', 'det_J', 'cables', 'collision'}
    assert out['feasible'] is True and isinstance(out['det_J'], float)
    assert len(out['cables']) == 6
    for cable in out['cables']:
        assert set(cable) == {'length', 'f0', 'v', 'margins'}
        assert set(cable['margins']) == {'tension_low', 'tension_high', 'length_low',
                                         'length_high'}
        assert cable['margins']['tension_low'] == pytest.approx(cable['f0'] - cable['v'] - 0.05)
    lows = [c['margins'][k] for c in out['cables'] for k in ('tension_low', 'tension_high')]
    assert round(min(lows), 4) == 0.0558


def test_params_on_the_sphere_and_text_report():
    proc = _run('check', '--config', str(ROBOT2), '--params', '0.55', '0.75')
    assert proc.returncode == 0, proc.stderr
    for fragment in ('feasible: yes', 'binding constraint:', 'det J:', 'tension_low',
                     'length_high'):
        assert fragment in proc.stdout
    assert len(proc.stdout.strip().splitlines()) == 1 + 7 + 3 + 6
    assert 'collision-free: yes' in proc.stdout
    assert ('cable_platform: cable 3 and the platform 4.93 mm apart (needs > 0.00 mm)'
            in proc.stdout)


def _with_ball(params, **ball):
    """Add an obstacle 'ball' (a sphere) to a config's parameters."""
    params['collision'] = {'obstacles': ['ball'],
                           'ball': {'type': 'sphere', 'radius': 0.01, **ball}}


#: a ball 1 mm beside cable 3 of Robot 2 at q1 (0.5 mm cable radius, 2 mm clearance)
BALL_ON_CABLE_3 = [0.16372, -0.03668, 0.088, 0.0, 0.0, 0.0, 1.0]


def test_a_pose_in_collision_exits_1_naming_the_closest_pair(tmp_path):
    path = _variant(tmp_path, lambda p: _with_ball(p, pose=BALL_ON_CABLE_3), base=ROBOT2)
    proc = _run('check', '--config', str(path), '--params', '0.55', '1.5707963267948966')
    assert proc.returncode == 1, proc.stderr
    assert 'feasible: yes' in proc.stdout
    assert 'collision-free: no (cable_obstacle: cable 3 and ball' in proc.stdout
    proc = _run('check', '--config', str(path), '--params', '0.55', '1.5707963267948966',
                '--json')
    out = json.loads(proc.stdout)['collision']
    assert out['collision_free'] is False and out['kinds']['cable_obstacle']['pair'] == [3, 'ball']
    assert out['kinds']['cable_obstacle']['distance'] < 0.002
    assert out['closest'].startswith('cable_obstacle: cable 3 and ball')


@pytest.mark.parametrize('ball, fragment', [
    ({'pose': BALL_ON_CABLE_3, 'radius': -0.01}, 'collision.ball.radius must be in (0, 100]'),
    ({'pose': [0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 2.0]}, 'collision.ball.pose: quaternion is not unit'),
    ({'pose': BALL_ON_CABLE_3, 'size': [0.1, 0.1, 0.1]},
     'collision.ball.size is not a parameter of a sphere'),
    ({'type': 'mesh', 'radius': None, 'pose': BALL_ON_CABLE_3, 'file': 'frame.stl'},
     'collision.ball.file: no such mesh file'),
    ({}, 'collision.ball.pose is required'),
])
def test_bad_obstacles_in_a_config_fail_with_one_line(tmp_path, ball, fragment):
    def edit(params):
        _with_ball(params, **ball)
        params['collision']['ball'] = {k: v for k, v in params['collision']['ball'].items()
                                       if v is not None}
    path = _variant(tmp_path, edit, base=ROBOT2)
    _assert_one_line_error(_run('check', '--config', str(path), '--params', '0.55', '0.75'),
                           fragment)


def test_quaternion_pose_and_infeasible_exit_code():
    # q = identity at the slice position: feasible for Robot 2, tilted far: infeasible for Robot 1
    assert _run('check', '--config', str(ROBOT2),
                '--pose', '0', '0', '0.35', '0', '0', '0', '1').returncode == 0
    s, c = np.sin(1.25), np.cos(1.25)  # 2.5 rad about x
    proc = _run('check', '--config', str(ROBOT1),
                '--pose', '0', '0', '0.35', str(s), '0', '0', str(c), '--json')
    assert proc.returncode == 1, proc.stderr
    assert json.loads(proc.stdout)['feasible'] is False


@pytest.mark.parametrize(
    'args, fragment',
    [
        (['--pose', '0', '0', 'nan', '0', '0', '0', '1'], 'finite'),
        (['--pose', '0', '0', '0.35', '0', '0', '0', 'inf'], 'finite'),
        (['--tt', 'inf', '1', '0'], 'finite'),
        (['--pose', '0', '0', '0.35', '0', '0', '0', '1.00001'], 'not unit'),
        (['--pose', '0', '0', '0.35', '0', '0', '1'], '--pose'),
        (['--params', '0.1'], 'must have 2 components'),
        (['--pose', '0', '0', '0', '0', '0', '0', '1'], 'singular'),
    ],
)
def test_bad_pose_input(args, fragment):
    _assert_one_line_error(_run('check', '--config', str(ROBOT1), *args), fragment)


def _set(key, value):
    group, name = key.split('.')
    return lambda params: params[group].__setitem__(name, value)


def _drop(key):
    group, name = key.split('.')
    return lambda params: params[group].pop(name)


def _both(first, second):
    return lambda params: (first(params), second(params))


@pytest.mark.parametrize(
    'edit, fragment',
    [
        (_set('robot.base_anchors', [0.0] * 17), 'robot.base_anchors must have 18 numbers'),
        (_set('limits.tension_min', [0.05, 0.05, 0.6, 0.05, 0.05, 0.05]),
         'limits.tension_min must be < limits.tension_max for cable 3'),
        (_set('limits.length_min', 0.6),
         'limits.length_min must be < limits.length_max for cable 1'),
        (_set('wrench.matrix_diagonal', [1e4, 1e4, -1e4, 1e10, 1e10, 1e10]),
         'wrench.matrix_diagonal must be > 0'),
        (_set('wrench.matrix', [1.0] * 36),
         'give exactly one of wrench.matrix and wrench.matrix_diagonal'),
        (_both(_drop('wrench.matrix_diagonal'), _set('wrench.matrix', [1.0] * 36)),
         'wrench.matrix is not positive definite'),
        (_set('wrench.center', [0.0, 0.0, float('nan'), 0.0, 0.0, 0.0]),
         'wrench.center must be finite'),
        (_drop('wrench.load_point'), 'missing parameter wrench.load_point'),
        (_set('constraint.type', 'torus'), 'constraint.type'),
        (_set('queries.q_s', [1.0, 2.0, 3.0]), 'queries.q_s must have 2 numbers'),
        (_set('wrench.matrix_diagonal', ['1.0e4'] * 6), 'wrench.matrix_diagonal must be numeric'),
    ],
)
def test_bad_config_input(tmp_path, edit, fragment):
    path = _variant(tmp_path, edit)
    _assert_one_line_error(_run('check', '--config', str(path), '--tt', '0', '0', SIGMA), fragment)


def test_missing_file():
    _assert_one_line_error(_run('check', '--config', '/nonexistent/robot.yaml',
                                '--tt', '0', '0', '0'), 'missing file')


def test_config_layout_and_parameters_api():
    cfg = load_config(ROBOT2)
    assert cfg.robot.name == 'robot2' and list(cfg.queries) == ['q1', 'q2', 'q3']
    assert cfg.planner == {'strategy': 'astar', 'chart_radius': 0.25, 'epsilon': 0.25,
                           'max_charts': 20000, 'timeout': 60.0}
    np.testing.assert_allclose(cfg.robot.ellipsoid.center, [0, 0, 0.6 * 9.81, 0, 0, 0])
    params = flatten(yaml.safe_load(ROBOT2.read_text())['/**']['ros__parameters'])
    assert 'robot.base_anchors' in params and 'wrench.matrix_diagonal' in params
    params['wrench.matrix'] = list(np.diag([1e4] * 3 + [1e10] * 3).ravel())
    with pytest.raises(ModelError, match='exactly one'):
        config_from_parameters(params)
    del params['wrench.matrix_diagonal']
    same = config_from_parameters(params)
    np.testing.assert_array_equal(same.robot.ellipsoid.matrix, cfg.robot.ellipsoid.matrix)
    assert shipped_config_path('robot1_slice.yaml') == ROBOT1


@pytest.mark.parametrize('path', sorted((REPO / 'config').glob('*.yaml')), ids=lambda p: p.name)
def test_shipped_configs_are_ros_parameter_files(path):
    """
    A wildcard ros__parameters section.

    Its arrays are homogeneous double arrays or string arrays (no nesting).
    """
    doc = yaml.safe_load(path.read_text())
    assert list(doc) == ['/**'] and list(doc['/**']) == ['ros__parameters']
    for key, value in flatten(doc['/**']['ros__parameters']).items():
        if isinstance(value, list):
            assert value and (all(type(v) is float for v in value)
                              or all(type(v) is str for v in value)), key
        else:
            assert isinstance(value, (str, int, float)), key
