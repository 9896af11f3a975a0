"""pus6 sweep: sweep files, points, the table, and runs on a LocalCluster and on a real dask cluster.

The cluster tests use very short runs (0.2 s of paper case 1) so that the whole file stays
within a few tens of seconds; most of that is starting dask worker processes.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pus6.cli import main
from pus6.errors import InputError, ScenarioError
from pus6.scenario import load_scenario
from pus6.sweeps.cluster import local_cluster
from pus6.sweeps.dispatch import BATCH_SECONDS, IN_FLIGHT_PER_THREAD, MAX_BATCH, batch_size, run_tasks
from pus6.sweeps.engine import _tasks, run_sweep
from pus6.sweeps.keys import set_key
from pus6.sweeps.points import Point, axis_values, base_data, expand, resolve, resolved_points
from pus6.sweeps import runner
from pus6.sweeps.runner import Engine, PointTask, run_point, run_points
from pus6.sweeps.spec import apply_values, sweep_from_text
from pus6.sweeps.table import CSV, JOURNAL, PARQUET, ResultsTable, read_table

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

VENV_BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parent.parent

#: The issue's example sweep, with a short duration.
EXAMPLE = """
scenario = "paper-case1"
[overrides]
duration = 0.2
[[axis]]
key = "model_error.eps_M"
values = [0.0, 0.1]
[[axis]]
key = "simulation.step"
values = [0.001, 0.002]
"""

#: Columns whose values depend on where and how fast a run went, not on the run.
UNSTABLE_COLUMNS = {"point_wall_time_s", "wall_time_s", "worker"}  # wall_time_s: metrics.json (pus6.results)


def _write(folder: Path, text: str, name: str = "sweep.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _by_hash(rows: list[dict]) -> dict[str, dict]:
    return {row["point_hash"]: {k: v for k, v in row.items() if k not in UNSTABLE_COLUMNS} for row in rows}


# ---------------------------------------------------------------------- sweep files and points
def test_grid_points_are_the_product_with_the_last_axis_fastest():
    spec = sweep_from_text(EXAMPLE)
    points = expand(spec)
    assert [p.values for p in points] == [
        {"model_error.eps_M": 0.0, "simulation.step": 0.001},
        {"model_error.eps_M": 0.0, "simulation.step": 0.002},
        {"model_error.eps_M": 0.1, "simulation.step": 0.001},
        {"model_error.eps_M": 0.1, "simulation.step": 0.002},
    ]
    assert [p.index for p in points] == [0, 1, 2, 3]


def test_linspace_random_and_zipped_axes():
    spec = sweep_from_text("""
