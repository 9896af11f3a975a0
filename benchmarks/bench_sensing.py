"""Benchmark of the sensing chain (pus6.hardware.sensing): cost per sample next to the controller's.

Prints, side by side in one run, the microseconds per sample of

* the encoder reading (inverse kinematics of the plant, noise, quantisation);
* the pose estimate (delay line, forward kinematics by Newton from the previous pose: its
  steps per sample, and the rate filter);
* one ``DigitalAdeNftsm.sample`` (the law the estimate feeds);
* a whole sampled run of paper-case1 with ideal and with encoder feedback (real-time factors).

The machine may be shared: numbers under load are pessimistic. Run with
``python benchmarks/bench_sensing.py [--samples 5000] [--duration 5]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pus6.control import Reference
from pus6.hardware import Encoders, PoseEstimator, SensingParameters
from pus6.model import kinematics
from pus6.scenario import load_scenario


def _per_call(action, n: int) -> float:
    """Mean wall time of ``action(k)`` over ``k = 0 .. n-1`` (us)."""
    start = time.perf_counter()
    for k in range(n):
        action(k)
    return (time.perf_counter() - start) / n * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=5000, help="samples of the per-call timings (default 5000)")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time of the runs, s (default 5)")
    args = parser.parse_args()
    scenario = load_scenario("paper-case1")
    h = scenario.step
    plant, model, trajectory = scenario.plant(), scenario.model(), scenario.trajectory()
    poses = np.array([trajectory.evaluate(k * h).x for k in range(args.samples)])
    encoders = Encoders(plant, 1e-6, 1e-7, 0)
    readings = [encoders.read(x) for x in poses[:10]]  # warm-up (compiled kernels)
    estimator = PoseEstimator(model, h, 1, 200.0)
    estimator.update(readings[0])

    read_us = _per_call(lambda k: encoders.read(poses[k]), args.samples)
    readings = [encoders.read(x) for x in poses]
    estimator = PoseEstimator(model, h, 1, 200.0)
    estimate_us = _per_call(lambda k: estimator.update(readings[k]), args.samples)
    packed = model.kernel_data().packed
    steps = [kinematics.forward_kinematics_newton(readings[k], poses[k - 1], packed, 1e-12, 50)[1]
             for k in range(1, args.samples)]
    controller = scenario.controller()
    state = controller.initial_state()
    references = [Reference(s.x, s.x_dot, s.x_ddot) for s in (trajectory.evaluate(k * h) for k in range(args.samples))]
    controller.sample(0.0, state, poses[0], references[0].x_d_dot, references[0], h)  # warm-up
    law_us = _per_call(lambda k: controller.sample(k * h, state, poses[k], references[k].x_d_dot, references[k], h),
                       args.samples)

    print(f"per sample (h = {h:g} s, {args.samples} samples along paper-case1):")
    print(f"  encoder reading            {read_us:8.1f} us")
    print(f"  pose + rate estimate       {estimate_us:8.1f} us  (Newton steps per sample: mean "
          f"{np.mean(steps):.2f}, max {max(steps)})")
    print(f"  DigitalAdeNftsm.sample     {law_us:8.1f} us")
    for label, sensing in (("ideal", None), ("encoders (1 um, N = 1, 200 Hz)", SensingParameters.realistic())):
        _run(scenario, 0.01, sensing)  # warm-up (compilation)
        start = time.perf_counter()
        result = _run(scenario, args.duration, sensing)
        wall = time.perf_counter() - start
        loop = getattr(result, "loop", "") or "python"
        print(f"  run {label:32s} {args.duration / wall:6.2f}x real time ({loop} loop)")


def _run(scenario, duration, sensing):
    from pus6.sim.simulation import simulate

    x0, x_dot0 = scenario.initial_state
    return simulate(scenario.plant(), scenario.controller(), scenario.trajectory(), duration,
                    disturbance=scenario.disturbance(), x0=x0, x_dot0=x_dot0, step=scenario.step, sensing=sensing)


if __name__ == "__main__":
    main()
