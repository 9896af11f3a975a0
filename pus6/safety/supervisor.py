"""The safety supervisor: a layer around any controller that stops the platform safely.

``Supervised(controller, limits)`` is itself a :class:`~pus6.control.Controller`. At every
sample it checks, in this order of priority (:data:`pus6.safety.kernels.PRIORITY`), the
e-stop, the plausibility of the measured state (finite, no encoder jump, the rate estimate
agreeing with the pose), the workspace box of the pose, the slider stroke, the pose-rate
limits, the actuator forces of the previous sample, how long the drives have been saturated,
the tracking errors of pose and rate and the conditioning of the pose
(:func:`pus6.safety.kernels.supervise`). The workspace, stroke and conditioning checks look at
the pose now *and* at the poses of the stop the supervisor would make if it tripped one sample
later (:func:`~pus6.safety.kernels.lookahead_stop`), each widened by the tracking gap ``|x - x_d|``
(the workspace on both sides, the sliders at the stopping pose by that gap's first-order share of each,
:func:`~pus6.safety.kernels.stroke_spread`; the conditioning at the stopping pose shifted by the
tracking error, :func:`~pus6.safety.kernels.platform_stop`), so a trip always leaves the room to stop
(docs/safety.md). On a violation it latches, and from
then on the wrapped controller tracks the stopping reference from the state (pose, rate,
acceleration) of the reference it was tracking at the trip to rest, with bounded jerk
(:func:`~pus6.safety.kernels.stopping_reference`), and holds the final pose.

Its internal state is the wrapped controller's followed by the supervisor's status
(:data:`~pus6.safety.kernels.STATUS_SIZE` values), so a run is a pure function of the state as
for every controller. Until it trips the supervisor is transparent: the wrapped controller
gets the very reference it was given and its output passes unchanged (bit for bit).

The supervisor is a sampled-data layer: :meth:`Supervised.sample` only (a continuous-time
evaluation raises :class:`~pus6.errors.InputError`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np

from .._jit import njit
from ..control import Controller, Reference
from ..errors import InputError, ParameterError
from ..model import kinematics as _kin
from ..model.conditioning import pose_condition, screened_condition
from . import kernels as _k
from .limits import SupervisorLimits

__all__ = [
    "Supervised", "SupervisorEvent", "REASONS", "SENSOR_FAULTS", "SENSOR_FAULT_NAMES", "supervisor_metrics", "supervise_sample", "kernel_limits",
    "drive_stop_due",
]

#: Reason code -> name (:mod:`pus6.safety.kernels`).
REASONS: dict[int, str] = {
    _k.REASON_ESTOP: "estop",
    _k.REASON_WORKSPACE: "workspace",
    _k.REASON_STROKE: "stroke",
    _k.REASON_RATE: "rate",
    _k.REASON_FORCE: "force",
    _k.REASON_CONDITION: "condition",
    _k.REASON_TRACKING: "tracking",
    _k.REASON_TRACKING_RATE: "tracking_rate",
    _k.REASON_SATURATION: "saturation",
    _k.REASON_SENSOR: "sensor",
    _k.REASON_ENCODER: "encoder",
    _k.REASON_ESTIMATOR: "estimator",
}

#: The reasons that say the position reading cannot be trusted: a stop tracked on it can go anywhere
#: (what ``[actuation] safe_stop = "sensor"`` stops the drives on their own for, :mod:`pus6.hardware.safe_stop`).
SENSOR_FAULTS = (_k.REASON_SENSOR, _k.REASON_ENCODER, _k.REASON_ESTIMATOR)
#: Their names (:data:`REASONS`), as a :class:`SupervisorEvent` gives its ``reason``.
SENSOR_FAULT_NAMES = frozenset(REASONS[code] for code in SENSOR_FAULTS)


@njit
def drive_stop_due(status, sensor_only) -> bool:
    """Whether the supervisor's ``status`` has tripped, for one of :data:`SENSOR_FAULTS` if ``sensor_only``:
    whether the drives' own stop (:mod:`pus6.hardware.safe_stop`) is under way."""
    if status[_k.ST_TRIPPED] < 0.5:
        return False
    if not sensor_only:
        return True
    for reason in SENSOR_FAULTS:
        if status[_k.ST_REASON] == reason:
            return True
    return False


