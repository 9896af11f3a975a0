"""The safety supervisor in the controller FMU (both kinds) and in the generated C.

The generated functions equal the kernels of :mod:`pus6.safety.kernels` (CasADi's evaluation of
the graphs the C runs). The FMUs replay the measured states of an in-process supervised run
(tests/test_supervisor.py's set-up) sample by sample: they must trip at the same sample for the
same reason and then command the same forces and track the same stopping reference.
"""

from __future__ import annotations

import ctypes
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_codegen import MECH, PACKED, PARAMS, evaluate  # noqa: F401 (the fixture)

from pus6 import Mechanism
from pus6.control import DigitalAdeNftsm
from pus6.fmi import FMU_FILES, CoSimulationError, FmuInstance
from pus6.inputs.disturbances import StepDisturbance
from pus6.inputs.trajectories import AffineSinusoidTrajectory, Sinusoid
from pus6.model.conditioning import characteristic_length
from pus6.safety import REASONS, Supervised, SupervisorLimits
from pus6.safety import kernels as sk
from pus6.safety.supervisor import supervise_sample
from pus6.sim.simulation import simulate

ROOT = Path(__file__).resolve().parent.parent
H = 1e-3
HOME = np.array([0.0, 0.42, 0.0, 0.0, 0.0, 0.0])
CODES = {name: code for code, name in REASONS.items()}


