"""Rerun recordings of a run (``pus6 view RESULTS_DIR --rerun run.rrd``), for the Rerun viewer.

One ``.rrd`` file (rerun-sdk, in the ``viewer`` extra) on one timeline ``time`` (the run's time, s):

* ``world/mechanism/...`` – the base and the rails (static, the rails trimmed to the stroke the
  run uses, as in the viewer), the sliders and links moved per pose sample; the meshes are sent
  once, then only their transforms;
* ``world/actual/platform`` – the platform at the recorded pose ``x`` (left out of the default
  layout: at micrometre errors it coincides with the desired ghost, as in the viewer);
* ``world/desired/platform`` and ``world/desired/trail`` – the desired pose ``x_d``, translucent
  violet, and the trail of its centre;
* ``world/exaggerated/platform`` and ``world/exaggerated/trail`` – the exaggerated actual platform
  at ``x_d + k (x - x_d)``, coloured by ``|e_p|`` per sample, and the trail of its centre;
* ``signals/<chart>`` – every signal the viewer's charts offer (:func:`viewer.signals.chart_signals`)
  as scalar series at every sample (SI units, named with their unit), e.g. ``signals/position_error``;
* ``events`` – text logs at the peak ``|e_p|``, each disturbance's start and end, each
  supervisor stop and each bookmark (:func:`viewer.events.moments`);
* ``info`` – the run, its scales and its metrics table (Markdown).

Poses cost about half a millisecond each (pus6's kinematics per sample), so a run of more
than :data:`RERUN_POSES` samples has its poses decimated like the HTML export's: every n-th
sample, plus the samples of the moments above (:func:`pose_indices`); the signals always
keep every sample.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .bodies import BODIES, MOVING, body_poses, static_poses
from .compare import shared_scale
from .decimate import evenly_spaced
from .errors import ViewerError
from .events import RunEvents, gait_stride_time, moments, run_events
from .manifest import BodyMesh
from .overlay import error_colour, exaggerated_pose
from .panels import runs_table
from .recording import Run
from .scene import ERROR_TRAIL_COLOUR, GHOST_COLOUR, GHOST_OPACITY, euler_wxyz, rail_top, trimmed_rail
from .session import DEFAULT_CHARTS, TRAIL_POINTS
from .signals import chart_signals

__all__ = ["RERUN_POSES", "TIMELINE", "RerunSummary", "entity_name", "export_rerun", "pose_indices"]

#: Runs with more samples than this get their poses decimated (:func:`pose_indices`).
RERUN_POSES = 10_000
#: The timeline every entity is logged on (the run's time, s).
TIMELINE = "time"
_NAMES = {"|e_p|": "e_p_norm", "Δ": "d", "\u0302": "_hat", "κ": "kappa"}


@dataclasses.dataclass(frozen=True)
class RerunSummary:
    """What was written: the file, its size (bytes), the pose samples and the signal samples."""

    path: Path
    size: int
    poses: int
    samples: int


def entity_name(title: str) -> str:
    """The entity name of a chart signal: ``"position error"`` -> ``"position_error"``,
    ``"|e_p|"`` -> ``"e_p_norm"``, ``"Δq vs Δq̂ x"`` -> ``"dq_vs_dq_hat_x"``."""
    for old, new in _NAMES.items():
        title = title.replace(old, new)
    return re.sub(r"[^0-9A-Za-z]+", "_", title).strip("_")


def pose_indices(run: Run, limit: int = RERUN_POSES, bookmarks: Sequence[tuple[str, float]] = ()) -> np.ndarray:
    """Indices of the samples whose poses are logged: every sample when the run has at most
    ``limit``; else every n-th sample (n the smallest that keeps at most ``limit``), the last
    one, and the samples nearest to the run's :func:`~viewer.events.moments` (bookmarks too)."""
    recording = run.recording
    n = len(recording)
    if n <= limit:
        return np.arange(n)
    stride = math.ceil(n / limit)
    chosen = {*range(0, n, stride), n - 1}
    chosen |= {recording.nearest_index(t) for t, _ in moments(run_events(run), bookmarks)}
    return np.array(sorted(chosen))


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(wxyz, dtype=float)[..., [1, 2, 3, 0]]


