"""Pus6Plant: the 6-PUS mechanism (true plant) as an FMI 2.0 co-simulation slave.

Inputs ``tau[1..6]`` (N) and ``wrench[1..6]`` (force N at P, moment N m, world frame), held
over each communication step; outputs the state ``x``, ``x_dot``, the slider positions ``d``
and rates ``d_dot``, the true lumped uncertainty ``dq`` (Eq. 31, at the current state and
inputs) and ``jacobian_condition``. Parameters: every field of
:class:`pus6.MechanismParameters`, the modelling error ``eps_M, eps_C, eps_G``, the initial
state, the integrator's maximum step and the drive model (``drives``, ``drive_*``). All physics
comes from ``pus6``: :meth:`pus6.Mechanism.integrate_held` (compiled RK4) between communication
points, or with ``drives = 1`` :func:`pus6.hardware.actuation.advance` (the drives of
:class:`pus6.hardware.Actuation` between ``tau`` and the sliders, as the in-process loop runs them), whose
recorded signals (:data:`pus6.hardware.actuation.ACTUATION_SIGNALS`) are outputs too.
"""

from __future__ import annotations

import math

import numpy as np
from common import (
    POSE,
    POSE_ACCELERATION,
    POSE_RATE,
    WRENCH,
    Pus6Slave,
    actuation_of,
    declare_drive_parameters,
    declare_mechanism_parameters,
    mechanism_parameters_of,
    scenario_parameter,
)
from pythonfmu import Fmi2Causality, Fmi2Variability

from pus6 import Mechanism, MechanismParameters, ModelError
from pus6.control import lumped_uncertainty
from pus6.fmi.parameters import child_samples
from pus6.hardware import actuation as drives
from pus6.hardware import actuation_kernels
from pus6.interaction import ChildParameters, ForceSensor, HarnessParameters
from pus6.interaction import kernels as interaction_kernels
from pus6.interaction.coupled import (
    ASSIST_FIELDS,
    BODY_ARRAYS,
    CHILD_SIGNALS,
    SubstepGait,
    WantedGait,
    check_body,
    coupled_drive_step,
    coupled_step,
    coupled_step_with,
    free_child_step,
)
from pus6.interaction.sample import child_effort, child_phase, harness_reading, sample_times
from pus6.model.dynamics import MAX_RK4_STEP, rk4_substeps
from pus6.scenario import Scenario


