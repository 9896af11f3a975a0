"""The scenario model: :class:`Scenario`, everything one closed-loop run needs.

A :class:`Scenario` names the desired trajectory, the external disturbance, the modelling
error, the payload and other mechanism changes, the initial state, the duration, the
controller and the simulation mode. :func:`load_scenario` reads it from a file or from a
built-in name (``paper-case1``, ``paper-case2``: the paper's Section 5.2, SPEC.md §6;
``gait-td-7y``, ``gait-cp-7y``, ``gait-fast-12y``: children's pelvic gait with encoders and
drives, docs/gait-scenarios.md; see :func:`builtin_scenarios`); :meth:`Scenario.run` simulates it with
:func:`pus6.sim.simulation.simulate`, and :meth:`Scenario.cosimulation_setup` hands a co-simulation
master (:mod:`pus6.fmi`) what it needs in one record.

The TOML schema and the reading of every table are in :mod:`pus6.scenario.reader`; any problem
raises :class:`~pus6.errors.ScenarioError` naming the file, the key and the problem.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .._config import ConfigTable, dumps
from ..control import Controller
from ..errors import ScenarioError, ScenarioWarning
from ..hardware.actuation import Actuation
from ..hardware.sensing import SensingParameters
from ..inputs.disturbances import Disturbance
from ..inputs.gait_measured import MeasuredGaitTrajectory
from ..inputs.trajectories import Trajectory
from ..interaction import ChildCoupling
from ..model.dynamics import MAX_RK4_STEP
from ..model.mechanism import Mechanism
from ..safety import Supervised, SupervisorLimits
from ..safety.limits import DEFAULT_FORCE_MAX, TRACKING_RATE_TIME, tracking_limits
from ..sim.recording import Observer, Progress, SimulationResult
from ..sim.simulation import simulate
from ..tables import read_input_text
from ..validation import format_values
from .reader import CONTROLLER_KINDS, DEFAULT_FORCE_LIMIT, Settings, input_copies, parse_toml, read_settings
from .tolerance import ClinicalTolerance

__all__ = ["Scenario", "CoSimulationSetup", "load_scenario", "builtin_scenarios", "BUILTIN_DIR"]

#: Folder of the built-in scenario files.
BUILTIN_DIR = Path(__file__).with_name("builtin")


@dataclasses.dataclass(frozen=True)
class CoSimulationSetup:
    """What a co-simulation master needs of a scenario, in one record: :meth:`Scenario.cosimulation_setup`.

    :func:`pus6.fmi.parameters.setup_parameters` maps it to the FMUs' parameters and
    :func:`pus6.fmi.master.cosimulate` runs it.

    Attributes
    ----------
    name : str
        The scenario's name (the scenario FMU knows the paper cases by it).
    step : float
        Communication step ``h`` (s), the controller's sampling period.
    plant : Mechanism
        The true mechanism (:meth:`Scenario.plant`).
    model : Mechanism
        The controller's nominal model (:meth:`Scenario.model`).
    x0 : numpy.ndarray, shape (6,)
        Initial pose (m, rad): the scenario's, else the reference at ``t = 0``.
    x_dot0 : numpy.ndarray, shape (6,)
        Initial rate (m/s, rad/s): the scenario's, else the reference's at ``t = 0``.
    controller_kind : str
        One of :data:`~pus6.scenario.CONTROLLER_KINDS`.
    gains : dict
        The gains table given for that kind (:meth:`Scenario.gains`; empty: its defaults).
    force_limit : numpy.ndarray, shape (6,)
        Actuator force limits (N); ``inf`` for an actuator without a limit.
    controller : Controller
        The scenario's controller for period ``step`` (:meth:`Scenario.controller`); a
        :class:`~pus6.safety.Supervised` when the scenario has a ``[supervisor]``.
    supervisor : SupervisorLimits or None
        The supervisor's limits (:meth:`Scenario.supervisor_limits`); None without one.
    sensing : SensingParameters
        What the controller sees (``[sensing]``).
    actuation : Actuation or None
        The drives (``[actuation]``); None for ideal actuators.
    trajectory : Trajectory
        The desired trajectory.
    disturbance : Disturbance
        The external wrench (N, N m).
    child : ChildCoupling or None
        The child in the loop (``[child]``); None without.
    child_scenario : str
        With the child, the scenario as TOML text at this step (the plant and controller FMUs' ``child_scenario``
        parameter); ``""`` without.
    """

    name: str
    step: float
    plant: Mechanism
    model: Mechanism
    x0: np.ndarray
    x_dot0: np.ndarray
    controller_kind: str
    gains: dict[str, Any]
    force_limit: np.ndarray
    controller: Controller
    supervisor: SupervisorLimits | None
    sensing: SensingParameters
    actuation: Actuation | None
    trajectory: Trajectory
    disturbance: Disturbance
    child: ChildCoupling | None = None
    child_scenario: str = ""


@dataclasses.dataclass(frozen=True, eq=False)
class Scenario:
    """A closed-loop simulation set-up (the TOML schema: :mod:`pus6.scenario.reader`).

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
    _s: Settings = dataclasses.field(init=False, repr=False)

    def __post_init__(self) -> None:
        where = self.source
        if self.overrides:
            where += " with " + ", ".join(f"{k}={v}" for k, v in self.overrides.items())
        default_name = Path(self.source).stem if self.source.endswith(".toml") else "scenario"
        object.__setattr__(self, "_s", read_settings(self.data, where, self.base_dir, default_name))
        self._check_consistency(ConfigTable(self.data, where))

    def _check_consistency(self, root: ConfigTable) -> None:
        """Checks across tables: whole steps, spans covering the run, buildable controllers,
        a reachable start pose the actuators can hold (a warning if only the default force limit
        cannot)."""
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
        if s.child is not None:
            self._check_child(root)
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
        if s.force_limit_origin == "controller.force_limit":
            self._check_holding(root, start, s.force_limit, "controller.force_limit")
        if s.actuation is not None and np.isfinite(s.actuation.force_limit).any():
            self._check_holding(root, start, s.actuation.force_limit, "actuation.force_limit")
        if s.force_limit_origin == DEFAULT_FORCE_LIMIT and not self.overrides:  # the overrides keep load and limit
            self._warn_holding(start)

    def _check_child(self, root: ConfigTable) -> None:
        """What the child in the loop needs of the rest: sampled mode, steps of at most 1 ms, a measured
        normative gait (:mod:`pus6.sim.child_loop`)."""
        s = self._s
        if s.mode != "sampled":
            raise root.error("child", f"the child in the loop needs simulation mode 'sampled', not {s.mode!r}")
        if s.step > MAX_RK4_STEP * (1 + 1e-12):
            raise root.error("simulation", f"the child in the loop takes steps of at most {MAX_RK4_STEP:g} s, "
                                           f"got {s.step:g} s")
        if not isinstance(s.trajectory, MeasuredGaitTrajectory):
            raise root.error("trajectory", 'the child in the loop needs a measured gait ([trajectory] kind = "gait", '
                                           'shape = "measured"): the normative gait of the assistance')

    def _holding_shortfall(
        self, root: ConfigTable, pose: np.ndarray, force_limit: Any, key: str
    ) -> tuple[str, float] | None:
        """The actuator whose force (N) to hold the plant (payload included) still against gravity
        at ``pose`` exceeds its ``force_limit`` (N, at ``key``) the most: ``"actuator i must push F
        N to hold the platform ... still at the start pose"`` and its limit (N); None if none does."""
        limit = np.broadcast_to(np.asarray(force_limit, dtype=float), (6,))
        with root.checking(key):
            hold = np.abs(self.plant().inverse_dynamics(pose, np.zeros(6), np.zeros(6)))
        short = np.flatnonzero(hold > limit)
        if not short.size:
            return None
        i = int(short[np.argmax(hold[short] - limit[short])])
        mass = self._s.plant_params.payload_mass
        load = f"with the payload of {mass:g} kg " if mass > 0 else ""
        what = f"actuator {i + 1} must push {hold[i]:.4g} N to hold the platform {load}still at the start pose"
        return what, float(limit[i])

    def _check_holding(self, root: ConfigTable, pose: np.ndarray, force_limit: Any, key: str) -> None:
        """Refuse a force limit (N, at ``key``) below the force that holds the plant (payload
        included) still against gravity at ``pose``: such a run could only fall."""
        shortfall = self._holding_shortfall(root, pose, force_limit, key)
        if shortfall is not None:
            what, limit = shortfall
            raise root.error(key, f"{what}, more than its force limit {limit:g} N: the actuators cannot carry this load")

    def _warn_holding(self, pose: np.ndarray) -> None:
        """Warn (:class:`~pus6.errors.ScenarioWarning`) when the default force limit, the drives'
        rating :data:`~pus6.hardware.actuation.RATED_FORCE` (N), cannot hold the plant still at
        ``pose``: the run saturates and falls (a limit given in the file is refused instead). Once,
        for the scenario as read: :meth:`with_overrides` changes neither the load nor the limit."""
        root = ConfigTable(self.data, self.source)
        shortfall = self._holding_shortfall(root, pose, self._s.force_limit, "controller.force_limit")
        if shortfall is not None:
            what, limit = shortfall
            message = (
                f"{what}, more than the default force limit {limit:g} N (the drives' rating pus6 assumes without "
                "a force_limit in [controller] or [actuation], docs/actuation.md): the forces saturate and the "
                "platform cannot be held; give the force limit of the real drives"
            )
            warnings.warn(str(root.error("controller.force_limit", message)), ScenarioWarning, stacklevel=2)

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
    def tolerance(self) -> ClinicalTolerance:
        """The clinical tolerance of the tracking error (``[clinical]``, :mod:`pus6.scenario.tolerance`)."""
        return self._s.tolerance

    @property
    def child(self) -> ChildCoupling | None:
        """The child in the loop (``[child]`` and the tables beside it, :mod:`pus6.interaction`); None: none."""
        return self._s.child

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
        return cls(parse_toml(text, source), source, Path(base_dir) if base_dir is not None else Path.cwd(), text)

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

        Limits not given take their defaults: the sliders' travel (:meth:`travel_limits`: the
        mechanism's stroke narrowed to the drives' end stops of ``[actuation]``), the model's
        conditioning warning threshold, the force limit of the drives' rating (``[actuation]
        force_limit``), the saturation at the controller's force limit (:attr:`force_limit`) and
        the tracking-error limits of the clinical tolerance (``[clinical]``,
        :func:`pus6.safety.limits.tracking_limits`; the rate limit from the pose limit in effect)."""
        if self._s.supervisor is None:
            return None
        given = self._s.supervisor
        stroke_min, stroke_max = self.travel_limits()
        values: dict[str, Any] = {"stroke_min": stroke_min, "stroke_max": stroke_max}
        if self._s.actuation is not None:  # the drives' rating where they have one
            rating = np.asarray(self._s.actuation.force_limit, dtype=float)
            values["force_max"] = np.where(np.isfinite(rating), rating, DEFAULT_FORCE_MAX)
        values["saturation_force"] = given.get("force_max", values.get("force_max", DEFAULT_FORCE_MAX))
        if self._s.force_limit is not None:
            values["saturation_force"] = self._s.force_limit
        tolerance = self._s.tolerance
        values.update(tracking_limits(1e-3 * tolerance.position_mm, math.radians(tolerance.angle_deg)))
        if "tracking_max" in given:
            values["tracking_rate_max"] = np.asarray(given["tracking_max"], dtype=float) / TRACKING_RATE_TIME
        return SupervisorLimits.for_mechanism(self.model(), **{**values, **given})

    def travel_limits(self) -> tuple[float, float]:
        """``(stroke_min, stroke_max)`` (m): the sliders' travel, the mechanism's stroke
        (``[mechanism]``, the same for the plant and the model) narrowed to the drives' end stops
        of ``[actuation]``; ``-inf``/``inf`` where neither bounds it."""
        params = self._s.plant_params
        stroke_min, stroke_max = params.stroke_min, params.stroke_max
        if self._s.actuation is not None:
            stroke_min = max(stroke_min, self._s.actuation.stroke_min)
            stroke_max = min(stroke_max, self._s.actuation.stroke_max)
        return stroke_min, stroke_max

    def gains(self, kind: str | None = None) -> dict[str, Any]:
        """The gains table given for controller ``kind`` (default the scenario's); empty if none."""
        return dict(self._s.gains.get(self.controller_kind if kind is None else kind, {}))

    @property
    def force_limit(self) -> float | np.ndarray | None:
        """Actuator force limit (N) of the controller, a number or 6 numbers; None when unlimited.

        ``[controller] force_limit``; without it, in a scenario with drives (``[actuation]``) or a
        payload, the drives' rating: ``[actuation] force_limit``, else
        :data:`~pus6.hardware.actuation.RATED_FORCE` (:attr:`force_limit_origin`)."""
        return self._s.force_limit

    @property
    def force_limit_origin(self) -> str | None:
        """Where :attr:`force_limit` comes from: ``"controller.force_limit"``, ``"actuation.force_limit"``
        (the drives' rating), ``"default"`` (:data:`~pus6.hardware.actuation.RATED_FORCE`) or None (no limit)."""
        return self._s.force_limit_origin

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
            child=scenario.child,
            loop=loop,
        )

    def cosimulation_setup(self, step: float | None = None) -> CoSimulationSetup:
        """Everything a co-simulation master needs of the scenario at communication step ``step``
        (s; default the scenario's step), in one record (:class:`CoSimulationSetup`)."""
        h = self.step if step is None else float(step)
        child_scenario = self.with_overrides(step=h).to_toml() if self.child is not None else ""
        x0, x_dot0 = self.initial_state
        start = self.trajectory().evaluate(0.0)
        limit = np.inf if self.force_limit is None else self.force_limit
        return CoSimulationSetup(
            name=self.name,
            step=h,
            plant=self.plant(),
            model=self.model(),
            x0=start.x if x0 is None else x0,
            x_dot0=start.x_dot if x_dot0 is None else x_dot0,
            controller_kind=self.controller_kind,
            gains=self.gains(),
            force_limit=np.broadcast_to(np.asarray(limit, dtype=float), (6,)).copy(),
            controller=self.controller(step=h),
            supervisor=self.supervisor_limits(),
            sensing=self.sensing,
            actuation=self.actuation,
            trajectory=self.trajectory(),
            disturbance=self.disturbance(),
            child=self.child,
            child_scenario=child_scenario,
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
        if self.force_limit_origin in (DEFAULT_FORCE_LIMIT, "actuation.force_limit"):
            limit = np.broadcast_to(np.asarray(self.force_limit, dtype=float), (6,))
            shown = f"{limit[0]:g}" if np.all(limit == limit[0]) else format_values(limit)
            rating = "[actuation] force_limit" if self.force_limit_origin != DEFAULT_FORCE_LIMIT else "RATED_FORCE"
            header.append(f"# [controller] force_limit: {shown} N by default, the drives' rating ({rating})")
        data = copy.deepcopy(self._s.data)
        if inputs_beside:
            for name, (table, path) in input_copies(data).items():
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
