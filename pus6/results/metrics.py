"""Performance metrics of a closed-loop run, and the numbers the paper reports.

:func:`compute_metrics` reduces a :class:`~pus6.sim.simulation.SimulationResult` to a flat,
JSON-ready dict. With ``e = x - x_d`` the pose error of sample ``k`` (``k = 0 .. N-1``),
axis ``j`` (positions ``j = 1..3`` in m, angles ``j = 4..6`` in rad):

``duration_s``
    ``t[N-1] - t[0]`` (s): simulated time actually recorded (shorter than asked when the run
    stopped early).
``samples``
    ``N``, the number of recorded samples.
``stable``, ``failure``
    From the result: False and the reason when the run stopped early (divergence,
    singularity, non-finite state), else True and ``""``.
``mode``, ``step_s``, ``controller``
    Simulation mode, sampling/recording step (s) and the controller's ``repr``.
``max_abs_error_per_axis``
    ``[max_k |e_kj| for j = 1..6]`` (m, m, m, rad, rad, rad).
``max_abs_position_error_m``
    ``max_{k, j<=3} |e_kj|`` (m): the largest error of one position coordinate (the
    infinity norm, as the paper's "maximum position error").
``max_abs_angle_error_rad``
    ``max_{k, j>=4} |e_kj|`` (rad).
``rms_error_per_axis``
    ``[sqrt(mean_k e_kj^2) for j = 1..6]`` (m, rad).
``rms_position_error_m``, ``rms_angle_error_rad``
    ``sqrt(mean_{k, j in axes} e_kj^2)`` over the three position axes (m) or the three angle
    axes (rad), i.e. the root mean square of all coordinates together.
``max_abs_force_N``, ``max_abs_force_per_actuator_N``
    ``max |tau_ki|`` over samples and actuators (N), and per actuator ``i = 1..6`` (N).
``max_abs_sensing_error_per_axis``, ``max_abs_tracking_error_per_axis``
    With encoder feedback (docs/sensing.md): ``max_k |x_meas - x|`` (what the sensing got
    wrong) and ``max_k |x_meas - x_d|`` (what the controller left of the error it saw) per
    axis (m, rad); ``null`` with exact state feedback.
``max_condition``, ``max_condition_time_s``
    The largest condition number ``kappa`` (-) of the plant's pose in the run
    (:mod:`pus6.model.conditioning`; a pose that stopped the run included) and its time (s);
    ``null`` when the simulator did not record it.
``near_singular_fraction``
    Fraction of the samples (0..1) beyond the plant's warning threshold of ``kappa``
    (``Mechanism.condition_warning``); ``null`` when not recorded.
``force_total_variation_N``
    ``sum_{k=1}^{N-1} sum_{i=1}^{6} |tau_ki - tau_(k-1)i|`` (N): the total variation of the
    commanded forces summed over the six actuators, a measure of chattering. It grows with the
    number of samples for a noisy signal and tends to the integral of ``|d tau/dt|`` for a
    smooth one, so compare runs at the same step.
``supervisor_tripped``, ``supervisor_reason``, ``supervisor_time_s``, ``supervisor_message``
    Only for a run under the safety supervisor (:mod:`pus6.safety`): whether it tripped, the
    reason (``estop``, ``workspace``, ``stroke``, ``rate``, ``force``, ``condition``), the
    sample time of the trip (s) and the sentence that says it all (None / ``""`` if no trip).
``disturbance_steps_s``
    The disturbance step times ``t_s`` (s) strictly inside the recorded time span.
``estimate_settling_times_s``
    One entry per step: the time (s) after ``t_s`` from which the estimation error
    ``max_j |dq_hat_kj - dq_kj|`` stays below 10 % (:data:`SETTLING_FRACTION`) of the size of
    the step of ``dq``, ``max_j |dq_(a)j - dq_(b)j|`` with ``b`` the last sample before
    ``t_s`` and ``a`` the first sample after it (a sample exactly at ``t_s``, whose wrench
    depends on whether the window is open or closed there, is skipped), until the next step
    (or the end of the run). The stretch examined runs from the first sample at or after
    ``t_s`` to the last sample before the next step; the time is measured to the first
    sample of its final run of in-band samples (0 if the error never leaves the band).
    ``null`` when the error is not in the band at the end of the stretch, or the step of
    ``dq`` is zero.
``estimate_settling_time_s``
    The largest entry of ``estimate_settling_times_s`` (s); ``null`` when there are no steps
    or any entry is ``null``.
``force_limit_N``
    The actuator force limit per actuator (N) given to :func:`compute_metrics`, ``null``
    without one (an infinite entry is written as ``null`` too).
``saturated_fraction``, ``saturated_fraction_per_actuator``
    Fraction of the samples (0..1) in which at least one actuator (or actuator ``i``) is at
    its force limit, ``|tau_ki| >= (1 - 1e-9) limit_i``; 0 without a limit. When a run that
    stopped early was saturated, ``failure`` ends with the fraction (the likely cause).

:data:`PAPER_REPORTED` holds the values Niu et al. report for Section 5.2 (SPEC.md §6), keyed
by scenario name, with the same keys, for :func:`comparison_rows`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..safety import supervisor_metrics
from ..sim.simulation import SimulationResult

__all__ = [
    "compute_metrics",
    "settling_times",
    "comparison_rows",
    "paper_comparable",
    "PAPER_REPORTED",
    "PAPER_DURATION_S",
    "SETTLING_FRACTION",
]

#: Settling band: fraction of the step of ``dq`` the estimation error must stay below.
SETTLING_FRACTION = 0.10
#: Samples within this relative distance of a step time count as "at" the step (-).
TIME_TOLERANCE = 1e-9

#: Metrics computed from the signals (None when a run has no samples).
SIGNAL_METRICS = (
    "max_abs_error_per_axis",
    "max_abs_position_error_m",
    "max_abs_angle_error_rad",
    "rms_error_per_axis",
    "rms_position_error_m",
    "rms_angle_error_rad",
    "max_abs_force_N",
    "max_abs_force_per_actuator_N",
    "force_total_variation_N",
    "estimate_settling_time_s",
    "max_abs_sensing_error_per_axis",
    "max_abs_tracking_error_per_axis",
)

#: Results reported by the paper for Section 5.2 (Simulink, sampled every 0.01 s), SPEC.md §6.
PAPER_REPORTED: dict[str, dict[str, float]] = {
    "paper-case1": {"max_abs_position_error_m": 0.0045, "max_abs_angle_error_rad": 0.001},
    "paper-case2": {
        "max_abs_position_error_m": 0.004,
        "max_abs_angle_error_rad": 0.006,
        "estimate_settling_time_s": 0.5,
    },
}

#: Duration of the paper's Section 5.2 runs (s); other durations are not compared with it.
PAPER_DURATION_S = 50.0
#: A force within this relative distance of its limit counts as saturated (-).
SATURATION_TOLERANCE = 1e-9

#: Metrics shown by :func:`comparison_rows`: key and label with unit.
COMPARED: tuple[tuple[str, str], ...] = (
    ("max_abs_position_error_m", "max |position error| (m)"),
    ("max_abs_angle_error_rad", "max |angle error| (rad)"),
    ("rms_position_error_m", "rms position error (m)"),
    ("rms_angle_error_rad", "rms angle error (rad)"),
    ("max_abs_force_N", "max |force| (N)"),
    ("force_total_variation_N", "force total variation (N)"),
    ("estimate_settling_time_s", "estimate settling time (s)"),
)


def settling_times(
    time: np.ndarray,
    estimate: np.ndarray,
    truth: np.ndarray,
    step_times: Sequence[float],
    fraction: float = SETTLING_FRACTION,
) -> list[float | None]:
    """Settling time of ``estimate`` onto ``truth`` after each step (see the module docstring).

    Parameters
    ----------
    time : numpy.ndarray, shape (N,)
        Sample times (s), increasing.
    estimate, truth : numpy.ndarray, shape (N, m)
        The estimate (``dq_hat``) and the true signal (``dq``), any common unit.
    step_times : sequence of float
        Step times (s), increasing, strictly inside ``(time[0], time[-1])``.
    fraction : float
        Settling band as a fraction of the step size of ``truth``.

    Returns
    -------
    list of float or None
        Per step, the settling time (s) or None (not settled, or a zero step).
    """
    error = np.max(np.abs(estimate - truth), axis=1)
    steps = np.asarray(step_times, dtype=float)
    tol = TIME_TOLERANCE * max(1.0, float(abs(time[-1])))
    before = np.searchsorted(time, steps - tol, side="left") - 1  # last sample before the step
    after = np.searchsorted(time, steps + tol, side="right")  # first sample after it
    starts = np.searchsorted(time, steps - tol, side="left")  # first sample at or after it
    ends = [*starts[1:], time.size]
    out: list[float | None] = []
    for t_s, b, a, start, end in zip(steps, before, after, starts, ends):
        jump = float(np.max(np.abs(truth[a] - truth[b]))) if b >= 0 and a < time.size else 0.0
        inside = error[start:end] < fraction * jump
        if jump == 0.0 or inside.size == 0 or not inside[-1]:
            out.append(None)
            continue
        outside = np.flatnonzero(~inside)
        first = start + (outside[-1] + 1 if outside.size else 0)
        out.append(float(time[first] - t_s))
    return out


def compute_metrics(
    result: SimulationResult, step_times: Sequence[float] = (), force_limit: ArrayLike | None = None
) -> dict[str, Any]:
    """The metrics of the module docstring for one run.

    Parameters
    ----------
    result : SimulationResult
        The run.
    step_times : sequence of float
        Times (s) at which the disturbance jumps (e.g. ``scenario.step_times``); those not
        strictly inside the recorded span are ignored.
    force_limit : float or array_like, shape (6,), optional
        The actuator force limit the controller applied (N), for the saturation metrics.

    Returns
    -------
    dict
        JSON-ready (floats, ints, bools, strings, lists, None). A run that stopped before its
        first sample has ``samples = 0`` and None for every signal metric.
    """
    time = result.time
    limit = None if force_limit is None else np.broadcast_to(np.asarray(force_limit, dtype=float), (6,))
    saturated = (
        np.zeros((time.size, 6), dtype=bool)
        if limit is None
        else np.abs(result.signals["tau"]) >= (1.0 - SATURATION_TOLERANCE) * limit
    )
    any_saturated = float(saturated.any(axis=1).mean()) if time.size else 0.0
    failure = result.failure
    if failure and any_saturated > 0.0:
        failure += f" (actuators at their force limit in {100.0 * any_saturated:.3g} % of the samples)"
    summary = {
        "duration_s": float(time[-1] - time[0]) if time.size else 0.0,
        "samples": int(time.size),
        "stable": bool(result.stable),
        "failure": failure,
        "mode": result.mode,
        "step_s": float(result.step),
        "controller": result.controller,
        "max_condition": _finite_or_none(result.max_condition),
        "max_condition_time_s": result.max_condition_time,
        "near_singular_fraction": (
            None if result.near_singular_samples is None else result.near_singular_samples / max(time.size, 1)
        ),
        "force_limit_N": None if limit is None else limit.tolist(),
        "saturated_fraction": any_saturated,
        "saturated_fraction_per_actuator": saturated.mean(axis=0).tolist() if time.size else [0.0] * 6,
        **supervisor_metrics(result.supervisor_event, result.supervised),
    }
    if time.size == 0:
        return {**summary, **dict.fromkeys(SIGNAL_METRICS), "disturbance_steps_s": [], "estimate_settling_times_s": []}
    error = result.signals["x"] - result.signals["x_d"]
    tau = result.signals["tau"]
    abs_error = np.abs(error)
    steps = sorted(float(t) for t in step_times if time[0] < t < time[-1])
    settling = settling_times(time, result.signals["dq_hat"], result.signals["dq"], steps)
    finite = [t for t in settling if t is not None]
    return {
        **summary,
        "max_abs_error_per_axis": abs_error.max(axis=0).tolist(),
        "max_abs_position_error_m": float(abs_error[:, :3].max()),
        "max_abs_angle_error_rad": float(abs_error[:, 3:].max()),
        "rms_error_per_axis": np.sqrt(np.mean(error**2, axis=0)).tolist(),
        "rms_position_error_m": float(np.sqrt(np.mean(error[:, :3] ** 2))),
        "rms_angle_error_rad": float(np.sqrt(np.mean(error[:, 3:] ** 2))),
        "max_abs_force_N": float(np.abs(tau).max()),
        "max_abs_force_per_actuator_N": np.abs(tau).max(axis=0).tolist(),
        "force_total_variation_N": float(np.abs(np.diff(tau, axis=0)).sum()),
        "disturbance_steps_s": steps,
        "estimate_settling_times_s": settling,
        "estimate_settling_time_s": max(finite) if steps and len(finite) == len(settling) else None,
        **_sensing_metrics(result.signals),
    }


def _sensing_metrics(signals: dict[str, np.ndarray]) -> dict[str, list[float] | None]:
    """Sensing and tracking parts of the error (module docstring); None without ``x_meas``."""
    if "x_meas" not in signals:
        return {"max_abs_sensing_error_per_axis": None, "max_abs_tracking_error_per_axis": None}
    x_meas = signals["x_meas"]
    return {
        "max_abs_sensing_error_per_axis": np.abs(x_meas - signals["x"]).max(axis=0).tolist(),
        "max_abs_tracking_error_per_axis": np.abs(x_meas - signals["x_d"]).max(axis=0).tolist(),
    }


def _finite_or_none(value: float | None) -> float | None:
    """A float for JSON: None for a missing or non-finite (NaN, inf) value."""
    return None if value is None or not np.isfinite(value) else float(value)


def paper_comparable(metrics: dict[str, Any]) -> bool:
    """Whether a run's metrics can stand next to the paper's numbers: a scenario of
    :data:`PAPER_REPORTED` that ran its whole :data:`PAPER_DURATION_S`."""
    return (
        metrics.get("scenario") in PAPER_REPORTED
        and bool(metrics.get("stable"))
        and abs(float(metrics.get("duration_s", 0.0)) - PAPER_DURATION_S) <= 1e-9 * PAPER_DURATION_S
    )


def comparison_rows(metrics: dict[str, Any], scenario_name: str) -> list[tuple[str, Any, Any]]:
    """Rows ``(label with unit, this run's value, the paper's value or None)`` for a table.

    Parameters
    ----------
    metrics : dict
        From :func:`compute_metrics`.
    scenario_name : str
        Looked up in :data:`PAPER_REPORTED` (no paper values for other names).
    """
    paper = PAPER_REPORTED.get(scenario_name, {})
    return [(label, metrics.get(key), paper.get(key)) for key, label in COMPARED]
