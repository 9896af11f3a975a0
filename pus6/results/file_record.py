"""Result folders written complete or not at all, with a record of their files checked on reading.

Inside ``with complete_or_nothing(folder, "metrics.json") as writes:`` every file is written
through :class:`FolderWrites` (a temporary file renamed into place,
:func:`pus6.results.folders.replace_atomically`) and described in a record: its size in
``bytes``, its ``sha256`` and, for a table, its ``rows``. The block ends with
:meth:`FolderWrites.finish`, which writes the JSON record file last, with ``"files"`` (name
to description) and ``"complete": true`` beside its own content. Until then the folder has no
record file (an old one is removed first), so it never claims a completeness it does not
have. If anything fails (a full disk: the error names the file and the free space), the files
of the block are removed; if one cannot be, the record file says ``"complete": false`` with
the ``"write_error"``.

:func:`record_problem` checks a folder against its record (every file present, with its size,
rows and SHA-256) and returns what does not match as one line naming the file.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .folders import replace_atomically, write_failure

__all__ = ["RECORD_KEYS", "FolderWrites", "complete_or_nothing", "has_file_record", "json_ready", "record_problem"]

#: Keys the record adds to a record file's own content.
RECORD_KEYS = ("files", "complete", "write_error")
_CHUNK = 1 << 20


class FolderWrites:
    """The files one :func:`complete_or_nothing` block writes into a folder, and their record.

    Parameters
    ----------
    folder : pathlib.Path
        The existing folder.
    """

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        #: Name to ``{"bytes", "sha256"[, "rows"]}`` of each file written and recorded.
        self.files: dict[str, dict[str, Any]] = {}
        self._names: set[str] = set()

    def write(self, name: str, write: Callable[[Path], object], rows: int | None = None) -> Path:
        """Write ``folder / name`` by ``write(partial)`` on a temporary file renamed into place,
        and record it (with ``rows``, the number of table rows, if given)."""
        path = self.folder / name
        self._names.add(name)
        replace_atomically(path, write)
        self.add(name, rows)
        return path

    def write_bytes(self, name: str, content: bytes) -> Path:
        """:meth:`write` of a file holding ``content``."""
        return self.write(name, lambda partial: partial.write_bytes(content))

    def expect(self, names: Iterable[str]) -> None:
        """Files other code writes into the folder during the block (a helper process): removed
        with the others if the block fails; record them with :meth:`add` once written."""
        self._names.update(names)

    def add(self, name: str, rows: int | None = None) -> None:
        """Record ``folder / name``, written completely (renamed into place) by other code."""
        self._names.add(name)
        path = self.folder / name
        try:
            sha256, _ = _digest(path, count_lines=False)
            entry: dict[str, Any] = {"bytes": path.stat().st_size, "sha256": sha256}
        except OSError as exc:
            raise write_failure(path, exc) from exc
        self.files[name] = entry if rows is None else {**entry, "rows": rows}

    def finish(self, name: str, content: Mapping[str, Any]) -> Path:
        """Write the record file ``name`` last: JSON of ``content`` (NaN and infinite values as
        ``null``) with ``"files"`` and ``"complete": true``."""
        record = {**json_ready(content), "files": dict(sorted(self.files.items())), "complete": True}
        text = json.dumps(record, indent=2, allow_nan=False) + "\n"
        return self.write(name, lambda partial: partial.write_text(text, encoding="utf-8"))

    def undo(self, record: str, error: BaseException) -> None:
        """Remove every file of the block; if one cannot be, mark the folder incomplete in ``record``."""
        kept = []
        for name in sorted(self._names):
            try:
                (self.folder / name).unlink(missing_ok=True)
            except OSError:
                kept.append(name)
        if kept:
            marker = {"complete": False, "write_error": f"{error} (left behind: {', '.join(kept)})"}
            with contextlib.suppress(OSError):
                replace_atomically(self.folder / record, lambda partial: partial.write_text(json.dumps(marker) + "\n"))


@contextlib.contextmanager
def complete_or_nothing(folder: Path, record: str) -> Iterator[FolderWrites]:
    """Write files into ``folder`` complete or not at all (see the module docstring).

    Parameters
    ----------
    folder : pathlib.Path
        The existing folder.
    record : str
        Name of the record file the block writes last with :meth:`FolderWrites.finish`.

    Yields
    ------
    FolderWrites
    """
    (folder / record).unlink(missing_ok=True)  # the folder claims nothing while it is written
    writes = FolderWrites(folder)
    try:
        yield writes
    except BaseException as exc:  # also Ctrl+C: nothing half written stays behind
        writes.undo(record, exc)
        raise


def has_file_record(record: Mapping[str, Any]) -> bool:
    """Whether a record file's content holds the record of the files (written since pus6 keeps one)."""
    return isinstance(record.get("files"), Mapping)


def record_problem(folder: Path, record_name: str, record: Mapping[str, Any]) -> str:
    """Why ``folder`` does not match its record file's content ``record``, in one line naming the
    file; ``""`` when every file is there with its size, rows and SHA-256.

    A record marked ``"complete": false``, or one without ``"files"`` (:func:`has_file_record`),
    is a problem too.
    """
    where = folder / record_name
    if record.get("complete") is False:
        return f"{where} says the folder is incomplete: {record.get('write_error', 'writing it failed')}"
    if not has_file_record(record):
        return f"{where} has no record of the files (written before pus6 kept one): they cannot be verified"
    for name, entry in record["files"].items():
        path = folder / name
        if not path.is_file():
            return f"{path} is missing, {record_name} lists it"
        # The rows of a CSV table first: the reason for a file cut at a row boundary (a Parquet
        # table's rows are in its metadata, covered by its size and hash).
        counted = "rows" in entry and path.suffix == ".csv"
        sha256, lines = _digest(path, count_lines=counted)
        if counted and lines - 1 != entry["rows"]:  # one newline per row and one after the header
            return f"{path} has {lines - 1} rows, {record_name} says {entry['rows']}"
        size = path.stat().st_size
        if size != entry.get("bytes"):
            return f"{path} has {size} bytes, {record_name} says {entry.get('bytes')}"
        if sha256 != entry.get("sha256"):
            return f"{path} does not match its SHA-256 in {record_name}"
    return ""


def json_ready(value: Any) -> Any:
    """``value`` with NaN and infinite floats replaced by None (strict JSON has neither)."""
    if isinstance(value, float):
        return value if np.isfinite(value) else None
    if isinstance(value, Mapping):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    return value


def _digest(path: Path, count_lines: bool) -> tuple[str, int]:
    """SHA-256 (hex) of a file and, if asked, its number of newline characters (else 0)."""
    sha256, lines = hashlib.sha256(), 0
    with path.open("rb") as handle:
        while chunk := handle.read(_CHUNK):
            sha256.update(chunk)
            if count_lines:
                lines += chunk.count(b"\n")
    return sha256.hexdigest(), lines

