"""Driving the compiled loop of a run with the child in the loop: chunks, inputs, hand-over.

:func:`run_compiled_child` runs the samples of a :class:`pus6.sim.child_run.ChildRun` in chunks through
:func:`pus6.sim.compiled.child.run_child_samples` (through :class:`~pus6.sim.compiled.entry.TypedCall`),
as :func:`pus6.sim.compiled.runner.run_compiled` runs a run without the child: per chunk the stop request,
the disturbance and the e-stop at the sample times (evaluated by their own code), the noise of the encoders and of the F/T sensor (drawn from their own
generators, :class:`~pus6.sim.compiled.carry.GeneratorNoise`); afterwards the recorder's count, the
observer and progress. The normative gait on its clock, the child's wanted gait and strength, its phase
and the normative gait's ramp are those the run evaluated once for the whole run.

Where the compiled loop stops before a sample (a failure, a stop, a trip of the interaction-force limit
there), the rest of the run goes to the Python loop (``handover``) with the state at that sample and the
run's objects (encoder chain, F/T sensor, assistance, phase estimator, noise generators) put back there.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..._native import kernels as native
from ...interaction.assistance import SQUARE
from ...interaction.coupled import CHILD_SIGNALS
from ..child_run import ChildRun, ChildState
from ..recording import SimulationResult
from .adapter import CompiledCase
from .carry import Carry, EncoderNoise, GeneratorNoise
from .child import CHILD_CARRIED, CHILD_INPUTS, CHILD_SCALARS, REGRID, run_child_samples
from .entry import TypedCall
from .loop import HAND_OVER, RECORDED
from .runner import chunk_samples, chunk_wrenches, note_samples, record_rows

__all__ = ["ChildHandover", "run_compiled_child"]

#: ``handover(k, state)``: the Python loop from sample ``k`` with the state there (:mod:`pus6.sim.child_loop`).
ChildHandover = Callable[[int, ChildState], SimulationResult]


def _parameters(run: ChildRun) -> tuple:
    """The child's parameters of :func:`~pus6.sim.compiled.child.run_child_samples` (its ``child`` but the
    carried state and the record's rows)."""
    coupling, assistance, sensor = run.coupling, run.assistance, run.sensor
    estimator = assistance.estimator
    gait = assistance.normative_gait
    mean = np.asarray(gait.mean, dtype=float) if estimator is not None else np.zeros(6)
    weights = estimator.weights if estimator is not None else np.zeros(6)
    mass, stiffness, damping, sag = coupling.child.kernel_arguments()
    vectors = np.array([coupling.harness.k, coupling.harness.d, mass, stiffness, damping, sag, sensor.std,
                        assistance.compliance, mean, weights])
    limit = math.inf if coupling.force_limit is None else float(coupling.force_limit)
    rules = np.array([assistance.mode_code, float(estimator is not None), sensor.gain, limit, assistance.stride_time,
                      estimator.k_phase if estimator is not None else 0.0,
                      estimator.k_frequency if estimator is not None else 0.0, SQUARE,
                      float(coupling.assistance.force_source == "estimate")])
    series = estimator.series if estimator is not None else (np.zeros((1, 6)), np.zeros((1, 6)), np.zeros(1),
                                                              np.zeros(1))
    times = np.arange(run.n_samples + 1) * run.h
    phase = np.full(times.shape, np.nan) if run.child_phase is None else run.child_phase
    ramp = gait.ramp(times) if estimator is not None else (np.zeros_like(times),) * 3
    per_sample = np.ascontiguousarray(np.stack([phase, *ramp], axis=1), dtype=float)
    return (vectors, rules, assistance.vectors, assistance.law, series, run.wanted.stacked, run.wanted.strength,
            per_sample)


def _child_carry(run: ChildRun, start: ChildState) -> tuple[np.ndarray, np.ndarray]:
    """:data:`~pus6.sim.compiled.child.CHILD_CARRIED` and :data:`~pus6.sim.compiled.child.CHILD_SCALARS` at
    the start (sample 0)."""
    assistance = run.assistance
    rows = np.zeros((len(CHILD_CARRIED), 6))
    for name, value in (("y", start.y), ("y_dot", start.y_dot), ("y_free", start.y_free),
                        ("y_free_dot", start.y_free_dot), ("x_r", assistance.x_r), ("x_r_dot", assistance.x_r_dot),
                        ("dq_hat", start.dq_hat)):
        rows[CHILD_CARRIED.index(name)] = value
    estimator = assistance.estimator
    scalars = np.array([assistance.gain, 0.0 if estimator is None else estimator.phase,
                        0.0 if estimator is None else estimator.frequency])
    return rows, scalars


