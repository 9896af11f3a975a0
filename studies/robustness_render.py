"""The robustness study's document, CSV table and figures (studies/robustness_study.py).

:func:`document` writes docs/robustness.md from the reduced sweeps (:mod:`robustness_reduce`):
the settings, stable runs per controller, what the maps show (every number read from the
runs), where the digital ADE-NFTSM is not the best, and one section per sweep
(:func:`sweep_section`: stability map, error figure, boundaries, findings, numbers per run).
:func:`write_csv` writes one row per run.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from robustness_reduce import (
    CONTROLLER,
    PROPOSED,
    SCENARIO,
    Grid,
    Reduced,
    boundary,
    cell_of,
    failure_kind,
    grid,
    outcome,
    perturbation,
    scenario_of,
    span,
    stable_values,
    stop_time,
    varied_axes,
    wins,
    worst,
)

from pus6.model.parameters import MechanismParameters
from pus6.results.plots import save_figure
from pus6.sweeps.points import expand
from pus6.sweeps.spec import SweepSpec

# ---------------------------------------------------------------------------------------- figures
STATUS_COLOURS = {"ok": "#b7e1b0", "unstable": "#f4a6a0", "invalid": "#cccccc", "error": "#999999"}


def _cell_text(cell: Mapping[str, Any]) -> str:
    if cell["status"] == "ok":
        return f"{cell['position_mm']:.2g}"
    if cell["status"] == "unstable":
        at = stop_time(cell["reason"])
        return "✗" if at is None else f"✗{at:.2g}s"
    return cell["status"][:3]


def _status_image(ax: Any, rows: Sequence[str], columns: Sequence[str], cells: Mapping[tuple[str, str], Any]) -> None:
    """Coloured cells (status) annotated with the worst position error (mm) or the stop time."""
    from matplotlib.colors import to_rgb  # matplotlib: heavy, imported only when drawing

    image = [[to_rgb(STATUS_COLOURS.get(cells[(r, c)]["status"], "white")) if (r, c) in cells else (1, 1, 1)
              for c in columns] for r in rows]
    ax.imshow(image, aspect="auto")
    for i, r in enumerate(rows):
        for j, c in enumerate(columns):
            if (r, c) in cells:
                ax.text(j, i, _cell_text(cells[(r, c)]), ha="center", va="center", fontsize=6.5)
    ax.set_xticks(range(len(columns)), columns, rotation=45, ha="right", fontsize=7)
    ax.set_yticks(range(len(rows)), rows, fontsize=7)


def stability_map(name: str, table: Grid, controllers: Sequence[str], labels: Sequence[str]) -> Any:
    """Per scenario, controller x point: green stable (worst position error in mm written),
    red stopped (✗ and the stop time), grey invalid."""
    from matplotlib.figure import Figure  # matplotlib: heavy, imported only when drawing

    scenarios = list(table)
    figure = Figure(figsize=(max(6.5, 0.55 * len(labels) + 2.5), 1.2 + 1.35 * len(scenarios)), layout="constrained")
    axes = figure.subplots(len(scenarios), 1, squeeze=False)[:, 0]
    for ax, scenario in zip(axes, scenarios):
        cells = {(c, label): cell for c, by_label in table[scenario].items() for label, cell in by_label.items()}
        _status_image(ax, controllers, labels, cells)
        ax.set_title(scenario, fontsize=9)
    figure.suptitle(f"{name}: stable (green, worst position error in mm)\nstopped (red, ✗ and the stop time), "
                    "invalid (grey)", fontsize=9)
    return figure


def pair_map(name: str, spec: SweepSpec, rows: Sequence[Mapping[str, Any]]) -> Any:
    """The two-axis sweep: one map per controller over its two varied axes."""
    from matplotlib.figure import Figure  # matplotlib: heavy, imported only when drawing

    key_y, key_x = varied_axes(spec)
    controllers = list(dict.fromkeys(row[CONTROLLER] for row in rows))
    ys = [perturbation({key_y: v}, [key_y]) for v in dict.fromkeys(row[key_y] for row in rows)]
    xs = [perturbation({key_x: v}, [key_x]) for v in dict.fromkeys(row[key_x] for row in rows)]
    figure = Figure(figsize=(3.2 * len(controllers), 3.0), layout="constrained")
    axes = figure.subplots(1, len(controllers), squeeze=False)[0]
    for ax, controller in zip(axes, controllers):
        cells = {(perturbation(row, [key_y]), perturbation(row, [key_x])): outcome(row)
                 for row in rows if row[CONTROLLER] == controller}
        _status_image(ax, ys, xs, cells)
        ax.set_title(controller, fontsize=9)
        ax.set_xlabel(f"{key_x}", fontsize=8)
    axes[0].set_ylabel(f"{key_y} (unknown)", fontsize=8)
    figure.suptitle(f"{name} ({scenario_of(spec, rows[0])}): stable (green, worst position error in mm) / "
                    "stopped (red, ✗ stop time)", fontsize=9)
    return figure


def error_figure(name: str, table: Grid, controllers: Sequence[str], labels: Sequence[str]) -> Any:
    """Worst position (mm) and angle (deg) error against the sweep's points, a line per
    controller (stable runs only), a column per scenario; log scale."""
    from matplotlib.figure import Figure  # matplotlib: heavy, imported only when drawing

    scenarios = list(table)
    figure = Figure(figsize=(max(7.0, 3.6 * len(scenarios)), 5.4), layout="constrained")
    axes = figure.subplots(2, len(scenarios), squeeze=False, sharex=True)
    positions = range(len(labels))
    for j, scenario in enumerate(scenarios):
        for controller in controllers:
            cells = table[scenario].get(controller, {})
            for i, field in enumerate(("position_mm", "angle_deg")):
                ys = [cells[label][field] if label in cells and cells[label]["status"] == "ok" else math.nan
                      for label in labels]
                axes[i, j].plot(positions, ys, marker="o", ms=3, lw=1.2, label=controller)
        axes[0, j].set_title(scenario, fontsize=9)
        for i, unit in enumerate(("max |position error| (mm)", "max |angle error| (deg)")):
            axes[i, j].set_yscale("log")
            axes[i, j].grid(alpha=0.3, which="both")
            if j == 0:
                axes[i, j].set_ylabel(unit, fontsize=8)
        axes[1, j].set_xticks(list(positions), labels, rotation=45, ha="right", fontsize=7)
    axes[0, 0].legend(fontsize=7)
    figure.suptitle(f"{name}: worst errors of the stable runs (gaps: the run stopped or was invalid)", fontsize=9)
    return figure


# ---------------------------------------------------------------------------------------- document
def _fmt(value: float | None, spec: str = ".3g") -> str:
    return "–" if value is None else format(value, spec)


def markdown_table(table: Grid, controllers: Sequence[str], labels: Sequence[str]) -> list[str]:
    """One table per scenario: a line per point, a column per controller with the worst
    position error (mm) / angle error (deg), or ✗ and why the run stopped."""
    lines = []
    for scenario, by_controller in table.items():
        lines += [f"**{scenario}** (max |position error| mm / max |angle error| deg)", "",
                  "| point | " + " | ".join(controllers) + " |", "|---|" + "---|" * len(controllers)]
        for label in labels:
            cells = []
            for controller in controllers:
                cell = by_controller.get(controller, {}).get(label)
                if cell is None:
                    cells.append("")
                elif cell["status"] == "ok":
                    cells.append(f"{cell['position_mm']:.3g} / {cell['angle_deg']:.3g}")
                else:
                    at = stop_time(cell["reason"])
                    when = "" if at is None else f" at {at:g} s"
                    cells.append(f"✗ {cell['status']}: {failure_kind(cell['reason'])}{when}")
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def ratio_text(low: float, high: float) -> str:
    """A range of ratios with two significant digits (whole numbers from 100): ``7.2–130``, or
    one number when both ends print alike."""
    def number(x: float) -> str:
        return f"{x:.0f}" if x >= 100 else f"{x:.2g}"

    return number(low) if number(low) == number(high) else f"{number(low)}–{number(high)}"


def findings(table: Grid, controllers: Sequence[str], labels: Sequence[str]) -> list[str]:
    """Per scenario and controller: where it is stable, its worst errors there, and how it
    compares with the digital ADE-NFTSM; then who has the smallest error how often."""
    lines = []
    for scenario, by_controller in table.items():
        parts = []
        reference = by_controller.get(PROPOSED, {})
        for controller in controllers:
            cells = by_controller.get(controller, {})
            stable = stable_values(cells)
            failed = [label for label in cells if label not in stable]
            text = f"{controller} stable at {len(stable)}/{len(cells)}"
            if failed:
                kinds = sorted({failure_kind(cells[label]['reason']) for label in failed
                                if cells[label]["status"] == "unstable"})
                text += f" (stops at {', '.join(failed)}{': ' + ', '.join(kinds) if kinds else ''})"
            text += f", worst {_fmt(worst(cells, 'position_mm'))} mm / {_fmt(worst(cells, 'angle_deg'))} deg"
            if controller != PROPOSED:
                common = [label for label in stable if reference.get(label, {}).get("status") == "ok"]
                ratios = [cells[label]["position_mm"] / reference[label]["position_mm"] for label in common
                          if reference[label]["position_mm"]]
                if ratios:
                    text += f", {ratio_text(min(ratios), max(ratios))}× the digital ADE-NFTSM's position error"
            parts.append(text)
        lines.append(f"- **{scenario}**: " + "; ".join(parts) + ".")
    counts = wins(table)
    lines.append("- Smallest worst position error among the stable controllers: "
                 + ", ".join(f"{c} at {n}/{total}" for c, (n, total) in counts.items()) + " points.")
    return lines


def stable_counts(reduced: Mapping[str, tuple[SweepSpec, list[dict[str, Any]]]]) -> list[str]:
    """Markdown table: per controller and sweep, stable runs / runs (invalid points left out)."""
    controllers = list(dict.fromkeys(row.get(CONTROLLER, "") for _, rows in reduced.values() for row in rows))
    lines = ["| controller | " + " | ".join(reduced) + " |", "|---|" + "---|" * len(reduced)]
    for controller in controllers:
        cells = []
        for _, rows in reduced.values():
            own = [row for row in rows if row.get(CONTROLLER) == controller and row["status"] != "invalid"]
            cells.append(f"{sum(row['status'] == 'ok' for row in own)}/{len(own)}" if own else "")
        lines.append(f"| {controller} | " + " | ".join(cells) + " |")
    return lines


def boundary_table(spec: SweepSpec, rows: Sequence[Mapping[str, Any]], key: str, unit: str, scale: float,
                   group_key: str | None = None) -> list[str]:
    """Markdown table of :func:`boundary` along ``key`` (values times ``scale`` in ``unit``)
    per controller (rows) and scenario, or value of ``group_key`` (columns)."""
    def group(row: Mapping[str, Any]) -> str:
        return scenario_of(spec, row) if group_key is None else perturbation(row, [group_key])

    groups = list(dict.fromkeys(group(row) for row in rows))
    controllers = list(dict.fromkeys(row.get(CONTROLLER, "") for row in rows))
    lines = [f"| stable up to ({unit}) | " + " | ".join(groups) + " |", "|---|" + "---|" * len(groups)]
    for controller in controllers:
        cells = []
        for name in groups:
            own = [row for row in rows if row.get(CONTROLLER) == controller and group(row) == name
                   and row["status"] != "invalid"]
            last, first = boundary([row[key] for row in own], [row["status"] == "ok" for row in own])
            if last is None:
                cells.append(f"none (stops at {first * scale:g})" if first is not None else "–")
            elif first is None:
                cells.append(f"{last * scale:g} (whole range)")
            else:
                cells.append(f"{last * scale:g} (stops at {first * scale:g})")
        lines.append(f"| {controller} | " + " | ".join(cells) + " |")
    return lines


def digital_not_best(reduced: Reduced) -> list[str]:
    """Every point where the digital ADE-NFTSM is not the best: it stopped while a baseline
    ran, or a baseline's worst position error is smaller (lines for the document)."""
    lines = []
    for name, (spec, rows) in reduced.items():
        table, _, _ = grid(spec, rows)
        for scenario, by_controller in table.items():
            own = by_controller.get(PROPOSED, {})
            for label, cell in own.items():
                others = {c: cells[label] for c, cells in by_controller.items()
                          if c != PROPOSED and label in cells and cells[label]["status"] == "ok"}
                if not others:
                    continue
                best = min(others, key=lambda c: others[c]["position_mm"])
                theirs = others[best]
                if cell["status"] != "ok" and cell["status"] != "invalid":
                    lines.append(f"- {name}, {scenario}, {label}: {PROPOSED} stopped ({failure_kind(cell['reason'])}) "
                                 f"while {', '.join(others)} ran ({best}: {theirs['position_mm']:.3g} mm / "
                                 f"{theirs['angle_deg']:.3g} deg)")
                elif cell["status"] == "ok" and theirs["position_mm"] < cell["position_mm"]:
                    lines.append(f"- {name}, {scenario}, {label}: {best} {theirs['position_mm']:.3g} mm / "
                                 f"{theirs['angle_deg']:.3g} deg against {PROPOSED} {cell['position_mm']:.3g} mm / "
                                 f"{cell['angle_deg']:.3g} deg")
    return lines or [f"- nowhere in these grids: at every point {PROPOSED} is stable wherever a baseline is, "
                     "with the smallest worst position error."]


