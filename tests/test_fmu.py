"""The FMUs: build and validation, bundled-code isolation, equivalence with the in-process
simulator, two other masters (fmpy's SSP runner and ecos) and robustness of the slaves.

The FMUs are built once per session into a temporary folder. pythonfmu 0.7.0 runs them inside
this interpreter; ``conftest.py`` leaves pytest with ``os._exit`` to dodge its exit crash.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from conftest import needs_system_package

import build_fmu
import pus6
from pus6.fmi import FMU_FILES, CoSimulationError, FmuInstance, cosimulate
from pus6.scenario import load_scenario

REPO = Path(__file__).resolve().parent.parent
HOME = [0.0, 0.42, 0.0, 0.0, 0.0, 0.0]


@pytest.fixture(scope="session")
def fmu_dir(python_fmu_dir) -> Path:
    """The FMUs and the SSP of the current sources (tests/conftest.py)."""
    return python_fmu_dir


def _plant(fmu_dir: Path, name: str = "plant", **parameters) -> FmuInstance:
    unit = FmuInstance(fmu_dir / FMU_FILES["plant"], name)
    unit.set_parameters(parameters)
    return unit


def _vector(unit: FmuInstance, name: str) -> np.ndarray:
    return np.array(unit.slave.getReal([unit.variables[f"{name}[{i}]"].valueReference for i in range(1, 7)]))


def _set_vector(unit: FmuInstance, name: str, values) -> None:
    unit.slave.setReal([unit.variables[f"{name}[{i}]"].valueReference for i in range(1, 7)], list(values))


# ---------------------------------------------------------------------------- build
def test_every_fmu_validates_with_units_and_initial_unknowns(fmu_dir):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    for name in FMU_FILES.values():
        path = fmu_dir / name
        assert validate_fmu(str(path)) == [], name
        md = read_model_description(str(path))
        outputs = [v for v in md.modelVariables if v.causality == "output"]
        assert len(md.initialUnknowns) == len(outputs) > 0
        assert float(md.defaultExperiment.stepSize) == pytest.approx(1e-3)
    md = read_model_description(str(fmu_dir / FMU_FILES["plant"]))
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["tau[1]"] == "N" and units["d[6]"] == "m" and units["link_length"] == "m"


def test_fmu_bundles_and_uses_its_own_pus6(fmu_dir):
    """The host imported its own pus6; the FMU must run the versioned copy it carries."""
    import zipfile

    tag = build_fmu.source_tag()
    names = zipfile.ZipFile(fmu_dir / FMU_FILES["plant"]).namelist()
    assert f"resources/pus6_{tag}/model/mechanism.py" in names
    unit = _plant(fmu_dir)
    try:
        unit.initialise()
        bundled = sys.modules[f"pus6_{tag}"]
        assert Path(bundled.__file__).resolve() != Path(pus6.__file__).resolve()
        assert bundled.Mechanism is not pus6.Mechanism
    finally:
        unit.close()


def test_fmus_from_different_sources_stay_separate_in_one_process(fmu_dir, tmp_path):
    """Build FMUs from a copy of the sources with another gravity; both run side by side."""
    other = tmp_path / "other"
    for folder in ("pus6", "fmu_src"):
        shutil.copytree(REPO / folder, other / folder, ignore=shutil.ignore_patterns("__pycache__"))
    parameters = other / "pus6" / "model" / "parameters.py"
    parameters.write_text(parameters.read_text().replace("STANDARD_GRAVITY = 9.80665", "STANDARD_GRAVITY = 4.0"))
    (plant_other,) = build_fmu.build(tmp_path / "out", ["plant"], validate=False, root=other)
    ours, theirs = _plant(fmu_dir, "ours"), FmuInstance(plant_other, "theirs")
    try:
        for unit in (ours, theirs):
            unit.initialise()
            unit.step(0.0, 0.01)  # free fall with tau = 0 for 10 ms
        drop = {name: HOME[1] - _vector(unit, "x")[1] for name, unit in (("ours", ours), ("theirs", theirs))}
        assert drop["ours"] == pytest.approx(0.5 * 9.80665 * 0.01**2, rel=1e-6)
        assert drop["theirs"] == pytest.approx(0.5 * 4.0 * 0.01**2, rel=1e-6)
    finally:
        ours.close()
        theirs.close()


def test_without_a_writable_cache_folder_the_fmus_cache_in_the_temporary_folder(fmu_dir, tmp_path):
    """Where the cache folder cannot be made (``PUS6_FMU_CACHE`` under a file here; a read-only
    home on a cluster), the FMU's pus6 copy goes to the temporary folder, so that it outlives
    the FMU's unzip folder: FMUs loaded one after the other in one process all run. (Numba
    off: the kernels would compile in the fresh cache.)"""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    program = (
        "import sys\n"
        "from pus6.fmi import cosimulate\n"
        "from pus6.scenario import load_scenario\n"
        "scenario = load_scenario('paper-case1').with_overrides(duration=0.003)\n"
        "print([cosimulate(scenario, fmu_dir=sys.argv[1]).time.size for _ in range(2)])\n"
    )
    completed = subprocess.run(
        [sys.executable, "-c", program, str(fmu_dir)], capture_output=True, text=True, timeout=300,
        env={**os.environ, "PUS6_FMU_CACHE": str(blocker / "cache"), "NUMBA_DISABLE_JIT": "1",
             "TMPDIR": str(tmp_path)},
    )
    assert completed.returncode == 0, completed.stderr[-3000:]
    assert completed.stdout.strip() == "[4, 4]"
    tag = build_fmu.source_tag()
    assert (tmp_path / "pus6-fmu-cache" / f"pus6_{tag}" / f"pus6_{tag}" / "scenario" / "builtin" / "paper-case1.toml").is_file()


# ---------------------------------------------------------------------------- equivalence
@pytest.mark.parametrize("case", ["paper-case1", "paper-case2"])
def test_cosimulation_equals_in_process_sampled_simulation(fmu_dir, case):
    scenario = load_scenario(case)
    duration = 2.0 if case == "paper-case1" else 6.5  # case 2 covers both disturbance steps
    fmu = cosimulate(scenario, duration=duration, fmu_dir=fmu_dir)
    ref = scenario.run(duration=duration)
    assert fmu.stable and ref.stable
    np.testing.assert_array_equal(fmu.time, ref.time)
    for name in ("x", "x_dot", "d", "tau", "dq_hat", "dq", "s", "x_d", "wrench"):
        scale = np.abs(ref.signals[name]).max()
        error = np.abs(fmu.signals[name] - ref.signals[name]).max()
        assert error <= 1e-9 * scale, (name, error, scale)


def test_a_run_after_a_run_gives_identical_results(fmu_dir):
    scenario = load_scenario("paper-case1")
    first = cosimulate(scenario, duration=0.3, fmu_dir=fmu_dir)
    second = cosimulate(scenario, duration=0.3, fmu_dir=fmu_dir)
    for name in first.signals:
        np.testing.assert_array_equal(first.signals[name], second.signals[name])


# ---------------------------------------------------------------------------- other masters
def _jacobi_reference(fmu_dir, duration):
    return cosimulate(load_scenario("paper-case1"), duration=duration, fmu_dir=fmu_dir, coupling="jacobi")


def test_fmpy_ssp_runner_matches_our_jacobi_master(fmu_dir):
    """fmpy's simulate_ssp is a Jacobi master: every FMU steps, then the connections are copied.
    Its rows hold the outputs after each step, one step later than ours."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    values = [(f"{role}.{name}", value) for role, table in build_fmu.SSP_PARAMETERS.items() for name, value in
              table.items()]
    parameters = [Parameter(name=n, type="Integer" if isinstance(v, int) else "Real", value=str(v)) for n, v in values]
    result = simulate_ssp(str(fmu_dir / "pus6_loop.ssp"), stop_time=0.5, step_size=1e-3,
                          parameter_set=ParameterSet(name="p", parameters=parameters))
    x_ssp = np.column_stack([result[f"plant.x[{i}]"] for i in range(1, 7)])
    ours = _jacobi_reference(fmu_dir, 0.5)
    n = len(x_ssp) - 1
    # Tolerance: fmpy accumulates time as t += h; the tiny time offsets grow to ~1e-9 m here.
    np.testing.assert_allclose(x_ssp[:n], ours.x[1 : n + 1], rtol=0, atol=1e-7)
    assert np.abs(x_ssp[:n] - ours.x[1 : n + 1]).max() < 1e-3 * np.abs(ours.x[:, 4]).max()


