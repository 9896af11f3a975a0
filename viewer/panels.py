"""The GUI panel of one browser tab: playback and camera, charts, events, runs.

* :class:`Timeline` – play/pause, frame steps, the time slider (typed times snap to the
  nearest sample; marks at the disturbance intervals and supervisor stops), speed, loop,
  "follow the live run", the camera (presets and "follow platform", right under the
  playback controls), the exaggeration ``k`` of the error, which layers to show, and a
  readout of the current time (and gait phase) and errors;
* :class:`Charts` – uPlot charts, each with a signal chooser (:mod:`viewer.signals`), a
  legend with the values and units at the current time, a time cursor, the disturbance
  intervals and supervisor stops shaded, and a time window: the whole run (peak-preserving
  decimation) or a window around the current time at full resolution;
* :func:`runs_table` – the metrics of each run side by side, with the paper's numbers where
  they apply; :func:`unverified_label` – the label of a run whose files do not match its
  ``metrics.json`` (shown with ``--force``).
"""

from __future__ import annotations

import html
from collections.abc import Callable, Sequence

import numpy as np
import viser

from pus6.results.metrics import COMPARED, PAPER_REPORTED, paper_comparable

from .decimate import envelope
from .overlay import EXAGGERATIONS, format_angle, format_length
from .player import SPEEDS
from .recording import Run, Sample
from .scene import LAYERS
from .signals import ChartSignal, display_unit

__all__ = [
    "Timeline",
    "Charts",
    "runs_table",
    "unverified_label",
    "PLOT_BUCKETS",
    "CAMERA_PRESETS",
    "WINDOWS",
    "RUN_COLOURS",
    "FULL_RESOLUTION_POINTS",
]

#: Buckets of the whole-run decimation (each gives two points).
PLOT_BUCKETS = 600
#: A chart window holding at most this many samples is drawn at full resolution.
FULL_RESOLUTION_POINTS = 4000
#: Chart time windows (s) around the current time; None: the whole run.
WINDOWS = {"whole run": None, "10 s": 10.0, "2 s": 2.0, "0.5 s": 0.5}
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
#: Line styles of the runs in the charts (uPlot dash patterns, px).
RUN_DASHES = ((), (6.0, 4.0), (2.0, 3.0), (10.0, 3.0, 2.0, 3.0), (1.0, 1.0))
STEP_OPTIONS = ("start", "-1 frame", "+1 frame", "end")
_NO_POINTS = {"points": {"show": False}}
#: A shaded band: an invisible line on the [0, 1] scale "band", filled below.
_BAND = {"stroke": "rgba(0,0,0,0)", "scale": "band", **_NO_POINTS}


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


