"""The robustness study's reductions (studies/robustness_study.py): from the sweeps' rows to the
numbers the document shows.

A sweep's rows become ``grid[scenario][controller][point label]`` = :func:`outcome` (status,
worst position and angle error, peak force, why a run stopped); :func:`boundary` finds the
stability boundary along an axis, :func:`wins` who has the smallest error how often.
:mod:`robustness_render` writes the document and the figures from them.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pus6.sweeps.points import resolved_points
from pus6.sweeps.runner import Engine
from pus6.sweeps.spec import SweepSpec
from pus6.sweeps.table import ResultsTable

PROPOSED = "digital-ade-nftsm"
CONTROLLER = "controller.kind"
SCENARIO = "scenario"


def current_rows(spec: SweepSpec, rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The rows of ``rows`` that belong to the points of ``spec`` as it is now (a cache folder
    may hold rows of points an earlier version of the file had), in point order."""
    wanted = {p.point_hash: p.point.index for p in resolved_points(spec, Engine().name)}
    kept = {row["point_hash"]: dict(row, point=wanted[row["point_hash"]]) for row in rows
            if row["point_hash"] in wanted}
    return sorted(kept.values(), key=lambda row: row["point"])


def varied_axes(spec: SweepSpec) -> list[str]:
    """The axis keys of ``spec`` other than the scenario, its zipped duration and the controller."""
    return [key for key in spec.axis_keys if key not in (SCENARIO, "duration", CONTROLLER)]


def perturbation(row: Mapping[str, Any], axes: Sequence[str]) -> str:
    """Label of a row's point along the sweep's varied axes: ``M -30 %`` for a model-error
    plant (the one non-zero error; ``nominal`` when all are 0), otherwise the values with units."""
    errors = [key for key in axes if key.startswith("model_error.")]
    if errors:
        nonzero = [key for key in errors if row[key] != 0]
        if not nonzero:
            return "nominal"
        return " ".join(f"{key[-1]} {100 * row[key]:+.0f} %" for key in nonzero)
    parts = []
    for key in axes:
        value = row[key]
        if key == "payload.mass":
            parts.append(f"{value:g} kg")
        elif key == "simulation.step":
            parts.append(f"{1e3 * value:g} ms")
        elif key == "sensing.seed":
            parts.append(f"seed {value}")
        else:
            parts.append(f"{key} = {value}")
    return " / ".join(parts)


def scenario_of(spec: SweepSpec, row: Mapping[str, Any]) -> str:
    """The base scenario's name of a row."""
    return Path(str(row.get(SCENARIO, spec.scenario))).stem


def outcome(row: Mapping[str, Any]) -> dict[str, Any]:
    """The numbers of one row the study reports: status, worst position error (mm), worst
    angle error (deg), peak commanded force (N) and the reason a run failed (one line)."""
    position, angle = row.get("max_abs_position_error_m"), row.get("max_abs_angle_error_rad")
    reason = " ".join(str(row.get("stop_reason") or "").split())
    return {
        "status": row["status"],
        "position_mm": None if position is None else 1e3 * position,
        "angle_deg": None if angle is None else math.degrees(angle),
        "force_N": row.get("max_abs_force_N"),
        "saturated": row.get("drive_saturated_fraction", row.get("saturated_fraction")),
        "reason": reason,
    }


#: Names of the pose coordinates, as the divergence check numbers them (1-based).
POSE_NAMES = ("px", "py", "pz", "α", "β", "γ")


def failure_kind(reason: str) -> str:
    """A short name of why a run stopped (from its stop reason), with the pose coordinate
    that diverged first (``diverged in β``)."""
    text = reason.lower()
    if "divergence limit" in text:
        axis = re.search(r"on axis (\d)", text)
        return "diverged" + (f" in {POSE_NAMES[int(axis.group(1)) - 1]}" if axis else "")
    for needle, kind in (("singular", "singular pose"), ("condition", "ill-conditioned"),
                         ("stroke", "slider out of stroke"), ("finite", "non-finite state"),
                         ("sensing", "sensing lost the pose"), ("force limit", "force limit"),
                         ("unreachable", "pose unreachable")):
        if needle in text:
            return kind
    return reason[:60] or "not stable"


