"""Every controller_kind of the native controller FMU against pus6's controllers.

Kinds 1-4 are the continuous designs held by the zero-order hold (1 ADE-NFTSM, 2 NFTSM,
3 computed-torque PD, 4 boundary-layer SMC), with or without the force limit, on both
Euler-rate maps. The closed loop runs through the native FMUs (``native_fmu_dir``,
tests/conftest.py) in pus6's fmpy master and is compared with the in-process sampled
simulation; the parameter checks are compared with pus6's own validation.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
from native_tools import ERROR, OK, Instance

from pus6 import Mechanism, ParameterError
from pus6.control import Reference
from pus6.fmi import cosimulate
from pus6.scenario import CONTROLLER_KINDS, Scenario, load_scenario

HOME = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])
CONTINUOUS = ["ade-nftsm", "nftsm", "computed-torque", "smc"]
#: Controller kind -> prefix of its gains in the controller FMU (pus6.control.registry).
PREFIX = {"ade-nftsm": "ade", "nftsm": "nftsm", "computed-torque": "pd", "smc": "smc"}
#: Force limits (N) that clip in the first 2 s of case 1 and keep the loop stable: just below the
#: largest force (21.1-21.2 N; ~212 N for the ADE-NFTSM, whose continuous design is unstable when
#: held for 1 ms, docs/sampling.md); lower limits make these loops leave the 0.1 divergence bound.
LIMIT = {"ade-nftsm": 150.0, "nftsm": 21.0, "computed-torque": 21.0, "smc": 21.0}


def _scenario(kind: str, euler_rates: str = "exact", force_limit: float | None = None) -> Scenario:
    """Paper case 1 for 2 s under ``kind``, with the Euler-rate map and force limit given."""
    base = load_scenario("paper-case1").with_overrides(controller=kind, duration=2.0)
    data = copy.deepcopy(base.data)
    data.setdefault("mechanism", {})["euler_rates"] = euler_rates
    if force_limit is not None:
        data["controller"]["force_limit"] = force_limit
    return Scenario(data, base.source, base.base_dir, base.text, base.overrides)


def _compare(scenario: Scenario, native_fmu_dir) -> dict[str, float]:
    """Largest differences of the native co-simulation from the in-process run: ``x`` (m, rad),
    ``tau``, ``s`` and ``dq_hat`` relative to their largest magnitude."""
    fmu = cosimulate(scenario, fmu_dir=native_fmu_dir)
    ref = scenario.run()
    assert fmu.stable and ref.stable
    np.testing.assert_array_equal(fmu.time, ref.time)
    out = {"x": float(np.abs(fmu.signals["x"] - ref.signals["x"]).max())}
    for name in ("tau", "s", "dq_hat"):
        scale = np.abs(ref.signals[name]).max()
        error = np.abs(fmu.signals[name] - ref.signals[name]).max()
        out[name] = float(error / scale) if scale > 0 else float(error)
    out["largest_force"] = float(np.abs(ref.signals["tau"]).max())
    return out


@pytest.mark.parametrize("euler_rates", ["exact", "paper"])
@pytest.mark.parametrize("kind", CONTINUOUS)
def test_closed_loop_through_the_native_controller_equals_in_process(native_fmu_dir, kind, euler_rates):
    diff = _compare(_scenario(kind, euler_rates), native_fmu_dir)
    assert diff["x"] <= 1e-8 and diff["tau"] <= 1e-6 and diff["s"] <= 1e-6, diff
    assert diff["dq_hat"] <= (1e-6 if kind == "ade-nftsm" else 0.0), diff


@pytest.mark.parametrize("kind", CONTINUOUS)
def test_force_limit_clips_as_in_process(native_fmu_dir, kind):
    diff = _compare(_scenario(kind, force_limit=LIMIT[kind]), native_fmu_dir)
    assert diff["x"] <= 1e-8 and diff["tau"] <= 1e-6, diff
    assert diff["largest_force"] == LIMIT[kind], "the limit must clip in this run"


def _controller(native_fmu_dir, kind: str, parameters: dict[str, float | int]) -> tuple[Instance, int]:
    """A native controller of ``kind`` with ``parameters``; the status of exitInitializationMode."""
    unit = Instance(native_fmu_dir / "Pus6Controller.fmu", "controller")
    unit.slave.setupExperiment(startTime=0.0)
    unit.set({"controller_kind": CONTROLLER_KINDS.law_id(kind), **parameters})
    unit.slave.enterInitializationMode()
    return unit, unit.call("exitInitializationMode")


#: (kind, gain, axis 1..6, value): invalid and borderline-valid gains of every kind.
GAIN_CASES = [
    ("ade-nftsm", "k2", 2, -1.0),
    ("ade-nftsm", "r1", 1, 0.0),
    ("ade-nftsm", "phi2", 5, 2.0),
    ("ade-nftsm", "phi2", 5, 1.999),
    ("ade-nftsm", "k3", 3, -2.5e-05),
    ("nftsm", "phi1", 3, 1.0005),
    ("nftsm", "k1", 4, 1.0),
    ("nftsm", "delta", 6, 0.3),
    ("computed-torque", "kd", 6, 0.0),
    ("computed-torque", "kp", 1, -900.0),
    ("smc", "eta", 1, -0.5),
    ("smc", "eta", 2, 0.0),
    ("smc", "phi", 3, -0.05),
]


@pytest.mark.parametrize("kind, gain, axis, value", GAIN_CASES)
def test_gain_checks_are_pus6s_with_the_parameter_named(native_fmu_dir, kind, gain, axis, value):
    """The native FMU refuses exactly the gains pus6's parameter classes refuse (fmi2Error, the
    FMU parameter and its value in the log)."""
    params = CONTROLLER_KINDS[kind].build(Mechanism.paper(), 1e-3, {}).params
    gains = {f.name: np.array(getattr(params, f.name)) for f in dataclasses.fields(params)}
    gains[gain][axis - 1] = value
    try:
        CONTROLLER_KINDS[kind].build(Mechanism.paper(), 1e-3, gains)
        accepted = True
    except ParameterError:
        accepted = False
    name = f"{PREFIX[kind]}_{gain}[{axis}]"
    unit, status = _controller(native_fmu_dir, kind, {name: value})
    try:
        assert status == (OK if accepted else ERROR)
        if not accepted:
            assert any(name in text and repr(value) in text for text in unit.errors()), unit.errors()
    finally:
        unit.close()


def test_refused_values_are_written_as_pus6_writes_them(native_fmu_dir):
    """The value in the message is Python's repr of the float, over many magnitudes."""
    rng = np.random.default_rng(8)
    values = [-float(v) for v in 10.0 ** rng.uniform(-12, 20, 30)] + [-1.0, -0.0, -1e16, -1234567890123456.0, -0.0001]
    for value in values:
        unit, status = _controller(native_fmu_dir, "computed-torque", {"pd_kp[4]": value})
        try:
            assert status == ERROR
            assert any(f"pd_kp[4] must be > 0, got {value!r}" in text for text in unit.errors()), (value, unit.errors())
        finally:
            unit.close()


