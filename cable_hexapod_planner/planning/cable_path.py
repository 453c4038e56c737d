"""The planner's output: a dense, verified path as poses, cable lengths and tension envelopes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.feasibility import tension_margins, WrenchFeasibility
from ..model.orientation import matrix_to_quaternion, so3_distance
from ..model.robot import HexapodRobot


@dataclass(frozen=True)
class CablePath:
    """
    N samples of a path in the base frame (SI units).

    params        (N, k) constraint parameters lambda (Eq. 14)
    positions     (N, 3) p [m];  rotations (N, 3, 3);  quaternions (N, 4) as (x, y, z, w)
    cable_lengths (N, 6) d_i [m]
    f0            (N, 6) tensions balancing the ellipsoid centre (Eq. 4) [N]
    tension_min   (N, 6) f0 - v_ii, tension_max (N, 6) f0 + v_ii: the envelope of Fig. 7 [N]
    margins       (N, 24) in the order of feasibility.MARGIN_NAMES
    det_J         (N,)
    s             (N,) path parameter: cumulative rotation [rad] plus translation / rho
    """

    params: np.ndarray
    positions: np.ndarray
    rotations: np.ndarray
    quaternions: np.ndarray
    cable_lengths: np.ndarray
    f0: np.ndarray
    tension_min: np.ndarray
    tension_max: np.ndarray
    margins: np.ndarray
    det_J: np.ndarray
    s: np.ndarray

    @classmethod
    def from_feasibility(cls, robot: HexapodRobot, params: np.ndarray, positions: np.ndarray,
                         rotations: np.ndarray, ev: WrenchFeasibility) -> 'CablePath':
        """Return the path of samples whose model evaluation ``ev`` the caller already has."""
        rho = robot.platform_radius
        steps = np.zeros(len(positions))
        if len(positions) > 1:
            steps[1:] = (so3_distance(rotations[:-1], rotations[1:])
                         + np.linalg.norm(np.diff(positions, axis=0), axis=1) / rho)
        return cls(np.asarray(params, float), positions, rotations,
                   matrix_to_quaternion(rotations), ev.lengths, ev.f0, ev.f0 - ev.v,
                   ev.f0 + ev.v, ev.margins, ev.det_J, np.cumsum(steps))

    def __len__(self) -> int:
        return len(self.positions)

    @property
    def min_margin(self) -> float:
        """Smallest of all 24 margins over the path (mixed units: N and m)."""
        return float(self.margins.min())

    @property
    def min_tension_margin(self) -> float:
        """Smallest distance [N] of the tension envelope from the tension limits."""
        return float(tension_margins(self.margins).min())
