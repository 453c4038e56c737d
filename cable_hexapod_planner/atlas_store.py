"""Atlases that outlive the process: one compressed .npz per atlas, stamped with what built it.

An atlas is only valid for the manifold and the continuation settings it was grown with, so
the file carries a *stamp*: the robot geometry (anchors), the limits, the wrench ellipsoid, the
pose constraint, the manifold's settings (slack weight, margin floor, edge step) and the atlas
parameters (radius, epsilon, tangent angle, Newton settings, step halvings, attempt guard).
:func:`load_atlas` compares it with the stamp of the planner that asks, part by part, and
refuses a mismatched, foreign or corrupt file with the reason (:class:`AtlasFileError`): a
file is never used for anything it was not built for.

Stored per chart: centre, tangent basis, radius, flags, neighbours, and its polytope (live
vertices with their faces, the cuts); the polytope's edges are rebuilt on loading.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .atlas import Atlas, AtlasParameters
from .chart import Chart
from .constraints import ParametricConstraint
from .manifold import Manifold
from .polytope import Polytope
from .robot import HexapodRobot

FORMAT = 'cable_hexapod_planner.atlas/1'


class AtlasFileError(ValueError):
    """An atlas file that cannot be used here; the message says why."""


@dataclass(frozen=True)
class AtlasStamp:
    """What an atlas was built for, as JSON-ready parts (compared part by part)."""

    robot: dict
    limits: dict
    wrench: dict
    constraint: dict
    manifold: dict
    atlas: dict

    @classmethod
    def of(cls, robot: HexapodRobot, constraint: ParametricConstraint, manifold_settings: dict,
           params: AtlasParameters) -> 'AtlasStamp':
        """The stamp of an atlas grown for this robot, constraint and settings."""
        ell = robot.ellipsoid
        return cls(
            robot={'base_anchors': _floats(robot.base_anchors),
                   'platform_anchors': _floats(robot.platform_anchors)},
            limits={name: _floats(getattr(robot, name))
                    for name in ('length_min', 'length_max', 'tension_min', 'tension_max')},
            wrench={'center': _floats(ell.center), 'matrix': _floats(ell.matrix),
                    'load_point': _floats(ell.load_point)},
            constraint={'type': type(constraint).__name__,
                        **{k: _floats(v) for k, v in sorted(vars(constraint).items())
                           if not k.startswith('_')}},
            manifold={k: _floats(v) for k, v in sorted(manifold_settings.items())},
            atlas={k: _floats(v) for k, v in asdict(params).items()},
        )

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    def mismatch(self, other: 'AtlasStamp') -> str:
        """'' when equal, else which part and entry differ (the stored value first)."""
        for part in ('robot', 'limits', 'wrench', 'constraint', 'manifold', 'atlas'):
            mine, theirs = getattr(self, part), getattr(other, part)
            if mine != theirs:
                keys = sorted(set(mine) | set(theirs))
                name = next(k for k in keys if mine.get(k) != theirs.get(k))
                what = {'robot': 'robot geometry differs', 'limits': 'limits differ',
                        'wrench': 'wrench differs', 'constraint': 'pose constraint differs',
                        'manifold': 'manifold setting differs',
                        'atlas': 'atlas setting differs'}[part]
                return (f'{what}: {name} is {_short(mine.get(name))} in the file, '
                        f'{_short(theirs.get(name))} here')
        return ''


def save_atlas(path: str | Path, atlas: Atlas, stamp: AtlasStamp) -> None:
    """Write the atlas and its stamp to ``path`` (a compressed .npz)."""
    if not atlas.consistent:
        raise AtlasFileError('the atlas is inconsistent (a chart was interrupted): not saved')
    charts = atlas.charts
    k = atlas.manifold.dim
    states = [c.domain.state() for c in charts]
    arrays = {
        'format': np.array(FORMAT),
        'stamp': np.array(stamp.to_json()),
        'centers': np.array([c.center for c in charts]).reshape(len(charts), -1),
        'bases': np.array([c.basis for c in charts]).reshape(len(charts), -1, k),
        'radii': np.array([c.radius for c in charts], dtype=float),
        'half_widths': np.array([c.domain.half_width for c in charts], dtype=float),
        'flags': np.array([[c.border, c.expanded, c.incomplete] for c in charts],
                          dtype=bool).reshape(len(charts), 3),
        'edges': np.array(sorted({(c.index, j) for c in charts for j in c.neighbours}),
                          dtype=np.int64).reshape(-1, 2),
    }
    for name in ('vertices', 'faces', 'normals', 'offsets'):
        arrays[f'{name}_counts'] = np.array([len(s[name]) for s in states], dtype=np.int64)
        width = {'vertices': (k,), 'faces': (k,), 'normals': (k,), 'offsets': ()}[name]
        parts = [s[name].reshape((-1,) + width) for s in states]
        arrays[name] = (np.concatenate(parts) if parts else
                        np.zeros((0,) + width, dtype=np.int64 if name == 'faces' else float))
    with open(path, 'wb') as out:
        np.savez_compressed(out, **arrays)


def load_atlas(path: str | Path, manifold: Manifold, params: AtlasParameters,
               stamp: AtlasStamp) -> Atlas:
    """The atlas stored at ``path``, on ``manifold``; AtlasFileError if the file was built for
    anything else than ``stamp`` says, or is not a readable atlas file."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise AtlasFileError(f'{path}: not a readable atlas file ({exc})') from None
    if str(arrays.get('format', '')) != FORMAT:
        raise AtlasFileError(f'{path}: not an atlas file of format {FORMAT}')
    try:
        stored = AtlasStamp(**json.loads(str(arrays['stamp'])))
    except (KeyError, TypeError, ValueError) as exc:
        raise AtlasFileError(f'{path}: unreadable stamp ({exc})') from None
    why = stored.mismatch(stamp)
    if why:
        raise AtlasFileError(f'{path} was built for something else: {why}')
    try:
        return _rebuild(arrays, manifold, params)
    except (KeyError, ValueError, IndexError) as exc:
        raise AtlasFileError(f'{path}: corrupt atlas data ({exc})') from None


