"""The controller contract shared by every controller of :mod:`pus6.control`.

A controller maps the measured state ``(x, x_dot)`` of the mechanism, a reference
``(x_d, x_d_dot, x_d_ddot)`` and its own internal state (for example the adaptive
disturbance estimate) to actuator forces ``tau`` (N). It can be run in two ways:

* **continuous time** – :meth:`Controller.output` gives the algebraic part and
  :meth:`Controller.derivative` the time derivative of the internal state, so that a
  simulator integrates the controller state together with the plant;
* **sampled** – :meth:`Controller.sample` is called every ``h`` seconds, returns the
  output to hold (zero-order hold) until the next sample and the next internal state.

:meth:`Controller.evaluate` returns the output and the derivative together (one model
evaluation); the other three methods are built on it. The default :meth:`sample` is the
zero-order hold of the continuous design with one explicit-Euler step of the internal
state (``state + h * derivative``); a digital controller overrides it.

Controllers use a *model* of the mechanism (normally the nominal one, without modelling
error, ``Mechanism.nominal()``) through :class:`NominalModel`. :class:`ForceLimited` (what
:meth:`Controller.with_force_limit` returns) clips any controller's forces per actuator.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError, ParameterError
from ..model.mechanism import Mechanism
from . import kernels
from ._validation import ArrayFieldsEq, axis_gain, gain_text, positive_scalar, vector

__all__ = ["Controller", "ControllerOutput", "NominalModel", "Reference", "ForceLimited", "clip_forces", "NO_FORCE_LIMIT"]

#: The controller FMUs' ``force_limit[i]`` (N) of an actuator without a force limit. An FMU
#: parameter cannot hold infinity, so "no limit" is 0: the controller FMUs refuse a negative limit
#: and read 0 back as none (:class:`ForceLimited` with an infinite limit; fmu_src/controller.py,
#: fmu_src/native/model_controller.c through the generated controller_constants.h).
NO_FORCE_LIMIT = 0.0


@dataclasses.dataclass(frozen=True, eq=False)
class Reference(ArrayFieldsEq):
    """Desired motion at one instant.

    Parameters
    ----------
    x_d : array_like, shape (6,)
        Desired pose ``[px, py, pz, alpha, beta, gamma]`` (m, rad).
    x_d_dot : array_like, shape (6,)
        Desired pose rate (m/s, rad/s).
    x_d_ddot : array_like, shape (6,)
        Desired pose acceleration (m/s^2, rad/s^2).
    """

    x_d: np.ndarray
    x_d_dot: np.ndarray
    x_d_ddot: np.ndarray

    def __post_init__(self) -> None:
        for name in ("x_d", "x_d_dot", "x_d_ddot"):
            arr = vector(name, getattr(self, name)).copy()
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @classmethod
    def hold(cls, x_d: ArrayLike) -> Reference:
        """A constant set-point ``x_d`` with zero rate and acceleration."""
        return cls(np.asarray(x_d, dtype=float), np.zeros(6), np.zeros(6))

    def predict(self, h: float) -> Reference:
        """Second-order Taylor prediction of the reference ``h`` seconds ahead (constant
        acceleration): ``x_d + h x_d_dot + h^2/2 x_d_ddot``, ``x_d_dot + h x_d_ddot``."""
        return Reference(
            self.x_d + h * self.x_d_dot + 0.5 * h * h * self.x_d_ddot,
            self.x_d_dot + h * self.x_d_ddot,
            self.x_d_ddot,
        )


@dataclasses.dataclass(frozen=True, eq=False)
class ControllerOutput:
    """What a controller produces at one instant.

    Attributes
    ----------
    tau : numpy.ndarray, shape (6,)
        Actuator forces along the rails (N), after any saturation.
    s : numpy.ndarray, shape (6,)
        Sliding variable (m, rad) of the sliding-mode controllers; for the computed-torque
        baseline an equivalent error measure ``e2 + (Kp/Kd) e1`` (m/s, rad/s).
    dq_hat : numpy.ndarray, shape (6,)
        Estimate of the lumped uncertainty ``dq`` (m/s^2, rad/s^2); zeros when the
        controller has no estimator.
    e1 : numpy.ndarray, shape (6,)
        Pose error ``x - x_d`` (m, rad).
    e2 : numpy.ndarray, shape (6,)
        Rate error ``x_dot - x_d_dot`` (m/s, rad/s).
    components : Mapping[str, numpy.ndarray]
        Named parts of ``tau`` before saturation (N); they sum to :attr:`tau_unsaturated`.
        The ADE-NFTSM controllers use ``"equivalent"`` (tau1), ``"reaching"`` (tau2) and
        ``"estimate"`` (tau3).
    tau_unsaturated : numpy.ndarray, shape (6,)
        Forces before the actuator limit (N); equal to :attr:`tau` without saturation.
    saturated : numpy.ndarray of bool, shape (6,)
        Which actuators are at their force limit.
    """

    tau: np.ndarray
    s: np.ndarray
    dq_hat: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    components: Mapping[str, np.ndarray] = dataclasses.field(default_factory=dict)
    tau_unsaturated: np.ndarray | None = None
    saturated: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.tau_unsaturated is None:
            object.__setattr__(self, "tau_unsaturated", self.tau)
        if self.saturated is None:
            object.__setattr__(self, "saturated", np.zeros(6, dtype=bool))


class NominalModel:
    """The controller's view of the mechanism: the model arguments of the control kernels
    (:mod:`pus6.control.kernels`), which apply ``J^-T`` to ``M0 a + C0 x_dot + G0``.

    Parameters
    ----------
    mechanism : Mechanism
        The model the controller believes in, normally ``Mechanism.nominal()`` (any
        modelling error it carries is part of the model).
    """

    def __init__(self, mechanism: Mechanism) -> None:
        if not isinstance(mechanism, Mechanism):
            raise InputError(f"the controller model must be a pus6.Mechanism, got {type(mechanism).__name__}")
        self.mechanism = mechanism
        self._kernel = mechanism.kernel_data()

    def arguments(self, x: ArrayLike) -> tuple[np.ndarray, np.ndarray, bool, np.ndarray]:
        """The pose ``x`` after the mechanism's pose checks (unreachable or singular poses raise
        its errors) and the model arguments of the control kernels: ``packed``, ``exact`` and
        ``scale`` (:func:`pus6.control.kernels.model_forces`, :meth:`Mechanism.kernel_data`)."""
        kernel = self._kernel
        return self.mechanism._pose(x), kernel.packed, kernel.exact, kernel.scale

    def digital_forces(self, x, x_dot, x_d_ddot, w_eq, w, q) -> tuple[np.ndarray, np.ndarray]:
        """``tau`` and its three parts (N) of the digital ADE-NFTSM
        (:func:`pus6.control.kernels.digital_forces`), after the mechanism's pose checks."""
        x, packed, exact, scale = self.arguments(x)
        args = (np.ascontiguousarray(v, dtype=float) for v in (x_dot, x_d_ddot, w_eq, w, q))
        return kernels.digital_forces(x, *args, packed, exact, scale)


