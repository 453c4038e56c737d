"""
The collision model of a cable hexapod and its scene, vectorised over poses (SI units).

Bohigas et al. take collisions into the planner as infinite-cost chart-to-chart transitions
(Sec. IV; Fig. 9 shows the collisions and the cable tanglement of a straight path).  This
module says, for batches of poses, how far apart every pair of bodies is.  Distances are signed
and between surfaces (cables are capsules of ``cable_radius`` about the segment
A_i -> p + R B_i; negative = penetration):

- cable-cable: every pair of cables.  Two cables whose base anchors (or platform anchors) are
  closer than ``anchor_exclusion`` share that anchor (one winch exit, one attachment point:
  Robot 1's coincident pairs, Robot 2's exits 4.25 mm apart); such a pair (kind
  ``shared_anchor``) is checked on the parts of both cables farther than ``anchor_exclusion``
  from the shared end, where two cables from one point can still touch (when the angle
  between them closes).  Every other pair is checked on the full segments.
- cable-platform: each cable against the platform body, on its part farther than
  ``anchor_exclusion`` from its own platform anchor (the anchor lies on the body, so the full
  segment always touches it); a cable leaving its anchor over the body at an angle beta clears
  it when anchor_exclusion * sin(beta) > cable_radius + anchor_clearance.
- cable-obstacle: each full cable against each obstacle; an obstacle with ``base_structure``
  (the frame carrying the winches) sees only the part farther than ``anchor_exclusion`` from
  the cable's base anchor.
- platform-obstacle: the platform body against each obstacle.

A pose is collision-free when every distance exceeds its threshold (``clearance``, or
``anchor_clearance`` for bodies attached at one anchor); margin = distance - threshold, like the
tension margins.  Per pose the report gives the least distance of each kind and its pair,
exactly (pairs whose lower bound exceeds the kind's least upper bound are pruned).
:meth:`CollisionModel.motion_bound` bounds how much each distance can change between two poses,
which lets a sampled motion be certified collision-free between its samples.

Obstacles follow shape_msgs/SolidPrimitive: a box's ``size`` is its full edge lengths, a
cylinder is centred on its pose along its local z with full ``length``, a sphere is centred;
a half-space's pose is a point of its plane and ``normal`` (in the pose's frame: with the
identity quaternion, the base frame) points into free space; a mesh is a surface in its pose's
frame, scaled by ``scale``.  Poses are [x y z qx qy qz qw] in the base frame.  Every value is
checked against its row of :mod:`..settings` (collision.*, collision.<name>.*).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
import math
from pathlib import Path
import re
from typing import Any

import numpy as np

from . import collision_geometry as geo
from . import collision_kernels as kernels
from .orientation import check_unit_quaternion, quaternion_to_matrix, so3_distance
from .robot import HexapodRobot, ModelError, N_CABLES
from .. import settings

KINDS: tuple[str, ...] = ('cable_cable', 'shared_anchor', 'cable_platform', 'cable_obstacle',
                          'platform_obstacle')
OBSTACLE_TYPES: tuple[str, ...] = settings.row('collision.*.type').choices
PLATFORM_TYPES: tuple[str, ...] = settings.row('collision.platform.type').choices
#: names an obstacle cannot take: its parameters would be the fixed rows collision.<name>...
RESERVED_NAMES = frozenset(name.split('.')[1] for name in settings.COLLISION)
#: sides of the prism circumscribing a cylindrical body against cylindrical obstacles
CYLINDER_BODY_SIDES = 24

_NAME_RE = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')
#: the shape parameters of each obstacle type (besides pose and base_structure)
OBSTACLE_FIELDS = {
    'box': ('size',), 'sphere': ('radius',), 'cylinder': ('radius', 'length'),
    'halfspace': ('normal',), 'mesh': ('file', 'scale'),
}
#: the parameters of each platform body type (besides type)
PLATFORM_FIELDS = {'prism': ('thickness', 'offset'), 'box': ('pose', 'size'),
                   'cylinder': ('pose', 'radius', 'length'), 'none': ()}


def _default(name: str) -> Any:
    """Return the default of the row collision.<name>."""
    value = settings.row(f'collision.{name}').default
    return list(value) if isinstance(value, tuple) else value


# --------------------------------------------------------------------------- validation

def _setting(name: str, value: Any) -> Any:
    """Return a value as plain Python after checking it against its row (ModelError if bad)."""
    plain = value.tolist() if isinstance(value, (np.ndarray, np.generic)) else value
    plain = list(plain) if isinstance(plain, tuple) else plain
    try:
        settings.check(name, plain)
    except settings.SettingError as exc:
        raise ModelError(str(exc)) from None
    return plain


def _pose(value: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Position (3,) and rotation (3, 3) of a pose [x y z qx qy qz qw] (unit quaternion)."""
    pose = np.asarray(_setting(name, value), float)
    try:
        quaternion = check_unit_quaternion(pose[3:])
    except ValueError as exc:
        raise ModelError(f'{name}: {exc} (give x y z qx qy qz qw)') from None
    return pose[:3].copy(), quaternion_to_matrix(quaternion)


def _frozen(arr: Any) -> np.ndarray:
    arr = np.array(arr, float)
    arr.setflags(write=False)
    return arr


def _given(key: str, shape_type: str, values: dict[str, Any], fields: Sequence[str],
           optional: Sequence[str] = ()) -> None:
    """Refuse parameters that a shape does not have, and missing ones it needs."""
    for name, value in values.items():
        if value is not None and name not in fields:
            raise ModelError(f'{key}.{name} is not a parameter of a {shape_type}')
    for name in fields:
        if values.get(name) is None and name not in optional:
            raise ModelError(f'{key}.{name} is required for a {shape_type}')


