"""The compiled loop's generated C kernels (pus6._native.kernels, pus6.codegen.loop): the same bits
as the numba kernels they are generated from, the same runs, and the numba kernels where no C
compiler is at hand."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from conftest import HOME, needs_system_package, random_poses, random_rates

from pus6._native import kernels as native
from pus6._native.kernels import native_kernels, unavailable_reason
from pus6.hardware import actuation_kernels
from pus6.interaction import kernels as interaction_kernels
from pus6.model import dynamics, kinematics
from pus6.scenario import load_scenario
from pus6.sim.compiled import c_call
from pus6.sim.simulation import SIGNALS
from pus6.sweeps.spec import apply_values

pytestmark = [needs_system_package("gcc"), needs_system_package("libc6-dev")]


@pytest.fixture(scope="module")
def kernels():
    built = native_kernels()
    assert built is not None, unavailable_reason()
    return built


def _mechanisms():
    """``(plant, model)`` as ``(packed, scale)`` and the Euler-rate map: both maps, and a plant with
    an unknown payload and modelling error."""
    base = load_scenario("paper-case1")
    heavy = apply_values(base, {"payload.mass": 30.0, "payload.known": False, "model_error.eps_M": 0.2,
                                "model_error.eps_C": -0.1})
    cases = [base, heavy, apply_values(base, {"mechanism.euler_rates": "paper"})]
    pairs = [(case.plant(), case.controller().model) for case in cases]
    kernels = [(p.kernel_data(), m.kernel_data()) for p, m in pairs]
    return [((p.packed, p.scale), (m.packed, m.scale), bool(p.exact)) for p, m in kernels]


@pytest.mark.parametrize("index", range(3))
def test_generated_kernels_equal_the_numba_kernels_bit_for_bit(kernels, index):
    (packed, scale), (model_packed, model_scale), exact = _mechanisms()[index]
    terms_address, step_address, record_address, _, rk4_address, _, _ = kernels.addresses(exact)
    rng = np.random.default_rng(index)
    buffers = c_call.call_buffers()
    ours, theirs = np.empty(dynamics.TWIST_TERMS_SIZE), np.empty(dynamics.TWIST_TERMS_SIZE)
    model_ours, model_theirs = np.empty(dynamics.TWIST_TERMS_SIZE), np.empty(dynamics.TWIST_TERMS_SIZE)
    for x, x_dot in zip(HOME + random_poses(rng, 200), random_rates(rng, 200)):
        tau, wrench = rng.normal(0.0, 200.0, 6), rng.normal(0.0, 5.0, 6)
        c_call.terms_into(terms_address, x, x_dot, packed, ours, buffers)
        terms = dynamics.twist_terms(x, x_dot, packed, exact, theirs)
        assert np.isfinite(theirs[: dynamics.TWIST_TERMS_RESULTS]).all()
        np.testing.assert_array_equal(ours[: dynamics.TWIST_TERMS_RESULTS], theirs[: dynamics.TWIST_TERMS_RESULTS])
        c_call.terms_into(terms_address, x, x_dot, model_packed, model_ours, buffers)
        model_terms = dynamics.twist_terms(x, x_dot, model_packed, exact, model_theirs)
        x_ddot = dynamics.acceleration_from_terms(terms, x, tau, wrench, exact, scale)
        dq = dynamics.uncertainty_from_terms(terms, model_terms, x, x_ddot, wrench, scale, model_scale, exact)
        assert np.isfinite(dq).all()
        record = c_call.record(record_address, ours, model_ours, x, tau, wrench, scale, model_scale, buffers)
        np.testing.assert_array_equal(record[0], x_ddot)
        np.testing.assert_array_equal(record[1], dq)
        x_next, x_dot_next = c_call.held_step(step_address, x, x_dot, x_ddot, tau, wrench, packed, scale, 1e-3, buffers)
        expected_x, expected_x_dot, failed = dynamics.integrate_held_from(
            x, x_dot, x_ddot, tau, wrench, packed, exact, scale, 1e-3, 1
        )
        assert not failed
        np.testing.assert_array_equal(x_next, expected_x)
        np.testing.assert_array_equal(x_dot_next, expected_x_dot)
        # The batch integrator's whole RK4 steps (loop_rk4_step), two of them, against numba's.
        by_c = dynamics.integrate_held_checked(x, x_dot, tau, wrench, packed, exact, scale, 2e-3, 2, 1e-6, 1e-6,
                                               rk4_address, buffers)
        by_numba = dynamics.integrate_held_checked(x, x_dot, tau, wrench, packed, exact, scale, 2e-3, 2, 1e-6, 1e-6,
                                                   0, buffers)
        assert by_c[2] and by_numba[2]
        np.testing.assert_array_equal(by_c[0], by_numba[0])
        np.testing.assert_array_equal(by_c[1], by_numba[1])


def _random_drive(rng):
    """``(T, F_max, v_max, K_v, F_c, b, v_s)``: no lag or a lag, speed limits finite and infinite, friction."""
    speed_limit = np.where(rng.random(6) < 0.5, np.inf, rng.uniform(0.01, 0.5, 6))
    return (float(rng.choice([0.0, 3e-4])), rng.uniform(50.0, 400.0, 6), speed_limit, float(rng.uniform(500.0, 3000.0)),
            rng.uniform(0.0, 10.0, 6), rng.uniform(0.0, 40.0, 6), float(rng.uniform(1e-3, 1e-2)))


@pytest.mark.parametrize("index", range(3))
def test_the_generated_drive_substeps_equal_the_numba_ones_bit_for_bit(kernels, index):
    # the drives' substep alone and with the child in the harness; the child's step without the drives
    (packed, scale), _, exact = _mechanisms()[index]
    address, coupled_address, step_address = kernels.addresses(exact)[[3, 5, 6]]
    rng = np.random.default_rng(10 + index)
    buffers = c_call.call_buffers()
    limited = clipped = 0
    for x, x_dot in zip(HOME + random_poses(rng, 200), random_rates(rng, 200)):
        drive = _random_drive(rng)
        work, loss, wrench = rng.normal(0.0, 1.0, 6), rng.uniform(0.0, 1.0, 6), rng.normal(0.0, 5.0, 6)
        start, target = rng.normal(0.0, 300.0, 6), rng.normal(0.0, 300.0, 6)
        dt = float(rng.choice([1e-3, 5e-4, 1e-3 / 3]))
        lags = actuation_kernels.stage_lags(start, target, dt, dt, drive[0])
        expected = actuation_kernels.drive_substep(x, x_dot, work, loss, *lags, wrench, dt,
                                                   actuation_kernels.force_chain(drive), packed, exact, scale)
        assert all(np.isfinite(value).all() for value in expected[:4])
        ours = actuation_kernels._native_substep(address, x, x_dot, work, loss, lags, wrench, dt,
                                                 actuation_kernels.chain_vector(drive), packed, scale, buffers,
                                                 np.empty(24))
        for name, mine, theirs in zip(("x", "x_dot", "work", "loss"), ours, expected):
            np.testing.assert_array_equal(mine, theirs, err_msg=name)
        # the same substep with the child in the harness (loop_coupled_drive_substep)
        y, y_dot = x + rng.normal(0.0, 2e-3, 6), x_dot + rng.normal(0.0, 2e-2, 6)
        wanted = np.ascontiguousarray(np.stack([y, y_dot, rng.normal(0.0, 1.0, 6)])[None] + rng.normal(0.0, 1e-3,
                                                                                                     (3, 3, 6)))
        strength = rng.uniform(0.3, 1.0, 3)
        body = (rng.uniform(1e3, 8e3, 6), rng.uniform(10.0, 60.0, 6), rng.uniform(0.1, 20.0, 6),
                rng.uniform(10.0, 5e3, 6), rng.uniform(1.0, 50.0, 6), rng.normal(0.0, 1e-3, 6))
        coupled = interaction_kernels.coupled_drive_substep(x, x_dot, y, y_dot, work, loss, *lags, wrench, wanted,
                                                            strength, dt, actuation_kernels.force_chain(drive), packed,
                                                            exact, scale, *body)
        assert all(np.isfinite(value).all() for value in coupled)
        generated = interaction_kernels._native_coupled_substep(
            coupled_address, (x, x_dot, y, y_dot, work, loss, *lags, wrench, wanted, strength), dt,
            actuation_kernels.chain_vector(drive), packed, scale, body, buffers)
        for name, mine, theirs in zip(("x", "x_dot", "y", "y_dot", "work", "loss"), generated, coupled):
            np.testing.assert_array_equal(mine, theirs, err_msg=name)
        # one RK4 step of platform and child under held forces, from the recorded acceleration (loop_coupled_step)
        tau = rng.normal(0.0, 200.0, 6)
        phi = interaction_kernels.harness_force(x, x_dot, y, y_dot, body[0], body[1])
        x_ddot = dynamics.forward_dynamics(x, x_dot, tau, wrench + interaction_kernels.platform_wrench(x, phi, exact),
                                           packed, exact, scale)
        stepped = interaction_kernels.coupled_rk4_from(x, x_dot, x_ddot, y, y_dot, tau, wrench, wanted, strength, dt,
                                                       packed, exact, scale, *body)
        assert all(np.isfinite(value).all() for value in stepped)
        generated = interaction_kernels.coupled_rk4_native(step_address, x, x_dot, x_ddot, y, y_dot, tau, wrench,
                                                           wanted, strength, dt, packed, scale, body, buffers)
        for name, mine, theirs in zip(("x", "x_dot", "y", "y_dot"), generated, stepped):
            np.testing.assert_array_equal(mine, theirs, err_msg=f"coupled step {name}")
        d_dot = kinematics.jacobian(x, packed, exact) @ x_dot  # the first stage's slider rates
        force, acted = actuation_kernels.drive_force(lags[0], d_dot, drive[1], drive[2], drive[3])
        limited += int(acted.any())
        clipped += int((np.abs(force) == drive[1]).any())
    assert limited > 20 and clipped > 20  # both of the chain's choices were taken in the states above


def test_a_stage_at_an_unreachable_pose_is_not_finite(kernels):
    (packed, scale), _, exact = _mechanisms()[0]
    x, x_dot = HOME.copy(), np.array([0.0, 0.0, 400.0, 0.0, 0.0, 0.0])  # 0.2 m in 0.5 ms
    x_next, x_dot_next = c_call.held_step(kernels.addresses(exact)[1], x, x_dot, np.zeros(6), np.zeros(6), np.zeros(6),
                                          packed, scale, 1e-3, c_call.call_buffers())
    assert not (np.isfinite(x_next).all() and np.isfinite(x_dot_next).all())
    zero = np.zeros(6)
    assert dynamics.integrate_held_from(x, x_dot, zero, zero, zero, packed, exact, scale, 1e-3, 1)[2]


@pytest.mark.parametrize("overrides", [
    {},  # shared plant and model terms
    {"payload.mass": 20.0, "payload.known": False, "simulation.step": 0.002},  # the plant's own terms, two RK4 steps
    {"mechanism.euler_rates": "paper"},
    {"scenario": "gait-td-7y"},  # drives: their substeps by the generated C
])
def test_the_loop_with_generated_kernels_equals_it_with_numba_kernels_bit_for_bit(kernels, monkeypatch, overrides):
    overrides = dict(overrides)
    base = load_scenario(overrides.pop("scenario", "paper-case1")).with_overrides(duration=2.0)
    scenario = apply_values(base, overrides)
    generated = scenario.run(loop="compiled")
    monkeypatch.setattr(native, "native_kernels", lambda: None)
    numba = scenario.run(loop="compiled")
    assert (generated.loop_kernels, numba.loop_kernels) == ("generated C", "numba")
    assert generated.stable and generated.time.size == numba.time.size > 900
    assert set(SIGNALS) <= set(generated.signals) == set(numba.signals)
    for name in generated.signals:
        np.testing.assert_array_equal(generated.signals[name], numba.signals[name], err_msg=name)


def test_without_a_compiler_the_loop_runs_its_numba_kernels_and_says_so(tmp_path):
    """A fresh cache folder and no compiler: the reason is logged once, the run gives the same
    numbers, metrics.json names the kernels."""
    script = textwrap.dedent(f"""
        import json, logging, numpy as np
        logging.basicConfig()
        from pus6._native.kernels import native_kernels, unavailable_reason
        from pus6.scenario import load_scenario
        from pus6.results import save_run
        assert native_kernels() is None
        scenario = load_scenario("paper-case1").with_overrides(duration=0.2)
        result = scenario.run()
        save_run({str(tmp_path / "run")!r}, scenario, result, with_plots=False)
        print(json.dumps({{"reason": unavailable_reason(), "x": result.signals["x"][-1].tolist()}}))
    """)
    env = {**os.environ, "CC": str(tmp_path / "no-such-cc"), "PUS6_CACHE_DIR": str(tmp_path / "cache")}
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    said = json.loads(done.stdout.strip().splitlines()[-1])
    assert "no-such-cc" in said["reason"] and said["reason"] in done.stderr
    assert done.stderr.count("runs its numba kernels") == 1
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert (metrics["loop"], metrics["loop_kernels"]) == ("compiled", "numba")
    expected = load_scenario("paper-case1").with_overrides(duration=0.2).run()
    assert expected.loop_kernels == "generated C"
    np.testing.assert_array_equal(said["x"], expected.signals["x"][-1])


def test_the_library_is_built_once_per_source_version(tmp_path):
    """A second process loads the cached library instead of building it again."""
    script = "from pus6._native.kernels import native_kernels; print(native_kernels().path)"
    env = {**os.environ, "PUS6_CACHE_DIR": str(tmp_path)}
    first = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    path = first.stdout.strip()
    stamp = os.stat(path).st_mtime_ns
    second = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=600)
    assert second.stdout.strip() == path and os.stat(path).st_mtime_ns == stamp
    assert [p.name for p in tmp_path.iterdir()] == [os.path.basename(os.path.dirname(path))]  # no staging left


def test_a_renamed_copy_of_pus6_runs_its_own_code_generator(tmp_path):
    """The pythonfmu FMUs bundle pus6 renamed: its loop kernels must come from its own generator, not from
    the pus6 installed beside it (whose kernels may differ)."""
    import pus6

    copy = tmp_path / "lib" / "pus6_copy"
    shutil.copytree(Path(pus6.__file__).parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "codegen" / "__main__.py").write_text(
        "import pathlib, sys\n"
        "out = pathlib.Path(sys.argv[sys.argv.index('--out') + 1])\n"
        "(out / 'loop_generated.c').write_text('/* the copy */')\n"
    )
    script = textwrap.dedent(f"""
        import pathlib, sys
        sys.path.insert(0, {str(tmp_path / "lib")!r})  # as an FMU host puts the bundle on its path
        from pus6_copy._native import kernels as _native_kernels
        print(_native_kernels._generated_loop_source(pathlib.Path({str(tmp_path)!r})).read_text())
    """)
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "/* the copy */"
