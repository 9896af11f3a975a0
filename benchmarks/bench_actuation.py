"""Benchmark of the drives (pus6.hardware.actuation): cost of a sample period next to the ideal plant's.

Prints, side by side in one run,

* one sample period of the plant under ideal actuators (``Mechanism.integrate_held``, the
  default RK4 steps, one per 1-ms sample) and under the drives (``actuation.advance``) with the
  substeps their rule gives: the example drives of docs/actuation.md (12 substeps, set by the
  Coulomb friction's regularisation) and the same drives without Coulomb friction (3 substeps);
* whole sampled runs of paper-case1 with ideal actuators and with the example drives
  (real-time factors).

The machine may be shared: numbers under load are pessimistic. Run with
``python benchmarks/bench_actuation.py [--samples 2000] [--duration 5]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pus6.hardware import Actuation
from pus6.hardware.actuation import DriveState, advance
from pus6.model.dynamics import rk4_substeps
from pus6.scenario import load_scenario
from pus6.sim.simulation import simulate

EXAMPLE = dict(force_limit=300.0, speed_limit=0.5, current_loop_bandwidth=500.0, coulomb_friction=8.0,
               viscous_friction=30.0)


def _per_call(action, n: int) -> float:
    """Mean wall time of ``action()`` over ``n`` calls after one warm-up call (us)."""
    action()
    start = time.perf_counter()
    for _ in range(n):
        action()
    return (time.perf_counter() - start) / n * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000, help="calls per timing (default 2000)")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time of the runs, s (default 5)")
    args = parser.parse_args()
    scenario = load_scenario("paper-case1")
    plant, h = scenario.plant(), scenario.step
    x, x_dot = scenario.initial_state
    hold = plant.inverse_dynamics(x, x_dot, np.zeros(6))
    wrench = np.zeros(6)

    ideal_steps = rk4_substeps(h)
    rows = [(f"ideal (integrate_held, {ideal_steps} substep(s))",
             _per_call(lambda: plant.integrate_held(x, x_dot, hold, wrench, h, ideal_steps), args.samples))]
    for label, act in (("example drives", Actuation(**EXAMPLE)),
                       ("example drives without Coulomb", Actuation(**{**EXAMPLE, "coulomb_friction": 0.0}))):
        n = act.substeps(plant, h)
        drive = DriveState.start(act, hold)
        us = _per_call(lambda: advance(plant, act, x, x_dot, drive, hold, wrench, h, n), args.samples)
        rows.append((f"{label} ({n} substeps)", us))
    print(f"one sample period h = {h:g} s of the plant:")
    for label, us in rows:
        print(f"  {label:44s} {us:8.1f} us  ({us / rows[0][1]:4.1f}x)")

    print(f"whole runs of paper-case1 ({args.duration:g} s):")
    for label, act in (("ideal actuators", None), ("example drives", Actuation(**EXAMPLE))):
        run = lambda duration: simulate(  # noqa: E731
            plant, scenario.controller(), scenario.trajectory(), duration, disturbance=scenario.disturbance(),
            x0=x, x_dot0=x_dot, actuation=act,
        )
        run(0.01)  # warm-up (compilation)
        start = time.perf_counter()
        result = run(args.duration)
        wall = time.perf_counter() - start
        loop = getattr(result, "loop", "") or "python"
        print(f"  {label:44s} {args.duration / wall:6.2f}x real time ({loop} loop)")


if __name__ == "__main__":
    main()
