"""The generated C code's functions equal pus6's compiled kernels (pus6.codegen).

The generated functions are evaluated by CasADi (the same operations the generated C runs,
in the same order) in a child process, on 1,000 random states per function, and compared
with the numba kernels of the library in this process.
"""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pus6 import MechanismParameters
from pus6.control import kernels
from pus6.model import dynamics, kinematics
from pus6.model.conditioning import characteristic_length, condition_bound, pose_condition
from pus6.model.small_linalg import condition_number
from pus6.scenario import load_scenario

pytest.importorskip("casadi")

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
N = 1000
HOME = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])
RNG = np.random.default_rng(20261215)


def _mechanism_vector(params: MechanismParameters) -> np.ndarray:
    from pus6.codegen.plant import MECHANISM_FIELDS

    values = np.concatenate([np.ravel(getattr(params, f)) for f in MECHANISM_FIELDS])
    return np.where(np.isinf(values), np.sign(values) * 1e3, values)


PARAMS = MechanismParameters.paper().replace(payload_mass=2.0, payload_com=[0.01, 0.02, -0.01],
                                             payload_inertia=np.diag([0.02, 0.03, 0.01]))
PACKED = kinematics.pack_parameters(PARAMS)
MECH = _mechanism_vector(PARAMS)


def _states(n: int) -> tuple[np.ndarray, np.ndarray]:
    x = HOME + RNG.uniform(-1, 1, (n, 6)) * [0.05, 0.04, 0.05, 0.2, 0.2, 0.2]
    return x, RNG.normal(0.0, 0.3, (n, 6))


@pytest.fixture(scope="module")
def evaluate(tmp_path_factory):
    """``evaluate({name: inputs (N, k)}) -> {name: outputs (N, m)}`` through the generated functions."""
    folder = tmp_path_factory.mktemp("codegen")

    def run(inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        np.savez(folder / "in.npz", **inputs)
        env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": str(ROOT)}
        subprocess.run([sys.executable, str(HERE / "codegen_eval.py"), str(folder / "in.npz"), str(folder / "out.npz")],
                       check=True, env=env, cwd=ROOT)
        return dict(np.load(folder / "out.npz"))

    return run


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300 + np.abs(b).max(axis=0))))


def test_generated_plant_equals_the_kernels(evaluate):
    x, v = _states(N)
    tau = RNG.normal(11.6, 5.0, (N, 6))
    wrench = RNG.normal(0.0, 3.0, (N, 6))
    eps = RNG.uniform(-0.1, 0.1, (N, 3))
    dt = RNG.uniform(1e-4, 1e-3, (N, 1))
    mech = np.tile(MECH, (N, 1))
    first = {exact: np.array([dynamics.forward_dynamics(x[n], v[n], tau[n], wrench[n], PACKED, exact, 1 + eps[n])
                              for n in range(N)]) for exact in (True, False)}
    out = evaluate({
        "plant_step_exact": np.hstack([x, v, tau, wrench, mech, eps, dt]),
        "plant_step_paper": np.hstack([x, v, tau, wrench, mech, eps, dt]),
        "plant_step_from_exact": np.hstack([x, v, first[True], tau, wrench, mech, eps, dt]),
        "plant_step_from_paper": np.hstack([x, v, first[False], tau, wrench, mech, eps, dt]),
        "pose_measures": np.hstack([x, mech]),
        "pose_condition": np.hstack([x, mech]),
        "pose_reach": np.hstack([x, mech]),
        **{f"plant_dq_{tag}": np.hstack([x, v, tau, wrench, mech, eps]) for tag in ("exact", "paper")},
        **{f"plant_d_dot_{tag}": np.hstack([x, v, mech]) for tag in ("exact", "paper")},
        "plant_condition": np.hstack([x, mech]),
    })
    length = characteristic_length(PARAMS)
    for exact, name in ((True, "plant_step_exact"), (False, "plant_step_paper")):
        ref = np.array([np.concatenate(dynamics.rk4_step(x[n], v[n], tau[n], wrench[n], PACKED, exact, 1 + eps[n],
                                                          dt[n, 0])[:2]) for n in range(N)])
        assert np.array_equal(out[name], ref), _relative(out[name], ref)  # bit for bit
        # from the first stage the kernel's forward dynamics gives: the same step, bit for bit
        assert np.array_equal(out[name.replace("step", "step_from")], ref)
    pose = np.array([np.concatenate([
        kinematics.slider_positions(x[n], PACKED), [condition_bound(kinematics.twist_jacobian(x[n], PACKED), length)],
        *kinematics.configuration_measures(x[n], PACKED)[:2]]) for n in range(N)])
    assert _relative(out["pose_measures"], pose) <= 1e-12
    reach = np.array([np.concatenate(kinematics.configuration_measures(x[n], PACKED)[:2]) for n in range(N)])
    assert _relative(out["pose_reach"], reach) <= 1e-12
    kappa = np.array([pose_condition(x[n], PACKED, length) for n in range(N)])
    assert _relative(out["pose_condition"][:, 0], kappa) <= 1e-12
    for exact, tag in ((True, "exact"), (False, "paper")):
        dq, d_dot = [], []
        for n in range(N):
            scale = 1 + eps[n]
            x_ddot = dynamics.forward_dynamics(x[n], v[n], tau[n], wrench[n], PACKED, exact, scale)
            dq.append(dynamics.lumped_uncertainty(x[n], v[n], x_ddot, wrench[n], PACKED, scale, PACKED, np.ones(3),
                                                  exact))
            d_dot.append(kinematics.jacobian(x[n], PACKED, exact) @ v[n])
        assert _relative(out[f"plant_dq_{tag}"][:, :6], np.array(dq)) <= 1e-12, tag
        # the acceleration dq is computed from, which the FMU's next step takes as its first stage: bit for bit
        assert np.array_equal(out[f"plant_dq_{tag}"][:, 6:], first[exact]), tag
        assert _relative(out[f"plant_d_dot_{tag}"], np.array(d_dot)) <= 1e-12, tag
    condition = [condition_number(kinematics.twist_jacobian(x[n], PACKED)) for n in range(N)]
    assert _relative(out["plant_condition"][:, 0], np.array(condition)) <= 1e-12


