"""
The parameter arguments of a ROS 2 command line, read as rcl reads them, checked first.

``--ros-args ... --params-file FILE ... -p NAME:=VALUE ...``: rcl refuses a parameter file it
cannot parse with a traceback-sized error, and merges a ``-p`` value of another type than the
file's (an array over the file's number) by keeping the file's.  Here each file is checked
first, with one reason (missing, a folder, not text, YAML errors with their line, no
``ros__parameters``, a list mixing integers and reals, a nested list), and the ``-p`` values are
parsed the way rcl parses them (YAML), so that the node can make them win.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from ..model.robot import ModelError

_FILE_FLAGS = ('--params-file',)
_PARAM_FLAGS = ('-p', '--param')


def ros_arguments(argv: Sequence[str]) -> list[str]:
    """Return the arguments inside ``--ros-args`` ... ``--`` (several blocks joined)."""
    out, inside = [], False
    for arg in argv:
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif inside:
            out.append(arg)
    return out


def parameter_files(argv: Sequence[str]) -> list[str]:
    """Return the ``--params-file`` paths, in order."""
    args = ros_arguments(argv)
    return [args[i + 1] for i, a in enumerate(args[:-1]) if a in _FILE_FLAGS]


def command_line_parameters(argv: Sequence[str], node_name: str) -> dict[str, Any]:
    """
    Return the ``-p NAME:=VALUE`` values (or ``-p NODE:NAME:=VALUE`` for this node).

    Later ones win; ValueError with the argument for one without ``:=``.
    """
    args = ros_arguments(argv)
    out: dict[str, Any] = {}
    for i, arg in enumerate(args[:-1]):
        if arg not in _PARAM_FLAGS:
            continue
        item = args[i + 1]
        name, sep, text = item.partition(':=')
        if not sep or not name:
            raise ValueError(f'-p {item}: give NAME:=VALUE')
        node, colon, short = name.rpartition(':')
        if colon and node.lstrip('/') != node_name:
            continue
        out[short if colon else name] = _value(text, f'-p {item}')
    return out


def check_parameters_file(path: str | Path) -> None:
    """Raise ModelError with one reason unless rcl can read the file as parameters."""
    path = Path(path)
    if not path.exists():
        raise ModelError(f'{path}: no such file')
    if path.is_dir():
        raise ModelError(f'{path} is a folder, not a parameters file')
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise ModelError(f'{path} is not a text file') from None
    except OSError as exc:
        raise ModelError(f'{path}: {exc.strerror}') from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ModelError(f'{path} is not valid YAML{where}: {problem}') from None
    sections = {k: v for k, v in doc.items() if isinstance(v, Mapping)} \
        if isinstance(doc, Mapping) else {}
    params = [v.get('ros__parameters') for v in sections.values()]
    if not sections or not all(isinstance(p, Mapping) for p in params):
        raise ModelError(f"{path} has no '<node name or /**>: ros__parameters:' section for "
                         f'every node it names')
    for p in params:
        _check_values(p, '', path)


def _check_values(tree: Mapping[str, Any], prefix: str, path: Path) -> None:
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            _check_values(value, name + '.', path)
        elif isinstance(value, list):
            _check_list(value, name, path)


def _check_list(value: list, name: str, path: Path) -> None:
    if any(isinstance(v, (list, Mapping)) for v in value):
        raise ModelError(f'{path}: {name} is a nested list; ROS parameters are flat lists')
    kinds = {type(v) for v in value}
    if kinds == {int, float}:
        raise ModelError(f'{path}: {name} mixes integers and reals, which ROS refuses; '
                         f'write every number with a decimal point (0.0, not 0)')
    if len(kinds) > 1:
        raise ModelError(f'{path}: {name} mixes {", ".join(sorted(k.__name__ for k in kinds))}; '
                         f'a ROS list holds one type')


def _value(text: str, where: str) -> Any:
    """Read a ``-p`` value as rcl does (YAML: numbers, booleans, lists, else text)."""
    try:
        value = yaml.safe_load(text) if text.strip() else text
    except yaml.YAMLError:
        return text
    if isinstance(value, list):
        _check_list(value, where, Path('command line'))
    if value is None or isinstance(value, Mapping):
        return text
    return value
