"""The GUI panel of one browser tab: playback and camera, charts, events, runs.

* :class:`Timeline` – play/pause, frame steps, the time slider (typed times snap to the
  nearest sample; marks at the disturbance intervals and supervisor stops), speed, loop,
  "follow the live run", the camera (presets and "follow platform", right under the
  playback controls), the exaggeration ``k`` of the error, which layers to show, and a
  readout of the current time (and gait phase) and errors;
* :class:`Charts` – uPlot charts, each with a signal chooser (:mod:`viewer.signals`), a
  legend with the values and units of the exact sample at the current time, a time cursor,
  each run's disturbance intervals and supervisor stops shaded, and a time window: the whole
  run (peak-preserving decimation) or a window around the current time at full resolution;
  runs compared are coloured by run, or drawn as their difference run k − run 1;
* :func:`runs_table` – the metrics of each run side by side (``metrics.json``, and the peak
  ``|e_p|`` from every sample), with the paper's numbers where they apply;
  :func:`unverified_label` – the label of a run whose files do not match its
  ``metrics.json`` (shown with ``--force``).
"""

from __future__ import annotations

import html
import io
import re
from collections.abc import Callable, Sequence

import numpy as np
import viser

from pus6.results.metrics import COMPARED, PAPER_REPORTED, paper_comparable

from .compare import common_samples
from .decimate import envelope
from .events import RunEvents
from .overlay import EXAGGERATIONS, format_angle, format_length
from .player import SPEEDS
from .recording import Run, Sample
from .scene import LAYERS
from .signals import POSITION_AXES, ChartSignal, display_unit

__all__ = [
    "CAMERA_PRESETS",
    "CHART_PANEL_WIDTH",
    "CHART_SHARE",
    "CHART_WIDTHS",
    "EACH_RUN",
    "FULL_RESOLUTION_POINTS",
    "MAX_CHARTS",
    "PLOT_BUCKETS",
    "RUN_COLOURS",
    "TABLE_LABELS",
    "WINDOWS",
    "ZOOM_OPTIONS",
    "Charts",
    "Timeline",
    "runs_table",
    "runs_table_html",
    "unverified_label",
]

#: Buckets of the whole-run decimation (each gives two points).
PLOT_BUCKETS = 600
#: A chart window holding at most this many samples is drawn at full resolution.
FULL_RESOLUTION_POINTS = 4000
#: Chart time windows (s) around the current time; None: the whole run.
WINDOWS = {"whole run": None, "10 s": 10.0, "2 s": 2.0, "0.5 s": 0.5}
#: The most charts a tab shows.
MAX_CHARTS = 6
#: Width (px) of the charts' panel until the tab reports its size; then :data:`CHART_SHARE`
#: times the window's height (320 px in a window 800 px high, 432 px at 1080, 576 px at 1440), within
#: :data:`CHART_WIDTHS`: at 1280 x 800 the scene keeps about half the window, wide enough for the
#: default camera to keep the exaggerated platform in view (tests/test_viewer_browser.py).
CHART_PANEL_WIDTH = 320
CHART_SHARE = 0.4
CHART_WIDTHS = (320, 960)
#: The zoom and pan buttons of the charts: each re-reads the visible range at full resolution.
ZOOM_OPTIONS = ("zoom in", "zoom out", "◀ pan", "pan ▶", "whole run")
#: Zooming in stops at this many samples across the charts.
MIN_ZOOM_SAMPLES = 20
#: Camera offsets (m) of the presets from the point they look at (12 cm below the platform
#: centre, as "follow" does); world ``y`` is up, the front is ``+z``. Front and side look down
#: at about 30°, so that the links (attached under the platform) do not hide it.
CAMERA_PRESETS = {"front": (0.0, 0.55, 0.9), "side": (0.9, 0.55, 0.0), "top": (0.0, 1.1, 0.02)}
#: Colours of the runs compared (RGB): the first run, then the others.
RUN_COLOURS = ((220, 40, 40), (30, 110, 230), (20, 160, 80), (230, 140, 20), (140, 60, 200))
SERIES_COLOURS = ("#d62728", "#2ca02c", "#1f77b4", "#ff7f0e", "#9467bd", "#8c564b")
LIMIT_COLOUR = "#888888"
EVENT_FILL = "rgba(255, 150, 0, 0.18)"
STOP_FILL = "rgba(200, 0, 0, 0.25)"
#: Line styles of a signal's axes when runs are compared (uPlot dash patterns, px): solid,
#: dashed, dotted, dash-dot, dash-dot-dot, long dashes.
AXIS_DASHES = ((), (6.0, 4.0), (2.0, 3.0), (10.0, 3.0, 2.0, 3.0), (10.0, 3.0, 2.0, 3.0, 2.0, 3.0), (14.0, 6.0))
#: The *Compare* chooser's first choice: every run's own lines (the others: run k − run 1).
EACH_RUN = "each run"
#: Labels of the runs table (``pus6.results.metrics.COMPARED``) the viewer words differently:
#: the per-axis maximum is not the norm the 3D label and *Jump to peak* show.
TABLE_LABELS = {
    "max_abs_position_error_m": "largest single-axis |position error| (m)",
    "max_abs_angle_error_rad": "largest single-axis |angle error| (rad)",
}
STEP_OPTIONS = ("start", "-1 frame", "+1 frame", "end")
CSV_HINT = "this chart's visible time range, every sample (not the decimated lines), SI units"
_NO_POINTS = {"points": {"show": False}}
#: A shaded band: an invisible line on the [0, 1] scale "band", filled below.
_BAND = {"stroke": "rgba(0,0,0,0)", "scale": "band", **_NO_POINTS}


