"""Which runs the compiled loop supports, and their objects as the loop's plain arrays.

:func:`compiled_case` turns the plant and the controller of a run into a :class:`CompiledCase`
(numpy arrays and flags, what :func:`pus6.compiled.loop.run_samples` takes), or says in one
phrase why the run needs the Python loop. Trajectories and disturbances need no adapter: the
runner evaluates any of them at the sample times with their own Python code.

Supported: sampled mode; the digital ADE-NFTSM (:class:`pus6.control.DigitalAdeNftsm`) with its
one-step-ahead equivalent control and implicit reaching law (the design of
:meth:`~pus6.control.DigitalAdeNftsmParameters.for_period`; ``implicit_estimate`` either way),
optionally with a force limit (:class:`pus6.control.ForceLimited`), sampled at its design
period; plant and model with the same Euler-rate map.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from ..control import Controller, DigitalAdeNftsm, ForceLimited
from ..control.digital import _axis_array
from ..mechanism import EULER_TOLERANCE, TRANSMISSION_TOLERANCE, Mechanism

__all__ = ["CompiledCase", "compiled_case"]


@dataclasses.dataclass(frozen=True)
class CompiledCase:
    """A run's plant and controller as the arguments of :func:`pus6.compiled.loop.run_samples`.

    Attributes
    ----------
    plant, model : tuple of numpy.ndarray
        ``(packed parameters, [1 + eps_M, 1 + eps_C, 1 + eps_G])`` of the plant and of the
        controller's model.
    exact : bool
        The Euler-rate map (both).
    tolerances : numpy.ndarray, shape (7,)
        Pose-check tolerances, condition-number thresholds, stroke (m) and characteristic
        length (m) of the plant (:func:`~pus6.compiled.loop.run_samples`).
    gains : tuple of numpy.ndarray, shape (6,)
        ``r1, r2, phi1, phi2, k1, k2, k3, k4, delta``.
    implicit_estimate : bool
        The controller's estimate switch.
    force_limit : numpy.ndarray, shape (6,)
        Force limit (N); ``inf`` without one.
    limited : bool
        Whether the controller has a force limit.
    initial_state : numpy.ndarray, shape (6,)
        The controller's internal state at ``t = 0``.
    """

    plant: tuple[np.ndarray, np.ndarray]
    model: tuple[np.ndarray, np.ndarray]
    exact: bool
    tolerances: np.ndarray
    gains: tuple[np.ndarray, ...]
    implicit_estimate: bool
    force_limit: np.ndarray
    limited: bool
    initial_state: np.ndarray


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
        The case, or a phrase naming what is not supported (e.g. ``"controller kind ComputedTorquePD"``).
    """
    active = [name for name, used in (python_only or {}).items() if used]
    if active:
        return ", ".join(active)
    limited = type(controller) is ForceLimited
    inner = controller.inner if limited else controller
    if type(inner) is not DigitalAdeNftsm:
        return f"controller {type(inner).__name__} (only DigitalAdeNftsm is compiled)"
    params = inner.params
    for switch in ("predict", "implicit_reaching"):
        if not getattr(params, switch):
            return f"DigitalAdeNftsm with {switch}=False"
    if not math.isclose(float(step), params.period, rel_tol=1e-9, abs_tol=0.0):
        return f"a step {step:g} s other than the controller's design period {params.period:g} s"
    model = controller.model
    if model.euler_rates != plant.euler_rates:
        return "plant and model with different Euler-rate maps"
    g = params.gains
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
        gains=tuple(_axis_array(v) for v in (g.r1, g.r2, g.phi1, g.phi2, g.k1, g.k2, g.k3, g.k4, g.delta)),
        implicit_estimate=bool(params.implicit_estimate),
        force_limit=_axis_array(controller.limit) if limited else np.full(6, np.inf),
        limited=limited,
        initial_state=np.ascontiguousarray(controller.initial_state(), dtype=float),
    )
