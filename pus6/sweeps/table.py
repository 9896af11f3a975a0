"""The results table of a sweep: one row per run, kept safe while the sweep runs.

Files in the sweep's folder:

``rows.jsonl``
    The journal: one JSON object per finished run, appended and flushed to disk (``fsync``)
    as soon as the run's row arrives. Killing the sweep loses no finished run; a line cut
    short by the kill is ignored when the journal is read back (``--resume``).
``results.parquet``, ``results.csv``
    The table built from the journal, rewritten (atomically: a temporary file renamed) as
    rows arrive, at most every :data:`REWRITE_INTERVAL` seconds (and at most
    :data:`REWRITE_SHARE` of the time: a large table that takes long to write is rewritten less
    often), and at the end.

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
import json
import math
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..results.folders import replace_atomically
from .spec import FIXED_COLUMNS

__all__ = ["ResultsTable", "make_row", "columns", "read_table", "STATUSES", "JOURNAL", "PARQUET", "CSV", "TABLE_FILES"]

JOURNAL = "rows.jsonl"
PARQUET = "results.parquet"
CSV = "results.csv"
#: Files of the table (what ``--overwrite`` replaces).
TABLE_FILES = (JOURNAL, PARQUET, CSV)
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
    """

    def __init__(self, folder: Path, axis_keys: Sequence[str]) -> None:
        self.folder = Path(folder)
        self.axis_keys = tuple(axis_keys)
        self.rows: list[dict[str, Any]] = []
        self._written_at = -math.inf
        self._interval = REWRITE_INTERVAL
        self._dirty = False

    @property
    def hashes(self) -> set[str]:
        """Point hashes of the rows held."""
        return {row["point_hash"] for row in self.rows}

    def load(self) -> ResultsTable:
        """Read the journal (if any) into :attr:`rows`; a last line cut short is dropped."""
        path = self.folder / JOURNAL
        if path.is_file():
            for line in path.read_text().splitlines():
                try:
                    row = json.loads(line)
                except json.JSONDecodeError:
                    continue  # the line a kill cut short; its run counts as not done
                if isinstance(row, dict) and "point_hash" in row:
                    self.rows.append(row)
        return self

    def append(self, row: dict[str, Any]) -> None:
        """Add a row: to the journal on disk at once, to the table files at the next :meth:`write`."""
        with open(self.folder / JOURNAL, "a") as journal:
            journal.write(json.dumps(row) + "\n")
            journal.flush()
            os.fsync(journal.fileno())
        self.rows.append(row)
        self._dirty = True

    def write(self, force: bool = True) -> None:
        """Rewrite ``results.parquet`` and ``results.csv`` from the rows (if any row is new;
        ``force=False``: also only if :data:`REWRITE_INTERVAL`, or the longer wait that
        :data:`REWRITE_SHARE` asks after a slow rewrite, has passed)."""
        now = time.monotonic()
        if not self._dirty or (not force and now - self._written_at < self._interval):
            return
        names = columns(self.axis_keys, self.rows)
        ordered = sorted(self.rows, key=lambda row: row["point"])
        replace_atomically(self.folder / PARQUET, lambda path: _write_parquet(path, names, ordered))
        replace_atomically(self.folder / CSV, lambda path: _write_csv(path, names, ordered))
        finished = time.monotonic()
        self._written_at, self._dirty = finished, False
        self._interval = max(REWRITE_INTERVAL, (finished - now) / REWRITE_SHARE)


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
