"""The viewer without a browser: meshes and manifests, body poses, decimation, scales,
recordings, the player, the app and live mode in process, the export, and the commands'
errors. The browser tests are in ``test_viewer_browser.py``.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation
from viser import transforms

from pus6 import Mechanism, MechanismParameters
from pus6.cli import main as pus6_main
from pus6.results import load_results
from pus6.scenario import load_scenario
from viewer.app import ViewerApp, title_html
from viewer.bodies import BODIES, body_poses, rotation_between, static_poses
from viewer.compare import common_samples, difference_summary, scale_note, shared_scale, timeline_run
from viewer.decimate import envelope, evenly_spaced
from viewer.demo import write_synthetic_results
from viewer.errors import MeshError, ViewerError
from viewer.events import disturbance_intervals, gait_phase, supervisor_stops
from viewer.export import export_html, frame_times
from viewer.live import LiveViewer
from viewer.manifest import DEFAULT_MANIFEST, MeshEntry, load_meshes, read_manifest, write_manifest
from viewer.meshgen import generate_meshes
from viewer.overlay import (
    ARROW_MIN_LENGTH,
    ErrorScale,
    arrow_shown,
    error_colour,
    exaggerated_pose,
    format_angle,
    format_length,
    nice_number,
)
from viewer.panels import CAMERA_PRESETS, FULL_RESOLUTION_POINTS, MAX_CHARTS, readout, runs_table
from viewer.player import Player
from viewer.recording import Recording, Run, open_results, open_run
from viewer.scene import LABEL_OFFSET, RAIL_MARGIN, label_offset, rail_top, trimmed_rail
from viewer.signals import axis_names, chart_signals, display_unit

HOME = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    return write_synthetic_results(tmp_path_factory.mktemp("viewer") / "synthetic", duration=1.0, step=0.01)


@pytest.fixture(scope="module")
def meshes():
    return load_meshes(read_manifest(DEFAULT_MANIFEST))


# ---------------------------------------------------------------------- meshes and manifests
def test_committed_meshes_match_a_fresh_generation(tmp_path, meshes):
    manifest = generate_meshes(MechanismParameters.paper(), tmp_path)
    assert manifest.read_text() == DEFAULT_MANIFEST.read_text()
    fresh = load_meshes(read_manifest(manifest))
    for body, mesh in meshes.items():
        np.testing.assert_allclose(fresh[body].vertices, mesh.vertices, atol=1e-7, err_msg=body)
        np.testing.assert_array_equal(fresh[body].faces, mesh.faces)


def test_generated_meshes_fit_the_geometry(meshes):
    params = MechanismParameters.paper()
    assert set(meshes) == set(BODIES)
    link = meshes["link_1"].vertices
    assert np.ptp(link[:, 1]) == pytest.approx(params.link_length + 0.02, abs=1e-4)  # rod plus two joint balls
    platform = meshes["platform"].vertices
    reach = np.linalg.norm(platform[:, [0, 2]], axis=1).max()
    assert np.linalg.norm(params.platform_joints, axis=1).max() < reach < 0.15
    assert platform[:, 1].max() > 0.03  # the saddle on top
    # Each slider's clevis pin sits at its body origin, the U-joint centre.
    assert np.abs(meshes["slider_3"].vertices).min(axis=0).max() < 0.005


def test_a_manifest_in_millimetres_with_a_transform_gives_the_same_body_mesh(tmp_path, meshes):
    original = meshes["platform"]
    # A "CAD export": in mm, in a frame rotated by R and shifted by t from the body frame, so
    # that v_body = R (v_cad / 1000) + t / 1000. R = Rx Ry Rz, as scipy's intrinsic "XYZ".
    angles, shift = (17.0, -12.0, 63.0), np.array([12.0, -40.0, 5.0])
    rotation = Rotation.from_euler("XYZ", angles, degrees=True).as_matrix()
    cad = trimesh.Trimesh((1000.0 * original.vertices.astype(float) - shift) @ rotation, original.faces)
    cad.export(tmp_path / "platform-mm.stl")
    entries = [
        MeshEntry(
            "platform",
            tmp_path / "platform-mm.stl",
            unit="mm",
            color=(1, 2, 3),
            translation=tuple(shift),
            rotation_xyz_deg=angles,
        )
        if entry.body == "platform"
        else entry
        for entry in read_manifest(DEFAULT_MANIFEST)
    ]
    loaded = load_meshes(read_manifest(write_manifest(tmp_path / "manifest.toml", entries)))["platform"]
    np.testing.assert_allclose(loaded.vertices, original.vertices, atol=1e-5)
    assert loaded.color == (1, 2, 3)


def _manifest_with(tmp_path, body: str, file_name: str) -> str:
    entries = read_manifest(DEFAULT_MANIFEST)
    changed = [MeshEntry(e.body, tmp_path / file_name) if e.body == body else e for e in entries]
    return str(write_manifest(tmp_path / "manifest.toml", changed))


def test_missing_or_unreadable_mesh_files_are_named(tmp_path):
    with pytest.raises(MeshError, match=r"mesh file .*nothing\.stl \(manifest entry for body 'link_4'\) not found"):
        load_meshes(read_manifest(_manifest_with(tmp_path, "link_4", "nothing.stl")))
    (tmp_path / "garbage.stl").write_bytes(b"\x00\x01 not a mesh \xff" * 10)
    with pytest.raises(MeshError, match=r"garbage\.stl \(manifest entry for body 'platform'\) holds no triangles"):
        load_meshes(read_manifest(_manifest_with(tmp_path, "platform", "garbage.stl")))
    (tmp_path / "platform.step").write_text("ISO-10303-21;")
    with pytest.raises(MeshError, match=r"platform\.step \(manifest entry for body 'base'\) cannot be read as a mesh"):
        load_meshes(read_manifest(_manifest_with(tmp_path, "base", "platform.step")))


@pytest.mark.parametrize(
    "text, message",
    [
        ('[[body]]\nbody = "base"\nfile = "base.stl"\n', "missing rail_1"),
        ('[[body]]\nbody = "wheel"\nfile = "w.stl"\n', "unknown body"),
        ('[[body]]\nbody = "base"\nfile = "b.stl"\nunit = "furlong"\n', "unknown unit 'furlong'"),
        ('[[body]]\nbody = "base"\nfile = "b.stl"\ncolor = [1, 2]\n', "'color' must be 3 finite numbers in"),
        ("[[body]\n", "cannot be read"),
    ],
)
def test_malformed_manifests_are_clear_errors(tmp_path, text, message):
    (tmp_path / "manifest.toml").write_text(text)
    with pytest.raises(MeshError, match=message):
        read_manifest(tmp_path)


# ---------------------------------------------------------------------- poses, decimation, scales
def test_body_poses_come_from_pus6_kinematics():
    mech = Mechanism.paper()
    x = HOME + np.array([0.01, -0.005, 0.02, 0.05, -0.1, 0.08])
    poses = body_poses(mech, x)
    joints = mech.joint_positions(x)
    np.testing.assert_allclose(poses.position["platform"], x[:3])
    np.testing.assert_allclose(transforms.SO3(poses.wxyz["platform"]).as_matrix(), joints["rotation"], atol=1e-12)
    for k in range(6):
        np.testing.assert_allclose(poses.position[f"slider_{k + 1}"], joints["sliders"][k])
        np.testing.assert_allclose(poses.position[f"link_{k + 1}"], joints["link_centres"][k])
        link_y = transforms.SO3(poses.wxyz[f"link_{k + 1}"]).apply(np.array([0.0, 1.0, 0.0]))
        np.testing.assert_allclose(link_y, mech.leg_directions(x)[k], atol=1e-12)
    np.testing.assert_allclose(static_poses(mech).position["rail_2"], mech.params.rail_points[1])


def test_rotation_between_handles_parallel_and_opposite_vectors():
    y = np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(rotation_between(y, y), [1, 0, 0, 0])
    flipped = transforms.SO3(rotation_between(y, -y)).apply(y)
    np.testing.assert_allclose(flipped, -y, atol=1e-12)


def test_envelope_keeps_every_peak():
    t = np.linspace(0.0, 50.0, 50_001)
    values = np.column_stack([np.sin(7 * t), np.cos(3 * t)])
    values[31_234, 1] = 9.0  # one-sample spike
    dt, dv = envelope(t, values, 600)
    assert dt.shape == (1200,) and dv.shape == (1200, 2) and np.all(np.diff(dt) >= 0)
    np.testing.assert_array_equal(dv.max(axis=0), values.max(axis=0))
    np.testing.assert_array_equal(dv.min(axis=0), values.min(axis=0))
    short = t[:10]
    assert envelope(short, values[:10], 600)[0] is short
    np.testing.assert_array_equal(evenly_spaced(10, 4), [0, 3, 6, 9])


def test_scales_colours_and_readouts():
    assert [nice_number(v) for v in (1562.0, 1.0, 3.3)] == [1000.0, 1.0, 2.0]
    assert [nice_number(v, up=True) for v in (6.4e-5, 1.0, 3.3)] == pytest.approx([1e-4, 1.0, 5.0])
    scale = ErrorScale.for_max_error(6.4e-5)  # 0.08 m / 64 µm = 1250 -> 1000
    assert (scale.exaggeration, scale.colour_limit) == pytest.approx((1000.0, 1e-4))
    assert "x1000" in scale.legend() and "100 µm" in scale.legend()
    # A large angle error caps k: 0.25 rad / 0.01 rad = 25 -> 20.
    assert ErrorScale.for_max_error(6.4e-5, 0.01).exaggeration == 20.0
    assert scale.with_exaggeration(5.0).exaggeration == 5.0 and scale.with_exaggeration(5.0).colour_limit == 1e-4
    with pytest.raises(ValueError, match="positive"):
        scale.with_exaggeration(0.0)
    assert error_colour(0.0, 1.0) == (60, 190, 90) and error_colour(5.0, 1.0) == (220, 40, 40)
    assert (format_length(0.0123), format_length(1.2e-5), format_angle(4.5e-5)) == ("12.3 mm", "12 µm", "45 µrad")
    assert (format_length(8.72e-9), format_length(-4e-7), format_angle(4.1e-8)) == ("8.72 nm", "-400 nm", "41 nrad")
    assert format_length(0.0) == "0 m" and format_length(9.9996e-4) == "1 mm"


def test_exaggerated_pose_and_arrow_threshold():
    x_d = HOME + np.array([0.01, 0.0, -0.02, 0.1, 0.0, 0.0])
    error = np.array([3e-5, -1e-5, 2e-5, 1e-4, -2e-4, 5e-5])
    np.testing.assert_allclose(exaggerated_pose(x_d + error, x_d, 200.0), x_d + 200.0 * error)
    rows = np.tile(x_d, (3, 1))
    np.testing.assert_allclose(exaggerated_pose(rows + error, rows, 1.0), rows + error)
    # The arrow is drawn only when k |e_p| reaches the threshold (round-off errors draw nothing).
    assert not arrow_shown(1e-12, 1000.0)
    assert arrow_shown(ARROW_MIN_LENGTH / 100.0, 100.0) and not arrow_shown(0.99 * ARROW_MIN_LENGTH / 100.0, 100.0)


def test_saddle_rises_front_to_back_along_z(meshes):
    """docs/conventions.md: x lateral, +z the front; the saddle's ends rise along z, its sides fall along x."""
    top = meshes["platform"].vertices
    saddle = top[top[:, 1] > 0.012]  # above the disc and the joint balls
    ends = saddle[(np.abs(saddle[:, 2]) > 0.8 * np.abs(saddle[:, 2]).max()) & (np.abs(saddle[:, 0]) < 0.01)]
    sides = saddle[(np.abs(saddle[:, 0]) > 0.8 * np.abs(saddle[:, 0]).max()) & (np.abs(saddle[:, 2]) < 0.01)]
    middle = saddle[(np.abs(saddle[:, 0]) < 0.01) & (np.abs(saddle[:, 2]) < 0.01)]
    assert ends[:, 1].max() > middle[:, 1].max() + 0.02  # rises 30 mm towards front and back
    assert sides[:, 1].max() < middle[:, 1].max()  # falls towards the sides
    assert np.ptp(saddle[:, 2]) > np.ptp(saddle[:, 0])  # longer front to back


