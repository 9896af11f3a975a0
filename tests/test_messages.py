"""Messages and consistency of the command line (issue 9, item 7): unknown keys, saturation,
time spans, ``pus6 view`` on a file, disturbance files, stop times, steps longer than the run."""

from __future__ import annotations

import json
import re
import textwrap

import numpy as np
import pytest

from pus6 import ScenarioError
from pus6.cli import main
from pus6.fmi import fmu_parameters
from pus6.inputs.disturbances import CsvDisturbance
from pus6.results import load_results
from pus6.results.metrics import compute_metrics
from pus6.scenario import Scenario, reader

BASE = 'duration = 1.0\n[trajectory]\nkind = "paper-section52"\n'


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    return err


# ---------------------------------------------------------------------------- unknown keys
@pytest.mark.parametrize(
    "table, expected",
    [
        ("[payload]\nmasss = 3.0", ["com", "inertia", "known", "mass"]),
        ("[payload]\nmass = 1.0\ncomm = [0, 0, 0]", ["com", "inertia", "known", "mass"]),
        (
            "[mechanism]\nlink_lenght = 0.3",
            ["euler_rates", "link_length", "payload_mass", "rail_points", "stroke_max", "stroke_min"],
        ),
        ("[initial]\nxdot = [0, 0, 0, 0, 0, 0]", ["x", "x_dot"]),
    ],
)
def test_an_unknown_key_lists_every_valid_key_of_its_table(table, expected):
    with pytest.raises(ScenarioError, match="unknown key; expected one of: ") as info:
        Scenario.from_text(BASE + table, "s.toml")
    listed = str(info.value).split("expected one of: ")[1].split(", ")
    assert set(expected) <= set(listed)
    if "[mechanism]" in table:  # every MechanismParameters field, and euler_rates
        assert len(listed) == 18


def _schema_sections() -> set[str]:
    """The top-level keys and tables of the TOML schema in :mod:`pus6.scenario.reader`'s docstring."""
    schema = reader.__doc__.split("TOML schema", 1)[1]
    keys = set(re.findall(r"^    ([a-z_]+) = ", schema.split("\n    [", 1)[0], re.MULTILINE))  # before the first table
    return keys | set(re.findall(r"^    \[\[?([a-z_]+)\]\]?", schema, re.MULTILINE))


def test_an_unknown_top_level_key_lists_every_section_the_reader_accepts():
    """The list comes from the readers, not a second list: the optional [actuation] and [supervisor]
    included (issue 20, item 7), and every section of the schema, each accepted when given."""
    sections = _schema_sections()
    assert {"actuation", "supervisor", "trajectory", "duration", "payload", "simulation"} <= sections
    with pytest.raises(ScenarioError, match="unknown key; expected one of: ") as info:
        Scenario.from_text("sumulation = 1\n" + BASE, "s.toml")
    assert str(info.value).startswith("s.toml: key 'sumulation': ")
    assert set(str(info.value).split("expected one of: ")[1].split(", ")) == sections


def test_an_unknown_key_of_a_gait_table_lists_its_file_key():
    """``file`` (a measured cycle) is the alternative to the parametric keys, so it is listed with them."""
    with pytest.raises(ScenarioError, match="unknown key; expected one of: ") as info:
        Scenario.from_text('duration = 1.0\n[trajectory]\nkind = "gait"\nstride = 1.0\n', "s.toml")
    listed = str(info.value).split("expected one of: ")[1].split(", ")
    assert {"file", "age", "cadence", "stride_time", "harmonics", "tilt", "centre"} <= set(listed)


# ---------------------------------------------------------------------------- saturation
SATURATING = textwrap.dedent(
    """
    duration = 1.0
    [trajectory]
    kind = "sinusoid"
    offset = [0.0, 0.42, 0.0, 0.0, 0.0, 0.0]
    [[trajectory.terms]]
    amplitude = [0.0, 0.05, 0.0, 0.0, 0.0, 0.0]
    omega = 10.0
    [controller]
    kind = "computed-torque"
    force_limit = LIMIT
    """
)


def test_force_limit_from_the_scenario_reaches_the_controller_the_fmus_and_the_metrics():
    scenario = Scenario.from_text(SATURATING.replace("LIMIT", "14.0"))
    assert scenario.force_limit == 14.0 and "limit=[14.0" in repr(scenario.controller())
    paper = Scenario.from_text('name = "paper-case1"\n' + BASE + "[controller]\nforce_limit = 40.0\n")
    assert [fmu_parameters(paper, 1e-3)["controller"][f"force_limit[{i}]"] for i in range(1, 7)] == [40.0] * 6
    result = scenario.run()
    assert result.stable and np.abs(result.tau).max() == pytest.approx(14.0)
    metrics = compute_metrics(result, (), scenario.force_limit)
    at_limit = np.mean(np.any(np.abs(result.tau) >= 14.0 * (1 - 1e-9), axis=1))
    assert metrics["saturated_fraction"] == pytest.approx(at_limit) and 0.3 < at_limit < 0.7
    assert metrics["force_limit_N"] == [14.0] * 6
    assert compute_metrics(result)["saturated_fraction"] == 0.0  # no limit, nothing saturated


def test_a_saturated_run_that_stops_says_so_in_its_stop_reason(tmp_path, capsys):
    path = tmp_path / "weak.toml"
    path.write_text(SATURATING.replace("LIMIT", "12.0"))
    out = tmp_path / "weak"
    assert main(["run", str(path), "--out", str(out), "--quiet", "--no-plots"]) == 1
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["stable"] is False and 0.3 < metrics["saturated_fraction"] < 0.7
    reason = re.search(r"actuators at their force limit in ([0-9.]+) % of the samples", metrics["failure"])
    assert reason and float(reason.group(1)) == pytest.approx(100 * metrics["saturated_fraction"], rel=1e-2)
    assert reason.group(0) in capsys.readouterr().err


