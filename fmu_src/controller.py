"""Pus6Controller: the pus6 controllers as an FMI 2.0 co-simulation slave.

Inputs: the measured state ``x``, ``x_dot`` and the reference ``x_d``, ``x_d_dot``,
``x_d_ddot``. At each ``doStep(t, h)`` the controller samples its inputs at ``t`` and
publishes the forces to hold on ``[t, t + h)`` (zero-order hold): a master that steps the
controller before the plant (Gauss-Seidel) applies them without delay. Outputs: ``tau``
(N), the estimate ``dq_hat`` and the sliding variable ``s``.

Parameters: ``controller_kind`` (the law ID of a kind of :data:`pus6.control.registry.CONTROLLER_KINDS`:
0 digital ADE-NFTSM, 1 ADE-NFTSM as designed in continuous time, 2 NFTSM, 3 computed-torque PD,
4 boundary-layer SMC, then any kind registered), the gains of each kind as 6-vectors named
``<prefix>_<gain>`` (its FMU gains and their defaults in the registry), ``force_limit``
(N, 0 = none), ``period`` (the sampling period the digital design is made for; doStep must
use it), and the nominal mechanism parameters. All control laws come from ``pus6``.

Safety supervisor (docs/safety.md): ``supervisor = 1`` wraps the law in
:class:`pus6.safety.Supervised` with the limits ``supervisor_<limit>`` and the e-stop input
``estop`` (pressed when > 0.5); outputs ``supervisor_state``, ``trip_reason``, ``trip_time``,
``trip_index``, ``trip_value`` and the reference the law tracked, ``x_d_used``, ``x_d_dot_used``,
``x_d_ddot_used`` (the inputs until a trip, then the stop).

Feedback (docs/sensing.md): ``feedback = 0`` (default) uses the state inputs ``x``, ``x_dot``;
``feedback = 1`` the slider encoder readings ``d_meas`` (m, as the encoders report them:
quantisation and noise are the master's): the reading ``delay_samples`` steps old gives the
pose by the forward kinematics of the nominal model (Newton from the previous pose; here with
the library's continuation as fallback) and the rate by the filtered backward difference of
corner ``rate_cutoff`` (Hz) (:class:`pus6.hardware.PoseEstimator`); ``x_dot`` is read once,
at the first step, as the estimator's start rate. Outputs ``x_meas``, ``x_dot_meas``: the
pose and rate the law used.
"""

from __future__ import annotations

import math

import numpy as np
from common import (
    POSE,
    POSE_ACCELERATION,
    POSE_JERK,
    POSE_RATE,
    Pus6Slave,
    declare_mechanism_parameters,
    mechanism_parameters_of,
    scenario_parameter,
)
from pythonfmu import Fmi2Causality, Fmi2Variability

from pus6 import Mechanism
from pus6.control import Controller, Reference
from pus6.control.base import NO_FORCE_LIMIT
from pus6.control.registry import CONTROLLER_KINDS
from pus6.hardware import PoseEstimator
from pus6.hardware.sensing import DEFAULT_CUTOFF, DEFAULT_DELAY_SAMPLES, MAX_DELAY_SAMPLES
from pus6.interaction import Assistance
from pus6.interaction.assistance import (
    ASSISTANCE_MODES,
    ASSISTANCE_RULES,
    FMU_RULES,
    FORCE_SOURCES,
    AssistanceParameters,
    NormativeCycle,
    check_rules,
)
from pus6.interaction.assistance_kernels import MODE_CODES
from pus6.interaction.coupled import ASSIST_FIELDS
from pus6.interaction.harness import DEFAULT_STIFFNESS
from pus6.interaction.limit import InteractionLimit
from pus6.interaction.phase import SYNC_ROWS
from pus6.interaction.sample import assisted_reference
from pus6.safety import Supervised, SupervisorLimits
from pus6.safety.kernels import N_REASONS, STATUS_SIZE, supervisor_outputs
from pus6.safety.limits import UNBOUNDED_POSE
from pus6.scenario import Scenario

#: ``feedback``: the state inputs or the encoder readings.
FEEDBACK_STATE, FEEDBACK_ENCODERS = 0, 1


