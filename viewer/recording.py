"""What the viewer plays: the recorded signals of a run, and the run's context.

* :class:`Recording` – time (s) and signals (``x``, ``x_d`` (m, rad) and ``tau`` (N) always,
  any other recorded signal on demand), one row per sample; either complete (read from a
  results folder; further signals are read from it when a chart asks for them, at full
  resolution) or growing (a live run appends every signal it records from the simulation
  thread while the viewer reads it).
* :class:`Run` – a recording with its mechanism, metrics and scenario, and the events in it
  (:mod:`viewer.events`).
* :func:`open_run` / :func:`open_results` – read a results folder
  (:func:`pus6.results.load_results`, which checks its files against ``metrics.json``; with
  ``force`` a folder that does not match is read too, and its run is named "unverified").
  Only the columns of ``x``, ``x_d`` and ``tau`` are read at first; a Parquet table
  (``pus6 run --format parquet``) one column at a time into arrays allocated once, so that a
  600-s run at 1 ms (600,001 rows, 67 columns) costs its 19 columns (91 MB) and pyarrow's
  buffers (about 35 MB), not the whole table (1.2 GB more at the peak).
"""

from __future__ import annotations

import dataclasses
import threading
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pus6 import Mechanism, Pus6Error
from pus6.errors import InputError, UnverifiedResultsWarning
from pus6.results import TIMESERIES, TIMESERIES_PARQUET, load_results
from pus6.scenario import Scenario

from .errors import ViewerError

__all__ = ["SIGNALS", "Recording", "Run", "Sample", "Snapshot", "open_results", "open_run"]

#: Signals every recording holds.
SIGNALS = ("x", "x_d", "tau")

Loader = Callable[[str], np.ndarray]


@dataclasses.dataclass(frozen=True)
class Sample:
    """One recorded sample: time (s), pose and desired pose (m, rad), actuator forces (N)."""

    t: float
    x: np.ndarray
    x_d: np.ndarray
    tau: np.ndarray

    @property
    def position_error(self) -> np.ndarray:
        """``p - p_d`` (m), shape (3,)."""
        return self.x[:3] - self.x_d[:3]

    @property
    def angle_error(self) -> np.ndarray:
        """``[alpha, beta, gamma] - desired`` (rad), shape (3,)."""
        return self.x[3:] - self.x_d[3:]


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """All samples of a recording at one moment, consistent with each other.

    Attributes
    ----------
    time : numpy.ndarray, shape (N,)
        Sample times (s).
    x, x_d : numpy.ndarray, shape (N, 6)
        Pose and desired pose (m, rad).
    tau : numpy.ndarray, shape (N, 6)
        Actuator forces (N).
    """

    time: np.ndarray
    x: np.ndarray
    x_d: np.ndarray
    tau: np.ndarray

    def __len__(self) -> int:
        return len(self.time)

    def position_errors(self) -> np.ndarray:
        """``|p - p_d|`` per sample (m), shape (N,)."""
        return np.linalg.norm(self.x[:, :3] - self.x_d[:, :3], axis=1)

    def max_position_error(self) -> float:
        """Largest ``|p - p_d|`` (m); 0 when empty."""
        return float(self.position_errors().max()) if len(self) else 0.0

    def max_angle_error(self) -> float:
        """Largest ``|angles - desired|`` (rad); 0 when empty."""
        return float(np.linalg.norm(self.x[:, 3:] - self.x_d[:, 3:], axis=1).max()) if len(self) else 0.0