scenario = "paper-case1"
[[axis]]
key = "controller.digital-ade-nftsm.bandwidth"
linspace = [40.0, 120.0, 5]
[[axis]]
key = "payload.mass"
distribution = "uniform"
low = 0.0
high = 45.0
samples = 3
seed = 7
zip = "load"
[[axis]]
key = "sensing.seed"
distribution = "integers"
low = 1
high = 1000
samples = 3
seed = 8
zip = "load"
""")
    assert axis_values(spec.axes[0]) == pytest.approx([40.0, 60.0, 80.0, 100.0, 120.0])
    masses = axis_values(spec.axes[1])
    assert masses == pytest.approx(list(np.random.default_rng(7).uniform(0.0, 45.0, 3)))
    assert all(0.0 <= m <= 45.0 for m in masses)
    seeds = axis_values(spec.axes[2])
    assert all(isinstance(s, int) and 1 <= s <= 1000 for s in seeds)
    points = expand(spec)
    assert len(points) == 5 * 3  # the zipped pair counts as one axis of 3
    pairs = {(p.values["payload.mass"], p.values["sensing.seed"]) for p in points}
    assert pairs == set(zip(masses, seeds))
    assert expand(sweep_from_text(spec.text)) == points  # the same file gives the same draws


@pytest.mark.parametrize(
    ("body", "named"),
    [
        ('[[axis]]\nkey = "duration"\nvaluez = [1.0]', "axis[1]"),
        ('[[axis]]\nkey = "duration"\nvalues = [1.0]\nvaluez = 2', "axis[1].valuez"),
        ('[[axis]]\nkey = "duration"\nlinspace = [0.0, 1.0, 2.5]', "axis[1].linspace"),
        ('[[axis]]\nkey = "model_error..eps_M"\nvalues = [0.1]', "model_error..eps_M"),
        ('[[axis]]\nkey = "payload.mass"\ndistribution = "uniform"\nlow = 2.0\nhigh = 1.0\nsamples = 2',
         "axis[1].high"),
        ('[[axis]]\nkey = "payload.mass"\ndistribution = "gamma"\nsamples = 2', "axis[1].distribution"),
        ('[[axis]]\nkey = "a"\nvalues = [1, 2]\nzip = "z"\n[[axis]]\nkey = "b"\nvalues = [1]\nzip = "z"',
         "axis[2].zip"),
        ('[[axis]]\nkey = "status"\nvalues = [1]', "axis[1].key"),
        ('[[axis]]\nkey = "duration"\nvalues = [1.0]\n[plots]\nstability = ["duration", "nope"]',
         "plots.stability"),
    ],
)
def test_spec_errors_name_the_bad_key(body, named):
    with pytest.raises(ScenarioError) as caught:
        sweep_from_text('scenario = "paper-case1"\n' + body, "bad.toml")
    assert named in str(caught.value)
    assert "bad.toml" in str(caught.value)


def test_a_bad_override_is_named_before_anything_runs(tmp_path):
    spec = sweep_from_text(EXAMPLE.replace("duration = 0.2", "duration = 0.2\nmodel_error.eps_Q = 0.1"), "s.toml")
    with pytest.raises(ScenarioError, match=r"s\.toml: \[overrides\].*model_error\.eps_Q.*unknown key"):
        spec.base()


def test_an_axis_key_no_point_accepts_refuses_the_sweep(tmp_path, capsys):
    path = _write(tmp_path, EXAMPLE.replace('"model_error.eps_M"', '"model_error.eps_X"'))
    status = main(["sweep", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    assert status == 2
    message = capsys.readouterr().err
    assert "no point of the sweep is a valid scenario" in message and "model_error.eps_X" in message
    assert not (tmp_path / "out").exists()  # refused before a folder or a cluster was made


def test_set_key_creates_tables_and_indexes_arrays():
    data = {"disturbance": [{"kind": "step"}, {"kind": "sinusoid", "omega": 1.0}], "initial": {"x": [0.0] * 6}}
    set_key(data, "payload.mass", 3.0)
    set_key(data, "disturbance[2].omega", 2.5)
    set_key(data, "initial.x[2]", 0.42)
    assert data["payload"] == {"mass": 3.0}
    assert data["disturbance"][1]["omega"] == 2.5 and data["initial"]["x"][1] == 0.42
    with pytest.raises(InputError, match=r"disturbance has 2 element\(s\), no element \[3\]"):
        set_key(data, "disturbance[3].omega", 1.0)
    with pytest.raises(InputError, match="payload.mass is not a table"):
        set_key(data, "payload.mass.value", 1.0)


def test_point_hash_follows_the_resolved_scenario_and_the_engine():
    spec = sweep_from_text(EXAMPLE)
    base = spec.base()
    data = base_data(base)
    points = expand(spec)
    first, again = resolve(base, data, points[0], "in-process"), resolve(base, data, points[0], "in-process")
    assert first.point_hash == again.point_hash
    assert len({resolve(base, data, p, "in-process").point_hash for p in points}) == 4
    assert resolve(base, data, points[0], "fmu-native").point_hash != first.point_hash
    # The same scenario reached through an override or an axis has the same hash.
    via_override = sweep_from_text(EXAMPLE.replace("duration = 0.2", "duration = 0.2\nsimulation.step = 0.001"))
    other = resolve(via_override.base(), base_data(via_override.base()), points[0], "in-process")
    assert other.point_hash == first.point_hash


# ---------------------------------------------------------------------- one point on a worker
def _task(values: dict, index: int = 0) -> PointTask:
    base = load_scenario("paper-case1").with_overrides(duration=0.2)
    point = resolve(base, base_data(base), Point(index, values), "in-process")
    return PointTask(index, values, point.point_hash, point.scenario_toml, point.seed, Engine())


def test_a_point_row_holds_the_metrics_of_the_run():
    row = run_point(_task({"model_error.eps_M": 0.1}))
    assert row["status"] == "ok" and row["stop_reason"] == "" and row["worker"] == "local"
    # Independently: the same run through Scenario.run and the error from the recorded signals.
    result = apply_values(load_scenario("paper-case1").with_overrides(duration=0.2), {"model_error.eps_M": 0.1}).run()
    error = np.abs(result.signals["x"] - result.signals["x_d"])
    assert row["max_abs_position_error_m"] == pytest.approx(error[:, :3].max(), rel=1e-12)
    assert row["max_abs_force_N"] == pytest.approx(np.abs(result.signals["tau"]).max(), rel=1e-12)
    assert row["samples"] == result.time.size == 201
    assert row["model_error.eps_M"] == 0.1 and row["point_wall_time_s"] > 0


def test_a_diverging_point_is_a_row_with_its_reason():
    row = run_point(_task({"controller.kind": "computed-torque", "controller.computed-torque.kp": 1e8}))
    assert row["status"] == "unstable"
    assert "divergence limit" in row["stop_reason"] and row["stable"] is False
    assert row["duration_s"] < 0.2


def test_a_point_the_worker_cannot_read_is_an_invalid_row():
    task = PointTask(3, {"a": 1}, "h", "duration = [", None, Engine())
    row = run_point(task)
    assert row["status"] == "invalid" and "not valid TOML" in row["stop_reason"] and row["point"] == 3


#: A task's points: three of one structure with a run that diverges among them (one batch), one of
#: another duration and one in continuous mode (one by one), one the worker cannot read, one more of the batch's.
_MIXED_POINTS = (
    {"model_error.eps_M": 0.1},
    {"model_error.eps_M": -0.1},
    {"controller.kind": "computed-torque", "controller.computed-torque.kp": 1e8},
    {"duration": 0.3},
    {"simulation.mode": "continuous", "controller.kind": "ade-nftsm"},
    None,
    {"model_error.eps_M": 0.2},
)


def _mixed_tasks() -> list[PointTask]:
    return [PointTask(index, {"a": 1}, "h", "duration = [", None, Engine()) if values is None else _task(values, index)
            for index, values in enumerate(_MIXED_POINTS)]


def _without_wall_times(rows: list[dict]) -> list[dict]:
    """The rows without the point's and the loop's wall times (s)."""
    return [{key: value for key, value in row.items() if key not in ("point_wall_time_s", "wall_time_s")} for row in rows]


def test_points_of_one_structure_run_as_a_batch_with_the_rows_of_single_points(monkeypatch):
    """run_points runs the task's points of one structure as one batch (pus6.scenario.batch) and the others
    one by one; the rows equal those of run_point point by point, but for their wall times."""
    batches = []

    def spy(scenarios, **options):
        batches.append(len(scenarios))
        return simulate_batch(scenarios, **options)

    from pus6.scenario.batch import simulate_batch

    monkeypatch.setattr(runner, "simulate_batch", spy)
    tasks = _mixed_tasks()
    rows = run_points(tasks)
    assert batches == [4]
    assert [row["point"] for row in rows] == [0, 1, 2, 6, 3, 4, 5]  # the batch at the place of its first point
    single = {row["point"]: row for row in _without_wall_times([run_point(task) for task in tasks])}
    assert _without_wall_times(rows) == [single[row["point"]] for row in rows]
    statuses = {row["point"]: row["status"] for row in rows}
    assert statuses == {0: "ok", 1: "ok", 2: "unstable", 3: "ok", 4: "ok", 5: "invalid", 6: "ok"}
    assert all(row["point_wall_time_s"] > 0 for row in rows)


def test_a_stop_request_ends_a_batch_between_its_points(monkeypatch):
    """Polled before each point of a batch too: the rows of the points run so far come back, no other."""
    polls = []

    def stop_is_set(name: str) -> bool:
        polls.append(name)
        return len(polls) > 3

    monkeypatch.setattr(runner, "_stop_is_set", stop_is_set)
    rows = run_points(_mixed_tasks(), "stop-event")
    assert [row["point"] for row in rows] == [0, 1]
    assert set(polls) == {"stop-event"}


# ---------------------------------------------------------------------- the table
def test_a_table_that_is_slow_to_write_is_rewritten_less_often(tmp_path, monkeypatch):
    """While the sweep runs the table is rewritten at most every REWRITE_INTERVAL, and after a
    rewrite that took t seconds not before t / REWRITE_SHARE: a large table does not eat the sweep."""
    from pus6.sweeps import table as table_module

    clock = [100.0]
    written = []
    original = table_module._write_csv

    def slow_csv(path, names, rows):
        original(path, names, rows)
        written.append(len(rows))
        clock[0] += 0.2 if len(rows) > 1 else 0.01  # the second table is slow to write

    monkeypatch.setattr(table_module.time, "monotonic", lambda: clock[0])
    monkeypatch.setattr(table_module, "_write_csv", slow_csv)
    monkeypatch.setattr(table_module, "REWRITE_INTERVAL", 1.0)  # the shortest wait, 5 s by default
    table = ResultsTable(tmp_path, ["k"])

    def add_and_write(n, after):
        clock[0] += after
        table.append({"k": n, "point": n, "point_hash": f"h{n}", "status": "ok"})
        table.write(force=False)

    add_and_write(0, 0.0)  # the first: written (took 0.01 s, so the wait stays 1 s)
    add_and_write(1, 0.5)  # too soon
    add_and_write(2, 0.6)  # a second after the first: written, in 0.2 s
    add_and_write(3, 1.5)  # 1.5 s later: the 0.2-s rewrite asks for 4 s
    add_and_write(4, 2.6)  # 4.1 s later: written
    assert written == [1, 3, 5]
    assert table_module.REWRITE_SHARE * 4.0 == pytest.approx(0.2)
    table.append({"k": 5, "point": 5, "point_hash": "h5", "status": "ok"})
    table.write()  # the end of a sweep writes whatever the wait
    assert written == [1, 3, 5, 6] and len(read_table(tmp_path / PARQUET)) == 6


def test_the_journal_survives_a_line_cut_short(tmp_path):
    table = ResultsTable(tmp_path, ["k"])
    for n in range(3):
        table.append({"k": n, "point": n, "point_hash": f"h{n}", "status": "ok", "m": [1.0, n]})
    with open(tmp_path / JOURNAL, "a") as journal:
        journal.write('{"k": 9, "point": 9, "point_ha')  # the kill came in the middle of a line
    table.write()
    again = ResultsTable(tmp_path, ["k"]).load()
    assert again.hashes == {"h0", "h1", "h2"}
    assert read_table(tmp_path / PARQUET)[2]["m"] == [1.0, 2.0]
    assert (tmp_path / CSV).read_text().splitlines()[0].split(",")[:4] == ["k", "point", "point_hash", "status"]


# ---------------------------------------------------------------------- on clusters
@pytest.fixture(scope="module")
def local_table(tmp_path_factory):
    """The example sweep run by `pus6 sweep` on a LocalCluster of 2 workers: (its folder, the sweep file)."""
    folder = tmp_path_factory.mktemp("local")
    path = _write(folder, EXAMPLE)
    status = main(["sweep", str(path), "--out", str(folder / "out"), "--workers", "2", "--quiet"])
    assert status == 0
    return folder / "out", path


def test_local_cluster_table_has_a_column_per_axis_and_metric(local_table):
    out, _ = local_table
    rows = read_table(out / PARQUET)
    assert len(rows) == 4 and [row["point"] for row in rows] == [0, 1, 2, 3]
    assert {(r["model_error.eps_M"], r["simulation.step"]) for r in rows} == {
        (0.0, 0.001), (0.0, 0.002), (0.1, 0.001), (0.1, 0.002)
    }
    names = list(rows[0])
    for column in ("status", "stop_reason", "point_wall_time_s", "worker", "seed", "point_hash",
                   "max_abs_position_error_m", "rms_angle_error_rad", "max_abs_error_per_axis", "step_s"):
        assert column in names
    assert all(row["status"] == "ok" for row in rows)
    assert [row["step_s"] for row in rows] == [r["simulation.step"] for r in rows]  # the axis reached the run
    assert len({row["worker"] for row in rows}) == 2  # both workers ran points
    csv_lines = (out / CSV).read_text().splitlines()
    assert len(csv_lines) == 5 and csv_lines[0].startswith("model_error.eps_M,simulation.step,point,")
    assert sorted(p.name for p in out.glob("*.png")) == [
        "sweep-model_error_eps_M.png", "sweep-simulation_step.png", "sweep-stability.png"
    ]


def _free_scheduler(tmp_path: Path) -> tuple[subprocess.Popen, list[subprocess.Popen], str]:
    """A `dask scheduler` on a port the OS picks and two `dask worker` processes."""
    scheduler_file = tmp_path / "scheduler.json"
    common = dict(cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    scheduler = subprocess.Popen(
        [str(VENV_BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
         "--scheduler-file", str(scheduler_file)], **common)
    deadline = time.monotonic() + 60
    while not scheduler_file.is_file() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert scheduler_file.is_file(), "the dask scheduler did not start within 60 s"
    workers = [
        subprocess.Popen([str(VENV_BIN / "dask"), "worker", "--scheduler-file", str(scheduler_file), "--nthreads",
                          "1", "--no-dashboard", "--name", f"test-worker-{n}", "--death-timeout", "60"], **common)
        for n in range(2)
    ]
    from distributed import Client

    address = json.loads(scheduler_file.read_text())["address"]
    with Client(address, timeout="30s") as client:
        client.wait_for_workers(2, timeout=60)
    return scheduler, workers, address


def _stop(processes: list[subprocess.Popen]) -> None:
    for process in processes:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGTERM)
    for process in processes:
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=10)


def test_a_real_dask_cluster_gives_the_same_table(local_table, tmp_path):
    out, path = local_table
    scheduler, workers, address = _free_scheduler(tmp_path)
    try:
        status = main(["sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler", address, "--quiet",
                       "--no-plots"])
    finally:
        _stop([*workers, scheduler])
    assert status == 0
    local, remote = _by_hash(read_table(out / PARQUET)), _by_hash(read_table(tmp_path / "out" / PARQUET))
    assert set(local) == set(remote) and len(local) == 4
    for point_hash, row in local.items():
        assert remote[point_hash] == row, point_hash
    assert {row["worker"] for row in read_table(tmp_path / "out" / PARQUET)} != {
        row["worker"] for row in read_table(out / PARQUET)
    }


def test_failed_points_are_rows_with_their_reasons(tmp_path):
    path = _write(tmp_path, """
