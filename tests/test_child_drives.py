"""The drives with the child in the loop (pus6.interaction.coupled.coupled_drive_step, pus6.sim.child_loop;
docs/assistance.md, "Drives with the child"): ideal drives give the run without drives to the bit, the
coupled bodies under the drives balance their energy at RK4's order, the compiled loop runs them bit for bit as the
Python loop, and the drives' own stop brakes the platform while the child walks on."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest
import tomllib

from pus6 import Mechanism
from pus6._config import dumps
from pus6.hardware import Actuation
from pus6.hardware import actuation_kernels as drive_kernels
from pus6.hardware.actuation import Drives
from pus6.inputs.gait_measured import measured_gait
from pus6.interaction import ChildCoupling, ChildParameters, HarnessParameters
from pus6.interaction.coupled import SubstepGait, WantedGait, coupled_drive_step
from pus6.scenario import BUILTIN_DIR, Scenario, load_scenario
from pus6.sweeps.spec import apply_values
from tests.conftest import HOME

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "studies"))
from child_drives import example_drives

#: The example drives of docs/actuation.md: gait-td-7y's [actuation] table.
DRIVES = example_drives()
SHORT = {"duration": 0.3}


def test_ideal_drives_with_the_child_give_the_run_without_drives_bit_for_bit():
    # no limit, no lag, no friction: one substep per 1-ms sample, the drives' force is the command, the
    # child's wanted gait is evaluated at the same times
    plain = apply_values(load_scenario("gait-td-7y-transparent"), SHORT).run(loop="python")
    ideal = apply_values(load_scenario("gait-td-7y-transparent"), {**SHORT, "actuation.speed_limit_gain": 2000.0})
    assert ideal.actuation is not None
    driven = ideal.run()
    assert driven.loop == "compiled" and driven.stable and plain.stable
    for name, values in plain.signals.items():
        if name != "dq":
            assert np.array_equal(driven.signals[name], values), name
    # the lumped uncertainty is computed another way under drives (the plant's acceleration under their net
    # force minus the model's under the command, pus6.hardware.actuation.sample_uncertainty): the same to rounding
    np.testing.assert_allclose(driven.signals["dq"], plain.signals["dq"], rtol=1e-9, atol=1e-9)
    assert np.array_equal(driven.signals["tau_applied"], driven.signals["tau"])


def test_the_example_drives_change_what_the_child_feels_and_record_their_signals():
    plain = apply_values(load_scenario("gait-td-7y-transparent"), SHORT).run()
    driven = apply_values(load_scenario("gait-td-7y-transparent"), {**SHORT, **DRIVES}).run()
    assert driven.stable, driven.failure
    signals = driven.signals
    assert not np.array_equal(signals["f_int"], plain.signals["f_int"])
    assert (np.abs(signals["tau_applied"]) <= 300.0).all()
    # the rail friction opposes the sliders' motion and dissipates energy
    assert (signals["friction"] * signals["d_dot"] <= 0.0).all()
    assert (np.diff(signals["friction_loss"].sum(axis=1)) >= -1e-15).all() and signals["friction_loss"][-1].sum() > 0
    # the rail friction is the regularised Coulomb plus viscous law of the drives (second computation here)
    actuation = apply_values(load_scenario("gait-td-7y-transparent"), {**SHORT, **DRIVES}).actuation
    expected = -(actuation.coulomb_friction * np.tanh(signals["d_dot"] / actuation.friction_velocity)
                 + actuation.viscous_friction * signals["d_dot"])
    np.testing.assert_allclose(signals["friction"], expected, rtol=1e-12, atol=1e-12)
    # what the plant felt besides the drives is the harness's wrench (no disturbance in this scenario)
    np.testing.assert_allclose(signals["wrench"], -signals["f_int"], rtol=1e-12, atol=1e-12)


def _residual(h: float) -> tuple[float, float]:
    """|E(end) - E(0) - the work put in| over 0.1 s of the coupled bodies under the drives (the drives' work
    and friction loss as the kernel integrates them, the child's effort and the harness's damping by Simpson's
    rule on the samples), and the size of that work (J). The friction's velocity scale is 20 mm/s, so that
    its stiffness near rest (the platform starts at rest) is resolved at both steps and the residual
    falls at RK4's order."""
    plant = Mechanism.paper()
    child = ChildParameters(strength=0.7, sag=(0.003, -0.002, 0.001, 0.02, -0.01, 0.015))
    coupling = ChildCoupling(child, measured_gait("free", 7, ramp_strides=0.0), HarnessParameters())
    actuation = Actuation(current_loop_bandwidth=300.0, coulomb_friction=5.0, viscous_friction=20.0,
                          friction_velocity=2e-2)
    drives = Drives(plant, actuation, h, substeps=2)
    tau = plant.inverse_dynamics(HOME, np.zeros(6), np.zeros(6)) + np.array([3.0, -2.0, 1.0, 0.0, 2.0, -1.0])
    n = int(round(0.1 / h))
    wanted, grid = WantedGait.over(coupling, n, h), SubstepGait(coupling, n, h)
    x, x_dot = HOME.copy(), np.zeros(6)
    y, y_dot = wanted.samples.x[0] + 0.002, wanted.samples.x_dot[0]
    drives.at_sample(x, x_dot, tau)  # starts the drives: the current loop delivers the command

    def energy(x, x_dot, y, y_dot):
        return (plant.kinetic_energy(x, x_dot) + plant.potential_energy(x)
                + 0.5 * float(np.dot(child.mass_vector * y_dot, y_dot)) + coupling.harness.energy(x, y))

    def power(k, x, x_dot, y, y_dot):
        s, yw, yw_dot, yw_ddot = wanted.stage(2 * k)
        return float(child.own_force(s, y, y_dot, yw, yw_dot, yw_ddot) @ y_dot) - coupling.harness.dissipation(x_dot,
                                                                                                                y_dot)

    e0, powers = energy(x, x_dot, y, y_dot), [power(0, x, x_dot, y, y_dot)]
    for k in range(n):  # a command that changes at every sample: the current loop lags behind it
        command = tau + 2.0 * np.sin(2 * np.pi * 5.0 * k * h)
        x, x_dot, y, y_dot = coupled_drive_step(plant, coupling, drives, grid, k, h, x, x_dot, y, y_dot, command,
                                                np.zeros(6))
        powers.append(power(k + 1, x, x_dot, y, y_dot))
    p = np.array(powers)
    child_work = h / 3 * (p[0] + p[-1] + 4 * p[1:-1:2].sum() + 2 * p[2:-1:2].sum())
    drive_work = float(drives.state.work.sum() - drives.state.loss.sum())
    assert drives.state.loss.sum() > 0.0
    return abs(energy(x, x_dot, y, y_dot) - e0 - drive_work - child_work), abs(drive_work) + abs(child_work)


