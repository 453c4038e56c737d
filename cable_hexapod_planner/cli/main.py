"""
The ``cable-hexapod-planner`` command: one subcommand per module of SUBCOMMANDS.

Each subcommand module exposes ``add_parser(subparsers)`` (which sets ``run`` as the parser
default) and ``run(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Callable, NoReturn, Sequence

from ..planning.status import ExitCode

#: subcommand modules of this package, in the order shown by --help
SUBCOMMANDS: list[str] = ['check', 'plan', 'cover', 'map', 'settings_table']


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are a single ``error: ...`` line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        print(f'error: {self.prog}: {message}', file=sys.stderr)
        raise SystemExit(ExitCode.BAD_INPUT)


def guarded(action: Callable[[], int]) -> int:
    """
    Run action, turning bad input into one ``error:`` line and exit code 2.

    Bad input is a ValueError or an OSError.
    """
    try:
        return action()
    except (ValueError, OSError) as exc:
        message = ' '.join(str(exc).split()) or type(exc).__name__
        print(f'error: {message}', file=sys.stderr)
        return ExitCode.BAD_INPUT


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog='cable-hexapod-planner',
                           description='Wrench-feasible path planning for cable-driven hexapods.')
    subparsers = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for name in SUBCOMMANDS:
        importlib.import_module(f'{__package__}.{name}').add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    args = build_parser().parse_args(argv)
    return guarded(lambda: args.run(args))


if __name__ == '__main__':
    raise SystemExit(main())
