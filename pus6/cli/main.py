"""The ``pus6`` command line (also ``python -m pus6``).

Each subcommand has one ``_add_<name>_command`` function that registers its parser and sets
``handler`` to the function that runs it; :data:`_COMMANDS` lists them. A handler takes the
parsed arguments and returns the exit status. Errors pus6 raises on purpose (bad files,
unreachable poses, ...) and failures to write output become a one-line message on stderr
and exit status 2, without a traceback. Output folders are checked before the work starts
and never overwritten silently (:mod:`pus6.results.folders`, option ``--overwrite``).

Subcommands:

* ``inverse-dynamics``: the paper's Section 5.1 (or a user trajectory): actuator forces,
  CSV files, Figures 3 and 4 and a summary table.
* ``run``: a closed-loop scenario (built-in ``paper-case1``/``paper-case2`` of Section 5.2,
  or a TOML file): a results folder (:mod:`pus6.results`) and a metrics table next to the
  paper's reported numbers. Exit status 1 when the run stopped early (results still written).
  Ctrl+C (SIGINT) or SIGTERM stops the run cleanly between two samples (:mod:`pus6.sim.interrupt`):
  the results up to the last sample are written and the exit status is 130 (SIGINT) or 143
  (SIGTERM), ``128 +`` the signal number as in the shell.
* ``sweep``: a scenario over axes of parameters on a dask cluster, into one results table
  (:mod:`pus6.sweeps`, docs/sweeps.md); ``tune``: a search of controller design parameters on
  the same machinery, robust over perturbed plants, with its Pareto front.

Installed command plugins (:mod:`pus6.cli.plugins`, entry-point group ``pus6.cli``) add further
subcommands, and options and observers of ``run``: e.g. the browser viewer's ``view``,
``meshes`` and ``run --view``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from matplotlib.figure import Figure

from .. import __version__
from ..errors import InputError, Pus6Error
from ..inputs.gait import ANGLE_AXES, AXES
from ..inputs.trajectories import CsvTrajectory
from ..model.mechanism import Mechanism
from ..model.parameters import MechanismParameters
from ..results import RESULT_FILES, plots, save_run
from ..results.clinical_metrics import axis_keys
from ..results.folders import new_default_folder, prepare_folder, remove_if_empty, removed_on_failure
from ..results.metrics import comparison_rows, paper_comparable
from ..results.timeseries import FORMATS
from ..scenario import CONTROLLER_KINDS, MODES, Scenario, builtin_scenarios, load_scenario
from ..sim.compiled import LOOPS
from ..sim.interrupt import INTERRUPTED, StopRequest, exit_status
from ..sim.section51 import (
    MIRROR_PAIRS,
    InverseDynamicsResult,
    inverse_dynamics_along,
    mirror_symmetry_error,
    paper_inverse_dynamics,
    time_grid,
)
from ..sim.simulation import SimulationResult
from .plugins import CliExtension, RunObserver, load_plugins

__all__ = ["main", "build_parser"]

#: Exit status for errors in the user's input (argparse uses the same for bad options).
EXIT_USAGE = 2
#: Exit status of ``run`` when the simulation stopped early (diverged, singular, ...).
EXIT_UNSTABLE = 1
#: Exit status after Ctrl+C outside a run's sample loop (a run itself returns 128 + signal).
EXIT_INTERRUPTED = exit_status(2)

#: Defaults of ``inverse-dynamics`` for the paper's trajectories (s).
PAPER_DURATION = 10.0
PAPER_DT = 0.01


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``pus6`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0 on success, 2 on an error in the input (message on stderr), 130 or
        143 after Ctrl+C or SIGTERM.
    """
    args = build_parser().parse_args(argv)
    try:
        status = args.handler(args)
    except (Pus6Error, OSError) as exc:
        print(f"pus6 {args.command}: error: {exc}", file=sys.stderr)
        status = EXIT_USAGE
    except KeyboardInterrupt:
        print(f"pus6 {args.command}: interrupted", file=sys.stderr)
        status = EXIT_INTERRUPTED
    if getattr(args, "fmu", False):
        # pythonfmu 0.7.0 can abort the process at interpreter exit (a use-after-free in its
        # finalizePythonInterpreter destructor) after the work is done: leave without it.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    return status


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``pus6`` with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="pus6",
        description="Simulation and control toolkit for the 6-PUS pelvis-support parallel mechanism "
        "(Niu et al., Electronics 2025, 14, 1111). SI units throughout.",
    )
    parser.add_argument("--version", action="version", version=f"pus6 {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add_command in _COMMANDS:
        add_command(commands)
    run_parser = commands.choices["run"]
    extension = CliExtension(commands=commands, run_parser=run_parser)
    load_plugins(extension)
    run_parser.set_defaults(run_observers=tuple(extension.run_observers))
    return parser


# ---------------------------------------------------------------------- shared options
def _add_mechanism_options(parser: argparse.ArgumentParser) -> None:
    """Options that choose the mechanism model; read back by :func:`_mechanism`."""
    group = parser.add_argument_group("mechanism model")
    group.add_argument(
        "--params",
        type=Path,
        metavar="FILE.toml",
        help="mechanism parameters (any subset of the keys of MechanismParameters.to_toml); default: the paper's",
    )
    group.add_argument(
        "--euler-rates",
        choices=("exact", "paper"),
        default="exact",
        help="map from Euler-angle rates to angular velocity: exact (default) or the paper's omega = rates",
    )


def _mechanism(args: argparse.Namespace) -> Mechanism:
    params = MechanismParameters.from_toml(args.params) if args.params else MechanismParameters.paper()
    return Mechanism(params, euler_rates=args.euler_rates)


def _positive_seconds(text: str) -> float:
    """argparse type: a finite time > 0 (s)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (np.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite time > 0 s, got {text}")
    return value


def _add_output_options(parser: argparse.ArgumentParser, default: str) -> None:
    """``--out`` and ``--overwrite``; read back by :func:`_output_folder`."""
    parser.add_argument(
        "--out",
        type=Path,
        metavar="DIR",
        help=f"output folder (created if needed; refused if it already holds results); default {default}",
    )
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="with --out: delete the results already in the folder (only pus6's files) and write the new ones",
    )


def _output_folder(args: argparse.Namespace, stem: str, patterns: Sequence[str]) -> tuple[Path, bool]:
    """The checked output folder of a command (before its work) and whether it was created now."""
    if args.out is None:
        return new_default_folder("results", stem), True
    return prepare_folder(args.out, patterns, overwrite=args.overwrite)


class _ProgressBar:
    """Progress of a long computation on a text stream (normally stderr).

    Call it with the completed fraction (0..1) and :meth:`close` it at the end. On a
    terminal one line is redrawn (at most every 0.1 s); elsewhere (a log file, a pipe) a new
    line is written at every further 10 %.
    """

    WIDTH = 30
    REDRAW_INTERVAL = 0.1  # s

    def __init__(self, label: str, stream: TextIO | None = None) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.start = time.monotonic()
        self.fraction = 0.0
        self._drawn_at = -math.inf  # s since start (terminal)
        self._written: float | None = None  # fraction of the last line written (elsewhere)
        self.seconds_left: float | None = None

    def __call__(self, fraction: float, seconds_left: float | None = None) -> None:
        """Show ``fraction`` done; ``seconds_left`` (s) the caller's estimate of the time left
        (NaN: none yet), by default the elapsed time extrapolated over the fraction."""
        self.fraction = min(max(float(fraction), 0.0), 1.0)
        self.seconds_left = seconds_left
        if self.tty:
            now = time.monotonic() - self.start
            if now - self._drawn_at >= self.REDRAW_INTERVAL:
                self._drawn_at = now
                self.stream.write("\r" + self._line())
                self.stream.flush()
        elif self._written is None or int(10 * self.fraction) > int(10 * self._written):
            self._write_line()

    def close(self) -> None:
        """Show the last fraction reported and end the line."""
        if self.tty:
            self.stream.write("\r" + self._line() + "\n")
        elif self._written != self.fraction:
            self._write_line()
        self.stream.flush()

    def _write_line(self) -> None:
        self._written = self.fraction
        self.stream.write(self._line() + "\n")

    def _line(self) -> str:
        fraction = self.fraction
        filled = round(self.WIDTH * fraction)
        elapsed = time.monotonic() - self.start
        estimate = self.seconds_left
        if estimate is None:
            estimate = elapsed * (1.0 - fraction) / fraction if fraction > 0.0 else math.nan
        left = f", ~{estimate:.0f} s left" if fraction < 1.0 and math.isfinite(estimate) else ""
        bar = "#" * filled + "." * (self.WIDTH - filled)
        return f"{self.label} [{bar}] {100.0 * fraction:3.0f}% {elapsed:.1f} s elapsed{left}"


# ---------------------------------------------------------------------- inverse-dynamics
def _add_inverse_dynamics_command(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "inverse-dynamics",
        help="actuator forces along trajectories (the paper's Section 5.1, Figures 3 and 4)",
        description="Compute the actuator forces (gravity only, no external force) along the paper's four "
        "Section 5.1 trajectories, or along a trajectory from a CSV file. Writes one CSV per trajectory "
        "(columns time, x[1..6], d[1..6], condition, tau[1..6]) and PNG figures, and prints max |tau| per motor and the "
        "measured mirror symmetry (motors 1<->2, 3<->6, 4<->5) of trajectories (1)/(2) and (3)/(4). Samples beyond "
        "the condition limit (near a singularity, docs/conventions.md) get no forces (NaN) and exit status 1.",
    )
    parser.add_argument(
        "--trajectory",
        type=Path,
        metavar="FILE.csv",
        help="trajectory file with columns time, x[1..6] and optionally x_dot[1..6], x_ddot[1..6] "
        "(s, m, rad); default: the paper's trajectories (1)-(4)",
    )
    parser.add_argument(
        "--duration",
        type=_positive_seconds,
        metavar="SECONDS",
        help=f"time span from the start (s); default {PAPER_DURATION:g} for the paper, the whole file otherwise",
    )
    parser.add_argument(
        "--dt",
        type=_positive_seconds,
        metavar="SECONDS",
        help=f"sample step (s); default {PAPER_DT:g} for the paper, the file's own sample times otherwise",
    )
    _add_output_options(parser, "results/inverse-dynamics-<date>-<time>")
    _add_mechanism_options(parser)
    parser.set_defaults(handler=_run_inverse_dynamics)


#: Files ``inverse-dynamics`` writes (glob patterns), replaced with ``--overwrite``.
INVERSE_DYNAMICS_FILES = (
    "trajectory-[1-4].csv", "fig3-*.png", "fig4-*.png", "*-inverse-dynamics.csv", "*-driving-force.png",
)


def _run_inverse_dynamics(args: argparse.Namespace) -> int:
    mechanism = _mechanism(args)
    study = _paper_study if args.trajectory is None else _file_study
    trajectory = None if args.trajectory is None else CsvTrajectory.from_file(args.trajectory)
    times = _study_times(trajectory, args.duration, args.dt)
    out, created = _output_folder(args, args.command, INVERSE_DYNAMICS_FILES)
    with removed_on_failure(out, created):
        results, figures, symmetry = study(mechanism, trajectory, times)
    for stem, result in results.items():
        result.to_csv(out / f"{stem}.csv")
    for file_name, figure in figures.items():
        plots.save_figure(figure, out / file_name)
    print(_summary(list(results.values()), symmetry))
    print(f"wrote {len(results) + len(figures)} files to {out}")
    return EXIT_UNSTABLE if any(result.singular.any() for result in results.values()) else 0


_Study = tuple[dict[str, InverseDynamicsResult], dict[str, Figure], dict[tuple[int, int], float]]


def _paper_study(mechanism: Mechanism, trajectory: None, times: np.ndarray) -> _Study:
    """Section 5.1: results by CSV stem, Figures 3 and 4 by file name, mirror symmetry errors (N)."""
    results = paper_inverse_dynamics(mechanism, times)
    figures = {
        "fig3-driving-force-rotation.png": plots.paper_figure3(results),
        "fig4-driving-force-translation.png": plots.paper_figure4(results),
    }
    symmetry = {(a, b): mirror_symmetry_error(results[a], results[b]) for a, b in MIRROR_PAIRS}
    return {f"trajectory-{n}": result for n, result in results.items()}, figures, symmetry


def _file_study(mechanism: Mechanism, trajectory: CsvTrajectory, times: np.ndarray) -> _Study:
    """A user's trajectory file: its result, its driving-force figure, no symmetry to measure."""
    result = inverse_dynamics_along(mechanism, trajectory, times)
    stem = Path(trajectory.name).stem
    figure = plots.driving_force_figure([result], f"Driving force along {trajectory.name}")
    return {f"{stem}-inverse-dynamics": result}, {f"{stem}-driving-force.png": figure}, {}


def _study_times(trajectory: CsvTrajectory | None, duration: float | None, dt: float | None) -> np.ndarray:
    """Sample times (s): for the paper's trajectories a grid of ``dt`` over ``duration``; for
    a file its own samples, or a uniform grid with ``dt``, over its span or ``duration``.

    Raises
    ------
    InputError
        If ``duration`` goes beyond the file's last sample or ``dt`` is larger than the duration.
    """
    if trajectory is None:
        start, span = 0.0, duration or PAPER_DURATION
    else:
        start, end = trajectory.time_span
        span = end - start if duration is None else duration
        if span > (end - start) * (1.0 + 1e-12):
            raise InputError(
                f"--duration {duration:g} s goes beyond the trajectory file {trajectory.name}, which covers "
                f"t in [{start:g}, {end:g}] s ({end - start:g} s)"
            )
    step = PAPER_DT if dt is None and trajectory is None else dt
    if step is not None and step > span * (1.0 + 1e-12):
        raise InputError(f"the step --dt {step:g} s is larger than the duration {span:g} s")
    if trajectory is not None and dt is None:
        times = trajectory.sample_times
        return times[times <= start + span * (1.0 + 1e-12)]
    return time_grid(span, step, start=start)


def _summary(results: Sequence[InverseDynamicsResult], symmetry: Mapping[tuple[int, int], float]) -> str:
    """Table of max |tau| per motor (N) per trajectory, then the measured mirror symmetry errors."""
    width = max(len("trajectory"), *(len(result.name) for result in results))
    # Every cell starts with a space, so that even a huge force never runs into its neighbour.
    motors = "".join(f" {f'motor {m}':>9}" for m in range(1, 7))
    lines = ["max |tau| per motor (N):", f"{'trajectory':<{width}}{motors}"]
    for result in results:
        lines.append(f"{result.name:<{width}}" + "".join(f" {value:9.3f}" for value in result.max_abs_tau))
    for (a, b), error in symmetry.items():
        lines.append(f"mirror symmetry: max |tau({a}) - swap(tau({b}))| = {error:.3g} N (motors 1<->2, 3<->6, 4<->5)")
    lines.extend(_conditioning_lines(result) for result in results if result.singular.any() or result.near_singular.any())
    return "\n".join(lines)


def _conditioning_lines(result: InverseDynamicsResult) -> str:
    """Where a trajectory comes near a singularity: samples beyond the warning threshold and the limit."""

    def span(mask: np.ndarray) -> str:
        times = result.time[mask]
        return f"{int(mask.sum())} sample(s), t = {times[0]:.6g} .. {times[-1]:.6g} s"

    worst = int(np.nanargmax(result.condition)) if np.isfinite(result.condition).any() else 0
    parts = [f"trajectory {result.name}: worst condition number kappa = {result.condition[worst]:.4g} at t = "
             f"{result.time[worst]:.6g} s"]
    if result.near_singular.any():
        parts.append(f"near-singular (kappa > {result.condition_warning:g}) at {span(result.near_singular)}")
    if result.singular.any():
        parts.append(
            f"SINGULAR (kappa > {result.condition_limit:g}) at {span(result.singular)}: forces not computed (NaN in the CSV)"
        )
    return "; ".join(parts)


# ---------------------------------------------------------------------- run
def _add_run_command(commands: argparse._SubParsersAction) -> None:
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
        type=_positive_seconds,
        metavar="H",
        help="sampling period h in sampled mode, recording step in continuous mode (s); default: the scenario's",
    )
    parser.add_argument("--mode", choices=MODES, help="simulation mode (default: the scenario's, normally sampled)")
    parser.add_argument(
        "--duration", type=_positive_seconds, metavar="SECONDS", help="simulated time (s); default: the scenario's"
    )
    _add_output_options(parser, "results/<scenario>-<controller>-<date>-<time>")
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
    parser.set_defaults(handler=_run_scenario)


