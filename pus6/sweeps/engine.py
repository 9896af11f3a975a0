"""Running a sweep on dask.distributed: points out to the workers, rows back into the table.

:func:`run_sweep` resolves every point in the client (:func:`pus6.sweeps.points.resolve`,
2-4 ms each; a stop request is seen between two), records the invalid ones as rows at once,
skips the points already in the table with ``resume`` (but not those whose row is ``error``:
the engine failed, they run again), and sends the rest to the cluster
(:func:`pus6.sweeps.dispatch.run_tasks`: short points in batches, at most a few tasks per
worker thread outstanding, so a stop request ends the sweep quickly and a cluster's memory
holds few tasks). Each row is journalled the moment its task completes, so killing the client
loses no run whose row has come back. A task that fails (a worker that died, a task that could
not be unpickled) gives its points rows with status ``error``.

The cluster (:mod:`pus6.sweeps.cluster`) is a :class:`distributed.LocalCluster` of worker
processes (one thread each: pythonfmu FMUs share one interpreter per process) unless the
address of a running scheduler is given; its workers must import the same pus6 and see the
same files (scenario inputs, FMUs, ``--keep-runs`` folder).
"""

from __future__ import annotations

import collections
import dataclasses
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..errors import InputError, ScenarioError
from .cluster import DEFAULT_DASHBOARD, dask_client
from .dispatch import run_tasks
from .points import ResolvedPoint, expand, resolved_points
from .runner import Engine, PointTask
from .spec import SweepSpec
from .table import STATUSES, ResultsTable, make_row

__all__ = ["run_sweep", "SweepOutcome", "RUNS_FOLDER"]

#: Subfolder of the kept results folders (``--keep-runs``): ``runs/<point hash>/``.
RUNS_FOLDER = "runs"

#: Called with (rows finished in this session, of which failed, rows to run in this session).
Progress = Callable[[int, int, int], None]


@dataclasses.dataclass(frozen=True)
class SweepOutcome:
    """What a sweep did.

    Attributes
    ----------
    points : int
        Points of the sweep.
    skipped : int
        Points already in the table (``resume``).
    run : int
        Rows added in this session (invalid points included).
    failed : int
        Of those, rows whose status is not ``ok``.
    interrupted : bool
        A stop request ended the sweep before every point had its row.
    seconds : float
        Wall time of the session (s), cluster start included.
    workers : int
        Worker threads of the cluster (0 when nothing was sent).
    table : ResultsTable
    """

    points: int
    skipped: int
    run: int
    failed: int
    interrupted: bool
    seconds: float
    workers: int
    table: ResultsTable

    @property
    def statuses(self) -> dict[str, int]:
        """Rows of the table by status, every one of :data:`~pus6.sweeps.table.STATUSES` (0 included)."""
        counted = collections.Counter(row["status"] for row in self.table.rows)
        return {status: counted[status] for status in STATUSES}

    @property
    def not_run(self) -> int:
        """Points without a row in the table."""
        return max(self.points - len(self.table.rows), 0)


def _tasks(spec: SweepSpec, engine: Engine, keep_runs: Path | None,
           stop: Callable[[], bool] | None = None) -> tuple[list[ResolvedPoint], list[PointTask]] | None:
    """Every resolved point, and the tasks of the valid ones; None if ``stop`` asked for a stop
    meanwhile (resolving takes 2-4 ms a point: long for a large sweep).

    Raises
    ------
    ScenarioError
        If a base scenario with the overrides is invalid, or no point is valid (a key the
        scenario rejects on every point): the first point's message, which names the key.
    """
    resolved = []
    for point in resolved_points(spec, engine.name):
        if stop is not None and stop():
            return None
        resolved.append(point)
    if all(point.error for point in resolved):
        raise ScenarioError(f"{spec.source}: no point of the sweep is a valid scenario; point 0: {resolved[0].error}")
    tasks = [
        PointTask(p.point.index, p.point.values, p.point_hash, p.scenario_toml, p.seed, engine,
                  "" if keep_runs is None else str(keep_runs / p.point_hash))
        for p in resolved if not p.error
    ]
    return resolved, tasks


