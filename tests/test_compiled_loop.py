"""The compiled loop (pus6.sim.compiled) against the Python loop of pus6.sim.simulation: the same
samples bit for bit (every recorded signal, encoders, drives and supervisor included), the same
stop reasons and supervisor events, the same condition statistics."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from hand_over import FirstCallFails, record_hand_overs

from pus6 import Mechanism
from pus6.control import ComputedTorquePD, DigitalAdeNftsm, DigitalAdeNftsmParameters
from pus6.errors import InputError
from pus6.inputs.disturbances import CsvDisturbance, SinusoidDisturbance, StepDisturbance, SumDisturbance
from pus6.inputs.trajectories import AffineSinusoidTrajectory, Sinusoid
from pus6.safety import Supervised, SupervisorLimits
from pus6.scenario import Scenario, builtin_scenarios, load_scenario
from pus6.sim.compiled import choose_loop, compiled_case
from pus6.sim.compiled import loop as compiled_loop
from pus6.sim.compiled.runner import chunk_samples
from pus6.sim.interrupt import StopRequest
from pus6.sim.simulation import SIGNALS, simulate
from pus6.sweeps.spec import apply_values

TOLERANCE = 1e-9


def _both(scenario: Scenario, **kwargs):
    return scenario.run(loop="python", **kwargs), scenario.run(loop="compiled", **kwargs)


def _assert_same(python, compiled) -> None:
    """The two runs are the same bits: every recorded signal, the outcome, the supervisor's event."""
    assert python.loop == "python" and compiled.loop == "compiled"
    assert compiled.time.shape == python.time.shape
    np.testing.assert_array_equal(compiled.time, python.time)
    assert set(compiled.signals) == set(python.signals) >= set(SIGNALS)
    for name, values in python.signals.items():
        np.testing.assert_array_equal(compiled.signals[name], values, err_msg=name)
    assert compiled.stable == python.stable and compiled.failure == python.failure
    assert compiled.max_condition == python.max_condition
    assert compiled.max_condition_time == python.max_condition_time
    assert compiled.near_singular_samples == python.near_singular_samples
    assert compiled.controller == python.controller
    assert compiled.supervised == python.supervised
    assert repr(compiled.supervisor_event) == repr(python.supervisor_event)  # repr: an e-stop's limit is NaN


@pytest.mark.parametrize("name, duration", [("paper-case1", 50.0), ("paper-case2", 12.0)])
def test_paper_cases_match_the_python_loop(name, duration):
    python, compiled = _both(load_scenario(name).with_overrides(duration=duration))
    assert python.stable and python.time.size == round(duration / 1e-3) + 1
    _assert_same(python, compiled)
    # the poses within 1e-9 m / rad in absolute terms too
    assert np.max(np.abs(compiled.signals["x"] - python.signals["x"])) <= TOLERANCE


def test_an_unknown_payload_plant_matches_the_python_loop():
    """Plant and model differ in their inertia (the compiled loop computes the plant's own
    terms); with a known payload they are equal and it shares the model's."""
    base = load_scenario("paper-case1").with_overrides(duration=3.0)
    unknown = apply_values(base, {"payload.mass": 20.0, "payload.known": False})
    case = compiled_case(unknown.plant(), unknown.controller(), unknown.step)
    assert not np.array_equal(case.plant[0], case.model[0])
    python, compiled = _both(unknown)
    assert python.stable
    _assert_same(python, compiled)
    known = apply_values(base, {"payload.mass": 20.0})
    case = compiled_case(known.plant(), known.controller(), known.step)
    assert np.array_equal(case.plant[0], case.model[0])
    # the payload's unknown weight shows in the lumped uncertainty (Eq. 31), not a known one's
    known_dq = known.run(loop="compiled").signals["dq"][:, 1]
    assert np.max(np.abs(python.signals["dq"][:, 1])) > 5 * np.max(np.abs(known_dq))


def _scenario(body: str, duration: float = 1.0, tmp_path=None) -> Scenario:
    head = f'name = "t"\nduration = {duration}\n'
    return Scenario.from_text(head + body, base_dir=tmp_path)


GAIT = '[trajectory]\nkind = "gait"\nstride_time = 0.6\nramp_strides = 1\n'


