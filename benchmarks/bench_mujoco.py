"""pus6 against MuJoCo on the same mechanism: accuracy and cost per simulated millisecond.

Run with ``python benchmarks/bench_mujoco.py`` (needs ``pip install '.[bench]'``, i.e. ``mujoco``;
without it the script says so and exits 0). The mechanism is built in MuJoCo by
``benchmarks/mujoco_model.py`` (slide joints, ball joints, ``connect`` loop closures, Newton
solver). Both simulators run the same 1 s open loop from the home pose, the slider forces held
over each 1-ms sample: the forces that hold the home pose plus 2 N at 2 Hz on every slider and
0.1 N at 3 Hz with the phase of each leg 60 degrees apart (the platform rises 13 cm and rolls
0.1 rad). The script prints

(a) the two references against each other (pus6: RK4 with 64 steps per millisecond; MuJoCo: RK4
    with 16 steps per millisecond) at two constraint impedances, which shows that their
    difference is MuJoCo's constraint softness, and its extrapolation to hard constraints;
(b) the error of each simulator against its own reference at several steps, and the MuJoCo
    step that reaches pus6's accuracy at 1 ms (position and angles both);
(c) the cost per simulated millisecond, each simulator driven once per millisecond from Python
    (``Mechanism.integrate_held``; ``mj_step`` with ``nstep``) and in compiled loops (the
    numba kernel ``integrate_held`` in a numba loop, and the checked step that the batch integrator
    and the single call take, ``integrate_held_checked``, with its RK4 steps as the generated C, in a
    numba loop; ``mujoco.rollout``), side by side in one run
    with the ratios and PASS/MISS for the targets of issue 26: at least 3x faster than MuJoCo's
    RK4 at equal accuracy (in position and angles; the ratio at equal accuracy in position alone
    is printed too where it differs), at least 1.5x faster than MuJoCo's Euler at 1 ms while
    fourth-order accurate. Each cost is the best of several alternating repeats (the machine is
    shared).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from collections.abc import Callable
from datetime import date
from pathlib import Path

import numba
import numpy as np

from pus6 import Mechanism, MechanismParameters
from pus6._native.call import call_buffers
from pus6._native.kernels import KERNELS, kernel_addresses
from pus6.model.dynamics import integrate_held, integrate_held_checked
from pus6.model.mechanism import EULER_TOLERANCE, TRANSMISSION_TOLERANCE

try:
    import mujoco
    from mujoco import rollout
except ImportError:  # the optional dependency group "bench"
    mujoco = None
else:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from mujoco_model import IMPEDANCE, MujocoPeer

#: Sample period (s) over which the forces are held, and the run's length in samples.
SAMPLE, SAMPLES = 1e-3, 1000
#: RK4 steps per sample of the two references.
PUS6_REFERENCE, MUJOCO_REFERENCE = 64, 16
#: MuJoCo steps per sample tried for equal accuracy (RK4) and shown (Euler).
RK4_STEPS, EULER_STEPS = (1, 2, 3, 4, 6, 8), (1, 4, 16)
#: A softer impedance than MuJoCo's hardest, to show that the references' difference scales with it.
SOFTER = 0.999
#: Targets of issue 26: speed-up over MuJoCo's RK4 at equal accuracy and over its Euler at 1 ms;
#: the order of accuracy counted as fourth.
TARGET_RK4, TARGET_EULER, FOURTH_ORDER = 3.0, 1.5, 3.5
#: The driver of pus6's checked step with the generated C RK4 step in a compiled loop (against ``mujoco.rollout``).
COMPILED_C = "compiled, C"


def excitation(mech: Mechanism) -> np.ndarray:
    """The slider forces (N) of each sample, shape (SAMPLES, 6)."""
    home = mech.params.home_pose
    hold = mech.inverse_dynamics(home, np.zeros(6), np.zeros(6))
    t = np.arange(SAMPLES)[:, None] * SAMPLE
    phase = 2.0 * np.pi * np.arange(6) / 6.0
    return hold + 2.0 * np.sin(2.0 * np.pi * 2.0 * t) + 0.1 * np.sin(2.0 * np.pi * 3.0 * t + phase)


def pus6_run(mech: Mechanism, forces: np.ndarray, substeps: int) -> np.ndarray:
    """Poses (m, rad) at every sample, shape (SAMPLES + 1, 6), RK4 with ``substeps`` per sample."""
    x, x_dot = mech.params.home_pose.copy(), np.zeros(6)
    poses = [x]
    for tau in forces:
        x, x_dot = mech.integrate_held(x, x_dot, tau, None, SAMPLE, substeps)
        poses.append(x)
    return np.array(poses)


def mujoco_run(params: MechanismParameters, forces: np.ndarray, integrator: str, nstep: int,
               impedance: float = 0.0) -> tuple[np.ndarray, float]:
    """Poses (m, rad) at every sample with ``nstep`` MuJoCo steps per sample, and the largest
    loop-closure violation at the end (m)."""
    peer = MujocoPeer(params, SAMPLE / nstep, integrator, impedance or IMPEDANCE)
    peer.set_state(params.home_pose, np.zeros(6))
    poses = [peer.pose()]
    for tau in forces:
        peer.step_held(tau, nstep)
        poses.append(peer.pose())
    return np.array(poses), peer.constraint_residual()


def errors(poses: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
    """Largest position error (m) and angle error (rad) over the run."""
    diff = np.abs(poses - reference)
    return float(diff[:, :3].max()), float(diff[:, 3:].max())


def agreement(params: MechanismParameters, forces: np.ndarray, reference: np.ndarray) -> None:
    """(a): the references against each other, at two impedances and extrapolated."""
    motion = float(np.ptp(reference[:, :3], axis=0).max())
    print(f"(a) references: pus6 RK4 {PUS6_REFERENCE} steps/ms, MuJoCo RK4 {MUJOCO_REFERENCE} steps/ms, "
          f"Newton (tolerance 1e-12); largest motion {motion * 1e3:.1f} mm")
    by_impedance = {}
    for impedance in (SOFTER, IMPEDANCE):
        poses, residual = mujoco_run(params, forces, "RK4", MUJOCO_REFERENCE, impedance)
        by_impedance[impedance] = poses
        position, angle = errors(poses, reference)
        print(f"    MuJoCo (impedance {impedance}) - pus6: {position:.2e} m, {angle:.2e} rad "
              f"({np.log10(motion / position):.1f} digits of the motion); loop-closure violation {residual:.1e} m")
    soft, hard = 1.0 - SOFTER, 1.0 - IMPEDANCE
    extrapolated = by_impedance[IMPEDANCE] + (by_impedance[IMPEDANCE] - by_impedance[SOFTER]) * hard / (soft - hard)
    position, angle = errors(extrapolated, reference)
    softness = position < 1e-3 * errors(by_impedance[IMPEDANCE], reference)[0]
    verdict = ("the difference is MuJoCo's constraint softness" if softness else
               "NOT explained by MuJoCo's constraint softness: the two models differ")
    print(f"    extrapolated linearly in (1 - impedance) to hard constraints: {position:.2e} m, {angle:.2e} rad: "
          + verdict)


def accuracy(mech: Mechanism, forces: np.ndarray, reference: np.ndarray) -> tuple[float, int, int]:
    """(b): errors against each simulator's own reference. Returns pus6's observed order and MuJoCo's
    RK4 steps per sample that reach pus6's accuracy at 1 ms in position and angles, and in
    position alone (0 if none of :data:`RK4_STEPS` does)."""
    params = mech.params
    print("(b) error against each simulator's own reference over the run: position (m), angle (rad)")
    ours = {n: errors(pus6_run(mech, forces, n), reference) for n in (1, 2)}
    order = float(np.log2(ours[1][0] / ours[2][0]))
    for n, (position, angle) in ours.items():
        print(f"    pus6 RK4,    {SAMPLE / n * 1e6:6.1f} µs step: {position:.2e} {angle:.2e}")
    print(f"    pus6 observed order (1 ms vs 0.5 ms, position): {order:.2f}")
    mj_reference = mujoco_run(params, forces, "RK4", MUJOCO_REFERENCE)[0]
    position, angle = errors(mujoco_run(params, forces, "RK4", 2 * MUJOCO_REFERENCE)[0], mj_reference)
    print(f"    MuJoCo's reference against {2 * MUJOCO_REFERENCE} steps/ms: {position:.2e} {angle:.2e} "
          "(its round-off, the floor of the MuJoCo errors below)")
    equal, equal_position, euler = 0, 0, np.nan
    for integrator, steps in (("RK4", RK4_STEPS), ("Euler", EULER_STEPS)):
        for n in steps:
            position, angle = errors(mujoco_run(params, forces, integrator, n)[0], mj_reference)
            euler = position if (integrator, n) == ("Euler", 1) else euler
            rk4 = integrator == "RK4" and position <= ours[1][0]
            reached = rk4 and not equal and angle <= ours[1][1]
            equal = n if reached else equal
            equal_position = equal_position or (n if rk4 else 0)
            print(f"    MuJoCo {integrator:<5} {SAMPLE / n * 1e6:6.1f} µs step: {position:.2e} {angle:.2e}"
                  + ("   <- equal accuracy to pus6 at 1 ms" if reached else ""))
    print(f"    MuJoCo's Euler is first order: pus6's position error at 1 ms would take it about "
          f"{euler / ours[1][0]:.0e} steps per ms")
    return order, equal, equal_position


def best_of(runs: dict[str, Callable[[], object]], repeats: int) -> dict[str, float]:
    """Best wall time (s) of each run over ``repeats`` rounds, the runs alternating in each round."""
    for run in runs.values():
        run()  # compile, warm up
    best = dict.fromkeys(runs, np.inf)
    for _ in range(repeats):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            best[name] = min(best[name], time.perf_counter() - start)
    return best


@numba.njit(cache=False)
def _kernel_loop(x, x_dot, forces, packed, exact, scale):
    """pus6's compiled ``integrate_held``, one 1-ms RK4 step per sample, in a compiled loop."""
    wrench = np.zeros(6)
    for k in range(forces.shape[0]):
        x, x_dot, _ = integrate_held(x, x_dot, forces[k], wrench, packed, exact, scale, 1e-3, 1)
    return x, x_dot


