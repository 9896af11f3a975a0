"""Benchmark of the native FMUs: µs per FMI step, and real-time factors side by side.

Measured in one run, on the same machine, with the same scenario (paper-case1, h = 1 ms):

1. **per call** – µs per ``fmi2DoStep`` of each native FMU (the plant with its default
   ``max_step`` = 1 ms = h, one RK4 step per step, and with ``max_step`` = 0.25 ms, the former
   default, 4 substeps),
   and µs to read the plant's ``dq`` after new inputs (direct feedthrough, computed when read);
2. **pus6's fmpy master** (:func:`pus6.fmi.master.cosimulate`, Gauss-Seidel) – the closed loop
   through the native FMUs, through the pythonfmu FMUs, and in-process
   (:meth:`pus6.scenario.Scenario.run`): real-time factor = simulated time / wall time of the
   stepping loop (from the master's first progress report to its end; the one-off loading of
   the FMUs is shown apart), and the ratio native / pythonfmu;
3. **C hosts** – pus6's own C master (``benchmarks/c_loop_master.c``: the same loop and record
   as pus6's master, no Python) over the three native FMUs, and fmusim (the FMI standard's
   reference simulator, ../shared/tools/fmi-hosts) running the native plant alone under its
   holding forces, five runs of 3 s each, recording one variable (open loop the platform's equilibrium is
   unstable: round-off makes it topple after about 4 s), the fastest of ten runs; the loading of
   the FMU, timed as the fastest of ten runs stopped after one step, is subtracted and shown as
   setup.

4. **compiler flags** – the three native FMUs recompiled from their own ``sources/`` with each of
   :data:`FLAG_SETS` (the portable default of ``fmu_src/native/build.py`` first) and the C master
   compiled with the same flags: µs per 1-ms step and real-time factor in the C master and in
   pus6's fmpy master (rounds that run every flag set once, the fastest of each), and whether every recorded signal is bit for bit that of the default flags
   (``-ffp-contract=fast`` lets gcc fuse multiply-adds under ``-march=native``: it shows what that
   does to the bits); with ``--before-dir DIR`` also the native FMUs in ``DIR`` (e.g. built from the
   sources before a change) in the same rounds, with the default flags: before and after side by side.

Every real-time factor is wall-clock; the CPU time of the process is printed next to it, and
the load average at the start and the end: on a shared machine the wall-clock factors are
pessimistic (the CPU-time ones are what the same run gets on a quiet machine, roughly).

Targets of the native-FMU issue (item 8), printed with PASS/MISS: >= 30x real time and >= 10x the
pythonfmu FMUs in pus6's master; >= 100x real time in a C host; and of issue 26 (item 2), per flag
set: the C master >= 200x real time (<= 5 µs per 1-ms step), pus6's fmpy master >= 60x. Run with
``./run bench`` or ``python benchmarks/bench_native_fmu.py [--duration 10] [--fmu-dir DIR]
[--python-fmu-dir DIR] [--no-python] [--flags-only] [--before-dir DIR]``.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))  # build_fmu.py and fmu_src live at the repository root
sys.path.insert(0, str(HERE))  # c_loop_master.py

from c_loop_master import build_c_loop_master, run_c_loop  # noqa: E402

import build_fmu  # noqa: E402
from fmu_src.native.build import LINUX64_OPTIMISATION, compile_linux64  # noqa: E402
from pus6 import Mechanism  # noqa: E402
from pus6.fmi import FMU_FILES, FmuInstance, cosimulate, fmu_parameters  # noqa: E402
from pus6.scenario import load_scenario  # noqa: E402
from pus6.tables import indexed_names  # noqa: E402

FMUSIM = ROOT.parent / "shared" / "tools" / "fmi-hosts" / "fmusim"
H = 1e-3
#: The plant's former default max_step (s): 4 RK4 substeps per 1-ms step, measured for comparison.
FINE_STEP = 2.5e-4
#: Simulated time of the fmusim run (s): the open-loop plant stays near its equilibrium this long.
FMUSIM_DURATION = 3.0
#: Repeats of each closed-loop run; the fastest is shown.
REPEATS = 3
#: fmusim runs per setting (wall and CPU time summed over them).
FMUSIM_REPEATS = 10
#: Compiler flags of part 4, the portable default first (it is what every other part measures).
FLAG_SETS = (LINUX64_OPTIMISATION, ("-O2",), ("-O3",), ("-O3", "-march=native"),
             ("-O3", "-march=native", "-ffp-contract=fast"))
#: Rounds of part 4 (each runs every flag set once in both masters).
FLAG_ROUNDS = 5
#: Targets of issue 26, item 2: the C master's real-time factor and µs per 1-ms step, the fmpy master's factor.
C_MASTER_FACTOR, C_MASTER_US, FMPY_MASTER_FACTOR = 200.0, 5.0, 60.0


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


def per_call(folder: Path, repeats: int = 2000) -> list[tuple[str, float, float]]:
    """(label, wall µs, CPU µs) per doStep of each native FMU at the paper-case1 parameters (best of 3 runs)."""
    parameters = fmu_parameters(load_scenario("paper-case1"), H)
    hold = Mechanism.paper().with_model_error(0.05, 0.05, 0.05).inverse_dynamics(
        [0.0, 0.42, 0.0, 0.0, 0.0, 0.0], np.zeros(6), np.zeros(6))
    rows = []
    cases = (("plant, default max_step 1 ms (1 RK4 step)", "plant", {"x_dot0[2]": 0.0, "x_dot0[5]": 0.0}),
             ("plant, max_step 0.25 ms (4 RK4 substeps)", "plant",
              {"x_dot0[2]": 0.0, "x_dot0[5]": 0.0, "max_step": FINE_STEP}),
             ("controller (digital ADE-NFTSM)", "controller", {}),
             ("scenario (paper case 1)", "scenario", {}))
    for label, role, extra in cases:
        unit = FmuInstance(folder / FMU_FILES[role], role)
        unit.set_parameters({**parameters[role], **extra})
        unit.initialise(0.0)
        if role == "plant":
            unit.set(unit.references(indexed_names("tau")), (ctypes.c_double * 6)(*hold))
        if role == "controller":
            home = (ctypes.c_double * 12)(0.0, 0.42, 0.0, 0.0, 0.0, 0.0, 0.0, 0.42, 0.0, 0.0, 0.0, 0.0)
            unit.set(unit.references(indexed_names("x") + indexed_names("x_d")), home)
        best, best_cpu, initial = np.inf, np.inf, unit.slave.getFMUstate()  # each run from the initial state
        for _ in range(3):
            unit.slave.setFMUstate(initial)
            start, cpu = time.perf_counter(), time.thread_time()
            for k in range(repeats):
                unit.step(k * H, H)
            best = min(best, (time.perf_counter() - start) / repeats)
            best_cpu = min(best_cpu, (time.thread_time() - cpu) / repeats)
        unit.slave.freeFMUstate(initial)
        rows.append((f"doStep {label}", best * 1e6, best_cpu * 1e6))
        if role == "plant" and "max_step" not in extra:
            tau_refs, dq_refs = unit.references(indexed_names("tau")), unit.references(indexed_names("dq"))
            tau, dq = (ctypes.c_double * 6)(*hold), (ctypes.c_double * 6)()
            start, cpu = time.perf_counter(), time.thread_time()
            for _ in range(repeats):
                unit.set(tau_refs, tau)
                unit.get(dq_refs, dq)
            rows.append(("set tau + get dq (plant, computed when read)", (time.perf_counter() - start) / repeats * 1e6,
                         (time.thread_time() - cpu) / repeats * 1e6))
        unit.close()
    return rows


@dataclass
class Run:
    """One timed run: simulated seconds, wall seconds of the loop, CPU seconds, setup wall seconds."""

    label: str
    simulated: float
    wall: float
    cpu: float
    setup: float = 0.0
    signals: dict[str, np.ndarray] | None = field(default=None, repr=False)  # what the run recorded

    @property
    def factor(self) -> float:
        """Real-time factor (simulated / wall)."""
        return self.simulated / self.wall

    @property
    def cpu_factor(self) -> float:
        """Simulated / CPU seconds."""
        return self.simulated / self.cpu


def closed_loop(native: Path, python: Path | None, duration: float) -> list[Run]:
    """paper-case1 over ``duration`` s in pus6's master (native, native max_step 0.25 ms, pythonfmu) and in-process."""
    scenario = load_scenario("paper-case1")
    runs = [("native FMUs, pus6 master", native, None),
            ("native FMUs, plant max_step 0.25 ms, pus6 master", native, {"plant": {"max_step": FINE_STEP}})]
    if python is not None:
        runs.append(("pythonfmu FMUs, pus6 master", python, None))
    rows = [_best(lambda: master_run(scenario, label, folder, extra, duration)) for label, folder, extra in runs]
    rows.append(_best(lambda: _in_process_run(scenario, duration)))
    return rows


