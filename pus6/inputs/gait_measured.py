"""The measured gait cycle: children's normative pelvis angles, body-size translations, variability, CP.

``[trajectory] kind = "gait"`` with ``shape = "measured"`` (:func:`read_gait_trajectory`; the default
``shape = "harmonic"`` is :func:`pus6.inputs.gait.read_gait_table`) builds a
:class:`MeasuredGaitTrajectory` (:func:`measured_gait`):

* the angles from the normative table of Schwartz et al. (2008) for one of its five speed classes
  (:mod:`~pus6.inputs.gait_data`): per point ``mean + sd SD``, closed and fitted by
  :data:`~pus6.inputs.gait_data.HARMONICS` harmonics; tilt as in the table, obliquity as in the table
  (+ left side up, the cycle starting at left heel strike), rotation with its sign turned (the table's
  internal rotation of the left side is pus6's front turned to the right);
* the translations of :func:`~pus6.inputs.gait_translations.pelvis_translations` from the height;
* the stride time of :func:`~pus6.inputs.gait.stride_time_for`'s table at the class's position
  (:data:`~pus6.inputs.gait.STRIDE_POSITIONS`);
* optionally stride-to-stride variability (:class:`~pus6.inputs.gait_variability.StrideVariability`);
* ``population = "cp"``: the changes of :data:`CP_CHANGES` (docs/gait-scenarios.md gives their sources).

The deviation from the mean is ``d(t) = a(t) c(phi(t))`` with ``c`` the Fourier series of the cycle,
``phi = t / T`` and ``a = 1`` without variability; its derivatives are exact::

    d' = a' c + a c_phi phi',   d'' = a'' c + 2 a' c_phi phi' + a (c_phiphi phi'^2 + c_phi phi'')
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._config import ConfigTable
from ..errors import InputError
from ..validation import check_vector
from .gait import (
    AXES,
    CP_OBLIQUITY_FACTOR,
    CP_TILT_MEAN,
    DEFAULT_RAMP_STRIDES,
    HOME_CENTRE,
    POPULATIONS,
    PRIMARY_ORDER,
    STRIDE_POSITIONS,
    GaitTrajectory,
    free_stride_time,
    read_gait_clock,
    read_gait_table,
    stride_ratio,
)
from .gait_data import POINTS, SPEED_CLASSES, fourier_coefficients, fourier_series, normative_cycle
from .gait_translations import TRANSLATION_ORDERS, height_for, pelvis_translations
from .gait_variability import DEFAULT_AMPLITUDE_CV, StrideVariability, timing_cv_for

__all__ = [
    "CP_CHANGES",
    "SD_RANGE",
    "SHAPES",
    "MeasuredGaitTrajectory",
    "measured_gait",
    "normative_band",
    "read_gait_trajectory",
]

#: Values of ``[trajectory] shape`` for ``kind = "gait"``.
SHAPES = ("harmonic", "measured")
#: Allowed ``sd`` offsets (SDs of the normative band; ±2 SD covers about 95 % of children).
SD_RANGE = (-2.0, 2.0)
#: The measured CP variant (``population = "cp"``), applied to the typically developing curves:
#: tilt_mean (deg) the mean anterior tilt (Church et al. 2025; the same number as the harmonic preset);
#: tilt, obliquity, rotation: factors on each angle's deviation from its cycle mean; asymmetry ``e``:
#: the deviations times ``1 + e cos(2 pi u)`` (larger about left stance, smaller about right stance);
#: stride: factor on the stride time (slower cadence). Sources and assumptions: docs/gait-scenarios.md.
CP_CHANGES = {
    "tilt_mean": CP_TILT_MEAN,
    "tilt": 2.0,
    "obliquity": CP_OBLIQUITY_FACTOR,
    "rotation": 1.5,
    "asymmetry": 0.2,
    "stride": 1.2,
}
#: Sign of each table angle (tilt, obliquity, rotation) in pus6's axes, and its pose index.
_ANGLE_MAP = ((1.0, AXES.index("tilt")), (1.0, AXES.index("obliquity")), (-1.0, AXES.index("rotation")))


class MeasuredGaitTrajectory(GaitTrajectory):
    """A gait trajectory whose deviation is a Fourier series of the cycle phase (module docstring).

    Parameters
    ----------
    stride_time : float
        Nominal period ``T`` (s), > 0.
    centre : array_like, shape (3,)
        Position of P about which the translations move (m).
    coefficients : numpy.ndarray, shape (H + 1, 6), complex
        Fourier coefficients of the cycle per pose axis (m, rad), as
        :func:`~pus6.inputs.gait_data.fourier_coefficients`; row 0 is the cycle mean (added to the
        centre for the mean pose).
    variability : StrideVariability, optional
        Stride-to-stride variability; none by default.
    ramp_strides : float
        As for :class:`~pus6.inputs.gait.GaitTrajectory`.
    name : str
        Short name for messages and plots.
    speed : str, optional
        The normative table's speed class the cycle comes from (its band, :func:`normative_band`).
    """

    def __init__(
        self,
        stride_time: float,
        centre: ArrayLike,
        coefficients: np.ndarray,
        *,
        variability: StrideVariability | None = None,
        ramp_strides: float = DEFAULT_RAMP_STRIDES,
        name: str = "gait measured",
        speed: str | None = None,
    ) -> None:
        coefficients = np.asarray(coefficients, dtype=complex)
        if coefficients.ndim != 2 or coefficients.shape[1] != 6 or not np.isfinite(coefficients).all():
            raise InputError(f"gait coefficients must be finite, of shape (H + 1, 6), got shape {coefficients.shape}")
        mean = np.concatenate([check_vector("gait centre", centre, 3), np.zeros(3)]) + coefficients[0].real
        self._setup(stride_time, mean, ramp_strides, name)
        self.harmonics = ()
        self.coefficients = coefficients
        self.variability = variability
        self.speed = speed
        self._cycle = np.concatenate([np.zeros((1, 6)), coefficients[1:]])
        self._deviation = self._cycle_deviation

    @property
    def cycle(self) -> np.ndarray:
        """Fourier coefficients of the cycle about its mean (row 0 zero), shape (H + 1, 6), complex (m, rad)."""
        return self._cycle

    def with_clock(self, clock: Any) -> MeasuredGaitTrajectory:
        """This gait with another clock in place of its variability: an object with the ``phase`` and
        ``amplitude`` methods of :class:`~pus6.inputs.gait_variability.StrideVariability`, e.g.
        :class:`~pus6.inputs.gait_cadence.CadenceChange`."""
        centre = self.mean[:3] - self.coefficients[0].real[:3]
        return MeasuredGaitTrajectory(self.stride_time, centre, self.coefficients, variability=clock,
                                      ramp_strides=self.ramp_strides, name=self.name, speed=self.speed)

    def phase(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cycle phase ``phi`` (cycles; 0 at the first left heel strike), ``phi'`` (1/s), ``phi''`` (1/s^2)."""
        times = np.asarray(times, dtype=float)
        if self.variability is not None:
            return self.variability.phase(times)
        return times / self.stride_time, np.full_like(times, 1 / self.stride_time), np.zeros_like(times)

    def _cycle_deviation(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        phi, rate, change = (v[:, None] for v in self.phase(times))
        c, c1, c2 = fourier_series(self._cycle, phi[:, 0])
        if self.variability is None:
            return c, c1 * rate, c2 * rate**2
        a, a1, a2 = self.variability.amplitude(times)
        return a * c, a1 * c + a * c1 * rate, a2 * c + 2 * a1 * c1 * rate + a * (c2 * rate**2 + c1 * change)


def normative_band(speed: str, phase: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """The normative mean and SD (rad) of the pelvis angles at ``phase`` (cycles) in pus6's pose axes.

    Linear between the table's points of the speed class (Schwartz et al. 2008, every 2 % of the cycle),
    periodic in the phase; shape (N, 6) each, NaN on the translations (the table has none).
    """
    cycle = normative_cycle(speed)
    phase = np.mod(np.asarray(phase, dtype=float), 1.0)
    grid = np.linspace(0.0, 1.0, POINTS)
    mean, sd = np.full((phase.size, 6), np.nan), np.full((phase.size, 6), np.nan)
    for column, (sign, index) in enumerate(_ANGLE_MAP):
        mean[:, index] = sign * np.radians(np.interp(phase, grid, cycle.mean[:, column]))
        sd[:, index] = np.radians(np.interp(phase, grid, cycle.sd[:, column]))
    return mean, sd


def _cerebral_palsy(angles: np.ndarray, typical_tilt: float) -> np.ndarray:
    """``angles`` (deg, shape (51, 3), table order) with :data:`CP_CHANGES`; ``typical_tilt`` is the
    cycle-mean tilt of the typically developing mean curve, which the CP mean tilt replaces."""
    u = np.linspace(0.0, 1.0, POINTS)[:, None]
    mean = angles[:-1].mean(axis=0)
    factors = np.array([CP_CHANGES["tilt"], CP_CHANGES["obliquity"], CP_CHANGES["rotation"]])
    deviation = (angles - mean) * factors * (1 + CP_CHANGES["asymmetry"] * np.cos(2 * np.pi * u))
    deviation -= deviation[:-1].mean(axis=0)  # the asymmetry leaves the cycle means as they were
    return mean + np.array([CP_CHANGES["tilt_mean"] - typical_tilt, 0.0, 0.0]) + deviation


def _angle_coefficients(speed: str, population: str, sd: float) -> np.ndarray:
    """Fourier coefficients (rad, shape (H + 1, 6), zero on the translations) of the measured angles."""
    cycle = normative_cycle(speed)
    angles = cycle.mean + sd * cycle.sd
    if population == "cp":
        angles = _cerebral_palsy(angles, float(cycle.mean[:-1, 0].mean()))
    fitted = fourier_coefficients(np.radians(angles))
    coefficients = np.zeros((fitted.shape[0], 6), dtype=complex)
    for column, (sign, index) in enumerate(_ANGLE_MAP):
        coefficients[:, index] = sign * fitted[:, column]
    return coefficients


def measured_gait(
    speed: str = "free",
    age: float | None = None,
    population: str = "td",
    *,
    sd: float = 0.0,
    stride_time: float | None = None,
    height: float | None = None,
    centre: ArrayLike = HOME_CENTRE,
    ramp_strides: float = DEFAULT_RAMP_STRIDES,
    seed: int | None = None,
    timing_cv: float | None = None,
    amplitude_cv: float = DEFAULT_AMPLITUDE_CV,
) -> MeasuredGaitTrajectory:
    """The measured gait of a speed class, an age and a population (module docstring, docs/gait.md).

    Parameters
    ----------
    speed : {"very-slow", "slow", "free", "fast", "very-fast"}
        The speed class of the normative table (:data:`~pus6.inputs.gait_data.SPEED_CLASSES`).
    age : float, optional
        Years in :data:`~pus6.inputs.gait.AGE_RANGE`: the free-speed stride time and the height.
    population : {"td", "cp"}
        Typically developing, or the CP variant (:data:`CP_CHANGES`).
    sd : float
        Offset in SDs of the normative band, in :data:`SD_RANGE`: each point is ``mean + sd SD``
        (applied to the typically developing curves, before the CP changes).
    stride_time : float, optional
        Stride time (s) instead of the one from the age, speed and population.
    height : float, optional
        Body height (m) for the translations; default :func:`~pus6.inputs.gait_translations.height_for` the age.
    centre : array_like, shape (3,)
        Mean position of P (m).
    ramp_strides : float
        As for :class:`~pus6.inputs.gait.GaitTrajectory`.
    seed : int, optional
        Turns stride-to-stride variability on, drawn with this seed; none without it.
    timing_cv, amplitude_cv : float
        CVs of the variability (fractions); ``timing_cv`` defaults to
        :func:`~pus6.inputs.gait_variability.timing_cv_for` the age.

    Raises
    ------
    InputError
        Naming the bad value: an unknown speed or population, an sd outside :data:`SD_RANGE`, an age
        outside the tables, a bad stride time, height or CV.
    """
    if population not in POPULATIONS:
        raise InputError(f"gait population must be one of {', '.join(POPULATIONS)}, got {population!r}")
    if speed not in SPEED_CLASSES:
        raise InputError(f"gait speed must be one of {', '.join(SPEED_CLASSES)}, got {speed!r}")
    if isinstance(sd, bool) or not isinstance(sd, (int, float)) or not SD_RANGE[0] <= sd <= SD_RANGE[1]:
        raise InputError(f"gait sd must be a number of SDs in [{SD_RANGE[0]:g}, {SD_RANGE[1]:g}], got {sd!r}")
    ratio = stride_ratio(STRIDE_POSITIONS[speed]) * (CP_CHANGES["stride"] if population == "cp" else 1.0)
    period = free_stride_time(age) * ratio if stride_time is None else float(stride_time)
    coefficients = _angle_coefficients(speed, population, float(sd))
    body = height_for(age) if height is None else float(height)
    for axis, motion in pelvis_translations(period, body, ratio).items():
        coefficients[TRANSLATION_ORDERS[axis], AXES.index(axis)] = motion.amplitude * np.exp(
            1j * (motion.phase - math.pi / 2)
        )  # A sin(n 2 pi u + p) = Re(A e^{i(p - pi/2)} e^{i n 2 pi u})
    variability = None
    if seed is not None:
        cv = timing_cv_for(age) if timing_cv is None else timing_cv
        variability = StrideVariability(period, cv, amplitude_cv, seed)
    name = f"gait {population} {speed}" + ("" if age is None else f" {age:g}y") + " measured"
    return MeasuredGaitTrajectory(
        period, centre, coefficients, variability=variability, ramp_strides=ramp_strides,
        name=name + ("" if sd == 0 else f" {sd:+g} SD"), speed=speed,
    )


def read_gait_trajectory(
    table: ConfigTable, read_file: Callable[[Callable[[Path], Any]], tuple[Any, str]]
) -> tuple[GaitTrajectory, str | None]:
    """The trajectory of a ``[trajectory] kind = "gait"`` table of either ``shape`` (docs/gait.md).

    Parameters and returns as :func:`pus6.inputs.gait.read_gait_table`, which reads
    ``shape = "harmonic"`` (the default); ``shape = "measured"`` reads no file.
    """
    shape = table.string("shape", "harmonic", choices=SHAPES)
    if shape == "harmonic":
        return read_gait_table(table, read_file)
    for key in ("file", "harmonics", *PRIMARY_ORDER):
        if table.has(key):
            raise table.error(key, 'not used with shape = "measured": the normative table gives the cycle')
    speed = table.string("speed", "free", choices=tuple(SPEED_CLASSES))
    population = table.string("population", "td", choices=POPULATIONS)
    sd = table.number("sd", 0.0)
    if not SD_RANGE[0] <= sd <= SD_RANGE[1]:
        raise table.error("sd", f"expected a number of SDs in [{SD_RANGE[0]:g}, {SD_RANGE[1]:g}], got {sd:g}")
    centre = table.vector("centre", 3, default=np.array(HOME_CENTRE))
    ramp = table.number("ramp_strides", DEFAULT_RAMP_STRIDES)
    if ramp < 0:
        raise table.error("ramp_strides", f"expected a number >= 0, got {ramp:g}")
    stride_time, age = read_gait_clock(table)
    height = table.number("height", positive=True) if table.has("height") else None
    options: dict[str, Any] = {}
    variability = table.optional_table("variability")
    if variability is not None:
        seed = variability.number("seed", 0.0)
        if seed != int(seed) or seed < 0:
            raise variability.error("seed", f"expected an integer >= 0, got {seed:g}")
        options = {"seed": int(seed), "amplitude_cv": variability.number("amplitude_cv", DEFAULT_AMPLITUDE_CV)}
        if variability.has("timing_cv"):
            options["timing_cv"] = variability.number("timing_cv")
        variability.finish()
    with table.checking():
        trajectory = measured_gait(speed, age, population, sd=sd, stride_time=stride_time, height=height,
                                   centre=centre, ramp_strides=ramp, **options)
    return trajectory, None
