"""The assistance study (studies/assistance_study.py): the tables of docs/assistance.md are those of
docs/assistance-study.json, and a short run of the study writes data of that structure.

Rendering the saved data gives exactly the generated blocks now in the page, so a hand edit of a
block or data out of date with the page fails here; the full study takes about 15 minutes
(``./run study assistance``), a 0.05-s run of every case seconds.
"""

from __future__ import annotations

from page_study_checks import (
    META_KEYS,
    check_render_only_without_data_stops,
    check_the_page_is_the_render_of_its_data,
    run_short_study,
    saved,
)

from assistance_study import SCENARIOS, STUDY, VARIANTS  # isort: skip (after page_study_checks: studies/ on sys.path)
from pus6.interaction import ASSISTANCE_MODES

DATA, PAGE = saved(STUDY)


def test_the_page_is_the_render_of_the_saved_data():
    check_the_page_is_the_render_of_its_data(STUDY, ("| transparent: force RMS ≤ 3 N |", "| transparent: force RMS ≤ 4 N |"))


def _check_structure(data: dict, duration: float | None) -> None:
    assert META_KEYS <= set(data["meta"]) and data["meta"]["wall_time_s"] > 0
    expected = [(name, mode, "") for name in SCENARIOS for mode in ASSISTANCE_MODES]
    expected += [(name, mode, variant) for name, mode, variant, _ in VARIANTS]
    assert [(r["scenario"], r["mode"], r["variant"]) for r in data["runs"]] == expected
    for run in data["runs"]:
        assert run["interaction_force_peak_N"] >= run["interaction_force_rms_N"] >= 0
        assert duration is None or run["duration_s"] == duration
        assert all(s["stride"] >= 1 for s in run["strides"])


def test_the_saved_data_has_the_study_structure():
    _check_structure(DATA, None)
    durations = {r["scenario"]: r["duration_s"] for r in DATA["runs"]}
    assert durations == {"gait-td-7y-transparent": 30.0, "gait-cp-7y-aan": 60.0, "gait-td-7y-speedup": 30.0}


def test_a_short_study_writes_its_data_and_renders_the_page(tmp_path):
    _check_structure(run_short_study(STUDY, tmp_path, 0.05), 0.05)


def test_render_only_without_data_stops_before_simulating(tmp_path):
    check_render_only_without_data_stops(STUDY, tmp_path)
