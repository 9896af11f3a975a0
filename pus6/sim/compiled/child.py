"""The sampled loop with the child in the loop (:mod:`pus6.sim.child_loop`) as one compiled function.

:func:`run_child_samples` runs samples ``k0 .. k1 - 1`` of such a run in numba, in the order of the
Python loop: the harness's wrench on the platform (:mod:`pus6.interaction.kernels`) and the F/T
sensor's reading (its noise drawn beforehand by the sensor's own generator), the encoder chain
(:func:`pus6.sim.compiled.stages.measure`), the interaction force (from the reading, or from the law's
disturbance estimate with ``force_source = "estimate"``) and the child's estimated pose, the assistance (:mod:`pus6.interaction.assistance_kernels`: the normative gait on its
clock or at the phase of the oscillator, the admittance, the assist-as-needed gain), the divergence
check, the controller's sample under the supervisor (:func:`~pus6.sim.compiled.stages.control`), the
record of the platform's signals (with the harness in ``wrench``; under drives theirs too) and of
:data:`~pus6.interaction.coupled.CHILD_SIGNALS`, then the coupled RK4 step of platform and child (under
drives their substeps, :func:`pus6.interaction.kernels.coupled_drive_rk4`, the child's wanted gait on their
grid from :class:`pus6.interaction.coupled.SubstepGait`) and the step of the child without robot. The
pieces around the plant are those of :func:`pus6.sim.compiled.loop.run_samples`.

Where the Python loop would fail or stop, and at the first sample whose measured interaction force is
beyond the limit (the supervisor's ``interaction`` trip, worded by
:class:`pus6.interaction.limit.InteractionLimit`), :func:`run_child_samples` stops *before* that
sample and returns its index, the carried state as it was at its start; the Python loop goes on from
there (:mod:`pus6.sim.compiled.child_runner`). Under drives, a sample whose substep count is not that of
the chunk's grid of the wanted gait stops the chunk before it too (:data:`REGRID`, with the count it
needs), and the runner goes on from there with that grid.
"""

from __future__ import annotations

import math

import numpy as np

from ..._jit import borrowed, njit, njit_inline
from ..._native.kernels import KERNELS
from ...hardware import actuation_kernels as drives_kernels
from ...interaction import assistance_kernels as assist
from ...interaction.kernels import (
    coupled_drive_rk4,
    coupled_rk4_from,
    coupled_rk4_native,
    free_child_rk4,
    harness_force,
    held_child_rk4,
    interaction_force,
    own_effort,
    platform_wrench,
)
from ...model.dynamics import TWIST_TERMS_SIZE, all_finite
from ...model.small_linalg import inner
from . import c_call, stages
from .loop import (
    CARRIED,
    HAND_OVER,
    INPUTS,
    RAN_THROUGH,
    _acceleration_and_uncertainty,
    _braked,
    _commit,
    _conditioning_ok,
    _drive_stop,
    _drives_at_sample,
    _drives_command,
    _exceeds,
    _held_at_sample,
    _model_works,
    _record,
    held_lag,
    measured,
    sample_start,
)

__all__ = ["CHILD_CARRIED", "CHILD_INPUTS", "CHILD_RULES", "CHILD_SCALARS", "CHILD_VECTORS", "REGRID",
           "run_child_samples"]

#: :func:`run_child_samples` stopped before a sample whose drives take another substep count than the
#: chunk's grid of the wanted gait (the count it needs is returned beside it).
REGRID = 2

#: The rows of the child's carried state: child, child without robot, the admittance's reference, the
#: law's estimate of the previous sample, the F/T sensor's reading.
CHILD_CARRIED = ("y", "y_dot", "y_free", "y_free_dot", "x_r", "x_r_dot", "dq_hat", "reading")
#: The carried scalars: the assist-as-needed gain (-), the oscillator's phase (cycles) and cadence (cycles/s).
CHILD_SCALARS = ("gain", "phase", "frequency")
#: The rows of ``inputs``: those of :data:`pus6.sim.compiled.loop.INPUTS`, then the F/T sensor's noise (-).
CHILD_INPUTS = (*INPUTS, "force_noise")
#: The rows of the child's parameter vectors, each (6,).
CHILD_VECTORS = ("harness_k", "harness_d", "mass", "stiffness", "damping", "sag", "sensor_std", "compliance", "mean",
                 "weights")
