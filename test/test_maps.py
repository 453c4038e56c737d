"""
The ``map`` subcommand and cable_hexapod_planner.viz.map_figure (Figs. 7 and 8).

Classes, sizes, bad input.

path.json fixtures are made at test time: one by the planner itself (planned, timed and
checked), others from hand-made parameter curves through CablePath (the same code that writes
the planner's path.json) with a made-up timing for drawing the envelope against time.
"""
import json
from pathlib import Path

from cable_hexapod_planner.cli import main as cli
from cable_hexapod_planner.files import path_document
from cable_hexapod_planner.files.params_file import load_config, read_parameters
from cable_hexapod_planner.files.params_file import shipped_config_path
from cable_hexapod_planner.model import cspace
from cable_hexapod_planner.model.dynamics import PlatformDynamics
from cable_hexapod_planner.model.feasibility import evaluate, margin_group
from cable_hexapod_planner.model.orientation import tilt_torsion_to_matrix
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning.cable_path import CablePath
from cable_hexapod_planner.planning.planner import Planner, PlanResult
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.status import PlanStatus
from cable_hexapod_planner.planning.timing import time_and_check
from cable_hexapod_planner.planning.trajectory import TrajectoryLimits
from cable_hexapod_planner.viz import map_figure, polylines
import matplotlib.image as mpimg
import numpy as np
import pytest
import yaml

CONFIGS = ('robot1_slice', 'robot2_sphere')


def _run(argv, capsys):
    """cli.main in-process: (exit code, stdout, stderr)."""
    capsys.readouterr()
    code = cli.main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def _config_variant(tmp_path, name, edit):
    """Write a copy of a shipped config with edit(params) applied to its ros__parameters."""
    doc = yaml.safe_load(shipped_config_path(name).read_text())
    edit(doc['/**']['ros__parameters'])
    path = tmp_path / f'{name}_variant.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def _tight_lengths(tmp_path):
    """Robot 1 with length_max 0.52 m: the slice then has all three classes."""
    return _config_variant(tmp_path, 'robot1_slice',
                           lambda p: p['limits'].__setitem__('length_max', 0.52))


def _path_doc(cfg, params, atlas=None, timed=True):
    """
    Return a path.json dict along constraint parameters params (N, 2), as plan writes it.

    With a made-up trajectory (one sample every 10 ms, the envelope at rest in motion too):
    these curves may leave the C-space, so only the drawing is tested with them.
    """
    params = np.asarray(params, float)
    p, tau = cfg.constraint.pose(params)
    rotations = tilt_torsion_to_matrix(tau)
    path = CablePath.from_feasibility(cfg.robot, params, np.array(p), rotations,
                                      evaluate(cfg.robot, np.array(p), rotations))
    extra = {} if atlas is None else {'atlas': atlas}
    doc = path_document.plan_document(
        PlanResult(PlanStatus.FOUND, 'test fixture', path, 1.0), start=params[0].tolist(),
        goal=params[-1].tolist(), constraint=list(cfg.constraint.param_names), **extra)
    if timed:
        t = 0.1 + 0.01 * np.arange(len(path))
        doc['trajectory'] = {
            'time_from_start': t.tolist(), 'cable_lengths': path.cable_lengths.tolist(),
            'cable_speeds': np.gradient(path.cable_lengths, t, axis=0).tolist(),
            'tensions': path.f0.tolist(), 'tension_min': path.tension_min.tolist(),
            'tension_max': path.tension_max.tolist(),
            'quasi_static_tension_min': path.tension_min.tolist(),
            'quasi_static_tension_max': path.tension_max.tolist()}
    return doc


def _write(path, doc):
    path_document.write_document(path, doc)
    return path


@pytest.fixture(scope='module')
def planned_q1_q2(tmp_path_factory):
    """path.json of the planner for Robot 2, q1 -> q2 (Fig. 8), with its atlas."""
    cfg = load_config(shipped_config_path('robot2_sphere'))
    planner = Planner(cfg.robot, cfg.constraint, PlannerSettings.from_mapping(cfg.planner))
    result = planner.plan(ConstraintParams(cfg.queries['q1']), ConstraintParams(cfg.queries['q2']))
    assert result.success, result.message
    params = read_parameters(shipped_config_path('robot2_sphere'))
    timed = time_and_check(cfg.robot, PlatformDynamics.from_parameters(params), result.path,
                           cfg.constraint, TrajectoryLimits.from_parameters(params))
    assert timed.ok, timed.message
    doc = path_document.plan_document(
        result, timed, atlas=planner.atlas_summary(), start=cfg.queries['q1'].tolist(),
        goal=cfg.queries['q2'].tolist(), constraint=list(cfg.constraint.param_names))
    return _write(tmp_path_factory.mktemp('plan') / 'q1_q2.json', doc)


