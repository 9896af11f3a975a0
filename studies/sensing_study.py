"""Sensing study: the measured tables of docs/sensing.md (cutoff trade-off, measured effect).

Run with ``./run study sensing`` (or ``python studies/sensing_study.py``). It simulates, with the
production code only (:mod:`pus6.scenario`, ``Scenario.run``, :mod:`pus6.results.metrics`):

* the *gait check* (:data:`GAIT_CHECK`: free-speed gait of a 7-year-old, 10 kg payload known to
  the controller, digital ADE-NFTSM at 1 ms, no drives) for 10 s with the default encoders at
  every cutoff of :data:`CUTOFFS`, without and with 1 µm of noise (the cutoff table);
* ``paper-case1`` (50 s) and the gait check (30 s) with each sensing of :data:`VARIANTS`
  (the measured-effect tables), the Newton steps the estimator took per sample with the default
  encoders (replayed from the run's poses and the same encoder readings) and the gait check's
  largest desired rates;

and writes ``docs/sensing-study.json`` (every run's numbers, the closed forms of the cutoff table
and the provenance: date, git commit, wall time, versions), then renders the generated blocks of
``docs/sensing.md`` from it (:mod:`sensing_render`). ``--render-only`` re-renders from the JSON
without simulating; ``--duration`` shortens every run (a smoke test: write it elsewhere with
``--out``).
"""

from __future__ import annotations

import copy
import math
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from page_study import PageStudy, main, simulate_each
from sensing_render import BLOCKS, DATA_FILE, PAGE, blocks

from pus6.hardware import Encoders, SensingParameters
from pus6.hardware.sensing import FK_ITERATIONS, FK_TOLERANCE
from pus6.results.metrics import compute_metrics
from pus6.scenario import Scenario, load_scenario
from pus6.sim.simulation import SimulationResult

#: The gait check of docs/sensing.md: gait-td-7y's trajectory with its 10 kg payload as a point
#: mass known to the controller, ideal drives and no ``[sensing]`` table (each run adds its own).
GAIT_CHECK = """\
name = "gait-check"
description = "Free-speed gait of a typically developing 7-year-old (the measured Free-class cycle), 10 kg payload known, digital ADE-NFTSM at 1 ms"
duration = 30.0  # s

[trajectory]
kind = "gait"
shape = "measured"
population = "td"
speed = "free"
age = 7

[payload]
mass = 10.0  # kg, known to the controller

[controller]
kind = "digital-ade-nftsm"

[simulation]
mode = "sampled"
step = 0.001  # s
"""
#: The sensing of the measured-effect tables: ``[sensing]`` table (None: the scenario's own, exact state).
VARIANTS: dict[str, dict[str, Any] | None] = {
    "ideal": None,
    "default": {"ideal": False},
    "noise": {"noise_std": 1e-6},
    "no-delay": {"delay_samples": 0},
}
#: Rate-filter cutoffs of the cutoff table (Hz) and its runs' noise levels (m).
CUTOFFS = (50.0, 100.0, 200.0, 400.0, 1000.0)
CUTOFF_NOISE = (0.0, 1e-6)
#: Run lengths (s): the cutoff table's gait check, the measured effect's gait check and paper-case1.
CUTOFF_DURATION, GAIT_DURATION, PAPER_DURATION = 10.0, 30.0, 50.0


# ---------------------------------------------------------------------- runs
def scenario(case: str, sensing: dict[str, Any] | None, duration: float) -> Scenario:
    """``case`` (``"gait-check"`` or a built-in scenario) with the ``[sensing]`` table ``sensing``
    (None: the case's own), ``duration`` s long."""
    base = Scenario.from_text(GAIT_CHECK, "gait-check") if case == "gait-check" else load_scenario(case)
    if sensing is not None:
        data = {**copy.deepcopy(base.data), "sensing": dict(sensing)}
        base = Scenario(data, base.source, base.base_dir, base.text)
    return base.with_overrides(duration=duration)


def newton_steps(run: Scenario, result: SimulationResult) -> list[int]:
    """How many samples of the run's pose estimator took 0, 1, 2, ... Newton steps (the first
    solve, from the home pose, left out), replayed from the run's poses with the same encoder
    readings.

    Raises
    ------
    RuntimeError
        If the replayed poses are not bit for bit those the controller used.
    """
    params: SensingParameters = run.sensing
    encoders = Encoders(run.plant(), params.resolution, params.noise_std, params.seed)
    model = run.model()
    pose = model.forward_kinematics(encoders.read(result.x[0]), guess=model.params.home_pose,
                                    tol=FK_TOLERANCE, max_iter=FK_ITERATIONS)
    counts = [0] * (FK_ITERATIONS + 1)
    for k in range(1, len(result.time) - params.delay_samples):
        solved = model.forward_kinematics(encoders.read(result.x[k]), guess=pose, tol=FK_TOLERANCE,
                                          max_iter=FK_ITERATIONS, full_output=True)
        if solved.path_steps or not np.array_equal(solved.x, result.x_meas[k + params.delay_samples]):
            raise RuntimeError(f"{run.name}: the replayed estimate at sample {k} is not the run's")
        pose = solved.x
        counts[solved.iterations] += 1
    while counts[-1] == 0:
        del counts[-1]
    return counts


