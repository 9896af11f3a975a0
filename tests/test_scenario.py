"""Tests of pus6.scenario: the built-in paper cases, every section of the schema, overrides,
the TOML copy, and one ScenarioError (naming file and key) per kind of malformed file."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

from pus6 import Mechanism, MechanismParameters
from pus6.control import ComputedTorquePD, DigitalAdeNftsm, ForceLimited
from pus6.errors import ScenarioError, ScenarioWarning
from pus6.fmi import fmu_parameters
from pus6.hardware.actuation import RATED_FORCE
from pus6.inputs.disturbances import CsvDisturbance, StepDisturbance, SumDisturbance
from pus6.inputs.trajectories import paper_section52
from pus6.results.metrics import compute_metrics
from pus6.scenario import Scenario, builtin_scenarios, load_scenario
from pus6.sim.simulation import SimulationResult

HOME = [0.0, 0.42, 0.0, 0.0, 0.0, 0.0]
TIMES = np.linspace(0.0, 50.0, 23)

#: The smallest valid scenario; tests append tables to it.
MINIMAL = 'duration = 1.0\n[trajectory]\nkind = "paper-section52"\n'


def scenario_file(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def content(toml_text: str) -> list[str]:
    """The lines of a TOML text without its comment lines."""
    return [line for line in toml_text.splitlines() if not line.startswith("#")]


def load(tmp_path: Path, text: str) -> Scenario:
    return Scenario.from_file(scenario_file(tmp_path, text))


# ---------------------------------------------------------------- built-in paper cases
@pytest.mark.parametrize("name", ["paper-case1", "paper-case2"])
def test_paper_cases_follow_spec(name):
    s = load_scenario(name)
    assert (s.name, s.duration, s.mode, s.step, s.controller_kind) == (name, 50.0, "sampled", 1e-3, "digital-ade-nftsm")
    expected = paper_section52().evaluate(TIMES)
    for got, want in zip(s.trajectory().evaluate(TIMES), expected):
        np.testing.assert_array_equal(got, want)
    x0, x_dot0 = s.initial_state
    np.testing.assert_array_equal(x0, HOME)
    np.testing.assert_array_equal(x_dot0, [0.0, 0.05, 0.0, 0.0, 0.15, 0.0])
    error = s.plant().model_error
    assert (error.eps_M, error.eps_C, error.eps_G) == (0.05, 0.05, 0.05)
    nominal = s.model().model_error
    assert (nominal.eps_M, nominal.eps_C, nominal.eps_G) == (0.0, 0.0, 0.0)
    controller = s.controller()
    assert isinstance(controller, DigitalAdeNftsm) and controller.period == 1e-3


def test_paper_case1_wrench_is_smooth():
    s = load_scenario("paper-case1")
    for t in TIMES:
        w = np.sin(0.5 * t)
        np.testing.assert_allclose(s.disturbance()(t), [5 * w, 5 * w, 5 * w, 0.1 * w, 0.1 * w, 0.1 * w], atol=1e-15)
    assert s.step_times == ()


def test_paper_case2_wrench_is_a_window():
    s = load_scenario("paper-case2")
    assert s.step_times == (5.0, 6.0)
    np.testing.assert_array_equal(s.disturbance()(5.5), [5, 5, 5, 0, 0, 0])
    np.testing.assert_array_equal(s.disturbance()(5.0), np.zeros(6))
    np.testing.assert_array_equal(s.disturbance()(6.0), np.zeros(6))


def test_builtins_are_listed_and_found_by_name_or_path():
    builtins = builtin_scenarios()
    assert {"paper-case1", "paper-case2"} <= set(builtins)
    assert load_scenario(builtins["paper-case1"]).name == "paper-case1"
    with pytest.raises(ScenarioError, match=r"no scenario file or built-in scenario named 'paper-case9'.*paper-case1"):
        load_scenario("paper-case9")
    with pytest.raises(ScenarioError, match=r"missing.toml: scenario file not found"):
        load_scenario("missing.toml")


# ---------------------------------------------------------------- overrides and the TOML copy
def test_overrides_change_the_run_settings():
    s = load_scenario("paper-case2").with_overrides(
        controller="computed-torque", step=0.002, mode="continuous", duration=1.0
    )
    assert (s.controller_kind, s.step, s.mode, s.duration) == ("computed-torque", 0.002, "continuous", 1.0)
    assert isinstance(s.controller(), ComputedTorquePD)
    assert s.step_times == ()  # the steps at 5 and 6 s are after the end
    assert s.overrides == {"controller": "computed-torque", "step": 0.002, "mode": "continuous", "duration": 1.0}
    assert load_scenario("paper-case2").with_overrides().duration == 50.0


def test_a_file_without_name_keeps_its_file_name_under_overrides(tmp_path):
    text = (Path(load_scenario("paper-case1").source).read_text()).replace('name = "paper-case1"', "")
    assert "name =" not in text.split("[")[0]
    (tmp_path / "heavy.toml").write_text(text)
    scenario = load_scenario(tmp_path / "heavy.toml")
    assert scenario.name == "heavy"
    assert scenario.with_overrides(duration=0.2).name == "heavy"


def test_inconsistent_overrides_are_named():
    with pytest.raises(ScenarioError, match=r"paper-case1.toml with duration=0.2005: key 'duration'.*whole number"):
        load_scenario("paper-case1").with_overrides(duration=0.2005)
    with pytest.raises(ScenarioError, match=r"key 'controller.kind': unknown kind 'pid'"):
        load_scenario("paper-case1").with_overrides(controller="pid")


def test_toml_copy_reads_back_to_the_same_scenario(tmp_path):
    trajectory = tmp_path / "data" / "motion.csv"
    trajectory.parent.mkdir()
    paper_section52().to_csv(trajectory, np.linspace(0.0, 2.0, 41))
    original = load(
        tmp_path,
        """
        name = "copy-me"
        duration = 2.0
        [trajectory]
        kind = "csv"
        file = "data/motion.csv"
        [[disturbance]]
        kind = "step"
        value = [1, 0, 0, 0, 0, 0]
        start = 0.5
        [[disturbance]]
        kind = "sinusoid"
        amplitude = [0, 1, 0, 0, 0, 0.5]
        omega = 3.0
        [controller]
        force_limit = [100, 100, 100, 100, 100, 100]
        [controller.smc]
        lam = 12.0
        """,
    ).with_overrides(step=0.002)
    text = original.to_toml()
    assert "# overrides: step = 0.002" in text
    copy = Scenario.from_text(text, "copy.toml", base_dir="/")  # the file path is absolute in the copy
    assert (copy.name, copy.duration, copy.step, copy.step_times) == ("copy-me", 2.0, 0.002, (0.5,))
    assert content(copy.to_toml()) == content(text)
    for t in (0.3, 0.7, 1.9):
        np.testing.assert_array_equal(copy.disturbance()(t), original.disturbance()(t))
        np.testing.assert_array_equal(copy.trajectory().evaluate(t).x, original.trajectory().evaluate(t).x)
    assert original.text.lstrip().startswith('name = "copy-me"')


# ---------------------------------------------------------------- schema sections
def test_sinusoid_trajectory(tmp_path):
    s = load(
        tmp_path,
        """
        duration = 1.0
        [trajectory]
        kind = "sinusoid"
        offset = [0.0, 0.42, 0.0, 0.0, 0.0, 0.0]
        rate = [0.0, 0.01, 0.0, 0.0, 0.0, 0.0]
        [[trajectory.terms]]
        amplitude = [0.01, 0.0, 0.0, 0.0, 0.0, 0.05]
        omega = 2.0
        phase = 0.5
        [[trajectory.terms]]
        amplitude = [0.0, 0.0, 0.005, 0.0, 0.0, 0.0]
        omega = 1.0
        """,
    )
    t = np.linspace(0.0, 1.0, 11)
    x = s.trajectory().evaluate(t).x
    np.testing.assert_allclose(x[:, 0], 0.01 * np.sin(2 * t + 0.5), atol=1e-15)
    np.testing.assert_allclose(x[:, 1], 0.42 + 0.01 * t, atol=1e-15)
    np.testing.assert_allclose(x[:, 2], 0.005 * np.sin(t), atol=1e-15)
    np.testing.assert_allclose(x[:, 5], 0.05 * np.sin(2 * t + 0.5), atol=1e-15)


def test_waypoint_trajectory_passes_through_its_poses(tmp_path):
    s = load(
        tmp_path,
        """
        duration = 3.0
        [trajectory]
        kind = "waypoints"
        times = [0.0, 1.0, 2.0, 3.0]
        poses = [[0, 0.42, 0, 0, 0, 0], [0.01, 0.43, 0, 0, 0.05, 0], [0, 0.44, 0.01, 0, 0, 0], [0, 0.45, 0, 0, 0, 0]]
        """,
    )
    np.testing.assert_allclose(s.trajectory().evaluate(1.0).x, [0.01, 0.43, 0, 0, 0.05, 0], atol=1e-14)
    np.testing.assert_allclose(s.trajectory().evaluate(2.0).x, [0, 0.44, 0.01, 0, 0, 0], atol=1e-14)


def test_csv_files_are_relative_to_the_scenario_file(tmp_path, monkeypatch):
    folder = tmp_path / "study"
    folder.mkdir()
    paper_section52().to_csv(folder / "motion.csv", np.linspace(0.0, 1.0, 21))
    (folder / "push.csv").write_text(
        "time,wrench[1],wrench[2],wrench[3],wrench[4],wrench[5],wrench[6]\n0,0,0,0,0,0,0\n1,2,0,0,0,0,0\n"
    )
    path = scenario_file(
        folder,
        MINIMAL.replace("paper-section52", "csv")
        + 'file = "motion.csv"\n[disturbance]\nkind = "csv"\nfile = "push.csv"\n',
    )
    monkeypatch.chdir(tmp_path)  # elsewhere
    s = Scenario.from_file(path.relative_to(tmp_path))
    assert isinstance(s.disturbance(), CsvDisturbance)
    np.testing.assert_allclose(s.disturbance()(0.5), [1, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(s.trajectory().evaluate(0.5).x, paper_section52().evaluate(0.5).x, atol=1e-6)


def test_disturbance_tables_are_summed(tmp_path):
    s = load(
        tmp_path,
        MINIMAL
        + """
        [[disturbance]]
        kind = "step"
        value = [1, 2, 3, 0, 0, 0]
        start = 0.2
        end = 0.4
        [[disturbance]]
        kind = "none"
        [[disturbance]]
        kind = "step"
        value = [0, 0, 0, 0, 0, 1]
        start = 0.3
        """,
    )
    assert isinstance(s.disturbance(), SumDisturbance)
    assert s.step_times == (0.2, 0.3, 0.4)
    np.testing.assert_array_equal(s.disturbance()(0.35), [1, 2, 3, 0, 0, 1])


def test_payload_mechanism_and_euler_rates(tmp_path):
    s = load(
        tmp_path,
        MINIMAL
        + """
        [payload]
        mass = 3.0
        inertia = [0.02, 0.03, 0.025]
        com = [0.0, 0.05, 0.0]
        known = false
        [mechanism]
        euler_rates = "paper"
        stroke_max = 2.0
        slider_mass = 0.8
        """,
    )
    plant, model = s.plant(), s.model()
    assert plant.params.payload_mass == 3.0 and model.params.payload_mass == 0.0
    np.testing.assert_array_equal(plant.params.payload_inertia, np.diag([0.02, 0.03, 0.025]))
    assert plant.params.stroke_max == model.params.stroke_max == 2.0
    assert plant.params.slider_mass == model.params.slider_mass == 0.8
    assert plant.euler_rates == model.euler_rates == "paper"


def test_travel_limits_are_the_stroke_narrowed_to_the_drives_end_stops(tmp_path):
    """Scenario.travel_limits: the mechanism's stroke narrowed to [actuation] stroke_min/stroke_max,
    each end by whichever is tighter; the supervisor's default stroke is the same travel."""
    sampled = '[simulation]\nmode = "sampled"\nstep = 0.001\n'
    s = load(tmp_path, MINIMAL + "[mechanism]\nstroke_max = 0.3\n[actuation]\nstroke_min = -0.05\n"
             "stroke_max = 0.35\n[supervisor]\nestop_time = 0.5\n" + sampled)
    assert s.travel_limits() == (-0.05, 0.3)
    limits = s.supervisor_limits()
    assert (limits.stroke_min, limits.stroke_max) == s.travel_limits()
    assert load(tmp_path, MINIMAL).travel_limits() == (-np.inf, np.inf)
    assert load_scenario("gait-td-7y").travel_limits() == (-0.05, 0.35)


