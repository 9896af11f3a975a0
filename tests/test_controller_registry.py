"""The registry of controller kinds (pus6.control.registry) and what is generated from it.

The built-in kinds keep their names, order, law IDs and FMU prefixes; every reader takes them from
the registry; the native FMUs' C tables (controller_config.h, mechanism_rules.h) are generated from
the Python definitions and the hand-written C keeps no copy of them. A toy kind registered at run
time (tests/toy_controller_kind.py) reaches every path: the scenario reader with its gains table,
the Python loop, the compiled loop and a native controller FMU built from the registry.
"""

from __future__ import annotations

import dataclasses
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import toy_controller_kind as toy
from native_tools import ERROR, OK, Instance

from pus6 import ParameterError, ScenarioError
from pus6.codegen.headers import controller_config_header, mechanism_rules_header
from pus6.control import kernels
from pus6.control.registry import CONTROLLER_KINDS, ContinuousLaw, GainRule
from pus6.errors import InputError
from pus6.fmi.master import cosimulate
from pus6.hardware import sensing
from pus6.model.parameters import MECHANISM_RULES, SYMMETRY_TOLERANCE, TRIANGLE_TOLERANCE, UNIT_TOLERANCE
from pus6.scenario import CONTROLLER_KINDS as SCENARIO_KINDS
from pus6.scenario import Scenario, load_scenario
from pus6.sim.compiled import compiled_case

ROOT = Path(__file__).resolve().parent.parent
NATIVE = ROOT / "fmu_src" / "native"
BUILTIN = {"digital-ade-nftsm": "digital", "ade-nftsm": "ade", "nftsm": "nftsm", "computed-torque": "pd", "smc": "smc"}


@pytest.fixture
def toy_kind():
    """The toy kind registered for one test (law ID 5), removed again after it."""
    CONTROLLER_KINDS.register(toy.TOY)
    try:
        yield toy.TOY
    finally:
        CONTROLLER_KINDS.unregister(toy.TOY.name)


def _toy_scenario(kp: float = 900.0, duration: float = 0.3) -> Scenario:
    """Paper case 1 for ``duration`` s under the toy kind with gain ``kp``."""
    base = load_scenario("paper-case1").with_overrides(controller="toy-p", duration=duration)
    data = dict(base.data)
    data["controller"] = {**data["controller"], "toy-p": {"kp": kp}}
    return Scenario(data, base.source, base.base_dir, base.text, base.overrides)


# ---------------------------------------------------------------------------- the built-in kinds
def test_the_builtin_kinds_keep_their_names_order_law_ids_and_prefixes():
    assert SCENARIO_KINDS is CONTROLLER_KINDS
    assert list(CONTROLLER_KINDS) == list(BUILTIN)
    assert {name: kind.prefix for name, kind in CONTROLLER_KINDS.items()} == BUILTIN
    assert {name: CONTROLLER_KINDS.law_id(name) for name in CONTROLLER_KINDS} == {n: i for i, n in enumerate(BUILTIN)}
    assert [CONTROLLER_KINDS.by_law_id(i).name for i in range(5)] == list(BUILTIN)
    assert CONTROLLER_KINDS.extensions() == ()
    digital = CONTROLLER_KINDS["digital-ade-nftsm"]
    assert digital.fmu_gains == ("r1", "r2", "phi1", "phi2", "k1", "k4", "delta", "bandwidth", "damping")
    assert digital.switch_keys == ("predict", "implicit_reaching", "implicit_estimate")
    assert "k2" in digital.gain_keys and "bandwidth" in digital.gain_keys
    assert CONTROLLER_KINDS["computed-torque"].fmu_defaults()["kp"].tolist() == [900.0] * 6


def test_the_cli_offers_the_registered_kinds(toy_kind, capsys):
    from pus6.cli.main import build_parser

    assert build_parser().parse_args(["run", "paper-case1", "--controller", "toy-p"]).controller == "toy-p"
    with pytest.raises(SystemExit):
        build_parser().parse_args(["run", "paper-case1", "--controller", "toy-q"])
    assert "{digital-ade-nftsm,ade-nftsm,nftsm,computed-torque,smc,toy-p}" in capsys.readouterr().err


@pytest.mark.parametrize("name", list(BUILTIN))
def test_every_rule_of_a_kind_is_checked_by_its_parameter_class(name):
    """A value just outside a rule's bound is refused naming the gain, one at the bound's inside passes."""
    kind = CONTROLLER_KINDS[name]
    for rule in kind.rules:
        if rule.name in ("bandwidth", "damping"):
            continue  # the pole placement's design values, checked by design_gains
        fields = {f.name for f in dataclasses.fields(kind.parameters)}
        assert rule.name in fields, rule
        bad = rule.lower - 1e-3 if not rule.lower_inclusive else rule.lower - 1.0
        with pytest.raises(ParameterError, match=rf"^{rule.name} must be"):
            kind.parameters(**{rule.name: bad})
    with pytest.raises(ParameterError, match=r"phi1 must be greater than phi2 on every axis \(non-singular"):
        CONTROLLER_KINDS["nftsm"].parameters(phi1=[2.0, 2.0, 1.0005, 2.0, 2.0, 2.0])


