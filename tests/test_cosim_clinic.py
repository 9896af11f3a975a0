"""pus6's fmpy master (:func:`pus6.fmi.master.cosimulate`) with encoder feedback and the safety supervisor.

The clinic's gait scenarios use slider encoders; the master reads the plant FMU's slider positions,
passes them through the library's encoders into the controller FMU's ``d_meas`` and evaluates the
gait reference itself (the scenario FMU knows the paper cases only). The in-process sampled
simulation of the same scenario must give the same run; a supervisor trip must come at the same
sample, for the same reason, as in-process.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import tomli_w

from pus6.errors import InputError
from pus6.fmi import cosimulate, fmu_parameters
from pus6.scenario import Scenario, load_scenario
from pus6.sim.simulation import simulate

INF = float("inf")


def _changed(scenario: Scenario, drop: tuple[str, ...] = (), **tables) -> Scenario:
    """``scenario`` with top-level tables dropped or replaced."""
    data = copy.deepcopy(scenario.data)
    for name in drop:
        data.pop(name, None)
    data.update(tables)
    return Scenario.from_text(tomli_w.dumps(data), source=f"{scenario.name} (test copy)")


def _in_process(scenario: Scenario, duration: float):
    x0, x_dot0 = scenario.initial_state
    return simulate(
        scenario.plant(), scenario.controller(), scenario.trajectory(), duration, disturbance=scenario.disturbance(),
        x0=x0, x_dot0=x_dot0, step=scenario.step, sensing=scenario.sensing,
    )


@pytest.fixture(scope="module")
def gait() -> Scenario:
    """gait-td-7y (encoders, payload known to 80 %) with ideal actuators: the FMUs have no drives."""
    return _changed(load_scenario("gait-td-7y"), drop=("actuation",))


def _assert_same_run(fmu, reference, tolerance: float) -> None:
    assert fmu.stable and reference.stable, (fmu.failure, reference.failure)
    assert fmu.x.shape == reference.x.shape
    assert set(fmu.signals) == set(reference.signals)
    for name in ("x", "x_meas", "x_d", "d"):  # poses and slider positions (m, rad)
        if name in reference.signals:
            assert np.abs(fmu.signals[name] - reference.signals[name]).max() <= tolerance, name
    for name, signal in reference.signals.items():  # every signal, relative to its size (dq: Eq. 31 vs the model)
        assert np.abs(fmu.signals[name] - signal).max() <= 1e3 * tolerance * max(1.0, np.abs(signal).max()), name


def test_gait_with_encoders_through_the_native_fmus_equals_in_process(gait, native_fmu_dir):
    duration = 1.5
    reference = _in_process(gait, duration)
    fmu = cosimulate(gait, duration=duration, fmu_dir=native_fmu_dir)
    _assert_same_run(fmu, reference, 1e-8)
    assert np.abs(fmu.signals["x_dot_meas"] - reference.signals["x_dot_meas"]).max() <= 1e-6
    # The encoders acted: the law used a quantised, one-sample-old pose, not the true one.
    assert np.abs(fmu.signals["x_meas"] - fmu.x).max() > 1e-5
    assert not fmu.supervised and fmu.supervisor_event is None


def test_encoder_noise_follows_the_in_process_generator(native_fmu_dir):
    """Noisy encoders: the master draws the same noise sequence as the in-process run (same seed)."""
    case1 = load_scenario("paper-case1")
    noisy = _changed(case1, sensing={"ideal": False, "resolution": 1e-6, "noise_std": 5e-7, "seed": 3,
                                     "delay_samples": 2, "cutoff": 150.0})
    reference = _in_process(noisy, 0.5)
    fmu = cosimulate(noisy, duration=0.5, fmu_dir=native_fmu_dir)
    _assert_same_run(fmu, reference, 1e-10)
    other_seed = cosimulate(_changed(noisy, sensing={**noisy.data["sensing"], "seed": 4}), duration=0.5,
                            fmu_dir=native_fmu_dir)
    assert np.abs(other_seed.signals["x_meas"] - fmu.signals["x_meas"]).max() > 1e-7


def test_gait_with_encoders_through_the_pythonfmu_fmus_equals_in_process(gait, python_fmu_dir):
    duration = 0.3
    reference = _in_process(gait, duration)
    fmu = cosimulate(gait, duration=duration, fmu_dir=python_fmu_dir)
    _assert_same_run(fmu, reference, 1e-8)


def _supervised(kind: str) -> Scenario:
    """paper-case1 with a supervisor that trips: a workspace box the rise in y (0.42 m -> 0.47 m in
    the first second) crosses at 0.44 m, or the e-stop pressed at 0.25 s."""
    case1 = load_scenario("paper-case1")
    if kind == "workspace":
        return _changed(case1, supervisor={"pose_max": [INF, 0.44, INF, INF, INF, INF]})
    return _changed(case1, supervisor={"estop_time": 0.25})


@pytest.mark.parametrize("kind", ["workspace", "estop"])
def test_supervisor_trip_through_the_native_fmus_as_in_process(kind, native_fmu_dir):
    scenario = _supervised(kind)
    duration = 1.0
    reference = _in_process(scenario, duration)
    event = reference.supervisor_event
    assert event is not None and event.reason == kind
    fmu = cosimulate(scenario, duration=duration, fmu_dir=native_fmu_dir)
    assert fmu.supervised and fmu.supervisor_event is not None
    got = fmu.supervisor_event
    assert (got.reason, got.time, got.index) == (event.reason, event.time, event.index)
    assert got.value == pytest.approx(event.value, rel=1e-9, abs=1e-12)
    assert got.limit == pytest.approx(event.limit, rel=1e-12) or np.isnan(event.limit) and np.isnan(got.limit)
    assert np.allclose(got.pose, event.pose, atol=1e-10) and np.allclose(got.rate, event.rate, atol=1e-8)
    assert got.stop_time == pytest.approx(event.stop_time, rel=1e-9)
    assert np.allclose(got.rest_pose, event.rest_pose, atol=1e-9)
    # The stop: the tracked (stopping) reference and the motion after the trip agree too.
    _assert_same_run(fmu, reference, 1e-8)
    assert np.abs(fmu.x_d - reference.x_d).max() <= 1e-9


def test_supervisor_trip_through_the_pythonfmu_fmus(python_fmu_dir):
    scenario = _supervised("estop")
    reference = _in_process(scenario, 0.3)
    fmu = cosimulate(scenario, duration=0.3, fmu_dir=python_fmu_dir)
    assert fmu.supervisor_event is not None
    assert (fmu.supervisor_event.reason, fmu.supervisor_event.time) == ("estop", reference.supervisor_event.time)
    _assert_same_run(fmu, reference, 1e-8)


def test_fmu_parameters_of_sensing_and_supervisor():
    case1 = load_scenario("paper-case1")
    scenario = _changed(case1, sensing={"ideal": False, "delay_samples": 3, "cutoff": 120.0},
                        supervisor={"pose_max": [INF, 0.44, INF, INF, INF, INF], "condition_max": 50.0})
    controller = fmu_parameters(scenario, scenario.step)["controller"]
    assert (controller["feedback"], controller["delay_samples"], controller["rate_cutoff"]) == (1, 3, 120.0)
    assert controller["supervisor"] == 1 and controller["supervisor_condition_max"] == 50.0
    assert controller["supervisor_pose_max[2]"] == 0.44
    assert controller["supervisor_pose_max[1]"] == 1e6 and controller["supervisor_pose_min[1]"] == -1e6
    plain = fmu_parameters(case1, case1.step)["controller"]
    assert "feedback" not in plain and "supervisor" not in plain


def test_the_force_limit_reads_straight_through_to_the_controller_fmu():
    """``[controller] force_limit`` -> :meth:`Scenario.cosimulation_setup` (N, inf for none) -> the
    controller FMU's ``force_limit[i]``, with no limit as :data:`~pus6.fmi.parameters.NO_FORCE_LIMIT`."""
    from pus6.fmi.parameters import NO_FORCE_LIMIT

    case1 = load_scenario("paper-case1")
    limited = _changed(case1, controller={"force_limit": [30.0, 31.0, 32.0, 33.0, 34.0, 35.0]})
    assert np.array_equal(limited.cosimulation_setup().force_limit, [30.0, 31.0, 32.0, 33.0, 34.0, 35.0])
    controller = fmu_parameters(limited, limited.step)["controller"]
    assert [controller[f"force_limit[{i}]"] for i in range(1, 7)] == [30.0, 31.0, 32.0, 33.0, 34.0, 35.0]
    assert np.array_equal(case1.cosimulation_setup().force_limit, np.full(6, INF))
    controller = fmu_parameters(case1, case1.step)["controller"]
    assert [controller[f"force_limit[{i}]"] for i in range(1, 7)] == [NO_FORCE_LIMIT] * 6


