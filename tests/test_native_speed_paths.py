"""The faster paths of the native FMUs give the same results: pus6's C loop master
(benchmarks/c_loop_master.c) equals pus6's fmpy master bit for bit, the plant's outputs
computed per group when read are never stale, and the generated functions that do less work
(the pose checks' condition bound from the Gram matrix, both acceleration starts from one
surface) give what the kernels give.

The speed itself is measured in benchmarks/bench_native_fmu.py, not here.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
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
ROOT = Path(__file__).resolve().parent.parent

#: Run with NUMBA_DISABLE_JIT=1 (the symbolic kernels): the two lighter generated functions against the kernels.
_LIGHTER_FUNCTIONS = """
import json
import casadi
import numpy as np
from pus6.codegen.controller import _acceleration_starts, _function
from pus6.codegen.symbolic import function, symbolic_kernels, symbols, vector
from pus6.control import kernels
from pus6.model.conditioning import condition_bound
from pus6.model.small_linalg import frobenius_norm, inverse

rng = np.random.default_rng(26)
a_sym, a = symbols("A", 36)
with symbolic_kernels():
    bound = condition_bound(a.reshape(6, 6), 1.0)
    by_inverse = frobenius_norm(a.reshape(6, 6)) * frobenius_norm(inverse(a.reshape(6, 6)))
gram = function("gram_bound", [a_sym], [vector(bound)], ["A"], ["bound"])
eliminated = function("inverse_bound", [a_sym], [vector(by_inverse)], ["A"], ["bound"])
worst = 0.0
for _ in range(300):
    u, _r = np.linalg.qr(rng.normal(size=(6, 6)))
    v, _r = np.linalg.qr(rng.normal(size=(6, 6)))
    A = u @ np.diag(np.geomspace(1.0, 10.0 ** rng.uniform(0, 2.7), 6)) @ v.T
    expected = np.linalg.norm(A) * np.linalg.norm(np.linalg.inv(A))  # numpy's, not pus6's
    worst = max(worst, abs(float(gram(A.ravel())) - expected) / expected)
singular = np.outer(np.arange(1.0, 7.0), np.ones(6))
starts = _function("acceleration_starts", dict.fromkeys(("e1", "e2", "h", "target", "target2", "r1", "r2", "phi1",
                                                          "phi2"), 1), _acceleration_starts)
equal = True
for _ in range(300):
    e1, e2, t1, t2 = rng.normal(0.0, 1e-3, 4)
    gains = (rng.uniform(0.5, 3.0), rng.uniform(0.02, 0.2), rng.uniform(1.6, 2.5), rng.uniform(1.001, 1.5))
    got = [float(value) for value in starts(e1, e2, 1e-3, t1, t2, *gains)]
    want = [*kernels.acceleration_start(e1, e2, 1e-3, t1, *gains), *kernels.acceleration_start(e1, e2, 1e-3, t2, *gains)]
    equal &= np.array_equal(np.array(got), np.array(want, dtype=float))
ops = [starts.instruction_id(k) for k in range(starts.n_instructions())]
print(json.dumps({"worst": worst, "singular": float(gram(singular.ravel())), "gram_operations": gram.n_instructions(),
                  "inverse_operations": eliminated.n_instructions(),
                  "starts_equal": bool(equal), "starts_powers": ops.count(casadi.OP_POW)}))
"""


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


@pytest.fixture(scope="module")
def lighter_functions() -> dict:
    """What :data:`_LIGHTER_FUNCTIONS` finds (a subprocess: the symbolic kernels need numba's JIT off)."""
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", _LIGHTER_FUNCTIONS], check=True, env=env, cwd=ROOT,
                          capture_output=True, text=True)
    return json.loads(done.stdout.splitlines()[-1])


def test_pose_check_bound_from_the_gram_matrix_is_the_condition_bound(lighter_functions):
    """The plant's pose checks take ||J~||_F ||J~^-1||_F from one Cholesky factorisation of J~^T J~
    (pus6.model.conditioning.condition_bound), not from the inverse by elimination: the same bound as numpy's
    norms of the matrix and of its inverse up to rounding for condition numbers up to 500 (the checks trust it
    alone below half the limit of 1000), NaN for a singular matrix, in a fraction of the operations."""
    assert lighter_functions["worst"] <= 1e-10
    assert lighter_functions["singular"] != lighter_functions["singular"]  # NaN: kappa itself decides
    assert lighter_functions["gram_operations"] < 0.5 * lighter_functions["inverse_operations"]


def test_both_acceleration_starts_share_one_surface(lighter_functions):
    """The controller's acceleration_starts gives pus6.control.kernels.acceleration_start for both targets bit
    for bit, with the two powers of the surface at w = 0 computed once (not four)."""
    assert lighter_functions["starts_equal"]
    assert lighter_functions["starts_powers"] == 2
