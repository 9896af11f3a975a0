"""Realistic sensing: what a sampled controller of the 6-PUS platform actually sees.

The real robot measures only its six slider positions, with incremental encoders. The chain
modelled here (docs/sensing.md) is, per sample ``k`` of period ``h``:

1. **encoders** (:class:`Encoders`): the true slider positions plus optional white Gaussian
   noise (std ``noise_std``, m; a numpy ``Generator`` seeded with ``seed``), rounded to whole
   counts of ``resolution`` (m per count);
2. **computation delay** (``delay_samples = N``): the controller at sample ``k`` uses the
   reading of sample ``k - N`` (before ``t = 0`` the first reading);
3. **pose** by the forward kinematics of the controller's model: Newton's method from the
   previous estimate (:meth:`pus6.Mechanism.forward_kinematics` with a guess, which falls back
   to continuation in slider space); a reading without a pose stops the run with the reason;
4. **rate** by a filtered backward difference of the pose (:func:`sensing_kernels.rate_filter_step`):
   a first-order low-pass of corner ``cutoff`` (Hz), backward-Euler discretised, on
   ``(x_k - x_(k-1)) / h``.

Faults of the encoders (step 1, after the rounding; :func:`sensing_kernels.faulty_reading`): a
*stuck* encoder (``stuck_leg``, 1-6) gives, after the first sample at or after ``stuck_time``
(s), the reading it gave there; a *jump* (``jump_leg``, ``jump_time``, ``jump_counts``) puts the
reading of one encoder ``jump_counts`` counts off from the first sample at or after ``jump_time``
on (lost or spurious counts of an incremental encoder, which stay).

``ideal = True`` (the default) is exact state feedback: the controller gets the true pose and
rate, as in every run before sensing existed.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConvergenceError, ParameterError
from ..model.mechanism import Mechanism
from ..validation import check_vector
from . import sensing_kernels as _kernels

__all__ = [
    "SensingParameters",
    "Encoders",
    "PoseEstimator",
    "EstimatorState",
    "Sensing",
    "rate_response",
    "DEFAULT_RESOLUTION",
    "DEFAULT_NOISE_STD",
    "DEFAULT_DELAY_SAMPLES",
    "DEFAULT_CUTOFF",
    "FK_TOLERANCE",
    "FK_ITERATIONS",
    "MAX_DELAY_SAMPLES",
    "FAULT_COUNTS",
    "FAULT_TIMES",
]

#: Encoder resolution (m per count): 1 um, the issue's realistic sensing (a 1 um linear scale).
DEFAULT_RESOLUTION = 1e-6
#: Encoder noise (m): none; an incremental encoder reports whole counts (docs/sensing.md).
DEFAULT_NOISE_STD = 0.0
#: Computation delay (samples): the controller uses the reading of the previous sample.
DEFAULT_DELAY_SAMPLES = 1
#: Longest computation delay (samples) the controller FMUs buffer (the native one keeps a
#: fixed-size delay line of this many + 1 readings, generated into controller_constants.h).
MAX_DELAY_SAMPLES = 100
#: Corner frequency (Hz) of the rate filter (docs/sensing.md: lag and noise against cutoff).
DEFAULT_CUTOFF = 200.0
#: Forward-kinematics tolerance on ``max |IK(x) - d|`` (m) and most Newton steps per sample.
FK_TOLERANCE = 1e-12
FK_ITERATIONS = 50
#: The fault fields of :class:`SensingParameters` (``[sensing]`` keys): legs and counts, then times (s).
FAULT_COUNTS = ("stuck_leg", "jump_leg", "jump_counts")
FAULT_TIMES = ("stuck_time", "jump_time")


@dataclasses.dataclass(frozen=True)
class SensingParameters:
    """What the controller sees (module docstring).

    Parameters
    ----------
    ideal : bool
        True: exact state feedback (the other fields are not used).
    resolution : float
        Encoder resolution (m per count), >= 0; 0 means no quantisation.
    noise_std : float
        Standard deviation of the encoder noise (m), >= 0, added before the quantisation.
    seed : int
        Seed of the noise generator (``numpy.random.default_rng``), >= 0.
    delay_samples : int
        Computation delay ``N`` (samples), >= 0.
    cutoff : float
        Corner frequency of the rate filter (Hz), > 0.
    stuck_leg : int or None
        The leg (1-6) whose encoder sticks at ``stuck_time``; None: none.
    stuck_time : float
        When it sticks (s), >= 0: from the first sample at or after it on, its reading stays.
    jump_leg : int or None
        The leg (1-6) whose reading jumps by ``jump_counts`` at ``jump_time``; None: none.
    jump_time : float
        When (s), >= 0: from the first sample at or after it on.
    jump_counts : int
        The jump (counts of ``resolution``, > 0 or < 0; needs a ``jump_leg`` and ``resolution > 0``).
    """

    ideal: bool = True
    resolution: float = DEFAULT_RESOLUTION
    noise_std: float = DEFAULT_NOISE_STD
    seed: int = 0
    delay_samples: int = DEFAULT_DELAY_SAMPLES
    cutoff: float = DEFAULT_CUTOFF
    stuck_leg: int | None = None
    stuck_time: float = 0.0
    jump_leg: int | None = None
    jump_time: float = 0.0
    jump_counts: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.ideal, (bool, np.bool_)):
            raise ParameterError(f"sensing ideal must be true or false, got {self.ideal!r}")
        for name in ("resolution", "noise_std"):
            value = getattr(self, name)
            if not (_is_real(value) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"sensing {name} must be a finite number >= 0 (m), got {value!r}")
            object.__setattr__(self, name, float(value))
        if not (_is_real(self.cutoff) and math.isfinite(self.cutoff) and self.cutoff > 0):
            raise ParameterError(f"sensing cutoff must be a finite number > 0 (Hz), got {self.cutoff!r}")
        object.__setattr__(self, "cutoff", float(self.cutoff))
        for name in ("seed", "delay_samples"):
            value = getattr(self, name)
            if not (_is_whole(value) and value >= 0):
                raise ParameterError(f"sensing {name} must be a whole number >= 0, got {value!r}")
            object.__setattr__(self, name, int(value))
        self._check_faults()

    def _check_faults(self) -> None:
        """The fault fields: legs 1-6 or None, times finite >= 0, a whole nonzero jump of counts;
        a time or a jump without its leg, or a jump without counts to jump by, is refused."""
        for name in ("stuck_leg", "jump_leg"):
            value = getattr(self, name)
            if value is not None:
                if not (_is_whole(value) and 1 <= value <= 6):
                    raise ParameterError(f"sensing {name} must be a leg 1 to 6, got {value!r}")
                object.__setattr__(self, name, int(value))
        for name in FAULT_TIMES:
            value = getattr(self, name)
            if not (_is_real(value) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"sensing {name} must be a finite number >= 0 (s), got {value!r}")
            object.__setattr__(self, name, float(value))
        if not _is_whole(self.jump_counts):
            raise ParameterError(f"sensing jump_counts must be a whole number of counts, got {self.jump_counts!r}")
        object.__setattr__(self, "jump_counts", int(self.jump_counts))
        if self.stuck_leg is None and self.stuck_time != 0.0:
            raise ParameterError(f"sensing stuck_time = {self.stuck_time:g} s needs stuck_leg (the encoder that sticks)")
        if self.jump_leg is None and (self.jump_time != 0.0 or self.jump_counts != 0):
            raise ParameterError("sensing jump_time and jump_counts need jump_leg (the encoder whose reading jumps)")
        if self.jump_leg is not None and self.jump_counts == 0:
            raise ParameterError(f"sensing jump_leg = {self.jump_leg} needs jump_counts, a whole number of counts != 0")
        if self.jump_leg is not None and self.resolution == 0.0:
            raise ParameterError("sensing jump_counts needs resolution > 0 (m per count), got resolution = 0")

    @property
    def has_faults(self) -> bool:
        """Whether a stuck encoder or a jump is set."""
        return self.stuck_leg is not None or self.jump_leg is not None

    def fault_arguments(self, h: float) -> tuple[int, int, int, int, float]:
        """The ``faults`` of :func:`sensing_kernels.faulty_reading` at the sampling period ``h`` (s):
        0-based legs (-1: none), the samples of the fault times, the jump (m)."""
        stuck = -1 if self.stuck_leg is None else self.stuck_leg - 1
        jump = -1 if self.jump_leg is None else self.jump_leg - 1
        return (stuck, _first_sample(self.stuck_time, h), jump, _first_sample(self.jump_time, h),
                float(self.jump_counts * self.resolution))

    def encoders(self, plant: Mechanism, h: float) -> Encoders:
        """The encoders of a sampled run on ``plant``'s sliders at period ``h`` (s), faults included."""
        faults = self.fault_arguments(h) if self.has_faults else _kernels.NO_FAULTS
        return Encoders(plant, self.resolution, self.noise_std, self.seed, faults)

    @classmethod
    def realistic(cls, **changes) -> SensingParameters:
        """Encoder feedback with the defaults (1 um counts, no noise, one sample of delay,
        200 Hz rate filter), ``changes`` applied."""
        return cls(ideal=False, **changes)

    def filter_gain(self, h: float) -> float:
        """Gain ``g`` of the rate filter at the sampling period ``h`` (s)."""
        return float(_kernels.filter_gain(self.cutoff, float(h)))

    def rate_phase_lag(self, frequency: float, h: float) -> float:
        """Phase lag (rad) of the rate estimate behind the true rate of a sinusoid of
        ``frequency`` (Hz) at the sampling period ``h`` (s), delay included (:func:`rate_response`)."""
        return rate_response(frequency, h, self.filter_gain(h), self.delay_samples)[1]

    def pose_phase_lag(self, frequency: float, h: float) -> float:
        """Phase lag (rad) of the measured pose behind the true pose at ``frequency`` (Hz): the
        delay ``N h`` only."""
        return 2.0 * math.pi * frequency * h * self.delay_samples

    def build(self, plant: Mechanism, model: Mechanism, h: float) -> Sensing:
        """The sensing chain of a sampled run: encoders on ``plant``'s sliders, pose and rate
        estimated with ``model`` (the controller's) at period ``h`` (s)."""
        if self.ideal:
            raise ParameterError("ideal sensing has no sensing chain: the controller gets the true state")
        return Sensing(self.encoders(plant, h), PoseEstimator(model, h, self.delay_samples, self.cutoff))


