"""Model Exchange of the native plant FMU (FMI 2.0, section 3): in hosts pus6 did not write (fmusim with
CVODE and Euler, the Compliance Checker), against pus6's in-process integration; its directional
derivatives against central differences of its own derivatives; its event indicators stopping a run at
an end stop of the stroke.

The runs start at home with small rates under the constant forces that hold the platform at rest there
(the library's inverse dynamics): the platform coasts 0.5 s through millimetres and degrees, a trajectory
that the velocity-product terms of the dynamics shape, whose exact value pus6's RK4 at 0.1 ms gives. The
open-loop equilibrium is unstable (deviations grow tenfold every 0.25 s), so a longer open-loop run would
compare the amplified round-off of two integrators rather than the integrators themselves.
"""

from __future__ import annotations

import csv
import ctypes
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model
from native_tools import foreign_host, holding_forces, holding_inputs

from pus6 import Mechanism

HOME = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])
RATES = np.array([0.002, -0.001, 0.0015, 0.01, -0.008, 0.012])  # m/s, rad/s: every coordinate moving
STOP = 0.5  # s


def _start_values(rates: np.ndarray) -> list[str]:
    return [arg for i, v in enumerate(rates, start=1) for arg in ("--start-value", f"x_dot0[{i}]", repr(float(v)))]


def _fmusim(fmu: Path, tmp_path: Path, solver: str, interval: float, extra: list[str] = ()) -> tuple[int, str, list]:
    out = tmp_path / f"{solver}.csv"
    done = subprocess.run(
        [str(foreign_host("fmusim")), "--interface-type", "me", "--solver", solver, "--stop-time", str(STOP),
         "--output-interval", str(interval), "--input-file", str(holding_inputs(tmp_path / "in.csv", STOP)),
         *_start_values(RATES), *extra, "--logging-on", "--log-level", "ok", "--output-file", str(out), str(fmu)],
        capture_output=True, text=True, env={}, cwd=tmp_path, timeout=300,
    )
    rows = list(csv.DictReader(out.open())) if out.is_file() else []
    return done.returncode, done.stdout + done.stderr, rows


def _poses(rows: list) -> tuple[np.ndarray, np.ndarray]:
    time = np.array([float(r["time"]) for r in rows])
    return time, np.array([[float(r[f"x[{i}]"]) for i in range(1, 7)] for r in rows])


def _reference(times: np.ndarray) -> np.ndarray:
    """pus6's RK4 at 0.1 ms under the holding forces from home with RATES, at ``times`` (s, multiples of 1 ms)."""
    plant, tau = Mechanism.paper(), holding_forces()
    samples = np.rint(times / 1e-3).astype(int)
    x, v, poses = HOME.copy(), RATES.copy(), [HOME.copy()]
    for _ in range(samples[-1]):
        x, v = plant.integrate_held(x, v, tau, None, 1e-3, 10)
        poses.append(x)
    return np.array(poses)[samples]


@pytest.fixture(scope="module")
def plant_fmu(native_fmu_dir):
    return native_fmu_dir / "Pus6Plant.fmu"


def test_the_plant_declares_model_exchange_with_its_states_and_derivatives(plant_fmu):
    description = read_model_description(str(plant_fmu))
    assert description.modelExchange is not None and description.coSimulation is not None
    assert description.modelExchange.providesDirectionalDerivative
    assert description.numberOfEventIndicators == 26
    states = [v.name for v in description.modelVariables if any(d.variable is v for d in description.derivatives)]
    derivatives = [d.variable.name for d in description.derivatives]
    assert derivatives == [f"x_dot[{i}]" for i in range(1, 7)] + [f"x_ddot[{i}]" for i in range(1, 7)]
    assert [d.variable.derivative.name for d in description.derivatives] == \
        [f"x[{i}]" for i in range(1, 7)] + [f"x_dot[{i}]" for i in range(1, 7)]
    assert states[:6] == [f"x_dot[{i}]" for i in range(1, 7)]
    units = {d.variable.name: d.variable.unit for d in description.derivatives}
    assert units["x_ddot[1]"] == "m/s2" and units["x_ddot[6]"] == "rad/s2"


