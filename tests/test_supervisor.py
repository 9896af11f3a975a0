"""The safety supervisor (pus6.safety): each limit trips it with the right reason and time, the
pose stays in the workspace all the way to rest, it holds there, and untripped it is transparent."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pus6 import Mechanism
from pus6.control import DigitalAdeNftsm, Reference
from pus6.errors import InputError, ParameterError, ScenarioError
from pus6.inputs.disturbances import StepDisturbance
from pus6.inputs.trajectories import AffineSinusoidTrajectory, Sinusoid
from pus6.model import kinematics
from pus6.model.conditioning import BOUND_MARGIN, condition_bound, pose_condition
from pus6.safety import Supervised, SupervisorLimits
from pus6.safety import kernels as sk
from pus6.safety.supervisor import kernel_limits, supervise_sample
from pus6.scenario import Scenario
from pus6.sim.simulation import simulate

H = 1e-3
HOME = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])
INF6 = np.full(6, np.inf)


@pytest.fixture(scope="module")
def mechanism() -> Mechanism:
    return Mechanism.paper()


def _run(mechanism, trajectory, duration, limits=None, estop=None, controller=None, **kwargs):
    inner = controller or DigitalAdeNftsm(mechanism, period=H)
    sup = Supervised(inner, limits or SupervisorLimits.for_mechanism(mechanism), estop=estop)
    return simulate(mechanism, sup, trajectory, duration, step=H, **kwargs), sup


def _line(rate, offset=HOME) -> AffineSinusoidTrajectory:
    """Constant-rate motion from ``offset`` (m, rad; rate m/s, rad/s)."""
    return AffineSinusoidTrajectory(offset, rate, [])


def _box(axis: int, high: float) -> np.ndarray:
    out = INF6.copy()
    out[axis] = high
    return out


def _assert_rest_and_hold(result, event, settle=0.1):
    """After the stop (plus ``settle`` s for the tracking error to decay) the platform is still
    at the stop's rest pose, and its rate keeps decaying towards 0."""
    v0 = np.abs(event.rate).max()
    settled = result.time >= event.time + event.stop_time + settle
    assert settled.sum() >= 100
    speeds = np.abs(result.x_dot[settled]).max(axis=1)
    assert speeds.max() <= 1e-4 * v0 + 1e-9
    assert speeds[-1] <= 0.5 * speeds[0] + 1e-12
    assert np.abs(result.x[settled] - np.array(event.rest_pose)).max() <= 2e-5


