"""
toppra 0.6.10's TOPP-RA (seidel solver) on the same stage rows: the reference of the tests.

The package's own TOPP-RA (planning/topp_ra.py) is compared with it; nothing of the package
imports toppra (test/test_layering.py).
"""
import numpy as np

#: columns per toppra constraint: its seidel wrapper multiplies each constraint's rows by F^T,
#: and OpenBLAS runs larger products on every core (slow on a loaded machine)
BLOCK = 12


def toppra_velocities(a, b, c, x_max, gridpoints):
    """Return toppra's s' at the gridpoints for rows a u + b x + c <= 0, 0 <= x <= x_max."""
    import toppra.algorithm
    from toppra.constraint import DiscretizationType, LinearConstraint
    from toppra.interpolator import AbstractGeometricPath

    class Interval(AbstractGeometricPath):
        """A path of one degree of freedom over the gridpoints (the rows carry the geometry)."""

        dof = 1

        @property
        def path_interval(self):
            return np.array([gridpoints[0], gridpoints[-1]])

        def __call__(self, path_positions, order=0):
            return np.zeros((len(np.atleast_1d(path_positions)), 1))

    class Rows(LinearConstraint):
        """Some columns of the rows as a toppra constraint (F = I, g = 0)."""

        def __init__(self, a, b, c, xbound):
            super().__init__()
            self.params = (a, b, c, np.eye(a.shape[1]), np.zeros(a.shape[1]), None, xbound)
            self.set_discretization_type(DiscretizationType.Interpolation)
            self.identical = True
            self.dof = 1

        def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
            return self.params

    xbound = np.c_[np.zeros(len(x_max)), x_max]
    blocks = [Rows(a[:, k:k + BLOCK], b[:, k:k + BLOCK], c[:, k:k + BLOCK],
                   xbound if k == 0 else None) for k in range(0, a.shape[1], BLOCK)]
    algo = toppra.algorithm.TOPPRA(blocks, Interval(), gridpoints=gridpoints,
                                   solver_wrapper='seidel', parametrizer='ParametrizeConstAccel')
    return algo.compute_parameterization(0.0, 0.0)[1]


def duration(gridpoints, sd):
    """Return the time of a profile with s'' constant per stage (2 delta / (s'_i + s'_i+1))."""
    return float(np.sum(2.0 * np.diff(gridpoints) / (sd[:-1] + sd[1:])))
