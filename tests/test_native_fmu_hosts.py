"""pus6's three native FMUs in hosts pus6 did not write (fmuCheck.linux64, fmusim; empty
environment), in the C host of tests/native_host.c under valgrind, and the plant's win64 DLL
under wine through fmpy's remoting.

The plant is driven with the constant forces that hold the platform at rest at home (the
library's inverse dynamics), so every run stays in the workspace and the expected state is
known: the home pose, at rest (to 1e-6: the open-loop equilibrium is unstable and round-off
grows to ~2e-8 rad in 2 s; without the forces the platform would fall 19 m).
"""

from __future__ import annotations

import csv
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from native_tools import (
    build_native_host,
    foreign_host,
    holding_forces,
    holding_inputs,
    run_linux_and_win64,
    unpack,
)

FMUS = ("Pus6Plant", "Pus6Controller", "Pus6Scenario")
HOME = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])
#: fmuCheck warns on the last step of every FMU with canHandleVariableCommunicationStepSize="false"
#: (FMUComplianceChecker's fmi2_cs_sim.c: `if (tnext > tend - 1e-3*hstep)` and no way to shorten
#: the step): a message about the checker's own loop, not a problem of the FMU (docs/fmu.md).
FIXED_STEP_NOTICE = ("FMU does not support variable communication stepsize. "
                     "Stepsize may not be altered to reach stopTime exactly.")


def _checker_warnings(report: str) -> list[str]:
    return re.findall(r"\[WARNING\]\[FMUCHK\] (.*)", report)


@pytest.mark.parametrize("identifier", FMUS)
def test_fmu_compliance_checker(native_fmu_dir, identifier, tmp_path):
    checker = foreign_host("fmuCheck.linux64")
    fmu = native_fmu_dir / f"{identifier}.fmu"
    inputs = ["-i", str(holding_inputs(tmp_path / "in.csv", 2.0))] if identifier == "Pus6Plant" else []
    for args in (["-k", "xml"], ["-k", "cs", "-s", "2", "-h", "0.001", *inputs, "-o", str(tmp_path / "out.csv")]):
        done = subprocess.run([str(checker), *args, str(fmu)], capture_output=True, text=True, env={}, cwd=tmp_path)
        report = done.stdout + done.stderr
        assert done.returncode == 0, report[-3000:]
        assert "Simulation finished successfully" in report or args[1] == "xml", report[-3000:]
        assert re.search(r"FMU reported:\s+0 warning\(s\) and error\(s\)", report), report[-3000:]
        assert re.search(r"\s0 Error\(s\)", report), report[-3000:]
        warnings = _checker_warnings(report)
        if identifier == "Pus6Controller" and args[1] == "cs":
            assert warnings and set(warnings) == {FIXED_STEP_NOTICE}, warnings
        else:
            assert warnings == [], warnings
    if identifier == "Pus6Plant":
        with (tmp_path / "out.csv").open() as f:
            last = list(csv.DictReader(f))[-1]
        np.testing.assert_allclose([float(last[f"x[{i}]"]) for i in range(1, 7)], HOME, atol=1e-6)


@pytest.mark.parametrize("identifier", FMUS)
def test_fmusim(native_fmu_dir, identifier, tmp_path):
    fmusim = foreign_host("fmusim")
    fmu = native_fmu_dir / f"{identifier}.fmu"
    inputs = ["--input-file", str(holding_inputs(tmp_path / "in.csv", 2.0))] if identifier == "Pus6Plant" else []
    out = tmp_path / "out.csv"
    done = subprocess.run([str(fmusim), "--interface-type", "cs", "--stop-time", "2", "--output-interval", "0.001",
                           *inputs, "--output-file", str(out), "--logging-on", str(fmu)],
                          capture_output=True, text=True, env={}, cwd=tmp_path)
    report = done.stdout + done.stderr
    assert done.returncode == 0, report[-3000:]
    assert not re.search(r"error|warning|discard", report, re.IGNORECASE), report[-3000:]
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert float(rows[-1]["time"]) == pytest.approx(2.0)
    if identifier == "Pus6Plant":
        np.testing.assert_allclose([float(rows[-1][f"x[{i}]"]) for i in range(1, 7)], HOME, atol=1e-6)


