"""
The collision model from flat, dotted parameter names (collision.*, collision.<name>.*).

Obstacles are listed as Nav2 lists its plugins: ``collision.obstacles: [table, wall]``, then per
name ``collision.table.type``, ``.pose``, ``.size``, ``.radius``, ``.length``, ``.normal``,
``.file``, ``.scale``, ``.base_structure``.  Every name and value is checked against its row of
:mod:`..settings` (one row per field stands for every obstacle), then by the model itself.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .collision import (check_obstacle_name, CollisionModel, make_obstacle, make_platform,
                        OBSTACLE_FIELDS, PLATFORM_FIELDS)
from .robot import HexapodRobot, ModelError
from .. import settings

PREFIX = 'collision.'
#: the fields every obstacle has, whatever its type
_COMMON_FIELDS = ('type', 'pose', 'base_structure')


def obstacle_of(name: str) -> str:
    """Return the obstacle a parameter belongs to ('' for the fixed collision.* rows)."""
    return next((member for pattern in settings.OBSTACLE
                 if (member := settings.family_member(pattern, name))), '')


def listed_only(params: Mapping[str, Any]) -> dict[str, Any]:
    """
    Return the parameters without those of obstacles that collision.obstacles does not list.

    A node keeps the parameters of an obstacle taken off the list at runtime; they wait there.
    """
    names = set(params.get(f'{PREFIX}obstacles') or ())
    return {k: v for k, v in params.items() if obstacle_of(k) in names | {''}}


def _plain(value: Any) -> Any:
    if isinstance(value, (str, bool, int, float)) or value is None:
        return value
    return value.tolist() if hasattr(value, 'tolist') else list(value)


def _without_defaults(key: str, values: dict[str, Any], keep: tuple[str, ...]) -> dict[str, Any]:
    """
    Return the fields of ``keep``; any other field must be unset or keep its row's default.

    A node declares every field, so a body or obstacle type's foreign fields hold defaults.
    """
    out = {}
    for name, value in values.items():
        if name in keep:
            out[name] = value
        elif value != _plain(settings.row(f'{key}.{name}').default):
            out[name] = value       # refused by the model with its reason
    return out


def collision_from_parameters(robot: HexapodRobot, params: Mapping[str, Any],
                              base_dir: str | Path | None = None) -> CollisionModel:
    """
    Build and validate the collision model of the collision.* parameters (unset: defaults).

    Relative mesh files are taken from ``base_dir`` (the parameter file's folder).  ModelError
    with one line naming the parameter: an unknown name, a value its row refuses, an obstacle
    that is not listed, a field its type does not have, a missing field, or what the model
    refuses (a non-unit quaternion, a missing mesh file, an anchor inside an obstacle, ...).
    """
    values = {k: _plain(v) for k, v in params.items() if k.startswith(PREFIX) and v is not None}
    for key, value in values.items():
        try:
            reason = settings.row(key).problem(value, key)
        except KeyError:
            raise ModelError(f'{key}: unknown parameter') from None
        if reason:
            raise ModelError(reason)
    names = list(values.get(f'{PREFIX}obstacles', []))
    for name in names:
        check_obstacle_name(name)
    for key in values:
        owner = obstacle_of(key)
        if owner and owner not in names:
            raise ModelError(f"{key}: '{owner}' is not listed in collision.obstacles")
    short = {k[len(PREFIX):]: v for k, v in values.items()}
    platform = {k.split('.', 1)[1]: v for k, v in short.items() if k.startswith('platform.')}
    shape_type = platform.pop('type', settings.row('collision.platform.type').default)
    if shape_type in PLATFORM_FIELDS:
        platform = _without_defaults('collision.platform', platform, PLATFORM_FIELDS[shape_type])
    obstacles = []
    for name in names:
        fields = {k.split('.', 1)[1]: v for k, v in short.items() if k.startswith(name + '.')}
        if 'type' not in fields:
            raise ModelError(f'collision.{name}.type is required '
                             f"({' | '.join(OBSTACLE_FIELDS)})")
        kind = fields.pop('type')
        keep = _COMMON_FIELDS + OBSTACLE_FIELDS.get(kind, ())
        obstacles.append(make_obstacle(name, kind, base_dir=base_dir,
                                       **_without_defaults(f'collision.{name}', fields, keep)))
    scalars = ('cable_radius', 'clearance', 'anchor_exclusion', 'anchor_clearance',
               'cable_cable', 'cable_platform')
    return CollisionModel(robot, platform=make_platform(robot, shape_type, **platform),
                          obstacles=obstacles, **{n: short[n] for n in scalars if n in short})
