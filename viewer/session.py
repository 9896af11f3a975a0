"""One browser tab's view of the runs: its own scene, panel, clock and camera.

Each client that connects gets a :class:`Session` (per-tab playback): the scene is built on
``client.scene``, the panel on ``client.gui``, a :class:`~viewer.player.Player` of its own
and the client's own camera, so two reviewers on one server do not move each other's view.
Keyboard shortcuts (viser commands, per client): Space play/pause, ← → one sample back and
forward, Home/End the first and last sample. The events folder jumps to the peak error (of
the run with the largest one, and says which), keeps named bookmarks (runs compared: each
run's peak is one), saves the tab's view (*Save view*: time, camera, ``k``, charts and
bookmarks into ``view.toml`` of the results folder, :mod:`viewer.view_state`; a tab that
opens later starts from it) and lists each run's disturbance intervals and supervisor stops. Runs compared
share one timeline (that of the run ending last, :func:`viewer.compare.timeline_run`) and
one error scale (:func:`viewer.compare.shared_scale`); each shows its sample nearest to the
current time.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import numpy as np
import viser

from .compare import difference_summary, scale_note, shared_scale
from .decimate import evenly_spaced
from .errors import ViewerError
from .events import RunEvents, gait_phase
from .manifest import BodyMesh
from .overlay import format_angle, format_length
from .panels import (
    CAMERA_PRESETS,
    MAX_CHARTS,
    RUN_COLOURS,
    WINDOWS,
    Charts,
    Timeline,
    on_value,
    readout,
    runs_table,
)
from .player import Player
from .recording import Run, Sample
from .scene import LOOK_BELOW, OVERVIEW_OFFSET, MechanismScene, label_offset
from .signals import ChartSignal, axis_names
from .view_state import VIEW_FILE, ViewState, read_view, write_view

__all__ = [
    "CURSOR_PERIOD",
    "DEFAULT_CHARTS",
    "NO_BOOKMARK",
    "OVERVIEW_PERIOD",
    "TRAIL_POINTS",
    "Session",
    "SharedView",
    "events_text",
    "label_text",
    "peak_note",
]

#: Points of each trail.
TRAIL_POINTS = 2000
#: While a live run grows, trails, charts and scales are redrawn this often (s).
OVERVIEW_PERIOD = 0.5
#: While playing, the chart cursors are redrawn this often (s).
CURSOR_PERIOD = 0.25
#: The charts shown at the start (unless a saved view chose others, at most :data:`viewer.panels.MAX_CHARTS`).
DEFAULT_CHARTS = ("position error", "angle error", "actuator forces")
#: What the bookmarks list shows between jumps (so that choosing any bookmark, the last one
#: too, jumps to it).
NO_BOOKMARK = "–"


class SharedView(Protocol):
    """What every session of a viewer shares and reads: :class:`viewer.app.ViewerApp` is one.

    Attributes
    ----------
    runs : list of Run
        The runs shown; the first draws the mechanism and the desired pose.
    meshes : dict of str to BodyMesh
        One per body.
    server : viser.ViserServer
        The server (a session without a client draws on its own scene and GUI).
    step : float
        Time-slider step (s).
    live : bool
        Follow the newest sample while the recording grows.
    home : numpy.ndarray
        Home position of the platform (m), shape (3,).
    rail_height : float or None
        Height of the rails above their points ``B_i`` (m); None: the rail mesh as it is.
    clock : int
        Index of the run whose samples the timeline steps through.
    events : list of RunEvents
        Per run, its disturbance intervals, supervisor stops and peak ``|e_p|``.
    peak_run : int
        Index of the run with the largest peak ``|e_p|``.
    peak_time : float
        Time of that peak (s).
    stride_time : float or None
        Gait stride time (s); None if the run is not a gait.
    signals : dict of str to ChartSignal
        The signals the charts offer.
    ready : threading.Event
        Set once a tab has its panel, its first frame and its camera.
    view_folder : pathlib.Path or None
        Where the view is saved and read from (:mod:`viewer.view_state`): the first run's
        results folder; None for a live run.
    """

    runs: list[Run]
    meshes: dict[str, BodyMesh]
    server: viser.ViserServer
    step: float
    live: bool
    home: np.ndarray
    rail_height: float | None
    clock: int
    events: list[RunEvents]
    peak_run: int
    peak_time: float
    stride_time: float | None
    signals: dict[str, ChartSignal]
    ready: threading.Event
    view_folder: Path | None


class Session:
    """The viewer in one tab (or, with ``client=None``, on the server's own scene and GUI: the
    tests and the benchmark use that without a browser).

    Parameters
    ----------
    app : SharedView
        The runs, meshes and settings (the :class:`viewer.app.ViewerApp` of the tab).
    client : viser.ClientHandle, optional
        The tab; None: draw on ``app.server`` (every client; no camera control).
    """

    def __init__(self, app: SharedView, client: viser.ClientHandle | None) -> None:
        self.app = app
        self.client = client
        target = client if client is not None else app.server
        runs = app.runs
        clock = runs[app.clock].recording
        self._saved, problem = _saved_view(app.view_folder)
        self._scale = shared_scale(runs)
        if self._saved.exaggeration is not None:
            self._scale = self._scale.with_exaggeration(self._saved.exaggeration)
        colours = RUN_COLOURS[: len(runs)] if len(runs) > 1 else ()
        self.scene = MechanismScene(
            target.scene, target.atomic, runs[0].mechanism, app.meshes, self._scale, app.rail_height, colours
        )
        gui = target.gui
        self.player = Player(clock, self._show, follow_live=app.live)
        marks = sorted({t for e in app.events for interval in e.intervals for t in interval} | _stops(app.events))
        self.timeline = Timeline(
            gui, clock.start, clock.end, app.step, marks, self._scale.exaggeration, live=app.live, follow_live=app.live
        )
        self._events_folder(gui, problem)
        with gui.add_folder("Runs"):
            self.runs = gui.add_markdown(runs_table(runs, nowrap=True))
            if len(runs) > 1:
                self.difference = gui.add_markdown(difference_summary(runs, axis_names(app.stride_time is not None)))
        charts = [title for title in self._saved.charts if title in app.signals][:MAX_CHARTS] or DEFAULT_CHARTS
        self.charts = Charts(gui, runs, app.signals, charts, app.events, app.clock)
        self._wire(gui)
        if self._saved.window in WINDOWS:
            self.charts.window.value = self._saved.window
        self._current = None
        self._overview = (-1, -math.inf)
        self._cursor_at = -math.inf
        self._camera_placed = False
        self.refresh_overview()
        self.player.start()
        if self._saved.time is not None and len(clock):
            self.seek(self._saved.time)
        if client is not None:
            client.camera.on_update(lambda camera: self.scene.place_labels(label_offset(camera.position, camera.look_at)))
            client.camera.on_update(lambda camera: self.charts.fit(camera.image_height))
            threading.Thread(target=self._await_camera, name="viewer-camera", daemon=True).start()

    def _await_camera(self, timeout: float = 120.0) -> None:
        """Redraw once the tab has reported its camera, so that the first frame places it."""
        deadline = time.monotonic() + timeout
        while not self._camera_placed and time.monotonic() < deadline:
            try:
                self.client.camera.position
            except AssertionError:  # viser: not reported yet
                time.sleep(0.1)
                continue
            if len(self.player.recording):
                self.player.redraw()  # the first frame places the camera
            else:  # a live run that has not started: frame the home pose now
                self._frame_camera(self.app.home)
            return

    def _events_folder(self, gui: viser.GuiApi, problem: str) -> None:
        """The events folder: peak, bookmarks (the saved ones too), *Save view*, the events list."""
        app, runs = self.app, self.app.runs
        with gui.add_folder("Events"):
            self.peak = gui.add_button("Jump to peak |e_p|", icon=viser.Icon.ARROW_BIG_UP_LINES)
            self.peak_note = gui.add_markdown(peak_note(runs, app.events, app.peak_run))
            self.bookmark_name = gui.add_text("Bookmark name", initial_value="", hint="optional; shown in exports")
            self.bookmark = gui.add_button("Bookmark this time", icon=viser.Icon.BOOKMARK)
            self._peaks = _peak_bookmarks(app.events) if len(runs) > 1 else []
            self._bookmarks = list(self._saved.bookmarks)
            self.bookmarks = gui.add_dropdown("Bookmarks", options=self._bookmark_options(), initial_value=NO_BOOKMARK)
            self.save = gui.add_button(
                "Save view",
                icon=viser.Icon.DEVICE_FLOPPY,
                disabled=app.view_folder is None,
                hint=f"time, camera, k, charts and bookmarks to {VIEW_FILE} in the results folder",
            )
            self.save_note = gui.add_markdown(problem)
            listed = filter(None, (scale_note(runs), events_text(runs, app.events)))
            self.events = gui.add_markdown("  \n".join(listed))

    # ------------------------------------------------------------------ wiring
    def _wire(self, gui: viser.GuiApi) -> None:
        player, timeline = self.player, self.timeline
        timeline.play.on_click(lambda _: self.toggle())
        steps = {"start": lambda: self.seek(-math.inf), "end": lambda: self.seek(math.inf)}
        steps.update({"-1 frame": lambda: player.step(-1), "+1 frame": lambda: player.step(1)})
        timeline.steps.on_click(lambda _: steps[timeline.steps.value]())
        on_value(timeline.slider, lambda: self.seek(timeline.slider.value))
        timeline.speed.on_update(lambda _: setattr(player, "speed", float(timeline.speed.value.rstrip("x"))))
        timeline.loop.on_update(lambda _: setattr(player, "loop", timeline.loop.value))
        on_value(timeline.live, lambda: setattr(player, "follow_live", timeline.live.value))
        timeline.view.on_click(lambda _: self.apply_preset(timeline.view.value))
        timeline.exaggeration.on_update(lambda _: self.set_exaggeration(timeline.k))
        for layer, box in timeline.layers.items():
            box.on_update(lambda _, layer=layer, box=box: self._show_layer(layer, box.value))
        self.peak.on_click(lambda _: self.jump_to_peak())
        self.bookmark.on_click(lambda _: self.add_bookmark(self.bookmark_name.value))
        self.save.on_click(lambda _: self.save_view())
        on_value(self.bookmarks, self._bookmark_chosen)
        keys = (
            ("Play / pause", "space", self.toggle),
            ("One sample back", "arrowleft", lambda: player.step(-1)),
            ("One sample forward", "arrowright", lambda: player.step(1)),
            ("First sample", "home", lambda: self.seek(-math.inf)),
            ("Last sample", "end", lambda: self.seek(math.inf)),
        )
        for label, key, action in keys:
            gui.add_command(label, hotkey=key).on_trigger(lambda _, action=action: action())

    # ------------------------------------------------------------------ actions
    def toggle(self) -> None:
        """Play if paused, pause if playing."""
        self.player.toggle()
        self.timeline.show_state(self.player.playing, self.player.follow_live)

    def seek(self, t: float) -> None:
        """Jump to the sample nearest to ``t`` (s); ±inf: the first or last sample."""
        recording = self.player.recording
        self.player.seek(min(max(t, recording.start), recording.end))
        self.timeline.show_state(self.player.playing, self.player.follow_live)

    def _show_layer(self, layer: str, visible: bool) -> None:
        self.scene.set_visible(layer, visible)
        self.player.redraw()  # the arrow comes back with the next frame

    def jump_to_peak(self) -> None:
        """Go to the largest peak ``|e_p|`` of the runs, and say whose it is."""
        self.seek(self.app.peak_time)
        self.peak_note.content = "jumped to " + peak_note(self.app.runs, self.app.events, self.app.peak_run)

    def _bookmark_options(self) -> list[str]:
        labels = [f"{t:.3f} s" + (f": {name}" if name else "") for name, t in self._bookmarks]
        return [NO_BOOKMARK, *sorted({*self._peaks, *labels}, key=lambda o: float(o.split()[0]))]

    def add_bookmark(self, name: str = "") -> None:
        """Remember the current time, named ``name``, in the bookmarks list (one per time; a
        new name replaces the old one); *Save view* keeps it."""
        t = round(self.player.time, 3)
        self._bookmarks = [b for b in self._bookmarks if round(b[1], 3) != t] + [(name.strip(), t)]
        self._bookmarks.sort(key=lambda b: b[1])
        self.bookmarks.options = self._bookmark_options()
        self.bookmarks.value = NO_BOOKMARK

    def view_state(self) -> ViewState:
        """This tab's view: time, camera, ``k``, charts, window and bookmarks."""
        position = look_at = None
        if self.client is not None:
            try:
                position = tuple(map(float, self.client.camera.position))
                look_at = tuple(map(float, self.client.camera.look_at))
            except AssertionError:  # viser: the tab has not reported its camera yet
                pass
        return ViewState(
            time=float(self.player.time),
            exaggeration=self.timeline.k,
            charts=self.charts.titles(),
            window=str(self.charts.window.value),
            camera_position=position,
            camera_look_at=look_at,
            bookmarks=tuple(self._bookmarks),
        )

    def save_view(self) -> None:
        """Write this tab's view to ``view.toml`` in the (first) results folder, and say so."""
        try:
            path = write_view(self.app.view_folder, self.view_state())
        except ViewerError as exc:
            self.save_note.content = f"not saved: {exc}"
            return
        self.save_note.content = f"saved to {path} at t = {self.player.time:.3f} s"

    def _bookmark_chosen(self) -> None:
        chosen = self.bookmarks.value
        if chosen != NO_BOOKMARK:
            self.seek(float(chosen.split()[0]))
            self.bookmarks.value = NO_BOOKMARK  # choosing it again jumps again

    def set_exaggeration(self, k: float) -> None:
        """Draw the error ``k`` times larger (exaggerated platform, trail, arrow)."""
        self._scale = self._scale.with_exaggeration(k)
        self.scene.scale = self._scale
        self.player.redraw()

    def apply_preset(self, preset: str) -> None:
        """Put this tab's camera at a preset around the current platform centre."""
        if self.client is None:
            return
        look = self.platform_centre() - LOOK_BELOW
        with self.client.atomic():
            self.client.camera.position = look + np.asarray(CAMERA_PRESETS[preset])
            self.client.camera.look_at = look

    def platform_centre(self) -> np.ndarray:
        """Centre of the platform shown now (m); the home position before the first sample."""
        return self.app.home.copy() if self._current is None else self._current.x[:3].copy()

    # ------------------------------------------------------------------ frames
    def refresh_overview(self) -> None:
        """Redraw what depends on the whole recordings: trails, charts, scales, slider end."""
        recordings = [run.recording for run in self.app.runs]
        snapshot = recordings[0].snapshot()
        keep = evenly_spaced(len(snapshot), TRAIL_POINTS)
        times = snapshot.time[keep]
        actuals = [snapshot.x[keep, :3]]
        for recording in recordings[1:]:
            other = recording.snapshot()
            actuals.append(np.column_stack([np.interp(times, other.time, other.x[:, j]) for j in range(3)]))
        self.scene.set_trails(snapshot.x_d[keep, :3], actuals)
        if not self._scale.covers(max(r.snapshot().max_position_error() for r in recordings)):
            self._scale = shared_scale(self.app.runs)
            self.scene.scale = self._scale
        clock = self.player.recording
        if len(clock):
            self.timeline.set_end(clock.end)
            self.charts.refresh()
        self._overview = (len(clock), time.perf_counter())
        self._cursor_at = -math.inf
        self.player.redraw()

    def _interaction_force(self, t: float) -> np.ndarray | None:
        """The first run's interaction force on the child (N) at its sample nearest ``t``; None without the child."""
        recording = self.app.runs[0].recording
        if "f_int" not in recording.available:
            return None
        return recording.signal("f_int")[recording.nearest_index(t), :3]

    def _show(self, index: int) -> None:
        clock = self.player.recording
        t = clock.sample(index).t
        now = time.perf_counter()
        if len(clock) != self._overview[0] and now - self._overview[1] >= OVERVIEW_PERIOD:
            self.refresh_overview()
        samples = [run.recording.sample(run.recording.nearest_index(t)) for run in self.app.runs]
        self._current = sample = samples[0]
        others = tuple(samples[1:])
        self.scene.show(sample, others)
        self.scene.show_interaction(sample.x[:3], self._interaction_force(t))
        phase = gait_phase(t, self.app.stride_time) if self.app.stride_time else None
        names = [f"run {k + 1}" for k in range(len(samples))]
        axes = axis_names(self.app.stride_time is not None)[0]
        text = readout(samples, names, clock.end, phase, axes, t)
        self.scene.set_readout(label_text(sample, others, phase, t=t))
        self.timeline.show(t, text)
        self.timeline.show_state(self.player.playing, self.player.follow_live)
        moving = self.player.playing or self.player.follow_live
        if not moving or now - self._cursor_at >= CURSOR_PERIOD:
            self.charts.set_cursor(t)
            self._cursor_at = now
        if self.client is not None:
            self._frame_camera(sample.x[:3])

    def _frame_camera(self, centre: np.ndarray) -> None:
        """Place the camera once the tab has reported it (then the page is ready), and follow."""
        camera = self.client.camera
        try:
            offset = camera.position - camera.look_at
        except AssertionError:  # viser: the tab has not sent its camera yet
            return
        saved = self._saved.camera_position, self._saved.camera_look_at
        if not self._camera_placed:
            offset = OVERVIEW_OFFSET + LOOK_BELOW
        if self._camera_placed and not self.timeline.follow.value:
            return
        look = centre - LOOK_BELOW
        if not self._camera_placed and None not in saved:  # the saved camera, at the saved time
            look, offset = np.asarray(saved[1]), np.asarray(saved[0]) - np.asarray(saved[1])
        with self.client.atomic():
            camera.position = look + offset
            camera.look_at = look
        if not self._camera_placed:
            self._camera_placed = True
            self.app.ready.set()

    def close(self) -> None:
        """Stop this tab's clock."""
        self.player.stop()


