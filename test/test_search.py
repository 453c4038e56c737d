"""
The best-first engine over the atlas (Sec. IV).

A*, Greedy Best-First and breadth-first, its statuses and limits, transition checks, and the
path construction of path.py.

Known answers: on the unit sphere the shortest path is the great circle, so A* paths must be
close to it; a manifold of two components has no path between them, and the search must prove
it by exhausting the start's component.
"""

from __future__ import annotations

import heapq
import time
import zlib

from analytic_manifolds import (AngleCircle, atlas_parameters, great_circle_angle, Hyperboloid,
                                Sphere, WavyTorus)
from cable_hexapod_planner.atlas.atlas import Atlas
from cable_hexapod_planner.planning import path as path_module
from cable_hexapod_planner.planning.costs import CheckedCost, Cost, EuclideanCost, GreatCircleCost
from cable_hexapod_planner.planning.kept_graph import EdgeCosts, kept_graph
from cable_hexapod_planner.planning.path import (atlas_path, chart_curve, densify, flatten,
                                                 segments, shortcut)
from cable_hexapod_planner.planning.search import (best_first_search, reaches_goal, SearchLimits,
                                                   SearchStatus, Strategy)
import numpy as np
import pytest

NORTH = np.array([0.0, 0.0, 1.0])
ALL = list(Strategy)


class ArcCost(Cost):
    """Great-circle distance on the unit sphere of any dimension."""

    name = 'arc'

    def __call__(self, xa, xb):
        return great_circle_angle(xa, xb)


ARC = ArcCost()
GREAT_CIRCLE = GreatCircleCost(lambda x: x, np.zeros(3), 1.0)


def on_sphere(angle, azimuth=0.9273):
    """Return the point at ``angle`` from the north pole (azimuth 0.9273: direction (0.6, 0.8))."""
    return np.array([np.sin(angle) * np.cos(azimuth), np.sin(angle) * np.sin(azimuth),
                     np.cos(angle)])


def search(manifold, start, goal, cost, strategy, r=0.3, limits=None, **params):
    params.setdefault('epsilon', r)
    atlas = Atlas(manifold, atlas_parameters(radius=r, **params))
    chart = atlas.add_chart(np.asarray(start, float))
    out = best_first_search(atlas, chart, np.asarray(goal, float), cost, strategy,
                            limits or SearchLimits(max_charts=5000))
    return atlas, chart, out


def waypoints(atlas, out, start, goal):
    return ([np.asarray(start, float)] + [atlas.charts[i].center for i in out.charts]
            + [np.asarray(goal, float)])


def chain_cost(atlas, out, start, goal, cost):
    pts = waypoints(atlas, out, start, goal)
    return sum(cost(a, b) for a, b in zip(pts[:-1], pts[1:]))


def assert_valid_chain(atlas, out, start, goal):
    assert out.status is SearchStatus.FOUND
    assert out.charts[0] == 0, 'the chain starts at the start chart'
    assert np.allclose(atlas.charts[0].center, start)
    for a, b in zip(out.charts[:-1], out.charts[1:]):
        assert b in atlas.charts[a].neighbours, 'consecutive charts of a path are neighbours'
    assert len(set(out.charts)) == len(out.charts)
    if out.reached_goal:
        assert reaches_goal(atlas, atlas.charts[out.charts[-1]], np.asarray(goal, float))


def graph_optimum(atlas, start_index, goal, cost):
    """
    Dijkstra on the atlas graph as it stands.

    Finds the cheapest start -> goal-reaching chart -> goal.
    """
    dist, heap, done, best = {start_index: 0.0}, [(0.0, start_index)], set(), np.inf
    while heap:
        d, i = heapq.heappop(heap)
        if i in done:
            continue
        done.add(i)
        c = atlas.charts[i]
        if reaches_goal(atlas, c, goal):
            best = min(best, d + cost(c.center, goal))
        for j in c.neighbours:
            nd = d + cost(c.center, atlas.charts[j].center)
            if nd < dist.get(j, np.inf):
                dist[j] = nd
                heapq.heappush(heap, (nd, j))
    return best


def sphere_spacing(delta):
    return lambda pts: np.linalg.norm(np.diff(pts, axis=0), axis=1) / delta


def polyline_arc_length(points):
    pts = np.asarray(points)
    return sum(great_circle_angle(a, b) for a, b in zip(pts[:-1], pts[1:]))


def one_by_one(connect):
    """Turn a connect that joins a to a single b (or gives None) into the shortcut's."""
    def connect_all(a, ends, skipped, budgets):
        for k, (b, legs, budget) in enumerate(zip(ends, skipped, budgets)):
            samples = connect(a, b, legs, budget)
            if samples is not None:
                yield k, samples
    return connect_all


def verified_sphere_connect(atlas, spacing):
    """
    Shortcut connection for the sphere: the manifold's interpolation, densified.

    Accepted only if it really ends at b, stays on M and every sample lies over a chart of the
    atlas.
    """
    m = atlas.manifold

    @one_by_one
    def connect(a, b, skipped, budget):
        samples = densify(segments(m, a[None], b[None]), 1, spacing)[0]
        if samples is None:
            return None
        if np.linalg.norm(samples[0] - a) > 1e-8 or np.linalg.norm(samples[-1] - b) > 1e-8:
            return None
        if np.max(np.abs(np.einsum('ij,ij->i', samples, samples) - 1.0)) > 1e-8:
            return None
        if any(atlas.chart_covering(x) is None for x in samples):
            return None
        return list(samples)

    return connect


# -- A* against the true geodesic ---------------------------------------------------------------

GEODESIC_CASES = [(r, angle) for r in (0.3, 0.15) for angle in (2.0, 2.5, 3.0)]