def test_rails_cover_the_stroke_the_run_uses(meshes):
    mech = Mechanism.paper()
    poses = np.tile(HOME, (5, 1))
    poses[:, 1] += np.linspace(0.0, 0.3, 5)  # climbs 0.3 m
    top = rail_top(mech, poses)
    highest = (mech.joint_positions(poses[-1])["sliders"] - mech.params.rail_points) @ mech.params.rail_axis
    assert top == pytest.approx(highest.max() + RAIL_MARGIN)
    rail = trimmed_rail(meshes["rail_1"], top)
    assert rail.vertices[:, 1].max() == pytest.approx(top, abs=1e-6)
    assert rail.vertices[:, 1].min() == pytest.approx(meshes["rail_1"].vertices[:, 1].min(), abs=1e-7)  # the foot stays
    with pytest.raises(ValueError, match="below the rail's foot"):
        trimmed_rail(meshes["rail_1"], -1.0)


# ---------------------------------------------------------------------- recordings and the player
def test_open_results_reads_what_the_viewer_needs(synthetic):
    recording, mechanism, note = open_results(synthetic)
    assert len(recording) == 101 and recording.name == "synthetic demo"
    assert "no scenario.toml" in note and mechanism.params.link_length == pytest.approx(0.2582)
    snapshot = recording.snapshot()
    np.testing.assert_allclose(snapshot.x[:, 0] - snapshot.x_d[:, 0], 1e-3)
    assert snapshot.max_position_error() == pytest.approx(1e-3)
    assert recording.index_at(0.555) == 55 and recording.index_at(-1) == 0 and recording.index_at(9) == 100


