"""The Python plant FMU in FMI hosts that pus6 did not write: fmusim (the FMI reference
simulator) and the FMU Compliance Checker, both C programs in ``../shared/tools/fmi-hosts``,
and fmpy's command line, a Python host.

Each C host loads the FMU's ``binaries/linux64`` library with this Python's ``libpython``
preloaded and the virtual environment's site-packages on ``PYTHONPATH`` (docs/fmu.md). The
tests check that the host exits with status 0 every time (pythonfmu 0.7.0 used to abort it
with rc 134 in about half the runs; the FMU's bootstrap now prevents that), that a package
the FMU needs is named on stderr when it is missing even with logging off, and that scipy is
not among the packages the FMU needs.
"""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import numpy as np
import pytest

import build_fmu

REPO = Path(__file__).resolve().parent.parent
HOSTS = REPO.parent / "shared" / "tools" / "fmi-hosts"
#: Runs of each host in the exit test (each run is a fresh process).
RUNS = 4
STOP = 0.5  # s
STEP = 1e-3  # s


def _libpython() -> Path | None:
    name, libdir = sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LIBDIR")
    for folder in (libdir, sysconfig.get_config_var("LIBPL")):
        if name and folder and (Path(folder) / name).is_file():
            return Path(folder) / name
    return None


LIBPYTHON = _libpython()
if not HOSTS.is_dir():
    HOSTS_MISSING = f"the FMI hosts are not at {HOSTS} (../shared/tools/fmi-hosts)"
elif LIBPYTHON is None:
    HOSTS_MISSING = (f"this Python has no shared {sysconfig.get_config_var('INSTSONAME')} to preload "
                     f"(Debian: libpython{sys.version_info.major}.{sys.version_info.minor}; else --enable-shared)")
else:
    HOSTS_MISSING = None
needs_hosts = pytest.mark.skipif(HOSTS_MISSING is not None, reason=HOSTS_MISSING or "")
#: The C hosts; each needs the shared FMI hosts and a libpython to preload.
C_HOSTS = [pytest.param(name, marks=needs_hosts) for name in ("fmusim", "fmuCheck")]


@pytest.fixture(scope="module")
def plant_fmu() -> Path:
    """The Python plant FMU of the current sources, built (in a child process) once per version."""
    out = Path(tempfile.gettempdir()) / f"pus6-test-fmu-hosts-{build_fmu.source_tag()}"
    fmu = out / "Pus6Plant.fmu"
    if not fmu.is_file():
        staging = Path(tempfile.mkdtemp(prefix=out.name + "-", dir=out.parent))
        completed = subprocess.run(
            [sys.executable, str(REPO / "build_fmu.py"), "--out", str(staging), "--fmus", "plant", "--no-validate"],
            capture_output=True, text=True, timeout=300,
        )
        assert completed.returncode == 0, completed.stderr[-2000:]
        try:
            staging.rename(out)
        except OSError:  # built concurrently by another process
            shutil.rmtree(staging, ignore_errors=True)
    return fmu


def _host_env(blocked: tuple[str, ...] = (), folder: Path | None = None) -> dict[str, str]:
    """The environment of a non-Python host; ``blocked`` packages fail to import (in ``folder``)."""
    path = [sysconfig.get_paths()["purelib"]]
    if blocked:
        for name in blocked:
            (folder / name).mkdir(parents=True, exist_ok=True)
            (folder / name / "__init__.py").write_text(f"raise ImportError('{name} is hidden by the test')\n")
        path.insert(0, str(folder))
    return dict(os.environ, LD_PRELOAD=str(LIBPYTHON), PYTHONPATH=os.pathsep.join(path))


def _fmusim(fmu: Path, out: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(HOSTS / "fmusim"), "--interface-type", "cs", "--stop-time", str(STOP), "--output-interval", str(STEP),
         "--output-file", str(out), str(fmu)],
        cwd=out.parent, env=env, capture_output=True, text=True, timeout=300,
    )


def _fmucheck(fmu: Path, out: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(HOSTS / "fmuCheck.linux64"), "-k", "cs", "-s", str(STOP), "-h", str(STEP), "-o", str(out), str(fmu)],
        cwd=out.parent, env=env, capture_output=True, text=True, timeout=300,
    )


