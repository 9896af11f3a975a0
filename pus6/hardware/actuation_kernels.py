"""The numerical core of the drives (numba): the force chain and the RK4 interval with the plant.

:mod:`pus6.hardware.actuation` documents the model and calls these functions; every formula of
the force chain lives here once. Per actuator (arrays of 6):

* :func:`lagged`: the current loop's first-order lag, exact for a held target;
* :func:`drive_force`: the speed limiter and the peak force on the lagged force;
* :func:`friction`: the regularised Coulomb plus viscous rail friction;
* :func:`drive_target`: the held target of the current loop, the command with the drive's friction
  feed-forward, clipped to the peak force;
* :func:`at_end_stop`: whether a slider is at or beyond an end stop;
* :func:`slider_space_mass` (:func:`slider_space_mass_from_terms`), :func:`shortest_time_constant`,
  :func:`pose_substeps` (:func:`substeps_for_mass`): how many RK4
  substeps a sample needs at the pose it starts from (docs/actuation.md, *Substeps*);
* :func:`drive_substep`: one RK4 substep of ``(x, x_dot)`` and of the two energy integrals under
  the drives (:func:`stage_rates` at each stage), with the plant's own kernels (:func:`pus6.model.kinematics.jacobian`,
  :func:`pus6.model.dynamics.forward_dynamics`), free of branches on values so that the code
  generator writes it as C (``loop_drive_substep_<map>``, :mod:`pus6.codegen.loop`);
* :func:`advance`: the substeps of one sample, each by :func:`drive_substep` or by that C.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit
from .._native import call as _native_call
from ..control.kernels import clip_forces
from ..model import dynamics as _dyn
from ..model import kinematics as _kin
from ..model import scalar_ops
from ..model.small_linalg import (
    CONDITION_SWEEPS,
    block_view,
    cholesky_factor_in_place,
    cholesky_substitute_in_place,
    inner,
    inverse,
    matmul,
    matvec,
    singular_values,
)

__all__ = [
    "time_constant", "lagged", "drive_force", "friction", "drive_target", "at_end_stop", "slider_space_mass", "slider_space_mass_from_terms",
    "substeps_for_mass", "substeps_from_terms", "shortest_time_constant", "pose_substeps", "CERTIFY_MARGIN",
    "advance", "drive_substep", "stage_lags", "stage_rates", "force_chain", "chain_vector", "chain_from_vector", "CHAIN_SIZE",
    "STATUS_OK", "STATUS_POSE", "STATUS_END_STOP", "AUTO_SUBSTEPS",
]

#: :func:`advance` outcomes: completed, a stage met an unreachable or singular pose, a slider
#: reached an end stop.
STATUS_OK, STATUS_POSE, STATUS_END_STOP = 0, 1, 2
#: The ``substeps`` of :func:`advance` that asks for :func:`pose_substeps` at the sample's pose.
AUTO_SUBSTEPS = 0
#: Index of the slider mass ``m_b`` (kg) in the packed parameters (:func:`pus6.model.kinematics.pack_parameters`).
_SLIDER_MASS = _kin._LAYOUT["slider_mass"][0]


@njit
def time_constant(bandwidth):
    """The current loop's time constant ``T = 1 / (2 pi f_bw)`` (s) of its bandwidth ``f_bw`` (Hz); 0 for an
    infinite bandwidth (no lag). No branch on a value: the code generator writes it as C."""
    return scalar_ops.select(scalar_ops.is_finite(bandwidth), 1.0 / (2.0 * math.pi * bandwidth), 0.0)


@njit
def lagged(start, target, elapsed, time_constant):
    """Current-loop output ``elapsed`` (s) after it was ``start`` (N) under the held ``target``
    (N): ``target + (start - target) exp(-elapsed / T)``; ``target`` for ``T = 0``, ``start``
    at ``elapsed = 0``. Written with :func:`~pus6.model.scalar_ops.select` (no branch on a value), so that
    the code generator writes it as C (for ``T = 0`` the exponential of ``-elapsed`` is computed and not used:
    no division by zero, which plain Python, ``NUMBA_DISABLE_JIT=1``, would raise)."""
    out = np.empty(6)
    lagged_into(start, target, elapsed, time_constant, out)
    return out


@njit
def lagged_into(start, target, elapsed, time_constant, out) -> None:
    """:func:`lagged` written into ``out`` (6,) (no allocation)."""
    decay = np.exp(-elapsed / scalar_ops.select(time_constant == 0.0, 1.0, time_constant))
    for i in range(6):
        out[i] = scalar_ops.select(time_constant == 0.0, target[i], scalar_ops.select(
            elapsed == 0.0, start[i], target[i] + (start[i] - target[i]) * decay))


@njit
def drive_force(force, d_dot, force_limit, speed_limit, gain):
    """The drive force on the slider (N) and, per actuator, 1.0 where the speed limiter acted.

    The limiter keeps the force within ``[K_v (-v_max - d_dot), K_v (v_max - d_dot)]``; the
    result is clipped to the peak force ``+-F_max``. Infinite limits leave the force alone.
    Written with :func:`~pus6.model.scalar_ops.select` (no branch on a value), so that the code
    generator evaluates it on symbols (:func:`drive_substep` as generated C).
    """
    out = np.empty(6)
    limited = np.zeros(6)
    for i in range(6):
        f, limit = force[i], speed_limit[i]
        upper = gain * (limit - d_dot[i])
        lower = gain * (-limit - d_dot[i])
        above = scalar_ops.both(scalar_ops.is_finite(limit), f > upper)
        below = scalar_ops.both(scalar_ops.is_finite(limit), f < lower)
        f = scalar_ops.select(above, upper, scalar_ops.select(below, lower, f))
        limited[i] = scalar_ops.select(above, 1.0, scalar_ops.select(below, 1.0, 0.0))
        # min(max(f, -F), F) as numba's max and min choose: the second value only where it is strictly beyond.
        f = scalar_ops.select(-force_limit[i] > f, -force_limit[i], f)
        out[i] = scalar_ops.select(force_limit[i] < f, force_limit[i], f)
    return out, limited


@njit
def friction(d_dot, coulomb, viscous, velocity_scale):
    """Rail friction force on the sliders (N): ``-(F_c tanh(d_dot / v_s) + b d_dot)``."""
    return -(coulomb * np.tanh(d_dot / velocity_scale) + viscous * d_dot)


@njit
def drive_target(command, d_dot, force_limit, coulomb, viscous, velocity_scale, share):
    """The current loop's held target (N): the ``command`` (N) plus the share ``share`` (0..1) of the rail friction
    the drive expects at the slider rates ``d_dot`` (m/s) its motor's feedback gives at the sample (a friction
    feed-forward: ``-share`` times :func:`friction`), clipped to the peak force ``force_limit``; with
    ``share = 0`` the command clipped, to the bit."""
    if share == 0.0:
        return clip_forces(command, force_limit)[0]
    return clip_forces(command - share * friction(d_dot, coulomb, viscous, velocity_scale), force_limit)[0]


@njit
def stage_rates(x, x_dot, lag, wrench, chain, packed, exact, scale):
    """Pose acceleration, drive power and friction loss (W) per actuator at one RK4 stage, the current
    loop's output there being ``lag`` (N); ``chain`` as in :func:`drive_substep`."""
    force_limit, speed_limit, gain, coulomb, viscous, velocity_scale = chain
    d_dot = matvec(_kin.jacobian(x, packed, exact), x_dot)
    force = drive_force(lag, d_dot, force_limit, speed_limit, gain)[0]
    rail = friction(d_dot, coulomb, viscous, velocity_scale)
    x_ddot = _dyn.forward_dynamics(x, x_dot, force + rail, wrench, packed, exact, scale)
    return x_ddot, force * d_dot, -rail * d_dot


