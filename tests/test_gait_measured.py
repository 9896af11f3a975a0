"""The measured gait cycle (pus6.inputs.gait_measured and its parts): the fit of the normative table,
its accelerations, the sd offset, the translations, stride-to-stride variability, the CP variant and
the scenario keys (the built-in gait scenarios run it in closed loop: tests/test_gait_scenarios.py)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
import tomllib

from pus6.errors import InputError, ScenarioError
from pus6.inputs.gait import AXES, gait_preset, stride_time_for
from pus6.inputs.gait_data import (
    DATA_FILE,
    HARMONICS,
    SPEED_CLASSES,
    close_cycle,
    fourier_coefficients,
    fourier_series,
    normative_cycle,
)
from pus6.inputs.gait_measured import CP_CHANGES, MeasuredGaitTrajectory, measured_gait
from pus6.inputs.gait_translations import pelvis_translations
from pus6.inputs.gait_variability import timing_cv_for
from pus6.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SPEEDS = tuple(SPEED_CLASSES)
TILT, ROTATION, OBLIQUITY = (AXES.index(a) for a in ("tilt", "rotation", "obliquity"))
#: The table's angles (tilt, obliquity, rotation) as pose indices and signs (rotation: internal of the
#: left side is pus6's front turned to the right).
TABLE_AXES = ((TILT, 1.0), (OBLIQUITY, 1.0), (ROTATION, -1.0))
POINT = np.arange(51) / 50  # cycle fraction of the table's points


def published(speed: str) -> tuple[np.ndarray, np.ndarray]:
    """The table's mean and SD (deg, shape (51, 3)) of ``speed`` exactly as published (not closed)."""
    with DATA_FILE.open(newline="") as stream:
        rows = [row for row in csv.DictReader(stream) if row["speed_class"] == SPEED_CLASSES[speed]]
    lo = np.array([[float(row[f"{a}_lo_deg"]) for a in ("tilt", "obliquity", "rotation")] for row in rows])
    hi = np.array([[float(row[f"{a}_hi_deg"]) for a in ("tilt", "obliquity", "rotation")] for row in rows])
    return (lo + hi) / 2, (hi - lo) / 2


def data_peak_acceleration(curve: np.ndarray, stride_time: float) -> np.ndarray:
    """Peak |second central difference| of a closed cycle (deg/s^2) at the table's own resolution
    (T / 50), periodic: the 100 % point is the 0 % point."""
    y = curve[:-1]
    dt = stride_time / 50
    return np.abs((np.roll(y, -1, axis=0) - 2 * y + np.roll(y, 1, axis=0)) / dt**2).max(axis=0)


def steady(traj: MeasuredGaitTrajectory, fractions: np.ndarray, stride: int = 3) -> np.ndarray:
    """The angles (deg, table order and signs) at ``fractions`` of stride ``stride`` (after the ramp)."""
    x = traj.evaluate((stride + fractions) * traj.stride_time).x
    return np.stack([sign * np.degrees(x[:, index]) for index, sign in TABLE_AXES], axis=1)


# ------------------------------------------------------------------ the fit of the table
def test_the_packaged_table_is_the_papers_excerpt_with_its_licence():
    assert DATA_FILE.is_file() and DATA_FILE.parent.parent.name == "inputs"
    readme = (DATA_FILE.parent / "README.md").read_text(encoding="utf-8")
    assert "CC BY-SA 4.0" in readme and "Schwartz" in readme and "J" in readme
    package_data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert {"*.csv", "*.md"} <= set(package_data["pus6.inputs.data"])  # the wheel carries them (tests/test_wheel.py)


def test_closing_moves_each_end_by_half_the_mismatch_and_mid_cycle_not_at_all():
    raw, _ = published("very-fast")
    closed = normative_cycle("very-fast").mean
    np.testing.assert_allclose(closed[-1], closed[0], atol=1e-12)
    np.testing.assert_allclose(closed[25], raw[25], atol=1e-12)
    np.testing.assert_allclose(np.abs(closed[0] - raw[0]), np.abs(raw[-1] - raw[0]) / 2, atol=1e-12)
    np.testing.assert_allclose(close_cycle(closed), closed, atol=1e-12)


