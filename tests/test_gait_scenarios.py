"""The built-in gait scenarios (issue 10, item 2; the measured cycle since issue 21), the one-harmonic
examples that keep ``shape = "harmonic"`` and the payload the controller knows in part."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
import pytest

from pus6.errors import ScenarioError
from pus6.hardware import Actuation
from pus6.inputs.gait import AXES, GaitTrajectory, gait_preset, stride_time_for
from pus6.inputs.gait_data import DATA_FILE, SPEED_CLASSES, normative_cycle
from pus6.inputs.gait_measured import CP_CHANGES, MeasuredGaitTrajectory, measured_gait
from pus6.inputs.gait_translations import height_for
from pus6.results import run_metrics
from pus6.scenario import BUILTIN_DIR, Scenario, builtin_scenarios, load_scenario

#: name: body mass of the child (kg)
GAIT_BUILTINS = {"gait-td-7y": 25.0, "gait-cp-7y": 25.0, "gait-fast-12y": 44.0}
#: name: (speed class, age in years, population) of the measured cycle each built-in runs
MEASURED = {"gait-td-7y": ("free", 7, "td"), "gait-cp-7y": ("free", 7, "cp"), "gait-fast-12y": ("fast", 12, "td")}
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
#: The one-harmonic examples: the built-in each repeats with ``shape = "harmonic"``
HARMONIC_EXAMPLES = {"gait-harmonic-td-7y": "gait-td-7y", "gait-harmonic-cp-7y": "gait-cp-7y"}
#: The table's angles (tilt, obliquity, rotation) as pose indices and signs (docs/gait.md)
TABLE_AXES = ((AXES.index("tilt"), 1.0), (AXES.index("obliquity"), 1.0), (AXES.index("rotation"), -1.0))


@pytest.mark.parametrize("name", list(GAIT_BUILTINS))
def test_gait_builtin_is_configured_as_documented(name):
    scenario = load_scenario(name)
    assert name in builtin_scenarios()
    assert scenario.duration == 30.0 and scenario.step == 1e-3 and scenario.mode == "sampled"
    assert scenario.controller_kind == "digital-ade-nftsm"
    assert isinstance(scenario.trajectory(), GaitTrajectory)
    plant, model = scenario.plant().params, scenario.model().params
    assert plant.payload_mass == pytest.approx(0.4 * GAIT_BUILTINS[name])  # 40 % of the child
    assert model.payload_mass == pytest.approx(0.8 * plant.payload_mass)  # unknown by 20 %
    np.testing.assert_allclose(model.payload_inertia, 0.8 * plant.payload_inertia)
    assert np.all(np.linalg.eigvalsh(plant.payload_inertia) > 0)
    assert not scenario.sensing.ideal and scenario.sensing.delay_samples == 1
    assert scenario.sensing.resolution == 1e-6
    assert isinstance(scenario.actuation, Actuation) and np.all(np.isfinite(scenario.actuation.force_limit))


@pytest.mark.parametrize("name", list(GAIT_BUILTINS))
def test_gait_builtin_runs_the_measured_cycle_its_description_states(name):
    scenario = load_scenario(name)
    trajectory = scenario.trajectory()
    assert isinstance(trajectory, MeasuredGaitTrajectory) and scenario.data["trajectory"]["shape"] == "measured"
    speed, age, population = MEASURED[name]
    api = measured_gait(speed, age=age, population=population)
    times = np.linspace(0, 30, 3001)
    np.testing.assert_array_equal(trajectory.evaluate(times).x, api.evaluate(times).x)
    # the stride the description states is the one it runs (from the data's age table)
    assert re.search(rf"stride [^;)]*\b{trajectory.stride_time:.3f} s[;)]", scenario.description), scenario.description
    assert re.search(rf"\b{SPEED_CLASSES[speed]}[ -]class\b", scenario.description), scenario.description
    assert trajectory.stride_time == pytest.approx(
        stride_time_for(age, speed) * (CP_CHANGES["stride"] if population == "cp" else 1.0), rel=1e-12)


def test_the_scenario_table_of_the_gait_page_states_what_each_builtin_runs():
    page = (Path(__file__).resolve().parent.parent / "docs" / "gait-scenarios.md").read_text(encoding="utf-8")
    for name, (speed, age, population) in MEASURED.items():
        (row,) = [line for line in page.splitlines() if line.startswith(f"| `{name}` |")]
        stride = load_scenario(name).trajectory().stride_time
        assert (f"`population = \"{population}\"`, `speed = \"{speed}\"`, `age = {age}`: the "
                f"{SPEED_CLASSES[speed]} class") in row, row
        assert f"stride {stride:.3f} s, height {height_for(age):.3f} m" in row, row


def published_mean(speed: str) -> np.ndarray:
    """The normative table's mean curves (deg, shape (51, 3): tilt, obliquity, rotation) of ``speed`` as published."""
    with DATA_FILE.open(newline="") as stream:
        rows = [row for row in csv.DictReader(stream) if row["speed_class"] == SPEED_CLASSES[speed]]
    return np.array([[(float(row[f"{a}_lo_deg"]) + float(row[f"{a}_hi_deg"])) / 2
                      for a in ("tilt", "obliquity", "rotation")] for row in rows])


