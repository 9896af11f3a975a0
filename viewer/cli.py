"""The viewer's commands, plugged into ``pus6`` (entry point ``pus6.cli``: :func:`register`).

* ``pus6 view RESULTS_DIR`` – serve a results folder in the browser viewer (also
  ``python -m viewer RESULTS_DIR``, :func:`main`); ``--export run.html`` writes a standalone
  HTML recording instead, ``--video run.mp4`` a video, ``--rerun run.rrd`` a Rerun recording;
* ``pus6 meshes`` – generate the meshes and their manifest from the mechanism parameters;
* ``pus6 run SCENARIO --view`` – stream the running simulation into the viewer.

Only :mod:`argparse` and :mod:`pathlib` are imported here; viser, trimesh and the rest load
when a command runs, so ``pus6 --help`` stays fast and works without the viewer's extra.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from pus6 import MechanismParameters, Pus6Error
from pus6.cli.plugins import CliExtension, RunObserver
from pus6.results import METRICS, SCENARIO, TIMESERIES
from pus6.scenario import Scenario

from .errors import ViewerError
from .manifest import DEFAULT_MANIFEST

__all__ = ["main", "register"]

VIEW_DESCRIPTION = (
    "Show a results folder of `pus6 run` in the browser: the mechanism moving as recorded (bodies posed by "
    "pus6's kinematics), a ghost of the desired pose, an exaggerated platform at the desired pose plus k times "
    "the error (k adjustable), the magnified error trail and arrow, a timeline per browser tab (play/pause, "
    "frame steps, scrub, speed, loop; Space, arrow keys, Home/End), charts of chosen signals, events and "
    "bookmarks, and camera presets. Prints the URL to open. With --export, "
    "writes one standalone HTML recording that plays from file:// instead; with --video, an MP4 of the 3D view; with "
    "--rerun, a Rerun recording (.rrd: meshes and transforms, signals, events). "
    "Several folders are compared on one timeline."
)
EXIT_USAGE = 2


def register(cli: CliExtension) -> None:
    """Add ``view`` and ``meshes`` to ``pus6`` and ``--view`` to ``pus6 run``."""
    view = cli.commands.add_parser(
        "view", help="show a results folder in the browser viewer (or export it as HTML)", description=VIEW_DESCRIPTION
    )
    add_view_arguments(view)
    view.set_defaults(handler=run_view)

    meshes = cli.commands.add_parser(
        "meshes",
        help="generate the viewer's meshes and their manifest from the mechanism parameters",
        description="Generate STL meshes (metres) of the base, a rail, a slider, a link and the platform with its "
        "pelvis-support saddle from the mechanism parameters, and a manifest.toml placing them on the 20 bodies "
        "(see docs/viewer.md to swap in CAD exports).",
    )
    meshes.add_argument(
        "--out", type=Path, metavar="DIR", help="output folder; default: the meshes/ folder the viewer reads by default"
    )
    meshes.add_argument(
        "--params", type=Path, metavar="FILE.toml", help="mechanism parameters (as for pus6 run); default: the paper's"
    )
    meshes.add_argument(
        "--rail-length",
        type=float,
        metavar="METRES",
        help="rail length above the rail points B_i (m); default: the stroke limit plus 5 cm, or 2.75 m when unbounded",
    )
    meshes.set_defaults(handler=run_meshes)

    group = cli.run_parser.add_argument_group("browser viewer (live mode)")
    group.add_argument(
        "--view",
        action="store_true",
        help="stream the run into the browser viewer (prints its URL); after the run it keeps serving until Ctrl+C",
    )
    group.add_argument("--view-host", default="127.0.0.1", metavar="HOST", help="viewer address (default 127.0.0.1)")
    group.add_argument("--view-port", type=int, default=8080, metavar="PORT", help="viewer port (default 8080)")
    group.add_argument("--view-meshes", type=Path, metavar="MANIFEST", help="mesh manifest (default: meshes/)")
    group.add_argument(
        "--view-wait", action="store_true", help="start simulating only once a browser has connected to the viewer"
    )
    cli.add_run_observer(live_observer)


def add_view_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``pus6 view`` (shared with ``python -m viewer``)."""
    parser.add_argument(
        "results",
        type=Path,
        nargs="+",
        metavar="RESULTS_DIR",
        help="a results folder written by pus6 run; several: compare them on one timeline (the first sets it)",
    )
    parser.add_argument(
        "--meshes",
        type=Path,
        metavar="MANIFEST",
        help="mesh manifest (or its folder); default: the repository's meshes/",
    )
    parser.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1; 0.0.0.0 to share)"
    )
    parser.add_argument("--port", type=int, default=8080, help="port (default 8080; the next free one if busy; 0: any)")
    parser.add_argument("--export", type=Path, metavar="FILE.html", help="write a standalone HTML recording and exit")
    parser.add_argument(
        "--export-fps",
        type=float,
        default=25.0,
        metavar="FPS",
        help="frames per second of run time in the export or the video (25)",
    )
    parser.add_argument(
        "--video",
        type=Path,
        metavar="FILE.mp4",
        help="write a video of the 3D view with the error overlay (rendered in headless Chromium) and exit",
    )
    parser.add_argument(
        "--rerun",
        type=Path,
        metavar="FILE.rrd",
        help="write a Rerun recording (meshes with their transforms, the desired and exaggerated platform, every "
        "chart signal, the events) and exit; open it with the rerun viewer",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="show a folder whose files do not match its metrics.json too (a run written incompletely or changed "
        "since), labelled unverified",
    )


