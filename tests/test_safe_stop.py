"""The drives' own stop at a supervisor's trip: ``[actuation] safe_stop`` (pus6.hardware.safe_stop).

A stuck encoder on the measured gait: without the safe stop the supervisor trips (its force check, set
off by the wrong reading) and its stop, tracked on the stuck reading, diverges (docs/risk.md: every
stuck-encoder session); with it the drives ramp their sliders to rest on their own rates and the
brakes hold the pose. Checked by physics (the
brakes' reaction holds the pose by the forward dynamics; the sliders follow the ramp), both loops
giving the same bits, and the hand-over of a slipping brake to the Python loop.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pus6 import Mechanism
from pus6.errors import InputError, ParameterError, ScenarioError
from pus6.fmi.parameters import drive_parameters, fmu_parameters
from pus6.hardware import Actuation
from pus6.hardware import safe_stop as kernels
from pus6.results import run_metrics
from pus6.scenario import Scenario, load_scenario
from pus6.sweeps.spec import apply_values

#: The risk study's workspace box (studies/risk/*.toml): with it the gait scenario runs supervised.
BOX = {"supervisor.pose_min": [-0.06, 0.32, -0.06, 0.01, -0.31, -0.31],
       "supervisor.pose_max": [0.06, 0.52, 0.06, 0.56, 0.31, 0.31]}
#: Encoder 3 stuck from 1.5 s on, on the measured free-speed gait with its drives and supervisor.
STUCK = {"sensing.stuck_leg": 3, "sensing.stuck_time": 1.5, "duration": 3.0, **BOX}


def stuck_run(loop: str = "auto", **values):
    scenario = apply_values(load_scenario("gait-td-7y"), {**STUCK, "actuation.safe_stop": "always", **values})
    return scenario, scenario.run(loop=loop)


@pytest.fixture(scope="module")
def stopped():
    return stuck_run()


def test_without_the_safe_stop_the_stuck_encoder_run_diverges():
    for mode in ("off", "sensor"):  # the force check trips first: "sensor" does not stop the drives for it
        result = apply_values(load_scenario("gait-td-7y"), {**STUCK, "actuation.safe_stop": mode}).run()
        assert result.supervisor_event is not None and result.supervisor_event.reason == "force"
        assert not result.stable and "divergence limit" in result.failure, result.failure


def test_the_drives_ramp_to_rest_and_the_brakes_hold_the_pose(stopped):
    scenario, result = stopped
    event = result.supervisor_event
    assert event is not None and event.reason == "force", event
    assert result.stable and not result.failure, result.failure
    signals, time = result.signals, result.time
    actuation = scenario.actuation
    trip = int(np.flatnonzero(time >= event.time - 1e-12)[0])
    v0 = signals["d_dot"][trip]
    ramp = kernels.ramp_time(v0, actuation.stop_deceleration, actuation.stop_jerk)
    held = time >= event.time + ramp + actuation.brake_delay - 1e-12
    first = int(np.flatnonzero(held)[0])
    # held: the very same pose and no motion from the clamp on
    assert np.array_equal(signals["x"][first:], np.broadcast_to(signals["x"][first], signals["x"][first:].shape))
    assert not signals["x_dot"][first:].any() and not signals["tau_applied"][first:].any()
    # the ramp: every slider's rate within its falling reference plus the creep a load F gives (F / K_v): at
    # first up to the peak force the drives delivered at the trip (here the wrong reading's, which the ramp
    # starts from), after 30 ms, once the stop's own hold has taken over, 100 N
    creep = 100.0 / actuation.speed_limit_gain
    elapsed = time[trip:first] - event.time
    reference = np.abs(v0) * _ramp(v0, elapsed, actuation.stop_deceleration, actuation.stop_jerk)[0][:, None]
    excess = np.abs(signals["d_dot"][trip:first]) - reference
    assert (excess <= actuation.force_limit / actuation.speed_limit_gain).all()
    assert (excess[elapsed >= 0.03] <= creep).all(), excess[elapsed >= 0.03].max()
    # the stop is short and near: the true pose moved about half the ramp's travel at the trip's rates
    travel = np.abs(signals["d"][first] - signals["d"][trip])
    assert (travel <= np.abs(v0) * ramp / 2 + creep * (ramp + actuation.brake_delay)).all(), travel


def test_an_estop_mid_stride_stops_within_the_ramps_limits():
    # the platform's acceleration by second differences of the true pose (m/s^2), its jerk by third (m/s^3)
    scenario = apply_values(load_scenario("gait-td-7y"), {"supervisor.estop_time": 1.5, "duration": 2.0, **BOX,
                                                          "actuation.safe_stop": "always"})
    result = scenario.run()
    assert result.supervisor_event.reason == "estop" and result.stable, result.failure
    x, h = result.signals["x"][:, :3], scenario.step
    acceleration = np.linalg.norm(np.diff(x, 2, axis=0), axis=1) / h**2
    jerk = np.linalg.norm(np.diff(x, 3, axis=0), axis=1) / h**3
    trip = int(round(1.5 / h))
    actuation = scenario.actuation
    ramp = kernels.ramp_time(result.signals["d_dot"][trip], actuation.stop_deceleration, actuation.stop_jerk)
    end = trip + int(np.ceil(ramp / h - 1e-9))
    held = trip + int(np.ceil((ramp + actuation.brake_delay) / h - 1e-9))
    assert not result.signals["x_dot"][held:].any()
    # on the ramp the platform decelerates by about the sliders' a: the drives follow the ramp through their
    # stiffness, speed regulator and current loop, and the platform's translation is not one slider's
    on_ramp = acceleration[trip - 1 : end].max()
    assert on_ramp <= 1.1 * actuation.stop_deceleration, on_ramp
    # its jerk on the ramp, past the first samples (docs/actuation.md: the gait's own acceleration falls off
    # there), is of the order of the sliders' j, not of a step in acceleration
    ramp_jerk = jerk[trip + 10 : end].max()
    assert ramp_jerk <= 3.0 * actuation.stop_jerk, ramp_jerk
    # the clamp stops what the drives' hold left of the motion: a creep of millimetres per second
    creep = np.linalg.norm(result.signals["x_dot"][held - 1, :3])
    assert creep <= 0.02, creep
    walking, first = jerk[trip - 500 : trip - 3].max(), jerk[trip - 3 : trip + 10].max()
    clamp = acceleration[held - 2 : held + 10].max()
    travel = np.abs(x[trip : held + 1] - x[trip]).max()
    page = (Path(__file__).resolve().parents[1] / "docs" / "actuation.md").read_text()
    row = (f"| the drives' own stop, `stop_jerk` = {actuation.stop_jerk:g} m/s³ | {on_ramp:.2f} m/s² | {first:,.0f} m/s³ | "
           f"{ramp_jerk:,.0f} m/s³ | {creep * 1e3:.1f} mm/s, {clamp:.1f} m/s² in one sample | {travel * 1e3:.1f} mm |")
    assert row in page, row
    assert f"| walking, the 0.5 s before the trip | | {walking:,.0f} m/s³ | | | |" in page


def test_the_brakes_reaction_holds_the_pose_by_the_forward_dynamics(stopped):
    scenario, result = stopped
    plant: Mechanism = scenario.plant()
    signals = result.signals
    held = np.flatnonzero(~signals["x_dot"].any(axis=1) & (result.time > result.supervisor_event.time))
    assert held.size > 100
    for k in held[:: max(1, held.size // 20)]:
        x, reaction, wrench = signals["x"][k], signals["friction"][k], signals["wrench"][k]
        acceleration = plant.forward_dynamics(x, np.zeros(6), reaction, wrench)
        assert np.abs(acceleration).max() < 1e-9, acceleration  # inverse dynamics at rest, undone
        assert (np.abs(reaction) <= scenario.actuation.brake_force).all()


def test_the_compiled_loop_gives_the_python_loops_bits(stopped):
    _, compiled = stopped
    _, python = stuck_run("python")
    assert compiled.loop == "compiled" and python.loop == "python"
    assert np.array_equal(compiled.time, python.time)
    for name, values in python.signals.items():
        assert np.array_equal(compiled.signals[name], values), name
    assert compiled.supervisor_event == python.supervisor_event


def test_a_trip_at_the_first_sample_starts_from_the_saturated_command_in_both_loops():
    # at t = 0 the current loop has delivered nothing yet: the stop starts from the saturated command
    # (Drives.command, DriveState.start); the slider rates at the trip are the rates then, so the first
    # command is that force exactly
    overrides = {"supervisor.estop_time": 0.0, "duration": 0.3, **BOX, "actuation.safe_stop": "always"}
    runs = [apply_values(load_scenario("gait-td-7y"), overrides).run(loop=loop) for loop in ("compiled", "python")]
    compiled, python = runs
    assert compiled.loop == "compiled" and compiled.supervisor_event.time == 0.0 and compiled.stable
    for name, values in python.signals.items():
        assert np.array_equal(compiled.signals[name], values), name
    off = apply_values(load_scenario("gait-td-7y"), {**overrides, "actuation.safe_stop": "off"}).run()
    limit = load_scenario("gait-td-7y").actuation.force_limit
    assert np.array_equal(compiled.signals["tau"][0], np.clip(off.signals["tau"][0], -limit, limit))
    assert not compiled.signals["x_dot"][-1].any()  # held on the brakes by the end

def test_a_brake_that_cannot_hold_stops_the_run_naming_its_slider():
    failures = []
    for loop in ("auto", "python"):
        _, result = stuck_run(loop, **{"actuation.brake_force": 20.0})
        assert not result.stable
        failures.append(result.failure)
    assert "holding brake of slider" in failures[0] and "its holding force is 20 N" in failures[0], failures[0]
    assert failures[0] == failures[1]  # the compiled loop hands the sample to the Python loop, which words it


def test_runs_without_a_sensor_fault_are_not_touched():
    estop = {"supervisor.estop_time": 1.0, "duration": 2.0, **BOX}
    plain = apply_values(load_scenario("gait-td-7y"), estop).run()
    sensor = apply_values(load_scenario("gait-td-7y"), {**estop, "actuation.safe_stop": "sensor"}).run()
    assert plain.supervisor_event.reason == "estop"
    for name, values in plain.signals.items():
        assert np.array_equal(sensor.signals[name], values), name


def test_sensor_mode_stops_the_drives_for_an_encoder_fault():
    jump = {**BOX, "duration": 2.5, "sensing.jump_leg": 2, "sensing.jump_time": 1.5, "sensing.jump_counts": -500}
    result = apply_values(load_scenario("gait-td-7y"), {**jump, "actuation.safe_stop": "sensor"}).run()
    assert result.supervisor_event.reason in ("sensor", "encoder", "estimator"), result.supervisor_event
    assert result.stable, result.failure
    assert not result.signals["x_dot"][-100:].any()  # held at the end


def _ramp(v0, elapsed, deceleration, jerk):
    """The ramp's rate share r and travel share q at each of ``elapsed`` (s)."""
    return np.array([kernels.ramp_shares(e, v0, deceleration, jerk) for e in elapsed]).T


