"""Benchmark of the in-process closed loop and of writing its results folder.

Prints, side by side in one run:

1. **The loop**: ``paper-case1`` (50 s at h = 1 ms, 50,001 samples) through the Python loop and the
   compiled loop (:mod:`pus6.sim.compiled`) with its generated C kernels (:mod:`pus6._native.kernels`)
   and with its numba kernels: wall time, CPU time of this process, real-time factor,
   microseconds per sample, the speed-ups, and the largest differences of the poses (m, rad).
2. **Where a compiled sample goes**: the kernels one sample calls, each timed in a compiled loop
   (no Python dispatch), with their share of the sample.
   Then the dynamics kernels alone: microseconds per call of ``dynamics_terms``,
   ``forward_dynamics`` and ``rk4_step``, wall and CPU, each in its own compiled loop.
3. **First compile**: the compiled loop's first call in a fresh process with an empty numba cache
   (every kernel compiled) and with the cache filled (``cache=True``: loaded from disk).
4. **Writing the results folder**: the time series as CSV with the former writer
   (:func:`pus6.tables.write_csv`, ``repr`` per value), as CSV with pyarrow's writer and as
   Parquet (:mod:`pus6.results.timeseries`); the four figures drawn one after the other and with every
   other one in a helper process (:mod:`pus6.results.figure_writer`); the whole :func:`pus6.results.save_run`,
   each as a fraction of the simulation's own wall time.

5. **The clinical runs** (issue 26): ``gait-td-7y`` (encoders, drives, payload) over
   ``--clinical-duration`` seconds (default 10) through the compiled and the Python loop side by
   side (real-time factors, speed-up, whether the bits agree), the share of the drives' RK4
   interval in a compiled sample, the substep count and the supervisor's sample with and without their
   cheap bounds, and every built-in scenario's real-time factor through the
   compiled loop, with PASS/MISS against the issue's targets (the runs with the child in the loop,
   :mod:`pus6.sim.compiled.child`, also through the Python loop, with the speed-up and the bits' check);
   then the three child built-ins under the example drives through both loops.

Targets (issue 11): the 50-s run in at most 1 s (50x real time), and writing the folder faster
than simulating; (issue 26) gait-td-7y in-process at >= 50x real time, every built-in >= 30x.
On the shared 2-core machine, numbers under load are pessimistic; the CPU times say how much of
a wall time was this process. Run with
``python benchmarks/bench_loop.py [--duration 50] [--skip-compile] [--clinical-duration 10] [--only-clinical]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import numba  # noqa: E402

from pus6._native import kernels as native  # noqa: E402
from pus6._native.call import call_buffers  # noqa: E402
from pus6.control import kernels  # noqa: E402
from pus6.hardware import actuation_kernels  # noqa: E402
from pus6.model.conditioning import homogenised_condition  # noqa: E402
from pus6.model.dynamics import (  # noqa: E402
    TWIST_TERMS_SIZE,
    acceleration_from_terms,
    dynamics_terms,
    forward_dynamics,
    integrate_held_from,
    rk4_step,
    rk4_substeps,
    twist_terms,
    uncertainty_from_terms,
)  # noqa: E402
from pus6.model.kinematics import state_status  # noqa: E402
from pus6.results import (  # noqa: E402
    plots,  # noqa: E402
    run_metrics,
    save_run,
)
from pus6.results.figure_writer import figure_helper, write_figure  # noqa: E402
from pus6.results.timeseries import write_timeseries  # noqa: E402
from pus6.safety import SupervisorLimits  # noqa: E402
from pus6.safety.kernels import STATUS_SIZE  # noqa: E402
from pus6.safety.supervisor import kernel_limits, supervise_sample  # noqa: E402
from pus6.scenario import builtin_scenarios, load_scenario  # noqa: E402
from pus6.sim.compiled import compiled_case  # noqa: E402
from pus6.sweeps.spec import apply_values  # noqa: E402
from pus6.tables import write_csv  # noqa: E402

sys.path.insert(0, str(HERE.parent / "studies"))
from child_drives import BUILTINS as CHILD_BUILTINS  # noqa: E402
from child_drives import example_drives  # noqa: E402


def timed(function, *args, **kwargs):
    """``(result, wall s, cpu s)`` of one call."""
    wall, cpu = time.perf_counter(), time.process_time()
    out = function(*args, **kwargs)
    return out, time.perf_counter() - wall, time.process_time() - cpu


def _numba_kernels_run(scenario, **options):
    """``scenario.run(loop="compiled")`` with the loop's numba kernels instead of the generated C."""
    saved = native.native_kernels
    native.native_kernels = lambda: None
    try:
        return scenario.run(loop="compiled", **options)
    finally:
        native.native_kernels = saved


