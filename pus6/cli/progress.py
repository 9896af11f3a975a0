"""Progress bars of the long commands on a text stream (normally stderr).

:class:`ProgressBar` shows the completed fraction of one computation (``pus6 run``,
``pus6 workspace``); :class:`SweepProgress` drives one with the count of runs done and
failed of ``pus6 sweep`` and ``pus6 tune``.
"""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO

__all__ = ["ProgressBar", "SweepProgress"]


class ProgressBar:
    """Progress of a long computation on a text stream (normally stderr).

    Call it with the completed fraction (0..1) and :meth:`close` it at the end. On a
    terminal one line is redrawn (at most every 0.1 s); elsewhere (a log file, a pipe) a new
    line is written at every further 10 %.

    Parameters
    ----------
    label : str
        Text in front of the bar (may be changed between calls).
    stream : text stream, optional
        Where to write; default ``sys.stderr``.
    """

    WIDTH = 30
    REDRAW_INTERVAL = 0.1  # s

    def __init__(self, label: str, stream: TextIO | None = None) -> None:
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.start = time.monotonic()
        self.fraction = 0.0
        self._drawn_at = -math.inf  # s since start (terminal)
        self._written: float | None = None  # fraction of the last line written (elsewhere)
        self.seconds_left: float | None = None

    def __call__(self, fraction: float, seconds_left: float | None = None) -> None:
        """Show ``fraction`` done; ``seconds_left`` (s) the caller's estimate of the time left
        (NaN: none yet), by default the elapsed time extrapolated over the fraction."""
        self.fraction = min(max(float(fraction), 0.0), 1.0)
        self.seconds_left = seconds_left
        if self.tty:
            now = time.monotonic() - self.start
            if now - self._drawn_at >= self.REDRAW_INTERVAL:
                self._drawn_at = now
                self.stream.write("\r" + self._line())
                self.stream.flush()
        elif self._written is None or int(10 * self.fraction) > int(10 * self._written):
            self._write_line()

    def close(self) -> None:
        """Show the last fraction reported and end the line."""
        if self.tty:
            self.stream.write("\r" + self._line() + "\n")
        elif self._written != self.fraction:
            self._write_line()
        self.stream.flush()

    def _write_line(self) -> None:
        self._written = self.fraction
        self.stream.write(self._line() + "\n")

    def _line(self) -> str:
        fraction = self.fraction
        filled = round(self.WIDTH * fraction)
        elapsed = time.monotonic() - self.start
        estimate = self.seconds_left
        if estimate is None:
            estimate = elapsed * (1.0 - fraction) / fraction if fraction > 0.0 else math.nan
        left = f", ~{estimate:.0f} s left" if fraction < 1.0 and math.isfinite(estimate) else ""
        bar = "#" * filled + "." * (self.WIDTH - filled)
        return f"{self.label} [{bar}] {100.0 * fraction:3.0f}% {elapsed:.1f} s elapsed{left}"


class SweepProgress:
    """The progress bar of ``pus6 run`` with the count of runs done and failed as its label, and
    the time left from the rate of the rows since the first one (the cluster's start and the
    first runs' loading of the compiled kernels do not count)."""

    def __init__(self) -> None:
        self.bar = ProgressBar("sweep")
        self._finished = 0
        self._first: tuple[float, int] | None = None  # (time, rows) at the first row of this bar

    def __call__(self, finished: int, failed: int, total: int) -> None:
        """Show ``finished`` of ``total`` runs done, ``failed`` of them not ok; a count lower than
        the last one starts a new bar (the next sweep of several, as in ``pus6 tune``)."""
        if finished < self._finished:
            self.bar.close()
            self.bar = ProgressBar("sweep")
            self._first = None
        self._finished = finished
        now = time.monotonic()
        if self._first is None:
            self._first = (now, finished)
        since, rows = now - self._first[0], finished - self._first[1]
        left = since / rows * (total - finished) if rows > 0 else math.nan
        self.bar.label = f"sweep: {finished}/{total} runs, {failed} failed"
        self.bar(finished / total if total else 1.0, left)

    def close(self) -> None:
        """End the current bar's line."""
        self.bar.close()
