"""Small API defects of issue 9, item 9: parameter equality, real-number inputs only,
self-contained results folders, loads the actuators cannot hold."""

from __future__ import annotations

import json
import shutil
import textwrap

import numpy as np
import pytest

from pus6 import InputError, Mechanism, MechanismParameters, ParameterError, ScenarioError
from pus6.cli import main
from pus6.control import ComputedTorquePD, Reference
from pus6.results import load_results
from pus6.scenario import Scenario

HOME = [0.0, 0.42, 0.0, 0.0, 0.0, 0.0]


def test_parameters_compare_and_hash_by_value():
    a, b = MechanismParameters.paper(), MechanismParameters.paper()
    assert a == b and hash(a) == hash(b) and len({a, b}) == 1
    assert a != a.replace(payload_mass=1.0) and a != a.replace(stroke_max=0.5)
    assert a == MechanismParameters.from_dict(a.to_dict())
    assert (a == "paper") is False


@pytest.mark.parametrize(
    "value, what",
    [
        ([0.0, 0.42, 0.0, 0.0, 0.0, True], "booleans"),
        (np.ones(6, dtype=bool), "booleans"),
        ([0.0, 0.42, 0.0, 0.0, 0.0, 0.1j], "complex numbers"),
        (np.array(HOME, dtype=complex), "complex numbers"),
        (["0"] * 6, "text"),
    ],
)
def test_bool_complex_and_text_inputs_are_refused(value, what):
    mech = Mechanism.paper()
    message = rf"x must be an array of real numbers of shape \(6,\), got {what}"
    with pytest.raises(InputError, match=message):
        mech.inverse_kinematics(value)
    with pytest.raises(InputError, match=rf"xs must be an array of real numbers of shape \(N, 6\), got {what}"):
        mech.inverse_kinematics_batch([value])
    with pytest.raises(InputError, match="x_dot must be an array of real numbers"):
        mech.inverse_dynamics(HOME, value, np.zeros(6))
    with pytest.raises(InputError, match="must be an array of real numbers"):
        ComputedTorquePD(mech).evaluate(0.0, np.zeros(0), HOME, value, Reference.hold(HOME))
    np.testing.assert_allclose(mech.inverse_kinematics([0, 0.42, 0, 0, 0, 0]), mech.inverse_kinematics(HOME))


@pytest.mark.parametrize(
    "change, message",
    [
        ({"payload_mass": True}, "parameter 'payload_mass' must be a real number, got bool True"),
        ({"link_length": 0.2582 + 0j}, "parameter 'link_length' must be a real number, got complex"),
        ({"payload_com": [0.0, 0.0, 1j]}, "parameter 'payload_com' must hold real numbers, got complex128"),
    ],
)
def test_bool_and_complex_parameters_are_refused(change, message):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(")):
        MechanismParameters.paper().replace(**change)


# ---------------------------------------------------------------------------- self-contained results
def test_the_scenario_in_a_results_folder_carries_its_csv_inputs(tmp_path, capsys):
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    times = np.linspace(0.0, 0.3, 31)
    rows = ["time," + ",".join(f"x[{j}]" for j in range(1, 7))]
    rows += [f"{t:.3f},0,{0.42 + 0.02 * t},0,0,{0.1 * t},0" for t in times]
    (inputs / "motion.csv").write_text("\n".join(rows) + "\n")
    push = ["time," + ",".join(f"wrench[{j}]" for j in range(1, 7)), "0,0,0,0,0,0,0", "0.3,2,0,0,0,0,0"]
    (inputs / "push.csv").write_text("\n".join(push) + "\n")
    scenario = tmp_path / "mine.toml"
    scenario.write_text(
        textwrap.dedent(
            """
            duration = 0.2
            [trajectory]
            kind = "csv"
            file = "inputs/motion.csv"
            [[disturbance]]
            kind = "sinusoid"
            amplitude = [0, 1, 0, 0, 0, 0]
            omega = 2.0
            [[disturbance]]
            kind = "csv"
            file = "inputs/push.csv"
            [controller]
            kind = "computed-torque"
            """
        )
    )
    first = tmp_path / "first"
    assert main(["run", str(scenario), "--out", str(first), "--quiet", "--no-plots"]) == 0
    assert (first / "input-trajectory.csv").read_bytes() == (inputs / "motion.csv").read_bytes()
    assert (first / "input-disturbance-2.csv").read_bytes() == (inputs / "push.csv").read_bytes()
    text = (first / "scenario.toml").read_text()
    assert 'file = "input-trajectory.csv"' in text and 'file = "input-disturbance-2.csv"' in text
    assert str(tmp_path) not in text.split("\n", 1)[1].replace(f"a copy of {inputs}", "")  # no absolute paths

    moved = tmp_path / "elsewhere" / "first"
    shutil.move(first, moved)
    shutil.rmtree(inputs)  # the originals are gone: the folder alone must be enough
    again = tmp_path / "again"
    assert main(["run", str(moved / "scenario.toml"), "--out", str(again), "--quiet", "--no-plots"]) == 0
    np.testing.assert_array_equal(load_results(again).signals["tau"], load_results(moved).signals["tau"])
    assert json.loads((again / "metrics.json").read_text())["samples"] == 201


# ---------------------------------------------------------------------------- loads beyond the actuators
def test_a_payload_the_actuators_cannot_hold_is_refused_before_simulating():
    text = 'duration = 1.0\n[trajectory]\nkind = "paper-section52"\n[payload]\nmass = MASS\n[controller]\nforce_limit = 50.0\n'
    with pytest.raises(ScenarioError) as info:
        Scenario.from_text(text.replace("MASS", "60.0"), "heavy.toml")
    message = str(info.value)
    assert message.startswith("heavy.toml: key 'controller.force_limit': actuator ")
    assert "with the payload of 60 kg still at the start pose, more than its force limit 50 N" in message
    hold = Mechanism(MechanismParameters.paper().replace(payload_mass=60.0)).inverse_dynamics(HOME, [0] * 6, [0] * 6)
    assert f"must push {np.abs(hold).max():.4g} N" in message
    Scenario.from_text(text.replace("MASS", "10.0"))  # about 27 N per actuator: accepted
