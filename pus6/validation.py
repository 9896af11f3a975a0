"""Argument checks shared by the library's public functions: shapes and finiteness.

Each raises :class:`pus6.errors.InputError` (a ``ValueError``) naming the argument. Only real
numbers pass: booleans, complex numbers and text are refused rather than converted (numpy
would turn ``True`` into 1.0 and drop an imaginary part with only a warning).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .errors import InputError

__all__ = ["check_vector", "check_batch", "format_values"]


def format_values(values: ArrayLike, digits: int = 6) -> str:
    """``values`` as ``[a, b, ...]`` with ``digits`` significant digits, for messages
    (e.g. a pose: ``[0.182163, 0.420023, 1.01501e-05, 0, 0, 0]``)."""
    return "[" + ", ".join(f"{float(v):.{digits}g}" for v in np.ravel(values)) + "]"


#: numpy dtype kinds of real numbers: signed and unsigned integers, floats.
_REAL_KINDS = "iuf"


def _real_kind(value: ArrayLike) -> bool:
    """Whether ``value`` holds only real numbers (a bool inside a list of floats counts as not:
    numpy would give a float array)."""
    if isinstance(value, np.ndarray):
        return value.dtype.kind in _REAL_KINDS
    if isinstance(value, (list, tuple)) and any(isinstance(v, (bool, np.bool_)) for v in value):
        return False
    try:
        kind = np.asarray(value).dtype.kind
    except (TypeError, ValueError):  # ragged nesting
        return False
    return kind in _REAL_KINDS and all(_real_kind(v) for v in value if isinstance(v, (list, tuple)))


def _not_real(name: str, value: ArrayLike, shape: str) -> InputError:
    kinds = {"b": "booleans", "c": "complex numbers", "U": "text", "S": "bytes"}
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):  # ragged nesting
        what, small = "a ragged array", False
    else:
        mixed_bool = isinstance(value, (list, tuple)) and arr.dtype.kind in _REAL_KINDS
        what = "booleans" if mixed_bool else kinds.get(arr.dtype.kind, "non-numeric values")
        small = arr.size <= 12
    shown = f": {value!r}" if small else ""
    return InputError(f"{name} must be an array of real numbers of shape {shape}, got {what}{shown}")


def check_vector(name: str, value: ArrayLike, length: int = 6) -> np.ndarray:
    """Check one argument: a finite vector of real numbers of the given length, as floats."""
    if not _real_kind(value):
        raise _not_real(name, value, f"({length},)")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a numeric array of shape ({length},), got {value!r}") from None
    if arr.shape != (length,):
        raise InputError(f"{name} must have shape ({length},), got shape {arr.shape}")
    # One reduction on the fast path: NaN or inf anywhere makes the sum non-finite (and so can
    # an overflow, hence the exact check before reporting).
    if not math.isfinite(arr.sum()) and not np.isfinite(arr).all():
        raise InputError(f"{name} contains NaN or inf: {arr.tolist()}")
    return arr


def check_batch(name: str, value: ArrayLike) -> np.ndarray:
    """Check a batch argument: a finite array of real numbers of shape (N, 6), as C-contiguous floats."""
    if not _real_kind(value):
        raise _not_real(name, value, "(N, 6)")
    try:
        arr = np.ascontiguousarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a numeric array of shape (N, 6)") from None
    if arr.ndim != 2 or arr.shape[1] != 6:
        raise InputError(f"{name} must have shape (N, 6), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        rows = np.flatnonzero(~np.isfinite(arr).all(axis=1))
        raise InputError(f"{name} contains NaN or inf in row(s) {rows[:10].tolist()}")
    return arr