@pytest.fixture(scope='module')
def astar_runs():
    runs = {}
    for r, angle in GEODESIC_CASES:
        goal = on_sphere(angle)
        runs[(r, angle)] = (search(Sphere(2), NORTH, goal, GREAT_CIRCLE, Strategy.ASTAR, r=r),
                            goal)
    return runs


@pytest.mark.parametrize('r,angle', GEODESIC_CASES)
def test_astar_path_is_a_valid_chain_with_the_reported_cost(astar_runs, r, angle):
    (atlas, _, out), goal = astar_runs[(r, angle)]
    assert_valid_chain(atlas, out, NORTH, goal)
    assert out.reached_goal
    assert out.cost == pytest.approx(chain_cost(atlas, out, NORTH, goal, GREAT_CIRCLE), rel=1e-12)
    assert out.cost >= angle - 1e-9                    # never shorter than the geodesic
    assert out.charts_expanded >= 1


@pytest.mark.parametrize('r,angle', GEODESIC_CASES)
def test_astar_is_optimal_on_the_graph_it_built(astar_runs, r, angle):
    """
    A* with a consistent heuristic returns the cheapest path of its graph.

    The graph grows during the search: a chart created next to charts that are already closed
    must get its g from them too, or A* returns a detour.
    """
    (atlas, _, out), goal = astar_runs[(r, angle)]
    best = graph_optimum(atlas, 0, goal, GREAT_CIRCLE)
    assert out.cost <= best + 1e-9, f'A* {out.cost:.4f} vs Dijkstra on the same atlas {best:.4f}'


@pytest.mark.parametrize('r,angle', GEODESIC_CASES)
def test_astar_path_length_is_close_to_the_geodesic(astar_runs, r, angle):
    """
    Graph paths through chart centres zigzag, so 5 % for the raw chart path.

    Even the optimum of the full atlas graph is about 2-4 % above the geodesic at these radii.
    """
    (atlas, _, out), goal = astar_runs[(r, angle)]
    length = chain_cost(atlas, out, NORTH, goal, GREAT_CIRCLE)
    assert length <= 1.05 * angle, f'A* path {length:.4f} = {length / angle:.4f} x geodesic'


@pytest.mark.parametrize('r,angle', GEODESIC_CASES)
def test_densified_and_shortcut_astar_path_is_within_3_percent_of_the_geodesic(astar_runs, r,
                                                                               angle):
    (atlas, _, out), goal = astar_runs[(r, angle)]
    delta = 0.02
    spacing = sphere_spacing(delta)
    legs, bad = atlas_path(atlas, out.charts, NORTH, goal, spacing)
    assert legs is not None and bad == -1
    dense = flatten(legs)
    # the dense path runs through the centres along great circles: same length as the chain
    assert polyline_arc_length(dense) == pytest.approx(
        chain_cost(atlas, out, NORTH, goal, GREAT_CIRCLE), rel=1e-6)
    smooth = shortcut(legs, verified_sphere_connect(atlas, spacing), GREAT_CIRCLE)
    points = flatten(smooth)
    assert np.allclose(points[0], NORTH) and np.allclose(points[-1], goal, atol=1e-9)
    assert np.all(spacing(np.array(points)) <= 1.0 + 1e-9)
    assert polyline_arc_length(points) <= 1.03 * angle


@pytest.mark.parametrize('k', [3, 4])
def test_astar_on_higher_spheres_is_close_to_the_geodesic(k):
    m = Sphere(k)
    start = np.zeros(k + 1)
    start[-1] = 1.0
    angle = 1.2
    goal = np.zeros(k + 1)
    goal[0], goal[-1] = np.sin(angle), np.cos(angle)
    atlas, _, out = search(m, start, goal, ARC, Strategy.ASTAR, r=0.3)
    assert_valid_chain(atlas, out, start, goal)
    assert angle - 1e-9 <= out.cost <= 1.1 * angle, f'{out.cost / angle:.3f} x geodesic'


# -- GBF and BFS ---------------------------------------------------------------------------------

@pytest.mark.parametrize('r,angle', [(0.3, 2.0), (0.3, 3.0), (0.15, 2.5)])
def test_gbf_and_bfs_find_paths_and_astar_is_no_costlier(astar_runs, r, angle):
    (a_atlas, _, a_out), goal = astar_runs[(r, angle)]
    for strategy in (Strategy.GBF, Strategy.BFS):
        atlas, _, out = search(Sphere(2), NORTH, goal, GREAT_CIRCLE, strategy, r=r)
        assert_valid_chain(atlas, out, NORTH, goal)
        assert out.reached_goal
        assert out.cost == pytest.approx(chain_cost(atlas, out, NORTH, goal, GREAT_CIRCLE),
                                         rel=1e-12)
        assert a_out.cost <= out.cost * 1.01
        if strategy is Strategy.GBF:
            assert len(atlas) < len(a_atlas), 'GBF charts less than A*'
            # on GBF's own graph, A* (no growth) is at least as good as GBF's path
            again = best_first_search(atlas, atlas.charts[0], goal, GREAT_CIRCLE, Strategy.ASTAR,
                                      SearchLimits(), grow=False)
            assert again.status is SearchStatus.FOUND
            assert again.cost <= out.cost + 1e-9


@pytest.mark.parametrize('k', [4, 5, 6])
def test_gbf_finds_paths_on_spheres_of_dimension_4_to_6(k):
    m = Sphere(k)
    start = np.zeros(k + 1)
    start[-1] = 1.0
    goal = np.zeros(k + 1)
    goal[0], goal[1], goal[-1] = 0.6 * np.sin(1.2), 0.8 * np.sin(1.2), np.cos(1.2)
    atlas, _, out = search(m, start, goal, ARC, Strategy.GBF, r=0.3)
    assert_valid_chain(atlas, out, start, goal)
    assert out.reached_goal and out.cost >= 1.2 - 1e-9
    assert len(atlas) < 100