def _rebuild(arrays: dict, manifold: Manifold, params: AtlasParameters) -> Atlas:
    n, k = manifold.ambient_dim, manifold.dim
    centers, bases = arrays['centers'], arrays['bases']
    count = len(centers)
    shapes = {'centers': (count, n), 'bases': (count, n, k), 'radii': (count,),
              'half_widths': (count,), 'flags': (count, 3)}
    for name, shape in shapes.items():
        if arrays[name].shape != shape:
            raise ValueError(f'{name} has shape {arrays[name].shape}, expected {shape}')
    splits = {}
    for name in ('vertices', 'faces', 'normals', 'offsets'):
        counts = arrays[f'{name}_counts']
        if counts.shape != (count,) or counts.min(initial=0) < 0 or \
                counts.sum() != len(arrays[name]):
            raise ValueError(f'{name} do not add up to {count} charts')
        splits[name] = np.split(arrays[name], np.cumsum(counts)[:-1]) if count else []
    edges = arrays['edges']
    if edges.size and (edges.min() < 0 or edges.max() >= count):
        raise ValueError('an edge names a chart that is not in the file')
    if not (np.all(np.isfinite(centers)) and np.all(np.isfinite(bases))):
        raise ValueError('non-finite chart centres or bases')
    atlas = Atlas(manifold, params)
    for i in range(count):
        domain = Polytope.from_state(k, float(arrays['half_widths'][i]), splits['vertices'][i],
                                     splits['faces'][i], splits['normals'][i],
                                     splits['offsets'][i])
        border, expanded, incomplete = (bool(f) for f in arrays['flags'][i])
        atlas.insert(Chart(i, centers[i].copy(), bases[i].copy(), float(arrays['radii'][i]),
                           domain, border=border, expanded=expanded, incomplete=incomplete))
    for a, b in edges:
        atlas.charts[a].neighbours.add(int(b))
    return atlas


def _floats(value: object) -> object:
    """A JSON-ready copy of a setting: numbers and arrays as (nested lists of) floats, flags
    as booleans, names as strings."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, str) or (isinstance(value, (tuple, list))
                                  and all(isinstance(v, str) for v in value)):
        return value if isinstance(value, str) else list(value)
    arr = np.asarray(value, dtype=float)
    return float(arr) if arr.ndim == 0 else arr.tolist()


def _short(value: object) -> str:
    text = json.dumps(value)
    return text if len(text) <= 60 else text[:57] + '...'
