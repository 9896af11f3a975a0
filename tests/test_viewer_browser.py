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

import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import needs_system_package
from playwright.sync_api import sync_playwright
from scipy import ndimage

from pus6.results import load_results
from viewer.browser import (
    ViewerProcess,
    canvas_box,
    colour_mask,
    launch,
    open_page,
    plot_cursor_times,
    readout_time,
    scene_pixels,
    wait_for_pixels,
)
from viewer.demo import write_synthetic_results
from viewer.export import frame_times
from viewer.overlay import ErrorScale
from viewer.panels import CAMERA_PRESETS
from viewer.recording import open_run
from viewer.scene import LOOK_BELOW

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


def wait_for_time(page, predicate, timeout: float = 20.0) -> float:
    """Poll the readout until ``predicate(t)``; returns that time (s)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        t = readout_time(page)
        if t is not None and predicate(t):
            return t
        time.sleep(0.2)
    raise AssertionError(f"readout never satisfied the condition; last t = {readout_time(page)!r} ({t!r} before)")


def press(page, key: str) -> None:
    """Press a shortcut key with no field focused (the shortcuts ignore keys typed into one)."""
    page.evaluate("document.activeElement?.blur()")
    page.keyboard.press(key)


def set_checkbox(page, label: str, checked: bool) -> None:
    box = page.get_by_label(label, exact=True)
    if box.is_checked() != checked:
        box.click()


def choose(page, current: str, option: str) -> None:
    """Pick ``option`` in the dropdown that shows ``current``."""
    page.locator(f'input:visible[value="{current}"]').first.click()
    page.get_by_role("option", name=option, exact=True).click()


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
    assert box["x"] == 0 and box["width"] < width - 300, f"the panel covers the canvas: {box}"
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
    expected = len(frame_times(open_run(case2), 4.0))
    frames = np.stack(list(iio.imiter(out)))
    assert frames.shape[0] == expected == 27
    assert frames.shape[1] > 400 and frames.shape[2] > 400
    # The frames show the mechanism: orange sliders in the first and the last frame.
    for frame in (frames[0], frames[-1]):
        assert colour_mask(frame, SLIDER_LOW, SLIDER_HIGH).sum() >= 50
    # Each frame is drawn for its own sample: consecutive frames differ (the labels' time at
    # least, the platform climbs 5 cm/s), and the last differs from the first.
    changes = np.abs(np.diff(frames.astype(np.int16), axis=0)).reshape(len(frames) - 1, -1).max(axis=1)
    assert (changes > 40).mean() > 0.9, f"frames repeat: {changes}"


def test_live_run_waits_for_a_ready_tab_and_streams_into_it(browser, tmp_path):
    command = [
        *PUS6,
        "run",
        "paper-case1",
        "--duration",
        "60",
        # The compiled loop runs 60 s in a few seconds, the Python loop in about 13 s (4.5x real
        # time): long enough for a tab that renders its first frame seconds late to see it stream.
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
        progress = {t for t in seen if t is not None and t < 60.0}
        assert len(progress) >= 2, f"no progress seen during the run: {seen}"
        assert wait_for_time(page, lambda t: t == 60.0) == 60.0
        wait_for_pixels(page, lambda image: colour_mask(image, SLIDER_LOW, SLIDER_HIGH).sum() >= 100)
        page.close()
    assert load_results(tmp_path / "live", signals=("x",)).time[-1] == 60.0


def test_export_plays_offline_with_its_charts(browser, tmp_path):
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

    def red(image):
        return colour_mask(image, RED_LOW, RED_HIGH)

    page.locator("#pus6-charts summary").click()  # fold the charts away from the 3D view
    first = wait_for_pixels(page, lambda image: red(image).sum() >= MIN_PIXELS, panel_width=0)
    wait_for_pixels(page, lambda image: np.logical_xor(red(first), red(image)).sum() > MIN_PIXELS, panel_width=0)
    page.close()
