"""The numbers of docs/safety.md agree with the code and the runs they describe, to their printed digits.

Defaults are the constants of :mod:`pus6.safety`; the gait figures of the defaults table are the
built-in gait scenarios' desired motion; the look-ahead figures come from the runs of
tests/test_supervisor.py repeated here (digital ADE-NFTSM at 1 ms, under a second each); the
figures that quote another test's set-up are checked against that test's source.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from test_docs_numbers import prose

from pus6 import Mechanism
from pus6.control import DigitalAdeNftsm
from pus6.errors import NearSingularWarning
from pus6.hardware import SensingParameters
from pus6.inputs.trajectories import AffineSinusoidTrajectory, paper_section51
from pus6.model.conditioning import CONDITION_LIMIT, CONDITION_WARNING
from pus6.safety import REASONS, Supervised, SupervisorLimits
from pus6.safety import kernels as sk
from pus6.safety import limits as sl
from pus6.scenario import load_scenario
from pus6.sim.simulation import simulate

ROOT = Path(__file__).resolve().parent.parent
PAGE = "docs/safety.md"
H = 1e-3
GAIT_SCENARIOS = ("gait-td-7y", "gait-cp-7y", "gait-fast-12y")


def source(test_file: str) -> str:
    """The text of ``tests/test_file`` with every run of white space one blank (for a quoted set-up)."""
    return " ".join((ROOT / "tests" / test_file).read_text(encoding="utf-8").split())


def table_row(page: str, first_cell: str) -> str:
    """The row of a Markdown table of ``page`` whose first cell is ``first_cell``."""
    (row,) = [line for line in (ROOT / page).read_text(encoding="utf-8").splitlines()
              if line.startswith(f"| {first_cell} |")]
    return row


def two(value: float) -> str:
    """``value`` with two significant digits, as the page prints it."""
    return f"{value:.2g}"


@pytest.fixture(scope="module")
def mechanism() -> Mechanism:
    return Mechanism.paper()


# ---------------------------------------------------------------------------- the defaults table
def test_the_defaults_table_gives_the_codes_defaults(mechanism):
    limits = SupervisorLimits.for_mechanism(mechanism)
    assert np.allclose(limits.pose_margin, [1e-3] * 3 + [math.radians(0.2)] * 3)
    assert "| `pose_margin` | 1 mm, 0.2° |" in table_row(PAGE, "`pose_margin`")
    assert tuple(limits.rate_max) == (0.5,) * 3 + (2.0,) * 3
    assert "| 0.5 m/s, 2 rad/s |" in table_row(PAGE, "`rate_max`")
    assert limits.force_max.tolist() == [sl.DEFAULT_FORCE_MAX] * 6 == [1000.0] * 6
    import test_supervisor_adversarial as adv

    drives = adv._scenario(1.0, {}).supervisor_limits()  # gait-td-7y with a [supervisor] of defaults
    assert drives.force_max.tolist() == [300.0] * 6
    assert ("| 1000 N; a scenario with `[actuation]`: the drives' `force_limit` (300 N in the built-in gaits) |"
            in table_row(PAGE, "`force_max`"))
    assert np.allclose(limits.jerk_max, [50.0] * 3 + [500.0] * 3)
    assert "| 50 m/s³, 500 rad/s³ |" in table_row(PAGE, "`jerk_max`")
    assert np.allclose(limits.tracking_max, [3e-3] * 3 + [math.radians(0.6)] * 3)
    assert sl.TRACKING_FACTOR == 3.0
    assert "| 3 mm, 0.6° (3× the scenario's `[clinical]` tolerance, default 1 mm, 0.2°) |" in table_row(
        PAGE, "`tracking_max`")
    assert sl.TRACKING_RATE_TIME == 0.01 and np.allclose(limits.tracking_rate_max, [0.3] * 3 + [math.radians(60)] * 3)
    assert "| 0.3 m/s, 60°/s (`tracking_max` / 10 ms) |" in table_row(PAGE, "`tracking_rate_max`")
    assert limits.saturation_time_max == 0.05 and np.all(limits.saturation_force == limits.force_max)
    assert "| `force_max`, or the controller's force limit of the scenario; 50 ms |" in table_row(
        PAGE, "`saturation_force`, `saturation_time_max`")
    assert np.allclose(limits.jump_allowance, limits.pose_margin)
    assert "| 1 mm, 0.2° |" in table_row(PAGE, "`jump_allowance`")
    assert tuple(limits.estimator_max) == (0.1,) * 3 + (0.5,) * 3 and limits.estimator_time_max == 0.005
    assert "| 0.1 m/s, 0.5 rad/s; 5 ms |" in table_row(PAGE, "`estimator_max`, `estimator_time_max`")
    assert limits.stroke_margin == 1e-3 and "| 1 mm |" in table_row(PAGE, "`stroke_margin`")
    assert tuple(limits.deceleration) == (5.0,) * 3 + (10.0,) * 3
    assert "| 5 m/s², 10 rad/s² |" in table_row(PAGE, "`deceleration`")
    assert limits.condition_max == mechanism.condition_warning == CONDITION_WARNING == 100.0
    assert CONDITION_LIMIT == 10 * CONDITION_WARNING == 1000.0
    assert ("`condition_warning` of the mechanism (100) | at the hard limit 1000 the plant stops; tripping at the "
            "warning leaves a decade of `κ`") in table_row(PAGE, "`condition_max`")
    assert limits.estop_time is None and np.all(np.isinf(limits.pose_max)) and np.all(np.isinf(limits.pose_min))


@pytest.fixture(scope="module")
def gait_peaks() -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per built-in gait scenario the peak |rate|, |acceleration| and |jerk| per axis of its desired
    motion (SI; the jerk by finite differences of the acceleration)."""
    peaks = {}
    for name in GAIT_SCENARIOS:
        scenario = load_scenario(name)
        sample = scenario.trajectory().evaluate(np.arange(0.0, scenario.duration, scenario.step))
        jerk = np.abs(np.diff(sample.x_ddot, axis=0)).max(axis=0) / scenario.step
        peaks[name] = np.abs(sample.x_dot).max(axis=0), np.abs(sample.x_ddot).max(axis=0), jerk
    return peaks


