"""The sampled closed loop of :func:`pus6.sim.simulation.simulate` as one compiled function.

:func:`run_samples` runs samples ``k0 .. k1 - 1`` of a sampled run entirely in numba: the
controller's sample (its kind's sampled form, :mod:`pus6.control.sampled`, passed in as a
first-class function: :meth:`pus6.control.DigitalAdeNftsm.sample` composed of the same kernels
of :mod:`pus6.control.kernels`, or the zero-order hold of a continuous law,
:meth:`pus6.control.Controller.sample`), the optional force limit
(:func:`~pus6.control.kernels.clip_forces`), the record of the sample (the plant's condition
number, acceleration, slider positions and the lumped uncertainty of Eq. 31, the kernels of
:meth:`pus6.Mechanism.conditioning`, ``forward_dynamics``, ``inverse_kinematics`` and
``lumped_uncertainty``) and the plant between samples (:func:`pus6.model.dynamics.integrate_held`).
Every formula is one of those kernels; this module only calls them in the order of the
Python loop (``pus6.sim.simulation._simulate_sampled``). The twist-coordinate terms, the RK4 step,
the plant's acceleration and the lumped uncertainty run as the C generated from them
(:mod:`pus6.sim.compiled.native`, the same operations and bits) when the caller passes their addresses.

The reference and the disturbance wrench at the sample times come in as arrays (evaluated
by the Python objects themselves, :mod:`pus6.sim.compiled.runner`), the signals go out into the
preallocated record.

Errors: wherever the Python loop would raise (a pose that is unreachable, singular or
beyond the condition-number limit, a slider outside its stroke, a value that is not finite,
an RK4 step that fails) or stop (divergence), :func:`run_samples` stops *before* that
sample and returns its index with the state at its start. The caller then runs that sample
with the Python loop, which words the failure exactly as it always does.
"""

from __future__ import annotations

import numpy as np

from ..._jit import njit
from ...control import kernels
from ...model.conditioning import CONDITION_SINGULAR, classify_condition, homogenised_condition
from ...model.dynamics import (
    TWIST_TERMS_SIZE,
    acceleration_from_terms,
    all_finite,
    forward_dynamics,
    integrate_held_from,
    twist_terms,
    twist_terms_views,
    uncertainty_from_terms,
)
from ...model.kinematics import STATUS_OK, state_status
from ..recording import SIGNALS
from . import c_call

__all__ = ["run_samples", "RAN_THROUGH", "HAND_OVER"]

#: :func:`run_samples` results: all samples of the chunk done, or stopped before a sample
#: that the Python loop must run (it fails or stops there).
RAN_THROUGH = 0
HAND_OVER = 1

# Positions of the recorded signals in the ``record`` tuple (the order of SIGNALS).
_NAMES = tuple(SIGNALS)
_X, _X_DOT, _X_D, _X_D_DOT, _X_D_DDOT = (_NAMES.index(n) for n in ("x", "x_dot", "x_d", "x_d_dot", "x_d_ddot"))
_D, _TAU, _DQ_HAT, _DQ, _WRENCH, _S = (_NAMES.index(n) for n in ("d", "tau", "dq_hat", "dq", "wrench", "s"))


@njit
def _exceeds(x, x_d, limit) -> bool:
    """Whether ``max |x - x_d| > limit`` (no temporary arrays; both finite here)."""
    for i in range(x.shape[0]):
        if abs(x[i] - x_d[i]) > limit:
            return True
    return False


@njit
def _outside(d, lower, upper) -> bool:
    """Whether a slider position is below ``lower`` or above ``upper`` (NaN is neither, as in numpy)."""
    for i in range(d.shape[0]):
        if d[i] < lower or d[i] > upper:
            return True
    return False


@njit
def _terms(x, x_dot, packed, exact, work, address, buffers):
    """:func:`pus6.model.dynamics.twist_terms` by the generated C at ``address``, or in numba if it is 0."""
    if address == 0:
        return twist_terms(x, x_dot, packed, exact, work)
    c_call.terms_into(address, x, x_dot, packed, work, buffers)
    return twist_terms_views(work)


