"""The ``pus6 inverse-dynamics`` command: actuator forces along the paper's Section 5.1 trajectories or a file.

Writes one CSV per trajectory (:meth:`pus6.sim.section51.InverseDynamicsResult.to_csv`), the
paper's Figures 3 and 4 (or a driving-force figure for a file) and, last,
``inverse-dynamics-summary.json`` (max |tau| per motor, the mirror symmetry, the samples beyond
the condition limit, and the record of the other files: complete or nothing,
:mod:`pus6.results.file_record`), and prints max |tau| per motor, the measured mirror symmetry
and where a trajectory comes near a singularity. Exit status 1 when a sample is beyond the
condition limit (its forces are NaN).
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..errors import InputError
from ..inputs.trajectories import CsvTrajectory
from ..model.mechanism import Mechanism
from ..results import plots
from ..results.file_record import FolderWrites, complete_or_nothing
from ..sim.section51 import (
    MIRROR_PAIRS,
    InverseDynamicsResult,
    inverse_dynamics_along,
    mirror_symmetry_error,
    paper_inverse_dynamics,
    time_grid,
)
from .common import (
    EXIT_UNSTABLE,
    add_mechanism_options,
    add_output_options,
    chosen_mechanism,
    output_folder,
    positive_seconds,
)

__all__ = ["add_inverse_dynamics_command", "INVERSE_DYNAMICS_FILES", "INVERSE_DYNAMICS_SUMMARY", "PAPER_DURATION",
           "PAPER_DT"]

#: Defaults of ``inverse-dynamics`` for the paper's trajectories (s).
PAPER_DURATION = 10.0
PAPER_DT = 0.01


def add_inverse_dynamics_command(commands: argparse._SubParsersAction) -> None:
    """Register ``pus6 inverse-dynamics``."""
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
        type=positive_seconds,
        metavar="SECONDS",
        help=f"time span from the start (s); default {PAPER_DURATION:g} for the paper, the whole file otherwise",
    )
    parser.add_argument(
        "--dt",
        type=positive_seconds,
        metavar="SECONDS",
        help=f"sample step (s); default {PAPER_DT:g} for the paper, the file's own sample times otherwise",
    )
    add_output_options(parser, "results/inverse-dynamics-<date>-<time>")
    add_mechanism_options(parser)
    parser.set_defaults(handler=_run)


#: The summary ``inverse-dynamics`` writes last, with the record of its other files.
INVERSE_DYNAMICS_SUMMARY = "inverse-dynamics-summary.json"
#: Files ``inverse-dynamics`` writes (glob patterns), replaced with ``--overwrite``.
INVERSE_DYNAMICS_FILES = (
    "trajectory-[1-4].csv", "fig3-*.png", "fig4-*.png", "*-inverse-dynamics.csv", "*-driving-force.png",
    INVERSE_DYNAMICS_SUMMARY,
)


def _run(args: argparse.Namespace) -> int:
    """Run ``pus6 inverse-dynamics``: the forces, their files and the printed summary; the exit status."""
    mechanism = chosen_mechanism(args)
    study = _paper_study if args.trajectory is None else _file_study
    trajectory = None if args.trajectory is None else CsvTrajectory.from_file(args.trajectory)
    times = _study_times(trajectory, args.duration, args.dt)
    with output_folder(args, args.command, INVERSE_DYNAMICS_FILES) as out:
        results, figures, symmetry = study(mechanism, trajectory, times)
        with complete_or_nothing(out, INVERSE_DYNAMICS_SUMMARY) as writes:
            _write_study(writes, results, figures, symmetry)
    print(_summary(list(results.values()), symmetry))
    print(f"wrote {len(writes.files)} files to {out}")
    return EXIT_UNSTABLE if any(result.singular.any() for result in results.values()) else 0


_Study = tuple[dict[str, InverseDynamicsResult], dict[str, Figure], dict[tuple[int, int], float]]


def _write_study(
    writes: FolderWrites,
    results: Mapping[str, InverseDynamicsResult],
    figures: Mapping[str, Figure],
    symmetry: Mapping[tuple[int, int], float],
) -> None:
    """The CSV files and figures of a study, then its summary with the record of them."""
    for stem, result in results.items():
        writes.write(f"{stem}.csv", result.to_csv, rows=result.time.size)
    for file_name, figure in figures.items():
        plots.save_figure(figure, writes.folder / file_name)
        writes.add(file_name)
    writes.finish(INVERSE_DYNAMICS_SUMMARY, {
        "max_abs_tau_N": {stem: result.max_abs_tau.tolist() for stem, result in results.items()},
        "singular_samples": {stem: int(result.singular.sum()) for stem, result in results.items()},
        "mirror_symmetry_error_N": {f"{a}-{b}": error for (a, b), error in symmetry.items()},
    })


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
