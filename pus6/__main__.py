"""``python -m pus6`` and the ``pus6`` command: :func:`pus6.cli.main` behind a guard for start-up.

Loading the command (numpy, numba, the modules of every subcommand: the imports below the
guard) takes a second or two. A Ctrl+C (SIGINT) meanwhile ends the process with exit status
130 and one line on stderr once the modules are loaded, not a KeyboardInterrupt traceback out
of some import; nothing has been written then. SIGINT is blocked while the modules load, so
the threads the libraries start meanwhile (numpy's BLAS threads) inherit it blocked and never
take a SIGINT meant for the main thread: :mod:`pus6.sweeps.cluster` relies on that to keep a
Ctrl+C that comes while a LocalCluster starts. From :func:`run` on, the command's own
handling applies (:mod:`pus6.cli.main`). ``import pus6`` loads none of this
(:func:`pus6.__getattr__`), so the guard is in place a few milliseconds after Python starts.

Under ``python -m pus6`` CPython (3.11, 3.12) ends the process by SIGINT (status -2 to a
parent) instead of with the command's 130 if a KeyboardInterrupt once left code run by a string
``exec``/``eval`` (``run_eval_code_obj`` flags it as unhandled even when a caller catches it;
``Py_RunMain`` checks the flag after the module returned). Imports meet such code all the time
(every dataclass's methods are made by ``exec``), so a Ctrl+C while the subcommands load could
end that way; :func:`run` clears the flag once the command has returned its status.
"""

import signal
import sys
from types import FrameType

__all__ = ["run"]


def _interrupted_while_starting(signum: int, frame: FrameType | None) -> None:
    print("pus6: interrupted while starting", file=sys.stderr)
    raise SystemExit(128 + signum)


def _guard() -> object:
    """Catch and block SIGINT (unless it is ignored: a background job of a shell); the handler before."""
    previous = signal.getsignal(signal.SIGINT)
    if previous is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, _interrupted_while_starting)
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    return previous


def _release(previous: object) -> None:
    """Unblock SIGINT (one that came meanwhile ends the process now) and restore its handler."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, previous)


_previous = _guard()
from .cli.main import main  # after the guard: the slow part of start-up

_release(_previous)


def _forget_caught_keyboard_interrupts() -> None:
    """Clear CPython's "unhandled KeyboardInterrupt" flag (module docstring): every string
    ``exec`` resets it when it starts. Harmless where the flag does not exist."""
    exec("pass", {})  # noqa: S102 (a constant string, for its side effect on the flag)


def run() -> int:
    """Run the ``pus6`` command (module docstring); its exit status."""
    status = main()
    _forget_caught_keyboard_interrupts()  # main returned: any KeyboardInterrupt was caught
    return status


if __name__ == "__main__":
    raise SystemExit(run())
