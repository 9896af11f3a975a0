"""Control study: the sampling, comparison and ablation tables behind docs/control.md.

Run with ``./run study`` (or ``python studies/control_study.py``). It simulates the paper's
Section 5.2 cases (``paper-case1``, ``paper-case2``) with the production code only
(:mod:`pus6.scenario`, :mod:`pus6.sim.simulation` through ``Scenario.run``, :mod:`pus6.results.metrics`)
and writes, into ``docs/`` by default:

* ``sampling.md`` / ``sampling.csv``: max position and angle error and stability of the
  paper's ADE-NFTSM (paper gains, plain zero-order hold) against the sampling period ``h``,
  next to the continuous-time loop and a linearised per-axis model of the (s, dq_hat) mode;
* ``comparison.md`` / ``comparison.csv``: every controller kind x both cases x {continuous,
  1 ms, 10 ms}: errors, forces, chattering and estimate settling;
* ``ablation.md`` / ``ablation.csv``, ``bandwidth.csv``: the digital design's ingredients
  switched on one group at a time (case 2, 1 and 10 ms), and its pole placement at 10 ms;
* ``control-study.json``: every run's settings, metrics, error envelopes and wall time, from
  which ``--render-only`` rewrites the tables without simulating again.

The full study (60 runs) takes about 15 min on a 2-core machine (one process); ``--quick``
shortens every run to a smoke test and writes to ``results/study-quick/`` unless ``--out`` is
given.
"""

from __future__ import annotations

import argparse
import copy
import csv
import dataclasses
import datetime
import json
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import pus6
from pus6.control import AdeNftsmParameters, DigitalAdeNftsmParameters
from pus6.control.digital import DEFAULT_BANDWIDTH, DEFAULT_DAMPING
from pus6.model.dynamics import MAX_RK4_STEP
from pus6.results.metrics import PAPER_REPORTED, compute_metrics
from pus6.scenario import CONTROLLER_KINDS, Scenario, load_scenario
from pus6.sim.simulation import SimulationResult

REPO = Path(__file__).resolve().parent.parent
DATA_FILE = "control-study.json"
CASES = ("paper-case1", "paper-case2")
CASE_TITLES = {"paper-case1": "case 1, smooth disturbance", "paper-case2": "case 2, 5 N step force for 5 s < t < 6 s"}
#: Sampling periods of the sampling table (s); the first two are run over the short window.
SAMPLING_STEPS = (5e-5, 1e-4, 1e-3, 1e-2)
SHORT_WINDOW_STEPS = (5e-5, 1e-4)
#: Recording step of the continuous-mode runs (s); digital-ade-nftsm designs its gains for it.
CONTINUOUS_RECORDING = 1e-3
#: (mode, step in s) of the comparison's columns.
COMPARISON_SETTINGS = (("continuous", CONTINUOUS_RECORDING), ("sampled", 1e-3), ("sampled", 1e-2))
#: Controller kinds with an adaptive disturbance estimate (the others publish dq_hat = 0).
ESTIMATING_KINDS = ("digital-ade-nftsm", "ade-nftsm")
#: The ablation: case 2 (disturbance steps) at these periods (s).
ABLATION_CASE = "paper-case2"
ABLATION_STEPS = (1e-3, 1e-2)
#: The paper's k2 and k3 given directly to the digital design (no pole placement).
PAPER_K = {"k2": 8.0e5, "k3": 1.0}
_SWITCHES_OFF = {"predict": False, "implicit_reaching": False, "implicit_estimate": False}
PLAIN_ZOH = "pole-placed gains, plain ZOH"
FULL_DESIGN = "full digital design (default)"
#: Pole placements of the bandwidth table (rad/s, -) at period BANDWIDTH_STEP (s).
BANDWIDTHS = (50.0, 80.0, 120.0, 160.0)
DAMPINGS = (0.7, 1.0)
BANDWIDTH_STEP = 1e-2
FULL_DURATION = 50.0  # s
FULL_WINDOW = 20.0  # s
QUICK_DURATION = 1.0  # s
QUICK_WINDOW = 0.5  # s


# ---------------------------------------------------------------------- runs
@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One closed-loop run of a built-in scenario.

    Attributes
    ----------
    case : str
        Built-in scenario name.
    controller : str
        Controller kind (:data:`pus6.scenario.CONTROLLER_KINDS`).
    mode : str
        ``"sampled"`` or ``"continuous"``.
    step : float
        Sampling period (sampled) or recording step (continuous) (s).
    duration : float
        Requested simulated time (s); an unstable run stops earlier.
    gains : tuple of (str, value) pairs
        The controller's gains table (``[controller.<kind>]`` of the scenario); empty for the
        kind's defaults.
    """

    case: str
    controller: str
    mode: str
    step: float
    duration: float
    gains: tuple[tuple[str, Any], ...] = ()

    @property
    def key(self) -> str:
        """Identifier of the run in the data file."""
        gains = "".join(f"|{name}={value}" for name, value in self.gains)
        return f"{self.case}|{self.controller}|{self.mode}|{self.step:g}|{self.duration:g}{gains}"

    @property
    def label(self) -> str:
        where = f"h = {self.step:g} s" if self.mode == "sampled" else "continuous"
        text = f"{self.case} {self.controller} {where}, {self.duration:g} s"
        if self.gains:
            shown = (
                f"{name}={value}" if isinstance(value, bool) else f"{name}={value:g}" for name, value in self.gains
            )
            text += " (" + ", ".join(shown) + ")"
        return text

    def scenario(self, base: Scenario) -> Scenario:
        """``base`` with this run's gains table (the run settings are applied by ``Scenario.run``)."""
        if not self.gains:
            return base
        data = copy.deepcopy(base.data)
        data.setdefault("controller", {})[self.controller] = dict(self.gains)
        return Scenario(data, base.source, base.base_dir, base.text)


