"""Gain tuning on the sweep machinery: a space-filling search with a robust, multi-objective cost.

For each scenario, :func:`tune` runs one sweep (:func:`pus6.sweeps.engine.run_sweep`) whose
points are every pair of a *design* (values of the controller's design parameters,
:data:`DESIGN_SPACES`) and a *plant* (the scenario's own, then perturbed plants with the
modelling errors ``eps_M``, ``eps_C``, ``eps_G`` drawn independently and uniformly in
``[-perturbation, +perturbation]``). The designs are the controller's defaults followed by a
scrambled Latin hypercube (``scipy.stats.qmc.LatinHypercube``) over the design space, uniform
in the logarithm of the scale parameters. Each design is scored by its worst run over all
plants and scenarios:

``error``
    ``max(max_abs_position_error_m / 1 mm, max_abs_angle_error_rad / 1 mrad)`` (-): the larger
    of the worst position error in mm and the worst angle error in mrad.
``force_variation``
    ``force_total_variation_N / duration_s`` (N/s): the chattering of the commanded forces.
``saturation``
    ``saturated_fraction`` (0..1): the share of samples at the force limit (0 without one).

A design is *feasible* when every one of its runs is stable (status ``ok``) — stability over
the set of perturbed plants is a constraint, not a cost. The result is the Pareto front of the
feasible designs over the three objectives (no design of the front is at least as good in all
three and better in one), written with every design's scores.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._config import dumps
from ..control import AdeNftsmParameters
from ..control.digital import DEFAULT_BANDWIDTH, DEFAULT_DAMPING
from ..errors import InputError
from ..scenario import load_scenario
from .engine import SweepOutcome, run_sweep
from .record import SWEEP_COPY, open_sweep_folder
from .spec import sweep_from_text

__all__ = ["Parameter", "DESIGN_SPACES", "Design", "design_points", "plant_points", "tune", "pareto_front",
           "OBJECTIVES", "SCORED_METRICS"]


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One design parameter: its gains-table key, range and scale.

    ``high`` may be a function of the sampling period ``h`` (s), e.g. the bandwidth cap.
    """

    name: str
    low: float
    high: float | Callable[[float], float]
    log: bool = True

    def bounds(self, step: float) -> tuple[float, float]:
        high = self.high(step) if callable(self.high) else self.high
        return self.low, max(float(high), self.low)


#: Design parameters per controller kind: for ``digital-ade-nftsm`` the pole placement's
#: bandwidth (rad/s, up to ``0.8 / h``, the cap of the default design) and damping (-), and the
#: surface weights ``r1`` and ``r2`` (defaults 1.5 and 0.09, the paper's).
DESIGN_SPACES: dict[str, tuple[Parameter, ...]] = {
    "digital-ade-nftsm": (
        Parameter("bandwidth", 20.0, lambda h: 0.8 / h),
        Parameter("damping", 0.4, 1.5, log=False),
        Parameter("r1", 0.5, 5.0),
        Parameter("r2", 0.02, 0.5),
    ),
}
#: Objectives of a design (module docstring), all minimised.
OBJECTIVES = ("error", "force_variation", "saturation")
#: Metrics of a run that score it (:meth:`Design.add`).
SCORED_METRICS = ("max_abs_position_error_m", "max_abs_angle_error_rad", "force_total_variation_N", "duration_s",
                  "saturated_fraction")
#: Error scales: 1 mm and 1 mrad.
_POSITION_SCALE, _ANGLE_SCALE = 1e-3, 1e-3


