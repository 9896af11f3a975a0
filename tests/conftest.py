"""Shared fixtures and test-only helpers for the physics test suite.

Everything here is written independently of pus6's kernels (rotation matrices, the Euler-rate
map, finite differences), so that the tests compare pus6 against a second computation.
"""

from __future__ import annotations

import ctypes
import gc
import os
import shutil

import numpy as np
import pytest

from pus6 import Mechanism, MechanismParameters

#: Home pose of SPEC.md §1.
HOME = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])
#: Standard gravity (m/s^2), SPEC.md §2.
G0 = 9.80665

#: A payload rigidly fixed to the platform, with an off-centre COM and a full inertia tensor.
PAYLOAD = dict(
    payload_mass=3.0,
    payload_inertia=[[0.020, 0.001, -0.0005], [0.001, 0.030, 0.0008], [-0.0005, 0.0008, 0.025]],
    payload_com=[0.010, 0.050, -0.020],
)


# ---------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def params() -> MechanismParameters:
    return MechanismParameters.paper()


@pytest.fixture(scope="session")
def payload_params() -> MechanismParameters:
    return MechanismParameters.paper().replace(**PAYLOAD)


@pytest.fixture(scope="session")
def mech() -> Mechanism:
    """The paper's mechanism with the exact Euler-rate map."""
    return Mechanism.paper()


@pytest.fixture(scope="session")
def mech_paper() -> Mechanism:
    """The paper's mechanism with the paper's approximation omega = rates."""
    return Mechanism.paper(euler_rates="paper")


@pytest.fixture(scope="session")
def mech_payload(payload_params) -> Mechanism:
    return Mechanism(payload_params)


# ---------------------------------------------------------------------------- geometry (test-side)
def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rotation(x) -> np.ndarray:
    """R = Rx(alpha) Ry(beta) Rz(gamma) (SPEC.md §1), built from elementary rotations."""
    return rot_x(x[3]) @ rot_y(x[4]) @ rot_z(x[5])


def euler_E(x) -> np.ndarray:
    """omega = E(alpha, beta) [alpha_dot, beta_dot, gamma_dot] for R = Rx Ry Rz: the columns are
    the world-frame axes x, Rx y and Rx Ry z."""
    x_axis = np.array([1.0, 0.0, 0.0])
    y_axis = rot_x(x[3]) @ [0.0, 1.0, 0.0]
    z_axis = rot_x(x[3]) @ rot_y(x[4]) @ [0.0, 0.0, 1.0]
    return np.column_stack([x_axis, y_axis, z_axis])


def twist_map(x) -> np.ndarray:
    """[v_p; omega] = blockdiag(I, E) x_dot (exact map)."""
    T = np.eye(6)
    T[3:, 3:] = euler_E(x)
    return T


def vee(W: np.ndarray) -> np.ndarray:
    """Vector of a (nearly) skew-symmetric matrix, using its skew part."""
    A = 0.5 * (W - W.T)
    return np.array([A[2, 1], A[0, 2], A[1, 0]])


def radicands(p: MechanismParameters, x) -> np.ndarray:
    """l^2 - |r_perp|^2 per leg (SPEC.md §3), computed in the test from the parameters."""
    r = x[:3] + p.platform_joints @ rotation(x).T - p.rail_points
    along = r @ p.rail_axis
    return p.link_length**2 - (np.sum(r * r, axis=1) - along**2)


# ---------------------------------------------------------------------------- sampling and differences
def random_poses(rng: np.random.Generator, n: int, dp: float = 0.02, da: float = 0.15) -> np.ndarray:
    """n poses around home: positions within +-dp (m), angles within +-da (rad)."""
    scale = np.array([dp, dp, dp, da, da, da])
    return HOME + rng.uniform(-1.0, 1.0, (n, 6)) * scale


def random_rates(rng: np.random.Generator, n: int, dv: float = 0.2, dw: float = 1.0) -> np.ndarray:
    """n pose rates: translations within +-dv (m/s), angle rates within +-dw (rad/s)."""
    return rng.uniform(-1.0, 1.0, (n, 6)) * np.array([dv, dv, dv, dw, dw, dw])


