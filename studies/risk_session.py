"""One session of the risk study (docs/risk.md): run it, find its harm, classify it.

A *session* is one resolved scenario of a sweep file of ``studies/risk/`` (a gait scenario with
one hazard drawn, the default supervisor and the study's workspace box). :func:`run_session`
runs it on a dask worker (or in this process), measures its harm from the *true* pose (the
plant's ``x``, not the measured one) with :func:`harm`, and for a session whose supervisor
tripped runs the counterfactual: the same scenario, the same draws, without the supervisor
(:func:`without_supervisor`). :func:`outcomes` turns a session's record into the study's
outcomes:

* *excursion*: the true pose left the workspace box (any axis, any sample);
* *harmful*: an excursion, an error ``|x - x_d|`` of the true pose beyond the supervisor's
  tracking limit ``tracking_max`` (against the reference tracked, which after a trip is the stop;
  by default 3 x the scenario's clinical tolerance: the error the supervisor is there to catch,
  while the tolerance itself is the run's quality verdict), or a run that stopped early
  (diverged, an end stop, a pose without a solution);
* *missed trip*: a harmful session whose supervisor did not trip, or tripped only after the harm;
* *unnecessary trip*: the supervisor tripped, and the counterfactual stays in the box, within
  the tracking limit and runs to its end.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np
import tomllib

from pus6._config import dumps
from pus6.scenario import Scenario
from pus6.sim.recording import SimulationResult

__all__ = ["OUTCOMES", "SessionTask", "harm", "outcomes", "run_session", "without_supervisor"]

#: The outcomes of a session (:func:`outcomes`), in the order of the report.
OUTCOMES = ("excursion", "harmful", "tripped", "missed_trip", "unnecessary_trip")
#: Metres and radians to the units of the report (mm, deg), per pose axis.
_UNITS = np.array([1e3, 1e3, 1e3, *(3 * [180.0 / math.pi])])


@dataclasses.dataclass(frozen=True)
class SessionTask:
    """A session to run (plain data: it travels to a dask worker).

    Attributes
    ----------
    hazard : str
        The sweep file's name in ``studies/risk/`` (``"stuck"``, ...).
    index : int
        The point's number in that sweep.
    point_hash : str
        :func:`pus6.sweeps.points.point_hash` of the scenario.
    values : dict
        The point's axis values (the drawn hazard and the gait scenario).
    scenario_toml : str
        The resolved scenario, with ``[supervisor]``.
    """

    hazard: str
    index: int
    point_hash: str
    values: dict[str, Any]
    scenario_toml: str

    @property
    def key(self) -> str:
        """The session's key in the study's journal and on the cluster: its identity in the study,
        hazard and point number (``"delay/17"``; a point drawn twice is two sessions)."""
        return f"{self.hazard}/{self.index}"


def _first_time(time_s: np.ndarray, flags: np.ndarray) -> float | None:
    """The first time (s) at which ``flags`` (per sample) is set, None if never."""
    where = np.flatnonzero(flags)
    return float(time_s[where[0]]) if where.size else None


def harm(result: SimulationResult, box: tuple[np.ndarray, np.ndarray], limits: np.ndarray) -> dict[str, Any]:
    """What went wrong in a run, from its true pose.

    Parameters
    ----------
    result : SimulationResult
        The run (its ``time``, true ``x`` and tracked reference ``x_d``, ``stable``, ``failure``).
    box : (numpy.ndarray, numpy.ndarray)
        The workspace box's lower and upper bounds (m, rad), shape (6,) each.
    limits : numpy.ndarray, shape (6,)
        The harmful tracking error per axis (m, rad): the supervisor's ``tracking_max``.

    Returns
    -------
    dict
        ``excursion`` (bool), ``excursion_time`` (s or None), ``excursion_depth`` (how far beyond the
        box, mm for x, y, z and deg for the angles, per axis), ``beyond_limit`` (bool),
        ``limit_time`` (s or None), ``max_error`` (mm, deg per axis), ``error_ratio`` (the largest
        error over its limit, -), ``failed`` (the run stopped early), ``failure`` (its words),
        ``harmful`` (any of the three) and ``harm_time`` (the first of their times, s; a failure at the
        run's last sample).
    """
    time_s, x, x_d = result.time, result.signals["x"], result.signals["x_d"]
    low, high = box
    beyond = np.maximum(np.maximum(x - high, low - x), 0.0)
    limits = np.asarray(limits, dtype=float)
    error = np.abs(x - x_d)
    excursion_time = _first_time(time_s, (beyond > 0.0).any(axis=1))
    limit_time = _first_time(time_s, (error > limits).any(axis=1))
    failed = not result.stable
    times = [t for t in (excursion_time, limit_time) if t is not None]
    if failed:
        times.append(float(time_s[-1]) if time_s.size else 0.0)
    empty = np.zeros(6)
    return {
        "excursion": excursion_time is not None,
        "excursion_time": excursion_time,
        "excursion_depth": ((beyond.max(axis=0) if x.size else empty) * _UNITS).tolist(),
        "beyond_limit": limit_time is not None,
        "limit_time": limit_time,
        "max_error": ((error.max(axis=0) if x.size else empty) * _UNITS).tolist(),
        "error_ratio": float((error / limits).max()) if x.size else 0.0,
        "failed": failed,
        "failure": result.failure,
        "harmful": bool(times),
        "harm_time": min(times) if times else None,
    }


def outcomes(record: Mapping[str, Any]) -> dict[str, bool]:
    """The outcomes (:data:`OUTCOMES`) of a session's record (:func:`run_session`): its ``harm``,
    ``tripped``, ``trip_time`` (s) and ``counterfactual`` (the harm without the supervisor, None
    when not run)."""
    found, tripped = record["harm"], bool(record["tripped"])
    missed = found["harmful"] and (not tripped or record["trip_time"] > found["harm_time"])
    counterfactual = record["counterfactual"]
    if tripped and counterfactual is None:
        raise ValueError(f"session {record.get('key', '?')} tripped but has no counterfactual run")
    return {
        "excursion": bool(found["excursion"]),
        "harmful": bool(found["harmful"]),
        "tripped": tripped,
        "missed_trip": bool(missed),
        "unnecessary_trip": tripped and not counterfactual["harmful"],
    }


def without_supervisor(scenario_toml: str) -> str:
    """The scenario ``scenario_toml`` without its ``[supervisor]`` table: the counterfactual."""
    data = tomllib.loads(scenario_toml)
    data.pop("supervisor", None)
    return dumps(data)


def _box(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    limits = scenario.supervisor_limits()
    if limits is None:
        raise ValueError(f"scenario {scenario.name!r} has no [supervisor]: the risk study needs its box")
    return np.asarray(limits.pose_min, dtype=float), np.asarray(limits.pose_max, dtype=float)


def _harm_limits(scenario: Scenario) -> np.ndarray:
    return np.asarray(scenario.supervisor_limits().tracking_max, dtype=float)


def run_session(task: SessionTask) -> dict[str, Any]:
    """Run ``task`` (and its counterfactual if the supervisor tripped); its record: the task's
    ``key``, ``hazard``, ``index``, ``values``, ``gait`` (the scenario's name), ``harm``
    (:func:`harm`), ``tripped``, ``trip_reason``, ``trip_time`` (s), ``trip_message``,
    ``counterfactual`` (its harm, or None), ``simulated_s`` (s of both runs), ``wall_time_s``."""
    started = time.perf_counter()
    scenario = Scenario.from_text(task.scenario_toml, source=f"risk session {task.key}")
    box, limits = _box(scenario), _harm_limits(scenario)
    result = scenario.run()
    event = result.supervisor_event
    simulated = float(result.time[-1]) if result.time.size else 0.0
    counterfactual = None
    if event is not None:
        alone = Scenario.from_text(without_supervisor(task.scenario_toml), source=f"risk session {task.key} alone")
        other = alone.run()
        counterfactual = harm(other, box, limits)
        simulated += float(other.time[-1]) if other.time.size else 0.0
    return {
        "key": task.key,
        "hazard": task.hazard,
        "index": task.index,
        "values": task.values,
        "gait": scenario.name,
        "harm": harm(result, box, limits),
        "tripped": event is not None,
        "trip_reason": None if event is None else event.reason,
        "trip_time": None if event is None else float(event.time),
        "trip_message": "" if event is None else event.message,
        "counterfactual": counterfactual,
        "simulated_s": simulated,
        "wall_time_s": time.perf_counter() - started,
    }
