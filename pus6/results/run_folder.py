"""Results folders of closed-loop runs: writing them and reading them back.

A results folder holds

* ``timeseries.csv`` – one row per sample: ``time`` (s) and the columns ``x[1]`` ...
  ``s[6]`` of :meth:`pus6.sim.simulation.SimulationResult.columns` (units in
  :data:`pus6.sim.simulation.SIGNALS`); or the same table as ``timeseries.parquet`` with
  ``format="parquet"`` (:mod:`pus6.results.timeseries`);
* ``metrics.json`` – :func:`pus6.results.metrics.compute_metrics` and
  :func:`pus6.results.clinical_metrics.clinical_metrics` of the run, with ``scenario`` (the
  scenario name) and ``controller_kind`` (e.g. ``"digital-ade-nftsm"``);
* ``scenario.toml`` – the scenario as run, overrides applied (:meth:`pus6.scenario.Scenario.to_toml`),
  self-contained: the CSV files it reads are copied beside it (``input-trajectory.csv``,
  ``input-disturbance-<n>.csv``, :meth:`pus6.scenario.Scenario.input_files`) and named by
  relative paths, so the folder can be moved and run again (``pus6 run <folder>/scenario.toml``);
* PNG figures (:func:`pus6.results.plots.closed_loop_figures`).

:data:`RESULT_FILES` are the glob patterns of these files (what ``--overwrite`` replaces).

A folder is written complete or not at all (:mod:`pus6.results.file_record`): every file
through a temporary file renamed into place, ``metrics.json`` last, with a record of the others
(``"files"``: the size in bytes, SHA-256 and, for the time series, the rows of each) and
``"complete": true``. If writing fails (a full disk), the error names the file and the free
space and the files written are removed again.

:func:`save_run` writes one from a scenario and its result; :func:`write_results` is the
lower-level writer; :func:`load_results` reads a folder back (about 1 s for 50,001 rows) after
checking its files against the record, and refuses a folder that does not match it.
"""

from __future__ import annotations

import dataclasses
import json
import re
import warnings
from collections.abc import Collection, Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError, UnverifiedResultsWarning
from ..scenario import Scenario
from ..sim.simulation import SimulationResult
from . import plots
from .actuation_metrics import actuation_metrics, effective_force_limit
from .clinical_metrics import clinical_metrics
from .figure_writer import FigureSource, figure_helper, write_figure
from .file_record import RECORD_KEYS, FolderWrites, complete_or_nothing, has_file_record, record_problem
from .interaction_metrics import interaction_metrics
from .metrics import compute_metrics
from .timeseries import FORMATS, TIMESERIES_FILES, read_parquet_columns, write_timeseries
from .verdict import tolerance_verdict

__all__ = [
    "RunResults", "write_results", "save_run", "run_metrics", "load_results",
    "TIMESERIES", "TIMESERIES_PARQUET", "METRICS", "SCENARIO", "RESULT_FILES",
]

#: File names inside a results folder.
TIMESERIES = TIMESERIES_FILES["csv"]
TIMESERIES_PARQUET = TIMESERIES_FILES["parquet"]
METRICS = "metrics.json"
SCENARIO = "scenario.toml"
#: Glob patterns of every file :func:`save_run` may write (copied inputs are ``input-*.csv``).
RESULT_FILES = (TIMESERIES, TIMESERIES_PARQUET, METRICS, SCENARIO, "input-*.csv", *plots.CLOSED_LOOP_FIGURES,
                *plots.SIGNAL_FIGURES)

_INDEXED = re.compile(r"(.+)\[(\d+)\]")


@dataclasses.dataclass(frozen=True, eq=False)
class RunResults:
    """A results folder read back.

    Attributes
    ----------
    folder : pathlib.Path
        The folder.
    result : SimulationResult
        Time (s) and signals (each (N, 6)) from ``timeseries.csv``; ``mode``, ``step``,
        ``controller``, ``stable`` and ``failure`` from ``metrics.json``.
    metrics : dict
        The content of ``metrics.json`` without the record of the files
        (:data:`pus6.results.file_record.RECORD_KEYS`).
    scenario_text : str
        The content of ``scenario.toml`` (``""`` if absent).
    figures : list of pathlib.Path
        The PNG files of the folder.
    unverified : str
        Why the files could not be verified against ``metrics.json`` (read with ``force``, or
        a folder written before pus6 recorded its files); ``""`` when they match.
    """

    folder: Path
    result: SimulationResult
    metrics: dict[str, Any]
    scenario_text: str
    figures: list[Path]
    unverified: str = ""

    @property
    def time(self) -> np.ndarray:
        """Sample times (s), shape (N,)."""
        return self.result.time

    @property
    def signals(self) -> dict[str, np.ndarray]:
        """Recorded signals by name, each (N, 6)."""
        return self.result.signals