@njit
def _integrate(x, x_dot, x_ddot, tau, wrench, packed, exact, scale, duration, substeps, address, buffers):
    """:func:`pus6.model.dynamics.integrate_held_from` with its RK4 steps by the generated C at ``address``
    (numba if it is 0): ``(x, x_dot, failed)``; the state is that at the end unless ``failed``."""
    if address == 0:
        return integrate_held_from(x, x_dot, x_ddot, tau, wrench, packed, exact, scale, duration, substeps)
    dt = duration / substeps
    a1 = x_ddot
    for step in range(substeps):
        if step > 0:
            a1 = forward_dynamics(x, x_dot, tau, wrench, packed, exact, scale)
        x_next, x_dot_next = c_call.held_step(address, x, x_dot, a1, tau, wrench, packed, scale, dt, buffers)
        if not (all_finite(x_next) and all_finite(x_dot_next)):
            return x, x_dot, True
        x, x_dot = x_next, x_dot_next
    return x, x_dot, False


@njit
def _acceleration_and_uncertainty(plant_terms, model_terms, plant_work, model_work, x, tau, wrench, exact, plant_scale,
                                  model_scale, address, buffers):
    """The plant's ``x_ddot`` (:func:`pus6.model.dynamics.acceleration_from_terms`) and ``dq`` against the
    model (:func:`pus6.model.dynamics.uncertainty_from_terms`), by the generated C at ``address`` from
    the work arrays holding the terms, or in numba if it is 0."""
    if address == 0:
        x_ddot = acceleration_from_terms(plant_terms, x, tau, wrench, exact, plant_scale)
        dq = uncertainty_from_terms(plant_terms, model_terms, x, x_ddot, wrench, plant_scale, model_scale, exact)
        return x_ddot, dq
    return c_call.record(address, plant_work, model_work, x, tau, wrench, plant_scale, model_scale, buffers)


@njit
def _pose_ok(x, packed, exact, tolerances) -> bool:
    return state_status(x, packed, exact, tolerances[0], tolerances[1]) == STATUS_OK


