"""The functions of the native scenario FMU: pus6's trajectories and disturbances at a symbolic time.

``scenario_case1`` and ``scenario_case2`` evaluate the built-in scenarios ``paper-case1`` and
``paper-case2`` (their trajectory and disturbance objects, as ``pus6 run`` loads them);
``scenario_custom`` the FMU's custom setting (``case = 0`` in ``fmu_src/scenario.py``): an
:class:`~pus6.inputs.trajectories.AffineSinusoidTrajectory` with one sinusoid per axis and the sum of
a :class:`~pus6.inputs.disturbances.SinusoidDisturbance` and a :class:`~pus6.inputs.disturbances.StepDisturbance`,
whose parameters are inputs of the generated function. Each returns ``x_d, x_d_dot, x_d_ddot,
wrench`` at ``t``.
"""

from __future__ import annotations

import contextlib
import importlib
import types

import casadi
import numpy

from ..inputs import disturbances, trajectories
from ..scenario import load_scenario
from .symbolic import Sym, SymbolicNumpy, function, symbolic_kernels, symbols, vector

__all__ = ["scenario_functions"]

_OUTPUTS = ("x_d", "x_d_dot", "x_d_ddot", "wrench")


def _symbolic_math() -> types.SimpleNamespace:
    """``math`` for symbols: the functions the disturbances use."""
    numpy_like = SymbolicNumpy()
    return types.SimpleNamespace(sin=numpy_like.sin, cos=numpy_like.cos, inf=numpy.inf, pi=numpy.pi)


@contextlib.contextmanager
def _symbolic_scenarios():
    """:func:`~pus6.codegen.symbolic.symbolic_kernels` plus symbolic ``np``/``math`` in the
    trajectory and disturbance modules."""
    modules = [importlib.import_module(m.__name__) for m in (trajectories, disturbances)]
    saved = [(m.np, m.math) for m in modules]
    with symbolic_kernels():
        try:
            for m in modules:
                m.np, m.math = SymbolicNumpy(), _symbolic_math()
            yield
        finally:
            for m, (np_saved, math_saved) in zip(modules, saved):
                m.np, m.math = np_saved, math_saved


def _bare(cls: type, **attributes):
    """An instance of ``cls`` with the given attributes and no validation (symbolic values)."""
    instance = object.__new__(cls)
    for name, value in attributes.items():
        setattr(instance, name, value)
    return instance


def _evaluate(trajectory, disturbance, t: Sym) -> dict[str, numpy.ndarray]:
    sample = trajectory._evaluate_scalar(t)
    return dict(zip(_OUTPUTS, (sample.x, sample.x_dot, sample.x_ddot, disturbance(t))))


def scenario_functions() -> list[casadi.Function]:
    """``scenario_case1(t)``, ``scenario_case2(t)`` and ``scenario_custom(t, parameters...)``."""
    functions = []
    for case in (1, 2):
        scenario = load_scenario(f"paper-case{case}")
        t_sym, t = symbols("t", 1)
        with _symbolic_scenarios():
            out = _evaluate(scenario.trajectory(), scenario.disturbance(), t[0])
        functions.append(function(
            f"scenario_case{case}", [t_sym], [vector(out[n]) for n in _OUTPUTS], ["t"], list(_OUTPUTS)
        ))
    sizes = {"t": 1, "offset": 6, "rate": 6, "amplitude": 6, "phase": 6, "wrench_amplitude": 6, "step_value": 6,
             "omega": 1, "wrench_omega": 1, "step_start": 1, "step_end": 1}
    syms, values = zip(*(symbols(n, size) for n, size in sizes.items()))
    v = dict(zip(sizes, values))
    with _symbolic_scenarios():
        trajectory = _bare(trajectories.AffineSinusoidTrajectory, name="custom", offset=v["offset"], rate=v["rate"])
        axes = numpy.eye(6)
        amplitudes = numpy.array([[v["amplitude"][k] * axes[k, j] for j in range(6)] for k in range(6)], dtype=object)
        trajectory._prepare(numpy.array([v["omega"][0]] * 6, dtype=object), v["phase"], amplitudes)
        disturbance = _bare(disturbances.SumDisturbance, parts=(
            _bare(disturbances.SinusoidDisturbance, amplitude=v["wrench_amplitude"], omega=v["wrench_omega"][0],
                  phase=0.0, offset=numpy.zeros(6)),
            _bare(disturbances.StepDisturbance, value=v["step_value"], start=v["step_start"][0], end=v["step_end"][0]),
        ))
        out = _evaluate(trajectory, disturbance, v["t"][0])
    functions.append(function("scenario_custom", list(syms), [vector(out[n]) for n in _OUTPUTS], list(sizes),
                                     list(_OUTPUTS)))
    return functions