@njit
def force_chain(drive):
    """``(F_max, v_max, K_v, F_c, b, v_s)`` of ``drive`` (as in :func:`advance`): the drive model without
    the current loop's time constant, what :func:`drive_substep` takes."""
    return drive[1], drive[2], drive[3], drive[4], drive[5], drive[6]


#: Length of :func:`chain_vector`: ``F_max``, ``v_max`` (6 each), ``K_v``, ``F_c``, ``b`` (6 each), ``v_s``.
CHAIN_SIZE = 26


@njit
def chain_vector(drive):
    """:func:`force_chain` of ``drive`` as one vector of :data:`CHAIN_SIZE` (what the generated
    ``drive_substep`` takes; :func:`chain_from_vector` reads it back)."""
    out = np.empty(CHAIN_SIZE)
    out[0:6], out[6:12], out[12], out[13:19], out[19:25], out[25] = drive[1], drive[2], drive[3], drive[4], drive[5], \
        drive[6]
    return out


def chain_from_vector(vector):
    """The tuple of :func:`force_chain` from a :func:`chain_vector` (floats or symbols)."""
    return vector[0:6], vector[6:12], vector[12], vector[13:19], vector[19:25], vector[25]


@njit
def stage_lags(start, target, t0, dt, time_constant):
    """The current loop's output (N) at the three stage times ``t0``, ``t0 + dt/2``, ``t0 + dt`` (s) of a
    substep, :func:`lagged` from ``start`` at the sample."""
    lags = np.empty((3, 6))
    stage_lags_into(start, target, t0, dt, time_constant, lags)
    return lags[0], lags[1], lags[2]


