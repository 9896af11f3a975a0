"""Benchmark of the FMI 3.0 builds and of Model Exchange (issue 22, item 7): the ratios side by side in one run.

Builds the native FMUs as FMI 2.0 and as FMI 3.0 (``build_fmu.py --kind native [--fmi 3] --out DIR``) into a
temporary folder (or takes them from ``--fmi2-dir`` / ``--fmi3-dir``) and measures, each several times
(the best and the median of the repeats; the machine's noise only ever adds time):

1. **co-simulation loop, FMI 3.0 against FMI 2.0** -- paper case 1 (h = 1 ms) through the three FMUs in pus6's
   C master (``benchmarks/c_loop_master.c``, compiled for each version: the FMUs' own time, no Python) and in
   pus6's fmpy master (:func:`pus6.fmi.master.cosimulate`), the two versions alternating round by round so
   that a busy minute of the machine falls on both; whether both versions recorded the same bits;
2. **Model Exchange derivative evaluation** -- ``fmi2SetContinuousStates`` + ``fmi2GetDerivatives`` of the
   plant against one call of the generated forward dynamics (``fd_exact``), both in C
   (``benchmarks/me_timing.c``, compiled with the plant FMU's own sources and compiler flags), with the
   generated functions the two FMI calls evaluate (the profile), and pus6's in-process
   :meth:`pus6.Mechanism.forward_dynamics` (a Python call of the numba kernel) for context;
3. **fmusim Model Exchange with CVODE** (../shared/tools/fmi-hosts, the FMI standard's reference simulator,
   default tolerance) on the plant: under the holding forces that ``build_fmu.py`` writes
   (``plant-holding-forces.csv``, 3 s; every variable recorded, fmusim's default, and the pose alone), and
   with paper case 1's plant parameters under the forces recorded by the C master in paper case 1's closed
   loop (one row per millisecond, 0.5 s: open loop the plant leaves that path), FMI 2.0 and FMI 3.0, output
   every 1 ms; the loading of the FMU (the same command stopped after one output interval) subtracted.

Targets of issue 22, item 7, printed with PASS/MISS from wall time and from CPU time (docs/performance.md): the FMI 3.0 co-simulation loop within 10 % of the FMI 2.0
one; the ME derivative evaluation <= 2x one forward-dynamics call; fmusim ME with CVODE >= 20x real time.
Run ``python benchmarks/bench_fmi3.py [--duration 5] [--repeats 9] [--fmi2-dir DIR] [--fmi3-dir DIR]
[--quick]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))  # build_fmu.py and fmu_src live at the repository root
sys.path.insert(0, str(HERE))  # c_loop_master.py, bench_native_fmu.py

from bench_native_fmu import FMUSIM, Run, c_master_run, fmusim_times, load_average, master_run
from c_loop_master import build_c_loop_master, run_c_loop

from fmu_src.native.build import LINUX64_OPTIMISATION
from pus6 import Mechanism, MechanismParameters
from pus6.fmi import fmu_parameters
from pus6.scenario import load_scenario

H = 1e-3
SCENARIO = "paper-case1"
ME_SOURCE = HERE / "me_timing.c"
#: Targets of issue 22, item 7: FMI 3.0 loop time / FMI 2.0 loop time, ME evaluation / forward dynamics,
#: fmusim ME real-time factor.
LOOP_RATIO, ME_RATIO, FMUSIM_FACTOR = 1.10, 2.0, 20.0
#: Simulated time of the fmusim runs (s): the open-loop plant under its holding forces stays near its
#: equilibrium this long (it topples after about 4 s).
FMUSIM_DURATION = 3.0
#: Part 2, (calls per round, rounds) of a full and of a quick run: short rounds, many of them (a round
#: of 0.5 ms rarely loses the core to another process on a busy machine; the best round is shown).
ME_CALLS = {False: (500, 100), True: (200, 20)}
#: Simulated time of the fmusim runs under the recorded forces (s). Open loop, the plant leaves the closed
#: loop's path (the recorded forces stabilise nothing; fmusim interpolates them linearly between the
#: milliseconds): 0.07 m off after 0.5 s, and out of the workspace (conditioning limit) at 0.87 s.
RECORDED_DURATION = 0.5


@dataclasses.dataclass
class Timing:
    """Repeated measurements of one thing (s or µs): the best, the median, the worst."""

    label: str
    values: list[float]

    @property
    def best(self) -> float:
        return min(self.values)

    @property
    def median(self) -> float:
        return float(np.median(self.values))

    @property
    def spread(self) -> str:
        """The median and the worst relative to the best, as text."""
        return f"+{(self.median / self.best - 1) * 100:.0f} % / +{(max(self.values) / self.best - 1) * 100:.0f} %"


@dataclasses.dataclass
class Target:
    """One target of issue 22, item 7: the number measured from wall time and, where there is one, from CPU
    time (what the same run gets on a quiet machine, roughly), and the bound."""

    label: str
    wall: float
    cpu: float | None
    required: float
    at_most: bool  # the measured number must be <= required (else >=)

    def verdict(self, value: float | None) -> str:
        if value is None:
            return "-"
        return "PASS" if (value <= self.required if self.at_most else value >= self.required) else "MISS"


def build(fmi: int, scratch: Path) -> Path:
    """The three native FMUs of FMI version ``fmi``, built into ``scratch`` with ``build_fmu.py``."""
    out = scratch / f"fmi{fmi}"
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--kind", "native", "--fmi", str(fmi), "--out",
                    str(out), "--no-validate"], check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return out


# ------------------------------------------------------------------------------------------ part 1


def loops(folders: dict[int, Path], duration: float, repeats: int, scratch: Path) -> tuple[dict, bool]:
    """Part 1: paper case 1 through the FMUs of each version in the C master and in pus6's fmpy master,
    ``repeats`` rounds alternating the versions. Returns ({(host, fmi): [Run, ...]}, same bits)."""
    scenario = load_scenario(SCENARIO)
    exes = {fmi: build_c_loop_master(_folder(scratch / f"master{fmi}"), fmi=fmi) for fmi in folders}
    runs: dict[tuple[str, int], list[Run]] = {}
    for _ in range(repeats):
        for fmi, folder in folders.items():
            label = f"FMI {fmi}.0"
            runs.setdefault(("C master", fmi), []).append(c_master_run(exes[fmi], folder, label, None, duration))
            runs.setdefault(("pus6 fmpy master", fmi), []).append(master_run(scenario, label, folder, None, duration))
    same = all(_same(runs[(host, 2)][0].signals, runs[(host, 3)][0].signals) for host in ("C master", "pus6 fmpy master"))
    return runs, same


def _folder(path: Path) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    return path


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    """Whether two records hold the same signals bit for bit."""
    return a.keys() == b.keys() and all(np.array_equal(a[k].view(np.uint64), b[k].view(np.uint64)) for k in a)


def print_loops(runs: dict, same: bool) -> list[Target]:
    """Part 1's table (the FMI 3 / FMI 2 column: of the best wall times, and of the least CPU times); returns
    its targets."""
    print(f"\n{'1. co-simulation loop, ' + SCENARIO + ' (best of ' + str(len(runs[('C master', 2)])) + ')':<44} "
          f"{'µs/step':>8} {'x RT':>7} {'x RT CPU':>8}  {'median / worst':<16} {'FMI 3 / FMI 2':>19}")
    targets = []
    for host in ("C master", "pus6 fmpy master"):
        best = {fmi: min(runs[(host, fmi)], key=lambda run: run.wall) for fmi in (2, 3)}
        least_cpu = {fmi: min(run.cpu for run in runs[(host, fmi)]) for fmi in (2, 3)}
        ratio, cpu_ratio = best[3].wall / best[2].wall, least_cpu[3] / least_cpu[2]
        for fmi in (2, 3):
            timing = Timing(host, [run.wall for run in runs[(host, fmi)]])
            run = best[fmi]
            print(f"{host + f', FMI {fmi}.0':<44} {run.wall / (run.simulated / H) * 1e6:8.2f} {run.factor:7.1f} "
                  f"{run.simulated / least_cpu[fmi]:8.1f}  {timing.spread:<16} "
                  f"{(f'{ratio:.3f} ({cpu_ratio:.3f} CPU)') if fmi == 3 else '':>19}")
        targets.append(Target(f"FMI 3.0 / FMI 2.0 loop time, {host}", ratio, cpu_ratio, LOOP_RATIO, True))
    print(f"(FMI 3.0 and FMI 2.0 recorded the same bits in both masters: {'yes' if same else 'NO'})")
    return targets


# ------------------------------------------------------------------------------------------ part 2


def model_exchange(fmi2: Path, repeats: int, rounds: int, scratch: Path) -> dict[str, Timing | float]:
    """Part 2: the C timings of benchmarks/me_timing.c (µs per call, ``rounds`` rounds of ``repeats`` calls)
    and the in-process forward dynamics; also "check", the largest difference between the FMU's and the
    generated function's acceleration."""
    work = _folder(scratch / "me")
    with zipfile.ZipFile(fmi2 / "Pus6Plant.fmu") as archive:
        archive.extractall(work)
    generated = (work / "sources" / "plant_generated.c").read_text()
    found = re.search(r"/\* fd_exact:[^\n]*\*/\nstatic int (casadi_f\d+)\(", generated)
    if found is None:
        raise RuntimeError("the plant's generated C has no fd_exact function")
    exe = work / "me_timing"
    subprocess.run(["gcc", "-std=c99", *LINUX64_OPTIMISATION, "-w", f"-DPUS6_FD={found.group(1)}", "-I",
                    str(work / "sources"), "-o", str(exe), str(ME_SOURCE), "-ldl", "-lm"], check=True)
    mechanism = Mechanism.paper()  # the plant FMU's default parameters
    x, zero = np.asarray(mechanism.params.home_pose, dtype=float), np.zeros(6)
    tau = mechanism.inverse_dynamics(x, zero, zero)
    vector = [np.ravel(getattr(mechanism.params, f.name)) for f in dataclasses.fields(MechanismParameters)]
    numbers = np.concatenate([x, zero, tau, zero, mechanism._packed, mechanism._scale, np.zeros(3), *vector])
    (work / "inputs.txt").write_text(" ".join(repr(float(v)) for v in numbers))
    from fmpy import read_model_description  # fmpy: the plant's GUID and the value reference of tau[1]

    description = read_model_description(str(fmi2 / "Pus6Plant.fmu"))
    tau_vr = next(v.valueReference for v in description.modelVariables if v.name == "tau[1]")
    done = subprocess.run([str(exe), str(work / "binaries" / "linux64" / "Pus6Plant.so"), description.guid,
                           str(tau_vr), str(repeats), str(rounds), str(work / "inputs.txt")],
                          check=True, capture_output=True, text=True)
    results: dict[str, Timing | float] = {}
    for line in done.stdout.splitlines():
        name, *rest = line.split()
        if name == "check":
            results[name] = float(rest[0])
        else:
            results[name] = Timing(name, [float(rest[1]), float(rest[3])])  # best and median round
    results["Mechanism.forward_dynamics"] = _in_process(mechanism, x, tau, repeats, rounds)
    return results


