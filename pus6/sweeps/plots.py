"""Summary figures of a sweep table: each metric against each axis, and a stability map.

``sweep-<axis>.png`` (one per axis): one panel per numeric metric that varies over the table,
the metric of every run against the axis value; stable runs as dots, runs that stopped early
as red crosses (their metrics cover the part that ran). ``sweep-stability.png``: over two
axes (``[plots] stability`` of the sweep file, default the first two axes), the share of the
runs at each pair of values that stayed stable (colour, 0..1) with the count ``stable/runs``.
Axes with text or boolean values are drawn as categories.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure

from ..results.plots import save_figure
from .spec import FIXED_COLUMNS, SweepSpec

__all__ = ["metric_figure", "stability_figure", "save_summary_figures", "varying_metrics"]

Row = Mapping[str, Any]
#: Panels per row of a metric figure.
COLUMNS = 4
#: Most pairs of values annotated with their counts on the stability map.
MAX_ANNOTATED = 120


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def varying_metrics(rows: Sequence[Row], axis_keys: Sequence[str]) -> list[str]:
    """Metric columns whose values are numbers in the runs that have metrics, and not all equal."""
    skip = {*axis_keys, *FIXED_COLUMNS}
    names: dict[str, None] = {}
    for row in rows:
        names.update(dict.fromkeys(key for key in row if key not in skip))
    out = []
    for name in names:
        values = [row.get(name) for row in rows if row["status"] in ("ok", "unstable")]
        numbers = [v for v in values if v is not None]
        if numbers and all(_is_number(v) for v in numbers) and min(numbers) != max(numbers):
            out.append(name)
    return out


def _positions(values: Sequence[Any]) -> tuple[list[float], list[str] | None]:
    """x positions of axis values: the numbers themselves, or category numbers and their labels."""
    if all(_is_number(v) for v in values):
        return [float(v) for v in values], None
    labels = list(dict.fromkeys(str(v) for v in values))
    return [float(labels.index(str(v))) for v in values], labels


def metric_figure(rows: Sequence[Row], axis_key: str, metrics: Sequence[str], title: str = "") -> Figure:
    """Every metric of ``metrics`` against the values of axis ``axis_key`` (module docstring)."""
    count = max(len(metrics), 1)
    ncols = min(COLUMNS, count)
    nrows = math.ceil(count / ncols)
    figure = Figure(figsize=(3.6 * ncols, 2.6 * nrows + 0.6), layout="constrained")
    figure.suptitle(title or f"metrics against {axis_key}")
    measured = [row for row in rows if row["status"] in ("ok", "unstable")]
    x_all, labels = _positions([row[axis_key] for row in measured])
    for n, metric in enumerate(metrics):
        ax = figure.add_subplot(nrows, ncols, n + 1)
        for status, style in (("ok", dict(marker=".", color="tab:blue", label="stable")),
                              ("unstable", dict(marker="x", color="tab:red", label="stopped early"))):
            points = [(x, row.get(metric)) for x, row in zip(x_all, measured)
                      if row["status"] == status and _is_number(row.get(metric))]
            if points:
                ax.scatter(*zip(*points), s=14, **style)
        ax.set_title(metric, fontsize=8)
        ax.set_xlabel(axis_key, fontsize=8)
        ax.tick_params(labelsize=7)
        if labels is not None:
            ax.set_xticks(range(len(labels)), labels, rotation=30)
        if n == 0:
            ax.legend(fontsize=7)
    return figure


def stability_figure(rows: Sequence[Row], key_x: str, key_y: str, title: str = "") -> Figure:
    """Share of stable runs at each pair of values of two axes (module docstring)."""
    measured = [row for row in rows if row["status"] != "invalid"]
    cells: dict[tuple[Any, Any], list[int]] = {}
    for row in measured:
        stable_runs = cells.setdefault((row[key_x], row[key_y]), [0, 0])
        stable_runs[0] += row["status"] == "ok"
        stable_runs[1] += 1
    pairs = list(cells)
    xs, x_labels = _positions([p[0] for p in pairs])
    ys, y_labels = _positions([p[1] for p in pairs])
    shares = [cells[p][0] / cells[p][1] for p in pairs]
    figure = Figure(figsize=(6.4, 5.0), layout="constrained")
    ax = figure.add_subplot()
    marker_size = 400 if len(pairs) <= 50 else 60
    mappable = ax.scatter(xs, ys, c=shares, cmap="RdYlGn", vmin=0.0, vmax=1.0, s=marker_size, marker="s")
    if len(pairs) <= MAX_ANNOTATED:
        for x, y, pair in zip(xs, ys, pairs):
            ax.annotate(f"{cells[pair][0]}/{cells[pair][1]}", (x, y), ha="center", va="center", fontsize=7)
    figure.colorbar(mappable, ax=ax, label="share of stable runs")
    ax.set_xlabel(key_x)
    ax.set_ylabel(key_y)
    if x_labels is not None:
        ax.set_xticks(range(len(x_labels)), x_labels, rotation=30)
    if y_labels is not None:
        ax.set_yticks(range(len(y_labels)), y_labels)
    ax.set_title(title or "stability map (stable runs / runs at each point)")
    return figure


def _slug(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "_", key).strip("_")


def save_summary_figures(rows: Sequence[Row], spec: SweepSpec, folder: Path) -> list[Path]:
    """Write ``sweep-<axis>.png`` for every axis and ``sweep-stability.png`` (two axes or more)
    into ``folder``; the files written."""
    metrics = varying_metrics(rows, spec.axis_keys)
    written = []
    if any(row["status"] in ("ok", "unstable") for row in rows):
        for key in spec.axis_keys:
            figure = metric_figure(rows, key, metrics, f"{spec.name}: metrics against {key}")
            written.append(save_figure(figure, folder / f"sweep-{_slug(key)}.png", dpi=110))
    stability = spec.stability or (spec.axis_keys[:2] if len(spec.axis_keys) >= 2 else None)
    if stability is not None and any(row["status"] != "invalid" for row in rows):
        figure = stability_figure(rows, *stability, title=f"{spec.name}: stable runs / runs")
        written.append(save_figure(figure, folder / "sweep-stability.png", dpi=110))
    return written