def test_unknown_kind_is_refused(native_fmu_dir):
    unit = Instance(native_fmu_dir / "Pus6Controller.fmu", "controller")
    try:
        assert unit.try_initialise({"controller_kind": 5}) == ERROR
        assert any("controller_kind" in text and "5" in text for text in unit.errors())
    finally:
        unit.close()


def _set_inputs(unit: Instance, x, x_dot, ref: Reference) -> None:
    for name, values in (("x", x), ("x_dot", x_dot), ("x_d", ref.x_d), ("x_d_dot", ref.x_d_dot),
                         ("x_d_ddot", ref.x_d_ddot)):
        unit.set({f"{name}[{i + 1}]": float(v) for i, v in enumerate(values)})


def _outputs(unit: Instance, name: str) -> np.ndarray:
    return np.array(unit.get(*(f"{name}[{i}]" for i in range(1, 7))))


def test_continuous_kinds_take_any_step_like_the_python_fmu(native_fmu_dir):
    """The Python FMU samples kinds 1-4 with the step it is given (Controller.sample(h)); so does
    the native one: the ADE-NFTSM estimate after steps of 1, 2.5 and 0.4 ms equals the library's,
    and an FMU state restored repeats a step exactly."""
    controller = CONTROLLER_KINDS["ade-nftsm"].build(Mechanism.paper(), 1e-3, {})
    unit, status = _controller(native_fmu_dir, "ade-nftsm", {})
    try:
        assert status == OK
        state, t = controller.initial_state(), 0.0
        x = HOME + np.array([0.002, -0.001, 0.001, 0.01, -0.02, 0.005])
        x_dot = np.array([0.01, 0.05, -0.02, 0.1, 0.15, -0.05])
        ref = Reference(HOME, np.array([0.0, 0.05, 0.0, 0.0, 0.15, 0.0]), np.zeros(6))
        for h in (1e-3, 2.5e-3, 4e-4):
            _set_inputs(unit, x, x_dot, ref)
            if h == 4e-4:
                saved = unit.slave.getFMUstate()
            assert unit.call("doStep", t, h) == OK
            out, state = controller.sample(t, state, x, x_dot, ref, h)
            np.testing.assert_allclose(_outputs(unit, "tau"), out.tau, rtol=1e-12)
            np.testing.assert_allclose(_outputs(unit, "dq_hat"), out.dq_hat, rtol=1e-12, atol=1e-14)
            t += h
        tau = _outputs(unit, "tau")
        unit.slave.setFMUstate(saved)
        assert unit.call("doStep", t - 4e-4, 4e-4) == OK
        assert np.array_equal(_outputs(unit, "tau"), tau)
        unit.slave.freeFMUstate(saved)
        assert np.abs(state).max() > 0.0, "the estimate must have moved"
    finally:
        unit.close()
