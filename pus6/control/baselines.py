"""Baseline controllers: computed-torque PD and conventional sliding mode with a boundary
layer. Both use the nominal model for feedback linearisation; neither has internal state.

Both are of the form ``tau = J^-T [M0 (x_d_ddot + v) + C0 x_dot + G0]`` with an outer law
``v`` (m/s^2, rad/s^2); under the true plant ``e2_dot = v + dq``. The laws are the kernels
:func:`pus6.control.kernels.computed_torque_law` and :func:`~pus6.control.kernels.smc_law`.
"""

from __future__ import annotations

import dataclasses
from abc import abstractmethod
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from ..model.mechanism import Mechanism
from . import kernels
from ._validation import ArrayFieldsEq, GainRule, axis_gain, check_gains
from .base import Controller, ControllerOutput

__all__ = ["BoundaryLayerSmc", "BoundaryLayerSmcParameters", "ComputedTorquePD", "ComputedTorqueParameters"]


class _FeedbackLinearising(Controller):
    """Common part of the baselines: ``tau = J^-T [M0 (x_d_ddot + v_0) + C0 x_dot + G0] + J^-T M0 v_1``
    from the kernel of :meth:`_law`, and no internal state."""

    n_states = 0
    #: Names of the two force components: ``J^-T [M0 (x_d_ddot + v_0) + C0 x_dot + G0]`` and
    #: ``J^-T M0 v_1`` (N).
    _COMPONENTS: tuple[str, str]

    @abstractmethod
    def _law(self, x, x_dot, ref, packed, exact, scale):
        """The law's kernel (:mod:`pus6.control.kernels`) at the checked state: ``(tau, parts,
        s, e1, e2)`` with the two force components as the columns of ``parts`` (N) and the
        published error measure ``s``."""

    def evaluate(self, t, state, x, x_dot, ref):
        state, x, x_dot = self._check(state, x, x_dot, ref)
        x, packed, exact, scale = self.nominal.arguments(x)
        tau, parts, s, e1, e2 = self._law(x, x_dot, ref, packed, exact, scale)
        out = ControllerOutput(
            tau=tau,
            s=s,
            dq_hat=np.zeros(6),
            e1=e1,
            e2=e2,
            components={self._COMPONENTS[0]: parts[:, 0], self._COMPONENTS[1]: parts[:, 1]},
        )
        return out, np.zeros(0)


@dataclasses.dataclass(frozen=True, eq=False)
class ComputedTorqueParameters(ArrayFieldsEq):
    """Gains of :class:`ComputedTorquePD`: ``v = -kp e1 - kd e2``; scalars or 6-vectors.

    Defaults give a critically damped error response at 30 rad/s on every axis (stable with
    a zero-order hold up to well beyond h = 10 ms: ``kd h = 0.6``).

    Parameters
    ----------
    kp : float or array_like
        Stiffness (1/s^2), > 0.
    kd : float or array_like
        Damping (1/s), > 0.
    """

    kp: ArrayLike = 900.0
    kd: ArrayLike = 60.0

    #: The checks of the gains, in order (:func:`pus6.control._validation.check_gains`).
    RULES: ClassVar[tuple[GainRule, ...]] = (GainRule("kp"), GainRule("kd"))

    def __post_init__(self) -> None:
        check_gains(self, self.RULES)

    @classmethod
    def from_bandwidth(cls, omega: float, zeta: float = 1.0) -> ComputedTorqueParameters:
        """``kp = omega^2``, ``kd = 2 zeta omega`` for natural frequency ``omega`` (rad/s)."""
        omega_ = axis_gain("omega", omega)
        zeta_ = axis_gain("zeta", zeta)
        return cls(kp=omega_**2, kd=2.0 * zeta_ * omega_)