def test_the_master_passes_the_drives_and_refuses_another_stroke(gait):
    """The drives of [actuation] are the plant's drives = 1 and drive_* (an infinite limit as 0, an infinite end
    stop as +-1e3; tests/test_fmu_drives.py runs them); without the table drives is left at 0."""
    from pus6.fmi.parameters import NO_FORCE_LIMIT

    plant = fmu_parameters(load_scenario("gait-td-7y"), 1e-3)["plant"]
    assert plant["drives"] == 1 and plant["drive_current_loop_bandwidth"] == 500.0
    assert [plant[f"drive_speed_limit[{i}]"] for i in range(1, 7)] == [0.5] * 6
    assert (plant["drive_stroke_min"], plant["drive_stroke_max"], plant["drive_friction_velocity"]) == (-0.05, 0.35, 1e-3)
    unlimited = fmu_parameters(_changed(load_scenario("gait-td-7y"), actuation={"coulomb_friction": 8.0}), 1e-3)
    assert unlimited["plant"]["drive_force_limit[3]"] == NO_FORCE_LIMIT
    assert unlimited["plant"]["drive_stroke_max"] == 1e3 and unlimited["plant"]["drive_current_loop_bandwidth"] == 0.0
    assert "drives" not in fmu_parameters(gait, 1e-3)["plant"]
    narrowed = _changed(gait, supervisor={"stroke_min": 0.0, "stroke_max": 0.3})
    with pytest.raises(InputError, match=r"supervisor's stroke .* differs from the model's"):
        fmu_parameters(narrowed, 1e-3)


def test_the_master_records_every_signal_of_the_simulation_in_its_own_columns():
    from pus6.fmi.master import RECORD_COLUMNS
    from pus6.sim.simulation import SIGNALS

    assert set(RECORD_COLUMNS) == set(SIGNALS)
    starts = sorted(RECORD_COLUMNS.values())
    assert starts == [6 * k for k in range(len(starts))]  # six columns each, none shared