#: Supervisor parameters ``supervisor_<field>`` (fields of :class:`pus6.safety.SupervisorLimits`)
#: -> (unit, description, (min, max)); 6-vectors, then scalars. The stroke is the mechanism's
#: (``stroke_min``, ``stroke_max``), as :meth:`SupervisorLimits.for_mechanism` takes it.
SUPERVISOR_VECTORS = {
    "pose_min": (POSE, "workspace box, lower bounds (m, rad; -1e6 = none)", (-UNBOUNDED_POSE, UNBOUNDED_POSE)),
    "pose_max": (POSE, "workspace box, upper bounds (m, rad; 1e6 = none)", (-UNBOUNDED_POSE, UNBOUNDED_POSE)),
    "pose_margin": (POSE, "allowance kept inside the box (m, rad)", (0.0, None)),
    "rate_max": (POSE_RATE, "largest |pose rate| (m/s, rad/s)", (0.0, None)),
    "force_max": ("N", "largest |force demand| per actuator", (0.0, None)),
    "deceleration": (POSE_ACCELERATION, "deceleration limits of the stop (m/s2, rad/s2)", (0.0, None)),
    "jerk_max": (POSE_JERK, "jerk limits of the stop (m/s3, rad/s3)", (0.0, None)),
    "tracking_max": (POSE, "largest |x_d - x| (m, rad)", (0.0, None)),
    "tracking_rate_max": (POSE_RATE, "largest |x_d_dot - x_dot| (m/s, rad/s)", (0.0, None)),
    "saturation_force": ("N", "force beyond which a demand saturates the drives", (0.0, None)),
    "jump_allowance": (POSE, "a measured pose may move h rate_max plus this per step (m, rad)", (0.0, None)),
    "estimator_max": (POSE_RATE, "largest |x_dot - finite difference of x| (m/s, rad/s)", (0.0, None)),
}
SUPERVISOR_SCALARS = {
    "stroke_margin": ("m", "allowance kept inside the slider stroke", (0.0, None)),
    "condition_max": ("1", "largest condition number kappa", (1.0, None)),
    "saturation_time_max": ("s", "longest run of saturated force demands", (0.0, None)),
    "estimator_time_max": ("s", "longest run of estimator disagreement beyond estimator_max", (0.0, None)),
}
#: Outputs of the supervisor (pus6.safety.kernels.supervisor_outputs), in that order, -> (unit,
#: description, (min, max)). Integer-valued, but Real: they are the generated kernel's output vector,
#: which the native FMU writes and pus6's master reads with one fmi2GetReal (docs/fmu.md).
SUPERVISOR_OUTPUTS = {
    "supervisor_state": ("1", "0 off, 1 monitoring, 2 braking, 3 holding at rest", (0.0, 3.0)),
    "trip_reason": ("1", ("0 none, 1 e-stop, 2 workspace, 3 stroke, 4 rate, 5 force, 6 conditioning, 7 tracking, "
                          "8 rate tracking, 9 saturation, 10 sensor, 11 encoder jump, 12 estimator"),
                    (0.0, float(N_REASONS - 1))),
    "trip_time": ("s", "sample time of the trip (0 before one)", (0.0, None)),
    "trip_index": ("1", "axis, leg or actuator (1-6) of the trip; 0 for e-stop and conditioning", (0.0, 6.0)),
    "trip_value": (None, "the value that tripped it (m, rad, m/s, rad/s, N or -: no fixed unit)", (None, None)),
}
#: Units of the FMU gains ``<prefix>_<gain>`` of pus6's controller kinds, by gain name (the laws in
#: pus6.control.kernels). None (and any gain not named here, e.g. a registered plug-in kind's) for a
#: gain with no fixed unit: r1, r2, k2 and k4 scale terms raised to the law's exponents phi1, phi2, k1.
GAIN_UNITS = {
    "r1": None, "r2": None, "phi1": "1", "phi2": "1", "k1": "1", "k2": None, "k3": "1/s2", "k4": None,
    "delta": POSE, "bandwidth": "rad/s", "damping": "1",
    "kp": "1/s2", "kd": "1/s", "lam": "1/s", "K": POSE_ACCELERATION, "phi": POSE_RATE, "eta": "1/s",
}


