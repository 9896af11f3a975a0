"""Compiled kernels of the child in the loop (numba): the one place of each formula of :mod:`.child`,
:mod:`.harness` and :mod:`.coupled`, which their classes call.

The formulas are those of the modules' docstrings: the child's own effort, the harness's generalised force
and its wrench on the platform, the child's acceleration, and one RK4 step of platform and child together
(the platform's forward dynamics is :func:`pus6.model.dynamics.forward_dynamics`); under the drives
(:func:`coupled_drive_rk4`) the RK4 substeps of one sample, the platform's stage rates those of the drives'
own interval (:func:`pus6.hardware.actuation_kernels.stage_rates`) with the harness's wrench added.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from .._native import call as _native_call
from ..hardware import actuation_kernels as _drives
from ..model import dynamics as _dynamics  # by attribute: the code generator calls fd_<map> there
from ..model import kinematics as _kin
from ..model.kinematics import twist_map
from ..model.small_linalg import matvec, matvec_transposed, solve

__all__ = ["child_acceleration", "coupled_drive_rk4", "coupled_drive_substep", "coupled_rk4", "coupled_rk4_from",
           "coupled_rk4_native",
           "free_child_rk4", "harness_force", "held_child_rk4", "interaction_force", "own_effort", "platform_wrench"]


@njit
def own_effort(s, y, y_dot, yw, yw_dot, yw_ddot, mass, stiffness, damping, sag):
    """``f_own = s (M_c yw'' + K_c (yw - y) + D_c (yw' - y')) + (1 - s) K_c sag`` (N, N m), shape (6,)."""
    return s * (mass * yw_ddot + stiffness * (yw - y) + damping * (yw_dot - y_dot)) + (1.0 - s) * stiffness * sag


@njit
def harness_force(x, x_dot, y, y_dot, stiffness, damping):
    """``phi = K_h (y - x) + D_h (y' - x')`` (N, N m): the harness's generalised pull on the platform."""
    return stiffness * (y - x) + damping * (y_dot - x_dot)


@njit
def platform_wrench(x, phi, exact):
    """The world-frame wrench at P (N, N m) whose generalised force at pose ``x`` is ``phi``: ``T(x)^-T phi``."""
    return solve(np.ascontiguousarray(twist_map(x, exact).T), phi)


@njit
def interaction_force(x_meas, reading, dq_hat, packed, exact, mass_scale, estimate):
    """The generalised interaction force (N, N m) the assistance reads at the measured pose ``x_meas``: the F/T
    ``reading``'s ``T(x)^T reading`` or, with ``estimate``, the model's ``M(x) dq_hat`` (``mass_scale`` its
    ``1 + eps_M``) from the law's disturbance estimate of the previous sample. Both products are summed in index
    order (:func:`pus6.model.small_linalg.matvec`), not by numpy's ``@``: BLAS's matrix-vector kernel depends on
    the CPU (an AVX-512 machine and an AVX2 one gave other last bits), these sums do not, and C generated from
    them gives the same bits."""
    if estimate:
        return matvec(mass_scale * _dynamics.dynamics_terms(x_meas, np.zeros(6), packed, exact)[0], dq_hat)
    return matvec_transposed(twist_map(x_meas, exact), reading)


@njit
def child_acceleration(s, y, y_dot, yw, yw_dot, yw_ddot, phi, mass, stiffness, damping, sag):
    """The child's ``y'' = M_c^-1 (f_own - phi)`` (m/s^2, rad/s^2) under the harness's pull ``phi`` on the platform."""
    return (own_effort(s, y, y_dot, yw, yw_dot, yw_ddot, mass, stiffness, damping, sag) - phi) / mass


#: The RK4 stages: which of the three stage times (start, middle, end) each takes, and its step fraction.
_STAGE_TIME = (0, 1, 1, 2)
_STAGE_WEIGHT = (0.0, 0.5, 0.5, 1.0)


