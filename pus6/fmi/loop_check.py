"""Has an SSP host run pus6's loop as the SSP says? :func:`check_loop_result`.

An SSP host should apply the parameter set of ``pus6_loop.ssp`` (``resources/*.ssv``: paper case
1's modelling error and initial rate) and step every FMU at the SSD's fixed step, 1 ms. Some do not:
fmpy 0.3.32's ``simulate_ssp`` ignores ``.ssv`` bindings (its run then starts at rest with an exact
plant, and the trajectory moves by up to 9.6e-4 rad in 2 s) and takes 1 % of the stop time as its
step unless told. The SSP carries the loop's reference result ``resources/pus6_loop_ref.csv``
(``plant.x``, ``plant.x_dot`` of 2 s of paper case 1, in-process); this check compares a host's run
with it, with tolerances wide enough for the coupling (Jacobi or Gauss-Seidel, a row lag) and
narrow enough for a run without the parameters (docs/fmu.md, "Through the SSP").
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .instance import CoSimulationError

__all__ = ["LOOP_TOLERANCES", "check_loop_result", "read_reference"]

#: Largest difference from the reference allowed, by signal (m or rad; m/s or rad/s). A Jacobi host
#: (fmpy) stays within 6e-5 and 9.4e-3 of the in-process run over 2 s; one that ignored the
#: parameter set is off by 9.6e-4 and 0.15 (measured with fmpy 0.3.32, tests/test_ssp_step.py).
LOOP_TOLERANCES = {"plant.x": 2e-4, "plant.x_dot": 3e-2}


def read_reference(path: str | Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Time (s) and columns (name -> values) of a reference result CSV (header ``time,name,...``)."""
    with Path(path).open() as f:
        names = f.readline().strip().split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if names[0] != "time" or table.shape[1] != len(names):
        raise ValueError(f"{path}: expected a header 'time,...' over {table.shape[1]} columns, got {names[:3]}...")
    return table[:, 0], {name: table[:, i] for i, name in enumerate(names) if i > 0}


def check_loop_result(signals: Mapping[str, np.ndarray] | np.ndarray, reference: str | Path, lag: int = 0,
                      tolerances: Mapping[str, float] = LOOP_TOLERANCES) -> None:
    """Raise if a host's run of ``pus6_loop.ssp`` is not the reference run.

    Parameters
    ----------
    signals : mapping of str to array, or a structured array
        The host's result by column name as in the reference (``"plant.x[1]"`` ...), one value per
        communication point from t = 0 (fmpy's ``simulate_ssp`` result can be passed as it is).
    reference : path
        ``pus6_loop_ref.csv`` (in the SSP's ``resources/`` and beside it).
    lag : int
        Rows the host's result lags the reference by: 1 for fmpy, whose row at t_k holds the
        outputs after the step from t_k.
    tolerances : mapping of str to float
        Largest difference allowed per signal prefix (default :data:`LOOP_TOLERANCES`).

    Raises
    ------
    CoSimulationError
        Naming the first column, time and values beyond the tolerance, or a missing column.
    """
    time, columns = read_reference(reference)
    present = set(signals.dtype.names if isinstance(signals, np.ndarray) else signals)  # a structured array
    for name, expected in columns.items():
        if name not in present:
            raise CoSimulationError(f"the host's result has no column {name!r} of {reference}")
        got = np.asarray(signals[name], dtype=float)
        n = min(got.size, expected.size - lag)
        if n <= 0:
            raise CoSimulationError(f"the host's result {name!r} is empty")
        error = np.abs(got[:n] - expected[lag : lag + n])
        limit = tolerances[name.split("[", 1)[0]]
        bad = np.flatnonzero(~(error <= limit))
        if bad.size:
            k = int(bad[0])
            raise CoSimulationError(
                f"{name} at t = {time[k + lag]:.4g} s is {float(got[k])!r}, the reference {float(expected[k + lag])!r} "
                f"(|difference| {error[k]:.3g} > {limit:g}): did the host apply the SSP's parameter set "
                "(resources/*.ssv) and its 1-ms step? (docs/fmu.md, \"Through the SSP\")"
            )
