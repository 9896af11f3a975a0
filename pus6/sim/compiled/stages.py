"""The stages of a compiled sample around the plant: encoders, controller with supervisor, drives.

Each function is one stage of :func:`pus6.sim.compiled.loop.run_samples`, in numba, made of the
kernels the Python loop (``pus6.sim.simulation._simulate_sampled``) reaches through its objects,
called in the same order with the same arguments, so both give the same bits:

* :func:`measure`: :meth:`pus6.hardware.Sensing.measure` (:class:`~pus6.hardware.sensing.Encoders`:
  noise added, rounded to whole counts, the faults; :class:`~pus6.hardware.sensing.PoseEstimator`: the delay
  line, the forward kinematics by Newton's method from the previous estimate,
  :func:`pus6.model.kinematics.forward_kinematics_newton`, and the rate filter,
  :func:`pus6.hardware.sensing_kernels.rate_filter_step`);
* :func:`tracked_pose` and :func:`control`: :meth:`pus6.safety.Supervised.tracked_reference` and
  :meth:`~pus6.safety.Supervised.sample` (:func:`pus6.safety.supervisor.supervise_sample`), the
  law's sampled form (:mod:`pus6.control.sampled`) and the force limit;
* :func:`drive_forces` and :func:`drive_interval`: :meth:`pus6.hardware.actuation.Drives.at_sample`
  and :meth:`~pus6.hardware.actuation.Drives.advance` (:mod:`pus6.hardware.actuation_kernels`).

Where the Python objects would raise (a reading without a pose by Newton's method, which the
Python loop then seeks by continuation, or a pose the model refuses; a drive interval that meets
an end stop or a failing pose), a stage returns ``ok = False`` and the loop hands the sample over.
"""

from __future__ import annotations

import numpy as np

from ..._jit import njit_inline
from ...control.kernels import clip_forces
from ...hardware import actuation_kernels as drives_kernels
from ...hardware.sensing_kernels import faulty_reading, has_faults, quantise, rate_filter_step
from ...model.dynamics import twist_terms_views
from ...model.kinematics import STATUS_OK, forward_kinematics_newton, state_status
from ...safety import kernels as safety
from ...safety.supervisor import supervise_sample

__all__ = [
    "pose_ok", "measure", "tracked_pose", "control", "drive_target", "drive_forces", "drive_interval", "drive_substeps",
]


@njit_inline
def pose_ok(x, packed, exact, tolerances) -> bool:
    """Whether ``x`` passes a mechanism's pose check (``Mechanism._check_pose``: reachable, no leg or
    Euler-angle singularity; ``tolerances[:2]`` of :class:`~pus6.sim.compiled.adapter.CompiledCase`)."""
    return state_status(x, packed, exact, tolerances[0], tolerances[1]) == STATUS_OK


@njit_inline
def _reading(k, d, noise, noisy, resolution, previous, faults):
    """:meth:`pus6.hardware.sensing.Encoders.read_positions` at sample ``k``: ``d`` (m) plus ``noise``
    if ``noisy``, rounded to whole counts of ``resolution`` (m; none for 0), then the ``faults``
    given the reading of sample ``k - 1``, ``previous`` (m)."""
    reading = quantise(d + noise if noisy else d, resolution)
    if not has_faults(faults):
        return reading
    return faulty_reading(reading, previous, k, faults)


@njit_inline
def _forward_kinematics(d, guess, packed, exact, tolerances, tol, max_iter):
    """``(ok, x)``: :meth:`pus6.Mechanism.forward_kinematics` from ``guess`` where its plain Newton
    iteration finds a pose that passes the pose check; ``ok`` False where it would raise or go on
    to continuation (the Python loop then does)."""
    if not pose_ok(guess, packed, exact, tolerances):
        return False, guess
    x, _, residual = forward_kinematics_newton(d, guess, packed, tol, max_iter)
    if not (np.isfinite(residual) and residual <= tol):
        return False, x
    return pose_ok(x, packed, exact, tolerances), x