def fit_errors(harmonics: int) -> tuple[float, float]:
    """Largest |fit - point| (deg) over the 51 closed points of mean and mean ± 1 SD of every class and angle,
    and the smallest ratio of the mean fit's peak acceleration to the mean data's (over classes and angles)."""
    worst, ratio = 0.0, np.inf
    for speed in SPEEDS:
        cycle = normative_cycle(speed)
        for offset in (-1.0, 0.0, 1.0):
            curve = cycle.mean + offset * cycle.sd
            coefficients = fourier_coefficients(curve, harmonics)
            worst = max(worst, np.abs(fourier_series(coefficients, POINT)[0] - curve).max())
            if offset == 0:  # the accelerations of the mean curves (the band's edges are no one's gait)
                fine = fourier_series(coefficients, np.linspace(0, 1, 5000, endpoint=False))[2]  # per cycle^2
                ratio = min(ratio, (np.abs(fine).max(axis=0) / data_peak_acceleration(curve, 1.0)).min())
    return worst, ratio


def test_the_fit_is_within_0_1_deg_of_every_point_and_keeps_80_percent_of_the_accelerations():
    worst, ratio = fit_errors(HARMONICS)
    assert worst <= 0.1
    assert ratio >= 0.8
    # the rule chooses HARMONICS: the fewest harmonics that meet both
    assert any(value > 0.1 or low < 0.8 for value, low in [fit_errors(HARMONICS - 1)])


@pytest.mark.parametrize("speed", SPEEDS)
def test_the_trajectorys_angles_are_the_fit_and_its_peak_accelerations_the_datas(speed: str):
    traj = measured_gait(speed, age=7)
    cycle = normative_cycle(speed)
    np.testing.assert_array_less(np.abs(steady(traj, POINT) - cycle.mean), 0.1)
    T = traj.stride_time
    sample = traj.evaluate(np.linspace(3 * T, 4 * T, 5001))
    peak = np.array([np.degrees(np.abs(sample.x_ddot[:, index]).max()) for index, _ in TABLE_AXES])
    data = data_peak_acceleration(cycle.mean, T)
    assert (peak >= 0.8 * data).all(), (peak, data)
    assert (peak <= 1.25 * data).all(), (peak, data)  # no spurious ripple either


def test_the_derivatives_are_exact_through_and_after_the_ramp():
    for traj in (measured_gait("fast", age=12), measured_gait("free", age=7, seed=5), measured_gait(population="cp")):
        times = np.linspace(0.01, 6 * traj.stride_time, 997)
        h = 1e-5
        ahead, behind, here = traj.evaluate(times + h), traj.evaluate(times - h), traj.evaluate(times)
        rate, acceleration = (ahead.x - behind.x) / (2 * h), (ahead.x_dot - behind.x_dot) / (2 * h)
        assert np.abs(rate - here.x_dot).max() < 1e-7 * np.abs(here.x_dot).max()
        assert np.abs(acceleration - here.x_ddot).max() < 1e-6 * np.abs(here.x_ddot).max()


def test_it_starts_from_rest_at_its_mean_and_evaluates_a_scalar_as_an_array():
    traj = measured_gait("free", age=7)
    start = traj.evaluate(0.0)
    np.testing.assert_array_equal(start.x, traj.mean)
    np.testing.assert_array_equal(start.x_dot, np.zeros(6))
    times = np.linspace(0, 5, 501)
    many = traj.evaluate(times)
    assert many.x.shape == (501, 6)
    np.testing.assert_array_equal(traj.evaluate(times[200]).x, many.x[200])


