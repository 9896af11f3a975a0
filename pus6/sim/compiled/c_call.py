"""The generated C kernels of the compiled loop (:mod:`pus6._native.kernels`), called from numba by address.

:func:`terms_into`, :func:`held_step` and :func:`record` fill the pointer table of ``buffers``
(:func:`pus6._native.call.call_buffers`) with their arrays and call :func:`pus6._native.call.run`.
"""

from __future__ import annotations

import numpy as np

from ..._jit import njit
from ..._native.call import POINTER_SLOTS, WORK_SIZE, call_buffers, run

__all__ = ["POINTER_SLOTS", "WORK_SIZE", "call_buffers", "terms_into", "held_step", "record"]


@njit
def terms_into(address, x, x_dot, packed, out, buffers) -> None:
    """``loop_terms_<map>``: :func:`pus6.model.dynamics.twist_terms`' results into ``out[:TWIST_TERMS_RESULTS]``
    (C-contiguous float arrays)."""
    pointers = buffers[0]
    pointers[0] = x.ctypes.data
    pointers[1] = x_dot.ctypes.data
    pointers[2] = packed.ctypes.data
    pointers[POINTER_SLOTS] = out.ctypes.data
    run(address, buffers)


@njit
def _seven_inputs_two_results(address, buffers, a0, a1, a2, a3, a4, a5, a6):
    """Call a function of (at least) seven array inputs and two 6-vector results."""
    pointers = buffers[0]
    for slot, array in enumerate((a0, a1, a2, a3, a4)):  # same type: a homogeneous tuple
        pointers[slot] = array.ctypes.data
    pointers[5] = a5.ctypes.data
    pointers[6] = a6.ctypes.data
    first = np.empty(6)
    second = np.empty(6)
    pointers[POINTER_SLOTS] = first.ctypes.data
    pointers[POINTER_SLOTS + 1] = second.ctypes.data
    run(address, buffers)
    return first, second


@njit
def held_step(address, x, x_dot, x_ddot, tau, wrench, packed, scale, dt, buffers):
    """``loop_held_step_<map>``: :func:`pus6.model.dynamics.rk4_step_from`'s ``(x_next, x_dot_next)``
    (not finite if a stage failed); ``dt`` in s."""
    pointers, _, scalar = buffers
    scalar[0] = dt
    pointers[7] = scalar.ctypes.data
    return _seven_inputs_two_results(address, buffers, x, x_dot, x_ddot, tau, wrench, packed, scale)


@njit
def record(address, plant_terms, model_terms, x, tau, wrench, plant_scale, model_scale, buffers):
    """``loop_record_<map>``: ``(x_ddot, dq)`` from the two ``loop_terms`` vectors (the work
    arrays :func:`terms_into` wrote)."""
    return _seven_inputs_two_results(address, buffers, plant_terms, model_terms, x, tau, wrench, plant_scale,
                                     model_scale)