@dataclasses.dataclass(frozen=True)
class SupervisorEvent:
    """Why and when the supervisor tripped.

    Attributes
    ----------
    reason : str
        One of :data:`REASONS`' names.
    time : float
        Sample time of the trip (s).
    index : int
        1-based axis (workspace, rate, tracking, sensor checks), leg (stroke) or actuator
        (force, saturation); 0 for the e-stop and the conditioning.
    value : float
        The offending value (m, rad, m/s, rad/s, N or -; the e-stop input for an e-stop).
    limit : float
        The bound it crossed (the margin included), NaN for the e-stop and a non-finite sensor.
    pose, rate : tuple of float
        Pose (m, rad) and rate (m/s, rad/s) of the reference at the trip: where the stop starts.
    stop_time : float
        Duration of the stop (s): the longest stopping time of the axes.
    rest_pose : tuple of float
        Where the stopping reference comes to rest (m, rad).
    message : str
        All of it in one sentence.
    """

    reason: str
    time: float
    index: int
    value: float
    limit: float
    pose: tuple[float, ...]
    rate: tuple[float, ...]
    stop_time: float
    rest_pose: tuple[float, ...]
    message: str

    def as_dict(self) -> dict[str, Any]:
        """The fields as JSON-ready values."""
        return dataclasses.asdict(self)


def supervisor_metrics(event: SupervisorEvent | None, supervised: bool) -> dict[str, Any]:
    """Metrics of a run's supervisor: ``supervisor_tripped``, ``supervisor_reason``,
    ``supervisor_time_s`` and ``supervisor_message`` (empty for a run without one)."""
    if not supervised:
        return {}
    return {
        "supervisor_tripped": event is not None,
        "supervisor_reason": None if event is None else event.reason,
        "supervisor_time_s": None if event is None else event.time,
        "supervisor_message": "" if event is None else event.message,
    }


def _bounds(limits: SupervisorLimits, reason: int, i: int, step: float) -> tuple[float, float]:
    """``(low, high)`` of check ``reason`` on axis, leg or actuator ``i`` (0-based), margins
    included; ``step`` is the sampling period (s) of the encoder-jump bound."""
    if reason == _k.REASON_WORKSPACE:
        return limits.pose_min[i] + limits.pose_margin[i], limits.pose_max[i] - limits.pose_margin[i]
    if reason == _k.REASON_STROKE:
        return limits.stroke_min + limits.stroke_margin, limits.stroke_max - limits.stroke_margin
    if reason == _k.REASON_ENCODER:
        bound = step * limits.rate_max[i] + limits.jump_allowance[i]
        return -bound, bound
    symmetric = {_k.REASON_RATE: limits.rate_max, _k.REASON_FORCE: limits.force_max,
                 _k.REASON_SATURATION: limits.saturation_force, _k.REASON_TRACKING: limits.tracking_max,
                 _k.REASON_TRACKING_RATE: limits.tracking_rate_max, _k.REASON_ESTIMATOR: limits.estimator_max}
    return -symmetric[reason][i], symmetric[reason][i]


def _limit_of(limits: SupervisorLimits, reason: int, index: int, value: float, step: float) -> float:
    """The bound that ``value`` crossed, margin included."""
    if reason == _k.REASON_CONDITION:
        return float(limits.condition_max)
    if reason in (_k.REASON_ESTOP, _k.REASON_SENSOR):
        return float("nan")
    low, high = _bounds(limits, reason, index - 1, step)
    return float(low if value < low else high)


