"""Seeded fuzzing of the native FMUs (issue 20): random FMI call sequences must never crash, hang or
get a wrong answer.

tests/native_fuzz.c (a C program that dlopens an FMU binary) runs reproducible random sequences of
FMI 2.0 calls on the plant, the controller and the scenario FMU: legal and illegal calls in any
order, values from plausible to NaN, inf, huge and negative, value references of the wrong type or
out of range, FMU states of another instance or FMU, freed, forged in memory or scribbled over, and
byte strings to deserialise (truncated, padded, random, another FMU's, a header field or an internal
index changed). It keeps a shadow of each instance's FMI state and checks every answer against the
rules of the layer (fmu_src/native/fmi2_layer.c): every illegal call gets fmi2Error and an error
message, a refused state or step leaves the variables unchanged. The program runs in subprocesses:
a crash (signal) or a hang (its per-sequence alarm, or the process timeout) is recorded with its
sequence number and the run goes on from the next sequence.

``PUS6_FUZZ_SEQUENCES`` (sequences per FMU, default 10,000: 30,000 in all, ~10 s) makes a larger run
and ``PUS6_FUZZ_SEED`` (default 20) another one, e.g.
``PUS6_FUZZ_SEQUENCES=100000 PUS6_FUZZ_SEED=7 pytest tests/test_fmu_fuzz.py -k finds_no_crash``.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from fmpy import read_model_description
from native_tools import Instance, build_native_fuzz, state_layout, unpack

from fmu_src.native.build import MAX_SUBSTEPS

SEED = int(os.environ.get("PUS6_FUZZ_SEED", "20"))
SEQUENCES = int(os.environ.get("PUS6_FUZZ_SEQUENCES", "10000"))
#: Sequences per FMU under valgrind (each ~50 calls, of them ~10 on FMU states).
VALGRIND_SEQUENCES = 150
SEQUENCE_TIMEOUT_S = 20
PROCESS_TIMEOUT_S = 600
FMUS = {"plant": "Pus6Plant", "controller": "Pus6Controller", "scenario": "Pus6Scenario"}
#: The FMU whose states and bytes each FMU is handed as foreign ones.
FOREIGN = {"plant": "controller", "controller": "plant", "scenario": "plant"}
#: Members of each model's ModelState the fuzzer changes in serialised states (ints: indices, counts,
#: flags, enums; doubles: values fed back into the next step), plus `initialised` and `time`.
FIELDS = {
    "Pus6Plant": (("exact",), ("x_ddot[0]",)),
    "Pus6Controller": (("kind", "exact", "supervised", "encoders", "started", "head", "count", "delay"),
                       ("estimate[0]", "k3[0]", "limit[0]", "readings[0][0]", "pose[0]", "rate[0]", "gain")),
    "Pus6Scenario": (("initialised_case",), ()),
}
#: Real variables whose stored value the fuzzer changes in serialised states.
REAL_FIELDS = {"Pus6Plant": ("x[1]", "x_dot[3]", "max_step"), "Pus6Controller": ("period", "x_meas[1]"),
               "Pus6Scenario": ("omega",)}
_CAUSALITY = {"parameter": "p", "input": "i", "output": "o", "local": "l", "calculatedParameter": "c",
              "independent": "x"}
_VARIABILITY = {"constant": "c", "fixed": "f", "tunable": "t", "discrete": "d", "continuous": "n"}


@dataclass
class FuzzReport:
    """What a fuzzer run found: counts of the last line, crashes and hangs by sequence number."""

    sequences: int = 0
    calls: int = 0
    errors: int = 0
    illegal: int = 0
    steps: int = 0
    violations: list[str] = field(default_factory=list)
    crashes: list[tuple[int, int]] = field(default_factory=list)  # (sequence, signal or exit code)
    hangs: list[int] = field(default_factory=list)

    def add_counts(self, line: str) -> None:
        numbers = dict(re.findall(r"(\w+) (-?\d+)", line))
        self.calls += int(numbers["calls"])
        self.errors += int(numbers["errors"])
        self.illegal += int(numbers["illegal"])
        self.steps += int(numbers["steps"])

    def summary(self) -> str:
        return (f"{self.sequences} sequences, {self.calls} calls ({self.steps} successful steps), {self.errors} "
                f"fmi2Error answers ({self.illegal} to illegal calls), {len(self.violations)} wrong answers, "
                f"{len(self.crashes)} crashes, {len(self.hangs)} hangs")


def run_fuzzer(command: list[str], first: int, count: int, timeout: float = PROCESS_TIMEOUT_S) -> FuzzReport:
    """Run ``command + [first, count, per-sequence timeout]`` (the driver's arguments up to the
    seed, then its foreign FMU, see tests/native_fuzz.c) until all sequences ran: after a crash or a
    hang in sequence k, again from k + 1. Returns what it found."""
    report = FuzzReport()
    start, end = first, first + count
    while start < end:
        args = [*command[:4], str(start), str(end - start), str(SEQUENCE_TIMEOUT_S), *command[4:]]
        child = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                 start_new_session=True)
        try:
            out, err = child.communicate(timeout=timeout)
            hung = False
        except subprocess.TimeoutExpired:
            os.killpg(child.pid, signal.SIGKILL)
            out, err = child.communicate()
            hung = True
        lines = out.splitlines()
        report.violations += [line for line in lines if line.startswith("VIOLATION")]
        progress = [line for line in lines if line.startswith("seq ")]
        finished = [line for line in lines if line.startswith("sequences ")]
        if child.returncode == 0 and finished and not hung:
            report.add_counts(finished[-1])
            report.sequences += end - start
            return report
        if not progress:  # failed before its first sequence: the set-up is broken
            raise AssertionError(f"fuzzer exited with {child.returncode} before any sequence:\n{err[-2000:]}")
        last = int(progress[-1].split()[1])
        report.add_counts(progress[-1])  # the counts before the sequence that did not end
        if hung or any(line.startswith("HANG") for line in lines):
            report.hangs.append(last)
        else:
            report.crashes.append((last, child.returncode))
        report.sequences += last - start + 1
        start = last + 1
    return report


def _description(fmu: Path, out: Path, hints: dict[str, list[float]], steps: list[float]) -> Path:
    """The driver's description of ``fmu`` (variables, plausible values, step sizes, state layout)."""
    md = read_model_description(str(fmu))
    identifier = md.coSimulation.modelIdentifier
    ints, doubles = FIELDS[identifier]
    layout = state_layout(fmu, out, ints, doubles)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    lines = [f"identifier {identifier}", f"guid {md.guid}", f"modelexchange {int(md.modelExchange is not None)}"]
    for v in md.modelVariables:
        start = float(v.start) if v.start is not None else 0.0
        lines.append(f"var {v.valueReference} {'R' if v.type == 'Real' else 'I'} {_CAUSALITY[v.causality]} "
                     f"{_VARIABILITY[v.variability]} {start!r}")
    lines += [f"hint {vr[name]} " + " ".join(repr(float(x)) for x in values) for name, values in hints.items()]
    lines += [f"step {h!r}" for h in steps]
    if "max_step" in vr:
        lines.append(f"maxstep {vr['max_step']} {MAX_SUBSTEPS}")
    lines.append("layout " + " ".join(str(layout[k]) for k in ("size", "header", "time", "initialised", "real",
                                                                "integer")))
    lines += [f"intfield {layout[name]} {name}" for name in ("initialised", *ints)]
    lines += [f"doublefield {layout[name]} {name}" for name in ("time", *doubles)]
    lines += [f"doublefield {layout['real'] + 8 * vr[name]} {name}" for name in REAL_FIELDS[identifier]]
    path = out / f"{identifier}.desc"
    path.write_text("\n".join(lines) + "\n")
    return path