def test_known_payload_is_in_the_model(tmp_path):
    s = load(tmp_path, MINIMAL + "[payload]\nmass = 2.0\ninertia = [[0.02, 0, 0], [0, 0.03, 0], [0, 0, 0.02]]\n")
    assert s.model().params.payload_mass == 2.0


def test_initial_state_defaults_to_the_reference(tmp_path):
    assert load(tmp_path, MINIMAL).initial_state == (None, None)


def test_controller_tables(tmp_path):
    s = load(
        tmp_path,
        MINIMAL
        + """
        [controller]
        kind = "computed-torque"
        force_limit = 150.0
        [controller.computed-torque]
        kp = [100, 100, 100, 200, 200, 200]
        kd = 20.0
        [controller.digital-ade-nftsm]
        bandwidth = 40.0
        predict = false
        """,
    )
    ctrl = s.controller()
    assert isinstance(ctrl, ForceLimited) and np.all(ctrl.limit == 150.0)
    np.testing.assert_array_equal(ctrl.inner.params.kp, [100, 100, 100, 200, 200, 200])
    digital = s.controller("digital-ade-nftsm", step=0.002).inner
    default = DigitalAdeNftsm(s.model(), period=0.002)
    assert digital.period == 0.002 and digital.params.predict is False
    assert digital.params.gains.k2[0] < default.params.gains.k2[0]  # a slower design


