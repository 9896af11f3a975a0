"""The drive model of ``[actuation]`` in the plant FMUs (``drives = 1``, docs/fmu.md "The drives").

The built-in gait scenarios (encoders and drives: current-loop lag, speed limiter, friction, end stops)
run through pus6's master and the native FMUs bit for bit as in-process (the compiled loop, which equals the
Python loop bit for bit, tests/test_compiled_loop.py); the speed limiter acts and an end stop ends the run at
the same sample, naming the slider. The native plant's own drive outputs equal pus6's functions, its FMU
state carries the current loop, and Model Exchange refuses the drives.

The pythonfmu plant's drives are checked in this process, its slave class stepped as pus6's
:func:`~pus6.hardware.actuation.advance` (bit for bit) and failing at an end stop, and through the pythonfmu
FMUs on one gait preset (0.3 s, bit for bit as the Python loop). Through a pythonfmu FMU the same code runs in
the FMU's own copy of pus6, whose numba kernels compile anew in every test process (about 45-60 s for the
drives), so the other runs through the pythonfmu FMUs (the limiter, an end stop) are marked slow
(``-m slow``).
"""

from __future__ import annotations

import copy
import ctypes

import numpy as np
import pytest
import tomli_w
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)
from fmpy.logging import addLoggerProxy
from native_tools import ERROR, OK, Instance

from fmu_src.native.build import FMU_SRC, slave_class
from pus6.fmi import cosimulate, fmu_parameters
from pus6.hardware.actuation import DriveState, advance, at_sample, sample_uncertainty
from pus6.scenario import Scenario, load_scenario

GAITS = ("gait-td-7y", "gait-cp-7y", "gait-fast-12y")


def _changed(scenario: Scenario, **actuation) -> Scenario:
    """``scenario`` with keys of its ``[actuation]`` table replaced."""
    data = copy.deepcopy(scenario.data)
    data["actuation"].update(actuation)
    return Scenario.from_text(tomli_w.dumps(data), source=f"{scenario.name} (test copy)")


def _assert_bit_for_bit(fmu, reference) -> None:
    assert set(fmu.signals) == set(reference.signals)
    np.testing.assert_array_equal(fmu.time, reference.time)
    for name, signal in reference.signals.items():
        np.testing.assert_array_equal(fmu.signals[name], signal, err_msg=name)


@pytest.mark.parametrize("name", GAITS)
def test_gait_presets_through_the_native_fmus_equal_in_process_bit_for_bit(name, native_fmu_dir):
    scenario = load_scenario(name).with_overrides(duration=1.0)
    reference = scenario.run()
    assert reference.stable and "tau_applied" in reference.signals  # the drives ran
    fmu = cosimulate(scenario, fmu_dir=native_fmu_dir)
    assert fmu.stable, fmu.failure
    _assert_bit_for_bit(fmu, reference)
    assert np.abs(fmu.signals["friction"]).max() > 1.0  # the Coulomb friction acted


def test_a_gait_preset_through_the_pythonfmu_fmus_equals_the_python_loop_bit_for_bit(python_fmu_dir):
    scenario = load_scenario("gait-fast-12y").with_overrides(duration=0.3)
    reference = scenario.run(loop="python")
    fmu = cosimulate(scenario, fmu_dir=python_fmu_dir)
    assert fmu.stable and reference.stable, (fmu.failure, reference.failure)
    _assert_bit_for_bit(fmu, reference)


#: The FMU kinds of a run through pus6's master: the pythonfmu one slow (module docstring; the gait preset above
#: runs through the pythonfmu FMUs by default).
KINDS = ["native", pytest.param("python", marks=pytest.mark.slow)]


@pytest.mark.parametrize("kind", KINDS)
def test_the_speed_limiter_acts_through_the_fmus_as_in_process(kind, request):
    fmu_dir = request.getfixturevalue("native_fmu_dir" if kind == "native" else "python_fmu_dir")
    scenario = _changed(load_scenario("gait-td-7y"), speed_limit=0.015).with_overrides(duration=0.4)
    reference = scenario.run()
    fmu = cosimulate(scenario, fmu_dir=fmu_dir)
    _assert_bit_for_bit(fmu, reference)
    assert fmu.signals["speed_limited"].sum() > 20  # the limiter cut the force at many samples
    assert np.abs(fmu.signals["d_dot"]).max() < 0.02  # and held the sliders near 15 mm/s (they reach 29 without)