class Controller(ABC):
    """Base class of all controllers (see the module docstring for the contract).

    Parameters
    ----------
    model : Mechanism
        The controller's model of the mechanism (normally the nominal one).

    Attributes
    ----------
    n_states : int
        Length of the internal state vector (0 for static controllers).
    """

    n_states: int = 0
    #: True for a layer that only has a sampled form (the safety supervisor, :mod:`pus6.safety`).
    sampled_only: bool = False

    def __init__(self, model: Mechanism) -> None:
        self.nominal = NominalModel(model)

    @property
    def model(self) -> Mechanism:
        """The controller's mechanism model."""
        return self.nominal.mechanism

    # ------------------------------------------------------------------ contract
    def initial_state(self) -> np.ndarray:
        """Internal state at ``t = 0`` (zeros by default), shape ``(n_states,)``."""
        return np.zeros(self.n_states)

    @abstractmethod
    def evaluate(
        self, t: float, state: np.ndarray, x: np.ndarray, x_dot: np.ndarray, ref: Reference
    ) -> tuple[ControllerOutput, np.ndarray]:
        """Continuous-time law: the output and the internal-state derivative together.

        Parameters
        ----------
        t : float
            Time (s).
        state : numpy.ndarray, shape (n_states,)
            Internal state.
        x, x_dot : numpy.ndarray, shape (6,)
            Measured pose (m, rad) and pose rate (m/s, rad/s).
        ref : Reference
            Desired motion at ``t``.

        Returns
        -------
        output : ControllerOutput
        state_derivative : numpy.ndarray, shape (n_states,)
        """

    def output(self, t: float, state: np.ndarray, x: np.ndarray, x_dot: np.ndarray, ref: Reference) -> ControllerOutput:
        """Algebraic part of the continuous-time law (see :meth:`evaluate`)."""
        return self.evaluate(t, state, x, x_dot, ref)[0]

    def derivative(self, t: float, state: np.ndarray, x: np.ndarray, x_dot: np.ndarray, ref: Reference) -> np.ndarray:
        """Time derivative of the internal state (see :meth:`evaluate`)."""
        return self.evaluate(t, state, x, x_dot, ref)[1]

    def sample(
        self, t: float, state: np.ndarray, x: np.ndarray, x_dot: np.ndarray, ref: Reference, h: float
    ) -> tuple[ControllerOutput, np.ndarray]:
        """Sampled form at period ``h`` (s) with a zero-order hold.

        The default is the plain zero-order hold of the continuous design: the output of
        :meth:`evaluate` at the sample, held for ``h``, and the internal state advanced by
        one explicit-Euler step, ``state + h * derivative``. Digital controllers override
        this.

        Returns
        -------
        output : ControllerOutput
            To be applied (held) on ``[t, t + h)``.
        next_state : numpy.ndarray, shape (n_states,)
            Internal state at ``t + h``.
        """
        h = positive_scalar("h", h)
        out, dstate = self.evaluate(t, state, x, x_dot, ref)
        state = np.ascontiguousarray(state, dtype=float)
        return out, kernels.euler_step(state, np.ascontiguousarray(dstate, dtype=float), h)

    def tracked_reference(self, t: float, state: np.ndarray, ref: Reference) -> Reference:
        """The reference this controller tracks at ``t`` (s) when given ``ref``, for a state that
        records what happened up to ``t``: ``ref`` itself, except for a layer that replaces it
        (the safety supervisor's stopping reference after a trip, :mod:`pus6.safety`)."""
        return ref

    # ------------------------------------------------------------------ helpers
    def with_force_limit(self, limit: ArrayLike) -> Controller:
        """This controller with per-actuator force saturation ``|tau_i| <= limit_i`` (N)."""
        return ForceLimited(self, limit)

    def _gains_repr(self, params: object, names: Sequence[str], *leading: str) -> str:
        """``ClassName(leading, ..., name=value, ...)`` for ``__repr__``: the gains ``names`` of
        ``params``, each one number when all six axes agree, else the list (6 digits)."""
        shown = [*leading, *(f"{name}={gain_text(getattr(params, name), 'g')}" for name in names)]
        return f"{type(self).__name__}({', '.join(shown)})"

    def _check(self, state: np.ndarray, x: ArrayLike, x_dot: ArrayLike, ref: Reference):
        """Validate the common arguments; returns ``(state, x, x_dot)`` as float arrays."""
        state = vector("state", state, self.n_states) if self.n_states else np.zeros(0)
        if not isinstance(ref, Reference):
            raise InputError(f"ref must be a pus6.control.Reference, got {type(ref).__name__}")
        return state, vector("x", x), vector("x_dot", x_dot)


