"""The sampled loop with the child in the loop (docs/assistance.md): the Python loop of
:func:`pus6.sim.simulation.simulate` when a run has a :class:`~pus6.interaction.ChildCoupling`.

Per sample ``k`` (time ``t = k h``): the F/T sensor reads the harness's wrench on the platform, the
encoders the platform's pose; the assistance turns them into the inner loop's reference (the normative
gait on its clock or at the estimated phase, or the admittance of the transparent and assist-as-needed
modes); the controller (under the supervisor, with the interaction-force limit as one of its e-stops)
samples; the sample is recorded (the platform's signals with the harness in ``wrench``, and
:data:`~pus6.interaction.coupled.CHILD_SIGNALS`; under drives their signals too); platform and child
advance together by one RK4 step (under drives, by the drives' substeps,
:func:`~pus6.interaction.coupled.coupled_drive_step`), and the same child without the robot beside them.

:func:`simulate_child` runs these samples in the compiled loop (:mod:`pus6.sim.compiled.child_runner`,
the same kernels in the same order, the same bits) when it is given a compiled case, and
:func:`python_child_loop` here from the first sample the compiled loop hands over (one that fails,
stops or trips the interaction-force limit, worded here as always) or from the start.
"""

from __future__ import annotations

import math

import numpy as np

from ..control import Controller, Reference
from ..errors import Pus6Error
from ..hardware.actuation import Drives
from ..hardware.sensing import Sensing
from ..inputs.trajectories import Trajectory
from ..interaction import ChildCoupling
from ..interaction.coupled import coupled_drive_step, coupled_step, free_child_step, held_child_step
from ..interaction.sample import assisted_reference, child_effort, harness_reading
from ..model.mechanism import Mechanism
from .child_run import ChildRun, ChildState
from .compiled import CompiledCase
from .compiled.child_runner import run_compiled_child
from .drive_command import drives_command
from .recording import Recorder, SimulationResult, check_divergence, record_sample

__all__ = ["python_child_loop", "simulate_child"]


def simulate_child(
    plant: Mechanism, controller: Controller, trajectory: Trajectory, disturbance, x: np.ndarray, x_dot: np.ndarray,
    n_samples: int, h: float, limit: float, progress, recorder: Recorder, sensing: Sensing | None,
    coupling: ChildCoupling, compiled: CompiledCase | None = None, drives: Drives | None = None,
) -> SimulationResult:
    """The loop (module docstring) from ``t = 0`` with the platform at ``(x, x_dot)`` and the child at its
    wanted gait; arguments as :func:`pus6.sim.simulation.simulate`'s sampled loop, ``compiled`` the run's
    compiled case (:func:`pus6.sim.compiled.choose_loop`) or None for the Python loop."""
    run = ChildRun.build(plant, controller, trajectory, disturbance, x, x_dot, n_samples, h, limit, progress, recorder,
                         sensing, coupling, drives)
    start = ChildState.start(run, x, x_dot)
    if compiled is None:
        return python_child_loop(run, 0, start)
    return run_compiled_child(compiled, run, start, lambda k, state: python_child_loop(run, k, state))


def python_child_loop(run: ChildRun, start: int, state: ChildState) -> SimulationResult:
    """The Python loop from sample ``start`` with the state ``state`` at its start to the end."""
    plant, controller, coupling, sensing, recorder = run.plant, run.controller, run.coupling, run.sensing, run.recorder
    sensor, assistance, wanted, clock, h, drives = run.sensor, run.assistance, run.wanted, run.clock, run.h, run.drives
    exact, model = plant.kernel_data().exact, controller.model
    x, x_dot, y, y_dot, y_free, y_free_dot = state.x, state.x_dot, state.y, state.y_dot, state.y_free, state.y_free_dot
    controller_state, dq_hat = state.controller, state.dq_hat
    failure, report_every = "", max(1, run.n_samples // 100)
    for k in range(start, run.n_samples + 1):
        failure = recorder.interrupted()
        if failure:
            break
        t = k * h
        try:
            if drives is not None:
                x_dot = drives.hold(t, x_dot)  # at rest from the sample the brakes clamp on
            phi, harness_wrench, reading = harness_reading(coupling, sensor, exact, x, x_dot, y, y_dot)
            x_meas, x_dot_meas = (x, x_dot) if sensing is None else sensing.measure(x)
            ref = assisted_reference(assistance, model, t, Reference(clock.x[k], clock.x_dot[k], clock.x_ddot[k]),
                                     x_meas, reading, dq_hat)
            tracked = controller.tracked_reference(t, controller_state, ref).x_d
            failure = check_divergence(t, x, tracked if drives is None else drives.divergence_reference(tracked),
                                       run.limit)
            if failure:
                break
            if run.interaction is not None:
                run.interaction.note(t, float(np.linalg.norm(reading[:3])))
            wrench = np.asarray(run.disturbance(t), dtype=float)
            out, controller_state = controller.sample(t, controller_state, x_meas, x_dot_meas, ref, h)
            out = drives_command(drives, controller, t, controller_state, x, x_dot, out)
            dq_hat = out.dq_hat
            own, robot_power, own_power = child_effort(coupling, wanted, k, y, y_dot, phi)
            phase, cadence = assistance.phase
            assist = [assistance.gain, math.nan if run.child_phase is None else run.child_phase[k], phase, cadence,
                      robot_power, own_power]
            measured = {"x_meas": x_meas, "x_dot_meas": x_dot_meas} if sensing is not None else {}
            record_sample(
                recorder, plant, controller, t, x, x_dot, controller.tracked_reference(t, controller_state, ref), out,
                wrench + harness_wrench, drives, y=y, y_dot=y_dot, y_free=y_free, f_int=-harness_wrench, f_meas=reading,
                f_own=own, assist=np.array(assist), **measured,
            )
            if k < run.n_samples:
                if drives is None:
                    x, x_dot, y, y_dot = coupled_step(plant, coupling, wanted, k, x, x_dot, y, y_dot, out.tau, wrench, h)
                elif drives.held:
                    x, x_dot, y, y_dot = held_child_step(coupling, drives, wanted, k, x, y, y_dot, out.tau, h)
                else:
                    x, x_dot, y, y_dot = coupled_drive_step(plant, coupling, drives, run.substep_gait, k, h, x, x_dot,
                                                            y, y_dot, out.tau, wrench)
                y_free, y_free_dot = free_child_step(coupling.child, wanted, k, y_free, y_free_dot, h)
        except Pus6Error as exc:
            failure = f"stopped at t = {t:.6g} s: {exc}"
            break
        if run.progress is not None and k % report_every == 0:
            run.progress(k / run.n_samples)
    return run.result(failure, controller_state)