def test_the_rate_limits_are_quoted_against_the_fastest_built_in_gaits(gait_peaks):
    linear = max(gait_peaks, key=lambda name: gait_peaks[name][0][:3].max())
    angular = max(gait_peaks, key=lambda name: gait_peaks[name][0][3:].max())
    vertical, rotation = gait_peaks[linear][0][1], gait_peaks[angular][0][4]
    assert vertical == gait_peaks[linear][0][:3].max() and rotation == gait_peaks[angular][0][3:].max()
    row = table_row(PAGE, "`rate_max`")
    assert (f"about {two(0.5 / vertical)}× and {two(2.0 / rotation)}× the fastest built-in gait scenarios "
            f"(`{linear}`: {two(vertical)} m/s vertical; `{angular}`: {two(rotation)} rad/s pelvic rotation)"
            ) in row, row


def test_the_deceleration_is_quoted_against_the_gait_accelerations_and_the_stop_from_the_peaks(gait_peaks):
    acceleration = np.max([peak[1] for peak in gait_peaks.values()], axis=0)
    linear, angular = acceleration[:3].max(), acceleration[3:].max()
    row = table_row(PAGE, "`deceleration`")
    assert f"the built-in gait scenarios ask of the child themselves ({two(linear)} m/s², {two(angular)} rad/s²)" in row
    assert 5.0 <= linear * 1.01 and 10.0 <= angular  # "no more than"
    rate = gait_peaks["gait-fast-12y"][0]
    stop = sk.stopping_time(rate, np.zeros(6), np.array(sl.DEFAULT_DECELERATION), np.array(sl.DEFAULT_JERK_MAX))
    rotation = math.degrees(0.5 * rate[4] * stop[4])  # from a steady rate an axis covers v0 T / 2
    assert (f"Stopping from the peak rates of `gait-fast-12y` takes {two(stop.max())} s and {two(rotation)}° of "
            "rotation") in row, row


