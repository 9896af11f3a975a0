"""One run with the child in the loop: its objects, built once, and the state carried from sample to sample.

Both loops of such a run, the Python loop (:mod:`pus6.sim.child_loop`) and the compiled loop
(:mod:`pus6.sim.compiled.child_runner`), take a :class:`ChildRun` and a :class:`ChildState`; the compiled
loop hands a sample over to the Python loop with the state at its start, the run's objects (F/T sensor,
assistance, encoder chain) put where it left them.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..control import Controller
from ..errors import InputError
from ..hardware.actuation import Drives
from ..hardware.sensing import Sensing
from ..inputs.trajectories import Trajectory, TrajectorySample
from ..interaction import Assistance, ChildCoupling, ForceSensor
from ..interaction.coupled import SubstepGait, WantedGait
from ..interaction.limit import InteractionLimit
from ..interaction.sample import child_phase, sample_times
from ..model.mechanism import Mechanism
from ..safety import Supervised
from .recording import Disturbance, Progress, Recorder, SimulationResult

__all__ = ["ChildRun", "ChildState"]


def _supervised(controller: Controller, coupling: ChildCoupling) -> tuple[Controller, InteractionLimit | None]:
    """The controller with the interaction-force limit among its supervisor's e-stops."""
    if coupling.force_limit is None:
        return controller, None
    if not isinstance(controller, Supervised):
        raise InputError("an interaction force_limit needs the safety supervisor ([supervisor] in a scenario)")
    limit = InteractionLimit(coupling.force_limit, controller.estop)
    return Supervised(controller.inner, controller.limits, limit), limit


@dataclasses.dataclass(frozen=True)
class ChildRun:
    """A run's objects (:func:`pus6.sim.simulation.simulate`'s sampled loop with ``child``).

    Attributes
    ----------
    controller : Controller
        The run's controller with the interaction-force limit among its supervisor's e-stops.
    interaction : InteractionLimit or None
        That limit (None without ``coupling.force_limit``).
    wanted : WantedGait
        The child's wanted gait and strength over the run.
    clock : TrajectorySample
        The normative gait at the sample times ``k h`` (its clock).
    child_phase : numpy.ndarray or None
        The child's gait phase (cycles) at the sample times, None where its gait has none.
    sensor, assistance
        The F/T sensor and the assistance, with their state.
    drives : Drives or None
        The drives, with their state (None: ideal actuators).
    substep_gait : SubstepGait or None
        With drives, the child's wanted gait on their substep grid (None without).
    """

    plant: Mechanism
    controller: Controller
    interaction: InteractionLimit | None
    coupling: ChildCoupling
    disturbance: Disturbance
    sensing: Sensing | None
    recorder: Recorder
    wanted: WantedGait
    clock: TrajectorySample
    child_phase: np.ndarray | None
    sensor: ForceSensor
    assistance: Assistance
    n_samples: int
    h: float
    limit: float
    progress: Progress | None
    drives: Drives | None = None
    substep_gait: SubstepGait | None = None

    @classmethod
    def build(
        cls, plant: Mechanism, controller: Controller, trajectory: Trajectory, disturbance: Disturbance,
        x: np.ndarray, x_dot: np.ndarray, n_samples: int, h: float, limit: float, progress: Progress | None,
        recorder: Recorder, sensing: Sensing | None, coupling: ChildCoupling, drives: Drives | None = None,
    ) -> ChildRun:
        """The run's objects from ``t = 0`` with the platform at ``(x, x_dot)``; arguments as
        :func:`pus6.sim.simulation.simulate`'s sampled loop (``limit``: the divergence limit, m or rad)."""
        controller, interaction = _supervised(controller, coupling)
        times = sample_times(n_samples, h)
        return cls(
            plant, controller, interaction, coupling, disturbance, sensing, recorder,
            WantedGait.over(coupling, n_samples, h), trajectory.evaluate(times),
            child_phase(coupling, times),
            ForceSensor(coupling.sensor, h),
            Assistance(coupling.assistance, trajectory, np.asarray(coupling.harness.stiffness), h, x, x_dot),
            n_samples, h, limit, progress, drives, None if drives is None else SubstepGait(coupling, n_samples, h),
        )

    def result(self, failure: str, state: np.ndarray) -> SimulationResult:
        """The run's result after the samples recorded, ``failure`` (``""`` if none) and the controller's
        ``state`` at the end (a supervisor's trip worded as an ``interaction`` trip where the limit pressed it)."""
        result = self.recorder.result("sampled", self.h, self.controller, failure)
        if isinstance(self.controller, Supervised):
            event = self.controller.event(state)
            result.supervised = True
            result.supervisor_event = event if self.interaction is None else self.interaction.explain(event)
        return result


@dataclasses.dataclass(frozen=True)
class ChildState:
    """The state at the start of a sample: platform ``x``, ``x_dot`` (m, rad; m/s, rad/s), child ``y``,
    ``y_dot`` and the child without robot ``y_free``, ``y_free_dot``, the controller's ``state`` and the
    inner law's disturbance estimate ``dq_hat`` of the previous sample (zeros at ``t = 0``)."""

    x: np.ndarray
    x_dot: np.ndarray
    y: np.ndarray
    y_dot: np.ndarray
    y_free: np.ndarray
    y_free_dot: np.ndarray
    controller: np.ndarray
    dq_hat: np.ndarray

    @classmethod
    def start(cls, run: ChildRun, x: np.ndarray, x_dot: np.ndarray) -> ChildState:
        """At ``t = 0``: the platform at ``(x, x_dot)``, the child (with and without robot) at its wanted gait."""
        y, y_dot = run.wanted.samples.x[0].copy(), run.wanted.samples.x_dot[0].copy()
        return cls(x, x_dot, y, y_dot, y.copy(), y_dot.copy(), run.controller.initial_state(), np.zeros(6))
