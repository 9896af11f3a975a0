"""The functions of the native plant FMU, built symbolically from pus6's kernels.

Inputs follow the plant FMU's variables (``fmu_src/plant.py``): the mechanism parameters as
one vector in the order of :data:`MECHANISM_FIELDS` (each field flattened row by row, the
order in which the FMU declares them, so the C code passes a pointer to the first one), the
modelling errors ``eps = [eps_M, eps_C, eps_G]``, the state and the held inputs.
"""

from __future__ import annotations

import dataclasses

import casadi
import numpy

from .. import dynamics, kinematics
from ..parameters import MechanismParameters
from ..small_linalg import condition_number
from .symbolic import function, symbolic_kernels, symbols, vector

__all__ = ["MECHANISM_FIELDS", "mechanism_size", "plant_functions", "symbolic_packed"]

#: Mechanism parameters in the order of the dataclass fields, the order in which the FMUs
#: declare them (``tests/test_codegen.py`` checks that the two agree).
MECHANISM_FIELDS = tuple(field.name for field in dataclasses.fields(MechanismParameters))


def _shape(field: str) -> tuple[int, ...]:
    return numpy.shape(getattr(MechanismParameters.paper(), field))


def mechanism_size() -> int:
    """Length of the mechanism-parameter vector."""
    return sum(int(numpy.prod(_shape(f))) for f in MECHANISM_FIELDS)


def symbolic_packed(mechanism: numpy.ndarray) -> numpy.ndarray:
    """:func:`pus6.kinematics.pack_parameters` of a symbolic mechanism-parameter vector."""
    fields, start = {}, 0
    for field in MECHANISM_FIELDS:
        shape = _shape(field)
        size = int(numpy.prod(shape))
        chunk = mechanism[start : start + size]
        fields[field] = chunk.reshape(shape) if shape else chunk[0]
        start += size
    stand_in = dataclasses.make_dataclass("SymbolicParameters", list(fields))(**fields)
    return kinematics.pack_parameters(stand_in)


def plant_functions(exact: bool) -> list[casadi.Function]:
    """``plant_step`` (one RK4 step) and ``plant_outputs`` for one Euler-rate map.

    Returns
    -------
    list of casadi.Function
        ``plant_step_<map>(x, x_dot, tau, wrench, mechanism, eps, dt) -> (x_next, x_dot_next)``
        (:func:`pus6.dynamics.rk4_step`; not finite when a stage fails) and
        ``plant_outputs_<map>(x, x_dot, tau, wrench, mechanism, eps) -> (d, d_dot, dq,
        jacobian_condition, radicand, transmission)``: slider positions (m) and rates (m/s),
        the lumped uncertainty of Eq. 31 against the nominal model (m/s^2, rad/s^2), cond(J_inv)
        (:func:`pus6.small_linalg.condition_number`), ``l^2 - |r_perp|^2`` (m^2) and
        ``e_i . s`` per leg, with ``<map>`` ``exact`` or ``paper``.
    """
    tag = "exact" if exact else "paper"
    names = ("x", "x_dot", "tau", "wrench")
    syms, vals = zip(*(symbols(n, 6) for n in names))
    mech_sym, mech = symbols("mechanism", mechanism_size())
    eps_sym, eps = symbols("eps", 3)
    dt_sym, dt = symbols("dt", 1)
    x, x_dot, tau, wrench = vals
    with symbolic_kernels():
        packed = symbolic_packed(mech)
        scale = numpy.array([1.0 + eps[0], 1.0 + eps[1], 1.0 + eps[2]], dtype=object)
        ones = numpy.array([1.0, 1.0, 1.0], dtype=object)
        x_next, v_next, _ = dynamics.rk4_step(x, x_dot, tau, wrench, packed, exact, scale, dt[0])
        x_ddot = dynamics.forward_dynamics(x, x_dot, tau, wrench, packed, exact, scale)
        dq = dynamics.lumped_uncertainty(x, x_dot, x_ddot, wrench, packed, scale, packed, ones, exact)
        d = kinematics.slider_positions(x, packed)
        d_dot = kinematics.jacobian(x, packed, exact).dot(x_dot)
        condition = condition_number(kinematics.twist_jacobian(x, packed))
        radicand, transmission, _ = kinematics.configuration_measures(x, packed)
    inputs = [*syms, mech_sym, eps_sym]
    in_names = [*names, "mechanism", "eps"]
    step = function(
        f"plant_step_{tag}", [*inputs, dt_sym], [vector(x_next), vector(v_next)], [*in_names, "dt"],
        ["x_next", "x_dot_next"],
    )
    outputs = function(
        f"plant_outputs_{tag}", inputs,
        [vector(d), vector(d_dot), vector(dq), vector(condition), vector(radicand), vector(transmission)],
        in_names, ["d", "d_dot", "dq", "jacobian_condition", "radicand", "transmission"],
    )
    return [step, outputs]