def master_run(scenario, label: str, folder: Path, extra: dict | None, duration: float) -> Run:
    """One run of pus6's fmpy master: the loop from its first report (after step 0) to the end;
    loading and initialising before it are the setup."""
    marks: list[tuple[float, float]] = []
    start = time.perf_counter()
    result = cosimulate(scenario, duration=duration, fmu_dir=folder, parameters=extra,
                        progress=lambda _: marks.append((time.perf_counter(), time.process_time())) if not marks else None)
    end, cpu_end = time.perf_counter(), time.process_time()
    assert result.stable, (label, result.failure)
    return Run(label, duration - H, end - marks[0][0], cpu_end - marks[0][1], marks[0][0] - start, result.signals)


def _in_process_run(scenario, duration: float) -> Run:
    """One in-process run (:meth:`pus6.scenario.Scenario.run`)."""
    start, cpu = time.perf_counter(), time.process_time()
    result = scenario.run(duration=duration)
    assert result.stable
    return Run("in-process (Scenario.run)", duration, time.perf_counter() - start, time.process_time() - cpu)


def _best(measure: Callable[[], Run]) -> Run:
    """The fastest of :data:`REPEATS` runs of ``measure`` (the machine's noise only ever adds time)."""
    return min((measure() for _ in range(REPEATS)), key=lambda run: run.wall)


