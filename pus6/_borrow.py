"""Views of arrays without reference counts, for the compiled loop's arguments.

numba counts the references of every array it passes, slices or returns: an atomic increment
and decrement of the array's ``meminfo`` (``NRT_incref`` / ``NRT_decref``), about 1,500 per
sample of a clinical run. :func:`borrowed` returns the same values with every array's ``meminfo``
(and ``parent``) set to NULL, for which those functions return at once. Such a view does not
keep its memory alive: it is valid only while the array it was made from is, which for the
arguments of a compiled function is the whole call.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["borrowed"]


def _borrow(context, builder, typ, value):
    """``value`` of numba type ``typ`` with every array in it unowned (a new reference)."""
    if isinstance(typ, types.Array):
        source = context.make_array(typ)(context, builder, value=value)
        view = context.make_array(typ)(context, builder)
        for field in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(view, field, getattr(source, field))
        view.meminfo = cgutils.get_null_value(view.meminfo.type)
        view.parent = cgutils.get_null_value(view.parent.type)
        return view._getvalue()
    if isinstance(typ, types.BaseTuple):
        items = [_borrow(context, builder, item_type, builder.extract_value(value, i))
                 for i, item_type in enumerate(typ)]
        return context.make_tuple(builder, typ, items)
    context.nrt.incref(builder, typ, value)
    return value


@intrinsic
def borrowed(typingctx, value):
    """``value`` (an array, or a tuple of arrays and other values, nested) with its arrays as views
    without reference counts (module docstring)."""

    def codegen(context, builder, signature, args):
        return _borrow(context, builder, signature.args[0], args[0])

    return value(value), codegen