def _mesh(rr, mesh: BodyMesh, colour: Sequence[int] | None = None):
    return rr.Mesh3D(
        vertex_positions=mesh.vertices,
        triangle_indices=mesh.faces,
        albedo_factor=list(mesh.color if colour is None else colour),
    )


def _log_mechanism(rr, rec, run: Run, meshes: dict[str, BodyMesh], time, poses: np.ndarray) -> None:
    """The bodies: static ones once, moving ones as a mesh and a transform per pose sample."""
    fixed = static_poses(run.mechanism)
    top = rail_top(run.mechanism, poses[evenly_spaced(len(poses), 200)])
    for name in BODIES:
        if name not in MOVING:
            mesh = trimmed_rail(meshes[name], top) if name.startswith("rail_") else meshes[name]
            path = f"world/mechanism/{name}"
            rec.log(path, _mesh(rr, mesh), static=True)
            transform = rr.Transform3D(translation=fixed.position[name], quaternion=_xyzw(fixed.wxyz[name]))
            rec.log(path, transform, static=True)
    placed = [body_poses(run.mechanism, x) for x in poses]
    for name in MOVING:
        path = "world/actual/platform" if name == "platform" else f"world/mechanism/{name}"
        rec.log(path, _mesh(rr, meshes[name]), static=True)
        translation = np.array([p.position[name] for p in placed])
        quaternion = _xyzw(np.array([p.wxyz[name] for p in placed]))
        columns = rr.Transform3D.columns(translation=translation, quaternion=quaternion)
        rec.send_columns(path, indexes=[time], columns=columns)


def _platform_transforms(rr, poses: np.ndarray):
    """Transform columns of the platform at poses (M, 6) (m, rad)."""
    quaternion = np.array([euler_wxyz(angles) for angles in poses[:, 3:]]).reshape(-1, 4)
    return rr.Transform3D.columns(translation=poses[:, :3], quaternion=_xyzw(quaternion))


def _log_overlay(rr, rec, run: Run, meshes: dict[str, BodyMesh], time, index: np.ndarray, scale) -> None:
    """The desired ghost and the exaggerated platform at the pose samples ``index``, and their trails."""
    snapshot = run.recording.snapshot()
    x, x_d, k = snapshot.x[index], snapshot.x_d[index], scale.exaggeration
    ghost = (*GHOST_COLOUR, round(255 * GHOST_OPACITY))
    placed = {"desired": x_d, "exaggerated": exaggerated_pose(x, x_d, k)}
    for layer, poses in placed.items():
        path = f"world/{layer}/platform"
        rec.log(path, _mesh(rr, meshes["platform"], ghost if layer == "desired" else None), static=True)
        rec.send_columns(path, indexes=[time], columns=_platform_transforms(rr, poses))
    norms = np.linalg.norm(x[:, :3] - x_d[:, :3], axis=1)
    colours = np.array([(*error_colour(float(e), scale.colour_limit), 255) for e in norms], dtype=np.uint8)
    rec.send_columns("world/exaggerated/platform", indexes=[time], columns=rr.Mesh3D.columns(albedo_factor=colours))
    keep = evenly_spaced(len(snapshot), TRAIL_POINTS)
    desired = snapshot.x_d[keep, :3]
    rec.log("world/desired/trail", rr.LineStrips3D([desired], colors=[GHOST_COLOUR]), static=True)
    trail = desired + k * (snapshot.x[keep, :3] - desired)
    rec.log("world/exaggerated/trail", rr.LineStrips3D([trail], colors=[ERROR_TRAIL_COLOUR]), static=True)


def _log_signals(rr, rec, run: Run, time) -> list[str]:
    """Every chart signal as scalar series at every sample; returns their entity paths."""
    paths = []
    for title, signal in chart_signals(run, gait=gait_stride_time(run) is not None).items():
        path = f"signals/{entity_name(title)}"
        unit = f" ({signal.unit})" if signal.unit else ""
        rec.log(path, rr.SeriesLines(names=[f"{label}{unit}" for label in signal.labels]), static=True)
        values = np.asarray(signal.values(run), dtype=float).reshape(len(run.recording), -1)
        rec.send_columns(path, indexes=[time], columns=rr.Scalars.columns(scalars=values))
        paths.append(path)
    return paths


