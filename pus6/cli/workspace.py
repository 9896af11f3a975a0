"""The ``pus6 workspace`` command: workspace and singularity maps in gait-relevant sub-spaces.

Classifies the poses of grids around a centre pose (:mod:`pus6.sim.workspace`, docs/workspace.md)
and writes ``map-<name>.csv``, ``map-<name>.png`` and, last, ``workspace-summary.json`` (with the
record of the other files: complete or nothing, :mod:`pus6.results.file_record`); with
``--scenario`` also the margins along that scenario's trajectory (``margins-<scenario>.csv``).
"""

from __future__ import annotations

import argparse
import functools
import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..model.mechanism import Mechanism
from ..model.parameters import MechanismParameters
from ..results import plots
from ..results.file_record import FolderWrites, complete_or_nothing
from ..results.workspace_plots import workspace_figure
from ..scenario import Scenario, load_scenario
from ..sim import workspace as ws
from ..tables import write_csv
from .common import add_output_options, cell, numbers, output_folder
from .progress import ProgressBar

__all__ = ["add_workspace_command", "WORKSPACE_FILES"]

#: The summary ``workspace`` writes last, with the record of its other files.
WORKSPACE_SUMMARY = "workspace-summary.json"
#: Files ``workspace`` writes (glob patterns), replaced with ``--overwrite``.
WORKSPACE_FILES = ("map-*.csv", "map-*.png", "margins-*.csv", WORKSPACE_SUMMARY)


def add_workspace_command(commands: argparse._SubParsersAction) -> None:
    """Register ``pus6 workspace``."""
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
    add_output_options(parser, "results/workspace-<date>-<time>")
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    parser.set_defaults(handler=_run)


def _workspace_inputs(args: argparse.Namespace) -> tuple[Mechanism, np.ndarray, int, Scenario | None]:
    """The mechanism, centre pose, points per axis and scenario of ``workspace``, all checked."""
    try:
        points = int(args.points)
    except ValueError:
        points = 0
    if points < 3 or points % 2 == 0:
        raise InputError(f"--points must be an odd integer >= 3, got {args.points!r}")
    params = MechanismParameters.from_toml(args.params) if args.params else MechanismParameters.paper()
    stroke = None if args.stroke is None else numbers("--stroke", args.stroke, 2)
    if stroke is not None:
        if not stroke[0] < stroke[1]:
            raise InputError(f"--stroke needs MIN < MAX, got {args.stroke!r}")
        params = params.replace(stroke_min=float(stroke[0]), stroke_max=float(stroke[1]))
    around = params.home_pose if args.around is None else numbers("--around", args.around, 6)
    scenario = None if args.scenario is None else load_scenario(args.scenario)
    return Mechanism(params), np.asarray(around, dtype=float), points, scenario


def _run(args: argparse.Namespace) -> int:
    """Run ``pus6 workspace``: the maps (and margins), their files and the printed summary; the exit status."""
    mechanism, around, points, scenario = _workspace_inputs(args)
    with output_folder(args, "workspace", WORKSPACE_FILES) as out:
        progress = None if args.quiet else ProgressBar("workspace maps")
        try:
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
        if along is not None:
            summary["scenario"] = {"name": scenario.name, **along.summary()}
        with complete_or_nothing(out, WORKSPACE_SUMMARY) as writes:
            _write_maps(writes, maps, None if along is None else (scenario.name, along), summary)
    print(_workspace_table(summary))
    print(f"{sum(m.size for m in maps)} poses in {len(maps)} maps of {points} x {points} in {seconds:.2f} s")
    print(f"results: {out}")
    return 0


def _write_maps(
    writes: FolderWrites,
    maps: Sequence[ws.WorkspaceMap],
    along: tuple[str, ws.TrajectoryMargins] | None,
    summary: Mapping[str, Any],
) -> None:
    """Each map's CSV file and figure, the scenario's margins (``along``: its name and margins),
    then the summary with the record of them."""
    for workspace_map in maps:
        table = functools.partial(write_csv, columns=workspace_map.columns())
        writes.write(f"map-{workspace_map.name}.csv", table, rows=workspace_map.size)
        plots.save_figure(workspace_figure(workspace_map), writes.folder / f"map-{workspace_map.name}.png")
        writes.add(f"map-{workspace_map.name}.png")
    if along is not None:
        name, margins = along
        table = functools.partial(write_csv, columns=margins.columns())
        writes.write(f"margins-{name}.csv", table, rows=margins.time.size)
    writes.finish(WORKSPACE_SUMMARY, summary)


def _workspace_table(summary: Mapping[str, Any]) -> str:
    """One line per map (share inside, kappa range, inside range through the centre), then the scenario's margins."""
    lines = [f"{'map':<32} {'inside':>7} {'kappa min':>9} {'kappa max':>9}  inside through the centre"]
    for entry in summary["maps"]:
        ranges = []
        for axis, interval in entry["inside_through_centre"].items():
            scale, unit = (1e3, "mm") if axis in ("lateral", "vertical", "anteroposterior") else (180.0 / math.pi, "deg")
            ranges.append(f"{axis} -" if interval is None else
                          f"{axis} {scale * interval[0]:.1f}..{scale * interval[1]:.1f} {unit}")
        kappa = [cell(entry["min_kappa_inside"]), cell(entry["max_kappa_inside"])]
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
