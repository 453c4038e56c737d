"""
Every parameter of the planner, written once.

Each row has the dotted ROS 2 parameter name, its type, default, range (or choices, or array
sizes), unit and a one-line description.  Everything else is derived from these rows: the
dataclass validation of the model and the planner, the ROS parameter descriptors (with their
FloatingPointRange / IntegerRange), the command-line overrides and the README table
(``cable-hexapod-planner settings --markdown`` prints it).  Pure Python: every layer reads it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields, replace
import math
from typing import Any, ClassVar

#: what kinds of value a row holds
KINDS = ('bool', 'int', 'float', 'str', 'name', 'floats', 'names')


class SettingError(ValueError):
    """A parameter value that its row refuses; the message names the parameter and the rule."""


@dataclass(frozen=True)
class Setting:
    """
    One parameter.

    kind       bool | int | float | str | name (non-empty, no spaces) | floats (a number or a
               flat list of numbers) | names (a list of distinct non-empty names)
    default    None where the value comes from the robot's parameter file
    low, high  bounds of a number (of every element, for floats); *_open excludes the bound
    sizes      allowed numbers of elements (floats, names); () = any
    choices    allowed values of a str
    read_only  fixed once the node runs
    """

    name: str
    kind: str
    default: Any
    description: str
    unit: str = ''
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    sizes: tuple[int, ...] = ()
    choices: tuple[str, ...] = ()
    read_only: bool = False

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f'{self.name}: unknown kind {self.kind!r}')

    @property
    def short_name(self) -> str:
        """Return the name without its section, e.g. chart_radius for planner.chart_radius."""
        return self.name.split('.', 1)[-1]

    def _bounds(self) -> str:
        """'in (0, 1]', '> 0', '>= 0' or '' for the numeric bounds."""
        lo, hi = self.low, self.high
        if lo is not None and hi is not None:
            return (f"in {'(' if self.low_open else '['}{lo:g}, {hi:g}"
                    f"{')' if self.high_open else ']'}")
        if lo is not None:
            return f"{'>' if self.low_open else '>='} {lo:g}"
        if hi is not None:
            return f"{'<' if self.high_open else '<='} {hi:g}"
        return ''

    def rule(self) -> str:
        """Return the constraint in words (the ROS descriptor's additional_constraints)."""
        if self.choices:
            return ' | '.join(c if c else "''" for c in self.choices)
        if self.kind == 'bool':
            return 'true | false'
        if self.kind == 'name':
            return 'non-empty, no spaces'
        if self.kind == 'names':
            count = ' or '.join(map(str, self.sizes))
            return f'{count} distinct non-empty names'.strip()
        if self.kind == 'floats':
            count = ' or '.join(map(str, self.sizes)) if self.sizes else 'finite'
            noun = 'number' if self.sizes == (1,) else 'numbers'
            bounds = self._bounds()
            if not self.sizes:
                return f'finite numbers {bounds}'.strip()
            return f'{count} {noun} {bounds}'.strip() if bounds else f'{count} finite {noun}'
        bounds = self._bounds()
        return bounds if bounds else ('any text' if self.kind == 'str' else 'finite')

    def _in_bounds(self, value: float) -> bool:
        lo, hi = self.low, self.high
        if not math.isfinite(value):
            return False
        if lo is not None and (value <= lo if self.low_open else value < lo):
            return False
        return not (hi is not None and (value >= hi if self.high_open else value > hi))

    def check(self, value: Any, name: str = '') -> None:
        """
        Raise SettingError (one line: name, rule, the value) unless ``value`` fits the row.

        ``name`` is the parameter's own name where one row stands for many (queries.*).
        """
        reason = self.problem(value, name)
        if reason:
            raise SettingError(reason)

    def problem(self, value: Any, name: str = '') -> str:
        """Why ``value`` does not fit the row ('' when it does)."""
        n = name or self.name
        if self.kind == 'bool':
            return '' if isinstance(value, bool) else f'{n} must be true or false, got {value!r}'
        if self.kind in ('int', 'float'):
            numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
            if self.kind == 'int' and not (numeric and float(value).is_integer()):
                return f'{n} must be an integer {self.rule()}, got {value!r}'
            if not numeric or not self._in_bounds(float(value)):
                return f'{n} must be {self.rule()}, got {value!r}'
            return ''
        if self.kind in ('str', 'name'):
            if not isinstance(value, str):
                return f'{n} must be text, got {value!r}'
            if self.choices and value not in self.choices:
                return f"{n} must be one of {', '.join(map(repr, self.choices))}, got {value!r}"
            if self.kind == 'name' and (not value or any(c.isspace() for c in value)):
                return f'{n} must be a non-empty name without spaces, got {value!r}'
            return ''
        if self.kind == 'names':
            names = list(value) if isinstance(value, (list, tuple)) else None
            if names is None or (self.sizes and len(names) not in self.sizes) \
                    or not all(isinstance(x, str) and x for x in names):
                got = len(names) if names is not None else repr(value)
                return f'{n} must be {self.rule()}, got {got}'
            if len(set(names)) != len(names):
                return f'{n} must be distinct, got {names}'
            return ''
        return self._floats_problem(value, n)

    def _floats_problem(self, value: Any, n: str) -> str:
        items = value if isinstance(value, (list, tuple)) else [value]
        if any(isinstance(x, (bool, str)) or not isinstance(x, (int, float)) for x in items) \
                or not items and self.sizes:
            return f'{n} must be numeric, got {value!r}'
        if self.sizes and len(items) not in self.sizes:
            counts = ' or '.join(map(str, self.sizes))
            return f'{n} must have {counts} numbers, got {len(items)}'
        if not all(math.isfinite(float(x)) for x in items):
            return f'{n} must be finite'
        if not all(self._in_bounds(float(x)) for x in items):
            return f'{n} must be {self._bounds()}'
        return ''


def _rows(*rows: Setting) -> dict[str, Setting]:
    return {row.name: row for row in rows}


_M, _N, _S = 'm', 'N', 's'
GEOMETRY = _rows(
    Setting('robot.name', 'str', 'hexapod', 'name of the robot (diagnostics hardware_id)'),
    Setting('robot.base_anchors', 'floats', None,
            'base anchors A_i in the base frame, x y z per cable', _M, sizes=(18,)),
    Setting('robot.platform_anchors', 'floats', None,
            'platform anchors B_i in the platform frame, x y z per cable', _M, sizes=(18,)),
    Setting('limits.length_min', 'floats', None, 'smallest cable length d_min (Eq. 3)', _M,
            low=0.0, low_open=True, sizes=(1, 6)),
    Setting('limits.length_max', 'floats', None, 'largest cable length d_max (Eq. 3)', _M,
            low=0.0, low_open=True, sizes=(1, 6)),
    Setting('limits.tension_min', 'floats', None,
            'smallest cable tension f_min (Eq. 8; tensions stay strictly above it)', _N,
            low=0.0, sizes=(1, 6)),
    Setting('limits.tension_max', 'floats', None, 'largest cable tension f_max (Eq. 9)', _N,
            low=0.0, low_open=True, sizes=(1, 6)),
    Setting('wrench.center', 'floats', None,
            'centre w0 of the wrench ellipsoid K (force, moment) in the load frame', 'N, N m',
            sizes=(6,)),
    Setting('wrench.matrix', 'floats', None,
            'matrix E of K, row-major, symmetric positive definite (or matrix_diagonal)',
            '1/N^2, 1/(N m)^2', sizes=(36,)),
    Setting('wrench.matrix_diagonal', 'floats', None, 'diagonal of E (or matrix)',
            '1/N^2, 1/(N m)^2', low=0.0, low_open=True, sizes=(6,)),
    Setting('wrench.load_point', 'floats', None, 'load point p_m in the platform frame', _M,
            sizes=(3,)),
    Setting('constraint.type', 'str', None, 'pose constraint (Eqs. 14-16)',
            choices=('slice', 'sphere', 'sphere_free_torsion', 'free')),
    Setting('constraint.position', 'floats', None, 'slice: fixed platform position', _M,
            sizes=(3,)),
    Setting('constraint.torsion', 'floats', None, 'slice: fixed torsion sigma', 'rad',
            sizes=(1,)),
    Setting('constraint.sphere_center', 'floats', None, 'sphere: centre r_c (Eq. 16)', _M,
            sizes=(3,)),
    Setting('constraint.sphere_radius', 'floats', None, 'sphere: radius r_s (Eq. 16)', _M,
            low=0.0, low_open=True, sizes=(1,)),
)
#: queries.<name>: one row stands for every named query
QUERY = Setting('queries.*', 'floats', None,
                'named query pose: the constraint parameters (as many as it has)', 'rad, m')

COLLISION = _rows(
    Setting('collision.cable_radius', 'float', 0.0005,
            'radius of every cable (a capsule about the segment A_i -> p + R B_i)', _M,
            low=0.0, high=0.1, low_open=True),
    Setting('collision.clearance', 'float', 0.002,
            'least surface distance between bodies not attached to each other', _M,
            low=0.0, high=1.0),
    Setting('collision.anchor_exclusion', 'float', 0.01,
            'cable length beside an anchor not checked against what shares that anchor '
            '(anchors closer than this are one)', _M, low=0.0, high=1.0, low_open=True),
    Setting('collision.anchor_clearance', 'float', 0.0,
            'least surface distance, beyond anchor_exclusion, of bodies attached at one anchor',
            _M, low=0.0, high=0.1),
    Setting('collision.cable_cable', 'bool', True, 'check every pair of cables'),
    Setting('collision.cable_platform', 'bool', True,
            'check the cables against the platform body'),
    Setting('collision.platform.type', 'str', 'prism',
            'platform body in the platform frame: the hull of the platform anchors extruded '
            'along +z (prism), a box, a cylinder or none', choices=('prism', 'box', 'cylinder',
                                                                    'none')),
    Setting('collision.platform.thickness', 'float', 0.005, 'prism: its thickness', _M,
            low=0.0, high=1.0, low_open=True),
    Setting('collision.platform.offset', 'float', 0.0,
            'prism: its face nearest the base, along z from the plane of the anchors', _M,
            low=-1.0, high=1.0),
    Setting('collision.platform.pose', 'floats', (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
            'box, cylinder: pose in the platform frame, x y z qx qy qz qw', 'm, -', sizes=(7,)),
    Setting('collision.platform.size', 'floats', None, 'box: full edge lengths', _M,
            low=0.0, low_open=True, sizes=(3,)),
    Setting('collision.platform.radius', 'float', None, 'cylinder: radius', _M,
            low=0.0, high=10.0, low_open=True),
    Setting('collision.platform.length', 'float', None,
            'cylinder: full length along its local z (centred on its pose)', _M,
            low=0.0, high=10.0, low_open=True),
    Setting('collision.obstacles', 'names', None,
            'obstacles in the base frame, each described by collision.<name>.* (none if unset)'),
)
#: collision.<name>.<field>: one row per field stands for every obstacle of collision.obstacles
OBSTACLE = _rows(
    Setting('collision.*.type', 'str', None,
            'obstacle shape (shape_msgs/SolidPrimitive conventions; mesh: a triangle surface)',
            choices=('box', 'sphere', 'cylinder', 'halfspace', 'mesh')),
    Setting('collision.*.pose', 'floats', None,
            'obstacle pose in the base frame, x y z qx qy qz qw (half-space: a point of its '
            'plane)', 'm, -', sizes=(7,)),
    Setting('collision.*.size', 'floats', None, 'box: full edge lengths', _M,
            low=0.0, low_open=True, sizes=(3,)),
    Setting('collision.*.radius', 'float', None, 'sphere, cylinder: radius', _M,
            low=0.0, high=100.0, low_open=True),
    Setting('collision.*.length', 'float', None,
            'cylinder: full length along its local z (centred on its pose)', _M,
            low=0.0, high=100.0, low_open=True),
    Setting('collision.*.normal', 'floats', None,
            'half-space: normal pointing into free space, in the frame of its pose', '-',
            sizes=(3,)),
    Setting('collision.*.file', 'str', None,
            "mesh: STL or OBJ file (a relative path: from the parameter file's folder)"),
    Setting('collision.*.scale', 'floats', None,
            "mesh: scale of the file's coordinates, one or x y z (1 when unset)", '-',
            low=0.0, low_open=True, sizes=(1, 3)),
    Setting('collision.*.base_structure', 'bool', False,
            'the frame carrying the winches: cables are checked beyond anchor_exclusion from '
            'their base anchor'),
)

PLANNER = _rows(
    Setting('planner.strategy', 'str', 'astar', 'search strategy (Sec. IV)',
            choices=('astar', 'gbf', 'bfs')),
    Setting('planner.cost', 'str', '', "path cost ('' = the paper's choice for the constraint)",
            choices=('', 'so3', 'great_circle', 'euclidean', 'squared_euclidean')),
    Setting('planner.chart_radius', 'float', 0.25,
            'chart radius r of the atlas, in its unitless metric', '-', low=1e-6, high=10.0),
    Setting('planner.epsilon', 'float', 0.25,
            'largest distance of a new chart centre from its parent tangent plane', '-',
            low=1e-6, high=10.0),
    Setting('planner.max_tangent_angle', 'float', 0.5,
            'largest angle between neighbouring tangent spaces', 'rad',
            low=0.0, high=math.pi / 2, low_open=True, high_open=True),
    Setting('planner.newton_tolerance', 'float', 1e-6,
            'residual at which a Newton projection has converged', '-',
            low=0.0, high=1e-3, low_open=True),
    Setting('planner.newton_max_iterations', 'int', 20,
            'iterations before a Newton projection is given up', '', low=1, high=1000),
    Setting('planner.max_charts', 'int', 20000, 'chart budget of one request', '',
            low=1, high=10_000_000),
    Setting('planner.timeout', 'float', 60.0, 'wall-clock budget of one request', _S,
            low=1e-3, high=86400.0),
    Setting('planner.max_atlas_memory', 'float', 2048.0,
            'memory budget of the atlas (its chart polytopes): a search stops beyond it, and a '
            'kept atlas beyond it is dropped before the next request', 'MiB',
            low=0.01, high=1e7),
    Setting('planner.slack_weight', 'float', 0.2,
            'metric weight of the log-slack variables (README, "The metric")', '-',
            low=1e-3, high=10.0),
    Setting('planner.margin_floor', 'float', 1e-3,
            'smallest margin searched, as a fraction of each limit interval', '-',
            low=1e-9, high=0.5),
    Setting('planner.max_rotation_step', 'float', 0.01,
            'largest rotation between consecutive path samples', 'rad', low=1e-5, high=0.5),
    Setting('planner.max_translation_step', 'float', 0.001,
            'largest translation between consecutive path samples', _M, low=1e-6, high=0.1),
    Setting('planner.smoothing', 'bool', True, 'shortcut smoothing of found paths'),
    Setting('planner.atlas_file', 'str', '',
            'atlas (.npz, as plan --save-atlas or cover write it) the planner starts from '
            "whenever it starts an atlas ('' = an empty one); refused unless stamped with this "
            'robot, limits, wrench, constraint and atlas settings'),
)

DYNAMICS = _rows(
    Setting('dynamics.mass', 'floats', None, 'mass m of the moving platform with its load',
            'kg', low=0.0, low_open=True, sizes=(1,)),
    Setting('dynamics.center_of_mass', 'floats', None,
            'centre of mass c in the platform frame', _M, sizes=(3,)),
    Setting('dynamics.inertia', 'floats', None,
            'inertia I_c about the centre of mass, platform axes, row-major 3 x 3 (symmetric, '
            "positive definite, a rigid body's)", 'kg m^2', sizes=(9,)),
)

TRAJECTORY = _rows(
    Setting('trajectory.time_scaling', 'str', 'time_optimal',
            'timing of a found path: time-optimal with the inertial wrench (TOPP-RA) or '
            'quasi-static (winch limits only, the inertia ignored)',
            choices=('time_optimal', 'quasi_static')),
    Setting('trajectory.max_speed', 'floats', 0.1,
            'largest cable speed, one for every winch or one per winch', 'm/s',
            low=0.0, high=100.0, low_open=True, sizes=(1, 6)),
    Setting('trajectory.max_acceleration', 'floats', 0.5,
            'largest cable acceleration, one for every winch or one per winch', 'm/s^2',
            low=0.0, high=1000.0, low_open=True, sizes=(1, 6)),
    Setting('trajectory.start_time', 'float', 0.1,
            'time_from_start of the first point (the start pose, held)', _S,
            low=0.0, high=60.0, low_open=True),
    Setting('trajectory.smoothing_window', 'float', 0.04,
            'support of the kernel smoothing the optimal s(t) into a continuous acceleration',
            _S, low=0.0, high=1.0, low_open=True),
    Setting('trajectory.knot_interval', 'float', 0.01,
            'largest time between published points of a time-optimal trajectory (at most '
            'smoothing_window / 4)', _S, low=0.0, high=0.25, low_open=True),
    Setting('trajectory.safety', 'float', 0.02,
            'share of every limit the time-optimal timing keeps in reserve (of a tension: of '
            'its static margin)', '-', low=0.0, high=0.5, low_open=True, high_open=True),
    Setting('trajectory.max_duration', 'float', 600.0,
            'longest time-optimal motion accepted (longer: the platform is too heavy for the '
            'limits)', _S, low=0.0, high=86400.0, low_open=True),
    Setting('trajectory.corridor_translation', 'float', 5e-4,
            'largest distance of the timed (spline) path from the verified path', _M,
            low=0.0, high=0.01, low_open=True),
    Setting('trajectory.corridor_rotation', 'float', 5e-3,
            'largest rotation of the timed (spline) path from the verified path', 'rad',
            low=0.0, high=0.1, low_open=True),
    Setting('trajectory.joint_names', 'names', tuple(f'winch_{i + 1}' for i in range(6)),
            'the six winch joint names, in cable order', sizes=(6,), read_only=True),
    Setting('trajectory.publish', 'bool', True,
            'publish the trajectory after a successful plan'),
    Setting('trajectory.stream_rate', 'float', 0.0,
            'rate of winch_controller/commands (0 = off)', 'Hz', low=0.0, high=1000.0),
)

NODE = _rows(
    Setting('frame_id', 'name', 'base', 'frame of the poses (requests must use it)'),
    Setting('rerun.mode', 'str', 'off', 'rerun output: none, an .rrd file or a viewer',
            choices=('off', 'save', 'connect'), read_only=True),
    Setting('rerun.path', 'str', 'cable_hexapod_planner.rrd', 'the .rrd file (mode save)',
            read_only=True),
    Setting('rerun.url', 'str', 'rerun+http://127.0.0.1:9876/proxy',
            'viewer gRPC URL (mode connect)', read_only=True),
)

#: rows standing for a family of names: the '*' is any name (a query, an obstacle)
FAMILIES: dict[str, Setting] = {QUERY.name: QUERY, **OBSTACLE}
#: every row, by name (a family's row under its pattern, e.g. queries.*)
SETTINGS: dict[str, Setting] = {**GEOMETRY, QUERY.name: QUERY, **COLLISION, **OBSTACLE,
                                **PLANNER, **DYNAMICS, **TRAJECTORY, **NODE}


def family_member(pattern: str, name: str) -> str:
    """
    Return the name standing for the '*' of a family pattern in ``name`` ('' if none).

    The member is one segment (no dots) and is not the group of fixed rows:
    collision.platform.size is a row of its own, not the obstacle 'platform'.
    """
    head, star, tail = pattern.partition('*')
    if not star or not (name.startswith(head) and name.endswith(tail)):
        return ''
    member = name[len(head):len(name) - len(tail)]
    if not member or '.' in member or any(n.startswith(f'{head}{member}.') for n in SETTINGS
                                          if n not in FAMILIES):
        return ''
    return member


def row(name: str) -> Setting:
    """
    Return the row of a parameter name; KeyError if none.

    A member of a family has its family's row: queries.q1 the row queries.*,
    collision.table.size the row collision.*.size.
    """
    if name in SETTINGS:
        return SETTINGS[name]
    for pattern, family in FAMILIES.items():
        if family_member(pattern, name):
            return family
    raise KeyError(name)


def section(rows: dict[str, Setting], prefix: str) -> dict[str, Setting]:
    """Rows whose name starts with ``prefix`` + '.', keyed by their short name."""
    return {r.short_name: r for r in rows.values() if r.name.startswith(prefix + '.')}


def check(name: str, value: Any) -> None:
    """Raise SettingError naming the parameter unless ``value`` fits its row."""
    row(name).check(value, name)


class RowFields:
    """
    Base of a frozen dataclass whose every field is the row ``<SECTION>.<field>``.

    Each field is checked by its row when the dataclass is made (a SettingError naming the
    parameter); the defaults are written as the rows' defaults.
    """

    SECTION: ClassVar[str] = ''

    def __post_init__(self) -> None:
        for f in fields(self):
            check(f'{self.SECTION}.{f.name}', getattr(self, f.name))

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Return the field names, each the parameter SECTION.name."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> Any:
        """Make one from a dict of some fields (the rest default); unknown names refused."""
        unknown = sorted(set(values) - set(cls.names()))
        if unknown:
            raise ValueError(f"unknown {cls.SECTION} setting(s): {', '.join(unknown)}")
        return replace(cls(), **dict(values))

    @classmethod
    def from_parameters(cls, params: Mapping[str, Any]) -> Any:
        """Make one from flat parameters, taking those named SECTION.<field> (others ignored)."""
        return cls.from_mapping({n: params[f'{cls.SECTION}.{n}'] for n in cls.names()
                                 if f'{cls.SECTION}.{n}' in params})


def markdown_table(rows: Iterable[Setting]) -> str:
    """Return a README table of some rows: name, type, default, range, unit, description."""
    lines = ['| name | type | default | range | unit | what |',
             '| --- | --- | --- | --- | --- | --- |']
    for r in rows:
        default = '(config)' if r.default is None else default_text(r.default)
        flags = ' (read-only)' if r.read_only else ''
        cells = [f'`{r.name}`', r.kind, default, r.rule(), r.unit, r.description + flags]
        lines.append('| ' + ' | '.join(c.replace('|', '\\|') for c in cells) + ' |')
    return '\n'.join(lines)


def default_text(value: Any) -> str:
    """Return a default as a parameter file would write it."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (list, tuple)):
        return ' '.join(map(str, value))
    if value == '':
        return "''"
    return f'{value:g}' if isinstance(value, float) else str(value)
