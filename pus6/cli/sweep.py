"""The ``pus6 sweep`` command: a sweep file run on a dask cluster into one results table.

Registered by :mod:`pus6.cli`. The output folder holds ``sweep.toml`` (the sweep file as
given), the table (:mod:`pus6.sweeps.table`), the summary figures
(:mod:`pus6.sweeps.plots`), ``runs/<point hash>/`` with ``--keep-runs`` and, with ``--fmu``
and no ``--fmu-dir``, the FMUs built for the sweep (``fmu-python/`` or ``fmu-native/``).
Ctrl+C (or SIGTERM) stops submitting runs, lets short runs in progress finish (at most 5 s;
longer ones are cancelled) and keeps the table;
``--resume`` on the same folder runs the rest. Exit status 0 when every point has its row
(failed runs included: they are rows), 130/143 after a stop request.
"""

from __future__ import annotations

import argparse
import datetime
import subprocess
import sys
from collections import Counter
from pathlib import Path

from ..errors import InputError
from ..fmi import FMU_FILES, fmu_parameters
from ..results.folders import prepare_folder, remove_if_empty
from ..sim.interrupt import StopRequest
from ..sweeps.engine import RUNS_FOLDER, SweepOutcome, run_sweep
from ..sweeps.plots import save_summary_figures
from ..sweeps.runner import Engine
from ..sweeps.spec import SweepSpec, load_sweep
from ..sweeps.table import CSV, JOURNAL, PARQUET, TABLE_FILES
from .common import positive_int
from .progress import SweepProgress

__all__ = ["add_sweep_command", "SWEEP_FILES"]

#: The copy of the sweep file in the output folder.
SWEEP_COPY = "sweep.toml"
#: Files ``pus6 sweep`` writes (glob patterns), replaced with ``--overwrite``.
SWEEP_FILES = (*TABLE_FILES, SWEEP_COPY, "sweep-*.png")
#: Where ``build_fmu.py`` lives (a repository checkout).
BUILD_SCRIPT = Path(__file__).resolve().parents[2] / "build_fmu.py"


