"""Numbers quoted in the prose of README.md and docs/*.md agree with the runs they describe, to their printed digits.

The studies' own pages are generated (``./run study``); the figures quoted by hand elsewhere are
checked here: against the control study's data (docs/control-study.json, which the generated
pages are rendered from) or by running the scenario the text describes.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from pus6.results.metrics import compute_metrics
from pus6.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
STUDY = json.loads((ROOT / "docs" / "control-study.json").read_text())


def prose(name: str) -> str:
    """The text of ``name`` (relative to the repository) with every run of white space one blank."""
    return " ".join((ROOT / name).read_text(encoding="utf-8").split())


def study_run(case: str, controller: str, mode: str, step: float = 1e-3) -> dict:
    """The metrics of the control study's 50-s run of ``case`` with ``controller``'s own gains in ``mode`` at ``step``."""
    (run,) = [r for r in STUDY["runs"] if (r["case"], r["controller"], r["mode"]) == (case, controller, mode)
              and r["duration"] == 50.0 and np.isclose(r["step"], step) and not r["gains"]]
    return run["metrics"]


def test_the_control_study_is_quoted_with_its_run_count_and_no_hand_kept_time():
    # Its wall time is machine and load dependent: the generated pages' header gives the last one.
    minutes = f"in {STUDY['meta']['wall_time_s'] / 60:.1f} min"
    assert minutes in prose("docs/sampling.md") and len(STUDY["runs"]) == 60
    assert "60 runs (the time of the last run heads the pages)" in prose("docs/control.md")
    assert "`studies/control_study.py`, 60 runs, its last wall time in the header" in prose("README.md")
    for name in ("README.md", "docs/control.md"):
        assert not re.search(r"(control_study\.py`?,?|60 runs,) (about )?\d+(\.\d+)? min", prose(name)), name


def test_the_readme_headline_table_is_the_control_studys():
    readme = prose("README.md")
    for case, metric, unit in (("paper-case1", "position", "mm"), ("paper-case1", "angle", "mrad"),
                               ("paper-case2", "position", "mm"), ("paper-case2", "angle", "mrad")):
        cells = [f"{1e3 * study_run(case, 'digital-ade-nftsm', 'sampled', h)[f'max_abs_{metric}_error_m' if metric == 'position' else 'max_abs_angle_error_rad']:.3g} {unit}"
                 for h in (1e-3, 1e-2)]
        assert f"| max {metric} error | " in readme
        assert re.search(rf"\| {case[-1]} \| max {metric} error \| [^|]+ \| {cells[0]} \| {cells[1]} \|", readme), (case, cells)
    settling = [" / ".join(f"{t:.2g}" for t in study_run("paper-case2", "digital-ade-nftsm", "sampled", h)
                           ["estimate_settling_times_s"]) for h in (1e-3, 1e-2)]
    assert f"| 2 | estimate settling after each step | 0.5 s | {settling[0]} s | {settling[1]} s |" in readme
    continuous = study_run("paper-case1", "ade-nftsm", "continuous")
    assert (f"(case 1: {1e3 * continuous['max_abs_position_error_m']:.2f} mm / "
            f"{1e3 * continuous['max_abs_angle_error_rad']:.2f} mrad)") in readme


@pytest.fixture(scope="module")
def gait_td_7y() -> dict:
    """The metrics of the whole 30-s run of the built-in gait-td-7y (the Python loop: about half a minute)."""
    scenario = load_scenario("gait-td-7y")
    return compute_metrics(scenario.run(), scenario.step_times, scenario.force_limit)


def test_the_gait_td_7y_errors_and_force_quoted_are_those_of_its_run(gait_td_7y):
    position = [f"{1e3 * value:.2f}" for value in gait_td_7y["max_abs_error_per_axis"][:3]]
    angle = [f"{np.degrees(value):.3f}" for value in gait_td_7y["max_abs_error_per_axis"][3:]]
    force = gait_td_7y["max_abs_force_N"]
    assert (f"the largest errors are {', '.join(position)} mm and {'°, '.join(angle)}° (max force {force:.1f} N)"
            in prose("docs/sensing.md"))
    scenarios = prose("docs/gait-scenarios.md")
    assert f"| max error lateral / vertical / anteroposterior (mm) | {' / '.join(position)} |" in scenarios
    assert f"| max error tilt / rotation / obliquity (°) | {' / '.join(angle)} |" in scenarios
    assert f"| max commanded force (N) | {force:.0f} |" in scenarios
