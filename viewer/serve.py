"""Opening results folders in the viewer (``pus6 view``): serve them, or write an export or a video.

:func:`serve_results` reads the runs and the meshes, then starts a :class:`~viewer.app.ViewerApp`,
or writes a standalone HTML recording (:mod:`viewer.export`), a video (:mod:`viewer.video`) or a
Rerun recording (:mod:`viewer.rerun_export`).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

from .app import ViewerApp, sample_step
from .export import export_html
from .manifest import load_meshes, read_manifest
from .recording import open_run
from .video import write_video
from .view_state import ViewState, read_view

__all__ = ["serve_results"]


def serve_results(
    folders: str | Path | Sequence[str | Path],
    manifest: str | Path,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    export: str | Path | None = None,
    export_fps: float = 25.0,
    video: str | Path | None = None,
    rerun: str | Path | None = None,
    force: bool = False,
) -> ViewerApp | None:
    """Open results folders: serve them (returns the running app) or export them (returns None).

    The exports use the view saved in the first folder (:mod:`viewer.view_state`): its
    exaggeration and its bookmarks (a video's tab starts from the whole saved view).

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
    rerun : str or pathlib.Path, optional
        Write a Rerun recording (``.rrd``, of the first run) there instead of serving.
    force : bool
        Show folders whose files do not match their ``metrics.json`` too, labelled unverified
        (:func:`viewer.recording.open_run`).
    """
    started = time.perf_counter()
    folders = [folders] if isinstance(folders, (str, Path)) else list(folders)
    runs = [open_run(folder, force=force) for folder in folders]
    for run, folder in zip(runs, folders):
        if run.unverified:
            print(f"pus6 view: warning: {folder}: showing an unverified run: {run.unverified}")
        if run.note:
            print(f"pus6 view: note: {folder}: drawing the paper's mechanism: {run.note}")
    meshes = load_meshes(read_manifest(manifest))
    saved = read_view(folders[0]) if any(out is not None for out in (export, video, rerun)) else ViewState()
    if export is not None:
        summary = export_html(
            runs[0], meshes, export, fps=export_fps, exaggeration=saved.exaggeration, bookmarks=saved.bookmarks
        )
        print(
            f"pus6 view: wrote {summary.path} ({summary.frames} frames at {export_fps:g} fps, "
            f"{summary.size / 1e6:.1f} MB) in {time.perf_counter() - started:.1f} s; it plays from file:// "
            "without a server"
        )
        return None
    if rerun is not None:
        from .rerun_export import export_rerun  # rerun-sdk: optional (pus6[viewer]), heavy to import

        summary = export_rerun(runs[0], meshes, rerun, exaggeration=saved.exaggeration, bookmarks=saved.bookmarks)
        decimated = "" if summary.poses == summary.samples else f", poses decimated to {summary.poses:,}"
        print(
            f"pus6 view: wrote {summary.path} ({summary.samples:,} samples{decimated}, {summary.size / 1e6:.1f} MB) in "
            f"{time.perf_counter() - started:.1f} s; open it with `rerun {summary.path}`"
        )
        return None
    if video is not None:
        summary = write_video(runs, meshes, video, fps=export_fps, bookmarks=saved.bookmarks)
        print(
            f"pus6 view: wrote {summary.path} ({summary.frames} frames at {export_fps:g} fps, "
            f"{summary.size / 1e6:.1f} MB) in {time.perf_counter() - started:.1f} s"
        )
        for frame, t, what in summary.moments:
            print(f"pus6 view: frame {frame} at {t:.3f} s: {what}")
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
