"""Compiled kernels of the child in the loop (numba): the one place of each formula of :mod:`.child`,
:mod:`.harness` and :mod:`.coupled`, which their classes call.

The formulas are those of the modules' docstrings: the child's own effort, the harness's generalised force
and its wrench on the platform, the child's acceleration, and one RK4 step of platform and child together
(the platform's forward dynamics is :func:`pus6.model.dynamics.forward_dynamics`).
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from ..model.dynamics import forward_dynamics
from ..model.kinematics import twist_map
from ..model.small_linalg import solve

__all__ = ["child_acceleration", "coupled_rk4", "coupled_rk4_from", "free_child_rk4", "harness_force", "own_effort", "platform_wrench"]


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
    stage_of = (0, 1, 1, 2)
    weight = (0.0, 0.5, 0.5, 1.0)
    for i in range(4):
        if i == 0:
            xs, vs, ys, ws = x, x_dot, y, y_dot
        else:
            a = weight[i] * h
            xs, vs, ys, ws = x + a * kx[i - 1], x_dot + a * kv[i - 1], y + a * ky[i - 1], y_dot + a * kw[i - 1]
        j = stage_of[i]
        phi = harness_force(xs, vs, ys, ws, harness_k, harness_d)
        kx[i] = vs
        kv[i] = x_ddot if i == 0 else forward_dynamics(xs, vs, tau, wrench + platform_wrench(xs, phi, exact), packed,
                                                       exact, scale)
        ky[i] = ws
        kw[i] = child_acceleration(strength[j], ys, ws, wanted[j, 0], wanted[j, 1], wanted[j, 2], phi, mass,
                                   stiffness, damping, sag)
    sixth = h / 6.0
    return (x + sixth * (kx[0] + 2.0 * kx[1] + 2.0 * kx[2] + kx[3]),
            x_dot + sixth * (kv[0] + 2.0 * kv[1] + 2.0 * kv[2] + kv[3]),
            y + sixth * (ky[0] + 2.0 * ky[1] + 2.0 * ky[2] + ky[3]),
            y_dot + sixth * (kw[0] + 2.0 * kw[1] + 2.0 * kw[2] + kw[3]))


@njit
def free_child_rk4(y, y_dot, wanted, strength, h, mass, stiffness, damping, sag):
    """The child alone (no harness) one RK4 step of ``h`` (s) on; arguments as :func:`coupled_rk4`."""
    zero = np.zeros(6)
    ky = np.empty((4, 6))
    kw = np.empty((4, 6))
    stage_of = (0, 1, 1, 2)
    weight = (0.0, 0.5, 0.5, 1.0)
    for i in range(4):
        a = weight[i] * h
        ys = y + a * ky[i - 1] if i else y
        ws = y_dot + a * kw[i - 1] if i else y_dot
        j = stage_of[i]
        ky[i] = ws
        kw[i] = child_acceleration(strength[j], ys, ws, wanted[j, 0], wanted[j, 1], wanted[j, 2], zero, mass,
                                   stiffness, damping, sag)
    sixth = h / 6.0
    return (y + sixth * (ky[0] + 2.0 * ky[1] + 2.0 * ky[2] + ky[3]),
            y_dot + sixth * (kw[0] + 2.0 * kw[1] + 2.0 * kw[2] + kw[3]))