def test_td_7y_is_within_0_3_deg_rms_of_the_published_free_mean():
    traj = measured_gait("free", age=7)
    assert traj.stride_time == pytest.approx(stride_time_for(7)) and traj.stride_time == pytest.approx(0.96475)
    mean, _ = published("free")
    rms = np.sqrt(((steady(traj, POINT) - mean) ** 2).mean(axis=0))
    assert (rms < 0.3).all(), rms


@pytest.mark.parametrize("sd", [-1.0, 1.0, 2.0])
def test_the_sd_offset_moves_each_point_by_sd_times_the_sd(sd: float):
    base, moved = measured_gait("slow", age=9), measured_gait("slow", age=9, sd=sd)
    _, spread = published("slow")
    shift = steady(moved, POINT) - steady(base, POINT)
    np.testing.assert_allclose(shift[1:-1], sd * spread[1:-1], atol=0.06 * abs(sd) + 0.02)
    np.testing.assert_allclose(shift, sd * normative_cycle("slow").sd, atol=0.05 * abs(sd))


# ------------------------------------------------------------------ translations
def test_translations_are_at_the_stride_frequency_and_twice_it_with_the_models_amplitudes():
    traj = measured_gait("free", age=7)
    T = traj.stride_time
    x = traj.evaluate(np.linspace(3 * T, 4 * T, 2000, endpoint=False)).x
    spectrum = np.abs(np.fft.rfft(x[:, :3] - x[:, :3].mean(axis=0), axis=0))
    assert spectrum.argmax(axis=0).tolist() == [1, 2, 2]  # lateral 1x, vertical and anteroposterior 2x
    # the model written out by hand: 7 y -> 1.275 m, L = 0.530 H, s = 0.84 L, K = 1.25, w = 0.088 m
    leg = 0.530 * 1.275
    step = 0.84 * leg
    h = leg - math.sqrt(leg**2 - (step / 2.5) ** 2)
    omega = 2 * math.pi / T
    expected = [(2 * 0.088 / math.pi) / (1 + omega**2 * leg / 9.81), h / 2, 9.81 * h / (4 * (2 * step / T) * omega)]
    np.testing.assert_allclose(np.ptp(x[:, :3], axis=0) / 2, expected, rtol=1e-4)
    assert 0.010 < expected[0] < 0.020 and 0.015 < expected[1] < 0.025 and 0.008 < expected[2] < 0.016
    # lateral most left near 30 %, vertical highest near 25 % and 75 %
    assert abs(x[:, 0].argmax() / 2000 - 0.30) < 0.01
    assert abs(x[:1000, 1].argmax() / 2000 - 0.25) < 0.01


def test_translations_scale_with_size_and_stride_frequency():
    small, tall = pelvis_translations(0.95, 1.10), pelvis_translations(0.95, 1.55)
    assert tall["vertical"].amplitude > small["vertical"].amplitude  # longer legs, longer steps
    slow, quick = pelvis_translations(1.2, 1.25), pelvis_translations(0.8, 1.25)
    assert slow["lateral"].amplitude > quick["lateral"].amplitude  # lateral falls with stride frequency
    with pytest.raises(InputError, match=r"gait height must be a number of metres in \(0.5, 2.5\), got 3.0"):
        pelvis_translations(1.0, 3.0)


# ------------------------------------------------------------------ stride-to-stride variability
def test_variability_is_a_pure_function_of_time_and_seed():
    times = np.linspace(0, 400, 40001)
    one = measured_gait("free", age=7, seed=11)
    other = measured_gait("free", age=7, seed=11)
    late_first = other.evaluate(times[30000:]).x  # asked in another order, the same bits
    np.testing.assert_array_equal(np.concatenate([other.evaluate(times[:30000]).x, late_first]), one.evaluate(times).x)
    assert np.abs(measured_gait("free", age=7, seed=12).evaluate(times).x - one.evaluate(times).x).max() > 1e-3
    plain = measured_gait("free", age=7)
    assert plain.variability is None and np.abs(plain.evaluate(times).x - one.evaluate(times).x).max() > 1e-3