def _describe(reason: int, index: int, value: float, limit: float, time: float, held: float) -> str:
    """The trip in words; ``held``: how long (s) a duration check had been violated."""
    axis = f"axis {index} ({_kin.POSE_AXES[index - 1] if index else '?'})"
    what = {
        _k.REASON_ESTOP: "e-stop pressed",
        _k.REASON_WORKSPACE: f"pose {axis} at {value:.6g} (now or where a stop would end or turn) beyond the "
        f"workspace limit {limit:.6g} (margin included)",
        _k.REASON_STROKE: f"slider {index} at {value:.6g} m (now or where a stop would end) beyond the stroke "
        f"limit {limit:.6g} m (margin included)",
        _k.REASON_RATE: f"pose rate {axis} {value:.6g} beyond the limit {limit:.6g}",
        _k.REASON_FORCE: f"actuator {index} force demand {value:.6g} N beyond the limit {limit:.6g} N",
        _k.REASON_CONDITION: f"condition number {value:.6g} (now or where a stop would end) beyond the limit "
        f"{limit:.6g}",
        _k.REASON_TRACKING: f"tracking error x_d - x of {axis} {value:.6g} beyond the limit {limit:.6g} (tracking_max)",
        _k.REASON_TRACKING_RATE: f"rate tracking error x_d_dot - x_dot of {axis} {value:.6g} beyond the limit "
        f"{limit:.6g} (tracking_rate_max)",
        _k.REASON_SATURATION: f"actuator {index} force demand {value:.6g} N beyond the drives' limit {limit:.6g} N "
        f"for {held:.6g} s in a row (saturation_time_max)",
        _k.REASON_SENSOR: f"sensor implausible: measured state of {axis} is {value:.6g} (forward kinematics failed)",
        _k.REASON_ENCODER: f"sensor implausible: measured pose of {axis} jumped by {value:.6g} in one sample, beyond "
        f"h rate_max + jump_allowance = {limit:.6g}",
        _k.REASON_ESTIMATOR: f"sensor implausible: measured rate of {axis} differs from the pose's finite "
        f"difference by {value:.6g}, beyond estimator_max {limit:.6g} for {held:.6g} s in a row "
        "(beyond estimator_time_max, or at a trip of a check of the rate or the forces that the reading caused)",
    }[reason]
    return f"supervisor tripped at t = {time:.6g} s: {what}; braking to rest"


def kernel_limits(limits: SupervisorLimits) -> tuple:
    """The limits as the last arguments of :func:`supervise_sample`: ``(pose_min, pose_max,
    pose_margin, rate_max, force_max, stroke_min, stroke_max, stroke_margin, condition_max,
    deceleration, jerk_max, tracking_max, tracking_rate_max, saturation_force,
    saturation_time_max, jump_allowance, estimator_max, estimator_time_max)``, arrays (6,) and
    floats in the limits' units."""
    def array(a):
        return np.ascontiguousarray(a, dtype=float)

    return (
        *(array(a) for a in (limits.pose_min, limits.pose_max, limits.pose_margin, limits.rate_max, limits.force_max)),
        float(limits.stroke_min), float(limits.stroke_max), float(limits.stroke_margin), float(limits.condition_max),
        *(array(a) for a in (limits.deceleration, limits.jerk_max, limits.tracking_max, limits.tracking_rate_max,
                             limits.saturation_force)),
        float(limits.saturation_time_max), array(limits.jump_allowance), array(limits.estimator_max),
        float(limits.estimator_time_max),
    )


@njit
def _condition(x, packed, length, condition_max, screened):
    """``kappa`` at ``x`` (:func:`pus6.model.conditioning.pose_condition`), or with ``screened`` a value that
    decides ``kappa <= condition_max`` the same (:func:`~pus6.model.conditioning.screened_condition`)."""
    if screened:
        return screened_condition(_kin.twist_jacobian(x, packed), length, condition_max)
    return pose_condition(x, packed, length)