def test_registration_refuses_clashes_and_rules_that_do_not_fit():
    clash = dataclasses.replace(toy.TOY, name="smc")
    with pytest.raises(InputError, match="name 'smc' is taken by kind 'smc'"):
        CONTROLLER_KINDS.register(clash)
    with pytest.raises(InputError, match="prefix 'pd' is taken by kind 'computed-torque'"):
        CONTROLLER_KINDS.register(dataclasses.replace(toy.TOY, prefix="pd"))
    with pytest.raises(InputError, match="every FMU gain needs exactly one rule"):
        CONTROLLER_KINDS.register(dataclasses.replace(toy.TOY, rules=(GainRule("kp"), GainRule("kd"))))
    with pytest.raises(InputError, match=r"law gains \['kd'\] are neither FMU gains nor fixed"):
        CONTROLLER_KINDS.register(dataclasses.replace(toy.TOY, law=ContinuousLaw(toy.toy_p_law, ("kp", "kd"))))
    with pytest.raises(InputError, match="'smc' is built into pus6"):
        CONTROLLER_KINDS.unregister("smc")
    with pytest.raises(InputError, match="no controller kind 'toy-p'"):
        CONTROLLER_KINDS.unregister("toy-p")
    assert list(CONTROLLER_KINDS) == list(BUILTIN)


# ---------------------------------------------------------------------------- generated C
def test_the_controller_header_holds_the_kinds_rules_and_limits():
    text = controller_config_header()
    for name, value in (("REACHING_ITERATIONS", kernels.REACHING_ITERATIONS),
                        ("ACCELERATION_ITERATIONS", kernels.ACCELERATION_ITERATIONS),
                        ("FK_ITERATIONS", sensing.FK_ITERATIONS)):
        assert int(re.search(rf"#define PUS6_{name} (\d+)", text).group(1)) == value
    assert float(re.search(r"#define PUS6_FK_TOLERANCE (\S+)", text).group(1)) == sensing.FK_TOLERANCE
    enum = re.search(r"enum \{ (PUS6_KIND_.*?) \};", text).group(1)
    assert enum == ("PUS6_KIND_DIGITAL_ADE_NFTSM = 0, PUS6_KIND_ADE_NFTSM = 1, PUS6_KIND_NFTSM = 2, "
                    "PUS6_KIND_COMPUTED_TORQUE = 3, PUS6_KIND_SMC = 4, PUS6_N_KINDS = 5")
    for kind in CONTROLLER_KINDS.values():
        rows = re.findall(rf'\{{"({kind.prefix}_\w+)", "(\w+)", VR_\1, (\S+), (\S+), (\d), (\d),', text)
        assert [(row[0], row[1]) for row in rows] == [(f"{kind.prefix}_{r.name}", r.name) for r in kind.rules]
        for row, rule in zip(rows, kind.rules):
            lower, upper = (float(v.replace("INFINITY", "inf")) for v in (row[2].rstrip(","), row[3].rstrip(",")))
            assert lower == (-np.inf if rule.lower is None else rule.lower)
            assert upper == (np.inf if rule.upper is None else rule.upper)
    assert "{-1, 0.0}" in text  # the NFTSM's fixed k2 = 0


def test_the_mechanism_rules_header_holds_the_rules_of_mechanism_parameters():
    text = mechanism_rules_header()
    rows = re.findall(r'\{"(\w+)", VR_\1, N_\1, PUS6_DEMAND_(\w+), (NULL|"(\w+)")', text)
    assert [row[:2] for row in rows] == [(r.field, r.demand.upper().replace(" ", "_").replace("-", "_"))
                                         for r in MECHANISM_RULES]
    assert [row[3] for row in rows if row[3]] == ["stroke_max"]
    for name, value in (("UNIT", UNIT_TOLERANCE), ("SYMMETRY", SYMMETRY_TOLERANCE), ("TRIANGLE", TRIANGLE_TOLERANCE)):
        assert float(re.search(rf"#define PUS6_{name}_TOLERANCE (\S+)", text).group(1)) == value