def test_generated_controller_steps_equal_the_kernels(evaluate):
    x, v = _states(N)
    x_d, v_d = _states(N)
    a_d = RNG.normal(0.0, 0.5, (N, 6))
    state = RNG.normal(0.0, 2.0, (N, 6))
    gains = [np.full(6, g) for g in (1.5, 0.09, 2.0, 1.001)]
    k2 = np.full(6, 7.4e5)
    h = 1e-3
    w_eq, w, q = (RNG.normal(0.0, 1.0, (N, 6)) for _ in range(3))
    errors_in = np.hstack([state, x, v, x_d, v_d, np.full((N, 1), h), *[np.tile(g, (N, 1)) for g in gains],
                           np.tile(k2, (N, 1))])
    scalar_s = RNG.normal(0.0, 0.05, (N, 1))
    hg = RNG.uniform(1e-6, 1e-3, (N, 1))
    u = RNG.uniform(0.01, 0.2, (N, 1))
    out = evaluate({
        "digital_errors": errors_in,
        "digital_forces_exact": np.hstack([x, v, a_d, w_eq, w, q, np.tile(MECH, (N, 1))]),
        "reaching_start": np.hstack([scalar_s, hg, np.full((N, 1), 0.5), np.full((N, 1), 1305.0), np.ones((N, 1)),
                                     np.full((N, 1), 0.01)]),
        "reaching_newton_step": np.hstack([u, 1 + hg * 1305.0, hg, np.full((N, 1), 0.5), np.abs(scalar_s)]),
        "acceleration_newton_step": np.hstack([RNG.normal(0, 1, (N, 1)), np.full((N, 1), -np.inf),
                                               np.full((N, 1), np.inf), x[:, :1] - x_d[:, :1], v[:, :1] - v_d[:, :1],
                                               np.full((N, 1), h), scalar_s, np.full((N, 1), 1e-13),
                                               *[np.full((N, 1), g[0]) for g in gains]]),
    })
    ref = np.array([np.concatenate(kernels.digital_errors(state[n], x[n], v[n], x_d[n], v_d[n], h, *gains, k2))
                    for n in range(N)])
    assert np.array_equal(out["digital_errors"], ref)
    ones = np.ones(3)
    ref = np.array([np.concatenate([t, p.ravel()]) for t, p in (
        kernels.digital_forces(x[n], v[n], a_d[n], w_eq[n], w[n], q[n], PACKED, True, ones) for n in range(N))])
    assert np.array_equal(out["digital_forces_exact"], ref)
    ref = np.array([kernels.reaching_start(scalar_s[n, 0], hg[n, 0], 0.5, 1305.0, 1.0, 0.01) for n in range(N)],
                   dtype=float)
    assert _relative(out["reaching_start"], ref) <= 1e-12
    ref = np.array([kernels.reaching_newton_step(u[n, 0], 1 + hg[n, 0] * 1305.0, hg[n, 0], 0.5, abs(scalar_s[n, 0]))
                    for n in range(N)], dtype=float)
    assert _relative(out["reaching_newton_step"], ref) <= 1e-12


