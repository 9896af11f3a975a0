"""Which sweep a folder holds: the sweep file's copy and its record, checked before a resume.

A sweep's folder keeps the sweep file as given (``sweep.toml``, :data:`SWEEP_COPY`) and its
record (``sweep.json``, :data:`RECORD`), written when the folder's sweep starts: the SHA-256
of the file's text and the sweep in a canonical form (:func:`canonical`: base scenario,
overrides, every axis, plots, and the engine that runs the points, in-process or through
which FMUs). :func:`check_resume` compares a sweep file with the folder's before anything in
the folder is touched and refuses another sweep, listing what differs
(``axis[1].values: [0.0, 0.1] in the folder, [0.0, 0.2] now``): rows of two sweeps never mix
in one table. A file that differs only in comments, layout or name (the same canonical
form) resumes the folder's sweep. A folder written before records existed is compared by the text
of its ``sweep.toml``.
"""

from __future__ import annotations

import datetime
import hashlib
import json
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..results.folders import replace_atomically
from .journal import JOURNAL
from .spec import SweepSpec

__all__ = ["RECORD", "SWEEP_COPY", "canonical", "check_resume", "differences", "open_sweep_folder", "write_record"]

#: The copy of the sweep file in the output folder.
SWEEP_COPY = "sweep.toml"
#: The record of the folder's sweep (JSON).
RECORD = "sweep.json"
#: The fields of an axis that give its values, by kind (:class:`pus6.sweeps.spec.AxisSpec`).
_AXIS_FIELDS = {"values": ("values",), "linspace": ("linspace",),
                "random": ("distribution", "parameters", "samples", "seed")}
#: Differences a refusal lists at most.
_SHOWN = 3


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def canonical(spec: SweepSpec, engine: str) -> dict[str, Any]:
    """The sweep run by ``engine`` (:attr:`pus6.sweeps.runner.Engine.name`) as plain JSON data:
    what decides its points and its table, not how the file is written nor its name (which
    only names a default folder and titles the figures)."""
    axes = [{"key": axis.key, "kind": axis.kind, **{name: getattr(axis, name) for name in _AXIS_FIELDS[axis.kind]},
             "zip": axis.zip} for axis in spec.axes]
    data = {"scenario": spec.scenario, "overrides": spec.overrides, "axis": axes, "stability": spec.stability,
            "engine": engine}
    return json.loads(json.dumps(data))  # tuples as lists, as read back from the record


def _flat(value: Any, prefix: str) -> dict[str, Any]:
    """Leaves of nested data by dotted path (``axis[1].values``), lists of tables indexed from 1."""
    if isinstance(value, dict):
        return {k: v for key, item in value.items() for k, v in _flat(item, f"{prefix}.{key}" if prefix else key).items()}
    if isinstance(value, list) and value and all(isinstance(item, dict) for item in value):
        return {k: v for n, item in enumerate(value, start=1) for k, v in _flat(item, f"{prefix}[{n}]").items()}
    return {prefix: value}


def differences(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """``"<key>: <old> in the folder, <new> now"`` for each leaf of two canonical forms that differs."""
    before, after = _flat(old, ""), _flat(new, "")
    missing = object()
    found = []
    for key in dict.fromkeys([*before, *after]):
        was, now = before.get(key, missing), after.get(key, missing)
        if was != now:
            shown = ("absent" if v is missing else json.dumps(v) for v in (was, now))
            found.append("{}: {} in the folder, {} now".format(key, *shown))
    return found


def write_record(folder: Path, spec: SweepSpec, engine: str) -> None:
    """Write ``sweep.toml`` (the file as given) and ``sweep.json`` (its record, with ``engine``) into ``folder``."""
    record = {"sweep_file": spec.source, "sha256": _sha256(spec.text), "sweep": canonical(spec, engine),
              "created": datetime.datetime.now().astimezone().isoformat(timespec="seconds")}
    replace_atomically(folder / SWEEP_COPY, lambda path: path.write_text(spec.text))
    replace_atomically(folder / RECORD, lambda path: path.write_text(json.dumps(record, indent=1) + "\n"))


def _recorded(folder: Path) -> tuple[str, dict[str, Any] | None] | None:
    """The folder's sweep: (SHA-256 of its file, canonical form or None), None if it records none."""
    record, copy = folder / RECORD, folder / SWEEP_COPY
    if record.is_file():
        try:
            data = json.loads(record.read_text())
            return str(data["sha256"]), data["sweep"]
        except (ValueError, KeyError, TypeError, UnicodeDecodeError):
            raise InputError(f"{record} is not a sweep record (damaged?); resume is refused: nothing tells "
                             "which sweep the folder holds") from None
    if copy.is_file():
        return _sha256(copy.read_text(errors="replace")), None
    return None


def check_resume(folder: Path, spec: SweepSpec, engine: str, remedy: str = "") -> bool:
    """Check that ``folder`` holds the sweep of ``spec`` run by ``engine`` (module docstring);
    touches nothing. ``remedy``: what a refusal advises (default: the folder's sweep file or
    another ``--out``).

    Returns
    -------
    bool
        Whether the folder records a sweep (False: a new folder; write its record).

    Raises
    ------
    InputError
        If the folder's sweep is another one: the file hashes and the keys that differ.
    """
    recorded = _recorded(folder)
    if recorded is None:
        return False
    digest, sweep = recorded
    new = _sha256(spec.text)
    changed = [] if sweep is None else differences(sweep, canonical(spec, engine))
    if sweep is None and digest == new or sweep is not None and not changed:
        return True  # the same file, or only its comments or layout differ
    listed = "; ".join(changed[:_SHOWN]) + (f"; and {len(changed) - _SHOWN} more" if len(changed) > _SHOWN else "")
    raise InputError(
        f"--resume: {folder} holds another sweep: {spec.source} has SHA-256 {new[:16]}, the folder's "
        f"{SWEEP_COPY} {digest[:16]}" + (f" ({listed})" if listed else "")
        + "; " + (remedy or f"resume with the folder's own sweep file ({folder / SWEEP_COPY}), or give another --out")
    )


def open_sweep_folder(folder: Path, spec: SweepSpec, resume: bool, engine: str = "in-process",
                      remedy: str = "") -> None:
    """Make ``folder`` the folder of ``spec`` run by ``engine`` before its sweep runs: with
    ``resume`` check it (:func:`check_resume`, with ``remedy``), and write the record unless the
    folder has one.

    Raises
    ------
    InputError
        From :func:`check_resume`, or without ``resume`` if the folder already holds a journal.
    """
    if resume and check_resume(folder, spec, engine, remedy):
        return
    if not resume and (folder / JOURNAL).exists():
        raise InputError(f"{folder} already holds a sweep ({JOURNAL}); pass --resume to continue it")
    write_record(folder, spec, engine)
