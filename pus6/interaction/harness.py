"""The harness between the child's pelvis and the platform: a 6-DoF spring and damper (docs/assistance.md).

In pose coordinates the harness pulls the platform (pose ``x``) toward the child (pose ``y``) with the
generalised force::

    phi = K_h (y - x) + D_h (y_dot - x_dot)

and the child with ``-phi``. Its energy is ``1/2 (y - x)^T K_h (y - x)`` and it dissipates
``(y_dot - x_dot)^T D_h (y_dot - x_dot)``: the two bodies and the harness exchange energy exactly
(``tests/test_interaction.py`` checks the balance). On the platform ``phi`` is the wrench
``w = T(x)^-T phi`` at P in the world frame (force N, moment N m; :meth:`pus6.Mechanism.external_force`
is ``T^T w``), the wrench the force/torque sensor between platform and harness measures.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ..errors import ParameterError
from ..model.small_linalg import inner
from ..validation import check_vector
from . import kernels

__all__ = ["DEFAULT_DAMPING", "DEFAULT_STIFFNESS", "HarnessParameters", "platform_wrench"]

#: Harness stiffness (N/m x3, N m/rad x3): pus6's assumption for a padded pelvic brace with straps
#: (no measured value for children was found), to be varied by a study (docs/assistance.md).
DEFAULT_STIFFNESS = (5000.0, 5000.0, 5000.0, 150.0, 150.0, 150.0)
#: Harness damping (N s/m x3, N m s/rad x3): the same assumption.
DEFAULT_DAMPING = (50.0, 50.0, 50.0, 1.5, 1.5, 1.5)


@dataclasses.dataclass(frozen=True)
class HarnessParameters:
    """The harness's stiffness ``K_h`` and damping ``D_h`` per pose axis (module docstring).

    Parameters
    ----------
    stiffness : array_like, shape (6,)
        (N/m, N m/rad), > 0.
    damping : array_like, shape (6,)
        (N s/m, N m s/rad), >= 0.
    """

    stiffness: tuple[float, ...] = DEFAULT_STIFFNESS
    damping: tuple[float, ...] = DEFAULT_DAMPING

    def __post_init__(self) -> None:
        k = check_vector("harness stiffness", self.stiffness)
        d = check_vector("harness damping", self.damping)
        if not (k > 0).all():
            raise ParameterError(f"harness stiffness must be > 0 on every axis, got {self.stiffness!r}")
        if not (d >= 0).all():
            raise ParameterError(f"harness damping must be >= 0 on every axis, got {self.damping!r}")
        object.__setattr__(self, "stiffness", tuple(float(v) for v in k))
        object.__setattr__(self, "damping", tuple(float(v) for v in d))

    @functools.cached_property
    def k(self) -> np.ndarray:
        """``K_h`` as an array (N/m, N m/rad), shape (6,)."""
        return np.array(self.stiffness)

    @functools.cached_property
    def d(self) -> np.ndarray:
        """``D_h`` as an array (N s/m, N m s/rad), shape (6,)."""
        return np.array(self.damping)

    def force_on_platform(self, x: np.ndarray, x_dot: np.ndarray, y: np.ndarray, y_dot: np.ndarray) -> np.ndarray:
        """``phi`` (N, N m; generalised, pose coordinates): the harness's pull on the platform."""
        return kernels.harness_force(x, x_dot, y, y_dot, self.k, self.d)

    def energy(self, x: np.ndarray, y: np.ndarray) -> float:
        """Elastic energy (J)."""
        stretch = np.asarray(y) - np.asarray(x)
        return 0.5 * float(inner(stretch * self.k, stretch))

    def dissipation(self, x_dot: np.ndarray, y_dot: np.ndarray) -> float:
        """Power dissipated (W), >= 0."""
        slip = np.asarray(y_dot) - np.asarray(x_dot)
        return float(inner(slip * self.d, slip))


def platform_wrench(x: np.ndarray, phi: np.ndarray, exact: bool) -> np.ndarray:
    """The world-frame wrench at P (N, N m) whose generalised force at pose ``x`` is ``phi``: ``T(x)^-T phi``.

    ``exact`` is the platform's Euler-rate map (:attr:`pus6.model.mechanism.KernelData.exact`).
    """
    return kernels.platform_wrench(np.asarray(x, dtype=float), np.asarray(phi, dtype=float), bool(exact))
