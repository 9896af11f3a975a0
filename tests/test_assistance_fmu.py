"""The assistance in the controller FMU by parameters (``assistance_mode``, docs/fmu.md): both kinds, native and
pythonfmu, turn the same F/T readings into the same reference and forces, bit for bit; pus6's master runs the
transparent and assist-as-needed child built-ins through the native FMUs as the Python loop runs them; and what
the FMUs cannot do is refused, naming it."""

from __future__ import annotations

import re

import numpy as np
import pytest
from instance_io import get_values, open_instance, set_values

from pus6.fmi.child import assistance_parameters
from pus6.fmi.instance import CoSimulationError, FmuInstance
from pus6.fmi.master import cosimulate
from pus6.interaction.assistance import FMU_RULES, SYNC_RULES
from pus6.scenario import Scenario, load_scenario
from pus6.tables import indexed_names

STEP, STEPS = 1e-3, 120
#: What the controller's step writes that the assistance decides (the reference used, the forces, its state).
_OUTPUTS = ("x_d_used", "x_d_dot_used", "x_d_ddot_used", "tau", "dq_hat", "s")
_SCALARS = ("assist_gain", "robot_phase", "robot_cadence")


def _variant(name: str, *replacements: tuple[str, str]) -> Scenario:
    """The built-in ``name`` with its text's ``replacements`` made (each must be found)."""
    text = load_scenario(name).text
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new)
    return Scenario.from_text(text, f"{name}-variant.toml")


def _estimate_aan() -> Scenario:
    """gait-cp-7y-aan with the sensorless force (the disturbance estimate) and the paper's Euler-rate map."""
    return _variant("gait-cp-7y-aan", ('mode = "assist-as-needed"', 'mode = "assist-as-needed"\nforce_source = "estimate"'),
                    ("[controller]", '[mechanism]\neuler_rates = "paper"\n\n[controller]'))


def _assert_same_run(fmu, in_process) -> None:
    assert fmu.failure == in_process.failure
    for name, values in in_process.signals.items():
        np.testing.assert_array_equal(fmu.signals[name], values, err_msg=name, strict=True)


@pytest.mark.parametrize("scenario", ["gait-td-7y-transparent", "gait-cp-7y-aan", "estimate-paper",
                                      "gait-td-7y-speedup"])
def test_the_native_fmus_assist_the_child_as_the_python_loop_bit_for_bit(scenario, native_fmu_dir):
    """Native plant (the child's body by child_body) and native controller (the assistance by assistance_*, the
    speed-up's gait synchronised; the master presses its e-stop at gait-cp-7y-aan's interaction-force limit):
    every signal as the Python loop."""
    chosen = _estimate_aan() if scenario == "estimate-paper" else load_scenario(scenario)
    duration = 1.5 if chosen.child.assistance.sync else 0.4  # past the ramp's half (0.96 s), where the estimator locks
    in_process = chosen.run(duration=duration, loop="python")
    fmu = cosimulate(chosen, duration=duration, fmu_dir=native_fmu_dir)
    assert np.ptp(fmu.signals["x_d"][:, 0]) > 0  # the reference moved: the admittance followed the child
    if chosen.child.assistance.sync:  # the estimator locked and moved the robot's cadence
        assert np.ptp(fmu.signals["assist"][:, 3]) > 0
    _assert_same_run(fmu, in_process)


@pytest.fixture(params=["native", "python"])
def controller_path(request):
    folder = request.getfixturevalue("native_fmu_dir" if request.param == "native" else "python_fmu_dir")
    return folder / "Pus6Controller.fmu"


def _vector(name: str, values) -> dict[str, float]:
    return dict(zip(indexed_names(name), map(float, values)))


def _run_controller(path, parameters: dict, steps: int = STEPS) -> np.ndarray:
    """The controller's outputs (:data:`_OUTPUTS`, :data:`_SCALARS`) over ``steps`` steps of random readings and
    measured states about gait-cp-7y-aan's start, the reference inputs on its gait."""
    setup = load_scenario("gait-cp-7y-aan").with_overrides(duration=steps * STEP).cosimulation_setup(STEP)
    reference = setup.trajectory.evaluate(np.arange(steps) * STEP)
    rng = np.random.default_rng(11)
    unit = open_instance(path, "controller", parameters)
    names = [n for name in _OUTPUTS for n in indexed_names(name)] + list(_SCALARS)
    rows = []
    try:
        unit.initialise(0.0)
        for k in range(steps):
            x = setup.x0 + 1e-4 * rng.standard_normal(6)
            inputs = {**_vector("x", x), **_vector("x_dot", 1e-3 * rng.standard_normal(6)),
                      **_vector("x_d", reference.x[k]), **_vector("x_d_dot", reference.x_dot[k]),
                      **_vector("x_d_ddot", reference.x_ddot[k]),
                      **_vector("f_meas", np.r_[5.0, 3.0, 2.0, 0.4, 0.3, 0.2] * rng.standard_normal(6))}
            set_values(unit, inputs)
            unit.step(k * STEP, STEP)
            rows.append(get_values(unit, names))
    finally:
        unit.close()
    return np.array(rows)


