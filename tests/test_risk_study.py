"""The risk study (studies/risk_study.py, docs/risk.md): the classification of sessions, the
confidence intervals, the plan of sessions, a tiny run end to end, --render-only, and worst-case
files that reproduce their outcome."""

from __future__ import annotations

import contextlib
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
    journal = (tmp_path / "cache" / "sessions.jsonl").read_text().splitlines()
    assert len(journal) == 22 and "fingerprint" in json.loads(journal[0])  # the study's fingerprint, 21 sessions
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


# A study of two tiny hazards on one gait, for the journal and --resume: the delay takes only the values 1 and 2
# (its 4 sessions repeat points on purpose, each repeat a session of its own), the encoder jump trips early.
_TINY_HEAD = """name = "risk-{name}"

[overrides]
duration = 0.2
supervisor.pose_min = [-0.06, 0.32, -0.06, 0.01, -0.31, -0.31]
supervisor.pose_max = [0.06, 0.52, 0.06, 0.56, 0.31, 0.31]
{extra}
[[axis]]
key = "scenario"
values = ["gait-td-7y"]
"""
_TINY_AXES = {
    "delay": ("", [("sensing.delay_samples", "integers", 1, 2, 41)]),
    "jump": ("", [("sensing.jump_leg", "integers", 1, 6, 31), ("sensing.jump_time", "uniform", 0.02, 0.1, 32),
                  ("sensing.jump_counts", "integers", 500, 1000, 33)]),
}
#: 8 sessions: 4 draws of each hazard.
_TINY_ARGS = ["--sessions", "8", "--duration", "0.2", "--workers", "1"]


def _write_tiny_hazards(folder: Path, seed_shift: int = 0) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name, (extra, axes) in _TINY_AXES.items():
        text = _TINY_HEAD.format(name=name, extra=extra)
        for key, distribution, low, high, seed in axes:
            text += (f'\n[[axis]]\nkey = "{key}"\ndistribution = "{distribution}"\nlow = {low}\nhigh = {high}\n'
                     f'samples = 4\nseed = {seed + seed_shift}\nzip = "sessions"\n')
        (folder / f"{name}.toml").write_text(text)
    return folder


@contextlib.contextmanager
def _tiny_study(folder: Path):
    """The risk study with the hazards of ``folder`` (:func:`_write_tiny_hazards`) instead of studies/risk/."""
    original = risk_study.hazard_specs
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(risk_study, "HAZARDS", tuple(_TINY_AXES))
        patch.setattr(risk_study, "hazard_specs", lambda sessions, duration: original(sessions, duration, folder))
        yield


def _run_tiny(folder: Path, out: Path, cache: Path, *extra: str) -> int:
    out.mkdir(parents=True, exist_ok=True)
    (out / "risk.md").write_text((ROOT / "docs" / "risk.md").read_text())
    with _tiny_study(folder):
        return risk_study.main([*_TINY_ARGS, "--out", str(out), "--cache", str(cache), *extra])


def _lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The tiny study run once without interruption: its hazards' folder, its data and its journal."""
    root = tmp_path_factory.mktemp("risk-tiny")
    folder = _write_tiny_hazards(root / "hazards")
    assert _run_tiny(folder, root / "out", root / "cache") == 0
    return folder, json.loads((root / "out" / "risk-study.json").read_text()), root / "cache" / "sessions.jsonl"


def _resumed(tmp_path: Path, uninterrupted, lines: list[str], tail: str = "") -> tuple[dict, Path]:
    """Resume the tiny study from a journal of ``lines`` (and ``tail``, a last line without its newline)."""
    folder = uninterrupted[0]
    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / "sessions.jsonl").write_text("".join(line + "\n" for line in lines) + tail)
    assert _run_tiny(folder, tmp_path / "out", cache, "--resume") == 0
    return json.loads((tmp_path / "out" / "risk-study.json").read_text()), cache / "sessions.jsonl"


def test_a_resume_keeps_every_session_of_repeated_points(tmp_path, uninterrupted):
    folder, data, journal = uninterrupted
    with _tiny_study(folder):
        tasks = risk_study.plan(risk_study.hazard_specs(8, 0.2))
    delay = [t for t in tasks if t.hazard == "delay"]
    assert len(delay) == 4 and len({t.point_hash for t in delay}) < 4  # the same point more than once
    assert data["summary"]["hazards"]["delay"]["sessions"] == 4 and data["summary"]["all"]["sessions"] == 8
    again, _ = _resumed(tmp_path, uninterrupted, journal.read_text().splitlines())
    assert again["timing"]["sessions"] == 0 and again["timing"]["resumed"] == 8
    assert json.dumps(again["summary"]) == json.dumps(data["summary"])


def test_a_resume_after_a_kill_runs_only_the_missing_sessions(tmp_path, uninterrupted):
    """The fingerprint and 3 sessions kept (jump/1 but not jump/0: the journal's order is not the plan's), the 4th
    cut short by the kill: 5 sessions run, and the report is the uninterrupted one, in the same order."""
    _, data, journal = uninterrupted
    lines = journal.read_text().splitlines()
    assert "fingerprint" in json.loads(lines[0]) and len(lines) == 9
    assert data["worst"] and len(data["summary"]["hazards"]["jump"]["trip_reasons"]) > 1, "nothing to compare"
    by_key = {json.loads(line)["key"]: line for line in lines[1:]}
    kept = [lines[0], by_key["delay/0"], by_key["delay/1"], by_key["jump/1"]]
    again, path = _resumed(tmp_path, uninterrupted, kept, tail=by_key["jump/2"][:40])
    assert again["timing"]["sessions"] == 5 and again["timing"]["resumed"] == 3 and again["errors"] == []
    assert json.dumps(again["summary"]) == json.dumps(data["summary"])
    assert json.dumps(again["worst"]) == json.dumps(data["worst"])
    rows = _lines(path)  # every line whole again: the cut-short one was cut off before the first new session
    assert rows[0] == json.loads(lines[0]) and sorted(r["key"] for r in rows[1:]) == sorted(
        r["key"] for r in _lines(journal)[1:])


@pytest.mark.parametrize("change, named", [
    ("sessions", "sessions: 8 in the journal, 10 now"),
    ("seeds", "jump seeds: [31, 32, 33] in the journal, [32, 33, 34] now"),
    ("sources", "pus6 sources: \"0000000000000000\" in the journal"),
    ("old journal", "no fingerprint"),
])
def test_a_journal_of_another_study_is_refused(tmp_path, uninterrupted, capsys, change, named):
    folder, _, journal = uninterrupted
    lines = journal.read_text().splitlines()
    args = ["--resume"]
    if change == "sessions":
        args += ["--sessions", "10"]
    elif change == "seeds":
        folder = _write_tiny_hazards(tmp_path / "hazards", seed_shift=1)
    elif change == "sources":
        header = json.loads(lines[0])
        header["fingerprint"]["pus6 sources"] = "0" * 16
        lines[0] = json.dumps(header)
    else:  # written before the journal had its fingerprint
        lines = lines[1:]
    cache = tmp_path / "cache"
    cache.mkdir()
    (cache / "sessions.jsonl").write_text("".join(line + "\n" for line in lines))
    capsys.readouterr()
    assert _run_tiny(folder, tmp_path / "out", cache, *args) == 2
    message = capsys.readouterr().err
    assert "risk study: error: --resume:" in message and named in message and "--cache" in message
    assert (cache / "sessions.jsonl").read_text().splitlines() == lines  # untouched
    assert not (tmp_path / "out" / "risk-study.json").exists()
