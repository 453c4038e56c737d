"""
C-space classification of a grid over a 2-parameter pose constraint (Figs. 7 and 8).

Classes of a pose, as coloured in Fig. 7 (the first that applies):

- LENGTH   (orange): some cable length outside (length_min, length_max)
- TENSION  (blue):   lengths fine, but some tension of the ellipsoid envelope outside
  (tension_min, tension_max), or J singular
- COLLISION_CABLES, COLLISION_PLATFORM, COLLISION_OBSTACLE: wrench-feasible but in collision
  (with a collision model): two cables, a cable and the platform, an obstacle (the kind of the
  least margin, :mod:`.collision`)
- FEASIBLE (green):  in the C-space: wrench-feasible (``feasibility.evaluate(...).feasible``)
  and, with a collision model, collision-free

det J is kept per cell: its zero level set is the singularity locus, whatever the cable limits
(the paper: "computed under no constraints on the cable tensions").
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
import os
from typing import Sequence

import numpy as np

from .collision import CollisionModel
from .constraints import ParametricConstraint
from .feasibility import evaluate, margin_group, WrenchFeasibility
from .orientation import tilt_torsion_to_matrix
from .robot import HexapodRobot

FEASIBLE, TENSION, LENGTH, COLLISION_CABLES, COLLISION_PLATFORM, COLLISION_OBSTACLE = range(6)
CLASS_NAMES: tuple[str, ...] = ('feasible', 'tension out of range', 'length out of range',
                                'collision: cables', 'collision: cable-platform',
                                'collision: obstacle')
#: the class of a pose in collision, by the kind of its least margin (KINDS order)
_COLLISION_CLASS = np.array([COLLISION_CABLES, COLLISION_CABLES, COLLISION_PLATFORM,
                             COLLISION_OBSTACLE, COLLISION_OBSTACLE], dtype=np.int8)
#: poses per call of feasibility.evaluate: small batches stay in cache (~4x faster than one call)
CHUNK = 4096


def require_2d(constraint: ParametricConstraint) -> None:
    """Raise ValueError unless the constraint has exactly two parameters."""
    if constraint.dim != 2:
        raise ValueError(f'the map needs a 2-parameter constraint; {type(constraint).__name__} '
                         f"has {constraint.dim} ({', '.join(constraint.param_names)})")


def param_ranges(
        constraint: ParametricConstraint) -> tuple[tuple[float, float], tuple[float, float]]:
    """Drawn range of each parameter: its bounds, or [-pi, pi) for an unbounded periodic one."""
    require_2d(constraint)
    out = []
    for k, name in enumerate(constraint.param_names):
        lo, hi = float(constraint.param_lower[k]), float(constraint.param_upper[k])
        if bool(constraint.param_periodic[k]):
            lo, hi = -np.pi, np.pi
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise ValueError(f'parameter {name} has no finite range to draw')
        out.append((lo, hi))
    return out[0], out[1]


def grid_axes(constraint: ParametricConstraint, columns: int,
              rows: int) -> tuple[np.ndarray, np.ndarray]:
    """Cell centres: columns values of the first parameter, rows of the second."""
    (x0, x1), (y0, y1) = param_ranges(constraint)
    x = x0 + (np.arange(columns) + 0.5) * (x1 - x0) / columns
    y = y0 + (np.arange(rows) + 0.5) * (y1 - y0) / rows
    return x, y


# -- classification ---------------------------------------------------------------------------
def classify(feas: WrenchFeasibility) -> np.ndarray:
    """FEASIBLE / TENSION / LENGTH (int8, shape of the poses) of evaluated poses."""
    lengths = np.concatenate([margin_group(feas.margins, 'length_low'),
                              margin_group(feas.margins, 'length_high')], axis=-1)
    out = np.full(feas.feasible.shape, TENSION, dtype=np.int8)
    out[feas.feasible] = FEASIBLE
    out[np.any(lengths <= 0.0, axis=-1)] = LENGTH
    return out


def _evaluate_chunk(robot: HexapodRobot, constraint: ParametricConstraint, lam: np.ndarray,
                    collision: CollisionModel | None) -> tuple[np.ndarray, np.ndarray]:
    p, tau = constraint.pose(lam)
    rot = tilt_torsion_to_matrix(tau)
    feas = evaluate(robot, p, rot)
    classes = classify(feas)
    if collision is not None:
        fine = np.flatnonzero(classes == FEASIBLE)
        report = collision.query(p[fine], rot[fine])
        hit = ~report.collision_free
        classes[fine[hit]] = _COLLISION_CLASS[report.binding[hit]]
    return classes, np.asarray(feas.det_J, dtype=float)


def classify_params(robot: HexapodRobot, constraint: ParametricConstraint, lam: np.ndarray,
                    workers: int | None = None,
                    collision: CollisionModel | None = None) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (classes, det J) at constraint parameters lam (..., k), in chunks of CHUNK poses.

    With a collision model, wrench-feasible poses in collision get a collision class.
    """
    lam = np.asarray(lam, dtype=float)
    flat = lam.reshape(-1, lam.shape[-1])
    starts = range(0, len(flat), CHUNK)
    workers = workers or min(4, os.cpu_count() or 1)
    if workers > 1 and len(flat) > CHUNK:
        with ThreadPoolExecutor(workers) as pool:  # numpy's linalg releases the GIL
            parts = list(pool.map(lambda s: _evaluate_chunk(robot, constraint, flat[s:s + CHUNK],
                                                            collision), starts))
    else:
        parts = [_evaluate_chunk(robot, constraint, flat[s:s + CHUNK], collision)
                 for s in starts]
    classes = np.concatenate([c for c, _ in parts]) if parts else np.zeros(0, np.int8)
    det = np.concatenate([d for _, d in parts]) if parts else np.zeros(0)
    return classes.reshape(lam.shape[:-1]), det.reshape(lam.shape[:-1])