def _in_process(mechanism: Mechanism, x: np.ndarray, tau: np.ndarray, repeats: int, rounds: int) -> Timing:
    """µs per :meth:`pus6.Mechanism.forward_dynamics` call (best and median of ``rounds``)."""
    zero = np.zeros(6)
    mechanism.forward_dynamics(x, zero, tau)  # compiled and cached before the timing
    seconds = []
    for _ in range(rounds):
        start = time.perf_counter()
        for _ in range(repeats):
            mechanism.forward_dynamics(x, zero, tau)
        seconds.append((time.perf_counter() - start) / repeats * 1e6)
    return Timing("Mechanism.forward_dynamics", [min(seconds), float(np.median(seconds))])


def print_model_exchange(results: dict) -> list[Target]:
    """Part 2's table; returns its target row."""
    fd = results["fd_exact"].best
    print(f"\n{'2. Model Exchange, plant at home (µs per call)':<78} {'best':>6} {'median':>6} {'/ fd_exact':>10}")
    notes = {"fd_exact": "generated forward dynamics, C",
             "pose_measures": "generated, in fmi2SetContinuousStates (for d)",
             "plant_dq_exact": "generated, in fmi2GetDerivatives (dq, x_ddot)",
             "fmi2SetContinuousStates": "the FMU",
             "fmi2SetContinuousStates+fmi2GetDerivatives": "the FMU",
             "Mechanism.forward_dynamics": "pus6 in-process, a Python call"}
    for name, note in notes.items():
        timing = results[name]
        print(f"{name + ' (' + note + ')':<78} {timing.best:6.2f} {timing.median:6.2f} {timing.best / fd:9.2f}x")
    print(f"(the FMU's x_ddot differs from fd_exact's by {results['check']:.3g}; the calls alternate between two "
          "states 1e-9 m apart)")
    ratio = results["fmi2SetContinuousStates+fmi2GetDerivatives"].best / fd
    return [Target("ME derivative evaluation / one forward-dynamics call (C)", ratio, None, ME_RATIO, True)]


