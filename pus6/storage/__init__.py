"""Storing recorded time series: fast CSV and Parquet tables (:mod:`pus6.storage.timeseries`)."""

from .timeseries import FORMATS, TIMESERIES_FILES, read_parquet_columns, write_timeseries

__all__ = ["FORMATS", "TIMESERIES_FILES", "read_parquet_columns", "write_timeseries"]
