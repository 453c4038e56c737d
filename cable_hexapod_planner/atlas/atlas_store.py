"""
Atlases that outlive the process: one compressed .npz per atlas, stamped with what built it.

An atlas is only valid for the manifold and the continuation settings it was grown with, so the
file carries a *stamp*: named parts, each a set of entries (the planner stamps the robot
geometry, the limits, the wrench ellipsoid, the pose constraint, the manifold's settings and the
atlas parameters; the atlas itself knows nothing of cable robots).  :func:`load_atlas` compares
the stored stamp with the stamp of whoever asks, part by part, and refuses a mismatched, foreign
or corrupt file with the reason (:class:`AtlasFileError`): a file is never used for anything it
was not built for.

Stored per chart: centre, tangent basis, radius, flags, neighbours, and its polytope (live
vertices with their faces, the cuts); the polytopes' edge tables are rebuilt on loading.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
from pathlib import Path
from typing import BinaryIO
import zipfile

import numpy as np

from .atlas import Atlas, AtlasParameters
from .chart import Chart
from .polytope import Polytope
from ..manifold.manifold import Manifold

FORMAT = 'cable_hexapod_planner.atlas/1'
_POLYTOPE_ARRAYS = ('vertices', 'faces', 'normals', 'offsets')


class AtlasFileError(ValueError):
    """An atlas file that cannot be used here; the message says why."""


@dataclass(frozen=True)
class AtlasStamp:
    """
    What an atlas was built for: parts by label, each entries by name, all JSON-ready.

    Make one with :meth:`of`, which turns numbers and arrays into (lists of) floats.
    """

    parts: dict[str, dict[str, object]]

    @classmethod
    def of(cls, parts: dict[str, dict[str, object]]) -> 'AtlasStamp':
        """Return the stamp of these parts, their values made JSON-ready."""
        return cls({label: {name: json_ready(v) for name, v in entries.items()}
                    for label, entries in parts.items()})

    def to_json(self) -> str:
        """Return the stamp as one JSON text."""
        return json.dumps(self.parts)

    def mismatch(self, here: 'AtlasStamp') -> str:
        """Return '' when ``here`` is this stamp, else the first part and entry that differ."""
        for label in list(here.parts) + [p for p in self.parts if p not in here.parts]:
            mine, theirs = self.parts.get(label, {}), here.parts.get(label, {})
            if mine != theirs:
                names = list(theirs) + [n for n in mine if n not in theirs]
                name = next(n for n in names if mine.get(n) != theirs.get(n))
                return (f'other {label}: {name} is {_short(mine.get(name))} in the file, '
                        f'{_short(theirs.get(name))} here')
        return ''


def save_atlas(target: str | Path | BinaryIO, atlas: Atlas, stamp: AtlasStamp) -> None:
    """Write the atlas and its stamp to ``target`` (a path or a binary file; compressed .npz)."""
    if not atlas.consistent:
        raise AtlasFileError('the atlas is inconsistent (a chart was interrupted): not saved')
    charts = atlas.charts
    n, k = atlas.manifold.ambient_dim, atlas.manifold.dim
    states = [c.domain.state() for c in charts]
    arrays = {
        'format': np.array(FORMAT),
        'stamp': np.array(stamp.to_json()),
        'centers': np.array([c.center for c in charts]).reshape(len(charts), n),
        'bases': np.array([c.basis for c in charts]).reshape(len(charts), n, k),
        'radii': np.array([c.radius for c in charts], dtype=float),
        'half_widths': np.array([c.domain.half_width for c in charts], dtype=float),
        'flags': np.array([[c.border, c.expanded, c.incomplete] for c in charts],
                          dtype=bool).reshape(len(charts), 3),
        'edges': np.array(sorted({(c.index, j) for c in charts for j in c.neighbours}),
                          dtype=np.int64).reshape(-1, 2),
    }
    for name in _POLYTOPE_ARRAYS:
        width = () if name == 'offsets' else (k,)
        dtype = np.int64 if name == 'faces' else float
        arrays[f'{name}_counts'] = np.array([len(s[name]) for s in states], dtype=np.int64)
        arrays[name] = np.concatenate([np.zeros((0,) + width, dtype=dtype)]
                                      + [s[name].reshape((-1,) + width) for s in states])
    if isinstance(target, (str, Path)):
        with open(target, 'wb') as out:
            np.savez_compressed(out, **arrays)
    else:
        np.savez_compressed(target, **arrays)


def load_atlas(path: str | Path, manifold: Manifold, params: AtlasParameters,
               stamp: AtlasStamp) -> Atlas:
    """
    Return the atlas stored at ``path``, on ``manifold``.

    AtlasFileError if the file was built for anything else than ``stamp`` says, or is not a
    readable atlas file.
    """
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise AtlasFileError(f'{path}: not a readable atlas file ({exc})') from None
    if str(arrays.get('format', '')) != FORMAT:
        raise AtlasFileError(f'{path}: not an atlas file of format {FORMAT}')
    try:
        parts = json.loads(str(arrays['stamp']))
        if not (isinstance(parts, dict) and all(isinstance(v, dict) for v in parts.values())):
            raise ValueError('not a mapping of parts')
        stored = AtlasStamp(parts)
    except (KeyError, TypeError, ValueError) as exc:
        raise AtlasFileError(f'{path}: unreadable stamp ({exc})') from None
    why = stored.mismatch(stamp)
    if why:
        raise AtlasFileError(f'{path} was built for {why}')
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
    for name in _POLYTOPE_ARRAYS:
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
        domain = Polytope.from_state(k, float(arrays['half_widths'][i]),
                                     *(splits[name][i] for name in _POLYTOPE_ARRAYS),
                                     ledger=atlas.memory)
        border, expanded, incomplete = (bool(f) for f in arrays['flags'][i])
        atlas.insert(Chart(i, centers[i].copy(), bases[i].copy(), float(arrays['radii'][i]),
                           domain, border=border, expanded=expanded, incomplete=incomplete))
    for a, b in edges:
        atlas.charts[a].neighbours.add(int(b))
    return atlas


def json_ready(value: object) -> object:
    """
    Return a JSON-ready copy of a stamp entry.

    Numbers and arrays become (nested lists of) floats, flags booleans, names strings.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, str):
        return value
    if isinstance(value, (tuple, list)) and all(isinstance(v, str) for v in value):
        return list(value)
    arr = np.asarray(value, dtype=float)
    return float(arr) if arr.ndim == 0 else arr.tolist()


def _short(value: object) -> str:
    text = json.dumps(value)
    return text if len(text) <= 60 else text[:57] + '...'