def test_search_takes_the_short_way_across_a_periodic_wrap():
    m = WavyTorus()
    start, goal = m.point(3.0, 0.2), m.point(-3.0, 0.2)   # 0.28 apart across a = +-pi
    cost = EuclideanCost(lambda x: x, m.difference)
    for strategy in ALL:
        atlas, _, out = search(m, start, goal, cost, strategy, r=0.3)
        assert_valid_chain(atlas, out, start, goal)
        assert out.cost < 0.5, f'{strategy}: went the long way ({out.cost:.3f})'


def test_search_on_the_periodic_angle_circle_crosses_the_wrap():
    m = AngleCircle()
    start = np.array([2.6, np.cos(2.6)])
    goal = np.array([-2.6, np.cos(-2.6)])                 # 1.08 rad apart across +-pi
    cost = EuclideanCost(lambda x: x, m.difference)
    atlas, _, out = search(m, start, goal, cost, Strategy.ASTAR, r=0.3)
    assert out.status is SearchStatus.FOUND, out.message
    assert_valid_chain(atlas, out, start, goal)
    assert out.cost < 1.5


# -- kept atlas ----------------------------------------------------------------------------------

def test_a_query_in_a_kept_atlas_creates_no_chart():
    atlas, _, first = search(Sphere(2), NORTH, on_sphere(2.5), GREAT_CIRCLE, Strategy.ASTAR)
    assert first.status is SearchStatus.FOUND
    n = len(atlas)
    # a goal covered by the kept atlas, from another chart
    target = atlas.charts[first.charts[-1]].center
    start = atlas.charts[first.charts[1]]
    for strategy in ALL:
        out = best_first_search(atlas, start, target, GREAT_CIRCLE, strategy, SearchLimits(),
                                grow=False)
        assert out.status is SearchStatus.FOUND
        assert len(atlas) == n
    # a goal outside the kept atlas is "not connected", still without growth
    out = best_first_search(atlas, start, -NORTH, GREAT_CIRCLE, Strategy.ASTAR, SearchLimits(),
                            grow=False)
    assert out.status is SearchStatus.NO_PATH and 'kept atlas' in out.message
    assert len(atlas) == n


# -- limits and statuses ------------------------------------------------------------------------

@pytest.mark.parametrize('strategy', ALL)
def test_goal_tolerance_ends_the_search_early(strategy):
    goal = on_sphere(2.5)
    exact_atlas, _, exact = search(Sphere(2), NORTH, goal, GREAT_CIRCLE, strategy)
    tol = 0.6
    atlas, _, out = search(Sphere(2), NORTH, goal, GREAT_CIRCLE, strategy,
                           limits=SearchLimits(goal_tolerance=tol))
    assert out.status is SearchStatus.FOUND
    assert out.reached_goal is False                  # ended at a chart near the goal
    assert GREAT_CIRCLE(atlas.charts[out.charts[-1]].center, goal) <= tol
    assert out.charts_expanded < exact.charts_expanded
    assert len(atlas) < len(exact_atlas)
    assert out.cost < exact.cost


def test_goal_tolerance_reaches_a_goal_off_the_manifold():
    goal = 1.05 * on_sphere(1.5)                      # not on M: unreachable exactly
    atlas, _, out = search(Sphere(2), NORTH, goal, GREAT_CIRCLE, Strategy.ASTAR,
                           limits=SearchLimits(goal_tolerance=0.2))
    assert out.status is SearchStatus.FOUND and out.reached_goal is False
    assert GREAT_CIRCLE(atlas.charts[out.charts[-1]].center, goal) <= 0.2


@pytest.mark.parametrize('strategy', ALL)
def test_budget_exceeded_when_max_charts_is_small(strategy):
    atlas, _, out = search(Sphere(2), NORTH, -NORTH, GREAT_CIRCLE, strategy,
                           limits=SearchLimits(max_charts=10))
    assert out.status is SearchStatus.BUDGET_EXCEEDED
    assert '10' in out.message and out.charts == [] and not np.isfinite(out.cost)
    assert 10 < len(atlas) <= 10 + 12                 # at most one 2-D chart's expansion over


@pytest.mark.parametrize('strategy', ALL)
def test_timeout_when_the_deadline_has_passed(strategy):
    atlas, _, out = search(Sphere(2), NORTH, -NORTH, GREAT_CIRCLE, strategy,
                           limits=SearchLimits(deadline=time.monotonic() - 1.0))
    assert out.status is SearchStatus.TIMEOUT
    assert 'timeout' in out.message
    assert len(atlas) == 1 and out.charts_expanded == 0


def _cancel_after(calls, atlas_box):
    state = {'calls': 0, 'charts_at_cancel': None}

    def cancelled():
        state['calls'] += 1
        if state['calls'] >= calls:
            if state['charts_at_cancel'] is None:
                state['charts_at_cancel'] = len(atlas_box[0])
            return True
        return False

    return cancelled, state


@pytest.mark.parametrize('strategy', ALL)
@pytest.mark.parametrize('calls', [1, 5, 40])
def test_cancellation_stops_promptly(strategy, calls):
    m = Sphere(2)
    atlas = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.3))
    chart = atlas.add_chart(NORTH)
    cancelled, state = _cancel_after(calls, [atlas])
    off_manifold = np.array([0.0, 0.0, -2.0])            # never reached: only the cancel ends it
    out = best_first_search(atlas, chart, off_manifold, GREAT_CIRCLE, strategy,
                            SearchLimits(cancelled=cancelled))
    assert out.status is SearchStatus.CANCELLED
    assert 'cancel' in out.message
    assert len(atlas) <= state['charts_at_cancel'] + 1
    assert state['calls'] <= calls + 2


