"""The FMUs' parameters of a scenario: :func:`fmu_parameters`.

A :class:`~pus6.scenario.Scenario` hands everything over in one call
(:meth:`~pus6.scenario.Scenario.cosimulation_setup`); :func:`setup_parameters` maps that record
to the parameters of the plant, controller and scenario FMUs by name (vectors and matrices as
``name[i]`` and ``name[i,j]``, 1-based, as the FMUs declare them; fmu_src/ and docs/fmu.md).
The drives of ``[actuation]`` are the plant's ``drives = 1`` and ``drive_*`` parameters. What the FMUs
cannot express (a supervisor stroke other than the model's) is refused with :class:`~pus6.errors.InputError`.
"""

from __future__ import annotations

import numpy as np

from ..control.base import NO_FORCE_LIMIT
from ..control.registry import CONTROLLER_KINDS
from ..errors import InputError
from ..hardware.actuation import Actuation
from ..model.parameters import UNBOUNDED_STROKE, MechanismParameters
from ..safety import SupervisorLimits
from ..safety.limits import UNBOUNDED_POSE
from ..scenario import CoSimulationSetup, Scenario

__all__ = ["fmu_parameters", "setup_parameters", "drive_parameters", "drive_values", "actuation_from_values",
           "child_samples", "DRIVE_FIELDS", "MAX_CHILD_SAMPLES", "NO_FORCE_LIMIT", "SCENARIO_CASES"]

#: Built-in scenario -> value of the scenario FMU's ``case`` parameter.
SCENARIO_CASES = {"paper-case1": 1, "paper-case2": 2}


def fmu_parameters(scenario: Scenario, step: float) -> dict[str, dict[str, float | int | str]]:
    """Parameters of the three FMUs that reproduce ``scenario`` at communication step ``step`` (s),
    by role (``"plant"``, ``"controller"``, ``"scenario"``) and name: :func:`setup_parameters` of
    :meth:`Scenario.cosimulation_setup`.

    Raises
    ------
    InputError
        If the scenario uses something the FMUs cannot express: a supervisor stroke other than the
        model's. (A trajectory other than the paper cases gives no scenario parameters:
        :func:`pus6.fmi.master.cosimulate` then evaluates it itself.)
    """
    return setup_parameters(scenario.cosimulation_setup(step))


def setup_parameters(setup: CoSimulationSetup) -> dict[str, dict[str, float | int | str]]:
    """Parameters of the three FMUs for a scenario's co-simulation set-up, by role and name
    (raises as :func:`fmu_parameters`)."""
    case = SCENARIO_CASES.get(setup.name)
    return {
        "plant": _plant_parameters(setup),
        "controller": _controller_parameters(setup),
        "scenario": {} if case is None else {"case": case},
    }


def _plant_parameters(setup: CoSimulationSetup) -> dict[str, float | int | str]:
    """The plant FMU's parameters: the true mechanism, its modelling error, the initial state and the drives."""
    plant = setup.plant
    error = plant.model_error
    return {
        **_mechanism_parameters(plant.params),
        "eps_M": error.eps_M, "eps_C": error.eps_C, "eps_G": error.eps_G,
        **_vector_parameters("x0", setup.x0),
        **_vector_parameters("x_dot0", setup.x_dot0),
        "euler_rates": int(plant.euler_rates == "paper"),
        **({} if setup.actuation is None else drive_parameters(setup.actuation)),
        **_child_parameters(setup),
    }


#: The most communication points a scenario with the child may take through the FMUs (1000 s at 1 ms): its plant
#: and scenario FMUs evaluate the child's gait and the clock for every point at the start, about 0.5 kB each.
MAX_CHILD_SAMPLES = 1_000_000


def child_samples(scenario: Scenario) -> int:
    """The communication steps of a scenario with the child (its duration over its step) that an FMU evaluates the
    gait for; raises ``ValueError`` naming them beyond :data:`MAX_CHILD_SAMPLES` (a host is not to run out of
    memory for a wrong duration)."""
    n = round(scenario.duration / scenario.step)
    if n > MAX_CHILD_SAMPLES:
        raise ValueError(f"the child scenario's duration {scenario.duration:g} s at its step {scenario.step:g} s is "
                         f"{n} steps, more than the FMUs take with the child ({MAX_CHILD_SAMPLES}); run it in parts "
                         "or in-process (pus6 run)")
    return n


