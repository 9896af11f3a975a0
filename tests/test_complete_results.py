"""Nothing claimed that did not happen (issue 20, items 1 and 2): results folders written complete or
not at all and checked when read (``load_results``, ``pus6 view``), and one writer per output folder
(``.pus6.lock``)."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from pus6.cli import main
from pus6.errors import InputError, OutputWriteError, StaleLockWarning, UnverifiedResultsWarning
from pus6.results import METRICS, SCENARIO, TIMESERIES, load_results, save_run, write_results
from pus6.results.folder_lock import LOCK_FILE, STALE_AFTER, locked_folder
from pus6.scenario import load_scenario

RUN = ["run", "paper-case2", "--controller", "computed-torque", "--duration", "0.02", "--quiet", "--no-plots"]
#: A short paper-case2 run: 51 samples.
SAMPLES = 51
REFUSED = "the run folder is incomplete or was changed; pass force=True / --force to read it anyway"


def _error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    return err


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> Path:
    """A results folder of a short run (51 samples, no figures), to copy and damage."""
    folder = tmp_path_factory.mktemp("complete") / "run"
    scenario = load_scenario("paper-case2").with_overrides(duration=0.05)
    save_run(folder, scenario, scenario.run(), with_plots=False)
    return folder


@pytest.fixture
def run_folder(written, tmp_path) -> Path:
    return Path(shutil.copytree(written, tmp_path / "run"))


@pytest.fixture
def small_disk(tmp_path):
    """A 2-MB tmpfs (root only): a disk that fills up."""
    if os.geteuid() != 0:
        pytest.skip("needs root to mount a 2-MB tmpfs (a full disk)")
    disk = tmp_path / "disk"
    disk.mkdir()
    mount = ["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(disk)]
    mounted = subprocess.run(mount, check=False, capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"mounting a tmpfs is not permitted here: {mounted.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "--lazy", str(disk)], check=False)


# ---------------------------------------------------------------------------- complete or nothing
def test_metrics_json_is_written_last_with_a_record_of_every_file(run_folder):
    record = json.loads((run_folder / METRICS).read_text())
    assert record["complete"] is True and record["samples"] == SAMPLES
    assert sorted(record["files"]) == [SCENARIO, TIMESERIES]
    series = record["files"][TIMESERIES]
    assert series["rows"] == SAMPLES and series["bytes"] == (run_folder / TIMESERIES).stat().st_size
    assert series["sha256"] == hashlib.sha256((run_folder / TIMESERIES).read_bytes()).hexdigest()
    back = load_results(run_folder)
    assert back.unverified == "" and "files" not in back.metrics and "complete" not in back.metrics


def test_a_full_disk_names_the_file_and_the_free_space_and_leaves_no_claim(small_disk, capsys):
    out = small_disk / "r"
    assert main(["run", "paper-case1", "--out", str(out), "--quiet"]) == 2
    err = _error(capsys)
    assert re.fullmatch(
        rf"pus6 run: error: cannot write {re.escape(str(out))}/[\w.-]+: no space left on device "
        r"\([0-9.]+ (bytes|kB|MB) free of [0-9.]+ MB on its file system\)",
        err,
    ), err
    assert not (out / METRICS).exists()
    assert list(small_disk.iterdir()) == []  # the files written were removed, then the folder it created


def test_a_failed_write_removes_the_files_written_and_an_old_claim(run_folder, monkeypatch):
    def full(path, columns, format="csv"):
        Path(path).write_bytes(b"time,x[1]\n0.0,")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("pus6.results.run_folder.write_timeseries", full)
    (run_folder / "notes.txt").write_text("mine")
    result = load_results(run_folder).result
    with pytest.raises(OutputWriteError, match=rf"cannot write {re.escape(str(run_folder / TIMESERIES))}: "
                       r"no space left on device \(.* free of .* on its file system\)") as raised:
        write_results(run_folder, result, {"stable": True}, "duration = 1.0\n")
    assert raised.value.errno == 28
    assert sorted(p.name for p in run_folder.iterdir()) == ["notes.txt"]  # no old metrics.json claims it


def test_a_file_that_cannot_be_removed_leaves_the_folder_marked_incomplete(run_folder, monkeypatch):
    def full(path, columns, format="csv"):
        raise OSError(28, "No space left on device")

    unlink = Path.unlink

    def stuck(self, missing_ok=False):
        if self.name == SCENARIO:
            raise PermissionError(13, "Permission denied")
        unlink(self, missing_ok=missing_ok)

    result = load_results(run_folder).result
    monkeypatch.setattr("pus6.results.run_folder.write_timeseries", full)
    monkeypatch.setattr(Path, "unlink", stuck)
    with pytest.raises(OutputWriteError):
        write_results(run_folder, result, {"stable": True}, "duration = 1.0\n")
    monkeypatch.undo()
    record = json.loads((run_folder / METRICS).read_text())
    assert record["complete"] is False and "left behind: scenario.toml" in record["write_error"]
    with pytest.raises(InputError, match=rf"says the folder is incomplete: cannot write .*{TIMESERIES}.*: {REFUSED}"):
        load_results(run_folder)


# ---------------------------------------------------------------------------- checked when read
def test_a_truncated_time_series_is_refused_with_the_reason(run_folder):
    lines = (run_folder / TIMESERIES).read_text().splitlines(keepends=True)
    (run_folder / TIMESERIES).write_text("".join(lines[:21]))  # head -21: a row boundary
    message = f"{run_folder / TIMESERIES} has 20 rows, metrics.json says {SAMPLES}: {REFUSED}"
    with pytest.raises(InputError) as refused:
        load_results(run_folder)
    assert str(refused.value) == message
    forced = load_results(run_folder, force=True)
    assert forced.time.size == 20 and forced.unverified == message.split(": the run folder")[0]


def test_a_changed_byte_or_a_missing_file_is_refused(run_folder):
    series = bytearray((run_folder / TIMESERIES).read_bytes())
    at = series.rindex(b"1")
    series[at : at + 1] = b"2"  # the same size, the same rows
    (run_folder / TIMESERIES).write_bytes(bytes(series))
    with pytest.raises(InputError, match=rf"timeseries.csv does not match its SHA-256 in metrics.json: {REFUSED}"):
        load_results(run_folder)
    assert load_results(run_folder, force=True).unverified.endswith("does not match its SHA-256 in metrics.json")
    (run_folder / SCENARIO).unlink()
    with pytest.raises(InputError, match=rf"scenario.toml is missing, metrics.json lists it: {REFUSED}"):
        load_results(run_folder, force=False)


def test_a_parquet_table_cut_short_is_refused(tmp_path):
    scenario = load_scenario("paper-case2").with_overrides(duration=0.05)
    folder = tmp_path / "pq"
    save_run(folder, scenario, scenario.run(), with_plots=False, format="parquet")
    path = folder / "timeseries.parquet"
    size = path.stat().st_size
    path.write_bytes(path.read_bytes()[: size // 2])
    with pytest.raises(InputError, match=rf"timeseries.parquet has {size // 2} bytes, metrics.json says {size}"):
        load_results(folder)


def test_a_folder_written_before_the_record_loads_with_a_warning(run_folder):
    record = json.loads((run_folder / METRICS).read_text())
    del record["files"], record["complete"]
    (run_folder / METRICS).write_text(json.dumps(record))
    with pytest.warns(UnverifiedResultsWarning, match="has no record of the files .* cannot be verified"):
        back = load_results(run_folder)
    assert back.time.size == SAMPLES and "cannot be verified" in back.unverified


# ---------------------------------------------------------------------------- the viewer
def test_the_viewer_refuses_a_truncated_run_and_labels_it_with_force(run_folder, tmp_path, capsys):
    from viewer.cli import main as viewer_main

    lines = (run_folder / TIMESERIES).read_text().splitlines(keepends=True)
    (run_folder / TIMESERIES).write_text("".join(lines[:21]))
    page = tmp_path / "run.html"
    assert main(["view", str(run_folder), "--export", str(page)]) == 2
    err = _error(capsys)
    assert err == f"pus6 view: error: {run_folder / TIMESERIES} has 20 rows, metrics.json says {SAMPLES}: {REFUSED}"
    assert not page.exists()
    assert main(["view", str(run_folder), "--export", str(page), "--force"]) == 0
    assert "showing an unverified run" in capsys.readouterr().out
    html = page.read_text()
    assert "Unverified run" in html and "[unverified]" in html and "has 20 rows, metrics.json says 51" in html
    page.unlink()
    assert viewer_main([str(run_folder), "--export", str(page)]) == 2  # python -m viewer: the same
    assert viewer_main([str(run_folder), "--export", str(page), "--force"]) == 0 and page.is_file()


# ---------------------------------------------------------------------------- inverse dynamics, workspace
def test_inverse_dynamics_leaves_nothing_when_a_figure_cannot_be_written(tmp_path, monkeypatch, capsys):
    savefig = Figure.savefig

    def full(self, path, *args, **kwargs):
        if "fig4" in str(path):
            raise OSError(28, "No space left on device")
        savefig(self, path, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", full)
    out = tmp_path / "id"
    assert main(["inverse-dynamics", "--duration", "0.5", "--dt", "0.1", "--out", str(out)]) == 2
    err = _error(capsys)
    assert f"cannot write {out / 'fig4-driving-force-translation.png'}: no space left on device (" in err
    assert "free of" in err and not out.exists()
    monkeypatch.undo()
    assert main(["inverse-dynamics", "--duration", "0.5", "--dt", "0.1", "--out", str(out)]) == 0
    summary = json.loads((out / "inverse-dynamics-summary.json").read_text())
    assert summary["complete"] is True and summary["files"]["trajectory-1.csv"]["rows"] == 6
    assert sorted(summary["files"]) == sorted(p.name for p in out.iterdir() if p.suffix != ".json")
    assert summary["singular_samples"] == {f"trajectory-{n}": 0 for n in range(1, 5)}


def test_workspace_leaves_nothing_when_a_map_cannot_be_written(tmp_path, monkeypatch, capsys):
    from pus6.cli import workspace

    calls = []
    write_csv = workspace.write_csv

    def full(path, columns):
        calls.append(path)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        return write_csv(path, columns)

    monkeypatch.setattr(workspace, "write_csv", full)
    out = tmp_path / "maps"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["workspace", "--out", str(out), "--points", "5", "--quiet"]) == 2
    assert "no space left on device" in _error(capsys)
    assert [p.name for p in out.iterdir()] == ["notes.txt"]  # no map, no summary claiming the maps


# ---------------------------------------------------------------------------- one writer per folder
def test_the_lock_names_its_writer_and_is_removed_after_the_block(tmp_path):
    with locked_folder(tmp_path, "pus6 test") as folder:
        assert folder == tmp_path
        held = json.loads((tmp_path / LOCK_FILE).read_text())
        assert (held["pid"], held["host"], held["command"]) == (os.getpid(), socket.gethostname(), "pus6 test")
        with pytest.raises(InputError) as refused, locked_folder(tmp_path, "pus6 other"):
            pass
        since = held["started"][11:19]  # ISO 8601: the time of day
        assert str(refused.value) == (
            f"output folder {tmp_path} is being written by `pus6 test` (pid {os.getpid()} on host "
            f"{socket.gethostname()}, since {since}); wait for it to finish or choose another --out"
        )
        assert (tmp_path / LOCK_FILE).is_file()  # the refused one did not remove it
    assert not (tmp_path / LOCK_FILE).exists()
    for stop in (RuntimeError("boom"), KeyboardInterrupt()):
        with pytest.raises(type(stop)), locked_folder(tmp_path, "pus6 test"):
            raise stop
        assert not (tmp_path / LOCK_FILE).exists()


def test_stale_locks_are_replaced_with_a_warning_and_others_refused(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    lock = tmp_path / LOCK_FILE
    record = {"pid": dead.pid, "host": socket.gethostname(), "command": "pus6 run", "started": "2025-01-01T10:00:00"}
    lock.write_text(json.dumps(record))
    replaced = rf"replaced a stale lock \(`pus6 run` \(pid {dead.pid} .*no longer runs"
    with pytest.warns(StaleLockWarning, match=replaced), locked_folder(tmp_path, "pus6 run"):
        assert json.loads(lock.read_text())["pid"] == os.getpid()
    lock.write_text("{garbage")
    with pytest.raises(InputError, match="is being locked by another process right now"), locked_folder(tmp_path, "x"):
        pass  # a lock file just created, its content not yet written
    os.utime(lock, (time.time() - 2 * STALE_AFTER,) * 2)
    with pytest.warns(StaleLockWarning, match="is unreadable"), locked_folder(tmp_path, "x"):
        pass
    lock.write_text(json.dumps({**record, "host": "elsewhere"}))
    elsewhere = rf"on host elsewhere, .* \(if that run is gone, delete {re.escape(str(lock))}\)"
    with pytest.raises(InputError, match=elsewhere), locked_folder(tmp_path, "x"):
        pass
    assert lock.is_file()


def test_a_run_with_a_stale_lock_proceeds_with_a_warning(tmp_path, capsys):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    out = tmp_path / "run"
    out.mkdir()
    record = {"pid": dead.pid, "host": socket.gethostname(), "command": "pus6 run", "started": "2025-01-01T10:00:00"}
    (out / LOCK_FILE).write_text(json.dumps(record))
    assert main([*RUN, "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert err.startswith(f"pus6 run: warning: output folder {out}: replaced a stale lock (`pus6 run` (pid {dead.pid}")
    assert not (out / LOCK_FILE).exists() and load_results(out).unverified == ""


def test_a_second_run_into_a_folder_being_written_fails_at_once(tmp_path, capsys):
    out = tmp_path / "shared"
    first = subprocess.Popen(
        [sys.executable, "-m", "pus6", "run", "paper-case1", "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    try:
        deadline = time.monotonic() + 300.0
        while not (out / LOCK_FILE).exists() and first.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        assert first.poll() is None, first.communicate()
        started = time.monotonic()
        assert main(["run", "paper-case2", "--out", str(out), "--quiet", "--overwrite"]) == 2
        assert time.monotonic() - started < 5.0  # refused before simulating
        err = _error(capsys)
        assert re.fullmatch(
            rf"pus6 run: error: output folder {re.escape(str(out))} is being written by `pus6 run` \(pid {first.pid} "
            rf"on host {re.escape(socket.gethostname())}, since \d\d:\d\d:\d\d\); wait for it to finish or choose "
            "another --out",
            err,
        ), err
        stdout, stderr = first.communicate(timeout=300)
    finally:
        first.kill()
    assert first.returncode == 0, stderr
    assert f"results: {out}" in stdout
    back = load_results(out)  # the first run's results, complete and verified
    assert back.unverified == "" and back.metrics["scenario"] == "paper-case1" and back.time.size == 50_001
    assert not (out / LOCK_FILE).exists()
    np.testing.assert_array_equal(back.time[:2], [0.0, 0.001])
