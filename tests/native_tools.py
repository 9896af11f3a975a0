"""Test-side helpers for native FMUs: load an instance with fmpy, call FMI functions and keep the
return status and the log, find the foreign hosts, build and run the C host of tests/native_host.c.

Nothing here comes from pus6's own co-simulation master (pus6/fmi/master.py): the tests drive the FMI
functions one by one through fmpy's ctypes bindings.
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)
from fmpy.logging import addLoggerProxy

ROOT = Path(__file__).resolve().parent.parent
#: The foreign FMI hosts of ../shared (fmusim, fmuCheck.linux64); absent on a plain clone.
FMI_HOSTS = ROOT.parent / "shared" / "tools" / "fmi-hosts"
NATIVE_HOST_SOURCE = Path(__file__).resolve().parent / "native_host.c"


def foreign_host(name: str) -> Path:
    """The FMI host ``name`` of ../shared/tools/fmi-hosts (fmusim, fmuCheck.linux64); skips the test without it."""
    path = FMI_HOSTS / name
    if not path.is_file():
        pytest.skip(f"{path} is absent (the foreign FMI hosts live in ../shared/tools/fmi-hosts)")
    return path


def holding_forces() -> np.ndarray:
    """The slider forces (N) that hold the paper's platform at rest at its home pose (the library's inverse dynamics)."""
    from pus6 import Mechanism

    plant = Mechanism.paper()
    return plant.inverse_dynamics(plant.params.home_pose, np.zeros(6), np.zeros(6))


def holding_inputs(path: Path, stop: float) -> Path:
    """A host's input file (CSV, first column time) holding :func:`holding_forces` from 0 to ``stop`` (s)."""
    header = "time," + ",".join(f"tau[{i}]" for i in range(1, 7))
    rows = [",".join(repr(float(v)) for v in (t, *holding_forces())) for t in (0.0, stop)]
    path.write_text("\n".join([header, *rows]) + "\n")
    return path

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3


class Instance:
    """One FMI 2.0 co-simulation instance of an FMU, driven call by call.

    ``messages`` collects ``(status, text)`` of every logger call; :meth:`call` returns the
    status of an FMI call instead of raising.
    """

    def __init__(self, fmu: Path, name: str = "instance", logging_on: bool = False, guid: str | None = None) -> None:
        self.description = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self._dir = extract(str(fmu), unzipdir=tempfile.mkdtemp(prefix="pus6_native_test_"))
        self._callbacks = fmi2CallbackFunctions()
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self._callbacks))
        self.slave = FMU2Slave(guid=guid or self.description.guid, unzipDirectory=self._dir,
                               modelIdentifier=self.description.coSimulation.modelIdentifier, instanceName=name)
        self.slave.instantiate(loggingOn=logging_on, callbacks=self._callbacks)

    def _log(self, env, instance, status, category, message) -> None:
        self.messages.append((status, message.decode("utf-8", "replace")))

    def call(self, function: str, *args) -> int:
        """Status of ``self.slave.<function>(*args)`` (fmpy raises for statuses worse than warning)."""
        try:
            getattr(self.slave, function)(*args)
        except FMICallException as exc:
            return int(exc.status)
        return OK

    def errors(self) -> list[str]:
        return [text for status, text in self.messages if status >= ERROR]

    def initialise(self, parameters: dict[str, float | int] | None = None) -> None:
        """setupExperiment, the parameters (by name), enter and exit initialisation mode."""
        self.slave.setupExperiment(startTime=0.0)
        self.set(parameters or {})
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()

    def try_initialise(self, parameters: dict[str, float | int]) -> int:
        """setupExperiment, the parameters, enter initialisation mode; the status of
        fmi2ExitInitializationMode (for tests of bad parameters)."""
        self.slave.setupExperiment(startTime=0.0)
        self.set(parameters)
        self.slave.enterInitializationMode()
        return self.call("exitInitializationMode")

    def set(self, values: dict[str, float | int]) -> None:
        """Set variables by name: Python ints as Integer, everything else as Real."""
        for name, value in values.items():
            if isinstance(value, int) and not isinstance(value, bool):
                self.slave.setInteger([self.vr[name]], [value])
            else:
                self.slave.setReal([self.vr[name]], [value])

    def get(self, *names: str) -> list[float]:
        return self.slave.getReal([self.vr[n] for n in names])

    def all_values(self) -> tuple[list[float], list[int]]:
        """Every Real and every Integer variable, in value-reference order."""
        reals = [v.valueReference for v in self.description.modelVariables if v.type == "Real"]
        ints = [v.valueReference for v in self.description.modelVariables if v.type == "Integer"]
        return self.slave.getReal(reals), self.slave.getInteger(ints)

    def close(self) -> None:
        self.slave.freeInstance()
        shutil.rmtree(self._dir, ignore_errors=True)


