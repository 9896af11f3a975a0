"""Stride-to-stride variability of a gait cycle: a seeded, smooth modulation of its phase and amplitudes.

At the nominal stride boundaries ``t_k = k T`` (k = 0, 1, ...) a seeded generator draws a relative
frequency deviation ``delta_k`` and, per pose axis, a relative amplitude deviation ``w_k``, both normal
with standard deviation :data:`DRAW_SCALE` x CV (clipped to ±0.5). Between two boundaries each is
blended by the C2 step ``s(u) = 10u^3 - 15u^4 + 6u^5`` (``u = (t - t_k) / T``)::

    phase rate  phi' = (1 + delta_k + (delta_{k+1} - delta_k) s(u)) / T
    phase       phi  = Phi_k + u (1 + delta_k) + (delta_{k+1} - delta_k) S(u),  S(u) = 5u^4/2 - 3u^5 + u^6
    amplitude   a    = 1 + w_k + (w_{k+1} - w_k) s(u)

``Phi_k`` is the phase (cycles) reached at ``t_k``. A stride as walked (the phase going from one integer
to the next) averages the draws of the two or three boundaries it spans; :data:`DRAW_SCALE` makes the
CV of its duration the stated CV, and adjacent strides are positively correlated, as measured stride
series are (Hausdorff et al. 1999). The per-stride range of an angle then varies with about the stated
amplitude CV. The draws of boundaries ``256 b ... 256 b + 255`` come from
``numpy.random.default_rng([seed, b])``: the modulation is a pure function of time and the seed,
whatever times are asked and in whatever order.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError

__all__ = ["DEFAULT_AMPLITUDE_CV", "DRAW_SCALE", "TIMING_CV_BY_AGE", "StrideVariability", "step_blend", "timing_cv_for"]

#: Stride-time CV by age (years, fraction): SD over mean stride interval of the PhysioNet Gait
#: Maturation Database's 3-5, 6-8 and 10-14 year groups (0.058 / 0.904 s, 0.035 / 0.96 s, 0.027 / 1.059 s;
#: "Statistical analysis of gait maturation in children using nonparametric probability density function
#: modeling", Entropy 15 (2013) 753) at the groups' mid-ages.
TIMING_CV_BY_AGE = ((4.0, 0.064), (7.0, 0.036), (12.0, 0.025))
#: CV of the amplitudes (fraction): an assumption of pus6 (no stride-to-stride amplitude CV of
#: children's pelvis angles was found), to be varied by a study.
DEFAULT_AMPLITUDE_CV = 0.05
#: Boundaries drawn per generator block.
_BLOCK = 256
#: Standard deviation of the draws over the CV: ``1 / sqrt(E[w_0^2 + w_1^2 + w_2^2]) = 1 / sqrt(0.610)``, the
#: weights ``w`` with which a stride starting anywhere between two boundaries averages the three draws it
#: spans, so that the durations of the strides as walked have the stated CV.
DRAW_SCALE = 1.28
#: Largest relative deviation drawn (keeps the phase rate positive).
_CLIP = 0.5


def timing_cv_for(age: float | None) -> float:
    """Stride-time CV (fraction) at ``age`` years: linear in :data:`TIMING_CV_BY_AGE`, flat beyond its
    ends; the 6-8 year value without an age."""
    if age is None:
        return TIMING_CV_BY_AGE[1][1]
    ages, cvs = zip(*TIMING_CV_BY_AGE)
    return float(np.interp(age, ages, cvs))


def step_blend(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``S(u)`` (the integral of s), ``s(u)``, ``s'(u)``, ``s''(u)``."""
    return (
        u**4 * (2.5 - 3 * u + u**2),
        u**3 * (10 - 15 * u + 6 * u**2),
        30 * u**2 * (1 - u) ** 2,
        60 * u * (1 - u) * (1 - 2 * u),
    )


