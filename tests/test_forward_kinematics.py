"""Forward kinematics converges wherever the mechanism can be (issue 9, item 5).

IK -> FK must round-trip to 1e-9 for every reachable, non-singular pose in the assembly mode of
the home pose. A pose counts as in that mode here when the straight segment in *pose* space from
home to it stays reachable and keeps the sign of det J (checked at 32 points): a criterion that
does not use the slider-space continuation under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from pus6 import ConvergenceError, Mechanism
from pus6.model import forward_kinematics as fk
from pus6.model import kinematics as kin
from pus6.model.conditioning import CONDITION_LIMIT

#: Stroke limits of the test mechanism (m): they cut off part of the rail travel.
STROKE = (-0.05, 0.5)
MECH = Mechanism(Mechanism.paper().params.replace(stroke_min=STROKE[0], stroke_max=STROKE[1]))
PACKED = MECH.kernel_data().packed
HOME = MECH.params.home_pose
SEGMENT_POINTS = 32


def _sample(n: int, angle: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random poses over a box that contains the reachable set (translations) and angles to
    +-``angle``; kept: reachable, inside the strokes, kappa within the limit. Returns poses and sliders."""
    rng = np.random.default_rng(seed)
    xs = np.empty((n, 6))
    xs[:, :3] = rng.uniform(-0.2, 0.2, (n, 3)) + HOME[:3]
    xs[:, 1] = rng.uniform(0.2, 0.7, n)
    xs[:, 3:] = rng.uniform(-angle, angle, (n, 3))
    d = kin.slider_positions_batch(xs, PACKED)
    keep = np.isfinite(d).all(axis=1) & (d >= STROKE[0]).all(axis=1) & (d <= STROKE[1]).all(axis=1)
    xs, d = xs[keep], d[keep]
    regular = MECH.conditioning_batch(xs) <= CONDITION_LIMIT
    return xs[regular], d[regular]


def _in_home_mode(xs: np.ndarray) -> np.ndarray:
    """Whether the pose segment from home to each pose stays reachable without a sign change of det J."""
    lam = np.arange(1, SEGMENT_POINTS + 1) / SEGMENT_POINTS
    path = (HOME + lam[None, :, None] * (xs - HOME)[:, None, :]).reshape(-1, 6)
    reachable = np.isfinite(kin.slider_positions_batch(path, PACKED)).all(axis=1)
    sign = np.sign(np.linalg.det(kin.jacobian_batch(path, PACKED, True)))
    home_sign = np.sign(np.linalg.det(MECH.jacobian(HOME)))
    return (reachable & (sign == home_sign)).reshape(xs.shape[0], SEGMENT_POINTS).all(axis=1)


def _round_trip(xs: np.ndarray, d: np.ndarray):
    x_back, status, reached = fk.continuation_batch(d, HOME, PACKED, 1e-12, 50)
    error = np.abs(x_back - xs).max(axis=1)
    return x_back, status, reached, error


@pytest.mark.parametrize("px", [0.15, 0.16, 0.17, 0.18, 0.182, 0.18207])
def test_lateral_offsets_to_the_reach_limit_round_trip(px):
    """Failed with "residual nan" from 0.15 m on (the first Newton step left the workspace);
    the reach limit is 0.18208 m, kappa = 207 at 0.18207 m."""
    x = np.array([px, 0.42, 0, 0, 0, 0])
    result = Mechanism.paper().forward_kinematics(Mechanism.paper().inverse_kinematics(x), full_output=True)
    np.testing.assert_allclose(result.x, x, rtol=0, atol=1e-9)
    assert result.residual <= 1e-12


def test_ten_thousand_random_poses_round_trip_in_the_home_assembly_mode():
    """Translations over the whole reachable set, rail travel to the strokes, angles to +-0.6 rad
    (wider than pelvis motion in gait, +-0.35 rad of the issue): every certified pose round-trips."""
    xs, d = _sample(60000, 0.6, seed=11)
    certified = _in_home_mode(xs)
    assert certified.sum() >= 10000
    x_back, status, reached, error = _round_trip(xs[certified], d[certified])
    failed = np.flatnonzero((status != fk.FK_OK) | (error > 1e-9))
    report = "\n".join(
        f"{xs[certified][k].round(6).tolist()}: {fk.FK_REASONS[int(status[k])]}, {100 * reached[k]:.3g} % of the "
        f"path, pose error {error[k]:.3g}" for k in failed[:20]
    )
    assert failed.size == 0, f"{failed.size} of {certified.sum()} poses do not round-trip:\n{report}"
    # The Mechanism method uses the same kernel.
    for k in range(0, 400, 40):
        np.testing.assert_allclose(MECH.forward_kinematics(d[certified][k]), xs[certified][k], rtol=0, atol=1e-9)


def test_large_rotations_report_every_failure_with_a_reason():
    """Angles to +-1.2 rad: the straight slider path can meet a singularity of the home branch.
    Every answer FK gives has the requested slider positions; failures carry a reason; and more
    than 99 % of the certified poses round-trip (measured 99.5-99.8 %)."""
    xs, d = _sample(60000, 1.2, seed=12)
    certified = _in_home_mode(xs)
    x_back, status, reached, error = _round_trip(xs[certified], d[certified])
    ok = status == fk.FK_OK
    residual = np.abs(kin.slider_positions_batch(x_back[ok], PACKED) - d[certified][ok]).max(axis=1)
    assert residual.max() <= 1e-12
    assert set(np.unique(status[~ok])) <= {fk.FK_LEFT_WORKSPACE, fk.FK_SINGULAR_PATH}
    assert np.all(reached[~ok] < 1.0)
    assert ((error <= 1e-9) & ok).mean() > 0.99


def test_guess_is_used_first_and_a_failing_newton_falls_back_to_continuation():
    x = HOME + [0.17, 0.0, 0.0, 0.0, 0.0, 0.0]
    d = MECH.inverse_kinematics(x)
    near = MECH.forward_kinematics(d, guess=x + 1e-3, full_output=True)
    assert near.path_steps == 0 and np.abs(near.x - x).max() < 1e-9
    assert not kin.forward_kinematics_newton(d, HOME.copy(), PACKED, 1e-12, 50)[2] <= 1e-12  # plain Newton fails
    far = MECH.forward_kinematics(d, guess=HOME, full_output=True)
    assert far.path_steps > 0 and np.abs(far.x - x).max() < 1e-9


def test_slider_positions_no_pose_produces_give_the_reason():
    with pytest.raises(ConvergenceError, match=r"slider path (leaves the workspace|meets a singularity).*% of the path"):
        MECH.forward_kinematics(np.array([0.0, 0.0, 0.0, 0.3, 0.3, 0.3]))
