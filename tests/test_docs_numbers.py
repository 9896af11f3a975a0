"""Numbers quoted in the prose of README.md and docs/*.md agree with the runs they describe, to their printed digits.

The studies' own pages are generated (``./run study``); the figures quoted by hand elsewhere are
checked here: against the control study's data (docs/control-study.json, which the generated
pages are rendered from) or by running the scenario the text describes.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from pus6 import Mechanism
from pus6.hardware import SensingParameters
from pus6.inputs.gait_measured import CP_CHANGES
from pus6.results.run_folder import run_metrics
from pus6.scenario import Scenario, load_scenario
from pus6.sim.recording import SimulationResult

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


GaitRun = tuple[Scenario, SimulationResult]


def gait_run(name: str | Path, change: Callable[[dict], None] | None = None, duration: float | None = None) -> GaitRun:
    """The built-in scenario (or scenario file) ``name``, its TOML data changed in place by ``change``, with
    ``duration`` (s), and its run."""
    scenario = load_scenario(name)
    if change is not None:
        data = copy.deepcopy(scenario.data)
        change(data)
        scenario = Scenario(data, scenario.source, scenario.base_dir, scenario.text)
    scenario = scenario.with_overrides(duration=duration)
    return scenario, scenario.run()


def metrics(run: GaitRun, seconds: float | None = None) -> dict:
    """The ``metrics.json`` of ``run``, of its first ``seconds`` (s) only when given.

    The first samples of a run are those of a shorter run of the same scenario (the loop never
    looks ahead; the trajectory's ramp counts strides, not the duration).
    """
    scenario, result = run
    if seconds is not None:
        n = round(seconds / result.step) + 1
        result = dataclasses.replace(result, time=result.time[:n],
                                     signals={key: value[:n] for key, value in result.signals.items()})
    return run_metrics(scenario, result)


def ideal_sensing(data: dict) -> None:
    """``[sensing] ideal = true`` instead of the scenario's encoders."""
    data["sensing"] = {"ideal": True}


def errors(run: dict) -> tuple[list[str], list[str]]:
    """A run's largest error per axis as the docs print them: positions in mm (2 decimals), angles in ° (3)."""
    per_axis = run["max_abs_error_per_axis"]
    return [f"{1e3 * value:.2f}" for value in per_axis[:3]], [f"{np.degrees(value):.3f}" for value in per_axis[3:]]


def signed(value: float, digits: int) -> str:
    """``value`` with ``digits`` decimals and the docs' minus sign (U+2212)."""
    return f"{value:.{digits}f}".replace("-", "\u2212")


@pytest.fixture(scope="module")
def gait_td_7y() -> GaitRun:
    """The whole 30-s run of the built-in gait-td-7y (the Python loop: about half a minute)."""
    return gait_run("gait-td-7y")


@pytest.fixture(scope="module")
def gait_td_7y_ideal_sensing() -> GaitRun:
    """gait-td-7y's 30 s with exact state feedback instead of its encoders (drives kept)."""
    return gait_run("gait-td-7y", ideal_sensing)


@pytest.fixture(scope="module")
def gait_cp_7y() -> GaitRun:
    """The whole 30-s run of the built-in gait-cp-7y."""
    return gait_run("gait-cp-7y")


@pytest.fixture(scope="module")
def gait_fast_12y() -> GaitRun:
    """The whole 30-s run of the built-in gait-fast-12y."""
    return gait_run("gait-fast-12y")


@pytest.fixture(scope="module")
def gait_harmonic() -> tuple[GaitRun, GaitRun]:
    """The whole 30-s runs of examples/gait-harmonic-td-7y.toml and gait-harmonic-cp-7y.toml."""
    return tuple(gait_run(ROOT / "examples" / f"gait-harmonic-{name}-7y.toml") for name in ("td", "cp"))


def test_the_gait_td_7y_errors_and_force_quoted_are_those_of_its_run(gait_td_7y):
    run = metrics(gait_td_7y)
    position, angle = errors(run)
    force = run["max_abs_force_N"]
    assert (f"the largest errors are {', '.join(position)} mm and {'°, '.join(angle)}° (max force {force:.1f} N)"
            in prose("docs/sensing.md"))
    scenarios = prose("docs/gait-scenarios.md")
    assert f"| max error lateral / vertical / anteroposterior (mm) | {' / '.join(position)} |" in scenarios
    assert f"| max error tilt / rotation / obliquity (°) | {' / '.join(angle)} |" in scenarios
    assert f"| max commanded force (N) | {force:.0f} |" in scenarios


ANGLES = ("tilt", "rotation", "obliquity")


def test_the_measured_table_of_the_gait_scenarios_is_that_of_their_runs(gait_td_7y, gait_cp_7y, gait_fast_12y):
    runs = [metrics(run) for run in (gait_td_7y, gait_cp_7y, gait_fast_12y)]
    slider = [run[1].signals["d"] for run in (gait_td_7y, gait_cp_7y, gait_fast_12y)]
    cells = {
        "max error lateral / vertical / anteroposterior (mm)": [" / ".join(errors(m)[0]) for m in runs],
        "max error tilt / rotation / obliquity (°)": [" / ".join(errors(m)[1]) for m in runs],
        "phase lag tilt / rotation / obliquity (% of the cycle; negative: leads)":
            [" / ".join(signed(m[f"phase_lag_{a}_percent"], 2) for a in ANGLES) for m in runs],
        "max commanded force (N)": [f"{m['max_abs_force_N']:.0f}" for m in runs],
        "max slider speed (m/s)": [f"{m['max_slider_speed_m_s']:.2f}" for m in runs],
        "slider positions (m)": [f"{d.min():.3f} … {d.max():.3f}" for d in slider],
        "friction force rms (N); friction energy over 30 s (J)":
            [f"{m['friction_force_rms_N']:.1f}; {m['friction_energy_J']:.0f}" for m in runs],
    }
    scenarios = prose("docs/gait-scenarios.md")
    for row, values in cells.items():
        assert f"| {row} | {' | '.join(values)} |" in scenarios, (row, values)
    assert "| drive saturation, speed limiter | none | none | none |" in scenarios
    assert all(m["drive_saturated_fraction"] == 0 and m["speed_limited_fraction"] == 0 for m in runs)
    after = []  # the largest errors after the two ramp strides
    for (_, result), m in zip((gait_td_7y, gait_cp_7y, gait_fast_12y), runs, strict=True):
        steady = result.time >= m["gait_cycles_start_s"]
        after.append({"max_abs_error_per_axis": np.abs(result.signals["x"] - result.signals["x_d"])[steady].max(axis=0)})
    for unit, axes in (("mm", 0), ("°", 1)):
        row = f"| the same after the two ramp strides ({unit}) | {' | '.join(' / '.join(errors(m)[axes]) for m in after)} |"
        assert row in scenarios, row
    # "except the obliquity of td-7y and cp-7y, ... every other maximum is within one unit of its last digit"
    units = np.array([1e-5] * 3 + [np.radians(1e-3)] * 3)
    excess = [(np.asarray(m["max_abs_error_per_axis"]) - a["max_abs_error_per_axis"]) / units for m, a in zip(runs, after, strict=True)]
    assert [(run, axis) for run in range(3) for axis in range(6) if excess[run][axis] > 1] == [(0, 5), (2, 1)]
    assert ("except the obliquity of td-7y and the vertical error of fast-12y, whose largest errors fall in the "
            "ramp") in scenarios

def test_the_gait_scenarios_against_the_targets_are_quoted_from_their_runs(gait_td_7y, gait_cp_7y, gait_fast_12y):
    td, cp, fast = (metrics(run) for run in (gait_td_7y, gait_cp_7y, gait_fast_12y))
    scenarios = prose("docs/gait-scenarios.md")
    assert all(max(m["max_abs_error_per_axis"][:3]) < 1e-3 for m in (td, cp, fast))  # "within 1 mm"
    assert [m for m in (td, fast) if np.degrees(max(m["max_abs_error_per_axis"][3:])) >= 0.2] == []
    assert np.degrees(max(cp["max_abs_error_per_axis"][4:])) < 0.2
    assert all(m["drive_saturated_fraction"] == 0 for m in (td, cp, fast))  # "no saturation"
    lags = {id(m): max(abs(m[f"phase_lag_{a}_percent"]) for a in ANGLES) for m in (td, cp, fast)}
    assert max(lags.values()) <= 1  # "within the 1 % target on all three"
    # the PASS / MISS lines: the worst axis of each kind and the worst phase error
    def worst(m: dict) -> tuple[str, str]:
        return f"{1e3 * max(m['max_abs_error_per_axis'][:3]):.2f}", f"{np.degrees(max(m['max_abs_error_per_axis'][3:])):.3f}"
    (mm, deg), axes = worst(td), np.asarray(td["max_abs_error_per_axis"])
    assert axes[:3].argmax() == 1 and axes[3:].argmax() == 0 and lags[id(td)] == abs(td["phase_lag_tilt_percent"])
    assert (f"PASS: `gait-td-7y` tracks within {mm} mm (vertical) and {deg}° (tilt) (targets 1 mm and 0.2°); its "
            f"worst phase error is {lags[id(td)]:.2f} % of the cycle (tilt; target 1 %); no drive saturates.") in scenarios
    mm, deg = worst(fast)
    assert f"PASS: `gait-fast-12y` within {mm} mm and {deg}°, phase {lags[id(fast)]:.2f} %, no saturation." in scenarios
    mm, _ = worst(cp)
    tilt = np.degrees(cp["max_abs_error_per_axis"][3])
    assert tilt > 0.2 and tilt == np.degrees(max(cp["max_abs_error_per_axis"][3:]))
    assert (f"MISS: `gait-cp-7y` meets 1 mm ({mm} mm), the phase ({lags[id(cp)]:.2f} %) and no saturation, but its "
            f"tilt error is {tilt:.3f}° > 0.2°.") in scenarios
    tilt = sorted(-m["phase_lag_tilt_percent"] for m in (td, cp, fast))
    assert min(-m["phase_lag_tilt_percent"] for m in (td, cp, fast)) > 0  # every tilt leads
    assert f"leads by {tilt[0]:.2f}–{tilt[-1]:.2f} % of the cycle" in scenarios
    assert "within the 1 % target on all three, but td-7y only just" in scenarios and tilt[-1] == -td["phase_lag_tilt_percent"]
    assert [m["gait_cycles"] for m in (td, cp, fast)] == [29, 23, 29]
    assert "over the 29 whole strides after the ramp, 23 for cp-7y with its longer strides" in scenarios
    others = max(abs(m[f"phase_lag_{a}_percent"]) for m in (td, cp, fast) for a in ANGLES[1:])
    assert f"Rotation and obliquity stay within {others:.2f} %" in scenarios
    _, result = gait_td_7y
    start = td["gait_cycles_start_s"]
    tilt_d = np.degrees(result.signals["x_d"][result.time >= start, 3])
    assert f"moves by only ±{(tilt_d.max() - tilt_d.min()) / 2:.2f}° at twice the stride frequency" in scenarios


def test_the_one_harmonic_examples_are_quoted_from_their_runs(gait_td_7y, gait_harmonic):
    harmonic_td, harmonic_cp = (metrics(run) for run in gait_harmonic)
    measured = metrics(gait_td_7y)
    scenarios = prose("docs/gait-scenarios.md")
    (p, a), (q, b) = errors(harmonic_td), errors(measured)
    assert (f"the one-harmonic `gait-td-7y` tracks within {' / '.join(p)} mm and {' / '.join(a)}° "
            f"(max force {harmonic_td['max_abs_force_N']:.0f} N), against {' / '.join(q)} mm and {' / '.join(b)}° "
            f"({measured['max_abs_force_N']:.0f} N) with the measured cycle") in scenarios
    assert harmonic_td["within_tolerance"] and not harmonic_cp["within_tolerance"]
    assert harmonic_cp["tolerance_exceeded"] == [f"alpha {np.degrees(harmonic_cp['max_abs_error_per_axis'][3]):.3f} deg"]
    assert (f"The harmonic CP preset misses the tilt tolerance too "
            f"({np.degrees(harmonic_cp['max_abs_error_per_axis'][3]):.3f}°)") in scenarios


def test_the_verdicts_of_the_gait_scenarios_are_quoted_from_their_runs(gait_td_7y, gait_cp_7y, gait_fast_12y):
    td, cp, fast = (metrics(run) for run in (gait_td_7y, gait_cp_7y, gait_fast_12y))
    assert td["within_tolerance"] and fast["within_tolerance"] and not cp["within_tolerance"]
    exceeded = ", ".join(f'"{axis}"' for axis in cp["tolerance_exceeded"])
    assert f"tilt (`tolerance_exceeded`: `[{exceeded}]`) and `pus6 run gait-cp-7y` exits with 3" in prose(
        "docs/gait-scenarios.md")


def no_coulomb(data: dict) -> None:
    """The drives without Coulomb friction."""
    data["actuation"]["coulomb_friction"] = 0.0


def no_friction(data: dict) -> None:
    """The drives without friction."""
    no_coulomb(data)
    data["actuation"]["viscous_friction"] = 0.0


def ideal_drives(data: dict) -> None:
    """No ``[actuation]``: the commanded forces act at once."""
    del data["actuation"]


def no_current_loop_lag(data: dict) -> None:
    """The drives without their current-loop lag."""
    del data["actuation"]["current_loop_bandwidth"]


def ideal_sensing_and_drives(data: dict) -> None:
    """Exact state feedback and no ``[actuation]``."""
    ideal_sensing(data)
    ideal_drives(data)


def payload_known(data: dict) -> None:
    """The controller's model holds the whole payload."""
    data["payload"]["known_fraction"] = 1.0


#: The variants of docs/gait-scenarios.md's table "What the errors come from" (None: as built).
VARIANTS: dict[str, Callable[[dict], None] | None] = {
    "as built": None,
    "no Coulomb friction (viscous kept)": no_coulomb,
    "no friction at all": no_friction,
    "ideal drives (no `[actuation]`)": ideal_drives,
    "no current-loop lag": no_current_loop_lag,
    "ideal sensing (drives kept)": ideal_sensing,
    "ideal sensing and ideal drives": ideal_sensing_and_drives,
    "payload known to the controller": payload_known,
}


def test_what_the_gait_errors_come_from_is_quoted_from_the_runs(gait_td_7y, gait_td_7y_ideal_sensing, gait_cp_7y):
    first = 6.0  # s: the table's runs
    given = {("as built", "gait-td-7y"): gait_td_7y, ("ideal sensing (drives kept)", "gait-td-7y"): gait_td_7y_ideal_sensing,
             ("as built", "gait-cp-7y"): gait_cp_7y}
    runs = {(variant, name): metrics(given[variant, name], first) if (variant, name) in given
            else metrics(gait_run(name, change, first))
            for variant, change in VARIANTS.items() for name in ("gait-td-7y", "gait-cp-7y")}
    scenarios = prose("docs/gait-scenarios.md")
    for variant in VARIANTS:
        (position, angle), (_, cp_angle) = errors(runs[variant, "gait-td-7y"]), errors(runs[variant, "gait-cp-7y"])
        phase = signed(runs[variant, "gait-td-7y"]["phase_lag_tilt_percent"], 2)
        row = f"| {variant} | {' / '.join(position)} | {' / '.join(angle)} | {phase} | {' / '.join(cp_angle)} |"
        assert row in scenarios, row
    td = {variant: runs[variant, "gait-td-7y"]["max_abs_error_per_axis"] for variant in VARIANTS}
    built, frictionless, viscous = td["as built"], td["no friction at all"], td["no Coulomb friction (viscous kept)"]
    assert min(VARIANTS, key=lambda v: td[v][3]) == "ideal sensing and ideal drives"
    assert round(built[3] / frictionless[3]) == 6  # "the tilt error grows sixfold"
    assert f"the vertical error by {100 * (built[1] / frictionless[1] - 1):.0f} %" in scenarios
    assert viscous[1] < frictionless[1] and viscous[3] > frictionless[3]  # "lowers the vertical error and raises the tilt's"
    assert abs(td["no current-loop lag"][3] - built[3]) < 0.01 * built[3]  # "the 500-Hz lag ... no part"
    assert abs(td["payload known to the controller"][3] - built[3]) < 0.05 * built[3]  # "nor, much, the unknown 20 %"
    vertical = {variant: errors(runs[variant, "gait-td-7y"])[0][1] for variant in VARIANTS}
    assert f"({vertical['ideal sensing and ideal drives']} mm vertical)" in scenarios
    assert f"({vertical['ideal sensing (drives kept)']} against {vertical['as built']} mm)" in scenarios
    # the cause of the CP tilt miss: the Coulomb friction; neither the encoders nor the unknown payload
    cp = {variant: np.degrees(runs[variant, "gait-cp-7y"]["max_abs_error_per_axis"][3]) for variant in VARIANTS}
    assert cp["as built"] > 0.2 > cp["no Coulomb friction (viscous kept)"]
    assert cp["ideal sensing (drives kept)"] > 0.2 and cp["payload known to the controller"] > 0.2
    assert (f"(without it {cp['no Coulomb friction (viscous kept)']:.3f}° in the first 6 s, table above)" in scenarios
            and f"Neither the encoders (ideal sensing: {cp['ideal sensing (drives kept)']:.3f}°) nor the unknown payload "
                f"(known: {cp['payload known to the controller']:.3f}°) is the cause." in scenarios)


@pytest.mark.parametrize(("changes", "quoted"), [
    ({"tilt_mean": "td"}, "with the typically developing mean tilt instead of 20° the tilt error is {:.3f}°"),
    ({"tilt": 1.0}, "with the typically developing tilt range instead of twice it {:.3f}°"),
    ({"tilt_mean": "td", "tilt": 1.0}, "with both {:.3f}° (first 6 s, the other CP changes kept)"),
])
def test_the_cp_changes_that_enlarge_its_tilt_error_are_quoted_from_their_runs(monkeypatch, changes, quoted):
    td_mean = np.degrees(load_scenario("gait-td-7y").trajectory().mean[3])  # the typically developing mean tilt
    for key, value in changes.items():
        monkeypatch.setitem(CP_CHANGES, key, td_mean if value == "td" else value)
    tilt = np.degrees(metrics(gait_run("gait-cp-7y", duration=6.0))["max_abs_error_per_axis"][3])
    monkeypatch.undo()
    as_built = np.degrees(metrics(gait_run("gait-cp-7y", duration=6.0))["max_abs_error_per_axis"][3])
    assert 0.2 < tilt < as_built  # each change enlarges the error; even without both it stays above 0.2 deg
    assert quoted.format(tilt) in prose("docs/gait-scenarios.md")


def test_gait_td_7y_with_ideal_sensing_is_quoted_from_its_run(gait_td_7y, gait_td_7y_ideal_sensing):
    ideal, encoders = metrics(gait_td_7y_ideal_sensing), metrics(gait_td_7y)
    position, angle = errors(ideal)
    assert (f"with `[sensing] ideal = true` instead {', '.join(position)} mm and {'°, '.join(angle)}° "
            f"({ideal['max_abs_force_N']:.1f} N)") in prose("docs/sensing.md")
    # "the encoders change each axis by less than a factor of two either way (the vertical error is even smaller
    # with them)"; "the largest (tilt) error"
    for a, b in zip(ideal["max_abs_error_per_axis"], encoders["max_abs_error_per_axis"], strict=True):
        assert max(a, b) < 2 * min(a, b)
    assert encoders["max_abs_error_per_axis"][1] < ideal["max_abs_error_per_axis"][1]
    assert np.argmax(np.degrees(encoders["max_abs_error_per_axis"][3:])) == 0


def test_the_baselines_quoted_in_the_readme_are_the_control_studys():
    baselines = [study_run(case, controller, mode, step) for case in ("paper-case1", "paper-case2")
                 for controller in ("nftsm", "computed-torque", "smc")
                 for mode, step in (("continuous", 1e-3), ("sampled", 1e-3), ("sampled", 1e-2))]
    position = [1e3 * m["max_abs_position_error_m"] for m in baselines]
    angle = [1e3 * m["max_abs_angle_error_rad"] for m in baselines]
    assert (f"the baselines without a disturbance estimate track at {min(position):.1f}–{max(position):.1f} mm "
            f"and {min(angle):.0f}–{max(angle):.0f} mrad") in prose("README.md")


def test_the_sensing_closed_forms_quoted_are_those_of_the_model():
    sensing = prose("docs/sensing.md")
    h, res = 1e-3, 1e-6
    mech = Mechanism.paper()
    bound = res / 2 * np.abs(np.linalg.inv(mech.jacobian(np.asarray(mech.params.home_pose)))).sum(axis=1)
    assert (f"At the home pose with 1-µm counts: {', '.join(f'{1e6 * b:.1f}' for b in bound[:3])} µm on `px, py, pz` "
            f"and {', '.join(f'{1e6 * b:.1f}' for b in bound[3:])} µrad "
            f"({', '.join(f'{1e3 * np.degrees(b):.1f}' for b in bound[3:])} mdeg)") in sensing
    assert f"≤ {1e6 * bound[:3].max():.1f} µm, ≤ {1e3 * np.degrees(bound[3:].max()):.1f} mdeg" in sensing
    assert f"(quantisation ≈ {1e6 * res / np.sqrt(12):.2f} µm rms)" in sensing  # the rms of a uniform rounding error
    default = SensingParameters.realistic()
    g = default.filter_gain(h)
    assert f"(h = 1 ms, 200 Hz, `g` = {g:.3f})" in sensing
    lags = {(f, n): SensingParameters.realistic(delay_samples=n).rate_phase_lag(f, h) for f in (1.0, 2.0) for n in (0, 1)}
    for f, label, period in ((1.0, "1 Hz (stride)", " of its period"), (2.0, "2 Hz (step)", "")):
        rate0, rate1, pose = lags[f, 0], lags[f, 1], default.pose_phase_lag(f, h)
        assert (f"| {label} | {np.degrees(rate0):.2f}° = {100 * rate0 / (2 * np.pi):.2f} %{period} "
                f"| {np.degrees(rate1):.2f}° = {100 * rate1 / (2 * np.pi):.2f} % ({1e3 * rate1 / (2 * np.pi * f):.1f} ms) "
                f"| {np.degrees(pose):.2f}° = {100 * pose / (2 * np.pi):.1f} % ({1e3 * pose / (2 * np.pi * f):.0f} ms) |") in sensing
    # the cutoff table's closed-form columns: g, the white-noise gain (g/h) sqrt(2/(2 - g)) times res/sqrt(12), the lag at 1 Hz
    noise_gain = g / h * np.sqrt(2 / (2 - g))
    assert f"the white-noise gain of the estimator, {noise_gain:.0f} /s at 200 Hz" in sensing
    for cutoff in (50, 100, 200, 400, 1000):
        chosen = SensingParameters.realistic(cutoff=float(cutoff))
        gain = chosen.filter_gain(h)
        noise = 1e3 * gain / h * np.sqrt(2 / (2 - gain)) * res / np.sqrt(12)
        lag = 100 * chosen.rate_phase_lag(1.0, h) / (2 * np.pi)
        name = f"**{cutoff} Hz**" if cutoff == 200 else f"{cutoff} Hz"
        assert f"| {name} | {gain:.2f} | {noise:.2f} mm/s | {lag:.2f} % |" in sensing, cutoff