@njit
def supervise_sample(
    status, t, x, x_dot, x_d, x_d_dot, x_d_ddot, h, estop, packed, length, pose_min, pose_max, pose_margin,
    rate_max, force_max, stroke_min, stroke_max, stroke_margin, condition_max, deceleration, jerk_max, tracking_max,
    tracking_rate_max, saturation_force, saturation_time_max, jump_allowance, estimator_max, estimator_time_max,
    screened=False,
):
    """One compiled call of a sample: :func:`~pus6.safety.kernels.lookahead_stop` of the reference, the slider
    positions at the pose and at the stopping pose with the tracking gap's spread of the latter, ``kappa`` at
    the pose and at the platform's stopping pose (the model's kinematics), and
    :func:`~pus6.safety.kernels.supervise` (the native FMU calls the same steps in this order;
    :meth:`Supervised.supervise` and the compiled loop, :mod:`pus6.sim.compiled`, call this).

    ``h`` is the sampling period (s), ``estop`` the e-stop input (pressed when > 0.5),
    ``packed, length`` the model's (:meth:`pus6.Mechanism.kernel_data`), the rest
    :func:`kernel_limits`; returns :func:`~pus6.safety.kernels.supervise`'s results. With ``screened`` each
    ``kappa`` is :func:`pus6.model.conditioning.screened_condition`'s value, the cheap bound where it is far
    within ``condition_max``, where the check passes either way; a value that fails the check is ``kappa``
    itself, so the results are the same (the compiled loop; the generated C and the Python loop take ``kappa``)."""
    x_next, x_stop, x_turn = _k.lookahead_stop(x_d, x_d_dot, x_d_ddot, h, deceleration, jerk_max)
    d_now = _kin.slider_positions(x, packed)
    d_stop = _kin.slider_positions(x_stop, packed)
    d_spread = _k.stroke_spread(_kin.jacobian(x_stop, packed, True), x, x_d)
    kappa_now = _condition(x, packed, length, condition_max, screened)
    kappa_stop = _condition(_k.platform_stop(x_stop, x, x_d), packed, length, condition_max, screened)
    return _k.supervise(
        status, t, h, x, x_dot, x_d, x_d_dot, x_d_ddot, estop, x_next, x_stop, x_turn, d_now, d_stop, d_spread,
        kappa_now, kappa_stop, pose_min, pose_max, pose_margin, rate_max, force_max, stroke_min, stroke_max, stroke_margin,
        condition_max, deceleration, jerk_max, tracking_max, tracking_rate_max, saturation_force,
        saturation_time_max, jump_allowance, estimator_max, estimator_time_max,
    )


