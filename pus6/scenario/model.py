"""Closed-loop scenarios: everything one simulation run needs, read from a TOML file.

A :class:`Scenario` names the desired trajectory, the external disturbance, the modelling
error, the payload and other mechanism changes, the initial state, the duration, the
controller and the simulation mode. :func:`load_scenario` reads it from a file or from a
built-in name (``paper-case1``, ``paper-case2``: the paper's Section 5.2, SPEC.md §6;
``gait-td-7y``, ``gait-cp-7y``, ``gait-fast-12y``: children's pelvic gait with encoders and
drives, docs/gait-scenarios.md; see :func:`builtin_scenarios`); :meth:`Scenario.run` simulates it with
:func:`pus6.sim.simulation.simulate`.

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
    #     [[trajectory.harmonics]]; or file = "cycle.csv" (one measured cycle)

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
    kind = "digital-ade-nftsm"    # or "ade-nftsm", "nftsm", "computed-torque", "smc"
    force_limit = 200.0           # N, a number or 6 numbers; default none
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

    [supervisor]                  # safety supervisor (docs/safety.md; needs mode = "sampled"):
    pose_max = [inf, 0.50, inf, inf, inf, inf]   # m, rad: workspace box (default unbounded)
    rate_max = [0.5, 0.5, 0.5, 2.0, 2.0, 2.0]    # m/s, rad/s
    force_max = 1000.0            # N, largest force demand (a number or 6)
    condition_max = 100.0         # largest kappa (default the warning threshold)
    deceleration = [5, 5, 5, 10, 10, 10]         # m/s^2, rad/s^2 of the stop
    estop_time = 12.0             # s, the e-stop is pressed (default never)
    # also pose_min, pose_margin, stroke_min, stroke_max, stroke_margin (docs/safety.md)

    [simulation]
    mode = "sampled"              # or "continuous" (digital-ade-nftsm then runs its h -> 0
                                  # limit: the continuous law with the gains designed for step)
    step = 0.001                  # s: sampling period h (sampled) or recording step

Controller gain tables take the fields of the kind's parameter dataclass:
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

from .._config import ConfigTable, dumps
from ..control import (
    AdeNftsm,
    AdeNftsmParameters,
    BoundaryLayerSmc,
    BoundaryLayerSmcParameters,
    ComputedTorqueParameters,
    ComputedTorquePD,
    Controller,
    DigitalAdeNftsm,
    DigitalAdeNftsmParameters,
    Nftsm,
    NftsmParameters,
)
from ..errors import ParameterError, ScenarioError
from ..hardware.actuation import Actuation
from ..hardware.sensing import SensingParameters
from ..inputs.disturbances import (
    CsvDisturbance,
    Disturbance,
    NoDisturbance,
    SinusoidDisturbance,
    StepDisturbance,
    SumDisturbance,
)
from ..inputs.gait import read_gait_table
from ..inputs.trajectories import (
    AffineSinusoidTrajectory,
    CsvTrajectory,
    Sinusoid,
    Trajectory,
    paper_section52,
)
from ..model.mechanism import Mechanism, ModelError
from ..model.parameters import MechanismParameters
from ..safety import Supervised, SupervisorLimits
from ..sim.simulation import Observer, Progress, SimulationResult, simulate
from ..tables import read_input_text

__all__ = ["Scenario", "load_scenario", "builtin_scenarios", "CONTROLLER_KINDS", "MODES", "BUILTIN_DIR"]

#: Folder of the built-in scenario files.
BUILTIN_DIR = Path(__file__).with_name("builtin")
#: Simulation modes of :func:`pus6.sim.simulation.simulate`.
MODES = ("sampled", "continuous")
#: Default controller, simulation mode and step (s).
DEFAULT_CONTROLLER = "digital-ade-nftsm"
DEFAULT_MODE = "sampled"
DEFAULT_STEP = 1e-3

_DIGITAL_SWITCHES = ("predict", "implicit_reaching", "implicit_estimate")
_DIGITAL_DESIGN = ("bandwidth", "damping")


def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


def _digital(model: Mechanism, step: float, gains: dict[str, Any]) -> Controller:
    """Digital ADE-NFTSM for period ``step``: pole placement unless ``k2``/``k3`` are given."""
    gains = dict(gains)
    switches = {k: gains.pop(k) for k in _DIGITAL_SWITCHES if k in gains}
    design = {k: gains.pop(k) for k in _DIGITAL_DESIGN if k in gains}
    if "k2" in gains or "k3" in gains:
        if design:
            raise ParameterError("give either k2 and k3 or bandwidth and damping, not both")
        params = DigitalAdeNftsmParameters(period=step, gains=AdeNftsmParameters(**gains), **switches)
    else:
        params = DigitalAdeNftsmParameters.for_period(step, base=AdeNftsmParameters(**gains), **design)
        params = dataclasses.replace(params, **switches)
    return DigitalAdeNftsm(model, params=params)


@dataclasses.dataclass(frozen=True)
class _ControllerKind:
    """How to build one controller kind from its gains table."""

    build: Callable[[Mechanism, float, dict[str, Any]], Controller]
    gain_keys: tuple[str, ...]
    switch_keys: tuple[str, ...] = ()


#: Controller kinds of the ``[controller]`` table.
CONTROLLER_KINDS: dict[str, _ControllerKind] = {
    "digital-ade-nftsm": _ControllerKind(
        _digital, _field_names(AdeNftsmParameters) + _DIGITAL_DESIGN, _DIGITAL_SWITCHES
    ),
    "ade-nftsm": _ControllerKind(
        lambda m, h, g: AdeNftsm(m, AdeNftsmParameters(**g)), _field_names(AdeNftsmParameters)
    ),
    "nftsm": _ControllerKind(lambda m, h, g: Nftsm(m, NftsmParameters(**g)), _field_names(NftsmParameters)),
    "computed-torque": _ControllerKind(
        lambda m, h, g: ComputedTorquePD(m, ComputedTorqueParameters(**g)), _field_names(ComputedTorqueParameters)
    ),
    "smc": _ControllerKind(
        lambda m, h, g: BoundaryLayerSmc(m, BoundaryLayerSmcParameters(**g)), _field_names(BoundaryLayerSmcParameters)
    ),
}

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
            trajectory, path = read_gait_table(table, lambda reader: _read_file(table, base_dir, reader))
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


#: Keys of ``[sensing]`` besides ``ideal``, with their defaults (:class:`SensingParameters`).
_SENSING_NUMBERS = ("resolution", "noise_std", "cutoff")
_SENSING_COUNTS = ("seed", "delay_samples")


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
        with table.checking(key):
            SensingParameters(ideal=False, **{key: value})
    return SensingParameters(ideal=ideal, **values)


#: ``[supervisor]`` keys: the workspace box (numbers or 6, infinite allowed), the other
#: per-axis limits (a number or 6) and single numbers; the fields of :class:`SupervisorLimits`.
_SUPERVISOR_BOX = ("pose_min", "pose_max")
_SUPERVISOR_GAINS = ("pose_margin", "rate_max", "force_max", "deceleration")
_SUPERVISOR_NUMBERS = ("stroke_min", "stroke_max", "stroke_margin", "condition_max", "estop_time")


def _read_supervisor(table: ConfigTable | None) -> dict[str, Any] | None:
    """``[supervisor]``: None when absent (no supervisor), else the limits given (the others
    take their defaults, :meth:`Scenario.supervisor_limits`)."""
    if table is None:
        return None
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
    return values


#: ``[actuation]`` keys: per-actuator values (a number or 6) and single numbers.
_ACTUATION_GAINS = ("force_limit", "speed_limit", "coulomb_friction", "viscous_friction")
_ACTUATION_NUMBERS = ("speed_limit_gain", "stroke_min", "stroke_max", "current_loop_bandwidth", "friction_velocity")


def _read_actuation(table: ConfigTable | None) -> Actuation | None:
    """``[actuation]``: None when absent (ideal actuators); every key left out is ideal."""
    if table is None:
        return None
    values: dict[str, Any] = {key: table.gain(key) for key in _ACTUATION_GAINS if table.has(key)}
    values.update({key: table.number(key) for key in _ACTUATION_NUMBERS if table.has(key)})
    table.allow(*_ACTUATION_GAINS, *_ACTUATION_NUMBERS)
    table.finish()
    for key, value in values.items():
        if key not in ("stroke_min", "stroke_max"):
            with table.checking(key):
                Actuation(**{key: value})
    with table.checking("stroke_min" if "stroke_min" in values else "stroke_max"):
        return Actuation(**values)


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
class _Settings:
    """Everything read from a scenario's tables (see :func:`_read_settings`)."""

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