def test_gait_with_a_summed_csv_and_step_disturbance_and_a_force_limit(tmp_path):
    times = np.linspace(0.0, 2.0, 21)
    wrench = np.column_stack([3.0 * np.sin(times), np.cos(times), times, 0.01 * times, np.zeros(21), -0.02 * times])
    lines = ["time," + ",".join(f"wrench[{j}]" for j in range(1, 7))]
    lines += [",".join(repr(float(v)) for v in (t, *w)) for t, w in zip(times, wrench)]
    (tmp_path / "wrench.csv").write_text("\n".join(lines) + "\n")
    body = (
        GAIT
        + '[[disturbance]]\nkind = "csv"\nfile = "wrench.csv"\n'
        + '[[disturbance]]\nkind = "step"\nvalue = [2, 0, -2, 0, 0.1, 0]\nstart = 0.4\nend = 0.9\n'
        + '[controller]\nkind = "digital-ade-nftsm"\nforce_limit = 400.0\n'
        + '[model_error]\neps_M = 0.1\n'
    )
    python, compiled = _both(_scenario(body, 1.5, tmp_path))
    assert python.stable
    _assert_same(python, compiled)


def test_a_diverging_run_stops_at_the_same_sample_for_the_same_reason():
    body = (
        '[trajectory]\nkind = "paper-section52"\n'
        '[disturbance]\nkind = "step"\nvalue = [0, 0, 3000, 0, 0, 0]\nstart = 0.2\n'
    )
    python, compiled = _both(_scenario(body, 2.0))
    assert not python.stable and "divergence limit" in python.failure
    assert 0.2 < python.time[-1] < 2.0
    _assert_same(python, compiled)


@pytest.mark.filterwarnings("ignore::pus6.errors.NearSingularWarning")
def test_a_run_into_a_singular_pose_stops_at_the_same_sample_for_the_same_reason():
    # Section 5.1 trajectory (1) reaches the singular configuration after about 10.6 s.
    body = '[trajectory]\nkind = "sinusoid"\noffset = [0, 0.42, 0, 0, 0, 0]\nrate = [0, 0, 0, 0, -0.1, -0.1]\n'
    python, compiled = _both(_scenario(body, 12.0))
    assert not python.stable and python.failure.startswith("stopped at t = ")
    assert 9.0 < python.time[-1] < 12.0
    _assert_same(python, compiled)


def test_a_stop_request_ends_the_compiled_run_between_chunks():
    scenario = load_scenario("paper-case1").with_overrides(duration=2.0)
    chunk = chunk_samples(2001)
    polls = []

    def stop() -> bool:
        polls.append(len(polls))
        return len(polls) > 3  # the fourth poll asks to stop

    compiled = scenario.run(loop="compiled", stop=stop)
    assert compiled.time.size == 3 * chunk and not compiled.stable
    assert compiled.failure == f"interrupted at t = {compiled.time[-1]:.6g} s"
    full = scenario.run(loop="python")
    np.testing.assert_allclose(compiled.signals["x"], full.signals["x"][: 3 * chunk], rtol=0, atol=TOLERANCE)


def test_a_stop_before_the_first_sample_records_nothing():
    stop = StopRequest()
    stop.request()
    result = load_scenario("paper-case1").with_overrides(duration=0.1).run(loop="compiled", stop=stop)
    assert result.time.size == 0 and result.failure == "interrupted before the first sample"


def test_the_observer_and_progress_see_every_sample():
    scenario = load_scenario("paper-case2").with_overrides(duration=0.5)
    seen, fractions = [], []
    result = scenario.run(loop="compiled", observer=lambda t, v: seen.append((t, v["x"].copy())), progress=fractions.append)
    assert [t for t, _ in seen] == result.time.tolist()
    np.testing.assert_array_equal(np.array([x for _, x in seen]), result.signals["x"])
    assert fractions == sorted(fractions) and fractions[-1] == 1.0


@pytest.mark.parametrize("kind", ["ade-nftsm", "nftsm", "computed-torque", "smc"])
def test_the_other_controller_kinds_match_the_python_loop(kind):
    # The plain zero-order hold of the continuous ADE-NFTSM diverges at h = 1 ms (docs/sampling.md):
    # its run is a diverging one, the others track.
    scenario = load_scenario("paper-case2").with_overrides(duration=6.0, controller=kind)
    python, compiled = _both(scenario)
    assert python.stable == (kind != "ade-nftsm"), python.failure
    _assert_same(python, compiled)


class _OwnLaw(ComputedTorquePD):
    """A controller pus6 does not know (a subclass): the compiled loop cannot run it."""


