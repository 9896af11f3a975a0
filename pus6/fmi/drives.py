"""The drives of ``[actuation]`` in pus6's master: their state out of the plant FMU, their signals recorded.

The plant FMU runs the drive model (``drives = 1``, :func:`pus6.fmi.parameters.drive_parameters`). At every
communication point, once the forces are set, the master reads the drives' state from it (``drive_lag``,
``actuator_work``, ``friction_loss``); after the run it records the drives' signals at each sample
(:data:`pus6.hardware.actuation.ACTUATION_SIGNALS`) and the uncertainty the controller faced, from that
state and the plant's state, with the functions the in-process loop records them with
(:func:`pus6.hardware.actuation.at_sample`, :func:`pus6.hardware.actuation.sample_uncertainty`): the same
bits. (The plant FMU's own outputs ``tau_applied``, ``friction``, ``speed_limited``, ``d_dot`` and ``dq``
are these values too; the native one's differ in the last bits where numpy's ``J @ x_dot`` sums in
another order than the generated C.)
"""

from __future__ import annotations

import ctypes

import numpy as np

from ..hardware.actuation import ACTUATION_SIGNALS, DriveState, at_sample, sample_uncertainty
from ..scenario import CoSimulationSetup
from ..sim.recording import SimulationResult
from ..tables import indexed_names
from .instance import FmuInstance

__all__ = ["DRIVE_STATE_OUTPUTS", "DriveIO"]

#: The plant FMU's outputs holding the drives' state, in the order the master reads them.
DRIVE_STATE_OUTPUTS = ("drive_lag", "actuator_work", "friction_loss")


class DriveIO:
    """The drives' state read from the plant FMU at every communication point, and the signals recorded from it.

    Parameters
    ----------
    setup : CoSimulationSetup
        The scenario's set-up with its drives (``setup.actuation``), plant and controller model.
    plant : FmuInstance
        The plant FMU, initialised with ``drives = 1``.
    n : int
        Communication steps of the run.
    """

    def __init__(self, setup: CoSimulationSetup, plant: FmuInstance, n: int) -> None:
        self.setup, self.plant = setup, plant
        self._refs = plant.references([name for output in DRIVE_STATE_OUTPUTS for name in indexed_names(output)])
        self._got = (ctypes.c_double * 18)()
        #: Per communication point: the current loop's output, the drive work and the friction loss (N, J, J).
        self.record = np.zeros((n + 1, 18))

    def after_inputs(self, k: int) -> None:
        """Read the drives' state at communication point ``k``, once the plant's forces are set (before its
        first step the current loop delivers the saturated force)."""
        self.plant.get(self._refs, self._got)
        self.record[k] = self._got

    def finish(self, result: SimulationResult) -> None:
        """Add the drives' signals to ``result`` and replace its ``dq`` by the uncertainty the controller faced,
        drives included, at each recorded sample (as the in-process loop records them)."""
        setup, signals = self.setup, result.signals
        count = result.time.size
        recorded = {name: np.empty((count, 6)) for name in ACTUATION_SIGNALS}
        for k in range(count):
            x, x_dot, tau = signals["x"][k], signals["x_dot"][k], signals["tau"][k]
            lag, work, loss = np.split(self.record[k], 3)
            applied, values = at_sample(setup.plant, setup.actuation, x, x_dot, DriveState(lag, work, loss), tau)
            signals["dq"][k] = sample_uncertainty(setup.plant, setup.model, x, x_dot, applied, tau,
                                                  signals["wrench"][k])[1]
            for name, value in values.items():
                recorded[name][k] = value
        signals.update(recorded)
