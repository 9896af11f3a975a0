"""A disturbance that fails once, for the tests of the compiled loop's hand-over to the Python loop
(tests/test_compiled_loop.py, tests/test_sensing_faults.py)."""

from __future__ import annotations

import numpy as np

from pus6.inputs.disturbances import StepDisturbance


class FirstCallFails:
    """A disturbance whose first evaluation at ``t_fail`` (s) raises: the compiled loop hands that
    sample over to the Python loop, which evaluates it again and goes on from the state the
    compiled loop left. Otherwise a step of 5 N vertical and 0.2 N m about y from 0.05 s to 0.3 s."""

    def __init__(self, t_fail: float) -> None:
        self.t_fail, self.failed = t_fail, 0
        self.wrench = StepDisturbance([0, 5.0, 0, 0, 0.2, 0], 0.05, 0.3)

    def __call__(self, t: float) -> np.ndarray:
        if t == self.t_fail and not self.failed:
            self.failed += 1
            raise RuntimeError("not yet")
        return self.wrench(t)