def loop_table(duration: float, rounds: int = 3):
    """The Python loop once; the compiled loop with its generated C kernels and with its numba
    kernels, alternating, ``rounds`` times each (best wall time shown)."""
    scenario = load_scenario("paper-case1").with_overrides(duration=duration)
    scenario.run(loop="compiled", duration=min(duration, 0.01))  # compile or load from cache first
    _numba_kernels_run(scenario, duration=min(duration, 0.01))
    runs = {"python": timed(scenario.run, loop="python")}
    variants = {
        "compiled, C": lambda: scenario.run(loop="compiled"),
        "compiled, numba": lambda: _numba_kernels_run(scenario),
    }
    for _ in range(rounds):
        for name, run in variants.items():
            measured = timed(run)
            if name not in runs or measured[1] < runs[name][1]:
                runs[name] = measured
    samples = runs["python"][0].time.size
    print(f"\n1. paper-case1, {duration:g} s at h = 1 ms ({samples} samples); compiled: best of {rounds}, alternating")
    print(f"{'loop':<16} {'kernels':<12} {'wall (s)':>9} {'cpu (s)':>8} {'RT (x)':>7} {'us/sample':>10}"
          f" {'wall_time_s':>12}")
    for loop, (result, wall, cpu) in runs.items():
        print(
            f"{loop:<16} {result.loop_kernels or '-':<12} {wall:>9.3f} {cpu:>8.3f} {duration / wall:>7.1f}"
            f" {1e6 * wall / samples:>10.1f} {result.wall_time_s:>12.3f}"
        )
    python, wall_p = runs["python"][0], runs["python"][1]
    compiled, wall_c = runs["compiled, C"][0], runs["compiled, C"][1]
    numba_kernels, wall_n = runs["compiled, numba"][0], runs["compiled, numba"][1]
    dx = np.max(np.abs(python.signals["x"] - compiled.signals["x"]))
    dn = np.max(np.abs(numba_kernels.signals["x"] - compiled.signals["x"]))
    print(f"speed-up {wall_p / wall_c:.1f}x over python, {wall_n / wall_c:.2f}x over the numba kernels; "
          f"max |x_python - x_compiled| = {dx:.3g}, |x_numba - x_C| = {dn:.3g} (m, rad); target: <= 1 s (50x RT)")
    return scenario, compiled


@numba.njit
def _repeat_integrate(n, x, v, a, tau, w, packed, exact, scale, h, substeps):
    acc = 0.0
    for _ in range(n):
        acc += integrate_held_from(x, v, a, tau, w, packed, exact, scale, h, substeps)[0][0]
    return acc


@numba.njit
def _repeat_controller(n, state, x, v, x_d, v_d, a_d, h, gains, packed, exact, scale):
    r1, r2, phi1, phi2, k1, k2, k3, k4, delta = gains
    acc = 0.0
    for _ in range(n):
        e1, e2, s, rho, gamma, hg, updated = kernels.digital_errors(state, x, v, x_d, v_d, h, r1, r2, phi1, phi2, k2)
        target = kernels.reaching_target(s, hg, k1, k3, k4, delta)
        w_eq = kernels.acceleration_for(e1, e2, h, s, r1, r2, phi1, phi2)
        w = kernels.acceleration_for(e1, e2, h, target, r1, r2, phi1, phi2)
        acc += kernels.digital_forces(x, v, a_d, w_eq, w, updated, packed, exact, scale)[0][0]
    return acc


@numba.njit
def _repeat_record(n, x, v, tau, w, plant_packed, plant_scale, model_packed, model_scale, exact, length):
    acc = 0.0
    work, model_work = np.empty(TWIST_TERMS_SIZE), np.empty(TWIST_TERMS_SIZE)
    model_terms = twist_terms(x, v, model_packed, exact, model_work)  # the controller's, shared
    for _ in range(n):
        terms = twist_terms(x, v, plant_packed, exact, work)
        acc += homogenised_condition(terms[3], length)
        a = acceleration_from_terms(terms, x, tau, w, exact, plant_scale)
        acc += uncertainty_from_terms(terms, model_terms, x, a, w, plant_scale, model_scale, exact)[0]
        acc += state_status(x, plant_packed, exact, 1e-6, 1e-6)
    return acc


