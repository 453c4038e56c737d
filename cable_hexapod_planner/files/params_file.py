"""
ROS 2 parameter files (``/**: ros__parameters:``, SI units).

Reading them and finding the shipped ones, in every install mode (source tree, pip, colcon).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from ..model.parameters import config_from_parameters, flatten, PlannerConfig
from ..model.robot import ModelError

PACKAGE = 'cable_hexapod_planner'
DEFAULT_CONFIG = 'robot2_sphere.yaml'


def read_parameters(path: str | Path) -> dict[str, Any]:
    """Flat, dotted parameters of the first section holding ``ros__parameters``."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f'missing file {path}')
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ModelError(f'cannot read {path}: {str(exc).splitlines()[0]}') from exc
    sections = [v['ros__parameters'] for v in doc.values()
                if isinstance(v, Mapping) and isinstance(v.get('ros__parameters'), Mapping)] \
        if isinstance(doc, Mapping) else []
    if not sections:
        raise ModelError(f"{path} has no '/**: ros__parameters:' section")
    return flatten(sections[0])


def load_config(path: str | Path) -> PlannerConfig:
    """Read the robot, constraint, queries and planner settings of a parameters file."""
    return config_from_parameters(read_parameters(path), source=Path(path))


def shipped_config_path(name: str = DEFAULT_CONFIG) -> Path:
    """Path of a shipped config (source tree, pip or colcon install); ``.yaml`` may be omitted."""
    if not name.endswith(('.yaml', '.yml')):
        name += '.yaml'
    package_dir = Path(__file__).resolve().parents[1]
    candidates = [package_dir / 'config' / name, package_dir.parent / 'config' / name]
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory(PACKAGE)) / 'config' / name)
    except Exception:  # noqa: BLE001 - ament index absent or package not registered
        pass
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise ModelError(f'missing file {name}: shipped config not found in '
                     + ', '.join(map(str, candidates)))