@numba.njit(cache=False)
def _checked_loop(x, x_dot, forces, packed, exact, scale, address, buffers):
    """pus6's checked step (:func:`pus6.model.dynamics.integrate_held_checked`: finite arguments, the start
    and the end pose checked), one 1-ms RK4 step per sample by the generated C at ``address``, in a
    compiled loop."""
    wrench = np.zeros(6)
    for k in range(forces.shape[0]):
        x, x_dot, _ = integrate_held_checked(x, x_dot, forces[k], wrench, packed, exact, scale, 1e-3, 1,
                                             TRANSMISSION_TOLERANCE, EULER_TOLERANCE, address, buffers)
    return x, x_dot


def _mujoco_python(peer, forces: np.ndarray, nstep: int) -> Callable[[], None]:
    def run() -> None:
        peer.set_state(peer.mech.params.home_pose, np.zeros(6))
        for tau in forces:
            peer.step_held(tau, nstep)
    return run


def _mujoco_rollout(peer, forces: np.ndarray, nstep: int) -> Callable[[], object]:
    peer.set_state(peer.mech.params.home_pose, np.zeros(6))
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    start = np.empty(mujoco.mj_stateSize(peer.model, spec))
    mujoco.mj_getState(peer.model, peer.data, start, spec)
    control = np.repeat(forces, nstep, axis=0)[None]
    return lambda: rollout.rollout(peer.model, peer.data, start[None], control)


