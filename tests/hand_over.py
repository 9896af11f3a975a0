"""Helpers of the tests of the compiled loop's hand-over to the Python loop (tests/test_compiled_loop.py,
tests/test_sensing_faults.py): a disturbance that fails once, and a record of the samples handed over."""

from __future__ import annotations

import numpy as np
import pytest

from pus6.inputs.disturbances import StepDisturbance
from pus6.sim.compiled import runner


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


def record_hand_overs(monkeypatch: pytest.MonkeyPatch, module=runner) -> list[int]:
    """The samples the compiled loop hands over to the Python loop in this test, in order (filled as
    they happen): ``module._hand_over`` wrapped for the test's duration (``module``: the runner,
    :mod:`pus6.sim.compiled.runner`, or that of the child in the loop, :mod:`pus6.sim.compiled.child_runner`)."""
    handed: list[int] = []
    hand_over = module._hand_over

    def recorded(handover, k, *args):
        handed.append(k)
        return hand_over(handover, k, *args)

    monkeypatch.setattr(module, "_hand_over", recorded)
    return handed