def _run_scenario(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario).with_overrides(
        controller=args.controller, step=args.step, mode=args.mode, duration=args.duration
    )
    if args.fmu and scenario.mode != "sampled":
        raise InputError("--fmu runs a sampled co-simulation; drop --mode continuous")
    if args.fmu and args.loop != "auto":
        raise InputError(f"--loop {args.loop} chooses the in-process loop; drop it with --fmu")
    out, created = _output_folder(args, f"{scenario.name}-{scenario.controller_kind}", RESULT_FILES)
    progress = None if args.quiet else _ProgressBar(f"{scenario.name} ({scenario.controller_kind})")
    with StopRequest() as stop:  # Ctrl+C / SIGTERM: stop between samples, then write what was recorded
        try:
            with removed_on_failure(out, created):
                observers = [obs for factory in args.run_observers if (obs := factory(args, scenario)) is not None]
                started = time.perf_counter()
                result = _simulate(args, scenario, progress, observers, stop)
                wall = time.perf_counter() - started
        finally:
            if progress is not None:
                progress.close()
        if stop() and result.time.size == 0:
            if created:
                remove_if_empty(out)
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
    for observer in observers:
        observer.finish(result, out)
    return 0 if result.stable else EXIT_UNSTABLE


def _simulate(
    args: argparse.Namespace,
    scenario: Scenario,
    progress: _ProgressBar | None,
    observers: Sequence[RunObserver],
    stop: StopRequest,
) -> SimulationResult:
    """The run in-process or, with ``--fmu``, through the FMUs; ``stop`` is polled between samples."""
    if args.fmu:
        from ..fmi.cosim import cosimulate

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
    for label, value, paper in comparison_rows(dict(metrics), scenario_name):
        lines.append(f"{label:<30} {_cell(value):>12}" + (f" {_cell(paper):>12}" if with_paper else ""))
    lines += [f"{label:<34} {_cell(value):>8}" for label, value in _clinical_rows(metrics)]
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


