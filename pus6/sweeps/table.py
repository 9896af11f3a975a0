"""The results table of a sweep: one row per run, kept safe while the sweep runs.

Files in the sweep's folder:

``rows.jsonl``
    The journal (:mod:`pus6.sweeps.journal`): one JSON object per finished run, appended and
    synced to disk as soon as the run's row arrives. Killing the sweep loses no finished run.
    Read back (``--resume``), every line is checked (:func:`row_problem`: the fields the
    readers use, with their types); a bad line is reported with its number and skipped. When
    two lines hold the same point (a point rerun after an ``error`` row), the later one counts.
``results.parquet``, ``results.csv``
    The table built from the journal, rewritten (atomically: a temporary file renamed) as
    rows arrive, at most every :data:`REWRITE_INTERVAL` seconds (and at most
    :data:`REWRITE_SHARE` of the time: a large table that takes long to write is rewritten less
    often), and at the end.
``table-stale`` (:data:`STALE`)
    Present while the table lacks rows of the journal: written before the first row is
    appended after a rewrite, removed when the table has been rewritten. A rewrite that fails
    (a full disk) leaves it, and raises :class:`~pus6.errors.OutputWriteError` naming the file and the free
    space; the journal keeps every row and ``--resume`` rewrites the table.

Columns (:func:`columns`): one per axis, named by its dotted key; then ``point`` (number in
the sweep's expansion order), ``point_hash`` (:func:`pus6.sweeps.points.point_hash`),
``status`` (:data:`STATUSES`), ``stop_reason``, ``point_wall_time_s`` (s: reading the
scenario, simulating and computing the metrics on the worker), ``worker`` (the dask worker's
address) and ``seed`` (:func:`pus6.sweeps.points.scenario_seed`); then one per metric, named
as in ``metrics.json`` (:func:`pus6.results.run_metrics`). Metrics that are lists
(per axis, per actuator) stay lists: list columns in Parquet, JSON arrays in the CSV. A
missing value (no metrics for an invalid point, a metric without a value) is null in
Parquet and an empty cell in the CSV.
"""

from __future__ import annotations

import csv
import functools
import json
import math
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import OutputWriteError
from ..results.folders import replace_atomically, write_failure
from .journal import JOURNAL, BadLine, Journal
from .spec import FIXED_COLUMNS

__all__ = ["ResultsTable", "make_row", "columns", "row_problem", "read_table", "STATUSES", "JOURNAL", "PARQUET",
           "CSV", "STALE", "TABLE_FILES"]

PARQUET = "results.parquet"
CSV = "results.csv"
#: Marker file: present while the table files lack rows of the journal (module docstring).
STALE = "table-stale"
#: Files of the table (what ``--overwrite`` replaces).
TABLE_FILES = (JOURNAL, PARQUET, CSV, STALE)
#: ``status`` values: a stable run, a run that stopped early (diverged, singular, ...), a
#: point whose scenario is rejected, a run that raised or whose worker died.
STATUSES = ("ok", "unstable", "invalid", "error")
#: Shortest wait (s) between two rewrites of the table while the sweep runs (the journal is
#: current at every row; each rewrite writes every row, about 40 ms for 50 rows: once a second
#: took a tenth of the client's CPU in a sweep of short runs, docs/sweeps.md).
REWRITE_INTERVAL = 5.0
#: Largest share of the sweep's time spent rewriting the table while it runs: after a rewrite
#: that took ``t`` seconds the next waits at least ``t / REWRITE_SHARE``.
REWRITE_SHARE = 0.05


