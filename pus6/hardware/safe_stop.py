"""The drives' own stop at a supervisor's trip: a ramp to rest, then the holding brakes (numba).

The safety supervisor's stop is tracked by the controller on the position reading; where the reading
is wrong (a stuck encoder), that stop can drive the platform anywhere (docs/risk.md: every
stuck-encoder session ended diverged, most of them tripped by the force check that the wrong reading
set off before a sensor check did). With ``[actuation] safe_stop = "always"`` (at every trip) or
``"sensor"`` (at a trip for a sensor fault, reasons ``sensor``, ``encoder``, ``estimator``:
:func:`pus6.safety.supervisor.drive_stop_due`) the drives stop on their own instead, as a servo
drive's *safe stop 1* does (IEC 61800-5-2, SS1: a monitored deceleration, then the brake), with the
slider travel and rate of their own motor feedback (the motor's encoder, which a fault of the
controller's position encoders does not touch):

1. **ramp** (``0 <= e < T``, ``e`` the time since the trip): each drive follows a rate that falls
   linearly from the slider's rate at the trip, ``v0_i``, to rest, ``v_i(e) = v0_i max(0, 1 - e / T)``,
   all sliders together in ``T = max_i |v0_i| / a`` (s) at the deceleration ``a``
   (``stop_deceleration``, m/s^2), and the travel that rate makes, ``p_i(e) = v0_i (u - u^2 / (2 T))``
   with ``u = min(e, T)``: the command is ``K_p (p_i(e) - (d_i - d0_i)) + K_v (v_i(e) - d_dot_i)`` (N,
   :func:`stop_command`), with the stop's stiffness ``K_p`` (``stop_stiffness``) and the speed-limiter
   gain ``K_v``, held over each sample and passed through the drive chain (peak force, current loop)
   as any command;
2. **brake delay** (``T <= e < T + t_b``): the references stay at rest, the drives hold the sliders
   there (a load ``F`` leaves them ``F / K_p`` off) while the spring-applied holding brakes engage
   (``brake_delay`` ``t_b``, s);
3. **held** (``e >= T + t_b``, :func:`brakes_hold`): the brakes clamp the sliders, so the platform stands
   still at the pose it has (its rate set to 0 at that sample; the remaining creep speed, a few mm/s,
   stops within the sample), the drives deliver no force and the brakes react with the slider forces
   that hold the pose against gravity and the external wrench (:func:`holding_forces`, the inverse
   dynamics at rest). Where a slider needs more than its brake's holding force ``brake_force`` (N)
   the brake slips: the run stops with that reason (:func:`slipping_leg`).

Every function here is called, with the same arguments, by both loops (the Python loop through
:class:`pus6.hardware.actuation.Drives`, the compiled one in :mod:`pus6.sim.compiled.loop`), so both
give the same bits.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from ..model import dynamics as _dyn

__all__ = ["MODES", "ramp_time", "stop_command", "brakes_hold", "holding_forces", "slipping_leg"]

#: The values of ``[actuation] safe_stop``: never, at a trip for a sensor fault, at every trip.
MODES = ("off", "sensor", "always")


@njit
def ramp_time(v0, deceleration):
    """The ramp's duration ``T = max_i |v0_i| / a`` (s) from the slider rates at the trip ``v0`` (6,
    m/s) at the deceleration ``a`` (m/s^2); 0 when every slider is at rest."""
    fastest = 0.0
    for i in range(6):
        fastest = max(fastest, abs(v0[i]))
    return fastest / deceleration


@njit
def stop_command(elapsed, v0, travel, d_dot, stiffness, gain, deceleration):
    """The drives' command (N, (6,)) ``elapsed`` (s) after the trip: ``K_p (p_i(e) - travel_i) + K_v (v_i(e)
    - d_dot_i)`` (module docstring) for the slider rates at the trip ``v0``, the sliders' travel since
    then ``travel`` (m) and their rates now ``d_dot`` (m/s), the stop's stiffness ``K_p`` (N/m), the
    speed regulator's gain ``K_v`` (N s/m) and the ramp's deceleration (m/s^2)."""
    duration = ramp_time(v0, deceleration)
    ramped = min(elapsed, duration)
    left = 0.0 if elapsed >= duration else 1.0 - elapsed / duration
    # ``u - u^2 / (2 T)``: ``u (1 - u / (2 T))``, 0 when every slider was at rest (T = 0, u = 0)
    share = 0.0 if duration == 0.0 else ramped * (1.0 - 0.5 * ramped / duration)
    out = np.empty(6)
    for i in range(6):
        out[i] = stiffness * (v0[i] * share - travel[i]) + gain * (v0[i] * left - d_dot[i])
    return out


@njit
def brakes_hold(elapsed, v0, deceleration, delay) -> bool:
    """Whether the holding brakes clamp the sliders ``elapsed`` (s) after the trip: from the end of the
    ramp (:func:`ramp_time` of ``v0``, m/s, at ``deceleration``, m/s^2) plus the brakes' ``delay`` (s) on."""
    return elapsed >= ramp_time(v0, deceleration) + delay


@njit
def holding_forces(x, wrench, packed, exact, scale):
    """The slider forces (N, (6,)) that hold the plant at rest at the pose ``x`` (m, rad) against gravity
    and the external ``wrench`` (N, N m): the inverse dynamics at rest
    (:func:`pus6.model.dynamics.inverse_dynamics`), what the clamped brakes react with."""
    zero = np.zeros(6)
    return _dyn.inverse_dynamics(x, zero, zero, wrench, packed, exact, scale)


@njit
def slipping_leg(forces, brake_force) -> int:
    """The first leg (1-6) whose holding force ``forces`` (N) exceeds its brake's ``brake_force`` (N) in
    magnitude, or 0 when every brake holds (a NaN force slips)."""
    for i in range(6):
        if not abs(forces[i]) <= brake_force[i]:
            return i + 1
    return 0
