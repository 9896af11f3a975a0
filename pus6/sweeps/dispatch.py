"""Sending a sweep's points to a dask cluster in batches and bringing their rows back.

Each dask task costs the client (whose process also hosts a LocalCluster's scheduler) about
4 ms of CPU and the worker about 2 ms, whatever the point costs: for short points on a small
machine that overhead takes cores from the runs. :func:`run_tasks` therefore sends points in
batches (:func:`pus6.sweeps.runner.run_points`) sized to about :data:`BATCH_SECONDS` of
work each, from the median wall time of the last rows received: the first tasks are single
points, points of a second or more always go alone, and the batches shrink towards the end
of the sweep so that the workers finish together (:func:`batch_size`).

At most :data:`IN_FLIGHT_PER_THREAD` tasks per worker thread are outstanding. Each row is
journalled the moment its task completes (``distributed.as_completed``). A stop request
sets a ``distributed.Event`` that every task looks at before each of its points, so no task
starts another point. When points are short (typically under half of :data:`STOP_GRACE`),
the client then waits up to :data:`STOP_GRACE` for the tasks to return the points they
finished or were on, and records them: no finished run is lost. Longer points are cancelled
at once, as the runs in progress then are (they have no row; ``--resume`` runs them). A task
that fails (a worker that died, a task that could not be unpickled) gives each of its points
a row with status ``error``.
"""

from __future__ import annotations

import collections
import contextlib
import itertools
import statistics
import uuid
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from .runner import PointTask, run_points
from .table import make_row

__all__ = ["run_tasks", "batch_size", "BATCH_SECONDS", "MAX_BATCH", "IN_FLIGHT_PER_THREAD", "STOP_GRACE"]

#: Target wall time (s) of the points of one task.
BATCH_SECONDS = 1.0
#: Most points in one task.
MAX_BATCH = 16
#: Outstanding tasks per worker thread.
IN_FLIGHT_PER_THREAD = 4
#: Longest time (s) between two checks for a stop request while the client waits for rows.
POLL_INTERVAL = 0.1
#: Rows whose median wall time sizes the batches.
CLOCK_ROWS = 16
#: Longest wait (s) after a stop request for the batches to return the points they finished
#: (with the cluster's shutdown, a stop then takes at most about 5 s).
STOP_GRACE = 3.0


def batch_size(point_s: float | None, remaining: int, threads: int) -> int:
    """Points for the next task: about :data:`BATCH_SECONDS` of work at ``point_s`` (s per
    point; None before the first row: 1), at most :data:`MAX_BATCH`, and at most a fourth of
    the ``remaining`` points per worker thread (so the last tasks are small)."""
    if point_s is None or remaining <= 1:
        return 1
    by_time = int(BATCH_SECONDS / max(point_s, 1e-6))
    by_balance = remaining // (4 * max(threads, 1))
    return max(1, min(by_time, by_balance, MAX_BATCH))


class _PointClock:
    """Typical wall time (s) of a point: the median of the last :data:`CLOCK_ROWS` rows that
    came back (a worker's first point, which loads the compiled kernels, does not count for
    long)."""

    def __init__(self) -> None:
        self.recent: collections.deque[float] = collections.deque(maxlen=CLOCK_ROWS)

    def add(self, row: dict[str, Any]) -> None:
        seconds = row.get("point_wall_time_s")
        if isinstance(seconds, (int, float)):
            self.recent.append(float(seconds))

    @property
    def typical(self) -> float | None:
        return statistics.median(self.recent) if self.recent else None


def _failed_task_rows(batch: Sequence[PointTask], future: Any) -> list[dict[str, Any]]:
    try:
        exc = future.exception()
        reason = f"{type(exc).__name__}: {exc}"
    except Exception as problem:  # noqa: BLE001 - the reason itself could not be fetched
        reason = f"the task failed and its error could not be fetched: {problem}"
    return [make_row(task.values, task.index, task.point_hash, "error", reason, seed=task.seed) for task in batch]


def run_tasks(
    client: Any,
    tasks: Sequence[PointTask],
    threads: int,
    record: Callable[[dict[str, Any]], None],
    stop: Callable[[], bool] | None = None,
) -> bool:
    """Run ``tasks`` on the cluster of ``client`` (``threads`` worker threads) and ``record``
    each row as it arrives (module docstring); True if ``stop`` ended it early."""
    from distributed import Event, as_completed, wait  # distributed: loaded only by sweeps

    stop_event = Event(f"pus6-sweep-stop-{uuid.uuid4().hex}", client=client)
    pending: Iterator[PointTask] = iter(tasks)
    left = len(tasks)
    clock = _PointClock()
    by_future: dict[Any, tuple[PointTask, ...]] = {}
    finished = as_completed()

    def submit(count: int) -> None:
        nonlocal left
        for _ in range(max(count, 0)):
            batch = tuple(itertools.islice(pending, batch_size(clock.typical, left, threads)))
            if not batch:
                return
            left -= len(batch)
            first = batch[0]
            key = f"pus6-points-{first.index}-{first.point_hash}"
            future = client.submit(run_points, batch, stop_event.name, key=key, pure=False)
            by_future[future] = batch
            finished.add(future)

    def collect(done: list[Any]) -> None:
        for future in done:
            batch = by_future.pop(future)
            rows = future.result() if future.status == "finished" else _failed_task_rows(batch, future)
            for row in rows:
                clock.add(row)
                record(row)

    window = IN_FLIGHT_PER_THREAD * max(threads, 1)
    if stop is not None and stop():  # asked while the cluster started: nothing to wait for
        return True
    try:
        submit(window)
        while by_future:
            if stop is not None and stop():
                _stop(client, stop_event, by_future, clock.typical, collect)
                return True
            done = finished.next_batch(block=False)
            if not done:
                try:  # wakes as soon as a task finishes, at the latest after POLL_INTERVAL to look at `stop`
                    wait(list(by_future), timeout=POLL_INTERVAL, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    pass
                continue
            collect(done)
            submit(window - len(by_future))
        return False
    finally:
        with contextlib.suppress(OSError, TimeoutError):  # a scheduler that is gone has forgotten it
            stop_event.clear()  # the scheduler forgets the event


def _stop(client: Any, stop_event: Any, by_future: dict[Any, tuple[PointTask, ...]], point_s: float | None,
          collect: Callable[[list[Any]], None]) -> None:
    """Set the stop event; if points take less than half of :data:`STOP_GRACE`, wait that
    long for the tasks to return the points they finished (or are on) and record those rows;
    cancel what is left."""
    from distributed import wait  # distributed: loaded only by sweeps

    stop_event.set()
    if point_s is not None and 2 * point_s < STOP_GRACE:
        try:
            wait(list(by_future), timeout=STOP_GRACE)
        except TimeoutError:
            pass
    collect([future for future in by_future if future.status in ("finished", "error")])
    client.cancel(list(by_future))