@pytest.mark.parametrize(("jerk", "duration"), [(50.0, 2.0 * np.sqrt(0.3 / 50.0)), (500.0, 0.3 / 5.0 + 5.0 / 500.0)])
def test_the_ramp_keeps_its_deceleration_and_jerk_and_its_travel_is_the_rates_integral(jerk, duration):
    # fastest slider 0.3 m/s at 5 m/s^2: with 50 m/s^3 the deceleration peaks at sqrt(0.3 * 50) < 5 (a triangle),
    # with 500 m/s^3 it is held at 5 (a trapezoid)
    v0 = np.array([0.2, -0.1, 0.0, 0.05, -0.3, 0.1])
    assert kernels.ramp_time(v0, 5.0, jerk) == pytest.approx(duration, rel=1e-12)
    step = 1e-5
    times = np.arange(0.0, duration + 0.02, step)
    share, travel = _ramp(v0, times, 5.0, jerk)
    assert share[0] == 1.0 and travel[0] == 0.0
    after = times >= duration
    assert (share[after] == 0.0).all() and np.allclose(travel[after], duration / 2, rtol=1e-12)
    # the fastest slider's speed 0.3 r: its deceleration within 5 m/s^2 and its jerk within j
    speed = 0.3 * share
    deceleration = -np.diff(speed) / step
    assert (deceleration >= -1e-9).all() and deceleration.max() <= 5.0 + 1e-6
    assert deceleration.max() == pytest.approx(min(5.0, np.sqrt(0.3 * jerk)), rel=1e-3)
    assert np.abs(np.diff(deceleration) / step).max() <= jerk * (1 + 1e-6)
    # the travel share is the integral of the rate share (trapezoidal rule)
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (share[1:] + share[:-1]) * step)))
    assert np.allclose(travel, integral, atol=1e-10)


