"""Calling a compiled function of many arguments chunk after chunk without numba typing each of them.

At every call a numba dispatcher finds the types of all its arguments (``typeof``) to choose the
compiled specialisation: for :func:`pus6.sim.compiled.loop.run_samples`, whose 29 arguments include
nested tuples of arrays (the case's plant, sensing, drives, supervisor), about 1 ms per call, 2 µs per
sample of a 500-sample chunk. :class:`TypedCall` types only the arguments that are not the very
objects of its previous call and, where the types are those of that call, calls the specialisation's
compiled entry point (``dispatcher.overloads[types].entry_point``, what the dispatcher itself calls)
directly: the same machine code with the same arguments, so the same results.
"""

from __future__ import annotations

from typing import Any

__all__ = ["TypedCall"]


class TypedCall:
    """``dispatcher(*args)``, its arguments typed once per new object (see the module docstring).

    An argument that is the same object as at the previous call is taken to have the same type: a
    tuple cannot change, an array keeps its dtype, dimensions and layout (pus6 does not change the
    ``writeable`` flag of the arrays it passes). Every other argument is typed by the dispatcher
    (``typeof_pyval``); where a type differs from the previous call's, or the dispatcher has no
    specialisation for them yet, the call goes through the dispatcher, which compiles one if needed.

    Parameters
    ----------
    dispatcher
        A numba dispatcher (a function decorated with ``numba.njit``).
    """

    def __init__(self, dispatcher: Any) -> None:
        self._dispatcher = dispatcher
        self._args: tuple = ()
        self._types: tuple = ()
        self._entry = None

    def __call__(self, *args: Any) -> Any:
        """The dispatcher's result for ``args``."""
        previous, known = self._args, self._types
        same_count = len(previous) == len(args)
        types = tuple(
            known[i] if same_count and value is previous[i] else self._dispatcher.typeof_pyval(value)
            for i, value in enumerate(args)
        )
        self._args = args
        if types == known and self._entry is not None:
            return self._entry(*args)
        result = self._dispatcher(*args)
        compiled = self._dispatcher.overloads.get(types)
        self._types, self._entry = types, None if compiled is None else compiled.entry_point
        return result
