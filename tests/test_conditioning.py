"""Singular and near-singular poses are caught (issue 9, item 4): pus6.model.conditioning and its users."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from pus6 import Mechanism, MechanismParameters, ParameterError, SingularConfigurationError
from pus6.cli import main
from pus6.control import ComputedTorquePD
from pus6.errors import NearSingularWarning
from pus6.inputs.trajectories import AffineSinusoidTrajectory, paper_section51
from pus6.model.conditioning import (
    CONDITION_LIMIT,
    CONDITION_NEAR_SINGULAR,
    CONDITION_OK,
    CONDITION_SINGULAR,
    CONDITION_WARNING,
    characteristic_length,
    classify_condition,
)
from pus6.results.metrics import compute_metrics
from pus6.sim.section51 import inverse_dynamics_along, time_grid
from pus6.sim.simulation import simulate

Z = np.zeros(6)
MECH = Mechanism.paper()
HOME = MECH.params.home_pose
#: Section 5.1 trajectory (2) meets a singularity (link lines dependent) near t = 10.64 s.
TRAJECTORY_2 = paper_section51(2)


def _state(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x, x_dot, x_ddot = TRAJECTORY_2.evaluate(np.array([t]))
    return x[0], x_dot[0], x_ddot[0]


def test_classification_against_the_two_limits():
    assert CONDITION_OK < CONDITION_NEAR_SINGULAR < CONDITION_SINGULAR
    assert 1 < CONDITION_WARNING < CONDITION_LIMIT
    assert classify_condition(5.0, 100.0, 1000.0) == CONDITION_OK
    assert classify_condition(100.0, 100.0, 1000.0) == CONDITION_OK
    assert classify_condition(100.5, 100.0, 1000.0) == CONDITION_NEAR_SINGULAR
    assert classify_condition(1000.5, 100.0, 1000.0) == CONDITION_SINGULAR
    assert classify_condition(np.nan, 100.0, 1000.0) == CONDITION_SINGULAR
    assert classify_condition(np.inf, np.inf, np.inf) == CONDITION_OK


def test_condition_number_does_not_depend_on_the_unit_of_length():
    """The same mechanism in millimetres has the same kappa; cond(J_inv) changes several-fold."""
    p = MECH.params
    mm = p.replace(
        rail_points=1000 * p.rail_points,
        platform_joints=1000 * p.platform_joints,
        link_length=1000 * p.link_length,
        home_pose=np.r_[1000 * p.home_pose[:3], p.home_pose[3:]],
    )
    in_mm = Mechanism(mm)
    for pose in (HOME, HOME + [0.05, 0.02, -0.03, 0.2, -0.1, 0.3], _state(10.5)[0]):
        scaled = np.r_[1000 * pose[:3], pose[3:]]
        assert in_mm.conditioning(scaled).condition == pytest.approx(MECH.conditioning(pose).condition, rel=1e-9)
        assert in_mm.condition_number(scaled) > 2 * MECH.condition_number(pose)
    assert characteristic_length(p) == pytest.approx(0.08, rel=1e-3)


@pytest.mark.parametrize("pose", [HOME, HOME + [0.1, 0, 0.05, 0, 0.2, 0.1], _state(10.4)[0], _state(10.62)[0]])
def test_actuator_forces_for_a_wrench_are_bounded_by_kappa(pose):
    """Statics: tau = -J_inv^-T w, so |tau| <= kappa |[f; n / L]| (docs/conventions.md)."""
    weightless = Mechanism(
        MECH.params.replace(gravity=np.zeros(3)), condition_warning=np.inf, condition_limit=np.inf
    )
    kappa = weightless.conditioning(pose).condition
    length = characteristic_length(MECH.params)
    rng = np.random.default_rng(3)
    ratios = []
    for wrench in rng.normal(size=(200, 6)):
        tau = weightless.inverse_dynamics(pose, Z, Z, wrench)
        ratios.append(np.linalg.norm(tau) / np.linalg.norm(np.r_[wrench[:3], wrench[3:] / length]))
    assert max(ratios) <= kappa
    assert max(ratios) > 0.1 * kappa  # the bound is not vacuous


def test_dynamics_and_jacobian_raise_beyond_the_limit_naming_pose_condition_limit_and_leg():
    x, x_dot, x_ddot = _state(10.64)
    report = MECH.conditioning(x)
    assert report.condition > 100 * CONDITION_LIMIT and report.status == CONDITION_SINGULAR
    for call in (
        lambda: MECH.inverse_dynamics(x, x_dot, x_ddot),
        lambda: MECH.forward_dynamics(x, x_dot, Z),
        lambda: MECH.jacobian(x),
        lambda: MECH.inverse_dynamics_batch(np.array([HOME, x]), np.zeros((2, 6)), np.zeros((2, 6))),
    ):
        with pytest.raises(SingularConfigurationError) as info:
            call()
        message = str(info.value)
        assert info.value.reason == "condition" and info.value.condition == pytest.approx(report.condition)
        assert "0.42" in message and "1.064" in message  # the pose
        assert re.search(r"kappa = 1\.\d+e\+05", message) and "limit 1000" in message
        assert f"leg {report.weakest_leg} has the smallest |e.s|" in message
    # The limit is what stops a 1.6e5 N answer for a 1.7 kg platform without payload.
    unlimited = Mechanism(condition_warning=np.inf, condition_limit=np.inf)
    assert np.abs(unlimited.inverse_dynamics(x, x_dot, x_ddot)).max() > 1e5


def test_a_warning_between_the_thresholds_and_none_on_the_papers_ten_seconds():
    x, x_dot, x_ddot = _state(10.5)
    assert CONDITION_WARNING < MECH.conditioning(x).condition < CONDITION_LIMIT
    with pytest.warns(NearSingularWarning, match="beyond the warning threshold 100"):
        MECH.inverse_dynamics(x, x_dot, x_ddot)
    with warnings.catch_warnings():
        warnings.simplefilter("error", NearSingularWarning)
        result = inverse_dynamics_along(MECH, TRAJECTORY_2, time_grid(10.0, 0.01))
    assert result.condition.max() < CONDITION_WARNING and not result.near_singular.any()
    assert np.isfinite(result.tau).all()


def test_limits_are_overridable_and_checked():
    x = _state(10.5)[0]
    strict = Mechanism(condition_warning=20.0, condition_limit=50.0)
    assert (strict.condition_warning, strict.condition_limit) == (20.0, 50.0)
    with pytest.raises(SingularConfigurationError, match="limit 50"):
        strict.forward_dynamics(x, Z, Z)
    assert strict.with_model_error(0.05).condition_limit == 50.0 and strict.nominal().condition_warning == 20.0
    with pytest.raises(ParameterError, match="condition_warning <= condition_limit"):
        Mechanism(condition_warning=2000.0, condition_limit=1000.0)
    assert MechanismParameters.paper() is not None  # defaults unchanged by the override


def _towards_singularity() -> AffineSinusoidTrajectory:
    """Trajectory (2) from t = 10.3 s on: beyond the limit after about 0.32 s."""
    rate = np.array([0, 0, 0, 0, 0.1, 0.1])
    return AffineSinusoidTrajectory(HOME + 10.3 * rate, rate, name="towards the singularity")


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_simulation_stops_beyond_the_limit_and_metrics_record_it(mode):
    plant = MECH
    controller = ComputedTorquePD(MECH.nominal())
    with pytest.warns(NearSingularWarning, match=r"sample\(s\) beyond the warning threshold"):
        result = simulate(plant, controller, _towards_singularity(), 0.6, mode=mode, step=0.002)
    assert not result.stable
    assert "condition number" in result.failure and "beyond the limit 1000" in result.failure
    assert result.time[-1] < 0.4
    metrics = compute_metrics(result)
    assert metrics["stable"] is False
    assert metrics["max_condition"] > CONDITION_LIMIT
    assert 0.0 < metrics["near_singular_fraction"] < 1.0
    assert metrics["max_abs_force_N"] < 2000.0  # stopped before the forces run away


def test_simulation_far_from_singularities_records_the_condition_without_warning():
    rate = np.array([0, 0, 0, 0, 0.1, 0.1])
    trajectory = AffineSinusoidTrajectory(HOME, rate, name="start of (2)")
    with warnings.catch_warnings():
        warnings.simplefilter("error", NearSingularWarning)
        result = simulate(MECH, ComputedTorquePD(MECH.nominal()), trajectory, 0.2, step=0.01)
    metrics = compute_metrics(result)
    assert result.stable and metrics["near_singular_fraction"] == 0.0
    assert metrics["max_condition"] == pytest.approx(MECH.conditioning(result.x[-1]).condition, rel=1e-6)


def test_inverse_dynamics_command_reports_the_samples_beyond_the_limits(tmp_path, capsys):
    status = main(["inverse-dynamics", "--duration", "10.7", "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert status == 1
    for n in (1, 2):
        line = next(line for line in out.splitlines() if line.startswith(f"trajectory ({n}): worst condition"))
        assert "near-singular (kappa > 100)" in line and "SINGULAR (kappa > 1000)" in line
        assert "forces not computed" in line
    assert "trajectory (3)" not in out.split("mirror symmetry")[-1]
    table = np.genfromtxt(tmp_path / "out" / "trajectory-2.csv", delimiter=",", names=True)
    beyond = table["condition"] > CONDITION_LIMIT
    assert beyond.any() and np.isnan(table["tau1"][beyond]).all() and np.isfinite(table["tau1"][~beyond]).all()


def _poses_towards_singularity(n: int) -> np.ndarray:
    """Poses of trajectory (2) from 9 s to its singularity near 10.64 s (kappa from ~10 to beyond 1e4),
    each jittered a little: a continuum through both thresholds."""
    rng = np.random.default_rng(11)
    times = np.sort(rng.uniform(9.0, 10.7, n))
    x = TRAJECTORY_2.evaluate(times)[0]
    return x + rng.normal(0.0, 1e-4, x.shape)


def test_condition_bound_brackets_kappa_on_poses_up_to_singular():
    """kappa <= ||J~||_F ||J~^-1||_F <= 6 kappa (norm inequalities), on 2,000 poses through the thresholds."""
    from pus6.model import kinematics
    from pus6.model.conditioning import condition_bound, homogenised_condition

    packed, length = kinematics.pack_parameters(MECH.params), characteristic_length(MECH.params)
    poses = _poses_towards_singularity(2000)
    kappa, bound = [], []
    for x in poses:
        radicand, _, _ = kinematics.configuration_measures(x, packed)
        if np.all(radicand >= 0):
            J_inv = kinematics.twist_jacobian(x, packed)
            kappa.append(homogenised_condition(J_inv, length))
            bound.append(condition_bound(J_inv, length))
    kappa, bound = np.array(kappa), np.array(bound)
    assert kappa.min() < 50 and kappa.max() > 1e4, "the poses must span both thresholds"
    assert np.all(bound >= kappa * (1 - 1e-12)) and np.all(bound <= 6 * kappa * (1 + 1e-12))


def test_condition_bound_on_matrices_of_any_condition():
    """The bound on random 6x6 matrices U diag(s) V^T with kappa from 1 to 1e10: between kappa and 6 kappa up
    to the Gram matrix's rounding (relative kappa^2 1e-16) while kappa <= 1e6, a million times every threshold;
    beyond, NaN or still far above every threshold (then kappa itself decides, condition_within); NaN when
    singular. The elimination's inverse (the slider-space mass's) against LAPACK's."""
    from pus6.model.conditioning import CONDITION_LIMIT, condition_bound
    from pus6.model.small_linalg import inverse

    rng = np.random.default_rng(5)
    for target in np.logspace(0, 10, 400):
        U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
        V, _ = np.linalg.qr(rng.normal(size=(6, 6)))
        s = np.exp(rng.uniform(0, np.log(target), 6))
        s[:2] = [1.0, target]
        A = U @ np.diag(s) @ V.T
        kappa, bound = np.linalg.cond(A), condition_bound(A, 1.0)
        if kappa <= 1e6:
            tol = 1e-12 + 1e-15 * kappa**2
            assert kappa * (1 - tol) <= bound <= 6 * kappa * (1 + tol), (target, kappa, bound)
        else:
            assert np.isnan(bound) or bound > 100 * CONDITION_LIMIT, (target, kappa, bound)
        if target <= 1e6:  # the elimination's inverse, against LAPACK's, to a few ulps times kappa
            np.testing.assert_allclose(inverse(A), np.linalg.inv(A), rtol=0, atol=1e-13 * kappa * np.abs(np.linalg.inv(A)).max())
    assert np.isnan(condition_bound(np.ones((6, 6)), 1.0))


