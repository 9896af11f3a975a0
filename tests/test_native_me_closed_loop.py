"""Model Exchange of the native plant FMU in a closed loop: 2 s of paper case 1 with the plant integrated by
CVODE (SUNDIALS as fmpy ships it, relative tolerance 1e-10) through fmi2GetDerivatives, the native controller
and scenario FMUs in co-simulation closing the loop every 1 ms, against pus6's in-process run.

The test-side master does at each sample ``t_k = k h`` what pus6's Gauss-Seidel master does (pus6/fmi/master.py):
the controller reads the plant's state and the scenario's reference at ``t_k`` and steps; its forces and the
scenario's wrench are held over ``[t_k, t_k + h)``. The inputs jump at every sample, so the master handles each
sample as an input event (FMI 2.0, section 3.2.3): fmi2EnterEventMode, the inputs, fmi2NewDiscreteStates,
fmi2EnterContinuousTimeMode and a re-initialised CVODE, which integrates to ``t_k + h`` and is followed by
fmi2CompletedIntegratorStep. No event indicator crosses zero on the way (paper case 1 stays inside the workspace).

pus6's in-process loop integrates the same plant with one RK4 step per 1-ms sample; with 50 RK4 steps per sample
its poses move by at most 1.5e-10 m and 1.8e-9 rad over these 2 s, well inside the bound, so it serves as the
reference as it is. What remains between the two runs is CVODE's own error at 1e-10 (a run at 1e-12 agrees with
in-process to 6e-10 m and 1.7e-9 rad).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model
from fmpy.sundials import CVodeSolver
from fmpy.sundials.libraries import sundials_cvode
from native_tools import Instance

from pus6.fmi.parameters import fmu_parameters
from pus6.scenario import load_scenario
from pus6.tables import indexed_names

STEP = 1e-3  # s: the controller's sampling period
DURATION = 2.0  # s
RTOL = 1e-10  # CVODE's relative tolerance (absolute: RTOL times the states' nominals, 1)


def _cvode_counter(name: str):
    """The SUNDIALS counter ``name`` (e.g. ``CVodeGetNumSteps``) of fmpy's CVODE library, called on its memory."""
    function = getattr(sundials_cvode, name)
    function.argtypes, function.restype = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_long)], ctypes.c_int

    def count(memory: ctypes.c_void_p) -> int:
        value = ctypes.c_long()
        assert function(memory, ctypes.byref(value)) == 0, name
        return value.value

    return count


_STEPS, _RHS = _cvode_counter("CVodeGetNumSteps"), _cvode_counter("CVodeGetNumRhsEvals")


class _HeldInputs:
    """The ``input`` of fmpy's CVodeSolver: nothing to apply, the master sets the held inputs at each sample."""

    def apply(self, time: float, **_) -> None:
        """Nothing: the inputs are constant between samples."""


