"""How tracking errors are made visible: scales, the error colour map and readout text.

* :class:`ErrorScale` – the exaggeration ``k`` of the "exaggerated actual" platform (drawn at
  the desired pose plus ``k`` times the error, translation and rotation, like the deformation
  scale of an FEA post-processor; a 1-2-5 number chosen so that the run's largest position
  error is drawn :data:`EXAGGERATED_LENGTH` from the desired pose and its largest angle error
  at most :data:`EXAGGERATED_ANGLE`), and the position error at which the platform turns
  fully red (the run's largest error, rounded up to a 1-2-5 number).
* :func:`exaggerated_pose` – ``x_d + k (x - x_d)``.
* :func:`arrow_shown` – whether the error arrow is drawn (only when its exaggerated length
  reaches :data:`ARROW_MIN_LENGTH`: below it the direction is round-off).
* :func:`error_colour` – green (no error) through yellow to red (at the limit).
* :func:`format_length`, :func:`format_angle` – SI readouts with a unit prefix (nm, µm, mm, ...).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "ErrorScale",
    "error_colour",
    "exaggerated_pose",
    "arrow_shown",
    "format_length",
    "format_angle",
    "nice_number",
    "EXAGGERATIONS",
]

#: Distance (m) from the desired pose at which the run's largest position error is drawn, at most.
EXAGGERATED_LENGTH = 0.08
#: Largest exaggerated angle error (rad) the default ``k`` draws.
EXAGGERATED_ANGLE = 0.25
#: Drawn (exaggerated) length of the error arrow (m) below which the arrow is hidden.
ARROW_MIN_LENGTH = 0.004
#: Errors below this (m or rad) count as zero when choosing scales.
TINY_ERROR = 1e-9
#: Exaggerations offered in the panel (1-2-5 steps).
EXAGGERATIONS = tuple(m * 10.0**e for e in range(0, 7) for m in (1, 2, 5))
_GREEN, _YELLOW, _RED = np.array([60, 190, 90]), np.array([240, 200, 40]), np.array([220, 40, 40])


def nice_number(value: float, up: bool = False) -> float:
    """The 1-2-5 number (1, 2, 5, 10, 20, ...) nearest below ``value`` (above it if ``up``).

    Parameters
    ----------
    value : float
        A positive number.
    up : bool
        Round up instead of down.
    """
    exponent = math.floor(math.log10(value))
    for mantissa in (1, 2, 5, 10) if up else (10, 5, 2, 1):
        candidate = mantissa * 10.0**exponent
        if (candidate >= value * (1 - 1e-12)) if up else (candidate <= value * (1 + 1e-12)):
            return candidate
    return 10.0 ** (exponent + (1 if up else 0))


@dataclasses.dataclass(frozen=True)
class ErrorScale:
    """Scales of the error overlay.

    Attributes
    ----------
    exaggeration : float
        ``k``: the exaggerated platform sits at ``x_d + k (x - x_d)`` (-); the error arrow and
        the error trail use the same ``k``.
    colour_limit : float
        Position error norm (m) at which the platform is fully red.
    shared : str
        When several runs share these scales: which run's error sets them (their platforms are
        then coloured by run, not by the error); ``""`` for one run.
    """

    exaggeration: float
    colour_limit: float
    shared: str = ""

    @classmethod
    def for_max_error(cls, max_error: float, max_angle_error: float = 0.0) -> ErrorScale:
        """Scales for a run whose largest position error norm is ``max_error`` (m) and largest
        angle error norm ``max_angle_error`` (rad)."""
        error = max(float(max_error), TINY_ERROR)
        angle = max(float(max_angle_error), TINY_ERROR)
        k = nice_number(max(min(EXAGGERATED_LENGTH / error, EXAGGERATED_ANGLE / angle), 1.0))
        return cls(exaggeration=min(k, EXAGGERATIONS[-1]), colour_limit=nice_number(error, up=True))

    def with_exaggeration(self, k: float) -> ErrorScale:
        """The same scales with exaggeration ``k`` (> 0)."""
        if not (np.isfinite(k) and k > 0):
            raise ValueError(f"the exaggeration must be a positive number, got {k}")
        return dataclasses.replace(self, exaggeration=float(k))

    def covers(self, max_error: float) -> bool:
        """Whether an error of ``max_error`` (m) still fits these scales (live runs rescale when not);
        with the round-off :func:`nice_number` allows, so that a run's own scale always covers it."""
        return max_error <= self.colour_limit * (1 + 1e-12)

    def legend(self) -> str:
        """One line explaining the overlay."""
        if self.shared:
            return f"error drawn x{self.exaggeration:g} for every run ({self.shared}) | colour: run"
        return (
            f"error drawn x{self.exaggeration:g} | colour |e_p| 0 (green) to "
            f"{format_length(self.colour_limit)} (red)"
        )


def exaggerated_pose(x: ArrayLike, x_d: ArrayLike, k: float) -> np.ndarray:
    """``x_d + k (x - x_d)`` (m, rad): the pose error, translation and angles, times ``k``.

    Parameters
    ----------
    x, x_d : array_like, shape (6,) or (N, 6)
        Pose and desired pose (m, rad).
    k : float
        Exaggeration (-).
    """
    x_d = np.asarray(x_d, dtype=float)
    return x_d + k * (np.asarray(x, dtype=float) - x_d)


def arrow_shown(error_norm: float, k: float) -> bool:
    """Whether the error arrow is drawn: its length ``k |e_p|`` is at least :data:`ARROW_MIN_LENGTH`."""
    return k * error_norm >= ARROW_MIN_LENGTH


def error_colour(error: float, limit: float) -> tuple[int, int, int]:
    """RGB colour for a position error norm ``error`` (m) on a scale ending at ``limit`` (m)."""
    f = min(max(error / limit, 0.0), 1.0)
    rgb = _GREEN + (_YELLOW - _GREEN) * 2 * f if f < 0.5 else _YELLOW + (_RED - _YELLOW) * (2 * f - 1)
    return tuple(int(round(c)) for c in rgb)


_PREFIXES = ((1.0, ""), (1e-3, "m"), (1e-6, "µ"), (1e-9, "n"))


def _with_prefix(value: float, unit: str) -> str:
    """``value`` in ``unit`` with the prefix (none, m, µ, n) that leaves at least 1 before the point."""
    if value == 0 or not np.isfinite(value):
        return f"{value:g} {unit}"
    factor, prefix = next(((f, p) for f, p in _PREFIXES if abs(value) >= f * (1 - 5e-4)), _PREFIXES[-1])
    return f"{value / factor:.3g} {prefix}{unit}"


def format_length(metres: float) -> str:
    """A length with a unit prefix, 3 significant digits: ``0.0123`` → ``'12.3 mm'``, ``4e-7`` → ``'400 nm'``."""
    return _with_prefix(metres, "m")


def format_angle(radians: float) -> str:
    """An angle with a unit prefix, 3 significant digits: ``4.5e-5`` → ``'45 µrad'``."""
    return _with_prefix(radians, "rad")