class Recording:
    """Samples of a run, complete or growing (appended from one thread, read from others).

    Parameters
    ----------
    name : str
        Shown in the viewer's title (e.g. the scenario and controller).
    capacity : int
        Rows to preallocate; :meth:`append` grows the storage when it is full.
    """

    def __init__(self, name: str, capacity: int = 1024) -> None:
        self.name = name
        self._capacity = max(capacity, 1)
        self._data: dict[str, np.ndarray] = {"time": np.full(self._capacity, np.nan)}
        self._data.update({signal: np.full((self._capacity, 6), np.nan) for signal in SIGNALS})
        self._count = 0
        self._lock = threading.Lock()
        self._loader: Loader | None = None
        self._available: tuple[str, ...] = SIGNALS

    @classmethod
    def from_arrays(
        cls,
        name: str,
        time: np.ndarray,
        x: np.ndarray,
        x_d: np.ndarray,
        tau: np.ndarray,
        available: tuple[str, ...] = SIGNALS,
        loader: Loader | None = None,
    ) -> Recording:
        """A complete recording from arrays (N,) and (N, 6) each.

        Parameters
        ----------
        available : tuple of str
            Every signal the run has (``loader`` reads those not given here).
        loader : callable, optional
            ``loader(name)`` returns the full-resolution signal ``name``, (N, k).
        """
        recording = cls(name, capacity=len(time))
        recording._data = {"time": np.asarray(time, dtype=float), "x": x, "x_d": x_d, "tau": tau}
        recording._count = len(time)
        recording._loader = loader
        recording._available = tuple(dict.fromkeys((*SIGNALS, *available)))
        return recording

    def append(self, t: float, values: Mapping[str, np.ndarray]) -> None:
        """Add one sample at the end: time (s) and signals by name (``x``, ``x_d``, ``tau`` at
        least; every other signal given is kept too)."""
        with self._lock:
            k = self._count
            for name, value in values.items():
                if name not in self._data:
                    if k:  # a signal that appears late is not kept: it would have a gap
                        continue
                    self._data[name] = np.full((self._data["time"].shape[0], np.size(value)), np.nan)
            if k == self._data["time"].shape[0]:
                self._data = {
                    name: np.concatenate([arr, np.full_like(arr, np.nan)]) for name, arr in self._data.items()
                }
            self._data["time"][k] = t
            for name, arr in self._data.items():
                if name != "time" and name in values:
                    arr[k] = values[name]
            self._count = k + 1
            self._available = tuple(name for name in self._data if name != "time")

    def __len__(self) -> int:
        return self._count

    @property
    def available(self) -> tuple[str, ...]:
        """Names of the signals this recording has (held or readable)."""
        return self._available

    def snapshot(self) -> Snapshot:
        """The samples so far (read-only views; later appends do not change them)."""
        with self._lock:
            n = self._count
            views = {name: self._data[name][:n] for name in ("time", *SIGNALS)}
        for view in views.values():
            view.flags.writeable = False
        return Snapshot(**views)

    def signal(self, name: str) -> np.ndarray:
        """Every sample so far of signal ``name`` at full resolution, (N, k).

        Raises
        ------
        ViewerError
            If the run has no such signal.
        """
        with self._lock:
            n = self._count
            held = self._data.get(name)
        if held is None:
            if name not in self._available or self._loader is None:
                raise ViewerError(f"the run has no signal {name!r}; it has {', '.join(self._available)}")
            held = np.asarray(self._loader(name), dtype=float)
            held = held.reshape(len(held), -1)
            with self._lock:
                self._data[name] = held
        view = held[:n]
        view.flags.writeable = False
        return view

    @property
    def start(self) -> float:
        """Time of the first sample (s); 0 when empty."""
        return float(self._data["time"][0]) if self._count else 0.0

    @property
    def end(self) -> float:
        """Time of the last sample (s); 0 when empty."""
        with self._lock:
            return float(self._data["time"][self._count - 1]) if self._count else 0.0

    def _times(self) -> np.ndarray:
        with self._lock:
            return self._data["time"][: self._count]

    def index_at(self, t: float) -> int:
        """Index of the last sample at or before ``t`` (s), clipped to the recording."""
        time = self._times()
        return int(np.clip(np.searchsorted(time, t, side="right") - 1, 0, max(len(time) - 1, 0)))

    def nearest_index(self, t: float) -> int:
        """Index of the sample nearest to ``t`` (s) (the earlier one on a tie), clipped."""
        time = self._times()
        if not len(time):
            return 0
        right = int(np.clip(np.searchsorted(time, t), 0, len(time) - 1))
        left = max(right - 1, 0)
        return left if abs(t - time[left]) <= abs(time[right] - t) else right

    def sample(self, index: int) -> Sample:
        """The sample at ``index`` (copies)."""
        with self._lock:
            data = {name: self._data[name][index].copy() for name in ("time", *SIGNALS)}
        return Sample(float(data["time"]), data["x"], data["x_d"], data["tau"])


@dataclasses.dataclass(eq=False)
class Run:
    """A run the viewer shows: its samples and its context.

    Attributes
    ----------
    recording : Recording
        The samples.
    mechanism : pus6.Mechanism
        Poses the bodies (the run's plant, or the paper's mechanism).
    metrics : dict
        ``metrics.json`` (empty for a live run until it ends).
    scenario : pus6.scenario.Scenario or None
        The scenario as run, when its ``scenario.toml`` could be rebuilt.
    note : str
        Why the paper's mechanism is drawn, or ``""``.
    unverified : str
        Why the folder's files could not be verified against its ``metrics.json``
        (:attr:`pus6.results.RunResults.unverified`), or ``""``; the viewer labels such a run.
    folder : pathlib.Path or None
        The results folder it was read from (None for a live run); its saved view
        (:mod:`viewer.view_state`) lives there.
    """

    recording: Recording
    mechanism: Mechanism
    metrics: dict[str, Any] = dataclasses.field(default_factory=dict)
    scenario: Scenario | None = None
    note: str = ""
    unverified: str = ""
    folder: Path | None = None

    @property
    def name(self) -> str:
        """The recording's name."""
        return self.recording.name