@dataclasses.dataclass(frozen=True)
class Plan:
    """The runs of the study for given run lengths (s)."""

    duration: float
    window: float

    def sampling(self, case: str) -> list[RunSpec]:
        """Continuous reference, then the paper's gains under a plain ZOH at each h."""
        runs = [RunSpec(case, "ade-nftsm", "continuous", CONTINUOUS_RECORDING, self.duration)]
        for h in SAMPLING_STEPS:
            length = self.window if h in SHORT_WINDOW_STEPS else self.duration
            runs.append(RunSpec(case, "ade-nftsm", "sampled", h, length))
        return runs

    def comparison(self, case: str) -> list[RunSpec]:
        return [
            RunSpec(case, kind, mode, step, self.duration)
            for kind in CONTROLLER_KINDS
            for mode, step in COMPARISON_SETTINGS
        ]

    def ablation(self) -> list[tuple[str, RunSpec]]:
        """Case 2 at 1 and 10 ms: the digital ingredients switched on one group at a time, with
        the paper's gains and with the pole-placed ones (label, run)."""
        out = []
        for h in ABLATION_STEPS:
            lowered = 0.5 * _plain_zoh_k2_limit(AdeNftsmParameters.paper(), h)
            for label, kind, gains in (
                (
                    "paper gains, implicit estimate only",
                    "digital-ade-nftsm",
                    {**PAPER_K, **_SWITCHES_OFF, "implicit_estimate": True},
                ),
                ("paper gains, all three digital ingredients", "digital-ade-nftsm", PAPER_K),
                (f"paper law, plain ZOH, k2 = {lowered:,.0f} (half its ZOH limit)", "ade-nftsm", {"k2": lowered}),
                (PLAIN_ZOH, "digital-ade-nftsm", _SWITCHES_OFF),
                ("pole-placed gains + prediction", "digital-ade-nftsm", {**_SWITCHES_OFF, "predict": True}),
                (
                    "pole-placed gains + implicit reaching and estimate",
                    "digital-ade-nftsm",
                    {**_SWITCHES_OFF, "implicit_reaching": True, "implicit_estimate": True},
                ),
                (FULL_DESIGN, "digital-ade-nftsm", {}),
            ):
                out.append((label, RunSpec(ABLATION_CASE, kind, "sampled", h, self.duration, tuple(gains.items()))))
        return out

    def bandwidth(self, case: str) -> list[tuple[float, float, RunSpec]]:
        """The digital design at 10 ms for other pole placements (omega rad/s, zeta, run); the
        default placement is the comparison's run."""
        out = []
        for omega in BANDWIDTHS:
            for zeta in DAMPINGS:
                default = omega == DEFAULT_BANDWIDTH and zeta == DEFAULT_DAMPING
                gains = () if default else (("bandwidth", omega), ("damping", zeta))
                out.append(
                    (omega, zeta, RunSpec(case, "digital-ade-nftsm", "sampled", BANDWIDTH_STEP, self.duration, gains))
                )
        return out

    def all_runs(self) -> list[RunSpec]:
        """Every distinct run, the tables' shared runs once."""
        runs = [run for case in CASES for run in (*self.sampling(case), *self.comparison(case))]
        runs += [run for _, run in self.ablation()]
        runs += [run for case in CASES for *_, run in self.bandwidth(case)]
        return list({run.key: run for run in runs}.values())

    def envelope_window(self) -> float:
        """Length (s) of the windows over which error envelopes are taken: 1 s, shorter for
        quick runs so that even they have several windows."""
        return min(1.0, self.window / 5.0)


def envelopes(result: SimulationResult, window: float) -> dict[str, Any]:
    """Per-window maxima of the errors of a run (windows ``[k w, (k+1) w)``, complete ones only).

    Returns
    -------
    dict
        ``window_s`` (s), ``start_s`` (window starts, s), ``position_m`` (max over the position
        axes of ``|x - x_d|``, m), ``angle_rad`` (same over the angle axes, rad) and
        ``estimate_error`` (max over all axes of ``|dq_hat - dq|``, m/s^2 or rad/s^2).
    """
    time_ = result.time
    count = math.floor(time_[-1] / window + 1e-9) if time_.size else 0
    error = np.abs(result.signals["x"] - result.signals["x_d"])
    estimate = np.abs(result.signals["dq_hat"] - result.signals["dq"])
    index = np.floor(time_ / window + 1e-9).astype(int)
    out: dict[str, Any] = {"window_s": window, "start_s": [], "position_m": [], "angle_rad": [], "estimate_error": []}
    for k in range(count):
        inside = index == k
        out["start_s"].append(k * window)
        out["position_m"].append(float(error[inside, :3].max()))
        out["angle_rad"].append(float(error[inside, 3:].max()))
        out["estimate_error"].append(float(estimate[inside].max()))
    return out


def execute(plan: Plan, log: Callable[[str], None]) -> list[dict[str, Any]]:
    """Simulate every run of ``plan``; returns one record per run (see :func:`record`)."""
    runs = plan.all_runs()
    scenarios: dict[str, Scenario] = {case: load_scenario(case) for case in CASES}
    records = []
    for number, run in enumerate(runs, start=1):
        prefix = f"[{number:2d}/{len(runs)}] {run.label}"
        log(f"{prefix} ...")
        start = time.perf_counter()
        progress = _TerminalProgress(prefix)
        scenario = run.scenario(scenarios[run.case])
        result = scenario.run(
            progress=progress, controller=run.controller, mode=run.mode, step=run.step, duration=run.duration
        )
        progress.close()
        wall = time.perf_counter() - start
        rec = record(run, scenario, result, wall, plan.envelope_window())
        m = rec["metrics"]
        status = "stable" if m["stable"] else f"STOPPED at {m['duration_s']:.3g} s"
        log(
            f"{prefix}: {status}, max |e| {_mm(m['max_abs_position_error_m'])} mm / "
            f"{_mm(m['max_abs_angle_error_rad'])} mrad ({wall:.1f} s)"
        )
        records.append(rec)
    return records


def record(run: RunSpec, scenario: Scenario, result: SimulationResult, wall: float, window: float) -> dict[str, Any]:
    """The data kept of one run: settings, :func:`pus6.results.metrics.compute_metrics`, envelopes and
    wall time (s)."""
    return {
        "key": run.key,
        **dataclasses.asdict(run),
        "gains": dict(run.gains),
        "wall_time_s": wall,
        "metrics": compute_metrics(result, scenario.step_times),
        "envelopes": envelopes(result, window),
    }


