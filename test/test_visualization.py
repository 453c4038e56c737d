"""Rerun output: a saved .rrd read back with rerun.chunk.RrdReader holds what the viewer needs."""
from pathlib import Path

from cable_hexapod_planner.files.params_file import load_config, read_parameters
from cable_hexapod_planner.files.params_file import shipped_config_path
from cable_hexapod_planner.model.dynamics import PlatformDynamics
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.timing import time_and_check
from cable_hexapod_planner.planning.trajectory import TrajectoryLimits
from cable_hexapod_planner.viz.rerun_recording import Visualizer
import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

PACKAGE_DIR = Path(__file__).resolve().parents[1] / 'cable_hexapod_planner'


@pytest.fixture(scope='module')
def two_legs():
    cfg = load_config(shipped_config_path('robot2_sphere'))
    planner = Planner(cfg.robot, cfg.constraint, PlannerSettings.from_mapping(cfg.planner))
    first = planner.plan(ConstraintParams(cfg.queries['q1']), ConstraintParams(cfg.queries['q2']))
    assert first.success, first.message
    atlas_first = planner.atlas_summary()
    # back again: kept atlas
    second = planner.plan(ConstraintParams(first.path.params[-1]),
                          ConstraintParams(cfg.queries['q1']))
    assert second.success, second.message
    return cfg, planner, [(first.path, atlas_first), (second.path, planner.atlas_summary())]


def read_rrd(path):
    """Read an .rrd: entity path -> components, timelines, rows on timelines, static, chunks."""
    entities = {}
    reader = RrdReader(path)
    assert reader.recordings(), 'no recording in the file'
    for chunk in reader.stream():
        entry = entities.setdefault(chunk.entity_path, {'components': set(), 'timelines': set(),
                                                        'rows': 0, 'static': False, 'chunks': []})
        names = chunk.to_record_batch().schema.names
        entry['components'].update(n for n in names if ':' in n)
        entry['timelines'].update(chunk.timeline_names)
        if chunk.is_static:
            entry['static'] = True
        else:
            entry['rows'] += chunk.num_rows  # rows on the timelines
        entry['chunks'].append(chunk)
    return entities


def column(entry, name):
    values = []
    for chunk in entry['chunks']:
        batch = chunk.to_record_batch()
        if name in batch.schema.names:
            values.extend(batch.column(name).to_pylist())
    return values


@pytest.fixture(scope='module')
def recording(two_legs, tmp_path_factory):
    cfg, planner, legs = two_legs
    path = tmp_path_factory.mktemp('rrd') / 'plans.rrd'
    viz = Visualizer.create('save', str(path))
    viz.log_robot(cfg.robot, cfg.constraint)
    params = read_parameters(shipped_config_path('robot2_sphere'))
    body, limits = PlatformDynamics.from_parameters(params), TrajectoryLimits()
    checks = []
    for cable_path, atlas in legs:
        timed = time_and_check(cfg.robot, body, cable_path, cfg.constraint, limits)
        assert timed.ok, timed.message
        viz.log_plan(cfg.robot, cable_path, atlas, cfg.constraint, timed.check.replay)
        checks.append(timed.check)
    viz.close()
    return path, read_rrd(path), checks


def test_static_scene(recording):
    _, ents, _ = recording
    expected = {
        '/world/base/anchors': 'Points3D:positions',
        '/world/platform/anchors': 'Points3D:positions',
        '/world/platform/outline': 'LineStrips3D:strips',
        '/world/wrench/ellipsoid': 'Ellipsoids3D:half_sizes',
        '/wrench/ellipsoid': 'TextDocument:text',
        '/world/constraint/sphere': 'Ellipsoids3D:half_sizes',
    }
    for entity, component in expected.items():
        assert entity in ents, entity
        assert component in ents[entity]['components'], (entity, ents[entity]['components'])
        assert ents[entity]['static'], entity
    anchors = column(ents['/world/base/anchors'], 'Points3D:positions')[0]
    assert len(anchors) == 6


def test_platform_and_cables_move_along_the_timeline(recording):
    _, ents, trajectories = recording
    for entity, component in (('/world/platform', 'Transform3D:translation'),
                              ('/world/cables', 'LineStrips3D:strips'),
                              ('/world/wrench', 'Transform3D:translation'),
                              ('/world/wrench/w0', 'Arrows3D:vectors')):
        assert component in ents[entity]['components'], entity
        assert {'time', 'sample'} <= ents[entity]['timelines'], entity
    frames = sum(min(len(c.replay.knot_index), 400) for c in trajectories)
    assert ents['/world/platform']['rows'] == frames  # at most 400 knots per plan are frames
    cables = column(ents['/world/cables'], 'LineStrips3D:strips')
    assert all(len(strips) == 6 for strips in cables)
    assert 'LineStrips3D:colors' in ents['/world/cables']['components']  # tension margin colours