class ComputedTorquePD(_FeedbackLinearising):
    """Computed-torque (inverse-dynamics) PD control with the nominal model.

    ``tau = J^-T [M0 (x_d_ddot - kp e1 - kd e2) + C0 x_dot + G0]``. Its output ``s`` is
    the error measure ``e2 + (kp/kd) e1`` (m/s, rad/s); its force components are
    ``"feedforward"`` and ``"feedback"``.

    Parameters
    ----------
    model : Mechanism
        The controller's (nominal) model.
    params : ComputedTorqueParameters, optional
        Gains; default 30 rad/s critically damped.
    """

    _COMPONENTS = ("feedforward", "feedback")

    def __init__(self, model: Mechanism, params: ComputedTorqueParameters | None = None) -> None:
        super().__init__(model)
        self.params = params if params is not None else ComputedTorqueParameters()
        if not isinstance(self.params, ComputedTorqueParameters):
            raise ParameterError(f"params must be ComputedTorqueParameters, got {type(self.params).__name__}")

    def _law(self, x, x_dot, ref, packed, exact, scale):
        p = self.params
        return kernels.computed_torque_law(
            x, x_dot, ref.x_d, ref.x_d_dot, ref.x_d_ddot, p.kp, p.kd, packed, exact, scale
        )

    def __repr__(self) -> str:
        return self._gains_repr(self.params, ("kp", "kd"))


@dataclasses.dataclass(frozen=True, eq=False)
class BoundaryLayerSmcParameters(ArrayFieldsEq):
    """Gains of :class:`BoundaryLayerSmc`; scalars or 6-vectors.

    ``s = e2 + lam e1`` and ``v = -lam e2 - eta s - K sat(s / phi)``. Inside the boundary
    layer the law is linear with gain ``eta + K/phi`` (1/s); outside it pushes with ``K``.
    Defaults: ``lam = 10 /s``; ``K = 5 m/s^2`` on the position axes and ``20 rad/s^2`` on the
    angle axes (about twice the largest Section 5.2 lumped uncertainty, ~2.3 m/s^2 and
    ~10 rad/s^2); ``phi = 0.05 m/s`` and ``0.2 rad/s`` (layer gain ``K/phi = 100 /s``, so a
    zero-order hold up to h = 10 ms keeps ``h K/phi <= 1``).

    Parameters
    ----------
    lam : float or array_like
        Surface slope (1/s), > 0.
    K : float or array_like
        Switching gain (m/s^2, rad/s^2), > 0.
    phi : float or array_like
        Boundary-layer half-width (m/s, rad/s), > 0.
    eta : float or array_like
        Additional linear reaching gain (1/s), >= 0.
    """

    lam: ArrayLike = 10.0
    K: ArrayLike = (5.0, 5.0, 5.0, 20.0, 20.0, 20.0)
    phi: ArrayLike = (0.05, 0.05, 0.05, 0.2, 0.2, 0.2)
    eta: ArrayLike = 0.0

    #: The checks of the gains, in order (:func:`pus6.control._validation.check_gains`).
    RULES: ClassVar[tuple[GainRule, ...]] = (
        GainRule("lam"), GainRule("K"), GainRule("phi"), GainRule("eta", lower_inclusive=True)
    )

    def __post_init__(self) -> None:
        check_gains(self, self.RULES)


class BoundaryLayerSmc(_FeedbackLinearising):
    """Conventional sliding-mode control with a boundary layer (Slotine's ``sat``).

    ``tau = J^-T [M0 (x_d_ddot - lam e2 - eta s - K sat(s/phi)) + C0 x_dot + G0]`` with
    ``s = e2 + lam e1`` (m/s, rad/s); force components ``"equivalent"`` (the ``-lam e2``
    part with the feedforward) and ``"switching"``.

    Parameters
    ----------
    model : Mechanism
        The controller's (nominal) model.
    params : BoundaryLayerSmcParameters, optional
        Gains; see the defaults there.
    """

    _COMPONENTS = ("equivalent", "switching")

    def __init__(self, model: Mechanism, params: BoundaryLayerSmcParameters | None = None) -> None:
        super().__init__(model)
        self.params = params if params is not None else BoundaryLayerSmcParameters()
        if not isinstance(self.params, BoundaryLayerSmcParameters):
            raise ParameterError(f"params must be BoundaryLayerSmcParameters, got {type(self.params).__name__}")

    def _law(self, x, x_dot, ref, packed, exact, scale):
        p = self.params
        return kernels.smc_law(
            x, x_dot, ref.x_d, ref.x_d_dot, ref.x_d_ddot, p.lam, p.K, p.phi, p.eta, packed, exact, scale
        )

    def __repr__(self) -> str:
        return self._gains_repr(self.params, ("lam", "K", "phi", "eta"))
