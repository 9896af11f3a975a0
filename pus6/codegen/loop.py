"""The kernels of the compiled in-process loop that run as generated C (:mod:`pus6._native.kernels`).

Built symbolically from the same kernels the loop otherwise calls in numba, with the operations
in the same order, so the generated C gives the same bits (``tests/test_native_kernels.py``):

* ``loop_terms_<map>(x, x_dot, packed) -> terms``: :func:`pus6.model.dynamics.twist_terms`, its seven
  results flattened row by row into one vector laid out as the first
  :data:`pus6.model.dynamics.TWIST_TERMS_RESULTS` entries of its work array, so that the loop takes
  the same views of it (:func:`pus6.model.dynamics.twist_terms_views`);
* ``loop_held_step_<map>(x, x_dot, x_ddot, tau, wrench, packed, scale, dt) -> (x_next,
  x_dot_next)``: :func:`pus6.model.dynamics.rk4_step_from`, one RK4 step from a known first-stage
  acceleration (not finite when a stage fails), calling ``fd_<map>`` for its other three stages;
* ``loop_rk4_step_<map>(x, x_dot, tau, wrench, packed, scale, dt) -> (x_next, x_dot_next)``:
  :func:`pus6.model.dynamics.rk4_step`, one whole RK4 step (its four stages call ``fd_<map>``), for the
  batch integrator (:func:`pus6.model.dynamics.integrate_held_batch`);
* ``loop_record_<map>(plant_terms, model_terms, x, tau, wrench, plant_scale, model_scale) ->
  (x_ddot, dq)``: :func:`pus6.model.dynamics.acceleration_from_terms` of the plant and
  :func:`pus6.model.dynamics.uncertainty_from_terms` (Eq. 31) from the two ``loop_terms`` vectors;
* ``loop_drive_substep_<map>(x, x_dot, work, loss, lag1, lag2, lag4, wrench, chain, packed, scale, dt)
  -> (x_next, x_dot_next, work_next, loss_next)``: :func:`pus6.hardware.actuation_kernels.drive_substep`,
  one RK4 substep under the drives (``chain``: :func:`pus6.hardware.actuation_kernels.chain_vector`),
  calling ``drive_rates_<map>`` (the slider rates and the forward dynamics) for its four stages (:func:`pus6.codegen.drives.drive_substep_function`, which builds the
  native plant FMU's ``plant_drive_step_<map>`` too);
* ``loop_coupled_drive_substep_<map>(x, x_dot, y, y_dot, work, loss, lag1, lag2, lag4, wrench, wanted, strength,
  dt, chain, packed, scale, harness_k, harness_d, mass, stiffness, damping, sag) -> (x_next, x_dot_next, y_next,
  y_dot_next, work_next, loss_next)``: :func:`pus6.interaction.kernels.coupled_drive_substep`, one RK4 substep
  of the platform under the drives and the child in the harness (its platform stages call ``drive_rates_<map>``);
* ``loop_coupled_step_<map>(x, x_dot, x_ddot, y, y_dot, tau, wrench, wanted, strength, h, packed, scale,
  harness_k, harness_d, mass, stiffness, damping, sag) -> (x_next, x_dot_next, y_next, y_dot_next)``:
  :func:`pus6.interaction.kernels.coupled_rk4_from`, one RK4 step of the platform under held forces and the
  child in the harness, from the recorded acceleration (its three later platform stages call ``fd_<map>``).

``<map>`` is ``exact`` or ``paper`` (the Euler-rate map). The condition number stays in numba:
its Jacobi rounds run faster as numba's loop than as generated straight-line code.
"""

from __future__ import annotations

import casadi
import numpy

from ..hardware.actuation_kernels import CHAIN_SIZE, chain_from_vector
from ..interaction import kernels as interaction_kernels
from ..model import dynamics
from ..model.kinematics import pack_parameters
from ..model.parameters import MechanismParameters
from .drives import called_stage_rates, drive_substep_function
from .plant import _called_forward_dynamics, _forward_dynamics_function
from .symbolic import function, symbolic_kernels, symbols, vector

