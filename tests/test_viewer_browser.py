"""The viewer in a real browser (Debian's headless Chromium through Playwright).

One viewer serves a 6.5-s run of the paper's case 2 (the 5 N disturbance from 5 s to 6 s,
errors of a few hundred µm) for the first tests: the platform stays inside the canvas (the
part of the window the docked panel does not cover) with the default camera, the
exaggerated platform is displaced from the desired one by k times the error in pixels, two
tabs keep their own times, the keyboard shortcuts work. Further tests compare two runs,
write a video, run a live ``pus6 run --view`` and open an HTML export from ``file://``.
Every check on the 3D view is made on pixels of the canvas, not on the DOM. Skipped (with
the reason) only when Chromium is not installed; ``./run setup`` installs it.
"""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import needs_system_package
from PIL import Image
from playwright.sync_api import sync_playwright
from scipy import ndimage

from pus6.results import load_results
from viewer.browser import (
    ViewerProcess,
    canvas_box,
    choose,
    colour_mask,
    launch,
    open_page,
    plot_cursor_times,
    readout_time,
    scene_pixels,
    type_time,
    wait_for_pixels,
    wait_for_time,
)
from viewer.demo import write_synthetic_results
from viewer.export import frame_times
from viewer.overlay import ErrorScale
from viewer.panels import CAMERA_PRESETS
from viewer.recording import open_run
from viewer.scene import LOOK_BELOW
from viewer.video import video_frames

pytestmark = needs_system_package("chromium")

PUS6 = [sys.executable, "-m", "pus6"]
CASE2_SECONDS = 6.5
#: The violet translucent ghost of the desired platform over the white background (RGB bounds).
GHOST_LOW, GHOST_HIGH = (170, 130, 200), (240, 225, 255)
#: The orange sliders, lit.
SLIDER_LOW, SLIDER_HIGH = (170, 80, 0), (255, 170, 90)
#: The runs' colours in a comparison (first red, second blue), lit.
RED_LOW, RED_HIGH = (150, 0, 0), (255, 110, 110)
BLUE_LOW, BLUE_HIGH = (0, 50, 150), (110, 170, 255)
MIN_PIXELS = 300
#: viser's default vertical field of view of the camera (rad), as the client reports it.
VISER_FOV = np.radians(75.0)


def saturated(image: np.ndarray) -> np.ndarray:
    """Strongly coloured pixels: the exaggerated platform (green to red) when the mechanism
    and the desired pose are hidden (trails and labels are dark, the floor grey)."""
    rgb = image.astype(int)
    return (rgb.max(axis=-1) - rgb.min(axis=-1)) > 90


def ghost(image: np.ndarray) -> np.ndarray:
    return colour_mask(image, GHOST_LOW, GHOST_HIGH) & (image[..., 2] > image[..., 1] + 20)


def body(mask: np.ndarray) -> np.ndarray:
    """The largest blob of a mask once lines (trails, arrow shaft, text) are opened away, and
    without the axes gizmo in the bottom-left corner."""
    mask = mask.copy()
    mask[-90:, :90] = False
    blobs, count = ndimage.label(ndimage.binary_opening(mask, structure=np.ones((5, 5))))
    assert count, "no blob in the mask"
    sizes = ndimage.sum(np.ones_like(blobs), blobs, index=range(1, count + 1))
    return blobs == 1 + int(np.argmax(sizes))


def centroid(mask: np.ndarray) -> np.ndarray:
    rows, columns = np.nonzero(mask)
    return np.array([columns.mean(), rows.mean()])


def press(page, key: str) -> None:
    """Press a shortcut key with no field focused (the shortcuts ignore keys typed into one)."""
    page.evaluate("document.activeElement?.blur()")
    page.keyboard.press(key)


def set_checkbox(page, label: str, checked: bool) -> None:
    box = page.get_by_label(label, exact=True)
    if box.is_checked() != checked:
        box.click()


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as playwright:
        chromium = launch(playwright)
        yield chromium
        chromium.close()


@pytest.fixture(scope="module")
def case2(tmp_path_factory):
    out = tmp_path_factory.mktemp("viewer") / "case2"
    command = [*PUS6, "run", "paper-case2", "--duration", str(CASE2_SECONDS), "--out", str(out), "--no-plots"]
    command.append("--quiet")
    subprocess.run(command, check=True, capture_output=True, timeout=300)
    return out


@pytest.fixture(scope="module")
def viewer(case2):
    with ViewerProcess([*PUS6, "view", str(case2), "--port", "0"]) as process:
        yield process


@pytest.fixture(scope="module")
def page(browser, viewer):
    page = open_page(browser, viewer.url)
    wait_for_pixels(page, lambda image: colour_mask(image, SLIDER_LOW, SLIDER_HIGH).sum() >= 100)
    yield page
    page.close()


