"""The child-in-the-loop tables of a scenario (docs/assistance.md, *Scenario tables*).

``[child]`` (with its ``[child.gait]``, the gait the child wants: the keys of a measured
``[trajectory] kind = "gait"`` table), ``[harness]``, ``[force_sensor]``, ``[assistance]`` and the
``interaction_force_max`` key of ``[supervisor]`` become one :class:`pus6.interaction.ChildCoupling`.
Every key left out takes the default of its parameter class; the tables beside ``[child]`` need it.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from .._config import ConfigTable
from ..inputs.gait_cadence import CadenceChange
from ..inputs.gait_measured import MeasuredGaitTrajectory, read_gait_trajectory
from ..interaction import (
    AssistanceParameters,
    ChildCoupling,
    ChildParameters,
    ForceSensorParameters,
    HarnessParameters,
)

__all__ = ["CHILD_TABLES", "read_child"]

#: The tables that only a scenario with ``[child]`` may have.
CHILD_TABLES = ("harness", "force_sensor", "assistance")
_VECTORS = {"inertia": 3, "sag": 6, "stiffness": 6, "damping": 6, "admittance_mass": 6, "admittance_damping": 6,
            "field_stiffness": 6, "field_damping": 6, "error_scale": 6}
_STRINGS = {"mode", "force_source"}
_BOOLEANS = {"sync"}
_INTEGERS = {"seed"}


def _fields(table: ConfigTable | None, cls: type) -> Any:
    """An instance of the parameter class ``cls`` from the keys of ``table`` named like its fields."""
    if table is None:
        return cls()
    values: dict[str, Any] = {}
    for field in dataclasses.fields(cls):
        name = field.name
        if not table.has(name):
            continue
        if name in _VECTORS:
            values[name] = tuple(table.vector(name, _VECTORS[name]))
        elif name in _STRINGS:
            values[name] = table.string(name)
        elif name in _BOOLEANS:
            values[name] = table.boolean(name)
        else:
            number = table.number(name)
            if name in _INTEGERS and number != int(number):
                raise table.error(name, f"expected an integer, got {number:g}")
            values[name] = int(number) if name in _INTEGERS else number
    table.finish()
    with table.checking():
        return cls(**values)


def _read_gait(child: ConfigTable) -> MeasuredGaitTrajectory:
    """``[child.gait]`` (a measured gait; ``shape`` may be left out) and the cadence change."""
    raw = child.raw("gait", {})
    if not isinstance(raw, dict):
        raise child.error("gait", f"expected a table, got {raw!r}")
    table = ConfigTable({"shape": "measured", **raw}, child.source, child.key("gait"))
    if table.string("shape") != "measured":
        raise table.error("shape", 'the child walks a measured gait: shape = "measured"')

    def no_file(reader):
        raise table.error(None, "the child's gait reads no file")

    gait, _ = read_gait_trajectory(table, no_file)
    table.finish()
    if child.has("cadence_change_time") or child.has("cadence_change_factor"):
        time, factor = child.number("cadence_change_time"), child.number("cadence_change_factor", positive=True)
        with child.checking("cadence_change_factor"):
            gait = gait.with_clock(CadenceChange(gait.stride_time, time, factor))
    return gait


def read_child(root: ConfigTable, force_limit: float | None) -> ChildCoupling | None:
    """The run's :class:`~pus6.interaction.ChildCoupling` from the scenario's tables, None without ``[child]``.

    ``force_limit`` is ``[supervisor] interaction_force_max`` (N) or None.
    """
    child = root.optional_table("child")
    tables = {name: root.optional_table(name) for name in CHILD_TABLES}
    if child is None:
        present = [name for name, table in tables.items() if table is not None]
        if present:
            raise root.error(present[0], "needs a [child] table: it describes the child in the loop")
        if force_limit is not None:
            raise root.error("supervisor", "interaction_force_max needs a [child] table (the child in the loop)")
        return None
    gait = _read_gait(child)
    parameters = _fields(child, ChildParameters)
    with root.checking("child"):
        return ChildCoupling(
            parameters, gait, _fields(tables["harness"], HarnessParameters),
            _fields(tables["force_sensor"], ForceSensorParameters), _fields(tables["assistance"], AssistanceParameters),
            force_limit,
        )
