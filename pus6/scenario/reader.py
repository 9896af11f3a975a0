"""Reading a scenario: its TOML text parsed, every table read and checked into :class:`Settings`.

:func:`parse_toml` parses the text and :func:`read_settings` reads each table with its section
reader (``_read_trajectory``, ``_read_disturbance``, ``_read_mechanism``, ``_read_gains``,
``_read_sensing``, ``_read_actuation``, ``_read_supervisor``, :func:`~pus6.scenario.tolerance.read_clinical`); :func:`input_copies` names the CSV
files a scenario reads by their copies in a results folder. The scenario model built on these
settings (the plant, the controller, the run) is :class:`pus6.scenario.model.Scenario`.

TOML schema (SI units; every table but ``[trajectory]`` is optional)::

    name = "paper-case1"          # default: the file name without .toml
    description = "..."           # free text
    duration = 50.0               # s, required; a whole number of simulation steps

    [trajectory]                  # required
    kind = "paper-section52"      # x_d = [0, 0.42 + 0.05t, 0, 0, 0.15 sin t, 0]
    # kind = "sinusoid": offset = [6 numbers], rate = [6] (default 0), and
    #     [[trajectory.terms]] amplitude = [6], omega = rad/s, phase = rad (default 0)
    # kind = "waypoints": times = [N >= 4 numbers, s], poses = [[6 numbers] x N] (cubic spline)
    # kind = "csv": file = "path.csv" (relative to the scenario file; columns time, x[1..6],
    #     optionally x_dot[1..6], x_ddot[1..6])
    # kind = "gait": pelvic gait (docs/gait.md): speed, population, age | stride_time | cadence,
    #     centre, ramp_strides, [trajectory.<axis>] mean/amplitude/phase (deg, mm),
    #     [[trajectory.harmonics]]; or file = "cycle.csv" (one measured cycle); or shape = "measured"
    #     (the normative cycles of children): speed (five classes), population, sd, age | stride_time |
    #     cadence, height, centre, ramp_strides, [trajectory.variability] seed/timing_cv/amplitude_cv

    [disturbance]                 # or several [[disturbance]] tables, which are summed
    kind = "sinusoid"             # amplitude = [6], omega = rad/s, phase = 0, offset = [6]
    # kind = "step": value = [6], start = s, end = s (optional); on for start < t < end
    # kind = "csv": file = "path.csv" (columns time, wrench[1..6]; linear interpolation)
    # kind = "none"
    # wrench = [fx, fy, fz (N, at P), nx, ny, nz (N m)], world frame

    [model_error]                 # true plant M = (1 + eps_M) M0, ... (Eq. 29); default 0
    eps_M = 0.05
    eps_C = 0.05
    eps_G = 0.05

    [payload]                     # rigid payload on the platform (default none)
    mass = 3.0                    # kg
    inertia = [[...], [...], [...]]   # kg m^2 about its COM, platform frame (or 3 diagonal values)
    com = [0.0, 0.05, 0.0]        # m, from P, platform frame
    known = true                  # false: the controller's model omits this payload
    # known_fraction = 0.8        # or: the model carries this fraction of its mass and inertia
                                  # (0.8: unknown to the controller by 20 %)

    [mechanism]                   # any MechanismParameters field (e.g. stroke_max = 0.5), and
    euler_rates = "exact"         # "exact" or "paper"

    [initial]                     # default: the reference at t = 0
    x = [0.0, 0.42, 0.0, 0.0, 0.0, 0.0]
    x_dot = [0.0, 0.05, 0.0, 0.0, 0.15, 0.0]

    [controller]
    kind = "digital-ade-nftsm"    # or "ade-nftsm", "nftsm", "computed-torque", "smc" (or a kind registered)
    force_limit = 200.0           # N, a number or 6 numbers; default: the drives' rating with
                                  # [actuation] or a payload ([actuation] force_limit, else
                                  # RATED_FORCE = 300 N), else none
    [controller.digital-ade-nftsm]    # gains of one kind (any kinds may be given; the one
    bandwidth = 80.0                  # that runs uses its own table, else its defaults)

    [sensing]                     # what the controller sees (docs/sensing.md); default ideal
    ideal = false                 # true (alone): exact state feedback; false: slider encoders
    resolution = 1e-6             # m per count (0 = no quantisation)
    noise_std = 0.0               # m, encoder noise before the quantisation
    seed = 0                      # of the noise generator
    delay_samples = 1             # the controller uses the reading N samples old
    cutoff = 200.0                # Hz, low-pass of the rate's backward difference
                                  # (needs mode = "sampled")
    # stuck_leg = 3, stuck_time = 4.0     # faults (docs/sensing.md): encoder 3 sticks at 4 s;
    # jump_leg = 2, jump_time = 5.0, jump_counts = -200   # encoder 2 is 200 counts off from 5 s on

    [actuation]                   # the drives (docs/actuation.md; needs mode = "sampled");
    force_limit = 300.0           # N, peak drive force (a number or 6); each key left out
    speed_limit = 0.5             # m/s          is ideal in that respect
    speed_limit_gain = 2000.0     # N s/m, the speed limiter's braking gain
    stroke_min = -0.05            # m, end stops of d_i: reaching one stops the run
    stroke_max = 0.35
    current_loop_bandwidth = 500.0    # Hz, first-order force lag (default none)
    coulomb_friction = 8.0        # N (a number or 6)
    viscous_friction = 30.0       # N s/m (a number or 6)
    friction_velocity = 0.001     # m/s, velocity scale of the regularised sign
    friction_compensation = 0.8   # share of that friction each drive feeds forward (0 to 1; default 0)
    safe_stop = "always"          # at a supervisor trip ("sensor": for a sensor fault) the drives
                                  # stop on their own, then brake (docs/actuation.md; default "off")
    stop_deceleration = 5.0       # m/s^2, their speed ramp to rest: largest deceleration (default 5)
    stop_jerk = 500.0             # m/s^3, and its largest jerk (default 500)
    stop_stiffness = 2.0e5        # N/m, their hold on the ramp's travel (default 2e5)
    brake_delay = 0.03            # s, until the holding brakes clamp (default 0.03)
    brake_force = 300.0           # N, holding force (a number or 6; default force_limit)

    [supervisor]                  # safety supervisor (docs/safety.md; needs mode = "sampled"):
    pose_max = [inf, 0.50, inf, inf, inf, inf]   # m, rad: workspace box (default unbounded)
    rate_max = [0.5, 0.5, 0.5, 2.0, 2.0, 2.0]    # m/s, rad/s
    force_max = 300.0             # N, largest force demand (a number or 6; default the drives'
                                  # [actuation] force_limit, else 1000)
    condition_max = 100.0         # largest kappa (default the warning threshold)
    deceleration = [5, 5, 5, 10, 10, 10]         # m/s^2, rad/s^2 of the stop
    jerk_max = [50, 50, 50, 500, 500, 500]       # m/s^3, rad/s^3 of the stop
    tracking_max = [0.003, 0.003, 0.003, 0.0105, 0.0105, 0.0105]  # m, rad (default 3 x [clinical])
    saturation_time_max = 0.05    # s, longest run of demands beyond saturation_force (default the
                                  # controller's force limit)
    estop_time = 12.0             # s, the e-stop is pressed (default never)
    # also pose_min, pose_margin, stroke_min, stroke_max, stroke_margin, tracking_rate_max,
    # jump_allowance, estimator_max, estimator_time_max (docs/safety.md)
    interaction_force_max = 40.0  # N, the F/T sensor's force (needs [child]; docs/assistance.md)

    [child]                       # the child in the loop (docs/assistance.md, pus6.scenario.child_reader)
    strength = 0.5                # (0, 1]; also strength_after, strength_time, mass, inertia, frequency,
    sag = [0, -0.01, 0, 0.14, 0, -0.05]  # damping_ratio, cadence_change_time, cadence_change_factor
    [child.gait]                  # the gait the child wants: a measured gait's keys (speed, age, ...)
    [harness]                     # stiffness, damping (6 each)
    [force_sensor]                # force_noise_std, moment_noise_std, cutoff, seed
    [assistance]                  # mode = "position" | "transparent" | "assist-as-needed", sync, ...

    [clinical]                    # what counts as a run within tolerance (pus6.scenario.tolerance)
    tolerance_mm = 1.0            # mm, largest |x - x_d| of each position axis (default 1)
    tolerance_deg = 0.2           # deg, of each angle (default 0.2); pus6 run exits 3 beyond

    [simulation]
    mode = "sampled"              # or "continuous" (digital-ade-nftsm then runs its h -> 0
                                  # limit: the continuous law with the gains designed for step)
    step = 0.001                  # s: sampling period h (sampled) or recording step

Controller gain tables take the keys of the kind's entry in :data:`pus6.control.registry.CONTROLLER_KINDS`
(``gain_keys`` and ``switch_keys``, by default the fields of its parameter dataclass):
``digital-ade-nftsm``: those of :class:`~pus6.control.AdeNftsmParameters` except ``k2`` and
``k3``, plus ``bandwidth`` (rad/s) and ``damping`` (-) for the pole placement of
:func:`~pus6.control.design_gains`, and the switches ``predict``, ``implicit_reaching``,
``implicit_estimate``; or ``k2`` and ``k3`` themselves (no pole placement; not together with
``bandwidth``/``damping``). ``ade-nftsm``: :class:`~pus6.control.AdeNftsmParameters`;
``nftsm``: :class:`~pus6.control.NftsmParameters`; ``computed-torque``:
:class:`~pus6.control.ComputedTorqueParameters`; ``smc``:
:class:`~pus6.control.BoundaryLayerSmcParameters`. Gains are numbers or 6-vectors.

Any problem (bad TOML with its line, unknown key, wrong type or length, unknown kind, missing
required key, a value the model rejects) raises :class:`~pus6.errors.ScenarioError` naming
the file, the key and the problem.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from .._config import ConfigTable
from ..control.registry import CONTROLLER_KINDS
from ..errors import ParameterError, ScenarioError
from ..hardware.actuation import RATED_FORCE, Actuation
from ..hardware.safe_stop import MODES as SAFE_STOP_MODES
from ..hardware.sensing import FAULT_COUNTS, FAULT_TIMES, SensingParameters
from ..inputs.disturbances import (
    CsvDisturbance,
    Disturbance,
    NoDisturbance,
    SinusoidDisturbance,
    StepDisturbance,
    SumDisturbance,
)
from ..inputs.gait_measured import read_gait_trajectory
from ..inputs.trajectories import (
    AffineSinusoidTrajectory,
    CsvTrajectory,
    Sinusoid,
    Trajectory,
    paper_section52,
)
from ..interaction import ChildCoupling
from ..model.mechanism import ModelError
from ..model.parameters import MechanismParameters
from ..safety import SupervisorLimits
from .child_reader import read_child
from .tolerance import ClinicalTolerance, read_clinical

__all__ = [
    "Settings", "read_settings", "parse_toml", "input_copies", "CONTROLLER_KINDS", "MODES", "TRAJECTORY_COPY",
    "DEFAULT_FORCE_LIMIT",
]

#: Simulation modes of :func:`pus6.sim.simulation.simulate`.
MODES = ("sampled", "continuous")
#: Default controller, simulation mode and step (s).
DEFAULT_CONTROLLER = "digital-ade-nftsm"
DEFAULT_MODE = "sampled"
DEFAULT_STEP = 1e-3


def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


_TRAJECTORY_KINDS = ("paper-section52", "sinusoid", "waypoints", "csv", "gait")
_DISTURBANCE_KINDS = ("none", "sinusoid", "step", "csv")


# ---------------------------------------------------------------------- section readers
def _read_trajectory(table: ConfigTable, base_dir: Path) -> tuple[Trajectory, dict[str, Any]]:
    """The trajectory and its table as written to a results folder (file path made absolute)."""
    kind = table.string("kind", choices=_TRAJECTORY_KINDS)
    config = copy.deepcopy(table.data)
    with table.checking():
        if kind == "paper-section52":
            trajectory: Trajectory = paper_section52()
        elif kind == "sinusoid":
            terms = []
            for term in table.tables("terms"):
                with term.checking():
                    terms.append(Sinusoid(term.vector("amplitude"), term.number("omega"), term.number("phase", 0.0)))
                term.finish()
            trajectory = AffineSinusoidTrajectory(
                table.vector("offset"), table.vector("rate", default=np.zeros(6)), terms, name="sinusoid"
            )
        elif kind == "waypoints":
            times = table.array("times", (-1,))
            poses = table.array("poses", (times.size, 6))
            trajectory = CsvTrajectory(times, poses, name="waypoints")
        elif kind == "gait":
            trajectory, path = read_gait_trajectory(table, lambda reader: _read_file(table, base_dir, reader))
            if path is not None:
                config["file"] = path
        else:
            trajectory, config["file"] = _read_file(table, base_dir, CsvTrajectory.from_file)
    table.finish()
    return trajectory, config


def _read_disturbance(tables: list[ConfigTable], base_dir: Path) -> tuple[Disturbance, list[dict[str, Any]]]:
    """The (summed) disturbance and its tables as written to a results folder."""
    parts: list[Disturbance] = []
    configs = []
    for table in tables:
        kind = table.string("kind", choices=_DISTURBANCE_KINDS)
        config = copy.deepcopy(table.data)
        with table.checking():
            if kind == "sinusoid":
                parts.append(
                    SinusoidDisturbance(
                        table.vector("amplitude"),
                        table.number("omega"),
                        table.number("phase", 0.0),
                        table.vector("offset", default=np.zeros(6)),
                    )
                )
            elif kind == "step":
                parts.append(
                    StepDisturbance(table.vector("value"), table.number("start"), table.number("end", math.inf))
                )
            elif kind == "csv":
                disturbance, config["file"] = _read_file(table, base_dir, CsvDisturbance.from_file)
                parts.append(disturbance)
        table.finish()
        configs.append(config)
    if not parts:
        return NoDisturbance(), configs
    return (parts[0] if len(parts) == 1 else SumDisturbance(parts)), configs


def _read_file(table: ConfigTable, base_dir: Path, reader: Callable[[Path], Any]) -> tuple[Any, str]:
    """Read the file of key ``file`` (relative to the scenario's folder): the object and the
    absolute path; a problem in the file is reported on the key, with the file's message."""
    path = Path(table.string("file"))
    path = path if path.is_absolute() else (base_dir / path).resolve()
    try:
        return reader(path), str(path)
    except ScenarioError as exc:
        raise table.error("file", str(exc)) from None


def _read_payload(table: ConfigTable) -> tuple[dict[str, Any], float]:
    """MechanismParameters payload fields from ``[payload]`` and the fraction of its mass and
    inertia the controller's model carries (1: known, 0: unknown)."""
    fields: dict[str, Any] = {}
    if table.has("mass"):
        fields["payload_mass"] = table.number("mass")
    if table.has("inertia"):
        value = table.raw("inertia")
        flat = isinstance(value, list) and all(not isinstance(v, list) for v in value)
        fields["payload_inertia"] = np.diag(table.vector("inertia", 3)) if flat else table.array("inertia", (3, 3))
    if table.has("com"):
        fields["payload_com"] = table.vector("com", 3)
    known = table.boolean("known", True)
    if table.has("known") and table.has("known_fraction"):
        raise table.error("known_fraction", "give either known or known_fraction, not both")
    fraction = table.number("known_fraction", 1.0 if known else 0.0)
    if fraction < 0.0:
        raise table.error("known_fraction", f"must be >= 0, got {fraction}")
    table.allow("mass", "inertia", "com")  # optional keys: name them all in an unknown-key message
    table.finish()
    return fields, fraction


def _read_gains(table: ConfigTable) -> dict[str, dict[str, Any]]:
    """Gain tables by controller kind from ``[controller.<kind>]`` (checked for keys and types)."""
    table.allow(*CONTROLLER_KINDS)
    gains = {}
    for kind, spec in CONTROLLER_KINDS.items():
        if not table.has(kind):
            continue
        sub = table.table(kind)
        values: dict[str, Any] = {key: sub.gain(key) for key in spec.gain_keys if sub.has(key)}
        values.update({key: sub.boolean(key) for key in spec.switch_keys if sub.has(key)})
        sub.allow(*spec.gain_keys, *spec.switch_keys)
        sub.finish()
        gains[kind] = values
    return gains


def _read_mechanism(root: ConfigTable) -> tuple[MechanismParameters, MechanismParameters, str, ModelError]:
    """Plant parameters, model parameters, Euler-rate map and modelling error."""
    mechanism = root.table("mechanism", {})
    euler_rates = mechanism.string("euler_rates", "exact", choices=("exact", "paper"))
    fields = {k: v for k, v in mechanism.data.items() if k != "euler_rates"}
    known = _field_names(MechanismParameters)
    mechanism.allow(*known)
    mechanism.finish()  # an unknown key: named with every valid key of the table
    try:
        params = MechanismParameters.from_dict(fields, source=f"{root.source}: key 'mechanism'")
    except ParameterError as exc:
        raise ScenarioError(str(exc)) from None

    payload_table = root.table("payload", {})
    payload, fraction = _read_payload(payload_table)
    clash = sorted(set(payload) & set(fields))
    if clash:
        raise mechanism.error(clash[0], "the payload is also given in [payload]; give it in one place")
    with payload_table.checking():
        plant_params = params.replace(**payload)

    errors = root.table("model_error", {})
    with errors.checking():
        model_error = ModelError(*(errors.number(k, 0.0) for k in ("eps_M", "eps_C", "eps_G")))
    errors.finish()
    if fraction == 1.0:
        model_params = plant_params
    elif fraction == 0.0:
        model_params = params
    else:
        with payload_table.checking("known_fraction"):
            model_params = plant_params.replace(
                payload_mass=fraction * plant_params.payload_mass,
                payload_inertia=fraction * plant_params.payload_inertia,
            )
    return plant_params, model_params, euler_rates, model_error


#: Keys of ``[sensing]`` besides ``ideal``, with their defaults (:class:`SensingParameters`); the
#: faults' keys are checked together (a time needs its leg).
_SENSING_NUMBERS = ("resolution", "noise_std", "cutoff", *FAULT_TIMES)
_SENSING_COUNTS = ("seed", "delay_samples", *FAULT_COUNTS)
_SENSING_FAULTS = (*FAULT_COUNTS, *FAULT_TIMES)


def _read_sensing(table: ConfigTable) -> SensingParameters:
    """``[sensing]``: absent or ``ideal = true`` alone is exact state feedback; any other key
    (without ``ideal``, or with ``ideal = false``) is encoder feedback with those values."""
    given = [key for key in (*_SENSING_NUMBERS, *_SENSING_COUNTS) if table.has(key)]
    ideal = table.boolean("ideal", not given)
    if ideal and given:
        raise table.error(given[0], "ideal = true is exact state feedback and takes no encoder settings")
    values: dict[str, Any] = {key: table.number(key) for key in _SENSING_NUMBERS if table.has(key)}
    for key in _SENSING_COUNTS:
        if table.has(key):
            value = table.raw(key)
            if not isinstance(value, int) or isinstance(value, bool):
                raise table.error(key, f"expected a whole number, got {value!r}")
            values[key] = value
    table.allow(*_SENSING_NUMBERS, *_SENSING_COUNTS)
    table.finish()
    for key, value in values.items():
        if key not in _SENSING_FAULTS:
            with table.checking(key):
                SensingParameters(ideal=False, **{key: value})
    faults = [key for key in _SENSING_FAULTS if key in values]
    with table.checking(faults[0] if faults else None):
        return SensingParameters(ideal=ideal, **values)


#: ``[supervisor]`` keys: the workspace box (numbers or 6, infinite allowed), the other
#: per-axis limits (a number or 6) and single numbers; the fields of :class:`SupervisorLimits`.
_SUPERVISOR_BOX = ("pose_min", "pose_max")
_SUPERVISOR_GAINS = ("pose_margin", "rate_max", "force_max", "deceleration", "jerk_max", "tracking_max",
                     "tracking_rate_max", "saturation_force", "jump_allowance", "estimator_max")
_SUPERVISOR_NUMBERS = ("stroke_min", "stroke_max", "stroke_margin", "condition_max", "saturation_time_max",
                       "estimator_time_max", "estop_time")


def _read_supervisor(table: ConfigTable | None) -> tuple[dict[str, Any] | None, float | None]:
    """``[supervisor]``: None when absent (no supervisor), else the limits given (the others
    take their defaults, :meth:`~pus6.scenario.model.Scenario.supervisor_limits`); and its
    ``interaction_force_max`` (N, the child in the loop: :mod:`pus6.scenario.child_reader`) or None."""
    if table is None:
        return None, None
    interaction = table.number("interaction_force_max", positive=True) if table.has("interaction_force_max") else None
    values: dict[str, Any] = {}
    for key in _SUPERVISOR_BOX:
        if table.has(key):
            value = table.raw(key)
            items = value if isinstance(value, list) else [value]
            bad = [v for v in items if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v)]
            if bad or len(items) not in (1, 6):
                raise table.error(key, f"expected a number or 6 numbers (inf for no bound), got {value!r}")
            values[key] = np.array(items, dtype=float) if isinstance(value, list) else float(value)
    values.update({key: table.gain(key) for key in _SUPERVISOR_GAINS if table.has(key)})
    values.update({key: table.number(key) for key in _SUPERVISOR_NUMBERS if table.has(key)})
    table.allow(*_SUPERVISOR_BOX, *_SUPERVISOR_GAINS, *_SUPERVISOR_NUMBERS)
    table.finish()
    for key, value in values.items():
        with table.checking(key):
            SupervisorLimits(**{key: value})
    with table.checking():
        SupervisorLimits(**values)
    return values, interaction


