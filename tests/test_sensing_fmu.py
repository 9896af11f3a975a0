"""The controller FMUs (pythonfmu and native) with encoder feedback against the in-process loop.

A small Gauss-Seidel master here runs the plant FMU and the controller FMU with
``feedback = 1``: it reads the plant's slider positions ``d``, passes them through the library's
encoders (:class:`pus6.hardware.Encoders`, the scenario's resolution, noise and seed: the noise
is the master's, so the run is deterministic) into ``d_meas``, and steps the controller, then
the plant. The in-process simulation with the same :class:`~pus6.hardware.SensingParameters`
must give the same run: the FMUs' delay line, forward kinematics and rate filter are the
library's.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from pus6.fmi import FMU_FILES, FmuInstance, fmu_parameters
from pus6.hardware import Encoders, SensingParameters
from pus6.scenario import Scenario, load_scenario
from pus6.sim.simulation import simulate

DURATION = 0.5
SENSING = SensingParameters.realistic(resolution=1e-6, noise_std=5e-7, seed=3, delay_samples=2, cutoff=150.0)


def _names(prefix: str) -> list[str]:
    return [f"{prefix}[{i}]" for i in range(1, 7)]


def _array() -> ctypes.Array:
    return (ctypes.c_double * 6)()


def _encoder_loop(scenario: Scenario, fmu_dir, sensing: SensingParameters, duration: float) -> dict[str, np.ndarray]:
    """Plant and controller FMUs, encoder feedback, Gauss-Seidel at the scenario's step."""
    h = scenario.step
    values = fmu_parameters(scenario, h)
    plant = FmuInstance(fmu_dir / FMU_FILES["plant"], "plant")
    controller = FmuInstance(fmu_dir / FMU_FILES["controller"], "controller")
    try:
        plant.set_parameters(values["plant"])
        controller.set_parameters({**values["controller"], "feedback": 1, "delay_samples": sensing.delay_samples,
                                   "rate_cutoff": sensing.cutoff})
        plant.initialise()
        controller.initialise()
        refs = {name: plant.references(_names(name)) for name in ("x", "x_dot", "d")}
        refs |= {"tau_in": plant.references(_names("tau")), "wrench": plant.references(_names("wrench"))}
        crefs = {name: controller.references(_names(name)) for name in
                 ("x", "x_dot", "x_d", "x_d_dot", "x_d_ddot", "d_meas", "tau", "x_meas", "x_dot_meas")}
        encoders = Encoders(scenario.plant(), sensing.resolution, sensing.noise_std, sensing.seed)
        buffers = {name: _array() for name in ("x", "x_dot", "d", "tau", "x_meas", "x_dot_meas")}
        record = {name: [] for name in ("x", "x_meas", "x_dot_meas", "tau")}
        trajectory, disturbance = scenario.trajectory(), scenario.disturbance()
        for k in range(int(round(duration / h)) + 1):
            t = k * h
            for name in ("x", "x_dot", "d"):
                plant.get(refs[name], buffers[name])
            sample = trajectory.evaluate(t)
            reading = encoders.read_positions(np.array(buffers["d"]))
            for name, value in (("x", buffers["x"]), ("x_dot", buffers["x_dot"]), ("x_d", sample.x),
                                ("x_d_dot", sample.x_dot), ("x_d_ddot", sample.x_ddot), ("d_meas", reading)):
                controller.set(crefs[name], (ctypes.c_double * 6)(*value))
            controller.step(t, h)
            for name in ("tau", "x_meas", "x_dot_meas"):
                controller.get(crefs[name], buffers[name])
            for name in record:
                record[name].append(np.array(buffers[name]))
            if k < round(duration / h):
                plant.set(refs["tau_in"], buffers["tau"])
                plant.set(refs["wrench"], (ctypes.c_double * 6)(*np.asarray(disturbance(t), dtype=float)))
                plant.step(t, h)
        return {name: np.array(rows) for name, rows in record.items()}
    finally:
        controller.close()
        plant.close()


@pytest.fixture(scope="module")
def case1() -> Scenario:
    return load_scenario("paper-case1")


@pytest.fixture(scope="module")
def in_process(case1):
    x0, x_dot0 = case1.initial_state
    result = simulate(case1.plant(), case1.controller(), case1.trajectory(), DURATION, disturbance=case1.disturbance(),
                      x0=x0, x_dot0=x_dot0, step=case1.step, sensing=SENSING)
    assert result.stable, result.failure
    return result


@pytest.mark.parametrize("kind", ["python", "native"])
def test_controller_fmu_with_encoder_feedback_equals_the_in_process_loop(kind, case1, in_process, request):
    fmu_dir = request.getfixturevalue("python_fmu_dir" if kind == "python" else "native_fmu_dir")
    run = _encoder_loop(case1, fmu_dir, SENSING, DURATION)
    assert run["x"].shape == in_process.x.shape
    # the measured pose: the same readings, delay line and forward kinematics
    assert np.abs(run["x_meas"] - in_process.x_meas).max() <= 1e-12
    assert np.abs(run["x_dot_meas"] - in_process.x_dot_meas).max() <= 1e-9
    assert np.abs(run["tau"] - in_process.tau).max() <= 1e-6 * np.abs(in_process.tau).max()
    assert np.abs(run["x"] - in_process.x).max() <= 1e-10
    # and the sensing did act: the pose the law used is the true pose two samples earlier, roughly
    assert np.abs(run["x_meas"] - run["x"]).max() > 1e-5

