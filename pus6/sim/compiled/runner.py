"""Driving the compiled loop: chunks, their inputs, record, interrupt, hand-over, progress.

:func:`run_compiled` runs a sampled run in chunks of :func:`chunk_samples` samples. Before
each chunk it polls the stop request (:mod:`pus6.sim.interrupt`) and takes the trajectory at
the chunk's sample times (:class:`References`: one vectorised
:meth:`pus6.inputs.trajectories.Trajectory.evaluate` for up to :data:`CHUNK_LIMIT` samples), the
disturbance at each of them (its own ``__call__``) and a supervisor's e-stop (its ``estop_time``,
or its callable at each time), and draws the encoders' noise of the chunk from their generator;
the chunk itself runs in :func:`pus6.sim.compiled.loop.run_samples` (called through
:class:`~pus6.sim.compiled.entry.TypedCall`: its arguments typed once per run, not per chunk). After
each chunk it updates the recorder's count and condition-number statistics, passes the new samples
to the observer and reports progress.

Where the compiled loop stops before a sample (an error or divergence there, see
:mod:`pus6.sim.compiled.loop`), or the trajectory, the disturbance or the e-stop cannot be
evaluated, the rest of the run goes to the Python loop (``handover``) with the state at that
sample, the encoder chain, its noise generator and the drives put back there
(:mod:`pus6.sim.compiled.carry`), so failures are found and worded exactly as without the compiled loop.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
from numba.core.errors import NumbaExperimentalFeatureWarning

from ..._native import kernels as native
from ...control import Controller
from ...errors import Pus6Error
from ...hardware.actuation import Drives
from ...hardware.sensing import Sensing
from ...inputs import disturbances
from ...inputs.trajectories import Trajectory
from ...safety import Supervised
from ..recording import Disturbance, Progress, Recorder, SimulationResult
from .adapter import CompiledCase
from .carry import Carry, EncoderNoise
from .entry import TypedCall
from .loop import HAND_OVER, INPUTS, RECORDED, run_samples

# numba calls the call of a first-class function (the kind's sample function, CompiledCase.law)
# "experimental" on every run_samples call; the feature is what the loop is built on.
warnings.filterwarnings("ignore", category=NumbaExperimentalFeatureWarning, module=r"numba\b")

__all__ = [
    "run_compiled", "chunk_samples", "chunk_wrenches", "note_samples", "record_rows", "Handover", "References", "CHUNK_LIMIT",
    "CHUNK_MIN",
]

#: Most samples per compiled chunk: at about 50 us per sample a chunk lasts at most 0.1 s, the
#: delay of a stop request.
CHUNK_LIMIT = 2000
#: Fewest samples per compiled chunk (unless the run is shorter): each chunk costs its evaluation of the
#: trajectory and numba's typing of the call, about 0.5 ms, a tenth of a 10-s run's wall time in
#: chunks of a hundredth of the run.
CHUNK_MIN = 500

#: ``handover(k, x, x_dot, state)``: the Python loop from sample ``k`` with the plant state and
#: the controller's internal state there, recording into the same recorder.
Handover = Callable[[int, np.ndarray, np.ndarray, np.ndarray], SimulationResult]


def chunk_samples(total: int) -> int:
    """Samples per chunk for a run of ``total`` samples: a hundredth of the run (the progress
    granularity of the Python loop), at least :data:`CHUNK_MIN` (or the whole run) and at most
    :data:`CHUNK_LIMIT`."""
    return max(1, min(CHUNK_LIMIT, total, max(CHUNK_MIN, total // 100)))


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
    sensing: Sensing | None = None,
    drives: Drives | None = None,
) -> SimulationResult:
    """A sampled run through the compiled loop (see the module docstring).

    Parameters
    ----------
    case : CompiledCase
        Plant, controller, sensing and drives (:func:`pus6.sim.compiled.adapter.compiled_case`).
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
        RK4 steps per interval of ideal actuators.
    divergence_limit : float
        Largest pose error (m or rad).
    progress : callable, optional
        Called with the completed fraction after each chunk.
    recorder : Recorder
        The run's record (its observer and stop request are used).
    controller : Controller
        The run's controller, for the result's ``controller`` text, a supervisor's e-stop and event.
    handover : Handover
        The Python loop from a given sample.
    sensing : Sensing, optional
        The run's encoder chain (started), whose generator draws the noise; None for ideal sensing.
    drives : Drives, optional
        The run's drives; None for ideal actuators.

    Returns
    -------
    SimulationResult
    """
    total = n_samples + 1
    rows = record_rows(recorder, RECORDED)
    kappas = np.full(total, np.nan)
    warning = float(case.tolerances[2])
    carry = Carry.start(case, x, x_dot, sensing)
    noise = EncoderNoise(sensing)
    chunk = chunk_samples(total)
    kernels = native.kernel_addresses(case.exact)
    samples, references = TypedCall(run_samples), References(trajectory, h, total)
    k = 0
    while k < total:
        failure = recorder.interrupted()
        if failure:
            return _result(recorder, h, controller, failure, case, carry)
        end = min(total, k + chunk)
        inputs = _chunk_inputs(references, disturbance, controller if case.supervised else None, k, end, h)
        if inputs is None:
            return _hand_over(handover, k, carry, case, sensing, drives)  # the Python loop raises it at its sample
        signals, estops = inputs
        stop = k + estops.shape[0]
        signals[-1] = noise.draw(stop - k)
        reached, status = samples(
            k, stop, n_samples, h, substeps, divergence_limit, signals, estops, carry.rows, carry.status, carry.ring,
            recorder.time, recorder.block, rows, kappas, case.plant, case.model, case.exact, case.tolerances,
            case.law, case.gains, case.flag, case.force_limit, case.limited, case.sensing, case.home, case.drives,
            case.supervisor, kernels,
        )
        note_samples(recorder, kappas, k, reached, warning)
        if progress is not None:
            progress(max(0, reached - 1) / max(1, n_samples))
        if status == HAND_OVER or reached < end:
            noise.rewind(reached - k)
            return _hand_over(handover, reached, carry, case, sensing, drives)
        k = reached
    return _result(recorder, h, controller, "", case, carry)


def record_rows(recorder: Recorder, names) -> np.ndarray:
    """The row of :attr:`Recorder.block` of each signal of ``names`` (-1 for one not recorded), int64."""
    recorded = list(recorder.signals)
    return np.array([recorded.index(name) if name in recorded else -1 for name in names], dtype=np.int64)


def _hand_over(handover: Handover, k: int, carry: Carry, case: CompiledCase, sensing: Sensing | None,
               drives: Drives | None) -> SimulationResult:
    """The Python loop from sample ``k``, the run's Python objects put where the compiled loop left them."""
    carry.hand_over(k, sensing, drives)
    return handover(k, carry["x"].copy(), carry["x_dot"].copy(), carry.controller_state(case))