def _manifest(path: Path | None) -> Path:
    """The manifest to use: ``path``, or the default one, with a hint when that is missing."""
    if path is not None:
        return path
    if not DEFAULT_MANIFEST.is_file():
        raise ViewerError(
            f"no mesh manifest at {DEFAULT_MANIFEST}: generate the meshes with `pus6 meshes --out DIR` "
            "and pass --meshes DIR"
        )
    return DEFAULT_MANIFEST


def _viewer_modules_missing(exc: ImportError) -> ViewerError:
    return ViewerError(f"the viewer needs its dependencies: pip install 'pus6[viewer]' ({exc})")


def run_view(args: argparse.Namespace) -> int:
    """Handler of ``pus6 view``: serve until Ctrl+C, or export."""
    for folder in args.results:
        if folder.is_file():
            hint = f", here {folder.parent}" if folder.name in (TIMESERIES, METRICS, SCENARIO) else ""
            raise ViewerError(f"{folder} is a file, not a results folder (pass the folder pus6 run wrote{hint})")
    outputs = [f"--{name}" for name in ("export", "video", "rerun") if getattr(args, name) is not None]
    if len(outputs) > 1:
        raise ViewerError(f"{' and '.join(outputs)} each write a file and exit: pass one of them")
    try:
        from .serve import serve_results  # viser, trimesh: optional (pus6[viewer])
    except ImportError as exc:
        raise _viewer_modules_missing(exc) from None
    app = serve_results(
        args.results,
        _manifest(args.meshes),
        host=args.host,
        port=args.port,
        export=args.export,
        export_fps=args.export_fps,
        video=args.video,
        rerun=args.rerun,
        force=args.force,
    )
    if app is not None:
        app.wait()
    return 0


def run_meshes(args: argparse.Namespace) -> int:
    """Handler of ``pus6 meshes``."""
    try:
        from .meshgen import generate_meshes  # trimesh, viser: optional (pus6[viewer])
    except ImportError as exc:
        raise _viewer_modules_missing(exc) from None
    params = MechanismParameters.from_toml(args.params) if args.params else MechanismParameters.paper()
    out = args.out if args.out is not None else DEFAULT_MANIFEST.parent
    try:
        manifest = generate_meshes(params, out, rail_length=args.rail_length)
    except ValueError as exc:
        raise ViewerError(str(exc)) from None
    print(f"pus6 meshes: wrote {manifest} and its 5 STL files")
    return 0


def live_observer(args: argparse.Namespace, scenario: Scenario) -> RunObserver | None:
    """Observer factory of ``pus6 run``: a :class:`~viewer.live.LiveViewer` with ``--view``."""
    if not args.view:
        return None
    try:
        from .live import LiveViewer  # viser: optional (pus6[viewer]), heavy to import
    except ImportError as exc:
        raise _viewer_modules_missing(exc) from None
    return LiveViewer(
        scenario, _manifest(args.view_meshes), host=args.view_host, port=args.view_port, wait=args.view_wait
    )


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m viewer RESULTS_DIR``: the same as ``pus6 view``.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        Exit status: 0, or 2 after an error in the input (message on stderr).
    """
    parser = argparse.ArgumentParser(prog="python -m viewer", description=VIEW_DESCRIPTION)
    add_view_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run_view(args)
    except (Pus6Error, OSError) as exc:
        print(f"python -m viewer: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