class _TerminalProgress:
    """Percentage of the current run, redrawn in place on a terminal (silent in a log file)."""

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.shown = -1
        self.tty = sys.stderr.isatty()

    def __call__(self, fraction: float) -> None:
        percent = int(100 * fraction)
        if self.tty and percent != self.shown:
            self.shown = percent
            sys.stderr.write(f"\r{self.prefix} {percent:3d}%")
            sys.stderr.flush()

    def close(self) -> None:
        """End the progress line (if one was drawn)."""
        if self.shown >= 0:
            sys.stderr.write("\n")
            sys.stderr.flush()


# ---------------------------------------------------------------------- analysis
def growth_rate(env: dict[str, Any], key: str, after: float) -> float | None:
    """Least-squares slope (1/s) of ``log(envelope)`` over the windows starting at or after
    ``after`` (s); None with fewer than three such windows or a zero envelope."""
    starts = np.asarray(env["start_s"], dtype=float)
    values = np.asarray(env[key], dtype=float)
    keep = starts >= after - 1e-9
    if keep.sum() < 3 or np.any(values[keep] <= 0.0):
        return None
    return float(np.polyfit(starts[keep], np.log(values[keep]), 1)[0])


def fit_start(env: dict[str, Any], step_times: Sequence[float]) -> float:
    """Where the growth fit starts (s): after the first window (the initial transient) and
    one second after the last disturbance step inside the run."""
    start = env["window_s"]
    for t in step_times:
        if env["start_s"] and t < env["start_s"][-1]:
            start = max(start, t + 1.0)
    return start


def linear_mode_rate(gains: AdeNftsmParameters, h: float | None) -> float:
    """Decay rate (1/s, > 0 means growth) of the slowest pole of the linearised per-axis loop.

    The model (one axis, ``g = r2 phi2``, ``K = k3 + k4 delta^(k1-1)``, surface linearised to
    ``s = e1 + g e2``): the equivalent control and the reaching law give the error
    acceleration ``w = -e2/g - K s - q + dq``, the estimate obeys ``q' = k2 g s``. Continuous
    (``h`` None): the eigenvalues of that 3-state system ``(e1, e2, q)``. Sampled: ``w``
    held over ``[t, t + h)`` with the exact ZOH step of the double integrator
    (``e1+ = e1 + h e2 + h^2/2 w``, ``e2+ = e2 + h w``) and the explicit-Euler estimate
    ``q+ = q + h k2 g s``; the rate is ``max ln|z| / h`` over the eigenvalues ``z``.
    """
    g = float(gains.r2[0] * gains.phi2[0])
    K = float(gains.k3[0] + gains.k4[0] * gains.delta[0] ** (gains.k1[0] - 1.0))
    k2 = float(gains.k2[0])
    feedback = np.array([-K, -1.0 / g - K * g])  # w = feedback @ [e1, e2] - q
    if h is None:
        A = np.array([[0.0, 1.0, 0.0], [*feedback, -1.0], [k2 * g, k2 * g * g, 0.0]])
        return float(np.max(np.linalg.eigvals(A).real))
    Ad = np.array([[1.0, h], [0.0, 1.0]])
    Bd = np.array([0.5 * h * h, h])
    A = np.zeros((3, 3))
    A[:2, :2] = Ad + np.outer(Bd, feedback)
    A[:2, 2] = -Bd
    A[2, :2] = h * k2 * g * np.array([1.0, g])
    A[2, 2] = 1.0
    return float(np.max(np.log(np.abs(np.linalg.eigvals(A)))) / h)


def _plain_zoh_k2_limit(gains: AdeNftsmParameters, h: float) -> float:
    """Largest k2 (1/s^3) for which the plain ZOH of the (s, q) pair is linearly stable at
    period ``h`` (s): pole product ``1 - h g K + h^2 g^2 k2 = 1``, i.e. ``k2 = K / (g h)``."""
    g = float(gains.r2[0] * gains.phi2[0])
    K = float(gains.k3[0] + gains.k4[0] * gains.delta[0] ** (gains.k1[0] - 1.0))
    return K / (g * h)


def input_gain_margin(params: DigitalAdeNftsmParameters, upper: float = 10.0) -> tuple[float, float]:
    """Range of plant input-gain factors kappa (-) keeping the linearised digital loop stable.

    Per axis (``g = r2 phi2``, ``K = k3 + k4 delta^(k1-1)``, ``a = 1/(1 + h g K)``,
    ``b = h g + h^2/2``, ``c = h k2 g``, ``s = e1 + g e2``): the implicit estimate
    ``q = q_prev + c s``, the predicted-surface acceleration ``w = ((a - 1) s - h e2) / b`` and
    the force ``u = w - q`` act on the plant as ``kappa u`` (kappa = 1: exact model; the 5 %
    mass error is kappa = 1/1.05), exact ZOH of the double integrator. Scanned on a log grid
    from 0.01 to ``upper``; ``upper`` itself means "at least".
    """
    p, h = params.gains, params.period
    g = float(p.r2[0] * p.phi2[0])
    K = float(p.k3[0] + p.k4[0] * p.delta[0] ** (p.k1[0] - 1.0))
    a, b, c = 1.0 / (1.0 + h * g * K), h * g + 0.5 * h * h, h * float(p.k2[0]) * g
    S = np.array([1.0, g])
    Ad = np.array([[1.0, h], [0.0, 1.0]])
    Bd = np.array([0.5 * h * h, h])
    Ue = ((a - 1.0) * S - np.array([0.0, h])) / b - c * S

    def stable(kappa: float) -> bool:
        A = np.zeros((3, 3))
        A[:2, :2] = Ad + kappa * np.outer(Bd, Ue)
        A[:2, 2] = -kappa * Bd
        A[2, :2] = c * S
        A[2, 2] = 1.0
        return bool(np.max(np.abs(np.linalg.eigvals(A))) < 1.0)

    grid = np.geomspace(0.01, upper, 1201)
    ok = np.array([stable(k) for k in grid])
    one = int(np.searchsorted(grid, 1.0))
    if not ok[one]:
        return (math.nan, math.nan)
    lo = one
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    hi = one
    while hi < grid.size - 1 and ok[hi + 1]:
        hi += 1
    return float(grid[lo]), float(grid[hi])


