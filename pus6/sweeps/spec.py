"""Sweep files: what to vary in a scenario, read and checked from TOML.

Format (docs/sweeps.md)::

    name = "eps-vs-step"           # default: the file name without .toml
    scenario = "paper-case1"       # built-in name, or a scenario file (relative to this file)

    [overrides]                    # fixed changes to the base scenario, dotted keys
    duration = 1.0
    model_error.eps_G = 0.0        # TOML dotted keys; "disturbance.amplitude[4]" = 0.2 indexes an array

    [[axis]]                       # a grid axis
    key = "model_error.eps_M"
    values = [0.0, 0.1]

    [[axis]]
    key = "controller.digital-ade-nftsm.bandwidth"
    linspace = [40.0, 120.0, 5]    # start, stop, number of values (both ends included)

    [[axis]]                       # a random axis: `samples` draws with its own seed
    key = "payload.mass"
    distribution = "uniform"       # uniform (low, high), loguniform (low, high > 0),
    low = 0.0                      # normal (mean, std), integers (low, high, both included)
    high = 45.0
    samples = 20
    seed = 1

    [[axis]]                       # axes with the same `zip` label vary together (same length)
    key = "simulation.step"
    values = [0.001, 0.002]
    zip = "h"

    [[axis]]                       # the base scenario itself may be an axis (then the
    key = "scenario"               # top-level `scenario` may be left out)
    values = ["paper-case1", "paper-case2", "gait-td-7y"]

    [plots]
    stability = ["model_error.eps_M", "simulation.step"]   # axes of the stability map

The points are the Cartesian product of the axes (zipped axes count as one), in file order,
the last axis varying fastest. Any problem raises :class:`~pus6.errors.ScenarioError` naming
the file, the key (``axis[2].linspace``) and the value.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

from .._config import ConfigTable
from ..errors import InputError, ScenarioError
from ..scenario import Scenario, builtin_scenarios, load_scenario
from ..tables import read_input_text
from .keys import check_key, set_key

__all__ = ["AxisSpec", "SweepSpec", "load_sweep", "sweep_from_text", "plain_name_problem", "DISTRIBUTIONS",
           "FIXED_COLUMNS", "SCENARIO_AXIS"]

#: Random distributions of an axis and their parameters.
DISTRIBUTIONS: dict[str, tuple[str, str]] = {
    "uniform": ("low", "high"),
    "loguniform": ("low", "high"),
    "normal": ("mean", "std"),
    "integers": ("low", "high"),
}
#: Key of the axis over base scenarios (built-in names or files, like the top-level ``scenario``).
SCENARIO_AXIS = "scenario"
#: Columns of the results table besides the axes and the metrics (:mod:`pus6.sweeps.table`).
FIXED_COLUMNS = ("point", "point_hash", "status", "stop_reason", "point_wall_time_s", "worker", "seed")


@dataclasses.dataclass(frozen=True)
class AxisSpec:
    """One ``[[axis]]`` table.

    Attributes
    ----------
    key : str
        Dotted scenario key (its column name in the results table).
    kind : {"values", "linspace", "random"}
        How the values are given.
    values : tuple
        The values (``kind = "values"``).
    linspace : tuple of (float, float, int)
        Start, stop and count (``kind = "linspace"``).
    distribution : str
        One of :data:`DISTRIBUTIONS` (``kind = "random"``), with its ``parameters``,
        ``samples`` draws and ``seed``.
    zip : str or None
        Label shared by the axes that vary together.
    """

    key: str
    kind: str
    values: tuple[Any, ...] = ()
    linspace: tuple[float, float, int] | None = None
    distribution: str = ""
    parameters: tuple[float, float] = (0.0, 0.0)
    samples: int = 0
    seed: int = 0
    zip: str | None = None

    @property
    def size(self) -> int:
        """Number of values of the axis."""
        if self.kind == "values":
            return len(self.values)
        if self.kind == "linspace":
            return self.linspace[2]
        return self.samples


@dataclasses.dataclass(frozen=True, eq=False)
class SweepSpec:
    """A sweep file read and checked (module docstring).

    Attributes
    ----------
    name : str
        Sweep name (default output folder).
    scenario : str
        Built-in scenario name or absolute path of the scenario file; the first value of the
        ``scenario`` axis when there is one.
    overrides : dict of str to value
        Fixed changes by dotted key.
    axes : tuple of AxisSpec
    stability : tuple of two str, or None
        Axes of the stability map; default the first two axes with numeric values.
    source : str
        The sweep file (for messages).
    text : str
        The sweep file as read.
    """

    name: str
    scenario: str
    overrides: dict[str, Any]
    axes: tuple[AxisSpec, ...]
    stability: tuple[str, str] | None
    source: str
    text: str

    @property
    def axis_keys(self) -> tuple[str, ...]:
        return tuple(axis.key for axis in self.axes)

    @property
    def scenarios(self) -> tuple[str, ...]:
        """The base scenarios: the values of the ``scenario`` axis, or the top-level one."""
        for axis in self.axes:
            if axis.key == SCENARIO_AXIS:
                return tuple(axis.values)
        return (self.scenario,)

    def base(self, scenario: str | None = None) -> Scenario:
        """The base scenario (default :attr:`scenario`, else one of :attr:`scenarios`) with the
        overrides applied.

        Raises
        ------
        ScenarioError
            Naming the sweep file and the scenario's own message (which names the key).
        """
        scenario = load_scenario(self.scenario if scenario is None else scenario)
        try:
            return apply_values(scenario, self.overrides)
        except (ScenarioError, InputError) as exc:
            raise ScenarioError(f"{self.source}: [overrides]: {exc}") from None


def apply_values(scenario: Scenario, values: dict[str, Any]) -> Scenario:
    """``scenario`` with the values at dotted keys set (checked as a whole scenario).

    Raises
    ------
    ScenarioError, InputError
        From the scenario reader (naming the key) or a malformed key.
    """
    if not values:
        return scenario
    data = copy.deepcopy(scenario.data)
    for key, value in values.items():
        set_key(data, key, value)
    return Scenario(data, scenario.source, scenario.base_dir, scenario.text, {**scenario.overrides, **values})


def plain_name_problem(name: str) -> str | None:
    """Why ``name`` cannot name a folder inside another (``results/sweep-<name>-...``), or None:
    it must be non-empty, without path separators, ``..``, a leading dot or control characters."""
    if not name:
        return "it is empty"
    if "/" in name or "\\" in name:
        return "it holds a path separator"
    if ".." in name or name.startswith("."):
        return "it holds '..' or starts with a dot"
    if not name.isprintable():
        return "it holds control characters"
    return None


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Dotted keys of the leaves of nested tables (arrays, tables of arrays included, are leaves)."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out.update(_flatten(value, dotted))
        else:
            out[dotted] = value
    return out


def _read_axis(table: ConfigTable) -> AxisSpec:
    key = table.string("key")
    with table.checking("key"):
        check_key(key)
    zip_label = table.string("zip", None)
    given = [name for name in ("values", "linspace", "distribution") if table.has(name)]
    if len(given) != 1:
        raise table.error(
            None, f"give exactly one of values, linspace or distribution for axis {key!r}, got "
            + (", ".join(given) if given else "none")
        )
    if given == ["values"]:
        values = table.raw("values")
        if not isinstance(values, list) or not values:
            raise table.error("values", f"expected a non-empty array of values, got {values!r}")
        if any(isinstance(v, dict) for v in values):
            raise table.error("values", "expected values (numbers, strings, booleans or arrays), not tables")
        axis = AxisSpec(key, "values", values=tuple(values), zip=zip_label)
    elif given == ["linspace"]:
        raw = table.raw("linspace")
        if not (isinstance(raw, list) and len(raw) == 3 and isinstance(raw[2], int) and not isinstance(raw[2], bool)):
            raise table.error("linspace", f"expected [start, stop, count] with an integer count, got {raw!r}")
        start, stop = table.vector("linspace", 3)[:2]
        if raw[2] < 1:
            raise table.error("linspace", f"the count must be at least 1, got {raw[2]}")
        axis = AxisSpec(key, "linspace", linspace=(float(start), float(stop), raw[2]), zip=zip_label)
    else:
        axis = _read_random_axis(table, key, zip_label)
    table.finish()
    return axis


def _read_random_axis(table: ConfigTable, key: str, zip_label: str | None) -> AxisSpec:
    distribution = table.string("distribution", choices=tuple(DISTRIBUTIONS))
    first, second = (table.number(name) for name in DISTRIBUTIONS[distribution])
    names = DISTRIBUTIONS[distribution]
    if distribution == "normal" and second < 0:
        raise table.error("std", f"expected a standard deviation >= 0, got {second:g}")
    if distribution != "normal" and not first <= second:
        raise table.error("high", f"expected {names[0]} <= {names[1]}, got {first:g} > {second:g}")
    if distribution == "loguniform" and first <= 0:
        raise table.error("low", f"a log-uniform distribution needs low > 0, got {first:g}")
    if distribution == "integers" and not (first.is_integer() and second.is_integer()):
        raise table.error("low", f"integer bounds expected, got {first:g} and {second:g}")
    samples, seed = table.raw("samples"), table.raw("seed", 0)
    for name, value, least in (("samples", samples, 1), ("seed", seed, 0)):
        if not isinstance(value, int) or isinstance(value, bool) or value < least:
            raise table.error(name, f"expected an integer >= {least}, got {value!r}")
    return AxisSpec(
        key, "random", distribution=distribution, parameters=(first, second), samples=samples, seed=seed,
        zip=zip_label,
    )


def _check_axes(root: ConfigTable, axes: list[AxisSpec]) -> None:
    """Distinct keys that clash with no fixed column, and zipped axes of equal lengths."""
    seen: dict[str, int] = {}
    for n, axis in enumerate(axes, start=1):
        if axis.key in seen:
            raise root.error(f"axis[{n}].key", f"{axis.key!r} is already the key of axis[{seen[axis.key]}]")
        if axis.key in FIXED_COLUMNS:
            raise root.error(f"axis[{n}].key", f"{axis.key!r} is the name of a column of the results table")
        seen[axis.key] = n
    sizes: dict[str, tuple[int, int]] = {}
    for n, axis in enumerate(axes, start=1):
        if axis.zip is None:
            continue
        if axis.zip in sizes and sizes[axis.zip][1] != axis.size:
            first, size = sizes[axis.zip]
            raise root.error(
                f"axis[{n}].zip", f"zipped axes {axis.zip!r} need equal lengths: axis[{first}] has {size} values, "
                f"axis[{n}] ({axis.key}) has {axis.size}"
            )
        sizes.setdefault(axis.zip, (n, axis.size))


def _read_plots(root: ConfigTable, axes: list[AxisSpec]) -> tuple[str, str] | None:
    plots = root.table("plots", {})
    stability = plots.raw("stability", None)
    plots.finish()
    if stability is None:
        return None
    keys = [axis.key for axis in axes]
    if not (isinstance(stability, list) and len(stability) == 2 and all(k in keys for k in stability)):
        raise plots.error("stability", f"expected two axis keys out of {keys}, got {stability!r}")
    return stability[0], stability[1]


def sweep_from_text(text: str, source: str = "<text>", base_dir: str | Path | None = None) -> SweepSpec:
    """Read a sweep from TOML text; a scenario file is looked up relative to ``base_dir``.

    Raises
    ------
    ScenarioError
        Naming ``source``, the key and the problem.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    root = ConfigTable(data, source)
    default_name = Path(source).stem if source.endswith(".toml") else "sweep"
    name = root.string("name", default_name)
    problem = plain_name_problem(name)
    if problem is not None:
        raise root.error("name", f"the sweep's name {name!r} (default: the file name) must be a plain name: {problem}")
    root.string("description", "")
    overrides = _flatten(root.table("overrides", {}).data)
    for key in overrides:
        with root.checking(f"overrides.{key}"):
            check_key(key)
    axes = [_read_axis(table) for table in root.tables("axis")]
    if not axes:
        raise root.error("axis", "a sweep needs at least one [[axis]] table")
    _check_axes(root, axes)
    axes = [_scenario_axis(root, n, axis, base_dir) for n, axis in enumerate(axes, start=1)]
    scenarios = [axis.values for axis in axes if axis.key == SCENARIO_AXIS]
    if scenarios:
        root.allow("scenario")
        if root.has("scenario"):
            raise root.error("scenario", "the base scenario is also an [[axis]] with key 'scenario'; give one")
        scenario = scenarios[0][0]
    else:
        scenario = _scenario_source(root, "scenario", root.string("scenario"), base_dir)
    stability = _read_plots(root, axes)
    root.finish()
    return SweepSpec(name, scenario, overrides, tuple(axes), stability, source, text)