# ---------------------------------------------------------------------- generated C = kernels
def test_generated_supervisor_equals_the_kernels(evaluate):  # noqa: F811
    rng = np.random.default_rng(20261215)  # its own draws: the same rows whatever ran before in this process
    n = 400
    x = HOME + rng.uniform(-1, 1, (n, 6)) * [0.05, 0.04, 0.05, 0.2, 0.2, 0.2]
    v = rng.normal(0.0, 0.3, (n, 6))
    a = rng.normal(0.0, 2.0, (n, 6))
    decel = rng.uniform(1.0, 10.0, (n, 6))
    h = np.full((n, 1), H)
    status = np.zeros((n, sk.STATUS_SIZE))
    tripped = rng.random(n) < 0.5  # half the rows already tripped, at earlier times
    status[tripped, sk.ST_TRIPPED] = 1.0
    status[tripped, sk.ST_REASON] = rng.integers(1, 7, tripped.sum())
    status[tripped, sk.ST_TIME] = rng.uniform(0.0, 0.2, tripped.sum())
    status[tripped, sk.ST_DURATION : sk.ST_DURATION + 6] = rng.uniform(0.01, 0.3, (tripped.sum(), 6))
    status[:, sk.ST_POSE : sk.ST_RATE] = x + 0.01
    status[:, sk.ST_RATE : sk.ST_FORCE] = v
    status[:, sk.ST_FORCE : sk.ST_FORCE + 6] = rng.normal(0.0, 40.0, (n, 6))
    status[:, sk.ST_ACCEL : sk.ST_ACCEL + 6] = rng.normal(0.0, 2.0, (n, 6))
    status[:, sk.ST_PRIMED] = rng.random(n) < 0.8
    status[:, sk.ST_PREVIOUS : sk.ST_PREVIOUS + 6] = x - H * v + rng.normal(0.0, 2e-4, (n, 6))
    status[:, sk.ST_SATURATION] = rng.integers(0, 60, n)
    status[:, sk.ST_DIVERGENCE] = rng.integers(0, 4, n)
    t = rng.uniform(0.2, 0.4, (n, 1))
    estop = (rng.random((n, 1)) < 0.1).astype(float)
    jerk = rng.uniform(20.0, 600.0, (n, 6))
    ref = [x - rng.normal(0.0, 0.003, (n, 6)), v * 0.9, a]
    # A quarter of the rows quiet (slow, on the reference, small forces, plausible readings), so
    # that some untripped rows stay untripped.
    quiet = rng.random(n) < 0.25
    x[quiet] = HOME + rng.uniform(-1, 1, (quiet.sum(), 6)) * [0.005, 0.005, 0.005, 0.02, 0.02, 0.02]
    v[quiet] *= 0.01
    a[quiet] *= 0.01
    ref = [np.where(quiet[:, None], value, r) for value, r in zip((x, v * 0.9, a), ref)]
    status[quiet, sk.ST_FORCE : sk.ST_FORCE + 6] *= 0.1
    status[quiet, sk.ST_PREVIOUS : sk.ST_PREVIOUS + 6] = x[quiet] - H * v[quiet]
    status[quiet, sk.ST_SATURATION] = status[quiet, sk.ST_DIVERGENCE] = 0.0
    estop[quiet] = 0.0
    length = characteristic_length(PARAMS)
    # Limits that some rows violate and some do not, on every check.
    pose_min, pose_max = HOME - [0.06, 0.06, 0.06, 0.3, 0.3, 0.3], HOME + [0.04, 0.05, 0.04, 0.2, 0.25, 0.2]
    margin, rate_max, force_max = np.full(6, 1e-3), np.full(6, 0.5), np.full(6, 80.0)
    six = [np.tile(value, (n, 1)) for value in (
        np.full(6, 0.004), np.full(6, 0.3), np.full(6, 60.0))]  # tracking, rate tracking, saturation force
    limits = [np.tile(pose_min, (n, 1)), np.tile(pose_max, (n, 1)), np.tile(margin, (n, 1)), np.tile(rate_max, (n, 1)),
              np.tile(force_max, (n, 1)), np.full((n, 1), 0.05), np.full((n, 1), 0.15), np.full((n, 1), 1e-3),
              np.full((n, 1), 7.0), decel, jerk, *six, np.full((n, 1), 0.02), np.full((n, 6), 2e-4),
              np.full((n, 6), 0.3), np.full((n, 1), 0.002)]
    out = evaluate({
        "supervise_sample": np.hstack([status, t, x, v, *ref, h, estop, np.tile(MECH, (n, 1)), *limits]),
        "supervisor_outputs": np.hstack([status, t]),
    })
    expected = np.array([np.concatenate(supervise_sample(
        status[k], t[k, 0], x[k], v[k], *(r[k] for r in ref), H, estop[k, 0], PACKED, length,
        *(lim[k] if lim.shape[1] == 6 else lim[k, 0] for lim in limits))) for k in range(n)])
    # kappa is evaluated by CasADi there, to 1e-12 of numba's: the value of a conditioning trip is compared so.
    condition = (expected[:, sk.ST_REASON] == sk.REASON_CONDITION) & (status[:, sk.ST_TRIPPED] == 0.0)
    np.testing.assert_allclose(out["supervise_sample"][condition, sk.ST_VALUE], expected[condition, sk.ST_VALUE],
                               rtol=1e-12)
    out["supervise_sample"][condition, sk.ST_VALUE] = expected[condition, sk.ST_VALUE]
    np.testing.assert_array_equal(out["supervise_sample"], expected)
    reasons = expected[:, sk.ST_REASON]
    assert set(np.unique(reasons[~tripped]).astype(int)) >= {0, 1, 2, 3, 4, 5, 7, 9, 11, 12}  # the rows exercise the checks
    outputs = np.array([sk.supervisor_outputs(status[k], t[k, 0]) for k in range(n)])
    np.testing.assert_array_equal(out["supervisor_outputs"], outputs)


