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

import numpy as np

from ._jit import njit, njit_parallel, prange
from . import vec3
from .kinematics import _LAYOUT, leg_accelerations, leg_jacobian_row, leg_pose, leg_rates, packed_row, rail_axis
from .kinematics import slider_positions, twist_map_bias_into, twist_map_into
from .rotations import matrix_from_euler_xyz, matrix_from_euler_xyz_into
from .small_linalg import matmul_into, matvec, matvec_into, matvec_transposed, matvec_transposed_into, solve
from .small_linalg import solve_in_place

__all__ = [
    "dynamics_terms",
    "dynamics_terms_into",
    "TERMS_WORK_SIZE",
    "inverse_dynamics",
    "forward_dynamics",
    "forward_dynamics_batch",
    "inverse_dynamics_batch",
    "mass_matrix_batch",
    "rk4_step",
    "integrate_held",
    "all_finite",
    "lumped_uncertainty",
    "kinetic_energy",
    "potential_energy",
]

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
def _add_outer(M, k, p, q):
    """``M += k (p q^T + q p^T)`` for 6-vectors ``p``, ``q`` (symmetric rank-2 update)."""
    for r in range(6):
        for c in range(6):
            M[r, c] += k * (p[r] * q[c] + q[r] * p[c])


@njit
def _add_joint_force(out, a, y):
    """``out += J_a^T y = [y; a x y]`` for a force ``y`` at the joint ``a`` (J_a = [I, -a~])."""
    moment = vec3.cross(a, y)
    for k in range(3):
        out[k] += y[k]
        out[3 + k] += moment[k]


@njit
def _add_point_mass_gram(M, k, c):
    """``M += k J_c^T J_c`` with ``J_c = [I, -c~]``: a point mass ``k`` at ``c`` from P.

    ``J_c^T J_c = [[I, -c~], [c~, |c|^2 I - c c^T]]``.
    """
    cc = vec3.dot(c, c)
    for r in range(3):
        M[r, r] += k
        M[3 + r, 3 + r] += k * cc
        for q in range(3):
            M[3 + r, 3 + q] -= k * c[r] * c[q]
    # c~ = [[0, -cz, cy], [cz, 0, -cx], [-cy, cx, 0]] in the lower-left block, -c~ upper-right.
    for r, q, sign, comp in ((0, 1, -1.0, 2), (0, 2, 1.0, 1), (1, 0, 1.0, 2), (1, 2, -1.0, 0), (2, 0, -1.0, 1), (2, 1, 1.0, 0)):
        entry = sign * k * c[comp]
        M[3 + r, q] += entry
        M[r, 3 + q] -= entry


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
        Output of :func:`pus6.kinematics.pack_parameters`.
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


# Work array of dynamics_terms_into: (offset, rows, columns) of each intermediate.
_W_MT = (0, 6, 6)  # M_t, mass matrix in twist coordinates
_W_BT = (36, 6, 1)  # b_t
_W_GT = (42, 6, 1)  # g_t
_W_JINV = (48, 6, 6)  # J_inv
_W_R = (84, 3, 3)  # R
_W_RI = (93, 3, 3)  # R I^p (either body)
_W_IO = (102, 3, 3)  # platform inertia in the world frame
_W_IC = (111, 3, 3)  # payload inertia in the world frame
_W_TWIST = (120, 6, 1)  # [v_p; omega]
_W_ROW = (126, 6, 1)  # row i of J_inv
_W_RAIL = (132, 6, 1)  # J_a,i^T s = [s; a_i x s]
_W_MTT = (138, 6, 6)  # M_t T
_W_BIAS = (174, 6, 1)  # dT/dt x_dot
_W_ED = (180, 3, 3)  # dE/dt
_W_SUM = (189, 6, 1)  # M_t dT/dt x_dot + b_t
#: Length of the work array of :func:`dynamics_terms_into`.
TERMS_WORK_SIZE = 195