def _cell(value: Any) -> str:
    return "-" if value is None else f"{value:.4g}"


# ---------------------------------------------------------------------- workspace
#: Files ``workspace`` writes (glob patterns), replaced with ``--overwrite``.
WORKSPACE_FILES = ("map-*.csv", "map-*.png", "margins-*.csv", "workspace-summary.json")


def _add_workspace_command(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "workspace",
        help="workspace and singularity maps (reach, stroke, conditioning) in gait-relevant sub-spaces",
        description="Classify every pose of grids around a centre pose (vertical x lateral translation; tilt x "
        "obliquity at pelvic rotations -10, 0, +10 deg) as inside, unreachable, beyond the stroke or beyond the "
        "condition limit, with the condition number kappa (docs/workspace.md). Writes map-<name>.csv (x[1..6], "
        "kappa, reach_margin, stroke_margin, status), map-<name>.png and workspace-summary.json, and prints a "
        "summary. With --scenario also the margins along that scenario's trajectory (margins-<scenario>.csv).",
    )
    parser.add_argument("--params", type=Path, metavar="FILE.toml",
                        help="mechanism parameters (any subset of the keys of MechanismParameters.to_toml); "
                        "default: the paper's")
    parser.add_argument("--around", metavar="X,Y,Z,A,B,G",
                        help="centre pose of the maps (m, rad: px, py, pz, tilt, rotation, obliquity); default home")
    parser.add_argument("--stroke", metavar="MIN,MAX", help="slider stroke limits (m), overriding the parameters")
    parser.add_argument("--points", default="201", metavar="N", help="grid points per axis (odd, >= 3); default 201")
    parser.add_argument("--scenario", metavar="SCENARIO",
                        help="also report the margins along this scenario's trajectory (built-in name or TOML "
                        "file; its own mechanism, stroke limits from --stroke if given)")
    _add_output_options(parser, "results/workspace-<date>-<time>")
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    parser.set_defaults(handler=_run_workspace)