def _child_parameters(setup: CoSimulationSetup) -> dict[str, str]:
    """The plant and controller FMUs' ``child_scenario``: the scenario's text with the child (nothing without)."""
    return {} if setup.child is None else {"child_scenario": setup.child_scenario}


#: The fields of :class:`~pus6.hardware.Actuation` that the plant FMU takes, as ``drive_<field>`` (per actuator
#: where the field is; fmu_src/common.py declares them): :func:`drive_values` and :func:`actuation_from_values`.
DRIVE_FIELDS = ("force_limit", "speed_limit", "speed_limit_gain", "stroke_min", "stroke_max",
                "current_loop_bandwidth", "coulomb_friction", "viscous_friction", "friction_velocity")
#: The fields of :data:`DRIVE_FIELDS` whose none (``inf``) is :data:`NO_FORCE_LIMIT` (0) in the FMU; the end stops'
#: none is ``+-UNBOUNDED_STROKE`` (1e3 m, or beyond).
_NO_LIMIT_IS_ZERO = ("force_limit", "speed_limit", "current_loop_bandwidth")


def drive_values(actuation: Actuation) -> dict[str, np.ndarray]:
    """The plant FMU's value of each field of :data:`DRIVE_FIELDS` of the drives ``actuation`` (finite: an
    infinite limit or bandwidth is :data:`NO_FORCE_LIMIT`, an infinite end stop ``+-UNBOUNDED_STROKE``)."""
    values = {}
    for name in DRIVE_FIELDS:
        value = np.asarray(getattr(actuation, name), dtype=float)
        if name in _NO_LIMIT_IS_ZERO:
            value = np.where(np.isinf(value), NO_FORCE_LIMIT, value)
        else:
            value = np.clip(value, -UNBOUNDED_STROKE, UNBOUNDED_STROKE) if name.startswith("stroke") else value
        values[name] = value
    return values


def actuation_from_values(values: dict[str, float | np.ndarray]) -> Actuation:
    """The :class:`~pus6.hardware.Actuation` of the plant FMU's values of :data:`DRIVE_FIELDS` (the inverse of
    :func:`drive_values`; raises :class:`~pus6.errors.ParameterError` naming a bad value)."""
    fields = {}
    for name in DRIVE_FIELDS:
        value = np.array(values[name], dtype=float)
        if name in _NO_LIMIT_IS_ZERO:
            value = np.where(value == NO_FORCE_LIMIT, np.inf, value)
        elif name.startswith("stroke") and abs(float(value)) >= UNBOUNDED_STROKE:
            value = np.array(np.copysign(np.inf, value))
        fields[name] = value if value.shape else float(value)
    return Actuation(**fields)


def drive_parameters(actuation: Actuation) -> dict[str, float | int]:
    """The plant FMU's parameters of the drives ``actuation``: ``drives = 1`` and the ``drive_*`` values
    (:func:`drive_values`)."""
    if actuation.stop_trigger[0]:
        raise InputError(
            f"[actuation] safe_stop = {actuation.safe_stop!r} is not supported through the FMUs: the drives' own "
            "stop starts at the supervisor's trip, which the plant FMU does not get; run the scenario in-process "
            "(pus6 run), or without safe_stop"
        )
    if actuation.friction_compensation:
        raise InputError(
            f"[actuation] friction_compensation = {actuation.friction_compensation:g} is not supported through the "
            "FMUs: the plant FMU's drives have no friction feed-forward; run the scenario in-process (pus6 run), "
            "or without it"
        )
    values: dict[str, float | int] = {"drives": 1}
    for name, value in drive_values(actuation).items():
        values.update(_vector_parameters(f"drive_{name}", value))
    return values


def _controller_parameters(setup: CoSimulationSetup) -> dict[str, float | int | str]:
    """The controller FMU's parameters: the nominal model, the kind and its gains, the force
    limits (:data:`NO_FORCE_LIMIT` for none), the encoders and the supervisor."""
    model, kind = setup.model, setup.controller_kind
    values: dict[str, float | int | str] = {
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
    values.update(_child_parameters(setup))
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
