"""The functions of the native controller FMU, built from pus6's kernels.

The digital ADE-NFTSM (``controller_kind`` 0): the C model runs them in the order of
:meth:`pus6.control.DigitalAdeNftsm.sample` (all three digital ingredients on, the FMU's
design): ``digital_design`` once at initialisation
(:func:`pus6.control.design_gains`), then per sample ``digital_errors``, per axis the
implicit reaching law (``reaching_start``, up to :data:`~pus6.control.kernels.REACHING_ITERATIONS`
``reaching_newton_step`` calls while not converged, ``reaching_finish``), per axis the two
one-step-ahead accelerations (``acceleration_starts``, the starts of both from one surface at ``w = 0``, and
up to :data:`~pus6.control.kernels.ACCELERATION_ITERATIONS` ``acceleration_newton_step`` calls for each),
``digital_forces_<map>`` and ``clip_forces``: the loops of
:func:`pus6.control.kernels.reaching_target` and :func:`~pus6.control.kernels.acceleration_for`
with the same exits, around generated steps.

The continuous designs (kinds 1 to 4 and any kind registered later, each with its
:class:`~pus6.control.registry.ContinuousLaw`) are one generated function per law and Euler-rate
map, ``<law>_exact`` and ``<law>_paper`` (:func:`continuous_laws`: :func:`pus6.control.kernels.nftsm_law`
for kinds 1 and 2, the NFTSM with a zero estimate and ``k2 = 0``,
:func:`~pus6.control.kernels.computed_torque_law` and :func:`~pus6.control.kernels.smc_law`),
followed by ``clip_forces``; an adaptive law (kind 1) advances its estimate with ``euler_step``
(:meth:`pus6.control.Controller.sample`). ``controller_config.h`` (:mod:`pus6.codegen.headers`)
tells the C model which law each kind calls with which gains.

The assistance (``assistance_mode`` 1 transparent, 2 assist-as-needed, and ``assistance_sync``,
:mod:`pus6.interaction.assistance`): the steps of :func:`assistance_functions`, which the C model calls before
the supervisor in the order of :func:`pus6.interaction.sample.assisted_reference`.

Encoder feedback (``feedback`` 1, :mod:`pus6.hardware.sensing_kernels`): ``fk_newton_step``
(the C loop repeats it with the exits of :func:`pus6.model.kinematics.forward_kinematics_newton`),
``filter_gain`` once at initialisation and ``rate_filter_step`` per sample.
"""

from __future__ import annotations

import casadi
import numpy

from ..control import kernels
from ..control.registry import CONTROLLER_KINDS, ContinuousLaw
from ..hardware import sensing_kernels
from ..inputs import gait_ramp
from ..interaction import assistance_kernels
from ..interaction import kernels as interaction_kernels
from ..interaction.assistance import FORCE_SOURCES
from ..interaction.phase import SYNC_ROWS, template_frequencies
from ..safety import kernels as safety_kernels
from ..safety.supervisor import supervise_sample
from .plant import _characteristic_length, mechanism_size, symbolic_packed
from .symbolic import function, symbolic_kernels, symbols, vector

__all__ = ["ASSISTANCE_MODES", "assistance_function_name", "assistance_functions", "controller_functions",
           "continuous_laws", "force_function_name"]

#: The modes of ``assistance_mode`` with a generated step, by code, and their short names in C.
ASSISTANCE_MODES = {assistance_kernels.MODE_CODES["transparent"]: "transparent",
                    assistance_kernels.MODE_CODES["assist-as-needed"]: "aan"}


def _function(name: str, inputs: dict[str, int], body, *modules: str) -> casadi.Function:
    """A CasADi function of named vector inputs (sizes) whose outputs ``body`` computes; ``modules``:
    kernel modules beyond :data:`~pus6.codegen.symbolic.KERNEL_MODULES` that ``body`` calls."""
    syms, values = zip(*(symbols(n, size) for n, size in inputs.items()))
    with symbolic_kernels(modules):
        outputs = body(*(v if len(v) > 1 else v[0] for v in values))
    names = list(outputs)
    return function(name, list(syms), [vector(outputs[n]) for n in names], list(inputs), names)