@dataclasses.dataclass
class Design:
    """One design and its scores over every plant and scenario.

    Attributes
    ----------
    index : int
        0 is the controller's defaults (empty ``values``), 1.. the search's samples.
    values : dict
        Design parameter values by name.
    runs, failed : int
        Runs of the design, and those not ``ok``.
    scores : dict
        Worst value of each of :data:`OBJECTIVES`.
    failures : list of str
        ``"<scenario> plant <n>: <reason>"`` of the failed runs.
    """

    index: int
    values: dict[str, float]
    runs: int = 0
    failed: int = 0
    scores: dict[str, float] = dataclasses.field(default_factory=lambda: dict.fromkeys(OBJECTIVES, 0.0))
    failures: list[str] = dataclasses.field(default_factory=list)

    @property
    def feasible(self) -> bool:
        """Every run stable."""
        return self.runs > 0 and self.failed == 0

    def add(self, row: Mapping[str, Any], where: str) -> None:
        """Account for one run's row."""
        self.runs += 1
        if row["status"] != "ok":
            self.failed += 1
            self.failures.append(f"{where}: {row['status']}: {row.get('stop_reason')}")
            return
        metric = {name: math.nan if row.get(name) is None else row[name] for name in SCORED_METRICS}
        score = {
            "error": max(metric["max_abs_position_error_m"] / _POSITION_SCALE,
                         metric["max_abs_angle_error_rad"] / _ANGLE_SCALE),
            "force_variation": metric["force_total_variation_N"] / (metric["duration_s"] or math.nan),
            "saturation": row.get("saturated_fraction") or 0.0,
        }
        for name, value in score.items():
            self.scores[name] = max(self.scores[name], value)


def design_points(controller: str, step: float, count: int, seed: int) -> list[dict[str, float]]:
    """The defaults (``{}``) and ``count`` Latin-hypercube samples of the controller's design space."""
    from scipy.stats import qmc  # scipy: loaded only by the runs that need it

    space = DESIGN_SPACES.get(controller)
    if space is None:
        raise InputError(f"no design space for controller {controller!r}; tunable: {', '.join(DESIGN_SPACES)}")
    unit = qmc.LatinHypercube(d=len(space), seed=seed).random(count) if count else np.empty((0, len(space)))
    designs: list[dict[str, float]] = [{}]
    for row in unit:
        values = {}
        for u, parameter in zip(row, space):
            low, high = parameter.bounds(step)
            if parameter.log:
                values[parameter.name] = float(math.exp(math.log(low) + u * (math.log(high) - math.log(low))))
            else:
                values[parameter.name] = float(low + u * (high - low))
        designs.append(values)
    return designs


def plant_points(count: int, perturbation: float, seed: int) -> list[dict[str, float]]:
    """The scenario's own plant (``{}``) and ``count`` plants with ``eps_M``, ``eps_C``, ``eps_G``
    drawn uniformly in ``[-perturbation, perturbation]``."""
    rng = np.random.default_rng(seed)
    plants: list[dict[str, float]] = [{}]
    for _ in range(count):
        plants.append({f"model_error.{name}": float(v) for name, v in
                       zip(("eps_M", "eps_C", "eps_G"), rng.uniform(-perturbation, perturbation, 3))})
    return plants


def _sweep_text(scenario: str, controller: str, duration: float | None, designs: Sequence[dict[str, float]],
                plants: Sequence[dict[str, float]], defaults: Mapping[str, float]) -> str:
    """The sweep of every (design, plant) pair: two zip groups, the designs outer."""
    overrides: dict[str, Any] = {"controller": {"kind": controller}}
    if duration is not None:
        overrides["duration"] = duration
    axes = []
    for name in DESIGN_SPACES[controller]:
        values = [design.get(name.name, defaults[name.name]) for design in designs]
        axes.append({"key": f"controller.{controller}.{name.name}", "values": values, "zip": "design"})
    for key in ("model_error.eps_M", "model_error.eps_C", "model_error.eps_G"):
        axes.append({"key": key, "values": [plant[key] for plant in plants], "zip": "plant"})
    return dumps({"name": "tune", "scenario": scenario, "overrides": overrides, "axis": axes})


def _scenario_defaults(scenario: Any, controller: str) -> tuple[dict[str, float], dict[str, float]]:
    """The design values the scenario's controller uses now, and its own modelling error."""
    gains = scenario.gains(controller)
    fallback = {"bandwidth": min(DEFAULT_BANDWIDTH, 0.8 / scenario.step), "damping": DEFAULT_DAMPING}
    defaults = {}
    for parameter in DESIGN_SPACES[controller]:
        if parameter.name in gains:
            defaults[parameter.name] = float(np.max(gains[parameter.name]))
        elif parameter.name in fallback:
            defaults[parameter.name] = fallback[parameter.name]
        else:
            defaults[parameter.name] = float(np.max(getattr(AdeNftsmParameters(), parameter.name)))
    error = scenario.plant().model_error
    return defaults, {"model_error.eps_M": error.eps_M, "model_error.eps_C": error.eps_C,
                      "model_error.eps_G": error.eps_G}


