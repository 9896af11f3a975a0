"""Dotted keys into a parsed scenario: ``model_error.eps_M``, ``controller.smc.k``, ``disturbance[2].omega``.

A key is a dot-separated path of table names ending in the value's name. A part may carry a
1-based index, ``name[i]``, that picks the ``i``-th element of an array: a table of an array of
tables (``disturbance[2]`` for the second ``[[disturbance]]``) or an element of a vector
(``initial.x[2]``). Missing tables on the way are created (``payload.mass`` on a scenario
without ``[payload]``), so any key the scenario schema accepts can be set; whether the key and
value make sense is checked by the scenario itself when it is read.
"""

from __future__ import annotations

import re
from typing import Any

from ..errors import InputError

__all__ = ["set_key", "check_key"]

_PART = re.compile(r"([A-Za-z0-9_-]+)(?:\[(\d+)\])?")


def _parts(key: str) -> list[tuple[str, int | None]]:
    """``[(name, index or None), ...]`` of a dotted key, or an InputError naming it."""
    if not isinstance(key, str) or not key:
        raise InputError(f"a scenario key must be a non-empty dotted string, got {key!r}")
    parts = []
    for text in key.split("."):
        match = _PART.fullmatch(text)
        if match is None or (match.group(2) is not None and int(match.group(2)) < 1):
            raise InputError(
                f"scenario key {key!r}: part {text!r} is not a name or name[i] with i >= 1 "
                "(letters, digits, '_' and '-'; e.g. model_error.eps_M or disturbance[2].omega)"
            )
        parts.append((match.group(1), None if match.group(2) is None else int(match.group(2))))
    return parts


def check_key(key: str) -> str:
    """``key`` if it is a well-formed dotted key, else an InputError naming it."""
    _parts(key)
    return key


def _element(container: list[Any], index: int, key: str, name: str) -> Any:
    if index > len(container):
        raise InputError(f"scenario key {key!r}: {name} has {len(container)} element(s), no element [{index}]")
    return container[index - 1]


def set_key(data: dict[str, Any], key: str, value: Any) -> None:
    """Set the value at dotted ``key`` in the parsed scenario ``data`` (changed in place).

    Raises
    ------
    InputError
        If ``key`` is malformed, passes through a value that is not a table, or indexes
        beyond an array.
    """
    parts = _parts(key)
    table: Any = data
    for depth, (name, index) in enumerate(parts):
        last = depth == len(parts) - 1
        where = ".".join(n for n, _ in parts[: depth + 1])
        if not isinstance(table, dict):
            raise InputError(f"scenario key {key!r}: {'.'.join(n for n, _ in parts[:depth])} is not a table")
        if index is None:
            if last:
                table[name] = value
            else:
                table = table.setdefault(name, {})
            continue
        container = table.get(name)
        if not isinstance(container, list):
            raise InputError(f"scenario key {key!r}: {where} is not an array, so [{index}] cannot index it")
        if last:
            _element(container, index, key, where)
            container[index - 1] = value
        else:
            table = _element(container, index, key, where)
