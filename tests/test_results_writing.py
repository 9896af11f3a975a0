"""Writing results fast: the CSV and Parquet time series (pus6.results.timeseries), results folders in both
formats read back alike, and the min/max thinning of long curves for the figures."""

from __future__ import annotations

import numpy as np
import pytest

from pus6.errors import InputError
from pus6.results import TIMESERIES, TIMESERIES_PARQUET, load_results, write_results
from pus6.results.plots import thin
from pus6.results.timeseries import read_parquet_columns, write_timeseries
from pus6.scenario import load_scenario


def _awkward_columns(n: int = 500) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(7)
    values = rng.standard_normal((n, 3)) * np.array([1e-300, 1.0, 1e300])
    values[3, 0], values[4, 1], values[5, 2], values[6, 0] = np.nan, np.inf, -np.inf, -0.0
    values[7, 1] = 5e-324  # the smallest subnormal
    return {"time": np.arange(n) * 1e-3, "x[1]": values[:, 0], "x[2]": values[:, 1], "tau[1]": values[:, 2]}


def test_csv_has_a_plain_header_and_reads_back_bit_for_bit(tmp_path):
    columns = _awkward_columns()
    path = write_timeseries(tmp_path / "t.csv", columns)
    lines = path.read_text().splitlines()
    assert lines[0] == "time,x[1],x[2],tau[1]" and len(lines) == 501
    back = np.loadtxt(path, delimiter=",", skiprows=1)
    for j, values in enumerate(columns.values()):
        np.testing.assert_array_equal(back[:, j], values)
        assert np.array_equal(np.signbit(back[:, j]), np.signbit(values))  # -0.0 stays -0.0


def test_parquet_reads_back_bit_for_bit_and_by_column(tmp_path):
    columns = _awkward_columns()
    path = write_timeseries(tmp_path / "t.parquet", columns, "parquet")
    back = read_parquet_columns(path)
    assert list(back) == list(columns)
    for name, values in columns.items():
        np.testing.assert_array_equal(back[name], values)
    assert list(read_parquet_columns(path, ["x[2]"])) == ["x[2]"]
    with pytest.raises(InputError, match=r"no column\(s\) s\[1\]"):
        read_parquet_columns(path, ["s[1]"])


def test_bad_format_or_ragged_columns_are_refused(tmp_path):
    with pytest.raises(InputError, match="format must be one of csv, parquet, got 'hdf5'"):
        write_timeseries(tmp_path / "t", {"time": np.zeros(3)}, "hdf5")
    with pytest.raises(InputError, match="equally long"):
        write_timeseries(tmp_path / "t.csv", {"time": np.zeros(3), "x[1]": np.zeros(4)})


def test_a_results_folder_reads_back_the_same_in_both_formats(tmp_path):
    result = load_scenario("paper-case2").with_overrides(duration=0.2).run()
    metrics = {"stable": True, "mode": "sampled", "step_s": 0.001}
    csv_folder = write_results(tmp_path / "csv", result, metrics, "")
    parquet_folder = write_results(tmp_path / "parquet", result, metrics, "", format="parquet")
    assert (csv_folder / TIMESERIES).is_file() and not (csv_folder / TIMESERIES_PARQUET).exists()
    assert (parquet_folder / TIMESERIES_PARQUET).is_file() and not (parquet_folder / TIMESERIES).exists()
    from_csv, from_parquet = load_results(csv_folder), load_results(parquet_folder)
    np.testing.assert_array_equal(from_parquet.time, result.time)
    assert set(from_parquet.signals) == set(from_csv.signals) == set(result.signals)
    for name, values in result.signals.items():
        np.testing.assert_array_equal(from_csv.signals[name], values)
        np.testing.assert_array_equal(from_parquet.signals[name], values)
    assert set(load_results(parquet_folder, signals={"x", "tau"}).signals) == {"x", "tau"}
    # writing the other format replaces the first one, so that a stale table is never read
    write_results(parquet_folder, result, metrics, "")
    assert (parquet_folder / TIMESERIES).is_file() and not (parquet_folder / TIMESERIES_PARQUET).exists()


def test_a_failing_figure_raises_its_error_after_the_table_and_leaves_nothing(tmp_path):
    """The table is written on a thread while the figures draw: a figure that fails raises its own
    error once the table is finished, and the folder is complete or nothing (issue 20): the table
    and every other file written are removed again, and no metrics.json claims a result."""
    from matplotlib.figure import Figure

    class Broken(Figure):
        def savefig(self, *args, **kwargs):
            raise RuntimeError("figure failed")

    result = load_scenario("paper-case2").with_overrides(duration=0.2).run()
    write_results(tmp_path, result, {"stable": True}, "")
    np.testing.assert_array_equal(load_results(tmp_path).signals["x"], result.signals["x"])
    with pytest.raises(RuntimeError, match="figure failed"):
        write_results(tmp_path, result, {"stable": True}, "", {"broken.png": Broken()})
    assert list(tmp_path.iterdir()) == []  # no table, half written or whole, and no thread writing one after
    with pytest.raises(InputError, match="timeseries.csv is missing"):
        load_results(tmp_path)
    with pytest.raises(InputError, match="got 'xlsx'"):
        write_results(tmp_path / "refused", result, {"stable": True}, "", format="xlsx")
    assert not (tmp_path / "refused").exists()


def test_thinning_keeps_every_bucket_extreme_and_a_one_sample_spike():
    time = np.linspace(0.0, 50.0, 50001)
    values = np.sin(40.0 * time)
    values[20001] = 7.0  # one sample
    values[30003] = -3.0
    t, v = thin(time, values, 1000)
    assert t.size <= 1002 and np.all(np.diff(t) > 0)
    assert v.max() == 7.0 and v.min() == -3.0 and t[0] == 0.0 and t[-1] == 50.0
    # the envelope of the oscillation: every bucket of the input keeps its max and min
    size = -(-values.size // 500)
    for start in range(0, values.size, size):
        block = values[start : start + size]
        kept = v[(t >= time[start]) & (t <= time[min(start + size, values.size) - 1])]
        assert kept.max() == block.max() and kept.min() == block.min()
    short_t, short_v = thin(time[:900], values[:900], 1000)  # short curves are drawn as they are
    assert np.array_equal(short_t, time[:900]) and np.array_equal(short_v, values[:900])