def _difference_label(k: int) -> str:
    """The *Compare* choice of the difference of run ``k + 1`` and run 1."""
    return f"run {k + 1} − run 1"


def _step(run: Run) -> float:
    """Sampling period of a run (s); 1 ms if it has fewer than two samples."""
    time = run.recording.snapshot().time
    return float(time[1] - time[0]) if len(time) > 1 else 1e-3


def _speed_label(speed: float) -> str:
    return f"{speed:g}x"


def _k_label(k: float) -> str:
    return f"x{k:g}"


class Timeline:
    """Playback, camera and display controls and the readout of one tab.

    Parameters
    ----------
    gui : viser.GuiApi
        Where to add the controls (``client.gui``).
    start, end, step : float
        Time span of the run and the slider step (s, the sampling period).
    marks : sequence of float
        Times (s) marked on the slider (events).
    exaggeration : float
        Initial ``k``.
    live : bool
        Offer "follow the live run".
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        start: float,
        end: float,
        step: float,
        marks: Sequence[float] = (),
        exaggeration: float = 1.0,
        live: bool = False,
        follow_live: bool = False,
    ) -> None:
        with gui.add_folder("Playback"):
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, hint="play / pause (Space)")
            self.steps = gui.add_button_group("Step", options=STEP_OPTIONS)
            self.slider = gui.add_slider(
                "Time (s)",
                min=start,
                max=max(end, start + step),
                step=step,
                initial_value=start,
                marks=tuple(float(t) for t in marks) or None,
            )
            self.speed = gui.add_dropdown(
                "Speed", options=[_speed_label(s) for s in SPEEDS], initial_value=_speed_label(1.0)
            )
            self.loop = gui.add_checkbox("Loop", initial_value=True)
            self.live = gui.add_checkbox("Follow live run", initial_value=follow_live, visible=live)
            self.view = gui.add_button_group("Camera", options=tuple(CAMERA_PRESETS))
            self.follow = gui.add_checkbox("Follow platform", initial_value=True)
            options = sorted({*EXAGGERATIONS, exaggeration})
            self.exaggeration = gui.add_dropdown(
                "Error exaggeration k",
                options=[_k_label(k) for k in options],
                initial_value=_k_label(exaggeration),
                hint="the exaggerated platform sits at x_d + k (x - x_d), like an FEA deformation scale",
            )
            self.layers = {
                layer: gui.add_checkbox(f"Show {layer}", initial_value=shown) for layer, shown in LAYERS.items()
            }
            self.readout = gui.add_markdown("")

    @property
    def k(self) -> float:
        """The exaggeration chosen."""
        return float(self.exaggeration.value.lstrip("x"))

    def set_end(self, end: float) -> None:
        """Extend the slider to a recording that grew (live runs)."""
        self.slider.max = max(self.slider.max, end)

    def show_state(self, playing: bool, follow_live: bool) -> None:
        """The play button's label and icon, and the live checkbox."""
        self.play.label = "Pause" if playing else "Play"
        self.play.icon = viser.Icon.PLAYER_PAUSE if playing else viser.Icon.PLAYER_PLAY
        self.live.value = follow_live

    def show(self, t: float, text: str) -> None:
        """Move the slider to ``t`` (s) and write the readout."""
        self.slider.value = min(max(t, self.slider.min), self.slider.max)
        self.readout.content = text


