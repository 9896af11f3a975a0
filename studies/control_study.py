"""Control study: the sampling, comparison and ablation tables behind docs/control.md.

Run with ``./run study control`` (or ``python studies/control_study.py``; ``./run study`` runs it first). It simulates the paper's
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

The runs and the linear analysis are in :mod:`control_plan`, the tables in :mod:`control_render`;
this script simulates the plan and records the runs.

The full study has 60 runs (the headers of the pages give the wall time of the last one); ``--quick``
shortens every run to a smoke test and writes to ``results/study-quick/`` unless ``--out`` is
given.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numba
import numpy as np
import scipy
from control_plan import CASES, DATA_FILE, FULL_DURATION, FULL_WINDOW, QUICK_DURATION, QUICK_WINDOW, Plan, RunSpec
from control_render import mm, render

import pus6
from pus6.results.file_record import json_ready
from pus6.results.metrics import compute_metrics
from pus6.scenario import Scenario, load_scenario
from pus6.sim.simulation import SimulationResult

REPO = Path(__file__).resolve().parent.parent


# ---------------------------------------------------------------------- runs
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
            f"{prefix}: {status}, max |e| {mm(m['max_abs_position_error_m'])} mm / "
            f"{mm(m['max_abs_angle_error_rad'])} mrad ({wall:.1f} s)"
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


# ---------------------------------------------------------------------- environment and command line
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
    return {
        "pus6": pus6.__version__,
        "git": _git_description(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
        "machine": f"{platform.machine()}, {os.cpu_count() or 1} CPUs",
    }


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="./run study control",
        description="Control study of pus6: simulate the paper's Section 5.2 cases and write docs/sampling.md "
        "(error and stability of the paper's ADE-NFTSM against the sampling period h), docs/comparison.md "
        "(all controllers x both cases x {continuous, 1 ms, 10 ms}) and docs/ablation.md (the digital design's "
        f"ingredients and pole placement), with their CSV tables and the data file {DATA_FILE}. The full study "
        "has 60 runs; the headers of the pages give the wall time of the last one.",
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
        "command": " ".join(["./run study control", *(argv if argv is not None else sys.argv[1:])]).strip(),
        "started": started.strftime("%Y-%m-%d %H:%M UTC"),
        "finished": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "wall_time_s": wall,
        "quick": bool(args.quick),
        "duration_s": duration,
        "window_s": window,
        **versions,
    }
    data = {"meta": meta, "runs": runs}
    data_path.write_text(json.dumps(json_ready(data), indent=1, allow_nan=False) + "\n")
    log(f"wrote {data_path}")
    render(folder, data, log)
    log(f"control study finished: {len(runs)} runs in {wall / 60:.1f} min ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
