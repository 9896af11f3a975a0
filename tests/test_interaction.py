"""The child in the loop (pus6.interaction, pus6.sim.child_loop; docs/assistance.md): physics of the coupled
bodies, the sensor, the phase estimator and the assistance's laws, checked against second computations here.
The clinical targets (transparency, assist-as-needed, synchronisation) are measured by the study
(studies/assistance.py, docs/assistance.md), not here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pus6 import Mechanism
from pus6.control import Reference
from pus6.errors import ScenarioError
from pus6.inputs.gait_cadence import CadenceChange
from pus6.inputs.gait_measured import measured_gait
from pus6.inputs.trajectories import Trajectory, TrajectorySample
from pus6.interaction import (
    Assistance,
    AssistanceParameters,
    ChildCoupling,
    ChildParameters,
    ForceSensor,
    ForceSensorParameters,
    HarnessParameters,
    PhaseEstimator,
)
from pus6.interaction.coupled import WantedGait, coupled_step, free_child_step
from pus6.results import load_results, save_run
from pus6.results.interaction_metrics import interaction_metrics
from pus6.scenario import Scenario, load_scenario
from pus6.sweeps.engine import run_sweep
from pus6.sweeps.spec import apply_values, sweep_from_text
from tests.conftest import HOME, twist_map
from viewer.app import ViewerApp
from viewer.manifest import DEFAULT_MANIFEST, load_meshes, read_manifest
from viewer.recording import open_run
from viewer.scene import INTERACTION_SCALE

BUILTIN = "gait-td-7y-transparent"


class Still(Trajectory):
    """A constant pose (the child wants to stand still there)."""

    def __init__(self, pose):
        self.pose = np.asarray(pose, dtype=float)

    @property
    def time_span(self):
        return (0.0, math.inf)

    def _evaluate_array(self, times):
        n = times.size
        return TrajectorySample(np.tile(self.pose, (n, 1)), np.zeros((n, 6)), np.zeros((n, 6)))


@pytest.fixture(scope="module")
def short_run():
    """One second of the transparent built-in, Python loop."""
    scenario = load_scenario(BUILTIN)
    return scenario, scenario.run(duration=1.0, loop="python")


def test_recorded_interaction_wrench_is_the_harness_law_of_the_recorded_poses(short_run):
    scenario, result = short_run
    k = np.asarray(scenario.child.harness.stiffness)
    d = np.asarray(scenario.child.harness.damping)
    s = result.signals
    for i in range(0, result.time.size, 97):
        phi = k * (s["y"][i] - s["x"][i]) + d * (s["y_dot"][i] - s["x_dot"][i])  # pull on the platform
        wrench = np.linalg.solve(twist_map(s["x"][i]).T, phi)  # T^T w = phi, T from the test's own rotations
        np.testing.assert_allclose(-s["f_int"][i], wrench, rtol=1e-12, atol=1e-12)
    assert result.stable and result.loop == "python"
    assert np.abs(s["f_int"][:, :3]).max() > 0.01  # the harness is loaded


def test_coupled_bodies_balance_energy_with_the_powers_put_in():
    """E = platform (kinetic + gravity) + child kinetic + harness elastic; dE/dt = actuators + child's own
    effort - harness damping. Integrated over 0.1 s; the residual shrinks at RK4's order when h halves."""
    plant = Mechanism.paper()
    child = ChildParameters(strength=0.7, sag=(0.003, -0.002, 0.001, 0.02, -0.01, 0.015))
    gait = measured_gait("free", 7, ramp_strides=0.0)
    coupling = ChildCoupling(child, gait, HarnessParameters())
    tau = plant.inverse_dynamics(HOME, np.zeros(6), np.zeros(6)) + np.array([3.0, -2.0, 1.0, 0.0, 2.0, -1.0])

    def residual(h: float) -> float:
        n = int(round(0.1 / h))
        wanted = WantedGait.over(coupling, n, h)
        x, x_dot = HOME.copy(), np.zeros(6)
        y, y_dot = wanted.samples.x[0] + 0.002, wanted.samples.x_dot[0]

        def energy(x, x_dot, y, y_dot):
            return (plant.kinetic_energy(x, x_dot) + plant.potential_energy(x)
                    + 0.5 * float(np.dot(child.mass_vector * y_dot, y_dot)) + coupling.harness.energy(x, y))

        def power(k, x, x_dot, y, y_dot):
            s, yw, yw_dot, yw_ddot = wanted.stage(2 * k)
            own = child.own_force(s, y, y_dot, yw, yw_dot, yw_ddot)
            return (float(tau @ plant.slider_velocities(x, x_dot)) + float(own @ y_dot)
                    - coupling.harness.dissipation(x_dot, y_dot))

        e0, powers = energy(x, x_dot, y, y_dot), [power(0, x, x_dot, y, y_dot)]
        for k in range(n):
            x, x_dot, y, y_dot = coupled_step(plant, coupling, wanted, k, x, x_dot, y, y_dot, tau, np.zeros(6), h)
            powers.append(power(k + 1, x, x_dot, y, y_dot))
        p = np.array(powers)  # Simpson's rule on the samples (n even)
        work = h / 3 * (p[0] + p[-1] + 4 * p[1:-1:2].sum() + 2 * p[2:-1:2].sum())
        return abs(energy(x, x_dot, y, y_dot) - e0 - work), abs(work)

    coarse, scale = residual(2e-4)
    fine, _ = residual(1e-4)
    assert scale > 1e-3  # energy flows
    assert coarse < 1e-6 * max(1.0, scale)
    assert fine < coarse / 8  # 4th order: 16x in theory


