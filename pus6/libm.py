"""Element-wise ``pow``, ``exp`` and ``log`` of the C library, the same bits on every x86-64 CPU.

numpy evaluates ``a ** 3.0``, ``np.exp`` and ``np.log`` of float64 arrays with its own vector code
where the CPU has AVX-512 (SVML) and with the C library's scalar functions elsewhere; the two differ
in the last bit of a few per cent of the values (measured on an AMD EPYC with AVX-512: 5.4 % of
``u ** 3`` for ``u`` in [0, 1], 4.7 % of ``exp``, 0.01 % of ``log``). A result of pus6 must not depend
on the CPU it ran on (``tests/test_reference_runs.py`` compares runs bit for bit), so the few numpy
calls of these functions outside the compiled kernels go through the functions below, which call
the C library's ``pow``, ``exp`` and ``log`` one element at a time, as numba's compiled kernels do
(and as numpy does without AVX-512).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ._jit import njit

__all__ = ["exp", "log", "power"]

#: The functions of :func:`_each`, by number.
_POWER, _EXP, _LOG = 0, 1, 2


@njit
def _each(values: np.ndarray, function: int, exponent: float) -> np.ndarray:
    """``function`` (:data:`_POWER` with ``exponent``, :data:`_EXP`, :data:`_LOG`) of each of ``values``."""
    out = np.empty(values.size)
    for i in range(values.size):
        if function == _POWER:
            out[i] = math.pow(values[i], exponent)
        elif function == _EXP:
            out[i] = math.exp(values[i])
        else:
            out[i] = math.log(values[i])
    return out


def _elementwise(values: ArrayLike, function: int, exponent: float = 1.0) -> np.ndarray:
    """:func:`_each` over the flattened float64 ``values``, in their shape."""
    floats = np.asarray(values, dtype=np.float64)
    return _each(np.ascontiguousarray(floats.ravel()), function, exponent).reshape(floats.shape)


def power(base: ArrayLike, exponent: float) -> np.ndarray:
    """``base ** exponent`` element by element (C ``pow``), of the shape of ``base``."""
    return _elementwise(base, _POWER, float(exponent))


def exp(values: ArrayLike) -> np.ndarray:
    """``e ** values`` element by element (C ``exp``), of the shape of ``values``."""
    return _elementwise(values, _EXP)


def log(values: ArrayLike) -> np.ndarray:
    """The natural logarithm of positive ``values`` element by element (C ``log``), of their shape."""
    return _elementwise(values, _LOG)