class Pus6Plant(Pus6Slave):
    """The 6-PUS mechanism with modelling error, integrated between communication points."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.description = "6-PUS pelvis-support mechanism (pus6), virtual-work dynamics, FMI 2.0 CS"
        P, I, O = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output
        fixed, continuous = Fmi2Variability.fixed, Fmi2Variability.continuous
        declare_mechanism_parameters(self)
        for name, text in (("eps_M", "mass matrix"), ("eps_C", "velocity-product term"), ("eps_G", "gravity")):
            self.declare(name, 0.0, P, fixed, "1", f"relative modelling error of the {text} (Eq. 29)")
        self.declare("x0", MechanismParameters.paper().home_pose, P, fixed, POSE, "initial pose (m, rad)")
        self.declare("x_dot0", np.zeros(6), P, fixed, POSE_RATE, "initial pose rate (m/s, rad/s)")
        self.declare("max_step", MAX_RK4_STEP, P, fixed, "s", "largest RK4 step inside a communication step",
                     limits=(0.0, None))
        self.declare_integer("euler_rates", 0, "Euler-rate map: 0 exact omega = E rates, 1 paper omega = rates",
                             (0, 1))
        self.declare("tau", np.zeros(6), I, continuous, "N", "actuator forces along the rails")
        self.declare("wrench", np.zeros(6), I, continuous, WRENCH, "external force (N) and moment (N m) at P")
        self.declare("x", np.zeros(6), O, continuous, POSE, "pose (m, rad)")
        self.declare("x_dot", np.zeros(6), O, continuous, POSE_RATE, "pose rate (m/s, rad/s)")
        self.declare(
            "dq", np.zeros(6), O, continuous, POSE_ACCELERATION,
            "true lumped uncertainty, Eq. 31 (m/s2, rad/s2), at the current state and inputs",
            compute=self.lumped_uncertainty, depends_on=("tau", "wrench"),
        )
        self.declare("d", np.zeros(6), O, continuous, "m", "slider positions")
        self.declare("d_dot", np.zeros(6), O, continuous, "m/s", "slider rates", compute=self.slider_rates)
        self.declare(
            "jacobian_condition", 0.0, O, continuous, "1", "condition number of J_inv", compute=self.condition_number,
            limits=(0.0, None),
        )
        declare_drive_parameters(self)
        self._declare_drive_outputs()
        self._declare_child_body()
        self._declare_child()
        self.child: PlantChild | None = None  # with child_scenario
        self.body: tuple[np.ndarray, ...] | None = None  # with child_body = 1: the arrays of BODY_ARRAYS
        self._next_body: tuple[np.ndarray, np.ndarray] = (np.zeros(6), np.zeros(6))  # the child after the step
        self.plant: Mechanism | None = None
        self.model: Mechanism | None = None
        self.actuation: drives.Actuation | None = None  # with drives = 1
        self.drive_state: drives.DriveState | None = None  # from the first step on
        self._dq_cache: tuple[tuple[float, ...], np.ndarray] | None = None
        self._drive_cache: tuple[tuple[float, ...], tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]] | None = None
        self._steps = 0  # steps taken: the drives' state changes with each

    def _declare_child_body(self) -> None:
        """``child_body`` and its parameters and inputs (both kinds, docs/fmu.md), and the child's state ``y``,
        ``y_dot`` (with ``child_body = 1`` or ``child_scenario``; 0 without)."""
        P, I, O = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output
        fixed, continuous = Fmi2Variability.fixed, Fmi2Variability.continuous
        self.declare_integer("child_body", 0, CHILD_BODY_TEXT, (0, 1))
        harness = HarnessParameters()
        defaults = (harness.k, harness.d, *ChildParameters().kernel_arguments())  # ChildCoupling's order
        for (name, demand), value in zip(BODY_ARRAYS.items(), defaults):
            unit, what = _BODY_UNITS[name]
            self.declare(name, value, P, fixed, unit, f"{what} ({demand}; with child_body = 1)")
        for name, unit, what in (("pose", POSE, "pose (m, rad)"), ("rate", POSE_RATE, "rate (m/s, rad/s)"),
                                 ("acceleration", POSE_ACCELERATION, "acceleration (m/s2, rad/s2)")):
            self.declare(f"child_wanted_{name}", np.zeros((3, 6)), I, continuous, unit,
                         f"the child's wanted {what} at t, t + h/2 and t + h of the coming step (rows; with "
                         "child_body = 1; in initialisation: row 1 is the child's start)")
        self.declare("child_strength", np.ones(3), I, continuous, "1",
                     "the child's strength at t, t + h/2 and t + h of the coming step (with child_body = 1)")
        for name, unit in (("y", POSE), ("y_dot", POSE_RATE)):
            self.declare(name, np.zeros(6), O, continuous, unit, CHILD_SIGNALS[name])

    def _declare_child(self) -> None:
        """``child_scenario`` and the child's outputs (:data:`pus6.interaction.coupled.CHILD_SIGNALS`; 0 without)."""
        O, continuous = Fmi2Causality.output, Fmi2Variability.continuous
        self.declare_string("child_scenario", "", CHILD_TEXT)
        for name, unit in (("y_free", POSE), ("f_int", WRENCH), ("f_meas", WRENCH), ("f_own", WRENCH)):
            self.declare(name, np.zeros(6), O, continuous, unit, CHILD_SIGNALS[name], python_only=True)
        for name, unit in (("child_phase", "1"), ("robot_power", "W"), ("own_power", "W")):
            self.declare(name, 0.0, O, continuous, unit, ASSIST_FIELDS[name], python_only=True)

    def _declare_drive_outputs(self) -> None:
        """The drives' signals (:data:`pus6.hardware.actuation.ACTUATION_SIGNALS` but ``d_dot``, already an
        output) and their current-loop state ``drive_lag``; with ``drives = 0`` ``tau_applied`` and
        ``drive_lag`` are ``tau``, the others 0."""
        O, continuous = Fmi2Causality.output, Fmi2Variability.continuous
        for name, unit in (("tau_applied", "N"), ("friction", "N"), ("speed_limited", "1")):
            self.declare(name, np.zeros(6), O, continuous, unit, drives.ACTUATION_SIGNALS[name],
                         compute=lambda n=name: self.drive_signals()[1][n], depends_on=("tau",))
        for name in ("actuator_work", "friction_loss"):
            self.declare(name, np.zeros(6), O, continuous, "J", drives.ACTUATION_SIGNALS[name])
        self.declare("drive_lag", np.zeros(6), O, continuous, "N",
                     "current-loop output at the communication point, before the speed limiter (the drives' state; "
                     "before the first step the saturated tau)", compute=lambda: self.drive_signals()[0],
                     depends_on=("tau",))

    def initialise(self) -> None:
        params = mechanism_parameters_of(self)
        if self.euler_rates not in (0, 1):
            raise ValueError(f"parameter euler_rates must be 0 (exact) or 1 (paper), got {self.euler_rates}")
        if not (math.isfinite(self.max_step) and self.max_step > 0):
            raise ValueError(f"parameter max_step must be positive, got {self.max_step}")
        self.model = Mechanism(params, euler_rates="exact" if self.euler_rates == 0 else "paper")
        self.plant = Mechanism(params, self.model.euler_rates, ModelError(self.eps_M, self.eps_C, self.eps_G))
        self.check_finite("x0", "x_dot0")
        self._set_state(np.array(self.x0), np.array(self.x_dot0))
        self.actuation, self.drive_state, self._drive_cache = None, None, None
        if self.drives not in (0, 1):
            raise ValueError(f"parameter drives must be 0 (ideal actuators) or 1 (the drive model), got {self.drives}")
        if self.drives:
            self.actuation = actuation_of(self)
            self.actuation.check_stroke(self.x, self.d.copy(), " at the start")
        self.child, self.body = None, None
        if self.child_body not in (0, 1):
            raise ValueError(f"parameter child_body must be 0 (no child) or 1 (the child's body), got {self.child_body}")
        if self.child_body:
            self._start_child_body()
        if self.child_scenario:
            if self.max_step != MAX_RK4_STEP:
                raise ValueError(f"parameter max_step must stay {MAX_RK4_STEP:g} s with child_scenario (the child's "
                                 f"steps are the in-process loop's), got {self.max_step:g} s")
            self.child = PlantChild(scenario_parameter(self, "child_scenario", True), self.plant, self.actuation)
            self.child.publish(self, self.x, self.x_dot)

    def _start_child_body(self) -> None:
        """With ``child_body = 1``: check its parameters, start the child at ``child_wanted_*`` row 1."""
        if self.child_scenario or self.drives:
            raise ValueError("parameter child_body = 1 goes with drives = 0 and no child_scenario (child_scenario "
                             f"{'is set' if self.child_scenario else 'is empty'}, drives = {self.drives})")
        self.body = check_body({name: getattr(self, name) for name in BODY_ARRAYS})
        self.check_finite("child_wanted_pose", "child_wanted_rate")
        self.y[:], self.y_dot[:] = self.child_wanted_pose[0], self.child_wanted_rate[0]

    def _child_body_step(self, step_size: float) -> tuple[np.ndarray, np.ndarray]:
        """Platform and child one coupled RK4 step of ``step_size`` (s) (:func:`coupled_step_with`); the child's
        state is stored by :meth:`step` with the platform's."""
        if rk4_substeps(step_size, self.max_step) != 1:  # the substeps' rule, with its tolerance
            raise ValueError(f"with child_body = 1 the plant takes one coupled RK4 step per communication step: "
                             f"the step {step_size!r} s must be <= max_step = {self.max_step:g} s")
        self.check_finite("child_wanted_pose", "child_wanted_rate", "child_wanted_acceleration", "child_strength")
        stages = np.ascontiguousarray(np.stack([self.child_wanted_pose, self.child_wanted_rate,
                                                self.child_wanted_acceleration], axis=1))
        x, x_dot, y, y_dot = coupled_step_with(self.plant, self.body, stages, np.array(self.child_strength), self.x,
                                               self.x_dot, self.y, self.y_dot, np.array(self.tau),
                                               np.array(self.wrench), step_size)
        self._next_body = (y, y_dot)
        return x, x_dot

    def step(self, current_time: float, step_size: float) -> None:
        self.check_finite("tau", "wrench")
        if self.body is not None:
            x, x_dot = self._child_body_step(step_size)
        elif self.child is not None:
            x, x_dot = self.child.step(self, current_time, step_size)
        elif self.actuation is None:
            substeps = rk4_substeps(step_size, self.max_step)
            x, x_dot = self.plant.integrate_held(self.x, self.x_dot, self.tau, self.wrench, step_size, substeps)
        else:
            x, x_dot, self.drive_state = drives.advance(
                self.plant, self.actuation, self.x, self.x_dot, self._drive_state(), self.tau, self.wrench, step_size,
                self._drive_substeps(step_size),
            )
            self.actuator_work[:], self.friction_loss[:] = self.drive_state.work, self.drive_state.loss
            self._steps += 1
        self.plant.check_conditioning(x)  # beyond the condition limit: an error, the step fails
        self._set_state(x, x_dot)
        if self.body is not None:
            self.y[:], self.y_dot[:] = self._next_body
        if self.child is not None:
            self.child.advance(self)
            self.child.publish(self, x, x_dot)

    def _drive_state(self) -> drives.DriveState:
        """The drives' state at the current communication point: before the first step the current loop
        delivers the saturated ``tau`` (:meth:`pus6.hardware.actuation.DriveState.start`)."""
        return self.drive_state or drives.DriveState.start(self.actuation, np.array(self.tau))

    def _drive_substeps(self, step_size: float) -> int:
        """RK4 substeps of a step under the drives: each at most ``max_step`` and the shortest time constant
        of the drives on the lightest slider-space inertia at the current pose, as in-process
        (:func:`pus6.hardware.actuation_kernels.pose_substeps`, equal to it for ``max_step`` = 1 ms)."""
        kernel = self.plant.kernel_data()
        mass = actuation_kernels.slider_space_mass(self.x, kernel.packed, kernel.exact, kernel.scale)
        return rk4_substeps(step_size, actuation_kernels.shortest_time_constant(
            float(mass), self.actuation.kernel_arguments(), self.max_step))

    def _set_state(self, x: np.ndarray, x_dot: np.ndarray) -> None:
        """Store the state and update the outputs that depend on it (raises if unreachable)."""
        self.d[:] = self.plant.inverse_kinematics(x)
        self.x[:] = x
        self.x_dot[:] = x_dot

    def slider_rates(self) -> np.ndarray:
        """``d_dot = J x_dot`` (m/s) at the current state, computed when read."""
        return np.zeros(6) if self.plant is None else self.plant.slider_velocities(self.x, self.x_dot)

    def condition_number(self) -> np.ndarray:
        """Condition number of ``J_inv`` at the current pose, computed when read."""
        return np.array(0.0 if self.plant is None else self.plant.condition_number(self.x))

    def lumped_uncertainty(self) -> np.ndarray:
        """``dq`` at the current state under the current inputs (recomputed only when they change)."""
        if self.plant is None:  # read before initialisation
            return np.zeros(6)
        key = (*self.x, *self.x_dot, *self.tau, *self.wrench, *self.y, *self.y_dot, self._steps)
        if self._dq_cache is None or self._dq_cache[0] != key:
            # the harness's wrench is part of the external wrench
            wrench = np.array(self.wrench) if self.child is None else self.wrench + self.child.harness_wrench
            if self.body is not None:
                phi = interaction_kernels.harness_force(self.x, self.x_dot, self.y, self.y_dot, *self.body[:2])
                wrench = self.wrench + interaction_kernels.platform_wrench(self.x, phi, self.plant.kernel_data().exact)
            if self.actuation is None:
                x_ddot = self.plant.forward_dynamics(self.x, self.x_dot, self.tau, wrench)
                dq = lumped_uncertainty(self.plant, self.model, self.x, self.x_dot, x_ddot, wrench)
            else:  # what the controller must compensate, drives included, as recorded in-process
                applied = self.drive_signals()[2]
                dq = drives.sample_uncertainty(self.plant, self.model, self.x, self.x_dot, applied, self.tau,
                                               wrench)[1]
            self._dq_cache = (key, dq)
        return self._dq_cache[1]

    def drive_signals(self) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
        """The current-loop output ``drive_lag`` (N), the drives' signals at the current state and inputs
        (:func:`pus6.hardware.actuation.at_sample`) and the net slider force (N), recomputed only when they
        change; with ideal actuators ``tau`` and no drive effects."""
        tau = np.array(self.tau)
        if self.actuation is None:
            zeros = np.zeros(6)
            return tau, {"tau_applied": tau, "friction": zeros, "speed_limited": zeros}, tau
        key = (*self.x, *self.x_dot, *self.tau, self._steps)
        if self._drive_cache is None or self._drive_cache[0] != key:
            state = self._drive_state()
            applied, signals = drives.at_sample(self.plant, self.actuation, self.x, self.x_dot, state, tau)
            self._drive_cache = (key, (state.lag, signals, applied))
        return self._drive_cache[1]


