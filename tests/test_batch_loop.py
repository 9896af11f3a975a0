"""The closed loop over a batch of scenarios (issue 26, item 3): :func:`pus6.scenario.batch.simulate_batch`
gives each scenario's :meth:`Scenario.run` alone bit for bit (every recorded signal and the outcome) on
built-ins varied in payload, gains, encoder noise and its seed, disturbance, supervisor, controller kind,
with runs that fail or trip midway (handed to the Python loop inside their thread) and with the child in
the loop; it refuses scenarios of different structures naming what differs; stop, progress and errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pus6 import InputError
from pus6.scenario import Scenario, load_scenario
from pus6.scenario.batch import COMPILED, COMPILED_CHILD, run_structure, simulate_batch
from pus6.sweeps.spec import apply_values

#: Fields of a SimulationResult that a batch run must reproduce (all but its wall time).
_COMPARED = ("mode", "step", "controller", "stable", "failure", "max_condition", "max_condition_time",
             "near_singular_samples", "supervised", "loop", "loop_kernels")


def _variant(name: str, duration: float, values: dict | None = None) -> Scenario:
    return apply_values(load_scenario(name).with_overrides(duration=duration), values or {})


def assert_same_run(alone, batched) -> None:
    """Every recorded array equal bit for bit (NaN where NaN), and the outcome."""
    np.testing.assert_array_equal(batched.time, alone.time)
    assert sorted(batched.signals) == sorted(alone.signals)
    for name, values in alone.signals.items():
        assert batched.signals[name].tobytes() == values.tobytes(), name
    for field in _COMPARED:
        assert getattr(batched, field) == getattr(alone, field), field
    assert repr(batched.supervisor_event) == repr(alone.supervisor_event)


def _check_batch(scenarios: list[Scenario], threads: int) -> list:
    batched = simulate_batch(scenarios, threads=threads)
    alone = [scenario.run() for scenario in scenarios]
    for one, other in zip(alone, batched):
        assert_same_run(one, other)
    return alone


GAIT_VARIANTS = [
    {},
    {"payload.mass": 12.5},
    {"payload.mass": 7.0, "payload.known_fraction": 0.6},
    {"controller.digital-ade-nftsm.bandwidth": 60.0},
    {"sensing.noise_std": 2e-6, "sensing.seed": 1},
    {"sensing.noise_std": 2e-6, "sensing.seed": 2},
    {"disturbance": {"kind": "step", "value": [0.0, -20.0, 5.0, 0.0, 0.0, 0.0], "start": 0.3, "end": 0.6}},
    {"disturbance": {"kind": "sinusoid", "amplitude": [3.0, 0.0, 0.0, 0.0, 0.5, 0.0], "omega": 9.0}},
]


def test_gait_variants_equal_their_runs_alone():
    """gait-td-7y (encoders with delay, drives) varied in payload, gains, noise seed and disturbance, on
    two threads: each result is its run alone bit for bit, and the variants differ from each other."""
    scenarios = [_variant("gait-td-7y", 1.0, values) for values in GAIT_VARIANTS]
    alone = _check_batch(scenarios, threads=2)
    assert all(result.stable and result.loop == "compiled" for result in alone)
    taus = [result.signals["tau"].tobytes() for result in alone]
    assert len(set(taus)) == len(taus)  # every parameter changed the run
    assert not np.array_equal(alone[4].signals["x_meas"], alone[5].signals["x_meas"])  # the seed counts


def test_runs_that_fail_or_trip_midway_are_worded_as_alone():
    """paper-case1 varied in mass error, controller kind and gains: a run that diverges midway and one
    whose reference leaves the workspace midway (the compiled loop hands both to the Python loop, which words the
    failure), and supervised runs whose e-stop or tracking limit trips the stop midway, among stable ones."""
    variants = [
        {"model_error.eps_M": 0.2},
        {"controller.kind": "computed-torque", "controller.computed-torque.kp": 1e8},
        {"supervisor": {"estop_time": 0.7}},
        {"supervisor": {"tracking_max": [1e-5, 1e-5, 1e-5, 1e-4, 1e-4, 1e-4]}},
        {"controller.kind": "smc"},
        {"trajectory": {"kind": "sinusoid", "offset": [0.0, 0.42, 0.0, 0.0, 0.0, 0.0],
                        "terms": [{"amplitude": [0.5, 0.0, 0.0, 0.0, 0.0, 0.0], "omega": 3.0}]}},
    ]
    scenarios = [_variant("paper-case1", 1.5, values) for values in variants]
    alone = _check_batch(scenarios, threads=2)
    assert alone[0].stable and alone[4].stable
    assert not alone[1].stable and "divergence limit" in alone[1].failure and alone[1].time.size < 1501
    assert not alone[5].stable and alone[5].failure.startswith("stopped at t = ") and alone[5].time.size < 1501
    assert alone[2].supervisor_event is not None and alone[3].supervisor_event is not None
    assert alone[2].supervisor_event.time == pytest.approx(0.7)
    assert alone[3].supervisor_event.time < 1.0


def test_a_batch_on_one_thread_and_with_the_child_in_the_loop():
    """The child in the loop (gait-cp-7y-aan, its compiled child loop) on two threads, and the same batch on
    one thread (in the calling thread): each equal to its run alone."""
    scenarios = [_variant("gait-cp-7y-aan", 0.6, values) for values in
                 ({}, {"child.strength": 0.3}, {"payload.mass": 9.0})]
    assert {run_structure(scenario).loop for scenario in scenarios} == {COMPILED_CHILD}
    alone = _check_batch(scenarios, threads=2)
    for one, other in zip(alone, simulate_batch(scenarios, threads=1)):
        assert_same_run(one, other)


def test_the_structure_is_the_loop_step_samples_and_types():
    """Scenarios of one loop, step and sample count share a structure whatever their values (supervisor on or
    off, another controller kind, drives or not); a different duration, step or loop does not."""
    base = run_structure(_variant("paper-case1", 1.0))
    assert base.loop == COMPILED and base.step == 1e-3 and base.samples == 1000
    for values in ({"supervisor": {"estop_time": 0.5}}, {"controller.kind": "nftsm"},
                   {"actuation": {"force_limit": 250.0}}):
        assert run_structure(_variant("paper-case1", 1.0, values)) == base
    assert run_structure(_variant("paper-case1", 1.2)).difference(base) == "1200 samples, not 1000"
    assert run_structure(_variant("gait-cp-7y-aan", 1.0)).difference(base) == (
        "loop 'compiled, child in the loop', not 'compiled'")


@pytest.mark.parametrize(("second", "message"), [
    (lambda: _variant("paper-case1", 0.5), r"scenario 1 of the batch \('paper-case1'\) does not share the structure "
                                           r"of scenario 0 \('paper-case1'\): 500 samples, not 1000"),
    (lambda: _variant("paper-case1", 1.0, {"simulation.step": 2e-3}), r"step 0.002 s, not 0.001 s"),
    (lambda: _variant("paper-case1", 1.0, {"simulation.mode": "continuous"}),
     r"scenario 1 of the batch: scenario 'paper-case1' runs in the Python loop \(continuous mode\)"),
    (lambda: "paper-case1", r"a batch takes pus6.scenario.Scenario objects, got str"),
])
def test_a_batch_of_different_structures_is_refused_naming_what_differs(second, message):
    with pytest.raises(InputError, match=message):
        simulate_batch([_variant("paper-case1", 1.0), second()])


@pytest.mark.parametrize("threads", [0, -1, 1.5, True, "2"])
def test_bad_thread_counts_are_named(threads):
    with pytest.raises(InputError, match=f"threads must be a whole number >= 1 or None, got {threads!r}"):
        simulate_batch([_variant("paper-case1", 0.1)], threads=threads)


def test_stop_progress_and_an_empty_batch():
    """A stop request leaves the runs not started without a result; progress rises to 1 over the batch."""
    scenarios = [_variant("paper-case1", 0.3, {"model_error.eps_M": eps}) for eps in (0.0, 0.1, 0.2, 0.3)]
    polls = []

    def stop() -> bool:
        polls.append(1)
        return len(polls) > 2

    results = simulate_batch(scenarios, threads=1, stop=stop)
    assert [result is None for result in results] == [False, False, True, True]
    assert_same_run(scenarios[1].run(), results[1])
    fractions = []
    assert all(simulate_batch(scenarios, threads=2, progress=fractions.append))
    assert fractions[-1] == pytest.approx(1.0) and all(b >= a for a, b in zip(fractions, fractions[1:]))
    assert simulate_batch([]) == []


def test_an_error_of_one_run_is_raised_after_the_others_or_returned(monkeypatch):
    """A run that raises: the batch raises it once the others ended (noting the scenario), or with
    ``return_exceptions`` returns it in the run's place among the others' results."""
    scenarios = [_variant("paper-case1", 0.2, {"model_error.eps_M": eps}) for eps in (0.0, 0.1, 0.2)]
    run = Scenario.run
    finished = []

    def failing_run(self, *args, **kwargs):
        if self is scenarios[1]:
            raise RuntimeError("broken drive")
        finished.append(self)
        return run(self, *args, **kwargs)

    monkeypatch.setattr(Scenario, "run", failing_run)
    with pytest.raises(RuntimeError, match="broken drive") as caught:
        simulate_batch(scenarios, threads=2)
    assert caught.value.__notes__ == ["in scenario 1 of the batch ('paper-case1')"]
    assert len(finished) == 2
    outcomes = simulate_batch(scenarios, threads=2, return_exceptions=True)
    assert isinstance(outcomes[1], RuntimeError) and outcomes[0].stable and outcomes[2].stable


def test_every_compared_field_exists():
    """The comparison above covers every field of a SimulationResult but its wall time and recorded arrays."""
    from pus6.sim.recording import SimulationResult

    fields = {field.name for field in dataclasses.fields(SimulationResult)}
    assert fields - set(_COMPARED) == {"time", "signals", "supervisor_event", "wall_time_s"}
