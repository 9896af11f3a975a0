"""Fingerprints of closed-loop runs, to show that a change of code left results bit for bit.

:data:`RUNS` names each run: a built-in scenario (the paper cases, the gait presets), a loop
(``"auto"``, ``"compiled"``, ``"python"`` in-process, or ``"native"``/``"python-fmu"`` through the FMUs), a
controller kind and a duration. :func:`fingerprint` hashes every recorded array's bytes (SHA-256)
and keeps the outcome (stable, failure, supervisor event) and a few readable numbers, so a
mismatch shows which signal changed and by how much. ``tests/data/reference_runs.json`` holds the
fingerprints written by ``python -m tests.reference_runs --write`` on the code before a
refactoring; ``tests/test_reference_runs.py`` computes them again and compares.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np

from pus6 import Mechanism
from pus6.scenario import load_scenario
from pus6.sim.section51 import paper_inverse_dynamics, time_grid

#: Where the fingerprints are kept.
REFERENCE_FILE = Path(__file__).with_name("data") / "reference_runs.json"

_KINDS = ("digital-ade-nftsm", "ade-nftsm", "nftsm", "computed-torque", "smc")
_GAIT = ("gait-cp-7y", "gait-td-7y", "gait-fast-12y")

#: (label, scenario, loop, controller kind or None for the scenario's, duration in s or None for the whole run)
RUNS: tuple[tuple[str, str, str, str | None, float | None], ...] = (
    *((f"{name}-auto", name, "auto", None, None) for name in ("paper-case1", "paper-case2", *_GAIT)),
    *((f"{name}-python", name, "python", None, 1.0) for name in ("paper-case1", "paper-case2", *_GAIT)),
    *((f"paper-case1-{kind}-{loop}", "paper-case1", loop, kind, 2.0) for kind in _KINDS for loop in ("compiled", "python")),
    ("paper-case1-native", "paper-case1", "native", None, None),
    ("paper-case2-native", "paper-case2", "native", None, None),
    *((f"paper-case1-{kind}-native", "paper-case1", "native", kind, 2.0) for kind in _KINDS),
    *((f"{name}-native", name, "native", None, 2.0) for name in _GAIT),
    ("paper-case1-python-fmu", "paper-case1", "python-fmu", None, 0.2),
)


def _digest(array: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(array, dtype=np.float64).tobytes()).hexdigest()


def fingerprint(result: Any) -> dict[str, Any]:
    """The outcome and a SHA-256 of every recorded array of a ``SimulationResult``."""
    event = result.supervisor_event
    return {
        "samples": int(result.time.size),
        "stable": bool(result.stable),
        "failure": result.failure,
        "supervisor_event": None if event is None else repr(event),
        "max_condition": result.max_condition,
        "loop": result.loop,
        "time": _digest(result.time),
        "signals": {name: _digest(values) for name, values in sorted(result.signals.items())},
        "last_x": [float(v) for v in result.signals["x"][-1]],
    }


def run(scenario_name: str, loop: str, kind: str | None, duration: float | None, fmu_dirs: dict[str, Path]) -> Any:
    """One run of :data:`RUNS` (``fmu_dirs`` by loop ``"native"``/``"python-fmu"``)."""
    scenario = load_scenario(scenario_name)
    if loop in ("native", "python-fmu") and "actuation" in scenario.data:  # the FMUs have ideal drives
        data = {key: value for key, value in scenario.data.items() if key != "actuation"}
        scenario = type(scenario)(data=data, source=scenario.source, base_dir=scenario.base_dir)
    scenario = scenario.with_overrides(controller=kind, duration=duration)
    if loop in ("auto", "compiled", "python"):
        return scenario.run(loop=loop)
    from pus6.fmi import cosimulate  # the FMU master needs fmpy (an optional dependency)

    return cosimulate(scenario, fmu_dir=fmu_dirs[loop])


def section51_fingerprint() -> dict[str, Any]:
    """SHA-256 of the forces, slider positions and condition numbers of the paper's Section 5.1."""
    results = paper_inverse_dynamics(Mechanism.paper(), time_grid(10.0, 0.01))
    return {
        str(key): {name: _digest(getattr(r, name)) for name in ("x", "d", "tau", "condition")}
        for key, r in sorted(results.items())
    }


def compute(fmu_dirs: dict[str, Path], labels: set[str] | None = None) -> dict[str, Any]:
    """Fingerprints of the runs of :data:`RUNS` (those in ``labels`` if given) and of Section 5.1."""
    out: dict[str, Any] = {"section51": section51_fingerprint()}
    for label, name, loop, kind, duration in RUNS:
        if labels is None or label in labels:
            out[label] = fingerprint(run(name, loop, kind, duration, fmu_dirs))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--native", type=Path, required=True, help="folder of the native FMUs")
    parser.add_argument("--python-fmu", type=Path, required=True, help="folder of the pythonfmu FMUs")
    parser.add_argument("--write", action="store_true", help=f"write {REFERENCE_FILE}")
    args = parser.parse_args()
    data = compute({"native": args.native, "python-fmu": args.python_fmu})
    text = json.dumps(data, indent=1, sort_keys=True)
    if args.write:
        REFERENCE_FILE.write_text(text + "\n")
    else:
        print(text)


if __name__ == "__main__":
    main()
