"""Tests of pus6.results.metrics on synthetic results whose metrics are known in closed form."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pus6.results.metrics import (
    PAPER_REPORTED,
    SIGNAL_METRICS,
    comparison_rows,
    compute_metrics,
    settling_times,
)
from pus6.sim.simulation import SIGNALS, SimulationResult

DT = 1.0 / 400.0


def synthetic(time: np.ndarray, **signals: np.ndarray) -> SimulationResult:
    """A result with the given signals (N, 6) and zeros for the others."""
    full = {name: np.zeros((time.size, 6)) for name in SIGNALS}
    full.update(signals)
    return SimulationResult(time=time, signals=full, mode="sampled", step=DT, controller="synthetic")


def sinusoid_error_result() -> tuple[SimulationResult, np.ndarray]:
    """Error e_j = A_j sin(2 pi t) over two whole periods, sampled 400 times per period
    (the peaks t = 0.25 + k/2 are samples); x_d is an arbitrary motion."""
    time = np.arange(800) * DT
    amplitude = np.array([0.004, 0.001, 0.002, 0.0005, 0.003, 0.0001])
    x_d = np.column_stack([np.cos(time) * (j + 1) for j in range(6)])
    return synthetic(time, x_d=x_d, x=x_d + np.outer(np.sin(2 * np.pi * time), amplitude)), amplitude


def test_error_metrics_of_a_known_sinusoid():
    result, amplitude = sinusoid_error_result()
    m = compute_metrics(result)
    np.testing.assert_allclose(m["max_abs_error_per_axis"], amplitude, rtol=1e-12)
    assert m["max_abs_position_error_m"] == pytest.approx(0.004, rel=1e-12)
    assert m["max_abs_angle_error_rad"] == pytest.approx(0.003, rel=1e-12)
    # mean of sin^2 over whole periods on a uniform grid is exactly 1/2
    np.testing.assert_allclose(m["rms_error_per_axis"], amplitude / math.sqrt(2), rtol=1e-10)
    assert m["rms_position_error_m"] == pytest.approx(math.sqrt(np.sum(amplitude[:3] ** 2) / 6), rel=1e-10)
    assert m["rms_angle_error_rad"] == pytest.approx(math.sqrt(np.sum(amplitude[3:] ** 2) / 6), rel=1e-10)


def test_force_metrics_of_known_ramps_and_chatter():
    time = np.arange(101) * 0.01  # 0 .. 1 s
    slopes = np.array([10.0, -20.0, 5.0, 0.0, 1.0, -3.0])  # N/s
    ramps = np.outer(time, slopes) + 7.0
    m = compute_metrics(synthetic(time, tau=ramps))
    # tau goes from 7 N to 7 + slope N: [17, -13, 12, 7, 8, 4] N at t = 1 s
    np.testing.assert_allclose(m["max_abs_force_per_actuator_N"], [17.0, 13.0, 12.0, 7.0, 8.0, 7.0], rtol=1e-12)
    assert m["max_abs_force_N"] == pytest.approx(17.0, rel=1e-12)
    # total variation of a monotone ramp = |slope| * duration, summed over actuators
    assert m["force_total_variation_N"] == pytest.approx(np.abs(slopes).sum() * 1.0, rel=1e-12)

    chatter = np.outer((-1.0) ** np.arange(101), np.arange(1, 7))  # +-i N every sample
    m = compute_metrics(synthetic(time, tau=chatter))
    assert m["force_total_variation_N"] == pytest.approx(100 * 2 * 21)


def test_summary_keys_pass_through():
    time = np.arange(11) * 0.1
    result = synthetic(time)
    result.stable, result.failure = False, "diverged at t = 1 s"
    m = compute_metrics(result)
    assert (m["duration_s"], m["samples"], m["stable"], m["failure"]) == (pytest.approx(1.0), 11, False, result.failure)
    assert (m["mode"], m["step_s"], m["controller"]) == ("sampled", DT, "synthetic")
    json.dumps(m, allow_nan=False)  # JSON-ready


def test_a_run_without_samples_gives_none():
    m = compute_metrics(synthetic(np.zeros(0)), step_times=[1.0])
    assert m["samples"] == 0
    assert all(m[key] is None for key in SIGNAL_METRICS)


# ---------------------------------------------------------------- settling time
def step_response(time, t_s, jump, tau_c):
    """dq jumps by ``jump`` (6,) at t_s; dq_hat follows with a first-order lag tau_c (s)."""
    on = time > t_s
    dq = np.outer(on, jump)
    dq_hat = np.outer(on * (1.0 - np.exp(-(time - t_s) / tau_c)), jump)
    return dq, dq_hat


def test_settling_of_a_first_order_lag():
    time = np.arange(3001) * 1e-3
    jump = np.array([2.0, 0.5, 2.0, -4.0, 1.0, 1.5])
    dq, dq_hat = step_response(time, 1.0, jump, tau_c=0.1)
    m = compute_metrics(synthetic(time, dq=dq, dq_hat=dq_hat), step_times=[1.0])
    # error max_j |jump_j| exp(-t/tau) < 0.1 max_j |jump_j|  <=>  t > tau ln 10
    expected = 0.1 * math.log(10.0)
    assert m["disturbance_steps_s"] == [1.0]
    assert m["estimate_settling_times_s"][0] == pytest.approx(expected, abs=1e-3)
    assert m["estimate_settling_time_s"] == m["estimate_settling_times_s"][0]


def test_settling_of_a_window_up_and_down_with_the_step_instant_sampled():
    time = np.arange(4001) * 1e-3  # 1.0 and 2.0 are samples
    jump = np.array([5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    up, up_hat = step_response(time, 1.0, jump, tau_c=0.05)
    down, down_hat = step_response(time, 2.0, -jump, tau_c=0.2)
    dq = up + down
    dq_hat = up_hat + down_hat
    dq[2000] = 0.0  # at t = 2.0 the window is already closed (strict): the sample holds the new value
    times = settling_times(time, dq_hat, dq, [1.0, 2.0])
    assert times[0] == pytest.approx(0.05 * math.log(10.0), abs=1e-3)
    assert times[1] == pytest.approx(0.2 * math.log(10.0), abs=1e-3)
    m = compute_metrics(synthetic(time, dq=dq, dq_hat=dq_hat), step_times=[2.0, 1.0, 7.0])  # 7 s is outside
    assert m["disturbance_steps_s"] == [1.0, 2.0]
    assert m["estimate_settling_time_s"] == pytest.approx(max(times))


def test_an_estimate_that_never_settles_gives_none():
    time = np.arange(2001) * 1e-3
    dq, dq_hat = step_response(time, 1.0, np.ones(6), tau_c=10.0)
    m = compute_metrics(synthetic(time, dq=dq, dq_hat=dq_hat), step_times=[1.0])
    assert m["estimate_settling_times_s"] == [None]
    assert m["estimate_settling_time_s"] is None


def test_an_estimate_always_in_the_band_settles_at_the_step():
    time = np.arange(2001) * 1e-3
    dq, _ = step_response(time, 1.0, np.ones(6), tau_c=1.0)
    assert settling_times(time, dq + 0.01, dq, [1.0]) == [0.0]


def test_no_steps_gives_none():
    m = compute_metrics(synthetic(np.arange(10) * 0.1))
    assert m["disturbance_steps_s"] == [] and m["estimate_settling_times_s"] == []
    assert m["estimate_settling_time_s"] is None


# ---------------------------------------------------------------- paper numbers
def test_paper_reported_numbers_follow_spec():
    assert PAPER_REPORTED["paper-case1"] == {"max_abs_position_error_m": 0.0045, "max_abs_angle_error_rad": 0.001}
    assert PAPER_REPORTED["paper-case2"] == {
        "max_abs_position_error_m": 0.004,
        "max_abs_angle_error_rad": 0.006,
        "estimate_settling_time_s": 0.5,
    }


def test_comparison_rows_pair_run_and_paper_values():
    result, _ = sinusoid_error_result()
    rows = {label: (ours, paper) for label, ours, paper in comparison_rows(compute_metrics(result), "paper-case1")}
    assert rows["max |position error| (m)"] == (pytest.approx(0.004), 0.0045)
    assert rows["estimate settling time (s)"] == (None, None)
    assert all(paper is None for _, _, paper in comparison_rows(compute_metrics(result), "my-scenario"))