def _scalars(entry):
    return np.array([v[0] for v in column(entry, 'Scalars:scalars')])


def test_series_are_the_fig7_inset_at_rest_and_in_motion(recording):
    _, ents, checks = recording
    knots = sum(len(c.replay.knot_index) for c in checks)
    for i in range(1, 7):
        for entity in ([f'/plots/cable_length/cable_{i}', f'/plots/cable_speed/cable_{i}']
                       + [f'/plots/tension/cable_{i}/{name}'
                          for name in ('f0', 'min', 'max', 'f', 'dynamic_min', 'dynamic_max')]):
            assert 'Scalars:scalars' in ents[entity]['components'], entity
            assert ents[entity]['rows'] == knots, entity
    first = checks[0].replay
    k = first.knot_index
    n = len(k)
    np.testing.assert_allclose(_scalars(ents['/plots/cable_length/cable_1'])[:n],
                               first.lengths[k, 0])
    np.testing.assert_allclose(_scalars(ents['/plots/cable_speed/cable_1'])[:n],
                               first.speeds[k, 0])
    np.testing.assert_allclose(_scalars(ents['/plots/tension/cable_1/f'])[:n],
                               first.dynamic.tensions[k, 0])
    lows, highs = (_scalars(ents[f'/plots/tension/cable_1/{n}']) for n in ('min', 'max'))
    assert np.all(lows < highs)
    f, f0 = (_scalars(ents[f'/plots/tension/cable_1/{n}']) for n in ('f', 'f0'))
    assert np.abs(f - f0).max() > 1e-3          # the inertia shows in motion
    assert '/plots/tension/limits/min' in ents and '/plots/tension/limits/max' in ents


def test_atlas_is_drawn(recording, two_legs):
    _, ents, _ = recording
    _, planner, legs = two_legs
    for entity, component in (('/world/atlas/centres', 'Points3D:positions'),
                              ('/world/atlas/edges', 'LineStrips3D:strips'),
                              ('/atlas/params/centres', 'Points2D:positions'),
                              ('/atlas/params/edges', 'LineStrips2D:strips')):
        assert component in ents[entity]['components'], entity
    centres = column(ents['/world/atlas/centres'], 'Points3D:positions')
    assert [len(c) for c in centres] == [len(atlas['params']) for _, atlas in legs]
    assert 'Points3D:colors' in ents['/world/atlas/centres']['components']  # explored vs open


def test_plans_follow_each_other_in_time(two_legs, tmp_path):
    cfg, _, legs = two_legs
    viz = Visualizer.create('save', str(tmp_path / 'x.rrd'))
    viz.log_robot(cfg.robot, cfg.constraint)
    ends = []
    for cable_path, atlas in legs:
        viz.log_plan(cfg.robot, cable_path, atlas, cfg.constraint)  # path parameter as time
        ends.append((viz.time_offset, viz.sample_offset))
    viz.close()
    assert ends[1][0] > ends[0][0] > 0
    assert ends[1][1] == len(legs[0][0]) + len(legs[1][0])
    assert viz.plans == 2


def test_modes():
    assert Visualizer.create('off') is None
    with pytest.raises(ValueError, match='mode'):
        Visualizer.create('spawn')
    with pytest.raises(ValueError, match='path'):
        Visualizer.create('save', '')
    with pytest.raises(ValueError, match='url'):
        Visualizer.create('connect', url='')


def test_connect_mode_sends_to_a_grpc_server(two_legs):
    """Connect to a gRPC server in this process (what a viewer would listen on); no viewer."""
    import socket
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        port = sock.getsockname()[1]
    server = rr.RecordingStream('test_server')
    url = server.serve_grpc(grpc_port=port, server_memory_limit='64MB')
    try:
        cfg, _, legs = two_legs
        viz = Visualizer.create('connect', url=url)
        viz.log_robot(cfg.robot, cfg.constraint)
        viz.log_plan(cfg.robot, legs[0][0], legs[0][1], cfg.constraint)
        assert viz.close() == ''
    finally:
        server.disconnect()


def test_no_viewer_is_ever_spawned():
    """Headless only (the layering test checks that viz/ alone imports rerun)."""
    for path in PACKAGE_DIR.rglob('*.py'):
        assert '.spawn(' not in path.read_text(), path
