"""How the compiled loop's chunks are called and fed: TypedCall (pus6/sim/compiled/entry.py) and the
reference evaluated in blocks (pus6.sim.compiled.runner.References)."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from pus6.errors import InputError
from pus6.inputs.trajectories import AffineSinusoidTrajectory, Sinusoid
from pus6.scenario import load_scenario
from pus6.sim.compiled.entry import TypedCall
from pus6.sim.compiled.runner import CHUNK_LIMIT, References


@numba.njit
def _weighted(values, weights, offset):
    return (values * weights).sum() + offset


def test_typed_call_gives_the_dispatchers_results_and_follows_a_change_of_types():
    call = TypedCall(_weighted)
    values, weights = np.arange(6.0), np.linspace(0.5, 1.5, 6)
    expected = _weighted(values, weights, 2.0)
    assert call(values, weights, 2.0) == expected
    assert call._entry is not None  # the specialisation found: later calls go straight to it
    assert call(values, weights, 2.0) == expected
    fresh = np.arange(6.0) + 1.0  # a new array of the same type
    assert call(fresh, weights, 2.0) == _weighted(fresh, weights, 2.0)
    integers = np.arange(6)  # another type: through the dispatcher, which compiles it
    assert call(integers, weights, 3) == _weighted(integers, weights, 3)
    assert call._types[0] == numba.typeof(integers) and len(_weighted.signatures) == 2


def test_references_in_blocks_are_the_values_of_one_evaluation_per_chunk():
    trajectory = load_scenario("gait-td-7y").trajectory()  # the measured gait: Fourier series, ramp
    h, total, chunk = 1e-3, 5001, 500
    references = References(trajectory, h, total)
    for k in range(0, total, chunk):
        end = min(total, k + chunk)
        alone = trajectory.evaluate(np.arange(k, end) * h)
        for ours, theirs in zip(references.at(k, end), (alone.x, alone.x_dot, alone.x_ddot), strict=True):
            np.testing.assert_array_equal(ours, theirs)
    assert references._stop - references._start <= CHUNK_LIMIT


class _FailsAfter(AffineSinusoidTrajectory):
    """A trajectory that cannot be evaluated from ``t_fail`` (s) on."""

    def __init__(self, t_fail: float) -> None:
        super().__init__([0.0, 0.42, 0.0, 0.0, 0.0, 0.0], sinusoids=(Sinusoid([0.0, 0.0, 0.01, 0.0, 0.0, 0.0], 3.0),))
        self.t_fail = t_fail

    def evaluate(self, t):
        if np.max(t) >= self.t_fail:
            raise InputError(f"no reference at t = {np.max(t):g} s")
        return super().evaluate(t)


@pytest.mark.parametrize("t_fail", [0.7, 1e-4])
def test_a_reference_that_fails_further_on_fails_at_its_own_chunk(t_fail):
    """A block that cannot be evaluated falls back to the chunk's own samples: the chunks before the
    failing one still get their values, the failing one None (the Python loop then raises it)."""
    trajectory, h = _FailsAfter(t_fail), 1e-3
    references = References(trajectory, h, 3001)
    first = references.at(0, 500)
    if t_fail < 0.5:
        assert first is None
        return
    np.testing.assert_array_equal(first[0], trajectory.evaluate(np.arange(0, 500) * h).x)
    assert references.at(500, 1000) is None
