"""The runs of the gait study (studies/gait_study.py): presets, controllers, sensing and payload models.

:class:`RunSpec` names one run; :func:`plan` lists them all. :mod:`gait_study` simulates them,
:mod:`gait_render` writes the tables, figures and the section of docs/gait.md.
"""

from __future__ import annotations

import copy
import dataclasses

from pus6.scenario import Scenario, load_scenario
from pus6.sweeps.spec import apply_values

PRESETS = ("gait-td-7y", "gait-cp-7y", "gait-fast-12y")
CONTROLLERS = ("digital-ade-nftsm", "ade-nftsm", "nftsm", "computed-torque", "smc")
PROPOSED = "digital-ade-nftsm"
SENSING = {"ideal": True, "encoders": False}  # ideal: the [sensing] table replaced by ideal = true
PAYLOAD = {"known": 1.0, "unknown": None}  # payload.known_fraction; None: the scenario's own (0.8)
AXES = (("lateral", "mm"), ("vertical", "mm"), ("anteroposterior", "mm"),
        ("tilt", "deg"), ("rotation", "deg"), ("obliquity", "deg"))
ANGLES = ("tilt", "rotation", "obliquity")


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run of the study: preset, controller, sensing model and payload model (names)."""

    preset: str
    controller: str
    sensing: str
    payload: str

    def scenario(self, duration: float) -> Scenario:
        """The resolved scenario of this run, ``duration`` s long."""
        base = load_scenario(self.preset).with_overrides(controller=self.controller, duration=duration)
        if SENSING[self.sensing]:  # exact state feedback takes no encoder settings
            data = {**copy.deepcopy(base.data), "sensing": {"ideal": True}}
            base = Scenario(data, base.source, base.base_dir, base.text, {**base.overrides, "sensing": "ideal"})
        known = PAYLOAD[self.payload]
        return base if known is None else apply_values(base, {"payload.known_fraction": known})


def plan() -> list[RunSpec]:
    """Every run of the study, presets outermost."""
    return [RunSpec(p, c, s, m) for p in PRESETS for c in CONTROLLERS for s in SENSING for m in PAYLOAD]
