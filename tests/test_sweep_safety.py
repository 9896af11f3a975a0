"""pus6 sweep claims nothing that did not happen (issue 20): the folder's sweep checked on
--resume, journal lines checked, the table marked stale until rewritten, exit statuses, the
worker cap and memory limits, Ctrl+C at any moment, nothing served beyond 127.0.0.1, plain
sweep names and the file and key of a bad built-in scenario.

The cluster tests use sweeps of two points of 0.05 s; the Ctrl+C tests run ``python -m pus6``
in a subprocess of its own process group, as a terminal would.
"""

from __future__ import annotations

import errno
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pus6.cli import main
from pus6.errors import OutputWriteError, ScenarioError
from pus6.sweeps.journal import JOURNAL
from pus6.sweeps.record import RECORD, SWEEP_COPY
from pus6.sweeps.spec import sweep_from_text
from pus6.sweeps.table import CSV, PARQUET, STALE, ResultsTable, make_row

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

REPO = Path(__file__).resolve().parent.parent

#: Two points of 0.05 s of paper case 1.
SMALL = """
scenario = "paper-case1"
[overrides]
duration = 0.05
[[axis]]
key = "model_error.eps_M"
values = [0.0, 0.1]
"""


def _snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    """Every file of ``folder`` (recursively) with its bytes and modification time."""
    return {str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns) for p in folder.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> tuple[Path, Path]:
    """(the folder of a finished two-point sweep, its sweep file)."""
    folder = tmp_path_factory.mktemp("finished")
    path = folder / "small.toml"
    path.write_text(SMALL)
    assert main(["sweep", str(path), "--out", str(folder / "out"), "--workers", "1", "--quiet", "--no-plots"]) == 0
    return folder / "out", path


def _copy(folder: Path, to: Path) -> Path:
    to.mkdir()
    for path in folder.iterdir():
        if path.is_file():
            (to / path.name).write_bytes(path.read_bytes())
    return to


