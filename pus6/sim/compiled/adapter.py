"""Which runs the compiled loop supports, and their objects as the loop's plain arrays.

:func:`compiled_case` turns the plant and the controller of a run into a :class:`CompiledCase`
(numpy arrays and flags, what :func:`pus6.sim.compiled.loop.run_samples` takes), or says in one
phrase why the run needs the Python loop. Trajectories and disturbances need no adapter: the
runner evaluates any of them at the sample times with their own Python code.

Supported: sampled mode with plant and model on the same Euler-rate map, and these controllers,
each optionally with a force limit (:class:`pus6.control.ForceLimited`):

* the digital ADE-NFTSM (:class:`pus6.control.DigitalAdeNftsm`) with its one-step-ahead
  equivalent control and implicit reaching law (the design of
  :meth:`~pus6.control.DigitalAdeNftsmParameters.for_period`; ``implicit_estimate`` either
  way), sampled at its design period;
* the zero-order hold of the continuous laws: :class:`~pus6.control.AdeNftsm`,
  :class:`~pus6.control.Nftsm`, :class:`~pus6.control.ComputedTorquePD` and
  :class:`~pus6.control.BoundaryLayerSmc`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from ...control import (
    AdeNftsm,
    BoundaryLayerSmc,
    ComputedTorquePD,
    Controller,
    DigitalAdeNftsm,
    ForceLimited,
    Nftsm,
)
from ...control.digital import _axis_array
from ...control.nftsm import _NO_ADAPTATION
from ...model.mechanism import EULER_TOLERANCE, TRANSMISSION_TOLERANCE, Mechanism
from .loop import COMPUTED_TORQUE, DIGITAL, NFTSM, SMC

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
    law : int
        The control law (:data:`pus6.sim.compiled.loop.DIGITAL` ...).
    gains : tuple of nine numpy.ndarray, shape (6,)
        The law's gains (:func:`pus6.sim.compiled.loop.run_samples`).
    flag : bool
        The digital law's ``implicit_estimate``; the NFTSM law's adaptive estimate (ADE-NFTSM).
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
    law: int
    gains: tuple[np.ndarray, ...]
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
    p = plant.params
    tolerances = np.array(
        [
            TRANSMISSION_TOLERANCE, EULER_TOLERANCE, plant.condition_warning, plant.condition_limit,
            p.stroke_min, p.stroke_max, plant._length,
        ],
        dtype=float,
    )
    return CompiledCase(
        plant=(plant._packed, plant._scale),
        model=(model._packed, model._scale),
        exact=bool(plant._exact),
        tolerances=tolerances,
        law=law[0],
        gains=tuple(_axis_array(v) for v in law[1]) + tuple(np.zeros(6) for _ in range(9 - len(law[1]))),
        flag=law[2],
        force_limit=_axis_array(controller.limit) if limited else np.full(6, np.inf),
        limited=limited,
        initial_state=np.ascontiguousarray(controller.initial_state(), dtype=float) if inner.n_states else np.zeros(6),
        n_states=int(inner.n_states),
    )


def _law(controller: Controller, step: float) -> tuple[int, tuple, bool] | str:
    """``(law, gains, flag)`` of :func:`pus6.sim.compiled.loop.run_samples` for a controller (not
    wrapped), or why it is not supported."""
    kind = type(controller)
    if kind is DigitalAdeNftsm:
        params = controller.params
        for switch in ("predict", "implicit_reaching"):
            if not getattr(params, switch):
                return f"DigitalAdeNftsm with {switch}=False"
        if not math.isclose(float(step), params.period, rel_tol=1e-9, abs_tol=0.0):
            return f"a step {step:g} s other than the controller's design period {params.period:g} s"
        return DIGITAL, _nftsm_gains(params.gains, params.gains.k2), bool(params.implicit_estimate)
    if kind is AdeNftsm:
        return NFTSM, _nftsm_gains(controller.params, controller.params.k2), True
    if kind is Nftsm:
        return NFTSM, _nftsm_gains(controller.params, _NO_ADAPTATION), False
    if kind is ComputedTorquePD:
        return COMPUTED_TORQUE, (controller.params.kp, controller.params.kd), False
    if kind is BoundaryLayerSmc:
        p = controller.params
        return SMC, (p.lam, p.K, p.phi, p.eta), False
    return f"controller {kind.__name__} (not one of pus6.control's controllers, possibly wrapped)"


def _nftsm_gains(p, k2) -> tuple:
    """``r1, r2, phi1, phi2, k1, k2, k3, k4, delta`` of (ADE-)NFTSM gains, with ``k2`` given."""
    return (p.r1, p.r2, p.phi1, p.phi2, p.k1, k2, p.k3, p.k4, p.delta)
