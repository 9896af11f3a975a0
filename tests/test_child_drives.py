"""The drives with the child in the loop (pus6.interaction.coupled.coupled_drive_step, pus6.sim.child_loop;
docs/assistance.md, "Drives with the child"): ideal drives give the run without drives to the bit, the
coupled bodies under the drives balance their energy at RK4's order, and what is not supported is refused."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import tomllib

from pus6 import Mechanism
from pus6._config import dumps
from pus6.errors import InputError, ScenarioError
from pus6.hardware import Actuation
from pus6.hardware.actuation import Drives
from pus6.inputs.gait_measured import measured_gait
from pus6.interaction import ChildCoupling, ChildParameters, HarnessParameters
from pus6.interaction.coupled import WantedGait, coupled_drive_step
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
    assert driven.loop == "python" and driven.stable and plain.stable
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
    wanted = WantedGait.over(coupling, n, h)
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
        x, x_dot, y, y_dot = coupled_drive_step(plant, coupling, drives, k, h, x, x_dot, y, y_dot, command,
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


def test_the_supervisor_keeps_the_sliders_off_their_end_stops_and_without_it_an_end_stop_ends_the_run():
    # in its first 0.3 s sliders 4 and 5 move from 115.2 mm to about 115.5 and 115.7 mm
    stroke = {**SHORT, **DRIVES, "actuation.stroke_max": 0.1154}
    supervised = apply_values(load_scenario("gait-td-7y-transparent"), stroke).run()
    assert supervised.stable and supervised.supervisor_event.reason == "stroke", supervised.supervisor_event
    assert (supervised.signals["d"] < 0.1154).all()
    data = tomllib.loads((BUILTIN_DIR / "gait-td-7y-transparent.toml").read_text(encoding="utf-8"))
    data.pop("supervisor")
    alone = apply_values(Scenario.from_text(dumps(data)), stroke).run()
    assert not alone.stable and "end stop" in alone.failure, alone.failure


def test_the_compiled_loop_and_the_drives_own_stop_are_refused_with_the_child_naming_why():
    driven = apply_values(load_scenario("gait-td-7y-transparent"), {**SHORT, **DRIVES})
    with pytest.raises(InputError, match="drives with the child in the loop"):
        driven.run(loop="compiled")
    with pytest.raises(ScenarioError, match="safe_stop"):
        apply_values(load_scenario("gait-td-7y-transparent"), {**SHORT, **DRIVES, "actuation.safe_stop": "always"})
