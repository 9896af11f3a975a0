"""Platform trajectories ``x(t)`` with their first and second time derivatives.

A trajectory gives the pose ``x = [px, py, pz, alpha, beta, gamma]`` (m, rad), its rate
``x_dot`` (m/s, rad/s) and its acceleration ``x_ddot`` (m/s^2, rad/s^2) at any time ``t`` (s)
of its time span. Every trajectory is a :class:`Trajectory`:

* :class:`AffineSinusoidTrajectory`: per axis ``offset + rate t + sum_k amplitude_k
  sin(omega_k t + phase_k)``, with exact derivatives. It expresses the four trajectories of
  Section 5.1 (:func:`paper_section51`) and the desired trajectory of Section 5.2
  (:func:`paper_section52`).
* :class:`CsvTrajectory`: samples read from a CSV file (:meth:`CsvTrajectory.from_file`) or
  given as arrays, interpolated by cubic splines.

Examples
--------
>>> from pus6.inputs.trajectories import paper_section52
>>> x, x_dot, x_ddot = paper_section52().evaluate(0.5)          # each of shape (6,)
>>> x, x_dot, x_ddot = paper_section52().evaluate([0.0, 0.01])  # each of shape (2, 6)
"""

from __future__ import annotations

import abc
import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError, ScenarioError
from ..tables import indexed_names, read_csv, write_csv
from ..validation import check_vector

__all__ = [
    "TrajectorySample",
    "Trajectory",
    "Sinusoid",
    "AffineSinusoidTrajectory",
    "CsvTrajectory",
    "paper_section51",
    "paper_section52",
    "MIN_SAMPLES",
]

#: Fewest samples a :class:`CsvTrajectory` accepts: a not-a-knot cubic spline through fewer
#: points degenerates to a parabola or a line, whose second derivative means little.
MIN_SAMPLES = 4

#: Home pose of the paper's mechanism (m, rad), the start of every paper trajectory.
_PAPER_HOME = (0.0, 0.42, 0.0, 0.0, 0.0, 0.0)

#: Constant pose rates of the Section 5.1 trajectories (1)-(4) (m/s, rad/s), SPEC.md §6.
_SECTION51_RATES = {
    1: (0.0, 0.0, 0.0, 0.0, -0.1, -0.1),
    2: (0.0, 0.0, 0.0, 0.0, 0.1, 0.1),
    3: (-0.008, 0.0, 0.008, 0.0, 0.0, 0.0),
    4: (0.008, 0.0, 0.008, 0.0, 0.0, 0.0),
}


class TrajectorySample(NamedTuple):
    """Pose, rate and acceleration at one time (shape (6,) each) or at N times (shape (N, 6)).

    Attributes
    ----------
    x : numpy.ndarray
        Pose ``[px, py, pz, alpha, beta, gamma]`` (m, rad).
    x_dot : numpy.ndarray
        Pose rate (m/s, rad/s).
    x_ddot : numpy.ndarray
        Pose acceleration (m/s^2, rad/s^2).
    """

    x: np.ndarray
    x_dot: np.ndarray
    x_ddot: np.ndarray


