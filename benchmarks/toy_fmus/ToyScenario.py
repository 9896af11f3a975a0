"""Toy scenario: the paper's desired trajectory in closed form, no disturbance."""

import math

from pythonfmu import Fmi2Causality
from toy_common import ToySlave


class ToyScenario(ToySlave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("x_d", "x_d_dot", "x_d_ddot", "wrench"):
            self.vector(name, Fmi2Causality.output)
        self.x_d[1] = 0.42

    def do_step(self, current_time, step_size):
        t = current_time + step_size
        self.x_d[1], self.x_d_dot[1] = 0.42 + 0.05 * t, 0.05
        self.x_d[4], self.x_d_dot[4], self.x_d_ddot[4] = 0.15 * math.sin(t), 0.15 * math.cos(t), -0.15 * math.sin(t)
        return True