@njit
def _rk4_end(z, k, step):
    """``z + step/6 (k_1 + 2 k_2 + 2 k_3 + k_4)``: the end of an RK4 step from ``z`` with the stage rates ``k`` (4, 6)."""
    return z + step / 6.0 * (k[0] + 2.0 * k[1] + 2.0 * k[2] + k[3])


@njit
def coupled_rk4(x, x_dot, y, y_dot, tau, wrench, wanted, strength, h, packed, exact, scale, harness_k, harness_d,
                mass, stiffness, damping, sag):
    """One RK4 step of ``h`` (s) of platform ``(x, x')`` and child ``(y, y')`` coupled by the harness.

    ``wanted`` is (3, 3, 6): the child's wanted pose, rate and acceleration at ``t``, ``t + h/2``, ``t + h``;
    ``strength`` (3,) the strength there. Returns ``x, x', y, y'`` at ``t + h``; NaN where a stage met an
    unreachable or singular platform pose.
    """
    phi = harness_force(x, x_dot, y, y_dot, harness_k, harness_d)
    x_ddot = _dynamics.forward_dynamics(x, x_dot, tau, wrench + platform_wrench(x, phi, exact), packed, exact,
                                        scale)
    return coupled_rk4_from(x, x_dot, x_ddot, y, y_dot, tau, wrench, wanted, strength, h, packed, exact, scale,
                            harness_k, harness_d, mass, stiffness, damping, sag)


@njit
def coupled_rk4_from(x, x_dot, x_ddot, y, y_dot, tau, wrench, wanted, strength, h, packed, exact, scale, harness_k,
                     harness_d, mass, stiffness, damping, sag):
    """:func:`coupled_rk4` from the platform's acceleration at its start, ``x_ddot`` (m/s^2, rad/s^2: the forward
    dynamics under ``tau`` and ``wrench`` plus the harness's wrench, as the compiled loop records it). No branch
    on a value: the code generator writes it as C (``loop_coupled_step_<map>``, :mod:`pus6.codegen.loop`)."""
    body = (harness_k, harness_d, mass, stiffness, damping, sag)
    half = 0.5 * h
    b1 = _child_stage(x, x_dot, y, y_dot, wanted[0], strength[0], body)
    x2, v2, y2, w2 = x + half * x_dot, x_dot + half * x_ddot, y + half * y_dot, y_dot + half * b1
    a2, b2 = _platform_and_child_stage(x2, v2, y2, w2, tau, wrench, wanted[1], strength[1], packed, exact, scale, body)
    x3, v3, y3, w3 = x + half * v2, x_dot + half * a2, y + half * w2, y_dot + half * b2
    a3, b3 = _platform_and_child_stage(x3, v3, y3, w3, tau, wrench, wanted[1], strength[1], packed, exact, scale, body)
    x4, v4, y4, w4 = x + h * v3, x_dot + h * a3, y + h * w3, y_dot + h * b3
    a4, b4 = _platform_and_child_stage(x4, v4, y4, w4, tau, wrench, wanted[2], strength[2], packed, exact, scale, body)
    sixth = h / 6.0
    return (x + sixth * (x_dot + 2.0 * v2 + 2.0 * v3 + v4), x_dot + sixth * (x_ddot + 2.0 * a2 + 2.0 * a3 + a4),
            y + sixth * (y_dot + 2.0 * w2 + 2.0 * w3 + w4), y_dot + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4))


@njit
def _child_stage(x, x_dot, y, y_dot, wanted, s, body):
    """The child's acceleration at an RK4 stage (its wanted pose, rate and acceleration ``wanted`` (3, 6) and
    strength ``s`` at the stage's time; ``body`` the harness's and the child's six vectors)."""
    harness_k, harness_d, mass, stiffness, damping, sag = body
    phi = harness_force(x, x_dot, y, y_dot, harness_k, harness_d)
    return child_acceleration(s, y, y_dot, wanted[0], wanted[1], wanted[2], phi, mass, stiffness, damping, sag)


