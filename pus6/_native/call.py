"""Calling a generated C function (a CasADi function) from numba, by its address.

A CasADi function has the C signature ``int f(const double **arg, double **res, long long *iw,
double *w, int mem)``. :func:`run` emits a call through a function pointer given as an integer
at run time, so the numba code that uses it stays cacheable (no address is baked into it).
``buffers`` is :func:`call_buffers`: the pointer table (inputs in its first :data:`POINTER_SLOTS`
entries, outputs in the next), CasADi's work array and a one-entry array for a scalar input.
Callers fill the pointer table with their arrays' addresses and call :func:`run`
(:mod:`pus6.sim.compiled.c_call`, :func:`pus6.hardware.actuation_kernels.advance`).
"""

from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from .._jit import njit

__all__ = ["POINTER_SLOTS", "WORK_SIZE", "call_buffers", "run"]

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
    """``(pointer table, work, scalar)`` for :func:`run`."""
    return np.zeros(2 * POINTER_SLOTS, dtype=np.int64), np.empty(WORK_SIZE), np.empty(1)


@njit
def run(address, buffers) -> int:
    """Call the function at ``address`` with the pointers of ``buffers``; its return code (0: done)."""
    pointers, work, _ = buffers
    return _call(address, pointers.ctypes.data, pointers[POINTER_SLOTS:].ctypes.data, pointers.ctypes.data,
                 work.ctypes.data)
