"""
Collision-free motions: certified between their samples, and forbidden transitions (Sec. IV).

Bohigas et al. take collisions into the search as chart-to-chart transitions of infinite cost.
:class:`~..model.collision.CollisionModel` gives distances at poses; this module decides it for a
*motion*: poses joined, each to the next, by the shortest motion (p linear, R along the
geodesic), the motion that path samples and trajectory knots stand for.  No distance changes
faster than :meth:`~..model.collision.CollisionModel.motion_bound` allows, so an interval whose
end margins m0 + m1 exceed the bound of its motion is collision-free all along; other intervals
are split, at their samples and then between them, until every piece is certified or a pose in
collision is found.  So a path passes only if it is collision-free everywhere, not only at its
samples; one whose clearance is too small for :data:`MAX_SPLITS` halvings of a step fails.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..model.collision import CollisionModel, CollisionReport, describe_pair, KINDS, PoseState
from ..model.kernels import step_angles
from ..model.orientation import geodesic_midpoint

#: halvings of one step between samples before its clearance counts as too small to certify
MAX_SPLITS = 6
_CABLES = KINDS.index('cable_cable')
_OBSTACLES = [KINDS.index('cable_obstacle'), KINDS.index('platform_obstacle')]


@dataclass(frozen=True)
class MotionCheck:
    """
    Outcome of :func:`check_motion`; ``reason`` says what failed first ('' when ok).

    distance (5,) and pair (5, 2): per kind of KINDS, the least distance [m] over the poses
    evaluated, and its pair (as in a CollisionReport); poses_checked counts them.
    """

    ok: bool
    reason: str
    distance: np.ndarray
    pair: np.ndarray
    thresholds: np.ndarray
    obstacle_names: tuple[str, ...]
    poses_checked: int

    @property
    def min_cable_distance(self) -> float:
        """Return the least distance between two cables that share no anchor [m]."""
        return float(self.distance[_CABLES])

    @property
    def min_obstacle_distance(self) -> float:
        """Return the least distance of a cable or the platform to an obstacle [m]."""
        return float(np.min(self.distance[_OBSTACLES]))

    def closest(self) -> str:
        """Return one line naming the pair of least margin and its distance."""
        return describe_pair(self.distance, self.pair, self.thresholds, self.obstacle_names)

    def summary(self) -> dict[str, float | str | None]:
        """Return the distances a plan reports (None: nothing of that kind is checked)."""
        def finite(value: float) -> float | None:
            return value if np.isfinite(value) else None

        return {'min_cable_distance': finite(self.min_cable_distance),
                'min_obstacle_distance': finite(self.min_obstacle_distance),
                'closest_pair': self.closest(),
                'collision_distances': {k: finite(float(d)) for k, d in zip(KINDS, self.distance)}}


class _Least:
    """The least distance of each kind over every pose evaluated so far, with its pair."""

    def __init__(self, model: CollisionModel) -> None:
        self.model = model
        self.distance = np.full(len(KINDS), np.inf)
        self.pair = np.full((len(KINDS), 2), -1, dtype=int)
        self.count = 0

    def evaluate(self, positions: np.ndarray, rotations: np.ndarray) -> CollisionReport:
        """Return the report of poses (B, ...), keeping the least distances."""
        report = self.model.query(positions, rotations)
        self.count += len(positions)
        k = np.argmin(report.distance, axis=0)
        rows = report.distance[k, np.arange(len(KINDS))]
        better = rows < self.distance
        self.distance[better] = rows[better]
        self.pair[better] = report.pair[k[better], np.flatnonzero(better)]
        return report

    def result(self, reason: str) -> MotionCheck:
        return MotionCheck(not reason, reason, self.distance.copy(), self.pair.copy(),
                           self.model.thresholds, self.model.obstacle_names, self.count)


def _certified(margin_a: np.ndarray, margin_b: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """Tell per interval whether m_a + m_b > bound for every kind (unchecked kinds are +inf)."""
    return np.all((margin_a + margin_b > bound) | np.isposinf(margin_a), axis=-1)


def _steps(p: np.ndarray, rot: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the translation and the rotation angle of each step k -> k + 1 (N,).

    The samples are those of motions of ``sizes`` samples, end to end: the step is zero at each
    motion's last sample (no step between two motions).
    """
    moved = np.zeros(len(p))
    turned = np.zeros(len(p))
    if len(p) > 1:
        moved[:-1] = np.linalg.norm(np.diff(p, axis=0), axis=1)
        turned[:-1] = step_angles(rot)
        last = np.cumsum(sizes) - 1
        moved[last], turned[last] = 0.0, 0.0
    return moved, turned


