"""
From a chart sequence to a continuous, densely sampled path on M, and shortcut smoothing.

Between consecutive chart centres x_a, x_b the path is the manifold's own interpolation or,
where that leaves M, psi_a(t phi_a(x_b)), t in [0, 1]: the chart at x_a maps the straight
tangent segment onto M (Sec. IV: "continuous paths from a chart centre to a neighbouring one").
Intervals are bisected until every pair of consecutive samples passes the caller's spacing
test, so the step delta is guaranteed, not hoped for.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence

import numpy as np

from .costs import Cost
from ..atlas.atlas import Atlas
from ..atlas.chart import Chart
from ..manifold.manifold import Manifold

Point = np.ndarray
#: many curves at once: rows (which curve k, t in [0, 1]) -> the points (rows) and their sides,
#: non-zero where the point exists and 0 where it does not (its row is then not a point); the
#: points of one curve must all lie on one side (e.g. of a singular set) for it to be drawn
Curves = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
#: step ratios of consecutive rows of an array of points: <= 1 when they are close enough
Spacing = Callable[[np.ndarray], np.ndarray]
#: connect(a, ends, skipped, budgets): the legs it can join from a to ends[k], in the order of
#: the candidates, as (k, samples); skipped[k] the legs each would replace, budgets[k] their cost
Connect = Callable[[Point, list[Point], list[Sequence[list[Point]]], list[float]],
                   Iterable[tuple[int, list[Point]]]]
#: screen(starts, ends, budgets): for candidate legs from rows of starts to rows of ends, False
#: where the leg cannot beat its budget (a lower bound of its cost proves it), in one call
Screen = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
#: waypoints whose candidates are screened in one call
SCREEN_BLOCK = 16


def densify(curves: Curves, count: int, spacing: Spacing, max_rounds: int = 18,
            ends: tuple[np.ndarray, np.ndarray] | None = None) -> list[np.ndarray | None]:
    """
    Return samples (N, n) of each of ``count`` curves, so dense that consecutive rows pass.

    ``spacing`` gives the step ratios (N - 1,) of consecutive rows, <= 1 is fine; t runs over
    [0, 1]; a curve that has no point somewhere or changes side is None.  Each curve starts
    from a uniform grid sized by its end points' spacing; then midpoints are inserted in every
    interval that still fails ``spacing``.  Every round evaluates all the curves in one call.
    ``ends``, the points (count, n) of the curves at t = 0 and at t = 1, spares the call that
    finds them when the caller knows them: they only size the grids (every point of a curve,
    its ends included, is still evaluated and must lie on one side).
    """
    if count == 0:
        return []
    if ends is None:
        ends, side = curves(np.repeat(np.arange(count), 2), np.tile([0.0, 1.0], count))
        exists = side[::2] * side[1::2] > 0
    else:
        ends, exists = np.stack(ends, axis=1).reshape(2 * count, -1), np.ones(count, dtype=bool)
    ratio = spacing(ends)[::2]
    sizes = np.where(exists, np.minimum(np.ceil(np.nan_to_num(ratio) * 1.25), 100_000),
                     0).astype(int) + 2
    which = np.repeat(np.arange(count), sizes)
    ts = np.arange(len(which)) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    ts = ts / np.repeat(sizes - 1, sizes)
    points, side = curves(which, ts)
    for _ in range(max_rounds + 1):
        first = np.cumsum(sizes) - sizes
        drawn = ((np.minimum.reduceat(side, first) == np.maximum.reduceat(side, first))
                 & (side[first] != 0))
        bad = (spacing(points) > 1.0) & (which[:-1] == which[1:]) & drawn[which[:-1]]
        if not bad.any() or _ == max_rounds:
            break
        mids = 0.5 * (ts[:-1][bad] + ts[1:][bad])
        new, new_side = curves(which[:-1][bad], mids)
        which = np.concatenate([which, which[:-1][bad]])
        ts = np.concatenate([ts, mids])
        order = np.lexsort((ts, which))
        which, ts = which[order], ts[order]
        points = np.concatenate([points, new])[order]
        side = np.concatenate([side, new_side])[order]
        sizes = np.bincount(which, minlength=count)
    if bad.any():       # still too coarse after max_rounds
        drawn[which[:-1][bad]] = False
    ends_at = np.cumsum(sizes).tolist()
    return [points[stop - size:stop] if ok else None
            for stop, size, ok in zip(ends_at, sizes.tolist(), drawn.tolist())]


def segments(manifold: Manifold, xa: np.ndarray, xb: np.ndarray) -> Curves:
    """Return the manifold's own interpolation from each row of xa to the same row of xb."""
    return lambda which, ts: manifold.interpolate_rows(xa[which], xb[which], ts)