def paper_mode(gains: AdeNftsmParameters) -> dict[str, float]:
    """Frequency (rad/s, Hz), damping ratio (-) of the continuous (s, dq_hat) mode and the
    linear stability limit ``h* = K / (r2 phi2 k2)`` (s) of its plain ZOH (the pole product
    ``1 - h g K + h^2 g^2 k2`` of the ``(s, q)`` pair reaches 1)."""
    omega, zeta = gains.linear_mode()
    g = float(gains.r2[0] * gains.phi2[0])
    K = float(gains.k3[0] + gains.k4[0] * gains.delta[0] ** (gains.k1[0] - 1.0))
    return {
        "omega": float(omega[0]),
        "hz": float(omega[0]) / (2 * math.pi),
        "zeta": float(zeta[0]),
        "K": K,
        "h_star": K / (g * float(gains.k2[0])),
    }


# ---------------------------------------------------------------------- formatting
def _mm(value: float | None) -> str:
    """m or rad to mm or mrad, 3 significant digits."""
    return "–" if value is None else f"{1e3 * value:.3g}"


def _num(value: float | None, spec: str = ".3g") -> str:
    return "–" if value is None else format(value, spec)


def _rate(value: float | None) -> str:
    return "–" if value is None else f"{value:+.3f}"


def _status(m: dict[str, Any]) -> str:
    return "stable" if m["stable"] else f"**diverged** at {m['duration_s']:.3g} s"


def _verdict(m: dict[str, Any], growth: float | None) -> str:
    """Stability of a sampling-table run: diverged (stopped early), unstable (completed, but the
    (s, dq_hat) mode grows) or stable."""
    if not m["stable"]:
        return _status(m)
    if growth is not None and growth > 0.0:
        return "**unstable**: completes, but grows"
    return "stable"


def _settling(kind: str, m: dict[str, Any]) -> str:
    """Estimate settling per disturbance step (s), or why there is none."""
    if kind not in ESTIMATING_KINDS:
        return "no estimate"
    if not m["estimate_settling_times_s"]:
        return "– (no step)"
    return " / ".join("not settled" if t is None else f"{t:.3g}" for t in m["estimate_settling_times_s"])


def _table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines.extend("| " + " | ".join(row) + " |" for row in rows)
    return lines


def _banner(meta: dict[str, Any], what: str) -> list[str]:
    rendered = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    runs = (
        f"runs simulated {meta['finished']} by `{meta['command']}` in {meta['wall_time_s'] / 60:.1f} min "
        f"(pus6 {meta['pus6']}, git {meta['git']}, Python {meta['python']}, numpy {meta['numpy']}, "
        f"scipy {meta['scipy']}, numba {meta['numba']}, {meta['machine']})"
    )
    quick = " **Quick smoke-test run: the numbers are not meaningful.**" if meta["quick"] else ""
    return [
        f"# {what}",
        "",
        "<!-- Generated file: edit studies/control_study.py, not this file. -->",
        f"> Generated by `./run study` (`studies/control_study.py`); {runs}; tables rendered {rendered}. "
        f"Data: `{DATA_FILE}` (every run's metrics and error envelopes); rewrite the tables from it "
        f"without simulating with `./run study --render-only`.{quick}",
        "",
    ]


# ---------------------------------------------------------------------- sampling table
def sampling_rows(plan: Plan, runs: dict[str, dict[str, Any]], case: str) -> list[dict[str, Any]]:
    """One row per run of the sampling table (SI units), in table order."""
    scenario_steps = load_scenario(case).step_times
    gains = AdeNftsmParameters.paper()
    rows = []
    for spec in plan.sampling(case):
        rec = runs[spec.key]
        m, env = rec["metrics"], rec["envelopes"]
        start = fit_start(env, scenario_steps)
        pos = env["position_m"]
        growth = growth_rate(env, "estimate_error", start) if m["stable"] else None
        rows.append(
            {
                **_row(spec, m),
                "position_envelope_second_window_m": pos[1] if m["stable"] and len(pos) > 1 else None,
                "position_envelope_last_window_m": pos[-1] if m["stable"] and pos else None,
                "growth_fit_from_s": start,
                "estimate_error_growth_per_s": growth,
                "verdict": _verdict(m, growth),
                "linear_model_rate_per_s": linear_mode_rate(gains, None if spec.mode == "continuous" else spec.step),
                "wall_time_s": rec["wall_time_s"],
            }
        )
    return rows