def run_sweep(
    spec: SweepSpec,
    out: Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    dashboard: str | None = DEFAULT_DASHBOARD,
    resume: bool = False,
    keep_runs: bool = False,
    engine: Engine = Engine(),
    progress: Progress | None = None,
    stop: Callable[[], bool] | None = None,
    metrics: Sequence[str] = (),
) -> SweepOutcome:
    """Run every point of ``spec`` not yet in the table of folder ``out``.

    Parameters
    ----------
    spec : SweepSpec
    out : pathlib.Path
        Existing output folder (the table, and ``runs/`` with ``keep_runs``).
    scheduler : str, optional
        Address of a running dask scheduler (``tcp://host:8786``); default a LocalCluster.
    workers : int, optional
        Worker processes of the LocalCluster, at most one per CPU; default one per CPU
        (:func:`pus6.sweeps.cluster.local_cluster`).
    dashboard : str or None
        ``HOST:PORT`` of the LocalCluster's HTTP server (dashboard); None: none. Default
        :data:`~pus6.sweeps.cluster.DEFAULT_DASHBOARD` (this machine only).
    resume : bool
        Keep the rows already in ``out`` and run only the other points and those whose row is
        ``error`` (the engine failed: no result); without it the folder's table must be empty.
    keep_runs : bool
        Write each run's results folder to ``out/runs/<point hash>/`` (no figures).
    engine : Engine
        In-process (default) or through the FMUs.
    progress : callable, optional
        :data:`Progress`, after each row.
    stop : callable, optional
        Polled while the points are resolved and while waiting for rows; True stops
        submitting and returns after the runs in progress are recorded or cancelled
        (:mod:`pus6.sweeps.dispatch`).
    metrics : sequence of str
        Metric columns the caller reads from the ``ok`` rows as numbers: a journal line without
        them is skipped as bad (:func:`pus6.sweeps.table.row_problem`).

    Returns
    -------
    SweepOutcome
    """
    started = time.perf_counter()
    if not Path(out).is_dir():  # else the run would end on a write error that asks for room
        raise InputError(f"the sweep's output folder {out} does not exist (or is not a folder); make it first")
    table = ResultsTable(out, spec.axis_keys, metrics).load()
    if table.rows and not resume:
        raise InputError(f"{out} already holds {len(table.rows)} rows of a sweep; pass --resume to continue it")
    runs = out / RUNS_FOLDER if keep_runs else None
    done = {row["point_hash"] for row in table.rows if row["status"] != "error"}
    prepared = _tasks(spec, engine, runs, stop)
    if prepared is None:  # stopped while the points were resolved
        table.write()
        return SweepOutcome(len(expand(spec)), len(done), 0, 0, True, time.perf_counter() - started, 0, table)
    resolved, tasks = prepared
    new_invalid = [p for p in resolved if p.error and p.point_hash not in done]
    todo = [task for task in tasks if task.point_hash not in done]
    total = len(new_invalid) + len(todo)
    counts = {"run": 0, "failed": 0}

    def record(row: dict[str, Any]) -> None:
        table.append(row)
        counts["run"] += 1
        counts["failed"] += row["status"] != "ok"
        table.write(force=False)
        if progress is not None:
            progress(counts["run"], counts["failed"], total)

    for point in new_invalid:
        record(make_row(point.point.values, point.point.index, point.point_hash, "invalid", point.error,
                        seed=point.seed))
    interrupted, threads = False, 0
    if todo:
        if runs is not None:
            runs.mkdir(exist_ok=True)
        with dask_client(scheduler, workers, dashboard) as client:
            threads = sum(client.nthreads().values()) or 1
            interrupted = run_tasks(client, todo, threads, record, stop)
    table.write()
    return SweepOutcome(len(resolved), len(resolved) - total, counts["run"], counts["failed"], interrupted,
                        time.perf_counter() - started, threads, table)
