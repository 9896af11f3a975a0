"""Dense solves and products for the small (3x3, 6x6) systems of the compiled kernels.

numba's ``np.linalg.solve`` calls LAPACK through a generic wrapper that copies its arguments,
allocates workspace and checks them on every call, and costs seconds of compile time; Gaussian
elimination with partial pivoting written out for a 6x6 system does none of that. ``tests/test_small_linalg.py``
checks it against ``numpy.linalg.solve``.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import as_strided

from .._jit import njit
from . import scalar_ops

__all__ = ["solve", "solve_in_place", "solve_columns_in_place", "cholesky_solve_in_place", "cholesky_factor_in_place",
           "cholesky_substitute_in_place", "inverse", "frobenius_norm",
           "singular_values", "condition_number", "matmul", "matmul_into", "matvec", "matvec_into", "matvec_transposed",
           "matvec_transposed_into", "block_view", "inner"]


@njit
def block_view(work, start, rows, columns):
    """The ``rows * columns`` entries of the flat array ``work`` from ``start`` as a (rows, columns) view.

    By strides (``as_strided``, about 1 ns) rather than ``reshape``, which numba delegates to a
    C helper (about 35 ns; some 40 views per closed-loop sample)."""
    item = work.strides[0]
    return as_strided(work[start : start + rows * columns], shape=(rows, columns), strides=(columns * item, item))


#: Jacobi sweeps of :func:`condition_number`.
CONDITION_SWEEPS = 6


@njit
def solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``A x = b`` by Gaussian elimination with partial pivoting (:func:`solve_in_place` on copies).

    Parameters
    ----------
    A : numpy.ndarray, shape (n, n)
        Matrix (not modified).
    b : numpy.ndarray, shape (n,)
        Right-hand side (not modified).

    Returns
    -------
    numpy.ndarray, shape (n,)
        The solution; all NaN if ``A`` is exactly singular (a zero pivot).
    """
    x = b.copy()
    solve_in_place(A.copy(), x)
    return x


@njit
def solve_in_place(M: np.ndarray, x: np.ndarray) -> None:
    """Solve ``M y = x`` in place: ``x`` becomes the solution ``y``, ``M`` is overwritten.

    :func:`solve_columns_in_place` with one column. ``x`` must be contiguous.

    Parameters
    ----------
    M : numpy.ndarray, shape (n, n)
        Matrix; left holding its eliminated (upper-triangular) form.
    x : numpy.ndarray, shape (n,)
        Right-hand side on entry, the solution on return; all NaN if ``M`` is exactly
        singular (a zero pivot).
    """
    solve_columns_in_place(M, x.reshape((x.shape[0], 1)))


@njit
def solve_columns_in_place(M: np.ndarray, X: np.ndarray) -> None:
    """Solve ``M Y = X`` for several right-hand sides in place (Gaussian elimination with partial pivoting).

    The pivot search is written as a chain of compare-and-swap steps (row ``k`` is exchanged
    with every later row whose entry in column ``k`` is larger in magnitude), so that the same
    code runs on floats and on the symbolic scalars of :mod:`pus6.codegen`. It selects the
    same pivot as the textbook search (the first entry of largest magnitude). No allocation:
    the compiled kernels call it on their work arrays. One elimination serves every column.

    Parameters
    ----------
    M : numpy.ndarray, shape (n, n)
        Matrix; left holding its eliminated (upper-triangular) form.
    X : numpy.ndarray, shape (n, m)
        Right-hand sides on entry, the solutions on return; all NaN if ``M`` is exactly
        singular (a zero pivot).
    """
    n = M.shape[0]
    m = X.shape[1]
    smallest_pivot = np.inf
    for k in range(n):
        for i in range(k + 1, n):
            swap = abs(M[i, k]) > abs(M[k, k])
            _exchange_rows(M, k, i, swap, k)
            _exchange_rows(X, k, i, swap, 0)
        smallest_pivot = scalar_ops.minimum(abs(M[k, k]), smallest_pivot)
        for i in range(k + 1, n):
            factor = M[i, k] / M[k, k]
            for j in range(k + 1, n):
                M[i, j] -= factor * M[k, j]
            for c in range(m):
                X[i, c] -= factor * X[k, c]
    for c in range(m):
        for k in range(n - 1, -1, -1):
            acc = X[k, c]
            for j in range(k + 1, n):
                acc -= M[k, j] * X[j, c]
            X[k, c] = acc / M[k, k]
    for k in range(n):
        for c in range(m):
            X[k, c] = scalar_ops.select(smallest_pivot == 0.0, np.nan, X[k, c])


