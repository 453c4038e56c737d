"""``settings``: every parameter with its type, default, range, unit and description."""

from __future__ import annotations

import argparse

from .. import settings
from ..planning.status import ExitCode

#: the sections of the table, in the order of a parameter file
SECTIONS = (('robot geometry, limits, wrench, constraint and queries',
             [*settings.GEOMETRY.values(), settings.QUERY]),
            ('collision (obstacles: one row per field for every name of collision.obstacles)',
             [*settings.COLLISION.values(), *settings.OBSTACLE.values()]),
            ('planner', list(settings.PLANNER.values())),
            ('platform dynamics', list(settings.DYNAMICS.values())),
            ('trajectory', list(settings.TRAJECTORY.values())),
            ('node and rerun', list(settings.NODE.values())))


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        'settings', help='list every parameter',
        description='Every parameter of the planner and the node (the rows of settings.py).')
    parser.add_argument('--markdown', action='store_true',
                        help='print the tables of the README')
    parser.set_defaults(run=run)


def markdown() -> str:
    """Return the README's parameter tables, one per section."""
    return '\n\n'.join(f'{title}:\n\n{settings.markdown_table(rows)}' for title, rows in SECTIONS)


def run(args: argparse.Namespace) -> int:
    if args.markdown:
        print(markdown())
        return ExitCode.SUCCESS
    for title, rows in SECTIONS:
        print(f'# {title}')
        for r in rows:
            default = '(config)' if r.default is None else settings.default_text(r.default)
            unit = f' [{r.unit}]' if r.unit else ''
            print(f'{r.name}{unit} = {default}: {r.rule()}; {r.description}'
                  f"{' (read-only)' if r.read_only else ''}")
    return ExitCode.SUCCESS