@pytest.fixture()
def seam_path(tmp_path):
    """
    Write a Robot 1 path.json crossing phi = +-pi.

    With a small atlas whose edges cross it too.
    """
    cfg = load_config(shipped_config_path('robot1_slice'))
    t = np.linspace(0.0, 1.0, 60)
    params = np.stack([np.pi - 0.4 + 0.8 * t, np.full_like(t, 0.3)], axis=-1)
    # stored wrapped, as the planner does
    params[:, 0] = (params[:, 0] + np.pi) % (2 * np.pi) - np.pi
    atlas = {'params': [[3.0, 0.3], [-3.0, 0.3], [3.0, 0.5]], 'edges': [[0, 1], [0, 2]],
             'expanded': [True, False, True], 'border': [False, False, True]}
    return _write(tmp_path / 'seam.json', _path_doc(cfg, params, atlas))


# -- classes --------------------------------------------------------------------------------
def _check_json(config, lam, capsys):
    code, out, err = _run(['check', '--config', config, '--json', '--params', *lam], capsys)
    assert code in (0, 1), err
    return code, json.loads(out)


def _class_of_check(doc):
    """Return the map's class as read from `check --json`: feasible, else length, else tension."""
    if doc['feasible']:
        return cspace.FEASIBLE
    if any(c['margins']['length_low'] <= 0 or c['margins']['length_high'] <= 0
           for c in doc['cables']):
        return cspace.LENGTH
    return cspace.TENSION


@pytest.mark.parametrize('name', CONFIGS)
def test_query_classes_agree_with_check(name, capsys):
    config = shipped_config_path(name)
    cfg = load_config(config)
    cmap = cspace.compute_map(cfg.robot, cfg.constraint, 120)
    for qname, lam in cfg.queries.items():
        code, doc = _check_json(config, lam, capsys)
        expected = _class_of_check(doc)
        assert (code == 0) == (expected == cspace.FEASIBLE)
        classes, _ = cspace.classify_params(cfg.robot, cfg.constraint, lam[None])
        assert classes[0] == expected, qname
        # the pixel holding the query, unless the query sits on a class boundary of the grid
        r, c = cmap.cell_of(lam)
        block = cmap.classes[max(r - 1, 0):r + 2, max(c - 1, 0):c + 2]
        if np.all(block == block.flat[0]):
            assert cmap.class_at(lam) == expected, qname


def test_one_cell_of_each_class_agrees_with_check(tmp_path, capsys):
    config = _tight_lengths(tmp_path)
    cfg = load_config(config)
    cmap = cspace.compute_map(cfg.robot, cfg.constraint, 40)
    rng = np.random.default_rng(5)
    for k in (cspace.FEASIBLE, cspace.TENSION, cspace.LENGTH):
        rows, cols = np.nonzero(cmap.classes == k)
        assert len(rows), f'class {cspace.CLASS_NAMES[k]} missing from the test slice'
        for i in rng.choice(len(rows), size=min(3, len(rows)), replace=False):
            lam = [cmap.x[cols[i]], cmap.y[rows[i]]]
            _, doc = _check_json(config, lam, capsys)
            assert _class_of_check(doc) == k, lam


@pytest.mark.parametrize('variant', ['robot1_tight', 'robot2_sphere'])
def test_coarse_map_counts_match_pose_by_pose_model(variant, tmp_path):
    cfg = load_config(_tight_lengths(tmp_path) if variant == 'robot1_tight'
                      else shipped_config_path('robot2_sphere'))
    cmap = cspace.compute_map(cfg.robot, cfg.constraint, 24)
    assert cmap.shape == (12, 24)
    direct = np.empty(cmap.shape, dtype=int)
    det = np.empty(cmap.shape)
    for r, y in enumerate(cmap.y):
        for c, x in enumerate(cmap.x):
            p, tau = cfg.constraint.pose(np.array([x, y]))  # the scalar API, one pose at a time
            ev = evaluate(cfg.robot, p, tilt_torsion_to_matrix(tau))
            lengths_ok = bool(np.all(margin_group(ev.margins, 'length_low') > 0)
                              and np.all(margin_group(ev.margins, 'length_high') > 0))
            direct[r, c] = (cspace.FEASIBLE if ev.feasible
                            else (cspace.TENSION if lengths_ok else cspace.LENGTH))
            det[r, c] = ev.det_J
    expected = {name: int(np.sum(direct == k)) for k, name in enumerate(cspace.CLASS_NAMES)}
    assert cmap.counts() == expected
    np.testing.assert_array_equal(cmap.classes, direct)
    np.testing.assert_allclose(cmap.det_J, det, rtol=1e-9, atol=1e-15)
    assert sum(expected.values()) == 24 * 12