@njit
def _platform_and_child_stage(x, x_dot, y, y_dot, tau, wrench, wanted, s, packed, exact, scale, body):
    """The platform's acceleration (forward dynamics under ``tau`` and ``wrench`` plus the harness's wrench) and
    the child's at an RK4 stage; arguments as :func:`_child_stage`."""
    harness_k, harness_d, mass, stiffness, damping, sag = body
    phi = harness_force(x, x_dot, y, y_dot, harness_k, harness_d)
    a = _dynamics.forward_dynamics(x, x_dot, tau, wrench + platform_wrench(x, phi, exact), packed, exact, scale)
    b = child_acceleration(s, y, y_dot, wanted[0], wanted[1], wanted[2], phi, mass, stiffness, damping, sag)
    return a, b


@njit
def coupled_rk4_native(address, x, x_dot, x_ddot, y, y_dot, tau, wrench, wanted, strength, h, packed, scale, body,
                       buffers):
    """:func:`coupled_rk4_from`'s results by the generated C at ``address`` (``loop_coupled_step_<map>``, the
    same bits, with the call ``buffers``): every array C-contiguous, ``wanted`` (3, 3, 6), ``body`` the harness's
    and the child's six vectors."""
    pointers, _, scalar = buffers
    for slot, array in enumerate((x, x_dot, x_ddot, y, y_dot, tau, wrench)):
        pointers[slot] = array.ctypes.data
    pointers[7], pointers[8] = wanted.ctypes.data, strength.ctypes.data
    scalar[0] = h
    pointers[9], pointers[10], pointers[11] = scalar.ctypes.data, packed.ctypes.data, scale.ctypes.data
    results = _run_with_body(address, buffers, body, 12, 4)
    return results[0], results[1], results[2], results[3]


@njit
def _run_with_body(address, buffers, body, first, count):
    """Call the generated C at ``address`` with the harness's and the child's six vectors ``body`` as its
    inputs from slot ``first`` on (the slots before set by the caller); its ``count`` results (count, 6)."""
    pointers = buffers[0]
    for slot, array in enumerate(body):
        pointers[first + slot] = array.ctypes.data
    results = np.empty((count, 6))
    for row in range(count):
        pointers[_native_call.POINTER_SLOTS + row] = results[row].ctypes.data
    _native_call.run(address, buffers)
    return results


@njit
def _coupled_stage(x, x_dot, y, y_dot, lag, wrench, wanted, s, chain, packed, exact, scale, harness_k, harness_d, mass,
                   stiffness, damping, sag):
    """The rates at one RK4 stage of the platform under the drives and the child: the platform's acceleration,
    drive power and friction loss (:func:`pus6.hardware.actuation_kernels.stage_rates` under ``wrench`` and the
    harness's wrench of the stage) and the child's acceleration (its wanted pose, rate and acceleration
    ``wanted`` (3, 6) and strength ``s`` at the stage's time)."""
    phi = harness_force(x, x_dot, y, y_dot, harness_k, harness_d)
    a, p, l = _drives.stage_rates(x, x_dot, lag, wrench + platform_wrench(x, phi, exact), chain, packed, exact, scale)
    b = child_acceleration(s, y, y_dot, wanted[0], wanted[1], wanted[2], phi, mass, stiffness, damping, sag)
    return a, p, l, b


