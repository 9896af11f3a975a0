"""Driving the compiled loop: chunks, reference and wrench samples, record, interrupt, progress.

:func:`run_compiled` runs a sampled run in chunks of :func:`chunk_samples` samples. Before
each chunk it polls the stop request (:mod:`pus6.sim.interrupt`) and evaluates the trajectory at
the chunk's sample times (one vectorised :meth:`pus6.inputs.trajectories.Trajectory.evaluate`) and
the disturbance at each of them (its own ``__call__``); the chunk itself runs in
:func:`pus6.sim.compiled.loop.run_samples`. After each chunk it updates the recorder's count and
condition-number statistics, passes the new samples to the observer and reports progress.

Where the compiled loop stops before a sample (an error or divergence there, see
:mod:`pus6.sim.compiled.loop`), or the trajectory or the disturbance cannot be evaluated, the rest
of the run goes to the Python loop (``handover``) with the state at that sample, so failures
are found and worded exactly as without the compiled loop.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
from numba.core.errors import NumbaExperimentalFeatureWarning

from ...control import Controller
from ...errors import Pus6Error
from ...inputs import disturbances
from ...inputs.trajectories import Trajectory
from ..recording import SIGNALS, Disturbance, Progress, Recorder, SimulationResult
from . import native
from .adapter import CompiledCase
from .loop import HAND_OVER, run_samples

# numba calls the call of a first-class function (the kind's sample function, CompiledCase.law)
# "experimental" on every run_samples call; the feature is what the loop is built on.
warnings.filterwarnings("ignore", category=NumbaExperimentalFeatureWarning, module=r"numba\b")

__all__ = ["run_compiled", "chunk_samples", "Handover", "CHUNK_LIMIT"]

#: Most samples per compiled chunk: at about 50 us per sample a chunk lasts at most 0.1 s, the
#: delay of a stop request.
CHUNK_LIMIT = 2000

#: ``handover(k, x, x_dot, state)``: the Python loop from sample ``k`` with the plant state and
#: the controller's internal state there, recording into the same recorder.
Handover = Callable[[int, np.ndarray, np.ndarray, np.ndarray], SimulationResult]


def chunk_samples(total: int) -> int:
    """Samples per chunk for a run of ``total`` samples: a hundredth of the run (the progress
    granularity of the Python loop), at most :data:`CHUNK_LIMIT`."""
    return max(1, min(CHUNK_LIMIT, total // 100))


def run_compiled(
    case: CompiledCase,
    trajectory: Trajectory,
    disturbance: Disturbance,
    x: np.ndarray,
    x_dot: np.ndarray,
    n_samples: int,
    h: float,
    substeps: int,
    divergence_limit: float,
    progress: Progress | None,
    recorder: Recorder,
    controller: Controller,
    handover: Handover,
) -> SimulationResult:
    """A sampled run through the compiled loop (see the module docstring).

    Parameters
    ----------
    case : CompiledCase
        Plant and controller (:func:`pus6.sim.compiled.adapter.compiled_case`).
    trajectory : Trajectory
        Desired motion.
    disturbance : callable
        ``wrench = disturbance(t)`` (N, N m).
    x, x_dot : numpy.ndarray, shape (6,)
        Initial state (m, rad; m/s, rad/s).
    n_samples : int
        Hold intervals; the run records samples ``0 .. n_samples``.
    h : float
        Sampling period (s).
    substeps : int
        RK4 steps per interval.
    divergence_limit : float
        Largest pose error (m or rad).
    progress : callable, optional
        Called with the completed fraction after each chunk.
    recorder : Recorder
        The run's record (its observer and stop request are used).
    controller : Controller
        The run's controller, for the result's ``controller`` text.
    handover : Handover
        The Python loop from a given sample.

    Returns
    -------
    SimulationResult
    """
    total = n_samples + 1
    record = tuple(recorder.signals[name] for name in SIGNALS)
    kappas = np.full(total, np.nan)
    warning = float(case.tolerances[2])
    state = case.initial_state.copy()
    x, x_dot = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(x_dot, dtype=float)
    chunk = chunk_samples(total)
    kernels = native.kernel_addresses(case.exact)
    k = 0
    while k < total:
        failure = recorder.interrupted()
        if failure:
            return recorder.result("sampled", h, controller, failure)
        end = min(total, k + chunk)
        try:
            sample = trajectory.evaluate(np.arange(k, end) * h)
        except Pus6Error:
            return handover(k, x, x_dot, state[: case.n_states])  # the Python loop raises it at its sample
        wrenches = _wrenches(disturbance, k, end, h)
        stop = k + wrenches.shape[0]
        reference = tuple(np.ascontiguousarray(v[: stop - k]) for v in sample)
        reached, status, x, x_dot, state = run_samples(
            k, stop, n_samples, h, substeps, divergence_limit, x, x_dot, state, reference, wrenches,
            recorder.time, record, kappas, case.plant, case.model, case.exact, case.tolerances, case.law,
            case.gains, case.flag, case.force_limit, case.limited, kernels,
        )
        _note_samples(recorder, kappas, k, reached, warning)
        if progress is not None:
            progress(max(0, reached - 1) / max(1, n_samples))
        if status == HAND_OVER or reached < end:
            return handover(reached, x, x_dot, state[: case.n_states])
        k = reached
    return recorder.result("sampled", h, controller, "")


def _wrenches(disturbance: Disturbance, k0: int, k1: int, h: float) -> np.ndarray:
    """The wrenches (N, N m) at samples ``k0 .. k1 - 1``, shape (k1 - k0, 6), cut short before
    the first sample whose wrench cannot be evaluated or is not 6 numbers (the Python loop
    meets that sample and reports it as it does)."""
    if isinstance(disturbance, disturbances.Disturbance):
        try:
            return np.ascontiguousarray(disturbance.at_times(np.arange(k0, k1) * h), dtype=float)
        except Exception:  # noqa: BLE001 - some sample fails: find it one time at a time below
            pass
    out = np.empty((k1 - k0, 6))
    for j, k in enumerate(range(k0, k1)):
        try:
            wrench = np.asarray(disturbance(k * h), dtype=float)
        except Exception:  # noqa: BLE001 - re-raised or reported by the Python loop at this sample
            return out[:j]
        if wrench.shape != (6,):
            return out[:j]
        out[j] = wrench
    return out


def _note_samples(recorder: Recorder, kappas: np.ndarray, k0: int, k1: int, warning: float) -> None:
    """Samples ``k0 .. k1 - 1`` were recorded: the recorder's count, worst condition number and
    near-singular count as :meth:`Recorder.note_condition` keeps them, and the observer."""
    recorder.count = k1
    block = kappas[k0:k1]
    if block.size:
        j = int(np.argmax(block))
        if recorder.max_condition is None or not block[j] <= recorder.max_condition:
            recorder.max_condition, recorder.max_condition_time = float(block[j]), float(recorder.time[k0 + j])
        recorder.near_singular += int(np.count_nonzero(block > warning))
    if recorder.observer is not None:
        for k in range(k0, k1):
            recorder.observer(float(recorder.time[k]), {name: arr[k] for name, arr in recorder.signals.items()})