def derivative(f, x, direction, h: float = 1e-4):
    """Fourth-order central difference of f along x + t*direction at t = 0 (test-only)."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(direction, dtype=float)
    f2, f1 = np.asarray(f(x + 2 * h * u)), np.asarray(f(x + h * u))
    m1, m2 = np.asarray(f(x - h * u)), np.asarray(f(x - 2 * h * u))
    return (-f2 + 8.0 * f1 - 8.0 * m1 + m2) / (12.0 * h)


def time_derivative(f, t: float, h: float = 1e-3):
    """Fourth-order central difference of a function of time."""
    return (-f(t + 2 * h) + 8.0 * f(t + h) - 8.0 * f(t - h) + f(t - 2 * h)) / (12.0 * h)


def fd_jacobian(f, x, h: float = 1e-5) -> np.ndarray:
    """Columns d f / d x_j by fourth-order central differences."""
    return np.column_stack([derivative(f, x, np.eye(len(x))[j], h) for j in range(len(x))])


# ---------------------------------------------------------------------------- system packages
#: Debian packages that some tests need (``./run setup`` installs them when run as root), each
#: with what shows that it is usable: a shared library (soname), an executable (name or path) or
#: a file (path).
SYSTEM_PACKAGES: dict[str, tuple[str, str]] = {
    "gcc": ("executable", "gcc"),
    "libc6-dev": ("file", "/usr/include/stdio.h"),
    "chromium": ("executable", os.environ.get("PUS6_CHROMIUM", "/usr/bin/chromium")),
    "libtbb12": ("library", "libtbb.so.12"),
    "gcc-mingw-w64-x86-64": ("executable", "x86_64-w64-mingw32-gcc"),
    "wine64": ("executable", "/usr/lib/wine/wine64"),
    "wine": ("executable", "wine"),
    "valgrind": ("executable", "valgrind"),
}
#: Comma-separated packages the tests treat as absent: what a machine without them would see.
ABSENT_PACKAGES_ENV = "PUS6_TEST_ABSENT"


def missing_system_package(package: str) -> str | None:
    """``None`` when the Debian ``package`` is usable here, else a one-line skip reason naming it.

    Parameters
    ----------
    package : str
        A key of :data:`SYSTEM_PACKAGES`.
    """
    kind, probe = SYSTEM_PACKAGES[package]
    if package not in os.environ.get(ABSENT_PACKAGES_ENV, "").split(","):
        if kind == "library":
            try:
                ctypes.CDLL(probe)
                return None
            except OSError:
                pass
        elif kind == "file":
            if os.path.isfile(probe):
                return None
        elif shutil.which(probe):
            return None
    what = {"library": "shared library", "file": "file"}.get(kind, "program")
    return f"needs Debian package {package} ({what} {probe} not found; ./run setup installs it as root)"


def needs_system_package(package: str) -> pytest.MarkDecorator:
    """A ``skipif`` mark that skips, with the reason naming ``package``, when it is missing."""
    reason = missing_system_package(package)
    return pytest.mark.skipif(reason is not None, reason=reason or "")


# ---------------------------------------------------------------------------- pythonfmu at exit
# The FMUs of this tree no longer abort the process at exit (fmu_src/bootstrap.py,
# tests/test_fmu_hosts.py), but pythonfmu 0.7.0 leaves objects behind that are unsafe for the
# cyclic garbage collector (tests/test_fmu.py), and the interpreter's finalisation collects
# once more whatever gc.disable() says. Once the session is over, leave with os._exit and
# pytest's own exit status.
_EXIT_STATUS: list[int] = []


def pytest_collection_modifyitems(session, config, items):
    """Run the tests that use the pythonfmu FMUs (the ``python_fmu_dir`` fixture) last, test_fmu.py
    at the very end: after pythonfmu FMUs were loaded in this process it is fragile (see
    :func:`python_fmu_dir`), so nothing else should run in it afterwards."""
    items.sort(key=lambda item: (_uses_pythonfmu(item), item.path.name == "test_fmu.py"))


def _uses_pythonfmu(item: pytest.Item) -> bool:
    """Whether a test asks for the pythonfmu FMUs: the fixture itself, or a parameter ``"python"``
    (tests of both FMU kinds that look the fixture up by name)."""
    callspec = getattr(item, "callspec", None)
    params = callspec.params.values() if callspec is not None else ()
    return "python_fmu_dir" in item.fixturenames or any(isinstance(v, str) and v == "python" for v in params)


def pytest_sessionfinish(session, exitstatus):
    _EXIT_STATUS.append(int(exitstatus))


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """After a run that included tests/test_docs.py: the count of Markdown blocks run and marked,
    with each mark's reason (issue 27)."""
    reports = (report for reports in terminalreporter.stats.values() for report in reports)
    if any("test_docs.py::" in getattr(report, "nodeid", "") for report in reports):
        from test_docs import summary

        for line in summary():
            terminalreporter.write_line(line)


