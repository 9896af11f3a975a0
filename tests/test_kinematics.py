"""Kinematics (SPEC.md §1, §3): inverse/forward kinematics, Jacobians, Euler-rate maps."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import HOME, derivative, euler_E, random_poses, random_rates, rotation, twist_map

from pus6 import Mechanism, ModelError
from pus6.model.conditioning import characteristic_length
from pus6.model.kinematics import pack_parameters, slider_positions


def test_home_slider_positions_are_100_mm(mech):
    """At home every leg of the paper's mechanism sits at d_i = 0.100 m (table rounding ~1.5e-6)."""
    d = mech.inverse_kinematics(HOME)
    assert d.shape == (6,)
    np.testing.assert_allclose(d, 0.100, rtol=0, atol=2e-6)


def test_rotation_is_Rx_Ry_Rz_and_joints_follow_the_platform(mech, params):
    """R = Rx(alpha) Ry(beta) Rz(gamma) (intrinsic x-y'-z''); S joints sit at P + R a_i^p."""
    rng = np.random.default_rng(1)
    for x in random_poses(rng, 10, da=0.4):
        jp = mech.joint_positions(x)
        R = rotation(x)
        np.testing.assert_allclose(jp["rotation"], R, atol=1e-14)
        np.testing.assert_allclose(jp["platform_joints"], x[:3] + params.platform_joints @ R.T, atol=1e-14)


def test_inverse_kinematics_closes_every_loop(mech, params):
    """Loop closure (Eq. 3): P + R a_i^p = B_i + d_i s + l e_i with |e_i| = 1 and the link rising
    from the slider to the platform (e_i . s > 0); slider and link-centre positions are consistent."""
    rng = np.random.default_rng(2)
    s = params.rail_axis
    for x in random_poses(rng, 20):
        d = mech.inverse_kinematics(x)
        e = mech.leg_directions(x)
        jp = mech.joint_positions(x)
        joints = x[:3] + params.platform_joints @ rotation(x).T
        sliders = params.rail_points + np.outer(d, s)
        np.testing.assert_allclose(np.linalg.norm(joints - sliders, axis=1), params.link_length, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(e, axis=1), 1.0, atol=1e-12)
        np.testing.assert_allclose(sliders + params.link_length * e, joints, atol=1e-12)
        assert np.all(e @ s > 0.0)
        np.testing.assert_allclose(jp["sliders"], sliders, atol=1e-14)
        np.testing.assert_allclose(jp["link_centres"], sliders + 0.5 * params.link_length * e, atol=1e-14)
        np.testing.assert_allclose(mech.transmission(x), e @ s, atol=1e-14)


def test_vertical_translation_moves_only_the_sliders(mech):
    """Rails are vertical (s = y): lifting the platform by h lifts every slider by h, links unchanged."""
    rng = np.random.default_rng(3)
    for x in random_poses(rng, 5):
        lifted = x + np.array([0, 0.3, 0, 0, 0, 0])
        np.testing.assert_allclose(mech.inverse_kinematics(lifted), mech.inverse_kinematics(x) + 0.3, atol=1e-12)
        np.testing.assert_allclose(mech.leg_directions(lifted), mech.leg_directions(x), atol=1e-12)


def test_forward_kinematics_inverts_inverse_kinematics(mech):
    """FK(IK(x)) = x to 1e-10 over 50 reachable poses, from the home guess and from a nearby guess."""
    rng = np.random.default_rng(4)
    for x in random_poses(rng, 50):
        d = mech.inverse_kinematics(x)
        np.testing.assert_allclose(mech.forward_kinematics(d), x, rtol=0, atol=1e-10)
        guess = x + rng.uniform(-1, 1, 6) * np.array([2e-3, 2e-3, 2e-3, 1e-2, 1e-2, 1e-2])
        np.testing.assert_allclose(mech.forward_kinematics(d, guess=guess), x, rtol=0, atol=1e-10)
        np.testing.assert_allclose(mech.forward_kinematics(d, guess=HOME), x, rtol=0, atol=1e-10)


def test_forward_kinematics_independent_of_euler_map(mech_paper):
    """The pose that produces given slider positions does not depend on the Euler-rate convention."""
    rng = np.random.default_rng(41)
    for x in random_poses(rng, 10):
        np.testing.assert_allclose(mech_paper.forward_kinematics(mech_paper.inverse_kinematics(x)), x, atol=1e-10)