def check_obstacle_name(name: Any) -> None:
    """Raise ModelError unless ``name`` can name an obstacle (and its parameters)."""
    if not isinstance(name, str) or not _NAME_RE.match(name) or name in RESERVED_NAMES:
        raise ModelError(f'collision.obstacles: invalid obstacle name {name!r} (letters, digits, '
                         f"_; not one of {', '.join(sorted(RESERVED_NAMES))})")


# --------------------------------------------------------------------------- scene parts

@dataclass(frozen=True)
class Obstacle:
    """A named obstacle fixed in the base frame (see the module docstring for conventions)."""

    name: str
    shape_type: str
    position: np.ndarray
    rotation: np.ndarray
    size: np.ndarray | None = None
    radius: float | None = None
    length: float | None = None
    normal: np.ndarray | None = None
    file: str | None = None
    scale: np.ndarray | None = None
    base_structure: bool = False
    #: box / cylinder local shape for the kernels, mesh object, bounding radius about position
    shape: Any = field(default=None, repr=False, compare=False)
    mesh: Any = field(default=None, repr=False, compare=False)
    bounding_radius: float = field(default=math.inf, repr=False, compare=False)


def make_obstacle(name: str, shape_type: str, pose: Sequence[float] | None = None,
                  size: Sequence[float] | None = None, radius: float | None = None,
                  length: float | None = None, normal: Sequence[float] | None = None,
                  file: str | None = None, scale: float | Sequence[float] | None = None,
                  base_structure: bool = False,
                  base_dir: str | Path | None = None) -> Obstacle:
    """Return a validated obstacle; errors name the parameter, e.g. ``collision.table.radius``."""
    key = f'collision.{name}'
    check_obstacle_name(name)
    shape_type = _setting(f'{key}.type', shape_type)
    _given(key, shape_type, {'size': size, 'radius': radius, 'length': length,
                             'normal': normal, 'file': file, 'scale': scale},
           OBSTACLE_FIELDS[shape_type], optional=('scale',))
    if pose is None:
        raise ModelError(f'{key}.pose is required (x y z qx qy qz qw)')
    position, rotation = _pose(pose, f'{key}.pose')
    out: dict[str, Any] = {'name': name, 'shape_type': shape_type,
                           'position': _frozen(position), 'rotation': _frozen(rotation),
                           'base_structure': _setting(f'{key}.base_structure', base_structure)}
    if shape_type == 'box':
        s = np.asarray(_setting(f'{key}.size', size), float)
        out.update(size=_frozen(s), shape=('box', geo.Prism.box(0.5 * s)),
                   bounding_radius=float(0.5 * np.linalg.norm(s)))
    elif shape_type == 'sphere':
        r = float(_setting(f'{key}.radius', radius))
        out.update(radius=r, bounding_radius=r)
    elif shape_type == 'cylinder':
        r = float(_setting(f'{key}.radius', radius))
        h = float(_setting(f'{key}.length', length))
        out.update(radius=r, length=h, shape=('cylinder', (r, 0.5 * h)),
                   bounding_radius=math.hypot(r, 0.5 * h))
    elif shape_type == 'halfspace':
        n = np.asarray(_setting(f'{key}.normal', normal), float)
        if not np.linalg.norm(n) > 1e-9:
            raise ModelError(f'{key}.normal must be a non-zero vector, got {n.tolist()}')
        out.update(normal=_frozen(n / np.linalg.norm(n)))
    else:
        out.update(_mesh(key, file, scale, base_dir))
    return Obstacle(**out)


def _mesh(key: str, file: Any, scale: Any, base_dir: str | Path | None) -> dict[str, Any]:
    """Fields of a mesh obstacle: the file loaded through coal, scaled."""
    scale = [1.0] if scale is None else scale
    sc = np.asarray(_setting(f'{key}.scale', [scale] if np.ndim(scale) == 0 else scale), float)
    sc = np.full(3, sc[0]) if sc.size == 1 else sc
    path = Path(_setting(f'{key}.file', file))
    if not str(file):
        raise ModelError(f'{key}.file must be a path, got {file!r}')
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    from .collision_mesh import TriangleMesh  # the only user of coal, loaded for meshes only

    try:
        mesh = TriangleMesh(path, sc, field=f'{key}.file')
    except ValueError as exc:
        raise ModelError(str(exc)) from None
    corners = np.array([mesh.lower, mesh.upper])
    return {'file': str(path), 'scale': _frozen(sc), 'mesh': mesh,
            'bounding_radius': float(np.max(np.linalg.norm(corners, axis=1)))}


@dataclass(frozen=True)
class PlatformBody:
    """
    The platform's body in the platform frame F2.

    prism: the convex hull of the platform anchors (in their plane z = z_a) extruded over
    z in [z_a + offset, z_a + offset + thickness]; offset 0 puts the anchors on the face
    nearest the base (the body hangs along +z, away from the cables, at the nominal pose).
    box (full edge ``size``) and cylinder (``radius``, full ``length``, along local z) sit at
    ``position`` / ``rotation`` in F2.  Type "none": no body.
    """

    shape_type: str
    position: np.ndarray = field(default_factory=lambda: _frozen(np.zeros(3)))
    rotation: np.ndarray = field(default_factory=lambda: _frozen(np.eye(3)))
    prism: geo.Prism | None = None
    radius: float | None = None
    half_length: float | None = None
    #: bounding ball (centre in the body frame, radius)
    center: np.ndarray = field(default_factory=lambda: _frozen(np.zeros(3)))
    bounding_radius: float = 0.0

    @property
    def shape(self) -> geo.ConvexShape | None:
        """Return the local shape for the segment kernels (None without a body)."""
        if self.shape_type == 'none':
            return None
        if self.shape_type == 'cylinder':
            return ('cylinder', (self.radius, self.half_length))
        return ('prism', self.prism)

    def point_distance(self, x: np.ndarray) -> np.ndarray:
        """Return the signed distance of points (..., 3) given in the body frame."""
        if self.shape_type == 'cylinder':
            return geo.point_cylinder(x, self.radius, self.half_length)
        return geo.point_prism(x, self.prism)

    def vertices(self) -> np.ndarray:
        """Return the body polytope's vertices in the platform frame (V, 3); a cylinder's prism."""
        if self.prism is None:
            return np.zeros((0, 3))
        return self.position + self.prism.vertices @ self.rotation.T

    def triangles(self) -> np.ndarray:
        """Return the faces of the polytope, split in three-vertex faces (T, 3), for drawing."""
        if self.prism is None:
            return np.zeros((0, 3), int)
        out = []
        for face in self.prism.faces:
            loop = [int(v) for k, v in enumerate(face) if k == 0 or v != face[k - 1]]
            loop = loop[:-1] if len(loop) > 3 and loop[-1] == loop[0] else loop
            out += [(loop[0], loop[k], loop[k + 1]) for k in range(1, len(loop) - 1)]
        return np.array(out, int)


