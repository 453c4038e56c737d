"""The planner node's parameters: the declared table (defaults, descriptions, units, ranges) and
their validation, kept apart from the Node so that it can be read and tested without ROS.

rclpy does not check ranges or array lengths of array parameters: ``check_parameter`` does, and
``check_parameters`` checks a whole set (it builds the model and the planner settings, so a bad
file fails at start with the reason, and a bad runtime change is rejected with it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.parameters import CONSTRAINT_TYPES, config_from_parameters

from ..files.params_file import DEFAULT_CONFIG, read_parameters, shipped_config_path
from ..planning.planner import PlannerSettings

GEOMETRY_PREFIXES = ('robot.', 'limits.', 'wrench.', 'constraint.')
RERUN_MODES = ('off', 'save', 'connect')
N_WINCHES = 6


class ParameterError(ValueError):
    """The node's parameters are invalid (raised at start)."""


@dataclass(frozen=True)
class Spec:
    """One declared parameter: default (None: not set, dynamically typed), description."""

    default: Any
    description: str
    units: str = ''
    constraints: str = ''
    read_only: bool = False
    dynamic: bool = False


# -- parameter table -------------------------------------------------------------------------
#: no default: geometry values are dynamically typed, checked (type, size, range) by check_parameter
_NUMBERS = None

_GEOMETRY_SPECS = {
    'robot.name': Spec('hexapod', 'name of the robot (diagnostics hardware_id)'),
    'robot.base_anchors': Spec(_NUMBERS, 'base anchors A_i in the base frame, x y z per cable',
                               'm', '18 finite numbers', dynamic=True),
    'robot.platform_anchors': Spec(_NUMBERS, 'platform anchors B_i in the platform frame, x y z '
                                   'per cable', 'm', '18 finite numbers', dynamic=True),
    'limits.length_min': Spec(_NUMBERS, 'smallest cable length d_min', 'm', '1 or 6 numbers > 0',
                              dynamic=True),
    'limits.length_max': Spec(_NUMBERS, 'largest cable length d_max', 'm', '1 or 6 numbers > length_min',
                              dynamic=True),
    'limits.tension_min': Spec(_NUMBERS, 'smallest cable tension f_min', 'N', '1 or 6 numbers >= 0',
                               dynamic=True),
    'limits.tension_max': Spec(_NUMBERS, 'largest cable tension f_max', 'N', '1 or 6 numbers > tension_min',
                               dynamic=True),
    'wrench.center': Spec(_NUMBERS, 'centre w0 of the wrench ellipsoid K (force, moment) in the '
                          'load frame', 'N, N m', '6 finite numbers', dynamic=True),
    'wrench.matrix': Spec(_NUMBERS, 'matrix E of K, row-major (give it or matrix_diagonal)',
                          '1/N^2, 1/(N m)^2', '36 numbers, symmetric positive definite', dynamic=True),
    'wrench.matrix_diagonal': Spec(_NUMBERS, 'diagonal of E (give it or matrix)',
                                   '1/N^2, 1/(N m)^2', '6 numbers > 0', dynamic=True),
    'wrench.load_point': Spec(_NUMBERS, 'load point p_m in the platform frame', 'm',
                              '3 finite numbers', dynamic=True),
    'constraint.type': Spec(_NUMBERS, 'pose constraint', '', ' | '.join(CONSTRAINT_TYPES),
                            dynamic=True),
    'constraint.position': Spec(_NUMBERS, 'slice: fixed platform position', 'm', '3 numbers',
                                dynamic=True),
    'constraint.torsion': Spec(_NUMBERS, 'slice: fixed torsion sigma', 'rad', 'finite',
                               dynamic=True),
    'constraint.sphere_center': Spec(_NUMBERS, 'sphere: centre r_c', 'm', '3 numbers', dynamic=True),
    'constraint.sphere_radius': Spec(_NUMBERS, 'sphere: radius r_s', 'm', '> 0', dynamic=True),
}

