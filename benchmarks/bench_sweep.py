"""Benchmark of ``pus6 sweep`` (pus6/sweeps): a Monte Carlo sweep of paper case 1 on a LocalCluster.

Run with ``python benchmarks/bench_sweep.py [--runs 200] [--duration 10] [--scaling-runs 96] [--pairs 3]
[--short-runs 192]``.

1. ``--runs`` points of paper case 1 cut to ``--duration`` s (the mass error ``eps_M`` drawn
   uniformly in [-0.3, 0.3]) on a LocalCluster of one worker process per CPU: the wall time
   of :func:`pus6.sweeps.engine.run_sweep` including the cluster's start, as ``pus6 sweep``
   spends it (issue 11 target: 200 runs of 10 s in <= 2 min on the 2-core machine).
2. Throughput with 2 workers against 1 worker: ``--scaling-runs`` points on an already started
   and warmed cluster of each size (so start-up is not counted), runs per second and their
   ratio (target >= 1.8x). On a shared virtual machine one such pair moves by +-10 % from
   minute to minute, so ``--pairs`` pairs are measured alternately (1, 2, 1, 2, ...) and
   their median ratio is the result; every pair is printed.
3. Batches against single-point tasks (:mod:`pus6.sweeps.dispatch`): ``--short-runs`` points
   of 0.01 s on a warmed 2-worker cluster, sent in batches and then one point per task
   (``MAX_BATCH = 1``), alternately twice: runs per second and the client's CPU time per
   point (its process also hosts the LocalCluster's scheduler).

Also printed: the mean wall time of one point on its worker and the real-time factor of the
simulation inside it. On a shared machine the numbers are pessimistic.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from pus6.sweeps import dispatch
from pus6.sweeps.cluster import local_cluster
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


@contextlib.contextmanager
def warmed_cluster(workers: int) -> Iterator[str]:
    """The scheduler address of a started LocalCluster of ``workers`` processes (as ``pus6
    sweep`` starts it) whose workers have run pus6's compiled kernels and a small sweep."""
    from distributed import Client

    with local_cluster(workers) as cluster:
        with Client(cluster) as client:
            client.run(_warm_up)  # on every worker: a sweep's tasks may all land on the first one
        timed_sweep(sweep_text(2 * workers, 0.05, seed=99), scheduler=cluster.scheduler_address)  # and the sweep path
        yield cluster.scheduler_address


def throughput(workers: int, runs: int, duration: float) -> tuple[float, float]:
    """Runs per second and wall time on a started, warmed LocalCluster of ``workers`` processes."""
    with warmed_cluster(workers) as address:
        seconds, rows = timed_sweep(sweep_text(runs, duration, seed=2), scheduler=address)
    assert all(row["status"] == "ok" for row in rows), "a benchmark run failed"
    return runs / seconds, seconds


def batches_against_single_points(runs: int) -> None:
    """Print runs per second and client CPU per point of ``runs`` 0.01-s points on 2 workers,
    in batches and one point per task, alternately twice."""
    batch_limit = dispatch.MAX_BATCH
    results: dict[str, list[tuple[float, float]]] = {"batches": [], "single points": []}
    with warmed_cluster(2) as address:
        for name in [*results] * 2:
            dispatch.MAX_BATCH = batch_limit if name == "batches" else 1
            cpu = time.process_time()
            seconds, _ = timed_sweep(sweep_text(runs, 0.01, seed=3), scheduler=address)
            results[name].append((runs / seconds, (time.process_time() - cpu) / runs * 1e3))
    dispatch.MAX_BATCH = batch_limit
    for name, values in results.items():
        measured = (f"{rate:.1f} runs/s (client {cpu:.1f} ms CPU/point)" for rate, cpu in values)
        print(f"  {name:>13}: " + ", ".join(measured))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200, help="points of the full sweep (default 200)")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per point (default 10)")
    parser.add_argument("--scaling-runs", type=int, default=96, help="points per 1-/2-worker measurement (default 96)")
    parser.add_argument("--pairs", type=int, default=3, help="1-/2-worker measurement pairs, alternating (default 3)")
    parser.add_argument("--short-runs", type=int, default=192,
                        help="0.01-s points per batches / single-point measurement (default 192; 0: skip)")
    args = parser.parse_args()
    cpus = os.cpu_count() or 1
    print(f"load average before: {os.getloadavg()[0]:.1f} on {cpus} CPUs (numbers are pessimistic above ~0.5 per CPU)")

    seconds, rows = timed_sweep(sweep_text(args.runs, args.duration, seed=1), workers=cpus)
    ok = sum(row["status"] == "ok" for row in rows)
    point = statistics.mean(row["point_wall_time_s"] for row in rows)
    print(f"full sweep: {args.runs} runs of {args.duration:g} s (paper-case1, eps_M ~ U[-0.3, 0.3]) on a LocalCluster "
          f"of {cpus} workers: {seconds:.1f} s wall incl. cluster start ({ok} ok), target <= 120 s for 200 x 10 s")
    print(f"  per point on its worker: {point:.2f} s mean, real-time factor {args.duration / point:.1f}x")

    print(f"throughput ({args.scaling_runs} runs of {args.duration:g} s, warmed cluster, "
          f"{args.pairs} pairs alternating):")
    ratios = []
    for pair in range(args.pairs):
        one, one_s = throughput(1, args.scaling_runs, args.duration)
        two, two_s = throughput(2, args.scaling_runs, args.duration)
        ratios.append(two / one)
        print(f"  pair {pair + 1}: 1 worker {one:.3f} runs/s ({one_s:.1f} s), "
              f"2 workers {two:.3f} runs/s ({two_s:.1f} s): ratio {two / one:.2f}x")
    print(f"  ratio: median {statistics.median(ratios):.2f}x (min {min(ratios):.2f}x, max {max(ratios):.2f}x), "
          f"target >= 1.8x")
    if args.short_runs:
        print(f"short points ({args.short_runs} runs of 0.01 s, 2 warmed workers), alternating:")
        batches_against_single_points(args.short_runs)
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