#: The child's scalar parameters: mode code, sync (1.0), the sensor's low-pass gain, the interaction-force
#: limit (N, inf without), the stride time (s), the oscillator's gains, the exponent 2.0 of ``nu**2``, the
#: interaction force's source (1.0: the law's disturbance estimate, 0.0: the F/T sensor).
CHILD_RULES = ("mode", "sync", "sensor_gain", "force_limit", "stride_time", "k_phase", "k_frequency", "square",
               "estimate")

_X, _X_DOT, _STATE, _POSE, _RATE, _LAG, _WORK, _LOSS, _STOP_X = (CARRIED.index(name) for name in (
    "x", "x_dot", "state", "pose", "rate", "lag", "work", "loss", "stop_pose"))
_X_D, _X_D_DOT, _X_D_DDOT, _WRENCH, _NOISE, _FORCE_NOISE = range(len(CHILD_INPUTS))
_Y, _Y_DOT, _Y_FREE, _Y_FREE_DOT, _XR, _XR_DOT, _DQ_HAT, _READING = range(len(CHILD_CARRIED))
_GAIN, _PHASE, _FREQUENCY = range(len(CHILD_SCALARS))
_HK, _HD, _MASS, _STIFFNESS, _DAMPING, _SAG, _STD, _COMPLIANCE, _MEAN, _WEIGHTS = range(len(CHILD_VECTORS))
_MODE, _SYNC, _SENSOR_GAIN, _LIMIT, _STRIDE, _K_PHASE, _K_FREQUENCY, _SQUARE, _ESTIMATE = range(len(CHILD_RULES))
_POSITION = assist.MODE_CODES["position"]
_COUPLED_SUBSTEP = KERNELS.index("loop_coupled_drive_substep")
_COUPLED_STEP = KERNELS.index("loop_coupled_step")


@njit_inline
def _ready(k, first, carry, status, inputs, j, child, scalars, plant_packed, model_packed, exact, tolerances, same):
    """Whether sample ``k`` (row ``j`` of the chunk) starts from finite inputs and state and a pose that
    passes the checks (the plant's at the chunk's ``first`` sample, the previous step's end check otherwise;
    the model's if its geometry differs)."""
    if not (all_finite(carry[_X]) and all_finite(carry[_X_DOT]) and all_finite(carry[_STATE])
            and all_finite(status) and all_finite(scalars)):
        return False
    for i in range(child.shape[0]):
        if not all_finite(child[i]):
            return False
    for i in range(_WRENCH + 1):
        if not all_finite(inputs[i, j]):
            return False
    x = carry[_X]
    if k == first and not stages.pose_ok(x, plant_packed, exact, tolerances):
        return False
    return same or stages.pose_ok(x, model_packed, exact, tolerances)


@njit_inline
def _normative(k, t, j, inputs, y_est, scalars, vectors, rules, series, per_sample, h):
    """The normative reference at sample ``k`` (:meth:`pus6.interaction.Assistance.normative`): the clock's
    (``inputs``) or, with sync, the gait at the oscillator's phase, which then advances. Returns
    ``(x_n, x_n_dot, x_n_ddot, robot_phase, cadence, phase, frequency)``: the phase and cadence recorded,
    the oscillator's after the sample."""
    phase, nu = scalars[_PHASE], scalars[_FREQUENCY]
    if rules[_SYNC] < 0.5:
        robot_phase, cadence = assist.clock_phase(t, rules[_STRIDE])
        return inputs[_X_D, j], inputs[_X_D_DOT, j], inputs[_X_D_DDOT, j], robot_phase, cadence, phase, nu
    x_n, x_n_dot, x_n_ddot, next_phase, next_nu = assist.synchronised_normative(
        phase, nu, y_est, vectors[_MEAN], per_sample[k, 1], per_sample[k, 2], per_sample[k, 3], series[0], series[1],
        series[2], series[3], vectors[_WEIGHTS], rules[_K_PHASE], rules[_K_FREQUENCY], rules[_SQUARE], h)
    return x_n, x_n_dot, x_n_ddot, phase, nu, next_phase, next_nu


