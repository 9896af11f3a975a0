"""Closed-loop simulation of the paper's case 1 (pus6.scenario, pus6.sim.simulation): stability
over a short window, convergence of both integrators, the sampled loop tending to the
continuous one as h -> 0, and how a diverging run is reported.

Windows are 0.5 s so that the file stays fast (about 10 s); the 50-s runs are the control
study's (``./run study``).

Convergence orders are measured, not assumed: for a step halved repeatedly, the observed
order is ``log2(d_k / d_(k+1))`` of successive differences (or errors). The smooth
computed-torque law shows the 4th order of RK4. The ADE-NFTSM laws do not: their non-smooth
powers (``|e2|^(phi2-1)`` with ``phi2 = 1.001`` and ``sig^(2-phi2)(e2)``, whose derivatives
blow up at every zero crossing of ``e2``) cap the order of any fixed-step method near 1, at a
level of 1e-9 m; for them the test asserts convergence of at least order 1/2.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from pus6.control import AdeNftsm, design_gains
from pus6.model.dynamics import MAX_RK4_STEP, rk4_substeps
from pus6.results.metrics import compute_metrics
from pus6.scenario import Scenario, load_scenario
from pus6.sim.simulation import SimulationResult, simulate

#: Simulated time of every run here (s).
WINDOW = 0.5


@pytest.fixture(scope="module")
def case1() -> Scenario:
    return load_scenario("paper-case1")


def run(scenario: Scenario, controller, *, mode: str, step: float, **options) -> SimulationResult:
    """``scenario`` (plant, trajectory, disturbance, initial state) over :data:`WINDOW` with a
    given controller object and simulator options."""
    x0, x_dot0 = scenario.initial_state
    return simulate(
        scenario.plant(),
        controller,
        scenario.trajectory(),
        WINDOW,
        disturbance=scenario.disturbance(),
        x0=x0,
        x_dot0=x_dot0,
        mode=mode,
        step=step,
        **options,
    )


def orders(sizes) -> np.ndarray:
    """Observed convergence orders ``log2(d_k / d_(k+1))`` for steps halved from one to the next."""
    d = np.asarray(sizes, dtype=float)
    return np.log2(d[:-1] / d[1:])


def max_difference(a: SimulationResult, b: SimulationResult, every: int = 1) -> float:
    """Largest difference of the pose (m, rad) of two runs at common times; ``a`` is
    recorded ``every`` times as often as ``b``."""
    np.testing.assert_allclose(a.time[::every], b.time, rtol=0, atol=1e-12)
    return float(np.abs(a.signals["x"][::every] - b.signals["x"]).max())


def test_continuous_rk4_converges_at_fourth_order_for_a_smooth_law(case1):
    controller = case1.controller("computed-torque")
    runs = [
        run(case1, controller, mode="continuous", step=2e-3, integrator="rk4", integration_step=dt)
        for dt in (1e-3, 5e-4, 2.5e-4)
    ]
    assert all(r.stable and r.time[-1] == pytest.approx(WINDOW) for r in runs)
    differences = [max_difference(runs[0], runs[1]), max_difference(runs[1], runs[2])]
    assert differences[1] < differences[0]
    assert orders(differences)[0] == pytest.approx(4.0, abs=0.3)


@pytest.mark.parametrize("kind", ["ade-nftsm", "digital-ade-nftsm"])
def test_continuous_ade_nftsm_loop_is_stable_and_rk4_converges(case1, kind):
    """The paper's gains and the h -> 0 limit of the 1-ms digital design (the scenario's
    default controller in continuous mode)."""
    controller = case1.controller(kind)
    reference = run(case1, controller, mode="continuous", step=2e-3, rtol=1e-11, atol=1e-13)
    assert reference.stable and reference.controller == repr(controller)
    error = reference.signals["x"] - reference.signals["x_d"]
    # Both track to a fraction of a millimetre / milliradian from the start (SPEC.md §6).
    assert np.abs(error[:, :3]).max() < 2e-4 and np.abs(error[:, 3:]).max() < 2e-4
    errors = [
        max_difference(
            run(case1, controller, mode="continuous", step=2e-3, integrator="rk4", integration_step=dt), reference
        )
        for dt in (2e-3, 1e-3, 5e-4)
    ]
    assert np.all(orders(errors) > 0.5), errors
    assert errors[-1] < 2e-9
    assert orders(errors)[-1] < 2, errors  # RK4's fourth order is lost at that level (docs/control.md §8)


def test_sampled_mode_approaches_continuous_mode_as_h_decreases(case1):
    """The plain zero-order hold of a continuous law (well-damped gains, fixed while h
    changes) differs from the continuous loop by O(h)."""
    controller = AdeNftsm(case1.model(), design_gains(1e-3))
    continuous = run(case1, controller, mode="continuous", step=4e-3)
    steps = (4e-3, 2e-3, 1e-3)  # halving h halves the difference: two ratios (a 0.5-ms run would cost as much again)
    errors = []
    for h in steps:
        sampled = run(case1, controller, mode="sampled", step=h)
        assert sampled.stable
        errors.append(max_difference(sampled, continuous, every=round(4e-3 / h)))
    assert np.all(np.diff(errors) < 0), errors
    np.testing.assert_allclose(orders(errors), 1.0, atol=0.25)


@pytest.mark.parametrize("which", ["computed-torque", "ade-nftsm, 10-ms digital gains"])
def test_sampled_plant_integration_converges_with_substeps(case1, which):
    """Between samples the plant is integrated by RK4 under held forces: 4th order in the
    substep length, with the controller in the loop."""
    controller = (
        case1.controller("computed-torque")
        if which == "computed-torque"
        else AdeNftsm(case1.model(), design_gains(1e-2))
    )
    runs = [run(case1, controller, mode="sampled", step=1e-2, substeps=n) for n in (1, 2, 4, 8)]
    assert all(r.stable for r in runs)
    differences = [max_difference(a, b) for a, b in itertools.pairwise(runs)]
    np.testing.assert_allclose(orders(differences), 4.0, atol=0.3)


def test_the_default_rk4_step_is_converged(case1):
    """The default plant step (one RK4 step per 1-ms sample): open loop over 0.3 s under
    unbalanced forces (a 0.2 m / rad excursion), the error against 64 steps per sample is below
    1e-10 and falls 16-fold per halving (fourth order); in closed loop 1 and 4 steps per sample
    differ by less than 1e-8 m, the size of the loop's round-off amplification."""
    assert MAX_RK4_STEP == 1e-3 and rk4_substeps(1e-3) == 1 and rk4_substeps(1e-2) == 10
    assert rk4_substeps(1e-3, 2.5e-4) == 4 and rk4_substeps(1.0000000001e-3) == 1
    plant = case1.plant()
    x0, _ = case1.initial_state
    tau = plant.inverse_dynamics(x0, np.zeros(6), np.zeros(6)) + np.array([1.0, -0.5, 0.5, 0.2, -0.4, 0.6])

    def open_loop(substeps: int) -> np.ndarray:
        x, v = np.array(x0, dtype=float), np.array([0.01, -0.005, 0.0, 0.05, 0.02, -0.05])
        for _ in range(300):
            x, v = plant.integrate_held(x, v, tau, np.zeros(6), 1e-3, substeps)
        return x

    reference = open_loop(64)
    errors = [np.abs(open_loop(n) - reference).max() for n in (1, 2, 4)]
    assert np.abs(reference - x0).max() > 0.1 and errors[0] < 1e-10
    np.testing.assert_allclose(orders(errors), 4.0, atol=0.3)
    default = run(case1, case1.controller(), mode="sampled", step=1e-3)
    fine = run(case1, case1.controller(), mode="sampled", step=1e-3, substeps=4)
    assert default.stable and fine.stable
    assert 0.0 < max_difference(default, fine) < 1e-8


def test_a_diverging_run_is_reported_unstable_with_its_reason(case1):
    """The paper's gains under a plain 10-ms hold diverge within a fraction of a second
    (docs/sampling.md): reported, not raised, and the samples up to then are kept."""
    result = case1.run(controller="ade-nftsm", step=1e-2, duration=2.0)
    assert not result.stable
    assert "exceeded the divergence limit 0.1" in result.failure and "at t = " in result.failure
    assert 0.1 < result.time[-1] < 1.0
    assert all(np.isfinite(values).all() for values in result.signals.values())
    metrics = compute_metrics(result)
    assert metrics["stable"] is False and metrics["failure"] == result.failure
    assert metrics["duration_s"] == pytest.approx(result.time[-1])
    # the same gains are stable in continuous time over that window
    assert case1.run(controller="ade-nftsm", mode="continuous", duration=0.5).stable
