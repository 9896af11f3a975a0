"""Tests of ``pus6 run``: a short run of a paper case, overrides, default folder and errors."""

from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from pus6.cli import main
from pus6.results import load_results
from pus6.scenario import Scenario

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
FIGURES = ["disturbance-estimate.png", "forces.png", "tracking-error.png", "trajectory.png"]


def test_short_paper_case1_run_writes_the_results_folder(tmp_path, capsys):
    out = tmp_path / "case1"
    assert main(["run", "paper-case1", "--duration", "0.2", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["timeseries.csv", "metrics.json", "scenario.toml", *FIGURES]
    )
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == PNG_SIGNATURE

    lines = (out / "timeseries.csv").read_text().splitlines()
    assert len(lines) == 1 + 201 and lines[0].startswith("time,x[1],")
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["scenario"] == "paper-case1" and metrics["samples"] == 201 and metrics["stable"] is True
    assert metrics["duration_s"] == pytest.approx(0.2)
    assert metrics["max_abs_position_error_m"] < 0.0045  # the paper's number, to beat
    scenario = Scenario.from_text((out / "scenario.toml").read_text())
    assert (scenario.name, scenario.duration, scenario.controller_kind) == ("paper-case1", 0.2, "digital-ade-nftsm")

    table = captured.out
    assert "this run" in table and "max |position error| (m)" in table
    assert "paper" not in table.splitlines()[1]  # 0.2 s is not the paper's 50 s run: nothing to compare
    assert f"results: {out}" in table
    assert "100%" in captured.err  # progress on stderr

    run = load_results(out)
    np.testing.assert_allclose(run.signals["x"][0], [0, 0.42, 0, 0, 0, 0])


def test_overrides_and_default_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    args = ["run", "paper-case2", "--controller", "computed-torque", "--step", "0.002", "--duration", "0.1"]
    assert main([*args, "--no-plots", "--quiet"]) == 0
    captured = capsys.readouterr()
    (folder,) = (tmp_path / "results").iterdir()
    assert folder.name.startswith("paper-case2-computed-torque-")
    assert f"results: {folder.relative_to(tmp_path)}" in captured.out
    assert captured.err == ""
    metrics = json.loads((folder / "metrics.json").read_text())
    assert (metrics["controller_kind"], metrics["step_s"], metrics["samples"]) == ("computed-torque", 0.002, 51)
    assert (
        "# overrides: controller = computed-torque, step = 0.002, duration = 0.1"
        in (folder / "scenario.toml").read_text()
    )


def test_continuous_mode(tmp_path, capsys):
    out = tmp_path / "cont"
    assert (
        main(
            [
                "run",
                "paper-case1",
                "--mode",
                "continuous",
                "--duration",
                "0.02",
                "--out",
                str(out),
                "--no-plots",
                "--quiet",
            ]
        )
        == 0
    )
    assert json.loads((out / "metrics.json").read_text())["mode"] == "continuous"


def test_a_run_that_stops_early_exits_1_and_still_writes(tmp_path, capsys):
    path = tmp_path / "far.toml"
    path.write_text(
        textwrap.dedent(
            """
            duration = 0.1
            [trajectory]
            kind = "sinusoid"
            offset = [0.0, 0.62, 0.0, 0.0, 0.0, 0.0]
            [initial]
            x = [0.0, 0.42, 0.0, 0.0, 0.0, 0.0]
            """
        )
    )
    out = tmp_path / "far"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 1
    captured = capsys.readouterr()
    assert "STOPPED EARLY" in captured.out and "divergence limit" in captured.err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["stable"] is False and metrics["samples"] == 0 and metrics["max_abs_force_N"] is None


@pytest.mark.parametrize(
    "args, message",
    [
        (["no-such-scenario"], r"no scenario file or built-in scenario named 'no-such-scenario'"),
        (["paper-case1", "--duration", "0.2005"], r"key 'duration': 0.2005 s is not a whole number of steps"),
    ],
)
def test_errors_are_one_line_with_exit_2(args, message, capsys):
    assert main(["run", *args, "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pus6 run: error: ") and "\n" not in err
    assert re.search(message, err)


def test_bad_option_values_are_rejected_by_argparse(capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", "paper-case1", "--controller", "pid"])
    assert info.value.code == 2
    assert "invalid choice: 'pid'" in capsys.readouterr().err


def test_help_describes_the_command(capsys):
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = capsys.readouterr().out
    for word in ("SCENARIO", "paper-case1", "--controller", "--step", "--mode", "--duration", "--out", "metrics.json"):
        assert word in out


def test_the_first_run_of_a_version_says_it_compiles_the_kernels(tmp_path, monkeypatch, capsys):
    """An empty cache of this version of the sources (a fresh install): ``pus6 run`` says it compiles,
    and where; with the cache filled it says nothing of it."""
    from pus6 import _jit

    args = ["run", "paper-case1", "--duration", "0.01", "--no-plots", "--out"]
    monkeypatch.setattr("pus6.cli.run.kernels_cached", lambda: False)
    assert main([*args, str(tmp_path / "a")]) == 0
    assert f"compiles its kernels into {_jit.cache_dir()} (1-2 minutes, once)" in capsys.readouterr().err
    monkeypatch.setattr("pus6.cli.run.kernels_cached", lambda: True)
    assert main([*args, str(tmp_path / "b")]) == 0
    assert "compiles its kernels" not in capsys.readouterr().err

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))  # last: no kernel is compiled from here on
    assert not _jit.kernels_cached()
    index = Path(_jit.cache_dir()) / "pus6" / "model" / "dynamics.forward_dynamics-10.py311.nbi"
    index.parent.mkdir(parents=True)
    index.write_bytes(b"")
    assert _jit.kernels_cached()