def test_open_results_uses_the_runs_mechanism(tmp_path):
    out = tmp_path / "run"
    assert pus6_main(["run", "paper-case1", "--duration", "0.01", "--out", str(out), "--no-plots", "--quiet"]) == 0
    recording, _, note = open_results(out)
    assert note == "" and len(recording) == 11 and recording.name == "paper-case1 digital-ade-nftsm"


def test_events_from_the_scenario_and_the_metrics(synthetic):
    run = open_run(synthetic)
    assert disturbance_intervals(run) == [] and supervisor_stops(run.metrics) == []
    run.metrics["disturbance_steps_s"] = [0.2, 0.4, 0.9]
    assert disturbance_intervals(run) == [(0.2, 0.4), (0.9, 1.0)]
    stops = {"supervisor_stops_s": [0.7], "supervisor_events": [{"t": 0.3, "kind": "hold"}, {"time_s": None}]}
    assert supervisor_stops(stops) == [0.3, 0.7]
    tripped = {"supervisor_tripped": True, "supervisor_time_s": 0.45, "supervisor_reason": "stroke"}
    assert supervisor_stops(tripped) == [0.45] and supervisor_stops({**tripped, "supervisor_tripped": False}) == []
    assert gait_phase(2.75, 1.1) == pytest.approx(50.0)