def desired_angles_against_the_data(name: str) -> tuple[np.ndarray, np.ndarray]:
    """The RMS distance (deg) of the built-in ``name``'s desired angles (one stride after the ramp) from the
    published mean curve of its speed class, and their peak accelerations as a share of the data's (the table's
    second differences at its own 2 % resolution, at the scenario's stride time); both tilt, obliquity, rotation."""
    trajectory = load_scenario(name).trajectory()
    speed = MEASURED[name][0]
    T = trajectory.stride_time
    points = trajectory.evaluate((3 + np.arange(51) / 50) * T)
    angles = np.stack([sign * np.degrees(points.x[:, i]) for i, sign in TABLE_AXES], axis=1)
    rms = np.sqrt(((angles - published_mean(speed)) ** 2).mean(axis=0))
    fine = trajectory.evaluate(np.linspace(3 * T, 4 * T, 5001))
    peak = np.array([np.degrees(np.abs(fine.x_ddot[:, i]).max()) for i, _ in TABLE_AXES])
    y = normative_cycle(speed).mean[:-1]
    data = np.abs((np.roll(y, -1, axis=0) - 2 * y + np.roll(y, 1, axis=0)) / (T / 50) ** 2).max(axis=0)
    return rms, peak / data


@pytest.mark.parametrize("name", ["gait-td-7y", "gait-fast-12y"])
def test_gait_builtin_desired_angles_meet_the_targets_of_issue_21(name):
    """Within 0.3 deg RMS of the published mean curve of its speed class, peak angular accelerations >= 80 %
    of the data's."""
    rms, ratio = desired_angles_against_the_data(name)
    assert (rms < 0.3).all(), rms
    assert (ratio >= 0.8).all(), ratio


def test_the_desired_angle_targets_quoted_are_those_of_the_trajectories():
    page = " ".join((Path(__file__).resolve().parent.parent / "docs" / "gait-scenarios.md").read_text().split())
    (td_rms, td_ratio), (fast_rms, fast_ratio) = (desired_angles_against_the_data(n) for n in ("gait-td-7y", "gait-fast-12y"))
    def cells(values: np.ndarray, spec: str) -> str:
        return " / ".join(format(v, spec) for v in values)
    assert (f"PASS: the desired angles of `gait-td-7y` are within {cells(td_rms, '.3f')}° RMS (tilt / obliquity / "
            f"rotation) of the published Free-speed mean curve (target 0.3°); those of `gait-fast-12y` within "
            f"{cells(fast_rms, '.3f')}° of the Fast mean.") in page
    assert (f"PASS: their peak angular accelerations are {cells(100 * td_ratio, '.0f')} % (td-7y) and "
            f"{cells(100 * fast_ratio, '.0f')} % (fast-12y) of the data's (target ≥ 80 %;") in page


def test_gait_builtins_differ_as_named():
    td, cp, fast = (load_scenario(n).trajectory() for n in GAIT_BUILTINS)
    assert cp.stride_time == pytest.approx(CP_CHANGES["stride"] * td.stride_time)  # CP: slower cadence
    t = np.linspace(0, 30, 3001)
    tilt = {k: np.array([traj.evaluate(s).x[3] for s in t]) for k, traj in (("td", td), ("cp", cp))}
    assert np.degrees(tilt["cp"].mean()) > np.degrees(tilt["td"].mean()) + 5  # CP: increased anterior tilt
    assert fast.stride_time == pytest.approx(stride_time_for(12, "fast"))
    assert fast.stride_time < stride_time_for(12, "free")


