"""The drive model of the native plant FMU (``drives = 1``), built symbolically from pus6's drive kernels.

The same kernels :func:`pus6.hardware.actuation.advance` and :func:`pus6.hardware.actuation.at_sample` run
in-process (:mod:`pus6.hardware.actuation_kernels`), so the C gives their bits; ``fmu_src/native/model_plant.c``
calls them in the order of :func:`pus6.hardware.actuation_kernels.advance` (the substep loop, its end-stop
checks and the current loop's state are the FMU's bookkeeping). ``chain`` is
:func:`pus6.hardware.actuation_kernels.chain_vector`'s vector of the drive parameters; ``mechanism`` and
``eps`` are the plant's (:mod:`pus6.codegen.plant`).

* ``drive_chain(force_limit, speed_limit, gain, coulomb, viscous, velocity_scale) -> chain``
  (:func:`~pus6.hardware.actuation_kernels.chain_vector`, an infinite limit for none);
* ``drive_time_constant(bandwidth) -> T``, the current loop's time constant (s,
  :func:`~pus6.hardware.actuation_kernels.time_constant`);
* ``drive_saturate(tau, force_limit) -> target``, the command clipped to the peak force
  (:func:`pus6.control.kernels.clip_forces`, as :meth:`pus6.hardware.Actuation.saturate`);
* ``drive_lag(start, target, elapsed, T) -> lag``, the current loop's output
  (:func:`~pus6.hardware.actuation_kernels.lagged`);
* ``drive_stage_lags(start, target, t0, dt, T) -> (lag1, lag2, lag4)``, its output at the stage times of the
  substep from ``t0`` (:func:`~pus6.hardware.actuation_kernels.stage_lags`);
* ``drive_step_limit(x, mechanism, eps, chain, max_step) -> step``, the longest RK4 substep at the pose
  (:func:`~pus6.hardware.actuation_kernels.shortest_time_constant` of
  :func:`~pus6.hardware.actuation_kernels.slider_space_mass`, whose twist-space mass matrix and inverse
  Jacobian do not depend on the Euler-rate map), calling the plant's ``singular_values_6``;
* ``plant_drive_step_<map>(x, x_dot, work, loss, lag1, lag2, lag4, wrench, chain, mechanism, eps, dt) ->
  (x_next, x_dot_next, work_next, loss_next)``: one RK4 substep
  (:func:`~pus6.hardware.actuation_kernels.drive_substep`, not finite where a stage fails;
  :func:`drive_substep_function`, which also builds the compiled loop's ``loop_drive_substep_<map>``; its four
  stages call ``drive_rates_<map>``, :func:`~pus6.hardware.actuation_kernels.stage_rates`);
* ``plant_drive_outputs_<map>(x, x_dot, tau, wrench, lag, chain, mechanism, eps) -> (dq, x_ddot,
  tau_applied, friction, speed_limited, d_dot)``: the drives at a communication point as
  :func:`pus6.hardware.actuation.at_sample` and :func:`pus6.hardware.actuation.sample_uncertainty` give them
  (``lag``: the current loop's output there, ``dq`` against the nominal plant without modelling error; the
  slider rates summed in the kernel's order, where numpy's ``J @ x_dot`` may round differently).

The outputs call the plant's ``fd_<map>`` and the step limit its ``singular_values_6``
(:mod:`pus6.codegen.plant`) rather than inlining copies of them: the same operations in less C. The
substeps' ``drive_rates_<map>`` holds its own copy of the forward dynamics, merged with the slider rates'
Jacobian (:func:`_stage_rates_function`).
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Iterator

import casadi
import numpy

from ..control import kernels as control_kernels
from ..hardware import actuation_kernels
from ..model import dynamics, kinematics
from ..model.small_linalg import matvec
from .plant import (
    _called_forward_dynamics,
    _forward_dynamics_function,
    called_singular_values,
    mechanism_size,
    symbolic_packed,
)
from .symbolic import Sym, function, symbolic_kernels, symbols, vector

__all__ = ["called_stage_rates", "drive_functions", "drive_substep_function"]


def drive_functions() -> list[casadi.Function]:
    """The drive functions of the native plant (module docstring), both Euler-rate maps."""
    functions = [_chain(), _time_constant(), _saturate(), _lag(), _stage_lags(), _step_limit()]
    for exact in (True, False):
        substep = drive_substep_function(f"plant_drive_step_{'exact' if exact else 'paper'}", exact, _plant_inputs())
        functions += [substep, _outputs(exact)]
    return functions


def _plant_inputs() -> tuple:
    """The plant's parameter inputs as :func:`drive_substep_function` takes them: the symbolic mechanism and
    ``eps`` vectors, their names, and the packed parameters and scale from them."""
    mech_sym, mech = symbols("mechanism", mechanism_size())
    eps_sym, eps = symbols("eps", 3)
    with symbolic_kernels():
        packed = symbolic_packed(mech)
    scale = numpy.array([1.0 + eps[0], 1.0 + eps[1], 1.0 + eps[2]], dtype=object)
    return [mech_sym, eps_sym], ["mechanism", "eps"], packed, scale


def drive_substep_function(name: str, exact: bool, plant: tuple) -> casadi.Function:
    """:func:`pus6.hardware.actuation_kernels.drive_substep` of map ``exact`` as the function ``name``:
    ``(x, x_dot, work, loss, lag1, lag2, lag4, wrench, chain, <plant inputs>, dt) -> (x_next, x_dot_next,
    work_next, loss_next)``, calling ``drive_rates_<map>`` for its four stages. ``plant`` is ``(input symbols, their
    names, packed, scale)``: the native plant's ``mechanism, eps`` (:func:`_plant_inputs`) or the compiled
    loop's ``packed, scale`` (:mod:`pus6.codegen.loop`)."""
    plant_syms, plant_names, packed, scale = plant
    names = ("x", "x_dot", "work", "loss", "lag1", "lag2", "lag4", "wrench")
    syms, vals = zip(*(symbols(n, 6) for n in names))
    chain_sym, chain = symbols("chain", actuation_kernels.CHAIN_SIZE)
    dt_sym, dt = symbols("dt", 1)
    with symbolic_kernels(), called_stage_rates(exact, packed.size):
        *results, _, _, _ = actuation_kernels.drive_substep(
            *vals, dt[0], actuation_kernels.chain_from_vector(chain), packed, exact, scale)
    return function(
        name, [*syms, chain_sym, *plant_syms, dt_sym], [vector(r) for r in results],
        [*names, "chain", *plant_names, "dt"], ["x_next", "x_dot_next", "work_next", "loss_next"],
    )


