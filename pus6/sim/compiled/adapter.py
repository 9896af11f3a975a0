"""Which runs the compiled loop supports, and their objects as the loop's plain arrays.

:func:`compiled_case` turns the plant and the controller of a run into a :class:`CompiledCase`
(numpy arrays and flags, what :func:`pus6.sim.compiled.loop.run_samples` takes), or says in one
phrase why the run needs the Python loop. Trajectories and disturbances need no adapter: the
runner evaluates any of them at the sample times with their own Python code.

Supported: sampled mode with plant and model on the same Euler-rate map, and the controller of
any kind of :data:`pus6.control.registry.CONTROLLER_KINDS` (its class exactly), optionally with a
force limit (:class:`pus6.control.ForceLimited`), as far as its kind's compiled arguments allow
(:meth:`~pus6.control.registry.ControllerKind.compiled_arguments`): the digital ADE-NFTSM
(:class:`pus6.control.DigitalAdeNftsm`) with its one-step-ahead equivalent control and implicit
reaching law (the design of :meth:`~pus6.control.DigitalAdeNftsmParameters.for_period`;
``implicit_estimate`` either way), sampled at its design period; the zero-order hold of the
continuous laws (:class:`~pus6.control.AdeNftsm`, :class:`~pus6.control.Nftsm`,
:class:`~pus6.control.ComputedTorquePD`, :class:`~pus6.control.BoundaryLayerSmc` and any kind
registered later). The loop calls the kind's sampled form (:mod:`pus6.control.sampled`) as a
first-class function value: one compiled loop for every kind.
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
from ...model.mechanism import EULER_TOLERANCE, TRANSMISSION_TOLERANCE, Mechanism

__all__ = ["CompiledCase", "compiled_case"]


@dataclasses.dataclass(frozen=True)
class CompiledCase:
    """A run's plant and controller as the arguments of :func:`pus6.sim.compiled.loop.run_samples`.

    Attributes
    ----------
    plant, model : tuple of numpy.ndarray
        ``(packed parameters, [1 + eps_M, 1 + eps_C, 1 + eps_G])`` of the plant and of the
        controller's model.
    exact : bool
        The Euler-rate map (both).
    tolerances : numpy.ndarray, shape (7,)
        Pose-check tolerances, condition-number thresholds, stroke (m) and characteristic
        length (m) of the plant (:func:`~pus6.sim.compiled.loop.run_samples`).
    law : tuple of one function
        The controller kind's sampled form (:attr:`pus6.control.registry.ControllerKind.sample`),
        compiled as a first-class function of :data:`pus6.control.sampled.SAMPLE_SIGNATURE`.
    gains : numpy.ndarray, shape (n, 6)
        The law's gains, one per row (:meth:`pus6.control.registry.ControllerKind.compiled_arguments`).
    flag : bool
        The law's switch (the digital law's ``implicit_estimate``; the ADE-NFTSM's adaptive estimate).
    force_limit : numpy.ndarray, shape (6,)
        Force limit (N); ``inf`` without one.
    limited : bool
        Whether the controller has a force limit.
    initial_state : numpy.ndarray, shape (6,)
        The controller's internal state at ``t = 0``; zeros for a controller without one.
    n_states : int
        The length of the controller's own state (6 or 0).
    """

    plant: tuple[np.ndarray, np.ndarray]
    model: tuple[np.ndarray, np.ndarray]
    exact: bool
    tolerances: np.ndarray
    law: tuple
    gains: np.ndarray
    flag: bool
    force_limit: np.ndarray
    limited: bool
    initial_state: np.ndarray
    n_states: int


def compiled_case(
    plant: Mechanism, controller: Controller, step: float, python_only: Mapping[str, bool] | None = None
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
        Features of the run that only the Python loop has, by name (e.g. ``{"sensing": True}``);
        any that is True makes the run unsupported.

    Returns
    -------
    CompiledCase or str
        The case, or a phrase naming what is not supported (e.g. ``"controller Supervised"``).
    """
    active = [name for name, used in (python_only or {}).items() if used]
    if active:
        return ", ".join(active)
    limited = type(controller) is ForceLimited
    inner = controller.inner if limited else controller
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
            p.stroke_min, p.stroke_max, plant_kernel.length,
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
        force_limit=_axis_array(controller.limit) if limited else np.full(6, np.inf),
        limited=limited,
        initial_state=np.ascontiguousarray(controller.initial_state(), dtype=float) if inner.n_states else np.zeros(6),
        n_states=int(inner.n_states),
    )


def _law(controller: Controller, step: float) -> tuple[tuple, np.ndarray, bool] | str:
    """``(law, gains, flag)`` of :func:`pus6.sim.compiled.loop.run_samples` for a controller (not
    wrapped) of a registered kind, or why it is not supported."""
    kind = CONTROLLER_KINDS.kind_of(controller)
    if kind is None:
        return f"controller {type(controller).__name__} (not one of pus6.control's controllers, possibly wrapped)"
    arguments = kind.compiled_arguments(controller, step)
    if isinstance(arguments, str):
        return arguments
    gains, flag = arguments
    return (first_class(kind.sample, SAMPLE_SIGNATURE),), gains, bool(flag)
