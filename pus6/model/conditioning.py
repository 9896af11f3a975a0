"""How close a pose is to a singularity, and the limits pus6 enforces (docs/conventions.md).

The measure is the 2-norm condition number ``kappa`` of the *homogenised* twist Jacobian

    J~ = J_inv diag(1, 1, 1, 1/L, 1/L, 1/L),     d_dot = J~ [v_p; L omega],

with ``L`` the characteristic length of the platform (the mean distance of its joints from P,
0.08 m for the paper's mechanism). Both columns blocks are then dimensionless, so ``kappa``
does not depend on the unit of length, unlike ``cond(J_inv)`` (:meth:`pus6.Mechanism.condition_number`).
``kappa`` grows without bound at both kinds of singularity of the mechanism: a link
perpendicular to its rail (``e_i . s -> 0``, a row of ``J~`` blows up: slider speeds) and
link lines that become linearly dependent (``J~`` loses rank: actuator forces). Since every
row of ``J~`` has norm >= 1, ``sigma_max >= 1`` and the actuator forces that balance a
platform wrench ``w~ = [f; n / L]`` (N) obey ``|tau| <= |w~| / sigma_min <= kappa |w~|``.

:data:`CONDITION_WARNING` and :data:`CONDITION_LIMIT` are the two thresholds, in this one
place; :func:`classify_condition` is the whole decision, small enough to mirror in C.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit, njit_parallel, prange
from . import kinematics as _kin
from . import scalar_ops
from .parameters import MechanismParameters
from .small_linalg import cholesky_factor_in_place, cholesky_substitute_in_place, condition_number, frobenius_norm

__all__ = [
    "CONDITION_WARNING",
    "CONDITION_LIMIT",
    "CONDITION_OK",
    "CONDITION_NEAR_SINGULAR",
    "CONDITION_SINGULAR",
    "BOUND_MARGIN",
    "characteristic_length",
    "classify_condition",
    "condition_bound",
    "condition_within",
    "screened_condition",
    "homogenised_condition",
    "homogenised_jacobian",
    "pose_condition",
    "pose_condition_batch",
]

#: Above this ``kappa`` a pose is near-singular: a warning (a given load needs actuator forces
#: about 10 times those at home, at most ``kappa / kappa_home = 19``). Derivation in docs/conventions.md.
CONDITION_WARNING = 100.0
#: Above this ``kappa`` a pose counts as singular: the dynamics raise and simulations stop
#: (actuator forces about 100 times those at home; forward kinematics no longer meets 1e-9).
CONDITION_LIMIT = 1000.0

#: :func:`condition_within` trusts the cheap bound alone when it is at most this fraction of the
#: threshold: far more than the rounding of the bound (relative ~kappa^2 * 1e-16), so the decision
#: is that of ``kappa`` itself.
BOUND_MARGIN = 0.5

#: Results of :func:`classify_condition`.
CONDITION_OK = 0
CONDITION_NEAR_SINGULAR = 1
CONDITION_SINGULAR = 2


def characteristic_length(params: MechanismParameters) -> float:
    """Mean distance of the platform joints from P, ``mean_i |a_i^p|`` (m)."""
    return float(np.mean(np.linalg.norm(params.platform_joints, axis=1)))


@njit
def classify_condition(kappa: float, warning: float, limit: float) -> int:
    """``CONDITION_SINGULAR`` if ``kappa > limit`` or NaN, ``CONDITION_NEAR_SINGULAR`` if
    ``kappa > warning``, else ``CONDITION_OK``."""
    if not kappa <= limit:
        return CONDITION_SINGULAR
    if kappa > warning:
        return CONDITION_NEAR_SINGULAR
    return CONDITION_OK


@njit
def homogenised_jacobian(J_inv: np.ndarray, length: float) -> np.ndarray:
    """``J~ = J_inv diag(1, 1, 1, 1/L, 1/L, 1/L)`` (-) for ``length = L`` (m)."""
    scaled = J_inv.copy()
    for i in range(6):
        for k in range(3, 6):
            scaled[i, k] = J_inv[i, k] / length
    return scaled


@njit
def homogenised_condition(J_inv: np.ndarray, length: float) -> float:
    """``kappa = cond_2(J_inv diag(1, 1, 1, 1/L, 1/L, 1/L))`` (-) for ``length = L`` (m)."""
    return condition_number(homogenised_jacobian(J_inv, length))


@njit
def condition_bound(J_inv: np.ndarray, length: float) -> float:
    """``||J~||_F ||J~^-1||_F`` (-): an upper bound of ``kappa`` at a fraction of its cost.

    ``sigma_max <= ||J~||_F`` and ``1 / sigma_min = ||J~^-1||_2 <= ||J~^-1||_F``, so
    ``kappa <= bound``; and ``||A||_F <= sqrt(6) ||A||_2`` gives ``bound <= 6 kappa``, both up to the
    Gram matrix's rounding, relative ``kappa^2 1e-16`` (1e-10 at the limit :data:`CONDITION_LIMIT`; above
    ``kappa`` ~ 1e6 the value is NaN or merely far above every threshold). The second
    factor is ``||J~^-1||_F^2 = trace((J~^T J~)^-1)``, from Cholesky solves with the Gram matrix
    ``J~^T J~`` (:func:`pus6.model.small_linalg.cholesky_solve_in_place`'s factorisation once, its
    substitutions once per unit vector) instead of the Jacobi sweeps of
    :func:`homogenised_condition` or an inverse by elimination, whose every pivot's branch the
    generated code would evaluate (the native plant's pose check: 1,131 operations instead of 2,208).
    NaN where the Gram matrix is not positive definite (``J~`` singular or nearly so), so that
    :func:`condition_within` then takes ``kappa`` itself.
    """
    scaled = homogenised_jacobian(J_inv, length)
    gram = np.empty((6, 6))
    for i in range(6):
        for j in range(6):
            acc = scaled[0, i] * scaled[0, j]
            for k in range(1, 6):
                acc = acc + scaled[k, i] * scaled[k, j]
            gram[i, j] = acc
    positive = cholesky_factor_in_place(gram) > 0.0
    trace = 0.0
    for k in range(6):
        column = np.zeros(6)
        column[k] = 1.0
        cholesky_substitute_in_place(gram, column)  # column k of the inverse, as cholesky_solve_in_place solves it
        entry = scalar_ops.select(positive, column[k], np.nan)
        trace = entry if k == 0 else trace + entry
    return frobenius_norm(scaled) * np.sqrt(trace)


@njit
def condition_within(J_inv: np.ndarray, length: float, threshold: float) -> bool:
    """Whether ``kappa <= threshold`` (False for NaN), from :func:`condition_bound` when that is
    at most ``BOUND_MARGIN * threshold``, else from ``kappa`` (:func:`homogenised_condition`).
    The answer is always that of ``kappa``; the bound only spares the singular values far from
    the threshold (the native plant FMU checks every step this way)."""
    return screened_condition(J_inv, length, threshold) <= threshold


@njit
def screened_condition(J_inv: np.ndarray, length: float, threshold: float) -> float:
    """A value ``v`` with the same answer as ``kappa`` to ``0 <= v <= threshold`` (False for NaN):
    :func:`condition_bound` where that is at most ``BOUND_MARGIN * threshold`` (then ``0 <= kappa <= bound``
    is within the threshold too), else ``kappa`` itself (:func:`homogenised_condition`), for a check that
    needs the value only where it fails (the safety supervisor's)."""
    bound = condition_bound(J_inv, length)
    if bound <= BOUND_MARGIN * threshold:
        return bound
    return homogenised_condition(J_inv, length)


@njit
def pose_condition(x: np.ndarray, packed: np.ndarray, length: float) -> float:
    """``kappa`` (-) at pose ``x`` (m, rad); NaN if a leg cannot reach ``x``."""
    return homogenised_condition(_kin.twist_jacobian(x, packed), length)


@njit_parallel
def pose_condition_batch(xs: np.ndarray, packed: np.ndarray, length: float) -> np.ndarray:
    """:func:`pose_condition` for poses ``xs`` of shape (N, 6); returns (N,)."""
    out = np.empty(xs.shape[0])
    for n in prange(xs.shape[0]):
        out[n] = pose_condition(xs[n], packed, length)
    return out