def test_fmusim_with_cvode_follows_the_in_process_plant(plant_fmu, tmp_path):
    code, log, rows = _fmusim(plant_fmu, tmp_path, "cvode", 0.01, ["--tolerance", "1e-10"])
    assert code == 0, log[-3000:]
    time, poses = _poses(rows)
    assert time[-1] == pytest.approx(STOP) and len(time) == 51
    expected = _reference(time)
    moved = np.abs(expected[-1] - HOME)
    assert moved[:3].max() > 2e-3 and moved[3:].max() > 1e-2  # a real trajectory: millimetres and degrees
    assert np.abs(poses - expected).max() < 1e-7  # m, rad


def test_fmusim_with_euler_converges_to_the_in_process_plant(plant_fmu, tmp_path):
    """Explicit Euler is first order: its error at the end falls by about 10 when the step does."""
    errors = []
    for interval in (1e-3, 1e-4):
        code, log, rows = _fmusim(plant_fmu, tmp_path, "euler", interval)
        assert code == 0, log[-3000:]
        time, poses = _poses(rows)
        errors.append(np.abs(poses[-1] - _reference(time[-1:])[0]).max())
    assert 5.0 < errors[0] / errors[1] < 20.0, errors


def test_the_compliance_checker_runs_model_exchange_without_a_warning(plant_fmu, tmp_path):
    checker = foreign_host("fmuCheck.linux64")
    inputs = holding_inputs(tmp_path / "in.csv", STOP)
    done = subprocess.run([str(checker), "-k", "me", "-s", str(STOP), "-h", "0.001", "-i", str(inputs), "-o",
                           str(tmp_path / "out.csv"), str(plant_fmu)], capture_output=True, text=True, env={},
                          cwd=tmp_path)
    report = done.stdout + done.stderr
    assert done.returncode == 0 and "Simulation finished successfully" in report, report[-3000:]
    assert re.search(r"FMU reported:\s+0 warning\(s\) and error\(s\)", report), report[-3000:]
    assert re.search(r"\s0 Warning\(s\)\s+0 Error\(s\)", report), report[-3000:]


def _model(fmu: Path, tmp_path: Path) -> tuple[FMU2Model, dict]:
    description = read_model_description(str(fmu))
    model = FMU2Model(guid=description.guid, unzipDirectory=extract(str(fmu), str(tmp_path / "unzipped")),
                      modelIdentifier=description.modelExchange.modelIdentifier, instanceName="me")
    model.instantiate()
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    model.exitInitializationMode()
    model.newDiscreteStates()
    model.enterContinuousTimeMode()
    return model, {v.name: v.valueReference for v in description.modelVariables}