def write_csv(path: Path, reduced: Mapping[str, tuple[SweepSpec, list[dict[str, Any]]]]) -> int:
    """One row per run of every sweep; the number of rows."""
    count = 0
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["sweep", "scenario", "controller", "point", "status", "max_position_error_mm",
                         "max_angle_error_deg", "max_force_N", "saturated_fraction", "stop_reason"])
        for name, (spec, rows) in reduced.items():
            axes = varied_axes(spec)
            for row in rows:
                cell = outcome(row)
                writer.writerow([name, scenario_of(spec, row), row.get(CONTROLLER, ""), perturbation(row, axes),
                                 cell["status"], _fmt(cell["position_mm"], ".6g"), _fmt(cell["angle_deg"], ".6g"),
                                 _fmt(cell["force_N"], ".6g"), _fmt(cell["saturated"], ".4g"), cell["reason"]])
                count += 1
    return count


#: What each sweep varies, for the document (the grids themselves are read from the files).
DESCRIPTIONS = {
    "paper-model-error": "modelling error of M, C or G alone (the other two 0), −30 … +30 %",
    "paper-payload": "point payload at P unknown to the controller (`known_fraction = 0`), 0 … 45 kg, "
                     "with the cases' 5 % modelling error",
    "paper-step": "sampling period h = 0.5 … 20 ms (the digital ADE-NFTSM designed for each h); "
                  "the paper's continuous `ade-nftsm` under a zero-order hold included",
    "paper-payload-step": "unknown payload × sampling period together (paper case 1)",
    "paper-noise": "slider encoders (1 µm counts, one sample of delay, 200 Hz rate filter) with 5 µm white "
                   "noise, three noise seeds",
    "gait-model-error": "modelling error of M, C or G alone at −30 % and +30 % (the two 7-year-old presets)",
    "gait-payload": "the presets' payload replaced by a point mass of 0 … 45 kg at their payload's centre of "
                    "mass (10 cm above P, 12.4 cm in gait-fast-12y), wholly unknown (`known_fraction = 0`)",
    "gait-step": "sampling period h = 0.5, 2 and 20 ms (1 ms: the nominal point of gait-model-error)",
    "gait-noise": "the presets' encoders with 5 µm white noise before the 1 µm quantisation, two seeds "
                  "(gait-td-7y, gait-fast-12y)",
}