@numba.njit
def _repeat_terms(n, x, v, packed, exact):
    acc = 0.0
    for _ in range(n):
        acc += dynamics_terms(x, v, packed, exact)[0][0, 0]
    return acc


@numba.njit
def _repeat_forward(n, x, v, tau, w, packed, exact, scale):
    acc = 0.0
    for _ in range(n):
        acc += forward_dynamics(x, v, tau, w, packed, exact, scale)[0]
    return acc


@numba.njit
def _repeat_rk4(n, x, v, tau, w, packed, exact, scale, dt):
    acc = 0.0
    for _ in range(n):
        acc += rk4_step(x, v, tau, w, packed, exact, scale, dt)[0][0]
    return acc


def kernel_table(scenario, result, repeats: int = 20000) -> None:
    """Microseconds per call of the dynamics kernels (best of 5, wall and CPU time)."""
    case = compiled_case(scenario.plant(), scenario.controller(), scenario.step)
    k = result.time.size // 2
    x, v, tau, w = (np.ascontiguousarray(result.signals[n][k]) for n in ("x", "x_dot", "tau", "wrench"))
    packed, scale = case.plant
    parts = {
        "dynamics_terms": (_repeat_terms, (x, v, packed, case.exact)),
        "forward_dynamics": (_repeat_forward, (x, v, tau, w, packed, case.exact, scale)),
        "rk4_step (4 forward_dynamics)": (_repeat_rk4, (x, v, tau, w, packed, case.exact, scale, scenario.step)),
    }
    print(f"\n   dynamics kernels, each in its own compiled loop ({repeats} calls, best of 5)")
    print(f"   {'kernel':<32} {'wall (us)':>10} {'cpu (us)':>9}")
    for label, (function, args) in parts.items():
        function(1, *args)
        runs = [timed(function, repeats, *args)[1:] for _ in range(5)]
        wall, cpu = min(r[0] for r in runs) / repeats, min(r[1] for r in runs) / repeats
        print(f"   {label:<32} {1e6 * wall:>10.2f} {1e6 * cpu:>9.2f}")


def breakdown_table(scenario, result, per_sample_s: float, repeats: int = 2000) -> None:
    case = compiled_case(scenario.plant(), scenario.controller(), scenario.step)
    k = result.time.size // 2
    sig = {name: np.ascontiguousarray(values[k]) for name, values in result.signals.items()}
    (plant_packed, plant_scale), (model_packed, model_scale) = case.plant, case.model
    substeps = rk4_substeps(scenario.step)
    x_ddot = forward_dynamics(sig["x"], sig["x_dot"], sig["tau"], sig["wrench"], plant_packed, case.exact, plant_scale)
    parts = {
        f"plant: integrate_held_from ({substeps} RK4 step(s), {4 * substeps - 1} dynamics)": (
            _repeat_integrate, (sig["x"], sig["x_dot"], x_ddot, sig["tau"], sig["wrench"], plant_packed, case.exact,
                                plant_scale, scenario.step, substeps),
        ),
        "controller: digital ADE-NFTSM sample": (
            _repeat_controller, (sig["dq_hat"], sig["x"], sig["x_dot"], sig["x_d"], sig["x_d_dot"], sig["x_d_ddot"],
                                 scenario.step, tuple(case.gains), model_packed, case.exact, model_scale),
        ),
        "record: plant terms, kappa, x_ddot, dq, pose check": (
            _repeat_record, (sig["x"], sig["x_dot"], sig["tau"], sig["wrench"], plant_packed, plant_scale, model_packed,
                             model_scale, case.exact, float(case.tolerances[6])),
        ),
    }
    print(f"\n2. one compiled sample ({1e6 * per_sample_s:.1f} us measured above), kernel by kernel")
    total = 0.0
    for label, (function, args) in parts.items():
        function(1, *args)
        best = min(timed(function, repeats, *args)[1] for _ in range(3)) / repeats
        total += best
        print(f"{label:<52} {1e6 * best:>7.1f} us  {100 * best / per_sample_s:>5.1f} %")
    print(f"{'sum of the kernels':<52} {1e6 * total:>7.1f} us  {100 * total / per_sample_s:>5.1f} %")


