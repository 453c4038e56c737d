"""
path.json, the planner's output document: written and read here and nowhere else.

Fields (SI units, base frame, quaternions x y z w): ``format_version``, ``status``,
``message``, ``cost`` (null when none), ``stats``, ``poses`` (position, orientation),
``params`` (the constraint's lambda), ``cable_lengths``, ``f0``, ``tension_min`` and
``tension_max`` (= f0 -/+ v, the envelope of Fig. 7), ``path_parameter``; what the caller adds
(``start``, ``goal``, ``constraint`` (parameter names), ``config``, ``atlas``).  A document
without ``format_version`` is read as version 1 (the same fields).
"""

from __future__ import annotations

from dataclasses import dataclass
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..model.constraints import ParametricConstraint
from ..model.orientation import quaternion_to_matrix, so3_distance, tilt_torsion_to_matrix
from ..model.robot import N_CABLES
from ..planning.cable_path import CablePath
from ..planning.planner import PlanResult

FORMAT_VERSION = 1
#: tolerance [m, rad] of the check that a path.json's poses lie on the config's constraint
ON_CONSTRAINT_TOL = 1e-4


def poses_field(positions: np.ndarray, quaternions: np.ndarray) -> list[dict]:
    """Return the ``poses`` of a document: position [m] and orientation (x, y, z, w) per sample."""
    return [{'position': p.tolist(), 'orientation': q.tolist()}
            for p, q in zip(np.asarray(positions, float), np.asarray(quaternions, float))]


def path_fields(path: CablePath | None) -> dict[str, Any]:
    """Return the per-sample fields of a document (empty lists without a path)."""
    if path is None:
        return {'poses': [], 'cable_lengths': [], 'tension_min': [], 'tension_max': []}
    return {'poses': poses_field(path.positions, path.quaternions),
            'params': path.params.tolist(), 'cable_lengths': path.cable_lengths.tolist(),
            'f0': path.f0.tolist(), 'tension_min': path.tension_min.tolist(),
            'tension_max': path.tension_max.tolist(), 'path_parameter': path.s.tolist()}


def header(status: str, message: str, cost: float) -> dict[str, Any]:
    """Return the fields every document starts with."""
    return {'format_version': FORMAT_VERSION, 'status': status, 'message': message,
            'cost': float(cost) if np.isfinite(cost) else None}


def plan_document(result: PlanResult, **extra: Any) -> dict[str, Any]:
    """Return the document of a planner's result, with the caller's fields (start, goal, ...)."""
    doc = header(result.status.value, result.message, result.cost)
    doc['stats'] = result.stats
    doc.update(path_fields(result.path))
    doc.update(extra)
    return doc


def dumps(doc: dict[str, Any]) -> str:
    """Return the JSON text of a document (numpy scalars as numbers, no NaN)."""
    return json.dumps(doc, indent=1, allow_nan=False, default=_json_default)


def write_document(path: str | Path, doc: dict[str, Any]) -> None:
    """Write a document to a file."""
    Path(path).write_text(dumps(doc))


def _json_default(value: object) -> object:
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    raise TypeError(f'not JSON serialisable: {type(value).__name__}')


@dataclass(frozen=True)
class PathDoc:
    """The parts of a path.json that the map draws (arrays over N samples)."""

    source: Path
    params: np.ndarray          # (N, 2)
    s: np.ndarray               # (N,)
    tension_min: np.ndarray     # (N, 6)
    tension_max: np.ndarray     # (N, 6)
    cable_lengths: np.ndarray   # (N, 6)
    start: np.ndarray           # (2,)
    goal: np.ndarray            # (2,)
    status: str
    atlas: dict | None          # params (C, 2), edges (E, 2), expanded (C,), border (C,)
    config: str | None = None   # the config it was planned with


def _field(doc: dict, key: str, shape_tail: tuple[int, ...], name: str,
           rows: int | None = None) -> np.ndarray:
    if key not in doc:
        raise ValueError(f'{name}: missing {key!r}')
    try:
        arr = np.asarray(doc[key], dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f'{name}: {key!r} must be numbers') from None
    if rows == 1 and arr.shape == shape_tail:
        arr = arr[None]  # a single vector
    if (arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail
            or (rows is not None and len(arr) != rows)):
        want = 'x'.join(['N' if rows is None else str(rows)] + [str(s) for s in shape_tail])
        raise ValueError(f'{name}: {key!r} must be {want} numbers, got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name}: {key!r} has non-finite numbers')
    return arr


