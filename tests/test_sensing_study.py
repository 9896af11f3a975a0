"""The sensing study (studies/sensing_study.py): the measured tables of docs/sensing.md are those of
docs/sensing-study.json, and a short run of the study writes data of that structure.

Rendering the saved data gives exactly the generated blocks now in the page, so a hand edit of a
block or data out of date with the page fails here; the full study takes minutes
(``./run study sensing``), a 0.05-s run of every case seconds.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "studies"))

from sensing_render import BLOCKS, blocks, generated, marker, render_page
from sensing_study import CUTOFF_NOISE, CUTOFFS, VARIANTS

DATA = json.loads((ROOT / "docs" / "sensing-study.json").read_text())
PAGE = (ROOT / "docs" / "sensing.md").read_text(encoding="utf-8")
META_KEYS = {"command", "started", "finished", "wall_time_s", "pus6", "git", "python", "numpy", "scipy", "numba",
             "machine"}


def test_the_generated_blocks_of_the_page_are_the_rendered_data():
    assert set(generated(PAGE)) == set(BLOCKS)
    assert generated(PAGE) == blocks(DATA)
    assert render_page(PAGE, DATA) == PAGE


def test_a_hand_edit_of_a_block_is_seen():
    edited = PAGE.replace("| **200 Hz** |", "| **200 Hz** | 0.57", 1)
    assert edited != PAGE and generated(edited) != blocks(DATA)


def test_a_page_without_the_markers_is_refused_naming_them():
    with pytest.raises(ValueError, match="begin effect"):
        render_page(PAGE.replace(marker("effect"), ""), DATA)


def _check_structure(data: dict, duration: float | None) -> None:
    assert META_KEYS <= set(data["meta"]) and data["meta"]["wall_time_s"] > 0
    assert [forms["cutoff_hz"] for forms in data["closed_forms"]] == list(CUTOFFS)
    cutoff = [r for r in data["runs"] if r["table"] == "cutoff"]
    effect = [r for r in data["runs"] if r["table"] == "effect"]
    assert [r["sensing"] for r in cutoff] == [{"cutoff": c, "noise_std": n} for c in CUTOFFS for n in CUTOFF_NOISE]
    assert [(r["case"], r["variant"]) for r in effect] == [
        (case, variant) for case in ("paper-case1", "gait-check") for variant in VARIANTS]
    for run in data["runs"]:
        assert len(run["max_abs_error_per_axis"]) == 6 and run["max_abs_force_N"] > 0
        assert (run["max_abs_sensing_error_per_axis"] is None) == (run["sensing"] is None)
        assert (run["newton_steps"] is not None) == (run["table"] == "effect" and run["variant"] == "default")
        assert duration is None or run["duration_s"] == duration
    for run in effect:
        if run["newton_steps"] is not None:  # one count per sample solved after the first
            assert sum(run["newton_steps"]) == round(run["duration_s"] / run["step_s"]) - 1


def test_the_saved_data_has_the_study_structure():
    _check_structure(DATA, None)
    durations = {(r["table"], r["case"]): r["duration_s"] for r in DATA["runs"]}
    assert durations == {("cutoff", "gait-check"): 10.0, ("effect", "paper-case1"): 50.0,
                         ("effect", "gait-check"): 30.0}


def test_a_short_study_writes_its_data_and_renders_the_page(tmp_path):
    shutil.copy2(ROOT / "docs" / "sensing.md", tmp_path / "sensing.md")
    done = subprocess.run([sys.executable, str(ROOT / "studies" / "sensing_study.py"), "--duration", "0.05",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    data = json.loads((tmp_path / "sensing-study.json").read_text())
    _check_structure(data, 0.05)
    assert data["meta"]["command"] == f"./run study sensing --duration 0.05 --out {tmp_path}"
    page = (tmp_path / "sensing.md").read_text(encoding="utf-8")
    assert generated(page) == blocks(data) and "0.05 s" in page
    # the hand-written rest of the page is kept
    assert page.split(marker("cutoff"))[0] == PAGE.split(marker("cutoff"))[0]
    rerun = subprocess.run([sys.executable, str(ROOT / "studies" / "sensing_study.py"), "--render-only",
                            "--out", str(tmp_path)], capture_output=True, text=True, timeout=120, check=False)
    assert rerun.returncode == 0 and (tmp_path / "sensing.md").read_text(encoding="utf-8") == page


def test_render_only_without_data_stops_before_simulating(tmp_path):
    shutil.copy2(ROOT / "docs" / "sensing.md", tmp_path / "sensing.md")
    done = subprocess.run([sys.executable, str(ROOT / "studies" / "sensing_study.py"), "--render-only",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 2 and "sensing-study.json not found" in done.stderr
    assert (tmp_path / "sensing.md").read_text(encoding="utf-8") == PAGE