#: ``child_body``'s description.
CHILD_BODY_TEXT = ("1: a child's pelvis coupled to the platform by the harness (docs/fmu.md): parameters harness_* and "
                   "child_*, inputs child_wanted_* and child_strength, outputs y and y_dot; one coupled RK4 step per "
                   "communication step (<= max_step); drives = 0 only. 0: no child")
#: Units and meaning of the arrays of :data:`pus6.interaction.coupled.BODY_ARRAYS`.
_STIFFNESS, _DAMPING = ("N/m",) * 3 + ("N.m/rad",) * 3, ("N.s/m",) * 3 + ("N.m.s/rad",) * 3
_BODY_UNITS = {
    "harness_stiffness": (_STIFFNESS, "harness stiffness K_h per pose axis"),
    "harness_damping": (_DAMPING, "harness damping D_h per pose axis"),
    "child_mass": (("kg",) * 3 + ("kg.m2",) * 3, "the child's pelvis mass and inertia M_c per pose axis"),
    "child_stiffness": (_STIFFNESS, "the child's own stiffness K_c toward its wanted pose"),
    "child_damping": (_DAMPING, "the child's own damping D_c"),
    "child_sag": (POSE, "the pose deviation the child's weakness lets through at half strength"),
}

#: ``child_scenario``'s description.
CHILD_TEXT = ("the child in the loop (docs/fmu.md): a pus6 scenario as TOML text; the plant takes its [child], "
              "[harness] and [force_sensor] tables, its step (the only communication step then) and its duration "
              "(the last communication point); empty: no child")