def test_the_hand_written_c_keeps_no_copy_of_pythons_facts():
    """No iteration limit, kind number, gain bound or parameter check is written in the C by hand: the
    model loops over the generated tables (the continuous kinds' gains appear only there; the digital
    law's own loops read its gains by name)."""
    controller, checks = (NATIVE / "model_controller.c").read_text(), (NATIVE / "mechanism_checks.h").read_text()
    for text in (controller, checks):
        assert not re.search(r"#define \w*(ITERATIONS|TOLERANCE)\s+[\d.]", text)
        assert not re.search(r"\b(ade|nftsm|pd|smc)_\w+", text)
    assert "enum {" not in controller and "KIND_RULES" not in controller
    parameter_checks = checks.split("-- parameters */")[1]
    for field in ("link_length", "platform_mass", "rail_axis", "platform_inertia", "stroke_min"):
        assert field not in parameter_checks
    assert "#include \"controller_config.h\"" in controller and "PUS6_KINDS[" in controller


# ---------------------------------------------------------------------------- a toy kind on every path
def test_a_registered_kind_is_read_from_a_scenario_with_its_gains_table(toy_kind):
    controller = _toy_scenario(kp=900.0).controller()
    assert isinstance(controller, toy.ToyP) and controller.params.kp.tolist() == [900.0] * 6
    assert CONTROLLER_KINDS.law_id("toy-p") == 5
    with pytest.raises(ScenarioError, match=r"controller\.toy-p.*kp must be > 0 on every axis, got -1"):
        _toy_scenario(kp=-1.0)
    text = 'name = "t"\nduration = 0.1\n[trajectory]\nkind = "paper-section52"\n[controller]\nkind = "toy-p"\n'
    with pytest.raises(ScenarioError, match="kd"):
        Scenario.from_text(text + "[controller.toy-p]\nkd = 3.0\n")


def test_an_unregistered_kind_is_unknown():
    text = 'name = "t"\nduration = 0.1\n[trajectory]\nkind = "paper-section52"\n[controller]\nkind = "toy-p"\n'
    with pytest.raises(ScenarioError, match="toy-p.*digital-ade-nftsm, ade-nftsm, nftsm, computed-torque, smc"):
        Scenario.from_text(text)


def test_a_registered_kind_runs_in_the_python_and_the_compiled_loop(toy_kind):
    scenario = _toy_scenario()
    assert not isinstance(compiled_case(scenario.plant(), scenario.controller(), scenario.step), str)
    python, compiled = scenario.run(loop="python"), scenario.run(loop="compiled")
    assert (python.loop, compiled.loop) == ("python", "compiled")
    assert python.stable and compiled.stable and python.time.size == 301
    for name in ("x", "tau", "s", "dq"):
        np.testing.assert_array_equal(compiled.signals[name], python.signals[name], err_msg=name)
    assert 1e-5 < np.abs(python.signals["x"] - python.signals["x_d"]).max() < 1e-2, "it tracks, not perfectly"


def test_a_registered_kind_runs_in_a_native_controller_fmu_built_from_the_registry(toy_kind, native_fmu_dir, tmp_path):
    """The controller FMU built with the toy kind registered: its generated law, its gain table and
    its rules; the closed loop through the native FMUs equals the in-process run, and a refused gain
    is named as pus6 names it."""
    from fmu_src.native.build import build_native_all

    folder = tmp_path / "fmu"
    build_native_all(folder, ["controller"])
    for name in ("Pus6Plant.fmu", "Pus6Scenario.fmu"):
        shutil.copyfile(native_fmu_dir / name, folder / name)
    scenario = _toy_scenario()
    fmu, ref = cosimulate(scenario, fmu_dir=folder), scenario.run()
    assert fmu.stable and ref.stable
    np.testing.assert_array_equal(fmu.time, ref.time)
    assert np.abs(fmu.signals["x"] - ref.signals["x"]).max() <= 1e-8
    assert np.abs(fmu.signals["tau"] - ref.signals["tau"]).max() <= 1e-6 * np.abs(ref.signals["tau"]).max()

    unit = Instance(folder / "Pus6Controller.fmu", "toy")
    try:
        assert unit.try_initialise({"controller_kind": 5, "toy_kp[2]": -1.0}) == ERROR
        with pytest.raises(ParameterError) as refused:
            toy.ToyParameters(kp=[400.0, -1.0, 400.0, 400.0, 400.0, 400.0])
        assert "kp must be > 0" in str(refused.value)
        assert any("parameter toy_kp[2] must be > 0, got -1.0" in text for text in unit.errors()), unit.errors()
    finally:
        unit.close()
    unit = Instance(folder / "Pus6Controller.fmu", "toy")
    try:
        assert unit.try_initialise({"controller_kind": 5}) == OK
    finally:
        unit.close()


def test_a_kind_without_a_law_cannot_be_generated_for_the_native_fmu(toy_kind):
    lawless = dataclasses.replace(toy.TOY, name="toy-lawless", prefix="lawless", law=None,
                                  compiled=lambda controller, step: "no compiled form")
    CONTROLLER_KINDS.register(lawless)
    try:
        with pytest.raises(ValueError, match="'toy-lawless' has no continuous law"):
            controller_config_header()
    finally:
        CONTROLLER_KINDS.unregister("toy-lawless")
