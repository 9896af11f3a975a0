"""Assistance study: the measured tables of docs/assistance.md (position, transparent, assist-as-needed).

Run with ``./run study assistance`` (or ``python studies/assistance_study.py``). It simulates, with the
production code only (:mod:`pus6.scenario`, ``Scenario.run``, :mod:`pus6.results.interaction_metrics`):

* each of the three child-in-the-loop built-ins (:data:`SCENARIOS`) in each mode of
  :data:`pus6.interaction.ASSISTANCE_MODES` (its own mode included);
* ``gait-td-7y-transparent`` in transparent mode with the sensorless force (``force_source = "estimate"``);
* ``gait-td-7y-transparent`` in position mode with the harness 10 times stiffer (the interaction-force limit);

and writes ``docs/assistance-study.json`` (every run's metrics, per-stride series and the provenance), then
renders the generated blocks of ``docs/assistance.md`` from it (:mod:`assistance_render`). ``--render-only``
re-renders from the JSON; ``--duration`` shortens every run (a smoke test: write it elsewhere with ``--out``).
"""

from __future__ import annotations

import copy
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from assistance_render import BLOCKS, DATA_FILE, PAGE, blocks
from page_study import PageStudy, main, simulate_each

from pus6.interaction import ASSISTANCE_MODES
from pus6.results.interaction_metrics import (
    ASSIST_INDEX,
    assistance_ratio,
    in_band,
    interaction_metrics,
    phase_error,
    stride_index,
)
from pus6.results.metrics import compute_metrics
from pus6.scenario import Scenario, load_scenario

#: The built-ins of the study and the mode each is made for.
SCENARIOS = {"gait-td-7y-transparent": "transparent", "gait-cp-7y-aan": "assist-as-needed",
             "gait-td-7y-speedup": "position"}
#: The variants beyond the modes: (scenario, mode, variant name, changes to the scenario's tables).
VARIANTS = (
    ("gait-td-7y-transparent", "transparent", "sensorless", {"assistance": {"force_source": "estimate"}}),
    ("gait-td-7y-transparent", "position", "harness x10", {"harness": "x10"}),
)


def scenario(name: str, mode: str, changes: dict[str, Any], duration: float | None) -> Scenario:
    """The built-in ``name`` in ``mode`` with ``changes`` (``{"harness": "x10"}`` scales the harness)."""
    base = load_scenario(name)
    data = copy.deepcopy(base.data)
    data["assistance"] = {**data.get("assistance", {}), "mode": mode, **changes.get("assistance", {})}
    if changes.get("harness") == "x10":
        data["harness"] = {key: [10 * v for v in values] for key, values in data["harness"].items()}
    run = Scenario(data, base.source, base.base_dir, base.text)
    return run if duration is None else run.with_overrides(duration=duration)


def strides(run: Scenario, result) -> list[dict[str, Any]]:
    """Per complete stride of the child: start time (s), assistance ratio, share of samples in the band,
    largest phase error (% of the cycle), mean gain."""
    s = result.signals
    assist, index = s["assist"], stride_index(s["assist"])
    inside = in_band(s["y"], assist, run.child.gait.speed)
    error = np.abs(phase_error(assist)) * 100
    out = []
    for stride in np.unique(index)[:-1]:
        rows = index == stride
        out.append({"stride": int(stride) + 1, "start_s": float(result.time[rows][0]),
                    "ratio": assistance_ratio(assist[rows]),
                    "band_share": float(inside[rows].mean()), "phase_error_max_pct": float(error[rows].max()),
                    "gain": float(assist[rows, ASSIST_INDEX["gain"]].mean())})
    return out


def simulate(name: str, mode: str, variant: str, changes: dict[str, Any], duration: float | None) -> dict[str, Any]:
    """One run: its settings, metrics, per-stride series and wall time (s)."""
    run = scenario(name, mode, changes, duration)
    start = time.perf_counter()
    result = run.run()
    wall = time.perf_counter() - start
    metrics = compute_metrics(result)
    event = result.supervisor_event
    return {
        "scenario": name, "mode": mode, "variant": variant, "changes": changes, "duration_s": run.duration,
        "wall_time_s": wall, "stable": metrics["stable"], "failure": metrics["failure"],
        "supervisor_reason": None if event is None else event.reason,
        "supervisor_time_s": None if event is None else event.time,
        "max_abs_error_per_axis": metrics["max_abs_error_per_axis"],
        **interaction_metrics(result, run.child),
        "strides": strides(run, result),
        "strength_time_s": run.child.child.strength_time if run.child.child.strength_after is not None else None,
    }


def plan(duration: float | None) -> list[tuple]:
    """The arguments of :func:`simulate` for every run."""
    runs = [(name, mode, "", {}, duration) for name in SCENARIOS for mode in ASSISTANCE_MODES]
    return runs + [(*variant, duration) for variant in VARIANTS]


def measure(duration: float | None, log: Callable[[str], None]) -> dict[str, Any]:
    """Simulate every run of :func:`plan`."""
    return {"runs": simulate_each(plan(duration), simulate, log)}


STUDY = PageStudy(
    name="assistance",
    page=PAGE,
    data_file=DATA_FILE,
    blocks=BLOCKS,
    measure=measure,
    render=blocks,
    description="Assistance study of pus6: the three child-in-the-loop built-ins in position, transparent and "
    "assist-as-needed mode, the sensorless force and a 10 x stiffer harness (about 15 minutes).",
    duration_help="each scenario's own (30 or 60 s)",
)

if __name__ == "__main__":
    sys.exit(main(STUDY))