def test_variability_has_the_stated_timing_and_amplitude_cv():
    traj = measured_gait("free", age=7, seed=3, amplitude_cv=0.0)
    assert traj.variability.timing_cv == timing_cv_for(7) == pytest.approx(0.036)
    T = traj.stride_time
    times = np.arange(0, 2000 * T, 1e-3)
    strides = np.diff(times[np.searchsorted(traj.phase(times)[0], np.arange(1, 1990))])
    assert strides.std() / strides.mean() == pytest.approx(0.036, rel=0.1)
    assert strides.mean() == pytest.approx(T, rel=0.005)
    varied = measured_gait("free", age=7, seed=3, timing_cv=0.0, amplitude_cv=0.05)
    x = varied.evaluate(np.arange(2 * T, 1002 * T, T / 500)).x
    rom = np.ptp(x.reshape(1000, 500, 6), axis=1)
    cv = rom.std(axis=0) / rom.mean(axis=0)
    assert ((0.04 < cv) & (cv < 0.056)).all(), cv


# ------------------------------------------------------------------ cerebral palsy
def test_the_cp_variant_has_its_documented_changes():
    td, cp = measured_gait("free", age=7), measured_gait("free", age=7, population="cp")
    assert cp.stride_time == pytest.approx(CP_CHANGES["stride"] * td.stride_time)
    assert np.degrees(cp.mean[TILT]) == pytest.approx(CP_CHANGES["tilt_mean"], abs=1e-9)
    fractions = np.linspace(0, 1, 2001)
    a, b = steady(td, fractions), steady(cp, fractions)
    rom_td, rom_cp = np.ptp(a, axis=0), np.ptp(b, axis=0)
    assert rom_cp[0] > 1.8 * rom_td[0] and (rom_cp[1:] > 1.3 * rom_td[1:]).all()
    # left/right asymmetry: obliquity's and rotation's peaks in the first half of the cycle over those in the second
    def asymmetry(angles: np.ndarray) -> np.ndarray:
        return angles[:1000, 1:].max(axis=0) / -angles[1000:, 1:].min(axis=0)

    np.testing.assert_allclose(asymmetry(a), 1.0, atol=0.02)  # typical children: symmetric
    assert (asymmetry(b) > 1.12 * asymmetry(a)).all(), asymmetry(b)


