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
   from the slider's rate at the trip, ``v0_i``, to rest, ``v_i(e) = v0_i r(e)``, and the travel that rate
   makes, ``p_i(e) = v0_i q(e)``, all sliders together. The fraction ``r`` falls from 1 to 0 with its
   deceleration rising and falling at the jerk ``j`` (``stop_jerk``, m/s^3) and at most ``a``
   (``stop_deceleration``, m/s^2) on the fastest slider (speed ``V = max_i |v0_i|``): a deceleration
   ``a_p = min(a, sqrt(V j))`` reached in ``t_1 = a_p / j``, held, and released in ``t_1``, so
   ``T = V / a_p + t_1`` (:func:`ramp_time`, :func:`ramp_shares`). The command is
   ``f0_i + K_p (p_i(e) - (d_i - d0_i)) + K_v (v_i(e) - d_dot_i)`` (N, :func:`stop_command`): ``f0`` the
   force the current loop delivered at the trip (the speed regulator's integrator starts from it, a
   bumpless hand-over: the drives' force does not jump at the trip), the stop's stiffness ``K_p``
   (``stop_stiffness``) and the speed-limiter gain ``K_v``; held over each sample and passed through the
   drive chain (peak force, current loop) as any command;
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

__all__ = ["MODES", "ramp_time", "ramp_shares", "stop_command", "brakes_hold", "holding_forces", "slipping_leg"]

#: The values of ``[actuation] safe_stop``: never, at a trip for a sensor fault, at every trip.
MODES = ("off", "sensor", "always")


@njit
def _ramp_profile(v0, deceleration, jerk):
    """``(V, a_p, t_1, T)`` of the ramp (module docstring): the fastest slider's rate at the trip (m/s), the
    peak deceleration (m/s^2), the time it takes to reach it and the ramp's duration (s), from the slider
    rates ``v0`` (6, m/s), the deceleration ``a`` (m/s^2) and the jerk ``j`` (m/s^3); zeros when every slider
    is at rest."""
    fastest = 0.0
    for i in range(6):
        fastest = max(fastest, abs(v0[i]))
    if fastest == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    peak = min(deceleration, np.sqrt(fastest * jerk))
    rise = peak / jerk
    return fastest, peak, rise, fastest / peak + rise


@njit
def ramp_time(v0, deceleration, jerk):
    """The ramp's duration ``T = V / a_p + a_p / j`` (s, module docstring) from the slider rates at the trip
    ``v0`` (6, m/s) at the deceleration ``a`` (m/s^2) and the jerk ``j`` (m/s^3); 0 when every slider is at
    rest."""
    return _ramp_profile(v0, deceleration, jerk)[3]


@njit
def ramp_shares(elapsed, v0, deceleration, jerk):
    """``(r, q)``: the share of the rate at the trip left ``elapsed`` (s) after it, ``r(e)`` (-), and the
    travel the ramp made per unit of that rate, ``q(e)`` (s), so that slider ``i`` is at ``v0_i r`` and
    ``v0_i q`` (module docstring; ``v0`` (6, m/s), ``deceleration`` m/s^2, ``jerk`` m/s^3). ``(0, 0)`` when
    every slider is at rest; ``(0, T / 2)`` from the end of the ramp on."""
    fastest, peak, rise, duration = _ramp_profile(v0, deceleration, jerk)
    if fastest == 0.0:
        return 0.0, 0.0
    e = min(max(elapsed, 0.0), duration)
    if e <= rise:  # the deceleration rises: speed V - j e^2 / 2
        return 1.0 - jerk * e * e / (2.0 * fastest), e - jerk * e * e * e / (6.0 * fastest)
    if e < duration - rise:  # held at a_p
        u = e - rise
        first = rise - jerk * rise * rise * rise / (6.0 * fastest)
        return (1.0 - (0.5 * peak * rise + peak * u) / fastest,
                first + (1.0 - 0.5 * peak * rise / fastest) * u - 0.5 * peak * u * u / fastest)
    left = duration - e  # released: speed j (T - e)^2 / 2, the profile point-symmetric about (T / 2, V / 2)
    return jerk * left * left / (2.0 * fastest), 0.5 * duration - jerk * left * left * left / (6.0 * fastest)


@njit
def stop_command(elapsed, v0, travel, d_dot, preload, stiffness, gain, deceleration, jerk):
    """The drives' command (N, (6,)) ``elapsed`` (s) after the trip: ``f0_i + K_p (p_i(e) - travel_i) + K_v
    (v_i(e) - d_dot_i)`` (module docstring) for the slider rates at the trip ``v0``, the sliders' travel since
    then ``travel`` (m) and their rates now ``d_dot`` (m/s), the force the current loop delivered at the
    trip ``preload`` (N), the stop's stiffness ``K_p`` (N/m), the speed regulator's gain ``K_v`` (N s/m)
    and the ramp's deceleration (m/s^2) and jerk (m/s^3)."""
    left, share = ramp_shares(elapsed, v0, deceleration, jerk)
    out = np.empty(6)
    for i in range(6):
        out[i] = preload[i] + stiffness * (v0[i] * share - travel[i]) + gain * (v0[i] * left - d_dot[i])
    return out


@njit
def brakes_hold(elapsed, v0, deceleration, jerk, delay) -> bool:
    """Whether the holding brakes clamp the sliders ``elapsed`` (s) after the trip: from the end of the
    ramp (:func:`ramp_time` of ``v0``, m/s, at ``deceleration``, m/s^2, and ``jerk``, m/s^3) plus the
    brakes' ``delay`` (s) on."""
    return elapsed >= ramp_time(v0, deceleration, jerk) + delay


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