def simulate(table: str, case: str, variant: str, sensing: dict[str, Any] | None, duration: float) -> dict[str, Any]:
    """One run of ``table`` (``"cutoff"`` or ``"effect"``): its settings, metrics and wall time (s)."""
    run = scenario(case, sensing, duration)
    start = time.perf_counter()
    result = run.run()
    wall = time.perf_counter() - start
    m = compute_metrics(result)
    if not m["stable"]:
        raise RuntimeError(f"{case} with sensing {sensing}: {m['failure']}")
    encoders = table == "effect" and variant == "default"
    return {
        "table": table,
        "case": case,
        "variant": variant,
        "sensing": sensing,
        "duration_s": duration,
        "step_s": run.step,
        "wall_time_s": wall,
        "max_abs_error_per_axis": m["max_abs_error_per_axis"],
        "max_abs_sensing_error_per_axis": m["max_abs_sensing_error_per_axis"],
        "max_abs_force_N": m["max_abs_force_N"],
        "max_abs_desired_rate_per_axis": np.abs(result.signals["x_d_dot"]).max(axis=0).tolist(),
        "newton_steps": newton_steps(run, result) if encoders else None,
    }


def plan(cutoff_duration: float, gait_duration: float, paper_duration: float) -> list[tuple]:
    """The arguments of :func:`simulate` for every run: the cutoff table's, then the measured effect's."""
    runs: list[tuple] = [
        ("cutoff", "gait-check", f"{cutoff:g} Hz, noise {noise:g} m", {"cutoff": cutoff, "noise_std": noise},
         cutoff_duration)
        for cutoff in CUTOFFS for noise in CUTOFF_NOISE
    ]
    for case, duration in (("paper-case1", paper_duration), ("gait-check", gait_duration)):
        runs += [("effect", case, variant, sensing, duration) for variant, sensing in VARIANTS.items()]
    return runs


def closed_forms(h: float = 1e-3) -> list[dict[str, float]]:
    """The cutoff table's closed-form columns per cutoff of :data:`CUTOFFS` at period ``h`` (s):
    filter gain ``g``, rate noise from the default counts (the white-noise gain
    ``(g/h) sqrt(2/(2 - g))`` times ``res/sqrt(12)``, m/s) and the rate lag at 1 Hz with the
    default delay (% of the period)."""
    out = []
    for cutoff in CUTOFFS:
        params = SensingParameters.realistic(cutoff=cutoff)
        gain = params.filter_gain(h)
        out.append({
            "cutoff_hz": cutoff,
            "gain": gain,
            "noise_gain_per_s": gain / h * math.sqrt(2 / (2 - gain)),
            "rate_noise_m_s": gain / h * math.sqrt(2 / (2 - gain)) * params.resolution / math.sqrt(12),
            "rate_lag_1hz_percent": 100 * params.rate_phase_lag(1.0, h) / (2 * math.pi),
        })
    return out


def measure(duration: float | None, log: Callable[[str], None]) -> dict[str, Any]:
    """Simulate every run of :func:`plan` (all ``duration`` s long when given): the closed forms and the runs."""
    runs = plan(*((duration,) * 3 if duration else (CUTOFF_DURATION, GAIT_DURATION, PAPER_DURATION)))
    records = simulate_each(runs, simulate, log)
    return {"closed_forms": closed_forms(), "runs": records}


STUDY = PageStudy(
    name="sensing",
    page=PAGE,
    data_file=DATA_FILE,
    blocks=BLOCKS,
    measure=measure,
    render=blocks,
    description="Sensing study of pus6: the gait check against the rate-filter cutoff and paper-case1 and the "
    "gait check with ideal sensing, the default encoders, 1 µm of noise and no delay (a few minutes).",
    duration_help=f"{CUTOFF_DURATION:g} for the cutoff table, {PAPER_DURATION:g} for paper-case1, "
    f"{GAIT_DURATION:g} for the gait check",
)

if __name__ == "__main__":
    sys.exit(main(STUDY))