def c_master(native: Path, duration: float, scratch: Path) -> list[Run]:
    """paper-case1 over ``duration`` s in pus6's C master (benchmarks/c_loop_master.c), default and max_step 0.25 ms."""
    exe = build_c_loop_master(scratch)
    return [_best(lambda: c_master_run(exe, native, label, extra, duration)) for label, extra in
            (("C master, native FMUs", None),
             ("C master, native FMUs, plant max_step 0.25 ms", {"plant": {"max_step": FINE_STEP}}))]


def c_master_run(exe: Path, folder: Path, label: str, extra: dict | None, duration: float) -> Run:
    """One run of paper-case1 in the C master ``exe`` over the native FMUs in ``folder``."""
    result = run_c_loop(exe, folder, load_scenario("paper-case1"), duration, H, parameters=extra)
    assert not result.failure, (label, result.failure)
    return Run(label, duration, result.loop_seconds, result.cpu_seconds, result.setup_seconds, result.signals)


def recompiled(native: Path, optimisation: tuple[str, ...], out: Path) -> Path:
    """Copies of the native FMUs of ``native`` in ``out`` whose linux64 binary is compiled from the FMU's own
    ``sources/`` with ``optimisation`` instead of the default flags (the rest of each archive unchanged)."""
    out.mkdir(parents=True)
    for file in FMU_FILES.values():
        work = Path(tempfile.mkdtemp(prefix="pus6_flags_", dir=out))
        with zipfile.ZipFile(native / file) as archive:
            archive.extractall(work)
            names = archive.namelist()
        sources = work / "sources"
        compile_linux64(sources, sorted(p.name for p in sources.glob("*.c")),
                        work / "binaries" / "linux64" / f"{Path(file).stem}.so", optimisation)
        with zipfile.ZipFile(out / file, "w", zipfile.ZIP_DEFLATED) as archive:
            for name in names:
                archive.write(work / name, name)
        shutil.rmtree(work)
    return out


@dataclass
class FlagRow:
    """Part 4, one flag set (``label``: its flags, or the FMUs of ``--before-dir``): the C master's and the fmpy
    master's best run, and whether both recorded the default flags' signals bit for bit."""

    label: str
    c_master: Run
    fmpy_master: Run
    same_bits: bool


def compiler_flags(native: Path, duration: float, scratch: Path, before: Path | None = None) -> list[FlagRow]:
    """paper-case1 over ``duration`` s through the native FMUs compiled with each of :data:`FLAG_SETS`, in the
    C master (compiled with the same flags) and in pus6's fmpy master, and through the FMUs in ``before`` (if
    given; default flags): :data:`FLAG_ROUNDS` rounds, each running every build once (so that a slow minute of
    the machine falls on all of them), the fastest run of each."""
    scenario = load_scenario("paper-case1")
    builds = []
    for index, flags in enumerate(FLAG_SETS):
        folder = native if flags == LINUX64_OPTIMISATION else recompiled(native, flags, scratch / f"flags{index}")
        (scratch / f"master{index}").mkdir()
        label = " ".join(flags) + (" (default)" if index == 0 else "")
        builds.append((label, folder, build_c_loop_master(scratch / f"master{index}", flags)))
    if before is not None:
        builds.append((f"before: {before} ({' '.join(LINUX64_OPTIMISATION)})", before, builds[0][2]))
    runs: dict[str, list[tuple[Run, Run]]] = {label: [] for label, _, _ in builds}
    for _ in range(FLAG_ROUNDS):
        for label, folder, exe in builds:
            runs[label].append((c_master_run(exe, folder, label, None, duration),
                                master_run(scenario, label, folder, None, duration)))
    rows: list[FlagRow] = []
    for label, pairs in runs.items():
        c_run, fmpy_run = (min((pair[k] for pair in pairs), key=lambda run: run.wall) for k in (0, 1))
        same = not rows or all(_same(run.signals, default.signals) for run, default in
                               ((c_run, rows[0].c_master), (fmpy_run, rows[0].fmpy_master)))
        rows.append(FlagRow(label, c_run, fmpy_run, same))
    return rows


