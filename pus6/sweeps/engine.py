"""Running a sweep on dask.distributed: points out to the workers, rows back into the table.

:func:`run_sweep` resolves every point in the client (:func:`pus6.sweeps.points.resolve`,
2-4 ms each), records the invalid ones as rows at once, skips the points already in the
table with ``resume``, and sends the rest to the cluster (:func:`pus6.sweeps.dispatch.run_tasks`:
short points in batches, at most a few tasks per worker thread outstanding, so a stop request
ends the sweep quickly and a cluster's memory holds few tasks). Each row is journalled the
moment its task completes, so killing the client loses no run whose row has come back. A
task that fails (a worker that died, a task that could not be unpickled) gives its points
rows with status ``error``.

The cluster is a :class:`distributed.LocalCluster` of worker processes (one thread each:
pythonfmu FMUs share one interpreter per process) unless the address of a running scheduler
is given; its workers must import the same pus6 and see the same files (scenario inputs,
FMUs, ``--keep-runs`` folder).
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from ..errors import InputError, ScenarioError
from .dispatch import run_tasks
from .points import ResolvedPoint, resolved_points
from .runner import Engine, PointTask
from .spec import SweepSpec
from .table import ResultsTable, make_row

__all__ = ["run_sweep", "SweepOutcome", "dask_client", "local_cluster", "LOCAL_CLUSTER_CONFIG", "RUNS_FOLDER"]

#: Subfolder of the kept results folders (``--keep-runs``): ``runs/<point hash>/``.
RUNS_FOLDER = "runs"
#: dask settings of the LocalCluster that pus6 starts: its workers share the machine's cores
#: with the runs, and its scheduler and nannies the client's process, so their housekeeping is
#: cut to what a sweep needs. Off: each worker's statistical profiler of its own threads (every
#: 10 ms; the dashboard's profile page), which took 7 % of a worker's time from the runs.
#: Rarer than dask's defaults: the event-loop health tick (20 ms; it only warns about a loop
#: blocked for seconds), the CPU / memory / network sampling shown on the dashboard (0.5 s),
#: the memory checks of the workers and nannies (0.1 s; a worker over its memory limit is still
#: stopped within half a second) and the clients' refresh of the scheduler's description (2 s;
#: each worker holds a client for the stop event). With them, 96 runs of 10 s on 2 workers went
#: at 12.0 runs/s instead of 10.5-11.5, the client process using 0.66-0.70 s of CPU instead of
#: 0.85-0.90 s (benchmarks/bench_sweep.py, alternating).
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "100ms",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "500ms",
    "distributed.client.scheduler-info-interval": "10s",
}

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


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator[Any]:
    """A ``distributed.Client`` of the scheduler at ``scheduler``, or of a new
    :func:`local_cluster` of ``workers`` processes (default: the CPU count); closed at the end."""
    from distributed import Client  # distributed: loaded only by sweeps

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot connect to the dask scheduler at {scheduler}: {exc}") from None
        with client:
            yield client
        return
    with local_cluster(workers) as cluster, Client(cluster) as client:
        yield client


@contextlib.contextmanager
def local_cluster(workers: int | None = None) -> Iterator[Any]:
    """A ``distributed.LocalCluster`` of ``workers`` single-threaded worker processes (default:
    the CPU count) with :data:`LOCAL_CLUSTER_CONFIG`, which ignore Ctrl+C (the client handles
    it); closed at the end."""
    import dask  # dask: loaded only by sweeps
    from distributed import LocalCluster

    count = workers or os.cpu_count() or 1
    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        with _children_ignore_sigint():
            cluster = LocalCluster(n_workers=count, threads_per_worker=1, processes=True, dashboard_address=":0",
                                   silence_logs=logging.ERROR)
        with cluster:
            yield cluster


@contextlib.contextmanager
def _children_ignore_sigint() -> Iterator[None]:
    """Ignore SIGINT while worker processes start, so that they inherit the ignored signal:
    Ctrl+C in a terminal goes to the whole process group, and only the client should act on
    it (stop submitting, keep the table) while the workers finish or are shut down cleanly.
    A Ctrl+C during the cluster's start is therefore ignored."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _tasks(spec: SweepSpec, engine: Engine, keep_runs: Path | None) -> tuple[list[ResolvedPoint], list[PointTask]]:
    """Every resolved point, and the tasks of the valid ones.

    Raises
    ------
    ScenarioError
        If a base scenario with the overrides is invalid, or no point is valid (a key the
        scenario rejects on every point): the first point's message, which names the key.
    """
    resolved = list(resolved_points(spec, engine.name))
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
    resume: bool = False,
    keep_runs: bool = False,
    engine: Engine = Engine(),
    progress: Progress | None = None,
    stop: Callable[[], bool] | None = None,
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
        Worker processes of the LocalCluster; default the CPU count.
    resume : bool
        Keep the rows already in ``out`` and run only the other points; without it the
        folder's table must be empty.
    keep_runs : bool
        Write each run's results folder to ``out/runs/<point hash>/`` (no figures).
    engine : Engine
        In-process (default) or through the FMUs.
    progress : callable, optional
        :data:`Progress`, after each row.
    stop : callable, optional
        Polled while waiting; True stops submitting and returns after the runs in progress
        are recorded or cancelled (:mod:`pus6.sweeps.dispatch`).

    Returns
    -------
    SweepOutcome
    """
    started = time.perf_counter()
    table = ResultsTable(out, spec.axis_keys).load()
    if table.rows and not resume:
        raise InputError(f"{out} already holds {len(table.rows)} rows of a sweep; pass --resume to continue it")
    runs = out / RUNS_FOLDER if keep_runs else None
    resolved, tasks = _tasks(spec, engine, runs)
    done = table.hashes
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
        with dask_client(scheduler, workers) as client:
            threads = sum(client.nthreads().values()) or 1
            interrupted = run_tasks(client, todo, threads, record, stop)
    table.write()
    return SweepOutcome(len(resolved), len(resolved) - total, counts["run"], counts["failed"], interrupted,
                        time.perf_counter() - started, threads, table)