def test_units_and_the_runs_table(synthetic):
    assert display_unit("m", 3e-4) == (1e6, "µm") and display_unit("rad", 0.02) == (1e3, "mrad")
    assert display_unit("N", 300.0) == (1.0, "N") and display_unit("m", 0.0) == (1.0, "m")
    run = open_run(synthetic)
    metrics = {"scenario": "paper-case1", "stable": True, "duration_s": 50.0, "max_abs_position_error_m": 1e-4}
    paper = Run(run.recording, run.mechanism, metrics)
    table = runs_table([paper, run])
    assert "| metric | run 1 | run 2 | paper |" in table
    # bars escaped in a table cell; the per-axis maximum and the norm have distinct names
    assert "| largest single-axis \\|position error\\| (m) | 0.0001 | – | 0.0045 |" in table
    assert "| peak \\|e_p\\|, the norm (m) | 0.001 | 0.001 | – |" in table  # from every sample of the runs
    assert "max \\|position error\\|" not in table
    wide = runs_table([Run(run.recording, run.mechanism, {"rms_position_error_m": 6.406e-05})], nowrap=True)
    assert '| rms position error (m) | <span style="white-space:nowrap">6.406e-05</span> |' in wide
    short = Run(run.recording, run.mechanism, {**paper.metrics, "duration_s": 7.0})
    assert "paper |" not in runs_table([short]) and "50-s runs only" in runs_table([short])
    assert "document.title='pus6: a \\'b\\''" in title_html("pus6: a 'b'").replace("&#x27;", "'")

def test_a_growing_recording_keeps_consistent_snapshots():
    recording = Recording("live", capacity=2)
    for k in range(5):
        recording.append(0.1 * k, {"x": HOME + k, "x_d": HOME, "tau": np.full(6, k), "d": np.full(6, -k)})
    snapshot = recording.snapshot()
    assert len(snapshot) == 5 and recording.end == pytest.approx(0.4)
    assert snapshot.x.shape == snapshot.tau.shape == (5, 6) and not snapshot.x.flags.writeable
    assert recording.sample(3).tau[0] == 3.0
    assert "d" in recording.available and recording.signal("d")[4, 0] == -4.0
    with pytest.raises(ViewerError, match="no signal 'dq'"):
        recording.signal("dq")


def test_typed_times_snap_to_the_nearest_sample():
    time_ = np.arange(12_001) * 1e-3  # 5.1 is stored as 5.1000000000000005 here
    assert time_[5100] > 5.1
    poses = np.tile(HOME, (len(time_), 1))
    recording = Recording.from_arrays("r", time_, poses, poses, np.zeros((len(time_), 6)))
    assert recording.index_at(5.1) == 5099  # the floor lookup misses it
    snapped = [recording.nearest_index(t) for t in np.round(time_[1:-1], 3)]
    np.testing.assert_array_equal(snapped, np.arange(1, len(time_) - 1))
    assert recording.nearest_index(5.1004) == 5100 and recording.nearest_index(5.1006) == 5101
    player = Player(recording, lambda index: None)
    player.seek(5.1)
    assert player.time == time_[5100]
    player.step(-2)
    assert player.time == time_[5098] and not player.playing


def test_other_signals_are_read_from_the_folder_on_demand(tmp_path):
    out = tmp_path / "run"
    assert pus6_main(["run", "paper-case2", "--duration", "5.2", "--out", str(out), "--no-plots", "--quiet"]) == 0
    run = open_run(out)
    assert {"d", "dq", "dq_hat", "s"} <= set(run.recording.available)
    np.testing.assert_allclose(run.recording.signal("dq"), load_results(out, signals=("dq",)).signals["dq"])
    signals = chart_signals(run)
    expected = {"Δq vs Δq̂ x", "sliding variable s", "slider stroke d", "slider speed", "actuator forces"}
    assert expected <= set(signals)
    speed = signals["slider speed"].values(run)
    d = run.recording.signal("d")
    np.testing.assert_allclose(speed[1:-1], (d[2:] - d[:-2]) / (2 * 1e-3), rtol=1e-6, atol=1e-9)
    gait_names = chart_signals(run, gait=True)["angle error"].labels
    assert gait_names == ("tilt", "rotation", "obliquity")
    assert disturbance_intervals(run) == [(5.0, 5.2)]  # the scenario's 5 N step from 5 s to 6 s, clipped

