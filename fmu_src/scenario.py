"""Pus6Scenario: a scenario's reference trajectory and disturbance as an FMI 2.0 CS slave.

Outputs ``x_d``, ``x_d_dot``, ``x_d_ddot`` (the desired motion) and ``wrench`` (force N at
P, moment N m, world frame) at the current communication point, so that the loop closes in
tools without signal blocks. ``case`` selects the paper's Section 5.2 case 1 or 2 (the
trajectory and wrench of ``pus6/scenario/builtin/paper-case*.toml``) or, with ``case = 0``, a
trajectory ``offset + rate t + amplitude sin(omega t + phase)`` per axis and a wrench
``wrench_amplitude sin(wrench_omega t) + step_value`` (the step on ``step_start < t <
step_end``). With the String ``scenario_text`` (a whole scenario file's text) the trajectory and
disturbance are that scenario's, e.g. a child's gait (``case`` is then not used). Everything is evaluated
by ``pus6.inputs.trajectories`` and ``pus6.inputs.disturbances``.
"""

from __future__ import annotations

import numpy as np
from common import POSE, POSE_ACCELERATION, POSE_RATE, WRENCH, Pus6Slave, scenario_parameter
from pythonfmu import Fmi2Causality, Fmi2Variability

from pus6.fmi.parameters import child_samples
from pus6.inputs.disturbances import SinusoidDisturbance, StepDisturbance, SumDisturbance
from pus6.inputs.trajectories import AffineSinusoidTrajectory, Sinusoid
from pus6.interaction.sample import sample_times
from pus6.scenario import load_scenario

#: ``scenario_text``'s description.
SCENARIO_TEXT = ("any pus6 scenario as TOML text (docs/fmu.md): its trajectory and disturbance instead of case's; "
                 "with a child in it ([child]) the FMU steps by the scenario's step up to its duration; empty: case")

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
        self.declare_string("scenario_text", "", SCENARIO_TEXT)
        self.trajectory = None
        self.disturbance = None
        self.clock = None  # with a child scenario: the trajectory at every point of the run
        self.clock_step = 0.0

    def initialise(self) -> None:
        self.clock = None
        if self.scenario_text:
            scenario = scenario_parameter(self, "scenario_text", False)
            self.trajectory, self.disturbance = scenario.trajectory(), scenario.disturbance()
            if scenario.child is not None:  # evaluated at once, as the in-process loop evaluates the gait's clock
                self.clock_step, n = scenario.step, child_samples(scenario)
                self.clock = self.trajectory.evaluate(sample_times(n, scenario.step))
        elif self.case in CASES:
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
        if self.clock is None:
            sample = self.trajectory.evaluate(t)
            self.x_d[:], self.x_d_dot[:], self.x_d_ddot[:] = sample.x, sample.x_dot, sample.x_ddot
        else:
            k = round(t / self.clock_step)
            if abs(k * self.clock_step - t) > 1e-9 * self.clock_step or k >= len(self.clock.x):
                raise ValueError(f"with a child scenario in scenario_text the FMU steps by its step "
                                 f"{self.clock_step:g} s up to its duration, asked for t = {t:.9g} s")
            self.x_d[:], self.x_d_dot[:], self.x_d_ddot[:] = self.clock.x[k], self.clock.x_dot[k], self.clock.x_ddot[k]
            t = k * self.clock_step
        self.wrench[:] = self.disturbance(t)
