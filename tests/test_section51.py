"""Tests of pus6.sim.section51: inverse dynamics along trajectories and the paper's mirror symmetry."""

from __future__ import annotations

import numpy as np
import pytest

from pus6 import Mechanism, UnreachablePoseError
from pus6.errors import InputError
from pus6.inputs.trajectories import AffineSinusoidTrajectory, CsvTrajectory, Sinusoid
from pus6.sim.section51 import (
    MIRROR_MOTOR_PERMUTATION,
    MIRROR_PAIRS,
    inverse_dynamics_along,
    mirror_symmetry_error,
    paper_inverse_dynamics,
    time_grid,
)
from pus6.tables import indexed_names

#: Mirror in the plane x = 0 acting on a pose: px, beta and gamma change sign.
MIRROR_SIGNS = np.array([-1.0, 1.0, 1.0, 1.0, -1.0, -1.0])


@pytest.fixture(scope="module", params=["exact", "paper"])
def mechanism(request) -> Mechanism:
    return Mechanism.paper(euler_rates=request.param)


@pytest.fixture(scope="module")
def paper_results(mechanism):
    return paper_inverse_dynamics(mechanism, time_grid(10.0, 0.01))


def test_time_grid_covers_the_paper_interval():
    times = time_grid(10.0, 0.01)
    assert times.size == 1001
    assert times[0] == 0.0 and times[-1] == 10.0
    np.testing.assert_allclose(np.diff(times), 0.01, rtol=1e-12)
    np.testing.assert_array_equal(time_grid(1.0, 0.3, start=2.0), 2.0 + 0.3 * np.arange(4))
    with pytest.raises(InputError, match="dt"):
        time_grid(1.0, 0.0)


@pytest.mark.parametrize("pair", MIRROR_PAIRS, ids=lambda p: f"{p[0]}-{p[1]}")
def test_mirror_trajectories_have_swapped_motor_forces(paper_results, pair):
    """Section 5.1: tau of (1) is tau of (2) with motors 1<->2, 3<->6, 4<->5 swapped; same for (3)/(4)."""
    a, b = pair
    assert paper_results[a].time[-1] == 10.0
    assert mirror_symmetry_error(paper_results[a], paper_results[b]) < 1e-9
    # The symmetry is not trivial: the forces do change along the motions, by several N.
    assert np.ptp(paper_results[a].tau, axis=0).max() > 5.0


def test_mirror_permutation_is_the_papers_pairing():
    pairs = {frozenset((j + 1, int(k) + 1)) for j, k in enumerate(MIRROR_MOTOR_PERMUTATION)}
    assert pairs == {frozenset((1, 2)), frozenset((3, 6)), frozenset((4, 5))}


def test_mirror_symmetry_holds_for_a_general_motion(mechanism):
    """Beyond the paper: any motion and its mirror image in x = 0 give swapped forces."""
    motion = AffineSinusoidTrajectory(
        offset=[0.01, 0.43, -0.01, 0.03, 0.02, -0.04],
        rate=[0.004, 0.01, 0.003, -0.01, 0.02, 0.03],
        sinusoids=[Sinusoid([0.01, 0.02, 0.015, 0.05, -0.04, 0.06], omega=2.0, phase=0.3)],
        name="general",
    )
    mirror = AffineSinusoidTrajectory(
        MIRROR_SIGNS * motion.offset,
        MIRROR_SIGNS * motion.rate,
        [Sinusoid(MIRROR_SIGNS * s.amplitude, s.omega, s.phase) for s in motion.sinusoids],
        name="mirror",
    )
    times = time_grid(3.0, 0.05)
    error = mirror_symmetry_error(
        inverse_dynamics_along(mechanism, motion, times), inverse_dynamics_along(mechanism, mirror, times)
    )
    assert error < 1e-9


def test_standing_still_the_motors_carry_the_total_weight(mechanism):
    """With no motion, the rails take no vertical load: sum(tau) = total mass * g."""
    still = AffineSinusoidTrajectory(offset=[0.02, 0.45, -0.01, 0.05, -0.1, 0.2], name="still")
    result = inverse_dynamics_along(mechanism, still, [0.0, 1.0])
    weight = mechanism.params.total_mass * -mechanism.params.gravity[1]
    np.testing.assert_allclose(result.tau.sum(axis=1), weight, rtol=1e-12)


def test_result_holds_poses_and_slider_positions(mechanism, paper_results):
    result = paper_results[3]
    assert result.name == "(3)"
    assert result.label == "(3) x = [-0.008t, 0.42, 0.008t, 0, 0, 0]"
    np.testing.assert_allclose(result.d[500], mechanism.inverse_kinematics(result.x[500]), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(result.max_abs_tau, np.abs(result.tau).max(axis=0))


def test_result_csv_has_named_columns_and_reads_back_as_a_trajectory(paper_results, tmp_path):
    result = paper_results[1]
    path = result.to_csv(tmp_path / "trajectory-1.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header == ["time", *indexed_names("x"), *indexed_names("d"), "condition", *indexed_names("tau")]
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table, np.column_stack([result.time, result.x, result.d, result.condition, result.tau]))
    np.testing.assert_array_equal(CsvTrajectory.from_file(path).evaluate(result.time[:-1]).x, result.x[:-1])


def test_leaving_the_workspace_names_the_trajectory_and_time(mechanism):
    runaway = AffineSinusoidTrajectory(offset=[0, 0.42, 0, 0, 0, 0], rate=[0.1, 0, 0, 0, 0, 0], name="runaway")
    with pytest.raises(UnreachablePoseError, match=r"trajectory runaway at t = 1\.\d+ s: pose .* unreachable"):
        inverse_dynamics_along(mechanism, runaway, time_grid(3.0, 0.01))


def test_symmetry_error_needs_common_times(mechanism, paper_results):
    shorter = paper_inverse_dynamics(mechanism, time_grid(1.0, 0.01))
    with pytest.raises(InputError, match="same times"):
        mirror_symmetry_error(paper_results[1], shorter[2])