def test_player_plays_pauses_seeks_and_loops():
    time_ = np.arange(201) * 0.01
    recording = Recording.from_arrays("r", time_, np.tile(HOME, (201, 1)), np.tile(HOME, (201, 1)), np.zeros((201, 6)))
    shown = []
    player = Player(recording, shown.append)
    with pytest.raises(TimeoutError, match="within 0.05 s"):
        player.settle(timeout=0.05)  # not started: nothing is drawn
    player.start()
    try:
        player.settle()
        time.sleep(0.2)
        assert shown == [0]  # the first frame, then nothing while paused
        player.speed = 5.0
        player.play()
        time.sleep(0.3)
        assert player.playing and shown[-1] > 20
        player.pause()
        time.sleep(0.1)
        count = len(shown)
        time.sleep(0.2)
        assert len(shown) == count
        player.seek(1.5)
        player.settle()
        assert shown[-1] == 150
        player.play()
        time.sleep(0.2)  # 1 s at speed 5: past the end of the 2-s recording, wrapped to the start
        assert player.playing and player.time < 1.5
    finally:
        player.stop()


# ---------------------------------------------------------------------- app, live mode, export
def test_viewer_app_shows_samples(synthetic, meshes):
    run = open_run(synthetic)
    app = ViewerApp([run], meshes, port=0, step=0.01)
    try:
        assert app.url.startswith("http://127.0.0.1:")
        session = app.open_session()
        session.seek(0.5)
        session.player.settle()
        np.testing.assert_allclose(session.platform_centre(), run.recording.sample(50).x[:3])
        assert session.timeline.readout.content.startswith("**t = 0.500 s** of 1.000 s")
        layer = session.scene.layers[0]
        sample = run.recording.sample(50)
        k = session.scene.scale.exaggeration
        np.testing.assert_allclose(layer.platform.position, sample.x_d[:3] + k * sample.position_error, atol=1e-6)
        session.set_exaggeration(7.0)
        session.player.settle()
        np.testing.assert_allclose(layer.platform.position, sample.x_d[:3] + 7.0 * sample.position_error, atol=1e-6)
        session.add_bookmark()
        assert session.bookmarks.options == ("–", "0.500 s") and session.bookmarks.value == "–"
        session.seek(app.peak_time)
        assert session.player.time == pytest.approx(app.peak_time)
    finally:
        app.close()


def test_chart_windows_are_full_resolution(tmp_path, meshes):
    folder = write_synthetic_results(tmp_path / "long", duration=20.0, step=1e-3)
    run = open_run(folder)
    app = ViewerApp([run, open_run(folder)], meshes, port=0, step=1e-3)
    try:
        charts = app.open_session().charts
        time_, columns, full = charts._series_data("position error", (0.0, 20.0))
        assert not full and len(time_) == 1200 and len(columns) == 2
        time_, columns, full = charts._slice("position error", (5.0, 7.0))
        assert full and len(time_) == 2001 <= FULL_RESOLUTION_POINTS
        error = run.recording.snapshot().x - run.recording.snapshot().x_d
        np.testing.assert_array_equal(columns[0], error[5000:7001, :3])
        charts.window.value = "2 s"
        charts._window_changed()
        plot = charts._slots[0]["plot"]
        assert len(plot.data[0]) == 2001 + 4  # the samples and the cursor's four points
    finally:
        app.close()


def test_live_viewer_follows_the_run(capsys):
    scenario = load_scenario("paper-case1").with_overrides(duration=0.05)
    live = LiveViewer(scenario, DEFAULT_MANIFEST, port=0)
    try:
        assert "watch the run at http://127.0.0.1:" in capsys.readouterr().out
        session = live.app.open_session()
        result = scenario.run(observer=live.sample)
        assert len(live.recording) == len(result.time) == 51
        time.sleep(0.8)  # a player tick and an overview refresh
        assert session.player.time == pytest.approx(0.05)
        np.testing.assert_allclose(session.platform_centre(), result.signals["x"][-1, :3])
        np.testing.assert_allclose(live.recording.signal("dq_hat"), result.signals["dq_hat"])
    finally:
        live.app.close()


def test_live_viewer_stops_waiting_for_a_tab_on_a_stop_request(capsys):
    scenario = load_scenario("paper-case1").with_overrides(duration=0.05)
    live = LiveViewer(scenario, DEFAULT_MANIFEST, port=0, wait=True)
    try:
        requests = iter([False, False, True])
        started = time.perf_counter()
        live.start(lambda: next(requests))  # no tab ever connects
        assert time.perf_counter() - started < 5 * LiveViewer.POLL + 1.0
        assert "stopped while waiting for a browser tab" in capsys.readouterr().out
    finally:
        live.app.close()