def pytest_unconfigure(config):
    if _EXIT_STATUS and "fmpy" in __import__("sys").modules:  # FMUs are loaded in-process through fmpy
        import os
        import sys

        # os._exit drops unflushed buffers: flush pytest's own writer (the summary and closing
        # line) and every standard stream, whichever objects they are by now.
        config.get_terminal_writer().flush()
        for stream in (sys.stdout, sys.stderr, sys.__stdout__, sys.__stderr__):
            if stream is not None:
                stream.flush()
        os._exit(_EXIT_STATUS[0])


# ---------------------------------------------------------------------------- FMUs
def _fmus_once(name: str, build) -> "Path":
    """The folder ``<tmp>/<name>`` holding FMUs and their SSP, made by ``build(folder)`` (which
    returns the three FMU paths) unless an earlier session already did. Built in a staging
    folder and renamed, so a crashed or concurrent build never leaves a half folder."""
    import tempfile
    from pathlib import Path

    import build_fmu

    out = Path(tempfile.gettempdir()) / name
    if not (out / "pus6_loop.ssp").is_file():
        staging = Path(tempfile.mkdtemp(prefix=out.name + "-", dir=out.parent))
        build_fmu.write_ssp(staging, dict(zip(build_fmu.FMUS, build(staging))))
        try:
            staging.rename(out)
        except OSError:  # built concurrently by another process
            shutil.rmtree(staging, ignore_errors=True)
    return out


@pytest.fixture(scope="session")
def python_fmu_dir():
    """The pythonfmu FMUs and the SSP of the current sources, built once per source version.

    pythonfmu 0.7.0 leaves objects behind when its FMUs are freed in this process that crash
    Python's cyclic garbage collector later (seen in unrelated tests run after them, e.g. during a
    numba compile or an import). The tests that use these FMUs run last
    (:func:`pytest_collection_modifyitems`), and from the first of them on the cyclic collector is
    off for the rest of the session; reference counting still frees everything else, and the
    session ends with os._exit (:func:`pytest_unconfigure`).
    """
    import build_fmu

    gc.collect()
    gc.disable()
    return _fmus_once(f"pus6-test-fmu-{build_fmu.source_tag()}", build_fmu.build)


@pytest.fixture(scope="session")
def native_fmu_dir():
    """The native FMUs and SSP of the current sources (build_fmu.py --kind native), built once per
    version of the sources (pus6/, fmu_src/ and the C files of fmu_src/native)."""
    import hashlib
    from pathlib import Path

    import build_fmu
    from fmu_src.native.build import NativeBuildError, build_native_all

    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256(build_fmu.source_tag().encode())
    for path in sorted(p for p in (root / "fmu_src" / "native").rglob("*") if p.suffix in (".py", ".c", ".h")):
        digest.update(path.name.encode() + path.read_bytes())

    def build(folder):
        try:
            return build_native_all(folder, list(build_fmu.FMUS))
        except NativeBuildError as exc:
            pytest.fail(f"native FMU build failed: {exc}")

    return _fmus_once(f"pus6-test-fmu-native-{digest.hexdigest()[:10]}", build)


@pytest.fixture(autouse=True, scope="module")
def _collect_garbage_between_modules():
    """Collect each test module's garbage (FMU hosts, browsers, clusters, compiled kernels) when
    it ends, rather than whenever a later module's allocations trigger the collector: one CI
    run crashed in the collector while numba compiled a parallel kernel in the last module."""
    yield
    if gc.isenabled():  # off once the pythonfmu FMUs were used (python_fmu_dir)
        gc.collect()
