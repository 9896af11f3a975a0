"""Native FMUs in hosts pus6 did not write, in a C host under valgrind, built from sources/, and as
a win64 DLL under wine; all on the layer's test model Pus6Integrator (tests/native_dummy).

The foreign hosts (fmusim, fmuCheck.linux64) run with an empty environment: a native FMU needs
no LD_PRELOAD, no PYTHONPATH, nothing.
"""

from __future__ import annotations

import csv
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from native_tools import (
    build_dummy,
    build_native_host,
    foreign_host,
    run_linux_and_win64,
    run_python,
    unpack,
)

X0 = np.array([0.5, -0.25])
GAIN = 2.0
U = (0.3, -0.1)


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build_dummy(tmp_path_factory.mktemp("native_dummy_hosts"))


def _analytic(t: np.ndarray) -> dict[str, np.ndarray]:
    out = {}
    for i in range(2):
        out[f"x[{i + 1}]"] = X0[i] + GAIN * U[i] * t
        out[f"y[{i + 1}]"] = out[f"x[{i + 1}]"] + U[i]
    return out


def test_fmu_compliance_checker_reports_nothing(fmu, tmp_path):
    checker = foreign_host("fmuCheck.linux64")
    for args in (["-k", "xml"], ["-l", "3", "-k", "cs", "-s", "2", "-h", "0.001", "-o", str(tmp_path / "out.csv")]):
        done = subprocess.run([str(checker), *args, str(fmu)], capture_output=True, text=True, env={}, cwd=tmp_path)
        report = done.stdout + done.stderr
        assert done.returncode == 0, report
        assert re.search(r"Checker reported:\s+0 Warning\(s\)\s+0 Error\(s\)", report), report
        assert "0 warning(s) and error(s)" in report, report


def test_fmusim_runs_it_with_inputs_from_csv(fmu, tmp_path):
    fmusim = foreign_host("fmusim")
    inputs = tmp_path / "in.csv"
    inputs.write_text(f"time,u[1],u[2]\n0,{U[0]},{U[1]}\n2,{U[0]},{U[1]}\n")
    out = tmp_path / "out.csv"
    done = subprocess.run([str(fmusim), "--interface-type", "cs", "--stop-time", "2", "--output-interval", "0.001",
                           "--input-file", str(inputs), "--output-file", str(out), "--logging-on", str(fmu)],
                          capture_output=True, text=True, env={}, cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "[error]" not in (done.stdout + done.stderr).lower() and "warning" not in done.stderr.lower()
    with out.open() as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["time"]) for r in rows])
    assert len(t) == 2001 and t[-1] == pytest.approx(2.0)
    for name, expected in _analytic(t).items():
        np.testing.assert_allclose([float(r[name]) for r in rows], expected, rtol=1e-12, atol=1e-14)