def test_cancellation_inside_a_six_dimensional_expansion_stops_promptly():
    """One 6-D chart expansion makes dozens of charts; the cancel flag is checked inside it."""
    m = Sphere(6)
    start = np.zeros(7)
    start[-1] = 1.0
    atlas = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.3))
    chart = atlas.add_chart(start)
    cancelled, state = _cancel_after(4, [atlas])
    out = best_first_search(atlas, chart, -start, ARC, Strategy.ASTAR,
                            SearchLimits(cancelled=cancelled))
    assert out.status is SearchStatus.CANCELLED
    assert len(atlas) <= state['charts_at_cancel'] + 1
    assert len(atlas) < 10


@pytest.mark.parametrize('strategy', ALL)
def test_no_path_between_the_two_sheets_of_a_hyperboloid(strategy):
    m = Hyperboloid(half_width=1.2, z_max=1.6)
    start, goal = Hyperboloid.point(0.1, 0.0, 1), Hyperboloid.point(-0.2, 0.1, -1)
    assert abs(m.F(goal)[0]) < 1e-12 and m.in_bounds(goal)
    atlas, _, out = search(m, start, goal, EuclideanCost(lambda x: x), strategy, r=0.3)
    assert out.status is SearchStatus.NO_PATH
    assert 'exhausted' in out.message
    assert out.charts == [] and not np.isfinite(out.cost)
    assert all(c.expanded for c in atlas.charts)
    assert all(c.center[2] >= 1.0 for c in atlas.charts)
    assert len(atlas) > 50                                # the whole sheet was charted


def test_progress_is_reported_with_charts_and_a_decreasing_best_distance():
    reports = []
    _, _, out = search(Sphere(2), NORTH, on_sphere(2.5), GREAT_CIRCLE, Strategy.ASTAR,
                       limits=SearchLimits(progress=lambda n, h: reports.append((n, h)),
                                           progress_period=0.0))
    assert out.status is SearchStatus.FOUND and reports
    counts, dists = zip(*reports)
    assert all(a <= b for a, b in zip(counts[:-1], counts[1:]))
    assert all(a >= b for a, b in zip(dists[:-1], dists[1:]))
    assert dists[0] == pytest.approx(2.5)


# -- transition checks (infinite costs) ---------------------------------------------------------

def no_equator(xa, xb):
    """Forbid any transition touching the band |z| < 0.1 or crossing the equator."""
    return min(abs(xa[2]), abs(xb[2])) > 0.1 and xa[2] * xb[2] > 0


def wall(xa, xb):
    """
    Refuse transitions through a wall along y = 0 above z = -0.5.

    No transition may touch |y| < 0.1 or cross y = 0 there.
    """
    if max(xa[2], xb[2]) <= -0.5:
        return True
    return abs(xa[1]) >= 0.1 and abs(xb[1]) >= 0.1 and xa[1] * xb[1] > 0


@pytest.mark.parametrize('strategy', ALL)
def test_a_separating_forbidden_band_gives_no_path(strategy):
    cost = CheckedCost(GREAT_CIRCLE, no_equator)
    _, _, out = search(Sphere(2), NORTH, -NORTH, cost, strategy)
    assert out.status is SearchStatus.NO_PATH and 'exhausted' in out.message
    # without the check the same query has a path
    _, _, free = search(Sphere(2), NORTH, -NORTH, GREAT_CIRCLE, strategy)
    assert free.status is SearchStatus.FOUND


@pytest.mark.parametrize('strategy', ALL)
def test_path_goes_around_a_forbidden_wall(strategy):
    start = np.array([0.3, -0.9, 0.3]) / np.linalg.norm([0.3, -0.9, 0.3])
    goal = np.array([0.3, 0.9, 0.3]) / np.linalg.norm([0.3, 0.9, 0.3])
    checked = CheckedCost(GREAT_CIRCLE, wall)
    atlas, _, out = search(Sphere(2), start, goal, checked, strategy)
    assert_valid_chain(atlas, out, start, goal)
    pts = waypoints(atlas, out, start, goal)
    for a, b in zip(pts[:-1], pts[1:]):
        assert wall(a, b), 'a forbidden transition is on the path'
    assert min(p[2] for p in pts) <= -0.5
    assert out.cost > GREAT_CIRCLE(start, goal) + 0.5
    assert np.isfinite(out.cost)
    assert checked.heuristic(start, goal) == pytest.approx(GREAT_CIRCLE(start, goal))


# -- strategies ---------------------------------------------------------------------------------

def test_strategy_parse_accepts_names_and_members():
    assert Strategy.parse('astar') is Strategy.ASTAR
    assert Strategy.parse('gbf') is Strategy.GBF
    assert Strategy.parse('bfs') is Strategy.BFS
    assert Strategy.parse(Strategy.GBF) is Strategy.GBF


@pytest.mark.parametrize('name', ['dijkstra', 'A*', '', 'ASTAR '])
def test_strategy_parse_rejects_unknown_names_listing_the_choices(name):
    with pytest.raises(ValueError) as err:
        Strategy.parse(name)
    msg = str(err.value)
    assert repr(name) in msg
    for choice in ('astar', 'gbf', 'bfs'):
        assert choice in msg