def test_generated_functions_fit_the_c_call():
    """Every generated function of the three native FMUs fits the argument, result and work arrays
    of pus6_call (fmu_src/native/casadi_call.h): one that does not fails every call (``supervise_sample`` has
    28 arguments; the plant's output groups do not check the call's result, so this is what keeps their
    outputs from going stale). The compiled loop's kernels are checked when their library loads
    (pus6._native.kernels)."""
    header = (ROOT / "fmu_src" / "native" / "casadi_call.h").read_text()
    max_args, max_work = (int(re.search(rf"#define PUS6_MAX_{name} (\d+)", header).group(1))
                          for name in ("ARGS", "WORK"))
    script = ("from pus6.codegen.writer import FUNCTIONS\n"
              "for fmu in ('plant', 'controller', 'scenario'):\n"
              "    for f in FUNCTIONS[fmu](): print(f.name(), f.sz_arg(), f.sz_res(), f.sz_iw(), f.sz_w())")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "PYTHONPATH": str(ROOT)}
    lines = subprocess.run([sys.executable, "-c", script], check=True, env=env, cwd=ROOT, capture_output=True,
                           text=True).stdout.split("\n")
    sizes = {name: [int(v) for v in values] for name, *values in (line.split() for line in lines if line)}
    assert {"supervise_sample", "plant_step_exact", "plant_dq_paper"} <= set(sizes)
    for name, (n_arg, n_res, n_iw, n_w) in sizes.items():
        assert max(n_arg, n_res) <= max_args and max(n_iw, n_w) <= max_work, (name, n_arg, n_res, n_iw, n_w)


def test_c_model_uses_the_kernels_status_layout():
    from pus6.codegen.headers import controller_constants_header

    header = controller_constants_header()  # generated into the controller FMU's sources
    assert f"#define PUS6_SUPERVISOR_STATUS_SIZE {sk.STATUS_SIZE}\n" in header
    assert f"#define PUS6_SUPERVISOR_FORCE {sk.ST_FORCE}\n" in header
    state = (ROOT / "fmu_src" / "native" / "model_controller.h").read_text()
    source = (ROOT / "fmu_src" / "native" / "model_controller.c").read_text()
    assert "double supervisor[PUS6_SUPERVISOR_STATUS_SIZE];" in state
    assert "next[PUS6_SUPERVISOR_FORCE + i] = tau[i];" in source


# ---------------------------------------------------------------------- the FMUs replay a run
#: The disturbance of the tracking and saturation cases (the replay feeds the states it caused).
PUSH = StepDisturbance([0, -40.0, 0, 0, 0, 0], 0.2)


def _case(kind: str):
    """(trajectory, limits, FMU parameters, estop time) of one trip case."""
    mech = Mechanism.paper()
    if kind in ("tracking", "saturation"):
        values = {"tracking_max": 1e-4} if kind == "tracking" else {
            "saturation_force": 15.0, "saturation_time_max": 0.005}  # holding at home takes 11.6 N, the push 18-20
        parameters = {f"supervisor_{key}[{i}]": value for key, value in values.items() if key != "saturation_time_max"
                      for i in range(1, 7)}
        parameters.update({f"supervisor_{k}": v for k, v in values.items() if k == "saturation_time_max"})
        return AffineSinusoidTrajectory(HOME, None, []), SupervisorLimits.for_mechanism(mech, **values), parameters, None
    if kind == "estimator":  # ideal sensing: the finite difference lags the rate by a h / 2
        amp = np.array([0, 0, 0, 0, 0.2, 0])
        values = {"estimator_max": 1e-3, "estimator_time_max": 0.01}
        parameters = {**{f"supervisor_estimator_max[{i}]": 1e-3 for i in range(1, 7)},
                      "supervisor_estimator_time_max": 0.01}
        trajectory = AffineSinusoidTrajectory(HOME + amp, None, [Sinusoid(-amp, 5.0, math.pi / 2)])
        return trajectory, SupervisorLimits.for_mechanism(mech, **values), parameters, None
    if kind == "workspace":
        box = np.full(6, np.inf)
        box[1] = 0.48
        limits = SupervisorLimits.for_mechanism(mech, pose_max=box)
        return AffineSinusoidTrajectory(HOME, [0, 0.45, 0, 0, 0, 0], []), limits, {"supervisor_pose_max[2]": 0.48}, None
    if kind == "estop":
        limits = SupervisorLimits.for_mechanism(mech, estop_time=0.15)
        moving = AffineSinusoidTrajectory(HOME, None, [Sinusoid([0.02, 0, 0, 0, 0.1, 0], 4.0)])
        return moving, limits, {}, 0.15
    limits = SupervisorLimits.for_mechanism(mech, condition_max=6.0)  # "condition"
    return AffineSinusoidTrajectory(HOME, [0.3, 0, 0, 0, 0, 0], []), limits, {"supervisor_condition_max": 6.0}, None


