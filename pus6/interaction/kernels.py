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
from ..hardware import actuation_kernels as _drives
from ..model import kinematics as _kin
from ..model.dynamics import forward_dynamics
from ..model.kinematics import twist_map
from ..model.small_linalg import solve

__all__ = ["child_acceleration", "coupled_drive_rk4", "coupled_rk4", "coupled_rk4_from", "free_child_rk4", "harness_force",
           "held_child_rk4", "own_effort", "platform_wrench"]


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
def child_acceleration(s, y, y_dot, yw, yw_dot, yw_ddot, phi, mass, stiffness, damping, sag):
    """The child's ``y'' = M_c^-1 (f_own - phi)`` (m/s^2, rad/s^2) under the harness's pull ``phi`` on the platform."""
    return (own_effort(s, y, y_dot, yw, yw_dot, yw_ddot, mass, stiffness, damping, sag) - phi) / mass


#: The RK4 stages: which of the three stage times (start, middle, end) each takes, and its step fraction.
_STAGE_TIME = (0, 1, 1, 2)
_STAGE_WEIGHT = (0.0, 0.5, 0.5, 1.0)


@njit
def _stage_start(i, step, x, x_dot, y, y_dot, kx, kv, ky, kw):
    """The platform's and the child's state at RK4 stage ``i`` of a step ``step`` (s) from ``(x, x', y, y')``,
    with the rates ``kx, kv, ky, kw`` (4, 6) of the stages before it."""
    if i == 0:
        return x, x_dot, y, y_dot
    a = _STAGE_WEIGHT[i] * step
    return x + a * kx[i - 1], x_dot + a * kv[i - 1], y + a * ky[i - 1], y_dot + a * kw[i - 1]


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
    x_ddot = forward_dynamics(x, x_dot, tau, wrench + platform_wrench(x, phi, exact), packed, exact, scale)
    return coupled_rk4_from(x, x_dot, x_ddot, y, y_dot, tau, wrench, wanted, strength, h, packed, exact, scale,
                            harness_k, harness_d, mass, stiffness, damping, sag)


@njit
def coupled_rk4_from(x, x_dot, x_ddot, y, y_dot, tau, wrench, wanted, strength, h, packed, exact, scale, harness_k,
                     harness_d, mass, stiffness, damping, sag):
    """:func:`coupled_rk4` from the platform's acceleration at its start, ``x_ddot`` (m/s^2, rad/s^2: the forward
    dynamics under ``tau`` and ``wrench`` plus the harness's wrench, as the compiled loop records it)."""
    kx = np.empty((4, 6))
    kv = np.empty((4, 6))
    ky = np.empty((4, 6))
    kw = np.empty((4, 6))
    for i in range(4):
        xs, vs, ys, ws = _stage_start(i, h, x, x_dot, y, y_dot, kx, kv, ky, kw)
        j = _STAGE_TIME[i]
        phi = harness_force(xs, vs, ys, ws, harness_k, harness_d)
        kx[i] = vs
        kv[i] = x_ddot if i == 0 else forward_dynamics(xs, vs, tau, wrench + platform_wrench(xs, phi, exact), packed,
                                                       exact, scale)
        ky[i] = ws
        kw[i] = child_acceleration(strength[j], ys, ws, wanted[j, 0], wanted[j, 1], wanted[j, 2], phi, mass,
                                   stiffness, damping, sag)
    return _rk4_end(x, kx, h), _rk4_end(x_dot, kv, h), _rk4_end(y, ky, h), _rk4_end(y_dot, kw, h)


@njit
def coupled_drive_rk4(x, x_dot, y, y_dot, work, loss, start, target, wrench, wanted, strength, h, drive, stroke, packed,
                      exact, scale, harness_k, harness_d, mass, stiffness, damping, sag, address, buffers):
    """The RK4 substeps of one sample of ``h`` (s) of platform ``(x, x')`` and child ``(y, y')`` coupled by the
    harness, the platform under the drives (docs/assistance.md, "Drives with the child").

    ``wanted`` (2n + 1, 3, 6) holds the child's wanted pose, rate and acceleration and ``strength`` (2n + 1,)
    its strength at ``t + j dt / 2``, ``j = 0 .. 2n``, for ``n`` substeps of ``dt = h / n``; ``work``,
    ``loss`` (J), ``start`` (the current loop's output at the sample, N), ``target`` (the held saturated
    command, N), ``drive`` and ``stroke`` as in :func:`pus6.hardware.actuation_kernels.advance`. Each substep
    is :func:`pus6.hardware.actuation_kernels.drive_substep`'s under the wrench ``wrench + T^-T phi`` of the
    harness at every stage, with the child's :func:`coupled_rk4` stage beside it. ``address``: the generated
    ``loop_drive_rates_<map>`` that computes the platform's stage rates (the same bits,
    :func:`pus6.hardware.actuation_kernels.native_stage_rates`, with the call ``buffers``), or 0 for numba.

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
    results = np.empty(18)
    kx = np.empty((4, 6))
    kv = np.empty((4, 6))
    ky = np.empty((4, 6))
    kw = np.empty((4, 6))
    kp = np.empty((4, 6))
    kl = np.empty((4, 6))
    for m in range(n):
        lags = _drives.stage_lags(start, target, m * dt, dt, drive[0])
        for i in range(4):
            xs, vs, ys, ws = _stage_start(i, dt, x, x_dot, y, y_dot, kx, kv, ky, kw)
            j = 2 * m + _STAGE_TIME[i]
            phi = harness_force(xs, vs, ys, ws, harness_k, harness_d)
            kx[i] = vs
            stage_wrench = wrench + platform_wrench(xs, phi, exact)
            if address == 0:
                kv[i], kp[i], kl[i] = _drives.stage_rates(xs, vs, lags[_STAGE_TIME[i]], stage_wrench, chain, packed,
                                                           exact, scale)
            else:
                kv[i], kp[i], kl[i] = _drives.native_stage_rates(address, xs, vs, lags[_STAGE_TIME[i]], stage_wrench,
                                                                  vector, packed, scale, buffers, results)
            ky[i] = ws
            kw[i] = child_acceleration(strength[j], ys, ws, wanted[j, 0], wanted[j, 1], wanted[j, 2], phi, mass,
                                       stiffness, damping, sag)
        x_next, v_next = _rk4_end(x, kx, dt), _rk4_end(x_dot, kv, dt)
        if not (np.isfinite(x_next).all() and np.isfinite(v_next).all()):
            return x, x_dot, y, y_dot, work, loss, _drives.STATUS_POSE, m * dt
        y, y_dot, work, loss = _rk4_end(y, ky, dt), _rk4_end(y_dot, kw, dt), _rk4_end(work, kp, dt), _rk4_end(loss, kl, dt)
        x, x_dot = x_next, v_next
        if _drives.at_end_stop(_kin.slider_positions(x, packed), stroke):
            return x, x_dot, y, y_dot, work, loss, _drives.STATUS_END_STOP, (m + 1) * dt
    return x, x_dot, y, y_dot, work, loss, _drives.STATUS_OK, h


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
