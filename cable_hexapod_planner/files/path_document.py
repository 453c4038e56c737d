"""
path.json, the planner's output document: written and read here and nowhere else.

Fields (SI units, base frame, quaternions x y z w): ``format_version``, ``status``,
``message``, ``cost`` (null when none), ``stats``, ``poses`` (position, orientation),
``params`` (the constraint's lambda), ``cable_lengths``, ``f0``, ``tension_min`` and
``tension_max`` (= f0 -/+ v, the envelope of Fig. 7), ``path_parameter``; with the timing of a
found path ``timing`` (status, message, time_scaling, limiting_constraint, stats), ``check``
(the independent check: ok, reason, the worst sample, peaks) and, only when the check passed,
``trajectory`` (at the published knots: ``time_from_start``, ``cable_lengths``,
``cable_speeds``, ``cable_accelerations`` (null when quasi-static), ``poses``, the dynamic
tensions ``tensions`` f with ``tension_min`` f - v and ``tension_max`` f + v, and ``f0`` with
``quasi_static_tension_min`` f0 - v and ``quasi_static_tension_max`` f0 + v at the same poses,
all as the check replayed the trajectory); what the caller adds (``start``, ``goal``,
``constraint`` (parameter names), ``config``, ``atlas``).  A document without
``format_version`` is read as version 1 (the same fields).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..model.constraints import ParametricConstraint
from ..model.orientation import quaternion_to_matrix, so3_distance, tilt_torsion_to_matrix
from ..model.robot import N_CABLES
from ..planning.cable_path import CablePath
from ..planning.planner import PlanResult
from ..planning.timing import TimedPath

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


def timing_fields(timed: TimedPath) -> dict[str, Any]:
    """Return ``timing``, ``check`` and (verified only) ``trajectory`` of a timed path."""
    timing, check = timed.timing, timed.check
    out: dict[str, Any] = {'timing': {
        'status': timed.status, 'message': timed.message,
        'time_scaling': timed.limits.time_scaling,
        'limiting_constraint': timing.limiting_constraint or None,
        'path_parameter': _number(timing.path_parameter), 'stats': timing.stats}}
    if check is not None:
        out['check'] = {f.name: _number(getattr(check, f.name)) for f in fields(check)
                        if f.name != 'replay'}
    traj = timed.trajectory
    if traj is None:
        return out
    k, dyn = check.replay.knot_index, check.replay.dynamic
    accelerations = None if traj.accelerations is None else traj.accelerations.tolist()
    out['trajectory'] = {
        'time_from_start': traj.time_from_start.tolist(),
        'cable_lengths': traj.lengths.tolist(), 'cable_speeds': traj.velocities.tolist(),
        'cable_accelerations': accelerations,
        'poses': poses_field(traj.positions, traj.quaternions),
        'tensions': dyn.tensions[k].tolist(), 'tension_min': dyn.tension_min[k].tolist(),
        'tension_max': dyn.tension_max[k].tolist(), 'f0': dyn.f0[k].tolist(),
        'quasi_static_tension_min': (dyn.f0[k] - dyn.v[k]).tolist(),
        'quasi_static_tension_max': (dyn.f0[k] + dyn.v[k]).tolist()}
    return out


def _number(value: Any) -> Any:
    """Return a float as JSON allows it (NaN and infinities as null), other values as they are."""
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    return value


def plan_document(result: PlanResult, timed: TimedPath | None = None,
                  **extra: Any) -> dict[str, Any]:
    """
    Return the document of a planner's result, with the caller's fields (start, goal, ...).

    ``timed``: the timing and check of the found path (:func:`timing_fields`).
    """
    doc = header(result.status.value, result.message, result.cost)
    doc['stats'] = result.stats
    doc.update(path_fields(result.path))
    if timed is not None:
        doc.update(timing_fields(timed))
    doc.update(extra)
    return doc


def dumps(doc: dict[str, Any], indent: int | None = 1) -> str:
    """Return the JSON of a document: numpy scalars as numbers, no NaN; indent None: one line."""
    return json.dumps(doc, indent=indent, allow_nan=False, default=_json_default)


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
    trajectory: 'TrajectoryDoc | None' = None
    config: str | None = None   # the config it was planned with


@dataclass(frozen=True)
class TrajectoryDoc:
    """The timed trajectory of a path.json at its M knots, for the envelope against time."""

    times: np.ndarray               # (M,) time_from_start [s]
    cable_lengths: np.ndarray       # (M, 6) [m]
    cable_speeds: np.ndarray        # (M, 6) [m/s]
    tensions: np.ndarray            # (M, 6) f [N]
    tension_min: np.ndarray         # (M, 6) f - v
    tension_max: np.ndarray         # (M, 6) f + v
    quasi_static_min: np.ndarray    # (M, 6) f0 - v
    quasi_static_max: np.ndarray    # (M, 6) f0 + v


def _trajectory(doc: dict, name: str) -> TrajectoryDoc | None:
    """Return the ``trajectory`` of a document (None without one); ValueError if malformed."""
    raw = doc.get('trajectory')
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise ValueError(f"{name}: 'trajectory' must be an object")
    where = f'{name} trajectory'
    times = _field(raw, 'time_from_start', (), where)
    m = len(times)
    if m < 1 or np.any(np.diff(times) <= 0.0):
        raise ValueError(f"{where}: 'time_from_start' must be increasing")
    arrays = [_field(raw, key, (N_CABLES,), where, m)
              for key in ('cable_lengths', 'cable_speeds', 'tensions', 'tension_min',
                          'tension_max', 'quasi_static_tension_min',
                          'quasi_static_tension_max')]
    return TrajectoryDoc(times, *arrays)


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
                   _trajectory(doc, name), config if isinstance(config, str) else None)