_PLANNER_DESCRIPTIONS = {
    'strategy': ('search strategy', '', 'astar | gbf | bfs'),
    'cost': ("path cost ('' = the paper's choice for the constraint)", '',
             "'' | so3 | great_circle | euclidean | squared_euclidean"),
    'chart_radius': ('chart radius r of the atlas', '-', '> 0'),
    'epsilon': ('tangent-plane tolerance epsilon', '-', '> 0'),
    'max_tangent_angle': ('largest angle between neighbouring tangent spaces', 'rad', '> 0'),
    'newton_tolerance': ('Newton projection tolerance', '-', '> 0'),
    'newton_max_iterations': ('Newton projection iterations', '', '>= 1'),
    'max_charts': ('chart budget of one request', '', '1 .. 10000000'),
    'timeout': ('wall-clock budget of one request', 's', '0.001 .. 86400'),
    'slack_weight': ('metric weight of the log-slack variables', '-', '0.001 .. 10'),
    'margin_floor': ('smallest margin searched, fraction of each limit interval', '-', '1e-9 .. 0.5'),
    'max_rotation_step': ('largest rotation between path samples', 'rad', '1e-5 .. 0.5'),
    'max_translation_step': ('largest translation between path samples', 'm', '1e-6 .. 0.1'),
    'smoothing': ('shortcut smoothing of found paths', '', 'bool'),
}

_NODE_SPECS = {
    'frame_id': Spec('base', 'frame of the poses (requests must use it)', '', 'non-empty, no spaces'),
    'trajectory.joint_names': Spec([f'winch_{i + 1}' for i in range(N_WINCHES)],
                                   'the six winch joint names, in cable order', '',
                                   '6 distinct non-empty names', read_only=True),
    'trajectory.max_speed': Spec(0.1, 'largest cable speed', 'm/s', '0 < v <= 100'),
    'trajectory.max_acceleration': Spec(0.25, 'largest cable acceleration', 'm/s^2', '0 < a <= 1000'),
    'trajectory.start_time': Spec(0.1, 'time_from_start of the first point (the start pose, held)',
                                  's', '0 < t <= 60'),
    'trajectory.publish': Spec(True, 'publish the trajectory after a successful plan'),
    'trajectory.stream_rate': Spec(0.0, 'rate of winch_controller/commands (0 = off)', 'Hz',
                                   '0 <= rate <= 1000'),
    'rerun.mode': Spec('off', 'rerun output', '', ' | '.join(RERUN_MODES), read_only=True),
    'rerun.path': Spec('cable_hexapod_planner.rrd', 'the .rrd file (mode save)', '', '',
                       read_only=True),
    'rerun.url': Spec('rerun+http://127.0.0.1:9876/proxy', 'viewer gRPC URL (mode connect)', '', '',
                      read_only=True),
}

_ARRAY_SIZES = {
    'robot.base_anchors': (18,), 'robot.platform_anchors': (18,),
    'limits.length_min': (1, 6), 'limits.length_max': (1, 6),
    'limits.tension_min': (1, 6), 'limits.tension_max': (1, 6),
    'wrench.center': (6,), 'wrench.matrix': (36,), 'wrench.matrix_diagonal': (6,),
    'wrench.load_point': (3,), 'constraint.position': (3,), 'constraint.sphere_center': (3,),
    'constraint.torsion': (1,), 'constraint.sphere_radius': (1,),
}
_POSITIVE = ('limits.length_min', 'limits.length_max', 'limits.tension_max',
             'wrench.matrix_diagonal', 'constraint.sphere_radius')
_SCALAR_RANGES = {
    'trajectory.max_speed': (0.0, 100.0), 'trajectory.max_acceleration': (0.0, 1000.0),
    'trajectory.start_time': (0.0, 60.0),
}


def _numbers(value: Any) -> np.ndarray | None:
    if isinstance(value, (bool, str)) or value is None:
        return None
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        return None
    return arr if arr.ndim == 1 else None


