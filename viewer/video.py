"""Videos of the 3D view (``pus6 view RESULTS_DIR --video run.mp4``), for sharing with clinicians.

The run is served by a private :class:`~viewer.app.ViewerApp` on a free local port and opened
in Debian's headless Chromium (:mod:`viewer.browser`); for each frame the tab's session shows
the recorded sample nearest to the frame's time (as the HTML export does), and once the
browser has drawn it (two animation frames after the scene update arrived) the 3D canvas is
screenshotted, the error overlay included (exaggerated platform, trails, arrow, labels).
The frames are those of the HTML export (:func:`viewer.export.frame_times`) plus, so that a low
frame rate never skips them, the sample of each of the runs' moments (:func:`viewer.events.moments`:
the peak ``|e_p|``, disturbance starts and ends, supervisor stops, bookmarks) that is not
already a frame (:func:`video_frames`). The frames are encoded to H.264 with imageio and the
ffmpeg that ``imageio-ffmpeg`` bundles. Software WebGL makes this about 5-10 frames per second
on two cores; a progress bar with the time left is drawn on stderr.
"""

from __future__ import annotations

import io
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image

from .app import ViewerApp, sample_step
from .browser import canvas_box, launch, open_page
from .errors import ViewerError
from .events import moments, run_events
from .export import ExportSummary, frame_times
from .manifest import BodyMesh
from .recording import Run

__all__ = ["VIDEO_SIZE", "progress_line", "video_frames", "write_video"]

#: Browser viewport (px); the video is the canvas part (the panel is docked on the right).
VIDEO_SIZE = (1280, 720)
#: Characters of the progress bar.
BAR_WIDTH = 30
_DRAWN = "() => new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(() => done(true))))"


def video_frames(
    runs: Sequence[Run], fps: float, bookmarks: Sequence[tuple[str, float]] = ()
) -> tuple[np.ndarray, tuple[tuple[int, float, str], ...]]:
    """Sample times (s) of the video's frames, on the first run's samples: those of
    :func:`~viewer.export.frame_times` and the sample of each moment of every run (bookmarks
    included) that is not already a frame; and the moments' frames (frame number, time, what)."""
    times = frame_times(runs[0], fps)
    recording = runs[0].recording
    found = sorted(
        (float(recording.sample(recording.nearest_index(t)).t), f"run {k + 1}: {what}" if len(runs) > 1 else what)
        for k, run in enumerate(runs)
        for t, what in moments(run_events(run), bookmarks if k == 0 else ())
    )
    times = np.union1d(times, [t for t, _ in found])
    return times, tuple((int(np.searchsorted(times, t)), t, what) for t, what in found)


def progress_line(done: int, total: int, elapsed: float) -> str:
    """The progress bar: frames done of ``total``, the rate and the time left (s of ``elapsed``)."""
    filled = round(BAR_WIDTH * done / max(total, 1))
    rate = done / max(elapsed, 1e-9)
    left = (total - done) / rate if done else float("nan")
    estimate = "" if not np.isfinite(left) else f", about {int(left // 60)} min {int(left % 60):02d} s left"
    bar = "#" * filled + "." * (BAR_WIDTH - filled)
    return f"pus6 view: video [{bar}] {done}/{total} frames, {rate:.1f}/s{estimate}"


def write_video(
    runs: Sequence[Run],
    meshes: dict[str, BodyMesh],
    path: str | Path,
    fps: float = 25.0,
    timeout: float = 90.0,
    bookmarks: Sequence[tuple[str, float]] = (),
) -> ExportSummary:
    """Render the run (compared runs included) frame by frame in headless Chromium into a video.

    Parameters
    ----------
    runs : sequence of Run
        The runs, as for :class:`~viewer.app.ViewerApp`.
    meshes : dict of str to BodyMesh
        One per body.
    path : str or pathlib.Path
        The video file (``.mp4``; its folder must exist).
    fps : float
        Frames per second of run time; the video plays at this rate (real time).
    timeout : float
        Seconds to wait for the browser's first rendered frame.
    bookmarks : sequence of (str, float)
        Named times (s) the video must show (:func:`video_frames`).

    Raises
    ------
    ViewerError
        If ``fps`` is not positive, the recording is empty, or Chromium or imageio-ffmpeg is missing.
    """
    times, marked = video_frames(runs, fps, bookmarks)
    try:
        import imageio.v2 as imageio  # imageio: optional (pus6[viewer]), only a video needs it
        from playwright.sync_api import sync_playwright  # playwright: optional (pus6[viewer])
    except ImportError as exc:
        raise ViewerError(f"a video needs imageio, imageio-ffmpeg and playwright: pip install 'pus6[viewer]' ({exc})")
    path = Path(path)
    app = ViewerApp(runs, meshes, port=0, step=sample_step(runs[0].recording))
    try:
        with sync_playwright() as playwright:
            try:
                browser = launch(playwright)
            except Exception as exc:  # Playwright's error when the executable is missing
                raise ViewerError(f"a video needs Debian's chromium (apt-get install chromium): {exc}") from None
            page = open_page(browser, app.url, *VIDEO_SIZE)
            if not app.ready.wait(timeout):
                raise ViewerError(f"the browser did not draw the viewer within {timeout:g} s")
            session = next(iter(app.sessions.values()))
            session.player.stop()  # frames are shown one by one below, not by the clock
            box = canvas_box(page)
            writer = imageio.get_writer(path, fps=fps, codec="libx264", quality=7, macro_block_size=2)
            started = time.perf_counter()
            try:
                for k, t in enumerate(times):
                    session._show(runs[0].recording.nearest_index(t))
                    session.client.flush()
                    page.evaluate(_DRAWN)
                    page.evaluate(_DRAWN)
                    shot = page.screenshot(clip=box)
                    writer.append_data(np.asarray(Image.open(io.BytesIO(shot)).convert("RGB")))
                    line = progress_line(k + 1, len(times), time.perf_counter() - started)
                    print("\r" + line, end="", file=sys.stderr)
            finally:
                writer.close()
                print(file=sys.stderr)
            browser.close()
    finally:
        app.close()
    return ExportSummary(path=path, size=path.stat().st_size, frames=len(times), moments=marked)