def add_sweep_command(commands: argparse._SubParsersAction) -> None:
    """Register ``pus6 sweep``."""
    parser = commands.add_parser(
        "sweep",
        help="run a scenario over axes of parameters on a dask cluster (grid, random, zipped) into one table",
        description="Run every point of a sweep file (a base scenario, fixed overrides and [[axis]] tables over "
        "dotted scenario keys; docs/sweeps.md) on a dask.distributed cluster: a LocalCluster of worker processes "
        "by default, or a running scheduler. Writes results.parquet and results.csv (a column per axis, per "
        "metric of metrics.json, status, stop reason, wall time, worker, seed, point hash), rows.jsonl (each "
        "finished run at once) and summary figures. A failed run is a row with its reason. Ctrl+C stops "
        "submitting and keeps the table; --resume runs only the points not yet in it.",
    )
    parser.add_argument("sweep", type=Path, metavar="SWEEP.toml", help="the sweep file")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="output folder; default results/sweep-<name>-<date>-<time>")
    parser.add_argument("--overwrite", action="store_true",
                        help="delete a previous sweep's table and figures in --out first")
    parser.add_argument("--resume", action="store_true",
                        help="keep the rows already in --out and run only the points not in them (by point hash)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="address of a running dask scheduler, e.g. tcp://host:8786 (default: a LocalCluster)")
    parser.add_argument("--workers", type=positive_int, metavar="N",
                        help="worker processes of the LocalCluster (default: the number of CPUs)")
    parser.add_argument("--keep-runs", action="store_true",
                        help=f"keep each run's results folder in DIR/{RUNS_FOLDER}/<point hash>/ (no figures)")
    # dest: not "fmu", which makes pus6.cli.main leave with os._exit (pythonfmu in this process);
    # the FMUs of a sweep run in the worker processes.
    parser.add_argument("--fmu", dest="fmu_kind", choices=("python", "native"),
                        help="run each point through the pythonfmu or native FMUs (paper cases, sampled mode)")
    parser.add_argument("--fmu-dir", type=Path, metavar="DIR",
                        help="with --fmu: folder holding the FMUs; default: build them once into DIR/fmu-<kind>")
    parser.add_argument("--no-plots", action="store_true", help="do not draw the summary figures")
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    parser.set_defaults(handler=_run)


def _output_folder(args: argparse.Namespace, spec: SweepSpec) -> tuple[Path, bool]:
    if args.out is None:
        if args.resume:
            raise InputError("--resume needs --out naming the folder of the sweep to continue")
        args.out = Path("results") / f"sweep-{spec.name}-{datetime.datetime.now():%Y%m%d-%H%M%S}"
    if args.resume and args.overwrite:
        raise InputError("--resume keeps the table in --out and --overwrite deletes it: give one of them")
    return prepare_folder(args.out, () if args.resume else SWEEP_FILES, overwrite=args.overwrite)


def _engine(args: argparse.Namespace, spec: SweepSpec, out: Path) -> Engine:
    """The in-process engine, or the FMU engine with the FMUs checked (or built) before the sweep."""
    if args.fmu_kind is None:
        if args.fmu_dir is not None:
            raise InputError("--fmu-dir needs --fmu python or --fmu native")
        return Engine()
    for scenario in spec.scenarios:
        base = spec.base(scenario)
        if base.mode != "sampled":
            raise InputError(f"--fmu runs a sampled co-simulation; the scenario {base.name} is in continuous mode")
        fmu_parameters(base, base.step)  # a scenario the FMUs cannot express: refused before the sweep
    folder = args.fmu_dir if args.fmu_dir is not None else out / f"fmu-{args.fmu_kind}"
    missing = [name for name in FMU_FILES.values() if not (folder / name).is_file()]
    if missing and args.fmu_dir is not None:
        raise InputError(f"--fmu-dir {folder} lacks {', '.join(missing)}; build them with "
                         f"`python build_fmu.py --kind {args.fmu_kind} --out {folder}`")
    if missing:
        _build_fmus(args.fmu_kind, folder)
    return Engine(fmu=args.fmu_kind, fmu_dir=str(folder.resolve()))


def _build_fmus(kind: str, folder: Path) -> None:
    if not BUILD_SCRIPT.is_file():
        raise InputError(f"--fmu {kind} needs FMUs: no {BUILD_SCRIPT.name} beside the pus6 package to build them; "
                         "build them elsewhere and pass --fmu-dir")
    print(f"building the {kind} FMUs into {folder} ...", file=sys.stderr)
    done = subprocess.run([sys.executable, str(BUILD_SCRIPT), "--kind", kind, "--out", str(folder)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        tail = (done.stderr or done.stdout).strip().splitlines()[-3:]
        raise InputError(f"building the {kind} FMUs failed: " + " | ".join(tail))


def _summary(outcome: SweepOutcome, out: Path) -> str:
    statuses = Counter(row["status"] for row in outcome.table.rows)
    rate = f", {outcome.run / outcome.seconds:.2f} runs/s" if outcome.run and outcome.seconds > 0 else ""
    lines = [
        f"{outcome.points} points: {outcome.skipped} already in the table, {outcome.run} run now "
        f"({outcome.failed} not ok) in {outcome.seconds:.1f} s on {outcome.workers} worker thread(s){rate}",
        "table: " + ", ".join(f"{count} {status}" for status, count in sorted(statuses.items())),
        f"results: {out / PARQUET}, {out / CSV}",
    ]
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    spec = load_sweep(args.sweep)
    if args.scheduler is not None and args.workers is not None:
        raise InputError("--workers sizes the LocalCluster; with --scheduler the cluster's own workers run")
    for scenario in spec.scenarios:  # the base scenarios and the overrides are checked before a folder is made
        spec.base(scenario)
    out, created = _output_folder(args, spec)
    try:
        engine = _engine(args, spec, out)
        (out / SWEEP_COPY).write_text(spec.text)
        progress = None if args.quiet else SweepProgress()
        with StopRequest() as stop:
            try:
                outcome = run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                                    keep_runs=args.keep_runs, engine=engine, progress=progress, stop=stop)
            finally:
                if progress is not None:
                    progress.close()
    except BaseException:
        if created and not (out / JOURNAL).exists():  # nothing was run: leave no empty sweep folder
            (out / SWEEP_COPY).unlink(missing_ok=True)
            remove_if_empty(out)
        raise
    if not args.no_plots and outcome.table.rows:
        figures = save_summary_figures(outcome.table.rows, spec, out)
        print(f"figures: {', '.join(path.name for path in figures)}")
    print(_summary(outcome, out))
    if outcome.interrupted:
        print(f"pus6 sweep: {stop.signal.name}: stopped; the table keeps every finished run; "
              f"continue with --resume --out {out}", file=sys.stderr)
        return stop.exit_status
    return 0
