"""
Convex polytopes in a chart's tangent space, kept as vertices with their faces and edges.

Henderson's chart domain (Sec. IV, [36]): the box [-r, r]^k around the radius-r ball, cut by one
half-space per neighbouring chart.  Clipping is the incremental double-description step: the
vertices on the wrong side are dropped and a new vertex is made on every edge that crosses the
plane.  The polytope is kept *simple* (every vertex on exactly k faces; each plane is offset by a
tiny deterministic amount so that no vertex lies on two cuts), so an edge is a set of k - 1
faces shared by exactly two vertices.  Edges are kept in a dictionary keyed by those faces, and a
clip costs in proportion to the vertices it removes and creates, not to the size of the polytope:
that is what keeps six-dimensional charts, with thousands of vertices, affordable.

Faces are numbered 2j (u_j = -w) and 2j + 1 (u_j = +w) for the box, then 2k, 2k + 1, ... for the
cuts in the order they were made.
"""

from __future__ import annotations

import itertools

import numpy as np


class Polytope:
    """A bounded convex polytope {u : |u_j| <= w, A u <= b} in R^k with its vertex list."""

    def __init__(self, dim: int, half_width: float) -> None:
        if not 1 <= dim <= 6:
            raise ValueError(f'chart dimension must be between 1 and 6, got {dim}')
        self.dim = dim
        self.half_width = float(half_width)
        corners = np.array(list(itertools.product((-1.0, 1.0), repeat=dim)))
        self._coords = corners * half_width
        self._faces = (2 * np.arange(dim) + (corners > 0)).astype(np.int64)
        self._alive = np.ones(len(corners), dtype=bool)
        self._edges: dict[tuple[int, ...], list[int]] = {}
        for v in range(len(corners)):
            self._link(v)
        self.normals = np.zeros((0, dim))
        self.offsets = np.zeros(0)
        self.n_cuts = 0

    # -- views -------------------------------------------------------------------------------
    @property
    def vertices(self) -> np.ndarray:
        """Return the vertices, one per row."""
        return self._coords[self._alive]

    @property
    def vertex_faces(self) -> np.ndarray:
        """Return the k faces of each vertex (rows in the order of ``vertices``)."""
        return self._faces[self._alive]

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

    # -- clipping ------------------------------------------------------------------------------
    def clip(self, normal: np.ndarray, offset: float) -> bool:
        """Intersect with {u : normal . u <= offset}; returns whether any vertex was removed."""
        scale = float(np.linalg.norm(normal))
        if scale == 0.0:
            return False
        normal = normal / scale
        offset = offset / scale
        # Deterministic perturbation keeps the polytope simple (see module docstring).
        offset -= 1e-9 * (1.0 + abs(offset)) * (((self.n_cuts + 1) * 0.6180339887) % 1.0)
        alive = np.flatnonzero(self._alive)
        side = np.full(len(self._coords), -np.inf)
        side[alive] = self._coords[alive] @ normal - offset
        outside = alive[side[alive] > 0.0]
        if outside.size == 0:
            return False
        face = 2 * self.dim + self.n_cuts
        self.n_cuts += 1
        self.normals = np.vstack([self.normals, normal])
        self.offsets = np.append(self.offsets, offset)
        new_coords, new_faces = [], []
        for b in outside.tolist():
            for key in self._keys(b):
                partners = self._edges[key]
                partners.remove(b)
                if not partners:
                    del self._edges[key]
                    continue
                a = partners[0]
                if side[a] <= 0.0:  # the edge a-b crosses the plane
                    t = side[a] / (side[a] - side[b])
                    new_coords.append(self._coords[a] + t * (self._coords[b] - self._coords[a]))
                    new_faces.append(key + (face,))
        self._alive[outside] = False
        if new_coords:
            first = len(self._coords)
            self._coords = np.vstack([self._coords, new_coords])
            self._faces = np.vstack([self._faces, np.array(new_faces, dtype=np.int64)])
            self._alive = np.concatenate([self._alive, np.ones(len(new_coords), dtype=bool)])
            for v in range(first, len(self._coords)):
                self._link(v)
        if len(self._coords) > 4 * max(int(self._alive.sum()), 16):
            self._compact()
        return True

    def _keys(self, v: int) -> list[tuple[int, ...]]:
        """
        Return the k edges of vertex v.

        Each is given as the sorted k - 1 faces it shares with its neighbour.
        """
        faces = sorted(self._faces[v].tolist())
        return [tuple(faces[:i] + faces[i + 1:]) for i in range(len(faces))]

    def _link(self, v: int) -> None:
        for key in self._keys(v):
            self._edges.setdefault(key, []).append(v)

    def _compact(self) -> None:
        """Drop dead vertices from the arrays and renumber the edges."""
        keep = np.flatnonzero(self._alive)
        self._coords, self._faces = self._coords[keep], self._faces[keep]
        self._alive = np.ones(len(keep), dtype=bool)
        self._edges = {}
        for v in range(len(keep)):
            self._link(v)