def stop_time(reason: str) -> float | None:
    """The time (s) in a stop reason ``stopped at t = 1.234 s: ...``, None if there is none."""
    marker = "t = "
    if marker not in reason:
        return None
    try:
        return float(reason.split(marker, 1)[1].split()[0])
    except ValueError:
        return None


Grid = dict[str, dict[str, dict[str, dict[str, Any]]]]


def grid(spec: SweepSpec, rows: Sequence[Mapping[str, Any]]) -> tuple[Grid, list[str], list[str]]:
    """``grid[scenario][controller][label]`` = :func:`outcome`, with the controllers and the
    point labels in sweep order (for the two-axis sweep the label holds both values)."""
    axes = varied_axes(spec)
    out: Grid = {}
    controllers: dict[str, None] = {}
    labels: dict[str, None] = {}
    for row in rows:
        label = perturbation(row, axes)
        controller = row.get(CONTROLLER, "")
        out.setdefault(scenario_of(spec, row), {}).setdefault(controller, {})[label] = outcome(row)
        controllers[controller] = None
        labels[label] = None
    return out, list(controllers), list(labels)


def stable_values(cells: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Labels of the stable cells of one controller, in order."""
    return [label for label, cell in cells.items() if cell["status"] == "ok"]


def worst(cells: Mapping[str, Mapping[str, Any]], field: str) -> float | None:
    """Largest ``field`` over the stable cells (None if none is stable)."""
    values = [cell[field] for cell in cells.values() if cell["status"] == "ok" and cell[field] is not None]
    return max(values) if values else None


def wins(table: Grid, field: str = "position_mm") -> dict[str, tuple[int, int]]:
    """Per controller: at how many (scenario, point) pairs it is stable with the smallest
    ``field`` of the stable controllers, and at how many pairs any controller is stable."""
    counts: dict[str, list[int]] = {}
    for by_controller in table.values():
        labels = dict.fromkeys(label for cells in by_controller.values() for label in cells)
        for label in labels:
            candidates = [(cells[label][field], c) for c, cells in by_controller.items()
                          if label in cells and cells[label]["status"] == "ok" and cells[label][field] is not None]
            for c in by_controller:
                counts.setdefault(c, [0, 0])
            if not candidates:
                continue
            best = min(candidates)[1]
            for c in by_controller:
                counts[c][1] += 1
            counts[best][0] += 1
    return {c: (n[0], n[1]) for c, n in counts.items()}


def boundary(values: Sequence[float], stable: Sequence[bool]) -> tuple[float | None, float | None]:
    """Stability boundary along an increasing axis: the largest value up to which every run is
    stable (None if the first is not) and the first value that is not (None if all are)."""
    last_stable = None
    for value, ok in sorted(zip(values, stable)):
        if not ok:
            return last_stable, value
        last_stable = value
    return last_stable, None


Reduced = Mapping[str, tuple[SweepSpec, list[dict[str, Any]]]]


def cell_of(reduced: Reduced, sweep: str, scenario: str, controller: str, label: str) -> dict[str, Any] | None:
    """:func:`outcome` of one point of one sweep, None if the study has no such run."""
    if sweep not in reduced:
        return None
    spec, rows = reduced[sweep]
    return grid(spec, rows)[0].get(scenario, {}).get(controller, {}).get(label)


def span(reduced: Reduced, sweeps: Sequence[str], scenario: str, controllers: Sequence[str],
         field: str = "position_mm") -> tuple[float, float] | None:
    """Smallest and largest ``field`` over the stable runs of ``controllers`` on ``scenario`` in
    ``sweeps``; None without any."""
    values = []
    for sweep in sweeps:
        if sweep in reduced:
            spec, rows = reduced[sweep]
            table = grid(spec, rows)[0].get(scenario, {})
            values += [cell[field] for c in controllers for cell in table.get(c, {}).values()
                       if cell["status"] == "ok" and cell[field] is not None]
    return (min(values), max(values)) if values else None


def reduce_cache(specs: Mapping[str, SweepSpec], cache: Path) -> dict[str, tuple[SweepSpec, list[dict[str, Any]]]]:
    """Each sweep's rows of its current points, from its cache folder."""
    return {name: (spec, current_rows(spec, ResultsTable(cache / name, spec.axis_keys).load().rows))
            for name, spec in specs.items()}