@pytest.mark.parametrize(("mode", "source", "sync"), [(1, 0, 0), (2, 0, 0), (2, 1, 0), (0, 0, 1), (2, 0, 1)])
def test_both_controller_kinds_assist_alike_bit_for_bit(mode, source, sync, native_fmu_dir, python_fmu_dir):
    """The same readings give the same reference, forces, gain and phase in the native and the pythonfmu kind, and
    the assistance does move the reference off the inputs (the reference used is not x_d)."""
    setup = load_scenario("gait-td-7y-speedup" if sync else "gait-cp-7y-aan").cosimulation_setup(STEP)
    parameters = assistance_parameters(setup) | {"assistance_mode": mode, "assistance_force_source": source,
                                                 "assistance_gain_initial": 0.5, "assistance_ramp_duration": 0.05}
    native = _run_controller(native_fmu_dir / "Pus6Controller.fmu", parameters)
    python = _run_controller(python_fmu_dir / "Pus6Controller.fmu", parameters)
    np.testing.assert_array_equal(native, python, strict=True)
    reference = setup.trajectory.evaluate(np.arange(STEPS) * STEP)
    assert np.abs(native[:, :6] - reference.x).max() > 1e-6  # the admittance moved it
    cadence = native[:, -1]
    if sync:  # the estimator moves the cadence off the normative one
        assert cadence[0] == 1.0 / setup.trajectory.stride_time and np.ptp(cadence) > 0
    else:
        assert (cadence == 1.0 / setup.trajectory.stride_time).all()
    if mode == 2:
        assert native[-1, -3] != 0.5  # the gain learned


@pytest.mark.parametrize(("change", "message"), [
    ({"assistance_admittance_mass[2]": 0.0},
     "assistance admittance_mass[2] must be a positive finite number, got 0.0"),
    ({"assistance_gain_initial": 0.7, "assistance_gain_max": 0.5},
     "assistance gain_initial must be <= gain_max, got 0.7 > 0.5"),
    ({"assistance_forgetting": 1.5}, "assistance forgetting must be a number in [0, 1], got 1.5"),
    ({"assistance_harness_stiffness[6]": -1.0},
     "assistance harness_stiffness[6] must be a positive finite number, got -1.0"),
    ({"assistance_mode": 3}, "parameter assistance_mode must be 0..2, got 3"),
    ({"assistance_force_source": 2}, "parameter assistance_force_source must be 0..1, got 2"),
    ({"assistance_sync": 2}, "parameter assistance_sync must be 0 (off) or 1 (on), got 2"),
    ({"assistance_cycle_imag[3,4]": float("inf")},  # the native layer refuses it when it is set
     ("assistance cycle_imag[3,4] must be a finite number, got inf", "assistance_cycle_imag[3,4] = inf rejected")),
    ({"assistance_ramp_duration": -1.0}, "assistance ramp_duration must be a finite number >= 0, got -1.0"),
])
def test_both_controller_kinds_refuse_bad_assistance_parameters_naming_them(change, message, controller_path):
    words = message if isinstance(message, tuple) else (message,)
    unit = FmuInstance(controller_path, "controller")
    try:
        with pytest.raises(CoSimulationError, match="|".join(map(re.escape, words))):
            unit.set_parameters({"assistance_mode": 2} | change)
            unit.initialise(0.0)
    finally:
        unit.close()


def test_both_controller_kinds_refuse_a_reading_that_is_not_finite(controller_path):
    """The native kind refuses it when it is set, the pythonfmu kind at the step; both name it."""
    unit = open_instance(controller_path, "controller", {"assistance_mode": 1})
    try:
        unit.initialise(0.0)
        with pytest.raises(CoSimulationError, match=r"input f_meas\[4\] (= nan rejected|is nan)"):
            set_values(unit, {"f_meas[4]": float("nan")})
            unit.step(0.0, STEP)
    finally:
        unit.close()


def test_the_fmu_parameters_are_the_assistance_rules():
    """Every rule of FMU_RULES is a parameter the master sets (those of sync with sync only), with the value
    in-process runs take."""
    setup = load_scenario("gait-cp-7y-aan").cosimulation_setup(STEP)
    values = assistance_parameters(setup)
    assert values["assistance_mode"] == 2 and values["assistance_force_source"] == 0 and values["assistance_sync"] == 0
    assert values["assistance_stride_time"] == setup.trajectory.stride_time
    assert [values[f"assistance_error_scale[{i}]"] for i in range(1, 7)] == list(setup.child.assistance.error_scale)
    named = {name.split("[")[0].removeprefix("assistance_") for name in values}
    assert named == {rule.field for rule in FMU_RULES if rule not in SYNC_RULES} | {"mode", "force_source", "sync"}
    synchronised = load_scenario("gait-td-7y-speedup").cosimulation_setup(STEP)
    values = assistance_parameters(synchronised)
    assert {name.split("[")[0].removeprefix("assistance_") for name in values} >= {rule.field for rule in SYNC_RULES}
    gait = synchronised.trajectory
    assert values["assistance_ramp_duration"] == gait.ramp_duration
    assert [values[f"assistance_cycle_imag[{j + 1},3]"] for j in range(gait.cycle.shape[0])] == list(gait.cycle.imag[:, 2])
