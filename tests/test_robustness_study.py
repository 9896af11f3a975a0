"""The robustness study (studies/robustness_study.py, studies/robustness/*.toml): its sweep files
are valid sweeps whose every point is a valid scenario covering the grid issue 11 asks for, and
the script's reductions of the table rows. No simulation runs here."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pytest
import tomllib

from pus6.scenario import Scenario
from pus6.sweeps.points import expand, resolved_points
from pus6.sweeps.runner import Engine
from pus6.sweeps.spec import SCENARIO_AXIS, load_sweep

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "studies"))
import robustness_reduce as reduce  # noqa: E402
import robustness_render as render  # noqa: E402
import robustness_study as study  # noqa: E402

BASELINES = {"nftsm", "computed-torque", "smc"}
PAPER = {"paper-case1", "paper-case2"}
GAIT = {"gait-td-7y", "gait-cp-7y", "gait-fast-12y"}


def _resolved(name: str) -> list[tuple[dict, Scenario]]:
    """Every point of a study sweep with its resolved scenario (read back from its TOML), as
    the sweep engine resolves them."""
    spec = load_sweep(study.SWEEPS_DIR / f"{name}.toml")
    resolved = list(resolved_points(spec, Engine().name))
    assert len(resolved) == len(expand(spec))
    for point in resolved:
        assert point.error == "", f"{name} point {point.point.index}: {point.error}"
    return [(p.point.values, Scenario.from_text(p.scenario_toml, source=f"{name} {p.point.index}")) for p in resolved]


@pytest.fixture(scope="module")
def points() -> dict[str, list[tuple[dict, Scenario]]]:
    return {name: _resolved(name) for name in study.SWEEPS}


def test_the_study_runs_every_sweep_file_of_its_folder():
    files = {path.stem for path in study.SWEEPS_DIR.glob("*.toml")}
    assert files == set(study.SWEEPS)
    specs = study.sweep_specs()
    assert list(specs) == list(study.SWEEPS)
    assert all(spec.name == name for name, spec in specs.items())


def test_every_point_is_a_valid_scenario_with_the_proposed_controller_and_the_baselines(points):
    for name, entries in points.items():
        kinds = {scenario.controller_kind for _, scenario in entries}
        assert reduce.PROPOSED in kinds and BASELINES <= kinds, name
        default = load_sweep(study.SWEEPS_DIR / f"{name}.toml").scenario
        bases = {values.get(SCENARIO_AXIS, default) for values, _ in entries}
        assert bases <= (PAPER if name.startswith("paper-") else GAIT), name
    # The paper's continuous design only where it adds information: the h axis of the paper cases.
    with_ade = {name for name, entries in points.items() if any(s.controller_kind == "ade-nftsm" for _, s in entries)}
    assert with_ade == {"paper-step"}


def test_both_paper_cases_and_all_gait_presets_are_covered(points):
    covered = {s.name for entries in points.values() for _, s in entries}
    assert PAPER | GAIT <= covered
    for _, scenario in points["paper-model-error"]:
        # case 2's force step acts for 5 s < t < 6 s: its runs must outlast it
        assert scenario.duration == (8.0 if scenario.name == "paper-case2" else 5.0)


@pytest.mark.parametrize("name", ["paper-model-error", "gait-model-error"])
def test_model_error_varies_one_term_at_a_time_over_plus_minus_30_percent(points, name):
    seen = {"eps_M": set(), "eps_C": set(), "eps_G": set()}
    for _, scenario in points[name]:
        error = scenario.plant().model_error
        terms = {key: getattr(error, key) for key in seen}
        assert sum(value != 0 for value in terms.values()) <= 1, terms
        for key, value in terms.items():
            if value != 0:
                seen[key].add(round(value, 6))
    for key, values in seen.items():
        assert {-0.3, 0.3} <= values, (key, values)


@pytest.mark.parametrize("name", ["paper-payload", "gait-payload", "paper-payload-step"])
def test_the_payload_is_unknown_to_the_controller_and_spans_0_to_45_kg(points, name):
    masses = set()
    for _, scenario in points[name]:
        assert scenario.model().params.payload_mass == 0.0
        masses.add(scenario.plant().params.payload_mass)
    assert min(masses) == 0.0 and max(masses) == 45.0


@pytest.mark.parametrize("name", ["paper-step", "gait-step", "paper-payload-step"])
def test_the_sampling_period_spans_its_range(points, name):
    steps = {scenario.step for _, scenario in points[name]}
    assert max(steps) == 0.02
    assert min(steps) <= {"paper-step": 0.0005, "paper-payload-step": 0.001, "gait-step": 0.0005}[name]
    for _, scenario in points[name]:
        samples = scenario.duration / scenario.step
        assert abs(samples - round(samples)) < 1e-9  # whole samples in every run


@pytest.mark.parametrize("name", ["paper-noise", "gait-noise"])
def test_noise_sweeps_use_noisy_encoders_with_distinct_seeds(points, name):
    seeds = {}
    for values, scenario in points[name]:
        sensing = scenario.sensing
        assert not sensing.ideal and sensing.noise_std > 0 and sensing.resolution > 0
        seeds.setdefault((scenario.name, scenario.controller_kind), set()).add(sensing.seed)
    assert len({len(s) for s in seeds.values()}) == 1 and min(len(s) for s in seeds.values()) >= 2


def test_other_sweeps_of_the_paper_cases_keep_exact_feedback(points):
    for name in ("paper-model-error", "paper-payload", "paper-step", "paper-payload-step"):
        assert all(scenario.sensing.ideal for _, scenario in points[name]), name


# ---------------------------------------------------------------------------------- reductions
def test_perturbation_labels():
    axes = ["model_error.eps_M", "model_error.eps_C", "model_error.eps_G"]
    row = {"model_error.eps_M": 0.0, "model_error.eps_C": -0.3, "model_error.eps_G": 0.0}
    assert reduce.perturbation(row, axes) == "C -30 %"
    assert reduce.perturbation(dict.fromkeys(axes, 0.0), axes) == "nominal"
    assert reduce.perturbation({"payload.mass": 22.5, "simulation.step": 0.0005},
                              ["payload.mass", "simulation.step"]) == "22.5 kg / 0.5 ms"
    assert reduce.perturbation({"sensing.seed": 3}, ["sensing.seed"]) == "seed 3"


def test_failure_kind_and_stop_time_read_the_stop_reason():
    reason = "pose error 0.101 on axis 5 exceeded the divergence limit 0.1 at t = 1.234 s"  # pus6.sim.simulation
    assert reduce.stop_time(reason) == pytest.approx(1.234)
    assert reduce.failure_kind(reason) == "diverged in β"
    assert reduce.failure_kind("the slider 3 left its stroke at t = 2 s") == "slider out of stroke"
    assert reduce.stop_time("no time here") is None
    assert reduce.failure_kind("") == "not stable"


def _row(controller: str, mass: float, status: str = "ok", position: float | None = 1e-3, **extra) -> dict:
    return {"scenario": "paper-case1", "controller.kind": controller, "payload.mass": mass, "status": status,
            "stop_reason": extra.pop("reason", ""), "max_abs_position_error_m": position,
            "max_abs_angle_error_rad": None if position is None else math.radians(0.1),
            "point_hash": extra.pop("h", ""),
            **extra}


def test_grid_findings_and_wins_from_rows():
    spec = load_sweep(study.SWEEPS_DIR / "paper-payload.toml")
    rows = [_row("digital-ade-nftsm", 0.0, position=1e-5), _row("nftsm", 0.0, position=2e-3),
            _row("digital-ade-nftsm", 45.0, "unstable", None,
                 reason="pose error 0.1 on axis 2 exceeded the divergence limit 0.1 at t = 0.5 s"),
            _row("nftsm", 45.0, position=4e-3)]
    table, controllers, labels = reduce.grid(spec, rows)
    assert controllers == ["digital-ade-nftsm", "nftsm"] and labels == ["0 kg", "45 kg"]
    cell = table["paper-case1"]["nftsm"]["45 kg"]
    assert cell["position_mm"] == pytest.approx(4.0) and cell["angle_deg"] == pytest.approx(0.1)
    assert reduce.stable_values(table["paper-case1"]["digital-ade-nftsm"]) == ["0 kg"]
    assert reduce.worst(table["paper-case1"]["nftsm"], "position_mm") == pytest.approx(4.0)
    # nftsm is the only stable controller at 45 kg, the digital law the better one at 0 kg
    assert reduce.wins(table) == {"digital-ade-nftsm": (1, 2), "nftsm": (1, 2)}
    text = "\n".join(render.findings(table, controllers, labels))
    assert "digital-ade-nftsm stable at 1/2 (stops at 45 kg: diverged in py)" in text
    assert ", 200× the digital ADE-NFTSM's position error" in text
    assert render.ratio_text(7.23, 131.4) == "7.2–131" and render.ratio_text(8.31, 8.29) == "8.3"
    lines = render.markdown_table(table, controllers, labels)
    assert "| 45 kg | ✗ unstable: diverged in py at 0.5 s | 4 / 0.1 |" in lines


def test_current_rows_keep_only_the_points_of_the_file_as_it_is(tmp_path):
    spec = load_sweep(study.SWEEPS_DIR / "paper-payload.toml")
    resolved = list(resolved_points(spec, Engine().name))
    rows = [_row("smc", 0.0, h=resolved[3].point_hash, point=99), _row("smc", 7.5, h="0123456789abcdef", point=1),
            _row("smc", 0.0, h=resolved[1].point_hash, point=98)]
    kept = reduce.current_rows(spec, rows)
    assert [row["point"] for row in kept] == [1, 3]  # renumbered by the file, the stale point dropped
    assert study.missing_points(spec, tmp_path / "absent") == len(resolved)


def test_csv_has_one_row_per_run(tmp_path):
    spec = load_sweep(study.SWEEPS_DIR / "paper-payload.toml")
    rows = [_row("smc", 0.0), _row("smc", 15.0, "unstable", None, reason="stopped at t = 2 s: singular pose")]
    count = render.write_csv(tmp_path / "r.csv", {"paper-payload": (spec, rows)})
    text = (tmp_path / "r.csv").read_text().splitlines()
    assert count == 2 and len(text) == 3
    assert text[2].startswith("paper-payload,paper-case1,smc,15 kg,unstable,–,–")


def test_sweep_files_are_plain_toml_with_a_run_comment():
    for path in study.SWEEPS_DIR.glob("*.toml"):
        data = tomllib.loads(path.read_text())
        assert data["name"] == path.stem
        assert path.read_text().startswith("# Robustness study")


def test_boundary_is_the_last_value_of_the_stable_run_from_the_start():
    assert reduce.boundary([45.0, 0.0, 15.0, 30.0], [False, True, True, False]) == (15.0, 30.0)
    assert reduce.boundary([0.0, 15.0], [True, True]) == (15.0, None)
    assert reduce.boundary([0.0, 15.0], [False, True]) == (None, 0.0)


def test_boundary_and_count_tables():
    spec = load_sweep(study.SWEEPS_DIR / "paper-payload.toml")
    rows = [_row("smc", 0.0), _row("smc", 15.0), _row("smc", 30.0, "unstable", None),
            _row("nftsm", 0.0, "unstable", None),
            _row("nftsm", 45.0, "invalid", None)]
    lines = render.boundary_table(spec, rows, "payload.mass", "kg", 1.0)
    assert lines[2] == "| smc | 15 (stops at 30) |" and lines[3] == "| nftsm | none (stops at 0) |"
    counts = render.stable_counts({"paper-payload": (spec, rows)})
    assert counts[2:] == ["| smc | 2/3 |", "| nftsm | 0/1 |"]  # the invalid point is no run


def test_digital_not_best_lists_the_points_a_baseline_wins():
    spec = load_sweep(study.SWEEPS_DIR / "paper-payload.toml")
    rows = [_row("digital-ade-nftsm", 0.0, position=1e-5), _row("nftsm", 0.0, position=2e-3),
            _row("digital-ade-nftsm", 15.0, position=3e-3), _row("nftsm", 15.0, position=2e-3),
            _row("digital-ade-nftsm", 45.0, "unstable", None, reason="pose error 0.1 on axis 4 exceeded the "
                 "divergence limit 0.1 at t = 1 s"), _row("nftsm", 45.0, position=4e-3)]
    lines = render.digital_not_best({"paper-payload": (spec, rows)})
    assert lines == [
        "- paper-payload, paper-case1, 15 kg: nftsm 2 mm / 0.1 deg against digital-ade-nftsm 3 mm / 0.1 deg",
        "- paper-payload, paper-case1, 45 kg: digital-ade-nftsm stopped (diverged in α) while nftsm ran "
        "(nftsm: 4 mm / 0.1 deg)",
    ]
    assert "nowhere" in render.digital_not_best({"paper-payload": (spec, rows[:2])})[0]


def test_ratio_range_and_bound_text():
    spec = load_sweep(study.SWEEPS_DIR / "paper-payload.toml")
    rows = [_row("digital-ade-nftsm", 0.0, position=1e-3), _row("nftsm", 0.0, position=5e-3),
            _row("digital-ade-nftsm", 15.0, position=2e-3), _row("nftsm", 15.0, position=3e-2),
            _row("digital-ade-nftsm", 30.0, "unstable", None), _row("nftsm", 30.0, position=1e-2)]
    reduced = {"paper-payload": (spec, rows)}
    assert render.ratio_range(reduced, "paper-payload", ["nftsm"]) == "5–15"  # 30 kg: the digital law stopped
    assert render.bound_text(reduced, "paper-payload", "paper-case1", "digital-ade-nftsm", "payload.mass", "kg") \
        == "up to 15 kg (stops at 30 kg)"
    assert render.bound_text(reduced, "paper-payload", "paper-case1", "nftsm", "payload.mass", "kg") \
        == "over the whole range (to 30 kg)"
    rows[3]["status"] = "unstable"  # nftsm at 15 kg
    assert render.bound_text(reduced, "paper-payload", "paper-case1", "nftsm", "payload.mass", "kg") \
        == "only at 0 kg (stops at 15 kg)"
    assert reduce.cell_of(reduced, "paper-payload", "paper-case1", "nftsm", "30 kg")["position_mm"] == pytest.approx(10)
    assert reduce.span(reduced, ["paper-payload"], "paper-case1", ["nftsm"]) == pytest.approx((5.0, 10.0))