@njit_inline
def _reference(x_n, x_n_dot, x_n_ddot, y_est, force, child, scalars, rules, admittance, law):
    """The inner loop's reference (:meth:`pus6.interaction.Assistance.reference`) and the mode's state after
    the sample: ``(x_r, x_r_dot, x_r_ddot, next_x_r, next_x_r_dot, gain)``."""
    mode = int(rules[_MODE])
    if mode == _POSITION:
        return x_n, x_n_dot, x_n_ddot, child[_XR], child[_XR_DOT], scalars[_GAIN]
    x_r, x_r_dot, x_r_ddot, gain = assist.reference_step(mode, scalars[_GAIN], child[_XR], child[_XR_DOT], x_n,
                                                         x_n_dot, y_est, force, admittance, law)
    return x_r, x_r_dot, x_r_ddot, x_r, x_r_dot, gain


@njit_inline
def _within_limit(reading, limit) -> bool:
    """Whether the measured force's magnitude (N, as ``numpy.linalg.norm``) is not beyond ``limit``."""
    force = reading[:3]
    return not math.sqrt(inner(force, force)) > limit


@njit_inline
def _steps(k, n_samples, h, x, x_dot, x_ddot, child, tau, wrench, wanted, strength, vectors, plant, exact, tolerances,
           native, buffers):
    """``(ok, x, x_dot, y, y_dot)`` at the next sample: the coupled RK4 step
    (:func:`pus6.interaction.coupled.coupled_step`, ``ok`` False where it fails; its first stage from the
    recorded acceleration ``x_ddot``; by the generated C of ``native`` where there is some); the state itself
    after the last sample."""
    y, y_dot = child[_Y], child[_Y_DOT]
    if k >= n_samples:
        return True, x, x_dot, y, y_dot
    stage, s = wanted[2 * k : 2 * k + 3], strength[2 * k : 2 * k + 3]
    body = (vectors[_HK], vectors[_HD], vectors[_MASS], vectors[_STIFFNESS], vectors[_DAMPING], vectors[_SAG])
    if native[_COUPLED_STEP] != 0:
        x_end, v_end, y_end, w_end = coupled_rk4_native(native[_COUPLED_STEP], x, x_dot, x_ddot, y, y_dot, tau, wrench,
                                                        stage, s, h, plant[0], plant[1], body, buffers)
    else:
        x_end, v_end, y_end, w_end = coupled_rk4_from(x, x_dot, x_ddot, y, y_dot, tau, wrench, stage, s, h, plant[0],
                                                      exact, plant[1], *body)
    ok = all_finite(x_end) and all_finite(v_end) and stages.pose_ok(x_end, plant[0], exact, tolerances)
    return ok, x_end, v_end, y_end, w_end