#: ``[actuation]`` keys: per-actuator values (a number or 6) and single numbers.
_ACTUATION_GAINS = ("force_limit", "speed_limit", "coulomb_friction", "viscous_friction", "brake_force")
_ACTUATION_NUMBERS = ("speed_limit_gain", "stroke_min", "stroke_max", "current_loop_bandwidth", "friction_velocity",
                      "friction_compensation", "stop_deceleration", "stop_jerk", "stop_stiffness", "brake_delay")


def _read_actuation(table: ConfigTable | None) -> Actuation | None:
    """``[actuation]``: None when absent (ideal actuators); every key left out is ideal."""
    if table is None:
        return None
    values: dict[str, Any] = {key: table.gain(key) for key in _ACTUATION_GAINS if table.has(key)}
    values.update({key: table.number(key) for key in _ACTUATION_NUMBERS if table.has(key)})
    if table.has("safe_stop"):
        values["safe_stop"] = table.string("safe_stop", choices=SAFE_STOP_MODES)
    table.allow(*_ACTUATION_GAINS, *_ACTUATION_NUMBERS, "safe_stop")
    table.finish()
    for key, value in values.items():
        if key not in ("stroke_min", "stroke_max"):
            with table.checking(key):
                Actuation(**{key: value})
    with table.checking("stroke_min" if "stroke_min" in values else "stroke_max"):
        return Actuation(**values)