def test_coupled_bodies_under_the_drives_balance_energy_at_fourth_order():
    coarse, scale = _residual(2e-4)
    fine, _ = _residual(1e-4)
    assert scale > 1e-3  # energy flows
    assert coarse < 1e-6 * max(1.0, scale), coarse
    assert fine < coarse / 8, (fine, coarse)  # 4th order: 16x in theory


def _unsupervised(name: str) -> Scenario:
    """The built-in ``name`` without its ``[supervisor]`` table."""
    data = tomllib.loads((BUILTIN_DIR / f"{name}.toml").read_text(encoding="utf-8"))
    data.pop("supervisor")
    return Scenario.from_text(dumps(data))


def test_the_supervisor_keeps_the_sliders_off_their_end_stops_and_without_it_an_end_stop_ends_the_run():
    # in its first 0.3 s sliders 4 and 5 move from 115.2 mm to about 115.5 and 115.7 mm
    stroke = {**SHORT, **DRIVES, "actuation.stroke_max": 0.1154}
    supervised = apply_values(load_scenario("gait-td-7y-transparent"), stroke).run()
    assert supervised.stable and supervised.supervisor_event.reason == "stroke", supervised.supervisor_event
    assert (supervised.signals["d"] < 0.1154).all()
    alone = apply_values(_unsupervised("gait-td-7y-transparent"), stroke).run()
    assert not alone.stable and "end stop" in alone.failure, alone.failure