def _grid_text(spec: SweepSpec) -> str:
    """The scenarios, controllers and points of a sweep, as the document lists them."""
    points = expand(spec)
    axes = varied_axes(spec)
    scenarios = dict.fromkeys(Path(str(p.values.get(SCENARIO, spec.scenario))).stem for p in points)
    controllers = dict.fromkeys(str(p.values.get(CONTROLLER, "")) for p in points)
    if len(axes) == 2:
        labels = " × ".join("{" + ", ".join(dict.fromkeys(perturbation(p.values, [key]) for p in points)) + "}"
                            for key in axes)
    else:
        labels = ", ".join(dict.fromkeys(perturbation(p.values, axes) for p in points))
    return f"{', '.join(scenarios)} × {', '.join(controllers)} × {labels}"


def _durations(spec: SweepSpec, rows: Sequence[Mapping[str, Any]]) -> str:
    found = {}
    for row in rows:
        if row.get("duration_s") is not None:
            found.setdefault(scenario_of(spec, row), row["duration_s"])
    return ", ".join(f"{scenario} {seconds:g} s" for scenario, seconds in found.items())


def settings_table(reduced: Mapping[str, tuple[SweepSpec, list[dict[str, Any]]]],
                   timing: Mapping[str, Mapping[str, float]]) -> list[str]:
    """The sweeps: what varies, the grid, durations, runs, failures and the wall time."""
    lines = ["| sweep file | varies | scenarios × controllers × points | simulated time per run | runs | not stable "
             "| wall time (s) |",
             "|---|---|---|---|---|---|---|"]
    for name, (spec, rows) in reduced.items():
        failed = sum(row["status"] != "ok" for row in rows)
        wall = timing.get(name, {}).get("wall_s")
        lines.append(f"| [{name}.toml](../studies/robustness/{name}.toml) | {DESCRIPTIONS.get(name, '')} "
                     f"| {_grid_text(spec)} | {_durations(spec, rows)} | {len(rows)} | {failed} "
                     f"| {_fmt(wall, '.0f')} |")
    return lines


