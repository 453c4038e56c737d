"""
``map``: a C-space map of a 2-parameter constraint and the tension envelope of timed paths.

The map is drawn as in Figs. 7 and 8; the envelope against time, at rest and in motion.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import time

import numpy as np

from .pose_tokens import parse_waypoint
from ..files.params_file import DEFAULT_CONFIG, load_config, shipped_config_path
from ..files.path_document import load_path
from ..model.cspace import compute_map, require_2d
from ..model.pose_parameters import waypoint_params
from ..planning.status import ExitCode

FORMATS = ('png', 'pdf', 'svg')
MAX_RESOLUTION = 8000
MAX_PIXELS = 10000


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        'map', help='C-space map of a 2-parameter constraint, with paths and tension envelopes',
        description='Draw the wrench-feasible C-space of a 2-parameter constraint (phi x theta on '
                    'a slice, alpha1 x alpha2 on the sphere) as in Figs. 7 and 8: feasible green, '
                    'some tension out of range blue, some cable length out of range orange, '
                    "wrench-feasible but in collision (the config's collision model: two cables, "
                    'a cable and the platform, an obstacle) purples and grey, det J = 0 red.  '
                    'With --path, also the tension envelope against time along the timed '
                    'trajectories of the path(s), quasi-static (f0 -/+ v) and dynamic (f -/+ v in '
                    'motion) side by side.  Exit 0 on success, 2 on bad input.')
    parser.add_argument('--config', help=f'planner YAML (default: the shipped {DEFAULT_CONFIG})')
    parser.add_argument('--resolution', type=int, default=600, metavar='N',
                        help='grid columns (default 600); rows N/2 unless --rows')
    parser.add_argument('--rows', type=int, metavar='M', help='grid rows (default N/2)')
    parser.add_argument('--path', action='append', default=[], metavar='PATH_JSON',
                        help='path.json of `plan` to draw (repeatable, e.g. the legs q1->q2 and '
                             'q2->q3)')
    parser.add_argument('--query', nargs=2, metavar=('START', 'GOAL'),
                        help="names of the config's queries to mark as start and goal when no "
                             '--path is given (default: its first two queries)')
    parser.add_argument('--straight', action='store_true',
                        help='draw the straight interpolation start -> goal in parameter space')
    parser.add_argument('--atlas', action='store_true',
                        help='draw the explored atlas (chart centres and edges) of the --path '
                             'files')
    parser.add_argument('--out', required=True, metavar='MAP_PNG',
                        help='map file (.png, .pdf or .svg)')
    parser.add_argument('--envelope', metavar='ENVELOPE_PNG',
                        help='tension envelope file (default with --path: '
                             '<out stem>_envelope<suffix>, when every path has a timed '
                             'trajectory)')
    parser.add_argument('--size', nargs=2, type=int, default=[1200, 760],
                        metavar=('WIDTH', 'HEIGHT'),
                        help='pixel size of each figure at 100 dpi (default 1200 760)')
    parser.set_defaults(run=run)


def _output(name: str, option: str) -> Path:
    out = Path(name)
    if out.suffix.lstrip('.').lower() not in FORMATS:
        raise ValueError(f'{option} {name}: the file name must end in '
                         + ', '.join('.' + f for f in FORMATS))
    if not out.parent.is_dir():
        raise ValueError(f'{option} {name}: missing folder {out.parent}')
    return out


def _check_args(args: argparse.Namespace) -> tuple[int, int, tuple[int, int], Path, Path | None]:
    columns = args.resolution
    rows = columns // 2 if args.rows is None else args.rows
    if not (2 <= columns <= MAX_RESOLUTION and 2 <= rows <= MAX_RESOLUTION):
        raise ValueError(f'the grid must be 2 to {MAX_RESOLUTION} cells a side, '
                         f'got {columns} x {rows}')
    width, height = args.size
    if not (200 <= width <= MAX_PIXELS and 150 <= height <= MAX_PIXELS):
        raise ValueError(f'--size must be 200..{MAX_PIXELS} x 150..{MAX_PIXELS} pixels, '
                         f'got {width} x {height}')
    if args.atlas and not args.path:
        raise ValueError('--atlas draws the atlas of --path files: give at least one --path')
    if args.envelope and not args.path:
        raise ValueError('--envelope needs --path files')
    out = _output(args.out, '--out')
    envelope = None
    if args.path:
        envelope = _output(args.envelope, '--envelope') if args.envelope else \
            out.with_name(f'{out.stem}_envelope{out.suffix}')
    return columns, rows, (width, height), out, envelope


def run(args: argparse.Namespace) -> int:
    from ..viz import map_figure

    map_figure.require_matplotlib()

    columns, rows, size, out, envelope = _check_args(args)
    config_path = Path(args.config) if args.config else shipped_config_path(DEFAULT_CONFIG)
    cfg = load_config(config_path)
    require_2d(cfg.constraint)
    paths = [load_path(p, cfg.constraint) for p in args.path]
    if args.atlas:
        missing = [str(doc.source) for doc in paths if doc.atlas is None]
        if missing:
            raise ValueError(f"{missing[0]} has no 'atlas' (plan it with --atlas) "
                             'but --atlas was given')
    periodic = [bool(b) for b in cfg.constraint.param_periodic]
    if paths:
        legs = map_figure.chain_names(paths, cfg.queries, periodic)
        start, goal = paths[0].start, paths[-1].goal
    else:
        names = list(args.query) if args.query else list(cfg.queries)[:2]
        ends = [waypoint_params(cfg.constraint, parse_waypoint([name], cfg.queries))
                for name in names]
        legs = [tuple(names)] if len(names) == 2 else []
        start, goal = ends if len(names) == 2 else (None, None)
    query = map_figure.query_title(legs)
    title = map_figure.map_title(config_path.name, cfg.robot, cfg.constraint, query)

    t0 = time.perf_counter()
    cmap = compute_map(cfg.robot, cfg.constraint, columns, rows, collision=cfg.collision)
    t_grid = time.perf_counter() - t0
    map_figure.draw_map(cmap, out, title=title, robot=cfg.robot, constraint=cfg.constraint,
                        queries=cfg.queries, start=start, goal=goal, paths=paths, leg_names=legs,
                        straight=args.straight, atlas=args.atlas, size=size,
                        collision=cfg.collision)
    t_total = time.perf_counter() - t0
    counts = cmap.counts()
    total = sum(counts.values())
    shares = ', '.join(f'{name} {100.0 * n / total:.1f} %' for name, n in counts.items())
    print(f'{out}: {columns} x {rows} grid classified in {t_grid:.2f} s, '
          f'drawn in {t_total:.2f} s ({shares})')
    untimed = [str(d.source) for d in paths if d.trajectory is None]
    if envelope is not None and untimed and not args.envelope:
        print(f'no tension envelope: {untimed[0]} has no timed trajectory')
        envelope = None
    if envelope is not None:
        map_figure.draw_envelope(paths, envelope,
                                 title=f'{config_path.name}: tension envelope against time '
                                       f'along {query}',
                                 robot=cfg.robot, leg_names=legs, size=size)
        trajs = [d.trajectory for d in paths]
        ranges = [(min(float(np.min(getattr(t, lo))) for t in trajs),
                   max(float(np.max(getattr(t, hi))) for t in trajs))
                  for lo, hi in (('quasi_static_min', 'quasi_static_max'),
                                 ('tension_min', 'tension_max'))]
        duration = sum(float(t.times[-1] - t.times[0]) for t in trajs)
        print(f'{envelope}: tensions in [{ranges[0][0]:.4g}, {ranges[0][1]:.4g}] N at rest, '
              f'[{ranges[1][0]:.4g}, {ranges[1][1]:.4g}] N in motion, over {duration:.2f} s')
    return ExitCode.SUCCESS
