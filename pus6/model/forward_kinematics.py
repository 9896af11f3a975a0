"""Forward kinematics that converges wherever the mechanism can be: continuation in slider space.

A parallel mechanism has several poses for one set of slider positions (assembly modes), and
Newton's method on the inverse kinematics from a fixed start leaves the workspace (a leg cannot
reach, NaN) or lands on another mode when the target is far from the start. pus6 therefore
follows the solution branch of a start pose ``x0`` (normally the home pose) along the straight
path in slider space,

    d(lam) = d0 + lam (d - d0),      d0 = IK(x0),   lam from 0 to 1,

solving ``IK(x) = d(lam)`` by Newton's method at each step from the previous solution (the
first Newton step from there is the Euler predictor along the path). A step is accepted when

* Newton contracts: each correction is at most half the previous one (so the iterates stay in
  the basin of the branch being followed) and reaches the tolerance within ``max_iter`` steps;
* the sign of ``det J_inv`` is that of the start pose (the branch did not cross a singularity
  into another assembly mode).

A rejected step is halved, an accepted one doubles the next; the first try is the whole path
(``lam = 0 -> 1``), which is plain Newton from ``x0`` with the contraction test, so an easy
target costs no more than Newton. When the step falls below :data:`MIN_STEP` the straight path
meets a singularity of the branch, or leaves the set of slider positions the branch can
produce: the target is then not reachable in the assembly mode of ``x0`` along this path, and
the status says which of the two was seen.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit, njit_parallel, prange
from . import kinematics as _kin
from .small_linalg import solve

__all__ = [
    "FK_OK",
    "FK_LEFT_WORKSPACE",
    "FK_SINGULAR_PATH",
    "FK_TOO_MANY_STEPS",
    "FK_REASONS",
    "MIN_STEP",
    "MAX_PATH_STEPS",
    "PATH_TOLERANCE",
    "newton_contracting",
    "continuation",
    "continuation_batch",
]

#: Status codes of :func:`continuation`.
FK_OK = 0
FK_LEFT_WORKSPACE = 1
FK_SINGULAR_PATH = 2
FK_TOO_MANY_STEPS = 3

#: Human-readable reasons by status code, for error messages and reports.
FK_REASONS = {
    FK_OK: "converged",
    FK_LEFT_WORKSPACE: "the slider path leaves the workspace of this assembly mode (a leg cannot reach)",
    FK_SINGULAR_PATH: "the slider path meets a singularity (Newton stops contracting or det J_inv changes sign)",
    FK_TOO_MANY_STEPS: "too many continuation steps",
}

#: Smallest continuation step (fraction of the slider path) before giving up.
MIN_STEP = 1e-7
#: Largest number of continuation steps (accepted and rejected).
MAX_PATH_STEPS = 4000
#: Residual tolerance (m) at the intermediate points of the path; the end point uses ``tol``.
PATH_TOLERANCE = 1e-10

# Outcomes of one Newton correction.
_CONVERGED = 0
_NOT_FINITE = 1
_NOT_CONTRACTING = 2


@njit
def newton_contracting(target, x, packed, tol, max_iter):
    """Newton's method on ``IK(x) = target`` that stops as soon as it stops contracting.

    Parameters
    ----------
    target : numpy.ndarray, shape (6,)
        Slider positions (m).
    x : numpy.ndarray, shape (6,)
        Start (m, rad); not modified.
    packed : numpy.ndarray
        :func:`pus6.model.kinematics.pack_parameters`.
    tol : float
        Tolerance on ``max |IK(x) - target|`` (m).
    max_iter : int
        Most Newton steps.

    Returns
    -------
    x : numpy.ndarray, shape (6,)
        Last iterate.
    outcome : int
        0 converged, 1 an iterate left the workspace (NaN), 2 a correction was not at most half
        the previous one, or ``max_iter`` steps did not reach ``tol``.
    iterations : int
        Newton steps taken.
    """
    x = x.copy()
    previous = np.inf
    for it in range(max_iter + 1):
        error = _kin.slider_positions(x, packed) - target
        residual = np.max(np.abs(error))
        if not np.isfinite(residual):
            return x, _NOT_FINITE, it
        if residual <= tol:
            return x, _CONVERGED, it
        if it == max_iter:
            break
        dx = solve(_kin.jacobian(x, packed, True), error)
        size = np.max(np.abs(dx))
        if not np.isfinite(size):
            return x, _NOT_FINITE, it
        if size > 0.5 * previous:
            return x, _NOT_CONTRACTING, it
        previous = size
        x = x - dx
    return x, _NOT_CONTRACTING, max_iter


@njit
def _aspect(x, packed):
    """Sign of ``det J_inv`` at ``x``: which side of the singularities (assembly mode) ``x`` is on."""
    return np.sign(np.linalg.det(_kin.twist_jacobian(x, packed)))


@njit
def continuation(d, start, packed, tol, max_iter):
    """Pose with slider positions ``d`` on the branch of ``start``, by continuation (module docstring).

    Parameters
    ----------
    d : numpy.ndarray, shape (6,)
        Slider positions (m).
    start : numpy.ndarray, shape (6,)
        A reachable, non-singular pose (m, rad) whose branch is followed, e.g. the home pose.
    packed : numpy.ndarray
        :func:`pus6.model.kinematics.pack_parameters`.
    tol : float
        Tolerance on ``max |IK(x) - d|`` at the end (m).
    max_iter : int
        Most Newton steps per correction.

    Returns
    -------
    x : numpy.ndarray, shape (6,)
        The pose (status ``FK_OK``), or the last point reached on the path.
    status : int
        ``FK_OK`` or the reason of the failure (:data:`FK_REASONS`).
    reached : float
        Fraction of the slider path followed (1 on success).
    steps : int
        Continuation steps tried.
    iterations : int
        Newton steps in all.
    """
    d0 = _kin.slider_positions(start, packed)
    aspect = _aspect(start, packed)
    x = start.copy()
    reached = 0.0
    h = 1.0
    iterations = 0
    last_failure = FK_SINGULAR_PATH
    for steps in range(1, MAX_PATH_STEPS + 1):
        h = min(h, 1.0 - reached)
        trial = reached + h
        final = trial >= 1.0
        target = d if final else d0 + trial * (d - d0)
        x_new, outcome, it = newton_contracting(target, x, packed, tol if final else max(tol, PATH_TOLERANCE), max_iter)
        iterations += it
        if outcome == _CONVERGED and _aspect(x_new, packed) == aspect:
            x = x_new
            reached = 1.0 if final else trial
            if final:
                return x, FK_OK, reached, steps, iterations
            h = 2.0 * h
            continue
        last_failure = FK_LEFT_WORKSPACE if outcome == _NOT_FINITE else FK_SINGULAR_PATH
        h = 0.5 * h
        if h < MIN_STEP:
            return x, last_failure, reached, steps, iterations
    return x, FK_TOO_MANY_STEPS, reached, MAX_PATH_STEPS, iterations


@njit_parallel
def continuation_batch(ds, start, packed, tol, max_iter):
    """:func:`continuation` for slider positions ``ds`` (N, 6) from one start pose.

    Returns
    -------
    xs : numpy.ndarray, shape (N, 6)
    status : numpy.ndarray of int, shape (N,)
    reached : numpy.ndarray, shape (N,)
    """
    n = ds.shape[0]
    xs = np.empty((n, 6))
    status = np.empty(n, dtype=np.int64)
    reached = np.empty(n)
    for k in prange(n):
        x, s, r, _, _ = continuation(ds[k], start, packed, tol, max_iter)
        xs[k] = x
        status[k] = s
        reached[k] = r
    return xs, status, reached
