"""Gait phase from the measured pelvis motion: an adaptive-frequency oscillator (docs/assistance.md, *Synchronisation*).

The oscillator's phase ``phi`` (cycles) and frequency ``nu`` (cycles/s) lock onto a signal ``u(t)`` (the
child's pelvis pose about its mean, estimated from the encoders and the F/T sensor) that follows a known
cycle template ``c(phi)`` (the normative cycle, ramped by ``r(t)``), in the manner of the adaptive
oscillators of Righetti, Buchli and Ijspeert (Physica D 2006) and Ronsse et al. (2011), here with the
template known instead of learned. Per sample of period ``h``::

    e     = u - r c(phi)                                  (per pose axis)
    delta = sum_i w_i e_i r c'_i(phi) / sum_i w_i (r c'_i(phi))^2    (phase error, cycles; clipped to ±1/4)
    phi  += h (nu + k_phi delta),   nu += h k_nu delta

``w_i = 1 / a_i^2`` with ``a_i`` the template's amplitude on axis ``i`` (axes with none are left out), so
that every axis weighs alike. Linearised, ``delta`` is the phase error itself and the loop is a
second-order phase-locked loop: ``k_phi = 2 zeta omega_n``, ``k_nu = omega_n^2`` with
``omega_n = 2 pi bandwidth`` and ``zeta = 0.7``; it follows a change of cadence with no lasting phase
error. While the ramp is below one half the oscillator runs freely at its frequency.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..inputs.gait_data import HARMONICS, fourier_series
from .assistance_kernels import DAMPING_RATIO, phase_gains, phase_step, template

__all__ = ["DAMPING_RATIO", "SYNC_ROWS", "PhaseEstimator", "template_frequencies", "template_weights"]

#: The rows of the template the controller FMUs take by parameters (``assistance_cycle_real`` and
#: ``_imag``): the measured gait's, :data:`pus6.inputs.gait_data.HARMONICS` harmonics and the mean's row.
SYNC_ROWS = HARMONICS + 1


def template_frequencies(rows: int) -> tuple[np.ndarray, np.ndarray]:
    """``2 pi n`` and ``-(2 pi n)^2`` for the template's ``rows`` Fourier rows ``n = 0 .. rows - 1``, as
    :func:`pus6.interaction.assistance_kernels.template` takes them."""
    omegas = [2 * np.pi * n for n in range(rows)]
    return np.array(omegas), np.array([-(omega**2) for omega in omegas])


def template_weights(cycle: np.ndarray) -> np.ndarray:
    """The phase error's axis weights ``1 / a_i^2`` (module docstring), ``a_i`` the template's amplitude on axis
    ``i`` over 101 phases; 0 on an axis without one."""
    grid, _, _ = fourier_series(np.asarray(cycle), np.linspace(0.0, 1.0, 101))
    amplitude = np.abs(grid).max(axis=0)
    return np.where(amplitude > 1e-9 * max(amplitude.max(), 1e-300), 1.0 / np.maximum(amplitude, 1e-300) ** 2, 0.0)


class PhaseEstimator:
    """The oscillator (module docstring).

    Parameters
    ----------
    cycle : numpy.ndarray, shape (H + 1, 6), complex
        Fourier coefficients of the template about its mean (row 0 zero), as
        :attr:`pus6.inputs.gait_measured.MeasuredGaitTrajectory.cycle`.
    frequency : float
        Initial frequency ``nu`` (cycles/s), > 0: the normative cadence.
    bandwidth : float
        Natural frequency of the loop (Hz), > 0.
    weights : numpy.ndarray, shape (6,), optional
        The axis weights (1/m^2, 1/rad^2); :func:`template_weights` of ``cycle`` by default.
    """

    def __init__(self, cycle: np.ndarray, frequency: float, bandwidth: float,
                 weights: np.ndarray | None = None) -> None:
        if not (math.isfinite(frequency) and frequency > 0):
            raise ParameterError(f"phase estimator frequency must be > 0 (cycles/s), got {frequency!r}")
        if not (math.isfinite(bandwidth) and bandwidth > 0):
            raise ParameterError(f"phase estimator bandwidth must be > 0 (Hz), got {bandwidth!r}")
        self.cycle = np.asarray(cycle)
        self.weights = template_weights(self.cycle) if weights is None else np.array(weights, dtype=float)
        self.k_phase, self.k_frequency = phase_gains(float(bandwidth))
        self.phase, self.frequency = 0.0, float(frequency)
        #: The template as :func:`pus6.interaction.assistance_kernels.template` takes it: the coefficients'
        #: real and imaginary parts, ``2 pi n`` and ``-(2 pi n)^2``.
        self.series = (np.ascontiguousarray(self.cycle.real), np.ascontiguousarray(self.cycle.imag),
                       *template_frequencies(self.cycle.shape[0]))

    def template(self, phase: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``c``, ``c'`` (per cycle) and ``c''`` (per cycle^2) of the template at ``phase`` (cycles), each (6,)."""
        return template(*self.series, float(phase))

    def update(self, signal: np.ndarray, ramp: float, step: float) -> float:
        """Advance by one sample of ``step`` (s) with the reading ``signal`` (6,) about the mean and the
        template's ramp ``ramp`` (-); returns the phase error ``delta`` (cycles) used."""
        c, c1, _ = self.template(self.phase)
        self.phase, self.frequency, delta = phase_step(
            self.phase, self.frequency, np.asarray(signal, dtype=float), float(ramp), c, c1, self.weights,
            self.k_phase, self.k_frequency, float(step),
        )
        return delta
