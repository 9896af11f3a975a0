"""The ``pus6 sweep`` command: a sweep file run on a dask cluster into one results table.

Registered by :mod:`pus6.cli`. The output folder holds ``sweep.toml`` (the sweep file as
given) and ``sweep.json`` (its record, :mod:`pus6.sweeps.record`: ``--resume`` with another
sweep file is refused before the folder is touched), the table (:mod:`pus6.sweeps.table`),
the summary figures (:mod:`pus6.sweeps.plots`), ``runs/<point hash>/`` with ``--keep-runs``
and, with ``--fmu`` and no ``--fmu-dir``, the FMUs built for the sweep (``fmu-python/`` or
``fmu-native/``). The folder is locked while the sweep runs (:mod:`pus6.results.folder_lock`).
Ctrl+C (or SIGTERM) stops submitting runs, lets short runs in progress finish (at most
:data:`pus6.sweeps.dispatch.STOP_GRACE`; longer ones are cancelled) and keeps the table
(without drawing the figures); ``--resume`` on the same folder runs the rest.

Exit status: 0 when every point has its row and none is ``error`` (``ok``, ``unstable`` and
``invalid`` are results); 1 when a point failed in the engine (a worker that died, a run that
raised: status ``error``; ``--resume`` runs them again); 130/143 after a stop request (SIGINT,
SIGTERM); 2 for an error in the input or a file that cannot be written. The summary counts the
rows of each status and the points not run.
"""

from __future__ import annotations

import argparse
import datetime
import subprocess
import sys
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..fmi import FMU_FILES, fmu_parameters
from ..results.folders import exclusive_folder
from ..sweeps.cluster import DEFAULT_DASHBOARD, BlockingStopRequest, worker_count
from ..sweeps.engine import RUNS_FOLDER, SweepOutcome, run_sweep
from ..sweeps.plots import save_summary_figures
from ..sweeps.record import RECORD, SWEEP_COPY, open_sweep_folder
from ..sweeps.runner import Engine
from ..sweeps.spec import SweepSpec, load_sweep
from ..sweeps.table import CSV, JOURNAL, PARQUET, TABLE_FILES
from .common import positive_int
from .progress import SweepProgress

__all__ = ["add_sweep_command", "add_cluster_options", "cluster_options", "host_port", "report_bad_lines",
           "SWEEP_FILES", "EXIT_FAILED_POINTS"]

#: Files ``pus6 sweep`` writes (glob patterns), replaced with ``--overwrite``.
SWEEP_FILES = (*TABLE_FILES, SWEEP_COPY, RECORD, "sweep-*.png")
#: Where ``build_fmu.py`` lives (a repository checkout).
BUILD_SCRIPT = Path(__file__).resolve().parents[2] / "build_fmu.py"
#: Exit status when a point failed in the engine (status ``error``).
EXIT_FAILED_POINTS = 1
#: Bad journal lines listed one by one; the rest are counted.
_LISTED_BAD_LINES = 10


def host_port(text: str) -> str:
    """argparse type: ``HOST:PORT`` (an empty host: every interface; port 0: one the OS picks)."""
    host, _, port = text.rpartition(":")
    if not _ or not port.isdigit() or not 0 <= int(port) <= 65535 or any(c.isspace() for c in host):
        raise argparse.ArgumentTypeError(f"expected HOST:PORT with a port 0..65535, e.g. 127.0.0.1:8787, got {text!r}")
    return text


def add_cluster_options(parser: argparse.ArgumentParser) -> None:
    """``--scheduler``, ``--workers``, ``--dashboard-address`` and ``--no-dashboard`` (``pus6 sweep``
    and ``pus6 tune``); read back by :func:`cluster_options`."""
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="address of a running dask scheduler, e.g. tcp://host:8786 (default: a LocalCluster); "
                        "its workers run pickled tasks: use only a scheduler you control (docs/security.md)")
    parser.add_argument("--workers", type=positive_int, metavar="N",
                        help="worker processes of the LocalCluster (default: the number of CPUs, also the most: "
                        "more are capped with a warning)")
    parser.add_argument("--dashboard-address", type=host_port, metavar="HOST:PORT",
                        help=f"where the LocalCluster's dashboard (HTTP) listens; default {DEFAULT_DASHBOARD} (this "
                        "machine only, a free port); another host, e.g. 0.0.0.0:8787, shows the sweep's tasks, "
                        "logs and machine to whoever reaches it (docs/security.md)")
    parser.add_argument("--no-dashboard", action="store_true", help="no dashboard (no HTTP server) at all")