class _ModelExchangePlant:
    """The native Pus6Plant.fmu as an FMI 2.0 Model Exchange instance (fmpy's FMU2Model), integrated over each
    sample by CVODE (fmpy's CVodeSolver, BDF with a dense Newton solver, as ``fmpy.simulate_fmu`` drives it)."""

    def __init__(self, fmu: Path, parameters: dict[str, float | int], folder: Path) -> None:
        description = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in description.modelVariables}
        self.model = model = FMU2Model(guid=description.guid, unzipDirectory=extract(str(fmu), str(folder)),
                                       modelIdentifier=description.modelExchange.modelIdentifier, instanceName="plant")
        model.instantiate()
        model.setupExperiment(startTime=0.0)
        for name, value in parameters.items():
            (model.setInteger if isinstance(value, int) else model.setReal)([self.vr[name]], [value])
        model.enterInitializationMode()
        model.exitInitializationMode()
        self._new_discrete_states()
        model.enterContinuousTimeMode()
        self.solver = CVodeSolver(
            nx=12, nz=description.numberOfEventIndicators, get_x=model.getContinuousStates,
            set_x=model.setContinuousStates, get_dx=model.getDerivatives, get_z=model.getEventIndicators,
            get_nominals=model.getNominalsOfContinuousStates, set_time=model.setTime, input=_HeldInputs(),
            startTime=0.0, maxStep=STEP, relativeTolerance=RTOL, maxNumSteps=100_000,
        )
        self._state = [self.vr[n] for n in indexed_names("x") + indexed_names("x_dot")]
        self._inputs = [self.vr[n] for n in indexed_names("tau") + indexed_names("wrench")]
        self.steps = self.rhs_evaluations = 0  # CVODE's, summed over the samples

    def _new_discrete_states(self) -> None:
        """fmi2NewDiscreteStates until the FMU needs no more (it never asks to terminate here)."""
        while True:
            needed, terminate, *_ = self.model.newDiscreteStates()
            assert not terminate
            if not needed:
                return

    def state(self) -> list[float]:
        """x (m, rad) and x_dot (m/s, rad/s) at the current time."""
        return self.model.getReal(self._state)

    def advance(self, t: float, tau: list[float], wrench: list[float]) -> None:
        """Integrate from ``t`` to ``t + STEP`` (s) under ``tau`` (N) and ``wrench`` (N, N m) held: an input
        event at ``t`` (event mode, the inputs, CVODE re-initialised), then CVODE to the next sample."""
        model = self.model
        model.enterEventMode()
        model.setReal(self._inputs, tau + wrench)
        self._new_discrete_states()
        model.enterContinuousTimeMode()
        self.solver.reset(t)
        state_event, _, reached = self.solver.step(t, t + STEP)
        assert not state_event and reached == t + STEP, (t, state_event, reached)
        model.setTime(reached)
        step_event, terminate = model.completedIntegratorStep()
        assert not step_event and not terminate, t
        self.steps += _STEPS(self.solver.cvode_mem)  # CVodeReInit zeroes the counters
        self.rhs_evaluations += _RHS(self.solver.cvode_mem)

    def close(self) -> None:
        self.model.terminate()
        self.model.freeInstance()


def _closed_loop(fmu_dir: Path, folder: Path) -> tuple[np.ndarray, _ModelExchangePlant]:
    """The plant's poses (m, rad) at every sample of paper case 1 over DURATION, with the controller and scenario
    FMUs stepping in co-simulation and the plant in Model Exchange; and the plant (for CVODE's counts)."""
    parameters = fmu_parameters(load_scenario("paper-case1").with_overrides(duration=DURATION), STEP)
    controller = Instance(fmu_dir / "Pus6Controller.fmu", "controller")
    scenario = Instance(fmu_dir / "Pus6Scenario.fmu", "scenario")
    plant = _ModelExchangePlant(fmu_dir / "Pus6Plant.fmu", parameters["plant"], folder)
    reference = [scenario.vr[n] for n in indexed_names("x_d") + indexed_names("x_d_dot") + indexed_names("x_d_ddot")
                 + indexed_names("wrench")]
    law_inputs = [controller.vr[n] for n in indexed_names("x") + indexed_names("x_dot") + indexed_names("x_d")
                  + indexed_names("x_d_dot") + indexed_names("x_d_ddot")]
    law_output = [controller.vr[n] for n in indexed_names("tau")]
    n = round(DURATION / STEP)
    poses = np.empty((n + 1, 6))
    try:
        controller.initialise(parameters["controller"])
        scenario.initialise(parameters["scenario"])
        for k in range(n + 1):
            t = k * STEP
            state, wanted = plant.state(), scenario.slave.getReal(reference)
            poses[k] = state[:6]
            if k == n:
                break
            controller.slave.setReal(law_inputs, state + wanted[:18])
            controller.slave.doStep(t, STEP)
            plant.advance(t, controller.slave.getReal(law_output), wanted[18:])
            scenario.slave.doStep(t, STEP)
    finally:
        plant.close()
        controller.close()
        scenario.close()
    return poses, plant


def test_cvode_through_model_exchange_closes_paper_case_1_as_in_process(native_fmu_dir, tmp_path):
    poses, plant = _closed_loop(native_fmu_dir, tmp_path / "plant")
    expected = load_scenario("paper-case1").with_overrides(duration=DURATION).run()
    assert expected.stable and expected.signals["x"].shape == poses.shape
    moved = np.abs(expected.signals["x"] - expected.signals["x"][0]).max(axis=0)
    assert moved[1] > 0.09 and moved[4] > 0.1  # a real trajectory: 0.1 m up, 0.15 sin t rad about y
    error = np.abs(poses - expected.signals["x"])
    assert error[:, :3].max() < 1e-7 and error[:, 3:].max() < 1e-7, (error[:, :3].max(), error[:, 3:].max())
    samples = round(DURATION / STEP)
    assert samples <= plant.steps < 50 * samples, plant.steps  # CVODE stepped inside every sample
