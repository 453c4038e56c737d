"""
Henderson's higher-dimensional continuation [36]: an atlas of charts grown over M (Sec. IV).

The atlas knows nothing of cable robots: it talks to :class:`~.manifold.Manifold` only.  Charts
are created on the boundary of the charted region, clipped against their neighbours, and a chart
whose domain lies inside its ball is closed.  Neighbouring charts form the graph G of Sec. IV.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import math

import numpy as np

from .chart import Chart, covered_by
from .neighbour_kernels import near, same_sheet, tangent_cosine
from .polytope import Ledger, Polytope
from .spatial_index import SpatialIndex
from .. import settings
from ..manifold.manifold import Manifold, Projection


#: continuation parameters that are user settings, and their rows in :mod:`...settings`
SETTING_OF = {'radius': 'planner.chart_radius', 'epsilon': 'planner.epsilon',
              'max_tangent_angle': 'planner.max_tangent_angle',
              'newton_tolerance': 'planner.newton_tolerance',
              'newton_max_iterations': 'planner.newton_max_iterations'}


def _default(name: str) -> float:
    return settings.row(SETTING_OF[name]).default


@dataclass(frozen=True)
class AtlasParameters:
    """
    Continuation settings.  Lengths are in the manifold's (scaled, unitless) ambient metric.

    radius            r, chart radius
    epsilon           largest distance of a new centre from its parent's tangent plane
    max_tangent_angle largest principal angle [rad] between neighbouring tangent spaces
    newton_tolerance  residual at which a Newton projection has converged
    newton_max_iterations  iterations before a projection is declared failed
    step_halvings     how often an expansion step is halved before the direction is given up
    max_attempts_per_chart  guard on expansion attempts of one chart

    The first five are user settings (defaults and ranges: their rows in :mod:`...settings`).
    """

    radius: float = _default('radius')
    epsilon: float = _default('epsilon')
    max_tangent_angle: float = _default('max_tangent_angle')
    newton_tolerance: float = _default('newton_tolerance')
    newton_max_iterations: int = _default('newton_max_iterations')
    step_halvings: int = 4
    max_attempts_per_chart: int = 400

    def __post_init__(self) -> None:
        for name, setting in SETTING_OF.items():
            settings.check(setting, getattr(self, name))
        if not 0 <= self.step_halvings <= 20:
            raise ValueError(f'step_halvings must be in [0, 20], got {self.step_halvings!r}')
        if not self.max_attempts_per_chart >= 1:
            raise ValueError(f'max_attempts_per_chart must be >= 1, got '
                             f'{self.max_attempts_per_chart!r}')


class AtlasInterrupted(Exception):
    """
    A stop request arrived while a chart was being clipped into the atlas.

    The atlas is then left inconsistent (``consistent`` False: neighbours carry cuts of a chart
    that was never added) and must be dropped; the planner does so.
    """


class Atlas:
    """A growing set of charts on one manifold, with their neighbour graph and a spatial index."""

    def __init__(self, manifold: Manifold, params: AtlasParameters | None = None) -> None:
        self.manifold = manifold
        self.params = params or AtlasParameters()
        self.charts: list[Chart] = []
        self.index = SpatialIndex(manifold.index_dims, manifold.periodic, 2.0 * self.params.radius)
        self._centers = np.empty((64, manifold.ambient_dim))
        self.consistent = True
        self.newton_iterations = 0
        self.failed_projections = 0
        self._cos_max = float(np.cos(self.params.max_tangent_angle))
        #: the bytes the charts' polytopes hold (by far most of an atlas's memory)
        self.memory = Ledger()

    def __len__(self) -> int:
        return len(self.charts)

    @property
    def centers(self) -> np.ndarray:
        """Chart centres, one row per chart (a view)."""
        return self._centers[:len(self.charts)]

    # -- charts -----------------------------------------------------------------------------
    def add_chart(self, x: np.ndarray, parent: Chart | None = None,
                  basis: np.ndarray | None = None,
                  should_stop: Callable[[], bool] = lambda: False) -> Chart:
        """
        Create a chart centred at x (a point of M) and clip it against its neighbours.

        ``should_stop`` is checked between neighbours (in six dimensions one chart may take
        a few hundred milliseconds); a stop raises AtlasInterrupted.
        """
        center = self.manifold.normalize(x)
        if basis is None:
            basis = self.manifold.tangent_basis(center)
        chart = Chart(len(self.charts), center, basis, self.params.radius,
                      Polytope(basis.shape[1], self.params.radius * (1.0 + 1e-6), self.memory))
        others = self.nearby(chart.center, 2.0 * self.params.radius)
        linked, mine, theirs = self._linkable(chart, others, parent)
        for k in np.flatnonzero(linked):
            if should_stop():
                self.consistent = False
                raise AtlasInterrupted('stopped while adding a chart')
            self._clip_pair(chart, others[k], mine[k], theirs[k])
        self._clip_box(chart)
        self.insert(chart)
        return chart

    def insert(self, chart: Chart) -> None:
        """
        Append a chart already clipped against its neighbours.

        It was made by add_chart, or read back from a file by atlas_store.py; its index must
        be the next one.
        """
        if chart.index != len(self.charts):
            raise ValueError(f'chart index {chart.index} is not the next one ({len(self.charts)})')
        if chart.index == len(self._centers):
            self._centers = np.vstack([self._centers, np.empty_like(self._centers)])
        self._centers[chart.index] = chart.center
        self.charts.append(chart)
        self.index.insert(chart.index, chart.center)

    def nearby(self, x: np.ndarray, distance: float) -> list[Chart]:
        """Charts whose centre is within ``distance`` of x."""
        ids = near(self._centers, np.asarray(self.index.candidates(x, distance), dtype=int),
                   x, self.manifold.periodic, distance)
        if ids.size == 0:
            return []
        gaps = np.linalg.norm(self.manifold.difference(self._centers[ids], x), axis=1)
        return [self.charts[i] for i in ids[gaps < distance]]

    def chart_covering(self, x: np.ndarray) -> Chart | None:
        """
        Return the nearest chart whose ball covers x and whose centre connects to x, or None.

        Connected means the manifold's ``connects``: a chart across a thin infeasible strip
        covers x without reaching it.  The nearest covering chart is tried first, and the
        others (nearest first) only if it does not connect: usually one segment is checked.
        """
        charts = self.nearby(x, self.params.radius + 1e-12)
        charts = [c for c, ok in zip(charts, covered_by(self.manifold, charts, x,
                                                        self.params.epsilon)) if ok]
        if not charts:
            return None
        centres = np.array([c.center for c in charts])
        order = np.argsort(np.linalg.norm(self.manifold.difference(centres, x), axis=1),
                           kind='stable')
        for tried in (order[:1], order[1:]):
            ok = self.manifold.connects_many(centres[tried],
                                             np.repeat(x[None], len(tried), axis=0))
            if ok.any():
                return charts[int(tried[np.argmax(ok)])]
        return None

    def _linkable(self, chart: Chart, others: list[Chart], parent: Chart | None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Tell for each nearby chart whether it becomes a neighbour of ``chart`` (all at once).

        The parent always does; any other must map the same sheet of M (Henderson's neighbour
        test: tangent spaces within max_tangent_angle, each centre within epsilon of the other's
        tangent plane), and the manifold must connect its centre to the new one.  Returns that
        mask and, per nearby chart, phi of its centre in ``chart`` and phi of the new centre in
        it (the cuts of :meth:`_clip_pair`).
        """
        k = chart.basis.shape[1]
        if not others:
            return np.zeros(0, dtype=bool), np.zeros((0, k)), np.zeros((0, k))
        m = self.manifold
        centers = np.array([o.center for o in others])
        sheet, mine, theirs = same_sheet(chart.center, chart.basis, centers,
                                         np.array([o.basis for o in others]), m.periodic,
                                         self.params.epsilon, self._cos_max)
        is_parent = np.array([o is parent for o in others])
        linked = ~is_parent & sheet
        if linked.any():
            linked[linked] = m.connects_many(centers[linked],
                                             np.broadcast_to(chart.center, centers[linked].shape))
        return linked | is_parent, mine, theirs

    def _clip_box(self, chart: Chart) -> None:
        """
        Cut the domain by the search box, linearised at the centre: x_c + basis u within bounds.

        Only bounds the ball could reach are used; a chart cut this way is a border chart.  The
        expansion still checks every new centre against the exact box.
        """
        reach = np.linalg.norm(chart.basis, axis=1) * chart.radius
        finite = ~self.manifold.periodic
        for sign, bound in ((1.0, self.manifold.upper), (-1.0, self.manifold.lower)):
            slack = sign * (bound - chart.center)
            for j in np.flatnonzero(finite & np.isfinite(bound) & (slack < reach)):
                if chart.domain.clip(sign * chart.basis[j], max(slack[j], 0.0)):
                    chart.border = True

    @staticmethod
    def _clip_pair(a: Chart, b: Chart, t_ab: np.ndarray, t_ba: np.ndarray) -> None:
        """
        Cut both domains by the plane where the two balls meet, and link the charts.

        ``t_ab`` is phi of b's centre in a, ``t_ba`` phi of a's centre in b.
        """
        for p, q, t in ((a, b, t_ab), (b, a, t_ba)):
            p.domain.clip(t, 0.5 * (t @ t + p.radius ** 2 - q.radius ** 2))
        a.neighbours.add(b.index)
        b.neighbours.add(a.index)

    # -- expansion ----------------------------------------------------------------------------
    def expand(self, chart: Chart, should_stop: Callable[[], bool] = lambda: False) -> list[Chart]:
        """
        Grow new charts from the boundary of ``chart`` until it is closed; returns them.

        Farthest vertex first: each step removes the most uncovered part of the domain, which
        keeps the atlas sparse (projecting every outside vertex at once makes it denser).
        """
        created: list[Chart] = []
        for _ in range(self.params.max_attempts_per_chart):
            if chart.expanded or should_stop():
                return created
            new = self.expand_once(chart, should_stop=should_stop)
            if new is not None:
                created.append(new)
        # degenerate domain: stop expanding it, but never call it closed
        chart.border = chart.expanded = chart.incomplete = True
        return created

    def expand_once(self, chart: Chart, toward: np.ndarray | None = None,
                    should_stop: Callable[[], bool] = lambda: False) -> Chart | None:
        """
        One expansion step from the boundary of ``chart``: the new chart, or None.

        The direction is that of a domain vertex outside the ball: the farthest one, or, given
        tangent coordinates ``toward``, the one best aligned with them (greedy growth towards a
        goal).  The step is halved when the projection fails, leaves the search box, lands more
        than epsilon from the tangent plane, or on a tangent space turned more than
        max_tangent_angle.  A direction that fails at every step length is cut off the domain,
        and the chart marked border.  A chart with no vertex left outside its ball is closed
        (``expanded``).
        """
        r = chart.radius
        vertices = chart.domain.vertices
        norms = np.linalg.norm(vertices, axis=1)
        outside = norms > r * (1.0 + 1e-9)
        if not outside.any():
            chart.expanded = True
            return None
        length = 0.0 if toward is None else math.sqrt(toward @ toward)  # np.linalg.norm's
        if not length > 0.0:
            score = norms
        else:
            score = (vertices @ toward) / (norms * length)
        i = int(np.argmax(np.where(outside, score, -np.inf)))
        direction = vertices[i] / norms[i]
        new = self._step(chart, direction, should_stop)
        if new is None:
            chart.domain.clip(direction, r * 0.5 ** self.params.step_halvings)
            chart.border = True
        return new

    def _step(self, chart: Chart, direction: np.ndarray,
              should_stop: Callable[[], bool]) -> Chart | None:
        """Try the expansion step along ``direction``, halving it; the new chart or None."""
        p = self.params
        step = chart.radius
        for _ in range(p.step_halvings + 1):
            proj = chart.psi(self.manifold, step * direction, p.newton_tolerance,
                             p.newton_max_iterations)
            self.newton_iterations += proj.iterations
            new = self._accept(chart, proj, should_stop)
            if new is not None:
                return new
            step *= 0.5
        return None

    def _accept(self, chart: Chart, proj: Projection,
                should_stop: Callable[[], bool]) -> Chart | None:
        """Return a new chart at a projected point, if it passes the continuation checks."""
        if not (proj.converged and self.manifold.in_bounds(proj.x)):
            self.failed_projections += 1
            return None
        x = self.manifold.normalize(proj.x)
        if chart.distance_to_tangent(self.manifold, x) > self.params.epsilon:
            return None
        basis = self.manifold.tangent_basis(x)
        if tangent_cosine(chart.basis, basis) < self._cos_max:
            return None
        if not self.manifold.connects(chart.center, x):
            return None
        return self.add_chart(x, parent=chart, basis=basis, should_stop=should_stop)