def label_text(
    sample: Sample,
    others: Sequence[Sample] = (),
    phase: float | None = None,
    decimals: int = 3,
    t: float | None = None,
) -> str:
    """The 3D label beside the platform: time ``t`` (default: the sample's; ``decimals`` after
    the point, and the gait phase) and the errors (norms) of each run."""
    t = sample.t if t is None else t
    lines = [f"t = {t:.{decimals}f} s" + (f"  ({phase:.0f} % of the gait cycle)" if phase is not None else "")]
    for k, s in enumerate((sample, *others)):
        prefix = f"run {k + 1}: " if others else ""
        lines.append(
            f"{prefix}|e_p| = {format_length(float(np.linalg.norm(s.position_error)))}, "
            f"|e_ang| = {format_angle(float(np.linalg.norm(s.angle_error)))}"
        )
    return "\n".join(lines)


def _saved_view(folder: Path | None) -> tuple[ViewState, str]:
    """The view saved in ``folder`` and ``""``; or an empty view and why the saved one cannot be read."""
    if folder is None:
        return ViewState(), ""
    try:
        return read_view(folder), ""
    except ViewerError as exc:
        return ViewState(), f"saved view not used: {exc}"


def _stops(events: Sequence[RunEvents]) -> set[float]:
    return {t for e in events for t in e.stops}


