"""Comparing runs: whose samples set the timeline, and the difference run k − run 1.

* :func:`timeline_run` – the run whose samples the timeline steps through: the one that ends
  last (the first of those), so that every run can be played to its end;
* :func:`common_samples` – how many leading samples two runs share on the same times (the
  difference signal exists only there), or the reason it does not exist;
* :func:`shared_scale`, :func:`scale_note` – one error scale for every run, set by the
  largest errors of any run, and which run's they are;
* :func:`difference_summary` – the largest ``|run k − run 1|`` per axis of the position and
  angle errors over those samples (from every sample, no decimation), as Markdown.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from .overlay import ErrorScale, format_angle, format_length
from .recording import Run

__all__ = ["GRID_TOLERANCE", "common_samples", "difference_summary", "scale_note", "shared_scale", "timeline_run"]

#: Two sample times closer than this (s) are the same time.
GRID_TOLERANCE = 1e-9


def timeline_run(runs: Sequence[Run]) -> int:
    """Index of the run whose samples the timeline steps through: the one ending last (the
    first of equal ones)."""
    ends = [run.recording.end for run in runs]
    return ends.index(max(ends))


def common_samples(first: Run, other: Run) -> tuple[int, str]:
    """Leading samples of ``first`` and ``other`` at the same times, and ``""``; or 0 and why
    they have none (the two time grids differ)."""
    a, b = first.recording.snapshot().time, other.recording.snapshot().time
    n = min(len(a), len(b))
    if n < 2:
        return 0, "a run has fewer than two samples"
    if np.all(np.abs(a[:n] - b[:n]) <= GRID_TOLERANCE):
        return n, ""
    step_a, step_b = float(a[1] - a[0]), float(b[1] - b[0])
    if abs(step_a - step_b) > GRID_TOLERANCE:
        return 0, f"the runs are sampled every {1e3 * step_a:g} ms and {1e3 * step_b:g} ms"
    bad = int(np.argmax(np.abs(a[:n] - b[:n]) > GRID_TOLERANCE))
    return 0, f"their sample times differ from sample {bad} on ({a[bad]:.6g} s vs {b[bad]:.6g} s)"


def shared_scale(runs: Sequence[Run]) -> ErrorScale:
    """The error scales of the runs shown: those of the largest position and angle errors of
    any run (:meth:`ErrorScale.for_max_error`), one scale for all when runs are compared."""
    snapshots = [run.recording.snapshot() for run in runs]
    scale = ErrorScale.for_max_error(
        max(s.max_position_error() for s in snapshots), max(s.max_angle_error() for s in snapshots)
    )
    return scale if len(runs) < 2 else dataclasses.replace(scale, shared="from the largest errors of all runs")


def scale_note(runs: Sequence[Run]) -> str:
    """Markdown: which errors set the one error scale of runs compared (``""`` for one run)."""
    if len(runs) < 2:
        return ""
    snapshots = [run.recording.snapshot() for run in runs]
    positions = [s.max_position_error() for s in snapshots]
    angles = [s.max_angle_error() for s in snapshots]
    p, a = positions.index(max(positions)), angles.index(max(angles))
    return (
        "one error scale for every run (*Error exaggeration k*), from the largest errors of all runs: "
        f"peak \\|e_p\\| {format_length(positions[p])} (run {p + 1}), "
        f"peak \\|e_ang\\| {format_angle(angles[a])} (run {a + 1}); the platforms are coloured by run"
    )


def _error(run: Run, n: int) -> np.ndarray:
    snapshot = run.recording.snapshot()
    return snapshot.x[:n] - snapshot.x_d[:n]


def difference_summary(runs: Sequence[Run], axes: tuple[Sequence[str], Sequence[str]]) -> str:
    """Markdown: per run k >= 2, the largest ``|run k − run 1|`` of each position and angle
    error axis over their common samples, or why there is no difference signal.

    Parameters
    ----------
    runs : sequence of Run
        The runs compared (fewer than two: ``""``).
    axes : (sequence of str, sequence of str)
        Names of the position and of the angle axes (:func:`viewer.signals.axis_names`).
    """
    lines = []
    for k, run in enumerate(runs[1:], start=2):
        n, why = common_samples(runs[0], run)
        if not n:
            lines.append(f"no difference signal run {k} − run 1: {why}")
            continue
        largest = np.abs(_error(run, n) - _error(runs[0], n)).max(axis=0)
        time = runs[0].recording.snapshot().time
        position = ", ".join(f"{name} {format_length(float(v))}" for name, v in zip(axes[0], largest[:3]))
        angle = ", ".join(f"{name} {format_angle(float(v))}" for name, v in zip(axes[1], largest[3:]))
        lines.append(
            f"largest \\|run {k} − run 1\\| over their {n:,} common samples ({time[0]:g} s to {time[n - 1]:g} s): "
            f"position error {position}; angle error {angle}"
        )
    return "  \n".join(lines)