__all__ = ["loop_functions", "packed_size"]


def packed_size() -> int:
    """Length of :func:`pus6.model.kinematics.pack_parameters`' vector (the same for every mechanism)."""
    return len(pack_parameters(MechanismParameters.paper()))


def loop_functions() -> list[casadi.Function]:
    """``loop_terms_<map>``, ``loop_held_step_<map>``, ``loop_record_<map>``, ``loop_drive_substep_<map>``,
    ``loop_rk4_step_<map>``, ``loop_coupled_drive_substep_<map>`` and ``loop_coupled_step_<map>`` of both maps
    (module docstring), in the order of :data:`pus6._native.kernels.KERNELS`."""
    functions = []
    for exact in (True, False):
        functions += _map_functions(exact)
    return functions


def _map_functions(exact: bool) -> list[casadi.Function]:
    tag = "exact" if exact else "paper"
    size = packed_size()
    (x_sym, x), (v_sym, v) = symbols("x", 6), symbols("x_dot", 6)
    packed_sym, packed = symbols("packed", size)
    with symbolic_kernels():
        work = numpy.empty(dynamics.TWIST_TERMS_SIZE, dtype=object)
        dynamics.twist_terms(x, v, packed, exact, work)
    terms = function(
        f"loop_terms_{tag}", [x_sym, v_sym, packed_sym], [vector(work[: dynamics.TWIST_TERMS_RESULTS])],
        ["x", "x_dot", "packed"], ["terms"],
    )
    names = ("x_ddot", "tau", "wrench")
    syms, vals = zip(*(symbols(n, 6) for n in names))
    scale_sym, scale = symbols("scale", 3)
    dt_sym, dt = symbols("dt", 1)
    with symbolic_kernels(), _called_forward_dynamics(_forward_dynamics_function(exact, size), exact):
        x_next, v_next, _ = dynamics.rk4_step_from(x, v, *vals, packed, exact, scale, dt[0])
        x_whole, v_whole, _ = dynamics.rk4_step(x, v, *vals[1:], packed, exact, scale, dt[0])
    step = function(
        f"loop_held_step_{tag}", [x_sym, v_sym, *syms, packed_sym, scale_sym, dt_sym], [vector(x_next), vector(v_next)],
        ["x", "x_dot", *names, "packed", "scale", "dt"], ["x_next", "x_dot_next"],
    )
    whole_step = function(
        f"loop_rk4_step_{tag}", [x_sym, v_sym, *syms[1:], packed_sym, scale_sym, dt_sym],
        [vector(x_whole), vector(v_whole)], ["x", "x_dot", *names[1:], "packed", "scale", "dt"],
        ["x_next", "x_dot_next"],
    )
    return [terms, step, _record_function(exact, tag), _drive_substep_function(exact, tag), whole_step,
            _coupled_drive_substep_function(exact, tag), _coupled_step_function(exact, tag)]


def _terms_input(name: str) -> tuple[casadi.SX, tuple]:
    """A ``loop_terms`` vector as a symbolic input and the views :func:`pus6.model.dynamics.twist_terms`
    returns of it."""
    sym, values = symbols(name, dynamics.TWIST_TERMS_RESULTS)
    work = numpy.concatenate([values, numpy.empty(dynamics.TWIST_TERMS_SIZE - values.size, dtype=object)])
    return sym, dynamics.twist_terms_views(work)