def run_compiled_child(case: CompiledCase, run: ChildRun, start: ChildState,
                       handover: ChildHandover) -> SimulationResult:
    """The run (see the module docstring) from sample 0 in the state ``start``.

    Parameters
    ----------
    case : CompiledCase
        The run's plant, controller, sensing and supervisor as arrays (ideal actuators).
    run : ChildRun
        The run's objects.
    start : ChildState
        The state at ``t = 0``.
    handover : ChildHandover
        The Python loop from a given sample.
    """
    recorder, h, total = run.recorder, run.h, run.n_samples + 1
    rows, kappas = record_rows(recorder, RECORDED), np.full(total, np.nan)
    carry = Carry.start(case, start.x, start.x_dot, run.sensing)
    state, scalars = _child_carry(run, start)
    child = (state, scalars, *_parameters(run), record_rows(recorder, CHILD_SIGNALS))
    same = bool(np.array_equal(case.model[0], case.plant[0]))
    arguments = (case.plant, case.model, case.exact, case.tolerances,
                 (case.law, case.gains, case.flag, case.force_limit, case.limited), case.sensing, case.home,
                 case.supervisor, same, case.drives)
    substeps = 0  # the drives' substep count of the grid of the wanted gait; 0 until the loop names it
    encoder_noise, force_noise = EncoderNoise(run.sensing), GeneratorNoise(run.sensor)
    clock, chunk, kernels = run.clock, chunk_samples(total), native.kernel_addresses(case.exact)
    samples, timing = TypedCall(run_child_samples), (run.n_samples, h, run.limit)
    k = 0
    while k < total:
        failure = recorder.interrupted()
        if failure:
            return run.result(failure, carry.controller_state(case))
        end = min(total, k + chunk)
        wrenches, estops = chunk_wrenches(run.disturbance, run.controller if case.supervised else None, k, end, h)
        stop = k + estops.shape[0]
        inputs = np.empty((len(CHILD_INPUTS), stop - k, 6))
        inputs[0], inputs[1], inputs[2] = clock.x[k:stop], clock.x_dot[k:stop], clock.x_ddot[k:stop]
        inputs[3], inputs[4], inputs[5] = wrenches[: stop - k], encoder_noise.draw(stop - k), force_noise.draw(stop - k)
        reached, status, needed = samples(
            k, stop, timing, inputs, estops, carry.rows, carry.status, carry.ring,
            recorder.time, recorder.block, rows, kappas, arguments, (*child, _grid(run, substeps, k, stop)), kernels,
        )
        note_samples(recorder, kappas, k, reached, float(case.tolerances[2]))
        if run.progress is not None:
            run.progress(max(0, reached - 1) / max(1, run.n_samples))
        if status == HAND_OVER or reached < end:
            encoder_noise.rewind(reached - k)
            force_noise.rewind(reached - k)
            if status != REGRID:
                return _hand_over(handover, reached, run, case, carry, state, scalars)
            substeps = needed  # the chunk stopped at a new substep count: go on with its grid
        k = reached
    return run.result("", carry.controller_state(case))


def _grid(run: ChildRun, substeps: int, k: int, stop: int) -> tuple[int, int, np.ndarray, np.ndarray]:
    """The ``substep`` entry of :func:`~pus6.sim.compiled.child.run_child_samples`' ``child``: the wanted gait on the
    grid of ``substeps`` of the drives for samples ``k .. stop - 1`` (those before the run's last), or an
    empty grid (without drives, or before the loop named the count: it then stops at once with :data:`REGRID`)."""
    last = min(stop, run.n_samples)
    if run.substep_gait is None or substeps == 0 or last <= k:
        return 0, k, np.zeros((1, 3, 6)), np.zeros(1)
    return (substeps, k, *run.substep_gait.span(substeps, k, last))


def _hand_over(handover: ChildHandover, k: int, run: ChildRun, case: CompiledCase, carry: Carry, state: np.ndarray,
               scalars: np.ndarray) -> SimulationResult:
    """The Python loop from sample ``k``, the run's objects put where the compiled loop left them."""
    carry.hand_over(k, run.sensing, run.drives)
    row = dict(zip(CHILD_CARRIED, state.copy(), strict=True))
    value = dict(zip(CHILD_SCALARS, scalars.tolist(), strict=True))
    run.sensor.resume(None if k == 0 else row["reading"])
    assistance = run.assistance
    assistance.x_r, assistance.x_r_dot, assistance.gain = row["x_r"], row["x_r_dot"], value["gain"]
    if assistance.estimator is not None:
        assistance.estimator.phase, assistance.estimator.frequency = value["phase"], value["frequency"]
    resumed = ChildState(carry["x"].copy(), carry["x_dot"].copy(), row["y"], row["y_dot"], row["y_free"],
                         row["y_free_dot"], carry.controller_state(case), row["dq_hat"])
    return handover(k, resumed)