@njit
def cholesky_solve_in_place(A: np.ndarray, x: np.ndarray) -> None:
    """Solve ``A y = x`` for a symmetric positive definite ``A`` by Cholesky, in place.

    Only the lower triangle of ``A`` is read; it is overwritten by the factor ``L``
    (``A = L L^T``), the upper triangle is left as it was. No pivoting and no branch on a
    computed value (the same code runs on floats and on the symbolic scalars of
    :mod:`pus6.codegen`); half the operations of :func:`solve_in_place`. For a mass matrix
    Cholesky without pivoting is backward stable.

    Parameters
    ----------
    A : numpy.ndarray, shape (n, n)
        Symmetric positive definite matrix (lower triangle used).
    x : numpy.ndarray, shape (n,)
        Right-hand side on entry, the solution on return; all NaN if ``A`` is not positive
        definite (a pivot that is not positive, or NaN).
    """
    positive = cholesky_factor_in_place(A) > 0.0
    cholesky_substitute_in_place(A, x)
    for k in range(A.shape[0]):
        x[k] = scalar_ops.select(positive, x[k], np.nan)


@njit
def cholesky_factor_in_place(A: np.ndarray) -> float:
    """The Cholesky factor ``L`` (``A = L L^T``) of a symmetric matrix written over the lower triangle of
    ``A`` (the upper one left as it was), no pivoting, no branch on a computed value; returns the smallest
    pivot before its square root: ``A`` is positive definite (up to rounding) where it is > 0 (NaN or
    not positive otherwise, ``L`` then meaningless). The factorisation of :func:`cholesky_solve_in_place`."""
    n = A.shape[0]
    smallest_pivot = np.inf
    for k in range(n):
        diagonal = A[k, k]
        for j in range(k):
            diagonal -= A[k, j] * A[k, j]
        smallest_pivot = scalar_ops.minimum(diagonal, smallest_pivot)
        pivot = np.sqrt(diagonal)
        A[k, k] = pivot
        for i in range(k + 1, n):
            acc = A[i, k]
            for j in range(k):
                acc -= A[i, j] * A[k, j]
            A[i, k] = acc / pivot
    return smallest_pivot


@njit
def cholesky_substitute_in_place(L: np.ndarray, x: np.ndarray) -> None:
    """Solve ``L L^T y = x`` in place for the factor of :func:`cholesky_factor_in_place` (its lower
    triangle read): the substitutions of :func:`cholesky_solve_in_place`."""
    n = L.shape[0]
    for k in range(n):  # L z = x
        acc = x[k]
        for j in range(k):
            acc -= L[k, j] * x[j]
        x[k] = acc / L[k, k]
    for k in range(n - 1, -1, -1):  # L^T y = z
        acc = x[k]
        for j in range(k + 1, n):
            acc -= L[j, k] * x[j]
        x[k] = acc / L[k, k]


@njit
def _exchange_rows(M: np.ndarray, k: int, i: int, swap, start: int) -> None:
    """Exchange rows ``k`` and ``i`` of ``M`` from column ``start`` on where ``swap`` holds (branch-free)."""
    for j in range(start, M.shape[1]):
        upper, lower = M[k, j], M[i, j]
        M[k, j] = scalar_ops.select(swap, lower, upper)
        M[i, j] = scalar_ops.select(swap, upper, lower)


@njit
def inverse(A: np.ndarray) -> np.ndarray:
    """``A^-1`` by Gaussian elimination with the partial pivoting of :func:`solve`, all columns at once.

    Parameters
    ----------
    A : numpy.ndarray, shape (n, n)
        Matrix (not modified).

    Returns
    -------
    numpy.ndarray, shape (n, n)
        The inverse; all NaN if ``A`` is exactly singular (a zero pivot).
    """
    X = np.eye(A.shape[0])
    solve_columns_in_place(A.copy(), X)
    return X


@njit
def frobenius_norm(A: np.ndarray) -> float:
    """``sqrt(sum_ij A_ij^2)`` of a matrix (its unit), an upper bound of its 2-norm ``sigma_max``."""
    acc = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            acc += A[i, j] * A[i, j]
    return np.sqrt(acc)


#: The 15 column pairs of a 6x6 matrix in 5 rounds of 3 disjoint pairs (the circle method of
#: round-robin tournaments): one Jacobi sweep of :func:`singular_values`.
JACOBI_ROUNDS = np.array(
    [
        [[0, 5], [1, 4], [2, 3]],
        [[0, 1], [2, 5], [3, 4]],
        [[0, 2], [1, 3], [4, 5]],
        [[0, 3], [2, 4], [1, 5]],
        [[0, 4], [3, 5], [1, 2]],
    ]
)


@njit
def _jacobi_rotation(alpha, beta, gamma):
    """Cosine and sine of the rotation that makes two columns with squared norms ``alpha``,
    ``beta`` and dot product ``gamma`` orthogonal (the identity for ``gamma = 0``)."""
    rotate = gamma != 0.0
    zeta = (beta - alpha) / (2.0 * scalar_ops.select(rotate, gamma, 1.0))
    t = scalar_ops.copysign(1.0, zeta) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
    t = scalar_ops.select(rotate, t, 0.0)
    c = 1.0 / np.sqrt(1.0 + t * t)
    return c, c * t


