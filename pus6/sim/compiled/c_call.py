"""Calling the generated C kernels (:mod:`pus6.sim.compiled.native`) from numba, by address.

A CasADi function has the C signature ``int f(const double **arg, double **res, long long *iw,
double *w, int mem)``. :func:`_call` emits a call through a function pointer given as an integer
at run time, so the numba code that uses it stays cacheable (no address is baked into it).
:func:`terms_into`, :func:`held_step` and :func:`record` fill the pointer table and call; ``buffers`` is
:func:`call_buffers`: the pointer table (inputs in its first :data:`POINTER_SLOTS` entries,
outputs in the next), CasADi's work array and a one-entry array for a scalar input.
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from ..._jit import njit

__all__ = ["POINTER_SLOTS", "WORK_SIZE", "call_buffers", "terms_into", "held_step", "record"]

#: Input (and output) pointers a generated function may use, nested calls included.
POINTER_SLOTS = 32
#: Reals of work a generated function may use.
WORK_SIZE = 2048


@intrinsic
def _call(typingctx, address, arg, res, iw, w):
    """``((int (*)(double **, double **, long long *, double *, int)) address)(arg, res, iw, w, 0)``;
    every argument an integer (an address)."""
    signature = types.int32(address, arg, res, iw, w)

    def codegen(context, builder, sig, args):
        real = ir.DoubleType().as_pointer()
        integer = ir.IntType(64).as_pointer()
        function_type = ir.FunctionType(ir.IntType(32), [real.as_pointer(), real.as_pointer(), integer, real,
                                                         ir.IntType(32)])
        target = builder.inttoptr(args[0], function_type.as_pointer())
        pointer_types = (real.as_pointer(), real.as_pointer(), integer, real)
        pointers = [builder.inttoptr(value, kind) for value, kind in zip(args[1:], pointer_types)]
        return builder.call(target, [*pointers, ir.Constant(ir.IntType(32), 0)])

    return signature, codegen


@njit
def call_buffers():
    """``(pointer table, work, scalar)`` for :func:`terms_into` and :func:`held_step`."""
    return np.zeros(2 * POINTER_SLOTS, dtype=np.int64), np.empty(WORK_SIZE), np.empty(1)


@njit
def _run(address, buffers) -> int:
    pointers, work, _ = buffers
    return _call(address, pointers.ctypes.data, pointers[POINTER_SLOTS:].ctypes.data, pointers.ctypes.data,
                 work.ctypes.data)


@njit
def terms_into(address, x, x_dot, packed, out, buffers) -> None:
    """``loop_terms_<map>``: :func:`pus6.model.dynamics.twist_terms`' results into ``out[:TWIST_TERMS_RESULTS]``
    (C-contiguous float arrays)."""
    pointers = buffers[0]
    pointers[0] = x.ctypes.data
    pointers[1] = x_dot.ctypes.data
    pointers[2] = packed.ctypes.data
    pointers[POINTER_SLOTS] = out.ctypes.data
    _run(address, buffers)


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
    _run(address, buffers)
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
