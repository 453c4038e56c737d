"""
The robot, its pose constraint and named queries from flat, dotted ROS parameter names (SI).

A parameters file's nested mappings flatten to these names (arrays are flat, as ROS
parameters cannot be nested lists); :mod:`..files.params_file` reads the file.  The names,
sizes and ranges are the rows of :mod:`..settings` (robot.*, limits.*, wrench.*,
constraint.*, queries.*, collision.*); planner.* values are kept as given for the planner's
settings.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import re
from typing import Any, Mapping

import numpy as np

from .collision import CollisionModel
from .collision_parameters import collision_from_parameters
from .constraints import FreeConstraint, ParametricConstraint, SliceConstraint, SphereConstraint
from .feasibility import singular_everywhere
from .pose_parameters import convert_params
from .robot import HexapodRobot, LIMIT_NAMES, ModelError, N_CABLES, WrenchEllipsoid
from .. import settings

CONSTRAINT_TYPES = settings.row('constraint.type').choices
# model field names (as in ModelError messages) -> parameter names
_FIELD_KEYS = {
    'base_anchors': 'robot.base_anchors',
    'platform_anchors': 'robot.platform_anchors',
    'length_min': 'limits.length_min',
    'length_max': 'limits.length_max',
    'tension_min': 'limits.tension_min',
    'tension_max': 'limits.tension_max',
    'center': 'wrench.center',
    'matrix': 'wrench.matrix',
    'load_point': 'wrench.load_point',
}
_FIELD_RE = re.compile(r'(?<![.\w])(' + '|'.join(_FIELD_KEYS) + r')\b')


@dataclass(frozen=True)
class PlannerConfig:
    """
    A robot, its pose constraint, named query poses, planner settings and its collision model.

    The query poses are given as constraint parameters.  ``collision`` None: not checked.
    """

    robot: HexapodRobot
    constraint: ParametricConstraint
    queries: dict[str, np.ndarray]
    planner: dict[str, Any] = field(default_factory=dict)
    source: Path | None = None
    collision: CollisionModel | None = None

    def query_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(p, tau) of a named query."""
        if name not in self.queries:
            raise ModelError(f"unknown query {name!r}; known: {', '.join(self.queries) or 'none'}")
        return self.constraint.pose(self.queries[name])


def _numbers(params: Mapping[str, Any], key: str) -> np.ndarray:
    """Return the value of a numeric parameter, checked against its row (sizes, bounds, finite)."""
    if key not in params:
        raise ModelError(f'missing parameter {key}')
    value = params[key]
    value = value.tolist() if isinstance(value, np.ndarray) else value
    try:
        settings.check(key, list(value) if isinstance(value, tuple) else value)
    except settings.SettingError as exc:
        raise ModelError(str(exc)) from None
    return np.atleast_1d(np.asarray(value, dtype=float))


def _limit(params: Mapping[str, Any], key: str) -> np.ndarray | float:
    """Return a limit given for every cable or once for all of them."""
    arr = _numbers(params, key)
    return float(arr[0]) if arr.size == 1 else arr


def _robot(params: Mapping[str, Any]) -> HexapodRobot:
    if ('wrench.matrix' in params) == ('wrench.matrix_diagonal' in params):
        raise ModelError('give exactly one of wrench.matrix and wrench.matrix_diagonal')
    if 'wrench.matrix' in params:
        matrix = _numbers(params, 'wrench.matrix').reshape(6, 6)
    else:
        matrix = np.diag(_numbers(params, 'wrench.matrix_diagonal'))
    center, load_point = _numbers(params, 'wrench.center'), _numbers(params, 'wrench.load_point')
    anchors = {n: _numbers(params, f'robot.{n}').reshape(N_CABLES, 3)
               for n in ('base_anchors', 'platform_anchors')}
    limits = {n: _limit(params, f'limits.{n}') for n in LIMIT_NAMES}
    name = params.get('robot.name', settings.row('robot.name').default)
    try:
        settings.check('robot.name', name)
        ellipsoid = WrenchEllipsoid(center, matrix, load_point)
        return HexapodRobot(**anchors, **limits, ellipsoid=ellipsoid, name=name)
    except ModelError as exc:  # name the parameters, not the model's fields
        raise ModelError(_FIELD_RE.sub(lambda m: _FIELD_KEYS[m.group(1)], str(exc))) from exc
    except settings.SettingError as exc:
        raise ModelError(str(exc)) from None


