"""Output folders of the ``pus6`` commands: checked before the work, never overwritten silently.

:func:`exclusive_folder` holds the folder the user named (``--out``) for a command, from before
its long computation to its end: it refuses a path that is a file or a folder that cannot be created or written,
and a folder that already holds files of the same command unless ``overwrite`` is given, in
which case it deletes those files first (so that no stale figure survives beside new
results). :func:`new_default_folder` creates a fresh, unique folder for a run without
``--out``. Both raise :class:`~pus6.errors.InputError` with a one-line message naming the
folder.

"Files of the command" are the names matching the command's glob patterns (for ``pus6 run``
:data:`pus6.results.RESULT_FILES`); files of other names in the folder (and its lock file
``.pus6.lock``) are left alone. The folder's lock (:mod:`pus6.results.folder_lock`) is taken
before anything is deleted and held for the whole command. :func:`replace_atomically` writes one file complete or not at all,
and names the file and the free space of its file system when writing fails.
"""

from __future__ import annotations

import contextlib
import datetime
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from ..errors import InputError, OutputWriteError
from .folder_lock import locked_folder

__all__ = ["exclusive_folder", "new_default_folder", "matching_files", "remove_if_empty",
           "replace_atomically", "write_failure"]


def replace_atomically(path: Path, write: Callable[[Path], object]) -> None:
    """Call ``write(temporary)`` for a temporary file beside ``path``, then rename it to ``path``.

    A write that fails or is interrupted (Ctrl+C) leaves ``path`` as it was, or absent, and no
    temporary file: a reader never sees a file half written. An OSError is raised as the
    :class:`~pus6.errors.OutputWriteError` of :func:`write_failure` (naming ``path`` and the free space).
    """
    temporary = path.with_name(f".{path.name}.partial-{os.getpid()}")
    try:
        try:
            write(temporary)
            os.replace(temporary, path)
        except OSError as exc:  # named while the partial file still takes its space
            raise write_failure(path, exc) from exc
    finally:
        temporary.unlink(missing_ok=True)


def write_failure(path: Path, exc: OSError) -> OutputWriteError:
    """The error to raise when writing ``path`` failed with ``exc``: one line naming the file, the
    reason and the free space of its file system (``exc`` itself if it is one already)."""
    if isinstance(exc, OutputWriteError):
        return exc
    try:
        usage = shutil.disk_usage(path.parent)
        space = f"{_amount(usage.free)} free of {_amount(usage.total)} on its file system"
    except OSError:
        space = "free space unknown"
    error = OutputWriteError(f"cannot write {path}: {_reason(exc)} ({space})")
    error.errno = exc.errno
    return error


def _amount(size: int) -> str:
    """A size in bytes as text: ``512 bytes``, ``1.9 MB``, ``12.3 GB``."""
    for scale, unit in ((1e12, "TB"), (1e9, "GB"), (1e6, "MB"), (1e3, "kB")):
        if size >= scale:
            return f"{size / scale:.1f} {unit}"
    return f"{size} bytes"


def matching_files(folder: Path, patterns: Sequence[str]) -> list[Path]:
    """The files of ``folder`` (not its subfolders) whose names match a glob pattern, sorted."""
    found = {path for pattern in patterns for path in folder.glob(pattern) if path.is_file()}
    return sorted(found)


def _reason(exc: OSError) -> str:
    return exc.strerror.lower() if exc.strerror else str(exc)


def _check_writable(folder: Path) -> None:
    """Create and delete a probe file in ``folder`` (the only test that also holds for root
    on a read-only file system)."""
    try:
        with tempfile.TemporaryFile(dir=folder, prefix=".pus6-probe-"):
            pass
    except OSError as exc:
        raise InputError(f"output folder {folder} is not writable: {_reason(exc)}") from None


