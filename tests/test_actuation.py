"""Actuation (pus6.hardware.actuation): the drive force chain, the integration with the plant,
its power balance, the limits, and the [actuation] table of a scenario."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import brentq

from pus6.cli.run import _metrics_table
from pus6.control import ComputedTorquePD, Controller, ControllerOutput, Reference
from pus6.errors import (
    InputError,
    ParameterError,
    ScenarioError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from pus6.hardware import Actuation
from pus6.hardware import actuation_kernels as _kernels
from pus6.hardware.actuation import ACTUATION_SIGNALS, Drives, DriveState, EndStopError, advance
from pus6.inputs.trajectories import AffineSinusoidTrajectory, Sinusoid
from pus6.model.dynamics import TWIST_TERMS_SIZE, rk4_substeps, twist_terms
from pus6.model.mechanism import Mechanism
from pus6.results import run_metrics
from pus6.results.actuation_metrics import actuation_metrics, effective_force_limit
from pus6.scenario import BUILTIN_DIR, Scenario, load_scenario
from pus6.sim.simulation import SIGNALS, SimulationResult, simulate

HOME = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])


class ScheduledForce(Controller):
    """Open loop: the force command ``schedule(t)`` (N), whatever the state."""

    def __init__(self, model: Mechanism, schedule) -> None:
        super().__init__(model)
        self.schedule = schedule

    def evaluate(self, t, state, x, x_dot, ref):
        zero = np.zeros(6)
        out = ControllerOutput(np.asarray(self.schedule(t), dtype=float), zero, zero, x - ref.x_d, x_dot - ref.x_d_dot)
        return out, np.zeros(0)


def _hold() -> np.ndarray:
    """Forces that hold the bare paper platform still at home (N)."""
    return Mechanism.paper().inverse_dynamics(HOME, np.zeros(6), np.zeros(6))


def _at_home():
    return AffineSinusoidTrajectory(HOME)


def _open_loop(actuation, schedule, duration, *, step=1e-3, substeps=None, x_dot0=None):
    plant = Mechanism.paper()
    return simulate(
        plant, ScheduledForce(plant, schedule), _at_home(), duration, step=step, substeps=substeps,
        actuation=actuation, x_dot0=np.zeros(6) if x_dot0 is None else x_dot0, divergence_limit=10.0,
    )


def _energy(plant: Mechanism, result: SimulationResult) -> np.ndarray:
    return np.array([plant.kinetic_energy(x, v) + plant.potential_energy(x) for x, v in zip(result.x, result.x_dot)])


# ---------------------------------------------------------------------- the model
def test_bad_values_are_named():
    with pytest.raises(ParameterError, match="force_limit must be > 0.*-5"):
        Actuation(force_limit=-5.0)
    with pytest.raises(ParameterError, match="coulomb_friction must be >= 0 and finite"):
        Actuation(coulomb_friction=math.inf)
    with pytest.raises(ParameterError, match="viscous_friction must be a number or 6 numbers, got shape"):
        Actuation(viscous_friction=[1.0, 2.0])
    with pytest.raises(ParameterError, match="current_loop_bandwidth must be a positive number, got 0"):
        Actuation(current_loop_bandwidth=0.0)
    with pytest.raises(ParameterError, match="friction_velocity must be a positive finite number"):
        Actuation(friction_velocity=math.inf)
    with pytest.raises(ParameterError, match="stroke_min < stroke_max, got 0.2, 0.1"):
        Actuation(stroke_min=0.2, stroke_max=0.1)
    with pytest.raises(InputError, match="needs mode = 'sampled'"):
        plant = Mechanism.paper()
        simulate(plant, ScheduledForce(plant, lambda t: _hold()), _at_home(), 0.01, mode="continuous",
                 actuation=Actuation())


def test_force_chain_pieces():
    act = Actuation(force_limit=100.0, speed_limit=0.5, speed_limit_gain=1000.0, current_loop_bandwidth=100.0,
                    coulomb_friction=4.0, viscous_friction=10.0, friction_velocity=1e-3)
    assert act.time_constant == pytest.approx(1.0 / (2 * math.pi * 100.0), rel=1e-15)
    np.testing.assert_array_equal(act.saturate(np.array([150.0, -150.0, 50.0, 0, 0, 0])), [100, -100, 50, 0, 0, 0])
    # speed limiter: nothing below the band, brakes beyond the limit, at most the peak force
    f, limited = act.drive_force(np.full(6, 80.0), np.array([0.0, 0.45, 0.5, 0.6, -0.6, 0.8]))
    # (at -0.6 m/s the regulator asks for at least K_v (0.6 - 0.5) = 100 N of braking, more than the 80 N)
    np.testing.assert_allclose(f, [80.0, 50.0, 0.0, -100.0, 100.0, -100.0])
    np.testing.assert_array_equal(limited, [False, True, True, True, True, True])
    # friction opposes the motion; far from zero speed it is F_c + b |v|
    fr = act.friction(np.array([0.1, -0.1, 0.0, 1e-3, 0, 0]))
    np.testing.assert_allclose(fr[:3], [-(4.0 + 1.0), 4.0 + 1.0, 0.0])
    assert fr[3] == pytest.approx(-(4.0 * math.tanh(1.0) + 10.0 * 1e-3))
    assert "coulomb_friction=4.0" in repr(act) and "stroke" not in repr(act)


def test_substeps_resolve_the_fastest_drive_term():
    plant = Mechanism.paper()
    assert Actuation().substeps(plant, 1e-3) == 1  # as the ideal actuators (MAX_RK4_STEP, 1 ms)
    assert Actuation().substeps(plant, 1e-2) == 10
    act = Actuation(coulomb_friction=8.0, friction_velocity=1e-3)
    tau = plant.params.slider_mass * 1e-3 / 8.0
    assert act.substeps(plant, 1e-3) == math.ceil(1e-3 / tau)


def test_the_drive_kernels_run_as_plain_python_without_dividing_by_zero():
    """With numba off (NUMBA_DISABLE_JIT=1, pus6/_jit.py: the same results) the kernels are Python, whose float
    division by zero raises: no current loop (T = 0) and no friction (a bound m v_s / F_c of F_c = 0) must not
    divide by zero, and give the compiled values."""
    act = Actuation(speed_limit=0.5, viscous_friction=20.0)  # T = 0, no Coulomb friction
    code = (
        "import warnings, numpy as np\n"
        "warnings.simplefilter('error')\n"
        "from pus6.hardware import Actuation\n"
        "from pus6.hardware import actuation_kernels as k\n"
        "act = Actuation(speed_limit=0.5, viscous_friction=20.0)\n"
        "print(k.lagged(np.zeros(6), np.full(6, 3.0), 2e-4, act.time_constant).tolist())\n"
        "print(repr(k.shortest_time_constant(0.7, act.kernel_arguments(), 1e-3)))\n"
    )
    python = subprocess.run([sys.executable, "-c", code], check=False, env={**os.environ, "NUMBA_DISABLE_JIT": "1"},
                            capture_output=True, text=True, timeout=120)
    assert python.returncode == 0, python.stderr
    lag, step = python.stdout.splitlines()
    assert lag == repr(_kernels.lagged(np.zeros(6), np.full(6, 3.0), 2e-4, act.time_constant).tolist())
    assert float(step) == _kernels.shortest_time_constant(0.7, act.kernel_arguments(), 1e-3) == min(
        1e-3, 0.7 / 20.0, 0.7 / act.speed_limit_gain)


def _lightest_slider_inertia(plant, x):
    """The smallest eigenvalue of the slider-space mass matrix J^-T M J^-1 at x (kg), from the public methods."""
    j_inv = np.linalg.inv(plant.jacobian(x))
    return float(np.linalg.eigvalsh(j_inv.T @ plant.mass_matrix(x) @ j_inv)[0])


@pytest.mark.parametrize("payload", [0.0, 10.0])
def test_substeps_at_a_pose_resolve_the_friction_on_its_slider_space_mass(payload):
    plant = load_scenario("gait-td-7y").plant() if payload else Mechanism.paper()  # gait-td-7y: 10 kg on the platform
    act = Actuation(coulomb_friction=8.0, viscous_friction=30.0, friction_velocity=1e-3)
    pose = HOME + np.array([0.01, -0.02, 0.005, 0.05, -0.03, 0.1])
    mass = _lightest_slider_inertia(plant, pose)
    assert mass > plant.params.slider_mass  # the platform and the legs add to the slider's own inertia
    assert act.substeps(plant, 1e-3, pose) == math.ceil(1e-3 / (mass * 1e-3 / 8.0) - 1e-9)
    assert act.substeps(plant, 1e-3, pose) < act.substeps(plant, 1e-3)  # the slider-mass bound is the worst case


def test_the_slider_space_mass_is_lapacks_smallest_eigenvalue_from_the_twist_terms():
    """The kernel (Jacobi rotations on the twist-space terms) against LAPACK on the pose-coordinate matrices
    of Mechanism's public methods, on random poses with and without a payload; and it reads only the
    pose-dependent twist terms (the compiled loop takes them from its sample at the true rate)."""
    rng = np.random.default_rng(7)
    for plant in (Mechanism.paper(), load_scenario("gait-td-7y").plant()):
        kernel = plant.kernel_data()
        for x in HOME + rng.uniform(-1.0, 1.0, (50, 6)) * np.array([0.03, 0.03, 0.03, 0.1, 0.1, 0.1]):
            ours = _kernels.slider_space_mass(x, kernel.packed, kernel.exact, kernel.scale)
            np.testing.assert_allclose(ours, _lightest_slider_inertia(plant, x), rtol=1e-12)
            at_rest, moving = np.empty(TWIST_TERMS_SIZE), np.empty(TWIST_TERMS_SIZE)
            rest = twist_terms(x, np.zeros(6), kernel.packed, kernel.exact, at_rest)
            move = twist_terms(x, rng.normal(0.0, 0.5, 6), kernel.packed, kernel.exact, moving)
            for index in (0, 3):  # M_t and J_inv
                np.testing.assert_array_equal(rest[index], move[index])
    kernel = Mechanism.paper().kernel_data()
    for broken in (HOME + np.array([0.0, 0.0, np.nan, 0.0, 0.0, 0.0]), HOME + np.array([0.0, 0.0, 0.0, 0.0, np.inf, 0.0])):
        # NaN terms: the slider mass, the bound for every pose
        assert _kernels.slider_space_mass(broken, kernel.packed, kernel.exact, kernel.scale) == \
            Mechanism.paper().params.slider_mass


def _exact_substeps(M_t, J_inv, kernel, duration, drive):
    """The substep count from the Jacobi rotations' smallest eigenvalue (the rule's own computation)."""
    mass = _kernels.slider_space_mass_from_terms(M_t, J_inv, kernel.packed, kernel.scale)
    return _kernels.substeps_for_mass(mass, duration, drive)


def test_the_substep_count_by_cholesky_bounds_is_that_of_the_eigenvalue():
    """substeps_from_terms (bounds certified by Cholesky, the eigenvalue only where they do not decide) gives
    the integer of substeps_for_mass(slider_space_mass_from_terms): 2,000 random poses of two plants, at
    sample periods from 0.1 to 3 ms (counts 1-40), with and without a speed limiter; at sample periods that
    put the mass exactly on a threshold of the count (the fallback), and at poses that are not finite."""
    rng = np.random.default_rng(26)
    drives = [Actuation(coulomb_friction=8.0, viscous_friction=30.0, friction_velocity=1e-3),
              Actuation(coulomb_friction=2.0, viscous_friction=200.0, speed_limit=0.5, speed_limit_gain=3000.0)]
    work = np.empty(TWIST_TERMS_SIZE)
    compared = thresholds = 0
    for plant in (Mechanism.paper(), load_scenario("gait-td-7y").plant()):
        kernel = plant.kernel_data()
        for x in HOME + rng.uniform(-1.0, 1.0, (1000, 6)) * np.array([0.04, 0.04, 0.04, 0.2, 0.2, 0.2]):
            M_t, _, _, J_inv, _, _, _ = twist_terms(x, np.zeros(6), kernel.packed, kernel.exact, work)
            drive = drives[int(rng.integers(2))].kernel_arguments()
            duration = float(rng.uniform(1e-4, 3e-3))
            expected = _exact_substeps(M_t, J_inv, kernel, duration, drive)
            assert _kernels.substeps_from_terms(M_t, J_inv, kernel.packed, kernel.scale, duration, drive) == expected
            compared += 1
            mass = _kernels.slider_space_mass_from_terms(M_t, J_inv, kernel.packed, kernel.scale)
            step = _kernels.shortest_time_constant(mass, drive, 1.0)
            for whole in (1, 3, 7):  # the mass on (or within rounding of) the threshold of a count
                at = whole * step
                assert _kernels.substeps_from_terms(M_t, J_inv, kernel.packed, kernel.scale, at, drive) == \
                    _exact_substeps(M_t, J_inv, kernel, at, drive)
                thresholds += 1
    assert (compared, thresholds) == (2000, 6000)
    kernel = Mechanism.paper().kernel_data()
    drive = drives[0].kernel_arguments()
    for broken in (HOME + np.array([0.0, 0.0, np.nan, 0.0, 0.0, 0.0]), HOME + np.array([0.0, 0.0, 0.0, 0.0, np.inf, 0.0])):
        M_t, _, _, J_inv, _, _, _ = twist_terms(broken, np.zeros(6), kernel.packed, kernel.exact, work)
        count = _kernels.substeps_from_terms(M_t, J_inv, kernel.packed, kernel.scale, 1e-3, drive)
        assert count == _exact_substeps(M_t, J_inv, kernel, 1e-3, drive) == drives[0].substeps(Mechanism.paper(), 1e-3)


def test_substeps_by_the_pose_keep_the_interval_fourth_order_accurate():
    """The count a sample takes by its pose (3 with a 10-kg payload) against 16 times as many substeps."""
    plant = load_scenario("gait-td-7y").plant()  # 10 kg on the platform
    act = Actuation(force_limit=300.0, current_loop_bandwidth=500.0, coulomb_friction=8.0, viscous_friction=30.0)
    x_dot = np.array([0.02, -0.05, 0.01, 0.3, -0.2, 0.4])  # m/s, rad/s: every slider moving
    hold = plant.inverse_dynamics(HOME, x_dot, np.zeros(6))
    drive = DriveState.start(act, hold)
    n = act.substeps(plant, 1e-3, HOME)
    auto = advance(plant, act, HOME, x_dot, drive, hold * 1.2, np.zeros(6), 1e-3, 0)
    fixed = advance(plant, act, HOME, x_dot, drive, hold * 1.2, np.zeros(6), 1e-3, n)
    fine = advance(plant, act, HOME, x_dot, drive, hold * 1.2, np.zeros(6), 1e-3, 16 * n)
    np.testing.assert_array_equal(auto[0], fixed[0])  # 0 asks for exactly the pose's count
    assert n < act.substeps(plant, 1e-3)
    # over one 1-ms sample: under 1 % of a 1-um encoder count (measured 0.5 nm) and 1 % of v_s (measured 0.24 um/s)
    assert np.abs(auto[0] - fine[0]).max() < 1e-8  # m, rad
    assert np.abs(auto[1] - fine[1]).max() < 1e-5  # m/s, rad/s
    assert np.abs(auto[0] - fine[0]).max() > 1e-13  # a real difference: 16 x the substeps is a second computation


def test_drives_refuse_a_substep_count_below_one():
    with pytest.raises(ParameterError, match=r"substeps must be an integer >= 1 .* got 0"):
        Drives(Mechanism.paper(), Actuation(), 1e-3, substeps=0)


def _python_advance(plant, act, x, x_dot, start, target, wrench, h, substeps):
    """An independent RK4 of the same interval from Mechanism's public methods."""

    def rates(elapsed, q, v):
        d_dot = plant.jacobian(q) @ v
        force = act.drive_force(act.lagged(start, target, elapsed), d_dot)[0]
        rail = act.friction(d_dot)
        return v, plant.forward_dynamics(q, v, force + rail, wrench), force * d_dot, -rail * d_dot

    dt, y = h / substeps, [x, x_dot, np.zeros(6), np.zeros(6)]
    for n in range(substeps):
        t0 = n * dt
        k1 = rates(t0, y[0], y[1])
        k2 = rates(t0 + dt / 2, y[0] + dt / 2 * k1[0], y[1] + dt / 2 * k1[1])
        k3 = rates(t0 + dt / 2, y[0] + dt / 2 * k2[0], y[1] + dt / 2 * k2[1])
        k4 = rates(t0 + dt, y[0] + dt * k3[0], y[1] + dt * k3[1])
        y = [y[j] + dt / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]) for j in range(4)]
    return y