def _fmpy(fmu: Path, out: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    """fmpy's command line: a Python host, the FMU runs in its interpreter."""
    return subprocess.run(
        [sys.executable, "-c", "import sys; from fmpy.cli import main; sys.exit(main())", "simulate",
         str(fmu), "--stop-time", str(STOP), "--output-interval", str(STEP), "--output-file", str(out)],
        cwd=out.parent, env=env, capture_output=True, text=True, timeout=300,
    )


HOST_COMMANDS = {"fmusim": _fmusim, "fmuCheck": _fmucheck, "fmpy": _fmpy}


def _pose_height(path: Path) -> np.ndarray:
    """Column ``x[2]`` (m) of a host's CSV output."""
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    header = [name.strip().strip('"') for name in rows[0]]
    column = header.index("x[2]")
    return np.array([float(row[column]) for row in rows[1:]])


@pytest.mark.parametrize("host", [*C_HOSTS, "fmpy"])
def test_the_host_exits_cleanly_every_time(plant_fmu, tmp_path, host):
    env = os.environ.copy() if host == "fmpy" else _host_env()
    statuses = []
    for run in range(RUNS):
        out = tmp_path / f"run{run}.csv"
        completed = HOST_COMMANDS[host](plant_fmu, out, env)
        statuses.append(completed.returncode)
        assert completed.returncode == 0, (statuses, completed.stderr[-2000:])
        height = _pose_height(out)
        # The plant starts at home (y = 0.42 m) and, with no actuator force, falls under gravity.
        assert len(height) == round(STOP / STEP) + 1 and height[0] == pytest.approx(0.42)
        assert height[-1] < height[0]
    assert statuses == [0] * RUNS


@pytest.mark.parametrize("host", C_HOSTS)
def test_a_missing_package_is_named_on_stderr_with_logging_off(plant_fmu, tmp_path, host):
    completed = HOST_COMMANDS[host](plant_fmu, tmp_path / "out.csv", _host_env(("tomli_w",), tmp_path / "blocked"))
    assert completed.returncode != 0
    lines = [line for line in completed.stderr.splitlines() if "pus6 FMU" in line]
    assert len(lines) == 1, completed.stderr[-2000:]
    assert "cannot start: ImportError: tomli_w is hidden by the test" in lines[0]
    assert "numpy, numba, tomli_w" in lines[0] and "the Python of " in lines[0]


@needs_hosts
def test_scipy_is_not_needed(plant_fmu, tmp_path):
    with_scipy = _fmusim(plant_fmu, tmp_path / "with.csv", _host_env())
    without = _fmusim(plant_fmu, tmp_path / "without.csv", _host_env(("scipy",), tmp_path / "blocked"))
    assert with_scipy.returncode == 0 and without.returncode == 0, without.stderr[-2000:]
    np.testing.assert_array_equal(_pose_height(tmp_path / "without.csv"), _pose_height(tmp_path / "with.csv"))


@needs_hosts
def test_fmusim_steps_the_plant_with_the_child_as_pus6_does(plant_fmu, tmp_path):
    """A host pus6 did not write sets the String ``child_scenario`` (a whole scenario file) and steps the plant
    with child, harness and F/T sensor in it: every sample of its pose, the child's and the reading equals
    pus6's own coupled steps under the same (zero) inputs, to the 16 digits fmusim prints."""
    from pus6 import Mechanism, MechanismParameters
    from pus6.interaction import ForceSensor
    from pus6.interaction.coupled import WantedGait, coupled_step
    from pus6.interaction.sample import harness_reading
    from pus6.scenario import load_scenario

    setup = load_scenario("gait-td-7y-transparent").with_overrides(duration=STOP).cosimulation_setup(STEP)
    starts = [arg for i, v in enumerate(setup.x0) for arg in ("--start-value", f"x0[{i + 1}]", repr(float(v)))]
    out = tmp_path / "child.csv"
    done = subprocess.run(
        [str(HOSTS / "fmusim"), "--interface-type", "cs", "--stop-time", str(STOP), "--output-interval", str(STEP),
         *starts, "--start-value", "child_scenario", setup.child_scenario, "--output-file", str(out), str(plant_fmu)],
        cwd=tmp_path, env=_host_env(), capture_output=True, text=True, timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    with out.open() as f:
        rows = list(csv.DictReader(f))
    n = round(STOP / STEP)
    assert len(rows) == n + 1

    def columns(name: str) -> np.ndarray:
        return np.array([[float(row[f"{name}[{i}]"]) for i in range(1, 7)] for row in rows])

    # pus6's steps: the plant FMU's default mechanism (the paper's), the scenario's child, tau = wrench = 0
    plant, coupling, zeros = Mechanism(MechanismParameters.paper()), setup.child, np.zeros(6)
    wanted, sensor = WantedGait.over(coupling, n, STEP), ForceSensor(coupling.sensor, STEP)
    x, x_dot = np.array(setup.x0, dtype=float), np.zeros(6)
    y, y_dot = wanted.samples.x[0].copy(), wanted.samples.x_dot[0].copy()
    expected = {"x": [], "y": [], "f_meas": []}
    for k in range(n + 1):
        reading = harness_reading(coupling, sensor, plant.kernel_data().exact, x, x_dot, y, y_dot)[2]
        for name, value in (("x", x), ("y", y), ("f_meas", reading)):
            expected[name].append(value)
        if k < n:
            x, x_dot, y, y_dot = coupled_step(plant, coupling, wanted, k, x, x_dot, y, y_dot, zeros, zeros, STEP)
    for name, values in expected.items():
        np.testing.assert_allclose(columns(name), np.array(values), rtol=1e-14, atol=1e-13, err_msg=name)
    assert columns("x")[-1, 1] < setup.x0[1] - 0.01  # unpowered, the platform sinks, held by the harness
    assert np.abs(columns("f_meas")).max() > 10.0