def test_child_alone_walks_its_gait_and_sags_as_documented():
    gait = measured_gait("free", 7, ramp_strides=0.0)
    h, n = 1e-3, 2000
    strong = ChildCoupling(ChildParameters(), gait)
    wanted = WantedGait.over(strong, n, h)
    y, y_dot = wanted.samples.x[0].copy(), wanted.samples.x_dot[0].copy()
    for k in range(n):
        y, y_dot = free_child_step(strong.child, wanted, k, y, y_dot, h)
    np.testing.assert_allclose(y, wanted.samples.x[-1], atol=1e-9)  # feed-forward + PD: exact tracking
    sag = np.array([0.0, -0.01, 0.0, 0.1, 0.0, -0.05])
    for strength in (0.5, 0.8):
        weak = ChildCoupling(ChildParameters(strength=strength, sag=tuple(sag)), Still(HOME))
        wanted = WantedGait.over(weak, n, h)
        y, y_dot = HOME.copy(), np.zeros(6)
        for k in range(n):
            y, y_dot = free_child_step(weak.child, wanted, k, y, y_dot, h)
        np.testing.assert_allclose(y - HOME, (1 - strength) / strength * sag, atol=1e-6)  # the static deviation


def test_force_sensor_noise_and_bandwidth():
    params = ForceSensorParameters(force_noise_std=0.0, moment_noise_std=0.0, cutoff=50.0)
    sensor = ForceSensor(params, 1e-3)
    first = sensor.measure(np.zeros(6))
    readings = [sensor.measure(np.ones(6)) for _ in range(10)]
    a = 1 - math.exp(-2 * math.pi * 50.0 * 1e-3)
    np.testing.assert_allclose(first, 0.0)
    np.testing.assert_allclose(readings[-1], 1 - (1 - a) ** 10, rtol=1e-12)
    noisy = ForceSensor(ForceSensorParameters(force_noise_std=0.2, moment_noise_std=0.01, cutoff=1e6), 1e-3)
    samples = np.array([noisy.measure(np.zeros(6)) for _ in range(4000)])
    np.testing.assert_allclose(samples.std(axis=0), [0.2] * 3 + [0.01] * 3, rtol=0.06)


def test_cadence_change_clock_is_smooth_and_reaches_the_new_cadence():
    clock = CadenceChange(1.0, 5.0, 1.2, blend=1.0)
    t = np.linspace(0.0, 9.0, 9001)
    phi, rate, change = clock.phase(t)
    np.testing.assert_allclose(rate[t < 5], 1.0)
    np.testing.assert_allclose(rate[t > 6], 1.2)
    np.testing.assert_allclose(np.gradient(phi, t)[1:-1], rate[1:-1], atol=1e-6)
    np.testing.assert_allclose(np.gradient(rate, t)[1:-1], change[1:-1], atol=1e-3)
    assert phi[-1] == pytest.approx(5.0 + 0.5 * 1.0 * 0.2 + 1.0 + 1.2 * 3.0)


def test_phase_estimator_locks_onto_a_cadence_change():
    gait = measured_gait("free", 7, ramp_strides=0.0)
    child = gait.with_clock(CadenceChange(gait.stride_time, 10.0, 1.2))
    h = 2e-3
    t = np.arange(0.0, 20.0, h)
    signal = child.evaluate(t).x - gait.mean
    truth = child.phase(t)[0]
    estimator = PhaseEstimator(gait.cycle, 1 / gait.stride_time, 0.5)
    estimator.phase = 0.08  # starts off by 8 % of the cycle
    errors = np.empty(t.size)
    for k in range(t.size):
        errors[k] = (estimator.phase - truth[k] + 0.5) % 1.0 - 0.5
        estimator.update(signal[k], 1.0, h)
    three_strides = 3 * gait.stride_time
    assert np.abs(errors[(t > three_strides) & (t < 10.0)]).max() < 0.01
    after = t > 10.0 + three_strides / 1.2
    assert np.abs(errors[after]).max() < 0.03
    assert estimator.frequency == pytest.approx(1.2 / gait.stride_time, rel=1e-3)


