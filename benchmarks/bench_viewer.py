"""Benchmark of the browser viewer: time to open a 50-s result, and poses per second.

Run with ``./run bench`` (or ``python benchmarks/bench_viewer.py [--results DIR]``). It prints

* the time to open a results folder of 50,001 rows (50 s at 1 ms) until the viewer is
  ready (recording read, meshes loaded, server up, scene and first frame sent): measured in
  this process (the viewer's own work) and from launching ``pus6 view`` to its URL line
  (interpreter start and imports included);
* the pose updates a tab's session sends per second while playing at speed 1 (each one a
  full frame: every body, ghost, exaggerated platform, overlay and readout): a session on the
  server's own scene (no browser), and the session of a headless Chromium tab when Debian's
  chromium is installed; and the cost of one frame.

Targets of the viewer issue: ready in <= 3 s, >= 30 poses per second. Without ``--results``
a synthetic 50-s folder is written first (:mod:`viewer.demo`). Numbers on a shared 2-core
machine are noisy; nothing here asserts.
"""

from __future__ import annotations

import argparse
import contextlib
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from viewer.app import ViewerApp, sample_step
from viewer.browser import CHROMIUM, launch, open_page
from viewer.demo import write_synthetic_results
from viewer.manifest import DEFAULT_MANIFEST, load_meshes, read_manifest
from viewer.recording import open_run
from viewer.serve import serve_results
from viewer.session import Session

PLAY_SECONDS = 5.0


def in_process_open(folder: Path) -> tuple[float, ViewerApp]:
    """Seconds from the call to a ready viewer (imports already done), and the app."""
    start = time.perf_counter()
    with contextlib.redirect_stdout(None):
        app = serve_results(folder, DEFAULT_MANIFEST, port=0)
    return time.perf_counter() - start, app


def command_open(folder: Path) -> float:
    """Seconds from launching ``pus6 view`` to the line with its URL (then it is stopped)."""
    start = time.perf_counter()
    process = subprocess.Popen(
        [sys.executable, "-m", "pus6", "view", str(folder), "--port", "0"], stdout=subprocess.PIPE, text=True
    )
    try:
        for line in process.stdout:
            if line.startswith("pus6 view: open http"):
                return time.perf_counter() - start
        raise RuntimeError("pus6 view ended without printing its URL")
    finally:
        process.terminate()
        process.wait()


def poses_per_second(session: Session, seconds: float = PLAY_SECONDS) -> float:
    """Frames a session's player shows per second while playing at speed 1."""
    player = session.player
    player.seek(player.recording.start)
    player.play()
    frames, start = player.frames, time.perf_counter()
    time.sleep(seconds)
    rate = (player.frames - frames) / (time.perf_counter() - start)
    player.pause()
    return rate


def frame_cost(folder: Path, frames: int = 500) -> float:
    """Seconds per frame of the viewer's per-frame work (pose, scene, readout), no client."""
    run = open_run(folder)
    app = ViewerApp([run], load_meshes(read_manifest(DEFAULT_MANIFEST)), port=0, step=sample_step(run.recording))
    session = app.open_session()
    session.player.stop()
    try:
        step = len(run.recording) // frames
        start = time.perf_counter()
        for k in range(frames):
            session._show(k * step)
        return (time.perf_counter() - start) / frames
    finally:
        app.close()


def main(argv: list[str] | None = None) -> None:
    """Print the viewer's load time and playback rate."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, help="a 50-s results folder (default: write a synthetic one)")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.results
        if folder is None:
            folder = write_synthetic_results(Path(tmp) / "synthetic-50s", duration=50.0, step=1e-3, period=5.0)
        command_open(folder)  # warm the file cache and numba's cache once
        seconds, app = in_process_open(folder)
        print(f"results folder: {folder} ({len(app.runs[0].recording)} rows)")
        print(f"open until ready, in process           {seconds:6.2f} s   (target <= 3 s)")
        print(
            f"open until ready, `pus6 view` launch   {command_open(folder):6.2f} s   (interpreter and imports included)"
        )
        try:
            server_session = app.open_session()
            print(f"poses per second, no browser            {poses_per_second(server_session):6.1f}     (target >= 30)")
            server_session.close()
            if CHROMIUM.exists():
                from playwright.sync_api import sync_playwright

                with sync_playwright() as playwright:
                    browser = launch(playwright)
                    open_page(browser, app.url)
                    app.ready.wait(60.0)
                    tab = next(s for s in app.sessions.values() if s.client is not None)
                    print(f"poses per second, Chromium connected    {poses_per_second(tab):6.1f}     (target >= 30)")
                    browser.close()
            else:
                print(f"poses per second, Chromium connected    skipped: no {CHROMIUM}")
        finally:
            app.close()
        print(f"one frame (pose + scene + readout)     {1e3 * frame_cost(folder):6.2f} ms")


if __name__ == "__main__":
    main()
