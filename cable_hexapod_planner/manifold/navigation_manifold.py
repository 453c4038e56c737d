"""
The navigation manifold M = {x : F(x) = 0} of Eq. 13, optionally with a pose constraint.

x = (p, tau, d_i vectors, d_i, f0, v_i, g_i, s_i, t_i[, lambda]) and F stacks Eqs. 1-2, 4-6 and
10-12, plus [p; tau] - Omega(lambda) (Eq. 14) or C(p, tau) (Eq. 15).  B v_i is evaluated as
J^T T^-T E T^-1 J v_i (the wrench J v_i carried to the load point, where E is given), which
never forms E_O with its large, cancelling entries.

Scaling: B's eigenvalues span those of E (1e4 to 1e10 in SI for the paper's robots), so the rows
of Eq. 6 are divided by the constant sqrt(e_min e_max) of E.  A constant row factor leaves M,
its tangent spaces and Newton's steps unchanged; it keeps F = 0 attainable to ~1e-15 in double
precision while a residual of 1e-10 still bounds v to ~1e-7 N in E's softest direction.
"""

from __future__ import annotations

import numpy as np

from .manifold import Layout, Manifold
from ..model.constraints import (ImplicitConstraint, ParametricConstraint, POSE_ANGULAR,
                                 PoseConstraint)
from ..model.feasibility import (binding_constraint, evaluate_tilt_torsion, force_jacobian,
                                 margin_group)
from ..model.orientation import tilt_torsion_derivatives, tilt_torsion_to_matrix, wrap_angle
from ..model.robot import cross, HexapodRobot, ModelError, N_CABLES, skew

_I = np.eye(N_CABLES)
#: OTHERS[i] = the cables j != i (the rows of B^i in Eq. 6)
OTHERS = np.array([[j for j in range(N_CABLES) if j != i] for i in range(N_CABLES)])


#: Eq. 13's variables: pose, cable vectors and lengths (Eqs. 1-2), f0 (Eq. 4), v_i as rows
#: (Eqs. 5-6), and the slack inverses g, s, t (Eqs. 10-12)
VARIABLE_BLOCKS: tuple[tuple[str, tuple[int, ...]], ...] = (
    ('p', (3,)), ('tau', (3,)), ('dvec', (N_CABLES, 3)), ('d', (N_CABLES,)), ('f0', (N_CABLES,)),
    ('v', (N_CABLES, N_CABLES)), ('g', (N_CABLES,)), ('s', (N_CABLES,)), ('t', (N_CABLES,)),
)
EQUATION_BLOCKS: tuple[tuple[str, tuple[int, ...]], ...] = (
    ('eq1', (N_CABLES, 3)), ('eq2', (N_CABLES,)), ('eq4', (N_CABLES,)), ('eq5', (N_CABLES,)),
    ('eq6', (N_CABLES, N_CABLES - 1)), ('eq10', (N_CABLES,)), ('eq11', (N_CABLES,)),
    ('eq12', (N_CABLES,)),
)