def _per_axis(scalar_function, *arrays):
    """``function`` of scalars applied on the six axes; a tuple of (6,) object arrays."""
    results = [scalar_function(*(a[i] for a in arrays)) for i in range(6)]
    return tuple(numpy.array([r[k] for r in results], dtype=object) for k in range(len(results[0])))


def _acceleration_starts(e1, e2, h, target, target2, r1, r2, phi1, phi2) -> dict:
    """One axis: :func:`pus6.control.kernels.acceleration_start` for ``target`` (``w, tol, lo, hi``) and for
    ``target2`` (``w2, tol2, lo2, hi2``). Both start from the surface at ``w = 0``, which does not depend on the
    target: the merge of common subexpressions computes it, and its two powers, once for both."""
    first = kernels.acceleration_start(e1, e2, h, target, r1, r2, phi1, phi2)
    second = kernels.acceleration_start(e1, e2, h, target2, r1, r2, phi1, phi2)
    return dict(zip(("w", "tol", "lo", "hi", "w2", "tol2", "lo2", "hi2"), (*first, *second)))


def controller_functions() -> list[casadi.Function]:
    """The generated functions of the digital ADE-NFTSM (see the module docstring)."""
    six = 6
    functions = [
        _function(
            "digital_design",
            {"h": 1, "bandwidth": six, "damping": six, "r2": six, "phi2": six, "k1": six, "k4": six, "delta": six},
            lambda h, omega, zeta, r2, phi2, k1, k4, delta: dict(
                zip(("k3", "k2", "K"), _per_axis(lambda *a: kernels.pole_placement(h, *a), omega, zeta, r2 * phi2, k1, k4, delta))
            ),
        ),
        _function(
            "digital_errors",
            {"state": six, "x": six, "x_dot": six, "x_d": six, "x_d_dot": six, "h": 1,
             "r1": six, "r2": six, "phi1": six, "phi2": six, "k2": six},
            lambda *a: dict(zip(("e1", "e2", "s", "rho", "gamma", "hg", "q"), kernels.digital_errors(*a))),
        ),
        _function(
            "reaching_start", {"s": 1, "hg": 1, "k1": 1, "k3": 1, "k4": 1, "delta": 1},
            lambda *a: dict(zip(("value", "a", "b", "outside", "u", "target"), kernels.reaching_start(*a))),
        ),
        _function(
            "reaching_newton_step", {"u": 1, "a": 1, "b": 1, "k1": 1, "target": 1},
            lambda *a: dict(zip(("u_next", "converged"), kernels.reaching_newton_step(*a))),
        ),
        _function(
            "reaching_finish", {"value": 1, "u": 1, "s": 1, "outside": 1},
            lambda value, u, s, outside: {"sigma": kernels.reaching_finish(value, u, s, outside != 0.0)},
        ),
        _function(
            "acceleration_starts",
            {"e1": 1, "e2": 1, "h": 1, "target": 1, "target2": 1, "r1": 1, "r2": 1, "phi1": 1, "phi2": 1},
            _acceleration_starts,
        ),
        _function(
            "acceleration_newton_step",
            {"w": 1, "lo": 1, "hi": 1, "e1": 1, "e2": 1, "h": 1, "target": 1, "tol": 1,
             "r1": 1, "r2": 1, "phi1": 1, "phi2": 1},
            lambda *a: dict(zip(("w_next", "lo_next", "hi_next", "converged"), kernels.acceleration_newton_step(*a))),
        ),
        _function(
            "clip_forces", {"tau": six, "limit": six},
            lambda tau, limit: dict(zip(("tau_clipped", "clipped"), kernels.clip_forces(tau, limit))),
        ),
    ]
    functions += _sensing_functions()
    functions += _supervisor_functions()
    functions += assistance_functions()
    functions.append(
        _function(
            "euler_step", {"state": six, "derivative": six, "h": 1},
            lambda state, derivative, h: {"next_state": kernels.euler_step(state, derivative, h)},
        )
    )
    for exact in (True, False):
        functions += _continuous_laws(exact)
        functions.append(
            _function(
                f"digital_forces_{'exact' if exact else 'paper'}",
                {"x": six, "x_dot": six, "x_d_ddot": six, "w_eq": six, "w": six, "q": six,
                 "mechanism": mechanism_size()},
                lambda x, x_dot, x_d_ddot, w_eq, w, q, mech, exact=exact: dict(
                    zip(("tau", "parts"), kernels.digital_forces(
                        x, x_dot, x_d_ddot, w_eq, w, q, symbolic_packed(mech), exact,
                        numpy.array([1.0, 1.0, 1.0], dtype=object),
                    ))
                ),
            )
        )
    return functions


