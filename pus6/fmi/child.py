"""The child in the loop in pus6's master: the F/T reading from the plant FMU to the controller FMU, the
child's signals recorded.

With ``[child]`` the plant FMU integrates platform, harness and child together and reads the F/T sensor
at every communication point, the controller FMU turns the reading into the assistance's reference
(both with ``child_scenario``, :mod:`pus6.fmi.parameters`). Before each controller step the master reads
the plant's child outputs and passes ``f_meas`` on; after it, it reads the assistance's state. A plant FMU
without ``child_scenario`` (the native kind) takes the child's body by parameters instead (``child_body = 1``,
:class:`BodyRoute`): the master then sets the child's wanted gait of each step as the plant's inputs and
reads the F/T sensor, the child alone and the powers itself from the plant's ``x``, ``x_dot``, ``y``, ``y_dot``
(:mod:`pus6.interaction.sample`), with the functions the plant FMU with ``child_scenario`` calls. After the
run it records :data:`~pus6.interaction.coupled.CHILD_SIGNALS`, adds the harness's wrench to the recorded
``wrench`` (under which the master takes ``dq``), and words an e-stop the interaction-force limit pressed as the
in-process loop words it (:class:`~pus6.interaction.limit.InteractionLimit`): the same bits and the same
event as the Python loop.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from ..errors import InputError
from ..interaction import Assistance, ForceSensor
from ..interaction.assistance import FMU_RULES, FORCE_SOURCES
from ..interaction.assistance_kernels import MODE_CODES
from ..interaction.coupled import BODY_ARRAYS, WantedGait, free_child_step
from ..interaction.limit import InteractionLimit
from ..interaction.phase import SYNC_ROWS, template_weights
from ..interaction.sample import child_effort, child_phase, harness_reading, sample_times
from ..safety import Supervised, SupervisorEvent
from ..scenario import CoSimulationSetup
from ..sim.recording import SimulationResult
from ..tables import indexed_names, matrix_names
from .instance import FmuInstance

__all__ = ["CHILD_PLANT_OUTPUTS", "BodyRoute", "ChildIO", "assistance_parameters", "carries_child_scenario",
           "takes_assistance"]

#: The plant FMU's outputs of the child, in the order the master reads them (6-vectors, then scalars).
CHILD_PLANT_OUTPUTS = ("y", "y_dot", "y_free", "f_int", "f_meas", "f_own")
_PLANT_SCALARS = ["child_phase", "robot_power", "own_power"]
#: The controller FMU's outputs of the assistance, in that order.
_CONTROLLER_OUTPUTS = ["assist_gain", "robot_phase", "robot_cadence"]
_F_MEAS = slice(24, 30)
#: The plant's inputs of the child's wanted gait (``child_body = 1``), each (3, 6): stage rows, axis columns.
_WANTED_INPUTS = ("child_wanted_pose", "child_wanted_rate", "child_wanted_acceleration")


def carries_child_scenario(unit: FmuInstance) -> bool:
    """Whether the plant or controller FMU takes the child as ``child_scenario`` (the pythonfmu kind): else the
    plant takes the child's body by ``child_body`` (:class:`BodyRoute`) and the controller its assistance by
    ``assistance_*`` parameters (:func:`assistance_parameters`) or, in position mode without sync, none
    (:class:`_PositionMode`)."""
    return "child_scenario" in unit.variables


def _wanted_names() -> list[str]:
    return [n for name in _WANTED_INPUTS for n in matrix_names(name, 3)] + indexed_names("child_strength", 3)


def _wanted_values(wanted: WantedGait, k: int) -> np.ndarray:
    """The plant's child inputs of step ``k`` in the order of :func:`_wanted_names`."""
    stages, strength = wanted.step(k)
    return np.concatenate([stages[:, q, :].ravel() for q in range(3)] + [strength])


