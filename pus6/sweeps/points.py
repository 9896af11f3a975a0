"""The points of a sweep: axis values, their product, and each point's resolved scenario.

:func:`axis_values` turns one ``[[axis]]`` into its values (a grid, or random draws from the
axis's own seed, so a sweep file always gives the same points); :func:`expand` forms the
points, the Cartesian product of the axes with zipped axes (same ``zip`` label) moving
together. :func:`resolve` applies a point to the base scenario and names it by the hash of
the resolved scenario (:func:`point_hash`), which is how ``--resume`` recognises a point;
:func:`resolved_points` resolves a sweep's points one by one as they are asked for.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import math
from collections.abc import Iterator
from typing import Any

import numpy as np

from .. import libm
from .._config import dumps
from ..errors import Pus6Error
from ..scenario import Scenario
from .keys import set_key
from .spec import SCENARIO_AXIS, AxisSpec, SweepSpec

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

__all__ = [
    "Point",
    "ResolvedPoint",
    "axis_values",
    "expand",
    "point_hash",
    "resolve",
    "resolved_points",
    "scenario_seed",
]


@dataclasses.dataclass(frozen=True)
class Point:
    """One point of a sweep: its number (0-based, in expansion order) and its value per axis key."""

    index: int
    values: dict[str, Any]


@dataclasses.dataclass(frozen=True)
class ResolvedPoint:
    """A point applied to the base scenario.

    Attributes
    ----------
    point : Point
    point_hash : str
        :func:`point_hash` of the resolved scenario.
    scenario_toml : str
        The resolved scenario as self-contained TOML (input files by absolute path); empty
        when the scenario is invalid.
    seed : int or None
        :func:`scenario_seed` of the resolved scenario.
    error : str
        Why the scenario is invalid (the scenario reader's message, naming the key); ``""``
        for a valid one.
    """

    point: Point
    point_hash: str
    scenario_toml: str
    seed: int | None
    error: str = ""


def _plain(value: Any) -> Any:
    """numpy scalars as Python numbers (for TOML and the results table)."""
    return value.item() if isinstance(value, np.generic) else value


def axis_values(axis: AxisSpec) -> list[Any]:
    """The values of one axis: as given, ``numpy.linspace``, or ``samples`` draws of
    ``numpy.random.default_rng(seed)`` from its distribution."""
    if axis.kind == "values":
        return list(axis.values)
    if axis.kind == "linspace":
        start, stop, count = axis.linspace
        return [float(v) for v in np.linspace(start, stop, count)]
    rng = np.random.default_rng(axis.seed)
    first, second = axis.parameters
    if axis.distribution == "uniform":
        draws = rng.uniform(first, second, axis.samples)
    elif axis.distribution == "loguniform":
        draws = libm.exp(rng.uniform(math.log(first), math.log(second), axis.samples))  # the same bits on every CPU
    elif axis.distribution == "normal":
        draws = rng.normal(first, second, axis.samples)
    else:
        draws = rng.integers(int(first), int(second), axis.samples, endpoint=True)
    return [_plain(v) for v in draws]


def expand(spec: SweepSpec) -> list[Point]:
    """Every point of the sweep, the last axis (or zip group) varying fastest."""
    groups: list[list[AxisSpec]] = []
    labels: dict[str, list[AxisSpec]] = {}
    for axis in spec.axes:
        if axis.zip is None:
            groups.append([axis])
        elif axis.zip in labels:
            labels[axis.zip].append(axis)
        else:
            labels[axis.zip] = [axis]
            groups.append(labels[axis.zip])
    # Each group's entries: one dict of values per position along it.
    entries = []
    for group in groups:
        columns = {axis.key: axis_values(axis) for axis in group}
        size = len(next(iter(columns.values())))
        entries.append([{key: values[i] for key, values in columns.items()} for i in range(size)])
    points = []
    for index, combination in enumerate(itertools.product(*entries)):
        values: dict[str, Any] = {}
        for part in combination:
            values.update(part)
        points.append(Point(index, {key: values[key] for key in spec.axis_keys}))
    return points


def point_hash(text: str, engine: str) -> str:
    """16 hex digits of SHA-256 over the engine name and the resolved scenario's TOML text
    (comment lines dropped, so neither the source path nor the override list matters)."""
    body = "\n".join(line for line in text.splitlines() if not line.lstrip().startswith("#"))
    return hashlib.sha256(f"{engine}\n{body}".encode()).hexdigest()[:16]


def scenario_seed(data: dict[str, Any]) -> int | None:
    """The first integer at a key named ``seed`` in the scenario tables (depth first, file
    order; e.g. ``sensing.seed``), None if there is none."""
    for key, value in data.items():
        if key == "seed" and isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, dict):
            found = scenario_seed(value)
            if found is not None:
                return found
    return None


def base_data(base: Scenario) -> dict[str, Any]:
    """The base scenario as a self-contained document: its normalised tables (input files by
    absolute path) with its name, so a worker can read it from text alone."""
    data = tomllib.loads(base.to_toml())
    data.setdefault("name", base.name)
    return data


def resolve(base: Scenario, data: dict[str, Any], point: Point, engine: str) -> ResolvedPoint:
    """Apply ``point`` to its base scenario (``data`` from :func:`base_data`; the value of a
    ``scenario`` axis names the base and is not set as a key) and check it.

    An invalid scenario (a key the schema rejects, an impossible value) is not an error here:
    it comes back with ``error`` set, to become a row of the table.
    """
    values = {key: _plain(value) for key, value in point.values.items()}
    changed = copy.deepcopy(data)
    try:
        for key, value in values.items():
            if key != SCENARIO_AXIS:  # the base itself, already chosen
                set_key(changed, key, value)
        scenario = Scenario(changed, base.source, base.base_dir, base.text, {**base.overrides, **values})
    except Pus6Error as exc:
        text = dumps(changed)
        return ResolvedPoint(point, point_hash(text, engine), "", scenario_seed(changed), str(exc))
    text = scenario.to_toml()
    return ResolvedPoint(point, point_hash(text, engine), text, scenario_seed(changed))


def resolved_points(spec: SweepSpec, engine: str) -> Iterator[ResolvedPoint]:
    """Every point of ``spec`` resolved (:func:`resolve`), in point order, each one only when
    it is asked for (a few ms each); the base scenarios are read first, once each.

    Raises
    ------
    ScenarioError
        If a base scenario with the sweep's overrides is invalid (before the first point).
    """
    points = expand(spec)
    bases: dict[str, tuple[Scenario, dict[str, Any]]] = {}
    for point in points:
        name = point.values.get(SCENARIO_AXIS, spec.scenario)
        if name not in bases:
            base = spec.base(name)
            bases[name] = (base, base_data(base))
    return (resolve(*bases[point.values.get(SCENARIO_AXIS, spec.scenario)], point, engine) for point in points)
