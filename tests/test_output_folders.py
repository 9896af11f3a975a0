"""Output folders of ``pus6 run`` and ``pus6 inverse-dynamics``: checked before the work, never
overwritten silently, ``--overwrite`` replaces only pus6's files, default names are unique."""

from __future__ import annotations

import datetime
import json

import pytest

from pus6 import InputError
from pus6.cli import main
from pus6.results import RESULT_FILES
from pus6.results.folders import exclusive_folder, new_default_folder

RUN = ["run", "paper-case2", "--controller", "computed-torque", "--duration", "0.02"]


def _error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    return err


# ---------------------------------------------------------------------------- checked before the work
def test_an_existing_file_as_out_is_refused_before_simulating(tmp_path, capsys):
    target = tmp_path / "results.txt"
    target.write_text("mine")
    assert main([*RUN, "--out", str(target)]) == 2
    err = _error(capsys)
    assert err == f"pus6 run: error: output folder {target} is an existing file, not a folder; choose another --out"
    assert target.read_text() == "mine"  # untouched, and no progress bar: nothing was simulated


def test_a_folder_that_cannot_be_created_is_refused_before_simulating(tmp_path, capsys):
    (tmp_path / "plain-file").write_text("")
    target = tmp_path / "plain-file" / "results"
    assert main([*RUN, "--out", str(target)]) == 2
    assert _error(capsys) == f"pus6 run: error: cannot create the output folder {target}: not a directory"


def test_an_unwritable_folder_is_refused(tmp_path, monkeypatch):
    def denied(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    # The probe file is the check (root passes os.access on any folder); deny it as a read-only disc would.
    monkeypatch.setattr("pus6.results.folders.tempfile.TemporaryFile", denied)
    with (pytest.raises(InputError, match=r"output folder .* is not writable: permission denied"),
          exclusive_folder(tmp_path, RESULT_FILES, "pus6 run")):
        pass


def test_inverse_dynamics_checks_its_folder_before_computing(tmp_path, capsys):
    target = tmp_path / "file.csv"
    target.write_text("x")
    assert main(["inverse-dynamics", "--out", str(target)]) == 2
    assert "is an existing file, not a folder" in _error(capsys)


# ---------------------------------------------------------------------------- never overwritten silently
def test_a_folder_with_results_is_refused_unless_overwrite_which_removes_the_old_files(tmp_path, capsys):
    out = tmp_path / "run"
    assert main([*RUN, "--out", str(out), "--quiet"]) == 0
    assert (out / "forces.png").is_file()
    (out / "notes.txt").write_text("keep me")
    first = json.loads((out / "metrics.json").read_text())
    capsys.readouterr()

    assert main([*RUN, "--out", str(out), "--quiet", "--no-plots", "--step", "0.002"]) == 2
    err = _error(capsys)
    assert err.startswith(f"pus6 run: error: output folder {out} already holds results (")
    assert "pass --overwrite" in err
    assert json.loads((out / "metrics.json").read_text()) == first  # untouched

    assert main([*RUN, "--out", str(out), "--quiet", "--no-plots", "--step", "0.002", "--overwrite"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "notes.txt", "scenario.toml", "timeseries.csv"]
    assert json.loads((out / "metrics.json").read_text())["step_s"] == 0.002  # no stale PNG of the first run


def test_inverse_dynamics_refuses_its_own_old_results_and_overwrite_replaces_them(tmp_path, capsys):
    out = tmp_path / "id"
    args = ["inverse-dynamics", "--duration", "0.1", "--out", str(out)]
    assert main(args) == 0
    written = sorted(p.name for p in out.iterdir())
    assert len(written) == 7  # four CSV files, two figures, the summary
    capsys.readouterr()
    assert main(args) == 2
    assert "already holds results (fig3-driving-force-rotation.png" in _error(capsys)
    assert main([*args, "--overwrite"]) == 0
    assert sorted(p.name for p in out.iterdir()) == written


def test_an_empty_or_foreign_folder_is_accepted(tmp_path):
    (tmp_path / "notes.txt").write_text("")
    with exclusive_folder(tmp_path, RESULT_FILES, "pus6 run") as folder:
        assert folder == tmp_path
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]  # not created here: kept, lock gone


# ---------------------------------------------------------------------------- default names
def test_default_folders_are_unique_within_one_second(tmp_path):
    now = datetime.datetime(2025, 3, 1, 12, 0, 0)
    first = new_default_folder(tmp_path / "results", "paper-case1-nftsm", now)
    second = new_default_folder(tmp_path / "results", "paper-case1-nftsm", now)
    assert first.name == "paper-case1-nftsm-20250301-120000"
    assert second.name == "paper-case1-nftsm-20250301-120000-2"
    assert first.is_dir() and second.is_dir()


def test_two_runs_without_out_in_the_same_second_get_two_folders(tmp_path, monkeypatch, capsys):
    class FrozenClock(datetime.datetime):
        @classmethod
        def now(cls, tz=None):
            return cls(2025, 3, 1, 12, 0, 0)

    monkeypatch.setattr("pus6.results.folders.datetime.datetime", FrozenClock)
    monkeypatch.chdir(tmp_path)
    for _ in range(2):
        assert main([*RUN, "--quiet", "--no-plots"]) == 0
    names = sorted(p.name for p in (tmp_path / "results").iterdir())
    assert names == ["paper-case2-computed-torque-20250301-120000", "paper-case2-computed-torque-20250301-120000-2"]
