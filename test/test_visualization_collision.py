"""Rerun output with a collision model: the obstacles, the body and the cables by clearance."""
from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.model.pose_parameters import ConstraintParams
from cable_hexapod_planner.planning.planner import Planner
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.viz.rerun_recording import Visualizer
import numpy as np
from test_visualization import column, read_rrd


def test_obstacles_body_and_clearance_are_drawn(tmp_path):
    cfg = load_config(shipped_config_path('robot2_obstacles'))
    planner = Planner(cfg.robot, cfg.constraint, PlannerSettings(strategy='gbf'),
                      collision=cfg.collision)
    result = planner.plan(ConstraintParams(cfg.queries['q2']), ConstraintParams(cfg.queries['q3']))
    assert result.success, result.message
    path = tmp_path / 'scene.rrd'
    viz = Visualizer.create('save', str(path))
    viz.log_robot(cfg.robot, cfg.constraint, cfg.collision)
    viz.log_plan(cfg.robot, result.path, None, cfg.constraint, collision=cfg.collision)
    viz.close()
    ents = read_rrd(path)
    for entity, component in (('/world/obstacles/probe', 'Ellipsoids3D:half_sizes'),
                              ('/world/obstacles/lamp', 'Ellipsoids3D:half_sizes'),
                              ('/world/obstacles/table', 'Boxes3D:half_sizes'),
                              ('/world/obstacles/floor', 'Mesh3D:vertex_positions'),
                              ('/world/platform/body', 'Mesh3D:vertex_positions')):
        assert component in ents[entity]['components'], entity
        assert ents[entity]['static'], entity
    clearance = ents['/world/cable_clearance']
    assert {'time', 'sample'} <= clearance['timelines']
    assert clearance['rows'] == ents['/world/cables']['rows']
    labels = column(clearance, 'LineStrips3D:labels')
    least = min(float(text.split()[0]) for row in labels for text in row)   # margins [mm]
    assert 0.0 < least < 10.0                # the path passes the probe, keeping its clearance
    expected = cfg.collision.cable_margins(result.path.positions, result.path.rotations).min()
    assert least >= 1e3 * expected - 0.05 and np.isfinite(least)