def _record_function(exact: bool, tag: str) -> casadi.Function:
    names = ("x", "tau", "wrench")
    syms, vals = zip(*(symbols(n, 6) for n in names))
    x, tau, wrench = vals
    plant_scale_sym, plant_scale = symbols("plant_scale", 3)
    model_scale_sym, model_scale = symbols("model_scale", 3)
    with symbolic_kernels():
        (plant_sym, plant), (model_sym, model) = _terms_input("plant_terms"), _terms_input("model_terms")
        x_ddot = dynamics.acceleration_from_terms(plant, x, tau, wrench, exact, plant_scale)
        dq = dynamics.uncertainty_from_terms(plant, model, x, x_ddot, wrench, plant_scale, model_scale, exact)
    return function(
        f"loop_record_{tag}", [plant_sym, model_sym, *syms, plant_scale_sym, model_scale_sym],
        [vector(x_ddot), vector(dq)],
        ["plant_terms", "model_terms", *names, "plant_scale", "model_scale"], ["x_ddot", "dq"],
    )


def _drive_substep_function(exact: bool, tag: str) -> casadi.Function:
    packed_sym, packed = symbols("packed", packed_size())
    scale_sym, scale = symbols("scale", 3)
    return drive_substep_function(f"loop_drive_substep_{tag}", exact, ([packed_sym, scale_sym], ["packed", "scale"],
                                                                       packed, scale))


def _coupled_drive_substep_function(exact: bool, tag: str) -> casadi.Function:
    names = ("x", "x_dot", "y", "y_dot", "work", "loss", "lag1", "lag2", "lag4", "wrench")
    syms, vals = zip(*(symbols(n, 6) for n in names))
    (wanted_sym, wanted), (strength_sym, strength) = symbols("wanted", 3 * 3 * 6), symbols("strength", 3)
    (dt_sym, dt), (chain_sym, chain) = symbols("dt", 1), symbols("chain", CHAIN_SIZE)
    (packed_sym, packed), (scale_sym, scale) = symbols("packed", packed_size()), symbols("scale", 3)
    body_names = ("harness_k", "harness_d", "mass", "stiffness", "damping", "sag")
    body_syms, body = zip(*(symbols(n, 6) for n in body_names))
    with symbolic_kernels(("pus6.interaction.kernels",)), called_stage_rates(exact, packed.size):
        results = interaction_kernels.coupled_drive_substep(
            *vals, wanted.reshape((3, 3, 6)), strength, dt[0], chain_from_vector(chain), packed, exact, scale, *body)
    return function(
        f"loop_coupled_drive_substep_{tag}",
        [*syms, wanted_sym, strength_sym, dt_sym, chain_sym, packed_sym, scale_sym, *body_syms],
        [vector(r) for r in results],
        [*names, "wanted", "strength", "dt", "chain", "packed", "scale", *body_names],
        ["x_next", "x_dot_next", "y_next", "y_dot_next", "work_next", "loss_next"],
    )


def _coupled_step_function(exact: bool, tag: str) -> casadi.Function:
    names = ("x", "x_dot", "x_ddot", "y", "y_dot", "tau", "wrench")
    syms, vals = zip(*(symbols(n, 6) for n in names))
    (wanted_sym, wanted), (strength_sym, strength) = symbols("wanted", 3 * 3 * 6), symbols("strength", 3)
    (h_sym, h), (packed_sym, packed), (scale_sym, scale) = symbols("h", 1), symbols("packed", packed_size()), \
        symbols("scale", 3)
    body_names = ("harness_k", "harness_d", "mass", "stiffness", "damping", "sag")
    body_syms, body = zip(*(symbols(n, 6) for n in body_names))
    with symbolic_kernels(("pus6.interaction.kernels",)), _called_forward_dynamics(
            _forward_dynamics_function(exact, packed.size), exact):
        results = interaction_kernels.coupled_rk4_from(*vals, wanted.reshape((3, 3, 6)), strength, h[0], packed, exact,
                                                       scale, *body)
    return function(
        f"loop_coupled_step_{tag}",
        [*syms, wanted_sym, strength_sym, h_sym, packed_sym, scale_sym, *body_syms],
        [vector(r) for r in results],
        [*names, "wanted", "strength", "h", "packed", "scale", *body_names],
        ["x_next", "x_dot_next", "y_next", "y_dot_next"],
    )