@pytest.mark.parametrize("name", list(GAIT_BUILTINS))
def test_gait_builtin_runs_a_short_stretch_stably(name):
    """Two seconds of the 30-s scenario: stable, within the issue's targets of 1 mm and 0.2 deg
    (tilt 0.3 deg for CP), no drive saturation, the end stops never near."""
    scenario = load_scenario(name).with_overrides(duration=2.0)
    result = scenario.run()
    assert result.stable, result.failure
    metrics = run_metrics(scenario, result)
    assert max(metrics[f"max_abs_error_{a}_mm"] for a in ("lateral", "vertical", "anteroposterior")) < 1.0
    assert max(metrics[f"max_abs_error_{a}_deg"] for a in ("rotation", "obliquity")) < 0.2
    assert metrics["max_abs_error_tilt_deg"] < 0.3
    assert metrics["drive_saturated_fraction"] == 0.0 and metrics["speed_limited_fraction"] == 0.0
    assert result.time[-1] == pytest.approx(2.0)
    # forces against the limit that binds, the drives' 300 N peak (no controller limit here)
    assert metrics["peak_force_ratio"] == pytest.approx(np.abs(result.tau).max() / 300.0, rel=1e-12)
    actuation = scenario.actuation
    assert actuation.stroke_min + 0.05 < result.d.min() and result.d.max() < actuation.stroke_max - 0.05
    assert "x_meas" in result.signals and "tau_applied" in result.signals


@pytest.mark.parametrize("name", list(HARMONIC_EXAMPLES))
def test_a_harmonic_example_is_its_builtin_with_the_one_harmonic_preset(name):
    example = load_scenario(EXAMPLES / f"{name}.toml")
    builtin = load_scenario(HARMONIC_EXAMPLES[name])
    assert example.name == name and example.data["trajectory"]["shape"] == "harmonic"
    trajectory = example.trajectory()
    assert isinstance(trajectory, GaitTrajectory) and not isinstance(trajectory, MeasuredGaitTrajectory)
    table = example.data["trajectory"]
    preset = gait_preset(table["speed"], age=table["age"], population=table["population"])
    times = np.linspace(0, 30, 3001)
    np.testing.assert_array_equal(trajectory.evaluate(times).x, preset.evaluate(times).x)
    assert f"stride {trajectory.stride_time:.3f} s" in example.description
    differs = {key for key in {*example.data, *builtin.data} if example.data.get(key) != builtin.data.get(key)}
    assert differs == {"name", "description", "trajectory"}


@pytest.mark.parametrize("name", list(HARMONIC_EXAMPLES))
def test_a_harmonic_example_runs_two_seconds_stably_without_saturation(name):
    run = load_scenario(EXAMPLES / f"{name}.toml").with_overrides(duration=2.0)
    result = run.run()
    metrics = run_metrics(run, result)
    assert metrics["stable"] and result.time[-1] == pytest.approx(2.0)
    assert metrics["drive_saturated_fraction"] == 0 and metrics["speed_limited_fraction"] == 0
    errors = np.asarray(metrics["max_abs_error_per_axis"])
    assert errors[:3].max() < 1e-3 and np.degrees(errors[3:]).max() < 0.3


def _with_payload(lines: str) -> Scenario:
    text = (BUILTIN_DIR / "paper-case1.toml").read_text().replace("duration = 50.0", "duration = 0.01")
    return Scenario.from_text(text + "\n[payload]\nmass = 10.0\ninertia = [0.05, 0.06, 0.07]\ncom = [0, 0.1, 0]\n" + lines)


def test_payload_known_fraction_scales_the_models_mass_and_inertia():
    plant_only = _with_payload("known_fraction = 0.8\n")
    model = plant_only.model().params
    assert model.payload_mass == 8.0
    np.testing.assert_allclose(model.payload_inertia.diagonal(), [0.04, 0.048, 0.056])
    np.testing.assert_array_equal(model.payload_com, [0, 0.1, 0])
    assert plant_only.plant().params.payload_mass == 10.0
    assert _with_payload("known_fraction = 1.0\n").model().params == _with_payload("").model().params
    assert _with_payload("known_fraction = 0.0\n").model().params == _with_payload("known = false\n").model().params
    # the controller's model holds less than the plant needs at rest: the estimate makes up the rest
    x = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])
    hold_plant = plant_only.plant().inverse_dynamics(x, np.zeros(6), np.zeros(6))
    hold_model = plant_only.model().inverse_dynamics(x, np.zeros(6), np.zeros(6))
    assert np.all(hold_model < hold_plant)


@pytest.mark.parametrize(
    "lines, message",
    [
        ("known = true\nknown_fraction = 0.8\n", "key 'payload.known_fraction': give either known or known_fraction"),
        ("known_fraction = -0.1\n", "key 'payload.known_fraction': must be >= 0"),
        ("known_fraction = 'most'\n", "key 'payload.known_fraction'"),
    ],
)
def test_payload_known_fraction_errors(lines, message):
    with pytest.raises(ScenarioError, match=message):
        _with_payload(lines)