def rate_response(frequency: float, h: float, gain: float, delay_samples: int = 0) -> tuple[float, float]:
    """Gain (-) and phase lag (rad) of the rate estimate relative to the true rate for a
    sinusoidal pose of ``frequency`` (Hz): the exact frequency response of
    ``g (1 - z^-1) / h / (1 - (1 - g) z^-1) * z^-N`` against the derivative ``j w``.

    With ``theta = w h``: the difference lags by ``theta / 2`` with gain
    ``sin(theta/2) / (theta/2)``; the filter by ``atan2((1 - g) sin theta, 1 - (1 - g) cos theta)``
    with gain ``g / |1 - (1 - g) e^(-j theta)|``; the delay by ``N theta``.
    """
    theta = 2.0 * math.pi * frequency * h
    a = 1.0 - gain
    filter_lag = math.atan2(a * math.sin(theta), 1.0 - a * math.cos(theta))
    filter_gain = gain / math.hypot(1.0 - a * math.cos(theta), a * math.sin(theta))
    difference_gain = math.sin(theta / 2.0) / (theta / 2.0) if theta > 0 else 1.0
    return difference_gain * filter_gain, theta / 2.0 + filter_lag + delay_samples * theta


class Encoders:
    """Slider encoders on a mechanism: true positions + noise, rounded to whole counts, faults.

    Parameters
    ----------
    plant : Mechanism
        The true mechanism whose sliders are measured.
    resolution : float
        m per count (0: no quantisation).
    noise_std : float
        Noise standard deviation (m), drawn from ``numpy.random.default_rng(seed)``.
    seed : int
    faults : tuple, optional
        A stuck encoder and a jump (:meth:`SensingParameters.fault_arguments`); default none.

    Notes
    -----
    Each :meth:`read_positions` is the reading of the next sample (0 first, then 1, ...; what the
    faults' times count); :meth:`restart` goes back to sample 0.
    """

    def __init__(self, plant: Mechanism, resolution: float, noise_std: float, seed: int,
                 faults: tuple[int, int, int, int, float] = _kernels.NO_FAULTS) -> None:
        self.plant = plant
        self.resolution = float(resolution)
        self.noise_std = float(noise_std)
        self.faults = tuple(faults)
        self._faulty = bool(_kernels.has_faults(self.faults))
        self._rng = np.random.default_rng(seed)
        self.restart()

    @property
    def has_faults(self) -> bool:
        """Whether a fault is set (a leg of :attr:`faults` is not -1)."""
        return self._faulty

    def restart(self) -> None:
        """The next reading is that of sample 0 (the noise generator goes on where it is)."""
        self.resume(0, None)

    def resume(self, sample: int, previous: ArrayLike | None) -> None:
        """The next reading is that of ``sample``, the last one was ``previous`` (m; None before
        sample 0): where the compiled loop hands a run over (:mod:`pus6.sim.compiled`)."""
        self._sample = int(sample)
        self._previous = None if previous is None else check_vector("previous", previous).copy()

    def quantise(self, d: ArrayLike) -> np.ndarray:
        """``d`` (m) rounded to the nearest count, halves up: ``floor(d / res + 1/2) res``."""
        return _kernels.quantise(np.asarray(d, dtype=float), self.resolution)

    def noise(self, n: int) -> np.ndarray:
        """The noise (m) of the next ``n`` readings, shape (n, 6): what :meth:`read_positions`
        draws for them, one row per reading, from the same generator (the same numbers, the
        generator left where those readings leave it); zeros without noise (nothing drawn)."""
        if self.noise_std > 0.0:
            return self._rng.normal(0.0, self.noise_std, (n, 6))
        return np.zeros((n, 6))

    @property
    def generator_state(self) -> dict:
        """The state of the noise generator (``numpy.random.Generator.bit_generator.state``); set it
        to go back to where it was."""
        return self._rng.bit_generator.state

    @generator_state.setter
    def generator_state(self, state: dict) -> None:
        self._rng.bit_generator.state = state

    def read_positions(self, d: ArrayLike) -> np.ndarray:
        """Reading (m) of true slider positions ``d`` (m) at the next sample: noise added,
        quantised, then the faults (:func:`sensing_kernels.faulty_reading`)."""
        d = check_vector("d", d)
        if self.noise_std > 0.0:
            d = d + self._rng.normal(0.0, self.noise_std, 6)
        reading = self.quantise(d)
        if self.has_faults:
            previous = reading if self._previous is None else self._previous
            reading = _kernels.faulty_reading(reading, previous, self._sample, self.faults)
        self._sample, self._previous = self._sample + 1, reading
        return reading

    def read(self, x: ArrayLike) -> np.ndarray:
        """Reading (m) of the plant at pose ``x`` (m, rad)."""
        return self.read_positions(self.plant.inverse_kinematics(x))


