"""The sampled closed loop of :func:`pus6.sim.simulation.simulate` as one compiled function.

:func:`run_samples` runs samples ``k0 .. k1 - 1`` of a sampled run entirely in numba, in the
order of the Python loop (``pus6.sim.simulation._simulate_sampled``): the divergence check
against the reference the controller tracks, the encoder chain
(:func:`pus6.sim.compiled.stages.measure`), the controller's sample with the safety supervisor
and the force limit (:func:`~pus6.sim.compiled.stages.control`: its kind's sampled form,
:mod:`pus6.control.sampled`, passed in as a first-class function), the record of the sample (the
plant's condition number, acceleration, slider positions and the lumped uncertainty of Eq. 31,
the kernels of :meth:`pus6.Mechanism.conditioning`, ``forward_dynamics``, ``inverse_kinematics``
and ``lumped_uncertainty``; with drives their forces, :func:`~pus6.sim.compiled.stages.drive_forces`,
and the uncertainty the controller faces) and the plant between samples
(:func:`pus6.model.dynamics.integrate_held`, or with drives :func:`~pus6.sim.compiled.stages.drive_interval`).
Every formula is one of those kernels; this module only calls them in the order of the Python
loop. The twist-coordinate terms, the RK4 step, the plant's acceleration and the lumped
uncertainty run as the C generated from them (:mod:`pus6._native.kernels`, the same
operations and bits) when the caller passes their addresses.

The reference, the disturbance wrench, the encoder noise and the e-stop input at the sample
times come in as arrays (evaluated or drawn by the Python objects themselves,
:mod:`pus6.sim.compiled.runner`), the signals go out into the preallocated record, and what the
loop carries from one sample to the next (plant state, the law's state, the supervisor's status,
the estimator's pose, rate and delay line, the drives' lag and energies) is updated in place.
They are a few arrays rather than tuples of arrays: numba compiles tuples of many arrays slowly.

Errors: wherever the Python loop would raise (a pose that is unreachable, singular or
beyond the condition-number limit, a slider outside its stroke or at an end stop, a value that is
not finite, an RK4 step that fails, a reading whose pose Newton's method does not find) or stop
(divergence), :func:`run_samples` stops *before* that sample and returns its index with the
carried state as it was at its start. The caller then runs that sample with the Python loop,
which words the failure exactly as it always does.
"""

from __future__ import annotations

import numpy as np

from ..._jit import borrowed, njit, njit_inline
from ...control.kernels import clip_forces
from ...hardware import actuation_kernels as drives_kernels
from ...hardware import safe_stop
from ...hardware.actuation import ACTUATION_SIGNALS
from ...model.conditioning import CONDITION_SINGULAR, classify_condition, homogenised_condition
from ...model.dynamics import (
    TWIST_TERMS_SIZE,
    acceleration_from_terms,
    all_finite,
    forward_dynamics,
    integrate_held_from,
    twist_terms,
    twist_terms_views,
    uncertainty_from_terms,
)
from ...model.kinematics import jacobian
from ...model.small_linalg import matmul, matvec
from ...safety import kernels as safety
from ...safety.supervisor import drive_stop_due
from ..recording import MEASURED_SIGNALS, SIGNALS
from . import c_call, stages

__all__ = ["run_samples", "sample_start", "measured", "RAN_THROUGH", "HAND_OVER", "RECORDED", "CARRIED", "INPUTS"]

#: :func:`run_samples` results: all samples of the chunk done, or stopped before a sample
#: that the Python loop must run (it fails or stops there).
RAN_THROUGH = 0
HAND_OVER = 1

#: The signals :func:`run_samples` records, in the order of its ``rows``.
RECORDED = (*SIGNALS, *MEASURED_SIGNALS, *ACTUATION_SIGNALS)
#: The rows of ``carry``: plant state, the law's state, the estimates, the drives' state and the slider
#: rates, positions, the pose and the current loop's output where their own stop began (:mod:`pus6.hardware.safe_stop`).
CARRIED = ("x", "x_dot", "state", "pose", "rate", "lag", "work", "loss", "stop_rate", "stop_position", "stop_pose",
           "stop_force")
#: The rows of ``inputs``, each (chunk, 6): reference, wrench and encoder noise at the samples.
INPUTS = ("x_d", "x_d_dot", "x_d_ddot", "wrench", "noise")