# ---------------------------------------------------------------------- force saturation
def clip_forces(out: ControllerOutput, limit: np.ndarray) -> ControllerOutput:
    """``out`` with ``tau`` clipped to ``[-limit, limit]`` (N) per actuator; keeps the
    unclipped forces in ``tau_unsaturated`` and flags the clipped actuators."""
    raw = out.tau_unsaturated
    tau, clipped = kernels.clip_forces(np.ascontiguousarray(raw, dtype=float), np.ascontiguousarray(limit, dtype=float))
    return dataclasses.replace(out, tau=tau, tau_unsaturated=raw, saturated=clipped > 0.0)


class ForceLimited(Controller):
    """A controller with per-actuator force saturation (:meth:`Controller.with_force_limit`).

    It clips the forces to ``|tau_i| <= limit_i`` (N) in both the continuous and the sampled
    form. The wrapped controller's internal state evolves as without the limit (no
    anti-windup): an adaptive estimate keeps integrating while an actuator is saturated,
    which is the honest behaviour of the published law; the outputs report which actuators
    are saturated.

    Parameters
    ----------
    inner : Controller
        The controller to limit (any controller of this package).
    limit : float or array_like, shape (6,)
        Force limit per actuator (N), > 0.
    """

    def __init__(self, inner: Controller, limit: ArrayLike) -> None:
        if not isinstance(inner, Controller):
            raise ParameterError(f"inner must be a pus6.control.Controller, got {type(inner).__name__}")
        self.inner = inner
        self.limit = axis_gain("limit", limit)
        self.nominal = inner.nominal
        self.n_states = inner.n_states

    def initial_state(self) -> np.ndarray:
        return self.inner.initial_state()

    def evaluate(self, t, state, x, x_dot, ref):
        out, dstate = self.inner.evaluate(t, state, x, x_dot, ref)
        return clip_forces(out, self.limit), dstate

    def sample(self, t, state, x, x_dot, ref, h):
        out, nxt = self.inner.sample(t, state, x, x_dot, ref, h)
        return clip_forces(out, self.limit), nxt

    def __repr__(self) -> str:
        return f"ForceLimited({self.inner!r}, limit={self.limit.tolist()})"
