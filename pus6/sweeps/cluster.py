"""The dask cluster of a sweep: a LocalCluster sized to the machine, or a running scheduler.

:func:`local_cluster` starts a :class:`distributed.LocalCluster` of single-threaded worker
processes (pythonfmu FMUs share one interpreter per process): at most one per CPU
(:func:`worker_count`; more only compete for the cores and the memory), each with a memory
limit of the machine's memory over the workers (dask stops a worker beyond it instead of
letting the machine swap), their log messages below CRITICAL silenced (a scheduler that
closes before a worker's last heartbeat; a failed point's row says what failed). Everything
it serves listens on 127.0.0.1 only: the scheduler, the workers and nannies, and the
scheduler's HTTP server (the dashboard when bokeh is installed, ``/health`` and ``/metrics``
in any case) on :data:`DEFAULT_DASHBOARD`, which the caller may move or switch off
(docs/security.md). :func:`dask_client` gives a client of it, or of the scheduler at a given
address.

The worker processes ignore SIGINT: a Ctrl+C in a terminal reaches the whole process group,
and only the client acts on it (stop submitting, keep the table) while the workers finish
or are shut down. A SIGINT that arrives while the cluster starts is kept for the client
(:func:`_workers_ignore_sigint`, :class:`BlockingStopRequest`).
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import warnings
from collections.abc import Iterator
from multiprocessing import resource_tracker
from types import TracebackType
from typing import Any, Self

from ..errors import InputError
from ..sim.interrupt import STOP_SIGNALS, StopRequest

__all__ = [
    "BlockingStopRequest",
    "DEFAULT_DASHBOARD",
    "LOCAL_CLUSTER_CONFIG",
    "available_cpus",
    "dask_client",
    "local_cluster",
    "worker_count",
]

#: Address of the LocalCluster's HTTP server (dashboard): this machine only, a port the OS picks.
DEFAULT_DASHBOARD = "127.0.0.1:0"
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


def available_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the system has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0)) or 1
    return os.cpu_count() or 1


def worker_count(requested: int | None) -> tuple[int, str]:
    """The LocalCluster's worker processes for ``requested`` (None: one per CPU), and a warning
    (``""`` if none): a request beyond :func:`available_cpus` is capped to it."""
    cpus = available_cpus()
    if requested is None:
        return cpus, ""
    if requested < 1:
        raise InputError(f"the number of workers must be at least 1, got {requested}")
    if requested <= cpus:
        return requested, ""
    return cpus, (f"--workers {requested} is more than the {cpus} CPUs of this machine: starting {cpus} worker "
                  "processes (one run per core; more would only compete for the cores and the memory)")


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None,
                dashboard: str | None = DEFAULT_DASHBOARD) -> Iterator[Any]:
    """A ``distributed.Client`` of the scheduler at ``scheduler``, or of a new
    :func:`local_cluster` of ``workers`` processes with its HTTP server on ``dashboard``;
    closed at the end."""
    from distributed import Client  # distributed: loaded only by sweeps

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot connect to the dask scheduler at {scheduler}: {exc}") from None
        with client:
            yield client
        return
    with local_cluster(workers, dashboard) as cluster, Client(cluster) as client:
        yield client


@contextlib.contextmanager
def local_cluster(workers: int | None = None, dashboard: str | None = DEFAULT_DASHBOARD) -> Iterator[Any]:
    """A ``distributed.LocalCluster`` (module docstring), closed at the end.

    Parameters
    ----------
    workers : int, optional
        Worker processes, at most :func:`available_cpus` (more are capped, with a warning);
        default one per CPU.
    dashboard : str or None
        ``HOST:PORT`` of the scheduler's HTTP server (port 0: one the OS picks); None: none.
    """
    import dask  # dask: loaded only by sweeps
    from distributed import LocalCluster
    from distributed.system import MEMORY_LIMIT  # the machine's memory, or its cgroup's limit (bytes)

    count, warning = worker_count(workers)
    if warning:
        warnings.warn(warning, UserWarning, stacklevel=3)
    with dask.config.set(LOCAL_CLUSTER_CONFIG):
        with _workers_ignore_sigint():
            cluster = LocalCluster(n_workers=count, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=dashboard, memory_limit=MEMORY_LIMIT // count,
                                   silence_logs=logging.CRITICAL)
        with cluster:
            yield cluster


@contextlib.contextmanager
def _workers_ignore_sigint() -> Iterator[None]:
    """Ignore SIGINT while the worker processes start, so that they inherit the ignored signal,
    without losing one meant for the client: SIGINT is blocked in this thread meanwhile, and a
    blocked signal stays pending even while it is ignored; the previous handler gets it at the
    end. A SIGINT to the process can still be lost if a thread that does not block it exists
    (numpy's BLAS threads; :class:`BlockingStopRequest` and :mod:`pus6.__main__` start them
    blocked). Workers the nannies restart later do not inherit the ignored signal."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    # Started now, not by the cluster: starting it unblocks SIGINT in the thread that does (CPython 3.11).
    resource_tracker.ensure_running()
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    came_before = signal.SIGINT in signal.sigpending()  # setting SIG_IGN would drop it
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if came_before:
            signal.raise_signal(signal.SIGINT)  # pending again: SIGINT is still blocked
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # unblocked: a pending SIGINT is handled now


class BlockingStopRequest(StopRequest):
    """A :class:`~pus6.sim.interrupt.StopRequest` that also blocks SIGINT and SIGTERM in the main
    thread and takes them when it is polled (``stop()``).

    Threads started inside the block (by numba, the cluster) inherit the blocked signals, so a
    signal to the process is never taken by a thread that would ignore it while a LocalCluster
    starts (:func:`_workers_ignore_sigint`): it waits, pending, for the next poll. The handlers
    of :class:`StopRequest` stay installed for a signal that another thread takes.
    """

    def __init__(self) -> None:
        super().__init__()
        self._mask: set[signal.Signals] | None = None  # the mask before, while the signals are blocked

    def __enter__(self) -> Self:
        super().__enter__()
        if threading.current_thread() is threading.main_thread():
            self._mask = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        return self

    def __call__(self) -> bool:
        """True once a stop was requested (a pending signal taken now; a second one raises KeyboardInterrupt)."""
        while self._mask is not None and (taken := signal.sigtimedwait(STOP_SIGNALS, 0)) is not None:
            self._handle(taken.si_signo, None)
        return super().__call__()

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None,
                 traceback: TracebackType | None) -> None:
        if self._mask is not None:
            while (taken := signal.sigtimedwait(STOP_SIGNALS, 0)) is not None:  # the last moment's: a request
                self.request(taken.si_signo)
            signal.pthread_sigmask(signal.SIG_SETMASK, self._mask)
            self._mask = None
        super().__exit__(kind, value, traceback)
