"""The native (compiled) FMUs: self-contained, same interface as the Python FMUs, same results
as the library, errors the standard's way.

Built once per source version by the ``native_fmu_dir`` fixture (tests/conftest.py); the
Python FMUs they are compared with by ``fmu_dir`` (tests/test_fmu.py's fixture, repeated here
so that this module does not load pythonfmu FMUs).
"""

from __future__ import annotations

import subprocess
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from native_tools import ERROR, OK, Instance

from pus6 import Mechanism
from pus6.fmi import cosimulate
from pus6.model.dynamics import rk4_substeps
from pus6.results.metrics import compute_metrics
from pus6.scenario import load_scenario

FMUS = {"plant": "Pus6Plant", "controller": "Pus6Controller", "scenario": "Pus6Scenario"}
HOME = [0.0, 0.42, 0.0, 0.0, 0.0, 0.0]


def _names(name: str) -> list[str]:
    return [f"{name}[{i}]" for i in range(1, 7)]


def _vector(instance: Instance, name: str) -> np.ndarray:
    return np.array(instance.get(*_names(name)))


def _set_vector(instance: Instance, name: str, values) -> None:
    instance.set(dict(zip(_names(name), map(float, values))))


@pytest.fixture()
def plant(native_fmu_dir):
    instance = Instance(native_fmu_dir / "Pus6Plant.fmu", "plant")
    yield instance
    instance.close()


# ---------------------------------------------------------------------------- self-contained
@pytest.mark.parametrize("name", list(FMUS))
def test_binary_needs_only_libc_and_libm_and_sources_are_declared(native_fmu_dir, name, tmp_path):
    fmu = native_fmu_dir / f"{FMUS[name]}.fmu"
    with zipfile.ZipFile(fmu) as archive:
        files = archive.namelist()
        archive.extractall(tmp_path)
    assert f"binaries/linux64/{FMUS[name]}.so" in files
    assert not [f for f in files if f.endswith(".py")], "a native FMU carries no Python"
    dynamic = subprocess.run(["readelf", "-d", str(tmp_path / "binaries/linux64" / f"{FMUS[name]}.so")],
                             capture_output=True, text=True, check=True).stdout
    needed = {line.split("[")[1].rstrip("]") for line in dynamic.splitlines() if "(NEEDED)" in line}
    assert needed <= {"libc.so.6", "libm.so.6"}, needed
    declared = set(read_model_description(str(fmu)).buildConfigurations[0].sourceFileSets[0].sourceFiles)
    sources = {Path(f).name for f in files if f.startswith("sources/") and f.endswith(".c")}
    assert declared == sources and f"model_{name}.c" in sources and f"{name}_generated.c" in sources


@pytest.mark.parametrize("name", list(FMUS))
def test_same_variables_as_the_python_fmu(native_fmu_dir, python_fmu_dir, name):
    native = read_model_description(str(native_fmu_dir / f"{FMUS[name]}.fmu"))
    python = read_model_description(str(python_fmu_dir / f"{FMUS[name]}.fmu"))

    def table(description):
        return [(v.name, v.valueReference, v.type, v.causality, v.variability, v.unit, v.start, v.description)
                for v in description.modelVariables]

    # The native FMUs keep the Python FMU's variables with their value references up to the String parameter
    # only the Python kind carries (child_scenario, scenario_text) and every variable after it; the native plant
    # adds the derivative of x_dot for Model Exchange (tests/test_native_model_exchange.py) after them.
    names = [v.name for v in python.modelVariables]
    kept = names.index({"plant": "child_scenario", "controller": "child_scenario", "scenario": "scenario_text"}[name])
    extra = [f"x_ddot[{i}]" for i in range(1, 7)] if name == "plant" else []
    assert table(native)[:kept] == table(python)[:kept]
    assert [v.name for v in native.modelVariables[kept:]] == extra
    assert python.modelVariables[kept].type == "String"
    assert native.coSimulation.needsExecutionTool is False
    assert native.coSimulation.canGetAndSetFMUstate and native.coSimulation.canSerializeFMUstate
    assert native.coSimulation.canHandleVariableCommunicationStepSize is (name != "controller")
    assert native.guid != python.guid