def test_search_rejects_an_unknown_strategy():
    atlas = Atlas(Sphere(2), atlas_parameters(radius=0.3, epsilon=0.3))
    chart = atlas.add_chart(NORTH)
    with pytest.raises(ValueError, match='astar, gbf, bfs'):
        best_first_search(atlas, chart, -NORTH, GREAT_CIRCLE, 'rrt', SearchLimits())


def test_reaches_goal_needs_a_goal_on_the_manifold_over_the_ball():
    atlas = Atlas(Sphere(2), atlas_parameters(radius=0.3, epsilon=0.3))
    chart = atlas.add_chart(NORTH)
    assert reaches_goal(atlas, chart, on_sphere(0.2))
    assert not reaches_goal(atlas, chart, on_sphere(0.5))          # beyond the ball
    assert not reaches_goal(atlas, chart, 1.02 * on_sphere(0.1))   # off M, though over the ball


# -- path.py ------------------------------------------------------------------------------------

def _arc(a, b):
    """Great-circle arc a -> b at constant speed (a point at every t)."""
    theta = great_circle_angle(a, b)

    def curve(ts):
        ts = np.asarray(ts)[:, None]
        return (np.sin((1 - ts) * theta) * a + np.sin(ts * theta) * b) / np.sin(theta)
    return curve


def _curves(*arcs):
    """Curves for densify: arcs[k] at the rows of curve k, every point on side 1."""
    def curves(which, ts):
        out = np.full((len(ts), 3), np.nan)
        for k, arc in enumerate(arcs):
            rows = which == k
            out[rows] = arc(ts[rows])
        return out, np.ones(len(ts), dtype=int)
    return curves


@pytest.mark.parametrize('delta', [0.3, 0.05, 0.011])
def test_densify_keeps_every_consecutive_pair_within_the_spacing(delta):
    a, b = NORTH, on_sphere(2.0)
    # a curve with very uneven speed: t -> arc(t^4)
    for curve in (_arc(a, b), lambda ts, c=_arc(a, b): c(np.asarray(ts) ** 4)):
        [pts] = densify(_curves(curve), 1, sphere_spacing(delta))
        assert pts is not None
        assert np.allclose(pts[0], a) and np.allclose(pts[-1], b)
        steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        assert steps.max() <= delta * (1 + 1e-12)
        # samples are in the order of t: the angle from a never decreases
        ang = np.array([great_circle_angle(a, p) for p in pts])
        assert np.all(np.diff(ang) >= -1e-12)


def test_densify_draws_many_curves_in_one_call_each_as_if_alone():
    arcs = [_arc(NORTH, on_sphere(2.0)), _arc(on_sphere(0.5, 1.0), on_sphere(2.5, -1.0)),
            lambda ts, c=_arc(NORTH, on_sphere(1.0, 2.0)): c(np.asarray(ts) ** 3)]
    calls = []

    def counted(which, ts):
        calls.append(len(ts))
        return _curves(*arcs)(which, ts)
    together = densify(counted, len(arcs), sphere_spacing(0.02))
    assert len(calls) <= 3 + 18      # the ends, the grids, then one call per round
    for arc, pts in zip(arcs, together):
        [alone] = densify(_curves(arc), 1, sphere_spacing(0.02))
        assert np.array_equal(pts, alone)


def test_densify_with_known_ends_draws_the_same_samples_with_one_call_fewer():
    arcs = [_arc(NORTH, on_sphere(2.0)), lambda ts, c=_arc(NORTH, on_sphere(1.0, 2.0)):
            c(np.asarray(ts) ** 3)]
    ends = (np.array([arc(np.zeros(1))[0] for arc in arcs]),
            np.array([arc(np.ones(1))[0] for arc in arcs]))
    calls = {False: [], True: []}
    drawn = {}
    for known in calls:
        def counted(which, ts, known=known):
            calls[known].append(len(ts))
            return _curves(*arcs)(which, ts)
        drawn[known] = densify(counted, len(arcs), sphere_spacing(0.02),
                               ends=ends if known else None)
    assert len(calls[True]) == len(calls[False]) - 1
    assert calls[False][0] == 2 * len(arcs) and calls[True] == calls[False][1:]
    for alone, given in zip(drawn[False], drawn[True]):
        assert np.array_equal(alone, given)

    def no_goal(which, ts):          # known ends do not vouch for the curve: t = 1 has no point
        points, side = _curves(*arcs)(which, ts)
        return points, np.where((which == 1) & (ts == 1.0), 0, side)
    first, second = densify(no_goal, 2, sphere_spacing(0.02), ends=ends)
    assert np.array_equal(first, drawn[False][0]) and second is None


def test_densify_refuses_a_curve_without_a_point_or_that_changes_side():
    arcs = _curves(lambda ts, c=_arc(NORTH, on_sphere(2.0)): c(np.asarray(ts) ** 4),
                   _arc(NORTH, on_sphere(1.0, 1.0)))
    assert densify(lambda which, ts: (np.full((len(ts), 3), np.nan), np.zeros(len(ts), int)),
                   1, sphere_spacing(0.1)) == [None]
    calls = {'n': 0}

    def fails_later(which, ts):      # curve 0 has no point at the first inserted midpoints
        calls['n'] += 1
        points, side = arcs(which, ts)
        return points, np.where((which == 0) & (calls['n'] > 2), 0, side)
    first, second = densify(fails_later, 2, sphere_spacing(0.1))
    assert first is None and second is not None

    def flips(which, ts):            # curve 1 crosses to the other side after t = 0.5
        points, side = arcs(which, ts)
        return points, np.where((which == 1) & (ts > 0.5), -1, side)
    first, second = densify(flips, 2, sphere_spacing(0.1))
    assert first is not None and second is None


