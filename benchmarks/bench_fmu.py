"""Benchmark of the closed loop through the FMUs: wall time and real-time factor.

Runs paper-case1 at h = 1 ms and 10 ms three ways and prints one table:

* **pus6 FMUs** – the three FMUs of ``build_fmu.py`` driven by :func:`pus6.fmi.master.cosimulate`;
* **toy FMUs** – trivial pythonfmu slaves with the same variables (double integrators, a PD
  law, a closed-form reference) driven by the same master loop: the FMI floor;
* **in-process** – :meth:`pus6.scenario.Scenario.run`, no FMI at all.

Targets of the FMU issue: at least 10x faster than real time at h = 1 ms through the FMUs, and
within 2x of the toy-FMU floor. Run with ``./run bench`` or
``python benchmarks/bench_fmu.py [--duration 50]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # build_fmu.py lives at the repository root

import build_fmu  # noqa: E402
from pus6.fmi import FmuInstance, cosimulate  # noqa: E402
from pus6.fmi.master import _master_loop  # noqa: E402
from pus6.scenario import load_scenario  # noqa: E402

TOYS = {"plant": "ToyPlant.py", "controller": "ToyController.py", "scenario": "ToyScenario.py"}


def build_toys(out: Path) -> dict[str, Path]:
    """Build the toy FMUs into ``out``."""
    from pythonfmu.builder import FmuBuilder

    folder = HERE / "toy_fmus"
    return {
        role: Path(FmuBuilder.build_FMU(folder / script, dest=out, project_files=[folder / "toy_common.py"]))
        for role, script in TOYS.items()
    }


def run_toys(fmus: dict[str, Path], h: float, duration: float) -> float:
    """Wall time (s) of the toy loop."""
    units = {role: FmuInstance(path, f"toy-{role}") for role, path in fmus.items()}
    try:
        for unit in units.values():
            unit.initialise()
        start = time.perf_counter()
        result = _master_loop(units, h, int(round(duration / h)), "gauss-seidel", None, 1e9, "toy")
        wall = time.perf_counter() - start
        if not result.stable:
            raise RuntimeError(f"toy loop failed: {result.failure}")
        return wall
    finally:
        for unit in units.values():
            unit.close()


def timed(action) -> float:
    start = time.perf_counter()
    result = action()
    if not result.stable:
        raise RuntimeError(f"run failed: {result.failure}")
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    """Print wall time, real-time factor and µs per communication step."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=50.0, help="simulated time per run (s), default 50")
    parser.add_argument("--steps", default="0.001,0.01", help="communication steps (s), default 0.001,0.01")
    args = parser.parse_args(argv)
    scenario = load_scenario("paper-case1")
    with tempfile.TemporaryDirectory(prefix="pus6_bench_fmu_") as tmp:
        real = Path(tmp) / "pus6"
        build_fmu.build(real, validate=False)
        toys = build_toys(Path(tmp) / "toys")
        cosimulate(scenario, duration=0.01, fmu_dir=real)  # compile the kernels once, outside the timing
        print(f"{'h (s)':>7} {'variant':<12} {'wall (s)':>9} {'x real time':>12} {'µs/step':>9}")
        for h in (float(s) for s in args.steps.split(",")):
            n = int(round(args.duration / h))
            walls = {
                "pus6 FMUs": timed(lambda: cosimulate(scenario, step=h, duration=args.duration, fmu_dir=real)),
                "toy FMUs": run_toys(toys, h, args.duration),
                "in-process": timed(lambda: scenario.run(step=h, duration=args.duration)),
            }
            for name, wall in walls.items():
                print(f"{h:7g} {name:<12} {wall:9.2f} {args.duration / wall:12.2f} {wall / n * 1e6:9.1f}")
            print(f"{h:7g} pus6/toy FMU wall-time ratio {walls['pus6 FMUs'] / walls['toy FMUs']:.2f}")
    print("targets: pus6 FMUs >= 10x real time at h = 0.001 s, and within 2x of the toy FMUs")
    sys.stdout.flush()
    os._exit(0)  # pythonfmu 0.7.0 can abort at interpreter exit (see pus6.fmi.master)


if __name__ == "__main__":
    main()