# ------------------------------------------------------------------ scenario keys
def scenario(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "measured.toml"
    path.write_text('duration = 1.0\n[trajectory]\nkind = "gait"\n' + body)
    return path


def test_scenario_keys_build_the_same_trajectory_as_the_api(tmp_path: Path):
    text = ('shape = "measured"\nspeed = "very-fast"\nage = 10\nsd = -0.5\nheight = 1.4\nramp_strides = 1\n'
            "[trajectory.variability]\nseed = 4\ntiming_cv = 0.02\n")
    traj = load_scenario(scenario(tmp_path, text)).trajectory()
    api = measured_gait("very-fast", age=10, sd=-0.5, height=1.4, ramp_strides=1, seed=4, timing_cv=0.02)
    times = np.linspace(0, 5, 777)
    np.testing.assert_array_equal(traj.evaluate(times).x, api.evaluate(times).x)
    assert api.variability.amplitude_cv == 0.05
    # the default shape is still the one-harmonic preset
    harmonic = load_scenario(scenario(tmp_path, 'speed = "fast"\nage = 12\n')).trajectory()
    np.testing.assert_array_equal(harmonic.evaluate(times).x, gait_preset("fast", age=12).evaluate(times).x)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('shape = "spline"\n', r"key 'trajectory.shape': unknown kind 'spline'; expected one of harmonic, measured"),
        ('shape = "measured"\nspeed = "jog"\n',
         r"key 'trajectory.speed': unknown kind 'jog'; expected one of very-slow, slow, free, fast, very-fast"),
        ('speed = "very-fast"\n', r"key 'trajectory.speed': unknown kind 'very-fast'; expected one of slow, free, fast"),
        ('shape = "measured"\nsd = 2.5\n', r"key 'trajectory.sd': expected a number of SDs in \[-2, 2\], got 2.5"),
        ('shape = "measured"\nsd = "high"\n', r"key 'trajectory.sd': expected a number, got a string"),
        ("sd = 1\n", r"key 'trajectory.sd': unknown key"),
        ('shape = "measured"\npopulation = "adult"\n', r"key 'trajectory.population': unknown kind 'adult'"),
        ('shape = "measured"\nage = 2\n', r"key 'trajectory.age': expected years in \[3, 14\].*got 2"),
        ('shape = "measured"\nheight = 4\n', r"key 'trajectory': gait height must be a number of metres in .*got 4.0"),
        ('shape = "measured"\n[trajectory.tilt]\nmean = 3\n', r"key 'trajectory.tilt': not used with shape = \"measured\""),
        ('shape = "measured"\nfile = "cycle.csv"\n', r"key 'trajectory.file': not used with shape = \"measured\""),
        ('shape = "measured"\n[trajectory.variability]\nseed = -1\n',
         r"key 'trajectory.variability.seed': expected an integer >= 0, got -1"),
        ('shape = "measured"\n[trajectory.variability]\ntiming_cv = 0.5\n',
         r"gait variability timing_cv must be a fraction in \[0, 0.2\], got 0.5"),
        ('shape = "measured"\n[trajectory.variability]\nspread = 1\n', r"key 'trajectory.variability.spread': unknown key"),
    ],
)
def test_scenario_errors_name_the_key_and_the_value(tmp_path: Path, body: str, message: str):
    path = scenario(tmp_path, body)
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: measured_gait("jog"), "gait speed must be one of very-slow, slow, free, fast, very-fast, got 'jog'"),
        (lambda: measured_gait(sd=-3), r"gait sd must be a number of SDs in \[-2, 2\], got -3"),
        (lambda: measured_gait(population="adult"), "gait population must be one of td, cp, got 'adult'"),
        (lambda: measured_gait(age=15), r"gait age must be a number of years in \[3, 14\], got 15"),
        (lambda: measured_gait(seed=1, amplitude_cv=-0.1), r"amplitude_cv must be a fraction in \[0, 0.2\], got -0.1"),
        (lambda: fourier_coefficients(np.zeros((51, 1)), 25), r"harmonics must be an integer in \[1, 24\], got 25"),
    ],
)
def test_api_errors_name_the_bad_value(build, message: str):
    with pytest.raises(InputError, match=message):
        build()


# ------------------------------------------------------------------ the docs' numbers
def measured_table_rows() -> list[str]:
    """The rows of docs/gait.md's table of the measured form at 7 years (one stride after the ramp)."""
    rows = []
    for population, speed in [*(("td", s) for s in SPEEDS), ("cp", "free")]:
        traj = measured_gait(speed, age=7, population=population)
        T = traj.stride_time
        sample = traj.evaluate(np.linspace(3 * T, 4 * T, 5001))
        angles = np.degrees(sample.x[:, 3:])
        rates, peaks = (np.degrees(np.abs(v[:, 3:]).max(axis=0)) for v in (sample.x_dot, sample.x_ddot))
        if population == "td":
            data = data_peak_acceleration(normative_cycle(speed).mean, T)[[0, 2, 1]]  # pose order
            data_cell = " / ".join(f"{v:.0f}" for v in data)
        else:
            data_cell = "–"
        translations = np.ptp(sample.x[:, :3], axis=0) / 2 * 1e3
        rows.append(
            f"| {population}, {speed} | {T:.3f} s | {angles[:, 0].min():.1f}–{angles[:, 0].max():.1f}° "
            f"| {np.ptp(angles[:, 1]):.1f}° | {np.ptp(angles[:, 2]):.1f}° | {' / '.join(f'{v:.0f}' for v in rates)} "
            f"| {' / '.join(f'{v:.0f}' for v in peaks)} | {data_cell} | {' / '.join(f'{v:.1f}' for v in translations)} |"
        )
    return rows


