"""Compiled kernels of the safety supervisor, generic over the scalar type.

:class:`pus6.safety.Supervised` validates its inputs and calls these functions; the native
controller FMU's C code is generated from the same functions by :mod:`pus6.codegen` (every
choice on a computed value goes through :mod:`pus6.model.scalar_ops`, never an ``if``). Limits
arrive as float arrays of the six pose axes (or legs, or actuators).

The supervisor's memory is one float vector, the *status* (layout :data:`STATUS_SIZE`,
indices ``ST_*``): whether and why it tripped, when, the state it tripped from and the
forces of the previous sample. It is latched: once tripped it stays tripped.

The stopping profile (docs/safety.md) is *synchronised*: from the pose ``x0`` and rate
``v0`` at the trip every axis follows

    v(t) = v0 p(u),   p(u) = 1 - 3 u^2 + 2 u^3,   u = min(t / T, 1),

so the reference moves along the straight line ``x0 + v0 s`` in pose space and all axes come
to rest together at ``T``. ``p`` has zero slope at both ends (the reference acceleration is 0
at the trip and at rest, continuous in between); its steepest slope is ``1.5`` at ``u = 1/2``,
so ``T = 1.5 max_i |v0_i| / a_i`` keeps every axis within its deceleration ``a_i``, and the
pose comes to rest at ``x0 + v0 T / 2``.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from ..model import scalar_ops

__all__ = [
    "STATUS_SIZE",
    "ST_TRIPPED",
    "ST_REASON",
    "ST_INDEX",
    "ST_VALUE",
    "ST_TIME",
    "ST_DURATION",
    "ST_POSE",
    "ST_RATE",
    "ST_FORCE",
    "REASON_NONE",
    "REASON_ESTOP",
    "REASON_WORKSPACE",
    "REASON_STROKE",
    "REASON_RATE",
    "REASON_FORCE",
    "REASON_CONDITION",
    "PEAK_SLOPE",
    "MIN_STOP_TIME",
    "stopping_time",
    "stopping_reference",
    "lookahead_stop",
    "supervise",
    "supervisor_outputs",
    "MODE_OFF",
    "MODE_MONITORING",
    "MODE_BRAKING",
    "MODE_HOLDING",
]

#: Status layout: tripped (0/1), reason code, index (1-based axis, leg or actuator; 0 if none),
#: the offending value, trip time (s), stopping time ``T`` (s), trip pose (6), trip rate (6),
#: the forces of the previous sample (6, N).
ST_TRIPPED, ST_REASON, ST_INDEX, ST_VALUE, ST_TIME, ST_DURATION = 0, 1, 2, 3, 4, 5
ST_POSE, ST_RATE, ST_FORCE = 6, 12, 18
STATUS_SIZE = 24

#: Reason codes, in order of priority (the lowest violated code is reported).
REASON_NONE = 0
REASON_ESTOP = 1
REASON_WORKSPACE = 2
REASON_STROKE = 3
REASON_RATE = 4
REASON_FORCE = 5
REASON_CONDITION = 6

#: Supervisor states of :func:`supervisor_outputs`: off (no supervisor), monitoring (not
#: tripped), braking (tripped, the stop under way), holding (the stop ended; holding the pose).
MODE_OFF, MODE_MONITORING, MODE_BRAKING, MODE_HOLDING = 0, 1, 2, 3

#: Steepest slope of the velocity shape ``p(u) = 1 - 3u^2 + 2u^3`` (at ``u = 1/2``).
PEAK_SLOPE = 1.5
#: Shortest stopping time (s): a platform at rest "stops" in this time (avoids 0 / 0).
MIN_STOP_TIME = 1e-9


@njit
def stopping_time(v0, deceleration):
    """``T = max(1.5 max_i |v0_i| / a_i, MIN_STOP_TIME)`` (s) for the rate ``v0`` (6,) and the
    deceleration limits ``a`` (6,) (m/s^2, rad/s^2)."""
    duration = MIN_STOP_TIME
    for i in range(6):
        duration = scalar_ops.maximum(duration, PEAK_SLOPE * abs(v0[i]) / deceleration[i])
    return duration


@njit
def stopping_reference(elapsed, x0, v0, duration):
    """The stopping reference ``elapsed`` seconds after the trip (see the module docstring).

    Parameters
    ----------
    elapsed : float
        Time since the trip (s), >= 0.
    x0, v0 : numpy.ndarray, shape (6,)
        Pose (m, rad) and rate (m/s, rad/s) at the trip.
    duration : float
        Stopping time ``T`` (s, :func:`stopping_time`).

    Returns
    -------
    x_d, x_d_dot, x_d_ddot : numpy.ndarray, shape (6,)
        Pose, rate and acceleration of the reference; ``x0 + v0 T / 2``, 0, 0 from ``T`` on.
    """
    u = scalar_ops.minimum(scalar_ops.maximum(elapsed / duration, 0.0), 1.0)
    distance = duration * (u + u * u * u * (0.5 * u - 1.0))  # T (u - u^3 + u^4 / 2)
    speed = 1.0 + u * u * (2.0 * u - 3.0)  # 1 - 3 u^2 + 2 u^3
    slope = 6.0 * u * (u - 1.0) / duration  # dp/dt
    x_d = np.empty(6)
    x_d_dot = np.empty(6)
    x_d_ddot = np.empty(6)
    for i in range(6):
        x_d[i] = x0[i] + v0[i] * distance
        x_d_dot[i] = v0[i] * speed
        x_d_ddot[i] = v0[i] * slope
    return x_d, x_d_dot, x_d_ddot


@njit
def lookahead_stop(x, x_dot, x_d_ddot, h, deceleration):
    """Where the platform would come to rest if the supervisor tripped at the *next* sample.

    The state one sample ``h`` (s) ahead is predicted under the reference acceleration
    ``x_d_ddot`` (the controller tracks it): ``x+ = x + h x_dot + h^2/2 x_d_ddot``,
    ``v+ = x_dot + h x_d_ddot``; the stop from there ends at ``x+ + v+ T(v+) / 2``.

    Returns
    -------
    x_next : numpy.ndarray, shape (6,)
        Predicted pose at the next sample (m, rad).
    x_stop : numpy.ndarray, shape (6,)
        Its stopping pose (m, rad).
    """
    x_next = np.empty(6)
    v_next = np.empty(6)
    for i in range(6):
        x_next[i] = x[i] + h * x_dot[i] + 0.5 * h * h * x_d_ddot[i]
        v_next[i] = x_dot[i] + h * x_d_ddot[i]
    half = 0.5 * stopping_time(v_next, deceleration)
    x_stop = np.empty(6)
    for i in range(6):
        x_stop[i] = x_next[i] + half * v_next[i]
    return x_next, x_stop


@njit
def _outside(value, lower, upper):
    """1.0 unless ``lower <= value <= upper`` (NaN is outside), else 0.0."""
    return scalar_ops.select(scalar_ops.both(lower <= value, value <= upper), 0.0, 1.0)


@njit
def _first(flag, index, value, found, found_index, found_value):
    """Keep the first violation of a scan: ``(found, index, value)`` after one more candidate."""
    new = scalar_ops.both(flag > 0.5, found < 0.5)
    return (
        scalar_ops.maximum(found, flag),
        scalar_ops.select(new, index, found_index),
        scalar_ops.select(new, value, found_value),
    )


@njit
def supervise(
    status, t, x, x_dot, x_d, x_d_dot, x_d_ddot, estop, x_next, x_stop, d_now, d_stop, kappa_now, kappa_stop,
    pose_min, pose_max, pose_margin, rate_max, force_max, stroke_min, stroke_max, stroke_margin, condition_max,
    deceleration,
):
    """One sample of the supervisor: check the limits, latch a trip, choose the reference.

    Parameters
    ----------
    status : numpy.ndarray, shape (STATUS_SIZE,)
        The status after the previous sample (zeros at the start).
    t : float
        Sample time (s).
    x, x_dot : numpy.ndarray, shape (6,)
        Measured pose (m, rad) and rate (m/s, rad/s).
    x_d, x_d_dot, x_d_ddot : numpy.ndarray, shape (6,)
        The reference the wrapped controller would track (m, rad; /s; /s^2).
    estop : float
        E-stop input: pressed when > 0.5.
    x_next, x_stop : numpy.ndarray, shape (6,)
        :func:`lookahead_stop` (m, rad).
    d_now, d_stop : numpy.ndarray, shape (6,)
        Slider positions (m) at ``x`` and at ``x_stop`` (NaN where a leg cannot reach).
    kappa_now, kappa_stop : float
        Homogenised condition numbers (-) at ``x`` and ``x_stop`` (NaN if unreachable).
    pose_min, pose_max, pose_margin : numpy.ndarray, shape (6,)
        Workspace box (m, rad; infinite = no bound) and the allowance kept inside it.
    rate_max : numpy.ndarray, shape (6,)
        Largest ``|x_dot_i|`` (m/s, rad/s).
    force_max : numpy.ndarray, shape (6,)
        Largest ``|tau_i|`` of the previous sample's demand (N).
    stroke_min, stroke_max, stroke_margin : float
        Slider stroke (m) and the allowance kept inside it (m).
    condition_max : float
        Largest ``kappa`` (-).
    deceleration : numpy.ndarray, shape (6,)
        Deceleration limits of the stop (m/s^2, rad/s^2).

    Returns
    -------
    status : numpy.ndarray, shape (STATUS_SIZE,)
        The new status (the force entries unchanged: the caller stores this sample's forces).
    x_d, x_d_dot, x_d_ddot : numpy.ndarray, shape (6,)
        The reference to track: the given one until the trip, then :func:`stopping_reference`.

    Notes
    -----
    A check is violated when a value is outside its bound or NaN. Workspace: ``x``, ``x_next``
    or ``x_stop`` outside ``[pose_min + margin, pose_max - margin]`` on an axis (value: that
    coordinate). Stroke: ``d_now`` or ``d_stop`` outside ``[stroke_min + margin, stroke_max -
    margin]`` (value: the slider position). Rate: ``|x_dot_i| > rate_max_i``. Force:
    ``|tau_i| > force_max_i`` for the previous sample's forces. Conditioning: ``kappa_now`` or
    ``kappa_stop`` above ``condition_max`` (value: the first of them that is).
    """
    flags = np.zeros(7)
    indices = np.zeros(7)
    values = np.zeros(7)
    flags[REASON_ESTOP] = scalar_ops.select(estop > 0.5, 1.0, 0.0)
    values[REASON_ESTOP] = estop
    low_s = stroke_min + stroke_margin
    high_s = stroke_max - stroke_margin
    for i in range(6):
        low = pose_min[i] + pose_margin[i]
        high = pose_max[i] - pose_margin[i]
        axis = i + 1.0
        for pose in (x, x_next, x_stop):
            flags[REASON_WORKSPACE], indices[REASON_WORKSPACE], values[REASON_WORKSPACE] = _first(
                _outside(pose[i], low, high), axis, pose[i],
                flags[REASON_WORKSPACE], indices[REASON_WORKSPACE], values[REASON_WORKSPACE],
            )
        for d in (d_now, d_stop):
            flags[REASON_STROKE], indices[REASON_STROKE], values[REASON_STROKE] = _first(
                _outside(d[i], low_s, high_s), axis, d[i],
                flags[REASON_STROKE], indices[REASON_STROKE], values[REASON_STROKE],
            )
        flags[REASON_RATE], indices[REASON_RATE], values[REASON_RATE] = _first(
            _outside(x_dot[i], -rate_max[i], rate_max[i]), axis, x_dot[i],
            flags[REASON_RATE], indices[REASON_RATE], values[REASON_RATE],
        )
        tau = status[ST_FORCE + i]
        flags[REASON_FORCE], indices[REASON_FORCE], values[REASON_FORCE] = _first(
            _outside(tau, -force_max[i], force_max[i]), axis, tau,
            flags[REASON_FORCE], indices[REASON_FORCE], values[REASON_FORCE],
        )
    for kappa in (kappa_now, kappa_stop):
        flags[REASON_CONDITION], indices[REASON_CONDITION], values[REASON_CONDITION] = _first(
            _outside(kappa, 0.0, condition_max), 0.0, kappa,
            flags[REASON_CONDITION], indices[REASON_CONDITION], values[REASON_CONDITION],
        )
    reason = 0.0
    index = 0.0
    value = 0.0
    for code in range(REASON_CONDITION, REASON_NONE, -1):  # lowest violated code last, so it wins
        hit = flags[code] > 0.5
        reason = scalar_ops.select(hit, float(code), reason)
        index = scalar_ops.select(hit, indices[code], index)
        value = scalar_ops.select(hit, values[code], value)

    tripping = scalar_ops.both(reason > 0.5, status[ST_TRIPPED] < 0.5)
    out = np.empty(STATUS_SIZE)
    out[ST_TRIPPED] = scalar_ops.maximum(status[ST_TRIPPED], scalar_ops.select(reason > 0.5, 1.0, 0.0))
    out[ST_REASON] = scalar_ops.select(tripping, reason, status[ST_REASON])
    out[ST_INDEX] = scalar_ops.select(tripping, index, status[ST_INDEX])
    out[ST_VALUE] = scalar_ops.select(tripping, value, status[ST_VALUE])
    out[ST_TIME] = scalar_ops.select(tripping, t, status[ST_TIME])
    out[ST_DURATION] = scalar_ops.select(tripping, stopping_time(x_dot, deceleration), status[ST_DURATION])
    for i in range(6):
        out[ST_POSE + i] = scalar_ops.select(tripping, x[i], status[ST_POSE + i])
        out[ST_RATE + i] = scalar_ops.select(tripping, x_dot[i], status[ST_RATE + i])
        out[ST_FORCE + i] = status[ST_FORCE + i]
    stop_x, stop_v, stop_a = stopping_reference(
        t - out[ST_TIME], out[ST_POSE:ST_RATE], out[ST_RATE:ST_FORCE], out[ST_DURATION]
    )
    active = out[ST_TRIPPED] > 0.5
    ref_x = np.empty(6)
    ref_v = np.empty(6)
    ref_a = np.empty(6)
    for i in range(6):
        ref_x[i] = scalar_ops.select(active, stop_x[i], x_d[i])
        ref_v[i] = scalar_ops.select(active, stop_v[i], x_d_dot[i])
        ref_a[i] = scalar_ops.select(active, stop_a[i], x_d_ddot[i])
    return out, ref_x, ref_v, ref_a


@njit
def supervisor_outputs(status, t):
    """What the supervisor reports at time ``t`` (s) after a sample: its state (``MODE_*``: 1
    monitoring, 2 braking, 3 holding), the reason code, the trip time (s; 0 before a trip),
    the index and the offending value (see :func:`supervise`)."""
    tripped = status[ST_TRIPPED] > 0.5
    braking = t - status[ST_TIME] < status[ST_DURATION]
    mode = scalar_ops.select(
        tripped, scalar_ops.select(braking, float(MODE_BRAKING), float(MODE_HOLDING)), float(MODE_MONITORING)
    )
    return mode, status[ST_REASON], status[ST_TIME], status[ST_INDEX], status[ST_VALUE]