def render_sampling(plan: Plan, meta: dict[str, Any], runs: dict[str, dict[str, Any]]) -> tuple[str, dict]:
    """``sampling.md`` text and its CSV table's rows."""
    mode = paper_mode(AdeNftsmParameters.paper())
    window = plan.envelope_window()
    lines = _banner(meta, "Sampling the paper's ADE-NFTSM: tracking error and stability against h")
    lines += [
        "The paper's controller (`ade-nftsm`, the paper's gains of SPEC.md §5: r1 = 1.5, r2 = 0.09, φ1 = 2, "
        "φ2 = 1.001, k1 = 0.5, k2 = 8·10⁵, k3 = k4 = 1, δ = 0.01) on the paper's Section 5.2 cases (plant with "
        "5 % error on M, C and G), either in continuous time (controller state integrated with the plant by "
        f"DOP853, rtol 1e-8, recorded every {CONTINUOUS_RECORDING * 1e3:g} ms) or sampled with a plain zero-order "
        "hold at period h: forces held over each period, the estimate advanced by one explicit-Euler step "
        f"(`Controller.sample`), plant integrated by RK4 with substeps of at most {MAX_RK4_STEP * 1e3:g} ms. A run "
        "stops early when "
        "the pose error exceeds 0.1 m or rad (the simulator's divergence check).",
        "",
        f"Run lengths: {plan.duration:g} s for the continuous reference and for h = "
        + ", ".join(f"{h:g}" for h in SAMPLING_STEPS if h not in SHORT_WINDOW_STEPS)
        + f" s (requested; an unstable run stops early); {plan.window:g} s windows for h = "
        + ", ".join(f"{h:g}" for h in SHORT_WINDOW_STEPS)
        + " s, the expensive ones (wall time "
        + "; ".join(
            f"{case} h = {spec.step:g} s: {runs[spec.key]['wall_time_s']:.0f} s"
            for case in CASES
            for spec in plan.sampling(case)
            if spec.step in SHORT_WINDOW_STEPS and spec.mode == "sampled"
        )
        + ").",
        "",
        "Columns: *status* = diverged (stopped by the divergence check), unstable (the run completes but "
        "the mode grows: positive simulated growth) or stable; *envelope* = max of |position error| over the "
        "second and over the last "
        f"{window:g}-s window of the run; *growth* = least-squares slope of log(max over the axes of "
        f"|Δq̂ − Δq|) over the {window:g}-s windows after the first (case 2: after 1 s past the last step), the "
        "simulated decay (< 0) or growth (> 0) rate of the (s, Δq̂) mode; *linear model* = the same rate "
        "predicted by the linearised per-axis loop (exact ZOH of the double integrator, explicit-Euler estimate; "
        "`linear_mode_rate` in the study script).",
        "",
    ]
    csv_rows = []
    for case in CASES:
        rows = sampling_rows(plan, runs, case)
        csv_rows += rows
        lines += [f"## {case} ({CASE_TITLES[case]})", ""]
        lines += _table(
            [
                "h (s)",
                "simulated (s)",
                "status",
                "max pos. error (mm)",
                "max angle error (mrad)",
                "pos. envelope 2nd → last window (mm)",
                "growth, simulated (1/s)",
                "growth, linear model (1/s)",
            ],
            (
                [
                    "continuous" if r["mode"] == "continuous" else f"{r['step_s']:g}",
                    f"{r['simulated_s']:.3g} of {r['requested_s']:g}",
                    r["verdict"],
                    _mm(r["max_abs_position_error_m"]) if r["stable"] else "–",
                    _mm(r["max_abs_angle_error_rad"]) if r["stable"] else "–",
                    f"{_mm(r['position_envelope_second_window_m'])} → {_mm(r['position_envelope_last_window_m'])}"
                    if r["stable"]
                    else "–",
                    _rate(r["estimate_error_growth_per_s"]),
                    _rate(r["linear_model_rate_per_s"]),
                ]
                for r in rows
            ),
        )
        failures = [r for r in rows if not r["stable"]]
        lines += [""] + [f"* h = {r['step_s']:g} s: {r['failure']}" for r in failures] + [""]
    lines += sampling_explanation(mode, csv_rows)
    return "\n".join(lines) + "\n", {"sampling": csv_rows}


def sampling_explanation(mode: dict[str, float], rows: list[dict[str, Any]]) -> list[str]:
    """The reading of the sampling table, with the numbers of the mode and of the runs."""

    def row(case: str, h: float) -> dict[str, Any]:
        return next(r for r in rows if r["case"] == case and r["mode"] == "sampled" and r["step_s"] == h)

    small = [row(case, h) for case in CASES for h in SHORT_WINDOW_STEPS]
    growing = [r for r in small if r["stable"] and (r["estimate_error_growth_per_s"] or 0.0) > 0.0]
    decaying = [r for r in small if r["stable"] and (r["estimate_error_growth_per_s"] or 0.0) < 0.0]
    diverged = sorted({r["step_s"] for r in rows if not r["stable"]})

    def cases(rs: list[dict[str, Any]]) -> str:
        return "; ".join(
            f"{r['case']} at h = {r['step_s']:g} s ({r['estimate_error_growth_per_s']:+.3f} /s)" for r in rs
        )

    text = [
        "## Why",
        "",
        "Linearised about the sliding surface (γ = r2 φ2 |e2|^(φ2−1) ≈ g = r2 φ2, K = k3 + k4 δ^(k1−1) "
        f"= {mode['K']:g}), the surface s and the estimate Δq̂ form a second-order mode with ω² = k2 g² and "
        f"2ζω = g K: ω = {mode['omega']:.1f} rad/s ({mode['hz']:.1f} Hz) and ζ = {mode['zeta']:.4f}. Its "
        f"only damping is the reaching law's g K/2 = {mode['zeta'] * mode['omega']:.2f} /s against an "
        f"{mode['omega']:.0f} rad/s oscillation. Held by a zero-order hold with the explicit estimate update, "
        "the pair becomes s⁺ = (1 − h g K) s + h g (Δq − Δq̂), Δq̂⁺ = Δq̂ + h k2 g s, whose pole product is "
        "1 − h g K + h² g² k2: the hold removes about ω² h/2 of damping, and the linear loop loses stability at "
        f"**h\\* = K / (r2 φ2 k2) ≈ {mode['h_star']:.2e} s**. Above it the sampled loop diverges through this "
        f"{mode['hz']:.1f}-Hz mode.",
        "",
    ]
    if decaying:
        text += [f"Below h\\* the mode still decays in the simulation: {cases(decaying)}.", ""]
    if growing:
        paragraph = (
            f"Slow growth inside the window, i.e. unstable although the run completes: {cases(growing)}. "
            "The divergence check does not trigger within the window, which is why the growth rate, not the "
            "status of the run, is the stability verdict."
        )
        predicted_decay = {
            r["step_s"]: r["linear_model_rate_per_s"] for r in growing if r["linear_model_rate_per_s"] < 0
        }
        if predicted_decay:
            paragraph += (
                " The per-axis linear model predicts decay there ("
                + ", ".join(f"h = {h:g} s: {rate:+.2f} /s" for h, rate in predicted_decay.items())
                + "): the coupling of the axes through M0⁻¹ Jᵀ and the factor |e2|^(φ2−1), which the model "
                "leaves out, take the last margin, so the practical limit lies somewhat below h\\*."
            )
        text += [paragraph, ""]
    if diverged:
        text += [
            f"At h = {', '.join(f'{h:g}' for h in diverged)} s the loop diverges within seconds. Lowering k2 "
            "until the plain hold is stable only slows the mode (and its disturbance rejection) without damping "
            "it ([ablation.md](ablation.md)); the digital redesign (`digital-ade-nftsm`) places the "
            "mode's poles for the period instead, and is compared with the other controllers in "
            "[comparison.md](comparison.md).",
            "",
        ]
    return text


# ---------------------------------------------------------------------- comparison table
def comparison_rows(plan: Plan, runs: dict[str, dict[str, Any]], case: str) -> list[dict[str, Any]]:
    """One row per run of the comparison (SI units), in table order."""
    return [
        {**_row(spec, runs[spec.key]["metrics"]), "wall_time_s": runs[spec.key]["wall_time_s"]}
        for spec in plan.comparison(case)
    ]


