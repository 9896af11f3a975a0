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
a synthetic 50-s folder is written first (:mod:`viewer.demo`).

Then a **big run**: a synthetic 600-s run at 1 ms (600,001 rows, every signal non-constant,
``timeseries.parquet`` as ``pus6 run --format parquet`` writes it, about 290 MB) is written
once into a temporary folder, and printed with PASS/MISS against the issue's targets (the
platform drawn <= 5 s after opening, <= 300 MB of server memory, seek <= 300 ms):

* in this process: from the call until a session (a tab's scene and panel) has shown its first
  frame, and the time of seeks until the frame is shown;
* ``python -m viewer`` launched with a headless Chromium tab (when Debian's chromium is
  installed): from the launch until the tab's canvas shows the desired platform's violet ghost,
  the server's peak resident memory (``VmHWM``) once the platform is drawn, and seeks typed into
  the time box until the readout shows them (read every 0.2 s); beside the same for the 50-s run.

Numbers on a shared 2-core machine are noisy; nothing here asserts.
"""

from __future__ import annotations

import argparse
import contextlib
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from viewer.app import ViewerApp, sample_step
from viewer.browser import (
    CHROMIUM,
    ViewerProcess,
    colour_mask,
    launch,
    open_page,
    type_time,
    wait_for_pixels,
    wait_for_time,
)
from viewer.demo import write_synthetic_results
from viewer.manifest import DEFAULT_MANIFEST, load_meshes, read_manifest
from viewer.recording import open_run
from viewer.serve import serve_results
from viewer.session import Session

PLAY_SECONDS = 5.0
#: The big run: 600 s at 1 ms, and the issue's targets for it.
BIG_SECONDS = 600.0
OPEN_TARGET_S, MEMORY_TARGET_MB, SEEK_TARGET_S = 5.0, 300.0, 0.3
#: Times (s) the big run is sought to.
SEEK_TIMES = (300.0, 17.25, 599.0, 123.456, 450.0)
#: The violet ghost of the desired platform on the white background (RGB bounds), as the browser tests see it.
GHOST_LOW, GHOST_HIGH = (170, 130, 200), (240, 225, 255)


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


def verdict(value: float, target: float, unit: str, more_is_better: bool = False) -> str:
    """``"  12.3 MB   PASS (target <= 300 MB)"``."""
    met = value >= target if more_is_better else value <= target
    return f"{value:8.2f} {unit:3s} {'PASS' if met else 'MISS'} (target {'>=' if more_is_better else '<='} {target:g} {unit})"


def big_run_in_process(folder: Path) -> None:
    """The big run opened in this process: until a session's first frame, and seeks."""
    start = time.perf_counter()
    seconds, app = in_process_open(folder)
    try:
        session = app.open_session()
        while session.player.frames < 1:
            time.sleep(0.001)
        opened = time.perf_counter() - start
        print(f"big run: open until a session's first frame, in process {verdict(opened, OPEN_TARGET_S, 's')}")
        print(f"big run:   of which serve_results (read, meshes, server)  {seconds:8.2f} s")
        seeks = []
        for t in SEEK_TIMES:
            frames, began = session.player.frames, time.perf_counter()
            session.seek(t)
            while session.player.frames == frames:
                time.sleep(0.001)
            seeks.append(time.perf_counter() - began)
        print(f"big run: slowest of {len(seeks)} seeks, in process          {verdict(max(seeks), SEEK_TARGET_S, 's')}")
    finally:
        app.close()


def served_to_chromium(folder: Path, times: tuple[float, ...]) -> tuple[float, float, float, list[float]]:
    """``python -m viewer`` serving ``folder`` to a Chromium tab: seconds from the launch to its
    URL line and until the tab shows the platform, the server's peak memory (MB) then, and
    the seconds of each seek to ``times`` typed into the time box until the readout shows it."""
    from playwright.sync_api import sync_playwright  # playwright: only with Chromium

    start = time.perf_counter()
    with ViewerProcess([sys.executable, "-m", "viewer", str(folder), "--port", "0"], timeout=300.0) as server:
        printed = time.perf_counter() - start
        with sync_playwright() as playwright:
            browser = launch(playwright)
            page = open_page(browser, server.url)
            wait_for_pixels(page, lambda image: colour_mask(image, GHOST_LOW, GHOST_HIGH).sum() > 300, timeout=300.0)
            drawn = time.perf_counter() - start
            memory = server.peak_memory / 1e6
            seeks = []
            for t in times:
                began = time.perf_counter()
                type_time(page, t)
                wait_for_time(page, lambda shown, t=t: abs(shown - t) < 5e-4, timeout=60.0)
                seeks.append(time.perf_counter() - began)
            browser.close()
    return printed, drawn, memory, seeks


def big_run_in_browser(folder: Path, reference: Path) -> None:
    """The big run served to a Chromium tab, and the 50-s run the same way for reference."""
    printed, drawn, memory, seeks = served_to_chromium(folder, SEEK_TIMES)
    small = served_to_chromium(reference, tuple(round(t / 12.0, 3) for t in SEEK_TIMES))
    print(f"big run: `python -m viewer` launch until its URL line      {printed:8.2f} s   (50-s run: {small[0]:.2f} s)")
    print(
        f"big run: launch until the tab shows the platform          {verdict(drawn, OPEN_TARGET_S, 's')}"
        f"   (50-s run: {small[1]:.2f} s)"
    )
    print(
        f"big run: server's peak memory once the platform is drawn  {verdict(memory, MEMORY_TARGET_MB, 'MB')}"
        f"   (50-s run: {small[2]:.0f} MB)"
    )
    print(
        f"big run: slowest of {len(seeks)} seeks typed in the tab          {verdict(max(seeks), SEEK_TARGET_S, 's')}"
        f"   (median {np.median(seeks):.2f} s; 50-s run: median {np.median(small[3]):.2f} s, slowest {max(small[3]):.2f} s)"
    )


def big_run(tmp: Path, reference: Path) -> None:
    """Write the 600-s run and measure it (in process, then served to Chromium beside ``reference``, a 50-s run)."""
    started = time.perf_counter()
    folder = write_synthetic_results(
        tmp / "synthetic-600s", duration=BIG_SECONDS, step=1e-3, period=5.0, format="parquet", busy=True
    )
    size = (folder / "timeseries.parquet").stat().st_size / 1e6
    print(f"big run: {folder} written in {time.perf_counter() - started:.1f} s ({size:.0f} MB of Parquet)")
    big_run_in_process(folder)
    if CHROMIUM.exists():
        big_run_in_browser(folder, reference)
    else:
        print(f"big run: served to Chromium: skipped: no {CHROMIUM}")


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
        big_run(Path(tmp), folder)


if __name__ == "__main__":
    main()