@functools.cache
def _stage_rates_function(exact: bool, packed_size: int) -> casadi.Function:
    """:func:`pus6.hardware.actuation_kernels.stage_rates` of one map as one function that callers do not inline:
    ``drive_rates_<map>(x, x_dot, lag, wrench, chain, packed, scale) -> (x_ddot, power, loss)``. A substep calls
    it for its four stages instead of holding four inlined copies, with the same operations. The forward
    dynamics is inlined in it (not a call of ``fd_<map>``), so that the merge of common subexpressions
    computes the legs once for the slider rates' Jacobian and the dynamics: 3,056 operations per stage
    against 778 + 2,708 as two functions (the same values: a merged expression is the same operations)."""
    names = ("x", "x_dot", "lag", "wrench")
    syms, vals = zip(*(symbols(n, 6) for n in names))
    chain_sym, chain = symbols("chain", actuation_kernels.CHAIN_SIZE)
    packed_sym, packed = symbols("packed", packed_size)
    scale_sym, scale = symbols("scale", 3)
    with symbolic_kernels():  # the forward dynamics inlined: its legs and the slider rates' Jacobian computed once
        results = actuation_kernels.stage_rates(*vals, actuation_kernels.chain_from_vector(chain), packed, exact,
                                                scale)
    return function(
        f"drive_rates_{'exact' if exact else 'paper'}", [*syms, chain_sym, packed_sym, scale_sym],
        [vector(r) for r in results], [*names, "chain", "packed", "scale"], ["x_ddot", "power", "loss"],
        {"never_inline": True},
    )


@contextlib.contextmanager
def called_stage_rates(exact: bool, packed_size: int) -> Iterator[None]:
    """Within this context :func:`pus6.hardware.actuation_kernels.stage_rates` (of map ``exact``) is a call of
    :func:`_stage_rates_function`."""
    original = actuation_kernels.stage_rates
    rates = _stage_rates_function(exact, packed_size)

    def call(x, x_dot, lag, wrench, chain, packed, exact_, scale):
        if exact_ != exact:
            raise ValueError(f"stage rates called with exact = {exact_}, generated for exact = {exact}")
        result = rates(*(vector(v) for v in (x, x_dot, lag, wrench)), vector(actuation_kernels.chain_vector(
            (0.0, *chain))), vector(packed), vector(scale))
        return tuple(numpy.array([Sym(r[k]) for k in range(6)], dtype=object) for r in result)

    actuation_kernels.stage_rates = call
    try:
        yield
    finally:
        actuation_kernels.stage_rates = original