@njit
def stage_lags_into(start, target, t0, dt, time_constant, lags) -> None:
    """:func:`stage_lags` written into the rows of ``lags`` (3, 6) (no allocation)."""
    lagged_into(start, target, t0, time_constant, lags[0])
    lagged_into(start, target, t0 + 0.5 * dt, time_constant, lags[1])
    lagged_into(start, target, t0 + dt, time_constant, lags[2])


@njit
def drive_substep(x, x_dot, work, loss, lag1, lag2, lag4, wrench, dt, chain, packed, exact, scale):
    """One RK4 substep of ``dt`` (s) of the plant, the drive work and the friction loss (J) under the drives,
    the current loop's output being ``lag1``, ``lag2``, ``lag4`` (N) at the substep's start, middle and end
    (:func:`stage_lags`); ``chain`` is :func:`force_chain`. Returns ``(x, x_dot, work, loss)`` at its end
    (not finite where a stage failed) and the stage poses ``x2, x3, x4``."""
    a1, p1, l1 = stage_rates(x, x_dot, lag1, wrench, chain, packed, exact, scale)
    x2, v2 = x + 0.5 * dt * x_dot, x_dot + 0.5 * dt * a1
    a2, p2, l2 = stage_rates(x2, v2, lag2, wrench, chain, packed, exact, scale)
    x3, v3 = x + 0.5 * dt * v2, x_dot + 0.5 * dt * a2
    a3, p3, l3 = stage_rates(x3, v3, lag2, wrench, chain, packed, exact, scale)
    x4, v4 = x + dt * v3, x_dot + dt * a3
    a4, p4, l4 = stage_rates(x4, v4, lag4, wrench, chain, packed, exact, scale)
    x_next = x + dt / 6.0 * (x_dot + 2.0 * v2 + 2.0 * v3 + v4)
    v_next = x_dot + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    work_next = work + dt / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
    loss_next = loss + dt / 6.0 * (l1 + 2.0 * l2 + 2.0 * l3 + l4)
    return x_next, v_next, work_next, loss_next, x2, x3, x4


@njit
def at_end_stop(d, stroke) -> bool:
    """Whether a slider position ``d`` (m, shape (6,)) is at or beyond an end stop ``(stroke_min, stroke_max)`` (m)."""
    for i in range(d.shape[0]):
        if d[i] <= stroke[0] or d[i] >= stroke[1]:
            return True
    return False


@njit
def slider_space_mass_from_terms(M_t, J_inv, packed, scale):
    """The smallest eigenvalue (kg) of the slider-space mass matrix ``J_inv^-T M_t J_inv^-1`` from the
    twist-space mass matrix ``M_t`` and the inverse Jacobian ``J_inv`` (slider rates per twist) of
    :func:`pus6.model.dynamics.twist_terms` of the plant ``packed, scale`` (as in
    :func:`pus6.model.dynamics.forward_dynamics`), the masses scaled by ``scale[0]``: the lightest inertia a
    drive moves there, never below the slider mass ``m_b`` (the slider's own kinetic energy is part of the
    total), and ``m_b`` where the pose is singular or not finite (a NaN eigenvalue).

    The eigenvalues of the symmetric positive-definite matrix are its singular values
    (:func:`pus6.model.small_linalg.singular_values`, no branch on a value: the code generator can
    write it as C)."""
    return _smallest_eigenvalue(_slider_space_matrix(M_t, J_inv, scale), packed[_SLIDER_MASS])


