"""The one place where pus6 chooses its compiler: numba's ``njit`` with on-disk caching.

The kernels in :mod:`pus6.model.kinematics` and :mod:`pus6.model.dynamics` are plain numpy code that
numba compiles. Set the environment variable ``NUMBA_DISABLE_JIT=1`` to run the very same
code as ordinary Python (for debugging or coverage); results are identical, only slower.

**Views without reference counts** (:func:`borrowed`). numba counts the references of every array it
passes, slices or returns: an atomic increment and decrement of the array's ``meminfo``
(``NRT_incref`` / ``NRT_decref``), about 1,500 per sample of a clinical run. :func:`borrowed` returns
the same values with every array's ``meminfo`` (and ``parent``) set to NULL, for which those functions
return at once. Such a view does not keep its memory alive: it is valid only while the array it was
made from is, which for the arguments of a compiled function is the whole call.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path

import numba
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


def digest_of(root: Path) -> str:
    """The first 16 hex digits of the SHA-256 of every ``.py`` file under ``root`` (relative paths
    and contents)."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


@functools.cache
def source_digest() -> str:
    """:func:`digest_of` this package: the version of the sources the compiled kernels are made from."""
    return digest_of(Path(__file__).resolve().parent)


def cache_dir() -> str:
    """Where pus6's compiled kernels are cached: ``$NUMBA_CACHE_DIR`` (default
    ``$XDG_CACHE_HOME/pus6-numba``, ``~/.cache/pus6-numba``) / ``pus6-<source digest>``.

    numba checks a cached function against its own source file only, so a kernel edited in
    another file would leave its callers' caches stale (the compiled loop running the old
    kernel). One directory per version of the sources makes every change start a fresh cache.
    """
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "pus6-numba"
    )
    return os.path.join(base, f"pus6-{source_digest()}")


def kernels_cached() -> bool:
    """Whether :func:`cache_dir` holds compiled kernels (numba's ``.nbi`` indexes) or numba is turned off
    (``NUMBA_DISABLE_JIT=1``): False before the first run of a version of the sources, which compiles them."""
    return bool(numba.config.DISABLE_JIT) or next(Path(cache_dir()).rglob("*.nbi"), None) is not None


@contextlib.contextmanager
def _pus6_cache() -> Iterator[None]:
    """numba's cache directory set to :func:`cache_dir` while pus6 creates a dispatcher (numba
    chooses a function's cache location then), and put back afterwards: other numba code in the
    process keeps its own. Where that directory cannot be written numba falls back to its
    default location next to the sources."""
    saved = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = cache_dir()
    try:
        yield
    finally:
        numba.config.CACHE_DIR = saved


def _jit(**options) -> Callable:
    """``numba.njit(**options)`` as a decorator whose dispatchers cache in :func:`cache_dir`."""
    decorate = numba.njit(**options)

    def apply(function: Callable) -> Callable:
        with _pus6_cache():
            return decorate(function)

    return apply


#: Decorator for compiled kernels. ``error_model="numpy"``: a division by zero gives inf or NaN
#: (IEEE arithmetic, as in the C code generated from the same kernels) instead of raising. ``cache=True`` stores
#: machine code in :func:`cache_dir` so that only the first process of a version of the sources pays the compile time.
njit = _jit(cache=True, nogil=True, error_model="numpy")

#: Decorator for glue code that compiled callers inline at numba's level (the compiled loop's
#: stages, :mod:`pus6.sim.compiled`): not compiled on its own, so that LLVM optimises the kernels
#: it calls once, in its caller, rather than once more at every level of calls (first-run compile time).
njit_inline = _jit(cache=True, nogil=True, error_model="numpy", inline="always")

#: Decorator for batch kernels that loop over many states with ``numba.prange``.
njit_parallel = _jit(cache=True, nogil=True, parallel=True, error_model="numpy")

prange = numba.prange
#: The threads a :data:`njit_parallel` kernel's ``prange`` runs on.
get_num_threads = numba.get_num_threads


@functools.cache
def first_class(function, signature):
    """``function`` (a function decorated with :data:`njit`, or a plain one) compiled for exactly
    ``signature`` (a numba signature): a value that compiled code takes as an argument and calls
    (numba's first-class functions), so one compiled caller serves every function of that
    signature. Compiled once per process (and cached on disk).

    It is a C callback (``numba.cfunc``), whose address a compiled caller's argument takes as it is; a
    dispatcher (``numba.njit``) would be the same compiled code, but numba looks its address up in LLVM at
    every call of the caller that takes it (about 0.9 ms per call of the compiled loop's ``run_samples``)."""
    with _pus6_cache():
        return numba.cfunc(signature, cache=True, nogil=True, error_model="numpy")(getattr(function, "py_func", function))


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
def _borrowed(typingctx, value):
    """``value`` (an array, or a tuple of arrays and other values, nested) with its arrays as views
    without reference counts (module docstring)."""

    def codegen(context, builder, signature, args):
        return _borrow(context, builder, signature.args[0], args[0])

    return value(value), codegen


def _unchanged(value):
    """``value`` itself: plain Python (``NUMBA_DISABLE_JIT=1``, :mod:`pus6._jit`) counts no references of its own."""
    return value


#: ``borrowed(value)``: ``value`` (an array, or a tuple of arrays and other values, nested) with its arrays as
#: views without reference counts, in compiled code (module docstring); ``value`` itself with numba turned off.
borrowed = _unchanged if numba.config.DISABLE_JIT else _borrowed
