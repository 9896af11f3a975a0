"""The viewer in a real browser (Debian's headless Chromium through Playwright).

One viewer serves a synthetic results folder (known motion, constant 1 mm error, so the
platform is drawn fully red under the translucent violet ghost) for the first tests; further
tests run a live ``pus6 run --view`` and open an HTML export from ``file://``. Every check on
the 3D view is made on pixels of the canvas region, not on the DOM. Skipped (with the reason)
only when Chromium is not installed; ``./run setup`` installs it.
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from playwright.sync_api import sync_playwright

from conftest import needs_system_package

from viewer.browser import (
    ViewerProcess,
    colour_mask,
    launch,
    open_page,
    plot_cursor_times,
    readout_time,
    scene_pixels,
    wait_for_pixels,
)
from viewer.demo import write_synthetic_results

pytestmark = needs_system_package("chromium")

PUS6 = [sys.executable, "-m", "pus6"]
#: The red platform seen through the violet ghost, lit (RGB bounds).
PLATFORM_LOW, PLATFORM_HIGH = (150, 25, 75), (235, 95, 135)
#: The orange sliders, lit.
SLIDER_LOW, SLIDER_HIGH = (170, 80, 0), (255, 170, 90)
MIN_PIXELS = 300


def platform_mask(image: np.ndarray) -> np.ndarray:
    return colour_mask(image, PLATFORM_LOW, PLATFORM_HIGH)


def platform_moved(before: np.ndarray, after: np.ndarray) -> int:
    """Pixels that are platform in one image and not in the other."""
    return int(np.logical_xor(platform_mask(before), platform_mask(after)).sum())


def shows_platform(image: np.ndarray) -> bool:
    return platform_mask(image).sum() >= MIN_PIXELS


def wait_for_time(page, predicate, timeout: float = 20.0) -> float:
    """Poll the readout until ``predicate(t)``; returns that time (s)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        t = readout_time(page)
        if t is not None and predicate(t):
            return t
        time.sleep(0.2)
    raise AssertionError(f"readout never satisfied the condition; last t = {readout_time(page)}")


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as playwright:
        chromium = launch(playwright)
        yield chromium
        chromium.close()


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    folder = tmp_path_factory.mktemp("viewer") / "synthetic"
    return write_synthetic_results(folder, duration=10.0, step=0.01, period=10.0)


@pytest.fixture(scope="module")
def page(browser, synthetic):
    with ViewerProcess([*PUS6, "view", str(synthetic), "--port", "0"]) as viewer:
        page = open_page(browser, viewer.url)
        wait_for_pixels(page, shows_platform)
        yield page
        page.close()


def test_canvas_renders_the_mechanism(page):
    image = scene_pixels(page)
    assert platform_mask(image).sum() >= MIN_PIXELS, "no red platform pixels in the 3D region"
    assert colour_mask(image, SLIDER_LOW, SLIDER_HIGH).sum() >= 100, "no orange slider pixels in the 3D region"
    assert readout_time(page) == 0.0


def test_play_pause_and_scrub_change_what_the_server_shows(page):
    before = scene_pixels(page)
    page.get_by_role("button", name="Play").click()
    moving = wait_for_time(page, lambda t: t >= 0.3)
    page.get_by_role("button", name="Pause").click()
    paused = wait_for_time(page, lambda t: t >= moving)
    time.sleep(1.0)
    assert readout_time(page) == paused, "the time moved while paused"
    after = wait_for_pixels(page, lambda image: platform_moved(before, image) > MIN_PIXELS)
    assert shows_platform(after)

    track = page.locator(".mantine-Slider-root").first.bounding_box()
    fraction = 0.8 if paused < 5.0 else 0.2  # far from where it paused (the track's ends are padded)
    page.mouse.click(track["x"] + fraction * track["width"], track["y"] + 0.5 * track["height"])
    scrubbed = wait_for_time(page, lambda t: abs(t - paused) > 2.0)
    time.sleep(0.5)
    assert readout_time(page) == scrubbed, "the time moved after scrubbing while paused"
    assert plot_cursor_times(page) == pytest.approx([scrubbed] * 3, abs=0.006)
    page.mouse.click(track["x"] + 1, track["y"] + 0.5 * track["height"])
    wait_for_time(page, lambda t: t < 0.05)
    # Software rendering is not pixel-stable (adaptive resolution): allow a margin.
    wait_for_pixels(page, lambda image: platform_moved(before, image) < MIN_PIXELS / 2)


def test_live_run_streams_into_the_viewer(browser, tmp_path):
    command = [
        *PUS6,
        "run",
        "paper-case1",
        "--duration",
        "10",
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
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.goto(viewer.url)
        seen = {wait_for_time(page, lambda t: t > 0.0, timeout=60)}
        while not any("the run is over" in line for line in viewer.output):
            seen.add(readout_time(page))
            time.sleep(0.1)
        assert len({t for t in seen if t is not None and t < 10.0}) >= 2, f"no progress seen during the run: {seen}"
        assert wait_for_time(page, lambda t: t == 10.0) == 10.0
        wait_for_pixels(page, lambda image: colour_mask(image, SLIDER_LOW, SLIDER_HIGH).sum() >= 100)
        page.close()


def test_export_plays_offline(browser, synthetic, tmp_path):
    out = tmp_path / "run.html"
    done = subprocess.run(
        [*PUS6, "view", str(synthetic), "--export", str(out), "--export-fps", "20"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "plays from file://" in done.stdout
    page = browser.new_page(viewport={"width": 1280, "height": 800})
    page.goto(out.as_uri())  # no server: everything is in the file
    first = wait_for_pixels(page, shows_platform, panel_width=0)
    wait_for_pixels(page, lambda image: platform_moved(first, image) > MIN_PIXELS, panel_width=0)
    page.close()
