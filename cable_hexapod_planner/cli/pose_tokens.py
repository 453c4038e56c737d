"""Start and goal poses as people type them, one parser for every command.

Forms (the first word picks one):
  pose X Y Z QX QY QZ QW   position [m] and unit quaternion (x, y, z, w) in the base frame
  tt PHI THETA SIGMA       tilt-and-torsion angles [rad]; the position follows from the constraint
  params L1 ... Lk         the constraint's own parameters (phi theta on the slice, alpha1 alpha2
                           on the sphere, ...)
  NAME                     a named query of the config (e.g. q2)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..model.parameters import PlannerConfig
from ..model.pose_parameters import params_from_pose, params_from_tilt_torsion

FORMS = ('pose', 'tt', 'params')


def _numbers(tokens: Sequence[str], count: int, form: str) -> np.ndarray:
    if len(tokens) != count:
        raise ValueError(f"'{form}' takes {count} numbers, got {len(tokens)}")
    try:
        values = np.array([float(t) for t in tokens])
    except ValueError:
        raise ValueError(f"'{form}' values must be numbers, got {' '.join(tokens)}") from None
    if not np.all(np.isfinite(values)):
        raise ValueError(f"'{form}' values must be finite, got {' '.join(tokens)}")
    return values


def parse_pose(tokens: Sequence[str], config: PlannerConfig) -> np.ndarray:
    """lambda from one of the forms above; ValueError (OffConstraintError) with a clear message."""
    if not tokens:
        raise ValueError("empty pose: give 'pose ...', 'tt ...', 'params ...' or a query name")
    form, rest = tokens[0], list(tokens[1:])
    constraint = config.constraint
    if form == 'pose':
        values = _numbers(rest, 7, form)
        return params_from_pose(constraint, values[:3], values[3:])
    if form == 'tt':
        return params_from_tilt_torsion(constraint, _numbers(rest, 3, form))
    if form == 'params':
        return _numbers(rest, len(constraint.param_names), form)
    if rest:
        raise ValueError(f"unknown pose form {form!r}; use one of {', '.join(FORMS)} or a query name")
    if form not in config.queries:
        known = ', '.join(config.queries) or 'none'
        raise ValueError(f'unknown pose form or query {form!r}; queries in the config: {known}')
    return np.asarray(config.queries[form], float)
