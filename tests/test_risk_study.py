"""The risk study (studies/risk_study.py, docs/risk.md): the classification of sessions, the
confidence intervals, the plan of sessions, a tiny run end to end, --render-only, and worst-case
files that reproduce their outcome."""

from __future__ import annotations

import json
import math
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from page_study_checks import check_render_only_without_data_stops, check_the_page_is_the_render_of_its_data

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "studies"))

import risk_render
import risk_session
import risk_study

from pus6.safety import REASONS
from pus6.scenario import load_scenario

BOX = (np.array([-0.06, 0.35, -0.06, 0.01, -0.31, -0.31]), np.array([0.06, 0.49, 0.06, 0.56, 0.31, 0.31]))
LIMITS = np.array(3 * [1e-3] + 3 * [math.radians(0.2)])  # the harmful tracking error per axis (m, rad)


def _harm(harmful: bool, harm_time: float | None = None, excursion: bool = False) -> dict:
    return {"harmful": harmful, "harm_time": harm_time, "excursion": excursion}


def _record(found: dict, trip_time: float | None = None, counterfactual: dict | None = None) -> dict:
    return {"key": "test/0", "harm": found, "tripped": trip_time is not None, "trip_time": trip_time,
            "counterfactual": counterfactual}


@pytest.mark.parametrize(
    "record, expected",
    [
        (_record(_harm(False)), set()),
        (_record(_harm(True, 3.0)), {"harmful", "missed_trip"}),  # harm, no trip
        (_record(_harm(True, 3.0, excursion=True)), {"harmful", "excursion", "missed_trip"}),
        (_record(_harm(True, 3.0), 2.5, _harm(True, 3.0)), {"harmful", "tripped"}),  # tripped first: caught
        (_record(_harm(True, 3.0), 3.0, _harm(True, 3.0)), {"harmful", "tripped"}),  # at the same sample: caught
        (_record(_harm(True, 3.0), 3.001, _harm(True, 3.0)), {"harmful", "tripped", "missed_trip"}),  # too late
        (_record(_harm(False), 2.0, _harm(False)), {"tripped", "unnecessary_trip"}),  # harmless without it
        (_record(_harm(False), 2.0, _harm(True, 4.0)), {"tripped"}),  # the trip prevented harm
        (_record(_harm(True, 5.0, excursion=True), 2.0, _harm(False)),  # harm after an unneeded trip
         {"harmful", "excursion", "tripped", "unnecessary_trip"}),
    ],
)
def test_outcomes_of_hand_made_sessions(record, expected):
    flags = risk_session.outcomes(record)
    assert set(flags) == set(risk_session.OUTCOMES)
    assert {name for name, on in flags.items() if on} == expected


def test_a_tripped_session_without_its_counterfactual_is_refused():
    with pytest.raises(ValueError, match="tripped but has no counterfactual"):
        risk_session.outcomes(_record(_harm(False), 1.0, None))


def _result(x: np.ndarray, x_d: np.ndarray, stable: bool = True, failure: str = "") -> types.SimpleNamespace:
    return types.SimpleNamespace(time=np.arange(len(x)) * 1e-3, signals={"x": x, "x_d": x_d}, stable=stable,
                                 failure=failure)


def test_harm_reads_the_true_pose_against_the_box_and_the_tracking_limit():
    x_d = np.tile([0.0, 0.42, 0.0, 0.2, 0.0, 0.0], (6, 1))
    x = x_d.copy()
    x[2, 1] += 1.5e-3  # 1.5 mm off in y at 2 ms: beyond the limit
    x[4, 3] = 0.56 + math.radians(0.5)  # alpha 0.5 deg beyond the box at 4 ms
    found = risk_session.harm(_result(x, x_d), BOX, LIMITS)
    assert found["beyond_limit"] and found["limit_time"] == pytest.approx(2e-3)
    assert found["excursion"] and found["excursion_time"] == pytest.approx(4e-3)
    assert found["excursion_depth"][3] == pytest.approx(0.5) and found["excursion_depth"][:3] == [0.0, 0.0, 0.0]
    assert found["max_error"][1] == pytest.approx(1.5)
    assert found["harmful"] and found["harm_time"] == pytest.approx(2e-3) and not found["failed"]
    calm = risk_session.harm(_result(x_d + 1e-4, x_d), BOX, LIMITS)
    assert not calm["harmful"] and calm["harm_time"] is None and calm["error_ratio"] == pytest.approx(0.1)
    stopped = risk_session.harm(_result(x_d, x_d, stable=False, failure="diverged"), BOX, LIMITS)
    assert stopped["harmful"] and stopped["failed"] and stopped["harm_time"] == pytest.approx(5e-3)


def test_clopper_pearson_intervals():
    assert risk_render.proportion_ci(0, 10) == pytest.approx((0.0, 1 - 0.025 ** 0.1))
    low, high = risk_render.proportion_ci(5, 10)
    assert low == pytest.approx(0.18709, abs=1e-5) and high == pytest.approx(0.81291, abs=1e-5)
    assert risk_render.proportion_ci(10, 10)[1] == 1.0 and risk_render.proportion_ci(10, 10)[0] == pytest.approx(
        0.025 ** 0.1)
    assert risk_render.proportion_ci(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError, match="between 0 and trials = 3, got 4"):
        risk_render.proportion_ci(4, 3)


