"""A reference trajectory of your own from a CSV file, run in-process through a scenario TOML.

Writes ``trajectory.csv`` (columns ``time`` in s and ``x[1]`` ... ``x[6]`` in m and rad: a gentle
heave and roll about the home pose; pus6 differentiates the cubic spline through the samples), a
scenario ``csv-example.toml`` with ``[trajectory] kind = "csv"`` naming it, runs the scenario
with pus6's closed loop (digital ADE-NFTSM, 5 % modelling error) and prints its main metrics.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from pus6.results import run_metrics
from pus6.scenario import load_scenario

#: Home pose [px, py, pz, alpha, beta, gamma] (m, rad); heave (m) and roll (rad) amplitudes; frequency (Hz).
HOME, HEAVE, ROLL, FREQUENCY = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0]), 0.01, 0.02, 1.0
SCENARIO = """name = "csv-example"
duration = {duration}
[trajectory]
kind = "csv"
file = "trajectory.csv"   # relative to this file
[model_error]
eps_M = 0.05
eps_C = 0.05
eps_G = 0.05
[simulation]
step = 0.001
"""


def main(duration: float, out: Path) -> None:
    """Write the CSV file and the scenario into ``out``, run ``duration`` (s) and print the metrics."""
    out.mkdir(parents=True, exist_ok=True)
    time = np.linspace(0.0, duration, max(4, round(duration * 50) + 1))  # 50 samples per second, at least 4
    x = np.tile(HOME, (time.size, 1))
    x[:, 1] += HEAVE * np.sin(2 * np.pi * FREQUENCY * time)
    x[:, 3] += ROLL * np.sin(2 * np.pi * FREQUENCY * time)
    header = ",".join(["time", *(f"x[{j}]" for j in range(1, 7))])
    np.savetxt(out / "trajectory.csv", np.column_stack([time, x]), delimiter=",", header=header, comments="")
    (out / "csv-example.toml").write_text(SCENARIO.format(duration=duration))
    scenario = load_scenario(out / "csv-example.toml")
    metrics = run_metrics(scenario, scenario.run())
    for key in ("stable", "max_abs_position_error_m", "max_abs_angle_error_rad", "rms_position_error_m",
                "max_abs_force_N"):
        print(f"{key}: {metrics[key]}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated time (s), default 5")
    parser.add_argument("--out", type=Path, help="folder for the CSV and the TOML (default: a temporary folder)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        main(args.duration, args.out or Path(tmp))
