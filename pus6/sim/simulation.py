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

import dataclasses
import time
import warnings
from collections.abc import Callable, Mapping
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ..control import Controller, ControllerOutput, Reference, lumped_uncertainty
from ..errors import InputError, NearSingularWarning, Pus6Error
from ..hardware.actuation import ACTUATION_SIGNALS, Actuation, Drives
from ..hardware.sensing import Sensing, SensingParameters
from ..inputs.trajectories import Trajectory
from ..model.dynamics import rk4_substeps
from ..model.mechanism import Conditioning, Mechanism
from ..safety import Supervised, SupervisorEvent
from ..tables import indexed_names
from ..validation import check_vector
from .interrupt import interrupted_reason

__all__ = ["SimulationResult", "simulate", "Mode", "SIGNALS", "MEASURED_SIGNALS", "Observer"]

Mode = Literal["continuous", "sampled"]
#: Which implementation runs a sampled run (:mod:`pus6.sim.compiled`).
Loop = Literal["auto", "python", "compiled"]
Disturbance = Callable[[float], np.ndarray]
Progress = Callable[[float], None]
#: Called once per recorded sample with its time (s) and its values (each (6,), :data:`SIGNALS`).
Observer = Callable[[float, Mapping[str, np.ndarray]], None]

#: Recorded vector signals (each (N, 6)), in CSV column order, with their units.
SIGNALS: dict[str, str] = {
    "x": "pose (m, rad)",
    "x_dot": "pose rate (m/s, rad/s)",
    "x_d": "desired pose (m, rad)",
    "x_d_dot": "desired pose rate (m/s, rad/s)",
    "x_d_ddot": "desired pose acceleration (m/s^2, rad/s^2)",
    "d": "slider positions (m)",
    "tau": "actuator forces (N)",
    "dq_hat": "estimated lumped uncertainty (m/s^2, rad/s^2)",
    "dq": "true lumped uncertainty, Eq. 31 (m/s^2, rad/s^2)",
    "wrench": "external force (N) and moment (N m) at P, world frame",
    "s": "sliding variable (m, rad)",
}

#: Recorded besides :data:`SIGNALS` when the controller sees encoders (``sensing``, not ideal):
#: what it was given, so that an error splits into tracking (``x_meas - x_d``) and sensing
#: (``x_meas - x``).
MEASURED_SIGNALS: dict[str, str] = {
    "x_meas": "pose the controller used (m, rad)",
    "x_dot_meas": "pose rate the controller used (m/s, rad/s)",
}

#: Default pose-error bound (m or rad) beyond which a run counts as diverged.
DIVERGENCE_LIMIT = 0.1