@njit
def coupled_drive_substep(x, x_dot, y, y_dot, work, loss, lag1, lag2, lag4, wrench, wanted, strength, dt, chain, packed,
                          exact, scale, harness_k, harness_d, mass, stiffness, damping, sag):
    """One RK4 substep of ``dt`` (s) of platform ``(x, x')`` under the drives and child ``(y, y')`` coupled by the
    harness (:func:`pus6.hardware.actuation_kernels.drive_substep` with the harness's wrench at every stage and
    the child's stage beside it): the current loop's output ``lag1``, ``lag2``, ``lag4`` (N) and the child's
    wanted gait ``wanted`` (3, 3, 6) and strength ``strength`` (3,) at the substep's start, middle and end;
    ``chain`` is :func:`~pus6.hardware.actuation_kernels.force_chain`. Returns ``(x, x_dot, y, y_dot, work,
    loss)`` at its end (not finite where a stage failed). No branch on a value: the code generator writes it
    as C (``loop_coupled_drive_substep_<map>``, :mod:`pus6.codegen.loop`)."""
    rest = (chain, packed, exact, scale, harness_k, harness_d, mass, stiffness, damping, sag)
    half = 0.5 * dt
    a1, p1, l1, b1 = _coupled_stage(x, x_dot, y, y_dot, lag1, wrench, wanted[0], strength[0], *rest)
    x2, v2, y2, w2 = x + half * x_dot, x_dot + half * a1, y + half * y_dot, y_dot + half * b1
    a2, p2, l2, b2 = _coupled_stage(x2, v2, y2, w2, lag2, wrench, wanted[1], strength[1], *rest)
    x3, v3, y3, w3 = x + half * v2, x_dot + half * a2, y + half * w2, y_dot + half * b2
    a3, p3, l3, b3 = _coupled_stage(x3, v3, y3, w3, lag2, wrench, wanted[1], strength[1], *rest)
    x4, v4, y4, w4 = x + dt * v3, x_dot + dt * a3, y + dt * w3, y_dot + dt * b3
    a4, p4, l4, b4 = _coupled_stage(x4, v4, y4, w4, lag4, wrench, wanted[2], strength[2], *rest)
    sixth = dt / 6.0
    return (x + sixth * (x_dot + 2.0 * v2 + 2.0 * v3 + v4), x_dot + sixth * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
            y + sixth * (y_dot + 2.0 * w2 + 2.0 * w3 + w4), y_dot + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
            work + sixth * (p1 + 2.0 * p2 + 2.0 * p3 + p4), loss + sixth * (l1 + 2.0 * l2 + 2.0 * l3 + l4))


@njit
def coupled_drive_rk4(x, x_dot, y, y_dot, work, loss, start, target, wrench, wanted, strength, h, drive, stroke, packed,
                      exact, scale, harness_k, harness_d, mass, stiffness, damping, sag, address, buffers):
    """The RK4 substeps of one sample of ``h`` (s) of platform ``(x, x')`` and child ``(y, y')`` coupled by the
    harness, the platform under the drives (docs/assistance.md, "Drives with the child").

    ``wanted`` (2n + 1, 3, 6) holds the child's wanted pose, rate and acceleration and ``strength`` (2n + 1,)
    its strength at ``t + j dt / 2``, ``j = 0 .. 2n``, for ``n`` substeps of ``dt = h / n``; ``work``,
    ``loss`` (J), ``start`` (the current loop's output at the sample, N), ``target`` (the held saturated
    command, N), ``drive`` and ``stroke`` as in :func:`pus6.hardware.actuation_kernels.advance`. Each substep
    is :func:`coupled_drive_substep`, by the generated C at ``address`` (``loop_coupled_drive_substep_<map>``,
    the same bits, with the call ``buffers``) or in numba where it is 0.

    Returns
    -------
    x, x_dot, y, y_dot, work, loss : numpy.ndarray
        At the end of the sample, or of the last completed substep.
    status : int
        ``STATUS_OK``, ``STATUS_POSE`` (``x`` the pose at the start of the substep that failed) or
        ``STATUS_END_STOP`` (``x`` at or beyond the end stop) of :mod:`pus6.hardware.actuation_kernels`.
    elapsed : float
        Time (s) from the sample to the end of the last completed substep.
    """
    n = (wanted.shape[0] - 1) // 2
    dt = h / n
    chain = _drives.force_chain(drive)
    vector = _drives.chain_vector(drive) if address != 0 else np.empty(0)
    body = (harness_k, harness_d, mass, stiffness, damping, sag)
    for m in range(n):
        lag1, lag2, lag4 = _drives.stage_lags(start, target, m * dt, dt, drive[0])
        stage, s = wanted[2 * m : 2 * m + 3], strength[2 * m : 2 * m + 3]
        if address == 0:
            x_next, v_next, y_next, w_next, work_next, loss_next = coupled_drive_substep(
                x, x_dot, y, y_dot, work, loss, lag1, lag2, lag4, wrench, stage, s, dt, chain, packed, exact, scale,
                *body)
        else:
            x_next, v_next, y_next, w_next, work_next, loss_next = _native_coupled_substep(
                address, (x, x_dot, y, y_dot, work, loss, lag1, lag2, lag4, wrench, stage, s), dt, vector, packed,
                scale, body, buffers)
        if not (np.isfinite(x_next).all() and np.isfinite(v_next).all()):
            return x, x_dot, y, y_dot, work, loss, _drives.STATUS_POSE, m * dt
        x, x_dot, y, y_dot, work, loss = x_next, v_next, y_next, w_next, work_next, loss_next
        if _drives.at_end_stop(_kin.slider_positions(x, packed), stroke):
            return x, x_dot, y, y_dot, work, loss, _drives.STATUS_END_STOP, (m + 1) * dt
    return x, x_dot, y, y_dot, work, loss, _drives.STATUS_OK, h


