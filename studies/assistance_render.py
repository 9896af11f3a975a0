"""The generated blocks of docs/assistance.md, from the assistance study's data (studies/assistance_study.py).

:func:`blocks` writes each block's text from ``docs/assistance-study.json``; the output depends on the data
only, so rendering the saved data again gives the page unchanged (``tests/test_assistance_study.py``).
"""

from __future__ import annotations

from typing import Any

from page_study import banner, table

DATA_FILE = "assistance-study.json"
PAGE = "assistance.md"
#: Names of the generated blocks, in page order.
BLOCKS = ("modes", "targets")
#: Strides after an event within which a target must be met.
AAN_STRIDES, BAND_STRIDES, SYNC_STRIDES = 10, 10, 3


def run_of(data: dict[str, Any], scenario: str, mode: str, variant: str = "") -> dict[str, Any]:
    """The record of one run."""
    (run,) = [r for r in data["runs"] if (r["scenario"], r["mode"], r["variant"]) == (scenario, mode, variant)]
    return run


def _number(value: float | None, digits: str = ".2f") -> str:
    return "—" if value is None else format(value, digits)


def modes_block(data: dict[str, Any]) -> list[str]:
    """Every run's interaction metrics, one row each."""
    rows = []
    for r in data["runs"]:
        trip = "none" if r["supervisor_reason"] is None else f"{r['supervisor_reason']} at {r['supervisor_time_s']:.3f} s"
        label = f"{r['scenario']}, {r['mode']}" + (f" ({r['variant']})" if r["variant"] else "")
        rows.append([label, f"{r['duration_s']:g} s", _number(r.get("interaction_force_rms_N")), _number(r.get("interaction_force_peak_N")),
                     _number(r.get("interaction_moment_rms_Nm"), ".3f"), _number(r.get("child_deviation_max_mm")),
                     _number(r.get("child_deviation_max_deg")), _number(r.get("band_fraction")),
                     _number(r.get("assistance_ratio"), ".3f"), _number(r.get("phase_error_max_pct"), ".1f"), trip])
    header = ["run", "length", "force RMS (N)", "force peak (N)", "moment RMS (N m)", "child moved (mm)", "child moved (°)",
              "in band", "assistance ratio", "phase error max (%)", "supervisor trip"]
    return [banner("assistance", DATA_FILE, data["meta"]), "", *table(header, rows)]


def _ratio_fall(run: dict[str, Any]) -> tuple[float | None, str]:
    """The assistance ratio's fall (fraction) from the last stride before the strength change to the
    :data:`AAN_STRIDES`-th after, and the two values."""
    change = run["strength_time_s"]
    if change is None:
        return None, "no strength change"
    before = [s for s in run["strides"] if s["start_s"] + 1.0 < change]
    after = [s for s in run["strides"] if s["start_s"] >= change]
    if not before or len(after) < AAN_STRIDES or not before[-1]["ratio"]:
        return None, "run too short"
    first, last = before[-1]["ratio"], after[AAN_STRIDES - 1]["ratio"]
    return 1 - last / first, f"{first:.3f} → {last:.3f}"


def _sync_error(run: dict[str, Any], change: float) -> float | None:
    """Largest phase error (%) from :data:`SYNC_STRIDES` strides after the cadence change to the end."""
    after = [s for s in run["strides"] if s["start_s"] >= change]
    late = after[SYNC_STRIDES:]
    return max(s["phase_error_max_pct"] for s in late) if late else None


def _verdict(ok: bool | None) -> str:
    return "—" if ok is None else ("PASS" if ok else "**MISS**")


def targets_block(data: dict[str, Any], speedup_change: float = 15.0) -> list[str]:
    """The issue's targets with the measured values and PASS/MISS."""
    t = run_of(data, "gait-td-7y-transparent", "transparent")
    a = run_of(data, "gait-cp-7y-aan", "assist-as-needed")
    s = run_of(data, "gait-td-7y-speedup", "position")
    stiff = run_of(data, "gait-td-7y-transparent", "position", "harness x10")
    fall, fall_text = _ratio_fall(a)
    sync = _sync_error(s, speedup_change)
    entry = a.get("band_entry_stride")
    nominal = [r for r in (t, a, s) if r["supervisor_reason"] is not None]
    rows = [
        ["transparent: force RMS ≤ 3 N", _number(t["interaction_force_rms_N"]), _verdict(t["interaction_force_rms_N"] <= 3)],
        ["transparent: force peak ≤ 10 N", _number(t["interaction_force_peak_N"]),
         _verdict(t["interaction_force_peak_N"] <= 10)],
        ["transparent: moment RMS ≤ 0.3 N m", _number(t["interaction_moment_rms_Nm"], ".3f"),
         _verdict(t["interaction_moment_rms_Nm"] <= 0.3)],
        ["transparent: pelvis within 2 mm and 1° of the child alone",
         f"{t['child_deviation_max_mm']:.2f} mm, {t['child_deviation_max_deg']:.2f}°",
         _verdict(t["child_deviation_max_mm"] <= 2 and t["child_deviation_max_deg"] <= 1)],
        [f"assist-as-needed: in the ±1 SD band from stride ≤ {BAND_STRIDES} on", "never" if entry is None else str(entry),
         _verdict(entry is not None and entry <= BAND_STRIDES)],
        [f"assist-as-needed: ratio falls ≥ 50 % within {AAN_STRIDES} strides of full strength",
         fall_text if fall is None else f"{100 * fall:.0f} % ({fall_text})", _verdict(None if fall is None else fall >= 0.5)],
        [f"synchronisation: phase error ≤ 3 % from {SYNC_STRIDES} strides after the change",
         _number(sync, ".2f") + " %", _verdict(None if sync is None else sync <= 3)],
        ["no supervisor trip in the three nominal runs", ", ".join(r["scenario"] for r in nominal) or "none",
         _verdict(not nominal)],
        ["10 x stiffer harness in position mode trips the interaction limit",
         f"{stiff['supervisor_reason']} at {stiff['supervisor_time_s']:.3f} s" if stiff["supervisor_reason"] else "none",
         _verdict(stiff["supervisor_reason"] == "interaction")],
    ]
    return table(["target", "measured", "verdict"], rows)


def blocks(data: dict[str, Any]) -> dict[str, str]:
    """The text of every block of :data:`BLOCKS`."""
    return {"modes": "\n".join(modes_block(data)), "targets": "\n".join(targets_block(data))}