@dataclass(frozen=True)
class CSpaceMap:
    """
    A classified grid over the two parameters of a constraint.

    x (columns,) and y (rows,) are cell centres; classes and det_J have shape (rows, columns).
    """

    param_names: tuple[str, str]
    periodic: tuple[bool, bool]
    x_range: tuple[float, float]
    y_range: tuple[float, float]
    x: np.ndarray
    y: np.ndarray
    classes: np.ndarray
    det_J: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.classes.shape

    def counts(self) -> dict[str, int]:
        """Count the cells of each class, by CLASS_NAMES."""
        n = np.bincount(self.classes.ravel(), minlength=len(CLASS_NAMES))
        return {name: int(n[k]) for k, name in enumerate(CLASS_NAMES)}

    def cell_of(self, lam: Sequence[float]) -> tuple[int, int]:
        """(row, column) of the cell holding lam (periodic parameters wrapped)."""
        idx = []
        for k, (axis, (lo, hi)) in enumerate(((self.x, self.x_range), (self.y, self.y_range))):
            v = float(lam[k])
            if self.periodic[k]:
                v = lo + (v - lo) % (hi - lo)
            i = int(np.floor((v - lo) / (hi - lo) * len(axis)))
            idx.append(min(max(i, 0), len(axis) - 1))
        return idx[1], idx[0]

    def class_at(self, lam: Sequence[float]) -> int:
        """Class of the cell holding lam."""
        return int(self.classes[self.cell_of(lam)])


def compute_map(robot: HexapodRobot, constraint: ParametricConstraint, columns: int = 600,
                rows: int | None = None, workers: int | None = None,
                collision: CollisionModel | None = None) -> CSpaceMap:
    """
    Classify a columns x rows grid of the constraint's parameters.

    rows = columns // 2 by default; with a collision model, collisions are classes of their own.
    """
    require_2d(constraint)
    rows = max(1, columns // 2) if rows is None else rows
    if columns < 2 or rows < 2:
        raise ValueError(f'the map grid must be at least 2 x 2, got {columns} x {rows}')
    x, y = grid_axes(constraint, columns, rows)
    lam = np.stack(np.meshgrid(x, y), axis=-1)
    classes, det = classify_params(robot, constraint, lam, workers, collision)
    xr, yr = param_ranges(constraint)
    return CSpaceMap(tuple(constraint.param_names),
                     tuple(bool(b) for b in constraint.param_periodic),
                     xr, yr, x, y, classes, det)