# ---------------------------------------------------------------------- the stopping profile
def test_stopping_profile_is_smooth_jerk_limited_and_bounded():
    """Each axis brakes from the trip's pose, rate and reference acceleration (no jump) to rest,
    within its jerk limit, the braking part within its deceleration; the stop stays between its
    start, its rest pose and its turning pose (axis 3: the acceleration opposes the rate)."""
    x0 = np.array([0.01, 0.43, -0.02, 0.05, 0.1, -0.03])
    v0 = np.array([0.2, -0.3, 0.01, 1.5, -0.4, 0.0])
    a0 = np.array([1.0, 2.0, -3.0, -4.0, 0.0, 6.0])
    decel = np.array([5.0, 5.0, 5.0, 10.0, 10.0, 10.0])
    jerk = np.array([50.0, 50.0, 50.0, 500.0, 500.0, 500.0])
    T = sk.stopping_time(v0, a0, decel, jerk)
    expected = np.maximum(np.maximum(1.5 * np.abs(v0) / decel,
                                     (2 * np.abs(a0) + np.sqrt(4 * a0**2 + 6 * np.abs(v0) * jerk)) / jerk), 1e-9)
    np.testing.assert_allclose(T, expected, rtol=1e-15)
    ts = np.linspace(0.0, 1.2 * T.max(), 24001)
    refs = [sk.stopping_reference(t, x0, v0, a0, T) for t in ts]
    xs, vs, accs = (np.array([r[k] for r in refs]) for k in range(3))
    np.testing.assert_array_equal(xs[0], x0)
    np.testing.assert_array_equal(vs[0], v0)
    np.testing.assert_array_equal(accs[0], a0)  # the stop starts from the reference's acceleration
    rest, turn = sk.stop_extremes(x0, v0, a0, T)
    np.testing.assert_allclose(rest, x0 + T * v0 / 2 + a0 * T**2 / 12, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(xs[-1], rest)
    assert np.abs(vs[ts >= T.max()]).max() == 0.0 and np.abs(accs[ts >= T.max()]).max() == 0.0
    dt = ts[1] - ts[0]
    np.testing.assert_allclose((xs[2:] - xs[:-2]) / (2 * dt), vs[1:-1], atol=1e-6)
    np.testing.assert_allclose((vs[2:] - vs[:-2]) / (2 * dt), accs[1:-1], atol=1e-3)
    # The jerk within its limit (equal on an axis the jerk bound sets); the acceleration continuous.
    rate_of_acc = np.abs(np.diff(accs, axis=0)) / dt
    assert np.all(rate_of_acc <= jerk * (1 + 1e-6))
    assert np.any(rate_of_acc.max(axis=0) >= 0.99 * jerk)
    # The braking part v0 p'(u) / T within the deceleration; the whole within |a0| + deceleration.
    u = np.clip(ts[:, None] / T, 0.0, 1.0)
    braking = accs - a0 * (1 - u) * (1 - 3 * u)
    assert np.all(np.abs(braking) <= decel * (1 + 1e-12))
    assert np.all(np.abs(accs) <= np.abs(a0) + decel)
    # Bounded by the start, the rest and the turning pose; axis 3 turns (its rate changes sign).
    ends = np.array([x0, rest, turn])
    assert np.all(xs >= ends.min(axis=0) - 1e-15) and np.all(xs <= ends.max(axis=0) + 1e-15)
    assert vs[:, 2].min() < 0 < vs[:, 2].max()
    assert xs[:, 2].max() == pytest.approx(turn[2], abs=1e-9) and turn[2] > max(x0[2], rest[2])


def test_stopping_profile_at_rest_holds_the_pose():
    x0 = HOME + 0.01
    zero = np.zeros(6)
    x, v, a = sk.stopping_reference(0.3, x0, zero, zero, sk.stopping_time(zero, zero, np.ones(6), np.ones(6)))
    np.testing.assert_array_equal(x, x0)
    assert not v.any() and not a.any()


# ---------------------------------------------------------------------- each limit trips it
@pytest.mark.parametrize(("axis", "speed", "limit"), [(1, 0.45, 0.48), (4, 1.8, 0.35)])
def test_workspace_trip_heading_for_the_limit_stays_inside(mechanism, axis, speed, limit):
    """Straight for a face of the box at nearly the rate limit: the trip comes early enough that
    the pose never crosses the face (nor the margin, beyond the tracking error) on the way to
    rest, and the platform then holds still."""
    rate = np.zeros(6)
    rate[axis] = speed
    limits = SupervisorLimits.for_mechanism(mechanism, pose_max=_box(axis, limit))
    result, _ = _run(mechanism, _line(rate), 0.6, limits)
    event = result.supervisor_event
    assert result.stable and event is not None
    assert (event.reason, event.index) == ("workspace", axis + 1)
    margin = limits.pose_margin[axis]
    # Expected trip: the first sample at which the stop from one sample ahead would end beyond
    # the margin (constant rate, no acceleration: x + v h + v T / 2).
    stop = 0.5 * speed * sk.stopping_time(rate, np.zeros(6), limits.deceleration, limits.jerk_max)[axis]
    t_expected = (limit - margin - stop - speed * H - HOME[axis]) / speed
    assert abs(event.time - t_expected) <= 1.5 * H
    assert event.pose[axis] <= limit - margin - stop + 1e-6  # tripped a whole stop before the face
    peak = result.x[:, axis].max()
    assert peak <= limit - margin + 1e-5  # the margin is all but untouched
    assert np.all(result.x[:, axis] <= limit)
    assert peak == pytest.approx(event.rest_pose[axis], abs=1e-5)
    _assert_rest_and_hold(result, event)


@pytest.mark.parametrize("delay", [1, 3])
def test_workspace_trip_with_encoders_stays_inside(mechanism, delay):
    """The supervisor sees what the controller sees: encoder poses (1 um) ``delay`` samples old
    and filtered rates. The margin (1 mm) covers the stale look-ahead: the pose stays inside
    pose_max - margin on the way to rest."""
    from pus6.hardware.sensing import SensingParameters

    limits = SupervisorLimits.for_mechanism(mechanism, pose_max=_box(1, 0.48))
    sensing = SensingParameters(ideal=False, resolution=1e-6, delay_samples=delay)
    result, _ = _run(mechanism, _line([0, 0.45, 0, 0, 0, 0]), 0.4, limits, sensing=sensing)
    assert result.stable and result.supervisor_event.reason == "workspace"
    assert result.x[:, 1].max() <= 0.48 - limits.pose_margin[1]


def test_workspace_trip_without_lookahead_would_leave(mechanism):
    """The same approach checked on the current pose only would stop beyond the face: the
    stopping distance (here 30 mm) is what the look-ahead buys."""
    speed, decel = 0.45, 5.0
    assert 0.75 * speed**2 / decel > 0.03
    # At the trip the current pose is still more than the stopping distance from the face.
    limits = SupervisorLimits.for_mechanism(mechanism, pose_max=_box(1, 0.48))
    result, _ = _run(mechanism, _line([0, speed, 0, 0, 0, 0]), 0.3, limits)
    assert 0.48 - result.supervisor_event.pose[1] > 0.75 * speed**2 / decel


def test_rate_trip(mechanism):
    """beta = A (1 - cos w t): rate A w sin(w t) crosses rate_max = 0.5 rad/s at asin(0.5 / A w) / w."""
    A, w = 0.2, 5.0
    amp = np.zeros(6)
    amp[4] = A
    trajectory = AffineSinusoidTrajectory(HOME + amp, None, [Sinusoid(-amp, w, math.pi / 2)])
    limits = SupervisorLimits.for_mechanism(mechanism, rate_max=[0.5, 0.5, 0.5, 0.5, 0.5, 0.5])
    result, _ = _run(mechanism, trajectory, 0.6, limits)
    event = result.supervisor_event
    assert (event.reason, event.index) == ("rate", 5)
    t_cross = math.asin(0.5 / (A * w)) / w
    assert t_cross <= event.time <= t_cross + 2 * H
    assert event.value > 0.5 and event.limit == 0.5
    _assert_rest_and_hold(result, event)


def test_force_trip_one_sample_after_the_demand(mechanism):
    """A disturbance step raises the forces; the supervisor trips at the sample after the first
    demand beyond force_max (it checks the forces held on the previous interval), and until then
    the run is the unsupervised one bit for bit."""
    disturbance = StepDisturbance([0, -40.0, 0, 0, 0, 0], 0.2)
    trajectory = _line(np.zeros(6))
    plain = simulate(mechanism, DigitalAdeNftsm(mechanism, period=H), trajectory, 0.5, step=H,
                     disturbance=disturbance, loop="python")  # compiled: equal to rounding only
    quiet = np.abs(plain.tau[plain.time < 0.2]).max()
    force_max = quiet + 5.0
    beyond = np.flatnonzero((np.abs(plain.tau) > force_max).any(axis=1))
    assert beyond.size and plain.time[beyond[0]] > 0.2
    k = int(beyond[0])
    limits = SupervisorLimits.for_mechanism(mechanism, force_max=force_max)
    result, _ = _run(mechanism, trajectory, 0.5, limits, disturbance=disturbance)
    event = result.supervisor_event
    assert event.reason == "force"
    assert event.time == pytest.approx(plain.time[k] + H, abs=1e-12)
    actuator = int(np.flatnonzero(np.abs(plain.tau[k]) > force_max)[0])
    assert event.index == actuator + 1 and event.value == plain.tau[k, actuator]
    before = result.time <= plain.time[k]
    np.testing.assert_array_equal(result.tau[before], plain.tau[: before.sum()])
    np.testing.assert_array_equal(result.x[before], plain.x[: before.sum()])


def test_condition_trip_keeps_the_stop_below_the_limit(mechanism):
    """Lateral motion raises kappa (5.3 at home); the supervisor trips on kappa at the predicted
    stopping pose and the whole stop stays below condition_max."""
    kappa_max = 6.0
    limits = SupervisorLimits.for_mechanism(mechanism, condition_max=kappa_max)
    result, sup = _run(mechanism, _line([0.3, 0, 0, 0, 0, 0]), 0.8, limits)
    event = result.supervisor_event
    assert event.reason == "condition" and event.index == 0
    assert event.value > kappa_max
    kernel = mechanism.kernel_data()
    kappas = np.array([pose_condition(x, kernel.packed, kernel.length) for x in result.x])
    assert kappas.max() <= kappa_max
    assert kappas[result.time < event.time].max() < kappa_max
    # Independently: at the sample before the trip the look-ahead stop was still acceptable.
    k = int(np.flatnonzero(result.time == event.time)[0])
    _, x_stop, _ = sk.lookahead_stop(result.x[k], result.x_dot[k], np.zeros(6), H, limits.deceleration,
                                     limits.jerk_max)
    assert pose_condition(x_stop, kernel.packed, kernel.length) > kappa_max
    _, x_stop, _ = sk.lookahead_stop(result.x[k - 1], result.x_dot[k - 1], np.zeros(6), H, limits.deceleration,
                                     limits.jerk_max)
    assert pose_condition(x_stop, kernel.packed, kernel.length) <= kappa_max
    _assert_rest_and_hold(result, event)


def test_stroke_trip(mechanism):
    """Climbing along the rails: the sliders follow; the stroke (0.1 m at home) trips it before
    any slider passes stroke_max - margin."""
    limits = SupervisorLimits.for_mechanism(mechanism, stroke_max=0.13)
    result, _ = _run(mechanism, _line([0, 0.2, 0, 0, 0, 0]), 0.5, limits)
    event = result.supervisor_event
    assert event.reason == "stroke" and 1 <= event.index <= 6
    assert result.d.max() <= 0.13 - limits.stroke_margin + 1e-5
    _assert_rest_and_hold(result, event)


def _sample(mechanism, limits, x, x_d, x_d_dot):
    """One supervised sample from a fresh status at t = 0.5 s, the platform at ``x`` with the reference's
    rate: the new status."""
    kernel = mechanism.kernel_data()
    status, *_ = supervise_sample(np.zeros(sk.STATUS_SIZE), 0.5, x, x_d_dot.copy(), x_d, x_d_dot, np.zeros(6), H, 0.0,
                                  kernel.packed, kernel.length, *kernel_limits(limits))
    return status


def test_the_stroke_at_the_stop_allows_for_the_tracking_gap(mechanism):
    """Climbing at 0.2 m/s with the sliders at the stop 0.5 mm inside the stroke: on the reference it passes;
    2 mm ahead of it (within the tracking limit) it trips on the stroke, the value the slider at the stop
    widened by the gap's share of it, and that is where the platform would indeed rest (the stop shifted by
    the gap, computed independently), past the stroke."""
    kernel = mechanism.kernel_data()
    x_d, x_d_dot = HOME + [0, 0.01, 0, 0, 0, 0], np.array([0, 0.2, 0, 0, 0, 0.0])
    defaults = SupervisorLimits.for_mechanism(mechanism)
    _, x_stop, _ = sk.lookahead_stop(x_d, x_d_dot, np.zeros(6), H, np.asarray(defaults.deceleration, float),
                                     np.asarray(defaults.jerk_max, float))
    d_stop = kinematics.slider_positions(x_stop, kernel.packed)
    limits = SupervisorLimits.for_mechanism(mechanism, stroke_max=d_stop.max() + defaults.stroke_margin + 5e-4)
    assert _sample(mechanism, limits, x_d, x_d, x_d_dot)[sk.ST_TRIPPED] == 0.0
    ahead = x_d + [0, 0.002, 0, 0, 0, 0]
    assert kinematics.slider_positions(ahead, kernel.packed).max() < limits.stroke_max - limits.stroke_margin
    status = _sample(mechanism, limits, ahead, x_d, x_d_dot)
    assert status[sk.ST_TRIPPED] == 1.0 and status[sk.ST_REASON] == sk.REASON_STROKE
    leg = int(status[sk.ST_INDEX]) - 1
    resting = kinematics.slider_positions(x_stop + (ahead - x_d), kernel.packed)
    assert resting[leg] > limits.stroke_max - limits.stroke_margin
    assert status[sk.ST_VALUE] == pytest.approx(resting[leg], abs=1e-6)  # first order against the exact shift


def test_the_condition_at_the_stop_is_where_the_platform_would_rest(mechanism):
    """Moving laterally at 0.3 m/s: the conditioning check takes kappa where the platform rests if it keeps its
    tracking error (the reference's stop shifted by it), so 2 mm ahead of the reference it trips where on the
    reference it does not, with that pose's kappa (computed independently) as its value."""
    kernel = mechanism.kernel_data()
    x_d, x_d_dot = HOME + [0.02, 0, 0, 0, 0, 0], np.array([0.3, 0, 0, 0, 0, 0.0])
    defaults = SupervisorLimits.for_mechanism(mechanism)
    _, x_stop, _ = sk.lookahead_stop(x_d, x_d_dot, np.zeros(6), H, np.asarray(defaults.deceleration, float),
                                     np.asarray(defaults.jerk_max, float))
    ahead = x_d + [0.002, 0, 0, 0, 0, 0]
    kappa_stop = pose_condition(x_stop, kernel.packed, kernel.length)
    kappa_rest = pose_condition(x_stop + (ahead - x_d), kernel.packed, kernel.length)
    assert kappa_rest > kappa_stop > pose_condition(ahead, kernel.packed, kernel.length)
    limits = SupervisorLimits.for_mechanism(mechanism, condition_max=0.5 * (kappa_stop + kappa_rest))
    assert _sample(mechanism, limits, x_d, x_d, x_d_dot)[sk.ST_TRIPPED] == 0.0
    status = _sample(mechanism, limits, ahead, x_d, x_d_dot)
    assert status[sk.ST_TRIPPED] == 1.0 and status[sk.ST_REASON] == sk.REASON_CONDITION
    assert status[sk.ST_VALUE] == kappa_rest


@pytest.mark.parametrize("how", ["time", "callable"])
def test_estop_trip_at_its_time(mechanism, how):
    """The e-stop trips at the first sample at or after it is pressed, mid-motion; the stop starts
    from the reference's acceleration (no jump) and obeys its deceleration and jerk limits."""
    moving = AffineSinusoidTrajectory(HOME, None, [Sinusoid([0.02, 0, 0, 0, 0.1, 0], 4.0)])
    if how == "time":
        limits, estop = SupervisorLimits.for_mechanism(mechanism, estop_time=0.3), None
    else:
        limits, estop = SupervisorLimits.for_mechanism(mechanism), (lambda t: t >= 0.3)
    result, _ = _run(mechanism, moving, 0.8, limits, estop=estop)
    event = result.supervisor_event
    assert event.reason == "estop" and event.time == pytest.approx(0.3, abs=1e-12)
    assert np.abs(event.rate).max() > 0.05  # it was moving
    after = result.time >= event.time
    a0 = moving.evaluate(event.time).x_ddot
    np.testing.assert_array_equal(result.x_d_ddot[after][0], a0)
    assert np.all(np.abs(result.x_d_ddot[after]) <= np.abs(a0) + limits.deceleration * (1 + 1e-9))
    assert np.all(np.abs(np.diff(result.x_d_ddot[after], axis=0)) / H <= limits.jerk_max * (1 + 1e-9))
    np.testing.assert_array_equal(result.x_d[after][0], event.pose)
    _assert_rest_and_hold(result, event, settle=0.2)


def test_priority_and_latch(mechanism):
    """With the e-stop and a rate violation at once the e-stop is reported; later violations
    do not change the recorded trip."""
    sup = Supervised(DigitalAdeNftsm(mechanism, period=H), SupervisorLimits.for_mechanism(
        mechanism, rate_max=0.01, estop_time=0.0))
    state = sup.initial_state()
    ref = Reference.hold(HOME)
    fast = np.array([0, 0.02, 0, 0, 0, 0])
    _, state = sup.sample(0.0, state, HOME, fast, ref, H)
    first = sup.event(state)
    assert first.reason == "estop" and first.time == 0.0
    _, state = sup.sample(H, state, HOME + 1e-4, 10 * fast, ref, H)
    later = sup.event(state)
    assert (later.reason, later.time, later.pose, later.rate, later.message) == (
        first.reason, first.time, first.pose, first.rate, first.message)


# ---------------------------------------------------------------------- transparency
def test_untripped_supervisor_is_bitwise_transparent(mechanism):
    trajectory = AffineSinusoidTrajectory(HOME, [0, 0.05, 0, 0, 0, 0], [Sinusoid([0, 0, 0, 0, 0.15, 0], 1.0)])
    inner = DigitalAdeNftsm(mechanism, period=H)
    plain = simulate(mechanism, inner, trajectory, 0.5, step=H, loop="python")  # compiled: equal to rounding only
    result, _ = _run(mechanism, trajectory, 0.5, controller=inner)
    assert result.supervised and result.supervisor_event is None
    for name in ("x", "x_dot", "x_d", "tau", "dq_hat", "s"):
        np.testing.assert_array_equal(result.signals[name], plain.signals[name])
    assert result.controller.startswith("Supervised(DigitalAdeNftsm(")


def test_supervisor_stays_the_outer_layer(mechanism):
    sup = Supervised(DigitalAdeNftsm(mechanism, period=H))
    with pytest.raises(ParameterError, match="outermost"):
        sup.with_force_limit(100.0)
    with pytest.raises(ParameterError, match="already supervised"):
        Supervised(sup)
    limited = Supervised(DigitalAdeNftsm(mechanism, period=H).with_force_limit(100.0))
    assert limited.n_states == 6 + sk.STATUS_SIZE


def test_continuous_mode_is_refused(mechanism):
    with pytest.raises(InputError, match="sampled"):
        _run(mechanism, _line(np.zeros(6)), 0.1, mode="continuous")


# ---------------------------------------------------------------------- limits and scenarios
@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"rate_max": [1, 1, 1, 0, 1, 1]}, r"rate_max\[4\]"),
        ({"deceleration": -1.0}, r"deceleration\[1\]"),
        ({"force_max": math.inf}, r"force_max\[1\]"),
        ({"pose_margin": -0.1}, r"pose_margin\[1\]"),
        ({"pose_min": 0.5, "pose_max": 0.4}, "empty on axis 1"),
        ({"condition_max": 0.5}, "condition_max"),
        ({"stroke_min": 0.2, "stroke_max": 0.1}, "stroke is empty"),
        ({"estop_time": -1.0}, "estop_time"),
        ({"pose_max": [1, 2, 3]}, "pose_max"),
    ],
)
def test_limits_are_validated(values, match):
    with pytest.raises(ParameterError, match=match):
        SupervisorLimits(**values)


