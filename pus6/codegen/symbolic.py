"""Symbolic evaluation of pus6's kernels: numpy and the scalar choices on CasADi ``SX``.

The kernels are numba code written against ``np`` and :mod:`pus6.model.scalar_ops`. With
``NUMBA_DISABLE_JIT=1`` numba leaves them plain Python functions, and Python's arithmetic
works on CasADi's symbolic scalars; what does not is creating float arrays (a float array
cannot hold a symbol), math functions that only know floats, and choices by ``if`` on a
computed value. :func:`symbolic_kernels` therefore points the kernel modules' ``np`` at
:class:`SymbolicNumpy` (arrays of dtype object, math from CasADi) and the functions of
:mod:`pus6.model.scalar_ops` at CasADi's ``if_else`` and ``copysign``, evaluates, and restores
both. Evaluating a kernel on symbolic inputs then records its expression graph, operation
by operation in the order the compiled kernel executes them, and CasADi writes it as C.
"""

from __future__ import annotations

import contextlib
import importlib
import itertools
import os
import types
from collections.abc import Iterator, Sequence

import casadi
import numpy

__all__ = ["Sym", "SymbolicNumpy", "symbolic_kernels", "symbols", "vector", "function", "KERNEL_MODULES"]

#: Modules whose ``np`` is replaced while kernels are evaluated symbolically.
KERNEL_MODULES = (
    "pus6.model.small_linalg",
    "pus6.model.rotations",
    "pus6.model.kinematics",
    "pus6.model.dynamics",
    "pus6.control.kernels",
    "pus6.model.conditioning",
    "pus6.safety.kernels",
    "pus6.hardware.actuation_kernels",
)


def _elementwise(function):
    """``function`` applied to a scalar or to every element of an array."""

    def apply(value):
        if isinstance(value, numpy.ndarray):
            return numpy.frompyfunc(function, 1, 1)(value)
        return function(value)

    return apply


#: Creation order of :class:`Sym` scalars (their ``rank``).
_RANKS = itertools.count()


class Sym:
    """A symbolic scalar (a CasADi ``SX``) that behaves like a float inside numpy arrays.

    A bare ``SX`` on the left of an operator takes a numpy array on the right over as a
    CasADi matrix; this wrapper declines (``NotImplemented``), so numpy broadcasts the scalar
    over the array element by element, exactly as it does for a float.

    The two operands of a sum or a product of symbols are recorded in the order in which they
    were made (``rank``), whichever order the kernel wrote: ``a * b`` and ``b * a`` become the
    same expression, which the merge of common subexpressions (:func:`function`) computes once.
    IEEE addition and multiplication are commutative to the last bit, so the values do not change.
    """

    __slots__ = ("rank", "sx")

    def __init__(self, sx) -> None:
        self.sx = sx
        self.rank = next(_RANKS)

    # A factory used in the class body (its first argument is not self).
    def _binary(function, reflected=False, identity=None, commutative=False):  # noqa: N805
        def method(self, other):
            if isinstance(other, numpy.ndarray):
                return NotImplemented
            if identity is not None and not isinstance(other, Sym):
                shortcut = identity(float(other))
                if shortcut is not None:
                    return self if shortcut == "self" else shortcut
            if commutative and isinstance(other, Sym):
                first, second = (self, other) if self.rank < other.rank else (other, self)
                return Sym(function(first.sx, second.sx))
            other = other.sx if isinstance(other, Sym) else other
            return Sym(function(other, self.sx) if reflected else function(self.sx, other))

        return method

    # Operations with the constants 0 and 1 that the kernels' zero-initialised arrays and
    # identity matrices bring are not recorded: x + 0, x - 0, x * 1, x / 1 are x and x * 0 is
    # 0 (for finite x; only the sign of a zero result can differ), so the generated code does
    # not spend instructions on them.
    __add__ = _binary(lambda a, b: a + b, identity=lambda c: "self" if c == 0.0 else None, commutative=True)
    __radd__ = _binary(lambda a, b: a + b, True, identity=lambda c: "self" if c == 0.0 else None, commutative=True)
    __sub__ = _binary(lambda a, b: a - b, identity=lambda c: "self" if c == 0.0 else None)
    __rsub__ = _binary(lambda a, b: a - b, True)
    __mul__ = _binary(lambda a, b: a * b, identity=lambda c: "self" if c == 1.0 else (0.0 if c == 0.0 else None),
                      commutative=True)
    __rmul__ = _binary(lambda a, b: a * b, True, identity=lambda c: "self" if c == 1.0 else (0.0 if c == 0.0 else None),
                       commutative=True)
    __truediv__ = _binary(lambda a, b: a / b, identity=lambda c: "self" if c == 1.0 else None)
    __rtruediv__ = _binary(lambda a, b: a / b, True)
    __pow__ = _binary(lambda a, b: a**b)
    __rpow__ = _binary(lambda a, b: a**b, True)
    __lt__ = _binary(lambda a, b: a < b)
    __le__ = _binary(lambda a, b: a <= b)
    __gt__ = _binary(lambda a, b: a > b)
    __ge__ = _binary(lambda a, b: a >= b)
    __eq__ = _binary(lambda a, b: a == b)
    __ne__ = _binary(lambda a, b: a != b)
    __hash__ = None
    del _binary

    def __neg__(self) -> Sym:
        return Sym(-self.sx)

    def __pos__(self) -> Sym:
        return self

    def __abs__(self) -> Sym:
        return Sym(casadi.fabs(self.sx))

    def __bool__(self) -> bool:
        raise TypeError("a kernel branched on a computed value; use pus6.model.scalar_ops.select")

    def __float__(self) -> float:
        raise TypeError("a symbolic scalar has no float value")


