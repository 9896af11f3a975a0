"""The Rerun export (``pus6 view DIR --rerun run.rrd``), read back with rerun's own reader.

The recording's entity paths, its sample counts and times and a few of its values are checked
against the run's timeseries (read with :func:`pus6.results.load_results`), not against the
viewer's own arrays.
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict

import numpy as np
import pytest

from pus6.results import load_results
from viewer.bodies import BODIES, MOVING
from viewer.cli import main as viewer_main
from viewer.compare import shared_scale
from viewer.demo import write_synthetic_results
from viewer.events import run_events
from viewer.manifest import DEFAULT_MANIFEST, load_meshes, read_manifest
from viewer.recording import open_run
from viewer.rerun_export import TIMELINE, entity_name, export_rerun, pose_indices
from viewer.signals import chart_signals

rerun_chunk = pytest.importorskip("rerun.chunk", reason="the Rerun export needs rerun-sdk (pip install 'pus6[viewer]')")

BOOKMARKS = (("look here", 1.234),)
#: A disturbance from 0.5 s to 1 s (as ``metrics.json`` of a run without a scenario gives it).
STEPS = {"disturbance_steps_s": [0.5, 1.0]}


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    return write_synthetic_results(tmp_path_factory.mktemp("rerun") / "run", duration=2.0, step=0.01)


@pytest.fixture(scope="module")
def meshes():
    return load_meshes(read_manifest(DEFAULT_MANIFEST))


def read_rrd(path) -> tuple[dict, dict, int]:
    """Per entity path, its static components, and its temporal columns (component -> list of
    (time in s, value) rows, all chunks joined in time order); and the number of blueprints."""
    reader = rerun_chunk.RrdReader(path)
    static, temporal = defaultdict(set), defaultdict(lambda: defaultdict(list))
    for chunk in reader.stream():
        batch = chunk.to_record_batch()
        names = [n for n in batch.schema.names if n not in ("rerun.controls.RowId", TIMELINE, "log_time")]
        if chunk.is_static:
            static[chunk.entity_path].update(names)
            continue
        times = [t.total_seconds() for t in batch.column(TIMELINE).to_pylist()]
        for name in names:
            temporal[chunk.entity_path][name] += zip(times, batch.column(name).to_pylist())
    for columns in temporal.values():
        for rows in columns.values():
            rows.sort(key=lambda row: row[0])
    return static, temporal, len(reader.blueprints())


def test_rerun_recording_holds_bodies_signals_and_events(synthetic, meshes, tmp_path):
    run = dataclasses.replace(open_run(synthetic), metrics={**open_run(synthetic).metrics, **STEPS})
    out = tmp_path / "run.rrd"
    summary = export_rerun(run, meshes, out, bookmarks=BOOKMARKS)
    static, temporal, blueprints = read_rrd(out)
    results = load_results(synthetic, signals=("x", "x_d", "tau"))
    n = len(results.time)
    assert summary.samples == summary.poses == n == 201 and blueprints == 1
    # every body has its mesh; the moving ones a transform at every sample of the timeseries
    bodies = {f"/world/mechanism/{b}" for b in BODIES if b != "platform"} | {"/world/actual/platform"}
    layers = {f"/world/{layer}/platform" for layer in ("desired", "exaggerated")}
    for path in bodies | layers:
        assert {"Mesh3D:vertex_positions", "Mesh3D:triangle_indices"} <= static[path], path
    moving = {p for p in bodies if p.rsplit("/", 1)[1] in MOVING} | layers
    assert {p for p in temporal if p.startswith("/world")} == moving
    for path in moving:
        rows = temporal[path]["Transform3D:translation"]
        assert [t for t, _ in rows] == pytest.approx(results.time.tolist(), abs=1e-9), path
    # the exaggerated platform sits at p_d + k (p - p_d), the actual one at p, the ghost at p_d
    k = shared_scale([run]).exaggeration
    x, x_d = results.signals["x"], results.signals["x_d"]
    for path, expected in (
        ("/world/exaggerated/platform", x_d[:, :3] + k * (x[:, :3] - x_d[:, :3])),
        ("/world/actual/platform", x[:, :3]),
        ("/world/desired/platform", x_d[:, :3]),
    ):
        shown = np.array([value[0] for _, value in temporal[path]["Transform3D:translation"]])
        np.testing.assert_allclose(shown, expected, rtol=1e-6, atol=1e-7, err_msg=path)
    assert len(temporal["/world/exaggerated/platform"]["Mesh3D:albedo_factor"]) == n  # coloured by |e_p| per sample
    # every chart signal as scalars at every sample, in SI units
    titles = chart_signals(run)
    assert {p for p in temporal if p.startswith("/signals/")} == {f"/signals/{entity_name(t)}" for t in titles}
    for path in {f"/signals/{entity_name(t)}" for t in titles}:
        assert "SeriesLines:names" in static[path] and len(temporal[path]["Scalars:scalars"]) == n, path
    error = np.array([value for _, value in temporal["/signals/position_error"]["Scalars:scalars"]])
    np.testing.assert_array_equal(error, x[:, :3] - x_d[:, :3])
    forces = np.array([value for _, value in temporal["/signals/actuator_forces"]["Scalars:scalars"]])
    np.testing.assert_array_equal(forces, results.signals["tau"])
    # the events as text logs at their times
    events = run_events(run)
    logged = {text[0]: t for t, text in temporal["/events"]["TextLog:text"]}
    assert logged == pytest.approx(
        {
            f"peak |e_p| at {events.peak_time:.6g} s": events.peak_time,
            "disturbance starts at 0.5 s": 0.5,
            "disturbance ends at 1 s": 1.0,
            "bookmark look here at 1.234 s": 1.234,
        }
    )
    assert "TextDocument:text" in static["/info"]


def test_long_runs_get_their_poses_decimated_but_keep_every_signal_sample(synthetic, meshes, tmp_path):
    run = open_run(synthetic)
    limit = 40
    index = pose_indices(run, limit, BOOKMARKS)
    times = run.recording.snapshot().time
    bookmark = run.recording.nearest_index(BOOKMARKS[0][1])
    peak = run.recording.nearest_index(run_events(run).peak_time)
    assert len(index) <= limit + 4 and {0, len(times) - 1, bookmark, peak} <= set(index.tolist())
    summary = export_rerun(run, meshes, tmp_path / "long.rrd", bookmarks=BOOKMARKS, limit=limit)
    _, temporal, _ = read_rrd(tmp_path / "long.rrd")
    assert summary.poses == len(index) < summary.samples == len(times)
    posed = [t for t, _ in temporal["/world/mechanism/slider_1"]["Transform3D:translation"]]
    assert posed == pytest.approx(times[index].tolist(), abs=1e-9)
    assert len(temporal["/signals/position_error"]["Scalars:scalars"]) == len(times)


def test_view_command_writes_a_rerun_recording(synthetic, tmp_path, capsys):
    out = tmp_path / "cli.rrd"
    assert viewer_main([str(synthetic), "--rerun", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"pus6 view: wrote {out} (201 samples, " in printed and f"open it with `rerun {out}`" in printed
    assert read_rrd(out)[1]["/signals/position_error"]
    assert viewer_main([str(synthetic), "--rerun", str(out), "--export", str(tmp_path / "a.html")]) == 2
    assert "--export and --rerun each write a file and exit" in capsys.readouterr().err
