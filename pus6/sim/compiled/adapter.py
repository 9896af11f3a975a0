"""Which runs the compiled loop supports, and their objects as the loop's plain arrays.

:func:`compiled_case` turns the plant, the controller, the encoder chain and the drives of a run
into a :class:`CompiledCase` (numpy arrays, flags and tuples of them, what
:func:`pus6.sim.compiled.loop.run_samples` takes), or says in one phrase why the run needs the
Python loop. Trajectories, disturbances and e-stop callables need no adapter: the runner
evaluates any of them at the sample times with their own Python code.

Supported: sampled mode with plant and model on the same Euler-rate map, and

* the controller of any kind of :data:`pus6.control.registry.CONTROLLER_KINDS` (its class
  exactly), optionally with a force limit (:class:`pus6.control.ForceLimited`), optionally under
  the safety supervisor (:class:`pus6.safety.Supervised`, every limit, the stop and the e-stop),
  as far as its kind's compiled arguments allow
  (:meth:`~pus6.control.registry.ControllerKind.compiled_arguments`): the digital ADE-NFTSM
  (:class:`pus6.control.DigitalAdeNftsm`) at its design period with any of its switches
  (``predict``, ``implicit_reaching``, ``implicit_estimate``), the zero-order hold of the
  continuous laws (:class:`~pus6.control.AdeNftsm`, :class:`~pus6.control.Nftsm`,
  :class:`~pus6.control.ComputedTorquePD`, :class:`~pus6.control.BoundaryLayerSmc` and any kind
  registered later). The loop calls the kind's sampled form (:mod:`pus6.control.sampled`) as a
  first-class function value: one compiled loop for every kind;
* ideal sensing or the encoder chain (:class:`pus6.hardware.Sensing`: quantisation, noise, delay,
  forward kinematics, the rate filter);
* ideal actuators or the drives (:class:`pus6.hardware.actuation.Drives`).

Every stage the run does not have is passed as inactive data of the same types, so that one
compiled specialisation of the loop serves every run.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from ..._jit import first_class
from ...control import Controller, ForceLimited
from ...control.digital import _axis_array
from ...control.registry import CONTROLLER_KINDS
from ...control.sampled import SAMPLE_SIGNATURE
from ...hardware.actuation import Actuation, Drives
from ...hardware.sensing import FK_ITERATIONS, FK_TOLERANCE, Sensing
from ...hardware.sensing_kernels import NO_FAULTS
from ...model.mechanism import EULER_TOLERANCE, TRANSMISSION_TOLERANCE, Mechanism
from ...safety import Supervised, SupervisorLimits
from ...safety.supervisor import kernel_limits

__all__ = ["CompiledCase", "compiled_case"]


@dataclasses.dataclass(frozen=True)
class CompiledCase:
    """A run's plant, controller, sensing and drives as the arguments of :func:`pus6.sim.compiled.loop.run_samples`.

    Attributes
    ----------
    plant, model : tuple of numpy.ndarray
        ``(packed parameters, [1 + eps_M, 1 + eps_C, 1 + eps_G])`` of the plant and of the
        controller's model.
    exact : bool
        The Euler-rate map (both).
    tolerances : numpy.ndarray, shape (10,)
        Pose-check tolerances, the plant's condition-number thresholds, stroke (m) and
        characteristic length (m), then the model's thresholds and length
        (:func:`~pus6.sim.compiled.loop.run_samples`).
    law : tuple of one function
        The controller kind's sampled form (:attr:`pus6.control.registry.ControllerKind.sample`),
        compiled as a first-class function of :data:`pus6.control.sampled.SAMPLE_SIGNATURE`.
    gains : numpy.ndarray, shape (n, 6)
        The law's gains, one per row (:meth:`pus6.control.registry.ControllerKind.compiled_arguments`).
    flag : int
        The law's switches (:mod:`pus6.control.sampled`: the digital law's bits; the ADE-NFTSM's
        adaptive estimate, 0 or 1).
    force_limit : numpy.ndarray, shape (6,)
        Force limit (N); ``inf`` without one.
    limited : bool
        Whether the controller has a force limit.
    initial_state : numpy.ndarray, shape (6,)
        The law's internal state at ``t = 0``; zeros for a law without one.
    n_states : int
        The length of the law's own state (6 or 0), the supervisor's status not included.
    sensing : tuple
        ``(active, delay, resolution, noisy, gain, h, tol, max_iter, faults)``: whether the controller
        sees the encoder chain, its delay (samples), resolution (m per count), whether it has noise, the
        rate filter's gain (-) and period (s), the forward kinematics' tolerance (m) and most Newton
        steps, and the encoders' faults (:attr:`pus6.hardware.sensing.Encoders.faults`).
    home : numpy.ndarray, shape (6,)
        Where the estimator's first forward kinematics starts: the model's home pose (m, rad).
    drives : tuple
        ``(active, arguments, stroke, substeps, stop, compensation)``: whether the drives act,
        :meth:`pus6.hardware.Actuation.kernel_arguments`, the end stops (m), the RK4 steps per
        sample of :func:`pus6.hardware.actuation_kernels.advance` (0: as many as each sample's pose needs),
        :meth:`pus6.hardware.Actuation.stop_arguments` (their own stop at a supervisor's trip,
        :mod:`pus6.hardware.safe_stop`) and their friction feed-forward's share
        (:attr:`pus6.hardware.Actuation.friction_compensation`).
    supervisor : tuple
        ``(active, limits, length)``: whether the safety supervisor runs,
        :func:`pus6.safety.supervisor.kernel_limits` and the model's characteristic length (m).
    """

    plant: tuple[np.ndarray, np.ndarray]
    model: tuple[np.ndarray, np.ndarray]
    exact: bool
    tolerances: np.ndarray
    law: tuple
    gains: np.ndarray
    flag: int
    force_limit: np.ndarray
    limited: bool
    initial_state: np.ndarray
    n_states: int
    sensing: tuple
    home: np.ndarray
    drives: tuple
    supervisor: tuple

    @property
    def supervised(self) -> bool:
        """Whether the controller runs under the safety supervisor."""
        return bool(self.supervisor[0])


def compiled_case(
    plant: Mechanism,
    controller: Controller,
    step: float,
    python_only: Mapping[str, bool] | None = None,
    sensing: Sensing | None = None,
    drives: Drives | None = None,
) -> CompiledCase | str:
    """The compiled form of a sampled run, or why it needs the Python loop.

    Parameters
    ----------
    plant : Mechanism
        The true plant.
    controller : Controller
        The controller.
    step : float
        The sampling period ``h`` (s).
    python_only : mapping of str to bool, optional
        Features of the run that only the Python loop has, by name (e.g. ``{"continuous mode": True}``);
        any that is True makes the run unsupported.
    sensing : Sensing, optional
        The run's encoder chain (started); None for ideal sensing.
    drives : Drives, optional
        The run's drives; None for ideal actuators.

    Returns
    -------
    CompiledCase or str
        The case, or a phrase naming what is not supported (e.g. ``"controller _OwnLaw ..."``).
    """
    active = [name for name, used in (python_only or {}).items() if used]
    if active:
        return ", ".join(active)
    supervised = type(controller) is Supervised
    outer = controller.inner if supervised else controller
    limited = type(outer) is ForceLimited
    inner = outer.inner if limited else outer
    law = _law(inner, step)
    if isinstance(law, str):
        return law
    model = controller.model
    if model.euler_rates != plant.euler_rates:
        return "plant and model with different Euler-rate maps"
    p, plant_kernel, model_kernel = plant.params, plant.kernel_data(), model.kernel_data()
    tolerances = np.array(
        [
            TRANSMISSION_TOLERANCE, EULER_TOLERANCE, plant.condition_warning, plant.condition_limit,
            p.stroke_min, p.stroke_max, plant_kernel.length, model.condition_warning, model.condition_limit,
            model_kernel.length,
        ],
        dtype=float,
    )
    return CompiledCase(
        plant=(plant_kernel.packed, plant_kernel.scale),
        model=(model_kernel.packed, model_kernel.scale),
        exact=bool(plant_kernel.exact),
        tolerances=tolerances,
        law=law[0],
        gains=law[1],
        flag=law[2],
        force_limit=np.array(_axis_array(outer.limit)) if limited else np.full(6, np.inf),  # writable: one specialisation
        limited=limited,
        initial_state=np.ascontiguousarray(inner.initial_state(), dtype=float) if inner.n_states else np.zeros(6),
        n_states=int(inner.n_states),
        sensing=_sensing_arguments(sensing),
        home=np.array(model.params.home_pose, dtype=float),
        drives=_drive_arguments(drives),
        supervisor=_supervisor_arguments(controller if supervised else None, model_kernel.length),
    )


def _law(controller: Controller, step: float) -> tuple[tuple, np.ndarray, int] | str:
    """``(law, gains, flag)`` of :func:`pus6.sim.compiled.loop.run_samples` for a controller (not
    wrapped) of a registered kind, or why it is not supported."""
    kind = CONTROLLER_KINDS.kind_of(controller)
    if kind is None:
        return f"controller {type(controller).__name__} (not one of pus6.control's controllers, possibly wrapped)"
    arguments = kind.compiled_arguments(controller, step)
    if isinstance(arguments, str):
        return arguments
    gains, flag = arguments
    return (first_class(kind.sample, SAMPLE_SIGNATURE),), gains, int(flag)


def _sensing_arguments(sensing: Sensing | None) -> tuple:
    """``CompiledCase.sensing`` of an encoder chain; of inactive data of the same types for None."""
    newton = float(FK_TOLERANCE), int(FK_ITERATIONS)
    if sensing is None:
        return False, 0, 0.0, False, 0.0, 1.0, *newton, NO_FAULTS
    encoders, estimator = sensing.encoders, sensing.estimator
    stuck, stuck_sample, jump, jump_sample, step = encoders.faults
    return (
        True, int(estimator.delay_samples), float(encoders.resolution), encoders.noise_std > 0.0,
        float(estimator.gain), float(estimator.h), *newton,
        (int(stuck), int(stuck_sample), int(jump), int(jump_sample), float(step)),
    )


def _drive_arguments(drives: Drives | None) -> tuple:
    """``CompiledCase.drives`` of the drives; of ideal actuators (inactive, the same types) for None."""
    actuation = Actuation() if drives is None else drives.actuation
    substeps = 1 if drives is None else int(drives.substeps)
    stroke = (actuation.stroke_min, actuation.stroke_max)
    return (drives is not None, actuation.kernel_arguments(), stroke, substeps, actuation.stop_arguments(),
            actuation.friction_compensation)


def _supervisor_arguments(controller: Supervised | None, length: float) -> tuple:
    """``CompiledCase.supervisor`` of a supervised controller; inactive (the same types) for None."""
    limits = SupervisorLimits() if controller is None else controller.limits
    return controller is not None, kernel_limits(limits), float(length)