def test_the_jerk_limit_is_quoted_against_the_gaits_own_jerk(gait_peaks):
    jerk = np.max([peak[2] for peak in gait_peaks.values()], axis=0)
    row = table_row(PAGE, "`jerk_max`")
    assert f"(up to {jerk[:3].max():.0f} m/s³ and {jerk[3:].max():.0f} rad/s³;" in row, row
    assert 0.5 < 50.0 / jerk[:3].max() < 2 and 0.5 < 500.0 / jerk[3:].max() < 2  # "the order of"


def test_the_force_limit_is_quoted_against_the_forces_at_the_condition_warning(mechanism):
    """The first pose of the Section 5.1 trajectory (2) beyond kappa = 100 and the forces that hold
    10 kg (what the 7-year-old scenarios' platform carries) and 25 kg (the whole child) at P there."""
    times = np.arange(0.0, 10.6, H)
    poses = paper_section51(2).evaluate(times).x
    k = int(np.argmax(mechanism.conditioning_batch(poses) > CONDITION_WARNING))
    assert 10.3 < times[k] < 10.45
    forces = []
    for mass in (10.0, 25.0):
        loaded = Mechanism(mechanism.params.replace(payload_mass=mass))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NearSingularWarning)
            forces.append(np.abs(loaded.inverse_dynamics(poses[k], np.zeros(6), np.zeros(6))).max())
    assert load_scenario("gait-td-7y").plant().params.payload_mass == 10.0
    row = table_row(PAGE, "`force_max`")
    assert (f"at the `κ = 100` pose of the Section 5.1 trajectory (2) (t = {times[k]:.2f} s) the forces that hold "
            f"a child's load at P are {two(forces[0] / 1e3)} kN for 10 kg and {two(forces[1] / 1e3)} kN for 25 kg") in row, row
    conventions = prose("docs/conventions.md")
    assert (f"the first `κ > 100` pose are {two(forces[0] / 1e3)} kN for 10 kg and {two(forces[1] / 1e3)} kN for 25 kg "
            "per actuator") in conventions


# ---------------------------------------------------------------------------- design and profile
def test_the_status_and_the_reason_codes_are_the_kernels():
    assert sk.STATUS_SIZE == 45 and "followed by a 45-value *status*" in prose(PAGE)
    layout = (sk.ST_TRIPPED, sk.ST_REASON, sk.ST_INDEX, sk.ST_VALUE, sk.ST_TIME, sk.ST_PRIMED, sk.ST_POSE, sk.ST_RATE,
              sk.ST_FORCE, sk.ST_ACCEL, sk.ST_DURATION, sk.ST_PREVIOUS, sk.ST_SATURATION, sk.ST_DIVERGENCE, sk.ST_STEP)
    assert layout == (0, 1, 2, 3, 4, 5, 6, 12, 18, 24, 30, 36, 42, 43, 44)
    for first in ("0–5", "6–11, 12–17", "18–23", "24–29, 30–35", "36–41", "42, 43, 44"):
        table_row(PAGE, first)
    codes = [(code, name) for code, name in REASONS.items() if code]
    assert codes == [(1, "estop"), (2, "workspace"), (3, "stroke"), (4, "rate"), (5, "force"), (6, "condition"),
                     (7, "tracking"), (8, "tracking_rate"), (9, "saturation"), (10, "sensor"), (11, "encoder"),
                     (12, "estimator")]
    page = (ROOT / PAGE).read_text(encoding="utf-8")
    rows = [page.index(f"| {code} | `{REASONS[code]}` |") for code in sk.PRIORITY]
    assert rows == sorted(rows) and len(sk.PRIORITY) == len(codes)  # the table in the order of priority
    assert (sk.MODE_OFF, sk.MODE_MONITORING, sk.MODE_BRAKING, sk.MODE_HOLDING) == (0, 1, 2, 3)
    assert "`supervisor_state` (0 off, 1 monitoring, 2 braking, 3 holding)" in prose(PAGE)
    assert sl.UNBOUNDED_POSE == 1e6 and "(±1e6 = no bound)" in prose(PAGE)


