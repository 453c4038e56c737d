"""``plan``: a wrench-feasible path between two poses, timed and checked, written as path.json."""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Any

import numpy as np

from .collision_text import collision_line
from .pose_tokens import HELP as POSE_HELP
from .pose_tokens import parse_waypoint
from .. import settings
from ..files.params_file import DEFAULT_CONFIG, read_parameters, shipped_config_path
from ..files.path_document import plan_document, write_document
from ..model.dynamics import PlatformDynamics, weight_mismatch
from ..model.parameters import config_from_parameters, PlannerConfig
from ..model.pose_parameters import (CONSTRAINT_CHOICES, constraint_variant, ConstraintParams,
                                     convert_params, waypoint_params)
from ..planning.planner import Planner, PlanResult
from ..planning.planner_settings import PlannerSettings
from ..planning.status import exit_code
from ..planning.timing import time_and_check, TimedPath
from ..planning.trajectory import TrajectoryLimits

#: options that set one setting each (their type, choices and help come from its row)
SETTING_OPTIONS = {'--strategy': 'planner.strategy', '--max-charts': 'planner.max_charts',
                   '--timeout': 'planner.timeout', '--time-scaling': 'trajectory.time_scaling',
                   '--atlas-file': 'planner.atlas_file'}
#: the sections -p may set: the planner, the platform's dynamics and the timing
OVERRIDABLE = ('planner', 'dynamics', 'trajectory')


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        'plan', help='plan a wrench-feasible path and time it',
        description='Plan a wrench-feasible path, time it (trajectory.time_scaling) and check '
                    "the timed trajectory with the platform's inertia (exit 0 found and "
                    'verified, 1 not found: no path, budget, timeout, or a timing that failed '
                    'or was rejected, 2 bad input).')
    parser.add_argument('--start', nargs='+', required=True, metavar='TOKEN', help=POSE_HELP)
    parser.add_argument('--goal', nargs='+', required=True, metavar='TOKEN', help=POSE_HELP)
    add_planner_arguments(parser, SETTING_OPTIONS)
    parser.add_argument('--no-smoothing', action='store_true',
                        help='keep the chart path as found (planner.smoothing false)')
    parser.add_argument('--output', type=Path, help='write path.json here')
    parser.add_argument('--atlas', action='store_true', help='include the atlas in path.json')
    parser.add_argument('--save-atlas', type=Path, metavar='FILE',
                        help='write the atlas after planning (.npz, stamped with what it was '
                             'built for; --atlas-file reads it back)')
    parser.set_defaults(run=run)


def add_planner_arguments(parser: argparse.ArgumentParser, options: dict[str, str]) -> None:
    """Add --config, --constraint, -p and the options that set one setting each."""
    parser.add_argument('--config', help=f'planner YAML (default: the shipped {DEFAULT_CONFIG})')
    for flag, name in options.items():
        r = settings.row(name)
        parser.add_argument(flag, dest=r.short_name, type=_text_parser(r),
                            choices=list(r.choices) or None, help=_help(r))
    parser.add_argument('-p', '--param', action='append', default=[], metavar='NAME:=VALUE',
                        help='any planner.*, dynamics.* or trajectory.* timing setting, as ROS '
                             'writes it (e.g. -p planner.margin_floor:=0.01, '
                             '-p trajectory.max_speed:=[0.1,0.1,0.1,0.1,0.1,0.2]); `settings` '
                             'lists them')
    parser.add_argument('--constraint', choices=CONSTRAINT_CHOICES,
                        help="plan on the config's constraint (default) or a variant of it")


def _help(r: settings.Setting) -> str:
    unit = f' [{r.unit}]' if r.unit and r.unit != '-' else ''
    return f'{r.description}{unit}: {r.rule()} (default: the config, else {r.default})'


def _text_parser(r: settings.Setting):
    """Text -> value of a row's kind, checked by the row (argparse reports the error)."""
    def parse(text: str) -> Any:
        value = setting_value(r, text)
        reason = r.problem(value)
        if reason:
            raise argparse.ArgumentTypeError(reason)
        return value

    parse.__name__ = r.kind
    return parse


def setting_value(r: settings.Setting, text: str) -> Any:
    """Return the value a text means for a row (as ROS reads a ``-p name:=value``)."""
    if r.kind == 'bool':
        lowered = text.strip().lower()
        return {'true': True, 'false': False}.get(lowered, text)
    if r.kind in ('int', 'float'):
        try:
            return int(text) if r.kind == 'int' else float(text)
        except ValueError:
            return text
    if r.kind == 'floats':
        items = text.strip().removeprefix('[').removesuffix(']').split(',')
        try:
            values = [float(x) for x in items]
        except ValueError:
            return text
        return values[0] if len(values) == 1 and '[' not in text else values
    return text


def _overridable(name: str) -> bool:
    section, _, short = name.partition('.')
    if section == 'trajectory':
        return short in TrajectoryLimits.names()
    return section in OVERRIDABLE and name in settings.SETTINGS