def make_platform(robot: HexapodRobot, shape_type: str = _default('platform.type'),
                  thickness: float = _default('platform.thickness'),
                  offset: float = _default('platform.offset'),
                  pose: Sequence[float] = _default('platform.pose'),
                  size: Sequence[float] | None = None, radius: float | None = None,
                  length: float | None = None) -> PlatformBody:
    """Return a validated platform body (see :class:`PlatformBody`)."""
    key = 'collision.platform'
    shape_type = _setting(f'{key}.type', shape_type)
    if shape_type == 'none':
        return PlatformBody('none')
    if shape_type == 'prism':
        _given(key, shape_type, {'size': size, 'radius': radius, 'length': length}, ())
        t = float(_setting(f'{key}.thickness', thickness))
        off = float(_setting(f'{key}.offset', offset))
        b = robot.platform_anchors
        z_a = float(np.mean(b[:, 2]))
        if np.ptp(b[:, 2]) > 1e-9:
            raise ModelError(f'{key}.type prism needs the platform anchors in one plane '
                             'z = const of the platform frame; give a box or cylinder')
        hull = _convex_hull_2d(b[:, :2])
        if len(hull) < 3:
            raise ModelError(f'{key}.type prism needs platform anchors spanning a polygon; '
                             'give a box or cylinder')
        prism = geo.Prism(hull, z_a + off, z_a + off + t)
        c = prism.vertices.mean(axis=0)
        return PlatformBody('prism', prism=prism, center=_frozen(c),
                            bounding_radius=float(np.max(np.linalg.norm(prism.vertices - c,
                                                                        axis=1))))
    _given(key, shape_type, {'size': size, 'radius': radius, 'length': length},
           [f for f in PLATFORM_FIELDS[shape_type] if f != 'pose'])
    position, rotation = _pose(pose, f'{key}.pose')
    common = {'position': _frozen(position), 'rotation': _frozen(rotation)}
    if shape_type == 'box':
        s = np.asarray(_setting(f'{key}.size', size), float)
        return PlatformBody('box', prism=geo.Prism.box(0.5 * s),
                            bounding_radius=float(0.5 * np.linalg.norm(s)), **common)
    r = float(_setting(f'{key}.radius', radius))
    h = 0.5 * float(_setting(f'{key}.length', length))
    return PlatformBody('cylinder', prism=geo.Prism.regular(r, h, CYLINDER_BODY_SIDES), radius=r,
                        half_length=h, bounding_radius=math.hypot(r, h), **common)


def _convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """Return the counter-clockwise hull of 2-D points (monotone chain, no repeated points)."""
    pts = sorted({(round(float(x), 12), round(float(y), 12)) for x, y in points})
    if len(pts) < 3:
        return np.array(pts)

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 1e-15:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


# --------------------------------------------------------------------------- report

@dataclass(frozen=True)
class CollisionReport:
    """
    Per pose (leading axis B): the least surface distance of each kind of KINDS [m].

    +inf when nothing of that kind is checked.  pair[..., k, :] is (i, j) for cable_cable and
    shared_anchor, (i, -1) for cable_platform, (i, o) for cable_obstacle and (-1, o) for
    platform_obstacle: cables 0-based, o indexes ``obstacle_names``.  thresholds (5,): the
    distance each kind must exceed (clearance, or anchor_clearance for what is attached at an
    anchor); margins = distance - thresholds; collision_free = every margin > 0.
    """

    distance: np.ndarray
    pair: np.ndarray
    thresholds: np.ndarray
    obstacle_names: tuple[str, ...]

    @property
    def margins(self) -> np.ndarray:
        """Return distance - threshold per kind, (B, 5)."""
        return self.distance - self.thresholds

    @property
    def margin(self) -> np.ndarray:
        """Return the least margin of each pose (B,)."""
        return np.min(self.margins, axis=-1)

    @property
    def binding(self) -> np.ndarray:
        """Return the index into KINDS of the kind with the least margin (B,)."""
        return np.argmin(self.margins, axis=-1)

    @property
    def collision_free(self) -> np.ndarray:
        """Tell, per pose, whether every margin is positive."""
        return self.margin > 0.0

    def kind(self, name: str) -> np.ndarray:
        """Return the least distance of the kind ``name`` (B,)."""
        return self.distance[..., KINDS.index(name)]

    def describe(self, b: int | None = None, kind: str | None = None) -> str:
        """Return one line: the closest pair of pose b (of ``kind``, default the binding one)."""
        return describe_pair(self.distance if b is None else self.distance[b],
                             self.pair if b is None else self.pair[b], self.thresholds,
                             self.obstacle_names, kind)