class Trajectory(abc.ABC):
    """Base class of trajectories: validates the time argument and dispatches on its shape.

    Subclasses implement :meth:`_evaluate_array` and may override :meth:`_evaluate_scalar`
    with a faster path for one time, and :attr:`time_span` if they are not defined for all
    times.

    Attributes
    ----------
    name : str
        Short human-readable name, e.g. ``"(1)"`` or a file name; used in messages and plots.
    """

    name: str

    @property
    def time_span(self) -> tuple[float, float]:
        """First and last time (s) at which the trajectory is defined; ``(-inf, inf)`` here."""
        return (-math.inf, math.inf)

    @property
    def label(self) -> str:
        """Description for plot titles and reports; the name unless a subclass knows more."""
        return self.name

    def evaluate(self, t: float | ArrayLike) -> TrajectorySample:
        """Pose, rate and acceleration at time(s) ``t``.

        Parameters
        ----------
        t : float or array_like, shape (N,)
            Time(s) (s), finite and within :attr:`time_span`.

        Returns
        -------
        TrajectorySample
            ``(x, x_dot, x_ddot)``, each of shape (6,) for a scalar ``t`` and (N, 6) for an
            array (m, rad; m/s, rad/s; m/s^2, rad/s^2).

        Raises
        ------
        InputError
            If ``t`` is not a finite scalar or 1-D array, or lies outside :attr:`time_span`.
        """
        if isinstance(t, (float, int)) and not isinstance(t, bool):
            t = float(t)
            start, end = self.time_span
            if not (math.isfinite(t) and start <= t <= end):
                self._check_times(np.array([t]))  # words the problem, or accepts rounding slack
            return self._evaluate_scalar(t)
        try:
            times = np.asarray(t, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"trajectory {self.name!r}: time must be a number or a 1-D array, got {t!r}") from None
        if times.ndim > 1:
            raise InputError(f"trajectory {self.name!r}: time must be a scalar or 1-D, got shape {times.shape}")
        self._check_times(np.atleast_1d(times))
        if times.ndim == 0:
            return self._evaluate_scalar(float(times))
        return self._evaluate_array(times)

    def to_csv(self, path: str | Path, times: ArrayLike, derivatives: bool = True) -> Path:
        """Sample the trajectory and write it as a CSV file that :meth:`CsvTrajectory.from_file` reads.

        Parameters
        ----------
        path : str or pathlib.Path
            File to write.
        times : array_like, shape (N,)
            Sample times (s), strictly increasing.
        derivatives : bool
            Also write the columns ``x_dot[j]`` and ``x_ddot[j]``; without them a reader
            differentiates a spline of ``x``.

        Returns
        -------
        pathlib.Path
            The path written.
        """
        times = np.asarray(times, dtype=float)
        if times.ndim != 1:
            raise InputError(f"times must be 1-D, got shape {times.shape}")
        sample = self.evaluate(times)
        columns = {"time": times, "x": sample.x}
        if derivatives:
            columns.update(x_dot=sample.x_dot, x_ddot=sample.x_ddot)
        return write_csv(path, columns)

    def _check_times(self, times: np.ndarray) -> None:
        """Raise InputError unless every time is finite and within the time span."""
        if not np.isfinite(times).all():
            raise InputError(f"trajectory {self.name!r}: time contains NaN or inf")
        start, end = self.time_span
        # Tolerate rounding of a time grid that should end exactly at the span's end.
        slack = 1e-9 * max(1.0, end - start) if math.isfinite(end - start) else 0.0
        outside = (times < start - slack) | (times > end + slack)
        if outside.any():
            raise InputError(
                f"trajectory {self.name!r} is defined for t in [{start:g}, {end:g}] s, got t = {times[outside][0]:g} s"
            )

    @abc.abstractmethod
    def _evaluate_array(self, times: np.ndarray) -> TrajectorySample:
        """Evaluate at validated times of shape (N,); return arrays of shape (N, 6)."""

    def _evaluate_scalar(self, t: float) -> TrajectorySample:
        """Evaluate at one validated time; return arrays of shape (6,)."""
        x, x_dot, x_ddot = self._evaluate_array(np.array([t]))
        return TrajectorySample(x[0], x_dot[0], x_ddot[0])


def _pose_vector(name: str, value: ArrayLike) -> np.ndarray:
    """A finite float vector of shape (6,), or InputError naming the argument."""
    return check_vector(name, value)


@dataclasses.dataclass(frozen=True)
class Sinusoid:
    """One sinusoidal term ``amplitude * sin(omega t + phase)`` of a trajectory.

    Parameters
    ----------
    amplitude : array_like, shape (6,)
        Amplitude per pose axis (m for positions, rad for angles); zero on the axes the term
        does not move.
    omega : float
        Angular frequency (rad/s).
    phase : float
        Phase at ``t = 0`` (rad).
    """

    amplitude: np.ndarray
    omega: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", _pose_vector("Sinusoid amplitude", self.amplitude))
        for field in ("omega", "phase"):
            value = float(getattr(self, field))
            if not math.isfinite(value):
                raise InputError(f"Sinusoid {field} must be finite, got {value}")
            object.__setattr__(self, field, value)


