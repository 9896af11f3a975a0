"""``./run study``: which study scripts an invocation runs, with which options.

``./run study NAME [options]`` runs one study (a name of :data:`STUDIES`) with every option
passed to it. Without a name it runs them all in turn, and takes only these options:

* ``--quick``: only the control study's smoke test (the other studies have no quick form, so
  they do not run);
* ``--render-only``: every study rewrites its tables and figures from its saved data (the
  control, sensing, actuation and risk studies from ``docs/control-study.json``,
  ``docs/sensing-study.json``, ``docs/actuation-study.json`` and ``docs/risk-study.json``, the gait and robustness studies
  from their caches in ``build/``) and none simulates; a study whose data is missing stops with
  rc 2.

``--dry-run`` (anywhere) prints the commands, one a line, instead of running them.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: The studies, in the order ``./run study`` runs them.
STUDIES = ("control", "gait", "robustness", "sensing", "actuation", "risk", "assistance")
#: The options ``./run study`` takes without a study name.
ALL_OPTIONS = ("--quick", "--render-only")
USAGE = """\
usage: ./run study [--dry-run] [{names}] [options]

  ./run study                   the studies in turn ({order}; full runs)
  ./run study --quick           only the control study's smoke test (1-s runs, results/study-quick/)
  ./run study --render-only     every study rewrites its tables and figures from its saved data, none
                                simulates (control, sensing, actuation, risk: docs/NAME-study.json;
                                gait, robustness: their caches in build/, so only after they ran; missing
                                data stops with rc 2)
  ./run study NAME [options]    one study with its own options (listed below)
  --dry-run                     print the commands instead of running them

Without a study name no other option is taken: name the study it is for.""".format(
    names="|".join(STUDIES), order=", ".join(STUDIES))


class UsageError(ValueError):
    """An invocation ``./run study`` does not take."""


def script(study: str) -> str:
    """The script of ``study``, relative to the repository."""
    return f"studies/{study}_study.py"


def commands(args: Sequence[str]) -> list[list[str]]:
    """The commands ``./run study ARGS`` runs, in order (``--dry-run`` already removed).

    Raises
    ------
    UsageError
        For an option given without a study name other than those of :data:`ALL_OPTIONS`.
    """
    python = sys.executable
    if args and args[0] in STUDIES:
        return [[python, script(args[0]), *args[1:]]]
    unknown = [arg for arg in args if arg not in ALL_OPTIONS]
    if unknown:
        raise UsageError(
            f"{shlex.join(unknown)!r} needs a study name (./run study {'|'.join(STUDIES)} {unknown[0]} ...); "
            f"without one only {', '.join(ALL_OPTIONS)} and --dry-run are taken (./run study --help)"
        )
    if "--quick" in args:
        return [[python, script("control"), *args]]
    return [[python, script(study), *args] for study in STUDIES]


def show_help() -> int:
    """The usage above, then every study's own ``--help``."""
    print(USAGE, flush=True)
    for study in STUDIES:
        print(f"\n== ./run study {study} --help", flush=True)
        subprocess.run([sys.executable, script(study), "--help"], cwd=ROOT, check=True)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run (or with ``--dry-run`` print) the commands of ``./run study ARGV``; the first failing
    study's exit status stops the rest."""
    args = list(sys.argv[1:] if argv is None else argv)
    dry_run = "--dry-run" in args
    args = [arg for arg in args if arg != "--dry-run"]
    if args and args[0] in ("-h", "--help", "help"):
        return show_help()
    try:
        planned = commands(args)
    except UsageError as exc:
        print(f"./run study: error: {exc}", file=sys.stderr)
        return 2
    if dry_run:
        for command in planned:
            print(shlex.join(["python", *command[1:]]))
        return 0
    if len(planned) == 1:
        os.chdir(ROOT)
        os.execv(planned[0][0], planned[0])
    for command in planned:
        code = subprocess.run(command, cwd=ROOT, check=False).returncode
        if code != 0:
            return code
    return 0


if __name__ == "__main__":
    sys.exit(main())