_STIFFNESS, _DAMPING = ("N/m",) * 3 + ("N.m/rad",) * 3, ("N.s/m",) * 3 + ("N.m.s/rad",) * 3
#: Units and meaning of the assistance parameters ``assistance_<field>``, one per rule of
#: :data:`pus6.interaction.assistance.FMU_RULES` (docs/assistance.md).
ASSISTANCE_UNITS = {
    "admittance_mass": (("kg",) * 3 + ("kg.m2",) * 3, "admittance's virtual mass M_a per pose axis"),
    "admittance_damping": (_DAMPING, "admittance's damping D_a per pose axis"),
    "field_stiffness": (_STIFFNESS, "assist-as-needed: the force field's stiffness K_f at gain 1"),
    "field_damping": (_DAMPING, "assist-as-needed: the force field's damping D_f at gain 1"),
    "gain_initial": ("1", "assist-as-needed: the field's gain g at the start"),
    "gain_max": ("1", "assist-as-needed: the gain's bound"),
    "forgetting": ("1", "assist-as-needed: share of g kept per stride without error"),
    "learning": ("1", "assist-as-needed: gain added per stride per unit of normalised error"),
    "error_scale": (POSE, "assist-as-needed: the error per axis that counts as one unit (0: axis left out)"),
    "sync_bandwidth": ("Hz", "assistance_sync 1: the phase estimator's bandwidth"),
    "stride_time": ("s", "the normative stride time T: the learning's time unit, robot_phase = t / T"),
    "harness_stiffness": (_STIFFNESS, "the harness stiffness K_h of the child's pose estimate x_meas + f / K_h"),
    "gait_mean": (POSE, "assistance_sync 1: the normative gait's mean pose"),
    "cycle_real": (POSE, (f"assistance_sync 1: the normative cycle's Fourier coefficients about the mean, real parts "
                          f"(rows: harmonics 0..{SYNC_ROWS - 1}, row 1 zero; columns: pose axes)")),
    "cycle_imag": (POSE, "assistance_sync 1: the normative cycle's Fourier coefficients, imaginary parts"),
    "ramp_duration": ("s", "assistance_sync 1: how long the normative gait's ramp-in lasts (0: none)"),
    "sync_weights": (("1/m2",) * 3 + ("1/rad2",) * 3, ("assistance_sync 1: the phase error's axis weights, "
                                                       "1 / amplitude^2 of the cycle (0 leaves an axis out)")),
}
#: ``assistance_mode``'s description.
ASSISTANCE_MODE_TEXT = ("the assistance without child_scenario (docs/assistance.md): "
                        + ", ".join(f"{code} {mode}" for mode, code in MODE_CODES.items())
                        + " (0 without assistance_sync: the reference inputs as they are); the reference from the F/T reading f_meas (or the "
                        "disturbance estimate) and the normative gait on the inputs x_d, x_d_dot")


def _assistance_defaults() -> dict[str, np.ndarray | float]:
    """Start values of the assistance parameters: pus6's defaults, a 1-s stride, the default harness and no
    normative cycle (a flat gait)."""
    defaults = AssistanceParameters()
    values = {rule.field: getattr(defaults, rule.field, None) for rule in FMU_RULES}
    values |= {"stride_time": 1.0, "harness_stiffness": DEFAULT_STIFFNESS, "gait_mean": np.zeros(6),
               "cycle_real": np.zeros((SYNC_ROWS, 6)), "cycle_imag": np.zeros((SYNC_ROWS, 6)), "ramp_duration": 0.0,
               "sync_weights": np.zeros(6)}
    return {name: np.array(value, dtype=float) if np.ndim(value) else float(value) for name, value in values.items()}


def _supervisor_defaults() -> dict[str, np.ndarray | float]:
    """Start values of the supervisor parameters: pus6's defaults (the box unbounded)."""
    limits = SupervisorLimits()
    values = {name: np.array(getattr(limits, name), dtype=float) for name in SUPERVISOR_VECTORS}
    values["pose_min"], values["pose_max"] = np.full(6, -UNBOUNDED_POSE), np.full(6, UNBOUNDED_POSE)
    return {**values, **{name: float(getattr(limits, name)) for name in SUPERVISOR_SCALARS}}