def chart_curve(atlas: Atlas, chart: Chart, start: Point, end: Point) -> Curves:
    """
    Map ts -> psi(phi(start) + t (phi(end) - phi(start))) in one chart (one curve).

    A point where Newton fails is not one (side 0).
    """
    m, p = atlas.manifold, atlas.params
    u0, u1 = chart.phi(m, start), chart.phi(m, end)

    def curve(which: np.ndarray, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = np.full((len(ts), len(start)), np.nan)
        side = np.ones(len(ts), dtype=int)
        for k, t in enumerate(ts):
            if t in (0.0, 1.0):
                out[k] = start if t == 0.0 else end
                continue
            proj = chart.psi(m, u0 + t * (u1 - u0), p.newton_tolerance, p.newton_max_iterations)
            if proj.converged:
                out[k] = m.normalize(proj.x)
            else:
                side[k] = 0
        return out, side

    return curve


def atlas_path(atlas: Atlas, chain: Sequence[int], start: Point, goal: Point, spacing: Spacing,
               accept: Callable[[np.ndarray], bool] = lambda samples: True,
               memo: dict[tuple[int, int], np.ndarray | None] | None = None,
               ) -> tuple[list[list[Point]] | None, int]:
    """
    Draw dense legs start -> centres of ``chain`` -> goal.

    Returns the legs (each starts where the previous one ended) and -1; or None and the index
    of the first leg that cannot be drawn (0: start to the first centre, len(chain): the last
    centre to the goal).  The legs are first drawn by the manifold's own interpolation, all in
    one vectorised densification; a leg that leaves M there, by the chart map
    psi_a(t phi_a(x_b)) of the chart it starts from.  A leg whose samples ``accept`` rejects
    (e.g. below the clearance the search promised) is not drawn.  ``memo`` keeps the legs
    between chart centres (the same for every query of one atlas, spacing and ``accept``), by
    their pair of charts.
    """
    charts = [atlas.charts[i] for i in chain]
    ends = [(charts[0], start, charts[0].center)]
    ends += [(a, a.center, b.center) for a, b in zip(charts[:-1], charts[1:])]
    ends.append((charts[-1], charts[-1].center, goal))
    keys = [(chain[k - 1], chain[k]) if 0 < k < len(chain) else None for k in range(len(ends))]
    memo = {} if memo is None else memo
    legs = [memo.get(key) for key in keys]
    todo = [k for k, key in enumerate(keys) if key not in memo]
    starts, stops = (np.array([ends[k][e] for k in todo]) for e in (1, 2))
    drawn = densify(segments(atlas.manifold, starts, stops), len(todo), spacing,
                    ends=(starts, stops))
    for k, samples in zip(todo, drawn):
        if samples is None:
            samples = densify(chart_curve(atlas, *ends[k]), 1, spacing)[0]
        if samples is not None and not accept(samples):
            samples = None
        if keys[k] is not None:
            memo[keys[k]] = samples
        legs[k] = samples
    bad = next((k for k, samples in enumerate(legs) if samples is None), -1)
    return (None, bad) if bad >= 0 else ([list(samples) for samples in legs], -1)


def flatten(legs: Sequence[Sequence[Point]]) -> list[Point]:
    """One list of samples from consecutive legs (shared end points kept once)."""
    out: list[Point] = [legs[0][0]]
    for leg in legs:
        out.extend(leg[1:])
    return out


def shortcut(legs: Sequence[list[Point]], connect: Connect, cost: Cost,
             screen: Screen | None = None) -> list[list[Point]]:
    """
    Shortcut smoothing of a path given as legs between waypoints (Sec. IV, [42]).

    From each kept waypoint i, try the last waypoint, then halve the jump, and join i to the
    first such j whose verified leg from ``connect`` costs *along its samples* less than the
    legs it skips; without one, keep the original leg.  The cost between the end points is
    only a first filter, and ``screen`` a second one: a straight segment in the constraint's
    parameters can cost far more than the distance between its ends (near a pole of the
    angles, say).  Both filter the candidates of SCREEN_BLOCK waypoints at a time in one call.
    ``connect`` is given the remaining candidates of one waypoint at once, with the legs each
    would replace (e.g. to keep their clearance) and the cost along them, which its leg must
    beat.  O(log n) candidates per waypoint.
    """
    waypoints = [leg[0] for leg in legs] + [legs[-1][-1]]
    prefix = np.concatenate([[0.0], np.cumsum(cost.along_each(legs))])
    kept: dict[int, list[int]] = {}
    out: list[list[Point]] = []
    i, n = 0, len(waypoints)
    while i < n - 1:
        if i not in kept:
            kept.update(_screened(waypoints, prefix, range(i, min(i + SCREEN_BLOCK, n - 1)),
                                  cost, screen))
        nxt, leg = i + 1, legs[i]
        js = kept[i]
        budgets = prefix[js] - prefix[i]
        for k, samples in connect(waypoints[i], [waypoints[j] for j in js],
                                  [legs[i:j] for j in js], budgets.tolist()):
            if cost.along(np.array(samples)) < budgets[k]:
                nxt, leg = js[k], samples
                break
        out.append(leg)
        i = nxt
    return out


def _screened(waypoints: list[Point], prefix: np.ndarray, starts: range, cost: Cost,
              screen: Screen | None) -> dict[int, list[int]]:
    """Return the shortcut candidates j of each waypoint i of ``starts`` that pass the filters."""
    n = len(waypoints)
    pairs = []
    for i in starts:
        j = n - 1
        while j > i + 1:
            pairs.append((i, j))
            j = i + (j - i) // 2
    kept: dict[int, list[int]] = {i: [] for i in starts}
    if not pairs:
        return kept
    i_s, j_s = np.array(pairs).T
    points = np.array(waypoints)
    budgets = prefix[j_s] - prefix[i_s]
    ok = cost.between(points[i_s], points[j_s]) < budgets
    if screen is not None and ok.any():
        ok[ok] = screen(points[i_s[ok]], points[j_s[ok]], budgets[ok])
    for i, j in zip(i_s[ok].tolist(), j_s[ok].tolist()):
        kept[i].append(j)
    return kept