def _gains(low: float, high: float) -> np.ndarray:
    """Random gains in [low, high], one per axis and state (N, 6)."""
    return RNG.uniform(low, high, (N, 6))


def test_generated_continuous_laws_equal_the_kernels(evaluate):
    """Kinds 1-4 of the native controller: nftsm_law, computed_torque_law, smc_law (both Euler-rate
    maps) and euler_step, bit for bit on random states, references and gains."""
    x, v = _states(N)
    x_d, v_d = _states(N)
    signals = [x, v, x_d, v_d, RNG.normal(0.0, 0.5, (N, 6))]
    nftsm = [RNG.normal(0.0, 2.0, (N, 6)), _gains(0.5, 3.0), _gains(0.02, 0.2), _gains(1.6, 2.5), _gains(1.001, 1.5),
             _gains(0.2, 0.9), _gains(0.0, 1e6), _gains(0.5, 2000.0), _gains(0.1, 2.0), _gains(0.001, 0.05)]
    pd = [_gains(100.0, 2000.0), _gains(10.0, 100.0)]
    smc = [_gains(1.0, 20.0), _gains(1.0, 30.0), _gains(0.01, 0.5), _gains(0.0, 10.0)]
    mech = np.tile(MECH, (N, 1))
    laws = {"nftsm_law": nftsm, "computed_torque_law": pd, "smc_law": smc}
    inputs = {f"{law}_{suffix}": np.hstack([*signals, *gains, mech])
              for law, gains in laws.items() for suffix in ("exact", "paper")}
    state, derivative, h = RNG.normal(0.0, 2.0, (N, 6)), RNG.normal(0.0, 1e3, (N, 6)), RNG.uniform(1e-4, 1e-2, (N, 1))
    out = evaluate({**inputs, "euler_step": np.hstack([state, derivative, h])})
    ones = np.ones(3)
    for law, gains in laws.items():
        for exact, suffix in ((True, "exact"), (False, "paper")):
            ref = np.array([np.concatenate([np.ravel(r) for r in getattr(kernels, law)(
                *(a[n] for a in signals), *(g[n] for g in gains), PACKED, exact, ones)]) for n in range(N)])
            assert np.array_equal(out[f"{law}_{suffix}"], ref), (law, suffix, _relative(out[f"{law}_{suffix}"], ref))
    ref = np.array([kernels.euler_step(state[n], derivative[n], h[n, 0]) for n in range(N)])
    assert np.array_equal(out["euler_step"], ref)


def test_generated_scenarios_equal_the_trajectories(evaluate):
    times = RNG.uniform(0.0, 50.0, (N, 1))
    out = evaluate({"scenario_case1": times, "scenario_case2": times})
    for case in (1, 2):
        scenario = load_scenario(f"paper-case{case}")
        trajectory, disturbance = scenario.trajectory(), scenario.disturbance()
        ref = np.array([np.concatenate([*trajectory.evaluate(t), disturbance(t)]) for t in times[:, 0]])
        assert _relative(out[f"scenario_case{case}"], ref) <= 1e-12


#: Run with NUMBA_DISABLE_JIT=1: prints, per generated function of the plant and of the compiled loop, its
#: name and how many of its operations compute again what an earlier one computed (a sum or a product
#: of the same operands in the other order included).
_REPEATED_OPERATIONS = """
import itertools
import casadi
from pus6.codegen.loop import loop_functions
from pus6.codegen.plant import plant_functions

# plant_jvp_<map> is CasADi's forward-mode derivative of the recorded forward dynamics: CasADi writes its
# operations itself, in an operand order that Sym does not choose (1 repeat in 7,088 operations of the exact map).
functions = {f.name(): f for f in [*plant_functions(), *loop_functions()] if not f.name().startswith("plant_jvp_")}
functions.update({g.name(): g for f in list(functions.values()) for g in f.find_functions()})  # fd_<map>
for f in functions.values():
    value, seen, repeated, fresh = {}, {}, 0, itertools.count(-1, -1)
    for k in range(f.n_instructions()):
        op, inputs, outputs = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        if op == casadi.OP_CALL:  # the call of a never-inlined function: its results are new values
            value.update((o, next(fresh)) for o in outputs)
            continue
        if op == casadi.OP_OUTPUT:
            continue
        if op in (casadi.OP_INPUT, casadi.OP_CONST):
            key = (op, k)
        else:
            operands = tuple(value[i] for i in inputs if i >= 0)
            key = (op, tuple(sorted(operands)) if op in (casadi.OP_ADD, casadi.OP_MUL) else operands)
            repeated += key in seen
        value[outputs[0]] = seen.setdefault(key, len(seen))
    print(f.name(), repeated)
"""


