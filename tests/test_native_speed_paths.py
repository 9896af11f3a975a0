"""The faster paths of the native FMUs give the same results: pus6's C loop master
(benchmarks/c_loop_master.c) equals pus6's fmpy master bit for bit, and the plant's outputs
computed per group when read are never stale.

The speed itself is measured in benchmarks/bench_native_fmu.py, not here.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from native_tools import Instance

from pus6 import Mechanism
from pus6.fmi import cosimulate
from pus6.scenario import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from c_loop_master import build_c_loop_master, run_c_loop  # noqa: E402

HOME = [0.0, 0.42, 0.0, 0.0, 0.0, 0.0]


def _names(name: str) -> list[str]:
    return [f"{name}[{i}]" for i in range(1, 7)]


@pytest.fixture(scope="module")
def c_master(tmp_path_factory):
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc")
    return build_c_loop_master(tmp_path_factory.mktemp("c_master"))


@pytest.mark.parametrize("extra", [None, {"plant": {"max_step": 2.5e-4}}])
def test_c_master_equals_pus6_master_bit_for_bit(native_fmu_dir, c_master, extra):
    scenario = load_scenario("paper-case2")
    c_run = run_c_loop(c_master, native_fmu_dir, scenario, 2.0, 1e-3, parameters=extra)
    fmpy_run = cosimulate(scenario, duration=2.0, fmu_dir=native_fmu_dir, parameters=extra)
    assert not c_run.failure and fmpy_run.stable
    np.testing.assert_array_equal(c_run.time, fmpy_run.time)
    for name, values in fmpy_run.signals.items():
        np.testing.assert_array_equal(c_run.signals[name], values, err_msg=name)
    assert np.abs(c_run.signals["x"] - c_run.signals["x_d"]).max() > 1e-6, "the loop must track with an error"


def test_c_master_stops_at_divergence_like_pus6_master(native_fmu_dir, c_master):
    scenario = load_scenario("paper-case1")
    c_run = run_c_loop(c_master, native_fmu_dir, scenario, 0.5, 1e-3, divergence_limit=3e-6)
    fmpy_run = cosimulate(scenario, duration=0.5, fmu_dir=native_fmu_dir, divergence_limit=3e-6)
    assert not fmpy_run.stable and "divergence limit" in fmpy_run.failure and "divergence limit" in c_run.failure
    assert 1 < len(c_run.time) == len(fmpy_run.time) < 500
    np.testing.assert_array_equal(c_run.signals["x"], fmpy_run.signals["x"])


def test_plant_output_groups_follow_every_new_input(native_fmu_dir):
    """Each group (d_dot, dq, jacobian_condition) is recomputed after any set or step, whichever
    group was read before: the values equal those of a fresh instance read in one call."""
    hold = Mechanism.paper().with_model_error(0.05, 0.05, 0.05).inverse_dynamics(HOME, np.zeros(6), np.zeros(6))
    first, second = Instance(native_fmu_dir / "Pus6Plant.fmu", "a"), Instance(native_fmu_dir / "Pus6Plant.fmu", "b")
    try:
        for unit in (first, second):
            unit.initialise({"eps_M": 0.05, "eps_C": 0.05, "eps_G": 0.05})
        everything = [*_names("d_dot"), *_names("dq"), "jacobian_condition"]
        for k, scale in enumerate((1.0, 1.3, 0.7)):
            tau = dict(zip(_names("tau"), map(float, hold * scale)))
            first.set(tau)
            second.set(tau)
            if k % 2:  # read the groups one by one, in a different order each time
                parts = first.get("jacobian_condition") + first.get(*_names("dq"))
                parts = first.get(*_names("d_dot")) + parts[1:] + parts[:1]
            else:
                parts = first.get(*_names("dq"))
                parts = first.get(*_names("d_dot")) + parts + first.get("jacobian_condition")
            assert parts == second.get(*everything), k
            for unit in (first, second):
                unit.slave.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
            assert first.get(*_names("dq")) + first.get(*_names("d_dot")) == second.get(*_names("dq"), *_names("d_dot"))
        assert np.abs(np.array(first.get(*_names("d_dot")))).max() > 0, "the platform must move"
    finally:
        first.close()
        second.close()
