"""The risk study's sessions with the drives' own stop (``[actuation] safe_stop``) against without it.

Runs the first ``--draws`` draws of the chosen hazards of ``studies/risk/`` (on the three gait
scenarios each, as the risk study plans them, :func:`risk_study.plan`) once per ``safe_stop`` mode and
prints, per hazard and mode, what the true pose did (docs/risk.md, "The drives' own stop"):

* **ended early**: the run stopped before its end (diverged, an end stop, a reading without a pose, a
  slipping brake);
* **excursion**: the true pose beyond the study's box at some sample;
* **tracking harm**: the true pose beyond the supervisor's tracking limit of the reference it tracks
  *before* the trip (after a trip with the drives' own stop no reference is tracked: the drives ramp
  to rest on their own);
* **travel after the trip**: the largest distance (mm, deg) of the true pose from its pose at the
  trip over the rest of the session, over the tripped sessions: how far the stop took the pelvis;
* **held**: the sessions at rest on their brakes at the end.

``python studies/risk_safe_stop.py --draws 20 --hazards stuck jump step`` (one process; about 0.3 s
per session).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

STUDIES = Path(__file__).resolve().parent
sys.path.insert(0, str(STUDIES.parent))
sys.path.insert(0, str(STUDIES))

from risk_session import _UNITS, SessionTask
from risk_study import HAZARDS, hazard_specs, plan

from pus6.hardware.safe_stop import MODES
from pus6.scenario import Scenario
from pus6.sweeps.spec import apply_values


def run(task: SessionTask, mode: str) -> dict:
    """One session with ``[actuation] safe_stop = mode``: what its true pose did (module docstring)."""
    scenario = apply_values(Scenario.from_text(task.scenario_toml), {"actuation.safe_stop": mode})
    limits = scenario.supervisor_limits()
    low, high = np.asarray(limits.pose_min), np.asarray(limits.pose_max)
    result = scenario.run()
    time_s, x, x_d = result.time, result.signals["x"], result.signals["x_d"]
    event = result.supervisor_event
    trip = int(np.searchsorted(time_s, event.time - 1e-12)) if event is not None else time_s.size
    before = np.abs(x[:trip] - x_d[:trip]) > np.asarray(limits.tracking_max)
    travel = np.abs(x[trip:] - x[trip]).max(axis=0) * _UNITS if event is not None and trip < time_s.size else None
    return {
        "ended_early": not result.stable,
        "excursion": bool(((x < low) | (x > high)).any()),
        "tracking_harm": bool(before.any()),
        "tripped": event is not None,
        "travel": travel,
        "held": bool(x.shape[0] > 1 and not result.signals["x_dot"][-1].any() and result.stable),
    }


def summary(rows: list[dict]) -> str:
    """A table row's cells for ``rows`` (one hazard and mode)."""
    n = len(rows)
    count = {key: sum(r[key] for r in rows) for key in ("ended_early", "excursion", "tracking_harm", "tripped", "held")}
    travels = [r["travel"] for r in rows if r["travel"] is not None]
    if travels:
        worst = np.max(travels, axis=0)
        travel = f"{worst[:3].max():.1f} mm, {worst[3:].max():.2f} deg"
    else:
        travel = "-"
    return (f"{n} | {count['tripped']} | {count['ended_early']} | {count['excursion']} | {count['tracking_harm']} | "
            f"{travel} | {count['held']}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=20, help="draws per hazard, each on the 3 gaits (default 20)")
    parser.add_argument("--hazards", nargs="+", default=["stuck", "jump", "step"], choices=HAZARDS,
                        help="hazards (sweep files of studies/risk/; default stuck jump step)")
    parser.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES,
                        help="safe_stop modes to compare (default all)")
    args = parser.parse_args(argv)
    if args.draws < 1:
        parser.error(f"--draws must be at least 1, got {args.draws}")
    specs = {name: spec for name, spec in hazard_specs(args.draws * 21, None).items() if name in args.hazards}
    tasks = plan(specs)
    print("| hazard | safe_stop | sessions | tripped | ended early | excursion | tracking harm before the trip | "
          "largest travel after the trip | held at the end |")
    print("|---|---|---|---|---|---|---|---|---|")
    for hazard in args.hazards:
        chosen = [task for task in tasks if task.hazard == hazard]
        for mode in args.modes:
            rows = [run(task, mode) for task in chosen]
            print(f"| {hazard} | `{mode}` | {summary(rows)} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
