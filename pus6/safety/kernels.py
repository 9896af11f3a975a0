"""Compiled kernels of the safety supervisor, generic over the scalar type.

:class:`pus6.safety.Supervised` validates its inputs and calls these functions; the native
controller FMU's C code is generated from the same functions by :mod:`pus6.codegen` (every
choice on a computed value goes through :mod:`pus6.model.scalar_ops`, never an ``if``). Limits
arrive as float arrays of the six pose axes (or legs, or actuators).

The supervisor's memory is one float vector, the *status* (layout :data:`STATUS_SIZE`,
indices ``ST_*``): whether and why it tripped, when, the reference's state it stops from, the forces of
the previous sample, the previous measured pose and the running counts of the duration checks.
It is latched: once tripped it stays tripped.

The stopping profile (docs/safety.md) brakes each axis on its own from the pose ``x0``, rate
``v0`` and acceleration ``a0`` of the *reference* at the trip (the one the law was tracking, so
the tracked reference stays continuous in pose, rate and acceleration), with ``u = min(t / T, 1)``:

    v(t) = v0 p(u) + a0 T q(u),   p(u) = 1 - 3 u^2 + 2 u^3,   q(u) = u (1 - u)^2,

the cubic Hermite from ``(v0, a0)`` to rest: the acceleration starts at ``a0`` (no jump at the
trip) and is 0 at rest. The jerk is ``v0 p''/T^2 + a0 q''/T`` with ``|p''| <= 6``
and ``|q''| <= 4``, so ``T >= (2|a0| + sqrt(4 a0^2 + 6 |v0| j)) / j`` keeps it within ``j``
(``jerk_max``), and ``T >= 1.5 |v0| / a`` keeps the braking part ``v0 p'/T`` within ``a``
(``deceleration``): :func:`stopping_time`. The pose comes to rest at ``x0 + v0 T/2 + a0 T^2/12``;
when ``a0`` opposes ``v0`` strongly the axis turns once, at :func:`stop_extremes`' turning pose.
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
    "ST_PRIMED",
    "ST_POSE",
    "ST_RATE",
    "ST_FORCE",
    "ST_ACCEL",
    "ST_DURATION",
    "ST_PREVIOUS",
    "ST_SATURATION",
    "ST_DIVERGENCE",
    "ST_STEP",
    "REASON_NONE",
    "REASON_ESTOP",
    "REASON_WORKSPACE",
    "REASON_STROKE",
    "REASON_RATE",
    "REASON_FORCE",
    "REASON_CONDITION",
    "REASON_TRACKING",
    "REASON_TRACKING_RATE",
    "REASON_SATURATION",
    "REASON_SENSOR",
    "REASON_ENCODER",
    "REASON_ESTIMATOR",
    "N_REASONS",
    "PRIORITY",
    "PEAK_SLOPE",
    "MIN_STOP_TIME",
    "stopping_time",
    "stopping_reference",
    "stop_extremes",
    "lookahead_stop",
    "stroke_spread",
    "platform_stop",
    "supervise",
    "supervisor_outputs",
    "MODE_OFF",
    "MODE_MONITORING",
    "MODE_BRAKING",
    "MODE_HOLDING",
]

#: Status layout: tripped (0/1), reason code, index (1-based axis, leg or actuator; 0 if none),
#: the offending value, trip time (s), primed (1 once a sample has been seen: the previous pose
#: is valid), the reference's pose (6), rate (6) at the trip, the force demand of the previous
#: sample (6, N), the reference's acceleration at the trip (6), the stopping time of each axis (6, s), the previous
#: measured pose (6), the running counts of saturated and of diverging samples (samples), and
#: the sampling period of the last sample (s).
ST_TRIPPED, ST_REASON, ST_INDEX, ST_VALUE, ST_TIME, ST_PRIMED = 0, 1, 2, 3, 4, 5
ST_POSE, ST_RATE, ST_FORCE, ST_ACCEL, ST_DURATION, ST_PREVIOUS = 6, 12, 18, 24, 30, 36
ST_SATURATION, ST_DIVERGENCE, ST_STEP = 42, 43, 44
STATUS_SIZE = 45

#: Reason codes (the codes 1-6 of the first supervisor kept their meaning).
REASON_NONE = 0
REASON_ESTOP = 1
REASON_WORKSPACE = 2
REASON_STROKE = 3
REASON_RATE = 4
REASON_FORCE = 5
REASON_CONDITION = 6
REASON_TRACKING = 7
REASON_TRACKING_RATE = 8
REASON_SATURATION = 9
REASON_SENSOR = 10
REASON_ENCODER = 11
REASON_ESTIMATOR = 12
N_REASONS = 13
#: The order of priority, highest first: when several checks are violated at once the first
#: of them in this order is reported (a sensor fault before what the faulty reading shows).
PRIORITY = (
    REASON_ESTOP, REASON_SENSOR, REASON_ENCODER, REASON_ESTIMATOR, REASON_WORKSPACE, REASON_STROKE, REASON_RATE,
    REASON_FORCE, REASON_SATURATION, REASON_TRACKING, REASON_TRACKING_RATE, REASON_CONDITION,
)

#: Supervisor states of :func:`supervisor_outputs`: off (no supervisor), monitoring (not
#: tripped), braking (tripped, the stop under way), holding (the stop ended; holding the pose).
MODE_OFF, MODE_MONITORING, MODE_BRAKING, MODE_HOLDING = 0, 1, 2, 3

#: Steepest slope of the velocity shape ``p(u) = 1 - 3u^2 + 2u^3`` (at ``u = 1/2``).
PEAK_SLOPE = 1.5
#: Shortest stopping time (s): an axis at rest "stops" in this time (avoids 0 / 0).
MIN_STOP_TIME = 1e-9


@njit
def stopping_time(v0, a0, deceleration, jerk_max):
    """Stopping time of each axis (s), (6,): ``T_i = max(1.5 |v0_i| / a_i, (2 |a0_i| +
    sqrt(4 a0_i^2 + 6 |v0_i| j_i)) / j_i, MIN_STOP_TIME)`` for the rate ``v0`` and reference
    acceleration ``a0`` at the trip (6,), the deceleration limits ``a`` (m/s^2, rad/s^2) and
    the jerk limits ``j`` (m/s^3, rad/s^3) (see the module docstring)."""
    out = np.empty(6)
    for i in range(6):
        speed, accel, jerk = abs(v0[i]), abs(a0[i]), jerk_max[i]
        smooth = (2.0 * accel + np.sqrt(4.0 * accel * accel + 6.0 * speed * jerk)) / jerk
        out[i] = scalar_ops.maximum(scalar_ops.maximum(PEAK_SLOPE * speed / deceleration[i], smooth), MIN_STOP_TIME)
    return out


@njit
def stopping_reference(elapsed, x0, v0, a0, durations):
    """The stopping reference ``elapsed`` seconds after the trip (see the module docstring).

    Parameters
    ----------
    elapsed : float
        Time since the trip (s), >= 0.
    x0, v0, a0 : numpy.ndarray, shape (6,)
        Pose (m, rad), rate (m/s, rad/s) and reference acceleration (m/s^2, rad/s^2) at the trip.
    durations : numpy.ndarray, shape (6,)
        Stopping time ``T`` of each axis (s, :func:`stopping_time`).

    Returns
    -------
    x_d, x_d_dot, x_d_ddot : numpy.ndarray, shape (6,)
        Pose, rate and acceleration of the reference; ``x0 + v0 T/2 + a0 T^2/12``, 0, 0 from ``T`` on.
    """
    x_d = np.empty(6)
    x_d_dot = np.empty(6)
    x_d_ddot = np.empty(6)
    for i in range(6):
        T = durations[i]
        u = scalar_ops.minimum(scalar_ops.maximum(elapsed / T, 0.0), 1.0)
        w = 1.0 - u
        x_d[i] = _pose_at(u, x0[i], v0[i], a0[i], T)
        x_d_dot[i] = w * w * (v0[i] * (1.0 + 2.0 * u) + a0[i] * T * u)
        x_d_ddot[i] = w * (a0[i] * (1.0 - 3.0 * u) - 6.0 * u * v0[i] / T)
    return x_d, x_d_dot, x_d_ddot


@njit
def stop_extremes(x0, v0, a0, durations):
    """Where the stop from ``(x0, v0, a0)`` with stopping times ``durations`` (6,) comes to rest,
    and its turning pose: on an axis whose rate changes sign during the stop (``a0`` opposing
    ``v0`` with ``|a0| T > 3 |v0|``) the pose there is the axis' extreme, elsewhere one of the ends.
    Together with ``x0`` and the rest pose the turning pose bounds the stop on every axis.

    Returns
    -------
    rest, turn : numpy.ndarray, shape (6,)
        Rest pose and turning pose (m, rad).
    """
    rest = np.empty(6)
    turn = np.empty(6)
    for i in range(6):
        # v = (1-u)^2 (v0 (1 + 2u) + a0 T u) vanishes inside (0, 1) at u = -v0 / (2 v0 + a0 T)
        denominator = 2.0 * v0[i] + a0[i] * durations[i]
        safe = scalar_ops.select(abs(denominator) > 0.0, denominator, 1.0)
        u = scalar_ops.minimum(scalar_ops.maximum(-v0[i] / safe, 0.0), 1.0)
        rest[i] = _pose_at(1.0, x0[i], v0[i], a0[i], durations[i])
        turn[i] = _pose_at(u, x0[i], v0[i], a0[i], durations[i])
    return rest, turn


@njit
def _pose_at(u, x0, v0, a0, duration):
    """The stopping pose of one axis at ``u = t / T`` in [0, 1] (:func:`stopping_reference`); the
    integrals of ``p`` and ``q`` are ``u - u^3 + u^4/2`` and ``u^2/2 - 2u^3/3 + u^4/4``."""
    return x0 + duration * (v0 * (u + u * u * u * (0.5 * u - 1.0)) + a0 * duration * (u * u * (0.5 + u * (0.25 * u - 2.0 / 3.0))))


@njit
def lookahead_stop(x_d, x_d_dot, x_d_ddot, h, deceleration, jerk_max):
    """Where the stopping reference would come to rest if the supervisor tripped at the *next* sample.

    A stop starts from the state of the reference the law tracks (:func:`supervise`), so the
    look-ahead predicts that state one sample ``h`` (s) ahead under its acceleration:
    ``x+ = x_d + h x_d_dot + h^2/2 x_d_ddot``, ``v+ = x_d_dot + h x_d_ddot``; the stop from
    there, starting at the acceleration ``x_d_ddot``, ends at :func:`stop_extremes`' rest pose
    and turns (if at all) at its turning pose.

    Parameters
    ----------
    x_d, x_d_dot, x_d_ddot : numpy.ndarray, shape (6,)
        The reference at this sample (m, rad; /s; /s^2).
    h : float
        Sampling period (s).
    deceleration, jerk_max : numpy.ndarray, shape (6,)
        Limits of the stop (m/s^2, rad/s^2; m/s^3, rad/s^3).

    Returns
    -------
    x_next : numpy.ndarray, shape (6,)
        The reference's predicted pose at the next sample (m, rad).
    x_stop, x_turn : numpy.ndarray, shape (6,)
        Its stopping pose and turning pose (m, rad).
    """
    x_next = np.empty(6)
    v_next = np.empty(6)
    for i in range(6):
        x_next[i] = x_d[i] + h * x_d_dot[i] + 0.5 * h * h * x_d_ddot[i]
        v_next[i] = x_d_dot[i] + h * x_d_ddot[i]
    durations = stopping_time(v_next, x_d_ddot, deceleration, jerk_max)
    x_stop, x_turn = stop_extremes(x_next, v_next, x_d_ddot, durations)
    return x_next, x_stop, x_turn


@njit
def stroke_spread(sensitivity, x, x_d):
    """How far (m) the tracking gap ``|x - x_d|`` (m, rad) can move each slider, to first order: row ``i``
    of ``|sensitivity| |x - x_d|``, with ``sensitivity`` the sliders' rates per pose rate (6, 6) at the
    stopping pose (:func:`pus6.model.kinematics.jacobian`, exact Euler-rate map: the pose's true
    derivative). NaN where the pose or the Jacobian is not finite."""
    spread = np.empty(6)
    for i in range(6):
        total = 0.0
        for k in range(6):
            total = total + abs(sensitivity[i, k]) * abs(x[k] - x_d[k])
        spread[i] = total
    return spread


@njit
def platform_stop(x_stop, x, x_d):
    """Where the platform comes to rest (m, rad) if it keeps its tracking error ``x - x_d``: the reference's
    stopping pose ``x_stop`` shifted by it."""
    out = np.empty(6)
    for i in range(6):
        out[i] = x_stop[i] + (x[i] - x_d[i])
    return out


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
def _note(flags, indices, values, code, flag, index, value):
    """Record a candidate violation of check ``code`` in the scan arrays (in place)."""
    flags[code], indices[code], values[code] = _first(flag, index, value, flags[code], indices[code], values[code])


@njit
def _scan_axes(flags, indices, values, status, h, x, x_dot, x_d, x_d_dot, x_next, x_stop, x_turn, d_now, d_stop,
               d_spread, pose_min, pose_max, pose_margin, rate_max, force_max, stroke_min, stroke_max, stroke_margin,
               tracking_max, tracking_rate_max, saturation_force, jump_allowance, estimator_max):
    """The per-axis checks of :func:`supervise` into the scan arrays (the saturation and the
    estimator entries flag this sample only; :func:`_duration` applies their times). The
    workspace check widens each of the reference's poses (``x_d`` and the look-ahead's) by the
    tracking gap ``|x - x_d|`` on both sides: the platform is that far from the reference now; the
    stroke check widens the sliders at the stopping pose by that gap's share of each
    (``d_spread``, :func:`stroke_spread`)."""
    primed = status[ST_PRIMED] > 0.5
    for i in range(6):
        low = pose_min[i] + pose_margin[i]
        high = pose_max[i] - pose_margin[i]
        axis = i + 1.0
        gap = abs(x[i] - x_d[i])  # NaN with a non-finite x: outside
        for pose in (x_d[i], x_next[i], x_stop[i], x_turn[i]):
            for widened in (pose - gap, pose + gap):
                _note(flags, indices, values, REASON_WORKSPACE, _outside(widened, low, high), axis, widened)
        for d in (d_now[i], d_stop[i] - d_spread[i], d_stop[i] + d_spread[i]):
            _note(flags, indices, values, REASON_STROKE, _outside(d, stroke_min + stroke_margin,
                                                                 stroke_max - stroke_margin), axis, d)
        _note(flags, indices, values, REASON_RATE, _outside(x_dot[i], -rate_max[i], rate_max[i]), axis, x_dot[i])
        tau = status[ST_FORCE + i]
        _note(flags, indices, values, REASON_FORCE, _outside(tau, -force_max[i], force_max[i]), axis, tau)
        _note(flags, indices, values, REASON_SATURATION, _outside(tau, -saturation_force[i], saturation_force[i]),
              axis, tau)
        finite = scalar_ops.both(scalar_ops.is_finite(x[i]), scalar_ops.is_finite(x_dot[i]))
        _note(flags, indices, values, REASON_SENSOR, scalar_ops.select(finite, 0.0, 1.0), axis,
              scalar_ops.select(scalar_ops.is_finite(x[i]), x_dot[i], x[i]))
        jump = x[i] - status[ST_PREVIOUS + i]
        bound = h * rate_max[i] + jump_allowance[i]
        _note(flags, indices, values, REASON_ENCODER, scalar_ops.select(primed, _outside(jump, -bound, bound), 0.0),
              axis, jump)
        disagreement = x_dot[i] - jump / h
        _note(flags, indices, values, REASON_ESTIMATOR,
              scalar_ops.select(primed, _outside(disagreement, -estimator_max[i], estimator_max[i]), 0.0),
              axis, disagreement)
        error, rate_error = x_d[i] - x[i], x_d_dot[i] - x_dot[i]
        _note(flags, indices, values, REASON_TRACKING, _outside(error, -tracking_max[i], tracking_max[i]), axis, error)
        _note(flags, indices, values, REASON_TRACKING_RATE,
              _outside(rate_error, -tracking_rate_max[i], tracking_rate_max[i]), axis, rate_error)


#: The checks that read the measured rate (the forces are computed from it): a trip of one of them
#: at a sample whose rate estimate disagrees with the pose is the sensor's (:func:`_blame_the_sensor`).
_RATE_CHECKS = (REASON_RATE, REASON_FORCE, REASON_SATURATION, REASON_TRACKING_RATE)


@njit
def _blame_the_sensor(flags, implausible):
    """A trip of a check that reads the measured rate (:data:`_RATE_CHECKS`) at a sample whose
    rate estimate disagrees with the pose (``implausible`` 1.0, before its time limit) is the
    sensor's: the estimator flag is raised with it (in place), so the trip is reported as the
    sensor's rather than as what the implausible rate made of the rate, its tracking or the force
    demand. The pose checks (workspace, stroke, tracking, conditioning) keep their own reason."""
    other = 0.0
    for code in _RATE_CHECKS:
        other = scalar_ops.maximum(other, flags[code])
    flags[REASON_ESTIMATOR] = scalar_ops.maximum(
        flags[REASON_ESTIMATOR], scalar_ops.select(scalar_ops.both(implausible > 0.5, other > 0.5), 1.0, 0.0))


@njit
def _duration(flags, code, count, h, limit):
    """The running count (samples) of check ``code`` after this sample (``count`` before it), and
    its scan flag replaced by "violated for longer than ``limit`` (s) in a row" (in place)."""
    now = flags[code] > 0.5
    after = scalar_ops.select(now, count + 1.0, 0.0)
    flags[code] = scalar_ops.select(scalar_ops.both(now, after * h > limit), 1.0, 0.0)
    return after


#: :data:`PRIORITY` from the lowest to the highest.
_PRIORITY_LAST_FIRST = PRIORITY[::-1]


@njit
def _reported(flags, indices, values):
    """``(reason, index, value)`` of the violated check first in :data:`PRIORITY` (0s if none)."""
    reason = 0.0
    index = 0.0
    value = 0.0
    for code in _PRIORITY_LAST_FIRST:  # the highest priority last, so it wins
        hit = flags[code] > 0.5
        reason = scalar_ops.select(hit, float(code), reason)
        index = scalar_ops.select(hit, indices[code], index)
        value = scalar_ops.select(hit, values[code], value)
    return reason, index, value



@njit
def supervise(
    status, t, h, x, x_dot, x_d, x_d_dot, x_d_ddot, estop, x_next, x_stop, x_turn, d_now, d_stop, d_spread, kappa_now,
    kappa_stop, pose_min, pose_max, pose_margin, rate_max, force_max, stroke_min, stroke_max, stroke_margin,
    condition_max, deceleration, jerk_max, tracking_max, tracking_rate_max, saturation_force, saturation_time_max,
    jump_allowance, estimator_max, estimator_time_max,
):
    """One sample of the supervisor: check the limits, latch a trip, choose the reference.

    Parameters
    ----------
    status : numpy.ndarray, shape (STATUS_SIZE,)
        The status after the previous sample (zeros at the start).
    t, h : float
        Sample time and sampling period (s).
    x, x_dot : numpy.ndarray, shape (6,)
        Measured pose (m, rad) and rate (m/s, rad/s).
    x_d, x_d_dot, x_d_ddot : numpy.ndarray, shape (6,)
        The reference the wrapped controller would track (m, rad; /s; /s^2).
    estop : float
        E-stop input: pressed when > 0.5.
    x_next, x_stop, x_turn : numpy.ndarray, shape (6,)
        :func:`lookahead_stop` of the reference (m, rad).
    d_now, d_stop : numpy.ndarray, shape (6,)
        Slider positions (m) at the measured ``x`` and at ``x_stop`` (NaN where a leg cannot reach).
    d_spread : numpy.ndarray, shape (6,)
        How far (m) the tracking gap moves each slider at ``x_stop``, to either side (:func:`stroke_spread`).
    kappa_now, kappa_stop : float
        Homogenised condition numbers (-) at ``x`` and at the platform's stopping pose
        (:func:`platform_stop`; NaN if unreachable).
    pose_min, pose_max, pose_margin, rate_max, force_max : numpy.ndarray, shape (6,)
        Workspace box (m, rad; infinite = no bound), the allowance kept inside it, the largest
        ``|x_dot_i|`` (m/s, rad/s) and the largest previous force demand ``|tau_i|`` (N).
    stroke_min, stroke_max, stroke_margin, condition_max : float
        Slider stroke and the allowance kept inside it (m); the largest ``kappa`` (-).
    deceleration, jerk_max : numpy.ndarray, shape (6,)
        Deceleration and jerk limits of the stop (m/s^2, rad/s^2; m/s^3, rad/s^3).
    tracking_max, tracking_rate_max : numpy.ndarray, shape (6,)
        Largest ``|x_d - x|`` (m, rad) and ``|x_d_dot - x_dot|`` (m/s, rad/s).
    saturation_force : numpy.ndarray, shape (6,)
        Force (N) beyond which a demand saturates the drives.
    saturation_time_max : float
        Longest run of saturated demands (s).
    jump_allowance, estimator_max : numpy.ndarray, shape (6,)
        Sensor plausibility: a pose step beyond ``h rate_max + jump_allowance`` (m, rad) is an
        encoder jump; a rate beyond ``estimator_max`` (m/s, rad/s) from the finite difference of
        the pose is a diverging estimate, a fault when longer than ``estimator_time_max`` (s).

    Returns
    -------
    status : numpy.ndarray, shape (STATUS_SIZE,)
        The new status (the force entries unchanged: the caller stores this sample's demand).
    x_d, x_d_dot, x_d_ddot : numpy.ndarray, shape (6,)
        The reference to track: the given one until the trip, then :func:`stopping_reference`
        from the given reference's state at the trip (so the same at the trip sample).

    Notes
    -----
    A check is violated when a value is outside its bound or NaN (docs/safety.md lists them):
    the e-stop; the workspace (``x_d``, ``x_next``, ``x_stop`` or ``x_turn`` widened by the
    tracking gap ``|x - x_d|`` to either side, value the widened coordinate);
    the stroke (``d_now``, or ``d_stop`` widened by ``d_spread`` to either side); the rate; the force; the saturation (the previous
    demands beyond ``saturation_force`` for more than ``saturation_time_max``, value the demand);
    the tracking errors of pose and rate (value ``x_d - x``, ``x_d_dot - x_dot``); the sensor
    (``x`` or ``x_dot`` not finite); the encoder jump (value ``x - x_prev``) and the estimator
    (value ``x_dot - (x - x_prev)/h``), both from the second sample on; the conditioning
    (``kappa_now`` or ``kappa_stop``). The first violated check in :data:`PRIORITY` is reported.
    """
    flags = np.zeros(N_REASONS)
    indices = np.zeros(N_REASONS)
    values = np.zeros(N_REASONS)
    flags[REASON_ESTOP] = scalar_ops.select(estop > 0.5, 1.0, 0.0)
    values[REASON_ESTOP] = estop
    _scan_axes(flags, indices, values, status, h, x, x_dot, x_d, x_d_dot, x_next, x_stop, x_turn, d_now, d_stop,
               d_spread, pose_min, pose_max, pose_margin, rate_max, force_max, stroke_min, stroke_max, stroke_margin,
               tracking_max, tracking_rate_max, saturation_force, jump_allowance, estimator_max)
    for kappa in (kappa_now, kappa_stop):
        _note(flags, indices, values, REASON_CONDITION, _outside(kappa, 0.0, condition_max), 0.0, kappa)
    implausible = flags[REASON_ESTIMATOR]
    saturated = _duration(flags, REASON_SATURATION, status[ST_SATURATION], h, saturation_time_max)
    diverging = _duration(flags, REASON_ESTIMATOR, status[ST_DIVERGENCE], h, estimator_time_max)
    _blame_the_sensor(flags, implausible)
    reason, index, value = _reported(flags, indices, values)
    out = _latched(status, t, h, x, x_d, x_d_dot, x_d_ddot, reason, index, value, saturated, diverging,
                   stopping_time(x_d_dot, x_d_ddot, deceleration, jerk_max))
    stop_x, stop_v, stop_a = stopping_reference(
        t - out[ST_TIME], out[ST_POSE:ST_RATE], out[ST_RATE:ST_FORCE], out[ST_ACCEL:ST_DURATION],
        out[ST_DURATION:ST_PREVIOUS],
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
def _latched(status, t, h, x, x_d, x_d_dot, x_d_ddot, reason, index, value, saturated, diverging, durations):
    """The new status: a trip (``reason`` > 0) latched with the state it stops from, that of the
    reference (``x_d``, ``x_d_dot``, ``x_d_ddot``), and the stopping ``durations``; the running
    counts ``saturated`` and ``diverging`` (frozen once tripped); this sample's measured pose ``x``
    as the previous one."""
    was = status[ST_TRIPPED] > 0.5
    tripping = scalar_ops.both(reason > 0.5, status[ST_TRIPPED] < 0.5)
    out = np.empty(STATUS_SIZE)
    out[ST_TRIPPED] = scalar_ops.maximum(status[ST_TRIPPED], scalar_ops.select(reason > 0.5, 1.0, 0.0))
    out[ST_REASON] = scalar_ops.select(tripping, reason, status[ST_REASON])
    out[ST_INDEX] = scalar_ops.select(tripping, index, status[ST_INDEX])
    out[ST_VALUE] = scalar_ops.select(tripping, value, status[ST_VALUE])
    out[ST_TIME] = scalar_ops.select(tripping, t, status[ST_TIME])
    out[ST_PRIMED] = 1.0
    for i in range(6):
        out[ST_POSE + i] = scalar_ops.select(tripping, x_d[i], status[ST_POSE + i])
        out[ST_RATE + i] = scalar_ops.select(tripping, x_d_dot[i], status[ST_RATE + i])
        out[ST_FORCE + i] = status[ST_FORCE + i]
        out[ST_ACCEL + i] = scalar_ops.select(tripping, x_d_ddot[i], status[ST_ACCEL + i])
        out[ST_DURATION + i] = scalar_ops.select(tripping, durations[i], status[ST_DURATION + i])
        out[ST_PREVIOUS + i] = x[i]
    out[ST_SATURATION] = scalar_ops.select(was, status[ST_SATURATION], saturated)
    out[ST_DIVERGENCE] = scalar_ops.select(was, status[ST_DIVERGENCE], diverging)
    out[ST_STEP] = h
    return out


@njit
def supervisor_outputs(status, t):
    """What the supervisor reports at time ``t`` (s) after a sample: its state (``MODE_*``: 1
    monitoring, 2 braking, 3 holding), the reason code, the trip time (s; 0 before a trip),
    the index and the offending value (see :func:`supervise`)."""
    tripped = status[ST_TRIPPED] > 0.5
    longest = status[ST_DURATION]
    for i in range(1, 6):
        longest = scalar_ops.maximum(longest, status[ST_DURATION + i])
    braking = t - status[ST_TIME] < longest
    mode = scalar_ops.select(
        tripped, scalar_ops.select(braking, float(MODE_BRAKING), float(MODE_HOLDING)), float(MODE_MONITORING)
    )
    return mode, status[ST_REASON], status[ST_TIME], status[ST_INDEX], status[ST_VALUE]
