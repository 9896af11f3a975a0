"""One FMU instance on fmpy: :class:`FmuInstance` and the raw FMI functions of its per-step calls.

An :class:`FmuInstance` loads a ``.fmu`` with fmpy's :class:`~fmpy.fmi2.FMU2Slave`, keeps the
messages of the FMU's logger (quoted in every :class:`CoSimulationError`), sets parameters by
name and reads and writes reals through preallocated ctypes arrays; :class:`RawFunctions` are
the same ``fmi2GetReal``, ``fmi2SetReal`` and ``fmi2DoStep`` without conversions, for the loop of
:mod:`pus6.fmi.master`. fmpy is an optional dependency, imported when an instance is made.
"""

from __future__ import annotations

import ctypes
import shutil
import tempfile
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import ClassVar

from ..errors import Pus6Error

__all__ = ["CoSimulationError", "FmuInstance", "RawFunctions", "FMI2_WARNING", "fixed_arguments"]


class CoSimulationError(Pus6Error, RuntimeError):
    """An FMU call failed; the message carries the FMU's own log lines."""


#: fmi2Warning: statuses above it are failures.
FMI2_WARNING = 1


_DO_STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)


class RawFunctions:
    """``fmi2GetReal``, ``fmi2SetReal`` and ``fmi2DoStep`` of one instance for the master's loop.

    ``get(component, refs, n, values)`` and ``set(...)`` take ctypes objects only
    (``component`` a ``c_void_p``, ``refs`` and ``values`` arrays or ``c_void_p`` addresses,
    ``n`` a ``c_size_t``) and convert nothing: the fastest call ctypes has (measured in
    ``benchmarks/bench_native_fmu.py``). ``step(component, t, h, 1)`` takes Python numbers.
    :meth:`bound` gives a ``get`` or ``set`` with its arguments bound, for the master's loop.
    """

    __slots__ = ("component", "get", "set", "step")

    def __init__(self, component: int, dll: ctypes.CDLL) -> None:
        self.component = ctypes.c_void_p(component)
        library = ctypes.CDLL(dll._name, handle=dll._handle)  # the loaded library, without fmpy's signatures
        self.get, self.set = library.fmi2GetReal, library.fmi2SetReal
        self.get.restype = self.set.restype = ctypes.c_int
        self.step = _DO_STEP(ctypes.cast(dll.fmi2DoStep, ctypes.c_void_p).value)

    def bound(self, name: str, refs: ctypes.Array, n: int, values: ctypes.c_void_p) -> Callable[[], int]:
        """``get`` or ``set`` (``name``) of the ``n`` values of ``refs`` at ``values`` (an array, or a
        ``c_void_p`` whose address the caller may move between calls), called without arguments: the FMU's
        function with its arguments bound (:func:`functools.partial`; :func:`fixed_arguments`), no Python in
        between. Returns the FMI status."""
        component, references, count = fixed_arguments(self.component, refs, n)
        return partial(getattr(self, name), component, references, count, values)


def fixed_arguments(component: ctypes.c_void_p, refs: ctypes.Array, *counts: int) -> tuple:
    """The instance, the value references and the counts (``size_t``) of a get or set, converted once into the
    objects that ctypes passes on as they are (``from_param``, ``byref``): a call bound to them then converts
    only the address of its values (about 0.1 µs less per call)."""
    return ctypes.c_void_p.from_param(component.value), ctypes.byref(refs), *map(ctypes.c_size_t.from_param, counts)


