"""Clinical metrics of a closed-loop run: errors per clinical axis, gait phase lag, per-cycle
statistics, and the actuators' peak speed and force against their limits.

:func:`clinical_metrics` reduces a :class:`~pus6.sim.simulation.SimulationResult` and its desired
trajectory to a flat, JSON-ready dict (merged into ``metrics.json`` by
:func:`pus6.results.save_run`). The clinical axes are :data:`pus6.inputs.gait.AXES` in pose order
(``px`` lateral, ``py`` vertical, ``pz`` anteroposterior, ``alpha`` tilt, ``beta`` rotation,
``gamma`` obliquity; docs/conventions.md); ``<unit>`` is ``mm`` for the translations and
``deg`` for the angles. With ``e = x - x_d``:

``max_abs_error_<axis>_<unit>``, ``rms_error_<axis>_<unit>``
    ``max_k |e_kj|`` and ``sqrt(mean_k e_kj^2)`` of each axis, every run.
``peak_slider_speed_m_s``, ``peak_slider_speed_per_actuator_m_s``
    ``max_k |d_dot_ki|`` (m/s) with ``d_dot`` the second-order finite difference of the
    recorded slider positions (:func:`numpy.gradient`; the error is ``O(h^2 d''')``: 1e-4
    relative to the exact ``J(x) x_dot`` for a 0.6 s stride at ``h = 1 ms``, from the CSV as
    well as in memory); ``null`` with fewer than two samples.
``slider_speed_limit_m_s``, ``peak_slider_speed_ratio``
    The limit given (m/s) and ``max_i peak_i / limit_i`` (-); ``null`` without a limit.
``peak_force_ratio``
    ``max_i max_k |tau_ki| / limit_i`` (-) over the actuators with a finite force limit;
    ``null`` without one. 1 means the actuators reached their limit.

Only when the trajectory is a :class:`~pus6.inputs.gait.GaitTrajectory` (period ``T`` =
``stride_time``), over the whole strides after the amplitude ramp (stride ``c`` spans
``[t_r + c T, t_r + (c + 1) T)``, ``t_r = ramp_strides T``, as many as the record covers):

``stride_time_s``, ``gait_cycles``, ``gait_cycles_start_s``
    ``T`` (s), the number of whole strides ``n`` and ``t_r`` (s).
``cycle_max_abs_error_<axis>_<unit>``
    ``max |e_kj|`` over the samples of each stride (a list of ``n`` values).
``cycle_max_abs_error_<axis>_<unit>_mean``, ``..._worst``
    Their mean and largest value; ``null`` when ``n = 0``.
``phase_lag_<angle>_percent``
    For tilt, rotation and obliquity: how far the actual angle lags behind the desired one, in
    % of the gait cycle (negative: it leads). Both are fitted by least squares over the ``n``
    strides with a mean and the harmonics ``1 .. HARMONICS_FITTED`` of the stride frequency;
    at the desired angle's dominant harmonic ``k`` (the largest amplitude; tilt moves mostly
    at ``k = 2``, rotation and obliquity at ``k = 1``) the lag is
    ``wrap(phi_d - phi_a) / (2 pi k) * 100`` with ``wrap`` into ``(-pi, pi]``, so it is
    unambiguous within ``+-50 / k`` %. ``null`` when ``n = 0`` or the desired angle does not
    move (dominant amplitude below :data:`MOTION_TOLERANCE_RAD`).

Why the phase of the dominant harmonic rather than the peak of a cross-correlation: it has no
sample-grid resolution limit (a 1 ms step is 0.1 % of a 1 s stride, the size of the 1 % target
the lag is judged against) and needs no interpolation; it ignores the parts of the error at
other frequencies (noise, chattering, other harmonics), which a cross-correlation would mix
into the lag; and it is what a clinician reads as the timing of the pelvic motion. For a pure
delay ``delta`` of the whole motion it returns ``delta / T * 100`` exactly, whichever harmonic
dominates.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..inputs.gait import ANGLE_AXES, AXES, GaitTrajectory
from ..inputs.trajectories import Trajectory
from ..sim.simulation import SimulationResult

__all__ = ["clinical_metrics", "axis_keys", "phase_lags", "HARMONICS_FITTED", "MOTION_TOLERANCE_RAD"]

#: Harmonics of the stride frequency fitted for the phase lag.
HARMONICS_FITTED = 8
#: A desired angle whose dominant harmonic is smaller than this (rad) has no phase lag.
MOTION_TOLERANCE_RAD = 1e-9
#: Samples within this fraction of a stride of a cycle end count as covering it (-).
_CYCLE_TOLERANCE = 1e-9


def axis_keys(prefix: str) -> list[tuple[str, float]]:
    """``(f"{prefix}_<axis>_<unit>", factor)`` per pose axis: the metric key and the factor from
    SI (m, rad) to the clinical unit (mm, deg)."""
    return [
        (f"{prefix}_{axis}_deg", math.degrees(1.0)) if axis in ANGLE_AXES else (f"{prefix}_{axis}_mm", 1e3)
        for axis in AXES
    ]


def clinical_metrics(
    result: SimulationResult,
    trajectory: Trajectory | None = None,
    force_limit: ArrayLike | None = None,
    slider_speed_limit: ArrayLike | None = None,
) -> dict[str, Any]:
    """The metrics of the module docstring for one run.

    Parameters
    ----------
    result : SimulationResult
        The run (uses ``x``, ``x_d``, ``d`` and ``tau``).
    trajectory : Trajectory, optional
        The desired trajectory; the cycle-based metrics only for a GaitTrajectory.
    force_limit : float or array_like, shape (6,), optional
        Actuator force limit per actuator (N).
    slider_speed_limit : float or array_like, shape (6,), optional
        Slider speed limit per actuator (m/s).

    Returns
    -------
    dict
        JSON-ready; None for every signal metric of a run with no samples.
    """
    time = result.time
    out: dict[str, Any] = {}
    error = result.signals["x"] - result.signals["x_d"] if time.size else np.zeros((0, 6))
    for j, (key, factor) in enumerate(axis_keys("max_abs_error")):
        out[key] = float(np.abs(error[:, j]).max() * factor) if time.size else None
    for j, (key, factor) in enumerate(axis_keys("rms_error")):
        out[key] = float(np.sqrt(np.mean(error[:, j] ** 2)) * factor) if time.size else None
    out.update(_actuator_peaks(result, force_limit, slider_speed_limit))
    if isinstance(trajectory, GaitTrajectory):
        out.update(_cycle_metrics(result, trajectory))
    return out


def _limits(value: ArrayLike | None, name: str) -> np.ndarray | None:
    """A per-actuator limit (6,), or None; raises InputError for a limit that is not > 0."""
    if value is None:
        return None
    limit = np.broadcast_to(np.asarray(value, dtype=float), (6,))
    if not np.all(limit > 0):
        raise InputError(f"{name} must be > 0 for every actuator, got {limit.tolist()}")
    return limit


def _ratio(peaks: np.ndarray, limit: np.ndarray | None) -> float | None:
    """``max_i peaks_i / limit_i`` over the finite limits; None without one."""
    if limit is None or not np.isfinite(limit).any():
        return None
    finite = np.isfinite(limit)
    return float(np.max(peaks[finite] / limit[finite]))


def _actuator_peaks(
    result: SimulationResult, force_limit: ArrayLike | None, slider_speed_limit: ArrayLike | None
) -> dict[str, Any]:
    """Peak slider speed (m/s) and the peak speed and force ratios to their limits."""
    speed_limit = _limits(slider_speed_limit, "slider_speed_limit")
    force = _limits(force_limit, "force_limit")
    time = result.time
    out: dict[str, Any] = {
        "peak_slider_speed_m_s": None,
        "peak_slider_speed_per_actuator_m_s": None,
        "slider_speed_limit_m_s": None if speed_limit is None else speed_limit.tolist(),
        "peak_slider_speed_ratio": None,
        "peak_force_ratio": None,
    }
    if time.size:
        out["peak_force_ratio"] = _ratio(np.abs(result.signals["tau"]).max(axis=0), force)
    if time.size >= 2:
        speed = np.abs(np.gradient(result.signals["d"], time, axis=0)).max(axis=0)
        out["peak_slider_speed_m_s"] = float(speed.max())
        out["peak_slider_speed_per_actuator_m_s"] = speed.tolist()
        out["peak_slider_speed_ratio"] = _ratio(speed, speed_limit)
    return out


def _cycle_metrics(result: SimulationResult, trajectory: GaitTrajectory) -> dict[str, Any]:
    """Stride time, whole strides after the ramp, per-stride max errors and the phase lags."""
    time, period = result.time, trajectory.stride_time
    start = trajectory.ramp_strides * period
    span = (time[-1] - start) / period if time.size else -1.0
    cycles = max(0, math.floor(span + _CYCLE_TOLERANCE))
    out: dict[str, Any] = {"stride_time_s": period, "gait_cycles": cycles, "gait_cycles_start_s": start}
    bounds = start + period * np.arange(cycles + 1)
    # Stride c holds the samples in [bounds[c], bounds[c+1]).
    edges = np.searchsorted(time, bounds - _CYCLE_TOLERANCE * period, side="left")
    error = np.abs(result.signals["x"] - result.signals["x_d"]) if time.size else np.zeros((0, 6))
    for j, (key, factor) in enumerate(axis_keys("cycle_max_abs_error")):
        per_cycle = [float(error[a:b, j].max() * factor) for a, b in zip(edges[:-1], edges[1:]) if b > a]
        out[key] = per_cycle
        out[f"{key}_mean"] = float(np.mean(per_cycle)) if per_cycle else None
        out[f"{key}_worst"] = max(per_cycle) if per_cycle else None
    window = slice(edges[0], edges[-1]) if cycles else slice(0, 0)
    lags = phase_lags(time[window], result.signals["x"][window], result.signals["x_d"][window], period)
    for axis, lag in zip(ANGLE_AXES, lags):
        out[f"phase_lag_{axis}_percent"] = lag
    return out


def phase_lags(
    time: np.ndarray, actual: np.ndarray, desired: np.ndarray, period: float
) -> list[float | None]:
    """Phase lag (% of ``period``) of each pelvic angle at its dominant harmonic (module docstring).

    Parameters
    ----------
    time : numpy.ndarray, shape (N,)
        Sample times (s) covering whole periods.
    actual, desired : numpy.ndarray, shape (N, 6)
        Actual and desired poses (m, rad); the angles (columns 4-6) are used.
    period : float
        The gait cycle (s).

    Returns
    -------
    list of float or None
        Tilt, rotation, obliquity: the lag (%), positive when the actual angle is late; None
        when there are too few samples or the desired angle does not move.
    """
    orders = np.arange(1, HARMONICS_FITTED + 1)
    if time.size <= 2 * HARMONICS_FITTED + 1:
        return [None] * len(ANGLE_AXES)
    phase = 2 * math.pi * np.outer(time, orders) / period
    design = np.hstack([np.ones((time.size, 1)), np.cos(phase), np.sin(phase)])
    coefficients = np.linalg.lstsq(design, np.hstack([actual[:, 3:], desired[:, 3:]]), rcond=None)[0]
    cos_part, sin_part = coefficients[1 : 1 + orders.size], coefficients[1 + orders.size :]
    # a cos + b sin = A sin(theta + phi) with phi = atan2(a, b)
    amplitude = np.hypot(cos_part, sin_part)
    phi = np.arctan2(cos_part, sin_part)
    lags: list[float | None] = []
    for j in range(len(ANGLE_AXES)):
        desired_col, actual_col = 3 + j, j
        k = int(np.argmax(amplitude[:, desired_col]))
        if amplitude[k, desired_col] < MOTION_TOLERANCE_RAD:
            lags.append(None)
            continue
        shift = phi[k, desired_col] - phi[k, actual_col]
        wrapped = math.pi - (math.pi - shift) % (2 * math.pi)
        lags.append(100.0 * wrapped / (2 * math.pi * orders[k]))
    return lags
