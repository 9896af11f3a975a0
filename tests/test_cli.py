"""Tests of the pus6 command line: help, version, inverse-dynamics outputs and error handling."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pus6
from pus6.cli import build_parser, main
from pus6.inputs.trajectories import paper_section52
from pus6.tables import indexed_names

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PAPER_OUTPUTS = [
    *(f"trajectory-{n}.csv" for n in range(1, 5)),
    "fig3-driving-force-rotation.png",
    "fig4-driving-force-translation.png",
    "inverse-dynamics-summary.json",  # written last, with the record of the other files
]
#: A short run keeps the tests fast; the physics is tested in test_section51.py.
SHORT_RUN = ["--duration", "0.5", "--dt", "0.1"]


def subcommand_names() -> list[str]:
    actions = [a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return sorted(actions[0].choices)


@pytest.mark.parametrize("command", [[], *([name] for name in subcommand_names())], ids=lambda c: " ".join(c) or "pus6")
def test_help_works_for_every_command(command, capsys):
    with pytest.raises(SystemExit) as info:
        main([*command, "--help"])
    assert info.value.code == 0
    assert f"usage: pus6 {' '.join(command)}".strip() in capsys.readouterr().out


def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"pus6 {pus6.__version__}"


def test_a_command_is_required(capsys):
    with pytest.raises(SystemExit) as info:
        main([])
    assert info.value.code == 2
    assert "required" in capsys.readouterr().err


def assert_paper_outputs(folder: Path, rows: int) -> None:
    assert sorted(p.name for p in folder.iterdir()) == sorted(PAPER_OUTPUTS)
    for name in PAPER_OUTPUTS:
        path = folder / name
        if name.endswith(".json"):
            assert json.loads(path.read_text())["complete"] is True
        elif name.endswith(".png"):
            assert path.read_bytes()[:8] == PNG_SIGNATURE
        else:
            lines = path.read_text().splitlines()
            header = ["time", *indexed_names("x"), *indexed_names("d"), "condition", *indexed_names("tau")]
            assert lines[0].split(",") == header
            assert len(lines) == rows + 1


def test_inverse_dynamics_writes_csvs_figures_and_summary(tmp_path, capsys):
    out = tmp_path / "id"
    assert main(["inverse-dynamics", *SHORT_RUN, "--out", str(out)]) == 0
    assert_paper_outputs(out, rows=6)
    printed = capsys.readouterr().out
    assert "max |tau| per motor (N):" in printed
    assert "max |tau(1) - swap(tau(2))|" in printed and "max |tau(3) - swap(tau(4))|" in printed
    assert str(out) in printed


def test_python_dash_m_pus6_runs_inverse_dynamics(tmp_path):
    out = tmp_path / "id"
    completed = subprocess.run(
        [sys.executable, "-m", "pus6", "inverse-dynamics", *SHORT_RUN, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,  # a first run after a kernel edit compiles for about a minute
    )
    assert completed.returncode == 0, completed.stderr
    assert_paper_outputs(out, rows=6)
    assert "mirror symmetry" in completed.stdout


def test_user_trajectory_file(tmp_path, capsys):
    source = paper_section52().to_csv(tmp_path / "wave.csv", np.linspace(0.0, 1.0, 11), derivatives=False)
    out = tmp_path / "id"
    assert main(["inverse-dynamics", "--trajectory", str(source), "--dt", "0.05", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "inverse-dynamics-summary.json", "wave-driving-force.png", "wave-inverse-dynamics.csv"
    ]
    assert len((out / "wave-inverse-dynamics.csv").read_text().splitlines()) == 21 + 1
    printed = capsys.readouterr().out
    assert "wave.csv" in printed and "mirror symmetry" not in printed


def test_bad_trajectory_file_exits_2_naming_the_file(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,x[1],x[2]\n0,0,0.42\n")
    assert main(["inverse-dynamics", "--trajectory", str(bad), "--out", str(tmp_path / "id")]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "x[3]" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_bad_trajectory_file_exits_2_in_a_subprocess(tmp_path):
    completed = subprocess.run(
        [sys.executable, "-m", "pus6", "inverse-dynamics", "--trajectory", str(tmp_path / "missing.csv")],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert completed.returncode == 2
    assert "missing.csv: trajectory file not found" in completed.stderr
    assert "Traceback" not in completed.stderr
    assert not (tmp_path / "results").exists()


def test_unreachable_trajectory_exits_2(tmp_path, capsys):
    far = tmp_path / "far.csv"
    far.write_text("time,x[1],x[2],x[3],x[4],x[5],x[6]\n" + "".join(f"{t},{0.5 * t},0.42,0,0,0,0\n" for t in range(5)))
    assert main(["inverse-dynamics", "--trajectory", str(far), "--out", str(tmp_path / "id")]) == 2
    err = capsys.readouterr().err
    assert "trajectory far.csv at t = 1 s" in err and "unreachable" in err


def test_params_file_changes_the_model(tmp_path, capsys):
    heavy = tmp_path / "heavy.toml"
    pus6.MechanismParameters.paper().replace(payload_mass=8.0).to_toml(heavy)
    assert main(["inverse-dynamics", *SHORT_RUN, "--params", str(heavy), "--out", str(tmp_path / "heavy")]) == 0
    assert main(["inverse-dynamics", *SHORT_RUN, "--out", str(tmp_path / "light")]) == 0
    tau = {
        name: np.loadtxt(tmp_path / name / "trajectory-3.csv", delimiter=",", skiprows=1)[:, -6:]
        for name in ("heavy", "light")
    }
    np.testing.assert_allclose(tau["heavy"].sum(axis=1)[0] - tau["light"].sum(axis=1)[0], 8.0 * 9.80665, rtol=1e-9)


def test_bad_params_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[mechanism]\nlink_mass = -1.0\n")
    assert main(["inverse-dynamics", *SHORT_RUN, "--params", str(bad), "--out", str(tmp_path / "id")]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "link_mass" in err