# ------------------------------------------------------------------------------------------ part 3


def recorded_forces(fmi2: Path, duration: float, scratch: Path) -> dict[int, Path]:
    """fmusim input files of the forces and wrench that the C master recorded over ``duration`` s of paper case
    1's closed loop (one row per communication point), by FMI version: a column per element (2), or per array
    with its elements separated by spaces (3)."""
    record = run_c_loop(build_c_loop_master(_folder(scratch / "master-record")), fmi2, load_scenario(SCENARIO),
                        duration, H)
    tau, wrench = record.signals["tau"], record.signals["wrench"]
    columns = [*(f"tau[{i}]" for i in range(1, 7)), *(f"wrench[{i}]" for i in range(1, 7))]
    texts = {2: ["time," + ",".join(columns)], 3: ["time,tau,wrench"]}
    for k, t in enumerate(record.time):
        texts[2].append(",".join(map(repr, [float(t), *map(float, tau[k]), *map(float, wrench[k])])))
        texts[3].append(f"{float(t)!r},{' '.join(map(repr, map(float, tau[k])))},"
                        f"{' '.join(map(repr, map(float, wrench[k])))}")
    paths = {fmi: scratch / f"recorded-forces-fmi{fmi}.csv" for fmi in texts}
    for fmi, lines in texts.items():
        paths[fmi].write_text("\n".join(lines) + "\n")
    return paths


