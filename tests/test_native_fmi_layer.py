"""The native FMI 2.0 co-simulation layer (fmu_src/native), tested through its test model.

The test model Pus6Integrator (tests/native_dummy) integrates ``x' = sign * gain * u`` with a
direct-feedthrough output ``y = x + u``, so every value an FMI call returns is known in closed
form. The FMU is built by the same ``build_native_fmu`` as pus6's plant, controller and scenario.
"""

from __future__ import annotations

import math
import re
import subprocess
import zipfile
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from native_tools import DISCARD, DUMMY, ERROR, OK, Instance, build_dummy

from fmu_src.native.build import (
    ALLOWED_LINUX_NEEDED,
    NativeBuildError,
    build_native_fmu,
    config_header,
    python_description,
    slave_class,
)

X0 = np.array([0.5, -0.25])
GAIN = 2.0


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build_dummy(tmp_path_factory.mktemp("native_dummy"))


@pytest.fixture
def instance(fmu):
    made = []

    def make(name="instance", **kwargs):
        made.append(Instance(fmu, name, **kwargs))
        return made[-1]

    yield make
    for inst in made:
        inst.close()


def test_model_description_is_derived_from_the_python_slave(fmu):
    python = python_description(slave_class(DUMMY / "dummy_slave.py"))
    with zipfile.ZipFile(fmu) as archive:
        native = ElementTree.fromstring(archive.read("modelDescription.xml"))
        names = archive.namelist()

    def variables(root):
        return [(v.attrib, v[0].tag, v[0].attrib) for v in root.find("ModelVariables")]

    assert variables(native) == variables(python)
    assert native.get("guid") != python.get("guid")
    assert native.get("generationTool").startswith("pus6 ") and "CasADi" in native.get("generationTool")
    cosim = native.find("CoSimulation").attrib
    assert cosim["needsExecutionTool"] == "false"
    assert cosim["canGetAndSetFMUstate"] == cosim["canSerializeFMUstate"] == "true"
    assert cosim["canHandleVariableCommunicationStepSize"] == "true"
    sources = [f.get("name") for f in native.find("CoSimulation/SourceFiles")]
    assert sorted(sources) == ["fmi2_layer.c", "model_dummy.c"]
    for name in sources + ["fmi2_layer.h", "model_dummy.h", "config.h", "fmi2Functions.h", "CMakeLists.txt"]:
        assert f"sources/{name}" in names
    # Only y depends on the input u directly; x has no direct feedthrough.
    index = {v.get("name"): str(i + 1) for i, v in enumerate(native.find("ModelVariables"))}
    deps = {index_name: u.get("dependencies") for u in native.find("ModelStructure/Outputs")
            for index_name, i in index.items() if i == u.get("index")}
    assert deps == {"x[1]": "", "x[2]": "", "y[1]": f"{index['u[1]']} {index['u[2]']}",
                    "y[2]": f"{index['u[1]']} {index['u[2]']}"}


def test_config_header_defines_every_value_reference(fmu):
    with zipfile.ZipFile(fmu) as archive:
        text = archive.read("sources/config.h").decode()
    md = read_model_description(str(fmu))
    defines = dict(re.findall(r"#define (VR_\w+|N_\w+) (\d+)", text))
    assert defines["N_VARIABLES"] == str(len(md.modelVariables))
    for v in md.modelVariables:
        base = v.name.split("[")[0]
        first = min(w.valueReference for w in md.modelVariables if w.name.split("[")[0] == base)
        assert defines[f"VR_{base}"] == str(first)
    assert defines["N_x0"] == "2" and defines["N_gain"] == "1"
    assert '"sign", VAR_INTEGER, CAUSALITY_PARAMETER, VARIABILITY_FIXED, 1, 1.0' in text


def test_config_header_rejects_a_gap_in_value_references():
    root = python_description(slave_class(DUMMY / "dummy_slave.py"))
    root.find("ModelVariables")[3].set("valueReference", "7")
    with pytest.raises(NativeBuildError, match="limit has value reference 7, expected 3"):
        config_header(root, "model_dummy.h")


def test_binary_depends_only_on_libc_and_libm(fmu, tmp_path):
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(tmp_path)
    so = tmp_path / "binaries" / "linux64" / "Pus6Integrator.so"
    dynamic = subprocess.run(["readelf", "-d", str(so)], capture_output=True, text=True, check=True).stdout
    needed = set(re.findall(r"\(NEEDED\).*\[(.+?)\]", dynamic))
    assert needed and needed <= ALLOWED_LINUX_NEEDED
    exported = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                              check=True).stdout.split()[2::3]
    assert "fmi2DoStep" in exported and "fmi2DeSerializeFMUstate" in exported
    assert all(name.startswith("fmi2") for name in exported), exported


