"""Co-simulation master on fmpy: scenario -> controller -> plant FMUs at a fixed step ``h``.

The three FMUs built by ``build_fmu.py`` (``Pus6Scenario``, ``Pus6Controller``,
``Pus6Plant``) are loaded with fmpy's :class:`~fmpy.fmi2.FMU2Slave`, given the parameters of
a :class:`~pus6.scenario.Scenario`, and stepped with preallocated value-reference and value
arrays (no allocation per step on the FMI side). The result is the same
:class:`~pus6.sim.simulation.SimulationResult` as the in-process simulator's, so the same
results folder, metrics and plots follow. Trajectories the scenario FMU does not know (gait)
are evaluated by the master itself; encoder feedback and the safety supervisor are passed to the
controller FMU by the master (:class:`HardwareIO`; docs/fmu.md, "What pus6's master passes").

Coupling schemes (``coupling=``):

* ``"gauss-seidel"`` (default): at each communication point ``t_k`` the controller reads
  the plant state and the reference at ``t_k`` and steps first; its forces are applied to the
  plant on ``[t_k, t_k + h)``. This is the data flow of the in-process sampled simulation,
  which it reproduces to round-off.
* ``"jacobi"``: every FMU steps from the outputs of the previous communication point, as
  fmpy's ``simulate_ssp`` and ecos's fixed-step algorithm do; the plant then sees the forces
  one step later (an extra delay of ``h``).

pythonfmu 0.7.0 runs every FMU inside this interpreter and may abort the process at exit
(a use-after-free in its ``finalizePythonInterpreter``); the ``pus6`` command therefore
leaves with ``os._exit`` after a co-simulation (see :mod:`pus6.cli`).
"""

from __future__ import annotations

import ctypes
import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Literal

import numpy as np

from ..control import Controller, lumped_uncertainty
from ..errors import InputError, Pus6Error
from ..hardware.sensing import Encoders
from ..safety import Supervised, SupervisorEvent
from ..safety import kernels as safety_kernels
from ..scenario import CONTROLLER_KINDS, Scenario
from ..sim.interrupt import interrupted_reason
from ..sim.simulation import SimulationResult, _check_divergence

__all__ = ["CoSimulationError", "FmuInstance", "cosimulate", "fmu_parameters", "DEFAULT_FMU_DIR", "FMU_FILES"]

Coupling = Literal["gauss-seidel", "jacobi"]

#: Where ``build_fmu.py`` puts the FMUs by default (relative to the repository).
DEFAULT_FMU_DIR = Path(__file__).resolve().parents[2] / "build" / "fmu"
#: Role -> FMU file name.
FMU_FILES = {"plant": "Pus6Plant.fmu", "controller": "Pus6Controller.fmu", "scenario": "Pus6Scenario.fmu"}
#: Controller kind -> value of the controller FMU's ``controller_kind`` parameter.
CONTROLLER_KIND_INDEX = {kind: i for i, kind in enumerate(CONTROLLER_KINDS)}
#: Built-in scenario -> value of the scenario FMU's ``case`` parameter.
SCENARIO_CASES = {"paper-case1": 1, "paper-case2": 2}


class CoSimulationError(Pus6Error, RuntimeError):
    """An FMU call failed; the message carries the FMU's own log lines."""


def _names(prefix: str) -> list[str]:
    return [f"{prefix}[{i}]" for i in range(1, 7)]


#: fmi2Warning: statuses above it are failures.
_WARNING = 1


_DO_STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)


class RawFunctions:
    """``fmi2GetReal``, ``fmi2SetReal`` and ``fmi2DoStep`` of one instance for the master's loop.

    ``get(component, refs, n, values)`` and ``set(...)`` take ctypes objects only
    (``component`` a ``c_void_p``, ``refs`` and ``values`` arrays or ``c_void_p`` addresses,
    ``n`` a ``c_size_t``) and convert nothing: the fastest call ctypes has (measured in
    ``benchmarks/bench_native_fmu.py``). ``step(component, t, h, 1)`` takes Python numbers.
    """

    __slots__ = ("component", "get", "set", "step")

    def __init__(self, component: int, dll: ctypes.CDLL) -> None:
        self.component = ctypes.c_void_p(component)
        library = ctypes.CDLL(dll._name, handle=dll._handle)  # the loaded library, without fmpy's signatures
        self.get, self.set = library.fmi2GetReal, library.fmi2SetReal
        self.get.restype = self.set.restype = ctypes.c_int
        self.step = _DO_STEP(ctypes.cast(dll.fmi2DoStep, ctypes.c_void_p).value)