def test_the_stop_command_starts_from_the_delivered_force():
    v0 = np.array([0.2, -0.1, 0.0, 0.05, -0.3, 0.1])
    d_dot, travel = np.full(6, 0.01), np.full(6, 0.002)
    preload = np.array([80.0, 75.0, 30.0, 70.0, 65.0, 40.0])

    def command(elapsed):
        return kernels.stop_command(elapsed, v0, travel, d_dot, preload, 1e5, 2000.0, 5.0, 50.0)

    assert np.array_equal(command(0.0), preload + 1e5 * (v0 * 0.0 - travel) + 2000.0 * (v0 * 1.0 - d_dot))
    left, share = kernels.ramp_shares(0.05, v0, 5.0, 50.0)
    assert np.allclose(command(0.05), preload + 1e5 * (v0 * share - travel) + 2000.0 * (v0 * left - d_dot))
    end = kernels.ramp_time(v0, 5.0, 50.0)
    assert np.allclose(command(end + 0.01), preload + 1e5 * (v0 * end / 2 - travel) - 2000.0 * d_dot)
    assert kernels.ramp_time(np.zeros(6), 5.0, 50.0) == 0.0 and kernels.brakes_hold(0.0, np.zeros(6), 5.0, 50.0, 0.0)
    assert kernels.ramp_shares(0.01, np.zeros(6), 5.0, 50.0) == (0.0, 0.0)
    assert not kernels.brakes_hold(end + 0.0299, v0, 5.0, 50.0, 0.03)
    assert kernels.brakes_hold(end + 0.0301, v0, 5.0, 50.0, 0.03)