_X, _X_DOT, _STATE, _POSE, _RATE, _LAG, _WORK, _LOSS, _STOP, _STOP_D, _STOP_X, _STOP_F = range(len(CARRIED))
#: Rows of :data:`SIGNALS`, then of the measured state and of the drives' signals, in :data:`RECORDED`.
_N_SIGNALS = len(SIGNALS)
_MEASURED, _ACTUATED = _N_SIGNALS, _N_SIGNALS + len(MEASURED_SIGNALS)
_N_ACTUATED = len(ACTUATION_SIGNALS)
_X_D, _X_D_DOT, _X_D_DDOT, _WRENCH, _NOISE = range(len(INPUTS))


@njit_inline
def _exceeds(x, x_d, limit) -> bool:
    """Whether ``max |x - x_d| > limit`` (no temporary arrays; both finite here)."""
    for i in range(x.shape[0]):
        if abs(x[i] - x_d[i]) > limit:
            return True
    return False


@njit_inline
def _outside(d, lower, upper) -> bool:
    """Whether a slider position is below ``lower`` or above ``upper`` (NaN is neither, as in numpy)."""
    for i in range(d.shape[0]):
        if d[i] < lower or d[i] > upper:
            return True
    return False


@njit_inline
def _terms(x, x_dot, packed, exact, work, address, buffers):
    """:func:`pus6.model.dynamics.twist_terms` into ``work`` by the generated C at ``address``, or in
    numba if it is 0; returns ``work``."""
    if address == 0:
        twist_terms(x, x_dot, packed, exact, work)
    else:
        c_call.terms_into(address, x, x_dot, packed, work, buffers)
    return work


@njit_inline
def _integrate(x, x_dot, x_ddot, tau, wrench, packed, exact, scale, duration, substeps, address, buffers):
    """:func:`pus6.model.dynamics.integrate_held_from` with its RK4 steps by the generated C at ``address``
    (numba if it is 0): ``(x, x_dot, failed)``; the state is that at the end unless ``failed``."""
    if address == 0:
        return integrate_held_from(x, x_dot, x_ddot, tau, wrench, packed, exact, scale, duration, substeps)
    dt = duration / substeps
    a1 = x_ddot
    for step in range(substeps):
        if step > 0:
            a1 = forward_dynamics(x, x_dot, tau, wrench, packed, exact, scale)
        x_next, x_dot_next = c_call.held_step(address, x, x_dot, a1, tau, wrench, packed, scale, dt, buffers)
        if not (all_finite(x_next) and all_finite(x_dot_next)):
            return x, x_dot, True
        x, x_dot = x_next, x_dot_next
    return x, x_dot, False


@njit_inline
def _acceleration_and_uncertainty(plant_work, model_work, x, tau, applied, wrench, driven, exact, plant_scale,
                                  model_scale, address, buffers):
    """The plant's ``x_ddot`` (:func:`pus6.model.dynamics.acceleration_from_terms`) and ``dq`` from the
    work arrays holding the terms of plant and model at the true state. Ideal actuators: ``dq``
    against the model (Eq. 31, :func:`pus6.model.dynamics.uncertainty_from_terms`), by the generated C
    at ``address`` (numba if it is 0). With drives (``driven``): the plant under the ``applied``
    slider forces and ``dq = x_ddot - M0^-1 (J^T tau - C0 x_dot - G0)``, the model under the command."""
    if driven:
        x_ddot = acceleration_from_terms(twist_terms_views(plant_work), x, applied, wrench, exact, plant_scale)
        model = acceleration_from_terms(twist_terms_views(model_work), x, tau, np.zeros(6), exact, model_scale)
        return x_ddot, x_ddot - model
    if address == 0:
        plant_terms, model_terms = twist_terms_views(plant_work), twist_terms_views(model_work)
        x_ddot = acceleration_from_terms(plant_terms, x, tau, wrench, exact, plant_scale)
        dq = uncertainty_from_terms(plant_terms, model_terms, x, x_ddot, wrench, plant_scale, model_scale, exact)
        return x_ddot, dq
    return c_call.record(address, plant_work, model_work, x, tau, wrench, plant_scale, model_scale, buffers)


