"""The gait study's reductions (studies/gait_study.py): the last-cycle traces, the target check
and the document section; the runs themselves are pus6's and tested elsewhere."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "studies"))
import gait_plan as plan  # noqa: E402
import gait_render as render  # noqa: E402
import gait_study as study  # noqa: E402


def _signals(times: np.ndarray, error: np.ndarray) -> dict[str, np.ndarray]:
    x_d = np.zeros((times.size, 6))
    return {"x": x_d + error, "x_d": x_d, "tau": np.tile(np.arange(6.0), (times.size, 1))}


def test_last_cycle_traces_take_the_last_whole_cycle_in_clinical_units():
    period, start, cycles = 0.8, 1.6, 3
    times = np.arange(0.0, start + cycles * period + 0.3, 1e-3)
    error = np.zeros((times.size, 6))
    error[:, 0] = 1e-3 * times  # 1 mm per s on the lateral axis
    error[:, 3] = math.radians(1.0) * np.sin(2 * math.pi * times / period)
    metrics = {"gait_cycles": cycles, "stride_time_s": period, "gait_cycles_start_s": start}
    traces = study.last_cycle_traces(times, _signals(times, error), metrics)
    first = start + (cycles - 1) * period
    lateral = np.array(traces["error"][0])
    assert lateral[0] == pytest.approx(1e3 * 1e-3 * first, abs=1e-9)
    assert lateral[-1] == pytest.approx(1e3 * 1e-3 * (first + period), abs=1e-9)
    tilt = np.array(traces["error"][3])
    assert np.max(np.abs(tilt - np.sin(2 * math.pi * np.linspace(0, 1, study.PHASE_POINTS)))) < 1e-5
    assert traces["force_N"][5] == pytest.approx([5.0] * study.PHASE_POINTS)


def test_no_traces_without_a_whole_cycle():
    times = np.linspace(0.0, 1.0, 11)
    metrics = {"gait_cycles": 0, "stride_time_s": 0.9, "gait_cycles_start_s": 1.8}
    assert study.last_cycle_traces(times, _signals(times, np.zeros((11, 6))), metrics) is None


def _row(mm: float, deg: float, lag: float = 0.5, saturated: float = 0.0) -> dict:
    row = {"stable": True, "failure": "", "saturated_fraction": saturated}
    for axis, unit in plan.AXES:
        row[f"max_{axis}_{unit}"] = mm if unit == "mm" else deg
    for angle in plan.ANGLES:
        row[f"lag_{angle}_percent"] = lag
    return row


def _rows(proposed: dict) -> dict:
    key = plan.RunSpec("gait-td-7y", plan.PROPOSED, "encoders", "unknown")
    rows = {dataclasses.replace(key, controller=c): _row(5.0, 1.0) for c in plan.CONTROLLERS}
    rows[key] = proposed
    return rows


def test_target_check_passes_and_misses_on_each_target():
    assert render.target_check(_rows(_row(0.5, 0.1)))[1] is True
    for bad in (_row(1.2, 0.1), _row(0.5, 0.25), _row(0.5, 0.1, lag=-1.5), _row(0.5, 0.1, saturated=0.01),
                _row(6.0, 0.1)):
        lines, ok = render.target_check(_rows(bad))
        assert ok is False and any(line.startswith("- MISS") for line in lines)


def test_the_section_is_replaced_not_appended_twice():
    document = "# Gait\n\ntext\n"
    once = render.replace_section(document, f"{render.BEGIN}\nA\n{render.END}")
    twice = render.replace_section(once, f"{render.BEGIN}\nB\n{render.END}")
    assert twice.count(render.BEGIN) == 1 and "B" in twice and "\nA\n" not in twice and twice.startswith("# Gait")