def _in_process(kind: str):
    trajectory, limits, _, _ = _case(kind)
    mech = Mechanism.paper()
    sup = Supervised(DigitalAdeNftsm(mech, period=H), limits)
    duration = 0.8 if kind == "condition" else 0.4  # kappa rises slowly from 5.3 at home
    extra = {"disturbance": PUSH} if kind in ("tracking", "saturation") else {}
    return simulate(mech, sup, trajectory, duration, step=H, loop="python", **extra), trajectory


def _replay(fmu: Path, kind: str, result, trajectory) -> dict[str, np.ndarray]:
    _, _, parameters, estop_time = _case(kind)
    unit = FmuInstance(fmu, f"supervisor-{kind}")
    try:
        unit.set_parameters({"supervisor": 1, "period": H, **parameters})
        unit.initialise()
        names = {name: [f"{name}[{i}]" for i in range(1, 7)] for name in ("x", "x_dot", "x_d", "x_d_dot", "x_d_ddot")}
        inputs = unit.references([n for group in names.values() for n in group] + ["estop"])
        outputs_names = ["tau[%d]" % i for i in range(1, 7)] + [f"x_d_used[{i}]" for i in range(1, 7)] + [
            "supervisor_state", "trip_reason", "trip_time", "trip_index", "trip_value"]
        outputs = unit.references(outputs_names)
        values, got = (ctypes.c_double * len(inputs))(), (ctypes.c_double * len(outputs))()
        rows = []
        for k, t in enumerate(result.time):
            sample = trajectory.evaluate(float(t))
            pressed = 1.0 if estop_time is not None and t >= estop_time - 1e-12 else 0.0
            values[:] = [*result.x[k], *result.x_dot[k], *sample.x, *sample.x_dot, *sample.x_ddot, pressed]
            unit.set(inputs, values)
            unit.step(float(t), H)
            unit.get(outputs, got)
            rows.append(list(got))
    finally:
        unit.close()
    rows = np.array(rows)
    return {"tau": rows[:, :6], "x_d": rows[:, 6:12], "state": rows[:, 12], "reason": rows[:, 13],
            "time": rows[:, 14], "index": rows[:, 15], "value": rows[:, 16]}


@pytest.fixture(scope="module")
def controller_fmus(request) -> dict[str, Path]:
    """The controller FMU of each kind (the session's builds, tests/conftest.py)."""
    return {"python": request.getfixturevalue("python_fmu_dir") / FMU_FILES["controller"],
            "native": request.getfixturevalue("native_fmu_dir") / FMU_FILES["controller"]}


@pytest.mark.parametrize("fmu_kind", ["native", "python"])
@pytest.mark.parametrize("case", ["workspace", "estop", "condition", "tracking", "saturation", "estimator"])
def test_fmu_trips_as_in_process(controller_fmus, fmu_kind, case):
    result, trajectory = _in_process(case)
    event = result.supervisor_event
    assert event is not None and event.reason == case
    fmu = _replay(controller_fmus[fmu_kind], case, result, trajectory)
    k = int(np.flatnonzero(result.time == event.time)[0])
    # Monitoring until the trip sample, then braking, then holding; the trip recorded as in-process.
    assert np.all(fmu["state"][:k] == sk.MODE_MONITORING)
    assert fmu["state"][k] == sk.MODE_BRAKING and fmu["state"][-1] == sk.MODE_HOLDING
    assert np.all(fmu["reason"][k:] == CODES[case]) and np.all(fmu["reason"][:k] == 0)
    assert np.all(fmu["time"][k:] == event.time) and np.all(fmu["index"][k:] == event.index)
    assert fmu["value"][-1] == pytest.approx(event.value, rel=1e-12)
    # The same forces and the same tracked reference, before and after the trip.
    scale = np.abs(result.tau).max()
    assert np.abs(fmu["tau"] - result.tau).max() <= 1e-9 * scale
    assert np.abs(fmu["x_d"] - result.x_d).max() <= 1e-12