def _same_run(compiled, python) -> None:
    """The two results of one scenario are the same run: outcome, supervisor's event, every signal to the bit."""
    assert compiled.loop == "compiled" and python.loop == "python"
    assert (compiled.stable, compiled.failure) == (python.stable, python.failure)
    events = (compiled.supervisor_event, python.supervisor_event)
    assert (events[0] is None) == (events[1] is None)
    if events[0] is not None:  # field by field: a limit may be NaN (an e-stop has none)
        for field in dataclasses.fields(events[0]):
            mine, theirs = (getattr(event, field.name) for event in events)
            assert mine == theirs or np.array_equal(mine, theirs, equal_nan=True), field.name
    assert np.array_equal(compiled.time, python.time)
    assert compiled.signals.keys() == python.signals.keys()
    for name, values in python.signals.items():
        assert np.array_equal(compiled.signals[name], values, equal_nan=True), name


#: 0.6 s: the wanted gait's grid spans two of SubstepGait's blocks of 500 samples.
LONGER = {"duration": 0.6}


@pytest.mark.parametrize(("name", "overrides", "ends"), [
    ("gait-td-7y-transparent", {}, "completes"),
    ("gait-cp-7y-aan", {}, "diverges"),  # at 0.133 s: the compiled loop hands the sample over, the Python loop words it
    ("gait-td-7y-speedup", {"actuation.friction_compensation": 0.8}, "completes"),
    ("gait-td-7y-transparent", {"actuation.stroke_max": 0.1154}, "trips"),  # the supervisor's stroke limit
])
def test_the_compiled_loop_runs_the_drives_with_the_child_bit_for_bit_as_the_python_loop(name, overrides, ends):
    scenario = apply_values(load_scenario(name), {**LONGER, **DRIVES, **overrides})
    compiled, python = scenario.run(loop="compiled"), scenario.run(loop="python")
    _same_run(compiled, python)
    assert scenario.run().loop == "compiled"  # what auto picks
    event = compiled.supervisor_event
    outcome = ("diverges" if "divergence limit" in compiled.failure else "trips" if event is not None
               and event.reason == "stroke" and compiled.stable else "completes" if compiled.stable and event is None
               else "other")
    assert outcome == ends, (compiled.failure, event)


def test_an_end_stop_under_the_drives_with_the_child_ends_both_loops_alike():
    scenario = apply_values(_unsupervised("gait-td-7y-transparent"), {**SHORT, **DRIVES, "actuation.stroke_max": 0.1154})
    compiled, python = scenario.run(loop="compiled"), scenario.run(loop="python")
    _same_run(compiled, python)
    assert "end stop" in compiled.failure, compiled.failure


def test_the_compiled_loop_follows_the_drives_substep_count_as_the_pose_changes_it():
    # a friction velocity scale that puts the pose's slider-space inertia m right at the boundary between 6 and 7
    # substeps (n = ceil(h F_c / (m v_s))): the count changes during the run, and the compiled loop stops its chunk
    # at each change for the wanted gait on the new grid (pus6.sim.compiled.child.REGRID)
    base = apply_values(load_scenario("gait-td-7y-transparent"), {**LONGER, **DRIVES})
    run = base.run(loop="compiled")
    kernel, actuation = base.plant().kernel_data(), base.actuation
    masses = [drive_kernels.slider_space_mass(np.ascontiguousarray(x), kernel.packed, kernel.exact, kernel.scale)
              for x in run.signals["x"]]
    scale = 1e-3 * actuation.coulomb_friction.max() / (6 * float(np.median(masses)))
    scenario = apply_values(base, {"actuation.friction_velocity": scale})
    compiled, python = scenario.run(loop="compiled"), scenario.run(loop="python")
    _same_run(compiled, python)
    arguments = scenario.actuation.kernel_arguments()
    counts = [drive_kernels.pose_substeps(np.ascontiguousarray(x), 1e-3, arguments, kernel.packed, kernel.exact,
                                          kernel.scale) for x in python.signals["x"]]
    assert set(counts) == {6, 7} and np.count_nonzero(np.diff(counts)) >= 2, np.unique(counts, return_counts=True)