BASELINES = ("nftsm", "computed-torque", "smc")


def ratio_range(reduced: Reduced, sweep: str, controllers: Sequence[str]) -> str:
    """Range of the worst position error of ``controllers`` over that of the digital ADE-NFTSM,
    at the points of ``sweep`` where both are stable (``5.5–35``), ``–`` without any."""
    if sweep not in reduced:
        return "–"
    spec, rows = reduced[sweep]
    ratios = []
    for by_controller in grid(spec, rows)[0].values():
        own = by_controller.get(PROPOSED, {})
        for c in controllers:
            for label, cell in by_controller.get(c, {}).items():
                mine = own.get(label)
                if cell["status"] == "ok" and mine is not None and mine["status"] == "ok" and mine["position_mm"]:
                    ratios.append(cell["position_mm"] / mine["position_mm"])
    return ratio_text(min(ratios), max(ratios)) if ratios else "–"


def _v(cell: Mapping[str, Any] | None, field: str = "position_mm", spec: str = ".3g") -> str:
    """A cell's number, or why it has none."""
    if cell is None:
        return "–"
    if cell["status"] != "ok":
        at = stop_time(cell["reason"])
        return f"✗ ({failure_kind(cell['reason'])}{'' if at is None else f' at {at:g} s'})"
    return format(cell[field], spec)