@dataclasses.dataclass
class SimulationResult:
    """Recorded closed-loop signals, one row per sample.

    Attributes
    ----------
    time : numpy.ndarray, shape (N,)
        Sample times (s).
    signals : dict of str to numpy.ndarray
        Each entry of :data:`SIGNALS`, shape (N, 6); with realistic sensing also those of
        :data:`MEASURED_SIGNALS`.
    mode : str
        ``"continuous"`` or ``"sampled"``.
    step : float
        Sampling period ``h`` (sampled) or recording step (continuous) (s).
    controller : str
        ``repr`` of the controller.
    stable : bool
        False if the run stopped early (see :attr:`failure`).
    failure : str
        Why the run stopped early; empty when it completed.
    max_condition, max_condition_time : float or None
        The largest condition number ``kappa`` (-, :mod:`pus6.model.conditioning`) of the plant's
        pose over the samples (including a pose that stopped the run) and the time (s) of that
        sample (for a pose met between two records in continuous mode, of the last record); None
        when not recorded (e.g. by a co-simulation master).
    near_singular_samples : int or None
        Samples whose ``kappa`` exceeded the plant's warning threshold (``condition_warning``).
    supervised : bool
        Whether the controller ran under the safety supervisor (:mod:`pus6.safety`).
    supervisor_event : SupervisorEvent or None
        Why and when the supervisor tripped and braked to rest; None if it did not (a trip is
        not a failure: the run goes on, tracking the stop). The recorded ``x_d`` signals are
        the reference the controller tracked, the stopping reference after a trip.
    loop : str
        ``"python"`` or ``"compiled"``: the loop that ran (:func:`simulate`'s ``loop``); empty
        when not known (e.g. a co-simulation master or a results folder read back).
    loop_kernels : str
        The compiled loop's dynamics: ``"generated C"`` (:mod:`pus6.sim.compiled.native`) or
        ``"numba"`` (where no C compiler is at hand); empty for the Python loop.
    wall_time_s : float or None
        Wall-clock time (s) of the simulation itself (no writing, no metrics).
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    mode: str
    step: float
    controller: str
    stable: bool = True
    failure: str = ""
    max_condition: float | None = None
    max_condition_time: float | None = None
    near_singular_samples: int | None = None
    supervised: bool = False
    supervisor_event: SupervisorEvent | None = None
    loop: str = ""
    loop_kernels: str = ""
    wall_time_s: float | None = None

    def __getattr__(self, name: str) -> np.ndarray:
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(name)

    def columns(self) -> dict[str, np.ndarray]:
        """Columns for a CSV table: ``time``, then ``x[1]`` ... ``s[6]`` (see :mod:`pus6.tables`)."""
        out = {"time": self.time}
        for name in (*SIGNALS, *(name for name in (*MEASURED_SIGNALS, *ACTUATION_SIGNALS) if name in self.signals)):
            for j, column in enumerate(indexed_names(name)):
                out[column] = self.signals[name][:, j]
        return out


class _Recorder:
    """Preallocated storage for the recorded signals; passes each sample to an optional observer."""

    def __init__(
        self,
        n: int,
        observer: Observer | None = None,
        stop: Callable[[], bool] | None = None,
        measured: bool = False,
        actuated: bool = False,
    ) -> None:
        self.time = np.full(n, np.nan)
        names = (*SIGNALS, *(MEASURED_SIGNALS if measured else ()), *(ACTUATION_SIGNALS if actuated else ()))
        self.signals = {name: np.full((n, 6), np.nan) for name in names}
        self.count = 0
        self.observer = observer
        self.stop = stop
        self.max_condition: float | None = None
        self.max_condition_time: float | None = None
        self.near_singular = 0

    def note_condition(self, t: float, report: Conditioning) -> None:
        """Keep the worst condition number and count the near-singular samples."""
        kappa = report.condition
        if self.max_condition is None or not kappa <= self.max_condition:  # NaN (unreachable) counts as worst
            self.max_condition, self.max_condition_time = kappa, t
        self.near_singular += report.status != 0

    def note_stop(self, exc: Pus6Error) -> None:
        """Keep the condition number of a pose beyond the limit met between two records."""
        kappa = getattr(exc, "condition", None)
        if kappa is not None and (self.max_condition is None or not kappa <= self.max_condition):
            self.max_condition = kappa

    def interrupted(self) -> str:
        """The failure text if a stop was requested (:mod:`pus6.sim.interrupt`), else ``""``."""
        if self.stop is None or not self.stop():
            return ""
        return interrupted_reason(float(self.time[self.count - 1]) if self.count else None)

    def add(self, t: float, **values: np.ndarray) -> None:
        k = self.count
        self.time[k] = t
        for name, value in values.items():
            self.signals[name][k] = value
        self.count += 1
        if self.observer is not None:
            self.observer(t, {name: arr[k] for name, arr in self.signals.items()})

    def result(self, mode: str, step: float, controller: Controller, failure: str) -> SimulationResult:
        n = self.count
        return SimulationResult(
            time=self.time[:n].copy(),
            signals={name: arr[:n].copy() for name, arr in self.signals.items()},
            mode=mode,
            step=step,
            controller=repr(controller),
            stable=not failure,
            failure=failure,
            max_condition=self.max_condition,
            max_condition_time=self.max_condition_time,
            near_singular_samples=self.near_singular,
        )


def _reference(trajectory: Trajectory, t: float) -> Reference:
    sample = trajectory.evaluate(t)
    return Reference(sample.x, sample.x_dot, sample.x_ddot)


def _no_wrench(t: float) -> np.ndarray:
    return np.zeros(6)


def _check_divergence(t: float, x: np.ndarray, x_d: np.ndarray, limit: float) -> str:
    error = np.abs(x - x_d)
    if not np.isfinite(x).all():
        return f"state became non-finite at t = {t:.6g} s"
    if error.max() > limit:
        axis = int(np.argmax(error)) + 1
        return f"pose error {error.max():.3g} on axis {axis} exceeded the divergence limit {limit} at t = {t:.6g} s"
    return ""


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
        Sampled mode: ``"compiled"`` runs the whole loop in numba (:mod:`pus6.sim.compiled`, same
        results to rounding, many times faster) and raises :class:`~pus6.errors.InputError`
        naming what a run has that it does not support; ``"python"`` the loop here;
        ``"auto"`` (default) the compiled loop when it supports the run, else this one.

    Returns
    -------
    SimulationResult
    """
    duration = _positive("duration", duration)
    step = _positive("step", step)
    n_samples = int(round(duration / step))
    if abs(n_samples * step - duration) > 1e-9 * max(1.0, duration):
        raise InputError(f"duration {duration} s is not a whole number of steps of {step} s")
    if mode not in ("sampled", "continuous"):
        raise InputError(f"mode must be 'sampled' or 'continuous', got {mode!r}")
    if mode == "continuous" and controller.sampled_only:
        raise InputError(f"{controller!r} has only a sampled form: run it with mode = 'sampled'")
    disturbance = disturbance or _no_wrench
    ref0 = _reference(trajectory, 0.0)
    x = ref0.x_d.copy() if x0 is None else _vector6("x0", x0)
    x_dot = ref0.x_d_dot.copy() if x_dot0 is None else _vector6("x_dot0", x_dot0)
    if sensing is not None and not isinstance(sensing, SensingParameters):
        raise InputError(f"sensing must be a pus6.hardware.SensingParameters or None, got {type(sensing).__name__}")
    chain = None if sensing is None or sensing.ideal else sensing.build(plant, controller.model, step)
    if chain is not None:
        if mode != "sampled":
            raise InputError("sensing by encoders (ideal = false) needs mode = 'sampled': the controller samples them")
        chain.start(x_dot)
    if actuation is not None and mode != "sampled":
        raise InputError("actuation needs mode = 'sampled': the drives hold the sampled force command")
    drives = None if actuation is None else Drives(plant, actuation, step, substeps)
    recorder = _Recorder(n_samples + 1, observer, stop, measured=chain is not None, actuated=drives is not None)
    from .compiled import choose_loop, run_compiled
    from .compiled.native import kernels_name as native_kernels_name

    compiled = choose_loop(
        loop, plant, controller, step,
        {"continuous mode": mode != "sampled", "sensing": chain is not None, "actuation": drives is not None},
    )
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

            if compiled is None:
                result = python_loop()
            else:
                result = run_compiled(
                    compiled, trajectory, disturbance, x, x_dot, n_samples, step, int(substeps), divergence_limit,
                    progress, recorder, controller, python_loop,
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
        warnings.warn(
            f"{result.near_singular_samples} sample(s) beyond the warning threshold kappa > {plant.condition_warning:g} "
            f"of the condition number (worst {result.max_condition:.4g} at t = {result.max_condition_time:.6g} s)",
            NearSingularWarning,
            stacklevel=2,
        )
    return result


def _record(
    recorder: _Recorder,
    plant: Mechanism,
    controller: Controller,
    t: float,
    x: np.ndarray,
    x_dot: np.ndarray,
    ref: Reference,
    out: ControllerOutput,
    wrench: np.ndarray,
    drives: Drives | None = None,
    **measured: np.ndarray,
) -> None:
    recorder.note_condition(t, plant.conditioning(x))
    if drives is None:
        x_ddot = plant.forward_dynamics(x, x_dot, out.tau, wrench)
        dq = lumped_uncertainty(plant, controller.model, x, x_dot, x_ddot, wrench)
    else:  # the plant feels the drives' net force; dq holds what the controller must compensate
        applied, actuation_signals = drives.at_sample(x, x_dot, out.tau)
        x_ddot = plant.forward_dynamics(x, x_dot, applied, wrench)
        dq = x_ddot - controller.model.forward_dynamics(x, x_dot, out.tau)
        measured = {**measured, **actuation_signals}
    recorder.add(
        t,
        x=x,
        x_dot=x_dot,
        x_d=ref.x_d,
        x_d_dot=ref.x_d_dot,
        x_d_ddot=ref.x_d_ddot,
        d=plant.inverse_kinematics(x),
        tau=out.tau,
        dq_hat=out.dq_hat,
        dq=dq,
        wrench=wrench,
        s=out.s,
        **measured,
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
            failure = _check_divergence(t, x, controller.tracked_reference(t, state, ref).x_d, limit)
            if failure:
                break
            wrench = np.asarray(disturbance(t), dtype=float)
            if sensing is None:
                out, state = controller.sample(t, state, x, x_dot, ref, h)
                tracked = controller.tracked_reference(t, state, ref)  # a supervisor's stop after a trip
                _record(recorder, plant, controller, t, x, x_dot, tracked, out, wrench, drives)
            else:
                x_meas, x_dot_meas = sensing.measure(x)
                out, state = controller.sample(t, state, x_meas, x_dot_meas, ref, h)
                tracked = controller.tracked_reference(t, state, ref)
                _record(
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
                failure = _check_divergence(t, q, ref.x_d, limit)
                if failure:
                    break
                out = controller.output(t, c, q, q_dot, ref)
                _record(recorder, plant, controller, t, q, q_dot, ref, out, np.asarray(disturbance(t), dtype=float))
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
    from scipy.integrate import solve_ivp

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
