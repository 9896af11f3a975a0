"""A change of cadence: the clock of a gait whose stride frequency changes once (docs/assistance.md).

Before ``time`` the phase runs at ``1 / T``; from ``time`` on its rate blends to ``factor / T`` over
``blend`` seconds with the C2 step ``s(u) = 10u^3 - 15u^4 + 6u^5`` (``u = (t - time) / blend``)::

    phi' = (1 + (factor - 1) s(u)) / T
    phi  = t / T + (factor - 1) (blend S(u) + max(0, t - time - blend)) / T,   S(u) = 5u^4/2 - 3u^5 + u^6

It is a clock in the sense of :class:`~pus6.inputs.gait_variability.StrideVariability` (the same
``phase`` and ``amplitude`` methods), which :class:`~pus6.inputs.gait_measured.MeasuredGaitTrajectory`
takes as its ``variability``; the amplitudes stay as they are.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .gait_variability import step_blend

__all__ = ["CadenceChange"]


class CadenceChange:
    """The clock of a cadence change (module docstring).

    Parameters
    ----------
    stride_time : float
        Stride time ``T`` before the change (s), > 0.
    time : float
        When the change starts (s), >= 0.
    factor : float
        Cadence after over cadence before (-), in [0.5, 2].
    blend : float
        Duration of the change (s), > 0; default one stride.
    """

    def __init__(self, stride_time: float, time: float, factor: float, blend: float | None = None) -> None:
        blend = stride_time if blend is None else blend
        checks = (("stride_time", stride_time, stride_time > 0), ("time", time, time >= 0),
                  ("factor", factor, 0.5 <= factor <= 2.0), ("blend", blend, blend > 0))
        for name, value, ok in checks:
            if not (math.isfinite(value) and ok):
                raise InputError(f"cadence change {name} is out of range: {value!r}")
        self.stride_time, self.time, self.factor, self.blend = float(stride_time), float(time), float(factor), float(blend)

    def __repr__(self) -> str:
        return (f"CadenceChange(stride_time={self.stride_time:g} s, time={self.time:g} s, factor={self.factor:g}, "
                f"blend={self.blend:g} s)")

    def phase(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cycle phase ``phi`` (cycles), ``phi'`` (1/s) and ``phi''`` (1/s^2) at ``times`` (s)."""
        times = np.asarray(times, dtype=float)
        since = np.maximum(times - self.time, 0.0)
        u = np.minimum(since / self.blend, 1.0)
        big, small, slope, _ = step_blend(u)
        extra = self.factor - 1.0
        T = self.stride_time
        phi = times / T + extra * (self.blend * big + np.maximum(since - self.blend, 0.0)) / T
        inside = (since > 0) & (since < self.blend)
        return phi, (1 + extra * small) / T, np.where(inside, extra * slope / (self.blend * T), 0.0)

    def amplitude(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Amplitude factors ``1``, ``0``, ``0`` at ``times``, shape (N, 6)."""
        n = np.asarray(times, dtype=float).size
        return np.ones((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
