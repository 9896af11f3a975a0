"""Inverse dynamics along a trajectory: the numerical experiment of the paper's Section 5.1.

For a trajectory ``x(t)`` sampled on a time grid, :func:`inverse_dynamics_along` computes
the slider positions ``d(t)`` and the actuator forces ``tau(t)`` that realise it under
gravity alone (no external wrench). :func:`paper_inverse_dynamics` does so for the paper's four
trajectories, and :func:`mirror_symmetry_error` measures the symmetry the paper claims:
trajectories (1)/(2) and (3)/(4) are mirror images in the plane ``x = 0``, which maps
motor 1 to 2, 3 to 6 and 4 to 5, so their forces must agree after that swap.

Examples
--------
>>> from pus6 import Mechanism
>>> from pus6.sim.section51 import paper_inverse_dynamics, mirror_symmetry_error, time_grid
>>> results = paper_inverse_dynamics(Mechanism.paper(), time_grid(10.0, 0.01))
>>> error = mirror_symmetry_error(results[1], results[2])     # N, about 1e-13
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError, NearSingularWarning, SingularConfigurationError, UnreachablePoseError
from ..inputs import trajectories
from ..inputs.trajectories import Trajectory
from ..model.mechanism import Mechanism
from ..tables import write_csv

__all__ = [
    "InverseDynamicsResult",
    "MIRROR_MOTOR_PERMUTATION",
    "MIRROR_PAIRS",
    "inverse_dynamics_along",
    "paper_inverse_dynamics",
    "mirror_symmetry_error",
    "time_grid",
]

#: Motor ``j`` (0-based) of a motion corresponds to motor ``MIRROR_MOTOR_PERMUTATION[j]`` of
#: its mirror image in the plane ``x = 0``: motors 1<->2, 3<->6, 4<->5 (1-based).
MIRROR_MOTOR_PERMUTATION = np.array([1, 0, 5, 4, 3, 2])

#: Pairs of Section 5.1 trajectories that are mirror images of each other.
MIRROR_PAIRS = ((1, 2), (3, 4))


@dataclasses.dataclass(frozen=True, eq=False)
class InverseDynamicsResult:
    """Slider positions and actuator forces along a sampled trajectory.

    Attributes
    ----------
    name : str
        Name of the trajectory, e.g. ``"(1)"``.
    label : str
        Longer description for plot titles, e.g. ``"(1) x = [0, 0.42, 0, 0, -0.1t, -0.1t]"``.
    time : numpy.ndarray, shape (N,)
        Sample times (s).
    x : numpy.ndarray, shape (N, 6)
        Poses (m, rad).
    d : numpy.ndarray, shape (N, 6)
        Slider positions along the rails (m).
    tau : numpy.ndarray, shape (N, 6)
        Actuator forces along the rails (N); NaN at the samples beyond the condition limit.
    condition : numpy.ndarray, shape (N,)
        Condition number ``kappa`` (-) of each pose (:mod:`pus6.model.conditioning`).
    condition_warning, condition_limit : float
        The mechanism's thresholds on ``kappa`` when the result was computed.
    """

    name: str
    label: str
    time: np.ndarray
    x: np.ndarray
    d: np.ndarray
    tau: np.ndarray
    condition: np.ndarray
    condition_warning: float
    condition_limit: float

    @property
    def singular(self) -> np.ndarray:
        """Mask (N,) of the samples beyond the condition limit (no forces computed)."""
        return ~(self.condition <= self.condition_limit)

    @property
    def near_singular(self) -> np.ndarray:
        """Mask (N,) of the samples beyond the warning threshold but within the limit."""
        return (self.condition > self.condition_warning) & ~self.singular

    @property
    def max_abs_tau(self) -> np.ndarray:
        """Largest ``|tau_j|`` over time for each motor j (N), shape (6,), over the samples within
        the condition limit (NaN if there are none)."""
        inside = self.tau[~self.singular]
        return np.abs(inside).max(axis=0) if inside.size else np.full(6, np.nan)

    def to_csv(self, path: str | Path) -> Path:
        """Write columns ``time, x[1]..x[6], d[1]..d[6], condition, tau[1]..tau[6]`` (s, m, rad, -, N).

        The file is also a valid trajectory file for :meth:`pus6.inputs.trajectories.CsvTrajectory.from_file`.
        """
        return write_csv(
            path, {"time": self.time, "x": self.x, "d": self.d, "condition": self.condition, "tau": self.tau}
        )


def time_grid(duration: float, dt: float, start: float = 0.0) -> np.ndarray:
    """Uniform times ``start + k dt`` (s) for ``k = 0, 1, ...`` up to ``start + duration``.

    Parameters
    ----------
    duration : float
        Length of the interval (s), >= 0.
    dt : float
        Step (s), > 0. If it does not divide ``duration``, the grid stops at the last step
        before ``start + duration``.
    start : float
        First time (s).

    Returns
    -------
    numpy.ndarray, shape (N,)
        The times; ``time_grid(10, 0.01)`` has 1001 of them, ending at 10 s.
    """
    if not (math.isfinite(duration) and duration >= 0):
        raise InputError(f"duration must be finite and >= 0 s, got {duration}")
    if not (math.isfinite(dt) and dt > 0):
        raise InputError(f"time step dt must be finite and > 0 s, got {dt}")
    steps = math.floor(duration / dt + 1e-9)  # 1e-9: 10 / 0.01 must give 1000 steps, not 999
    return start + dt * np.arange(steps + 1)


def inverse_dynamics_along(mechanism: Mechanism, trajectory: Trajectory, times: ArrayLike) -> InverseDynamicsResult:
    """Slider positions and actuator forces (gravity only, no external wrench) along a trajectory.

    Parameters
    ----------
    mechanism : Mechanism
        The model (parameters, Euler-rate map, modelling error).
    trajectory : Trajectory
        The motion ``x(t)`` with its derivatives.
    times : array_like, shape (N,)
        Sample times (s), within the trajectory's time span.

    Returns
    -------
    InverseDynamicsResult
        With NaN forces at the samples whose condition number exceeds the mechanism's
        ``condition_limit`` (:attr:`InverseDynamicsResult.singular`); no warning is emitted for
        the near-singular ones (:attr:`InverseDynamicsResult.near_singular` lists them).

    Raises
    ------
    UnreachablePoseError, SingularConfigurationError
        If the trajectory passes through a pose the mechanism cannot reach (or a slider leaves
        its stroke) or one where a link is perpendicular to its rail; the message gives the
        trajectory and the time.
    InputError
        If ``times`` is not a non-empty 1-D array of finite times within the time span.
    """
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or times.size == 0:
        raise InputError(f"times must be a non-empty 1-D array, got shape {times.shape}")
    x, x_dot, x_ddot = trajectory.evaluate(times)
    d = _checked_slider_positions(mechanism, trajectory, times, x)
    condition = mechanism.conditioning_batch(x)
    inside = condition <= mechanism.condition_limit
    tau = np.full_like(x, np.nan)
    if inside.any():
        with warnings.catch_warnings():  # reported through the result's near_singular mask
            warnings.simplefilter("ignore", NearSingularWarning)
            tau[inside] = mechanism.inverse_dynamics_batch(x[inside], x_dot[inside], x_ddot[inside])
    return InverseDynamicsResult(
        trajectory.name, trajectory.label, times, x, d, tau, condition, mechanism.condition_warning,
        mechanism.condition_limit,
    )


def _checked_slider_positions(
    mechanism: Mechanism, trajectory: Trajectory, times: np.ndarray, poses: np.ndarray
) -> np.ndarray:
    """Inverse kinematics pose by pose (about 15 us each).

    The single-pose call checks reach, singularity and stroke limits; the batch call checks
    reach only. An error gets the trajectory's name and the time prefixed to its message.
    """
    d = np.empty_like(poses)
    for k, pose in enumerate(poses):
        try:
            d[k] = mechanism.inverse_kinematics(pose)
        except (UnreachablePoseError, SingularConfigurationError) as exc:
            exc.args = (f"trajectory {trajectory.name} at t = {times[k]:g} s: {exc}",)
            raise
    return d


def paper_inverse_dynamics(mechanism: Mechanism, times: ArrayLike) -> dict[int, InverseDynamicsResult]:
    """Inverse dynamics along the paper's Section 5.1 trajectories (1)-(4).

    Parameters
    ----------
    mechanism : Mechanism
        The model; :meth:`Mechanism.paper` reproduces the paper.
    times : array_like, shape (N,)
        Sample times (s); the paper uses [0, 10] s.

    Returns
    -------
    dict of int to InverseDynamicsResult
        Keyed by the trajectory number 1-4.
    """
    return {n: inverse_dynamics_along(mechanism, trajectories.paper_section51(n), times) for n in range(1, 5)}


def mirror_symmetry_error(result: InverseDynamicsResult, mirror: InverseDynamicsResult) -> float:
    """``max |tau(result) - swap(tau(mirror))|`` (N), the motors swapped 1<->2, 3<->6, 4<->5.

    Zero, up to rounding, when the two motions are mirror images in the plane ``x = 0``. Samples
    without forces (beyond the condition limit) in either are skipped; NaN if none is left.

    Parameters
    ----------
    result, mirror : InverseDynamicsResult
        The two motions, sampled at the same times.
    """
    if result.time.shape != mirror.time.shape or not np.array_equal(result.time, mirror.time):
        raise InputError(f"trajectories {result.name} and {mirror.name} are not sampled at the same times")
    difference = np.abs(result.tau - mirror.tau[:, MIRROR_MOTOR_PERMUTATION])
    computed = np.isfinite(difference).all(axis=1)  # forces are NaN beyond the condition limit
    return float(difference[computed].max()) if computed.any() else math.nan