def test_start_values_are_the_library_values_exactly(native_fmu_dir):
    from pus6 import MechanismParameters

    start = {v.name: v.start for v in read_model_description(str(native_fmu_dir / "Pus6Plant.fmu")).modelVariables}
    paper = MechanismParameters.paper()
    for field in ("rail_points", "platform_joints", "platform_inertia", "link_inertia_transverse", "gravity"):
        values = np.ravel(getattr(paper, field))
        names = [field] if np.ndim(getattr(paper, field)) == 0 else [n for n in start if n.startswith(field + "[")]
        assert [float(start[n]) for n in names] == values.tolist(), field


def test_only_the_plant_dq_and_drive_outputs_have_direct_feedthrough(native_fmu_dir):
    drive_outputs = ("tau_applied", "friction", "speed_limited", "drive_lag")
    for name, identifier in FMUS.items():
        description = read_model_description(str(native_fmu_dir / f"{identifier}.fmu"))
        for unknown in description.outputs:
            feedthrough = {v.name.split("[")[0] for v in unknown.dependencies}
            if name == "plant" and unknown.variable.name.startswith("dq["):
                assert feedthrough == {"tau", "wrench"}, unknown.variable.name
            elif name == "plant" and unknown.variable.name.split("[")[0] in drive_outputs:
                assert feedthrough == {"tau"}, unknown.variable.name
            else:
                assert feedthrough == set(), unknown.variable.name