def test_fmpy_simulates_the_integrator_exactly(fmu):
    u = np.array([0.3, -0.1])
    signals = np.array([(0.0, *u), (2.0, *u)], dtype=[("time", float), ("u[1]", float), ("u[2]", float)])
    result = simulate_fmu(str(fmu), stop_time=2.0, output_interval=1e-3, input=signals,
                          output=["x[1]", "x[2]", "y[1]", "y[2]"])
    t = result["time"]
    for i in range(2):
        x = X0[i] + GAIN * u[i] * t
        np.testing.assert_allclose(result[f"x[{i + 1}]"], x, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(result[f"y[{i + 1}]"], x + u[i], rtol=1e-12, atol=1e-14)
    assert len(t) == 2001


def test_outputs_with_direct_feedthrough_follow_the_inputs(instance):
    inst = instance()
    inst.initialise()
    inst.set({"u[1]": 1.5})
    assert inst.get("x[1]", "y[1]") == [0.5, 2.0]  # y = x + u without a step
    inst.slave.doStep(0.0, 0.25)
    assert inst.get("x[1]", "y[1]") == [0.5 + GAIN * 1.5 * 0.25, 1.25 + 1.5]


def test_causality_and_variability_rules(instance):
    inst = instance()
    assert inst.call("setReal", [inst.vr["x[1]"]], [1.0]) == ERROR
    assert "x[1] cannot be set (it is an output)" in inst.errors()[-1]
    inst = instance("second")
    inst.initialise({"gain": 3.0})
    assert inst.call("setReal", [inst.vr["gain"]], [4.0]) == ERROR
    assert "parameter gain is fixed" in inst.errors()[-1]
    inst = instance("third")
    inst.initialise()
    assert inst.call("setInteger", [inst.vr["gain"]], [1]) == ERROR
    assert "gain (value reference 0) is a Real" in inst.errors()[-1]
    inst = instance("fourth")
    inst.initialise()
    assert inst.call("getReal", [99]) == ERROR
    assert "no variable with value reference 99" in inst.errors()[-1]
    inst = instance("fifth")
    assert inst.call("doStep", 0.0, 0.1) == ERROR  # not initialised
    assert "fmi2DoStep is not allowed in state 'instantiated'" in inst.errors()[-1]


@pytest.mark.parametrize("name, value", [("u[2]", math.nan), ("gain", math.inf), ("x0[1]", -math.inf)])
def test_nan_and_inf_are_rejected_with_the_variable_named(instance, name, value):
    inst = instance()
    inst.slave.setupExperiment(startTime=0.0)
    assert inst.call("setReal", [inst.vr[name]], [value]) == ERROR
    assert re.search(rf"{re.escape(name)} = {str(value).replace('inf', '-?inf')} rejected", inst.errors()[-1], re.I)
    # The instance is now in the error state; reset brings it back and the value was never stored.
    assert inst.call("enterInitializationMode") == ERROR
    inst.slave.reset()
    inst.initialise()
    assert inst.get("x[1]", "x[2]") == list(X0)


def test_bad_parameter_fails_initialisation_with_its_value(instance):
    inst = instance()
    inst.slave.setupExperiment(startTime=0.0)
    inst.set({"sign": 3})
    inst.slave.enterInitializationMode()
    assert inst.call("exitInitializationMode") == ERROR
    assert "parameter sign must be 1 or -1, got 3" in inst.errors()[0]


def test_discarded_step_leaves_the_state_unchanged(instance):
    inst = instance()
    inst.initialise({"limit": 1.0})
    inst.set({"u[1]": 1.0})
    inst.slave.doStep(0.0, 0.1)  # x[1] = 0.7
    state = inst.slave.getFMUstate()
    assert inst.call("doStep", 0.1, 0.5) == DISCARD  # x[1] would be 1.7 > 1
    assert "x[1] = 1.7 would leave |x| <= 1" in inst.messages[-1][1]
    assert inst.get("x[1]") == pytest.approx([0.7], rel=1e-15)
    assert inst.call("doStep", 0.1, 0.05) == ERROR  # step failed: the standard wants SetFMUstate first
    inst.slave.setFMUstate(state)
    inst.slave.doStep(0.1, 0.05)
    assert inst.get("x[1]") == pytest.approx([0.8], rel=1e-14)
    inst.slave.freeFMUstate(state)


def test_reset_reproduces_a_fresh_instance(instance):
    def run(inst):
        inst.initialise({"gain": 0.5, "x0[2]": 1.0})
        inst.set({"u[1]": 0.2, "u[2]": -0.4})
        for k in range(10):
            inst.slave.doStep(k * 0.01, 0.01)
        return inst.all_values()

    fresh = instance("fresh")
    expected = run(fresh)
    used = instance("used")
    used.initialise({"gain": 9.0, "sign": -1, "limit": 0.6})
    used.set({"u[1]": 5.0})
    assert used.call("doStep", 0.0, 1.0) == DISCARD
    assert used.call("setReal", [used.vr["gain"]], [math.nan]) == ERROR
    used.slave.reset()
    assert run(used) == expected


def test_instances_are_independent(instance):
    a, b = instance("a"), instance("b")
    a.initialise({"gain": 1.0})
    b.initialise({"gain": -3.0, "x0[1]": 2.0})
    a.set({"u[1]": 1.0})
    b.set({"u[1]": 0.5})
    for k in range(100):
        a.slave.doStep(k * 0.01, 0.01)
        if k % 2 == 0:
            b.slave.doStep(k // 2 * 0.02, 0.02)
    assert a.get("x[1]") == pytest.approx([0.5 + 1.0 * 1.0 * 1.0], rel=1e-13)
    assert b.get("x[1]") == pytest.approx([2.0 - 3.0 * 0.5 * 1.0], rel=1e-13)


def test_fmu_state_get_set_and_serialise_round_trip(instance):
    inst = instance()
    inst.initialise()
    inst.set({"u[1]": 0.1, "u[2]": 0.2})
    for k in range(5):
        inst.slave.doStep(k * 0.1, 0.1)
    state = inst.slave.getFMUstate()
    at_state = inst.all_values()
    for k in range(5, 9):
        inst.slave.doStep(k * 0.1, 0.1)
    later = inst.all_values()
    inst.slave.setFMUstate(state)
    assert inst.all_values() == at_state
    serialized = inst.slave.serializeFMUstate(state)
    inst.slave.freeFMUstate(state)

    other = instance("other")  # a fresh instance takes the serialised state and continues identically
    copy = other.slave.deSerializeFMUstate(serialized)
    other.slave.setFMUstate(copy)
    other.slave.freeFMUstate(copy)
    assert other.all_values() == at_state
    for k in range(5, 9):
        other.slave.doStep(k * 0.1, 0.1)
    assert other.all_values() == later
    assert other.call("deSerializeFMUstate", bytes(serialized[:-1])) == ERROR
    assert (f"{len(serialized) - 1} bytes given for an FMU state of {len(serialized)} bytes (truncated"
            in other.errors()[-1])


def test_state_of_another_build_is_rejected(fmu, tmp_path, instance):
    """A serialised state carries the GUID: bytes from a differently built FMU are refused."""
    changed = tmp_path / "model_dummy.c"
    changed.write_text((DUMMY / "model_dummy.c").read_text() + "\n/* changed */\n")
    other_fmu = build_native_fmu(slave_class(DUMMY / "dummy_slave.py"), tmp_path / "out", [], changed,
                                 DUMMY / "model_dummy.h", win64=False)
    assert read_model_description(str(other_fmu)).guid != read_model_description(str(fmu)).guid
    first = instance()
    first.initialise()
    serialized = first.slave.serializeFMUstate(first.slave.getFMUstate())
    second = Instance(other_fmu, "other build")
    try:
        assert second.call("deSerializeFMUstate", serialized) == ERROR
    finally:
        second.close()


def test_wrong_guid_is_refused(fmu):
    with pytest.raises(Exception, match="nstantiate"):
        Instance(fmu, "wrong", guid="{00000000-0000-0000-0000-000000000000}")


def test_unsupported_functions_answer_with_an_error_message(instance):
    inst = instance()
    inst.initialise()
    vr = [inst.vr["x[1]"]]
    assert inst.call("getDirectionalDerivative", vr, [inst.vr["u[1]"]], [1.0]) == ERROR
    assert "provides no directional derivatives" in inst.errors()[-1]
    assert inst.call("cancelStep") == ERROR
    assert inst.call("getBoolean", vr) == ERROR


def test_log_messages_reach_the_host_verbatim(instance):
    inst = instance(logging_on=True)
    inst.initialise()
    inst.slave.doStep(0.0, 0.1)
    assert (OK, "step 1 done (100% of it)") in inst.messages
    quiet = instance("quiet")  # logging off: no OK-level messages, errors still arrive
    quiet.initialise()
    quiet.slave.doStep(0.0, 0.1)
    assert quiet.messages == []


def test_communication_point_must_follow_the_last_step(instance):
    inst = instance()
    inst.initialise()
    inst.slave.doStep(0.0, 0.1)
    assert inst.call("doStep", 0.3, 0.1) == ERROR
    assert "currentCommunicationPoint = 0.29999" in inst.errors()[-1] or "= 0.3" in inst.errors()[-1]