def _signal_names(folder: Path) -> tuple[tuple[str, ...], Path | None] | None:
    """Signal names in the header of ``timeseries.csv``, or in the schema of
    ``timeseries.parquet`` (then also its path; read as :func:`pus6.results.load_results` does:
    the CSV when there is one); None when there is neither."""
    csv, parquet = folder / TIMESERIES, folder / TIMESERIES_PARQUET
    if csv.is_file():
        with csv.open() as handle:
            header = handle.readline().strip().split(",")
    elif parquet.is_file():
        import pyarrow.parquet as pq  # pyarrow: only for Parquet tables

        try:
            header = pq.read_schema(parquet).names
        except (OSError, ValueError):  # not Parquet: load_results says so
            return None
    else:
        return None
    return _names(header), None if csv.is_file() else parquet


def _names(header: list[str]) -> tuple[str, ...]:
    """The signals of a table's column names (``x[1]`` ... ``x[6]`` is ``x``), in order."""
    return tuple(dict.fromkeys(column.split("[")[0] for column in header if "[" in column))


def _parquet_signals(path: Path, names: tuple[str, ...], rows: int) -> dict[str, np.ndarray]:
    """Signals ``names`` (each (rows, k), columns ``name[1]`` ... ``name[k]``) of a Parquet
    table, read one column at a time into arrays allocated once (a table read whole, then
    stacked, holds each value twice at the peak)."""
    import pyarrow.parquet as pq  # pyarrow: only for Parquet tables

    table = pq.ParquetFile(path)
    columns = table.schema_arrow.names
    out = {}
    for name in names:
        members = sorted((c for c in columns if c.split("[")[0] == name), key=lambda c: int(c[len(name) + 1 : -1]))
        if not members:
            raise InputError(f"{path}: no signal {name!r}; the file has {', '.join(_names(columns))}")
        values = out[name] = np.empty((rows, len(members)))
        for j, column in enumerate(members):
            values[:, j] = table.read(columns=[column]).column(0).to_numpy()
    return out


def open_run(folder: str | Path, force: bool = False) -> Run:
    """Read a results folder for the viewer (``x``, ``x_d``, ``tau`` now, other signals on demand).

    Parameters
    ----------
    folder : str or pathlib.Path
        A folder written by ``pus6 run`` (or :func:`pus6.results.write_results`).
    force : bool
        Read it even if its files do not match its ``metrics.json`` (:func:`pus6.results.load_results`);
        the run's name then ends in "[unverified]" and :attr:`Run.unverified` says why.

    Raises
    ------
    ViewerError
        If the folder does not exist or holds no samples; :class:`pus6.InputError` if it is not
        a results folder, or (without ``force``) if its files do not match its ``metrics.json``.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ViewerError(f"results folder not found: {folder}")
    names, parquet = _signal_names(folder) or (None, None)
    with warnings.catch_warnings():  # an old folder without a record of its files: labelled below instead
        warnings.simplefilter("ignore", UnverifiedResultsWarning)
        wanted = None if names is None else () if parquet is not None else SIGNALS
        run = load_results(folder, signals=wanted, force=force)
    if len(run.time) == 0:
        raise ViewerError(f"{folder}: the results hold no samples")
    name = (
        " ".join(str(run.metrics[key]) for key in ("scenario", "controller_kind") if key in run.metrics) or folder.name
    )
    if run.unverified:
        name += " [unverified]"
    rows = len(run.time)
    signals = run.signals if parquet is None else _parquet_signals(parquet, SIGNALS, rows)

    def loader(signal: str) -> np.ndarray:  # the folder was checked (or accepted unverified) when opened
        if signal in signals:
            return signals[signal]
        if parquet is not None:
            return _parquet_signals(parquet, (signal,), rows)[signal]
        return load_results(folder, (signal,), force=True).signals[signal]

    recording = Recording.from_arrays(
        name,
        run.time,
        signals["x"],
        signals["x_d"],
        signals["tau"],
        available=names if names is not None else tuple(signals),
        loader=loader,
    )
    mechanism, note, scenario = Mechanism.paper(), "the folder has no scenario.toml", None
    if run.scenario_text:
        try:
            scenario = Scenario.from_text(run.scenario_text, source=str(folder / "scenario.toml"), base_dir=folder)
            mechanism, note = scenario.plant(), ""
        except Pus6Error as exc:
            note = f"its scenario.toml cannot be rebuilt ({exc})"
    return Run(recording, mechanism, dict(run.metrics), scenario, note, run.unverified, folder)


def open_results(folder: str | Path) -> tuple[Recording, Mechanism, str]:
    """:func:`open_run` as ``(recording, mechanism, note)``."""
    run = open_run(folder)
    return run.recording, run.mechanism, run.note
