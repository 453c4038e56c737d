"""
Hashed grid over a few ambient coordinates, to find the charts near a point without a scan.

Every point within a distance d of a query lies in the ring of ceil(d / cell) cells around the
query's cell (one ring, 3^n cells, for the atlas's queries of two chart radii).  Periodic
coordinates wrap around.  Distances on the indexed coordinates never exceed the full ambient
distance, so candidates are a superset of the answer.  While fewer cells are occupied than the
ring has (a young atlas in 6-D: 729 cells a ring), the occupied cells are scanned instead, in
one vectorised test.
"""

from __future__ import annotations

import itertools

import numpy as np

from ..manifold.manifold import TWO_PI


class SpatialIndex:
    """Grid hash of chart centres on coordinates ``dims`` with cells of width >= ``cell``."""

    def __init__(self, dims: np.ndarray, periodic: np.ndarray, cell: float) -> None:
        self.dims = np.asarray(dims, dtype=int)
        self.periodic = np.asarray(periodic, dtype=bool)[self.dims]
        self.counts = np.where(self.periodic, np.maximum(1, np.floor(TWO_PI / cell)),
                               0).astype(int)
        self.widths = np.where(self.periodic, TWO_PI / np.maximum(self.counts, 1), cell)
        self.cells: dict[tuple[int, ...], list[int]] = {}
        self._offsets: dict[int, np.ndarray] = {}
        self._occupied = np.empty((16, len(self.dims)), dtype=int)  # keys, in order of use
        self._lists: list[list[int]] = []                            # their items

    def _key(self, x: np.ndarray) -> np.ndarray:
        c = x[self.dims]
        c = np.where(self.periodic, (c + np.pi) % TWO_PI, c)
        key = np.floor(c / self.widths).astype(int)
        return np.where(self.periodic, key % np.maximum(self.counts, 1), key)

    def insert(self, item: int, x: np.ndarray) -> None:
        """Store item at point x."""
        key = self._key(x)
        cell = tuple(key.tolist())       # Python ints: hashed and compared without numpy
        items = self.cells.get(cell)
        if items is None:
            items = self.cells[cell] = []
            if len(self._lists) == len(self._occupied):
                self._occupied = np.vstack([self._occupied, np.empty_like(self._occupied)])
            self._occupied[len(self._lists)] = key
            self._lists.append(items)
        items.append(item)

    def _ring(self, distance: float) -> np.ndarray:
        """Cell offsets that reach every point within ``distance``."""
        n = max(1, int(np.ceil(distance / np.min(self.widths))))
        if n not in self._offsets:
            self._offsets[n] = np.array(list(itertools.product(range(-n, n + 1),
                                                               repeat=len(self.dims))))
        return self._offsets[n]

    def candidates(self, x: np.ndarray, distance: float) -> list[int]:
        """Items in the cells around x: a superset of those within ``distance`` of it."""
        ring = self._ring(distance)
        if len(self._lists) < len(ring):
            return self._scan(self._key(x), int(ring.max()))
        keys = self._key(x) + ring
        keys = np.where(self.periodic, keys % np.maximum(self.counts, 1), keys)
        seen: set[tuple[int, ...]] = set()
        out: list[int] = []
        for key in map(tuple, keys.tolist()):
            if key in seen:
                continue
            seen.add(key)
            out.extend(self.cells.get(key, ()))
        return out

    def _scan(self, key: np.ndarray, n: int) -> list[int]:
        """Items of the occupied cells at most n cells from ``key`` in every coordinate."""
        gap = np.abs(self._occupied[:len(self._lists)] - key)
        gap = np.where(self.periodic, np.minimum(gap, self.counts - gap), gap)
        return [item for k in np.flatnonzero(np.all(gap <= n, axis=1))
                for item in self._lists[k]]
