"""Gait trajectories (pus6.inputs.gait): derivatives, amplitudes and periods, ramp, presets, CSV cycles, errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pus6.errors import InputError, ScenarioError
from pus6.inputs.gait import (
    AXES,
    CLOSURE_TOLERANCE,
    GaitHarmonic,
    GaitTrajectory,
    gait_preset,
    preset_axes,
    stride_time_for,
)
from pus6.scenario import load_scenario

DEG = math.pi / 180
TILT, ROTATION, OBLIQUITY = 3, 4, 5


def finite_difference_errors(traj: GaitTrajectory, times: np.ndarray, h: float = 1e-5) -> tuple[float, float]:
    """Largest relative gap between the exact and the central-difference rate and acceleration."""
    ahead, behind, here = traj.evaluate(times + h), traj.evaluate(times - h), traj.evaluate(times)
    rate = (ahead.x - behind.x) / (2 * h)
    acceleration = (ahead.x_dot - behind.x_dot) / (2 * h)
    return (
        np.abs(rate - here.x_dot).max() / np.abs(here.x_dot).max(),
        np.abs(acceleration - here.x_ddot).max() / np.abs(here.x_ddot).max(),
    )


def cycle_file(tmp_path: Path, text: str, name: str = "cycle.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def sampled_cycle(tmp_path: Path, n: int = 51) -> Path:
    """A cycle of two harmonics sampled at n fractions 0..1 (degrees, mm)."""
    u = np.linspace(0.0, 1.0, n)
    tilt = 12 + 1.0 * np.sin(4 * np.pi * u)
    obliquity = 4 * np.sin(2 * np.pi * u) + 0.5 * np.sin(6 * np.pi * u)
    vertical = 10 * np.cos(4 * np.pi * u)
    rows = "\n".join(f"{a:.12g},{b:.12g},{c:.12g},{d:.12g}" for a, b, c, d in zip(u, tilt, obliquity, vertical))
    return cycle_file(tmp_path, "cycle,tilt,obliquity,vertical\n" + rows + "\n")


# ------------------------------------------------------------------ parametric model
def test_parametric_derivatives_match_finite_differences_through_and_after_the_ramp():
    traj = gait_preset("fast", age=12)
    traj = GaitTrajectory(
        traj.stride_time, traj.mean, [*traj.harmonics, GaitHarmonic("tilt", 4, 0.3 * DEG, 0.2)], ramp_strides=2
    )
    times = np.linspace(0.01, 6 * traj.stride_time, 997)
    rate_error, acceleration_error = finite_difference_errors(traj, times)
    assert rate_error < 1e-7
    assert acceleration_error < 1e-6


def test_amplitudes_and_periods_as_specified_after_the_ramp():
    traj = gait_preset("free", age=7, ramp_strides=2)
    axes = preset_axes("free")
    T = traj.stride_time
    times = np.linspace(2 * T, 3 * T, 20001)
    x = traj.evaluate(times).x
    for axis in ("obliquity", "rotation", "tilt", "lateral", "vertical"):
        index = AXES.index(axis)
        assert np.ptp(x[:, index]) == pytest.approx(2 * axes[axis].amplitude, rel=1e-6)
    assert x[:-1, TILT].mean() == pytest.approx(axes["tilt"].mean, abs=1e-12)
    # periodic with the stride time; dominant frequency 2/stride for tilt and vertical, 1/stride otherwise
    later = traj.evaluate(times + T).x
    assert np.abs(later - x).max() < 1e-12
    spectrum = np.abs(np.fft.rfft(x[:-1] - x[:-1].mean(axis=0), axis=0))
    dominant = spectrum.argmax(axis=0)  # cycles per stride
    assert dominant[[TILT, 1]].tolist() == [2, 2]
    assert dominant[[OBLIQUITY, ROTATION, 0]].tolist() == [1, 1, 1]


def test_ramp_starts_from_rest_at_the_mean_and_is_c2():
    traj = gait_preset("free", ramp_strides=1.5)
    start = traj.evaluate(0.0)
    np.testing.assert_array_equal(start.x, traj.mean)
    np.testing.assert_array_equal(start.x_dot, np.zeros(6))
    np.testing.assert_array_equal(start.x_ddot, np.zeros(6))
    end = 1.5 * traj.stride_time
    r, r1, r2 = traj.ramp(np.array([0.0, end / 2, end, end + 1e-9]))
    np.testing.assert_allclose(r, [0.0, 0.5, 1.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(r1[[0, 2, 3]], 0.0, atol=1e-12)
    assert r1[1] == pytest.approx(30 / 16 / end)
    np.testing.assert_allclose(r2, 0.0, atol=1e-9)  # zero at both ends and at the midpoint
    # during the ramp the motion is smaller than after it
    during = traj.evaluate(np.linspace(0, 0.5 * traj.stride_time, 500)).x
    assert np.ptp(during[:, OBLIQUITY]) < 2 * preset_axes("free")["obliquity"].amplitude * 0.5


def test_without_ramp_the_motion_starts_at_full_amplitude():
    traj = GaitTrajectory(1.0, np.zeros(6), [GaitHarmonic("obliquity", 1, 0.1, 0.0)], ramp_strides=0)
    assert traj.evaluate(0.0).x_dot[OBLIQUITY] == pytest.approx(0.1 * 2 * math.pi)


# ------------------------------------------------------------------ presets
def test_stride_time_by_age_and_speed():
    assert stride_time_for(3.5) == pytest.approx(0.900)
    assert stride_time_for(6.5) == pytest.approx(0.955)
    assert stride_time_for(12.5) == pytest.approx(1.072)
    assert stride_time_for(14) == pytest.approx(1.072)
    assert stride_time_for() == 1.0
    assert stride_time_for(7, "fast") == pytest.approx(0.9 * stride_time_for(7))
    assert stride_time_for(7, "slow") == pytest.approx(1.1 * stride_time_for(7))


@pytest.mark.parametrize("speed", ["slow", "free", "fast"])
@pytest.mark.parametrize("population", ["td", "cp"])
def test_presets_are_in_plausible_ranges(speed: str, population: str):
    traj = gait_preset(speed, age=7, population=population)
    assert 0.8 < traj.stride_time < 1.2
    x = traj.evaluate(np.linspace(10, 10 + traj.stride_time, 4001))
    tilt = np.degrees(x.x[:, TILT])
    assert 8 < tilt.min() and tilt.max() < 24
    for index in (ROTATION, OBLIQUITY):
        assert 4 < np.degrees(np.ptp(x.x[:, index])) < 20
    assert np.abs(x.x[:, :2] - traj.mean[:2]).max() < 0.03  # within 3 cm of the centre
    assert np.degrees(np.abs(x.x_dot[:, 3:]).max()) < 70  # the notes' very fast peak: 65 deg/s


def test_free_preset_matches_schwartz_and_cp_has_more_tilt_and_obliquity():
    td, cp = preset_axes("free", "td"), preset_axes("free", "cp")
    assert 2 * td["obliquity"].amplitude / DEG == pytest.approx(8.2)
    assert 2 * td["rotation"].amplitude / DEG == pytest.approx(8.9)
    assert td["tilt"].mean / DEG == pytest.approx(11.5)
    assert cp["tilt"].mean / DEG == pytest.approx(20.0)
    assert cp["obliquity"].amplitude > td["obliquity"].amplitude
    fast = preset_axes("fast")
    assert fast["rotation"].amplitude > td["rotation"].amplitude > preset_axes("slow")["rotation"].amplitude


# ------------------------------------------------------------------ measured cycle
def test_cycle_file_round_trip_reproduces_the_samples_and_repeats(tmp_path: Path):
    path = sampled_cycle(tmp_path)
    traj = GaitTrajectory.from_cycle_file(path, stride_time=0.9, ramp_strides=0)
    u = np.linspace(0.0, 1.0, 51)
    x = traj.evaluate(u * 0.9).x
    np.testing.assert_allclose(x[:, TILT] / DEG, 12 + np.sin(4 * np.pi * u), atol=1e-9)
    np.testing.assert_allclose(x[:, 1], 0.42 + 1e-2 * np.cos(4 * np.pi * u), atol=1e-12)
    np.testing.assert_allclose(x[:, [0, 2, ROTATION]], 0.0, atol=1e-15)
    np.testing.assert_allclose(traj.evaluate(u * 0.9 + 3 * 0.9).x, x, atol=1e-12)
    assert traj.mean[TILT] / DEG == pytest.approx(12.0, abs=1e-4)
    # between the samples the spline follows the smooth curve closely
    v = np.linspace(0, 1, 997)
    between = traj.evaluate(v * 0.9).x[:, OBLIQUITY] / DEG
    np.testing.assert_allclose(between, 4 * np.sin(2 * np.pi * v) + 0.5 * np.sin(6 * np.pi * v), atol=2e-3)


def test_cycle_file_derivatives_match_finite_differences_and_start_from_rest(tmp_path: Path):
    traj = GaitTrajectory.from_cycle_file(sampled_cycle(tmp_path), stride_time=1.1, ramp_strides=1)
    times = np.linspace(0.013, 5.0, 991)
    rate_error, acceleration_error = finite_difference_errors(traj, times)
    assert rate_error < 1e-6
    assert acceleration_error < 1e-5
    start = traj.evaluate(0.0)
    np.testing.assert_array_equal(start.x, traj.mean)
    np.testing.assert_array_equal(start.x_dot, np.zeros(6))


def test_cycle_file_in_seconds_sets_the_stride_time(tmp_path: Path):
    rows = "\n".join(f"{0.5 + 1.2 * k / 8:g},{5 * math.sin(2 * math.pi * k / 8):.12g}" for k in range(9))
    traj = GaitTrajectory.from_cycle_file(cycle_file(tmp_path, "time,rotation\n" + rows), ramp_strides=0)
    assert traj.stride_time == pytest.approx(1.2)
    assert traj.evaluate(0.3).x[ROTATION] / DEG == pytest.approx(5 * math.sin(2 * math.pi * 2 / 8), abs=1e-9)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("cycle,time,tilt\n0,0,1\n0.5,1,1\n0.7,2,1\n1,3,1\n", "one time column.*found both"),
        ("tilt\n1\n2\n3\n1\n", "one time column.*found neither"),
        ("cycle,speed\n0,1\n0.3,1\n0.6,1\n1,1\n", "no axis column"),
        ("cycle,tilt\n0,1\n0.5,2\n1,1\n", "too few rows: 3"),
        ("cycle,tilt\n0,1\n0.5,2\n0.5,3\n1,1\n", "line 4: column cycle must increase strictly"),
        ("cycle,tilt\n0,1\n0.3,2\n0.6,3\n0.9,1\n", "column cycle must run from 0 to 1, got 0 to 0.9"),
        ("cycle,tilt\n0,1\n0.3,2\n0.6,3\n1,4\n", "line 5, column tilt: the last row must close the cycle.*by 3 deg"),
        ("cycle,tilt\n0,1\n0.3,x\n0.6,3\n1,1\n", "line 3, column tilt: not a number"),
        ("cycle;tilt\n0;1\n0.3;2\n0.6;3\n1;1\n", "gait cycle file uses ';' as the delimiter; pus6 reads comma"),
    ],
)
def test_cycle_file_errors_name_the_file_and_the_problem(tmp_path: Path, text: str, message: str):
    path = cycle_file(tmp_path, text)
    with pytest.raises(ScenarioError, match=message) as info:
        GaitTrajectory.from_cycle_file(path)
    assert str(path) in str(info.value)


def test_cycle_file_in_seconds_refuses_a_stride_time(tmp_path: Path):
    path = cycle_file(tmp_path, "time,tilt\n0,1\n0.3,2\n0.6,3\n1,1\n")
    with pytest.raises(ScenarioError, match="time column fixes the stride time"):
        GaitTrajectory.from_cycle_file(path, stride_time=1.0)


def test_closure_tolerance_accepts_a_small_mismatch(tmp_path: Path):
    path = cycle_file(tmp_path, f"cycle,vertical\n0,0\n0.3,5\n0.6,-5\n1,{0.9 * CLOSURE_TOLERANCE}\n")
    traj = GaitTrajectory.from_cycle_file(path, ramp_strides=0)
    assert traj.evaluate(1.0).x[1] == pytest.approx(0.42)  # the last row is the first row


# ------------------------------------------------------------------ API errors
@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: GaitTrajectory(0.0, np.zeros(6)), "stride_time must be a finite number > 0 s, got 0"),
        (lambda: GaitTrajectory("1", np.zeros(6)), "stride_time must be a number, got '1'"),
        (lambda: GaitTrajectory(1.0, np.zeros(5)), "gait mean"),
        (lambda: GaitTrajectory(1.0, np.zeros(6), ramp_strides=-1), "ramp_strides must be .* >= 0, got -1"),
        (lambda: GaitTrajectory(1.0, np.zeros(6), ramp_strides="2"), "ramp_strides must be .* >= 0, got '2'"),
        (lambda: GaitHarmonic("pitch", 1, 0.1), "axis must be one of lateral.*got 'pitch'"),
        (lambda: GaitHarmonic("tilt", 0, 0.1), "order must be an integer >= 1, got 0"),
        (lambda: GaitHarmonic("tilt", 1.5, 0.1), "order must be an integer >= 1, got 1.5"),
        (lambda: GaitHarmonic("tilt", 1, math.nan), "amplitude must be a finite number, got nan"),
        (lambda: GaitHarmonic("tilt", 1, 0.1, "0"), "phase must be a finite number, got '0'"),
        (lambda: stride_time_for(2.0), r"age must be a number of years in \[3, 14\], got 2.0"),
        (lambda: stride_time_for(7, "jog"), "speed must be one of slow, free, fast, got 'jog'"),
        (lambda: preset_axes("free", "adult"), "population must be one of td, cp, got 'adult'"),
        (lambda: gait_preset(centre=[0, 0.42]), "gait centre"),
        (lambda: gait_preset().evaluate(-0.1), r"defined for t in \[0, inf\]"),
    ],
)
def test_api_errors_name_the_bad_value(build, message: str):
    with pytest.raises(InputError, match=message):
        build()


# ------------------------------------------------------------------ scenario files
HARMONIC = "[[trajectory.harmonics]]\n"


def gait_scenario(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "gait.toml"
    path.write_text('duration = 1.0\n[trajectory]\nkind = "gait"\n' + body)
    return path


def test_scenario_gait_uses_the_preset_and_the_overrides_in_degrees_and_mm(tmp_path: Path):
    plain = load_scenario(gait_scenario(tmp_path, 'speed = "fast"\nage = 12\n')).trajectory()
    preset = gait_preset("fast", age=12)
    times = np.linspace(0, 3, 301)
    np.testing.assert_allclose(plain.evaluate(times).x, preset.evaluate(times).x, atol=1e-15)
    text = (
        "stride_time = 1.25\nramp_strides = 0\ncentre = [0.0, 0.40, 0.01]\n"
        "[trajectory.tilt]\nmean = 15\namplitude = 2\nphase = 90\n"
        "[trajectory.lateral]\namplitude = 10\nphase = 0\n"
        '[[trajectory.harmonics]]\naxis = "obliquity"\norder = 3\namplitude = 1\n'
    )
    traj = load_scenario(gait_scenario(tmp_path, text)).trajectory()
    assert traj.stride_time == 1.25
    start = traj.evaluate(0.0).x
    assert start[TILT] / DEG == pytest.approx(17.0)  # 15 + 2 sin(90 deg)
    assert start[0] == pytest.approx(0.0) and start[2] == pytest.approx(0.01)
    x = traj.evaluate(np.linspace(0, 1.25, 5001)).x
    assert np.ptp(x[:, 0]) == pytest.approx(0.020, rel=1e-6)
    cadence = load_scenario(gait_scenario(tmp_path, "cadence = 96\n")).trajectory()
    assert cadence.stride_time == pytest.approx(1.25)


def test_scenario_gait_reads_a_cycle_file_relative_to_the_scenario(tmp_path: Path):
    sampled_cycle(tmp_path)
    scenario = load_scenario(gait_scenario(tmp_path, 'file = "cycle.csv"\nage = 6.5\n'))
    traj = scenario.trajectory()
    assert traj.stride_time == pytest.approx(0.955)
    assert f'file = "{(tmp_path / "cycle.csv").resolve()}"' in scenario.to_toml()
    assert 'file = "input-trajectory.csv"' in scenario.to_toml(inputs_beside=True)
    assert scenario.input_files()["input-trajectory.csv"] == (tmp_path / "cycle.csv").read_bytes()


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('speed = "jog"\n', r"key 'trajectory.speed': unknown kind 'jog'; expected one of slow, free, fast"),
        ('population = "adult"\n', r"key 'trajectory.population': unknown kind 'adult'"),
        ("age = 20\n", r"key 'trajectory.age': expected years in \[3, 14\].*got 20"),
        ("stride_time = 0\n", r"key 'trajectory.stride_time': expected a number > 0, got 0"),
        ("cadence = -5\n", r"key 'trajectory.cadence': expected a number > 0, got -5"),
        ("stride_time = 1\nage = 7\n", r"key 'trajectory.age': give one of stride_time, cadence and age"),
        ("ramp_strides = -1\n", r"key 'trajectory.ramp_strides': expected a number >= 0, got -1"),
        ("centre = [0, 0.42]\n", r"key 'trajectory.centre': expected an array of 3 numbers"),
        ("[trajectory.tilt]\namplitude = -2\n", r"key 'trajectory.tilt.amplitude': expected a number >= 0, got -2"),
        ("[trajectory.tilt]\nmean = \"10\"\n", r"key 'trajectory.tilt.mean': expected a number, got a string"),
        ("[trajectory.lateral]\nmean = 3\n", r"key 'trajectory.lateral.mean': unknown key"),
        ("[trajectory.tilt]\nampl = 3\n", r"key 'trajectory.tilt.ampl': unknown key"),
        (HARMONIC + 'axis = "yaw"\norder = 1\namplitude = 1\n', r"harmonics\[1\].axis': unknown kind 'yaw'"),
        (HARMONIC + 'axis = "tilt"\norder = 1.5\namplitude = 1\n', r"order': expected an integer >= 1, got 1.5"),
        (HARMONIC + 'axis = "tilt"\norder = 2\n', r"key 'trajectory.harmonics\[1\].amplitude': missing required key"),
        ("spin = 1\n", r"key 'trajectory.spin': unknown key"),
        ('file = "missing.csv"\n', r"key 'trajectory.file':.*missing.csv"),
        ('file = "cycle.csv"\n[trajectory.tilt]\namplitude = 1\n', r"key 'trajectory.tilt': not used with file"),
        ('file = "cycle.csv"\nstride_time = -1\n', r"key 'trajectory.stride_time': expected a number > 0"),
    ],
)
def test_scenario_gait_errors_name_file_key_and_value(tmp_path: Path, body: str, message: str):
    sampled_cycle(tmp_path)
    path = gait_scenario(tmp_path, body)
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(path)
    assert str(path) in str(info.value)


def test_axes_follow_the_pose_order_of_the_conventions():
    assert AXES == ("lateral", "vertical", "anteroposterior", "tilt", "rotation", "obliquity")


def test_scenario_gait_round_trips_through_its_toml(tmp_path: Path):
    sampled_cycle(tmp_path)
    times = np.linspace(0.0, 4.0, 401)
    parametric = 'speed = "slow"\npopulation = "cp"\nage = 4\n[trajectory.rotation]\namplitude = 6\n'
    for body in (parametric, 'file = "cycle.csv"\n'):
        first = load_scenario(gait_scenario(tmp_path, body))
        again = tmp_path / "again.toml"
        again.write_text(first.to_toml())
        expected = first.trajectory().evaluate(times).x
        np.testing.assert_array_equal(load_scenario(again).trajectory().evaluate(times).x, expected)
