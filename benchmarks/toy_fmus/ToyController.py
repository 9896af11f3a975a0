"""Toy controller: PD with acceleration feed-forward."""

from pythonfmu import Fmi2Causality
from toy_common import ToySlave


class ToyController(ToySlave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in ("x", "x_dot", "x_d", "x_d_dot", "x_d_ddot"):
            self.vector(name, Fmi2Causality.input)
        for name in ("tau", "dq_hat", "s"):
            self.vector(name, Fmi2Causality.output)

    def do_step(self, current_time, step_size):
        self.tau[:] = self.x_d_ddot - 400.0 * (self.x - self.x_d) - 40.0 * (self.x_dot - self.x_d_dot)
        return True