def test_chart_curve_maps_the_tangent_segment_onto_the_manifold():
    m = Sphere(2)
    atlas = Atlas(m, atlas_parameters(radius=0.3, epsilon=0.3))
    chart = atlas.add_chart(NORTH)
    a, b = on_sphere(0.2, 0.0), on_sphere(0.25, 2.0)
    curve = chart_curve(atlas, chart, a, b)
    ts = np.linspace(0, 1, 11)
    pts, side = curve(np.zeros(11, int), ts)
    assert np.all(side == 1)
    assert np.array_equal(pts[0], a) and np.array_equal(pts[-1], b)
    assert np.allclose(np.einsum('ij,ij->i', pts, pts), 1.0, atol=1e-9)
    us = np.array([chart.phi(m, p) for p in pts])
    assert np.allclose(us, np.linspace(chart.phi(m, a), chart.phi(m, b), 11), atol=1e-9)
    # a segment whose middle has no point of M over it (|u| > 1): not a point, not garbage
    beyond = chart_curve(atlas, chart, a, np.array([2.5, 0.0, 1.0]))
    assert beyond(np.zeros(3, int), np.array([0.0, 0.5, 1.0]))[1].tolist() == [1, 0, 1]
    assert densify(beyond, 1, sphere_spacing(0.05)) == [None]


def test_atlas_path_legs_start_and_end_at_the_right_points_and_chain(astar_runs):
    (atlas, _, out), goal = astar_runs[(0.3, 2.5)]
    delta = 0.03
    legs, _ = atlas_path(atlas, out.charts, NORTH, goal, sphere_spacing(delta))
    assert legs is not None and len(legs) == len(out.charts) + 1
    ends = waypoints(atlas, out, NORTH, goal)
    for i, leg in enumerate(legs):
        assert np.allclose(leg[0], ends[i], atol=1e-9), f'leg {i} starts elsewhere'
        assert np.allclose(leg[-1], ends[i + 1], atol=1e-9), f'leg {i} ends elsewhere'
        pts = np.array(leg)
        assert np.allclose(np.einsum('ij,ij->i', pts, pts), 1.0, atol=1e-9)
        assert np.all(sphere_spacing(delta)(pts) <= 1.0 + 1e-12)
    for prev, nxt in zip(legs[:-1], legs[1:]):
        assert np.linalg.norm(prev[-1] - nxt[0]) < 1e-9
    flat = flatten(legs)
    assert len(flat) == sum(len(leg) for leg in legs) - (len(legs) - 1)
    assert np.all(sphere_spacing(delta)(np.array(flat)) <= 1.0 + 1e-9)


def test_manifold_interpolate_never_returns_a_wrong_end_point():
    """
    interpolate(xa, xb, 1) must be xb or None.

    On the sphere, psi_a(phi_a(xb)) for xb in the far hemisphere converges to the mirror image
    of xb (same tangent coordinates, near sheet).
    """
    m = Sphere(2)
    for angle in (0.5, 1.2, 2.0, 2.5):
        xb = on_sphere(angle, 0.3)
        end = m.interpolate(NORTH, xb, 1.0)
        assert end is None or np.linalg.norm(end - xb) < 1e-8, f'angle {angle}: ended at {end}'


def _path_cost(legs, cost):
    return sum(cost.along(np.array(leg)) for leg in legs)


def _assert_chained(legs, start, goal):
    assert np.allclose(legs[0][0], start) and np.allclose(legs[-1][-1], goal)
    for prev, nxt in zip(legs[:-1], legs[1:]):
        assert np.linalg.norm(prev[-1] - nxt[0]) < 1e-9


@pytest.mark.parametrize('accept', ['always', 'never', 'random', 'short_only'])
def test_shortcut_never_increases_the_cost_and_keeps_legs_chained(astar_runs, accept):
    (atlas, _, out), goal = astar_runs[(0.15, 3.0)]
    spacing = sphere_spacing(0.05)
    legs, _ = atlas_path(atlas, out.charts, NORTH, goal, spacing)
    good = verified_sphere_connect(atlas, spacing)
    rng = np.random.default_rng(0)
    tried = []

    @one_by_one
    def connect(a, b, skipped, budget):
        tried.append((a, b))
        assert np.allclose(skipped[0][0], a) and np.allclose(skipped[-1][-1], b)
        assert budget == pytest.approx(_path_cost(skipped, GREAT_CIRCLE), rel=1e-12)
        if accept == 'never':
            return None
        if accept == 'random' and rng.uniform() < 0.7:
            return None
        if accept == 'short_only' and great_circle_angle(a, b) > 0.6:
            return None
        return next((samples for _, samples in good(a, [b], [skipped], [budget])), None)

    smooth = shortcut(legs, connect, GREAT_CIRCLE)
    _assert_chained(smooth, NORTH, goal)
    before = _path_cost(legs, GREAT_CIRCLE)
    after = _path_cost(smooth, GREAT_CIRCLE)
    assert after <= before + 1e-12
    assert polyline_arc_length(flatten(smooth)) <= polyline_arc_length(flatten(legs)) + 1e-9
    if accept == 'never':
        assert len(smooth) == len(legs)
        assert all(s is l for s, l in zip(smooth, legs))
    else:
        assert after < before
    assert tried
    # every kept waypoint is one of the original waypoints, in order
    original = [leg[0] for leg in legs] + [legs[-1][-1]]
    kept = [leg[0] for leg in smooth] + [smooth[-1][-1]]
    idx = [min(range(len(original)), key=lambda j: np.linalg.norm(original[j] - p)) for p in kept]
    assert idx == sorted(idx) and idx[0] == 0 and idx[-1] == len(original) - 1


