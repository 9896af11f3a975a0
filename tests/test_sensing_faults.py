"""Encoder faults (docs/sensing.md, "Faults"): a stuck encoder and a jump of counts, in the encoders,
the scenario reader and both loops, the compiled loop bit for bit equal to the Python loop (the
pattern of tests/test_compiled_loop.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hand_over import FirstCallFails, record_hand_overs

from pus6 import Mechanism
from pus6.errors import ParameterError, ScenarioError
from pus6.hardware import SensingParameters
from pus6.scenario import Scenario, load_scenario
from pus6.sim.simulation import simulate

H = 1e-3


def _paper(duration: float, sensing: str) -> Scenario:
    """paper-case1 for ``duration`` (s) with encoders (1 um) and the ``[sensing]`` keys ``sensing``."""
    base = load_scenario("paper-case1").with_overrides(duration=duration).to_toml()
    return Scenario.from_text(f"{base}\n[sensing]\nideal = false\nresolution = 1e-6\n{sensing}\n")


def _assert_same(python, compiled) -> None:
    assert python.loop == "python" and compiled.loop == "compiled"
    np.testing.assert_array_equal(compiled.time, python.time)
    assert set(compiled.signals) == set(python.signals)
    for name, values in python.signals.items():
        np.testing.assert_array_equal(compiled.signals[name], values, err_msg=name)
    assert compiled.stable == python.stable and compiled.failure == python.failure


def test_a_stuck_encoder_keeps_the_reading_of_its_stuck_sample():
    params = SensingParameters.realistic(stuck_leg=3, stuck_time=0.002)
    encoders = params.encoders(Mechanism.paper(), H)
    d = np.linspace(0.1, 0.2, 6)
    readings = [encoders.read_positions(d + 1e-5 * k) for k in range(5)]
    np.testing.assert_array_equal(readings[3][2], readings[2][2])  # leg 3 after sample 2: sample 2's reading
    np.testing.assert_array_equal(readings[4][2], readings[2][2])
    assert readings[2][2] != readings[1][2]  # it moved until then
    np.testing.assert_array_equal(readings[4][[0, 1, 3, 4, 5]], encoders.quantise(d + 4e-5)[[0, 1, 3, 4, 5]])
    encoders.restart()  # back to sample 0: no fault acts before the stuck sample
    np.testing.assert_array_equal(encoders.read_positions(d), encoders.quantise(d))


def test_a_jump_offsets_one_reading_by_whole_counts_from_its_sample_on():
    params = SensingParameters.realistic(jump_leg=2, jump_time=0.0015, jump_counts=-40)
    assert params.fault_arguments(H) == (-1, 0, 1, 2, pytest.approx(-40e-6))
    encoders = params.encoders(Mechanism.paper(), H)
    d = np.full(6, 0.15)
    clean = encoders.quantise(d)
    readings = np.array([encoders.read_positions(d) for _ in range(4)])
    np.testing.assert_array_equal(readings[:2], [clean, clean])  # samples 0, 1: before 1.5 ms
    assert np.round((readings[2:, 1] - clean[1]) / 1e-6).tolist() == [-40.0, -40.0]
    np.testing.assert_array_equal(readings[2:, [0, 2, 3, 4, 5]], np.tile(clean[[0, 2, 3, 4, 5]], (2, 1)))


@pytest.mark.parametrize(
    "changes, words",
    [
        ({"stuck_leg": 7}, "stuck_leg must be a leg 1 to 6, got 7"),
        ({"jump_leg": 0, "jump_counts": 3}, "jump_leg must be a leg 1 to 6, got 0"),
        ({"stuck_leg": 2.5}, "stuck_leg must be a leg 1 to 6"),
        ({"stuck_time": 1.0}, "stuck_time = 1 s needs stuck_leg"),
        ({"stuck_leg": 1, "stuck_time": -1.0}, "stuck_time must be a finite number >= 0 (s), got -1.0"),
        ({"jump_counts": 5}, "need jump_leg"),
        ({"jump_leg": 2}, "jump_leg = 2 needs jump_counts"),
        ({"jump_leg": 2, "jump_counts": 1.5}, "jump_counts must be a whole number of counts, got 1.5"),
        ({"jump_leg": 2, "jump_counts": 4, "resolution": 0.0}, "jump_counts needs resolution > 0"),
    ],
)
def test_bad_fault_settings_are_refused_with_their_value(changes, words):
    with pytest.raises(ParameterError, match=None) as caught:
        SensingParameters.realistic(**changes)
    assert words in str(caught.value)


def test_the_reader_takes_the_fault_keys_and_names_a_bad_one():
    scenario = _paper(0.01, "stuck_leg = 2\nstuck_time = 0.5\njump_leg = 5\njump_time = 0.25\njump_counts = -3")
    sensing = scenario.sensing
    assert (sensing.stuck_leg, sensing.stuck_time, sensing.jump_leg, sensing.jump_time, sensing.jump_counts) == (
        2, 0.5, 5, 0.25, -3)
    with pytest.raises(ScenarioError, match=r"stuck_time.*needs stuck_leg"):
        _paper(0.01, "stuck_time = 0.5")
    with pytest.raises(ScenarioError, match=r"jump_counts.*expected a whole number, got 2.5"):
        _paper(0.01, "jump_leg = 1\njump_counts = 2.5")
    with pytest.raises(ScenarioError, match=r"stuck_leg.*leg 1 to 6, got 9"):
        _paper(0.01, "stuck_leg = 9")
    with pytest.raises(ScenarioError, match=r"ideal = true .* takes no encoder settings"):
        Scenario.from_text(load_scenario("paper-case1").to_toml() + "\n[sensing]\nideal = true\nstuck_leg = 1\n")


@pytest.mark.parametrize("delay", [0, 1, 3])
@pytest.mark.parametrize(
    "faults",
    [
        "stuck_leg = 2\nstuck_time = 0.05",
        "jump_leg = 4\njump_time = 0.04\njump_counts = -300",
        "stuck_leg = 1\nstuck_time = 0.06\njump_leg = 1\njump_time = 0.03\njump_counts = 50\nnoise_std = 2e-6\nseed = 3",
    ],
)
def test_faults_in_the_compiled_loop_are_the_python_loops_bits(faults, delay):
    scenario = _paper(0.1, f"delay_samples = {delay}\n{faults}")
    python, compiled = scenario.run(loop="python"), scenario.run(loop="compiled")
    _assert_same(python, compiled)
    clean = _paper(0.1, f"delay_samples = {delay}\n" + ("noise_std = 2e-6\nseed = 3" if "noise" in faults else ""))
    quiet = clean.run(loop="compiled")
    onset = 30 + delay  # the first sample whose measured pose can see a fault (the earliest at 30 ms)
    np.testing.assert_array_equal(quiet.signals["x_meas"][:onset], compiled.signals["x_meas"][:onset])
    assert not np.array_equal(quiet.signals["x_meas"], compiled.signals["x_meas"])  # the fault is in it


def test_a_stuck_encoder_makes_the_true_pose_leave_the_measured_one():
    """The controller tracks a pose its stuck encoder no longer reports: the true pose drifts away."""
    result = _paper(0.3, "stuck_leg = 2\nstuck_time = 0.1").run(loop="compiled")
    error = np.max(np.abs(result.signals["x"] - result.signals["x_meas"]), axis=1)
    assert np.max(error[:100]) < 1e-3 and np.max(error) > 1e-2  # m or rad: one sample's lag, then the drift
    assert not result.stable and "divergence limit" in result.failure


def test_a_hand_over_after_the_faults_began_keeps_the_stuck_reading_and_the_count(monkeypatch):
    handed = record_hand_overs(monkeypatch)
    scenario = _paper(0.2, "delay_samples = 2\nnoise_std = 1e-6\nseed = 5\nstuck_leg = 3\nstuck_time = 0.05\n"
                      "jump_leg = 6\njump_time = 0.12\njump_counts = 25")
    flaky = FirstCallFails(80 * H)
    x0, x_dot0 = scenario.initial_state
    runs = [
        simulate(scenario.plant(), scenario.controller(), scenario.trajectory(), 0.2, disturbance=disturbance, x0=x0,
                 x_dot0=x_dot0, sensing=scenario.sensing, loop=loop)
        for disturbance, loop in ((flaky.wrench, "python"), (flaky, "compiled"))
    ]
    assert flaky.failed == 1 and handed == [80]
    _assert_same(*runs)