def test_the_brakes_slip_where_a_holding_force_exceeds_them():
    forces = np.array([10.0, -20.0, 30.0, -40.0, 50.0, np.nan])
    assert kernels.slipping_leg(forces, np.full(6, 60.0)) == 6
    assert kernels.slipping_leg(forces, np.array([60.0, 60.0, 60.0, 39.0, 60.0, 60.0])) == 4


@pytest.mark.parametrize(("field", "value", "words"), [
    ("stop_deceleration", 0.0, "stop_deceleration"),
    ("stop_jerk", -50.0, "stop_jerk"),
    ("brake_delay", -0.01, "brake_delay"),
    ("brake_delay", "soon", "brake_delay"),
    ("brake_force", [300.0, 300.0, -1.0, 300.0, 300.0, 300.0], "brake_force"),
    ("safe_stop", "yes", "safe_stop"),
    ("safe_stop", True, "safe_stop"),
])
def test_bad_values_are_refused_naming_them(field, value, words):
    with pytest.raises(ParameterError, match=words):
        Actuation(**{field: value})


def test_the_scenario_reads_the_keys_and_refuses_a_bad_one():
    text = load_scenario("gait-td-7y").text
    scenario = Scenario.from_text(text.replace("[actuation]", '[actuation]\nsafe_stop = "sensor"\nbrake_force = 250.0', 1))
    assert scenario.actuation.safe_stop == "sensor" and (scenario.actuation.brake_force == 250.0).all()
    assert (load_scenario("gait-td-7y").actuation.brake_force == 300.0).all()  # default: the peak force
    with pytest.raises(ScenarioError, match="brake_delay"):
        Scenario.from_text(text.replace("[actuation]", "[actuation]\nbrake_delay = -1.0", 1))
    with pytest.raises(ScenarioError, match="safe_stop"):
        Scenario.from_text(text.replace("[actuation]", '[actuation]\nsafe_stop = "sometimes"', 1))


