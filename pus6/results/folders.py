"""Output folders of the ``pus6`` commands: checked before the work, never overwritten silently.

:func:`prepare_folder` is called before a long computation with the folder the user named
(``--out``): it refuses a path that is a file or a folder that cannot be created or written,
and a folder that already holds files of the same command unless ``overwrite`` is given, in
which case it deletes those files first (so that no stale figure survives beside new
results). :func:`new_default_folder` creates a fresh, unique folder for a run without
``--out``. Both raise :class:`~pus6.errors.InputError` with a one-line message naming the
folder.

"Files of the command" are the names matching the command's glob patterns (for ``pus6 run``
:data:`pus6.results.RESULT_FILES`); files of other names in the folder are left alone.
"""

from __future__ import annotations

import contextlib
import datetime
import os
import tempfile
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from ..errors import InputError

__all__ = ["prepare_folder", "new_default_folder", "matching_files", "remove_if_empty", "removed_on_failure",
           "replace_atomically"]


def replace_atomically(path: Path, write: Callable[[Path], object]) -> None:
    """Call ``write(temporary)`` for a temporary file beside ``path``, then rename it to ``path``.

    A write that fails or is interrupted (Ctrl+C) leaves ``path`` as it was, or absent, and no
    temporary file: a reader never sees a file half written.
    """
    temporary = path.with_name(f".{path.name}.partial-{os.getpid()}")
    try:
        write(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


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


def prepare_folder(folder: str | Path, patterns: Sequence[str], overwrite: bool = False) -> tuple[Path, bool]:
    """Check (and create) an output folder before writing results into it.

    Parameters
    ----------
    folder : str or pathlib.Path
        The folder the user named.
    patterns : sequence of str
        Glob patterns of the files the command writes (e.g. ``"*.png"``).
    overwrite : bool
        Delete the matching files already in the folder instead of refusing it.

    Returns
    -------
    folder : pathlib.Path
        The folder, which now exists and is writable.
    created : bool
        Whether this call created it (see :func:`remove_if_empty`).

    Raises
    ------
    InputError
        If ``folder`` is an existing file, cannot be created or written, or already holds
        matching files and ``overwrite`` is False.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise InputError(f"output folder {folder} is an existing file, not a folder; choose another --out")
    created = not folder.exists()
    if created:
        try:
            folder.mkdir(parents=True)
        except OSError as exc:
            raise InputError(f"cannot create the output folder {folder}: {_reason(exc)}") from None
    _check_writable(folder)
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
    return folder, created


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


@contextlib.contextmanager
def removed_on_failure(folder: Path, created: bool) -> Iterator[Path]:
    """Remove ``folder`` again if the block fails (or is interrupted) and left it empty.

    Parameters
    ----------
    folder : Path
        The results folder prepared for the block.
    created : bool
        Whether the command created it (a folder that existed before is never removed).
    """
    try:
        yield folder
    except BaseException:
        if created:
            remove_if_empty(folder)
        raise