@njit_inline
def _model_works(x, x_dot, x_meas, x_dot_meas, packed, exact, same, sensed, works, address, buffers):
    """``(law_work, true_work)``: the model's terms at the measured state (what the law takes) and at
    the true state (for ``dq``), each computed once (the plant's, ``works[0]``, when plant and model
    are the same)."""
    at_true = works[0] if same else _terms(x, x_dot, packed, exact, works[2], address, buffers)
    if not sensed:
        return at_true, at_true
    return _terms(x_meas, x_dot_meas, packed, exact, works[1], address, buffers), at_true


@njit_inline
def _conditioning_ok(plant_work, model_work, driven, tolerances):
    """``(ok, kappa)``: the plant's condition number (-) and whether it and, with drives, the model's
    (whose ``forward_dynamics`` the Python loop calls then) are within their limits."""
    plant_inverse = twist_terms_views(plant_work)[3]
    kappa = homogenised_condition(plant_inverse, tolerances[6])  # pose_condition from the terms' J_inv
    if classify_condition(kappa, tolerances[2], tolerances[3]) == CONDITION_SINGULAR:
        return False, kappa
    if not driven:
        return True, kappa
    model_inverse = twist_terms_views(model_work)[3]
    same = tolerances[6] == tolerances[9] and np.array_equal(plant_inverse, model_inverse)
    model_kappa = kappa if same else homogenised_condition(model_inverse, tolerances[9])
    return classify_condition(model_kappa, tolerances[7], tolerances[8]) != CONDITION_SINGULAR, kappa


@njit_inline
def sample_start(carry, works, plant, exact, tolerances, native, buffers):
    """``(ok, x, x_dot, plant_work, d)`` at a sample's start: the plant's state (copies), its twist terms
    (in ``works[0]``) and slider positions; ``ok`` False for a slider outside its stroke."""
    x, x_dot = carry[_X].copy(), carry[_X_DOT].copy()
    plant_work = _terms(x, x_dot, plant[0], exact, works[0], native[0], buffers)
    d = twist_terms_views(plant_work)[6]
    return not _outside(d, tolerances[4], tolerances[5]), x, x_dot, plant_work, d


@njit_inline
def measured(k, j, d, x, x_dot, inputs, carry, ring, sensing, home, model, exact, tolerances):
    """``(ok, x_meas, x_dot_meas, reading)`` at sample ``k`` (row ``j`` of ``inputs``): the encoder chain
    (:func:`pus6.sim.compiled.stages.measure`, from the slider positions ``d``), or the true state with
    ideal sensing."""
    if not sensing[0]:
        return True, x, x_dot, x
    return stages.measure(k, d, inputs[_NOISE, j], carry[_POSE], carry[_RATE], ring, sensing, home, model[0], exact,
                          tolerances)


@njit_inline
def _ready(k, first, t, carry, status, inputs, j, limit, plant_packed, model_packed, exact, tolerances, same,
           supervisor, drives):
    """Whether sample ``k`` (row ``j`` of the chunk) starts where the Python loop would not stop:
    finite inputs and state, the pose within ``limit`` of the tracked reference (during the drives' own
    stop: of the pose where it began, :meth:`pus6.hardware.actuation.Drives.divergence_reference`), the pose checks
    (the plant's at the chunk's ``first`` sample, the previous step's end check otherwise; the
    model's if its geometry differs)."""
    x = carry[_X]
    if not (all_finite(x) and all_finite(carry[_X_DOT]) and all_finite(carry[_STATE]) and all_finite(status)):
        return False
    for i in range(_WRENCH + 1):
        if not all_finite(inputs[i, j]):
            return False
    tracked = carry[_STOP_X] if _drive_stop(status, drives) else stages.tracked_pose(t, status, inputs[_X_D, j],
                                                                                      supervisor)
    if not all_finite(tracked) or _exceeds(x, tracked, limit):
        return False
    if k == first and not stages.pose_ok(x, plant_packed, exact, tolerances):
        return False
    return same or stages.pose_ok(x, model_packed, exact, tolerances)