class ChildIO:
    """The child's signals between the FMUs at every communication point, and recorded after the run.

    Parameters
    ----------
    setup : CoSimulationSetup
        The scenario's set-up with its child (``setup.child``).
    plant, controller : FmuInstance
        The plant and controller FMUs, initialised with ``child_scenario`` (or the plant with ``body``'s
        parameters, the controller without it).
    n : int
        Communication steps of the run.
    """

    def __init__(self, setup: CoSimulationSetup, plant: FmuInstance, controller: FmuInstance, n: int,
                 body: BodyRoute | None = None) -> None:
        self.setup, self.plant, self.controller, self.body = setup, plant, controller, body
        names = [name for output in CHILD_PLANT_OUTPUTS for name in indexed_names(output)] + _PLANT_SCALARS
        if body is None:
            self._plant_refs, self._plant_got = plant.references(names), (ctypes.c_double * len(names))()
        self._reading = (ctypes.c_double * 6)()
        self.position = self.estop = None
        if not carries_child_scenario(controller):
            self.estop = _InteractionEstop.of(setup, controller)
            if not takes_assistance(controller, setup):
                self.position = _PositionMode(setup)
        if self.position is None:
            self._f_meas = controller.references(indexed_names("f_meas"))
            self._assist_refs = controller.references(_CONTROLLER_OUTPUTS)
            self._assist_got = (ctypes.c_double * len(_CONTROLLER_OUTPUTS))()
        #: Per communication point: the plant's child outputs, then the assistance's state.
        self.record = np.zeros((n + 1, len(names) + len(_CONTROLLER_OUTPUTS)))
        self._plant_width = len(names)

    def before_step(self, k: int, row: np.ndarray) -> None:
        """Read the plant's child outputs at point ``k`` (or, by ``child_body``, compute them from the plant's
        state in the master's record ``row`` and set the plant's wanted gait of step ``k``) and set the
        controller's ``f_meas``."""
        if self.body is None:
            self.plant.get(self._plant_refs, self._plant_got)
            self.record[k, : self._plant_width] = self._plant_got
        else:
            self.record[k, : self._plant_width] = self.body.point(k, row[6:12], row[12:18])
        if self.estop is not None:
            self.estop.before_step(k * self.setup.step, self.record[k, _F_MEAS])
        if self.position is not None:
            self.position.before_step(k * self.setup.step)
            return
        self._reading[:] = self.record[k, _F_MEAS]
        self.controller.set(self._f_meas, self._reading)

    def after_step(self, k: int) -> None:
        """Read the assistance's state after the controller's step ``k``."""
        if self.position is not None:
            self.record[k, self._plant_width :] = self.position.state()
            return
        self.controller.get(self._assist_refs, self._assist_got)
        self.record[k, self._plant_width :] = self._assist_got

    def finish(self, result: SimulationResult) -> None:
        """Add the child's signals to ``result`` and the harness's wrench to its ``wrench`` (the master then takes
        ``dq`` under it, as :func:`pus6.sim.recording.record_sample`); the trip worded."""
        count, signals = result.time.size, result.signals
        record = self.record[:count]
        for i, name in enumerate(CHILD_PLANT_OUTPUTS):
            signals[name] = record[:, 6 * i : 6 * i + 6].copy()
        gain, phase, cadence = (record[:, self._plant_width + i] for i in range(3))
        child_phase, robot_power, own_power = (record[:, 36 + i] for i in range(3))
        signals["assist"] = np.column_stack([gain, child_phase, phase, cadence, robot_power, own_power])
        signals["wrench"] += -signals["f_int"]  # the harness's wrench on the platform
        if result.supervisor_event is not None:
            result.supervisor_event = self.explain(result.supervisor_event, result.time, signals["f_meas"])

    def explain(self, event: SupervisorEvent, time: np.ndarray, f_meas: np.ndarray) -> SupervisorEvent:
        """``event`` worded as an ``interaction`` trip where the interaction-force limit pressed the e-stop
        (the limit noting each recorded reading, as the controller FMU's did)."""
        limit = self.setup.child.force_limit
        if limit is None:
            return event
        interaction = InteractionLimit(limit)
        for t, reading in zip(time, f_meas):
            interaction.note(float(t), float(np.linalg.norm(reading[:3])))
        return interaction.explain(event)


