"""Pelvic gait trajectories for a child on the platform: a parametric model and measured cycles.

A :class:`GaitTrajectory` moves the pose ``x = [px, py, pz, alpha, beta, gamma]`` (m, rad)
through a periodic gait cycle of period ``stride_time`` (s) around a mean pose. The clinical
axes map to the pose as in docs/conventions.md: ``px`` lateral (+ left), ``py`` vertical,
``pz`` anteroposterior (+ forward), ``alpha`` pelvic tilt (+ anterior), ``beta`` pelvic
rotation (+ front turned to the left), ``gamma`` pelvic obliquity (+ left side up).

The motion about the mean is either a sum of harmonics of the stride frequency
(:class:`GaitHarmonic`; tilt and vertical motion at twice the stride frequency, obliquity,
rotation and lateral motion at it; :func:`gait_preset` builds the presets of docs/gait.md) or
one measured cycle read from a CSV file (:meth:`GaitTrajectory.from_cycle_file`), interpolated
by a periodic cubic spline. Children's normative cycles (``shape = "measured"``) are
:mod:`pus6.inputs.gait_measured`'s subclass. Either way it is multiplied by a C2 ramp
``r(u) = 10u^3 - 15u^4 + 6u^5`` (``u = t / (ramp_strides stride_time)``, 1 afterwards), so the
platform starts from rest at the mean pose; the derivatives, the ramp's included, are exact::

    x = m + r d,   x_dot = r' d + r d',   x_ddot = r'' d + 2 r' d' + r d''

with ``d(t)`` the periodic deviation from the mean.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._config import ConfigTable
from ..errors import InputError, ScenarioError
from ..tables import read_csv
from ..validation import check_vector
from .gait_ramp import CUBE, ramp_values
from .trajectories import Trajectory, TrajectorySample

__all__ = [
    "AGE_RANGE",
    "ANGLE_AXES",
    "AXES",
    "CLOSURE_TOLERANCE",
    "CP_OBLIQUITY_FACTOR",
    "CP_TILT_MEAN",
    "DEFAULT_RAMP_STRIDES",
    "HOME_CENTRE",
    "POPULATIONS",
    "PRIMARY_ORDER",
    "SPEEDS",
    "STRIDE_POSITIONS",
    "AxisMotion",
    "GaitHarmonic",
    "GaitTrajectory",
    "free_stride_time",
    "gait_preset",
    "preset_axes",
    "read_gait_clock",
    "read_gait_table",
    "stride_ratio",
    "stride_time_for",
]

#: Clinical axis names in the order of the pose vector.
AXES = ("lateral", "vertical", "anteroposterior", "tilt", "rotation", "obliquity")
#: The axes that are angles (degrees in files, rad in the API); the others are translations
#: (mm in files, m in the API).
ANGLE_AXES = ("tilt", "rotation", "obliquity")
#: Harmonic order (multiple of the stride frequency) of each axis's main component.
PRIMARY_ORDER = {"lateral": 1, "vertical": 2, "tilt": 2, "rotation": 1, "obliquity": 1}
#: Speed classes of the presets and their position between free (0) and very fast (1)
#: walking of Schwartz et al. (2008): "fast" halfway, "slow" the mirror image of "fast".
SPEEDS = {"slow": -0.5, "free": 0.0, "fast": 0.5}
#: Positions of all speed names for the stride time (:func:`stride_ratio`): those of :data:`SPEEDS`, and
#: very slow the mirror image of very fast (an extrapolation), for the measured cycles' five speed classes.
STRIDE_POSITIONS = {"very-slow": -1.0, **SPEEDS, "very-fast": 1.0}
#: Populations of the presets: typically developing, bilateral cerebral palsy.
POPULATIONS = ("td", "cp")
#: Ages (years) the stride-time table covers (PhysioNet Gait Maturation Database, 3-14 y).
AGE_RANGE = (3.0, 14.0)
#: Mean position of P (m) unless given: the home pose of the paper's mechanism.
HOME_CENTRE = (0.0, 0.42, 0.0)
#: Strides over which the amplitude ramps up from zero.
DEFAULT_RAMP_STRIDES = 2.0
#: Largest mismatch (degrees for angles, mm for translations) between the last and the first
#: row of a measured cycle: the last row closes the cycle.
CLOSURE_TOLERANCE = 1.0

#: Stride time (s) at free speed by age (years): group means of the PhysioNet Gait Maturation
#: Database (3-4 y: 0.900 s, 6-7 y: 0.955 s, 11-14 y: 1.072 s) at the groups' mid-ages.
_STRIDE_BY_AGE = ((3.5, 0.900), (6.5, 0.955), (12.5, 1.072))
#: Free-speed stride time without an age (s), Schwartz et al. (2008).
_FREE_STRIDE = 1.0
#: Very fast over free stride time (0.8 s / 1.0 s, Schwartz et al. 2008).
_VERY_FAST_STRIDE_RATIO = 0.8
#: Pelvic angles (degrees) of typically developing children, Schwartz et al. (2008):
#: (tilt mean, tilt amplitude, rotation amplitude, obliquity amplitude); amplitude = ROM / 2.
_FREE_ANGLES = (11.5, 0.95, 4.45, 4.1)
_VERY_FAST_ANGLES = (16.35, 1.75, 8.0, 6.4)
#: Bilateral CP: mean anterior tilt 20 deg (Church et al. 2025); obliquity amplitude scaled by
#: this factor (the larger range that goes with a larger tilt has no single published number).
CP_TILT_MEAN = 20.0
CP_OBLIQUITY_FACTOR = 1.5
#: Translation amplitudes (mm) and the phases (degrees) of the presets, docs/gait.md.
_LATERAL_AMPLITUDE = 20.0
_VERTICAL_AMPLITUDE = 12.0
_PHASES = {"lateral": -18.0, "vertical": -90.0, "tilt": 126.0, "rotation": -90.0, "obliquity": 29.0}


@dataclasses.dataclass(frozen=True)
class GaitHarmonic:
    """One term ``amplitude sin(order 2 pi t / stride_time + phase)`` on one clinical axis.

    Parameters
    ----------
    axis : str
        One of :data:`AXES`.
    order : int
        Multiple of the stride frequency, >= 1.
    amplitude : float
        m for translations, rad for angles.
    phase : float
        Phase at ``t = 0`` (rad).
    """

    axis: str
    order: int
    amplitude: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        if self.axis not in AXES:
            raise InputError(f"gait harmonic axis must be one of {', '.join(AXES)}, got {self.axis!r}")
        if isinstance(self.order, bool) or not isinstance(self.order, (int, np.integer)) or self.order < 1:
            raise InputError(f"gait harmonic order must be an integer >= 1, got {self.order!r}")
        for field in ("amplitude", "phase"):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not math.isfinite(value):
                raise InputError(f"gait harmonic {field} must be a finite number, got {value!r}")
            object.__setattr__(self, field, float(value))
        object.__setattr__(self, "order", int(self.order))


@dataclasses.dataclass(frozen=True)
class AxisMotion:
    """Mean, amplitude and phase of an axis's main harmonic (SI: m or rad; phase rad)."""

    mean: float
    amplitude: float
    phase: float


