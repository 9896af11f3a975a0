"""The constants in the prose of docs/assistance.md are the code's, to their printed digits (the measured
results are the study's generated blocks, checked by tests/test_assistance_study.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_docs_numbers import prose

from pus6.interaction import AssistanceParameters, ChildParameters, ForceSensorParameters, HarnessParameters
from pus6.interaction.child import HAT_FRACTION, STRENGTH_BLEND
from pus6.interaction.phase import DAMPING_RATIO
from pus6.results.interaction_metrics import BAND_STRIDE_SHARE
from pus6.scenario import load_scenario
from viewer.scene import INTERACTION_SCALE

PAGE = prose("docs/assistance.md")
CHILD = ChildParameters()


def _in_page(*texts: str) -> None:
    for text in texts:
        assert text in PAGE, text


def test_the_child_model_constants():
    _in_page(f"HAT: {HAT_FRACTION:.3f} of the body mass", f"{CHILD.mass:.1f} kg for the 25.3 kg 7-year-old",
             "`{:.2f}, {:.2f}, {:.2f} kg m²`".format(*CHILD.inertia), f"`f_c = {CHILD.frequency:g} Hz`",
             f"`ζ = {CHILD.damping_ratio:g}`", f"blended over {STRENGTH_BLEND:g} s")


def test_the_harness_sensor_and_admittance_constants():
    harness, sensor, assistance = HarnessParameters(), ForceSensorParameters(), AssistanceParameters()
    _in_page(f"`K_h` = {harness.stiffness[0]:g} N/m and {harness.stiffness[3]:g} N m/rad",
             f"`D_h` = {harness.damping[0]:g} N s/m and {harness.damping[3]:g} N m s/rad",
             f"white noise ({sensor.force_noise_std:g} N, {sensor.moment_noise_std:g} N m)",
             f"low-pass of {sensor.cutoff:g} Hz",
             f"`M_a` = {assistance.admittance_mass[0]:g} kg, {assistance.admittance_mass[3]:g} kg m²",
             f"`D_a` = {assistance.admittance_damping[0]:g} N s/m, {assistance.admittance_damping[3]:g} N m s/rad",
             f"a stride counts when {100 * BAND_STRIDE_SHARE:g} % of its samples are in",
             f"{1e3 * INTERACTION_SCALE:g} mm per newton")
    assert DAMPING_RATIO == pytest.approx(0.7)


def test_the_built_ins_are_as_the_page_describes():
    transparent = load_scenario("gait-td-7y-transparent")
    aan = load_scenario("gait-cp-7y-aan").child.child
    speedup = load_scenario("gait-td-7y-speedup")
    assert transparent.child.assistance.mode == "transparent" and transparent.child.gait.variability.seed == 1
    sag = np.asarray(aan.sag)
    assert (aan.strength, aan.strength_after, aan.strength_time) == (0.5, 1.0, 30.0)
    _in_page(f"sag {math.degrees(sag[3]):.0f}° anterior tilt, {-math.degrees(sag[5]):.0f}° pelvic drop, "
             f"{-100 * sag[1]:.0f} cm lower; 100 % from {aan.strength_time:g} s",
             f"cadence +{100 * (speedup.child.gait.variability.factor - 1):.0f} % at "
             f"{speedup.child.gait.variability.time:g} s")
    for scenario in (transparent, speedup, load_scenario("gait-cp-7y-aan")):
        assert scenario.child.force_limit == 40.0 and scenario.plant().params.payload_mass == 1.5
    _in_page("a 1.5 kg brace as the platform's payload", "`interaction_force_max = 40 N`")
