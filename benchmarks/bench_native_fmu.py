"""Benchmark of the native FMUs: µs per FMI step, and real-time factors side by side.

Measured in one run, on the same machine, with the same scenario (paper-case1, h = 1 ms):

1. **per call** – µs per ``fmi2DoStep`` of each native FMU (the plant with its default
   ``max_step`` = 0.25 ms, i.e. 4 RK4 substeps per step, and with ``max_step`` = h, 1 substep),
   and µs to read the plant's ``dq`` after new inputs (direct feedthrough, computed when read);
2. **pus6's fmpy master** (:func:`pus6.cosim.cosimulate`, Gauss-Seidel) – the closed loop
   through the native FMUs, through the pythonfmu FMUs, and in-process
   (:meth:`pus6.scenario.Scenario.run`): real-time factor = simulated time / wall time, and the
   ratio native / pythonfmu;
3. **a C host** – fmusim (the FMI standard's reference simulator, ../shared/tools/fmi-hosts)
   running the native plant alone under its holding forces for 3 s, recording one variable
   (open loop the platform's equilibrium is unstable: round-off makes it topple after about 4 s).

Targets of the native-FMU issue: >= 30x real time and >= 10x the pythonfmu FMUs in pus6's
master; >= 100x real time in a C host. Run with ``./run bench`` or
``python benchmarks/bench_native_fmu.py [--duration 10] [--fmu-dir DIR] [--python-fmu-dir DIR]``.
"""

from __future__ import annotations

import argparse
import ctypes
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))  # build_fmu.py and fmu_src live at the repository root

import build_fmu  # noqa: E402
from pus6 import Mechanism  # noqa: E402
from pus6.cosim import FMU_FILES, FmuInstance, _names, cosimulate, fmu_parameters  # noqa: E402
from pus6.scenario import load_scenario  # noqa: E402

FMUSIM = ROOT.parent / "shared" / "tools" / "fmi-hosts" / "fmusim"
H = 1e-3
#: Simulated time of the fmusim run (s): the open-loop plant stays near its equilibrium this long.
FMUSIM_DURATION = 3.0


def native_fmus(folder: Path | None, scratch: Path) -> Path:
    """The native FMUs: ``folder`` if given, else built into ``scratch``."""
    if folder is not None:
        return folder
    from fmu_src.native.build import build_native_all

    out = scratch / "native"
    build_native_all(out, list(build_fmu.FMUS))
    return out


def python_fmus(folder: Path | None, scratch: Path) -> Path:
    """The pythonfmu FMUs: ``folder`` if given, else built into ``scratch``."""
    if folder is not None:
        return folder
    out = scratch / "python"
    build_fmu.build(out)
    return out


def per_call(folder: Path, repeats: int = 2000) -> list[tuple[str, float]]:
    """µs per doStep of each native FMU at the paper-case1 parameters (best of 3 runs)."""
    parameters = fmu_parameters(load_scenario("paper-case1"), H)
    hold = Mechanism.paper().with_model_error(0.05, 0.05, 0.05).inverse_dynamics(
        [0.0, 0.42, 0.0, 0.0, 0.0, 0.0], np.zeros(6), np.zeros(6))
    rows = []
    cases = (("plant, max_step 0.25 ms (4 RK4 substeps)", "plant", {"x_dot0[2]": 0.0, "x_dot0[5]": 0.0}),
             ("plant, max_step 1 ms (1 RK4 substep)", "plant", {"x_dot0[2]": 0.0, "x_dot0[5]": 0.0, "max_step": H}),
             ("controller (digital ADE-NFTSM)", "controller", {}),
             ("scenario (paper case 1)", "scenario", {}))
    for label, role, extra in cases:
        unit = FmuInstance(folder / FMU_FILES[role], role)
        unit.set_parameters({**parameters[role], **extra})
        unit.initialise(0.0)
        if role == "plant":
            unit.set(unit.references(_names("tau")), (ctypes.c_double * 6)(*hold))
        if role == "controller":
            home = (ctypes.c_double * 12)(0.0, 0.42, 0.0, 0.0, 0.0, 0.0, 0.0, 0.42, 0.0, 0.0, 0.0, 0.0)
            unit.set(unit.references(_names("x") + _names("x_d")), home)
        best, initial = np.inf, unit.slave.getFMUstate()  # each run from the initial state (FMU state)
        for _ in range(3):
            unit.slave.setFMUstate(initial)
            start = time.perf_counter()
            for k in range(repeats):
                unit.step(k * H, H)
            best = min(best, (time.perf_counter() - start) / repeats)
        unit.slave.freeFMUstate(initial)
        rows.append((f"doStep {label}", best * 1e6))
        if role == "plant" and "max_step" not in extra:
            tau_refs, dq_refs = unit.references(_names("tau")), unit.references(_names("dq"))
            tau, dq = (ctypes.c_double * 6)(*hold), (ctypes.c_double * 6)()
            start = time.perf_counter()
            for _ in range(repeats):
                unit.set(tau_refs, tau)
                unit.get(dq_refs, dq)
            rows.append(("set tau + get dq (plant, computed when read)", (time.perf_counter() - start) / repeats * 1e6))
        unit.close()
    return rows