def readout(samples: Sequence[Sample], names: Sequence[str], end: float, phase: float | None = None) -> str:
    """Markdown readout: time (and gait phase), then per run its position and angle errors."""
    t = samples[0].t
    lines = [f"**t = {t:.3f} s** of {end:.3f} s" + (f", gait phase {phase:.0f} %" if phase is not None else "")]
    for sample, name in zip(samples, names):
        e_p, e_a = sample.position_error, sample.angle_error
        prefix = f"{name}: " if len(samples) > 1 else ""
        lines.append(
            f"{prefix}\\|e_p\\| = {format_length(float(np.linalg.norm(e_p)))} "
            f"(x {format_length(e_p[0])}, y {format_length(e_p[1])}, z {format_length(e_p[2])}), "
            f"\\|e_ang\\| = {format_angle(float(np.linalg.norm(e_a)))}"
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

    Parameters
    ----------
    gui : viser.GuiApi
        Where to add the charts.
    runs : sequence of Run
        The runs; the first one's samples set the time axis.
    signals : dict of str to ChartSignal
        The signals offered (those of the first run).
    defaults : sequence of str
        The signal of each chart at the start (one chart per entry).
    intervals : sequence of (float, float)
        Disturbance intervals to shade (s).
    stops : sequence of float
        Supervisor stop times to mark (s).
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        runs: Sequence[Run],
        signals: dict[str, ChartSignal],
        defaults: Sequence[str],
        intervals: Sequence[tuple[float, float]] = (),
        stops: Sequence[float] = (),
    ) -> None:
        self._runs = list(runs)
        self._signals = signals
        self._intervals = list(intervals)
        self._stops = list(stops)
        self._cache: dict[tuple[int, str], object] = {}
        self._window: float | None = None
        self._slots: list[dict] = []
        self._t = runs[0].recording.start
        with gui.add_folder("Charts"):
            self.window = gui.add_dropdown("Time window", options=list(WINDOWS), initial_value="whole run")
            self.run_legend = gui.add_html(self._run_legend()) if len(runs) > 1 else None
            for title in defaults:
                chooser = gui.add_dropdown("Signal", options=list(signals), initial_value=title)
                plot = gui.add_uplot(
                    (np.zeros(2), np.zeros(2)),
                    ({"label": "t (s)"}, {"label": ""}),
                    title=title,
                    aspect=2.0,
                    legend={"show": False},
                    scales={"x": {"time": False}, "cursor": {"range": (0.0, 1.0)}, "band": {"range": (0.0, 1.0)}},
                    axes=({"label": "t (s)", "space": 40}, {"label": "", "size": 64, "space": 24}),
                )
                legend = gui.add_html("")
                slot = {"chooser": chooser, "plot": plot, "legend": legend, "title": None}
                self._slots.append(slot)
                chooser.on_update(lambda _, slot=slot: self._rebuild(slot))
        self.window.on_update(lambda _: self._window_changed())

    # ------------------------------------------------------------------ data
    def _run_legend(self) -> str:
        items = [
            f'<span style="color:{_rgb(RUN_COLOURS[k % len(RUN_COLOURS)])};font-weight:bold">'
            f"{'━━' if not RUN_DASHES[k % len(RUN_DASHES)] else '╍╍' if k == 1 else '┅┅'} run {k + 1}: "
            f"{html.escape(run.name)}</span>"
            for k, run in enumerate(self._runs)
        ]
        return '<div class="pus6-run-legend" style="font-size:0.85em">' + "<br>".join(items) + "</div>"

    def values(self, k: int, title: str) -> np.ndarray:
        """Full-resolution values of signal ``title`` for run ``k`` (SI units), cached."""
        key = (k, title)
        if key not in self._cache:
            self._cache[key] = np.asarray(self._signals[title].values(self._runs[k]), dtype=float)
        return self._cache[key]

    def refresh(self) -> None:
        """Forget cached values (the recording grew) and redraw every chart."""
        self._cache.clear()
        for slot in self._slots:
            self._rebuild(slot)

    def _window_changed(self) -> None:
        self._window = WINDOWS[self.window.value]
        for slot in self._slots:
            self._rebuild(slot)

    def _rebuild(self, slot: dict) -> None:
        slot["title"] = None  # set_cursor redraws it
        self.set_cursor(self._t)

    def _span(self) -> tuple[float, float]:
        recording = self._runs[0].recording
        if self._window is None:
            return recording.start, recording.end
        latest = max(recording.end - self._window, recording.start)
        start = min(max(self._t - self._window / 2, recording.start), latest)
        return start, min(start + self._window, recording.end)

    def _series_data(self, title: str, span: tuple[float, float]) -> tuple[np.ndarray, list[np.ndarray], bool]:
        """Times and per run its (M, k) values over ``span``; whether at full resolution (the
        whole run's decimation is kept until :meth:`refresh`)."""
        if self._window is None:
            key = (-1, f"whole run: {title}")
            if key not in self._cache:
                self._cache[key] = self._slice(title, span)
            return self._cache[key]
        return self._slice(title, span)

    def _slice(self, title: str, span: tuple[float, float]) -> tuple[np.ndarray, list[np.ndarray], bool]:
        base = self._runs[0].recording.snapshot().time
        lo, hi = np.searchsorted(base, span[0]), np.searchsorted(base, span[1], side="right")
        time = base[lo:hi]
        full = len(time) <= FULL_RESOLUTION_POINTS
        columns = []
        for k, run in enumerate(self._runs):
            values = self.values(k, title)
            if k == 0:
                values = values[lo:hi]
            else:
                own = run.recording.snapshot().time
                values = np.column_stack([np.interp(time, own, column) for column in values.T])
            columns.append(values)
        if not full:
            stacked = np.concatenate(columns, axis=1)
            time, stacked = envelope(time, stacked, PLOT_BUCKETS)
            widths = np.cumsum([0] + [c.shape[1] for c in columns])
            columns = [stacked[:, a:b] for a, b in zip(widths[:-1], widths[1:])]
        return time, columns, full

    # ------------------------------------------------------------------ drawing
    def set_cursor(self, t: float) -> None:
        """Redraw the charts with the time cursor at ``t`` (s) and the legends' values at ``t``."""
        self._t = t
        for slot in self._slots:
            self._draw(slot, t)

    def _draw(self, slot: dict, t: float) -> None:
        title = slot["chooser"].value
        signal = self._signals[title]
        span = self._span()
        time, columns, full = self._series_data(title, span)
        if len(time) == 0:
            return
        largest = max(
            [float(np.nanmax(np.abs(c))) if c.size else 0.0 for c in columns]
            + [abs(value) for _, value in signal.limits]
        )
        factor, unit = display_unit(signal.unit, largest)
        at = int(np.searchsorted(time, t))
        times = np.insert(time, at, [t] * 4)
        data: list[np.ndarray] = [times]
        series: list[dict] = [{"label": "t (s)"}]
        for k, values in enumerate(columns):
            for j, label in enumerate(signal.labels):
                column = factor * values[:, j]
                here = float(np.interp(t, time, column))
                data.append(np.insert(column, at, [here] * 4))
                entry = {"label": label, "stroke": SERIES_COLOURS[j % 6], "width": 1.25, **_NO_POINTS}
                if RUN_DASHES[k % len(RUN_DASHES)]:
                    entry["dash"] = list(RUN_DASHES[k % len(RUN_DASHES)])
                series.append(entry)
        for label, value in signal.limits:
            data.append(np.full(times.shape, factor * value))
            series.append({"label": label, "stroke": LIMIT_COLOUR, "width": 1.0, "dash": [4.0, 4.0], **_NO_POINTS})
        if self._intervals:
            data.append(_interval_band(times, self._intervals))
            series.append({"label": "disturbance", "fill": EVENT_FILL, **_BAND})
        if self._stops:
            data.append(_interval_band(times, [(stop, span[1]) for stop in self._stops]))
            series.append({"label": "supervisor stop", "fill": STOP_FILL, **_BAND})
        cursor = np.full(times.shape, -1.0)
        cursor[at : at + 4] = (-1.0, 1.0, 1.0, -1.0)
        data.append(cursor)
        series.append({"label": "now", "stroke": "#000000", "width": 1.5, "scale": "cursor", **_NO_POINTS})
        plot = slot["plot"]
        if slot["title"] != (title, unit, span if self._window is not None else None, len(self._runs)):
            plot.title = f"{title} ({unit})" if unit else title
            plot.series = tuple(series)
            plot.scales = {
                "x": {"time": False, "range": (float(span[0]), float(span[1]))},
                "cursor": {"range": (0.0, 1.0)},
                "band": {"range": (0.0, 1.0)},
            }
            plot.axes = ({"label": "t (s)", "space": 40}, {"label": unit, "size": 64, "space": 24})
            slot["title"] = (title, unit, span if self._window is not None else None, len(self._runs))
        plot.data = tuple(data)
        slot["legend"].content = self._legend_html(signal, columns, time, t, factor, unit, full)

    def _legend_html(
        self,
        signal: ChartSignal,
        columns: list[np.ndarray],
        time: np.ndarray,
        t: float,
        factor: float,
        unit: str,
        full: bool,
    ) -> str:
        parts = []
        for k, values in enumerate(columns):
            prefix = f"run {k + 1}: " if len(columns) > 1 else ""
            items = [
                f'<span style="color:{SERIES_COLOURS[j % 6]}">■</span> {html.escape(label)} '
                f"{factor * float(np.interp(t, time, values[:, j])):.4g} {html.escape(unit)}"
                for j, label in enumerate(signal.labels)
            ]
            parts.append(prefix + " · ".join(items))
        limits = " · ".join(
            f"{html.escape(label)} {factor * value:.4g} {html.escape(unit)}" for label, value in signal.limits
        )
        note = "full resolution" if full else f"{PLOT_BUCKETS} min/max buckets"
        body = "<br>".join(parts) + (f"<br>limits: {limits}" if limits else "")
        return (
            f'<div class="pus6-chart-legend" style="font-size:0.8em">at t = {t:.3f} s: {body}'
            f'<br><span style="color:#888">{note}</span></div>'
        )


def runs_table(runs: Sequence[Run]) -> str:
    """Markdown table of each run's metrics side by side, and the paper's numbers where they apply."""
    paper_runs = [run for run in runs if paper_comparable(run.metrics)]
    paper = PAPER_REPORTED.get(paper_runs[0].metrics.get("scenario"), {}) if paper_runs else {}
    header = ["metric", *(f"run {k + 1}" for k in range(len(runs)))] + (["paper"] if paper else [])
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for key, label in COMPARED:
        values = [run.metrics.get(key) for run in runs]
        if all(value is None for value in values):
            continue
        cells = [label.replace("|", "\\|"), *("–" if v is None else f"{v:.4g}" for v in values)]
        if paper:
            cells.append(f"{paper[key]:g}" if key in paper else "–")
        lines.append("| " + " | ".join(cells) + " |")
    names = "  \n".join(f"run {k + 1}: {run.name}" for k, run in enumerate(runs))
    note = "" if paper or not any(run.metrics.get("scenario") in PAPER_REPORTED for run in runs) else (
        "  \n(the paper's numbers apply to complete 50-s runs only)"
    )
    return names + "\n\n" + "\n".join(lines) + note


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