class StrideVariability:
    """Seeded stride-to-stride variability of a cycle of period ``stride_time`` (module docstring).

    Parameters
    ----------
    stride_time : float
        Nominal stride time ``T`` (s), > 0.
    timing_cv, amplitude_cv : float
        Stride-time and amplitude CVs (fractions) in ``[0, 0.2]``.
    seed : int
        Seed (>= 0) of the draws.

    Raises
    ------
    InputError
        For a CV outside ``[0, 0.2]``, a stride time not > 0 or a seed that is not an integer >= 0.
    """

    def __init__(self, stride_time: float, timing_cv: float, amplitude_cv: float, seed: int = 0) -> None:
        for name, value in (("timing_cv", timing_cv), ("amplitude_cv", amplitude_cv)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 0.2:
                raise InputError(f"gait variability {name} must be a fraction in [0, 0.2], got {value!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"gait variability seed must be an integer >= 0, got {seed!r}")
        if not (math.isfinite(stride_time) and stride_time > 0):
            raise InputError(f"gait stride_time must be a finite number > 0, got {stride_time!r}")
        self.stride_time, self.timing_cv, self.amplitude_cv = float(stride_time), float(timing_cv), float(amplitude_cv)
        self.seed = int(seed)
        self._delta = np.zeros(0)  # frequency deviation at each boundary drawn so far
        self._width = np.zeros((0, 6))  # amplitude deviation per axis at each boundary
        self._start = np.zeros(0)  # phase Phi_k (cycles) at each boundary

    def __repr__(self) -> str:
        return (f"StrideVariability(stride_time={self.stride_time:g} s, timing_cv={self.timing_cv:g}, "
                f"amplitude_cv={self.amplitude_cv:g}, seed={self.seed})")

    def _boundaries(self, last: int) -> None:
        """Draw the boundaries up to index ``last`` (inclusive) if not drawn yet."""
        scale = DRAW_SCALE * np.array([self.timing_cv] + 6 * [self.amplitude_cv])
        while self._delta.size <= last:
            draws = np.random.default_rng([self.seed, self._delta.size // _BLOCK]).standard_normal((_BLOCK, 7))
            deviations = np.clip(scale * draws, -_CLIP, _CLIP)
            self._delta = np.concatenate([self._delta, deviations[:, 0]])
            self._width = np.concatenate([self._width, deviations[:, 1:]])
            gained = 1 + (self._delta[:-1] + self._delta[1:]) / 2  # cycles from one boundary to the next
            self._start = np.concatenate([[0.0], np.cumsum(gained)])

    def _locate(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Interval index ``k`` and ``u`` in [0, 1) of each time (s, >= 0)."""
        times = np.asarray(times, dtype=float)
        if times.size and not (np.isfinite(times).all() and times.min() >= 0):
            raise InputError("gait variability is defined for finite times >= 0")
        scaled = times / self.stride_time
        index = np.floor(scaled).astype(np.int64)
        self._boundaries(int(index.max()) + 1 if index.size else 0)
        return index, scaled - index

    def phase(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cycle phase ``phi`` (cycles), ``phi'`` (1/s) and ``phi''`` (1/s^2) at ``times`` (s)."""
        k, u = self._locate(times)
        big, small, slope, _ = step_blend(u)
        now, later = self._delta[k], self._delta[k + 1]
        T = self.stride_time
        phi = self._start[k] + u * (1 + now) + (later - now) * big
        return phi, (1 + now + (later - now) * small) / T, (later - now) * slope / T**2

    def amplitude(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Amplitude factor per axis ``a`` (-), ``a'`` (1/s), ``a''`` (1/s^2) at ``times`` (s), shape (N, 6)."""
        k, u = self._locate(times)
        _, small, slope, curve = (v[:, None] for v in step_blend(u))
        now, later = self._width[k], self._width[k + 1]
        T = self.stride_time
        return 1 + now + (later - now) * small, (later - now) * slope / T, (later - now) * curve / T**2