@njit_inline
def _drives_at_sample(k, d, x_dot, tau, carry, drives, plant_work):
    """``(ok, applied, signals, lag, target)`` of the drives at sample ``k``
    (:meth:`pus6.hardware.actuation.Drives.at_sample`; at ``k = 0`` the end-stop check at the start and the
    current loop already delivering the first command's target, ``DriveState.start``): the net slider forces
    (N), the rows of :data:`~pus6.hardware.actuation.ACTUATION_SIGNALS` (6, 6), the current loop's output (N)
    and its held target over the sample (N, :func:`~pus6.sim.compiled.stages.drive_target`)."""
    lag = carry[_LAG]
    signals = np.empty((6, 6))
    signals[4], signals[5] = carry[_WORK], carry[_LOSS]
    # J = J_inv T from the plant's terms: Mechanism.jacobian's operations (kinematics.jacobian), not repeated;
    # then summed in index order (matvec), as the Python loop does.
    _, _, _, J_inv, T, _, _ = twist_terms_views(plant_work)
    d_dot = matvec(matmul(J_inv, T), x_dot)
    target = stages.drive_target(tau, d_dot, drives)
    if k == 0:
        lag = target
        if drives_kernels.at_end_stop(d, drives[2]):
            return False, tau, signals, lag, target
    applied, signals[0], signals[1], signals[2], signals[3] = stages.drive_forces(d_dot, target, lag, drives)
    return all_finite(applied), applied, signals, lag, target


@njit
def _braked(t, status, carry, drives) -> bool:
    """Whether the drives' brakes clamp the sliders from the sample at ``t`` (s) on
    (:meth:`pus6.hardware.actuation.Drives.hold`): their own stop after a trip (in ``status``, the
    supervisor's after the previous sample) has run its ramp and the brakes' delay."""
    if not _drive_stop(status, drives):
        return False
    stop = drives[4]
    return safe_stop.brakes_hold(t - status[safety.ST_TIME], carry[_STOP], stop[2], stop[6], stop[3])


@njit
def _drive_stop(status, drives) -> bool:
    """Whether the drives' own stop is under way after the sample whose supervisor's status is ``status``."""
    stop = drives[4]
    return drives[0] and stop[0] and drive_stop_due(status, stop[1])


@njit
def _drives_command(k, t, x, x_dot, d, tau, status, next_status, held, carry, drives, plant_packed, exact):
    """The command (N) the drives take at sample ``k``, ``t`` (s) (:meth:`pus6.hardware.actuation.Drives.command`):
    the controller's ``tau``, or after a trip they stop for (in ``next_status``) their own stop from the true
    state ``x``, ``x_dot`` and slider positions ``d`` (m; 0 while ``held``). At the trip's sample (``status``,
    the supervisor's before it, not tripped) it writes where the stop began into ``carry``: the slider rates,
    positions, the pose and the current loop's output there (read only once a committed status shows the
    trip, so a sample handed over after this leaves nothing the Python loop reads)."""
    if not _drive_stop(next_status, drives):
        return tau
    d_dot = matvec(jacobian(x, plant_packed, exact), x_dot)  # as the Python loop's slider_rates
    if not _drive_stop(status, drives):
        carry[_STOP], carry[_STOP_D], carry[_STOP_X] = d_dot, d, x
        carry[_STOP_F] = stages.drive_target(tau, d_dot, drives) if k == 0 else carry[_LAG]  # as Drives.command
    if held:
        return np.zeros(6)
    stop = drives[4]
    return safe_stop.stop_command(t - next_status[safety.ST_TIME], carry[_STOP], d - carry[_STOP_D], d_dot,
                                  carry[_STOP_F], stop[5], drives[1][3], stop[2], stop[6])


@njit
def _held_at_sample(x, wrench, carry, drives, plant, exact):
    """``(ok, applied, signals)`` of a sample the brakes hold (:meth:`pus6.hardware.actuation.Drives.holding`):
    their reaction (N) and the rows of :data:`~pus6.hardware.actuation.ACTUATION_SIGNALS`; ``ok`` False where
    a brake slips (the Python loop words it)."""
    forces = safe_stop.holding_forces(x, wrench, plant[0], exact, plant[1])
    signals = np.zeros((6, 6))
    signals[1], signals[4], signals[5] = forces, carry[_WORK], carry[_LOSS]
    return safe_stop.slipping_leg(forces, drives[4][4]) == 0, forces, signals


@njit_inline
def held_lag(lag, tau, h, drives):
    """The current loop's output (N) a sample of ``h`` (s) on while the brakes hold: from ``lag`` toward the
    command ``tau`` (N) within the peak force (:meth:`pus6.hardware.actuation.Drives.advance`)."""
    return drives_kernels.lagged(lag, clip_forces(tau, drives[1][1])[0], h, drives[1][0])


