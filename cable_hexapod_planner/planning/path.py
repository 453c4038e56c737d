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

from .costs import Cost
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


def atlas_path(atlas: Atlas, chain: Sequence[int], start: Point, goal: Point, spacing: Spacing,
               accept: Callable[[np.ndarray], bool] = lambda samples: True,
               memo: dict[tuple[int, int], np.ndarray | None] | None = None,
               ) -> tuple[list[list[Point]] | None, int]:
    """
    Draw dense legs start -> centres of ``chain`` -> goal.

    Returns the legs (each starts where the previous one ended) and -1; or None and the index
    of the first leg that cannot be drawn (0: start to the first centre, len(chain): the last
    centre to the goal).  Each leg is first drawn by the manifold's own interpolation
    (vectorised); where that leaves M, by the chart map psi_a(t phi_a(x_b)) of the chart the
    leg starts from.  A leg whose samples ``accept`` rejects (e.g. below the clearance the
    search promised) is not drawn.  ``memo`` keeps the legs between chart centres (the same
    for every query of one atlas, spacing and ``accept``), by their pair of charts.
    """
    m = atlas.manifold
    charts = [atlas.charts[i] for i in chain]
    ends = [(charts[0], start, charts[0].center)]
    ends += [(a, a.center, b.center) for a, b in zip(charts[:-1], charts[1:])]
    ends.append((charts[-1], charts[-1].center, goal))
    legs: list[list[Point]] = []
    memo = {} if memo is None else memo
    for k, (chart, a, b) in enumerate(ends):
        key = (chain[k - 1], chain[k]) if 0 < k < len(chain) else None
        if key in memo:
            samples = memo[key]
        else:
            samples = densify(lambda ts, a=a, b=b: m.interpolate_many(a, b, ts), spacing)
            if samples is None:
                samples = densify(chart_curve(atlas, chart, a, b), spacing)
            if samples is not None and not accept(samples):
                samples = None
            if key is not None:
                memo[key] = samples
        if samples is None:
            return None, k
        legs.append(list(samples))
    return legs, -1


def flatten(legs: Sequence[Sequence[Point]]) -> list[Point]:
    """One list of samples from consecutive legs (shared end points kept once)."""
    out: list[Point] = [legs[0][0]]
    for leg in legs:
        out.extend(leg[1:])
    return out


def shortcut(legs: Sequence[list[Point]],
             connect: Callable[[Point, Point, Sequence[list[Point]], float],
                               'list[Point] | None'],
             cost: Cost) -> list[list[Point]]:
    """
    Shortcut smoothing of a path given as legs between waypoints (Sec. IV, [42]).

    From each kept waypoint i, try the last waypoint, then halve the jump until ``connect``
    joins i to some j by a verified leg whose cost *along its samples* is lower than that of
    the legs it skips; without one, keep the original leg.  The cost between the end points is
    only a first filter: a straight segment in the constraint's parameters can cost far more
    than the distance between its ends (near a pole of the angles, say).  ``connect(a, b,
    skipped_legs, budget)`` sees the legs it would replace (e.g. to keep their clearance) and
    the cost along them, which the new leg must beat (it may give up early when it cannot).
    O(log n) attempts per kept waypoint.
    """
    waypoints = [leg[0] for leg in legs] + [legs[-1][-1]]
    prefix = np.concatenate([[0.0], np.cumsum([cost.along(np.array(leg)) for leg in legs])])
    out: list[list[Point]] = []
    i, n = 0, len(waypoints)
    while i < n - 1:
        nxt, leg = i + 1, legs[i]
        j = n - 1
        while j > i + 1:
            skipped = prefix[j] - prefix[i]
            if cost(waypoints[i], waypoints[j]) < skipped:
                samples = connect(waypoints[i], waypoints[j], legs[i:j], skipped)
                if samples is not None and cost.along(np.array(samples)) < skipped:
                    nxt, leg = j, samples
                    break
            j = i + (j - i) // 2
        out.append(leg)
        i = nxt
    return out
