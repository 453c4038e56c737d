"""The compiled linear algebra (model/linalg.py) against numpy's LAPACK solve, det and QR."""

from cable_hexapod_planner.model.linalg import orthonormal_columns, solve_many, transpose_product
import numpy as np
import pytest


@pytest.mark.parametrize('n, m', [(6, 1), (6, 7), (3, 2), (1, 1)])
def test_solve_many_agrees_with_numpy_on_stacks_of_matrices(n, m):
    rng = np.random.default_rng(n * 10 + m)
    a = rng.standard_normal((5, 4, n, n))
    b = rng.standard_normal((5, 4, n, m))
    x, det = solve_many(a, b)
    assert x.shape == (5, 4, n, m) and det.shape == (5, 4)
    np.testing.assert_allclose(det, np.linalg.det(a), rtol=1e-10, atol=0.0)
    np.testing.assert_allclose(a @ x, b, rtol=0.0, atol=1e-9 * np.abs(b).max())
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-7, atol=1e-9)
    # one matrix for every right-hand side (broadcast), and one matrix alone
    x_one, det_one = solve_many(a[0, 0], b)
    np.testing.assert_allclose(x_one, np.linalg.solve(a[0, 0], b), rtol=1e-7, atol=1e-9)
    assert det_one.shape == (5, 4) and np.all(det_one == det_one[0, 0])
    single, d = solve_many(a[1, 2], b[1, 2])
    assert single.shape == (n, m) and np.shape(d) == ()
    np.testing.assert_array_equal(single, x[1, 2])


def test_solve_many_needs_pivoting_and_leaves_its_inputs_unchanged():
    a = np.array([[[0.0, 1.0], [1.0, 0.0]], [[1e-20, 1.0], [1.0, 1.0]]])
    b = np.array([[[2.0], [3.0]], [[1.0], [2.0]]])
    a0, b0 = a.copy(), b.copy()
    x, det = solve_many(a, b)
    np.testing.assert_allclose(x[0, :, 0], [3.0, 2.0])
    np.testing.assert_allclose(x[1, :, 0], [1.0, 1.0], rtol=1e-12)    # no pivot: 0 and 1e20
    np.testing.assert_allclose(det, [-1.0, 1e-20 - 1.0])
    np.testing.assert_array_equal(a, a0)
    np.testing.assert_array_equal(b, b0)


def test_singular_or_non_finite_matrices_give_nan_rows_and_leave_the_others():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((4, 6, 6))
    a[1, :, 2] = 0.0          # a zero column: exactly singular
    a[2, 3, 4] = np.nan
    a[3, 0, 0] = np.inf
    b = rng.standard_normal((4, 6, 2))
    x, det = solve_many(a, b)
    assert det[1] == 0.0 and np.isnan(det[2]) and not np.isfinite(det[3])
    assert np.all(np.isnan(x[1:]))
    np.testing.assert_allclose(x[0], np.linalg.solve(a[0], b[0]), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize('n, p, q', [(1, 1, 1), (36, 6, 6), (32, 2, 3), (5, 4, 1)])
def test_transpose_product_is_a_t_b(n, p, q):
    rng = np.random.default_rng(n + p + q)
    a, b = rng.normal(size=(n, p)), rng.normal(size=(n, q))
    out = np.full((p, q), np.nan)
    transpose_product(a, b, out)
    np.testing.assert_allclose(out, a.T @ b, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize('k', [1, 2, 3, 6])
def test_orthonormal_columns_are_numpys_qr(k):
    """The tangent bases of the atlas: Q of numpy's reduced QR, orthonormal, spanning a."""
    rng = np.random.default_rng(k)
    a = rng.standard_normal((26 + 2 * k, k)) * rng.uniform(0.01, 100.0, size=k)
    q = orthonormal_columns(a)
    np.testing.assert_allclose(q, np.linalg.qr(a)[0], rtol=0.0, atol=1e-13)
    np.testing.assert_allclose(q.T @ q, np.eye(k), atol=1e-13)
    np.testing.assert_allclose(q @ (q.T @ a), a, atol=1e-11 * np.abs(a).max())
    np.testing.assert_array_equal(orthonormal_columns(np.asfortranarray(a)), q)