def _range(pair: tuple[float, float] | None, spec: str = ".3g") -> str:
    return "–" if pair is None else f"{pair[0]:{spec}}–{pair[1]:{spec}}"


def interpretation(reduced: Reduced) -> list[str]:
    """What the maps show, in words, every number read from the runs."""
    c1, c2 = "paper-case1", "paper-case2"
    d = PROPOSED

    def at(sweep: str, scenario: str, controller: str, label: str, field: str = "position_mm") -> str:
        return _v(cell_of(reduced, sweep, scenario, controller, label), field)

    paper_sweeps = ("paper-step", "paper-noise")
    moving = MechanismParameters.paper().total_mass
    lines = [
        "## What the maps show",
        "",
        "**Paper cases: the baselines' error is the disturbance's.** Wherever they are stable, nftsm, "
        "computed-torque and smc keep a worst position error of "
        f"{_range(span(reduced, paper_sweeps, c1, BASELINES))} mm on case 1 and "
        f"{_range(span(reduced, paper_sweeps, c2, BASELINES))} mm on case 2 whatever the period or the noise "
        "(and the M or C error; a G error of −30 % raises it to up to "
        f"{(span(reduced, ['paper-model-error'], c1, BASELINES) or (math.nan, math.nan))[1]:.3g} mm): it is the response of their fixed gains to the external wrench (5 N at 0.5 rad/s, "
        "largest on px near t = π s), which none of them estimates. The digital ADE-NFTSM estimates and cancels it; "
        f"its worst error over the same sweeps is {_range(span(reduced, paper_sweeps, c1, [d]))} mm (case 1) and "
        f"{_range(span(reduced, paper_sweeps, c2, [d]))} mm (case 2).",
        "",
        "**Modelling error.** No controller loses stability for M, C or G wrong by up to ±30 %. M and C errors "
        f"leave every error as it is (digital ADE-NFTSM, case 1: {at('paper-model-error', c1, d, 'nominal')} mm "
        f"nominal, {at('paper-model-error', c1, d, 'M -30 %')} / {at('paper-model-error', c1, d, 'M +30 %')} mm "
        f"at M −30 / +30 %, {at('paper-model-error', c1, d, 'C -30 %')} / {at('paper-model-error', c1, d, 'C +30 %')} "
        "mm at C −30 / +30 %): on this slow trajectory (angular acceleration at most 0.15 rad/s², rates "
        "0.05 m/s and 0.15 rad/s) the terms M ẍ and C ẋ are small forces, and so are their errors. Gravity is what shows: an error of G is a "
        "standing force the estimate must first build up, so the digital law's start transient grows to "
        f"{at('paper-model-error', c1, d, 'G -30 %')} / {at('paper-model-error', c1, d, 'G +30 %')} mm at "
        f"G −30 / +30 % (case 1), still below the baselines' "
        f"{_range(span(reduced, ['paper-model-error'], c1, BASELINES))} mm.",
        "",
        f"**Unknown payload (the hardest axis).** The paper mechanism's moving parts weigh {moving:.1f} kg, so 15 kg "
        f"unknown is a model off by a factor of {(15 + moving) / moving:.1f} in mass and a {15 * 9.81:.0f} N weight "
        "nobody compensates. "
        f"At 15 kg only {d} and nftsm stay stable (case 1: {at('paper-payload', c1, d, '15 kg')} mm and "
        f"{at('paper-payload', c1, 'nftsm', '15 kg')} mm); computed-torque and smc leave the 0.1 m/rad band: "
        f"{at('paper-payload', c1, 'computed-torque', '15 kg')} and {at('paper-payload', c1, 'smc', '15 kg')} — "
        "their robust terms are sized for disturbances of a few newtons. At 30 kg only the digital ADE-NFTSM runs "
        f"({at('paper-payload', c1, d, '30 kg')} mm); at 45 kg it too fails, "
        f"{at('paper-payload', c1, d, '45 kg')} on case 1: a slow growth in tilt after seconds, not an "
        "immediate sag — the loop designed for the nominal mass loses its margin when the true mass is "
        f"{(45 + moving) / moving:.1f} times larger.",
        "",
        "**Sampling period.** The paper's continuous ADE-NFTSM under a zero-order hold diverges at every h of "
        f"the grid ({at('paper-step', c1, 'ade-nftsm', '0.5 ms')} at 0.5 ms, {at('paper-step', c1, 'ade-nftsm', '20 ms')} "
        "at 20 ms), as [sampling.md](sampling.md) predicts. The digital redesign is stable over 0.5–20 ms; its error "
        f"grows with h from {at('paper-step', c1, d, '0.5 ms')} to {at('paper-step', c1, d, '20 ms')} mm (case 1) and "
        f"from {at('paper-step', c2, d, '0.5 ms')} to {at('paper-step', c2, d, '20 ms')} mm (case 2, with its 5 N step). At h = 20 ms on case 2 its advantage has nearly gone: "
        f"nftsm {at('paper-step', c2, 'nftsm', '20 ms')} mm, smc {at('paper-step', c2, 'smc', '20 ms')} mm. "
        "The baselines hardly notice h: their closed-loop bandwidths are far below 1/h even at 20 ms.",
        "",
        "**Payload and period together** (paper case 1): the digital law's payload boundary shrinks with h — "
        f"22.5 kg unknown runs up to 10 ms ({at('paper-payload-step', c1, d, '22.5 kg / 10 ms')} mm) and fails at "
        f"20 ms ({at('paper-payload-step', c1, d, '22.5 kg / 20 ms')}); the baselines fail at 22.5 kg at every h.",
        "",
        "**Encoder noise** (5 µm white noise, 1 µm counts, one sample of delay): every controller stays stable for "
        "every seed and the seeds barely matter. For the digital ADE-NFTSM the angle error rises from "
        f"{at('paper-step', c1, d, '1 ms', 'angle_deg')} deg (exact feedback, 1 ms) to "
        f"{_range(span(reduced, ['paper-noise'], c1, [d], 'angle_deg'))} deg (case 1), from the encoder chain "
        "(counts, noise, one sample of delay) rather than from the seed; its position error stays "
        f"{_range(span(reduced, ['paper-noise'], c1, [d]))} mm.",
        "",
    ]
    return lines + gait_interpretation(reduced)


