"""
The checked graph of a kept atlas and A* over it, compiled (numba).

A query between charted poses searches an atlas whose every edge already has its cost in the
memo (``cover`` and a loaded atlas certify them all): no chart is made, no edge is checked,
and the Python loop of :func:`.search.best_first_search` spends its time on dict lookups and
heap pushes.  :class:`EdgeCosts` is that memo, counting its writes; :func:`kept_graph` turns
the atlas's edges and their costs into arrays (CSR, each chart's neighbours in the order of its
own set, as the search iterates them), kept on the memo until it or the atlas changes, and
:func:`astar` runs A* on them with the same pops, pushes and tie-breaks as the search, hence
the same chart sequence (test/test_search.py compares them).  The goal is node n; a chart that
may cover it is handed back to the caller, which decides its leg to the goal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..atlas.atlas import Atlas
from ..model.jit import JIT, njit

#: a chart's leg to the goal: not known yet (ask the caller), none, a leg of cost goal_step,
#: the goal tolerance's zero-cost end at its centre
UNKNOWN, NO_LEG, LEG, WITHIN_TOLERANCE = 0, 1, 2, 3
#: what :func:`astar` returns: the goal popped, the queue empty, a chart whose leg it needs
FOUND, EXHAUSTED, ASK = 0, 1, 2


class EdgeCosts(dict):
    """
    The memo of c(x_i, x_j) by pair of chart indices (inf: not allowed), counting its writes.

    A graph built from it (:func:`kept_graph`) is kept in ``graph`` with the count and the
    atlas size it was built at.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.writes = 0
        self.graph: tuple[tuple[int, int], KeptGraph | None] | None = None

    def __setitem__(self, key: tuple[int, int], value: float) -> None:
        self.writes += 1
        super().__setitem__(key, value)

    def __delitem__(self, key: tuple[int, int]) -> None:
        self.writes += 1
        super().__delitem__(key)

    def update(self, *args: Any, **kwargs: Any) -> None:
        self.writes += 1
        super().update(*args, **kwargs)

    def pop(self, *args: Any) -> Any:
        self.writes += 1
        return super().pop(*args)

    def clear(self) -> None:
        self.writes += 1
        super().clear()

    def setdefault(self, key: tuple[int, int], default: float) -> float:
        self.writes += 1
        return super().setdefault(key, default)


@dataclass(frozen=True)
class KeptGraph:
    """Chart i's neighbours indices[indptr[i]:indptr[i + 1]] and their edge costs weights."""

    indptr: np.ndarray
    indices: np.ndarray
    weights: np.ndarray


def kept_graph(atlas: Atlas, memo: EdgeCosts) -> KeptGraph | None:
    """Return the atlas's graph with the memo's costs; None while some edge has none."""
    key = (memo.writes, len(atlas))
    if memo.graph is not None and memo.graph[0] == key:
        return memo.graph[1]
    lists = [list(chart.neighbours) for chart in atlas.charts]
    steps = [memo.get((i, j)) for i, js in enumerate(lists) for j in js]
    graph = None
    if None not in steps:
        indptr = np.zeros(len(lists) + 1, dtype=np.int64)
        indptr[1:] = np.cumsum([len(js) for js in lists])
        graph = KeptGraph(indptr, np.array([j for js in lists for j in js], dtype=np.int64),
                          np.array(steps, dtype=np.float64))
    memo.graph = (key, graph)
    return graph


@dataclass
class AstarState:
    """
    A* between calls of :func:`astar` (arrays it updates in place); node n is the goal.

    g, parent (n + 1,); closed, near_goal (n,); the queue (priority, tie, node) as a binary
    heap; ints: its size, the next tie, the chart being decided (-1 none); best_h: the least h
    of a chart popped.
    """

    g: np.ndarray
    parent: np.ndarray
    closed: np.ndarray
    near_goal: np.ndarray
    heap_priority: np.ndarray
    heap_tie: np.ndarray
    heap_node: np.ndarray
    ints: np.ndarray
    best_h: np.ndarray

    @staticmethod
    def start(graph: KeptGraph, start: int, h: np.ndarray) -> AstarState:
        """Return the state with the start chart queued at priority h(start), tie 0."""
        n = len(graph.indptr) - 1
        size = len(graph.indices) + n + 2
        state = AstarState(np.full(n + 1, np.inf), np.full(n + 1, -1, dtype=np.int64),
                           np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_),
                           np.empty(size), np.empty(size, dtype=np.int64),
                           np.empty(size, dtype=np.int64), np.array([1, 1, -1], dtype=np.int64),
                           np.array([h[start]]))
        state.g[start] = 0.0
        state.heap_priority[0], state.heap_tie[0], state.heap_node[0] = 0.0 + h[start], 0, start
        return state

    def chain(self) -> list[int]:
        """Return the charts from the start to the one the goal was reached from."""
        out = [int(self.parent[-1])]
        while self.parent[out[-1]] >= 0:
            out.append(int(self.parent[out[-1]]))
        return out[::-1]


