"""Typed, checked access to one table of a parsed TOML file (private helper of pus6.scenario).

:class:`ConfigTable` wraps a ``dict`` from ``tomllib`` together with the file it came from
and its dotted position in the file. Each accessor checks the type and shape of one value
and raises :class:`~pus6.errors.ScenarioError` naming the file, the full key (for example
``disturbance[2].amplitude``) and the problem; :meth:`ConfigTable.finish` rejects keys that
no accessor asked for.
"""

from __future__ import annotations

import contextlib
import json
import math
import re
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from .errors import Pus6Error, ScenarioError

__all__ = ["ConfigTable", "REQUIRED", "dumps"]


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: Default marker of a key that must be present.
REQUIRED: Any = _Required()


def _type_name(value: Any) -> str:
    return {bool: "a boolean", str: "a string", dict: "a table", list: "an array"}.get(
        type(value), type(value).__name__
    )


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class ConfigTable:
    """One TOML table with the file name and key path needed for error messages.

    Parameters
    ----------
    data : dict
        The table as parsed by ``tomllib``.
    source : str
        The file (or other origin) for messages.
    path : str
        Dotted key of this table in the file; ``""`` for the top level.
    """

    def __init__(self, data: dict[str, Any], source: str, path: str = "") -> None:
        self.data = data
        self.source = source
        self.path = path
        self._used: set[str] = set()

    # ------------------------------------------------------------------ errors
    def key(self, name: str) -> str:
        """Full dotted key of ``name`` in the file."""
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str | None, problem: str) -> ScenarioError:
        """A ScenarioError ``"<file>: key '<key>': <problem>"`` (``name=None``: the table itself)."""
        where = self.path if name is None else self.key(name)
        return ScenarioError(f"{self.source}: key '{where}': {problem}" if where else f"{self.source}: {problem}")

    @contextlib.contextmanager
    def checking(self, name: str | None = None) -> Iterator[None]:
        """Turn pus6 errors raised inside the block (by the objects being built) into a
        ScenarioError on key ``name`` (or on this table)."""
        try:
            yield
        except ScenarioError:
            raise
        except Pus6Error as exc:
            raise self.error(name, str(exc)) from None

    # ------------------------------------------------------------------ access
    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default: Any = REQUIRED) -> Any:
        """The value of ``name`` unchecked (``default`` if absent; error if required)."""
        self._used.add(name)
        if name in self.data:
            return self.data[name]
        if default is REQUIRED:
            raise self.error(name, "missing required key")
        return default

    def number(self, name: str, default: Any = REQUIRED, *, positive: bool = False) -> float:
        """A finite number (TOML integer or float); ``positive`` requires > 0."""
        if self._absent(name, default):
            return default
        value = self.raw(name)
        if not _is_number(value):
            raise self.error(name, f"expected a number, got {_type_name(value)} {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(name, f"expected a finite number, got {value}")
        if positive and value <= 0:
            raise self.error(name, f"expected a number > 0, got {value:g}")
        return value

    def string(self, name: str, default: Any = REQUIRED, *, choices: Sequence[str] | None = None) -> str:
        """A string, optionally one of ``choices``."""
        if self._absent(name, default):
            return default
        value = self.raw(name)
        if not isinstance(value, str):
            raise self.error(name, f"expected a string, got {_type_name(value)} {value!r}")
        if choices is not None and value not in choices:
            raise self.error(name, f"unknown kind {value!r}; expected one of {', '.join(choices)}")
        return value

    def boolean(self, name: str, default: Any = REQUIRED) -> bool:
        if self._absent(name, default):
            return default
        value = self.raw(name)
        if not isinstance(value, bool):
            raise self.error(name, f"expected true or false, got {_type_name(value)} {value!r}")
        return value

    def array(self, name: str, shape: tuple[int, ...], default: Any = REQUIRED) -> np.ndarray:
        """A numeric array of the given shape (a nested TOML array); ``-1`` in ``shape`` means
        any length (at least 1) along that axis."""
        if self._absent(name, default):
            return default
        value = self.raw(name)
        arr = self._numeric(name, value, len(shape))
        if len(arr.shape) != len(shape) or any(n != want and want != -1 for n, want in zip(arr.shape, shape)):
            raise self.error(name, f"expected {_describe_shape(shape)}, got {_describe_shape(arr.shape)}")
        if 0 in arr.shape:
            raise self.error(name, "expected at least one value, got an empty array")
        if not np.isfinite(arr).all():
            raise self.error(name, f"contains NaN or inf: {value!r}")
        return arr

    def vector(self, name: str, length: int = 6, default: Any = REQUIRED) -> np.ndarray:
        """An array of ``length`` numbers."""
        return self.array(name, (length,), default)

    def gain(self, name: str) -> float | np.ndarray:
        """A number or an array of 6 numbers (a controller gain or limit)."""
        value = self.raw(name)
        return self.number(name) if not isinstance(value, list) else self.vector(name)

    def table(self, name: str, default: Any = REQUIRED) -> ConfigTable:
        """The sub-table ``name`` (an empty one if absent and ``default`` is ``{}``)."""
        value = self.raw(name, default)
        if not isinstance(value, dict):
            raise self.error(name, f"expected a table, got {_type_name(value)} {value!r}")
        return ConfigTable(value, self.source, self.key(name))

    def optional_table(self, name: str) -> ConfigTable | None:
        """The sub-table ``name``, or None if absent (a section whose absence means "none", not
        an empty table); known either way, so an unknown-key message names it."""
        if not self.has(name):
            self.allow(name)
            return None
        return self.table(name)

    def tables(self, name: str) -> list[ConfigTable]:
        """A table or an array of tables (``[name]`` or ``[[name]]``) as a list; empty if absent."""
        value = self.raw(name, [])
        if isinstance(value, dict):
            return [ConfigTable(value, self.source, self.key(name))]
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(name, f"expected a table or an array of tables, got {_type_name(value)} {value!r}")
        return [ConfigTable(v, self.source, f"{self.key(name)}[{k + 1}]") for k, v in enumerate(value)]

    def allow(self, *names: str) -> None:
        """Mark ``names`` as known keys without reading them (read elsewhere, or optional)."""
        self._used.update(names)

    def finish(self) -> None:
        """Raise for the first key no accessor asked for (a typo or an unsupported option)."""
        unknown = [name for name in self.data if name not in self._used]
        if unknown:
            known = ", ".join(sorted(self._used)) or "none"
            raise self.error(unknown[0], f"unknown key; expected one of: {known}")

    # ------------------------------------------------------------------ helpers
    def _absent(self, name: str, default: Any) -> bool:
        """True (and ``name`` marked as known) if ``name`` is missing and may be."""
        if name in self.data or default is REQUIRED:
            return False
        self._used.add(name)
        return True

    def _numeric(self, name: str, value: Any, depth: int) -> np.ndarray:
        """Check that ``value`` is a nested list of numbers ``depth`` deep and convert it."""

        def check(v: Any, level: int) -> None:
            if level == 0:
                if not _is_number(v):
                    raise self.error(name, f"expected numbers, found {_type_name(v)} {v!r}")
                return
            if not isinstance(v, list):
                raise self.error(name, f"expected an array, found {_type_name(v)} {v!r}")
            for item in v:
                check(item, level - 1)

        check(value, depth)
        try:
            return np.array(value, dtype=float)
        except ValueError:  # ragged nesting
            raise self.error(name, f"rows of different lengths: {value!r}") from None


def _describe_shape(shape: tuple[int, ...]) -> str:
    if len(shape) == 1:
        return "an array of numbers" if shape[0] == -1 else f"an array of {shape[0]} numbers"
    return "an array of shape (" + ", ".join("N" if n == -1 else str(n) for n in shape) + ")"


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def dumps(document: dict[str, Any]) -> str:
    """Compact TOML text of a document of tables, arrays of tables, strings, booleans,
    numbers and (nested) arrays of them; arrays stay on one line. ``tomllib.loads`` of the
    result gives ``document`` back."""
    lines: list[str] = []
    _emit_table(document, [], lines)
    return "\n".join(lines).lstrip("\n") + "\n"


def _emit_table(table: dict[str, Any], path: list[str], lines: list[str]) -> None:
    def is_table(v: Any) -> bool:
        return isinstance(v, dict)

    def is_table_array(v: Any) -> bool:
        return isinstance(v, list) and bool(v) and all(isinstance(item, dict) for item in v)

    for key, value in table.items():
        if not (is_table(value) or is_table_array(value)):
            lines.append(f"{_key(key)} = {_value(value)}")
    for key, value in table.items():
        if is_table(value):
            lines += ["", f"[{'.'.join(_key(k) for k in [*path, key])}]"]
            _emit_table(value, [*path, key], lines)
        elif is_table_array(value):
            for item in value:
                lines += ["", f"[[{'.'.join(_key(k) for k in [*path, key])}]]"]
                _emit_table(item, [*path, key], lines)


def _key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else json.dumps(key)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return (
            repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else ("inf" if value > 0 else "-inf"))
        )
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {type(value).__name__} {value!r} as TOML")