def test_digital_gains_given_directly(tmp_path):
    s = load(tmp_path, MINIMAL + "[controller.digital-ade-nftsm]\nk2 = 5.0e5\nk3 = 900.0\n")
    gains = s.controller().params.gains
    assert gains.k2[0] == 5.0e5 and gains.k3[0] == 900.0


def test_the_cosimulation_setup_holds_the_run_in_one_record(tmp_path):
    """:meth:`Scenario.cosimulation_setup`: everything a co-simulation master needs, for its step;
    the start state is the reference at t = 0 where the scenario gives none."""
    s = load(
        tmp_path,
        MINIMAL + "[initial]\nx_dot = [0.0, 0.01, 0.0, 0.0, 0.0, 0.0]\n"
        "[controller]\nkind = \"computed-torque\"\nforce_limit = 150.0\n[controller.computed-torque]\nkd = 20.0\n",
    )
    setup = s.cosimulation_setup(2e-3)
    assert (setup.name, setup.step, setup.controller_kind) == (s.name, 2e-3, "computed-torque")
    assert setup.gains == {"kd": 20.0}
    np.testing.assert_array_equal(setup.x0, HOME)
    np.testing.assert_array_equal(setup.x_dot0, [0.0, 0.01, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(setup.force_limit, np.full(6, 150.0))
    assert isinstance(setup.controller, ForceLimited) and isinstance(setup.controller.inner, ComputedTorquePD)
    assert setup.plant.params == s.plant().params and setup.model.params == s.model().params
    assert setup.supervisor is None and setup.actuation is None and setup.sensing.ideal
    assert s.cosimulation_setup().step == s.step == 1e-3


# ---------------------------------------------------------------- the default force limit
HEAVY = MINIMAL + "[payload]\nmass = 1000.0\n"


def test_a_payload_the_default_force_limit_cannot_hold_warns_and_the_limit_applies():
    """Issue 20, item 7: a 1000 kg payload ran "stable" at 1,646 N with no word. A payload (or
    drives) without a force limit gets the drives' rating RATED_FORCE, a warning says that it cannot
    hold the load, and the limit reaches the controller, the FMUs' parameters and the metrics."""
    hold = Mechanism(MechanismParameters.paper().replace(payload_mass=1000.0)).inverse_dynamics(HOME, [0] * 6, [0] * 6)
    with pytest.warns(ScenarioWarning) as record:
        s = Scenario.from_text(HEAVY, "heavy.toml")
    (warning,) = record
    message = str(warning.message)
    assert message.startswith("heavy.toml: key 'controller.force_limit': actuator ")
    assert f"must push {np.abs(hold).max():.4g} N to hold the platform with the payload of 1000 kg still" in message
    assert f"more than the default force limit {RATED_FORCE:g} N" in message and "docs/actuation.md" in message
    assert s.force_limit == RATED_FORCE == 300.0
    controller = s.controller()
    assert isinstance(controller, ForceLimited) and np.all(controller.limit == RATED_FORCE)
    np.testing.assert_array_equal(s.cosimulation_setup().force_limit, np.full(6, RATED_FORCE))
    parameters = fmu_parameters(s, 1e-3)["controller"]
    assert [parameters[f"force_limit[{i}]"] for i in range(1, 7)] == [RATED_FORCE] * 6
    assert "# [controller] force_limit: 300 N by default" in s.to_toml()
    with warnings.catch_warnings():
        warnings.simplefilter("error", ScenarioWarning)
        result = s.run(duration=0.5)  # once, for the scenario as read: the overrides change no load
    assert not result.stable and np.abs(result.tau).max() <= RATED_FORCE  # it falls; nothing claims otherwise
    assert compute_metrics(result, (), s.force_limit)["force_limit_N"] == [RATED_FORCE] * 6


def test_the_default_force_limit_is_the_drives_rating_and_an_explicit_one_is_kept():
    with warnings.catch_warnings():
        warnings.simplefilter("error", ScenarioWarning)
        drives = Scenario.from_text(MINIMAL + "[actuation]\nforce_limit = 250.0\n[payload]\nmass = 5.0\n")
        np.testing.assert_array_equal(drives.force_limit, np.full(6, 250.0))  # [actuation] force_limit
        np.testing.assert_array_equal(drives.cosimulation_setup().force_limit, np.full(6, 250.0))
        friction = Scenario.from_text(MINIMAL + "[actuation]\ncoulomb_friction = 8.0\n")
        assert friction.force_limit == RATED_FORCE  # drives without a rating in the file: the default rating
        for extra in ("[actuation]\nforce_limit = 250.0\n", "[payload]\nmass = 5.0\n", ""):
            kept = Scenario.from_text(MINIMAL + extra + "[controller]\nforce_limit = 40.0\n")
            assert kept.force_limit == 40.0 and np.all(kept.controller().limit == 40.0)
            assert "by default" not in kept.to_toml()
        assert Scenario.from_text(MINIMAL).force_limit is None  # no drives, no payload: ideal actuators
        assert "by default" not in Scenario.from_text(MINIMAL).to_toml()
    with pytest.raises(ScenarioError, match="key 'controller.force_limit': actuator .* more than its force limit 40 N"):
        Scenario.from_text(HEAVY + "[controller]\nforce_limit = 40.0\n")  # an explicit limit is still refused


def test_builtins_keep_their_force_limits_and_warn_nothing():
    """The paper cases have neither drives nor a payload (no limit, as in the paper); the gait presets
    take their drives' 300 N, and without the drives (as the FMU reference runs) the same default."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", ScenarioWarning)
        for name in builtin_scenarios():
            s = load_scenario(name)
            if name.startswith("paper"):
                assert s.force_limit is None and not isinstance(s.controller(), ForceLimited)
                np.testing.assert_array_equal(s.cosimulation_setup().force_limit, np.full(6, np.inf))
            elif s.child is not None:  # the child in the loop: ideal actuators at the default limit
                assert s.actuation is None and s.force_limit_origin == "default"
                np.testing.assert_array_equal(s.force_limit, np.full(6, 300.0))
            else:
                np.testing.assert_array_equal(s.force_limit, s.actuation.force_limit)
                np.testing.assert_array_equal(s.cosimulation_setup().force_limit, np.full(6, 300.0))
                ideal = Scenario({k: v for k, v in s.data.items() if k != "actuation"}, s.source, s.base_dir)
                assert ideal.force_limit == RATED_FORCE


def test_the_force_limit_warning_reaches_the_command_line(tmp_path):
    path = scenario_file(tmp_path, HEAVY)
    command = [sys.executable, "-m", "pus6", "run", str(path), "--duration", "0.2", "--out", str(tmp_path / "out")]
    done = subprocess.run([*command, "--quiet", "--no-plots"], capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 1, done.stderr  # the platform falls: the run stops early
    warning = next(line for line in done.stderr.splitlines() if "more than the default force limit 300 N" in line)
    assert warning.startswith("pus6 run: warning: "), done.stderr  # the command's own form, no file:line
    assert "ScenarioWarning" not in done.stderr
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["force_limit_N"] == [300.0] * 6


def test_run_simulates_the_scenario(tmp_path):
    result = load_scenario("paper-case1").run(duration=0.01)
    assert isinstance(result, SimulationResult) and result.stable
    assert result.time.size == 11
    np.testing.assert_array_equal(result.signals["x"][0], HOME)
    w = np.sin(0.5 * 0.01)
    np.testing.assert_allclose(result.signals["wrench"][-1], [5 * w] * 3 + [0.1 * w] * 3)


# ---------------------------------------------------------------- malformed files
MALFORMED = [
    ("syntax", 'duration = 1.0\n[trajectory\nkind = "x"\n', r"not valid TOML: .*line 2"),
    ("unknown-top-key", "durration = 2.0\n" + MINIMAL, r"key 'durration': unknown key"),
    ("key-in-wrong-table", MINIMAL + "description = 'x'\n", r"key 'trajectory.description': unknown key"),
    (
        "unknown-table-key",
        MINIMAL + '[disturbance]\nkind = "step"\nvalue = [0,0,0,0,0,0]\nstart = 1.0\nstop = 2.0\n',
        r"key 'disturbance.stop': unknown key; expected one of: .*end",
    ),
    ("missing-duration", '[trajectory]\nkind = "paper-section52"\n', r"key 'duration': missing required key"),
    ("missing-trajectory", "duration = 1.0\n", r"key 'trajectory': missing required key"),
    (
        "missing-kind-key",
        MINIMAL + '[disturbance]\nkind = "sinusoid"\namplitude = [0,0,0,0,0,0]\n',
        r"key 'disturbance.omega': missing required key",
    ),
    (
        "wrong-type",
        'duration = "50"\n[trajectory]\nkind = "paper-section52"\n',
        r"key 'duration': expected a number, got a string",
    ),
    (
        "wrong-type-bool",
        MINIMAL + "[model_error]\neps_M = true\n",
        r"key 'model_error.eps_M': expected a number, got a boolean",
    ),
    (
        "wrong-length",
        MINIMAL + '[disturbance]\nkind = "sinusoid"\namplitude = [5, 5, 5]\nomega = 0.5\n',
        r"key 'disturbance.amplitude': expected an array of 6 numbers, got an array of 3 numbers",
    ),
    (
        "not-numbers",
        MINIMAL + '[initial]\nx = [0, "0.42", 0, 0, 0, 0]\n',
        r"key 'initial.x': expected numbers, found a string",
    ),
    (
        "unknown-trajectory-kind",
        'duration = 1.0\n[trajectory]\nkind = "spiral"\n',
        r"key 'trajectory.kind': unknown kind 'spiral'; expected one of paper-section52, sinusoid, waypoints, csv",
    ),
    (
        "unknown-disturbance-kind",
        MINIMAL + '[[disturbance]]\nkind = "none"\n[[disturbance]]\nkind = "gust"\n',
        r"key 'disturbance\[2\].kind': unknown kind 'gust'",
    ),
    ("unknown-controller", MINIMAL + '[controller]\nkind = "pid"\n', r"key 'controller.kind': unknown kind 'pid'"),
    (
        "unknown-gain",
        MINIMAL + "[controller.smc]\nlam = 1.0\nlambda = 2.0\n",
        r"key 'controller.smc.lambda': unknown key",
    ),
    (
        "bad-gain",
        MINIMAL + "[controller.computed-torque]\nkp = -1.0\n",
        r"key 'controller.computed-torque': kp must be > 0",
    ),
    (
        "gains-twice",
        MINIMAL + "[controller.digital-ade-nftsm]\nk2 = 1e5\nk3 = 10.0\nbandwidth = 20.0\n",
        r"key 'controller.digital-ade-nftsm': give either k2 and k3 or bandwidth",
    ),
    ("bad-mode", MINIMAL + '[simulation]\nmode = "hybrid"\n', r"key 'simulation.mode': unknown kind 'hybrid'"),
    ("bad-step", MINIMAL + "[simulation]\nstep = -0.001\n", r"key 'simulation.step': expected a number > 0"),
    (
        "fractional-steps",
        MINIMAL.replace("1.0", "0.0105"),
        r"key 'duration': 0.0105 s is not a whole number of steps of 0.001 s",
    ),
    (
        "step-order",
        MINIMAL + '[disturbance]\nkind = "step"\nvalue = [0,0,0,0,0,0]\nstart = 2.0\nend = 1.0\n',
        r"key 'disturbance': step end .* must be after its start",
    ),
    (
        "missing-csv",
        MINIMAL + '[disturbance]\nkind = "csv"\nfile = "nowhere.csv"\n',
        r"key 'disturbance.file': .*nowhere.csv: disturbance file not found",
    ),
    (
        "bad-trajectory-csv",
        'duration = 1.0\n[trajectory]\nkind = "csv"\nfile = "bad-scenario.toml"\n',
        r"key 'trajectory.file': .*bad-scenario.toml: missing column\(s\) time",
    ),
    (
        "model-error",
        MINIMAL + "[model_error]\neps_M = -2.0\n",
        r"key 'model_error': modelling error eps_M must be finite and > -1",
    ),
    (
        "mechanism-key",
        MINIMAL + "[mechanism]\nlink_lenght = 0.3\n",
        r"key 'mechanism.link_lenght': unknown key; expected one of: euler_rates, gravity, ",
    ),
    (
        "mechanism-value",
        MINIMAL + "[mechanism]\nlink_length = -0.3\n",
        r"key 'mechanism': parameter 'link_length' must be positive",
    ),
    (
        "payload-twice",
        MINIMAL + "[payload]\nmass = 1.0\n[mechanism]\npayload_mass = 2.0\n",
        r"key 'mechanism.payload_mass': the payload is also given in \[payload\]",
    ),
    (
        "payload-shape",
        MINIMAL + "[payload]\ninertia = [[1, 0], [0, 1]]\n",
        r"key 'payload.inertia': expected an array of shape \(3, 3\)",
    ),
    (
        "unreachable-start",
        MINIMAL + "[initial]\nx = [0.5, 0.42, 0, 0, 0, 0]\n",
        r"key 'initial.x': pose .* is unreachable",
    ),
    (
        "short-trajectory",
        'duration = 5.0\n[trajectory]\nkind = "waypoints"\ntimes = [0, 1, 2, 3]\n'
        "poses = [[0, 0.42, 0, 0, 0, 0], [0, 0.42, 0, 0, 0, 0], [0, 0.42, 0, 0, 0, 0], [0, 0.42, 0, 0, 0, 0]]\n",
        r"key 'trajectory': defined for t in \[0, 3\] s, not for the whole run \[0, 5\] s",
    ),
    (
        "waypoint-count",
        'duration = 1.0\n[trajectory]\nkind = "waypoints"\ntimes = [0, 1, 2, 3]\nposes = [[0, 0.42, 0, 0, 0, 0]]\n',
        r"key 'trajectory.poses': expected an array of shape \(4, 6\), got an array of shape \(1, 6\)",
    ),
    (
        "table-expected",
        'duration = 1.0\ntrajectory = "paper-section52"\n',
        r"key 'trajectory': expected a table, got a string",
    ),
]


@pytest.mark.parametrize("text, message", [case[1:] for case in MALFORMED], ids=[case[0] for case in MALFORMED])
def test_malformed_scenarios_name_file_key_and_problem(tmp_path, text, message):
    path = scenario_file(tmp_path, text, "bad-scenario.toml")
    with pytest.raises(ScenarioError, match=message) as info:
        Scenario.from_file(path)
    assert str(info.value).startswith(f"{path}: ")
    assert "\n" not in str(info.value)


def test_step_disturbance_kind_is_recognised(tmp_path):
    s = load(tmp_path, MINIMAL + '[disturbance]\nkind = "step"\nvalue = [0, 0, 0, 1, 0, 0]\nstart = 0.5\n')
    assert isinstance(s.disturbance(), StepDisturbance) and s.step_times == (0.5,)