#: :attr:`Settings.force_limit_origin` of the default limit :data:`~pus6.hardware.actuation.RATED_FORCE`.
DEFAULT_FORCE_LIMIT = "default"


def _force_limit(
    given: float | np.ndarray | None, actuation: Actuation | None, plant_params: MechanismParameters
) -> tuple[float | np.ndarray | None, str | None]:
    """The controller's force limit (N) and its :attr:`Settings.force_limit_origin`.

    ``[controller] force_limit`` if given; else, for a scenario with drives (``[actuation]``) or a
    payload, the drives' rating: ``[actuation] force_limit`` if given (the reader admits only
    finite values), else :data:`~pus6.hardware.actuation.RATED_FORCE`; else none (ideal actuators,
    the paper's setting)."""
    if given is not None:
        return given, "controller.force_limit"
    if actuation is not None and np.isfinite(actuation.force_limit).all():
        return actuation.force_limit, "actuation.force_limit"
    if actuation is not None or plant_params.payload_mass > 0.0:
        return RATED_FORCE, DEFAULT_FORCE_LIMIT
    return None, None


def _plain(value: Any) -> Any:
    """``value`` with numpy arrays and scalars turned into lists and floats (for TOML)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


@dataclasses.dataclass(frozen=True)
class Settings:
    """Everything read from a scenario's tables (see :func:`read_settings`)."""

    name: str
    description: str
    duration: float
    trajectory: Trajectory
    disturbance: Disturbance
    plant_params: MechanismParameters
    model_params: MechanismParameters
    euler_rates: str
    model_error: ModelError
    x0: np.ndarray | None
    x_dot0: np.ndarray | None
    controller_kind: str
    force_limit: float | np.ndarray | None
    gains: dict[str, dict[str, Any]]
    mode: str
    step: float
    data: dict[str, Any]
    inputs: dict[str, bytes]
    sensing: SensingParameters = SensingParameters()
    actuation: Actuation | None = None
    supervisor: dict[str, Any] | None = None
    #: Where ``force_limit`` comes from: its key (``"controller.force_limit"``, or
    #: ``"actuation.force_limit"``: the drives' rating), ``"default"`` (:data:`RATED_FORCE`) or None.
    force_limit_origin: str | None = None
    tolerance: ClinicalTolerance = ClinicalTolerance()
    child: ChildCoupling | None = None