@njit
def _native_coupled_substep(address, state, dt, chain, packed, scale, body, buffers):
    """:func:`coupled_drive_substep`'s results by the generated C at ``address``: ``state`` its arrays from
    ``x`` to ``strength`` (each C-contiguous), ``chain`` a :func:`~pus6.hardware.actuation_kernels.chain_vector`,
    ``body`` the harness's and the child's six vectors."""
    pointers, _, scalar = buffers
    x, x_dot, y, y_dot, work, loss, lag1, lag2, lag4, wrench, wanted, strength = state
    for slot, array in enumerate((x, x_dot, y, y_dot, work, loss, lag1, lag2, lag4, wrench)):
        pointers[slot] = array.ctypes.data
    pointers[10], pointers[11] = wanted.ctypes.data, strength.ctypes.data
    scalar[0] = dt
    pointers[12], pointers[13], pointers[14], pointers[15] = scalar.ctypes.data, chain.ctypes.data, \
        packed.ctypes.data, scale.ctypes.data
    results = _run_with_body(address, buffers, body, 16, 6)
    return results[0], results[1], results[2], results[3], results[4], results[5]


@njit
def free_child_rk4(y, y_dot, wanted, strength, h, mass, stiffness, damping, sag):
    """The child alone (no harness) one RK4 step of ``h`` (s) on; arguments as :func:`coupled_rk4`."""
    zero = np.zeros(6)
    return _child_rk4(y, y_dot, wanted, strength, h, zero, zero, zero, False, mass, stiffness, damping, sag)


@njit
def held_child_rk4(x, y, y_dot, wanted, strength, h, harness_k, harness_d, mass, stiffness, damping, sag):
    """The child one RK4 step of ``h`` (s) on against the platform held at rest at ``x`` (its brakes clamp it,
    :mod:`pus6.hardware.safe_stop`): the harness's pull from that pose at zero rate at every stage; arguments as
    :func:`coupled_rk4`."""
    return _child_rk4(y, y_dot, wanted, strength, h, x, harness_k, harness_d, True, mass, stiffness, damping, sag)


@njit
def _child_rk4(y, y_dot, wanted, strength, h, x, harness_k, harness_d, harnessed, mass, stiffness, damping, sag):
    """The child one RK4 step on, pulled by the harness from the platform at rest at ``x`` where ``harnessed``,
    else alone."""
    zero = np.zeros(6)
    ky = np.empty((4, 6))
    kw = np.empty((4, 6))
    for i in range(4):
        a = _STAGE_WEIGHT[i] * h
        ys = y + a * ky[i - 1] if i else y
        ws = y_dot + a * kw[i - 1] if i else y_dot
        j = _STAGE_TIME[i]
        phi = harness_force(x, zero, ys, ws, harness_k, harness_d) if harnessed else zero
        ky[i] = ws
        kw[i] = child_acceleration(strength[j], ys, ws, wanted[j, 0], wanted[j, 1], wanted[j, 2], phi, mass,
                                   stiffness, damping, sag)
    return _rk4_end(y, ky, h), _rk4_end(y_dot, kw, h)