def describe_pair(distance: np.ndarray, pair: np.ndarray, thresholds: np.ndarray,
                  obstacle_names: Sequence[str], kind: str | None = None) -> str:
    """
    Return one line naming the closest pair of one kind and how far apart it is.

    ``distance`` (5,) and ``pair`` (5, 2) per kind, as a :class:`CollisionReport` row holds them;
    ``kind`` None picks the kind with the least margin.
    """
    k = int(np.argmin(distance - thresholds)) if kind is None else KINDS.index(kind)
    dist = float(distance[k])
    if not np.isfinite(dist):
        return f'{KINDS[k]}: nothing checked'
    i, j = (int(v) for v in pair[k])
    what = {'cable_cable': lambda: f'cables {i + 1} and {j + 1}',
            'shared_anchor': lambda: f'cables {i + 1} and {j + 1} beside their shared anchor',
            'cable_platform': lambda: f'cable {i + 1} and the platform',
            'cable_obstacle': lambda: f'cable {i + 1} and {obstacle_names[j]}',
            'platform_obstacle': lambda: f'the platform and {obstacle_names[j]}'}
    return (f'{KINDS[k]}: {what[KINDS[k]]()} {dist * 1e3:.2f} mm apart '
            f'(needs > {thresholds[k] * 1e3:.2f} mm)')


@dataclass(frozen=True)
class PoseState:
    """
    What :meth:`CollisionModel.motion_bound` needs of poses (leading axes B).

    length (B, 6) of the cables; per pair of cables (B, 15): sine = sin(gamma / 2) of the angle
    between them and near = the distance of their ends trimmed at a shared anchor (used for the
    pairs sharing one); reach (B,) the largest distance of a base anchor from p.
    """

    length: np.ndarray
    sine: np.ndarray
    near: np.ndarray
    reach: np.ndarray

    def __getitem__(self, index: Any) -> PoseState:
        """Return the states of some poses (numpy indexing of the leading axis)."""
        return PoseState(self.length[index], self.sine[index], self.near[index],
                         self.reach[index])

    @staticmethod
    def filled(poses: int, pairs: int, value: float) -> PoseState:
        """Return the states of ``poses`` poses and ``pairs`` pairs of cables, all ``value``."""
        return PoseState(np.full((poses, N_CABLES), value), np.full((poses, pairs), value),
                         np.full((poses, pairs), value), np.full(poses, value))

    def put(self, index: Any, other: PoseState) -> None:
        """Write the states of ``other`` into the poses ``index`` (numpy indexing)."""
        for f in _STATE_FIELDS:
            getattr(self, f)[index] = getattr(other, f)

    @staticmethod
    def concatenate(states: Sequence[PoseState]) -> PoseState:
        """Return the states of several batches, one after the other."""
        return PoseState(*(np.concatenate([getattr(s, f) for s in states])
                           for f in _STATE_FIELDS))


_STATE_FIELDS = ('length', 'sine', 'near', 'reach')


# --------------------------------------------------------------------------- the model

