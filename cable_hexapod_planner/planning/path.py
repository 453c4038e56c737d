"""
From a chart sequence to a continuous, densely sampled path on M, and shortcut smoothing.

Between consecutive chart centres x_a, x_b the path is the manifold's own interpolation or,
where that leaves M, psi_a(t phi_a(x_b)), t in [0, 1]: the chart at x_a maps the straight
tangent segment onto M (Sec. IV: "continuous paths from a chart centre to a neighbouring one").
Intervals are bisected until every pair of consecutive samples passes the caller's spacing
test, so the step delta is guaranteed, not hoped for.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..atlas.atlas import Atlas
from ..atlas.chart import Chart

Point = np.ndarray
#: a curve evaluated at an array of t in [0, 1]: rows of points, or None where it is undefined
Curve = Callable[[np.ndarray], 'np.ndarray | None']
#: step ratios of consecutive rows of an array of points: <= 1 when they are close enough
Spacing = Callable[[np.ndarray], np.ndarray]


def densify(curve: Curve, spacing: Spacing, max_rounds: int = 18) -> np.ndarray | None:
    """
    Return samples (N, n) of a curve, t in [0, 1], so dense that consecutive rows pass ``spacing``.

    Starts from a uniform grid sized by the end points' spacing, then inserts midpoints in every
    interval that still fails ``spacing`` (ratios (N - 1,) of consecutive rows, <= 1 is fine).
    """
    ends = curve(np.array([0.0, 1.0]))
    if ends is None:
        return None
    first = float(spacing(ends)[0])
    ts = np.linspace(0.0, 1.0, int(min(np.ceil(first * 1.25), 100_000)) + 2)
    points = curve(ts)
    for _ in range(max_rounds):
        if points is None:
            return None
        bad = spacing(points) > 1.0
        if not bad.any():
            return points
        mids = 0.5 * (ts[:-1][bad] + ts[1:][bad])
        new = curve(mids)
        if new is None:
            return None
        order = np.argsort(np.concatenate([ts, mids]), kind='stable')
        ts = np.concatenate([ts, mids])[order]
        points = np.concatenate([points, new])[order]
    return None


def chart_curve(atlas: Atlas, chart: Chart, start: Point, end: Point) -> Curve:
    """
    Map ts -> psi(phi(start) + t (phi(end) - phi(start))) in one chart.

    None where Newton fails.
    """
    m, p = atlas.manifold, atlas.params
    u0, u1 = chart.phi(m, start), chart.phi(m, end)

    def curve(ts: np.ndarray) -> np.ndarray | None:
        out = []
        for t in ts:
            if t in (0.0, 1.0):
                out.append(start if t == 0.0 else end)
                continue
            proj = chart.psi(m, u0 + t * (u1 - u0), p.newton_tolerance, p.newton_max_iterations)
            if not proj.converged:
                return None
            out.append(m.normalize(proj.x))
        return np.array(out)

    return curve


def atlas_path(atlas: Atlas, chain: Sequence[int], start: Point, goal: Point,
               spacing: Spacing) -> list[list[Point]] | None:
    """
    Draw dense legs start -> centres of ``chain`` -> goal, or None if some leg cannot be drawn.

    Each leg starts where the previous one ended.  It is first drawn by the manifold's own
    interpolation (vectorised); where that leaves M, by the chart map psi_a(t phi_a(x_b)) of
    the chart the leg starts from.
    """
    m = atlas.manifold
    charts = [atlas.charts[i] for i in chain]
    ends = [(charts[0], start, charts[0].center)]
    ends += [(a, a.center, b.center) for a, b in zip(charts[:-1], charts[1:])]
    ends.append((charts[-1], charts[-1].center, goal))
    legs: list[list[Point]] = []
    for chart, a, b in ends:
        samples = densify(lambda ts, a=a, b=b: m.interpolate_many(a, b, ts), spacing)
        if samples is None:
            samples = densify(chart_curve(atlas, chart, a, b), spacing)
        if samples is None:
            return None
        legs.append(list(samples))
    return legs


def flatten(legs: Sequence[Sequence[Point]]) -> list[Point]:
    """One list of samples from consecutive legs (shared end points kept once)."""
    out: list[Point] = [legs[0][0]]
    for leg in legs:
        out.extend(leg[1:])
    return out


def shortcut(legs: Sequence[list[Point]],
             connect: Callable[[Point, Point, Sequence[list[Point]]], 'list[Point] | None'],
             cost: Callable[[Point, Point], float]) -> list[list[Point]]:
    """
    Shortcut smoothing of a path given as legs between waypoints (Sec. IV, [42]).

    From each kept waypoint i, try the last waypoint, then halve the jump until ``connect``
    joins i to some j by a verified leg cheaper than the waypoints it skips; without one, keep
    the original leg.  ``connect(a, b, skipped_legs)`` sees the legs it would replace (e.g. to
    keep their clearance).  O(log n) attempts per kept waypoint.
    """
    waypoints = [leg[0] for leg in legs] + [legs[-1][-1]]
    prefix = np.concatenate([[0.0], np.cumsum([cost(a, b) for a, b in zip(waypoints[:-1],
                                                                          waypoints[1:])])])
    out: list[list[Point]] = []
    i, n = 0, len(waypoints)
    while i < n - 1:
        nxt, leg = i + 1, legs[i]
        j = n - 1
        while j > i + 1:
            if cost(waypoints[i], waypoints[j]) < prefix[j] - prefix[i]:
                samples = connect(waypoints[i], waypoints[j], legs[i:j])
                if samples is not None:
                    nxt, leg = j, samples
                    break
            j = i + (j - i) // 2
        out.append(leg)
        i = nxt
    return out
