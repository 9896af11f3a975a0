"""One writer per output folder: a lock file taken before the work and removed after it.

:func:`locked_folder` creates ``<folder>/.pus6.lock`` with ``O_CREAT | O_EXCL`` (so exactly one
process can create it) holding JSON: the ``pid``, ``host`` and ``command`` of the writer and
when it ``started`` (ISO 8601, local time), with the process's start time in clock ticks since
boot (``process_start``, Linux) so that a pid reused by another process is told apart. A second
command into the folder fails at once with an :class:`~pus6.errors.InputError` naming the
writer, before it simulates or deletes anything.

A lock whose process no longer runs on this host (or an unreadable lock file older than
:data:`STALE_AFTER`) is stale: it is reported as a :class:`~pus6.errors.StaleLockWarning` and
replaced. Breaking it is race-free: the breaker holds an OS lock (``flock``) on the stale file,
checks that the folder still has that very file, removes it and creates its own with
``O_EXCL``; of several processes breaking the same stale lock one wins, the others find its
live lock. A lock of another host cannot be checked and is never broken (the message says
which file to delete if that run is gone). The lock is removed when the block ends, also on
an exception or Ctrl+C.
"""

from __future__ import annotations

import contextlib
import datetime
import json
import os
import socket
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..errors import InputError, StaleLockWarning

try:
    import fcntl
except ImportError:  # not POSIX: stale locks are reported, not broken
    fcntl = None

__all__ = ["LOCK_FILE", "STALE_AFTER", "locked_folder"]

#: Name of the lock file inside a locked folder.
LOCK_FILE = ".pus6.lock"
#: Age (s) after which an unreadable lock file counts as stale (a fresh one may be half written).
STALE_AFTER = 5.0
#: Attempts at creating the lock when it is being broken by another process at the same moment.
_ATTEMPTS = 20


@contextlib.contextmanager
def locked_folder(folder: Path, command: str) -> Iterator[Path]:
    """Hold the lock of ``folder`` (an existing folder) for the ``with`` block.

    Parameters
    ----------
    folder : pathlib.Path
        The output folder.
    command : str
        What writes it, e.g. ``"pus6 run"`` (shown to a second writer).

    Yields
    ------
    pathlib.Path
        The folder.

    Raises
    ------
    InputError
        If a live process (or one on another host) holds the folder, or the lock cannot be created.
    """
    folder = Path(folder)
    path = folder / LOCK_FILE
    mine = _lock_record(command)
    for _ in range(_ATTEMPTS):
        inode = _create(path, mine)
        if inode is not None:
            break
        held, content = _read(path)
        if content is None:  # removed in the meantime: try again
            continue
        reason = _stale_reason(path, held)
        if reason is None:
            raise InputError(_held_message(folder, path, held))
        if _break(path, content):
            warnings.warn(f"output folder {folder}: replaced a stale lock ({reason})", StaleLockWarning, stacklevel=3)
        else:  # another process is breaking it at this moment: look again
            time.sleep(0.01)
    else:
        raise InputError(f"output folder {folder}: cannot take its lock {path}: other processes keep replacing it")
    try:
        yield folder
    finally:
        _release(path, inode)


def _lock_record(command: str) -> bytes:
    """The JSON content of this process's lock."""
    record = {
        "pid": os.getpid(),
        "host": socket.gethostname(),
        "command": command,
        "started": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "process_start": _process_start(os.getpid()),
    }
    return (json.dumps(record) + "\n").encode()


def _create(path: Path, content: bytes) -> int | None:
    """Create the lock file with ``content``; its inode, or None if a lock file exists."""
    try:
        descriptor = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        return None
    except OSError as exc:
        raise InputError(f"cannot create the lock file {path}: {exc.strerror or exc}") from None
    try:
        os.write(descriptor, content)
        return os.fstat(descriptor).st_ino
    finally:
        os.close(descriptor)


def _read(path: Path) -> tuple[dict[str, Any] | None, bytes | None]:
    """The lock's record (None if unreadable) and raw content (None if the file is gone)."""
    try:
        content = path.read_bytes()
    except FileNotFoundError:
        return None, None
    except OSError:
        return None, b""
    try:
        record = json.loads(content)
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None, content
    if not (isinstance(record, dict) and isinstance(record.get("pid"), int) and isinstance(record.get("host"), str)):
        return None, content
    return record, content


def _stale_reason(path: Path, held: dict[str, Any] | None) -> str | None:
    """Why the lock is stale, or None if its writer may still run."""
    if held is None:
        try:
            age = time.time() - path.stat().st_mtime
        except FileNotFoundError:
            return "it was removed"
        return f"{path} is unreadable and {age:.0f} s old" if age > STALE_AFTER else None
    if held["host"] != socket.gethostname() or os.name != "posix":
        return None  # another host's process (or no way to ask): cannot tell, so never broken
    pid = held["pid"]
    try:
        os.kill(pid, 0)  # signal 0: only asks whether the process exists
    except ProcessLookupError:
        return f"{_writer(held)} no longer runs"
    except PermissionError:
        pass  # it runs, as another user
    recorded = held.get("process_start")
    if recorded is not None and _process_start(pid) not in (None, recorded):
        return f"{_writer(held)} no longer runs (its pid now belongs to another process)"
    return None


def _process_start(pid: int) -> int | None:
    """Start time of process ``pid`` in clock ticks since boot (Linux ``/proc``); None elsewhere."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return int(fields[19])  # field 22 of proc(5), counted after "pid (comm)"
    except (OSError, IndexError, ValueError):
        return None


def _break(path: Path, stale: bytes) -> bool:
    """Remove the stale lock file if it is still the one read (``stale``); whether this did."""
    if fcntl is None:
        raise InputError(f"{path} is a stale lock; delete it to write into its folder")
    try:
        descriptor = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return False
    try:
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False  # another process is breaking it
        try:
            same = os.stat(path).st_ino == os.fstat(descriptor).st_ino
        except FileNotFoundError:
            return False
        if not same or _read_all(descriptor) != stale:
            return False
        os.unlink(path)
        return True
    finally:
        os.close(descriptor)


def _read_all(descriptor: int) -> bytes:
    """The whole content of an open file."""
    chunks = []
    while chunk := os.read(descriptor, 65536):
        chunks.append(chunk)
    return b"".join(chunks)


def _release(path: Path, inode: int) -> None:
    """Remove this process's lock file (not one that replaced it)."""
    with contextlib.suppress(OSError):
        if os.stat(path).st_ino == inode:
            os.unlink(path)


def _writer(held: dict[str, Any]) -> str:
    """``\\`pus6 run\\` (pid 1234 on host h, since 19:01:02)``."""
    started = str(held.get("started", "?"))
    with contextlib.suppress(ValueError):
        started = datetime.datetime.fromisoformat(started).strftime("%H:%M:%S")
    return f"`{held.get('command', 'a pus6 command')}` (pid {held['pid']} on host {held['host']}, since {started})"


def _held_message(folder: Path, path: Path, held: dict[str, Any] | None) -> str:
    """The one-line refusal for a folder locked by another writer."""
    if held is None:
        return f"output folder {folder} is being locked by another process right now ({path}); try again"
    message = (
        f"output folder {folder} is being written by {_writer(held)}; wait for it to finish or choose another --out"
    )
    if held["host"] != socket.gethostname():
        message += f" (if that run is gone, delete {path})"
    return message
