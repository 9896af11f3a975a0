"""Dynamics (SPEC.md §4): mass matrix, energies, Lagrange consistency, conservation, statics,
Euler-rate maps, modelling error and the batch paths."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import (
    G0,
    HOME,
    derivative,
    euler_E,
    fd_jacobian,
    random_poses,
    random_rates,
    time_derivative,
    twist_map,
    vee,
)
from scipy.integrate import solve_ivp


# ---------------------------------------------------------------------------- direct body sums (test-only)
def direct_kinetic_energy(mech, x, xd, h: float = 1e-4) -> float:
    """Sum of the 13 (+ payload) bodies' kinetic energies, every velocity obtained by finite
    differences of positions along x + t x_dot; the link spin is ignored (SPEC.md §3)."""
    p = mech.params
    x, xd = np.asarray(x, float), np.asarray(xd, float)

    def rate(f):
        return derivative(f, x, xd, h)

    # Platform: translation of P (its COM) and rotation, omega from dR/dt R^T.
    R = mech.joint_positions(x)["rotation"]
    w = vee(rate(lambda y: mech.joint_positions(y)["rotation"]) @ R.T)
    v_p = rate(lambda y: y[:3])
    T = 0.5 * p.platform_mass * v_p @ v_p + 0.5 * w @ (R @ p.platform_inertia @ R.T) @ w

    # Sliders translate along the rail with d_dot.
    d_dot = rate(mech.inverse_kinematics)
    T += 0.5 * p.slider_mass * d_dot @ d_dot

    # Links: COM at B_i + d_i s + (l/2) e_i, angular velocity e x e_dot (no spin).
    def link_com(y):
        sliders = p.rail_points + np.outer(mech.inverse_kinematics(y), p.rail_axis)
        return sliders + 0.5 * p.link_length * mech.leg_directions(y)

    v_l = rate(link_com)
    e = mech.leg_directions(x)
    w_l = np.cross(e, rate(mech.leg_directions))
    for i in range(6):
        ee = np.outer(e[i], e[i])
        I_l = p.link_inertia_transverse * (np.eye(3) - ee) + p.link_inertia_axial * ee
        T += 0.5 * p.link_mass * v_l[i] @ v_l[i] + 0.5 * w_l[i] @ I_l @ w_l[i]

    # Payload: rigid on the platform, COM at P + R c^p, inertia about its COM.
    if p.payload_mass > 0:
        v_c = rate(lambda y: y[:3] + mech.joint_positions(y)["rotation"] @ p.payload_com)
        T += 0.5 * p.payload_mass * v_c @ v_c + 0.5 * w @ (R @ p.payload_inertia @ R.T) @ w
    return float(T)


def direct_potential_energy(mech, x) -> float:
    """-sum_k m_k g . r_k over all bodies, from the joint positions."""
    p = mech.params
    jp = mech.joint_positions(x)
    P = np.asarray(x[:3], dtype=float)
    weighted = p.platform_mass * P + p.slider_mass * jp["sliders"].sum(0) + p.link_mass * jp["link_centres"].sum(0)
    weighted = weighted + p.payload_mass * (P + jp["rotation"] @ p.payload_com)
    return float(-p.gravity @ weighted)


def total_energy(mech, x, xd) -> float:
    return mech.kinetic_energy(x, xd) + mech.potential_energy(x)


# ---------------------------------------------------------------------------- mass matrix and energies
@pytest.mark.parametrize("which", ["mech", "mech_paper", "mech_payload"])
def test_mass_matrix_symmetric_positive_definite(which, request):
    """M(x) is symmetric positive definite at random poses, for both Euler maps and with a payload."""
    m = request.getfixturevalue(which)
    rng = np.random.default_rng(10)
    for x in random_poses(rng, 10, da=0.3):
        M = m.mass_matrix(x)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-13 * np.abs(M).max())
        assert np.linalg.eigvalsh(M).min() > 0
        np.linalg.cholesky(M)


def test_mass_matrix_translation_block_at_home(mech, params):
    """For pure vertical motion every body moves with the platform: M[1, 1] is the total mass."""
    M = mech.mass_matrix(HOME)
    assert M[1, 1] == pytest.approx(params.total_mass, rel=1e-12)


@pytest.mark.parametrize("which", ["mech", "mech_payload"])
def test_kinetic_energy_equals_sum_of_body_energies(which, request):
    """0.5 x_dot^T M x_dot (exact map) equals the directly computed kinetic energy of all bodies."""
    m = request.getfixturevalue(which)
    rng = np.random.default_rng(11)
    for x, xd in zip(random_poses(rng, 6, da=0.3), random_rates(rng, 6)):
        T_direct = direct_kinetic_energy(m, x, xd)
        M = m.mass_matrix(x)
        assert 0.5 * xd @ M @ xd == pytest.approx(T_direct, rel=1e-8)
        assert m.kinetic_energy(x, xd) == pytest.approx(T_direct, rel=1e-8)


def test_kinetic_energy_paper_map_single_axis(mech_paper):
    """With the paper map the kinetic energy is right for rotation about one axis: pose rotated
    about y only (alpha = gamma = 0), velocity with translation and beta_dot only."""
    rng = np.random.default_rng(12)
    for beta in (-0.3, 0.25):
        x = HOME + np.array([0.01, -0.005, 0.0, 0.0, beta, 0.0])
        xd = np.concatenate([rng.uniform(-0.2, 0.2, 3), [0.0, 0.9, 0.0]])
        assert mech_paper.kinetic_energy(x, xd) == pytest.approx(direct_kinetic_energy(mech_paper, x, xd), rel=1e-8)


@pytest.mark.parametrize("which", ["mech", "mech_payload"])
def test_potential_energy_and_gravity_is_its_gradient(which, request):
    """V = -sum m g . r over all bodies, and G(x) = dV/dx (generalised gravity, exact map)."""
    m = request.getfixturevalue(which)
    rng = np.random.default_rng(13)
    for x in random_poses(rng, 4, da=0.3):
        assert m.potential_energy(x) == pytest.approx(direct_potential_energy(m, x), rel=1e-13)
        grad = fd_jacobian(lambda y: np.array([m.potential_energy(y)]), x)[0]
        np.testing.assert_allclose(m.gravity(x), grad, rtol=0, atol=1e-7 * np.abs(grad).max())


@pytest.mark.parametrize("which", ["mech", "mech_payload"])
def test_coriolis_matches_lagrange_equations(which, request):
    """C(x, x_dot) x_dot = dM/dt x_dot - 0.5 d/dx (x_dot^T M x_dot) (Lagrange, exact map)."""
    m = request.getfixturevalue(which)
    rng = np.random.default_rng(14)
    for x, xd in zip(random_poses(rng, 4, da=0.3), random_rates(rng, 4)):
        M_dot = derivative(m.mass_matrix, x, xd, 1e-5)
        dT_dx = fd_jacobian(lambda y: np.array([m.kinetic_energy(y, xd)]), x)[0]
        expected = M_dot @ xd - dT_dx
        c = m.coriolis(x, xd)
        np.testing.assert_allclose(c, expected, rtol=0, atol=1e-7 * np.abs(expected).max())
        # Quadratic in the velocity.
        np.testing.assert_allclose(m.coriolis(x, 2.0 * xd), 4.0 * c, rtol=1e-12, atol=1e-14)


def test_free_fall_with_no_actuator_force(mech_payload):
    """Rails are vertical: with tau = 0 and zero velocity the whole mechanism falls at g."""
    rng = np.random.default_rng(15)
    for x in np.vstack([HOME, random_poses(rng, 3)]):
        xdd = mech_payload.forward_dynamics(x, np.zeros(6), np.zeros(6))
        np.testing.assert_allclose(xdd, [0, -G0, 0, 0, 0, 0], atol=1e-10)


# ---------------------------------------------------------------------------- conservation and power
def _integrate(m, x0, xd0, tau, t_end=0.3):
    def rhs(_t, z):
        return np.concatenate([z[6:], m.forward_dynamics(z[:6], z[6:], tau)])

    sol = solve_ivp(rhs, (0.0, t_end), np.concatenate([x0, xd0]), method="DOP853", rtol=1e-12, atol=1e-12,
                    dense_output=False, t_eval=np.linspace(0.0, t_end, 31))
    assert sol.success, sol.message
    return sol


@pytest.mark.parametrize("which", ["mech", "mech_payload"])
def test_energy_conserved_with_zero_actuator_force(which, request):
    """tau = 0, no wrench: T + V stays constant (relative drift < 1e-8) over 0.3 s of fall with a
    small random initial velocity that excites every coordinate."""
    m = request.getfixturevalue(which)
    rng = np.random.default_rng(16)
    xd0 = rng.uniform(-1, 1, 6) * np.array([0.1, 0.1, 0.1, 1.0, 1.0, 1.0]) + [0, 0.5, 0, 0, 0, 0]
    sol = _integrate(m, HOME, xd0, np.zeros(6))
    energy = np.array([total_energy(m, z[:6], z[6:]) for z in sol.y.T])
    assert np.ptp(sol.y[1]) > 0.2  # it really fell
    assert np.ptp(sol.y[3:6], axis=1).min() > 0.05  # and tumbled about all three axes
    assert np.max(np.abs(energy - energy[0])) / abs(energy[0]) < 1e-8


def test_energy_conserved_with_constant_holding_forces(mech):
    """Constant tau (the home holding forces) is conservative with potential -tau . d(x):
    T + V - tau . d stays constant while the platform swings about home. The drift is measured
    against the kinetic energy itself (the paper map fails this by ~3e-2)."""
    tau = mech.inverse_dynamics(HOME, np.zeros(6), np.zeros(6))
    rng = np.random.default_rng(17)
    xd0 = rng.uniform(-1, 1, 6) * np.array([0.1, 0.1, 0.1, 1.0, 1.0, 1.0])
    sol = _integrate(mech, HOME, xd0, tau)
    energy = np.array([total_energy(mech, z[:6], z[6:]) - tau @ mech.inverse_kinematics(z[:6]) for z in sol.y.T])
    kinetic = np.array([mech.kinetic_energy(z[:6], z[6:]) for z in sol.y.T])
    assert np.ptp(sol.y[:6], axis=1).min() > 5e-3
    assert np.max(np.abs(energy - energy[0])) / kinetic.max() < 1e-8


@pytest.mark.parametrize("which", ["mech", "mech_payload"])
def test_power_balance_along_driven_motion(which, request):
    """Along x(t) driven by tau from inverse dynamics under an external wrench [f; n] at P:
    d/dt (T + V) = tau . d_dot + f . v_P + n . omega, with omega = E(alpha, beta) x_dot[3:]."""
    m = request.getfixturevalue(which)
    amp = np.array([0.01, 0.012, 0.008, 0.12, 0.1, 0.15])
    freq = np.array([2.0, 3.0, 2.5, 1.5, 2.2, 3.1])
    phase = np.array([0.0, 0.5, 1.0, 0.2, 0.7, 1.3])

    def x_of(t):
        return HOME + amp * np.sin(freq * t + phase)

    def xd_of(t):
        return amp * freq * np.cos(freq * t + phase)

    def xdd_of(t):
        return -amp * freq**2 * np.sin(freq * t + phase)

    def wrench(t):
        force = [2 * np.sin(t), 3 * np.cos(2 * t), -1.5 * np.sin(3 * t)]
        moment = [0.2 * np.sin(2 * t), -0.1 * np.cos(t), 0.15]
        return np.array(force + moment)

    def energy(t):
        return total_energy(m, x_of(t), xd_of(t))

    for t in np.linspace(0.0, 2.0, 7):
        x, xd = x_of(t), xd_of(t)
        w = wrench(t)
        tau = m.inverse_dynamics(x, xd, xdd_of(t), w)
        d_dot = time_derivative(lambda tt: m.inverse_kinematics(x_of(tt)), t, 1e-4)
        omega = euler_E(x) @ xd[3:]
        power = tau @ d_dot + w[:3] @ xd[:3] + w[3:] @ omega
        scale = np.abs(tau * d_dot).sum() + abs(w[:3] @ xd[:3]) + abs(w[3:] @ omega)
        # FD accuracy is ~1e-11 here; 1e-8 leaves margin while still catching any missing term.
        assert time_derivative(energy, t, 1e-3) == pytest.approx(power, abs=1e-8 * scale)


# ---------------------------------------------------------------------------- statics and standard form
@pytest.mark.parametrize("which", ["mech", "mech_paper", "mech_payload"])
def test_statics_actuators_carry_total_weight(which, request):
    """At rest, the actuator forces along the vertical rails sum to the total weight, at any pose;
    an upward external force f_y at P relieves them by exactly f_y."""
    m = request.getfixturevalue(which)
    weight = m.params.total_mass * G0
    rng = np.random.default_rng(18)
    for x in np.vstack([HOME, random_poses(rng, 4, da=0.3)]):
        tau = m.inverse_dynamics(x, np.zeros(6), np.zeros(6))
        assert tau.sum() == pytest.approx(weight, rel=1e-12)
        tau_f = m.inverse_dynamics(x, np.zeros(6), np.zeros(6), [1.0, 20.0, -2.0, 0.3, 0.1, -0.2])
        assert tau_f.sum() == pytest.approx(weight - 20.0, rel=1e-12)
    if which != "mech_payload":
        assert weight == pytest.approx((1.734 + 6 * (0.719 + 0.171)) * G0, rel=1e-15)


def test_statics_symmetric_at_home(mech):
    """The home pose is mirror-symmetric (legs 1<->2, 3<->6, 4<->5): so are the holding forces."""
    tau = mech.inverse_dynamics(HOME, np.zeros(6), np.zeros(6))
    np.testing.assert_allclose(tau[[1, 0, 5, 4, 3, 2]], tau, rtol=1e-4)
    assert np.all(tau > 0)


def test_vertical_acceleration_needs_total_mass_times_g_plus_a(mech_payload):
    """Accelerating straight up at a needs sum(tau) = m_total (g + a) (rails vertical)."""
    a = 1.7
    tau = mech_payload.inverse_dynamics(HOME, [0, 0.3, 0, 0, 0, 0], [0, a, 0, 0, 0, 0])
    assert tau.sum() == pytest.approx(mech_payload.params.total_mass * (G0 + a), rel=1e-12)


@pytest.mark.parametrize("which", ["mech", "mech_paper", "mech_payload"])
def test_forward_dynamics_inverts_inverse_dynamics(which, request):
    """forward_dynamics(x, x_dot, inverse_dynamics(x, x_dot, x_ddot, w), w) recovers x_ddot."""
    m = request.getfixturevalue(which)
    rng = np.random.default_rng(19)
    for x, xd in zip(random_poses(rng, 8, da=0.3), random_rates(rng, 8)):
        xdd = rng.uniform(-2, 2, 6)
        w = rng.uniform(-5, 5, 6)
        tau = m.inverse_dynamics(x, xd, xdd, w)
        np.testing.assert_allclose(m.forward_dynamics(x, xd, tau, w), xdd, rtol=0, atol=1e-9)


@pytest.mark.parametrize("which", ["mech", "mech_paper"])
def test_inverse_dynamics_satisfies_standard_form(which, request):
    """M x_ddot + C x_dot + G = J^T tau + T^T [f; n] (Eq. 28), with T = blockdiag(I, E) for the
    exact map and T = I for the paper map."""
    m = request.getfixturevalue(which)
    rng = np.random.default_rng(20)
    for x, xd in zip(random_poses(rng, 6, da=0.3), random_rates(rng, 6)):
        xdd = rng.uniform(-2, 2, 6)
        w = rng.uniform(-5, 5, 6)
        T = twist_map(x) if which == "mech" else np.eye(6)
        tau = m.inverse_dynamics(x, xd, xdd, w)
        lhs = m.mass_matrix(x) @ xdd + m.bias(x, xd)
        rhs = m.jacobian(x).T @ tau + T.T @ w
        np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-10 * np.abs(lhs).max())
        np.testing.assert_allclose(m.external_force(x, w), T.T @ w, atol=1e-14)
        np.testing.assert_allclose(m.bias(x, xd), m.coriolis(x, xd) + m.gravity(x), atol=1e-12)


def test_external_moment_is_balanced_by_actuator_moment(mech):
    """At rest, a pure external moment n at P is balanced: the actuator forces it adds, applied at
    the legs, give zero net force and a moment -n (the links are two-force members at rest, so
    leg i pushes the platform along e_i with tau_i / (e_i . s))."""
    x = HOME + np.array([0.005, 0.0, -0.004, 0.05, -0.08, 0.06])
    n = np.array([0.4, -0.3, 0.5])
    dtau = mech.inverse_dynamics(x, np.zeros(6), np.zeros(6), np.r_[0, 0, 0, n]) - mech.inverse_dynamics(
        x, np.zeros(6), np.zeros(6)
    )
    e = mech.leg_directions(x)
    p = mech.params
    push = (dtau / (e @ p.rail_axis))[:, None] * e  # force of leg i on the platform
    a = mech.joint_positions(x)["platform_joints"] - x[:3]
    np.testing.assert_allclose(push.sum(0), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.cross(a, push).sum(0), -n, atol=1e-12)


# ---------------------------------------------------------------------------- Euler-rate maps
def _single_axis_motion(axis: int):
    def x_of(t):
        x = HOME + np.array([0.01 * np.sin(2 * t), 0.01 * np.sin(3 * t), 0.008 * np.cos(2.5 * t), 0, 0, 0])
        x[3 + axis] = 0.2 * np.sin(1.7 * t + 0.3)
        return x

    return x_of


def _rates(x_of, t, h=1e-4):
    xd = time_derivative(x_of, t, h)
    xdd = (x_of(t + 1e-3) - 2 * x_of(t) + x_of(t - 1e-3)) / 1e-6
    return xd, xdd


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_euler_maps_agree_for_single_axis_motion(mech, mech_paper, axis):
    """Rotation about one axis only (the other two angles zero): omega = rates exactly, so the
    exact and the paper map give the same tau, also under an external wrench."""
    x_of = _single_axis_motion(axis)
    w = np.array([1.0, -2.0, 0.5, 0.2, -0.3, 0.1])
    for t in (0.2, 0.9, 1.6):
        x = x_of(t)
        xd, xdd = _rates(x_of, t)
        tau_exact = mech.inverse_dynamics(x, xd, xdd, w)
        tau_paper = mech_paper.inverse_dynamics(x, xd, xdd, w)
        np.testing.assert_allclose(tau_paper, tau_exact, rtol=1e-12, atol=1e-12)
        # On the coordinates that move (translations and that one angle) T e_j = e_j, so the
        # mass-matrix blocks agree too.
        S = np.ix_([0, 1, 2, 3 + axis], [0, 1, 2, 3 + axis])
        np.testing.assert_allclose(mech_paper.mass_matrix(x)[S], mech.mass_matrix(x)[S], rtol=1e-12, atol=1e-15)


def test_euler_maps_differ_for_two_axis_motion(mech, mech_paper):
    """Rotation about two axes (beta and gamma together): omega != rates, so the paper map's tau
    differs measurably (> 1e-3 relative) from the exact one."""

    def x_of(t):
        return HOME + np.array([0, 0, 0, 0.0, 0.3 * np.sin(3 * t + 0.5), 0.3 * np.sin(4 * t + 0.2)])

    for t in (0.0, 0.4, 0.8, 1.2):
        x = x_of(t)
        xd, xdd = _rates(x_of, t)
        tau_exact = mech.inverse_dynamics(x, xd, xdd)
        tau_paper = mech_paper.inverse_dynamics(x, xd, xdd)
        assert np.linalg.norm(tau_paper - tau_exact) / np.linalg.norm(tau_exact) > 1e-3


# ---------------------------------------------------------------------------- modelling error
def test_model_error_scales_M_C_G(mech):
    """with_model_error(eps_M, eps_C, eps_G) scales M, C x_dot and G by (1 + eps) each (Eq. 29)."""
    rng = np.random.default_rng(21)
    x, xd = random_poses(rng, 1, da=0.3)[0], random_rates(rng, 1)[0]
    M0, C0, G0_ = mech.mass_matrix(x), mech.coriolis(x, xd), mech.gravity(x)
    same = mech.with_model_error(0.05, 0.05, 0.05)
    np.testing.assert_allclose(same.mass_matrix(x), 1.05 * M0, rtol=1e-14)
    np.testing.assert_allclose(same.coriolis(x, xd), 1.05 * C0, rtol=1e-14)
    np.testing.assert_allclose(same.gravity(x), 1.05 * G0_, rtol=1e-14)
    plant = mech.with_model_error(0.05, -0.03, 0.1)
    np.testing.assert_allclose(plant.mass_matrix(x), 1.05 * M0, rtol=1e-14)
    np.testing.assert_allclose(plant.coriolis(x, xd), 0.97 * C0, rtol=1e-14)
    np.testing.assert_allclose(plant.gravity(x), 1.1 * G0_, rtol=1e-14)
    np.testing.assert_allclose(plant.bias(x, xd), 0.97 * C0 + 1.1 * G0_, rtol=1e-13)
    np.testing.assert_allclose(plant.nominal().mass_matrix(x), M0, rtol=1e-15)
    np.testing.assert_allclose(plant.jacobian(x), mech.jacobian(x), rtol=1e-15)  # kinematics untouched


def test_model_error_changes_forward_and_inverse_dynamics(mech):
    """The scaled plant's x_ddot = ((1+eM) M0)^-1 (J^T tau + F_ext - (1+eC) C0 x_dot - (1+eG) G0),
    and its inverse dynamics is J^-T ((1+eM) M0 x_ddot + (1+eC) C0 x_dot + (1+eG) G0 - F_ext)."""
    rng = np.random.default_rng(22)
    plant = mech.with_model_error(0.05, -0.03, 0.1)
    for x, xd in zip(random_poses(rng, 4, da=0.3), random_rates(rng, 4)):
        tau = mech.inverse_dynamics(x, np.zeros(6), np.zeros(6)) + rng.uniform(-3, 3, 6)
        w = rng.uniform(-2, 2, 6)
        M0, C0, Gv = mech.mass_matrix(x), mech.coriolis(x, xd), mech.gravity(x)
        J, F = mech.jacobian(x), mech.external_force(x, w)
        expected = np.linalg.solve(1.05 * M0, J.T @ tau + F - 0.97 * C0 - 1.1 * Gv)
        got = plant.forward_dynamics(x, xd, tau, w)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-10)
        assert np.linalg.norm(got - mech.forward_dynamics(x, xd, tau, w)) > 1e-3
        xdd = rng.uniform(-2, 2, 6)
        expected_tau = np.linalg.solve(J.T, 1.05 * M0 @ xdd + 0.97 * C0 + 1.1 * Gv - F)
        np.testing.assert_allclose(plant.inverse_dynamics(x, xd, xdd, w), expected_tau, rtol=0, atol=1e-9)
    # Holding forces of the nominal model let the plant with 10 % more gravity sag.
    hold = mech.inverse_dynamics(HOME, np.zeros(6), np.zeros(6))
    assert plant.forward_dynamics(HOME, np.zeros(6), hold)[1] == pytest.approx(-(0.1 / 1.05) * G0, rel=1e-9)


@pytest.mark.parametrize("which", ["mech", "mech_paper", "mech_payload"])
def test_forward_dynamics_in_twist_coordinates_equals_the_pose_coordinate_solve(which, request):
    """forward_dynamics solves in twist coordinates (Cholesky of M_t, then T^-1); on 1,000 random
    states, forces and wrenches, with modelling error, it equals the textbook pose-coordinate form
    x_ddot = ((1+eM) M)^-1 (J^T tau + T^T w - (1+eC) C x_dot - (1+eG) G), LAPACK-solved, to 1e-12
    relative. Angles up to 0.6 rad reach kappa ~ 1e3 and cos(beta) ~ 0.8."""
    nominal = request.getfixturevalue(which)
    plant = nominal.with_model_error(0.2, -0.3, 0.1)
    rng = np.random.default_rng(31)
    worst = 0.0
    for x, xd in zip(random_poses(rng, 1000, dp=0.03, da=0.6), random_rates(rng, 1000)):
        if not np.all(np.isfinite(nominal.inverse_kinematics(x))):
            continue
        tau, w = rng.uniform(-200, 200, 6), rng.uniform(-20, 20, 6)
        M, C, G, J = nominal.mass_matrix(x), nominal.coriolis(x, xd), nominal.gravity(x), nominal.jacobian(x)
        expected = np.linalg.solve(1.2 * M, J.T @ tau + nominal.external_force(x, w) - 0.7 * C - 1.1 * G)
        got = plant.forward_dynamics(x, xd, tau, w)
        worst = max(worst, np.abs(got - expected).max() / np.abs(expected).max())
    assert worst < 1e-12


def test_from_terms_kernels_equal_the_kernels_bit_for_bit(mech, mech_payload):
    """The sampled loop's shared twist_terms give exactly forward_dynamics, lumped_uncertainty,
    actuator_forces, slider_positions and pose_condition, and are not modified by their users."""
    from pus6.model.conditioning import homogenised_condition, pose_condition
    from pus6.model.dynamics import (
        TWIST_TERMS_SIZE,
        acceleration_from_terms,
        actuator_forces,
        forces_from_terms,
        forward_dynamics,
        lumped_uncertainty,
        twist_terms,
        uncertainty_from_terms,
    )
    from pus6.model.kinematics import slider_positions

    plant = mech_payload.with_model_error(0.1, -0.2, 0.05)
    plant_kernel, model_kernel = plant.kernel_data(), mech.kernel_data()
    (pp, ps), (mp, ms) = (plant_kernel.packed, plant_kernel.scale), (model_kernel.packed, model_kernel.scale)
    rng = np.random.default_rng(33)
    for x, xd in zip(random_poses(rng, 50), random_rates(rng, 50)):
        tau, w, columns = rng.uniform(-50, 50, 6), rng.uniform(-5, 5, 6), rng.uniform(-2, 2, (6, 3))
        plant_terms = twist_terms(x, xd, pp, True, np.empty(TWIST_TERMS_SIZE))
        model_terms = twist_terms(x, xd, mp, True, np.empty(TWIST_TERMS_SIZE))
        before = [t.copy() for t in (*plant_terms, *model_terms)]
        x_ddot = acceleration_from_terms(plant_terms, x, tau, w, True, ps)
        assert np.array_equal(x_ddot, forward_dynamics(x, xd, tau, w, pp, True, ps))
        dq = uncertainty_from_terms(plant_terms, model_terms, x, x_ddot, w, ps, ms, True)
        assert np.array_equal(dq, lumped_uncertainty(x, xd, x_ddot, w, pp, ps, mp, ms, True))
        forces = forces_from_terms(model_terms, columns, w, True, ms)
        assert np.array_equal(forces, actuator_forces(x, xd, columns, w, True, mp, True, ms))
        assert np.array_equal(plant_terms[6], slider_positions(x, pp))
        length = plant_kernel.length
        assert homogenised_condition(plant_terms[3], length) == pose_condition(x, pp, length)
        assert all(np.array_equal(t, b) for t, b in zip((*plant_terms, *model_terms), before))
        assert np.abs(dq).max() > 1e-3  # the plant and the model differ


def test_euler_rates_from_angular_inverts_the_rate_map():
    """E(angles) (E^-1 omega) = omega (closed-form inverse), in place too; not finite at cos(beta) = 0."""
    from pus6.model.rotations import euler_rate_matrix, euler_rates_from_angular_into

    rng = np.random.default_rng(32)
    for angles, omega in zip(rng.uniform(-1.4, 1.4, (200, 3)), rng.normal(size=(200, 3))):
        rates = np.empty(3)
        euler_rates_from_angular_into(angles, omega, rates)
        np.testing.assert_allclose(euler_rate_matrix(angles) @ rates, omega, rtol=0, atol=1e-12 * np.abs(rates).max())
        in_place = omega.copy()
        euler_rates_from_angular_into(angles, in_place, in_place)
        assert np.array_equal(in_place, rates)
    singular = np.empty(3)
    euler_rates_from_angular_into(np.array([0.3, np.pi / 2, 0.0]), np.array([0.0, 1.0, 1.0]), singular)
    assert not np.isfinite(singular).all() or np.abs(singular).max() > 1e12


# ---------------------------------------------------------------------------- batches
@pytest.mark.parametrize("which", ["mech", "mech_paper", "mech_payload"])
def test_dynamics_batches_equal_single_calls(which, request):
    """mass_matrix_batch, forward_dynamics_batch and inverse_dynamics_batch equal the single calls,
    with and without wrenches and with a modelling error."""
    base = request.getfixturevalue(which)
    rng = np.random.default_rng(23)
    n = 8
    xs, xds = random_poses(rng, n, da=0.3), random_rates(rng, n)
    taus, xdds, ws = rng.uniform(10, 14, (n, 6)), rng.uniform(-2, 2, (n, 6)), rng.uniform(-3, 3, (n, 6))
    for m in (base, base.with_model_error(0.05, -0.03, 0.1)):
        Ms = m.mass_matrix_batch(xs)
        fd_w, fd_0 = m.forward_dynamics_batch(xs, xds, taus, ws), m.forward_dynamics_batch(xs, xds, taus)
        id_w, id_0 = m.inverse_dynamics_batch(xs, xds, xdds, ws), m.inverse_dynamics_batch(xs, xds, xdds)
        assert Ms.shape == (n, 6, 6) and fd_w.shape == id_w.shape == (n, 6)
        tol = dict(rtol=1e-12, atol=1e-12)
        for k in range(n):
            np.testing.assert_allclose(Ms[k], m.mass_matrix(xs[k]), rtol=1e-14, atol=1e-16)
            np.testing.assert_allclose(fd_w[k], m.forward_dynamics(xs[k], xds[k], taus[k], ws[k]), **tol)
            np.testing.assert_allclose(fd_0[k], m.forward_dynamics(xs[k], xds[k], taus[k]), **tol)
            np.testing.assert_allclose(id_w[k], m.inverse_dynamics(xs[k], xds[k], xdds[k], ws[k]), **tol)
            np.testing.assert_allclose(id_0[k], m.inverse_dynamics(xs[k], xds[k], xdds[k]), **tol)
