"""
One best-first engine over the charts of an atlas: A*, Greedy Best-First and breadth-first.

Sec. IV: A* orders charts by f = g + h, Greedy Best-First by f = h, breadth-first by the number
of transitions from the start (it charts the whole connected component when the goal is not in
it).  A* and breadth-first expand a popped chart completely (all its neighbours exist before its
edges are relaxed); Greedy Best-First grows one chart at a time, in the direction of the goal,
and puts the chart back while its boundary is still open, so it walks towards the goal and
backs up only when blocked.  All three end with "no path" only when every chart is closed.
Edges are checked lazily (Lazy A*): a chart is settled over its cheapest offer that the cost
allows, and only the edges charts are settled over are checked.
The goal is a virtual node, reached from a chart that covers it and connects to it on M.
Without a goal, the search charts the whole connected component of the start (``cover``).
Cancellation and the deadline are checked inside the loop, between chart expansions.
A* over a kept atlas whose every edge has its cost in an :class:`~.kept_graph.EdgeCosts` memo
(no chart to make, no edge to check: a query between charted poses) runs as one compiled loop
(:mod:`.kept_graph`) with the same answer.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
import heapq
import itertools
import math
import time

import numpy as np

from .costs import Cost
from .kept_graph import (ASK, astar, AstarState, EdgeCosts, EXHAUSTED, kept_graph, KeptGraph,
                         LEG, NO_LEG, UNKNOWN, WITHIN_TOLERANCE)
from ..atlas.atlas import Atlas, AtlasInterrupted
from ..atlas.chart import Chart
from ..settings import row

GOAL = -1


class _StrategyKind(str, Enum):
    """Base of :data:`Strategy`: the names are the choices of the row planner.strategy."""

    @classmethod
    def parse(cls, name: 'str | Strategy') -> 'Strategy':
        """Return the strategy of that name; ValueError naming the choices otherwise."""
        try:
            return cls(name)
        except ValueError:
            choices = ', '.join(s.value for s in cls)
            raise ValueError(f'unknown search strategy {name!r}; '
                             f'choose one of {choices}') from None


#: expansion order of the atlas: ASTAR, GBF, BFS
Strategy = _StrategyKind('Strategy', {c.upper(): c for c in row('planner.strategy').choices})


class SearchStatus(str, Enum):
    """How a search ended."""

    FOUND = 'found'
    NO_PATH = 'no_path'
    BUDGET_EXCEEDED = 'budget_exceeded'
    TIMEOUT = 'timeout'
    CANCELLED = 'cancelled'


@dataclass
class SearchOutcome:
    """Chart sequence from the start chart to the chart that reaches the goal (when found)."""

    status: SearchStatus
    message: str
    charts: list[int]
    cost: float
    charts_expanded: int
    best_heuristic: float
    reached_goal: bool = True


@dataclass(frozen=True)
class SearchLimits:
    """
    Budget of one search: charts in the atlas, their memory, a deadline and a cancel checker.

    max_bytes: the most the atlas's polytopes may hold (``Atlas.memory``).
    """

    max_charts: int = 20000
    max_bytes: float = np.inf
    deadline: float = np.inf
    cancelled: Callable[[], bool] = lambda: False
    progress: Callable[[int, float], None] | None = None
    progress_period: float = 0.2
    goal_tolerance: float = 0.0


def reaches_goal(atlas: Atlas, chart: Chart, goal: np.ndarray) -> bool:
    """
    Tell whether the goal is reached from the chart.

    The goal lies over the chart's ball, psi maps its tangent coordinates back onto it, and the
    manifold connects the centre to it (the last leg of a path is an edge like the others: a
    goal across a thin infeasible strip is covered by the chart but not reached).
    """
    if not chart.covers(atlas.manifold, goal, atlas.params.epsilon):
        return False
    proj = chart.psi(atlas.manifold, chart.phi(atlas.manifold, goal),
                     atlas.params.newton_tolerance, atlas.params.newton_max_iterations)
    gap = np.linalg.norm(atlas.manifold.difference(proj.x, goal))
    return bool(proj.converged and gap <= 1e3 * atlas.params.newton_tolerance + 1e-9
                and atlas.manifold.connects(chart.center, goal))


def _centres_near_goal(atlas: Atlas, goal: np.ndarray) -> tuple[float, np.ndarray]:
    """
    Return the reach sqrt(r^2 + eps^2) and which chart centres lie within it of the goal.

    Only a centre that close can have the goal over its ball.
    """
    reach = float(np.hypot(atlas.params.radius, atlas.params.epsilon))
    return reach, np.linalg.norm(atlas.manifold.difference(atlas.centers, goal),
                                 axis=1) <= reach


def _kept_astar(atlas: Atlas, graph: KeptGraph, start: Chart, goal: np.ndarray, cost: Cost,
                goal_tolerance: float) -> SearchOutcome:
    """
    Search a kept atlas whose edges are all checked with A* (:mod:`.kept_graph`).

    What :func:`best_first_search` does there, in one compiled loop: a chart that may cover the
    goal is handed back when popped, and its leg decided here as there.
    """
    h = cost.heuristic_many(atlas.centers, goal)
    _, near = _centres_near_goal(atlas, goal)
    within = (h <= goal_tolerance) if goal_tolerance > 0.0 else np.zeros(len(h), dtype=bool)
    goal_state = np.where(near, UNKNOWN, np.where(within, WITHIN_TOLERANCE, NO_LEG)).astype(
        np.int64)
    goal_step = np.full(len(h), np.inf)
    state = AstarState.start(graph, start.index, h)
    while (code := astar(graph, h, goal_state, goal_step, state)) == ASK:
        i = int(state.ints[2])
        chart = atlas.charts[i]
        step = cost(chart.center, goal) if reaches_goal(atlas, chart, goal) else np.inf
        goal_step[i] = step
        goal_state[i] = (LEG if math.isfinite(step)
                         else WITHIN_TOLERANCE if within[i] else NO_LEG)
    if code == EXHAUSTED:
        return SearchOutcome(SearchStatus.NO_PATH, 'goal not connected within the kept atlas',
                             [], np.inf, 0, float(state.best_h[0]))
    chain = state.chain()
    return SearchOutcome(SearchStatus.FOUND, f'path through {len(chain)} charts', chain,
                         float(state.g[-1]), 0, 0.0, not state.near_goal[chain[-1]])


def best_first_search(
    atlas: Atlas,
    start: Chart,
    goal: np.ndarray | None,
    cost: Cost,
    strategy: Strategy,
    limits: SearchLimits,
    grow: bool = True,
    edge_costs: dict[tuple[int, int], float] | None = None,
) -> SearchOutcome:
    """
    Search the atlas from ``start`` towards ``goal``, expanding charts when ``grow``.

    A transition that ``cost`` does not allow (an infinite cost: it collides, or the planner
    could not draw it) is never taken.  Edges are checked lazily: relaxing an edge offers its
    end the cost through it (the metric of a chart's new edges in one vectorised call), and a
    chart popped from the queue asks ``cost.allowed`` of its cheapest offer only, then of the
    next if that one is forbidden (and goes back in the queue at the priority of the offer it
    took).  A chart is thus settled over its cheapest allowed edge, as with every edge checked
    first, and A* stays optimal on the graph it builds, but only the edges the search settles
    charts over are checked.  ``edge_costs`` memoises c(x_i, x_j) between chart centres of the
    checked edges, infinite for a transition not allowed, across searches of one atlas with one
    cost (the caller keeps it as long as both and their checks, and writes the transitions it
    forbids later into it).  A chart over the goal with no usable leg to it
    makes the search add a chart at the goal itself (once), whose edges it searches.  With
    ``goal`` None there is no goal: h is 0 and the search ends when the component of the start
    is exhausted (NO_PATH), or with its budget.
    """
    memo = {} if edge_costs is None else edge_costs
    strategy = Strategy.parse(strategy)
    kept = not grow and goal is not None and strategy is Strategy.ASTAR
    if kept and isinstance(memo, EdgeCosts):
        graph = kept_graph(atlas, memo)
        if graph is not None:   # every edge checked: the compiled loop, the same answer
            return _kept_astar(atlas, graph, start, goal, cost, limits.goal_tolerance)
    tie = itertools.count()
    g: dict[int, float] = {start.index: 0.0}      # over checked edges only
    hops: dict[int, int] = {start.index: 0}
    parent: dict[int, int] = {}
    offers: dict[int, list[tuple[float, int, int, int]]] = {}   # unchecked: (g, tie, from, hops)
    bound: dict[int, float] = {}                  # the cheapest cost a chart was queued at
    metric: dict[tuple[int, int], float] = {}     # steps of edges not checked yet
    closed: set[int] = set()
    near_goal: set[int] = set()
    goal_checked: set[int] = set()
    goal_chart: Chart | None = None
    h_cache: dict[int, float] = {}
    if not grow and goal is not None:  # the whole graph is known: every heuristic at once
        h_cache = dict(enumerate(cost.heuristic_many(atlas.centers, goal).tolist()))
    reach, near = ((0.0, np.zeros(0, dtype=bool)) if goal is None     # neither is used then
                   else _centres_near_goal(atlas, goal))

    def may_cover_goal(i: int) -> bool:
        if i < len(near):
            return bool(near[i])
        gap = atlas.manifold.difference(atlas.charts[i].center, goal)
        return math.sqrt(gap @ gap) <= reach        # np.linalg.norm's sum, without its overhead

    def h(i: int) -> float:
        if goal is None:
            return 0.0
        if i not in h_cache:
            h_cache[i] = cost.heuristic(atlas.charts[i].center, goal)
        return h_cache[i]

    if strategy is Strategy.ASTAR:
        def priority(i: int, g_i: float, hop: int) -> float:
            return g_i + (0.0 if i == GOAL else h(i))
    elif strategy is Strategy.GBF:
        def priority(i: int, g_i: float, hop: int) -> float:
            return 0.0 if i == GOAL else h(i)
    else:
        def priority(i: int, g_i: float, hop: int) -> float:
            return float(hop)

    def relax_all(i: int, js: list[int]) -> None:
        """Relax the edges from chart i to js: checked ones from the memo, others offered."""
        steps = [memo.get((i, j)) for j in js]
        if None not in steps:       # all checked (a kept atlas)
            relax(i, js, steps)
            return
        todo = [j for j, step in zip(js, steps) if step is None and (i, j) not in metric]
        if todo:
            metric.update(zip([(i, j) for j in todo], cost.unchecked.many(
                atlas.charts[i].center, atlas.centers[todo]).tolist()))
        relax(i, js, [metric[(i, j)] if step is None else step for j, step in zip(js, steps)],
              [step is not None for step in steps])

    def relax(i: int, js: list[int], steps: list[float],
              checked: list[bool] | None = None) -> None:
        """
        Relax the edges i -> js[k] of cost steps[k] (infinite: a forbidden one).

        A checked edge (all of them when ``checked`` is None) lowers g at once; an unchecked
        one is offered, checked only when its end is popped (:func:`settle`).  Either queues
        its end if it is its cheapest yet.
        """
        g_i, hop = g[i], hops[i] + 1
        for j, step, ok in zip(js, steps, checked or itertools.repeat(True)):
            candidate = g_i + step
            if not candidate < g.get(j, math.inf):
                continue
            if ok:
                g[j], hops[j], parent[j] = candidate, hop, i
            else:
                heapq.heappush(offers.setdefault(j, []), (candidate, next(tie), i, hop))
            if candidate < bound.get(j, math.inf):
                bound[j] = candidate
                heapq.heappush(heap, (priority(j, candidate, hop), next(tie), j))

    def settle(j: int, popped: float) -> bool:
        """
        Check the offers to chart j cheaper than its g, cheapest first, until one is allowed.

        True when j is then reached at the priority it was popped at; False when it is not
        reached yet, or goes back in the queue at its g (its cheaper offers were forbidden).
        """
        pending = offers.get(j, [])
        while pending and pending[0][0] < g.get(j, math.inf):
            candidate, _, i, hop = heapq.heappop(pending)
            if (i, j) not in memo:      # an edge offered twice (from a re-popped chart) once
                step = metric.pop((i, j))
                ok = cost.allowed(atlas.charts[i].center, atlas.charts[j].center)
                memo[(i, j)] = step if ok else np.inf
            if memo[(i, j)] < math.inf:
                g[j], hops[j], parent[j] = candidate, hop, i
        if j not in g:
            bound.pop(j, None)
            return False
        at = priority(j, g[j], hops[j])
        if at > popped:
            bound[j] = g[j]
            heapq.heappush(heap, (at, next(tie), j))
            return False
        return True

    heap = [(priority(start.index, 0.0, 0), next(tie), start.index)]
    best_h = h(start.index)
    expanded = 0
    last_report = time.monotonic()

    def outcome(status: SearchStatus, message: str) -> SearchOutcome:
        return SearchOutcome(status, message, [], np.inf, expanded, best_h)

    while heap:
        if limits.cancelled():
            return outcome(SearchStatus.CANCELLED, 'planning cancelled')
        now = time.monotonic()
        if now > limits.deadline:
            return outcome(SearchStatus.TIMEOUT, f'timeout after charting {len(atlas)} charts')
        if limits.progress is not None and now - last_report >= limits.progress_period:
            limits.progress(len(atlas), best_h)
            last_report = now
        popped, _, i = heapq.heappop(heap)
        if i in closed or (i != start.index and not settle(i, popped)):
            continue
        if i == GOAL:
            chain = [parent[GOAL]]
            while chain[-1] in parent:
                chain.append(parent[chain[-1]])
            chain.reverse()
            return SearchOutcome(SearchStatus.FOUND, f'path through {len(chain)} charts',
                                 chain, g[GOAL], expanded, 0.0, parent[GOAL] not in near_goal)
        chart = atlas.charts[i]
        best_h = min(best_h, h(i))
        if goal is not None and i not in goal_checked:
            goal_checked.add(i)
            step = (cost(chart.center, goal) if may_cover_goal(i)
                    and reaches_goal(atlas, chart, goal) else np.inf)
            if math.isfinite(step):
                relax(i, [GOAL], [step])
            elif limits.goal_tolerance > 0.0 and h(i) <= limits.goal_tolerance:
                relax(i, [GOAL], [0.0])     # the path ends at this chart's centre
                near_goal.add(i)
            elif (grow and goal_chart is None and may_cover_goal(i)
                  and chart.covers(atlas.manifold, goal, atlas.params.epsilon)):
                # the goal lies over this chart, but no usable leg joins its centre to it (a
                # bend of the boundary between them, say): a chart at the goal itself, whose
                # edges are searched like any other; without it, exhausting the component
                # could "prove" that a goal inside it has no path (a kept atlas may have one)
                goal_chart = next(iter(atlas.nearby(goal, 1e-12)), None) or atlas.add_chart(goal)
                for j in goal_chart.neighbours & closed:
                    relax_all(j, [goal_chart.index])
        if grow and not chart.expanded:
            try:
                if strategy is Strategy.GBF:
                    toward = None if goal is None else chart.phi(atlas.manifold, goal)
                    one = atlas.expand_once(chart, toward=toward, should_stop=limits.cancelled)
                    created = [] if one is None else [one]
                    if not chart.expanded:
                        heapq.heappush(heap, (priority(i, g[i], hops[i]), next(tie), i))
                else:
                    created = atlas.expand(chart, limits.cancelled)
            except AtlasInterrupted:
                return outcome(SearchStatus.CANCELLED, 'planning cancelled')
            expanded += 1
            # a new chart may also neighbour charts closed earlier: their edges to it count too
            for new in created:
                for j in new.neighbours & closed:
                    relax_all(j, [new.index])
            if len(atlas) > limits.max_charts:
                return outcome(SearchStatus.BUDGET_EXCEEDED,
                               f'chart budget of {limits.max_charts} exceeded')
            if atlas.memory.nbytes > limits.max_bytes:
                return outcome(SearchStatus.BUDGET_EXCEEDED,
                               f'memory budget of {limits.max_bytes / 2 ** 20:g} MiB exceeded: '
                               f'the polytopes of {len(atlas)} charts hold '
                               f'{atlas.memory.nbytes / 2 ** 20:.0f} MiB')
        if chart.expanded or not grow:
            closed.add(i)
        relax_all(i, [j for j in chart.neighbours if j not in closed])
    if grow:
        holes = sum(atlas.charts[i].incomplete for i in closed)
        if holes:
            return outcome(SearchStatus.BUDGET_EXCEEDED,
                           f'the component of the start is charted except for {holes} charts '
                           f'whose expansion was given up: that proves nothing')
        return outcome(SearchStatus.NO_PATH,
                       f'no path: the connected component of the start is exhausted '
                       f'({len(atlas)} charts)')
    return outcome(SearchStatus.NO_PATH, 'goal not connected within the kept atlas')
