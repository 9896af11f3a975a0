"""A small sweep: paper case 1 over two values of the digital ADE-NFTSM's bandwidth on a LocalCluster.

The sweep is the TOML text of a sweep file (docs/sweeps.md: a base scenario, ``[overrides]`` and
``[[axis]]`` tables over dotted scenario keys); :func:`pus6.sweeps.engine.run_sweep` runs its points
on a dask LocalCluster of 1-2 worker processes into a results table (``results.parquet`` and
``results.csv`` in the output folder, one row per point with every metric of ``metrics.json``).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from pus6.sweeps.engine import run_sweep
from pus6.sweeps.spec import sweep_from_text

#: The gain swept (a dotted scenario key) and the columns printed: the axis, the status and three metrics.
KEY = "controller.digital-ade-nftsm.bandwidth"
COLUMNS = (KEY, "status", "max_abs_position_error_m", "max_abs_angle_error_rad", "max_abs_force_N")
SWEEP = """name = "bandwidth"
scenario = "paper-case1"
[overrides]
duration = {duration}
[[axis]]
key = "{key}"
values = {values}
"""


def main(duration: float, bandwidths: list[float], workers: int, out: Path) -> None:
    """Sweep ``bandwidths`` (rad/s) over ``duration`` (s) of paper case 1 on ``workers`` processes into ``out``."""
    if workers not in (1, 2):
        raise ValueError(f"workers must be 1 or 2, got {workers}")
    spec = sweep_from_text(SWEEP.format(duration=duration, key=KEY, values=[float(b) for b in bandwidths]))
    out.mkdir(parents=True, exist_ok=True)
    outcome = run_sweep(spec, out, workers=workers)
    print(f"{outcome.run} runs ({outcome.failed} failed) on {outcome.workers} worker(s) in {outcome.seconds:.1f} s")
    print("  ".join(COLUMNS))
    for row in sorted(outcome.table.rows, key=lambda row: row["point"]):
        cells = (f"{row[name]:.6g}" if isinstance(row[name], float) else str(row[name]) for name in COLUMNS)
        print("  ".join(cell.rjust(len(name)) for cell, name in zip(cells, COLUMNS)))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time of each run (s), default 2")
    parser.add_argument("--bandwidths", type=float, nargs="+", default=[40.0, 120.0],
                        help="the bandwidths (rad/s), default 40 120")
    parser.add_argument("--workers", type=int, default=2, help="worker processes, 1 or 2 (default 2)")
    parser.add_argument("--out", type=Path, help="folder of the table (default: a temporary folder)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        main(args.duration, args.bandwidths, args.workers, args.out or Path(tmp))
