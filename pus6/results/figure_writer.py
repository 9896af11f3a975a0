"""Writing several figures at once, every other one in a forked helper process.

matplotlib draws a figure in one thread, and the time goes to its artists (ticks, labels,
lines), not to the data: the four closed-loop figures of a run take longer than simulating it.
:func:`figure_helper` therefore draws every other figure in a child process forked for the
purpose while this process draws the rest, so the two cores of a small machine share
the work. The child inherits the run's arrays (no copying), draws and writes its PNG files,
and ends; if it fails in any way (an exception, a signal, a crash), this process draws its
figures itself afterwards (again, if it had written some), so the files are complete and a
genuine error is raised here with its own traceback.

The helper is used where forking is safe and useful: on Linux, with at least two figures and
two CPUs, and when this process runs no other Python thread (a fork copies only the calling
thread, so a thread holding a lock at that moment could leave the child waiting on it; a
notebook, a viewer or a Dask worker has threads, and there the figures are drawn here, one
after the other). ``PUS6_FIGURE_PROCESSES=1`` turns the helper off.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

from matplotlib.figure import Figure

from .plots import save_figure

__all__ = ["figure_helper", "write_figure", "FigureSource", "helper_allowed"]

#: A figure, or a function of no arguments that draws it (called where it is written).
FigureSource = Figure | Callable[[], Figure]


def helper_allowed() -> bool:
    """Whether :func:`figure_helper` may fork its helper (see the module docstring)."""
    return (
        sys.platform.startswith("linux")
        and (os.cpu_count() or 1) > 1
        and threading.active_count() == 1
        and os.environ.get("PUS6_FIGURE_PROCESSES", "") != "1"
    )


@contextlib.contextmanager
def figure_helper(folder: str | Path, figures: Mapping[str, FigureSource], parallel: bool = True) -> Iterator[list[str]]:
    """Fork the helper for every other figure (the first, third, ...); the body writes the rest.

    On entry the helper starts (where :func:`helper_allowed`; enter before starting threads);
    the ``with`` body receives the names left to this process and writes them
    (:func:`write_figure`), doing anything else meanwhile. On exit the helper is waited for, and
    if it failed, its figures are drawn here. If the body raises, the helper is still waited for.

    Parameters
    ----------
    folder : str or pathlib.Path
        Existing folder; figure ``name`` goes to ``folder / name`` (PNG).
    figures : mapping of str to Figure or callable
        By file name; a callable is called (in the process that writes the figure) to draw it.
        The helper takes the first, third, ... figure: order them so that costly and cheap
        ones alternate between the two halves (this process has the body's work too).
    parallel : bool
        False: no helper, the body gets every name.

    Yields
    ------
    list of str
        The names this process writes.
    """
    folder = Path(folder)
    names = list(figures)
    split = parallel and len(names) > 1 and helper_allowed()
    theirs, mine = (names[0::2], names[1::2]) if split else ([], names)
    child = _fork_writer(folder, figures, theirs) if theirs else None
    try:
        yield mine
    finally:  # never leave the helper behind, whatever happened in the body
        helped = child is not None and _succeeded(child)
    if not helped:  # no helper, or it failed: draw its figures here (raising any error)
        for name in theirs:
            write_figure(folder, name, figures[name])


def write_figure(folder: str | Path, name: str, source: FigureSource) -> Path:
    """Draw ``source`` (a Figure, or a callable that returns one) and write it to ``folder / name``."""
    return save_figure(source if isinstance(source, Figure) else source(), Path(folder) / name)


def _fork_writer(folder: Path, figures: Mapping[str, FigureSource], names: list[str]) -> int | None:
    """Fork a child that writes ``names`` and exits 0 (1 on any error); its pid, None if the
    fork fails."""
    with warnings.catch_warnings():  # Python >= 3.12 warns about forking beside native threads
        warnings.filterwarnings("ignore", message=r".*fork\(\).*", category=DeprecationWarning)
        try:
            pid = os.fork()
        except OSError:
            return None
    if pid:
        return pid
    status = 1
    try:  # the child: finish the files whatever the terminal sends; this process decides on stopping
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        for name in names:
            write_figure(folder, name, figures[name])
        status = 0
    except BaseException:  # noqa: BLE001 - reported by the parent, which draws these figures again
        pass
    finally:
        os._exit(status)  # no atexit handlers, no flushing of the parent's buffers


def _succeeded(pid: int) -> bool:
    """Wait for the helper; whether it wrote all its figures."""
    try:
        _, status = os.waitpid(pid, 0)
    except ChildProcessError:  # reaped elsewhere: its files cannot be trusted
        return False
    return os.waitstatus_to_exitcode(status) == 0
