"""The view saved in a results folder (``view.toml``): written by *Save view*, read by every tab and export.

Without a browser: the file's round trip and errors, a session (on the server's own GUI) that
starts from a saved view and saves what it shows, and the exports using the saved bookmarks
and exaggeration. tests/test_viewer_state_browser.py reloads a real tab.
"""

from __future__ import annotations

import shutil

import pytest

from viewer.app import ViewerApp
from viewer.cli import main as viewer_main
from viewer.demo import write_synthetic_results
from viewer.errors import ViewerError
from viewer.manifest import DEFAULT_MANIFEST, load_meshes, read_manifest
from viewer.recording import open_run
from viewer.view_state import VIEW_FILE, ViewState, read_view, write_view

SAVED = ViewState(
    time=1.25,
    exaggeration=200.0,
    charts=("|e_p|", "position error", "actuator forces", "angle error"),
    window="0.5 s",
    camera_position=(0.5, 0.9, 0.7),
    camera_look_at=(0.0, 0.3, 0.0),
    bookmarks=(("start", 0.0), ("look here", 1.5)),
)


@pytest.fixture()
def folder(tmp_path):
    return write_synthetic_results(tmp_path / "run", duration=2.0, step=0.01)


@pytest.fixture(scope="module")
def meshes():
    return load_meshes(read_manifest(DEFAULT_MANIFEST))


def test_a_saved_view_reads_back_and_bad_values_are_named(folder):
    assert read_view(folder) == ViewState()  # nothing saved yet
    path = write_view(folder, SAVED)
    assert path == folder / VIEW_FILE and read_view(folder) == SAVED
    assert open_run(folder).unverified == ""  # not one of the run's recorded files
    path.write_text('[view]\nexaggeration = -3\n')
    with pytest.raises(ViewerError, match=r"view.toml: \[view\] exaggeration must be a positive number, got -3"):
        read_view(folder)
    path.write_text('[[bookmark]]\nname = "x"\ntime_s = "soon"\n')
    with pytest.raises(ViewerError, match=r"\[\[bookmark\]\] 1 time_s must be a number, got 'soon'"):
        read_view(folder)


def test_a_tab_starts_from_the_saved_view_and_saves_what_it_shows(folder, meshes):
    write_view(folder, SAVED)
    app = ViewerApp([open_run(folder)], meshes, port=0, step=0.01)
    try:
        session = app.open_session()
        session.player.settle()
        assert session.player.time == pytest.approx(1.25)
        assert session.timeline.k == 200.0 and session.scene.scale.exaggeration == 200.0
        assert session.charts.titles() == SAVED.charts and session.charts.window.value == "0.5 s"
        assert session.bookmarks.options == ("–", "0.000 s: start", "1.500 s: look here")
        session.seek(0.5)
        session.add_bookmark("  half a second ")
        session.set_exaggeration(5.0)
        session.timeline.exaggeration.value = "x5"
        session.save_view()
        assert session.save_note.content.startswith(f"saved to {folder / VIEW_FILE} at t = 0.500 s")
        saved = read_view(folder)
        assert saved.time == pytest.approx(0.5) and saved.exaggeration == 5.0 and saved.charts == SAVED.charts
        assert saved.bookmarks == (("start", 0.0), ("half a second", 0.5), ("look here", 1.5))
    finally:
        app.close()


def test_a_broken_saved_view_is_reported_in_the_panel_not_fatal(folder, meshes):
    (folder / VIEW_FILE).write_text("[view\n")
    app = ViewerApp([open_run(folder)], meshes, port=0, step=0.01)
    try:
        session = app.open_session()
        assert session.save_note.content.startswith("saved view not used: ") and session.player.time == 0.0
    finally:
        app.close()


def test_exports_show_the_saved_bookmarks(folder, tmp_path, capsys):
    pytest.importorskip("rerun.chunk", reason="the Rerun export needs rerun-sdk")
    from rerun.chunk import RrdReader

    write_view(folder, SAVED)
    assert viewer_main([str(folder), "--export", str(tmp_path / "run.html"), "--export-fps", "5"]) == 0
    page = (tmp_path / "run.html").read_text()
    listed = page.split('id="pus6-bookmarks"', 1)[1].split("</div>", 1)[0]
    assert "<li>0.000 s: start</li><li>1.500 s: look here</li>" in listed
    assert viewer_main([str(folder), "--rerun", str(tmp_path / "run.rrd")]) == 0
    texts = [
        text[0]
        for chunk in RrdReader(tmp_path / "run.rrd").stream()
        if chunk.entity_path == "/events"
        for text in chunk.to_record_batch().column("TextLog:text").to_pylist()
    ]
    assert "bookmark look here at 1.5 s" in texts and "bookmark start at 0 s" in texts
    capsys.readouterr()
    shutil.rmtree(folder)