class AffineSinusoidTrajectory(Trajectory):
    """``x(t) = offset + rate t + sum_k amplitude_k sin(omega_k t + phase_k)``, exact derivatives.

    Parameters
    ----------
    offset : array_like, shape (6,)
        Pose at ``t = 0`` without the sinusoids (m, rad).
    rate : array_like, shape (6,), optional
        Constant rate (m/s, rad/s); default zero.
    sinusoids : sequence of Sinusoid
        Sinusoidal terms added to the affine part; default none.
    name : str
        Short name for messages and plots.

    Examples
    --------
    The desired trajectory of Section 5.2:

    >>> traj = AffineSinusoidTrajectory(
    ...     offset=[0, 0.42, 0, 0, 0, 0], rate=[0, 0.05, 0, 0, 0, 0],
    ...     sinusoids=[Sinusoid(amplitude=[0, 0, 0, 0, 0.15, 0], omega=1.0)])
    >>> traj.formula
    'x = [0, 0.42 + 0.05t, 0, 0, 0.15 sin(t), 0]'
    """

    def __init__(
        self,
        offset: ArrayLike,
        rate: ArrayLike | None = None,
        sinusoids: Sequence[Sinusoid] = (),
        name: str = "",
    ) -> None:
        self.name = name
        self.offset = _pose_vector("offset", offset)
        self.rate = np.zeros(6) if rate is None else _pose_vector("rate", rate)
        self.sinusoids = tuple(sinusoids)
        self._prepare(
            np.array([s.omega for s in self.sinusoids]),
            np.array([s.phase for s in self.sinusoids]),
            np.array([s.amplitude for s in self.sinusoids]).reshape(-1, 6),
        )

    def _prepare(self, omegas: np.ndarray, phases: np.ndarray, amplitudes: np.ndarray) -> None:
        """Store the sinusoids' frequencies (K,), phases (K,) and amplitudes (K, 6) as the
        arrays :meth:`_combine` uses (also called by :mod:`pus6.codegen` with symbols)."""
        # Term k contributes sin(angle_k) A_k to x, cos(angle_k) omega_k A_k to x_dot and
        # -sin(angle_k) omega_k^2 A_k to x_ddot; the three amplitude matrices are (K, 6).
        self._omegas = omegas
        self._phases = phases
        self._gains = (amplitudes, self._omegas[:, None] * amplitudes, -(self._omegas**2)[:, None] * amplitudes)

    def __repr__(self) -> str:
        return f"AffineSinusoidTrajectory(name={self.name!r}, {self.formula})"

    @property
    def formula(self) -> str:
        """The trajectory written out, e.g. ``"x = [0, 0.42, 0, 0, -0.1t, -0.1t]"`` (SI units)."""
        axes = []
        for j in range(6):
            terms = [f"{self.offset[j]:g}"] if self.offset[j] else []
            if self.rate[j]:
                terms.append(f"{_coefficient(self.rate[j])}t")
            for s in self.sinusoids:
                if s.amplitude[j]:
                    phase = f" + {s.phase:g}" if s.phase else ""
                    terms.append(f"{s.amplitude[j]:g} sin({_coefficient(s.omega)}t{phase})")
            axes.append(" + ".join(terms).replace("+ -", "- ") or "0")
        return f"x = [{', '.join(axes)}]"

    @property
    def label(self) -> str:
        """Name and formula, e.g. ``"(1) x = [0, 0.42, 0, 0, -0.1t, -0.1t]"``."""
        return f"{self.name} {self.formula}".strip()

    def _evaluate_array(self, times: np.ndarray) -> TrajectorySample:
        return self._combine(np.outer(times, self._omegas) + self._phases, np.outer(times, self.rate))

    def _evaluate_scalar(self, t: float) -> TrajectorySample:
        return self._combine(self._omegas * t + self._phases, self.rate * t)

    def _combine(self, angle: np.ndarray, drift: np.ndarray) -> TrajectorySample:
        """Sum the affine part and the sinusoids, given the sinusoids' angles (..., K) (rad) and
        ``rate t`` (..., 6) (m, rad), for one time (no leading axis) or N times (leading axis N)."""
        sin = np.sin(angle)
        to_x, to_x_dot, to_x_ddot = self._gains
        return TrajectorySample(
            self.offset + drift + sin @ to_x,
            self.rate + np.cos(angle) @ to_x_dot,
            sin @ to_x_ddot,
        )


def _coefficient(value: float) -> str:
    """``value`` as the coefficient of ``t`` in a formula: ``""`` for 1, ``"-"`` for -1."""
    return {1.0: "", -1.0: "-"}.get(float(value), f"{value:g}")