@njit_inline
def measure(k, d, noise, pose, rate, ring, sensing, home, packed, exact, tolerances):
    """The encoder chain at sample ``k`` (:meth:`pus6.hardware.Sensing.measure`).

    Parameters
    ----------
    k : int
        The sample (0: the estimator starts).
    d : numpy.ndarray, shape (6,)
        True slider positions (m).
    noise : numpy.ndarray, shape (6,)
        The encoder noise of this reading (m; :meth:`pus6.hardware.sensing.Encoders.noise`).
    pose, rate : numpy.ndarray, shape (6,)
        The estimates after sample ``k - 1`` (m, rad; m/s, rad/s); ``rate`` is the start rate at ``k = 0``.
    ring : numpy.ndarray, shape (delay + 1, 6)
        The delay line: the reading of sample ``i`` in row ``i % (delay + 1)`` (m); that of sample
        ``k - 1`` is where a stuck encoder's reading comes from.
    sensing : tuple
        :attr:`pus6.sim.compiled.adapter.CompiledCase.sensing`.
    home : numpy.ndarray, shape (6,)
        Where the first forward kinematics starts: the model's home pose (m, rad).
    packed, exact, tolerances
        The controller's model and the pose-check tolerances.

    Returns
    -------
    ok : bool
        False where the Python loop must take the sample.
    x_meas, x_dot_meas : numpy.ndarray, shape (6,)
        The pose and rate the controller uses (the estimates after sample ``k``).
    reading : numpy.ndarray, shape (6,)
        This sample's reading (m), for row ``k % (delay + 1)`` of ``ring``.
    """
    _, delay, resolution, noisy, gain, h, tol, max_iter, faults = sensing
    reading = _reading(k, d, noise, noisy, resolution, ring[(k - 1) % (delay + 1)], faults)
    current = pose
    if not np.isfinite(reading).all():
        return False, current, rate, reading
    if k == 0:
        ok, current = _forward_kinematics(reading, home, packed, exact, tolerances, tol, max_iter)
        if not ok:
            return False, current, rate, reading
    if k <= delay:
        return True, current, rate, reading
    delayed = reading if delay == 0 else ring[(k - delay) % (delay + 1)]
    ok, estimate = _forward_kinematics(delayed, current, packed, exact, tolerances, tol, max_iter)
    if not ok:
        return False, current, rate, reading
    return True, estimate, rate_filter_step(estimate, current, rate, gain, h), reading


@njit_inline
def tracked_pose(t, status, x_d, supervisor):
    """The pose (m, rad) the controller tracks at ``t`` (s) given ``x_d``, for the supervisor's
    ``status`` after the previous sample (:meth:`pus6.safety.Supervised.tracked_reference`):
    ``x_d``, or after a trip the stopping reference."""
    if not supervisor[0] or status[safety.ST_TRIPPED] < 0.5:
        return x_d
    return safety.stopping_reference(
        t - status[safety.ST_TIME], status[safety.ST_POSE : safety.ST_POSE + 6], status[safety.ST_RATE : safety.ST_RATE + 6],
        status[safety.ST_ACCEL : safety.ST_ACCEL + 6], status[safety.ST_DURATION : safety.ST_DURATION + 6],
    )[0]


@njit_inline
def control(t, h, state, status, x, x_dot, x_d, x_d_dot, x_d_ddot, estop, law, gains, flag, force_limit, limited,
            model, exact, work, supervisor):
    """The controller's sample at ``t`` (s): the supervisor (if active), the law, the force limit.

    ``state``, ``status``: the law's state and the supervisor's status; ``x``, ``x_dot``: the
    measured state; ``x_d`` ...: the reference; ``estop``: the e-stop input (1.0 pressed);
    ``law`` ... ``limited``: the controller (:class:`~pus6.sim.compiled.adapter.CompiledCase`);
    ``model``: ``(packed, scale)``; ``work``: the model's terms at the measured state.

    Returns ``(tau, s, dq_hat, next_state, next_status, x_d, x_d_dot, x_d_ddot)``: the forces
    after the limit (N), the law's ``s`` and estimate, its next state, the supervisor's new status
    (``status`` itself without a supervisor) and the reference tracked (the stopping reference
    after a trip, :meth:`pus6.safety.Supervised.sample`).
    """
    packed, scale = model
    next_status = status
    if supervisor[0]:
        next_status, x_d, x_d_dot, x_d_ddot = supervise_sample(
            status, t, x, x_dot, x_d, x_d_dot, x_d_ddot, h, estop, packed, supervisor[2], *supervisor[1], True
        )  # screened: the same results, the cheap bound where it decides the conditioning check
    tau, s, q, next_state = law[0](state, x, x_dot, x_d, x_d_dot, x_d_ddot, h, gains, flag, packed, exact, scale, work)
    if supervisor[0]:
        next_status[safety.ST_FORCE : safety.ST_FORCE + 6] = tau  # the demand before the limit
    if limited:
        tau = clip_forces(tau, force_limit)[0]
    return tau, s, q, next_state, next_status, x_d, x_d_dot, x_d_ddot