class BodyRoute:
    """The child's side of a run whose plant FMU has the child's body by ``child_body`` (module docstring): the
    wanted gait set as the plant's inputs, the F/T sensor, the child alone, its effort and phase computed here.
    Made before the plant is initialised, which needs :meth:`parameters`; ``n``: the run's steps."""

    def __init__(self, setup: CoSimulationSetup, plant: FmuInstance, n: int) -> None:
        self.coupling, self.h, self.n, self.plant = setup.child, setup.step, n, plant
        self.exact = setup.plant.kernel_data().exact
        self.wanted = WantedGait.over(self.coupling, n, self.h)
        self.sensor = ForceSensor(self.coupling.sensor, self.h)
        self.phase = child_phase(self.coupling, sample_times(n, self.h))
        self.y_free, self.y_free_dot = self.wanted.samples.x[0].copy(), self.wanted.samples.x_dot[0].copy()
        self._state_refs, self._state = plant.references(indexed_names("y") + indexed_names("y_dot")), \
            (ctypes.c_double * 12)()
        self._wanted_refs, self._wanted = plant.references(_wanted_names()), (ctypes.c_double * 57)()

    def parameters(self) -> dict[str, float | int]:
        """The plant FMU's ``child_body`` parameters of the child and its inputs of the first step (in
        initialisation the child starts at their first row), by name."""
        values: dict[str, float | int] = {"child_body": 1}
        for name, array in zip(BODY_ARRAYS, self.coupling.kernel_arguments()):
            values |= dict(zip(indexed_names(name), map(float, array)))
        return values | dict(zip(_wanted_names(), map(float, _wanted_values(self.wanted, 0))))

    def point(self, k: int, x: np.ndarray, x_dot: np.ndarray) -> np.ndarray:
        """The child's outputs at point ``k`` (as the plant FMU with ``child_scenario`` gives them, in the
        order of :data:`CHILD_PLANT_OUTPUTS` and the scalars) with the platform at ``(x, x_dot)``; the plant's
        wanted gait of step ``k`` set and the child alone advanced by it."""
        self.plant.get(self._state_refs, self._state)
        y, y_dot = np.array(self._state[:6]), np.array(self._state[6:])
        phi, harness_wrench, reading = harness_reading(self.coupling, self.sensor, self.exact, np.array(x),
                                                       np.array(x_dot), y, y_dot)
        own, robot_power, own_power = child_effort(self.coupling, self.wanted, k, y, y_dot, phi)
        phase = math.nan if self.phase is None else float(self.phase[k])
        out = np.concatenate([y, y_dot, self.y_free, -harness_wrench, reading, own, [phase, robot_power, own_power]])
        if k < self.n:
            self._wanted[:] = _wanted_values(self.wanted, k)
            self.plant.set(self._wanted_refs, self._wanted)
            self.y_free, self.y_free_dot = free_child_step(self.coupling.child, self.wanted, k, self.y_free,
                                                           self.y_free_dot, self.h)
        return out


def takes_assistance(controller: FmuInstance, setup: CoSimulationSetup) -> bool:
    """Whether the master gives a controller FMU without ``child_scenario`` the assistance of ``setup``'s child by
    its ``assistance_*`` parameters (:func:`assistance_parameters`): a mode other than position, or ``sync``.

    Raises
    ------
    InputError
        For an assistance the controller does not carry (an FMU built before it had ``assistance_mode`` or
        ``assistance_sync``).
    """
    assistance = setup.child.assistance
    needs = [name for name, wanted in (("assistance_mode", assistance.mode != "position"),
                                       ("assistance_sync", assistance.sync)) if wanted]
    missing = [name for name in needs if name not in controller.variables]
    if missing:
        what = f"[assistance] mode = {assistance.mode!r}{', sync = true' if assistance.sync else ''}"
        raise InputError(f"scenario {setup.name!r}: {what} needs a controller FMU with {' and '.join(missing)}, which "
                         f"{controller.name} has not: rebuild it (build_fmu.py), or run it in-process (pus6 run)")
    return bool(needs)


