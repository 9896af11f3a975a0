"""Headless Chromium around the viewer, for its browser tests, its benchmark and screenshots.

Uses Debian's Chromium (``/usr/bin/chromium``, or ``$PUS6_CHROMIUM``) through Playwright's
Python package; it never downloads a browser (no ``playwright install``). WebGL runs on
SwiftShader (software), so a first frame takes seconds: wait for pixels, not for the DOM.

* :class:`ViewerProcess` – a viewer command (``pus6 view ...``) as a subprocess, waited for
  until it prints its URL, stopped on exit;
* :func:`launch`, :func:`open_page`, :func:`close_notification` – the browser and a page on
  the viewer, with viser's "software WebGL" notification closed;
* :func:`canvas_box`, :func:`scene_pixels`, :func:`colour_mask`, :func:`wait_for_pixels` – the
  3D canvas's box (left of the docked GUI panel), its screenshots as arrays and colour tests;
* :func:`readout_time`, :func:`wait_for_time`, :func:`plot_cursor_times` – the time the viewer's
  readout shows (now, or once it satisfies a test), and where the cursors of its uPlot charts
  are (from the page's uPlot objects); :func:`type_time` – type a time into the time slider's
  box; :func:`choose` – pick an option of a dropdown.
"""

from __future__ import annotations

import io
import os
import re
import subprocess
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from PIL import Image
from playwright.sync_api import TimeoutError as PlaywrightTimeout

__all__ = [
    "CHROMIUM",
    "LAUNCH_ARGS",
    "ViewerProcess",
    "launch",
    "open_page",
    "close_notification",
    "scene_pixels",
    "colour_mask",
    "wait_for_pixels",
    "readout_time",
    "wait_for_time",
    "type_time",
    "choose",
    "plot_cursor_times",
    "canvas_box",
    "PANEL_WIDTH",
]

CHROMIUM = Path(os.environ.get("PUS6_CHROMIUM", "/usr/bin/chromium"))
#: Flags that work for headless software WebGL (never ``--use-gl=swiftshader``: it disables WebGL).
LAUNCH_ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
)
#: Width (px) left out at the right edge of scene screenshots: None: the viewer's canvas box
#: (its panel is docked and does not cover the canvas); 0: the whole page (an HTML export).
PANEL_WIDTH = None
_URL = re.compile(r"http://[\w.\-]+:\d+")
_TIME = re.compile(r"t = (-?\d+\.\d+) s of")