@njit_inline
def drive_target(command, d_dot, drives):
    """The current loop's held target (N) for ``command`` (N) at the slider rates ``d_dot`` (m/s) of the sample
    (:meth:`pus6.hardware.actuation.Actuation.target`: the friction feed-forward, the peak force); at ``t = 0``
    also its output, already delivered (:meth:`pus6.hardware.actuation.DriveState.start`)."""
    _, force_limit, _, _, coulomb, viscous, velocity_scale = drives[1]
    return drives_kernels.drive_target(command, d_dot, force_limit, coulomb, viscous, velocity_scale, drives[5])


@njit_inline
def drive_forces(d_dot, target, lag, drives):
    """The drives just after a sample (:func:`pus6.hardware.actuation.at_sample`): the net slider
    force (N) and the drive force, the friction (N), the slider rates (m/s) and where the speed
    limiter acted (1.0), at the slider rates ``d_dot`` (m/s), for the held ``target`` (N,
    :func:`drive_target`) and the current loop's output ``lag`` (N)."""
    arguments = drives[1]
    time_constant, force_limit, speed_limit, gain, coulomb, viscous, velocity_scale = arguments
    lagged = drives_kernels.lagged(lag, target, 0.0, time_constant)
    force, limited = drives_kernels.drive_force(lagged, d_dot, force_limit, speed_limit, gain)
    rail = drives_kernels.friction(d_dot, coulomb, viscous, velocity_scale)
    return force + rail, force, rail, d_dot, limited


@njit_inline
def drive_substeps(plant_work, h, drives, plant):
    """The drives' RK4 substeps over a sample of ``h`` (s): their fixed count, or with
    :data:`~pus6.hardware.actuation_kernels.AUTO_SUBSTEPS` the count of the pose the sample starts from,
    from the plant's terms there (``plant_work``, :func:`pus6.model.dynamics.twist_terms`), as
    :func:`pus6.hardware.actuation_kernels.pose_substeps` computes it from the pose (the same integer by
    :func:`~pus6.hardware.actuation_kernels.substeps_from_terms`, mostly without an eigenvalue)."""
    substeps = drives[3]
    if substeps != drives_kernels.AUTO_SUBSTEPS:
        return substeps
    M_t, _, _, J_inv, _, _, _ = twist_terms_views(plant_work)
    packed, scale = plant
    return drives_kernels.substeps_from_terms(M_t, J_inv, packed, scale, h, drives[1])


@njit_inline
def drive_interval(x, x_dot, target, lag, work, loss, wrench, h, substeps, drives, plant, exact, address, buffers):
    """The plant and the drives over one sample (:func:`pus6.hardware.actuation.advance`) in ``substeps``
    RK4 steps under the held ``target`` (N, :func:`drive_target`): ``(ok, x, x_dot, lag, work, loss)`` at its
    end; ``ok`` False where a substep met an end stop or a failing pose (the Python loop words it). Its
    substeps by the generated C at ``address`` (numba if it is 0)."""
    arguments, stroke = drives[1], drives[2]
    packed, scale = plant
    x_end, x_dot_end, work_end, loss_end, status, _ = drives_kernels.advance(
        x, x_dot, work, loss, lag, target, wrench, h, substeps, arguments, stroke, packed, exact, scale, address, buffers
    )
    lag_end = drives_kernels.lagged(lag, target, h, arguments[0])
    return status == drives_kernels.STATUS_OK, x_end, x_dot_end, lag_end, work_end, loss_end