def readout(
    samples: Sequence[Sample],
    names: Sequence[str],
    end: float,
    phase: float | None = None,
    axes: Sequence[str] = POSITION_AXES,
    t: float | None = None,
) -> str:
    """Markdown readout: time (and gait phase), then per run its position error (norm and per
    axis, named ``axes``: x, y, z, or the clinical names of a gait run) and angle error, from
    each run's exact sample.

    Parameters
    ----------
    samples : sequence of Sample
        One per run, its sample nearest to the time shown.
    names : sequence of str
        One per run.
    end : float
        End of the timeline (s).
    phase : float, optional
        Gait phase (%).
    axes : sequence of str
        Names of the three position axes.
    t : float, optional
        The time shown (s); default: that of the first sample. A run whose sample lies
        elsewhere (it ended earlier) says where.
    """
    t = samples[0].t if t is None else t
    lines = [f"**t = {t:.3f} s** of {end:.3f} s" + (f", gait phase {phase:.0f} %" if phase is not None else "")]
    for sample, name in zip(samples, names):
        e_p, e_a = sample.position_error, sample.angle_error
        prefix = f"{name}: " if len(samples) > 1 else ""
        where = f" (its sample at {sample.t:.3f} s)" if abs(sample.t - t) > 1e-9 else ""
        per_axis = ", ".join(f"{axis} {format_length(value)}" for axis, value in zip(axes, e_p))
        lines.append(
            f"{prefix}\\|e_p\\| = {format_length(float(np.linalg.norm(e_p)))} ({per_axis}), "
            f"\\|e_ang\\| = {format_angle(float(np.linalg.norm(e_a)))}{where}"
        )
    lines.append(f"platform centre p = ({samples[0].x[0]:.4f}, {samples[0].x[1]:.4f}, {samples[0].x[2]:.4f}) m")
    return "  \n".join(lines)


def _rgb(colour: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*colour)


def _interval_band(times: np.ndarray, intervals: Sequence[tuple[float, float]]) -> np.ndarray:
    """1 inside any interval, 0 outside, at ``times``."""
    inside = np.zeros(times.shape)
    for start, end in intervals:
        inside[(times >= start) & (times <= end)] = 1.0
    return inside