def test_no_generated_operation_computes_a_value_twice():
    """The generated functions of the plant and of the compiled loop compute no value twice: the merge of
    common subexpressions finds every repeat, ``b * a`` after ``a * b`` too (pus6.codegen.symbolic.Sym)."""
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", _REPEATED_OPERATIONS], check=True, env=env, cwd=ROOT,
                          capture_output=True, text=True)
    counts = dict(line.split() for line in done.stdout.splitlines())
    assert {"fd_exact", "fd_paper", "plant_dq_exact", "loop_terms_paper", "loop_record_exact"} <= set(counts)
    assert {name: n for name, n in counts.items() if n != "0"} == {}


def test_newton_loops_converge_before_their_limits():
    """The loops the C models run around the generated steps stop at convergence, well before the
    fixed maximum: so a fixed maximum never truncates them (checked on 1,000 random samples)."""
    x, v = _states(N)
    x_d, v_d = _states(N)
    r1, r2, phi1, phi2 = (np.full(6, g) for g in (1.5, 0.09, 2.0, 1.001))
    worst = {"reaching": 0, "acceleration": 0}
    for n in range(N):
        e1, e2 = (x[n] - x_d[n]) * 0.05, (v[n] - v_d[n]) * 0.05
        s, _, gamma = kernels.surface(e1, e2, r1, r2, phi1, phi2)
        for i in range(6):
            value, a, b, outside, u, target = kernels.reaching_start(s[i], 1e-3 * gamma[i], 0.5, 1305.0, 1.0, 0.01)
            count = 0
            while outside:
                u, converged = kernels.reaching_newton_step(u, a, b, 0.5, target)
                count += 1
                if converged or count == kernels.REACHING_ITERATIONS:
                    assert converged
                    break
            worst["reaching"] = max(worst["reaching"], count)
            w, tol, lo, hi = kernels.acceleration_start(e1[i], e2[i], 1e-3, s[i], r1[i], r2[i], phi1[i], phi2[i])
            for count in range(1, kernels.ACCELERATION_ITERATIONS + 1):
                w, lo, hi, converged = kernels.acceleration_newton_step(w, lo, hi, e1[i], e2[i], 1e-3, s[i], tol,
                                                                        r1[i], r2[i], phi1[i], phi2[i])
                if converged:
                    break
            assert converged
            worst["acceleration"] = max(worst["acceleration"], count)
    assert worst["reaching"] < kernels.REACHING_ITERATIONS // 2
    assert worst["acceleration"] < kernels.ACCELERATION_ITERATIONS // 2


def test_the_c_models_use_the_kernels_constants_and_the_fmu_parameter_order():
    from fmu_src.common import MECHANISM_FIELDS as FMU_ORDER
    from pus6.codegen.plant import MECHANISM_FIELDS

    assert tuple(FMU_ORDER) == MECHANISM_FIELDS == tuple(f.name for f in dataclasses.fields(MechanismParameters))
    from pus6.codegen.headers import controller_config_header

    text = (ROOT / "fmu_src" / "native" / "model_controller.c").read_text()
    header = controller_config_header()  # generated into the controller FMU's sources
    for name in ("REACHING_ITERATIONS", "ACCELERATION_ITERATIONS"):
        assert int(re.search(rf"#define PUS6_{name} (\d+)", header).group(1)) == getattr(kernels, name)
        assert f"PUS6_{name}" in text and not re.search(rf"#define \w*{name}", text)


