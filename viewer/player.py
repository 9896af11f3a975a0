"""The playback clock: play/pause, seek, speed and loop, ticking on its own thread.

Each tick (at :data:`FRAME_RATE` per second) advances the playback time by the wall time
elapsed times the speed, wraps or stops at the end, and calls ``show(index)`` with the
recording's sample at that time whenever it changed (or a redraw was asked for). While
following a live run, the time stays on the newest sample. :attr:`Player.frames` counts the
frames shown (the benchmark reads it); :meth:`Player.settle` waits until what was asked for
(a seek, a redraw) is on screen, for scripts and tests that read the scene after a seek.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Callable

from .recording import Recording

__all__ = ["Player", "FRAME_RATE", "SPEEDS"]

#: Ticks per second of the playback thread.
FRAME_RATE = 40.0
#: Playback speeds offered (-).
SPEEDS = (0.1, 0.25, 0.5, 1.0, 2.0, 5.0)


class Player:
    """Plays a recording by calling ``show(index)`` from a background thread.

    Parameters
    ----------
    recording : Recording
        What to play (may grow while playing, in a live run).
    show : callable
        ``show(index)`` displays sample ``index``; called from the player thread only.
    follow_live : bool
        Start by staying on the newest sample (a live run); play, pause and seek end that.
    """

    def __init__(self, recording: Recording, show: Callable[[int], None], follow_live: bool = False) -> None:
        self.recording = recording
        self._show = show
        self._lock = threading.Lock()
        self._drawn = threading.Condition()
        self._asked = 1  # the first frame, seeks and redraws asked for (under _lock)
        self._done = 0  # how many of them are on screen (under _drawn)
        self._time = recording.start
        self._playing = False
        self._redraw = True
        self.speed = 1.0
        self.loop = True
        self.follow_live = follow_live
        self.frames = 0
        self._shown: int | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="viewer-player", daemon=True)

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> float:
        """Current playback time (s)."""
        return self._time

    @property
    def playing(self) -> bool:
        """Whether the clock runs."""
        return self._playing

    def play(self) -> None:
        """Start (from the beginning when at the end and not looping)."""
        with self._lock:
            if self._time >= self.recording.end:
                self._time = self.recording.start
            self._playing = True
            self.follow_live = False

    def pause(self) -> None:
        """Stop the clock where it is."""
        with self._lock:
            self._playing = False
            self.follow_live = False

    def toggle(self) -> None:
        """Play if paused, pause if playing."""
        (self.pause if self._playing else self.play)()

    def seek(self, t: float) -> None:
        """Jump to the sample nearest to time ``t`` (s) (a typed 5.1 lands on the sample at 5.1
        even if it is stored as 5.1000000001); leaves live following."""
        if not len(self.recording):
            return
        index = self.recording.nearest_index(float(t))
        with self._lock:
            self._time = self.recording.sample(index).t
            self.follow_live = False
            self._redraw = True
            self._asked += 1

    def step(self, frames: int) -> None:
        """Pause and move ``frames`` samples forward (negative: back), clipped to the recording."""
        if not len(self.recording):
            return
        index = self.recording.nearest_index(self._time) + int(frames)
        self.pause()
        self.seek(self.recording.sample(min(max(index, 0), len(self.recording) - 1)).t)

    def redraw(self) -> None:
        """Show the current sample again at the next tick (e.g. after the scales changed)."""
        with self._lock:
            self._redraw = True
            self._asked += 1

    def settle(self, timeout: float = 30.0) -> None:
        """Wait until every seek and redraw asked for so far has been drawn (its ``show`` returned).

        Parameters
        ----------
        timeout : float
            Longest wait (s).

        Raises
        ------
        TimeoutError
            When the player thread has not drawn them within ``timeout`` (e.g. it is not started).
        """
        with self._lock:
            asked = self._asked
        with self._drawn:
            if not self._drawn.wait_for(lambda: self._done >= asked, timeout):
                raise TimeoutError(f"the player did not draw the asked-for sample within {timeout} s")

    # ------------------------------------------------------------------ thread
    def start(self) -> None:
        """Start the player thread."""
        self._thread.start()

    def stop(self) -> None:
        """Stop the player thread and wait for it."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()

    def _advance(self, elapsed: float) -> None:
        """Move the clock by ``elapsed`` wall seconds."""
        start, end = self.recording.start, self.recording.end
        with self._lock:
            if self.follow_live:
                self._time = end
            elif self._playing:
                self._time += elapsed * self.speed
                if self._time > end:
                    if self.loop and end > start:
                        self._time = start + (self._time - start) % (end - start)
                    else:
                        self._time, self._playing = end, False

    def _run(self) -> None:
        period = 1.0 / FRAME_RATE
        last = time.perf_counter()
        while not self._stop.wait(max(0.0, last + period - time.perf_counter())):
            now = time.perf_counter()
            self._advance(now - last)
            last = now
            if not len(self.recording):
                continue
            with self._lock:
                index = self.recording.index_at(self._time)
                if index == self._shown and not self._redraw:
                    continue
                self._redraw = False
                self._shown = index
                asked = self._asked
            try:
                self._show(index)
            except Exception:  # keep playing; the traceback tells what went wrong
                traceback.print_exc()
            self.frames += 1
            with self._drawn:
                self._done = asked
                self._drawn.notify_all()
