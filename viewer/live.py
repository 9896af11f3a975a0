"""Live mode: ``pus6 run SCENARIO --view`` streams the running simulation into the viewer.

:class:`LiveViewer` is a :class:`pus6.cli.plugins.RunObserver`: it starts the viewer before the
simulation on an empty, growing :class:`~viewer.recording.Recording`, appends every sample
the simulation records (every signal, so the charts can show them; called from the
simulation's thread), and, when the run is over and its results folder written, keeps
serving the complete run until Ctrl+C. Each tab follows the newest sample until the user
pauses, plays or scrubs ("Follow live run" returns to it). With ``wait``, the simulation
starts only once a tab is ready (its panel built, its first frame shown and its camera
reported; :meth:`LiveViewer.start`, until a stop request), so the tab shows the run from its
first sample. The rails are drawn for the desired trajectory of the scenario.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from pus6.scenario import Scenario
from pus6.sim.simulation import SimulationResult

from .app import RAIL_POSES, ViewerApp
from .manifest import load_meshes, read_manifest
from .recording import Recording, Run

__all__ = ["LiveViewer"]


class LiveViewer:
    """Streams one run into a viewer.

    Parameters
    ----------
    scenario : pus6.scenario.Scenario
        The scenario about to run (its plant poses the bodies; its duration and step size the
        recording; its trajectory the rail height).
    manifest : str or pathlib.Path
        Mesh manifest.
    host, port
        As for :class:`viewer.app.ViewerApp`.
    wait : bool
        :meth:`start` returns only once a browser tab is ready, so that it sees the run from its
        first sample (or once a stop is requested).
    """

    #: How often (s) :meth:`start` checks for a stop request while it waits for a tab.
    POLL = 0.1

    def __init__(
        self, scenario: Scenario, manifest: str | Path, host: str = "127.0.0.1", port: int = 8080, wait: bool = False
    ) -> None:
        meshes = load_meshes(read_manifest(manifest))
        capacity = round(scenario.duration / scenario.step) + 1
        self.recording = Recording(f"{scenario.name} {scenario.controller_kind} (live)", capacity)
        plant = scenario.plant()
        times = np.linspace(0.0, scenario.duration, RAIL_POSES)
        desired = scenario.trajectory().evaluate(times).x
        self.run = Run(self.recording, plant, scenario=scenario)
        self.app = ViewerApp(
            [self.run], meshes, host=host, port=port, step=scenario.step, live=True, rail_poses=desired
        )
        self.wait = wait
        print(f"pus6 run --view: watch the run at {self.app.url}", flush=True)

    def start(self, stop: Callable[[], bool]) -> None:
        """Before the run: with ``wait``, block until a browser tab is ready or ``stop()`` is True
        (Ctrl+C or SIGTERM while waiting: the run then stops before its first sample)."""
        if not self.wait:
            return
        print("pus6 run --view: waiting for a browser tab to be ready", flush=True)
        while not self.app.ready.wait(self.POLL):
            if stop():
                print("pus6 run --view: stopped while waiting for a browser tab", flush=True)
                return
        print("pus6 run --view: a browser tab is ready; simulating", flush=True)

    def sample(self, t: float, values: Mapping[str, np.ndarray]) -> None:
        """Append one recorded sample (time in s; every signal given)."""
        self.recording.append(t, values)

    def finish(self, result: SimulationResult, folder: Path) -> None:
        """Show the whole run (its result, if nothing was streamed) and serve it until Ctrl+C."""
        if not len(self.recording):  # a run that streamed nothing (e.g. through the FMUs): show its result
            for k, t in enumerate(result.time):
                self.recording.append(t, {name: values[k] for name, values in result.signals.items()})
        self.app.refresh_overview()
        print(
            f"pus6 run --view: the run is over ({folder}); still serving it at {self.app.url} (Ctrl+C to stop)",
            flush=True,
        )
        self.app.wait()