def pareto_front(designs: Sequence[Design]) -> list[Design]:
    """The feasible designs no other feasible design dominates over :data:`OBJECTIVES`, by error."""
    feasible = [d for d in designs if d.feasible]

    def dominates(a: Design, b: Design) -> bool:
        no_worse = all(a.scores[k] <= b.scores[k] for k in OBJECTIVES)
        return no_worse and any(a.scores[k] < b.scores[k] for k in OBJECTIVES)

    front = [d for d in feasible if not any(dominates(other, d) for other in feasible if other is not d)]
    return sorted(front, key=lambda d: d.scores["error"])


def tune(
    scenarios: Sequence[str],
    controller: str,
    out: Path,
    *,
    trials: int = 16,
    plants: int = 4,
    perturbation: float = 0.3,
    duration: float | None = None,
    seed: int = 0,
    **sweep_options: Any,
) -> tuple[list[Design], list[SweepOutcome]]:
    """Search the design space of ``controller`` over ``scenarios`` (module docstring).

    Parameters
    ----------
    scenarios : sequence of str
        Built-in names or scenario files.
    controller : str
        A kind of :data:`DESIGN_SPACES`.
    out : pathlib.Path
        Existing folder: one sweep folder per scenario (``out/<n>-<name>/``).
    trials : int
        Designs sampled besides the defaults.
    plants : int
        Perturbed plants besides each scenario's own.
    perturbation : float
        Largest modelling error (-) of a perturbed plant, e.g. 0.3 for +-30 %.
    duration : float, optional
        Simulated time (s) of every run; default each scenario's.
    seed : int
        Seed of the designs (``seed``) and of the plants (``seed + 1``).
    **sweep_options
        Passed to :func:`pus6.sweeps.engine.run_sweep` (``scheduler``, ``workers``, ``resume``,
        ``progress``, ``stop``, ...).

    Returns
    -------
    designs : list of Design
    outcomes : list of SweepOutcome
        One per scenario (the last one may be interrupted).
    """
    if not scenarios:
        raise InputError("name at least one scenario to tune over")
    if not 0.0 <= perturbation < 1.0:
        raise InputError(f"the plant perturbation must be in [0, 1), got {perturbation:g}")
    first = load_scenario(scenarios[0])
    if controller not in DESIGN_SPACES:
        raise InputError(f"no design space for controller {controller!r}; tunable: {', '.join(DESIGN_SPACES)}")
    design_values = design_points(controller, first.step, trials, seed)
    plant_values = plant_points(plants, perturbation, seed + 1)
    designs: list[Design] = []
    outcomes = []
    for n, name in enumerate(scenarios, start=1):
        scenario = load_scenario(name)
        defaults, own_plant = _scenario_defaults(scenario, controller)
        if not designs:
            designs = [Design(i, {**defaults, **values}) for i, values in enumerate(design_values)]
        scenario_plants = [{**own_plant, **plant} for plant in plant_values]
        source = str(Path(name).resolve()) if Path(name).is_file() else name
        text = _sweep_text(source, controller, duration, design_values, scenario_plants, defaults)
        folder = out / f"{n}-{scenario.name}"
        folder.mkdir(exist_ok=True)
        spec = sweep_from_text(text, str(folder / SWEEP_COPY), Path.cwd())
        open_sweep_folder(folder, spec, sweep_options.get("resume", False),
                          remedy="resume with the options of that tuning (its designs.csv), or give another --out")
        outcome = run_sweep(spec, folder, metrics=SCORED_METRICS, **sweep_options)
        outcomes.append(outcome)
        for row in outcome.table.rows:
            design, plant = divmod(row["point"], len(plant_values))
            designs[design].add(row, f"{scenario.name} plant {plant}")
        if outcome.interrupted:
            break
    return designs, outcomes