def test_summarise_counts_per_hazard_gait_and_overall():
    records = [
        {**_record(_harm(True, 1.0)), "hazard": "stuck", "gait": "a", "trip_reason": None},
        {**_record(_harm(False), 0.5, _harm(False)), "hazard": "stuck", "gait": "b", "trip_reason": "sensor"},
        {**_record(_harm(False)), "hazard": "noise", "gait": "a", "trip_reason": None},
    ]
    summary = risk_render.summarise(records, ("noise", "stuck", "jump"))
    stuck = summary["hazards"]["stuck"]
    assert stuck["sessions"] == 2 and stuck["counts"]["missed_trip"] == 1 and stuck["counts"]["unnecessary_trip"] == 1
    assert stuck["trip_reasons"] == {"sensor": 1} and stuck["ci"]["missed_trip"] == list(risk_render.proportion_ci(1, 2))
    assert summary["hazards"]["jump"]["sessions"] == 0 and summary["gaits"]["a"]["sessions"] == 2
    assert summary["all"]["sessions"] == 3 and summary["all"]["counts"]["harmful"] == 1


def test_the_plan_takes_the_first_draws_of_every_hazard():
    small, large = (risk_study.plan(risk_study.hazard_specs(n, 1.0)) for n in (21, 42))
    assert len(small) == 21 and len(large) == 42
    assert {t.hazard for t in small} == set(risk_study.HAZARDS)
    first = {(t.hazard, json.dumps(t.values, sort_keys=True)) for t in small}
    assert first <= {(t.hazard, json.dumps(t.values, sort_keys=True)) for t in large}
    assert all("[supervisor]" in t.scenario_toml and "duration = 1.0" in t.scenario_toml for t in small)
    assert len({t.key for t in large}) == 42


def test_a_tiny_run_end_to_end_and_render_only(tmp_path, capsys):
    page = tmp_path / "risk.md"
    page.write_text((ROOT / "docs" / "risk.md").read_text())
    argv = ["--sessions", "7", "--duration", "0.2", "--workers", "1", "--out", str(tmp_path),
            "--cache", str(tmp_path / "cache")]
    assert risk_study.main(argv) == 0
    data = json.loads((tmp_path / "risk-study.json").read_text())
    assert data["timing"]["sessions"] == 21 and data["timing"]["errors"] == 0
    assert data["summary"]["all"]["sessions"] == 21 and data["settings"]["duration_s"] == 0.2
    assert data["reasons"] == list(REASONS.values())
    assert len((tmp_path / "cache" / "sessions.jsonl").read_text().splitlines()) == 21
    rendered = page.read_text()
    assert "21 sessions of 0.2 s" in rendered and "**MISS**" in rendered and "(not yet measured)" not in rendered
    assert risk_study.main(["--out", str(tmp_path), "--render-only"]) == 0
    assert page.read_text() == rendered
    assert risk_study.main(argv + ["--resume"]) == 0  # every session is in the journal: none runs again
    again = json.loads((tmp_path / "risk-study.json").read_text())
    assert again["timing"]["sessions"] == 0 and again["timing"]["resumed"] == 21
    assert again["summary"] == data["summary"]


def test_worst_case_files_reproduce_their_outcome(tmp_path):
    """A stuck encoder on gait-td-7y: the session and the file written for it give the same record."""
    text = load_scenario("gait-td-7y").with_overrides(duration=0.4).to_toml().replace(
        "delay_samples = 1", "delay_samples = 1\nstuck_leg = 2\nstuck_time = 0.1")
    text += "\n[supervisor]\npose_min = [-0.06, 0.35, -0.06, 0.01, -0.31, -0.31]\npose_max = [0.06, 0.49, 0.06, 0.56, 0.31, 0.31]\n"
    task = risk_session.SessionTask("stuck", 0, "hash", {"sensing.stuck_leg": 2}, text)
    record = risk_session.run_session(task)
    assert record["harm"]["harmful"] or record["tripped"]
    cases = risk_study.write_worst([record], {task.key: task}, tmp_path / "risk-worst")
    assert [case["hazard"] for case in cases] == ["stuck"]
    path = tmp_path / cases[0]["file"]
    assert path.read_text().startswith("# Risk study (docs/risk.md): the worst stuck session")
    again = risk_session.run_session(risk_session.SessionTask("stuck", 0, "hash", {}, path.read_text()))
    assert risk_session.outcomes(again) == risk_session.outcomes(record) == cases[0]["flags"]
    assert again["harm"] == record["harm"] and again["trip_time"] == record["trip_time"]


def test_the_page_is_the_render_of_the_saved_data(tmp_path):
    study = risk_study.build_study(None)
    check_the_page_is_the_render_of_its_data(study, ("| hazard | sessions |", "| hazard | runs |"))
    check_render_only_without_data_stops(study, tmp_path)