def _unwrap(value):
    return value.sx if isinstance(value, Sym) else value


def _lift(function):
    """A CasADi function of scalars as a function of :class:`Sym` or floats."""

    def apply(*args):
        if not any(isinstance(a, Sym) for a in args):
            return float(function(*args))
        return Sym(function(*(_unwrap(a) for a in args)))

    return apply


class SymbolicNumpy(types.SimpleNamespace):
    """The part of numpy the kernels use, for arrays of symbolic scalars; every other name is numpy's."""

    sqrt = staticmethod(_elementwise(_lift(casadi.sqrt)))
    sin = staticmethod(_elementwise(_lift(casadi.sin)))
    cos = staticmethod(_elementwise(_lift(casadi.cos)))
    exp = staticmethod(_elementwise(_lift(casadi.exp)))
    tanh = staticmethod(_elementwise(_lift(casadi.tanh)))
    abs = staticmethod(_elementwise(abs))

    @staticmethod
    def zeros(shape, dtype=None) -> numpy.ndarray:
        """An object array of zeros (that later holds symbols)."""
        return numpy.full(shape, 0.0, dtype=object)

    empty = zeros

    @staticmethod
    def full(shape, value, dtype=None) -> numpy.ndarray:
        return numpy.full(shape, value, dtype=object)

    @staticmethod
    def eye(n: int) -> numpy.ndarray:
        out = numpy.full((n, n), 0.0, dtype=object)
        for k in range(n):
            out[k, k] = 1.0
        return out

    @staticmethod
    def empty_like(array) -> numpy.ndarray:
        return numpy.full(numpy.shape(array), 0.0, dtype=object)

    zeros_like = empty_like

    def __getattr__(self, name: str):
        return getattr(numpy, name)


def _select(condition, if_true, if_false):
    if not isinstance(condition, Sym):
        return if_true if condition else if_false
    return Sym(casadi.if_else(condition.sx, _unwrap(if_true), _unwrap(if_false)))


def _maximum(a, b):
    return _select(a > b, a, b)


def _minimum(a, b):
    return _select(a < b, a, b)


