"""Benchmark of the workspace maps (pus6/sim/workspace.py): seconds for a map of 10^6 poses.

Run with ``python benchmarks/bench_workspace.py [--points N]``. Builds the vertical x lateral
and one tilt x obliquity map of ``N x N`` poses (default 1000 x 1000 = 10^6) around home and
prints the wall time of each (best of ``--repeats``, after one warm-up map that loads or
compiles the kernels). Numbers on a shared 2-core machine are noisy.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pus6 import Mechanism
from pus6.sim import workspace as ws


def best_seconds(mech: Mechanism, axes: tuple[str, str], half_widths: tuple[float, float], points: int,
                 repeats: int) -> tuple[float, ws.WorkspaceMap]:
    """Best wall time (s) of one ``points x points`` map over ``repeats`` and the last map."""
    home = mech.params.home_pose
    values = tuple(np.linspace(home[ws.AXES[a]] - h, home[ws.AXES[a]] + h, points) for a, h in zip(axes, half_widths))
    best, result = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        result = ws.grid_map(mech, home, axes, values)
        best = min(best, time.perf_counter() - start)
    return best, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1000, help="grid points per axis (default 1000)")
    parser.add_argument("--repeats", type=int, default=3, help="timed repeats per map (default 3)")
    args = parser.parse_args()
    mech = Mechanism.paper()
    ws.standard_maps(mech, points=11)  # warm-up: load or compile the kernels
    print(f"{'map':<22} {'poses':>9} {'seconds':>8} {'us/pose':>8} {'inside':>7}")
    for axes, half in ((("lateral", "vertical"), (ws.TRANSLATION_SPAN,) * 2), (("obliquity", "tilt"), (ws.ANGLE_SPAN,) * 2)):
        seconds, result = best_seconds(mech, axes, half, args.points, args.repeats)
        print(f"{axes[1] + ' x ' + axes[0]:<22} {result.size:>9} {seconds:8.2f} {1e6 * seconds / result.size:8.2f} "
              f"{100 * result.fraction(ws.INSIDE):6.1f}%")


if __name__ == "__main__":
    main()