def load_path(path: str | Path, constraint: ParametricConstraint) -> PathDoc:
    """Read and check a path.json for this (2-parameter) constraint; ValueError on bad input."""
    path = Path(path)
    name = str(path)
    if not path.is_file():
        raise ValueError(f'missing file {name}')
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f'{name} is not a path.json: {str(exc).splitlines()[0]}') from None
    if not isinstance(doc, dict):
        raise ValueError(f'{name} is not a path.json: expected a JSON object')
    version = doc.get('format_version', FORMAT_VERSION)
    if version != FORMAT_VERSION:
        raise ValueError(f'{name} has format_version {version!r}; this planner reads '
                         f'{FORMAT_VERSION}')
    status = str(doc.get('status', 'found'))
    k = constraint.dim
    names = doc.get('constraint')
    if names is not None and not isinstance(names, list):
        raise ValueError(f"{name}: 'constraint' must be the list of parameter names")
    if names is not None and names != list(constraint.param_names):
        raise ValueError(f"{name} was planned on parameters ({', '.join(map(str, names))}), "
                         f"not on this config's ({', '.join(constraint.param_names)}): "
                         'planned with another config?')
    poses = doc.get('poses')
    if not isinstance(poses, list):
        raise ValueError(f"{name}: missing 'poses'")
    n = len(poses)
    if n == 0:
        raise ValueError(f"{name} holds no path (status {status}: {doc.get('message', '')})")
    params = _field(doc, 'params', (k,), name, n)
    s = _field(doc, 'path_parameter', (), name, n)
    if np.any(np.diff(s) < 0.0):
        raise ValueError(f"{name}: 'path_parameter' must be non-decreasing")
    t_lo = _field(doc, 'tension_min', (N_CABLES,), name, n)
    t_hi = _field(doc, 'tension_max', (N_CABLES,), name, n)
    lengths = _field(doc, 'cable_lengths', (N_CABLES,), name, n)
    try:
        pos = np.array([q['position'] for q in poses], dtype=float)
        quat = np.array([q['orientation'] for q in poses], dtype=float)
    except (TypeError, KeyError, ValueError):
        raise ValueError(f"{name}: every pose needs 'position' [x, y, z] "
                         "and 'orientation' [qx, qy, qz, qw]") from None
    if (pos.shape != (n, 3) or quat.shape != (n, 4)
            or not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat)))):
        raise ValueError(f"{name}: every pose needs 'position' [x, y, z] "
                         "and 'orientation' [qx, qy, qz, qw]")
    # the poses must be those of this config's constraint at the stored parameters
    p_c, tau_c = constraint.pose(params)
    dp = float(np.max(np.linalg.norm(pos - p_c, axis=-1)))
    dr = float(np.max(so3_distance(quaternion_to_matrix(quat), tilt_torsion_to_matrix(tau_c))))
    if dp > ON_CONSTRAINT_TOL or dr > ON_CONSTRAINT_TOL:
        raise ValueError(f"{name}: its poses are not this config's {type(constraint).__name__} "
                         "at its 'params' "
                         f'(errors {dp:.3g} m, {dr:.3g} rad): planned with another config?')
    start = _field(doc, 'start', (k,), name, 1)[0] if 'start' in doc else params[0]
    goal = _field(doc, 'goal', (k,), name, 1)[0] if 'goal' in doc else params[-1]
    atlas = None
    if doc.get('atlas') is not None:
        raw = doc['atlas']
        if not isinstance(raw, dict):
            raise ValueError(f"{name}: 'atlas' must be an object")
        centres = _field(raw, 'params', (k,), f'{name} atlas')
        m = len(centres)
        edges = np.asarray(raw.get('edges', []), dtype=float)
        edges = edges.reshape(0, 2) if edges.size == 0 else edges
        if edges.ndim != 2 or edges.shape[1] != 2 or np.any(edges < 0) or np.any(edges >= m) \
                or np.any(edges != np.round(edges)):
            raise ValueError(f"{name}: atlas 'edges' must be pairs of chart indices below {m}")
        flags = {}
        for key in ('expanded', 'border'):
            val = np.asarray(raw.get(key, [False] * m), dtype=bool)
            if val.shape != (m,):
                raise ValueError(f'{name}: atlas {key!r} must have one flag per chart ({m})')
            flags[key] = val
        atlas = {'params': centres, 'edges': edges.astype(int), **flags}
    config = doc.get('config')
    return PathDoc(path, params, s, t_lo, t_hi, lengths, start, goal, status, atlas,
                   config if isinstance(config, str) else None)
