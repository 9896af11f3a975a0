"""Actuation study: the measured numbers of docs/actuation.md (paper cases with drives, friction velocity).

Run with ``./run study actuation`` (or ``python studies/actuation_study.py``). It simulates, with the
production code only (:mod:`pus6.scenario`, ``Scenario.run``, :func:`pus6.results.run_folder.run_metrics`):

* ``paper-case1`` and ``paper-case2`` (50 s) with ideal actuators and with the example drives of
  the page (the ``[actuation]`` table of the built-in gait scenarios without its end stops, since
  the paper's trajectory climbs 2.5 m), and ``paper-case1`` with those drives without the Coulomb
  term and without the current-loop lag (the measured table and the sentences after it);
* ``gait-td-7y`` (its first 4 s) with the friction velocity ``v_s`` of :data:`FRICTION_VELOCITIES`
  (the friction paragraph);

and writes ``docs/actuation-study.json`` (every run's numbers and the provenance: date, git commit,
wall time, versions), then renders the generated blocks of ``docs/actuation.md`` from it
(:mod:`actuation_render`). ``--render-only`` re-renders from the JSON without simulating;
``--duration`` shortens every run (a smoke test: write it elsewhere with ``--out``).
"""

from __future__ import annotations

import copy
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from actuation_render import BLOCKS, DATA_FILE, PAGE, blocks
from page_study import PageStudy, main, simulate_each

from pus6.results.run_folder import run_metrics
from pus6.scenario import Scenario, load_scenario
from pus6.sim.simulation import SimulationResult

#: The example drives of docs/actuation.md: the built-in gait scenarios' ``[actuation]`` table
#: without its end stops (the paper's trajectory climbs far beyond them).
EXAMPLE: dict[str, Any] = {key: value for key, value in load_scenario("gait-td-7y").data["actuation"].items()
                           if not key.startswith("stroke")}
#: The drives of the paper-case runs by variant (None: ideal actuators, no ``[actuation]``).
PAPER_VARIANTS: dict[str, dict[str, Any] | None] = {
    "ideal": None,
    "drives": EXAMPLE,
    "no Coulomb": {**EXAMPLE, "coulomb_friction": 0.0},
    "no current loop": {key: value for key, value in EXAMPLE.items() if key != "current_loop_bandwidth"},
}
#: The variants run for each paper case.
PAPER_RUNS = (("paper-case1", ("ideal", "drives", "no Coulomb", "no current loop")),
              ("paper-case2", ("ideal", "drives")))
#: Friction velocities ``v_s`` of the friction paragraph's gait-td-7y runs (m/s).
FRICTION_VELOCITIES = (4e-3, 1e-3, 0.25e-3)
#: Run lengths (s): the paper cases, gait-td-7y's friction-velocity runs.
PAPER_DURATION, GAIT_DURATION = 50.0, 4.0
#: The start transient the "after" numbers leave out (s).
AFTER = 0.5
#: Run metrics kept in the data.
METRICS = (
    "stable", "max_abs_error_per_axis", "max_abs_position_error_m", "max_abs_angle_error_rad", "max_abs_force_N",
    "saturated_fraction", "estimate_settling_times_s", "drive_saturated_fraction", "speed_limited_fraction",
    "friction_force_rms_N", "friction_force_peak_N", "friction_energy_J", "actuator_work_J", "max_slider_speed_m_s",
)


def scenario(case: str, actuation: dict[str, Any] | None, duration: float) -> Scenario:
    """The built-in ``case`` with the ``[actuation]`` table ``actuation`` (None: none), ``duration`` s long."""
    base = load_scenario(case)
    data = copy.deepcopy(base.data)
    data.pop("actuation", None)
    if actuation is not None:
        data["actuation"] = dict(actuation)
    return Scenario(data, base.source, base.base_dir, base.text).with_overrides(duration=duration)