class Charts:
    """uPlot charts of chosen signals, for one or several runs on one time axis.

    Every number a legend shows is the exact sample of its run at the cursor (the nearest
    sample), never the decimated plot data. Runs compared are drawn in their colours
    (:data:`RUN_COLOURS`), the axes of a signal by dash (:data:`AXIS_DASHES`); the *Compare*
    chooser draws the difference run k − run 1 instead, where the two runs have samples at
    the same times (:func:`viewer.compare.common_samples`).

    Parameters
    ----------
    gui : viser.GuiApi
        Where to add the charts.
    runs : sequence of Run
        The runs.
    signals : dict of str to ChartSignal
        The signals offered (those of the first run).
    defaults : sequence of str
        The signal of each chart shown at the start (one chart per entry, at most
        :data:`MAX_CHARTS`); *Charts shown* shows up to :data:`MAX_CHARTS`.
    events : sequence of RunEvents
        Per run, its disturbance intervals and supervisor stops (shaded).
    clock : int
        Index of the run whose samples set the time axis (:func:`viewer.compare.timeline_run`).
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        runs: Sequence[Run],
        signals: dict[str, ChartSignal],
        defaults: Sequence[str],
        events: Sequence[RunEvents] = (),
        clock: int = 0,
    ) -> None:
        self._runs = list(runs)
        self._signals = signals
        self._events = list(events)
        self._clock = clock
        self._cache: dict[tuple[int, str], object] = {}
        self._window: float | None = None
        self._range: tuple[float, float] | None = None  # zoomed in: the visible time range (s)
        self._fitted = 0  # the canvas height (px) the panel's width was fitted to
        self._difference: int | None = None
        self._slots: list[dict] = []
        self._t = runs[clock].recording.start
        shown = list(defaults)[:MAX_CHARTS]
        #: The charts' own panel, docked at the left edge, beside the scene (the main panel is at the right).
        self.panel = gui.add_panel()
        with self.panel.add_tab("Charts", viser.Icon.CHART_LINE):
            self.count = gui.add_dropdown(
                "Charts shown", options=[str(k) for k in range(1, MAX_CHARTS + 1)], initial_value=str(len(shown))
            )
            self.window = gui.add_dropdown("Time window", options=list(WINDOWS), initial_value="whole run")
            self.zoom = gui.add_button_group("Zoom", options=ZOOM_OPTIONS)
            self.mode = None
            if len(runs) > 1:
                modes = [EACH_RUN, *(_difference_label(k) for k in range(1, len(runs)))]
                self.mode = gui.add_dropdown("Compare", options=modes, initial_value=EACH_RUN)
                self.mode.on_update(lambda _: self._mode_changed())
            self.run_legend = gui.add_html(self._run_legend()) if len(runs) > 1 else None
            spare = [title for title in signals if title not in shown] or list(signals)  # for charts shown later
            for k in range(MAX_CHARTS):
                title = shown[k] if k < len(shown) else spare[(k - len(shown)) % len(spare)]
                visible = k < len(shown)
                chooser = gui.add_dropdown("Signal", options=list(signals), initial_value=title, visible=visible)
                plot = gui.add_uplot(
                    (np.zeros(2), np.zeros(2)),
                    ({"label": "t (s)"}, {"label": ""}),
                    title=title,
                    aspect=3.0,
                    legend={"show": False},
                    scales={"x": {"time": False}, "cursor": {"range": (0.0, 1.0)}, "band": {"range": (0.0, 1.0)}},
                    axes=({"label": "t (s)", "space": 40}, {"label": "", "size": 64, "space": 24}),
                    cursor={"drag": {"x": False, "y": False}},  # it would magnify the decimated lines: *Zoom* re-reads
                    visible=visible,
                )
                legend = gui.add_html("", visible=visible)
                download = gui.add_button("Download CSV", icon=viser.Icon.DOWNLOAD, visible=visible, hint=CSV_HINT)
                slot = {"chooser": chooser, "plot": plot, "legend": legend, "download": download, "title": None}
                self._slots.append(slot)
                chooser.on_update(lambda _, slot=slot: self._rebuild(slot))
                download.on_click(lambda event, k=k: self._send_csv(event.client, k))
        self.panel.dock_left()
        self.panel.set_width(CHART_PANEL_WIDTH)
        self.window.on_update(lambda _: self._window_changed())
        self.count.on_update(lambda _: self._count_changed())
        self.zoom.on_click(lambda _: self.zoom_step(str(self.zoom.value)))

    # ------------------------------------------------------------------ data
    def _run_legend(self) -> str:
        items = [
            f'<span style="color:{_rgb(RUN_COLOURS[k % len(RUN_COLOURS)])};font-weight:bold">'
            f"━━ run {k + 1}: {html.escape(run.name)}</span>"
            for k, run in enumerate(self._runs)
        ]
        note = "lines coloured by run; the axes of a signal by dash (solid, dashed, dotted, ...)"
        return (
            '<div class="pus6-run-legend" style="font-size:0.85em">'
            + "<br>".join(items)
            + f'<br><span style="color:#888">{note}</span></div>'
        )

    def values(self, k: int, title: str) -> np.ndarray:
        """Full-resolution values of signal ``title`` for run ``k`` (SI units), cached."""
        key = (k, title)
        if key not in self._cache:
            self._cache[key] = np.asarray(self._signals[title].values(self._runs[k]), dtype=float)
        return self._cache[key]

    def fit(self, canvas_height: int) -> None:
        """Size the charts' panel for the window: :data:`CHART_SHARE` of the height (px) of the
        tab's 3D canvas, the window's height (the panels are full-height columns; viser reports
        no window size, and the canvas's width depends on the panels' own widths), within
        :data:`CHART_WIDTHS`. Only a new height changes it (the window was resized): a reviewer
        who drags the panel's edge keeps that width until then."""
        if canvas_height <= 0 or canvas_height == self._fitted:
            return
        self._fitted = canvas_height
        self.panel.set_width(float(np.clip(round(CHART_SHARE * canvas_height), *CHART_WIDTHS)))

    def _shown(self) -> list[dict]:
        return self._slots[: int(self.count.value)]

    def titles(self) -> tuple[str, ...]:
        """The signal each chart shown shows, in order."""
        return tuple(str(slot["chooser"].value) for slot in self._shown())

    def refresh(self) -> None:
        """Forget cached values (the recording grew) and redraw every chart."""
        self._cache.clear()
        self._rebuild_all()

    def _window_changed(self) -> None:
        self._window = WINDOWS[self.window.value]
        self._range = None
        self._rebuild_all()

    def _count_changed(self) -> None:
        """Show the first *Charts shown* charts, hide the others."""
        count = int(self.count.value)
        for k, slot in enumerate(self._slots):
            for part in ("chooser", "plot", "legend", "download"):
                slot[part].visible = k < count
        self._rebuild_all()

    def visible_range(self) -> tuple[float, float]:
        """The time range (s) the charts show: zoomed, a window around the time shown, or the whole run."""
        return self._span()

    def zoom_step(self, step: str) -> None:
        """Zoom in (half the range, around the time shown when it is in view), zoom out (twice),
        pan by half the range, or show the whole run (:data:`ZOOM_OPTIONS`); the charts then draw
        the range from the full-resolution samples (decimated only beyond
        :data:`FULL_RESOLUTION_POINTS` samples)."""
        base = self._base_time()
        if len(base) < 2 or step == "whole run":
            self._range = None
            self.window.value = "whole run"
            self._window = None
        else:
            first, last = float(base[0]), float(base[-1])
            a, b = self._span()
            width = b - a
            if step == "zoom in":
                centre = self._t if a <= self._t <= b else 0.5 * (a + b)
                width = max(0.5 * width, MIN_ZOOM_SAMPLES * float(base[1] - base[0]))
            elif step == "zoom out":
                centre, width = 0.5 * (a + b), 2.0 * width
            else:
                centre = 0.5 * (a + b) + (0.5 if step == "pan ▶" else -0.5) * width
            width = min(width, last - first)
            start = min(max(centre - 0.5 * width, first), last - width)
            self._range = None if width >= last - first else (start, start + width)
        self._rebuild_all()

    def _mode_changed(self) -> None:
        value = self.mode.value
        self._difference = None if value == EACH_RUN else int(value.split()[1]) - 1
        self._cache = {key: value for key, value in self._cache.items() if key[0] >= 0}
        self._rebuild_all()

    def _rebuild(self, slot: dict) -> None:
        slot["title"] = None  # set_cursor redraws it
        self.set_cursor(self._t)

    def _rebuild_all(self) -> None:
        for slot in self._slots:
            slot["title"] = None
        self.set_cursor(self._t)

    def _base_time(self) -> np.ndarray:
        """The time axis: the clock run's samples, or the samples run 1 shares with the run
        of the difference shown."""
        if self._difference is None:
            return self._runs[self._clock].recording.snapshot().time
        n, _ = common_samples(self._runs[0], self._runs[self._difference])
        return self._runs[0].recording.snapshot().time[:n]

    def _span(self) -> tuple[float, float]:
        base = self._base_time()
        first, last = (float(base[0]), float(base[-1])) if len(base) else (0.0, 0.0)
        if self._range is not None:
            return max(self._range[0], first), min(self._range[1], last)
        if self._window is None:
            return first, last
        latest = max(last - self._window, first)
        start = min(max(self._t - self._window / 2, first), latest)
        return start, min(start + self._window, last)

    def _series_data(self, title: str, span: tuple[float, float]) -> tuple[np.ndarray, list[np.ndarray], bool]:
        """Times and per run (or per difference) its (M, k) values over ``span``; whether at full
        resolution (the whole run's decimation is kept until :meth:`refresh`)."""
        if self._window is None and self._range is None:
            key = (-1, f"whole run: {title}")
            if key not in self._cache:
                self._cache[key] = self._slice(title, span)
            return self._cache[key]
        return self._slice(title, span)

    def _on_base(self, k: int, title: str, base: np.ndarray, lo: int, hi: int) -> np.ndarray:
        """Run ``k``'s values at the base times ``base[lo:hi]``: its own samples where it has
        samples at those times, else interpolated for drawing (NaN outside its span)."""
        values = self.values(k, title)
        if k == self._clock or hi <= len(values) and self._shares_samples(k):
            return values[lo:hi]  # a view: the whole run of a 600-s run is not copied
        n, _ = common_samples(self._runs[self._clock], self._runs[k])
        if n:
            out = np.full((hi - lo, values.shape[1]), np.nan)
            stop = min(hi, n)
            out[: max(stop - lo, 0)] = values[lo:stop]
            return out
        own = self._runs[k].recording.snapshot().time
        time = base[lo:hi]
        return np.column_stack([np.interp(time, own, c, left=np.nan, right=np.nan) for c in values.T])

    def _shares_samples(self, k: int) -> bool:
        """Whether run ``k`` has every sample of the clock run, at the same times."""
        n, _ = common_samples(self._runs[self._clock], self._runs[k])
        return n == len(self._runs[self._clock].recording)

    def _full_resolution(
        self, title: str, span: tuple[float, float], runs: Sequence[int] | None = None
    ) -> tuple[np.ndarray, list[np.ndarray]]:
        """Times of the time axis within ``span`` and per run (``runs``, default every run) or
        per difference its (M, k) values there, every sample."""
        base = self._base_time()
        lo, hi = np.searchsorted(base, span[0]), np.searchsorted(base, span[1], side="right")
        if self._difference is not None:
            k = self._difference
            return base[lo:hi], [self.values(k, title)[lo:hi] - self.values(0, title)[lo:hi]]
        runs = range(len(self._runs)) if runs is None else runs
        return base[lo:hi], [self._on_base(k, title, base, lo, hi) for k in runs]

    def _slice(self, title: str, span: tuple[float, float]) -> tuple[np.ndarray, list[np.ndarray], bool]:
        time, columns = self._full_resolution(title, span)
        full = len(time) <= FULL_RESOLUTION_POINTS
        if not full:
            stacked = columns[0] if len(columns) == 1 else np.concatenate(columns, axis=1)
            time, stacked = envelope(time, stacked, PLOT_BUCKETS)
            widths = np.cumsum([0] + [c.shape[1] for c in columns])
            columns = [stacked[:, a:b] for a, b in zip(widths[:-1], widths[1:])]
        return time, columns, full

    def visible_csv(self, index: int) -> tuple[str, str]:
        """File name and CSV text of chart ``index``'s visible time range: a header line, then
        every sample in the range (never the decimated plot data), in SI units, each value as
        ``%.17g`` (it reads back to the same double). Runs compared are columns side by side
        where they have the time axis's samples; a run sampled on another time grid is left out,
        said in a ``#`` line before the header."""
        title = str(self._slots[index]["chooser"].value)
        signal = self._signals[title]
        span = self._span()
        unit = f" ({signal.unit})" if signal.unit else ""
        notes, runs = [], []
        for k, run in enumerate(self._runs):
            shared, why = common_samples(self._runs[self._clock], run)
            if k == self._clock or shared:
                runs.append(k)
            elif self._difference is None:
                notes.append(f"# run {k + 1} left out: {why}\n")
        time, columns = self._full_resolution(title, span, runs)
        if self._difference is not None:
            groups = [f"{_difference_label(self._difference)} "]
        else:
            groups = [f"run {k + 1} " if len(self._runs) > 1 else "" for k in runs]
        header = ["time (s)"] + [f"{group}{label}{unit}" for group in groups for label in signal.labels]
        buffer = io.StringIO()
        np.savetxt(buffer, np.column_stack([time, *columns]), delimiter=",", fmt="%.17g")
        name = re.sub(r"[^\w.-]+", "_", title).strip("_") or "signal"
        return f"{name}_{span[0]:.3f}-{span[1]:.3f}s.csv", "".join(notes) + ",".join(header) + "\n" + buffer.getvalue()

    def _send_csv(self, client: viser.ClientHandle | None, index: int) -> None:
        """Send chart ``index``'s visible data (:meth:`visible_csv`) to the tab that asked."""
        if client is not None:
            name, text = self.visible_csv(index)
            client.send_file_download(name, text.encode(), save_immediately=True)

    def exact_values(self, title: str, t: float) -> list[tuple[str, np.ndarray | None, str]]:
        """What the legend of signal ``title`` shows at ``t`` (s): per run (or per difference)
        its name, its values at its sample nearest to ``t`` (SI units, full resolution; None
        where there is none) and a note (``""``, or where the sample is)."""
        out = []
        if self._difference is not None:
            k = self._difference
            n, why = common_samples(self._runs[0], self._runs[k])
            name = _difference_label(k)
            if not n:
                return [(name, None, f"no difference signal: {why}")]
            recording = self._runs[0].recording
            index = recording.nearest_index(t)
            if index >= n:
                return [(name, None, f"no common sample at t; they share 0 to {recording.sample(n - 1).t:g} s")]
            return [(name, self.values(k, title)[index] - self.values(0, title)[index], "")]
        for k, run in enumerate(self._runs):
            index = run.recording.nearest_index(t)
            at = run.recording.sample(index).t
            note = "" if abs(at - t) <= 0.5 * _step(run) else f"(its sample at {at:.3f} s)"
            out.append((f"run {k + 1}", self.values(k, title)[index], note))
        return out

    # ------------------------------------------------------------------ drawing
    def set_cursor(self, t: float) -> None:
        """Redraw the charts with the time cursor at ``t`` (s) and the legends' values at ``t``."""
        self._t = t
        for slot in self._shown():
            self._draw(slot, t)

    def _line(self, k: int, j: int, label: str, groups: int) -> dict:
        """The uPlot series of axis ``j`` of group ``k``: coloured by axis for one group, by run
        (dashed by axis) when runs are drawn side by side."""
        if groups == 1:
            return {"label": label, "stroke": SERIES_COLOURS[j % 6], "width": 1.25, **_NO_POINTS}
        entry = {"label": f"run {k + 1} {label}", "stroke": _rgb(RUN_COLOURS[k % len(RUN_COLOURS)]), "width": 1.25}
        if AXIS_DASHES[j % len(AXIS_DASHES)]:
            entry["dash"] = list(AXIS_DASHES[j % len(AXIS_DASHES)])
        return {**entry, **_NO_POINTS}

    def _bands(self, times: np.ndarray, end: float) -> tuple[list[np.ndarray], list[dict]]:
        """The shaded disturbance intervals and supervisor stops of every run."""
        data, series = [], []
        compare = len(self._runs) > 1
        for k, events in enumerate(self._events):
            name = f" run {k + 1}" if compare else ""
            colour = RUN_COLOURS[k % len(RUN_COLOURS)]
            if events.intervals:
                data.append(_interval_band(times, events.intervals))
                fill = f"rgba({colour[0]}, {colour[1]}, {colour[2]}, 0.15)" if compare else EVENT_FILL
                series.append({"label": f"disturbance{name}", "fill": fill, **_BAND})
            if events.stops:
                data.append(_interval_band(times, [(stop, end) for stop in events.stops]))
                series.append({"label": f"supervisor stop{name}", "fill": STOP_FILL, **_BAND})
        return data, series

    def _draw(self, slot: dict, t: float) -> None:
        title = slot["chooser"].value
        signal = self._signals[title]
        span = self._span()
        time, columns, full = self._series_data(title, span)
        exact = self.exact_values(title, t)
        known = [float(np.nanmax(np.abs(c), initial=0.0)) for c in columns]
        largest = max(known + [abs(value) for _, value in signal.limits])
        factor, unit = display_unit(signal.unit, largest)
        if len(time) == 0:  # no difference signal: an empty chart, the legend says why
            now = {"label": "now", "stroke": "#000000", "width": 1.5, "scale": "cursor", **_NO_POINTS}
            self._configure(slot, title, unit, span, [{"label": "t (s)"}, now])
            slot["plot"].data = (np.array([t, t]), np.array([-1.0, 1.0]))
            slot["legend"].content = self._legend_html(signal, exact, t, factor, unit, full, columns)
            return
        at = int(np.searchsorted(time, t))
        times = np.insert(time, at, [t] * 4)
        data: list[np.ndarray] = [times]
        series: list[dict] = [{"label": "t (s)"}]
        for k, values in enumerate(columns):
            for j, label in enumerate(signal.labels):
                column = factor * values[:, j]
                here = float(np.interp(t, time, column))
                data.append(np.insert(column, at, [here] * 4))
                series.append(self._line(k, j, label, len(columns)))
        for label, value in signal.limits:
            data.append(np.full(times.shape, factor * value))
            series.append({"label": label, "stroke": LIMIT_COLOUR, "width": 1.0, "dash": [4.0, 4.0], **_NO_POINTS})
        bands, band_series = self._bands(times, span[1])
        data += bands
        series += band_series
        cursor = np.full(times.shape, -1.0)
        cursor[at : at + 4] = (-1.0, 1.0, 1.0, -1.0)
        data.append(cursor)
        series.append({"label": "now", "stroke": "#000000", "width": 1.5, "scale": "cursor", **_NO_POINTS})
        self._configure(slot, title, unit, span, series)
        slot["plot"].data = tuple(data)
        slot["legend"].content = self._legend_html(signal, exact, t, factor, unit, full, columns)

    def _configure(self, slot: dict, title: str, unit: str, span: tuple[float, float], series: list[dict]) -> None:
        """Title, series, scales and axes of a chart, sent only when they change."""
        moving = self._window is not None or self._range is not None
        key = (title, unit, span if moving else None, len(self._runs), self._difference)
        if slot["title"] == key:
            return
        plot = slot["plot"]
        name = title if self._difference is None else f"{title}, {_difference_label(self._difference)}"
        plot.title = f"{name} ({unit})" if unit else name
        plot.series = tuple(series)
        plot.scales = {
            "x": {"time": False, "range": (float(span[0]), float(span[1]))},
            "cursor": {"range": (0.0, 1.0)},
            "band": {"range": (0.0, 1.0)},
        }
        plot.axes = ({"label": "t (s)", "space": 40}, {"label": unit, "size": 64, "space": 24})
        slot["title"] = key

    def _legend_html(
        self,
        signal: ChartSignal,
        exact: list[tuple[str, np.ndarray | None, str]],
        t: float,
        factor: float,
        unit: str,
        full: bool,
        columns: list[np.ndarray],
    ) -> str:
        parts = []
        for k, (name, values, note) in enumerate(exact):
            prefix = f"{name}: " if len(exact) > 1 or self._difference is not None else ""
            items = [] if values is None else [
                f'<span style="color:{self._swatch(k, j, len(exact))}">■</span> {html.escape(label)} '
                f"{factor * float(values[j]):.4g} {html.escape(unit)}"
                for j, label in enumerate(signal.labels)
            ]
            parts.append(prefix + " ".join(filter(None, (" · ".join(items), html.escape(note)))))
        limits = " · ".join(
            f"{html.escape(label)} {factor * value:.4g} {html.escape(unit)}" for label, value in signal.limits
        )
        body = "<br>".join(parts) + (f"<br>limits: {limits}" if limits else "")
        if self._difference is not None and columns and exact[0][1] is not None:
            largest = self._largest_difference(signal.title)
            body += "<br>largest |difference|: " + " · ".join(
                f"{html.escape(label)} {factor * value:.4g} {html.escape(unit)}"
                for label, value in zip(signal.labels, largest)
            )
        note = "full resolution" if full else f"{PLOT_BUCKETS} min/max buckets"
        return (
            f'<div class="pus6-chart-legend" style="font-size:0.8em">at t = {t:.3f} s: {body}'
            f'<br><span style="color:#888">lines: {note}; values: the sample at t</span></div>'
        )

    def _swatch(self, k: int, j: int, groups: int) -> str:
        return SERIES_COLOURS[j % 6] if groups == 1 else _rgb(RUN_COLOURS[k % len(RUN_COLOURS)])

    def _largest_difference(self, title: str) -> np.ndarray:
        """Largest ``|run k − run 1|`` of signal ``title`` over their common samples (SI units)."""
        k = self._difference
        n, _ = common_samples(self._runs[0], self._runs[k])
        return np.nanmax(np.abs(self.values(k, title)[:n] - self.values(0, title)[:n]), axis=0)