def _peak_bookmarks(events: Sequence[RunEvents]) -> list[str]:
    """Bookmarks of each run's peak ``|e_p|`` (runs compared), in time order."""
    marks = [f"{e.peak_time:.3f} s: run {k + 1} peak |e_p|" for k, e in enumerate(events)]
    return sorted(marks, key=lambda o: float(o.split()[0]))


def peak_note(runs: Sequence[Run], events: Sequence[RunEvents], k: int) -> str:
    """Markdown: the largest peak ``|e_p|`` (run ``k``'s) and when; which run, when runs are compared."""
    e = events[k]
    whose = f"run {k + 1} ({runs[k].name}): " if len(runs) > 1 else ""
    return f"{whose}peak \\|e_p\\| {format_length(e.peak_error)} at {e.peak_time:.3f} s"


def events_text(runs: Sequence[Run], events: Sequence[RunEvents]) -> str:
    """Markdown list of each run's disturbance intervals, supervisor stops and peak ``|e_p|``."""
    lines = []
    for k, e in enumerate(events):
        prefix = f"run {k + 1}: " if len(runs) > 1 else ""
        lines += [f"{prefix}disturbance {a:g} s to {b:g} s" for a, b in e.intervals]
        reason = f" ({e.reason})" if e.reason else ""
        lines += [f"{prefix}supervisor stop at {t:g} s{reason}" for t in e.stops]
        lines.append(f"{prefix}peak \\|e_p\\| {format_length(e.peak_error)} at {e.peak_time:.3f} s")
    return "  \n".join(lines)
