"""FMI 3.0 co-simulation FMUs on fmpy (:class:`Fmi3Instance`), and opening an FMU of either version (:func:`open_fmu`).

An :class:`Fmi3Instance` is an :class:`~pus6.fmi.instance.FmuInstance` on fmpy's
:class:`~fmpy.fmi3.FMU3Slave`: the same interface, so pus6's master runs the FMI 3.0 builds of the
native FMUs (``build_fmu.py --kind native --fmi 3``) with the loop it runs the FMI 2.0 ones with.
The master names variables per element, as FMI 2.0 declares them (``x[1]`` ... ``x[6]``); FMI 3.0
declares ``x`` as one array with one value reference, which a get or set moves whole, so
:meth:`Fmi3Instance.references` turns a list of element names into the references of the whole arrays
it covers (refusing a part of an array), and :meth:`Fmi3Instance.set_parameters` completes an array
whose elements are given in part from its start values. fmpy is an optional dependency, imported when
an instance is made.
"""

from __future__ import annotations

import ctypes
import zipfile
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import ClassVar
from xml.etree.ElementTree import fromstring

import numpy as np

from .instance import CoSimulationError, FmuInstance, fixed_arguments

__all__ = ["Fmi3Instance", "array_references", "check_one_fmi_version", "fmi_version", "open_fmu"]

#: ``fmi3DoStep``'s prototype: its four outputs (event, termination and early-return flags, the last time
#: reached) as plain addresses, which ctypes passes on faster than pointer objects.
_DO_STEP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                            ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)


def fmi_version(path: str | Path) -> str:
    """The ``fmiVersion`` of the FMU ``path`` ("2.0", "3.0", ...), from its ``modelDescription.xml``."""
    try:
        with zipfile.ZipFile(path) as archive:
            return fromstring(archive.read("modelDescription.xml")).get("fmiVersion", "")
    except (OSError, KeyError, zipfile.BadZipFile) as exc:
        raise CoSimulationError(f"cannot read the model description of {path}: {exc}") from None


def check_one_fmi_version(paths: Sequence[Path]) -> str:
    """The one FMI version of the FMUs ``paths``; :class:`CoSimulationError` naming each file's version when
    they differ (a folder mixing the builds of ``--fmi 2`` and ``--fmi 3``) or one is not 2.0 or 3.0."""
    versions = {Path(path).name: fmi_version(path) for path in paths if Path(path).is_file()}
    found = set(versions.values())
    listed = ", ".join(f"{name} {version}" for name, version in versions.items())
    if len(found) > 1:
        raise CoSimulationError(f"the FMUs mix FMI versions ({listed}): build all of them with the same --fmi")
    if found - {"2.0", "3.0"}:
        raise CoSimulationError(f"pus6's master runs FMI 2.0 and 3.0 FMUs, not {listed}")
    return found.pop() if found else "2.0"


def open_fmu(path: str | Path, instance_name: str) -> FmuInstance:
    """An instance of the FMU ``path``: an :class:`Fmi3Instance` for FMI 3.0, else an
    :class:`~pus6.fmi.instance.FmuInstance` (FMI 2.0)."""
    path = Path(path)
    if path.is_file() and fmi_version(path) == "3.0":
        return Fmi3Instance(path, instance_name)
    return FmuInstance(path, instance_name)


def array_references(values: Sequence[int]) -> ctypes.Array:
    """Value references of FMI 3.0 variables as a ctypes ``c_uint`` array that carries their count ``nvr``
    (``c_size_t``) for the raw calls, which are given the number of values, not of references."""
    refs = type("ArrayReferences", (ctypes.c_uint * len(values),), {})(*values)
    refs.nvr = ctypes.c_size_t(len(values))
    return refs


class Fmi3RawFunctions:
    """``fmi3GetFloat64``, ``fmi3SetFloat64`` and ``fmi3DoStep`` of one instance, called as the master calls
    :class:`~pus6.fmi.instance.RawFunctions`: ``get(component, refs, n, values)`` with ``refs`` from
    :func:`array_references` and ``n`` the number of values (``c_size_t``), ``step(component, t, h, 1)``,
    and :meth:`bound`.

    ``step`` is the FMU's ``fmi3DoStep`` itself, declared once with its four outputs defaulting to fixed
    buffers of this object (the step's event, termination and early-return flags are not read: a failed
    step returns an error), so that ctypes fills them in without a Python call in between.
    """

    __slots__ = ("_functions", "_outputs", "component", "get", "set", "step")

    def __init__(self, component: int, dll: ctypes.CDLL) -> None:
        self.component = ctypes.c_void_p(component)
        library = ctypes.CDLL(dll._name, handle=dll._handle)  # the loaded library, without fmpy's signatures
        get, put = library.fmi3GetFloat64, library.fmi3SetFloat64
        get.restype = put.restype = ctypes.c_int
        self._functions = {"get": get, "set": put}
        self._outputs = (ctypes.c_bool * 3)(), ctypes.c_double()
        flags, reached = (ctypes.addressof(output) for output in self._outputs)
        outputs = (flags, flags + 1, flags + 2, reached)
        names = ("eventHandlingNeeded", "terminateSimulation", "earlyReturn", "lastSuccessfulTime")
        inputs = ((1, "instance"), (1, "currentCommunicationPoint"), (1, "communicationStepSize"),
                  (1, "noSetFMUStatePriorToCurrentPoint"))
        self.step = _DO_STEP(("fmi3DoStep", library), inputs + tuple((1, n, a) for n, a in zip(names, outputs)))
        self.get = lambda component, refs, n, values: get(component, refs, refs.nvr, values, n)
        self.set = lambda component, refs, n, values: put(component, refs, refs.nvr, values, n)

    def bound(self, name: str, refs: ctypes.Array, n: int, values: ctypes.c_void_p) -> Callable[[], int]:
        """As :meth:`pus6.fmi.instance.RawFunctions.bound`: ``fmi3GetFloat64`` or ``fmi3SetFloat64`` of the
        ``n`` values of the arrays ``refs`` at ``values``, its five arguments bound."""
        component, references, count, values_count = fixed_arguments(self.component, refs, len(refs), n)
        return partial(self._functions[name], component, references, count, values, values_count)