@pytest.mark.parametrize("fmu_kind", ["native", "python"])
def test_fmu_refuses_bad_supervisor_limits(controller_fmus, fmu_kind):
    unit = FmuInstance(controller_fmus[fmu_kind], "bad-limits")
    try:
        unit.set_parameters({"supervisor": 1, "supervisor_rate_max[4]": 0.0})
        with pytest.raises(CoSimulationError, match=r"supervisor parameters: rate_max\[4\] must be a positive finite"):
            unit.initialise()
    finally:
        unit.close()


@pytest.mark.parametrize("fmu_kind", ["native", "python"])
@pytest.mark.parametrize(("values", "message"), [
    ({"supervisor_pose_margin[2]": -1.0}, "supervisor parameters: pose_margin[2] must be a finite number >= 0, got -1.0"),
    ({"supervisor_force_max[6]": -2.5}, "supervisor parameters: force_max[6] must be a positive finite number, got -2.5"),
    ({"supervisor_deceleration[1]": 0.0}, "supervisor parameters: deceleration[1] must be a positive finite number, got 0.0"),
    ({"supervisor_stroke_margin": -0.5}, "supervisor parameters: stroke_margin must be a finite number >= 0, got -0.5"),
    ({"supervisor_condition_max": 0.5}, "supervisor parameters: condition_max must be a finite number >= 1, got 0.5"),
    ({"supervisor_pose_min[3]": 0.25, "supervisor_pose_max[3]": 0.25},
     "supervisor parameters: the workspace box is empty on axis 3: pose_min[3] = 0.25, pose_max[3] = 0.25 with "
     "pose_margin[3] = 0.001"),
    ({"supervisor": 0, "force_limit[2]": -1.0}, "must be >= 0 (0 = none), got "),
])
def test_both_fmus_refuse_bad_limits_with_pus6_s_messages(controller_fmus, fmu_kind, values, message):
    """The rules of pus6.safety.limits.LIMIT_RULES (generated into the native C) and the force-limit
    encoding refuse a bad parameter with the message of the Python FMU, which is pus6's."""
    unit = FmuInstance(controller_fmus[fmu_kind], "bad-limit")
    try:
        unit.set_parameters({"supervisor": 1, **values})
        with pytest.raises(CoSimulationError, match=re.escape(message)):
            unit.initialise()
    finally:
        unit.close()


@pytest.mark.parametrize("fmu_kind", ["native", "python"])
def test_fmu_refuses_a_nan_estop(controller_fmus, fmu_kind):
    """A NaN on the e-stop input (a broken signal) is an error of the step (native: of fmi2SetReal),
    never a released e-stop."""
    unit = FmuInstance(controller_fmus[fmu_kind], "estop-nan")
    try:
        unit.set_parameters({"supervisor": 1, "period": H})
        unit.initialise()
        names = [f"{n}[{i}]" for n in ("x", "x_d") for i in range(1, 7)] + ["estop"]
        inputs = unit.references(names)
        with pytest.raises(CoSimulationError, match=r"estop.*nan"):
            unit.set(inputs, (ctypes.c_double * len(names))(*HOME, *HOME, math.nan))
            unit.step(0.0, H)
    finally:
        unit.close()
