"""Stopping a long run cleanly on Ctrl+C (SIGINT) or SIGTERM.

Inside ``with StopRequest() as stop:`` the first SIGINT or SIGTERM only records the signal;
a simulation loop that polls ``stop()`` between samples (``simulate(..., stop=stop)``,
``cosimulate(..., stop=stop)``) then ends after the sample it is on, and the caller writes
the samples recorded so far. Nothing is interrupted in the middle of a computation or of an
FMU call, so the record and the FMUs stay consistent. A second signal restores the
previous handlers and raises :class:`KeyboardInterrupt` at once (the way out of a run that
no longer polls).

The exit status of a command stopped by signal ``n`` is ``128 + n`` (:attr:`StopRequest.exit_status`),
the shell's convention: 130 for SIGINT, 143 for SIGTERM.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType

__all__ = ["StopRequest", "STOP_SIGNALS", "exit_status", "interrupted_reason", "INTERRUPTED"]

#: Signals that request a clean stop.
STOP_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM)


#: Start of the ``failure`` text of a run stopped on request (see :func:`interrupted_reason`).
INTERRUPTED = "interrupted"


def interrupted_reason(last_time: float | None) -> str:
    """The ``failure`` text of a run stopped on request after its sample at ``last_time`` (s)
    (None: before the first sample)."""
    if last_time is None:
        return f"{INTERRUPTED} before the first sample"
    return f"{INTERRUPTED} at t = {last_time:.6g} s"


def exit_status(signum: int) -> int:
    """Exit status of a process stopped by signal ``signum``: ``128 + signum`` (130 for SIGINT)."""
    return 128 + int(signum)


class StopRequest:
    """Context manager that turns SIGINT/SIGTERM into a flag polled by a simulation loop.

    Calling the object returns True once a stop was requested. Outside the main thread
    (where Python cannot install signal handlers) it installs nothing and never requests a
    stop; :meth:`request` still sets the flag by hand.

    Attributes
    ----------
    signal : signal.Signals or None
        The first stop signal received, None if none.
    """

    def __init__(self) -> None:
        self.signal: signal.Signals | None = None
        self._previous: dict[signal.Signals, object] = {}

    def __call__(self) -> bool:
        """True once a stop was requested."""
        return self.signal is not None

    def request(self, signum: int = signal.SIGINT) -> None:
        """Request a stop as if signal ``signum`` had arrived."""
        if self.signal is None:
            self.signal = signal.Signals(signum)

    @property
    def exit_status(self) -> int | None:
        """``128 + signal number`` after a stop request, else None."""
        return None if self.signal is None else exit_status(self.signal)

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.signal is None:
            self.request(signum)
            return
        self._restore()
        raise KeyboardInterrupt(f"second {signal.Signals(signum).name}")

    def _restore(self) -> None:
        for signum, handler in self._previous.items():
            # None: a handler installed outside Python; the default is the closest we can restore.
            signal.signal(signum, signal.SIG_DFL if handler is None else handler)
        self._previous.clear()

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread():
            for signum in STOP_SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(
        self, kind: type[BaseException] | None, value: BaseException | None, traceback: TracebackType | None
    ) -> None:
        self._restore()