_FIRST_CALL = (
    "import time; from pus6.scenario import load_scenario; s = load_scenario('paper-case1');"
    "t = time.perf_counter(); s.run(loop='compiled', duration=0.01); print(time.perf_counter() - t)"
)


def compile_table() -> None:
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        calls = [
            float(subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, capture_output=True, text=True,
                                 check=True).stdout.split()[-1])
            for _ in range(2)
        ]
    print("\n3. the compiled loop's first call (0.01-s run) in a fresh process")
    print(f"empty numba cache (every kernel compiled): {calls[0]:7.2f} s")
    print(f"filled cache (loaded from disk):           {calls[1]:7.2f} s")


def writing_table(scenario, result) -> None:
    columns = result.columns()
    metrics = run_metrics(scenario, result)
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        rows = {
            "CSV, former writer (repr per value)": timed(write_csv, folder / "old.csv", columns)[1:],
            "CSV, pyarrow writer (pus6.results.timeseries)": timed(write_timeseries, folder / "new.csv", columns)[1:],
            "Parquet (pus6.results.timeseries)": timed(write_timeseries, folder / "t.parquet", columns, "parquet")[1:],
        }
        sizes = {label: (folder / name).stat().st_size for label, name in
                 zip(rows, ("old.csv", "new.csv", "t.parquet"))}

        makers = plots.closed_loop_figure_makers(result, "bench", metrics["disturbance_steps_s"])

        def figures(parallel: bool) -> None:
            with figure_helper(folder, makers, parallel) as mine:
                for name in mine:
                    write_figure(folder, name, makers[name])

        rows["four figures, one after the other"] = timed(figures, False)[1:]
        rows["four figures, every other one in a helper process"] = timed(figures, True)[1:]
        for fmt in ("csv", "parquet"):
            for with_plots in (False, True):
                label = f"save_run, {fmt}{', figures' if with_plots else ''}"
                rows[label] = timed(save_run, folder / label.replace(", ", "-"), scenario, result, with_plots, fmt)[1:]
    print(f"\n4. writing the results folder of that run ({result.time.size} rows, {len(columns)} columns)")
    print(f"   the simulation's wall_time_s: {result.wall_time_s:.3f} s (target: every save_run row below it)")
    print(f"{'what':<50} {'wall (s)':>9} {'cpu (s)':>8} {'size (MB)':>10} {'/ simulating':>12}")
    for label, (wall, cpu) in rows.items():
        size = f"{sizes[label] / 1e6:>10.1f}" if label in sizes else f"{'':>10}"
        print(f"{label:<50} {wall:>9.3f} {cpu:>8.3f} {size} {wall / result.wall_time_s:>12.2f}")
    print("   (cpu: this process only; the helper's time is not in it)")


#: Issue 26's targets (x real time): gait-td-7y in-process, and every built-in scenario.
GAIT_TARGET, BUILTIN_TARGET = 50.0, 30.0


def _verdict(factor: float, target: float) -> str:
    return f"{'PASS' if factor >= target else 'MISS'} (target >= {target:g}x)"


@numba.njit
def _repeat_drives(n, x, v, work, loss, lag, target, w, h, substeps, drive, stroke, packed, exact, scale, address,
                   buffers):
    acc = 0.0
    for _ in range(n):
        acc += actuation_kernels.advance(x, v, work, loss, lag, target, w, h, substeps, drive, stroke, packed, exact,
                                         scale, address, buffers)[0][0]
    return acc