def test_sigterm_while_waiting_for_a_tab_stops_the_run(tmp_path):
    """``pus6 run --view --view-wait`` without a browser: SIGTERM ends the wait, exit 143, no traceback."""
    out = tmp_path / "live"
    command = [sys.executable, "-m", "pus6", "run", "paper-case1", "--duration", "0.5", "--out", str(out),
               "--no-plots", "--quiet", "--view", "--view-port", "0", "--view-wait"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for line in process.stdout:
            if "waiting for a browser tab" in line:
                break
        else:
            pytest.fail(f"the run never waited for a tab: {process.stderr.read()}")
        process.send_signal(signal.SIGTERM)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    assert process.returncode == 143, stderr
    assert "Traceback" not in stderr and "stopped while waiting for a browser tab" in stdout
    assert "pus6 run: SIGTERM: interrupted before the first sample; nothing written" in stderr
    assert not out.exists()  # nothing was simulated, so no results folder (and no lock left behind)


def test_export_writes_one_standalone_html_file(synthetic, meshes, tmp_path):
    run = open_run(synthetic)
    summary = export_html(run, meshes, tmp_path / "run.html", fps=10.0)
    assert summary.frames == 11 and summary.size == (tmp_path / "run.html").stat().st_size
    html = (tmp_path / "run.html").read_text()
    assert "window.__VISER_EMBED_DATA__" in html and "http://127.0.0.1" not in html
    assert 'id="pus6-charts"' in html and "data:image/png;base64," in html  # the charts travel with it


def test_export_frames_land_on_samples(synthetic):
    run = open_run(synthetic)
    times = frame_times(run, fps=7.0)  # 1/7 s is not a multiple of the 10-ms step
    samples = run.recording.snapshot().time
    assert np.isin(times, samples).all() and len(times) == 8
    np.testing.assert_allclose(times, np.arange(8) / 7.0, atol=0.005)
    with pytest.raises(ViewerError, match="frame rate must be positive"):
        frame_times(run, 0.0)


# ---------------------------------------------------------------------- commands
def test_commands_have_help():
    for args in (["view", "--help"], ["meshes", "--help"]):
        with pytest.raises(SystemExit) as exit_:
            pus6_main(args)
        assert exit_.value.code == 0
    done = subprocess.run([sys.executable, "-m", "viewer", "--help"], capture_output=True, text=True)
    assert done.returncode == 0 and "RESULTS_DIR" in done.stdout


def test_run_has_the_view_options(capsys):
    with pytest.raises(SystemExit):
        pus6_main(["run", "--help"])
    assert "--view" in capsys.readouterr().out


def test_view_reports_a_missing_results_folder(tmp_path, capsys):
    assert pus6_main(["view", str(tmp_path / "nowhere")]) == 2
    assert f"pus6 view: error: results folder not found: {tmp_path / 'nowhere'}" in capsys.readouterr().err
    done = subprocess.run([sys.executable, "-m", "viewer", str(tmp_path / "nowhere")], capture_output=True, text=True)
    assert done.returncode == 2 and "results folder not found" in done.stderr


def test_view_rejects_export_with_video_and_files_among_folders(synthetic, tmp_path, capsys):
    args = ["view", str(synthetic), "--export", str(tmp_path / "a.html"), "--video", str(tmp_path / "a.mp4")]
    assert pus6_main(args) == 2
    assert "--export and --video each write a file and exit" in capsys.readouterr().err
    assert pus6_main(["view", str(synthetic), str(synthetic / "metrics.json")]) == 2
    assert "metrics.json is a file, not a results folder" in capsys.readouterr().err


def test_view_reports_a_bad_mesh_before_serving(synthetic, tmp_path, capsys):
    manifest = _manifest_with(tmp_path, "slider_2", "lost.stl")
    assert pus6_main(["view", str(synthetic), "--meshes", manifest]) == 2
    err = capsys.readouterr().err
    assert "pus6 view: error: mesh file" in err and "lost.stl" in err and "'slider_2'" in err


def test_meshes_command_writes_a_manifest(tmp_path, capsys):
    assert pus6_main(["meshes", "--out", str(tmp_path / "m"), "--rail-length", "0.6"]) == 0
    assert "manifest.toml" in capsys.readouterr().out
    rails = load_meshes(read_manifest(tmp_path / "m"))["rail_1"].vertices
    assert rails[:, 1].max() == pytest.approx(0.6, abs=1e-6)


GAIT_SCENARIO = """
name = "gait-test"
duration = 0.3

[trajectory]
kind = "gait"
age = 7

[controller]
kind = "digital-ade-nftsm"

[simulation]
mode = "sampled"
step = 0.001
"""


def test_gait_runs_show_the_phase_and_clinical_names(tmp_path, meshes):
    (tmp_path / "gait.toml").write_text(GAIT_SCENARIO)
    out = tmp_path / "run"
    assert pus6_main(["run", str(tmp_path / "gait.toml"), "--out", str(out), "--no-plots", "--quiet"]) == 0
    run = open_run(out)
    app = ViewerApp([run], meshes, port=0, step=1e-3)
    try:
        stride = app.stride_time
        assert stride == pytest.approx(run.scenario.trajectory().stride_time) and stride > 0.5
        session = app.open_session()
        session.seek(0.25)
        session.player.settle()
        phase = 100.0 * 0.25 / stride
        assert f"gait phase {phase:.0f} %" in session.timeline.readout.content
        assert app.signals["angle error"].labels == ("tilt", "rotation", "obliquity")
        assert app.signals["position error"].labels == ("lateral", "vertical", "anteroposterior")
        assert "tilt" in session.charts._slots[1]["legend"].content  # the second chart: angle error
    finally:
        app.close()


# ---------------------------------------------------------------------- compare view, labels, wording
def test_labels_sit_beside_the_platform_for_every_camera_preset():
    for preset, offset in CAMERA_PRESETS.items():
        camera, look_at = np.asarray(offset, dtype=float), np.zeros(3)
        label = label_offset(camera, look_at)
        forward = (look_at - camera) / np.linalg.norm(camera - look_at)
        right = np.cross(forward, (0.0, 1.0, 0.0))
        right /= np.linalg.norm(right)
        sideways = label - label[1] * np.array([0.0, 1.0, 0.0])
        # beside the platform as the camera sees it: to the screen's right, beyond its 10-cm rim,
        # never along the line of sight (in the side preset the old +x offset pointed at the camera)
        assert abs(float(sideways @ forward)) < 1e-9, preset
        assert float(sideways @ right) > 0.2 and np.linalg.norm(sideways) == pytest.approx(LABEL_OFFSET[0]), preset
    np.testing.assert_allclose(label_offset(np.array([0.0, 2.0, 0.0]), np.zeros(3)), LABEL_OFFSET)  # straight down


def test_gait_readout_names_the_axes_as_the_charts_do(synthetic):
    sample = open_run(synthetic).recording.sample(10)
    text = readout([sample], ["run 1"], 1.0, 12.0, axis_names(True)[0])
    assert "(lateral 1 mm, vertical 0 m, anteroposterior 0 m)" in text and "(x " not in text
    assert "(x 1 mm, y 0 m, z 0 m)" in readout([sample], ["run 1"], 1.0)


def test_the_difference_exists_only_on_common_sample_times(tmp_path):
    fine = open_run(write_synthetic_results(tmp_path / "fine", duration=1.0, step=0.01))
    short = open_run(write_synthetic_results(tmp_path / "short", duration=0.5, step=0.01, error=2e-3))
    coarse = open_run(write_synthetic_results(tmp_path / "coarse", duration=1.0, step=0.02))
    assert common_samples(fine, short) == (51, "") and timeline_run([short, fine]) == 1
    assert common_samples(fine, coarse) == (0, "the runs are sampled every 10 ms and 20 ms")
    axes = axis_names(False)
    summary = difference_summary([fine, short, coarse], axes)
    assert "largest \\|run 2 − run 1\\| over their 51 common samples (0 s to 0.5 s): position error x 1 mm" in summary
    assert "no difference signal run 3 − run 1: the runs are sampled every 10 ms and 20 ms" in summary
    scale = shared_scale([fine, short])
    assert scale.exaggeration == ErrorScale.for_max_error(2e-3, 2e-4).exaggeration
    assert "for every run (from the largest errors of all runs) | colour: run" in scale.legend()
    assert "peak \\|e_p\\| 2 mm (run 2)" in scale_note([fine, short]) and scale_note([fine]) == ""


def test_compare_events_peaks_and_bookmarks_are_per_run(tmp_path, meshes):
    one = open_run(write_synthetic_results(tmp_path / "one", duration=1.0, step=0.01))
    two = open_run(write_synthetic_results(tmp_path / "two", duration=1.0, step=0.01, error=3e-3))
    two.metrics["disturbance_steps_s"] = [0.2, 0.4]
    app = ViewerApp([one, two], meshes, port=0, step=0.01)
    try:
        assert app.peak_run == 1 and app.peak_time == app.events[1].peak_time
        session = app.open_session()
        assert "run 2: disturbance 0.2 s to 0.4 s" in session.events.content
        assert "run 1: disturbance" not in session.events.content
        assert session.bookmarks.options[1:] == tuple(
            sorted((f"{e.peak_time:.3f} s: run {k + 1} peak |e_p|" for k, e in enumerate(app.events)),
                   key=lambda o: float(o.split()[0]))
        )
        session.jump_to_peak()
        assert session.player.time == app.peak_time
        assert session.peak_note.content.startswith("jumped to run 2 (synthetic demo): peak \\|e_p\\| 3 mm")
    finally:
        app.close()


def test_the_difference_chart_says_why_it_is_missing(tmp_path, meshes):
    fine = open_run(write_synthetic_results(tmp_path / "fine", duration=1.0, step=0.01))
    coarse = open_run(write_synthetic_results(tmp_path / "coarse", duration=1.0, step=0.02, error=2e-3))
    app = ViewerApp([fine, coarse], meshes, port=0, step=0.01)
    try:
        charts = app.open_session().charts
        charts.mode.value = "run 2 − run 1"
        charts._mode_changed()
        legend = charts._slots[0]["legend"].content
        assert "run 2 − run 1: no difference signal: the runs are sampled every 10 ms and 20 ms" in legend
        assert charts._slots[0]["plot"].title.startswith("position error, run 2 − run 1")
    finally:
        app.close()


def test_a_parquet_run_is_read_for_only_the_columns_the_viewer_needs(tmp_path, monkeypatch):
    folder = write_synthetic_results(tmp_path / "big", duration=3.0, step=1e-3, format="parquet", busy=True)
    import pyarrow.parquet as pq  # pyarrow: the test spies on its Parquet reads

    read = []  # the columns of every Parquet read, whichever of pyarrow's readers does it
    real_read, real_read_table = pq.ParquetFile.read, pq.read_table

    def spy(self, columns=None, *args, **kwargs):
        read.append(tuple(columns) if columns is not None else ("every column",))
        return real_read(self, columns, *args, **kwargs)

    def spy_table(source, *args, columns=None, **kwargs):
        read.append(tuple(columns) if columns is not None else ("every column",))
        return real_read_table(source, *args, columns=columns, **kwargs)

    monkeypatch.setattr(pq.ParquetFile, "read", spy)
    monkeypatch.setattr(pq, "read_table", spy_table)
    run = open_run(folder)
    needed = {"time", *(f"{name}[{j}]" for name in ("x", "x_d", "tau") for j in range(1, 7))}
    assert {column for columns in read for column in columns} == needed
    assert {"dq", "s", "x_dot"} <= set(run.recording.available)  # offered to the charts, not read
    back = load_results(folder)
    np.testing.assert_array_equal(run.recording.snapshot().x, back.signals["x"])
    np.testing.assert_array_equal(run.recording.snapshot().tau, back.signals["tau"])
    read.clear()
    np.testing.assert_array_equal(run.recording.signal("dq"), back.signals["dq"])  # read on demand
    assert {column for columns in read for column in columns} == {f"dq[{j}]" for j in range(1, 7)}


def test_charts_zoom_pan_show_up_to_six_and_give_the_visible_samples_as_csv(tmp_path, meshes):
    folder = write_synthetic_results(tmp_path / "run", duration=20.0, step=1e-3)
    run = open_run(folder)
    app = ViewerApp([run], meshes, port=0, step=1e-3)
    try:
        session = app.open_session()
        charts = session.charts
        assert charts.titles() == ("position error", "angle error", "actuator forces")
        charts.count.value = "6"
        charts._count_changed()
        assert len(charts.titles()) == MAX_CHARTS == 6 and all(slot["plot"].visible for slot in charts._slots)
        session.seek(10.0)
        session.player.settle()  # the player thread has drawn t = 10 s: its cursor is the one zoom centres on
        assert charts.visible_range() == (0.0, 20.0)
        charts.zoom_step("zoom in")
        assert charts.visible_range() == pytest.approx((5.0, 15.0))
        for _ in range(3):
            charts.zoom_step("zoom in")
        assert charts.visible_range() == pytest.approx((9.375, 10.625))
        plot = charts._slots[0]["plot"]
        assert len(plot.data[0]) == 1251 + 4  # every sample of the range (and the cursor's four points)
        charts.zoom_step("pan ▶")
        assert charts.visible_range() == pytest.approx((10.0, 11.25))
        name, text = charts.visible_csv(0)
        assert name == "position_error_10.000-11.250s.csv"
        header, *rows = text.splitlines()
        assert header == "time (s),x (m),y (m),z (m)"
        table = np.array([[float(v) for v in row.split(",")] for row in rows])
        back = load_results(folder)
        inside = (back.time >= 10.0 - 1e-12) & (back.time <= 11.25 + 1e-12)
        np.testing.assert_array_equal(table[:, 0], back.time[inside])  # every sample, exactly
        np.testing.assert_array_equal(table[:, 1:], (back.signals["x"] - back.signals["x_d"])[inside, :3])
        charts.zoom_step("zoom out")
        charts.zoom_step("whole run")
        assert charts.visible_range() == (0.0, 20.0) and charts.window.value == "whole run"
        name, text = charts.visible_csv(2)
        assert text.count("\n") == 1 + 20001 and text.startswith("time (s),leg 1 (N),")
    finally:
        app.close()