def test_map_has_singularity_curves_and_resolution_default():
    cfg = load_config(shipped_config_path('robot1_slice'))
    cmap = cspace.compute_map(cfg.robot, cfg.constraint, 60)
    assert cmap.shape == (30, 60)
    # det J = 0 crosses the slice (Fig. 7)
    assert np.nanmin(cmap.det_J) < 0.0 < np.nanmax(cmap.det_J)
    assert cmap.x_range == (-np.pi, np.pi) and cmap.y_range == (0.0, np.pi)


# -- drawing ------------------------------------------------------------------------------------
def _shape(path):
    return mpimg.imread(str(path)).shape[:2]


def test_files_written_at_requested_size(tmp_path, seam_path, capsys):
    out = tmp_path / 'map.png'
    code, text, err = _run(['map', '--config', shipped_config_path('robot1_slice'),
                            '--resolution', 60,
                            '--path', seam_path, '--straight', '--atlas', '--out', out,
                            '--size', 640, 360], capsys)
    assert code == 0, err
    assert _shape(out) == (360, 640)
    envelope = tmp_path / 'map_envelope.png'  # the default name
    assert _shape(envelope) == (360, 640)
    assert '60 x 30 grid' in text


def test_map_without_path_and_explicit_envelope_name(tmp_path, planned_q1_q2, capsys):
    config = shipped_config_path('robot2_sphere')
    code, _, err = _run(['map', '--config', config, '--resolution', 50, '--rows', 20,
                         '--query', 'q2', 'q3', '--straight',
                         '--out', tmp_path / 'plain.png', '--size', 500, 300], capsys)
    assert code == 0, err
    assert _shape(tmp_path / 'plain.png') == (300, 500)
    assert not list(tmp_path.glob('*envelope*'))
    code, text, err = _run(['map', '--config', config, '--resolution', 50, '--path', planned_q1_q2,
                            '--atlas', '--straight', '--out', tmp_path / 'm.png',
                            '--envelope', tmp_path / 'env.png', '--size', 900, 500], capsys)
    assert code == 0, err
    assert _shape(tmp_path / 'm.png') == (500, 900) and _shape(tmp_path / 'env.png') == (500, 900)
    assert 'at rest' in text and 'in motion' in text


def test_the_envelope_needs_a_timed_trajectory(tmp_path, capsys):
    cfg = load_config(shipped_config_path('robot2_sphere'))
    t = np.linspace(0.0, 1.0, 30)[:, None]
    untimed = _write(tmp_path / 'u.json', _path_doc(cfg, (1 - t) * cfg.queries['q1']
                                                    + t * cfg.queries['q2'], timed=False))
    args = ['map', '--config', shipped_config_path('robot2_sphere'), '--resolution', 40,
            '--path', untimed, '--out', tmp_path / 'm.png']
    code, text, err = _run(args, capsys)
    assert code == 0 and 'no tension envelope' in text, err
    assert not (tmp_path / 'm_envelope.png').exists()
    code, _, err = _run(args + ['--envelope', tmp_path / 'e.png'], capsys)
    assert code == 2 and 'has no timed trajectory' in err


def test_several_paths_are_legs_of_one_query(tmp_path, capsys):
    cfg = load_config(shipped_config_path('robot2_sphere'))
    q = cfg.queries
    t = np.linspace(0.0, 1.0, 30)[:, None]
    leg1 = _write(tmp_path / 'a.json', _path_doc(cfg, (1 - t) * q['q1'] + t * q['q2']))
    leg2 = _write(tmp_path / 'b.json', _path_doc(cfg, (1 - t) * q['q2'] + t * q['q3']))
    docs = [path_document.load_path(p, cfg.constraint) for p in (leg1, leg2)]
    legs = map_figure.chain_names(docs, cfg.queries, [True, False])
    assert legs == [('q1', 'q2'), ('q2', 'q3')]
    assert map_figure.query_title(legs) == 'q1 \u2192 q2 \u2192 q3'
    code, _, err = _run(['map', '--config', shipped_config_path('robot2_sphere'),
                         '--resolution', 40,
                         '--path', leg1, '--path', leg2, '--out', tmp_path / 'm.png'], capsys)
    assert code == 0, err
    assert _shape(tmp_path / 'm_envelope.png') == (760, 1200)