def test_forward_kinematics_full_output(mech):
    """full_output reports the Newton steps and a residual max|IK(x) - d| within tol."""
    x = HOME + np.array([0.01, -0.005, 0.008, 0.05, -0.1, 0.07])
    d = mech.inverse_kinematics(x)
    res = mech.forward_kinematics(d, full_output=True)
    assert res.converged
    assert 1 <= res.iterations <= 50
    assert 0.0 <= res.residual <= 1e-12
    np.testing.assert_allclose(res.x, x, atol=1e-10)
    assert np.max(np.abs(mech.inverse_kinematics(res.x) - d)) == pytest.approx(res.residual, abs=1e-15)
    # Starting at the answer takes no step at all.
    assert mech.forward_kinematics(d, guess=x, full_output=True).iterations == 0


def test_jacobian_exact_map_matches_finite_differences(mech):
    """d_dot = J(x) x_dot: every column of J equals the FD derivative of IK along that coordinate."""
    rng = np.random.default_rng(5)
    for x in random_poses(rng, 10, da=0.3):
        fd = np.column_stack([derivative(mech.inverse_kinematics, x, np.eye(6)[j], 1e-5) for j in range(6)])
        np.testing.assert_allclose(mech.jacobian(x), fd, rtol=0, atol=1e-9)


def test_jacobian_is_twist_jacobian_times_euler_map(mech, params):
    """J = J_inv blockdiag(I, E) (exact map); J_inv's translation block is e_i^T / (e_i . s), and
    its rotation block is (a_i x e_i)^T / (e_i . s) (Eq. 18)."""
    rng = np.random.default_rng(6)
    for x in random_poses(rng, 5, da=0.3):
        J_inv = mech.twist_jacobian(x)
        np.testing.assert_allclose(mech.jacobian(x), J_inv @ twist_map(x), atol=1e-13)
        e = mech.leg_directions(x)
        es = (e @ params.rail_axis)[:, None]
        a = params.platform_joints @ rotation(x).T
        np.testing.assert_allclose(J_inv[:, :3], e / es, atol=1e-13)
        np.testing.assert_allclose(J_inv[:, 3:], np.cross(a, e) / es, atol=1e-13)


def test_jacobian_paper_map_matches_fd_for_translations_and_single_axis(mech_paper):
    """Paper map omega = rates: J equals FD of IK for translations everywhere, and along an angle
    at a pose rotated about that one axis only (where E's column is the unit axis)."""
    rng = np.random.default_rng(7)
    for x in random_poses(rng, 5, da=0.3):
        J = mech_paper.jacobian(x)
        for j in range(3):
            fd = derivative(mech_paper.inverse_kinematics, x, np.eye(6)[j], 1e-5)
            np.testing.assert_allclose(J[:, j], fd, atol=1e-9)
    for axis in (3, 4, 5):
        for angle in (-0.3, 0.2):
            x = HOME.copy()  # the other two angles stay exactly zero
            x[axis] = angle
            x[:3] += rng.uniform(-0.01, 0.01, 3)
            fd = derivative(mech_paper.inverse_kinematics, x, np.eye(6)[axis], 1e-5)
            np.testing.assert_allclose(mech_paper.jacobian(x)[:, axis], fd, atol=1e-9)


def test_jacobian_paper_map_differs_for_two_axis_pose(mech, mech_paper):
    """At a pose with alpha and beta nonzero, d/dgamma of IK has omega = E[:, 2] != z: the paper's
    Jacobian column differs measurably from FD, while the exact one matches."""
    x = HOME + np.array([0.0, 0.0, 0.0, 0.25, 0.3, 0.1])
    assert np.linalg.norm(euler_E(x)[:, 2] - [0, 0, 1]) > 0.1
    fd = derivative(mech.inverse_kinematics, x, np.eye(6)[5], 1e-5)
    np.testing.assert_allclose(mech.jacobian(x)[:, 5], fd, atol=1e-9)
    rel = np.linalg.norm(mech_paper.jacobian(x)[:, 5] - fd) / np.linalg.norm(fd)
    assert rel > 1e-3
    # ... and along beta (E[:, 1] = Rx y != y when alpha != 0).
    fd_b = derivative(mech.inverse_kinematics, x, np.eye(6)[4], 1e-5)
    assert np.linalg.norm(mech_paper.jacobian(x)[:, 4] - fd_b) / np.linalg.norm(fd_b) > 1e-3