def _same(signals: dict[str, np.ndarray], reference: dict[str, np.ndarray]) -> bool:
    """Whether two records hold the same signals, bit for bit."""
    return signals.keys() == reference.keys() and all(
        np.array_equal(signals[name].view(np.uint64), reference[name].view(np.uint64)) for name in reference)


def print_flags(rows: list[FlagRow]) -> None:
    """Part 4 with PASS/MISS against the targets of issue 26, item 2."""
    width = max(40, *(len(row.label) for row in rows))
    print(f"\n{'compiler flags (paper-case1, best of ' + str(FLAG_ROUNDS) + ')':<{width}} {'C master µs/step':>16} "
          f"{'x RT':>7} {'x RT CPU':>8}  {'verdict':<9} {'fmpy µs/step':>12} {'x RT':>7}  {'verdict':<7} bits")
    for row in rows:
        c, f = row.c_master, row.fmpy_master
        c_us = c.wall / (c.simulated / H) * 1e6
        c_pass = c.factor >= C_MASTER_FACTOR and c_us <= C_MASTER_US
        print(f"{row.label:<{width}} {c_us:16.2f} {c.factor:7.1f} "
              f"{c.cpu_factor:8.1f}  {'PASS' if c_pass else 'MISS':<9} {f.wall / (f.simulated / H) * 1e6:12.2f} "
              f"{f.factor:7.1f}  {'PASS' if f.factor >= FMPY_MASTER_FACTOR else 'MISS':<7} "
              f"{'reference' if row is rows[0] else 'same' if row.same_bits else 'DIFFERENT'}")
    print(f"(targets of issue 26: C master >= {C_MASTER_FACTOR:g}x real time and <= {C_MASTER_US:g} µs per 1-ms step; "
          f"fmpy master >= {FMPY_MASTER_FACTOR:g}x; bits: every recorded signal of both masters against the default "
          "flags' run)")


def fmusim_plant(native: Path, duration: float, scratch: Path) -> list[Run]:
    """The native plant alone in fmusim under holding forces. fmusim reports no times of its own:
    the loading of the FMU (unpacking, parsing, instantiating) is the time of the same command
    stopped after one step, subtracted as the setup of the other rows is."""
    if not FMUSIM.is_file():
        return []
    hold = Mechanism.paper().inverse_dynamics([0.0, 0.42, 0.0, 0.0, 0.0, 0.0], np.zeros(6), np.zeros(6))
    inputs = scratch / "hold.csv"
    inputs.write_text("time," + ",".join(f"tau[{i}]" for i in range(1, 7)) + "\n"
                      + "\n".join(",".join(repr(float(v)) for v in (t, *hold)) for t in (0.0, duration)) + "\n")
    rows = []
    for label, extra in (("fmusim, plant alone, default max_step 1 ms", []),
                         ("fmusim, plant alone, max_step 0.25 ms", ["--start-value", "max_step", repr(FINE_STEP)])):
        def command(stop: float) -> list[str]:
            return [str(FMUSIM), "--interface-type", "cs", "--stop-time", repr(stop), "--output-interval", repr(H),
                    "--input-file", str(inputs), "--output-variable", "x[2]", "--output-file", str(scratch / "out.csv"),
                    *extra, str((native / "Pus6Plant.fmu").resolve())]

        (wall, cpu), (setup_wall, setup_cpu) = (fmusim_times(command(stop), scratch) for stop in (duration, H))
        rows.append(Run(label, duration - H, wall - setup_wall, max(cpu - setup_cpu, 1e-9), setup_wall))
    return rows


def fmusim_times(command: list[str], scratch: Path) -> tuple[float, float]:
    """Wall time (s) of the fastest of :data:`FMUSIM_REPEATS` runs of an fmusim command (no environment
    set), and the mean CPU time of a run (the CPU time of children is counted in clock ticks of 10 ms)."""
    walls = []
    children = os.times()
    for _ in range(FMUSIM_REPEATS):
        start = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True, env={}, cwd=scratch)
        walls.append(time.perf_counter() - start)
    after = os.times()
    cpu = (after.children_user - children.children_user) + (after.children_system - children.children_system)
    return min(walls), cpu / FMUSIM_REPEATS