def _both(a, b):
    if not isinstance(a, Sym) and not isinstance(b, Sym):
        return a and b
    return Sym(casadi.logic_and(_unwrap(a), _unwrap(b)))


def _is_finite(v):
    return v - v == 0.0


_SCALAR_OPS = {"select": _select, "both": _both, "is_finite": _is_finite, "copysign": _lift(casadi.copysign), "maximum": _maximum, "minimum": _minimum}


@contextlib.contextmanager
def symbolic_kernels(modules: Sequence[str] = ()) -> Iterator[None]:
    """Within this context the kernels of :data:`KERNEL_MODULES` and ``modules`` (e.g. the module of
    a controller kind's law added to :data:`pus6.control.registry.CONTROLLER_KINDS`) evaluate on
    ``SX`` scalars.

    Raises
    ------
    RuntimeError
        If numba compiles the kernels (the process must start with ``NUMBA_DISABLE_JIT=1``).
    """
    if os.environ.get("NUMBA_DISABLE_JIT") != "1":
        raise RuntimeError("symbolic evaluation needs the plain-Python kernels: set NUMBA_DISABLE_JIT=1")
    scalar_ops = importlib.import_module("pus6.model.scalar_ops")
    saved_ops = {name: getattr(scalar_ops, name) for name in _SCALAR_OPS}
    modules = [importlib.import_module(name) for name in dict.fromkeys((*KERNEL_MODULES, *modules))]
    saved_np = [module.np for module in modules]
    simplifying = casadi.GlobalOptions.getSimplificationOnTheFly()
    try:
        # CasADi rewrites some expressions as it builds them ((1/y)*x -> x/y, (3x)2 -> 6x),
        # which changes the rounding; off, the graph is the kernel's operations as written.
        casadi.GlobalOptions.setSimplificationOnTheFly(False)
        for name, function in _SCALAR_OPS.items():
            setattr(scalar_ops, name, function)
        for module in modules:
            module.np = SymbolicNumpy()
        yield
    finally:
        casadi.GlobalOptions.setSimplificationOnTheFly(simplifying)
        for name, function in saved_ops.items():
            setattr(scalar_ops, name, function)
        for module, saved in zip(modules, saved_np):
            module.np = saved


def symbols(name: str, size: int) -> tuple[casadi.SX, numpy.ndarray]:
    """A symbolic input vector and its elements as an object array (what kernels take)."""
    sym = casadi.SX.sym(name, size)
    return sym, numpy.array([Sym(sym[k]) for k in range(size)], dtype=object)


def vector(values: Sequence | numpy.ndarray | float) -> casadi.SX:
    """A column ``SX`` of a kernel result (array of symbols and floats, or a scalar)."""
    flat = numpy.ravel(numpy.asarray(values, dtype=object))
    return casadi.vertcat(*[v.sx if isinstance(v, Sym) else casadi.SX(float(v)) for v in flat])


def function(name: str, inputs: Sequence, outputs: Sequence, input_names: Sequence[str],
             output_names: Sequence[str], options: dict | None = None) -> casadi.Function:
    """A CasADi function of the recorded graph with common subexpressions merged (with the operands of
    sums and products in a fixed order, :class:`Sym`, a merge also finds ``b * a`` equal to ``a * b``).

    The merge (option ``cse``) rebuilds the graph; it runs with CasADi's on-the-fly
    simplification off, like the recording, because with it on the rebuilt graph rounds
    differently ((1/y)*x becomes x/y): off, every value stays bit for bit the kernel's
    (``tests/test_codegen.py``). ``options`` adds CasADi function options (e.g. ``never_inline``)."""
    simplifying = casadi.GlobalOptions.getSimplificationOnTheFly()
    try:
        casadi.GlobalOptions.setSimplificationOnTheFly(False)
        return casadi.Function(name, list(inputs), list(outputs), list(input_names), list(output_names),
                               {"cse": True, **(options or {})})
    finally:
        casadi.GlobalOptions.setSimplificationOnTheFly(simplifying)