def bound_text(reduced: Reduced, sweep: str, scenario: str, controller: str, key: str, unit: str,
               scale: float = 1.0) -> str:
    """:func:`boundary` of one controller on one scenario in words: ``up to 22.5 kg (stops at 45)``."""
    if sweep not in reduced:
        return "–"
    spec, rows = reduced[sweep]
    own = [row for row in rows if row.get(CONTROLLER) == controller and scenario_of(spec, row) == scenario
           and row["status"] != "invalid"]
    if not own:
        return "–"
    last, first = boundary([row[key] for row in own], [row["status"] == "ok" for row in own])
    if last is None:
        return f"not even at {first * scale:g} {unit}"
    if first is None:
        return f"over the whole range (to {last * scale:g} {unit})"
    if last == min(row[key] for row in own):
        return f"only at {last * scale:g} {unit} (stops at {first * scale:g} {unit})"
    return f"up to {last * scale:g} {unit} (stops at {first * scale:g} {unit})"


def gait_interpretation(reduced: Reduced) -> list[str]:
    """The gait part of :func:`interpretation`."""
    d = PROPOSED

    def presets(sweep: str) -> list[str]:
        if sweep not in reduced:
            return []
        spec, rows = reduced[sweep]
        return list(dict.fromkeys(scenario_of(spec, row) for row in rows))

    def at(sweep: str, scenario: str, controller: str, label: str, field: str = "position_mm") -> str:
        return _v(cell_of(reduced, sweep, scenario, controller, label), field)

    td, me = "gait-td-7y", "gait-model-error"
    payload = "; ".join(
        f"{preset}: " + ", ".join(f"{c} {bound_text(reduced, 'gait-payload', preset, c, 'payload.mass', 'kg')}"
                                  for c in (d, *BASELINES))
        for preset in presets("gait-payload"))
    step = "; ".join(
        f"{preset}: " + ", ".join(f"{c} {at('gait-step', preset, c, '20 ms')}" for c in (d, *BASELINES))
        for preset in presets("gait-step"))
    return [
        "**Gait presets** (encoders with one sample of delay, drives with a 300 N limit and friction, payload "
        "unknown by 20 %). Modelling error: the digital ADE-NFTSM stays at "
        f"{_range(span(reduced, [me], td, [d]))} mm on gait-td-7y and "
        f"{_range(span(reduced, [me], 'gait-cp-7y', [d]))} mm on gait-cp-7y over every plant; here M matters a "
        f"little (gait-td-7y {at(me, td, d, 'M -30 %')} / {at(me, td, d, 'M +30 %')} mm at M −30 / +30 % against "
        f"{at(me, td, d, 'nominal')} nominal: the gait's accelerations are larger than the paper case's) and G "
        f"not at all ({at(me, td, d, 'G -30 %')} / {at(me, td, d, 'G +30 %')} mm: the run starts at rest and the "
        "gait ramps in over two strides, which leaves the estimate time to take up a weight error). The baselines' "
        f"errors are {ratio_range(reduced, me, BASELINES)}× the digital law's, and they do "
        f"feel G: smc {at(me, td, 'smc', 'nominal')} mm nominal, {at(me, td, 'smc', 'G +30 %')} mm at G +30 %; "
        f"nftsm {at(me, td, 'nftsm', 'nominal')} → {at(me, td, 'nftsm', 'G +30 %')} mm.",
        "",
        f"Unknown payload on the gait presets (a point mass at the payload's centre of mass, 10–12.4 cm above P, "
        f"so it also loads the tilt axes) — stable {payload}.",
        "",
        f"Sampling period 20 ms on the gait presets (worst position error, mm) — {step}. Unlike the paper cases "
        "(exact feedback), the gait presets measure through encoders with one sample of delay, which the digital "
        "design does not model: at h = 20 ms its bandwidth is capped to 0.8/h = 40 rad/s "
        "(`DigitalAdeNftsmParameters.for_period`) and the delay of one period adds ω h = 0.8 rad (46°) of phase "
        "lag there, on top of the hold's 0.4 rad; at 2 ms it is 80 rad/s × 2 ms = 0.16 rad. This is where the "
        "digital ADE-NFTSM is not the best: a slower controller that tolerates the lag keeps running where it "
        "stops (list below).",
        "",
        "Encoder noise: "
        f"gait-td-7y, {d}: {_range(span(reduced, ['gait-noise'], td, [d]))} mm and "
        f"{_range(span(reduced, ['gait-noise'], td, [d], 'angle_deg'))} deg with 5 µm noise against "
        f"{at(me, td, d, 'nominal')} mm and {at(me, td, d, 'nominal', 'angle_deg')} deg without.",
        "",
    ]


