"""Writing a run's time series as CSV or Parquet, fast enough for 50,001 rows of 67 columns.

Both formats hold the same table: one column per named quantity (``time``, ``x[1]`` ...,
as :meth:`pus6.sim.simulation.SimulationResult.columns` names them), float64, one row per sample.

* **CSV** (``timeseries.csv``, the default of ``pus6 run``): a one-line header, then the values
  in the shortest text that reads back to the same double (``nan``, ``inf`` as such), written
  by pyarrow's C++ CSV writer: about 0.3 s for a 50-s run at h = 1 ms (33 MB) where a Python
  ``repr`` per value took 4-5 s. Any CSV reader reads it; :func:`pus6.results.load_results`
  and the viewer do.
* **Parquet** (``timeseries.parquet``): the columns as they are in memory (no text), with
  Snappy compression and no dictionary encoding: about 0.1 s to write the same run, 21 MB (two
  fifths of the CSV), and readable by pandas, polars, DuckDB, Arrow in any language.
  :func:`pus6.results.load_results` (and so the viewer) reads it when a folder has no CSV.

docs/performance.md has the measured times (``benchmarks/bench_loop.py``).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq

from ..errors import InputError

__all__ = ["FORMATS", "TIMESERIES_FILES", "write_timeseries", "read_parquet_columns"]

#: Table formats and the file name each is written to in a results folder.
TIMESERIES_FILES: dict[str, str] = {"csv": "timeseries.csv", "parquet": "timeseries.parquet"}
FORMATS = tuple(TIMESERIES_FILES)


def write_timeseries(path: str | Path, columns: Mapping[str, np.ndarray], format: str = "csv") -> Path:
    """Write equally long float columns to a CSV or Parquet file.

    Parameters
    ----------
    path : str or pathlib.Path
        File to create (overwritten); its folder must exist.
    columns : mapping of str to numpy.ndarray, each shape (N,)
        Column name to values, in column order.
    format : {"csv", "parquet"}
        The file format (see the module docstring).

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    InputError
        For an unknown format, or columns that are not 1-D or not equally long.
    """
    if format not in FORMATS:
        raise InputError(f"time-series format must be one of {', '.join(FORMATS)}, got {format!r}")
    arrays = {name: np.ascontiguousarray(values, dtype=float) for name, values in columns.items()}
    lengths = {name: a.shape for name, a in arrays.items()}
    if any(len(shape) != 1 for shape in lengths.values()) or len(set(lengths.values())) > 1:
        raise InputError(f"time-series columns must be 1-D and equally long, got shapes {lengths}")
    table = pa.table(arrays)
    path = Path(path)
    if format == "parquet":
        # No dictionary encoding: sampled floats hardly repeat, and trying costs two thirds of the
        # write (0.36 -> 0.12 s for a 50-s run) for a larger file (26.1 -> 21.2 MB).
        pq.write_table(table, path, use_dictionary=False)
        return path
    with path.open("wb") as handle:
        # pyarrow quotes header names; the header is written here so that it reads time,x[1],...
        handle.write((",".join(arrays) + "\n").encode())
        pa_csv.write_csv(table, handle, pa_csv.WriteOptions(include_header=False))
    return path


def read_parquet_columns(path: str | Path, names: Collection[str] | None = None) -> dict[str, np.ndarray]:
    """Columns of a Parquet time series by name (all of them, or ``names``), as float arrays.

    Raises
    ------
    InputError
        If the file cannot be read as Parquet or lacks a requested column.
    """
    path = Path(path)
    try:
        schema = pq.read_schema(path)
        missing = sorted(set(names or ()) - set(schema.names))
        if missing:
            raise InputError(f"{path}: no column(s) {', '.join(missing)}")
        table = pq.read_table(path, columns=None if names is None else list(names))
    except (OSError, pa.ArrowInvalid) as exc:
        raise InputError(f"{path}: not a readable Parquet table: {exc}") from None
    return {name: table.column(name).to_numpy().astype(float, copy=False) for name in table.column_names}