def _result(recorder: Recorder, h: float, controller: Controller, failure: str, case: CompiledCase,
            carry: Carry) -> SimulationResult:
    """The run's result as the Python loop makes it (a supervisor's event included)."""
    result = recorder.result("sampled", h, controller, failure)
    if case.supervised:
        result.supervised, result.supervisor_event = True, controller.event(carry.controller_state(case))
    return result


class References:
    """The trajectory at a run's sample times ``k h``, evaluated (one vectorised
    :meth:`~pus6.inputs.trajectories.Trajectory.evaluate`) for :data:`CHUNK_LIMIT` samples at a time and
    handed out chunk by chunk: fewer numpy calls per sample than one evaluation per chunk (a measured
    gait's Fourier series: 2.4 µs per sample in evaluations of 500 samples, 1.3 µs in evaluations of
    2,000), the same values (each depends on its own time only, as the Python loop evaluating one time
    at a time relies on).

    Parameters
    ----------
    trajectory : Trajectory
        The desired motion.
    h : float
        Sampling period (s).
    total : int
        Samples of the run.
    """

    def __init__(self, trajectory: Trajectory, h: float, total: int) -> None:
        self._trajectory, self._h, self._total = trajectory, h, total
        self._start = self._stop = 0
        self._values: tuple[np.ndarray, np.ndarray, np.ndarray] = ()

    def at(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``(x_d, x_d_dot, x_d_ddot)`` at samples ``k0 .. k1 - 1`` (m, rad and rates; (k1 - k0, 6) each),
        None if the trajectory cannot be evaluated there. Where the block from ``k0`` cannot be, only
        these samples are evaluated (so a failure further on counts at its own chunk, as before)."""
        if not self._start <= k0 <= k1 <= self._stop:
            try:
                self._values = self._evaluate(k0, min(self._total, max(k1, k0 + CHUNK_LIMIT)))
                self._start, self._stop = k0, k0 + self._values[0].shape[0]
            except Pus6Error:
                try:
                    return self._evaluate(k0, k1)
                except Pus6Error:
                    return None
        i, j = k0 - self._start, k1 - self._start
        return self._values[0][i:j], self._values[1][i:j], self._values[2][i:j]

    def _evaluate(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        sample = self._trajectory.evaluate(np.arange(k0, k1) * self._h)
        return sample.x, sample.x_dot, sample.x_ddot


def _chunk_inputs(
    references: References, disturbance: Disturbance, supervised: Supervised | None, k0: int, k1: int, h: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """``(signals, estops)`` at samples ``k0 .. k1 - 1``: the rows of
    :data:`~pus6.sim.compiled.loop.INPUTS` but the noise (left to the caller), shape (5, n, 6), and the
    e-stop input, cut short before the first sample whose wrench or e-stop cannot be evaluated;
    None if the trajectory cannot be."""
    sample = references.at(k0, k1)
    if sample is None:
        return None
    wrenches, estops = chunk_wrenches(disturbance, supervised, k0, k1, h)
    n = estops.shape[0]
    signals = np.empty((len(INPUTS), n, 6))
    signals[0], signals[1], signals[2], signals[3] = sample[0][:n], sample[1][:n], sample[2][:n], wrenches[:n]
    return signals, estops


def chunk_wrenches(
    disturbance: Disturbance, supervised: Supervised | None, k0: int, k1: int, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(wrenches, estops)`` at samples ``k0 .. k1 - 1``: the disturbance's wrench (N, N m), shape (n, 6)
    or longer, and the e-stop input (1.0 pressed), shape (n,), with ``n`` cut short before the first
    sample whose wrench or e-stop cannot be evaluated (the Python loop meets it there)."""
    wrenches = _wrenches(disturbance, k0, k1, h)
    return wrenches, _estops(supervised, k0, k0 + wrenches.shape[0], h)


def _estops(supervised: Supervised | None, k0: int, k1: int, h: float) -> np.ndarray:
    """The e-stop input (1.0 pressed, else 0.0) at samples ``k0 .. k1 - 1``
    (:meth:`pus6.safety.Supervised.estop_pressed`), cut short before the first sample whose
    e-stop callable raises (the Python loop meets that sample and raises it)."""
    times = np.arange(k0, k1) * h
    if supervised is None:
        return np.zeros(k1 - k0)
    if supervised.estop is None:
        at = supervised.limits.estop_time
        return np.zeros(k1 - k0) if at is None else (times >= at - 1e-12).astype(float)
    out = np.empty(k1 - k0)
    for j, t in enumerate(times.tolist()):
        try:
            out[j] = 1.0 if supervised.estop_pressed(t) else 0.0
        except Exception:  # noqa: BLE001 - re-raised by the Python loop at this sample
            return out[:j]
    return out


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


def note_samples(recorder: Recorder, kappas: np.ndarray, k0: int, k1: int, warning: float) -> None:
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