def targets(loop: list[Run], hosts: list[Run]) -> list[tuple[str, float, float, float]]:
    """(target, measured from wall time, measured from CPU time, required) of issue 8, item 8."""
    by_label = {run.label: run for run in loop}
    native = by_label["native FMUs, pus6 master"]
    rows = [("native FMUs in pus6's master, x real time", native.factor, native.cpu_factor, 30.0)]
    python = by_label.get("pythonfmu FMUs, pus6 master")
    if python is not None:
        rows.append(("native / pythonfmu in pus6's master", native.factor / python.factor,
                     native.cpu_factor / python.cpu_factor, 10.0))
    for run in hosts:
        rows.append((f"{run.label}, x real time", run.factor, run.cpu_factor, 100.0))
    return rows


def load_average() -> str:
    """The load average of the last 1, 5 and 15 minutes, as text."""
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def print_parts_1_to_3(native: Path, python: Path | None, duration: float, scratch: Path) -> None:
    """Parts 1-3 (module docstring) with the targets of issue 8, item 8."""
    print(f"\n{'per call (best of 3)':<52} {'µs':>8} {'µs CPU':>8}")
    for label, us, cpu_us in per_call(native):
        print(f"{label:<52} {us:8.1f} {cpu_us:8.1f}")
    loop = closed_loop(native, python, duration)
    hosts = [*c_master(native, duration, scratch), *fmusim_plant(native, FMUSIM_DURATION, scratch)]
    print(f"\n{'closed loop (' + format(duration, 'g') + f' s, best of {REPEATS}; fmusim {FMUSIM_DURATION:g} s, best of {FMUSIM_REPEATS}, plant alone)':<52} "
          f"{'wall s':>7} {'x real time':>11} {'µs/step':>8} {'x RT (CPU)':>10} {'setup s':>8}")
    for run in [*loop, *hosts]:
        print(f"{run.label:<52} {run.wall:7.2f} {run.factor:11.1f} {run.wall / (run.simulated / H) * 1e6:8.1f} "
              f"{run.cpu_factor:10.1f} {run.setup:8.2f}")
    print(f"\n{'target (issue 8, item 8)':<60} {'wall':>8} {'CPU':>8} {'required':>9}  verdict (wall, CPU)")
    for label, measured, cpu_measured, required in targets(loop, hosts):
        verdicts = ", ".join("PASS" if value >= required else "MISS" for value in (measured, cpu_measured))
        print(f"{label:<60} {measured:7.1f}x {cpu_measured:7.1f}x {'>= ' + format(required, 'g') + 'x':>9}  {verdicts}")
    print("(the CPU column divides by the CPU time the run used: what the same run reaches on an idle machine, "
          "roughly; the default max_step is 1 ms = h, the 0.25-ms rows show the former default of 4 substeps)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time per closed-loop run (s)")
    parser.add_argument("--fmu-dir", type=Path, help="folder with the native FMUs (default: build them)")
    parser.add_argument("--python-fmu-dir", type=Path, help="folder with the pythonfmu FMUs (default: build them)")
    parser.add_argument("--no-python", action="store_true", help="skip the pythonfmu FMUs")
    parser.add_argument("--flags-only", action="store_true", help="run part 4 (compiler flags) alone")
    parser.add_argument("--before-dir", type=Path, help="part 4 also runs the native FMUs in this folder (default "
                        "flags), e.g. built from the sources before a change: before and after side by side")
    args = parser.parse_args()
    scratch = Path(tempfile.mkdtemp(prefix="pus6_bench_native_"))
    try:
        native = native_fmus(args.fmu_dir, scratch)
        python = None if args.no_python or args.flags_only else python_fmus(args.python_fmu_dir, scratch)
        start_load = load_average()
        print(f"Native FMUs ({native}); paper-case1, h = {H * 1e3:g} ms; load average {start_load} (2 cores)")
        if not args.flags_only:
            print_parts_1_to_3(native, python, args.duration, scratch)
        print_flags(compiler_flags(native, args.duration, scratch, args.before_dir))
        print(f"\nload average at the end {load_average()} (at the start {start_load}): above ~1 the wall-clock factors are "
              "pessimistic")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    sys.stdout.flush()
    os._exit(0)  # pythonfmu FMUs may abort the interpreter at exit (docs/fmu.md)


if __name__ == "__main__":
    main()