def _chain() -> casadi.Function:
    names = ("force_limit", "speed_limit", "gain", "coulomb", "viscous", "velocity_scale")
    syms, vals = zip(*(symbols(n, 1 if n in ("gain", "velocity_scale") else 6) for n in names))
    force_limit, speed_limit, gain, coulomb, viscous, velocity_scale = vals
    with symbolic_kernels():
        chain = actuation_kernels.chain_vector((0.0, force_limit, speed_limit, gain[0], coulomb, viscous,
                                                velocity_scale[0]))
    return function("drive_chain", list(syms), [vector(chain)], list(names), ["chain"])


def _time_constant() -> casadi.Function:
    bandwidth_sym, bandwidth = symbols("bandwidth", 1)
    with symbolic_kernels():
        value = actuation_kernels.time_constant(bandwidth[0])
    return function("drive_time_constant", [bandwidth_sym], [vector(value)], ["bandwidth"], ["T"])


def _saturate() -> casadi.Function:
    (tau_sym, tau), (limit_sym, limit) = symbols("tau", 6), symbols("force_limit", 6)
    with symbolic_kernels():
        target = control_kernels.clip_forces(tau, limit)[0]
    return function("drive_saturate", [tau_sym, limit_sym], [vector(target)], ["tau", "force_limit"], ["target"])


def _lag() -> casadi.Function:
    (start_sym, start), (target_sym, target) = symbols("start", 6), symbols("target", 6)
    (elapsed_sym, elapsed), (t_sym, t) = symbols("elapsed", 1), symbols("T", 1)
    with symbolic_kernels():
        lag = actuation_kernels.lagged(start, target, elapsed[0], t[0])
    return function("drive_lag", [start_sym, target_sym, elapsed_sym, t_sym], [vector(lag)],
                    ["start", "target", "elapsed", "T"], ["lag"])


def _stage_lags() -> casadi.Function:
    (start_sym, start), (target_sym, target) = symbols("start", 6), symbols("target", 6)
    (t0_sym, t0), (dt_sym, dt), (t_sym, t) = symbols("t0", 1), symbols("dt", 1), symbols("T", 1)
    with symbolic_kernels():
        lags = actuation_kernels.stage_lags(start, target, t0[0], dt[0], t[0])
    return function("drive_stage_lags", [start_sym, target_sym, t0_sym, dt_sym, t_sym], [vector(v) for v in lags],
                    ["start", "target", "t0", "dt", "T"], ["lag1", "lag2", "lag4"])


def _step_limit() -> casadi.Function:
    x_sym, x = symbols("x", 6)
    (chain_sym, chain), (max_sym, max_step) = symbols("chain", actuation_kernels.CHAIN_SIZE), symbols("max_step", 1)
    (mech_sym, eps_sym), _, packed, scale = _plant_inputs()
    with symbolic_kernels(), called_singular_values():
        mass = actuation_kernels.slider_space_mass(x, packed, True, scale)
        step = actuation_kernels.shortest_time_constant(
            mass, (0.0, *actuation_kernels.chain_from_vector(chain)), max_step[0])
    return function("drive_step_limit", [x_sym, mech_sym, eps_sym, chain_sym, max_sym], [vector(step)],
                    ["x", "mechanism", "eps", "chain", "max_step"], ["step"])


def _outputs(exact: bool) -> casadi.Function:
    names = ("x", "x_dot", "tau", "wrench", "lag")
    syms, vals = zip(*(symbols(n, 6) for n in names))
    x, x_dot, tau, wrench, lag = vals
    chain_sym, chain = symbols("chain", actuation_kernels.CHAIN_SIZE)
    (mech_sym, eps_sym), _, packed, scale = _plant_inputs()
    ones = numpy.array([1.0, 1.0, 1.0], dtype=object)
    force_limit, speed_limit, gain, coulomb, viscous, velocity_scale = actuation_kernels.chain_from_vector(chain)
    with symbolic_kernels(), _called_forward_dynamics(_forward_dynamics_function(exact, packed.size), exact):
        d_dot = matvec(kinematics.jacobian(x, packed, exact), x_dot)
        force, limited = actuation_kernels.drive_force(lag, d_dot, force_limit, speed_limit, gain)
        rail = actuation_kernels.friction(d_dot, coulomb, viscous, velocity_scale)
        x_ddot = dynamics.forward_dynamics(x, x_dot, force + rail, wrench, packed, exact, scale)
        dq = x_ddot - dynamics.forward_dynamics(x, x_dot, tau, numpy.zeros(6), packed, exact, ones)
    return function(
        f"plant_drive_outputs_{'exact' if exact else 'paper'}", [*syms, chain_sym, mech_sym, eps_sym],
        [vector(v) for v in (dq, x_ddot, force, rail, limited, d_dot)], [*names, "chain", "mechanism", "eps"],
        ["dq", "x_ddot", "tau_applied", "friction", "speed_limited", "d_dot"],
    )