def fmusim_me(folders: dict[int, Path], duration: float, scratch: Path) -> list[Run]:
    """Part 3: fmusim ME with CVODE on each version's plant, under the holding forces (``duration`` s) and with
    paper case 1's plant under the recorded forces (:data:`RECORDED_DURATION`, or ``duration`` if shorter)."""
    if not FMUSIM.is_file():
        return []
    case = fmu_parameters(load_scenario(SCENARIO), H)["plant"]
    recorded_stop = min(duration, RECORDED_DURATION)
    recorded = recorded_forces(folders[2], recorded_stop, scratch)
    rows = []
    for fmi, folder in folders.items():
        pose = ["--output-variable", "x"] if fmi == 3 else [o for i in range(1, 7) for o in ("--output-variable", f"x[{i}]")]
        holding = folder / "plant-holding-forces.csv"
        for label, inputs, stop, extra in (
                ("holding forces, every variable recorded", holding, duration, []),
                ("holding forces, the pose x recorded", holding, duration, pose),
                (f"case 1's plant, recorded forces ({recorded_stop:g} s), x recorded", recorded[fmi], recorded_stop,
                 [*_start_values(case, fmi), *pose])):
            command = [str(FMUSIM), "--interface-type", "me", "--solver", "cvode", "--output-interval", repr(H),
                       "--input-file", str(inputs), "--output-file", str(scratch / "out.csv"), *extra,
                       str((folder / "Pus6Plant.fmu").resolve())]
            (wall, cpu), (setup_wall, setup_cpu) = (fmusim_times([*command[:1], "--stop-time", repr(end),
                                                                  *command[1:]], scratch) for end in (stop, H))
            rows.append(Run(f"FMI {fmi}.0, {label}", stop - H, wall - setup_wall, max(cpu - setup_cpu, 1e-9),
                            setup_wall))
    return rows