def test_build_fmu_writes_the_plant_inputs_that_hold_it_still_in_fmusim(native_fmu_dir, tmp_path, monkeypatch):
    """``build_fmu.py --kind native`` writes plant-holding-forces.csv beside the plant; docs/fmu.md's
    fmusim command with it keeps the platform at rest at home (the build itself is replaced by a
    copy of the FMU built once for the tests)."""
    import build_fmu
    import fmu_src.native.build as native_build

    fmusim = foreign_host("fmusim")

    def copy_built(out: Path, names: list[str], validate: bool = True) -> list[Path]:
        assert names == ["plant"]
        out.mkdir(parents=True, exist_ok=True)
        return [Path(shutil.copy2(native_fmu_dir / "Pus6Plant.fmu", out))]

    monkeypatch.setattr(native_build, "build_native_all", copy_built)
    out = tmp_path / "fmu-native"
    assert build_fmu.main(["--kind", "native", "--fmus", "plant", "--out", str(out)]) == 0
    with (out / "plant-holding-forces.csv").open() as f:
        rows = list(csv.DictReader(f))
    inputs = [v.name for v in read_model_description(str(out / "Pus6Plant.fmu")).modelVariables
              if v.causality == "input" and v.name.startswith(("tau[", "wrench["))]  # the child's keep their starts
    assert list(rows[0]) == ["time", *inputs] and len(inputs) == 12
    for row in rows:
        assert np.array_equal([float(row[f"tau[{i}]"]) for i in range(1, 7)], holding_forces())
        assert [float(row[f"wrench[{i}]"]) for i in range(1, 7)] == [0.0] * 6
    done = subprocess.run([str(fmusim), "--interface-type", "cs", "--stop-time", "2", "--output-interval", "0.001",
                           "--input-file", "plant-holding-forces.csv", "--output-file", "out.csv", "--logging-on",
                           "Pus6Plant.fmu"], capture_output=True, text=True, env={}, cwd=out, check=False)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    with (out / "out.csv").open() as f:
        last = list(csv.DictReader(f))[-1]
    assert float(last["time"]) == pytest.approx(2.0)
    np.testing.assert_allclose([float(last[f"x[{i}]"]) for i in range(1, 7)], HOME, atol=1e-6)
    np.testing.assert_allclose([float(last[f"x_dot[{i}]"]) for i in range(1, 7)], np.zeros(6), atol=1e-6)