@njit
def singular_values(A: np.ndarray, sweeps: int) -> np.ndarray:
    """Singular values of a 6x6 matrix by one-sided (Hestenes) Jacobi rotations.

    Each sweep orthogonalises every pair of columns ``(p, q)`` of a working copy by a plane
    rotation; the column norms converge quadratically to the singular values, each with a
    relative error of a few ulps times the condition number of ``A`` (Demmel & Veselić 1992).
    The pairs come in the rounds of :data:`JACOBI_ROUNDS` (a parallel ordering, Luk & Park
    1989): the three rotations of a round touch different columns, so they are computed side
    by side and the processor overlaps them (1.6x faster than the row-cyclic order, whose
    every rotation waits for the one before). A fixed number of sweeps (no convergence test)
    keeps the code free of data-dependent loops, so that :mod:`pus6.codegen` can generate it.

    Parameters
    ----------
    A : numpy.ndarray, shape (6, 6)
    sweeps : int
        Number of sweeps over all 15 column pairs (5 reach full precision for the 6x6
        Jacobians of this mechanism and for random matrices; ``tests/test_small_linalg.py``).

    Returns
    -------
    numpy.ndarray, shape (6,)
        The singular values, in no particular order.
    """
    U = A.T.copy()  # row p is column p of A
    for _ in range(sweeps):
        for pairs in JACOBI_ROUNDS:
            p0, q0 = pairs[0]
            p1, q1 = pairs[1]
            p2, q2 = pairs[2]
            alpha0 = beta0 = gamma0 = alpha1 = beta1 = gamma1 = alpha2 = beta2 = gamma2 = 0.0
            for r in range(6):
                alpha0 += U[p0, r] * U[p0, r]
                beta0 += U[q0, r] * U[q0, r]
                gamma0 += U[p0, r] * U[q0, r]
                alpha1 += U[p1, r] * U[p1, r]
                beta1 += U[q1, r] * U[q1, r]
                gamma1 += U[p1, r] * U[q1, r]
                alpha2 += U[p2, r] * U[p2, r]
                beta2 += U[q2, r] * U[q2, r]
                gamma2 += U[p2, r] * U[q2, r]
            c0, s0 = _jacobi_rotation(alpha0, beta0, gamma0)
            c1, s1 = _jacobi_rotation(alpha1, beta1, gamma1)
            c2, s2 = _jacobi_rotation(alpha2, beta2, gamma2)
            for r in range(6):
                u, v = U[p0, r], U[q0, r]
                U[p0, r] = c0 * u - s0 * v
                U[q0, r] = s0 * u + c0 * v
                u, v = U[p1, r], U[q1, r]
                U[p1, r] = c1 * u - s1 * v
                U[q1, r] = s1 * u + c1 * v
                u, v = U[p2, r], U[q2, r]
                U[p2, r] = c2 * u - s2 * v
                U[q2, r] = s2 * u + c2 * v
    sigma = np.empty(6)
    for p in range(6):
        acc = 0.0
        for r in range(6):
            acc += U[p, r] * U[p, r]
        sigma[p] = np.sqrt(acc)
    return sigma


@njit
def condition_number(A: np.ndarray) -> float:
    """2-norm condition number ``sigma_max / sigma_min`` of a 6x6 matrix (-), from
    :func:`singular_values` with :data:`CONDITION_SWEEPS` sweeps; inf for a singular matrix."""
    sigma = singular_values(A, CONDITION_SWEEPS)
    largest = sigma[0]
    smallest = sigma[0]
    for k in range(1, sigma.shape[0]):
        largest = scalar_ops.maximum(sigma[k], largest)
        smallest = scalar_ops.minimum(sigma[k], smallest)
    return largest / smallest


@njit
def matmul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` for small dense matrices (no BLAS call: no threads, no call overhead)."""
    C = np.empty((A.shape[0], B.shape[1]))
    matmul_into(A, B, C)
    return C


@njit
def matmul_into(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> None:
    """``C = A @ B`` written into ``C`` (n, p), which must not overlap ``A`` or ``B``."""
    n, m = A.shape
    p = B.shape[1]
    for i in range(n):
        for j in range(p):
            C[i, j] = 0.0
    for i in range(n):
        for k in range(m):
            a = A[i, k]
            for j in range(p):
                C[i, j] += a * B[k, j]


@njit
def inner(a: np.ndarray, b: np.ndarray) -> float:
    """``a . b`` summed in index order (numpy's ``dot`` leaves the order to the CPU's BLAS kernel)."""
    acc = 0.0
    for i in range(a.shape[0]):
        acc += a[i] * b[i]
    return acc


@njit
def matvec(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A @ b`` for a small dense matrix and a vector."""
    out = np.empty(A.shape[0])
    matvec_into(A, b, out)
    return out


@njit
def matvec_into(A: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out = A @ b`` written into ``out``, which must not overlap ``b``."""
    n, m = A.shape
    for i in range(n):
        acc = 0.0
        for k in range(m):
            acc += A[i, k] * b[k]
        out[i] = acc


@njit
def matvec_transposed(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A.T @ b`` without forming the transpose."""
    out = np.empty(A.shape[1])
    matvec_transposed_into(A, b, out)
    return out


@njit
def matvec_transposed_into(A: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out = A.T @ b`` written into ``out``, which must not overlap ``b``."""
    n, m = A.shape
    for j in range(m):
        out[j] = 0.0
    for k in range(n):
        bk = b[k]
        for j in range(m):
            out[j] += A[k, j] * bk