def test_the_stopping_profile_has_the_quoted_closed_forms():
    v0 = np.array([0.3, 0.0, -0.1, 0.0, 0.4, 1.0])
    a0 = np.array([1.0, 2.0, 0.0, 0.0, -3.0, -30.0])
    decel, jerk_max = np.array(sl.DEFAULT_DECELERATION), np.array(sl.DEFAULT_JERK_MAX)
    T = sk.stopping_time(v0, a0, decel, jerk_max)
    smooth = (2 * np.abs(a0) + np.sqrt(4 * a0**2 + 6 * np.abs(v0) * jerk_max)) / jerk_max
    assert sk.PEAK_SLOPE == 1.5 and np.all(T == np.maximum(np.maximum(1.5 * np.abs(v0) / decel, smooth), 1e-9))
    assert np.all(sk.stopping_time(np.zeros(6), np.zeros(6), decel, jerk_max) == sk.MIN_STOP_TIME)
    assert sk.MIN_STOP_TIME == 1e-9
    times = np.linspace(0.0, T.max(), 40001)
    x, v, a = (np.array(values) for values in zip(*(sk.stopping_reference(t, np.zeros(6), v0, a0, T) for t in times)))
    assert np.all(v[0] == v0) and np.all(a[0] == a0)  # no jump at the trip
    jerk = np.abs(np.diff(a, axis=0)).max(axis=0) / (times[1] - times[0])
    assert np.all(jerk <= jerk_max * (1 + 1e-3))
    braking = np.abs(a - a0 * (1 - 4 * np.minimum(times[:, None] / T, 1) + 3 * np.minimum(times[:, None] / T, 1) ** 2))
    assert np.all(braking.max(axis=0) <= decel * (1 + 1e-9))  # the part v0 p'/T
    assert np.allclose(x[-1], v0 * T / 2 + a0 * T**2 / 12, rtol=1e-12, atol=1e-15)
    assert not v[-1].any() and not a[-1].any()  # every axis at rest by the longest T
    rest, turn = sk.stop_extremes(np.zeros(6), v0, a0, T)
    assert np.all(np.minimum(0, np.minimum(rest, turn)) <= x.min(axis=0) + 1e-15)
    assert np.all(x.max(axis=0) <= np.maximum(0, np.maximum(rest, turn)) + 1e-15)
    speed = np.array([0.45, 0, 0, 0, 0, 0])
    steady = sk.stopping_time(speed, np.zeros(6), decel, jerk_max)[0]
    text = prose(PAGE)
    assert (f"e.g. {two(1e3 * 0.45 * steady / 2)} mm from 0.45 m/s in {two(steady)} s "
            f"(peak {two(1.5 * 0.45 / steady)} m/s²)") in text
    assert f"against {two(1e3 * 0.75 * 0.45**2 / 5.0)} mm for the deceleration limit alone" in text
    for quoted in (("T = max(1.5 |v0| / a, (2 |a0| + sqrt(4 a0² + 6 |v0| j)) / j) (a = deceleration, j = jerk_max; "
                    "at least 1e-9 s)"), "`|p''| ≤ 6` and `|q''| ≤ 4`", "`|p'| ≤ 1.5` (at `u = 1/2`)",
                   "at `x0 + v0 T/2 + a0 T²/12`"):
        assert quoted in text, quoted


