"""
Closed-form distance kernels for cables and convex bodies, vectorised over leading axes (SI).

A cable is a segment P(t) = p0 + t (p1 - p0), t in [0, 1].  Shapes are given in their own
local frame (the caller transforms the segment into it):

- box: centred at the origin, half edge lengths ``half`` (3,) (a :class:`Prism` of a rectangle);
- prism: a convex polygon (n, 2) in the local xy-plane, counter-clockwise, extruded over
  z in [z0, z1] (:class:`Prism`; the platform body made from the hull of its anchors);
- cylinder: axis along local z, centred, ``radius`` and ``half_length`` (capped, finite);
- sphere: centred, ``radius``;
- half-space: {x : n . x <= offset} is the solid, n a unit normal pointing into free space.

Signed distance of a point: Euclidean distance to the solid outside, minus the distance to its
boundary inside.  The signed distance of a segment to a solid is the smallest signed distance of
its points, min_t sd(P(t)): the exact distance when they are disjoint, and minus the depth of
the segment's deepest point when it enters the solid (< 0 exactly when the segment meets the
interior).  It is a convex function of t for every convex solid.

Exact closed forms: segment-segment, point-polytope, segment-sphere, segment-half-space and
segment-polytope (box, prism).  For a disjoint segment and polytope the closest pair involves an
endpoint or an edge, so the distance is the least of the endpoints' distances and the
segment-edge distances; the depth of the deepest point is a one-dimensional linear programme
(max over t of the least face slack), solved exactly on its breakpoints.

Segment-cylinder has no practical closed form (segment-circle distances are roots of a
quartic): :func:`segment_cylinder` bisects on the sign of a subgradient of the convex
function t -> sd(P(t)).  After N halvings a minimiser lies in a bracket of width 2^-N, so the
returned value is attained by a point of the segment and exceeds the minimum by at most
L 2^-N (L the segment length, sd being 1-Lipschitz): 6e-8 L for the default N = 24.

Convex body against convex body (the platform against an obstacle): :func:`polytope_convex`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: squared length [m^2] below which a segment counts as a point
_EPS_LENGTH2 = 1e-24
#: default number of halvings of the segment-cylinder bisection (error <= L 2^-N)
CYLINDER_ITERATIONS = 24


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _unit_clip(t: np.ndarray) -> np.ndarray:
    """Return t clipped to [0, 1] (two ufuncs: np.clip costs more on small arrays)."""
    return np.minimum(np.maximum(t, 0.0), 1.0)


def _norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(a, a))


# --------------------------------------------------------------------------- points, segments

def point_segment(x: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from points x to segments [p0, p1] (..., 3), and the parameter t of the foot."""
    d = p1 - p0
    dd = _dot(d, d)
    t = _unit_clip(_dot(x - p0, d) / np.where(dd > _EPS_LENGTH2, dd, 1.0))
    t = np.where(dd > _EPS_LENGTH2, t, 0.0)
    return _norm(p0 + t[..., None] * d - x), t