def test_shortcut_screens_its_candidates_in_blocks_and_connects_none_it_rules_out(
        astar_runs, monkeypatch):
    """One screen call per SCREEN_BLOCK waypoints; a candidate it rules out is never tried."""
    monkeypatch.setattr(path_module, 'SCREEN_BLOCK', 4)
    (atlas, _, out), goal = astar_runs[(0.15, 3.0)]
    spacing = sphere_spacing(0.05)
    legs, _ = atlas_path(atlas, out.charts, NORTH, goal, spacing)
    good = verified_sphere_connect(atlas, spacing)
    screened, ruled_out, tried = [], set(), []

    def connect(a, ends, skipped, budgets):
        tried.extend((a.tobytes(), b.tobytes()) for b in ends)
        return good(a, ends, skipped, budgets)

    def screen(starts, ends, budgets):
        assert starts.shape == ends.shape and len(budgets) == len(starts)
        pairs = [(a.tobytes(), b.tobytes()) for a, b in zip(starts, ends)]
        keep = np.array([zlib.crc32(a + b) % 2 == 0 for a, b in pairs])  # one verdict a pair
        screened.append(len(starts))
        ruled_out.update(pair for pair, k in zip(pairs, keep) if not k)
        return keep

    smooth = shortcut(legs, connect, GREAT_CIRCLE, screen)
    assert len(legs) > 8 and 1 < len(screened) <= -(-len(legs) // 4)
    assert ruled_out and tried and not ruled_out & set(tried)
    _assert_chained(smooth, NORTH, goal)
    assert _path_cost(smooth, GREAT_CIRCLE) <= _path_cost(legs, GREAT_CIRCLE) + 1e-12
    # a screen that rules nothing out changes nothing
    everything = shortcut(legs, good, GREAT_CIRCLE, lambda a, b, c: np.ones(len(a), bool))
    plain = shortcut(legs, good, GREAT_CIRCLE)
    assert len(everything) == len(plain)
    assert all(np.array_equal(u, v) for x, y in zip(everything, plain) for u, v in zip(x, y))


def test_forbidden_transitions_are_never_taken_and_the_search_goes_round_them():
    """
    Go round a transition the cost does not allow, and reach no goal whose every leg is banned.

    The one mechanism of forbidden transitions (collisions, undrawable legs): ``allowed``.
    """
    goal = on_sphere(2.0)
    atlas, start, out = search(Sphere(2), NORTH, goal, GREAT_CIRCLE, Strategy.ASTAR)
    assert out.status is SearchStatus.FOUND and len(out.charts) > 2
    first = (out.charts[0], out.charts[1])
    a, b = (atlas.charts[i].center for i in first)
    banned = CheckedCost(GREAT_CIRCLE, lambda xa, xb: not (np.array_equal(xa, a)
                                                           and np.array_equal(xb, b)))
    again = best_first_search(atlas, start, goal, banned, Strategy.ASTAR,
                              SearchLimits(max_charts=5000))
    assert again.status is SearchStatus.FOUND
    assert first not in set(zip(again.charts[:-1], again.charts[1:]))
    assert again.cost >= out.cost - 1e-12
    # every way into the goal forbidden: nothing reaches it
    no_goal = CheckedCost(GREAT_CIRCLE, lambda xa, xb: not np.array_equal(xb, goal))
    none = best_first_search(atlas, start, goal, no_goal, Strategy.ASTAR,
                             SearchLimits(max_charts=len(atlas)), grow=False)
    assert none.status is SearchStatus.NO_PATH


def hashed_ban(xa, xb):
    """Forbid about a third of the transitions, the same both ways (a hash of the two points)."""
    ka, kb = sorted((xa.tobytes(), xb.tobytes()))
    return zlib.crc32(ka + kb) % 3 != 0


def test_edges_are_checked_lazily_and_astar_stays_optimal_over_the_allowed_ones():
    """
    Check only the edges charts are settled over, each once, and stay optimal.

    A* returns the cheapest path over the allowed edges of the graph it built (Dijkstra, every
    edge checked first).
    """
    asked = []

    def counted(xa, xb):
        asked.append((xa.tobytes(), xb.tobytes()))
        return hashed_ban(xa, xb)

    goal = on_sphere(2.5)
    atlas, _, out = search(Sphere(2), NORTH, goal, CheckedCost(GREAT_CIRCLE, counted),
                           Strategy.ASTAR, r=0.15)
    assert out.status is SearchStatus.FOUND
    pts = waypoints(atlas, out, NORTH, goal)
    assert all(hashed_ban(a, b) for a, b in zip(pts[1:-1], pts[2:]))
    best = graph_optimum(atlas, 0, goal, CheckedCost(GREAT_CIRCLE, hashed_ban))
    assert out.cost == pytest.approx(best, rel=1e-12), (out.cost, best)
    edges = sum(len(c.neighbours) for c in atlas.charts)
    assert len(set(asked)) == len(asked) < edges / 3, (len(asked), edges)


@pytest.mark.parametrize('strategy', ALL)
def test_no_strategy_settles_a_chart_over_a_forbidden_edge(strategy):
    goal = on_sphere(2.5)
    atlas, _, out = search(Sphere(2), NORTH, goal, CheckedCost(GREAT_CIRCLE, hashed_ban),
                           strategy, r=0.15)
    assert out.status is SearchStatus.FOUND
    assert_valid_chain(atlas, out, NORTH, goal)
    pts = waypoints(atlas, out, NORTH, goal)
    assert all(hashed_ban(a, b) for a, b in zip(pts[1:-1], pts[2:]))
    assert out.cost == pytest.approx(chain_cost(atlas, out, NORTH, goal, GREAT_CIRCLE), rel=1e-12)


def test_cost_along_a_curve_is_the_sum_over_its_samples():
    rng = np.random.default_rng(7)
    points = rng.normal(size=(40, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    loop = sum(GREAT_CIRCLE(a, b) for a, b in zip(points[:-1], points[1:]))
    assert GREAT_CIRCLE.along(points) == pytest.approx(loop, rel=1e-12)
    assert ARC.along(points) == pytest.approx(loop, rel=1e-9)
    euclid = EuclideanCost(lambda x: x)
    assert euclid.along(points) == pytest.approx(
        np.linalg.norm(np.diff(points, axis=0), axis=1).sum(), rel=1e-12)


@pytest.mark.parametrize('cost', [GREAT_CIRCLE, ARC, EuclideanCost(lambda x: x)],
                         ids=['rows', 'generic', 'euclidean'])
def test_costs_along_several_curves_are_each_curves_own_to_the_last_bit(cost):
    """One call for many curves (the smoothing's legs) rounds as a call per curve does."""
    rng = np.random.default_rng(8)
    points = rng.normal(size=(300, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    cuts = np.sort(rng.choice(np.arange(1, 300), 25, replace=False))
    curves = [c for c in np.split(points, cuts) if len(c)] + [points[:1]]  # and one point
    got = cost.along_each(curves)
    assert got.tolist() == [cost.along(c) for c in curves] and got[-1] == 0.0


# -- the compiled search of a kept atlas ---------------------------------------------------------

@pytest.fixture(scope='module')
def covered_sphere():
    """Return a sphere charted whole and the cost of every edge (a third of them forbidden)."""
    atlas = Atlas(Sphere(2), atlas_parameters(radius=0.25, epsilon=0.25))
    start = atlas.add_chart(NORTH)
    cover = best_first_search(atlas, start, None, GREAT_CIRCLE, Strategy.BFS,
                              SearchLimits(max_charts=5000))
    assert cover.status is SearchStatus.NO_PATH          # the component exhausted
    costs = {(c.index, j): (GREAT_CIRCLE(c.center, atlas.charts[j].center)
                            if hashed_ban(c.center, atlas.charts[j].center) else np.inf)
             for c in atlas.charts for j in c.neighbours}
    return atlas, costs


def _same_outcome(a, b):
    assert (a.status, a.charts, a.reached_goal, a.charts_expanded) == (
        b.status, b.charts, b.reached_goal, b.charts_expanded)
    assert a.cost == b.cost and a.best_heuristic == b.best_heuristic    # to the last bit


@pytest.mark.parametrize('tolerance', [0.0, 0.3])
def test_the_compiled_kept_search_gives_the_python_search_to_the_last_bit(covered_sphere,
                                                                          tolerance):
    """
    A* over a kept atlas whose edges all have costs: EdgeCosts takes the compiled loop.

    The same charts, cost and best heuristic as the Python loop (a plain dict memo), for goals
    on the sphere (over a chart or not), a goal off it (no path) and forbidden edges.
    """
    atlas, costs = covered_sphere
    memo = EdgeCosts(costs)
    assert kept_graph(atlas, memo) is not None
    rng = np.random.default_rng(3)
    limits = SearchLimits(goal_tolerance=tolerance)
    found = near = 0
    for k in range(40):
        start = atlas.charts[int(rng.integers(len(atlas)))]
        goal = rng.normal(size=3)
        goal = goal / np.linalg.norm(goal) * (1.0 if k % 10 else 1.2)   # every 10th off M
        compiled = best_first_search(atlas, start, goal, GREAT_CIRCLE, Strategy.ASTAR, limits,
                                     grow=False, edge_costs=memo)
        python = best_first_search(atlas, start, goal, GREAT_CIRCLE, Strategy.ASTAR, limits,
                                   grow=False, edge_costs=dict(costs))
        _same_outcome(compiled, python)
        found += compiled.status is SearchStatus.FOUND
        near += compiled.status is SearchStatus.FOUND and not compiled.reached_goal
    # without a tolerance the goals off M have no path; with one they end near the goal
    assert (found, near) == (36, 0) if tolerance == 0.0 else found == 40 and near >= 4


def test_the_kept_graph_follows_the_memo_and_the_atlas(covered_sphere):
    """A write to the memo rebuilds the graph; an edge without a cost leaves the Python loop."""
    atlas, costs = covered_sphere
    memo = EdgeCosts(costs)
    start, goal = atlas.charts[0], on_sphere(2.5)
    first = best_first_search(atlas, start, goal, GREAT_CIRCLE, Strategy.ASTAR, SearchLimits(),
                              grow=False, edge_costs=memo)
    assert first.status is SearchStatus.FOUND and len(first.charts) > 2
    graph = kept_graph(atlas, memo)
    assert kept_graph(atlas, memo) is graph                      # kept while nothing changed
    a, b = first.charts[0], first.charts[1]
    memo[a, b] = np.inf                                          # the planner forbids a leg
    assert kept_graph(atlas, memo) is not graph
    again = best_first_search(atlas, start, goal, GREAT_CIRCLE, Strategy.ASTAR, SearchLimits(),
                              grow=False, edge_costs=memo)
    changed = dict(costs)
    changed[a, b] = np.inf
    _same_outcome(again, best_first_search(atlas, start, goal, GREAT_CIRCLE, Strategy.ASTAR,
                                           SearchLimits(), grow=False, edge_costs=changed))
    assert (a, b) not in set(zip(again.charts[:-1], again.charts[1:]))
    del memo[a, b]                                               # an edge not checked yet
    assert kept_graph(atlas, memo) is None