def paper_section51(n: int) -> AffineSinusoidTrajectory:
    """Trajectory ``(n)`` of the paper's Section 5.1 (SPEC.md §6), defined on ``t`` in [0, 10] s.

    Parameters
    ----------
    n : {1, 2, 3, 4}
        (1) ``x = [0, 0.42, 0, 0, -0.1t, -0.1t]``, (2) ``x = [0, 0.42, 0, 0, 0.1t, 0.1t]``,
        (3) ``x = [-0.008t, 0.42, 0.008t, 0, 0, 0]``, (4) ``x = [0.008t, 0.42, 0.008t, 0, 0, 0]``
        (m, rad, t in s). (1)/(2) and (3)/(4) are mirror images in the plane ``x = 0``.

    Returns
    -------
    AffineSinusoidTrajectory
        Named ``"(n)"``. Beyond about 10.6 s, (1) and (2) approach a singular configuration.
    """
    if n not in _SECTION51_RATES:
        raise InputError(f"Section 5.1 has trajectories 1, 2, 3 and 4, got {n!r}")
    return AffineSinusoidTrajectory(_PAPER_HOME, _SECTION51_RATES[n], name=f"({n})")


def paper_section52() -> AffineSinusoidTrajectory:
    """Desired trajectory of the paper's Section 5.2: ``x_d = [0, 0.42 + 0.05t, 0, 0, 0.15 sin t, 0]``.

    Returns
    -------
    AffineSinusoidTrajectory
        Positions in m, angles in rad, ``t`` in s; the paper runs it for 50 s.
    """
    return AffineSinusoidTrajectory(
        _PAPER_HOME,
        rate=(0.0, 0.05, 0.0, 0.0, 0.0, 0.0),
        sinusoids=[Sinusoid(amplitude=(0.0, 0.0, 0.0, 0.0, 0.15, 0.0), omega=1.0)],
        name="Section 5.2 desired",
    )


class CsvTrajectory(Trajectory):
    """A trajectory through samples, interpolated by not-a-knot cubic splines.

    Given samples are reproduced at their times (to rounding). A derivative that is not given is
    the derivative of the spline of the next lower one: ``x_dot`` from the spline of ``x``;
    ``x_ddot`` from the spline of ``x_dot`` if ``x_dot`` is given, else the second derivative
    of the spline of ``x``.

    Parameters
    ----------
    time : array_like, shape (N,)
        Sample times (s), strictly increasing, ``N >= MIN_SAMPLES``.
    x : array_like, shape (N, 6)
        Poses (m, rad).
    x_dot : array_like, shape (N, 6), optional
        Pose rates (m/s, rad/s).
    x_ddot : array_like, shape (N, 6), optional
        Pose accelerations (m/s^2, rad/s^2); only together with ``x_dot``.
    name : str
        Short name for messages and plots.
    source : str, optional
        The file the samples come from. When given, problems raise :class:`ScenarioError`
        naming it; otherwise :class:`InputError`.
    line_numbers : array_like of int, shape (N,), optional
        Line of each sample in ``source``, to point messages at the offending line.

    Raises
    ------
    InputError or ScenarioError
        For a wrong shape, a NaN or infinite value, times that do not increase strictly, too
        few samples, or ``x_ddot`` without ``x_dot``. The message names the column and row.
    """

    def __init__(
        self,
        time: ArrayLike,
        x: ArrayLike,
        x_dot: ArrayLike | None = None,
        x_ddot: ArrayLike | None = None,
        *,
        name: str = "samples",
        source: str | None = None,
        line_numbers: Sequence[int] | None = None,
    ) -> None:
        from scipy.interpolate import CubicSpline  # only sampled trajectories need scipy

        self.name = name
        time = np.asarray(time, dtype=float)
        groups = {"x": x, "x_dot": x_dot, "x_ddot": x_ddot}
        arrays = {key: np.asarray(value, dtype=float) for key, value in groups.items() if value is not None}
        _check_samples(time, arrays, _ProblemReporter(source, line_numbers))
        self.sample_times = time
        position = CubicSpline(time, arrays["x"], axis=0)
        rate = CubicSpline(time, arrays["x_dot"], axis=0) if "x_dot" in arrays else position.derivative(1)
        if "x_ddot" in arrays:
            acceleration = CubicSpline(time, arrays["x_ddot"], axis=0)
        else:
            acceleration = rate.derivative(1) if "x_dot" in arrays else position.derivative(2)
        self._splines = (position, rate, acceleration)

    @classmethod
    def from_file(cls, path: str | Path) -> CsvTrajectory:
        """Read a trajectory from a CSV file.

        The first non-blank line is a header naming the columns ``time`` (s) and ``x[1]`` ...
        ``x[6]`` (m, rad), optionally ``x_dot[1]`` ... ``x_dot[6]`` (m/s, rad/s) and, with
        them, ``x_ddot[1]`` ... ``x_ddot[6]`` (m/s^2, rad/s^2), in any order. Other columns
        (for example ``d[j]`` and ``tau[j]`` of a pus6 result file) are ignored. Blank lines
        are skipped.

        Parameters
        ----------
        path : str or pathlib.Path
            The CSV file.

        Returns
        -------
        CsvTrajectory
            Named after the file.

        Raises
        ------
        ScenarioError
            If the file cannot be read, a column is missing or duplicated, a value is not a
            number, NaN or infinite, the time does not increase strictly, or there are fewer
            than :data:`MIN_SAMPLES` rows. The message names the file, the column and the line.
        """
        path = Path(path)
        columns, line_numbers = read_csv(
            path,
            ["time", *indexed_names("x")],
            "trajectory file",
            optional=[indexed_names("x_dot"), indexed_names("x_ddot")],
        )

        def block(prefix: str) -> np.ndarray | None:
            names = indexed_names(prefix)
            return np.column_stack([columns[n] for n in names]) if names[0] in columns else None

        return cls(
            columns["time"],
            block("x"),
            block("x_dot"),
            block("x_ddot"),
            name=path.name,
            source=str(path),
            line_numbers=line_numbers,
        )

    def __repr__(self) -> str:
        start, end = self.time_span
        return f"CsvTrajectory(name={self.name!r}, {self.sample_times.size} samples, t in [{start:g}, {end:g}] s)"

    @property
    def time_span(self) -> tuple[float, float]:
        """First and last sample time (s)."""
        return (float(self.sample_times[0]), float(self.sample_times[-1]))

    def _evaluate_array(self, times: np.ndarray) -> TrajectorySample:
        return TrajectorySample(*(spline(times) for spline in self._splines))


