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
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .decimate import envelope, evenly_spaced
from .errors import ViewerError
from .events import disturbance_intervals, gait_phase, gait_stride_time
from .manifest import BodyMesh
from .overlay import ErrorScale
from .panels import PLOT_BUCKETS, runs_table_html, unverified_label
from .recording import Run
from .scene import LOOK_BELOW, OVERVIEW_OFFSET, MechanismScene, rail_top
from .server import start_server, stop_server
from .session import TRAIL_POINTS, label_text
from .signals import chart_signals, display_unit

__all__ = ["EXPORT_CHARTS", "ChartImage", "ExportSummary", "charts_png", "export_html", "frame_times"]

#: The charts embedded in an export.
EXPORT_CHARTS = ("position error", "angle error", "|e_p|", "actuator forces")


@dataclasses.dataclass(frozen=True)
class ExportSummary:
    """What was written: the file, its size (bytes), the frames recorded and, for a video, the
    frames of the run's moments (frame number from 0, sample time (s), what happens then)."""

    path: Path
    size: int
    frames: int
    moments: tuple[tuple[int, float, str], ...] = ()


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


@dataclasses.dataclass(frozen=True)
class ChartImage:
    """The export's charts as a PNG and where its axes are.

    Attributes
    ----------
    png : bytes
        The image.
    boxes : list of (float, float, float, float)
        Per chart, its axes' box in the image as fractions of its width and height, from the
        top-left corner: left, top, right, bottom.
    xlim : (float, float)
        The time axis's range (s), shared by every chart.
    units : list of (float, str)
        Per chart, the factor its values are drawn with and the unit they are drawn in.
    """

    png: bytes
    boxes: list[tuple[float, float, float, float]]
    xlim: tuple[float, float]
    units: list[tuple[float, str]]


def charts_png(run: Run, width: float = 7.0, bookmarks: Sequence[tuple[str, float]] = ()) -> ChartImage:
    """The export's charts (:data:`EXPORT_CHARTS`), disturbance intervals shaded, bookmarks
    (``(name, time)``) drawn as dashed lines."""
    from matplotlib.figure import Figure  # matplotlib: heavy, only the charts need it

    signals = chart_signals(run, gait=gait_stride_time(run) is not None)
    intervals = disturbance_intervals(run)
    time = run.recording.snapshot().time
    figure = Figure(figsize=(width, 1.9 * len(EXPORT_CHARTS)), layout="constrained")
    axes = figure.subplots(len(EXPORT_CHARTS), 1, sharex=True)
    units = []
    for ax, title in zip(axes, EXPORT_CHARTS):
        signal = signals[title]
        values = signal.values(run)
        factor, unit = display_unit(signal.unit, float(np.nanmax(np.abs(values))) if values.size else 0.0)
        units.append((factor, unit))
        t, v = envelope(time, values, PLOT_BUCKETS)
        for j, label in enumerate(signal.labels):
            ax.plot(t, factor * v[:, j], lw=0.9, label=label)
        for start, end in intervals:
            ax.axvspan(start, end, color="orange", alpha=0.2, lw=0)
        for name, at in bookmarks:
            ax.axvline(at, color="#555555", lw=0.8, ls="--")
            if ax is axes[0]:
                ax.annotate(name, (at, 1.0), xycoords=("data", "axes fraction"), fontsize=7, va="bottom")
        ax.set_ylabel(unit)
        ax.set_title(title, fontsize=9, loc="left")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=6, loc="upper right")
    axes[-1].set_xlabel("t (s)")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)  # draws: the boxes below are the final ones
    boxes = [(b.x0, 1.0 - b.y1, b.x1, 1.0 - b.y0) for b in (ax.get_position() for ax in axes)]
    xlim = tuple(float(v) for v in axes[0].get_xlim())
    return ChartImage(buffer.getvalue(), boxes, xlim, units)


def _player_data(run: Run, times: np.ndarray, fps: float, image: ChartImage) -> dict:
    """What the page's script needs to follow the player: the frame rate, each frame's sample
    time, the axes' boxes and range, and per chart its exact values at each frame's sample."""
    signals = chart_signals(run, gait=gait_stride_time(run) is not None)
    index = [run.recording.nearest_index(t) for t in times]
    charts = []
    for title, (factor, unit) in zip(EXPORT_CHARTS, image.units):
        signal = signals[title]
        values = np.asarray(signal.values(run), dtype=float)[index]
        labels = list(signal.labels)
        charts.append({"title": title, "unit": unit, "labels": labels, "values": (factor * values).tolist()})
    return {"fps": fps, "times": times.tolist(), "boxes": image.boxes, "xlim": image.xlim, "charts": charts}