#: Where a native FMU keeps its binaries, by FMI version: (linux, windows) folders under binaries/.
PLATFORM_FOLDERS = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}


def _host_flags(fmi: int) -> list[str]:
    """Compiler flags of tests/native_host.c for FMI ``fmi`` (2 or 3), with fmpy's FMI headers."""
    import fmpy

    return ["-std=c99", "-O1", "-I", str(Path(fmpy.__file__).parent / "c-code"), *(["-DPUS6_FMI3"] if fmi == 3 else [])]


def build_native_host(out_dir: Path, fmi: int = 2) -> Path:
    """Compile tests/native_host.c (FMI ``fmi``: 2.0 or 3.0) into ``out_dir``."""
    exe = out_dir / f"native_host{fmi}"
    subprocess.run(["gcc", *_host_flags(fmi), "-g", "-Wall", "-Wextra", "-Werror", "-o", str(exe),
                    str(NATIVE_HOST_SOURCE), "-ldl"], check=True)
    return exe


def build_native_host_win64(out_dir: Path, fmi: int = 2) -> Path | None:
    """tests/native_host.c (FMI ``fmi``) cross-compiled for win64 (MinGW-w64) into ``out_dir``; None without the
    compiler."""
    compiler = shutil.which("x86_64-w64-mingw32-gcc")
    if compiler is None:
        return None
    exe = out_dir / f"native_host{fmi}.exe"
    subprocess.run([compiler, *_host_flags(fmi), "-D__USE_MINGW_ANSI_STDIO=1", "-o", str(exe),
                    str(NATIVE_HOST_SOURCE), "-static-libgcc"], check=True)
    return exe


def run_linux_and_win64(fmu: Path, args: list[str], tmp_path: Path, fmi: int = 2):
    """The values printed by tests/native_host.c for ``fmu``'s linux binary and, under wine64, for
    its win64 DLL (the host cross-compiled too), with the same ``args`` (GUID onwards; ``fmi``: the FMU's
    FMI version, 2 or 3). Skips with a reason naming the Debian package when wine64 or MinGW-w64 is missing."""
    import os

    import numpy as np
    import pytest

    wine = shutil.which("wine64") or ("/usr/lib/wine/wine64" if os.access("/usr/lib/wine/wine64", os.X_OK) else None)
    if wine is None:
        pytest.skip("needs Debian package wine64 (./run setup installs it as root)")
    identifier = fmu.stem
    linux_folder, windows_folder = PLATFORM_FOLDERS[fmi]
    with zipfile.ZipFile(fmu) as archive:
        if f"binaries/{windows_folder}/{identifier}.dll" not in archive.namelist():
            pytest.skip(f"{fmu.name} has no win64 DLL (x86_64-w64-mingw32-gcc was not installed at build time)")
    windows_host = build_native_host_win64(tmp_path, fmi)
    if windows_host is None:
        pytest.skip("needs Debian package gcc-mingw-w64-x86-64 for the win64 host")
    folder = unpack(fmu, tmp_path / "fmu")
    linux = subprocess.run([str(build_native_host(tmp_path, fmi)),
                            str(folder / "binaries" / linux_folder / f"{identifier}.so"), *args],
                           capture_output=True, text=True, timeout=300, check=False)
    assert linux.returncode == 0, linux.stderr[-2000:]
    env = dict(os.environ, WINEDEBUG="-all", WINEPREFIX=str(tmp_path / "wineprefix"))
    windows = subprocess.run([wine, str(windows_host), f"{identifier}.dll", *args], capture_output=True, text=True,
                             timeout=600, env=env, cwd=folder / "binaries" / windows_folder, check=False)
    assert windows.returncode == 0, windows.stdout[-2000:] + windows.stderr[-2000:]
    return tuple(np.array([float(v) for v in run.stdout.split()]) for run in (linux, windows))