def test_default_limits_from_the_mechanism():
    mech = Mechanism(Mechanism.paper().params.replace(stroke_min=-0.05, stroke_max=0.3), condition_warning=50.0)
    limits = SupervisorLimits.for_mechanism(mech)
    assert (limits.stroke_min, limits.stroke_max, limits.condition_max) == (-0.05, 0.3, 50.0)
    assert np.all(np.isinf(limits.pose_max))


SCENARIO = """
duration = 0.4
[trajectory]
kind = "sinusoid"
offset = [0.0, 0.42, 0.0, 0.0, 0.0, 0.0]
rate = [0.0, 0.3, 0.0, 0.0, 0.0, 0.0]
[supervisor]
pose_max = [inf, 0.45, inf, inf, inf, inf]
deceleration = [5, 5, 5, 10, 10, 10]
force_max = 800.0
"""


def test_scenario_supervisor_table_runs_and_round_trips():
    scenario = Scenario.from_text(SCENARIO)
    limits = scenario.supervisor_limits()
    assert limits.pose_max[1] == 0.45 and limits.force_max[0] == 800.0
    assert isinstance(scenario.controller(), Supervised)
    again = Scenario.from_text(scenario.to_toml())
    np.testing.assert_array_equal(again.supervisor_limits().pose_max, limits.pose_max)
    result = scenario.run()
    assert result.supervisor_event.reason == "workspace"
    assert result.x[:, 1].max() <= 0.45
    from pus6.results.metrics import compute_metrics

    metrics = compute_metrics(result)
    assert metrics["supervisor_tripped"] is True and metrics["supervisor_reason"] == "workspace"
    assert metrics["supervisor_time_s"] == result.supervisor_event.time
    assert "workspace" in metrics["supervisor_message"]


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ("[supervisor]\nrate_limit = 1.0\n", r"supervisor.rate_limit.*unknown key.*rate_max"),
        ("[supervisor]\nrate_max = -1.0\n", r"supervisor.rate_max.*rate_max\[1\]"),
        ("[supervisor]\npose_max = [1, 2]\n", r"supervisor.pose_max.*6 numbers"),
        ("[supervisor]\n[simulation]\nmode = \"continuous\"\n", r"supervisor.*sampled"),
    ],
)
def test_scenario_supervisor_errors(table, match):
    text = SCENARIO.split("[supervisor]")[0] + table
    with pytest.raises(ScenarioError, match=match):
        Scenario.from_text(text)