def test_compiled_interval_agrees_with_an_independent_python_rk4():
    plant = Mechanism.paper()
    act = Actuation(force_limit=40.0, speed_limit=0.05, speed_limit_gain=800.0, current_loop_bandwidth=150.0,
                    coulomb_friction=[3.0, 4, 5, 6, 7, 8], viscous_friction=25.0, friction_velocity=2e-3)
    x = HOME + np.array([0.01, 0.02, -0.01, 0.05, -0.1, 0.08])
    x_dot = np.array([0.05, -0.08, 0.03, 0.4, -0.2, 0.3])
    drive = DriveState(np.array([10.0, 12, 14, 9, 11, 13]), np.zeros(6), np.zeros(6))
    command = np.array([60.0, -20, 15, 5, 30, -50])  # two beyond the 40 N peak force
    wrench = np.array([1.0, -2, 0.5, 0.1, 0, -0.1])
    x1, v1, after = advance(plant, act, x, x_dot, drive, command, wrench, 1e-3, 7)
    ref = _python_advance(plant, act, x, x_dot, drive.lag, act.saturate(command), wrench, 1e-3, 7)
    np.testing.assert_allclose(x1, ref[0], rtol=0, atol=1e-14)
    np.testing.assert_allclose(v1, ref[1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(after.work, ref[2], rtol=0, atol=1e-14)
    np.testing.assert_allclose(after.loss, ref[3], rtol=0, atol=1e-14)
    np.testing.assert_allclose(after.lag, act.saturate(command) + (drive.lag - act.saturate(command))
                               * math.exp(-1e-3 * 2 * math.pi * 150.0), rtol=1e-14)


def test_leaving_the_workspace_between_samples_names_the_pose():
    """0.5 mm inside the lateral reach limit (0.18208 m), moving out at 20 m/s: the first RK4 stage
    pose is beyond it."""
    plant = Mechanism.paper()
    x = HOME + np.array([0.1815, 0, 0, 0, 0, 0])
    drive = DriveState(_hold(), np.zeros(6), np.zeros(6))
    with pytest.raises((UnreachablePoseError, SingularConfigurationError), match=r"pose \[0\.18"):
        advance(plant, Actuation(coulomb_friction=1.0), x, np.array([20.0, 0, 0, 0, 0, 0]), drive, _hold(),
                np.zeros(6), 1e-3, 4)


# ---------------------------------------------------------------------- ideal cases
def _paper_run(duration, **kwargs):
    scenario = load_scenario("paper-case1").with_overrides(duration=duration)
    x0, x_dot0 = scenario.initial_state
    return simulate(
        scenario.plant(), scenario.controller(), scenario.trajectory(), duration,
        disturbance=scenario.disturbance(), x0=x0, x_dot0=x_dot0, **kwargs,
    ), scenario


def test_no_actuation_is_bitwise_the_plain_zero_order_hold_loop():
    result, scenario = _paper_run(0.1, actuation=None)
    plant, controller, trajectory = scenario.plant(), scenario.controller(), scenario.trajectory()
    wrench = scenario.disturbance()
    x, x_dot = scenario.initial_state
    state = controller.initial_state()
    xs, taus = [], []
    for k in range(101):
        t = k * 1e-3
        sample = trajectory.evaluate(t)
        out, state = controller.sample(t, state, x, x_dot, Reference(sample.x, sample.x_dot, sample.x_ddot), 1e-3)
        xs.append(x)
        taus.append(out.tau)
        if k < 100:
            x, x_dot = plant.integrate_held(x, x_dot, out.tau, wrench(t), 1e-3, rk4_substeps(1e-3))
    assert np.array_equal(result.x, np.array(xs))
    assert np.array_equal(result.tau, np.array(taus))
    assert set(result.signals) == set(SIGNALS)
    assert list(result.columns()) == ["time", *(f"{name}[{i}]" for name in SIGNALS for i in range(1, 7))]


def test_ideal_drives_agree_with_ideal_actuators():
    """Two integrators (compiled integrate_held, the drives' RK4 in Python) on the same physics."""
    ideal, _ = _paper_run(0.2)
    drives, _ = _paper_run(0.2, actuation=Actuation())
    np.testing.assert_allclose(drives.x, ideal.x, rtol=0, atol=1e-13)
    np.testing.assert_allclose(drives.tau, ideal.tau, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(drives.tau_applied, drives.tau)
    np.testing.assert_array_equal(drives.friction, 0.0)
    np.testing.assert_allclose(drives.dq, ideal.dq, rtol=0, atol=1e-8)
    assert list(drives.columns())[-36:] == [f"{n}[{i}]" for n in ACTUATION_SIGNALS for i in range(1, 7)]


# ---------------------------------------------------------------------- power balance
def _tracking_run(actuation, substeps, duration=0.3):
    plant = Mechanism.paper()
    trajectory = AffineSinusoidTrajectory(
        HOME, None, [Sinusoid(np.array([0.01, 0.02, 0.0, 0.05, 0.1, 0.05]), 2 * math.pi * 2.0, 0.3)]
    )
    result = simulate(plant, ComputedTorquePD(plant), trajectory, duration, actuation=actuation, substeps=substeps)
    assert result.stable, result.failure
    energy = _energy(plant, result)
    balance = result.actuator_work.sum(axis=1) - result.friction_loss.sum(axis=1) - (energy - energy[0])
    return result, float(np.abs(balance).max())


def test_power_balance_with_lag_and_friction_converges_at_fourth_order():
    """Work of the drive forces = change of kinetic + potential energy + friction dissipation."""
    act = Actuation(current_loop_bandwidth=300.0, coulomb_friction=5.0, viscous_friction=20.0, friction_velocity=5e-3)
    errors = []
    for n in (2, 4, 8):
        result, error = _tracking_run(act, n)
        errors.append(error)
    loss = result.friction_loss[-1].sum()
    assert loss > 0.01  # friction did dissipate something worth balancing (J)
    assert np.all(np.diff(result.friction_loss, axis=0) >= -1e-15)  # dissipation never negative
    assert errors[2] < 1e-6 * loss
    assert errors[0] / errors[1] > 10 and errors[1] / errors[2] > 10, errors


def test_power_balance_with_active_speed_limiter_converges():
    act = Actuation(speed_limit=0.03, speed_limit_gain=500.0, force_limit=40.0, coulomb_friction=2.0,
                    friction_velocity=5e-3)
    errors = []
    for n in (4, 8, 16):
        result, error = _tracking_run(act, n, duration=0.2)
        errors.append(error)
    assert result.speed_limited.any(axis=1).mean() > 0.1
    assert errors[2] < 1e-6 and errors[1] > errors[2] * 2 and errors[0] > errors[1] * 2, errors


# ---------------------------------------------------------------------- lag, friction, limits
def test_lag_step_response_has_the_current_loop_time_constant():
    hold, step, bandwidth = _hold(), np.array([3.0, -2.0, 1.0, 4.0, -3.0, 2.0]), 200.0
    t1 = 0.005
    result = _open_loop(Actuation(current_loop_bandwidth=bandwidth), lambda t: hold + step * (t >= t1 - 1e-12),
                        0.01, step=1e-4)
    after = result.time >= t1 - 1e-12
    np.testing.assert_array_equal(result.tau_applied[~after], np.broadcast_to(hold, (int((~after).sum()), 6)))
    remaining = (hold + step - result.tau_applied[after]) / step  # exp(-(t - t1) / T)
    t = result.time[after] - t1
    fitted = -np.polyfit(t, np.log(remaining[:, 0]), 1)[0]
    T = 1.0 / (2 * math.pi * bandwidth)
    assert 1.0 / fitted == pytest.approx(T, rel=1e-9)
    np.testing.assert_allclose(remaining, np.exp(-t / T)[:, None] * np.ones(6), rtol=1e-9)


@pytest.mark.parametrize("ratio", [0.0, 0.5, -0.7])
def test_forces_below_coulomb_hold_or_creep_as_designed(ratio):
    """Below the Coulomb force the platform stays (zero imbalance) or creeps at the speed where
    the regularised friction balances the imbalance: F_c tanh(v / v_s) + b v = dF."""
    f_c, b, v_s = 8.0, 20.0, 1e-3
    imbalance = ratio * f_c * np.array([1.0, -1.0, 0.5, -0.5, 1.0, -1.0])
    hold = _hold()
    result = _open_loop(Actuation(coulomb_friction=f_c, viscous_friction=b, friction_velocity=v_s),
                        lambda t: hold + imbalance, 0.05)
    assert result.stable, result.failure
    # steady creep: no acceleration, so friction takes the imbalance left at the final state
    # (the pose moved by some 30 um, which changes the holding forces by a few mN)
    plant = Mechanism.paper()
    left = hold + imbalance - plant.inverse_dynamics(result.x[-1], result.x_dot[-1], np.zeros(6))
    creep = np.array([brentq(lambda v, f=f: f_c * math.tanh(v / v_s) + b * v - f, -1.0, 1.0) for f in left])
    d_dot = result.d_dot[-1]
    if ratio == 0.0:
        assert np.abs(result.x_dot).max() < 1e-9
    else:
        np.testing.assert_allclose(d_dot, creep, rtol=1e-3)  # what is left: the slow approach
        assert np.abs(d_dot).max() < v_s * math.atanh(abs(ratio))
        np.testing.assert_allclose(result.friction[-1], -left, rtol=1e-3)


def test_forces_beyond_coulomb_break_away():
    f_c, hold = 8.0, _hold()
    result = _open_loop(Actuation(coulomb_friction=f_c), lambda t: hold + 1.5 * f_c, 0.05)
    speeds = result.d_dot[:, 0]
    assert speeds[-1] > 50 * 1e-3 and speeds[-1] > speeds[len(speeds) // 2] > 0


@pytest.mark.parametrize("push", [100.0, -100.0])
def test_speed_limit_is_never_exceeded_beyond_load_over_gain(push):
    """Pushing up (gravity resists) or down (gravity helps): the limiter holds the sliders at the
    limit; the excess is at most the load it fights over its gain, |hold| / K_v (here 6 mm/s)."""
    hold, limit, gain = _hold(), 0.2, 2000.0
    act = Actuation(speed_limit=limit, speed_limit_gain=gain)
    result = _open_loop(act, lambda t: hold + push, 0.12)
    assert result.stable, result.failure
    speed = np.abs(result.d_dot)
    assert speed.max() > 0.95 * limit  # the limit was reached ...
    assert speed.max() <= limit + 1.5 * np.abs(hold).max() / gain  # ... and held
    assert actuation_metrics(result, act)["speed_limited_fraction"] > 0.5
    # at the limit the regulator gives exactly the force the motion needs, K_v (+-v_max - d_dot)
    # = F_needed: the steady speed is +-v_max - F_needed / K_v (gravity resists up, helps down)
    needed = Mechanism.paper().inverse_dynamics(result.x[-1], result.x_dot[-1], np.zeros(6))
    np.testing.assert_allclose(result.d_dot[-1], math.copysign(limit, push) - needed / gain, rtol=1e-6)
    free = _open_loop(Actuation(), lambda t: hold + push, 0.12)
    assert np.abs(free.d_dot).max() > 5 * limit  # without the limiter it would run away


def test_end_stop_stops_the_run_with_the_reason():
    hold = _hold()
    d0 = Mechanism.paper().inverse_kinematics(HOME)
    act = Actuation(stroke_max=float(d0.max()) + 0.005)
    result = _open_loop(act, lambda t: hold + 20.0, 0.2)
    assert not result.stable
    assert "upper end stop" in result.failure and "slider" in result.failure
    assert result.time[-1] < 0.2
    assert np.all(result.d < act.stroke_max)
    with pytest.raises(EndStopError, match="lower end stop"):
        act2 = Actuation(stroke_min=float(d0.max()) + 0.001)
        act2.check_stroke(HOME, d0)


# ---------------------------------------------------------------------- closed loop, metrics
REALISTIC = """
[actuation]
force_limit = 300.0
speed_limit = 0.5
current_loop_bandwidth = 500.0
coulomb_friction = 8.0
viscous_friction = 30.0
stroke_min = -0.05
stroke_max = 2.0
"""


def _paper_text(duration: float) -> str:
    return (BUILTIN_DIR / "paper-case1.toml").read_text().replace("duration = 50.0", f"duration = {duration}")


def test_closed_loop_paper_case1_with_realistic_drives_is_stable():
    scenario = Scenario.from_text(_paper_text(2.0) + REALISTIC)
    result = scenario.run()
    assert result.stable, result.failure
    metrics = run_metrics(scenario, result)
    assert metrics["max_abs_position_error_m"] < 2e-3 and metrics["max_abs_angle_error_rad"] < 1e-3
    assert metrics["drive_saturated_fraction"] == 0.0 and metrics["speed_limited_fraction"] == 0.0
    assert metrics["friction_energy_J"] > 0.0 and metrics["friction_force_peak_N"] <= 8.0 + 30.0 * 0.5
    assert metrics["max_slider_speed_excess_m_s"] < 0.0
    assert metrics["slider_speed_limit_m_s"] == [0.5] * 6  # passed to the clinical metrics
    # the controller's estimate takes up the friction: dq includes the drives' effects
    assert np.abs(result.dq).max() > 0.1
    table = _metrics_table(metrics)  # what pus6 run prints
    assert "friction energy (J)" in table and "drives saturated (fraction)" in table


def test_metrics_of_known_signals():
    n = 4
    zeros = np.zeros((n, 6))
    tau = zeros.copy()
    tau[1, 2] = 120.0  # beyond the 100 N drive limit once
    speed_limited = zeros.copy()
    speed_limited[2:, 0] = 1.0
    friction = np.full((n, 6), -3.0)
    signals = {name: zeros for name in SIGNALS} | {
        "tau": tau, "tau_applied": np.clip(tau, -100, 100), "friction": friction, "d_dot": np.full((n, 6), 0.1),
        "speed_limited": speed_limited, "actuator_work": np.full((n, 6), 2.0), "friction_loss": np.full((n, 6), 0.5),
    }
    result = SimulationResult(np.arange(n) * 1e-3, signals, "sampled", 1e-3, "test")
    m = actuation_metrics(result, Actuation(force_limit=100.0, speed_limit=0.4))
    assert m["drive_saturated_fraction"] == 0.25 and m["drive_saturated_fraction_per_actuator"][2] == 0.25
    assert m["speed_limited_fraction"] == 0.5 and m["speed_limited_fraction_per_actuator"] == [0.5, 0, 0, 0, 0, 0]
    assert m["max_abs_applied_force_N"] == 100.0
    assert m["friction_force_rms_N"] == 3.0 and m["friction_force_peak_N"] == 3.0
    assert m["friction_energy_J"] == 3.0 and m["actuator_work_J"] == 12.0
    assert m["max_slider_speed_m_s"] == 0.1 and m["max_slider_speed_excess_m_s"] == pytest.approx(-0.3)
    assert m["drive_force_limit_N"] == [100.0] * 6
    assert actuation_metrics(result, None) == {}
    unlimited = actuation_metrics(result, Actuation())
    assert unlimited["speed_limit_m_s"] == [None] * 6 and unlimited["max_slider_speed_excess_m_s"] is None


def test_effective_force_limit_is_the_smaller_one():
    drives = Actuation(force_limit=[100.0, 200, 300, 400, 500, 600])
    np.testing.assert_array_equal(effective_force_limit(250.0, drives), [100, 200, 250, 250, 250, 250])
    np.testing.assert_array_equal(effective_force_limit(None, drives), drives.force_limit)
    np.testing.assert_array_equal(effective_force_limit(250.0, Actuation()), np.full(6, 250.0))
    assert effective_force_limit(None, Actuation()) is None and effective_force_limit(None, None) is None


# ---------------------------------------------------------------------- the [actuation] table
def test_scenario_table_reads_writes_back_and_runs():
    scenario = Scenario.from_text(_paper_text(0.01) + REALISTIC)
    act = scenario.actuation
    assert act.current_loop_bandwidth == 500.0 and act.stroke_max == 2.0
    np.testing.assert_array_equal(act.viscous_friction, 30.0)
    again = Scenario.from_text(scenario.to_toml())
    assert repr(again.actuation) == repr(act)
    assert load_scenario("paper-case1").actuation is None
    result = scenario.run()
    assert "tau_applied" in result.signals and result.stable


@pytest.mark.parametrize(
    "line, message",
    [
        ("frictions = 1.0", "key 'actuation.frictions': unknown key; expected one of: .*coulomb_friction"),
        ("coulomb_friction = -1.0", "key 'actuation.coulomb_friction': .*>= 0"),
        ("speed_limit = [0.5, 0.5]", "key 'actuation.speed_limit': expected an array of 6 numbers"),
        ("current_loop_bandwidth = 'fast'", "key 'actuation.current_loop_bandwidth'"),
        ("force_limit = 5.0", "key 'actuation.force_limit': actuator . must push .* more than its force limit 5 N"),
        ("stroke_max = 0.05", "key 'actuation': slider 1 reached its upper end stop 0.05 m"),
    ],
)
def test_scenario_table_errors_name_the_key(line, message):
    with pytest.raises(ScenarioError, match=message):
        Scenario.from_text(_paper_text(0.01) + "\n[actuation]\n" + line + "\n")


def test_scenario_actuation_needs_sampled_mode():
    text = _paper_text(0.01).replace('mode = "sampled"', 'mode = "continuous"') + "\n[actuation]\n"
    with pytest.raises(ScenarioError, match="key 'actuation'.*needs simulation mode 'sampled'"):
        Scenario.from_text(text)
