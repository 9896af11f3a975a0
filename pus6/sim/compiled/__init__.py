"""The compiled in-process loop: a whole sampled closed-loop run in numba.

:func:`pus6.sim.simulation.simulate` runs a sampled run here when it can (``loop="auto"``, the
default) or when asked (``loop="compiled"``); ``loop="python"`` keeps its Python loop. Both
call the same kernels (:mod:`pus6.model.dynamics`, :mod:`pus6.control.kernels`,
:mod:`pus6.model.conditioning`, :mod:`pus6.hardware`, :mod:`pus6.safety.kernels`) in the same
order, so their results are the same bits (tests/test_compiled_loop.py: every recorded signal of
every built-in scenario and of variations of sensing, drives and supervisor); the compiled loop
only avoids the Python work between the kernel calls. docs/performance.md gives the numbers.

* :mod:`pus6.sim.compiled.adapter` – which runs are supported and their plant, controller, sensing and drives as arrays;
* :mod:`pus6.sim.compiled.loop` – the compiled samples;
* :mod:`pus6.sim.compiled.stages` – their encoder chain, controller with supervisor and drives;
* :mod:`pus6.sim.compiled.runner` – chunks, their inputs (reference, wrench, e-stop, encoder noise),
  stop requests, progress;
* :mod:`pus6.sim.compiled.entry` – the compiled chunk called with its arguments typed once per run;
* :mod:`pus6.sim.compiled.carry` – the state carried between samples and its hand-over to the Python loop;
* :mod:`pus6.sim.compiled.child` and :mod:`pus6.sim.compiled.child_runner` – the same for a run with the
  child in the loop (:mod:`pus6.sim.child_loop`'s samples, its hand-over to that loop);
* :mod:`pus6._native.kernels` and :mod:`pus6.sim.compiled.c_call` – the plant's RK4 step and the
  dynamics terms as C generated from the same kernels (:mod:`pus6.codegen.loop`), built once and
  called from the loop; same bits as the numba kernels, which run where no C compiler is at hand.

Supported: sampled mode with every controller kind of :data:`pus6.control.registry.CONTROLLER_KINDS`
(the digital ADE-NFTSM at its design period, with any of its ablation switches, the zero-order hold
of the ADE-NFTSM, NFTSM, computed-torque PD and SMC laws, and any kind registered later: the loop
calls the kind's sampled form, :mod:`pus6.control.sampled`, as a first-class function), with or
without a force limit, with or without the safety supervisor (:class:`pus6.safety.Supervised`:
every limit, the stop, the e-stop by time or by a callable), ideal sensing or the encoder chain
(quantisation, noise, delay, forward kinematics, rate filter), ideal actuators or the drives
(saturation, current-loop lag, speed limiter, friction, end stops, their substeps), any trajectory
and any disturbance (evaluated by their own Python code at the sample times, one chunk at a
time), with or without the child in the loop (every assistance mode, the F/T sensor, the
interaction-force limit, the interaction force from the F/T sensor or from the law's estimate, ideal
actuators or the drives):
every built-in scenario. Not supported, and so run by the Python loop under ``"auto"``:
other controllers and wrappers, a step other than the digital law's design period, plant and
model on different Euler-rate maps, continuous mode, numba turned off (``NUMBA_DISABLE_JIT=1``: the
loop's C calls are numba intrinsics, which plain Python cannot run).
"""

from __future__ import annotations

from collections.abc import Mapping

from numba import config as numba_config

from ...control import Controller
from ...errors import InputError
from ...hardware.actuation import Drives
from ...hardware.sensing import Sensing
from ...model.mechanism import Mechanism
from .adapter import CompiledCase, compiled_case
from .runner import run_compiled

__all__ = ["LOOPS", "choose_loop", "supported_case", "compiled_case", "run_compiled", "CompiledCase"]

#: Values of ``simulate(loop=...)`` and ``pus6 run --loop``.
LOOPS = ("auto", "python", "compiled")
#: What the compiled loop needs that a run may lack: numba's compiler (off with ``NUMBA_DISABLE_JIT=1``).
NO_JIT = "numba turned off (NUMBA_DISABLE_JIT=1)"


def choose_loop(
    loop: str,
    plant: Mechanism,
    controller: Controller,
    step: float,
    python_only: Mapping[str, bool],
    sensing: Sensing | None = None,
    drives: Drives | None = None,
) -> CompiledCase | None:
    """The compiled case to run, or None for the Python loop.

    Parameters
    ----------
    loop : {"auto", "python", "compiled"}
        The requested loop.
    plant, controller, step
        The run's plant, controller and sampling period (s).
    python_only : mapping of str to bool
        Features of the run that only the Python loop has (``{"continuous mode": True}``).
    sensing, drives
        The run's encoder chain and drives (None: ideal), :func:`compiled_case`.

    Raises
    ------
    InputError
        For an unknown ``loop``, or ``"compiled"`` for a run it does not support (naming why).
    """
    if loop not in LOOPS:
        raise InputError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
    if loop == "python":
        return None
    case = supported_case(plant, controller, step, python_only, sensing, drives)
    if isinstance(case, str):
        if loop == "compiled":
            raise InputError(f"loop='compiled' does not support {case}; use loop='auto' or 'python'")
        return None
    return case


def supported_case(
    plant: Mechanism,
    controller: Controller,
    step: float,
    python_only: Mapping[str, bool],
    sensing: Sensing | None = None,
    drives: Drives | None = None,
) -> CompiledCase | str:
    """:func:`compiled_case` in this process: the case ``loop="auto"`` runs, or the phrase naming why
    the run needs the Python loop (numba turned off, :data:`NO_JIT`, among the reasons).

    Parameters
    ----------
    plant, controller, step, python_only, sensing, drives
        As in :func:`choose_loop`.
    """
    return compiled_case(plant, controller, step, {**python_only, NO_JIT: bool(numba_config.DISABLE_JIT)}, sensing,
                         drives)
