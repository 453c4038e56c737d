"""Hashed grid over a few ambient coordinates, to find the charts near a point without a scan.

Cells are at least as wide as the query radius, so every point within that radius lies in the
3^d cells around the query's cell.  Periodic coordinates wrap around.  Distances on the indexed
coordinates never exceed the full ambient distance, so candidates are a superset of the answer.
"""

from __future__ import annotations

import itertools

import numpy as np

from .manifold import TWO_PI


class SpatialIndex:
    """Grid hash of chart centres on coordinates ``dims`` with cells of width >= ``cell``."""

    def __init__(self, dims: np.ndarray, periodic: np.ndarray, cell: float) -> None:
        self.dims = np.asarray(dims, dtype=int)
        self.periodic = np.asarray(periodic, dtype=bool)[self.dims]
        self.counts = np.where(self.periodic, np.maximum(1, np.floor(TWO_PI / cell)), 0).astype(int)
        self.widths = np.where(self.periodic, TWO_PI / np.maximum(self.counts, 1), cell)
        self.cells: dict[tuple[int, ...], list[int]] = {}
        offsets = []
        for off in itertools.product((-1, 0, 1), repeat=len(self.dims)):
            offsets.append(np.array(off))
        self.offsets = np.array(offsets)

    def _key(self, x: np.ndarray) -> np.ndarray:
        c = x[self.dims]
        c = np.where(self.periodic, (c + np.pi) % TWO_PI, c)
        key = np.floor(c / self.widths).astype(int)
        return np.where(self.periodic, key % np.maximum(self.counts, 1), key)

    def insert(self, item: int, x: np.ndarray) -> None:
        """Store item at point x."""
        self.cells.setdefault(tuple(self._key(x)), []).append(item)

    def candidates(self, x: np.ndarray) -> list[int]:
        """Items in the cells around x (a superset of those within one cell width)."""
        keys = self._key(x) + self.offsets
        keys = np.where(self.periodic, keys % np.maximum(self.counts, 1), keys)
        seen: set[tuple[int, ...]] = set()
        out: list[int] = []
        for key in map(tuple, keys):
            if key in seen:
                continue
            seen.add(key)
            out.extend(self.cells.get(key, ()))
        return out
