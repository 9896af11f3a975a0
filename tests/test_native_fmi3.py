"""FMI 3.0 builds of the native FMUs (``build_fmu.py --kind native --fmi 3``): the same model files and
generated C as the FMI 2.0 ones behind ``fmu_src/native/fmi3_layer.c``.

The default run builds only the scenario FMU (3 s) and checks it in fmpy and fmusim; the plant and
controller take a minute of C compiling, so the tests that need all three (fmusim co-simulation on
each, Model Exchange of the plant under CVODE, fmpy's co-simulation and Model Exchange, and the FMI 3.0
closed loop against the FMI 2.0 one) are marked slow and build them once per version of the sources.
"""

from __future__ import annotations

import csv
import hashlib
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path
from xml.etree.ElementTree import fromstring

import numpy as np
import pytest
from native_tools import foreign_host, holding_forces

from fmu_src.native.build import NativeBuildError, build_native_all

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is needed to build the native FMUs")

ROOT = Path(__file__).resolve().parent.parent
HOME = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])
#: Paper case 1 at the 1-ms step (build_fmu.SSP_PARAMETERS), as FMI 3.0 values: whole arrays.
CASE1 = {"plant": {"eps_M": 0.05, "eps_C": 0.05, "eps_G": 0.05, "x_dot0": [0.0, 0.05, 0.0, 0.0, 0.15, 0.0]},
         "controller": {"controller_kind": 0, "period": 1e-3}, "scenario": {"case": 1}}


def _build(folder: Path, names: list[str]) -> list[Path]:
    try:
        return build_native_all(folder, names, fmi=3)
    except NativeBuildError as exc:
        pytest.fail(f"native FMI 3.0 build failed: {exc}")


@pytest.fixture(scope="module")
def scenario_fmu(tmp_path_factory) -> Path:
    """The FMI 3.0 scenario FMU of the current sources (3 s to build)."""
    return _build(tmp_path_factory.mktemp("fmi3"), ["scenario"])[0]


@pytest.fixture(scope="session")
def fmi3_dir() -> Path:
    """The three FMI 3.0 FMUs, built once per version of the sources into the temporary folder."""
    digest = hashlib.sha256()
    for path in sorted([*(ROOT / "fmu_src").rglob("*.[ch]"), *(ROOT / "fmu_src").rglob("*.py"),
                        *(ROOT / "pus6").rglob("*.py")]):
        digest.update(path.name.encode() + path.read_bytes())
    out = Path(tempfile.gettempdir()) / f"pus6-test-fmu-native-fmi3-{digest.hexdigest()[:10]}"
    if not (out / "Pus6Scenario.fmu").is_file():
        staging = Path(tempfile.mkdtemp(prefix=out.name + "-", dir=out.parent))
        _build(staging, ["plant", "controller", "scenario"])
        try:
            staging.rename(out)
        except OSError:  # built concurrently by another process
            shutil.rmtree(staging, ignore_errors=True)
    return out


def _description(fmu: Path):
    with zipfile.ZipFile(fmu) as archive:
        return fromstring(archive.read("modelDescription.xml")), set(archive.namelist())