@njit_inline
def _advance(k, n_samples, h, substeps, carry, x_ddot, tau, target, wrench, lag, drives, plant, plant_work, exact,
             tolerances, native, buffers, held):
    """``(ok, x, x_dot, drive_state)`` at the next sample (the state itself at the last one): the
    plant under the held forces ``tau`` (:func:`_integrate`) or under the drives toward the held ``target``
    (:func:`~pus6.sim.compiled.stages.drive_target`; ``drive_state``: their
    lag, work and friction loss, rows (3, 6); their substeps by the pose from the plant's terms at the
    sample, ``plant_work``), and the pose check at the end; ``ok`` False where the Python loop must
    run the sample."""
    x, x_dot = carry[_X], carry[_X_DOT]
    drive_state = np.empty((3, 6))
    drive_state[0], drive_state[1], drive_state[2] = lag, carry[_WORK], carry[_LOSS]
    if k >= n_samples:
        return True, x, x_dot, drive_state
    if held:  # the same pose at rest, the current loop toward the command 0 (Drives.advance)
        drive_state[0] = held_lag(lag, tau, h, drives)
        return True, x.copy(), np.zeros(6), drive_state
    if drives[0]:
        count = stages.drive_substeps(plant_work, h, drives, plant)
        ok, x_next, x_dot_next, drive_state[0], drive_state[1], drive_state[2] = stages.drive_interval(
            x, x_dot, target, lag, carry[_WORK], carry[_LOSS], wrench, h, count, drives, plant, exact, native[3], buffers
        )
    else:
        x_next, x_dot_next, failed = _integrate(
            x, x_dot, x_ddot, tau, wrench, plant[0], exact, plant[1], h, substeps, native[1], buffers
        )
        ok = not failed
    return ok and stages.pose_ok(x_next, plant[0], exact, tolerances), x_next, x_dot_next, drive_state


@njit_inline
def _record(record, rows, k, values, sensed, driven, drive_signals):
    """Row ``k`` of the recorded signals (``record`` row ``rows[i]`` for signal ``i`` of :data:`RECORDED`):
    ``values`` (13, 6) holds those of :data:`SIGNALS` in their order, then the measured pose and rate
    (written if ``sensed``); ``drive_signals`` (6, 6) the drives' (written if ``driven``)."""
    for i in range(_N_SIGNALS):
        record[rows[i], k] = values[i]
    if sensed:
        record[rows[_MEASURED], k], record[rows[_MEASURED + 1], k] = values[_MEASURED], values[_MEASURED + 1]
    if driven:
        for i in range(_N_ACTUATED):
            record[rows[_ACTUATED + i], k] = drive_signals[i]


@njit_inline
def _commit(k, carry, status, ring, x_next, x_dot_next, next_state, next_status, x_meas, x_dot_meas, reading,
            drive_state, sensing, driven):
    """The carried state after sample ``k``, in place (only once the sample is done)."""
    carry[_X], carry[_X_DOT], carry[_STATE] = x_next, x_dot_next, next_state
    status[:] = next_status
    if sensing[0]:
        ring[k % (sensing[1] + 1)] = reading
        carry[_POSE], carry[_RATE] = x_meas, x_dot_meas
    if driven:
        carry[_LAG], carry[_WORK], carry[_LOSS] = drive_state[0], drive_state[1], drive_state[2]


