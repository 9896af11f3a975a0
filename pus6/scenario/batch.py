"""The closed loops of a batch of scenarios that share a structure, N at once (issue 26, item 3).

:func:`simulate_batch` runs N scenarios (typically one scenario's variants: payload, gains, noise seed,
disturbance, :meth:`Scenario.from_text` of edited TOML) on worker threads, each run in the compiled loop
(:mod:`pus6.sim.compiled`), whose numba entry points release the GIL (``nogil``): while one thread's chunk
runs in numba the others run theirs, and only the Python work between chunks (the trajectory and the
disturbance at the chunk's samples, the record's statistics) takes turns. Each result is the one
:meth:`Scenario.run` gives alone, bit for bit: every run is that call, in its own thread, with its own
plant, controller, encoder chain and generator; a run that fails or trips midway is handed to the
Python loop inside its thread and worded as alone.

Worker threads rather than one compiled call advancing all N runs per chunk: the compiled loop's work
per sample is the same either way, and a single call would run the N runs on one core, saving only
the Python work between chunks (a few per cent of a run, docs/performance.md); threads use every core.

A batch's runs share a structure (:class:`RunStructure`): the same compiled loop (with or without the
child in the loop) and specialisation (the numba types of its arguments), the same sampling period and
number of samples, so that their runs cost about the same and no run waits for a compile of its own.
:func:`simulate_batch` refuses a batch whose runs differ, naming the scenario and what differs;
:func:`run_structure` gives a scenario's structure, to group scenarios first (``pus6 sweep`` does).
"""

from __future__ import annotations

import dataclasses
import os
import threading
import warnings
from collections.abc import Callable, Sequence

import numba
import numpy as np

from ..errors import InputError, NearSingularWarning
from ..sim.recording import Progress, SimulationResult
from ..sim.simulation import loop_case, warn_near_singular
from .model import Scenario

__all__ = ["RunStructure", "batch_threads", "run_structure", "simulate_batch"]

#: :attr:`RunStructure.loop` of a run in the compiled loop and of one with the child in the loop.
COMPILED, COMPILED_CHILD = "compiled", "compiled, child in the loop"


@dataclasses.dataclass(frozen=True)
class RunStructure:
    """What the runs of one batch share.

    Attributes
    ----------
    loop : str
        The compiled loop that runs the scenario: ``"compiled"`` or ``"compiled, child in the loop"``.
    step : float
        The sampling period (s).
    samples : int
        Hold intervals of the run (it records ``samples + 1``).
    specialisation : tuple of str
        The numba types of the compiled case's fields (:class:`pus6.sim.compiled.CompiledCase`), by
        field: which compiled specialisation of the loop runs it.
    """

    loop: str
    step: float
    samples: int
    specialisation: tuple[str, ...]

    def difference(self, other: RunStructure) -> str:
        """What differs from ``other`` in words (``""`` if nothing does)."""
        if self.loop != other.loop:
            return f"loop {self.loop!r}, not {other.loop!r}"
        if self.step != other.step:
            return f"step {self.step:g} s, not {other.step:g} s"
        if self.samples != other.samples:
            return f"{self.samples} samples, not {other.samples}"
        for mine, theirs in zip(self.specialisation, other.specialisation):
            if mine != theirs:
                return f"compiled argument {mine}, not {theirs}"
        return ""


def run_structure(scenario: Scenario) -> RunStructure:
    """The structure of a scenario's run (:class:`RunStructure`), without running it.

    Raises
    ------
    InputError
        If the scenario runs in the Python loop (naming why), or :func:`pus6.sim.simulation.simulate`
        refuses its arguments.
    """
    if not isinstance(scenario, Scenario):
        raise InputError(f"a batch takes pus6.scenario.Scenario objects, got {type(scenario).__name__}")
    x_dot0 = scenario.initial_state[1]
    x_dot = scenario.trajectory().evaluate(0.0).x_dot if x_dot0 is None else x_dot0
    case = loop_case(scenario.plant(), scenario.controller(), np.asarray(x_dot, dtype=float), mode=scenario.mode,
                     step=scenario.step, sensing=scenario.sensing, actuation=scenario.actuation, child=scenario.child)
    if isinstance(case, str):
        raise InputError(f"scenario {scenario.name!r} runs in the Python loop ({case}); a batch runs the compiled loop")
    specialisation = tuple(f"{field.name}: {numba.typeof(getattr(case, field.name))}"
                           for field in dataclasses.fields(case))
    return RunStructure(loop=COMPILED if scenario.child is None else COMPILED_CHILD, step=float(scenario.step),
                        samples=round(scenario.duration / scenario.step), specialisation=specialisation)