#: Name of the copy of the trajectory CSV file in a results folder.
TRAJECTORY_COPY = "input-trajectory.csv"


def _disturbance_copy(n: int) -> str:
    """Name of the copy of the CSV file of the ``n``-th (1-based) disturbance table."""
    return f"input-disturbance-{n}.csv"


def input_copies(data: dict[str, Any]) -> dict[str, tuple[dict[str, Any], str]]:
    """The tables of ``data`` (normalised: disturbances as a list) that read a CSV file, by the
    name of its copy in a results folder: ``(table, absolute path)``."""
    found = {}
    if data["trajectory"].get("kind") in ("csv", "gait") and "file" in data["trajectory"]:
        found[TRAJECTORY_COPY] = (data["trajectory"], data["trajectory"]["file"])
    for n, table in enumerate(data.get("disturbance", []), start=1):
        if table.get("kind") == "csv":
            found[_disturbance_copy(n)] = (table, table["file"])
    return found


def read_settings(data: dict[str, Any], source: str, base_dir: Path, default_name: str = "scenario") -> Settings:
    """Read and check every table of a parsed scenario (unknown keys included).

    ``source`` names the scenario in messages; ``default_name`` is its name when the file sets
    no ``name`` (the caller passes the file name without ``.toml``).
    """
    root = ConfigTable(copy.deepcopy(data), source)
    name = root.string("name", default_name)
    description = root.string("description", "")
    duration = root.number("duration", positive=True)
    trajectory, trajectory_config = _read_trajectory(root.table("trajectory"), base_dir)
    disturbance, disturbance_configs = _read_disturbance(root.tables("disturbance"), base_dir)
    plant_params, model_params, euler_rates, model_error = _read_mechanism(root)

    initial = root.table("initial", {})
    x0 = initial.vector("x", default=None)
    x_dot0 = initial.vector("x_dot", default=None)
    initial.finish()

    controller = root.table("controller", {})
    kind = controller.string("kind", DEFAULT_CONTROLLER, choices=tuple(CONTROLLER_KINDS))
    force_limit = controller.gain("force_limit") if controller.has("force_limit") else None
    controller.allow("force_limit")
    gains = _read_gains(controller)
    controller.finish()

    sensing = _read_sensing(root.table("sensing", {}))
    actuation = _read_actuation(root.optional_table("actuation"))
    supervisor, interaction_force_max = _read_supervisor(root.optional_table("supervisor"))
    child = read_child(root, interaction_force_max)
    tolerance = read_clinical(root.optional_table("clinical"))
    force_limit, force_limit_origin = _force_limit(force_limit, actuation, plant_params)
    simulation = root.table("simulation", {})
    mode = simulation.string("mode", DEFAULT_MODE, choices=MODES)
    step = simulation.number("step", DEFAULT_STEP, positive=True)
    simulation.finish()
    root.finish()

    normalised = copy.deepcopy(data)
    normalised["trajectory"] = trajectory_config
    if disturbance_configs:
        normalised["disturbance"] = disturbance_configs
    inputs = {}
    for copy_name, (_, path) in input_copies(normalised).items():
        try:
            inputs[copy_name] = Path(path).read_bytes()
        except OSError as exc:
            raise ScenarioError(f"{source}: cannot read {path} again: {exc.strerror or exc}") from None
    return Settings(
        name,
        description,
        duration,
        trajectory,
        disturbance,
        plant_params,
        model_params,
        euler_rates,
        model_error,
        x0,
        x_dot0,
        kind,
        force_limit,
        gains,
        mode,
        step,
        _plain(normalised),
        inputs,
        sensing=sensing,
        actuation=actuation,
        supervisor=supervisor,
        force_limit_origin=force_limit_origin,
        tolerance=tolerance,
        child=child,
    )


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """The TOML document ``text``, read from ``source`` (a file path or ``"<text>"``, for messages).

    Raises
    ------
    ScenarioError
        For text that is not valid TOML, with the parser's line and column.
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