def _sensing_functions() -> list[casadi.Function]:
    """The kernels of the encoder feedback (:mod:`pus6.hardware.sensing_kernels`)."""
    six = 6
    return [
        _function(
            "fk_newton_step", {"x": six, "d": six, "mechanism": mechanism_size()},
            lambda x, d, mech: dict(zip(("x_next", "residual"), sensing_kernels.fk_newton_step(x, d, symbolic_packed(mech)))),
        ),
        _function(
            "filter_gain", {"cutoff": 1, "h": 1},
            lambda cutoff, h: {"gain": sensing_kernels.filter_gain(cutoff, h)},
        ),
        _function(
            "rate_filter_step", {"x": six, "x_prev": six, "rate_prev": six, "gain": 1, "h": 1},
            lambda *a: {"rate": sensing_kernels.rate_filter_step(*a)},
        ),
    ]


#: Inputs of :func:`pus6.safety.supervisor.supervise_sample` (sizes), in its order, the model's ``packed, length``
#: given as its mechanism vector.
_SUPERVISE_INPUTS = {
    "status": safety_kernels.STATUS_SIZE, "t": 1, "x": 6, "x_dot": 6, "x_d": 6, "x_d_dot": 6, "x_d_ddot": 6, "h": 1,
    "estop": 1, "mechanism": mechanism_size(), "pose_min": 6, "pose_max": 6, "pose_margin": 6, "rate_max": 6,
    "force_max": 6, "stroke_min": 1, "stroke_max": 1, "stroke_margin": 1, "condition_max": 1, "deceleration": 6,
    "jerk_max": 6, "tracking_max": 6, "tracking_rate_max": 6, "saturation_force": 6, "saturation_time_max": 1,
    "jump_allowance": 6, "estimator_max": 6, "estimator_time_max": 1,
}


def _supervisor_functions() -> list[casadi.Function]:
    """The safety supervisor: ``supervise_sample`` (:func:`pus6.safety.supervisor.supervise_sample`, the whole
    sample: the look-ahead stop, the slider positions and ``kappa`` at the pose and at the stop, and the
    checks, latch and reference of :func:`pus6.safety.kernels.supervise`) and ``supervisor_outputs``; the C
    model calls the first at every sample and the second after it, as :class:`pus6.safety.Supervised` does."""

    def sample(status, t, x, x_dot, x_d, x_d_dot, x_d_ddot, h, estop, mech, *limits):
        packed = symbolic_packed(mech)
        results = supervise_sample(status, t, x, x_dot, x_d, x_d_dot, x_d_ddot, h, estop, packed,
                                   _characteristic_length(packed), *limits)
        return dict(zip(("status_next", "ref_x", "ref_x_dot", "ref_x_ddot"), results))

    return [
        _function("supervise_sample", _SUPERVISE_INPUTS, sample, "pus6.safety.supervisor"),
        _function(
            "supervisor_outputs", {"status": safety_kernels.STATUS_SIZE, "t": 1},
            lambda *a: dict(zip(("mode", "reason", "time", "index", "value"), safety_kernels.supervisor_outputs(*a))),
        ),
    ]


