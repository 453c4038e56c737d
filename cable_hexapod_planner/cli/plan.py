"""``plan``: a wrench-feasible path between two poses, written as path.json."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ..files.params_file import DEFAULT_CONFIG, load_config, shipped_config_path

from ..model.parameters import PlannerConfig
from ..planning.planner import Planner, PlannerSettings, PlanResult, PlanStatus
from ..model.pose_parameters import CONSTRAINT_CHOICES, constraint_variant, convert_params
from .pose_tokens import parse_pose
from ..planning.search import Strategy

#: exit codes: 0 found, 1 no path within the budget, 2 bad input
EXIT_FOUND, EXIT_NO_PATH, EXIT_BAD_INPUT = 0, 1, 2
_BAD_INPUT = {PlanStatus.INVALID_REQUEST, PlanStatus.START_INFEASIBLE, PlanStatus.GOAL_INFEASIBLE,
              PlanStatus.START_OFF_CONSTRAINT, PlanStatus.GOAL_OFF_CONSTRAINT}
POSE_HELP = ("'pose X Y Z QX QY QZ QW' (m, quaternion x y z w), 'tt PHI THETA SIGMA' (rad), "
             "'params ...' (the constraint's parameters) or a query name of the config")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        'plan', help='plan a wrench-feasible path',
        description='Plan a wrench-feasible path (exit 0 found, 1 no path or budget, 2 bad input).')
    parser.add_argument('--config', help=f'planner YAML (default: the shipped {DEFAULT_CONFIG})')
    parser.add_argument('--start', nargs='+', required=True, metavar='TOKEN', help=POSE_HELP)
    parser.add_argument('--goal', nargs='+', required=True, metavar='TOKEN', help=POSE_HELP)
    parser.add_argument('--strategy', choices=[s.value for s in Strategy])
    parser.add_argument('--constraint', choices=CONSTRAINT_CHOICES,
                        help="plan on the config's constraint (default) or a variant of it")
    parser.add_argument('--output', type=Path, help='write path.json here')
    parser.add_argument('--max-charts', type=int, help='chart budget')
    parser.add_argument('--timeout', type=float, help='wall-clock budget [s]')
    parser.add_argument('--no-smoothing', action='store_true', help='keep the chart path as found')
    parser.add_argument('--atlas', action='store_true', help='include the atlas in path.json')
    parser.set_defaults(run=run)


def planner_for(config: PlannerConfig, constraint_kind: str | None, overrides: dict,
                start: np.ndarray, goal: np.ndarray) -> tuple[Planner, np.ndarray, np.ndarray]:
    """A Planner on the config's constraint or a variant of it (``constraint_kind``), with the
    config's settings overridden, and start and goal (parameters of the config's constraint)
    as parameters of the constraint planned on."""
    constraint = config.constraint
    if constraint_kind is not None:
        constraint = constraint_variant(config.constraint, constraint_kind)
    settings = PlannerSettings.from_mapping({**config.planner, **overrides})
    return (Planner(config.robot, constraint, settings),
            convert_params(start, config.constraint, constraint),
            convert_params(goal, config.constraint, constraint))


def run(args: argparse.Namespace) -> int:
    config = load_config(args.config or shipped_config_path())
    overrides = {k: v for k, v in (('strategy', args.strategy), ('max_charts', args.max_charts),
                                   ('timeout', args.timeout)) if v is not None}
    if args.no_smoothing:
        overrides['smoothing'] = False
    planner, start, goal = planner_for(config, args.constraint, overrides,
                                       parse_pose(args.start, config), parse_pose(args.goal, config))
    constraint = planner.constraint
    progress = _progress_line if sys.stderr.isatty() else None
    result = planner.plan(start, goal, progress=progress)
    if progress is not None:
        print('\r\033[K', end='', file=sys.stderr)
    _report(result)
    if args.output is not None:
        doc = result.to_json()
        doc.update(start=start.tolist(), goal=goal.tolist(), constraint=list(constraint.param_names),
                   config=str(config.source))
        if args.atlas:
            doc['atlas'] = planner.atlas_summary()
        args.output.write_text(json.dumps(doc, indent=1, allow_nan=False, default=_json_default))
    if result.success:
        return EXIT_FOUND
    return EXIT_BAD_INPUT if result.status in _BAD_INPUT else EXIT_NO_PATH


def _progress_line(charts: int, best: float) -> None:
    print(f'\rcharts {charts:7d}   best distance to goal {best:9.4f}', end='', file=sys.stderr,
          flush=True)


def _report(result: PlanResult) -> None:
    s = result.stats
    print(f'status: {result.status.value} — {result.message}')
    print(f"charts created {s.get('charts_created', 0)}, expanded {s.get('charts_expanded', 0)}, "
          f"Newton iterations {s.get('newton_iterations', 0)}, {s.get('wall_time', 0.0):.3f} s")
    if result.path is not None:
        print(f'cost {result.cost:.4f}, {len(result.path)} samples, min tension margin '
              f'{result.path.min_tension_margin:.4f} N')


def _json_default(value: object) -> object:
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    raise TypeError(f'not JSON serialisable: {type(value).__name__}')