def unpack(fmu: Path, folder: Path) -> Path:
    """Unzip ``fmu`` into ``folder`` and return it."""
    import zipfile

    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(folder)
    return folder


DUMMY = Path(__file__).resolve().parent / "native_dummy"


def build_dummy(out_dir: Path) -> Path:
    """The layer's test FMU Pus6Integrator (tests/native_dummy) built natively into ``out_dir``."""
    from fmu_src.native.build import build_native_fmu, slave_class

    return build_native_fmu(slave_class(DUMMY / "dummy_slave.py"), out_dir, [], DUMMY / "model_dummy.c",
                            DUMMY / "model_dummy.h")


def run_python(code: str, *args: str, env: dict[str, str] | None = None, timeout: float = 300.0) -> str:
    """stdout of ``python -c code args`` in its own process group, killed as a group (wine servers
    included) if it outlives ``timeout`` seconds; raises AssertionError with its output on failure."""
    import os
    import signal
    import sys

    child = subprocess.Popen([sys.executable, "-c", code, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, env=env, start_new_session=True)
    try:
        out, err = child.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(child.pid, signal.SIGKILL)
        out, err = child.communicate()
        raise AssertionError(f"child still running after {timeout:g} s, killed:\n{out[-2000:]}{err[-2000:]}") from None
    assert child.returncode == 0, out[-2000:] + err[-2000:]
    return out


NATIVE_FUZZ_SOURCE = Path(__file__).resolve().parent / "native_fuzz.c"

_LAYOUT_SOURCE = r"""
#include <stddef.h>
#include <stdio.h>
#include "fmi2_layer.h"
#define AT(member) (sizeof(StateHeader) + offsetof(ModelData, member))
#define INT_FIELD(f) printf("intfield %zu %s\n", AT(state.f), #f);
#define DOUBLE_FIELD(f) printf("doublefield %zu %s\n", AT(state.f), #f);
int main(void) {
    printf("layout %zu %zu %zu %zu %zu %zu\n", sizeof(StateHeader) + sizeof(ModelData), sizeof(StateHeader), AT(time),
           AT(initialised), AT(real), AT(integer));
    printf("intfield %zu initialised\n", AT(initialised));
    printf("doublefield %zu time\n", AT(time));
    INT_FIELDS
    DOUBLE_FIELDS
    return 0;
}
"""


def state_layout(fmu: Path, out_dir: Path, int_fields: tuple[str, ...] = (),
                 double_fields: tuple[str, ...] = ()) -> dict[str, int]:
    """Where the fields of a serialised FMU state of ``fmu`` are (byte offsets, from its own
    ``sources/`` compiled with gcc): ``size``, ``header``, ``time``, ``initialised``, ``real``,
    ``integer`` and each named ``ModelState`` member (``"head"``, ``"estimate[0]"``)."""
    import fmpy

    sources = unpack(fmu, out_dir / f"{fmu.stem}_fmu") / "sources"
    program = out_dir / f"{fmu.stem}_layout.c"
    program.write_text(_LAYOUT_SOURCE)
    exe = out_dir / f"{fmu.stem}_layout"
    subprocess.run(["gcc", "-std=c99", "-I", str(sources), "-I", str(Path(fmpy.__file__).parent / "c-code"),
                    "-DINT_FIELDS=" + " ".join(f"INT_FIELD({f})" for f in int_fields),
                    "-DDOUBLE_FIELDS=" + " ".join(f"DOUBLE_FIELD({f})" for f in double_fields),
                    "-o", str(exe), str(program)], check=True, capture_output=True, text=True)
    lines = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.splitlines()
    size, header, time, initialised, real, integer = (int(v) for v in lines[0].split()[1:])
    layout = {"size": size, "header": header, "time": time, "initialised": initialised, "real": real,
              "integer": integer}
    layout.update({line.split()[2]: int(line.split()[1]) for line in lines[1:]})
    return layout


def build_native_fuzz(out_dir: Path) -> Path:
    """Compile tests/native_fuzz.c (with fmpy's FMI 2.0 headers) into ``out_dir``."""
    import fmpy

    exe = out_dir / "native_fuzz"
    headers = Path(fmpy.__file__).parent / "c-code"
    subprocess.run(["gcc", "-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-I", str(headers), "-o", str(exe),
                    str(NATIVE_FUZZ_SOURCE), "-ldl", "-lm"], check=True)
    return exe
