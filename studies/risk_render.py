"""The risk study's numbers: outcome counts with confidence intervals, and the blocks of docs/risk.md.

:func:`summarise` counts the outcomes (:data:`risk_session.OUTCOMES`) of the session records
per hazard and over all of them, each with its 95 % Clopper-Pearson interval
(:func:`proportion_ci`); :func:`render` writes the generated blocks of ``docs/risk.md`` from the
study's saved data alone (``--render-only``).
"""

from __future__ import annotations

import collections
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from page_study import banner, table
from risk_session import OUTCOMES, outcomes

__all__ = ["BLOCKS", "CONFIDENCE", "proportion_ci", "render", "summarise"]

#: The generated blocks of docs/risk.md, in page order.
BLOCKS = ("run", "outcomes", "trips", "baseline", "worst")
#: Confidence level of the intervals.
CONFIDENCE = 0.95
#: The outcomes' column titles.
_TITLES = {
    "excursion": "excursion beyond the box",
    "harmful": "harmful",
    "tripped": "tripped",
    "missed_trip": "missed trip",
    "unnecessary_trip": "unnecessary trip",
}


def proportion_ci(successes: int, trials: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The exact (Clopper-Pearson) interval of a binomial proportion, ``successes`` of ``trials``
    (``scipy.stats.binomtest(...).proportion_ci(method="exact")``); ``(0, 1)`` for no trials."""
    if not 0 <= successes <= trials:
        raise ValueError(f"successes must be between 0 and trials = {trials}, got {successes}")
    if trials == 0:
        return 0.0, 1.0
    from scipy.stats import binomtest  # scipy: the interval only

    interval = binomtest(successes, trials).proportion_ci(confidence_level=confidence, method="exact")
    return float(interval.low), float(interval.high)


def _counts(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    flags = [outcomes(record) for record in records]
    counts = {name: sum(flag[name] for flag in flags) for name in OUTCOMES}
    return {
        "sessions": len(records),
        "counts": counts,
        "ci": {name: list(proportion_ci(counts[name], len(records))) for name in OUTCOMES},
        "trip_reasons": dict(collections.Counter(r["trip_reason"] for r in records if r["tripped"])),
    }


def summarise(records: Iterable[Mapping[str, Any]], hazards: Sequence[str]) -> dict[str, Any]:
    """Counts, 95 % intervals and trip reasons per hazard (in ``hazards`` order), per gait scenario
    and over every session (``"all"``) of the session ``records`` (:func:`risk_session.run_session`)."""
    records = list(records)
    by_hazard = {name: _counts([r for r in records if r["hazard"] == name]) for name in hazards}
    gaits = sorted({r["gait"] for r in records})
    by_gait = {name: _counts([r for r in records if r["gait"] == name]) for name in gaits}
    return {"hazards": by_hazard, "gaits": by_gait, "all": _counts(records)}


def _cell(summary: Mapping[str, Any], name: str) -> str:
    n, k = summary["sessions"], summary["counts"][name]
    low, high = summary["ci"][name]
    return f"{k} ({100 * k / n:.1f} %; {100 * low:.1f}–{100 * high:.1f} %)" if n else "–"


def _outcome_table(groups: Mapping[str, Mapping[str, Any]], total: Mapping[str, Any], first: str) -> list[str]:
    names = [name for name in OUTCOMES if name != "tripped"]
    header = [first, "sessions", *(_TITLES[name] for name in names)]
    rows = [[label, str(s["sessions"]), *(_cell(s, name) for name in names)] for label, s in groups.items()]
    rows.append(["**all**", str(total["sessions"]), *(_cell(total, name) for name in names)])
    return table(header, rows)


def _run_block(data: Mapping[str, Any]) -> str:
    meta, settings, timing = data["meta"], data["settings"], data["timing"]
    shown = {**meta, "command": settings["command"]}
    target_rate = settings["target_sessions"] / settings["target_seconds"]
    verdict = "PASS" if (timing["sessions"] >= settings["target_sessions"]
                         and timing["wall_s"] <= settings["target_seconds"]) else "MISS"
    projected = settings["target_sessions"] / timing["sessions_per_s"] / 60 if timing["sessions_per_s"] else float("inf")
    lines = [
        banner("risk", "risk-study.json", shown),
        "",
        (f"- **This run**: {timing['sessions']} sessions of {settings['duration_s']:g} s "
        f"({timing['errors']} could not run) on {settings['workers']} dask worker processes, "
        f"{timing['counterfactuals']} counterfactual runs (the tripped sessions without the supervisor); "
        f"Monte Carlo wall time {timing['wall_s'] / 60:.1f} min: **{timing['sessions_per_s']:.2f} sessions/s**, "
        f"{timing['realtime_factor']:.1f}× real time in all ({timing['realtime_factor'] / settings['workers']:.1f}× "
        f"per worker; simulated {timing['simulated_s'] / 60:.1f} min, counterfactuals included); "
        f"{timing['session_wall_s'] / max(timing['sessions'], 1):.2f} s of worker time per session"
        + (f"; {timing['resumed']} more sessions came from the journal of an earlier, interrupted run (--resume), "
           "not in these figures." if timing.get("resumed") else ".")),
        (f"- **Target** (issue 21): ≥ {settings['target_sessions']:,} sessions of 10 s in ≤ "
        f"{settings['target_seconds'] / 60:.0f} min on 2 cores ({target_rate:.2f} sessions/s): **{verdict}**. "
        f"At the measured {timing['sessions_per_s']:.2f} sessions/s the {settings['target_sessions']:,} sessions "
        f"would take {projected:.0f} min; this run is {timing['sessions'] / settings['target_sessions']:.1%} "
        "of the target size" + (", and its intervals are that much wider." if timing["sessions"] < settings["target_sessions"]
                                else ".")),
    ]
    return "\n".join(lines)


def _trips_block(data: Mapping[str, Any]) -> str:
    reasons = list(data["reasons"])
    summary = data["summary"]
    found = {reason for s in summary["hazards"].values() for reason in s["trip_reasons"]}
    reasons += sorted(found - set(reasons))
    rows = [[name, str(s["counts"]["tripped"]), *(str(s["trip_reasons"].get(r, 0)) for r in reasons)]
            for name, s in summary["hazards"].items()]
    total = summary["all"]
    rows.append(["**all**", str(total["counts"]["tripped"]), *(str(total["trip_reasons"].get(r, 0)) for r in reasons)])
    return "\n".join(table(["hazard", "tripped", *reasons], rows))


def _baseline_block(data: Mapping[str, Any]) -> str:
    rows = []
    for record in data["baseline"]:
        found, flags = record["harm"], outcomes(record)
        error = ", ".join(f"{v:.3g}" for v in found["max_error"])
        words = ", ".join(_TITLES[name] for name in OUTCOMES if flags[name]) or "none"
        trip = f"{record['trip_reason']} at {record['trip_time']:.3f} s" if record["tripped"] else "no"
        rows.append([f"`{record['gait']}`", error, f"{found['error_ratio']:.2f}", trip, words])
    return "\n".join(table(["gait scenario", "max error x, y, z (mm), α, β, γ (°)", "error / tracking limit",
                            "trip", "outcomes"], rows))


def _worst_block(data: Mapping[str, Any]) -> str:
    if not data["worst"]:
        return "No harmful session and no trip: no worst case to write."
    rows = []
    for case in data["worst"]:
        rows.append([case["hazard"], f"`{case['file']}`", case["values"], case["outcomes"], case["what"]])
    return "\n".join(table(["hazard", "scenario file", "draw", "outcomes", "what happened"], rows))


def render(data: Mapping[str, Any]) -> dict[str, str]:
    """The text of every block of :data:`BLOCKS` from the study's saved ``data``."""
    summary = data["summary"]
    gaits = {f"`{name}`": s for name, s in summary["gaits"].items()}
    outcome_lines = _outcome_table(summary["hazards"], summary["all"], "hazard")
    outcome_lines += ["", "By gait scenario (every hazard):", "", *_outcome_table(gaits, summary["all"], "gait")]
    return {
        "run": _run_block(data),
        "outcomes": "\n".join(outcome_lines),
        "trips": _trips_block(data),
        "baseline": _baseline_block(data),
        "worst": _worst_block(data),
    }