# ---------------------------------------------------------------------------- time spans and steps
def _trajectory_file(tmp_path):
    path = tmp_path / "motion.csv"
    times = np.linspace(0.0, 2.0, 21)
    rows = ["time," + ",".join(f"x[{j}]" for j in range(1, 7))]
    rows += [f"{t},0,{0.42 + 0.01 * t},0,0,{0.05 * np.sin(t)},0" for t in times]
    path.write_text("\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize(
    "options, message",
    [
        (["--duration", "5"], r"--duration 5 s goes beyond the trajectory file motion.csv, which covers t in \[0, 2\] s"),
        (["--dt", "3"], r"the step --dt 3 s is larger than the duration 2 s"),
        (["--duration", "1", "--dt", "1.5"], r"the step --dt 1.5 s is larger than the duration 1 s"),
    ],
)
def test_inverse_dynamics_refuses_times_beyond_the_file(tmp_path, capsys, options, message):
    path = _trajectory_file(tmp_path)
    assert main(["inverse-dynamics", "--trajectory", str(path), *options, "--out", str(tmp_path / "o")]) == 2
    assert re.search(message, _error_line(capsys))
    assert not (tmp_path / "o").exists()  # checked before any folder was made


def test_inverse_dynamics_within_the_file_still_works(tmp_path, capsys):
    path = _trajectory_file(tmp_path)
    assert main(["inverse-dynamics", "--trajectory", str(path), "--duration", "1", "--out", str(tmp_path / "o")]) == 0
    lines = (tmp_path / "o" / "motion-inverse-dynamics.csv").read_text().splitlines()
    assert len(lines) == 1 + 11  # the file's own samples up to t = 1 s


def test_a_step_larger_than_the_duration_is_said_as_such(capsys):
    assert main(["run", "paper-case1", "--step", "100", "--quiet"]) == 2
    assert "key 'duration': the step 100 s is larger than the duration 50 s" in _error_line(capsys)
    assert main(["inverse-dynamics", "--dt", "20"]) == 2
    assert _error_line(capsys) == "pus6 inverse-dynamics: error: the step --dt 20 s is larger than the duration 10 s"


# ---------------------------------------------------------------------------- other messages
def test_view_on_a_file_says_it_is_a_file(tmp_path, capsys):
    path = tmp_path / "metrics.json"
    path.write_text("{}")
    assert main(["view", str(path)]) == 2
    assert _error_line(capsys) == (
        f"pus6 view: error: {path} is a file, not a results folder (pass the folder pus6 run wrote, here {tmp_path})"
    )


def test_a_nan_in_a_disturbance_file_names_the_column(tmp_path):
    path = tmp_path / "push.csv"
    header = "time," + ",".join(f"wrench[{j}]" for j in range(1, 7))
    path.write_text(f"{header}\n0,0,0,0,0,0,0\n1,0,0,nan,0,0,0\n2,0,0,0,0,0,0\n")
    with pytest.raises(ScenarioError, match=r"push.csv: column wrench\[3\]: value nan at line 3 is not finite"):
        CsvDisturbance.from_file(path)


def test_the_stop_time_and_the_simulated_time_agree(tmp_path, capsys):
    out = tmp_path / "diverged"
    args = ["run", "paper-case1", "--controller", "ade-nftsm", "--step", "0.01", "--duration", "2"]
    assert main([*args, "--out", str(out), "--quiet", "--no-plots"]) == 1
    status = capsys.readouterr().out.splitlines()[0]
    last = load_results(out).time[-1]
    match = re.search(r"STOPPED EARLY after the sample at t = ([0-9.]+) s \((\d+) samples\): (.*) at t = ([0-9.]+) s$",
                      status)
    assert match, status
    assert float(match.group(1)) == pytest.approx(last)
    assert float(match.group(4)) == pytest.approx(last + 0.01)  # found at the next sample, not recorded
    assert " s simulated" not in status


def test_poses_in_messages_have_six_significant_digits():
    from pus6 import Mechanism, UnreachablePoseError

    pose = [0.1821634612783468, 0.42002294849876376, 1.0150087376441036e-05, 0.0003276643399770409, 0.0, 0.0]
    with pytest.raises(UnreachablePoseError) as info:
        Mechanism.paper().inverse_kinematics(pose)
    assert str(info.value).startswith("pose [0.182163, 0.420023, 1.01501e-05, 0.000327664, 0, 0] is unreachable")


def test_the_paper_column_is_shown_only_for_the_paper_cases_over_their_50_s():
    from pus6.cli.run import _metrics_table

    base = {
        "scenario": "paper-case1", "controller_kind": "digital-ade-nftsm", "mode": "sampled", "step_s": 0.001,
        "samples": 50001, "duration_s": 50.0, "stable": True, "failure": "", "max_abs_position_error_m": 6.4e-5,
    }
    header = lambda metrics: _metrics_table(metrics).splitlines()[1]  # noqa: E731
    assert header(base).split() == ["metric", "this", "run", "paper"]
    assert "0.0045" in _metrics_table(base)
    for change in ({"duration_s": 10.0}, {"scenario": "mine"}, {"stable": False, "failure": "diverged"}):
        assert "paper" not in header({**base, **change}), change
