"""Ctrl+C and SIGTERM during ``pus6 run``: the run stops between samples, the results up to the
last sample are written and the command exits with 128 + the signal number, in one line.

The command-line tests start ``pus6 run`` in a child process, wait until its progress bar shows
that the sample loop runs, send the signal and check the exit status, the messages and the
results folder.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from test_fmu import fmu_dir  # noqa: F401 (fixture: the FMUs of the current sources, built once)

from pus6.results import load_results
from pus6.scenario import load_scenario
from pus6.sim.compiled.runner import chunk_samples
from pus6.sim.interrupt import StopRequest, exit_status, interrupted_reason

REPO = Path(__file__).resolve().parent.parent
FIGURES = {"disturbance-estimate.png", "forces.png", "tracking-error.png", "trajectory.png"}


# ---------------------------------------------------------------------------- the stop flag
def test_a_signal_inside_the_block_only_sets_the_flag_and_a_second_one_raises():
    previous = signal.getsignal(signal.SIGINT)
    with StopRequest() as stop:
        assert not stop() and stop.exit_status is None
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.01)  # the handler runs at the next bytecode boundary
        assert stop() and stop.signal == signal.SIGTERM and stop.exit_status == 143
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.5)
    assert signal.getsignal(signal.SIGINT) is previous
    assert exit_status(signal.SIGINT) == 130


def test_simulate_polls_the_stop_flag_between_chunks():
    """A stop request during a chunk of the compiled loop ends the run when that chunk is done: after the
    first chunk of a 2-s run (pus6.sim.compiled.runner.chunk_samples: 500 samples), not at its end."""
    scenario = load_scenario("paper-case2").with_overrides(duration=2.0, controller="computed-torque")
    stop = StopRequest()
    calls = []

    def observe(t, values):
        calls.append(t)
        if len(calls) == 40:
            stop.request()

    chunk = chunk_samples(2001)
    result = scenario.run(observer=observe, stop=stop)
    assert result.time.size == chunk == 500 and not result.stable
    assert result.failure == interrupted_reason(result.time[-1]) == "interrupted at t = 0.499 s"
    full = scenario.run()
    np.testing.assert_array_equal(result.signals["x"], full.signals["x"][:chunk])


def test_a_stop_before_the_first_sample_records_nothing():
    stop = StopRequest()
    stop.request(signal.SIGTERM)
    result = load_scenario("paper-case1").with_overrides(duration=0.01).run(stop=stop)
    assert result.time.size == 0 and result.failure == "interrupted before the first sample"


# ---------------------------------------------------------------------------- the command
def _interrupt_run(args: list[str], signum: int, cwd: Path, wait_after_start: float = 0.5):
    """Start ``pus6 run ARGS``, send ``signum`` once the sample loop reports progress, and
    return (exit status, stdout, stderr)."""
    child = subprocess.Popen(
        [sys.executable, "-m", "pus6", "run", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(child.stderr), daemon=True)
    reader.start()
    deadline = time.monotonic() + 300.0
    while not any("%" in line for line in lines) and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert child.poll() is None, "".join(lines)
    time.sleep(wait_after_start)
    child.send_signal(signum)
    out = child.stdout.read()
    status = child.wait(timeout=120)
    reader.join(timeout=10)
    return status, out, "".join(lines)


def _check_interrupted_results(folder: Path, status: int, out: str, err: str, signum: int, duration: float) -> None:
    assert status == 128 + signum, err
    assert "Traceback" not in err and "Fatal" not in err and "fmi2" not in err, err
    last = err.strip().splitlines()[-1]
    name = signal.Signals(signum).name
    match = re.fullmatch(rf"pus6 run: {name}: interrupted at t = ([0-9.]+) s; results up to then in (.+)", last)
    assert match, last
    assert Path(match.group(2)) == folder
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics["stable"] is False and metrics["failure"] == f"interrupted at t = {match.group(1)} s"
    run = load_results(folder)
    assert run.time.size == metrics["samples"] > 0
    assert run.time[-1] == pytest.approx(float(match.group(1)), abs=1e-9)  # the last sample written
    assert 0.0 < run.time[-1] < duration - 1.0  # stopped well before the end of the run
    assert FIGURES <= {p.name for p in folder.iterdir()}
    assert f"STOPPED EARLY after the sample at t = {match.group(1)} s" in out


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_an_in_process_run_keeps_the_results(tmp_path, signum):
    folder = tmp_path / "stopped"
    # 500 s (several seconds of the compiled loop): the signal, sent 0.5 s after the first progress report,
    # lands before the end even on a fast, quiet machine (a 50-s run once ended first)
    status, out, err = _interrupt_run(["paper-case1", "--duration", "500", "--out", str(folder)], signum, tmp_path)
    _check_interrupted_results(folder, status, out, err, signum, 500.0)


def test_sigint_during_a_run_through_the_fmus_keeps_the_results(tmp_path, fmu_dir):
    """With --fmu the signal used to land inside an FMU call (fmi2GetReal failed ... Fatal py
    exception, nothing written); the master now stops between communication steps."""
    folder = tmp_path / "stopped-fmu"
    status, out, err = _interrupt_run(
        ["paper-case1", "--duration", "200", "--fmu", "--fmu-dir", str(fmu_dir), "--out", str(folder)], signal.SIGINT,
        tmp_path,
    )
    _check_interrupted_results(folder, status, out, err, signal.SIGINT, 200.0)