@dataclasses.dataclass(frozen=True)
class EstimatorState:
    """What a :class:`PoseEstimator` carries from one sample to the next.

    Attributes
    ----------
    readings : tuple of numpy.ndarray, shape (6,)
        The readings of the delay line (m), oldest first: at most ``delay_samples + 1``.
    pose : numpy.ndarray, shape (6,), or None
        The pose estimate (m, rad); None before the first reading.
    rate : numpy.ndarray, shape (6,)
        The rate estimate (m/s, rad/s).
    """

    readings: tuple[np.ndarray, ...]
    pose: np.ndarray | None
    rate: np.ndarray


class PoseEstimator:
    """Encoder readings -> delayed pose and rate, as the controller computes them.

    Parameters
    ----------
    model : Mechanism
        The controller's mechanism model (its geometry gives the forward kinematics).
    h : float
        Sampling period (s).
    delay_samples : int
        Readings used ``N`` samples late.
    cutoff : float
        Rate-filter corner (Hz).

    Notes
    -----
    The first call of :meth:`update` starts the estimator: the pose of that reading is found
    from the model's home pose, and the rate estimate is the ``rate0`` given to :meth:`reset`
    (zero by default: a start from rest). Until the first reading comes out of the delay line
    (``delay_samples`` samples later) the controller gets that pose and ``rate0``; the filter
    starts with the second reading out of the line.
    """

    def __init__(self, model: Mechanism, h: float, delay_samples: int, cutoff: float) -> None:
        self.model = model
        self.h = float(h)
        self.delay_samples = int(delay_samples)
        self.gain = float(_kernels.filter_gain(float(cutoff), self.h))
        self.reset()

    def reset(self, rate0: ArrayLike | None = None) -> None:
        """Forget every reading; the next :meth:`update` starts with rate estimate ``rate0``
        (m/s, rad/s; default zero)."""
        self._rate0 = np.zeros(6) if rate0 is None else check_vector("rate0", rate0).copy()
        self._readings: list[np.ndarray] = []
        self._pose: np.ndarray | None = None
        self._rate = self._rate0.copy()

    def state(self) -> EstimatorState:
        """What the estimator holds now (copies): the readings of its delay line, the pose
        estimate (None before the first reading) and the rate estimate."""
        return EstimatorState(
            tuple(r.copy() for r in self._readings), None if self._pose is None else self._pose.copy(), self._rate.copy()
        )

    def resume(self, state: EstimatorState) -> None:
        """Continue from ``state`` (:meth:`state`, or one reached elsewhere: the compiled loop hands
        its estimator's state over to the Python loop, :mod:`pus6.sim.compiled`)."""
        if len(state.readings) > self.delay_samples + 1:
            raise ParameterError(
                f"an estimator with a delay of {self.delay_samples} sample(s) holds at most "
                f"{self.delay_samples + 1} readings, got {len(state.readings)}"
            )
        self._readings = [check_vector("reading", r).copy() for r in state.readings]
        self._pose = None if state.pose is None else check_vector("pose", state.pose).copy()
        self._rate = check_vector("rate", state.rate).copy()

    def update(self, d: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Take the reading ``d`` (m) of this sample; return the pose (m, rad) and rate
        (m/s, rad/s) the controller uses now (from the reading ``delay_samples`` ago).

        Raises
        ------
        ConvergenceError
            If the forward kinematics finds no pose for the delayed reading.
        """
        d = check_vector("d", d).copy()
        if self._pose is None:
            self._pose = self._forward_kinematics(d)
        self._readings.append(d)
        if len(self._readings) > self.delay_samples + 1:
            del self._readings[0]
            pose = self._forward_kinematics(self._readings[0])
            self._rate = _kernels.rate_filter_step(pose, self._pose, self._rate, self.gain, self.h)
            self._pose = pose
        return self._pose.copy(), self._rate.copy()

    def _forward_kinematics(self, d: np.ndarray) -> np.ndarray:
        guess = self.model.params.home_pose if self._pose is None else self._pose
        try:
            return self.model.forward_kinematics(d, guess=guess, tol=FK_TOLERANCE, max_iter=FK_ITERATIONS)
        except ConvergenceError as exc:
            raise ConvergenceError(f"sensing: the encoder readings give no pose: {exc}") from None


class Sensing:
    """Encoders and pose estimator of one sampled run (:meth:`SensingParameters.build`)."""

    def __init__(self, encoders: Encoders, estimator: PoseEstimator) -> None:
        self.encoders = encoders
        self.estimator = estimator

    def start(self, x_dot0: ArrayLike | None = None) -> None:
        """Reset the estimator (its first rate estimate is ``x_dot0``, default zero) and count the
        encoders' readings from sample 0."""
        self.estimator.reset(x_dot0)
        self.encoders.restart()

    def measure(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Read the encoders at the true pose ``x``; the pose and rate the controller uses."""
        return self.estimator.update(self.encoders.read(x))


def _first_sample(time: float, h: float) -> int:
    """The first sample ``k`` with ``k h >= time`` (s; ``h`` s), with 1e-9 of a sample for rounding."""
    return max(0, math.ceil(time / h - 1e-9))


def _is_real(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def _is_whole(value) -> bool:
    return _is_real(value) and math.isfinite(value) and float(value) == int(value)
