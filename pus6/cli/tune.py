"""The ``pus6 tune`` command: design-parameter search over scenarios and perturbed plants (:mod:`pus6.sweeps.tune`).

Writes into the output folder one sweep folder per scenario (``<n>-<scenario>/``: the sweep
file and its table, as ``pus6 sweep`` writes them), ``designs.csv`` (every design: its
parameters, feasibility, runs, failures and worst objectives) and ``pareto.csv`` (the Pareto
front of the feasible designs), and prints the front. ``--resume`` continues an interrupted
tuning in the same folder (the sweeps resume by point hash; a tuning with other options is
refused, :mod:`pus6.sweeps.record`). The folder is locked while the tuning runs. Exit status as
``pus6 sweep``'s: 1 when a run failed in the engine (status ``error``), 130/143 when stopped.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import sys
from collections.abc import Sequence
from pathlib import Path

from ..errors import InputError
from ..results.folders import exclusive_folder
from ..sweeps.cluster import BlockingStopRequest
from ..sweeps.engine import SweepOutcome
from ..sweeps.tune import DESIGN_SPACES, OBJECTIVES, Design, pareto_front, tune
from .common import positive_int
from .progress import SweepProgress
from .sweep import EXIT_FAILED_POINTS, add_cluster_options, cluster_options, report_bad_lines

__all__ = ["add_tune_command", "TUNE_FILES"]

#: Files ``pus6 tune`` writes at the top of its folder.
TUNE_FILES = ("designs.csv", "pareto.csv")
#: Column names (with units) of the objectives in the CSV files.
_OBJECTIVE_COLUMNS = {"error": "error_mm_or_mrad", "force_variation": "force_variation_N_per_s",
                      "saturation": "saturated_fraction"}


def add_tune_command(commands: argparse._SubParsersAction) -> None:
    """Register ``pus6 tune``."""
    parser = commands.add_parser(
        "tune",
        help="search controller design parameters over scenarios and perturbed plants; print the Pareto front",
        description="Sample the design space of the controller (digital-ade-nftsm: pole-placement bandwidth and "
        "damping, surface weights r1 and r2) with a Latin hypercube, run every design on every scenario and on "
        "perturbed plants (eps_M, eps_C, eps_G uniform in +-PERTURBATION) through the sweep machinery (dask), and "
        "score each design by its worst run: error = max(position error / 1 mm, angle error / 1 mrad), force "
        "variation (N/s) and saturated fraction. Designs with an unstable run are infeasible. Writes designs.csv "
        "and pareto.csv (the Pareto front of the feasible designs) and prints the front. See docs/sweeps.md.",
    )
    parser.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="built-in scenario names or TOML files")
    parser.add_argument("--controller", choices=tuple(DESIGN_SPACES), default="digital-ade-nftsm",
                        help="controller kind to tune (default digital-ade-nftsm)")
    parser.add_argument("--trials", type=positive_int, default=16, help="designs sampled besides the defaults "
                        "(default 16)")
    parser.add_argument("--plants", type=int, default=4, help="perturbed plants besides each scenario's own "
                        "(default 4)")
    parser.add_argument("--perturbation", type=float, default=0.3,
                        help="largest modelling error of a perturbed plant (default 0.3: +-30 %%)")
    parser.add_argument("--duration", type=float, metavar="SECONDS", help="simulated time per run; default each "
                        "scenario's")
    parser.add_argument("--seed", type=int, default=0, help="seed of the designs and plants (default 0)")
    parser.add_argument("--out", type=Path, metavar="DIR", help="output folder; default "
                        "results/tune-<controller>-<date>-<time>")
    parser.add_argument("--resume", action="store_true", help="continue a tuning in --out (finished runs are kept; "
                        "refused if --out holds a tuning with other options)")
    add_cluster_options(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    parser.set_defaults(handler=_run)


def _write_designs(path: Path, designs: Sequence[Design], names: Sequence[str]) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["design", *names, "feasible", "runs", "failed", *_OBJECTIVE_COLUMNS.values(), "first_failure"])
        for d in designs:
            writer.writerow([d.index, *(repr(d.values[n]) for n in names), str(d.feasible).lower(), d.runs, d.failed,
                             *(repr(d.scores[k]) for k in OBJECTIVES), d.failures[0] if d.failures else ""])


def _front_table(front: Sequence[Design], names: Sequence[str]) -> str:
    header = f"{'design':>6} " + " ".join(f"{n:>10}" for n in names) + \
        f" {'error':>9} {'F var N/s':>10} {'saturated':>9}"
    lines = [header]
    for d in front:
        lines.append(f"{d.index:>6} " + " ".join(f"{d.values[n]:>10.4g}" for n in names)
                     + f" {d.scores['error']:>9.4g} {d.scores['force_variation']:>10.4g}"
                     + f" {d.scores['saturation']:>9.3g}")
    return "\n".join(lines)


def _report(args: argparse.Namespace, out: Path, designs: Sequence[Design], outcomes: Sequence[SweepOutcome]) -> None:
    """Write designs.csv and pareto.csv and print the front (after the sweeps' bad journal lines)."""
    for outcome in outcomes:
        report_bad_lines(outcome, "tune")
    names = [p.name for p in DESIGN_SPACES[args.controller]]
    front = pareto_front(designs)
    _write_designs(out / "designs.csv", designs, names)
    _write_designs(out / "pareto.csv", front, names)
    feasible = sum(d.feasible for d in designs)
    runs = sum(o.run for o in outcomes)
    print(f"{len(designs)} designs (0 = the defaults) x {args.plants + 1} plants x {len(args.scenarios)} scenario(s): "
          f"{feasible} feasible (stable on every plant), {runs} runs now in {sum(o.seconds for o in outcomes):.1f} s")
    print("Pareto front (worst over plants and scenarios; error = max(position mm, angle mrad)):")
    print(_front_table(front, names) if front else "  (no feasible design)")
    print(f"results: {out / 'designs.csv'}, {out / 'pareto.csv'}")


def _run(args: argparse.Namespace) -> int:
    if args.out is None:
        if args.resume:
            raise InputError("--resume needs --out naming the folder of the tuning to continue")
        args.out = Path("results") / f"tune-{args.controller}-{datetime.datetime.now():%Y%m%d-%H%M%S}"
    if args.plants < 0:
        raise InputError(f"--plants must be >= 0, got {args.plants}")
    cluster = cluster_options(args)
    progress = None if args.quiet else SweepProgress()
    with BlockingStopRequest() as stop, exclusive_folder(args.out, () if args.resume else TUNE_FILES, "pus6 tune") as out:
        try:
            designs, outcomes = tune(args.scenarios, args.controller, out, trials=args.trials, plants=args.plants,
                                     perturbation=args.perturbation, duration=args.duration, seed=args.seed,
                                     resume=args.resume, progress=progress, stop=stop, **cluster)
        finally:
            if progress is not None:
                progress.close()
        _report(args, out, designs, outcomes)
    if any(o.interrupted for o in outcomes):
        print(f"pus6 tune: {stop.signal.name}: stopped; continue with --resume --out {out}", file=sys.stderr)
        return stop.exit_status
    errors = sum(o.statuses["error"] for o in outcomes)
    if errors:
        print(f"pus6 tune: {errors} run(s) failed in the engine (status error: a worker died or the run raised); "
              f"--resume --out {out} runs them again", file=sys.stderr)
        return EXIT_FAILED_POINTS
    return 0