def command_line_settings(args: argparse.Namespace,
                          options: dict[str, str] = SETTING_OPTIONS) -> dict[str, Any]:
    """Return the settings given on the command line (-p and the options), by full name."""
    out = {}
    for item in args.param:
        name, sep, text = item.partition(':=')
        if not sep or not _overridable(name):
            known = ', '.join(n for n in settings.SETTINGS if _overridable(n))
            raise ValueError(f'-p {item}: give NAME:=VALUE with NAME one of {known}')
        r = settings.row(name)
        value = setting_value(r, text)
        r.check(value)
        out[name] = value
    for name in options.values():
        short = settings.row(name).short_name
        if getattr(args, short) is not None:
            out[name] = getattr(args, short)
    if getattr(args, 'no_smoothing', False):
        out['planner.smoothing'] = False
    return out


def planner_overrides(values: dict[str, Any]) -> dict[str, Any]:
    """Return the planner settings among ``values`` (full names), by short name."""
    return {n.split('.', 1)[1]: v for n, v in values.items() if n.startswith('planner.')}


def timing_settings(params: dict[str, Any]) -> tuple[PlatformDynamics, TrajectoryLimits]:
    """Return the platform's dynamics and the timing of flat parameters (ValueError if bad)."""
    return PlatformDynamics.from_parameters(params), TrajectoryLimits.from_parameters(params)


def planner_for(config: PlannerConfig, constraint_kind: str | None, overrides: dict,
                *waypoints: np.ndarray) -> tuple[Planner, ...]:
    """
    Build a Planner on the config's constraint or a variant of it (``constraint_kind``).

    The config's settings are overridden; the waypoints (parameters of the config's
    constraint, e.g. start and goal) are returned after it as parameters of the constraint
    planned on.
    """
    constraint = config.constraint
    if constraint_kind is not None:
        constraint = constraint_variant(config.constraint, constraint_kind)
    planner_settings = PlannerSettings.from_mapping({**config.planner, **overrides})
    return (Planner(config.robot, constraint, planner_settings, collision=config.collision),
            *(convert_params(lam, config.constraint, constraint) for lam in waypoints))


def configured(args: argparse.Namespace, options: dict[str, str], waypoints: list[list[str]]
               ) -> tuple[dict[str, Any], PlannerConfig, Planner, list[np.ndarray]]:
    """
    Return the parameters, the config, the planner and the waypoints of a command line.

    The waypoints are pose tokens, returned as parameters of the constraint planned on.
    """
    source = Path(args.config) if args.config else shipped_config_path()
    overrides = command_line_settings(args, options)
    params = {**read_parameters(source), **overrides}
    config = config_from_parameters(params, source=source)
    lams = [waypoint_params(config.constraint, parse_waypoint(tokens, config.queries))
            for tokens in waypoints]
    planner, *lams = planner_for(config, args.constraint, planner_overrides(overrides), *lams)
    return params, config, planner, lams


def run(args: argparse.Namespace) -> int:
    params, config, planner, (start, goal) = configured(args, SETTING_OPTIONS,
                                                        [args.start, args.goal])
    body, limits = timing_settings(params)
    mismatch = weight_mismatch(body, config.robot.ellipsoid)
    if mismatch:
        print(f'warning: {mismatch}', file=sys.stderr)
    progress = _progress_line if sys.stderr.isatty() else None
    result = planner.plan(ConstraintParams(start), ConstraintParams(goal), progress=progress)
    if progress is not None:
        print('\r\033[K', end='', file=sys.stderr)
    _report(result)
    if args.save_atlas is not None:
        planner.save_atlas(args.save_atlas)
        print(f'atlas of {len(planner.atlas)} charts written to {args.save_atlas}')
    timed = None
    if result.success:
        timed = time_and_check(config.robot, body, result.path, planner.constraint, limits,
                               collision=planner.collision)
        _report_timing(timed)
    if args.output is not None:
        extra = {'atlas': planner.atlas_summary()} if args.atlas else {}
        write_document(args.output, plan_document(
            result, timed, start=start.tolist(), goal=goal.tolist(),
            constraint=list(planner.constraint.param_names), config=str(config.source), **extra))
    return int(exit_code(result.status if timed is None else timed.status))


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
    if result.path is not None and 'closest_pair' in s:
        print(collision_line(s))


def _report_timing(timed: TimedPath) -> None:
    print(f'trajectory: {timed.status} — {timed.message}')
    traj = timed.trajectory
    if traj is not None:
        check = timed.check
        print(f'{len(traj)} points, {traj.duration:.3f} s ({timed.limits.time_scaling}), peak '
              f'cable speed {check.peak_speed:.4f} m/s, acceleration '
              f'{check.peak_acceleration:.4f} m/s^2, min dynamic tension margin '
              f'{check.min_tension_margin:.4g} N; timed in '
              f"{1e3 * timed.timing.stats.get('seconds', float('nan')):.0f} ms")