def _log_events(rr, rec, events: RunEvents, bookmarks: Sequence[tuple[str, float]]) -> None:
    """The run's moments as text logs at their times."""
    found = moments(events, bookmarks)
    times = rr.TimeColumn(TIMELINE, duration=[t for t, _ in found])
    texts = [f"{what} at {t:.6g} s" for t, what in found]
    warn = ("peak", "supervisor")
    levels = [rr.TextLogLevel.WARN if what.startswith(warn) else rr.TextLogLevel.INFO for _, what in found]
    rec.send_columns("events", indexes=[times], columns=rr.TextLog.columns(text=texts, level=levels))


def _blueprint(signals: Sequence[str]):
    """The default layout: the 3D view (without the actual platform) beside the first charts and the events."""
    import rerun.blueprint as rrb  # rerun-sdk: optional (pus6[viewer]), only this export needs it

    charts = [f"signals/{entity_name(title)}" for title in DEFAULT_CHARTS]
    shown = [path for path in charts if path in signals] or list(signals[:3])
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="mechanism", origin="/world", contents=["+ /world/**", "- /world/actual/**"]),
            rrb.Vertical(
                *(rrb.TimeSeriesView(name=path.split("/")[1], origin=f"/{path}") for path in shown),
                rrb.Tabs(
                    rrb.TextLogView(name="events", origin="/events"), rrb.TextDocumentView(name="run", origin="/info")
                ),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def export_rerun(
    run: Run,
    meshes: dict[str, BodyMesh],
    path: str | Path,
    *,
    exaggeration: float | None = None,
    bookmarks: Sequence[tuple[str, float]] = (),
    limit: int = RERUN_POSES,
) -> RerunSummary:
    """Write the run as a Rerun recording (``.rrd``): meshes with their transforms per pose
    sample, the desired and the exaggerated platform, the signals and the events.

    Parameters
    ----------
    run : Run
        The run (complete).
    meshes : dict of str to BodyMesh
        One per body.
    path : str or pathlib.Path
        The ``.rrd`` file to write (its folder must exist).
    exaggeration : float, optional
        ``k`` of the exaggerated platform; default: the viewer's for the run's largest errors.
    bookmarks : sequence of (str, float)
        Named times (s) logged as events (and posed, when poses are decimated).
    limit : int
        Most pose samples before the poses are decimated (:func:`pose_indices`).

    Raises
    ------
    ViewerError
        If the recording is empty or rerun-sdk is missing.
    """
    try:
        import rerun as rr  # rerun-sdk: optional (pus6[viewer]), only this export needs it
    except ImportError as exc:
        raise ViewerError(f"a Rerun export needs rerun-sdk: pip install 'pus6[viewer]' ({exc})") from None
    if not len(run.recording):
        raise ViewerError("nothing to export: the recording is empty")
    path = Path(path)
    scale = shared_scale([run])
    if exaggeration is not None:
        scale = scale.with_exaggeration(exaggeration)
    snapshot = run.recording.snapshot()
    index = pose_indices(run, limit, bookmarks)
    poses = rr.TimeColumn(TIMELINE, duration=snapshot.time[index])
    rec = rr.RecordingStream("pus6", recording_id=run.name)
    signals: list[str] = []
    try:
        rec.save(path)
        rec.send_recording_name(run.name)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Y_UP, static=True)
        _log_mechanism(rr, rec, run, meshes, poses, snapshot.x[index])
        _log_overlay(rr, rec, run, meshes, poses, index, scale)
        signals = _log_signals(rr, rec, run, rr.TimeColumn(TIMELINE, duration=snapshot.time))
        _log_events(rr, rec, run_events(run), bookmarks)
        info = f"# {run.name}\n\n{scale.legend()}\n\n{runs_table([run])}"
        rec.log("info", rr.TextDocument(info, media_type=rr.MediaType.MARKDOWN), static=True)
        rec.send_blueprint(_blueprint(signals))
        rec.flush()
    finally:
        rec.disconnect()
    return RerunSummary(path=path, size=path.stat().st_size, poses=len(index), samples=len(snapshot))