def closed_loop(native: Path, python: Path | None, duration: float) -> list[tuple[str, float, float]]:
    """(label, wall s, real-time factor) of paper-case1 over ``duration`` s, one after another."""
    scenario = load_scenario("paper-case1")
    runs = [("native FMUs, pus6 master", lambda: cosimulate(scenario, duration=duration, fmu_dir=native)),
            ("native FMUs, plant max_step = h", lambda: cosimulate(scenario, duration=duration, fmu_dir=native,
                                                                  parameters={"plant": {"max_step": H}})),
            ("in-process (Scenario.run)", lambda: scenario.run(duration=duration))]
    if python is not None:
        runs.insert(2, ("pythonfmu FMUs, pus6 master", lambda: cosimulate(scenario, duration=duration, fmu_dir=python)))
    rows = []
    for label, run in runs:
        start = time.perf_counter()
        result = run()
        wall = time.perf_counter() - start
        assert result.stable, (label, result.failure)
        rows.append((label, wall, duration / wall))
    return rows


def fmusim_plant(native: Path, duration: float, scratch: Path) -> list[tuple[str, float, float]]:
    """(label, wall s, real-time factor) of the native plant alone in fmusim, holding forces."""
    if not FMUSIM.is_file():
        return []
    hold = Mechanism.paper().inverse_dynamics([0.0, 0.42, 0.0, 0.0, 0.0, 0.0], np.zeros(6), np.zeros(6))
    inputs = scratch / "hold.csv"
    inputs.write_text("time," + ",".join(f"tau[{i}]" for i in range(1, 7)) + "\n"
                      + "\n".join(",".join(repr(float(v)) for v in (t, *hold)) for t in (0.0, duration)) + "\n")
    rows = []
    for label, extra in (("fmusim, plant alone, max_step 0.25 ms", []),
                         ("fmusim, plant alone, max_step 1 ms", ["--start-value", "max_step", repr(H)])):
        command = [str(FMUSIM), "--interface-type", "cs", "--stop-time", repr(duration), "--output-interval", repr(H),
                   "--input-file", str(inputs), "--output-variable", "x[2]", "--output-file", str(scratch / "out.csv"),
                   *extra, str((native / "Pus6Plant.fmu").resolve())]
        start = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True, env={}, cwd=scratch)
        wall = time.perf_counter() - start
        rows.append((label, wall, duration / wall))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time per closed-loop run (s)")
    parser.add_argument("--fmu-dir", type=Path, help="folder with the native FMUs (default: build them)")
    parser.add_argument("--python-fmu-dir", type=Path, help="folder with the pythonfmu FMUs (default: build them)")
    parser.add_argument("--no-python", action="store_true", help="skip the pythonfmu FMUs")
    args = parser.parse_args()
    scratch = Path(tempfile.mkdtemp(prefix="pus6_bench_native_"))
    try:
        native = native_fmus(args.fmu_dir, scratch)
        python = None if args.no_python else python_fmus(args.python_fmu_dir, scratch)
        print(f"Native FMUs ({native}); paper-case1, h = {H * 1e3:g} ms")
        print(f"\n{'per call':<52} {'µs':>8}")
        for label, us in per_call(native):
            print(f"{label:<52} {us:8.1f}")
        loop = closed_loop(native, python, args.duration)
        host = fmusim_plant(native, FMUSIM_DURATION, scratch)
        print(f"\n{'closed loop / host (' + format(args.duration, 'g') + f' s; fmusim {FMUSIM_DURATION:g} s)':<52} {'wall s':>8} "
              f"{'x real time':>12} {'µs/step':>8}")
        for label, wall, factor in [*loop, *host]:
            simulated = FMUSIM_DURATION if label.startswith("fmusim") else args.duration
            print(f"{label:<52} {wall:8.2f} {factor:12.1f} {wall / (simulated / H) * 1e6:8.1f}")
        factors = {label: factor for label, _, factor in loop}
        if python is not None:
            ratio = factors["native FMUs, pus6 master"] / factors["pythonfmu FMUs, pus6 master"]
            print(f"\nnative / pythonfmu in pus6's master: {ratio:.1f}x (target >= 10x)")
        print(f"native in pus6's master: {factors['native FMUs, pus6 master']:.1f}x real time (target >= 30x)")
        if host:
            print(f"C host (fmusim, plant alone): {max(f for _, _, f in host):.1f}x real time at best (target >= 100x)")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    sys.stdout.flush()
    import os

    os._exit(0)  # pythonfmu FMUs may abort the interpreter at exit (docs/fmu.md)


if __name__ == "__main__":
    main()