class CollisionModel:
    """
    Collision checks of a hexapod and its scene; build it once, query it for batches of poses.

    ``platform`` defaults to the prism of the platform anchors (collision.platform.* defaults).
    Construction raises ModelError for impossible set-ups: a pair of cables sharing both
    anchors, two cable anchors closer than 2 cable_radius + clearance but not merged by
    anchor_exclusion, a platform anchor buried in the body deeper than the excluded length, or
    a base anchor touching an obstacle (every pose would collide).
    """

    def __init__(self, robot: HexapodRobot, cable_radius: float = _default('cable_radius'),
                 clearance: float = _default('clearance'),
                 anchor_exclusion: float = _default('anchor_exclusion'),
                 anchor_clearance: float = _default('anchor_clearance'),
                 platform: PlatformBody | None = None, obstacles: Sequence[Obstacle] = (),
                 cable_cable: bool = _default('cable_cable'),
                 cable_platform: bool = _default('cable_platform'),
                 cylinder_iterations: int = geo.CYLINDER_ITERATIONS) -> None:
        self.robot = robot
        self.cable_radius = float(_setting('collision.cable_radius', cable_radius))
        self.clearance = float(_setting('collision.clearance', clearance))
        self.anchor_exclusion = float(_setting('collision.anchor_exclusion', anchor_exclusion))
        self.anchor_clearance = float(_setting('collision.anchor_clearance', anchor_clearance))
        c, ca = self.clearance, self.anchor_clearance
        self.thresholds = _frozen([c, ca, ca, c, c])
        self.check_cable_cable = _setting('collision.cable_cable', cable_cable)
        self.check_cable_platform = _setting('collision.cable_platform', cable_platform)
        self.iterations = int(cylinder_iterations)
        self.platform = make_platform(robot) if platform is None else platform
        self.obstacles = tuple(obstacles)
        names = [o.name for o in self.obstacles]
        if len(set(names)) != len(names):
            raise ModelError(f'collision.obstacles: duplicate names in {names}')
        self.obstacle_names = tuple(names)
        self.base = robot.base_anchors
        self.anchors = robot.platform_anchors
        shortest = float(np.min(robot.length_min))
        if not 2.0 * self.anchor_exclusion < shortest:
            raise ModelError('collision.anchor_exclusion must be < half the shortest cable '
                             f'(limits.length_min {shortest:g} m), got {self.anchor_exclusion:g}')
        self._pairs()
        self._check_anchors()
        self._motion_constants()
        body = self.check_cable_platform and self.platform.shape_type != 'none'
        beside = (body and self.platform.shape_type != 'cylinder'
                  and bool(np.all(self._anchor_in_body)))
        self._body_in_numpy = body and not beside
        self._self = kernels.SelfDistances(
            self.anchors, self.base, self.pair_i, self.pair_j, self.shared_base,
            self.shared_platform, self.anchor_exclusion, self.cable_radius,
            self.check_cable_cable,
            (self._anchors_in_body, self.platform.rotation, self.platform.prism) if beside
            else None)

    # ---- set-up

    def _pairs(self) -> None:
        i, j = np.triu_indices(N_CABLES, 1)
        gap_a = np.linalg.norm(self.base[i] - self.base[j], axis=1)
        gap_b = np.linalg.norm(self.anchors[i] - self.anchors[j], axis=1)
        ex = self.anchor_exclusion
        shared_a, shared_b = gap_a < ex, gap_b < ex
        limit = 2.0 * self.cable_radius + self.clearance
        for k in range(len(i)):
            cables = f'cables {i[k] + 1} and {j[k] + 1}'
            if shared_a[k] and shared_b[k]:
                raise ModelError(f'collision: {cables} share both anchors')
            for gap, shared, where in ((gap_a, shared_a, 'base'), (gap_b, shared_b, 'platform')):
                if not shared[k] and gap[k] <= limit:
                    raise ModelError(
                        f'collision.anchor_exclusion: {cables} leave {where} anchors '
                        f'{gap[k] * 1e3:.3g} mm apart, within 2 cable_radius + clearance = '
                        f'{limit * 1e3:.3g} mm; raise anchor_exclusion above '
                        f'{gap[k] * 1e3:.3g} mm to treat them as one anchor')
        self.pair_i, self.pair_j = i, j
        self.shared_base, self.shared_platform = shared_a, shared_b

    def _check_anchors(self) -> None:
        r, c, ex = self.cable_radius, self.clearance, self.anchor_exclusion
        body = self.platform
        self._anchor_in_body = np.zeros(N_CABLES, bool)
        self._anchors_in_body = (self.anchors - body.position) @ body.rotation
        if body.shape_type != 'none' and self.check_cable_platform:
            sd = body.point_distance(self._anchors_in_body)
            self._anchor_in_body = sd <= 1e-9
            for k in np.nonzero(sd <= r + self.anchor_clearance - ex)[0]:
                raise ModelError(
                    f'collision.platform: platform anchor {k + 1} lies {-sd[k] * 1e3:.3g} mm '
                    f'inside the body, so cable {k + 1} always meets it beyond anchor_exclusion '
                    f'({ex * 1e3:.3g} mm)')
        for ob in self.obstacles:
            if ob.shape_type == 'mesh':
                local = self._local(ob, self.base)
                sd = np.array([ob.mesh.capsule_distance(x, x, r) + r for x in local])
            else:
                sd = self._point_sd(ob, self._local(ob, self.base))
            limit = (r + c - ex) if ob.base_structure else (r + c)
            for k in np.nonzero(sd <= limit)[0]:
                hint = ('' if ob.base_structure
                        else '; set base_structure if it carries the winches')
                raise ModelError(
                    f'collision.{ob.name}: base anchor {k + 1} is {sd[k] * 1e3:.3g} mm from it, '
                    f'so cable {k + 1} collides at every pose{hint}')

    @staticmethod
    def _local(ob: Obstacle, x: np.ndarray) -> np.ndarray:
        """Base-frame points (..., 3) in the obstacle's frame."""
        return (x - ob.position) @ ob.rotation

    @staticmethod
    def _point_sd(ob: Obstacle, x: np.ndarray) -> np.ndarray:
        """Signed distance of local points to a primitive obstacle."""
        if ob.shape_type == 'box':
            return geo.point_prism(x, ob.shape[1])
        if ob.shape_type == 'sphere':
            return np.linalg.norm(x, axis=-1) - ob.radius
        if ob.shape_type == 'cylinder':
            return geo.point_cylinder(x, *ob.shape[1])
        return x @ ob.normal

    # ---- queries

    def query(self, positions: np.ndarray, rotations: np.ndarray,
              prune: bool = True) -> CollisionReport:
        """
        Return the collision report of poses p (B, 3), R (B, 3, 3) (a single pose may omit B).

        ``prune`` False computes every pair exactly (the same result; to check the pruning).
        """
        single = np.ndim(positions) == 1
        p = np.atleast_2d(np.asarray(positions, float))
        rot = np.asarray(rotations, float).reshape(-1, 3, 3)
        n = len(p)
        if n == 0:
            return CollisionReport(np.zeros((0, len(KINDS))), np.zeros((0, len(KINDS), 2), int),
                                   self.thresholds, self.obstacle_names)
        dist, pair = self._self(p, rot, len(KINDS))
        if self._body_in_numpy or self.obstacles:
            _, _, tip, vec, length = self._cables(p, rot)
            r = self.cable_radius
            rows = np.arange(n)
        if self._body_in_numpy:
            d = self._cable_platform(p, rot, vec, length)
            k = np.argmin(d, axis=1)
            dist[:, 2], pair[:, 2, 0] = d[rows, k] - r, k
        if self.obstacles:
            flat = self._cable_obstacle(tip, vec, length, prune).reshape(n, -1)
            k = np.argmin(flat, axis=1)
            dist[:, 3], pair[:, 3, 0], pair[:, 3, 1] = (flat[rows, k] - r, k % N_CABLES,
                                                        k // N_CABLES)
            if self.platform.shape_type != 'none':
                d, k = self._platform_obstacle(p, rot, prune)
                dist[:, 4], pair[:, 4, 1] = d, k
        if single:
            dist, pair = dist[0], pair[0]
        return CollisionReport(dist, pair, self.thresholds, self.obstacle_names)

    @property
    def has_meshes(self) -> bool:
        """Tell whether the scene has a mesh (coal, one capsule at a time: ~0.5 ms a pose)."""
        return any(ob.mesh is not None for ob in self.obstacles)

    def collision_free(self, positions: np.ndarray, rotations: np.ndarray) -> np.ndarray:
        """Tell, per pose, whether every checked distance exceeds its threshold."""
        return self.query(positions, rotations).collision_free

    def cable_margins(self, positions: np.ndarray, rotations: np.ndarray) -> np.ndarray:
        """
        Return the least margin of each cable (B, 6) [m]: its clearance, over every check.

        Every pair is computed (no pruning): for pictures and markers, not for the planner.
        +inf for a cable that nothing is checked against.
        """
        p, rot, tip, vec, length = self._cables(positions, rotations)
        out = np.full(length.shape, np.inf)
        r, c, ca = self.cable_radius, self.clearance, self.anchor_clearance
        if self.check_cable_cable and len(self.pair_i):
            shared = self.shared_base | self.shared_platform
            d = self._cable_cable(vec, length) - 2.0 * r - np.where(shared, ca, c)
            for cables in (self.pair_i, self.pair_j):
                np.minimum.at(out.T, cables, d.T)
        if self.check_cable_platform and self.platform.shape_type != 'none':
            out = np.minimum(out, self._cable_platform(p, rot, vec, length) - r - ca)
        if self.obstacles:
            d = self._cable_obstacle(tip, vec, length, prune=False) - r - c
            out = np.minimum(out, d.min(axis=1))
        return out

    def _cables(self, positions: np.ndarray, rotations: np.ndarray) -> tuple[np.ndarray, ...]:
        """Return p (B, 3), R (B, 3, 3), the tips p + R B_i, A_i -> tip and the lengths."""
        p = np.atleast_2d(np.asarray(positions, float))
        rot = np.asarray(rotations, float).reshape(-1, 3, 3)
        tip = p[:, None, :] + np.einsum('bij,kj->bki', rot, self.anchors)    # (B, 6, 3)
        vec = tip - self.base
        return p, rot, tip, vec, np.linalg.norm(vec, axis=-1)

    # ---- continuity

    def _motion_constants(self) -> None:
        """Precompute what :meth:`motion_bound` needs: anchor radii, coincident shared anchors."""
        self._anchor_radius = np.linalg.norm(self.anchors, axis=1)
        self._shared = self.shared_base | self.shared_platform
        self._base_gaps = self.base[self.pair_i] - self.base[self.pair_j]
        self._platform_gaps = self.anchors[self.pair_i] - self.anchors[self.pair_j]
        self._ray_sign = np.where(self.shared_base, 1.0, -1.0)[:, None] * self.anchor_exclusion
        self._shared_gap = np.where(
            self.shared_base, np.linalg.norm(self.base[self.pair_i] - self.base[self.pair_j],
                                             axis=1),
            np.linalg.norm(self.anchors[self.pair_i] - self.anchors[self.pair_j], axis=1))
        body = self.platform.vertices()
        self._body_radius = float(np.max(np.linalg.norm(body, axis=1))) if len(body) else 0.0
        self._all_in_body = bool(np.all(self._anchor_in_body))

    def pose_state(self, positions: np.ndarray, rotations: np.ndarray) -> PoseState:
        """Return what :meth:`motion_bound` needs to know of poses (B, 3), (B, 3, 3)."""
        p = np.asarray(positions, float)
        lead = p.shape[:-1]
        length, sine, near, reach = kernels.pose_state(
            p, rotations, self.anchors, self.base, self.pair_i, self.pair_j, self.shared_base,
            self._base_gaps, self._platform_gaps, self._ray_sign)
        length, sine, near = (a.reshape(lead + a.shape[1:]) for a in (length, sine, near))
        reach = reach.reshape(lead)
        return PoseState(length, sine, near, reach)

    def motion_bound(self, p0: np.ndarray, r0: np.ndarray, p1: np.ndarray, r1: np.ndarray,
                     path: tuple[np.ndarray, np.ndarray] | None = None,
                     states: tuple[PoseState, PoseState] | None = None) -> np.ndarray:
        """
        Bound the change of each kind's distance along a motion from pose 0 to pose 1 (B, 5).

        The motion is the shortest one (p linear, R along the geodesic), or any motion whose
        translation and rotation have the path lengths ``path`` = (dp, theta).  For every pose
        c of it, the drops of a distance from pose 0 to c and from pose 1 to c add up to at most
        the bound: distances d0 and d1 at the ends with d0 + d1 above it stay above zero all
        along.  A platform point x moves at most T = dp + theta |x|, a cable point no more than
        its tip, a cable direction u turns by at most T / L (L a lower bound of its length).
        Kinds: full cables move by their tips' T; the cables of a shared anchor by the bound of
        their rays; the checked point of a cable beside its platform anchor moves by
        l (|du| + theta) in the body frame (l = anchor_exclusion); the body by
        dp + theta rho_body (computed by :func:`.collision_kernels.motion_bound`).  ``states``:
        :meth:`pose_state` of both ends, when known.
        """
        if path is None:
            path = (np.linalg.norm(np.asarray(p1, float) - p0, axis=-1), so3_distance(r0, r1))
        if states is None:
            states = (self.pose_state(p0, r0), self.pose_state(p1, r1))
        dp, theta = path
        s0, s1 = states
        shape = np.shape(dp)
        flat = [np.ascontiguousarray(x if len(shape) == 1 else
                                     np.reshape(x, (-1,) + np.shape(x)[len(shape):]),
                                     dtype=np.float64)
                for x in (dp, theta, s0.length, s1.length, s0.sine, s1.sine, s0.near, s1.near,
                          s0.reach)]
        out = np.empty((len(flat[0]), len(KINDS)))
        kernels.motion_bound(*flat, self._anchor_radius, self.pair_i, self.pair_j, self._shared,
                             self.shared_base, self._shared_gap, self._anchor_in_body,
                             self._all_in_body, self.anchor_exclusion,
                             self._body_radius, out)
        return out.reshape(shape + (len(KINDS),))

    def _trimmed(self, vec: np.ndarray, length: np.ndarray, idx: np.ndarray, base: np.ndarray,
                 plat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Endpoints of cables idx (P,) with anchor_exclusion cut at the base / platform end."""
        v = vec[:, idx]
        frac = self.anchor_exclusion / length[:, idx]
        t0 = np.where(base, frac, 0.0)
        t1 = np.maximum(np.where(plat, 1.0 - frac, 1.0), t0)
        a = self.base[idx]
        return a + t0[..., None] * v, a + t1[..., None] * v

    def _cable_cable(self, vec: np.ndarray, length: np.ndarray) -> np.ndarray:
        """Axis distance of every pair (B, 15), trimmed at shared anchors."""
        return kernels.cable_cable(self.base, vec, length, self.pair_i, self.pair_j,
                                   self.shared_base, self.shared_platform, self.anchor_exclusion)

    def _to_body(self, p: np.ndarray, rot: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Base-frame points (B, ..., 3) in the body frame of each pose."""
        flat = x.reshape(len(p), -1, 3) - p[:, None, :]
        local = np.einsum('bji,bkj->bki', rot, flat)                        # R^T (x - p)
        return ((local - self.platform.position) @ self.platform.rotation).reshape(x.shape)

    def _cable_platform(self, p: np.ndarray, rot: np.ndarray, vec: np.ndarray,
                        length: np.ndarray) -> np.ndarray:
        """
        Return the signed distance (B, 6) to the body of each cable beyond its platform anchor.

        The part of the cable farther than anchor_exclusion from its platform anchor.  For an
        anchor on (or in) the convex body, s -> sd(b + s u) is convex and <= 0 at s = 0, so once
        positive it only grows: the checked part is closest at its end point
        s = anchor_exclusion (exact when clear; <= 0 when the cable enters the body).
        """
        on = self._anchor_in_body
        if np.all(on) and self.platform.shape_type != 'cylinder':
            # b + l w in the body frame, w the cable's direction away from b
            return kernels.beside_anchors(rot, vec, length, self._anchors_in_body,
                                          self.platform.rotation, self.anchor_exclusion,
                                          self.platform.prism)
        if np.all(on):
            away = np.einsum('bji,bkj->bki', rot, vec / length[..., None]) @ self.platform.rotation
            return self.platform.point_distance(self._anchors_in_body
                                                - self.anchor_exclusion * away)
        idx = np.arange(N_CABLES)
        p0, p1 = self._trimmed(vec, length, idx, np.zeros(N_CABLES, bool),
                               np.ones(N_CABLES, bool))
        out = np.empty(length.shape)
        if np.any(on):
            out[:, on] = self.platform.point_distance(self._to_body(p, rot, p1[:, on]))
        if not np.all(on):
            local = self._to_body(p, rot, np.stack([p0[:, ~on], p1[:, ~on]], axis=2))
            out[:, ~on] = geo.segment_shape(local[:, :, 0], local[:, :, 1], self.platform.shape,
                                            self.iterations)[0]
        return out

    def _segment_lower_bound(self, ob: Obstacle, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """
        Return a lower bound of the signed distance of local segments [a, b] to a box or cylinder.

        sd(x) >= |x_k| - h_k for each axis k (box), >= rho - R and |z| - h (cylinder).
        """
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        near = np.where(lo > 0.0, lo, np.where(hi < 0.0, -hi, 0.0))   # min_t |x_k(t)|
        if ob.shape_type == 'box':
            return np.max(near - 0.5 * ob.size, axis=-1)
        radius, half = ob.shape[1]
        zero = np.zeros(3)
        rho = geo.point_segment(zero, a * [1.0, 1.0, 0.0], b * [1.0, 1.0, 0.0])[0]
        return np.maximum(rho - radius, near[..., 2] - half)

    def _segment_obstacle(self, ob: Obstacle, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
        """Signed distance of base-frame segments (..., 3) to a primitive obstacle."""
        a, b = self._local(ob, p0), self._local(ob, p1)
        if ob.shape_type == 'sphere':
            return geo.segment_sphere(a, b, ob.radius)[0]
        if ob.shape_type == 'halfspace':
            return geo.segment_halfspace(a, b, ob.normal, 0.0)[0]
        return geo.segment_shape(a, b, ob.shape, self.iterations)[0]

    def _cable_obstacle(self, tip: np.ndarray, vec: np.ndarray, length: np.ndarray,
                        prune: bool) -> np.ndarray:
        """
        Return the axis distance of every (obstacle, cable) pair (B, O, 6).

        With ``prune``, pairs that cannot be the least of their pose are +inf.
        """
        n = len(tip)
        u = vec / length[..., None]
        start = np.broadcast_to(self.base, tip.shape)
        start_struct = self.base + self.anchor_exclusion * u
        k_ob = len(self.obstacles)
        lower = np.empty((n, k_ob, N_CABLES))
        upper = np.empty((n, k_ob, N_CABLES))
        exact = np.zeros(k_ob, bool)
        for o, ob in enumerate(self.obstacles):
            s0 = start_struct if ob.base_structure else start
            if ob.shape_type in ('sphere', 'halfspace') or (not prune and ob.shape_type != 'mesh'):
                lower[:, o] = upper[:, o] = self._segment_obstacle(ob, s0, tip)
                exact[o] = True
            elif ob.shape_type == 'mesh':
                a, b = self._local(ob, s0), self._local(ob, tip)
                box = geo.Prism.box(0.5 * (ob.mesh.upper - ob.mesh.lower) + 1e-9)
                centre = 0.5 * (ob.mesh.upper + ob.mesh.lower)
                lower[:, o] = geo.segment_prism(a - centre, b - centre, box)[0]
                upper[:, o] = np.inf
            else:
                a, b = self._local(ob, s0), self._local(ob, tip)
                lower[:, o] = self._segment_lower_bound(ob, a, b)
                t = geo.point_segment(np.zeros(3), a, b)[1]
                upper[:, o] = self._point_sd(ob, a + t[..., None] * (b - a))
        bound = upper.reshape(n, -1).min(axis=1)
        values = np.where(exact[None, :, None], lower, np.inf)
        for o, ob in enumerate(self.obstacles):
            if exact[o] or ob.shape_type == 'mesh':
                continue
            rows, cab = np.nonzero(lower[:, o] <= bound[:, None])
            if len(rows):
                s0 = start_struct if ob.base_structure else start
                values[rows, o, cab] = self._segment_obstacle(ob, s0[rows, cab], tip[rows, cab])
        best = values.reshape(n, -1).min(axis=1)
        for o, ob in enumerate(self.obstacles):
            if ob.shape_type != 'mesh':
                continue
            s0 = start_struct if ob.base_structure else start
            a, b = self._local(ob, s0), self._local(ob, tip)
            for row, cab in zip(*np.nonzero(lower[:, o] <= best[:, None] if prune
                                            else np.ones(lower[:, o].shape, bool))):
                if prune and lower[row, o, cab] > best[row]:
                    continue
                val = ob.mesh.capsule_distance(a[row, cab], b[row, cab], self.cable_radius)
                values[row, o, cab] = val + self.cable_radius
                best[row] = min(best[row], values[row, o, cab])
        return values

    def _body_vertices(self, p: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """Return the body polytope's vertices in the base frame (B, V, 3)."""
        body = self.platform
        v = body.position + body.prism.vertices @ body.rotation.T
        return p[:, None, :] + np.einsum('bij,vj->bvi', rot, v)

    def _platform_obstacle(self, p: np.ndarray, rot: np.ndarray,
                           prune: bool) -> tuple[np.ndarray, np.ndarray]:
        body = self.platform
        n = len(p)
        verts = self._body_vertices(p, rot)
        body_rot = rot @ body.rotation                                       # body frame -> base
        centre = p + np.einsum('bij,j->bi', rot, body.position + body.rotation @ body.center)
        k_ob = len(self.obstacles)
        lower = np.empty((n, k_ob))
        upper = np.empty((n, k_ob))
        exact = np.zeros(k_ob, bool)
        for o, ob in enumerate(self.obstacles):
            if ob.shape_type in ('sphere', 'halfspace'):
                lower[:, o] = upper[:, o] = self._body_obstacle(ob, p, rot, verts, body_rot)
                exact[o] = True
                continue
            if ob.shape_type == 'mesh':
                gap = np.linalg.norm(centre - ob.position, axis=-1)
                lower[:, o] = gap - body.bounding_radius - ob.bounding_radius
                upper[:, o] = np.inf
            else:  # |x - centre| <= bounding radius for every point x of the body
                upper[:, o] = self._point_sd(ob, self._local(ob, centre))
                lower[:, o] = upper[:, o] - body.bounding_radius
            if not prune and ob.shape_type != 'mesh':
                lower[:, o] = upper[:, o] = self._body_obstacle(ob, p, rot, verts, body_rot)
                exact[o] = True
        bound = upper.min(axis=1)
        values = np.where(exact[None, :], lower, np.inf)
        order = sorted(range(k_ob), key=lambda o: self.obstacles[o].shape_type == 'mesh')
        for o in order:  # primitives first: their exact values prune the meshes
            ob = self.obstacles[o]
            if exact[o]:
                continue
            rows = np.nonzero(lower[:, o] <= np.minimum(bound, values.min(axis=1)))[0]
            if len(rows):
                values[rows, o] = self._body_obstacle(ob, p[rows], rot[rows], verts[rows],
                                                      body_rot[rows])
        k = np.argmin(values, axis=1)
        return values[np.arange(n), k], k

    def _body_obstacle(self, ob: Obstacle, p: np.ndarray, rot: np.ndarray, verts: np.ndarray,
                       body_rot: np.ndarray) -> np.ndarray:
        """Signed distance of the body at poses (m,) to one obstacle."""
        body = self.platform
        cyl = body.shape_type == 'cylinder'
        origin = p + np.einsum('bij,j->bi', rot, body.position)            # body origin, base
        if ob.shape_type == 'halfspace':
            n_w = ob.rotation @ ob.normal
            off = float(n_w @ ob.position)
            if cyl:
                return geo.cylinder_halfspace(origin, body_rot[..., 2], body.radius,
                                              body.half_length, n_w, off)
            return geo.polytope_halfspace(verts, n_w, off)
        if ob.shape_type == 'sphere':
            x = np.einsum('bji,bj->bi', body_rot, ob.position - origin)
            return body.point_distance(x) - ob.radius
        if ob.shape_type == 'mesh':
            return self._body_mesh(ob, origin, body_rot)
        if cyl and ob.shape_type == 'box':  # the box is the polytope, the body the smooth shape
            bv = ob.position + ob.shape[1].vertices @ ob.rotation.T
            bv = np.einsum('bji,bvj->bvi', body_rot, bv[None] - origin[:, None, :])
            return geo.polytope_convex(bv, ob.shape[1], body.shape, self.iterations)
        return geo.polytope_convex(self._local(ob, verts), body.prism, ob.shape, self.iterations)

    def _body_mesh(self, ob: Obstacle, origin: np.ndarray, body_rot: np.ndarray) -> np.ndarray:
        body = self.platform
        if getattr(self, '_coal_body', None) is None:
            from . import collision_mesh

            self._coal_body = (collision_mesh.cylinder_body(body.radius, 2 * body.half_length)
                               if body.shape_type == 'cylinder'
                               else collision_mesh.convex_body(body.prism.vertices))
        pos = self._local(ob, origin)
        rot = np.einsum('ji,bjk->bik', ob.rotation, body_rot)               # R_o^T R_body
        return np.array([ob.mesh.body_distance(self._coal_body, rot[b], pos[b])
                         for b in range(len(pos))])