scenario = "paper-case1"
[overrides]
duration = 0.2
controller.kind = "computed-torque"
[[axis]]
key = "controller.computed-torque.kp"
values = [1e8, 400.0]
[[axis]]
key = "simulation.step"
values = [0.001, 0.003]   # 0.2 s is not a whole number of 3-ms steps
""")
    spec = sweep_from_text(path.read_text(), str(path))
    outcome = run_sweep(spec, tmp_path, workers=1)
    rows = {(r["controller.computed-torque.kp"], r["simulation.step"]): r for r in outcome.table.rows}
    assert outcome.run == 4 and outcome.failed == 3 and not outcome.interrupted
    assert rows[(1e8, 0.001)]["status"] == "unstable" and "divergence" in rows[(1e8, 0.001)]["stop_reason"]
    assert rows[(400.0, 0.001)]["status"] == "ok"
    for kp in (1e8, 400.0):
        invalid = rows[(kp, 0.003)]
        assert invalid["status"] == "invalid" and "not a whole number of steps" in invalid["stop_reason"]
        assert "max_abs_position_error_m" not in invalid
    assert len(read_table(tmp_path / PARQUET)) == 4


def test_the_time_left_counts_from_the_first_row(monkeypatch, capsys):
    """A sweep's first row comes after the cluster's start; the estimate of the time left
    follows the rate of the rows since then, not the time since the bar appeared."""
    from pus6.cli.progress import SweepProgress

    clock = [100.0]
    monkeypatch.setattr(time, "monotonic", lambda: clock[0])
    progress = SweepProgress()
    clock[0] += 50.0  # the cluster starts
    progress(1, 0, 100)
    clock[0] += 10.0  # 50 rows in 10 s: 49 more take 9.8 s
    progress(51, 1, 100)
    progress.close()
    lines = capsys.readouterr().err.splitlines()
    assert "s left" not in lines[0]  # no rate yet
    assert "sweep: 51/100 runs, 1 failed" in lines[-1] and "~10 s left" in lines[-1], lines


def test_batch_sizes_follow_the_point_time_and_shrink_at_the_end():
    assert batch_size(None, 200, 2) == 1  # no row back yet
    assert batch_size(0.17, 200, 2) == int(BATCH_SECONDS / 0.17)  # about BATCH_SECONDS of work
    assert batch_size(2.0, 200, 2) == 1  # long points go alone
    assert batch_size(1e-4, 10_000, 2) == MAX_BATCH
    assert [batch_size(0.01, left, 2) for left in (80, 40, 16, 8, 7, 1)] == [10, 5, 2, 1, 1, 1]


class _CountingClient:
    """A dask client that counts the tasks submitted through it."""

    def __init__(self, client):
        self.client, self.tasks = client, []

    def submit(self, function, batch, *args, **kwargs):
        self.tasks.append(len(batch))
        return self.client.submit(function, batch, *args, **kwargs)

    def __getattr__(self, name):
        return getattr(self.client, name)


def _short_point_tasks(count: int, duration: float = 0.05, keep: Path | None = None) -> list[PointTask]:
    spec = sweep_from_text(f"""
