"""The FMUs describe themselves (issue 22, item 3): a unit on every Real with the units declared in
SI base units, min/max on every Integer and bounded parameter, pus6's version, author, licence
and copyright, and ``documentation/`` with index.html and a reference result that fmusim
reproduces. The model description is the Python slave's (fmu_src/common.py), which both kinds carry.
"""

from __future__ import annotations

import re
import subprocess
import zipfile
from xml.etree import ElementTree

import numpy as np
import pytest
from native_tools import foreign_host

import pus6
from fmu_src.documentation import SIGNALS
from fmu_src.native.build import FMU_SRC, python_description, slave_class
from pus6.control.registry import CONTROLLER_KINDS
from pus6.hardware.sensing import MAX_DELAY_SAMPLES

NAMES = ("plant", "controller", "scenario")
#: Reals with no fixed unit, by pattern (their descriptions say why; fmu_src/controller.py GAIN_UNITS).
NO_UNIT = re.compile(r"^(trip_value|[a-z]+_(r1|r2|k2|k4)\[\d\])$")
#: SI base units of some units (FMI 2.0 BaseUnit exponents).
BASE = {"N": {"kg": "1", "m": "1", "s": "-2"}, "N.m": {"kg": "1", "m": "2", "s": "-2"},
        "rad/s": {"rad": "1", "s": "-1"}, "m/s2": {"m": "1", "s": "-2"}, "kg.m2": {"kg": "1", "m": "2"}}


@pytest.fixture(scope="module", params=NAMES)
def description(request):
    return python_description(slave_class(FMU_SRC / f"{request.param}.py"))


def _variables(root) -> dict[str, ElementTree.Element]:
    return {v.get("name"): v for v in root.iter("ScalarVariable")}


def _check_units(root) -> None:
    declared = {u.get("name"): u for u in root.find("UnitDefinitions")}
    for name, variable in _variables(root).items():
        typed = variable[0]
        if typed.tag != "Real":
            continue
        unit = typed.get("unit")
        if NO_UNIT.match(name):
            assert unit is None and "unit" in variable.get("description"), name
            continue
        assert unit in declared, f"{name} has unit {unit!r}, declared: {sorted(declared)}"
    for unit, node in declared.items():
        base = node.find("BaseUnit")
        assert (base is None) == (unit == "1"), unit
        if unit in BASE:
            assert base.attrib == BASE[unit], unit


def test_every_real_has_a_unit_declared_in_si_base_units(description):
    _check_units(description)
    units = {name: v[0].get("unit") for name, v in _variables(description).items()}
    pose = [units.get(f"{name}[{i}]") for name in ("x", "x_d") for i in range(1, 7) if f"{name}[{i}]" in units]
    assert set(pose) <= {"m", "rad"} and (not pose or pose[:6] in (["m"] * 3 + ["rad"] * 3,))
    if "wrench[1]" in units:
        assert [units[f"wrench[{i}]"] for i in range(1, 7)] == ["N"] * 3 + ["N.m"] * 3
    if "x_dot[4]" in units:
        assert (units["x_dot[1]"], units["x_dot[4]"]) == ("m/s", "rad/s")


def test_every_integer_is_bounded_and_its_start_inside(description):
    integers = {n: v[0] for n, v in _variables(description).items() if v[0].tag == "Integer"}
    assert integers
    for name, typed in integers.items():
        low, high, start = (int(typed.get(k)) for k in ("min", "max", "start"))
        assert low <= start <= high, name
    expected = {"controller_kind": (0, len(CONTROLLER_KINDS) - 1), "delay_samples": (0, MAX_DELAY_SAMPLES),
                "feedback": (0, 1), "case": (0, 2), "euler_rates": (0, 1), "supervisor": (0, 1)}
    for name, bounds in expected.items():
        if name in integers:
            assert (int(integers[name].get("min")), int(integers[name].get("max"))) == bounds, name


def test_bounded_reals_start_inside_their_limits(description):
    bounded = 0
    for name, variable in _variables(description).items():
        typed = variable[0]
        if typed.tag == "Real" and typed.get("start") is not None and (typed.get("min") or typed.get("max")):
            bounded += 1
            assert float(typed.get("min", "-inf")) <= float(typed.get("start")) <= float(typed.get("max", "inf")), name
    assert bounded > 0 or description.get("modelName") == "Pus6Scenario"  # the scenario's Reals are unbounded


def test_the_description_names_version_author_license_and_copyright(description):
    assert description.get("version") == pus6.__version__
    assert description.get("license") == "MIT" and description.get("author")
    assert "MIT" in description.get("copyright")


@pytest.mark.parametrize("identifier", list(SIGNALS))
def test_native_fmus_carry_the_description_and_documentation(native_fmu_dir, identifier):
    with zipfile.ZipFile(native_fmu_dir / f"{identifier}.fmu") as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
        page = archive.read("documentation/index.html").decode()
        names = set(archive.namelist())
    _check_units(root)
    assert root.get("version") == pus6.__version__
    assert f"documentation/{identifier}_ref.csv" in names
    assert (f"documentation/{identifier}_in.csv" in names) == bool(SIGNALS[identifier][1])
    rows = re.findall(r"<tr><td>([^<]+)</td>", page)
    assert rows == list(_variables(root)), "index.html lists every variable in order"
    assert "<h2>Equations in brief</h2>" in page and "fmusim" in page


def _fmusim_command(page: str) -> list[str]:
    command = re.search(r"<pre>fmusim (.*?)</pre>", page).group(1).split()
    return command[:-1]  # the FMU file last


@pytest.mark.parametrize("identifier", list(SIGNALS))
def test_fmusim_reproduces_the_reference_result(native_fmu_dir, identifier, tmp_path):
    """fmusim, as index.html tells it (start values, input file), gives ``<id>_ref.csv``: 2 s of
    paper case 1 as pus6 records it in-process."""
    fmusim = foreign_host("fmusim")
    fmu = native_fmu_dir / f"{identifier}.fmu"
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(tmp_path, [n for n in archive.namelist() if n.startswith("documentation/")])
    page = (tmp_path / "documentation" / "index.html").read_text()
    done = subprocess.run([str(fmusim), *_fmusim_command(page), str(fmu)], check=False, capture_output=True, text=True, env={},
                          cwd=tmp_path)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    ref = np.genfromtxt(tmp_path / "documentation" / f"{identifier}_ref.csv", delimiter=",", names=True,
                        deletechars="")
    out = np.genfromtxt(tmp_path / "out.csv", delimiter=",", names=True, deletechars="")
    assert len(out) == len(ref) == 2001
    np.testing.assert_allclose(out["time"], ref["time"], rtol=0, atol=1e-12)
    for name in ref.dtype.names[1:]:
        scale = max(np.abs(ref[name]).max(), 1e-3)
        assert np.abs(out[name] - ref[name]).max() <= 1e-6 * scale, name
    assert max(np.ptp(ref[name]) for name in ref.dtype.names[1:]) > 1e-3, "the reference moves"


def test_python_fmus_carry_the_same_documentation(python_fmu_dir, native_fmu_dir):
    for identifier in SIGNALS:
        with zipfile.ZipFile(python_fmu_dir / f"{identifier}.fmu") as python, \
                zipfile.ZipFile(native_fmu_dir / f"{identifier}.fmu") as native:
            root = ElementTree.fromstring(python.read("modelDescription.xml"))
            _check_units(root)
            for name in (n for n in native.namelist() if n.endswith(".csv")):
                assert python.read(name) == native.read(name), name
            assert "documentation/index.html" in python.namelist()