def loop_cost(reduced: Reduced, loop: str) -> str:
    """Range of the worker time (s) of the runs that reached their end in ``loop``."""
    times = [row["point_wall_time_s"] for _, rows in reduced.values() for row in rows
             if row["status"] == "ok" and row.get("loop") == loop and row.get("point_wall_time_s") is not None]
    return _range((min(times), max(times)), ".0f") if times else "–"


def document(reduced: Mapping[str, tuple[SweepSpec, list[dict[str, Any]]]], timing: Mapping[str, Mapping[str, float]],
             workers: int, sections: Mapping[str, list[str]]) -> str:
    """docs/robustness.md."""
    runs = sum(len(rows) for _, rows in reduced.values())
    wall = sum(entry.get("wall_s", 0.0) for entry in timing.values())
    worker = sum(row.get("point_wall_time_s") or 0.0 for _, rows in reduced.values() for row in rows)
    lines = [
        "# Robustness: the digital ADE-NFTSM against the baselines",
        "",
        "*Generated by `./run study robustness` (`studies/robustness_study.py` over the sweep files in "
        "[studies/robustness/](../studies/robustness/)); do not edit by hand — change the sweep files or the "
        "script and run it again.*",
        "",
        f"{runs} runs in {len(reduced)} sweeps ([robustness.csv](robustness.csv): one row per run). Each sweep runs "
        "its scenarios with `pus6.sweeps.engine.run_sweep` on one dask LocalCluster of "
        f"{workers} worker processes, resumed from `build/robustness-study/<sweep>/` (every finished run is "
        f"journalled). Measured: **{wall / 60:.1f} min of wall time** for all the simulations (summed over the "
        "sessions that ran them, including runs of earlier versions of the grids that the files no longer hold), "
        f"{worker / 60:.1f} min of worker time for the runs shown, on the project's 2-core machine (load average "
        f"{os.getloadavg()[2]:.1f} over the 15 min before the tables were written; a loaded machine is several times "
        f"slower). A run that reached its end cost {loop_cost(reduced, 'python')} s of worker time "
        "in the Python loop (every gait run, and the paper cases with encoders) and "
        f"{loop_cost(reduced, 'compiled')} s in the compiled loop (the other paper-case runs).",
        "",
        "Controllers: `digital-ade-nftsm` (the proposed digital redesign, gains designed for the period h) against "
        "the baselines `nftsm`, `computed-torque` and `smc` (their continuous laws under a zero-order hold with "
        "an explicit-Euler estimate, [comparison.md](comparison.md)). The paper's continuous `ade-nftsm` is "
        "unstable under a plain hold for h ≥ 10⁻⁴ s ([sampling.md](sampling.md)); it appears only on the h axis "
        "of the paper cases, where it shows exactly that. Runs are short to fit the study in the CPU budget: "
        "paper case 1 5 s, paper case 2 8 s (its 5 N step acts for 5 s < t < 6 s), gait presets 3 s (their "
        "two-stride ramp and about one stride). Errors are max |x − x_d| over the whole run "
        "(position: worst of the three axes, mm; angle: worst of the three, deg). A run is *stable* when it "
        "reaches its end; it is stopped (✗) when the pose error exceeds 0.1 m or rad (diverged), the pose "
        "becomes singular or unreachable, a slider leaves its stroke or the sensing loses the pose; *invalid* "
        "points are scenarios the reader refuses (e.g. a payload the drives' force limit cannot hold).",
        "",
        "The paper cases use exact state feedback and ideal actuators (the paper's setting; except the noise "
        "sweep); the gait presets keep their encoders (1 µm, one sample of delay), drives (300 N force limit, "
        "0.5 m/s, 500 rad/s current loop, friction) and payload (10 kg, 17.6 kg for gait-fast-12y, unknown by 20 %) "
        "unless the sweep changes them ([gait-scenarios.md](gait-scenarios.md)).",
        "",
        "## Sweeps",
        "",
        *settings_table(reduced, timing),
        "",
        "## Stable runs per controller and sweep",
        "",
        *stable_counts(reduced),
        "",
        *interpretation(reduced),
        "",
        f"### Where {PROPOSED} is not the best",
        "",
        "Points where it stopped while a baseline kept running, or where a stable baseline had the smaller "
        "worst position error:",
        "",
        *digital_not_best(reduced),
        "",
    ]
    for name, (spec, rows) in reduced.items():
        lines += sections[name]
    return "\n".join(lines) + "\n"


