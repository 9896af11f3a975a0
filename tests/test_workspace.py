"""Workspace and singularity maps (pus6/sim/workspace.py) and the ``pus6 workspace`` command."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pus6 import Mechanism
from pus6.cli import main
from pus6.inputs.trajectories import CsvTrajectory
from pus6.sim import workspace as ws

#: The lateral reach limit at home height and zero angles (docs/conventions.md): 0.18208 m.
LATERAL_REACH = 0.18208


@pytest.fixture(scope="module")
def mech() -> Mechanism:
    return Mechanism.paper()


@pytest.fixture(scope="module")
def maps(mech: Mechanism) -> list[ws.WorkspaceMap]:
    return ws.standard_maps(mech, points=41)


def test_lateral_point_beyond_reach_is_outside_and_one_within_is_inside(mech):
    home = mech.params.home_pose
    poses = home + np.outer([0.19, -0.19, 0.18, -0.18], [1, 0, 0, 0, 0, 0])
    m = ws.pose_margins(mech, poses)
    assert m.status.tolist() == [ws.UNREACHABLE, ws.UNREACHABLE, ws.INSIDE, ws.INSIDE]
    assert (m.reach_margin[:2] < 0).all() and (m.reach_margin[2:] > 0).all()
    assert np.isnan(m.kappa[:2]).all()


def test_reach_margin_agrees_with_the_mechanism_per_pose(mech):
    rng = np.random.default_rng(3)
    poses = mech.params.home_pose + rng.uniform(-1, 1, (50, 6)) * [0.2, 0.1, 0.2, 0.5, 0.5, 0.5]
    batch = ws.pose_margins(mech, poses).reach_margin
    assert np.allclose(batch, [mech.reach_margin(x).min() for x in poses], rtol=0, atol=1e-15)


def test_home_is_inside_with_kappa_5_3(mech):
    m = ws.pose_margins(mech, mech.params.home_pose[None, :])
    assert m.status[0] == ws.INSIDE
    assert round(float(m.kappa[0]), 1) == 5.3
    assert m.kappa[0] == pytest.approx(mech.conditioning(mech.params.home_pose).condition, rel=1e-12)


def test_lateral_reach_limit_on_the_vertical_lateral_map(mech):
    values = (np.linspace(-0.2, 0.2, 401), np.array([0.40, 0.42, 0.44]))
    grid = ws.grid_map(mech, mech.params.home_pose, ("lateral", "vertical"), values)
    low, high = grid.inside_interval(0)
    assert high == pytest.approx(0.182, abs=1e-12) and low == pytest.approx(-0.182, abs=1e-12)
    assert high < LATERAL_REACH < high + 0.001  # the next grid point, 0.183 m, is beyond reach


def test_maps_are_mirror_symmetric_in_the_sagittal_plane(maps):
    """Mirror symmetry of the mechanism in x = 0 (legs 1<->2, 3<->6, 4<->5): a pose
    [px, py, pz, tilt, rotation, obliquity] and [-px, py, pz, tilt, -rotation, -obliquity]
    have the same reach, stroke and kappa. On the grids (symmetric about 0): the
    vertical x lateral map is even in px; the tilt x obliquity map at rotation +10 deg is the
    one at -10 deg with obliquity reversed."""
    lateral = maps[0]
    assert np.allclose(lateral.values[0], -lateral.values[0][::-1])
    assert np.array_equal(lateral.margins.status, lateral.margins.status[:, ::-1])
    assert np.allclose(lateral.margins.kappa, lateral.margins.kappa[:, ::-1], rtol=1e-9, equal_nan=True)
    minus, plus = maps[1], maps[3]
    assert np.allclose(plus.poses, ws.mirror_pose(minus.poses)[:, ::-1])
    assert np.array_equal(plus.margins.status, minus.margins.status[:, ::-1])
    assert np.allclose(plus.margins.kappa, minus.margins.kappa[:, ::-1], rtol=1e-9, equal_nan=True)
    # the symmetry is not trivially true: the map at +10 deg is not even in obliquity on its own
    assert not np.allclose(plus.margins.kappa, plus.margins.kappa[:, ::-1], rtol=1e-6)


def test_stroke_limits_shrink_the_reachable_set(mech, maps):
    limited = Mechanism(mech.params.replace(stroke_min=0.0, stroke_max=0.2))
    bounded = ws.standard_maps(limited, points=41)
    for free, small in zip(maps, bounded):
        inside_free = free.margins.status == ws.INSIDE
        inside_small = small.margins.status == ws.INSIDE
        assert not (inside_small & ~inside_free).any()
        assert (small.margins.status == ws.BEYOND_STROKE).any()
    # on the vertical axis the sliders move with the platform: the range through home is the stroke's
    # (d_i + dy within [0, 0.2] m for every leg), up to one grid step of 0.01 m
    d_home = limited.inverse_kinematics(mech.params.home_pose)
    low, high = bounded[0].inside_interval(1)
    step = 0.01
    assert low - step < 0.42 - d_home.min() <= low + 1e-12
    assert high - 1e-12 <= 0.42 + 0.2 - d_home.max() < high + step


def test_condition_limit_classifies_poses(mech):
    strict = Mechanism(mech.params, condition_warning=5.0, condition_limit=6.0)
    poses = mech.params.home_pose + np.outer([0.0, 0.17], [1, 0, 0, 0, 0, 0])
    m = ws.pose_margins(strict, poses)
    assert m.status.tolist() == [ws.INSIDE, ws.BEYOND_CONDITION]


def test_trajectory_margins_report_the_worst_sample(mech):
    times = np.linspace(0.0, 1.0, 11)
    poses = np.tile(mech.params.home_pose, (11, 1))
    poses[:, 0] = 0.19 * times  # lateral drift beyond the reach limit at the end
    along = ws.trajectory_margins(mech, CsvTrajectory(times, poses, name="drift"), times)
    summary = along.summary()
    assert summary["min_reach_margin_time_s"] == pytest.approx(1.0) and summary["min_reach_margin"] < 0
    assert summary["counts"]["unreachable"] == 1
    assert summary["max_kappa_time_s"] == pytest.approx(0.9)
    assert summary["min_stroke_margin"] is None  # unbounded stroke


def test_bad_inputs_name_the_value(mech):
    with pytest.raises(ws.InputError, match="'twist'"):
        ws.grid_map(mech, mech.params.home_pose, ("twist", "tilt"), ([0, 1], [0, 1]))
    with pytest.raises(ws.InputError, match="2"):
        ws.standard_maps(mech, points=2)


def test_cli_writes_maps_and_refuses_a_folder_holding_them(tmp_path, capsys):
    out = tmp_path / "maps"
    assert main(["workspace", "--out", str(out), "--points", "11", "--quiet", "--scenario", "paper-case1"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert "map-vertical-lateral.csv" in names and "map-vertical-lateral.png" in names
    assert len([n for n in names if n.startswith("map-tilt-obliquity")]) == 6
    assert "margins-paper-case1.csv" in names
    summary = json.loads((out / "workspace-summary.json").read_text())
    assert summary["maps"][0]["points"] == [11, 11] and summary["stroke"] == [None, None]  # unbounded
    assert summary["scenario"]["counts"]["unreachable"] == 0
    rows = (out / "map-vertical-lateral.csv").read_text().splitlines()
    assert len(rows) == 1 + 11 * 11 and rows[0].startswith("x[1],")
    capsys.readouterr()
    assert main(["workspace", "--out", str(out), "--points", "11", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "already holds results" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("option", "value"),
    [("--around", "0,0.42"), ("--around", "0,0.42,0,0,0,nan"), ("--points", "4"), ("--points", "many"),
     ("--stroke", "0.2,0.1"), ("--scenario", "no-such-scenario")],
)
def test_cli_bad_arguments_give_one_line_naming_the_value(tmp_path, capsys, option, value):
    out = tmp_path / "never"
    assert main(["workspace", "--out", str(out), "--quiet", option, value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and value in err[0]
    assert not out.exists()


def test_cli_stroke_option_shrinks_the_inside_share(tmp_path):
    shares = []
    for extra in ([], ["--stroke", "0,0.2"]):
        out = tmp_path / f"maps{len(extra)}"
        assert main(["workspace", "--out", str(out), "--points", "21", "--quiet", *extra]) == 0
        summary = json.loads((out / "workspace-summary.json").read_text())
        shares.append(summary["maps"][0]["fractions"])
    assert shares[1]["inside"] < shares[0]["inside"]
    assert shares[0]["beyond stroke"] == 0 < shares[1]["beyond stroke"]