def _hints(native_fmu_dir: Path) -> dict[str, dict[str, list[float]]]:
    """Plausible values: the plant at rest at its initial pose gives the controller's inputs; the
    integer parameters' valid values (and one beyond); forces that make the plant move."""
    plant = Instance(native_fmu_dir / "Pus6Plant.fmu", "hints")
    plant.initialise()
    x = plant.get(*(f"x[{i}]" for i in range(1, 7)))
    d = plant.get(*(f"d[{i}]" for i in range(1, 7)))
    plant.close()
    controller: dict[str, list[float]] = {}
    for i in range(6):
        controller[f"x[{i + 1}]"] = controller[f"x_d[{i + 1}]"] = [x[i]]
        controller[f"d_meas[{i + 1}]"] = [d[i]]
    controller.update({"controller_kind": list(range(6)), "feedback": [0, 1, 1], "delay_samples": [0, 1, 2, 3, 100],
                       "supervisor": [0, 1], "euler_rates": [0, 1], "estop": [0.0, 1.0]})
    plant_hints = {"euler_rates": [0, 1], "max_step": [1e-3, 2.5e-4]}
    plant_hints.update({f"tau[{i}]": [0.0, 0.0, 0.0, 500.0, -5000.0] for i in range(1, 7)})
    return {"Pus6Plant": plant_hints, "Pus6Controller": controller, "Pus6Scenario": {"case": [0, 1, 2, 3]}}


