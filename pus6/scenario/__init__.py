"""Scenarios: everything one closed-loop run needs, read from a TOML file.

:mod:`~pus6.scenario.reader` parses the TOML and reads every table into checked settings (the
schema is its docstring); :mod:`~pus6.scenario.model` holds :class:`Scenario`, built on those
settings, and :func:`load_scenario`. The built-in scenarios (the paper's Section 5.2 cases and
the gait presets) are the TOML files of ``pus6/scenario/builtin``.
"""

from .model import BUILTIN_DIR, CoSimulationSetup, Scenario, builtin_scenarios, load_scenario
from .reader import CONTROLLER_KINDS, MODES

__all__ = [
    "Scenario", "CoSimulationSetup", "load_scenario", "builtin_scenarios", "CONTROLLER_KINDS", "MODES", "BUILTIN_DIR",
]