def costs(mech: Mechanism, forces: np.ndarray, rk4_steps: list[int], repeats: int) -> dict[tuple[str, str], float]:
    """(c): µs per simulated millisecond of pus6, MuJoCo's RK4 at each of ``rk4_steps`` per sample
    and its Euler at 1 ms, keyed by (simulator, driver), the driver "Python" or "compiled"."""
    params, home, zero = mech.params, mech.params.home_pose, np.zeros(6)
    kernel = mech.kernel_data()
    address = int(kernel_addresses(kernel.exact)[KERNELS.index("loop_rk4_step")])
    buffers = call_buffers()
    runs = {
        ("pus6", "Python"): lambda: pus6_run(mech, forces, 1),
        ("pus6", "compiled"): lambda: _kernel_loop(home.copy(), zero.copy(), forces, kernel.packed, kernel.exact,
                                                   kernel.scale),
    }
    if address:  # the generated C (CasADi and a C compiler) is at hand
        runs[("pus6", COMPILED_C)] = lambda: _checked_loop(home.copy(), zero.copy(), forces, kernel.packed,
                                                           kernel.exact, kernel.scale, address, buffers)
    for name, integrator, nstep in [*((f"RK4 x{n}", "RK4", n) for n in rk4_steps), ("Euler x1", "Euler", 1)]:
        peer = MujocoPeer(params, SAMPLE / nstep, integrator)
        runs[(name, "Python")] = _mujoco_python(peer, forces, nstep)
        runs[(name, "compiled")] = _mujoco_rollout(peer, forces, nstep)
    per_ms = {key: seconds / SAMPLES * 1e6 for key, seconds in best_of(runs, repeats).items()}
    print("(c) cost per simulated millisecond (µs), best of alternating repeats; Python: one call per ms "
          "(integrate_held, mj_step with nstep), compiled: numba loop over the kernel, mujoco.rollout; "
          f"{COMPILED_C}: numba loop over integrate_held_checked with the generated C RK4 step")
    for (name, driver), value in per_ms.items():
        label = "pus6, 1 ms RK4" if name == "pus6" else f"MuJoCo {name} per ms"
        print(f"    {label:<24} {driver:<9} {value:8.2f}")
    return per_ms