@njit
def _drive_steps(k, n_samples, h, x, x_dot, child, carry, lag, target, wrench, n, substep, vectors, plant, exact,
                 tolerances, drives, native, buffers, held, tau, wanted, strength):
    """``(ok, x, x_dot, y, y_dot, drive_state)`` at the next sample under the drives: their ``n`` RK4 substeps
    with the child (:func:`pus6.interaction.coupled.coupled_drive_step`, the wanted gait from the chunk's grid
    ``substep``, ``ok`` False where a substep met an end stop or a failing pose; the substeps by the generated
    C of ``native`` where there is some) toward the held ``target`` (N) from the current loop's
    output ``lag`` (N); ``drive_state`` their lag, work and friction loss (3, 6). While the brakes hold
    (``held``), the platform stays at rest, the current loop follows ``tau`` and the child takes one RK4 step
    against the platform (:func:`pus6.interaction.coupled.held_child_step`, the wanted gait at the half
    samples, ``wanted``). The state itself after the last sample."""
    y, y_dot = child[_Y], child[_Y_DOT]
    drive_state = np.empty((3, 6))
    drive_state[0], drive_state[1], drive_state[2] = lag, carry[_WORK], carry[_LOSS]
    if k >= n_samples:
        return True, x, x_dot, y, y_dot, drive_state
    body = (vectors[_MASS], vectors[_STIFFNESS], vectors[_DAMPING], vectors[_SAG])
    if held:
        drive_state[0] = held_lag(lag, tau, h, drives)
        y_end, w_end = held_child_rk4(x, y, y_dot, wanted[2 * k : 2 * k + 3], strength[2 * k : 2 * k + 3], h,
                                      vectors[_HK], vectors[_HD], *body)
        return True, x.copy(), np.zeros(6), y_end, w_end, drive_state
    _, first, grid, grid_strength = substep
    row = 2 * n * (k - first)
    stage, s = grid[row : row + 2 * n + 1], grid_strength[row : row + 2 * n + 1]
    x_end, v_end, y_end, w_end, work, loss, status, _ = coupled_drive_rk4(
        x, x_dot, y, y_dot, carry[_WORK], carry[_LOSS], lag, target, wrench, stage, s, h, drives[1], drives[2],
        plant[0], exact, plant[1], vectors[_HK], vectors[_HD], *body, native[_COUPLED_SUBSTEP], buffers,
    )
    ok = status == drives_kernels.STATUS_OK and stages.pose_ok(x_end, plant[0], exact, tolerances)
    drive_state[0], drive_state[1], drive_state[2] = drives_kernels.lagged(lag, target, h, drives[1][0]), work, loss
    return ok, x_end, v_end, y_end, w_end, drive_state


@njit
def _slider_forces(k, x, x_dot, d, tau, applied, held, carry, drives, plant, exact, plant_work):
    """``(ok, forces, drive_signals, lag, target)`` at sample ``k``: the net slider forces (N) and the rows of
    :data:`~pus6.hardware.actuation.ACTUATION_SIGNALS` (6, 6): the command ``tau`` itself (ideal actuators), the
    brakes' reaction to the wrench ``applied`` (N, N m; external and the harness's) while they hold, or the
    drives' (:func:`pus6.sim.compiled.loop._drives_at_sample`); ``ok`` False where a brake slips or the drives
    fail; the current loop's output and held target (N)."""
    if held:
        braked, forces, signals = _held_at_sample(x, applied, carry, drives, plant, exact)
        return braked, forces, signals, carry[_LAG], tau
    if drives[0]:
        return _drives_at_sample(k, d, x_dot, tau, carry, drives, plant_work)
    return True, tau, np.empty((6, 6)), carry[_LAG], tau


@njit_inline
def _step(k, n_samples, h, x, x_dot, x_ddot, child, carry, lag, tau, target, wrench, substep, vectors, plant, exact,
          tolerances, drives, native, buffers, held, wanted, strength):
    """``(ok, x, x_dot, y, y_dot, drive_state)`` at the next sample: :func:`_drive_steps` under drives, else
    :func:`_steps` (``drive_state`` then unset)."""
    if drives[0]:
        return _drive_steps(k, n_samples, h, x, x_dot, child, carry, lag, target, wrench, substep[0], substep, vectors,
                            plant, exact, tolerances, drives, native, buffers, held, tau, wanted, strength)
    ok, x_end, v_end, y_end, w_end = _steps(k, n_samples, h, x, x_dot, x_ddot, child, tau, wrench, wanted, strength,
                                            vectors, plant, exact, tolerances, native, buffers)
    return ok, x_end, v_end, y_end, w_end, np.empty((3, 6))


