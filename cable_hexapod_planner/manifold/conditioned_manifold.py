"""
A well-conditioned equivalent of the navigation manifold (Eq. 13 with Eq. 14), used for planning.

Written literally, Eqs. 5-6 are stiff for these robots (E mixes 1e4 and 1e10 in SI, B = J^T E J
spans eigenvalues 1e3..4e8), and Newton projections on the literal x leave their basin after
about 0.01 rad of rotation.  This formulation describes the same set of poses with the same
topology, but with every stiff quantity eliminated:

* d_i, f0 and v_i are explicit functions of the pose wherever J is non-singular (everywhere on
  the C-space): f0 = J^-1 w0 (Eq. 4) and v_ii = |row i of J^-1 L| with L L^T = E^-1, solved by
  :func:`~.feasibility.margins_with_jacobian`, never through B.
* Each of the 24 margins y_k of Eqs. 3, 8, 9 gets a slack z_k with  y_k / Delta_k = exp(-z_k),
  Delta_k the width of its limit interval.  Like g, s, t of Eqs. 10-12 (s = 1 / y), z never lets
  y reach zero on M, so continuation cannot leave the C-space; unlike them it grows like log(1/y),
  not 1/y, so charts near the boundary do not shrink to nothing.

Variables, in the unitless ambient metric the atlas uses (``layout``):
  lam    the constraint's parameters (Eq. 14); lengths divided by the platform radius rho
  pose   p / rho and tau = (phi, theta, sigma) [rad]: one rho of translation weighs like one
         radian of rotation, which moves the platform anchors by about rho
  slack  w * z: the weight w (``slack_weight``) sets how much the closeness to the C-space
         boundary counts in chart sizes; 0.1-0.3 keeps charts large in the interior while two
         sheets on either side of an infeasible strip (their tangents point opposite ways in z)
         are never mistaken for neighbours.

The search box bounds z by -ln(margin_floor): a path is sought among poses whose every margin
is at least ``margin_floor`` times its interval, and "no path" is proved at that resolution.

Because every variable is a function of lam, M is the graph of X(lam): the Newton projection
orthogonal to a chart solves only k equations in lam (:meth:`project`), and the tangent space is
the span of dX/dlam.  The generic n-dimensional Newton of the base class gives the same points.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from .conditioned_kernels import (edge_poses, edges_in_box, interpolate_rows, lift_many,
                                  ManifoldArrays, on_one_side, project)
from .manifold import Layout, Manifold, Projection, wrap_angles
from ..model.constraints import ParametricConstraint
from ..model.feasibility import margin_widths, margins_with_jacobian, N_MARGINS
from ..model.linalg import orthonormal_columns
from ..model.robot import HexapodRobot, ModelError
from ..settings import check

_ANGLE_PERIODIC = np.array([True, False, True])
#: how many recent lifts are remembered (by their normalised lambda)
_RECENT_LIFTS = 64  # phi and sigma are periodic, theta is not


class ConditionedNavigationManifold(Manifold):
    """M = {x : pose = Omega(lam), y(pose) / Delta = exp(-z)} for a parametric constraint."""

    def __init__(self, robot: HexapodRobot, constraint: ParametricConstraint,
                 slack_weight: float = 0.2, margin_floor: float = 1e-3,
                 edge_step: float = 0.01) -> None:
        check('planner.slack_weight', slack_weight)
        check('planner.margin_floor', margin_floor)
        self.robot = robot
        self.constraint = constraint
        self.slack_weight = float(slack_weight)
        self.margin_floor = float(margin_floor)
        if not 0.0 < edge_step <= 1.0:
            raise ValueError(f'edge_step must be in (0, 1], got {edge_step}')
        self.edge_step = float(edge_step)
        self.rho = robot.platform_radius
        k = len(constraint.param_names)
        self.dim = k
        self.layout = Layout([('lam', (k,)), ('position', (3,)), ('angles', (3,)),
                              ('slack', (N_MARGINS,))])
        self.blocks = {name: self.layout.block_slice(name) for name in self.layout.names}
        start = self.ambient_dim = self.layout.size
        is_length = np.isin(constraint.param_names, ('x', 'y', 'z'))
        self.lam_scale = np.where(is_length, 1.0 / self.rho, 1.0)
        self.periodic = np.zeros(start, dtype=bool)
        self.periodic[self.blocks['lam']] = constraint.param_periodic
        self.periodic[self.blocks['angles']] = _ANGLE_PERIODIC
        self.lower = np.full(start, -np.inf)
        self.upper = np.full(start, np.inf)
        self.lower[self.blocks['lam']] = np.asarray(constraint.param_lower) * self.lam_scale
        self.upper[self.blocks['lam']] = np.asarray(constraint.param_upper) * self.lam_scale
        self.lower[self.periodic] = -np.inf
        self.upper[self.periodic] = np.inf
        self.upper[self.blocks['slack']] = self.slack_weight * -np.log(self.margin_floor)
        self.ranges = margin_widths(robot)
        self._arrays = ManifoldArrays(robot, constraint, self.lam_scale, self.rho, self.ranges,
                                      self.slack_weight, self.periodic)
        self._recent: OrderedDict[bytes, tuple[np.ndarray, np.ndarray]] = OrderedDict()

    @property
    def index_dims(self) -> np.ndarray:
        """
        Return the coordinates the spatial index hashes.

        They are the parameters lambda (the first block, at most four).
        """
        return np.arange(min(self.dim, 4))

    # -- the graph X(lam) ---------------------------------------------------------------------
    def lift_with_jacobian(self, lam: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """
        X(lam) and dX/dlam, or None where some margin is not positive (off the C-space).

        Recent lifts are remembered: the atlas asks for the tangent space of the point a
        projection has just produced.
        """
        hit = self._recent.get(lam.tobytes())
        if hit is not None:
            return hit
        xs, dxs, ok = self.lift_many_with_jacobian(lam[None])
        return (xs[0], dxs[0]) if ok[0] else None

    def lift_many_with_jacobian(
            self, lams: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """X (B, n) and dX/dlam (B, n, k) at many lam (B, k), and which of them are on M (B,)."""
        x, dx, ok = lift_many(self._arrays, lams)
        for i in np.flatnonzero(ok):
            self._remember(x[i], dx[i])
        return x, dx, ok

    def _remember(self, x: np.ndarray, dx: np.ndarray) -> None:
        """Keep a recent lift, by its normalised lambda."""
        self._recent[self.params(x).tobytes()] = (x, dx)
        while len(self._recent) > _RECENT_LIFTS:
            self._recent.popitem(last=False)

    def lift(self, lam: np.ndarray) -> np.ndarray:
        """
        Return the point of M over constraint parameters lam.

        ModelError if the pose is infeasible.
        """
        out = self.lift_with_jacobian(np.asarray(lam, float))
        if out is None:
            raise ModelError('pose is not wrench-feasible: '
                             'it has no point on the navigation manifold')
        return out[0]

    def params(self, x: np.ndarray) -> np.ndarray:
        """Constraint parameters lam of an ambient point (or of rows of them)."""
        return x[..., self.blocks['lam']] / self.lam_scale

    def pose(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(p [m], tau [rad]) of an ambient point (or of rows of them)."""
        return x[..., self.blocks['position']] * self.rho, x[..., self.blocks['angles']]

    def margins(self, x: np.ndarray) -> np.ndarray:
        """Return the 24 margins encoded by the slack block (SI units)."""
        return self.ranges * np.exp(-x[self.blocks['slack']] / self.slack_weight)

    # -- implicit form F(x) = 0 -------------------------------------------------------------
    def F(self, x: np.ndarray) -> np.ndarray:
        lam = self.params(x)
        p_c, tau_c = self.constraint.pose(lam)
        p, tau = self.pose(x)
        res_pose = np.concatenate([(p - p_c) / self.rho,
                                   wrap_angles(tau - tau_c, _ANGLE_PERIODIC)])
        margins, _ = margins_with_jacobian(self.robot, p, tau)
        res_slack = margins / self.ranges - np.exp(-x[self.blocks['slack']] / self.slack_weight)
        return np.concatenate([res_pose, res_slack])

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        b = self.blocks
        lam = self.params(x)
        p, tau = self.pose(x)
        margins, dmargins = margins_with_jacobian(self.robot, p, tau)
        d_pose = self.constraint.pose_jacobian(lam)
        jac = np.zeros((6 + N_MARGINS, self.ambient_dim))
        jac[:3, b['lam']] = -d_pose[:3] / self.rho / self.lam_scale
        jac[3:6, b['lam']] = -d_pose[3:] / self.lam_scale
        jac[0:3, b['position']] = np.eye(3)
        jac[3:6, b['angles']] = np.eye(3)
        dm = dmargins / self.ranges[:, None]
        jac[6:, b['position']] = dm[:, :3] * self.rho
        jac[6:, b['angles']] = dm[:, 3:]
        z = x[b['slack']] / self.slack_weight
        jac[6:, b['slack']] = np.diag(np.exp(-z) / self.slack_weight)
        return jac

    # -- exact fast paths using the graph structure -------------------------------------------
    def tangent_basis(self, x: np.ndarray) -> np.ndarray:
        out = self.lift_with_jacobian(self.params(x))
        if out is None:
            return super().tangent_basis(x)
        return orthonormal_columns(out[1])

    def project(self, center: np.ndarray, basis: np.ndarray, u: np.ndarray, tol: float = 1e-10,
                max_iter: int = 30, max_step: float = np.inf) -> Projection:
        """
        Return psi(u) by Newton on the k equations basis^T (X(lam) - center) = u in lam.

        Every iterate is exactly on M; a step that leaves the C-space (X undefined) is halved
        up to six times before the projection is declared failed.  So is a residual that stops
        decreasing: inside its basin Newton's residual falls at every step, and a projection
        that leaves it would otherwise spend all ``max_iter`` iterations there.  The iteration
        is one compiled call (conditioned_kernels.py); the lift it ends on is remembered.
        """
        x, dx, converged, iterations, residual, lifted = project(
            self._arrays, center, basis, u, tol, max_iter, max_step)
        if lifted:
            self._remember(x, dx)
        return Projection(x, converged, iterations, residual)

    def interpolate(self, xa: np.ndarray, xb: np.ndarray, t: float) -> np.ndarray | None:
        """
        Return the point of M over the straight segment in lam (angles wrapped).

        None if it is off C.
        """
        points = self.interpolate_many(xa, xb, np.array([t]))
        return None if points is None else points[0]

    def pose_rows(self, lams: np.ndarray) -> np.ndarray:
        """
        Return rows of x over lambda (B, k) as far as the poses give them: the slack block NaN.

        Enough for a cost of the pose (position and angles), without the margins; not points
        of M (:meth:`interpolate_rows` lifts them).
        """
        p, tau = self.constraint.pose(lams)
        b = self.blocks
        x = np.full((len(lams), self.ambient_dim), np.nan)
        x[:, b['lam']] = lams * self.lam_scale
        x[:, b['position']] = p / self.rho
        x[:, b['angles']] = tau
        return wrap_angles(x, self.periodic)

    def segment_params(self, xa: np.ndarray, xb: np.ndarray, ts: np.ndarray) -> np.ndarray:
        """
        Return lambda_a + t (lambda_b - lambda_a) (angles wrapped) at every t.

        xa and xb are points, or rows of points, one per t.
        """
        la, delta = self._segment_steps(xa, xb)
        return la + np.asarray(ts, float)[:, None] * delta

    def _segment_steps(self, xa: np.ndarray, xb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return lambda_a and lambda_b - lambda_a (angles wrapped) of points or rows of them."""
        la = self.params(xa)
        return la, wrap_angles(self.params(xb) - la,
                               np.asarray(self.constraint.param_periodic, bool))

    def edge_poses(self, xa: np.ndarray, xb: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """
        Return the poses of the straight segments in lambda from rows of xa to rows of xb.

        Sampled as :meth:`connects` samples them (every ``edge_step`` in the scaled lambda,
        ends included), end to end: positions (N, 3) [m], rotations (N, 3, 3), the count per
        edge, and the steps: per sample the translation [m] and the rotation angle [rad] to the
        next sample of its edge (0 at an edge's last).  One compiled call.
        """
        lam = self.blocks['lam']
        p, rot, counts, moved, turned = edge_poses(self._arrays, xa[:, lam], xb[:, lam],
                                                   self.edge_step)
        return p, rot, counts, (moved, turned)

    def interpolate_rows(self, xa: np.ndarray, xb: np.ndarray,
                         ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the points of M over lam_a + t (lam_b - lam_a), row by row, in one compiled call.

        The side of a point in the search box (every margin at least the floor) is the sign
        of det J, which no path on M changes; outside it the side is 0 and the row NaN.
        """
        la, delta = self._segment_steps(xa, xb)
        return interpolate_rows(self._arrays, la, delta, ts, self.margin_floor)

    def segment_on_one_side(self, xa: np.ndarray, xb: np.ndarray, ts: np.ndarray) -> bool:
        """
        Tell whether the points over lam_a + t (lam_b - lam_a), t in ts, all lie on M.

        That is: each in the search box, and all on one side of the singular set (the sides
        :meth:`interpolate_rows` gives them).  Taken in the order of ts, up to the first that
        fails: one compiled call.
        """
        la, delta = self._segment_steps(xa, xb)
        return on_one_side(self._arrays, la, delta, ts, self.margin_floor)

    def connects(self, xa: np.ndarray, xb: np.ndarray) -> bool:
        """
        Tell whether the straight segment in lambda from xa to xb stays in the search box.

        That is: on M, every margin at least the margin floor, J of one sign.

        Sampled every ``edge_step`` (in the scaled lambda of the layout).  Newton iterates are
        lifted only where they land, so an expansion step can hop over an infeasible sliver
        thinner than a chart; this check keeps such hops out of the atlas, and keeps every edge
        at the clearance the search box promises at the chart centres.
        """
        return bool(self.connects_many(np.asarray(xa)[None], np.asarray(xb)[None])[0])

    def connects_many(self, xa: np.ndarray, xb: np.ndarray) -> np.ndarray:
        """Tell for each row i whether connects(xa[i], xb[i]); one compiled call for all."""
        lam = self.blocks['lam']
        return edges_in_box(self._arrays, np.asarray(xa)[:, lam], np.asarray(xb)[:, lam],
                            self.edge_step, self.margin_floor)

    def clearance(self, xs: np.ndarray) -> np.ndarray:
        """Smallest margin of each point as a fraction of its limit interval (rows of xs)."""
        return np.exp(-np.max(np.atleast_2d(xs)[:, self.blocks['slack']], axis=1)
                      / self.slack_weight)
