"""The robustness study: the digital ADE-NFTSM against the baselines over modelling error,
unknown payload, sampling period and sensing noise, on the paper cases and the gait presets.

The grids are the sweep files in ``studies/robustness/`` (the ``pus6 sweep`` format, so each
one can also be run alone: ``pus6 sweep studies/robustness/paper-step.toml``). This script runs
every one of them with :func:`pus6.sweeps.engine.run_sweep` on one dask LocalCluster
(``--workers``, default 2), each into its own folder of ``--cache`` (default
``build/robustness-study/<sweep name>/``) with ``resume=True``: every finished run is journalled
at once, so an interrupted study continues where it stopped and a repeated one only redraws.

Writes into ``--docs`` (default ``docs/``):

* ``robustness.md`` (generated; the top says so): the settings and grids, the measured wall
  time, what the maps show (stability boundaries, where each controller fails and why, with
  the numbers), and one table per sweep;
* ``robustness.csv``: one row per run of every sweep (sweep, scenario, controller, the axis
  values, status, errors, peak force, failure);
* ``img/robustness-<sweep>-stability.png``: the stability map of each sweep over its two
  axes (controller x axis value, per scenario; payload x period per controller);
* ``img/robustness-<sweep>-error.png``: the worst position and angle errors against the
  sweep's axis, one line per controller, one panel column per scenario.

Run ``./run study robustness`` or ``python studies/robustness_study.py [--workers N]``
(``--render-only`` redraws from the cache without simulating). The
reductions of the sweeps' rows are in :mod:`robustness_reduce`, the document and the figures in
:mod:`robustness_render`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from robustness_reduce import reduce_cache  # noqa: E402
from robustness_render import document, sweep_section, write_csv  # noqa: E402

from pus6.sweeps.cluster import dask_client  # noqa: E402
from pus6.sweeps.engine import Progress, run_sweep  # noqa: E402
from pus6.sweeps.points import resolved_points  # noqa: E402
from pus6.sweeps.runner import Engine  # noqa: E402
from pus6.sweeps.spec import SweepSpec, load_sweep  # noqa: E402
from pus6.sweeps.table import ResultsTable  # noqa: E402

SWEEPS_DIR = ROOT / "studies" / "robustness"
#: The sweeps in the order they run and appear in the document (cheap paper-case ones first).
SWEEPS = ("paper-model-error", "paper-payload", "paper-step", "paper-payload-step", "paper-noise",
          "gait-model-error", "gait-payload", "gait-step", "gait-noise")
#: Sessions' wall time per sweep (s), kept in the cache so the document states the whole cost.
TIMING_FILE = "timing.json"


def sweep_specs(folder: Path = SWEEPS_DIR) -> dict[str, SweepSpec]:
    """The study's sweep files, read and checked, by sweep name (:data:`SWEEPS` order)."""
    return {name: load_sweep(folder / f"{name}.toml") for name in SWEEPS}


def _progress(name: str, started: float, entry: dict[str, float], save: Callable[[], None]) -> Progress:
    """Progress on stderr after each row; the sweep's timing ``entry`` (wall s and runs summed
    over the sessions) brought up to date and saved, so a killed session still counts."""
    wall, runs = entry["wall_s"], entry["runs"]

    def report(done: int, failed: int, total: int) -> None:
        elapsed = time.perf_counter() - started
        entry["wall_s"], entry["runs"] = wall + elapsed, runs + done
        save()
        left = elapsed / done * (total - done) if done else math.nan
        print(f"\r  {name}: {done}/{total} runs, {failed} not stable, {elapsed:.0f} s, ~{left:.0f} s left",
              end="", file=sys.stderr, flush=True)
    return report


def missing_points(spec: SweepSpec, out: Path) -> int:
    """How many points of ``spec`` have no row yet in the table of folder ``out``."""
    done = ResultsTable(out, spec.axis_keys).load().hashes if out.is_dir() else set()
    return sum(point.point_hash not in done for point in resolved_points(spec, Engine().name))


def execute(specs: Mapping[str, SweepSpec], cache: Path, workers: int,
            simulate: bool = True) -> dict[str, dict[str, float]]:
    """Run every sweep into ``cache/<name>`` (resumed), on one LocalCluster started only if
    some point is still missing; the timing record (wall time summed over sessions, runs).

    Raises
    ------
    FileNotFoundError
        With ``simulate=False`` (``--render-only``), when a point has no row in the cache.
    """
    cache.mkdir(parents=True, exist_ok=True)
    timing_path = cache / TIMING_FILE
    timing = json.loads(timing_path.read_text()) if timing_path.exists() else {}

    def save() -> None:
        timing_path.with_suffix(".tmp").write_text(json.dumps(timing, indent=1))
        timing_path.with_suffix(".tmp").replace(timing_path)

    missing = {name: count for name, spec in specs.items() if (count := missing_points(spec, cache / name))}
    if not missing:
        return timing
    if not simulate:
        counts = ", ".join(f"{name} {count}" for name, count in missing.items())
        raise FileNotFoundError(f"points missing from the cache {cache} ({counts}); "
                                "run the study first (./run study robustness)")
    with dask_client(None, workers) as client:
        address = client.scheduler.address
        for name, spec in specs.items():
            out = cache / name
            out.mkdir(exist_ok=True)
            entry = timing.setdefault(name, {"wall_s": 0.0, "runs": 0})
            started = time.perf_counter()
            outcome = run_sweep(spec, out, scheduler=address, resume=True,
                                progress=_progress(name, started, entry, save))
            print(f"\n  {name}: {outcome.points} points, {outcome.skipped} cached, {outcome.run} run "
                  f"({outcome.failed} not stable) in {outcome.seconds:.0f} s", file=sys.stderr)
    return timing


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=2, help="dask worker processes (default 2)")
    parser.add_argument("--cache", type=Path, default=ROOT / "build" / "robustness-study",
                        help="folder of the sweeps' tables, resumed (default build/robustness-study)")
    parser.add_argument("--docs", type=Path, default=ROOT / "docs", help="where robustness.md and the figures go")
    parser.add_argument("--render-only", action="store_true",
                        help="do not simulate: redraw from the cached tables (rc 2 if a point is missing)")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    specs = sweep_specs()
    try:
        timing = execute(specs, args.cache, args.workers, simulate=not args.render_only)
    except FileNotFoundError as exc:
        parser.exit(2, f"robustness study: error: {exc}\n")
    reduced = reduce_cache(specs, args.cache)
    import matplotlib  # matplotlib: heavy, imported only to draw (after the runs)

    matplotlib.use("Agg")
    images = args.docs / "img"
    images.mkdir(parents=True, exist_ok=True)
    sections = {name: sweep_section(name, spec, rows, images) for name, (spec, rows) in reduced.items()}
    count = write_csv(args.docs / "robustness.csv", reduced)
    doc = args.docs / "robustness.md"
    doc.write_text(document(reduced, timing, args.workers, sections))
    print(f"wrote {doc}, {args.docs / 'robustness.csv'} ({count} runs) and the figures in {images}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
