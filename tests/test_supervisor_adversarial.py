"""The supervisor on the adversarial set of issue 21: the true pose never leaves the box.

Every run is the built-in ``gait-td-7y`` (digital ADE-NFTSM, 1 um encoders, one sample of delay,
the payload 20 % unknown, the drives) with a ``[supervisor]`` whose box lies around the gait's
range: approached at speed, an e-stop mid-stride, a 30 kg payload the controller does not know,
a 200 N lateral disturbance step with the default limits, and 10 and 100 um of encoder noise.
The assertions are bounds, not digits (the gait's shape is another module's): the plant's pose
(``x``, not the measured one) stays inside the box, a run out of tolerance is never called
within it, and the reference's jerk during every stop stays within ``jerk_max``.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from pus6.results.metrics import compute_metrics
from pus6.results.verdict import tolerance_verdict
from pus6.scenario import Scenario, load_scenario

H = 1e-3
#: Room between the gait's range and the box (m, rad): more than a stop from the gait's speeds.
CLEARANCE = np.array([0.03, 0.03, 0.03, math.radians(3.0), math.radians(3.0), math.radians(3.0)])
#: How far the true pose may pass the box: issue 21's target, 1 mm and 0.1 deg.
PAST = np.array([1e-3, 1e-3, 1e-3, math.radians(0.1), math.radians(0.1), math.radians(0.1)])
SENSOR_REASONS = {"sensor", "encoder", "estimator"}


def _gait_range(duration: float) -> tuple[np.ndarray, np.ndarray]:
    scenario = load_scenario("gait-td-7y")
    sample = scenario.trajectory().evaluate(np.arange(0.0, duration, H))
    return sample.x.min(axis=0), sample.x.max(axis=0)


def _scenario(duration: float, supervisor: dict, *, disturbance=None, noise=None, payload=None) -> Scenario:
    base = load_scenario("gait-td-7y").with_overrides(duration=duration)
    data = copy.deepcopy(base.data)
    data["supervisor"] = supervisor
    if disturbance is not None:
        data["disturbance"] = disturbance
    if noise is not None:
        data["sensing"]["noise_std"] = noise
    if payload is not None:
        data["payload"] = {**{k: data["payload"][k] for k in ("inertia", "com")}, "mass": payload, "known": False}
    return Scenario(data, base.source, base.base_dir, base.text, base.overrides)


def _box(duration: float, **faces) -> dict:
    """``[supervisor]`` with the box of the gait's range plus :data:`CLEARANCE`; ``faces`` move
    single faces, e.g. ``pose_max={1: 0.43}``."""
    low, high = _gait_range(duration)
    pose_min, pose_max = low - CLEARANCE, high + CLEARANCE
    for key, bound in (("pose_min", pose_min), ("pose_max", pose_max)):
        for axis, value in faces.get(key, {}).items():
            bound[axis] = value
    return {"pose_min": pose_min.tolist(), "pose_max": pose_max.tolist()}


def _check(scenario: Scenario):
    """Run ``scenario``; assert the true pose inside the box, the verdict honest and the stop's
    jerk bounded; return the result and its supervisor event."""
    result = scenario.run()
    limits = scenario.supervisor_limits()
    past = np.maximum(limits.pose_min - result.x, result.x - limits.pose_max).max(axis=0)
    assert np.all(past <= PAST), f"the true pose passed the box by {past} (m, rad)"
    metrics = compute_metrics(result)
    verdict = tolerance_verdict(metrics, scenario.tolerance)
    if scenario.tolerance.exceeded(metrics["max_abs_error_per_axis"]):
        assert verdict["within_tolerance"] is False
    event = result.supervisor_event
    if event is not None:
        after = result.time >= event.time - 1e-12
        jerk = np.abs(np.diff(result.x_d_ddot[after], axis=0)) / H
        assert np.all(jerk <= limits.jerk_max * (1 + 1e-6)), jerk.max(axis=0)
    return result, event


def test_box_approached_at_speed():
    """The vertical face put inside the gait's range, three quarters up it: the gait (starting
    at rest below it) runs into it at speed and trips the workspace check; the platform stops
    short of the face."""
    low, high = _gait_range(2.0)
    face = low[1] + 0.75 * (high[1] - low[1])
    _, event = _check(_scenario(2.0, _box(2.0, pose_max={1: face})))
    assert event is not None and event.reason == "workspace" and event.index == 2
    assert event.time > 0.5 and event.rate[1] > 0.05  # heading up, at speed


def test_estop_mid_stride():
    supervisor = {**_box(2.0), "estop_time": 1.234}
    result, event = _check(_scenario(2.0, supervisor))
    assert event is not None and event.reason == "estop" and event.time == pytest.approx(1.234, abs=H)
    assert np.abs(event.rate).max() > 0.05  # mid-stride: moving
    k = int(np.flatnonzero(result.time >= event.time - 1e-12)[0])
    # no jump of the reference acceleration at the trip: the stop starts from the gait's
    step = np.abs(result.x_d_ddot[k] - result.x_d_ddot[k - 1]) / H
    assert np.all(step <= scenario_jerk(2.0) * 1.05 + 1e-9)


def scenario_jerk(duration: float) -> np.ndarray:
    """Peak jerk per axis of gait-td-7y's desired motion (m/s^3, rad/s^3), by finite differences."""
    sample = load_scenario("gait-td-7y").trajectory().evaluate(np.arange(0.0, duration, H))
    return np.abs(np.diff(sample.x_ddot, axis=0)).max(axis=0) / H


def test_a_200_N_lateral_step_with_the_default_limits_trips():
    """Issue 21: with the old limits this run ended untripped with 4.98 mm / 1.81 deg errors."""
    step = {"kind": "step", "value": [200.0, 0, 0, 0, 0, 0], "start": 1.0}
    _, event = _check(_scenario(2.0, _box(2.0), disturbance=step))
    assert event is not None and event.reason in {"tracking", "tracking_rate", "force", "saturation"}
    assert 1.0 <= event.time <= 1.1


def test_an_unknown_30_kg_payload_trips_early_on_the_tracking_error():
    """The controller does not know 30 kg on the platform: the tracking-error check trips within
    the first tens of milliseconds (issue 21: the old supervisor tripped at 0.313 s)."""
    scenario = _scenario(0.5, _box(0.5), payload=30.0)
    result = scenario.run()
    event = result.supervisor_event
    assert event is not None and event.reason in {"tracking", "tracking_rate"} and event.time < 0.05
    limits = scenario.supervisor_limits()
    assert np.all(result.x[result.time <= event.time] <= limits.pose_max)


@pytest.mark.parametrize("noise", [10e-6, 100e-6])
def test_encoder_noise(noise):
    """10 um of noise on 1 um encoders is plausible: no trip. 100 um is not: the trip (if any)
    is the sensor's, never a spurious workspace, rate or force trip, and the pose stays in the box."""
    _, event = _check(_scenario(2.0, _box(2.0), noise=noise))
    if noise < 5e-5:
        assert event is None, event.message
    elif event is not None:
        assert event.reason in SENSOR_REASONS and "sensor implausible" in event.message