def after_start(result: SimulationResult, after: float) -> dict[str, Any]:
    """What a run does after its first ``after`` s: the largest position error (m) and the largest
    angle error (rad) with its time (s), and, with drives, the slowest slider speed (m/s)."""
    late = result.time >= after
    error = np.abs(result.signals["x"] - result.signals["x_d"])[late]
    angle = error[:, 3:].max(axis=1)
    d_dot = result.signals.get("d_dot")
    return {
        "from_s": after,
        "max_abs_position_error_m": float(error[:, :3].max()),
        "max_abs_angle_error_rad": float(angle.max()),
        "time_of_max_angle_error_s": float(result.time[late][angle.argmax()]),
        "min_abs_slider_speed_m_s": None if d_dot is None else float(np.abs(d_dot[late]).min()),
    }


def simulate(group: str, case: str, variant: str, actuation: dict[str, Any] | None,
             duration: float) -> dict[str, Any]:
    """One run of ``group`` (``"paper"`` or ``"friction velocity"``): its settings, metrics and wall time (s)."""
    run = scenario(case, actuation, duration)
    start = time.perf_counter()
    result = run.run()
    wall = time.perf_counter() - start
    m = run_metrics(run, result)
    if not m["stable"]:
        raise RuntimeError(f"{case} with actuation {actuation}: {m['failure']}")
    position = np.abs(result.signals["x"] - result.signals["x_d"])[:, :3].max(axis=1)
    x_d = result.signals["x_d"]
    d_dot = result.signals.get("d_dot")
    return {
        "group": group,
        "case": case,
        "variant": variant,
        "actuation": actuation,
        "duration_s": duration,
        "step_s": run.step,
        "controller": run.controller_kind,
        "substeps": None if run.actuation is None else run.actuation.substeps(run.plant(), run.step, result.signals["x"][0]),
        "wall_time_s": wall,
        **{key: m.get(key) for key in METRICS},  # the drives' metrics are absent without drives
        "time_of_max_position_error_s": float(result.time[position.argmax()]),
        "climb_m": float(x_d[-1, 1] - x_d[0, 1]),
        "start_speed_m_s": float(result.signals["x_dot"][0, 1]),
        "slider_reversals": None if d_dot is None else int((np.diff(np.sign(d_dot), axis=0) != 0).sum()),
        "after": after_start(result, min(AFTER, duration / 2)),
    }


def plan(paper_duration: float, gait_duration: float) -> list[tuple]:
    """The arguments of :func:`simulate` for every run: the paper cases', then the friction velocity's."""
    runs: list[tuple] = [("paper", case, variant, PAPER_VARIANTS[variant], paper_duration)
                         for case, variants in PAPER_RUNS for variant in variants]
    gait = load_scenario("gait-td-7y").data["actuation"]
    runs += [("friction velocity", "gait-td-7y", f"v_s = {1e3 * v_s:g} mm/s", {**gait, "friction_velocity": v_s},
              gait_duration) for v_s in FRICTION_VELOCITIES]
    return runs


def measure(duration: float | None, log: Callable[[str], None]) -> dict[str, Any]:
    """Simulate every run of :func:`plan` (all ``duration`` s long when given): the example drives and the runs."""
    runs = plan(*((duration,) * 2 if duration else (PAPER_DURATION, GAIT_DURATION)))
    records = simulate_each(runs, simulate, log)
    return {"example_drives": EXAMPLE, "runs": records}


STUDY = PageStudy(
    name="actuation",
    page=PAGE,
    data_file=DATA_FILE,
    blocks=BLOCKS,
    measure=measure,
    render=blocks,
    description="Actuation study of pus6: paper-case1 and paper-case2 with ideal actuators and the example "
    "drives (case 1 also without Coulomb friction and without the current-loop lag), and gait-td-7y with three "
    "friction velocities (a few minutes).",
    duration_help=f"{PAPER_DURATION:g} for the paper cases, {GAIT_DURATION:g} for gait-td-7y",
)

if __name__ == "__main__":
    sys.exit(main(STUDY))
