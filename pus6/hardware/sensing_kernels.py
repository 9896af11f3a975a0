"""The numerical core of the sensing chain, generic over the scalar type.

Plain arithmetic on 6-vectors (no numpy function, no branch on a computed value), so that
numba compiles it for :mod:`pus6.hardware.sensing` and :mod:`pus6.codegen` evaluates the very
same functions on symbolic scalars for the native controller FMU (``controller_generated.c``).

* :func:`fk_newton_step`: one step of the Newton iteration on the inverse kinematics that
  :func:`pus6.model.kinematics.forward_kinematics_newton` (and so :meth:`pus6.Mechanism.forward_kinematics`
  from a guess) runs; a loop over it with the same exits stops at the same iterate
  (:func:`fk_newton`, ``tests/test_sensing.py``).
* :func:`filter_gain` and :func:`rate_filter_step`: the filtered backward difference that
  estimates the pose rate (docs/sensing.md).
* :func:`quantise`: an encoder reading rounded to whole counts (the encoders run in the FMUs'
  master, not in an FMU, so it is compiled by numba only: :class:`pus6.hardware.sensing.Encoders`
  and the compiled loop, :mod:`pus6.sim.compiled.stages`).
* :func:`faulty_reading`: a stuck encoder and a jump of counts (docs/sensing.md, "Faults"), on
  the rounded reading, for both loops in the same way.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit
from ..model import kinematics as _kin
from ..model import scalar_ops
from ..model.small_linalg import solve

__all__ = ["fk_newton_step", "fk_newton", "filter_gain", "rate_filter_step", "quantise", "faulty_reading", "has_faults", "NO_FAULTS"]

#: The fault arguments of :func:`faulty_reading` of encoders without faults (no leg: -1).
NO_FAULTS = (-1, 0, -1, 0, 0.0)


@njit
def fk_newton_step(x, d, packed):
    """One Newton step on ``IK(x) = d`` and the residual at ``x``.

    Parameters
    ----------
    x : numpy.ndarray, shape (6,)
        Current iterate (m, rad).
    d : numpy.ndarray, shape (6,)
        Slider positions (m).
    packed : numpy.ndarray
        :func:`pus6.model.kinematics.pack_parameters`.

    Returns
    -------
    x_next : numpy.ndarray, shape (6,)
        ``x - J(x)^-1 (IK(x) - d)`` (the rate Jacobian of the exact map, as the library's
        Newton iteration uses).
    residual : float
        ``max |IK(x) - d|`` at ``x`` (m); NaN when a leg cannot reach ``x`` (any element of
        the error not finite).
    """
    error = _kin.slider_positions(x, packed) - d
    residual = abs(error[0])
    total = error[0]
    for i in range(1, 6):
        residual = scalar_ops.maximum(abs(error[i]), residual)
        total = total + error[i]
    residual = residual + (total - total)  # NaN if an element is not finite, else exactly residual
    return x - solve(_kin.jacobian(x, packed, True), error), residual


@njit
def fk_newton(d, guess, packed, tol, max_iter):
    """:func:`fk_newton_step` repeated with the exits of
    :func:`pus6.model.kinematics.forward_kinematics_newton`: the first iterate whose residual is at
    most ``tol`` (m), or not finite, or the iterate after ``max_iter`` steps.

    Returns
    -------
    x : numpy.ndarray, shape (6,)
    iterations : int
    residual : float
        At ``x`` (m); NaN if an iterate left the workspace.
    """
    x = guess.copy()
    residual = np.inf
    for it in range(max_iter + 1):
        x_next, residual = fk_newton_step(x, d, packed)
        if not math.isfinite(residual) or residual <= tol or it == max_iter:
            return x, it, residual
        x = x_next
    return x, max_iter, residual


@njit
def filter_gain(cutoff, h):
    """Gain ``g = h / (tau + h)``, ``tau = 1 / (2 pi cutoff)``, of the rate filter: the
    backward-Euler discretisation of the first-order low-pass ``1 / (tau s + 1)``.

    Parameters
    ----------
    cutoff : float
        Corner frequency (Hz) of the low-pass, finite and positive.
    h : float
        Sampling period (s).
    """
    wh = 2.0 * math.pi * cutoff * h
    return wh / (1.0 + wh)


@njit
def rate_filter_step(x, x_prev, rate_prev, gain, h):
    """The filtered backward difference: ``v_k = v_(k-1) + g ((x_k - x_(k-1)) / h - v_(k-1))``.

    Parameters
    ----------
    x, x_prev : numpy.ndarray, shape (6,)
        Measured pose now and one sample earlier (m, rad).
    rate_prev : numpy.ndarray, shape (6,)
        Previous estimate (m/s, rad/s).
    gain : float
        :func:`filter_gain`.
    h : float
        Sampling period (s).

    Returns
    -------
    numpy.ndarray, shape (6,)
        The rate estimate (m/s, rad/s).
    """
    return rate_prev + gain * ((x - x_prev) / h - rate_prev)


@njit
def quantise(d, resolution):
    """Slider positions ``d`` (m, any shape) rounded to the nearest count of ``resolution`` (m),
    halves up: ``floor(d / resolution + 1/2) resolution``; a copy of ``d`` for ``resolution = 0``."""
    if resolution == 0.0:
        return d.copy()
    return np.floor(d / resolution + 0.5) * resolution


@njit
def has_faults(faults) -> bool:
    """Whether the ``faults`` of :func:`faulty_reading` set a stuck encoder or a jump (a leg that is not -1)."""
    return faults[0] >= 0 or faults[2] >= 0


@njit
def faulty_reading(reading, previous, k, faults):
    """The reading of sample ``k`` with the encoders' faults: a jump of counts, then a stuck encoder.

    Parameters
    ----------
    reading : numpy.ndarray, shape (6,)
        The reading of sample ``k`` (m): true positions, noise, rounded to counts.
    previous : numpy.ndarray, shape (6,)
        The (faulty) reading of sample ``k - 1`` (m); not used at the stuck sample or before it.
    k : int
        The sample (0 at ``t = 0``).
    faults : tuple
        ``(stuck_leg, stuck_sample, jump_leg, jump_sample, jump_step)``: the 0-based leg whose
        encoder gives, after sample ``stuck_sample``, the reading it gave there (-1: none); the
        0-based leg whose reading is off by ``jump_step`` (m, a whole number of counts) from sample
        ``jump_sample`` on (-1: none). :data:`NO_FAULTS` for none.

    Returns
    -------
    numpy.ndarray, shape (6,)
        The reading the controller gets (m); a copy of ``reading`` where no fault acts.
    """
    stuck_leg, stuck_sample, jump_leg, jump_sample, jump_step = faults
    out = reading.copy()
    if jump_leg >= 0 and k >= jump_sample:
        out[jump_leg] = out[jump_leg] + jump_step
    if stuck_leg >= 0 and k > stuck_sample:
        out[stuck_leg] = previous[stuck_leg]
    return out
