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
from .kinematics import slider_positions, twist_map, twist_map_bias
from .rotations import matrix_from_euler_xyz
from .small_linalg import matmul, matvec, matvec_transposed, solve

__all__ = [
    "dynamics_terms",
    "inverse_dynamics",
    "forward_dynamics",
    "forward_dynamics_batch",
    "inverse_dynamics_batch",
    "mass_matrix_batch",
    "rk4_step",
    "integrate_held",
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
    s = rail_axis(packed)
    gravity = packed_row(packed, _G, 0)
    m_p = packed[_MP]
    m_b = packed[_MB]
    m_l = packed[_ML]
    m_pay = packed[_MPAY]
    length = packed[_L]

    R = matrix_from_euler_xyz(x[3:6])
    position = (x[0], x[1], x[2])
    T = twist_map(x, exact)
    twist = matvec(T, x_dot)
    v = (twist[0], twist[1], twist[2])
    w = (twist[3], twist[4], twist[5])
    zero = (0.0, 0.0, 0.0)

    M_t = np.zeros((6, 6))
    b_t = np.zeros(6)
    g_t = np.zeros(6)
    J_inv = np.empty((6, 6))
    d = np.empty(6)

    # Platform about its centre of mass P.
    I_o = matmul(matmul(R, packed[_IP : _IP + 9].reshape((3, 3))), R.T)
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
    row = np.empty(6)
    rail = np.empty(6)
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
    I_c = matmul(matmul(R, packed[_IPAY : _IPAY + 9].reshape((3, 3))), R.T)
    _add_point_mass_gram(M_t, m_pay, c_w)
    M_t[3:6, 3:6] += I_c
    _add_joint_force(b_t, c_w, vec3.scale(m_pay, vec3.cross(w, vec3.cross(w, c_w))))
    gyro = vec3.cross(w, vec3.matvec(I_c, w))
    for k in range(3):
        b_t[3 + k] += gyro[k]
    _add_joint_force(g_t, c_w, vec3.scale(-m_pay, gravity))

    M = matmul(T.T, matmul(M_t, T))
    c = matvec_transposed(T, matvec(M_t, twist_map_bias(x, x_dot, exact)) + b_t)
    g = matvec_transposed(T, g_t)
    return M, c, g, matmul(J_inv, T), T, d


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
    M, c, g, J, T, _ = dynamics_terms(x, x_dot, packed, exact)
    rhs = matvec_transposed(J, tau) + _external_generalised_force(T, wrench) - scale[1] * c - scale[2] * g
    return solve(scale[0] * M, rhs)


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
    x2, v2 = x + 0.5 * dt * x_dot, x_dot + 0.5 * dt * a1
    a2 = forward_dynamics(x2, v2, tau, wrench, packed, exact, scale)
    x3, v3 = x + 0.5 * dt * v2, x_dot + 0.5 * dt * a2
    a3 = forward_dynamics(x3, v3, tau, wrench, packed, exact, scale)
    x4, v4 = x + dt * v3, x_dot + dt * a3
    a4 = forward_dynamics(x4, v4, tau, wrench, packed, exact, scale)
    x_next = x + dt / 6.0 * (x_dot + 2.0 * v2 + 2.0 * v3 + v4)
    v_next = x_dot + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    stages = np.empty((4, 6))
    stages[0] = x
    stages[1] = x2
    stages[2] = x3
    stages[3] = x4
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
        if not (np.isfinite(x_next).all() and np.isfinite(v_next).all()):
            for k in range(4):
                if not np.isfinite(slider_positions(stages[k], packed)).all():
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
    M, c, g, _, T, _ = dynamics_terms(x, x_dot, packed_plant, exact)
    M0, c0, g0, _, _, _ = dynamics_terms(x, x_dot, packed_model, exact)
    M0 = scale_model[0] * M0
    rhs = (
        _external_generalised_force(T, wrench)
        - matvec(scale_plant[0] * M - M0, x_ddot)
        - (scale_plant[1] * c - scale_model[1] * c0)
        - (scale_plant[2] * g - scale_model[2] * g0)
    )
    return solve(M0, rhs)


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