class GaitTrajectory(Trajectory):
    """A periodic gait cycle about a mean pose, ramped up from rest; defined for ``t >= 0``.

    Parameters
    ----------
    stride_time : float
        Period of the cycle (s), > 0.
    mean : array_like, shape (6,)
        Mean pose (m, rad); the pose at ``t = 0`` when ``ramp_strides > 0``.
    harmonics : sequence of GaitHarmonic
        Terms of the deviation from the mean.
    ramp_strides : float
        Strides over which the amplitude rises from 0 to 1 with a C2 quintic ramp; 0 starts at
        full amplitude (then not from rest).
    name : str
        Short name for messages and plots.

    Raises
    ------
    InputError
        For a stride time that is not > 0, a bad mean or a negative ramp.
    """

    def __init__(
        self,
        stride_time: float,
        mean: ArrayLike,
        harmonics: Sequence[GaitHarmonic] = (),
        *,
        ramp_strides: float = DEFAULT_RAMP_STRIDES,
        name: str = "gait",
    ) -> None:
        self.harmonics = tuple(harmonics)
        orders = np.array([h.order for h in self.harmonics], dtype=float)
        phases = np.array([h.phase for h in self.harmonics])
        gains = np.zeros((len(self.harmonics), 6))
        for k, h in enumerate(self.harmonics):
            gains[k, AXES.index(h.axis)] = h.amplitude
        self._setup(stride_time, mean, ramp_strides, name)
        omegas = 2 * math.pi * orders / self.stride_time

        def deviation(times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            angle = np.outer(times, omegas) + phases
            sin, cos = np.sin(angle), np.cos(angle)
            return sin @ gains, cos @ (omegas[:, None] * gains), -sin @ ((omegas**2)[:, None] * gains)

        self._deviation = deviation

    def _setup(self, stride_time: float, mean: ArrayLike, ramp_strides: float, name: str) -> None:
        self.name = name
        self.stride_time = _positive("stride_time", stride_time, "s")
        self.mean = np.asarray(_finite_vector("mean", mean), dtype=float)
        numeric = isinstance(ramp_strides, (int, float, np.floating)) and not isinstance(ramp_strides, bool)
        ramp = float(ramp_strides) if numeric else math.nan
        if not (math.isfinite(ramp) and ramp >= 0):
            raise InputError(f"gait ramp_strides must be a finite number >= 0, got {ramp_strides!r}")
        self.ramp_strides = ramp
        self._deviation: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]

    @classmethod
    def from_cycle_file(
        cls,
        path: str | Path,
        *,
        stride_time: float | None = None,
        centre: ArrayLike = HOME_CENTRE,
        ramp_strides: float = DEFAULT_RAMP_STRIDES,
    ) -> GaitTrajectory:
        """One measured gait cycle from a CSV file, repeated periodically.

        The header names a time column, either ``cycle`` (fraction of the cycle, first row 0,
        last row 1) or ``time`` (s; the stride time is the last minus the first), and any of the
        columns ``tilt``, ``rotation``, ``obliquity`` (degrees) and ``lateral``, ``vertical``,
        ``anteroposterior`` (mm, added to ``centre``). Missing axes stay at their mean. The last
        row closes the cycle: its values must match the first row's within
        :data:`CLOSURE_TOLERANCE`; it is then replaced by the first row, and a periodic cubic
        spline passes through the rows. The mean pose is the spline's mean over the cycle.

        Parameters
        ----------
        path : str or pathlib.Path
            The CSV file.
        stride_time : float, optional
            Period (s) for a ``cycle`` column (default 1.0 s); not allowed with ``time``.
        centre : array_like, shape (3,)
            Position of P the translations are measured from (m).
        ramp_strides : float
            As for :class:`GaitTrajectory`.

        Raises
        ------
        ScenarioError
            Naming the file (and the line or column) for a missing or doubled time column, no
            axis column, fewer than 4 rows, non-increasing times, a cycle column not from 0 to 1,
            a stride time given with a ``time`` column, or a cycle that does not close.
        """
        from scipy.interpolate import CubicSpline  # only measured cycles need scipy

        path = Path(path)
        columns, lines = read_csv(path, [], "gait cycle file", optional=[["time"], ["cycle"], *[[a] for a in AXES]])
        clock = [c for c in ("time", "cycle") if c in columns]
        if len(clock) != 1:
            problem = "both" if clock else "neither"
            raise ScenarioError(
                f"{path}: the header must name one time column, 'time' (s) or 'cycle' (0..1); found {problem}"
            )
        axes = [a for a in AXES if a in columns]
        if not axes:
            raise ScenarioError(f"{path}: no axis column; expected some of {', '.join(AXES)}")
        t = columns[clock[0]]
        if t.size < 4:
            raise ScenarioError(f"{path}: too few rows: {t.size}, need at least 4 for a periodic cubic spline")
        back = np.flatnonzero(np.diff(t) <= 0)
        if back.size:
            k = back[0] + 1
            raise ScenarioError(
                f"{path}, line {lines[k]}: column {clock[0]} must increase strictly, got {t[k]:g} after {t[k - 1]:g}"
            )
        if clock[0] == "cycle":
            if t[0] != 0.0 or t[-1] != 1.0:
                raise ScenarioError(f"{path}: column cycle must run from 0 to 1, got {t[0]:g} to {t[-1]:g}")
            period = _FREE_STRIDE if stride_time is None else _positive("stride_time", stride_time, "s")
            t = t * period
        else:
            if stride_time is not None:
                raise ScenarioError(f"{path}: the time column fixes the stride time; do not give stride_time as well")
            t = t - t[0]
            period = float(t[-1])
        values = np.zeros((t.size, 6))
        for axis in axes:
            mismatch = abs(columns[axis][-1] - columns[axis][0])
            if mismatch > CLOSURE_TOLERANCE:
                unit = "deg" if axis in ANGLE_AXES else "mm"
                raise ScenarioError(
                    f"{path}, line {lines[-1]}, column {axis}: the last row must close the cycle (equal the first "
                    f"row within {CLOSURE_TOLERANCE:g} {unit}), but differs by {mismatch:g} {unit}"
                )
            scale = math.pi / 180 if axis in ANGLE_AXES else 1e-3
            values[:, AXES.index(axis)] = columns[axis] * scale
        values[-1] = values[0]
        spline = CubicSpline(t, values, bc_type="periodic", axis=0)
        cycle_mean = spline.integrate(0.0, period) / period
        offset = np.concatenate([_finite_vector("centre", centre, 3), np.zeros(3)])
        traj = cls.__new__(cls)
        traj.harmonics = ()
        traj._setup(period, offset + cycle_mean, ramp_strides, path.name)
        derivatives = (spline, spline.derivative(1), spline.derivative(2))

        def deviation(times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            x, v, a = (s(times) for s in derivatives)
            return x - cycle_mean, v, a

        traj._deviation = deviation
        return traj

    def __repr__(self) -> str:
        return (
            f"GaitTrajectory(name={self.name!r}, stride_time={self.stride_time:g} s, "
            f"ramp_strides={self.ramp_strides:g})"
        )

    @property
    def time_span(self) -> tuple[float, float]:
        """``(0, inf)``: the ramp starts at ``t = 0``."""
        return (0.0, math.inf)

    def ramp(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The ramp ``r`` (-), ``r'`` (1/s) and ``r''`` (1/s^2) at ``times`` (s)."""
        times = np.asarray(times, dtype=float)
        r, r1, r2 = ramp_values(np.ascontiguousarray(times.ravel()), self.ramp_duration, CUBE)
        return r.reshape(times.shape), r1.reshape(times.shape), r2.reshape(times.shape)

    @property
    def ramp_duration(self) -> float:
        """How long the ramp-in lasts (s): ``ramp_strides`` strides (:mod:`pus6.inputs.gait_ramp`)."""
        return self.ramp_strides * self.stride_time

    def _evaluate_array(self, times: np.ndarray) -> TrajectorySample:
        d, d1, d2 = self._deviation(times)
        r, r1, r2 = (v[:, None] for v in self.ramp(times))
        return TrajectorySample(self.mean + r * d, r1 * d + r * d1, r2 * d + 2 * r1 * d1 + r * d2)


def _positive(name: str, value: Any, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise InputError(f"gait {name} must be a number, got {value!r}")
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"gait {name} must be a finite number > 0 {unit}, got {value:g}")
    return value


def _finite_vector(name: str, value: ArrayLike, length: int = 6) -> np.ndarray:
    return check_vector(f"gait {name}", value, length)


def stride_time_for(age: float | None = None, speed: str = "free") -> float:
    """Stride time (s) of a typically developing child.

    Parameters
    ----------
    age : float, optional
        Years, within :data:`AGE_RANGE`: the free-speed stride time interpolated linearly between
        the PhysioNet Gait Maturation Database group means (held flat beyond the outer groups'
        mid-ages). Without an age, 1.0 s (free speed, Schwartz et al. 2008).
    speed : {"slow", "free", "fast"}
        Scales the free stride time: fast 0.9, slow 1.1 (halfway to and mirrored from the
        very fast / free ratio 0.8 of Schwartz et al. 2008).

    Raises
    ------
    InputError
        For an unknown speed or an age outside :data:`AGE_RANGE`.
    """
    position = _speed_position(speed)
    return free_stride_time(age) * stride_ratio(position)


def free_stride_time(age: float | None = None) -> float:
    """Free-speed stride time (s) at ``age`` years (as :func:`stride_time_for`; 1.0 s without an age).

    Raises
    ------
    InputError
        For an age outside :data:`AGE_RANGE`.
    """
    if age is None:
        return _FREE_STRIDE
    if isinstance(age, bool) or not isinstance(age, (int, float)) or not AGE_RANGE[0] <= age <= AGE_RANGE[1]:
        raise InputError(f"gait age must be a number of years in [{AGE_RANGE[0]:g}, {AGE_RANGE[1]:g}], got {age!r}")
    ages, strides = zip(*_STRIDE_BY_AGE)
    return float(np.interp(age, ages, strides))


def stride_ratio(position: float) -> float:
    """Stride time over the free-speed stride time at a speed ``position`` (:data:`STRIDE_POSITIONS`):
    linear from 1 at free (0) to the very fast / free ratio 0.8 of Schwartz et al. (2008) at 1."""
    return 1 + position * (_VERY_FAST_STRIDE_RATIO - 1)


def _speed_position(speed: str) -> float:
    if speed not in SPEEDS:
        raise InputError(f"gait speed must be one of {', '.join(SPEEDS)}, got {speed!r}")
    return SPEEDS[speed]


def preset_axes(speed: str = "free", population: str = "td") -> dict[str, AxisMotion]:
    """Mean, amplitude and phase of each axis's main harmonic for a preset (m, rad).

    Parameters
    ----------
    speed : {"slow", "free", "fast"}
        Angles interpolated linearly between the free and very fast values of Schwartz et al.
        (2008) at the position :data:`SPEEDS` (slow is an extrapolation).
    population : {"td", "cp"}
        ``"cp"``: mean anterior tilt 20 deg (Church et al. 2025) and 1.5 times the obliquity
        amplitude.

    Raises
    ------
    InputError
        For an unknown speed or population.
    """
    position = _speed_position(speed)
    if population not in POPULATIONS:
        raise InputError(f"gait population must be one of {', '.join(POPULATIONS)}, got {population!r}")
    tilt_mean, tilt, rotation, obliquity = (f + position * (v - f) for f, v in zip(_FREE_ANGLES, _VERY_FAST_ANGLES))
    if population == "cp":
        tilt_mean, obliquity = CP_TILT_MEAN, obliquity * CP_OBLIQUITY_FACTOR
    rad = math.pi / 180
    values = {
        "lateral": (0.0, _LATERAL_AMPLITUDE * 1e-3),
        "vertical": (0.0, _VERTICAL_AMPLITUDE * 1e-3),
        "tilt": (tilt_mean * rad, tilt * rad),
        "rotation": (0.0, rotation * rad),
        "obliquity": (0.0, obliquity * rad),
    }
    return {axis: AxisMotion(mean, amplitude, _PHASES[axis] * rad) for axis, (mean, amplitude) in values.items()}


def _build(
    stride_time: float,
    axes: Mapping[str, AxisMotion],
    centre: ArrayLike,
    extra: Sequence[GaitHarmonic],
    ramp_strides: float,
    name: str,
) -> GaitTrajectory:
    """A parametric gait trajectory from the main harmonic of each axis and extra terms."""
    mean = np.concatenate([_finite_vector("centre", centre, 3), np.zeros(3)])
    for axis, motion in axes.items():
        mean[AXES.index(axis)] += motion.mean
    harmonics = [GaitHarmonic(axis, PRIMARY_ORDER[axis], m.amplitude, m.phase) for axis, m in axes.items()]
    return GaitTrajectory(stride_time, mean, [*harmonics, *extra], ramp_strides=ramp_strides, name=name)


def gait_preset(
    speed: str = "free",
    age: float | None = None,
    population: str = "td",
    *,
    centre: ArrayLike = HOME_CENTRE,
    ramp_strides: float = DEFAULT_RAMP_STRIDES,
) -> GaitTrajectory:
    """The preset gait of a speed class, an age and a population (docs/gait.md).

    Parameters
    ----------
    speed, population
        As for :func:`preset_axes`.
    age : float, optional
        Years; sets the stride time (:func:`stride_time_for`).
    centre : array_like, shape (3,)
        Mean position of P (m).
    ramp_strides : float
        As for :class:`GaitTrajectory`.
    """
    name = _preset_name(population, speed, age)
    return _build(stride_time_for(age, speed), preset_axes(speed, population), centre, (), ramp_strides, name)


def _preset_name(population: str, speed: str, age: float | None) -> str:
    """A trajectory name such as ``"gait td free 7y"``."""
    return f"gait {population} {speed}" + ("" if age is None else f" {age:g}y")


def read_gait_clock(table: ConfigTable) -> tuple[float | None, float | None]:
    """The stride time (s) and age (years) a ``[trajectory] kind = "gait"`` table gives: at most one of
    ``stride_time`` (s), ``cadence`` (steps/min, two steps a stride) and ``age`` (years in :data:`AGE_RANGE`).

    Returns
    -------
    stride_time : float or None
        From ``stride_time`` or ``cadence``; None if neither is given.
    age : float or None
    """
    clocks = [key for key in ("stride_time", "cadence", "age") if table.has(key)]
    if len(clocks) > 1:
        raise table.error(clocks[1], f"give one of stride_time, cadence and age, not {' and '.join(clocks)}")
    stride_time: float | None = None
    if table.has("stride_time"):
        stride_time = table.number("stride_time", positive=True)
    elif table.has("cadence"):
        stride_time = 120.0 / table.number("cadence", positive=True)  # steps/min, two steps a stride
    age = table.number("age") if table.has("age") else None
    table.allow("stride_time", "cadence", "age")
    if age is not None and not AGE_RANGE[0] <= age <= AGE_RANGE[1]:
        low, high = AGE_RANGE
        raise table.error("age", f"expected years in [{low:g}, {high:g}] (the stride-time table), got {age:g}")
    return stride_time, age


def read_gait_table(
    table: ConfigTable, read_file: Callable[[Callable[[Path], Any]], tuple[Any, str]]
) -> tuple[GaitTrajectory, str | None]:
    """The trajectory of a ``[trajectory] kind = "gait"`` table (docs/gait.md for the keys).

    Parameters
    ----------
    table : ConfigTable
        The ``[trajectory]`` table (its ``kind`` already read).
    read_file : callable
        ``read_file(reader)`` reads the file of key ``file`` with ``reader(path)`` and returns
        the object and the absolute path (pus6.scenario resolves it against the scenario's folder).

    Returns
    -------
    trajectory : GaitTrajectory
    file : str or None
        The absolute path of the cycle file, if one is given.
    """
    speed = table.string("speed", "free", choices=tuple(SPEEDS))
    population = table.string("population", "td", choices=POPULATIONS)
    centre = table.vector("centre", 3, default=np.array(HOME_CENTRE))
    ramp = table.number("ramp_strides", DEFAULT_RAMP_STRIDES)
    if ramp < 0:
        raise table.error("ramp_strides", f"expected a number >= 0, got {ramp:g}")
    stride_time, age = read_gait_clock(table)
    table.allow("file")  # file: a measured cycle instead of the keys below
    if table.has("file"):
        for key in ("population", "harmonics", *PRIMARY_ORDER):
            if table.has(key):
                raise table.error(key, "not used with file: the measured cycle replaces the parametric model")
        if age is not None:
            stride_time = stride_time_for(age, speed)

        def reader(path: Path) -> GaitTrajectory:
            return GaitTrajectory.from_cycle_file(path, stride_time=stride_time, centre=centre, ramp_strides=ramp)

        trajectory, path = read_file(reader)
        return trajectory, path
    if stride_time is None:
        stride_time = stride_time_for(age, speed)
    axes = dict(preset_axes(speed, population))
    for axis in PRIMARY_ORDER:
        sub = table.table(axis, {})
        scale = math.pi / 180 if axis in ANGLE_AXES else 1e-3
        preset = axes[axis]
        mean = sub.number("mean", preset.mean / scale) * scale if axis in ANGLE_AXES else 0.0
        amplitude = sub.number("amplitude", preset.amplitude / scale)
        if amplitude < 0:
            raise sub.error("amplitude", f"expected a number >= 0, got {amplitude:g}")
        phase = sub.number("phase", preset.phase * 180 / math.pi) * math.pi / 180
        axes[axis] = AxisMotion(mean, amplitude * scale, phase)
        sub.finish()
    extra = []
    for term in table.tables("harmonics"):
        axis = term.string("axis", choices=AXES)
        order = term.number("order")
        if order != int(order) or order < 1:
            raise term.error("order", f"expected an integer >= 1, got {order:g}")
        scale = math.pi / 180 if axis in ANGLE_AXES else 1e-3
        amplitude = term.number("amplitude") * scale
        phase = term.number("phase", 0.0) * math.pi / 180
        extra.append(GaitHarmonic(axis, int(order), amplitude, phase))
        term.finish()
    return _build(stride_time, axes, centre, extra, ramp, _preset_name(population, speed, age)), None