class _ProblemReporter:
    """Builds the errors of a :class:`CsvTrajectory`: prefixed by the file and located by line."""

    def __init__(self, source: str | None, line_numbers: Sequence[int] | None) -> None:
        self.source = source
        self.line_numbers = None if line_numbers is None else list(line_numbers)

    def where(self, row: int) -> str:
        """Location of data row ``row`` (0-based): its file line if known, else the row index."""
        return f"line {self.line_numbers[row]}" if self.line_numbers is not None else f"row {row}"

    def __call__(self, message: str) -> InputError | ScenarioError:
        if self.source is None:
            return InputError(f"trajectory samples: {message}")
        return ScenarioError(f"{self.source}: {message}")


def _check_samples(time: np.ndarray, arrays: dict[str, np.ndarray], problem: _ProblemReporter) -> None:
    """Raise the problem's error for a wrong shape, too few rows, a non-finite value or time going back."""
    if time.ndim != 1:
        raise problem(f"time must be 1-D, got shape {time.shape}")
    if time.size < MIN_SAMPLES:
        raise problem(f"too few rows: {time.size} sample(s), need at least {MIN_SAMPLES}")
    if "x_ddot" in arrays and "x_dot" not in arrays:
        raise problem("x_ddot is given without x_dot; give both or neither")
    for key, values in arrays.items():
        if values.shape != (time.size, 6):
            raise problem(f"{key} must have shape ({time.size}, 6), got shape {values.shape}")
    named_columns = [("time", time)] + [
        (column, values[:, j]) for key, values in arrays.items() for j, column in enumerate(indexed_names(key))
    ]
    for column, values in named_columns:
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise problem(f"column {column}: value {values[bad[0]]} at {problem.where(bad[0])} is not finite")
    step_back = np.flatnonzero(np.diff(time) <= 0)
    if step_back.size:
        k = step_back[0]
        raise problem(
            f"column time must increase strictly, but t = {time[k + 1]:g} s at {problem.where(k + 1)} "
            f"follows t = {time[k]:g} s at {problem.where(k)}"
        )