def _drive_share(scenario, result, per_sample_s: float, repeats: int = 200) -> str:
    """The drives' RK4 interval (:func:`pus6.hardware.actuation_kernels.advance`) at a mid-run sample of
    ``result``, its substeps in numba and as the generated C side by side: microseconds per call and
    share of a compiled sample."""
    actuation, plant = scenario.actuation, scenario.plant()
    kernel, k = plant.kernel_data(), result.time.size // 2
    sig = {name: np.ascontiguousarray(values[k]) for name, values in result.signals.items()}
    target = np.ascontiguousarray(actuation.saturate(sig["tau"]))
    substeps = actuation.substeps(plant, scenario.step, sig["x"])
    args = (sig["x"], sig["x_dot"], sig["actuator_work"], sig["friction_loss"], target, target, sig["wrench"],
            scenario.step, substeps, actuation.kernel_arguments(),
            (actuation.stroke_min, actuation.stroke_max), kernel.packed, kernel.exact, kernel.scale)
    buffers = call_buffers()
    times = {}
    for name, address in (("numba", 0), ("generated C", native.kernel_addresses(kernel.exact)[3])):
        if address == 0 and name != "numba":
            continue  # no C compiler: the numba kernels only
        _repeat_drives(1, *args, address, buffers)
        times[name] = min(timed(_repeat_drives, repeats, *args, address, buffers)[1] for _ in range(3)) / repeats
    shares = ", ".join(f"{name} {1e6 * t:.1f} us ({100 * t / per_sample_s:.0f} % of the compiled sample)"
                       for name, t in times.items())
    return f"the drives' RK4 interval ({substeps} substeps at that sample's pose, {4 * substeps} dynamics evaluations): {shares}"


@numba.njit
def _repeat_count(n, M_t, J_inv, packed, scale, h, drive, certified):
    acc = 0
    for _ in range(n):
        if certified:
            acc += actuation_kernels.substeps_from_terms(M_t, J_inv, packed, scale, h, drive)
        else:
            acc += actuation_kernels.substeps_for_mass(
                actuation_kernels.slider_space_mass_from_terms(M_t, J_inv, packed, scale), h, drive)
    return acc


@numba.njit
def _repeat_supervise(n, status, x, x_dot, x_d, x_d_dot, x_d_ddot, h, packed, length, limits, screened):
    acc = 0.0
    for _ in range(n):
        acc += supervise_sample(status, 0.5, x, x_dot, x_d, x_d_dot, x_d_ddot, h, 0.0, packed, length, *limits,
                                screened)[0][0]
    return acc


def _best_us(function, repeats: int, *args) -> float:
    """Microseconds per call of ``function(repeats, *args)``'s loop, best of 3."""
    function(1, *args)
    return 1e6 * min(timed(function, repeats, *args)[1] for _ in range(3)) / repeats


def _screening_note(scenario, result, repeats: int = 5000) -> str:
    """The substep count (the Jacobi rotations' eigenvalue against the certified bounds) and the supervisor's
    sample (``kappa`` against the screened bound) at a mid-run sample of ``result``, side by side."""
    plant, k = scenario.plant(), result.time.size // 2
    kernel, sig = plant.kernel_data(), {name: np.ascontiguousarray(values[k]) for name, values in result.signals.items()}
    M_t, _, _, J_inv, _, _, _ = twist_terms(sig["x"], sig["x_dot"], kernel.packed, kernel.exact,
                                            np.empty(TWIST_TERMS_SIZE))
    count = (M_t.copy(), J_inv.copy(), kernel.packed, kernel.scale, scenario.step, scenario.actuation.kernel_arguments())
    limits, model = scenario.supervisor_limits(), scenario.model()
    which = "its limits" if limits is not None else "the default limits: the run has no supervisor"
    model_kernel = model.kernel_data()
    supervise = (np.zeros(STATUS_SIZE), sig["x_meas"], sig["x_dot_meas"], sig["x_d"], sig["x_d_dot"], sig["x_d_ddot"],
                 scenario.step, model_kernel.packed, model_kernel.length,
                 kernel_limits(limits or SupervisorLimits.for_mechanism(model)))
    times = [_best_us(_repeat_count, repeats, *count, certified) for certified in (False, True)]
    times += [_best_us(_repeat_supervise, repeats, *supervise, screened) for screened in (False, True)]
    return (f"the substep count: eigenvalue {times[0]:.2f} us, certified bounds {times[1]:.2f} us; "
            f"the supervisor's sample ({which}): kappa {times[2]:.2f} us, screened {times[3]:.2f} us")