# ---------------------------------------------------------------------------- the look-ahead runs
def _approach(mechanism: Mechanism, axis: int, speed: float, limit: float, duration: float,
              sensing: SensingParameters | None = None):
    """Straight from home for the face ``pose_max[axis] = limit`` at ``speed`` (m/s or rad/s):
    the run of tests/test_supervisor.py, its limits and its trip."""
    box = np.full(6, np.inf)
    box[axis] = limit
    limits = SupervisorLimits.for_mechanism(mechanism, pose_max=box)
    rate = np.zeros(6)
    rate[axis] = speed
    home = np.asarray(mechanism.params.home_pose, dtype=float)
    extra = {} if sensing is None else {"sensing": sensing}
    result = simulate(mechanism, Supervised(DigitalAdeNftsm(mechanism, period=H), limits),
                      AffineSinusoidTrajectory(home, rate, []), duration, step=H, **extra)
    assert result.supervisor_event.reason == "workspace"
    return result, limits


def rate_of(axis: int, speed: float) -> np.ndarray:
    """The rate (6,) of ``speed`` along ``axis``."""
    rate = np.zeros(6)
    rate[axis] = speed
    return rate


def test_the_lookahead_trips_a_whole_stop_before_the_face_and_stays_at_its_rest_pose(mechanism):
    text = prose(PAGE)
    assert "heading straight for a face at 0.45 m/s and at 1.8 rad/s, 90 % of the rate limits" in text
    assert 0.45 / 0.5 == 1.8 / 2.0 == 0.9
    overshoot = []
    for axis, speed, limit, unit, scale in ((1, 0.45, 0.48, "mm", 1e3), (4, 1.8, 0.35, "rad", 1.0)):
        result, limits = _approach(mechanism, axis, speed, limit, 0.6)
        event = result.supervisor_event
        stop = 0.5 * speed * sk.stopping_time(rate_of(axis, speed), np.zeros(6), limits.deceleration,
                                               limits.jerk_max)[axis]
        assert limit - event.pose[axis] >= stop  # a whole stopping distance before the face
        peak = result.x[:, axis].max()
        assert peak <= limit - limits.pose_margin[axis]
        overshoot.append(peak - event.rest_pose[axis])
        if axis == 1:
            assert f"a whole stopping distance ({two(scale * stop)} {unit}" in text
            inside = limit - limits.pose_margin[axis] - peak
            assert f"(by {1e3 * inside:.2f} mm on the vertical approach): the margin is unused" in text
            assert f"Checking the current pose alone would have stopped {two(scale * stop)} mm beyond the face" in text
        else:
            assert f"and {two(stop)} rad) before the face" in text
    assert all(value > 0 for value in overshoot)
    assert (f"the largest pose passes the rest pose by {1e6 * overshoot[0]:.0f} µm and {1e6 * overshoot[1]:.0f} µrad "
            "and stays inside `pose_max − pose_margin`") in text


def test_with_encoders_the_pose_stays_inside_by_the_quoted_distances(mechanism):
    inside = []
    for delay in (1, 3):
        sensing = SensingParameters(ideal=False, resolution=1e-6, delay_samples=delay)
        result, limits = _approach(mechanism, 1, 0.45, 0.48, 0.4, sensing)
        inside.append(0.48 - limits.pose_margin[1] - result.x[:, 1].max())
    assert min(inside) > 0
    assert (f"the pose still stays {1e3 * inside[0]:.2f} mm (1 sample) and {1e3 * inside[1]:.2f} mm (3 samples) "
            "inside `pose_max − pose_margin`") in prose(PAGE)


