"""Actuator force saturation for any controller.

:class:`ForceLimited` wraps a controller and clips its forces to ``|tau_i| <= limit_i``
(N) in both the continuous and the sampled form. The wrapped controller's internal state
evolves as without the limit (no anti-windup): an adaptive estimate keeps integrating while
an actuator is saturated, which is the honest behaviour of the published law; the outputs
report which actuators are saturated.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from . import kernels
from ._validation import axis_gain
from .base import Controller, ControllerOutput

__all__ = ["ForceLimited", "clip_forces"]


def clip_forces(out: ControllerOutput, limit: np.ndarray) -> ControllerOutput:
    """``out`` with ``tau`` clipped to ``[-limit, limit]`` (N) per actuator; keeps the
    unclipped forces in ``tau_unsaturated`` and flags the clipped actuators."""
    raw = out.tau_unsaturated
    tau, clipped = kernels.clip_forces(np.ascontiguousarray(raw, dtype=float), np.ascontiguousarray(limit, dtype=float))
    return dataclasses.replace(out, tau=tau, tau_unsaturated=raw, saturated=clipped > 0.0)


class ForceLimited(Controller):
    """A controller with per-actuator force saturation.

    Parameters
    ----------
    inner : Controller
        The controller to limit (any controller of this package).
    limit : float or array_like, shape (6,)
        Force limit per actuator (N), > 0.
    """

    def __init__(self, inner: Controller, limit: ArrayLike) -> None:
        if not isinstance(inner, Controller):
            raise ParameterError(f"inner must be a pus6.control.Controller, got {type(inner).__name__}")
        self.inner = inner
        self.limit = axis_gain("limit", limit)
        self.nominal = inner.nominal
        self.n_states = inner.n_states

    def initial_state(self) -> np.ndarray:
        return self.inner.initial_state()

    def evaluate(self, t, state, x, x_dot, ref):
        out, dstate = self.inner.evaluate(t, state, x, x_dot, ref)
        return clip_forces(out, self.limit), dstate

    def sample(self, t, state, x, x_dot, ref, h):
        out, nxt = self.inner.sample(t, state, x, x_dot, ref, h)
        return clip_forces(out, self.limit), nxt

    def __repr__(self) -> str:
        return f"ForceLimited({self.inner!r}, limit={self.limit.tolist()})"
