"""One point of a sweep on a worker: scenario text in, one table row out, never an exception.

:func:`run_point` runs one point on a dask worker (:func:`run_points`, the task sent to the
workers, runs a batch of them one after the other). It reads the point's resolved
scenario from its TOML text, simulates it in-process (:meth:`pus6.scenario.Scenario.run`,
the loop of ``pus6 run``) or through the FMUs (:func:`pus6.fmi.master.cosimulate`), and returns
the row of :func:`pus6.sweeps.table.make_row` with the metrics of ``metrics.json``
(:func:`pus6.results.run_metrics`). A run that stops early is a row with status
``unstable`` and its failure; a scenario the reader rejects is ``invalid``; any other
exception is ``error`` with its type and message. Nothing is written unless the task names
a folder for the run (``--keep-runs``).

:func:`run_points` runs the in-process points of a task that share a structure
(:func:`pus6.scenario.batch.run_structure`) as one batch (:func:`pus6.scenario.batch.simulate_batch`,
on the worker's one thread: a LocalCluster's workers are single-threaded processes, one per core, so
more threads would only compete with the other workers); each row is the one :func:`run_point` makes
(the same values; the wall time that of the point's own reading, run and metrics). The other points
(through the FMUs, in the Python loop, of a structure no other point of the task has) run one by one.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from ..fmi import cosimulate
from ..results import run_metrics, save_run
from ..scenario import Scenario
from ..scenario.batch import RunStructure, run_structure, simulate_batch
from .table import make_row

__all__ = ["Engine", "PointTask", "run_point", "run_points", "worker_name"]


@dataclasses.dataclass(frozen=True)
class Engine:
    """How a point is simulated.

    Attributes
    ----------
    fmu : {None, "python", "native"}
        None: in-process; else through the pythonfmu or native FMUs in ``fmu_dir``.
    fmu_dir : str
        Folder with the three FMUs (``--fmu``), as seen by the workers.
    """

    fmu: str | None = None
    fmu_dir: str = ""

    @property
    def name(self) -> str:
        """``in-process``, ``fmu-python`` or ``fmu-native`` (part of each point's hash)."""
        return "in-process" if self.fmu is None else f"fmu-{self.fmu}"


@dataclasses.dataclass(frozen=True)
class PointTask:
    """Everything a worker needs for one point (plain data: it travels to the worker).

    Attributes
    ----------
    index : int
        Point number.
    values : dict
        Axis values by key.
    point_hash : str
    scenario_toml : str
        The resolved scenario (self-contained TOML).
    seed : int or None
    engine : Engine
    keep_dir : str
        Folder for the run's results folder; ``""``: write nothing.
    """

    index: int
    values: dict[str, Any]
    point_hash: str
    scenario_toml: str
    seed: int | None
    engine: Engine
    keep_dir: str = ""


def worker_name() -> str:
    """The address of the dask worker running the caller, ``"local"`` outside a worker."""
    try:
        from distributed import get_worker  # distributed: only inside a dask worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "local"


def _simulate(scenario: Any, engine: Engine) -> Any:
    if engine.fmu is None:
        return scenario.run()
    return cosimulate(scenario, fmu_dir=engine.fmu_dir)


def run_point(task: PointTask) -> dict[str, Any]:
    """Simulate one point and return its row (module docstring); never raises an Exception."""
    started = time.perf_counter()
    return _run_read(task, _read(task, started), started)


def _run_read(task: PointTask, scenario: Scenario | dict[str, Any], started: float) -> dict[str, Any]:
    """The row of a point whose scenario :func:`_read` gave (its row already if it could not be read),
    timed from ``started`` (s, ``time.perf_counter``)."""
    if isinstance(scenario, dict):
        return scenario
    try:
        result = _simulate(scenario, task.engine)
    except Exception as exc:  # noqa: BLE001 - a failed run is a row, never the end of the sweep
        return _failed_row(task, exc, started)
    return _row(task, scenario, result, started)


def _read(task: PointTask, started: float) -> Scenario | dict[str, Any]:
    """The point's scenario, or its row if it cannot be read."""
    try:
        return Scenario.from_text(task.scenario_toml, source=f"sweep point {task.index}")
    except Exception as exc:  # noqa: BLE001 - a failed run is a row, never the end of the sweep
        return _failed_row(task, exc, started)


def _fields(task: PointTask) -> dict[str, Any]:
    """The columns of a point's row that name it."""
    return {"values": task.values, "point": task.index, "point_hash": task.point_hash, "worker": worker_name(),
            "seed": task.seed}


def _failed_row(task: PointTask, exc: Exception, started: float) -> dict[str, Any]:
    """The row of a point whose scenario the reader rejects (``invalid``) or that raised (``error``)."""
    if isinstance(exc, ScenarioError):
        return make_row(**_fields(task), status="invalid", stop_reason=str(exc), wall_time=time.perf_counter() - started)
    return make_row(**_fields(task), status="error", stop_reason=f"{type(exc).__name__}: {exc}",
                    wall_time=time.perf_counter() - started)


def _row(task: PointTask, scenario: Scenario, result: Any, started: float) -> dict[str, Any]:
    """The row of a point that ran (its metrics; its results folder written if the task names one)."""
    try:
        if task.keep_dir:
            metrics = save_run(Path(task.keep_dir), scenario, result, with_plots=False)
        else:
            metrics = run_metrics(scenario, result)
    except Exception as exc:  # noqa: BLE001 - a failed run is a row, never the end of the sweep
        return _failed_row(task, exc, started)
    status = "ok" if metrics["stable"] else "unstable"
    return make_row(**_fields(task), status=status, stop_reason=metrics["failure"],
                    wall_time=time.perf_counter() - started, metrics=metrics)


def _stop_is_set(event_name: str) -> bool:
    """True if the ``distributed.Event`` named ``event_name`` is set (False without a name,
    outside a dask worker, or when the scheduler cannot be asked)."""
    if not event_name:
        return False
    try:
        from distributed import Event  # distributed: only inside a dask worker

        return bool(Event(event_name).is_set())
    except (ImportError, ValueError, RuntimeError, OSError, TimeoutError):
        return False


def run_points(tasks: Sequence[PointTask], stop_event: str = "") -> list[dict[str, Any]]:
    """The rows of ``tasks``: the in-process points of a structure that several of them share as one
    batch (at the place of the first), the others one after the other (module docstring). Before each
    point, a set ``distributed.Event`` named ``stop_event`` (the client's stop request) ends the task:
    the rows of the points run so far come back, the other points have none."""

    def stop() -> bool:
        return _stop_is_set(stop_event)

    rows: list[dict[str, Any]] = []
    for unit in _units(tasks):
        if stop():
            break
        if isinstance(unit, PointTask):
            rows.append(run_point(unit))
            continue
        if isinstance(unit, tuple):
            task, read, spent = unit
            rows.append(_run_read(task, read, time.perf_counter() - spent))
            continue
        done = _run_batch(unit, stop)
        rows.extend(done)
        if len(done) < len(unit):  # stopped within the batch
            break
    return rows


#: An in-process point read: its task, its scenario (or its row if it could not be read), the time (s)
#: the reading took.
_Read = tuple[PointTask, Scenario | dict[str, Any], float]
#: Points of one task run as one batch (each read, with its scenario).
_Batch = list[tuple[PointTask, Scenario, float]]


def _units(tasks: Sequence[PointTask]) -> list[PointTask | _Read | _Batch]:
    """``tasks`` in their order: the in-process points of a structure that several share gathered into one
    batch at the place of the first of them, the other in-process points as read (never read again), the
    points through the FMUs as they are."""
    batches: dict[RunStructure, _Batch] = {}
    order: list[PointTask | _Read | RunStructure] = []
    for task in tasks:
        if task.engine.fmu is not None:
            order.append(task)
            continue
        started = time.perf_counter()
        read = _read(task, started)
        structure = _structure(read) if isinstance(read, Scenario) else None
        if structure is None:
            order.append((task, read, time.perf_counter() - started))
            continue
        if structure not in batches:
            batches[structure] = []
            order.append(structure)
        batches[structure].append((task, read, time.perf_counter() - started))
    units: list[PointTask | _Read | _Batch] = []
    for unit in order:
        if isinstance(unit, RunStructure):
            batch = batches[unit]
            units.append(batch if len(batch) > 1 else batch[0])
        else:
            units.append(unit)
    return units


def _structure(scenario: Scenario) -> RunStructure | None:
    """The scenario's :class:`~pus6.scenario.batch.RunStructure`; None for one that runs in the Python loop or
    cannot be set up (:func:`run_point` then runs it and reports what it raises)."""
    try:
        return run_structure(scenario)
    except Exception:  # noqa: BLE001 - run one by one: run_point turns the error into the point's row
        return None


def _run_batch(batch: _Batch, stop: Callable[[], bool]) -> list[dict[str, Any]]:
    """The rows of a batch (:func:`pus6.scenario.batch.simulate_batch` on one thread) up to a stop request."""
    outcomes = simulate_batch([scenario for _, scenario, _ in batch], threads=1, stop=stop, return_exceptions=True)
    rows = []
    for (task, scenario, spent), outcome in zip(batch, outcomes):
        if outcome is None:  # not started: stopped
            break
        if isinstance(outcome, Exception):
            rows.append(_failed_row(task, outcome, time.perf_counter() - spent))
        else:
            rows.append(_row(task, scenario, outcome, time.perf_counter() - spent - (outcome.wall_time_s or 0.0)))
    return rows