@njit
def run_samples(
    k0, k1, n_samples, h, substeps, divergence_limit, x, x_dot, state, reference, wrenches, times, record, kappas,
    plant, model, exact, tolerances, law, gains, flag, force_limit, limited, native,
):
    """Run samples ``k0 .. k1 - 1`` of a sampled run (see the module docstring).

    Parameters
    ----------
    k0, k1 : int
        First sample and one past the last one of this chunk; ``k1 <= n_samples + 1``.
    n_samples : int
        Number of hold intervals of the whole run (its last sample is ``n_samples``).
    h : float
        Sampling period (s).
    substeps : int
        RK4 steps per hold interval.
    divergence_limit : float
        Largest pose error (m or rad).
    x, x_dot : numpy.ndarray, shape (6,)
        State at sample ``k0`` (m, rad; m/s, rad/s).
    state : numpy.ndarray, shape (6,)
        The controller's estimate at sample ``k0`` (m/s^2, rad/s^2); zeros for a controller
        without internal state.
    reference : tuple of three numpy.ndarray, shape (k1 - k0, 6)
        ``x_d``, ``x_d_dot``, ``x_d_ddot`` at the chunk's samples.
    wrenches : numpy.ndarray, shape (k1 - k0, 6)
        External wrench at the chunk's samples (N, N m).
    times : numpy.ndarray, shape (n_samples + 1,)
        Recorded sample times (s), written at rows ``k0 .. k1 - 1``.
    record : tuple of numpy.ndarray, shape (n_samples + 1, 6)
        The recorded signals in the order of :data:`pus6.sim.simulation.SIGNALS`.
    kappas : numpy.ndarray, shape (n_samples + 1,)
        The plant's condition number at each recorded sample (-).
    plant, model : tuple
        ``(packed, scale)`` of the plant (with its modelling error) and of the controller's model.
    exact : bool
        Euler-rate map of both.
    tolerances : numpy.ndarray, shape (7,)
        ``[transmission, euler, warning, limit, stroke_min, stroke_max, length]``: the
        tolerances of the pose checks (-), the plant's condition-number warning and limit (-),
        its stroke (m) and its characteristic length (m, :mod:`pus6.model.conditioning`).
    law : tuple of one function
        The controller's sampled form, a first-class function of
        :data:`pus6.control.sampled.SAMPLE_SIGNATURE` (its kind's
        :attr:`~pus6.control.registry.ControllerKind.sample`), called once per sample.
    gains : numpy.ndarray, shape (n, 6)
        Its gains, one per row.
    flag : bool
        Its switch (the digital law's ``implicit_estimate``, the ADE-NFTSM's adaptive estimate).
    force_limit : numpy.ndarray, shape (6,)
        Actuator force limit (N), applied when ``limited``.
    limited : bool
        Whether the controller clips its forces.
    native : numpy.ndarray of int64, shape (3,)
        Addresses of the generated C kernels ``loop_terms``, ``loop_held_step`` and
        ``loop_record`` of the map ``exact`` (:meth:`pus6.sim.compiled.native.NativeKernels.addresses`), or zeros for the
        numba kernels (the same results).

    Returns
    -------
    k : int
        ``k1`` or the sample to hand over.
    status : int
        :data:`RAN_THROUGH` or :data:`HAND_OVER`.
    x, x_dot, state : numpy.ndarray
        State at sample ``k``.
    """
    plant_packed, plant_scale = plant
    model_packed, model_scale = model
    warning, limit, stroke_min, stroke_max, length = (
        tolerances[2], tolerances[3], tolerances[4], tolerances[5], tolerances[6]
    )
    x_ref, v_ref, a_ref = reference
    sample = law[0]
    # The plant's check of a sample's pose is the check of the previous step's end: done there,
    # except at the chunk's first sample. The model's is the same check when its geometry is.
    same_geometry = np.array_equal(model_packed, plant_packed)
    model_work = np.empty(TWIST_TERMS_SIZE)
    plant_work = np.empty(TWIST_TERMS_SIZE)
    terms_kernel, step_kernel, record_kernel = native[0], native[1], native[2]
    buffers = c_call.call_buffers()
    for k in range(k0, k1):
        j = k - k0
        t = k * h
        x_d, x_d_dot, x_d_ddot, wrench = x_ref[j], v_ref[j], a_ref[j], wrenches[j]
        if not (all_finite(x) and all_finite(x_dot) and all_finite(state) and all_finite(wrench)):
            return k, HAND_OVER, x, x_dot, state
        if not (all_finite(x_d) and all_finite(x_d_dot) and all_finite(x_d_ddot)):
            return k, HAND_OVER, x, x_dot, state
        if _exceeds(x, x_d, divergence_limit):
            return k, HAND_OVER, x, x_dot, state
        if k == k0 and not _pose_ok(x, plant_packed, exact, tolerances):
            return k, HAND_OVER, x, x_dot, state
        if not same_geometry and not _pose_ok(x, model_packed, exact, tolerances):
            return k, HAND_OVER, x, x_dot, state
        model_terms = _terms(x, x_dot, model_packed, exact, model_work, terms_kernel, buffers)
        tau, s, q, next_state = sample(
            state, x, x_dot, x_d, x_d_dot, x_d_ddot, h, gains, flag, model_packed, exact, model_scale, model_work
        )
        if limited:
            tau, _ = kernels.clip_forces(tau, force_limit)
        # The terms depend on the geometry and inertia (``packed``) alone, not on ``scale``.
        plant_terms = (
            model_terms if same_geometry else _terms(x, x_dot, plant_packed, exact, plant_work, terms_kernel, buffers)
        )
        kappa = homogenised_condition(plant_terms[3], length)  # pose_condition from the terms' J_inv
        if not all_finite(tau) or classify_condition(kappa, warning, limit) == CONDITION_SINGULAR:
            return k, HAND_OVER, x, x_dot, state
        x_ddot, dq = _acceleration_and_uncertainty(
            plant_terms, model_terms, model_work if same_geometry else plant_work, model_work, x, tau, wrench, exact,
            plant_scale, model_scale, record_kernel, buffers,
        )
        d = plant_terms[6]
        if not all_finite(x_ddot) or _outside(d, stroke_min, stroke_max):
            return k, HAND_OVER, x, x_dot, state
        if k < n_samples:
            x_next, x_dot_next, failed = _integrate(
                x, x_dot, x_ddot, tau, wrench, plant_packed, exact, plant_scale, h, substeps, step_kernel, buffers
            )
            if failed or not _pose_ok(x_next, plant_packed, exact, tolerances):
                return k, HAND_OVER, x, x_dot, state
        else:
            x_next, x_dot_next = x, x_dot
        times[k] = t
        kappas[k] = kappa
        record[_X][k] = x
        record[_X_DOT][k] = x_dot
        record[_X_D][k] = x_d
        record[_X_D_DOT][k] = x_d_dot
        record[_X_D_DDOT][k] = x_d_ddot
        record[_D][k] = d
        record[_TAU][k] = tau
        record[_DQ_HAT][k] = q
        record[_DQ][k] = dq
        record[_WRENCH][k] = wrench
        record[_S][k] = s
        x, x_dot, state = x_next, x_dot_next, next_state
    return k1, RAN_THROUGH, x, x_dot, state
