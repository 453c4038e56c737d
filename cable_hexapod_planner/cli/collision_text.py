"""Collision distances as the command line prints them (``check``, ``plan``) and as JSON."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model.collision import CollisionReport, KINDS


def _mm(value: float | None) -> str:
    return 'not checked' if value is None or not np.isfinite(value) else f'{value * 1e3:.2f} mm'


def collision_line(summary: dict[str, Any]) -> str:
    """Return the one line of a plan: least cable and obstacle distances, the closest pair."""
    return (f"collision-free: least cable distance {_mm(summary['min_cable_distance'])}, "
            f"least obstacle distance {_mm(summary['min_obstacle_distance'])}; closest: "
            f"{summary['closest_pair']}")


def collision_lines(report: CollisionReport) -> list[str]:
    """Return the lines of one pose: free or not, then each kind's closest pair."""
    head = 'collision-free: yes' if bool(report.collision_free) else \
        f'collision-free: no ({report.describe()})'
    return [head] + [f'  {report.describe(kind=kind)}' for kind in KINDS]


def collision_json(report: CollisionReport) -> dict[str, Any]:
    """Return one pose's distances: free, the closest pair, and per kind distance and pair."""
    kinds = {}
    for k, kind in enumerate(KINDS):
        distance = float(report.distance[k])
        if not np.isfinite(distance):
            kinds[kind] = {'distance': None, 'margin': None, 'pair': None}
            continue
        i, j = (int(v) for v in report.pair[k])
        names = report.obstacle_names
        pair = {'cable_cable': lambda: [i + 1, j + 1], 'shared_anchor': lambda: [i + 1, j + 1],
                'cable_platform': lambda: [i + 1, 'platform'],
                'cable_obstacle': lambda: [i + 1, names[j]],
                'platform_obstacle': lambda: ['platform', names[j]]}[kind]()
        kinds[kind] = {'distance': distance, 'margin': float(report.margins[k]), 'pair': pair}
    return {'collision_free': bool(report.collision_free), 'closest': report.describe(),
            'kinds': kinds}