def cluster_options(args: argparse.Namespace) -> dict[str, Any]:
    """The cluster keywords of :func:`pus6.sweeps.engine.run_sweep` from :func:`add_cluster_options`'
    options: combinations that make no sense are refused, ``--workers`` beyond the CPUs capped
    (warning on stderr)."""
    local_only = [name for name, given in (("--workers", args.workers is not None),
                                           ("--dashboard-address", args.dashboard_address is not None),
                                           ("--no-dashboard", args.no_dashboard)) if given]
    if args.scheduler is not None and local_only:
        raise InputError(f"{local_only[0]} concerns the LocalCluster; with --scheduler the cluster's own workers "
                         "and dashboard serve")
    if args.no_dashboard and args.dashboard_address is not None:
        raise InputError("--no-dashboard and --dashboard-address contradict each other: give one")
    if args.scheduler is not None:
        return {"scheduler": args.scheduler}
    workers, warning = worker_count(args.workers)
    if warning:
        print(f"pus6 {args.command}: warning: {warning}", file=sys.stderr)
    dashboard = None if args.no_dashboard else args.dashboard_address or DEFAULT_DASHBOARD
    return {"workers": workers, "dashboard": dashboard}


def add_sweep_command(commands: argparse._SubParsersAction) -> None:
    """Register ``pus6 sweep``."""
    parser = commands.add_parser(
        "sweep",
        help="run a scenario over axes of parameters on a dask cluster (grid, random, zipped) into one table",
        description="Run every point of a sweep file (a base scenario, fixed overrides and [[axis]] tables over "
        "dotted scenario keys; docs/sweeps.md) on a dask.distributed cluster: a LocalCluster of worker processes "
        "by default (dashboard on 127.0.0.1), or a running scheduler. Writes results.parquet and results.csv (a column per axis, per "
        "metric of metrics.json, status, stop reason, wall time, worker, seed, point hash), rows.jsonl (each "
        "finished run at once) and summary figures. A failed run is a row with its reason. Ctrl+C stops "
        "submitting and keeps the table; --resume runs only the points not yet in it (and those that failed in the "
        "engine), refused with another sweep file. Exit status 0 when every point ran, 1 when a point failed in the "
        "engine (status error), 130/143 when stopped.",
    )
    parser.add_argument("sweep", type=Path, metavar="SWEEP.toml", help="the sweep file")
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="output folder; default results/sweep-<name>-<date>-<time>")
    parser.add_argument("--overwrite", action="store_true",
                        help="delete a previous sweep's table and figures in --out first")
    parser.add_argument("--resume", action="store_true",
                        help="keep the rows already in --out and run only the points not in them (by point hash) and "
                        "those that failed in the engine (status error); refused if --out holds another sweep")
    add_cluster_options(parser)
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