def clinical_table(duration: float, rounds: int = 2) -> None:
    """gait-td-7y through both loops side by side, then every built-in through the compiled loop."""
    gait = load_scenario("gait-td-7y").with_overrides(duration=duration)
    for loop in ("compiled", "python"):
        gait.run(loop=loop, duration=0.01)  # compile or load from cache first
    python = timed(gait.run, loop="python")
    compiled = min((timed(gait.run, loop="compiled") for _ in range(rounds)), key=lambda r: r[1])
    same = all(np.array_equal(python[0].signals[n], compiled[0].signals[n]) for n in python[0].signals)
    print(f"\n5. clinical runs: gait-td-7y, {duration:g} s (encoders, drives, payload); compiled best of {rounds}")
    print(f"{'loop':<10} {'wall (s)':>9} {'cpu (s)':>8} {'RT (x)':>7} {'us/sample':>10}")
    samples = python[0].time.size
    for name, (_, wall, cpu) in (("python", python), ("compiled", compiled)):
        print(f"{name:<10} {wall:>9.3f} {cpu:>8.3f} {duration / wall:>7.1f} {1e6 * wall / samples:>10.1f}")
    print(f"speed-up {python[1] / compiled[1]:.1f}x; every signal bit for bit equal: {same}; "
          f"gait-td-7y compiled {duration / compiled[1]:.1f}x real time: {_verdict(duration / compiled[1], GAIT_TARGET)}")
    print("   " + _drive_share(gait, compiled[0], compiled[1] / samples))
    print("   " + _screening_note(gait, compiled[0]))
    print(f"\n   every built-in through the compiled loop, {duration:g} s each, best of {rounds}; with the child in")
    print("   the loop also through the Python loop (once) and whether the bits agree")
    print(f"   {'scenario':<24} {'wall (s)':>9} {'RT (x)':>7}  verdict")
    for name in sorted(builtin_scenarios()):
        scenario = load_scenario(name).with_overrides(duration=duration)
        run = min((timed(scenario.run, loop="compiled") for _ in range(rounds)), key=lambda r: r[1])
        assert run[0].loop == "compiled", name
        wall = run[1]
        note = "" if scenario.child is None else "  " + _child_note(scenario, run[0], wall)
        print(f"   {name:<24} {wall:>9.3f} {duration / wall:>7.1f}  {_verdict(duration / wall, BUILTIN_TARGET)}{note}")
    print("\n   the child built-ins under the example drives (gait-td-7y's [actuation], friction feed-forward 0.8:")
    print(f"   studies/child_drives.py), compiled (best of {rounds}) beside the Python loop; not built-ins, no target")
    print(f"   {'scenario':<24} {'wall (s)':>9} {'RT (x)':>7}")
    for name in CHILD_BUILTINS:
        scenario = apply_values(load_scenario(name), {**example_drives(), "actuation.friction_compensation": 0.8,
                                                      "duration": duration})
        scenario.run(loop="compiled", duration=0.01)
        run = min((timed(scenario.run, loop="compiled") for _ in range(rounds)), key=lambda r: r[1])
        assert run[0].loop == "compiled" and run[0].stable, (name, run[0].failure)
        print(f"   {name:<24} {run[1]:>9.3f} {duration / run[1]:>7.1f}  {_child_note(scenario, run[0], run[1])}")


def _child_note(scenario, compiled, wall: float) -> str:
    """A child run through the Python loop beside its compiled run: the Python loop's real-time factor, the
    speed-up and whether every signal is the same bits."""
    scenario.run(loop="python", duration=0.01)  # its kernels compiled or loaded from cache first
    python, python_wall, _ = timed(scenario.run, loop="python")
    same = all(np.array_equal(values, compiled.signals[n], equal_nan=True) for n, values in python.signals.items())
    return (f"(child; Python loop {scenario.duration / python_wall:.1f}x, speed-up {python_wall / wall:.1f}x, "
            f"bits equal: {same})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=50.0, help="simulated time of paper-case1 (s), default 50")
    parser.add_argument("--skip-compile", action="store_true", help="skip the first-compile measurement (slow)")
    parser.add_argument("--clinical-duration", type=float, default=10.0,
                        help="simulated time of each clinical run (s), default 10")
    parser.add_argument("--only-clinical", action="store_true", help="run only the clinical runs (part 5)")
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    if args.only_clinical:
        clinical_table(args.clinical_duration)
        print(f"\nload average after: {os.getloadavg()[0]:.2f}")
        return
    scenario, compiled = loop_table(args.duration)
    breakdown_table(scenario, compiled, compiled.wall_time_s / compiled.time.size)
    kernel_table(scenario, compiled)
    writing_table(scenario, compiled)
    clinical_table(args.clinical_duration)
    if not args.skip_compile:
        compile_table()
    print(f"\nload average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