def test_the_controller_c_copies_no_python_constant_or_supervisor_rule():
    """The native controller's C holds none of pus6's constants or supervisor rules by hand: the
    generated headers hold them, from their single definition in pus6."""
    from pus6.codegen.headers import (
        SUPERVISOR_PARAMETERS,
        controller_config_header,
        controller_constants_header,
        mechanism_rules_header,
    )
    from pus6.control.base import NO_FORCE_LIMIT
    from pus6.hardware.sensing import MAX_DELAY_SAMPLES
    from pus6.interaction.assistance import FMU_RULES
    from pus6.model.parameters import UNBOUNDED_STROKE
    from pus6.safety import kernels as safety_kernels
    from pus6.safety.limits import LIMIT_RULES

    native = ROOT / "fmu_src" / "native"
    c_text = {name: (native / name).read_text()
              for name in ("model_controller.c", "model_controller.h", "mechanism_checks.h", "model_plant.c")}
    for name, text in c_text.items():  # no macro of these, nor the bare values the C wrote
        assert not re.search(r"#define \w*(MAX_DELAY_SAMPLES|SUPERVISOR_STATUS_SIZE|SUPERVISOR_FORCE|UNBOUNDED_STROKE|"
                             r"NO_FORCE_LIMIT)\b", text), name
        assert "1e3" not in text and "0 = none" not in text, name
        assert not re.search(r"must be (a positive finite number|a finite number >= [01]|a number)", text), name
    controller = c_text["model_controller.c"]
    assert "limit > 0.0 ? limit : INFINITY" not in controller and "PUS6_NO_FORCE_LIMIT" in controller
    assert "PUS6_SUPERVISOR_RULES, PUS6_N_SUPERVISOR_RULES" in controller and \
        "PUS6_ASSISTANCE_RULES, PUS6_N_ASSISTANCE_RULES" in controller and "PUS6_UNBOUNDED_STROKE" in c_text["mechanism_checks.h"]
    constants = controller_constants_header()
    for macro, value in (("MAX_DELAY_SAMPLES", MAX_DELAY_SAMPLES), ("SUPERVISOR_STATUS_SIZE", safety_kernels.STATUS_SIZE),
                         ("SUPERVISOR_FORCE", safety_kernels.ST_FORCE), ("NO_FORCE_LIMIT", NO_FORCE_LIMIT)):
        assert float(re.search(rf"#define PUS6_{macro} (\S+)\n", constants).group(1)) == value
    assert f"#define PUS6_UNBOUNDED_STROKE {UNBOUNDED_STROKE!r}\n" in mechanism_rules_header()
    # one row per supervisor parameter of the Python FMU, each with the rule's bound and message
    from fmu_src.native.build import slave_class

    slave = slave_class(ROOT / "fmu_src" / "controller.py").__init__.__globals__  # the slave script's names
    assert set(SUPERVISOR_PARAMETERS) == {*slave["SUPERVISOR_VECTORS"], *slave["SUPERVISOR_SCALARS"]}
    assert [rule.field for rule in FMU_RULES] == list(slave["ASSISTANCE_UNITS"])
    config = controller_config_header()
    for prefix, rules in (("supervisor", [r for r in LIMIT_RULES if r.field in SUPERVISOR_PARAMETERS]),
                          ("assistance", FMU_RULES)):
        rows = re.findall(rf'^    \{{"(\w+)", VR_{prefix}_\1, N_{prefix}_\1, ([01]), (\S+), ([01]), ([01]), "([^"]+)", '
                          r'(\S+), (-1|VR_\w+), (NULL|"\w+")\}', config, re.MULTILINE)
        assert [r[0] for r in rows] == [rule.field for rule in rules]
        for (field, axes, lower, strict, finite, need, upper, at_most_vr, at_most), rule in zip(rows, rules):
            assert (int(axes), int(strict), int(finite), need) == (rule.axes, rule.strict, rule.finite, rule.need)
            assert (float(lower) if lower != "-INFINITY" else -np.inf) == rule.lower
            assert (float(upper) if upper != "INFINITY" else np.inf) == rule.upper
            assert (at_most_vr, at_most) == ((f"VR_{prefix}_{rule.at_most}", f'"{rule.at_most}"') if rule.at_most
                                             else ("-1", "NULL"))


def test_symbolic_evaluation_refuses_compiled_kernels():
    from pus6.codegen.symbolic import symbolic_kernels

    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        pytest.skip("this process runs the kernels uncompiled")
    with pytest.raises(RuntimeError, match="NUMBA_DISABLE_JIT"):
        with symbolic_kernels():
            pass
