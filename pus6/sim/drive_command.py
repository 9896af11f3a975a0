"""The command the drives take at a sample of either Python loop (:mod:`pus6.sim.simulation`,
:mod:`pus6.sim.child_loop`): the controller's, or after a supervisor's trip that ``[actuation] safe_stop``
stops for, their own stop (:meth:`pus6.hardware.actuation.Drives.command`)."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..control import Controller, ControllerOutput
from ..hardware.actuation import Drives
from ..safety import Supervised

__all__ = ["drives_command"]


def drives_command(
    drives: Drives | None, controller: Controller, t: float, state: np.ndarray, x: np.ndarray, x_dot: np.ndarray,
    out: ControllerOutput,
) -> ControllerOutput:
    """``out`` with the command the drives take at ``t`` (s) as its ``tau`` (N): the controller's, or after a
    supervisor's trip that ``[actuation] safe_stop`` stops for their own (from the true state ``x``, ``x_dot``;
    ``state`` the controller's after the sample)."""
    active, sensor_only = (False, False) if drives is None else drives.actuation.stop_trigger
    if not active:
        return out
    trip = controller.drive_stop_time(state, sensor_only) if isinstance(controller, Supervised) else None
    tau = drives.command(t, trip, x, x_dot, out.tau)
    return out if tau is out.tau else dataclasses.replace(out, tau=tau)
