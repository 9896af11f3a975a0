"""Benchmark of the safety supervisor (pus6/safety): its cost per sample and per run.

Run with ``python benchmarks/bench_supervisor.py [--duration S] [--repeats N]``. Prints, side by
side, the microseconds per call of one supervisor sample (``Supervised.supervise``: look-ahead,
slider positions and kappa at two poses, the checks) and of the wrapped digital ADE-NFTSM sample,
and the wall time and real-time factor of the same untripped run (paper case 1, 1 ms) through
the Python loop with and without the supervisor (the compiled loop does not take supervised runs;
its time is printed for reference). Best of ``--repeats`` after a warm-up that loads or compiles
the kernels. Numbers on a shared 2-core machine are noisy and pessimistic.
"""

from __future__ import annotations

import argparse
import time
import timeit

import numpy as np

from pus6.control import Reference
from pus6.safety import Supervised
from pus6.scenario import load_scenario
from pus6.sim.simulation import simulate


def best_run(plant, controller, trajectory, duration: float, repeats: int, loop: str) -> float:
    """Best wall time (s) of a sampled run over ``repeats``."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        simulate(plant, controller, trajectory, duration, step=1e-3, loop=loop)
        best = min(best, time.perf_counter() - start)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time per run (s, default 5)")
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats (default 3)")
    args = parser.parse_args()
    scenario = load_scenario("paper-case1")
    plant, trajectory = scenario.plant(), scenario.trajectory()
    inner = scenario.controller()
    supervised = Supervised(inner)
    simulate(plant, supervised, trajectory, 0.01, step=1e-3)  # warm-up: load or compile the kernels

    sample = trajectory.evaluate(1.0)
    ref = Reference(sample.x, sample.x_dot, sample.x_ddot)
    state = supervised.initial_state()
    calls = 2000
    t_sup = min(timeit.repeat(lambda: supervised.supervise(1.0, state[6:], sample.x, sample.x_dot, ref, 1e-3),
                              number=calls, repeat=args.repeats)) / calls
    t_law = min(timeit.repeat(lambda: inner.sample(1.0, state[:6], sample.x, sample.x_dot, ref, 1e-3),
                              number=calls, repeat=args.repeats)) / calls
    print(f"{'per sample':<34} {'us/call':>8}")
    print(f"{'supervisor (Supervised.supervise)':<34} {1e6 * t_sup:8.1f}")
    print(f"{'digital ADE-NFTSM sample':<34} {1e6 * t_law:8.1f}")
    print(f"{'ratio supervisor / law':<34} {t_sup / t_law:8.2f}")
    print()
    d = args.duration
    rows = [
        ("Python loop, no supervisor", best_run(plant, inner, trajectory, d, args.repeats, "python")),
        ("Python loop, supervised", best_run(plant, supervised, trajectory, d, args.repeats, "python")),
        ("compiled loop, no supervisor", best_run(plant, inner, trajectory, d, args.repeats, "auto")),
    ]
    print(f"{'run of ' + format(d, 'g') + ' s at 1 ms':<34} {'wall s':>8} {'x real time':>11}")
    for name, wall in rows:
        print(f"{name:<34} {wall:8.3f} {d / wall:11.2f}")
    print(f"supervised / unsupervised Python loop: {rows[1][1] / rows[0][1]:.2f}")


if __name__ == "__main__":
    main()
