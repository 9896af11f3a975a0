"""Test-side helpers around pus6's :class:`~pus6.fmi.instance.FmuInstance`: open one with parameters, set and get
variables by name (the tests that step an FMU by hand, both kinds alike)."""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from pus6.fmi.instance import FmuInstance

__all__ = ["get_values", "open_instance", "set_values"]


def open_instance(path: Path, role: str, parameters: dict) -> FmuInstance:
    """The FMU at ``path`` instantiated as ``role`` with ``parameters`` (by name) set, not yet initialised."""
    unit = FmuInstance(path, role)
    unit.set_parameters(parameters)
    return unit


def set_values(unit: FmuInstance, values: dict[str, float]) -> None:
    """Set the Real variables ``values`` (by name)."""
    refs = unit.references(list(values))
    unit.set(refs, (ctypes.c_double * len(values))(*values.values()))


def get_values(unit: FmuInstance, names: list[str]) -> np.ndarray:
    """The Real variables ``names``."""
    out = (ctypes.c_double * len(names))()
    unit.get(unit.references(names), out)
    return np.array(out)