def astar(graph: KeptGraph, h: np.ndarray, goal_state: np.ndarray, goal_step: np.ndarray,
          state: AstarState) -> int:
    """
    Run A* (priority g + h) from ``state``: FOUND, EXHAUSTED, or ASK.

    It stops when the goal is popped, when the queue is empty, or when a chart whose leg to the
    goal is UNKNOWN is popped (that chart in ``state.ints[2]``: set its goal_state and call
    again).
    """
    return _astar(graph.indptr, graph.indices, graph.weights, h, goal_state, goal_step,
                  state.g, state.parent, state.closed, state.near_goal, state.heap_priority,
                  state.heap_tie, state.heap_node, state.ints, state.best_h)


@njit(**JIT)
def _before(p, t, q, s):
    """Tell whether (p, t) comes before (q, s)."""
    return p < q or (p == q and t < s)


@njit(**JIT)
def _push(hp, ht, hn, size, p, t, node):
    """Push (p, t, node) on the heap of ``size`` entries; return the new size."""
    k = size
    while k > 0:
        up = (k - 1) // 2
        if not _before(p, t, hp[up], ht[up]):
            break
        hp[k], ht[k], hn[k] = hp[up], ht[up], hn[up]
        k = up
    hp[k], ht[k], hn[k] = p, t, node
    return size + 1


@njit(**JIT)
def _pop(hp, ht, hn, size):
    """Remove the first entry of the heap (its node is returned); the size drops by one."""
    top = hn[0]
    size -= 1
    p, t, node = hp[size], ht[size], hn[size]
    k = 0
    while True:
        child = 2 * k + 1
        if child >= size:
            break
        if child + 1 < size and _before(hp[child + 1], ht[child + 1], hp[child], ht[child]):
            child += 1
        if not _before(hp[child], ht[child], p, t):
            break
        hp[k], ht[k], hn[k] = hp[child], ht[child], hn[child]
        k = child
    if size > 0:
        hp[k], ht[k], hn[k] = p, t, node
    return top


@njit(**JIT)
def _astar(indptr, indices, weights, h, goal_state, goal_step, g, parent, closed, near_goal,
           hp, ht, hn, ints, best_h):
    """Run the loop of :func:`astar`; ints: heap size, next tie, chart being decided."""
    n = len(indptr) - 1
    size, tie, i = ints[0], ints[1], ints[2]
    while True:
        if i < 0:
            if size == 0:
                ints[0], ints[1], ints[2] = size, tie, -1
                return EXHAUSTED
            i = _pop(hp, ht, hn, size)
            size -= 1
            if i == n:
                ints[0], ints[1], ints[2] = size, tie, -1
                return FOUND
            if closed[i]:
                i = -1
                continue
            best_h[0] = min(best_h[0], h[i])
        if goal_state[i] == UNKNOWN:
            ints[0], ints[1], ints[2] = size, tie, i
            return ASK
        if goal_state[i] == LEG or goal_state[i] == WITHIN_TOLERANCE:
            step = goal_step[i] if goal_state[i] == LEG else 0.0
            if goal_state[i] == WITHIN_TOLERANCE:
                near_goal[i] = True
            candidate = g[i] + step
            if candidate < g[n]:
                g[n], parent[n] = candidate, i
                size = _push(hp, ht, hn, size, candidate + 0.0, tie, n)
                tie += 1
        closed[i] = True
        for e in range(indptr[i], indptr[i + 1]):
            j = indices[e]
            if closed[j]:
                continue
            candidate = g[i] + weights[e]
            if not candidate < g[j]:
                continue
            g[j], parent[j] = candidate, i
            size = _push(hp, ht, hn, size, candidate + h[j], tie, j)
            tie += 1
        i = -1
