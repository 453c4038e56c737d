"""Convex polytopes in a chart's tangent space, kept as vertices with their face incidences.

Henderson's chart domain (Sec. IV, [36]): the box [-r, r]^k around the radius-r ball, cut by one
half-space per neighbouring chart.  Clipping is the incremental double-description step: vertices
on the wrong side are dropped and one new vertex is made on every edge that crosses the plane
(two vertices span an edge of a simple polytope when they share k - 1 faces).  Every plane is
offset by a tiny deterministic amount so that polytopes stay simple (no vertex on two cuts).
"""

from __future__ import annotations

import numpy as np

_BOX_FACES_PER_DIM = 2


class Polytope:
    """A bounded convex polytope {u : A u <= b} in R^k with its vertex list."""

    def __init__(self, dim: int, half_width: float) -> None:
        if not 1 <= dim <= 6:
            raise ValueError(f"chart dimension must be between 1 and 6, got {dim}")
        self.dim = dim
        self.half_width = float(half_width)
        corners = np.array(np.meshgrid(*([[-1.0, 1.0]] * dim), indexing="ij")).reshape(dim, -1).T
        self.vertices = corners * half_width
        n_faces = _BOX_FACES_PER_DIM * dim
        # incidence[v, f]: vertex v lies on face f.  Face 2j is u_j = -w, face 2j+1 is u_j = +w.
        incidence = np.zeros((len(corners), n_faces), dtype=bool)
        for j in range(dim):
            incidence[:, 2 * j] = corners[:, j] < 0
            incidence[:, 2 * j + 1] = corners[:, j] > 0
        self.incidence = incidence
        self.normals = np.zeros((0, dim))
        self.offsets = np.zeros(0)
        self.n_cuts = 0

    def contains(self, u: np.ndarray, tol: float = 1e-12) -> bool:
        """Whether u lies in the polytope (the box and every cut)."""
        if np.any(np.abs(u) > self.half_width + tol):
            return False
        return bool(np.all(self.normals @ u <= self.offsets + tol))

    def clip(self, normal: np.ndarray, offset: float) -> bool:
        """Intersect with {u : normal . u <= offset}; returns whether any vertex was removed."""
        scale = float(np.linalg.norm(normal))
        if scale == 0.0:
            return False
        normal = normal / scale
        offset = offset / scale
        # Deterministic perturbation keeps the polytope simple (see module docstring).
        self.n_cuts += 1
        offset -= 1e-9 * (1.0 + abs(offset)) * ((self.n_cuts * 0.6180339887) % 1.0)
        side = self.vertices @ normal - offset
        outside = side > 0.0
        if not outside.any():
            return False
        inside = ~outside
        if not inside.any():
            self.vertices = np.zeros((0, self.dim))
            self.incidence = np.zeros((0, self.incidence.shape[1] + 1), dtype=bool)
            self._append_face(normal, offset)
            return True
        inc_in = self.incidence[inside]
        inc_out = self.incidence[outside]
        shared = inc_in.astype(np.int32) @ inc_out.T.astype(np.int32)
        pairs_in, pairs_out = np.nonzero(shared >= self.dim - 1)
        v_in = self.vertices[inside][pairs_in]
        v_out = self.vertices[outside][pairs_out]
        s_in = side[inside][pairs_in]
        s_out = side[outside][pairs_out]
        t = (s_in / (s_in - s_out))[:, None]
        new_vertices = v_in + t * (v_out - v_in)
        new_incidence = inc_in[pairs_in] & inc_out[pairs_out]
        vertices = np.vstack([self.vertices[inside], new_vertices])
        incidence = np.vstack([inc_in, new_incidence])
        face_col = np.zeros((len(vertices), 1), dtype=bool)
        face_col[inside.sum():] = True
        self.vertices = vertices
        self.incidence = np.hstack([incidence, face_col])
        self._append_face(normal, offset)
        return True

    def _append_face(self, normal: np.ndarray, offset: float) -> None:
        self.normals = np.vstack([self.normals, normal])
        self.offsets = np.append(self.offsets, offset)

    def farthest_vertex(self) -> tuple[np.ndarray, float]:
        """The vertex of largest norm and that norm (0-vector if the polytope is empty)."""
        if len(self.vertices) == 0:
            return np.zeros(self.dim), 0.0
        norms = np.linalg.norm(self.vertices, axis=1)
        i = int(np.argmax(norms))
        return self.vertices[i], float(norms[i])