def test_auto_falls_back_and_compiled_names_what_it_lacks():
    plant = Mechanism.paper()
    trajectory = AffineSinusoidTrajectory([0, 0.42, 0, 0, 0, 0])
    own = _OwnLaw(plant)
    assert simulate(plant, own, trajectory, 0.05).loop == "python"
    with pytest.raises(InputError, match="does not support controller _OwnLaw"):
        simulate(plant, own, trajectory, 0.05, loop="compiled")
    assert load_scenario("paper-case1").with_overrides(duration=0.05).run().loop == "compiled"
    with pytest.raises(InputError, match="does not support continuous mode"):
        load_scenario("paper-case1").with_overrides(duration=0.05, mode="continuous").run(loop="compiled")
    with pytest.raises(InputError, match="loop must be one of"):
        load_scenario("paper-case1").with_overrides(duration=0.05).run(loop="numba")


def test_unsupported_runs_are_named():
    plant = Mechanism.paper()
    controller = DigitalAdeNftsm(plant, period=1e-3)
    assert "design period" in compiled_case(plant, controller, 2e-3)
    assert choose_loop("auto", plant, _OwnLaw(plant), 1e-3, {}) is None
    assert compiled_case(plant, controller, 1e-3, {"continuous mode": True}) == "continuous mode"
    supervised = Supervised(_OwnLaw(plant))
    assert compiled_case(plant, supervised, 1e-3).startswith("controller _OwnLaw")


def test_with_numba_turned_off_auto_runs_python_and_compiled_says_why(monkeypatch):
    """NUMBA_DISABLE_JIT=1 (numba's config flag, set here for the test): the compiled loop's C
    calls cannot run as plain Python, so ``auto`` runs the Python loop and ``compiled`` refuses."""
    from numba import config

    plant = Mechanism.paper()
    controller = DigitalAdeNftsm(plant, period=1e-3)
    assert choose_loop("auto", plant, controller, 1e-3, {}) is not None
    monkeypatch.setattr(config, "DISABLE_JIT", True)
    assert choose_loop("auto", plant, controller, 1e-3, {}) is None
    with pytest.raises(InputError, match=r"does not support numba turned off \(NUMBA_DISABLE_JIT=1\)"):
        choose_loop("compiled", plant, controller, 1e-3, {})


@pytest.mark.parametrize(
    "switches", [{"predict": False}, {"implicit_reaching": False}, {"predict": False, "implicit_reaching": False,
                                                                   "implicit_estimate": False}]
)
def test_the_digital_laws_ablation_switches_match(switches):
    plant = Mechanism.paper().with_model_error(0.05, 0.05, 0.05)
    params = dataclasses.replace(DigitalAdeNftsmParameters.for_period(1e-3), **switches)
    controller = DigitalAdeNftsm(plant.nominal(), params=params)
    assert not isinstance(compiled_case(plant, controller, 1e-3), str)
    trajectory = AffineSinusoidTrajectory([0, 0.42, 0, 0, 0, 0], sinusoids=[Sinusoid([0.01, 0, 0.02, 0.05, 0, 0.03], 2.0)])
    disturbance = SinusoidDisturbance([5, 5, 5, 0.1, 0.1, 0.1], 0.5)
    python, compiled = (
        simulate(plant, controller, trajectory, 0.5, disturbance=disturbance, loop=loop) for loop in ("python", "auto")
    )
    _assert_same(python, compiled)


def test_explicit_estimate_matches_too():
    plant = Mechanism.paper().with_model_error(0.05, 0.05, 0.05)
    params = DigitalAdeNftsmParameters.for_period(1e-3)
    controller = DigitalAdeNftsm(plant.nominal(), params=dataclasses.replace(params, implicit_estimate=False))
    trajectory = AffineSinusoidTrajectory(
        [0, 0.42, 0, 0, 0, 0], sinusoids=[Sinusoid([0.01, 0, 0.02, 0.05, 0, 0.03], 2.0), Sinusoid([0, 0.01, 0, 0, 0.1, 0], 3.0, 0.5)]
    )
    disturbance = SumDisturbance([SinusoidDisturbance([5, 5, 5, 0.1, 0.1, 0.1], 0.5), StepDisturbance([0, 5, 0, 0, 0, 0], 0.3, 0.6)])
    runs = [
        simulate(plant, controller, trajectory, 1.0, disturbance=disturbance, loop=loop) for loop in ("python", "compiled")
    ]
    _assert_same(*runs)


def test_a_disturbance_that_fails_mid_run_is_reported_as_by_the_python_loop():
    plant = Mechanism.paper()
    controller = DigitalAdeNftsm(plant, period=1e-3)
    short = CsvDisturbance([0.0, 0.25], np.zeros((2, 6)))  # defined up to 0.25 s only
    trajectory = AffineSinusoidTrajectory([0, 0.42, 0, 0, 0, 0])
    runs = [simulate(plant, controller, trajectory, 0.5, disturbance=short, loop=loop) for loop in ("python", "compiled")]
    assert runs[0].failure.startswith("stopped at t = 0.251 s") and runs[0].time.size == 251
    _assert_same(*runs)


