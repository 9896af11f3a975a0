"""Events of a run the viewer marks on its timeline and charts, and the gait phase.

* :func:`disturbance_intervals` – the ``[[disturbance]]`` tables of the run's scenario with a
  ``start`` and an ``end`` (s); or, without a scenario, pairs of ``disturbance_steps_s`` of its
  metrics;
* :func:`supervisor_stops` – times (s) at which a safety supervisor tripped (then it brakes and
  holds the platform until the end of the run), from ``metrics.json`` when the run has them
  (``supervisor_tripped`` with ``supervisor_time_s`` as :mod:`pus6.safety` writes them, or lists
  ``supervisor_stops_s`` / ``supervisor_events`` entries with a time ``t`` or ``time_s``); none otherwise;
* :func:`peak_error_time` – the time of the largest position error;
* :class:`RunEvents` / :func:`run_events` – all of these for one run (a compare view keeps
  one per run), and :func:`largest_peak` – which run has the largest peak ``|e_p|``;
* :func:`moments` – the times an export must show, each named: the peak ``|e_p|``, the start
  and end of each disturbance, each supervisor stop and each bookmark;
* :func:`gait_stride_time` and :func:`gait_phase` – for a gait trajectory, its stride time and
  the phase (% of the cycle) at a time.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from pus6.inputs.gait import GaitTrajectory

from .manifest import tomllib
from .recording import Run

__all__ = [
    "RunEvents",
    "disturbance_intervals",
    "gait_phase",
    "gait_stride_time",
    "largest_peak",
    "moments",
    "peak_error_time",
    "run_events",
    "supervisor_stops",
]


def _number(value: Any) -> float | None:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def disturbance_intervals(run: Run) -> list[tuple[float, float]]:
    """Intervals ``(start, end)`` (s) during which an external disturbance acts, clipped to the run."""
    intervals: list[tuple[float, float]] = []
    tables: Iterable[Mapping[str, Any]] = ()
    if run.scenario is not None:
        data = tomllib.loads(run.scenario.to_toml())
        found = data.get("disturbance", ())
        tables = [found] if isinstance(found, dict) else found
    for table in tables:
        start, end = _number(table.get("start")), _number(table.get("end"))
        if start is not None:
            intervals.append((start, end if end is not None else run.recording.end))
    if not intervals:
        steps = sorted(t for t in map(_number, run.metrics.get("disturbance_steps_s") or ()) if t is not None)
        ends = [*steps[1::2], run.recording.end]  # an unpaired last step lasts to the end
        intervals = list(zip(steps[::2], ends))
    start, end = run.recording.start, run.recording.end
    return [(max(a, start), min(b, end)) for a, b in intervals if b > start and a < end]


def supervisor_stops(metrics: Mapping[str, Any]) -> list[float]:
    """Times (s) of supervisor stops recorded in the metrics; an empty list when there are none."""
    times = [_number(t) for t in metrics.get("supervisor_stops_s") or ()]
    if metrics.get("supervisor_tripped"):
        times.append(_number(metrics.get("supervisor_time_s")))
    for event in metrics.get("supervisor_events") or ():
        if isinstance(event, Mapping):
            times.append(_number(event.get("t", event.get("time_s"))))
    return sorted(t for t in times if t is not None)


def peak_error_time(run: Run) -> float:
    """Time (s) of the largest position error norm of the run."""
    snapshot = run.recording.snapshot()
    return float(snapshot.time[int(np.argmax(snapshot.position_errors()))]) if len(snapshot) else 0.0


@dataclasses.dataclass(frozen=True)
class RunEvents:
    """The events of one run.

    Attributes
    ----------
    intervals : list of (float, float)
        Disturbance intervals (s), :func:`disturbance_intervals`.
    stops : list of float
        Supervisor stop times (s), :func:`supervisor_stops`.
    peak_time : float
        Time of the largest ``|e_p|`` (s).
    peak_error : float
        That largest ``|e_p|`` (m), from every sample.
    reason : str
        Why the supervisor stopped (``supervisor_reason`` of the metrics), or ``""``.
    """

    intervals: list[tuple[float, float]]
    stops: list[float]
    peak_time: float
    peak_error: float
    reason: str = ""


def run_events(run: Run) -> RunEvents:
    """The :class:`RunEvents` of ``run``."""
    snapshot = run.recording.snapshot()
    return RunEvents(
        disturbance_intervals(run),
        supervisor_stops(run.metrics),
        peak_error_time(run),
        snapshot.max_position_error(),
        str(run.metrics.get("supervisor_reason") or ""),
    )


def largest_peak(events: Sequence[RunEvents]) -> int:
    """Index of the run with the largest peak ``|e_p|`` (the first of equal ones)."""
    return max(range(len(events)), key=lambda k: (events[k].peak_error, -k))


def moments(events: RunEvents, bookmarks: Sequence[tuple[str, float]] = ()) -> list[tuple[float, str]]:
    """The times (s) an export must show, each with what happens then, in time order: the
    peak ``|e_p|``, each disturbance's start and end, each supervisor stop, each bookmark
    (``(name, time)`` pairs)."""
    found = [(events.peak_time, "peak |e_p|")]
    for start, end in events.intervals:
        found += [(start, "disturbance starts"), (end, "disturbance ends")]
    found += [(t, "supervisor stop") for t in events.stops]
    found += [(float(t), f"bookmark {name}") for name, t in bookmarks]
    return sorted(found, key=lambda moment: moment[0])


def gait_stride_time(run: Run) -> float | None:
    """Stride time (s) of a gait trajectory, or None for other trajectories."""
    if run.scenario is None:
        return None
    trajectory = run.scenario.trajectory()
    return float(trajectory.stride_time) if isinstance(trajectory, GaitTrajectory) else None


def gait_phase(t: float, stride_time: float) -> float:
    """Phase of the gait cycle at ``t`` (s), in % (0 at each cycle start)."""
    return 100.0 * ((t / stride_time) % 1.0)