def test_the_stroke_and_condition_runs_are_those_of_the_supervisor_tests():
    text, tests = prose(PAGE), source("test_supervisor.py")
    assert "climbing at 0.2 m/s into a 0.13 m stroke stops below `stroke_max − stroke_margin`" in text
    assert "stroke_max=0.13)" in tests and "_line([0, 0.2, 0, 0, 0, 0])" in tests
    assert "moving laterally into `condition_max = 6` keeps `κ ≤ 6` along the whole stop" in text
    assert "kappa_max = 6.0" in tests and "_line([0.3, 0, 0, 0, 0, 0])" in tests
    assert "assert kappas.max() <= kappa_max" in tests


def test_the_cost_paragraph_names_its_benchmark_and_when_it_ran():
    assert ("`python benchmarks/bench_supervisor.py --duration 3` (paper case 1, 1 ms; measured December 17, 2026 "
            "on the project's shared 2-core machine") in prose(PAGE)
    assert (ROOT / "benchmarks" / "bench_supervisor.py").is_file()


# ---------------------------------------------------------------------------- the adversarial set
def _adversarial_cases() -> dict[str, object]:
    """The runs of tests/test_supervisor_adversarial.py, by the first cell of their row."""
    import test_supervisor_adversarial as adv

    low, high = adv._gait_range(2.0)
    step = {"kind": "step", "value": [200.0, 0, 0, 0, 0, 0], "start": 1.0}
    return {
        "vertical face three quarters up the gait's range": adv._scenario(
            2.0, adv._box(2.0, pose_max={1: low[1] + 0.75 * (high[1] - low[1])})),
        "e-stop mid-stride (1.234 s)": adv._scenario(2.0, {**adv._box(2.0), "estop_time": 1.234}),
        "200 N lateral step at 1 s": adv._scenario(2.0, adv._box(2.0), disturbance=step),
        "30 kg payload, unknown (0.5 s)": adv._scenario(0.5, adv._box(0.5), payload=30.0),
        "10 µm encoder noise": adv._scenario(2.0, adv._box(2.0), noise=10e-6),
        "100 µm encoder noise": adv._scenario(2.0, adv._box(2.0), noise=100e-6),
    }


def _three(value: float) -> str:
    """``value`` with three significant digits, never in exponent form."""
    return f"{value:.{max(0, 2 - math.floor(math.log10(abs(value))))}f}" if value else "0"


def adversarial_row(scenario) -> tuple[str, object]:
    """The cells after the first of the adversarial table's row of ``scenario``'s run, and the run."""
    result = scenario.run()
    limits = scenario.supervisor_limits()
    inside = -np.maximum(limits.pose_min - result.x, result.x - limits.pose_max).max(axis=0)
    event = result.supervisor_event
    room = f"{1e3 * inside[:3].min():.2f} mm, {math.degrees(inside[3:].min()):.2f}°"
    if event is None:
        return f"| none | {room} | – |", result
    after = result.time >= event.time - 1e-12
    jerk = np.abs(np.diff(result.x_d_ddot[after], axis=0)).max(axis=0) / H
    trip = f"`{event.reason}` at {event.time:.3f} s"
    if event.reason == "workspace":
        trip += f", at {two(abs(event.rate[event.index - 1]))} m/s"
    return f"| {trip} | {room} | {_three(jerk[:3].max())} m/s³, {_three(jerk[3:].max())} rad/s³ |", result


@pytest.mark.parametrize("case", list(_adversarial_cases()))
def test_the_adversarial_table_is_the_runs(case):
    cells, result = adversarial_row(_adversarial_cases()[case])
    row = table_row(PAGE, case)
    assert row == f"| {case} {cells}", row
    if case.startswith("30 kg"):  # the limits of the argument quote its errors
        error = np.abs(result.x_d - result.x).max(axis=0)
        event = result.supervisor_event
        assert (f"the law's errors reach {1e3 * error[:3].max():.1f} mm and {math.degrees(error[3:].max()):.1f}° after "
                f"the trip (the trip comes at {event.time:.3f} s, on the tracking error;") in prose(PAGE)