def test_pus6_run_loop_and_format_options(tmp_path, capsys):
    from pus6.cli import main
    from pus6.results import load_results

    out = tmp_path / "run"
    args = ["run", "paper-case1", "--duration", "0.2", "--no-plots", "--quiet"]
    assert main([*args, "--out", str(out), "--loop", "python", "--format", "parquet"]) == 0
    printed = capsys.readouterr().out
    assert "in-process, python loop" in printed and "results written in" in printed
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json", "scenario.toml", "timeseries.parquet"]
    metrics = load_results(out).metrics
    assert metrics["loop"] == "python" and 0 < metrics["wall_time_s"] < 60
    assert main([*args, "--out", str(tmp_path / "again"), "--loop", "compiled"]) == 0
    assert json.loads((tmp_path / "again" / "metrics.json").read_text())["loop"] == "compiled"
    np.testing.assert_allclose(
        load_results(tmp_path / "again").signals["x"], load_results(out).signals["x"], rtol=0, atol=TOLERANCE
    )
    status = main([*args, "--out", str(tmp_path / "ct"), "--loop", "compiled", "--mode", "continuous"])
    assert status != 0
    assert "loop='compiled' does not support continuous mode" in capsys.readouterr().err


# ---------------------------------------------------------------------- every built-in, encoders, drives, supervisor
#: The built-ins with the child in the loop (docs/assistance.md; compiled: tests/test_compiled_child.py).
CHILD_BUILTINS = sorted(name for name in builtin_scenarios() if load_scenario(name).child is not None)


@pytest.mark.parametrize("name", sorted(set(builtin_scenarios()) - set(CHILD_BUILTINS)))
def test_every_builtin_scenario_runs_compiled_and_equals_the_python_loop(name):
    """``loop = "auto"`` picks the compiled loop for every built-in without the child (the gait presets:
    encoders, drives and a payload), and it gives the Python loop's bits; the gait presets past their
    two-stride ramp."""
    scenario = load_scenario(name)
    scenario = scenario.with_overrides(duration=2.0 if name.startswith("gait") else 1.0)
    python, compiled = scenario.run(loop="python"), scenario.run()
    assert python.stable and compiled.loop == "compiled"
    _assert_same(python, compiled)


@pytest.mark.parametrize("name", CHILD_BUILTINS)
def test_the_child_builtins_run_compiled_under_auto(name):
    result = load_scenario(name).run(duration=0.01)
    assert result.stable and result.loop == "compiled"


def _paper(duration: float, tables: str = "") -> Scenario:
    """paper-case1 for ``duration`` (s) with more TOML tables."""
    return Scenario.from_text(load_scenario("paper-case1").with_overrides(duration=duration).to_toml() + tables)


def _sensing(noise_std: float = 0.0, delay: int = 1, seed: int = 7) -> str:
    return f"\n[sensing]\nideal = false\nresolution = 1e-6\nnoise_std = {noise_std}\nseed = {seed}\ndelay_samples = {delay}\n"


DRIVES = """
[actuation]
force_limit = 300.0
speed_limit = 0.5
current_loop_bandwidth = 500.0
coulomb_friction = 8.0
viscous_friction = 30.0
"""


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_encoders_with_noise_and_delay_match(delay):
    scenario = _paper(0.5, _sensing(noise_std=2e-6, delay=delay))
    python, compiled = _both(scenario)
    assert python.stable
    _assert_same(python, compiled)
    quiet = _paper(0.5, _sensing(delay=delay)).run(loop="compiled")
    assert not np.array_equal(quiet.signals["x_meas"], compiled.signals["x_meas"])  # the noise is in it


def test_drives_with_the_speed_limiter_acting_match():
    scenario = _paper(0.5, _sensing() + DRIVES.replace("speed_limit = 0.5", "speed_limit = 0.04"))
    python, compiled = _both(scenario)
    assert python.stable and compiled.signals["speed_limited"].any()
    _assert_same(python, compiled)


def test_an_end_stop_stops_both_loops_with_the_same_words():
    d0 = load_scenario("paper-case1").plant().inverse_kinematics([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])
    scenario = _paper(1.0, DRIVES + f"stroke_max = {float(d0.max()) + 0.01}\n")
    python, compiled = _both(scenario)
    assert not python.stable and "upper end stop" in python.failure and 0.05 < python.time[-1] < 1.0
    _assert_same(python, compiled)