def make_row(
    values: Mapping[str, Any],
    point: int,
    point_hash: str,
    status: str,
    stop_reason: str = "",
    wall_time: float | None = None,
    worker: str = "",
    seed: int | None = None,
    metrics: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """One row: the axis values, the fixed columns, then the metrics."""
    if status not in STATUSES:
        raise ValueError(f"unknown status {status!r}; expected one of {STATUSES}")
    row = dict(values)
    row.update(point=point, point_hash=point_hash, status=status, stop_reason=stop_reason,
               point_wall_time_s=wall_time, worker=worker, seed=seed)
    for key, value in (metrics or {}).items():
        row.setdefault(key, value)  # a metric never overwrites an axis or a fixed column
    return row


#: Types of the fixed columns in a row (``bool`` is never taken for a number), and which a row
#: must have (the others may be missing).
_FIXED_TYPES: dict[str, tuple[type, ...]] = {
    "point": (int,), "point_hash": (str,), "status": (str,), "stop_reason": (str, type(None)),
    "point_wall_time_s": (int, float, type(None)), "worker": (str,), "seed": (int, type(None)),
}
_REQUIRED = ("point", "point_hash", "status")


def _type_names(kinds: tuple[type, ...]) -> str:
    return " or ".join("null" if kind is type(None) else kind.__name__ for kind in kinds)


def row_problem(row: Mapping[str, Any], axis_keys: Sequence[str], metrics: Sequence[str] = ()) -> str | None:
    """Why ``row`` (read back from a journal) is not a row of the sweep with ``axis_keys``, or None.

    Checked: ``point``, ``point_hash`` and ``status`` present, every fixed column
    (:data:`FIXED_COLUMNS`) of its type, ``point`` >= 0, ``status`` one of :data:`STATUSES`, a
    value for every axis (not a table), and in an ``ok`` row each of ``metrics`` a number or null.
    """
    for name, kinds in _FIXED_TYPES.items():
        if name not in row:
            if name in _REQUIRED:
                return f"no {name!r} field"
            continue
        value = row[name]
        if isinstance(value, bool) or not isinstance(value, kinds):
            return f"{name!r} is {value!r}, expected {_type_names(kinds)}"
    if row["point"] < 0 or not row["point_hash"]:
        return f"'point' {row['point']!r} or 'point_hash' {row['point_hash']!r} is not a point's"
    if row["status"] not in STATUSES:
        return f"'status' is {row['status']!r}, expected one of {', '.join(STATUSES)}"
    for key in axis_keys:
        if key not in row:
            return f"no value for the axis {key!r}"
        if isinstance(row[key], dict):
            return f"the value of the axis {key!r} is a table: {row[key]!r}"
    if row["status"] == "ok":
        for name in metrics:
            value = row.get(name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
                return f"the metric {name!r} is {value!r}, expected a number"
    return None


def columns(axis_keys: Sequence[str], rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """Column order: the axes, the fixed columns, then the metrics in the order first met."""
    names = dict.fromkeys([*axis_keys, *FIXED_COLUMNS])
    for row in rows:
        names.update(dict.fromkeys(row))
    return list(names)


def _csv_cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return str(value)


class ResultsTable:
    """The journal and table files of a sweep's folder.

    Parameters
    ----------
    folder : pathlib.Path
        The sweep's output folder (exists).
    axis_keys : sequence of str
        The sweep's axes (the first columns).
    metrics : sequence of str
        Metric columns a reader of the ``ok`` rows needs as numbers (:func:`row_problem`).

    Attributes
    ----------
    bad_lines : list of BadLine
        The journal lines :meth:`load` skipped.
    """

    def __init__(self, folder: Path, axis_keys: Sequence[str], metrics: Sequence[str] = ()) -> None:
        self.folder = Path(folder)
        self.axis_keys = tuple(axis_keys)
        self.metrics = tuple(metrics)
        self.journal = Journal(self.folder / JOURNAL)
        self.bad_lines: list[BadLine] = []
        self._rows: dict[str, dict[str, Any]] = {}  # by point hash
        self._written_at = -math.inf
        self._interval = REWRITE_INTERVAL
        self._dirty = False
        self._marked = False  # the STALE marker is on disk

    @property
    def rows(self) -> list[dict[str, Any]]:
        """The rows held, one per point (the last one journalled)."""
        return list(self._rows.values())

    @property
    def hashes(self) -> set[str]:
        """Point hashes of the rows held."""
        return set(self._rows)

    def load(self) -> ResultsTable:
        """Read the journal (if any) into :attr:`rows`, its bad lines into :attr:`bad_lines`
        (module docstring); a table marked stale or missing is rewritten at the next :meth:`write`."""
        rows, self.bad_lines = self.journal.read(lambda row: row_problem(row, self.axis_keys, self.metrics))
        for row in rows:
            self._rows[row["point_hash"]] = row
        self._marked = (self.folder / STALE).exists()
        missing = not all((self.folder / name).is_file() for name in (PARQUET, CSV))
        self._dirty = self._marked or bool(rows and missing)
        return self

    def append(self, row: dict[str, Any]) -> None:
        """Add a row: to the journal on disk at once, to the table files at the next :meth:`write`
        (until then the table is marked stale).

        Raises
        ------
        OutputWriteError
            If the marker or the journal cannot be written: the message names the file and the
            free space left.
        """
        path = self.folder / STALE
        try:
            if not self._marked:
                path.write_text(f"{PARQUET} and {CSV} lack rows of {JOURNAL}; `pus6 sweep SWEEP.toml --resume "
                                "--out DIR` rewrites them\n")
                self._marked = True
            path = self.journal.path
            self.journal.append(row)
        except OSError as exc:
            raise _write_failure(path, exc, f"the rows journalled before are kept in {JOURNAL}: make room and "
                                            "continue with --resume") from exc
        self._rows[row["point_hash"]] = row
        self._dirty = True

    def write(self, force: bool = True) -> None:
        """Rewrite ``results.parquet`` and ``results.csv`` from the rows (if any row is new;
        ``force=False``: also only if :data:`REWRITE_INTERVAL`, or the longer wait that
        :data:`REWRITE_SHARE` asks after a slow rewrite, has passed); then remove the stale marker.

        Raises
        ------
        OutputWriteError
            If a file cannot be written: the message names it and the free space left.
        """
        now = time.monotonic()
        if not self._dirty or (not force and now - self._written_at < self._interval):
            return
        names = columns(self.axis_keys, self.rows)
        ordered = sorted(self.rows, key=lambda row: row["point"])
        for name, writer in ((PARQUET, _write_parquet), (CSV, _write_csv)):
            path = self.folder / name
            try:
                replace_atomically(path, functools.partial(writer, names=names, rows=ordered))
            except OSError as exc:
                raise _write_failure(path, exc, f"the table is marked stale ({STALE}) and {JOURNAL} keeps every "
                                                "row: make room and rewrite it with --resume") from exc
        (self.folder / STALE).unlink(missing_ok=True)
        finished = time.monotonic()
        self._written_at, self._dirty, self._marked = finished, False, False
        self._interval = max(REWRITE_INTERVAL, (finished - now) / REWRITE_SHARE)


def _write_failure(path: Path, exc: OSError, consequence: str) -> OutputWriteError:
    """The error of a sweep's file that could not be written: the file, the reason and the free
    space of its file system (:func:`pus6.results.folders.write_failure`), then ``consequence``
    (what is kept, what to do)."""
    error = OutputWriteError(f"{write_failure(path, exc)}; {consequence}")
    error.errno = exc.errno
    return error


def _arrow_column(values: list[Any]) -> Any:
    """A pyarrow array of one column; a column whose values share no type becomes JSON text."""
    import pyarrow as pa  # pyarrow: loaded only when Parquet is read or written

    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return pa.array([None if v is None else json.dumps(v) for v in values])


def _write_parquet(path: Path, names: list[str], rows: list[dict[str, Any]]) -> None:
    import pyarrow as pa  # pyarrow: loaded only when Parquet is read or written
    import pyarrow.parquet as pq

    table = pa.table({name: _arrow_column([row.get(name) for row in rows]) for name in names})
    pq.write_table(table, path)


def _write_csv(path: Path, names: list[str], rows: list[dict[str, Any]]) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(names)
        for row in rows:
            writer.writerow([_csv_cell(row.get(name)) for name in names])


def read_table(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a sweep's ``results.parquet`` (as written by :class:`ResultsTable`)."""
    import pyarrow.parquet as pq  # pyarrow: loaded only when Parquet is read or written

    return pq.read_table(path).to_pylist()