class NavigationManifold(Manifold):
    """
    Eq. 13 for a robot, with an optional pose constraint (Eqs. 14-15).

    Dimension: 6 free, 2 on a slice, 2 on the sphere of Eq. 16, 3 on it with sigma free.
    restrict_tilt bounds theta to [0, pi] (the double cover of Sec. V-A).
    """

    def __init__(self, robot: HexapodRobot, constraint: PoseConstraint | None = None,
                 restrict_tilt: bool = False) -> None:
        if constraint is not None and not isinstance(constraint, (ParametricConstraint,
                                                                  ImplicitConstraint)):
            raise TypeError('constraint must be a ParametricConstraint or an ImplicitConstraint')
        self.robot = robot
        self.constraint = constraint
        self.parametric = isinstance(constraint, ParametricConstraint)
        var_blocks = list(VARIABLE_BLOCKS)
        eq_blocks = list(EQUATION_BLOCKS)
        if self.parametric:
            var_blocks.append(('lam', (constraint.dim,)))
            eq_blocks.append(('constraint', (6,)))
        elif constraint is not None:
            eq_blocks.append(('constraint', (constraint.size,)))
        eig = np.linalg.eigvalsh(robot.ellipsoid.matrix)
        #: constant factor of the Eq. 6 rows (see the module docstring)
        self.eq6_scale = 1.0 / float(np.sqrt(eig[0] * eig[-1]))
        self.layout = Layout(var_blocks)
        self.equations = Layout(eq_blocks)
        self.ambient_dim = self.layout.size
        self.dim = self.layout.size - self.equations.size
        tau = self.layout.index('tau')
        self.periodic = np.zeros(self.ambient_dim, dtype=bool)
        self.periodic[tau[[0, 2]]] = True
        self.lower = np.full(self.ambient_dim, -np.inf)
        self.upper = np.full(self.ambient_dim, np.inf)
        if restrict_tilt:
            self.lower[tau[1]], self.upper[tau[1]] = 0.0, np.pi
        if self.parametric:
            lam = self.layout.block_slice('lam')
            self.periodic[lam] = constraint.param_periodic
            self.lower[lam] = constraint.param_lower
            self.upper[lam] = constraint.param_upper

    # ------------------------------------------------------------------ access
    def pose(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(p, tau) of a point x."""
        return self.layout.get(x, 'p').copy(), self.layout.get(x, 'tau').copy()

    def params(self, x: np.ndarray) -> np.ndarray:
        """Return lambda of a point x (parametric constraints only)."""
        if not self.parametric:
            raise ValueError('this manifold has no constraint parameters')
        return self.layout.get(x, 'lam').copy()

    def lift(self, p: np.ndarray, tau: np.ndarray, lam: np.ndarray | None = None) -> np.ndarray:
        """
        Return the point x of M over a wrench-feasible pose, solving every auxiliary variable.

        With a parametric constraint the pose is taken as Omega(lambda) (lambda from the pose if
        not given).  Raises ModelError if the pose violates the constraint or is not feasible.
        """
        p = np.asarray(p, dtype=float)
        tau = np.asarray(tau, dtype=float)
        extra = {}
        try:
            if self.parametric:
                lam = (self.constraint.params_from_pose(p, tau) if lam is None
                       else np.asarray(lam, float))
                p, tau = self.constraint.pose(lam)
                extra['lam'] = lam
            elif self.constraint is not None:
                res = float(np.max(np.abs(self.constraint.residual(p, tau))))
                if res > 1e-6:
                    raise ValueError(f'pose violates the implicit constraint (|C| = {res:.3g})')
        except ValueError as exc:
            raise ModelError(str(exc)) from exc
        feas = evaluate_tilt_torsion(self.robot, p, tau)
        if not feas.feasible:
            if not feas.nonsingular:
                raise ModelError('pose is not wrench-feasible: J is singular')
            name, value = binding_constraint(feas.margins, self.robot)
            raise ModelError(f'pose is not wrench-feasible: margin {name} = {value:.4g}')
        return self.layout.pack(
            p=p, tau=tau, dvec=feas.cable_vectors, d=feas.lengths, f0=feas.f0,
            v=feas.extreme_vectors,
            g=1.0 / (margin_group(feas.margins, 'length_low')
                     * margin_group(feas.margins, 'length_high')),
            s=1.0 / margin_group(feas.margins, 'tension_low'),
            t=1.0 / margin_group(feas.margins, 'tension_high'),
            **extra,
        )

    # --------------------------------------------------------------- equations
    def _state(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Variables of x and the intermediate products shared by F and its Jacobian."""
        x = np.asarray(x, dtype=float)
        st = {name: self.layout.get(x, name) for name in self.layout.names}
        ell = self.robot.ellipsoid
        st['R'] = tilt_torsion_to_matrix(st['tau'])
        r = st['p'] + st['R'] @ ell.load_point
        u = st['dvec'] / st['d'][:, None]
        jac = force_jacobian(self.robot, u)
        y = st['v'] @ jac.T                                   # rows y_i = J v_i
        z = y.copy()
        z[:, 3:] -= cross(r, y[:, :3])                     # T^-1 y_i: moments about the load point
        ez = z @ ell.matrix                                   # E T^-1 y_i
        c = ez.copy()
        c[:, :3] += cross(r, ez[:, 3:])                    # c_i = E_O y_i = T^-T E T^-1 y_i
        st.update(r=r, J=jac, y=y, c=c, h=c @ jac, q=np.einsum('ij,ij->i', z, ez))
        return st

    def F(self, x: np.ndarray) -> np.ndarray:
        """Residual of Eqs. 1-2, 4-6, 10-12 (and 14 or 15), laid out as ``self.equations``."""
        st = self._state(x)
        rb = self.robot
        d, f0, v_diag = st['d'], st['f0'], np.diagonal(st['v'])
        w0, _ = rb.ellipsoid.in_base_frame(st['p'], st['R'])
        out = np.empty(self.equations.size)
        eq = self.equations.block_slice
        out[eq('eq1')] = (st['dvec']
                          - (st['p'] + rb.platform_anchors @ st['R'].T - rb.base_anchors)).ravel()
        out[eq('eq2')] = d**2 - np.einsum('ij,ij->i', st['dvec'], st['dvec'])
        out[eq('eq4')] = st['J'] @ f0 - w0
        out[eq('eq5')] = st['q'] - 1.0
        out[eq('eq6')] = self.eq6_scale * np.take_along_axis(st['h'], OTHERS, axis=1).ravel()
        out[eq('eq10')] = (d - rb.length_min) * (rb.length_max - d) * st['g'] - 1.0
        out[eq('eq11')] = (f0 - v_diag - rb.tension_min) * st['s'] - 1.0
        out[eq('eq12')] = (rb.tension_max - f0 - v_diag) * st['t'] - 1.0
        if self.parametric:
            res = np.concatenate([st['p'], st['tau']]) - self.constraint.pose_vector(st['lam'])
            out[eq('constraint')] = np.where(POSE_ANGULAR, wrap_angle(res), res)
        elif self.constraint is not None:
            out[eq('constraint')] = self.constraint.residual(st['p'], st['tau'])
        return out

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """Analytic dF/dx (rows ``self.equations``, columns ``self.layout``)."""
        st = self._state(x)
        rb, ell, lay, eqs = self.robot, self.robot.ellipsoid, self.layout, self.equations
        d, f0, vmat, jac, c, h, y = st['d'], st['f0'], st['v'], st['J'], st['c'], st['h'], st['y']
        v_diag = np.diagonal(vmat)
        d_rot = tilt_torsion_derivatives(st['tau'])
        dr_dtau = (d_rot @ ell.load_point).T                  # columns dR/dtau_k p_m
        e_o = ell.matrix_in_base_frame(st['p'], st['R'])
        q_mat = jac.T @ e_o                                   # J^T E_O
        b_mat = q_mat @ jac                                   # B
        # A_k = [I; skew(a_k)] maps d(dvec_k)/d_k to d(J column k)
        a_blocks = np.concatenate([np.broadcast_to(np.eye(3), (N_CABLES, 3, 3)),
                                   skew(rb.base_anchors)], axis=1)
        q_a = np.einsum('jm,kmn->kjn', q_mat, a_blocks)       # Q A_k, (k, j, 3)
        # A_k^T c_i
        a_t_c = c[:, :3][:, None, :] - cross(rb.base_anchors[None, :, :], c[:, None, 3:])

        out = np.zeros((eqs.size, lay.size))
        col = lay.index
        p_cols, tau_cols, dvec_cols, d_cols = col('p'), col('tau'), col('dvec').ravel(), col('d')
        v_cols, diag_cols = col('v'), np.diagonal(col('v'))

        def put(rows: np.ndarray, cols: np.ndarray, block: np.ndarray) -> None:
            out[np.ix_(np.ravel(rows), np.ravel(cols))] = block.reshape(np.size(rows),
                                                                        np.size(cols))

        def put_pose(rows: np.ndarray, d_dr: np.ndarray) -> None:
            """Rows depending on the pose through r = p + R p_m only."""
            put(rows, p_cols, d_dr)
            put(rows, tau_cols, d_dr.reshape(-1, 3) @ dr_dtau)

        # Eq. 1: dvec_i - (p + R b_i - a_i)
        rows1 = eqs.index('eq1')
        put(rows1, dvec_cols, np.eye(3 * N_CABLES))
        put(rows1, p_cols, -np.tile(np.eye(3), (N_CABLES, 1)))
        put(rows1, tau_cols, -np.einsum('kab,ib->iak', d_rot, rb.platform_anchors))
        # Eq. 2: d_i^2 - dvec_i . dvec_i
        rows2 = eqs.index('eq2')
        out[rows2, d_cols] = 2.0 * d
        put(rows2, dvec_cols, -2.0 * _I[:, :, None] * st['dvec'][None, :, :])
        # Eq. 4: J f0 - w0_O(r)
        rows4 = eqs.index('eq4')
        put(rows4, col('f0'), jac)
        put(rows4, dvec_cols, np.transpose(a_blocks * (f0 / d)[:, None, None], (1, 0, 2)))
        put(rows4, d_cols, -jac * (f0 / d))
        d4_dr = np.zeros((N_CABLES, 3))
        d4_dr[3:] = skew(ell.center[:3])
        put_pose(rows4, d4_dr)
        # Eq. 6: (B v_i)_j, j != i;  h_i = J^T E_O J v_i
        dh_ddvec = ((_I[None, :, :, None] * a_t_c[:, None, :, :]
                     + vmat[:, None, :, None] * np.transpose(q_a, (1, 0, 2))[None])
                    / d[None, None, :, None])
        dh_dd = -(_I[None] * h[:, None, :] + vmat[:, None, :] * b_mat[None]) / d
        dh_dr = (-np.einsum('mj,imn->ijn', jac[:3], skew(c[:, 3:]))
                 + np.einsum('jm,imn->ijn', q_mat[:, 3:], skew(y[:, :3])))
        rows6 = eqs.index('eq6')
        sel = (np.arange(N_CABLES)[:, None], OTHERS)
        put(rows6, dvec_cols, dh_ddvec[sel])
        put(rows6, d_cols, dh_dd[sel])
        out[rows6[:, :, None], v_cols[:, None, :]] = b_mat[OTHERS]
        put_pose(rows6, dh_dr[sel])
        out[rows6.ravel()] *= self.eq6_scale
        # Eq. 5: v_i^T B v_i - 1
        rows5 = eqs.index('eq5')
        put(rows5, dvec_cols, 2.0 * vmat[:, :, None] * a_t_c / d[None, :, None])
        put(rows5, d_cols, -2.0 * vmat * h / d)
        out[rows5[:, None], v_cols] = 2.0 * h
        put_pose(rows5, -2.0 * cross(y[:, :3], c[:, 3:]))
        # Eqs. 10-12: slack products
        rows10, rows11, rows12 = eqs.index('eq10'), eqs.index('eq11'), eqs.index('eq12')
        out[rows10, d_cols] = (rb.length_max + rb.length_min - 2.0 * d) * st['g']
        out[rows10, col('g')] = (d - rb.length_min) * (rb.length_max - d)
        out[rows11, col('f0')] = st['s']
        out[rows11, diag_cols] = -st['s']
        out[rows11, col('s')] = f0 - v_diag - rb.tension_min
        out[rows12, col('f0')] = -st['t']
        out[rows12, diag_cols] = -st['t']
        out[rows12, col('t')] = rb.tension_max - f0 - v_diag
        # Eqs. 14-15
        if self.parametric:
            rows_c = eqs.index('constraint')
            put(rows_c, np.r_[p_cols, tau_cols], np.eye(6))
            put(rows_c, col('lam'), -self.constraint.pose_jacobian(st['lam']))
        elif self.constraint is not None:
            put(eqs.index('constraint'), np.r_[p_cols, tau_cols],
                self.constraint.jacobian(st['p'], st['tau']))
        return out