def _derivatives(model: FMU2Model, tau_refs: list, state: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """fmi2GetDerivatives at the continuous ``state`` (x, x_dot) under the forces ``tau`` (N)."""
    model.setReal(tau_refs, list(tau))
    model.setContinuousStates((ctypes.c_double * 12)(*state), 12)
    values = (ctypes.c_double * 12)()
    model.getDerivatives(values, 12)
    return np.array(values)


def test_directional_derivatives_equal_central_differences_of_the_derivatives(plant_fmu, tmp_path):
    """On 1,000 random states and inputs near home, along a random direction of (x, x_dot, tau): the FMU's
    exact (CasADi forward-mode) derivative against a central difference of fmi2GetDerivatives."""
    model, vr = _model(plant_fmu, tmp_path)
    states = [vr[f"{n}[{i}]"] for n in ("x", "x_dot") for i in range(1, 7)]
    tau_refs = [vr[f"tau[{i}]"] for i in range(1, 7)]
    knowns = states + tau_refs
    unknowns = [vr[f"x_dot[{i}]"] for i in range(1, 7)] + [vr[f"x_ddot[{i}]"] for i in range(1, 7)]
    rng = np.random.default_rng(3)
    scale = np.array([0.02, 0.02, 0.02, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.5, 0.5, 0.5])
    worst = 0.0
    try:
        for _ in range(1000):
            state = np.concatenate([HOME, np.zeros(6)]) + scale * rng.uniform(-1.0, 1.0, 12)
            tau = holding_forces() + rng.normal(0.0, 20.0, 6)
            direction = rng.normal(0.0, 1.0, 18)
            step = 1e-6
            ahead = _derivatives(model, tau_refs, state + step * direction[:12], tau + step * direction[12:])
            behind = _derivatives(model, tau_refs, state - step * direction[:12], tau - step * direction[12:])
            central = (ahead - behind) / (2 * step)
            _derivatives(model, tau_refs, state, tau)
            exact = np.array(model.getDirectionalDerivative(unknowns, knowns, list(direction)))
            worst = max(worst, np.abs(exact - central).max() / max(1.0, np.abs(central).max()))
    finally:
        model.terminate()
        model.freeInstance()
    assert worst < 1e-6, worst


def test_the_slider_positions_follow_the_continuous_states(plant_fmu, tmp_path):
    """d after fmi2SetContinuousStates (computed when read, or when the event indicators evaluate the
    pose) is pus6's inverse kinematics of the state's pose, bit for bit; NaN where a leg cannot reach."""
    model, vr = _model(plant_fmu, tmp_path)
    d_refs = [vr[f"d[{i}]"] for i in range(1, 7)]
    plant = Mechanism.paper()
    poses = [HOME + [0.01, 0.0, -0.005, 0.05, -0.03, 0.02], HOME + [-0.004, 0.01, 0.0, 0.0, 0.08, -0.05]]
    try:
        for pose in poses:
            model.setContinuousStates((ctypes.c_double * 12)(*pose, *np.zeros(6)), 12)
            np.testing.assert_array_equal(model.getReal(d_refs), plant.inverse_kinematics(pose))
        model.setContinuousStates((ctypes.c_double * 12)(*poses[0], *np.zeros(6)), 12)
        model.getEventIndicators((ctypes.c_double * 26)(), 26)  # evaluates the pose: d from there
        np.testing.assert_array_equal(model.getReal(d_refs), plant.inverse_kinematics(poses[0]))
        model.setContinuousStates((ctypes.c_double * 12)(*(HOME + [0.6, 0, 0, 0, 0, 0]), *np.zeros(6)), 12)
        assert np.isnan(model.getReal(d_refs)).all()  # 0.6 m sideways: no leg reaches
    finally:
        model.terminate()
        model.freeInstance()


def test_an_event_indicator_stops_the_run_at_the_end_of_the_stroke(plant_fmu, tmp_path):
    """The platform coasts up at 20 mm/s; an upper end stop 1 mm above the largest slider position at home
    stops CVODE where a slider reaches it (the crossing that pus6's own slider positions give), with the
    reason, instead of integrating through it."""
    plant, rates = Mechanism.paper(), np.array([0.0, 0.02, 0.0, 0.0, 0.0, 0.0])
    stroke_max = float(plant.inverse_kinematics(HOME).max()) + 1e-3
    extra = ["--tolerance", "1e-10", "--start-value", "stroke_max", repr(stroke_max), *_start_values(rates)]
    code, log, rows = _fmusim(plant_fmu, tmp_path, "cvode", 0.01, extra)
    assert code != 0 and re.search(r"Pus6Plant stopped at t = [0-9.e-]+ s: slider \d leaves its stroke", log), log[-3000:]
    x, v, t, tau = HOME.copy(), rates.copy(), 0.0, holding_forces()
    while plant.inverse_kinematics(x).max() < stroke_max:
        x, v = plant.integrate_held(x, v, tau, None, 1e-5, 1)
        t += 1e-5
    stopped = float(re.search(r"stopped at t = ([0-9.e-]+) s", log).group(1))
    assert 0.01 < t < STOP and abs(stopped - t) < 2e-5, (stopped, t)
    assert float(rows[-1]["time"]) <= stopped + 1e-12