#: Step sizes a host would take (the controller's is its period; the fuzzer adds absurd ones).
STEPS = {"Pus6Plant": [1e-3, 5e-4, 1e-2], "Pus6Controller": [1e-3], "Pus6Scenario": [1e-3, 1e-2]}


@pytest.fixture(scope="module")
def fuzz(native_fmu_dir, tmp_path_factory) -> dict[str, list[str]]:
    """For each FMU name, the driver's command up to its seed plus the foreign FMU's binary and
    description (see :func:`run_fuzzer`)."""
    out = tmp_path_factory.mktemp("fuzz")
    driver = build_native_fuzz(out)
    hints = _hints(native_fmu_dir)
    targets = {}
    for name, identifier in FMUS.items():
        fmu = native_fmu_dir / f"{identifier}.fmu"
        binary = unpack(fmu, out / identifier) / "binaries" / "linux64" / f"{identifier}.so"
        targets[name] = (str(binary), str(_description(fmu, out, hints[identifier], STEPS[identifier])))
    return {name: [str(driver), *targets[name], str(SEED), *targets[FOREIGN[name]]] for name in FMUS}


@pytest.mark.parametrize("name", list(FMUS))
def test_fuzzer_finds_no_crash_hang_or_wrong_answer(fuzz, name):
    report = run_fuzzer(fuzz[name], 0, SEQUENCES)
    print(f"{FMUS[name]}: {report.summary()}")
    assert report.sequences == SEQUENCES
    assert not report.crashes and not report.hangs, report.summary() + f" (sequences of seed {SEED}: crashes "\
        f"{report.crashes}, hangs {report.hangs})"
    assert not report.violations, "\n".join(report.violations[:20])
    assert report.illegal > SEQUENCES  # the sequences did try illegal calls, and each got fmi2Error
    assert report.calls > 20 * SEQUENCES and report.steps > SEQUENCES  # and they did reach the stepping phase


@pytest.mark.parametrize("name", list(FMUS))
def test_valgrind_finds_no_invalid_access(fuzz, name):
    """A sample of the sequences (forged, foreign, freed, scribbled and truncated states among them)
    under valgrind's memcheck: no invalid read or write, no use of uninitialised memory, no leak."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (./run setup installs it as root: apt-get install valgrind)")
    command = fuzz[name]  # driver, binary, description, seed, then the foreign FMU's
    args = [valgrind, "-q", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite",
            *command[:4], "0", str(VALGRIND_SEQUENCES), str(SEQUENCE_TIMEOUT_S * 20), *command[4:]]
    done = subprocess.run(args, capture_output=True, text=True, timeout=PROCESS_TIMEOUT_S, check=False)
    assert done.returncode == 0, done.stderr[-4000:]
    assert "Invalid" not in done.stderr and "uninitialised" not in done.stderr, done.stderr[-4000:]
    last = done.stdout.splitlines()[-1]
    assert last.startswith(f"sequences {VALGRIND_SEQUENCES} ") and last.endswith(" violations 0"), last
    print(f"{FMUS[name]} under valgrind: {last}")


def test_the_harness_goes_on_after_a_crash_and_a_hang(tmp_path):
    """run_fuzzer records a crash (a signal) and a hang (the driver's alarm, or the process
    timeout) with their sequence numbers and resumes at the next sequence."""
    fake = tmp_path / "fake_driver.py"
    fake.write_text(
        "import os, signal, sys, time\n"
        "first, count = int(sys.argv[3]), int(sys.argv[4])\n"
        "for k in range(first, first + count):\n"
        "    print(f'seq {k} calls {10 * k} errors {k} illegal {k} steps {k} violations 0', flush=True)\n"
        "    if k == 3: os.kill(os.getpid(), signal.SIGSEGV)\n"
        "    if k == 5: print('HANG seq 5', flush=True); sys.exit(3)\n"
        "    if k == 7: time.sleep(60)\n"
        "print(f'sequences {count} calls 1 errors 1 illegal 1 steps 1 violations 0')\n")
    report = run_fuzzer([sys.executable, str(fake), "description", "seed"], 0, 10, timeout=2)
    assert report.crashes == [(3, -signal.SIGSEGV)]
    assert report.hangs == [5, 7]
    assert report.sequences == 10
