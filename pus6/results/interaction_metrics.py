"""Metrics of a run with the child in the loop (docs/assistance.md, *Metrics*).

:func:`interaction_metrics` reduces the :data:`~pus6.interaction.coupled.CHILD_SIGNALS` of a
:class:`~pus6.sim.simulation.SimulationResult` to a flat, JSON-ready dict (merged into ``metrics.json``);
empty for a run without the child. Over the recorded samples:

``interaction_force_rms_N``, ``interaction_force_peak_N``
    ``sqrt(mean |f|^2)`` and ``max |f|`` of the interaction force on the child (the harness's, true).
``interaction_moment_rms_Nm``
    The same of its moment (N m).
``child_deviation_max_mm``, ``child_deviation_max_deg``
    ``max |y - y_free|`` over the translations (mm) and the angles (deg): how far the robot moved the
    child's pelvis from where the same child walks alone.
``band_fraction``
    After the child's ramp, the fraction of samples whose three pelvis angles all lie within the
    normative mean ± 1 SD at the child's own phase (:func:`pus6.inputs.gait_measured.normative_band`).
``band_entry_stride``
    The first of the child's strides (1-based, by its phase) from which every later complete stride has at
    least :data:`BAND_STRIDE_SHARE` of its samples in the band; None if none.
``assistance_ratio``
    ``int |P_robot| dt / int |P_own| dt``: the absolute work of the harness on the child over that of the
    child's own effort (a documented equivalent of the work ratio: over a periodic stride both net works
    are close to zero).
``phase_error_rms_pct``, ``phase_error_max_pct``
    After the ramp, the robot's gait phase minus the child's, wrapped to ±1/2 cycle, in % of the cycle.
``assistance_gain_final``
    The assist-as-needed gain at the last sample (-).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..inputs.gait_measured import normative_band
from ..interaction import ChildCoupling
from ..interaction.coupled import ASSIST_FIELDS
from ..sim.recording import SimulationResult

__all__ = ["ASSIST_INDEX", "BAND_STRIDE_SHARE", "assistance_ratio", "in_band", "interaction_metrics", "phase_error",
           "stride_index"]

#: Share of a stride's samples in the band for the stride to count as in the band.
BAND_STRIDE_SHARE = 0.9
#: Column of each entry of :data:`~pus6.interaction.coupled.ASSIST_FIELDS` in the ``assist`` signal.
ASSIST_INDEX = {name: i for i, name in enumerate(ASSIST_FIELDS)}


def phase_error(assist: np.ndarray) -> np.ndarray:
    """Robot phase minus child phase (cycles), wrapped to [-1/2, 1/2), from the ``assist`` signal."""
    difference = assist[:, ASSIST_INDEX["robot_phase"]] - assist[:, ASSIST_INDEX["child_phase"]]
    return (difference + 0.5) % 1.0 - 0.5


def assistance_ratio(assist: np.ndarray) -> float | None:
    """``int |P_robot| dt / int |P_own| dt`` over the rows of ``assist`` (module docstring); None without own work."""
    own = np.abs(assist[:, ASSIST_INDEX["own_power"]]).sum()
    return float(np.abs(assist[:, ASSIST_INDEX["robot_power"]]).sum() / own) if own > 0 else None


def stride_index(assist: np.ndarray) -> np.ndarray:
    """The child's stride (0-based) of each sample, from its phase."""
    return np.floor(assist[:, ASSIST_INDEX["child_phase"]]).astype(int)


def in_band(y: np.ndarray, assist: np.ndarray, speed: str) -> np.ndarray:
    """Whether each sample's three pelvis angles lie within the normative mean ± 1 SD at the child's phase."""
    mean, sd = normative_band(speed, assist[:, ASSIST_INDEX["child_phase"]])
    angles = slice(3, 6)
    return (np.abs(y[:, angles] - mean[:, angles]) <= sd[:, angles]).all(axis=1)


def _band_entry(inside: np.ndarray, strides: np.ndarray) -> int | None:
    """:data:`band_entry_stride` (module docstring) from the per-sample flags and stride indices."""
    complete = np.unique(strides)[:-1]  # the last stride is cut by the end of the run
    good = np.array([inside[strides == s].mean() >= BAND_STRIDE_SHARE for s in complete], dtype=bool)
    if good.size == 0 or not good[-1]:
        return None
    bad = np.flatnonzero(~good)
    return int(complete[bad[-1] + 1] + 1) if bad.size else int(complete[0] + 1)


def interaction_metrics(result: SimulationResult, coupling: ChildCoupling | None) -> dict[str, Any]:
    """The metrics of the module docstring; ``{}`` without the child."""
    signals = result.signals
    if coupling is None or "f_int" not in signals or result.time.size == 0:
        return {}
    f, y, assist = signals["f_int"], signals["y"], signals["assist"]
    deviation = np.abs(y - signals["y_free"])
    gait = coupling.gait
    walking = result.time >= gait.ramp_strides * gait.stride_time
    error = phase_error(assist)[walking]
    metrics: dict[str, Any] = {
        "interaction_force_rms_N": float(np.sqrt(np.mean(np.sum(f[:, :3] ** 2, axis=1)))),
        "interaction_force_peak_N": float(np.linalg.norm(f[:, :3], axis=1).max()),
        "interaction_moment_rms_Nm": float(np.sqrt(np.mean(np.sum(f[:, 3:] ** 2, axis=1)))),
        "child_deviation_max_mm": float(1e3 * deviation[:, :3].max()),
        "child_deviation_max_deg": float(math.degrees(deviation[:, 3:].max())),
        "assistance_ratio": assistance_ratio(assist),
        "phase_error_rms_pct": float(100 * np.sqrt(np.mean(error**2))) if error.size else None,
        "phase_error_max_pct": float(100 * np.abs(error).max()) if error.size else None,
        "assistance_gain_final": float(assist[-1, ASSIST_INDEX["gain"]]),
        "band_fraction": None,
        "band_entry_stride": None,
    }
    speed = getattr(gait, "speed", None)
    if speed is not None and walking.any():
        inside = in_band(y[walking], assist[walking], speed)
        metrics["band_fraction"] = float(inside.mean())
        metrics["band_entry_stride"] = _band_entry(inside, stride_index(assist[walking]))
    return metrics