def verdicts(per_ms: dict[tuple[str, str], float], equal: int, equal_position: int, order: float) -> None:
    """The targets, each with its ratio and PASS/MISS, for both ways of driving the simulators."""
    print("targets (issue 26):")
    for driver, peer in (("Python", "Python"), ("compiled", "compiled"), (COMPILED_C, "compiled")):
        if ("pus6", driver) not in per_ms:
            print(f"    {driver}: not measured (the generated C could not be built here)")
            continue
        ours = per_ms[("pus6", driver)]
        if equal:
            ratio = per_ms[(f"RK4 x{equal}", peer)] / ours
            print(f"    {driver} loops: >= {TARGET_RK4:g}x faster than MuJoCo's RK4 at equal accuracy "
                  f"(its step {SAMPLE / equal * 1e6:.1f} µs): {ratio:.2f}x -> {'PASS' if ratio >= TARGET_RK4 else 'MISS'}")
        else:
            print(f"    {driver} loops: >= {TARGET_RK4:g}x faster than MuJoCo's RK4 at equal accuracy: MuJoCo reached "
                  f"pus6's accuracy at none of {RK4_STEPS} steps per ms -> MISS (not measured)")
        if equal_position and equal_position != equal:
            ratio = per_ms[(f"RK4 x{equal_position}", peer)] / ours
            print(f"        (equal accuracy in position alone: its step {SAMPLE / equal_position * 1e6:.1f} µs, "
                  f"{ratio:.2f}x)")
        ratio = per_ms[("Euler x1", peer)] / ours
        passed = ratio >= TARGET_EULER and order >= FOURTH_ORDER
        print(f"    {driver} loops: >= {TARGET_EULER:g}x faster than MuJoCo's Euler at 1 ms while 4th-order accurate "
              f"(order {order:.2f}): {ratio:.2f}x -> {'PASS' if passed else 'MISS'}")


def main(argv: list[str] | None = None) -> int:
    """Print (a), (b), (c) and the verdicts; 0 also when MuJoCo is not installed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="repeats per cost; the best is kept (default 5)")
    args = parser.parse_args(argv)
    if mujoco is None:
        print("skipped: MuJoCo is not installed (pip install '.[bench]')")
        return 0
    print(f"{date.today()}, {platform.machine()}, {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}, "
          f"MuJoCo {mujoco.__version__}, numba {numba.__version__}")
    mech = Mechanism.paper()
    forces = excitation(mech)
    reference = pus6_run(mech, forces, PUS6_REFERENCE)
    agreement(mech.params, forces, reference)
    order, equal, equal_position = accuracy(mech, forces, reference)
    rk4_steps = sorted({n for n in (equal, equal_position) if n})
    verdicts(costs(mech, forces, rk4_steps, args.repeats), equal, equal_position, order)
    return 0


if __name__ == "__main__":
    sys.exit(main())