#: Name of the copy of the trajectory CSV file in a results folder.
TRAJECTORY_COPY = "input-trajectory.csv"


def _disturbance_copy(n: int) -> str:
    """Name of the copy of the CSV file of the ``n``-th (1-based) disturbance table."""
    return f"input-disturbance-{n}.csv"


def _input_copies(data: dict[str, Any]) -> dict[str, tuple[dict[str, Any], str]]:
    """The tables of ``data`` (normalised: disturbances as a list) that read a CSV file, by the
    name of its copy in a results folder: ``(table, absolute path)``."""
    found = {}
    if data["trajectory"].get("kind") in ("csv", "gait") and "file" in data["trajectory"]:
        found[TRAJECTORY_COPY] = (data["trajectory"], data["trajectory"]["file"])
    for n, table in enumerate(data.get("disturbance", []), start=1):
        if table.get("kind") == "csv":
            found[_disturbance_copy(n)] = (table, table["file"])
    return found


def _read_settings(data: dict[str, Any], source: str, base_dir: Path) -> _Settings:
    """Read and check every table of a parsed scenario (unknown keys included)."""
    root = ConfigTable(copy.deepcopy(data), source)
    default_name = Path(source).stem if source.endswith(".toml") else "scenario"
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
    actuation = _read_actuation(root.table("actuation") if root.has("actuation") else None)
    supervisor = _read_supervisor(root.table("supervisor") if root.has("supervisor") else None)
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
    for copy_name, (_, path) in _input_copies(normalised).items():
        try:
            inputs[copy_name] = Path(path).read_bytes()
        except OSError as exc:
            raise ScenarioError(f"{source}: cannot read {path} again: {exc.strerror or exc}") from None
    return _Settings(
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
    )