def test_the_wanted_gait_on_the_substep_grid_is_the_gait_at_the_grid_times_whoever_reads_it():
    coupling = load_scenario("gait-td-7y-speedup").child
    h, n_samples, n = 1e-3, 1201, 3
    grid = SubstepGait(coupling, n_samples, h)
    wanted, strength = grid.span(n, 0, n_samples)
    times = np.arange(2 * n * n_samples + 1) * (h / (2 * n))
    samples = coupling.gait.evaluate(times)
    np.testing.assert_allclose(wanted[:, 0], samples.x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(wanted[:, 1], samples.x_dot, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(wanted[:, 2], samples.x_ddot, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(strength, coupling.child.strength_at(times))
    # one sample at a time (the Python loop), chunks across blocks (the compiled loop): the same values
    for k0, k1 in ((0, 1), (499, 500), (499, 501), (250, 1201), (1000, 1201), (1200, 1201)):
        part, part_strength = grid.span(n, k0, k1)
        assert part.shape == (2 * n * (k1 - k0) + 1, 3, 6)
        assert np.array_equal(part, wanted[2 * n * k0 : 2 * n * k1 + 1]), (k0, k1)
        assert np.array_equal(part_strength, strength[2 * n * k0 : 2 * n * k1 + 1])


@pytest.mark.parametrize("name", ["gait-td-7y-transparent", "gait-cp-7y-aan"])
def test_the_drives_own_stop_with_the_child_brakes_the_platform_while_the_child_walks_on_against_it(name):
    # an e-stop at 0.3 s with safe_stop = "always": the drives ramp the sliders to rest, then the brakes clamp them
    scenario = apply_values(load_scenario(name), {**LONGER, **DRIVES, "actuation.friction_compensation": 0.8,
                                                  "actuation.safe_stop": "always", "supervisor.estop_time": 0.3})
    compiled, python = scenario.run(loop="compiled"), scenario.run(loop="python")
    _same_run(compiled, python)
    assert compiled.stable and compiled.supervisor_event.reason == "estop", compiled.supervisor_event
    signals = compiled.signals
    held = np.flatnonzero((signals["d_dot"] == 0.0).all(axis=1) & (signals["tau_applied"] == 0.0).all(axis=1))
    assert held.size > 100 and np.array_equal(held, np.arange(held[0], compiled.time.size)), held  # to the end
    assert compiled.time[held[0]] > 0.3
    x = signals["x"][held]
    assert (x == x[0]).all() and (signals["x_dot"][held] == 0.0).all()  # the platform at rest, where it stopped
    assert np.ptp(signals["y"][held], axis=0).max() > 1e-4  # the child walks on, pulling on the harness
    # the brakes' reaction (recorded as the friction) holds the platform in static equilibrium against gravity and
    # the harness's wrench: its forward dynamics under them gives no acceleration (computed here, not by the loop)
    plant = scenario.plant()
    for k in held[:: max(1, held.size // 10)]:
        np.testing.assert_allclose(signals["wrench"][k], -signals["f_int"][k], rtol=1e-12, atol=1e-12)
        x_ddot = plant.forward_dynamics(signals["x"][k], np.zeros(6), signals["friction"][k], signals["wrench"][k])
        assert np.abs(x_ddot).max() < 1e-9, x_ddot
