"""Benchmark of the batch integrator: µs per state per 1-ms step, batch against single calls.

Run with ``python benchmarks/bench_batch.py``. For N = 1, 10, 100, 1,000 and 10,000 random states
of the paper's mechanism near home it times :meth:`pus6.Mechanism.integrate_held_batch` advancing
all of them by one 1-ms RK4 step per call (as a model-predictive or Monte Carlo loop calls it),
and by ten 1-ms steps per call (``duration`` = 10 ms, ``substeps`` = 10), on numba's threads (all
cores) and on one thread, against N single :meth:`pus6.Mechanism.integrate_held` calls and against
the same batch kernel taking numba's RK4 steps instead of the generated C's (address 0). It prints
PASS/MISS for the target of issue 26: at most 2 µs per state per 1-ms step at N = 1,000. Each
figure is the best of several repeats (the machine is shared).

``--part sessions`` (or ``both``, the default) times the closed loop over a batch of scenarios
(:func:`pus6.scenario.batch.simulate_batch`): ``--sessions`` variants of gait-td-7y cut to
``--duration`` s (payload mass and encoder-noise seed varied), one by one (:meth:`Scenario.run` each)
against batched on one and on two threads, alternately ``--pairs`` times, side by side in one run: sessions
per second, the real-time factor per core used (simulated seconds / wall seconds / threads) and per second of
the process's CPU time (below the one per core when other work takes the cores). It also
prints the share of a session's wall time outside the compiled loop's calls (``run_samples``): the most
that advancing all N sessions in one compiled call per chunk could save on one core.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable
from datetime import date

import numba
import numpy as np

from pus6 import Mechanism
from pus6.model import dynamics
from pus6.model.mechanism import EULER_TOLERANCE, TRANSMISSION_TOLERANCE
from pus6.scenario import Scenario, load_scenario
from pus6.scenario.batch import simulate_batch
from pus6.sim.compiled import runner
from pus6.sweeps.spec import apply_values

#: Batch sizes of the table.
SIZES = (1, 10, 100, 1_000, 10_000)
#: Target of issue 26 (µs per state per 1-ms step) and the batch size it is stated at.
TARGET_US, TARGET_N = 2.0, 1_000
#: One sample period (s).
STEP = 1e-3


def best_seconds(func: Callable[[], object], repeats: int) -> float:
    """Best wall time (s) of one call of ``func`` over ``repeats`` (after a warm-up call)."""
    func()
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - start)
    return best


def random_states(mech: Mechanism, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` poses near home (m, rad), rates (m/s, rad/s) and the forces that hold them (N)."""
    rng = np.random.default_rng(seed)
    xs = mech.params.home_pose + rng.uniform(-1, 1, (n, 6)) * np.array([0.02, 0.02, 0.02, 0.15, 0.15, 0.15])
    x_dots = rng.uniform(-0.2, 0.2, (n, 6))
    return xs, x_dots, mech.inverse_dynamics_batch(xs, np.zeros((n, 6)), np.zeros((n, 6)))


def per_state_step(mech: Mechanism, n: int, steps: int, threads: int, repeats: int) -> float:
    """µs per state per 1-ms step of one batch call over ``n`` states and ``steps`` steps."""
    xs, x_dots, taus = random_states(mech, n)
    numba.set_num_threads(threads)
    try:
        seconds = best_seconds(lambda: mech.integrate_held_batch(xs, x_dots, taus, None, steps * STEP, steps), repeats)
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return seconds / (n * steps) * 1e6


def numba_steps(mech: Mechanism, n: int, threads: int, repeats: int) -> float:
    """µs per state per 1-ms step of the batch kernel with numba's RK4 steps (one step per call)."""
    xs, x_dots, taus = random_states(mech, n)
    data = mech.kernel_data()
    wrenches = np.zeros((n, 6))
    numba.set_num_threads(threads)
    try:
        seconds = best_seconds(lambda: dynamics.integrate_held_batch(
            xs, x_dots, taus, wrenches, data.packed, data.exact, data.scale, STEP, 1, TRANSMISSION_TOLERANCE,
            EULER_TOLERANCE, 0, threads), repeats)
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return seconds / n * 1e6


def single_call(mech: Mechanism, n: int, repeats: int) -> float:
    """µs per :meth:`Mechanism.integrate_held` call (one 1-ms step), over ``n`` states."""
    xs, x_dots, taus = random_states(mech, n)

    def run() -> None:
        for k in range(n):
            mech.integrate_held(xs[k], x_dots[k], taus[k], None, STEP, 1)

    return best_seconds(run, repeats) / n * 1e6


def session_variants(count: int, duration: float) -> list[Scenario]:
    """``count`` gait-td-7y variants of ``duration`` s: payload 8-12 kg, encoder noise 1 um with seeds 0..count-1."""
    base = load_scenario("gait-td-7y").with_overrides(duration=duration)
    return [apply_values(base, {"payload.mass": 8.0 + 4.0 * n / max(1, count - 1), "sensing.noise_std": 1e-6,
                                "sensing.seed": n}) for n in range(count)]