class FmuInstance:
    """One FMU instance with a logger that keeps its messages, and fast real I/O.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    instance_name : str
        FMI instance name.
    """

    def __init__(self, path: str | Path, instance_name: str) -> None:
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import (
            FMU2Slave,
            calloc,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            free,
        )
        from fmpy.logging import addLoggerProxy

        path = Path(path)
        if not path.is_file():
            raise CoSimulationError(f"FMU not found: {path} (build the FMUs with `python build_fmu.py`)")
        self.name = instance_name
        self.messages: list[str] = []
        self.description = read_model_description(str(path))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self._unzipped = extract(str(path), unzipdir=tempfile.mkdtemp(prefix=f"pus6_{instance_name}_"))
        self._callbacks = fmi2CallbackFunctions()
        self._logger = fmi2CallbackLoggerTYPE(self._log)  # keep a reference for the FMU's lifetime
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self._callbacks))
        self.slave = FMU2Slave(
            guid=self.description.guid,
            unzipDirectory=self._unzipped,
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self._call("fmi2Instantiate", lambda: self.slave.instantiate(loggingOn=True, callbacks=self._callbacks))
        # The per-step calls go straight to the FMU's functions (fmpy set their ctypes signatures
        # when it bound them), without fmpy's per-call Python wrapper: a few µs per call.
        dll = self.slave.dll
        self._get_real, self._set_real, self._do_step = dll.fmi2GetReal, dll.fmi2SetReal, dll.fmi2DoStep
        #: The same three functions taking plain addresses (int) for the component, the value
        #: references and the values: the master's loop passes addresses into its record.
        self.raw = RawFunctions(self.slave.component, dll)

    def _log(self, env, instance, status, category, message) -> None:
        label = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"][status]
        self.messages.append(f"[{label}] {message.decode('utf-8', 'replace')}")

    def _call(self, what: str, action: Callable[[], object]) -> None:
        try:
            action()
        except Pus6Error:
            raise
        except Exception as exc:  # fmpy raises FMICallException for a status worse than warning
            errors = [m for m in self.messages if not m.startswith("[OK]")][-3:]
            detail = ("; FMU log: " + " | ".join(line.splitlines()[0] for line in errors)) if errors else ""
            raise CoSimulationError(f"{self.name}: {what} failed: {exc}{detail}") from None

    def references(self, names: Sequence[str]) -> ctypes.Array:
        """Value references of real variables as a ctypes array (for :meth:`get`/:meth:`set`)."""
        missing = [n for n in names if n not in self.variables]
        if missing:
            raise CoSimulationError(f"{self.name}: no variable(s) {', '.join(missing)}")
        return (ctypes.c_uint * len(names))(*(self.variables[n].valueReference for n in names))

    def set_parameters(self, values: dict[str, float | int]) -> None:
        """Set parameters by name (Real or Integer, by the variable's type)."""
        for name, value in values.items():
            variable = self.variables.get(name)
            if variable is None:
                raise CoSimulationError(f"{self.name}: no parameter {name!r}")
            if variable.type == "Integer":
                self._call(f"setInteger {name}", lambda: self.slave.setInteger([variable.valueReference], [int(value)]))
            else:
                self._call(f"setReal {name}", lambda: self.slave.setReal([variable.valueReference], [float(value)]))

    def initialise(self, start_time: float = 0.0) -> None:
        """setupExperiment, enter and exit initialisation mode."""
        self._call("fmi2SetupExperiment", lambda: self.slave.setupExperiment(startTime=start_time))
        self._call("fmi2EnterInitializationMode", self.slave.enterInitializationMode)
        self._call("fmi2ExitInitializationMode", self.slave.exitInitializationMode)

    def get(self, refs: ctypes.Array, out: ctypes.Array) -> None:
        """Read reals into the preallocated ``out``."""
        if self._get_real(self.slave.component, refs, len(refs), out) > _WARNING:
            self._fail("fmi2GetReal")

    def set(self, refs: ctypes.Array, values: ctypes.Array) -> None:
        """Write reals from the preallocated ``values``."""
        if self._set_real(self.slave.component, refs, len(refs), values) > _WARNING:
            self._fail("fmi2SetReal")

    def step(self, t: float, h: float) -> None:
        """``fmi2DoStep`` from ``t`` (s) by ``h`` (s)."""
        if self._do_step(self.slave.component, t, h, 1) > _WARNING:
            self._fail(f"doStep at t = {t:.9g} s")

    def _failure(self, what: str) -> str:
        """Message for a failed call, with the last messages of the FMU's log."""
        errors = [m for m in self.messages if not m.startswith("[OK]")][-3:]
        detail = ("; FMU log: " + " | ".join(line.splitlines()[0] for line in errors)) if errors else ""
        return f"{self.name}: {what} failed{detail}"

    def _fail(self, what: str) -> None:
        """Raise :class:`CoSimulationError` for a failed call (:meth:`_failure`)."""
        raise CoSimulationError(self._failure(what))

    def close(self) -> None:
        """Terminate and free the instance, and remove the unzipped files.

        The FMU's shared library stays loaded (no ``dlclose``): pythonfmu's library owns
        Python objects of this interpreter, and unloading it left objects that crashed the
        garbage collector later in the process.
        """
        try:
            self.slave.terminate()
            self.slave.fmi2FreeInstance(self.slave.component)
        except Exception:  # noqa: BLE001 - closing after a failure must not mask the failure
            pass
        shutil.rmtree(self._unzipped, ignore_errors=True)


def _vector_parameters(name: str, value: np.ndarray) -> dict[str, float]:
    value = np.asarray(value, dtype=float)
    if value.ndim == 0:
        return {name: float(value)}
    out = {}
    for index in np.ndindex(value.shape):
        out[f"{name}[{','.join(str(i + 1) for i in index)}]"] = float(value[index])
    return out


def _mechanism_parameters(params) -> dict[str, float]:
    out: dict[str, float] = {}
    for name, value in params.to_dict().items():
        out.update(_vector_parameters(name, value))
    return out


def fmu_parameters(scenario: Scenario, step: float) -> dict[str, dict[str, float | int]]:
    """Parameters of the three FMUs that reproduce ``scenario`` at communication step ``step``.

    Raises
    ------
    InputError
        If the scenario uses something the FMUs cannot express: ``[actuation]`` (the drives), or
        a supervisor stroke other than the model's. (A trajectory other than the paper cases
        gives no scenario parameters: :func:`cosimulate` then evaluates it itself.)
    """
    case = SCENARIO_CASES.get(scenario.name)
    if scenario.actuation is not None:
        raise InputError(
            f"scenario {scenario.name!r} has an [actuation] table: the drives (current loop, speed limiter, friction, "
            "end stops) are not in the FMUs; use the in-process simulator, or leave out [actuation] (ideal actuators)"
        )
    plant, model = scenario.plant(), scenario.model()
    x0, x_dot0 = scenario.initial_state
    ref = scenario.trajectory().evaluate(0.0)
    error = plant.model_error
    plant_values: dict[str, float | int] = {
        **_mechanism_parameters(plant.params),
        "eps_M": error.eps_M, "eps_C": error.eps_C, "eps_G": error.eps_G,
        **_vector_parameters("x0", ref.x if x0 is None else x0),
        **_vector_parameters("x_dot0", ref.x_dot if x_dot0 is None else x_dot0),
        "euler_rates": int(plant.euler_rates == "paper"),
    }
    kind = scenario.controller_kind
    controller_values: dict[str, float | int] = {
        **_mechanism_parameters(model.params),
        "controller_kind": CONTROLLER_KIND_INDEX[kind],
        "period": step,
        "euler_rates": int(model.euler_rates == "paper"),
    }
    prefix = _CONTROLLER_PREFIX[kind]
    for gain, value in scenario.gains(kind).items():
        controller_values.update(_vector_parameters(f"{prefix}_{gain}", np.broadcast_to(value, (6,))))
    if scenario.force_limit is not None:
        limit = np.broadcast_to(np.asarray(scenario.force_limit, dtype=float), (6,))
        controller_values.update(_vector_parameters("force_limit", np.where(np.isfinite(limit), limit, 0.0)))
    controller_values.update(_sensing_parameters(scenario) | _supervisor_parameters(scenario))
    return {"plant": plant_values, "controller": controller_values, "scenario": {} if case is None else {"case": case}}


def _sensing_parameters(scenario: Scenario) -> dict[str, float | int]:
    """Controller FMU parameters of ``[sensing]``: encoder feedback (the master passes ``d_meas``)."""
    sensing = scenario.sensing
    if sensing.ideal:
        return {}
    return {"feedback": 1, "delay_samples": sensing.delay_samples, "rate_cutoff": sensing.cutoff}


def _supervisor_parameters(scenario: Scenario) -> dict[str, float | int]:
    """Controller FMU parameters of ``[supervisor]``: ``supervisor = 1`` and its limits (an
    unbounded side of the workspace box as the FMU's -1e6 / 1e6)."""
    limits = scenario.supervisor_limits()
    if limits is None:
        return {}
    model = scenario.model().params
    if (limits.stroke_min, limits.stroke_max) != (model.stroke_min, model.stroke_max):
        raise InputError(
            f"scenario {scenario.name!r}: the supervisor's stroke [{limits.stroke_min:g}, {limits.stroke_max:g}] m "
            f"differs from the model's [{model.stroke_min:g}, {model.stroke_max:g}] m; the controller FMU supervises "
            "the stroke of its mechanism parameters (stroke_min, stroke_max): set those instead"
        )
    values: dict[str, float | int] = {"supervisor": 1}
    for name in ("pose_min", "pose_max"):
        bound = np.clip(getattr(limits, name), -_UNBOUNDED_POSE, _UNBOUNDED_POSE)
        values.update(_vector_parameters(f"supervisor_{name}", bound))
    for name in ("pose_margin", "rate_max", "force_max", "deceleration"):
        values.update(_vector_parameters(f"supervisor_{name}", getattr(limits, name)))
    values["supervisor_stroke_margin"] = limits.stroke_margin
    values["supervisor_condition_max"] = limits.condition_max
    return values


#: The controller FMU's workspace bound for "none" (m, rad; fmu_src/controller.py).
_UNBOUNDED_POSE = 1e6


#: Controller kind -> prefix of its gain parameters in the controller FMU (fmu_src/controller.py).
_CONTROLLER_PREFIX = {
    "digital-ade-nftsm": "digital", "ade-nftsm": "ade", "nftsm": "nftsm", "computed-torque": "pd", "smc": "smc",
}


def cosimulate(
    scenario: Scenario,
    step: float | None = None,
    duration: float | None = None,
    fmu_dir: str | Path | None = None,
    coupling: Coupling = "gauss-seidel",
    progress: Callable[[float], None] | None = None,
    divergence_limit: float = 0.1,
    stop: Callable[[], bool] | None = None,
    parameters: dict[str, dict[str, float | int]] | None = None,
) -> SimulationResult:
    """Run ``scenario`` through the three FMUs at communication step ``step``.

    Parameters
    ----------
    scenario : Scenario
        A paper case (``paper-case1`` or ``paper-case2``: the scenario FMU gives the reference)
        or any other trajectory (the master evaluates it, :class:`ReferenceSource`), with any
        controller kind, gains, modelling error, payload, ``[sensing]`` (the master passes the
        encoder readings) and ``[supervisor]`` (:class:`HardwareIO`); not ``[actuation]``.
    step : float, optional
        Communication step ``h`` (s); default the scenario's step.
    duration : float, optional
        End time (s); default the scenario's duration.
    fmu_dir : str or Path, optional
        Folder holding the FMUs; default ``build/fmu`` of the repository.
    coupling : {"gauss-seidel", "jacobi"}
        Master algorithm (module docstring).
    progress : callable, optional
        Called with the completed fraction (0..1) from time to time.
    divergence_limit : float
        Largest pose error (m or rad) before the run counts as diverged.
    stop : callable, optional
        Polled between communication steps, never during an FMU call (e.g. a
        :class:`pus6.sim.interrupt.StopRequest`); True ends the run with ``stable = False`` and
        ``failure = "interrupted at t = ... s"`` (the last sample recorded).
    parameters : dict, optional
        More FMU parameters by role (``"plant"``, ``"controller"``, ``"scenario"``) and name,
        set after those of the scenario, e.g. ``{"plant": {"max_step": 2.5e-4}}``.

    Returns
    -------
    SimulationResult
    """
    if coupling not in ("gauss-seidel", "jacobi"):
        raise InputError(f"coupling must be 'gauss-seidel' or 'jacobi', got {coupling!r}")
    h = float(scenario.step if step is None else step)
    end = float(scenario.duration if duration is None else duration)
    n = int(round(end / h))
    if not (h > 0 and n >= 1 and abs(n * h - end) <= 1e-9 * max(1.0, end)):
        raise InputError(f"duration {end} s must be a positive whole number of steps of {h} s")
    folder = Path(fmu_dir) if fmu_dir is not None else DEFAULT_FMU_DIR
    extra = parameters or {}
    unknown = sorted(set(extra) - set(FMU_FILES))
    if unknown:
        raise InputError(f"parameters for unknown FMU role(s) {unknown}; the roles are {sorted(FMU_FILES)}")
    parameters = {role: {**values, **extra.get(role, {})} for role, values in fmu_parameters(scenario, h).items()}
    units: dict[str, FmuInstance] = {}
    try:
        for role in ("scenario", "controller", "plant"):
            if role == "scenario" and "case" not in parameters[role]:  # a trajectory the scenario FMU lacks
                if extra.get(role):
                    raise InputError(f"scenario {scenario.name!r} runs without the scenario FMU: no parameters for it")
                units[role] = ReferenceSource(scenario, h)
                continue
            units[role] = FmuInstance(folder / FMU_FILES[role], role)
            units[role].set_parameters(parameters[role])
            units[role].initialise(0.0)
        controller = scenario.controller(step=h)
        hardware = None
        if not scenario.sensing.ideal or isinstance(controller, Supervised):
            hardware = HardwareIO(scenario, units["controller"], n)
        result = _master_loop(units, h, n, coupling, progress, divergence_limit, repr(controller), stop, hardware)
        if hardware is not None:
            hardware.finish(result, controller)
        plant, model = scenario.plant(), scenario.model()
        if plant.params != model.params:
            _uncertainty_against_the_model(result, plant, model)
        return result
    finally:
        for unit in units.values():
            unit.close()


def _uncertainty_against_the_model(result: SimulationResult, plant, model) -> None:
    """Replace ``result``'s ``dq`` by the lumped uncertainty (Eq. 31) against the controller's model.

    The plant FMU's ``dq`` output is taken against the plant's own parameters (it only knows the
    modelling error ``eps_*``); when the controller's model has other parameters (e.g. a payload it
    knows in part), the master computes ``dq`` from the recorded state, forces and wrench as the
    in-process simulation does (:func:`pus6.control.lumped_uncertainty`).
    """
    x, x_dot, tau, wrench, dq = (result.signals[name] for name in ("x", "x_dot", "tau", "wrench", "dq"))
    for k in range(result.time.size):
        x_ddot = plant.forward_dynamics(x[k], x_dot[k], tau[k], wrench[k])
        dq[k] = lumped_uncertainty(plant, model, x[k], x_dot[k], x_ddot, wrench[k])


#: Where each recorded signal sits in a row of the master's record: (first column, buffer, offset).
#: The buffers are the plant state (x, x_dot, d), the reference (x_d, x_d_dot, x_d_ddot,
#: wrench), the plant inputs (tau, wrench), the controller outputs (tau, dq_hat, s) and dq.
_RECORD = {"x": 0, "x_dot": 6, "d": 12, "x_d": 18, "x_d_dot": 24, "x_d_ddot": 30, "wrench": 36, "tau": 42,
           "dq_hat": 48, "s": 54, "dq": 60}


#: Steps between the master's divergence checks (it checks the recorded rows in blocks).
_CHECK_EVERY = 128
_ROW_BYTES = 66 * 8


def _first_divergence(record: np.ndarray, start: int, stop: int, limit: float) -> int | None:
    """First row in ``record[start:stop]`` whose pose error exceeds ``limit`` (or is NaN), else None."""
    error = np.abs(record[start:stop, 0:6] - record[start:stop, 18:24]).max(axis=1)
    bad = np.flatnonzero(~(error <= limit))
    return start + int(bad[0]) if bad.size else None


def _master_loop(
    units, h, n, coupling, progress, limit, controller_name, stop=None, hardware: HardwareIO | None = None
) -> SimulationResult:
    """The fixed-step loop: each FMU reads and writes the rows of ``record`` in place.

    Per communication point ``t_k`` the FMUs write straight into row ``k`` of the record (plant
    state, reference, controller outputs, dq) and read their inputs from it: ten FMI calls, no
    copies and no allocation. The divergence test runs on blocks of recorded rows; the first
    diverged row ends the result exactly where a test at every step would have ended it.
    With ``hardware`` (encoders, supervisor) the master also sets ``d_meas`` and ``estop`` before
    each controller step and reads the measured pose and supervisor outputs after it.
    """
    plant, controller, scenario = units["plant"], units["controller"], units["scenario"]
    refs = {
        "plant_state": plant.references(_names("x") + _names("x_dot") + _names("d")),  # -> columns 0:18
        "plant_inputs": plant.references(_names("wrench") + _names("tau")),  # <- columns 36:48
        "plant_dq": plant.references(_names("dq")),  # -> columns 60:66
        "reference": scenario.references(_names("x_d") + _names("x_d_dot") + _names("x_d_ddot") + _names("wrench")),
        "ctrl_state": controller.references(_names("x") + _names("x_dot")),  # <- columns 0:12
        "ctrl_reference": controller.references(_names("x_d") + _names("x_d_dot") + _names("x_d_ddot")),  # <- 18:36
        "ctrl_outputs": controller.references(_names("tau") + _names("dq_hat") + _names("s")),  # -> columns 42:60
    }
    p, c, sc = plant.raw, controller.raw, scenario.raw
    pc, cc, scc = p.component, c.component, sc.component
    r_state, r_inputs, r_dq, r_ref, r_c_state, r_c_ref, r_c_out = refs.values()
    n6, n12, n18, n24 = (ctypes.c_size_t(k) for k in (6, 12, 18, 24))
    record = np.empty((n + 1, 66))
    base = record.ctypes.data
    # Addresses in the current row: columns 0 (x, x_dot, d), 18 (reference), 36 (wrench, tau), 42 (controller
    # outputs) and 60 (dq); moved to the next row at every step.
    at0, at18, at36, at42, at60 = (ctypes.c_void_p() for _ in range(5))
    held, fresh = np.zeros(6), np.empty(6)  # jacobi: the forces of the previous communication point
    failure = ""
    count = checked = read = 0  # rows recorded, rows checked for divergence, rows holding state and reference
    report_every = max(1, n // 100)
    try:
        for k in range(n + 1):
            if stop is not None and stop():
                failure = interrupted_reason(float((count - 1) * h) if count else None)
                break
            t = k * h
            row = base + k * _ROW_BYTES
            at0.value, at18.value, at36.value, at42.value, at60.value = row, row + 144, row + 288, row + 336, row + 480
            if p.get(pc, r_state, n18, at0) > _WARNING:
                plant._fail("fmi2GetReal")
            if sc.get(scc, r_ref, n24, at18) > _WARNING:
                scenario._fail("fmi2GetReal")
            read = k + 1
            if c.set(cc, r_c_state, n12, at0) > _WARNING:
                controller._fail("fmi2SetReal")
            if c.set(cc, r_c_ref, n18, at18) > _WARNING:
                controller._fail("fmi2SetReal")
            if hardware is not None:  # encoder readings and e-stop (HardwareIO)
                hardware.before_step(t, record[k])
            if c.step(cc, t, h, 1) > _WARNING:
                failure = controller._failure(f"doStep at t = {t:.9g} s")
                count = k
                break
            if c.get(cc, r_c_out, n18, at42) > _WARNING:
                controller._fail("fmi2GetReal")
            if hardware is not None:
                hardware.after_step(k, record[k])
            if coupling == "jacobi":
                fresh[:] = record[k, 42:48]
                record[k, 42:48] = held
                held[:] = fresh
            if p.set(pc, r_inputs, n12, at36) > _WARNING:
                plant._fail("fmi2SetReal")
            if p.get(pc, r_dq, n6, at60) > _WARNING:
                plant._fail("fmi2GetReal")
            count = k + 1
            if k < n:
                if p.step(pc, t, h, 1) > _WARNING:
                    failure = plant._failure(f"doStep at t = {t:.9g} s")
                    break
                if sc.step(scc, t, h, 1) > _WARNING:
                    failure = scenario._failure(f"doStep at t = {t:.9g} s")
                    break
            if count - checked >= _CHECK_EVERY:
                diverged = _first_divergence(record, checked, count, limit)
                if diverged is not None:
                    break
                checked = count
            if progress is not None and k % report_every == 0:
                progress(k / n)
    except CoSimulationError:  # a failed get or set: a divergence before it is the result to report
        if _first_divergence(record, checked, read, limit) is None:
            raise
    # Every row read is checked (a failed controller step has read row `count`, not recorded).
    diverged = _first_divergence(record, checked, read, limit) if read > checked else None
    if diverged is not None:
        count = diverged
        failure = _check_divergence(diverged * h, record[diverged, 0:6], record[diverged, 18:24], limit)
    return SimulationResult(
        time=np.arange(count) * h,
        signals={name: record[:count, column : column + 6].copy() for name, column in _RECORD.items()},
        mode=f"fmu-{coupling}",
        step=h,
        controller=controller_name,
        stable=not failure,
        failure=failure,
    )


class ReferenceSource:
    """The scenario role played by the master itself, for trajectories the scenario FMU does not
    know (gait, files, ...): the scenario's trajectory and disturbance evaluated in Python at
    ``t_k = k h``, exactly where the in-process simulation evaluates them.

    It offers what :func:`_master_loop` uses of an :class:`FmuInstance`: ``raw.get`` writes the 24
    values ``x_d, x_d_dot, x_d_ddot, wrench`` to the address given, ``raw.step`` moves to the next
    communication point.
    """

    def __init__(self, scenario: Scenario, h: float) -> None:
        self.name = "scenario (pus6's trajectory, evaluated by the master)"
        self.messages: list[str] = []
        self._trajectory, self._disturbance, self._h = scenario.trajectory(), scenario.disturbance(), float(h)
        self._k = 0
        self._values = np.empty(24)
        self.raw = self
        self.component = None

    def references(self, names: Sequence[str]) -> None:
        """No value references: :meth:`get` always writes the 24 reference values."""
        return None

    def get(self, component, refs, n, out: ctypes.c_void_p) -> int:
        """Write the reference and the wrench at the current communication point to ``out``."""
        t = self._k * self._h
        sample = self._trajectory.evaluate(t)
        values = self._values
        values[0:6], values[6:12], values[12:18] = sample.x, sample.x_dot, sample.x_ddot
        values[18:24] = self._disturbance(t)
        ctypes.memmove(out.value, values.ctypes.data, 24 * 8)
        return 0

    def step(self, component, t: float, h: float, no_set_fmu_state_prior: int) -> int:
        """Move to the next communication point."""
        self._k += 1
        return 0

    def _failure(self, what: str) -> str:
        return f"{self.name}: {what} failed"

    def _fail(self, what: str) -> None:
        raise CoSimulationError(self._failure(what))

    def close(self) -> None:
        """Nothing to free."""


#: The controller FMU's supervisor outputs (fmu_src/controller.py), in this order.
_SUPERVISOR_OUTPUTS = ["supervisor_state", "trip_reason", "trip_time", "trip_index", "trip_value"]
#: Controller outputs the master records with sensing or the supervisor, in this order.
_HARDWARE_OUTPUTS = [*_names("x_meas"), *_names("x_dot_meas"), *_SUPERVISOR_OUTPUTS]


class HardwareIO:
    """Encoder readings and the e-stop into the controller FMU, its measured pose and supervisor
    outputs out: the master's work for ``[sensing] ideal = false`` and ``[supervisor]``.

    The encoders are the library's (:class:`pus6.hardware.Encoders` on the scenario's plant, its
    resolution, noise and seed), fed with the plant FMU's slider positions ``d``: the same readings,
    noise sequence included, as the in-process run. The e-stop input is 1 from the scenario's
    ``estop_time`` on (:meth:`pus6.safety.Supervised.estop_pressed`).

    Parameters
    ----------
    scenario : Scenario
    controller : FmuInstance
        The controller FMU, initialised with :func:`fmu_parameters`.
    n : int
        Communication steps of the run.
    """

    def __init__(self, scenario: Scenario, controller: FmuInstance, n: int) -> None:
        sensing, limits = scenario.sensing, scenario.supervisor_limits()
        self.controller = controller
        self.encoders = None if sensing.ideal else Encoders(
            scenario.plant(), sensing.resolution, sensing.noise_std, sensing.seed
        )
        self.supervised = limits is not None
        self.estop_time = None if limits is None else limits.estop_time
        self._d_meas, self._reading = controller.references(_names("d_meas")), (ctypes.c_double * 6)()
        self._estop, self._pressed = controller.references(["estop"]), (ctypes.c_double * 1)()
        self._outputs = controller.references(_HARDWARE_OUTPUTS)
        self._got = (ctypes.c_double * len(_HARDWARE_OUTPUTS))()
        self._tracked = controller.references(_names("x_d_used") + _names("x_d_dot_used") + _names("x_d_ddot_used"))
        self._tracked_values = (ctypes.c_double * 18)()
        #: Per communication point: x_meas, x_dot_meas and the supervisor outputs.
        self.record = np.zeros((n + 1, len(_HARDWARE_OUTPUTS)))

    def before_step(self, t: float, row: np.ndarray) -> None:
        """Set ``d_meas`` (the encoders reading ``row``'s slider positions) and the e-stop at ``t`` (s)."""
        if self.encoders is not None:
            self._reading[:] = self.encoders.read_positions(row[12:18]).tolist()
            self.controller.set(self._d_meas, self._reading)
        if self.supervised:
            self._pressed[0] = 1.0 if self.estop_time is not None and t >= self.estop_time - 1e-12 else 0.0
            self.controller.set(self._estop, self._pressed)

    def after_step(self, k: int, row: np.ndarray) -> None:
        """Record the controller's outputs of step ``k``; with the supervisor, the reference it
        tracked replaces the reference in ``row`` (the stop after a trip, as recorded in-process)."""
        self.controller.get(self._outputs, self._got)
        self.record[k] = self._got
        if self.supervised:
            self.controller.get(self._tracked, self._tracked_values)
            row[18:36] = self._tracked_values

    def finish(self, result: SimulationResult, supervised: Controller) -> None:
        """Add the measured signals and the supervisor's trip to ``result`` (``supervised``: the
        scenario's controller, a :class:`~pus6.safety.Supervised` when the scenario has one)."""
        count = result.time.size
        if self.encoders is not None:
            result.signals["x_meas"] = self.record[:count, 0:6].copy()
            result.signals["x_dot_meas"] = self.record[:count, 6:12].copy()
        if self.supervised:
            result.supervised, result.supervisor_event = True, self.event(supervised, count)

    def event(self, supervised: Supervised, count: int) -> SupervisorEvent | None:
        """The trip in the first ``count`` rows from the FMU's outputs, as :meth:`Supervised.event`
        gives it in-process: the reason, time, index and value are the FMU's; the pose and rate are
        those the law used at the trip sample, and the stop time follows from that rate."""
        reasons = self.record[:count, 13]
        tripped = np.flatnonzero(reasons > 0.5)
        if tripped.size == 0:
            return None
        row = self.record[tripped[0]]
        status = np.zeros(safety_kernels.STATUS_SIZE)
        status[safety_kernels.ST_TRIPPED] = 1.0
        status[[safety_kernels.ST_REASON, safety_kernels.ST_TIME, safety_kernels.ST_INDEX,
                safety_kernels.ST_VALUE]] = row[13:17]
        status[safety_kernels.ST_POSE : safety_kernels.ST_RATE] = row[0:6]
        status[safety_kernels.ST_RATE : safety_kernels.ST_FORCE] = row[6:12]
        status[safety_kernels.ST_DURATION] = safety_kernels.stopping_time(row[6:12], supervised.limits.deceleration)
        return supervised.event(np.concatenate((np.zeros(supervised.n_states - status.size), status)))
