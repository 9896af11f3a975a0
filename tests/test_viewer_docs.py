"""Numbers quoted in docs/viewer.md agree with the viewer and with the run they describe, to their printed digits.

The screenshot's caption and the default exaggeration rule quote paper case 2 for 7 s at 1 ms
(the compiled loop: a fraction of a second), measured with the viewer's own functions; the rest
of the page quotes the viewer's constants (``viewer/``), the meshes it draws by default
(``meshes/``) and the browser tests (tests/test_viewer_browser.py). The timing table and the
browser tests' duration are benchmark timings: they name their script and date, nothing here
times anything.
"""

from __future__ import annotations

import argparse
import inspect
import math
import re
from pathlib import Path

import numpy as np
import pytest
import test_viewer_browser as browser_tests

from pus6 import Mechanism, MechanismParameters
from pus6.scenario import Scenario, load_scenario
from viewer import video
from viewer.bodies import BODIES
from viewer.cli import EXIT_USAGE, add_view_arguments
from viewer.decimate import envelope, evenly_spaced
from viewer.events import peak_error_time
from viewer.export import frame_times
from viewer.manifest import DEFAULT_MANIFEST, UNITS, load_meshes, read_manifest
from viewer.meshgen import RAIL_BEYOND_STROKE, UNBOUNDED_RAIL_LENGTH, default_rail_length
from viewer.overlay import (
    ARROW_MIN_LENGTH,
    EXAGGERATED_ANGLE,
    EXAGGERATED_LENGTH,
    EXAGGERATIONS,
    ErrorScale,
    format_angle,
    format_length,
)
from viewer.panels import CAMERA_PRESETS, FULL_RESOLUTION_POINTS, PLOT_BUCKETS, WINDOWS
from viewer.player import FRAME_RATE, SPEEDS
from viewer.recording import Recording, Run
from viewer.scene import ARROW_ORIGIN, RAIL_MARGIN
from viewer.session import CURSOR_PERIOD, OVERVIEW_PERIOD, TRAIL_POINTS

ROOT = Path(__file__).resolve().parent.parent
PAGE = " ".join((ROOT / "docs" / "viewer.md").read_text(encoding="utf-8").split())
#: The step (s) of the runs the page quotes.
STEP = 1e-3
_SUPERSCRIPTS = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
NUMBERS = ("zero", "one", "two", "three", "four", "five", "six")


def synthetic_run(duration: float) -> Run:
    """A run of ``duration`` s at :data:`STEP` holding the home pose (for counts of samples and frames)."""
    time = np.arange(round(duration / STEP) + 1) * STEP
    x = np.tile(MechanismParameters.paper().home_pose, (len(time), 1))
    return Run(Recording.from_arrays("synthetic", time, x, x.copy(), np.zeros_like(x)), Mechanism())


def power_of_ten(value: float) -> str:
    """``5e6`` as the page prints it: ``5·10⁶``."""
    mantissa, exponent = f"{value:.0e}".split("e")
    return f"{mantissa}·10{str(int(exponent)).translate(_SUPERSCRIPTS)}"


@pytest.fixture(scope="module")
def case2() -> tuple[Scenario, Run]:
    """Paper case 2 for 7 s at its 1 ms (as the screenshot), as the viewer holds it."""
    scenario = load_scenario("paper-case2").with_overrides(duration=7.0)
    result = scenario.run()
    recording = Recording.from_arrays(scenario.name, result.time, *(result.signals[s] for s in ("x", "x_d", "tau")))
    return scenario, Run(recording, scenario.plant(), scenario=scenario)


def test_the_screenshot_caption_is_paper_case_2_at_its_peak_error(case2):
    scenario, run = case2
    snapshot = run.recording.snapshot()
    peak = peak_error_time(run)
    step = scenario.data["disturbance"]
    assert scenario.step == STEP and step["kind"] == "step" and step["start"] < step["end"] < peak
    force = max(step["value"][:3])
    assert (f"*Paper case 2 ({scenario.duration:g} s at {1e3 * scenario.step:g} ms) at t = {peak:.3f} s, its peak "
            f"position error ({format_length(snapshot.max_position_error())}, just after the {force:g} N step force "
            "ends)") in PAGE
    scale = ErrorScale.for_max_error(snapshot.max_position_error(), snapshot.max_angle_error())
    assert f"the exaggerated platform at `x_d + {scale.exaggeration:g} (x - x_d)`" in PAGE
    assert f"(red: near the {format_length(scale.colour_limit).replace(' ', '-')} colour limit)" in PAGE
    assert (f"`python docs/screenshot.py RESULTS_DIR --time {peak:.3f}`, RESULTS_DIR a results folder of "
            f"`pus6 run paper-case2 --duration {scenario.duration:g}`") in PAGE


