"""Benchmark of ``pus6 sweep`` (pus6/sweeps): a Monte Carlo sweep of paper case 1 on a LocalCluster.

Run with ``python benchmarks/bench_sweep.py [--runs 200] [--duration 10] [--scaling-runs 48]``.

1. ``--runs`` points of paper case 1 cut to ``--duration`` s (the mass error ``eps_M`` drawn
   uniformly in [-0.3, 0.3]) on a LocalCluster of one worker process per CPU: the wall time
   of :func:`pus6.sweeps.engine.run_sweep` including the cluster's start, as ``pus6 sweep``
   spends it (issue 11 target: 200 runs of 10 s in <= 2 min on the 2-core machine).
2. Throughput with 2 workers against 1 worker: ``--scaling-runs`` points on an already started
   and warmed cluster of each size (so start-up is not counted), runs per second and their
   ratio (target >= 1.8x).

Also printed: the mean wall time of one point on its worker and the real-time factor of the
simulation inside it. On a shared machine the numbers are pessimistic.
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import tempfile
import time
from pathlib import Path

from pus6.sweeps.engine import run_sweep
from pus6.sweeps.spec import sweep_from_text


def sweep_text(runs: int, duration: float, seed: int) -> str:
    return f"""
name = "bench"
scenario = "paper-case1"
[overrides]
duration = {duration!r}
[[axis]]
key = "model_error.eps_M"
distribution = "uniform"
low = -0.3
high = 0.3
samples = {runs}
seed = {seed}
"""


def timed_sweep(text: str, **options) -> tuple[float, list[dict]]:
    """Wall time (s) of one sweep into a fresh folder and its rows."""
    with tempfile.TemporaryDirectory(prefix="pus6-bench-sweep-") as folder:
        started = time.perf_counter()
        outcome = run_sweep(sweep_from_text(text), Path(folder), **options)
        seconds = time.perf_counter() - started
        return seconds, outcome.table.rows


def _warm_up() -> None:
    """Load pus6 and its compiled kernels in this (worker) process: one short compiled run."""
    from pus6.scenario import load_scenario

    load_scenario("paper-case1").run(duration=0.05)


def throughput(workers: int, runs: int, duration: float) -> tuple[float, float]:
    """Runs per second and wall time on a started, warmed LocalCluster of ``workers`` processes."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster:
        with Client(cluster) as client:
            client.run(_warm_up)  # on every worker: a sweep's tasks may all land on the first one
        timed_sweep(sweep_text(2 * workers, 0.05, seed=99), scheduler=cluster.scheduler_address)  # and the sweep path
        seconds, rows = timed_sweep(sweep_text(runs, duration, seed=2), scheduler=cluster.scheduler_address)
    assert all(row["status"] == "ok" for row in rows), "a benchmark run failed"
    return runs / seconds, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200, help="points of the full sweep (default 200)")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per point (default 10)")
    parser.add_argument("--scaling-runs", type=int, default=48, help="points per 1-/2-worker measurement (default 48)")
    args = parser.parse_args()
    cpus = os.cpu_count() or 1
    print(f"load average before: {os.getloadavg()[0]:.1f} on {cpus} CPUs (numbers are pessimistic above ~0.5 per CPU)")

    seconds, rows = timed_sweep(sweep_text(args.runs, args.duration, seed=1), workers=cpus)
    ok = sum(row["status"] == "ok" for row in rows)
    point = statistics.mean(row["point_wall_time_s"] for row in rows)
    print(f"full sweep: {args.runs} runs of {args.duration:g} s (paper-case1, eps_M ~ U[-0.3, 0.3]) on a LocalCluster "
          f"of {cpus} workers: {seconds:.1f} s wall incl. cluster start ({ok} ok), target <= 120 s for 200 x 10 s")
    print(f"  per point on its worker: {point:.2f} s mean, real-time factor {args.duration / point:.1f}x")

    one, one_s = throughput(1, args.scaling_runs, args.duration)
    two, two_s = throughput(2, args.scaling_runs, args.duration)
    print(f"throughput ({args.scaling_runs} runs of {args.duration:g} s, warmed cluster): 1 worker {one:.3f} runs/s "
          f"({one_s:.1f} s), 2 workers {two:.3f} runs/s ({two_s:.1f} s): ratio {two / one:.2f}x (target >= 1.8x)")
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