def continuous_laws() -> dict[str, ContinuousLaw]:
    """The continuous laws of the registered controller kinds by kernel name, in registry order
    (kinds sharing a kernel, the ADE-NFTSM and the NFTSM, share its generated functions).

    Raises
    ------
    ValueError
        If two kinds have different kernels of the same name.
    """
    laws: dict[str, ContinuousLaw] = {}
    for kind in CONTROLLER_KINDS.values():
        if kind.law is None:
            continue
        name = kind.law.kernel.__name__
        if name in laws and laws[name].kernel is not kind.law.kernel:
            raise ValueError(f"controller kind {kind.name!r}: another kind's law kernel is also called {name!r}")
        laws.setdefault(name, kind.law)
    return laws


def _continuous_laws(exact: bool) -> list[casadi.Function]:
    """``<kernel>_exact`` or ``<kernel>_paper`` of every continuous law (:func:`continuous_laws`),
    on the model ``mechanism`` without modelling error."""
    functions = []
    for name, law in continuous_laws().items():

        def body(*args, law=law):
            *signals, mech = args
            ones = numpy.array([1.0, 1.0, 1.0], dtype=object)
            return dict(zip(law.outputs, law.kernel(*signals, symbolic_packed(mech), exact, ones)))

        inputs = {**dict.fromkeys(law.inputs, 6), "mechanism": mechanism_size()}
        functions.append(_function(f"{name}_{'exact' if exact else 'paper'}", inputs, body, law.kernel.__module__))
    return functions


def assistance_function_name(mode: int) -> str:
    """The generated admittance step of the assistance of ``mode`` (code)."""
    return f"assistance_{ASSISTANCE_MODES[mode]}"


def force_function_name(source: str, exact: bool) -> str:
    """The generated interaction force of the force ``source`` and map."""
    return f"assistance_force_{source}_{'exact' if exact else 'paper'}"