scenario = "paper-case1"
[overrides]
duration = {duration}
[[axis]]
key = "model_error.eps_M"
linspace = [-0.2, 0.2, {count}]
""")
    return _tasks(spec, Engine(), keep)[1]


def test_short_points_go_in_batches_and_each_has_one_row():
    from distributed import Client

    tasks = _short_point_tasks(60)
    rows = []
    with local_cluster(1) as cluster, Client(cluster) as client:
        counting = _CountingClient(client)
        assert not run_tasks(counting, tasks, 1, rows.append)
    assert sorted(row["point"] for row in rows) == list(range(60))
    assert all(row["status"] == "ok" for row in rows)
    assert sum(counting.tasks) == 60 and len(counting.tasks) < 30  # one task for several points
    assert counting.tasks[:IN_FLIGHT_PER_THREAD] == [1] * IN_FLIGHT_PER_THREAD  # before any point time is known
    assert max(counting.tasks) > 1 and counting.tasks[-1] == 1


def test_a_stop_keeps_the_row_of_every_finished_run(tmp_path):
    """Stopped half-way, the sweep records every point a worker finished: each run folder
    written (--keep-runs) has its row, and no point is run after the stop."""
    from distributed import Client

    tasks = _short_point_tasks(80, keep=tmp_path)
    rows = []
    with local_cluster(1) as cluster, Client(cluster) as client:
        assert run_tasks(client, tasks, 1, rows.append, stop=lambda: len(rows) >= 20)
        time.sleep(1.0)  # a point still running on the worker would write its folder now
    kept = {path.parent.name for path in tmp_path.glob("*/metrics.json")}
    recorded = {row["point_hash"] for row in rows}
    assert 20 <= len(rows) < 80 and len(recorded) == len(rows)
    assert kept == recorded


@pytest.mark.parametrize("stop_signal", [signal.SIGKILL, signal.SIGINT])
def test_resume_after_a_kill_loses_no_finished_run(tmp_path, stop_signal):
    """SIGKILL to the sweep's process group (a crash: cluster and workers die with it), or
    SIGINT to it (Ctrl+C in a terminal: the sweep stops submitting and keeps its table)."""
    path = _write(tmp_path, """
