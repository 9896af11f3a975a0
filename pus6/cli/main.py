"""The ``pus6`` command line (also ``python -m pus6``).

Each subcommand is one module of :mod:`pus6.cli` with an ``add_<name>_command`` function that
registers its parser and sets ``handler`` to the function that runs it; :data:`COMMANDS` lists
them (options several commands share: :mod:`pus6.cli.common`; progress bars:
:mod:`pus6.cli.progress`). A handler takes the parsed arguments and returns the exit status.
Errors pus6 raises on purpose (bad files, unreachable poses, ...) and failures to write output
become a one-line message on stderr and exit status 2, without a traceback. Output folders are
checked before the work starts and never overwritten silently (:mod:`pus6.results.folders`,
option ``--overwrite``).

Subcommands:

* ``inverse-dynamics`` (:mod:`pus6.cli.inverse_dynamics`): the paper's Section 5.1 (or a user
  trajectory): actuator forces, CSV files, Figures 3 and 4 and a summary table.
* ``run`` (:mod:`pus6.cli.run`): a closed-loop scenario (built-in ``paper-case1``/``paper-case2``
  of Section 5.2, or a TOML file): a results folder (:mod:`pus6.results`) and a metrics table
  next to the paper's reported numbers. Exit status 1 when the run stopped early (results still
  written). Ctrl+C (SIGINT) or SIGTERM stops the run cleanly between two samples
  (:mod:`pus6.sim.interrupt`): the results up to the last sample are written and the exit status
  is 130 (SIGINT) or 143 (SIGTERM), ``128 +`` the signal number as in the shell.
* ``workspace`` (:mod:`pus6.cli.workspace`): workspace and singularity maps around a centre
  pose, and the margins along a scenario (docs/workspace.md).
* ``sweep`` (:mod:`pus6.cli.sweep`): a scenario over axes of parameters on a dask cluster, into
  one results table (:mod:`pus6.sweeps`, docs/sweeps.md); ``tune`` (:mod:`pus6.cli.tune`): a
  search of controller design parameters on the same machinery, robust over perturbed plants,
  with its Pareto front.

Installed command plugins (:mod:`pus6.cli.plugins`, entry-point group ``pus6.cli``) add further
subcommands, and options and observers of ``run``: e.g. the browser viewer's ``view``,
``meshes`` and ``run --view``.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from importlib.metadata import PackageNotFoundError, version

from .. import __version__
from ..errors import Pus6Error
from .common import EXIT_INTERRUPTED, EXIT_USAGE
from .inverse_dynamics import add_inverse_dynamics_command
from .plugins import CliExtension, load_plugins
from .run import add_run_command
from .sweep import add_sweep_command
from .tune import add_tune_command
from .workspace import add_workspace_command

__all__ = ["main", "build_parser", "COMMANDS"]

#: Functions that register the subcommands, in the order ``pus6 --help`` lists them.
COMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    add_inverse_dynamics_command, add_run_command, add_workspace_command, add_sweep_command, add_tune_command,
)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``pus6`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0 on success, 2 on an error in the input (message on stderr), 130 or
        143 after Ctrl+C or SIGTERM (also while the parser and the plugins load).
    """
    try:
        args = build_parser().parse_args(argv)  # loads the command plugins too
    except KeyboardInterrupt:
        print("pus6: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    try:
        with _warnings_as_lines(args.command):
            status = args.handler(args)
    except (Pus6Error, OSError) as exc:
        print(f"pus6 {args.command}: error: {exc}", file=sys.stderr)
        status = EXIT_USAGE
    except KeyboardInterrupt:
        print(f"pus6 {args.command}: interrupted", file=sys.stderr)
        status = EXIT_INTERRUPTED
    if getattr(args, "fmu", False):
        # pythonfmu 0.7.0 can abort the process at interpreter exit (a use-after-free in its
        # finalizePythonInterpreter destructor) after the work is done: leave without it.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    return status


@contextlib.contextmanager
def _warnings_as_lines(command: str) -> Iterator[None]:
    """Show pus6's own warnings (:mod:`pus6.errors`) as ``pus6 <command>: warning: ...`` lines on
    stderr, as the command's other messages, instead of Python's ``file:line: Category:`` form."""
    python_form = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):  # warnings.showwarning signature
        if category.__module__ == Pus6Error.__module__:
            print(f"pus6 {command}: warning: {message}", file=sys.stderr if file is None else file)
        else:
            python_form(message, category, filename, lineno, file, line)

    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = python_form


def installed_version() -> str:
    """The version of the installed pus6 distribution (its metadata), or ``pus6.__version__`` marked
    "not installed" when pus6 runs from a source tree that no installation describes."""
    try:
        return version("pus6")
    except PackageNotFoundError:
        return f"{__version__} (not installed)"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``pus6`` with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="pus6",
        description="Simulation and control toolkit for the 6-PUS pelvis-support parallel mechanism "
        "(Niu et al., Electronics 2025, 14, 1111). SI units throughout.",
    )
    parser.add_argument("--version", action="version", version=f"pus6 {installed_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add_command in COMMANDS:
        add_command(commands)
    run_parser = commands.choices["run"]
    extension = CliExtension(commands=commands, run_parser=run_parser)
    load_plugins(extension)
    run_parser.set_defaults(run_observers=tuple(extension.run_observers))
    return parser
