"""Pus6Plant: the 6-PUS mechanism (true plant) as an FMI 2.0 co-simulation slave.

Inputs ``tau[1..6]`` (N) and ``wrench[1..6]`` (force N at P, moment N m, world frame), held
over each communication step; outputs the state ``x``, ``x_dot``, the slider positions ``d``
and rates ``d_dot``, the true lumped uncertainty ``dq`` (Eq. 31, at the current state and
inputs) and ``jacobian_condition``. Parameters: every field of
:class:`pus6.MechanismParameters`, the modelling error ``eps_M, eps_C, eps_G``, the initial
state and the integrator's maximum step. All physics comes from ``pus6``:
:meth:`pus6.Mechanism.integrate_held` (compiled RK4) between communication points.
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
    declare_mechanism_parameters,
    mechanism_parameters_of,
)
from pythonfmu import Fmi2Causality, Fmi2Variability

from pus6 import Mechanism, MechanismParameters, ModelError
from pus6.control import lumped_uncertainty
from pus6.model.dynamics import MAX_RK4_STEP, rk4_substeps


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
        self.plant: Mechanism | None = None
        self.model: Mechanism | None = None
        self._dq_cache: tuple[tuple[float, ...], np.ndarray] | None = None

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

    def step(self, current_time: float, step_size: float) -> None:
        self.check_finite("tau", "wrench")
        substeps = rk4_substeps(step_size, self.max_step)
        x, x_dot = self.plant.integrate_held(self.x, self.x_dot, self.tau, self.wrench, step_size, substeps)
        self.plant.check_conditioning(x)  # beyond the condition limit: an error, the step fails
        self._set_state(x, x_dot)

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
        key = (*self.x, *self.x_dot, *self.tau, *self.wrench)
        if self._dq_cache is None or self._dq_cache[0] != key:
            x_ddot = self.plant.forward_dynamics(self.x, self.x_dot, self.tau, self.wrench)
            dq = lumped_uncertainty(self.plant, self.model, self.x, self.x_dot, x_ddot, self.wrench)
            self._dq_cache = (key, dq)
        return self._dq_cache[1]
