"""The child in the compiled loop (pus6.sim.compiled.child, docs/assistance.md, docs/performance.md): the same
bits as the Python loop (pus6.sim.child_loop) on every recorded signal of the three child built-ins and of
variations (the interaction force from the F/T sensor and from the law's estimate), the interaction-force trip handed over to the Python loop at its sample, and loop = "auto"
choosing the compiled loop for the built-ins."""

from __future__ import annotations

import numpy as np
import pytest
from hand_over import FirstCallFails, record_hand_overs

from pus6.interaction.coupled import CHILD_SIGNALS
from pus6.scenario import Scenario, load_scenario
from pus6.sim.compiled import child_runner
from pus6.sim.simulation import SIGNALS, simulate

STIFF_HARNESS = ("stiffness = [5000.0, 5000.0, 5000.0, 150.0, 150.0, 150.0]",
                 "stiffness = [50000.0, 50000.0, 50000.0, 1500.0, 1500.0, 1500.0]")
ESTIMATE_AAN = 'mode = "assist-as-needed"\nforce_source = "estimate"'
ENCODERS = ("ideal = false\nresolution = 1e-6  # m per count\ndelay_samples = 1\ncutoff = 200.0     # Hz",
            "ideal = true")


def _variant(name: str, *changes: tuple[str, str]) -> Scenario:
    text = load_scenario(name).text
    for old, new in changes:
        assert old in text
        text = text.replace(old, new)
    return Scenario.from_text(text, f"{name}-variant.toml")


@pytest.fixture
def handed(monkeypatch) -> list[int]:
    """The samples the compiled child loop hands over to the Python loop in the test, in order."""
    return record_hand_overs(monkeypatch, child_runner)


def _same_bits(python, compiled) -> None:
    """Every recorded signal (the platform's, the encoders' and the child's), the times, the outcome and
    the supervisor's event are the same."""
    assert (python.loop, compiled.loop) == ("python", "compiled")
    assert set(python.signals) == set(compiled.signals) >= {*SIGNALS, *CHILD_SIGNALS}
    np.testing.assert_array_equal(compiled.time, python.time)
    for name, values in python.signals.items():
        np.testing.assert_array_equal(compiled.signals[name], values, err_msg=name)
    assert (compiled.failure, compiled.max_condition, compiled.near_singular_samples) == (
        python.failure, python.max_condition, python.near_singular_samples)
    assert repr(compiled.supervisor_event) == repr(python.supervisor_event)


CASES = {
    # transparent: the admittance on the F/T reading
    "transparent": (lambda: load_scenario("gait-td-7y-transparent"), 0.6),
    # assist-as-needed: the gain learns; the strength changes (blending from 0.3 s on)
    "assist-as-needed": (lambda: _variant("gait-cp-7y-aan", ("strength_time = 30.0", "strength_time = 0.3")), 0.6),
    # position mode at the estimated phase: the oscillator locks (ramp >= 1/2 after about 1 s), cadence up at 1 s
    "synchronised": (lambda: _variant("gait-td-7y-speedup", ("cadence_change_time = 15.0", "cadence_change_time = 1.0")),
                     1.3),
    # without encoders: the true pose feeds controller and assistance
    "ideal sensing": (lambda: _variant("gait-td-7y-transparent", ENCODERS), 0.3),
}


@pytest.mark.parametrize("case", CASES)
def test_compiled_child_loop_is_the_python_loop_bit_for_bit(case, handed):
    scenario, duration = CASES[case][0](), CASES[case][1]
    python, compiled = (scenario.run(duration=duration, loop=loop) for loop in ("python", "compiled"))
    assert python.stable and python.supervisor_event is None and python.time.size == round(duration / 1e-3) + 1
    assert handed == []  # every sample ran compiled
    _same_bits(python, compiled)


def test_the_sensorless_force_runs_compiled_to_its_trip_and_divergence_with_the_same_bits():
    """The interaction force from the law's disturbance estimate (``force_source = "estimate"``, the
    assistance study's sensorless transparent run): the platform tilts away, the supervisor trips on the
    condition number at 0.222 s and the run diverges at 0.362 s; the compiled loop gives every signal,
    the event and the failure of the Python loop."""
    sensorless = _variant("gait-td-7y-transparent", ('mode = "transparent"', 'mode = "transparent"\n'
                                                                                  'force_source = "estimate"'))
    python, compiled = (sensorless.run(duration=0.5, loop=loop) for loop in ("python", "compiled"))
    event = python.supervisor_event
    assert event is not None and event.reason == "condition" and event.time == pytest.approx(0.222)
    assert "divergence limit" in python.failure and python.time[-1] == pytest.approx(0.361)
    _same_bits(python, compiled)


def test_interaction_trip_is_handed_over_at_its_sample_and_worded_as_in_the_python_loop(handed):
    """The harness 10x stiffer in position mode trips the interaction-force limit: the compiled loop hands
    that sample to the Python loop, which latches the limit, words the trip and brakes to rest."""
    stiff = _variant("gait-td-7y-transparent", ('mode = "transparent"', 'mode = "position"'), STIFF_HARNESS)
    python, compiled = (stiff.run(duration=1.6, loop=loop) for loop in ("python", "compiled"))
    event = python.supervisor_event
    assert event is not None and event.reason == "interaction" and "beyond the limit 40 N" in event.message
    assert handed == [round(event.time / 1e-3)]
    _same_bits(python, compiled)


def test_a_hand_over_mid_run_puts_sensor_assistance_and_oscillator_where_they_were(handed):
    """A disturbance that fails once at 1.1 s: the compiled loop hands that sample over, and the Python loop
    goes on from the F/T sensor's reading and noise generator, the oscillator's phase and cadence, the
    child's state and the encoders it left, to the same bits as the Python loop alone."""
    scenario = _variant("gait-td-7y-speedup", ("cadence_change_time = 15.0", "cadence_change_time = 1.0"))
    flaky = FirstCallFails(1100 * 1e-3)
    runs = [simulate(scenario.plant(), scenario.controller(), scenario.trajectory(), 1.2, disturbance=disturbance,
                     sensing=scenario.sensing, child=scenario.child, loop=loop)
            for disturbance, loop in ((flaky.wrench, "python"), (flaky, "compiled"))]
    assert flaky.failed == 1 and handed == [1100]
    _same_bits(*runs)


def test_auto_runs_the_child_built_ins_and_the_estimate_route_compiled():
    for name in ("gait-td-7y-transparent", "gait-cp-7y-aan", "gait-td-7y-speedup"):
        assert load_scenario(name).run(duration=0.01).loop == "compiled"
    estimate = _variant("gait-cp-7y-aan", ('mode = "assist-as-needed"', ESTIMATE_AAN))
    assert estimate.run(duration=0.01).loop == "compiled"