def _column(row: dict[str, Any]) -> str:
    if row["mode"] == "continuous":
        return (
            "continuous (h → 0 limit of the 1-ms design)" if row["controller"] == "digital-ade-nftsm" else "continuous"
        )
    return f"h = {row['step_s'] * 1e3:g} ms"


def headline(rows: list[dict[str, Any]]) -> list[str]:
    """The digital ADE-NFTSM at 1 ms and 10 ms next to the paper's reported numbers."""
    labels = {
        "max_abs_position_error_m": ("max position error (mm)", _mm),
        "max_abs_angle_error_rad": ("max angle error (mrad)", _mm),
        "estimate_settling_time_s": ("estimate settling after each step (s)", None),
    }

    def find(case: str, step: float) -> dict[str, Any]:
        return next(
            r
            for r in rows
            if r["case"] == case
            and r["controller"] == "digital-ade-nftsm"
            and r["mode"] == "sampled"
            and r["step_s"] == step
        )

    out = []
    for case in CASES:
        for key, value in PAPER_REPORTED[case].items():
            label, fmt = labels[key]
            cells = []
            for step in (1e-3, 1e-2):
                r = find(case, step)
                if not r["stable"]:
                    cells.append("diverged")
                elif fmt is None:
                    cells.append(
                        _settling("digital-ade-nftsm", {"estimate_settling_times_s": r["estimate_settling_times_s"]})
                    )
                else:
                    ours = r[key]
                    ratio = f"{value / ours:.2g}× smaller" if ours < value else f"{ours / value:.2g}× larger"
                    cells.append(f"{fmt(ours)} ({ratio})")
            paper = f"{value:g}" if fmt is None else fmt(value)
            out.append([case, label, paper, *cells])
    return _table(["case", "metric", "paper (Simulink, h = 10 ms)", "digital, h = 1 ms", "digital, h = 10 ms"], out)


def render_comparison(plan: Plan, meta: dict[str, Any], runs: dict[str, dict[str, Any]]) -> tuple[str, dict]:
    """``comparison.md`` text and its CSV table's rows."""
    lines = _banner(meta, "Controller comparison on the paper's Section 5.2 cases")
    all_rows = [row for case in CASES for row in comparison_rows(plan, runs, case)]
    lines += [
        f"Every controller kind of `pus6 run` on both cases, {plan.duration:g} s each (requested; an unstable run "
        "stops early at the simulator's divergence check, 0.1 m or rad), in three settings: the continuous-time "
        f"loop (DOP853, rtol 1e-8, recorded every {CONTINUOUS_RECORDING * 1e3:g} ms) and sampled with a zero-order "
        f"hold at h = 1 ms and 10 ms (plant integrated by RK4, substeps ≤ {MAX_RK4_STEP * 1e3:g} ms). Plant with 5 % "
        "error on M, C, "
        "G; controllers use the nominal model.",
        "",
        "* `digital-ade-nftsm` is designed for its period h (gains by pole placement, [control.md](control.md)). Its "
        "*continuous* row is its h → 0 limit: the continuous ADE-NFTSM with the gains designed for 1 ms.",
        "* `ade-nftsm` has the paper's gains; sampled, it is the plain zero-order hold of the continuous law "
        "([sampling.md](sampling.md)).",
        "* `nftsm`, `computed-torque`, `smc` are the baselines with their tracking defaults "
        "(`pus6.control`); they have no disturbance estimate.",
        "",
        "## Headline: digital ADE-NFTSM against the paper's reported results",
        "",
        *headline(all_rows),
        "",
    ]
    header = [
        "controller",
        "setting",
        "status",
        *METRIC_COLUMNS,
    ]
    for case in CASES:
        rows = [r for r in all_rows if r["case"] == case]
        lines += [f"## {case} ({CASE_TITLES[case]})", ""]
        body = []
        for r in rows:
            body.append(
                [
                    f"`{r['controller']}`",
                    _column(r),
                    _status({"stable": r["stable"], "duration_s": r["simulated_s"]}),
                    *_metric_cells(r["controller"], r),
                ]
            )
        lines += _table(header, body) + [""]
    lines += [
        "## Definitions",
        "",
        "From `pus6.results.metrics.compute_metrics` (all samples of the run, e = x − x_d): max errors are the largest "
        "|e_j| over time and over the three position (m) or angle (rad) axes; RMS errors are taken over time "
        "and the three axes together; max abs force is the largest |τ_i| over time and actuators; the force "
        "total variation Σ_k Σ_i |τ_i(t_k) − τ_i(t_k−1)| measures chattering and is taken on the recording "
        "grid (1 ms for the continuous and 1-ms columns, 10 ms for the 10-ms column), so compare it within a "
        "column; estimate settling is the time after each disturbance step from which max_j |Δq̂_j − Δq_j| "
        'stays below 10 % of the step of Δq until the next step ("not settled" if it never does; case 1 '
        "has no step).",
        "",
        "Controllers as run (`repr`, recorded in each run's metrics):",
        "",
    ]
    seen = dict.fromkeys(f"`{r['controller_repr']}`" for r in all_rows if r["case"] == CASES[0])
    lines += [f"* {text}" for text in seen]
    failures = [r for r in all_rows if not r["stable"]]
    if failures:
        lines += ["", "Runs that stopped early:", ""]
        lines += [f"* {r['case']} `{r['controller']}` {_column(r)}: {r['failure']}" for r in failures]
    return "\n".join(lines) + "\n", {"comparison": all_rows}


# ---------------------------------------------------------------------- ablation and bandwidth
def designed_gains(spec: RunSpec) -> Any:
    """The controller of a run as built by the scenario (its gains: ``.params``)."""
    return spec.scenario(load_scenario(spec.case)).controller(spec.controller, spec.step)


def _k3_k2(controller: Any) -> tuple[float, float]:
    p = controller.params
    gains = p.gains if isinstance(p, DigitalAdeNftsmParameters) else p
    return float(gains.k3[0]), float(gains.k2[0])


#: Header of the metric columns of :func:`_metric_cells`.
METRIC_COLUMNS = (
    "max pos. error (mm)",
    "max angle error (mrad)",
    "RMS pos. error (mm)",
    "RMS angle error (mrad)",
    "max abs force (N)",
    "force total variation (N)",
    "estimate settling per step (s)",
)