@njit
def _smallest_eigenvalue(matrix, floor):
    """The smallest singular value of a slider-space mass ``matrix`` (kg; its eigenvalues), never below
    ``floor`` (kg), and ``floor`` where it is NaN (no branch on a value)."""
    sigma = singular_values(matrix, CONDITION_SWEEPS)
    lightest = sigma[0]
    for k in range(1, 6):
        lightest = scalar_ops.select(sigma[k] < lightest, sigma[k], lightest)
    return scalar_ops.select(lightest > floor, lightest, floor)


@njit
def _slider_space_matrix(M_t, J_inv, scale):
    """The slider-space mass matrix ``scale[0] J_inv^-T M_t J_inv^-1`` (kg) of
    :func:`slider_space_mass_from_terms`."""
    twist_per_rate = inverse(J_inv)
    return scale[0] * matmul(matmul(twist_per_rate.T, M_t), twist_per_rate)


#: Margin of :func:`substeps_from_terms`, relative to the trace of the slider-space mass matrix: far
#: above the rounding of the Jacobi rotations' smallest eigenvalue (a few ulps of the largest one), of a
#: Cholesky factorisation (about ``(n + 1) eps`` of the trace) and of a Rayleigh quotient, so that a
#: bound certified with it holds for the value :func:`slider_space_mass_from_terms` computes.
CERTIFY_MARGIN = 1e-10
#: Inverse iterations of :func:`_rayleigh_bound`.
_INVERSE_ITERATIONS = 3


@njit
def _exceeds(matrix, level) -> bool:
    """Whether ``matrix - level I`` (6, 6) is positive definite by a Cholesky factorisation
    (:func:`pus6.model.small_linalg.cholesky_factor_in_place`): every eigenvalue of ``matrix`` above ``level``
    up to the factorisation's rounding."""
    shifted = matrix.copy()
    for i in range(6):
        shifted[i, i] -= level
    return cholesky_factor_in_place(shifted) > 0.0


@njit
def _rayleigh_bound(matrix):
    """An upper bound of the smallest eigenvalue of a symmetric ``matrix`` (6, 6), up to rounding: the
    Rayleigh quotient ``v^T A v / v^T v`` of the vector that :data:`_INVERSE_ITERATIONS` inverse
    iterations from ``(1, ..., 1)`` give (one Cholesky factorisation); NaN where ``matrix`` is not positive
    definite."""
    factor = matrix.copy()
    if not cholesky_factor_in_place(factor) > 0.0:
        return np.nan
    v = np.ones(6)
    for _ in range(_INVERSE_ITERATIONS):
        cholesky_substitute_in_place(factor, v)
        v /= np.max(np.abs(v))
    return inner(v, matvec(matrix, v)) / inner(v, v)


@njit
def substeps_from_terms(M_t, J_inv, packed, scale, duration, drive):
    """:func:`substeps_for_mass` of :func:`slider_space_mass_from_terms` (the same integer), mostly without
    its Jacobi rotations.

    The count falls with the mass (every operation of :func:`substeps_for_mass` is monotone), so it is
    decided once two masses that bracket the computed one give the same count: above, a Rayleigh quotient
    of the slider-space mass matrix (:func:`_rayleigh_bound`, never below its smallest eigenvalue); below,
    the mass at which the count that upper bound gives begins (the friction's substep being proportional
    to the mass), certified by a Cholesky factorisation of the matrix shifted by it. Both bounds carry
    the margin :data:`CERTIFY_MARGIN` of the trace. Where they do not decide the count (a mass near a
    threshold, a matrix that is not finite or not positive definite), the Jacobi rotations do.
    """
    matrix = _slider_space_matrix(M_t, J_inv, scale)
    floor = packed[_SLIDER_MASS]
    margin = 0.0
    for i in range(6):
        margin += CERTIFY_MARGIN * matrix[i, i]
    rayleigh = _rayleigh_bound(matrix)
    if np.isfinite(margin) and rayleigh > 0.0:
        upper = max(rayleigh + margin, floor)
        count = substeps_for_mass(upper, duration, drive)
        if substeps_for_mass(floor, duration, drive) == count:
            return count
        # the friction's substep is (mass * slope): the count `count` begins at duration / (count * slope)
        start = upper * duration / (count * shortest_time_constant(upper, drive, np.inf)) * (1.0 + 1e-6)
        if floor < start < upper and substeps_for_mass(start, duration, drive) == count and \
                _exceeds(matrix, start + margin):
            return count
    return substeps_for_mass(_smallest_eigenvalue(matrix, floor), duration, drive)