def test_periodic_polyline_breaks_at_the_seam():
    pts = np.array([[3.0, 0.1], [3.1, 0.2], [-3.1, 0.3], [-3.0, 0.4]])
    line = polylines.periodic_polyline(pts, [True, False], [(-np.pi, np.pi), (0.0, np.pi)])
    pieces = polylines.polyline_pieces(line)
    assert len(pieces) == 2
    assert pieces[0][-1, 0] == pytest.approx(np.pi) and pieces[1][0, 0] == pytest.approx(-np.pi)
    assert pieces[0][-1, 1] == pytest.approx(0.25) and pieces[1][0, 1] == pytest.approx(0.25)
    for piece in pieces:
        assert np.all(np.abs(np.diff(piece[:, 0])) < 0.5)
        assert np.all((piece[:, 0] >= -np.pi - 1e-12) & (piece[:, 0] <= np.pi + 1e-12))
    # a path that does not cross stays one piece
    assert len(polylines.polyline_pieces(polylines.periodic_polyline(
        pts[:2], [True, False], [(-np.pi, np.pi), (0.0, np.pi)]))) == 1


# -- bad input ---------------------------------------------------------------------------------
def _bad_inputs(tmp_path, seam_path):
    r1 = shipped_config_path('robot1_slice')
    r2 = shipped_config_path('robot2_sphere')
    out = tmp_path / 'x.png'
    not_json = tmp_path / 'not.json'
    not_json.write_text('{not json')
    doc = json.loads(Path(seam_path).read_text())
    no_params = _write(tmp_path / 'no_params.json',
                       {k: v for k, v in doc.items() if k != 'params'})
    short = _write(tmp_path / 'short.json', {**doc, 'tension_min': doc['tension_min'][:-1]})
    empty = _write(tmp_path / 'empty.json', {'status': 'no_path', 'message': 'none', 'poses': []})
    unnamed = _write(tmp_path / 'unnamed.json',
                     {k: v for k, v in doc.items() if k != 'constraint'})
    no_atlas = _write(tmp_path / 'no_atlas.json', {k: v for k, v in doc.items() if k != 'atlas'})
    bad_edges = _write(tmp_path / 'bad_edges.json',
                       {**doc, 'atlas': {**doc['atlas'], 'edges': [[0, 9]]}})

    def free_torsion(params):
        params['constraint']['type'] = 'sphere_free_torsion'
        params['queries'] = {'q1': [0.55, 0.75, 0.0]}

    free = _config_variant(tmp_path, 'robot2_sphere', free_torsion)
    return {
        'missing config': (['--config', tmp_path / 'nope.yaml', '--out', out], 'nope.yaml'),
        'missing path': (['--config', r1, '--path', tmp_path / 'nope.json', '--out', out],
                         'nope.json'),
        'not json': (['--config', r1, '--path', not_json, '--out', out], 'not a path.json'),
        'no params': (['--config', r1, '--path', no_params, '--out', out], "'params'"),
        'short field': (['--config', r1, '--path', short, '--out', out], "'tension_min'"),
        'empty path': (['--config', r1, '--path', empty, '--out', out], 'no path'),
        'other config': (['--config', r2, '--path', seam_path, '--out', out], 'another config'),
        'other config, unnamed': (['--config', r2, '--path', unnamed, '--out', out],
                                  'another config'),
        'no atlas': (['--config', r1, '--path', no_atlas, '--atlas', '--out', out], 'atlas'),
        'bad edges': (['--config', r1, '--path', bad_edges, '--out', out], 'edges'),
        '3 parameters': (['--config', free, '--out', out], '2-parameter constraint'),
        'bad resolution': (['--config', r1, '--resolution', 1, '--out', out], 'grid'),
        'bad size': (['--config', r1, '--size', 10, 10, '--out', out], '--size'),
        'bad suffix': (['--config', r1, '--out', tmp_path / 'x.jpgg'], '.png'),
        'missing folder': (['--config', r1, '--out', tmp_path / 'no' / 'x.png'], 'missing folder'),
        'atlas without path': (['--config', r1, '--atlas', '--out', out], '--path'),
        'unknown query': (['--config', r1, '--query', 'q_s', 'nope', '--out', out],
                          'unknown query'),
        'no --out': (['--config', r1], '--out'),
    }


CASES = ['missing config', 'missing path', 'not json', 'no params', 'short field', 'empty path',
         'other config', 'other config, unnamed', 'no atlas', 'bad edges', '3 parameters',
         'bad resolution', 'bad size', 'bad suffix', 'missing folder', 'atlas without path',
         'unknown query', 'no --out']


@pytest.mark.parametrize('case', CASES)
def test_bad_input_exits_2_with_one_error_line(case, tmp_path, seam_path, capsys):
    argv, needle = _bad_inputs(tmp_path, seam_path)[case]
    capsys.readouterr()
    try:
        code = cli.main(['map', *map(str, argv)])
    except SystemExit as exc:  # argparse usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('error: '), err
    assert needle in lines[0], lines[0]
    assert not (tmp_path / 'x.png').exists()
