"""Dynamics of the 6-PUS mechanism by the principle of virtual work (SPEC.md §4): kernels.

Bodies: the platform (with an optional rigid payload), 6 sliders and 6 links. Each enters
through its Jacobian with respect to the platform twist ``t = [v_p; omega]`` (Eqs. 16–23)
and its inertia-plus-gravity wrench (Eqs. 24–26); summing ``J_k^T F_k`` (Eq. 27) gives the
mass matrix ``M_t``, the velocity-product term ``b_t`` (the accelerations of Eqs. 11–15 at
zero twist rate) and the gravity term ``g_t``.

Leg bodies in compact form. With ``d_dot_i = J_inv,i t`` (Eq. 18), ``v_ai = J_a,i t``
(Eq. 17) and ``u_i = v_ai - d_dot_i s`` (normal to ``e_i``), Eq. 22's link Jacobians reduce
to ``J_vl,i = (s J_inv,i + J_a,i) / 2`` (centre of mass at mid-link) and
``J_wl,i = e~_i (J_a,i - s J_inv,i) / l``. Because the link spin is not modelled, its
inertia acts only through the transverse moment ``c`` (``I_l omega_l = c omega_l``, and the
gyroscopic term vanishes), and ``de_i/dt x u_i = 0``. The inertia force of slider and link of
leg i then sums to

    J_inv,i^T (A d_ddot_i + B s . a_ai) + J_a,i^T (B d_ddot_i s + C a_ai),
    A = m_b + m_l/4 + c/l^2,  B = m_l/4 - c/l^2,  C = m_l/4 + c/l^2,

with the slider acceleration ``d_ddot_i`` (Eq. 13) and the S-joint acceleration ``a_ai``
(Eq. 11). This is the same virtual work as Eq. 27, evaluated without forming the 3x6 link
Jacobians. ``tests/test_dynamics.py`` checks it against the kinetic energy summed body by
body from their own velocities.

In the pose coordinates ``x`` (``t = T x_dot``, ``t_dot = T x_ddot + dT/dt x_dot``) the
standard form (Eq. 28) ``M x_ddot + C x_dot + G = J^T tau + F_ext`` has
``M = T^T M_t T``, ``C x_dot = T^T (M_t dT/dt x_dot + b_t)``, ``G = T^T g_t``,
``J = J_inv T`` and ``F_ext = T^T [f; n]``. No finite differences anywhere.

Modelling error (Eq. 29) scales the three terms: ``(1 + eps_M) M``, ``(1 + eps_C) C x_dot``,
``(1 + eps_G) G``; it is passed as ``scale = [1 + eps_M, 1 + eps_C, 1 + eps_G]``.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit, njit_parallel, prange
from .._native.call import POINTER_SLOTS, call_buffers, run
from . import vec3
from .kinematics import (
    _LAYOUT,
    STATUS_OK,
    leg_accelerations,
    leg_jacobian_row,
    leg_pose,
    leg_rates,
    packed_row,
    rail_axis,
    slider_positions,
    state_status,
    twist_map_bias_into,
    twist_map_into,
    twist_map_solve_into,
)
from .rotations import matrix_from_euler_xyz, matrix_from_euler_xyz_into
from .small_linalg import (
    block_view,
    cholesky_solve_in_place,
    matmul_into,
    matvec,
    matvec_into,
    matvec_transposed_into,
    solve_columns_in_place,
)

__all__ = [
    "dynamics_terms",
    "dynamics_terms_into",
    "TERMS_WORK_SIZE",
    "twist_terms_into",
    "TWIST_WORK_SIZE",
    "inverse_dynamics",
    "actuator_forces",
    "forward_dynamics",
    "forward_dynamics_batch",
    "inverse_dynamics_batch",
    "mass_matrix_batch",
    "MAX_RK4_STEP",
    "MAX_SUBSTEPS",
    "rk4_substeps",
    "substep_count",
    "rk4_step",
    "rk4_step_from",
    "integrate_held",
    "integrate_held_from",
    "integrate_held_checked",
    "integrate_held_batch",
    "all_finite",
    "lumped_uncertainty",
    "twist_terms",
    "TWIST_TERMS_SIZE",
    "TWIST_TERMS_RESULTS",
    "twist_terms_views",
    "acceleration_from_terms",
    "forces_from_terms",
    "uncertainty_from_terms",
    "kinetic_energy",
    "potential_energy",
]

#: Longest RK4 step of the plant between two samples (s), with ideal actuators: one step per
#: sample at h = 1 ms. docs/fmu.md (Speed) gives its error against finer steps, open and closed
#: loop (tests/test_fmu_docs.py reruns both): fourth order, and in closed loop the loop's
#: amplification of round-off, far below the tracking errors. The plant FMUs' ``max_step`` and the drive model's
#: substeps (:meth:`pus6.hardware.actuation.Actuation.substeps`) start from it.
MAX_RK4_STEP = 1e-3


#: The most RK4 steps one sample period may take (:func:`rk4_substeps`; the FMUs' ``fmi2DoStep``,
#: ``PUS6_MAX_SUBSTEPS`` in the native FMUs' ``config.h``): a longer period is refused before its
#: count becomes an integer (at ~16 us per plant RK4 step, at most ~16 s of computing in one call).
MAX_SUBSTEPS = 1_000_000


def rk4_substeps(step: float, max_step: float = MAX_RK4_STEP) -> int:
    """RK4 steps per sample period ``step`` (s) so that each is at most ``max_step`` (s); at least 1.

    Raises
    ------
    ValueError
        If ``step`` or ``max_step`` is not a positive finite number, or the period needs more than
        :data:`MAX_SUBSTEPS` steps.
    """
    if not (math.isfinite(step) and step > 0.0 and math.isfinite(max_step) and max_step > 0.0):
        raise ValueError(f"a step of {step!r} s with RK4 steps of at most {max_step!r} s: both must be positive and finite")
    if step / max_step - 1e-9 > MAX_SUBSTEPS:
        raise ValueError(f"a step of {step:g} s needs {math.ceil(step / max_step - 1e-9):g} RK4 steps of at most "
                         f"{max_step:g} s; at most {MAX_SUBSTEPS} are allowed in one step")
    return substep_count(step, max_step)


@njit
def substep_count(step, max_step):
    """:func:`rk4_substeps` without its checks (``step``, ``max_step`` positive and finite, s): the
    fewest steps of at most ``max_step`` that make up ``step`` (a step within 1e-9 of a whole
    number of ``max_step`` counts as that number); at least 1."""
    return max(1, math.ceil(step / max_step - 1e-9))


_G = _LAYOUT["gravity"][0]
_IP = _LAYOUT["platform_inertia"][0]
_IPAY = _LAYOUT["payload_inertia"][0]
_CPAY = _LAYOUT["payload_com"][0]
_MP = _LAYOUT["platform_mass"][0]
_MB = _LAYOUT["slider_mass"][0]
_ML = _LAYOUT["link_mass"][0]
_ILT = _LAYOUT["link_inertia_transverse"][0]
_L = _LAYOUT["link_length"][0]
_B = _LAYOUT["rail_points"][0]
_MPAY = _LAYOUT["payload_mass"][0]


@njit
def _add_outer_lower(M, p, q):
    """``M += p q^T + q p^T`` for 6-vectors ``p``, ``q``, lower triangle only (symmetric rank-2 update)."""
    for r in range(6):
        for c in range(r + 1):
            M[r, c] += p[r] * q[c] + q[r] * p[c]


@njit
def _add_joint_force(out, a, y):
    """``out += J_a^T y = [y; a x y]`` for a force ``y`` at the joint ``a`` (J_a = [I, -a~])."""
    moment = vec3.cross(a, y)
    for k in range(3):
        out[k] += y[k]
        out[3 + k] += moment[k]


@njit
def _add_point_mass_gram_lower(M, k, c):
    """``M += k J_c^T J_c`` with ``J_c = [I, -c~]``: a point mass ``k`` at ``c`` from P, lower triangle only.

    ``J_c^T J_c = [[I, -c~], [c~, |c|^2 I - c c^T]]``.
    """
    cc = vec3.dot(c, c)
    for r in range(3):
        M[r, r] += k
        M[3 + r, 3 + r] += k * cc
        for q in range(r + 1):
            M[3 + r, 3 + q] -= k * c[r] * c[q]
    # c~ = [[0, -cz, cy], [cz, 0, -cx], [-cy, cx, 0]] in the lower-left block.
    for r, q, sign, comp in ((0, 1, -1.0, 2), (0, 2, 1.0, 1), (1, 0, 1.0, 2), (1, 2, -1.0, 0), (2, 0, -1.0, 1), (2, 1, 1.0, 0)):
        M[3 + r, q] += sign * k * c[comp]


@njit
def _mirror_lower(M):
    """Copy the lower triangle of the square ``M`` onto its upper triangle."""
    for r in range(M.shape[0]):
        for c in range(r):
            M[c, r] = M[r, c]


@njit
def dynamics_terms(x: np.ndarray, x_dot: np.ndarray, packed: np.ndarray, exact: bool):
    """Nominal dynamics terms of Eq. 28 at one state (pose coordinates).

    Parameters
    ----------
    x : numpy.ndarray, shape (6,)
        Pose (m, rad).
    x_dot : numpy.ndarray, shape (6,)
        Pose rate (m/s, rad/s).
    packed : numpy.ndarray
        Output of :func:`pus6.model.kinematics.pack_parameters`.
    exact : bool
        True for the exact Euler-rate map, False for the paper's ``omega = rates``.

    Returns
    -------
    M : numpy.ndarray, shape (6, 6)
        Mass matrix (kg, kg m, kg m^2 blocks).
    c : numpy.ndarray, shape (6,)
        Velocity-product term ``C(x, x_dot) x_dot`` (N, N m).
    g : numpy.ndarray, shape (6,)
        Gravity term ``G(x)`` (N, N m).
    J : numpy.ndarray, shape (6, 6)
        Jacobian ``d_dot = J x_dot``.
    T : numpy.ndarray, shape (6, 6)
        Twist map, ``[v_p; omega] = T x_dot``.
    d : numpy.ndarray, shape (6,)
        Slider positions (m); NaN marks an unreachable leg.
    """
    M = np.empty((6, 6))
    c = np.empty(6)
    g = np.empty(6)
    J = np.empty((6, 6))
    T = np.empty((6, 6))
    d = np.empty(6)
    dynamics_terms_into(x, x_dot, packed, exact, M, c, g, J, T, d, np.empty(TERMS_WORK_SIZE))
    return M, c, g, J, T, d


# Work array of twist_terms_into: (offset, rows, columns) of each intermediate.
_V_R = (0, 3, 3)  # R
_V_RI = (9, 3, 3)  # R I^p (either body)
_V_IO = (18, 3, 3)  # platform inertia in the world frame
_V_IC = (27, 3, 3)  # payload inertia in the world frame
_V_TWIST = (36, 6, 1)  # [v_p; omega]
_V_ROW = (42, 6, 1)  # row i of J_inv
_V_RAIL = (48, 6, 1)  # J_a,i^T s = [s; a_i x s], then u of the rank-2 update
#: Length of the work array of :func:`twist_terms_into`.
TWIST_WORK_SIZE = 54

# Work array of dynamics_terms_into: the twist-coordinate terms, then the pose-coordinate intermediates.
_W_MT = (0, 6, 6)  # M_t, mass matrix in twist coordinates
_W_BT = (36, 6, 1)  # b_t
_W_GT = (42, 6, 1)  # g_t
_W_JINV = (48, 6, 6)  # J_inv
_W_TWIST_WORK = (84, TWIST_WORK_SIZE, 1)  # work of twist_terms_into
_W_MTT = (84 + TWIST_WORK_SIZE, 6, 6)  # M_t T
_W_BIAS = (120 + TWIST_WORK_SIZE, 6, 1)  # dT/dt x_dot
_W_ED = (126 + TWIST_WORK_SIZE, 3, 3)  # dE/dt
_W_SUM = (135 + TWIST_WORK_SIZE, 6, 1)  # M_t dT/dt x_dot + b_t
#: Length of the work array of :func:`dynamics_terms_into`.
TERMS_WORK_SIZE = 141 + TWIST_WORK_SIZE


@njit
def _matrix(work, part):
    """The ``(offset, rows, columns)`` part of a flat work array as a (rows, columns) view
    (:func:`pus6.model.small_linalg.block_view`)."""
    start, rows, columns = part
    return block_view(work, start, rows, columns)


@njit
def _vector(work, part):
    """The ``(offset, rows, 1)`` part of a flat work array as a vector view."""
    start, rows, _ = part
    return work[start : start + rows]


@njit
def dynamics_terms_into(x, x_dot, packed, exact, M, c, g, J, T, d, work) -> None:
    """:func:`dynamics_terms` written into ``M, c, g, J, T, d`` (shapes as its results).

    :func:`dynamics_terms` calls this. Nothing is allocated: every intermediate lives in
    ``work``, a float array of :data:`TERMS_WORK_SIZE` entries that must not overlap the outputs.
    """
    M_t = _matrix(work, _W_MT)
    b_t = _vector(work, _W_BT)
    g_t = _vector(work, _W_GT)
    J_inv = _matrix(work, _W_JINV)
    twist_terms_into(x, x_dot, packed, exact, M_t, b_t, g_t, J_inv, T, d, _vector(work, _W_TWIST_WORK))
    M_t_T = _matrix(work, _W_MTT)
    matmul_into(M_t, T, M_t_T)
    matmul_into(T.T, M_t_T, M)
    bias = _vector(work, _W_BIAS)
    twist_map_bias_into(x, x_dot, exact, bias, _matrix(work, _W_ED))
    total = _vector(work, _W_SUM)
    matvec_into(M_t, bias, total)
    for k in range(6):
        total[k] += b_t[k]
    matvec_transposed_into(T, total, c)
    matvec_transposed_into(T, g_t, g)
    matmul_into(J_inv, T, J)


@njit
def twist_terms_into(x, x_dot, packed, exact, M_t, b_t, g_t, J_inv, T, d, work) -> None:
    """The dynamics in twist coordinates ``t = [v_p; omega] = T x_dot`` (module docstring).

    ``M_t t_dot + b_t + g_t = J_inv^T tau + [f; n]`` with ``t_dot = T x_ddot + dT/dt x_dot``.

    Parameters
    ----------
    x, x_dot, packed, exact
        As in :func:`dynamics_terms`.
    M_t : numpy.ndarray, shape (6, 6)
        Out: mass matrix in twist coordinates (kg, kg m, kg m^2 blocks), symmetric.
    b_t, g_t : numpy.ndarray, shape (6,)
        Out: velocity-product and gravity terms (N, N m).
    J_inv : numpy.ndarray, shape (6, 6)
        Out: inverse Jacobian, ``d_dot = J_inv t`` (m/m, m/rad).
    T : numpy.ndarray, shape (6, 6)
        Out: the twist map (:func:`pus6.model.kinematics.twist_map`).
    d : numpy.ndarray, shape (6,)
        Out: slider positions (m); NaN marks an unreachable leg.
    work : numpy.ndarray, shape (TWIST_WORK_SIZE,)
        Scratch space (:data:`TWIST_WORK_SIZE`), not overlapping the outputs.
    """
    gravity = packed_row(packed, _G, 0)
    R = _matrix(work, _V_R)
    matrix_from_euler_xyz_into(x[3:6], R)
    twist_map_into(x, exact, T)
    twist = _vector(work, _V_TWIST)
    matvec_into(T, x_dot, twist)
    v = (twist[0], twist[1], twist[2])
    w = (twist[3], twist[4], twist[5])
    for r in range(6):
        b_t[r] = 0.0
        g_t[r] = 0.0
        for q in range(6):
            M_t[r, q] = 0.0
    _set_platform_terms(M_t, b_t, g_t, packed, gravity, R, w, work)
    _add_leg_terms(M_t, b_t, g_t, J_inv, d, packed, gravity, R, (x[0], x[1], x[2]), v, w, work)
    _add_payload_terms(M_t, b_t, g_t, packed, gravity, R, w, work)
    _mirror_lower(M_t)  # every update above wrote the lower triangle only


@njit
def _set_platform_terms(M_t, b_t, g_t, packed, gravity, R, w, work) -> None:
    """The platform about its centre of mass P, written into the zeroed ``M_t`` (lower
    triangle), ``b_t`` and ``g_t`` of :func:`twist_terms_into`.

    Parameters
    ----------
    M_t, b_t, g_t
        Out, as in :func:`twist_terms_into` (zero before the call).
    packed : numpy.ndarray
        Mechanism parameters (:func:`pus6.model.kinematics.pack_parameters`).
    gravity : tuple of 3 float
        Gravitational acceleration (m/s^2).
    R : numpy.ndarray, shape (3, 3)
        Platform orientation.
    w : tuple of 3 float
        Angular velocity of the platform (rad/s).
    work : numpy.ndarray
        The work array of :func:`twist_terms_into` (its platform-inertia parts).
    """
    m_p = packed[_MP]
    R_I = _matrix(work, _V_RI)
    I_o = _matrix(work, _V_IO)
    matmul_into(R, _matrix(packed, (_IP, 3, 3)), R_I)
    matmul_into(R_I, R.T, I_o)
    for k in range(3):
        M_t[k, k] = m_p
        g_t[k] = -m_p * gravity[k]
    for r in range(3):
        for q in range(r + 1):
            M_t[3 + r, 3 + q] = I_o[r, q]
    gyro = vec3.cross(w, vec3.matvec(I_o, w))
    for k in range(3):
        b_t[3 + k] = gyro[k]


@njit
def _add_leg_terms(M_t, b_t, g_t, J_inv, d, packed, gravity, R, position, v, w, work) -> None:
    """Sliders and links, leg by leg in compact form (module docstring), added to ``M_t``
    (lower triangle), ``b_t`` and ``g_t``; the rows of ``J_inv`` and the slider positions ``d``
    written on the way.

    Parameters
    ----------
    M_t, b_t, g_t, J_inv, d
        Out, as in :func:`twist_terms_into`.
    packed, gravity, R, w, work
        As in :func:`_set_platform_terms` (the leg parts of ``work``).
    position : tuple of 3 float
        Platform position (m).
    v : tuple of 3 float
        Platform velocity (m/s).
    """
    s = rail_axis(packed)
    m_b = packed[_MB]
    m_l = packed[_ML]
    length = packed[_L]
    zero = (0.0, 0.0, 0.0)
    transverse = packed[_ILT] / (length * length)
    coef_a = m_b + 0.25 * m_l + transverse
    coef_b = 0.25 * m_l - transverse
    coef_c = 0.25 * m_l + transverse
    weight_along_rail = (m_b + 0.5 * m_l) * vec3.dot(s, gravity)
    link_weight = vec3.scale(-0.5 * m_l, gravity)
    row = _vector(work, _V_ROW)
    rail = _vector(work, _V_RAIL)
    for i in range(6):
        a, d_i, e, _ = leg_pose(R, position, packed, i)
        d[i] = d_i
        linear, angular = leg_jacobian_row(a, e, packed)
        a_cross_s = vec3.cross(a, s)
        for k in range(3):
            row[k] = linear[k]
            row[3 + k] = angular[k]
            rail[k] = s[k]
            rail[3 + k] = a_cross_s[k]
        J_inv[i] = row
        # M_t += A J_inv,i^T J_inv,i + B (J_inv,i^T s^T J_a,i + transpose) + C J_a^T J_a, the first
        # two as one rank-2 update r u^T + u r^T with u = A r / 2 + B [s; a x s].
        for k in range(6):
            rail[k] = 0.5 * coef_a * row[k] + coef_b * rail[k]
        _add_outer_lower(M_t, row, rail)
        _add_point_mass_gram_lower(M_t, coef_c, a)

        u = leg_rates(a, e, packed, v, w)[2]
        acc_a, d_ddot = leg_accelerations(a, e, packed, u, w, zero, zero)
        _add_joint_force(b_t, a, vec3.add(vec3.scale(coef_b * d_ddot, s), vec3.scale(coef_c, acc_a)))
        _add_joint_force(g_t, a, link_weight)
        along_rail = coef_a * d_ddot + coef_b * vec3.dot(s, acc_a)
        for k in range(6):
            b_t[k] += along_rail * row[k]
            g_t[k] -= weight_along_rail * row[k]


@njit
def _add_payload_terms(M_t, b_t, g_t, packed, gravity, R, w, work) -> None:
    """The payload, rigid on the platform, added to ``M_t`` (lower triangle), ``b_t`` and ``g_t``.

    Its centre of mass is ``c = R c^p``, its own inertia about ``c``. Always evaluated (a zero
    payload adds exact zeros): no branch on a computed value, so that pus6.codegen can
    generate this kernel. Arguments as in :func:`_set_platform_terms` (the payload parts of ``work``).
    """
    m_pay = packed[_MPAY]
    c_w = vec3.matvec(R, packed_row(packed, _CPAY, 0))
    R_I = _matrix(work, _V_RI)
    I_c = _matrix(work, _V_IC)
    matmul_into(R, _matrix(packed, (_IPAY, 3, 3)), R_I)
    matmul_into(R_I, R.T, I_c)
    _add_point_mass_gram_lower(M_t, m_pay, c_w)
    for r in range(3):
        for q in range(r + 1):
            M_t[3 + r, 3 + q] += I_c[r, q]
    _add_joint_force(b_t, c_w, vec3.scale(m_pay, vec3.cross(w, vec3.cross(w, c_w))))
    gyro = vec3.cross(w, vec3.matvec(I_c, w))
    for k in range(3):
        b_t[3 + k] += gyro[k]
    _add_joint_force(g_t, c_w, vec3.scale(-m_pay, gravity))


# A flat work array holding the results of twist_terms_into, dT/dt x_dot, then their work arrays.
_F_MT = (0, 6, 6)  # M_t
_F_BT = (36, 6, 1)  # b_t
_F_GT = (42, 6, 1)  # g_t
_F_JINV = (48, 6, 6)  # J_inv
_F_T = (84, 6, 6)  # T
_F_D = (120, 6, 1)  # d
_F_BIAS = (126, 6, 1)  # dT/dt x_dot
_F_ED = (132, 3, 3)  # dE/dt
_F_WORK = (141, TWIST_WORK_SIZE, 1)  # work of twist_terms_into
#: Length of the work array of :func:`twist_terms`.
TWIST_TERMS_SIZE = 141 + TWIST_WORK_SIZE
#: Entries of that work array holding the results (``work[:TWIST_TERMS_RESULTS]``).
TWIST_TERMS_RESULTS = 132


@njit
def twist_terms_views(work):
    """The results of :func:`twist_terms` as views of its work array, ``(M_t, b_t, g_t, J_inv, T,
    bias, d)``: what the sampled loop takes when the generated C (:mod:`pus6._native.kernels`)
    wrote them there."""
    M_t, b_t, g_t = _matrix(work, _F_MT), _vector(work, _F_BT), _vector(work, _F_GT)
    J_inv, T, bias, d = _matrix(work, _F_JINV), _matrix(work, _F_T), _vector(work, _F_BIAS), _vector(work, _F_D)
    return M_t, b_t, g_t, J_inv, T, bias, d


@njit
def twist_terms(x, x_dot, packed, exact, work):
    """The dynamics terms in twist coordinates at one state, as views of ``work``.

    :func:`twist_terms_into` and ``dT/dt x_dot``: what :func:`forward_dynamics`,
    :func:`lumped_uncertainty` and :func:`actuator_forces` start from. The sampled loop computes
    them once per sample and passes them to the ``*_from_terms`` functions.

    Parameters
    ----------
    x, x_dot, packed, exact
        As in :func:`dynamics_terms`.
    work : numpy.ndarray, shape (TWIST_TERMS_SIZE,)
        Holds the results (:data:`TWIST_TERMS_SIZE`).

    Returns
    -------
    tuple
        ``(M_t, b_t, g_t, J_inv, T, bias, d)``: :func:`twist_terms_into`'s outputs and
        ``bias = dT/dt x_dot`` (rad/s^2 in the rotational part).
    """
    M_t, b_t, g_t, J_inv, T, bias, d = twist_terms_views(work)
    twist_terms_into(x, x_dot, packed, exact, M_t, b_t, g_t, J_inv, T, d, _vector(work, _F_WORK))
    twist_map_bias_into(x, x_dot, exact, bias, _matrix(work, _F_ED))
    return M_t, b_t, g_t, J_inv, T, bias, d


@njit
def forward_dynamics(x, x_dot, tau, wrench, packed, exact, scale):
    """Pose acceleration ``x_ddot = M^-1 (J^T tau + F_ext - C x_dot - G)`` with model scaling.

    Solved in twist coordinates, without forming ``M``: multiplying Eq. 28 (with the scaling
    of Eq. 29) by ``T^-T`` gives ``(1 + eps_M) M_t (T x_ddot) = J_inv^T tau + [f; n]
    - (1 + eps_C) (M_t dT/dt x_dot + b_t) - (1 + eps_G) g_t``: a Cholesky solve with the
    symmetric positive definite ``M_t``, then ``x_ddot = T^-1 (T x_ddot)`` in closed form
    (:func:`pus6.model.kinematics.twist_map_solve_into`). The same equation as in pose coordinates
    (``tests/test_dynamics.py`` holds the two equal), in about half the operations.

    Parameters
    ----------
    x, x_dot : numpy.ndarray, shape (6,)
        State (m, rad; m/s, rad/s).
    tau : numpy.ndarray, shape (6,)
        Actuator forces along the rails (N).
    wrench : numpy.ndarray, shape (6,)
        External force (N) and moment (N m) at P, world frame.
    packed : numpy.ndarray
        Output of :func:`pus6.model.kinematics.pack_parameters`.
    exact : bool
        Euler-rate map (True exact, False paper).
    scale : numpy.ndarray, shape (3,)
        ``[1 + eps_M, 1 + eps_C, 1 + eps_G]``.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``x_ddot`` (m/s^2, rad/s^2); NaN if the pose is unreachable.
    """
    terms = twist_terms(x, x_dot, packed, exact, np.empty(TWIST_TERMS_SIZE))
    return acceleration_from_terms(terms, x, tau, wrench, exact, scale)


@njit
def acceleration_from_terms(terms, x, tau, wrench, exact, scale):
    """:func:`forward_dynamics` from the :func:`twist_terms` at ``x`` (not modified): ``x_ddot`` (6,)."""
    M_t, b_t, g_t, J_inv, _, bias, _ = terms
    out = np.empty(6)
    for k in range(6):
        actuated = 0.0
        inertial = 0.0
        for i in range(6):
            actuated += J_inv[i, k] * tau[i]
            inertial += M_t[k, i] * bias[i]
        out[k] = (actuated + wrench[k] - scale[1] * (inertial + b_t[k]) - scale[2] * g_t[k]) / scale[0]
    cholesky_solve_in_place(M_t.copy(), out)
    twist_map_solve_into(x, out, exact, out)
    return out


@njit
def inverse_dynamics(x, x_dot, x_ddot, wrench, packed, exact, scale):
    """Actuator forces ``tau = J^-T (M x_ddot + C x_dot + G - F_ext)`` (N), with model scaling.

    Arguments as in :func:`forward_dynamics`, with ``x_ddot`` (m/s^2, rad/s^2) in place of
    ``tau``: :func:`actuator_forces` of one column.
    """
    column = np.empty((6, 1))
    for k in range(6):
        column[k, 0] = x_ddot[k]
    return actuator_forces(x, x_dot, column, wrench, True, packed, exact, scale)[:, 0]


@njit
def actuator_forces(x, x_dot, accelerations, wrench, offset, packed, exact, scale):
    """Actuator forces ``tau_k = J^-T ((1+eps_M) M a_k + b)`` (N) for several accelerations ``a_k``.

    ``b = (1+eps_C) C x_dot + (1+eps_G) G - F_ext`` is added for the first column only, and
    only with ``offset``. Solved in twist coordinates, where ``J^-T T^T = J_inv^-T``:
    ``J_inv^T tau_k = (1+eps_M) M_t (T a_k) [+ (1+eps_C) (M_t dT/dt x_dot + b_t) + (1+eps_G) g_t - [f; n]]``,
    with one elimination of ``J_inv^T`` for all columns (solved, never inverted).

    Parameters
    ----------
    x, x_dot : numpy.ndarray, shape (6,)
        State (m, rad; m/s, rad/s).
    accelerations : numpy.ndarray, shape (6, n)
        Pose accelerations (m/s^2, rad/s^2), one per column.
    wrench : numpy.ndarray, shape (6,)
        External force (N) and moment (N m) at P, world frame (used with ``offset``).
    offset : bool
        Whether the first column carries ``b``.
    packed, exact, scale
        As in :func:`forward_dynamics`.

    Returns
    -------
    numpy.ndarray, shape (6, n)
        The forces, one column per acceleration; NaN where the pose is unreachable or
        singular.
    """
    terms = twist_terms(x, x_dot, packed, exact, np.empty(TWIST_TERMS_SIZE))
    return forces_from_terms(terms, accelerations, wrench, offset, scale)


@njit
def forces_from_terms(terms, accelerations, wrench, offset, scale):
    """:func:`actuator_forces` from the :func:`twist_terms` at the state (not modified): (6, n) forces (N)."""
    M_t, b_t, g_t, J_inv, T, bias, _ = terms
    twist_rate = np.empty(6)
    n = accelerations.shape[1]
    out = np.empty((6, n))
    for k in range(n):
        for r in range(6):
            acc = 0.0
            for c in range(6):
                acc += T[r, c] * accelerations[c, k]
            twist_rate[r] = acc
        for r in range(6):
            acc = 0.0
            for c in range(6):
                acc += M_t[r, c] * twist_rate[c]
            out[r, k] = scale[0] * acc
    if offset and n > 0:
        for r in range(6):
            inertial = 0.0
            for c in range(6):
                inertial += M_t[r, c] * bias[c]
            out[r, 0] += scale[1] * (inertial + b_t[r]) + scale[2] * g_t[r] - wrench[r]
    solve_columns_in_place(J_inv.T.copy(), out)
    return out


@njit
def all_finite(v) -> bool:
    """Whether every entry of the vector ``v`` is finite (without temporary arrays)."""
    for k in range(v.shape[0]):
        if not np.isfinite(v[k]):
            return False
    return True


@njit
def rk4_step(x, x_dot, tau, wrench, packed, exact, scale, dt):
    """One classical RK4 step of length ``dt`` (s) under constant ``tau`` and ``wrench``.

    Parameters
    ----------
    x, x_dot : numpy.ndarray, shape (6,)
        State at the start (m, rad; m/s, rad/s).
    tau, wrench : numpy.ndarray, shape (6,)
        Actuator forces (N) and external wrench (N, N m), held.
    packed, exact, scale
        As in :func:`forward_dynamics`.
    dt : float
        Step length (s).

    Returns
    -------
    x, x_dot : numpy.ndarray, shape (6,)
        State at the end; not finite if a stage met an unreachable or singular pose.
    stages : numpy.ndarray, shape (4, 6)
        The poses at which the four stages evaluated the dynamics (for error reports).
    """
    a1 = forward_dynamics(x, x_dot, tau, wrench, packed, exact, scale)
    return rk4_step_from(x, x_dot, a1, tau, wrench, packed, exact, scale, dt)


@njit
def rk4_step_from(x, x_dot, a1, tau, wrench, packed, exact, scale, dt):
    """:func:`rk4_step` with the first stage's acceleration ``a1 = forward_dynamics(x, x_dot, ...)``
    (m/s^2, rad/s^2) already known (the sampled loop records it)."""
    stages = np.empty((4, 6))
    rates = np.empty((3, 6))
    x_next = np.empty(6)
    v_next = np.empty(6)
    half = 0.5 * dt
    x2, x3, x4 = stages[1], stages[2], stages[3]
    v2, v3, v4 = rates[0], rates[1], rates[2]
    for k in range(6):
        stages[0, k] = x[k]
    for k in range(6):
        x2[k] = x[k] + half * x_dot[k]
        v2[k] = x_dot[k] + half * a1[k]
    a2 = forward_dynamics(x2, v2, tau, wrench, packed, exact, scale)
    for k in range(6):
        x3[k] = x[k] + half * v2[k]
        v3[k] = x_dot[k] + half * a2[k]
    a3 = forward_dynamics(x3, v3, tau, wrench, packed, exact, scale)
    for k in range(6):
        x4[k] = x[k] + dt * v3[k]
        v4[k] = x_dot[k] + dt * a3[k]
    a4 = forward_dynamics(x4, v4, tau, wrench, packed, exact, scale)
    sixth = dt / 6.0
    for k in range(6):
        x_next[k] = x[k] + sixth * (x_dot[k] + 2.0 * v2[k] + 2.0 * v3[k] + v4[k])
        v_next[k] = x_dot[k] + sixth * (a1[k] + 2.0 * a2[k] + 2.0 * a3[k] + a4[k])
    return x_next, v_next, stages


@njit
def integrate_held(x, x_dot, tau, wrench, packed, exact, scale, duration, substeps):
    """Advance the state by ``duration`` (s) under constant ``tau`` and ``wrench`` (classical RK4).

    Parameters
    ----------
    x, x_dot : numpy.ndarray, shape (6,)
        State at the start (m, rad; m/s, rad/s).
    tau, wrench : numpy.ndarray, shape (6,)
        Actuator forces (N) and external wrench (N, N m) held over the interval.
    packed, exact, scale
        As in :func:`forward_dynamics`.
    duration : float
        Interval length (s).
    substeps : int
        Number of RK4 steps (:func:`rk4_step`).

    Returns
    -------
    x, x_dot : numpy.ndarray
        State at the end or, if a step failed, the first stage pose of that step that is not
        reachable (the step's start pose if every stage pose is), with the step's start rate.
    failed : bool
        True if a stage met an unreachable or singular pose.
    """
    a1 = forward_dynamics(x, x_dot, tau, wrench, packed, exact, scale)
    return integrate_held_from(x, x_dot, a1, tau, wrench, packed, exact, scale, duration, substeps)


@njit
def integrate_held_from(x, x_dot, x_ddot, tau, wrench, packed, exact, scale, duration, substeps):
    """:func:`integrate_held` with the acceleration at the start ``x_ddot = forward_dynamics(x, x_dot, ...)``
    (m/s^2, rad/s^2) already known; returns the same."""
    dt = duration / substeps
    a1 = x_ddot
    for step in range(substeps):
        if step > 0:
            a1 = forward_dynamics(x, x_dot, tau, wrench, packed, exact, scale)
        x_next, v_next, stages = rk4_step_from(x, x_dot, a1, tau, wrench, packed, exact, scale, dt)
        if not (all_finite(x_next) and all_finite(v_next)):
            for k in range(4):
                if not all_finite(slider_positions(stages[k], packed)):
                    return stages[k].copy(), x_dot, True
            return x, x_dot, True
        x, x_dot = x_next, v_next
    return x, x_dot, False



@njit
def integrate_held_checked(x, x_dot, tau, wrench, packed, exact, scale, duration, substeps, transmission_tol,
                           euler_tol, address, buffers):
    """:func:`integrate_held` with the checks of :meth:`pus6.Mechanism.integrate_held` in the same
    compiled call: the arguments finite, the start pose and the end pose passing
    :func:`pus6.model.kinematics.state_status` with the tolerances ``transmission_tol`` and
    ``euler_tol`` (-).

    ``address`` is that of the generated C ``loop_rk4_step_<map>`` (:mod:`pus6._native.kernels`), which
    then takes the RK4 steps with ``buffers`` (:func:`pus6._native.call.call_buffers`; the same bits as
    numba), or 0 for numba's steps.

    Returns
    -------
    x, x_dot : numpy.ndarray, shape (6,)
        The state at the end, as :func:`integrate_held` gives it, when ``ok``.
    ok : bool
        False if an argument is not finite, the start pose fails the check (then it is not
        integrated), a stage met an unreachable or singular pose, or the end pose fails the check.
    """
    if not (all_finite(x_dot) and all_finite(tau) and all_finite(wrench)):
        return x, x_dot, False
    if state_status(x, packed, exact, transmission_tol, euler_tol) != STATUS_OK:
        return x, x_dot, False
    if address == 0:
        x_end, v_end, failed = integrate_held(x, x_dot, tau, wrench, packed, exact, scale, duration, substeps)
    else:
        x_end, v_end, failed = _native_rk4_steps(address, x, x_dot, tau, wrench, packed, scale, duration, substeps,
                                                 buffers)
    return x_end, v_end, not failed and state_status(x_end, packed, exact, transmission_tol, euler_tol) == STATUS_OK


@njit
def _native_rk4_steps(address, x, x_dot, tau, wrench, packed, scale, duration, substeps, buffers):
    """:func:`integrate_held`'s ``(x, x_dot, failed)`` by the generated C :func:`rk4_step` at ``address``;
    ``(x, x_dot)`` is the failed step's start state when ``failed``."""
    pointers, _, scalar = buffers
    scalar[0] = duration / substeps
    x_next = np.empty(6)
    v_next = np.empty(6)
    pointers[2] = tau.ctypes.data
    pointers[3] = wrench.ctypes.data
    pointers[4] = packed.ctypes.data
    pointers[5] = scale.ctypes.data
    pointers[6] = scalar.ctypes.data
    pointers[POINTER_SLOTS] = x_next.ctypes.data
    pointers[POINTER_SLOTS + 1] = v_next.ctypes.data
    for _ in range(substeps):
        pointers[0] = x.ctypes.data
        pointers[1] = x_dot.ctypes.data
        run(address, buffers)
        if not (all_finite(x_next) and all_finite(v_next)):
            return x, x_dot, True
        x, x_dot = x_next.copy(), v_next.copy()
    return x, x_dot, False


@njit_parallel
def integrate_held_batch(xs, x_dots, taus, wrenches, packed, exact, scale, duration, substeps, transmission_tol,
                         euler_tol, address, threads):
    """:func:`integrate_held_checked` for N states at once, in parallel over the states (``prange``: the
    rows in ``threads`` consecutive parts).

    Each row runs the single call's kernel, with its RK4 steps by the generated C at ``address`` (as in
    :func:`integrate_held_checked`, 0 for numba's), so a row's result is bit for bit that of
    :func:`integrate_held` on it (``tests/test_batch_integrator.py``).

    Parameters
    ----------
    xs, x_dots : numpy.ndarray, shape (N, 6)
        States at the start (m, rad; m/s, rad/s).
    taus, wrenches : numpy.ndarray, shape (N, 6)
        Actuator forces (N) and external wrenches (N, N m) held over the interval, one per state.
    packed, exact, scale
        As in :func:`forward_dynamics`.
    duration : float
        Interval length (s).
    substeps : int
        Number of RK4 steps (:func:`rk4_step`).
    transmission_tol, euler_tol : float
        The tolerances of :func:`pus6.model.kinematics.state_status` (-) that the start and end
        poses must pass.
    address : int
        ``loop_rk4_step_<map>``'s address (:func:`pus6._native.kernels.kernel_addresses`) or 0.
    threads : int
        Numba's threads (``numba.get_num_threads()``; asked by the caller, so that this kernel stays
        cacheable).

    Returns
    -------
    x, x_dot : numpy.ndarray, shape (N, 6)
        States at the end; rows of NaN where ``ok`` is False.
    ok : numpy.ndarray of bool, shape (N,)
        The ``ok`` of :func:`integrate_held_checked` for each state.
    """
    count = xs.shape[0]
    x_out = np.full((count, 6), np.nan)
    v_out = np.full((count, 6), np.nan)
    ok = np.zeros(count, dtype=np.bool_)
    parts = max(1, min(count, threads))
    for part in prange(parts):
        buffers = call_buffers()  # one per thread: the C call's pointers and work
        for n in range(part * count // parts, (part + 1) * count // parts):
            x_end, v_end, good = integrate_held_checked(
                xs[n], x_dots[n], taus[n], wrenches[n], packed, exact, scale, duration, substeps, transmission_tol,
                euler_tol, address, buffers,
            )
            if good:
                for k in range(6):
                    x_out[n, k] = x_end[k]
                    v_out[n, k] = v_end[k]
                ok[n] = True
    return x_out, v_out, ok


@njit
def lumped_uncertainty(x, x_dot, x_ddot, wrench, packed_plant, scale_plant, packed_model, scale_model, exact):
    """``dq = M0^-1 (F_ext - dM x_ddot - dC x_dot - dG)`` (Eq. 31) between a plant and a model.

    ``dM = M - M0`` etc.: the plant's terms (its parameters and modelling-error scale) minus
    the model's. Units: m/s^2, rad/s^2. Solved in twist coordinates as in
    :func:`forward_dynamics`: ``M0_t (T dq) = [f; n] - dM_t (T x_ddot) - (dM_t dT/dt x_dot + db_t) - dg_t``
    with every plant term scaled by the plant's ``scale`` and every model term by the model's.
    """
    plant_terms = twist_terms(x, x_dot, packed_plant, exact, np.empty(TWIST_TERMS_SIZE))
    model_terms = twist_terms(x, x_dot, packed_model, exact, np.empty(TWIST_TERMS_SIZE))
    return uncertainty_from_terms(plant_terms, model_terms, x, x_ddot, wrench, scale_plant, scale_model, exact)


@njit
def uncertainty_from_terms(plant_terms, model_terms, x, x_ddot, wrench, scale_plant, scale_model, exact):
    """:func:`lumped_uncertainty` from the plant's and the model's :func:`twist_terms` at ``x``
    (neither modified): ``dq`` (6,) (m/s^2, rad/s^2)."""
    M_t, b_t, g_t, _, T, bias, _ = plant_terms
    M0_t, b0_t, g0_t, _, _, _, _ = model_terms
    twist_rate = np.empty(6)
    matvec_into(T, x_ddot, twist_rate)
    out = np.empty(6)
    for k in range(6):
        inertial = 0.0
        velocity = 0.0
        for i in range(6):
            inertial += (scale_plant[0] * M_t[k, i] - scale_model[0] * M0_t[k, i]) * twist_rate[i]
            velocity += (scale_plant[1] * M_t[k, i] - scale_model[1] * M0_t[k, i]) * bias[i]
        velocity += scale_plant[1] * b_t[k] - scale_model[1] * b0_t[k]
        gravity = scale_plant[2] * g_t[k] - scale_model[2] * g0_t[k]
        out[k] = (wrench[k] - inertial - velocity - gravity) / scale_model[0]
    cholesky_solve_in_place(M0_t.copy(), out)
    twist_map_solve_into(x, out, exact, out)
    return out


@njit
def kinetic_energy(x, x_dot, packed, exact):
    """Kinetic energy ``0.5 x_dot^T M x_dot`` of the nominal model (J)."""
    M = dynamics_terms(x, x_dot, packed, exact)[0]
    return 0.5 * np.sum(x_dot * matvec(M, x_dot))


@njit
def potential_energy(x, packed):
    """Gravitational potential energy ``-sum_k m_k g . r_k`` of all bodies (J), zero at the origin.

    Sliders sit at ``B_i + d_i s``, link centres of mass at mid-link, the payload at ``P + R c^p``.
    """
    s = rail_axis(packed)
    length = packed[_L]
    R = matrix_from_euler_xyz(x[3:6])
    position = (x[0], x[1], x[2])
    payload = vec3.add(position, vec3.matvec(R, packed_row(packed, _CPAY, 0)))
    weighted = vec3.axpy(packed[_MP], position, vec3.scale(packed[_MPAY], payload))
    for i in range(6):
        _, d, e, _ = leg_pose(R, position, packed, i)
        slider = vec3.axpy(d, s, packed_row(packed, _B, i))
        link = vec3.axpy(0.5 * length, e, slider)
        weighted = vec3.add(weighted, vec3.add(vec3.scale(packed[_MB], slider), vec3.scale(packed[_ML], link)))
    return -vec3.dot(packed_row(packed, _G, 0), weighted)


@njit_parallel
def forward_dynamics_batch(xs, x_dots, taus, wrenches, packed, exact, scale):
    """:func:`forward_dynamics` for N states; array arguments of shape (N, 6)."""
    out = np.empty_like(xs)
    for n in prange(xs.shape[0]):
        out[n] = forward_dynamics(xs[n], x_dots[n], taus[n], wrenches[n], packed, exact, scale)
    return out


@njit_parallel
def inverse_dynamics_batch(xs, x_dots, x_ddots, wrenches, packed, exact, scale):
    """:func:`inverse_dynamics` for N states; array arguments of shape (N, 6)."""
    out = np.empty_like(xs)
    for n in prange(xs.shape[0]):
        out[n] = inverse_dynamics(xs[n], x_dots[n], x_ddots[n], wrenches[n], packed, exact, scale)
    return out


@njit_parallel
def mass_matrix_batch(xs, packed, exact):
    """Mass matrices for N poses ``xs`` (N, 6); returns (N, 6, 6)."""
    out = np.empty((xs.shape[0], 6, 6))
    zero = np.zeros(6)
    for n in prange(xs.shape[0]):
        out[n] = dynamics_terms(xs[n], zero, packed, exact)[0]
    return out
