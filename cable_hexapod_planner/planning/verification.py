"""
Independent verification of a dense path against the robot's limits (never trust the search).

Checked with the direct model of Eqs. 1-9 (:func:`~.feasibility.evaluate`), not with the
manifold the planner used: all 24 margins positive at every sample, det J of one sign along the
whole path (no crossing of the forward singularity locus), consecutive samples no farther apart
than the step delta in rotation and in translation, and every number finite; with a collision
model, collision-free all along (:func:`~.collisions.check_motion`, every sample evaluated).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .collisions import check_motion, MotionCheck
from ..model.collision import CollisionModel
from ..model.feasibility import (evaluate, MARGIN_NAMES, margin_widths, tension_margins,
                                 WrenchFeasibility)
from ..model.orientation import so3_distance
from ..model.robot import HexapodRobot


@dataclass(frozen=True)
class PathVerification:
    """Outcome of :func:`verify_path`; ``reason`` says what failed first ('' when ok)."""

    ok: bool
    reason: str
    min_margin: float
    min_tension_margin: float
    max_rotation_step: float
    max_translation_step: float
    collision: MotionCheck | None = None


def verify_path(robot: HexapodRobot, positions: np.ndarray, rotations: np.ndarray,
                max_rotation_step: float, max_translation_step: float,
                feasibility: WrenchFeasibility | None = None,
                margin_floor: float = 0.0, collision: CollisionModel | None = None,
                dense_collision: bool = True) -> PathVerification:
    """
    Check samples (N, 3) positions and (N, 3, 3) rotations of one path.

    ``feasibility`` is evaluate(robot, positions, rotations) when the caller already has it;
    ``margin_floor`` the clearance asked of every sample: each margin at least that fraction of
    its limit interval (the planner's ``margin_floor``); ``collision`` the collision model the
    path must keep clear of (None: not checked), every sample evaluated unless not
    ``dense_collision`` (a candidate whose distances nobody reads: the same verdict,
    :func:`~.collisions.check_motion`).
    """
    positions = np.asarray(positions, float)
    rotations = np.asarray(rotations, float)
    if len(positions) == 0 or len(positions) != len(rotations):
        return PathVerification(False, 'empty path or mismatched samples', -np.inf, -np.inf, 0, 0)
    if not (np.all(np.isfinite(positions)) and np.all(np.isfinite(rotations))):
        return PathVerification(False, 'path has non-finite samples', -np.inf, -np.inf, 0, 0)
    ev = evaluate(robot, positions, rotations) if feasibility is None else feasibility
    rot_steps = so3_distance(rotations[:-1], rotations[1:]) if len(rotations) > 1 else np.zeros(1)
    pos_steps = (np.linalg.norm(np.diff(positions, axis=0), axis=1) if len(positions) > 1
                 else np.zeros(1))
    min_margin = float(ev.margins.min())
    min_tension = float(tension_margins(ev.margins).min())
    result = {'min_margin': min_margin, 'min_tension_margin': min_tension,
              'max_rotation_step': float(rot_steps.max()),
              'max_translation_step': float(pos_steps.max())}
    if not np.all(ev.feasible):
        i = int(np.argmin(np.where(ev.feasible, np.inf, ev.margins.min(axis=1))))
        k = int(np.argmin(ev.margins[i]))
        return PathVerification(False, f'sample {i} is not wrench-feasible: {MARGIN_NAMES[k]} '
                                f'margin {ev.margins[i, k]:.4g}', **result)
    relative = ev.margins / margin_widths(robot)
    if margin_floor > 0.0 and relative.min() < margin_floor:
        i, k = np.unravel_index(int(np.argmin(relative)), relative.shape)
        return PathVerification(False, f'sample {i}: {MARGIN_NAMES[k]} margin '
                                f'{ev.margins[i, k]:.4g} is below the margin floor '
                                f'({margin_floor:g} of its interval)',
                                **result)
    if np.unique(np.sign(ev.det_J)).size != 1:
        return PathVerification(False, 'det J changes sign along the path', **result)
    if result['max_rotation_step'] > max_rotation_step * (1 + 1e-9):
        return PathVerification(False, f"rotation step {result['max_rotation_step']:.4g} rad "
                                f'exceeds {max_rotation_step:g} rad', **result)
    if result['max_translation_step'] > max_translation_step * (1 + 1e-9):
        return PathVerification(False, f"translation step {result['max_translation_step']:.4g} m "
                                f'exceeds {max_translation_step:g} m', **result)
    if collision is not None:
        result['collision'] = check_motion(collision, positions, rotations, dense_collision)
        if not result['collision'].ok:
            return PathVerification(False, f"not collision-free: {result['collision'].reason}",
                                    **result)
    return PathVerification(True, '', **result)
