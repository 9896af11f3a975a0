"""Results of runs: metrics, results folders, time-series storage, tables and figures.

:mod:`~pus6.results.run_folder` writes and reads one run's folder; :mod:`~pus6.results.metrics`,
:mod:`~pus6.results.clinical_metrics` and :mod:`~pus6.results.actuation_metrics` compute what
``metrics.json`` holds; :mod:`~pus6.results.plots` and :mod:`~pus6.results.figure_writer`
draw the figures; :mod:`~pus6.results.folders` guards output folders.
"""

from .run_folder import (
    METRICS,
    RESULT_FILES,
    SCENARIO,
    TIMESERIES,
    TIMESERIES_PARQUET,
    RunResults,
    load_results,
    run_metrics,
    save_run,
    write_results,
)

__all__ = [
    "RunResults", "write_results", "save_run", "run_metrics", "load_results",
    "TIMESERIES", "TIMESERIES_PARQUET", "METRICS", "SCENARIO", "RESULT_FILES",
]