#: Axes whose stability boundary is tabulated: unit and scale of the values shown.
BOUNDARY_UNITS = {"payload.mass": ("kg", 1.0), "simulation.step": ("ms", 1e3)}


def sweep_section(name: str, spec: SweepSpec, rows: Sequence[Mapping[str, Any]], folder: Path) -> list[str]:
    """Figures (written into ``folder``) and the markdown section of one sweep."""
    import matplotlib.pyplot as plt  # matplotlib: heavy, imported only when drawing

    lines = [f"## {name}: {DESCRIPTIONS.get(name, '')}", ""]
    axes = varied_axes(spec)
    bounds = {key: BOUNDARY_UNITS[key] for key in axes if key in BOUNDARY_UNITS}
    if len(axes) == 2:
        save_figure(pair_map(name, spec, rows), folder / f"robustness-{name}-stability.png", dpi=100)
        table, controllers, labels = grid(spec, rows)
        key, other = axes
        lines += [f"![stability map](img/robustness-{name}-stability.png)", "",
                  f"Stability boundary in {key} (unknown) at each {other}:", "",
                  *boundary_table(spec, rows, key, *BOUNDARY_UNITS[key], group_key=other), "",
                  *findings(table, controllers, labels), ""]
    else:
        table, controllers, labels = grid(spec, rows)
        save_figure(stability_map(name, table, controllers, labels), folder / f"robustness-{name}-stability.png",
                    dpi=100)
        save_figure(error_figure(name, table, controllers, labels), folder / f"robustness-{name}-error.png", dpi=100)
        lines += [f"![stability map](img/robustness-{name}-stability.png)", "",
                  f"![errors](img/robustness-{name}-error.png)", ""]
        for key, (unit, scale) in bounds.items():
            lines += [f"Stability boundary in {key}:", "", *boundary_table(spec, rows, key, unit, scale), ""]
        lines += [*findings(table, controllers, labels), ""]
    plt.close("all")
    lines += ["<details><summary>Numbers per run</summary>", "", *markdown_table(table, controllers, labels),
              "</details>", ""]
    return lines