def batch_threads(threads: int | None, runs: int) -> int:
    """Worker threads for ``runs`` runs: ``threads``, by default (None) one per CPU this process may use,
    never more than the runs (at least 1).

    Raises
    ------
    InputError
        For ``threads`` that is not a whole number >= 1.
    """
    if threads is None:
        threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    elif isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise InputError(f"threads must be a whole number >= 1 or None, got {threads!r}")
    return max(1, min(threads, runs))


def simulate_batch(
    scenarios: Sequence[Scenario],
    threads: int | None = None,
    progress: Progress | None = None,
    stop: Callable[[], bool] | None = None,
    return_exceptions: bool = False,
) -> list[SimulationResult | BaseException | None]:
    """The results of ``scenarios``, each equal bit for bit to its :meth:`Scenario.run` alone (module docstring).

    Parameters
    ----------
    scenarios : sequence of Scenario
        The runs; all of one :class:`RunStructure`.
    threads : int, optional
        Worker threads (:func:`batch_threads`; default one per CPU). With 1 the runs go one after
        the other in the calling thread.
    progress : callable, optional
        Called with the completed fraction (0..1) of the whole batch from time to time (from the
        worker threads, one call at a time).
    stop : callable, optional
        Polled before each run starts; once it returns True no further run starts, the runs under way
        finish and the runs not started have no result (None).
    return_exceptions : bool
        False (default): an exception of a run is raised once every other run has ended (the first
        scenario's, noting which). True: it takes the run's place in the list.

    Returns
    -------
    list of SimulationResult, None or BaseException
        One entry per scenario, in their order.

    Raises
    ------
    InputError
        For a scenario that runs in the Python loop or whose structure differs from the first's (naming
        the scenario by number and name, and what differs), or a bad ``threads``.

    Notes
    -----
    The :class:`~pus6.errors.NearSingularWarning` of a run with samples near a singularity comes once
    the batch has ended, one per such run in their order (:meth:`Scenario.run` gives it at the end of
    the run): :mod:`warnings` filters are process-wide and not thread safe, so the worker threads run
    with that warning ignored.
    """
    scenarios = list(scenarios)
    count = batch_threads(threads, len(scenarios))
    _check_structures(scenarios)
    if not scenarios:
        return []
    fractions = [0.0] * len(scenarios)
    outcomes: list[SimulationResult | BaseException | None] = [None] * len(scenarios)
    lock = threading.Lock()
    order = iter(range(len(scenarios)))

    def advance(index: int, fraction: float) -> None:
        with lock:
            fractions[index] = fraction
            if progress is not None:
                progress(sum(fractions) / len(fractions))

    def work() -> None:
        while True:
            with lock:
                index = next(order, None)
            if index is None or (stop is not None and stop()):
                return
            try:
                outcomes[index] = scenarios[index].run(progress=lambda f, i=index: advance(i, f))
            except Exception as exc:  # noqa: BLE001 - handed to the caller below
                outcomes[index] = exc

    if count == 1:
        work()
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NearSingularWarning)
            workers = [threading.Thread(target=work, name=f"pus6-batch-{n}") for n in range(count)]
            for worker in workers:
                worker.start()
            for worker in workers:
                worker.join()
        for scenario, outcome in zip(scenarios, outcomes):
            if isinstance(outcome, SimulationResult) and outcome.near_singular_samples:
                warn_near_singular(outcome, scenario.plant())
    return outcomes if return_exceptions else _raised(scenarios, outcomes)


def _check_structures(scenarios: list[Scenario]) -> None:
    """Refuse scenarios that run in the Python loop or whose structure differs from the first's."""
    first = None
    for index, scenario in enumerate(scenarios):
        try:
            structure = run_structure(scenario)
        except InputError as exc:
            raise InputError(f"scenario {index} of the batch: {exc}") from None
        first = first or structure
        different = structure.difference(first)
        if different:
            raise InputError(f"scenario {index} of the batch ({scenario.name!r}) does not share the structure of "
                             f"scenario 0 ({scenarios[0].name!r}): {different}")


def _raised(scenarios: list[Scenario], outcomes: list) -> list[SimulationResult | None]:
    """``outcomes``, or the first exception among them raised (noting its scenario)."""
    for index, (scenario, outcome) in enumerate(zip(scenarios, outcomes)):
        if isinstance(outcome, BaseException):
            outcome.add_note(f"in scenario {index} of the batch ({scenario.name!r})")
            raise outcome
    return outcomes