def check_parameter(name: str, value: Any) -> str | None:
    """Why one parameter value is invalid on its own, or None (array sizes and ranges by hand)."""
    if name in _ARRAY_SIZES:
        arr = _numbers(value)
        sizes = _ARRAY_SIZES[name]
        if arr is None:
            return f'{name} must be numeric'
        if arr.size not in sizes:
            return f"{name} must have {' or '.join(map(str, sizes))} numbers, got {arr.size}"
        if not np.all(np.isfinite(arr)):
            return f'{name} must be finite'
        if name in _POSITIVE and np.any(arr <= 0):
            return f'{name} must be > 0'
        if name == 'limits.tension_min' and np.any(arr < 0):
            return f'{name} must be >= 0'
        return None
    if name == 'constraint.type' and value not in CONSTRAINT_TYPES:
        return f"constraint.type must be one of {', '.join(CONSTRAINT_TYPES)}, got {value!r}"
    if name.startswith('queries.'):
        arr = _numbers(value)
        if arr is None or arr.size == 0 or not np.all(np.isfinite(arr)):
            return f'{name} must be a non-empty list of finite numbers'
        return None
    if name.startswith('planner.'):
        try:
            PlannerSettings.from_mapping({name.split('.', 1)[1]: value})
        except (TypeError, ValueError) as exc:
            return f'{name}: {exc}'
        return None
    if name == 'frame_id':
        if not isinstance(value, str) or not value or any(c.isspace() for c in value):
            return 'frame_id must be a non-empty name without spaces'
        return None
    if name == 'trajectory.joint_names':
        names = list(value) if isinstance(value, (list, tuple)) else []
        if len(names) != N_WINCHES or not all(isinstance(n, str) and n for n in names):
            return f'trajectory.joint_names must be {N_WINCHES} non-empty names, got {len(names)}'
        if len(set(names)) != N_WINCHES:
            return 'trajectory.joint_names must be distinct'
        return None
    if name in _SCALAR_RANGES:
        lo, hi = _SCALAR_RANGES[name]
        if not (isinstance(value, float) and math.isfinite(value) and lo < value <= hi):
            return f'{name} must be in ({lo:g}, {hi:g}], got {value!r}'
        return None
    if name == 'trajectory.stream_rate':
        if not (isinstance(value, float) and math.isfinite(value) and 0.0 <= value <= 1000.0):
            return f'trajectory.stream_rate must be in [0, 1000] Hz, got {value!r}'
        return None
    if name == 'rerun.mode' and value not in RERUN_MODES:
        return f"rerun.mode must be one of {', '.join(RERUN_MODES)}, got {value!r}"
    return None


def check_parameters(values: dict[str, Any]) -> str | None:
    """Why a complete parameter set is invalid (each value, then the model and settings)."""
    for name, value in values.items():
        reason = check_parameter(name, value)
        if reason:
            return reason
    try:
        config_from_parameters(model_values(values))
    except ValueError as exc:
        return str(exc)
    try:
        PlannerSettings.from_mapping(planner_values(values))
    except (TypeError, ValueError) as exc:
        return f'planner: {exc}'
    if values.get('rerun.mode') == 'save' and not values.get('rerun.path'):
        return 'rerun.path must be set when rerun.mode is save'
    if values.get('rerun.mode') == 'connect' and not values.get('rerun.url'):
        return 'rerun.url must be set when rerun.mode is connect'
    return None


def model_values(values: dict[str, Any]) -> dict[str, Any]:
    """The flat parameters that config_from_parameters reads (geometry and queries)."""
    return {k: v for k, v in values.items() if k.startswith(GEOMETRY_PREFIXES + ('queries.',))}


def planner_values(values: dict[str, Any]) -> dict[str, Any]:
    return {k.split('.', 1)[1]: v for k, v in values.items() if k.startswith('planner.')}


def _freeze(value: Any) -> Any:
    if isinstance(value, (list, tuple, np.ndarray)) or type(value).__name__ == 'array':
        return tuple(value)
    return value


def _default_values() -> dict[str, Any]:
    """Flat parameters of the shipped default config."""
    return read_parameters(shipped_config_path(DEFAULT_CONFIG))