@contextlib.contextmanager
def exclusive_folder(
    folder: str | Path, patterns: Sequence[str], command: str, overwrite: bool = False, created: bool = False
) -> Iterator[Path]:
    """Check (and create) an output folder and hold its lock for the ``with`` block.

    The folder is created and checked, then locked (:func:`pus6.results.folder_lock.locked_folder`),
    and only then are its old results refused or deleted: a second command into a folder being
    written fails at once and deletes nothing. When the block ends the lock is removed and a
    folder created for the command that is left empty is removed too.

    Parameters
    ----------
    folder : str or pathlib.Path
        The folder the user named (or a new default folder, with ``created``).
    patterns : sequence of str
        Glob patterns of the files the command writes.
    command : str
        The command, e.g. ``"pus6 run"`` (named to a second writer).
    overwrite : bool
        Delete the matching files already in the folder instead of refusing it.
    created : bool
        The caller created the folder for this command (:func:`new_default_folder`).

    Yields
    ------
    pathlib.Path
        The folder, locked, existing, writable and without old results.

    Raises
    ------
    InputError
        If ``folder`` is an existing file, cannot be created or written, already holds matching
        files and ``overwrite`` is False, or another process holds it.
    """
    folder = Path(folder)
    created = _create(folder) or created
    try:
        _check_writable(folder)
        with locked_folder(folder, command):
            _clear(folder, patterns, overwrite)
            yield folder
    finally:
        if created:
            remove_if_empty(folder)


def _create(folder: Path) -> bool:
    """Create ``folder`` unless it exists; whether this did. InputError for a file or a failure."""
    if folder.exists() and not folder.is_dir():
        raise InputError(f"output folder {folder} is an existing file, not a folder; choose another --out")
    if folder.exists():
        return False
    try:
        folder.mkdir(parents=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder {folder}: {_reason(exc)}") from None
    return True


def _clear(folder: Path, patterns: Sequence[str], overwrite: bool) -> None:
    """Refuse ``folder`` if it holds files matching ``patterns`` (unless ``overwrite``: delete them)."""
    old = matching_files(folder, patterns)
    if old and not overwrite:
        shown = ", ".join(path.name for path in old[:4]) + (f" and {len(old) - 4} more" if len(old) > 4 else "")
        raise InputError(
            f"output folder {folder} already holds results ({shown}); pass --overwrite to replace them, "
            "or choose another --out"
        )
    for path in old:
        try:
            path.unlink()
        except OSError as exc:
            raise InputError(f"cannot remove the old result {path}: {_reason(exc)}") from None


def new_default_folder(parent: str | Path, stem: str, now: datetime.datetime | None = None) -> Path:
    """Create and return a new folder ``parent/<stem>-<date>-<time>``, unique even for runs
    started in the same second: ``-2``, ``-3``, ... is appended to a name already taken (the
    folder is created atomically, so two processes never get the same one).

    Parameters
    ----------
    parent : str or pathlib.Path
        Folder to create it in (created if needed), e.g. ``results``.
    stem : str
        Start of the name, e.g. ``"paper-case1-digital-ade-nftsm"``.
    now : datetime.datetime, optional
        The time stamp; default the current local time.

    Raises
    ------
    InputError
        If the folder cannot be created.
    """
    parent = Path(parent)
    base = f"{stem}-{(now or datetime.datetime.now()):%Y%m%d-%H%M%S}"
    try:
        parent.mkdir(parents=True, exist_ok=True)
        for count in range(1, 10_000):
            folder = parent / (base if count == 1 else f"{base}-{count}")
            try:
                folder.mkdir()
            except FileExistsError:
                continue
            return folder
    except OSError as exc:
        raise InputError(f"cannot create a results folder in {parent}: {_reason(exc)}") from None
    raise InputError(f"cannot create a results folder in {parent}: every name {base}-N is taken")


def remove_if_empty(folder: Path) -> None:
    """Remove ``folder`` if it is empty (a folder created for results that never came)."""
    try:
        os.rmdir(folder)
    except OSError:
        pass