@njit_inline
def _sample(k, j, first, run, inputs, estops, carry, status, ring, times, record, rows, kappas, plant, model, exact,
            tolerances, controller, sensing, home, drives, supervisor, same, works, native, buffers) -> bool:
    """Sample ``k`` (row ``j`` of the chunk's inputs), recorded and committed; False (nothing
    changed) where the Python loop must run it. ``run``: ``(n_samples, h, substeps, divergence_limit)``;
    ``controller``: ``(law, gains, flag, force_limit, limited)``; the others as in :func:`run_samples`
    (fewer than 30 arguments: numba inlines no call of more, CPython passes them as ``*args``)."""
    n_samples, h, substeps, limit = run
    law, gains, flag, force_limit, limited = controller
    t = k * h
    if not _ready(k, first, t, carry, status, inputs, j, limit, plant[0], model[0], exact, tolerances, same,
                  supervisor, drives):
        return False
    held = _braked(t, status, carry, drives)
    if held:
        carry[_X_DOT, :] = 0.0  # at rest from the sample the brakes clamp on (the Python loop's too)
    wrench = inputs[_WRENCH, j]
    ok, x, x_dot, plant_work, d = sample_start(carry, works, plant, exact, tolerances, native, buffers)
    if not ok:
        return False
    ok, x_meas, x_dot_meas, reading = measured(k, j, d, x, x_dot, inputs, carry, ring, sensing, home, model, exact,
                                               tolerances)
    if not ok:
        return False
    law_work, true_work = _model_works(x, x_dot, x_meas, x_dot_meas, model[0], exact, same, sensing[0], works,
                                       native[0], buffers)
    tau, s, q, next_state, next_status, r_x, r_v, r_a = stages.control(
        t, h, carry[_STATE], status, x_meas, x_dot_meas, inputs[_X_D, j], inputs[_X_D_DOT, j], inputs[_X_D_DDOT, j],
        estops[j], law, gains, flag, force_limit, limited, model, exact, law_work, supervisor,
    )
    if not (all_finite(tau) and all_finite(r_x) and all_finite(r_v) and all_finite(r_a)):
        return False
    tau = _drives_command(k, t, x, x_dot, d, tau, status, next_status, held, carry, drives, plant[0], exact)
    ok, kappa = _conditioning_ok(plant_work, true_work, drives[0], tolerances)
    if not ok:
        return False
    applied, drive_signals, lag, target = tau, np.empty((6, 6)), carry[_LAG], tau
    if held:
        ok, applied, drive_signals = _held_at_sample(x, wrench, carry, drives, plant, exact)
    elif drives[0]:
        ok, applied, drive_signals, lag, target = _drives_at_sample(k, d, x_dot, tau, carry, drives, plant_work)
    x_ddot, dq = _acceleration_and_uncertainty(plant_work, true_work, x, tau, applied, wrench, drives[0], exact,
                                               plant[1], model[1], native[2], buffers)
    if not (ok and all_finite(x_ddot)):
        return False
    ok, x_next, x_dot_next, drive_state = _advance(k, n_samples, h, substeps, carry, x_ddot, tau, target, wrench, lag,
                                                   drives, plant, plant_work, exact, tolerances, native, buffers, held)
    if not ok:
        return False
    values = np.empty((_ACTUATED, 6))
    values[0], values[1], values[2], values[3], values[4], values[5] = x, x_dot, r_x, r_v, r_a, d
    values[6], values[7], values[8], values[9], values[10] = tau, q, dq, wrench, s
    values[11], values[12] = x_meas, x_dot_meas
    times[k], kappas[k] = t, kappa
    _record(record, rows, k, values, sensing[0], drives[0], drive_signals)
    _commit(k, carry, status, ring, x_next, x_dot_next, next_state, next_status, x_meas, x_dot_meas, reading,
            drive_state, sensing, drives[0])
    return True