def _scenario_source(root: ConfigTable, key: str, scenario: str, base_dir: str | Path | None) -> str:
    """A built-in name as it is, a scenario file as an absolute path (relative to ``base_dir``);
    anything else a ScenarioError naming the sweep file and ``key``."""
    candidate = Path(base_dir or ".") / scenario
    if scenario.endswith(".toml") or candidate.is_file():
        if not candidate.is_file():
            raise root.error(key, f"no scenario file {candidate}")
        return str(candidate.resolve())
    builtins = builtin_scenarios()
    if scenario not in builtins:
        raise root.error(key, f"{scenario!r} is not a built-in scenario (one of {', '.join(builtins)}) nor a scenario "
                              f"file (no file {candidate})")
    return scenario


def _scenario_axis(root: ConfigTable, n: int, axis: AxisSpec, base_dir: str | Path | None) -> AxisSpec:
    """The ``scenario`` axis with its files resolved; other axes as they are."""
    if axis.key != SCENARIO_AXIS:
        return axis
    key = f"axis[{n}].values"
    if axis.kind != "values" or not all(isinstance(v, str) for v in axis.values):
        raise root.error(key, "the scenario axis takes values: built-in scenario names or scenario files")
    values = (_scenario_source(root, f"{key}[{i}]", v, base_dir) for i, v in enumerate(axis.values, start=1))
    return dataclasses.replace(axis, values=tuple(values))


def load_sweep(path: str | Path) -> SweepSpec:
    """Read a sweep file (module docstring)."""
    path = Path(path)
    return sweep_from_text(read_input_text(path, "sweep file"), str(path), path.parent)
