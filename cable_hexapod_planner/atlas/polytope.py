"""
Convex polytopes in a chart's tangent space, kept as vertices with their faces and edges.

Henderson's chart domain (Sec. IV, [36]): the box [-r, r]^k around the radius-r ball, cut by one
half-space per neighbouring chart.  Clipping is the incremental double-description step: the
vertices on the wrong side are dropped and a new vertex is made on every edge that crosses the
plane.  The polytope is kept *simple* (every vertex on exactly k faces; each plane is offset by a
tiny deterministic amount so that no vertex lies on two cuts), so an edge is a set of k - 1
faces shared by exactly two vertices.  Edges are kept in a hash table keyed by those faces
(compiled: polytope_kernels.py), and a clip costs in proportion to the vertices it removes and
creates, not to the size of the polytope: that is what keeps six-dimensional charts, with
thousands of vertices, affordable.

Faces are numbered 2j (u_j = -w) and 2j + 1 (u_j = +w) for the box, then 2k, 2k + 1, ... for the
cuts in the order they were made.
"""

from __future__ import annotations

import itertools

import numpy as np

from . import polytope_kernels as kernels


class Ledger:
    """The bytes that the arrays of every polytope reporting to it hold (one atlas's)."""

    def __init__(self) -> None:
        self.nbytes = 0


