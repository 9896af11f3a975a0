"""The FMUs' parameters of a scenario: :func:`fmu_parameters`.

A :class:`~pus6.scenario.Scenario` hands everything over in one call
(:meth:`~pus6.scenario.Scenario.cosimulation_setup`); :func:`setup_parameters` maps that record
to the parameters of the plant, controller and scenario FMUs by name (vectors and matrices as
``name[i]`` and ``name[i,j]``, 1-based, as the FMUs declare them; fmu_src/ and docs/fmu.md).
What the FMUs cannot express (the drives of ``[actuation]``, a supervisor stroke other than the
model's) is refused with :class:`~pus6.errors.InputError`.
"""

from __future__ import annotations

import numpy as np

from ..control.base import NO_FORCE_LIMIT
from ..control.registry import CONTROLLER_KINDS
from ..errors import InputError
from ..model.parameters import MechanismParameters
from ..safety import SupervisorLimits
from ..safety.limits import UNBOUNDED_POSE
from ..scenario import CoSimulationSetup, Scenario

__all__ = ["fmu_parameters", "setup_parameters", "NO_FORCE_LIMIT", "SCENARIO_CASES"]

#: Built-in scenario -> value of the scenario FMU's ``case`` parameter.
SCENARIO_CASES = {"paper-case1": 1, "paper-case2": 2}


def fmu_parameters(scenario: Scenario, step: float) -> dict[str, dict[str, float | int]]:
    """Parameters of the three FMUs that reproduce ``scenario`` at communication step ``step`` (s),
    by role (``"plant"``, ``"controller"``, ``"scenario"``) and name: :func:`setup_parameters` of
    :meth:`Scenario.cosimulation_setup`.

    Raises
    ------
    InputError
        If the scenario uses something the FMUs cannot express: ``[actuation]`` (the drives), or
        a supervisor stroke other than the model's. (A trajectory other than the paper cases
        gives no scenario parameters: :func:`pus6.fmi.master.cosimulate` then evaluates it itself.)
    """
    return setup_parameters(scenario.cosimulation_setup(step))


def setup_parameters(setup: CoSimulationSetup) -> dict[str, dict[str, float | int]]:
    """Parameters of the three FMUs for a scenario's co-simulation set-up, by role and name
    (raises as :func:`fmu_parameters`)."""
    if setup.actuation is not None:
        raise InputError(
            f"scenario {setup.name!r} has an [actuation] table: the drives (current loop, speed limiter, friction, "
            "end stops) are not in the FMUs; use the in-process simulator, or leave out [actuation] (ideal actuators)"
        )
    case = SCENARIO_CASES.get(setup.name)
    return {
        "plant": _plant_parameters(setup),
        "controller": _controller_parameters(setup),
        "scenario": {} if case is None else {"case": case},
    }


def _plant_parameters(setup: CoSimulationSetup) -> dict[str, float | int]:
    """The plant FMU's parameters: the true mechanism, its modelling error and the initial state."""
    plant = setup.plant
    error = plant.model_error
    return {
        **_mechanism_parameters(plant.params),
        "eps_M": error.eps_M, "eps_C": error.eps_C, "eps_G": error.eps_G,
        **_vector_parameters("x0", setup.x0),
        **_vector_parameters("x_dot0", setup.x_dot0),
        "euler_rates": int(plant.euler_rates == "paper"),
    }


def _controller_parameters(setup: CoSimulationSetup) -> dict[str, float | int]:
    """The controller FMU's parameters: the nominal model, the kind and its gains, the force
    limits (:data:`NO_FORCE_LIMIT` for none), the encoders and the supervisor."""
    model, kind = setup.model, setup.controller_kind
    values: dict[str, float | int] = {
        **_mechanism_parameters(model.params),
        "controller_kind": CONTROLLER_KINDS.law_id(kind),
        "period": setup.step,
        "euler_rates": int(model.euler_rates == "paper"),
    }
    prefix = CONTROLLER_KINDS[kind].prefix
    for gain, value in setup.gains.items():
        values.update(_vector_parameters(f"{prefix}_{gain}", np.broadcast_to(value, (6,))))
    limit = setup.force_limit
    values.update(_vector_parameters("force_limit", np.where(np.isfinite(limit), limit, NO_FORCE_LIMIT)))
    values.update(_sensing_parameters(setup))
    if setup.supervisor is not None:
        values.update(_supervisor_parameters(setup.name, setup.supervisor, model.params))
    return values


def _sensing_parameters(setup: CoSimulationSetup) -> dict[str, float | int]:
    """Controller FMU parameters of ``[sensing]``: encoder feedback (the master passes ``d_meas``)."""
    sensing = setup.sensing
    if sensing.ideal:
        return {}
    return {"feedback": 1, "delay_samples": sensing.delay_samples, "rate_cutoff": sensing.cutoff}


def _supervisor_parameters(name: str, limits: SupervisorLimits, model: MechanismParameters) -> dict[str, float | int]:
    """Controller FMU parameters of ``[supervisor]`` (scenario ``name``, the nominal ``model``'s
    parameters): ``supervisor = 1`` and its limits (an unbounded side of the workspace box as the
    FMU's -1e6 / 1e6)."""
    if (limits.stroke_min, limits.stroke_max) != (model.stroke_min, model.stroke_max):
        raise InputError(
            f"scenario {name!r}: the supervisor's stroke [{limits.stroke_min:g}, {limits.stroke_max:g}] m "
            f"differs from the model's [{model.stroke_min:g}, {model.stroke_max:g}] m; the controller FMU supervises "
            "the stroke of its mechanism parameters (stroke_min, stroke_max): set those instead"
        )
    values: dict[str, float | int] = {"supervisor": 1}
    for key in ("pose_min", "pose_max"):
        bound = np.clip(getattr(limits, key), -UNBOUNDED_POSE, UNBOUNDED_POSE)
        values.update(_vector_parameters(f"supervisor_{key}", bound))
    for key in ("pose_margin", "rate_max", "force_max", "deceleration", "jerk_max", "tracking_max",
                "tracking_rate_max", "saturation_force", "jump_allowance", "estimator_max"):
        values.update(_vector_parameters(f"supervisor_{key}", getattr(limits, key)))
    for key in ("stroke_margin", "condition_max", "saturation_time_max", "estimator_time_max"):
        values[f"supervisor_{key}"] = getattr(limits, key)
    return values


def _vector_parameters(name: str, value: np.ndarray) -> dict[str, float]:
    """``value`` (a number, vector or matrix) as parameters ``name``, ``name[i]`` or ``name[i,j]`` (1-based)."""
    value = np.asarray(value, dtype=float)
    if value.ndim == 0:
        return {name: float(value)}
    out = {}
    for index in np.ndindex(value.shape):
        out[f"{name}[{','.join(str(i + 1) for i in index)}]"] = float(value[index])
    return out


def _mechanism_parameters(params: MechanismParameters) -> dict[str, float]:
    """Every field of ``params`` as FMU parameters (:func:`_vector_parameters`)."""
    out: dict[str, float] = {}
    for name, value in params.to_dict().items():
        out.update(_vector_parameters(name, value))
    return out