def test_scenario_without_supervisor_is_unsupervised():
    scenario = Scenario.from_text(SCENARIO.split("[supervisor]")[0])
    assert scenario.supervisor_limits() is None
    assert not isinstance(scenario.controller(), Supervised)


def test_cosimulation_passes_the_supervisor_limits_to_the_controller_fmu():
    """pus6's FMU master switches the controller FMU's supervisor on with the scenario's limits
    (trips through the FMUs against in-process runs: tests/test_cosim_clinic.py)."""
    from pus6.fmi import fmu_parameters

    controller = fmu_parameters(Scenario.from_text(SCENARIO), 1e-3)["controller"]
    assert controller["supervisor"] == 1
    assert controller["supervisor_pose_max[2]"] == 0.45 and controller["supervisor_pose_max[1]"] == 1e6
    assert [controller[f"supervisor_force_max[{i}]"] for i in range(1, 7)] == [800.0] * 6
    assert controller["supervisor_deceleration[4]"] == 10.0


def test_default_limits_let_a_gait_scenario_run():
    """The defaults are above what children's gait asks (gait-td-7y: encoders, drives, 20 %
    unknown payload): no trip in 2 s; the stroke defaults to the drives' end stops."""
    import copy

    from pus6.scenario import load_scenario

    base = load_scenario("gait-td-7y").with_overrides(duration=2.0)
    data = copy.deepcopy(base.data)
    data["supervisor"] = {}
    scenario = Scenario(data, base.source, base.base_dir, base.text, base.overrides)
    limits = scenario.supervisor_limits()
    assert (limits.stroke_min, limits.stroke_max) == (scenario.actuation.stroke_min, scenario.actuation.stroke_max)
    result = scenario.run()
    assert result.stable and result.supervised and result.supervisor_event is None


