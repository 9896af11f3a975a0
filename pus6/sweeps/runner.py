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
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import ScenarioError
from ..fmi import cosimulate
from ..results import run_metrics, save_run
from ..scenario import Scenario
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
    row = dict(values=task.values, point=task.index, point_hash=task.point_hash, worker=worker_name(),
               seed=task.seed)
    try:
        scenario = Scenario.from_text(task.scenario_toml, source=f"sweep point {task.index}")
        result = _simulate(scenario, task.engine)
        if task.keep_dir:
            metrics = save_run(Path(task.keep_dir), scenario, result, with_plots=False)
        else:
            metrics = run_metrics(scenario, result)
    except ScenarioError as exc:
        return make_row(**row, status="invalid", stop_reason=str(exc), wall_time=time.perf_counter() - started)
    except Exception as exc:  # noqa: BLE001 - a failed run is a row, never the end of the sweep
        reason = f"{type(exc).__name__}: {exc}"
        return make_row(**row, status="error", stop_reason=reason, wall_time=time.perf_counter() - started)
    status = "ok" if metrics["stable"] else "unstable"
    return make_row(**row, status=status, stop_reason=metrics["failure"], wall_time=time.perf_counter() - started,
                    metrics=metrics)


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
    """The rows of ``tasks`` simulated one after the other (:func:`run_point`); before each
    point, a set ``distributed.Event`` named ``stop_event`` (the client's stop request) ends
    the batch: the rows of the points run so far come back, the other points have none."""
    rows = []
    for task in tasks:
        if _stop_is_set(stop_event):
            break
        rows.append(run_point(task))
    return rows