def test_the_default_exaggeration_is_the_rule_the_page_states(case2):
    _, run = case2
    snapshot = run.recording.snapshot()
    scale = ErrorScale.for_max_error(snapshot.max_position_error(), snapshot.max_angle_error())
    assert (f"draws the run's largest position error at most {100 * EXAGGERATED_LENGTH:g} cm from the desired pose"
            in PAGE)
    assert f"its largest angle error at most {EXAGGERATED_ANGLE:g} rad" in PAGE
    assert (f"paper case 2 (largest `|e_p|` {format_length(snapshot.max_position_error())}, largest `|e_ang|` "
            f"{format_angle(snapshot.max_angle_error())}) gets `k = {scale.exaggeration:g}`") in PAGE
    assert f"e.g. `{scale.legend()}`" in PAGE
    assert {round(k / 10 ** math.floor(math.log10(k))) for k in EXAGGERATIONS} == {1, 2, 5}
    assert f"(*Error exaggeration k*, {EXAGGERATIONS[0]:g} to {power_of_ten(EXAGGERATIONS[-1])})" in PAGE
    platform = load_meshes(read_manifest(DEFAULT_MANIFEST))["platform"].vertices
    radius = float(np.max(np.hypot(platform[:, 0], platform[:, 2])))
    assert f"(the platform's radius is about {100 * radius:.0f} cm)" in PAGE


def test_the_error_arrow_and_the_typed_times_are_as_described(case2):
    assert (f"from {100 * ARROW_ORIGIN[1]:g} cm above the desired centre, drawn only when it is at least "
            f"{1e3 * ARROW_MIN_LENGTH:g} mm long") in PAGE
    _, run = case2
    index = run.recording.nearest_index(5.1)
    stored = float(run.recording.snapshot().time[index])
    assert f'"5.1" shows the sample at {stored:.3f} s even when it is stored as {stored!r}' in PAGE


def test_charts_and_trails_are_decimated_as_described():
    whole = synthetic_run(50.0).recording.snapshot()
    points = len(envelope(whole.time, whole.x, PLOT_BUCKETS)[0])
    assert f"(peak-preserving decimation, {PLOT_BUCKETS} min/max buckets)" in PAGE
    assert f"so no spike is lost; {points:,} points per chart, computed once per signal" in PAGE
    windows = " / ".join(f"{w:g} s" for w in WINDOWS.values() if w is not None)
    at_full = max(w for w in WINDOWS.values() if w is not None and round(w / STEP) + 1 <= FULL_RESOLUTION_POINTS)
    assert (f"or {windows} around the current time, read again from the full-resolution samples (full resolution up "
            f"to {FULL_RESOLUTION_POINTS:,} samples per window: {at_full:g} s at {1e3 * STEP:g} ms)") in PAGE
    assert f"chart windows of up to {FULL_RESOLUTION_POINTS:,} samples are drawn at full resolution" in PAGE
    assert len(evenly_spaced(len(whole), TRAIL_POINTS)) == TRAIL_POINTS
    assert f"the trails are {TRAIL_POINTS:,} evenly spaced points" in PAGE


def test_playback_and_redraw_rates_are_the_viewers():
    assert f"speed ({SPEEDS[0]:g}x to {SPEEDS[-1]:g}x)" in PAGE
    assert f"Each tab ticks at {FRAME_RATE:g} frames per second" in PAGE
    assert f"its chart cursors and legends are redrawn {1 / CURSOR_PERIOD:g} times per second while playing" in PAGE
    assert OVERVIEW_PERIOD == 0.5 and "Trails, plots and scales are redrawn every half second" in PAGE


