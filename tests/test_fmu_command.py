"""``pus6 fmu build`` and ``pus6 fmu check``: the FMU commands the ``fmu_src`` plugin adds to pus6
(fmu_src/cli.py, entry point ``pus6.cli``), and ``build_fmu.py``, which shares their options."""

from __future__ import annotations

import zipfile

import pytest

import build_fmu
from pus6.cli import main

#: A model description fmpy's validation rejects: an output that ModelStructure does not list.
BROKEN_DESCRIPTION = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Broken" guid="{0}">
  <CoSimulation modelIdentifier="Broken"/>
  <ModelVariables>
    <ScalarVariable name="y" valueReference="0" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
"""


def test_fmu_is_a_pus6_command_with_build_and_check(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["fmu", "--help"])
    assert exit_.value.code == 0
    listing = capsys.readouterr().out
    assert "build" in listing and "check" in listing
    with pytest.raises(SystemExit):
        main(["fmu", "build", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--kind {python,native}" in text and "--fmi {2,3}" in text and "--kind native --fmi 3: FMI 3.0" in text


@pytest.mark.parametrize("command", [["fmu", "build"], None], ids=["pus6 fmu build", "build_fmu.py"])
@pytest.mark.parametrize(("fmi", "message"), [
    ("1", "argument --fmi: unknown FMI version '1': choose 2 (FMI 2.0) or 3 (FMI 3.0)"),
    ("3.0", "argument --fmi: unknown FMI version '3.0': choose 2 (FMI 2.0) or 3 (FMI 3.0)"),
])
def test_an_unknown_fmi_version_is_refused(command, fmi, message, capsys, tmp_path):
    with pytest.raises(SystemExit) as exit_:
        if command is None:
            build_fmu.main(["--fmi", fmi, "--out", str(tmp_path / "out")])
        else:
            main([*command, "--fmi", fmi, "--out", str(tmp_path / "out")])
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", [["fmu", "build"], None], ids=["pus6 fmu build", "build_fmu.py"])
def test_fmi_3_of_the_python_kind_is_refused(command, tmp_path):
    """FMI 3.0 is built of the native kind only; --kind python --fmi 3 stops before building anything."""
    with pytest.raises(SystemExit) as exit_:
        if command is None:
            build_fmu.main(["--kind", "python", "--fmi", "3", "--out", str(tmp_path / "out")])
        else:
            main([*command, "--kind", "python", "--fmi", "3", "--out", str(tmp_path / "out")])
    assert "FMI 3.0 FMUs are built of the native kind only (--kind native --fmi 3)" in str(exit_.value.code)
    assert not (tmp_path / "out").exists()


def test_an_unknown_fmu_name_is_refused(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["fmu", "build", "--fmus", "plant,gearbox"])
    assert exit_.value.code == 2
    assert "argument --fmus: unknown FMU(s) gearbox; choose from plant, controller, scenario" in capsys.readouterr().err


def test_check_names_each_problem_and_exits_1(tmp_path, capsys):
    with zipfile.ZipFile(tmp_path / "Broken.fmu", "w") as archive:
        archive.writestr("modelDescription.xml", BROKEN_DESCRIPTION)
    assert main(["fmu", "check", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert f"{tmp_path / 'Broken.fmu'}: 2 problem(s):" in err
    assert 'ModelStructure/Outputs must have exactly one entry for each variable with causality="output"' in err
    assert f"1 of 1 FMU(s) in {tmp_path} failed validation" in err


def test_check_passes_the_native_fmus(native_fmu_dir, capsys):
    assert main(["fmu", "check", str(native_fmu_dir)]) == 0
    out = capsys.readouterr().out
    assert out.count(": no problems") == 3 and "Pus6Plant.fmu" in out


@pytest.mark.parametrize(("make", "message"), [(False, "no folder"), (True, "no *.fmu in")])
def test_check_of_a_folder_without_fmus_is_an_error(tmp_path, capsys, make, message):
    folder = tmp_path / "fmus"
    if make:
        folder.mkdir()
    assert main(["fmu", "check", str(folder)]) == 2
    assert f"pus6 fmu: error: {message} {folder}" in capsys.readouterr().err