# ---------------------------------------------------------------------- resume with another sweep file
def test_resume_with_another_sweep_file_is_refused_before_the_folder_is_touched(finished, tmp_path, capsys):
    folder = _copy(finished[0], tmp_path / "out")
    before = _snapshot(folder)
    other = tmp_path / "other.toml"
    other.write_text(SMALL.replace("[0.0, 0.1]", "[0.0, 0.2]"))
    capsys.readouterr()
    assert main(["sweep", str(other), "--out", str(folder), "--resume", "--workers", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "holds another sweep" in err and "SHA-256" in err and "Traceback" not in err
    assert "axis[1].values: [0.0, 0.1] in the folder, [0.0, 0.2] now" in err, err
    assert _snapshot(folder) == before  # sweep.toml kept, no row, no table written
    # The same sweep in a file with another name and a comment resumes: nothing is left to run.
    same = tmp_path / "renamed.toml"
    same.write_text("# the same sweep\n" + SMALL)
    assert main(["sweep", str(same), "--out", str(folder), "--resume", "--quiet", "--no-plots"]) == 0
    assert (folder / SWEEP_COPY).read_text() == SMALL and json.loads((folder / RECORD).read_text())["sweep"]


def test_resume_through_another_engine_is_refused(finished, tmp_path, capsys):
    out, path = finished
    folder = _copy(out, tmp_path / "out")
    assert main(["sweep", str(path), "--out", str(folder), "--resume", "--fmu", "native", "--fmu-dir",
                 str(tmp_path), "--quiet"]) == 2
    assert 'engine: "in-process" in the folder, "fmu-native" now' in capsys.readouterr().err


# ---------------------------------------------------------------------- journals
def test_bad_journal_lines_are_reported_by_number_and_counted(finished, tmp_path, capsys):
    """A garbage line in the middle and valid JSON with the wrong types: each reported with its
    line number and skipped, the count in the summary, no traceback; the good rows are kept."""
    folder = _copy(finished[0], tmp_path / "out")
    first, second = (folder / JOURNAL).read_text().splitlines()
    wrong_point, wrong_status = json.loads(first), json.loads(second)
    wrong_point["point"], wrong_status["status"] = "zero", 7
    lines = [first, "garbage {", json.dumps(wrong_point), json.dumps(wrong_status), "[1, 2]", second]
    (folder / JOURNAL).write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    assert main(["sweep", str(finished[1]), "--out", str(folder), "--resume", "--quiet", "--no-plots"]) == 0
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    for number, reason in ((2, "not a JSON object"), (3, "'point' is 'zero', expected int"),
                           (4, "'status' is 7, expected str"), (5, "a JSON list, not an object")):
        assert f"{JOURNAL} line {number}: {reason}" in err, err
    assert "table: 2 ok, 0 unstable, 0 invalid, 0 error; 0 not run; 4 bad line(s) of rows.jsonl skipped" in out, out


def test_journal_rows_are_checked_field_by_field(tmp_path):
    table = ResultsTable(tmp_path, ["k"], metrics=["m"])
    good = make_row({"k": 1.0}, 0, "h0", "ok", metrics={"m": 2.0})
    lines = [
        good,
        {**good, "point_hash": "h1", "point": True},  # a bool is not a point number
        {**good, "point_hash": "h2", "seed": "7"},
        {key: value for key, value in good.items() if key != "k"} | {"point_hash": "h3"},  # no axis value
        {**good, "point_hash": "h4", "m": "fast"},  # a metric the reader needs as a number
        {**good, "point_hash": "h5", "status": "done"},
    ]
    (tmp_path / JOURNAL).write_text("".join(json.dumps(line) + "\n" for line in lines))
    table.load()
    assert table.hashes == {"h0"}
    assert [(bad.number, bad.reason) for bad in table.bad_lines] == [
        (2, "'point' is True, expected int"), (3, "'seed' is '7', expected int or null"),
        (4, "no value for the axis 'k'"), (5, "the metric 'm' is 'fast', expected a number"),
        (6, "'status' is 'done', expected one of ok, unstable, invalid, error"),
    ]


def test_a_line_cut_short_is_cut_off_before_the_next_row(tmp_path):
    """A kill in the middle of a write leaves a last line without its newline: the next row
    must start a line of its own, not be glued to it (and lost)."""
    table = ResultsTable(tmp_path, ["k"])
    table.append(make_row({"k": 0}, 0, "h0", "ok"))
    with open(tmp_path / JOURNAL, "a") as journal:
        journal.write('{"k": 1, "point": 1, "point_ha')
    again = ResultsTable(tmp_path, ["k"]).load()
    assert [(bad.number, bad.reason.split(" (")[0]) for bad in again.bad_lines] == [(2, "cut short")]
    again.append(make_row({"k": 2}, 2, "h2", "ok"))
    final = ResultsTable(tmp_path, ["k"]).load()
    assert final.hashes == {"h0", "h2"} and not final.bad_lines


def test_the_table_is_marked_stale_until_rewritten(tmp_path, monkeypatch):
    table = ResultsTable(tmp_path, ["k"])
    table.append(make_row({"k": 0}, 0, "h0", "ok"))
    assert (tmp_path / STALE).is_file() and not (tmp_path / PARQUET).exists()
    table.write()
    assert not (tmp_path / STALE).exists() and (tmp_path / PARQUET).is_file() and (tmp_path / CSV).is_file()
    table.append(make_row({"k": 1}, 1, "h1", "ok"))
    assert (tmp_path / STALE).is_file()

    def full_disk(path, names, rows):
        path.write_text("half a tab")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr("pus6.sweeps.table._write_csv", full_disk)
    with pytest.raises(OutputWriteError) as failure:
        table.write()
    message = str(failure.value)
    assert f"cannot write {tmp_path / CSV}: no space left on device" in message.lower(), message
    assert "free" in message and STALE in message and "--resume" in message, message
    assert (tmp_path / STALE).is_file()  # the table lacks the row h1
    assert (tmp_path / CSV).read_text().count("\n") == 2  # the old table, not a half-written one
    assert ResultsTable(tmp_path, ["k"]).load().hashes == {"h0", "h1"}  # the journal has every row


# ---------------------------------------------------------------------- exit statuses, workers, memory
def test_a_point_that_fails_in_the_engine_gives_exit_status_1(tmp_path, capsys):
    """FMUs that are not FMUs: every point fails in the engine (status error), the sweep says
    how many and exits 1; ok, unstable and invalid points are results (exit 0, the fixture)."""
    fmus = tmp_path / "fmus"
    fmus.mkdir()
    for name in ("Pus6Plant", "Pus6Controller", "Pus6Scenario"):
        (fmus / f"{name}.fmu").write_text("not an FMU")
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    status = main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet", "--no-plots",
                   "--fmu", "native", "--fmu-dir", str(fmus)])
    out, err = capsys.readouterr()
    assert status == 1, err
    assert "table: 0 ok, 0 unstable, 0 invalid, 2 error; 0 not run" in out, out
    assert "2 point(s) failed in the engine" in err and "--resume" in err


