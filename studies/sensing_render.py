"""The generated blocks of docs/sensing.md, from the sensing study's data (studies/sensing_study.py).

:func:`blocks` writes each block's text from the data of ``docs/sensing-study.json``;
``studies/page_study.py`` puts them between their markers in the page, leaving the rest of it as
it is. The output depends on the data only (no rendering date), so rendering the saved data again
gives the page unchanged (``tests/test_sensing_study.py``).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

from page_study import banner, table

DATA_FILE = "sensing-study.json"
PAGE = "sensing.md"
#: Names of the generated blocks, in page order.
BLOCKS = ("cutoff", "effect")
AXES = ("px", "py", "pz", "α", "β", "γ")
GAIT_ANGLES = ("α (tilt)", "β (rotation)", "γ (obliquity)")
#: Rows of the measured-effect tables: label and variant (``"sensing part"``: the default run's ``x_meas − x``).
EFFECT_ROWS = (
    ("ideal", "ideal"),
    ("default (1 µm, N = 1, 200 Hz)", "default"),
    ("— its sensing part", "sensing part"),
    ("default + 1 µm noise", "noise"),
    ("1 µm, N = 0", "no-delay"),
)


def _run(data: dict[str, Any], kind: str, case: str, variant: str) -> dict[str, Any]:
    (run,) = [r for r in data["runs"] if (r["table"], r["case"], r["variant"]) == (kind, case, variant)]
    return run


def cutoff_block(data: dict[str, Any]) -> list[str]:
    """The cutoff table (closed-form columns and the gait check's measured ones) and its introduction."""
    rows, quiet = [], []
    for forms in data["closed_forms"]:
        cutoff = forms["cutoff_hz"]
        plain = _run(data, "cutoff", "gait-check", f"{cutoff:g} Hz, noise 0 m")
        noisy = _run(data, "cutoff", "gait-check", f"{cutoff:g} Hz, noise 1e-06 m")
        quiet.append(plain["max_abs_force_N"])
        name = f"**{cutoff:g} Hz**" if cutoff == 200 else f"{cutoff:g} Hz"
        rows.append([name, f"{forms['gain']:.2f}", f"{1e3 * forms['rate_noise_m_s']:.2f} mm/s",
                     f"{forms['rate_lag_1hz_percent']:.2f} %", f"{1e3 * plain['max_abs_error_per_axis'][1]:.2f} mm",
                     f"{noisy['max_abs_force_N']:.1f} N"])
    duration = next(run for run in data["runs"] if run["table"] == "cutoff")["duration_s"]
    return [
        banner("sensing", DATA_FILE, data["meta"]),
        "",
        'A gait check run (`kind = "gait"`, the measured Free-class cycle at 7 years, 10 kg payload known, digital',
        f"ADE-NFTSM at 1 ms, 1-µm counts, one sample of delay, {duration:g} s) against the cutoff: the largest vertical error",
        ("and, with 1 µm of added noise (seed 0), the largest force "
         f"({min(quiet):.1f}–{max(quiet):.1f} N without noise at every cutoff):"),
        "",
        *table(("cutoff", "g", "rate noise from 1-µm counts (rms)", "rate lag at 1 Hz", "max vertical error",
                 "max force, 1 µm noise"), rows),
    ]


def _effect_table(data: dict[str, Any], case: str, angles: Sequence[str], decimals: int) -> list[str]:
    rows = []
    for label, variant in EFFECT_ROWS:
        run = _run(data, "effect", case, "default" if variant == "sensing part" else variant)
        errors = run["max_abs_sensing_error_per_axis"] if variant == "sensing part" else run["max_abs_error_per_axis"]
        force = "" if variant == "sensing part" else f"{run['max_abs_force_N']:.1f} N"
        rows.append([label, *(f"{1e3 * e:.{decimals}f}" for e in errors[:3]),
                     *(f"{1e3 * math.degrees(e):.1f}" for e in errors[3:]), force])
    return table(("sensing", *AXES[:3], *angles, "max force"), rows)


def effect_block(data: dict[str, Any]) -> list[str]:
    """The measured-effect tables of paper-case1 and the gait check, the delay's share and the Newton steps."""
    paper, gait = (_run(data, "effect", case, "default") for case in ("paper-case1", "gait-check"))
    rate, h = gait["max_abs_desired_rate_per_axis"], gait["step_s"]
    newton = [sum(counts) for counts in itertools.zip_longest(*(r["newton_steps"] for r in (paper, gait)), fillvalue=0)]
    return [
        "Largest errors per axis (positions mm, angles mdeg = 0.001°); the sensing part is",
        "`max |x_meas − x|`; the noise is drawn with seed 0.",
        "",
        f"**paper-case1**, {paper['duration_s']:g} s:",
        "",
        *_effect_table(data, "paper-case1", AXES[3:], 3),
        "",
        f"**Gait check** (the measured Free-class cycle at 7 years, 10 kg payload known, {gait['duration_s']:g} s):",
        "",
        *_effect_table(data, "gait-check", GAIT_ANGLES, 4),
        "",
        (f"One sample of delay is `ẋ h` = {1e3 * rate[1] * h:.2f} mm at the pelvis's largest vertical speed "
         f"({rate[1]:.2f} m/s) and {math.degrees(max(rate[3:])) * h:.2f}° at its largest angular rate "
         f"({math.degrees(max(rate[3:])):.0f} °/s) in the gait check. With the default encoders the estimator's "
         f"Newton's method (from the previous pose, at 1 kHz) took at most {len(newton) - 1} steps per sample, "
         f"{len(newton) - 1} in {100 * newton[-1] / sum(newton):.1f} % of the samples."),
        "",
        f"> Measured by `./run study sensing`, with the runs of the cutoff table (git {data['meta']['git']}).",
    ]


def blocks(data: dict[str, Any]) -> dict[str, str]:
    """The text of every generated block (between its markers, without them), by name."""
    return {"cutoff": "\n".join(cutoff_block(data)), "effect": "\n".join(effect_block(data))}