SUPERVISED = """
[trajectory]
kind = "sinusoid"
offset = [0.0, 0.42, 0.0, 0.0, 0.0, 0.0]
rate = [0.0, 0.3, 0.0, 0.0, 0.0, 0.0]
[supervisor]
"""


@pytest.mark.parametrize(
    "reason, limits, hardware",
    [
        ("workspace", "pose_max = [inf, 0.45, inf, inf, inf, inf]", ""),
        ("workspace", "pose_max = [inf, 0.45, inf, inf, inf, inf]", _sensing(delay=3) + DRIVES),
        ("estop", "estop_time = 0.15", _sensing()),
        ("force", "force_max = 25.0", DRIVES),
    ],
    ids=["workspace", "workspace-encoders-drives", "estop-encoders", "force-drives"],
)
def test_supervisor_trips_match(reason, limits, hardware):
    scenario = _scenario(SUPERVISED + limits + "\n" + hardware, 0.4)
    python, compiled = _both(scenario)
    assert python.stable and python.supervisor_event.reason == reason
    _assert_same(python, compiled)


def test_an_estop_callable_is_evaluated_at_each_sample():
    plant = Mechanism.paper()
    pressed = []

    def estop(t: float) -> bool:
        pressed.append(t)
        return t >= 0.2

    controller = Supervised(DigitalAdeNftsm(plant, period=1e-3), SupervisorLimits.for_mechanism(plant), estop=estop)
    trajectory = AffineSinusoidTrajectory([0, 0.42, 0, 0, 0, 0], sinusoids=[Sinusoid([0.02, 0, 0, 0, 0.1, 0], 4.0)])
    python = simulate(plant, controller, trajectory, 0.4, loop="python")
    assert pressed == [k * 1e-3 for k in range(401)]
    compiled = simulate(plant, controller, trajectory, 0.4)
    assert python.supervisor_event.reason == "estop" and python.supervisor_event.time == pytest.approx(0.2)
    _assert_same(python, compiled)


@pytest.mark.parametrize("noise_std, seed", [(0.3, 1), (0.03, 2)])
def test_readings_without_a_pose_by_newton_hand_over_at_once(noise_std, seed, monkeypatch):
    """The first reading's pose needs more than Newton's method from the home pose: with noise of
    0.3 m none exists (the run stops, worded by the estimator), with 0.03 m continuation finds it
    and the Python loop goes on; either way from the first sample."""
    handed = record_hand_overs(monkeypatch)
    python, compiled = _both(_paper(0.1, _sensing(noise_std=noise_std, seed=seed)))
    assert handed == [0]
    if noise_std == 0.3:
        assert python.failure.startswith("stopped at t = 0 s: sensing: the encoder readings give no pose")
    else:
        assert python.time.size > 1
    _assert_same(python, compiled)


def test_a_hand_over_mid_run_puts_estimator_noise_drives_and_supervisor_where_they_were(monkeypatch):
    """Encoders with noise and a delay of two samples, drives, a supervisor tripped by its e-stop:
    the compiled loop hands sample 250 over, and the Python loop continues from the state it
    left (the delay line, the estimates, the noise generator, the drives' lag and energies, the
    supervisor's status) to the same bits as a run in the Python loop alone."""
    scenario = _paper(0.5, _sensing(noise_std=2e-6, delay=2) + DRIVES + "[supervisor]\nestop_time = 0.1\n")
    handed = record_hand_overs(monkeypatch)
    flaky = FirstCallFails(250 * 1e-3)
    x0, x_dot0 = scenario.initial_state
    runs = [
        simulate(scenario.plant(), scenario.controller(), scenario.trajectory(), 0.5, disturbance=disturbance, x0=x0,
                 x_dot0=x_dot0, sensing=scenario.sensing, actuation=scenario.actuation, loop=loop)
        for disturbance, loop in ((flaky.wrench, "python"), (flaky, "compiled"))
    ]
    assert flaky.failed == 1 and handed == [250]
    assert runs[0].stable and runs[0].supervisor_event.reason == "estop"
    _assert_same(*runs)


def test_one_compiled_specialisation_serves_every_run():
    """Ideal or encoders, ideal actuators or drives, with or without supervisor and force limit:
    the same argument types, so numba compiles the loop once."""
    for tables in ("", _sensing(), DRIVES, "[supervisor]\nestop_time = 0.01\n"):
        _paper(0.02, tables).run(loop="compiled")
    limited = _paper(0.02).to_toml().replace('kind = "digital-ade-nftsm"', 'kind = "digital-ade-nftsm"\nforce_limit = 500.0')
    Scenario.from_text(limited).run(loop="compiled")
    assert len(compiled_loop.run_samples.signatures) == 1