@njit
def _matrix(work, part):
    """The ``(offset, rows, columns)`` part of a flat work array as a (rows, columns) view."""
    start, rows, columns = part
    return work[start : start + rows * columns].reshape((rows, columns))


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
    s = rail_axis(packed)
    gravity = packed_row(packed, _G, 0)
    m_p = packed[_MP]
    m_b = packed[_MB]
    m_l = packed[_ML]
    m_pay = packed[_MPAY]
    length = packed[_L]

    R = _matrix(work, _W_R)
    matrix_from_euler_xyz_into(x[3:6], R)
    position = (x[0], x[1], x[2])
    twist_map_into(x, exact, T)
    twist = _vector(work, _W_TWIST)
    matvec_into(T, x_dot, twist)
    v = (twist[0], twist[1], twist[2])
    w = (twist[3], twist[4], twist[5])
    zero = (0.0, 0.0, 0.0)

    M_t = _matrix(work, _W_MT)
    b_t = _vector(work, _W_BT)
    g_t = _vector(work, _W_GT)
    J_inv = _matrix(work, _W_JINV)
    for r in range(6):
        b_t[r] = 0.0
        g_t[r] = 0.0
        for q in range(6):
            M_t[r, q] = 0.0

    # Platform about its centre of mass P.
    R_I = _matrix(work, _W_RI)
    I_o = _matrix(work, _W_IO)
    matmul_into(R, packed[_IP : _IP + 9].reshape((3, 3)), R_I)
    matmul_into(R_I, R.T, I_o)
    for k in range(3):
        M_t[k, k] = m_p
        g_t[k] = -m_p * gravity[k]
    M_t[3:6, 3:6] = I_o
    gyro = vec3.cross(w, vec3.matvec(I_o, w))
    for k in range(3):
        b_t[3 + k] = gyro[k]

    # Sliders and links, leg by leg in compact form (module docstring).
    transverse = packed[_ILT] / (length * length)
    coef_a = m_b + 0.25 * m_l + transverse
    coef_b = 0.25 * m_l - transverse
    coef_c = 0.25 * m_l + transverse
    weight_along_rail = (m_b + 0.5 * m_l) * vec3.dot(s, gravity)
    link_weight = vec3.scale(-0.5 * m_l, gravity)
    row = _vector(work, _W_ROW)
    rail = _vector(work, _W_RAIL)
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
        # M_t += A J_inv,i^T J_inv,i + B (J_inv,i^T s^T J_a,i + transpose); C J_a^T J_a below.
        _add_outer(M_t, 0.5 * coef_a, row, row)
        _add_outer(M_t, coef_b, row, rail)
        _add_point_mass_gram(M_t, coef_c, a)

        u = leg_rates(a, e, packed, v, w)[2]
        acc_a, d_ddot = leg_accelerations(a, e, packed, u, w, zero, zero)
        _add_joint_force(b_t, a, vec3.add(vec3.scale(coef_b * d_ddot, s), vec3.scale(coef_c, acc_a)))
        _add_joint_force(g_t, a, link_weight)
        along_rail = coef_a * d_ddot + coef_b * vec3.dot(s, acc_a)
        for k in range(6):
            b_t[k] += along_rail * row[k]
            g_t[k] -= weight_along_rail * row[k]

    # Payload: rigid on the platform, centre of mass c = R c^p, own inertia about c. Always
    # evaluated (a zero payload adds exact zeros): no branch on a computed value, so that
    # pus6.codegen can generate this kernel.
    c_w = vec3.matvec(R, packed_row(packed, _CPAY, 0))
    I_c = _matrix(work, _W_IC)
    matmul_into(R, packed[_IPAY : _IPAY + 9].reshape((3, 3)), R_I)
    matmul_into(R_I, R.T, I_c)
    _add_point_mass_gram(M_t, m_pay, c_w)
    for r in range(3):
        for q in range(3):
            M_t[3 + r, 3 + q] += I_c[r, q]
    _add_joint_force(b_t, c_w, vec3.scale(m_pay, vec3.cross(w, vec3.cross(w, c_w))))
    gyro = vec3.cross(w, vec3.matvec(I_c, w))
    for k in range(3):
        b_t[3 + k] += gyro[k]
    _add_joint_force(g_t, c_w, vec3.scale(-m_pay, gravity))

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


# A flat work array holding the results of dynamics_terms_into, then its work array, then more.
_T_M = (0, 6, 6)
_T_C = (36, 6, 1)
_T_G = (42, 6, 1)
_T_J = (48, 6, 6)
_T_T = (84, 6, 6)
_T_D = (120, 6, 1)
_T_SIZE = 126 + TERMS_WORK_SIZE
_FD_ACTUATED = (_T_SIZE, 6, 1)  # J^T tau
_FD_EXTERNAL = (_T_SIZE + 6, 6, 1)  # T^T [f; n]
_FD_WORK_SIZE = _T_SIZE + 12


@njit
def _terms_views(work):
    """``M, c, g, J, T, d`` and the work array of :func:`dynamics_terms_into`, as views of ``work``."""
    return (_matrix(work, _T_M), _vector(work, _T_C), _vector(work, _T_G), _matrix(work, _T_J), _matrix(work, _T_T),
            _vector(work, _T_D), work[126:_T_SIZE])