class Supervised(Controller):
    """A controller under the safety supervisor (see the module docstring).

    Parameters
    ----------
    inner : Controller
        The controller to supervise (any controller of :mod:`pus6.control`, force limit
        included).
    limits : SupervisorLimits, optional
        Default :meth:`SupervisorLimits.for_mechanism` of the controller's model.
    estop : callable, optional
        ``estop(t) -> bool``: whether the e-stop is pressed at time ``t`` (s); combined (or)
        with ``limits.estop_time``.
    """

    sampled_only = True

    def __init__(
        self, inner: Controller, limits: SupervisorLimits | None = None, estop: Callable[[float], bool] | None = None
    ) -> None:
        if not isinstance(inner, Controller):
            raise ParameterError(f"inner must be a pus6.control.Controller, got {type(inner).__name__}")
        if isinstance(inner, Supervised):
            raise ParameterError("the controller is already supervised")
        if limits is None:
            limits = SupervisorLimits.for_mechanism(inner.model)
        if not isinstance(limits, SupervisorLimits):
            raise ParameterError(f"limits must be pus6.safety.SupervisorLimits, got {type(limits).__name__}")
        if estop is not None and not callable(estop):
            raise ParameterError(f"estop must be a callable estop(t) -> bool, got {type(estop).__name__}")
        self.inner = inner
        self.limits = limits
        self.estop = estop
        self.nominal = inner.nominal
        self.n_states = inner.n_states + _k.STATUS_SIZE
        self._n_inner = inner.n_states
        model = inner.model
        kernel = model.kernel_data()
        self._packed, self._length = kernel.packed, kernel.length
        self._limits = kernel_limits(limits)

    # ------------------------------------------------------------------ contract
    def initial_state(self) -> np.ndarray:
        return np.concatenate((self.inner.initial_state(), np.zeros(_k.STATUS_SIZE)))

    def evaluate(self, t, state, x, x_dot, ref):
        raise InputError("the safety supervisor is a sampled-data layer: run it with mode = 'sampled'")

    def estop_pressed(self, t: float) -> bool:
        """Whether the e-stop is pressed at ``t`` (s): ``limits.estop_time`` reached or ``estop(t)``."""
        at = self.limits.estop_time
        return (at is not None and t >= at - 1e-12) or (self.estop is not None and bool(self.estop(t)))

    def sample(self, t, state, x, x_dot, ref, h):
        state, x, x_dot = self._check(state, x, x_dot, ref)
        status = state[self._n_inner :]
        new_status, tracked = self.supervise(t, status, x, x_dot, ref, h)
        out, inner_next = self.inner.sample(t, state[: self._n_inner], x, x_dot, tracked, h)
        new_status[_k.ST_FORCE : _k.ST_FORCE + 6] = out.tau_unsaturated
        return out, np.concatenate((inner_next, new_status))

    def supervise(
        self, t: float, status: np.ndarray, x: np.ndarray, x_dot: np.ndarray, ref: Reference, h: float
    ) -> tuple[np.ndarray, Reference]:
        """One sample of the supervisor alone: the new status and the reference to track."""
        new_status, x_d, x_d_dot, x_d_ddot = supervise_sample(
            np.ascontiguousarray(status, dtype=float), float(t), x, x_dot, ref.x_d, ref.x_d_dot, ref.x_d_ddot,
            float(h), 1.0 if self.estop_pressed(t) else 0.0, self._packed, self._length, *self._limits,
        )
        tracked = ref if new_status[_k.ST_TRIPPED] < 0.5 else Reference(x_d, x_d_dot, x_d_ddot)
        return new_status, tracked

    def tracked_reference(self, t: float, state: np.ndarray, ref: Reference) -> Reference:
        """``ref`` until the trip recorded in ``state``, then the stopping reference at ``t``."""
        status = np.asarray(state, dtype=float)[self._n_inner :]
        if status[_k.ST_TRIPPED] < 0.5:
            return ref
        x_d, x_d_dot, x_d_ddot = _k.stopping_reference(
            float(t) - status[_k.ST_TIME], *(status[a : a + 6].copy() for a in (
                _k.ST_POSE, _k.ST_RATE, _k.ST_ACCEL, _k.ST_DURATION)),
        )
        return Reference(x_d, x_d_dot, x_d_ddot)

    def drive_stop_time(self, state: np.ndarray, sensor_only: bool) -> float | None:
        """The time (s) of the trip recorded in ``state`` if the drives stop on their own for it
        (:func:`drive_stop_due`), else None."""
        status = np.ascontiguousarray(np.asarray(state, dtype=float)[self._n_inner :])
        return float(status[_k.ST_TIME]) if drive_stop_due(status, sensor_only) else None

    def with_force_limit(self, limit):
        """Refused: the supervisor is the outermost layer (the simulation reads its trip and its
        stopping reference); limit the wrapped controller, ``Supervised(ctrl.with_force_limit(l))``."""
        raise ParameterError(
            "the supervisor must stay the outermost layer: limit the forces of the wrapped controller, "
            "Supervised(controller.with_force_limit(limit), limits)"
        )

    # ------------------------------------------------------------------ records
    def event(self, state: np.ndarray) -> SupervisorEvent | None:
        """The trip recorded in ``state`` (the controller state of a run), None if none."""
        status = np.asarray(state, dtype=float)[self._n_inner :]
        if status.size != _k.STATUS_SIZE:
            raise InputError(f"state must have {self.n_states} entries, got {np.size(state)}")
        if status[_k.ST_TRIPPED] < 0.5:
            return None
        reason, index = int(round(status[_k.ST_REASON])), int(round(status[_k.ST_INDEX]))
        value, time, step = float(status[_k.ST_VALUE]), float(status[_k.ST_TIME]), float(status[_k.ST_STEP])
        limit = _limit_of(self.limits, reason, index, value, step)
        pose, rate, accel, durations = (status[a : a + 6].copy() for a in (
            _k.ST_POSE, _k.ST_RATE, _k.ST_ACCEL, _k.ST_DURATION))
        count = {_k.REASON_SATURATION: _k.ST_SATURATION, _k.REASON_ESTIMATOR: _k.ST_DIVERGENCE}.get(reason)
        held = 0.0 if count is None else float(status[count]) * step
        rest, _ = _k.stop_extremes(pose, rate, accel, durations)
        return SupervisorEvent(
            reason=REASONS[reason],
            time=time,
            index=index,
            value=value,
            limit=limit,
            pose=tuple(pose.tolist()),
            rate=tuple(rate.tolist()),
            stop_time=float(durations.max()),
            rest_pose=tuple(rest.tolist()),
            message=_describe(reason, index, value, limit, time, held),
        )

    def __repr__(self) -> str:
        return f"Supervised({self.inner!r})"
