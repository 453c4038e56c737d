"""
The planner's settings: the planner.* rows of :mod:`..settings`, as one validated dataclass.

Names, defaults, ranges, units and descriptions are written in the rows; this class only gives
them a type.  The Newton tolerance bounds the error of a projection's tangent coordinates; the
points themselves are exactly on M (the conditioned manifold lifts lambda explicitly).
"""

from __future__ import annotations

from dataclasses import dataclass

from .. import settings
from ..atlas.atlas import AtlasParameters

ROWS = settings.section(settings.PLANNER, 'planner')
#: the path costs of Sec. V ('' picks the paper's choice for the constraint)
COST_NAMES = tuple(c for c in ROWS['cost'].choices if c)


@dataclass(frozen=True)
class PlannerSettings(settings.RowFields):
    """Settings of one planner; every field is the row planner.<field> of :mod:`..settings`."""

    SECTION = 'planner'
    strategy: str = ROWS['strategy'].default
    cost: str = ROWS['cost'].default
    chart_radius: float = ROWS['chart_radius'].default
    epsilon: float = ROWS['epsilon'].default
    max_tangent_angle: float = ROWS['max_tangent_angle'].default
    newton_tolerance: float = ROWS['newton_tolerance'].default
    newton_max_iterations: int = ROWS['newton_max_iterations'].default
    max_charts: int = ROWS['max_charts'].default
    timeout: float = ROWS['timeout'].default
    max_atlas_memory: float = ROWS['max_atlas_memory'].default
    slack_weight: float = ROWS['slack_weight'].default
    margin_floor: float = ROWS['margin_floor'].default
    max_rotation_step: float = ROWS['max_rotation_step'].default
    max_translation_step: float = ROWS['max_translation_step'].default
    smoothing: bool = ROWS['smoothing'].default
    atlas_file: str = ROWS['atlas_file'].default

    @property
    def max_atlas_bytes(self) -> float:
        """Return max_atlas_memory in bytes (MiB of 2^20 bytes)."""
        return self.max_atlas_memory * 2 ** 20

    def atlas_parameters(self) -> AtlasParameters:
        """Return the continuation part of these settings."""
        return AtlasParameters(radius=self.chart_radius, epsilon=self.epsilon,
                               max_tangent_angle=self.max_tangent_angle,
                               newton_tolerance=self.newton_tolerance,
                               newton_max_iterations=self.newton_max_iterations)