@njit_inline
def _record_child(record, rows, k, child, harness, reading, own, phi, assisted):
    """Row ``k`` of :data:`~pus6.interaction.coupled.CHILD_SIGNALS` (``record`` rows ``rows``): the child's state
    (``child``), the interaction wrench on it (the harness's on the platform negated), the F/T reading, its
    own effort and ``assist`` (``assisted``: gain, child's phase, robot's phase and cadence, then the powers of
    the harness ``phi`` and of the own effort on the child)."""
    y_dot = child[_Y_DOT]
    record[rows[0], k], record[rows[1], k], record[rows[2], k] = child[_Y], y_dot, child[_Y_FREE]
    record[rows[3], k], record[rows[4], k], record[rows[5], k] = -harness, reading, own
    row = record[rows[6], k]
    row[0], row[1], row[2], row[3] = assisted
    row[4], row[5] = -inner(phi, y_dot), inner(own, y_dot)


@njit_inline
def _free_step(k, n_samples, h, child, wanted, strength, vectors):
    """The child without robot or harness at the next sample (:func:`pus6.interaction.coupled.free_child_step`);
    itself after the last sample."""
    if k >= n_samples:
        return child[_Y_FREE], child[_Y_FREE_DOT]
    return free_child_rk4(child[_Y_FREE], child[_Y_FREE_DOT], wanted[2 * k : 2 * k + 3], strength[2 * k : 2 * k + 3], h,
                          vectors[_MASS], vectors[_STIFFNESS], vectors[_DAMPING], vectors[_SAG])


@njit_inline
def _substeps_due(k, n_samples, h, plant_work, drives, plant, substep) -> int:
    """0 where sample ``k`` can run on the chunk's grid of the wanted gait (``substep``; no drives, the last
    sample, or the drives' substep count there that of the grid), else the count it needs."""
    if not drives[0] or k >= n_samples:
        return 0
    n = stages.drive_substeps(plant_work, h, drives, plant)
    return 0 if n == substep[0] else n