def _fmusim(fmu: Path, out: Path, *args: str) -> list[dict[str, str]]:
    done = subprocess.run([str(foreign_host("fmusim")), *args, "--output-file", str(out), str(fmu)],
                          check=False, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    with out.open() as f:
        return list(csv.DictReader(f))


def _vector(cell: str) -> np.ndarray:
    """An array from fmusim's CSV: its elements separated by spaces."""
    return np.array([float(v) for v in cell.split()])


# ------------------------------------------------------------------------------ default run
def test_fmi3_scenario_is_an_fmi_3_fmu_with_arrays_that_fmpy_and_fmusim_run(scenario_fmu, tmp_path):
    """The FMI 3.0 scenario: arrays with dimensions, the build description, the FMI 3.0 platform folders,
    fmpy finds no problem, and fmpy's and fmusim's co-simulation give the same trajectory, the reference
    result it carries (pus6 in-process) to round-off."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    root, names = _description(scenario_fmu)
    assert root.get("fmiVersion") == "3.0" and root.get("instantiationToken", "").startswith("{")
    x_d = root.find("ModelVariables/Float64[@name='x_d']")
    assert x_d is not None and [d.get("start") for d in x_d.findall("Dimension")] == ["6"]
    assert x_d.get("unit") is None and "m, m, m, rad, rad, rad" in x_d.get("description")
    assert root.find("ModelVariables/Int32[@name='case']") is not None
    assert root.find("ModelVariables/Float64[@causality='independent']").get("name") == "time"
    assert {"sources/buildDescription.xml", "sources/fmi3_layer.c", "sources/layer_common.h",
            "binaries/x86_64-linux/Pus6Scenario.so"} <= names
    assert not any(n.startswith("binaries/linux64/") for n in names)
    with zipfile.ZipFile(scenario_fmu) as archive:
        build = fromstring(archive.read("sources/buildDescription.xml"))
    assert build.get("fmiVersion") == "3.0"
    assert {f.get("name") for f in build.iter("SourceFile")} >= {"fmi3_layer.c", "model_scenario.c"}
    assert validate_fmu(str(scenario_fmu)) == []
    result = simulate_fmu(str(scenario_fmu), stop_time=0.01, output_interval=0.001, start_values={"case": 1})
    with zipfile.ZipFile(scenario_fmu) as archive:
        reference = list(csv.DictReader(archive.read("documentation/Pus6Scenario_ref.csv").decode().splitlines()))
    expected = np.array([[float(reference[k][f"x_d[{i}]"]) for i in range(1, 7)] for k in range(11)])
    fmpy_x_d = np.vstack(result["x_d"])
    assert np.abs(fmpy_x_d - expected).max() <= 1e-12 and np.ptp(expected[:, 4]) > 1e-3
    rows = _fmusim(scenario_fmu, tmp_path / "out.csv", "--interface-type", "cs", "--stop-time", "0.01",
                   "--output-interval", "0.001", "--start-value", "case", "1")
    assert np.abs(np.vstack([_vector(r["x_d"]) for r in rows]) - fmpy_x_d).max() <= 1e-15  # fmusim: 16 digits


# ----------------------------------------------------------------------------------- slow
@pytest.mark.slow
def test_fmi3_descriptions_declare_arrays_units_fixed_step_and_model_exchange(fmi3_dir):
    """Every FMU validates; the plant has ``x`` as a Float64 of 6 and both interfaces, Model Exchange with 12
    states (two ContinuousStateDerivatives of 6) and the event indicators; the controller steps at its fixed
    period; the units of the FMI 2.0 build are declared."""
    from fmpy.validation import validate_fmu

    for name in ("Pus6Plant", "Pus6Controller", "Pus6Scenario"):
        assert validate_fmu(str(fmi3_dir / f"{name}.fmu")) == [], name
    plant, _ = _description(fmi3_dir / "Pus6Plant.fmu")
    x = plant.find("ModelVariables/Float64[@name='x']")
    assert [d.get("start") for d in x.findall("Dimension")] == ["6"] and x.get("causality") == "output"
    tau = plant.find("ModelVariables/Float64[@name='tau']")
    assert tau.get("unit") == "N" and tau.get("causality") == "input"
    assert plant.find("ModelExchange").get("providesDirectionalDerivatives") == "true"
    assert plant.find("ModelExchange").get("needsCompletedIntegratorStep") == "true"
    derivatives = [e.get("valueReference") for e in plant.findall("ModelStructure/ContinuousStateDerivative")]
    by_vr = {v.get("valueReference"): v for v in plant.find("ModelVariables")}
    assert [by_vr[vr].get("name") for vr in derivatives] == ["x_dot", "x_ddot"]
    assert by_vr[by_vr[derivatives[1]].get("derivative")].get("name") == "x_dot"
    indicators = plant.findall("ModelStructure/EventIndicator")
    assert len(indicators) == 1 and by_vr[indicators[0].get("valueReference")].find("Dimension").get("start") == "26"
    assert {u.get("name") for u in plant.iter("Unit")} >= {"m", "rad", "N", "N.m", "m/s", "rad/s"}
    controller, _ = _description(fmi3_dir / "Pus6Controller.fmu")
    cosim = controller.find("CoSimulation")
    assert cosim.get("canHandleVariableCommunicationStepSize") == "false"
    assert float(cosim.get("fixedInternalStepSize")) == 1e-3
    assert controller.find("ModelExchange") is None


@pytest.mark.slow
def test_fmusim_runs_every_fmi3_fmu_in_co_simulation_and_the_plant_in_model_exchange(fmi3_dir, tmp_path):
    """fmusim (Reference-FMUs): co-simulation of the three, and the plant in Model Exchange under CVODE and
    in co-simulation, held at home by the holding forces (``plant-holding-forces.csv`` in FMI 3.0's
    array columns): it stays there (round-off of the unstable open-loop equilibrium: below 1e-6)."""
    import build_fmu

    inputs = build_fmu.write_plant_inputs(tmp_path, fmi3_dir / "Pus6Plant.fmu", stop=2.0)
    header = inputs.read_text().splitlines()[0].split(",")
    assert header == ["time", "tau", "wrench"]
    assert np.array_equal(_vector(inputs.read_text().splitlines()[1].split(",")[1]), holding_forces())
    for interface in ("cs", "me"):
        rows = _fmusim(fmi3_dir / "Pus6Plant.fmu", tmp_path / f"plant_{interface}.csv", "--interface-type",
                       interface, "--solver", "cvode", "--stop-time", "1", "--output-interval", "0.01",
                       "--input-file", str(inputs))
        assert float(rows[-1]["time"]) == pytest.approx(1.0)
        assert np.abs(_vector(rows[-1]["x"]) - HOME).max() < 1e-6, interface
    for name in ("Pus6Controller", "Pus6Scenario"):
        rows = _fmusim(fmi3_dir / f"{name}.fmu", tmp_path / f"{name}.csv", "--interface-type", "cs",
                       "--stop-time", "0.1", "--output-interval", "0.001")
        assert float(rows[-1]["time"]) == pytest.approx(0.1) and len(rows) == 101, name


@pytest.mark.slow
def test_fmpy_simulates_the_fmi3_plant_in_co_simulation_and_model_exchange(fmi3_dir):
    """fmpy's ``simulate_fmu`` with the holding forces: co-simulation and Model Exchange (CVode) keep the
    platform at home to 1e-6."""
    from fmpy import simulate_fmu

    forces = np.zeros(2, dtype=[("time", float), ("tau", float, (6,)), ("wrench", float, (6,))])
    forces["time"] = (0.0, 1.0)
    forces["tau"] = holding_forces()
    for interface in ("CoSimulation", "ModelExchange"):
        result = simulate_fmu(str(fmi3_dir / "Pus6Plant.fmu"), fmi_type=interface, stop_time=1.0,
                              output_interval=0.01, input=forces, output=["x"])
        assert result["time"][-1] == pytest.approx(1.0)
        assert np.abs(np.vstack(result["x"])[-1] - HOME).max() < 1e-6, interface


class _Unit:
    """One initialised fmpy instance of a native FMU (FMI 2.0 or 3.0) with paper case 1's parameters, read and
    written by variable name (six values)."""

    def __init__(self, fmu: Path, fmi: int, role: str) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        md = read_model_description(str(fmu))
        self.fmi, self.refs = fmi, {v.name: v.valueReference for v in md.modelVariables}
        cls = FMU3Slave if fmi == 3 else FMU2Slave
        self.unit = cls(guid=md.guid, unzipDirectory=extract(str(fmu)),
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=role)
        self.unit.instantiate()
        if fmi == 2:
            self.unit.setupExperiment(startTime=0.0)
            self.unit.enterInitializationMode()
        else:
            self.unit.enterInitializationMode(startTime=0.0)
        for name, value in CASE1[role].items():
            values = value if isinstance(value, list) else [value]
            if isinstance(value, int):
                (self.unit.setInt32 if fmi == 3 else self.unit.setInteger)([self.refs[name]], values)
            else:
                self.write(name, values) if len(values) == 6 else self._set_real([self.refs[name]], values)
        self.unit.exitInitializationMode()

    def _set_real(self, refs: list[int], values: list[float]) -> None:
        (self.unit.setFloat64 if self.fmi == 3 else self.unit.setReal)(refs, values)

    def _array(self, name: str) -> list[int]:
        return [self.refs[name]] if self.fmi == 3 else [self.refs[f"{name}[{i}]"] for i in range(1, 7)]

    def read(self, name: str) -> list[float]:
        if self.fmi == 3:
            return self.unit.getFloat64(self._array(name), nValues=6)
        return self.unit.getReal(self._array(name))

    def write(self, name: str, values) -> None:
        self._set_real(self._array(name), list(values))

    def step(self, t: float, h: float) -> None:
        self.unit.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def close(self) -> None:
        self.unit.terminate()
        self.unit.freeInstance()


def _loop(plant: _Unit, controller: _Unit, scenario: _Unit, h: float = 1e-3, steps: int = 1000) -> np.ndarray:
    """The closed loop of pus6's master (scenario -> controller -> plant, each stepped from t by h): the
    plant's pose after each step."""
    poses = np.empty((steps, 6))
    for k in range(steps):
        for name in ("x", "x_dot"):
            controller.write(name, plant.read(name))
        for name in ("x_d", "x_d_dot", "x_d_ddot"):
            controller.write(name, scenario.read(name))
        plant.write("wrench", scenario.read("wrench"))
        controller.step(k * h, h)
        plant.write("tau", controller.read("tau"))
        plant.step(k * h, h)
        scenario.step(k * h, h)
        poses[k] = plant.read("x")
    return poses


@pytest.mark.slow
def test_fmi3_closed_loop_equals_the_fmi2_one_bit_for_bit(fmi3_dir, native_fmu_dir):
    """1 s of paper case 1 through the three FMI 3.0 FMUs and through the three FMI 2.0 ones, in the same
    loop: the plant's pose is bit for bit the same at every step (the same generated C and model code,
    compiled with the same flags; the layers only move the values)."""
    results = {}
    for fmi, folder in ((3, fmi3_dir), (2, native_fmu_dir)):
        units = [_Unit(folder / f"Pus6{role.title()}.fmu", fmi, role) for role in ("plant", "controller", "scenario")]
        results[fmi] = _loop(*units)
        for unit in units:
            unit.close()
    assert np.abs(results[2][-1] - results[2][0]).max() > 1e-3  # the platform moved
    assert np.array_equal(results[3], results[2])