def _metric_cells(kind: str, m: dict[str, Any]) -> list[str]:
    """The metric cells of one run (``–`` for a run that stopped early); ``m`` is its metrics
    dict or a row of :func:`_row`."""
    if not m["stable"]:
        return ["–"] * 7
    return [
        _mm(m["max_abs_position_error_m"]),
        _mm(m["max_abs_angle_error_rad"]),
        _mm(m["rms_position_error_m"]),
        _mm(m["rms_angle_error_rad"]),
        _num(m["max_abs_force_N"]),
        _num(m["force_total_variation_N"], ".0f"),
        _settling(kind, m),
    ]


def render_ablation(plan: Plan, meta: dict[str, Any], runs: dict[str, dict[str, Any]]) -> tuple[str, dict]:
    """``ablation.md`` text and the rows of its two CSV tables."""
    lines = _banner(meta, "Digital ADE-NFTSM: ablation and pole placement")
    lines += [
        f"Which ingredient of the digital design ([control.md](control.md)) does what: {ABLATION_CASE} "
        f"({CASE_TITLES[ABLATION_CASE]}), {plan.duration:g} s, sampled at h = 1 ms and 10 ms, set up as in "
        "[comparison.md](comparison.md). *Paper gains* = k2 = 8·10⁵, k3 = 1 given directly; *pole-placed* = "
        "`design_gains(h)` (ω = 80 rad/s, ζ = 0.7); *prediction* = the one-step-ahead discrete equivalent "
        "control; *implicit* = backward-Euler reaching law and estimate; *plain ZOH* = none of the three, "
        "i.e. the zero-order hold of the continuous law with explicit-Euler estimate.",
        "",
    ]
    header = [
        "variant",
        "h (ms)",
        "status",
        "k3",
        "k2",
        *METRIC_COLUMNS,
    ]
    body, ablation_rows = [], []
    for label, spec in plan.ablation():
        m = runs[spec.key]["metrics"]
        k3, k2 = _k3_k2(designed_gains(spec))
        body.append(
            [label, f"{spec.step * 1e3:g}", _status(m), f"{k3:.0f}", f"{k2:,.0f}", *_metric_cells(spec.controller, m)]
        )
        ablation_rows.append({"variant": label, **_row(spec, m), "k3": k3, "k2": k2})
    lines += _table(header, body) + [""]

    ten = designed_gains(RunSpec(ABLATION_CASE, "digital-ade-nftsm", "sampled", 1e-2, plan.duration))
    plain_rate = linear_mode_rate(ten.params.gains, 1e-2)
    by_label = {(label, spec.step): runs[spec.key]["metrics"] for label, spec in plan.ablation()}
    plain, full = by_label[(PLAIN_ZOH, 1e-2)], by_label[(FULL_DESIGN, 1e-2)]
    where = "outside" if plain_rate > 0 else "inside"
    sentence = (
        "For the plain ZOH of the pole-placed 10-ms gains, the linearised per-axis loop (the model of "
        f"[sampling.md](sampling.md)) has its slowest pole at a rate of {plain_rate:+.2f} /s "
        f"(|z| = {math.exp(plain_rate * 1e-2):.4f}, just {where} the unit circle): it is at the stability edge."
    )
    if plain["stable"] and full["stable"]:
        sentence += (
            " The simulated run survives (|e2|^(φ2−1) < 1 lowers the effective gain slightly) with "
            f"{plain['force_total_variation_N'] / full['force_total_variation_N']:.1f}× the force total "
            "variation of the full design."
        )
    lines += [sentence, ""]
    lines += [
        "## Pole placement at h = 10 ms",
        "",
        "`DigitalAdeNftsmParameters.for_period(h, bandwidth=ω, damping=ζ)`; the default is ω = 80 rad/s, "
        "ζ = 0.7. *Input-gain margin* = the range of plant input-gain factors κ (κ = 1 exact model; the 5 % "
        "mass error is κ = 1/1.05) for which the linearised digital loop stays stable (`input_gain_margin` in "
        "the study script; scanned up to 10).",
        "",
    ]
    header = [
        "ω (rad/s)",
        "ζ",
        "k3",
        "k2",
        "input-gain margin κ",
        "case 1: max pos. / angle error (mm / mrad)",
        "case 2: max pos. / angle error (mm / mrad)",
        "case 2: force total variation (N)",
        "case 2: estimate settling per step (s)",
    ]
    body, bandwidth_rows = [], []
    per_case = {case: plan.bandwidth(case) for case in CASES}
    for (omega, zeta, spec1), (_, _, spec2) in zip(*per_case.values()):
        controller = designed_gains(spec1)
        k3, k2 = _k3_k2(controller)
        lo, hi = input_gain_margin(controller.params)
        margin = "unstable" if math.isnan(lo) else f"{lo:.2g} … {hi:.3g}" + (" (or more)" if hi >= 10.0 else "")
        m1, m2 = runs[spec1.key]["metrics"], runs[spec2.key]["metrics"]

        def errors(m: dict[str, Any]) -> str:
            return (
                f"{_mm(m['max_abs_position_error_m'])} / {_mm(m['max_abs_angle_error_rad'])}"
                if m["stable"]
                else "diverged"
            )

        default = " (default)" if not spec1.gains else ""
        body.append(
            [
                f"{omega:g}{default}",
                f"{zeta:g}",
                f"{k3:.0f}",
                f"{k2:,.0f}",
                margin,
                errors(m1),
                errors(m2),
                _num(m2["force_total_variation_N"], ".0f") if m2["stable"] else "–",
                _settling(spec2.controller, m2) if m2["stable"] else "–",
            ]
        )
        for spec, m in ((spec1, m1), (spec2, m2)):
            bandwidth_rows.append(
                {
                    "bandwidth_rad_s": omega,
                    "damping": zeta,
                    **_row(spec, m),
                    "k3": k3,
                    "k2": k2,
                    "input_gain_margin_low": lo,
                    "input_gain_margin_high": hi,
                }
            )
    lines += _table(header, body) + [""]
    one = designed_gains(RunSpec(ABLATION_CASE, "digital-ade-nftsm", "sampled", 1e-3, plan.duration))
    k3, k2 = _k3_k2(one)
    lo, hi = input_gain_margin(one.params)
    lines += [
        f"At h = 1 ms the default design (k3 = {k3:.0f}, k2 = {k2:,.0f}) keeps the linearised loop stable for κ "
        f"from {lo:.2g} to " + (f"at least {hi:.3g} (the end of the scan)." if hi >= 10.0 else f"{hi:.3g}."),
        "",
    ]
    return "\n".join(lines) + "\n", {"ablation": ablation_rows, "bandwidth": bandwidth_rows}