def write_results(
    folder: str | Path,
    result: SimulationResult,
    metrics: Mapping[str, Any],
    scenario_text: str,
    figures: Mapping[str, FigureSource] | None = None,
    format: str = "csv",
    inputs: Mapping[str, bytes] | None = None,
) -> Path:
    """Write a results folder (created if needed; files in it are overwritten), complete or not
    at all: ``metrics.json`` last, with the record of the other files (see the module docstring).

    Parameters
    ----------
    folder : str or pathlib.Path
        The folder.
    result : SimulationResult
        The run.
    metrics : mapping
        JSON-serialisable metrics; NaN or infinite values are written as ``null``.
    scenario_text : str
        TOML text of the scenario as run.
    figures : mapping of str to Figure or callable, optional
        Figures by file name (e.g. ``"forces.png"``), each a Figure or a function of no
        arguments that draws it (every other one is drawn and written by a helper process,
        :func:`pus6.results.figure_writer.figure_helper`).
    format : {"csv", "parquet"}
        Time series as ``timeseries.csv`` or ``timeseries.parquet`` (the other one, if the
        folder has it, is removed so that it cannot be read instead).
    inputs : mapping of str to bytes, optional
        Further files by name, written as they are (the scenario's copied input files).

    Returns
    -------
    pathlib.Path
        The folder.

    Raises
    ------
    pus6.errors.OutputWriteError
        If a file cannot be written (naming it and the free space); the files written are removed.
    """
    if format not in FORMATS:  # refused before anything is written
        raise InputError(f"time-series format must be one of {', '.join(FORMATS)}, got {format!r}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    figures = figures or {}
    with complete_or_nothing(folder, METRICS) as writes:
        for other, name in TIMESERIES_FILES.items():
            if other != format:
                (folder / name).unlink(missing_ok=True)
        _write_data(writes, result, scenario_text, figures, format, inputs or {})
        for name in figures:  # written by this process or the helper: recorded once all are there
            writes.add(name)
        writes.finish(METRICS, metrics)
    return folder


def _write_data(
    writes: FolderWrites,
    result: SimulationResult,
    scenario_text: str,
    figures: Mapping[str, FigureSource],
    format: str,
    inputs: Mapping[str, bytes],
) -> None:
    """Every file of :func:`write_results` but ``metrics.json``."""
    columns = result.columns()
    folder = writes.folder
    writes.expect(figures)
    # Every other figure is drawn by a forked helper process (pus6.results.figure_writer, started before
    # the thread below), the rest here while the time series is written on a thread (pyarrow's
    # writer releases the GIL). The table is always finished (and its error raised) before this
    # function returns, whatever happens to the figures.
    with figure_helper(folder, figures) as mine, ThreadPoolExecutor(max_workers=1) as pool:
        table = pool.submit(
            writes.write,
            TIMESERIES_FILES[format],
            lambda path: write_timeseries(path, columns, format),
            result.time.size,
        )
        try:
            writes.write_bytes(SCENARIO, scenario_text.encode())
            for name, content in inputs.items():
                writes.write_bytes(name, content)
            for name in mine:
                write_figure(folder, name, figures[name])
        finally:
            table.result()


def save_run(
    folder: str | Path, scenario: Scenario, result: SimulationResult, with_plots: bool = True, format: str = "csv"
) -> dict[str, Any]:
    """Compute the metrics of a scenario's run and write its results folder.

    Parameters
    ----------
    folder : str or pathlib.Path
        The folder.
    scenario : pus6.scenario.Scenario
        The scenario as run (overrides applied), for its name, step times and TOML text.
    result : SimulationResult
        The run.
    with_plots : bool
        Also draw and write the closed-loop figures.
    format : {"csv", "parquet"}
        Format of the time series (:func:`write_results`).

    Returns
    -------
    dict
        The metrics written to ``metrics.json``.
    """
    metrics = run_metrics(scenario, result)
    figures = None
    if with_plots and result.time.size:
        title = f"{scenario.name}, {scenario.controller_kind}, {result.mode} h = {result.step:g} s"
        figures = plots.closed_loop_figure_makers(result, title, metrics["disturbance_steps_s"])
    scenario_text = scenario.to_toml(inputs_beside=True)
    write_results(folder, result, metrics, scenario_text, figures, format, scenario.input_files())
    return metrics


def run_metrics(scenario: Scenario, result: SimulationResult) -> dict[str, Any]:
    """The metrics of a scenario's run as :func:`save_run` writes them to ``metrics.json``:
    ``scenario``, ``controller_kind``, :func:`pus6.results.metrics.compute_metrics` and
    the verdict against the scenario's clinical tolerance (:func:`pus6.results.verdict.tolerance_verdict`),
    :func:`pus6.results.clinical_metrics.clinical_metrics` (forces against the limit that binds, the
    controller's or the drives', :func:`~pus6.results.actuation_metrics.effective_force_limit`)
    and, with ``[actuation]``,
    :func:`pus6.results.actuation_metrics.actuation_metrics`, and which ``loop`` ran the
    simulation (for the compiled loop, with which ``loop_kernels``: ``"generated C"`` or
    ``"numba"``) in how many seconds of wall-clock time (``wall_time_s``, None when unknown)
    (without writing anything)."""
    actuation = scenario.actuation
    speed_limit = None if actuation is None or not actuation.has_speed_limit else actuation.speed_limit
    force_limit = effective_force_limit(scenario.force_limit, actuation)
    tracking = compute_metrics(result, scenario.step_times, scenario.force_limit)
    return {
        "scenario": scenario.name,
        "controller_kind": scenario.controller_kind,
        "loop": result.loop,
        "loop_kernels": result.loop_kernels,
        "wall_time_s": result.wall_time_s,
        **tracking,
        **tolerance_verdict(tracking, scenario.tolerance),
        **clinical_metrics(result, scenario.trajectory(), force_limit, speed_limit),
        **actuation_metrics(result, actuation),
        **interaction_metrics(result, scenario.child),
    }


def load_results(folder: str | Path, signals: Collection[str] | None = None, force: bool = False) -> RunResults:
    """Read a results folder written by :func:`write_results`, after checking its files against
    the record in ``metrics.json`` (:func:`pus6.results.file_record.record_problem`).

    Parameters
    ----------
    folder : str or pathlib.Path
        The folder.
    signals : collection of str, optional
        Read only these signals (e.g. ``{"x", "x_d"}``) besides ``time``: about three times
        faster for a few of them. Default: every signal of the file.
    force : bool
        Read a folder whose files do not match the record too (a run written incompletely or
        changed since); :attr:`RunResults.unverified` says why it does not.

    Returns
    -------
    RunResults

    Raises
    ------
    InputError
        If ``timeseries.csv`` or ``metrics.json`` is missing or malformed, or a requested
        signal is not in it; without ``force``, if a file is missing or differs from the record
        (its rows, size or SHA-256) or the record says the folder is incomplete.

    Warns
    -----
    UnverifiedResultsWarning
        Without ``force``, for a folder written before pus6 recorded its files (read unverified).
    """
    folder = Path(folder)
    time, signals, metrics, unverified = _read_checked(folder, signals, force)
    scenario = folder / SCENARIO
    result = SimulationResult(
        time=time,
        signals=signals,
        mode=metrics.get("mode", ""),
        step=float(metrics.get("step_s", np.nan)),
        controller=metrics.get("controller", ""),
        stable=bool(metrics.get("stable", True)),
        failure=metrics.get("failure", ""),
    )
    return RunResults(
        folder=folder,
        result=result,
        metrics={key: value for key, value in metrics.items() if key not in RECORD_KEYS},
        scenario_text=scenario.read_text() if scenario.is_file() else "",
        figures=sorted(folder.glob("*.png")),
        unverified=unverified,
    )


def _read_checked(
    folder: Path, wanted: Collection[str] | None, force: bool
) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, Any], str]:
    """Time, signals and ``metrics.json`` of a folder, and why it is unverified (``""``: it is not);
    an InputError for a folder that does not match its record, unless ``force``."""
    metrics_file = folder / METRICS
    metrics: dict[str, Any] | None = None
    if metrics_file.is_file():
        try:
            metrics = json.loads(metrics_file.read_text())
        except json.JSONDecodeError as exc:
            raise InputError(f"{metrics_file}: not valid JSON: {exc}") from None
        if not isinstance(metrics, dict):
            raise InputError(f"{metrics_file}: expected a JSON object, got {type(metrics).__name__}")
    unverified = "" if metrics is None else record_problem(folder, METRICS, metrics)
    if unverified and not force:
        if not has_file_record(metrics) and metrics.get("complete") is not False:
            warnings.warn(f"{unverified}; reading it anyway", UnverifiedResultsWarning, stacklevel=3)
        else:
            raise InputError(
                f"{unverified}: the run folder is incomplete or was changed; "
                "pass force=True / --force to read it anyway"
            )
    parquet = not (folder / TIMESERIES).is_file() and (folder / TIMESERIES_PARQUET).is_file()
    if not parquet and not (folder / TIMESERIES).is_file():
        raise InputError(f"{folder}: not a results folder: {TIMESERIES} is missing")
    if metrics is None:
        raise InputError(f"{folder}: not a results folder: {METRICS} is missing")
    if parquet:
        time, signals = _read_parquet_timeseries(folder / TIMESERIES_PARQUET, wanted)
    else:
        time, signals = _read_timeseries(folder / TIMESERIES, wanted)
    return time, signals, metrics, unverified


