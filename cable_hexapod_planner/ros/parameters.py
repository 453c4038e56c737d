"""
The node's parameters: declared from the rows of :mod:`...settings`, validated as one set.

Every parameter the node declares is a row of the settings table (queries.<name> share one
row, so do collision.<obstacle>.<field>); its ROS descriptor (description with unit,
constraint text, FloatingPointRange or IntegerRange, read-only, dynamic typing for the
geometry's numbers) is made here from the row.
:func:`build_configuration` turns a complete set of values into what the node runs with, or
refuses it with one reason: a runtime change is validated by building exactly what will be
applied.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from .. import settings
from ..files.params_file import DEFAULT_CONFIG, read_parameters, shipped_config_path
from ..model.collision_parameters import listed_only
from ..model.dynamics import PlatformDynamics
from ..model.parameters import config_from_parameters, PlannerConfig
from ..planning.planner import Planner
from ..planning.planner_settings import PlannerSettings
from ..planning.trajectory import TrajectoryLimits

#: parameters that define the robot model: a change rebuilds it and drops the atlas
GEOMETRY_PREFIXES = ('robot.', 'limits.', 'wrench.', 'constraint.')
#: parameters of the collision model: a change re-checks the atlas's edges, the atlas is kept
COLLISION_PREFIX = 'collision.'


class ParameterError(ValueError):
    """The node's parameters are invalid (raised at start with the reason)."""


@dataclass(frozen=True)
class NodeSettings:
    """The node's own parameters (frame, winches, timing and the platform's dynamics)."""

    frame_id: str
    joint_names: tuple[str, ...]
    limits: TrajectoryLimits
    body: PlatformDynamics
    publish: bool
    stream_rate: float


@dataclass(frozen=True)
class NodeConfiguration:
    """Everything a set of parameter values determines, built and validated together."""

    config: PlannerConfig
    planner: PlannerSettings
    node: NodeSettings
    geometry: tuple
    rerun: dict[str, str]
    #: a planner built for this geometry and these settings: validation builds what the node
    #: applies when the geometry changes
    fresh_planner: Planner
    collision: tuple = ()


def descriptor(name: str) -> ParameterDescriptor:
    """Return the ROS descriptor of a parameter, from its row."""
    r = settings.row(name)
    text = f'{r.description} [{r.unit}]' if r.unit else r.description
    out = ParameterDescriptor(description=text, additional_constraints=r.rule(),
                              read_only=r.read_only,
                              dynamic_typing=r.default is None or r.kind == 'floats')
    if r.kind == 'float' and r.low is not None and r.high is not None:
        out.floating_point_range = [FloatingPointRange(from_value=float(r.low),
                                                       to_value=float(r.high), step=0.0)]
    elif r.kind == 'int' and r.low is not None and r.high is not None:
        out.integer_range = [IntegerRange(from_value=int(r.low), to_value=int(r.high), step=1)]
    return out


def declared_defaults(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """
    Name -> default of every parameter to declare, given the overrides (name -> value).

    Geometry, dynamics and queries default to the shipped config, unless the overrides define a
    robot of their own (its anchors: then every geometry and dynamics value must come from
    them, nothing is mixed in from the default robot), a wrench matrix, or other queries or
    another constraint.  Planner and trajectory settings default to the shipped config's, the
    rest to their rows.  Every field of each obstacle of collision.obstacles (the overrides',
    else the shipped config's) is declared, unset unless given, so that any of them may
    change at runtime.
    """
    shipped = read_parameters(shipped_config_path(DEFAULT_CONFIG))
    if {'robot.base_anchors', 'robot.platform_anchors'} & set(overrides):
        shipped = {k: v for k, v in shipped.items()
                   if not k.startswith(GEOMETRY_PREFIXES + ('queries.', 'dynamics.'))}
    if {'wrench.matrix', 'wrench.matrix_diagonal'} & set(overrides):
        shipped.pop('wrench.matrix', None)
        shipped.pop('wrench.matrix_diagonal', None)
    if any(n.startswith('queries.') for n in overrides) or 'constraint.type' in overrides:
        shipped = {k: v for k, v in shipped.items() if not k.startswith('queries.')}
    names = {n for n in settings.SETTINGS if n not in settings.FAMILIES}
    names |= {n for n in shipped | dict.fromkeys(overrides) if n.startswith('queries.')}
    obstacles = overrides.get('collision.obstacles', shipped.get('collision.obstacles')) or ()
    names |= {pattern.replace('*', name) for name in obstacles for pattern in settings.OBSTACLE}
    defaults = {}
    for name in sorted(names):
        r = settings.row(name)
        value = shipped.get(name, r.default)
        if r.kind == 'float' and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)        # typed DOUBLE: the file's 60 means 60.0
        defaults[name] = list(value) if isinstance(value, tuple) else value
    return defaults


def check_parameter(name: str, value: Any) -> str:
    """Why one value is invalid on its own ('' when it is fine, or for an unknown name)."""
    try:
        r = settings.row(name)
    except KeyError:
        return ''
    return r.problem(_plain(value), name)


def build_configuration(values: dict[str, Any]) -> NodeConfiguration:
    """
    Build the configuration of a complete set of values.

    ParameterError with the first reason.
    """
    values = {k: _plain(v) for k, v in values.items()}
    for name, value in values.items():
        reason = check_parameter(name, value)
        if reason:
            raise ParameterError(reason)
    try:
        config = config_from_parameters(listed_only(
            {k: v for k, v in values.items()
             if k.startswith(GEOMETRY_PREFIXES + ('queries.', COLLISION_PREFIX))}))
        planner = PlannerSettings.from_mapping(
            {k.split('.', 1)[1]: v for k, v in values.items() if k.startswith('planner.')})
        limits = TrajectoryLimits.from_parameters(values)
        body = PlatformDynamics.from_parameters(values)
        fresh = Planner(config.robot, config.constraint, planner, collision=config.collision)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    rerun = {n: values[f'rerun.{n}'] for n in settings.section(settings.NODE, 'rerun')}
    if rerun['mode'] == 'save' and not rerun['path']:
        raise ParameterError('rerun.path must be set when rerun.mode is save')
    if rerun['mode'] == 'connect' and not rerun['url']:
        raise ParameterError('rerun.url must be set when rerun.mode is connect')
    node = NodeSettings(frame_id=values['frame_id'],
                        joint_names=tuple(values['trajectory.joint_names']), limits=limits,
                        body=body,
                        publish=values['trajectory.publish'],
                        stream_rate=values['trajectory.stream_rate'])
    geometry = tuple(sorted((k, _frozen(v)) for k, v in values.items()
                            if k.startswith(GEOMETRY_PREFIXES)))
    collision = tuple(sorted((k, _frozen(v)) for k, v in listed_only(values).items()
                             if k.startswith(COLLISION_PREFIX)))
    return NodeConfiguration(config, planner, node, geometry, rerun, fresh, collision)


def _plain(value: Any) -> Any:
    """
    Return a parameter value as plain Python.

    ROS gives arrays as array.array or numpy arrays.
    """
    if isinstance(value, (str, bool, int, float)) or value is None:
        return value
    return list(value)


def _frozen(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value
