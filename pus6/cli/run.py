"""The ``pus6 run`` command: one closed-loop scenario into a results folder and a metrics table.

The built-in ``paper-case1``/``paper-case2`` of Section 5.2 or a TOML file, in-process
(compiled or Python loop) or, with ``--fmu``, through the FMUs. Prints the metrics next to the
paper's reported numbers. Exit status 1 when the run stopped early (results still written);
Ctrl+C (SIGINT) or SIGTERM stops the run cleanly between two samples
(:mod:`pus6.sim.interrupt`): the results up to the last sample are written and the exit status
is 130 (SIGINT) or 143 (SIGTERM). Plugins add options and observers (:mod:`pus6.cli.plugins`).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._jit import cache_dir, kernels_cached
from ..errors import InputError
from ..fmi import cosimulate
from ..inputs.gait import ANGLE_AXES, AXES
from ..results import RESULT_FILES, save_run
from ..results.clinical_metrics import axis_keys
from ..results.metrics import comparison_rows, paper_comparable
from ..results.timeseries import FORMATS
from ..scenario import CONTROLLER_KINDS, MODES, Scenario, builtin_scenarios, load_scenario
from ..sim.compiled import LOOPS
from ..sim.interrupt import INTERRUPTED, StopRequest
from ..sim.simulation import SimulationResult
from .common import EXIT_OUT_OF_TOLERANCE, EXIT_UNSTABLE, add_output_options, cell, output_folder, positive_seconds
from .plugins import RunObserver
from .progress import ProgressBar

__all__ = ["add_run_command"]


def add_run_command(commands: argparse._SubParsersAction) -> None:
    """Register ``pus6 run`` (plugins add options to it, :mod:`pus6.cli.plugins`)."""
    builtins = ", ".join(builtin_scenarios())
    parser = commands.add_parser(
        "run",
        help="simulate a closed-loop scenario (the paper's Section 5.2 cases, or a TOML file)",
        description="Simulate a closed-loop scenario: the plant with its modelling error and disturbance, "
        "tracking the scenario's trajectory under the chosen controller. Writes a results folder with "
        "timeseries.csv (one row per sample), metrics.json, scenario.toml (the scenario as run) and PNG "
        "figures (disturbance estimate, trajectory, tracking error, forces), prints the folder and a metrics "
        "table next to the paper's reported numbers. Exit status 1 if the run stopped early (diverged, "
        "singular pose); the results up to that point are still written. Ctrl+C or SIGTERM stops the run "
        "between two samples, writes the results up to the last one and exits with 130 (SIGINT) or 143 (SIGTERM).",
    )
    parser.add_argument(
        "scenario",
        metavar="SCENARIO",
        help=f"built-in scenario name ({builtins}) or a scenario TOML file",
    )
    parser.add_argument(
        "--controller",
        choices=tuple(CONTROLLER_KINDS),
        help="controller kind (default: the scenario's, normally digital-ade-nftsm)",
    )
    parser.add_argument(
        "--step",
        type=positive_seconds,
        metavar="H",
        help="sampling period h in sampled mode, recording step in continuous mode (s); default: the scenario's",
    )
    parser.add_argument("--mode", choices=MODES, help="simulation mode (default: the scenario's, normally sampled)")
    parser.add_argument(
        "--duration", type=positive_seconds, metavar="SECONDS", help="simulated time (s); default: the scenario's"
    )
    add_output_options(parser, "results/<scenario>-<controller>-<date>-<time>")
    parser.add_argument("--no-plots", action="store_true", help="do not draw the PNG figures")
    parser.add_argument(
        "--loop",
        choices=LOOPS,
        default="auto",
        help="in-process sampled loop: compiled (numba, pus6.sim.compiled; an error naming what the run needs that it "
        "lacks), python, or auto (default: compiled when it supports the run, else python)",
    )
    parser.add_argument(
        "--format",
        choices=FORMATS,
        default="csv",
        help="time-series file: timeseries.csv (default, any CSV reader) or timeseries.parquet (smaller, faster)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    parser.add_argument(
        "--fmu",
        action="store_true",
        help="run through the three FMUs (scenario, controller, plant) with the fmpy master instead of in-process; "
        "build them first with `python build_fmu.py`",
    )
    parser.add_argument(
        "--fmu-dir", type=Path, metavar="DIR", help="folder with the FMUs (default build/fmu of the repository)"
    )
    parser.add_argument(
        "--coupling",
        choices=("gauss-seidel", "jacobi"),
        default="gauss-seidel",
        help="co-simulation master algorithm with --fmu (default gauss-seidel: controller before plant)",
    )
    parser.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    """Run ``pus6 run``: simulate, write the results folder, print the metrics; the exit status."""
    scenario = load_scenario(args.scenario).with_overrides(
        controller=args.controller, step=args.step, mode=args.mode, duration=args.duration
    )
    if args.fmu and scenario.mode != "sampled":
        raise InputError("--fmu runs a sampled co-simulation; drop --mode continuous")
    if args.fmu and args.loop != "auto":
        raise InputError(f"--loop {args.loop} chooses the in-process loop; drop it with --fmu")
    if not (args.fmu or args.quiet or kernels_cached()):
        print(f"pus6 run: the first run of this version of pus6 compiles its kernels into {cache_dir()} "
              "(1-2 minutes, once)", file=sys.stderr)
    # The folder is locked from before the run until its results are written (a second run into it fails at once).
    with output_folder(args, f"{scenario.name}-{scenario.controller_kind}", RESULT_FILES) as out, StopRequest() as stop:
        progress = None if args.quiet else ProgressBar(f"{scenario.name} ({scenario.controller_kind})")
        try:  # Ctrl+C / SIGTERM: stop between samples, then write what was recorded
            observers = [obs for factory in args.run_observers if (obs := factory(args, scenario)) is not None]
            for observer in observers:
                if (start := getattr(observer, "start", None)) is not None:  # optional (pus6.cli.plugins)
                    start(stop)
            started = time.perf_counter()
            result = _simulate(args, scenario, progress, observers, stop)
            wall = time.perf_counter() - started
        finally:
            if progress is not None:
                progress.close()
        if stop() and result.time.size == 0:
            print(f"pus6 run: {stop.signal.name}: {result.failure}; nothing written", file=sys.stderr)
            return stop.exit_status
        if result.wall_time_s is None:  # a co-simulation master does not time itself
            result.wall_time_s = wall
        started = time.perf_counter()
        metrics = save_run(out, scenario, result, with_plots=not args.no_plots, format=args.format)
        written = time.perf_counter() - started
    print(_metrics_table(metrics))
    simulated = float(result.time[-1] - result.time[0]) if result.time.size > 1 else 0.0
    where = "through the FMUs in " + str(args.fmu_dir or "build/fmu") if args.fmu else f"in-process, {result.loop} loop"
    print(f"real-time factor: {simulated / wall:.1f}x ({simulated:g} s simulated in {wall:.2f} s wall, {where})")
    print(f"results written in {written:.2f} s ({args.format}{'' if args.no_plots else ', figures'})")
    print(f"results: {out}")
    if stop():
        what = result.failure if result.failure.startswith(INTERRUPTED) else "received after the run"
        print(f"pus6 run: {stop.signal.name}: {what}; results up to then in {out}", file=sys.stderr)
        return stop.exit_status
    if not result.stable:
        print(f"pus6 run: warning: the run stopped early: {metrics['failure']}", file=sys.stderr)
    elif not metrics["within_tolerance"]:
        print(f"pus6 run: the run completed {metrics['verdict']}", file=sys.stderr)
    for observer in observers:
        observer.finish(result, out)
    if not result.stable:
        return EXIT_UNSTABLE
    return 0 if metrics["within_tolerance"] else EXIT_OUT_OF_TOLERANCE


def _simulate(
    args: argparse.Namespace,
    scenario: Scenario,
    progress: ProgressBar | None,
    observers: Sequence[RunObserver],
    stop: StopRequest,
) -> SimulationResult:
    """The run in-process or, with ``--fmu``, through the FMUs; ``stop`` is polled between samples."""
    if args.fmu:
        result = cosimulate(scenario, fmu_dir=args.fmu_dir, coupling=args.coupling, progress=progress, stop=stop)
    else:
        result = scenario.run(progress=progress, observer=_fan_out(observers), stop=stop, loop=args.loop)
    if progress is not None and result.stable:
        progress(1.0)
    return result


def _fan_out(observers: Sequence[RunObserver]) -> Callable[[float, Mapping[str, np.ndarray]], None] | None:
    """One simulation observer passing each sample to every run observer; None if there are none."""
    if not observers:
        return None

    def observe(t: float, values: Mapping[str, np.ndarray]) -> None:
        for observer in observers:
            observer.sample(t, values)

    return observe


def _metrics_table(metrics: Mapping[str, Any]) -> str:
    """The run's headline metrics (as written by :func:`pus6.results.save_run`), next to the
    paper's reported values when the run is one of the paper's (:func:`pus6.results.metrics.paper_comparable`)."""
    samples, last = metrics["samples"], metrics["duration_s"]
    if metrics["stable"]:
        status = f"{last:g} s simulated ({samples} samples), stable"
    elif samples:
        status = f"STOPPED EARLY after the sample at t = {last:g} s ({samples} samples): {metrics['failure']}"
    else:
        status = f"STOPPED EARLY before the first sample: {metrics['failure']}"
    scenario_name = metrics["scenario"]
    with_paper = paper_comparable(metrics)
    lines = [
        f"{scenario_name}: {metrics['controller_kind']}, {metrics['mode']} h = {metrics['step_s']:g} s, {status}",
        f"{'metric':<30} {'this run':>12}" + (f" {'paper':>12}" if with_paper else ""),
    ]
    if "supervisor_tripped" in metrics:  # a run under the safety supervisor (docs/safety.md)
        lines.insert(1, f"supervisor: {metrics['supervisor_message'] if metrics['supervisor_tripped'] else 'no trip'}")
    if metrics.get("drive_stop_time_s") is not None:  # the drives' own stop (docs/actuation.md)
        held = metrics["brakes_hold_time_s"]
        lines.insert(2, f"drives: stopped on their own from t = {metrics['drive_stop_time_s']:g} s (safe_stop = "
                        f"{metrics['safe_stop']!r}); " + (f"brakes holding from t = {held:g} s" if held is not None
                                                          else "the run ended before the brakes held"))
    for label, value, paper in comparison_rows(dict(metrics), scenario_name):
        lines.append(f"{label:<30} {cell(value):>12}" + (f" {cell(paper):>12}" if with_paper else ""))
    lines += [f"{label:<34} {cell(value):>8}" for label, value in _clinical_rows(metrics)]
    if metrics["stable"] and "verdict" in metrics:  # against the clinical tolerance (pus6.results.verdict)
        lines.append(f"verdict: {metrics['verdict']}")
    return "\n".join(lines)


def _clinical_rows(metrics: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """Rows ``(label with unit, value)`` of the clinical metrics (:mod:`pus6.results.clinical_metrics`)
    present in ``metrics``: errors per clinical axis, gait phase lags, actuator peaks (and the
    drives' saturation and friction, :mod:`pus6.results.actuation_metrics`)."""
    rows = [
        (f"max |error| {axis} ({key.rsplit('_', 1)[1]})", metrics[key])
        for axis, (key, _) in zip(AXES, axis_keys("max_abs_error"))
        if key in metrics
    ]
    rows += [
        (f"phase lag {angle} (% cycle)", metrics[f"phase_lag_{angle}_percent"])
        for angle in ANGLE_AXES
        if f"phase_lag_{angle}_percent" in metrics
    ]
    for key, label in (
        ("peak_slider_speed_m_s", "peak slider speed (m/s)"),
        ("peak_slider_speed_ratio", "peak slider speed / limit"),
        ("peak_force_ratio", "peak |force| / limit"),
        ("drive_saturated_fraction", "drives saturated (fraction)"),  # the rest: with [actuation]
        ("speed_limited_fraction", "speed-limited (fraction)"),
        ("friction_force_rms_N", "friction force rms (N)"),
        ("friction_energy_J", "friction energy (J)"),
    ):
        if metrics.get(key) is not None:
            rows.append((label, metrics[key]))
    return rows