@njit
def slider_space_mass(x, packed, exact, scale):
    """:func:`slider_space_mass_from_terms` at the pose ``x`` (m, rad) of the plant ``packed, exact,
    scale`` (as in :func:`pus6.model.dynamics.forward_dynamics`), in kg."""
    work = np.empty(_dyn.TWIST_TERMS_SIZE)
    M_t, _, _, J_inv, _, _, _ = _dyn.twist_terms(x, np.zeros(6), packed, exact, work)
    return slider_space_mass_from_terms(M_t, J_inv, packed, scale)


@njit
def shortest_time_constant(mass, drive, max_step):
    """The longest RK4 substep (s) for a body of ``mass`` (kg) under the drives: at most ``max_step``
    (s) and at most the time constants ``m v_s / F_c``, ``m / b`` and ``m / K_v`` of the friction
    (near zero speed a damper ``F_c / v_s``), the viscous term and the speed limiter (where any
    actuator has a speed limit). ``drive`` as in :func:`advance`."""
    _, _, speed_limit, gain, coulomb, viscous, velocity_scale = drive
    # No branch on a value (the code generator writes it as C): each bound counts only where its term is
    # there (a friction > 0, a finite speed limit), and no bound divides by zero.
    coulomb_max, viscous_max, limited = coulomb[0], viscous[0], 0.0
    for i in range(6):
        coulomb_max = scalar_ops.maximum(coulomb[i], coulomb_max)
        viscous_max = scalar_ops.maximum(viscous[i], viscous_max)
        limited = scalar_ops.select(scalar_ops.is_finite(speed_limit[i]), 1.0, limited)
    step = _bounded(max_step, mass * velocity_scale, coulomb_max)
    step = _bounded(step, mass, viscous_max)
    return scalar_ops.select(limited > 0.0, scalar_ops.minimum(mass / gain, step), step)


@njit
def _bounded(step, numerator, denominator):
    """``min(step, numerator / denominator)`` where ``denominator > 0``, else ``step`` (no division by zero)."""
    bound = numerator / scalar_ops.select(denominator > 0.0, denominator, 1.0)
    return scalar_ops.select(denominator > 0.0, scalar_ops.minimum(bound, step), step)


@njit
def pose_substeps(x, duration, drive, packed, exact, scale):
    """RK4 substeps of a sample period ``duration`` (s) that starts at the pose ``x``: each at most
    :func:`shortest_time_constant` of :func:`slider_space_mass` there (and of 1 ms)."""
    return substeps_for_mass(slider_space_mass(x, packed, exact, scale), duration, drive)


@njit
def substeps_for_mass(mass, duration, drive):
    """RK4 substeps of a sample period ``duration`` (s) that starts where the lightest slider-space
    inertia is ``mass`` (kg, :func:`slider_space_mass`): each at most :func:`shortest_time_constant`."""
    return _dyn.substep_count(duration, shortest_time_constant(mass, drive, _dyn.MAX_RK4_STEP))


@njit
def _native_substep(address, x, x_dot, work, loss, lags, wrench, dt, chain, packed, scale, buffers, results):
    """:func:`drive_substep`'s ``(x, x_dot, work, loss)`` by the generated C at ``address``
    (``drive_substep_<map>`` of :mod:`pus6.codegen.loop`; ``chain`` a :func:`chain_vector`), written into the
    four parts of ``results`` (24,), which must not hold any of the inputs."""
    pointers, _, scalar = buffers
    scalar[0] = dt
    pointers[0], pointers[1], pointers[2], pointers[3] = x.ctypes.data, x_dot.ctypes.data, work.ctypes.data, \
        loss.ctypes.data
    pointers[4], pointers[5], pointers[6] = lags[0].ctypes.data, lags[1].ctypes.data, lags[2].ctypes.data
    pointers[7] = wrench.ctypes.data
    pointers[8] = chain.ctypes.data
    pointers[9] = packed.ctypes.data
    pointers[10] = scale.ctypes.data
    pointers[11] = scalar.ctypes.data
    for row in range(4):
        pointers[_native_call.POINTER_SLOTS + row] = results[6 * row :].ctypes.data
    _native_call.run(address, buffers)
    return results[0:6], results[6:12], results[12:18], results[18:24]


