"""The viewer application: one viser server showing one or several runs (``pus6 view``).

:class:`ViewerApp` holds what every tab shares: the runs (the first sets the timeline; the
others are compared with it), the meshes, the signals the charts offer, the events, the
rail height of the run. Each browser tab that connects gets its own
:class:`~viewer.session.Session` (scene, panel, clock and camera of its own); the main panel
is docked to the right edge, so the 3D canvas is only the part of the window the panel
does not cover, and the browser tab is titled with the run.
"""

from __future__ import annotations

import contextlib
import html
import io
import threading
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import viser

from .decimate import evenly_spaced
from .events import disturbance_intervals, gait_stride_time, peak_error_time, supervisor_stops
from .manifest import BodyMesh, load_meshes, read_manifest
from .recording import Recording, Run, open_run
from .scene import rail_top
from .session import Session
from .signals import chart_signals

__all__ = ["ViewerApp", "serve_results", "start_server", "stop_server", "sample_step", "RAIL_POSES"]

#: Poses sampled to find the rail height a run needs.
RAIL_POSES = 200


def start_server(host: str, port: int, label: str) -> viser.ViserServer:
    """A viser server, without the banner viser prints (the viewer prints its own URL line)."""
    with contextlib.redirect_stdout(io.StringIO()):
        return viser.ViserServer(host=host, port=port, label=label, verbose=False)


def stop_server(server: viser.ViserServer) -> None:
    """Stop a server without viser's "Server stopped" line."""
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()


def title_html(title: str) -> str:
    """An invisible HTML element that sets the browser tab's title (viser has no title API)."""
    quoted = html.escape(title.replace("\\", "\\\\").replace("'", "\\'"), quote=True)
    return f'<img src="x:" alt="" style="display:none" onerror="document.title=\'{quoted}\'">'


def sample_step(recording: Recording) -> float:
    """The sampling period of a recording (s), for the time slider; 1 ms if unknown."""
    times = recording.snapshot().time
    return float(times[1] - times[0]) if len(times) > 1 and times[1] > times[0] else 1e-3


