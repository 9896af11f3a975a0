"""The gait study: every controller on the three gait presets, ideal vs encoder sensing,
payload known vs 20 % unknown, at h = 1 ms.

Runs 5 controllers x 3 built-in gait scenarios (``gait-td-7y``, ``gait-cp-7y``,
``gait-fast-12y``) x 2 sensing models (``ideal``: exact state feedback; ``encoders``: the
scenario's ``[sensing]``, 1 µm encoders with one sample of delay) x 2 payload models
(``known``: the controller's model holds the whole payload; ``unknown``: the scenario's 80 %,
i.e. the payload unknown by 20 %), each for 10 s (the ramp and 8 whole strides of
``gait-td-7y``; ``--duration``), on a dask LocalCluster
(:func:`pus6.sweeps.cluster.dask_client`). Every finished run is cached at once in
``--cache`` (one JSON file per run, named by the hash of its resolved scenario), so an
interrupted study resumes where it stopped and a repeated one only redraws.

Writes into ``--docs`` (default ``docs/``):

* the study section of ``gait.md`` (between the ``gait-study`` markers): settings, wall time,
  one table per preset, the targets of the clinic issue checked for the digital ADE-NFTSM on
  ``gait-td-7y``, and what the numbers say about the choice of controller;
* ``gait-study.csv``: one row per run (the table's numbers, full precision);
* ``img/gait-study-errors-<preset>.png``: the error per clinical axis over the last whole gait
  cycle, every controller, encoder sensing, payload unknown by 20 %;
* ``img/gait-study-forces.png``: the applied actuator forces of the digital ADE-NFTSM over that
  cycle against the drives' force limit, per preset.

Run ``./run study gait`` (the wall time is in the generated section) or
``python studies/gait_study.py [--duration S] [--workers N]``; ``--render-only`` redraws from the
cache without simulating; ``--help`` lists the options.
The runs are named in :mod:`gait_plan`; the tables, figures and the section are written by
:mod:`gait_render`.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from gait_plan import PRESETS, RunSpec, plan  # noqa: E402
from gait_render import error_figure, force_figure, replace_section, study_section, summary, write_csv  # noqa: E402

from pus6.results import run_metrics  # noqa: E402
from pus6.scenario import Scenario  # noqa: E402
from pus6.sweeps.cluster import dask_client  # noqa: E402

PHASE_POINTS = 101
#: Simulated time per run (s): the two-stride ramp and 8 whole strides of gait-td-7y.
DURATION = 10.0


def run_one(scenario_toml: str) -> dict[str, Any]:
    """Simulate one resolved scenario: its metrics and the traces of its last whole gait cycle.

    Runs in a dask worker; never raises (an exception is returned as ``{"error": ...}``).
    """
    started = time.perf_counter()
    try:
        scenario = Scenario.from_text(scenario_toml, source="gait study")
        result = scenario.run()
        metrics = run_metrics(scenario, result)
        traces = last_cycle_traces(result.time, result.signals, metrics)
    except Exception as exc:  # noqa: BLE001 - a failed run is recorded, the study goes on
        return {"error": f"{type(exc).__name__}: {exc}", "wall_time_s": time.perf_counter() - started}
    return {"metrics": metrics, "traces": traces, "wall_time_s": time.perf_counter() - started}


def last_cycle_traces(times: np.ndarray, signals: dict[str, np.ndarray], metrics: dict[str, Any]) -> dict | None:
    """Error per clinical axis (mm, deg) and applied forces (N) over the last whole gait cycle,
    resampled at :data:`PHASE_POINTS` points of the cycle (0..100 %); None without a whole cycle."""
    cycles, period = metrics.get("gait_cycles") or 0, metrics.get("stride_time_s")
    if not cycles or period is None:
        return None
    start = metrics["gait_cycles_start_s"] + (cycles - 1) * period
    phase = np.linspace(0.0, 1.0, PHASE_POINTS)
    at = start + phase * period
    scale = np.array([1e3, 1e3, 1e3, math.degrees(1.0), math.degrees(1.0), math.degrees(1.0)])
    error = (signals["x"] - signals["x_d"]) * scale
    forces = signals["tau_applied"] if "tau_applied" in signals else signals["tau"]
    return {
        "phase_percent": (100.0 * phase).tolist(),
        "error": [np.interp(at, times, error[:, j]).tolist() for j in range(6)],
        "force_N": [np.interp(at, times, forces[:, i]).tolist() for i in range(6)],
    }


def run_key(scenario_toml: str) -> str:
    """Cache name of a run: the hash of its resolved scenario."""
    return hashlib.sha256(scenario_toml.encode()).hexdigest()[:16]


def execute(runs: Sequence[RunSpec], duration: float, cache: Path, workers: int,
            simulate: bool = True) -> tuple[dict[RunSpec, dict], int]:
    """Every run's record, from the cache or simulated on a LocalCluster (cached as it finishes),
    and how many were simulated.

    Raises
    ------
    FileNotFoundError
        With ``simulate=False`` (``--render-only``), when a run is not in the cache.
    """
    tomls = {run: run.scenario(duration).to_toml() for run in runs}
    records: dict[RunSpec, dict] = {}
    todo: dict[str, RunSpec] = {}
    for run, text in tomls.items():
        path = cache / f"{run_key(text)}.json"
        if path.exists():
            records[run] = json.loads(path.read_text())
        else:
            todo[text] = run
    if todo and not simulate:
        raise FileNotFoundError(f"{len(todo)} of the {len(runs)} runs ({duration:g} s) are not in the cache {cache}; "
                                "run the study first (./run study gait)")
    cache.mkdir(parents=True, exist_ok=True)
    print(f"gait study: {len(runs)} runs, {len(records)} cached, {len(todo)} to simulate on {workers} worker(s)",
          file=sys.stderr)
    if not todo:
        return records, 0
    from distributed import as_completed  # distributed: heavy, imported only when runs are missing

    started = time.perf_counter()
    with dask_client(None, workers) as client:
        futures = {client.submit(run_one, text, pure=False): text for text in todo}
        for done, future in enumerate(as_completed(futures), start=1):
            text = futures[future]
            record = {**future.result(), "run": dataclasses.asdict(todo[text])}
            path = cache / f"{run_key(text)}.json"
            path.with_suffix(".tmp").write_text(json.dumps(record))
            path.with_suffix(".tmp").replace(path)
            records[todo[text]] = record
            elapsed = time.perf_counter() - started
            left = elapsed / done * (len(todo) - done)
            print(f"  {done}/{len(todo)} {todo[text].preset} {todo[text].controller} {todo[text].sensing} "
                  f"{todo[text].payload}: {record.get('error') or 'done'} ({elapsed:.0f} s, ~{left:.0f} s left)",
                  file=sys.stderr)
    return records, len(todo)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration", type=float, default=DURATION,
                        help=f"simulated time per run in s (default {DURATION:g}; the presets run 30 s)")
    parser.add_argument("--workers", type=int, default=2, help="dask worker processes (default 2)")
    parser.add_argument("--cache", type=Path, default=ROOT / "build" / "gait-study",
                        help="folder of the cached runs (default build/gait-study)")
    parser.add_argument("--docs", type=Path, default=ROOT / "docs", help="where gait.md and the figures go")
    parser.add_argument("--render-only", action="store_true",
                        help="do not simulate: redraw from the cached runs (rc 2 if one is missing)")
    args = parser.parse_args(argv)
    if not args.duration > 0:
        parser.error(f"--duration must be > 0 s, got {args.duration}")
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    started = time.perf_counter()
    runs = plan()
    try:
        records, simulated = execute(runs, args.duration, args.cache, args.workers, simulate=not args.render_only)
    except FileNotFoundError as exc:
        parser.exit(2, f"gait study: error: {exc}\n")
    wall = time.perf_counter() - started
    rows = {run: summary(records[run]) for run in runs}
    import matplotlib  # matplotlib: heavy, imported only to draw (after the runs)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # matplotlib: after choosing its backend

    (args.docs / "img").mkdir(parents=True, exist_ok=True)
    for preset in PRESETS:
        figure = error_figure(preset, records)
        figure.savefig(args.docs / "img" / f"gait-study-errors-{preset}.png", dpi=90)
        plt.close(figure)
    figure = force_figure(records)
    figure.savefig(args.docs / "img" / "gait-study-forces.png", dpi=90)
    plt.close(figure)
    write_csv(args.docs / "gait-study.csv", rows)
    doc = args.docs / "gait.md"
    doc.write_text(replace_section(doc.read_text() if doc.exists() else "# Gait\n",
                                   study_section(rows, args.duration, wall, args.workers, simulated)))
    print(f"wrote {doc}, {args.docs / 'gait-study.csv'} and 4 figures ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