def test_platform_stays_in_the_free_canvas_with_the_default_camera(page):
    assert page.title() == "pus6: paper-case2 digital-ade-nftsm"
    box, width = canvas_box(page), page.viewport_size["width"]
    # The charts' panel is docked at the left edge, the main panel at the right: the canvas lies between them.
    left = page.get_by_role("tab", name="Charts").bounding_box()
    assert box["x"] >= left["x"] + left["width"] - 1 and box["x"] + box["width"] < width - 300, (
        f"a panel covers the canvas: {box}"
    )
    set_checkbox(page, "Show mechanism", False)
    set_checkbox(page, "Show desired", False)
    try:
        for key, expected in (("Home", 0.0), (None, CASE2_SECONDS / 2), ("End", CASE2_SECONDS)):
            if key is None:
                page.locator('input:visible[value="0"]').first.fill(str(expected))
                page.keyboard.press("Enter")
            else:
                press(page, key)
            assert wait_for_time(page, lambda t: abs(t - expected) < 1e-9) == expected
            image = wait_for_pixels(page, lambda image: saturated(image).sum() >= MIN_PIXELS)
            rows, columns = np.nonzero(saturated(image))
            height, free = image.shape[:2]
            margin = 5
            assert columns.min() > margin and columns.max() < free - margin, f"t = {expected}: platform cut at a side"
            assert rows.min() > margin and rows.max() < height - margin, f"t = {expected}: platform cut at top/bottom"
    finally:
        set_checkbox(page, "Show mechanism", True)
        set_checkbox(page, "Show desired", True)


def green(image: np.ndarray) -> np.ndarray:
    """The exaggerated platform at zero error (green), lit."""
    rgb = image.astype(int)
    return (rgb[..., 1] >= 110) & (rgb[..., 1] - rgb[..., 0] >= 50) & (rgb[..., 1] - rgb[..., 2] >= 30)


def test_every_camera_preset_sees_the_platform_unobstructed(page):
    press(page, "Home")  # t = 0: no error, the exaggerated platform is green at the recorded pose
    assert wait_for_time(page, lambda t: t == 0.0) == 0.0
    set_checkbox(page, "Show desired", False)  # the translucent ghost would tint it
    try:
        for preset in ("front", "side", "top"):
            page.get_by_role("button", name=preset, exact=True).click()
            time.sleep(1.0)
            set_checkbox(page, "Show mechanism", False)
            alone = wait_for_pixels(page, lambda image: green(image).sum() >= MIN_PIXELS)
            set_checkbox(page, "Show mechanism", True)
            time.sleep(1.0)
            seen = green(scene_pixels(page)).sum()
            hidden = green(alone).sum()
            assert seen >= 0.9 * hidden, f"{preset}: the mechanism hides the platform ({seen} of {hidden} px)"
    finally:
        set_checkbox(page, "Show desired", True)
        set_checkbox(page, "Show mechanism", True)


def test_exaggerated_platform_is_displaced_by_k_times_the_error(page, case2):
    run = open_run(case2)
    snapshot = run.recording.snapshot()
    default = ErrorScale.for_max_error(snapshot.max_position_error(), snapshot.max_angle_error()).exaggeration
    assert page.locator(f'input:visible[value="x{default:g}"]').count() == 1, "the default k is not shown"
    k = 1000.0
    choose(page, f"x{default:g}", f"x{k:g}")
    page.get_by_role("button", name="Jump to peak |e_p|").click()  # t = 6.041 s, just after the 5 N step ends
    index = int(np.argmax(snapshot.position_errors()))
    peak = round(float(snapshot.time[index]), 3)
    assert wait_for_time(page, lambda t: t == peak) == peak
    error = snapshot.x[index, :3] - snapshot.x_d[index, :3]
    # Look along the larger horizontal error component: from +z (front: screen right = +x) or
    # from +x (side: screen right = -z). The presets look down at an angle θ: screen up is
    # cos θ along +y minus sin θ along the direction towards the camera.
    side = abs(error[2]) > abs(error[0])
    horizontal, towards = (-error[2], error[0]) if side else (error[0], error[2])
    page.get_by_role("button", name="side" if side else "front", exact=True).click()
    try:
        set_checkbox(page, "Show mechanism", False)
        set_checkbox(page, "Show exaggerated", False)
        time.sleep(1.0)
        desired_image = wait_for_pixels(page, lambda image: ghost(image).sum() >= MIN_PIXELS)
        desired = body(ghost(desired_image))
        set_checkbox(page, "Show exaggerated", True)
        set_checkbox(page, "Show desired", False)
        time.sleep(1.0)
        exaggerated = body(saturated(wait_for_pixels(page, lambda image: saturated(image).sum() >= MIN_PIXELS)))
    finally:
        for label in ("Show mechanism", "Show desired", "Show exaggerated"):
            set_checkbox(page, label, True)
        choose(page, f"x{k:g}", f"x{default:g}")
    # Pixels per metre at the platform: the canvas height over viser's default vertical field of
    # view, at the preset's distance from the platform centre.
    offset = np.asarray(CAMERA_PRESETS["side" if side else "front"]) - LOOK_BELOW  # camera - platform centre
    theta = np.arctan2(offset[1], np.hypot(offset[0], offset[2]))
    scale = 0.5 * canvas_box(page)["height"] / np.tan(0.5 * VISER_FOV) / np.linalg.norm(offset)
    shift = centroid(exaggerated) - centroid(desired)
    up = np.cos(theta) * error[1] - np.sin(theta) * towards
    expected = scale * k * np.array([horizontal, -up])
    assert np.linalg.norm(expected) > 40, f"the test needs a visible displacement, got {expected} px"
    np.testing.assert_allclose(shift, expected, atol=0.2 * np.linalg.norm(expected) + 3)