def test_the_measured_table_of_the_gait_page_is_that_of_the_trajectories():
    page = (ROOT / "docs" / "gait.md").read_text(encoding="utf-8")
    for row in measured_table_rows():
        assert row in page, row
    traj = measured_gait("free", age=7)
    mean, _ = published("free")
    off = steady(traj, POINT) - mean
    rms = " / ".join(f"{v:.2f}" for v in np.sqrt((off**2).mean(axis=0)))
    assert f"within {rms}° RMS (tilt / obliquity / rotation) of the published Free mean" in " ".join(page.split())
    assert f"(largest point {np.abs(off).max():.2f}°" in page
    worst, ratio = fit_errors(HARMONICS)
    assert f"the worst point is {worst:.3f}° off and the smallest ratio {100 * ratio:.0f} %" in " ".join(page.split())
    assert f"harmonics keep only {100 * fit_errors(HARMONICS - 1)[1]:.0f} %" in " ".join(page.split())
    closure = np.array([normative_cycle(s).closure for s in SPEEDS])
    assert (f"up to {np.abs(closure[:, 0]).max():.2f}° in the means ({np.abs(closure[:, 1]).max():.2f}° in the SDs)"
            in " ".join(page.split()))
    T = traj.stride_time
    x = traj.evaluate(np.linspace(3 * T, 4 * T, 20001)).x[:, :3]
    path = np.linalg.norm(np.diff(x, axis=0), axis=1).sum()
    assert f"closed path of {100 * path:.1f} cm per stride" in " ".join(page.split())


def test_the_cp_numbers_of_the_gait_scenarios_page_are_those_of_the_trajectories():
    page = " ".join((ROOT / "docs" / "gait-scenarios.md").read_text(encoding="utf-8").split())
    td, cp = measured_gait("free", age=7), measured_gait("free", age=7, population="cp")
    fractions = np.linspace(0, 1, 2001)
    a, b = steady(td, fractions), steady(cp, fractions)
    rom_td, rom_cp = np.ptp(a, axis=0), np.ptp(b, axis=0)
    assert CP_CHANGES["tilt_mean"] == 20.0 and "| mean anterior tilt | 20° (the whole tilt curve shifted) |" in page
    assert f"× {CP_CHANGES['tilt']:g}: range {rom_cp[0]:.1f}° against {rom_td[0]:.1f}°" in page
    assert f"deviation × {CP_CHANGES['obliquity']:g}: range {rom_cp[1]:.1f}° against {rom_td[1]:.1f}°" in page
    assert f"deviation × {CP_CHANGES['rotation']:g}: range {rom_cp[2]:.1f}° against {rom_td[2]:.1f}°" in page
    ratio = [angles[:1000, 1:].max(axis=0) / -angles[1000:, 1:].min(axis=0) for angles in (a, b)]
    assert (f"× (1 + {CP_CHANGES['asymmetry']:g} cos 2πu)" in page
            and f"{ratio[1][0]:.2f} (obliquity) and {ratio[1][1]:.2f} (rotation), against {ratio[0][0]:.2f} and "
                f"{ratio[0][1]:.2f}" in page)
    assert f"stride time × {CP_CHANGES['stride']:g} (cadence −17 %): {cp.stride_time:.3f} s at 7 years" in page
    assert round(100 * (1 / CP_CHANGES["stride"] - 1)) == -17
    T = cp.stride_time
    x = cp.evaluate(np.linspace(3 * T, 4 * T, 5001)).x
    mm = " / ".join(f"{v:.1f}" for v in np.ptp(x[:, :3], axis=0) / 2 * 1e3)
    assert f"`q = {CP_CHANGES['stride']:g}`: shorter steps, {mm} mm" in page
    assert f"stride {td.stride_time:.3f} s, height 1.275 m" in page