# ---------------------------------------------------------------------- the scenario
@dataclasses.dataclass(frozen=True, eq=False)
class Scenario:
    """A closed-loop simulation set-up (see the module docstring for the TOML schema).

    Build it with :meth:`from_file`, :meth:`from_text` or :func:`load_scenario`; change the
    run settings with :meth:`with_overrides`. Construction checks everything, including
    that every configured controller can be built and the start pose is reachable.

    Parameters
    ----------
    data : dict
        The parsed TOML document.
    source : str
        Where it was read from (a file path or ``"<text>"``), for messages.
    base_dir : pathlib.Path
        Folder against which relative file paths in the scenario are resolved.
    text : str
        The TOML text as read (kept for the record).
    overrides : dict
        Run settings changed after reading (``controller``, ``step``, ``mode``,
        ``duration``); named in messages and in :meth:`to_toml`.

    Raises
    ------
    ScenarioError
        Naming the source, the key and the problem.
    """

    data: dict[str, Any]
    source: str = "<text>"
    base_dir: Path = dataclasses.field(default_factory=Path.cwd)
    text: str = ""
    overrides: dict[str, Any] = dataclasses.field(default_factory=dict)
    _s: _Settings = dataclasses.field(init=False, repr=False)

    def __post_init__(self) -> None:
        where = self.source
        if self.overrides:
            where += " with " + ", ".join(f"{k}={v}" for k, v in self.overrides.items())
        object.__setattr__(self, "_s", _read_settings(self.data, where, self.base_dir))
        self._check_consistency(ConfigTable(self.data, where))

    def _check_consistency(self, root: ConfigTable) -> None:
        """Checks across tables: whole steps, spans covering the run, buildable controllers,
        a reachable start pose the actuators can hold."""
        s = self._s
        n = round(s.duration / s.step)
        if s.step > s.duration * (1.0 + 1e-12):
            raise root.error("duration", f"the step {s.step:g} s is larger than the duration {s.duration:g} s")
        if n < 1 or abs(n * s.step - s.duration) > 1e-9 * max(1.0, s.duration):
            raise root.error("duration", f"{s.duration:g} s is not a whole number of steps of {s.step:g} s")
        for key, (start, end) in (("trajectory", s.trajectory.time_span), ("disturbance", s.disturbance.time_span)):
            if start > 0.0 or end < s.duration * (1.0 - 1e-12):
                raise root.error(
                    key, f"defined for t in [{start:g}, {end:g}] s, not for the whole run [0, {s.duration:g}] s"
                )
        if not s.sensing.ideal and s.mode != "sampled":
            raise root.error("sensing", f"encoder feedback (ideal = false) needs simulation mode 'sampled', not {s.mode!r}")
        if s.actuation is not None and s.mode != "sampled":
            raise root.error(
                "actuation", f"the drives hold a sampled force command: needs simulation mode 'sampled', not {s.mode!r}"
            )
        if s.supervisor is not None and s.mode != "sampled":
            raise root.error(
                "supervisor", f"the supervisor acts at the samples: needs simulation mode 'sampled', not {s.mode!r}"
            )
        if s.supervisor is not None:
            with root.checking("supervisor"):
                self.supervisor_limits()
        for kind in dict.fromkeys((s.controller_kind, *s.gains)):
            with root.table("controller", {}).checking(kind):
                self.controller(kind)
        start_key = "trajectory" if s.x0 is None else "initial.x"
        start = s.trajectory.evaluate(0.0).x if s.x0 is None else s.x0
        with root.checking(start_key):
            self.plant().inverse_kinematics(start)
        if s.actuation is not None:
            with root.checking("actuation"):
                s.actuation.check_stroke(start, self.plant().inverse_kinematics(start), f" at the start ({start_key})")
        if s.force_limit is not None:
            self._check_holding(root, start, s.force_limit, "controller.force_limit")
        if s.actuation is not None and np.isfinite(s.actuation.force_limit).any():
            self._check_holding(root, start, s.actuation.force_limit, "actuation.force_limit")

    def _check_holding(self, root: ConfigTable, pose: np.ndarray, force_limit: Any, key: str) -> None:
        """Refuse a force limit (N, at ``key``) below the force that holds the plant (payload
        included) still against gravity at ``pose``: such a run could only fall."""
        limit = np.broadcast_to(np.asarray(force_limit, dtype=float), (6,))
        with root.checking(key):
            hold = np.abs(self.plant().inverse_dynamics(pose, np.zeros(6), np.zeros(6)))
        short = np.flatnonzero(hold > limit)
        if short.size:
            i = int(short[np.argmax(hold[short] - limit[short])])
            mass = self._s.plant_params.payload_mass
            load = f"with the payload of {mass:g} kg " if mass > 0 else ""
            raise root.error(
                key,
                f"actuator {i + 1} must push {hold[i]:.4g} N to hold the platform {load}still at the start pose, "
                f"more than its force limit {limit[i]:g} N: the actuators cannot carry this load",
            )

    # ------------------------------------------------------------------ settings
    @property
    def name(self) -> str:
        """Scenario name (result folder names; the paper's numbers are found by it)."""
        return self._s.name

    @property
    def description(self) -> str:
        return self._s.description

    @property
    def duration(self) -> float:
        """Simulated time (s)."""
        return self._s.duration

    @property
    def controller_kind(self) -> str:
        """One of :data:`CONTROLLER_KINDS`."""
        return self._s.controller_kind

    @property
    def mode(self) -> str:
        """``"sampled"`` or ``"continuous"``."""
        return self._s.mode

    @property
    def step(self) -> float:
        """Sampling period ``h`` (sampled) or recording step (continuous) (s)."""
        return self._s.step

    @property
    def actuation(self) -> Actuation | None:
        """The drives (``[actuation]``, :mod:`pus6.hardware.actuation`); None: ideal actuators."""
        return self._s.actuation

    @property
    def sensing(self) -> SensingParameters:
        """What the controller sees (``[sensing]``, :mod:`pus6.hardware.sensing`)."""
        return self._s.sensing

    @property
    def initial_state(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """``(x0, x_dot0)`` (m, rad; m/s, rad/s); ``None`` means the reference at ``t = 0``."""
        return self._s.x0, self._s.x_dot0

    @property
    def step_times(self) -> tuple[float, ...]:
        """Times (s) at which the disturbance jumps, within the run."""
        return tuple(t for t in self._s.disturbance.step_times if 0.0 < t < self.duration)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_text(cls, text: str, source: str = "<text>", base_dir: str | Path | None = None) -> Scenario:
        """Read a scenario from TOML text; relative file paths are taken from ``base_dir``
        (default the current folder)."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
        return cls(data, source, Path(base_dir) if base_dir is not None else Path.cwd(), text)

    @classmethod
    def from_file(cls, path: str | Path) -> Scenario:
        """Read a scenario file (relative paths inside it are relative to its folder)."""
        path = Path(path)
        return cls.from_text(read_input_text(path, "scenario file"), str(path), path.parent)

    def with_overrides(
        self,
        *,
        controller: str | None = None,
        step: float | None = None,
        mode: str | None = None,
        duration: float | None = None,
    ) -> Scenario:
        """A copy with some run settings changed (``None`` keeps the scenario's value).

        Raises
        ------
        ScenarioError
            If the changed scenario is inconsistent (e.g. a duration that is not a whole
            number of steps); the message lists the overrides.
        """
        changes = {
            key: value
            for key, value in (("controller", controller), ("step", step), ("mode", mode), ("duration", duration))
            if value is not None
        }
        if not changes:
            return self
        data = copy.deepcopy(self.data)
        if controller is not None:
            data.setdefault("controller", {})["kind"] = controller
        for key in ("step", "mode"):
            if key in changes:
                data.setdefault("simulation", {})[key] = changes[key]
        if duration is not None:
            data["duration"] = duration
        return Scenario(data, self.source, self.base_dir, self.text, {**self.overrides, **changes})

    # ------------------------------------------------------------------ the objects of a run
    def plant(self) -> Mechanism:
        """The true mechanism: parameters, payload and modelling error of the scenario."""
        return Mechanism(self._s.plant_params, euler_rates=self._s.euler_rates, model_error=self._s.model_error)

    def model(self) -> Mechanism:
        """The controller's nominal model (no modelling error; the payload as far as known)."""
        return Mechanism(self._s.model_params, euler_rates=self._s.euler_rates)

    def controller(self, kind: str | None = None, step: float | None = None) -> Controller:
        """A controller of ``kind`` (default the scenario's) for period ``step`` (default the
        scenario's), with its gains table and the force limit, on the nominal model."""
        kind = self.controller_kind if kind is None else kind
        if kind not in CONTROLLER_KINDS:
            raise ScenarioError(
                f"{self.source}: unknown controller kind {kind!r}; expected one of {', '.join(CONTROLLER_KINDS)}"
            )
        gains = self._s.gains.get(kind, {})
        with ConfigTable(self.data, self.source, "controller").checking(kind):
            built = CONTROLLER_KINDS[kind].build(self.model(), self.step if step is None else step, gains)
        limit = self._s.force_limit
        built = built if limit is None else built.with_force_limit(limit)
        limits = self.supervisor_limits()
        return built if limits is None else Supervised(built, limits)

    def supervisor_limits(self) -> SupervisorLimits | None:
        """The safety supervisor's limits (``[supervisor]``, :mod:`pus6.safety`); None without one.

        Limits not given take their defaults: the stroke of the model's mechanism, narrowed to
        the drives' end stops of ``[actuation]``, and its conditioning warning threshold."""
        if self._s.supervisor is None:
            return None
        model = self.model()
        stroke_min, stroke_max = model.params.stroke_min, model.params.stroke_max
        if self._s.actuation is not None:
            stroke_min = max(stroke_min, self._s.actuation.stroke_min)
            stroke_max = min(stroke_max, self._s.actuation.stroke_max)
        values = {"stroke_min": stroke_min, "stroke_max": stroke_max, **self._s.supervisor}
        return SupervisorLimits.for_mechanism(model, **values)

    def gains(self, kind: str | None = None) -> dict[str, Any]:
        """The gains table given for controller ``kind`` (default the scenario's); empty if none."""
        return dict(self._s.gains.get(self.controller_kind if kind is None else kind, {}))

    @property
    def force_limit(self) -> float | np.ndarray | None:
        """Actuator force limit (N), a number or 6 numbers; None when unlimited."""
        return self._s.force_limit

    def trajectory(self) -> Trajectory:
        """The desired trajectory."""
        return self._s.trajectory

    def disturbance(self) -> Disturbance:
        """The external wrench (sum of the ``[[disturbance]]`` tables)."""
        return self._s.disturbance

    def run(
        self,
        progress: Progress | None = None,
        observer: Observer | None = None,
        stop: Callable[[], bool] | None = None,
        loop: str = "auto",
        **overrides: Any,
    ) -> SimulationResult:
        """Simulate the scenario (:func:`pus6.sim.simulation.simulate`).

        Parameters
        ----------
        progress : callable, optional
            Called with the completed fraction (0..1) from time to time.
        observer : callable, optional
            Called with each recorded sample (:data:`pus6.sim.simulation.Observer`).
        stop : callable, optional
            Polled between samples; True ends the run early (e.g. a
            :class:`pus6.sim.interrupt.StopRequest`).
        loop : {"auto", "python", "compiled"}
            Which loop runs a sampled run (:func:`pus6.sim.simulation.simulate`, :mod:`pus6.sim.compiled`).
        **overrides
            ``controller``, ``step``, ``mode``, ``duration`` as in :meth:`with_overrides`.
        """
        scenario = self.with_overrides(**overrides)
        x0, x_dot0 = scenario.initial_state
        return simulate(
            scenario.plant(),
            scenario.controller(),
            scenario.trajectory(),
            scenario.duration,
            disturbance=scenario.disturbance(),
            x0=x0,
            x_dot0=x_dot0,
            mode=scenario.mode,
            step=scenario.step,
            progress=progress,
            observer=observer,
            stop=stop,
            sensing=scenario.sensing,
            actuation=scenario.actuation,
            loop=loop,
        )

    # ------------------------------------------------------------------ output
    def input_files(self) -> dict[str, bytes]:
        """The CSV files the scenario reads (trajectory, disturbances), as read, by the name of
        their copy in a results folder: ``input-trajectory.csv`` and ``input-disturbance-<n>.csv``
        for the ``n``-th ``[[disturbance]]`` table."""
        return dict(self._s.inputs)

    def to_toml(self, inputs_beside: bool = False) -> str:
        """The scenario as TOML text, overrides applied; reading it back gives the same scenario.

        Parameters
        ----------
        inputs_beside : bool
            Name the CSV files by the relative names of their copies (:meth:`input_files`),
            for a TOML file written beside those copies; default: their absolute paths.
        """
        header = [f"# pus6 scenario {self.name!r}, from {self.source}"]
        if self.overrides:
            header.append("# overrides: " + ", ".join(f"{k} = {v}" for k, v in self.overrides.items()))
        data = copy.deepcopy(self._s.data)
        if inputs_beside:
            for name, (table, path) in _input_copies(data).items():
                table["file"] = name
                header.append(f"# {name}: a copy of {path}")
        return "\n".join(header) + "\n" + dumps(data)

    def __repr__(self) -> str:
        return (
            f"Scenario(name={self.name!r}, duration={self.duration:g} s, controller={self.controller_kind!r}, "
            f"mode={self.mode!r}, step={self.step:g} s)"
        )


def builtin_scenarios() -> dict[str, Path]:
    """Built-in scenario names and their files (``paper-case1``, ``paper-case2``, ...)."""
    return {path.stem: path for path in sorted(BUILTIN_DIR.glob("*.toml"))}


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A scenario from a file path or a built-in name.

    A string ending in ``.toml`` or naming an existing file is read as a file; otherwise it
    must be a built-in name (:func:`builtin_scenarios`).

    Raises
    ------
    ScenarioError
        For an unknown name, a missing file or a malformed scenario.
    """
    text = str(name_or_path)
    path = Path(name_or_path)
    if text.endswith(".toml") or path.is_file():
        return Scenario.from_file(path)
    builtins = builtin_scenarios()
    if text not in builtins:
        raise ScenarioError(
            f"no scenario file or built-in scenario named {text!r}; built-ins: {', '.join(builtins) or 'none'}"
        )
    return Scenario.from_file(builtins[text])