class Pus6Controller(Pus6Slave):
    """Sampled controller of the 6-PUS mechanism (nominal model inside)."""

    #: The digital design holds only at its ``period``: any other step is discarded.
    variable_step = False

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.description = "ADE-NFTSM and baseline controllers for the 6-PUS mechanism (pus6), FMI 2.0 CS"
        P, I, O = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output
        fixed, continuous = Fmi2Variability.fixed, Fmi2Variability.continuous
        kinds = ", ".join(f"{CONTROLLER_KINDS.law_id(name)} {name}" for name in CONTROLLER_KINDS)
        self.declare_integer("controller_kind", 0, f"controller: {kinds}", (0, len(CONTROLLER_KINDS) - 1))
        self._declare_gains()
        self.declare("period", 1e-3, P, fixed, "s", "sampling period of the digital design (= communication step)",
                     limits=(0.0, None))
        self.declare("force_limit", np.full(6, NO_FORCE_LIMIT), P, fixed, "N",
                     f"actuator force limits ({NO_FORCE_LIMIT:g} = no limit)", limits=(0.0, None))
        declare_mechanism_parameters(self)
        self.declare_integer("euler_rates", 0, "Euler-rate map: 0 exact omega = E rates, 1 paper omega = rates",
                             (0, 1))
        self.declare_integer("feedback", FEEDBACK_STATE, "feedback: 0 state inputs x, x_dot; 1 encoder readings d_meas",
                             (FEEDBACK_STATE, FEEDBACK_ENCODERS))
        self.declare_integer("delay_samples", DEFAULT_DELAY_SAMPLES,
                             f"feedback 1: the reading used is this many steps old (0..{MAX_DELAY_SAMPLES})",
                             (0, MAX_DELAY_SAMPLES))
        self.declare("rate_cutoff", DEFAULT_CUTOFF, P, fixed, "Hz", "feedback 1: corner of the rate filter (Hz)",
                     limits=(0.0, None))
        for name, unit, text in (("x", POSE, "measured pose (m, rad)"),
                                 ("x_dot", POSE_RATE, "measured pose rate (m/s, rad/s)"),
                                 ("x_d", POSE, "desired pose (m, rad)"),
                                 ("x_d_dot", POSE_RATE, "desired pose rate (m/s, rad/s)"),
                                 ("x_d_ddot", POSE_ACCELERATION, "desired pose acceleration (m/s2, rad/s2)")):
            self.declare(name, np.zeros(6), I, continuous, unit, text)
        self.declare("d_meas", np.zeros(6), I, continuous, "m", "encoder readings of the slider positions (feedback 1)")
        self.declare("tau", np.zeros(6), O, continuous, "N", "actuator forces, held until the next step")
        self.declare("dq_hat", np.zeros(6), O, continuous, POSE_ACCELERATION,
                     "estimated lumped uncertainty (m/s2, rad/s2)")
        self.declare("s", np.zeros(6), O, continuous, POSE,
                     "sliding variable (m, rad; m/s, rad/s for computed-torque and smc)")
        self._declare_supervisor()
        self.declare("x_meas", np.zeros(6), O, continuous, POSE, "pose the law used (m, rad)")
        self.declare("x_dot_meas", np.zeros(6), O, continuous, POSE_RATE, "pose rate the law used (m/s, rad/s)")
        self._declare_child()
        self.controller: Controller | None = None
        self.state = np.zeros(0)
        self.estimator: PoseEstimator | None = None
        self.started = False

    def _declare_gains(self) -> None:
        """The FMU gains of every controller kind, with their units (:data:`GAIN_UNITS`) and the
        bounds of the kind's rules (an exclusive bound is written as the nearest inclusive one)."""
        P, fixed = Fmi2Causality.parameter, Fmi2Variability.fixed
        for kind in CONTROLLER_KINDS.values():
            bounds = {rule.name: (rule.lower, rule.upper) for rule in kind.rules}
            for gain, value in kind.fmu_defaults().items():
                unit = GAIN_UNITS.get(gain)
                text = f"{kind.name} gain {gain} per axis" + ("" if unit else " (no fixed unit)")
                self.declare(f"{kind.prefix}_{gain}", value, P, fixed, unit, text,
                             limits=bounds.get(gain, (None, None)))

    def _declare_supervisor(self) -> None:
        """The safety supervisor's switch, limits, e-stop input and outputs (docs/safety.md)."""
        P, fixed = Fmi2Causality.parameter, Fmi2Variability.fixed
        self.declare_integer("supervisor", 0, "safety supervisor: 0 off, 1 on (docs/safety.md)", (0, 1))
        defaults = _supervisor_defaults()
        for name, (unit, text, limits) in {**SUPERVISOR_VECTORS, **SUPERVISOR_SCALARS}.items():
            self.declare(f"supervisor_{name}", defaults[name], P, fixed, unit, f"supervisor: {text}", limits=limits)
        self.declare("estop", 0.0, Fmi2Causality.input, Fmi2Variability.discrete, "1",
                     "e-stop (supervisor 1): pressed when > 0.5; latches the supervisor")
        for name, (unit, text, limits) in SUPERVISOR_OUTPUTS.items():
            self.declare(name, 0.0, Fmi2Causality.output, Fmi2Variability.discrete, unit, text, limits=limits)
        for name, unit, text in (("x_d_used", POSE, "pose (m, rad)"), ("x_d_dot_used", POSE_RATE, "rate (m/s, rad/s)"),
                                 ("x_d_ddot_used", POSE_ACCELERATION, "acceleration (m/s2, rad/s2)")):
            self.declare(name, np.zeros(6), Fmi2Causality.output, Fmi2Variability.continuous, unit,
                         f"reference {text} the law tracked: the input, or the supervisor's stop after a trip")

    def _declare_child(self) -> None:
        """The assistance by ``assistance_*`` parameters or ``child_scenario``, the F/T reading ``f_meas`` in and
        the assistance's state out (docs/fmu.md)."""
        P, O, fixed, continuous = Fmi2Causality.parameter, Fmi2Causality.output, Fmi2Variability.fixed, \
            Fmi2Variability.continuous
        self.declare_integer("assistance_mode", 0, ASSISTANCE_MODE_TEXT, (0, len(ASSISTANCE_MODES) - 1))
        self.declare_integer("assistance_force_source", 0, "assistance_mode 1, 2: the interaction force from "
                             + ", ".join(f"{code} the {source}" for code, source in enumerate(FORCE_SOURCES))
                             + " (the F/T reading f_meas, or M(x) dq_hat of the previous sample)",
                             (0, len(FORCE_SOURCES) - 1))
        self.declare_integer("assistance_sync", 0, "the assistance's normative gait at the child's phase, estimated "
                             "from the child's pose (1), or on its clock, the inputs x_d ... (0): the assistance_gait_*, "
                             "assistance_cycle_* and assistance_sync_* parameters give the gait; with assistance_mode 0 "
                             "too (position mode, synchronised)", (0, 1))
        defaults = _assistance_defaults()
        for rule in FMU_RULES:
            unit, text = ASSISTANCE_UNITS[rule.field]
            self.declare(f"assistance_{rule.field}", defaults[rule.field], P, fixed, unit, text,
                         limits=(None if rule.lower == -math.inf else rule.lower,
                                 None if rule.upper == math.inf else rule.upper))
        self.declare("f_meas", np.zeros(6), Fmi2Causality.input, continuous, ("N",) * 3 + ("N.m",) * 3,
                     "the F/T sensor's reading, the harness's wrench on the platform at P (N, N m)")
        for name, field, unit in (("assist_gain", "gain", "1"), ("robot_phase", "robot_phase", "1"),
                                  ("robot_cadence", "robot_cadence", "Hz")):
            self.declare(name, 0.0, O, continuous, unit, ASSIST_FIELDS[field])
        self.declare_string("child_scenario", "", CHILD_TEXT)  # the Python kind's only: last

    def _assistance(self) -> Assistance | None:
        """The assistance of ``child_scenario`` or of the ``assistance_*`` parameters (None for neither), its
        reference started at the first step (:meth:`_assisted`)."""
        if self.scenario is not None:
            if self.assistance_mode != 0:
                raise ValueError(f"parameter assistance_mode = {self.assistance_mode} with a child_scenario, whose "
                                 "[assistance] is the assistance: give one of them")
            child = self.scenario.child
            return Assistance(child.assistance, self.scenario.trajectory(), np.asarray(child.harness.stiffness),
                              self.period, np.zeros(6), np.zeros(6))
        modes = {code: mode for mode, code in MODE_CODES.items()}
        if self.assistance_mode not in modes:
            raise ValueError(f"parameter assistance_mode must be 0..{len(modes) - 1}, got {self.assistance_mode}")
        if not 0 <= self.assistance_force_source < len(FORCE_SOURCES):
            raise ValueError(f"parameter assistance_force_source must be 0..{len(FORCE_SOURCES) - 1}, got "
                             f"{self.assistance_force_source}")
        if self.assistance_sync not in (0, 1):
            raise ValueError(f"parameter assistance_sync must be 0 (off) or 1 (on), got {self.assistance_sync}")
        if self.assistance_mode == 0 and not self.assistance_sync:
            return None
        values = check_rules(FMU_RULES, {rule.field: getattr(self, f"assistance_{rule.field}") for rule in FMU_RULES})
        parameters = AssistanceParameters(mode=modes[self.assistance_mode],
                                          force_source=FORCE_SOURCES[self.assistance_force_source],
                                          sync=bool(self.assistance_sync),
                                          **{rule.field: values[rule.field] for rule in ASSISTANCE_RULES})
        normative = weights = None
        if self.assistance_sync:
            normative = NormativeCycle(values["stride_time"], values["gait_mean"],
                                       values["cycle_real"] + 1j * values["cycle_imag"], values["ramp_duration"])
            weights = values["sync_weights"]
        return Assistance(parameters, normative, values["harness_stiffness"], self.period, np.zeros(6), np.zeros(6),
                          stride_time=values["stride_time"], sync_weights=weights)

    def _child(self) -> Scenario | None:
        """The scenario of ``child_scenario`` (None if empty); its step must be the ``period``."""
        if not self.child_scenario:
            return None
        scenario = scenario_parameter(self, "child_scenario", True)
        if abs(scenario.step - self.period) > 1e-9 * self.period:
            raise ValueError(f"parameter child_scenario: its step {scenario.step:g} s is not the period "
                             f"{self.period:g} s")
        if scenario.child.force_limit is not None and self.supervisor != 1:
            raise ValueError("parameter child_scenario: its interaction_force_max needs the supervisor (supervisor = 1)")
        return scenario

    def _supervised(self, controller: Controller, model: Mechanism) -> Controller:
        """``controller`` under the supervisor with the FMU's limits (``supervisor = 1``); the child scenario's
        interaction-force limit is one of its e-stops (:class:`pus6.interaction.limit.InteractionLimit`)."""
        if self.supervisor not in (0, 1):
            raise ValueError(f"parameter supervisor must be 0 (off) or 1 (on), got {self.supervisor}")
        if self.supervisor == 0:
            return controller
        values = {name: np.array(getattr(self, f"supervisor_{name}")) for name in SUPERVISOR_VECTORS}
        values.update({name: float(getattr(self, f"supervisor_{name}")) for name in SUPERVISOR_SCALARS})
        try:
            limits = SupervisorLimits.for_mechanism(model, **values)
        except ValueError as exc:
            raise ValueError(f"supervisor parameters: {exc}") from None
        limit = None if self.scenario is None else self.scenario.child.force_limit
        self.interaction = None if limit is None else InteractionLimit(limit, self._estop_pressed)
        return Supervised(controller, limits, estop=self.interaction or self._estop_pressed)

    def _estop_pressed(self, t: float) -> bool:
        """The e-stop input at this step (a NaN is refused, as the native FMU refuses it)."""
        self.check_finite("estop")
        return self.estop > 0.5

    def _report_supervisor(self, t: float, reference: Reference) -> None:
        """The supervisor outputs and the tracked reference after the step at ``t`` (s)."""
        tracked = self.controller.tracked_reference(t, self.state, reference)
        self.x_d_used[:] = tracked.x_d
        self.x_d_dot_used[:] = tracked.x_d_dot
        self.x_d_ddot_used[:] = tracked.x_d_ddot
        if self.supervisor == 1:
            values = supervisor_outputs(self.state[-STATUS_SIZE:], t)
            for name, value in zip(SUPERVISOR_OUTPUTS, values):
                setattr(self, name, float(value))

    def initialise(self) -> None:
        if not 0 <= self.controller_kind < len(CONTROLLER_KINDS):
            raise ValueError(
                f"parameter controller_kind must be 0..{len(CONTROLLER_KINDS) - 1}, got {self.controller_kind}"
            )
        if self.euler_rates not in (0, 1):
            raise ValueError(f"parameter euler_rates must be 0 (exact) or 1 (paper), got {self.euler_rates}")
        kind = CONTROLLER_KINDS.by_law_id(self.controller_kind)
        model = Mechanism(mechanism_parameters_of(self), euler_rates="exact" if self.euler_rates == 0 else "paper")
        values = {gain: np.array(getattr(self, f"{kind.prefix}_{gain}")) for gain in kind.fmu_gains}
        controller = kind.build(model, self.period, values)
        limit = np.array(self.force_limit)
        if np.any(limit < 0) or not np.isfinite(limit).all():
            raise ValueError(f"parameter force_limit must be >= 0 ({NO_FORCE_LIMIT:g} = none), got {limit.tolist()}")
        unlimited = limit == NO_FORCE_LIMIT
        if not unlimited.all():
            controller = controller.with_force_limit(np.where(unlimited, np.inf, limit))
        self.scenario, self.interaction = self._child(), None
        self.assistance, self.assistance_started = self._assistance(), False
        controller = self._supervised(controller, model)
        self.dq_hat[:] = 0.0
        self.controller = controller
        for name in SUPERVISOR_OUTPUTS:
            setattr(self, name, 0.0)
        self.state = controller.initial_state()
        self.estimator = self._estimator(model)
        self.started = False

    def _estimator(self, model: Mechanism) -> PoseEstimator | None:
        """The pose and rate estimator of ``feedback = 1`` (None for the state inputs)."""
        if self.feedback not in (FEEDBACK_STATE, FEEDBACK_ENCODERS):
            raise ValueError(f"parameter feedback must be 0 (state) or 1 (encoders), got {self.feedback}")
        if not 0 <= self.delay_samples <= MAX_DELAY_SAMPLES:
            raise ValueError(f"parameter delay_samples must be 0..{MAX_DELAY_SAMPLES}, got {self.delay_samples}")
        if not (math.isfinite(self.rate_cutoff) and self.rate_cutoff > 0):
            raise ValueError(f"parameter rate_cutoff must be a finite number > 0 (Hz), got {self.rate_cutoff!r}")
        if self.feedback == FEEDBACK_STATE:
            return None
        return PoseEstimator(model, self.period, self.delay_samples, self.rate_cutoff)

    def _feedback(self, step_size: float) -> tuple[np.ndarray, np.ndarray]:
        """The pose and rate the law uses at this step (state inputs or encoder estimate)."""
        if self.estimator is None:
            return np.array(self.x), np.array(self.x_dot)
        if abs(step_size - self.period) > 1e-9 * max(step_size, self.period):
            raise ValueError(f"feedback 1 estimates rates at the period {self.period:g} s, stepped with {step_size:g} s")
        if not self.started:
            self.check_finite("x_dot")
            self.estimator.reset(np.array(self.x_dot))
            self.started = True
        return self.estimator.update(np.array(self.d_meas))

    def step(self, current_time: float, step_size: float) -> None:
        measured = ("x", "x_dot") if self.estimator is None else ("d_meas",)
        self.check_finite(*measured, "x_d", "x_d_dot", "x_d_ddot")
        reference = Reference(np.array(self.x_d), np.array(self.x_d_dot), np.array(self.x_d_ddot))
        x, x_dot = self._feedback(step_size)
        if self.assistance is not None:
            reference = self._assisted(current_time, reference, x)
        out, self.state = self.controller.sample(current_time, self.state, x, x_dot, reference, step_size)
        self.x_meas[:] = x
        self.x_dot_meas[:] = x_dot
        self.tau[:] = out.tau
        self.dq_hat[:] = out.dq_hat
        self.s[:] = out.s
        self._report_supervisor(current_time, reference)
        if self.assistance is not None:
            self.assist_gain = self.assistance.gain
            self.robot_phase, self.robot_cadence = self.assistance.phase

    def _assisted(self, t: float, clock: Reference, x_meas: np.ndarray) -> Reference:
        """The assistance's reference at ``t`` (s) from the normative ``clock`` reference, the F/T reading
        and the pose the law uses (:func:`pus6.interaction.sample.assisted_reference`); the assistance starts
        at the first step from the state inputs ``x``, ``x_dot``."""
        self.check_finite("f_meas")
        if not self.assistance_started:
            self.check_finite("x", "x_dot")
            self.assistance.start(np.array(self.x), np.array(self.x_dot))
            self.assistance_started = True
        reading = np.array(self.f_meas)
        if self.interaction is not None:
            self.interaction.note(t, float(np.linalg.norm(reading[:3])))
        return assisted_reference(self.assistance, self.controller.model, t, clock, x_meas, reading,
                                  np.array(self.dq_hat))


#: ``child_scenario``'s description.
CHILD_TEXT = ("the child in the loop (docs/fmu.md): a pus6 scenario as TOML text; the controller takes its "
              "[assistance] mode on the inputs x_d (the normative gait), its trajectory (the normative gait at the "
              "estimated phase) and its interaction_force_max (an e-stop of the supervisor); empty: no child")