class Polytope:
    """
    A bounded convex polytope {u : |u_j| <= w, A u <= b} in R^k with its vertex list.

    The vertex rows live in arrays with spare capacity; the clip itself is compiled
    (polytope_kernels.py).  ``ledger`` is told of every change in the bytes they hold.
    """

    def __init__(self, dim: int, half_width: float, ledger: Ledger | None = None) -> None:
        if not 1 <= dim <= 6:
            raise ValueError(f'chart dimension must be between 1 and 6, got {dim}')
        self.dim = dim
        self.half_width = float(half_width)
        corners = np.array(list(itertools.product((-1.0, 1.0), repeat=dim)))
        self._n = len(corners)
        self._coords = np.empty((4 * self._n, dim))
        self._faces = np.empty((4 * self._n, dim), dtype=np.int64)
        self._alive = np.zeros(4 * self._n, dtype=bool)
        self._coords[:self._n] = corners * half_width
        self._faces[:self._n] = 2 * np.arange(dim) + (corners > 0)
        self._alive[:self._n] = True
        self._live = self._n
        self._link_all()
        self._cuts: list[np.ndarray] = []
        self._cut_offsets: list[float] = []
        self._ledger, self._held = ledger, 0
        self._account()

    # -- views -------------------------------------------------------------------------------
    @property
    def n_cuts(self) -> int:
        """Return the number of cuts made (each a face numbered 2k + its rank)."""
        return len(self._cut_offsets)

    @property
    def normals(self) -> np.ndarray:
        """Return the unit normals of the cuts, one per row (A of A u <= b)."""
        return np.array(self._cuts, dtype=float).reshape(-1, self.dim)

    @property
    def offsets(self) -> np.ndarray:
        """Return the offsets of the cuts (b of A u <= b)."""
        return np.array(self._cut_offsets, dtype=float)

    @property
    def vertices(self) -> np.ndarray:
        """Return the vertices, one per row."""
        return self._coords[:self._n][self._alive[:self._n]]

    @property
    def vertex_faces(self) -> np.ndarray:
        """Return the k faces of each vertex (rows in the order of ``vertices``)."""
        return self._faces[:self._n][self._alive[:self._n]]

    @property
    def incidence(self) -> np.ndarray:
        """incidence[v, f]: vertex v lies on face f (box faces first, then the cuts)."""
        faces = self.vertex_faces
        out = np.zeros((len(faces), 2 * self.dim + self.n_cuts), dtype=bool)
        out[np.arange(len(faces))[:, None], faces] = True
        return out

    def contains(self, u: np.ndarray, tol: float = 1e-12) -> bool:
        """Whether u lies in the polytope (the box and every cut)."""
        if np.any(np.abs(u) > self.half_width + tol):
            return False
        return bool(np.all(self.normals @ u <= self.offsets + tol))

    def farthest_vertex(self) -> tuple[np.ndarray, float]:
        """Return the vertex of largest norm and that norm (0-vector if the polytope is empty)."""
        vertices = self.vertices
        if len(vertices) == 0:
            return np.zeros(self.dim), 0.0
        norms = np.linalg.norm(vertices, axis=1)
        i = int(np.argmax(norms))
        return vertices[i], float(norms[i])

    # -- persistence ---------------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray]:
        """Return the polytope as arrays (live vertices, their faces, the cuts), for from_state."""
        return {'vertices': self.vertices, 'faces': self.vertex_faces,
                'normals': self.normals, 'offsets': self.offsets}

    @classmethod
    def from_state(cls, dim: int, half_width: float, vertices: np.ndarray, faces: np.ndarray,
                   normals: np.ndarray, offsets: np.ndarray,
                   ledger: Ledger | None = None) -> 'Polytope':
        """Return the polytope that state() described (its edges are rebuilt from the faces)."""
        out = cls(dim, half_width, ledger)
        n = len(vertices)
        out._coords = np.zeros((max(2 * n, 16), dim))
        out._faces = np.zeros((max(2 * n, 16), dim), dtype=np.int64)
        out._alive = np.zeros(max(2 * n, 16), dtype=bool)
        out._coords[:n], out._faces[:n], out._alive[:n] = vertices, faces, True
        out._n = out._live = n
        out._cuts = list(np.array(normals, dtype=float).reshape(-1, dim))
        out._cut_offsets = np.array(offsets, dtype=float).reshape(-1).tolist()
        out._link_all()
        out._account()
        return out

    # -- clipping ------------------------------------------------------------------------------
    def clip(self, normal: np.ndarray, offset: float) -> bool:
        """Intersect with {u : normal . u <= offset}; returns whether any vertex was removed."""
        cuts = len(self._cut_offsets)
        face = 2 * self.dim + cuts
        if face >= kernels.MAX_FACES:
            raise ValueError(f'a polytope has at most {kernels.MAX_FACES} faces')
        # scaled to a unit normal and perturbed (see module docstring) by the kernel
        unit = np.empty(self.dim)
        while True:
            e = self._edges
            n, removed, used_offset = kernels.clip(
                self._coords, self._faces, self._alive, self._n, e.keys, e.slots, e.used,
                np.asarray(normal, dtype=float), float(offset), cuts, face, unit)
            if n >= 0:
                break
            # too little room for what cutting ``removed`` vertices may create
            if n == -1:
                self._grow(self._n + removed * self.dim)
            else:
                self._link_all(removed * self.dim ** 2)
        if removed <= 0:    # nothing cut (or a zero normal): nothing changed
            return False
        self._live += n - self._n - removed
        self._n = n
        self._cuts.append(unit)
        self._cut_offsets.append(used_offset)
        if n > 2 * max(self._live, 16):
            self._compact()
        self._account()
        return True

    @property
    def nbytes(self) -> int:
        """Return the bytes its arrays hold: vertex rows (spare ones too), edge table, cuts."""
        e = self._edges
        return (self._coords.nbytes + self._faces.nbytes + self._alive.nbytes + e.keys.nbytes
                + e.slots.nbytes + e.used.nbytes + 8 * (self.dim + 1) * len(self._cut_offsets))

    def _account(self) -> None:
        """Tell the ledger how many bytes the arrays hold now."""
        held = self.nbytes
        if self._ledger is not None:
            self._ledger.nbytes += held - self._held
        self._held = held

    def _grow(self, need: int) -> None:
        """Twice the rows, or more: room for ``need`` rows."""
        rows = max(2 * len(self._coords), need)
        for name in ('_coords', '_faces', '_alive'):
            old = getattr(self, name)
            new = np.zeros((rows,) + old.shape[1:], dtype=old.dtype)
            new[:len(old)] = old
            setattr(self, name, new)

    def _link_all(self, extra: int = 0) -> None:
        """
        Make a new edge table holding the edges of the live vertices (k / 2 a vertex).

        With room for as many again and ``extra`` more: small tables stay in cache (lookups
        are random accesses, and a six-dimensional chart has thousands of vertices).
        """
        self._edges = kernels.EdgeTable(self._live * self.dim + extra)
        e = self._edges
        kernels.link_all(e.keys, e.slots, e.used, self._faces, self._alive, self._n)

    def _compact(self) -> None:
        """
        Drop dead vertices from the arrays and renumber them in the edge table.

        The spare rows beyond twice the live ones go too, and so does a table more than twice
        the size the live vertices need (it is rebuilt).
        """
        keep = np.flatnonzero(self._alive[:self._n])
        renumbered = np.full(self._n, -1, dtype=np.int32)
        renumbered[keep] = np.arange(len(keep), dtype=np.int32)
        oversized = len(self._edges.keys) > 2 * kernels.EdgeTable.size_for(len(keep) * self.dim)
        if not oversized:
            kernels.renumber(self._edges.keys, self._edges.slots, renumbered)
        self._n = len(keep)
        rows = max(2 * self._n, 16)
        self._coords = np.concatenate([self._coords[keep], np.zeros((rows - self._n, self.dim))])
        self._faces = np.concatenate([self._faces[keep],
                                      np.zeros((rows - self._n, self.dim), dtype=np.int64)])
        self._alive = np.zeros(rows, dtype=bool)
        self._alive[:self._n] = True
        if oversized:
            self._link_all()