def test_the_fmus_refuse_the_safe_stop_with_the_reason():
    with pytest.raises(InputError, match="safe_stop"):
        drive_parameters(Actuation(force_limit=300.0, safe_stop="always"))
    scenario = apply_values(load_scenario("gait-td-7y"), {"actuation.safe_stop": "sensor"})
    with pytest.raises(InputError, match="safe_stop = 'sensor' is not supported through the FMUs"):
        fmu_parameters(scenario, scenario.step)


def test_the_numbers_on_the_actuation_page():
    """docs/actuation.md, "The drives' own stop": its example's trip, failure, hold and travel."""
    stuck = {**BOX, "duration": 4.0, "sensing.stuck_leg": 3, "sensing.stuck_time": 2.0}
    off = apply_values(load_scenario("gait-td-7y"), {**stuck, "actuation.safe_stop": "off"}).run()
    scenario = apply_values(load_scenario("gait-td-7y"), {**stuck, "actuation.safe_stop": "always"})
    on = scenario.run()
    page = (Path(__file__).resolve().parents[1] / "docs" / "actuation.md").read_text()
    for result in (off, on):
        assert f"tripped ({result.supervisor_event.reason}) at {result.supervisor_event.time:.3f} s" in page
    assert f"off: tripped (estimator) at 2.002 s; {off.failure}" in page
    time, x = on.time, on.signals["x"]
    held = ~on.signals["x_dot"].any(axis=1) & (time > on.supervisor_event.time)
    assert f"held on the brakes from {time[held][0]:.3f} s" in page
    trip = int(np.searchsorted(time, on.supervisor_event.time - 1e-12))
    travel = np.abs(x[trip:] - x[trip]).max(axis=0)
    words = (f"at most {travel[:3].max() * 1e3:.1f} mm and {np.degrees(travel[3:].max()):.2f}° from its pose at the trip"
             f" until the brakes held it; they\nreact with at most {np.abs(on.signals['friction'][held]).max():.1f} N")
    assert words in page, words


def test_the_metrics_and_the_summary_say_when_the_drives_stopped_and_the_brakes_held(stopped, tmp_path):
    scenario, result = stopped
    metrics = run_metrics(scenario, result)
    held = result.time[~result.signals["x_dot"].any(axis=1) & (result.time > result.supervisor_event.time)]
    assert metrics["safe_stop"] == "always"
    assert metrics["drive_stop_time_s"] == result.supervisor_event.time
    assert metrics["brakes_hold_time_s"] == held[0]  # the stop's rule agrees with the recorded rest
    plain = run_metrics(*stuck_run(**{"actuation.safe_stop": "off"}))
    assert plain["safe_stop"] == "off" and plain["drive_stop_time_s"] is None and plain["brakes_hold_time_s"] is None
    text = tmp_path / "stuck.toml"
    text.write_text(apply_values(scenario, {}).to_toml())
    done = subprocess.run([sys.executable, "-m", "pus6", "run", str(text), "--out", str(tmp_path / "out"), "--no-plots"],
                          capture_output=True, text=True, timeout=300)
    assert f"drives: stopped on their own from t = {result.supervisor_event.time:g} s (safe_stop = 'always'); " \
           f"brakes holding from t = {held[0]:g} s" in done.stdout, done.stdout + done.stderr