scenario = "paper-case1"
[overrides]
duration = 0.5
[[axis]]
key = "model_error.eps_M"
linspace = [-0.2, 0.2, 8]
""")
    out = tmp_path / "out"
    sweep = subprocess.Popen(
        [str(VENV_BIN / "pus6"), "sweep", str(path), "--out", str(out), "--workers", "1", "--quiet", "--no-plots"],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
    )
    journal = out / JOURNAL
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and sweep.poll() is None:
            if journal.is_file() and len(journal.read_text().splitlines()) >= 2:
                break
            time.sleep(0.05)
    finally:
        os.killpg(sweep.pid, stop_signal)
        status = sweep.wait(timeout=60)
    assert status == (-signal.SIGKILL if stop_signal == signal.SIGKILL else 130), sweep.stderr.read().decode()
    before = ResultsTable(out, ["model_error.eps_M"]).load().rows
    assert 2 <= len(before) < 8, f"the kill came too late to test anything ({len(before)} rows)"
    status = main(["sweep", str(path), "--out", str(out), "--resume", "--workers", "1", "--quiet", "--no-plots"])
    assert status == 0
    after = read_table(out / PARQUET)
    assert sorted(row["point"] for row in after) == list(range(8))
    assert all(row["status"] == "ok" for row in after)
    finished_before = _by_hash(before)
    for point_hash, row in _by_hash(after).items():
        if point_hash in finished_before:
            assert row == finished_before[point_hash]
    assert len((out / JOURNAL).read_text().splitlines()) == 8  # each point journalled once
    assert [row["model_error.eps_M"] for row in after] == pytest.approx(list(np.linspace(-0.2, 0.2, 8)))
    assert not math.isnan(after[-1]["max_abs_position_error_m"])


def test_the_sweep_files_of_the_repository_and_the_docs_read():
    for path in sorted((REPO / "studies" / "sweeps").glob("*.toml")):
        resolved = list(resolved_points(sweep_from_text(path.read_text(), str(path), path.parent), Engine().name))
        assert resolved and not any(p.error for p in resolved), [p.error for p in resolved if p.error][:1]
    blocks = re.findall(r"```toml\n(.*?)```", (REPO / "docs" / "sweeps.md").read_text(), flags=re.DOTALL)
    first = sweep_from_text(blocks[0])
    assert [len(axis_values(a)) for a in first.axes] == [2, 2] and first.overrides["duration"] == 1.0
    assert first.overrides["disturbance.amplitude[4]"] == 0.2  # a quoted dotted key with an index stays one key
    assert first.overrides["model_error.eps_G"] == 0.0  # TOML dotted keys, flattened
    more = sweep_from_text(blocks[1])  # its scenario axis stands for the top-level scenario
    assert more.scenarios == ("paper-case1", "paper-case2", "gait-td-7y")
    assert len(expand(more)) == 5 * 20 * 3


# Both kinds: the pythonfmu FMUs run in workers spawned by this process, which built or loaded
# them (the case fmu_src/bootstrap.py puts the FMU's cache folder first on sys.path for).
@pytest.mark.parametrize("kind", ["native", "python"])
def test_points_through_the_fmus_match_the_in_process_runs(local_table, tmp_path, request, kind):
    fmu_dir = request.getfixturevalue(f"{kind}_fmu_dir")
    out, path = local_table
    status = main(["sweep", str(path), "--out", str(tmp_path / "fmu"), "--fmu", kind, "--fmu-dir", str(fmu_dir),
                   "--workers", "1", "--quiet", "--no-plots"])
    assert status == 0
    in_process = {row["point"]: row for row in read_table(out / PARQUET)}
    through = read_table(tmp_path / "fmu" / PARQUET)
    assert len(through) == 4
    assert all(row["status"] == "ok" for row in through), [row["stop_reason"] for row in through]
    for row in through:
        reference = in_process[row["point"]]
        assert row["point_hash"] != reference["point_hash"]  # the engine is part of the hash
        for metric in ("max_abs_position_error_m", "max_abs_angle_error_rad", "max_abs_force_N"):
            assert row[metric] == pytest.approx(reference[metric], rel=1e-6), (row["point"], metric)


# ---------------------------------------------------------------------- tuning
def test_design_and_plant_samples_stay_in_their_ranges():
    from pus6.sweeps.tune import DESIGN_SPACES, design_points, plant_points

    designs = design_points("digital-ade-nftsm", 0.001, 40, seed=3)
    assert designs[0] == {} and len(designs) == 41
    for parameter in DESIGN_SPACES["digital-ade-nftsm"]:
        low, high = parameter.bounds(0.001)
        values = np.array([d[parameter.name] for d in designs[1:]])
        assert values.min() >= low and values.max() <= high
        # Latin hypercube: one sample in each of the 40 strata (of the log for scale parameters).
        unit = (np.log(values / low) / np.log(high / low)) if parameter.log else (values - low) / (high - low)
        assert sorted(np.floor(unit * 40).astype(int)) == list(range(40))
    assert DESIGN_SPACES["digital-ade-nftsm"][0].bounds(0.01) == (20.0, 80.0)  # bandwidth capped at 0.8 / h
    plants = plant_points(20, 0.3, seed=4)
    assert plants[0] == {} and all(abs(v) <= 0.3 for p in plants[1:] for v in p.values())


def test_pareto_front_keeps_the_feasible_non_dominated_designs():
    from pus6.sweeps.tune import Design, pareto_front

    def design(index, error, variation, failed=0):
        d = Design(index, {}, runs=2, failed=failed)
        d.scores.update(error=error, force_variation=variation)
        return d

    designs = [design(0, 1.0, 50.0), design(1, 0.5, 60.0), design(2, 0.6, 70.0), design(3, 0.1, 10.0, failed=1),
               design(4, 2.0, 40.0), design(5, 1.0, 50.0)]
    front = pareto_front(designs)
    assert [d.index for d in front] == [1, 0, 5, 4]  # 2 is dominated by 1; 3 is unstable on a plant


def test_tune_scores_each_design_by_its_worst_run(tmp_path, capsys):
    status = main(["tune", "paper-case1", "--trials", "2", "--plants", "1", "--duration", "0.2", "--workers", "1",
                   "--out", str(tmp_path), "--quiet"])
    assert status == 0
    assert "Pareto front" in capsys.readouterr().out
    import csv

    designs = list(csv.DictReader(open(tmp_path / "designs.csv")))
    assert [d["design"] for d in designs] == ["0", "1", "2"]
    assert [float(designs[0][k]) for k in ("bandwidth", "damping", "r1", "r2")] == [80.0, 0.7, 1.5, 0.09]
    rows = read_table(tmp_path / "1-paper-case1" / PARQUET)
    assert len(rows) == 3 * 2
    assert {r["model_error.eps_M"] for r in rows[:2]} == {0.05, rows[1]["model_error.eps_M"]}  # own plant first
    for d in designs:
        own = [r for r in rows if r["point"] // 2 == int(d["design"])]
        assert {r["controller.digital-ade-nftsm.bandwidth"] for r in own} == {float(d["bandwidth"])}
        worst = max(max(r["max_abs_position_error_m"], r["max_abs_angle_error_rad"]) * 1e3 for r in own)
        assert float(d["error_mm_or_mrad"]) == pytest.approx(worst, rel=1e-12)
        assert d["feasible"] == str(all(r["status"] == "ok" for r in own)).lower()
    front = list(csv.DictReader(open(tmp_path / "pareto.csv")))
    assert front and {f["design"] for f in front} <= {d["design"] for d in designs if d["feasible"] == "true"}


def test_the_base_scenario_can_be_an_axis(tmp_path):
    scenario_file = tmp_path / "slow.toml"
    scenario_file.write_text(load_scenario("paper-case1").to_toml().replace('name = "paper-case1"', 'name = "slow"'))
    spec = sweep_from_text("""
[overrides]
duration = 0.2
[[axis]]
key = "scenario"
values = ["paper-case2", "slow.toml"]
[[axis]]
key = "model_error.eps_M"
values = [0.0, 0.2]
""", str(tmp_path / "s.toml"), tmp_path)
    assert spec.scenarios == ("paper-case2", str(scenario_file.resolve()))
    resolved = list(resolved_points(spec, Engine().name))
    assert len(resolved) == 4 and not any(p.error for p in resolved)
    names = [load_scenario_text(p.scenario_toml).name for p in resolved]
    assert names == ["paper-case2", "paper-case2", "slow", "slow"]
    assert len({p.point_hash for p in resolved}) == 4
    with pytest.raises(ScenarioError, match="key 'scenario'.*give one"):
        sweep_from_text('scenario = "paper-case1"\n[[axis]]\nkey = "scenario"\nvalues = ["paper-case2"]')


def load_scenario_text(text: str):
    from pus6.scenario import Scenario

    return Scenario.from_text(text)
