"""FMI 3.0 builds of the native FMUs (``build_fmu.py --kind native --fmi 3``): the same model files and
generated C as the FMI 2.0 ones behind ``fmu_src/native/fmi3_layer.c``.

Every test uses the three FMI 3.0 FMUs of one session-scoped build (:func:`fmi3_dir`), made once per
version of the sources into the temporary folder (a minute of C compiling) and shared with later
sessions, as ``native_fmu_dir`` is for the FMI 2.0 builds: the descriptions, fmusim and fmpy in both
interfaces, pus6's master, the units of the arrays, valgrind and the win64 DLLs under wine.
"""

from __future__ import annotations

import copy
import csv
import ctypes
import functools
import hashlib
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree.ElementTree import fromstring

import numpy as np
import pytest
import tomli_w
from native_tools import build_native_host, foreign_host, holding_forces, run_linux_and_win64, unpack

from fmu_src.native.build import NativeBuildError, build_native_all

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from c_loop_master import build_c_loop_master, run_c_loop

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


def test_fmi3_scenario_is_an_fmi_3_fmu_with_arrays_that_fmpy_and_fmusim_run(fmi3_dir, tmp_path):
    """The FMI 3.0 scenario: arrays with dimensions, the build description, the FMI 3.0 platform folders,
    fmpy finds no problem, and fmpy's and fmusim's co-simulation give the same trajectory, the reference
    result it carries (pus6 in-process) to round-off."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    scenario_fmu = fmi3_dir / "Pus6Scenario.fmu"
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
    expected = np.array([_vector(reference[k]["x_d"]) for k in range(11)])  # FMI 3.0's array column
    fmpy_x_d = np.vstack(result["x_d"])
    assert np.abs(fmpy_x_d - expected).max() <= 1e-12 and np.ptp(expected[:, 4]) > 1e-3
    rows = _fmusim(scenario_fmu, tmp_path / "out.csv", "--interface-type", "cs", "--stop-time", "0.01",
                   "--output-interval", "0.001", "--start-value", "case", "1")
    assert np.abs(np.vstack([_vector(r["x_d"]) for r in rows]) - fmpy_x_d).max() <= 1e-15  # fmusim: 16 digits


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


def test_pus6_master_runs_the_fmi3_fmus_bit_for_bit_as_the_fmi2_ones(fmi3_dir, native_fmu_dir):
    """``pus6.fmi.cosimulate`` on a folder of FMI 3.0 builds (fmpy's FMU3Slave, whole arrays per get and set):
    1 s of paper case 1 records every signal bit for bit as through the FMI 2.0 builds, the scenario FMU
    included; encoder feedback and the supervisor (the master's HardwareIO, scalar and array variables)
    too."""
    from pus6.fmi import cosimulate
    from pus6.scenario import Scenario, load_scenario

    case1 = load_scenario("paper-case1")
    runs = {fmi: cosimulate(case1, duration=1.0, fmu_dir=folder) for fmi, folder in ((3, fmi3_dir), (2, native_fmu_dir))}
    assert runs[3].stable and runs[3].x.shape == (1001, 6) and np.ptp(runs[3].x[:, 1]) > 1e-3
    assert set(runs[3].signals) == set(runs[2].signals)
    for name, signal in runs[2].signals.items():
        assert np.array_equal(runs[3].signals[name], signal), name
    data = {**copy.deepcopy(case1.data), "sensing": {"ideal": False, "resolution": 1e-6, "delay_samples": 2},
            "supervisor": {"estop_time": 0.2}}
    hardware = Scenario.from_text(tomli_w.dumps(data), source="paper-case1 with encoders and an e-stop")
    both = [cosimulate(hardware, duration=0.4, fmu_dir=folder) for folder in (fmi3_dir, native_fmu_dir)]
    assert both[0].supervised and both[0].supervisor_event is not None and "x_meas" in both[0].signals
    assert repr(both[0].supervisor_event) == repr(both[1].supervisor_event)  # the same trip (its limit is NaN)
    for name, signal in both[1].signals.items():
        assert np.array_equal(both[0].signals[name], signal), name


def test_pus6_master_calls_the_fmi3_functions_without_python_in_between(fmi3_dir, native_fmu_dir):
    """The per-step calls of pus6's master are the FMUs' C functions themselves on FMI 3.0 as on FMI 2.0, no
    Python function in between (a Python frame per call made the FMI 3.0 loop 15-25 % slower in CPU time,
    benchmarks/bench_fmi3.py): ``fmi3DoStep`` declared once with its outputs defaulting to fixed buffers, each
    get and set bound to its arguments; one step from home under no forces reads the same bits in both."""
    from pus6.fmi.fmi3 import open_fmu
    from pus6.tables import indexed_names

    names = indexed_names("x") + indexed_names("x_dot") + indexed_names("d")
    read = {}
    for fmi, folder in ((3, fmi3_dir), (2, native_fmu_dir)):
        plant = open_fmu(folder / "Pus6Plant.fmu", f"plant{fmi}")
        try:
            plant.initialise(0.0)
            raw, out = plant.raw, (ctypes.c_double * 18)()
            get = raw.bound("get", plant.references(names), len(names), out)
            assert isinstance(raw.step, ctypes._CFuncPtr), fmi
            assert isinstance(get, functools.partial) and isinstance(get.func, ctypes._CFuncPtr), fmi
            assert get() == 0 and np.array_equal(out[0:6], HOME), fmi
            assert raw.step(raw.component, 0.0, 1e-3, 1) == 0 and get() == 0, fmi
            read[fmi] = np.array(out)
        finally:
            plant.close()
    assert np.abs(read[3][0:6] - HOME).max() > 0  # it moved
    assert np.array_equal(read[3], read[2])


def test_c_loop_master_records_the_same_bits_on_fmi3_as_on_fmi2(fmi3_dir, native_fmu_dir, tmp_path):
    """benchmarks/c_loop_master.c built for FMI 3.0 (``fmi=3``: whole arrays per get and set, fmi3DoStep)
    over the FMI 3.0 FMUs records 1 s of paper case 1 bit for bit as its FMI 2.0 build over the FMI 2.0
    FMUs, and as pus6's fmpy master over the FMI 3.0 FMUs: benchmarks/bench_fmi3.py compares the speed of
    the same loop."""
    from pus6.fmi import cosimulate
    from pus6.scenario import load_scenario

    case1 = load_scenario("paper-case1")
    runs = {fmi: run_c_loop(build_c_loop_master(tmp_path, fmi=fmi), folder, case1, 1.0, 1e-3)
            for fmi, folder in ((3, fmi3_dir), (2, native_fmu_dir))}
    fmpy_run = cosimulate(case1, duration=1.0, fmu_dir=fmi3_dir)
    assert not runs[3].failure and runs[3].signals["x"].shape == (1001, 6) and np.ptp(runs[3].signals["x"][:, 1]) > 1e-3
    np.testing.assert_array_equal(runs[3].time, runs[2].time)
    assert set(runs[3].signals) == set(runs[2].signals) and set(fmpy_run.signals) <= set(runs[3].signals)
    for name, signal in runs[2].signals.items():
        assert np.array_equal(runs[3].signals[name], signal), name
    for name, signal in fmpy_run.signals.items():
        assert np.array_equal(runs[3].signals[name], signal), name


def test_pus6_master_refuses_a_folder_mixing_fmi_versions(fmi3_dir, native_fmu_dir, tmp_path):
    """A folder with the FMI 3.0 plant beside the FMI 2.0 controller and scenario: a CoSimulationError naming
    each file's version, before any FMU is loaded."""
    from pus6.fmi import CoSimulationError, cosimulate
    from pus6.scenario import load_scenario

    shutil.copy2(fmi3_dir / "Pus6Plant.fmu", tmp_path)
    for name in ("Pus6Controller", "Pus6Scenario"):
        shutil.copy2(native_fmu_dir / f"{name}.fmu", tmp_path)
    with pytest.raises(CoSimulationError, match=r"mix FMI versions \(Pus6Plant.fmu 3.0, Pus6Controller.fmu 2.0"):
        cosimulate(load_scenario("paper-case1"), duration=0.01, fmu_dir=tmp_path)


def _needs(program: str) -> str:
    path = shutil.which(program)
    if path is None:
        pytest.skip(f"{program} is not installed (./run setup installs it as root: apt-get install {program})")
    return path


def _leaks_not_of(program: Path, report: str) -> list[str]:
    """The records of valgrind's ``report`` of definitely lost blocks with a frame outside ``program`` and
    valgrind's own allocator (an unloaded library's frames keep its name with ``--keep-debuginfo=yes``)."""
    records = [r for r in re.split(r"\n==\d+== \n", report) if "definitely lost" in r]
    frames = r"(?:at|by) 0x[0-9A-F]+: .*"
    return [r for r in records
            if any(f"/{program.name})" not in f and "vgpreload_memcheck" not in f for f in re.findall(frames, r))]


@pytest.mark.parametrize(("identifier", "interface"), [("Pus6Plant", "cs"), ("Pus6Plant", "me"),
                                                       ("Pus6Controller", "cs"), ("Pus6Scenario", "cs")])
def test_fmusim_runs_the_fmi3_fmus_under_valgrind_without_errors_or_definite_leaks(fmi3_dir, identifier, interface,
                                                                                   tmp_path):
    """fmusim (which pus6 did not write) under valgrind's memcheck on each FMI 3.0 FMU, the plant in both
    interfaces (Model Exchange under CVODE) held by its holding forces: 0.1 s at 1 ms, no invalid access,
    no use of uninitialised memory, every row written, and no definitely lost block allocated from the FMU
    (fmusim v0.0.39 loses 13 blocks of its own: its model description reader, input reader and recorder)."""
    import build_fmu

    valgrind, fmusim = _needs("valgrind"), foreign_host("fmusim")
    fmu = fmi3_dir / f"{identifier}.fmu"
    inputs = []
    if identifier == "Pus6Plant":
        inputs = ["--input-file", str(build_fmu.write_plant_inputs(tmp_path, fmu, stop=0.1))]
    out = tmp_path / "out.csv"
    done = subprocess.run([valgrind, "-q", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=none",
                           "--keep-debuginfo=yes", str(fmusim), "--interface-type", interface, "--solver", "cvode",
                           "--stop-time", "0.1", "--output-interval", "0.001", *inputs, "--output-file", str(out),
                           str(fmu)], capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    assert _leaks_not_of(fmusim, done.stderr) == []
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 101 and float(rows[-1]["time"]) == pytest.approx(0.1)
    if identifier == "Pus6Plant":
        assert np.abs(_vector(rows[-1]["x"]) - HOME).max() < 1e-6


def _host_arguments(fmu: Path, tau: np.ndarray | None, names: list[str] | None = None) -> list[str]:
    """tests/native_host.c's arguments for an FMI 3.0 FMU (GUID onwards): 2 instances, 100 steps of 1 ms, ``tau``
    set on the plant (one array), and the outputs ``names`` (default: every output, up to 64 values) read whole."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu))
    by_name = {v.name: v for v in md.modelVariables}
    reads, count = [], 0
    for name in names or [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Float64"]:
        size = int(np.prod([int(d.start) for d in by_name[name].dimensions]))
        if count + size > 64:
            break
        reads.append(f"{by_name[name].valueReference}:{size}")
        count += size
    sets = [] if tau is None else [f"{by_name['tau'].valueReference}=" + ",".join(repr(float(v)) for v in tau)]
    return [md.guid, "2", "100", "0.001", *sets, *reads]


@pytest.mark.parametrize("identifier", ["Pus6Plant", "Pus6Controller", "Pus6Scenario"])
def test_c_host_runs_the_fmi3_fmus_under_valgrind(fmi3_dir, identifier, tmp_path):
    """pus6's C host built for FMI 3.0 (tests/native_host.c, -DPUS6_FMI3): two instances side by side, an FMU state
    taken, serialised, deserialised into the other instance and replayed bit for bit, under valgrind: no invalid
    access, no leak."""
    valgrind = _needs("valgrind")
    fmu = fmi3_dir / f"{identifier}.fmu"
    folder = unpack(fmu, tmp_path / "fmu")
    args = _host_arguments(fmu, holding_forces() if identifier == "Pus6Plant" else None)
    done = subprocess.run([valgrind, "-q", "--leak-check=full", "--error-exitcode=1", str(build_native_host(tmp_path, 3)),
                           str(folder / "binaries" / "x86_64-linux" / f"{identifier}.so"), *args],
                          capture_output=True, text=True, timeout=900, check=False)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    values = np.array([float(v) for v in done.stdout.split()])
    assert values.size == sum(int(a.split(":")[1]) for a in args if ":" in a) > 6 and np.isfinite(values).all()


def test_fmi3_plant_win64_dll_under_wine_matches_the_linux_binary(fmi3_dir, tmp_path):
    """The FMI 3.0 plant's DLL (binaries/x86_64-windows) in pus6's C host built for FMI 3.0 and cross-compiled for
    win64, under wine64, against the linux binary in the same host: the same values to 1e-12. (fmusim.exe is not
    among the foreign hosts of ../shared, so pus6's host runs the DLL.)"""
    fmu = fmi3_dir / "Pus6Plant.fmu"
    tau = holding_forces() + np.array([1.0, 0, 0, 0, 0, 0])  # 1 N more on slider 1: the platform moves
    ours, theirs = run_linux_and_win64(fmu, _host_arguments(fmu, tau, ["x", "x_dot"]), tmp_path, fmi=3)
    assert ours.size == 12 and np.abs(ours[:6] - HOME).max() > 1e-6  # the extra force moved it
    np.testing.assert_allclose(theirs, ours, rtol=1e-12, atol=1e-15)


def test_every_fmi3_array_of_one_unit_declares_it_and_a_mixed_one_lists_its_units(fmi3_dir, native_fmu_dir):
    """FMI 3.0 gives an array one unit: every Float64 array whose elements have one unit in the FMI 2.0 build
    (``tau`` N, ``d`` m, ``rail_points`` m, ...) declares it, and every array of mixed units (the pose ``x``: m and rad,
    the wrench: N and N.m) declares none and lists each element's unit in its description, in all three FMUs."""
    from fmpy import read_model_description

    homogeneous = set()
    for name in ("Pus6Plant", "Pus6Controller", "Pus6Scenario"):
        flat: dict[str, list[str | None]] = {}
        for v in read_model_description(str(native_fmu_dir / f"{name}.fmu")).modelVariables:
            if "[" in v.name:
                flat.setdefault(v.name.split("[", 1)[0], []).append(v.unit)
        arrays = [v for v in read_model_description(str(fmi3_dir / f"{name}.fmu")).modelVariables
                  if v.dimensions and v.name != "event_indicators"]  # FMI 3.0's local array (Model Exchange), no unit
        assert {v.name for v in arrays} == set(flat), name
        for variable in arrays:
            units = flat[variable.name]
            if len(set(units)) == 1:
                assert variable.unit == units[0], (name, variable.name)
                homogeneous.add((variable.name, variable.unit))
            else:
                assert variable.unit is None, (name, variable.name)
                assert "unit of each element: " + ", ".join(u or "none" for u in units) in variable.description
    assert {("tau", "N"), ("d", "m"), ("d_dot", "m/s"), ("force_limit", "N"), ("rail_points", "m")} <= homogeneous
    plant = {v.name: v for v in read_model_description(str(fmi3_dir / "Pus6Plant.fmu")).modelVariables}
    assert plant["x"].unit is None and "m, m, m, rad, rad, rad" in plant["x"].description
    assert plant["wrench"].unit is None and "N, N, N, N.m, N.m, N.m" in plant["wrench"].description


def _array_csv(path: Path) -> dict[str, np.ndarray]:
    """An FMI 3.0 CSV of fmusim (arrays as space-separated cells) as arrays by column (rows x elements)."""
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return {name: np.array([_vector(row[name]) for row in rows]) for name in rows[0]}


@pytest.mark.parametrize("identifier", ["Pus6Plant", "Pus6Controller", "Pus6Scenario"])
def test_fmusim_reproduces_the_reference_result_of_each_fmi3_fmu(fmi3_dir, identifier, tmp_path):
    """The FMI 3.0 FMUs carry their documentation/ in FMI 3.0's terms: the command of index.html (an array's start
    value whole, ``x_dot0 '0.0 0.05 ...'``; the inputs as array columns) runs in fmusim and gives ``<id>_ref.csv``,
    2 s of paper case 1 as pus6 records it in-process, to 1e-6 of each signal's range."""
    import html
    import shlex

    fmusim = foreign_host("fmusim")
    fmu = fmi3_dir / f"{identifier}.fmu"
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(tmp_path, [n for n in archive.namelist() if n.startswith("documentation/")])
    page = (tmp_path / "documentation" / "index.html").read_text()
    command = shlex.split(html.unescape(re.search(r"<pre>fmusim (.*?)</pre>", page).group(1)))[:-1]
    done = subprocess.run([str(fmusim), *command, str(fmu)], check=False, capture_output=True, text=True, env={},
                          cwd=tmp_path)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    ref, out = _array_csv(tmp_path / "documentation" / f"{identifier}_ref.csv"), _array_csv(tmp_path / "out.csv")
    assert len(ref["time"]) == len(out["time"]) == 2001 and set(ref) <= set(out)
    for name in ref:
        scale = max(np.abs(ref[name]).max(), 1e-3)
        assert np.abs(out[name] - ref[name]).max() <= 1e-6 * scale, name
    assert max(np.ptp(ref[name]) for name in ref if name != "time") > 1e-3, "the reference moves"
