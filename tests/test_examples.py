"""The scripts of examples/: each runs with a small duration, exits 0 and prints or writes what it says.

Each script is run as a user would, ``python examples/<script>.py ...`` in a fresh process
(under 30 s each once numba's caches are warm); the FMU example uses the session's native FMUs.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pus6.fmi import cosimulate
from pus6.inputs.trajectories import CsvTrajectory
from pus6.results import load_results
from pus6.scenario import load_scenario
from pus6.sweeps.table import read_table

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCRIPTS = ("fmu_with_fmpy.py", "custom_trajectory_csv.py", "small_sweep.py", "viewer_from_python.py")
#: Longest example script (lines).
MAX_LINES = 60


def run_example(script: str, *args: str | Path) -> str:
    """Run ``examples/<script>`` with ``args``; its standard output (fails, with its stderr, unless it exits 0)."""
    done = subprocess.run([sys.executable, str(EXAMPLES / script), *map(str, args)], check=False, capture_output=True,
                          text=True, timeout=600, cwd=EXAMPLES.parent)
    assert done.returncode == 0, f"{script} exited {done.returncode}:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def test_the_examples_folder_holds_exactly_the_documented_scripts():
    assert sorted(path.name for path in EXAMPLES.glob("*.py")) == sorted(SCRIPTS)


@pytest.mark.parametrize("script", SCRIPTS)
def test_each_example_is_short_documented_and_has_a_typed_main_with_help(script):
    source = (EXAMPLES / script).read_text()
    assert len(source.splitlines()) <= MAX_LINES
    tree = ast.parse(source)
    assert ast.get_docstring(tree), f"{script} has no module docstring"
    (main,) = [node for node in tree.body if isinstance(node, ast.FunctionDef) and node.name == "main"]
    assert main.returns is not None and all(arg.annotation is not None for arg in main.args.args), script
    assert "--duration" in run_example(script, "--help")


def test_fmu_with_fmpy_reproduces_pus6s_master_bit_for_bit(native_fmu_dir):
    out = run_example("fmu_with_fmpy.py", "--fmu-dir", native_fmu_dir, "--duration", "0.5")
    error = float(re.search(r"max position error (\S+) m", out).group(1))
    result = cosimulate(load_scenario("paper-case1"), step=1e-3, duration=0.5, fmu_dir=native_fmu_dir)
    master = np.abs(result.signals["x"][:, :3] - result.signals["x_d"][:, :3]).max()
    assert 0.0 < error < 1e-3
    assert error == master  # the same FMUs, the same calls in the same order: the same bits


def test_custom_trajectory_csv_writes_a_readable_trajectory_and_prints_the_metrics(tmp_path):
    out = run_example("custom_trajectory_csv.py", "--duration", "0.4", "--out", tmp_path)
    trajectory = CsvTrajectory.from_file(tmp_path / "trajectory.csv")
    assert trajectory.time_span == (0.0, 0.4)
    assert np.ptp(trajectory.evaluate(np.linspace(0.0, 0.4, 41)).x[:, 1]) > 5e-3  # the heave moves
    scenario = load_scenario(tmp_path / "csv-example.toml")
    assert scenario.duration == 0.4 and "trajectory.csv" in scenario.to_toml()
    assert "stable: True" in out
    assert 0.0 < float(re.search(r"max_abs_position_error_m: (\S+)", out).group(1)) < 1e-3


def test_small_sweep_runs_both_bandwidths_and_prints_the_table(tmp_path):
    out = run_example("small_sweep.py", "--duration", "0.1", "--workers", "1", "--bandwidths", "40", "120",
                      "--out", tmp_path)
    rows = sorted(read_table(tmp_path / "results.parquet"), key=lambda row: row["point"])
    assert [row["controller.digital-ade-nftsm.bandwidth"] for row in rows] == [40.0, 120.0]
    assert [row["status"] for row in rows] == ["ok", "ok"]
    # The faster design tracks better: the gain reached the controller.
    assert rows[1]["max_abs_position_error_m"] < rows[0]["max_abs_position_error_m"]
    assert "2 runs (0 failed) on 1 worker(s)" in out
    printed = [line.split() for line in out.splitlines()[2:]]
    assert [(float(cells[0]), cells[1]) for cells in printed] == [(40.0, "ok"), (120.0, "ok")]


def test_viewer_from_python_writes_the_results_folder_and_the_html_export(tmp_path):
    folder, html = tmp_path / "run", tmp_path / "run.html"
    out = run_example("viewer_from_python.py", "--duration", "0.3", "--out", folder, "--export", html, "--fps", "10")
    run = load_results(folder)
    assert run.time[-1] == pytest.approx(0.3) and run.metrics["scenario"] == "paper-case2"
    assert html.stat().st_size > 100_000
    assert html.read_text(errors="replace").lstrip().lower().startswith("<!doctype html")
    assert "plays from file://" in out