def _row(spec: RunSpec, m: dict[str, Any]) -> dict[str, Any]:
    """The CSV columns of one run (SI units)."""
    return {
        "case": spec.case,
        "controller": spec.controller,
        "mode": spec.mode,
        "step_s": spec.step,
        "requested_s": spec.duration,
        "simulated_s": m["duration_s"],
        "stable": m["stable"],
        "failure": m["failure"],
        **{
            key: m[key]
            for key in (
                "max_abs_position_error_m",
                "max_abs_angle_error_rad",
                "rms_position_error_m",
                "rms_angle_error_rad",
                "max_abs_force_N",
                "force_total_variation_N",
                "estimate_settling_times_s",
            )
        },
        "controller_repr": m["controller"],
    }


# ---------------------------------------------------------------------- files
def write_csv_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    """Rows as a CSV table (lists joined by ``;``, None as empty)."""
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {
                    k: ";".join("" if x is None else repr(x) for x in v)
                    if isinstance(v, list)
                    else ("" if v is None else v)
                    for k, v in row.items()
                }
            )


def render(folder: Path, data: dict[str, Any], log: Callable[[str], None]) -> None:
    """Write the markdown tables and CSV files of ``data`` into ``folder``."""
    meta = data["meta"]
    plan = Plan(meta["duration_s"], meta["window_s"])
    runs = {rec["key"]: rec for rec in data["runs"]}
    for stem, renderer in (
        ("sampling", render_sampling),
        ("comparison", render_comparison),
        ("ablation", render_ablation),
    ):
        text, tables = renderer(plan, meta, runs)
        (folder / f"{stem}.md").write_text(text)
        for name, rows in tables.items():
            write_csv_rows(folder / f"{name}.csv", rows)
        log(f"wrote {folder / f'{stem}.md'} and {', '.join(f'{name}.csv' for name in tables)}")


def _git_description() -> str:
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain"], cwd=REPO, capture_output=True, text=True, check=True
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + (" with uncommitted changes" if dirty.strip() else "")


def environment() -> dict[str, str]:
    """Versions and machine, for the generated files' banner."""
    import numba
    import scipy

    return {
        "pus6": pus6.__version__,
        "git": _git_description(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "machine": f"{platform.machine()}, {os.cpu_count() or 1} CPUs",
    }


def _json_ready(value: Any) -> Any:
    """NaN and infinite floats as None (strict JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="./run study",
        description="Control study of pus6: simulate the paper's Section 5.2 cases and write docs/sampling.md "
        "(error and stability of the paper's ADE-NFTSM against the sampling period h), docs/comparison.md "
        "(all controllers x both cases x {continuous, 1 ms, 10 ms}) and docs/ablation.md (the digital design's "
        f"ingredients and pole placement), with their CSV tables and the data file {DATA_FILE}. The full study "
        "(60 runs) takes about 15 min on a 2-core machine.",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"smoke test: {QUICK_DURATION:g}-s runs and {QUICK_WINDOW:g}-s windows, written to "
        "results/study-quick/ unless --out is given",
    )
    parser.add_argument("--out", type=Path, metavar="DIR", help="output folder (default docs/)")
    parser.add_argument(
        "--duration",
        type=float,
        metavar="SECONDS",
        help=f"length of the full runs (s; default {FULL_DURATION:g}, {QUICK_DURATION:g} with --quick)",
    )
    parser.add_argument(
        "--window",
        type=float,
        metavar="SECONDS",
        help=f"length of the h = 5e-5 and 1e-4 s runs (s; default {FULL_WINDOW:g}, {QUICK_WINDOW:g} with --quick)",
    )
    parser.add_argument(
        "--render-only",
        action="store_true",
        help=f"do not simulate: rewrite the tables from DIR/{DATA_FILE} of an earlier study",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    def log(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    default_out = REPO / ("results/study-quick" if args.quick else "docs")
    folder = args.out if args.out is not None else default_out
    data_path = folder / DATA_FILE
    if args.render_only:
        if not data_path.is_file():
            log(f"control study: error: {data_path} not found; run the study first")
            return 2
        render(folder, json.loads(data_path.read_text()), log)
        return 0

    duration = args.duration or (QUICK_DURATION if args.quick else FULL_DURATION)
    window = args.window or (QUICK_WINDOW if args.quick else FULL_WINDOW)
    for name, value in (("--duration", duration), ("--window", window)):
        if not (math.isfinite(value) and value > 0 and abs(value / 1e-2 - round(value / 1e-2)) < 1e-9):
            log(f"control study: error: {name} must be a positive multiple of 0.01 s, got {value:g}")
            return 2
    plan = Plan(duration, window)
    folder.mkdir(parents=True, exist_ok=True)
    started = datetime.datetime.now(datetime.timezone.utc)
    versions = environment()  # before the runs: the code they import is the code of this moment
    log(f"control study: {len(plan.all_runs())} runs ({duration:g} s, small-h windows {window:g} s) -> {folder}")
    clock = time.perf_counter()
    runs = execute(plan, log)
    wall = time.perf_counter() - clock
    meta = {
        "command": " ".join(["./run study", *(argv if argv is not None else sys.argv[1:])]).strip(),
        "started": started.strftime("%Y-%m-%d %H:%M UTC"),
        "finished": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "wall_time_s": wall,
        "quick": bool(args.quick),
        "duration_s": duration,
        "window_s": window,
        **versions,
    }
    data = {"meta": meta, "runs": runs}
    data_path.write_text(json.dumps(_json_ready(data), indent=1, allow_nan=False) + "\n")
    log(f"wrote {data_path}")
    render(folder, data, log)
    log(f"control study finished: {len(runs)} runs in {wall / 60:.1f} min ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