class ViewerApp:
    """A viser server showing runs, one :class:`~viewer.session.Session` per browser tab.

    Parameters
    ----------
    runs : sequence of Run
        What to show; the first may be empty and grow (live runs).
    meshes : dict of str to BodyMesh
        One per body.
    host : str
        Address to listen on (``"127.0.0.1"``: this machine only; ``"0.0.0.0"``: every interface).
    port : int
        Port to listen on; the next free one is taken when it is busy, 0 lets the system choose.
    step : float
        Time-slider step (s), normally the sampling period.
    live : bool
        Follow the newest sample while the recording grows.
    rail_poses : numpy.ndarray, optional
        Poses (M, 6) whose slider positions set the rail height; default: the first run's.
    """

    def __init__(
        self,
        runs: Sequence[Run],
        meshes: dict[str, BodyMesh],
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        step: float = 1e-3,
        live: bool = False,
        rail_poses: np.ndarray | None = None,
    ) -> None:
        self.runs = list(runs)
        primary = self.runs[0]
        self.meshes = meshes
        self.step = step
        self.live = live
        self.home = primary.mechanism.params.home_pose[:3].copy()
        if rail_poses is None and len(primary.recording):
            snapshot = primary.recording.snapshot()
            rail_poses = snapshot.x[evenly_spaced(len(snapshot), RAIL_POSES)]
        self.rail_height = None if rail_poses is None else rail_top(primary.mechanism, rail_poses)
        self.intervals = disturbance_intervals(primary)
        self.stops = supervisor_stops(primary.metrics)
        self.peak_time = peak_error_time(primary)
        self.stride_time = gait_stride_time(primary)
        self.signals = chart_signals(primary, gait=self.stride_time is not None)
        title = "pus6: " + " vs ".join(run.name for run in self.runs)
        self.server = start_server(host, port, title)
        gui = self.server.gui
        gui.configure_theme(control_width="large", show_share_button=False)
        gui.main_panel.dock_right()
        gui.add_html(title_html(title))
        self.sessions: dict[int, Session] = {}
        #: Set once a tab has its panel, its first frame and its camera (the page is ready).
        self.ready = threading.Event()
        self._lock = threading.Lock()
        self.server.on_client_connect(self._connected)
        self.server.on_client_disconnect(self._disconnected)

    @property
    def url(self) -> str:
        """Address to open in a browser."""
        host = self.server.get_host()
        return f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{self.server.get_port()}"

    def _connected(self, client: viser.ClientHandle) -> None:
        session = Session(self, client)
        with self._lock:
            self.sessions[client.client_id] = session

    def _disconnected(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()

    def open_session(self) -> Session:
        """A session on the server's own scene and GUI (no browser: tests, benchmarks)."""
        session = Session(self, None)
        with self._lock:
            self.sessions[-1 - len(self.sessions)] = session
        return session

    def refresh_overview(self) -> None:
        """Every tab redraws what depends on the whole recordings (a live run grew or ended)."""
        with self._lock:
            sessions = list(self.sessions.values())
        for session in sessions:
            session.refresh_overview()

    def wait(self) -> None:
        """Serve until Ctrl+C, then stop."""
        try:
            while True:
                time.sleep(3600.0)
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def close(self) -> None:
        """Stop every tab's clock and the server."""
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for session in sessions:
            session.close()
        stop_server(self.server)


def serve_results(
    folders: str | Path | Sequence[str | Path],
    manifest: str | Path,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    export: str | Path | None = None,
    export_fps: float = 25.0,
    video: str | Path | None = None,
) -> ViewerApp | None:
    """Open results folders: serve them (returns the running app) or export them (returns None).

    Parameters
    ----------
    folders : str, pathlib.Path or sequence of them
        The results folder, or several to compare (the first sets the timeline).
    manifest : str or pathlib.Path
        The mesh manifest (or a folder holding ``manifest.toml``).
    host, port
        As for :class:`ViewerApp`.
    export : str or pathlib.Path, optional
        Write a standalone HTML recording (of the first run) there instead of serving.
    export_fps : float
        Frames per second of the exported recording or video.
    video : str or pathlib.Path, optional
        Write a video of the 3D view (of the first run) there instead of serving.
    """
    started = time.perf_counter()
    folders = [folders] if isinstance(folders, (str, Path)) else list(folders)
    runs = [open_run(folder) for folder in folders]
    for run, folder in zip(runs, folders):
        if run.note:
            print(f"pus6 view: note: {folder}: drawing the paper's mechanism: {run.note}")
    meshes = load_meshes(read_manifest(manifest))
    if export is not None:
        from .export import export_html

        summary = export_html(runs[0], meshes, export, fps=export_fps)
        print(
            f"pus6 view: wrote {summary.path} ({summary.frames} frames at {export_fps:g} fps, "
            f"{summary.size / 1e6:.1f} MB) in {time.perf_counter() - started:.1f} s; it plays from file:// "
            "without a server"
        )
        return None
    if video is not None:
        from .video import write_video

        summary = write_video(runs, meshes, video, fps=export_fps)
        print(
            f"pus6 view: wrote {summary.path} ({summary.frames} frames at {export_fps:g} fps, "
            f"{summary.size / 1e6:.1f} MB) in {time.perf_counter() - started:.1f} s"
        )
        return None
    app = ViewerApp(runs, meshes, host=host, port=port, step=sample_step(runs[0].recording))
    for run in runs:
        recording = run.recording
        print(
            f"pus6 view: {recording.name}: {len(recording)} samples, {recording.end - recording.start:g} s"
        )
    print(f"pus6 view: ready in {time.perf_counter() - started:.2f} s")
    print(f"pus6 view: open {app.url} in a browser (Ctrl+C to stop)", flush=True)
    return app