class PlantChild:
    """The child's side of the plant FMU with ``child_scenario``: the child's state, with and without the robot,
    and its outputs at the current communication point, from the functions the in-process loop calls
    (:mod:`pus6.interaction.sample`, :func:`pus6.interaction.coupled.coupled_step`)."""

    def __init__(self, scenario: Scenario, plant: Mechanism, actuation: drives.Actuation | None) -> None:
        self.coupling, self.h, self.exact = scenario.child, scenario.step, plant.kernel_data().exact
        self.n = child_samples(scenario)
        self.wanted = WantedGait.over(self.coupling, self.n, self.h)
        # under the drives (drives = 1): their substeps, and the wanted gait on their grid
        self.drives = None if actuation is None else drives.Drives(plant, actuation, self.h)
        self.substep_gait = None if actuation is None else SubstepGait(self.coupling, self.n, self.h)
        self.phase = child_phase(self.coupling, sample_times(self.n, self.h))
        self.sensor = ForceSensor(self.coupling.sensor, self.h)
        self.k = 0
        self.y, self.y_dot = self.wanted.samples.x[0].copy(), self.wanted.samples.x_dot[0].copy()
        self.y_free, self.y_free_dot = self.y.copy(), self.y_dot.copy()
        self.harness_wrench = np.zeros(6)
        self._next: tuple[np.ndarray, ...] = ()

    def publish(self, slave: Pus6Plant, x: np.ndarray, x_dot: np.ndarray) -> None:
        """Write the outputs at the current point with the platform at ``(x, x_dot)`` (the F/T sensor reads once)."""
        phi, self.harness_wrench, reading = harness_reading(self.coupling, self.sensor, self.exact, x, x_dot, self.y,
                                                            self.y_dot)
        own, robot_power, own_power = child_effort(self.coupling, self.wanted, self.k, self.y, self.y_dot, phi)
        for name, value in (("y", self.y), ("y_dot", self.y_dot), ("y_free", self.y_free),
                            ("f_int", -self.harness_wrench), ("f_meas", reading), ("f_own", own)):
            getattr(slave, name)[:] = value
        slave.child_phase = math.nan if self.phase is None else float(self.phase[self.k])
        slave.robot_power, slave.own_power = robot_power, own_power

    def step(self, slave: Pus6Plant, t: float, h: float) -> tuple[np.ndarray, np.ndarray]:
        """The platform's state one step after the point ``t`` (s): the host's ``h`` (s) must be the scenario's
        step to 1e-9 of it, and the step taken is the scenario's (the in-process loop's). The child's state is kept
        for :meth:`advance` (once the step has succeeded)."""
        if abs(h - self.h) > 1e-9 * self.h or abs(t - self.k * self.h) > 1e-9 * max(t, self.h):
            raise ValueError(f"with child_scenario the plant steps by its scenario's step {self.h:g} s from "
                             f"t = {self.k * self.h:.9g} s, asked to step by {h:g} s from t = {t:.9g} s")
        if self.k >= self.n:
            raise ValueError(f"with child_scenario the plant ends at the scenario's duration {self.n * self.h:g} s")
        # the step the child's gait was evaluated for, not the host's rounding of it (the in-process loop's bits)
        c, w, k, h = self.coupling, self.wanted, self.k, self.h
        tau, wrench = np.array(slave.tau), np.array(slave.wrench)
        if self.drives is None:
            x, x_dot, y, y_dot = coupled_step(slave.plant, c, w, k, slave.x, slave.x_dot, self.y, self.y_dot, tau,
                                              wrench, h)
        else:
            self.drives.state = slave._drive_state()
            x, x_dot, y, y_dot = coupled_drive_step(slave.plant, c, self.drives, self.substep_gait, k, h, slave.x,
                                                    slave.x_dot, self.y, self.y_dot, tau, wrench)
        self._next = (y, y_dot, *free_child_step(c.child, w, k, self.y_free, self.y_free_dot, h))
        return x, x_dot

    def advance(self, slave: Pus6Plant) -> None:
        """Take the child's state of the step just made (and the drives' into ``slave``)."""
        self.y, self.y_dot, self.y_free, self.y_free_dot = self._next
        self.k += 1
        if self.drives is not None:
            slave.drive_state = self.drives.state
            slave.actuator_work[:], slave.friction_loss[:] = slave.drive_state.work, slave.drive_state.loss
            slave._steps += 1
