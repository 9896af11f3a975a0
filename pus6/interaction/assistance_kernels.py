"""Compiled kernels of the assistance, the phase estimator and the F/T sensor (numba): the one place of
each per-sample formula of :mod:`.assistance`, :mod:`.phase` and :mod:`.force_sensor`, which their classes
call and the compiled child loop (:mod:`pus6.sim.compiled.child`) calls in the same order.

The formulas are those of the modules' docstrings, written element by element in the order of the
numpy expressions they replace, so that both give the same bits (Python's ``min``/``max`` and ``x**2``
included: :func:`python_clip`, and a libm ``pow`` whose exponent comes in at run time).
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit
from ..model import scalar_ops
from ..model.small_linalg import inner

__all__ = [
    "DAMPING_RATIO", "LOCK_RAMP", "MAX_DELTA", "phase_gains", "MODE_CODES", "assistance_law", "clock_phase", "normative_at_phase", "phase_step", "python_clip", "reference_step", "synchronised_normative",
    "sensor_step", "template",
]

#: ``[assistance] mode`` as the kernels' integer code.
MODE_CODES = {"position": 0, "transparent": 1, "assist-as-needed": 2}
_ASSIST_AS_NEEDED = MODE_CODES["assist-as-needed"]
#: Largest phase correction per sample (cycles) taken from one reading.
MAX_DELTA = 0.25
#: Ramp below which the oscillator runs freely.
LOCK_RAMP = 0.5
#: Damping ratio of the phase-locked loop (:mod:`.phase`).
DAMPING_RATIO = 0.7


@njit
def phase_gains(bandwidth):
    """The oscillator's ``k_phi = 2 zeta omega_n`` (1/s) and ``k_nu = omega_n^2`` (1/s^2) for ``omega_n = 2 pi
    bandwidth`` (Hz) and ``zeta`` :data:`DAMPING_RATIO` (:mod:`.phase`)."""
    omega = 2 * math.pi * bandwidth
    return 2 * DAMPING_RATIO * omega, omega * omega


@njit
def python_clip(value, low, high):
    """``min(high, max(low, value))`` with Python's rules (a NaN ``value`` gives ``low``)."""
    return scalar_ops.minimum(scalar_ops.maximum(value, low), high)  # Python's rules (NaN: low); C generated too


@njit
def sensor_step(previous, first, wrench, noise, std, gain):
    """The F/T reading (N, N m): ``wrench + std noise`` through the low-pass of ``gain`` (-) from the
    ``previous`` reading, or that noisy value itself at the ``first`` sample."""
    noisy = wrench + std * noise
    if first:
        return noisy
    return previous + gain * (noisy - previous)


@njit
def template(even, odd, omegas, curvatures, phase):
    """``c``, ``c'`` and ``c''`` (per cycle, per cycle^2), each (m,), of the Fourier template at ``phase``
    (cycles): :func:`pus6.inputs.gait_data.fourier_series` at one phase. ``even``, ``odd``: the real and
    imaginary parts of the coefficients (H + 1, m); ``omegas``: ``2 pi n``; ``curvatures``: ``-(2 pi n)^2``."""
    m = even.shape[1]
    value, rate, curvature = even[0].copy(), np.zeros(m), np.zeros(m)
    for n in range(1, even.shape[0]):
        angle = omegas[n] * phase
        cos, sin = np.cos(angle), np.sin(angle)  # np: the code generator evaluates them on symbols
        for i in range(m):
            wave = cos * even[n, i] - sin * odd[n, i]
            value[i] += wave
            rate[i] += -omegas[n] * (sin * even[n, i] + cos * odd[n, i])
            curvature[i] += curvatures[n] * wave
    return value, rate, curvature


@njit
def normative_at_phase(mean, r, r1, r2, c, c1, c2, nu, power):
    """The normative pose, rate and acceleration (m, rad; /s; /s^2) at the template values ``c, c', c''``
    under the ramp ``r, r', r''`` at cadence ``nu`` (cycles/s); ``power`` is 2.0 (libm's ``pow(nu, 2)``,
    as Python's ``nu**2``)."""
    x = mean + r * c
    v = r1 * c + r * c1 * nu
    a = r2 * c + 2 * r1 * c1 * nu + r * c2 * nu**power
    return x, v, a