def test_transparent_admittance_and_assist_gain_follow_their_laws():
    gait = measured_gait("free", 7)
    h = 1e-3
    params = AssistanceParameters(mode="transparent")
    assistance = Assistance(params, gait, np.full(6, 5000.0), h, HOME, np.zeros(6))
    push = np.array([1.0, 0.0, 0.0, 0.0, 0.01, 0.0])
    normative = None  # not read by the transparent mode
    for _ in range(5000):
        ref = assistance.reference(normative, HOME, push)
    np.testing.assert_allclose(ref.x_d_dot, push / np.asarray(params.admittance_damping), rtol=1e-6)
    aan = AssistanceParameters(mode="assist-as-needed", gain_initial=0.5, forgetting=0.8)
    assistance = Assistance(aan, gait, np.full(6, 5000.0), h, HOME, np.zeros(6))
    stride = int(round(gait.stride_time / h))
    sample = gait.evaluate(0.0)
    on_path = Reference(sample.x, sample.x_dot, sample.x_ddot)
    for _ in range(stride):
        assistance.reference(on_path, on_path.x_d, np.zeros(6))  # no error: the gain only forgets
    assert assistance.gain == pytest.approx(0.5 * math.exp(-(1 - 0.8)), rel=1e-3)


def _variant(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new)


def test_interaction_force_limit_trips_with_its_reason_when_the_harness_is_ten_times_stiffer():
    scenario = load_scenario(BUILTIN)
    text = _variant(scenario.text, 'mode = "transparent"', 'mode = "position"')
    text = _variant(text, "stiffness = [5000.0, 5000.0, 5000.0, 150.0, 150.0, 150.0]",
                    "stiffness = [50000.0, 50000.0, 50000.0, 1500.0, 1500.0, 1500.0]")
    stiff = Scenario.from_text(text, "stiff.toml")
    result = stiff.run(duration=2.5)
    event = result.supervisor_event
    assert event is not None and event.reason == "interaction"
    assert "interaction force" in event.message and event.value > 40.0 and event.limit == 40.0
    reading = np.linalg.norm(result.signals["f_meas"][:, :3], axis=1)
    first = int(np.argmax(reading > 40.0))
    assert result.time[first] == event.time  # the first sample beyond the limit


def test_child_runs_refuse_what_they_do_not_support():
    scenario = load_scenario(BUILTIN)
    with pytest.raises(ScenarioError, match=r"'assistance'.*needs a \[child\]"):
        Scenario.from_text('duration = 1.0\n[trajectory]\nkind = "gait"\n[assistance]\nmode = "transparent"\n')
    with pytest.raises(ScenarioError, match="takes steps of at most 0.001 s, got 0.002 s"):
        apply_values(scenario, {"simulation.step": 0.002})
    with pytest.raises(ScenarioError, match="assistance mode must be one of"):
        Scenario.from_text(_variant(scenario.text, 'mode = "transparent"', 'mode = "free"'))


def test_results_folder_and_viewer_show_the_interaction(tmp_path, short_run):
    """The results folder of a child run has the interaction figure and metrics; the viewer draws the
    interaction force on the child as an arrow from the platform centre, the exact recorded sample."""
    scenario, result = short_run
    folder = tmp_path / "child"
    metrics = save_run(folder, scenario.with_overrides(duration=1.0), result)
    assert (folder / "interaction.png").stat().st_size > 10_000
    assert metrics["interaction_force_peak_N"] == pytest.approx(np.linalg.norm(result.signals["f_int"][:, :3], axis=1).max())
    back = load_results(folder)
    np.testing.assert_array_equal(back.signals["f_int"], result.signals["f_int"])
    app = ViewerApp([open_run(folder)], load_meshes(read_manifest(DEFAULT_MANIFEST)), port=0, step=1e-3)
    try:
        session = app.open_session()
        session.seek(0.5)
        session.player.settle()  # the player shows the sample from its own thread
        k = int(np.argmin(np.abs(result.time - 0.5)))
        arrow = session.scene.interaction_arrow
        expected = [result.signals["x"][k, :3], result.signals["x"][k, :3] + INTERACTION_SCALE * result.signals["f_int"][k, :3]]
        np.testing.assert_allclose(arrow.points[0], expected, atol=1e-6)
        assert arrow.visible
    finally:
        app.close()


def test_a_sweep_over_an_assistance_key_records_the_interaction_metrics(tmp_path):
    text = ('name = "child"\nscenario = "gait-cp-7y-aan"\n[overrides]\nduration = 0.1\n'
            '[[axis]]\nkey = "harness.stiffness[1]"\nvalues = [2000.0, 8000.0]\n')
    outcome = run_sweep(sweep_from_text(text, "child.toml"), tmp_path, workers=1)
    rows = {row["harness.stiffness[1]"]: row for row in outcome.table.rows}
    assert outcome.run == 2 and outcome.failed == 0
    for stiffness, row in rows.items():
        direct = load_scenario("gait-cp-7y-aan").with_overrides(duration=0.1)
        data = {**direct.data, "harness": {**direct.data["harness"],
                                           "stiffness": [stiffness, *direct.data["harness"]["stiffness"][1:]]}}
        alone = interaction_metrics(Scenario(data).run(duration=0.1), Scenario(data).child)
        assert row["status"] == "ok" and row["interaction_force_rms_N"] == alone["interaction_force_rms_N"]
    assert rows[2000.0]["interaction_force_rms_N"] != rows[8000.0]["interaction_force_rms_N"]