def test_two_tabs_keep_their_own_time(browser, viewer, page):
    other = open_page(browser, viewer.url)
    try:
        wait_for_time(other, lambda t: t == 0.0)
        press(page, "End")
        assert wait_for_time(page, lambda t: t == CASE2_SECONDS) == CASE2_SECONDS
        time.sleep(1.0)
        assert readout_time(other) == 0.0, "the other tab moved"
        press(other, "ArrowRight")
        assert wait_for_time(other, lambda t: t > 0.0) == 0.001
        assert readout_time(page) == CASE2_SECONDS
    finally:
        other.close()


def test_keyboard_shortcuts(page):
    press(page, "Home")
    assert wait_for_time(page, lambda t: t == 0.0) == 0.0
    press(page, "ArrowRight")
    press(page, "ArrowRight")
    assert wait_for_time(page, lambda t: t == 0.002) == 0.002
    press(page, "ArrowLeft")
    assert wait_for_time(page, lambda t: t == 0.001) == 0.001
    press(page, "Space")
    page.get_by_role("button", name="Pause").wait_for(timeout=10_000)
    wait_for_time(page, lambda t: t >= 0.3)
    press(page, "Space")
    page.get_by_role("button", name="Play").wait_for(timeout=10_000)
    time.sleep(0.5)  # frames sent before the pause
    paused = readout_time(page)
    time.sleep(1.0)
    assert readout_time(page) == paused, "the time moved while paused"
    press(page, "End")
    assert wait_for_time(page, lambda t: t == CASE2_SECONDS) == CASE2_SECONDS


def test_scrubbing_moves_the_chart_cursors(page):
    press(page, "Home")
    wait_for_time(page, lambda t: t == 0.0)
    track = page.locator(".mantine-Slider-root").first.bounding_box()
    page.mouse.click(track["x"] + 0.7 * track["width"], track["y"] + 0.5 * track["height"])
    scrubbed = wait_for_time(page, lambda t: t > 2.0)
    time.sleep(0.5)
    assert readout_time(page) == scrubbed, "the time moved after scrubbing while paused"
    assert plot_cursor_times(page) == pytest.approx([scrubbed] * 3, abs=0.002)
    assert "now" not in page.inner_text("body").split("Charts", 1)[-1].split("at t =")[0], "legend shows the cursor"


def test_compare_view_shows_both_runs(browser, case2, tmp_path):
    other = tmp_path / "case1"
    subprocess.run(
        [*PUS6, "run", "paper-case1", "--duration", "2", "--out", str(other), "--no-plots", "--quiet"],
        check=True,
        capture_output=True,
        timeout=300,
    )
    with ViewerProcess([*PUS6, "view", str(case2), str(other), "--port", "0"]) as viewer:
        page = open_page(browser, viewer.url)
        try:
            assert page.title() == "pus6: paper-case2 digital-ade-nftsm vs paper-case1 digital-ade-nftsm"
            legend = page.locator(".pus6-run-legend").first.inner_text()
            assert "run 1: paper-case2 digital-ade-nftsm" in legend and "run 2: paper-case1 digital-ade-nftsm" in legend
            headers = page.locator("th").all_inner_texts()
            assert {"run 1", "run 2"} <= {h.strip() for h in headers}, f"no metrics side by side: {headers}"
            press(page, "End")  # 2 s of run 2 against 6.5 s of run 1: run 2 holds its last sample
            wait_for_time(page, lambda t: t == CASE2_SECONDS)
            set_checkbox(page, "Show mechanism", False)
            set_checkbox(page, "Show desired", False)
            image = wait_for_pixels(
                page,
                lambda image: colour_mask(image, RED_LOW, RED_HIGH).sum() >= MIN_PIXELS
                and colour_mask(image, BLUE_LOW, BLUE_HIGH).sum() >= MIN_PIXELS,
            )
            assert scene_pixels(page).shape == image.shape
            assert "run 2: |e_p|" in page.inner_text("body")
        finally:
            page.close()


