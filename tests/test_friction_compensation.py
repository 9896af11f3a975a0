"""The drives' friction feed-forward (``[actuation] friction_compensation``, docs/actuation.md): the target
against a second computation, the full feed-forward cancelling the rail friction at the sample, both loops
giving the same bits, and what is refused."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pus6.errors import InputError, ParameterError
from pus6.fmi.parameters import drive_parameters
from pus6.hardware import Actuation
from pus6.scenario import BUILTIN_DIR, Scenario, load_scenario
from pus6.sweeps.spec import apply_values

SHORT = {"duration": 0.5}


def test_the_target_is_the_command_plus_the_share_of_the_friction_clipped_to_the_peak_force():
    act = Actuation(force_limit=300.0, coulomb_friction=8.0, viscous_friction=30.0, friction_velocity=1e-3,
                    friction_compensation=0.6)
    command = np.array([10.0, -20.0, 295.0, -299.0, 0.0, 100.0])
    d_dot = np.array([0.1, -0.002, 0.05, -0.3, 0.0, 1e-4])
    expected = np.clip(command + 0.6 * (8.0 * np.tanh(d_dot / 1e-3) + 30.0 * d_dot), -300.0, 300.0)
    np.testing.assert_allclose(act.target(command, d_dot), expected, rtol=1e-14, atol=1e-12)
    assert act.target(command, d_dot)[2] == 300.0 and act.target(command, d_dot)[3] == -300.0  # clipped with it
    plain = Actuation(force_limit=300.0, coulomb_friction=8.0)
    assert np.array_equal(plain.target(command, d_dot), plain.saturate(command))  # none: the clipped command


def test_the_full_feed_forward_cancels_the_rail_friction_at_the_sample():
    # no lag and no speed limit: the drive force just after a sample is the target, so the net slider force
    # there is the command where the peak force did not clip
    text = (BUILTIN_DIR / "gait-td-7y.toml").read_text(encoding="utf-8")
    for line in ("current_loop_bandwidth = 500.0\n", "speed_limit = 0.5\n"):  # their defaults: none
        assert line in text
        text = text.replace(line, "")
    scenario = apply_values(Scenario.from_text(text), {**SHORT, "actuation.friction_compensation": 1.0})
    assert scenario.actuation.time_constant == 0.0 and not scenario.actuation.has_speed_limit
    result = scenario.run()
    assert result.stable, result.failure
    s = result.signals
    net = s["tau_applied"] + s["friction"]
    inside = np.abs(s["tau_applied"]) < 300.0
    assert inside.mean() > 0.99 and np.abs(s["friction"]).max() > 1.0  # friction there to cancel
    np.testing.assert_allclose(net[inside], s["tau"][inside], rtol=0, atol=1e-9)


def test_both_loops_give_the_same_bits_and_the_feed_forward_shrinks_the_error():
    runs = {}
    for share in (0.0, 0.8):
        scenario = apply_values(load_scenario("gait-td-7y"), {**SHORT, "actuation.friction_compensation": share})
        compiled, python = scenario.run(loop="compiled"), scenario.run(loop="python")
        assert compiled.loop == "compiled" and python.loop == "python"
        for name, values in python.signals.items():
            assert np.array_equal(compiled.signals[name], values), (share, name)
        runs[share] = compiled
    error = {share: np.abs(r.signals["x"] - r.signals["x_d"])[:, :3].max() for share, r in runs.items()}
    assert error[0.8] < 0.5 * error[0.0], error


@pytest.mark.parametrize("value", [-0.1, 1.5, math.nan, "much"])
def test_a_share_out_of_range_is_refused_naming_it(value):
    with pytest.raises(ParameterError, match=r"friction_compensation must be a share from 0 to 1, got"):
        Actuation(coulomb_friction=8.0, friction_compensation=value)


def test_the_scenario_reads_it_and_the_fmus_refuse_it_with_the_reason():
    scenario = apply_values(load_scenario("gait-td-7y"), {"actuation.friction_compensation": 0.5})
    assert scenario.actuation.friction_compensation == 0.5
    with pytest.raises(InputError, match="friction_compensation = 0.5 is not supported through the FMUs"):
        drive_parameters(scenario.actuation)


def test_the_numbers_on_the_actuation_page_are_those_of_the_runs():
    """docs/actuation.md, "Friction feed-forward": each printed line, from the run it names."""
    page = (Path(__file__).resolve().parents[1] / "docs" / "actuation.md").read_text(encoding="utf-8")
    for share in (0.0, 0.5, 0.8, 1.0):
        scenario = apply_values(load_scenario("gait-td-7y"), {"duration": 10.0, "actuation.friction_compensation": share})
        result = scenario.run()
        error = np.abs(result.signals["x"] - result.signals["x_d"])
        line = (f"friction_compensation = {share}: largest error {error[:, :3].max() * 1e3:.3f} mm, "
                f"{np.degrees(error[:, 3:].max()):.3f} deg; rails dissipate {result.signals['friction_loss'][-1].sum():.1f} J")
        assert line in page, line
