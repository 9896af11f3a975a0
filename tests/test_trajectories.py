"""Tests of pus6.inputs.trajectories: paper trajectories, analytic derivatives, CSV files and their errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pus6.errors import InputError, ScenarioError
from pus6.inputs.trajectories import (
    MIN_SAMPLES,
    AffineSinusoidTrajectory,
    CsvTrajectory,
    Sinusoid,
    paper_section51,
    paper_section52,
)
from pus6.tables import indexed_names

TIMES = np.linspace(0.0, 10.0, 41)


def general_trajectory() -> AffineSinusoidTrajectory:
    """Every axis moving, with several frequencies and phases."""
    return AffineSinusoidTrajectory(
        offset=[0.01, 0.42, -0.02, 0.05, -0.03, 0.02],
        rate=[0.002, 0.05, -0.001, 0.01, 0.02, -0.03],
        sinusoids=[
            Sinusoid(amplitude=[0.01, 0.0, 0.02, 0.05, 0.15, 0.0], omega=1.0),
            Sinusoid(amplitude=[0.0, 0.03, 0.0, -0.02, 0.0, 0.1], omega=2.7, phase=0.4),
        ],
        name="general",
    )


# ---------------------------------------------------------------- paper trajectories
@pytest.mark.parametrize(
    "n, expected_rate",
    [
        (1, [0, 0, 0, 0, -0.1, -0.1]),
        (2, [0, 0, 0, 0, 0.1, 0.1]),
        (3, [-0.008, 0, 0.008, 0, 0, 0]),
        (4, [0.008, 0, 0.008, 0, 0, 0]),
    ],
)
def test_section51_trajectories_follow_the_paper(n, expected_rate):
    x, x_dot, x_ddot = paper_section51(n).evaluate(TIMES)
    home = np.array([0, 0.42, 0, 0, 0, 0])
    np.testing.assert_allclose(x, home + np.outer(TIMES, expected_rate), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(x_dot, np.tile(expected_rate, (TIMES.size, 1)))
    np.testing.assert_array_equal(x_ddot, 0.0)


def test_section51_rejects_unknown_number():
    with pytest.raises(InputError, match="1, 2, 3 and 4"):
        paper_section51(5)


def test_section52_trajectory_follows_the_paper():
    t = TIMES
    z = np.zeros_like(t)
    x, x_dot, x_ddot = paper_section52().evaluate(t)
    np.testing.assert_allclose(x, np.column_stack([z, 0.42 + 0.05 * t, z, z, 0.15 * np.sin(t), z]), atol=1e-15)
    np.testing.assert_allclose(x_dot, np.column_stack([z, z + 0.05, z, z, 0.15 * np.cos(t), z]), atol=1e-15)
    np.testing.assert_allclose(x_ddot, np.column_stack([z, z, z, z, -0.15 * np.sin(t), z]), atol=1e-15)


def test_formulas_read_like_the_paper():
    assert paper_section51(1).label == "(1) x = [0, 0.42, 0, 0, -0.1t, -0.1t]"
    assert paper_section51(3).formula == "x = [-0.008t, 0.42, 0.008t, 0, 0, 0]"
    assert paper_section52().formula == "x = [0, 0.42 + 0.05t, 0, 0, 0.15 sin(t), 0]"


# ---------------------------------------------------------------- evaluation
@pytest.mark.parametrize("trajectory", [general_trajectory(), paper_section52(), paper_section51(2)], ids=repr)
def test_analytic_derivatives_match_finite_differences(trajectory):
    h = 1e-5
    x_plus, v_plus, _ = trajectory.evaluate(TIMES + h)
    x_minus, v_minus, _ = trajectory.evaluate(TIMES - h)
    _, x_dot, x_ddot = trajectory.evaluate(TIMES)
    np.testing.assert_allclose(x_dot, (x_plus - x_minus) / (2 * h), rtol=0, atol=1e-9)
    np.testing.assert_allclose(x_ddot, (v_plus - v_minus) / (2 * h), rtol=0, atol=1e-9)


def test_scalar_and_array_evaluation_agree():
    trajectory = general_trajectory()
    batch = trajectory.evaluate(TIMES)
    for k in (0, 7, 40):
        for scalar_time in (float(TIMES[k]), np.float64(TIMES[k]), np.array(TIMES[k])):
            sample = trajectory.evaluate(scalar_time)
            assert all(part.shape == (6,) for part in sample)
            for part, rows in zip(sample, batch, strict=True):
                np.testing.assert_allclose(part, rows[k], rtol=0, atol=1e-15)
    assert all(part.shape == (TIMES.size, 6) for part in batch)


def test_evaluation_does_not_expose_internal_state():
    trajectory = paper_section51(1)
    x, x_dot, _ = trajectory.evaluate(0.0)
    x[:] = 99.0
    x_dot[:] = 99.0
    np.testing.assert_array_equal(trajectory.evaluate(0.0).x, [0, 0.42, 0, 0, 0, 0])


@pytest.mark.parametrize("bad_time", [float("nan"), float("inf"), [0.0, np.nan], [[0.0, 1.0]], "soon"])
def test_evaluate_rejects_bad_times(bad_time):
    with pytest.raises(InputError, match="time"):
        paper_section52().evaluate(bad_time)


def test_trajectory_arguments_are_checked():
    with pytest.raises(InputError, match="offset"):
        AffineSinusoidTrajectory(offset=[0, 0.42, 0])
    with pytest.raises(InputError, match="rate"):
        AffineSinusoidTrajectory(offset=np.zeros(6), rate=[np.nan] * 6)
    with pytest.raises(InputError, match="omega"):
        Sinusoid(amplitude=np.ones(6), omega=np.inf)


# ---------------------------------------------------------------- CSV files
def test_csv_round_trip_with_derivatives_reproduces_samples(tmp_path):
    trajectory = general_trajectory()
    path = trajectory.to_csv(tmp_path / "general.csv", TIMES)
    loaded = CsvTrajectory.from_file(path)
    assert loaded.name == "general.csv"
    assert loaded.time_span == (0.0, 10.0)
    for given, read in zip(trajectory.evaluate(TIMES), loaded.evaluate(TIMES), strict=True):
        # Exact, but at the last sample the spline's polynomial is summed over a whole interval.
        np.testing.assert_allclose(read, given, rtol=0, atol=1e-15)


def test_csv_interpolates_between_samples_and_derives_missing_derivatives(tmp_path):
    trajectory = general_trajectory()
    fine = np.linspace(0.0, 10.0, 2001)
    loaded = CsvTrajectory.from_file(trajectory.to_csv(tmp_path / "x_only.csv", fine, derivatives=False))
    between = np.linspace(1.0, 9.0, 97) + 0.0013
    exact = trajectory.evaluate(between)
    read = loaded.evaluate(between)
    # Spline errors scale like h^4, h^3 and h^2 for x, x_dot and x_ddot (h = 5 ms).
    np.testing.assert_allclose(read.x, exact.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(read.x_dot, exact.x_dot, rtol=0, atol=1e-6)
    np.testing.assert_allclose(read.x_ddot, exact.x_ddot, rtol=0, atol=1e-3)


def test_csv_accepts_any_column_order_extra_columns_and_blank_lines(tmp_path):
    names = ["tau[1]", *reversed(indexed_names("x")), "time"]
    rows = [[7.0, *[0.1 * k + t for k in range(6)], t] for t in (0.0, 0.5, 1.0, 1.5)]
    text = ",".join(names) + "\n\n" + "\n".join(" , ".join(map(str, row)) for row in rows) + "\n\n"
    path = tmp_path / "shuffled.csv"
    path.write_text(text)
    x = CsvTrajectory.from_file(path).evaluate(1.0).x
    np.testing.assert_allclose(x, [1.5, 1.4, 1.3, 1.2, 1.1, 1.0])


def test_csv_outside_its_time_span_is_rejected(tmp_path):
    loaded = CsvTrajectory.from_file(paper_section52().to_csv(tmp_path / "short.csv", TIMES))
    loaded.evaluate(10.0 + 1e-12)  # rounding of a time grid is tolerated
    with pytest.raises(InputError, match=r"short.csv.*\[0, 10\] s.*t = 10.5"):
        loaded.evaluate([5.0, 10.5])


def write_table(path: Path, header: list[str], rows: list[list[object]]) -> Path:
    lines = [",".join(header)] + [",".join(str(value) for value in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


X_HEADER = ["time", *indexed_names("x")]


def good_rows(count: int = 5) -> list[list[object]]:
    return [[0.1 * k, 0.0, 0.42, 0.0, 0.0, 0.01 * k, 0.0] for k in range(count)]


@pytest.mark.parametrize(
    "header, rows, message",
    [
        (["time", *indexed_names("x")[:5]], [row[:6] for row in good_rows()], r"missing column\(s\) x\[6\]"),
        (["t", *indexed_names("x")], good_rows(), r"missing column\(s\) time"),
        (X_HEADER + indexed_names("x_dot")[:3], [row + [0, 0, 0] for row in good_rows()], r"x_dot\[4\], x_dot\[5\]"),
        (X_HEADER + ["x[2]"], [row + [0.42] for row in good_rows()], r"duplicate column\(s\) x\[2\]"),
        (X_HEADER, good_rows()[:3] + [[0.15, 0, 0.42, 0, 0, 0, 0]], r"time must increase strictly.*line 5.*line 4"),
        (X_HEADER, good_rows()[:3] + [[0.3, 0, 0.42, "nan", 0, 0, 0]], r"column x\[3\].*line 5"),
        (X_HEADER, good_rows()[:3] + [[0.3, 0, 0.42, 0, 0, "inf", 0]], r"column x\[5\].*line 5"),
        (X_HEADER, good_rows()[:1] + [[0.1, 0, "0.4two", 0, 0, 0, 0]], r"line 3, column x\[2\]: not a number"),
        (X_HEADER, good_rows()[:1] + [[0.1, 0, "", 0, 0, 0, 0]], r"line 3, column x\[2\]: not a number"),
        (X_HEADER, good_rows()[:2] + [[0.2, 0, 0.42]], r"line 4: expected 7 values, got 3"),
        (X_HEADER, good_rows(MIN_SAMPLES - 1), rf"too few rows: {MIN_SAMPLES - 1} sample\(s\)"),
        (X_HEADER, [], r"too few rows: 0"),
        (X_HEADER + indexed_names("x_ddot"), [row + [0] * 6 for row in good_rows()], "x_ddot is given without x_dot"),
    ],
    ids=[
        "missing-x6",
        "missing-time",
        "partial-x_dot",
        "duplicate",
        "time-backwards",
        "nan",
        "inf",
        "not-a-number",
        "empty-cell",
        "short-row",
        "too-few-rows",
        "header-only",
        "x_ddot-without-x_dot",
    ],
)
def test_malformed_csv_names_file_column_and_problem(tmp_path, header, rows, message):
    path = write_table(tmp_path / "bad.csv", header, rows)
    with pytest.raises(ScenarioError, match=message) as info:
        CsvTrajectory.from_file(path)
    assert str(path) in str(info.value)


@pytest.mark.parametrize("delimiter, named", [(";", "';'"), ("\t", "a tab")], ids=["semicolon", "tab"])
def test_a_csv_with_another_delimiter_is_named_as_such(tmp_path, delimiter, named):
    """A file written with ``;`` (a spreadsheet's European CSV) or tabs is reported by its delimiter,
    not as a file whose every column is missing (issue 20, item 7)."""
    path = write_table(tmp_path / "semi.csv", X_HEADER, good_rows())
    path.write_text(path.read_text().replace(",", delimiter))
    with pytest.raises(ScenarioError) as info:
        CsvTrajectory.from_file(path)
    assert str(info.value) == f"{path}: trajectory file uses {named} as the delimiter; pus6 reads comma-separated values"
    decimal_commas = path.read_text().replace(".", ",")  # "0,42;..." as a German spreadsheet writes it
    path.write_text(decimal_commas)
    with pytest.raises(ScenarioError, match=f"uses {named} as the delimiter"):
        CsvTrajectory.from_file(path)


def test_missing_and_empty_files_are_reported(tmp_path):
    with pytest.raises(ScenarioError, match=r"nowhere.csv: trajectory file not found"):
        CsvTrajectory.from_file(tmp_path / "nowhere.csv")
    empty = tmp_path / "empty.csv"
    empty.write_text("\n \n")
    with pytest.raises(ScenarioError, match=r"empty.csv: trajectory file is empty"):
        CsvTrajectory.from_file(empty)


def test_samples_given_as_arrays_raise_input_errors():
    time = np.arange(5.0)
    x = np.zeros((5, 6))
    with pytest.raises(InputError, match=r"column time must increase strictly.*row 3.*row 2"):
        CsvTrajectory(time[[0, 1, 2, 2, 4]], x)
    with pytest.raises(InputError, match=r"x_dot must have shape \(5, 6\)"):
        CsvTrajectory(time, x, x_dot=np.zeros((5, 3)))
