"""Data-dependent choices of the compiled kernels, written so the kernels stay generic.

The kernels of :mod:`pus6.model.kinematics`, :mod:`pus6.model.dynamics`, :mod:`pus6.model.small_linalg` and the
digital controller run as numba-compiled float code, and the native FMUs' C code is generated
from the very same Python functions by evaluating them on symbolic scalars
(:mod:`pus6.codegen`). A symbolic scalar has no truth value, so a kernel that must choose
between two values by a comparison of computed numbers calls :func:`select` instead of
``if``: both branches are evaluated and one is kept. The code generator replaces these
functions by their symbolic counterparts (``casadi.if_else`` ...); with floats they are the
plain conditional expressions below. Branches on parameters known when the code is generated
(a Python ``bool`` such as ``exact``) stay ordinary ``if`` statements.
"""

from __future__ import annotations

import math

from .._jit import njit

__all__ = ["select", "both", "is_finite", "copysign", "maximum", "minimum"]


@njit
def select(condition, if_true, if_false):
    """``if_true`` where ``condition`` holds, else ``if_false`` (both already evaluated)."""
    return if_true if condition else if_false


@njit
def both(a, b):
    """Logical ``a and b`` of two conditions (both evaluated)."""
    return a and b


@njit
def is_finite(v):
    """Whether ``v`` is finite, by arithmetic: ``v - v`` is 0 for a finite ``v`` and NaN otherwise."""
    return v - v == 0.0


@njit
def copysign(magnitude, sign):
    """``|magnitude|`` with the sign of ``sign`` (IEEE ``copysign``)."""
    return math.copysign(magnitude, sign)


@njit
def maximum(a, b):
    """The larger of ``a`` and ``b`` (``b`` if ``a`` is not larger, like ``max`` on floats)."""
    return a if a > b else b


@njit
def minimum(a, b):
    """The smaller of ``a`` and ``b`` (``b`` if ``a`` is not smaller)."""
    return a if a < b else b
