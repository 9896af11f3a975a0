"""The viewer application: one viser server showing one or several runs (``pus6 view``).

:class:`ViewerApp` holds what every tab shares: the runs (the first sets the timeline; the
others are compared with it), the meshes, the signals the charts offer, the events, the
rail height of the run, and which run's samples the timeline steps through (the one ending
last, :func:`viewer.compare.timeline_run`). Each browser tab that connects gets its own
:class:`~viewer.session.Session` (scene, panel, clock and camera of its own); the main panel
is docked to the right edge, so the 3D canvas is only the part of the window the panel
does not cover, and the browser tab is titled with the run (a run read with ``--force`` whose
files do not match its ``metrics.json`` is labelled unverified at the top of the panel).
"""

from __future__ import annotations

import html
import threading
import time
from collections.abc import Sequence

import numpy as np
import viser

from .compare import timeline_run
from .decimate import evenly_spaced
from .events import gait_stride_time, largest_peak, run_events
from .manifest import BodyMesh
from .panels import unverified_label
from .recording import Recording, Run
from .scene import rail_top
from .server import start_server, stop_server
from .session import Session
from .signals import chart_signals

__all__ = ["RAIL_POSES", "ViewerApp", "sample_step", "title_html"]

#: Poses sampled to find the rail height a run needs.
RAIL_POSES = 200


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
        What to show; the first draws the mechanism and the desired pose, and may be empty
        and grow (live runs).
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
        self.clock = timeline_run(self.runs)
        self.events = [run_events(run) for run in self.runs]
        self.peak_run = largest_peak(self.events)
        self.peak_time = self.events[self.peak_run].peak_time
        self.stride_time = gait_stride_time(primary)
        self.signals = chart_signals(primary, gait=self.stride_time is not None)
        #: Where the tabs save and read their view (:mod:`viewer.view_state`): the first run's folder.
        self.view_folder = primary.folder
        title = "pus6: " + " vs ".join(run.name for run in self.runs)
        self.server = start_server(host, port, title)
        gui = self.server.gui
        gui.configure_theme(control_width="large", show_share_button=False)
        gui.main_panel.dock_right()
        gui.add_html(title_html(title))
        for run in self.runs:
            if run.unverified:
                gui.add_html(unverified_label(run))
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

