"""
Start and goal poses as people type them: one parser for plan, check, map and the client.

Forms (the first word picks one):
  pose X Y Z QX QY QZ QW   position [m] and unit quaternion (x, y, z, w) in the base frame
  tt PHI THETA SIGMA       tilt-and-torsion angles [rad]; the position follows from the constraint
  params L1 ... Lk         the constraint's own parameters (phi theta on the slice, alpha1 alpha2
                           on the sphere, ...)
  NAME                     a named query of the config (e.g. q2)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..model.pose_parameters import ConstraintParams, Pose, TiltTorsion, Waypoint

FORMS = ('pose', 'tt', 'params')
#: the help text of an option taking a pose
HELP = ("'pose X Y Z QX QY QZ QW' (m, quaternion x y z w), 'tt PHI THETA SIGMA' (rad), "
        "'params ...' (the constraint's parameters) or a query name of the config")


def _numbers(tokens: Sequence[str], count: int | None, form: str) -> np.ndarray:
    if count is not None and len(tokens) != count:
        raise ValueError(f"'{form}' takes {count} numbers, got {len(tokens)}")
    if not tokens:
        raise ValueError(f"'{form}' takes numbers, got none")
    try:
        values = np.array([float(t) for t in tokens])
    except ValueError:
        raise ValueError(f"'{form}' values must be numbers, got {' '.join(tokens)}") from None
    if not np.all(np.isfinite(values)):
        raise ValueError(f"'{form}' values must be finite, got {' '.join(tokens)}")
    return values


def parse_waypoint(tokens: Sequence[str], queries: Mapping[str, np.ndarray]) -> Waypoint:
    """Return the waypoint of one of the forms above; ValueError with a clear message otherwise."""
    if not tokens:
        raise ValueError("empty pose: give 'pose ...', 'tt ...', 'params ...' or a query name")
    form, rest = tokens[0], list(tokens[1:])
    if form == 'pose':
        values = _numbers(rest, 7, form)
        return Pose(values[:3], values[3:])
    if form == 'tt':
        return TiltTorsion(_numbers(rest, 3, form))
    if form == 'params':
        return ConstraintParams(_numbers(rest, None, form))
    if rest:
        raise ValueError(f"unknown pose form {form!r}; use one of {', '.join(FORMS)} "
                         f'or a query name')
    if form not in queries:
        known = ', '.join(queries) or 'none'
        raise ValueError(f'unknown query or pose form {form!r}; queries in the config: {known}')
    return ConstraintParams(np.asarray(queries[form], float))