def assistance_parameters(setup: CoSimulationSetup) -> dict[str, float | int]:
    """The controller FMU's ``assistance_*`` parameters of ``setup``'s child by name: its ``[assistance]``, the
    normative gait's stride time and the harness's stiffness and, with ``sync``, the normative gait's mean, cycle
    (zero rows after its own up to :data:`~pus6.interaction.phase.SYNC_ROWS`), ramp-in and the phase estimator's
    weights, as :class:`~pus6.interaction.Assistance` takes them in-process.

    Raises
    ------
    InputError
        With ``sync``, for a normative gait of more harmonics than the FMUs carry.
    """
    assistance, gait = setup.child.assistance, setup.trajectory
    values: dict[str, float | int] = {"assistance_mode": MODE_CODES[assistance.mode],
                                      "assistance_force_source": FORCE_SOURCES.index(assistance.force_source),
                                      "assistance_sync": int(assistance.sync)}
    run = {"stride_time": float(gait.stride_time), "harness_stiffness": setup.child.harness.stiffness}
    if assistance.sync:
        rows = gait.cycle.shape[0]
        if rows > SYNC_ROWS:
            raise InputError(f"scenario {setup.name!r}: its normative gait has {rows - 1} harmonics, the controller "
                             f"FMUs' sync carries {SYNC_ROWS - 1}")
        cycle = np.zeros((SYNC_ROWS, 6), dtype=complex)
        cycle[:rows] = gait.cycle
        run |= {"gait_mean": gait.mean, "cycle_real": cycle.real, "cycle_imag": cycle.imag,
                "ramp_duration": gait.ramp_duration, "sync_weights": template_weights(gait.cycle)}
    for rule in FMU_RULES:
        value, name = run.get(rule.field, getattr(assistance, rule.field, None)), f"assistance_{rule.field}"
        if value is None:
            continue  # a sync field without sync: the FMU's start value
        if rule.axes:
            names = matrix_names(name, rule.rows) if rule.rows > 1 else indexed_names(name)
            values |= dict(zip(names, map(float, np.ravel(value))))
        else:
            values[name] = float(value)
    return values


class _InteractionEstop:
    """The interaction-force limit of a controller FMU without ``child_scenario``, pressed by the master: the
    controller's ``estop`` input set once the F/T reading's force is beyond the limit
    (:class:`~pus6.interaction.limit.InteractionLimit`, as the pythonfmu controller's supervisor presses it)."""

    def __init__(self, setup: CoSimulationSetup, controller: FmuInstance) -> None:
        if not isinstance(setup.controller, Supervised):
            raise InputError(f"scenario {setup.name!r}: interaction_force_max without [supervisor] needs the "
                             "supervisor, whose e-stop it presses (add [supervisor])")
        self.limit, self.controller = InteractionLimit(setup.child.force_limit), controller
        self._estop, self._pressed = controller.references(["estop"]), (ctypes.c_double * 1)(1.0)

    @classmethod
    def of(cls, setup: CoSimulationSetup, controller: FmuInstance) -> _InteractionEstop | None:
        """The limit of ``setup``'s child, or None without one."""
        return None if setup.child.force_limit is None else cls(setup, controller)

    def before_step(self, t: float, reading: np.ndarray) -> None:
        """Note the F/T ``reading`` at sample time ``t`` (s); press the e-stop (after the master's own e-stop input
        was set) once its force is beyond the limit."""
        self.limit.note(t, float(np.linalg.norm(reading[:3])))
        if self.limit(t):
            self.controller.set(self._estop, self._pressed)


class _PositionMode:
    """The child's side of a run in position mode whose controller FMU has no ``child_scenario`` (the native kind):
    the normative gait replayed on its clock (the controller's reference inputs). The master keeps the
    assistance's state (:class:`~pus6.interaction.Assistance`: its gain, the robot's phase and cadence, as the
    pythonfmu controller reports them)."""

    def __init__(self, setup: CoSimulationSetup) -> None:
        child = setup.child
        self.assistance = Assistance(child.assistance, setup.trajectory, np.asarray(child.harness.stiffness),
                                     setup.step, setup.x0, np.zeros(6))

    def before_step(self, t: float) -> None:
        """The assistance at sample time ``t`` (s): the robot's phase."""
        self.assistance.normative(t, None, None)

    def state(self) -> list[float]:
        """Gain, robot's phase and cadence after the sample, in the order of the controller outputs."""
        return [self.assistance.gain, *self.assistance.phase]
