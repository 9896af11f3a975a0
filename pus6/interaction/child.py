"""The child's pelvis and trunk as a body that walks its own gait (docs/assistance.md, *The child*).

The body is the child's head, arms and trunk (HAT) lumped at the pelvis point: pose ``y`` and rate
``y_dot`` in pus6's pose coordinates (m, rad; the platform's), with the constant mass matrix
``M_c = diag(m, m, m, I_tilt, I_rotation, I_obliquity)``. The legs carry the body's weight (gravity and
the legs' support cancel and are not modelled); what the model describes is the motion about that
support. Its equation, with the generalised interaction force ``f_h`` of the harness on the child::

    M_c y_ddot = f_own + f_h
    f_own = s (M_c yw_ddot + K_c (yw - y) + D_c (yw_dot - y_dot)) + (1 - s) K_c sag

``yw`` is the gait the child wants (a normative cycle with its own cadence and variability), ``s`` in
``(0, 1]`` its strength: at ``s = 1`` and without a harness force the child walks ``yw`` exactly
(feed-forward and a PD); a weaker child follows it less, and a ``sag`` (the passive wrench its weakness
lets through, written as the pose deviation it causes at half strength: the static deviation is
``(1 - s) / s sag``) pulls it off. ``K_c = M_c (2 pi f_c)^2`` and ``D_c = 2 zeta M_c (2 pi f_c)`` from
a natural frequency ``f_c`` and a damping ratio ``zeta``.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from ..errors import ParameterError
from ..validation import check_vector
from .kernels import own_effort

__all__ = ["HAT_FRACTION", "STRENGTH_BLEND", "ChildParameters"]

#: Mass of head, arms and trunk over body mass (-), Winter's anthropometric table (Biomechanics and
#: Motor Control of Human Movement, 4th ed., Table 4.1: HAT 0.678).
HAT_FRACTION = 0.678
#: Duration (s) of the linear blend from one strength to the next.
STRENGTH_BLEND = 1.0


@dataclasses.dataclass(frozen=True)
class ChildParameters:
    """The child model's parameters (module docstring).

    Parameters
    ----------
    mass : float
        HAT mass ``m`` (kg), > 0; default :data:`HAT_FRACTION` of a 25.3 kg 7-year-old.
    inertia : array_like, shape (3,)
        Moments of inertia for tilt, rotation and obliquity (kg m^2), > 0; default a 0.22 x 0.40 x 0.14 m
        box (lateral x vertical x anteroposterior) of ``mass``.
    frequency : float
        Natural frequency ``f_c`` of the child's own control (Hz), > 0.
    damping_ratio : float
        Its damping ratio ``zeta`` (-), > 0.
    strength : float
        ``s`` at the start (-), in (0, 1].
    strength_after : float or None
        ``s`` after ``strength_time``; None: no change.
    strength_time : float
        When the strength starts to change (s); it then blends linearly over :data:`STRENGTH_BLEND`.
    sag : array_like, shape (6,)
        Pose deviation (m, rad) the child's weakness lets through at half strength.
    """

    mass: float = HAT_FRACTION * 25.3
    inertia: tuple[float, float, float] = (0.26, 0.10, 0.30)
    frequency: float = 3.0
    damping_ratio: float = 0.7
    strength: float = 1.0
    strength_after: float | None = None
    strength_time: float = math.inf
    sag: tuple[float, ...] = (0.0,) * 6

    def __post_init__(self) -> None:
        for name in ("mass", "frequency", "damping_ratio"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f"child {name} must be a positive finite number, got {value!r}")
        inertia = check_vector("child inertia", self.inertia, 3)
        if not (inertia > 0).all():
            raise ParameterError(f"child inertia must be > 0 on every axis, got {self.inertia!r}")
        for name in ("strength", "strength_after"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, float)) and 0 < value <= 1):
                raise ParameterError(f"child {name} must be in (0, 1], got {value!r}")
        if not (isinstance(self.strength_time, (int, float)) and self.strength_time >= 0):
            raise ParameterError(f"child strength_time must be a time >= 0 (s), got {self.strength_time!r}")
        object.__setattr__(self, "inertia", tuple(float(v) for v in inertia))
        object.__setattr__(self, "sag", tuple(float(v) for v in check_vector("child sag", self.sag)))

    @functools.cached_property
    def mass_vector(self) -> np.ndarray:
        """The diagonal of ``M_c`` (kg, kg m^2), shape (6,)."""
        return np.array([self.mass] * 3 + list(self.inertia))

    @functools.cached_property
    def stiffness(self) -> np.ndarray:
        """``K_c`` (N/m, N m/rad), shape (6,)."""
        return self.mass_vector * (2 * math.pi * self.frequency) ** 2

    @functools.cached_property
    def damping(self) -> np.ndarray:
        """``D_c`` (N s/m, N m s/rad), shape (6,)."""
        return self.mass_vector * 2 * self.damping_ratio * 2 * math.pi * self.frequency

    @functools.cached_property
    def sag_vector(self) -> np.ndarray:
        """``sag`` as an array (m, rad), shape (6,)."""
        return np.array(self.sag)

    def kernel_arguments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(M_c diagonal, K_c, D_c, sag)``: what :mod:`pus6.interaction.kernels` takes of the child."""
        return self.mass_vector, self.stiffness, self.damping, self.sag_vector

    def strength_at(self, times: np.ndarray) -> np.ndarray:
        """``s`` (-) at ``times`` (s)."""
        times = np.asarray(times, dtype=float)
        if self.strength_after is None:
            return np.full(times.shape, float(self.strength))
        u = np.clip((times - self.strength_time) / STRENGTH_BLEND, 0.0, 1.0)
        return self.strength + (self.strength_after - self.strength) * u

    def own_force(
        self, s: float, y: np.ndarray, y_dot: np.ndarray, yw: np.ndarray, yw_dot: np.ndarray, yw_ddot: np.ndarray
    ) -> np.ndarray:
        """``f_own`` (N, N m; generalised, pose coordinates) at strength ``s`` (module docstring)."""
        return own_effort(float(s), y, y_dot, yw, yw_dot, yw_ddot, *self.kernel_arguments())