def _cell(value: float | None) -> str:
    """A number of the runs table that never wraps (``6.406e-05`` stays on one line)."""
    return "–" if value is None else f'<span style="white-space:nowrap">{value:.4g}</span>'


def _table_rows(runs: Sequence[Run]) -> tuple[list[str], list[tuple[str, list[float | None], str | None]], str]:
    """The runs table: its header, its rows (label, one value per run, the paper's number or
    None when the paper column is not shown) and a note (``""`` or why the paper's numbers are missing)."""
    paper_runs = [run for run in runs if paper_comparable(run.metrics)]
    paper = PAPER_REPORTED.get(paper_runs[0].metrics.get("scenario"), {}) if paper_runs else {}
    header = ["metric", *(f"run {k + 1}" for k in range(len(runs)))] + (["paper"] if paper else [])
    peaks = [run.recording.snapshot().max_position_error() if len(run.recording) else None for run in runs]
    candidates = [(None, "peak |e_p|, the norm (m)", peaks)]
    candidates += [
        (key, TABLE_LABELS.get(key, label), [run.metrics.get(key) for run in runs]) for key, label in COMPARED
    ]
    rows = [
        (label, values, (f"{paper[key]:g}" if key in paper else "–") if paper else None)
        for key, label, values in candidates
        if not all(value is None for value in values)
    ]
    note = "" if paper or not any(run.metrics.get("scenario") in PAPER_REPORTED for run in runs) else (
        "(the paper's numbers apply to complete 50-s runs only)"
    )
    return header, rows, note