def _numbers(option: str, text: str, count: int) -> np.ndarray:
    """``count`` finite comma-separated numbers, or an InputError naming ``option`` and ``text``."""
    try:
        values = np.array([float(part) for part in text.split(",")])
    except ValueError:
        values = np.array([])
    if values.size != count or not np.isfinite(values).all():
        raise InputError(f"{option} needs {count} finite comma-separated numbers, got {text!r}")
    return values


def _workspace_inputs(args: argparse.Namespace) -> tuple[Mechanism, np.ndarray, int, Scenario | None]:
    """The mechanism, centre pose, points per axis and scenario of ``workspace``, all checked."""
    try:
        points = int(args.points)
    except ValueError:
        points = 0
    if points < 3 or points % 2 == 0:
        raise InputError(f"--points must be an odd integer >= 3, got {args.points!r}")
    params = MechanismParameters.from_toml(args.params) if args.params else MechanismParameters.paper()
    stroke = None if args.stroke is None else _numbers("--stroke", args.stroke, 2)
    if stroke is not None:
        if not stroke[0] < stroke[1]:
            raise InputError(f"--stroke needs MIN < MAX, got {args.stroke!r}")
        params = params.replace(stroke_min=float(stroke[0]), stroke_max=float(stroke[1]))
    around = params.home_pose if args.around is None else _numbers("--around", args.around, 6)
    scenario = None if args.scenario is None else load_scenario(args.scenario)
    return Mechanism(params), np.asarray(around, dtype=float), points, scenario


