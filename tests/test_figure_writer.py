"""pus6.results.figure_writer: every other figure drawn in a forked helper process, the same files as when
drawn here, and every failure of the helper made good by this process."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest
from matplotlib.figure import Figure

from pus6.results import plots
from pus6.results.figure_writer import figure_helper, helper_allowed, write_figure
from pus6.scenario import load_scenario

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="os.fork: the helper exists on Linux only")

PARENT = os.getpid()


def _drawn_by(pid_file: Path, fail_in_child: bool = False):
    """A figure maker that notes the process that draws it (and fails there if asked)."""

    def make() -> Figure:
        with pid_file.open("a") as out:
            out.write(f"{os.getpid()}\n")
        if fail_in_child and os.getpid() != PARENT:
            raise RuntimeError("only in the helper")
        figure = Figure(figsize=(2, 2))
        figure.subplots().plot([0, 1], [1, 0])
        return figure

    return make


def _write_all(folder: Path, figures, parallel: bool = True) -> None:
    with figure_helper(folder, figures, parallel) as mine:
        for name in mine:
            write_figure(folder, name, figures[name])


def _children() -> set[str]:
    """Child processes of this process's main thread (Linux)."""
    return set(Path(f"/proc/{os.getpid()}/task/{os.getpid()}/children").read_text().split())


def _pids(path: Path) -> list[int]:
    return [int(line) for line in path.read_text().split()]


def test_every_other_figure_is_drawn_by_a_helper_process(tmp_path):
    assert helper_allowed(), "Linux with two CPUs and no other thread: the helper must be used here"
    figures = {f"f{k}.png": _drawn_by(tmp_path / f"pid{k}") for k in range(4)}
    _write_all(tmp_path, figures)
    pids = [_pids(tmp_path / f"pid{k}") for k in range(4)]
    assert all(len(p) == 1 for p in pids)
    assert pids[0] == pids[2] != [PARENT] and pids[1] == pids[3] == [PARENT]
    assert all((tmp_path / name).stat().st_size > 0 for name in figures)


def test_the_files_are_those_drawn_in_one_process(tmp_path):
    result = load_scenario("paper-case2").with_overrides(duration=0.3).run()
    makers = plots.closed_loop_figure_makers(result, "paper-case2")
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    _write_all(tmp_path / "one", makers, parallel=False)
    _write_all(tmp_path / "two", makers)
    for name in makers:
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes(), name


def test_a_helper_that_fails_is_made_good_here(tmp_path):
    figures = {"a.png": _drawn_by(tmp_path / "pid-a", fail_in_child=True), "b.png": _drawn_by(tmp_path / "pid-b")}
    _write_all(tmp_path, figures)
    first = _pids(tmp_path / "pid-a")
    assert len(first) == 2 and first[0] != PARENT and first[1] == PARENT  # tried there, then drawn here
    assert (tmp_path / "a.png").stat().st_size > 0 and (tmp_path / "b.png").stat().st_size > 0


def test_a_figure_that_always_fails_raises_here_and_leaves_no_helper(tmp_path):
    def broken() -> Figure:
        raise RuntimeError("figure failed")

    figures = {"broken.png": broken, "fine.png": _drawn_by(tmp_path / "pid")}
    before = _children()
    with pytest.raises(RuntimeError, match="figure failed"):
        _write_all(tmp_path, figures)
    assert _pids(tmp_path / "pid") == [PARENT] and (tmp_path / "fine.png").is_file()
    assert _children() <= before  # the helper tried, failed and was waited for


def test_with_another_thread_running_everything_is_drawn_here(tmp_path):
    release = threading.Event()
    other = threading.Thread(target=release.wait)
    other.start()
    try:
        assert not helper_allowed()
        figures = {f"f{k}.png": _drawn_by(tmp_path / f"pid{k}") for k in range(2)}
        _write_all(tmp_path, figures)
    finally:
        release.set()
        other.join()
    assert [_pids(tmp_path / f"pid{k}") for k in range(2)] == [[PARENT], [PARENT]]


def test_the_switch_turns_the_helper_off(monkeypatch):
    monkeypatch.setenv("PUS6_FIGURE_PROCESSES", "1")
    assert not helper_allowed()


def test_an_interrupted_write_leaves_the_earlier_file_and_no_partial_one(tmp_path, monkeypatch):
    """A figure is written beside its name and renamed: a write stopped half-way (a second Ctrl+C,
    here a KeyboardInterrupt from inside the PNG writer after some bytes) keeps what was there."""
    figure = Figure(figsize=(2, 2))
    figure.subplots().plot([0, 1], [1, 0])
    path = plots.save_figure(figure, tmp_path / "plot.png")
    before = path.read_bytes()
    assert before.startswith(b"\x89PNG")

    original = Figure.savefig

    def interrupted(self, target, **options):
        original(self, target, **options)
        with open(target, "r+b") as partial:
            partial.truncate(100)  # what an interrupted write leaves
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", interrupted)
    figure.subplots().plot([0, 1], [0, 1])
    with pytest.raises(KeyboardInterrupt):
        plots.save_figure(figure, path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["plot.png"]
    with pytest.raises(KeyboardInterrupt):
        plots.save_figure(figure, tmp_path / "new.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plot.png"]