class FmuInstance:
    """One FMU instance with a logger that keeps its messages, and fast real I/O.

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file.
    instance_name : str
        FMI instance name.
    """

    def __init__(self, path: str | Path, instance_name: str) -> None:
        from fmpy import extract, read_model_description  # fmpy: optional (pip install -e .[fmu])

        path = Path(path)
        if not path.is_file():
            raise CoSimulationError(f"FMU not found: {path} (build the FMUs with `python build_fmu.py`)")
        self.name = instance_name
        self.messages: list[str] = []
        self.description = read_model_description(str(path))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self._unzipped = extract(str(path), unzipdir=tempfile.mkdtemp(prefix=f"pus6_{instance_name}_"))
        self.slave = self._instantiate()
        #: ``get``, ``set`` and ``step`` taking plain addresses (int) for the component, the value
        #: references and the values: the master's loop passes addresses into its record.
        self.raw = self._raw_functions()

    def _instantiate(self):
        """Load the FMI 2.0 co-simulation FMU with fmpy's FMU2Slave and instantiate it with the logger."""
        from fmpy.fmi2 import (  # fmpy
            FMU2Slave,
            calloc,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
            free,
        )
        from fmpy.logging import addLoggerProxy  # fmpy

        self._callbacks = fmi2CallbackFunctions()
        self._logger = fmi2CallbackLoggerTYPE(self._log)  # keep a reference for the FMU's lifetime
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(self._callbacks))
        slave = FMU2Slave(
            guid=self.description.guid,
            unzipDirectory=self._unzipped,
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        self._call("fmi2Instantiate", lambda: slave.instantiate(loggingOn=True, callbacks=self._callbacks))
        return slave

    def _raw_functions(self) -> RawFunctions:
        """The per-step calls straight to the FMU's functions, without fmpy's per-call Python wrapper (a few µs
        per call)."""
        return RawFunctions(self.slave.component, self.slave.dll)

    #: The names of the calls in failure messages (:meth:`failure_message`), by their FMI 2.0 names.
    _CALL_NAMES: ClassVar[dict[str, str]] = {}

    def _log(self, env, instance, status, category, message) -> None:
        label = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"][status]
        self.messages.append(f"[{label}] {message.decode('utf-8', 'replace')}")

    def _call(self, what: str, action: Callable[[], object]) -> None:
        try:
            action()
        except Pus6Error:
            raise
        except Exception as exc:  # fmpy raises FMICallException for a status worse than warning
            raise CoSimulationError(f"{self.name}: {what} failed: {exc}{self._log_detail()}") from None

    def references(self, names: Sequence[str]) -> ctypes.Array:
        """Value references of real variables as a ctypes array (for :meth:`get`/:meth:`set`)."""
        missing = [n for n in names if n not in self.variables]
        if missing:
            raise CoSimulationError(f"{self.name}: no variable(s) {', '.join(missing)}")
        return (ctypes.c_uint * len(names))(*(self.variables[n].valueReference for n in names))

    def set_parameters(self, values: dict[str, float | int | str]) -> None:
        """Set parameters by name (Real, Integer or String, by the variable's type)."""
        for name, value in values.items():
            variable = self.variables.get(name)
            if variable is None:
                raise CoSimulationError(f"{self.name}: no parameter {name!r}")
            if variable.type == "String":
                self._call(f"setString {name}", lambda: self.slave.setString([variable.valueReference], [str(value)]))
            elif variable.type == "Integer":
                self._call(f"setInteger {name}", lambda: self.slave.setInteger([variable.valueReference], [int(value)]))
            else:
                self._call(f"setReal {name}", lambda: self.slave.setReal([variable.valueReference], [float(value)]))

    def initialise(self, start_time: float = 0.0) -> None:
        """setupExperiment, enter and exit initialisation mode."""
        self._call("fmi2SetupExperiment", lambda: self.slave.setupExperiment(startTime=start_time))
        self._call("fmi2EnterInitializationMode", self.slave.enterInitializationMode)
        self._call("fmi2ExitInitializationMode", self.slave.exitInitializationMode)

    def get(self, refs: ctypes.Array, out: ctypes.Array) -> None:
        """Read reals into the preallocated ``out`` (as many values as ``out`` holds)."""
        if self.raw.get(self.raw.component, refs, ctypes.c_size_t(len(out)), out) > FMI2_WARNING:
            self.fail("fmi2GetReal")

    def set(self, refs: ctypes.Array, values: ctypes.Array) -> None:
        """Write reals from the preallocated ``values`` (as many values as it holds)."""
        if self.raw.set(self.raw.component, refs, ctypes.c_size_t(len(values)), values) > FMI2_WARNING:
            self.fail("fmi2SetReal")

    def step(self, t: float, h: float) -> None:
        """One co-simulation step from ``t`` (s) by ``h`` (s)."""
        if self.raw.step(self.raw.component, t, h, 1) > FMI2_WARNING:
            self.fail(f"doStep at t = {t:.9g} s")

    def _log_detail(self) -> str:
        """The first lines of the last three messages of the FMU's log that are not OK."""
        errors = [m for m in self.messages if not m.startswith("[OK]")][-3:]
        return ("; FMU log: " + " | ".join(line.splitlines()[0] for line in errors)) if errors else ""

    def failure_message(self, what: str) -> str:
        """Message for a failed call (``what``: its FMI 2.0 name), with the last messages of the FMU's log."""
        return f"{self.name}: {self._CALL_NAMES.get(what, what)} failed{self._log_detail()}"

    def fail(self, what: str) -> None:
        """Raise :class:`CoSimulationError` for a failed call (:meth:`failure_message`)."""
        raise CoSimulationError(self.failure_message(what))

    def close(self) -> None:
        """Terminate and free the instance, and remove the unzipped files.

        The FMU's shared library stays loaded (no ``dlclose``): pythonfmu's library owns
        Python objects of this interpreter, and unloading it left objects that crashed the
        garbage collector later in the process.
        """
        try:
            self.slave.terminate()
            self._free()
        except Exception:  # noqa: BLE001 - closing after a failure must not mask the failure
            pass
        shutil.rmtree(self._unzipped, ignore_errors=True)

    def _free(self) -> None:
        """Free the instance (``fmi2FreeInstance``), leaving the library loaded."""
        self.slave.fmi2FreeInstance(self.slave.component)
