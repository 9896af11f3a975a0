"""The gait's ramp-in as a compiled kernel (numba): the one place of its formula, which
:meth:`pus6.inputs.gait.GaitTrajectory.ramp` evaluates at many times and the native controller FMU's generated
C at one (the synchronised normative gait, :mod:`pus6.codegen.controller`).

Over the first ``duration`` seconds the deviation from the mean is scaled by the quintic smoothstep
``r(u) = u^3 (10 - 15 u + 6 u^2)``, ``u = t / duration`` clipped to [0, 1], with ``r'`` and ``r''`` zero outside
``(0, duration)``; ``duration = 0`` means no ramp (``r = 1``). The operations are numpy's of the vectorised
form in the same order (``u**2`` as ``u * u``; ``u^3`` by the C library's ``pow``, as :mod:`pus6.libm`), so that
both give the same bits.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from ..model import scalar_ops

__all__ = ["CUBE", "ramp_at", "ramp_values"]

#: The exponent of ``u^3``, passed at run time (the C library's ``pow``, not a product the compiler may reorder).
CUBE = 3.0
#: Stands in for a zero duration in the division (whose result is then not used).
_TINY = 1e-300


@njit
def ramp_at(t, duration, cube):
    """``(r, r', r'')`` (-, 1/s, 1/s^2) at time ``t`` (s) of a ramp of ``duration`` (s, >= 0); ``cube`` is 3.0."""
    none = duration == 0.0
    u = scalar_ops.minimum(scalar_ops.maximum(t / scalar_ops.maximum(duration, _TINY), 0.0), 1.0)
    inside = scalar_ops.both(t > 0.0, t < duration)
    r = u**cube * (10.0 - 15.0 * u + 6.0 * (u * u))  # the C library's pow (cube at run time)
    r1 = 30.0 * (u * u) * ((1.0 - u) * (1.0 - u)) / scalar_ops.maximum(duration, _TINY)
    r2 = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / scalar_ops.maximum(duration * duration, _TINY)
    return (scalar_ops.select(none, 1.0, r), scalar_ops.select(inside, r1, 0.0), scalar_ops.select(inside, r2, 0.0))


@njit
def ramp_values(times, duration, cube):
    """:func:`ramp_at` at each of ``times`` (s): three arrays of their shape."""
    r, r1, r2 = np.empty(times.size), np.empty(times.size), np.empty(times.size)
    for i in range(times.size):
        r[i], r1[i], r2[i] = ramp_at(times[i], duration, cube)
    return r, r1, r2