#: The page's script: reads the player's time (its slider), and moves the charts' cursors and
#: writes the values of the frame's sample (frame ``k`` plays from ``k / fps`` s on).
_FOLLOW = """<script>(() => {
  const data = JSON.parse(document.getElementById("pus6-data").textContent);
  const cursors = [...document.querySelectorAll(".pus6-cursor")];
  const fmt = (v) => Number(v.toPrecision(4)).toString();
  let shown = -1;
  const draw = (k) => {
    const t = data.times[k];
    const [a, b] = data.xlim;
    cursors.forEach((cursor, j) => {
      const [left, top, right, bottom] = data.boxes[j];
      cursor.style.left = (100 * (left + (right - left) * (t - a) / (b - a))) + "%";
      cursor.style.top = (100 * top) + "%";
      cursor.style.height = (100 * (bottom - top)) + "%";
    });
    document.getElementById("pus6-time").textContent = "t = " + t.toFixed(3) + " s";
    document.getElementById("pus6-values").innerHTML = "at t = " + t.toFixed(3) + " s:<br>" + data.charts.map(
      (c) => c.title + ": " + c.labels.map((l, i) => l + " " + fmt(c.values[k][i]) + " " + c.unit).join(" · ")
    ).join("<br>");
    document.getElementById("pus6-frame").textContent = String(k);
  };
  const follow = () => {
    const thumb = document.querySelector("[role=slider][aria-valuenow]");
    const p = thumb ? parseFloat(thumb.getAttribute("aria-valuenow")) : 0;
    const k = Math.min(Math.max(Math.floor(p * data.fps + 1e-6), 0), data.times.length - 1);
    if (k !== shown) { shown = k; draw(k); }
  };
  setInterval(follow, 50);
})();</script>"""


def _charts_panel(run: Run, times: np.ndarray, fps: float, bookmarks: Sequence[tuple[str, float]]) -> str:
    """HTML panel, collapsed at the page's top-right corner (the scene stays visible), with the
    charts following the player (a cursor per chart, the frame's values), the metrics table
    and the bookmarks."""
    image = charts_png(run, bookmarks=bookmarks)
    data = json.dumps(_player_data(run, times, fps, image)).replace("</", "<\\/")
    png = base64.b64encode(image.png).decode("ascii")
    cursors = "".join(
        '<div class="pus6-cursor" style="position:absolute;width:1.5px;background:#000;pointer-events:none"></div>'
        for _ in image.boxes
    )
    marks = "".join(f"<li>{at:.3f} s: {html.escape(name)}</li>" for name, at in sorted(bookmarks, key=lambda b: b[1]))
    listed = f'<div id="pus6-bookmarks">Bookmarks:<ul style="margin:2px 0">{marks}</ul></div>' if marks else ""
    return (
        '<details id="pus6-charts" style="position:fixed;top:8px;right:8px;z-index:1000;max-width:46vw;'
        "max-height:85vh;overflow:auto;background:rgba(255,255,255,0.95);border:1px solid #ccc;border-radius:6px;"
        'padding:6px;font:12px sans-serif"><summary>Charts and metrics: '
        f'{html.escape(run.name)} · <span id="pus6-time">t = {times[0]:.3f} s</span></summary>{unverified_label(run)}'
        f'<div style="position:relative"><img id="pus6-chart-image" alt="charts of the run" style="width:100%;'
        f'display:block" src="data:image/png;base64,{png}">{cursors}</div>'
        '<div id="pus6-values" class="pus6-chart-legend" style="margin:4px 0"></div>'
        f'<span id="pus6-frame" hidden></span>{listed}{runs_table_html([run])}</details>'
        f'<script type="application/json" id="pus6-data">{data}</script>{_FOLLOW}'
    )


def export_html(
    run: Run,
    meshes: dict[str, BodyMesh],
    path: str | Path,
    fps: float = 25.0,
    *,
    exaggeration: float | None = None,
    bookmarks: Sequence[tuple[str, float]] = (),
) -> ExportSummary:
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
    exaggeration : float, optional
        ``k`` of the exaggerated platform; default: the viewer's for the run's largest errors.
    bookmarks : sequence of (str, float)
        Named times (s), listed in the charts panel and drawn on the charts.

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
        if exaggeration is not None:
            scale = scale.with_exaggeration(exaggeration)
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
    page = page.replace("</body>", _charts_panel(run, times, fps, bookmarks) + "</body>", 1)
    path.write_text(page)
    return ExportSummary(path=path, size=len(page.encode()), frames=len(times))
