"""Realistic sensing (pus6.hardware.sensing): encoders, delay, pose by forward kinematics, rate
by a filtered backward difference; its place in the sampled loop and in scenarios.

The chain is checked against independent computations: the quantisation error of the pose
against the bound ``res/2`` mapped through ``J^-1``, the noise against its statistics, the rate
estimate against a ramp and against the closed-form frequency response at the gait
frequencies, the delay against the undelayed chain shifted, the recorded measurements against
the true state N samples earlier, and ideal sensing against a loop written out here.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from test_codegen import MECH, PACKED, evaluate  # noqa: F401 - evaluate: the fixture for generated functions

from pus6 import Mechanism
from pus6.control import Reference
from pus6.errors import ConvergenceError, InputError, ParameterError, ScenarioError
from pus6.hardware import Encoders, PoseEstimator, SensingParameters
from pus6.hardware import sensing_kernels as sk
from pus6.hardware.sensing import FK_ITERATIONS, FK_TOLERANCE, rate_response
from pus6.model import kinematics as kin
from pus6.model.dynamics import rk4_substeps
from pus6.results.metrics import compute_metrics
from pus6.scenario import Scenario, load_scenario
from pus6.sim.simulation import MEASURED_SIGNALS, SIGNALS, simulate

H = 1e-3


@pytest.fixture(scope="module")
def mech() -> Mechanism:
    return Mechanism.paper()


@pytest.fixture(scope="module")
def case1() -> Scenario:
    return load_scenario("paper-case1")


def _poses(mech: Mechanism, n: int, seed: int = 3) -> np.ndarray:
    """Random poses around home: translations within 30 mm, angles within 0.2 rad."""
    rng = np.random.default_rng(seed)
    spread = np.array([0.03, 0.03, 0.03, 0.2, 0.2, 0.2])
    return np.asarray(mech.params.home_pose) + rng.uniform(-1, 1, (n, 6)) * spread


def _run(scenario: Scenario, duration: float, sensing=None, controller=None, **options):
    x0, x_dot0 = scenario.initial_state
    return simulate(
        scenario.plant(), scenario.controller() if controller is None else controller, scenario.trajectory(),
        duration, disturbance=scenario.disturbance(), x0=x0, x_dot0=x_dot0, step=scenario.step, sensing=sensing,
        **options,
    )


# ---------------------------------------------------------------------- encoders and pose
def test_quantised_pose_error_is_within_half_a_count_mapped_through_the_jacobian(mech):
    res = 1e-6
    encoders = Encoders(mech, res, 0.0, 0)
    worst_ratio = 0.0
    for x in _poses(mech, 200):
        d = mech.inverse_kinematics(x)
        reading = encoders.read(x)
        assert np.all(np.abs(reading - d) <= res / 2 * (1 + 1e-9))
        assert np.allclose(reading / res, np.round(reading / res), rtol=0, atol=1e-6)  # whole counts
        x_meas = mech.forward_kinematics(reading, guess=x)
        J = mech.jacobian(x)
        # to first order the pose error is J^-1 (reading - d); it is bounded by res/2 times the
        # row sums of |J^-1|
        linear = np.linalg.solve(J, reading - d)
        assert np.abs(x_meas - x - linear).max() <= 1e-3 * np.abs(linear).max()  # second order: ~|x_meas - x|
        bound = res / 2 * np.abs(np.linalg.inv(J)).sum(axis=1)
        assert np.all(np.abs(x_meas - x) <= bound * (1 + 1e-6) + 1e-13)
        worst_ratio = max(worst_ratio, float(np.max(np.abs(x_meas - x) / bound)))
    assert worst_ratio > 0.3  # the bound is not vacuous


def test_noise_has_its_statistics_and_a_seed_reproduces_it(mech):
    x = np.asarray(mech.params.home_pose)
    d = mech.inverse_kinematics(x)
    sigma, n = 2e-5, 4000
    first = Encoders(mech, 0.0, sigma, 11)
    again = Encoders(mech, 0.0, sigma, 11)
    other = Encoders(mech, 0.0, sigma, 12)
    a = np.array([first.read(x) for _ in range(n)]) - d
    b = np.array([again.read(x) for _ in range(n)]) - d
    c = np.array([other.read(x) for _ in range(n)]) - d
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    assert np.all(np.abs(a.mean(axis=0)) < 4 * sigma / math.sqrt(n))
    assert np.allclose(a.std(axis=0), sigma, rtol=0.06)
    assert abs(np.corrcoef(a[:-1, 0], a[1:, 0])[0, 1]) < 4 / math.sqrt(n)  # white
    # with quantisation the reading is noise + rounding: still whole counts
    quantised = Encoders(mech, 1e-6, sigma, 11)
    q = np.array([quantised.read(x) for _ in range(100)])
    assert np.allclose(q / 1e-6, np.round(q / 1e-6), rtol=0, atol=1e-6)
    assert np.all(np.abs(q - (a[:100] + d)) <= 0.5e-6 * (1 + 1e-9))


def test_newton_step_kernel_repeats_the_library_forward_kinematics_bit_for_bit(mech):
    packed = mech.kernel_data().packed
    for x in _poses(mech, 50, seed=5):
        d = mech.inverse_kinematics(x)
        guess = x + np.array([1e-3, -2e-3, 1e-3, 0.01, -0.02, 0.01])
        lib = kin.forward_kinematics_newton(d, guess, packed, 1e-12, 50)
        ours = sk.fk_newton(d, guess, packed, 1e-12, 50)
        assert np.array_equal(lib[0], ours[0]) and lib[1] == ours[1] and lib[2] == ours[2]
    far = np.array([0.5, 0.42, 0.0, 0.0, 0.0, 0.0])  # 0.5 m to the side: legs cannot reach, both say NaN
    d_home = mech.inverse_kinematics(mech.params.home_pose)
    assert math.isnan(sk.fk_newton_step(far, d_home, packed)[1])
    assert math.isnan(kin.forward_kinematics_newton(d_home, far, packed, 1e-12, 50)[2])
    assert math.isnan(sk.fk_newton(d_home, far, packed, 1e-12, 50)[2])


def test_noise_of_many_readings_at_once_and_a_resumed_estimator_go_on_as_one_reading_at_a_time(mech):
    """What the compiled loop relies on (pus6.sim.compiled.carry): ``Encoders.noise(n)`` is the noise the
    next n readings add, the generator can be put back, and an estimator resumed from another's state
    gives the same poses and rates, bit for bit."""
    x = np.asarray(mech.params.home_pose)
    d = mech.inverse_kinematics(x)
    reading, drawn = Encoders(mech, 1e-6, 3e-6, 4), Encoders(mech, 1e-6, 3e-6, 4)
    start = drawn.generator_state
    noise = drawn.noise(5)
    assert noise.shape == (5, 6) and np.all(noise != 0.0)
    for row in noise:
        np.testing.assert_array_equal(reading.read_positions(d), drawn.quantise(d + row))
    drawn.generator_state = start
    np.testing.assert_array_equal(drawn.noise(5), noise)
    assert not Encoders(mech, 1e-6, 0.0, 4).noise(3).any()
    readings = _translation_readings(mech, 0.002 * np.sin(0.05 * np.arange(12)))
    through, resumed = PoseEstimator(mech, H, 2, 100.0), PoseEstimator(mech, H, 2, 100.0)
    for r in readings[:7]:
        through.update(r)
    state = through.state()
    assert len(state.readings) == 3 and state.pose is not None
    resumed.resume(state)
    for r in readings[7:]:
        for a, b in zip(through.update(r), resumed.update(r)):
            np.testing.assert_array_equal(a, b)
    with pytest.raises(ParameterError, match="holds at most 3 readings, got 4"):
        resumed.resume(type(state)((*state.readings, readings[0]), state.pose, state.rate))


def test_unreadable_encoders_stop_the_estimator_with_the_reason(mech):
    estimator = PoseEstimator(mech, H, 0, 100.0)
    with pytest.raises(ConvergenceError, match="sensing: the encoder readings give no pose"):
        estimator.update(np.array([0.1, 0.1, 0.1, 0.1, 0.1, 0.6]))  # one slider 0.5 m above the rest


# ---------------------------------------------------------------------- rate estimate
def _translation_readings(mech: Mechanism, path) -> list[np.ndarray]:
    home = np.asarray(mech.params.home_pose)
    return [mech.inverse_kinematics(home + np.array([0.0, p, 0.0, 0.0, 0.0, 0.0])) for p in path]


def test_rate_is_exact_on_a_ramp_after_settling(mech):
    v = np.array([0.02, -0.05, 0.01, 0.1, -0.2, 0.15])
    k = np.arange(400)
    poses = np.asarray(mech.params.home_pose) + np.outer(k * H, v)
    estimator = PoseEstimator(mech, H, 0, 100.0)
    rates = np.array([estimator.update(mech.inverse_kinematics(x))[1] for x in poses])
    # the filter pole (1 - g) = 0.61 per sample (100 Hz): after 100 samples the start is forgotten;
    # what remains is the FK tolerance / h
    assert np.allclose(rates[100:], v, rtol=0, atol=1e-8)
    assert np.abs(rates[5] - v).max() > 1e-3  # it did have to settle (started at rest)


@pytest.mark.parametrize("frequency", [1.0, 2.0])
@pytest.mark.parametrize("delay", [0, 1])
def test_rate_gain_and_phase_lag_match_the_frequency_response(mech, frequency, delay):
    params = SensingParameters.realistic(resolution=0.0, delay_samples=delay)
    amplitude, omega = 0.01, 2 * math.pi * frequency
    t = np.arange(int(round(4 / frequency / H))) * H
    estimator = PoseEstimator(mech, H, delay, params.cutoff)
    rates = np.array([estimator.update(d)[1][1] for d in _translation_readings(mech, amplitude * np.sin(omega * t))])
    keep = t >= 2 / frequency  # two whole cycles after settling
    # least squares rate = a cos(wt) + b sin(wt): gain and phase against the true A w cos(wt)
    basis = np.column_stack((np.cos(omega * t[keep]), np.sin(omega * t[keep])))
    a, b = np.linalg.lstsq(basis, rates[keep], rcond=None)[0]
    gain, lag = math.hypot(a, b) / (amplitude * omega), math.atan2(b, a)  # G cos(wt - lag)
    want_gain, want_lag = rate_response(frequency, H, params.filter_gain(H), delay)
    assert gain == pytest.approx(want_gain, abs=1e-6)
    assert lag == pytest.approx(want_lag, abs=1e-6)
    assert params.rate_phase_lag(frequency, H) == want_lag
    # the documented numbers (docs/sensing.md): 200 Hz filter, h = 1 ms
    lag_percent = 100 * want_lag / (2 * math.pi)
    assert lag_percent == pytest.approx({(1.0, 0): 0.130, (1.0, 1): 0.230, (2.0, 0): 0.259, (2.0, 1): 0.459}[frequency, delay],
                                        abs=0.001)


def test_filter_gain_is_the_backward_euler_low_pass():
    tau = 1 / (2 * math.pi * 100.0)
    assert sk.filter_gain(100.0, H) == pytest.approx(H / (tau + H), rel=1e-15)
    # DC gain one, half-sample lag of the bare difference as the cutoff grows
    assert rate_response(1e-6, H, 0.5)[0] == pytest.approx(1.0, abs=1e-9)
    assert rate_response(10.0, H, 1.0)[1] == pytest.approx(math.pi * 10.0 * H, rel=1e-12)


# ---------------------------------------------------------------------- delay
def test_delay_shifts_pose_and_rate_by_exactly_n_samples(mech):
    rng = np.random.default_rng(8)
    poses = np.asarray(mech.params.home_pose) + np.cumsum(rng.normal(0, 1e-4, (60, 6)), axis=0)
    readings = [Encoders(mech, 1e-6, 0.0, 0).read(x) for x in poses]
    rate0 = np.array([0.0, 0.05, 0.0, 0.0, 0.15, 0.0])
    outputs = {}
    for n in (0, 3):
        estimator = PoseEstimator(mech, H, n, 100.0)
        estimator.reset(rate0)
        outputs[n] = [estimator.update(d) for d in readings]
    for k in range(3, 60):
        assert np.array_equal(outputs[3][k][0], outputs[0][k - 3][0])
        assert np.array_equal(outputs[3][k][1], outputs[0][k - 3][1])
    for k in range(3):  # before the first reading leaves the line: that reading's pose, the start rate
        assert np.array_equal(outputs[3][k][0], outputs[0][0][0])
        assert np.array_equal(outputs[3][k][1], rate0)


# ---------------------------------------------------------------------- the sampled loop
def test_ideal_sensing_is_the_exact_state_feedback_loop(case1):
    """``sensing=None``, ``ideal = true`` and a loop written out here give the same bits."""
    duration = 0.2
    plain = _run(case1, duration)
    ideal = _run(case1, duration, SensingParameters())
    assert set(plain.signals) == set(SIGNALS) == set(ideal.signals)
    for name in SIGNALS:
        assert np.array_equal(plain.signals[name], ideal.signals[name]), name
    plant, controller, trajectory = case1.plant(), case1.controller(), case1.trajectory()
    x, x_dot = (np.asarray(v, dtype=float) for v in case1.initial_state)
    state = controller.initial_state()
    for k in range(int(round(duration / H)) + 1):
        assert np.array_equal(x, plain.x[k]) and np.array_equal(x_dot, plain.x_dot[k])
        t = k * H
        sample = trajectory.evaluate(t)
        ref = Reference(sample.x, sample.x_dot, sample.x_ddot)
        out, state = controller.sample(t, state, x, x_dot, ref, H)
        x, x_dot = plant.integrate_held(x, x_dot, out.tau, case1.disturbance()(t), H, rk4_substeps(H))


def test_recorded_measurements_are_the_quantised_readings_of_n_samples_ago(case1):
    sensing = SensingParameters.realistic(delay_samples=2, resolution=1e-6)
    result = _run(case1, 0.3, sensing)
    assert result.stable, result.failure
    assert list(result.signals) == [*SIGNALS, *MEASURED_SIGNALS]
    assert "x_meas[1]" in result.columns() and "x_dot_meas[6]" in result.columns()
    model = case1.model()
    encoders = Encoders(case1.plant(), 1e-6, 0.0, 0)
    for k in range(2, result.time.size, 7):
        reading = encoders.read(result.x[k - 2])
        assert np.abs(model.inverse_kinematics(result.x_meas[k]) - reading).max() <= 1e-12
    assert np.array_equal(result.x_meas[0], result.x_meas[2])
    assert np.array_equal(result.x_dot_meas[0], result.x_dot[0])  # the estimator starts with the run's rate


def test_encoder_feedback_on_paper_case1_is_stable_worse_than_ideal_and_bounded(case1):
    duration = 5.0
    ideal = _run(case1, duration)
    realistic = _run(case1, duration, SensingParameters.realistic())
    noisy = _run(case1, duration, SensingParameters.realistic(noise_std=1e-6, seed=4))
    for result in (ideal, realistic, noisy):
        assert result.stable, result.failure
    error = {name: np.abs(r.x - r.x_d).max(axis=0) for name, r in
             (("ideal", ideal), ("realistic", realistic), ("noisy", noisy))}
    # the one-sample delay lags the rotation beta (0.15 rad/s) by about 0.15 mrad
    assert error["realistic"][4] > 1.5 * error["ideal"][4]
    assert np.all(error["realistic"][:3] < 0.1e-3) and np.all(error["realistic"][3:] < 0.5e-3)
    assert np.all(error["noisy"][:3] < 0.1e-3) and np.all(error["noisy"][3:] < 0.5e-3)
    # the metrics split the error into sensing (x_meas - x) and tracking (x_meas - x_d)
    metrics = compute_metrics(realistic)
    assert metrics["max_abs_sensing_error_per_axis"] == np.abs(realistic.x_meas - realistic.x).max(axis=0).tolist()
    assert metrics["max_abs_tracking_error_per_axis"] == np.abs(realistic.x_meas - realistic.x_d).max(axis=0).tolist()
    assert metrics["max_abs_sensing_error_per_axis"][4] == pytest.approx(0.15 * H, rel=0.2)  # beta rate x delay
    assert compute_metrics(ideal)["max_abs_sensing_error_per_axis"] is None


def test_sensing_needs_the_sampled_mode_and_a_parameters_object(case1):
    with pytest.raises(InputError, match="needs mode = 'sampled'"):
        _run(case1, 0.01, SensingParameters.realistic(), mode="continuous")
    with pytest.raises(InputError, match="SensingParameters"):
        _run(case1, 0.01, {"ideal": False})


def test_readings_without_a_pose_stop_the_run_with_the_reason(case1):
    """Encoder noise of 0.3 m gives slider readings that no pose of the mechanism has."""
    result = _run(case1, 0.05, SensingParameters.realistic(noise_std=0.3, seed=1))
    assert not result.stable
    assert result.failure.startswith("stopped at t = 0 s: sensing: the encoder readings give no pose")
    assert result.time.size == 0


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"resolution": -1e-6}, "resolution must be a finite number >= 0"),
        ({"noise_std": math.nan}, "noise_std must be a finite number >= 0"),
        ({"cutoff": 0.0}, "cutoff must be a finite number > 0"),
        ({"delay_samples": 1.5}, "delay_samples must be a whole number >= 0"),
        ({"seed": -1}, "seed must be a whole number >= 0"),
        ({"ideal": 1}, "ideal must be true or false"),
    ],
)
def test_bad_sensing_parameters_are_named(changes, message):
    with pytest.raises(ParameterError, match=message):
        SensingParameters(**changes)


# ---------------------------------------------------------------------- scenarios
def test_scenario_sensing_table_reads_writes_back_and_runs(case1):
    text = case1.to_toml() + "\n[sensing]\ndelay_samples = 2\nresolution = 5e-7\nnoise_std = 1e-7\nseed = 9\n"
    scenario = Scenario.from_text(text)
    want = SensingParameters(ideal=False, resolution=5e-7, noise_std=1e-7, seed=9, delay_samples=2)
    assert scenario.sensing == want
    assert Scenario.from_text(scenario.to_toml()).sensing == want
    assert case1.sensing == SensingParameters() and Scenario.from_text(case1.to_toml() + "[sensing]\nideal = true\n").sensing.ideal
    assert Scenario.from_text(case1.to_toml() + "[sensing]\nideal = false\n").sensing == SensingParameters.realistic()
    result = scenario.run(duration=0.05)
    assert result.stable and "x_meas" in result.signals


@pytest.mark.parametrize(
    "table, message",
    [
        ("ideal = true\nseed = 1", "key 'sensing.seed': ideal = true is exact state feedback"),
        ("resolution = -1.0", "key 'sensing.resolution': sensing resolution must be a finite number >= 0"),
        ("delay_samples = 1.5", "key 'sensing.delay_samples': expected a whole number, got 1.5"),
        ("cutoff = 0", "key 'sensing.cutoff': sensing cutoff must be a finite number > 0"),
        ("ideal = 1", "key 'sensing.ideal': expected true or false"),
        ("delay = 1", "key 'sensing.delay': unknown key; expected one of: cutoff, delay_samples, ideal, jump_counts, "
                      "jump_leg, jump_time, noise_std, resolution, seed, stuck_leg, stuck_time"),
    ],
)
def test_bad_sensing_tables_name_the_key_and_the_problem(case1, table, message):
    with pytest.raises(ScenarioError, match=message.replace("(", r"\(").replace(")", r"\)")):
        Scenario.from_text(case1.to_toml() + "\n[sensing]\n" + table + "\n")


def test_encoder_feedback_refuses_the_continuous_mode_in_a_scenario(case1):
    scenario = Scenario.from_text(case1.to_toml() + "\n[sensing]\nideal = false\n")
    with pytest.raises(ScenarioError, match="key 'sensing': encoder feedback .* needs simulation mode 'sampled'"):
        scenario.with_overrides(mode="continuous")


# ---------------------------------------------------------------------- generated C (native FMU)
def test_generated_sensing_functions_equal_the_kernels(evaluate):
    """The functions the native controller FMU calls give the kernels' bits (CasADi's evaluation
    of the recorded graphs, as the generated C runs them)."""
    rng = np.random.default_rng(17)
    n = 300
    home = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])
    x = home + rng.uniform(-1, 1, (n, 6)) * [0.05, 0.04, 0.05, 0.2, 0.2, 0.2]
    d = np.array([kin.slider_positions(home + rng.uniform(-1, 1, 6) * 0.02, PACKED) for _ in range(n)])
    x_prev, rate = x + rng.normal(0, 1e-4, (n, 6)), rng.normal(0, 0.1, (n, 6))
    cutoff, h = rng.uniform(10.0, 1000.0, (n, 1)), rng.uniform(1e-4, 1e-2, (n, 1))
    gain = np.array([[sk.filter_gain(c, hh)] for c, hh in zip(cutoff[:, 0], h[:, 0])])
    out = evaluate({
        "fk_newton_step": np.hstack([x, d, np.tile(MECH, (n, 1))]),
        "filter_gain": np.hstack([cutoff, h]),
        "rate_filter_step": np.hstack([x, x_prev, rate, gain, h]),
    })
    ref = np.array([np.concatenate([step[0], [step[1]]]) for step in (sk.fk_newton_step(x[k], d[k], PACKED)
                                                                     for k in range(n))])
    assert np.array_equal(out["fk_newton_step"], ref)
    assert np.array_equal(out["filter_gain"], gain)
    ref = np.array([sk.rate_filter_step(x[k], x_prev[k], rate[k], gain[k, 0], h[k, 0]) for k in range(n)])
    assert np.array_equal(out["rate_filter_step"], ref)


def test_the_native_controller_uses_the_sensing_constants():
    root = Path(__file__).resolve().parent.parent
    native = root / "fmu_src" / "native"
    from pus6.codegen.headers import controller_config_header

    source = (native / "model_controller.c").read_text()
    generated = controller_config_header()  # generated into the controller FMU's sources
    assert int(re.search(r"#define PUS6_FK_ITERATIONS (\d+)", generated).group(1)) == FK_ITERATIONS
    assert float(re.search(r"#define PUS6_FK_TOLERANCE (\S+)", generated).group(1)) == FK_TOLERANCE
    assert "PUS6_FK_ITERATIONS" in source and "PUS6_FK_TOLERANCE" in source
    assert not re.search(r"#define \w*FK_(ITERATIONS|TOLERANCE)", source)
    from pus6.codegen.headers import controller_constants_header
    from pus6.hardware.sensing import MAX_DELAY_SAMPLES

    constants = controller_constants_header()  # included by model_controller.h for the delay line
    assert int(re.search(r"#define PUS6_MAX_DELAY_SAMPLES (\d+)", constants).group(1)) == MAX_DELAY_SAMPLES
    header = (native / "model_controller.h").read_text()
    assert "readings[PUS6_MAX_DELAY_SAMPLES + 1][6]" in header and "PUS6_MAX_DELAY_SAMPLES" in source
    python_fmu = (root / "fmu_src" / "controller.py").read_text()  # the Python FMU imports the same limit
    assert "MAX_DELAY_SAMPLES" in python_fmu and not re.search(r"^MAX_DELAY_SAMPLES =", python_fmu, re.MULTILINE)
