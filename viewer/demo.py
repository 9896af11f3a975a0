"""A synthetic results folder with a known motion and a known error, for tests and benchmarks.

The desired pose sways around the home pose (±30 mm along ``x``, ±20 mm along ``z``,
±0.1 rad about ``y``, period ``period``); the actual pose is the desired one plus a constant
position error along ``x`` (and a tenth of it, in rad, about ``y``). Folders are written
with :func:`pus6.results.write_results`, exactly as ``pus6 run`` writes them, without a
``scenario.toml`` (the viewer then draws the paper's mechanism). The other recorded signals
are zero, or with ``busy`` slow sines (so that a Parquet file is about as large as a real run's:
constant columns compress to almost nothing).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pus6 import MechanismParameters
from pus6.results import write_results
from pus6.sim.simulation import SIGNALS, SimulationResult

__all__ = ["write_synthetic_results"]


def write_synthetic_results(
    folder: str | Path,
    duration: float = 2.0,
    step: float = 0.01,
    error: float = 1e-3,
    period: float = 2.0,
    format: str = "csv",
    busy: bool = False,
) -> Path:
    """Write a synthetic results folder.

    Parameters
    ----------
    folder : str or pathlib.Path
        Output folder (created).
    duration, step : float
        Time span and sampling period (s).
    error : float
        Constant position error along ``x`` (m); the angle error about ``y`` is ``error / 10`` rad.
    period : float
        Period of the sway (s).
    format : {"csv", "parquet"}
        Format of the time series (:func:`pus6.results.write_results`).
    busy : bool
        Fill the other recorded signals with sines (period ``period``, amplitude 0.01, each column
        its own phase) instead of zeros.

    Returns
    -------
    pathlib.Path
        The folder.
    """
    time = np.arange(round(duration / step) + 1) * step
    phase = 2 * np.pi * time / period
    x_d = np.tile(MechanismParameters.paper().home_pose, (len(time), 1))
    x_d[:, 0] += 0.03 * np.sin(phase)
    x_d[:, 2] += 0.02 * np.sin(2 * phase)
    x_d[:, 4] += 0.1 * np.sin(phase)
    x = x_d.copy()
    x[:, 0] += error
    x[:, 4] += error / 10
    signals = {
        name: 0.01 * np.sin(phase[:, None] + np.arange(k, k + 6)) if busy else np.zeros((len(time), 6))
        for k, name in enumerate(SIGNALS)
    }
    signals.update(x=x, x_d=x_d, tau=10.0 * np.sin(phase[:, None] + np.arange(6)))
    result = SimulationResult(time=time, signals=signals, mode="sampled", step=step, controller="synthetic")
    metrics = {"scenario": "synthetic", "controller_kind": "demo", "samples": len(time), "step_s": step}
    return write_results(folder, result, metrics, scenario_text="", format=format)
