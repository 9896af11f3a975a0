"""External disturbance wrenches ``w(t)`` acting on the platform.

A disturbance is a callable ``wrench = disturbance(t)`` returning a (6,) array: the force
``[fx, fy, fz]`` (N) at the platform centre P followed by the moment ``[nx, ny, nz]`` (N m),
both in the world frame (SPEC.md §4), for a time ``t`` (s). It is what
:func:`pus6.sim.simulation.simulate` takes as ``disturbance``. Every :class:`Disturbance` also
reports

* :attr:`~Disturbance.step_times` – the times (s) at which it jumps, for the settling-time
  metric of :mod:`pus6.results.metrics`;
* :attr:`~Disturbance.time_span` – where it is defined;
* :attr:`~Disturbance.label` – a short description for reports and plot titles.

Kinds:

* :class:`NoDisturbance` – zero wrench.
* :class:`SinusoidDisturbance` – ``offset + amplitude sin(omega t + phase)`` per component.
* :class:`StepDisturbance` – ``value`` while ``start < t < end`` (strict, as the paper's
  "5 s < t < 6 s"), zero otherwise.
* :class:`CsvDisturbance` – samples from a CSV file (columns ``time``, ``wrench[1]`` ...
  ``wrench[6]``), linearly interpolated.
* :class:`SumDisturbance` – the sum of several.

Examples
--------
The two disturbances of the paper's Section 5.2:

>>> import numpy as np
>>> case1 = SinusoidDisturbance(amplitude=[5, 5, 5, 0.1, 0.1, 0.1], omega=0.5)
>>> case2 = StepDisturbance(value=[5, 5, 5, 0, 0, 0], start=5.0, end=6.0)
>>> case2(5.5).tolist(), case2(6.0).tolist(), case2.step_times
([5.0, 5.0, 5.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 0.0], (5.0, 6.0))
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError, Pus6Error, ScenarioError
from ..model import scalar_ops
from ..tables import indexed_names, read_csv

__all__ = [
    "Disturbance",
    "NoDisturbance",
    "SinusoidDisturbance",
    "StepDisturbance",
    "CsvDisturbance",
    "SumDisturbance",
    "WRENCH_COLUMNS",
]

#: Column names of a wrench in CSV files (the same as in a results ``timeseries.csv``).
WRENCH_COLUMNS = indexed_names("wrench")


def _wrench_vector(name: str, value: ArrayLike) -> np.ndarray:
    """A finite (6,) float array, or InputError naming the argument."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be 6 numbers (N, N, N, N m, N m, N m), got {value!r}") from None
    if arr.shape != (6,):
        raise InputError(f"{name} must have 6 components (force N, moment N m), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise InputError(f"{name} contains NaN or inf: {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def _finite(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{name} must be finite, got {value!r}")
    return v


class Disturbance(abc.ABC):
    """Base class of disturbance wrenches (see the module docstring)."""

    @abc.abstractmethod
    def __call__(self, t: float) -> np.ndarray:
        """Wrench ``[f (N); n (N m)]`` at P, world frame, at time ``t`` (s); shape (6,)."""

    def at_times(self, times: np.ndarray) -> np.ndarray:
        """The wrench at each of ``times`` (s), shape (N, 6): the same numbers, bit for bit, as
        calling the disturbance at each time (the compiled loop takes a chunk of samples at
        once). Raises as the call does where the wrench is not defined. Subclasses replace this
        per-time loop with array arithmetic."""
        return np.array([np.asarray(self(float(t)), dtype=float) for t in times]).reshape(len(times), 6)

    @property
    def step_times(self) -> tuple[float, ...]:
        """Times (s) at which the wrench jumps, increasing; none by default."""
        return ()

    @property
    def time_span(self) -> tuple[float, float]:
        """First and last time (s) at which the wrench is defined; all times by default."""
        return (-math.inf, math.inf)

    @property
    @abc.abstractmethod
    def label(self) -> str:
        """Short description, e.g. ``"step [5, 5, 5, 0, 0, 0] for 5 < t < 6 s"``."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.label})"


def _format_vector(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{c:g}" for c in v) + "]"


class NoDisturbance(Disturbance):
    """Zero wrench at all times."""

    def __call__(self, t: float) -> np.ndarray:
        return np.zeros(6)

    def at_times(self, times: np.ndarray) -> np.ndarray:
        return np.zeros((len(times), 6))

    @property
    def label(self) -> str:
        return "none"


class SinusoidDisturbance(Disturbance):
    """``offset + amplitude sin(omega t + phase)``, componentwise.

    Parameters
    ----------
    amplitude : array_like, shape (6,)
        Amplitude of the force (N) and moment (N m) components.
    omega : float
        Angular frequency (rad/s).
    phase : float
        Phase at ``t = 0`` (rad).
    offset : array_like, shape (6,), optional
        Constant part (N, N m); default zero.
    """

    def __init__(self, amplitude: ArrayLike, omega: float, phase: float = 0.0, offset: ArrayLike | None = None) -> None:
        self.amplitude = _wrench_vector("amplitude", amplitude)
        self.omega = _finite("omega", omega)
        self.phase = _finite("phase", phase)
        self.offset = _wrench_vector("offset", np.zeros(6) if offset is None else offset)

    def __call__(self, t: float) -> np.ndarray:
        return self.offset + self.amplitude * math.sin(self.omega * t + self.phase)

    def at_times(self, times: np.ndarray) -> np.ndarray:
        # math.sin per time, as the call (numpy's sin may round differently)
        sines = np.array([math.sin(self.omega * float(t) + self.phase) for t in times])
        return self.offset + self.amplitude * sines[:, None]

    @property
    def label(self) -> str:
        phase = f" + {self.phase:g}" if self.phase else ""
        offset = f"{_format_vector(self.offset)} + " if self.offset.any() else ""
        return f"{offset}{_format_vector(self.amplitude)} sin({self.omega:g}t{phase})"


class StepDisturbance(Disturbance):
    """A constant wrench ``value`` while ``start < t < end`` (both strict), zero otherwise.

    Parameters
    ----------
    value : array_like, shape (6,)
        Wrench inside the window (N, N m).
    start : float
        Time the window opens (s).
    end : float, optional
        Time the window closes (s), > ``start``; default never (``inf``).
    """

    def __init__(self, value: ArrayLike, start: float, end: float = math.inf) -> None:
        self.value = _wrench_vector("value", value)
        self.start = _finite("start", start)
        self.end = float(end)
        if math.isnan(self.end) or self.end <= self.start:
            raise InputError(f"step end ({end!r} s) must be after its start ({start!r} s)")

    def __call__(self, t: float) -> np.ndarray:
        inside = scalar_ops.both(self.start < t, t < self.end)  # no branch: pus6.codegen evaluates it on a symbol
        return np.array([scalar_ops.select(inside, v, 0.0) for v in self.value])

    def at_times(self, times: np.ndarray) -> np.ndarray:
        times = np.asarray(times, dtype=float)
        inside = (self.start < times) & (times < self.end)
        return np.where(inside[:, None], self.value, 0.0)

    @property
    def step_times(self) -> tuple[float, ...]:
        return (self.start,) if math.isinf(self.end) else (self.start, self.end)

    @property
    def label(self) -> str:
        window = f"t > {self.start:g} s" if math.isinf(self.end) else f"{self.start:g} < t < {self.end:g} s"
        return f"step {_format_vector(self.value)} for {window}"


class CsvDisturbance(Disturbance):
    """Wrench samples, linearly interpolated in time; defined only within the samples' span.

    Parameters
    ----------
    time : array_like, shape (N,)
        Sample times (s), strictly increasing, ``N >= 2``.
    wrench : array_like, shape (N, 6)
        Force (N) and moment (N m) at each sample.
    name : str
        Name for messages and labels (the file name when read from a file).

    source : str, optional
        The file the samples come from; problems then raise :class:`ScenarioError` naming it.
    line_numbers : sequence of int, optional
        File line of each sample, to point messages at the offending line.

    Raises
    ------
    InputError or ScenarioError
        For a wrong shape, a non-finite value, fewer than two samples or times that do not
        increase strictly; the message names the row (or file line).
    """

    def __init__(
        self,
        time: ArrayLike,
        wrench: ArrayLike,
        name: str = "samples",
        *,
        source: str | None = None,
        line_numbers: Sequence[int] | None = None,
    ) -> None:
        self.name = name
        time = np.array(time, dtype=float)
        wrench = np.array(wrench, dtype=float)

        def problem(message: str) -> Pus6Error:
            return ScenarioError(f"{source}: {message}") if source else InputError(f"disturbance {name}: {message}")

        def where(row: int) -> str:
            return f"line {line_numbers[row]}" if line_numbers is not None else f"row {row}"

        if time.ndim != 1 or time.size < 2:
            raise problem(f"need at least 2 samples, got {time.size if time.ndim == 1 else time.shape}")
        if wrench.shape != (time.size, 6):
            raise problem(f"wrench must have shape ({time.size}, 6), got {wrench.shape}")
        finite = np.column_stack((np.isfinite(time), np.isfinite(wrench)))
        bad = np.flatnonzero(~finite.all(axis=1))
        if bad.size:
            row = int(bad[0])
            column = ["time", *WRENCH_COLUMNS][int(np.flatnonzero(~finite[row])[0])]
            value = time[row] if column == "time" else wrench[row, WRENCH_COLUMNS.index(column)]
            raise problem(f"column {column}: value {value} at {where(row)} is not finite")
        back = np.flatnonzero(np.diff(time) <= 0)
        if back.size:
            k = int(back[0])
            raise problem(
                f"time must increase strictly, but t = {time[k + 1]:g} s at {where(k + 1)} "
                f"follows t = {time[k]:g} s at {where(k)}"
            )
        self.time = time
        self.wrench = wrench

    @classmethod
    def from_file(cls, path: str | Path) -> CsvDisturbance:
        """Read a disturbance from a CSV file with columns ``time`` (s) and ``wrench[1]`` ...
        ``wrench[6]`` (N, N, N, N m, N m, N m) in any order; other columns are ignored (a
        results ``timeseries.csv`` qualifies).

        Raises
        ------
        ScenarioError
            Naming the file and the line or column for every problem.
        """
        columns, lines = read_csv(path, ["time", *WRENCH_COLUMNS], "disturbance file")
        wrench = np.column_stack([columns[c] for c in WRENCH_COLUMNS])
        return cls(columns["time"], wrench, name=Path(path).name, source=str(path), line_numbers=lines)

    def __call__(self, t: float) -> np.ndarray:
        start, end = self.time_span
        if not start <= t <= end:
            raise InputError(f"disturbance {self.name} is defined for t in [{start:g}, {end:g}] s, got t = {t:g} s")
        k = min(int(np.searchsorted(self.time, t, side="right")), self.time.size - 1)
        t0, t1 = self.time[k - 1], self.time[k]
        u = (t - t0) / (t1 - t0)
        return (1.0 - u) * self.wrench[k - 1] + u * self.wrench[k]

    def at_times(self, times: np.ndarray) -> np.ndarray:
        times = np.asarray(times, dtype=float)
        start, end = self.time_span
        outside = ~((start <= times) & (times <= end))
        if outside.any():
            self(float(times[np.argmax(outside)]))  # raises, naming the first time outside
        k = np.minimum(np.searchsorted(self.time, times, side="right"), self.time.size - 1)
        t0, t1 = self.time[k - 1], self.time[k]
        u = ((times - t0) / (t1 - t0))[:, None]
        return (1.0 - u) * self.wrench[k - 1] + u * self.wrench[k]

    @property
    def time_span(self) -> tuple[float, float]:
        return (float(self.time[0]), float(self.time[-1]))

    @property
    def label(self) -> str:
        start, end = self.time_span
        return f"samples {self.name} ({self.time.size} rows, t in [{start:g}, {end:g}] s)"


class SumDisturbance(Disturbance):
    """The sum of several disturbances.

    Parameters
    ----------
    parts : sequence of Disturbance
        The terms; their step times are merged and their time spans intersected.
    """

    def __init__(self, parts: Sequence[Disturbance]) -> None:
        self.parts = tuple(parts)
        for part in self.parts:
            if not isinstance(part, Disturbance):
                raise InputError(f"SumDisturbance parts must be Disturbance objects, got {type(part).__name__}")

    def __call__(self, t: float) -> np.ndarray:
        total = np.zeros(6)
        for part in self.parts:
            total += part(t)
        return total

    def at_times(self, times: np.ndarray) -> np.ndarray:
        total = np.zeros((len(times), 6))
        for part in self.parts:
            total += part.at_times(times)
        return total

    @property
    def step_times(self) -> tuple[float, ...]:
        return tuple(sorted({t for part in self.parts for t in part.step_times}))

    @property
    def time_span(self) -> tuple[float, float]:
        spans = [part.time_span for part in self.parts]
        return (max((s for s, _ in spans), default=-math.inf), min((e for _, e in spans), default=math.inf))

    @property
    def label(self) -> str:
        return " + ".join(f"({part.label})" for part in self.parts) or "none"