@njit
def phase_step(phase, nu, signal, ramp, c, c1, weights, k_phase, k_frequency, step):
    """The oscillator one sample of ``step`` (s) on (:mod:`.phase`): ``(phase, nu, delta)`` after it, for the
    reading ``signal`` about the mean, the ramp ``ramp`` and the template ``c, c'`` at ``phase``."""
    locked = ramp >= LOCK_RAMP
    slope = ramp * c1
    error = signal - ramp * c
    size = scalar_ops.select(locked, inner(weights * slope, slope), 1.0)  # unlocked: no division by a zero ramp
    delta = scalar_ops.select(locked, python_clip(inner(weights * error, slope) / size, -MAX_DELTA, MAX_DELTA), 0.0)
    return phase + step * (nu + k_phase * delta), nu + step * k_frequency * delta, delta


@njit
def assistance_law(error_scale, harness_stiffness, forgetting, learning, stride_time, gain_max, step):
    """The error weights (1/m, 1/rad), the harness's compliance ``1 / K_h`` (m/N, rad/(N m)) and the ``law`` (6,) of
    :func:`reference_step` from the assistance's parameters: ``1 / error_scale`` on the axes counted
    (``error_scale > 0``), 0 on the others; the number of axes counted (at least 1), ``forgetting``, ``learning``,
    ``stride_time`` (s), ``gain_max`` and the step (s)."""
    weights = np.zeros(6)
    counted = 0.0
    for i in range(6):
        counts = error_scale[i] > 0.0
        weights[i] = scalar_ops.select(counts, 1.0 / scalar_ops.select(counts, error_scale[i], 1.0), 0.0)
        counted = counted + scalar_ops.select(counts, 1.0, 0.0)
    law = np.zeros(6)
    law[0] = scalar_ops.maximum(counted, 1.0)
    law[1], law[2], law[3], law[4], law[5] = forgetting, learning, stride_time, gain_max, step
    return weights, 1.0 / harness_stiffness, law


@njit
def clock_phase(t, stride_time):
    """The robot's gait phase (cycles) and cadence (cycles/s) at ``t`` (s) on the normative clock."""
    return t / stride_time, 1.0 / stride_time


@njit
def synchronised_normative(phase, nu, y_est, mean, r, r1, r2, even, odd, omegas, curvatures, weights, k_phase,
                           k_frequency, square, step):
    """The normative gait at the oscillator's phase, and the oscillator one sample of ``step`` (s) on
    (:meth:`pus6.interaction.Assistance.normative` with ``sync``): ``(x_n, x_n', x_n'', phase, nu)``, the last two
    after the sample. ``phase`` (cycles), ``nu`` (cycles/s): the oscillator's; ``y_est`` the child's pose (m, rad);
    ``mean`` the gait's; ``r, r1, r2`` its ramp now; ``even .. curvatures`` the template (:func:`template`);
    ``weights``, ``k_phase``, ``k_frequency`` the oscillator's (:mod:`.phase`); ``square`` 2.0."""
    c, c1, c2 = template(even, odd, omegas, curvatures, phase)
    x, v, a = normative_at_phase(mean, r, r1, r2, c, c1, c2, nu, square)
    next_phase, next_nu, _ = phase_step(phase, nu, y_est - mean, r, c, c1, weights, k_phase, k_frequency, step)
    return x, v, a, next_phase, next_nu


@njit
def reference_step(mode, gain, x_r, x_r_dot, x_n, x_n_dot, y_est, force, vectors, law):
    """The admittance of the transparent and assist-as-needed modes one sample on (:mod:`.assistance`).

    ``vectors`` (5, 6): ``M_a``, ``D_a``, ``K_f``, ``D_f`` and the error weights; ``law`` (6,): the axes
    counted, ``forgetting``, ``learning``, the stride time (s), ``gain_max`` and the step ``h`` (s).
    Returns ``(x_r, x_r_dot, x_r_ddot, gain)`` after the sample.
    """
    step = law[5]
    push = force
    if mode == _ASSIST_AS_NEEDED:
        error = (y_est - x_n) * vectors[4]
        size = np.sqrt(inner(error, error) / law[0])  # np: the code generator evaluates it on symbols
        rate = (-(1.0 - law[1]) * gain + law[2] * size) / law[3]
        gain = python_clip(gain + step * rate, 0.0, law[4])
        push = push - gain * (vectors[2] * (x_r - x_n) + vectors[3] * (x_r_dot - x_n_dot))
    acceleration = (push - vectors[1] * x_r_dot) / vectors[0]
    x_r_dot = x_r_dot + step * acceleration
    return x_r + step * x_r_dot, x_r_dot, acceleration, gain
