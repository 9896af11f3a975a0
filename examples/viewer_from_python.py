"""The browser viewer from Python: run a short scenario, write its results folder, show it.

Runs paper case 2 (the 5 N step force from t = 5 s) for ``--duration`` seconds in-process, writes
the results folder with :func:`pus6.results.save_run` (``timeseries.csv``, ``metrics.json``,
``scenario.toml``) and serves it with the viewer (``viewer.serve.serve_results``, what ``pus6 view``
does: open the printed URL, Ctrl+C stops), or with ``--export FILE.html`` only writes the standalone
HTML recording, which plays from file:// without a server.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from pus6.results import save_run
from pus6.scenario import load_scenario
from viewer.manifest import DEFAULT_MANIFEST
from viewer.serve import serve_results


def main(duration: float, folder: Path, export: Path | None = None, port: int = 8080, fps: float = 25.0) -> None:
    """Run ``duration`` (s) of paper case 2 into ``folder``; serve it on ``port``, or export it to ``export``
    at ``fps`` frames per second of run time."""
    scenario = load_scenario("paper-case2").with_overrides(duration=duration)
    metrics = save_run(folder, scenario, scenario.run(), with_plots=False)
    print(f"wrote {folder}: max position error {metrics['max_abs_position_error_m']:.3g} m")
    app = serve_results(folder, DEFAULT_MANIFEST, port=port, export=export, export_fps=fps)
    if app is not None:  # serving (no export): until Ctrl+C
        app.wait()


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=7.0, help="simulated time (s), default 7")
    parser.add_argument("--out", type=Path, help="the results folder (default: a temporary folder)")
    parser.add_argument("--export", type=Path, metavar="FILE.html", help="only write the HTML recording there")
    parser.add_argument("--port", type=int, default=8080, help="viewer port (default 8080; the next free one if busy)")
    parser.add_argument("--fps", type=float, default=25.0, help="frames per second of the export (default 25)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        main(args.duration, args.out or Path(tmp) / "paper-case2", args.export, args.port, args.fps)