@pytest.mark.parametrize("kind", KINDS)
def test_an_end_stop_ends_the_fmu_run_at_the_in_process_sample(kind, request):
    fmu_dir = request.getfixturevalue("native_fmu_dir" if kind == "native" else "python_fmu_dir")
    scenario = _changed(load_scenario("gait-td-7y"), stroke_min=0.087).with_overrides(duration=0.5)
    reference = scenario.run()
    assert not reference.stable and "slider 1 reached its lower end stop 0.087 m" in reference.failure
    fmu = cosimulate(scenario, fmu_dir=fmu_dir)
    assert not fmu.stable
    assert "slider 1 reached its lower end stop 0.087 m" in fmu.failure, fmu.failure
    assert "ms after the" in fmu.failure
    _assert_bit_for_bit(fmu, reference)  # the same samples up to the one before the stop


@pytest.fixture
def driven_plant(native_fmu_dir):
    """The native plant with gait-td-7y's drives, initialised at its start."""
    scenario = load_scenario("gait-td-7y")
    plant = Instance(native_fmu_dir / "Pus6Plant.fmu", "drives")
    plant.initialise(fmu_parameters(scenario, scenario.step)["plant"])
    yield plant, scenario.cosimulation_setup()
    plant.close()


def _vector(plant: Instance, name: str) -> np.ndarray:
    return np.array(plant.get(*(f"{name}[{i}]" for i in range(1, 7))))


def test_the_native_plant_outputs_and_steps_the_drives_as_pus6(driven_plant):
    """Its drive outputs are pus6's at_sample (to round-off: the slider rates are summed in the kernel's order,
    not numpy's), and a step is pus6's advance bit for bit, the current loop starting at the first command."""
    plant, setup = driven_plant
    hold = setup.plant.inverse_dynamics(setup.x0, setup.x_dot0, np.zeros(6))
    x, x_dot, state = setup.x0, setup.x_dot0, None
    for k, tau in enumerate((hold + 40.0, hold - 25.0, hold + 500.0)):  # the last beyond the peak force
        plant.set({f"tau[{i}]": float(v) for i, v in enumerate(tau, start=1)})
        state = state or DriveState.start(setup.actuation, tau)
        applied, signals = at_sample(setup.plant, setup.actuation, x, x_dot, state, tau)
        dq = sample_uncertainty(setup.plant, setup.plant.nominal(), x, x_dot, applied, tau, np.zeros(6))[1]
        if k == 2:
            assert np.abs(signals["tau_applied"]).max() <= 300.0  # the peak force clipped the command
        for name in ("tau_applied", "friction", "speed_limited"):
            np.testing.assert_allclose(_vector(plant, name), signals[name], rtol=1e-12, atol=1e-12, err_msg=name)
        np.testing.assert_array_equal(_vector(plant, "drive_lag"), state.lag)
        np.testing.assert_allclose(_vector(plant, "dq"), dq, rtol=1e-9, atol=1e-9)
        assert plant.call("doStep", k * setup.step, setup.step) == OK
        x, x_dot, state = advance(setup.plant, setup.actuation, x, x_dot, state, tau, np.zeros(6), setup.step, 0)
        np.testing.assert_array_equal(_vector(plant, "x"), x)
        np.testing.assert_array_equal(_vector(plant, "x_dot"), x_dot)
        np.testing.assert_array_equal(_vector(plant, "actuator_work"), state.work)
        np.testing.assert_array_equal(_vector(plant, "friction_loss"), state.loss)


def test_the_fmu_state_carries_the_current_loop(driven_plant):
    """A restored FMU state repeats the step taken from it bit for bit, the current loop's lag included."""
    plant, setup = driven_plant
    hold = setup.plant.inverse_dynamics(setup.x0, setup.x_dot0, np.zeros(6))
    plant.set({f"tau[{i}]": float(v) for i, v in enumerate(hold, start=1)})
    assert plant.call("doStep", 0.0, setup.step) == OK
    plant.set({f"tau[{i}]": float(v) + 80.0 for i, v in enumerate(hold, start=1)})  # a step the lag delays
    saved = plant.slave.getFMUstate()
    assert plant.call("doStep", setup.step, setup.step) == OK
    first = [_vector(plant, name) for name in ("x", "x_dot", "drive_lag", "actuator_work")]
    plant.slave.setFMUstate(saved)
    assert plant.call("doStep", setup.step, setup.step) == OK
    again = [_vector(plant, name) for name in ("x", "x_dot", "drive_lag", "actuator_work")]
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a, b)
    assert 0.0 < (first[2] - hold).min() < 80.0  # the lag had not caught up with the command
    plant.slave.freeFMUstate(saved)


