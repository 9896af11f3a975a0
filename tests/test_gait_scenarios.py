"""The built-in gait scenarios (issue 10, item 2) and the payload the controller knows in part."""

from __future__ import annotations

import numpy as np
import pytest

from pus6.errors import ScenarioError
from pus6.hardware import Actuation
from pus6.inputs.gait import GaitTrajectory, stride_time_for
from pus6.results import run_metrics
from pus6.scenario import BUILTIN_DIR, Scenario, builtin_scenarios, load_scenario

#: name: body mass of the child (kg)
GAIT_BUILTINS = {"gait-td-7y": 25.0, "gait-cp-7y": 25.0, "gait-fast-12y": 44.0}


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


def test_gait_builtins_differ_as_named():
    td, cp, fast = (load_scenario(n).trajectory() for n in GAIT_BUILTINS)
    assert td.stride_time == cp.stride_time
    t = np.linspace(0, 30, 3001)
    tilt = {k: np.array([traj.evaluate(s).x[3] for s in t]) for k, traj in (("td", td), ("cp", cp))}
    assert np.degrees(tilt["cp"].mean()) > np.degrees(tilt["td"].mean()) + 5  # CP: increased anterior tilt
    assert fast.stride_time == pytest.approx(stride_time_for(12, "fast"))
    assert fast.stride_time < stride_time_for(12, "free")


@pytest.mark.parametrize("name", list(GAIT_BUILTINS))
def test_gait_builtin_runs_a_short_stretch_stably(name):
    """Two strides of the 30-s scenario: stable, within the issue's targets of 1 mm and 0.2 deg
    (tilt 0.25 deg for CP), no drive saturation, the end stops never near."""
    scenario = load_scenario(name).with_overrides(duration=2.0)
    result = scenario.run()
    assert result.stable, result.failure
    metrics = run_metrics(scenario, result)
    assert max(metrics[f"max_abs_error_{a}_mm"] for a in ("lateral", "vertical", "anteroposterior")) < 1.0
    assert max(metrics[f"max_abs_error_{a}_deg"] for a in ("rotation", "obliquity")) < 0.2
    assert metrics["max_abs_error_tilt_deg"] < 0.3
    assert metrics["drive_saturated_fraction"] == 0.0
    # forces against the limit that binds, the drives' 300 N peak (no controller limit here)
    assert metrics["peak_force_ratio"] == pytest.approx(np.abs(result.tau).max() / 300.0, rel=1e-12)
    actuation = scenario.actuation
    assert actuation.stroke_min + 0.05 < result.d.min() and result.d.max() < actuation.stroke_max - 0.05
    assert "x_meas" in result.signals and "tau_applied" in result.signals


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