def test_video_decodes_with_the_expected_frame_count(case2, tmp_path):
    import imageio.v3 as iio

    out = tmp_path / "run.mp4"
    done = subprocess.run(
        [*PUS6, "view", str(case2), "--video", str(out), "--export-fps", "4"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    run = open_run(case2)
    times, marked = video_frames([run], 4.0)
    expected = len(times)
    frames = np.stack(list(iio.imiter(out)))
    assert frames.shape[0] == expected == 28  # 27 at 4 fps and the peak's, at 6.041 s between two of them
    # the peak and the disturbance's start and end are frames, listed with their times
    peak = float(run.recording.snapshot().time[np.argmax(run.recording.snapshot().position_errors())])
    assert {peak, 5.0, 6.0} <= set(times.tolist()) and len(frame_times(run, 4.0)) == 27
    for frame, t, what in marked:
        assert times[frame] == t and f"pus6 view: frame {frame} at {t:.3f} s: {what}" in done.stdout
    assert f"at {peak:.3f} s: peak |e_p|" in done.stdout and "at 5.000 s: disturbance starts" in done.stdout
    bars = re.findall(r"video \[([#.]+)\] (\d+)/(\d+) frames, [\d.]+/s, about \d+ min \d\d s left", done.stderr)
    assert bars and bars[-1] == ("#" * 30, "28", "28"), done.stderr[-300:]
    assert frames.shape[1] > 400 and frames.shape[2] > 400
    # The frames show the mechanism: orange sliders in the first and the last frame.
    for frame in (frames[0], frames[-1]):
        assert colour_mask(frame, SLIDER_LOW, SLIDER_HIGH).sum() >= 50
    # Each frame is drawn for its own sample: consecutive frames differ (the labels' time at
    # least, the platform climbs 5 cm/s), and the last differs from the first.
    changes = np.abs(np.diff(frames.astype(np.int16), axis=0)).reshape(len(frames) - 1, -1).max(axis=1)
    assert (changes > 40).mean() > 0.9, f"frames repeat: {changes}"


# The compiled loop runs 90 s in about 3 s, the Python loop in about 20 s (4.5x real time) on a quiet
# machine: long enough for a tab that shows its first frame seconds late on a loaded one (7 s in a CI
# run, when 30 s were simulated in about 7 s and the tab saw only one time) to see the run stream.
LIVE_DURATION = 90.0


def test_live_run_waits_for_a_ready_tab_and_streams_into_it(browser, tmp_path):
    command = [
        *PUS6,
        "run",
        "paper-case1",
        "--duration",
        str(LIVE_DURATION),
        "--loop",
        "python",
        "--out",
        str(tmp_path / "live"),
        "--no-plots",
        "--quiet",
        "--view",
        "--view-port",
        "0",
        "--view-wait",
    ]
    with ViewerProcess(command, timeout=120) as viewer:
        viewer.wait_for_line(lambda line: "waiting for a browser tab" in line, timeout=60)
        time.sleep(2.0)
        assert not any("ready; simulating" in line for line in viewer.output), "the run started without a tab"
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.goto(viewer.url)
        # The run starts once the tab is ready (its panel built and its camera reported, i.e. the
        # canvas is up), not as soon as it connects: then it sees the run from its start.
        viewer.wait_for_line(lambda line: "ready; simulating" in line, timeout=90)
        seen = [wait_for_time(page, lambda t: True, timeout=60)]
        while not any("the run is over" in line for line in viewer.output):
            seen.append(readout_time(page))
            time.sleep(0.1)
        progress = {t for t in seen if t is not None and t < LIVE_DURATION}
        assert len(progress) >= 2, f"no progress seen during the run: {seen}"
        assert wait_for_time(page, lambda t: t == LIVE_DURATION) == LIVE_DURATION
        wait_for_pixels(page, lambda image: colour_mask(image, SLIDER_LOW, SLIDER_HIGH).sum() >= 100)
        page.close()
    assert load_results(tmp_path / "live", signals=("x",)).time[-1] == LIVE_DURATION


def test_export_plays_offline_with_its_charts_following_the_player(browser, tmp_path):
    folder = write_synthetic_results(tmp_path / "synthetic", duration=10.0, step=0.01, period=10.0)
    out = tmp_path / "run.html"
    done = subprocess.run(
        [*PUS6, "view", str(folder), "--export", str(out), "--export-fps", "20"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "plays from file://" in done.stdout
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.goto(out.as_uri())  # no server: everything is in the file
    assert page.locator("#pus6-charts img").evaluate("(img) => img.naturalWidth") > 500
    # the panel starts folded at the top-right corner: the scene is visible
    assert page.locator("#pus6-charts").evaluate("(panel) => panel.open") is False
    summary = page.locator("#pus6-charts summary").bounding_box()
    assert summary["width"] < 0.4 * 1280 and summary["height"] < 40, summary

    def red(image):
        return colour_mask(image, RED_LOW, RED_HIGH)

    first = wait_for_pixels(page, lambda image: red(image).sum() >= MIN_PIXELS, panel_width=0)
    wait_for_pixels(page, lambda image: np.logical_xor(red(first), red(image)).sum() > MIN_PIXELS, panel_width=0)
    # the charts follow the player: its time in the folded panel's title while playing ...
    shown = {page.locator("#pus6-time").text_content()}
    deadline = time.monotonic() + 20
    while len(shown) < 3 and time.monotonic() < deadline:
        time.sleep(0.3)
        shown.add(page.locator("#pus6-time").text_content())
    assert len(shown) >= 3, f"the charts' time did not follow the playing player: {shown}"
    # ... and, paused at a typed time, the cursors and the values of that frame's sample
    player = page.locator(".mantine-NumberInput-input").first
    player.locator("xpath=preceding::button[1]").click()  # the player's pause button, left of its time
    player.fill("6.52")
    player.press("Enter")
    times = frame_times(open_run(folder), 20.0)
    frame = int(np.floor(6.52 * 20 + 1e-6))
    expected = f"t = {times[frame]:.3f} s"
    deadline = time.monotonic() + 10
    while page.locator("#pus6-time").text_content() != expected and time.monotonic() < deadline:
        time.sleep(0.2)
    assert page.locator("#pus6-time").text_content() == expected
    page.locator("#pus6-charts summary").click()  # unfold
    data = json.loads(page.locator("#pus6-data").text_content())
    image = page.locator("#pus6-chart-image").bounding_box()
    a, b = data["xlim"]
    for cursor, (left, top, right, bottom) in zip(page.locator(".pus6-cursor").all(), data["boxes"]):
        box = cursor.bounding_box()
        x = image["x"] + image["width"] * (left + (right - left) * (times[frame] - a) / (b - a))
        assert box["x"] == pytest.approx(x, abs=1.5)
        assert box["y"] == pytest.approx(image["y"] + top * image["height"], abs=1.5)
    results = load_results(folder, signals=("tau",))
    index = int(np.argmin(np.abs(results.time - times[frame])))
    values = page.locator("#pus6-values").inner_text()
    assert values.startswith(f"at {expected}:")
    forces = re.search(r"actuator forces: (.*)", values).group(1)
    shown_forces = [float(v) for v in re.findall(r"leg \d (-?[\d.e+-]+) N", forces)]
    np.testing.assert_allclose(shown_forces, results.signals["tau"][index], rtol=5e-4, atol=1e-9)
    # the metrics as a table, not Markdown
    assert page.locator("table.pus6-metrics th").all_inner_texts()[:2] == ["metric", "run 1"]
    assert "|---|" not in page.locator("#pus6-charts").inner_text()
    page.close()


# ---------------------------------------------------------------------- exact numbers, compare view
_PREFIX = {"": 1.0, "m": 1e-3, "µ": 1e-6, "n": 1e-9}
#: "x -295.3 µm": a name, a number and a unit (m or rad with a prefix) as the readout and legends print them.
_QUANTITY = re.compile(r"([A-Za-z]+) (-?\d+(?:\.\d+)?(?:e[-+]?\d+)?) ([mµn]?)(m|rad)\b")


def quantities(text: str) -> dict[str, float]:
    """``{"x": -2.953e-4, ...}``: the named lengths and angles of a readout or legend line, in SI units."""
    return {name: float(value) * _PREFIX[prefix] for name, value, prefix, _ in _QUANTITY.findall(text)}


def legends(page, t: float, timeout: float = 20.0) -> list[str]:
    """The charts' legend texts once they all show time ``t`` (s)."""
    deadline = time.monotonic() + timeout
    while True:
        texts = page.locator(".pus6-chart-legend").all_inner_texts()
        if texts and all(text.startswith(f"at t = {t:.3f} s") for text in texts):
            return texts
        if time.monotonic() > deadline:
            raise AssertionError(f"the legends never showed t = {t:.3f} s: {texts}")
        time.sleep(0.2)


def readout_lines(page) -> list[str]:
    """The lines of the Playback readout (time, then one per run, then the platform centre)."""
    body = page.inner_text("body")
    start = body.index("t = ", body.index("Show exaggerated"))
    return body[start:].split("platform centre")[0].strip().splitlines()


def errors_at(folder, t: float) -> tuple[float, np.ndarray]:
    """The sample nearest to ``t`` of a results folder: its time (s) and ``x - x_d`` (m, rad), from the timeseries."""
    results = load_results(folder, signals=("x", "x_d"))
    index = int(np.argmin(np.abs(results.time - t)))
    return float(results.time[index]), results.signals["x"][index] - results.signals["x_d"][index]


def assert_shown(shown: dict[str, float], names, expected: np.ndarray, digits: int, where: str) -> None:
    """Each named value as printed (``digits`` significant digits) equals ``expected``."""
    for name, value in zip(names, expected):
        assert name in shown, f"{where}: no {name} in {shown}"
        assert shown[name] == pytest.approx(value, rel=0.6 * 10.0 ** (1 - digits), abs=1e-12), (
            f"{where}: {name} shows {shown[name]}, the sample holds {value}"
        )


def check_exact_numbers(page, folder, times, positions, angles) -> None:
    """At each time the readout (3 digits) and the position and angle error legends (4 digits)
    show the timeseries sample at that time, not the decimated plot data."""
    for t in times:
        type_time(page, t)
        at, error = errors_at(folder, t)
        wait_for_time(page, lambda shown, at=at: shown == round(at, 3))
        texts = legends(page, at)
        assert_shown(quantities(texts[0]), positions, error[:3], 4, f"position legend at {at}")
        assert_shown(quantities(texts[1]), angles, error[3:], 4, f"angle legend at {at}")
        line = readout_lines(page)[1]
        assert_shown(quantities(line.split("|e_ang|")[0].split("(", 1)[1]), positions, error[:3], 3, f"readout {at}")


def test_readout_and_legends_show_the_exact_sample(page, case2):
    run = open_run(case2)
    peak = float(run.recording.snapshot().time[np.argmax(run.recording.snapshot().position_errors())])
    # the peak (the thinned whole-run data gave -274 µm there for -295 µm) and four more times
    check_exact_numbers(page, case2, (peak, 0.5, 2.345, 5.0, 5.5, 6.2), ("x", "y", "z"), ("alpha", "beta", "gamma"))
    texts = legends(page, 6.2)
    assert all("values: the sample at t" in text for text in texts)
    press(page, "Home")


def seek(page, t: float, attempts: int = 3) -> None:
    """Type ``t`` (s) into the time box until the readout shows it: on a loaded machine a value typed while
    the server redraws the panel can be lost (one CI run's readout stayed at 0.0 for 20 s)."""
    for attempt in range(attempts):
        type_time(page, t)
        try:
            wait_for_time(page, lambda shown: shown == t, timeout=10.0)
            return
        except AssertionError:
            if attempt == attempts - 1:
                raise


def test_choosing_the_current_bookmark_again_jumps_again(page):
    seek(page, 1.234)
    page.get_by_role("button", name="Bookmark this time").click()
    for _ in range(2):
        press(page, "End")
        wait_for_time(page, lambda t: t == CASE2_SECONDS)
        choose(page, "–", "1.234 s")
        assert wait_for_time(page, lambda t: t == 1.234) == 1.234
    press(page, "Home")


@pytest.fixture(scope="module")
def gait_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("viewer") / "gait"
    command = [*PUS6, "run", "gait-td-7y", "--duration", "2", "--out", str(out), "--no-plots", "--quiet"]
    subprocess.run(command, check=True, capture_output=True, timeout=300)
    return out


def test_gait_runs_name_their_axes_clinically_and_show_exact_numbers(browser, gait_run):
    with ViewerProcess([*PUS6, "view", str(gait_run), "--port", "0"]) as viewer:
        page = open_page(browser, viewer.url)
        try:
            wait_for_time(page, lambda t: t == 0.0)
            positions, angles = ("lateral", "vertical", "anteroposterior"), ("tilt", "rotation", "obliquity")
            check_exact_numbers(page, gait_run, (0.3, 0.777, 1.1, 1.5, 1.999), positions, angles)
            line = readout_lines(page)[1]
            assert all(f"{name} " in line for name in positions) and "(x " not in line, line
        finally:
            page.close()


@pytest.fixture(scope="module")
def case1(tmp_path_factory):
    out = tmp_path_factory.mktemp("viewer") / "case1"
    command = [*PUS6, "run", "paper-case1", "--duration", "2", "--out", str(out), "--no-plots", "--quiet"]
    subprocess.run(command, check=True, capture_output=True, timeout=300)
    return out


@pytest.fixture(scope="module")
def compare_page(browser, case1, case2):
    """``pus6 view c1 c2`` with c1 = paper case 1 (2 s) and c2 = paper case 2 (6.5 s)."""
    with ViewerProcess([*PUS6, "view", str(case1), str(case2), "--port", "0"]) as viewer:
        page = open_page(browser, viewer.url)
        wait_for_time(page, lambda t: t == 0.0)
        yield page
        page.close()


def uplot_series(page) -> list[list[dict]]:
    """Per chart, its series: label, stroke colour and dash (from the page's uPlot objects)."""
    return page.evaluate(
        """() => Object.values(window.__viserTestpoints?.uplots ?? {}).map(({chart}) => chart.series.map(
            (s, i) => ({label: s.label, stroke: typeof s.stroke === 'function' ? s.stroke(chart, i) : s.stroke,
                        dash: s.dash ?? null, data: Array.from(chart.data[i] ?? [])})))"""
    )


def test_compare_view_jumps_to_the_largest_peak_and_says_whose(compare_page, case2):
    run = open_run(case2)
    snapshot = run.recording.snapshot()
    peak = round(float(snapshot.time[np.argmax(snapshot.position_errors())]), 3)
    compare_page.get_by_role("button", name="Jump to peak |e_p|").click()
    assert wait_for_time(compare_page, lambda t: t == peak) == peak  # run 2's 428 µm, not run 1's 0.041 s
    text = compare_page.inner_text("body")
    assert f"jumped to run 2 (paper-case2 digital-ade-nftsm): peak |e_p| 428 µm at {peak:.3f} s" in text
    assert "run 2: disturbance 5 s to 6 s" in text and "run 1: peak |e_p|" in text
    assert "one error scale for every run (Error exaggeration k), from the largest errors of all runs: " in text
    assert "peak |e_p| 428 µm (run 2)" in text
    lines = readout_lines(compare_page)
    assert lines[1].startswith("run 1: ") and "(its sample at 2.000 s)" in lines[1]  # run 1 ended at 2 s
    _, error = errors_at(case2, peak)
    assert_shown(quantities(lines[2].split("(", 1)[1]), ("x", "y", "z"), error[:3], 3, "run 2's readout")


def test_compare_view_shades_each_runs_disturbance_and_colours_lines_by_run(compare_page):
    for series in uplot_series(compare_page):
        times = np.array(series[0]["data"])
        bands = [s for s in series if s["label"].startswith("disturbance")]
        assert [s["label"] for s in bands] == ["disturbance run 2"], [s["label"] for s in series]
        band = np.array(bands[0]["data"])
        assert (band[(times > 5.0) & (times < 6.0)] == 1).all() and (band[(times < 4.99) | (times > 6.01)] == 0).all()
        colours = {k: {s["stroke"] for s in series if s["label"].startswith(f"run {k} ")} for k in (1, 2)}
        assert len(colours[1]) == len(colours[2]) == 1 and colours[1] != colours[2], colours
        dashes = [str(s["dash"]) for s in series if s["label"].startswith("run 1 ")]
        assert len(set(dashes)) == len(dashes), f"the axes of a run share a dash: {dashes}"
    # Every chart's pixels: where the runs' lines coincide (both errors near zero in the first 2 s) one hides
    # the other, so each colour is looked for in all charts.
    canvases = compare_page.locator(".u-wrap canvas")
    charts = [np.asarray(Image.open(io.BytesIO(canvases.nth(i).screenshot())).convert("RGB")).astype(int)
              for i in range(canvases.count())]
    red = sum(((c[..., 0] > 150) & (c[..., 0] - c[..., 1] > 70) & (c[..., 0] - c[..., 2] > 70)).sum() for c in charts)
    blue = sum(((c[..., 2] > 150) & (c[..., 2] - c[..., 0] > 70) & (c[..., 2] - c[..., 1] > 30)).sum() for c in charts)
    assert red > 20, "no red (run 1) line in the charts"
    assert blue > 20, "no blue (run 2) line in the charts"


def test_compare_view_difference_signal_equals_the_timeseries_difference(compare_page, case1, case2):
    choose(compare_page, "each run", "run 2 − run 1")
    choose(compare_page, "whole run", "2 s")
    one, two = (load_results(folder, signals=("x", "x_d")) for folder in (case1, case2))
    n = len(one.time)
    np.testing.assert_array_equal(one.time, two.time[:n])
    difference = (two.signals["x"][:n] - two.signals["x_d"][:n]) - (one.signals["x"] - one.signals["x_d"])
    try:
        for t in (0.041, 0.5, 0.777, 1.25, 1.9):
            type_time(compare_page, t)
            index = int(np.argmin(np.abs(one.time - t)))
            wait_for_time(compare_page, lambda shown, t=t: shown == round(t, 3))
            texts = legends(compare_page, t)
            assert texts[0].startswith(f"at t = {t:.3f} s: run 2 − run 1: ")
            shown, largest = texts[0].split("largest |difference|:")
            assert_shown(quantities(shown), ("x", "y", "z"), difference[index, :3], 4, f"difference at {t}")
            assert_shown(quantities(largest), ("x", "y", "z"), np.abs(difference[:, :3]).max(axis=0), 4, "largest")
            assert_shown(quantities(texts[1].split("largest")[0]), ("alpha", "beta", "gamma"), difference[index, 3:],
                         4, f"angle difference at {t}")
        # the chart draws the difference at full resolution in a 2-s window: its samples are the timeseries'
        series = uplot_series(compare_page)[0]
        times, x = np.array(series[0]["data"]), np.array(series[1]["data"])
        assert series[1]["label"] == "x"
        unit = compare_page.locator(".pus6-chart-legend").first.inner_text().split("x ", 1)[1].split()[1]
        factor = 1.0 / _PREFIX[unit[:-1]]
        for index in (10, 400, 777, 1500, 2000):
            where = int(np.flatnonzero(times == one.time[index])[0])
            assert x[where] == pytest.approx(factor * difference[index, 0], rel=1e-9, abs=1e-12)
        summary = compare_page.inner_text("body")
        assert "largest |run 2 − run 1| over their 2,001 common samples (0 s to 2 s)" in summary
    finally:
        choose(compare_page, "2 s", "whole run")
        choose(compare_page, "run 2 − run 1", "each run")


def test_runs_table_numbers_never_wrap_and_peak_bookmarks_jump_again(compare_page):
    cells = compare_page.evaluate(
        """() => [...document.querySelectorAll('td span')].filter((s) => /\\d/.test(s.textContent)).map(
            (s) => ({text: s.textContent, lines: s.getClientRects().length,
                     white: getComputedStyle(s).whiteSpace}))"""
    )
    assert any(cell["text"] == "6.406e-05" for cell in cells), cells
    assert all(cell["lines"] == 1 and cell["white"] == "nowrap" for cell in cells), cells
    labels = compare_page.locator("td").all_inner_texts()
    assert "peak |e_p|, the norm (m)" in labels and "largest single-axis |position error| (m)" in labels
    for _ in range(2):  # choosing the same bookmark twice jumps twice
        press(compare_page, "End")
        wait_for_time(compare_page, lambda t: t == CASE2_SECONDS)
        choose(compare_page, "–", "0.041 s: run 1 peak |e_p|")
        assert wait_for_time(compare_page, lambda t: t == 0.041) == 0.041


def uplot_widths(page) -> list[float]:
    """Widths (px) of the uPlot charts on the page, in their order."""
    return page.evaluate("() => Object.values(window.__viserTestpoints?.uplots ?? {}).map(({chart}) => chart.width)")


def test_a_charts_csv_gives_every_sample_of_its_zoomed_range(page, case2):
    seek(page, 6.0)
    for _ in range(3):
        page.get_by_role("button", name="zoom in", exact=True).click()
    page.wait_for_function(  # the first chart redrawn with every sample of the zoomed range (and the cursor's 4)
        "() => { const c = Object.values(window.__viserTestpoints.uplots)[0].chart; return c.data[0].length < 1000; }"
    )
    try:
        with page.expect_download(timeout=30_000) as download:
            page.get_by_role("button", name="Download CSV").first.click()
        assert re.fullmatch(r"position_error_\d+\.\d{3}-\d+\.\d{3}s\.csv", download.value.suggested_filename)
        header, *rows = Path(download.value.path()).read_text().splitlines()
        shown = page.evaluate("() => Object.values(window.__viserTestpoints.uplots)[0].chart.data[0].length")
    finally:
        page.get_by_role("button", name="whole run", exact=True).click()
    assert header == "time (s),x (m),y (m),z (m)"
    table = np.array([[float(v) for v in row.split(",")] for row in rows])
    assert len(table) + 4 == shown  # what the chart draws: every sample of the range
    back = load_results(case2)
    first = int(np.searchsorted(back.time, table[0, 0]))
    np.testing.assert_array_equal(table[:, 0], back.time[first : first + len(table)])  # the timeseries' samples
    error = (back.signals["x"] - back.signals["x_d"])[first : first + len(table), :3]
    np.testing.assert_array_equal(table[:, 1:], error)
    assert table[0, 0] <= 6.0 <= table[-1, 0]


def test_the_charts_panel_grows_with_the_window_and_shows_up_to_six(page):
    page.set_viewport_size({"width": 1024, "height": 640})  # small windows: software WebGL redraws them fast
    page.wait_for_function("() => Object.values(window.__viserTestpoints?.uplots ?? {}).length === 3")
    page.wait_for_function("() => Object.values(window.__viserTestpoints.uplots)[0].chart.width < 320")
    small = uplot_widths(page)[0]
    try:
        page.set_viewport_size({"width": 1920, "height": 1080})
        page.wait_for_function(
            f"() => Object.values(window.__viserTestpoints.uplots)[0].chart.width > {small} + 100", timeout=30_000
        )
        choose(page, "3", "6")
        page.wait_for_function("() => Object.values(window.__viserTestpoints.uplots).length === 6", timeout=30_000)
        assert canvas_box(page)["width"] > 500, "the scene keeps the largest part of the window"
    finally:
        choose(page, "6", "3")
        page.set_viewport_size({"width": 1280, "height": 800})