def assistance_functions() -> list[casadi.Function]:
    """The generated functions of the assistance (:mod:`pus6.interaction.assistance`), in the order the C model
    calls them:

    once at initialisation, ``assistance_law(error_scale, harness_stiffness, forgetting, learning, stride_time,
    gain_max, h) -> (weights, compliance, law)`` (:func:`pus6.interaction.assistance_kernels.assistance_law`) and,
    with ``sync``, ``assistance_phase_gains(bandwidth) -> (k_phase, k_frequency)``
    (:func:`~pus6.interaction.assistance_kernels.phase_gains`); per step
    ``assistance_force_<source>_<map>(x_meas, reading, dq_hat, compliance, mechanism) -> (force, y_est)`` (the
    interaction force, :func:`pus6.interaction.kernels.interaction_force`, and the child's pose
    ``x_meas + compliance force``, :meth:`pus6.interaction.Assistance.child_pose`); then either
    ``assistance_clock(t, stride_time) -> (phase, cadence)`` (:func:`~pus6.interaction.assistance_kernels.clock_phase`)
    or, with ``sync``, ``assistance_ramp(t, duration, cube) -> (r, r1, r2)`` (:func:`pus6.inputs.gait_ramp.ramp_at`)
    and ``assistance_sync(phase, nu, y_est, mean, r, r1, r2, even, odd, weights, k_phase, k_frequency, square, h) ->
    (x_n, x_n_dot, x_n_ddot, phase_next, nu_next)`` (:func:`~pus6.interaction.assistance_kernels.synchronised_normative`
    on :data:`~pus6.interaction.phase.SYNC_ROWS` rows of the template, its frequencies those of
    :func:`~pus6.interaction.phase.template_frequencies`); and for every mode of :data:`ASSISTANCE_MODES`
    ``assistance_<mode>(gain, x_r, x_r_dot, x_n, x_n_dot, y_est, force, vectors, law) -> (x_r_next, x_r_dot_next,
    x_r_ddot, gain_next)`` (:func:`~pus6.interaction.assistance_kernels.reference_step`; the transparent mode's field
    centre is its own reference)."""
    modules = ("pus6.interaction.assistance_kernels", "pus6.interaction.kernels", "pus6.inputs.gait_ramp")
    omegas, curvatures = template_frequencies(SYNC_ROWS)
    cells = SYNC_ROWS * 6

    def sync(phase, nu, y_est, mean, r, r1, r2, even, odd, weights, k_phase, k_frequency, square, h):
        results = assistance_kernels.synchronised_normative(
            phase, nu, y_est, mean, r, r1, r2, even.reshape((SYNC_ROWS, 6)), odd.reshape((SYNC_ROWS, 6)), omegas,
            curvatures, weights, k_phase, k_frequency, square, h)
        return dict(zip(("x_n", "x_n_dot", "x_n_ddot", "phase_next", "nu_next"), results))

    functions = [
        _function("assistance_law", {"error_scale": 6, "harness_stiffness": 6, "forgetting": 1, "learning": 1,
                                     "stride_time": 1, "gain_max": 1, "h": 1},
                  lambda *a: dict(zip(("weights", "compliance", "law"), assistance_kernels.assistance_law(*a))),
                  *modules),
        _function("assistance_phase_gains", {"bandwidth": 1},
                  lambda b: dict(zip(("k_phase", "k_frequency"), assistance_kernels.phase_gains(b))), *modules),
        _function("assistance_clock", {"t": 1, "stride_time": 1},
                  lambda *a: dict(zip(("phase", "cadence"), assistance_kernels.clock_phase(*a))), *modules),
        _function("assistance_ramp", {"t": 1, "duration": 1, "cube": 1},
                  lambda *a: dict(zip(("r", "r1", "r2"), gait_ramp.ramp_at(*a))), *modules),
        _function("assistance_sync", {"phase": 1, "nu": 1, "y_est": 6, "mean": 6, "r": 1, "r1": 1, "r2": 1,
                                      "even": cells, "odd": cells, "weights": 6, "k_phase": 1, "k_frequency": 1,
                                      "square": 1, "h": 1}, sync, *modules),
    ]
    for source in FORCE_SOURCES:
        for exact in (True, False):

            def force(x_meas, reading, dq_hat, compliance, mech, estimate=source == "estimate", exact=exact):
                value = interaction_kernels.interaction_force(x_meas, reading, dq_hat, symbolic_packed(mech), exact,
                                                              1.0, estimate)  # the nominal model's mass
                return {"force": value, "y_est": x_meas + compliance * value}

            functions.append(_function(force_function_name(source, exact),
                                       {"x_meas": 6, "reading": 6, "dq_hat": 6, "compliance": 6,
                                        "mechanism": mechanism_size()}, force, *modules))
    for mode in ASSISTANCE_MODES:

        def step(gain, x_r, x_r_dot, x_n, x_n_dot, y_est, force, vectors, law, mode=mode):
            aan = mode == assistance_kernels.MODE_CODES["assist-as-needed"]
            centre = (x_n, x_n_dot) if aan else (x_r, x_r_dot)
            results = assistance_kernels.reference_step(mode, gain, x_r, x_r_dot, *centre, y_est, force,
                                                        vectors.reshape((5, 6)), law)
            return dict(zip(("x_r_next", "x_r_dot_next", "x_r_ddot", "gain_next"), results))

        functions.append(_function(assistance_function_name(mode),
                                   {"gain": 1, "x_r": 6, "x_r_dot": 6, "x_n": 6, "x_n_dot": 6, "y_est": 6, "force": 6,
                                    "vectors": 30, "law": 6}, step, *modules))
    return functions