def test_pus6_run_reports_the_trip(tmp_path):
    """``pus6 run`` prints the trip and writes it to metrics.json; the run counts as stable."""
    import json
    import subprocess
    import sys

    scenario = tmp_path / "supervised.toml"
    scenario.write_text(SCENARIO)
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "pus6", "run", str(scenario), "--out", str(out), "--no-plots",
                           "--quiet"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "supervisor: supervisor tripped at t = " in done.stdout and "workspace limit 0.449" in done.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["supervisor_tripped"] is True and metrics["supervisor_reason"] == "workspace"
    assert metrics["stable"] is True


def test_the_screened_conditioning_gives_the_same_supervised_sample(mechanism):
    """supervise_sample with ``screened`` (the compiled loop's: the condition bound where it is far within
    condition_max) and without (kappa itself) give the same status and reference, bit for bit: on 400 random
    poses and references, with condition_max from 1.5 to 1000 so that the bound decides, kappa decides, and
    the check trips (its value then kappa itself) all occur; and poses that are not finite."""
    kernel = mechanism.kernel_data()
    rng = np.random.default_rng(11)
    decided = {"bound": 0, "kappa": 0, "trip": 0}
    for n in range(400):
        x = HOME + rng.uniform(-1.0, 1.0, 6) * np.array([0.03, 0.03, 0.03, 0.15, 0.15, 0.15])
        if n % 50 == 0:
            x[n % 6] = np.nan
        x_d = x + rng.normal(0.0, 1e-3, 6)
        x_d_dot, x_d_ddot = rng.normal(0.0, 0.05, 6), rng.normal(0.0, 0.2, 6)
        condition_max = float(rng.choice([1.5, 3.0, 8.0, 20.0, 100.0, 1000.0]))
        limits = kernel_limits(SupervisorLimits.for_mechanism(mechanism, condition_max=condition_max))
        status = np.zeros(sk.STATUS_SIZE)
        status[sk.ST_PRIMED] = float(n % 2)
        arguments = (status, 0.5, x, x_d_dot.copy(), x_d, x_d_dot, x_d_ddot, H, 0.0, kernel.packed, kernel.length,
                     *limits)
        plain, screened = supervise_sample(*arguments), supervise_sample(*arguments, True)
        for ours, theirs in zip(screened, plain, strict=True):
            np.testing.assert_array_equal(ours, theirs)
        bound = condition_bound(kinematics.twist_jacobian(x, kernel.packed), kernel.length)
        if plain[0][sk.ST_REASON] == sk.REASON_CONDITION:
            decided["trip"] += 1
        else:
            decided["bound" if bound <= BOUND_MARGIN * condition_max else "kappa"] += 1
    assert min(decided.values()) >= 10, decided
