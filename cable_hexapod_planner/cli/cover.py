"""``cover``: chart the whole connected component of a start pose and write the atlas."""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

from .plan import add_planner_arguments, configured
from .pose_tokens import HELP as POSE_HELP
from ..model.pose_parameters import ConstraintParams
from ..planning.status import exit_code, PlanStatus

#: options that set one setting each (as plan's)
SETTING_OPTIONS = {'--max-charts': 'planner.max_charts', '--timeout': 'planner.timeout',
                   '--atlas-file': 'planner.atlas_file'}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        'cover', help="chart the start's whole connected component into an atlas file",
        description='Chart the whole connected component of a start pose (breadth-first, '
                    'as a proof of no path does) and write the atlas, stamped with what it was '
                    'built for: plan --atlas-file and the node parameter planner.atlas_file '
                    'then answer queries in that component from it (exit 0 covered and '
                    'written, 1 budget, timeout: nothing written, 2 bad input).  For 2-D and '
                    '3-D constraints; a 6-D component is too large to chart.')
    parser.add_argument('--start', nargs='+', required=True, metavar='TOKEN', help=POSE_HELP)
    parser.add_argument('--out', type=Path, required=True, metavar='FILE',
                        help='the atlas file to write (.npz)')
    add_planner_arguments(parser, SETTING_OPTIONS)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    _, _, planner, (start,) = configured(args, SETTING_OPTIONS, [args.start])
    result = planner.cover(ConstraintParams(start))
    s = result.stats
    print(f'status: {result.status.value} — {result.message}')
    print(f"charts created {s.get('charts_created', 0)}, expanded {s.get('charts_expanded', 0)}, "
          f"{s.get('wall_time', 0.0):.3f} s")
    if result.status is not PlanStatus.COVERED:
        print(f'no atlas written to {args.out}', file=sys.stderr)
        return int(exit_code(result.status))
    planner.save_atlas(args.out)
    print(f'atlas of {len(planner.atlas)} charts written to {args.out}')
    return int(exit_code(result.status))