@njit
def _external_generalised_force(T: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """``F_ext = T^T [f; n]`` for a wrench at P in the world frame (N, N m)."""
    return matvec_transposed(T, wrench)


@njit
def forward_dynamics(x, x_dot, tau, wrench, packed, exact, scale):
    """Pose acceleration ``x_ddot = M^-1 (J^T tau + F_ext - C x_dot - G)`` with model scaling.

    Parameters
    ----------
    x, x_dot : numpy.ndarray, shape (6,)
        State (m, rad; m/s, rad/s).
    tau : numpy.ndarray, shape (6,)
        Actuator forces along the rails (N).
    wrench : numpy.ndarray, shape (6,)
        External force (N) and moment (N m) at P, world frame.
    packed : numpy.ndarray
        Output of :func:`pus6.kinematics.pack_parameters`.
    exact : bool
        Euler-rate map (True exact, False paper).
    scale : numpy.ndarray, shape (3,)
        ``[1 + eps_M, 1 + eps_C, 1 + eps_G]``.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``x_ddot`` (m/s^2, rad/s^2); NaN if the pose is unreachable.
    """
    work = np.empty(_FD_WORK_SIZE)
    M, c, g, J, T, d, terms_work = _terms_views(work)
    dynamics_terms_into(x, x_dot, packed, exact, M, c, g, J, T, d, terms_work)
    actuated = _vector(work, _FD_ACTUATED)
    external = _vector(work, _FD_EXTERNAL)
    matvec_transposed_into(J, tau, actuated)
    matvec_transposed_into(T, wrench, external)
    rhs = np.empty(6)
    for k in range(6):
        rhs[k] = actuated[k] + external[k] - scale[1] * c[k] - scale[2] * g[k]
    for r in range(6):
        for q in range(6):
            M[r, q] = scale[0] * M[r, q]
    solve_in_place(M, rhs)
    return rhs


@njit
def inverse_dynamics(x, x_dot, x_ddot, wrench, packed, exact, scale):
    """Actuator forces ``tau = J^-T (M x_ddot + C x_dot + G - F_ext)`` (N), with model scaling.

    Arguments as in :func:`forward_dynamics`, with ``x_ddot`` (m/s^2, rad/s^2) in place of
    ``tau``. Solves with ``J^T``; no inverse is formed.
    """
    M, c, g, J, T, _ = dynamics_terms(x, x_dot, packed, exact)
    rhs = scale[0] * matvec(M, x_ddot) + scale[1] * c + scale[2] * g - _external_generalised_force(T, wrench)
    return solve(J.T, rhs)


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
    stages = np.empty((4, 6))
    rates = np.empty((3, 6))
    x_next = np.empty(6)
    v_next = np.empty(6)
    half = 0.5 * dt
    x2, x3, x4 = stages[1], stages[2], stages[3]
    v2, v3, v4 = rates[0], rates[1], rates[2]
    for k in range(6):
        stages[0, k] = x[k]
    a1 = forward_dynamics(x, x_dot, tau, wrench, packed, exact, scale)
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
    dt = duration / substeps
    for _ in range(substeps):
        x_next, v_next, stages = rk4_step(x, x_dot, tau, wrench, packed, exact, scale, dt)
        if not (all_finite(x_next) and all_finite(v_next)):
            for k in range(4):
                if not all_finite(slider_positions(stages[k], packed)):
                    return stages[k].copy(), x_dot, True
            return x, x_dot, True
        x, x_dot = x_next, v_next
    return x, x_dot, False


@njit
def lumped_uncertainty(x, x_dot, x_ddot, wrench, packed_plant, scale_plant, packed_model, scale_model, exact):
    """``dq = M0^-1 (F_ext - dM x_ddot - dC x_dot - dG)`` (Eq. 31) between a plant and a model.

    ``dM = M - M0`` etc.: the plant's terms (its parameters and modelling-error scale) minus
    the model's. Units: m/s^2, rad/s^2.
    """
    work = np.empty(2 * _T_SIZE + 48)
    M, c, g, J, T, d, terms_work = _terms_views(work[0:_T_SIZE])
    dynamics_terms_into(x, x_dot, packed_plant, exact, M, c, g, J, T, d, terms_work)
    M0, c0, g0, J0, T0, d0, terms_work = _terms_views(work[_T_SIZE : 2 * _T_SIZE])
    dynamics_terms_into(x, x_dot, packed_model, exact, M0, c0, g0, J0, T0, d0, terms_work)
    external = work[2 * _T_SIZE : 2 * _T_SIZE + 6]
    inertial = work[2 * _T_SIZE + 6 : 2 * _T_SIZE + 12]
    difference = work[2 * _T_SIZE + 12 : 2 * _T_SIZE + 48].reshape((6, 6))
    for r in range(6):
        for q in range(6):
            M0[r, q] = scale_model[0] * M0[r, q]
    for r in range(6):
        for q in range(6):
            difference[r, q] = scale_plant[0] * M[r, q] - M0[r, q]
    matvec_transposed_into(T, wrench, external)
    matvec_into(difference, x_ddot, inertial)
    rhs = np.empty(6)
    for k in range(6):
        rhs[k] = (
            external[k]
            - inertial[k]
            - (scale_plant[1] * c[k] - scale_model[1] * c0[k])
            - (scale_plant[2] * g[k] - scale_model[2] * g0[k])
        )
    solve_in_place(M0, rhs)
    return rhs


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