def test_more_workers_than_cpus_are_capped_with_a_warning(tmp_path, monkeypatch, capsys):
    """--workers 100 on this machine: a warning, and the cluster gets one worker per CPU (the
    sweep itself is not run here)."""
    from pus6.sweeps.cluster import available_cpus

    asked = {}

    def fake_run_sweep(spec, out, **options):
        asked.update(options)
        raise KeyboardInterrupt  # stop before any work

    monkeypatch.setattr("pus6.cli.sweep.run_sweep", fake_run_sweep)
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "100", "--quiet"]) == 130
    err = capsys.readouterr().err
    cpus = available_cpus()
    assert asked["workers"] == cpus <= os.cpu_count()
    assert f"--workers 100 is more than the {cpus} CPUs of this machine: starting {cpus} worker" in err, err


def test_the_local_cluster_listens_on_127_0_0_1_only_with_memory_limits():
    """Every listening socket of the LocalCluster (scheduler, its HTTP server, nanny, worker)
    is on 127.0.0.1, and each worker's memory limit is the machine's memory over the workers."""
    import psutil
    from distributed import Client
    from distributed.system import MEMORY_LIMIT

    from pus6.sweeps.cluster import DEFAULT_DASHBOARD, local_cluster

    assert DEFAULT_DASHBOARD.startswith("127.0.0.1:")
    with local_cluster(1) as cluster, Client(cluster) as client:
        me = psutil.Process()
        listening = [c.laddr for p in (me, *me.children(recursive=True)) for c in p.net_connections("tcp")
                     if c.status == psutil.CONN_LISTEN]
        dashboard = {sock.getsockname()[0] for sock in cluster.scheduler.http_server._sockets.values()}
        limits = client.run(lambda dask_worker: dask_worker.memory_manager.memory_limit)
    assert len(listening) >= 4 and {address.ip for address in listening} == {"127.0.0.1"}, listening
    assert dashboard == {"127.0.0.1"}
    assert list(limits.values()) == [MEMORY_LIMIT]


def test_cluster_options_are_checked(tmp_path, capsys):
    path = tmp_path / "small.toml"
    path.write_text(SMALL)
    for options, message in (
        (["--scheduler", "tcp://127.0.0.1:1", "--no-dashboard"], "--no-dashboard concerns the LocalCluster"),
        (["--no-dashboard", "--dashboard-address", "127.0.0.1:0"], "contradict each other"),
    ):
        assert main(["sweep", str(path), "--out", str(tmp_path / "out"), *options]) == 2
        assert message in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["sweep", str(path), "--dashboard-address", "8787"])
    assert "expected HOST:PORT" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------- names and scenarios
@pytest.mark.parametrize("name", ["../../x", "a/b", "..", ".hidden", "", "a\\b"])
def test_a_sweep_name_must_be_a_plain_name(name, tmp_path, monkeypatch, capsys):
    with pytest.raises(ScenarioError, match=re.escape(f"key 'name': the sweep's name {name!r}")):
        sweep_from_text(f"name = {json.dumps(name)}\n" + SMALL, "s.toml")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(f"name = {json.dumps(name)}\n" + SMALL)
    assert main(["sweep", "s.toml", "--quiet"]) == 2
    assert "must be a plain name" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["s.toml"]  # no folder anywhere


def test_an_unknown_built_in_scenario_names_the_file_and_the_key(tmp_path):
    text = '[[axis]]\nkey = "scenario"\nvalues = ["paper-case1", "paper-case9"]\n'
    with pytest.raises(ScenarioError) as failure:
        sweep_from_text(text, str(tmp_path / "sweep.toml"), tmp_path)
    message = str(failure.value)
    assert message.startswith(f"{tmp_path / 'sweep.toml'}: key 'axis[1].values[2]': 'paper-case9' is not a "
                              "built-in scenario (one of "), message
    assert "paper-case1" in message and "paper-case2" in message and "nor a scenario file" in message
    with pytest.raises(ScenarioError, match=r"key 'scenario': 'paper-case7' is not a built-in scenario"):
        sweep_from_text('scenario = "paper-case7"\n[[axis]]\nkey = "duration"\nvalues = [1.0]\n', "s.toml")


# ---------------------------------------------------------------------- Ctrl+C
def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "pus6", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _interrupt(process: subprocess.Popen) -> tuple[float, str, str]:
    """Ctrl+C to the process's group: (seconds until it ended, stdout, stderr)."""
    sent = time.monotonic()
    os.killpg(process.pid, signal.SIGINT)
    out, err = process.communicate(timeout=60)
    return time.monotonic() - sent, out, err


