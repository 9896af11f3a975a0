"""The force/torque sensor between the platform and the harness (docs/assistance.md, *The F/T sensor*).

Per sample ``k`` of period ``h`` the reading is the true wrench on the platform plus white Gaussian
noise (std ``force_noise_std`` on the forces, ``moment_noise_std`` on the moments; a numpy ``Generator``
seeded with ``seed``), through a first-order low-pass of corner ``cutoff`` discretised exactly for a
held input (``r_k = r_(k-1) + a (w_k + n_k - r_(k-1))``, ``a = 1 - exp(-2 pi cutoff h)``), starting at
the first noisy value. The defaults are pus6's assumption for a small six-axis sensor of the class used
in pelvis robots (0.1 N and 0.005 N m of noise, 100 Hz), to be varied by a study.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ParameterError
from .assistance_kernels import sensor_step

__all__ = ["ForceSensor", "ForceSensorParameters"]


@dataclasses.dataclass(frozen=True)
class ForceSensorParameters:
    """The F/T sensor's noise and bandwidth (module docstring).

    Parameters
    ----------
    force_noise_std, moment_noise_std : float
        Noise standard deviations (N, N m), >= 0.
    cutoff : float
        Low-pass corner (Hz), > 0.
    seed : int
        Seed of the noise (>= 0).
    """

    force_noise_std: float = 0.1
    moment_noise_std: float = 0.005
    cutoff: float = 100.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("force_noise_std", "moment_noise_std"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ParameterError(f"force sensor {name} must be a finite number >= 0, got {value!r}")
        if not (isinstance(self.cutoff, (int, float)) and math.isfinite(self.cutoff) and self.cutoff > 0):
            raise ParameterError(f"force sensor cutoff must be a positive frequency (Hz), got {self.cutoff!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ParameterError(f"force sensor seed must be an integer >= 0, got {self.seed!r}")


class ForceSensor:
    """The sensor at sampling period ``step`` (s): :meth:`measure` once per sample.

    The compiled child loop (:mod:`pus6.sim.compiled.child`) draws the noise of many samples at once
    (:meth:`noise`, the same values as one draw per sample), and hands the sensor back with
    :attr:`generator_state` and :meth:`resume`.
    """

    def __init__(self, parameters: ForceSensorParameters, step: float) -> None:
        self.parameters = parameters
        self.gain = 1.0 - math.exp(-2 * math.pi * parameters.cutoff * step)
        self.std = np.array([parameters.force_noise_std] * 3 + [parameters.moment_noise_std] * 3)
        self._rng = np.random.default_rng(parameters.seed)
        self._reading: np.ndarray | None = None

    @property
    def reading(self) -> np.ndarray | None:
        """The last reading (N, N m), None before the first."""
        return None if self._reading is None else self._reading.copy()

    @property
    def generator_state(self) -> dict:
        """The noise generator's state (:attr:`numpy.random.BitGenerator.state`)."""
        return self._rng.bit_generator.state

    @generator_state.setter
    def generator_state(self, state: dict) -> None:
        self._rng.bit_generator.state = state

    def noise(self, n: int) -> np.ndarray:
        """The standard normal noise (-) of the next ``n`` readings, shape (n, 6)."""
        return self._rng.standard_normal((n, 6))

    def resume(self, reading: np.ndarray | None) -> None:
        """Go on from ``reading`` (N, N m; None: before the first sample), the generator left as it is."""
        self._reading = None if reading is None else np.array(reading, dtype=float)

    def measure(self, wrench: np.ndarray) -> np.ndarray:
        """The reading (N, N m) of this sample for the true wrench ``wrench`` on the platform."""
        first = self._reading is None
        previous = np.zeros(6) if first else self._reading
        self._reading = sensor_step(previous, first, np.asarray(wrench, dtype=float), self.noise(1)[0], self.std,
                                    self.gain)
        return self._reading.copy()