def test_fmusim_steps_the_native_plant_with_the_childs_body_as_pus6_does(native_fmu_dir, tmp_path):
    """fmusim sets ``child_body = 1`` and a child who wants to stand 2 cm to the side and 2 degrees tilted of the
    platform held at home; every sample of the platform's and the child's pose equals pus6's coupled steps under
    the same inputs to the 16 digits fmusim prints (docs/fmu.md, "The child's body by parameters")."""
    import build_fmu
    from pus6 import Mechanism
    from pus6.interaction import ChildParameters, HarnessParameters
    from pus6.interaction.coupled import BODY_ARRAYS, coupled_step_with

    fmusim, step, n = foreign_host("fmusim"), 1e-3, 300
    shutil.copy2(native_fmu_dir / "Pus6Plant.fmu", tmp_path)
    build_fmu.write_plant_inputs(tmp_path, tmp_path / "Pus6Plant.fmu", stop=n * step)
    wanted = HOME + np.array([0.02, 0.0, 0.0, np.radians(2.0), 0.0, 0.0])
    starts = ["--start-value", "child_body", "1"]
    for j in range(3):
        starts += [arg for i in range(6) for arg in ("--start-value", f"child_wanted_pose[{j + 1},{i + 1}]",
                                                        repr(float(wanted[i])))]
    done = subprocess.run([str(fmusim), "--interface-type", "cs", "--stop-time", repr(n * step), "--output-interval",
                           repr(step), *starts, "--input-file", "plant-holding-forces.csv", "--output-file", "out.csv",
                           "Pus6Plant.fmu"], capture_output=True, text=True, env={}, cwd=tmp_path, check=False)
    assert done.returncode == 0, (done.stdout + done.stderr)[-3000:]
    with (tmp_path / "out.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == n + 1

    def columns(name: str) -> np.ndarray:
        return np.array([[float(row[f"{name}[{i}]"]) for i in range(1, 7)] for row in rows])

    harness = HarnessParameters()
    body = (harness.k, harness.d, *ChildParameters().kernel_arguments())  # the FMU's start values
    assert list(BODY_ARRAYS) == ["harness_stiffness", "harness_damping", "child_mass", "child_stiffness",
                                 "child_damping", "child_sag"]
    stages = np.zeros((3, 3, 6))
    stages[:, 0, :] = wanted
    plant, zeros = Mechanism.paper(), np.zeros(6)
    x, x_dot, y, y_dot = HOME.copy(), zeros, wanted.copy(), zeros
    expected_x, expected_y = [x], [y]
    for _ in range(n):
        x, x_dot, y, y_dot = coupled_step_with(plant, body, stages, np.ones(3), x, x_dot, y, y_dot, holding_forces(),
                                               zeros, step)
        expected_x.append(x)
        expected_y.append(y)
    np.testing.assert_allclose(columns("x"), np.array(expected_x), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(columns("y"), np.array(expected_y), rtol=1e-14, atol=1e-15)
    assert columns("x")[-1, 0] > HOME[0] + 1e-4  # the child pulls the platform aside through the harness


@pytest.mark.parametrize("identifier", FMUS)
def test_c_host_under_valgrind(native_fmu_dir, identifier, tmp_path):
    """Three instances side by side, an FMU state serialised and replayed: no invalid access, no leak."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind)")
    fmu = native_fmu_dir / f"{identifier}.fmu"
    host = build_native_host(tmp_path)
    folder = unpack(fmu, tmp_path / "fmu")
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [str(v.valueReference) for v in md.modelVariables if v.causality == "output"][:64]
    settings = []
    if identifier == "Pus6Plant":
        settings = [f"{vr[f'tau[{i + 1}]']}={value!r}" for i, value in enumerate(map(float, holding_forces()))]
    done = subprocess.run([valgrind, "-q", "--leak-check=full", "--error-exitcode=1", str(host),
                           str(folder / "binaries" / "linux64" / f"{identifier}.so"), md.guid, "3", "100", "0.001",
                           *settings, *outputs], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    values = [float(v) for v in done.stdout.split()]
    assert len(values) == len(outputs) and np.isfinite(values).all()


def test_plant_win64_dll_under_wine_matches_the_linux_binary(native_fmu_dir, tmp_path):
    """The cross-compiled DLL run by the C host (tests/native_host.c, cross-compiled too) under
    wine64, against the linux binary in the same host: the same values. (No fmpy remoting here:
    its client and server meet on one fixed TCP port, which concurrent runs share.)"""
    fmu = native_fmu_dir / "Pus6Plant.fmu"
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    tau = holding_forces() + np.array([1.0, 0, 0, 0, 0, 0])  # 1 N more on slider 1: the platform moves
    args = [md.guid, "2", "100", "0.001", *(f"{vr[f'tau[{i + 1}]']}={float(v)!r}" for i, v in enumerate(tau)),
            *(str(vr[f"{name}[{i}]"]) for name in ("x", "x_dot") for i in range(1, 7))]
    ours, theirs = run_linux_and_win64(fmu, args, tmp_path)
    assert np.abs(ours[:6] - HOME).max() > 1e-6  # the extra force moved it: a real comparison
    np.testing.assert_allclose(theirs, ours, rtol=1e-12, atol=1e-15)


# ---------------------------------------------------------------------------- the native SSP
def _ssp_parameters():
    from fmpy.ssp.ssd import Parameter, ParameterSet

    import build_fmu

    values = [(f"{role}.{name}", value) for role, table in build_fmu.SSP_PARAMETERS.items()
              for name, value in table.items()]
    return ParameterSet(name="p", parameters=[
        Parameter(name=n, type="Integer" if isinstance(v, int) else "Real", value=str(v)) for n, v in values])


def test_native_ssp_in_fmpy_matches_pus6s_jacobi_master(native_fmu_dir):
    """fmpy's simulate_ssp (a Jacobi master; it ignores the SSD's .ssv, so the parameters are passed)
    on the native SSP gives pus6's own Jacobi co-simulation of the same FMUs, one row later."""
    from fmpy.ssp.simulation import simulate_ssp

    from pus6.fmi import cosimulate
    from pus6.scenario import load_scenario

    result = simulate_ssp(str(native_fmu_dir / "pus6_loop.ssp"), stop_time=0.5, step_size=1e-3,
                          parameter_set=_ssp_parameters())
    x_ssp = np.column_stack([result[f"plant.x[{i}]"] for i in range(1, 7)])
    ours = cosimulate(load_scenario("paper-case1"), duration=0.5, fmu_dir=native_fmu_dir, coupling="jacobi")
    n = len(x_ssp) - 1
    assert np.abs(ours.x[:, 4]).max() > 1e-3  # the loop moved: a real comparison
    # fmpy accumulates time as t += h: tiny offsets in the reference reach ~1e-9 m in 0.5 s.
    np.testing.assert_allclose(x_ssp[:n], ours.x[1 : n + 1], rtol=0, atol=1e-7)
