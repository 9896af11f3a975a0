"""Command plugins of the ``pus6`` command line, found through package entry points.

Other packages extend ``pus6`` without pus6 importing them (imports point one way: a plugin
depends on pus6, never the reverse). A plugin declares an entry point in the group
:data:`ENTRY_POINT_GROUP`, e.g. in its ``pyproject.toml``::

    [project.entry-points."pus6.cli"]
    viewer = "viewer.cli:register"

The object named is a function ``register(cli: CliExtension) -> None``. Through the
:class:`CliExtension` it may

* add subcommands: ``cli.commands.add_parser(...)``, then ``set_defaults(handler=...)``
  exactly like the built-in commands (a handler takes the parsed arguments and returns
  the exit status);
* add options to ``pus6 run``: ``cli.run_parser.add_argument(...)``;
* watch runs: ``cli.add_run_observer(factory)``, where ``factory(args, scenario)`` returns a
  :class:`RunObserver` for this run, or None to stay out of it. An observer with a method
  ``start(stop)`` has it called before the simulation with the run's stop request (a callable,
  True once Ctrl+C or SIGTERM arrived); it may block, e.g. until a browser tab is ready, and
  returns once ``stop()`` is True.

A plugin that fails to load is reported on stderr and skipped; pus6 itself keeps working.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable, Mapping
from importlib.metadata import entry_points
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from ..scenario import Scenario
    from ..sim.simulation import SimulationResult

__all__ = ["ENTRY_POINT_GROUP", "CliExtension", "RunObserver", "RunObserverFactory", "load_plugins"]

#: Entry-point group of the ``pus6`` command plugins.
ENTRY_POINT_GROUP = "pus6.cli"


class RunObserver(Protocol):
    """Watches one ``pus6 run``: every recorded sample, then the written results folder."""

    def sample(self, t: float, values: Mapping[str, np.ndarray]) -> None:
        """One recorded sample: time (s) and values by signal name (:data:`pus6.sim.simulation.SIGNALS`)."""

    def finish(self, result: SimulationResult, folder: Path) -> None:
        """The run ended (completed or stopped early) and its results folder is written."""


#: ``factory(args, scenario)``: an observer for this run, or None.
RunObserverFactory = Callable[[argparse.Namespace, "Scenario"], "RunObserver | None"]


@dataclasses.dataclass
class CliExtension:
    """What a plugin's ``register`` function may extend.

    Attributes
    ----------
    commands : argparse._SubParsersAction
        The subcommands of ``pus6``; ``commands.add_parser(name, ...)`` adds one.
    run_parser : argparse.ArgumentParser
        The parser of ``pus6 run``, for extra options.
    run_observers : list of callable
        Observer factories of ``pus6 run`` (see :meth:`add_run_observer`).
    """

    commands: argparse._SubParsersAction
    run_parser: argparse.ArgumentParser
    run_observers: list[RunObserverFactory] = dataclasses.field(default_factory=list)

    def add_run_observer(self, factory: RunObserverFactory) -> None:
        """Have ``pus6 run`` call ``factory(args, scenario)`` before simulating and feed the
        observer it returns (if not None)."""
        self.run_observers.append(factory)


def load_plugins(extension: CliExtension) -> None:
    """Call the ``register`` function of every installed ``pus6.cli`` plugin.

    A plugin that cannot be imported or whose ``register`` raises is reported on stderr
    (one line naming it) and skipped.
    """
    for entry_point in entry_points(group=ENTRY_POINT_GROUP):
        try:
            entry_point.load()(extension)
        except Exception as exc:  # a broken plugin must not break pus6
            print(
                f"pus6: warning: command plugin {entry_point.name!r} ({entry_point.value}) was skipped: "
                f"{type(exc).__name__}: {exc}",
                file=sys.stderr,
            )
