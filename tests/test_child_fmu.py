"""The child in the loop through the FMUs (issue 23, item 5; docs/fmu.md "The child in the loop").

With ``child_scenario`` the pythonfmu plant FMU integrates platform, harness and child and outputs the
F/T sensor's reading; the pythonfmu controller FMU turns the reading into the assistance's reference
(position, transparent, assist-as-needed, gait synchronisation) and presses its e-stop at the
interaction-force limit. Through pus6's master every signal of the child built-ins equals the in-process
Python loop's bit for bit, and so do the interaction-force trip and the child under the drives; so do the
child built-ins with the native plant, which takes the child's body by ``child_body``. What the FMUs do not
carry yet (the native controller's assistance, the native plant's child under the drives) is refused naming
why, and the plant refuses steps its child's gait was not evaluated for.
"""

from __future__ import annotations

import ctypes
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from pus6.errors import InputError
from pus6.fmi import cosimulate
from pus6.fmi.fmi3 import open_fmu
from pus6.fmi.instance import CoSimulationError
from pus6.fmi.master import FMU_FILES
from pus6.fmi.parameters import fmu_parameters
from pus6.scenario import Scenario, load_scenario
from pus6.sweeps.engine import run_sweep
from pus6.sweeps.runner import Engine
from pus6.sweeps.spec import apply_values, sweep_from_text

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "studies"))
from child_drives import example_drives

CHILD_BUILTINS = ["gait-td-7y-transparent", "gait-cp-7y-aan", "gait-td-7y-speedup"]


def _assert_same_run(fmu, in_process) -> None:
    assert sorted(fmu.signals) == sorted(in_process.signals)
    for name, values in in_process.signals.items():
        np.testing.assert_array_equal(fmu.signals[name], values, err_msg=name)
    assert fmu.failure == in_process.failure
    assert fmu.supervisor_event == in_process.supervisor_event


@pytest.mark.parametrize("name", CHILD_BUILTINS)
def test_the_child_builtins_through_the_python_fmus_equal_the_python_loop_bit_for_bit(name, python_fmu_dir):
    scenario = load_scenario(name)
    in_process = scenario.run(duration=0.4, loop="python")
    fmu = cosimulate(scenario, duration=0.4, fmu_dir=python_fmu_dir)
    _assert_same_run(fmu, in_process)
    assert np.abs(fmu.signals["f_meas"]).max() > 0.1  # the harness pulls: the check compares forces, not zeros
    assert not np.array_equal(fmu.signals["y"], fmu.signals["y_free"])


def test_the_interaction_force_limit_trips_through_the_fmus_as_in_process(python_fmu_dir):
    """Position mode with a 10x stiffer harness: the controller FMU's e-stop at the limit, worded as in-process."""
    stiff = _stiff_position_mode()
    in_process = stiff.run(duration=1.6, loop="python")
    fmu = cosimulate(stiff, duration=1.6, fmu_dir=python_fmu_dir)
    assert fmu.supervisor_event is not None and fmu.supervisor_event.reason == "interaction"
    assert fmu.supervisor_event.value > fmu.supervisor_event.limit == 40.0
    _assert_same_run(fmu, in_process)


def test_the_plant_fmu_refuses_steps_its_childs_gait_was_not_evaluated_for(python_fmu_dir):
    scenario = load_scenario("gait-td-7y-transparent").with_overrides(duration=0.002)
    values = fmu_parameters(scenario, scenario.step)["plant"]
    plant = open_fmu(python_fmu_dir / FMU_FILES["plant"], "plant")
    try:
        plant.set_parameters(values)
        plant.initialise(0.0)
        with pytest.raises(CoSimulationError, match=r"steps by its scenario's step 0.001 s .* by 0.002 s"):
            plant.step(0.0, 0.002)
        plant.step(0.0, 0.001)
        plant.step(0.001, 0.001)
        with pytest.raises(CoSimulationError, match="ends at the scenario's duration 0.002 s"):
            plant.step(0.002, 0.001)
    finally:
        plant.close()


