"""
The wrench-feasible motion planner: one result object for every outcome (Secs. III-IV).

:class:`Planner` ties the parts together for one robot and one pose constraint: the navigation
manifold (its well-conditioned form), the kept atlas, the search, the path construction, shortcut
smoothing and the independent verification.  Typed failures (start infeasible, no path, timeout,
cancelled, ...) are :class:`PlanStatus` values, decided here and nowhere else.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
import functools
import math
from pathlib import Path
import time

import numpy as np

from .cable_path import CablePath
from .collisions import check_motion, CollisionGuard, MotionBatch
from .costs import (CheckedCost, Cost, EuclideanCost, GreatCircleCost, SO3GeodesicCost,
                    SquaredEuclideanCost)
from .kept_graph import EdgeCosts, kept_graph
from .path import atlas_path, densify, flatten, segments, shortcut
from .planner_settings import PlannerSettings
from .search import best_first_search, SearchLimits, SearchStatus, Strategy
from .status import PlanStatus
from .verification import PathVerification, verify_path
from ..atlas.atlas import Atlas, SETTING_OF
from ..atlas.atlas_store import AtlasFileError, AtlasStamp, load_atlas, save_atlas
from ..manifold.conditioned_manifold import ConditionedNavigationManifold
from ..manifold.manifold import wrap_angles
from ..model.collision import CollisionModel
from ..model.constraints import (FreeConstraint, ParametricConstraint, SliceConstraint,
                                 SphereConstraint)
from ..model.feasibility import binding_constraint, evaluate, MARGIN_NAMES
from ..model.kernels import step_ratios
from ..model.orientation import tilt_torsion_to_matrix
from ..model.pose_parameters import (align_representation, OffConstraintError, Pose, Waypoint,
                                     waypoint_params)
from ..model.robot import HexapodRobot, LIMIT_NAMES, ModelError


@dataclass
class PlanResult:
    """Outcome of one request (like scipy.optimize's result: always returned, never None)."""

    status: PlanStatus
    message: str
    path: CablePath | None = None
    cost: float = float('inf')
    stats: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """Tell whether a verified path was found."""
        return self.status is PlanStatus.FOUND


#: where a shortcut candidate is first priced and put on M: t in [0, 1] of its segment
_COARSE = np.linspace(0.0, 1.0, 17)
#: the same points, the midpoint first, then the quarter points, ..., the ends last: a segment
#: that leaves M is mostly caught at its first few
_COARSE_ON_M = _COARSE[sorted(range(17), key=lambda i: -math.gcd(i, 16) if 0 < i < 16 else 0)]

_SEARCH_TO_PLAN = {
    SearchStatus.FOUND: PlanStatus.FOUND,
    SearchStatus.NO_PATH: PlanStatus.NO_PATH,
    SearchStatus.BUDGET_EXCEEDED: PlanStatus.BUDGET_EXCEEDED,
    SearchStatus.TIMEOUT: PlanStatus.TIMEOUT,
    SearchStatus.CANCELLED: PlanStatus.CANCELLED,
}


class Planner:
    """
    Plans wrench-feasible paths for one robot under one parametric pose constraint.

    The atlas is kept between requests: a query whose start and goal already lie in charts is
    first answered by a search over the existing graph, creating no chart.  It starts empty, or
    from ``settings.atlas_file`` (AtlasFileError if that file was built for anything else).
    """

    def __init__(self, robot: HexapodRobot, constraint: ParametricConstraint,
                 settings: PlannerSettings | None = None,
                 transition_allowed: Callable[[np.ndarray, np.ndarray], bool] | None = None,
                 collision: CollisionModel | None = None) -> None:
        self.robot = robot
        self.constraint = constraint
        self.settings = settings or PlannerSettings()
        self.transition_allowed = transition_allowed
        self.manifold = self._manifold(self.settings)
        self.atlas = self._start_atlas(self.settings, self.manifold)
        self._memo_atlas: Atlas | None = None
        self._memos: dict[str, dict] = {}
        self.set_collision(collision)
        if self.settings.atlas_file:
            self._certify_atlas_edges()

    def set_collision(self, collision: CollisionModel | None) -> None:
        """
        Plan clear of a collision model's bodies (None: collisions are not checked).

        The atlas is kept: it charts the wrench-feasible C-space and knows nothing of
        collisions.  The collision verdicts of its edges are dropped and found again when the
        search next checks them.
        """
        self.collision = collision
        self._memos.pop('edge costs', None)     # they hold the old model's verdicts
        self._centres: tuple[Atlas | None, dict[bytes, int]] = (None, {})
        self._guard = (None if collision is None
                       else CollisionGuard(collision, self._edge_poses, self._neighbour_centres))

    def _edge_poses(self, edges: list[tuple[np.ndarray, np.ndarray]]) -> MotionBatch:
        """Return the poses of edges (pairs of points of M), sampled as their feasibility is."""
        return MotionBatch(*self.manifold.edge_poses(np.array([xa for xa, _ in edges]),
                                                     np.array([xb for _, xb in edges])))

    def _neighbour_centres(self, x: np.ndarray) -> list[np.ndarray]:
        """Return the centres of the neighbours of the chart centred at x (none: no such chart)."""
        charts = self.atlas.charts
        if self._centres[0] is not self.atlas:
            self._centres = (self.atlas, {})
        index = self._centres[1]
        for chart in charts[len(index):]:
            index[chart.center.tobytes()] = chart.index
        k = index.get(x.tobytes())
        return [] if k is None else [charts[j].center for j in charts[k].neighbours]

    def _allowed(self, xa: np.ndarray, xb: np.ndarray) -> bool:
        """
        Tell whether the transition xa -> xb may be taken: the one mechanism of forbidden ones.

        It must pass the given check, be one the planner could draw on M above the margin floor
        (:meth:`plan` forbids those it could not) and be collision-free.
        """
        return ((self.transition_allowed is None or self.transition_allowed(xa, xb))
                and (xa.tobytes(), xb.tobytes()) not in self._memo('undrawable')
                and (self._guard is None or self._guard(xa, xb)))

    # -- configuration ---------------------------------------------------------------------
    def update_settings(self, settings: PlannerSettings) -> None:
        """
        Apply new settings.

        The kept atlas stays unless :meth:`keeps_atlas` says otherwise: then the planner starts
        a new one, from ``settings.atlas_file`` when it is set.  AtlasFileError if that file is
        refused: the planner is then left as it was.
        """
        if self.keeps_atlas(settings):
            self.settings = settings
            return
        same_manifold = self._manifold_arguments(settings) == self._manifold_arguments(
            self.settings)
        manifold = self.manifold if same_manifold else self._manifold(settings)
        atlas = self._start_atlas(settings, manifold)
        self.settings, self.manifold, self.atlas = settings, manifold, atlas
        if self._guard is not None:
            self._guard.forget()
        if settings.atlas_file:
            self._certify_atlas_edges()

    def keeps_atlas(self, settings: PlannerSettings) -> bool:
        """
        Tell whether :meth:`update_settings` keeps the kept atlas for these settings.

        It does unless they change its geometry (the atlas parameters or the manifold's) or
        name another atlas file to start from.
        """
        return (settings.atlas_parameters() == self.settings.atlas_parameters()
                and self._manifold_arguments(settings) == self._manifold_arguments(self.settings)
                and settings.atlas_file in ('', self.settings.atlas_file))

    def _start_atlas(self, settings: PlannerSettings,
                     manifold: ConditionedNavigationManifold) -> Atlas:
        """Return a new atlas: empty, or read from ``settings.atlas_file`` (checked)."""
        if not settings.atlas_file:
            return Atlas(manifold, settings.atlas_parameters())
        atlas = load_atlas(settings.atlas_file, manifold, settings.atlas_parameters(),
                           self.atlas_stamp(settings))
        if atlas.memory.nbytes > settings.max_atlas_bytes:
            raise AtlasFileError(f'{settings.atlas_file}: its charts hold '
                                 f'{atlas.memory.nbytes / 2 ** 20:.0f} MiB, more than '
                                 f'planner.max_atlas_memory ({settings.max_atlas_memory:g} MiB)')
        return atlas

    def _manifold_arguments(self, settings: PlannerSettings) -> tuple[float, float, float]:
        """
        Return slack_weight, margin_floor and edge_step of the conditioned manifold.

        Atlas edges are checked at the path's step delta.
        """
        rho = self.robot.platform_radius
        edge_step = min(settings.max_rotation_step, settings.max_translation_step / rho)
        return settings.slack_weight, settings.margin_floor, edge_step

    def _manifold(self, settings: PlannerSettings) -> ConditionedNavigationManifold:
        return ConditionedNavigationManifold(self.robot, self.constraint,
                                             *self._manifold_arguments(settings))

    def _certify_atlas_edges(self) -> None:
        """
        Give every edge of the kept atlas its collision verdict and its costs now.

        After a cover, and when an atlas is read from a file: its queries then only look them
        up, in the graph built here (:func:`.kept_graph.kept_graph`).  The costs are those of
        every strategy, infinite for a transition not allowed.
        """
        charts = self.atlas.charts
        edges = [(c.index, j) for c in charts for j in c.neighbours]
        if self._guard is not None:
            self._guard.certify_all([(charts[i].center, charts[j].center)
                                     for i, j in edges if j > i])
        if not edges:
            return
        allowed = np.array([self._allowed(charts[i].center, charts[j].center)
                            for i, j in edges])
        ends = np.array(edges).T
        for cost in {c.name: c for c in map(self.cost_function, Strategy)}.values():
            steps = cost.unchecked.between(self.atlas.centers[ends[0]],
                                           self.atlas.centers[ends[1]])
            memo = self._edge_costs(cost)
            memo.update(zip(edges, np.where(allowed, steps, np.inf).tolist()))
            kept_graph(self.atlas, memo)

    def _within_budget(self) -> None:
        """Drop a kept atlas beyond planner.max_atlas_memory (a search stopped there)."""
        if self.atlas.memory.nbytes > self.settings.max_atlas_bytes:
            self.reset_atlas()

    def reset_atlas(self) -> None:
        """Forget every chart (and the collision verdicts of their edges)."""
        self.atlas = Atlas(self.manifold, self.settings.atlas_parameters())
        if self._guard is not None:
            self._guard.forget()

    def atlas_stamp(self, settings: PlannerSettings | None = None) -> AtlasStamp:
        """
        Return what an atlas of this planner (with these settings) is built for: its file's stamp.

        The robot geometry, the limits, the wrench ellipsoid, the pose constraint, and the
        settings the charts depend on (those whose change starts a new atlas: keeps_atlas), by
        their parameter names.
        """
        settings = settings or self.settings
        robot, ell, constraint = self.robot, self.robot.ellipsoid, self.constraint
        slack_weight, margin_floor, edge_step = self._manifold_arguments(settings)
        params = asdict(settings.atlas_parameters())
        return AtlasStamp.of({
            'robot geometry': {'robot.base_anchors': robot.base_anchors,
                               'robot.platform_anchors': robot.platform_anchors},
            'limits': {f'limits.{name}': getattr(robot, name) for name in LIMIT_NAMES},
            'wrench': {'wrench.center': ell.center, 'wrench.matrix': ell.matrix,
                       'wrench.load_point': ell.load_point},
            'pose constraint': {'type': type(constraint).__name__,
                                **{name: value for name, value in sorted(vars(constraint).items())
                                   if not name.startswith('_')}},
            'manifold settings': {'planner.slack_weight': slack_weight,
                                  'planner.margin_floor': margin_floor,
                                  'edge step (planner.max_rotation_step, '
                                  'planner.max_translation_step)': edge_step},
            'atlas settings': {SETTING_OF.get(name, name): value
                               for name, value in params.items()},
        })

    def save_atlas(self, target: str | Path) -> None:
        """Write the kept atlas, stamped, to ``target`` (.npz); AtlasFileError if it cannot."""
        save_atlas(target, self.atlas, self.atlas_stamp())

    def load_atlas(self, path: str | Path) -> None:
        """
        Replace the kept atlas by the one stored at ``path``.

        AtlasFileError (and the kept atlas left as it was) if that file was built for another
        robot, constraint or settings, or is not a readable atlas file.
        """
        self.atlas = load_atlas(path, self.manifold, self.settings.atlas_parameters(),
                                self.atlas_stamp())
        self._certify_atlas_edges()

    def cost_function(self, strategy: Strategy) -> Cost:
        """Return c and h of Sec. V for this constraint (or the configured one)."""
        m = self.manifold
        name = self.settings.cost or _default_cost(self.constraint, strategy)
        if name == 'so3':
            cost: Cost = SO3GeodesicCost(lambda x: m.pose(x)[1])
        elif name == 'great_circle':
            if not isinstance(self.constraint, SphereConstraint):
                raise ValueError('the great_circle cost needs the sphere constraint')
            cost = GreatCircleCost(lambda x: m.pose(x)[0], self.constraint.center,
                                   self.constraint.radius)
        else:
            pose_block = np.r_[m.blocks['position'], m.blocks['angles']]
            periodic = m.periodic[pose_block]
            kind = SquaredEuclideanCost if name == 'squared_euclidean' else EuclideanCost
            cost = kind(lambda x: x[..., pose_block], lambda a, b: wrap_angles(a - b, periodic))
        return CheckedCost(cost, self._allowed)

    # -- planning ----------------------------------------------------------------------------
    def plan(self, start: Waypoint, goal: Waypoint,
             cancelled: Callable[[], bool] = lambda: False,
             progress: Callable[[int, float], None] | None = None,
             strategy: str | None = None, timeout: float | None = None,
             goal_tolerance: float = 0.0) -> PlanResult:
        """
        Plan from start to goal: poses, angles or constraint parameters (Eq. 14).

        Waypoints that the constraint does not hold end as START/GOAL_OFF_CONSTRAINT, malformed
        ones (NaN, non-unit quaternion, a wrong number of parameters) as INVALID_REQUEST.  A
        Pose on a representation singularity takes the parameters nearest the other end
        (align_representation).  With goal_tolerance > 0 (in the units of the cost), a chart
        centre that close to the goal also ends the search; the path then ends there.
        """
        t0 = time.monotonic()
        s = self.settings
        try:
            strat = Strategy.parse(strategy or s.strategy)
        except ValueError as exc:
            return PlanResult(PlanStatus.INVALID_REQUEST, str(exc), stats=self._stats(t0, 0, 0, 0))
        if not (math.isfinite(goal_tolerance) and goal_tolerance >= 0.0):
            return PlanResult(PlanStatus.INVALID_REQUEST,
                              f'goal tolerance must be finite and >= 0, got {goal_tolerance!r}',
                              stats=self._stats(t0, 0, 0, 0))
        params = self._request_params(start, goal, t0)
        if isinstance(params, PlanResult):
            return params
        start, goal = params
        lifted = {}
        for name, lam, status in (('start', start, PlanStatus.START_INFEASIBLE),
                                  ('goal', goal, PlanStatus.GOAL_INFEASIBLE)):
            x, why = self._lift(lam)
            if x is None:
                return PlanResult(status, f'{name} is infeasible: {why}',
                                  stats=self._stats(t0, 0, 0, 0))
            lifted[name] = x
        xs, xg = lifted['start'], lifted['goal']
        collides = self._in_collision(xs, xg)
        if collides is not None:
            return PlanResult(*collides, stats=self._stats(t0, 0, 0, 0))
        if self._same_pose(xs, xg):
            return PlanResult(PlanStatus.INVALID_REQUEST, 'start and goal are the same pose',
                              stats=self._stats(t0, 0, 0, 0))
        cost = self.cost_function(strat)
        if goal_tolerance > 0.0 and goal_tolerance >= cost.heuristic(xs, xg):
            return PlanResult(PlanStatus.INVALID_REQUEST,
                              f'goal tolerance {goal_tolerance:g} is not below the distance from '
                              f'start to goal ({cost.heuristic(xs, xg):.4g}): the start meets it',
                              stats=self._stats(t0, 0, 0, 0))
        deadline = t0 + (s.timeout if timeout is None else timeout)
        self._within_budget()
        limits = SearchLimits(max_charts=len(self.atlas) + s.max_charts,
                              max_bytes=s.max_atlas_bytes, deadline=deadline,
                              cancelled=cancelled, progress=progress,
                              goal_tolerance=goal_tolerance)
        charts_before, newton_before = len(self.atlas), self.atlas.newton_iterations
        start_chart = self.atlas.chart_covering(xs)
        if start_chart is not None and not np.isfinite(cost(xs, start_chart.center)):
            start_chart = None      # its centre cannot be reached from the start: a chart here
        kept_first = start_chart is not None and self.atlas.chart_covering(xg) is not None
        undrawable = self._memo('undrawable')
        undrawable_before = len(undrawable)
        while True:
            kept = kept_first
            if kept:
                outcome = best_first_search(self.atlas, start_chart, xg, cost, Strategy.ASTAR,
                                            limits, grow=False,
                                            edge_costs=self._edge_costs(cost))
                kept = outcome.status is SearchStatus.FOUND
            if not kept:
                if start_chart is None:
                    start_chart = self.atlas.add_chart(xs)
                outcome = best_first_search(self.atlas, start_chart, xg, cost, strat, limits,
                                            edge_costs=self._edge_costs(cost))
            if outcome.status is not SearchStatus.FOUND or not self.atlas.consistent:
                break
            chain = outcome.charts
            end = xg if outcome.reached_goal else self.atlas.charts[chain[-1]].center
            legs, bad = atlas_path(self.atlas, chain, xs, end, self._spacing, self._above_floor,
                                   self._memo('legs'))
            if legs is not None:
                break
            # a transition that cannot be drawn on M above the floor is not one: search again
            if bad == 0:  # from the start to a covering chart: start from a chart at xs itself
                start_chart = self.atlas.add_chart(xs)
            else:
                ends = self.atlas.charts[chain[bad - 1]].center, (
                    self.atlas.charts[chain[bad]].center if bad < len(chain) else end)
                undrawable[tuple(x.tobytes() for x in ends)] = True
                if bad < len(chain):
                    for memo in self._memo('edge costs').values():
                        memo[chain[bad - 1], chain[bad]] = np.inf
        stats = self._stats(t0, len(self.atlas) - charts_before, outcome.charts_expanded,
                            self.atlas.newton_iterations - newton_before)
        interrupted = self._interrupted('planning', stats)
        if interrupted is not None:
            return interrupted
        stats.update(kept_atlas=kept, best_heuristic=outcome.best_heuristic, strategy=strat.value,
                     search_time=time.monotonic() - t0,
                     transitions_not_drawn=len(undrawable) - undrawable_before)
        if outcome.status is not SearchStatus.FOUND:
            return PlanResult(_SEARCH_TO_PLAN[outcome.status], outcome.message, stats=stats)
        if not outcome.reached_goal:
            stats['goal_error'] = cost(end, xg)
        return self._finish(legs, cost, stats, t0, len(chain))

    def cover(self, start: Waypoint, cancelled: Callable[[], bool] = lambda: False,
              progress: Callable[[int, float], None] | None = None,
              timeout: float | None = None) -> PlanResult:
        """
        Chart the whole connected component of ``start`` into the kept atlas, breadth-first.

        COVERED when the component is exhausted (at the search resolution, as a proof of no
        path is): queries between its poses are then answered from the kept atlas, and queries
        leaving it are proved to have no path without a new chart (but the one a search adds at
        a goal over a chart of the component with no leg to it).  Otherwise BUDGET_EXCEEDED
        (also when some expansion was given up), TIMEOUT or CANCELLED with what was charted
        kept, or the refusal of the start, as :meth:`plan` refuses one.  The component is the
        wrench-feasible one, collisions ignored: the atlas knows nothing of them.  Once it is
        charted, every edge of the atlas is certified against the collision model (verdicts
        the planner keeps until the scene changes), so that its queries only look them up.
        """
        t0 = time.monotonic()
        params = self._request_params(start, start, t0)
        if isinstance(params, PlanResult):
            return params
        x, why = self._lift(params[0])
        if x is None:
            return PlanResult(PlanStatus.START_INFEASIBLE, f'start is infeasible: {why}',
                              stats=self._stats(t0, 0, 0, 0))
        s = self.settings
        self._within_budget()
        limits = SearchLimits(max_charts=len(self.atlas) + s.max_charts,
                              max_bytes=s.max_atlas_bytes,
                              deadline=t0 + (s.timeout if timeout is None else timeout),
                              cancelled=cancelled, progress=progress)
        charts_before, newton_before = len(self.atlas), self.atlas.newton_iterations
        start_chart = self.atlas.chart_covering(x) or self.atlas.add_chart(x)
        outcome = best_first_search(self.atlas, start_chart, None,
                                    self.cost_function(Strategy.BFS).unchecked, Strategy.BFS,
                                    limits)
        stats = self._stats(t0, len(self.atlas) - charts_before, outcome.charts_expanded,
                            self.atlas.newton_iterations - newton_before)
        interrupted = self._interrupted('covering', stats)
        if interrupted is not None:
            return interrupted
        if outcome.status is SearchStatus.NO_PATH:
            self._certify_atlas_edges()
            return PlanResult(PlanStatus.COVERED, 'the connected component of the start is '
                              f'charted ({len(self.atlas)} charts)', stats=stats)
        return PlanResult(_SEARCH_TO_PLAN[outcome.status], outcome.message, stats=stats)

    def _interrupted(self, what: str, stats: dict) -> PlanResult | None:
        """
        Return CANCELLED if a cancel arrived in the middle of adding a chart, else None.

        The atlas is then inconsistent and is dropped.
        """
        if self.atlas.consistent:
            return None
        self.reset_atlas()
        return PlanResult(PlanStatus.CANCELLED, f'{what} cancelled (the kept atlas was dropped)',
                          stats=stats)

    def _request_params(self, start: Waypoint, goal: Waypoint,
                        t0: float) -> tuple[np.ndarray, np.ndarray] | PlanResult:
        """Return lambda of both ends, or the result that refuses the request."""
        params = []
        center, radius = self.robot.reach
        for name, waypoint, off in (('start', start, PlanStatus.START_OFF_CONSTRAINT),
                                    ('goal', goal, PlanStatus.GOAL_OFF_CONSTRAINT)):
            position = np.asarray(waypoint.position if isinstance(waypoint, Pose) else [], float)
            if position.shape == (3,) and np.all(np.isfinite(position)) \
                    and not np.all(np.abs(position - center) <= radius):
                return PlanResult(PlanStatus.INVALID_REQUEST,
                                  f'{name} position is beyond the reach of the cables (more than '
                                  f'{radius:.3g} m from the base anchors)',
                                  stats=self._stats(t0, 0, 0, 0))
            try:
                params.append(waypoint_params(self.constraint, waypoint))
            except OffConstraintError as exc:
                return PlanResult(off, f'{name} is off the constraint: {exc}',
                                  stats=self._stats(t0, 0, 0, 0))
            except ValueError as exc:
                return PlanResult(PlanStatus.INVALID_REQUEST, f'{name}: {exc}',
                                  stats=self._stats(t0, 0, 0, 0))
        lam_start, lam_goal = params
        if isinstance(start, Pose):
            lam_start = align_representation(self.constraint, lam_start, lam_goal)
        if isinstance(goal, Pose):
            lam_goal = align_representation(self.constraint, lam_goal, lam_start)
        return lam_start, lam_goal

    def _finish(self, legs: list[list[np.ndarray]], cost: Cost, stats: dict, t0: float,
                n_charts: int) -> PlanResult:
        """
        Smooth the drawn chart path, verify it, and package the result.

        Shortcuts are first taken without a collision check of their own: the verification
        certifies every step of the whole path with the same test (the same poses, the same
        bounds), so a smoothed path it passes is the one shortcuts checked one by one give.
        A smoothed path that fails is smoothed again, each shortcut checked as it is taken (one
        that collides gives way to the next candidate), and one that still fails falls back to
        the legs as the atlas drew them.
        """
        cost = cost.unchecked          # a length along a verified path: nothing to check
        screen = functools.partial(self._screen, cost=cost)
        # False: shortcuts unchecked for collisions, True: each checked, None: the legs as drawn
        rounds: list[bool | None] = []
        if self.settings.smoothing:
            rounds = [False, True] if self.collision is not None else [False]
        failure = ''
        for checked in rounds + [None]:
            option = legs if checked is None else shortcut(
                legs, functools.partial(self._connect, cost=cost, check_collisions=checked),
                cost, screen)
            points = flatten(option)
            path, check = self._verified_path(points)
            if check.ok:
                stats.update(smoothed=checked is not None, samples=len(path),
                             wall_time=time.monotonic() - t0, min_margin=check.min_margin,
                             min_tension_margin=check.min_tension_margin)
                if check.collision is not None:
                    stats.update(check.collision.summary())
                return PlanResult(PlanStatus.FOUND, f'path found through {n_charts} charts',
                                  path, cost.along(np.array(points)), stats)
            failure = check.reason
        stats['wall_time'] = time.monotonic() - t0
        return PlanResult(PlanStatus.VERIFICATION_FAILED,
                          f'the path failed verification: {failure}', stats=stats)

    def _memo(self, name: str) -> dict:
        """
        Return a memo of something the kept atlas's edges always give.

        The costs between chart centres (new with every collision model too), a drawn leg,
        the transitions that could not be drawn: the memos are new with every new atlas.
        """
        if self._memo_atlas is not self.atlas:
            self._memo_atlas, self._memos = self.atlas, {}
        return self._memos.setdefault(name, {})

    def _edge_costs(self, cost: Cost) -> dict[tuple[int, int], float]:
        """Return the memo of ``cost`` between neighbouring chart centres (the search's)."""
        return self._memo('edge costs').setdefault(cost.name, EdgeCosts())

    def _above_floor(self, samples: np.ndarray) -> bool:
        """Tell whether every sample (a point of M) keeps each margin at the margin floor."""
        return bool(self.manifold.clearance(samples).min() >= self.settings.margin_floor)

    def _poses(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the positions (N, 3) and rotations (N, 3, 3) of points of M (rows)."""
        m = self.manifold
        return (points[:, m.blocks['position']] * m.rho,
                tilt_torsion_to_matrix(points[:, m.blocks['angles']]))

    def _verified_path(self, points: list[np.ndarray]) -> tuple[CablePath, PathVerification]:
        """Return the path of points and its verification (collisions at every sample)."""
        m = self.manifold
        xs = np.array(points)
        params = xs[:, m.blocks['lam']] / m.lam_scale
        positions, rotations = self._poses(xs)
        ev = evaluate(self.robot, positions, rotations)
        path = CablePath.from_feasibility(self.robot, params, positions, rotations, ev)
        check = verify_path(self.robot, positions, rotations, self.settings.max_rotation_step,
                            self.settings.max_translation_step, feasibility=ev,
                            margin_floor=self.settings.margin_floor, collision=self.collision)
        return path, check

    def _screen(self, starts: np.ndarray, ends: np.ndarray, budgets: np.ndarray,
                cost: Cost) -> np.ndarray:
        """
        Tell which straight connections in lambda from rows of starts to ends may shortcut.

        A coarse polyline along every segment, all in one call: its cost is a lower bound of
        the dense one's (triangle inequality), so a segment it already prices at its budget or
        more is given up before densifying.  The price needs the poses alone, not M.
        """
        m = self.manifold
        count, dim = starts.shape
        which, ts = np.repeat(np.arange(count), _COARSE.size), np.tile(_COARSE, count)
        poses = m.pose_rows(m.segment_params(starts[which], ends[which], ts))
        poses = poses.reshape(count, _COARSE.size, dim)
        priced = cost.between(poses[:, :-1].reshape(-1, dim),
                              poses[:, 1:].reshape(-1, dim)).reshape(count, -1)
        return priced.sum(axis=1) < budgets

    def _connect(self, xa: np.ndarray, ends: list[np.ndarray],
                 skipped: list[list[list[np.ndarray]]], budgets: list[float],
                 cost: Cost, check_collisions: bool) -> Iterator[tuple[int, list[np.ndarray]]]:
        """
        Yield the straight connections in lambda from xa to ``ends`` that shortcut, in order.

        Each costs less than its budget along its samples, is on M above the floor and keeps at
        least the clearance of the legs it replaces, so smoothing never brings the path closer
        to a limit than the atlas path was; with ``check_collisions``, each is collision-free
        too.  The smoothed path is verified as a whole against the direct model and the
        collision model (_finish).
        """
        m = self.manifold
        for k, end in enumerate(ends):
            if not m.segment_on_one_side(xa, end, _COARSE_ON_M):
                continue    # off M at a coarse point: densifying would find the same
            samples = densify(segments(m, xa[None], end[None]), 1, self._spacing,
                              ends=(xa[None], end[None]))[0]
            if samples is None or cost.along(samples) >= budgets[k]:
                continue
            required = min(float(m.clearance(np.array(leg)).min()) for leg in skipped[k])
            if float(m.clearance(samples).min()) < required:
                continue
            # every sample in one query, like the final verification (bisecting costs more
            # calls than it saves poses), unless a mesh makes each pose expensive
            if check_collisions and not check_motion(
                    self.collision, *self._poses(samples),
                    dense=not self.collision.has_meshes).ok:
                continue
            yield k, list(samples)

    def _spacing(self, xs: np.ndarray) -> np.ndarray:
        """
        Return the steps between consecutive rows of xs as ratios of the allowed step delta.

        A ratio <= 1 is fine.
        """
        m = self.manifold
        return step_ratios(xs, m.blocks['angles'].start, m.blocks['position'].start, m.rho,
                           self.settings.max_rotation_step, self.settings.max_translation_step)

    def _in_collision(self, xs: np.ndarray, xg: np.ndarray) -> tuple[PlanStatus, str] | None:
        """Return the status and message of a start or goal in collision, else None."""
        if self.collision is None:
            return None
        (ps, taus), (pg, taug) = self.manifold.pose(xs), self.manifold.pose(xg)
        report = self.collision.query(np.array([ps, pg]), tilt_torsion_to_matrix(
            np.array([taus, taug])))
        for k, (name, status) in enumerate((('start', PlanStatus.START_IN_COLLISION),
                                            ('goal', PlanStatus.GOAL_IN_COLLISION))):
            if not report.collision_free[k]:
                return status, f'{name} is in collision: {report.describe(k)}'
        return None

    def _same_pose(self, xa: np.ndarray, xb: np.ndarray) -> bool:
        return bool(self._spacing(np.array([xa, xb]))[0] < 1e-6)

    def _lift(self, lam: np.ndarray) -> tuple[np.ndarray | None, str]:
        """Return x on M for lam, or None and why not."""
        m = self.manifold
        try:
            x = m.lift(lam)
        except (ModelError, ValueError):
            p, tau = self.constraint.pose(lam)
            ev = evaluate(self.robot, p, tilt_torsion_to_matrix(tau))
            if not ev.nonsingular:
                return None, 'the force Jacobian is singular'
            name, value = binding_constraint(ev.margins, self.robot)
            return None, f'{name} margin is {value:.4g}'
        if not m.in_bounds(x):
            lo = np.asarray(self.constraint.param_lower)
            hi = np.asarray(self.constraint.param_upper)
            if np.any(lam < lo) or np.any(lam > hi):
                return None, "parameters outside the constraint's range"
            k = int(np.argmin(m.margins(x) / m.ranges))
            return None, (f'{MARGIN_NAMES[k]} margin {m.margins(x)[k]:.4g} '
                          'is below the margin floor '
                          f'({self.settings.margin_floor:g} of its range)')
        return x, ''

    def atlas_summary(self) -> dict:
        """Chart centres (as constraint parameters), neighbour edges and chart flags."""
        m = self.manifold
        charts = self.atlas.charts
        return {
            'params': [(c.center[m.blocks['lam']] / m.lam_scale).tolist() for c in charts],
            'edges': sorted({(min(c.index, j), max(c.index, j))
                             for c in charts for j in c.neighbours}),
            'expanded': [c.expanded for c in charts],
            'border': [c.border for c in charts],
        }

    def _stats(self, t0: float, created: int, expanded: int, newton: int) -> dict:
        return {'charts_created': created, 'charts_expanded': expanded,
                'charts_total': len(self.atlas), 'newton_iterations': newton,
                'wall_time': time.monotonic() - t0}


def _default_cost(constraint: ParametricConstraint, strategy: Strategy) -> str:
    """Return the paper's choice of c and h for each experiment (Sec. V)."""
    if isinstance(constraint, SliceConstraint):
        return 'so3'
    if isinstance(constraint, SphereConstraint):
        return 'great_circle'
    if isinstance(constraint, FreeConstraint) and strategy is Strategy.GBF:
        return 'squared_euclidean'
    return 'euclidean'
