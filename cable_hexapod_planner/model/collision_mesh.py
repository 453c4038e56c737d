"""
Triangle meshes (STL, OBJ, ...) through coal, the maintained successor of hpp-fcl.

The only module importing coal, and only when a mesh obstacle is built.  A mesh is a surface,
not a solid: distances are to its triangles (coal's, negative when a capsule or body overlaps
a triangle), and a cable wholly inside a closed mesh without touching it is not detected.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .orientation import frame_along


def _coal():
    import coal  # loaded with the first mesh only

    return coal


class TriangleMesh:
    """A mesh file loaded once, in its own frame, scaled by ``scale`` (3,)."""

    def __init__(self, path: str | Path, scale: np.ndarray, field: str = 'file') -> None:
        path = Path(path)
        if not path.is_file():
            raise ValueError(f'{field}: no such mesh file {path}')
        coal = _coal()
        try:
            self.model = coal.MeshLoader().load(str(path), np.asarray(scale, float))
        except ValueError as exc:
            lines = [ln for ln in str(exc).splitlines() if ln.startswith('message:')]
            raise ValueError(f'{field}: cannot read mesh {path}: '
                             f'{(lines or [str(exc)])[-1]}') from exc
        if self.model.num_tris == 0:
            raise ValueError(f'{field}: mesh {path} has no triangles')
        self.vertices = np.array(self.model.vertices(), float)
        tris = [self.model.tri_indices(i) for i in range(self.model.num_tris)]
        self.triangles = np.array([[t[0], t[1], t[2]] for t in tris], int)
        self.lower = self.vertices.min(axis=0)
        self.upper = self.vertices.max(axis=0)
        self.path = path
        self._request = coal.DistanceRequest()
        self._identity = coal.Transform3s()

    def _distance(self, shape, rotation: np.ndarray, position: np.ndarray) -> float:
        coal = _coal()
        result = coal.DistanceResult()
        return float(coal.distance(self.model, self._identity, shape,
                                   coal.Transform3s(rotation, position), self._request, result))

    def capsule_distance(self, p0: np.ndarray, p1: np.ndarray, radius: float) -> float:
        """Signed distance from the capsule of axis [p0, p1] (mesh frame) to the triangles."""
        coal = _coal()
        axis = p1 - p0
        length = float(np.linalg.norm(axis))
        if length <= 1e-12:
            return self._distance(coal.Sphere(radius), np.eye(3), p0)
        return self._distance(coal.Capsule(radius, length), frame_along(axis / length),
                              0.5 * (p0 + p1))

    def body_distance(self, body, rotation: np.ndarray, position: np.ndarray) -> float:
        """Signed distance from a coal shape at (rotation, position) in the mesh frame."""
        return self._distance(body, rotation, position)


def convex_body(vertices: np.ndarray):
    """Return a coal convex hull of the points (V, 3) (a body's vertices in its own frame)."""
    coal = _coal()
    points = coal.StdVec_Vec3s()
    for v in np.asarray(vertices, float):
        points.append(v)
    return coal.Convex.convexHull(points, False, '')


def cylinder_body(radius: float, length: float):
    """Return a coal cylinder along its local z (full ``length``)."""
    return _coal().Cylinder(radius, length)
