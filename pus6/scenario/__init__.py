"""Scenarios: everything one closed-loop run needs, read from a TOML file (:mod:`~pus6.scenario.model`).

The built-in scenarios (the paper's Section 5.2 cases and the gait presets) are the TOML files
of ``pus6/scenario/builtin``.
"""

from .model import BUILTIN_DIR, CONTROLLER_KINDS, MODES, Scenario, builtin_scenarios, load_scenario

__all__ = ["Scenario", "load_scenario", "builtin_scenarios", "CONTROLLER_KINDS", "MODES", "BUILTIN_DIR"]
