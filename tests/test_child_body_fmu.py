"""The child's body in the plant FMU by parameters and inputs (``child_body = 1``, docs/fmu.md): both kinds,
native and pythonfmu, step platform and child as pus6's own coupled step does, bit for bit, and refuse what
they cannot do, naming it."""

from __future__ import annotations

import re

import numpy as np
import pytest
from instance_io import get_values, open_instance, set_values

from pus6 import Mechanism, MechanismParameters
from pus6.control import lumped_uncertainty
from pus6.fmi.instance import CoSimulationError, FmuInstance
from pus6.interaction import kernels as interaction_kernels
from pus6.interaction.coupled import BODY_ARRAYS, WantedGait, coupled_step
from pus6.scenario import load_scenario
from pus6.tables import indexed_names

STEP, STEPS = 1e-3, 150


@pytest.fixture(params=["native", "python"])
def plant_path(request):
    folder = request.getfixturevalue("native_fmu_dir" if request.param == "native" else "python_fmu_dir")
    return folder / "Pus6Plant.fmu"


def _child():
    setup = load_scenario("gait-td-7y-transparent").with_overrides(duration=STEPS * STEP).cosimulation_setup(STEP)
    return setup, setup.child, WantedGait.over(setup.child, STEPS, STEP)


def _wanted_inputs(wanted: WantedGait, k: int) -> dict[str, float]:
    stages, strength = wanted.step(k)
    values = {}
    for q, name in enumerate(("pose", "rate", "acceleration")):
        names = [f"child_wanted_{name}[{j + 1},{i + 1}]" for j in range(3) for i in range(6)]
        values |= dict(zip(names, stages[:, q, :].ravel().tolist()))
    return values | dict(zip(indexed_names("child_strength", 3), strength.tolist()))


def _open(path, parameters: dict) -> FmuInstance:
    return open_instance(path, "plant", parameters)


def _get(unit: FmuInstance, name: str) -> np.ndarray:
    return get_values(unit, indexed_names(name))


def test_the_plant_steps_platform_and_child_as_pus6s_coupled_step(plant_path):
    setup, coupling, wanted = _child()
    body = dict(zip(BODY_ARRAYS, coupling.kernel_arguments()))
    parameters = {"child_body": 1, **{n: v for name, a in body.items() for n, v in zip(indexed_names(name), a)},
                  **dict(zip(indexed_names("x0"), map(float, setup.x0)))}
    plant = Mechanism(MechanismParameters.paper())
    exact = plant.kernel_data().exact
    rng = np.random.default_rng(7)
    taus = 40.0 + 5.0 * rng.standard_normal((STEPS, 6))  # about the holding forces, varied
    wrenches = np.zeros((STEPS, 6))
    wrenches[:, 0] = 3.0 * rng.standard_normal(STEPS)
    unit = _open(plant_path, parameters | _wanted_inputs(wanted, 0))
    try:
        unit.initialise(0.0)
        x, x_dot = np.array(setup.x0, dtype=float), np.zeros(6)
        y, y_dot = wanted.samples.x[0].copy(), wanted.samples.x_dot[0].copy()
        for k in range(STEPS):
            set_values(unit, {**dict(zip(indexed_names("tau"), taus[k])), **dict(zip(indexed_names("wrench"), wrenches[k]))})
            # dq under the inputs: the harness's wrench is part of the external wrench
            phi = interaction_kernels.harness_force(x, x_dot, y, y_dot, coupling.harness.k, coupling.harness.d)
            total = wrenches[k] + interaction_kernels.platform_wrench(x, phi, exact)
            x_ddot = plant.forward_dynamics(x, x_dot, taus[k], total)
            np.testing.assert_array_equal(_get(unit, "dq"), lumped_uncertainty(plant, plant, x, x_dot, x_ddot, total))
            set_values(unit, _wanted_inputs(wanted, k))
            unit.step(k * STEP, STEP)
            x, x_dot, y, y_dot = coupled_step(plant, coupling, wanted, k, x, x_dot, y, y_dot, taus[k], wrenches[k], STEP)
            for name, value in (("x", x), ("x_dot", x_dot), ("y", y), ("y_dot", y_dot)):
                np.testing.assert_array_equal(_get(unit, name), value, err_msg=f"{name} after step {k}")
        assert np.abs(y - x).max() > 1e-4  # the child pulls the platform: the harness is stretched
    finally:
        unit.close()


@pytest.mark.parametrize(("change", "words"), [
    ({"child_mass[4]": 0.0}, "child_mass[4] must be positive and finite, got 0"),
    ({"harness_damping[2]": -1.0}, "harness_damping[2] must be non-negative and finite, got -1"),
    ({"child_body": 2}, "child_body must be 0 (no child) or 1"),
    ({"drives": 1}, "child_body = 1 goes with drives = 0"),
])
def test_bad_child_parameters_are_refused_naming_them(plant_path, change, words):
    unit = _open(plant_path, {"child_body": 1, **change})
    try:
        with pytest.raises(CoSimulationError, match=re.escape(words)):
            unit.initialise(0.0)
    finally:
        unit.close()


def test_a_step_longer_than_max_step_is_refused(plant_path):
    setup, _, wanted = _child()
    unit = _open(plant_path, {"child_body": 1, **dict(zip(indexed_names("x0"), map(float, setup.x0)))}
                 | _wanted_inputs(wanted, 0))
    try:
        unit.initialise(0.0)
        with pytest.raises(CoSimulationError, match="must be <= max_step"):
            unit.step(0.0, 2e-3)
    finally:
        unit.close()
