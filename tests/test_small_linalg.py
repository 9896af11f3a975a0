"""The hand-written small dense kernels agree with numpy's LAPACK/BLAS results."""

import numpy as np
import pytest

from pus6.model.small_linalg import cholesky_solve_in_place, matmul, matvec, matvec_transposed, solve


@pytest.mark.parametrize("seed", range(5))
def test_solve_matches_numpy(seed):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(6, 6))
    b = rng.normal(size=6)
    np.testing.assert_allclose(solve(A, b), np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)


def test_solve_needs_pivoting():
    """A zero leading entry defeats elimination without pivoting."""
    A = np.array([[0.0, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(solve(A, np.array([2.0, 3.0])), [1.0, 2.0])


def test_solve_singular_gives_nan():
    assert np.isnan(solve(np.ones((3, 3)), np.ones(3))).all()


@pytest.mark.parametrize("seed", range(5))
def test_cholesky_solve_matches_numpy_and_reads_only_the_lower_triangle(seed):
    rng = np.random.default_rng(seed)
    B = rng.normal(size=(6, 6))
    A = B @ B.T + 0.1 * np.eye(6)
    b = rng.normal(size=6)
    lower_only = np.tril(A) + np.triu(np.full((6, 6), 7.0), 1)  # garbage above the diagonal
    y = b.copy()
    cholesky_solve_in_place(lower_only, y)
    np.testing.assert_allclose(y, np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(np.tril(lower_only), np.linalg.cholesky(A), rtol=1e-12, atol=1e-14)
    assert np.all(np.triu(lower_only, 1) == np.triu(np.full((6, 6), 7.0), 1))


@pytest.mark.parametrize("matrix", [np.diag([1.0, 2.0, 0.0]), np.diag([1.0, -2.0, 3.0]),
                                    np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),
                                    np.diag([1.0, np.nan, 1.0])])
def test_cholesky_solve_not_positive_definite_gives_nan(matrix):
    """A zero, negative or NaN pivot (singular, indefinite, NaN) makes every entry NaN."""
    y = np.ones(3)
    cholesky_solve_in_place(matrix.copy(), y)
    assert np.isnan(y).all()


def test_solve_leaves_inputs_unchanged():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(4, 4))
    b = rng.normal(size=4)
    A0, b0 = A.copy(), b.copy()
    solve(A, b)
    assert np.array_equal(A, A0) and np.array_equal(b, b0)


def test_products_match_numpy():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(6, 4))
    B = rng.normal(size=(4, 5))
    v = rng.normal(size=4)
    w = rng.normal(size=6)
    np.testing.assert_allclose(matmul(A, B), A @ B, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(matvec(A, v), A @ v, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(matvec_transposed(A, w), A.T @ w, rtol=1e-13, atol=1e-14)


def test_jacobi_singular_values_match_lapack():
    """One-sided Jacobi with CONDITION_SWEEPS fixed sweeps against LAPACK's SVD, on random 6x6
    matrices and on the mechanism's homogenised Jacobians up to condition numbers of 1e3."""
    from pus6 import Mechanism
    from pus6.model.small_linalg import CONDITION_SWEEPS, condition_number, singular_values

    rng = np.random.default_rng(7)
    mech = Mechanism.paper()
    matrices = [rng.normal(size=(6, 6)) for _ in range(500)]
    for _ in range(1500):
        x = np.array([0, 0.42, 0, 0, 0, 0]) + rng.uniform(-1, 1, 6) * [0.15, 0.1, 0.15, 0.5, 0.5, 0.5]
        J = mech.twist_jacobian(x) if np.all(mech.reach_margin(x) > 0) else None
        if J is not None and np.linalg.cond(J) < 1e3:
            matrices.append(J)
    assert len(matrices) > 1000
    for A in matrices:
        reference = np.linalg.svd(A, compute_uv=False)
        ours = np.sort(singular_values(A, CONDITION_SWEEPS))[::-1]
        cond = reference[0] / reference[-1]
        np.testing.assert_allclose(ours, reference, rtol=50 * cond * np.finfo(float).eps)
        assert condition_number(A) == pytest.approx(cond, rel=50 * cond * np.finfo(float).eps)