def _start_values(parameters: dict[str, float | int], fmi: int) -> list[str]:
    """fmusim ``--start-value`` options that set ``parameters`` (named per element, as in FMI 2.0); for FMI 3.0
    one option per variable, an array whole with its elements separated by spaces (fmusim's format)."""
    values: dict[str, list[str]] = {}
    for name, value in parameters.items():
        values.setdefault(name.split("[", 1)[0] if fmi == 3 else name, []).append(repr(value))
    return [item for name, given in values.items() for item in ("--start-value", name, " ".join(given))]


def print_fmusim(rows: list[Run]) -> list[Target]:
    """Part 3's table; returns its target rows."""
    if not rows:
        print(f"\n3. fmusim: {FMUSIM} is absent, skipped")
        return []
    print(f"\n{'3. fmusim ME, CVODE (default tolerance), output every 1 ms (best of 10)':<64} {'wall s':>7} {'x RT':>7} "
          f"{'x RT CPU':>8} {'setup s':>8}")
    for run in rows:
        print(f"{run.label:<64} {run.wall:7.3f} {run.factor:7.1f} {run.cpu_factor:8.1f} {run.setup:8.3f}")
    return [Target(f"fmusim ME CVODE, {run.label}, x real time", run.factor, run.cpu_factor, FMUSIM_FACTOR, False)
            for run in rows]


# ------------------------------------------------------------------------------------------ main


def print_targets(rows: list[Target]) -> None:
    """The targets of issue 22, item 7, with their numbers and verdicts (from wall time, from CPU time)."""
    print(f"\n{'target (issue 22, item 7)':<80} {'wall':>7} {'CPU':>7} {'required':>9}  verdict (wall, CPU)")
    for row in rows:
        cpu = "-" if row.cpu is None else format(row.cpu, ".3g")
        bound = ("<= " if row.at_most else ">= ") + format(row.required, "g")
        print(f"{row.label:<80} {row.wall:7.3g} {cpu:>7} {bound:>9}  {row.verdict(row.wall)}, {row.verdict(row.cpu)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time per closed-loop run (s)")
    parser.add_argument("--repeats", type=int, default=9, help="rounds of part 1, the two versions alternating (the best is shown)")
    parser.add_argument("--fmi2-dir", type=Path, help="folder with the FMI 2.0 native FMUs (default: build them)")
    parser.add_argument("--fmi3-dir", type=Path, help="folder with the FMI 3.0 native FMUs (default: build them)")
    parser.add_argument("--quick", action="store_true", help="a smoke run: 0.5 s loops, 2 rounds, short fmusim runs")
    args = parser.parse_args()
    duration, repeats = (0.5, 2) if args.quick else (args.duration, args.repeats)
    scratch = Path(tempfile.mkdtemp(prefix="pus6_bench_fmi3_"))
    try:
        folders = {fmi: given if given is not None else build(fmi, scratch)
                   for fmi, given in ((2, args.fmi2_dir), (3, args.fmi3_dir))}
        start_load = load_average()
        print(f"FMI 2.0 FMUs {folders[2]}, FMI 3.0 FMUs {folders[3]}; {SCENARIO}, h = {H * 1e3:g} ms; "
              f"load average {start_load} ({os.cpu_count()} cores)")
        runs, same = loops(folders, duration, repeats, scratch)
        targets = print_loops(runs, same)
        targets += print_model_exchange(model_exchange(folders[2], *ME_CALLS[args.quick], scratch))
        targets += print_fmusim(fmusim_me(folders, 0.5 if args.quick else FMUSIM_DURATION, scratch))
        print_targets(targets)
        print(f"\nload average at the end {load_average()} (at the start {start_load}): above ~1 the wall-clock "
              "numbers are pessimistic; the best of the repeats is what a quieter minute gave")
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
