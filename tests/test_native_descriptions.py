"""Model descriptions of pus6's three FMUs as the native build derives them (and the Python FMUs'
ModelStructure and step-size flag they inherit), checked with the real slave classes.

The native models themselves are not needed: a model without behaviour (tests/native_dummy/
model_null.c) carries each description through config.h, compilation and packaging, and the
FMU Compliance Checker reads the result.
"""

from __future__ import annotations

import re
import subprocess
import zipfile
from xml.etree import ElementTree

import pytest
from fmpy.validation import validate_fmu
from native_tools import DUMMY, foreign_host

from fmu_src.native.build import FMU_SRC, build_native_fmu, python_description, slave_class

NAMES = ("plant", "controller", "scenario")


@pytest.fixture(scope="module", params=NAMES)
def slave(request):
    return request.param, slave_class(FMU_SRC / f"{request.param}.py")


def _feedthrough(root) -> dict[str, set[str]]:
    """Output name -> names of the variables it depends on directly."""
    variables = list(root.find("ModelVariables"))
    out = {}
    for unknown in root.find("ModelStructure/Outputs"):
        deps = unknown.get("dependencies")
        assert deps is not None  # absent would mean "depends on every input"
        out[variables[int(unknown.get("index")) - 1].get("name")] = {
            variables[int(i) - 1].get("name") for i in deps.split()}
    return out


def test_only_the_plant_dq_and_drive_outputs_have_direct_feedthrough(slave):
    """dq on tau and wrench; the drives' force outputs and current loop on tau (before the first step the loop
    delivers the saturated tau); nothing else."""
    name, cls = slave
    feedthrough = _feedthrough(python_description(cls))
    inputs = {f"{a}[{i}]" for a in ("tau", "wrench") for i in range(1, 7)}
    forces = {f"tau[{i}]" for i in range(1, 7)}
    for output, deps in feedthrough.items():
        drive = output.split("[")[0] in ("tau_applied", "friction", "speed_limited", "drive_lag")
        expected = inputs if (name == "plant" and output.startswith("dq[")) else forces if (
            name == "plant" and drive) else set()
        assert deps == expected, output
    assert name != "plant" or sum(1 for deps in feedthrough.values() if deps == forces) == 24


def test_only_the_controller_refuses_variable_steps(slave):
    name, cls = slave
    flag = python_description(cls).find("CoSimulation").get("canHandleVariableCommunicationStepSize")
    assert flag == ("false" if name == "controller" else "true")


def test_native_description_builds_and_passes_the_checkers(slave, tmp_path):
    name, cls = slave
    fmu = build_native_fmu(cls, tmp_path, [], DUMMY / "model_null.c", DUMMY / "model_null.h", win64=False,
                           validate=False)
    assert validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as archive:
        native = ElementTree.fromstring(archive.read("modelDescription.xml"))
        config = archive.read("sources/config.h").decode()
    python = python_description(cls, native=True)
    python_variables = list(python.find("ModelVariables"))
    only_python = {v.get("name").split("[")[0] for v in list(python_description(cls).find("ModelVariables"))
                   [len(python_variables):]}
    assert only_python == {"plant": {"child_scenario", "y_free", "f_int", "f_meas", "f_own",
                                     "child_phase", "robot_power", "own_power"},
                           "controller": {"child_scenario"},
                           "scenario": {"scenario_text"}}[name]
    # Model Exchange (the plant): `derivative` attributes and the accelerations after the Python FMU's variables.
    same = [(v.attrib, {k: x for k, x in v[0].attrib.items() if k != "derivative"})
            for v in list(native.find("ModelVariables"))[: len(python_variables)]]
    assert same == [(v.attrib, v[0].attrib) for v in python_variables]
    added = [v.get("name") for v in list(native.find("ModelVariables"))[len(python_variables):]]
    assert added == ([f"x_ddot[{i}]" for i in range(1, 7)] if native.find("ModelExchange") is not None else [])
    assert _feedthrough(native) == _feedthrough(python)
    assert native.find("CoSimulation").get("canHandleVariableCommunicationStepSize") == \
        python.find("CoSimulation").get("canHandleVariableCommunicationStepSize")
    assert int(re.search(r"#define N_VARIABLES (\d+)", config).group(1)) == len(python_variables) + len(added)
    checker = foreign_host("fmuCheck.linux64")
    done = subprocess.run([str(checker), "-k", "xml", str(fmu)], capture_output=True, text=True, env={})
    report = done.stdout + done.stderr
    assert done.returncode == 0 and re.search(r"0 Warning\(s\)\s+0 Error\(s\)", report), report[-3000:]