def _constraint(params: Mapping[str, Any], kind: str | None = None) -> ParametricConstraint:
    """Build the constraint of constraint.type (or ``kind``) from its constraint.* values."""
    kind = params.get('constraint.type') if kind is None else kind
    try:
        settings.check('constraint.type', kind)
    except settings.SettingError as exc:
        raise ModelError(str(exc)) from None
    try:
        if kind == 'slice':
            return SliceConstraint(_numbers(params, 'constraint.position'),
                                   float(_numbers(params, 'constraint.torsion')[0]))
        if kind == 'free':
            return FreeConstraint()
        return SphereConstraint(
            _numbers(params, 'constraint.sphere_center'),
            float(_numbers(params, 'constraint.sphere_radius')[0]),
            free_torsion=(kind == 'sphere_free_torsion'),
        )
    except ModelError:
        raise
    except ValueError as exc:
        raise ModelError(f'constraint: {exc}') from exc


def _relatives(params: Mapping[str, Any], size: int) -> list[tuple[str, ParametricConstraint]]:
    """Return (type, constraint) of the ``size``-parameter constraints the values define."""
    out = []
    for kind in CONSTRAINT_TYPES:
        try:
            relative = _constraint(params, kind)
        except ModelError:
            continue    # its constraint.* parameters are not all there
        if relative.dim == size:
            out.append((kind, relative))
    return out


def _query(params: Mapping[str, Any], key: str, constraint: ParametricConstraint) -> np.ndarray:
    """
    Return a named query as parameters of the constraint.

    A query written for a relative of the constraint that the parameters also define (the
    sphere's q2 when constraint.type is free or sphere_free_torsion, a slice's angles when it
    is free) is converted, as the command line's --constraint does; the pose stays the same.
    """
    lam = _numbers(params, key)
    if lam.size == constraint.dim:
        return lam
    wanted = f"{key} must have {constraint.dim} number{'s' if constraint.dim > 1 else ''}"
    relatives = _relatives(params, lam.size)
    if len(relatives) != 1:
        raise ModelError(f'{wanted}, got {lam.size}')
    kind, relative = relatives[0]
    try:
        return convert_params(lam, relative, constraint)
    except ValueError as exc:
        raise ModelError(f'{wanted}, or be a pose of it as {kind} parameters; as {kind} '
                         f'parameters it is not: {exc}') from None


def config_from_parameters(params: Mapping[str, Any], source: Path | None = None) -> PlannerConfig:
    """Build and validate a PlannerConfig from flat dotted parameter names (YAML or ROS node)."""
    robot = _robot(params)
    if singular_everywhere(robot):
        raise ModelError('robot.base_anchors and robot.platform_anchors make the force Jacobian J '
                         'singular at every pose tried: no pose is wrench-feasible')
    constraint = _constraint(params)
    queries = {key.split('.', 1)[1]: _query(params, key, constraint)
               for key in params if key.startswith('queries.')}
    planner = {key.split('.', 1)[1]: value for key, value in params.items()
               if key.startswith('planner.')}
    collision = collision_from_parameters(robot, params, None if source is None
                                          else Path(source).parent)
    return PlannerConfig(robot, constraint, queries, planner, source, collision)


def flatten(tree: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """Nested mappings to dotted keys, as ROS 2 does with parameter files."""
    flat: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat
