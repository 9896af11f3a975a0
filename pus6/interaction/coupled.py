"""Platform and child integrated together: one RK4 step of the 24 coupled states (docs/assistance.md).

Between two samples the actuator forces ``tau`` and the external wrench are held; the harness force is
not: every RK4 stage evaluates it from that stage's poses and rates, so that platform, harness and child
exchange energy as one system. The platform's acceleration is :func:`pus6.model.dynamics.forward_dynamics`
under ``wrench + T(x)^-T phi`` (:mod:`.harness`), the child's ``M_c^-1 (f_own - phi)`` (:mod:`.child`)
with the child's wanted gait and strength at the stage's time (``t``, ``t + h/2``, ``t + h``); the step is
one compiled call (:func:`pus6.interaction.kernels.coupled_rk4`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ParameterError, SingularConfigurationError
from ..hardware import actuation_kernels as _drive_kernels
from ..hardware.actuation import NO_CALL_BUFFERS, Drives, DriveState, sample_target
from ..inputs.trajectories import Trajectory, TrajectorySample
from ..model.kinematics import STATUS_OK, state_status
from ..model.mechanism import EULER_TOLERANCE, TRANSMISSION_TOLERANCE, Mechanism
from ..validation import format_values
from .assistance import AssistanceParameters
from .child import ChildParameters
from .force_sensor import ForceSensorParameters
from .harness import HarnessParameters
from .kernels import coupled_drive_rk4, coupled_rk4, free_child_rk4, held_child_rk4

__all__ = ["ASSIST_FIELDS", "CHILD_SIGNALS", "ChildCoupling", "SubstepGait", "WantedGait", "coupled_drive_step",
           "coupled_step", "coupled_step_with", "free_child_step", "held_child_step", "BODY_ARRAYS", "check_body"]

#: The entries of the ``assist`` signal, in order, with their units.
ASSIST_FIELDS = {
    "gain": "assist-as-needed field gain g (-)",
    "child_phase": "the child's gait phase (cycles)",
    "robot_phase": "the robot's gait phase: its clock or the estimate with sync (cycles)",
    "robot_cadence": "the robot's cadence (cycles/s)",
    "robot_power": "power of the harness on the child (W)",
    "own_power": "power of the child's own effort (W)",
}
#: Recorded besides the platform's signals when the child is in the loop (each (N, 6)).
CHILD_SIGNALS: dict[str, str] = {
    "y": "the child's pelvis pose (m, rad)",
    "y_dot": "the child's pelvis rate (m/s, rad/s)",
    "y_free": "the same child's pelvis pose without robot or harness (m, rad)",
    "f_int": "interaction wrench on the child's pelvis at P, world frame (N, N m)",
    "f_meas": "the F/T sensor's reading: the harness's wrench on the platform at P, world frame (N, N m)",
    "f_own": "the child's own effort, generalised (N, N m)",
    "assist": ", ".join(f"{name}: {what}" for name, what in ASSIST_FIELDS.items()),
}


@dataclasses.dataclass(frozen=True)
class ChildCoupling:
    """Everything a run with the child in the loop adds to a run (``[child]`` and the tables beside it).

    Parameters
    ----------
    child : ChildParameters
    gait : pus6.inputs.trajectories.Trajectory
        The gait the child wants (``yw``), its own cadence and variability.
    harness : HarnessParameters
    sensor : ForceSensorParameters
    assistance : AssistanceParameters
    force_limit : float or None
        Interaction-force limit (N) on the magnitude of the F/T sensor's force: beyond it the safety
        supervisor stops the platform (reason ``interaction``); None: no limit.
    """

    child: ChildParameters
    gait: Trajectory
    harness: HarnessParameters = dataclasses.field(default_factory=HarnessParameters)
    sensor: ForceSensorParameters = dataclasses.field(default_factory=ForceSensorParameters)
    assistance: AssistanceParameters = dataclasses.field(default_factory=AssistanceParameters)
    force_limit: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.gait, Trajectory):
            raise ParameterError(f"the child's gait must be a pus6 Trajectory, got {type(self.gait).__name__}")
        if self.force_limit is not None and not self.force_limit > 0:
            raise ParameterError(f"interaction force_limit must be > 0 (N), got {self.force_limit!r}")

    def kernel_arguments(self) -> tuple[np.ndarray, ...]:
        """``(K_h, D_h, M_c diagonal, K_c, D_c, sag)``: the harness's and the child's arrays the coupled kernels
        take (:mod:`pus6.interaction.kernels`), each (6,)."""
        return (self.harness.k, self.harness.d, *self.child.kernel_arguments())


#: The arrays of :meth:`ChildCoupling.kernel_arguments` by name, in its order (the plant FMU's parameters of
#: ``child_body = 1``), each (6,), with what every element must be: ``"positive"`` (finite, > 0),
#: ``"non-negative"`` (finite, >= 0) or ``"finite"``. The native plant checks them by the C table generated from
#: this one (:mod:`pus6.codegen.headers`).
BODY_ARRAYS = {
    "harness_stiffness": "positive", "harness_damping": "non-negative", "child_mass": "positive",
    "child_stiffness": "positive", "child_damping": "positive", "child_sag": "finite",
}


def check_body(arrays: dict[str, np.ndarray]) -> tuple[np.ndarray, ...]:
    """The arrays of :data:`BODY_ARRAYS` from ``arrays`` (by name), in its order, each checked.

    Raises
    ------
    ParameterError
        Naming the first element that is not as :data:`BODY_ARRAYS` demands, and its value.
    """
    out = []
    for name, demand in BODY_ARRAYS.items():
        values = np.asarray(arrays[name], dtype=float).reshape(6)
        for i, value in enumerate(values):
            if not (math.isfinite(value) and (demand == "finite" or value > 0 or (demand == "non-negative"
                                                                                   and value == 0))):
                raise ParameterError(f"parameter {name}[{i + 1}] must be {demand} and finite, got {float(value)!r}")
        out.append(values.copy())
    return tuple(out)


@dataclasses.dataclass(frozen=True)
class WantedGait:
    """The child's wanted gait and strength at the sample times and half-way between them.

    ``samples`` holds the trajectory at ``j h / 2``, ``j = 0 .. 2N``; ``strength`` the strength there;
    ``stacked`` the same as one array (2N + 1, 3, 6) of pose, rate and acceleration.
    """

    samples: TrajectorySample
    strength: np.ndarray
    stacked: np.ndarray

    @classmethod
    def over(cls, coupling: ChildCoupling, n_samples: int, step: float) -> WantedGait:
        """Evaluated once for a run of ``n_samples`` steps of ``step`` (s)."""
        return cls.at(coupling, np.arange(2 * n_samples + 1) * (step / 2))

    @classmethod
    def at(cls, coupling: ChildCoupling, times: np.ndarray) -> WantedGait:
        """The gait and strength of ``coupling``'s child at ``times`` (s) (``samples`` and ``strength`` then
        hold those times, not the half samples)."""
        samples = coupling.gait.evaluate(times)
        stacked = np.ascontiguousarray(np.stack([samples.x, samples.x_dot, samples.x_ddot], axis=1))
        return cls(samples, coupling.child.strength_at(times), stacked)

    def stage(self, j: int) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """Strength and wanted pose, rate and acceleration at half-step ``j``."""
        s = self.samples
        return float(self.strength[j]), s.x[j], s.x_dot[j], s.x_ddot[j]

    def step(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The wanted gait (3, 3, 6) and the strength (3,) at ``t``, ``t + h/2`` and ``t + h`` of sample ``k``."""
        return self.stacked[2 * k : 2 * k + 3], self.strength[2 * k : 2 * k + 3]


class SubstepGait:
    """The child's wanted gait and strength on the drives' substep grid, for the samples of a run.

    With ``n`` RK4 substeps per sample of ``h`` (s), sample ``k`` needs the wanted gait at the global
    points ``g = 2 n k + j``, ``j = 0 .. 2n``, the times ``g h / (2 n)`` (for ``n = 1`` those of
    :class:`WantedGait`). The points are evaluated by the gait's own code in blocks of :attr:`BLOCK` samples,
    each point by exactly one block (block ``b`` holds ``g`` in ``[2 n b B, 2 n (b + 1) B)``, the last one
    the run's end point too), so that every reader (the Python loop one sample at a time, the compiled loop a
    chunk at a time) gets the same values to the bit. The latest blocks are kept.

    Parameters
    ----------
    coupling : ChildCoupling
        The child and its gait.
    n_samples : int
        Samples of the run (the last point is ``2 n n_samples``).
    step : float
        Sampling period ``h`` (s).
    """

    #: Samples per block.
    BLOCK = 500
    #: Blocks kept.
    KEPT = 4

    def __init__(self, coupling: ChildCoupling, n_samples: int, step: float) -> None:
        self.coupling, self.n_samples, self.step = coupling, int(n_samples), float(step)
        self._blocks: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}

    def span(self, n: int, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
        """The wanted pose, rate and acceleration (2 n (k1 - k0) + 1, 3, 6) and strength (2 n (k1 - k0) + 1,) of
        samples ``k0 .. k1 - 1`` (``0 <= k0 < k1 <= n_samples``) under ``n`` substeps: the points
        ``2 n k0 .. 2 n k1``."""
        per_block = 2 * n * self.BLOCK
        first, last = 2 * n * k0, 2 * n * k1
        pieces = []
        for b in range(first // per_block, last // per_block + 1):
            start = b * per_block
            wanted, strength = self._block(n, b)
            lo, hi = max(first, start) - start, min(last + 1, start + wanted.shape[0]) - start
            if hi > lo:
                pieces.append((wanted[lo:hi], strength[lo:hi]))
        if len(pieces) == 1:
            return pieces[0]
        return (np.ascontiguousarray(np.concatenate([p[0] for p in pieces])),
                np.concatenate([p[1] for p in pieces]))

    def _block(self, n: int, b: int) -> tuple[np.ndarray, np.ndarray]:
        """Block ``b`` of the points under ``n`` substeps (module docstring), evaluated once."""
        key = (n, b)
        if key not in self._blocks:
            per_block, end = 2 * n * self.BLOCK, 2 * n * self.n_samples
            points = np.arange(b * per_block, min((b + 1) * per_block, end + 1))
            block = WantedGait.at(self.coupling, points * (self.step / (2 * n)))
            if len(self._blocks) >= self.KEPT:
                del self._blocks[next(iter(self._blocks))]
            self._blocks[key] = (block.stacked, block.strength)
        return self._blocks[key]


def coupled_step(
    plant: Mechanism, coupling: ChildCoupling, wanted: WantedGait, k: int, x: np.ndarray, x_dot: np.ndarray,
    y: np.ndarray, y_dot: np.ndarray, tau: np.ndarray, wrench: np.ndarray, h: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Platform ``(x, x_dot)`` and child ``(y, y_dot)`` one RK4 step of ``h`` (s) on from sample ``k``
    (:func:`coupled_step_with` with ``coupling``'s harness and child and ``wanted``'s gait of the step)."""
    stages, strength = wanted.step(k)
    return coupled_step_with(plant, coupling.kernel_arguments(), stages, strength, x, x_dot, y, y_dot, tau, wrench, h)


def coupled_step_with(
    plant: Mechanism, body: tuple[np.ndarray, ...], stages: np.ndarray, strength: np.ndarray, x: np.ndarray,
    x_dot: np.ndarray, y: np.ndarray, y_dot: np.ndarray, tau: np.ndarray, wrench: np.ndarray, h: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Platform ``(x, x_dot)`` and child ``(y, y_dot)`` one RK4 step of ``h`` (s)
    (:func:`pus6.interaction.kernels.coupled_rk4`): ``body`` the harness's and the child's arrays
    (:meth:`ChildCoupling.kernel_arguments`), ``stages`` (3, 3, 6) the child's wanted pose, rate and acceleration
    at ``t``, ``t + h/2``, ``t + h``, ``strength`` (3,) there.

    Raises
    ------
    UnreachablePoseError, SingularConfigurationError
        If a stage met an unreachable or singular platform pose, or the end pose fails the checks of
        :meth:`pus6.Mechanism.integrate_held` (the message gives that pose).
    """
    kernel = plant.kernel_data()
    x_end, v_end, y_end, w_end = coupled_rk4(
        x, x_dot, y, y_dot, tau, wrench, stages, strength, float(h), kernel.packed, kernel.exact, kernel.scale, *body,
    )
    if np.isfinite(x_end).all() and np.isfinite(v_end).all() and state_status(
        x_end, kernel.packed, kernel.exact, TRANSMISSION_TOLERANCE, EULER_TOLERANCE
    ) == STATUS_OK:
        return x_end, v_end, y_end, w_end
    plant.inverse_kinematics(x_end)  # raises for an unreachable end pose, naming it
    plant.check_conditioning(x_end)
    raise SingularConfigurationError(
        f"the coupled dynamics failed between {format_values(x)} and {format_values(x_end)} (mass matrix or "
        "Jacobian singular)", pose=x_end, reason="mass",
    )


def coupled_drive_step(
    plant: Mechanism, coupling: ChildCoupling, drives: Drives, gait: SubstepGait, k: int, h: float, x: np.ndarray,
    x_dot: np.ndarray, y: np.ndarray, y_dot: np.ndarray, command: np.ndarray, wrench: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Platform ``(x, x_dot)`` under the drives and child ``(y, y_dot)`` one sample of ``h`` (s) on from sample
    ``k`` under the held ``command`` (N) and ``wrench`` (:func:`pus6.interaction.kernels.coupled_drive_rk4`),
    in as many RK4 substeps as the drives take at the sample's pose (or their fixed ``substeps``), the
    child's wanted gait at every stage from ``gait`` (the run's, of ``coupling``); ``drives.state`` is advanced
    with it.

    Raises
    ------
    EndStopError
        A slider reached an end stop at the end of a substep.
    UnreachablePoseError, SingularConfigurationError
        A stage met an unreachable or singular platform pose, or the end pose fails the checks of
        :meth:`pus6.Mechanism.integrate_held` (the message gives that pose).
    """
    actuation, state, kernel = drives.actuation, drives.state, plant.kernel_data()
    x, x_dot = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(x_dot, dtype=float)
    n = drives.substeps or int(_drive_kernels.pose_substeps(x, float(h), actuation.kernel_arguments(), kernel.packed,
                                                            kernel.exact, kernel.scale))
    wanted, strength = gait.span(n, k, k + 1)
    target = sample_target(plant, actuation, x, x_dot, command)
    x_end, v_end, y_end, w_end, work, loss, status, elapsed = coupled_drive_rk4(
        x, x_dot, y, y_dot, state.work, state.loss, state.lag, target, wrench, wanted, strength, float(h),
        actuation.kernel_arguments(), (actuation.stroke_min, actuation.stroke_max), kernel.packed, kernel.exact, kernel.scale,
        *coupling.kernel_arguments(), 0, NO_CALL_BUFFERS,
    )
    if status == _drive_kernels.STATUS_END_STOP:
        actuation.check_stroke(x_end, plant.inverse_kinematics(x_end), f" {elapsed * 1e3:.4g} ms after the sample")
    if status == _drive_kernels.STATUS_OK and state_status(
        x_end, kernel.packed, kernel.exact, TRANSMISSION_TOLERANCE, EULER_TOLERANCE
    ) == STATUS_OK:
        drives.state = DriveState(actuation.lagged(state.lag, target, h), work, loss)
        return x_end, v_end, y_end, w_end
    plant.inverse_kinematics(x_end)  # raises for an unreachable pose, naming it
    plant.check_conditioning(x_end)
    raise SingularConfigurationError(
        f"the coupled dynamics under the drives failed between {format_values(x)} and {format_values(x_end)} "
        "(mass matrix or Jacobian singular)", pose=x_end, reason="mass",
    )


def held_child_step(
    coupling: ChildCoupling, drives: Drives, wanted: WantedGait, k: int, x: np.ndarray, y: np.ndarray,
    y_dot: np.ndarray, command: np.ndarray, h: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One sample of ``h`` (s) from sample ``k`` while the drives' brakes hold the platform at rest at ``x``
    (:mod:`pus6.hardware.safe_stop`): the platform stays, the current loop follows ``command`` (N,
    :meth:`pus6.hardware.actuation.Drives.advance`) and the child takes one RK4 step against the held
    platform (:func:`pus6.interaction.kernels.held_child_rk4`)."""
    x_end, x_dot_end = drives.advance(x, np.zeros(6), command, np.zeros(6), h)
    stages, strength = wanted.step(k)
    y_end, w_end = held_child_rk4(x, y, y_dot, stages, strength, float(h), coupling.harness.k, coupling.harness.d,
                                  *coupling.child.kernel_arguments())
    return x_end, x_dot_end, y_end, w_end


def free_child_step(
    child: ChildParameters, wanted: WantedGait, k: int, y: np.ndarray, y_dot: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """The same child one RK4 step on without robot or harness (where its pelvis would be alone)."""
    stages, strength = wanted.step(k)
    return free_child_rk4(y, y_dot, stages, strength, float(h), *child.kernel_arguments())
