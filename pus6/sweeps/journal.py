"""The journal of a sweep, ``rows.jsonl``: one JSON object per finished run, on disk at once.

:meth:`Journal.append` writes a row as one line, flushed and synced to disk (``fsync``)
before it returns, so killing the sweep loses no row that was appended. :meth:`Journal.read`
reads the rows back and checks every line: a line that is not UTF-8 JSON, or an object the
caller's check refuses (a field of the wrong type), is a :class:`BadLine` with its 1-based
number and the reason, skipped (its point counts as not run) and reported, never an
exception. A last line without its newline is what a kill in the middle of a write leaves:
it is reported as cut short and the next :meth:`Journal.append` cuts it off first, so that
the new row starts a line of its own.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["JOURNAL", "BadLine", "Journal"]

#: File name of the journal in a sweep's folder.
JOURNAL = "rows.jsonl"
#: How much of a bad line a report quotes (characters).
_QUOTED = 60


@dataclasses.dataclass(frozen=True)
class BadLine:
    """A journal line that is not a row: its 1-based ``number`` and the ``reason``."""

    number: int
    reason: str

    def __str__(self) -> str:
        return f"{JOURNAL} line {self.number}: {self.reason}"


def _quoted(line: bytes) -> str:
    text = line.decode("utf-8", errors="replace")
    return repr(text if len(text) <= _QUOTED else text[:_QUOTED] + "...")


class Journal:
    """The journal file of a sweep's folder.

    Parameters
    ----------
    path : pathlib.Path
        The ``rows.jsonl`` file (need not exist yet).
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._complete_bytes: int | None = None  # length of the complete lines, when the last one is cut short

    def read(self, check: Callable[[dict[str, Any]], str | None]) -> tuple[list[dict[str, Any]], list[BadLine]]:
        """The rows of the journal in file order and its bad lines (module docstring).

        Parameters
        ----------
        check : callable
            Called with each JSON object; returns why it is not a row, or None for a row.

        Returns
        -------
        rows : list of dict
        bad : list of BadLine
        """
        if not self.path.is_file():
            return [], []
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        rows, bad = [], []
        for number, line in enumerate(lines, start=1):
            if not line.strip():
                continue
            if number == len(lines):  # no newline after it: a write cut short by a kill
                self._complete_bytes = len(data) - len(line)
                bad.append(BadLine(number, f"cut short ({_quoted(line)}): the write of a row was interrupted"))
                continue
            try:
                row = json.loads(line)
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                bad.append(BadLine(number, f"not a JSON object ({_quoted(line)}: {exc})"))
                continue
            problem = check(row) if isinstance(row, dict) else f"a JSON {type(row).__name__}, not an object"
            if problem is None:
                rows.append(row)
            else:
                bad.append(BadLine(number, problem))
        return rows, bad

    def append(self, row: dict[str, Any]) -> None:
        """Append ``row`` as one line and sync it to disk (a cut-short last line read before is cut off first)."""
        if self._complete_bytes is not None:
            os.truncate(self.path, self._complete_bytes)
            self._complete_bytes = None
        with open(self.path, "a") as journal:
            journal.write(json.dumps(row) + "\n")
            journal.flush()
            os.fsync(journal.fileno())
