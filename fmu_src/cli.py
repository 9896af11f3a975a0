"""The FMU commands, plugged into ``pus6`` (entry point ``pus6.cli``: :func:`register`).

* ``pus6 fmu build`` – build the FMUs (pythonfmu or native) and their SSP from the installed
  sources (:mod:`fmu_src.build`), into ``build/fmu`` (``build/fmu-native``) of the current folder
  unless ``--out`` names another;
* ``pus6 fmu check DIR`` – fmpy's validation of every ``*.fmu`` in ``DIR``.

Only :mod:`argparse` and :mod:`pathlib` are imported here; pythonfmu, fmpy and CasADi load when
a command runs, so ``pus6 --help`` stays fast and works without the ``fmu`` extra.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fmu_src.options import add_build_arguments
from pus6 import Pus6Error
from pus6.cli.plugins import CliExtension

__all__ = ["FmuCommandError", "register", "run_fmu_build", "run_fmu_check"]

#: Exit status of ``pus6 fmu check`` when an FMU has problems.
EXIT_PROBLEMS = 1


class FmuCommandError(Pus6Error):
    """Bad input to ``pus6 fmu``: a missing folder, no FMU in it, a missing dependency."""


def register(cli: CliExtension) -> None:
    """Add ``fmu build`` and ``fmu check`` to ``pus6``."""
    fmu = cli.commands.add_parser(
        "fmu", help="build the FMUs (FMI 2.0, or 3.0 with --fmi 3) and their SSP, or check FMUs with fmpy",
        description="Build pus6's FMUs from the installed sources, or validate FMUs with fmpy.",
    )
    actions = fmu.add_subparsers(dest="fmu_command", required=True, metavar="ACTION")
    build = actions.add_parser(
        "build", help="build the scenario, controller and plant FMUs and the SSP that connects them",
        description="Build the FMI 2.0 co-simulation FMUs of pus6 (scenario, controller, plant) from the "
        "installed sources, validate each with fmpy, and write the SSP pus6_loop.ssp (when all three are "
        "built) and plant-holding-forces.csv (with the plant) beside them. --kind python: pythonfmu FMUs "
        "(need Python and pus6's dependencies where they run); --kind native: compiled C FMUs without Python "
        "(need gcc to build). --kind native --fmi 3: FMI 3.0 FMUs (co-simulation, and Model Exchange for the "
        "plant; no SSP). Needs the fmu extra: pip install 'pus6[fmu]'.",
    )
    add_build_arguments(build, "the current folder")
    build.set_defaults(handler=run_fmu_build)
    check = actions.add_parser(
        "check", help="validate every FMU in a folder with fmpy",
        description="Validate every *.fmu in DIR with fmpy (fmpy.validation.validate_fmu: the model description "
        "against the FMI schema and rules). Prints each FMU's problems; exit status 1 when any FMU has one.",
    )
    check.add_argument("folder", type=Path, metavar="DIR", help="folder holding the FMUs (e.g. build/fmu-native)")
    check.set_defaults(handler=run_fmu_check)


def _fmu_extra_missing(exc: ImportError) -> FmuCommandError:
    return FmuCommandError(f"building and checking FMUs needs the fmu extra: pip install 'pus6[fmu]' ({exc})")


def run_fmu_build(args: argparse.Namespace) -> int:
    """Handler of ``pus6 fmu build``: :func:`fmu_src.build.run_build` into the current folder's ``build/``."""
    try:
        from fmu_src.build import run_build  # pythonfmu, fmpy: optional (pus6[fmu])
    except ImportError as exc:
        raise _fmu_extra_missing(exc) from None
    return run_build(args, Path.cwd())


def run_fmu_check(args: argparse.Namespace) -> int:
    """Handler of ``pus6 fmu check``: 0 when every FMU in the folder validates, else 1 (problems on stderr)."""
    try:
        from fmpy.validation import validate_fmu  # fmpy: optional (pus6[fmu])
    except ImportError as exc:
        raise _fmu_extra_missing(exc) from None
    if not args.folder.is_dir():
        raise FmuCommandError(f"no folder {args.folder}")
    fmus = sorted(args.folder.glob("*.fmu"))
    if not fmus:
        raise FmuCommandError(f"no *.fmu in {args.folder}")
    failed = 0
    for fmu in fmus:
        problems = validate_fmu(str(fmu))
        if problems:
            failed += 1
            print(f"{fmu}: {len(problems)} problem(s):", *(f"  {p}" for p in problems), sep="\n", file=sys.stderr)
        else:
            print(f"{fmu}: no problems")
    if failed:
        print(f"pus6 fmu check: {failed} of {len(fmus)} FMU(s) in {args.folder} failed validation", file=sys.stderr)
        return EXIT_PROBLEMS
    return 0