# ---------------------------------------------------------------------------- equivalence
def test_plant_open_loop_equals_the_library_over_2_s(plant):
    """From the equilibrium at home with a vertical velocity, under the holding forces plus a
    vertical oscillation (open loop: the mechanism's toppling modes stay unexcited), the native
    plant and pus6.Mechanism.integrate_held agree to 1e-10 relative on the whole state for 2 s."""
    eps = {"eps_M": 0.05, "eps_C": 0.05, "eps_G": 0.05}
    x_dot0 = [0.0, 0.002, 0.0, 0.0, 0.0, 0.0]
    plant.initialise({**eps, **dict(zip(_names("x_dot0"), x_dot0))})
    library = Mechanism.paper().with_model_error(0.05, 0.05, 0.05)
    x, v = np.array(HOME), np.array(x_dot0)
    hold = library.inverse_dynamics(x, np.zeros(6), np.zeros(6))
    h, worst = 1e-3, 0.0
    for k in range(2000):
        tau = hold + 0.5 * np.sin(3.0 * k * h)
        wrench = np.array([0.0, 0.2, 0.0, 0.0, 0.0, 0.0]) * np.sin(0.5 * k * h)
        _set_vector(plant, "tau", tau)
        _set_vector(plant, "wrench", wrench)
        assert plant.call("doStep", k * h, h) == OK
        x, v = library.integrate_held(x, v, tau, wrench, h, rk4_substeps(h))
        state = np.concatenate([_vector(plant, "x"), _vector(plant, "x_dot")])
        ref = np.concatenate([x, v])
        worst = max(worst, float(np.max(np.abs(state - ref) / np.maximum(np.abs(ref), 1e-3))))
    assert worst <= 1e-10
    assert np.abs(x - HOME).max() > 1e-4, "the test must move the platform"
    assert plant.errors() == []
    x_ddot = library.forward_dynamics(x, v, tau, wrench)
    dq = library.lumped_uncertainty(Mechanism.paper(), x, v, x_ddot, wrench)
    np.testing.assert_allclose(_vector(plant, "dq"), dq, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(_vector(plant, "d_dot"), library.slider_velocities(x, v), rtol=1e-10, atol=1e-14)
    assert plant.get("jacobian_condition")[0] == pytest.approx(library.condition_number(x), rel=1e-12)


@pytest.mark.parametrize("case, duration", [("paper-case1", 2.0), ("paper-case2", 6.5)])
def test_closed_loop_through_native_fmus_equals_in_process(native_fmu_dir, case, duration):
    scenario = load_scenario(case)
    fmu = cosimulate(scenario, duration=duration, fmu_dir=native_fmu_dir)
    ref = scenario.run(duration=duration)
    assert fmu.stable and ref.stable
    np.testing.assert_array_equal(fmu.time, ref.time)
    assert np.abs(fmu.signals["x"] - ref.signals["x"]).max() <= 1e-8
    for name in ("x_dot", "d", "tau", "dq_hat", "dq", "s", "x_d", "wrench"):
        scale = np.abs(ref.signals[name]).max()
        assert np.abs(fmu.signals[name] - ref.signals[name]).max() <= 1e-6 * scale, name


@pytest.mark.parametrize("case", ["paper-case1", "paper-case2"])
def test_50_s_metrics_agree_with_in_process_to_3_digits(native_fmu_dir, case):
    scenario = load_scenario(case)
    steps = scenario.disturbance().step_times
    native = compute_metrics(cosimulate(scenario, fmu_dir=native_fmu_dir), steps)
    ref = compute_metrics(scenario.run(), steps)
    assert native["stable"] and ref["stable"]
    for key in ("max_abs_position_error_m", "max_abs_angle_error_rad", "rms_position_error_m", "rms_angle_error_rad",
                "max_abs_force_N", "force_total_variation_N"):
        assert native[key] == pytest.approx(ref[key], rel=5e-4), key


# ---------------------------------------------------------------------------- errors
def test_nan_input_is_refused_with_the_variable_named(plant):
    plant.initialise()
    status = plant.call("setReal", [plant.vr["tau[3]"]], [float("nan")])
    assert status == ERROR
    assert any("tau[3]" in text and "nan" in text.lower() for text in plant.errors())


def test_bad_parameter_is_an_error_naming_it(plant):
    assert plant.try_initialise({"platform_mass": -1.0}) == ERROR
    assert any("platform_mass" in text and "-1" in text for text in plant.errors())


#: FMU parameter changes that break one rule of pus6.MechanismParameters each (the native FMUs check
#: them from the generated mechanism_rules.h), with a word the refusal names. (A value that is not
#: finite never gets that far: fmi2SetReal refuses it.)
MECHANISM_CASES = [
    ({"link_inertia_transverse": 0.0}, "link_inertia_transverse"),
    ({"payload_mass": -3.0}, "payload_mass"),
    ({"platform_inertia[1,2]": 5e-4}, "symmetric"),
    ({"platform_inertia[2,2]": -6.62e-3}, "platform_inertia"),
    ({"platform_inertia[1,1]": 1e-3, "platform_inertia[2,2]": 1e-3, "platform_inertia[3,3]": 5e-3}, "triangle"),
    ({"payload_inertia[1,1]": -1e-3}, "payload_inertia"),
    ({"rail_axis[2]": 2.0}, "unit vector"),
    ({"stroke_min": 0.2, "stroke_max": 0.1}, "stroke_min < stroke_max"),
]


def _replaced(changes: dict[str, float]):
    """pus6.MechanismParameters.paper() with the FMU parameter ``changes`` (``name[i,j]``, 1-based)."""
    from pus6 import MechanismParameters

    paper = MechanismParameters.paper()
    fields: dict[str, object] = {}
    for name, value in changes.items():
        field, _, index = name.partition("[")
        if not index:
            fields[field] = value
            continue
        array = np.array(fields.get(field, getattr(paper, field)), dtype=float)
        array[tuple(int(i) - 1 for i in index.rstrip("]").split(","))] = value
        fields[field] = array
    return paper.replace(**fields)


@pytest.mark.parametrize("changes, word", MECHANISM_CASES)
def test_the_mechanism_rules_refuse_what_pus6_refuses(native_fmu_dir, changes, word):
    """Both native FMUs refuse each broken rule of pus6.MechanismParameters, naming it, as pus6 does."""
    from pus6 import ParameterError

    with pytest.raises(ParameterError, match=word):
        _replaced(changes)
    for identifier in ("Pus6Plant", "Pus6Controller"):
        unit = Instance(native_fmu_dir / f"{identifier}.fmu", identifier)
        try:
            assert unit.try_initialise(changes) == ERROR
            assert any(word in text for text in unit.errors()), (identifier, unit.errors())
        finally:
            unit.close()


def test_unreachable_initial_pose_is_an_error(plant):
    assert plant.try_initialise({"x0[1]": 0.5}) == ERROR
    assert any("x0" in text and "cannot reach" in text for text in plant.errors())


def test_leaving_the_workspace_fails_the_step_and_reset_gives_a_fresh_instance(native_fmu_dir):
    fresh = Instance(native_fmu_dir / "Pus6Plant.fmu", "fresh")
    try:
        fresh.slave.setupExperiment(startTime=0.0)
        fresh.slave.enterInitializationMode()
        values_fresh = fresh.all_values()
    finally:
        fresh.close()
    plant = Instance(native_fmu_dir / "Pus6Plant.fmu", "plant")  # created last: fmpy's logger proxy is per process
    try:
        plant.initialise()
        _set_vector(plant, "tau", [400.0, -400.0, 400.0, -400.0, 400.0, -400.0])
        statuses = [plant.call("doStep", k * 1e-3, 1e-3) for k in range(400)]
        assert ERROR in statuses
        assert any("Pus6Plant step" in text and "pose" in text for text in plant.errors())
        assert plant.call("reset") == OK
        plant.slave.setupExperiment(startTime=0.0)
        plant.slave.enterInitializationMode()
        assert plant.all_values() == values_fresh
        plant.slave.exitInitializationMode()
        assert plant.call("doStep", 0.0, 1e-3) == OK
    finally:
        plant.close()


def test_two_instances_in_one_process_are_independent(native_fmu_dir):
    first = Instance(native_fmu_dir / "Pus6Plant.fmu", "first")
    second = Instance(native_fmu_dir / "Pus6Plant.fmu", "second")
    try:
        first.initialise()
        second.initialise({"gravity[2]": -4.0})
        for unit in (first, second):
            assert unit.call("doStep", 0.0, 0.01) == OK  # free fall with tau = 0
        drop = [HOME[1] - _vector(unit, "x")[1] for unit in (first, second)]
        assert drop[0] == pytest.approx(0.5 * 9.80665 * 0.01**2, rel=1e-6)
        assert drop[1] == pytest.approx(0.5 * 4.0 * 0.01**2, rel=1e-6)
    finally:
        first.close()
        second.close()


def test_fmu_state_rollback_repeats_a_step_exactly(plant):
    plant.initialise()
    _set_vector(plant, "tau", [12.0, 11.0, 12.5, 11.5, 12.0, 11.0])
    state = plant.slave.getFMUstate()
    plant.slave.doStep(0.0, 1e-3)
    after = _vector(plant, "x")
    serialized = plant.slave.serializeFMUstate(plant.slave.getFMUstate())
    plant.slave.setFMUstate(state)
    assert np.array_equal(_vector(plant, "x"), HOME)
    plant.slave.doStep(0.0, 1e-3)
    assert np.array_equal(_vector(plant, "x"), after)
    plant.slave.doStep(1e-3, 1e-3)
    plant.slave.setFMUstate(plant.slave.deSerializeFMUstate(serialized))
    assert np.array_equal(_vector(plant, "x"), after)
    plant.slave.freeFMUstate(state)


# ---------------------------------------------------------------- the acceleration dq computed, reused
_MODEL_ERROR = {"eps_M": 0.05, "eps_C": -0.04, "eps_G": 0.03, "x_dot0[2]": 0.01, "x_dot0[4]": 0.02}


def _forces(k: int) -> np.ndarray:
    """Slider forces (N) of step ``k``: the holding forces of the nominal model and a ripple."""
    hold = Mechanism.paper().inverse_dynamics(HOME, np.zeros(6), np.zeros(6))
    return hold + 0.7 * np.sin(1.3 * k + np.arange(6))


def _state(instance: Instance) -> np.ndarray:
    return np.concatenate([_vector(instance, "x"), _vector(instance, "x_dot")])


def _plant_run(plant: Instance, read_dq: bool, change: Callable[[Instance, int], None] | None = None,
               steps: int = 5) -> np.ndarray:
    """The state of the initialised ``plant`` after ``steps`` 1-ms steps under :func:`_forces`, reading
    ``dq`` before every step if ``read_dq`` and then calling ``change(plant, k)`` when given."""
    for k in range(steps):
        _set_vector(plant, "tau", _forces(k))
        _set_vector(plant, "wrench", [0.0, 0.3 * k, 0.0, 0.0, 0.01, 0.0])
        if read_dq:
            _vector(plant, "dq")
        if change is not None:
            change(plant, k)
        assert plant.call("doStep", k * 1e-3, 1e-3) == OK
    return _state(plant)


def _plant_runs(native_fmu_dir, runs: list[tuple[bool, Callable | None]], parameters: dict | None = None):
    """:func:`_plant_run` of ``(read_dq, change)`` each in a new instance: their states."""
    states = []
    for read_dq, change in runs:
        plant = Instance(native_fmu_dir / "Pus6Plant.fmu", "plant")
        try:
            plant.initialise({**_MODEL_ERROR, **(parameters or {})})
            states.append(_plant_run(plant, read_dq, change))
        finally:
            plant.close()
    return states


@pytest.mark.parametrize("max_step", [1e-3, 2.5e-4], ids=["1 RK4 step", "4 substeps"])
def test_a_step_after_reading_dq_gives_the_same_bits_as_without(native_fmu_dir, max_step):
    """Reading dq computes the acceleration at the state and the inputs; the step that follows starts
    from it (its first RK4 stage): the states equal those of a plant whose dq is never read, bit for bit."""
    plain, read = _plant_runs(native_fmu_dir, [(False, None), (True, None)], {"max_step": max_step})
    assert np.array_equal(read, plain)
    assert np.abs(plain[:6] - HOME).max() > 1e-7, "the test must move the platform"


def _set_tau(plant: Instance, k: int) -> None:
    _set_vector(plant, "tau", _forces(k) + 0.25)


def _set_wrench(plant: Instance, k: int) -> None:
    _set_vector(plant, "wrench", [0.5, 0.3 * k, 0.0, 0.02, 0.01, 0.0])


@pytest.mark.parametrize("change", [_set_tau, _set_wrench], ids=["tau", "wrench"])
def test_an_input_set_after_reading_dq_is_not_stepped_with_the_stale_acceleration(native_fmu_dir, change):
    """dq read, then an input set: the step must use the new input's acceleration, as a plant that
    got the new input without reading dq does (the acceleration computed for dq is stale)."""
    changed, fresh, unchanged = _plant_runs(native_fmu_dir, [(True, change), (False, change), (True, None)])
    assert np.array_equal(changed, fresh)
    assert not np.array_equal(changed, unchanged), "the change must change the motion"


def test_a_restored_fmu_state_is_not_stepped_with_the_acceleration_read_before(native_fmu_dir):
    """dq read at one state, then an earlier FMU state restored (fmi2SetFMUstate): the step from the
    restored state repeats the step first taken from it, bit for bit."""
    plant = Instance(native_fmu_dir / "Pus6Plant.fmu", "plant")
    try:
        plant.initialise(_MODEL_ERROR)
        _set_vector(plant, "tau", _forces(0))
        start = plant.slave.getFMUstate()
        assert plant.call("doStep", 0.0, 1e-3) == OK
        first = _state(plant)
        _vector(plant, "dq")  # the acceleration after the first step, at the same inputs
        plant.slave.setFMUstate(start)
        assert plant.call("doStep", 0.0, 1e-3) == OK
        assert np.array_equal(_state(plant), first)
        plant.slave.freeFMUstate(start)
    finally:
        plant.close()


def test_a_reset_plant_is_not_stepped_with_the_acceleration_read_before(native_fmu_dir):
    """dq read after a few steps, then fmi2Reset and a new initialisation with nothing set: the next
    step (under the start values, tau = 0) equals a fresh instance's first step."""
    plant = Instance(native_fmu_dir / "Pus6Plant.fmu", "plant")
    fresh = Instance(native_fmu_dir / "Pus6Plant.fmu", "fresh")
    try:
        plant.initialise()
        moved = _plant_run(plant, read_dq=True)
        _vector(plant, "dq")
        assert plant.call("reset") == OK
        for unit in (plant, fresh):
            unit.initialise()
            assert unit.call("doStep", 0.0, 1e-3) == OK
        assert np.array_equal(_state(plant), _state(fresh))
        assert not np.array_equal(_state(plant), moved)
    finally:
        plant.close()
        fresh.close()


def test_controller_refuses_another_step_size(native_fmu_dir):
    controller = Instance(native_fmu_dir / "Pus6Controller.fmu", "controller")
    try:
        controller.initialise()
        _set_vector(controller, "x", HOME)
        _set_vector(controller, "x_d", HOME)
        assert controller.call("doStep", 0.0, 1e-3) == OK
        assert controller.call("doStep", 1e-3, 2e-3) == ERROR
        assert any("period" in text and "0.002" in text for text in controller.errors())
    finally:
        controller.close()


def test_controller_bad_gain_names_it(native_fmu_dir):
    controller = Instance(native_fmu_dir / "Pus6Controller.fmu", "controller")
    try:
        assert controller.try_initialise({"digital_phi2[4]": 2.5}) == ERROR
        assert any("digital_phi2[4]" in text and "2.5" in text for text in controller.errors())
    finally:
        controller.close()


def test_fmpy_simulate_fmu_runs_the_native_plant(native_fmu_dir):
    """fmpy's own simulator (not pus6's master) with the holding forces as input: the platform
    stays at home, as pus6.Mechanism says it must."""
    from fmpy import simulate_fmu

    hold = Mechanism.paper().inverse_dynamics(HOME, np.zeros(6), np.zeros(6))
    signals = np.array([(0.0, *hold), (1.0, *hold)], dtype=[("time", float)] + [(f"tau[{i}]", float) for i in range(1, 7)])
    result = simulate_fmu(str(native_fmu_dir / "Pus6Plant.fmu"), stop_time=1.0, output_interval=1e-3, input=signals,
                          output=["x[2]", "d[1]", "dq[2]"])
    assert len(result) == 1001
    assert np.abs(result["x[2]"] - HOME[1]).max() < 1e-12
    assert result["d[1]"][-1] == pytest.approx(Mechanism.paper().inverse_kinematics(HOME)[0], rel=1e-12)
    assert np.abs(result["dq[2]"]).max() < 1e-9  # no modelling error: the nominal model explains everything


#: A reachable pose beyond the conditioning limit of pus6.model.conditioning (kappa = 1500 > 1000): the
#: platform 0.182 m to the side, within 1e-7 m of the reach limit.
BEYOND_CONDITIONING_LIMIT = 0.18208385612227534


def test_initial_pose_beyond_the_conditioning_limit_is_an_error(plant):
    from pus6.model.conditioning import CONDITION_LIMIT

    x0 = [BEYOND_CONDITIONING_LIMIT, 0.42, 0.0, 0.0, 0.0, 0.0]
    assert Mechanism.paper().conditioning(x0).condition > CONDITION_LIMIT
    assert plant.try_initialise({"x0[1]": x0[0]}) == ERROR
    assert any("conditioning limit" in text and "x0" in text for text in plant.errors())


def test_controller_checks_its_nominal_model_and_the_measured_pose(native_fmu_dir):
    """The controller's mechanism parameters are validated like pus6.MechanismParameters, and a
    measured pose the nominal model cannot reach is an error naming it (as pus6.Mechanism raises)."""
    bad = Instance(native_fmu_dir / "Pus6Controller.fmu", "bad")
    try:
        assert bad.try_initialise({"link_mass": 0.0}) == ERROR
        assert any("link_mass" in text for text in bad.errors())
    finally:
        bad.close()
    controller = Instance(native_fmu_dir / "Pus6Controller.fmu", "controller")
    try:
        controller.initialise()
        _set_vector(controller, "x", [0.5, 0.42, 0.0, 0.0, 0.0, 0.0])
        _set_vector(controller, "x_d", HOME)
        assert controller.call("doStep", 0.0, 1e-3) == ERROR
        assert any("measured state" in text and "cannot reach" in text for text in controller.errors())
    finally:
        controller.close()
