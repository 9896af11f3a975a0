"""What the compiled loop carries from sample to sample, and handing it to the Python objects.

:class:`Carry` holds the arrays that :func:`pus6.sim.compiled.loop.run_samples` updates in place
(:data:`~pus6.sim.compiled.loop.CARRIED` and the estimator's delay line). Where the compiled loop
hands a sample over (:mod:`pus6.sim.compiled.runner`), :meth:`Carry.hand_over` writes that state
into the run's own Python objects, the encoder chain's estimator
(:meth:`pus6.hardware.sensing.PoseEstimator.resume`), the encoders' sample count and last reading
(:meth:`pus6.hardware.sensing.Encoders.resume`, for their faults) and the drives
(:attr:`pus6.hardware.actuation.Drives.state`), and :class:`EncoderNoise` puts the encoders' noise
generator back to where the Python loop would have left it (:class:`GeneratorNoise` does the same
for the F/T sensor of the child in the loop), so the Python loop goes on exactly as
if it had run every sample itself.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...hardware.actuation import Drives, DriveState, SafeStopState
from ...hardware.sensing import EstimatorState, Sensing
from ...safety.kernels import ST_TIME, STATUS_SIZE
from ...safety.supervisor import drive_stop_due
from .adapter import CompiledCase
from .loop import CARRIED

__all__ = ["Carry", "EncoderNoise", "GeneratorNoise"]


@dataclasses.dataclass(frozen=True)
class Carry:
    """The loop's carried state: :data:`~pus6.sim.compiled.loop.CARRIED`, the status, the delay line.

    Attributes
    ----------
    rows : numpy.ndarray, shape (12, 6)
        ``x`` (m, rad), ``x_dot`` (m/s, rad/s), the law's ``state``, the estimator's ``pose`` and
        ``rate``, the drives' ``lag`` (N), ``work`` and ``loss`` (J) and the slider rates (m/s),
        positions (m), the pose (m, rad) and the current loop's output (N) where their own stop began,
        ``stop_rate``, ``stop_position``, ``stop_pose`` and ``stop_force``.
    status : numpy.ndarray, shape (24,)
        The supervisor's status (:mod:`pus6.safety.kernels`).
    ring : numpy.ndarray, shape (delay + 1, 6)
        The readings of the delay line (m), that of sample ``i`` in row ``i % (delay + 1)``.
    """

    rows: np.ndarray
    status: np.ndarray
    ring: np.ndarray

    @classmethod
    def start(cls, case: CompiledCase, x: np.ndarray, x_dot: np.ndarray, sensing: Sensing | None) -> Carry:
        """The state at ``t = 0``: the plant's ``x``, ``x_dot``, the law's initial state, an untripped
        supervisor, the estimator as :meth:`pus6.hardware.Sensing.start` left it, idle drives."""
        rows = np.zeros((len(CARRIED), 6))
        for name, value in (("x", x), ("x_dot", x_dot), ("state", case.initial_state)):
            rows[CARRIED.index(name)] = value
        if sensing is not None:
            rows[CARRIED.index("rate")] = sensing.estimator.state().rate
        return cls(rows, np.zeros(STATUS_SIZE), np.zeros((case.sensing[1] + 1, 6)))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.rows[CARRIED.index(name)]

    def controller_state(self, case: CompiledCase) -> np.ndarray:
        """The controller's state as its ``sample`` takes it: the law's, then the supervisor's status."""
        state = self["state"][: case.n_states]
        return np.concatenate((state, self.status)) if case.supervised else state.copy()

    def hand_over(self, k: int, sensing: Sensing | None, drives: Drives | None) -> None:
        """Put the encoder chain's estimator and the drives where they are at the start of sample
        ``k``, for the Python loop to go on from there."""
        if sensing is not None:
            delay = self.ring.shape[0] - 1
            readings = tuple(self.ring[i % (delay + 1)].copy() for i in range(max(0, k - delay - 1), k))
            pose = None if k == 0 else self["pose"].copy()
            sensing.estimator.resume(EstimatorState(readings, pose, self["rate"].copy()))
            sensing.encoders.resume(k, None if k == 0 else self.ring[(k - 1) % (delay + 1)])
        if drives is not None:
            drives.state = None if k == 0 else DriveState(self["lag"].copy(), self["work"].copy(), self["loss"].copy())
            active, sensor_only = drives.actuation.stop_trigger
            stopping = active and drive_stop_due(self.status, sensor_only)
            drives.stop = SafeStopState(
                float(self.status[ST_TIME]), self["stop_rate"].copy(), self["stop_position"].copy(),
                self["stop_pose"].copy(), self["stop_force"].copy(),
            ) if stopping else None


class GeneratorNoise:
    """The noise of a chunk of samples, drawn from a sensor's generator in one call, and put back for the
    Python loop. ``source`` has ``noise(n)`` (the next ``n`` readings' noise, (n, 6)) and a settable
    ``generator_state``: the encoders (:class:`pus6.hardware.sensing.Encoders`) or the F/T sensor
    (:class:`pus6.interaction.ForceSensor`); None gives zeros."""

    def __init__(self, source) -> None:
        self._source = source
        self._state: dict | None = None

    def draw(self, n: int) -> np.ndarray:
        """The noise of the next ``n`` readings, shape (n, 6) (zeros without a source)."""
        if self._source is None:
            return np.zeros((n, 6))
        self._state = self._source.generator_state
        return self._source.noise(n)

    def rewind(self, used: int) -> None:
        """Leave the generator as if only the first ``used`` readings of the last draw were made."""
        if self._source is not None and self._state is not None:
            self._source.generator_state = self._state
            self._source.noise(used)


class EncoderNoise(GeneratorNoise):
    """The encoders' noise (m) of a chunk of samples (:meth:`pus6.hardware.sensing.Encoders.noise`)."""

    def __init__(self, sensing: Sensing | None) -> None:
        super().__init__(None if sensing is None else sensing.encoders)