class Fmi3Instance(FmuInstance):
    """One FMI 3.0 co-simulation instance: :class:`~pus6.fmi.instance.FmuInstance`'s interface on fmpy's
    FMU3Slave, variables named per element as in FMI 2.0 (module docstring).

    Parameters
    ----------
    path : str or Path
        The ``.fmu`` file (FMI 3.0, with co-simulation).
    instance_name : str
        FMI instance name.
    """

    _CALL_NAMES: ClassVar[dict[str, str]] = {"fmi2GetReal": "fmi3GetFloat64", "fmi2SetReal": "fmi3SetFloat64"}

    def _instantiate(self):
        """Load the FMU with fmpy's FMU3Slave and instantiate it for co-simulation with the logger."""
        from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback  # fmpy

        self._logger = fmi3LogMessageCallback(self._log3)  # keep a reference for the FMU's lifetime
        slave = FMU3Slave(
            guid=self.description.guid,
            unzipDirectory=self._unzipped,
            modelIdentifier=self.description.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        self._call("fmi3InstantiateCoSimulation", lambda: slave.instantiate(loggingOn=True, logMessage=self._log3))
        if not slave.component:
            raise CoSimulationError(f"{self.name}: fmi3InstantiateCoSimulation failed{self._log_detail()}")
        return slave

    def _raw_functions(self) -> Fmi3RawFunctions:
        return Fmi3RawFunctions(self.slave.component, self.slave.dll)

    def _log3(self, env, status, category, message) -> None:
        self._log(env, None, status, category, message)

    def _elements(self, name: str) -> list[str]:
        """The per-element names of the FMI 3.0 variable ``name`` in storage order (``x[1]`` ..., or ``name``)."""
        shape = tuple(int(d.start) for d in self.variables[name].dimensions)
        if not shape:
            return [name]
        return [f"{name}[{','.join(str(i + 1) for i in index)}]" for index in np.ndindex(shape)]

    def _variables_of(self, names: Sequence[str]) -> list[str]:
        """The FMI 3.0 variables whose elements ``names`` lists, whole and in order, else :class:`CoSimulationError`."""
        variables, i = [], 0
        while i < len(names):
            base = names[i].split("[", 1)[0]
            if base not in self.variables:
                raise CoSimulationError(f"{self.name}: no variable {names[i]}")
            elements = self._elements(base)
            if list(names[i : i + len(elements)]) != elements:
                raise CoSimulationError(f"{self.name}: the names from {names[i]} on do not give the whole FMI 3.0 variable "
                                        f"{base} ({elements[0]} .. {elements[-1]}), which a get or set moves whole")
            variables.append(base)
            i += len(elements)
        return variables

    def references(self, names: Sequence[str]) -> ctypes.Array:
        """Value references of the Float64 variables whose elements ``names`` lists, whole and in order
        (``x[1]`` .. ``x[6]``: the reference of ``x``), for :meth:`get`/:meth:`set` and the raw calls."""
        return array_references([self.variables[v].valueReference for v in self._variables_of(names)])

    def set_parameters(self, values: dict[str, float | int]) -> None:
        """Set parameters by element name (Float64 or Int32, by the variable's type); an array given in part
        keeps its start values elsewhere."""
        arrays: dict[str, dict[str, float | int]] = {}
        for name, value in values.items():
            base = name.split("[", 1)[0]
            if base not in self.variables or name not in self._elements(base):
                raise CoSimulationError(f"{self.name}: no parameter {name!r}")
            arrays.setdefault(base, {})[name] = value
        for base, given in arrays.items():
            variable = self.variables[base]
            elements = self._elements(base)
            starts = (variable.start or "").split() or ["0"] * len(elements)
            chosen = [given.get(element, start) for element, start in zip(elements, starts)]
            if variable.type == "Int32":
                setter, cast = self.slave.setInt32, int
            else:
                setter, cast = self.slave.setFloat64, float
            self._call(f"set {base}", partial(setter, [variable.valueReference], [cast(v) for v in chosen]))

    def initialise(self, start_time: float = 0.0) -> None:
        """Enter (with the start time) and exit initialisation mode."""
        self._call("fmi3EnterInitializationMode", lambda: self.slave.enterInitializationMode(startTime=start_time))
        self._call("fmi3ExitInitializationMode", self.slave.exitInitializationMode)

    def _free(self) -> None:
        """Free the instance (``fmi3FreeInstance``), leaving the library loaded."""
        self.slave.fmi3FreeInstance(self.slave.component)