def _printed_paths(out: str, folder: Path) -> list[Path]:
    """The files the summary names (``results: a, b``, ``figures: ...``)."""
    paths = []
    for line in out.splitlines():
        if line.startswith("results: ") and not line.startswith("results: none"):
            paths += [Path(part) for part in line.removeprefix("results: ").split(", ")]
        if line.startswith("figures: "):
            paths += [folder / part for part in line.removeprefix("figures: ").split(", ")]
    return paths


def test_ctrl_c_while_a_sweep_runs_stops_it_within_5_s(tmp_path):
    (tmp_path / "many.toml").write_text(SMALL.replace("values = [0.0, 0.1]", "linspace = [-0.2, 0.2, 400]"))
    out = tmp_path / "out"
    process = _start(["sweep", "many.toml", "--out", "out", "--workers", "1", "--quiet"], tmp_path)
    deadline = time.monotonic() + 180
    while process.poll() is None and time.monotonic() < deadline:
        if (out / JOURNAL).is_file() and len((out / JOURNAL).read_text().splitlines()) >= 3:
            break
        time.sleep(0.05)
    seconds, printed, err = _interrupt(process)
    assert process.returncode == 130, err
    assert seconds < 5.0, f"the sweep took {seconds:.1f} s to stop"
    assert "Traceback" not in err and "SIGINT: stopped" in err, err
    rows = ResultsTable(out, ["model_error.eps_M"]).load().rows
    assert 3 <= len(rows) < 400
    assert f"table: {len(rows)} ok, 0 unstable, 0 invalid, 0 error; {400 - len(rows)} not run" in printed, printed
    paths = _printed_paths(printed, out)
    assert paths and all((tmp_path / path).is_file() for path in paths), printed


def test_ctrl_c_while_a_large_sweep_resolves_its_points(tmp_path):
    """The issue's case: Ctrl+C a few seconds into a sweep of many points, before any run (the
    client resolves 2-4 ms a point): within 5 s, exit 130, no traceback, no file claimed."""
    (tmp_path / "big.toml").write_text(SMALL.replace("values = [0.0, 0.1]", "linspace = [-0.2, 0.2, 10000]"))
    process = _start(["sweep", "big.toml", "--out", "out", "--workers", "1", "--quiet"], tmp_path)
    time.sleep(4.0)
    assert process.poll() is None
    seconds, printed, err = _interrupt(process)
    assert process.returncode == 130 and seconds < 5.0, (seconds, err)
    assert "Traceback" not in err, err
    assert all((tmp_path / path).is_file() for path in _printed_paths(printed, tmp_path / "out")), printed


@pytest.mark.parametrize("delay", [0.15, 0.3, 0.5, 0.75, 1.0])
def test_ctrl_c_while_pus6_starts_exits_130_without_a_traceback(delay, tmp_path):
    (tmp_path / "big.toml").write_text(SMALL.replace("values = [0.0, 0.1]", "linspace = [-0.2, 0.2, 10000]"))
    process = _start(["sweep", "big.toml", "--out", "out", "--quiet"], tmp_path)
    time.sleep(delay)
    _, _, err = _interrupt(process)
    assert process.returncode == 130 and "Traceback" not in err, err


#: A ``python -m`` module that runs the pus6 command with its parser interrupted inside a string
#: ``exec``, as a Ctrl+C that lands in a dataclass's generated method while the subcommands load.
INTERRUPTED_IN_EXEC = """
import importlib
from pus6.__main__ import run

def build_parser():
    exec("raise KeyboardInterrupt", {})

importlib.import_module("pus6.cli.main").build_parser = build_parser
raise SystemExit(run())
"""


def test_ctrl_c_that_left_a_string_exec_still_exits_130(tmp_path):
    # CPython marks such a KeyboardInterrupt unhandled and ends a ``-m`` run by SIGINT (-2).
    (tmp_path / "interrupted_in_exec").mkdir()
    (tmp_path / "interrupted_in_exec" / "__main__.py").write_text(INTERRUPTED_IN_EXEC)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-m", "interrupted_in_exec"], check=False, cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert (done.returncode, done.stderr) == (130, "pus6: interrupted\n")


def test_the_pus6_command_is_the_guarded_entry_point():
    import tomllib

    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    assert scripts["pus6"] == "pus6.__main__:run"