#: Offsets in :func:`advance`'s work array: its stage lags (3, 6), two sets of substep results (4 x 6 each,
#: used in turn), the slider positions ``d`` (6) and a rotation ``R`` (3, 3); then its length.
_LAGS, _RESULTS, _D, _R = 0, 18, 66, 72
_ADVANCE_SCRATCH = _R + 9


@njit
def advance(x, x_dot, work, loss, start, target, wrench, duration, substeps, drive, stroke, packed, exact, scale,
            address, buffers):
    """RK4 over one sample of the plant under the drives.

    Parameters
    ----------
    x, x_dot : numpy.ndarray, shape (6,)
        State at the sample (m, rad; m/s, rad/s).
    work, loss : numpy.ndarray, shape (6,)
        Drive work and friction loss since ``t = 0`` (J), at the sample.
    start, target : numpy.ndarray, shape (6,)
        Current-loop output at the sample and the held saturated command (N).
    wrench : numpy.ndarray, shape (6,)
        External wrench (N, N m), held.
    duration : float
        The sample period (s).
    substeps : int
        RK4 steps; :data:`AUTO_SUBSTEPS` (0): :func:`pose_substeps` at ``x``.
    drive : tuple
        ``(T, force_limit, speed_limit, K_v, F_c, b, v_s)`` (s, N, m/s, N s/m, N, N s/m, m/s).
    stroke : tuple of float
        ``(stroke_min, stroke_max)`` end stops (m).
    packed, exact, scale
        The plant, as in :func:`pus6.model.dynamics.forward_dynamics`.
    address : int
        Address of the generated ``drive_substep_<map>`` (:mod:`pus6.codegen.loop`, the same bits), or 0:
        the substeps run in numba.
    buffers : tuple
        :func:`pus6._native.call.call_buffers`, used where ``address`` is not 0.

    Returns
    -------
    x, x_dot, work, loss : numpy.ndarray
        At the end of the interval, or of the last completed substep.
    status : int
        :data:`STATUS_OK`, :data:`STATUS_POSE` (``x`` is then the stage pose that failed) or
        :data:`STATUS_END_STOP` (``x`` is the pose at or beyond the end stop).
    elapsed : float
        Time (s) from the sample to the end of the last completed substep (the one that reached
        the end stop included).
    """
    if substeps == AUTO_SUBSTEPS:
        substeps = pose_substeps(x, duration, drive, packed, exact, scale)
    dt = duration / substeps
    chain = force_chain(drive)
    vector = chain_vector(drive) if address != 0 else np.empty(0)
    # Work of the interval in one array: the stage lags, two sets of results used in turn (a substep's
    # inputs are the results of the one before), the slider positions and a rotation.
    scratch = np.empty(_ADVANCE_SCRATCH)
    lags = block_view(scratch, _LAGS, 3, 6)
    d = scratch[_D:_R]
    for n in range(substeps):
        stage_lags_into(start, target, n * dt, dt, drive[0], lags)
        if address == 0:
            x_next, v_next, work_next, loss_next, _, _, _ = drive_substep(
                x, x_dot, work, loss, lags[0], lags[1], lags[2], wrench, dt, chain, packed, exact, scale)
        else:
            x_next, v_next, work_next, loss_next = _native_substep(address, x, x_dot, work, loss, lags, wrench, dt,
                                                                   vector, packed, scale, buffers,
                                                                   scratch[_RESULTS + 24 * (n % 2) : _RESULTS + 24 * (n % 2 + 1)])
        if not (_dyn.all_finite(x_next) and _dyn.all_finite(v_next)):
            _, _, _, _, x2, x3, x4 = drive_substep(x, x_dot, work, loss, lags[0], lags[1], lags[2], wrench, dt, chain,
                                                   packed, exact, scale)
            for stage in (x, x2, x3, x4):
                if not np.isfinite(_kin.slider_positions(stage, packed)).all():
                    return stage.copy(), x_dot, work, loss, STATUS_POSE, n * dt
            return x, x_dot, work, loss, STATUS_POSE, n * dt
        x, x_dot, work, loss = x_next, v_next, work_next, loss_next
        _kin.slider_positions_into(x, packed, d, block_view(scratch, _R, 3, 3))
        if at_end_stop(d, stroke):
            return x, x_dot, work, loss, STATUS_END_STOP, (n + 1) * dt
    return x, x_dot, work, loss, STATUS_OK, duration
