"""The sampled loop with the child in the loop (docs/assistance.md): the Python loop of
:func:`pus6.sim.simulation.simulate` when a run has a :class:`~pus6.interaction.ChildCoupling`.

Per sample ``k`` (time ``t = k h``): the F/T sensor reads the harness's wrench on the platform, the
encoders the platform's pose; the assistance turns them into the inner loop's reference (the normative
gait on its clock or at the estimated phase, or the admittance of the transparent and assist-as-needed
modes); the controller (under the supervisor, with the interaction-force limit as one of its e-stops)
samples; the sample is recorded (the platform's signals with the harness in ``wrench``, and
:data:`~pus6.interaction.coupled.CHILD_SIGNALS`); platform and child advance together by one RK4 step,
and the same child without the robot beside them.
"""

from __future__ import annotations

import math

import numpy as np

from ..control import Controller, Reference
from ..errors import InputError, Pus6Error
from ..hardware.sensing import Sensing
from ..inputs.trajectories import Trajectory
from ..interaction import Assistance, ChildCoupling, ForceSensor
from ..interaction.coupled import WantedGait, coupled_step, free_child_step
from ..interaction.harness import platform_wrench
from ..interaction.limit import InteractionLimit
from ..model.mechanism import Mechanism
from ..safety import Supervised
from .recording import Recorder, SimulationResult, check_divergence, record_sample

__all__ = ["simulate_child"]


def _supervised(controller: Controller, coupling: ChildCoupling) -> tuple[Controller, InteractionLimit | None]:
    """The controller with the interaction-force limit among its supervisor's e-stops."""
    if coupling.force_limit is None:
        return controller, None
    if not isinstance(controller, Supervised):
        raise InputError("an interaction force_limit needs the safety supervisor ([supervisor] in a scenario)")
    limit = InteractionLimit(coupling.force_limit, controller.estop)
    return Supervised(controller.inner, controller.limits, limit), limit


def simulate_child(
    plant: Mechanism, controller: Controller, trajectory: Trajectory, disturbance, x: np.ndarray, x_dot: np.ndarray,
    n_samples: int, h: float, limit: float, progress, recorder: Recorder, sensing: Sensing | None,
    coupling: ChildCoupling,
) -> SimulationResult:
    """The loop (module docstring) from ``t = 0`` with the platform at ``(x, x_dot)`` and the child at its
    wanted gait; arguments as :func:`pus6.sim.simulation.simulate`'s sampled loop."""
    controller, interaction = _supervised(controller, coupling)
    wanted = WantedGait.over(coupling, n_samples, h)
    clock = trajectory.evaluate(np.arange(n_samples + 1) * h)
    child_phase = coupling.gait.phase(np.arange(n_samples + 1) * h)[0] if hasattr(coupling.gait, "phase") else None
    y, y_dot = wanted.samples.x[0].copy(), wanted.samples.x_dot[0].copy()
    y_free, y_free_dot = y.copy(), y_dot.copy()
    sensor = ForceSensor(coupling.sensor, h)
    assistance = Assistance(coupling.assistance, trajectory, np.asarray(coupling.harness.stiffness), h, x, x_dot)
    exact, model = plant.kernel_data().exact, controller.model
    state, dq_hat = controller.initial_state(), np.zeros(6)
    failure, report_every = "", max(1, n_samples // 100)
    for k in range(n_samples + 1):
        failure = recorder.interrupted()
        if failure:
            break
        t = k * h
        try:
            phi = coupling.harness.force_on_platform(x, x_dot, y, y_dot)
            harness_wrench = platform_wrench(x, phi, exact)
            reading = sensor.measure(harness_wrench)
            x_meas, x_dot_meas = (x, x_dot) if sensing is None else sensing.measure(x)
            force = (model.external_force(x_meas, reading) if coupling.assistance.force_source == "sensor"
                     else model.mass_matrix(x_meas) @ dq_hat)
            y_est = assistance.child_pose(x_meas, force)
            normative = assistance.normative(t, Reference(clock.x[k], clock.x_dot[k], clock.x_ddot[k]), y_est)
            ref = assistance.reference(normative, y_est, force)
            failure = check_divergence(t, x, controller.tracked_reference(t, state, ref).x_d, limit)
            if failure:
                break
            if interaction is not None:
                interaction.note(t, float(np.linalg.norm(reading[:3])))
            wrench = np.asarray(disturbance(t), dtype=float)
            out, state = controller.sample(t, state, x_meas, x_dot_meas, ref, h)
            dq_hat = out.dq_hat
            s, yw, yw_dot, yw_ddot = wanted.stage(2 * k)
            own = coupling.child.own_force(s, y, y_dot, yw, yw_dot, yw_ddot)
            phase, cadence = assistance.phase
            assist = [assistance.gain, math.nan if child_phase is None else child_phase[k], phase, cadence,
                      -float(np.dot(phi, y_dot)), float(np.dot(own, y_dot))]
            measured = {"x_meas": x_meas, "x_dot_meas": x_dot_meas} if sensing is not None else {}
            record_sample(
                recorder, plant, controller, t, x, x_dot, controller.tracked_reference(t, state, ref), out,
                wrench + harness_wrench, y=y, y_dot=y_dot, y_free=y_free, f_int=-harness_wrench, f_meas=reading,
                f_own=own, assist=np.array(assist), **measured,
            )
            if k < n_samples:
                x, x_dot, y, y_dot = coupled_step(plant, coupling, wanted, k, x, x_dot, y, y_dot, out.tau, wrench, h)
                y_free, y_free_dot = free_child_step(coupling.child, wanted, k, y_free, y_free_dot, h)
        except Pus6Error as exc:
            failure = f"stopped at t = {t:.6g} s: {exc}"
            break
        if progress is not None and k % report_every == 0:
            progress(k / n_samples)
    result = recorder.result("sampled", h, controller, failure)
    if isinstance(controller, Supervised):
        event = controller.event(state)
        result.supervised = True
        result.supervisor_event = event if interaction is None else interaction.explain(event)
    return result
