"""In-process closed-loop simulation: plant, controller, reference and disturbance.

Two modes (SPEC.md §7):

* **continuous** – the controller's internal state is integrated together with the plant,
  the Simulink-like reference. Integrator ``"scipy"`` (``solve_ivp``, adaptive, default) or
  ``"rk4"`` (fixed step, for convergence studies).
* **sampled** – the controller runs every ``h`` seconds (:meth:`Controller.sample`) and its
  forces are held (zero-order hold) until the next sample; the disturbance wrench is sampled
  and held in the same way, exactly as a co-simulation master passes it from one FMU to the
  next. Between samples the plant is integrated with fixed-step RK4 (``substeps`` per sample).

The true plant carries the modelling error; the controller uses the nominal model. Every
run records, per sample: time, pose, rate, reference, slider positions, actuator forces,
the estimate ``dq_hat``, the true lumped uncertainty ``dq`` (Eq. 31), the wrench and the
sliding variable ``s``.

A run that leaves the workspace, meets a singular configuration (including a condition
number beyond the plant's ``condition_limit``, :mod:`pus6.model.conditioning`), produces NaN, or whose
pose error exceeds ``divergence_limit`` stops early with ``result.stable = False`` and the
reason in ``result.failure``; the samples up to that point are kept.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from .._native.kernels import kernels_name as native_kernels_name
from ..control import Controller, Reference
from ..errors import InputError, NearSingularWarning, Pus6Error
from ..hardware.actuation import Actuation, Drives
from ..hardware.sensing import Sensing, SensingParameters
from ..inputs.trajectories import Trajectory
from ..interaction import ChildCoupling
from ..model.dynamics import MAX_RK4_STEP, rk4_substeps
from ..model.mechanism import Mechanism
from ..safety import Supervised
from ..validation import check_vector
from .child_loop import simulate_child
from .compiled import CompiledCase, choose_loop, run_compiled, supported_case
from .drive_command import drives_command
from .recording import (
    DIVERGENCE_LIMIT,
    MEASURED_SIGNALS,
    SIGNALS,
    Disturbance,
    Loop,
    Mode,
    Observer,
    Progress,
    Recorder,
    SimulationResult,
    check_divergence,
    record_sample,
)

#: The recording's names, also importable from here (where :func:`simulate` is).
__all__ = [
    "MEASURED_SIGNALS", "SIGNALS", "Mode", "Observer", "Progress", "SimulationResult", "simulate", "loop_case",
    "warn_near_singular",
]

def _reference(trajectory: Trajectory, t: float) -> Reference:
    sample = trajectory.evaluate(t)
    return Reference(sample.x, sample.x_dot, sample.x_ddot)


def _no_wrench(t: float) -> np.ndarray:
    return np.zeros(6)


def simulate(
    plant: Mechanism,
    controller: Controller,
    trajectory: Trajectory,
    duration: float,
    *,
    disturbance: Disturbance | None = None,
    x0: ArrayLike | None = None,
    x_dot0: ArrayLike | None = None,
    mode: Mode = "sampled",
    step: float = 1e-3,
    substeps: int | None = None,
    integrator: Literal["scipy", "rk4"] = "scipy",
    integration_step: float | None = None,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    divergence_limit: float = DIVERGENCE_LIMIT,
    progress: Progress | None = None,
    observer: Observer | None = None,
    stop: Callable[[], bool] | None = None,
    sensing: SensingParameters | None = None,
    actuation: Actuation | None = None,
    loop: Loop = "auto",
    child: ChildCoupling | None = None,
) -> SimulationResult:
    """Simulate the closed loop from ``t = 0`` to ``duration``.

    Parameters
    ----------
    plant : Mechanism
        The true mechanism, normally with modelling error (``with_model_error``).
    controller : Controller
        Any :mod:`pus6.control` controller; it holds its own (nominal) model.
    trajectory : Trajectory
        Desired motion ``x_d(t)``.
    duration : float
        End time (s).
    disturbance : callable, optional
        ``wrench = disturbance(t)``: external force (N) and moment (N m) at P, world frame.
    x0, x_dot0 : array_like, shape (6,), optional
        Initial state; default the reference at ``t = 0``.
    mode : {"sampled", "continuous"}
        Zero-order-hold sampling at period ``step``, or the continuous-time loop.
    step : float
        Sampled mode: the sampling period ``h`` (s). Continuous mode: the recording step (s).
    substeps : int, optional
        Sampled mode: RK4 steps of the plant per sample; default
        :func:`pus6.model.dynamics.rk4_substeps` (each at most :data:`pus6.model.dynamics.MAX_RK4_STEP`, 1 ms).
    integrator : {"scipy", "rk4"}
        Continuous mode: adaptive ``solve_ivp`` (DOP853, ``rtol``, ``atol``) or fixed-step RK4.
    integration_step : float, optional
        Continuous mode with ``"rk4"``: the fixed step (s); default ``step / 10``. Must divide
        ``step``.
    rtol, atol : float
        Continuous mode with ``"scipy"``: tolerances.
    divergence_limit : float
        Largest pose error (m or rad) before the run counts as diverged.
    progress : callable, optional
        Called with the completed fraction (0..1) from time to time.
    observer : callable, optional
        ``observer(t, values)`` after each recorded sample: time (s) and the sample's values
        by signal name (each (6,), views into the record: copy to keep), e.g. to stream a run into a viewer.
    stop : callable, optional
        Polled between samples (e.g. a :class:`pus6.sim.interrupt.StopRequest`); once it returns
        True the run ends with ``stable = False`` and ``failure = "interrupted at t = ... s"``
        (the last sample recorded).
    sensing : SensingParameters, optional
        What the controller sees (:mod:`pus6.hardware.sensing`); default (None) or ideal: the
        true state. Otherwise (sampled mode only) the pose and rate estimated from the
        encoders, recorded as :data:`MEASURED_SIGNALS`; the estimator starts with the rate
        ``x_dot0``. A reading without a pose stops the run (``stable = False``).
    actuation : pus6.hardware.Actuation, optional
        The drives between the commanded forces ``tau`` and the sliders (sampled mode only;
        docs/actuation.md): force limit, current-loop lag, speed limiter, end stops, rail
        friction. Recorded as :data:`pus6.hardware.actuation.ACTUATION_SIGNALS`; ``dq`` is then
        the uncertainty the controller faces, ``x_ddot - M0^-1 (J^T tau - C0 x_dot - G0)``, with
        the drives' effects in it. ``substeps`` defaults to :meth:`~pus6.hardware.Actuation.substeps`.
        Default None: ideal actuators (the plant feels ``tau``).
    loop : {"auto", "python", "compiled"}
        Sampled mode: ``"compiled"`` runs the whole loop in numba (:mod:`pus6.sim.compiled`, sensing,
        actuation and the safety supervisor included; the same results bit for bit, several times
        faster) and raises :class:`~pus6.errors.InputError` naming what a run has that it does not
        support; ``"python"`` the loop here; ``"auto"`` (default) the compiled loop when it
        supports the run (every built-in scenario, those with the child included), else this one.
    child : pus6.interaction.ChildCoupling, optional
        The child in the loop (docs/assistance.md; sampled mode, steps of at most 1 ms; one RK4 step per
        sample under ideal actuators, the drives' substeps under drives, their own stop included): its pelvis
        coupled to the platform by the harness, the F/T sensor, the assistance mode; recorded as
        :data:`pus6.interaction.coupled.CHILD_SIGNALS`. The Python loop is :mod:`pus6.sim.child_loop`, the
        compiled one :mod:`pus6.sim.compiled.child` (every mode, both force sources, ideal actuators or
        drives). Default None: no child.

    Returns
    -------
    SimulationResult
    """
    duration, step, n_samples = _sample_grid(duration, step)
    if mode not in ("sampled", "continuous"):
        raise InputError(f"mode must be 'sampled' or 'continuous', got {mode!r}")
    if mode == "continuous" and controller.sampled_only:
        raise InputError(f"{controller!r} has only a sampled form: run it with mode = 'sampled'")
    disturbance = disturbance or _no_wrench
    ref0 = _reference(trajectory, 0.0)
    x = ref0.x_d.copy() if x0 is None else _vector6("x0", x0)
    x_dot = ref0.x_d_dot.copy() if x_dot0 is None else _vector6("x_dot0", x_dot0)
    chain, drives = _hardware(plant, controller, mode, step, substeps, x_dot, sensing, actuation)
    _check_child(child, mode, step, substeps, drives)
    recorder = Recorder(n_samples + 1, observer, stop, measured=chain is not None, actuated=drives is not None,
                        child=child is not None)
    compiled = choose_loop(loop, plant, controller, step, _python_only(mode), chain, drives)
    started = time.perf_counter()
    with warnings.catch_warnings():  # one summary warning below instead of one per near-singular call
        warnings.simplefilter("ignore", NearSingularWarning)
        if mode == "sampled":
            if substeps is None:
                substeps = rk4_substeps(step)

            def python_loop(start: int = 0, x=x, x_dot=x_dot, state: np.ndarray | None = None) -> SimulationResult:
                return _simulate_sampled(
                    plant, controller, trajectory, disturbance, x, x_dot, n_samples, step, int(substeps),
                    divergence_limit, progress, recorder, chain, drives, start=start, state=state,
                )

            if child is not None:
                result = simulate_child(plant, controller, trajectory, disturbance, x, x_dot, n_samples, step,
                                        divergence_limit, progress, recorder, chain, child, compiled, drives)
            elif compiled is None:
                result = python_loop()
            else:
                result = run_compiled(
                    compiled, trajectory, disturbance, x, x_dot, n_samples, step, int(substeps), divergence_limit,
                    progress, recorder, controller, python_loop, chain, drives,
                )
        else:
            result = _simulate_continuous(
                plant, controller, trajectory, disturbance, x, x_dot, n_samples, step, integrator, integration_step,
                rtol, atol, divergence_limit, progress, recorder,
            )
    result.loop = "python" if compiled is None else "compiled"
    result.loop_kernels = "" if compiled is None else native_kernels_name()
    result.wall_time_s = time.perf_counter() - started
    if result.near_singular_samples:
        warn_near_singular(result, plant, stacklevel=3)
    return result


def loop_case(
    plant: Mechanism,
    controller: Controller,
    x_dot: np.ndarray,
    *,
    mode: Mode,
    step: float,
    sensing: SensingParameters | None = None,
    actuation: Actuation | None = None,
    child: ChildCoupling | None = None,
) -> CompiledCase | str:
    """The compiled case that :func:`simulate` (``loop="auto"``) runs for these arguments, or the
    phrase naming why it runs the Python loop, without running anything.

    Parameters
    ----------
    plant, controller, mode, step, sensing, actuation, child
        As in :func:`simulate` (default substeps).
    x_dot : numpy.ndarray, shape (6,)
        The initial rate (m/s, rad/s), where the encoder chain starts.

    Raises
    ------
    InputError
        For the arguments :func:`simulate` refuses (sensing or drives in continuous mode, a child it cannot couple).
    """
    chain, drives = _hardware(plant, controller, mode, step, None, x_dot, sensing, actuation)
    _check_child(child, mode, step, None, drives)
    return supported_case(plant, controller, step, _python_only(mode), chain, drives)


def _python_only(mode: str) -> dict[str, bool]:
    """The features of a run that only the Python loop has, by name (:func:`pus6.sim.compiled.choose_loop`)."""
    return {"continuous mode": mode != "sampled"}


def _sample_grid(duration: float, step: float) -> tuple[float, float, int]:
    """The checked ``duration`` and ``step`` (s) and the number of steps in the run."""
    duration = _positive("duration", duration)
    step = _positive("step", step)
    n_samples = int(round(duration / step))
    if abs(n_samples * step - duration) > 1e-9 * max(1.0, duration):
        raise InputError(f"duration {duration} s is not a whole number of steps of {step} s")
    return duration, step, n_samples


def _hardware(
    plant: Mechanism,
    controller: Controller,
    mode: str,
    step: float,
    substeps: int | None,
    x_dot: np.ndarray,
    sensing: SensingParameters | None,
    actuation: Actuation | None,
) -> tuple[Sensing | None, Drives | None]:
    """The encoder chain (started at the rate ``x_dot``) and the drives of a run, None where ideal."""
    if sensing is not None and not isinstance(sensing, SensingParameters):
        raise InputError(f"sensing must be a pus6.hardware.SensingParameters or None, got {type(sensing).__name__}")
    chain = None if sensing is None or sensing.ideal else sensing.build(plant, controller.model, step)
    if chain is not None:
        if mode != "sampled":
            raise InputError("sensing by encoders (ideal = false) needs mode = 'sampled': the controller samples them")
        chain.start(x_dot)
    if actuation is not None and mode != "sampled":
        raise InputError("actuation needs mode = 'sampled': the drives hold the sampled force command")
    return chain, None if actuation is None else Drives(plant, actuation, step, substeps)


def _check_child(child: ChildCoupling | None, mode: str, step: float, substeps: int | None,
                 drives: Drives | None) -> None:
    """What a run with the child in the loop needs: sampled mode, steps of at most 1 ms (one RK4 step per sample
    under ideal actuators; the drives' substeps under drives)."""
    if child is None:
        return
    if not isinstance(child, ChildCoupling):
        raise InputError(f"child must be a pus6.interaction.ChildCoupling or None, got {type(child).__name__}")
    if mode != "sampled":
        raise InputError("the child in the loop needs mode = 'sampled': the assistance runs once per sample")
    if drives is not None and rk4_substeps(step) != 1:
        raise InputError(f"the child in the loop takes steps of at most {MAX_RK4_STEP:g} s, got step {step:g} s")
    if drives is None and (substeps if substeps is not None else rk4_substeps(step)) != 1:
        raise InputError(f"the child in the loop takes one RK4 step per sample: use a step <= 1 ms and no substeps, "
                         f"got step {step:g} s, substeps {substeps}")


def warn_near_singular(result: SimulationResult, plant: Mechanism, stacklevel: int = 2) -> None:
    """One warning (:class:`~pus6.errors.NearSingularWarning`) for the run's samples beyond the warning
    threshold of ``plant``'s condition number, attributed ``stacklevel`` frames up (:func:`warnings.warn`;
    2: this function's caller)."""
    warnings.warn(
        f"{result.near_singular_samples} sample(s) beyond the warning threshold kappa > {plant.condition_warning:g} "
        f"of the condition number (worst {result.max_condition:.4g} at t = {result.max_condition_time:.6g} s)",
        NearSingularWarning,
        stacklevel=stacklevel,
    )


def _simulate_sampled(
    plant, controller, trajectory, disturbance, x, x_dot, n_samples, h, substeps, limit, progress, recorder,
    sensing: Sensing | None = None,
    drives: Drives | None = None,
    *,
    start: int = 0,
    state: np.ndarray | None = None,
) -> SimulationResult:
    """The sampled loop from sample ``start`` (state ``x``, ``x_dot`` and the controller's
    ``state`` there, default its initial state) to the end."""
    state = controller.initial_state() if state is None else state
    failure = ""
    report_every = max(1, n_samples // 100)
    for k in range(start, n_samples + 1):
        failure = recorder.interrupted()
        if failure:
            break
        t = k * h
        ref = _reference(trajectory, t)
        try:
            tracked = controller.tracked_reference(t, state, ref).x_d
            failure = check_divergence(t, x, tracked if drives is None else drives.divergence_reference(tracked), limit)
            if failure:
                break
            wrench = np.asarray(disturbance(t), dtype=float)
            if drives is not None:
                x_dot = drives.hold(t, x_dot)  # at rest from the sample the brakes clamp on
            if sensing is None:
                out, state = controller.sample(t, state, x, x_dot, ref, h)
                out = drives_command(drives, controller, t, state, x, x_dot, out)
                tracked = controller.tracked_reference(t, state, ref)  # a supervisor's stop after a trip
                record_sample(recorder, plant, controller, t, x, x_dot, tracked, out, wrench, drives)
            else:
                x_meas, x_dot_meas = sensing.measure(x)
                out, state = controller.sample(t, state, x_meas, x_dot_meas, ref, h)
                out = drives_command(drives, controller, t, state, x, x_dot, out)
                tracked = controller.tracked_reference(t, state, ref)
                record_sample(
                    recorder, plant, controller, t, x, x_dot, tracked, out, wrench, drives, x_meas=x_meas,
                    x_dot_meas=x_dot_meas,
                )
            if k < n_samples:
                if drives is None:
                    x, x_dot = plant.integrate_held(x, x_dot, out.tau, wrench, h, substeps)
                else:
                    x, x_dot = drives.advance(x, x_dot, out.tau, wrench, h)
        except Pus6Error as exc:
            failure = f"stopped at t = {t:.6g} s: {exc}"
            break
        if progress is not None and k % report_every == 0:
            progress(k / n_samples)
    result = recorder.result("sampled", h, controller, failure)
    if isinstance(controller, Supervised):
        result.supervised, result.supervisor_event = True, controller.event(state)
    return result


def _simulate_continuous(
    plant, controller, trajectory, disturbance, x, x_dot, n_samples, step, integrator, integration_step, rtol, atol,
    limit, progress, recorder,
) -> SimulationResult:
    n_ctrl = controller.n_states

    def rhs(t: float, z: np.ndarray) -> np.ndarray:
        q, q_dot, c = z[:6], z[6:12], z[12:]
        out, c_dot = controller.evaluate(t, c, q, q_dot, _reference(trajectory, t))
        q_ddot = plant.forward_dynamics(q, q_dot, out.tau, np.asarray(disturbance(t), dtype=float))
        return np.concatenate((q_dot, q_ddot, c_dot))

    if integrator == "rk4":
        dt = step / 10 if integration_step is None else _positive("integration_step", integration_step)
        inner = int(round(step / dt))
        if abs(inner * dt - step) > 1e-9 * step:
            raise InputError(f"integration_step {dt} s must divide the recording step {step} s")
    elif integrator == "scipy":
        inner = 0
    else:
        raise InputError(f"integrator must be 'scipy' or 'rk4', got {integrator!r}")

    z = np.concatenate((x, x_dot, controller.initial_state()))
    failure = ""
    chunk = max(1, int(round(CONTINUOUS_CHUNK / step)))
    k = 0
    states = [(0.0, z)]
    while True:
        for t, z in states:  # record what the integrator produced
            q, q_dot, c = z[:6], z[6:12], z[12 : 12 + n_ctrl]
            ref = _reference(trajectory, t)
            try:
                failure = check_divergence(t, q, ref.x_d, limit)
                if failure:
                    break
                out = controller.output(t, c, q, q_dot, ref)
                record_sample(recorder, plant, controller, t, q, q_dot, ref, out, np.asarray(disturbance(t), dtype=float))
            except Pus6Error as exc:
                failure = f"stopped at t = {t:.6g} s: {exc}"
                break
        if failure or k >= n_samples:
            break
        failure = recorder.interrupted()
        if failure:
            break
        if progress is not None:
            progress(k / n_samples)
        stop = min(n_samples, k + chunk)
        try:
            states = _integrate_chunk(rhs, z, k, stop, step, inner, rtol, atol)
        except Pus6Error as exc:
            failure = f"stopped between t = {k * step:.6g} s and {stop * step:.6g} s: {exc}"
            recorder.note_stop(exc)
            break
        k = stop
    return recorder.result("continuous", step, controller, failure)


#: Continuous mode integrates in chunks of this length (s) between records and checks.
CONTINUOUS_CHUNK = 0.1


def _integrate_chunk(rhs, z: np.ndarray, start: int, stop: int, step: float, inner: int, rtol: float, atol: float):
    """States at the recording times ``(start + 1 .. stop) * step`` from the state at ``start * step``."""
    times = np.arange(start + 1, stop + 1) * step
    if inner:
        dt = step / inner
        states = []
        for t_end in times:
            t = t_end - step
            for i in range(inner):
                ti = t + i * dt
                k1 = rhs(ti, z)
                k2 = rhs(ti + 0.5 * dt, z + 0.5 * dt * k1)
                k3 = rhs(ti + 0.5 * dt, z + 0.5 * dt * k2)
                k4 = rhs(ti + dt, z + dt * k3)
                z = z + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            states.append((float(t_end), z))
        return states
    from scipy.integrate import solve_ivp  # scipy: loaded only by the runs that need it

    sol = solve_ivp(rhs, (start * step, stop * step), z, method="DOP853", t_eval=times, rtol=rtol, atol=atol)
    if not sol.success:
        raise _IntegrationError(f"solve_ivp failed: {sol.message}")
    return [(float(t), sol.y[:, j].copy()) for j, t in enumerate(sol.t)]


class _IntegrationError(Pus6Error, RuntimeError):
    """The continuous-mode integrator gave up."""


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise InputError(f"{name} must be a positive finite number, got {value}")
    return value


def _vector6(name: str, value: ArrayLike) -> np.ndarray:
    return check_vector(name, value).copy()
