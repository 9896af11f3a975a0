"""The view saved in a results folder (``view.toml``): time, camera, exaggeration, charts, bookmarks.

*Save view* in a tab's panel writes the tab's view into the (first) results folder shown;
every tab that opens the folder later (a reload, another reviewer, a shared server) starts
from it, and the exports (``--export``, ``--video``, ``--rerun``) use its exaggeration and
show its bookmarks. The file::

    [view]
    time_s = 6.041                        # the time shown (s)
    exaggeration = 200.0                  # k of the exaggerated platform
    charts = ["position error", "|e_p|"]  # the signal of each chart, in order
    window = "2 s"                        # the charts' time window
    camera_position_m = [0.5, 0.9, 0.7]   # the camera (m, world frame)
    camera_look_at_m = [0.0, 0.3, 0.0]

    [[bookmark]]
    name = "after the step"
    time_s = 6.041

Every key is optional. It is not one of the run's files (``metrics.json`` does not record it),
so writing it never makes the run unverified.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import tomli_w

from .errors import ViewerError
from .manifest import tomllib

__all__ = ["VIEW_FILE", "ViewState", "read_view", "write_view"]

#: File name of the saved view inside a results folder.
VIEW_FILE = "view.toml"
_HEADER = "# The view of this results folder saved by `pus6 view` (Save view): read by every tab and export.\n"


@dataclasses.dataclass(frozen=True)
class ViewState:
    """A saved view; None (or empty) where nothing was saved.

    Attributes
    ----------
    time : float or None
        The time shown (s).
    exaggeration : float or None
        ``k`` of the exaggerated platform (-).
    charts : tuple of str
        The signal of each chart, in order.
    window : str or None
        The charts' time window (a choice of :data:`viewer.panels.WINDOWS`).
    camera_position, camera_look_at : tuple of float or None
        The camera and the point it looks at (m, world frame).
    bookmarks : tuple of (str, float)
        Named times (s), in time order.
    """

    time: float | None = None
    exaggeration: float | None = None
    charts: tuple[str, ...] = ()
    window: str | None = None
    camera_position: tuple[float, float, float] | None = None
    camera_look_at: tuple[float, float, float] | None = None
    bookmarks: tuple[tuple[str, float], ...] = ()


def _number(path: Path, key: str, value: Any, positive: bool = False) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (positive and value <= 0):
        kind = "a positive number" if positive else "a number"
        raise ViewerError(f"{path}: {key} must be {kind}, got {value!r}")
    return float(value)


def _point(path: Path, key: str, value: Any) -> tuple[float, float, float] | None:
    if value is None:
        return None
    if not isinstance(value, list) or len(value) != 3:
        raise ViewerError(f"{path}: {key} must be a list of three numbers (m), got {value!r}")
    x, y, z = (_number(path, key, v) for v in value)
    return x, y, z


def read_view(folder: str | Path) -> ViewState:
    """The view saved in ``folder`` (an empty :class:`ViewState` when there is no ``view.toml``).

    Raises
    ------
    ViewerError
        If the file cannot be read or a value is malformed (the message names the file and the key).
    """
    path = Path(folder) / VIEW_FILE
    if not path.is_file():
        return ViewState()
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ViewerError(f"{path}: cannot read the saved view: {exc}") from None
    view = data.get("view", {})
    time = view.get("time_s")
    k = view.get("exaggeration")
    charts = view.get("charts", [])
    if not isinstance(charts, list) or not all(isinstance(c, str) for c in charts):
        raise ViewerError(f"{path}: [view] charts must be a list of signal names, got {charts!r}")
    bookmarks = []
    for k_mark, mark in enumerate(data.get("bookmark", [])):
        where = f"[[bookmark]] {k_mark + 1}"
        name = mark.get("name", "")
        if not isinstance(name, str):
            raise ViewerError(f"{path}: {where} name must be text, got {name!r}")
        bookmarks.append((name, _number(path, f"{where} time_s", mark.get("time_s"))))
    window = view.get("window")
    return ViewState(
        time=None if time is None else _number(path, "[view] time_s", time),
        exaggeration=None if k is None else _number(path, "[view] exaggeration", k, positive=True),
        charts=tuple(charts),
        window=window if isinstance(window, str) else None,
        camera_position=_point(path, "[view] camera_position_m", view.get("camera_position_m")),
        camera_look_at=_point(path, "[view] camera_look_at_m", view.get("camera_look_at_m")),
        bookmarks=tuple(sorted(bookmarks, key=lambda mark: mark[1])),
    )


def write_view(folder: str | Path, state: ViewState) -> Path:
    """Write ``state`` to ``folder / view.toml`` (replacing it whole, by a renamed temporary file)."""
    view: dict[str, Any] = {}
    if state.time is not None:
        view["time_s"] = float(state.time)
    if state.exaggeration is not None:
        view["exaggeration"] = float(state.exaggeration)
    if state.charts:
        view["charts"] = list(state.charts)
    if state.window is not None:
        view["window"] = state.window
    for key, point in (("camera_position_m", state.camera_position), ("camera_look_at_m", state.camera_look_at)):
        if point is not None:
            view[key] = [float(v) for v in point]
    data: dict[str, Any] = {"view": view}
    if state.bookmarks:
        data["bookmark"] = [{"name": name, "time_s": float(t)} for name, t in state.bookmarks]
    path = Path(folder) / VIEW_FILE
    partial = path.with_name(f".{VIEW_FILE}.partial")
    try:
        partial.write_text(_HEADER + tomli_w.dumps(data), encoding="utf-8")
        partial.replace(path)
    except OSError as exc:
        raise ViewerError(f"cannot save the view to {path}: {exc}") from None
    return path