def _output_folder(args: argparse.Namespace, spec: SweepSpec) -> Path:
    if args.out is None:
        if args.resume:
            raise InputError("--resume needs --out naming the folder of the sweep to continue")
        args.out = Path("results") / f"sweep-{spec.name}-{datetime.datetime.now():%Y%m%d-%H%M%S}"
    if args.resume and args.overwrite:
        raise InputError("--resume keeps the table in --out and --overwrite deletes it: give one of them")
    return args.out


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
    """What the sweep did: the session, the table's rows by status, the bad journal lines, the files."""
    rate = f", {outcome.run / outcome.seconds:.2f} runs/s" if outcome.run and outcome.seconds > 0 else ""
    bad = outcome.table.bad_lines
    table = ", ".join(f"{count} {status}" for status, count in outcome.statuses.items())
    lines = [
        f"{outcome.points} points: {outcome.skipped} already in the table, {outcome.run} run now "
        f"({outcome.failed} not ok) in {outcome.seconds:.1f} s on {outcome.workers} worker thread(s){rate}",
        f"table: {table}; {outcome.not_run} not run" + (f"; {len(bad)} bad line(s) of {JOURNAL} skipped" if bad else ""),
    ]
    files = [str(path) for path in (out / PARQUET, out / CSV) if path.is_file()]
    lines.append(f"results: {', '.join(files)}" if files else "results: none (no row)")
    return "\n".join(lines)


def report_bad_lines(outcome: SweepOutcome, command: str) -> None:
    """Warn on stderr about the journal lines the sweep skipped (the first ten, then a count)."""
    bad, path = outcome.table.bad_lines, outcome.table.journal.path
    for line in bad[:_LISTED_BAD_LINES]:
        print(f"pus6 {command}: warning: {path} line {line.number}: {line.reason} (skipped)", file=sys.stderr)
    if len(bad) > _LISTED_BAD_LINES:
        print(f"pus6 {command}: warning: {len(bad) - _LISTED_BAD_LINES} more bad lines in {path}", file=sys.stderr)


def _sweep(args: argparse.Namespace, spec: SweepSpec, cluster: dict[str, Any], out: Path,
           stop: BlockingStopRequest) -> SweepOutcome:
    """Record (or check) the folder's sweep, then run it; the record is removed again if it was
    written now and no row came (a failure, a stop before the first row)."""
    wrote = not (out / SWEEP_COPY).exists()
    open_sweep_folder(out, spec, args.resume, Engine(fmu=args.fmu_kind).name)
    progress = None if args.quiet else SweepProgress()
    try:
        engine = _engine(args, spec, out)
        return run_sweep(spec, out, resume=args.resume, keep_runs=args.keep_runs, engine=engine,
                         progress=progress, stop=stop, **cluster)
    finally:
        if progress is not None:
            progress.close()
        if wrote and not (out / JOURNAL).exists():
            for name in (SWEEP_COPY, RECORD):
                (out / name).unlink(missing_ok=True)


def _exit_status(outcome: SweepOutcome, out: Path, stop: BlockingStopRequest) -> int:
    """The exit status of the command (module docstring), with its reason on stderr."""
    if outcome.interrupted:
        kept = (f"the table keeps every finished run (no figures drawn); continue with --resume --out {out}"
                if outcome.table.rows else "no point had finished")
        print(f"pus6 sweep: {stop.signal.name}: stopped; {kept}", file=sys.stderr)
        return stop.exit_status
    errors = outcome.statuses["error"]
    if errors:
        print(f"pus6 sweep: {errors} point(s) failed in the engine (status error: a worker died or the run raised; "
              f"stop_reason says why); --resume --out {out} runs them again", file=sys.stderr)
        return EXIT_FAILED_POINTS
    return 0


def _run(args: argparse.Namespace) -> int:
    with BlockingStopRequest() as stop:  # from here a first Ctrl+C asks for a stop, seen between two steps
        spec = load_sweep(args.sweep)
        cluster = cluster_options(args)
        for scenario in spec.scenarios:  # the base scenarios and the overrides are checked before a folder is made
            spec.base(scenario)
        folder = _output_folder(args, spec)
        patterns = () if args.resume else SWEEP_FILES
        with exclusive_folder(folder, patterns, "pus6 sweep", overwrite=args.overwrite) as out:
            outcome = _sweep(args, spec, cluster, out, stop)
            report_bad_lines(outcome, "sweep")
            if not args.no_plots and outcome.table.rows and not outcome.interrupted:
                figures = save_summary_figures(outcome.table.rows, spec, out)
                print(f"figures: {', '.join(path.name for path in figures)}")
            print(_summary(outcome, out))
        return _exit_status(outcome, out, stop)