def _run_workspace(args: argparse.Namespace) -> int:
    from ..results.workspace_plots import workspace_figure
    from ..sim import workspace as ws
    from ..tables import write_csv

    mechanism, around, points, scenario = _workspace_inputs(args)
    out, created = _output_folder(args, "workspace", WORKSPACE_FILES)
    progress = None if args.quiet else _ProgressBar("workspace maps")
    try:
        with removed_on_failure(out, created):
            started = time.perf_counter()
            maps = ws.standard_maps(mechanism, around, points=points, progress=progress)
            seconds = time.perf_counter() - started
            along = None
            if scenario is not None:
                plant = scenario.plant()
                if args.stroke is not None:
                    plant = Mechanism(plant.params.replace(stroke_min=mechanism.params.stroke_min,
                                                           stroke_max=mechanism.params.stroke_max))
                times = np.arange(0.0, scenario.duration + 0.5 * scenario.step, scenario.step)
                along = ws.trajectory_margins(plant, scenario.trajectory(), times)
    finally:
        if progress is not None:
            progress.close()
    summary: dict[str, Any] = {"maps": [m.summary() for m in maps], "seconds": seconds,
                               "stroke": [v if math.isfinite(v) else None  # None: unbounded
                                          for v in (mechanism.params.stroke_min, mechanism.params.stroke_max)],
                               "condition_limit": mechanism.condition_limit}
    for workspace_map in maps:
        write_csv(out / f"map-{workspace_map.name}.csv", workspace_map.columns())
        plots.save_figure(workspace_figure(workspace_map), out / f"map-{workspace_map.name}.png")
    if along is not None:
        summary["scenario"] = {"name": scenario.name, **along.summary()}
        write_csv(out / f"margins-{scenario.name}.csv", along.columns())
    (out / "workspace-summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    print(_workspace_table(summary))
    print(f"{sum(m.size for m in maps)} poses in {len(maps)} maps of {points} x {points} in {seconds:.2f} s")
    print(f"results: {out}")
    return 0


def _workspace_table(summary: Mapping[str, Any]) -> str:
    """One line per map (share inside, kappa range, inside range through the centre), then the scenario's margins."""
    lines = [f"{'map':<32} {'inside':>7} {'kappa min':>9} {'kappa max':>9}  inside through the centre"]
    for entry in summary["maps"]:
        ranges = []
        for axis, interval in entry["inside_through_centre"].items():
            scale, unit = (1e3, "mm") if axis in ("lateral", "vertical", "anteroposterior") else (180.0 / math.pi, "deg")
            ranges.append(f"{axis} -" if interval is None else
                          f"{axis} {scale * interval[0]:.1f}..{scale * interval[1]:.1f} {unit}")
        kappa = [_cell(entry["min_kappa_inside"]), _cell(entry["max_kappa_inside"])]
        lines.append(f"{entry['name']:<32} {100 * entry['fractions']['inside']:6.1f}% {kappa[0]:>9} {kappa[1]:>9}  "
                     + ", ".join(ranges))
    along = summary.get("scenario")
    if along is not None:
        def at(key: str) -> str:
            if along[key] is None:
                return "none (unbounded or unreachable)"
            return f"{along[key]:.4g} at t = {along[key + '_time_s']:.4g} s"

        lines.append(f"scenario {along['name']} ({along['samples']} samples): min reach margin (m) {at('min_reach_margin')}; "
                     f"min stroke margin (m) {at('min_stroke_margin')}; max kappa {at('max_kappa')} "
                     f"(limit {along['condition_limit']:g}); outside: "
                     + ", ".join(f"{n} {c}" for n, c in along["counts"].items() if n != "inside"))
    return "\n".join(lines)


# ---------------------------------------------------------------------- sweep
def _add_sweep_command(commands: argparse._SubParsersAction) -> None:
    """``pus6 sweep`` (:mod:`pus6.cli.sweep`; imported here so dask loads only when it is used)."""
    from .sweep import add_sweep_command

    add_sweep_command(commands)


def _add_tune_command(commands: argparse._SubParsersAction) -> None:
    """``pus6 tune`` (:mod:`pus6.cli.tune`)."""
    from .tune import add_tune_command

    add_tune_command(commands)


#: Functions that register the subcommands, in the order ``pus6 --help`` lists them.
_COMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    _add_inverse_dynamics_command, _add_run_command, _add_workspace_command, _add_sweep_command, _add_tune_command,
)