def segment_segment(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray,
                    q1: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the distance between segments [p0, p1] and [q0, q1] (..., 3) and a closest pair (s, t).

    Ericson, Real-Time Collision Detection 5.1.9: exact, also for parallel, overlapping and
    zero-length segments.
    """
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = _dot(d1, d1)
    e = _dot(d2, d2)
    b = _dot(d1, d2)
    c = _dot(d1, r)
    f = _dot(d2, r)
    a_ok = a > _EPS_LENGTH2
    e_ok = e > _EPS_LENGTH2
    sa = np.where(a_ok, a, 1.0)
    se = np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    skew = denom > 1e-12 * a * e  # not parallel: the lines have one closest pair
    s = np.where(skew, _unit_clip((b * f - c * e) / np.where(skew, denom, 1.0)), 0.0)
    t = (b * s + f) / se
    s = np.where(t < 0.0, _unit_clip(-c / sa),
                 np.where(t > 1.0, _unit_clip((b - c) / sa), s))
    t = _unit_clip(t)
    # degenerate segments: a point against a segment, or two points
    t = np.where(a_ok, np.where(e_ok, t, 0.0), np.where(e_ok, _unit_clip(f / se), 0.0))
    s = np.where(a_ok, np.where(e_ok, s, _unit_clip(-c / sa)), 0.0)
    gap = r + s[..., None] * d1 - t[..., None] * d2
    return _norm(gap), s, t


def segment_sphere(p0: np.ndarray, p1: np.ndarray,
                   radius: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of segments to the sphere of ``radius`` at the origin, and its t (exact)."""
    dist, t = point_segment(np.zeros(3), p0, p1)
    return dist - radius, t


def segment_halfspace(p0: np.ndarray, p1: np.ndarray, normal: np.ndarray,
                      offset: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of segments to the solid {x : n . x <= offset}, n unit (exact: affine)."""
    s0 = _dot(p0, normal) - offset
    s1 = _dot(p1, normal) - offset
    return np.minimum(s0, s1), np.where(s1 < s0, 1.0, 0.0)


# --------------------------------------------------------------------------- prisms (polytopes)

@dataclass(frozen=True)
class Prism:
    """
    A convex polygon (n, 2), counter-clockwise in the local xy-plane, times [z0, z1].

    Derived: ``planes`` (F, 3) outward unit normals and ``offsets`` (F,) (n . x <= offset inside),
    ``vertices`` (2n, 3) (bottom ring then top ring), ``edges`` (3n, 2) vertex indices, ``faces``
    (F, m) vertex loops counter-clockwise seen from outside (padded by repeating a vertex).
    """

    polygon: np.ndarray
    z0: float
    z1: float
    planes: np.ndarray = field(init=False, repr=False, compare=False)
    offsets: np.ndarray = field(init=False, repr=False, compare=False)
    vertices: np.ndarray = field(init=False, repr=False, compare=False)
    edges: np.ndarray = field(init=False, repr=False, compare=False)
    faces: np.ndarray = field(init=False, repr=False, compare=False)
    edge_normals_2d: np.ndarray = field(init=False, repr=False, compare=False)
    edge_offsets_2d: np.ndarray = field(init=False, repr=False, compare=False)
    edges_2d: np.ndarray = field(init=False, repr=False, compare=False)
    edge_lengths2_2d: np.ndarray = field(init=False, repr=False, compare=False)
    #: half edge lengths when the prism is a centred, axis-aligned box, else None
    half: np.ndarray | None = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        poly = np.asarray(self.polygon, float)
        if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3:
            raise ValueError(f'prism polygon must have shape (n >= 3, 2), got {poly.shape}')
        if not self.z1 > self.z0:
            raise ValueError(f'prism needs z1 > z0, got [{self.z0:g}, {self.z1:g}]')
        n = len(poly)
        edge = np.roll(poly, -1, axis=0) - poly
        length = np.linalg.norm(edge, axis=1)
        nxt = np.roll(edge, -1, axis=0)
        turn = edge[:, 0] * nxt[:, 1] - edge[:, 1] * nxt[:, 0]
        if np.any(length <= 1e-12) or np.any(turn <= 0.0):
            raise ValueError('prism polygon must be strictly convex and counter-clockwise')
        n2 = np.stack([edge[:, 1], -edge[:, 0]], axis=1) / length[:, None]
        c2 = np.einsum('ij,ij->i', n2, poly)
        planes = np.concatenate([np.column_stack([n2, np.zeros(n)]), [[0, 0, 1.0], [0, 0, -1.0]]])
        offsets = np.concatenate([c2, [self.z1, -self.z0]])
        verts = np.concatenate([np.column_stack([poly, np.full(n, self.z0)]),
                                np.column_stack([poly, np.full(n, self.z1)])])
        k = np.arange(n)
        edges = np.concatenate([np.column_stack([k, (k + 1) % n]),
                                np.column_stack([n + k, n + (k + 1) % n]),
                                np.column_stack([k, n + k])])
        m = max(n, 4)
        faces = np.empty((n + 2, m), int)
        for i in range(n):  # side face i: outward normal n2[i]
            faces[i] = ([i, (i + 1) % n, n + (i + 1) % n, n + i] + [n + i] * (m - 4))[:m]
        faces[n] = list(n + k) + [n + n - 1] * (m - n)           # top, normal +z
        faces[n + 1] = list(k[::-1]) + [0] * (m - n)               # bottom, normal -z
        for name, value in (('polygon', poly), ('planes', planes), ('offsets', offsets),
                            ('vertices', verts), ('edges', edges), ('faces', faces),
                            ('edge_normals_2d', n2), ('edge_offsets_2d', c2),
                            ('edges_2d', edge), ('edge_lengths2_2d', length ** 2)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        hx, hy = poly[2]
        rect = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        is_box = n == 4 and np.allclose(poly, rect, atol=0.0) and np.isclose(self.z0, -self.z1)
        object.__setattr__(self, 'half', _box_half(hx, hy, self.z1) if is_box else None)
        object.__setattr__(self, 'z0', float(self.z0))
        object.__setattr__(self, 'z1', float(self.z1))

    @classmethod
    def box(cls, half: np.ndarray) -> 'Prism':
        """Return the box [-h, h]^3 with half edge lengths h (3,)."""
        hx, hy, hz = (float(v) for v in half)
        return cls(np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]), -hz, hz)

    @classmethod
    def regular(cls, radius: float, half_length: float, sides: int) -> 'Prism':
        """
        Return the regular ``sides``-gon prism circumscribing a cylinder.

        It contains the cylinder; its vertices are radius / cos(pi / sides) from the axis.
        """
        ang = (np.arange(sides) + 0.5) * 2.0 * np.pi / sides
        rv = radius / np.cos(np.pi / sides)
        return cls(np.column_stack([rv * np.cos(ang), rv * np.sin(ang)]), -half_length,
                   half_length)

    @property
    def bounding_radius(self) -> float:
        """Radius of a ball about the local origin containing the prism."""
        return float(np.max(np.linalg.norm(self.vertices, axis=1)))


def _box_half(hx: float, hy: float, hz: float) -> np.ndarray:
    half = np.array([hx, hy, hz], float)
    half.setflags(write=False)
    return half


def _polygon_sd(xy: np.ndarray, prism: Prism) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the signed distance of 2-D points (..., 2) to the prism's polygon, and a closest point.

    The closest boundary point outside, the point itself inside.
    """
    n2, c2, poly = prism.edge_normals_2d, prism.edge_offsets_2d, prism.polygon
    slack = xy[..., None, 0] * n2[:, 0] + xy[..., None, 1] * n2[:, 1] - c2  # (..., n)
    inside = np.max(slack, axis=-1)
    e = np.roll(poly, -1, axis=0) - poly
    ee = np.einsum('ij,ij->i', e, e)
    rel = xy[..., None, :] - poly                                             # (..., n, 2)
    t = _unit_clip((rel[..., 0] * e[:, 0] + rel[..., 1] * e[:, 1]) / ee)
    foot = poly + t[..., None] * e
    gap = xy[..., None, :] - foot
    dist2 = gap[..., 0] ** 2 + gap[..., 1] ** 2
    k = np.argmin(dist2, axis=-1)[..., None]
    out = np.sqrt(np.take_along_axis(dist2, k, axis=-1)[..., 0])
    closest = np.take_along_axis(foot, k[..., None], axis=-2)[..., 0, :]
    is_in = inside <= 0.0
    return np.where(is_in, inside, out), np.where(is_in[..., None], xy, closest)


def _polygon_distance(xy: np.ndarray, prism: Prism) -> np.ndarray:
    """Return the signed distance of 2-D points (..., 2) to the prism's polygon (lean)."""
    inside = np.max(xy @ prism.edge_normals_2d.T - prism.edge_offsets_2d, axis=-1)
    rel = xy[..., None, :] - prism.polygon                                    # (..., n, 2)
    t = _unit_clip(np.sum(rel * prism.edges_2d, axis=-1) / prism.edge_lengths2_2d)
    gap = rel - t[..., None] * prism.edges_2d
    out = np.sqrt(np.min(np.sum(gap * gap, axis=-1), axis=-1))
    return np.where(inside <= 0.0, inside, out)


def point_box(x: np.ndarray, half: np.ndarray) -> np.ndarray:
    """Exact signed distance of points x (..., 3) to the box [-half, half]."""
    e = np.abs(x) - half
    outside = np.sqrt(np.sum(np.maximum(e, 0.0) ** 2, axis=-1))
    return np.where(np.any(e > 0.0, axis=-1), outside, np.max(e, axis=-1))


def point_prism(x: np.ndarray, prism: Prism) -> np.ndarray:
    """Exact signed distance of points x (..., 3) to a prism (product of polygon and interval)."""
    if prism.half is not None:
        return point_box(x, prism.half)
    e2 = _polygon_distance(x[..., :2], prism)
    ez = np.maximum(prism.z0 - x[..., 2], x[..., 2] - prism.z1)
    outside = np.sqrt(np.maximum(e2, 0.0) ** 2 + np.maximum(ez, 0.0) ** 2)
    return np.where((e2 > 0.0) | (ez > 0.0), outside, np.maximum(e2, ez))


def project_prism(x: np.ndarray, prism: Prism) -> np.ndarray:
    """Return the closest point of the prism to points x (..., 3) outside it (x itself inside)."""
    xy = _polygon_sd(x[..., :2], prism)[1]
    return np.concatenate([xy, np.clip(x[..., 2:], prism.z0, prism.z1)], axis=-1)


def _deepest(p0: np.ndarray, d: np.ndarray, planes: np.ndarray,
             offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the depth of the segment's deepest point in the polytope, and its t.

    That is max over t in [0, 1] of min_k (offset_k - n_k . (p0 + t d)), exactly: the optimum
    of this 1-D linear programme is at t = 0, 1 or where two face slacks cross.
    """
    alpha = offsets - np.einsum('...i,ki->...k', p0, planes)
    beta = np.einsum('...i,ki->...k', d, planes)
    k, m = np.triu_indices(len(planes), 1)
    db = beta[..., k] - beta[..., m]
    ok = np.abs(db) > 1e-300
    cross = np.where(ok, (alpha[..., k] - alpha[..., m]) / np.where(ok, db, 1.0), 0.0)
    shape = alpha.shape[:-1]
    cand = np.concatenate([np.zeros(shape + (1,)), np.ones(shape + (1,)),
                           _unit_clip(cross)], axis=-1)                 # (..., C)
    depth = np.min(alpha[..., None, :] - cand[..., :, None] * beta[..., None, :], axis=-1)
    j = np.argmax(depth, axis=-1)[..., None]
    return (np.take_along_axis(depth, j, axis=-1)[..., 0],
            np.take_along_axis(cand, j, axis=-1)[..., 0])


def segment_prism(p0: np.ndarray, p1: np.ndarray, prism: Prism) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the exact signed distance of segments (..., 3) to a prism or box, and its t.

    Disjoint: the least of the endpoint distances and the segment-edge distances.  Meeting the
    interior: minus the depth of the deepest point (:func:`_deepest`).
    """
    d = p1 - p0
    depth, t_deep = _deepest(p0, d, prism.planes, prism.offsets)
    ea = prism.vertices[prism.edges[:, 0]]
    eb = prism.vertices[prism.edges[:, 1]]
    edge_d, edge_s, _ = segment_segment(p0[..., None, :], p1[..., None, :], ea, eb)
    cand = np.concatenate([point_prism(p0, prism)[..., None], point_prism(p1, prism)[..., None],
                           edge_d], axis=-1)
    tc = np.concatenate([np.zeros(edge_s.shape[:-1] + (1,)), np.ones(edge_s.shape[:-1] + (1,)),
                         edge_s], axis=-1)
    j = np.argmin(cand, axis=-1)[..., None]
    dist = np.take_along_axis(cand, j, axis=-1)[..., 0]
    t = np.take_along_axis(tc, j, axis=-1)[..., 0]
    inside = depth > 0.0
    return np.where(inside, -depth, dist), np.where(inside, t_deep, t)


# --------------------------------------------------------------------------- cylinders

def point_cylinder(x: np.ndarray, radius: float, half_length: float) -> np.ndarray:
    """Exact signed distance of points (..., 3) to the capped cylinder along local z."""
    er = np.hypot(x[..., 0], x[..., 1]) - radius
    ez = np.abs(x[..., 2]) - half_length
    outside = np.sqrt(np.maximum(er, 0.0) ** 2 + np.maximum(ez, 0.0) ** 2)
    return np.where((er > 0.0) | (ez > 0.0), outside, np.maximum(er, ez))


def project_cylinder(x: np.ndarray, radius: float, half_length: float) -> np.ndarray:
    """Return the closest point of the solid cylinder to points outside it (x itself inside)."""
    rho = np.hypot(x[..., 0], x[..., 1])
    scale = np.where(rho > radius, radius / np.where(rho > 0.0, rho, 1.0), 1.0)
    return np.stack([x[..., 0] * scale, x[..., 1] * scale,
                     np.clip(x[..., 2], -half_length, half_length)], axis=-1)


def _cylinder_slope(q: np.ndarray, d: np.ndarray, radius: float, half_length: float) -> np.ndarray:
    """Return a subgradient of sd_cylinder at q, dotted with d (its sign steers the bisection)."""
    rho = np.hypot(q[..., 0], q[..., 1])
    er = rho - radius
    ez = np.abs(q[..., 2]) - half_length
    radial = (q[..., 0] * d[..., 0] + q[..., 1] * d[..., 1]) / np.where(rho > 0.0, rho, 1.0)
    axial = np.sign(q[..., 2]) * d[..., 2]
    out = np.maximum(er, 0.0) * radial + np.maximum(ez, 0.0) * axial
    return np.where((er > 0.0) | (ez > 0.0), out, np.where(er >= ez, radial, axial))


def segment_cylinder(p0: np.ndarray, p1: np.ndarray, radius: float, half_length: float,
                     iterations: int = CYLINDER_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the signed distance of segments (..., 3) to a capped cylinder, and its t.

    By bisection on a subgradient of the convex t -> sd(P(t)): at most L 2^-iterations above
    the minimum.
    """
    d = p1 - p0
    lo = np.zeros(p0.shape[:-1])
    hi = np.ones(p0.shape[:-1])
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        up = _cylinder_slope(p0 + mid[..., None] * d, d, radius, half_length) > 0.0
        hi = np.where(up, mid, hi)
        lo = np.where(up, lo, mid)
    s_lo = point_cylinder(p0 + lo[..., None] * d, radius, half_length)
    s_hi = point_cylinder(p0 + hi[..., None] * d, radius, half_length)
    return np.minimum(s_lo, s_hi), np.where(s_hi < s_lo, hi, lo)


# --------------------------------------------------------------------------- convex bodies

#: the local shape of a convex obstacle or body: ("box", Prism) | ("prism", Prism) |
#: ("cylinder", (radius, half_length)) -- what :func:`polytope_convex` accepts as ``shape``
ConvexShape = tuple


def shape_support_min(n: np.ndarray, shape: ConvexShape) -> tuple[np.ndarray, np.ndarray]:
    """
    Return min_b n . b over a local shape, and a minimiser, for directions n (..., 3).

    On ties the minimiser is the centre of the minimising face.  Box and cylinder are centred:
    max_b n . b = -min.
    """
    kind, geom = shape
    if kind == 'cylinder':
        radius, half = geom
        nxy = np.hypot(n[..., 0], n[..., 1])
        scale = -radius / np.where(nxy > 0.0, nxy, 1.0)
        point = np.stack([n[..., 0] * scale, n[..., 1] * scale, -half * np.sign(n[..., 2])], -1)
        return -radius * nxy - half * np.abs(n[..., 2]), point
    if kind == 'box':
        point = -np.sign(n) * geom.half
        return _dot(n, point), point
    dots = np.einsum('...i,vi->...v', n, geom.vertices)
    j = np.argmin(dots, axis=-1)
    return np.take_along_axis(dots, j[..., None], axis=-1)[..., 0], geom.vertices[j]


def segment_shape(p0: np.ndarray, p1: np.ndarray, shape: ConvexShape,
                  iterations: int = CYLINDER_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance and t of segments to a local convex shape (box, prism or cylinder)."""
    kind, geom = shape
    if kind == 'cylinder':
        return segment_cylinder(p0, p1, geom[0], geom[1], iterations)
    return segment_prism(p0, p1, geom)


def project_shape(x: np.ndarray, shape: ConvexShape) -> np.ndarray:
    """Return the closest point of a local convex shape to points outside it."""
    kind, geom = shape
    if kind == 'cylinder':
        return project_cylinder(x, geom[0], geom[1])
    return project_prism(x, geom)


def _shape_axes(shape: ConvexShape) -> np.ndarray:
    """Face normals and edge directions (up to sign) of a local shape: candidate axes."""
    kind, geom = shape
    if kind == 'cylinder':
        return np.array([[0.0, 0.0, 1.0]])
    if kind == 'box':
        return np.eye(3)
    n2 = geom.edge_normals_2d
    return np.concatenate([geom.planes[:-1], np.column_stack([-n2[:, 1], n2[:, 0],
                                                              np.zeros(len(n2))])])


def _shape_edge_dirs(shape: ConvexShape) -> np.ndarray:
    kind, geom = shape
    if kind == 'prism':
        n2 = geom.edge_normals_2d
        return np.concatenate([np.column_stack([-n2[:, 1], n2[:, 0], np.zeros(len(n2))]),
                               [[0.0, 0.0, 1.0]]])
    return _shape_axes(shape)


def polytope_convex(vertices: np.ndarray, polytope: Prism, shape: ConvexShape,
                    iterations: int = CYLINDER_ITERATIONS) -> np.ndarray:
    """
    Signed distance between a polytope and a centred convex shape (box or cylinder).

    ``vertices`` (..., V, 3) are the vertices of ``polytope`` moved rigidly into the shape's
    local frame.  Disjoint bodies: the exact distance, the least of (a) the polytope's edges
    against the solid shape and (b) each face against the shape's support point beyond it when
    that point projects into the face (a closest pair has its polytope point on an edge or
    inside a face whose normal it is).  Whether they are disjoint is decided by separating axes:
    sigma(n) = min_B n.b - max_A n.a is a lower bound of the signed distance for every unit n;
    the candidates are the polytope's face normals, the shape's axes, cross products of edge
    directions and the direction of the closest pair found, so a positive sigma proves the
    bodies apart (and always does for disjoint bodies farther apart than about 0.1 mm).
    Otherwise the value is the largest sigma (<= 0; a lower bound of minus the penetration
    depth, and exactly minus it for two polytopes).
    """
    if shape[0] not in ('box', 'cylinder'):
        raise ValueError(f'polytope_convex: shape must be a box or cylinder, got {shape[0]!r}')
    n_poly = len(polytope.polygon)
    ea = vertices[..., polytope.edges[:, 0], :]
    eb = vertices[..., polytope.edges[:, 1], :]
    edge_sd, edge_t = segment_shape(ea, eb, shape, iterations)              # (..., E)
    fv = vertices[..., polytope.faces, :]                                   # (..., F, m, 3)
    normal = np.cross(fv[..., 1, :] - fv[..., 0, :], fv[..., 2, :] - fv[..., 1, :])
    normal = normal / _norm(normal)[..., None]
    offset = _dot(normal, fv[..., 0, :])
    s_val, s_pt = shape_support_min(normal, shape)                          # (..., F)
    face_d = s_val - offset
    side = _dot(np.cross(np.roll(fv, -1, axis=-2) - fv, s_pt[..., None, :] - fv),
                normal[..., None, :])
    face_d = np.where((face_d >= 0.0) & np.all(side >= -1e-12, axis=-1), face_d, np.inf)
    j_edge = np.argmin(edge_sd, axis=-1)[..., None]
    best_edge = np.take_along_axis(edge_sd, j_edge, axis=-1)[..., 0]
    j_face = np.argmin(face_d, axis=-1)[..., None]
    best_face = np.take_along_axis(face_d, j_face, axis=-1)[..., 0]
    dist = np.minimum(best_edge, best_face)
    t = np.take_along_axis(edge_t, j_edge, axis=-1)
    a_j = np.take_along_axis(ea, j_edge[..., None], axis=-2)[..., 0, :]
    b_j = np.take_along_axis(eb, j_edge[..., None], axis=-2)[..., 0, :]
    x = a_j + t * (b_j - a_j)
    gap = project_shape(x, shape) - x
    n_edge = gap / np.maximum(_norm(gap), 1e-300)[..., None]
    n_face = np.take_along_axis(normal, j_face[..., None], axis=-2)[..., 0, :]
    n0 = np.where((best_face < best_edge)[..., None], n_face, n_edge)
    body_dirs = np.concatenate([eb[..., :n_poly, :] - ea[..., :n_poly, :],
                                eb[..., 2 * n_poly:2 * n_poly + 1, :]
                                - ea[..., 2 * n_poly:2 * n_poly + 1, :]], axis=-2)
    shape_dirs = _shape_edge_dirs(shape)
    crosses = np.cross(body_dirs[..., :, None, :], shape_dirs).reshape(
        body_dirs.shape[:-2] + (-1, 3))
    axes = np.broadcast_to(_shape_axes(shape), crosses.shape[:-2] + _shape_axes(shape).shape)
    cand = np.concatenate([normal, axes, crosses, n0[..., None, :]], axis=-2)
    length = _norm(cand)
    cand = cand / np.where(length > 1e-9, length, 1.0)[..., None]
    min_b = shape_support_min(cand, shape)[0]                 # centred: max_b = -min_b
    dots = np.einsum('...ci,...vi->...cv', cand, vertices)
    sigma = np.maximum(min_b - dots.max(axis=-1), min_b + dots.min(axis=-1))
    sigma = np.max(np.where(length > 1e-9, sigma, -np.inf), axis=-1)
    return np.where(sigma > 0.0, dist, sigma)


def polytope_halfspace(vertices: np.ndarray, normal: np.ndarray,
                       offset: float | np.ndarray) -> np.ndarray:
    """
    Return the exact signed distance of polytopes (vertices (..., V, 3)) to n . x <= offset.

    The least signed distance of a vertex (the support function).
    """
    return np.min(np.einsum('...vi,i->...v', vertices, normal), axis=-1) - offset


def cylinder_halfspace(center: np.ndarray, axis: np.ndarray, radius: float, half_length: float,
                       normal: np.ndarray, offset: float | np.ndarray) -> np.ndarray:
    """Exact signed distance of capped cylinders (centre, unit axis (..., 3)) to a half-space."""
    na = _dot(axis, np.broadcast_to(normal, axis.shape))
    lowest = (_dot(center, np.broadcast_to(normal, center.shape)) - half_length * np.abs(na)
              - radius * np.sqrt(np.maximum(1.0 - na * na, 0.0)))
    return lowest - offset
