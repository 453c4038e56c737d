"""
Compiled (numba) clipping of the simple polytopes of polytope.py.

Profiled on six-dimensional A* (free-flying Robot 2): charts have about 70-110 neighbours and
1,700-2,400 vertices on average (5,000 at most), and 95 % of the time (200 ms a chart) went to
the Python loops of the incremental double-description step: the dictionary of edges, the key
tuples of every new vertex.  The algorithm is unchanged, only compiled:

* vertex v lies on the k faces ``faces[v]`` (sorted ascending; a new face always has the
  largest number so far, so appending it keeps rows sorted);
* an edge is the k - 1 faces two vertices share, packed into one int64 key (12 bits a face,
  so at most ``MAX_FACES`` faces), kept in an open-addressing hash table of plain arrays
  (:class:`EdgeTable`) with the edge's vertices in the order they were entered (-1: none).
  A simple polytope has exactly two; up to ``SLOTS`` are kept, as the Python lists did, for
  the rare cut that numerically passes through a vertex (symmetric charts on analytic spheres
  do that), and the first one left is taken as the partner.
"""

from __future__ import annotations

import numpy as np

from ..model.jit import njit

#: faces a polytope may have (box faces and cuts): 12 bits each in an edge key
MAX_FACES = 4096
#: vertices an edge key may hold (2 on a simple polytope)
SLOTS = 4
_EMPTY, _GONE = -1, -2
_JIT = {'cache': True, 'nogil': True}


class EdgeTable:
    """
    Hash table edge key -> vertices.

    ``keys`` (C,), ``slots`` (C, SLOTS), ``used`` [1] (keys ever entered since the last
    rebuild, deleted ones included); C a power of two.  The slots of a key are reset when it is
    entered, so they start uninitialised.
    """

    def __init__(self, capacity: int) -> None:
        size = self.size_for(capacity)
        self.keys = np.full(size, _EMPTY, dtype=np.int64)
        self.slots = np.empty((size, SLOTS), dtype=np.int32)
        self.used = np.zeros(1, dtype=np.int64)

    @staticmethod
    def size_for(capacity: int) -> int:
        """Return the table size for ``capacity`` keys: a power of two, at least twice it."""
        size = 64
        while size < 2 * capacity:
            size *= 2
        return size


@njit(**_JIT)
def _home(key, mask):
    h = np.uint64(key) * np.uint64(0x9E3779B97F4A7C15)
    return np.int64(h >> np.uint64(20)) & mask


@njit(**_JIT)
def _find(keys, key):
    """Slot of key, or of the first free place for it when it is absent (-(place) - 1)."""
    mask = keys.shape[0] - 1
    i = _home(key, mask)
    free = -1
    while True:
        k = keys[i]
        if k == key:
            return i
        if k == _EMPTY:
            return -(i if free < 0 else free) - 1
        if k == _GONE and free < 0:
            free = i
        i = (i + 1) & mask


@njit(**_JIT)
def _edge_key(row, skip):
    key = np.int64(0)
    for j in range(row.shape[0]):
        if j != skip:
            key = key * MAX_FACES + row[j]
    return key


@njit(**_JIT)
def _link(keys, slots, used, faces, v):
    for i in range(faces.shape[1]):
        key = _edge_key(faces[v], i)
        at = _find(keys, key)
        if at < 0:
            at = -at - 1
            if keys[at] == _EMPTY:
                used[0] += 1
            keys[at] = key
            slots[at, :] = -1
        for s in range(SLOTS):
            if slots[at, s] < 0:
                slots[at, s] = np.int32(v)
                break
        else:
            raise ValueError('more than SLOTS vertices on one polytope edge')


@njit(**_JIT)
def _unlink(keys, slots, key, v):
    """Remove v from an edge; the first vertex left on it, or -1 (the key is then dropped)."""
    at = _find(keys, key)
    m = 0
    for s in range(SLOTS):
        x = slots[at, s]
        if x >= 0 and x != v:
            slots[at, m] = x
            m += 1
    for s in range(m, SLOTS):
        slots[at, s] = -1
    if m == 0:
        keys[at] = _GONE
        return np.int64(-1)
    return np.int64(slots[at, 0])


@njit(**_JIT)
def link_all(keys, slots, used, faces, alive, n):
    """Enter every live vertex of the first n rows into an empty edge table."""
    for v in range(n):
        if alive[v]:
            _link(keys, slots, used, faces, v)


@njit(**_JIT)
def renumber(keys, slots, new_index):
    """Give every vertex of the table its new row, new_index[old row] (the rows of live ones)."""
    for at in range(keys.shape[0]):
        if keys[at] >= 0:
            for s in range(SLOTS):
                v = slots[at, s]
                if v >= 0:
                    slots[at, s] = new_index[v]


@njit(**_JIT)
def clip(coords, faces, alive, n, keys, slots, used, normal, offset, cuts, face, unit):
    """
    Cut the polytope (first n rows) by {u : normal . u <= offset}; the new face is ``face``.

    The plane is first scaled to a unit normal (written into ``unit``) and its offset moved in
    by the deterministic perturbation of the ``cuts``-th cut (polytope.py).  Returns the new row
    count, the number of vertices cut off and the offset used; with nothing changed, row
    count -1 when the arrays have too few rows and -2 when the edge table has too little room
    for what the cut could create, and -1 vertices cut off for a zero normal.
    """
    k = coords.shape[1]
    scale = 0.0
    for j in range(k):
        scale += normal[j] * normal[j]
    scale = np.sqrt(scale)
    if scale == 0.0:
        return n, -1, 0.0
    for j in range(k):
        unit[j] = normal[j] / scale
    offset = offset / scale
    offset -= 1e-9 * (1.0 + abs(offset)) * (((cuts + 1) * 0.6180339887) % 1.0)
    normal = unit
    side = np.empty(n)
    n_out = 0
    for v in range(n):
        if alive[v]:
            s = 0.0
            for j in range(k):
                s += coords[v, j] * normal[j]
            side[v] = s - offset
            if side[v] > 0.0:
                n_out += 1
        else:
            side[v] = -np.inf
    if n_out == 0:
        return n, 0, offset
    if n + n_out * k > coords.shape[0]:
        return -1, n_out, offset
    if used[0] + n_out * k * k > keys.shape[0] // 2:
        return -2, n_out, offset
    first = n
    for b in range(first):
        if not side[b] > 0.0:
            continue
        for i in range(k):
            partner = _unlink(keys, slots, _edge_key(faces[b], i), b)
            if partner < 0:
                continue
            if side[partner] <= 0.0:  # the edge partner-b crosses the plane
                t = side[partner] / (side[partner] - side[b])
                for j in range(k):
                    coords[n, j] = coords[partner, j] + t * (coords[b, j] - coords[partner, j])
                m = 0
                for j in range(k):
                    if j != i:
                        faces[n, m] = faces[b, j]
                        m += 1
                faces[n, k - 1] = face
                alive[n] = True
                n += 1
    for b in range(first):
        if side[b] > 0.0:
            alive[b] = False
    for v in range(first, n):
        _link(keys, slots, used, faces, v)
    return n, n_out, offset