def test_condition_within_decides_as_kappa_itself():
    """condition_within (bound first, kappa only when needed) gives kappa's own answer at both thresholds,
    on 3,000 poses up to singular and exactly at thresholds set to the poses' kappa."""
    from pus6.model import kinematics
    from pus6.model.conditioning import condition_bound, condition_within, homogenised_condition

    packed, length = kinematics.pack_parameters(MECH.params), characteristic_length(MECH.params)
    rng = np.random.default_rng(3)
    spread = [0.05, 0.04, 0.05, 0.3, 0.3, 0.3]
    poses = np.vstack([_poses_towards_singularity(2000), HOME + rng.uniform(-1, 1, (1000, 6)) * spread])
    skipped = 0
    for x in poses:
        radicand, _, _ = kinematics.configuration_measures(x, packed)
        if not np.all(radicand >= 0):
            continue
        J_inv = kinematics.twist_jacobian(x, packed)
        kappa = homogenised_condition(J_inv, length)
        for threshold in (CONDITION_WARNING, CONDITION_LIMIT, kappa, np.nextafter(kappa, 0.0)):
            assert condition_within(J_inv, length, threshold) == (kappa <= threshold), (x, kappa, threshold)
        skipped += condition_bound(J_inv, length) <= 0.5 * CONDITION_LIMIT
    assert skipped > 1000, "the bound must spare the singular values at most poses"
    singular = np.ones((6, 6))
    assert not condition_within(singular, 1.0, CONDITION_LIMIT)
