"""The functions of the native plant FMU, built symbolically from pus6's kernels.

Inputs follow the plant FMU's variables (``fmu_src/plant.py``): the mechanism parameters as
one vector in the order of :data:`MECHANISM_FIELDS` (each field flattened row by row, the
order in which the FMU declares them, so the C code passes a pointer to the first one), the
modelling errors ``eps = [eps_M, eps_C, eps_G]``, the state and the held inputs.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import importlib
from collections.abc import Iterator

import casadi
import numpy

from ..interaction import kernels as interaction_kernels
from ..interaction.coupled import BODY_ARRAYS
from ..model import dynamics, kinematics, small_linalg
from ..model.conditioning import condition_bound, homogenised_condition
from ..model.parameters import MechanismParameters
from ..model.small_linalg import CONDITION_SWEEPS, condition_number
from .symbolic import KERNEL_MODULES, Sym, SymbolicNumpy, function, symbolic_kernels, symbols, vector

__all__ = ["MECHANISM_FIELDS", "child_functions", "mechanism_size", "plant_functions", "pose_check_functions",
           "symbolic_packed"]

#: Mechanism parameters in the order of the dataclass fields, the order in which the FMUs
#: declare them (``tests/test_codegen.py`` checks that the two agree).
MECHANISM_FIELDS = tuple(field.name for field in dataclasses.fields(MechanismParameters))


def _shape(field: str) -> tuple[int, ...]:
    return numpy.shape(getattr(MechanismParameters.paper(), field))


def mechanism_size() -> int:
    """Length of the mechanism-parameter vector."""
    return sum(int(numpy.prod(_shape(f))) for f in MECHANISM_FIELDS)


def symbolic_packed(mechanism: numpy.ndarray) -> numpy.ndarray:
    """:func:`pus6.model.kinematics.pack_parameters` of a symbolic mechanism-parameter vector."""
    fields, start = {}, 0
    for field in MECHANISM_FIELDS:
        shape = _shape(field)
        size = int(numpy.prod(shape))
        chunk = mechanism[start : start + size]
        fields[field] = chunk.reshape(shape) if shape else chunk[0]
        start += size
    stand_in = dataclasses.make_dataclass("SymbolicParameters", list(fields))(**fields)
    return kinematics.pack_parameters(stand_in)


def _characteristic_length(packed: numpy.ndarray):
    """:func:`pus6.model.conditioning.characteristic_length` of symbolic parameters (m)."""
    total = 0.0
    for i in range(6):
        joint = kinematics.packed_row(packed, kinematics._AP, i)
        total = total + SymbolicNumpy.sqrt(joint[0] * joint[0] + joint[1] * joint[1] + joint[2] * joint[2])
    return total / 6.0


@functools.cache
def _forward_dynamics_function(exact: bool, packed_size: int) -> casadi.Function:
    """:func:`pus6.model.dynamics.forward_dynamics` of one map as a function that callers do not inline.

    ``fd_<map>(x, x_dot, tau, wrench, packed, scale) -> x_ddot``. The RK4 step calls it four
    times: each call runs one small block of code (it stays in the instruction cache) instead of
    four inlined copies, and computes exactly the same operations. One function object per map
    (cached), so that a C file holds one copy of it however many of its functions call it.
    """
    tag = "exact" if exact else "paper"
    syms, vals = zip(*(symbols(n, 6) for n in ("x", "x_dot", "tau", "wrench")))
    packed_sym, packed = symbols("packed", packed_size)
    scale_sym, scale = symbols("scale", 3)
    with symbolic_kernels():
        x_ddot = dynamics.forward_dynamics(*vals, packed, exact, scale)
    return function(
        f"fd_{tag}", [*syms, packed_sym, scale_sym], [vector(x_ddot)],
        ["x", "x_dot", "tau", "wrench", "packed", "scale"], ["x_ddot"], {"never_inline": True},
    )


@contextlib.contextmanager
def _called_forward_dynamics(fd: casadi.Function, exact: bool) -> Iterator[None]:
    """Within this context :func:`pus6.model.dynamics.forward_dynamics` (of map ``exact``) is a call of ``fd``."""
    original = dynamics.forward_dynamics

    def call(x, x_dot, tau, wrench, packed, exact_, scale):
        if exact_ != exact:
            raise ValueError(f"forward dynamics called with exact = {exact_}, generated for exact = {exact}")
        result = fd(vector(x), vector(x_dot), vector(tau), vector(wrench), vector(packed), vector(scale))
        return numpy.array([Sym(result[k]) for k in range(6)], dtype=object)

    dynamics.forward_dynamics = call
    try:
        yield
    finally:
        dynamics.forward_dynamics = original


@functools.cache
def _singular_values_function() -> casadi.Function:
    """:func:`pus6.model.small_linalg.singular_values` of a 6x6 matrix with :data:`CONDITION_SWEEPS` sweeps as
    one function that callers do not inline: ``singular_values_6(A) -> sigma`` (``A`` row by row).

    The plant's ``jacobian_condition``, the pose checks' ``kappa`` and the drives' slider-space mass
    (:mod:`pus6.codegen.drives`) call it (:func:`called_singular_values`) instead of each holding an inlined
    copy of the Jacobi sweeps (150 kB of C each), with the same operations.
    """
    a_sym, a = symbols("A", 36)
    with symbolic_kernels():
        sigma = small_linalg.singular_values(a.reshape(6, 6), CONDITION_SWEEPS)
    return function("singular_values_6", [a_sym], [vector(sigma)], ["A"], ["sigma"], {"never_inline": True})


@contextlib.contextmanager
def called_singular_values() -> Iterator[None]:
    """Within this context :func:`pus6.model.small_linalg.singular_values` (the name in every kernel module that
    imports it) is a call of :func:`_singular_values_function`."""
    original = small_linalg.singular_values
    svd = _singular_values_function()

    def call(A, sweeps):
        if sweeps != CONDITION_SWEEPS:
            raise ValueError(f"singular values with {sweeps} sweeps, generated for {CONDITION_SWEEPS}")
        result = svd(vector(A))
        return numpy.array([Sym(result[k]) for k in range(6)], dtype=object)

    modules = [m for m in map(importlib.import_module, KERNEL_MODULES) if getattr(m, "singular_values", None) is original]
    for module in modules:
        module.singular_values = call
    try:
        yield
    finally:
        for module in modules:
            module.singular_values = original


def plant_functions() -> list[casadi.Function]:
    """The plant's generated functions, for both Euler-rate maps (``<map>`` ``exact`` or ``paper``).

    Returns
    -------
    list of casadi.Function
        ``plant_step_<map>(x, x_dot, tau, wrench, mechanism, eps, dt) -> (x_next, x_dot_next)``:
        :func:`pus6.model.dynamics.rk4_step` (not finite when a stage fails), calling ``fd_<map>``
        (:func:`_forward_dynamics_function`) for its four stages;
        ``plant_step_from_<map>(x, x_dot, x_ddot, tau, wrench, mechanism, eps, dt) -> (x_next,
        x_dot_next)``: the same step from a known first-stage acceleration ``x_ddot`` (m/s^2,
        rad/s^2; :func:`pus6.model.dynamics.rk4_step_from`, three calls of ``fd_<map>``), the one
        ``plant_dq_<map>`` returns;
        ``pose_measures(x, mechanism) -> (d, kappa_bound, radicand, transmission)``: slider
        positions (m), the cheap upper bound of the homogenised condition number
        (:func:`pus6.model.conditioning.condition_bound`), ``l^2 - |r_perp|^2`` (m^2) and ``e_i . s``
        per leg (the pose checks); ``pose_condition(x, mechanism) -> kappa``, the homogenised
        condition number itself, which the checks need only when the bound is not clearly
        below the limit (:func:`pus6.model.conditioning.condition_within`); ``pose_reach(x,
        mechanism) -> (radicand, transmission)``, the reach and leg measures alone (the checks
        without the limits);
        the outputs the FMU computes when they are read, one function per group:
        ``plant_d_dot_<map>(x, x_dot, mechanism) -> d_dot``, slider rates (m/s);
        ``plant_dq_<map>(x, x_dot, tau, wrench, mechanism, eps) -> (dq, x_ddot)``, the lumped
        uncertainty of Eq. 31 against the nominal model and the plant's acceleration it is computed
        from (m/s^2, rad/s^2), which the next step takes as its first stage; ``plant_condition(x, mechanism)
        -> jacobian_condition``, cond(J_inv) (:func:`pus6.model.small_linalg.condition_number`);
        for Model Exchange, ``plant_jvp_<map>(x, x_dot, tau, wrench, mechanism, eps, seed) -> x_ddot_derivative``:
        the derivative of ``x_ddot`` along ``seed`` (24 values: of ``x``, ``x_dot``, ``tau``, ``wrench``), by
        CasADi's forward-mode algorithmic differentiation of the same expression (``fmi2GetDirectionalDerivative``).
        The native plant has the drive model's functions too (:mod:`pus6.codegen.drives`), and the child's
        (:func:`child_functions`).
    """
    return [*_map_functions(True), *_map_functions(False), *child_functions(True), *child_functions(False)]


def child_functions(exact: bool) -> list[casadi.Function]:
    """The plant's functions of the child's body (parameter ``child_body = 1``) for one map:

    ``plant_child_step_<map>(x, x_dot, y, y_dot, tau, wrench, wanted, strength, mechanism, eps, dt,
    harness_stiffness, harness_damping, child_mass, child_stiffness, child_damping, child_sag) -> (x_next,
    x_dot_next, y_next, y_dot_next)``: one RK4 step of ``dt`` (s) of platform and child coupled by the harness,
    :func:`pus6.interaction.kernels.coupled_rk4` (``wanted`` (54,): the child's wanted pose, rate and
    acceleration at ``t``, ``t + dt/2`` and ``t + dt``, ``strength`` (3,) there), calling ``fd_<map>`` for
    its four platform stages; not finite where a stage failed;
    ``plant_harness_wrench_<map>(x, x_dot, y, y_dot, harness_stiffness, harness_damping) -> wrench``: the harness's
    world-frame wrench at P (N, N m) on the platform (:func:`pus6.interaction.kernels.platform_wrench` of
    :func:`pus6.interaction.kernels.harness_force`), part of the external wrench of the plant's ``dq``.
    """
    tag = "exact" if exact else "paper"
    names = ("x", "x_dot", "y", "y_dot", "tau", "wrench")
    syms, vals = zip(*(symbols(n, 6) for n in names))
    (wanted_sym, wanted), (strength_sym, strength) = symbols("wanted", 3 * 3 * 6), symbols("strength", 3)
    (mech_sym, mech), (eps_sym, eps), (dt_sym, dt) = symbols("mechanism", mechanism_size()), symbols("eps", 3), \
        symbols("dt", 1)
    body_names = tuple(BODY_ARRAYS)  # the plant FMU's parameters, in ChildCoupling.kernel_arguments' order
    body_syms, body = zip(*(symbols(n, 6) for n in body_names))
    with symbolic_kernels(("pus6.interaction.kernels",)):
        packed = symbolic_packed(mech)
        scale = numpy.array([1.0 + eps[0], 1.0 + eps[1], 1.0 + eps[2]], dtype=object)
        with _called_forward_dynamics(_forward_dynamics_function(exact, len(packed)), exact):
            results = interaction_kernels.coupled_rk4(*vals, wanted.reshape((3, 3, 6)), strength, dt[0], packed,
                                                      exact, scale, *body)
        phi = interaction_kernels.harness_force(*vals[:4], *body[:2])
        wrench = interaction_kernels.platform_wrench(vals[0], phi, exact)
    step = function(
        f"plant_child_step_{tag}", [*syms, wanted_sym, strength_sym, mech_sym, eps_sym, dt_sym, *body_syms],
        [vector(r) for r in results], [*names, "wanted", "strength", "mechanism", "eps", "dt", *body_names],
        ["x_next", "x_dot_next", "y_next", "y_dot_next"],
    )
    harness = function(f"plant_harness_wrench_{tag}", [*syms[:4], *body_syms[:2]], [vector(wrench)],
                       [*names[:4], *body_names[:2]], ["wrench"])
    return [step, harness]


def pose_check_functions() -> list[casadi.Function]:
    """``pose_measures``, ``pose_condition`` and ``pose_reach``: what the pose checks of
    ``fmu_src/native/mechanism_checks.h`` call (the controller's too)."""
    return [f for f in _map_functions(True) if f.name() in ("pose_measures", "pose_condition", "pose_reach")]


def _map_functions(exact: bool) -> list[casadi.Function]:
    """:func:`plant_functions` of one map (the pose function, which needs no map, with ``exact``)."""
    tag = "exact" if exact else "paper"
    names = ("x", "x_dot", "tau", "wrench")
    syms, vals = zip(*(symbols(n, 6) for n in names))
    mech_sym, mech = symbols("mechanism", mechanism_size())
    eps_sym, eps = symbols("eps", 3)
    dt_sym, dt = symbols("dt", 1)
    a1_sym, a1 = symbols("x_ddot", 6)  # a known first-stage acceleration (plant_step_from)
    x, x_dot, tau, wrench = vals
    with symbolic_kernels(), called_singular_values():
        packed = symbolic_packed(mech)
        scale = numpy.array([1.0 + eps[0], 1.0 + eps[1], 1.0 + eps[2]], dtype=object)
        ones = numpy.array([1.0, 1.0, 1.0], dtype=object)
        with _called_forward_dynamics(_forward_dynamics_function(exact, len(packed)), exact):
            x_next, v_next, _ = dynamics.rk4_step(x, x_dot, tau, wrench, packed, exact, scale, dt[0])
            x_from, v_from, _ = dynamics.rk4_step_from(x, x_dot, a1, tau, wrench, packed, exact, scale, dt[0])
        x_ddot = dynamics.forward_dynamics(x, x_dot, tau, wrench, packed, exact, scale)
        dq = dynamics.lumped_uncertainty(x, x_dot, x_ddot, wrench, packed, scale, packed, ones, exact)
        d = kinematics.slider_positions(x, packed)
        d_dot = kinematics.jacobian(x, packed, exact).dot(x_dot)
        J_inv = kinematics.twist_jacobian(x, packed)
        condition = condition_number(J_inv)
        length = _characteristic_length(packed)
        kappa, bound = homogenised_condition(J_inv, length), condition_bound(J_inv, length)
        radicand, transmission, _ = kinematics.configuration_measures(x, packed)
    inputs = [*syms, mech_sym, eps_sym]
    in_names = [*names, "mechanism", "eps"]
    step = function(
        f"plant_step_{tag}", [*inputs, dt_sym], [vector(x_next), vector(v_next)], [*in_names, "dt"],
        ["x_next", "x_dot_next"],
    )
    step_from = function(
        f"plant_step_from_{tag}", [syms[0], syms[1], a1_sym, *syms[2:], mech_sym, eps_sym, dt_sym],
        [vector(x_from), vector(v_from)], ["x", "x_dot", "x_ddot", *names[2:], "mechanism", "eps", "dt"],
        ["x_next", "x_dot_next"],
    )
    pose = function(
        "pose_measures", [syms[0], mech_sym], [vector(d), vector(bound), vector(radicand), vector(transmission)],
        ["x", "mechanism"], ["d", "kappa_bound", "radicand", "transmission"],
    )
    pose_kappa = function("pose_condition", [syms[0], mech_sym], [vector(kappa)], ["x", "mechanism"], ["kappa"])
    reach = function("pose_reach", [syms[0], mech_sym], [vector(radicand), vector(transmission)], ["x", "mechanism"],
                     ["radicand", "transmission"])
    # The outputs computed when read, one function per group: reading one group computes nothing of the others.
    rates = function(f"plant_d_dot_{tag}", [syms[0], syms[1], mech_sym], [vector(d_dot)], ["x", "x_dot", "mechanism"],
                     ["d_dot"])
    uncertainty = function(f"plant_dq_{tag}", inputs, [vector(dq), vector(x_ddot)], in_names, ["dq", "x_ddot"])
    # Model Exchange: the directional derivative of the acceleration (the derivative of x_dot) along a seed of
    # (x, x_dot, tau, wrench), by CasADi's forward-mode algorithmic differentiation of the same expression
    # (one sweep: 7,088 operations against 28,546 for the whole 6 x 24 Jacobian, which compiles 4x slower).
    seed_sym = casadi.SX.sym("seed", 24)
    directional = casadi.jtimes(vector(x_ddot), casadi.vertcat(*syms), seed_sym)
    acceleration_derivative = function(
        f"plant_jvp_{tag}", [*inputs, seed_sym], [directional], [*in_names, "seed"], ["x_ddot_derivative"],
    )
    jacobian_condition = function("plant_condition", [syms[0], mech_sym], [vector(condition)], ["x", "mechanism"],
                                  ["jacobian_condition"])
    if not exact:
        return [step, step_from, rates, uncertainty, acceleration_derivative]
    return [step, step_from, pose, pose_kappa, reach, rates, uncertainty, jacobian_condition, acceleration_derivative]