@njit
def run_samples(
    k0, k1, n_samples, h, substeps, divergence_limit, inputs, estops, carry, status, ring, times, record, rows, kappas,
    plant, model, exact, tolerances, law, gains, flag, force_limit, limited, sensing, home, drives, supervisor, native,
):
    """Run samples ``k0 .. k1 - 1`` of a sampled run (see the module docstring).

    Parameters
    ----------
    k0, k1 : int
        First sample and one past the last one of this chunk; ``k1 <= n_samples + 1``.
    n_samples : int
        Number of hold intervals of the whole run (its last sample is ``n_samples``).
    h : float
        Sampling period (s).
    substeps : int
        RK4 steps per hold interval of ideal actuators (the drives have their own).
    divergence_limit : float
        Largest pose error (m or rad).
    inputs : numpy.ndarray, shape (5, k1 - k0, 6)
        :data:`INPUTS` at the chunk's samples: the reference, the external wrench (N, N m) and the
        encoder noise (m; read only with noise).
    estops : numpy.ndarray, shape (k1 - k0,)
        The e-stop input (1.0 pressed, else 0.0).
    carry : numpy.ndarray, shape (12, 6)
        :data:`CARRIED` at sample ``k0``, updated in place to sample ``k``: the plant's state (m, rad;
        m/s, rad/s), the law's state (zeros without one), the estimator's pose and rate, the
        drives' current-loop output (N), work and friction loss (J) and the slider rates (m/s),
        positions (m) and the pose (m, rad) where their own stop began.
    status : numpy.ndarray, shape (24,)
        The supervisor's status (:mod:`pus6.safety.kernels`), updated in place.
    ring : numpy.ndarray, shape (delay + 1, 6)
        The estimator's delay line (:func:`pus6.sim.compiled.stages.measure`), updated in place.
    times : numpy.ndarray, shape (n_samples + 1,)
        Recorded sample times (s), written at rows ``k0 .. k1 - 1``.
    record : numpy.ndarray, shape (m, n_samples + 1, 6)
        The recorded signals (:attr:`pus6.sim.recording.Recorder.block`).
    rows : numpy.ndarray of int64, shape (len(RECORDED),)
        The row of ``record`` of each signal of :data:`RECORDED` (-1: not recorded, for a stage the
        run does not have).
    kappas : numpy.ndarray, shape (n_samples + 1,)
        The plant's condition number at each recorded sample (-).
    plant, model : tuple
        ``(packed, scale)`` of the plant (with its modelling error) and of the controller's model.
    exact : bool
        Euler-rate map of both.
    tolerances : numpy.ndarray, shape (10,)
        ``[transmission, euler, warning, limit, stroke_min, stroke_max, length, model_warning,
        model_limit, model_length]``: the tolerances of the pose checks (-), the plant's
        condition-number warning and limit (-), its stroke (m) and characteristic length (m,
        :mod:`pus6.model.conditioning`), and the model's thresholds and length.
    law : tuple of one function
        The controller's sampled form, a first-class function of
        :data:`pus6.control.sampled.SAMPLE_SIGNATURE` (its kind's
        :attr:`~pus6.control.registry.ControllerKind.sample`), called once per sample.
    gains, flag
        Its gains (n, 6), one per row, and its switches.
    force_limit : numpy.ndarray, shape (6,)
        Actuator force limit (N), applied when ``limited``.
    limited : bool
        Whether the controller clips its forces.
    sensing, home, drives, supervisor
        The stages of :class:`pus6.sim.compiled.adapter.CompiledCase` (``home``: the model's home pose).
    native : numpy.ndarray of int64, shape (len(pus6._native.kernels.KERNELS),)
        Addresses of the generated C kernels of the map ``exact``
        (:meth:`pus6._native.kernels.NativeKernels.addresses`; the loop calls ``loop_terms``, ``loop_held_step``,
        ``loop_record`` and ``loop_drive_substep``), or zeros for the numba kernels (the same results).

    Returns
    -------
    k : int
        ``k1`` or the sample to hand over (``carry``, ``status`` and ``ring`` hold the state at its start).
    status : int
        :data:`RAN_THROUGH` or :data:`HAND_OVER`.
    """
    works = np.empty((3, TWIST_TERMS_SIZE))  # the plant's terms, the model's at the measured and the true state
    buffers = c_call.call_buffers()
    # Every array below as a view without reference counts (pus6._jit.borrowed): this frame owns them, or its caller.
    return _run_borrowed(k0, k1, borrowed((
        n_samples, h, substeps, divergence_limit, inputs, estops, carry, status, ring, times, record, rows, kappas, plant,
        model, exact, tolerances, law, gains, flag, force_limit, limited, sensing, home, drives, supervisor, native,
        works, buffers)))


@njit
def _run_borrowed(k0, k1, arguments):
    """:func:`run_samples` with its arguments (and its work arrays) in one tuple of borrowed views."""
    (n_samples, h, substeps, divergence_limit, inputs, estops, carry, status, ring, times, record, rows, kappas, plant,
     model, exact, tolerances, law, gains, flag, force_limit, limited, sensing, home, drives, supervisor, native, works,
     buffers) = arguments
    # The terms depend on the geometry and inertia (``packed``) alone, not on ``scale``: the plant's
    # serve as the model's when they are equal.
    same = np.array_equal(model[0], plant[0])
    run = (n_samples, h, substeps, divergence_limit)
    controller = (law, gains, flag, force_limit, limited)
    for k in range(k0, k1):
        if not _sample(k, k - k0, k0, run, inputs, estops, carry, status, ring, times, record, rows, kappas, plant, model,
                       exact, tolerances, controller, sensing, home, drives, supervisor, same, works, native, buffers):
            return k, HAND_OVER
    return k1, RAN_THROUGH