@njit_inline
def _sample(k, j, first, run, inputs, estops, carry, status, ring, times, record, rows, kappas, case, child, works,
            native, buffers):
    """Sample ``k`` (row ``j`` of the chunk), recorded and committed: ``(RAN_THROUGH, 0)``; ``(HAND_OVER, 0)``
    (nothing changed) where the Python loop must run it; ``(REGRID, n)`` (nothing changed) where the drives
    take ``n`` substeps there, not the grid's. Arguments as :func:`run_child_samples`, ``case`` and ``child``
    its tuples."""
    n_samples, h, limit = run
    plant, model, exact, tolerances, controller, sensing, home, supervisor, same, drives = case
    law, gains, flag, force_limit, limited = controller
    state, scalars, vectors, rules, admittance, rule, series, wanted, strength, per_sample, child_rows, substep = child
    t = k * h
    if not _ready(k, first, carry, status, inputs, j, state, scalars, plant[0], model[0], exact, tolerances, same):
        return HAND_OVER, 0
    held = _braked(t, status, carry, drives)
    if held:
        carry[_X_DOT, :] = 0.0  # at rest from the sample the brakes clamp on (the Python loop's too)
    wrench = inputs[_WRENCH, j]
    ok, x, x_dot, plant_work, d = sample_start(carry, works, plant, exact, tolerances, native, buffers)
    if not ok:
        return HAND_OVER, 0
    due = 0 if held else _substeps_due(k, n_samples, h, plant_work, drives, plant, substep)
    if due:
        return REGRID, due
    y, y_dot = state[_Y], state[_Y_DOT]
    phi = harness_force(x, x_dot, y, y_dot, vectors[_HK], vectors[_HD])
    harness = platform_wrench(x, phi, exact)
    reading = assist.sensor_step(state[_READING], k == 0, harness, inputs[_FORCE_NOISE, j], vectors[_STD],
                                 rules[_SENSOR_GAIN])
    ok, x_meas, x_dot_meas, encoders = measured(k, j, d, x, x_dot, inputs, carry, ring, sensing, home, model, exact,
                                                tolerances)
    if not ok:
        return HAND_OVER, 0
    force = interaction_force(x_meas, reading, state[_DQ_HAT], model[0], exact, model[1][0], rules[_ESTIMATE] > 0.5)
    y_est = x_meas + vectors[_COMPLIANCE] * force
    x_n, x_n_dot, x_n_ddot, robot_phase, cadence, phase, nu = _normative(k, t, j, inputs, y_est, scalars, vectors,
                                                                         rules, series, per_sample, h)
    ref_x, ref_v, ref_a, x_r, x_r_dot, gain = _reference(x_n, x_n_dot, x_n_ddot, y_est, force, state, scalars, rules,
                                                         admittance, rule)
    tracked = carry[_STOP_X] if _drive_stop(status, drives) else stages.tracked_pose(t, status, ref_x, supervisor)
    if not (all_finite(reading) and all_finite(tracked)) or _exceeds(x, tracked, limit) or not _within_limit(
            reading, rules[_LIMIT]):
        return HAND_OVER, 0
    law_work, true_work = _model_works(x, x_dot, x_meas, x_dot_meas, model[0], exact, same, sensing[0], works,
                                       native[0], buffers)
    tau, s, q, next_state, next_status, r_x, r_v, r_a = stages.control(
        t, h, carry[_STATE], status, x_meas, x_dot_meas, ref_x, ref_v, ref_a, estops[j], law, gains, flag,
        force_limit, limited, model, exact, law_work, supervisor,
    )
    if not (all_finite(tau) and all_finite(r_x) and all_finite(r_v) and all_finite(r_a)):
        return HAND_OVER, 0
    tau = _drives_command(k, t, x, x_dot, d, tau, status, next_status, held, carry, drives, plant[0], exact)
    ok, kappa = _conditioning_ok(plant_work, true_work, drives[0], tolerances)
    applied = wrench + harness
    driven, forces, drive_signals, lag, target = _slider_forces(k, x, x_dot, d, tau, applied, held, carry, drives,
                                                                plant, exact, plant_work)
    ok = ok and driven
    x_ddot, dq = _acceleration_and_uncertainty(plant_work, true_work, x, tau, forces, applied, drives[0], exact,
                                               plant[1], model[1], native[2], buffers)
    if not (ok and all_finite(x_ddot)):
        return HAND_OVER, 0
    own = own_effort(strength[2 * k], y, y_dot, wanted[2 * k, 0], wanted[2 * k, 1], wanted[2 * k, 2], vectors[_MASS],
                     vectors[_STIFFNESS], vectors[_DAMPING], vectors[_SAG])
    ok, x_next, x_dot_next, y_next, y_dot_next, drive_state = _step(
        k, n_samples, h, x, x_dot, x_ddot, state, carry, lag, tau, target, wrench, substep, vectors, plant, exact,
        tolerances, drives, native, buffers, held, wanted, strength,
    )
    if not ok:
        return HAND_OVER, 0
    free, free_dot = _free_step(k, n_samples, h, state, wanted, strength, vectors)
    values = np.empty((13, 6))
    values[0], values[1], values[2], values[3], values[4], values[5] = x, x_dot, r_x, r_v, r_a, d
    values[6], values[7], values[8], values[9], values[10] = tau, q, dq, applied, s
    values[11], values[12] = x_meas, x_dot_meas
    times[k], kappas[k] = t, kappa
    _record(record, rows, k, values, sensing[0], drives[0], drive_signals)
    _record_child(record, child_rows, k, state, harness, reading, own, phi,
                  (gain, per_sample[k, 0], robot_phase, cadence))
    _commit(k, carry, status, ring, x_next, x_dot_next, next_state, next_status, x_meas, x_dot_meas, encoders,
            drive_state, sensing, drives[0])
    state[_Y], state[_Y_DOT], state[_Y_FREE], state[_Y_FREE_DOT] = y_next, y_dot_next, free, free_dot
    state[_XR], state[_XR_DOT], state[_DQ_HAT], state[_READING] = x_r, x_r_dot, q, reading
    scalars[_GAIN], scalars[_PHASE], scalars[_FREQUENCY] = gain, phase, nu
    return RAN_THROUGH, 0