def _stiff_position_mode() -> Scenario:
    """gait-td-7y-transparent in position mode with a 10x stiffer harness: the interaction-force limit trips."""
    text = load_scenario("gait-td-7y-transparent").text
    for old, new in (('mode = "transparent"', 'mode = "position"'),
                     ("stiffness = [5000.0, 5000.0, 5000.0, 150.0, 150.0, 150.0]",
                      "stiffness = [50000.0, 50000.0, 50000.0, 1500.0, 1500.0, 1500.0]")):
        assert old in text
        text = text.replace(old, new)
    return Scenario.from_text(text, "stiff.toml")


def test_the_native_fmus_run_the_child_in_position_mode_to_the_interaction_trip_as_in_process(native_fmu_dir):
    """Native plant (the child's body by child_body) and native controller (no assistance: position mode, the
    master pressing its e-stop at the interaction-force limit): every signal and the trip as the Python loop."""
    stiff = _stiff_position_mode()
    in_process = stiff.run(duration=1.6, loop="python")
    fmu = cosimulate(stiff, duration=1.6, fmu_dir=native_fmu_dir)
    assert fmu.supervisor_event is not None and fmu.supervisor_event.reason == "interaction"
    _assert_same_run(fmu, in_process)


@pytest.fixture
def native_plant_dir(tmp_path, native_fmu_dir, python_fmu_dir):
    """The native plant FMU beside the pythonfmu controller and scenario FMUs."""
    for role, name in FMU_FILES.items():
        shutil.copy2((native_fmu_dir if role == "plant" else python_fmu_dir) / name, tmp_path / name)
    return tmp_path


@pytest.mark.parametrize("name", CHILD_BUILTINS)
def test_the_child_builtins_with_the_native_plant_equal_the_python_loop_bit_for_bit(name, native_plant_dir):
    """The native plant takes the child's body by child_body (docs/fmu.md): pus6's master sets the wanted gait
    of each step and reads the F/T sensor, the child alone and the powers from the plant's state."""
    scenario = load_scenario(name)
    in_process = scenario.run(duration=0.4, loop="python")
    _assert_same_run(cosimulate(scenario, duration=0.4, fmu_dir=native_plant_dir), in_process)


def test_the_native_plant_refuses_the_child_under_the_drives(native_plant_dir):
    drives = {key: value for key, value in example_drives().items() if "stroke" not in key}
    scenario = apply_values(load_scenario("gait-cp-7y-aan"), {"duration": 0.01, **drives})
    with pytest.raises(CoSimulationError, match="child_body = 1 goes with drives = 0"):
        cosimulate(scenario, fmu_dir=native_plant_dir)


def test_the_child_under_the_drives_through_the_fmus_equals_the_python_loop_to_its_divergence(python_fmu_dir):
    """The example drives (without their end stops: the controller FMU supervises its mechanism's stroke) under
    gait-cp-7y-aan: the drives' substeps with the child in the plant FMU, the run diverging at the same sample."""
    drives = {key: value for key, value in example_drives().items() if "stroke" not in key}
    scenario = apply_values(load_scenario("gait-cp-7y-aan"), {"duration": 0.3, **drives})
    in_process = scenario.run(loop="python")
    assert in_process.failure.startswith("pose error") and "at t = 0.134 s" in in_process.failure
    _assert_same_run(cosimulate(scenario, fmu_dir=python_fmu_dir), in_process)
    assert np.abs(in_process.signals["friction"]).max() > 1.0  # the drives' friction acts


def test_the_plant_fmu_refuses_a_max_step_its_child_does_not_take(python_fmu_dir):
    scenario = load_scenario("gait-td-7y-transparent")
    with pytest.raises(CoSimulationError, match=r"max_step must stay 0.001 s with child_scenario .* got 0.0005 s"):
        cosimulate(scenario, duration=0.01, fmu_dir=python_fmu_dir, parameters={"plant": {"max_step": 5e-4}})