def test_platform_angular_velocity_is_E_times_rates(mech):
    """The world angular velocity from dR/dt R^T equals E(alpha, beta) x_dot[3:] (SPEC.md §1)."""
    rng = np.random.default_rng(8)
    for x, xd in zip(random_poses(rng, 5, da=0.5), random_rates(rng, 5)):
        R = mech.joint_positions(x)["rotation"]
        Rdot = derivative(lambda y: mech.joint_positions(y)["rotation"], x, xd)
        W = Rdot @ R.T
        np.testing.assert_allclose(W, -W.T, atol=1e-10)
        np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], euler_E(x) @ xd[3:], atol=1e-10)


def test_slider_velocities_and_accelerations_along_a_trajectory(mech):
    """d_dot (Eq. 6) and d_ddot (Eqs. 11-13) equal time derivatives of IK along a smooth x(t)."""
    amp = np.array([0.01, 0.012, 0.008, 0.12, 0.1, 0.15])
    freq = np.array([2.0, 3.0, 2.5, 1.5, 2.2, 3.1])
    phase = np.array([0.0, 0.5, 1.0, 0.2, 0.7, 1.3])

    def x_of(t):
        return HOME + amp * np.sin(freq * t + phase)

    for t in (0.0, 0.4, 1.1):
        x = x_of(t)
        xd = amp * freq * np.cos(freq * t + phase)
        xdd = -amp * freq**2 * np.sin(freq * t + phase)
        ik = lambda tt: mech.inverse_kinematics(x_of(tt))
        d_dot_fd = derivative(ik, t, 1.0, 1e-4)
        d_ddot_fd = (ik(t + 1e-3) - 2 * ik(t) + ik(t - 1e-3)) / 1e-6
        np.testing.assert_allclose(mech.slider_velocities(x, xd), d_dot_fd, atol=1e-10)
        np.testing.assert_allclose(mech.slider_accelerations(x, xd, xdd), d_ddot_fd, atol=2e-6)


def test_slider_accelerations_paper_map_single_axis(mech, mech_paper):
    """For rotation about one axis only, both Euler maps give the same slider accelerations."""
    x = HOME + np.array([0.01, 0.0, -0.01, 0.0, 0.2, 0.0])
    xd = np.array([0.05, -0.02, 0.03, 0.0, 0.8, 0.0])
    xdd = np.array([0.3, 0.1, -0.2, 0.0, -1.5, 0.0])
    np.testing.assert_allclose(
        mech_paper.slider_accelerations(x, xd, xdd), mech.slider_accelerations(x, xd, xdd), atol=1e-12
    )


def test_kinematics_batches_equal_single_calls(mech, mech_paper):
    """inverse_kinematics_batch and jacobian_batch return the single-pose results row by row."""
    rng = np.random.default_rng(9)
    xs = random_poses(rng, 12)
    d = mech.inverse_kinematics_batch(xs)
    assert d.shape == (12, 6)
    for m in (mech, mech_paper):
        J = m.jacobian_batch(xs)
        assert J.shape == (12, 6, 6)
        for n, x in enumerate(xs):
            np.testing.assert_allclose(d[n], mech.inverse_kinematics(x), rtol=0, atol=1e-15)
            np.testing.assert_allclose(J[n], m.jacobian(x), rtol=0, atol=1e-14)


def test_kernel_data_is_the_mechanisms_own_frozen_view(params):
    """``Mechanism.kernel_data()``: what the compiled kernels take, as the mechanism's own objects
    (the same arrays on every call, no copies), in a record that cannot be rebound."""
    mech = Mechanism(params, euler_rates="paper", model_error=ModelError(0.1, -0.2, 0.05))
    kernel = mech.kernel_data()
    assert mech.kernel_data() is kernel and mech.kernel_data().packed is kernel.packed
    assert np.array_equal(kernel.packed, pack_parameters(params))
    assert kernel.exact is False and Mechanism(params).kernel_data().exact is True
    assert np.array_equal(kernel.scale, [1.1, 0.8, 1.05])
    assert kernel.length == characteristic_length(params)
    with pytest.raises(dataclasses.FrozenInstanceError):
        kernel.packed = np.zeros(3)
    assert np.array_equal(slider_positions(HOME, kernel.packed), mech.inverse_kinematics(HOME))
