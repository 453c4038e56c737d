"""The robot, its pose constraint and named queries from flat, dotted ROS parameter names (SI).

A parameters file's nested mappings flatten to these names (arrays are flat, as ROS
parameters cannot be nested lists); :mod:`..files.params_file` reads the file:

- robot.name, robot.base_anchors (18, m), robot.platform_anchors (18, m)
- limits.length_min / length_max (m), limits.tension_min / tension_max (N): 6 values or one
- wrench.center (6: N, N m), wrench.matrix (36, row-major) or wrench.matrix_diagonal (6),
  wrench.load_point (3, m, platform frame)
- constraint.type: slice | sphere | sphere_free_torsion | free; slice: constraint.position (3),
  constraint.torsion (rad); sphere: constraint.sphere_center (3), constraint.sphere_radius
- queries.<name>: constraint parameters of a named pose
- planner.*: planner settings, kept as given
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from .constraints import (
    FreeConstraint,
    ParametricConstraint,
    SliceConstraint,
    SphereConstraint,
)
from .robot import N_CABLES, HexapodRobot, ModelError, WrenchEllipsoid

CONSTRAINT_TYPES = ('slice', 'sphere', 'sphere_free_torsion', 'free')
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
_FIELD_RE = re.compile(r'\b(' + '|'.join(_FIELD_KEYS) + r')\b')


@dataclass(frozen=True)
class PlannerConfig:
    """A robot, its pose constraint, named query poses (constraint parameters) and planner settings."""

    robot: HexapodRobot
    constraint: ParametricConstraint
    queries: dict[str, np.ndarray]
    planner: dict[str, Any] = field(default_factory=dict)
    source: Path | None = None

    def query_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(p, tau) of a named query."""
        if name not in self.queries:
            raise ModelError(f"unknown query {name!r}; known: {', '.join(self.queries) or 'none'}")
        return self.constraint.pose(self.queries[name])


def _array(params: Mapping[str, Any], key: str, size: int, scalar_ok: bool = False) -> np.ndarray:
    if key not in params:
        raise ModelError(f'missing parameter {key}')
    try:
        arr = np.asarray(params[key])
    except ValueError as exc:  # ragged nesting
        raise ModelError(f'{key} must be a flat list of numbers') from exc
    if arr.dtype.kind not in 'iuf':  # e.g. YAML 1.1 reads 1.0e4 (no exponent sign) as a string
        raise ModelError(f'{key} must be numeric, got {params[key]!r}')
    arr = arr.astype(float)
    if scalar_ok and arr.ndim == 0:
        arr = np.full(size, float(arr))
    arr = np.atleast_1d(arr)
    if arr.shape != (size,):
        raise ModelError(f"{key} must have {size} number{'s' if size > 1 else ''}, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ModelError(f'{key} must be finite')
    return arr


def _scalar(params: Mapping[str, Any], key: str) -> float:
    return float(_array(params, key, 1)[0])


def _robot(params: Mapping[str, Any]) -> HexapodRobot:
    if ('wrench.matrix' in params) == ('wrench.matrix_diagonal' in params):
        raise ModelError('give exactly one of wrench.matrix and wrench.matrix_diagonal')
    if 'wrench.matrix' in params:
        matrix = _array(params, 'wrench.matrix', 36).reshape(6, 6)
    else:
        matrix = np.diag(_array(params, 'wrench.matrix_diagonal', 6))
    center, load_point = _array(params, 'wrench.center', 6), _array(params, 'wrench.load_point', 3)
    anchors = {n: _array(params, f'robot.{n}', 3 * N_CABLES).reshape(N_CABLES, 3)
               for n in ('base_anchors', 'platform_anchors')}
    limits = {n: _array(params, f'limits.{n}', N_CABLES, scalar_ok=True)
              for n in ('length_min', 'length_max', 'tension_min', 'tension_max')}
    try:
        ellipsoid = WrenchEllipsoid(center, matrix, load_point)
        return HexapodRobot(**anchors, **limits, ellipsoid=ellipsoid, name=str(params.get('robot.name', 'hexapod')))
    except ModelError as exc:  # name the parameters, not the model's fields
        raise ModelError(_FIELD_RE.sub(lambda m: _FIELD_KEYS[m.group(1)], str(exc))) from exc


def _constraint(params: Mapping[str, Any]) -> ParametricConstraint:
    kind = params.get('constraint.type')
    if kind not in CONSTRAINT_TYPES:
        raise ModelError(f"constraint.type must be one of {', '.join(CONSTRAINT_TYPES)}, got {kind!r}")
    try:
        if kind == 'slice':
            return SliceConstraint(_array(params, 'constraint.position', 3), _scalar(params, 'constraint.torsion'))
        if kind == 'free':
            return FreeConstraint()
        return SphereConstraint(
            _array(params, 'constraint.sphere_center', 3),
            _scalar(params, 'constraint.sphere_radius'),
            free_torsion=(kind == 'sphere_free_torsion'),
        )
    except ModelError:
        raise
    except ValueError as exc:
        raise ModelError(f'constraint: {exc}') from exc


def config_from_parameters(params: Mapping[str, Any], source: Path | None = None) -> PlannerConfig:
    """Build and validate a PlannerConfig from flat dotted parameter names (YAML or ROS node)."""
    robot = _robot(params)
    constraint = _constraint(params)
    queries = {
        key.split('.', 1)[1]: _array(params, key, constraint.dim)
        for key in params if key.startswith('queries.')
    }
    planner = {key.split('.', 1)[1]: value for key, value in params.items() if key.startswith('planner.')}
    return PlannerConfig(robot, constraint, queries, planner, source)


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