def test_c_host_under_valgrind(fmu, tmp_path):
    """Four instances, FMU states taken, serialised, restored and replayed: no invalid access, no leak."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (apt-get install valgrind)")
    host = build_native_host(tmp_path)
    folder = unpack(fmu, tmp_path / "fmu")
    md = read_model_description(str(fmu))
    vrs = [str(v.valueReference) for v in md.modelVariables if v.causality == "output"]
    done = subprocess.run([valgrind, "-q", "--leak-check=full", "--error-exitcode=1", str(host),
                           str(folder / "binaries" / "linux64" / "Pus6Integrator.so"), md.guid, "4", "200", "0.001",
                           *vrs], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "ERROR SUMMARY" not in done.stderr and "definitely lost" not in done.stderr, done.stderr
    assert [float(v) for v in done.stdout.split()] == [0.5, -0.25, 0.5, -0.25]  # inputs 0: x = x0, y = x


def _simulate_in_child(fmu: Path, env: dict[str, str] | None = None) -> np.ndarray:
    """x[1](t) of an fmpy simulation with u = U in a fresh interpreter (returns t, x[1] rows)."""
    code = (
        "import sys, numpy as np\n"
        "from fmpy import simulate_fmu\n"
        f"u = np.array([(0.0, {U[0]}, {U[1]}), (1.0, {U[0]}, {U[1]})], "
        "dtype=[('time', float), ('u[1]', float), ('u[2]', float)])\n"
        "r = simulate_fmu(sys.argv[1], stop_time=1.0, output_interval=0.01, input=u, output=['x[1]'])\n"
        "print(' '.join(repr(float(v)) for v in r['x[1]']))\n"
    )
    out = run_python(code, str(fmu), env=env, timeout=300)
    return np.array([float(v) for v in out.strip().splitlines()[-1].split()])


def test_binary_built_from_sources_with_cmake_and_fmpy_matches(fmu, tmp_path):
    """The sources/ folder alone builds a working binary: plain CMake, and fmpy's build_platform_binary."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed")
    folder = unpack(fmu, tmp_path / "fmu")
    shutil.rmtree(folder / "binaries")
    build = tmp_path / "build"
    subprocess.run(["cmake", "-S", str(folder / "sources"), "-B", str(build)], check=True, capture_output=True)
    subprocess.run(["cmake", "--build", str(build)], check=True, capture_output=True)
    library = build / "Pus6Integrator.so"
    assert library.is_file()
    (folder / "binaries" / "linux64").mkdir(parents=True)
    shutil.copy(library, folder / "binaries" / "linux64")
    rebuilt = tmp_path / "cmake.fmu"
    _zip(folder, rebuilt)

    from fmpy.build import build_platform_binary

    fmpy_folder = unpack(fmu, tmp_path / "fmpy")
    shutil.rmtree(fmpy_folder / "binaries")
    (tmp_path / "fmpy_build").mkdir()
    build_platform_binary(fmpy_folder, build_dir=tmp_path / "fmpy_build")
    fmpy_built = tmp_path / "fmpy.fmu"
    _zip(fmpy_folder, fmpy_built)

    t = np.arange(101) * 0.01
    expected = X0[0] + GAIN * U[0] * t
    for candidate in (rebuilt, fmpy_built):
        np.testing.assert_allclose(_simulate_in_child(candidate), expected, rtol=1e-12)


def test_cmake_lists_makes_the_static_msvc_runtime_real(fmu, tmp_path):
    """Issue 20: sources/CMakeLists.txt asked for a static MSVC runtime (MSVC_RUNTIME_LIBRARY) but
    its cmake_minimum_required(3.10) left policy CMP0091 unset, so CMake ignored the request. At the
    project() call (where CMake reads the policy for the runtime) the policy is now NEW."""
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed")
    folder = unpack(fmu, tmp_path / "fmu")
    text = (folder / "sources" / "CMakeLists.txt").read_text()
    minimum = re.search(r"cmake_minimum_required\(VERSION (\d+)\.(\d+)", text)
    assert minimum and tuple(map(int, minimum.groups())) >= (3, 15), text
    probe = tmp_path / "probe.cmake"
    probe.write_text('cmake_policy(GET CMP0091 state)\nmessage(STATUS "CMP0091=${state}")\n')
    done = subprocess.run(["cmake", "-S", str(folder / "sources"), "-B", str(tmp_path / "build"),
                           f"-DCMAKE_PROJECT_INCLUDE={probe}"], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "CMP0091=NEW" in done.stdout, done.stdout


def _zip(folder: Path, target: Path) -> None:
    with zipfile.ZipFile(target, "w") as archive:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                archive.write(path, path.relative_to(folder).as_posix())


def test_win64_dll_runs_under_wine_in_the_c_host(fmu, tmp_path):
    """The cross-compiled DLL in pus6's C host, cross-compiled too, under wine64: the linux
    binary's values in the same host and the closed form. (fmpy's remoting, which hosts a win64
    FMU from linux Python, meets its wine server on one fixed TCP port and hung in test runs:
    docs/fmu.md.)"""
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    steps, h = 200, 0.001
    args = [md.guid, "2", str(steps), repr(h), f"{vr['u[1]']}={U[0]!r}", f"{vr['u[2]']}={U[1]!r}",
            *(str(vr[name]) for name in ("x[1]", "x[2]"))]
    ours, theirs = run_linux_and_win64(fmu, args, tmp_path)
    np.testing.assert_allclose(theirs, ours, rtol=1e-12)
    t_end = (steps // 2 + 1 + 10) * h  # the host prints instance 0 after replaying 10 steps from halfway
    np.testing.assert_allclose(theirs, X0 + GAIN * np.array(U) * t_end, rtol=1e-12)
