"""Tests of pus6.inputs.disturbances: values, step times, spans, CSV files and their errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pus6.errors import InputError, ScenarioError
from pus6.inputs.disturbances import (
    CsvDisturbance,
    NoDisturbance,
    SinusoidDisturbance,
    StepDisturbance,
    SumDisturbance,
)

TIMES = np.linspace(0.0, 12.0, 97)
HEADER = "time,wrench[1],wrench[2],wrench[3],wrench[4],wrench[5],wrench[6]"


def write(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines) + "\n")
    return path


def test_no_disturbance_is_zero_without_steps():
    d = NoDisturbance()
    assert all(np.array_equal(d(t), np.zeros(6)) for t in TIMES)
    assert d.step_times == ()
    assert d.time_span == (-math.inf, math.inf)


def test_sinusoid_matches_its_formula():
    amplitude = np.array([5.0, -5.0, 5.0, 0.1, 0.2, -0.1])
    offset = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.05])
    d = SinusoidDisturbance(amplitude, omega=0.5, phase=0.3, offset=offset)
    for t in TIMES:
        np.testing.assert_allclose(d(t), offset + amplitude * np.sin(0.5 * t + 0.3), rtol=0, atol=1e-15)
    assert d.step_times == ()


def test_paper_case1_wrench():
    d = SinusoidDisturbance([5, 5, 5, 0.1, 0.1, 0.1], omega=0.5)
    np.testing.assert_allclose(d(math.pi), [5, 5, 5, 0.1, 0.1, 0.1], atol=1e-15)  # sin(pi/2) = 1
    assert d.label == "[5, 5, 5, 0.1, 0.1, 0.1] sin(0.5t)"


def test_step_window_is_strict_at_both_ends():
    value = [5.0, 5.0, 5.0, 0.0, 0.0, 0.0]
    d = StepDisturbance(value, start=5.0, end=6.0)
    for t, on in [(4.999, False), (5.0, False), (5.0 + 1e-12, True), (5.5, True), (6.0 - 1e-12, True), (6.0, False)]:
        np.testing.assert_array_equal(d(t), value if on else np.zeros(6), err_msg=f"t = {t}")
    assert d.step_times == (5.0, 6.0)
    assert d.label == "step [5, 5, 5, 0, 0, 0] for 5 < t < 6 s"


def test_open_ended_step_has_one_step_time():
    d = StepDisturbance([0, 0, 0, 1, 0, 0], start=2.0)
    assert d.step_times == (2.0,)
    assert d(1e6)[3] == 1.0


def test_step_output_cannot_be_modified_through_the_returned_array():
    d = StepDisturbance([1, 2, 3, 4, 5, 6], start=0.0, end=1.0)
    d(0.5)[0] = 99.0
    assert d(0.5)[0] == 1.0


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: StepDisturbance([1, 2, 3], 0.0, 1.0), r"value must have 6 components"),
        (lambda: StepDisturbance([0] * 6, 2.0, 1.0), r"end .* must be after its start"),
        (lambda: SinusoidDisturbance([0] * 6, omega=math.nan), r"omega must be finite"),
        (lambda: SinusoidDisturbance([0, 0, 0, 0, 0, math.inf], omega=1.0), r"amplitude contains NaN or inf"),
        (lambda: SumDisturbance([NoDisturbance(), lambda t: np.zeros(6)]), r"must be Disturbance objects"),
    ],
)
def test_invalid_arguments_raise_input_errors(make, message):
    with pytest.raises(InputError, match=message):
        make()


def test_sum_adds_parts_and_merges_step_times():
    parts = [
        SinusoidDisturbance([1, 2, 3, 0.1, 0.2, 0.3], omega=2.0),
        StepDisturbance([5, 5, 5, 0, 0, 0], 5.0, 6.0),
        StepDisturbance([0, 0, 1, 0, 0, 0], 6.0, 8.0),
    ]
    total = SumDisturbance(parts)
    for t in TIMES:
        np.testing.assert_allclose(total(t), sum(p(t) for p in parts), rtol=0, atol=1e-15)
    assert total.step_times == (5.0, 6.0, 8.0)


# ---------------------------------------------------------------- CSV
def test_csv_interpolates_linearly_and_reproduces_samples(tmp_path):
    path = write(
        tmp_path / "wrench.csv",
        # columns in another order, with an ignored extra column
        [
            "wrench[6],extra,time,wrench[1],wrench[2],wrench[3],wrench[4],wrench[5]",
            "0.0,9,0.0,0.0,0.0,0.0,0.0,0.0",
            "0.6,9,1.0,10.0,-2.0,0.0,0.0,0.3",
            "0.0,9,3.0,10.0,2.0,4.0,0.0,0.3",
        ],
    )
    d = CsvDisturbance.from_file(path)
    np.testing.assert_array_equal(d(1.0), [10.0, -2.0, 0.0, 0.0, 0.3, 0.6])
    np.testing.assert_allclose(d(0.25), [2.5, -0.5, 0.0, 0.0, 0.075, 0.15], rtol=0, atol=1e-15)
    np.testing.assert_allclose(d(2.5), [10.0, 1.0, 3.0, 0.0, 0.3, 0.15], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(d(3.0), [10.0, 2.0, 4.0, 0.0, 0.3, 0.0])
    assert d.time_span == (0.0, 3.0)
    assert d.step_times == ()
    with pytest.raises(InputError, match=r"defined for t in \[0, 3\] s, got t = 3.5 s"):
        d(3.5)


def test_sum_span_is_the_intersection():
    csv = CsvDisturbance([1.0, 4.0], np.zeros((2, 6)))
    assert SumDisturbance([NoDisturbance(), csv]).time_span == (1.0, 4.0)


@pytest.mark.parametrize(
    "lines, message",
    [
        (["time,wrench[1],wrench[2]", "0,0,0"], r"missing column\(s\) wrench\[3\], wrench\[4\]"),
        ([HEADER, "0,0,0,0,0,0,0", "1,0,0,zero,0,0,0"], r"line 3, column wrench\[3\]: not a number"),
        ([HEADER, "0,0,0,0,0,0,0", "1,0,0,0"], r"line 3: expected 7 values, got 4"),
        ([HEADER, "0,0,0,0,0,0,0", "1,0,0,0,0,0,0", "1,0,0,0,0,0,0"], r"time must increase strictly.*line 4.*line 3"),
        ([HEADER, "0,0,0,0,0,0,0", "1,0,nan,0,0,0,0"], r"column wrench\[2\]: value nan at line 3 is not finite"),
        ([HEADER, "0,0,0,0,0,0,0"], r"need at least 2 samples, got 1"),
        ([HEADER + ",time", "0,0,0,0,0,0,0,0"], r"duplicate column\(s\) time"),
        (["", "  "], r"disturbance file is empty"),
        ([HEADER.replace(",", "\t"), "0\t0\t0\t0\t0\t0\t0"], r"disturbance file uses a tab as the delimiter"),
    ],
    ids=["missing-column", "not-a-number", "short-row", "time-repeats", "nan", "one-row", "duplicate", "empty", "tabs"],
)
def test_malformed_csv_names_file_line_and_column(tmp_path, lines, message):
    path = write(tmp_path / "bad.csv", lines)
    with pytest.raises(ScenarioError, match=message) as info:
        CsvDisturbance.from_file(path)
    assert str(path) in str(info.value)


def test_missing_csv_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"nowhere.csv: disturbance file not found"):
        CsvDisturbance.from_file(tmp_path / "nowhere.csv")


def test_arrays_raise_input_errors_naming_rows():
    with pytest.raises(InputError, match=r"t = 1 s at row 2 follows t = 1 s at row 1"):
        CsvDisturbance([0.0, 1.0, 1.0], np.zeros((3, 6)))
    with pytest.raises(InputError, match=r"wrench must have shape \(2, 6\)"):
        CsvDisturbance([0.0, 1.0], np.zeros((2, 3)))


def test_at_times_equals_the_calls_bit_for_bit():
    """Every kind's array evaluation (what the compiled loop uses) gives exactly the calls' numbers;
    outside a sample table's span it raises as the call does."""
    rng = np.random.default_rng(5)
    table = CsvDisturbance(np.array([0.0, 0.7, 2.0, 5.0]), rng.normal(size=(4, 6)))
    kinds = [
        NoDisturbance(),
        SinusoidDisturbance(rng.normal(size=6), 0.5, phase=0.3, offset=rng.normal(size=6)),
        StepDisturbance(rng.normal(size=6), 1.0, 3.0),
        table,
    ]
    kinds.append(SumDisturbance(kinds))
    times = np.arange(0, 5001) * 1e-3
    for d in kinds:
        expected = np.array([d(t) for t in times])
        got = d.at_times(times)
        assert got.shape == (times.size, 6) and np.array_equal(got, expected), d
    assert np.any(kinds[2].at_times(times) != 0.0) and np.any(kinds[2].at_times(times) == 0.0)
    with pytest.raises(InputError, match=r"got t = 5.001 s"):
        table.at_times(np.array([4.0, 5.001]))
