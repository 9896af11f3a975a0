"""Co-simulation master on fmpy: scenario -> controller -> plant FMUs at a fixed step ``h``.

The three FMUs built by ``build_fmu.py`` (``Pus6Scenario``, ``Pus6Controller``,
``Pus6Plant``) are loaded as :class:`~pus6.fmi.instance.FmuInstance`, given the parameters of
a :class:`~pus6.scenario.Scenario` (:mod:`pus6.fmi.parameters`), and stepped with preallocated
value-reference and value arrays (no allocation per step on the FMI side). The run records into
a :class:`~pus6.sim.recording.Recorder`, as the in-process loops do, and gives the same
:class:`~pus6.sim.recording.SimulationResult`, so the same results folder, metrics and plots
follow. Trajectories the scenario FMU does not know (gait) are evaluated by the master itself
(:class:`ReferenceSource`); encoder feedback and the safety supervisor are passed to the
controller FMU by the master (:class:`HardwareIO`; docs/fmu.md, "What pus6's master passes"); the drives of
``[actuation]`` run in the plant FMU, whose state the master reads to record their signals
(:class:`~pus6.fmi.drives.DriveIO`).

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
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Literal

import numpy as np

from ..control import Controller, lumped_uncertainty
from ..errors import InputError
from ..interaction.sample import sample_times
from ..model.mechanism import Mechanism
from ..safety import Supervised, SupervisorEvent
from ..safety import kernels as safety_kernels
from ..scenario import CoSimulationSetup, Scenario
from ..sim.recording import Recorder, SimulationResult, check_divergence
from ..tables import indexed_names
from .child import BodyRoute, ChildIO, assistance_parameters, carries_child_scenario, takes_assistance
from .drives import DriveIO
from .fmi3 import check_one_fmi_version, open_fmu
from .instance import FMI2_WARNING, CoSimulationError, FmuInstance
from .parameters import setup_parameters

__all__ = ["cosimulate", "ReferenceSource", "HardwareIO", "DEFAULT_FMU_DIR", "FMU_FILES", "RECORD_COLUMNS", "Coupling"]

Coupling = Literal["gauss-seidel", "jacobi"]

#: Where ``build_fmu.py`` puts the FMUs by default (relative to the repository).
DEFAULT_FMU_DIR = Path(__file__).resolve().parents[2] / "build" / "fmu"
#: Role -> FMU file name.
FMU_FILES = {"plant": "Pus6Plant.fmu", "controller": "Pus6Controller.fmu", "scenario": "Pus6Scenario.fmu"}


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
        encoder readings), ``[supervisor]`` (:class:`HardwareIO`) and ``[actuation]`` (the plant FMU's drives,
        :class:`~pus6.fmi.drives.DriveIO`).
    step : float, optional
        Communication step ``h`` (s); default the scenario's step.
    duration : float, optional
        End time (s); default the scenario's duration.
    fmu_dir : str or Path, optional
        Folder holding the FMUs (FMI 2.0 or 3.0 co-simulation, one version); default ``build/fmu`` of the
        repository.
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
    extra = parameters or {}
    unknown = sorted(set(extra) - set(FMU_FILES))
    if unknown:
        raise InputError(f"parameters for unknown FMU role(s) {unknown}; the roles are {sorted(FMU_FILES)}")
    setup = (scenario if scenario.child is None else scenario.with_overrides(duration=end)).cosimulation_setup(h)
    values = {role: {**given, **extra.get(role, {})} for role, given in setup_parameters(setup).items()}
    if "case" not in values["scenario"] and extra.get("scenario"):
        raise InputError(f"scenario {setup.name!r} runs without the scenario FMU: no parameters for it")
    units: dict[str, FmuInstance | ReferenceSource] = {}
    try:
        body = _open_units(units, setup, values, Path(fmu_dir) if fmu_dir is not None else DEFAULT_FMU_DIR, n)
        supervised = isinstance(setup.controller, Supervised)
        child = None if setup.child is None else ChildIO(setup, units["plant"], units["controller"], n, body)
        hardware = (HardwareIO(setup, units["controller"], n)
                    if not setup.sensing.ideal or supervised or child is not None else None)
        drives = None if setup.actuation is None else DriveIO(setup, units["plant"], n)
        result = _master_loop(units, h, n, coupling, progress, divergence_limit, setup.controller, stop, hardware,
                              drives, child)
        if hardware is not None:
            hardware.finish(result, setup.controller)
        if child is not None:
            child.finish(result)
        if drives is not None:
            drives.finish(result)
        elif setup.plant.params != setup.model.params or child is not None:  # with the child: as recorded in-process
            _uncertainty_against_the_model(result, setup.plant, setup.model)
        return result
    finally:
        for unit in units.values():
            unit.close()


def _open_units(
    units: dict[str, FmuInstance | ReferenceSource],
    setup: CoSimulationSetup,
    values: Mapping[str, Mapping[str, float | int | str]],
    folder: Path,
    n: int,
) -> BodyRoute | None:
    """Load, parametrise and initialise the FMUs of ``folder`` into ``units`` by role (filled as
    they open, so that the caller closes those opened before a failure); the scenario role is a
    :class:`ReferenceSource` for a trajectory the scenario FMU does not know (no ``case``) over ``n`` steps. The FMUs are
    FMI 2.0 or FMI 3.0 builds, all of one version (:func:`~pus6.fmi.fmi3.check_one_fmi_version`). A child scenario's
    ``child_scenario`` goes to the FMUs that carry it; a plant that does not takes the child's body instead (the
    :class:`BodyRoute` returned, None otherwise), a controller that does not its assistance by parameters
    (:func:`~pus6.fmi.child.assistance_parameters`) or, in position mode, none."""
    check_one_fmi_version([folder / name for name in FMU_FILES.values()])
    body = None
    for role in ("scenario", "controller", "plant"):
        if role == "scenario" and "case" not in values[role]:
            units[role] = ReferenceSource(setup, n)
            continue
        unit = units[role] = open_fmu(folder / FMU_FILES[role], role)
        given = values[role]
        if "child_scenario" in given and not carries_child_scenario(unit):
            given = {k: v for k, v in given.items() if k != "child_scenario"}
            if role == "controller" and takes_assistance(unit, setup):
                given |= assistance_parameters(setup)
            if role == "plant":
                if "child_body" not in unit.variables:
                    raise InputError(f"scenario {setup.name!r} has the child in the loop, which the plant FMU in "
                                     f"{folder} does not carry (neither child_scenario nor child_body): rebuild it "
                                     "(build_fmu.py)")
                body = BodyRoute(setup, unit, n)
                given |= body.parameters()
        unit.set_parameters(given)
        unit.initialise(0.0)
    return body


def _uncertainty_against_the_model(result: SimulationResult, plant: Mechanism, model: Mechanism) -> None:
    """Replace ``result``'s ``dq`` by the lumped uncertainty (Eq. 31) against the controller's model.

    The plant FMU's ``dq`` output is taken against the plant's own parameters (it only knows the
    modelling error ``eps_*``); when the controller's model has other parameters (e.g. a payload it
    knows in part), and with the child in the loop (under the recorded wrench, the harness's in it), the master
    computes ``dq`` from the recorded state, forces and wrench as the in-process simulation does
    (:func:`pus6.control.lumped_uncertainty`).
    """
    x, x_dot, tau, wrench, dq = (result.signals[name] for name in ("x", "x_dot", "tau", "wrench", "dq"))
    for k in range(result.time.size):
        x_ddot = plant.forward_dynamics(x[k], x_dot[k], tau[k], wrench[k])
        dq[k] = lumped_uncertainty(plant, model, x[k], x_dot[k], x_ddot, wrench[k])


#: Where each recorded signal sits in a row of the master's record (first column of 6; the signals in the order
#: of a result). Each FMI call of the loop moves one run of columns: the plant state (d, x, x_dot), the
#: reference (x_d, x_d_dot, x_d_ddot, wrench), the controller's inputs (x, x_dot, x_d, x_d_dot, x_d_ddot: one
#: set), the plant inputs (wrench, tau), the controller outputs (tau, dq_hat, s) and dq.
RECORD_COLUMNS = {"x": 6, "x_dot": 12, "d": 0, "x_d": 18, "x_d_dot": 24, "x_d_ddot": 30, "wrench": 36, "tau": 42,
                  "dq_hat": 48, "s": 54, "dq": 60}
#: Values in a row of the record.
_ROW = 66
_ROW_BYTES = _ROW * 8
#: Steps between the master's divergence checks (it checks the recorded rows in blocks).
_CHECK_EVERY = 128


def _first_divergence(record: np.ndarray, start: int, stop: int, limit: float) -> int | None:
    """First row in ``record[start:stop]`` whose pose error exceeds ``limit`` (or is NaN), else None."""
    error = np.abs(record[start:stop, 6:12] - record[start:stop, 18:24]).max(axis=1)
    bad = np.flatnonzero(~(error <= limit))
    return start + int(bad[0]) if bad.size else None


def _signal_calls(units: Mapping[str, FmuInstance | ReferenceSource], at: Mapping[int, ctypes.c_void_p]) -> tuple:
    """The gets and sets of the loop, called without arguments (``raw.bound``): each moves one signal group
    between an FMU and the record's current row from column ``j`` on, at the address ``at[j]``."""
    plant, controller, scenario = units["plant"], units["controller"], units["scenario"]

    def call(unit: FmuInstance | ReferenceSource, name: str, names: list[str], column: int) -> Callable[[], int]:
        return unit.raw.bound(name, unit.references(names), len(names), at[column])

    return (
        call(plant, "get", indexed_names("d") + indexed_names("x") + indexed_names("x_dot"), 0),
        call(scenario, "get", indexed_names("x_d") + indexed_names("x_d_dot") + indexed_names("x_d_ddot")
             + indexed_names("wrench"), 18),
        call(controller, "set", indexed_names("x") + indexed_names("x_dot") + indexed_names("x_d")
             + indexed_names("x_d_dot") + indexed_names("x_d_ddot"), 6),
        call(controller, "get", indexed_names("tau") + indexed_names("dq_hat") + indexed_names("s"), 42),
        call(plant, "set", indexed_names("wrench") + indexed_names("tau"), 36),
        call(plant, "get", indexed_names("dq"), 60),
    )


def _master_loop(
    units: Mapping[str, FmuInstance | ReferenceSource],
    h: float,
    n: int,
    coupling: Coupling,
    progress: Callable[[float], None] | None,
    limit: float,
    controller_used: Controller,
    stop: Callable[[], bool] | None = None,
    hardware: HardwareIO | None = None,
    drives: DriveIO | None = None,
    child: ChildIO | None = None,
) -> SimulationResult:
    """The fixed-step loop: each FMU reads and writes the rows of the record in place.

    Per communication point ``t_k`` the FMUs write straight into row ``k`` of the record (plant
    state, reference, controller outputs, dq) and read their inputs from it: nine FMI calls, no
    copies and no allocation. The record's columns are the storage of a
    :class:`~pus6.sim.recording.Recorder`, which counts the rows recorded, answers the stop
    request as the in-process loops do and gives the result (``controller_used``: its ``repr``).
    The divergence test runs on blocks of recorded rows; the first diverged row ends the result
    exactly where a test at every step would have ended it. With ``hardware`` (encoders,
    supervisor) the master also sets ``d_meas`` and ``estop`` before each controller step and
    reads the measured pose and supervisor outputs after it; with ``drives`` it reads the plant's drive
    state once the forces are set.
    """
    plant, controller, scenario = units["plant"], units["controller"], units["scenario"]
    p, c, sc = plant.raw, controller.raw, scenario.raw
    pc, cc, scc = p.component, c.component, sc.component
    record = np.empty((n + 1, _ROW))
    recorder = Recorder(n + 1, stop=stop, storage={s: record[:, j : j + 6] for s, j in RECORD_COLUMNS.items()})
    recorder.time[:] = np.arange(n + 1) * h
    base = record.ctypes.data
    # Addresses in the current row: columns 0 (d, x, x_dot), 6 (the controller's inputs), 18 (reference), 36
    # (wrench, tau), 42 (controller outputs) and 60 (dq); moved to the next row at every step.
    at0, at6, at18, at36, at42, at60 = (ctypes.c_void_p() for _ in range(6))
    at = {0: at0, 6: at6, 18: at18, 36: at36, 42: at42, 60: at60}
    get_state, get_ref, set_c_inputs, get_c_out, set_inputs, get_dq = _signal_calls(units, at)
    held, fresh = np.zeros(6), np.empty(6)  # jacobi: the forces of the previous communication point
    failure = ""
    checked = read = 0  # rows checked for divergence, rows holding state and reference
    report_every = max(1, n // 100)
    try:
        for k in range(n + 1):
            failure = recorder.interrupted()
            if failure:
                break
            t = k * h
            row = base + k * _ROW_BYTES
            at0.value, at6.value, at18.value = row, row + 48, row + 144
            at36.value, at42.value, at60.value = row + 288, row + 336, row + 480
            if get_state() > FMI2_WARNING:
                plant.fail("fmi2GetReal")
            if get_ref() > FMI2_WARNING:
                scenario.fail("fmi2GetReal")
            read = k + 1
            if set_c_inputs() > FMI2_WARNING:
                controller.fail("fmi2SetReal")
            if hardware is not None:  # encoder readings and e-stop (HardwareIO)
                hardware.before_step(t, record[k])
            if child is not None:  # the F/T reading (ChildIO)
                child.before_step(k, record[k])
            if c.step(cc, t, h, 1) > FMI2_WARNING:
                failure = controller.failure_message(f"doStep at t = {t:.9g} s")
                break
            if get_c_out() > FMI2_WARNING:
                controller.fail("fmi2GetReal")
            if hardware is not None:
                hardware.after_step(k, record[k])
            if child is not None:
                child.after_step(k)
            if coupling == "jacobi":
                fresh[:] = record[k, 42:48]
                record[k, 42:48] = held
                held[:] = fresh
            if set_inputs() > FMI2_WARNING:
                plant.fail("fmi2SetReal")
            if drives is not None:
                drives.after_inputs(k)
            if get_dq() > FMI2_WARNING:
                plant.fail("fmi2GetReal")
            recorder.count = k + 1
            if k < n:
                if p.step(pc, t, h, 1) > FMI2_WARNING:
                    failure = plant.failure_message(f"doStep at t = {t:.9g} s")
                    break
                if sc.step(scc, t, h, 1) > FMI2_WARNING:
                    failure = scenario.failure_message(f"doStep at t = {t:.9g} s")
                    break
            if recorder.count - checked >= _CHECK_EVERY:
                if _first_divergence(record, checked, recorder.count, limit) is not None:
                    break
                checked = recorder.count
            if progress is not None and k % report_every == 0:
                progress(k / n)
    except CoSimulationError:  # a failed get or set: a divergence before it is the result to report
        if _first_divergence(record, checked, read, limit) is None:
            raise
    # Every row read is checked (a failed controller step has read row `count`, not recorded).
    diverged = _first_divergence(record, checked, read, limit) if read > checked else None
    if diverged is not None:
        recorder.count = diverged
        failure = check_divergence(diverged * h, record[diverged, 6:12], record[diverged, 18:24], limit)
    return recorder.result(f"fmu-{coupling}", h, controller_used, failure)


class ReferenceSource:
    """The scenario role played by the master itself, for trajectories the scenario FMU does not
    know (gait, files, ...): the scenario's trajectory and disturbance evaluated in Python at
    ``t_k = k h``, exactly where the in-process simulation evaluates them.

    It offers what :func:`_master_loop` uses of an :class:`~pus6.fmi.instance.FmuInstance`:
    ``raw.get`` (and the same bound, ``raw.bound("get", ...)``) writes the 24 values ``x_d, x_d_dot,
    x_d_ddot, wrench`` to the address given, ``raw.step`` moves to the next communication point.

    Parameters
    ----------
    setup : CoSimulationSetup
        The scenario's set-up (:meth:`Scenario.cosimulation_setup`): its trajectory, disturbance
        and communication step.
    n : int
        Communication steps of the run: with the child in the loop the trajectory (the normative gait's clock)
        is evaluated at all ``n + 1`` points at once, as the in-process loop evaluates it.
    """

    def __init__(self, setup: CoSimulationSetup, n: int) -> None:
        self.name = "scenario (pus6's trajectory, evaluated by the master)"
        self.messages: list[str] = []
        self._trajectory, self._disturbance, self._h = setup.trajectory, setup.disturbance, setup.step
        self._clock = None if setup.child is None else setup.trajectory.evaluate(sample_times(n, setup.step))
        self._k = 0
        self._values = np.empty(24)
        self.raw = self
        self.component = None

    def references(self, names: Sequence[str]) -> None:
        """No value references: :meth:`get` always writes the 24 reference values."""
        return None

    def get(self, component, refs, n, out: ctypes.c_void_p) -> int:
        """Write the reference and the wrench at the current communication point to ``out``."""
        t, k = self._k * self._h, self._k
        values = self._values
        if self._clock is None:
            sample = self._trajectory.evaluate(t)
            values[0:6], values[6:12], values[12:18] = sample.x, sample.x_dot, sample.x_ddot
        else:
            values[0:6], values[6:12], values[12:18] = self._clock.x[k], self._clock.x_dot[k], self._clock.x_ddot[k]
        values[18:24] = self._disturbance(t)
        ctypes.memmove(out.value, values.ctypes.data, 24 * 8)
        return 0

    def bound(self, name: str, refs: None, n: int, out: ctypes.c_void_p) -> Callable[[], int]:
        """:meth:`get` (``name``) called without arguments, writing to the address ``out`` holds then."""
        return partial(self.get, None, refs, n, out)

    def step(self, component, t: float, h: float, no_set_fmu_state_prior: int) -> int:
        """Move to the next communication point."""
        self._k += 1
        return 0

    def failure_message(self, what: str) -> str:
        """Message for a failed call."""
        return f"{self.name}: {what} failed"

    def fail(self, what: str) -> None:
        """Raise :class:`~pus6.fmi.instance.CoSimulationError` for a failed call."""
        raise CoSimulationError(self.failure_message(what))

    def close(self) -> None:
        """Nothing to free."""


#: The controller FMU's supervisor outputs (fmu_src/controller.py), in this order.
_SUPERVISOR_OUTPUTS = ["supervisor_state", "trip_reason", "trip_time", "trip_index", "trip_value"]
#: Controller outputs the master records with sensing or the supervisor, in this order.
_HARDWARE_OUTPUTS = [*indexed_names("x_meas"), *indexed_names("x_dot_meas"), *_SUPERVISOR_OUTPUTS]


class HardwareIO:
    """Encoder readings and the e-stop into the controller FMU, its measured pose and supervisor
    outputs out: the master's work for ``[sensing] ideal = false`` and ``[supervisor]``.

    The encoders are the library's (:class:`pus6.hardware.Encoders` on the scenario's plant, its
    resolution, noise, seed and faults), fed with the plant FMU's slider positions ``d``: the same readings,
    noise sequence included, as the in-process run. The e-stop input is 1 from the scenario's
    ``estop_time`` on (:meth:`pus6.safety.Supervised.estop_pressed`).

    Parameters
    ----------
    setup : CoSimulationSetup
        The scenario's set-up (:meth:`Scenario.cosimulation_setup`): its sensing, supervisor and plant.
    controller : FmuInstance
        The controller FMU, initialised with the parameters of :mod:`pus6.fmi.parameters`.
    n : int
        Communication steps of the run.
    """

    def __init__(self, setup: CoSimulationSetup, controller: FmuInstance, n: int) -> None:
        sensing, limits = setup.sensing, setup.supervisor
        self.controller = controller
        self.encoders = None if sensing.ideal else sensing.encoders(setup.plant, setup.step)
        self.supervised = limits is not None
        self.tracks = self.supervised or setup.child is not None  # the law may track another reference
        self.estop_time = None if limits is None else limits.estop_time
        self._d_meas, self._reading = controller.references(indexed_names("d_meas")), (ctypes.c_double * 6)()
        self._estop, self._pressed = controller.references(["estop"]), (ctypes.c_double * 1)()
        self._outputs = controller.references(_HARDWARE_OUTPUTS)
        self._got = (ctypes.c_double * len(_HARDWARE_OUTPUTS))()
        self._tracked = controller.references(
            indexed_names("x_d_used") + indexed_names("x_d_dot_used") + indexed_names("x_d_ddot_used")
        )
        self._tracked_values = (ctypes.c_double * 18)()
        #: Per communication point: x_meas, x_dot_meas and the supervisor outputs.
        self.record = np.zeros((n + 1, len(_HARDWARE_OUTPUTS)))
        #: Per communication point: the reference tracked, pose, rate and acceleration (a stop
        #: starts from the reference's state at its trip sample).
        self.tracked = np.zeros((n + 1, 18))
        self.step = setup.step

    def before_step(self, t: float, row: np.ndarray) -> None:
        """Set ``d_meas`` (the encoders reading ``row``'s slider positions) and the e-stop at ``t`` (s)."""
        if self.encoders is not None:
            self._reading[:] = self.encoders.read_positions(row[0:6]).tolist()
            self.controller.set(self._d_meas, self._reading)
        if self.supervised:
            self._pressed[0] = 1.0 if self.estop_time is not None and t >= self.estop_time - 1e-12 else 0.0
            self.controller.set(self._estop, self._pressed)

    def after_step(self, k: int, row: np.ndarray) -> None:
        """Record the controller's outputs of step ``k``; with the supervisor or the child, the reference it
        tracked replaces the reference in ``row`` (the stop after a trip, the assistance's reference, as recorded
        in-process)."""
        self.controller.get(self._outputs, self._got)
        self.record[k] = self._got
        if self.tracks:
            self.controller.get(self._tracked, self._tracked_values)
            row[18:36] = self._tracked_values
            self.tracked[k] = row[18:36]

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
        gives it in-process: the reason, time, index and value are the FMU's; the pose, rate and
        acceleration the stop starts from are those of the reference the law tracked at the trip
        sample (the stop's first sample is the reference's state), and the stop times follow from them."""
        reasons = self.record[:count, 13]
        tripped = np.flatnonzero(reasons > 0.5)
        if tripped.size == 0:
            return None
        row = self.record[tripped[0]]
        status = np.zeros(safety_kernels.STATUS_SIZE)
        status[safety_kernels.ST_TRIPPED] = 1.0
        status[[safety_kernels.ST_REASON, safety_kernels.ST_TIME, safety_kernels.ST_INDEX,
                safety_kernels.ST_VALUE]] = row[13:17]
        pose, rate, accel = np.split(self.tracked[tripped[0]], 3)
        status[safety_kernels.ST_POSE : safety_kernels.ST_POSE + 6] = pose
        status[safety_kernels.ST_RATE : safety_kernels.ST_RATE + 6] = rate
        status[safety_kernels.ST_ACCEL : safety_kernels.ST_ACCEL + 6] = accel
        limits = supervised.limits
        status[safety_kernels.ST_DURATION : safety_kernels.ST_DURATION + 6] = safety_kernels.stopping_time(
            rate, accel, limits.deceleration, limits.jerk_max)
        status[safety_kernels.ST_STEP] = self.step
        return supervised.event(np.concatenate((np.zeros(supervised.n_states - status.size), status)))