def test_model_exchange_refuses_the_drives_naming_why(native_fmu_dir, tmp_path):
    fmu = native_fmu_dir / "Pus6Plant.fmu"
    description = read_model_description(str(fmu))
    messages: list[str] = []
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, category, text: messages.append(text.decode()))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(ctypes.byref(callbacks))
    model = FMU2Model(guid=description.guid, unzipDirectory=extract(str(fmu), str(tmp_path / "unzipped")),
                      modelIdentifier=description.modelExchange.modelIdentifier, instanceName="me")
    model.instantiate(callbacks=callbacks)
    vr = {v.name: v.valueReference for v in description.modelVariables}
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    model.setInteger([vr["drives"]], [1])
    with pytest.raises(FMICallException) as refused:
        model.exitInitializationMode()
    model.freeInstance()
    assert refused.value.status == ERROR
    assert any("drives = 1: the drive model" in m and "co-simulation only" in m for m in messages), messages


@pytest.fixture(scope="module")
def python_plant():
    """A function giving the pythonfmu plant's slave (fmu_src/plant.py, in this process with pus6 itself)
    initialised with gait-td-7y's parameters and ``changes`` to its ``[actuation]``, and the scenario's set-up."""
    cls = slave_class(FMU_SRC / "plant.py")

    def make(**changes):
        scenario = _changed(load_scenario("gait-td-7y"), **changes)
        plant = cls(instance_name="drives", resources=None)
        refs = {v.name: vr for vr, v in plant.vars.items()}
        for name, value in fmu_parameters(scenario, scenario.step)["plant"].items():
            setter = plant.set_integer if isinstance(value, int) else plant.set_real
            setter([refs[name]], [value])
        plant.exit_initialization_mode()
        return plant, refs, scenario.cosimulation_setup()

    return make


def _python_vector(plant, refs, name: str) -> np.ndarray:
    return np.array(plant.get_real([refs[f"{name}[{i}]"] for i in range(1, 7)]))


def test_the_python_plant_steps_the_drives_as_pus6(python_plant):
    """The pythonfmu plant's outputs are pus6's at_sample and sample_uncertainty and its steps pus6's advance,
    bit for bit, the current loop starting at the first command (what its FMU runs, module docstring)."""
    plant, refs, setup = python_plant()
    assert plant.drives == 1 and setup.actuation.time_constant > 0.0
    hold = setup.plant.inverse_dynamics(setup.x0, setup.x_dot0, np.zeros(6))
    x, x_dot, state = setup.x0, setup.x_dot0, None
    for k, tau in enumerate((hold + 40.0, hold - 25.0, hold + 500.0)):  # the last beyond the peak force
        plant.set_real([refs[f"tau[{i}]"] for i in range(1, 7)], list(tau))
        state = state or DriveState.start(setup.actuation, tau)
        applied, signals = at_sample(setup.plant, setup.actuation, x, x_dot, state, tau)
        for name in ("tau_applied", "friction", "speed_limited"):
            np.testing.assert_array_equal(_python_vector(plant, refs, name), signals[name], err_msg=name)
        np.testing.assert_array_equal(_python_vector(plant, refs, "drive_lag"), state.lag)
        dq = sample_uncertainty(setup.plant, setup.plant.nominal(), x, x_dot, applied, tau, np.zeros(6))[1]
        np.testing.assert_array_equal(_python_vector(plant, refs, "dq"), dq)
        assert plant.do_step(k * setup.step, setup.step)
        x, x_dot, state = advance(setup.plant, setup.actuation, x, x_dot, state, tau, np.zeros(6), setup.step, 0)
        for name, value in (("x", x), ("x_dot", x_dot), ("actuator_work", state.work), ("friction_loss", state.loss)):
            np.testing.assert_array_equal(_python_vector(plant, refs, name), value, err_msg=name)
    assert np.abs(signals["tau_applied"]).max() <= 300.0  # the peak force clipped the last command
    assert not np.array_equal(state.lag, hold + 500.0)  # the current loop lags


def test_the_python_plant_fails_a_step_at_an_end_stop_naming_the_slider(python_plant):
    plant, refs, setup = python_plant(stroke_min=0.0878)  # slider 1 starts at 0.08803 m
    tau = setup.plant.inverse_dynamics(setup.x0, setup.x_dot0, np.zeros(6))
    tau[0] -= 300.0  # slider 1 drops
    plant.set_real([refs[f"tau[{i}]"] for i in range(1, 7)], list(tau))
    steps = 0
    while plant.do_step(steps * setup.step, setup.step):
        steps += 1
        assert steps < 100, "no end stop reached"
    message = plant.log_queue[-1].msg
    assert "slider 1 reached its lower end stop 0.0878 m" in message and "ms after the sample" in message, message
