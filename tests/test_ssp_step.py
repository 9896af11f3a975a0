"""The SSP says its step and carries a reference result for the loop (issue 22, item 4); a host
that ignores the SSD's parameter set (fmpy's simulate_ssp ignores ``.ssv``) is caught by
:func:`pus6.fmi.check_loop_result` instead of silently moving the trajectory."""

from __future__ import annotations

import zipfile
from xml.etree import ElementTree

import numpy as np
import pytest

import build_fmu
from pus6.fmi import CoSimulationError, check_loop_result


def _ssd(folder) -> ElementTree.Element:
    with zipfile.ZipFile(folder / "pus6_loop.ssp") as archive:
        return ElementTree.fromstring(archive.read("SystemStructure.ssd"))


def test_the_ssd_states_the_controllers_period_as_its_fixed_step(native_fmu_dir):
    from fmpy import read_model_description
    from fmpy.ssp.ssd import read_ssd

    read_ssd(str(native_fmu_dir / "pus6_loop.ssp"))  # still valid SSP 1.0 for fmpy
    steps = {element.get("stepSize") for element in _ssd(native_fmu_dir).iter()
             if element.tag.endswith("FixedStepMaster")}
    period = next(v.start for v in read_model_description(str(native_fmu_dir / "Pus6Controller.fmu")).modelVariables
                  if v.name == "period")
    assert len([e for e in _ssd(native_fmu_dir).iter() if e.tag.endswith("FixedStepMaster")]) == 2
    assert steps == {"0.001"} and float(period) == build_fmu.SSP_STEP == 1e-3


def test_the_ssp_carries_the_loop_reference(native_fmu_dir):
    with zipfile.ZipFile(native_fmu_dir / "pus6_loop.ssp") as archive:
        inside = archive.read(f"resources/{build_fmu.LOOP_REFERENCE}").decode()
    assert inside == (native_fmu_dir / build_fmu.LOOP_REFERENCE).read_text()
    header = inside.splitlines()[0].split(",")
    assert header == ["time"] + [f"plant.{n}[{i}]" for n in ("x", "x_dot") for i in range(1, 7)]
    assert len(inside.splitlines()) == 2002


def _fmpy_parameters():
    from fmpy.ssp.ssd import Parameter, ParameterSet

    values = [(f"{role}.{name}", value) for role, table in build_fmu.SSP_PARAMETERS.items()
              for name, value in table.items()]
    return ParameterSet(name="p", parameters=[
        Parameter(name=n, type="Integer" if isinstance(v, int) else "Real", value=str(v)) for n, v in values])


def test_a_host_that_ignores_the_parameter_set_is_caught(native_fmu_dir):
    """fmpy's simulate_ssp ignores the .ssv: without the parameters passed its run starts at rest
    with an exact plant, and the check says so; with them the same check passes."""
    from fmpy.ssp.simulation import simulate_ssp

    reference = native_fmu_dir / build_fmu.LOOP_REFERENCE
    ssp = str(native_fmu_dir / "pus6_loop.ssp")
    ignored = simulate_ssp(ssp, stop_time=2.0, step_size=1e-3)
    with pytest.raises(CoSimulationError, match=r"plant\.x(_dot)?\[\d\] at t = .*parameter set"):
        check_loop_result(ignored, reference, lag=1)
    applied = simulate_ssp(ssp, stop_time=2.0, step_size=1e-3, parameter_set=_fmpy_parameters())
    check_loop_result(applied, reference, lag=1)
    assert np.abs(np.asarray(applied["plant.x[5]"])).max() > 1e-3  # the loop moved: a real comparison


def test_the_check_names_a_missing_column(tmp_path):
    reference = tmp_path / "ref.csv"
    reference.write_text("time,plant.x[1]\n0.0,1.0\n0.001,1.0\n")
    check_loop_result({"plant.x[1]": [1.0, 1.0001]}, reference)
    with pytest.raises(CoSimulationError, match=r"plant\.x\[1\] at t = 0\.001 s"):
        check_loop_result({"plant.x[1]": [1.0, 1.1]}, reference)
    with pytest.raises(CoSimulationError, match="no column 'plant.x\\[1\\]'"):
        check_loop_result({"plant.x[2]": [1.0]}, reference)
