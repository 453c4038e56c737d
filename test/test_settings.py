"""
The one settings table: each row's rule, and everything derived from the rows.

The dataclasses, the model's validation, the ROS descriptors, the command-line options and the
README tables all come from settings.py; these tests hold them to it.
"""
from dataclasses import fields
import math
from pathlib import Path

from cable_hexapod_planner import settings
from cable_hexapod_planner.atlas.atlas import AtlasParameters
from cable_hexapod_planner.cli import main as cli
from cable_hexapod_planner.cli.settings_table import markdown
from cable_hexapod_planner.files.params_file import load_config, shipped_config_path
from cable_hexapod_planner.planning.planner_settings import PlannerSettings
from cable_hexapod_planner.planning.search import Strategy
from cable_hexapod_planner.planning.trajectory import TrajectoryLimits
from cable_hexapod_planner.ros.parameters import descriptor
import numpy as np
import pytest

README = Path(__file__).resolve().parents[1] / 'README.md'


def test_every_row_names_its_section_and_describes_itself():
    for name, r in settings.SETTINGS.items():
        assert r.name == name and r.description, name
        if r.kind == 'float' or (r.kind == 'floats' and r.low is not None):
            assert r.unit, f'{name}: a quantity has a unit (counts, kind int, have none)'
        if r.default is not None:
            assert not r.problem(list(r.default) if isinstance(r.default, tuple) else r.default), \
                f'{name}: its default breaks its own rule'


@pytest.mark.parametrize('name, value, fragment', [
    ('planner.margin_floor', 0.0, 'planner.margin_floor must be in [1e-09, 0.5], got 0.0'),
    ('planner.margin_floor', math.nan, 'must be in'),
    ('planner.max_tangent_angle', math.pi / 2, 'in (0, 1.5708)'),
    ('planner.newton_max_iterations', 2.5, 'must be an integer'),
    ('planner.smoothing', 1, 'true or false'),
    ('planner.strategy', 'rrt', "planner.strategy must be one of 'astar', 'gbf', 'bfs'"),
    ('limits.tension_min', [0.1] * 5 + [-0.1], 'limits.tension_min must be >= 0'),
    ('limits.length_min', [0.0], 'limits.length_min must be > 0'),
    ('limits.length_max', [1.0, 2.0], 'must have 1 or 6 numbers, got 2'),
    ('robot.base_anchors', [[0.0] * 3] * 6, 'must be numeric'),
    ('wrench.center', [0.0, 0.0, math.inf, 0.0, 0.0, 0.0], 'must be finite'),
    ('trajectory.joint_names', ['a'] * 6, 'must be distinct'),
    ('frame_id', 'base link', 'without spaces'),
    ('queries.anything', ['x'], 'must be numeric'),
])
def test_rows_refuse_bad_values_with_one_line_naming_the_parameter(name, value, fragment):
    with pytest.raises(settings.SettingError) as info:
        settings.check(name, value)
    message = str(info.value)
    assert fragment in message and '\n' not in message
    assert message.startswith(name)


def test_tension_min_may_be_zero_and_the_model_agrees():
    """One truth: the row says >= 0, so the robot takes f_min = 0 (tensions stay > 0)."""
    settings.check('limits.tension_min', 0.0)
    cfg = load_config(shipped_config_path('robot2_sphere'))
    from dataclasses import replace
    robot = replace(cfg.robot, tension_min=np.zeros(6))
    assert np.all(robot.tension_min == 0.0)


def test_planner_settings_are_the_planner_rows():
    rows = settings.section(settings.PLANNER, 'planner')
    assert [f.name for f in fields(PlannerSettings)] == list(rows)
    defaults = PlannerSettings()
    for f in fields(PlannerSettings):
        assert getattr(defaults, f.name) == rows[f.name].default
    assert tuple(s.value for s in Strategy) == rows['strategy'].choices
    # the atlas's defaults are the same rows (one chart radius, one Newton tolerance)
    assert defaults.atlas_parameters() == AtlasParameters()


def test_trajectory_limits_are_their_rows():
    rows = settings.section(settings.TRAJECTORY, 'trajectory')
    limits = TrajectoryLimits()
    assert set(TrajectoryLimits.names()) <= set(rows)
    for name in TrajectoryLimits.names():
        value = getattr(limits, name)
        if rows[name].kind == 'floats':     # one number for every winch, kept per winch
            assert value == (rows[name].default,) * 6, name
        else:
            assert value == rows[name].default, name
    assert limits.time_scaling == 'time_optimal'
    assert settings.row('trajectory.time_scaling').choices == ('time_optimal', 'quasi_static')


def test_the_shipped_configs_carry_the_dynamics_and_the_winch_limits():
    from cable_hexapod_planner.files.params_file import read_parameters
    from cable_hexapod_planner.model.dynamics import PARAMETERS, PlatformDynamics

    for name in ('robot1_slice', 'robot2_sphere'):
        params = read_parameters(shipped_config_path(name))
        for key in PARAMETERS + ('trajectory.max_speed', 'trajectory.max_acceleration',
                                 'trajectory.time_scaling'):
            assert key in params, (name, key)
            settings.check(key, params[key])
        PlatformDynamics.from_parameters(params)
        TrajectoryLimits.from_parameters(params)


def test_ros_descriptors_carry_the_ranges_of_the_rows():
    d = descriptor('planner.margin_floor')
    r = settings.row('planner.margin_floor')
    assert d.floating_point_range[0].from_value == r.low
    assert d.floating_point_range[0].to_value == r.high
    assert d.additional_constraints == r.rule() and '[-]' in d.description
    i = descriptor('planner.max_charts')
    assert (i.integer_range[0].from_value, i.integer_range[0].to_value) == (1, 10_000_000)
    assert descriptor('limits.tension_min').dynamic_typing
    assert descriptor('rerun.mode').read_only and not descriptor('planner.strategy').read_only
    assert descriptor('trajectory.max_speed').description.endswith('[m/s]')
    assert descriptor('trajectory.max_speed').dynamic_typing   # one number or one per winch


def test_command_line_options_come_from_the_rows(capsys):
    with pytest.raises(SystemExit):
        cli.main(['plan', '--help'])
    text = ' '.join(capsys.readouterr().out.split())
    assert settings.row('planner.max_charts').description in text
    assert '{astar,gbf,bfs}' in text
    code = cli.main(['plan', '--start', 'q1', '--goal', 'q2', '-p', 'planner.margin_floor:=0.9'])
    assert code == 2
    assert 'planner.margin_floor must be in [1e-09, 0.5], got 0.9' in capsys.readouterr().err


def test_readme_tables_are_the_rows():
    """The README shows exactly what `cable-hexapod-planner settings --markdown` prints."""
    assert markdown() in README.read_text()
