"""Three-vector algebra on tuples, for the compiled kernels.

numba keeps a tuple of three floats in registers, so kernels written with these helpers
allocate nothing inside their loops over the six legs. (A version of the kernels built from
numpy operations on (6, 3) arrays allocated about a hundred temporaries per call and ran about
ten times slower.) Vectors are ``(x, y, z)`` tuples; a 3x3 matrix is a numpy array.
"""

from __future__ import annotations

from .._jit import njit

__all__ = ["vec", "add", "sub", "scale", "dot", "cross", "matvec", "axpy"]


@njit
def vec(array, row):
    """Row ``row`` of an (n, 3) array as a tuple."""
    return (array[row, 0], array[row, 1], array[row, 2])


@njit
def add(a, b):
    """``a + b``."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit
def sub(a, b):
    """``a - b``."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit
def scale(k, a):
    """``k a`` for a scalar ``k``."""
    return (k * a[0], k * a[1], k * a[2])


@njit
def axpy(k, a, b):
    """``k a + b`` for a scalar ``k``."""
    return (k * a[0] + b[0], k * a[1] + b[1], k * a[2] + b[2])


@njit
def dot(a, b):
    """``a . b``."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit
def cross(a, b):
    """``a x b``."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit
def matvec(A, a):
    """``A @ a`` for a 3x3 array ``A``."""
    return (
        A[0, 0] * a[0] + A[0, 1] * a[1] + A[0, 2] * a[2],
        A[1, 0] * a[0] + A[1, 1] * a[1] + A[1, 2] * a[2],
        A[2, 0] * a[0] + A[2, 1] * a[1] + A[2, 2] * a[2],
    )