class _Motions:
    """
    Several motions certified together, their samples end to end (one query per round).

    p (N, 3), rot (N, 3, 3): the samples of motions of ``sizes`` (M,) samples, one after the
    other; ``steps``: what :func:`_steps` gives of them, when known.  ``motion`` (N,) tells
    which motion each sample belongs to; an interval between two samples of different motions is
    never formed.  ``reasons`` (M,): why each motion failed ('' if not).  Margins and pose states
    are known at the samples evaluated so far.
    """

    def __init__(self, least: _Least, p: np.ndarray, rot: np.ndarray, sizes: np.ndarray,
                 steps: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.least = least
        self.p, self.rot = p, rot
        self.first = np.cumsum(sizes) - sizes
        self.motion = np.repeat(np.arange(len(sizes)), sizes)
        self.steps = steps or _steps(p, rot, sizes)
        n, pairs = len(self.p), len(least.model.pair_i)
        self.margins = np.full((n, len(KINDS)), np.nan)
        self.states = PoseState.filled(n, pairs, np.nan)
        self.reasons = [''] * len(sizes)
        self.failed = np.zeros(len(sizes), bool)

    def alive(self, samples: np.ndarray) -> np.ndarray:
        """Tell per sample whether its motion has not failed yet."""
        return ~self.failed[self.motion[samples]]

    def fail(self, m: int, reason: str) -> None:
        """Fail motion m (the first reason of a motion is kept)."""
        if not self.failed[m]:
            self.failed[m] = True
            self.reasons[m] = reason

    def know(self, samples: np.ndarray, margins: np.ndarray, states: PoseState) -> None:
        """Set the margins and pose states of samples."""
        self.margins[samples] = margins
        self.states.put(samples, states)

    def evaluate(self, samples: np.ndarray) -> None:
        """Evaluate samples; a sample in collision fails its motion."""
        if samples.size == 0:
            return
        report = self.least.evaluate(self.p[samples], self.rot[samples])
        self.know(samples, report.margins,
                  self.least.model.pose_state(self.p[samples], self.rot[samples]))
        for row in np.flatnonzero(~report.collision_free):
            k = int(samples[row])
            m = int(self.motion[k])
            if not self.failed[m]:
                self.fail(m, f'sample {k - self.first[m]} collides: {report.describe(row)}')

    def fail_step(self, k: int, reason: str) -> None:
        """Fail the motion of step k -> k + 1."""
        m = int(self.motion[k])
        self.fail(m, f'the motion between samples {k - self.first[m]} and '
                     f'{k - self.first[m] + 1} {reason}')

    def certify(self, known: np.ndarray, max_splits: int) -> list[str]:
        """
        Certify every motion from the samples ``known`` (margins set), splitting as needed.

        An interval between two known samples is bounded by the path lengths of the samples
        between them (translation and rotation summed step by step).
        """
        if len(self.p) < 2:
            return self.reasons
        model = self.least.model
        moved, turned = (np.concatenate([[0.0], np.cumsum(step[:-1])]) for step in self.steps)
        while True:
            i, j = known[:-1], known[1:]
            pending = np.flatnonzero((self.motion[i] == self.motion[j]) & self.alive(i))
            i, j = i[pending], j[pending]
            bound = model.motion_bound(self.p[i], self.rot[i], self.p[j], self.rot[j],
                                       (moved[j] - moved[i], turned[j] - turned[i]),
                                       (self.states[i], self.states[j]))
            bad = ~_certified(self.margins[i], self.margins[j], bound)
            wide = bad & (j - i > 1)
            if not wide.any():
                self._split(i[bad], max_splits)
                return self.reasons
            mids = (i[wide] + j[wide]) // 2
            self.evaluate(mids)
            known = np.union1d(known, mids)

    def _split(self, gaps: np.ndarray, max_splits: int) -> None:
        """Certify the steps k -> k + 1 (k in ``gaps``) by halving them, or fail them."""
        model = self.least.model
        a = (self.p[gaps], self.rot[gaps], self.margins[gaps], self.states[gaps])
        b = (self.p[gaps + 1], self.rot[gaps + 1], self.margins[gaps + 1], self.states[gaps + 1])
        owner = gaps
        for _ in range(max_splits):
            if owner.size == 0:
                return
            pm, rm = 0.5 * (a[0] + b[0]), geodesic_midpoint(a[1], b[1])
            report = self.least.evaluate(pm, rm)
            mid = (pm, rm, report.margins, model.pose_state(pm, rm))
            for row in np.flatnonzero(~report.collision_free):
                self.fail_step(int(owner[row]), f'collides: {report.describe(row)}')
            keep = self.alive(owner)
            left, right = (keep & ~_certified(u[2], v[2], model.motion_bound(
                u[0], u[1], v[0], v[1], states=(u[3], v[3])))
                for u, v in ((a, mid), (mid, b)))
            a, b = ([np.concatenate([x[left], y[right]]) for x, y in zip(u[:3], v[:3])]
                    + [PoseState.concatenate([u[3][left], v[3][right]])]
                    for u, v in ((a, mid), (mid, b)))
            owner = np.concatenate([owner[left], owner[right]])
        for k, worst in zip(owner, np.minimum(a[2], b[2])):
            kind = KINDS[int(np.argmin(worst))]
            self.fail_step(int(k), f'keeps too little {kind} clearance '
                                   f'({np.min(worst) * 1e3:.3g} mm) to be certified '
                                   'collision-free')


def check_motion(model: CollisionModel, positions: np.ndarray, rotations: np.ndarray,
                 dense: bool = True, max_splits: int = MAX_SPLITS) -> MotionCheck:
    """
    Certify that the motion through poses (N, 3), (N, 3, 3) is collision-free all along.

    ``dense``: every sample is evaluated, and the distances reported are those of the whole
    motion; otherwise samples are evaluated only where the bounds need them (the same verdict,
    the distances of the poses evaluated).
    """
    least = _Least(model)
    if len(positions) == 0:
        return least.result('no poses to check')
    p = np.asarray(positions, float).reshape(-1, 3)
    motions = _Motions(least, p, np.asarray(rotations, float).reshape(-1, 3, 3),
                       np.array([len(p)]))
    n = len(p)
    known = np.arange(n) if dense else np.unique([0, n - 1])
    motions.evaluate(known)
    return least.result(motions.certify(known, max_splits)[0])


@dataclass(frozen=True)
class MotionBatch:
    """
    Motions end to end: samples p (N, 3) [m], rot (N, 3, 3), ``sizes`` (M,) samples each.

    ``steps`` (moved, turned) (N,): the translation [m] and the rotation angle [rad] from each
    sample to the next of its motion, 0 at a motion's last sample (what :func:`_steps` gives).
    """

    p: np.ndarray
    rot: np.ndarray
    sizes: np.ndarray
    steps: tuple[np.ndarray, np.ndarray]

    @staticmethod
    def of(motions: Sequence[tuple[np.ndarray, np.ndarray]]) -> MotionBatch:
        """Return the batch of motions given one by one (poses (N_k, 3), (N_k, 3, 3))."""
        sizes = np.array([len(p) for p, _ in motions])
        p = np.concatenate([np.asarray(q, float).reshape(-1, 3) for q, _ in motions])
        rot = np.concatenate([np.asarray(r, float).reshape(-1, 3, 3) for _, r in motions])
        return MotionBatch(p, rot, sizes, _steps(p, rot, sizes))

    @cached_property
    def tips(self) -> np.ndarray:
        """Return the first and the last sample of every motion, in that order (2M,)."""
        last = np.cumsum(self.sizes) - 1
        out = np.empty(2 * len(last), dtype=np.int64)
        out[0::2], out[1::2] = last - self.sizes + 1, last
        return out


def motions_collision_free(model: CollisionModel, motions: MotionBatch,
                           ends: tuple[np.ndarray, PoseState] | None = None,
                           max_splits: int = MAX_SPLITS
                           ) -> tuple[list[bool], tuple[np.ndarray, PoseState]]:
    """
    Tell for each motion of a batch whether it is collision-free all along.

    First each motion's ends are evaluated (one query for all): their margins certify most
    motions at once.  The others have every sample evaluated (one query), and their steps that
    the bounds still do not certify are halved (:class:`_Motions`).  ``ends``: the samples
    ``motions.tips``, when the caller knows them all: margins (2M, 5) and their
    :class:`~..model.collision.PoseState`; None evaluates them here.  Returns the verdicts and
    the ends.
    """
    p, rot, sizes, steps = motions.p, motions.rot, motions.sizes, motions.steps
    tips = motions.tips
    first, last = tips[0::2], tips[1::2]
    if ends is None:
        ends = model.query(p[tips], rot[tips]).margins, model.pose_state(p[tips], rot[tips])
    margins, states = ends
    bound = model.motion_bound(p[first], rot[first], p[last], rot[last],
                               tuple(np.add.reduceat(step, first) for step in steps),
                               (states[0::2], states[1::2]))
    clear = np.all(margins > 0.0, axis=1).reshape(-1, 2).all(axis=1)
    verdicts = clear & _certified(margins[0::2], margins[1::2], bound)
    rest = np.flatnonzero(clear & ~verdicts)
    if rest.size:
        rows = np.isin(np.repeat(np.arange(len(sizes)), sizes), rest)
        batch = _Motions(_Least(model), p[rows], rot[rows], sizes[rest],
                         tuple(step[rows] for step in steps))
        ends_rest = np.ravel(np.column_stack([batch.first, batch.first + sizes[rest] - 1]))
        pick = np.ravel(np.column_stack([2 * rest, 2 * rest + 1]))
        batch.know(ends_rest, margins[pick], states[pick])
        inner = np.ones(len(batch.p), bool)
        inner[ends_rest] = False
        batch.evaluate(np.flatnonzero(inner))
        verdicts[rest] = [not reason for reason in batch.certify(np.arange(len(batch.p)),
                                                                 max_splits)]
    return verdicts.tolist(), (margins, states)


class _Points:
    """Margins (5,) and pose states of points of M, one row per point, found by its bytes."""

    def __init__(self, pairs: int) -> None:
        self.pairs = pairs
        self.rows: dict[bytes, int] = {}
        self.margins = np.full((0, len(KINDS)), np.nan)
        self.states = PoseState.filled(0, pairs, np.nan)

    def __contains__(self, key: bytes) -> bool:
        return key in self.rows

    def row(self, key: bytes) -> int:
        """Return the row of a point, a new one (margins NaN) if it has none yet."""
        if key not in self.rows:
            self.rows[key] = len(self.rows)
            if len(self.rows) > len(self.margins):
                grow = max(64, len(self.margins))
                self.margins = np.vstack([self.margins, np.full((grow, len(KINDS)), np.nan)])
                self.states = PoseState.concatenate(
                    [self.states, PoseState.filled(grow, self.pairs, np.nan)])
        return self.rows[key]


class CollisionGuard:
    """
    The search's transition check: an edge is allowed when its motion is collision-free.

    ``poses(edges)`` gives the poses of edges (pairs of points of M) as a
    :class:`MotionBatch`, sampled at the step the edges' feasibility is checked at;
    ``siblings(x)`` the points x has edges to (the neighbours of the chart centred there).  An
    edge is certified together with the other unknown edges of its start and of the points new
    to the guard among its start's neighbours (charts just created, whose edges the search is
    likely to check next), in one batch: one batch a call costs less than a call an edge, though
    the search checks only the edges it settles charts over.  Verdicts are kept per pair of
    points (both ways), margins and pose states per point: an edge is certified once however
    often the search asks, a point evaluated once.
    """

    def __init__(self, model: CollisionModel,
                 poses: Callable[[list[tuple[np.ndarray, np.ndarray]]], MotionBatch],
                 siblings: Callable[[np.ndarray], list[np.ndarray]] = lambda x: []) -> None:
        self.model = model
        self.poses = poses
        self.siblings = siblings
        self._verdicts: dict[tuple[bytes, bytes], bool] = {}
        self._points = _Points(len(model.pair_i))

    @staticmethod
    def _key(xa: np.ndarray, xb: np.ndarray) -> tuple[bytes, bytes]:
        ka, kb = xa.tobytes(), xb.tobytes()
        return (ka, kb) if ka <= kb else (kb, ka)

    def __call__(self, xa: np.ndarray, xb: np.ndarray) -> bool:
        """Tell whether the motion from xa to xb is collision-free."""
        key = self._key(xa, xb)
        if key not in self._verdicts:
            edges = {key: (xa, xb)}
            around = self.siblings(xa)
            for x in [xa] + [y for y in around + [xb] if y.tobytes() not in self._points]:
                for y in (around if x is xa else self.siblings(x)):
                    k = self._key(x, y)
                    if k not in self._verdicts and k not in edges:
                        edges[k] = (x, y)
            self._certify(list(edges.values()))
        return self._verdicts[key]

    def certify_all(self, edges: list[tuple[np.ndarray, np.ndarray]],
                    batch: int = 256) -> None:
        """Certify every edge (pair of points) without a verdict yet, in batches."""
        unknown = list({self._key(xa, xb): (xa, xb) for xa, xb in edges
                        if self._key(xa, xb) not in self._verdicts}.values())
        for first in range(0, len(unknown), batch):
            self._certify(unknown[first:first + batch])

    def _certify(self, edges: list[tuple[np.ndarray, np.ndarray]]) -> None:
        """
        Certify edges (pairs of points) in one batch.

        A point new to the guard is evaluated once, at the first sample of its first edge that
        starts there (or the last of one that ends there).
        """
        motions = self.poses(edges)
        points = self._points
        rows = np.array([points.row(x.tobytes()) for edge in edges for x in edge])
        new, at = np.unique(rows, return_index=True)
        fresh = np.isnan(points.margins[new]).any(axis=1)
        if fresh.any():
            new, at = new[fresh], motions.tips[at[fresh]]
            p, rot = motions.p[at], motions.rot[at]
            points.margins[new] = self.model.query(p, rot).margins
            points.states.put(new, self.model.pose_state(p, rot))
        verdicts, _ = motions_collision_free(self.model, motions,
                                             (points.margins[rows], points.states[rows]))
        for (xa, xb), verdict in zip(edges, verdicts):
            self._verdicts[self._key(xa, xb)] = verdict

    def forget(self) -> None:
        """Drop every verdict and margin (after the scene changed, or with the atlas)."""
        self._verdicts.clear()
        self._points = _Points(len(self.model.pair_i))

    def __len__(self) -> int:
        return len(self._verdicts)
