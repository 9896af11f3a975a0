"""The gait study's tables, figures and its section of docs/gait.md (studies/gait_study.py).

From the runs' records (metrics and last-cycle traces, as :mod:`gait_study` caches them):
:func:`summary` reduces one record to the numbers of the tables, :func:`study_section` writes
the generated section (targets, meaning, rankings, one table per preset), :func:`write_csv`
the CSV file, :func:`error_figure` and :func:`force_figure` the figures.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
from pathlib import Path
from typing import Any

from gait_plan import ANGLES, AXES, CONTROLLERS, PAYLOAD, PRESETS, PROPOSED, SENSING, RunSpec

#: Targets of the clinic issue for the digital ADE-NFTSM on gait-td-7y (encoders, payload unknown).
TARGET_POSITION_MM, TARGET_ANGLE_DEG, TARGET_LAG_PERCENT = 1.0, 0.2, 1.0
BEGIN, END = "<!-- gait-study:begin -->", "<!-- gait-study:end -->"


# ---------------------------------------------------------------------------------------- tables
def summary(record: dict) -> dict[str, Any]:
    """The numbers of one run shown in the tables (None where a run has none)."""
    m = record.get("metrics")
    if m is None:
        return {"stable": False, "failure": record.get("error", "")}
    limit = m.get("drive_force_limit_N") or m.get("force_limit_N")
    peak = m.get("max_abs_applied_force_N", m.get("max_abs_force_N"))
    limit_value = min(limit) if isinstance(limit, list) else limit
    out: dict[str, Any] = {"stable": m["stable"], "failure": m["failure"]}
    for axis, unit in AXES:
        out[f"max_{axis}_{unit}"] = m.get(f"max_abs_error_{axis}_{unit}")
    for angle in ANGLES:
        out[f"lag_{angle}_percent"] = m.get(f"phase_lag_{angle}_percent")
    out["saturated_fraction"] = m.get("drive_saturated_fraction", m.get("saturated_fraction"))
    out["peak_force_N"] = peak
    out["force_limit_N"] = limit_value
    out["peak_slider_speed_m_s"] = m.get("peak_slider_speed_m_s")
    out["wall_time_s"] = record.get("wall_time_s")
    return out


def worst(row: dict[str, Any], unit: str) -> float | None:
    """Largest max error over the axes measured in ``unit`` (mm or deg); None if any is missing."""
    values = [row[f"max_{axis}_{u}"] for axis, u in AXES if u == unit]
    return None if any(v is None for v in values) else max(values)


def worst_lag(row: dict[str, Any]) -> float | None:
    """Largest |phase lag| of the three angles (% of the cycle); None if any is missing."""
    values = [row[f"lag_{angle}_percent"] for angle in ANGLES]
    return None if any(v is None for v in values) else max(abs(v) for v in values)


def _missing_as_inf(value: float | None) -> float:
    """``value``, or inf when it is missing (a zero error stays zero)."""
    return math.inf if value is None else value


def _fmt(value: float | None, spec: str) -> str:
    return "–" if value is None else format(value, spec)


def preset_table(preset: str, rows: dict[RunSpec, dict[str, Any]]) -> list[str]:
    """Markdown table of one preset: one line per controller x sensing x payload."""
    lines = [
        "| controller | sensing | payload | lateral mm | vertical mm | AP mm | tilt ° | rotation ° | obliquity ° "
        "| worst lag % | saturated | peak force / limit N | stable |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for run, row in rows.items():
        if run.preset != preset:
            continue
        errors = " | ".join(_fmt(row.get(f"max_{axis}_{unit}"), ".3f") for axis, unit in AXES)
        force = f"{_fmt(row.get('peak_force_N'), '.0f')} / {_fmt(row.get('force_limit_N'), '.0f')}"
        saturated = row.get("saturated_fraction")
        stable = "yes" if row["stable"] else "no (below)"
        lines.append(f"| {run.controller} | {run.sensing} | {run.payload} | {errors} | {_fmt(worst_lag(row), '.2f')} "
                     f"| {_fmt(None if saturated is None else 100 * saturated, '.1f')} % | {force} | {stable} |")
    stopped = [(run, row) for run, row in rows.items() if run.preset == preset and not row["stable"]]
    if stopped:
        lines += ["", "Runs that stopped early:", ""]
        lines += [f"- {run.controller}, {run.sensing}, payload {run.payload}: {row['failure']}" for run, row in stopped]
    return lines


def target_check(rows: dict[RunSpec, dict[str, Any]]) -> tuple[list[str], bool]:
    """The clinic issue's targets for the digital ADE-NFTSM on gait-td-7y (encoders, payload
    unknown): lines of the check and whether every target holds."""
    key = RunSpec("gait-td-7y", PROPOSED, "encoders", "unknown")
    row = rows[key]
    checks: list[tuple[str, bool]] = []
    if not row["stable"]:
        return [f"- the run is not stable: {row['failure']} — every target missed"], False
    for axis, unit in AXES:
        value, limit = row[f"max_{axis}_{unit}"], TARGET_POSITION_MM if unit == "mm" else TARGET_ANGLE_DEG
        checks.append((f"max {axis} error {value:.3f} {unit} <= {limit:g} {unit}", value <= limit))
    lag = worst_lag(row)
    checks.append((f"worst phase lag {_fmt(lag, '.3f')} % <= {TARGET_LAG_PERCENT:g} % of the cycle",
                   lag is not None and lag <= TARGET_LAG_PERCENT))
    saturated = row["saturated_fraction"] or 0.0
    checks.append((f"no force saturation (saturated {100 * saturated:.2f} % of the samples)", saturated == 0.0))
    for other in CONTROLLERS[1:]:
        base = rows[dataclasses.replace(key, controller=other)]
        better = base["stable"] is False or all(
            _missing_as_inf(worst(row, unit)) < _missing_as_inf(worst(base, unit)) for unit in ("mm", "deg")
        )
        checks.append((f"better than {other} (worst mm {_fmt(worst(row, 'mm'), '.3f')} vs "
                       f"{_fmt(worst(base, 'mm'), '.3f')}, worst deg {_fmt(worst(row, 'deg'), '.4f')} vs "
                       f"{_fmt(worst(base, 'deg'), '.4f')})", better))
    lines = [f"- {'PASS' if ok else 'MISS'}: {text}" for text, ok in checks]
    return lines, all(ok for _, ok in checks)


def rankings(rows: dict[RunSpec, dict[str, Any]]) -> list[str]:
    """Per preset and configuration, the controller with the smallest worst angle error."""
    lines = []
    for preset in PRESETS:
        for sensing in SENSING:
            for payload in PAYLOAD:
                candidates = [(worst(rows[RunSpec(preset, c, sensing, payload)], "deg"), c) for c in CONTROLLERS
                              if rows[RunSpec(preset, c, sensing, payload)]["stable"]]
                candidates = [(v, c) for v, c in candidates if v is not None]
                if not candidates:
                    lines.append(f"- {preset}, {sensing}, payload {payload}: no controller stable")
                    continue
                value, best = min(candidates)
                mm = worst(rows[RunSpec(preset, best, sensing, payload)], "mm")
                lines.append(f"- {preset}, {sensing} sensing, payload {payload}: **{best}** "
                             f"({value:.4f} ° / {_fmt(mm, '.3f')} mm worst axis)")
    return lines


def meaning(rows: dict[RunSpec, dict[str, Any]]) -> list[str]:
    """What the numbers say about the choice of controller, stated from the rows."""
    lines = []
    for controller in CONTROLLERS:
        own = [(run, row) for run, row in rows.items() if run.controller == controller]
        stable = [(run, row) for run, row in own if row["stable"]]
        ratios = [worst(row, "deg") / worst(rows[dataclasses.replace(run, controller=PROPOSED)], "deg")
                  for run, row in stable
                  if controller != PROPOSED and rows[dataclasses.replace(run, controller=PROPOSED)]["stable"]
                  and worst(row, "deg") is not None]
        text = f"- **{controller}**: stable in {len(stable)} of {len(own)} runs"
        if ratios:
            text += (f"; its worst-axis angle error is {min(ratios):.1f}–{max(ratios):.1f}× that of {PROPOSED} "
                     "on the same runs")
        lines.append(text + ".")
    for label, field, a, b in (("encoder sensing", "sensing", "ideal", "encoders"),
                               ("a payload unknown by 20 %", "payload", "known", "unknown")):
        changes = []
        for run, row in rows.items():
            if run.controller == PROPOSED and getattr(run, field) == a:
                other = rows[dataclasses.replace(run, **{field: b})]
                if row["stable"] and other["stable"]:
                    changes.append(worst(other, "deg") - worst(row, "deg"))
        if changes:
            lines.append(f"- For {PROPOSED}, {label} changes the worst-axis angle error by "
                         f"{min(changes):+.4f} to {max(changes):+.4f} ° across the presets and the other setting.")
    return lines


# ---------------------------------------------------------------------------------------- figures
def error_figure(preset: str, records: dict[RunSpec, dict]) -> Any:
    """Error per clinical axis over the last whole cycle, every controller (encoders, payload unknown)."""
    import matplotlib.pyplot as plt  # matplotlib: heavy, imported only when drawing

    figure, axes = plt.subplots(2, 3, figsize=(12, 6.5), sharex=True, layout="constrained")
    for controller in CONTROLLERS:
        traces = records[RunSpec(preset, controller, "encoders", "unknown")].get("traces")
        if traces is None:
            continue
        for j, ax in enumerate(axes.flat):
            ax.plot(traces["phase_percent"], traces["error"][j], label=controller, lw=1.2)
    for ax, (axis, unit) in zip(axes.flat, AXES):
        ax.set_title(f"{axis} error ({unit})")
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("gait cycle (%)")
    axes[0, 0].legend(fontsize=8)
    figure.suptitle(f"{preset}: error over the last whole gait cycle (encoders, payload unknown by 20 %)")
    return figure


def force_figure(records: dict[RunSpec, dict]) -> Any:
    """Applied forces of the digital ADE-NFTSM over the last cycle vs the force limit, per preset."""
    import matplotlib.pyplot as plt  # matplotlib: heavy, imported only when drawing

    figure, axes = plt.subplots(1, len(PRESETS), figsize=(13, 4), sharey=True, layout="constrained")
    for ax, preset in zip(axes, PRESETS):
        record = records[RunSpec(preset, PROPOSED, "encoders", "unknown")]
        traces, row = record.get("traces"), summary(record)
        if traces is not None:
            for i, force in enumerate(traces["force_N"]):
                ax.plot(traces["phase_percent"], force, lw=1.1, label=f"actuator {i + 1}")
        if row.get("force_limit_N") is not None:
            for sign in (1, -1):
                ax.axhline(sign * row["force_limit_N"], color="k", ls="--", lw=1)
        ax.set_title(preset)
        ax.set_xlabel("gait cycle (%)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("applied force (N); dashed: limit")
    axes[0].legend(fontsize=8, ncols=2)
    figure.suptitle("Digital ADE-NFTSM, encoders, payload unknown by 20 %: actuator forces over the last cycle")
    return figure


# ---------------------------------------------------------------------------------------- output
def write_csv(path: Path, rows: dict[RunSpec, dict[str, Any]]) -> None:
    """One row per run with the fields of :func:`summary`."""
    fields = list(dict.fromkeys(key for row in rows.values() for key in row))
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["preset", "controller", "sensing", "payload", *fields])
        for run, row in rows.items():
            writer.writerow([run.preset, run.controller, run.sensing, run.payload, *(row.get(k, "") for k in fields)])


def study_section(rows: dict[RunSpec, dict[str, Any]], duration: float, wall: float, workers: int, simulated: int) -> str:
    """The generated study section of docs/gait.md (between the markers)."""
    target_lines, all_met = target_check(rows)
    worker_time = sum(r.get("wall_time_s") or 0.0 for r in rows.values())
    lines = [
        BEGIN,
        "## Study: which controller for the clinic",
        "",
        "Generated by `./run study gait` (`studies/gait_study.py`; do not edit by hand). "
        f"{len(rows)} runs: {len(CONTROLLERS)} controllers × {len(PRESETS)} gait presets × "
        "sensing (`ideal` exact state feedback, `encoders` the preset's 1 µm encoders with one sample of delay) × "
        "payload (`known` to the controller, `unknown` by 20 %), each "
        f"{duration:g} s at h = 1 ms with the presets' drives (force limit, speed limit, current-loop lag, friction). "
        f"Deterministic (encoder noise 0 and seeded). The runs took {worker_time:.0f} s of worker time in all; "
        f"this invocation simulated {simulated} of them in {wall:.0f} s of wall time on {workers} worker(s) "
        "(the others came from the cache). "
        "Numbers per run in [gait-study.csv](gait-study.csv). Errors are max |x − x_d| over the whole run "
        "(ramp included); lag is the largest |phase lag| of tilt, rotation and obliquity at their dominant "
        "harmonic (% of the gait cycle, `pus6.results.clinical_metrics`); saturated is the share of samples with a drive "
        "at its force limit.",
        "",
        "### Targets (digital ADE-NFTSM, gait-td-7y, encoders, payload unknown by 20 %)",
        "",
        *target_lines,
        "",
        f"All targets met: **{'yes' if all_met else 'no'}**.",
        "",
        "### What it means for the choice of controller",
        "",
        *meaning(rows),
        "",
        "`ade-nftsm` is the paper's continuous-time design under a plain zero-order hold, unstable for "
        "h ≥ 10⁻⁴ s ([sampling.md](sampling.md)): it is expected to stop at h = 1 ms, and is kept to show it.",
        "",
        "### Best controller per configuration (smallest worst-axis angle error)",
        "",
        *rankings(rows),
        "",
    ]
    for preset in PRESETS:
        lines += [f"### {preset}", "", *preset_table(preset, rows), "",
                  f"![errors over one cycle, {preset}](img/gait-study-errors-{preset}.png)", ""]
    lines += ["### Forces", "", "![forces vs limits](img/gait-study-forces.png)", "", END]
    return "\n".join(lines)


def replace_section(document: str, section: str) -> str:
    """``document`` with its study section replaced by ``section`` (appended when absent)."""
    pattern = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.S)
    if pattern.search(document):
        return pattern.sub(lambda _: section, document)
    return document.rstrip("\n") + "\n\n" + section + "\n"