def test_a_sweep_over_the_harness_through_the_fmus_records_the_in_process_metrics(tmp_path, python_fmu_dir):
    text = ('name = "child"\nscenario = "gait-cp-7y-aan"\n[overrides]\nduration = 0.1\n'
            '[[axis]]\nkey = "harness.stiffness[1]"\nvalues = [2000.0, 8000.0]\n')
    spec = sweep_from_text(text, "child.toml")
    with pytest.raises(InputError, match="output folder .*fmu does not exist"):  # not a write error at the end
        run_sweep(spec, tmp_path / "fmu", workers=1)
    (tmp_path / "fmu").mkdir()
    (tmp_path / "in-process").mkdir()
    through = run_sweep(spec, tmp_path / "fmu", workers=1, engine=Engine(fmu="python", fmu_dir=str(python_fmu_dir)))
    in_process = run_sweep(spec, tmp_path / "in-process", workers=1)
    assert through.failed == in_process.failed == 0
    fmu_rows, rows = through.table.rows, in_process.table.rows
    assert [r["interaction_force_rms_N"] for r in fmu_rows] == [r["interaction_force_rms_N"] for r in rows]
    assert fmu_rows[0]["interaction_force_rms_N"] != fmu_rows[1]["interaction_force_rms_N"]


@pytest.mark.parametrize("name", ["gait-td-7y-transparent", "gait-td-7y"])
def test_the_scenario_fmu_gives_any_scenarios_reference_as_pus6_evaluates_it(name, python_fmu_dir):
    """``scenario_text``: a gait scenario's reference and disturbance out of the scenario FMU, for hosts without
    pus6's master; with the child the gait's clock at all points at once (as in-process), else at each point."""
    scenario = load_scenario(name).with_overrides(duration=0.05)
    h, n = scenario.step, 50
    unit = open_fmu(python_fmu_dir / FMU_FILES["scenario"], "scenario")
    try:
        unit.set_parameters({"scenario_text": scenario.to_toml()})
        unit.initialise(0.0)
        refs = unit.references([f"{v}[{i}]" for v in ("x_d", "x_d_dot", "x_d_ddot", "wrench") for i in range(1, 7)])
        got = np.empty((n + 1, 24))
        values = (ctypes.c_double * 24)()
        for k in range(n + 1):
            unit.get(refs, values)
            got[k] = values
            if k < n:
                unit.step(k * h, h)
        if name == "gait-td-7y":
            with pytest.raises(CoSimulationError):  # no child: not bound to the scenario's points; a bad step fails
                unit.step(n * h, -1.0)
    finally:
        unit.close()
    times = np.arange(n + 1) * h
    trajectory = scenario.trajectory()
    if scenario.child is not None:
        clock = trajectory.evaluate(times)
        expected = [clock.x, clock.x_dot, clock.x_ddot]
    else:
        samples = [trajectory.evaluate(t) for t in times]
        expected = [np.array([getattr(s, field) for s in samples]) for field in ("x", "x_dot", "x_ddot")]
    expected.append(np.array([scenario.disturbance()(t) for t in times]))
    np.testing.assert_array_equal(got, np.hstack(expected))
    assert np.ptp(got[:, 1]) > 1e-6  # the gait moves (its ramp: a few µm in the first 50 ms)


def test_a_child_scenario_too_long_for_the_fmus_is_refused_before_it_fills_the_memory(python_fmu_dir):
    """A wrong duration must not make an FMU evaluate the child's gait for 10^10 points inside its host."""
    text = load_scenario("gait-td-7y-transparent").to_toml().replace("duration = 30.0", "duration = 1e7")
    assert "duration = 1e7" in text
    for role, name in (("plant", "child_scenario"), ("scenario", "scenario_text")):
        unit = open_fmu(python_fmu_dir / FMU_FILES[role], role)
        try:
            unit.set_parameters({name: text})
            with pytest.raises(CoSimulationError, match=r"duration 1e\+07 s .* 10000000000 steps, more than the FMUs"):
                unit.initialise(0.0)
        finally:
            unit.close()
