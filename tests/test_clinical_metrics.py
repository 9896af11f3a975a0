"""Tests of pus6.results.clinical_metrics: per-axis errors in mm and degrees, the gait phase lag, the
per-stride statistics, the actuator peaks against their limits, and a real gait run."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pus6.cli import main
from pus6.errors import InputError
from pus6.inputs.gait import GaitTrajectory, gait_preset
from pus6.results import load_results
from pus6.results.clinical_metrics import clinical_metrics
from pus6.scenario import load_scenario
from pus6.sim.simulation import SIGNALS, SimulationResult

STEP = 1e-3


def make_result(time: np.ndarray, **signals: np.ndarray) -> SimulationResult:
    """A result with the given signals and zeros for the others."""
    full = {name: np.zeros((time.size, 6)) for name in SIGNALS}
    full.update(signals)
    return SimulationResult(time=time, signals=full, mode="sampled", step=STEP, controller="test")


def delayed_run(traj: GaitTrajectory, delay: float, duration: float) -> SimulationResult:
    """The desired motion of ``traj`` and an actual motion that is the same, ``delay`` s late."""
    time = np.arange(0.0, duration + STEP / 2, STEP)
    return make_result(time, x=traj.evaluate(np.maximum(time - delay, 0.0)).x, x_d=traj.evaluate(time).x)


@pytest.mark.parametrize("delay", [0.012, -0.004, 0.0003])
def test_a_pure_delay_gives_its_phase_lag_in_percent_of_the_cycle_on_every_angle(delay):
    traj = gait_preset("free", age=7)  # tilt at twice the stride frequency, rotation and obliquity at it
    metrics = clinical_metrics(delayed_run(traj, delay, 6.0), traj)
    expected = 100.0 * delay / traj.stride_time
    for angle in ("tilt", "rotation", "obliquity"):
        assert metrics[f"phase_lag_{angle}_percent"] == pytest.approx(expected, abs=1e-6), angle


def test_the_lag_is_null_for_an_angle_that_does_not_move():
    traj = gait_preset("free")
    time = np.arange(0.0, 4.0 + STEP / 2, STEP)
    x_d = traj.evaluate(time).x
    x_d[:, 4] = 0.0  # the rotation does not move
    metrics = clinical_metrics(make_result(time, x=x_d.copy(), x_d=x_d), traj)
    assert metrics["phase_lag_rotation_percent"] is None
    assert metrics["phase_lag_tilt_percent"] == pytest.approx(0.0, abs=1e-9)


def test_sinusoidal_errors_give_their_peak_and_rms_in_mm_and_degrees():
    time = np.arange(0.0, 1.0, STEP)  # 1000 samples: 5 whole periods of the 5 Hz error
    wave = np.sin(2 * math.pi * 5.0 * time + 0.3)
    amplitudes_si = np.array([2e-3, 0.5e-3, 1e-3, math.radians(0.2), math.radians(0.05), math.radians(1.0)])
    x_d = np.tile([0.0, 0.42, 0.0, 0.1, 0.0, 0.0], (time.size, 1))
    metrics = clinical_metrics(make_result(time, x=x_d + np.outer(wave, amplitudes_si), x_d=x_d))
    expected = {"lateral_mm": 2.0, "vertical_mm": 0.5, "anteroposterior_mm": 1.0,
                "tilt_deg": 0.2, "rotation_deg": 0.05, "obliquity_deg": 1.0}
    for key, amplitude in expected.items():
        # 200 samples per period: the largest sample is within 1 - cos(pi/200) of the peak
        assert metrics[f"max_abs_error_{key}"] == pytest.approx(amplitude, rel=2e-4), key
        assert metrics[f"rms_error_{key}"] == pytest.approx(amplitude / math.sqrt(2), rel=1e-9), key
    assert "gait_cycles" not in metrics and "phase_lag_tilt_percent" not in metrics  # not a gait trajectory


def test_per_cycle_statistics_on_a_constructed_error():
    traj = gait_preset("free", ramp_strides=1.0)
    period = traj.stride_time
    time = np.arange(0.0, 4.6 * period, STEP)  # ramp stride, 3 whole strides, part of a fourth
    x_d = traj.evaluate(time).x
    error = np.zeros_like(x_d)
    peaks_mm = [1.0, 3.0, 2.0]
    phase = (time / period) % 1.0
    for c, peak in enumerate(peaks_mm):
        inside = (time >= (1 + c) * period) & (time < (2 + c) * period)
        error[inside, 0] = -peak * 1e-3 * np.sin(math.pi * phase[inside]) ** 2  # peak mid-stride
    error[time < period, 0] = 10e-3  # the ramp stride does not count
    error[time >= 4 * period, 0] = 7e-3  # nor does the partial stride at the end
    error[:, 3] = math.radians(0.1)
    metrics = clinical_metrics(make_result(time, x=x_d + error, x_d=x_d), traj)
    assert metrics["gait_cycles"] == 3
    assert metrics["stride_time_s"] == period and metrics["gait_cycles_start_s"] == pytest.approx(period)
    np.testing.assert_allclose(metrics["cycle_max_abs_error_lateral_mm"], peaks_mm, rtol=1e-4)
    assert metrics["cycle_max_abs_error_lateral_mm_mean"] == pytest.approx(2.0, rel=1e-4)
    assert metrics["cycle_max_abs_error_lateral_mm_worst"] == pytest.approx(3.0, rel=1e-4)
    np.testing.assert_allclose(metrics["cycle_max_abs_error_tilt_deg"], [0.1] * 3, rtol=1e-12)
    assert metrics["cycle_max_abs_error_vertical_mm_worst"] == 0.0
    assert metrics["max_abs_error_lateral_mm"] == pytest.approx(10.0)  # the whole run counts here


def test_a_run_shorter_than_the_ramp_has_no_cycles_and_no_lag():
    traj = gait_preset("free")
    time = np.arange(0.0, 1.0, STEP)
    x_d = traj.evaluate(time).x
    metrics = clinical_metrics(make_result(time, x=x_d, x_d=x_d), traj)
    assert metrics["gait_cycles"] == 0 and metrics["cycle_max_abs_error_tilt_deg"] == []
    assert metrics["cycle_max_abs_error_tilt_deg_worst"] is None and metrics["phase_lag_tilt_percent"] is None


def test_peak_slider_speed_and_force_against_their_limits():
    time = np.arange(0.0, 0.5, STEP)
    speeds = np.array([0.01, -0.02, 0.03, 0.04, -0.06, 0.05])
    d = 0.1 + np.outer(time, speeds)
    tau = np.tile([10.0, -20.0, 30.0, 45.0, -50.0, 60.0], (time.size, 1))
    plain = clinical_metrics(make_result(time, d=d, tau=tau))
    assert plain["peak_slider_speed_m_s"] == pytest.approx(0.06, rel=1e-9)
    np.testing.assert_allclose(plain["peak_slider_speed_per_actuator_m_s"], np.abs(speeds), rtol=1e-9)
    assert plain["peak_slider_speed_ratio"] is None and plain["peak_force_ratio"] is None
    limited = clinical_metrics(
        make_result(time, d=d, tau=tau), force_limit=[100, 100, 100, 50, 100, math.inf], slider_speed_limit=0.1
    )
    assert limited["peak_force_ratio"] == pytest.approx(0.9)  # actuator 4: 45 N of 50 N
    assert limited["peak_slider_speed_ratio"] == pytest.approx(0.6)
    assert limited["slider_speed_limit_m_s"] == [0.1] * 6
    with pytest.raises(InputError, match="slider_speed_limit must be > 0"):
        clinical_metrics(make_result(time, d=d, tau=tau), slider_speed_limit=0.0)


def test_an_empty_run_gives_nulls():
    metrics = clinical_metrics(make_result(np.zeros(0)), gait_preset("free"), force_limit=100.0)
    assert metrics["max_abs_error_tilt_deg"] is None and metrics["peak_slider_speed_m_s"] is None
    assert metrics["peak_force_ratio"] is None and metrics["gait_cycles"] == 0


def test_a_short_gait_run_writes_the_clinical_metrics_and_prints_them(tmp_path: Path, capsys):
    scenario = tmp_path / "gait.toml"
    scenario.write_text(
        'name = "gait-short"\nduration = 1.8\n[trajectory]\nkind = "gait"\nstride_time = 0.6\nramp_strides = 1\n'
        "[controller]\nforce_limit = 400.0\n"
    )
    out = tmp_path / "run"
    assert main(["run", str(scenario), "--out", str(out), "--no-plots"]) == 0
    table = capsys.readouterr().out
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["gait_cycles"] == 2 and metrics["stride_time_s"] == 0.6
    assert len(metrics["cycle_max_abs_error_tilt_deg"]) == 2
    for angle in ("tilt", "rotation", "obliquity"):
        assert abs(metrics[f"phase_lag_{angle}_percent"]) < 5.0, angle  # a tracking controller, not a delay
    # the clinical errors are the SI ones converted
    assert metrics["max_abs_error_vertical_mm"] == pytest.approx(1e3 * metrics["max_abs_error_per_axis"][1])
    assert metrics["rms_error_tilt_deg"] == pytest.approx(math.degrees(metrics["rms_error_per_axis"][3]))
    assert 0 < metrics["peak_force_ratio"] == pytest.approx(metrics["max_abs_force_N"] / 400.0)
    # independently: the slider rates d_dot = J(x) x_dot of the plant at the recorded states
    run = load_results(out, {"x", "x_dot"})
    jacobians = load_scenario(scenario).plant().jacobian_batch(run.signals["x"])
    rates = np.einsum("nij,nj->ni", jacobians, run.signals["x_dot"])
    assert metrics["peak_slider_speed_m_s"] == pytest.approx(np.abs(rates).max(), rel=1e-3)
    assert "phase lag tilt (% cycle)" in table and "max |error| lateral (mm)" in table