def compiled_share(scenario: Scenario) -> float:
    """The fraction of one session's wall time inside the compiled loop's calls (``run_samples``)."""
    plain = runner.TypedCall
    spent = [0.0]

    class Timed(plain):
        def __call__(self, *args):
            start = time.perf_counter()
            try:
                return super().__call__(*args)
            finally:
                spent[0] += time.perf_counter() - start

    runner.TypedCall = Timed
    try:
        start = time.perf_counter()
        scenario.run()
        total = time.perf_counter() - start
    finally:
        runner.TypedCall = plain
    return spent[0] / total


def sessions(count: int, duration: float, pairs: int) -> None:
    """Print sessions per second one by one and batched (1 and 2 threads), alternately ``pairs`` times."""
    scenarios = session_variants(count, duration)
    simulate_batch(scenarios[:2], threads=2)  # compiled and cached before any timing
    ways = {"one by one": (lambda: [scenario.run() for scenario in scenarios], 1),
            "batch, 1 thread": (lambda: simulate_batch(scenarios, threads=1), 1),
            "batch, 2 threads": (lambda: simulate_batch(scenarios, threads=2), 2)}
    walls: dict[str, list[float]] = {name: [] for name in ways}
    cpus: dict[str, list[float]] = {name: [] for name in ways}
    print(f"\n{count} gait-td-7y sessions of {duration:g} s (payload 8-12 kg, noise seeds), {pairs} rounds:")
    for round_ in range(pairs):
        for name, (run, _) in ways.items():
            start, cpu = time.perf_counter(), time.process_time()
            run()
            walls[name].append(time.perf_counter() - start)
            cpus[name].append(time.process_time() - cpu)
            print(f"  round {round_ + 1}: {name:>17}: {walls[name][-1]:6.2f} s wall, {cpus[name][-1]:6.2f} s CPU "
                  f"(load {os.getloadavg()[0]:.1f})")
    print(f"{'':>17} | {'median wall s':>13} | {'sessions/s':>10} | {'RTF per core':>12} | {'RTF per CPU s':>13} | "
          "vs one by one")
    single = statistics.median(walls["one by one"])
    for name, (_, threads) in ways.items():
        wall, cpu = statistics.median(walls[name]), statistics.median(cpus[name])
        print(f"{name:>17} | {wall:>13.2f} | {count / wall:>10.2f} | {count * duration / wall / threads:>12.1f} | "
              f"{count * duration / cpu:>13.1f} | {single / wall:.2f}x")
    share = compiled_share(scenarios[0])
    print(f"one session: {100 * share:.1f} % of its wall time in run_samples, {100 * (1 - share):.1f} % outside "
          f"(load {os.getloadavg()[0]:.1f})")


def main(argv: list[str] | None = None) -> None:
    """Print the tables (and the verdict on the integrator's target)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="repeats per figure; the best is kept (default 5)")
    parser.add_argument("--part", choices=("integrator", "sessions", "both"), default="both")
    parser.add_argument("--sessions", type=int, default=32, help="gait-td-7y sessions of the batch (default 32)")
    parser.add_argument("--duration", type=float, default=10.0, help="s per session (default 10)")
    parser.add_argument("--pairs", type=int, default=2, help="rounds of the three ways (default 2)")
    args = parser.parse_args(argv)
    threads = numba.config.NUMBA_NUM_THREADS
    print(f"{date.today()}, {platform.machine()}, {os.cpu_count()} CPUs, numba {numba.__version__}, "
          f"{threads} numba threads, load {os.getloadavg()[0]:.1f}")
    if args.part != "sessions":
        integrator(args.repeats, threads)
    if args.part != "integrator":
        sessions(args.sessions, args.duration, args.pairs)


def integrator(repeats: int, threads: int) -> None:
    """Print the integrator's table and the verdict on the target."""
    mech = Mechanism.paper()
    print("µs per state per 1-ms step (paper mechanism, RK4, best of repeats)")
    head = ["N", "single calls", f"batch, 1 step/call, {threads} thr", "batch, 1 step/call, 1 thr",
            f"batch, 10 steps/call, {threads} thr", f"numba steps, 1 step/call, {threads} thr"]
    print(" | ".join(f"{h:>28}" if i else f"{h:>6}" for i, h in enumerate(head)))
    at_target = np.nan
    for n in SIZES:
        single = single_call(mech, min(n, 1_000), repeats)
        row = [per_state_step(mech, n, 1, threads, repeats), per_state_step(mech, n, 1, 1, repeats),
               per_state_step(mech, n, 10, threads, repeats), numba_steps(mech, n, threads, repeats)]
        if n == TARGET_N:
            at_target = row[0]
        print(f"{n:>6} | {single:>28.2f} | " + " | ".join(f"{v:>28.2f}" for v in row))
    verdict = "PASS" if at_target <= TARGET_US else "MISS"
    print(f"target: integrate_held_batch <= {TARGET_US:g} µs per state per 1-ms step at N = {TARGET_N:,}: "
          f"{at_target:.2f} µs -> {verdict}")


if __name__ == "__main__":
    main()
