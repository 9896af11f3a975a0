"""Checks shared by the controller parameter dataclasses (private).

Every gain may be a scalar (same value on all six axes) or a 6-vector (one value per axis
of the pose ``x = [px, py, pz, alpha, beta, gamma]``). The helpers return a read-only
float array of shape (6,) and raise :class:`~pus6.errors.ParameterError` naming the
parameter and the offending value.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from ..validation import check_vector as vector  # noqa: F401 (the controllers' argument check)

N_AXES = 6


def axis_gain(
    name: str,
    value: ArrayLike,
    *,
    lower: float | None = 0.0,
    upper: float | None = None,
    lower_inclusive: bool = False,
    upper_inclusive: bool = False,
) -> np.ndarray:
    """Validate one gain and broadcast it to shape (6,).

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    value : float or array_like, shape (6,)
        The gain.
    lower, upper : float or None
        Bounds; ``None`` for no bound. By default the gain must be strictly positive.
    lower_inclusive, upper_inclusive : bool
        Whether the bounds themselves are allowed.

    Returns
    -------
    numpy.ndarray, shape (6,)
        Read-only copy of the gain.

    Raises
    ------
    ParameterError
        For a wrong shape, a non-finite entry or an entry outside the bounds.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number or a 6-vector, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(N_AXES, float(arr))
    elif arr.shape != (N_AXES,):
        raise ParameterError(f"{name} must be a scalar or have shape (6,), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ParameterError(f"{name} must be finite, got {arr.tolist()}")
    if lower is not None:
        bad = arr < lower if lower_inclusive else arr <= lower
        if bad.any():
            op = ">=" if lower_inclusive else ">"
            raise ParameterError(f"{name} must be {op} {lower:g} on every axis, got {gain_text(arr)}")
    if upper is not None:
        bad = arr > upper if upper_inclusive else arr >= upper
        if bad.any():
            op = "<=" if upper_inclusive else "<"
            raise ParameterError(f"{name} must be {op} {upper:g} on every axis, got {gain_text(arr)}")
    arr.setflags(write=False)
    return arr


@dataclasses.dataclass(frozen=True)
class GainRule:
    """The bounds one gain must meet on every axis: the data of a parameter class's checks.

    The parameter classes check their gains with :func:`check_gains` over their ``RULES``; the
    native controller FMU gets the same rules as generated C tables
    (:mod:`pus6.codegen.headers`), so both refuse the same values with the same wording.

    Attributes
    ----------
    name : str
        The gain (a field of the parameter class).
    lower, upper : float or None
        Bounds (the gain's unit); ``None`` for none. By default the gain must be > 0.
    lower_inclusive, upper_inclusive : bool
        Whether the bounds themselves are allowed.
    above : str or None
        Another gain, checked before this one, that this one must exceed on every axis.
    why : str
        Why it must exceed ``above`` (shown in the message).
    """

    name: str
    lower: float | None = 0.0
    upper: float | None = None
    lower_inclusive: bool = False
    upper_inclusive: bool = False
    above: str | None = None
    why: str = ""

    def check(self, value: ArrayLike, other: np.ndarray | None = None) -> np.ndarray:
        """``value`` validated (:func:`axis_gain`) and, with ``above``, compared with ``other``
        (that gain, already validated); a read-only array of shape (6,)."""
        arr = axis_gain(self.name, value, lower=self.lower, upper=self.upper, lower_inclusive=self.lower_inclusive,
                        upper_inclusive=self.upper_inclusive)
        if self.above is not None:
            bad = np.flatnonzero(arr <= other)
            if bad.size:
                raise ParameterError(
                    f"{self.name} must be greater than {self.above} on every axis ({self.why}); "
                    f"axis {bad.tolist()} has {self.name} = {arr[bad].tolist()} <= {self.above} = {other[bad].tolist()}"
                )
        return arr


def check_gains(params: object, rules: tuple[GainRule, ...]) -> None:
    """Validate the gains of a frozen parameter dataclass by ``rules``, in their order, and
    replace each by its read-only (6,) array.

    Raises
    ------
    ParameterError
        Naming the first gain that breaks its rule and its value.
    """
    for rule in rules:
        other = getattr(params, rule.above) if rule.above is not None else None
        object.__setattr__(params, rule.name, rule.check(getattr(params, rule.name), other))


def positive_scalar(name: str, value: float, *, allow_inf: bool = False) -> float:
    """Validate a strictly positive scalar (e.g. a sampling period in s), finite unless
    ``allow_inf`` (e.g. an ideal, infinitely fast current loop)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a positive number, got {value!r}") from None
    if not (v > 0.0 and (allow_inf or np.isfinite(v))):
        kind = "positive" if allow_inf else "positive finite"
        raise ParameterError(f"{name} must be a {kind} number, got {value!r}")
    return v


class ArrayFieldsEq:
    """Mixin for dataclasses holding numpy arrays: field-wise ``array_equal`` comparison
    (the generated ``__eq__`` would raise on arrays). Instances are unhashable."""

    __hash__ = None  # type: ignore[assignment]

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        for f in dataclasses.fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if not np.array_equal(a, b):
                    return False
            elif a != b:
                return False
        return True


def gain_text(arr: np.ndarray, spec: str = "") -> str:
    """Compact text of a gain: one number if all entries agree, else the list.

    Parameters
    ----------
    arr : numpy.ndarray, shape (6,)
        The gain (any unit).
    spec : str
        Format specification of each number: ``""`` (default) for the exact shortest
        round-trip form (error messages), ``"g"`` for six significant digits (``repr``).
    """
    shown = arr[:1] if np.all(arr == arr[0]) else arr
    numbers = [format(float(v), spec) for v in shown]
    return numbers[0] if len(numbers) == 1 else "[" + ", ".join(numbers) + "]"