def _wanted_signals(
    path: Path, header: list[str], wanted: Collection[str] | None
) -> tuple[dict[str, list[int]], list[str]]:
    """The file's signal groups (name to column indices) and the names to read (all, or those
    ``wanted``); an InputError naming the signals ``wanted`` that the file lacks."""
    groups = _column_groups(path, header)
    missing = sorted(set(wanted or ()) - set(groups))
    if missing:
        raise InputError(f"{path}: no signal(s) {', '.join(missing)}; the file has {', '.join(groups)}")
    return groups, [name for name in groups if wanted is None or name in wanted]


def _read_timeseries(
    path: Path, wanted: Collection[str] | None = None
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``time`` (N,) and the indexed signals ``name[1..k]`` (all, or those ``wanted``) as (N, k)
    from a CSV file."""
    try:
        with path.open() as handle:
            header = handle.readline().strip().split(",")
            if "time" not in header:
                raise InputError(f"{path}: expected a header with a 'time' column, got {header}")
            groups, names = _wanted_signals(path, header, wanted)
            columns = [header.index("time")] + [column for name in names for column in groups[name]]
            # Reading every column checks the row length; a selection converts only its columns.
            table = np.loadtxt(handle, delimiter=",", ndmin=2, usecols=None if wanted is None else columns)
    except FileNotFoundError:
        raise InputError(f"{path.parent}: not a results folder: {path.name} is missing") from None
    except InputError:
        raise
    except ValueError as exc:
        raise InputError(f"{path}: malformed table: {exc}") from None
    if table.size == 0:
        table = np.empty((0, len(header) if wanted is None else len(columns)))
    if wanted is None:
        if table.shape[1] != len(header):
            raise InputError(f"{path}: expected {len(header)} columns as in the header, got {table.shape[1]}")
        table = table[:, columns]
    signals, first = {}, 1
    for name in names:
        width = len(groups[name])
        signals[name] = table[:, first : first + width]
        first += width
    return table[:, 0], signals


def _read_parquet_timeseries(
    path: Path, wanted: Collection[str] | None = None
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """:func:`_read_timeseries` of a Parquet table (:mod:`pus6.results.timeseries`)."""
    import pyarrow.parquet as pq  # pyarrow: loaded only when Parquet is read or written

    header = pq.read_schema(path).names
    if "time" not in header:
        raise InputError(f"{path}: expected a 'time' column, got {header}")
    groups, names = _wanted_signals(path, header, wanted)
    columns = read_parquet_columns(path, ["time", *(header[c] for name in names for c in groups[name])])
    signals = {name: np.column_stack([columns[header[c]] for c in groups[name]]) for name in names}
    return columns["time"], signals


#: Components of every recorded signal (:data:`pus6.sim.recording.SIGNALS`: each of shape (n, 6)).
SIGNAL_WIDTH = 6


def _column_groups(path: Path, header: list[str]) -> dict[str, list[int]]:
    """Column numbers of each indexed signal ``name[1..k]``, in index order."""
    groups: dict[str, list[tuple[int, int]]] = {}
    for column, name in enumerate(header):
        match = _INDEXED.fullmatch(name)
        if match:
            groups.setdefault(match.group(1), []).append((int(match.group(2)), column))
    out = {}
    for name, members in groups.items():
        members.sort()
        found = [j for j, _ in members]
        if found != list(range(1, SIGNAL_WIDTH + 1)):
            missing = [f"{name}[{j}]" for j in range(1, SIGNAL_WIDTH + 1) if j not in found]
            extra = sorted({f"{name}[{j}]" for j in found if found.count(j) > 1 or not 1 <= j <= SIGNAL_WIDTH})
            problem = (f"column{'s' if len(missing) > 1 else ''} {', '.join(missing)} "
                       f"{'are' if len(missing) > 1 else 'is'} missing" if missing else
                       f"unexpected or repeated column(s) {', '.join(extra)}")
            raise InputError(f"{path}: {problem}; expected {name}[1] ... {name}[{SIGNAL_WIDTH}]")
        out[name] = [column for _, column in members]
    return out