@njit
def run_child_samples(k0, k1, run, inputs, estops, carry, status, ring, times, record, rows, kappas, case, child,
                      native):
    """Run samples ``k0 .. k1 - 1`` of a run with the child in the loop (see the module docstring).

    Parameters
    ----------
    k0, k1 : int
        First sample and one past the last one of this chunk; ``k1 <= n_samples + 1``.
    run : tuple
        ``(n_samples, h, divergence_limit)``: hold intervals of the run, sampling period (s), largest pose
        error (m or rad).
    inputs : numpy.ndarray, shape (6, k1 - k0, 6)
        :data:`CHILD_INPUTS` at the chunk's samples: the normative gait on its clock, the external wrench
        (N, N m), the encoders' noise (m) and the F/T sensor's standard normal noise.
    estops, carry, status, ring, times, record, rows, kappas
        As :func:`pus6.sim.compiled.loop.run_samples` (``record`` also holds the child's signals).
    case : tuple
        ``(plant, model, exact, tolerances, controller, sensing, home, supervisor, same, drives)``: those of
        :class:`~pus6.sim.compiled.adapter.CompiledCase`, ``controller`` its ``(law, gains, flag,
        force_limit, limited)``, ``same`` whether plant and model share their geometry and inertia.
    child : tuple
        ``(state, scalars, vectors, rules, admittance, law, series, wanted, strength, per_sample, rows, substep)``:
        :data:`CHILD_CARRIED` (8, 6) and :data:`CHILD_SCALARS` (3,), updated in place; :data:`CHILD_VECTORS`
        (10, 6); :data:`CHILD_RULES` (8,); the admittance's ``vectors`` and ``law`` of
        :func:`pus6.interaction.assistance_kernels.reference_step`; the template of
        :func:`~pus6.interaction.assistance_kernels.template`; the wanted gait (2N + 1, 3, 6) and strength
        (2N + 1,) at the half samples; per sample (N + 1, 4) the child's phase (cycles, NaN for none) and
        the normative gait's ramp ``r, r', r''``; the rows of ``record`` of
        :data:`~pus6.interaction.coupled.CHILD_SIGNALS`; under drives ``substep = (n, k, wanted, strength)``,
        the wanted gait (2 n (k1 - k) + 1, 3, 6) and strength on the grid of ``n`` substeps from sample ``k <= k0``
        on (:meth:`pus6.interaction.coupled.SubstepGait.span`; without drives ``n = 0`` and any arrays).
    native : numpy.ndarray of int64, shape (len(pus6._native.kernels.KERNELS),)
        The generated C kernels' addresses, or zeros (:func:`~pus6.sim.compiled.loop.run_samples`).

    Returns
    -------
    k : int
        ``k1`` or the sample the chunk stopped before (the carried state is that at its start).
    status : int
        :data:`~pus6.sim.compiled.loop.RAN_THROUGH`, :data:`~pus6.sim.compiled.loop.HAND_OVER` or :data:`REGRID`.
    substeps : int
        With :data:`REGRID`, the drives' substep count at sample ``k``; else 0.
    """
    works = np.empty((3, TWIST_TERMS_SIZE))  # the plant's terms, the model's at the measured and the true state
    buffers = c_call.call_buffers()
    # Every array below as a view without reference counts (pus6._jit.borrowed): this frame owns them, or its caller.
    return _run_borrowed(k0, k1, borrowed((run, inputs, estops, carry, status, ring, times, record, rows, kappas, case,
                                           child, native, works, buffers)))


@njit
def _run_borrowed(k0, k1, arguments):
    """:func:`run_child_samples` with its arguments (and its work arrays) in one tuple of borrowed views."""
    run, inputs, estops, carry, status, ring, times, record, rows, kappas, case, child, native, works, buffers = arguments
    for k in range(k0, k1):
        outcome, substeps = _sample(k, k - k0, k0, run, inputs, estops, carry, status, ring, times, record, rows,
                                    kappas, case, child, works, native, buffers)
        if outcome != RAN_THROUGH:
            return k, outcome, substeps
    return k1, RAN_THROUGH, 0