ECOS_SCRIPT = """
import json, os, sys
from ecospy import EcosSimulation
sim = EcosSimulation(ssp_path=sys.argv[1], step_size=1e-3)
sim.init(parameter_set=sys.argv[2])
rows = []
for _ in range(int(sys.argv[3])):
    sim.step()
    rows.append([sim.get_real(f"plant::x[{i}]") for i in range(1, 7)])
sim.terminate()
sim.free()
print(json.dumps(rows))
sys.stdout.flush()
os._exit(0)  # pythonfmu's exit crash, see conftest.py
"""


@needs_system_package("libtbb12")
@pytest.mark.parametrize("kind", ["python", "native"])
def test_ecos_runs_the_ssp_and_matches_our_jacobi_master(kind, request):
    """ecos (C++ engine, fixed-step Jacobi) in a child process: it segfaults, rather than
    reporting, when an FMU fails to load, and that must not take the test session down. The
    same SSP with either kind of FMU."""
    pytest.importorskip("ecospy", reason="ecospy is installed by the test extra")
    folder = request.getfixturevalue("fmu_dir" if kind == "python" else "native_fmu_dir")
    steps = 300
    completed = subprocess.run(
        [sys.executable, "-c", ECOS_SCRIPT, str(folder / "pus6_loop.ssp"), build_fmu.SSP_PARAMETER_SET, str(steps)],
        capture_output=True, text=True, timeout=300,
    )
    assert completed.returncode == 0, completed.stderr[-2000:]
    rows = np.array(json.loads(completed.stdout.strip().splitlines()[-1]))
    ours = _jacobi_reference(folder, 0.3)
    np.testing.assert_allclose(rows[:-1], ours.x[1:steps], rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------- robustness
def test_nan_input_is_refused_with_a_message_and_the_instance_survives(fmu_dir):
    unit = _plant(fmu_dir)
    try:
        unit.initialise()
        _set_vector(unit, "tau", [math.nan, 0, 0, 0, 0, 0])
        with pytest.raises(CoSimulationError, match=r"tau\[1\] is nan"):
            unit.step(0.0, 1e-3)
        _set_vector(unit, "tau", np.zeros(6))
        unit.step(0.0, 1e-3)  # a good step still works
        assert _vector(unit, "x")[1] < HOME[1]
    finally:
        unit.close()


def test_absurd_steps_are_refused_at_once_and_the_instance_survives(fmu_dir):
    """1e15 s took ~1e18 RK4 steps (the host hung) and 1e20 s the same: now refused before integrating."""
    unit = _plant(fmu_dir)
    try:
        unit.initialise()
        for step in (1e15, 1e20):
            with pytest.raises(CoSimulationError, match=r"RK4 steps of at most 0.001 s; at most 1000000 are allowed"):
                unit.step(0.0, step)
        unit.step(0.0, 1e-3)  # a good step still works
        assert _vector(unit, "x")[1] < HOME[1]
    finally:
        unit.close()


@pytest.mark.parametrize(
    ("parameters", "message"),
    [
        ({"platform_mass": -1.0}, "platform_mass"),
        ({"x0[1]": 0.5}, "unreachable"),
        ({"x0[5]": math.pi / 2}, "singular"),
        ({"euler_rates": 7}, "euler_rates"),
    ],
)
def test_bad_parameters_fail_initialisation_with_a_clear_message(fmu_dir, parameters, message):
    unit = _plant(fmu_dir, **parameters)
    try:
        with pytest.raises(CoSimulationError, match=message):
            unit.initialise()
    finally:
        unit.close()


def test_leaving_the_workspace_is_an_fmi_error_not_a_crash(fmu_dir):
    unit = _plant(fmu_dir)
    try:
        unit.initialise()
        _set_vector(unit, "tau", [4000.0, -4000.0, 4000.0, -4000.0, 4000.0, -4000.0])
        with pytest.raises(CoSimulationError, match="unreachable|singular"):
            for k in range(2000):
                unit.step(k * 1e-3, 1e-3)
    finally:
        unit.close()


def test_reset_after_an_error_gives_a_working_instance(fmu_dir):
    unit = _plant(fmu_dir, platform_mass=-1.0)
    try:
        with pytest.raises(CoSimulationError):
            unit.initialise()
        unit.slave.reset()
        unit.initialise()
        unit.step(0.0, 1e-3)
        assert np.isfinite(_vector(unit, "x")).all()
    finally:
        unit.close()


def test_two_instances_in_one_process_stay_independent(fmu_dir):
    light, heavy = _plant(fmu_dir, "light"), _plant(fmu_dir, "heavy", payload_mass=10.0)
    try:
        for unit in (light, heavy):
            unit.initialise()
        hold = pus6.Mechanism.paper().inverse_dynamics(HOME, np.zeros(6), np.zeros(6))
        for unit in (light, heavy):
            _set_vector(unit, "tau", hold)
        for k in range(20):  # interleaved steps
            light.step(k * 1e-3, 1e-3)
            heavy.step(k * 1e-3, 1e-3)
        np.testing.assert_allclose(_vector(light, "x"), HOME, atol=1e-12)  # held in equilibrium
        assert _vector(heavy, "x")[1] < HOME[1] - 1e-4  # the payload pulls it down
    finally:
        light.close()
        heavy.close()


def test_plant_outputs_agree_with_the_library(fmu_dir):
    """Slider positions and rates, the condition number and dq computed when read."""
    unit = _plant(fmu_dir, **{"x_dot0[5]": 0.15, "x_dot0[2]": 0.05, "eps_M": 0.05})
    try:
        unit.initialise()
        _set_vector(unit, "tau", np.full(6, 12.0))
        _set_vector(unit, "wrench", [1.0, 2.0, 3.0, 0.1, 0.0, -0.1])
        unit.step(0.0, 0.01)
        x, x_dot = _vector(unit, "x"), _vector(unit, "x_dot")
        mech = pus6.Mechanism.paper()
        plant = mech.with_model_error(eps_M=0.05)
        np.testing.assert_allclose(_vector(unit, "d"), mech.inverse_kinematics(x), rtol=0, atol=1e-15)
        np.testing.assert_allclose(_vector(unit, "d_dot"), mech.slider_velocities(x, x_dot), rtol=1e-14, atol=1e-16)
        condition = unit.slave.getReal([unit.variables["jacobian_condition"].valueReference])[0]
        assert condition == pytest.approx(mech.condition_number(x), rel=1e-12)
        x_ddot = plant.forward_dynamics(x, x_dot, np.full(6, 12.0), [1.0, 2.0, 3.0, 0.1, 0.0, -0.1])
        dq = plant.lumped_uncertainty(mech, x, x_dot, x_ddot, [1.0, 2.0, 3.0, 0.1, 0.0, -0.1])
        np.testing.assert_allclose(_vector(unit, "dq"), dq, rtol=1e-12, atol=1e-14)
    finally:
        unit.close()


def test_pus6_run_fmu_writes_results(fmu_dir, tmp_path):
    out = tmp_path / "run"
    completed = subprocess.run(
        [sys.executable, "-m", "pus6", "run", "paper-case2", "--fmu", "--fmu-dir", str(fmu_dir), "--duration", "0.2",
         "--quiet", "--no-plots", "--out", str(out)],
        capture_output=True, text=True, timeout=300, env={**os.environ},
    )
    assert completed.returncode == 0, completed.stderr
    assert "fmu-gauss-seidel" in completed.stdout
    assert (out / "timeseries.csv").is_file() and (out / "metrics.json").is_file()


def test_python_plant_stops_beyond_the_conditioning_limit(fmu_dir):
    """A step that starts at a pose beyond pus6.model.conditioning's limit fails with the reason."""
    plant = FmuInstance(fmu_dir / FMU_FILES["plant"], "plant")
    try:
        plant.set_parameters({"x0[1]": 0.18208385612227534})  # kappa = 1500 > 1000, still reachable
        plant.initialise(0.0)
        with pytest.raises(CoSimulationError, match="SingularConfigurationError"):
            plant.step(0.0, 1e-3)
    finally:
        plant.close()
