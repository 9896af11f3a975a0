"""Pus6Scenario: a scenario's reference trajectory and disturbance as an FMI 2.0 CS slave.

Outputs ``x_d``, ``x_d_dot``, ``x_d_ddot`` (the desired motion) and ``wrench`` (force N at
P, moment N m, world frame) at the current communication point, so that the loop closes in
tools without signal blocks. ``case`` selects the paper's Section 5.2 case 1 or 2 (the
trajectory and wrench of ``pus6/scenario/builtin/paper-case*.toml``) or, with ``case = 0``, a
trajectory ``offset + rate t + amplitude sin(omega t + phase)`` per axis and a wrench
``wrench_amplitude sin(wrench_omega t) + step_value`` (the step on ``step_start < t <
step_end``). Everything is evaluated by ``pus6.inputs.trajectories`` and ``pus6.inputs.disturbances``.
"""

from __future__ import annotations

import numpy as np
from common import POSE, POSE_ACCELERATION, POSE_RATE, WRENCH, Pus6Slave
from pythonfmu import Fmi2Causality, Fmi2Variability

from pus6.inputs.disturbances import SinusoidDisturbance, StepDisturbance, SumDisturbance
from pus6.inputs.trajectories import AffineSinusoidTrajectory, Sinusoid
from pus6.scenario import load_scenario

#: case parameter -> built-in scenario.
CASES = {1: "paper-case1", 2: "paper-case2"}


class Pus6Scenario(Pus6Slave):
    """Reference trajectory and disturbance wrench of a scenario."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.description = "Reference trajectory and disturbance of a pus6 scenario, FMI 2.0 CS"
        P, O = Fmi2Causality.parameter, Fmi2Causality.output
        fixed, continuous = Fmi2Variability.fixed, Fmi2Variability.continuous
        self.declare_integer("case", 1, "1 paper case 1, 2 paper case 2, 0 the custom settings below", (0, max(CASES)))
        home = [0.0, 0.42, 0.0, 0.0, 0.0, 0.0]
        for name, value, unit, text in (
            ("offset", home, POSE, "custom trajectory: offset (m, rad)"),
            ("rate", np.zeros(6), POSE_RATE, "custom trajectory: rate (m/s, rad/s)"),
            ("amplitude", np.zeros(6), POSE, "custom trajectory: sinusoid amplitude (m, rad)"),
            ("phase", np.zeros(6), "rad", "custom trajectory: sinusoid phase (rad)"),
            ("wrench_amplitude", np.zeros(6), WRENCH, "custom disturbance: sinusoid amplitude (N, N m)"),
            ("step_value", np.zeros(6), WRENCH, "custom disturbance: step value (N, N m)"),
        ):
            self.declare(name, value, P, fixed, unit, text)
        self.declare("omega", 1.0, P, fixed, "rad/s", "custom trajectory: sinusoid angular frequency")
        self.declare("wrench_omega", 0.5, P, fixed, "rad/s", "custom disturbance: sinusoid angular frequency")
        self.declare("step_start", 5.0, P, fixed, "s", "custom disturbance: step start")
        self.declare("step_end", 6.0, P, fixed, "s", "custom disturbance: step end")
        for name, unit, text in (("x_d", POSE, "desired pose (m, rad)"),
                                 ("x_d_dot", POSE_RATE, "desired pose rate (m/s, rad/s)"),
                                 ("x_d_ddot", POSE_ACCELERATION, "desired pose acceleration (m/s2, rad/s2)"),
                                 ("wrench", WRENCH, "disturbance force (N) and moment (N m) at P, world frame")):
            self.declare(name, np.zeros(6), O, continuous, unit, text)
        self.trajectory = None
        self.disturbance = None

    def initialise(self) -> None:
        if self.case in CASES:
            scenario = load_scenario(CASES[self.case])
            self.trajectory, self.disturbance = scenario.trajectory(), scenario.disturbance()
        elif self.case == 0:
            axes = np.eye(6)
            sinusoids = [
                Sinusoid(self.amplitude[k] * axes[k], self.omega, float(self.phase[k]))
                for k in range(6)
                if self.amplitude[k] != 0.0
            ]
            self.trajectory = AffineSinusoidTrajectory(np.array(self.offset), np.array(self.rate), sinusoids)
            self.disturbance = SumDisturbance([
                SinusoidDisturbance(np.array(self.wrench_amplitude), self.wrench_omega),
                StepDisturbance(np.array(self.step_value), self.step_start, self.step_end),
            ])
        else:
            raise ValueError(f"parameter case must be 0, 1 or 2, got {self.case}")
        self._publish(0.0)

    def step(self, current_time: float, step_size: float) -> None:
        # Communication points are normally t_k = k h: evaluate at exactly k * h (the value the
        # in-process simulator uses), not at the rounded sum current_time + step_size.
        t = current_time + step_size
        k = round(t / step_size)
        self._publish(k * step_size if abs(k * step_size - t) <= 1e-9 * step_size else t)

    def _publish(self, t: float) -> None:
        sample = self.trajectory.evaluate(t)
        self.x_d[:] = sample.x
        self.x_d_dot[:] = sample.x_dot
        self.x_d_ddot[:] = sample.x_ddot
        self.wrench[:] = self.disturbance(t)
