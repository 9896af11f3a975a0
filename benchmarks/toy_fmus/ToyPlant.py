"""Toy plant: six unit-mass double integrators (x_ddot = tau + wrench), one RK4-free Euler step."""

import numpy as np
from pythonfmu import Fmi2Causality
from toy_common import ToySlave


class ToyPlant(ToySlave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("tau", "wrench"):
            self.vector(name, Fmi2Causality.input)
        for name in ("x", "x_dot", "d", "dq"):
            self.vector(name, Fmi2Causality.output)
        self.x[1] = 0.42

    def do_step(self, current_time, step_size):
        self.x += step_size * self.x_dot
        self.x_dot += step_size * (self.tau + self.wrench)
        self.d[:] = self.x
        return True