def runs_table(runs: Sequence[Run], nowrap: bool = False) -> str:
    """Markdown table of each run's metrics side by side (those of ``metrics.json``, exact,
    and the peak ``|e_p|``, the norm, from every sample), and the paper's numbers where they apply.

    Parameters
    ----------
    runs : sequence of Run
        The runs.
    nowrap : bool
        Put each number in an HTML span that does not wrap (the viewer's panel).
    """
    header, rows, note = _table_rows(runs)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    cell = _cell if nowrap else (lambda v: "–" if v is None else f"{v:.4g}")
    for label, values, paper in rows:
        cells = [label.replace("|", "\\|"), *(cell(v) for v in values)] + ([paper] if paper is not None else [])
        lines.append("| " + " | ".join(cells) + " |")
    names = "  \n".join(f"run {k + 1}: {run.name}" for k, run in enumerate(runs))
    return names + "\n\n" + "\n".join(lines) + (f"  \n{note}" if note else "")


def runs_table_html(runs: Sequence[Run]) -> str:
    """The runs table of :func:`runs_table` as an HTML ``<table class="pus6-metrics">`` (the
    HTML export), numbers that never wrap, with the runs' names above it."""
    header, rows, note = _table_rows(runs)
    names = "<br>".join(f"run {k + 1}: {html.escape(run.name)}" for k, run in enumerate(runs))
    head = "".join(f"<th style=\"text-align:left;padding:1px 6px\">{html.escape(h)}</th>" for h in header)
    body = []
    for label, values, paper in rows:
        cells = [html.escape(label), *(_cell(v) for v in values)] + ([html.escape(paper)] if paper is not None else [])
        body.append("<tr>" + "".join(f'<td style="padding:1px 6px">{c}</td>' for c in cells) + "</tr>")
    return (
        f'<div class="pus6-runs">{names}</div><table class="pus6-metrics" style="border-collapse:collapse">'
        f"<thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"
        + (f"<div>{html.escape(note)}</div>" if note else "")
    )


def unverified_label(run: Run) -> str:
    """HTML of a small red label saying that ``run`` is unverified, and why; ``""`` for a verified run."""
    if not run.unverified:
        return ""
    return (
        '<div class="pus6-unverified" style="color:#b00020;font:12px sans-serif;margin:2px 0">'
        f"<b>Unverified run</b> {html.escape(run.name)}: {html.escape(run.unverified)}</div>"
    )


def on_value(handle, callback: Callable[[], None]) -> None:
    """Call ``callback()`` when a client (not the server itself) changes ``handle``."""
    handle.on_update(lambda event: callback() if event.client is not None else None)
