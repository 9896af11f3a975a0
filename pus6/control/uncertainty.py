"""The lumped uncertainty ``dq`` that the adaptive estimate of ADE-NFTSM tracks (Eq. 31)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..model.mechanism import Mechanism

__all__ = ["lumped_uncertainty"]


def lumped_uncertainty(
    plant: Mechanism,
    model: Mechanism,
    x: ArrayLike,
    x_dot: ArrayLike,
    x_ddot: ArrayLike,
    wrench: ArrayLike | None = None,
) -> np.ndarray:
    """True lumped uncertainty ``dq = M0^-1 (F_ext - dM x_ddot - dC x_dot - dG)`` (Eq. 31).

    ``dM = M - M0`` etc. are the differences between the true plant and the controller's
    model; ``F_ext = T(x)^T [f; n]`` is the plant's generalised external force. Equivalently, for the true acceleration ``x_ddot`` produced by forces ``tau``,
    ``dq = x_ddot - M0^-1 (J0^T tau - C0 x_dot - G0)``: the part of the acceleration the
    nominal model does not explain.

    Parameters
    ----------
    plant : Mechanism
        The true mechanism (with its modelling error).
    model : Mechanism
        The controller's nominal model.
    x, x_dot : array_like, shape (6,)
        Pose (m, rad) and pose rate (m/s, rad/s).
    x_ddot : array_like, shape (6,)
        True pose acceleration (m/s^2, rad/s^2) at that instant.
    wrench : array_like, shape (6,), optional
        External force (N) and moment (N m) at P, world frame.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``dq`` (m/s^2, rad/s^2).
    """
    return plant.lumped_uncertainty(model, x, x_dot, x_ddot, wrench)
