"""Metrics of the drives of a run with actuation (:mod:`pus6.hardware.actuation`).

:func:`actuation_metrics` reduces the :data:`~pus6.hardware.actuation.ACTUATION_SIGNALS` of a
:class:`~pus6.sim.simulation.SimulationResult` to a flat, JSON-ready dict (merged into
``metrics.json`` by :func:`pus6.results.run_metrics`); empty for a run with ideal actuators.
Over the ``N`` recorded samples ``k`` and the actuators ``i``:

``drive_force_limit_N``
    The drives' peak force per actuator (N); ``null`` entries for none.
``drive_saturated_fraction``, ``drive_saturated_fraction_per_actuator``
    Fraction of the samples (0..1) in which the command of at least one actuator (of
    actuator ``i``) exceeded its drive's peak force, ``|tau_ki| > F_max,i``: the drive clipped it.
``max_abs_applied_force_N``
    ``max |tau_applied_ki|`` (N): the largest force a drive put on its slider.
``speed_limit_m_s``
    The speed limit per actuator (m/s); ``null`` entries for none.
``speed_limited_fraction``, ``speed_limited_fraction_per_actuator``
    Fraction of the samples in which the speed limiter reduced the drive force of at least one
    actuator (of actuator ``i``).
``max_slider_speed_m_s``, ``max_slider_speed_excess_m_s``
    ``max |d_dot_ki|`` (m/s) from the exact slider velocities ``J(x) x_dot``, and
    ``max (|d_dot_ki| - v_max,i)`` over the actuators with a limit (m/s; negative: the limit
    was never reached; ``null`` without a limit).
``friction_force_rms_N``, ``friction_force_peak_N``, ``friction_force_rms_per_actuator_N``
    ``sqrt(mean F_fric^2)`` over samples and actuators (over samples per actuator) and
    ``max |F_fric|`` (N).
``friction_energy_J``, ``friction_energy_per_actuator_J``
    Energy the rail friction dissipated over the run (J), integrated with the plant (RK4 state),
    not from the samples.
``actuator_work_J``
    Work of the drive forces on the sliders over the run (J), summed over the actuators.
``safe_stop``
    The drives' own stop at a supervisor's trip, ``[actuation] safe_stop`` (``"off"``, ``"sensor"``,
    ``"always"``; :mod:`pus6.hardware.safe_stop`).
``drive_stop_time_s``, ``brakes_hold_time_s``
    When the drives' own stop began (the time of the supervisor's trip it stops for, s) and the first
    sample from which the brakes held the pose (s, by the stop's own rule,
    :func:`~pus6.hardware.safe_stop.brakes_hold`, on the slider rates recorded at the trip); ``null`` when it
    did not begin, or the run ended before the brakes held.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..hardware.actuation import Actuation
from ..hardware.safe_stop import brakes_hold
from ..safety.supervisor import SENSOR_FAULT_NAMES
from ..sim.simulation import SimulationResult

__all__ = ["actuation_metrics", "effective_force_limit"]


def effective_force_limit(controller_limit: ArrayLike | None, actuation: Actuation | None) -> np.ndarray | None:
    """The force limit per actuator (N) that binds: the smaller of the controller's own
    (``[controller] force_limit``) and the drives' peak force; None when neither is finite."""
    limits = [np.broadcast_to(np.asarray(controller_limit, dtype=float), (6,))] if controller_limit is not None else []
    if actuation is not None and np.isfinite(actuation.force_limit).any():
        limits.append(actuation.force_limit)
    return np.minimum.reduce(limits) if limits else None


def _limits(values: np.ndarray) -> list[float | None]:
    return [float(v) if np.isfinite(v) else None for v in values]


def _drive_stop_times(result: SimulationResult, actuation: Actuation) -> dict[str, float | None]:
    """``drive_stop_time_s`` and ``brakes_hold_time_s`` (module docstring) of ``result``."""
    event, (active, sensor_only) = result.supervisor_event, actuation.stop_trigger
    trip = np.flatnonzero(result.time == event.time) if event is not None else np.zeros(0, dtype=int)
    if not active or trip.size == 0 or (sensor_only and event.reason not in SENSOR_FAULT_NAMES):
        return {"drive_stop_time_s": None, "brakes_hold_time_s": None}
    v0 = result.signals["d_dot"][trip[0]]
    held = next((float(t) for t in result.time[trip[0] + 1 :]
                 if brakes_hold(float(t) - event.time, v0, actuation.stop_deceleration, actuation.stop_jerk,
                                 actuation.brake_delay)), None)
    return {"drive_stop_time_s": float(event.time), "brakes_hold_time_s": held}


def actuation_metrics(result: SimulationResult, actuation: Actuation | None) -> dict[str, Any]:
    """The metrics of the module docstring; ``{}`` when the run had no actuation.

    Parameters
    ----------
    result : SimulationResult
        The run (uses ``tau`` and the actuation signals).
    actuation : Actuation or None
        The drives the run used.
    """
    if actuation is None or "tau_applied" not in result.signals:
        return {}
    signals = result.signals
    n = result.time.size
    out: dict[str, Any] = {
        "drive_force_limit_N": _limits(actuation.force_limit),
        "speed_limit_m_s": _limits(actuation.speed_limit),
        "safe_stop": actuation.safe_stop,
        **_drive_stop_times(result, actuation),
    }
    if n == 0:
        keys = (
            "drive_saturated_fraction", "drive_saturated_fraction_per_actuator", "max_abs_applied_force_N",
            "speed_limited_fraction", "speed_limited_fraction_per_actuator", "max_slider_speed_m_s",
            "max_slider_speed_excess_m_s", "friction_force_rms_N", "friction_force_peak_N",
            "friction_force_rms_per_actuator_N", "friction_energy_J", "friction_energy_per_actuator_J",
            "actuator_work_J",
        )
        return {**out, **dict.fromkeys(keys)}
    saturated = np.abs(signals["tau"]) > actuation.force_limit
    limited = signals["speed_limited"] > 0.5
    speed = np.abs(signals["d_dot"])
    friction = signals["friction"]
    with_limit = np.isfinite(actuation.speed_limit)
    excess = (speed[:, with_limit] - actuation.speed_limit[with_limit]).max() if with_limit.any() else None
    out.update(
        {
            "drive_saturated_fraction": float(saturated.any(axis=1).mean()),
            "drive_saturated_fraction_per_actuator": saturated.mean(axis=0).tolist(),
            "max_abs_applied_force_N": float(np.abs(signals["tau_applied"]).max()),
            "speed_limited_fraction": float(limited.any(axis=1).mean()),
            "speed_limited_fraction_per_actuator": limited.mean(axis=0).tolist(),
            "max_slider_speed_m_s": float(speed.max()),
            "max_slider_speed_excess_m_s": None if excess is None else float(excess),
            "friction_force_rms_N": float(np.sqrt(np.mean(friction**2))),
            "friction_force_peak_N": float(np.abs(friction).max()),
            "friction_force_rms_per_actuator_N": np.sqrt(np.mean(friction**2, axis=0)).tolist(),
            "friction_energy_J": float(signals["friction_loss"][-1].sum()),
            "friction_energy_per_actuator_J": signals["friction_loss"][-1].tolist(),
            "actuator_work_J": float(signals["actuator_work"][-1].sum()),
        }
    )
    return out
