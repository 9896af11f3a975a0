"""The child in the loop in pus6's master: the F/T reading from the plant FMU to the controller FMU, the
child's signals recorded.

With ``[child]`` the plant FMU integrates platform, harness and child together and reads the F/T sensor
at every communication point, the controller FMU turns the reading into the assistance's reference
(both with ``child_scenario``, :mod:`pus6.fmi.parameters`). Before each controller step the master reads
the plant's child outputs and passes ``f_meas`` on; after it, it reads the assistance's state. After the
run it records :data:`~pus6.interaction.coupled.CHILD_SIGNALS`, adds the harness's wrench to the recorded
``wrench`` (under which the master takes ``dq``), and words an e-stop the interaction-force limit pressed as the
in-process loop words it (:class:`~pus6.interaction.limit.InteractionLimit`): the same bits and the same
event as the Python loop.
"""

from __future__ import annotations

import ctypes

import numpy as np

from ..interaction.limit import InteractionLimit
from ..safety import SupervisorEvent
from ..scenario import CoSimulationSetup
from ..sim.recording import SimulationResult
from ..tables import indexed_names
from .instance import FmuInstance

__all__ = ["CHILD_PLANT_OUTPUTS", "ChildIO"]

#: The plant FMU's outputs of the child, in the order the master reads them (6-vectors, then scalars).
CHILD_PLANT_OUTPUTS = ("y", "y_dot", "y_free", "f_int", "f_meas", "f_own")
_PLANT_SCALARS = ["child_phase", "robot_power", "own_power"]
#: The controller FMU's outputs of the assistance, in that order.
_CONTROLLER_OUTPUTS = ["assist_gain", "robot_phase", "robot_cadence"]
_F_MEAS = slice(24, 30)


class ChildIO:
    """The child's signals between the FMUs at every communication point, and recorded after the run.

    Parameters
    ----------
    setup : CoSimulationSetup
        The scenario's set-up with its child (``setup.child``).
    plant, controller : FmuInstance
        The plant and controller FMUs, initialised with ``child_scenario``.
    n : int
        Communication steps of the run.
    """

    def __init__(self, setup: CoSimulationSetup, plant: FmuInstance, controller: FmuInstance, n: int) -> None:
        self.setup, self.plant, self.controller = setup, plant, controller
        names = [name for output in CHILD_PLANT_OUTPUTS for name in indexed_names(output)] + _PLANT_SCALARS
        self._plant_refs, self._plant_got = plant.references(names), (ctypes.c_double * len(names))()
        self._f_meas, self._reading = controller.references(indexed_names("f_meas")), (ctypes.c_double * 6)()
        self._assist_refs = controller.references(_CONTROLLER_OUTPUTS)
        self._assist_got = (ctypes.c_double * len(_CONTROLLER_OUTPUTS))()
        #: Per communication point: the plant's child outputs, then the assistance's state.
        self.record = np.zeros((n + 1, len(names) + len(_CONTROLLER_OUTPUTS)))
        self._plant_width = len(names)

    def before_step(self, k: int) -> None:
        """Read the plant's child outputs at point ``k`` and set the controller's ``f_meas``."""
        self.plant.get(self._plant_refs, self._plant_got)
        self.record[k, : self._plant_width] = self._plant_got
        self._reading[:] = self._plant_got[_F_MEAS]
        self.controller.set(self._f_meas, self._reading)

    def after_step(self, k: int) -> None:
        """Read the assistance's state after the controller's step ``k``."""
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