def test_rails_and_camera_presets_are_as_described():
    rail = load_meshes(read_manifest(DEFAULT_MANIFEST))["rail_1"].vertices[:, 1]
    assert f"the highest slider position of the run plus {100 * RAIL_MARGIN:g} cm" in PAGE
    assert f"not over the whole {float(np.ptp(rail)):.1f}-m guide" in PAGE
    trajectory = load_scenario("paper-case1").trajectory()
    climb = trajectory.evaluate(50.0).x[1] - trajectory.evaluate(0.0).x[1]
    assert PAGE.count(f"the {climb:.1f}-m climb of Section 5.2") == 2
    (elevation,) = {round(math.degrees(math.atan2(y, math.hypot(x, z))), -1)
                    for x, y, z in (CAMERA_PRESETS["front"], CAMERA_PRESETS["side"])}
    assert f"*side* (from `+x`) look down at about {elevation:.0f}°" in PAGE


def test_the_meshes_and_their_manifest_are_as_described():
    entries = read_manifest(DEFAULT_MANIFEST)
    files = {Path(entry.file).name for entry in entries}
    assert all(name.endswith(".stl") for name in files)
    assert f"It writes {NUMBERS[len(files)]} binary STL files" in PAGE
    assert len(entries) == len(BODIES) and f"assigns a mesh to each of the {len(BODIES)} bodies" in PAGE
    paper = MechanismParameters.paper()
    assert default_rail_length(paper) == UNBOUNDED_RAIL_LENGTH
    assert default_rail_length(paper.replace(stroke_max=0.6)) == pytest.approx(0.6 + RAIL_BEYOND_STROKE)
    assert (f"The rail length defaults to the stroke limit plus {100 * RAIL_BEYOND_STROKE:g} cm, or "
            f"{UNBOUNDED_RAIL_LENGTH:g} m when the stroke is unbounded") in PAGE
    assert f"# {', '.join(list(UNITS)[:-1])} or {list(UNITS)[-1]}: the unit of the file AND of translation" in PAGE
    assert f"({UNITS['mm']:g} for mm)" in PAGE


def test_the_view_options_and_exports_are_as_described():
    parser = argparse.ArgumentParser()
    add_view_arguments(parser)
    defaults = parser.parse_args(["results"])
    assert f"`--host` (default `{defaults.host}`;" in PAGE and f"`--port` (default {defaults.port};" in PAGE
    assert f"is refused with the reason, exit status {EXIT_USAGE}" in PAGE
    assert PAGE.count(f"# {defaults.export_fps:g} frames per second of run time") == 2
    frames = len(frame_times(synthetic_run(50.0), defaults.export_fps))
    assert f"a 50-s run at {defaults.export_fps:g} fps ({frames:,} frames)" in PAGE
    assert video._DRAWN.count("requestAnimationFrame(") == 2 and "(two animation frames)" in PAGE


def test_the_browser_tests_are_described_as_they_are():
    seconds = browser_tests.CASE2_SECONDS
    assert f"on a {seconds:g}-s run of paper case 2" in PAGE
    displacement = inspect.getsource(browser_tests.test_exaggerated_platform_is_displaced_by_k_times_the_error)
    k = re.search(r"^\s*k = ([\d.]+)$", displacement, re.MULTILINE).group(1)
    share, pixels = re.search(r"atol=([\d.]+) \* np\.linalg\.norm\(expected\) \+ (\d+)\)", displacement).groups()
    assert f"with `k = {float(k):g}`" in PAGE
    assert f"(viser's {math.degrees(browser_tests.VISER_FOV):.0f}° field of view" in PAGE
    assert f"within {100 * float(share):g} % + {pixels} px" in PAGE
    presets = inspect.getsource(browser_tests)
    seen = re.search(r"assert seen >= ([\d.]+) \* hidden", presets).group(1)
    assert f"are at least {100 * float(seen):g} % of those with the mechanism hidden" in PAGE
    fps = re.search(r'"--export-fps", "([\d.]+)"', presets).group(1)
    frames = len(frame_times(synthetic_run(seconds), float(fps))) + 1  # and the peak's frame, between two
    assert f"== expected == {frames}" in presets and f"({frames} at {fps} fps:" in PAGE


def test_the_benchmark_is_described_with_its_run():
    source = (ROOT / "benchmarks" / "bench_viewer.py").read_text(encoding="utf-8")
    duration, step = map(float, re.search(r"write_synthetic_results\(.*?duration=([\d.]+), step=([\d.e-]+)",
                                          source).groups())
    rows = round(duration / step) + 1
    assert f"measures, on a {duration:g}-s result at {1e3 * step:g} ms ({rows:,} rows)" in PAGE