class ViewerProcess:
    """Run a viewer command and wait until it prints its URL.

    Parameters
    ----------
    command : sequence of str
        The command, e.g. ``["pus6", "view", folder, "--port", "0"]``.
    timeout : float
        Seconds to wait for the URL.

    Attributes
    ----------
    url : str
        The ``http://host:port`` of the first line the command printed that starts with "pus6"
        and holds one.
    output : list of str
        Every line printed so far (stdout and stderr).
    """

    def __init__(self, command: Sequence[str], timeout: float = 60.0) -> None:
        self.output: list[str] = []
        self._process = subprocess.Popen(
            list(command),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        line = self.wait_for_line(lambda line: line.startswith("pus6") and _URL.search(line) is not None, timeout)
        self.url = _URL.search(line).group(0)

    def _read(self) -> None:
        for line in self._process.stdout:
            self.output.append(line.rstrip("\n"))

    def wait_for_line(self, predicate: Callable[[str], bool], timeout: float) -> str:
        """The first line printed that satisfies ``predicate``; RuntimeError after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for line in list(self.output):
                if predicate(line):
                    return line
            if self._process.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.05)
        raise RuntimeError("viewer command did not print the expected line; output:\n" + "\n".join(self.output))

    @property
    def peak_memory(self) -> float:
        """The command's peak resident memory so far (bytes, ``VmHWM`` of ``/proc``; Linux only)."""
        status = Path(f"/proc/{self._process.pid}/status").read_text()
        return 1024.0 * float(re.search(r"VmHWM:\s+(\d+) kB", status).group(1))

    def stop(self) -> None:
        """Interrupt the command (as Ctrl+C does), then kill it if it does not end."""
        if self._process.poll() is None:
            self._process.send_signal(2)  # SIGINT
            try:
                self._process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
        self._reader.join(timeout=5)

    def __enter__(self) -> ViewerProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def launch(playwright):
    """A headless Chromium from Debian's package (Playwright ``Browser``)."""
    return playwright.chromium.launch(executable_path=str(CHROMIUM), args=list(LAUNCH_ARGS))


def open_page(browser, url: str, width: int = 1280, height: int = 800):
    """A page on ``url`` once viser's GUI is there, its software-WebGL notification closed."""
    page = browser.new_page(viewport={"width": width, "height": height})
    page.goto(url)
    close_notification(page)
    return page


def close_notification(page) -> None:
    """Wait for viser's GUI and close its software-WebGL notification (after a load or a reload)."""
    page.get_by_text(re.compile("Playback|Software WebGL")).first.wait_for(timeout=60_000)
    try:
        page.locator(".mantine-Notification-closeButton").first.click(timeout=10_000)
    except PlaywrightTimeout:  # no notification (hardware WebGL): nothing to close
        pass


def canvas_box(page) -> dict[str, float]:
    """Box (px) of the page's largest canvas, the 3D view: ``x``, ``y``, ``width``, ``height``
    (even sizes, as video encoders want)."""
    box = page.evaluate(
        "() => { const c = [...document.querySelectorAll('canvas')].sort((a, b) => "
        "b.clientWidth * b.clientHeight - a.clientWidth * a.clientHeight)[0]; const r = c.getBoundingClientRect(); "
        "return {x: r.x, y: r.y, width: r.width, height: r.height}; }"
    )
    return {**box, "width": 2 * int(box["width"] // 2), "height": 2 * int(box["height"] // 2)}


def scene_pixels(page, panel_width: int | None = PANEL_WIDTH) -> np.ndarray:
    """Screenshot of the 3D region, (H, W, 3) uint8: the canvas box (``panel_width=None``), or
    the viewport without ``panel_width`` px at its right edge."""
    if panel_width is None:
        clip = canvas_box(page)
    else:
        size = page.viewport_size
        clip = {"x": 0, "y": 0, "width": size["width"] - panel_width, "height": size["height"]}
    return np.asarray(Image.open(io.BytesIO(page.screenshot(clip=clip))).convert("RGB"))


def colour_mask(image: np.ndarray, low: Sequence[int], high: Sequence[int]) -> np.ndarray:
    """Pixels whose R, G and B all lie within ``[low, high]`` (inclusive), (H, W) bool."""
    return np.all((image >= np.asarray(low)) & (image <= np.asarray(high)), axis=-1)


def wait_for_pixels(
    page, test: Callable[[np.ndarray], bool], timeout: float = 60.0, panel_width: int | None = PANEL_WIDTH
) -> np.ndarray:
    """Poll scene screenshots until ``test(image)`` holds; returns that image, or raises
    AssertionError after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        image = scene_pixels(page, panel_width)
        if test(image):
            return image
        if time.monotonic() > deadline:
            raise AssertionError(f"the 3D view did not show the expected pixels within {timeout} s")
        time.sleep(0.5)


def readout_time(page) -> float | None:
    """The time (s) the readout of the Playback panel shows, or None if it is not there yet."""
    match = _TIME.search(page.inner_text("body"))
    return float(match.group(1)) if match else None


def wait_for_time(page, predicate: Callable[[float], bool], timeout: float = 20.0) -> float:
    """Poll the readout until ``predicate(t)``; returns that time (s), or raises AssertionError."""
    deadline = time.monotonic() + timeout
    t = None
    while time.monotonic() < deadline:
        t = readout_time(page)
        if t is not None and predicate(t):
            return t
        time.sleep(0.2)
    raise AssertionError(f"readout never satisfied the condition; last t = {readout_time(page)!r} ({t!r} before)")


def type_time(page, t: float) -> None:
    """Type a time (s) into the time slider's box."""
    box = page.locator(".mantine-NumberInput-input").first
    box.fill(f"{t:g}")
    box.press("Enter")


def choose(page, current: str, option: str) -> None:
    """Pick ``option`` in the dropdown that shows ``current``."""
    page.locator(f'input:visible[value="{current}"]').first.click()
    page.get_by_role("option", name=option, exact=True).click()


def plot_cursor_times(page) -> list[float]:
    """Per uPlot chart of the page, the time (s) of its cursor (the "now" series at its top)."""
    return page.evaluate(
        """() => Object.values(window.__viserTestpoints?.uplots ?? {}).map(({chart}) => {
            const now = chart.data[chart.data.length - 1];
            const top = now.findIndex((value) => value === 1);
            return top < 0 ? null : chart.data[0][top];
        })"""
    )
