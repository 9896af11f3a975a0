"""Standalone HTML recordings of a run (``pus6 view RESULTS_DIR --export run.html``).

The scene of :mod:`viewer.scene` is built on a private server (no client needed), recorded
frame by frame with viser's scene serializer at a fixed frame rate, and written with its
player as one self-contained HTML file that plays from ``file://`` without a server (play,
pause, timeline and speed are the player's own). Each frame shows the recorded sample
nearest to the frame's time, and the label beside the platform gives that sample's time at
the sampling resolution. The GUI is not recorded, so everything the 3D view must show is a
scene object (bodies, desired ghost, exaggerated platform, trails, error arrow, labels); the
charts (position and angle error, ``|e_p|``, actuator forces, with the disturbance intervals
shaded) and the metrics are drawn with matplotlib and embedded in a panel of the page. The
scene is shifted so that the platform centre stays where it started; the camera can orbit.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import io
import math
from pathlib import Path

import numpy as np

from .decimate import envelope, evenly_spaced
from .errors import ViewerError
from .events import disturbance_intervals, gait_phase, gait_stride_time
from .manifest import BodyMesh
from .overlay import ErrorScale
from .panels import PLOT_BUCKETS, runs_table, unverified_label
from .recording import Run
from .scene import LOOK_BELOW, OVERVIEW_OFFSET, MechanismScene, rail_top
from .server import start_server, stop_server
from .session import TRAIL_POINTS, label_text
from .signals import chart_signals, display_unit

__all__ = ["export_html", "ExportSummary", "charts_png", "frame_times", "EXPORT_CHARTS"]

#: The charts embedded in an export.
EXPORT_CHARTS = ("position error", "angle error", "|e_p|", "actuator forces")


@dataclasses.dataclass(frozen=True)
class ExportSummary:
    """What was written: the file, its size (bytes) and the frames recorded."""

    path: Path
    size: int
    frames: int


def frame_times(run: Run, fps: float) -> np.ndarray:
    """Times (s) of the recorded samples shown at ``fps`` frames per second of run time: per
    frame, the sample nearest to it (so each frame's time is a sample time)."""
    if not (np.isfinite(fps) and fps > 0):
        raise ViewerError(f"export frame rate must be positive, got {fps}")
    recording = run.recording
    if not len(recording):
        raise ViewerError("nothing to export: the recording is empty")
    wanted = np.arange(recording.start, recording.end + 0.5 / fps, 1.0 / fps)
    times = recording.snapshot().time
    return times[[recording.nearest_index(t) for t in wanted]]


def charts_png(run: Run, width: float = 7.0) -> bytes:
    """PNG of the export's charts (:data:`EXPORT_CHARTS`), disturbance intervals shaded."""
    from matplotlib.figure import Figure  # matplotlib: heavy, only the charts need it

    signals = chart_signals(run, gait=gait_stride_time(run) is not None)
    intervals = disturbance_intervals(run)
    time = run.recording.snapshot().time
    figure = Figure(figsize=(width, 1.9 * len(EXPORT_CHARTS)), layout="constrained")
    axes = figure.subplots(len(EXPORT_CHARTS), 1, sharex=True)
    for ax, title in zip(axes, EXPORT_CHARTS):
        signal = signals[title]
        values = signal.values(run)
        factor, unit = display_unit(signal.unit, float(np.nanmax(np.abs(values))) if values.size else 0.0)
        t, v = envelope(time, values, PLOT_BUCKETS)
        for j, label in enumerate(signal.labels):
            ax.plot(t, factor * v[:, j], lw=0.9, label=label)
        for start, end in intervals:
            ax.axvspan(start, end, color="orange", alpha=0.2, lw=0)
        ax.set_ylabel(unit)
        ax.set_title(title, fontsize=9, loc="left")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=6, loc="upper right")
    axes[-1].set_xlabel("t (s)")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    return buffer.getvalue()


def _charts_panel(run: Run) -> str:
    """HTML panel (collapsible, over the page's right edge) with the charts and the metrics."""
    image = base64.b64encode(charts_png(run)).decode("ascii")
    table = html.escape(runs_table([run]))
    return (
        '<details id="pus6-charts" open style="position:fixed;top:8px;right:8px;z-index:1000;max-width:46vw;'
        "max-height:92vh;overflow:auto;background:rgba(255,255,255,0.95);border:1px solid #ccc;border-radius:6px;"
        'padding:6px;font:12px sans-serif"><summary>Charts and metrics: '
        f"{html.escape(run.name)}</summary>{unverified_label(run)}"
        f'<img alt="charts of the run" style="width:100%" src="data:image/png;base64,{image}">'
        f'<pre style="white-space:pre-wrap">{table}</pre></details>'
    )


def export_html(run: Run, meshes: dict[str, BodyMesh], path: str | Path, fps: float = 25.0) -> ExportSummary:
    """Record the whole run at ``fps`` frames per second (of run time) into one HTML file.

    Parameters
    ----------
    run : Run
        The run (complete).
    meshes : dict of str to BodyMesh
        One per body.
    path : str or pathlib.Path
        The HTML file to write (its folder must exist).
    fps : float
        Frames per second of run time (the player plays them in real time at speed 1).

    Raises
    ------
    ViewerError
        If ``fps`` is not positive or the recording is empty.
    """
    times = frame_times(run, fps)
    path = Path(path)
    recording = run.recording
    decimals = max(3, math.ceil(-math.log10(max(float(np.min(np.diff(recording.snapshot().time), initial=1.0)), 1e-9))))
    server = start_server("127.0.0.1", 0, f"pus6: {run.name}")
    try:
        snapshot = recording.snapshot()
        keep = evenly_spaced(len(snapshot), TRAIL_POINTS)
        scale = ErrorScale.for_max_error(snapshot.max_position_error(), snapshot.max_angle_error())
        scene = MechanismScene(
            server.scene, server.atomic, run.mechanism, meshes, scale, rail_top(run.mechanism, snapshot.x[keep[::10]])
        )
        scene.set_trails(snapshot.x_d[keep, :3], [snapshot.x[keep, :3]])
        first = recording.sample(0)
        server.initial_camera.position = first.x[:3] + OVERVIEW_OFFSET
        server.initial_camera.look_at = first.x[:3] - LOOK_BELOW
        stride = gait_stride_time(run)
        serializer = None
        for t in times:
            sample = recording.sample(recording.nearest_index(t))
            if serializer is None:
                scene.show(sample)
                serializer = server.get_scene_serializer()
            else:
                serializer.insert_sleep(1.0 / fps)
                scene.recentre(first.x[:3] - sample.x[:3])
                scene.show(sample)
            phase = gait_phase(sample.t, stride) if stride else None
            scene.set_readout(label_text(sample, (), phase, decimals))
        page = serializer.as_html()
    finally:
        stop_server(server)
    page = page.replace("</body>", _charts_panel(run) + "</body>", 1)
    path.write_text(page)
    return ExportSummary(path=path, size=len(page.encode()), frames=len(times))
