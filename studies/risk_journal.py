"""The risk study's journal of sessions (``build/risk-study/sessions.jsonl``) and what ``--resume`` takes from it.

The journal is a :class:`pus6.sweeps.journal.Journal`: its first line is the study's
*fingerprint* (``{"fingerprint": {...}}``, :func:`fingerprint`), every further line one
finished session's record (:func:`risk_session.run_session`), keyed by its identity in the
study, the hazard and the point's number in its sweep (``"delay/17"``, :attr:`SessionTask.key`):
a hazard that draws the same point more than once (the computation delay takes the values 1-10)
has a session, and a line, for each draw.

:func:`open_journal` without ``resume`` starts the journal afresh (the old one is deleted); with
``resume`` it refuses a journal whose fingerprint is not the study's now (:class:`ResumeRefused`,
naming every field that differs: another sweep file, other seeds, another ``--sessions``
or duration, other pus6 sources or data, another session code, other numpy or numba versions),
and gives back the sessions journalled, so that only the others run. A line that is not a whole
session of the study (a last line cut short by a kill, a damaged line, a session that raised) is
reported and its session runs again.
"""

from __future__ import annotations

import hashlib
import json
import platform
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numba
import numpy as np
from risk_session import SessionTask

import pus6
from pus6._jit import source_digest
from pus6.sweeps.journal import Journal
from pus6.sweeps.spec import SweepSpec

__all__ = ["FINGERPRINT", "RECORD_FIELDS", "ResumeRefused", "fingerprint", "open_journal"]

#: The key of the journal's first line.
FINGERPRINT = "fingerprint"
#: The fields of a session's record (:func:`risk_session.run_session`) that a journal line must have.
RECORD_FIELDS = ("key", "hazard", "index", "values", "gait", "harm", "tripped", "trip_reason", "trip_time",
                 "trip_message", "counterfactual", "simulated_s", "wall_time_s")
#: The data files of the package that results depend on besides its sources (built-in scenarios, gait tables).
_DATA_SUFFIXES = (".toml", ".csv")
_SESSION_CODE = Path(__file__).resolve().parent / "risk_session.py"


class ResumeRefused(Exception):
    """``--resume`` on a journal that is not the study's now (the message says what differs)."""


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _data_digest() -> str:
    """16 hex digits of SHA-256 over the package's data files (:data:`_DATA_SUFFIXES`), by relative path."""
    root = Path(pus6.__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.suffix in _DATA_SUFFIXES and p.is_file()):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def fingerprint(specs: Mapping[str, SweepSpec], tasks: Sequence[SessionTask], sessions: int,
                duration_s: float) -> dict[str, Any]:
    """What decides the study's sessions and their records, field by field (plain JSON data).

    Parameters
    ----------
    specs : mapping of str to SweepSpec
        The hazards' sweeps as the study runs them (:func:`risk_study.hazard_specs`).
    tasks : sequence of SessionTask
        The study's sessions (:func:`risk_study.plan`).
    sessions : int
        The sessions asked (``--sessions``).
    duration_s : float
        A session's duration (s).

    Returns
    -------
    dict
        ``sessions``, ``duration_s``; per hazard ``<name>.toml`` (16 hex digits of SHA-256 of the
        sweep file's text) and ``<name> seeds`` (its random axes' seeds); ``scenarios`` (of every
        session's key and resolved scenario, :func:`pus6.sweeps.points.point_hash`); ``pus6 sources``
        (:func:`pus6._jit.source_digest`), ``pus6 data`` (the package's scenarios and tables),
        ``session code`` (``risk_session.py``, which classifies), ``numpy``, ``numba`` and ``python``.
    """
    fields: dict[str, Any] = {"sessions": sessions, "duration_s": duration_s}
    for name, spec in specs.items():
        fields[f"{name}.toml"] = _digest(spec.text.encode())
        fields[f"{name} seeds"] = [axis.seed for axis in spec.axes if axis.kind == "random"]
    fields["scenarios"] = _digest("\n".join(f"{task.key} {task.point_hash}" for task in tasks).encode())
    fields["pus6 sources"] = source_digest()
    fields["pus6 data"] = _data_digest()
    fields["session code"] = _digest(_SESSION_CODE.read_bytes())
    fields.update(numpy=np.__version__, numba=numba.__version__, python=platform.python_version())
    return fields


def _differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """``"<field>: <old> in the journal, <new> now"`` for each field of two fingerprints that differs."""
    def shown(fields: Mapping[str, Any], name: str) -> str:
        return json.dumps(fields[name]) if name in fields else "absent"

    return [f"{name}: {shown(old, name)} in the journal, {shown(new, name)} now"
            for name in dict.fromkeys([*old, *new]) if shown(old, name) != shown(new, name)]


def _refusal(path: Path, why: str) -> ResumeRefused:
    return ResumeRefused(f"--resume: {path} {why}; run without --resume to start afresh (the journal is "
                         "replaced), or give another --cache")


def _problem(row: dict[str, Any], planned: Mapping[str, int]) -> str | None:
    """Why a journal line is not a session of the study (None: it is one, or the fingerprint)."""
    if FINGERPRINT in row:
        return None
    if row.get("key") not in planned:
        return f"{row.get('key')!r} is not a session of this study"
    absent = [name for name in RECORD_FIELDS if name not in row] if "error" not in row else []
    return f"a session without {', '.join(absent)}" if absent else None


def open_journal(path: Path, fields: dict[str, Any], tasks: Sequence[SessionTask], resume: bool,
                 log: Callable[[str], None]) -> tuple[Journal, list[dict[str, Any]]]:
    """The study's journal, ready for appending, and with ``resume`` its sessions (module docstring).

    Parameters
    ----------
    path : pathlib.Path
        The journal file.
    fields : dict
        The study's :func:`fingerprint`.
    tasks : sequence of SessionTask
        The study's sessions, in the order of the report.
    resume : bool
        Keep the journal's sessions (else start afresh).
    log : callable
        Prints a warning per line that is not a session.

    Returns
    -------
    journal : Journal
    earlier : list of dict
        The journal's session records (the last one per key; none of a session that raised), in
        the order of ``tasks``.

    Raises
    ------
    ResumeRefused
        With ``resume``, if the journal's first line is not a fingerprint or not ``fields``.
    """
    journal = Journal(path)
    planned = {task.key: number for number, task in enumerate(tasks)}
    rows, bad = journal.read(lambda row: _problem(row, planned)) if resume else ([], [])
    if rows and not isinstance(rows[0].get(FINGERPRINT), dict):
        raise _refusal(path, "has no fingerprint on its first line (a journal of an older risk study?): "
                             "nothing tells which study its sessions belong to")
    if rows and rows[0][FINGERPRINT] != fields:
        raise _refusal(path, "holds another study: " + "; ".join(_differences(rows[0][FINGERPRINT], fields)))
    for line in bad:
        log(f"risk study: warning: {path} line {line.number}: {line.reason} (its session runs again)")
    if not rows:  # no journal, or nothing of one: start it
        path.unlink(missing_ok=True)
        journal = Journal(path)
        journal.append({FINGERPRINT: fields})
    latest = {row["key"]: row for row in rows[1:] if FINGERPRINT not in row}
    earlier = sorted((row for row in latest.values() if "error" not in row), key=lambda row: planned[row["key"]])
    return journal, earlier
