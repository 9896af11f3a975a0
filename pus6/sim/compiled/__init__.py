"""The compiled in-process loop: a whole sampled closed-loop run in numba.

:func:`pus6.sim.simulation.simulate` runs a sampled run here when it can (``loop="auto"``, the
default) or when asked (``loop="compiled"``); ``loop="python"`` keeps its Python loop. Both
call the same kernels (:mod:`pus6.model.dynamics`, :mod:`pus6.control.kernels`,
:mod:`pus6.model.conditioning`), so their results agree to rounding (tests/test_compiled_loop.py:
within 1e-9 m and rad over the paper's 50-s cases); the compiled loop only avoids the Python
work between the kernel calls. docs/performance.md gives the numbers.

* :mod:`pus6.sim.compiled.adapter` – which runs are supported and their plant and controller as arrays;
* :mod:`pus6.sim.compiled.loop` – the compiled samples;
* :mod:`pus6.sim.compiled.runner` – chunks, reference and wrench samples, stop requests, progress;
* :mod:`pus6.sim.compiled.native` and :mod:`pus6.sim.compiled.c_call` – the plant's RK4 step and the
  dynamics terms as C generated from the same kernels (:mod:`pus6.codegen.loop`), built once and
  called from the loop; same bits as the numba kernels, which run where no C compiler is at hand.

Supported: sampled mode with every controller kind of :data:`pus6.control.registry.CONTROLLER_KINDS`
(the digital ADE-NFTSM at its design period, the zero-order hold of the ADE-NFTSM, NFTSM,
computed-torque PD and SMC laws, and any kind registered later: the loop calls the kind's sampled
form, :mod:`pus6.control.sampled`, as a first-class function), with or
without a force limit, any trajectory and any disturbance (evaluated by their own Python code at
the sample times, one chunk at a time). Not supported, and so run by the Python loop under
``"auto"``: other controllers and wrappers (e.g. the safety supervisor), the digital law's
ablation switches ``predict`` and ``implicit_reaching`` off, sensing, actuation, continuous mode.
"""

from __future__ import annotations

from collections.abc import Mapping

from ...control import Controller
from ...errors import InputError
from ...model.mechanism import Mechanism
from .adapter import CompiledCase, compiled_case
from .runner import run_compiled

__all__ = ["LOOPS", "choose_loop", "compiled_case", "run_compiled", "CompiledCase"]

#: Values of ``simulate(loop=...)`` and ``pus6 run --loop``.
LOOPS = ("auto", "python", "compiled")


def choose_loop(
    loop: str, plant: Mechanism, controller: Controller, step: float, python_only: Mapping[str, bool]
) -> CompiledCase | None:
    """The compiled case to run, or None for the Python loop.

    Parameters
    ----------
    loop : {"auto", "python", "compiled"}
        The requested loop.
    plant, controller, step
        The run's plant, controller and sampling period (s).
    python_only : mapping of str to bool
        Features of the run that only the Python loop has (``{"sensing": True, ...}``).

    Raises
    ------
    InputError
        For an unknown ``loop``, or ``"compiled"`` for a run it does not support (naming why).
    """
    if loop not in LOOPS:
        raise InputError(f"loop must be one of {', '.join(LOOPS)}, got {loop!r}")
    if loop == "python":
        return None
    case = compiled_case(plant, controller, step, python_only)
    if isinstance(case, str):
        if loop == "compiled":
            raise InputError(f"loop='compiled' does not support {case}; use loop='auto' or 'python'")
        return None
    return case
