"""The public façade of the mechanism model: :class:`Mechanism`.

It holds the parameters, the Euler-rate convention and an optional modelling error, checks
every argument (shape, NaN/inf, reachability, singularity) and calls the compiled kernels
of :mod:`pus6.model.kinematics` and :mod:`pus6.model.dynamics`.

Examples
--------
>>> from pus6 import Mechanism
>>> mech = Mechanism.paper()
>>> d = mech.inverse_kinematics([0, 0.42, 0, 0, 0, 0])      # slider positions (m)
>>> tau = mech.inverse_dynamics([0, 0.42, 0, 0, 0, 0], [0] * 6, [0] * 6)   # N
"""

from __future__ import annotations

import dataclasses
import math
import threading
import warnings
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._jit import get_num_threads
from .._native.call import POINTER_SLOTS, call_buffers
from .._native.kernels import KERNELS, kernel_addresses, ready_kernel_addresses
from ..errors import (
    ConvergenceError,
    InputError,
    NearSingularWarning,
    ParameterError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from ..validation import check_batch, check_vector, format_values
from . import conditioning as _cond
from . import dynamics as _dyn
from . import forward_kinematics as _fk
from . import kinematics as _kin
from .parameters import MechanismParameters
from .small_linalg import matvec, matvec_transposed

__all__ = [
    "Mechanism", "ModelError", "ForwardKinematicsResult", "DynamicsTerms", "EulerRates", "Conditioning", "KernelData",
    "HeldBatch",
]

EulerRates = Literal["exact", "paper"]

#: Below this ``|e_i . s|`` a leg is treated as perpendicular to its rail (singular).
TRANSMISSION_TOLERANCE = 1e-6
#: Below this ``|cos(beta)|`` the exact Euler-rate map is treated as singular.
EULER_TOLERANCE = 1e-6


#: The dtype of the arrays that :meth:`Mechanism.integrate_held` passes to its kernel unconverted.
_FLOAT64 = np.dtype(np.float64)
#: ``buffers`` of :func:`pus6.model.dynamics.integrate_held_checked` when numba takes the steps (unused then).
_NUMBA_STEPS = (np.zeros(2 * POINTER_SLOTS, dtype=np.int64), np.empty(0), np.empty(1))
#: Where the generated C RK4 step (of the single and the batch integrator) is among
#: :data:`pus6._native.kernels.KERNELS`.
_RK4_STEP = KERNELS.index("loop_rk4_step")
#: Each thread's ``buffers`` for the single call's generated C steps (a call fills their pointer table).
_THREAD_BUFFERS = threading.local()


#: The generated C RK4 step's address by Euler-rate map (``exact``), once known in this process.
_RK4_STEP_ADDRESSES: dict[bool, int] = {}


def _rk4_step_address(exact: bool) -> int:
    """The address of this process's generated C ``loop_rk4_step`` for the map ``exact`` if its library is
    at hand (:func:`pus6._native.kernels.ready_kernel_addresses`: never built here), else 0 (numba's steps)."""
    address = _RK4_STEP_ADDRESSES.get(exact, 0)
    if not address:
        address = int(ready_kernel_addresses(exact)[_RK4_STEP])
        if address:
            _RK4_STEP_ADDRESSES[exact] = address
    return address


def _step_buffers() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """This thread's :func:`pus6._native.call.call_buffers`, made on its first call."""
    buffers = getattr(_THREAD_BUFFERS, "buffers", None)
    if buffers is None:
        buffers = _THREAD_BUFFERS.buffers = call_buffers()
    return buffers


def _plain_vector(value: object) -> bool:
    """Whether ``value`` is a float64 numpy array of shape (6,) (a view or not)."""
    return type(value) is np.ndarray and value.shape == (6,) and value.dtype == _FLOAT64


def _plain_held(x: object, x_dot: object, tau: object, wrench: object, duration: object, substeps: object) -> bool:
    """Whether the arguments of :meth:`Mechanism.integrate_held` can go to its one compiled call
    unconverted: float64 vectors of shape (6,) (``wrench`` also None), a positive finite float
    ``duration`` and an integer ``substeps`` >= 1. Never raises."""
    return (
        _plain_vector(x) and _plain_vector(x_dot) and _plain_vector(tau)
        and (wrench is None or _plain_vector(wrench))
        and isinstance(duration, float) and math.isfinite(duration) and duration > 0
        and isinstance(substeps, (int, np.integer)) and substeps >= 1
    )


@dataclasses.dataclass(frozen=True)
class ModelError:
    """Relative modelling error of the true plant (Eq. 29): ``M = (1 + eps_M) M0`` etc.

    Parameters
    ----------
    eps_M, eps_C, eps_G : float
        Relative errors of the mass matrix, the velocity-product term and gravity (-).
        Each must be finite and greater than -1.
    """

    eps_M: float = 0.0
    eps_C: float = 0.0
    eps_G: float = 0.0

    def __post_init__(self) -> None:
        for name in ("eps_M", "eps_C", "eps_G"):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value <= -1.0:
                raise ParameterError(f"modelling error {name} must be finite and > -1, got {value}")
            object.__setattr__(self, name, value)

    @property
    def scale(self) -> np.ndarray:
        """``[1 + eps_M, 1 + eps_C, 1 + eps_G]`` as passed to the kernels."""
        return np.array([1.0 + self.eps_M, 1.0 + self.eps_C, 1.0 + self.eps_G])


@dataclasses.dataclass(frozen=True)
class ForwardKinematicsResult:
    """Outcome of :meth:`Mechanism.forward_kinematics` with ``full_output=True``.

    Attributes
    ----------
    x : numpy.ndarray, shape (6,)
        Pose (m, rad).
    iterations : int
        Newton steps taken.
    residual : float
        ``max |IK(x) - d|`` (m).
    converged : bool
        Whether ``residual <= tol``.
    path_steps : int
        Continuation steps in slider space (:mod:`pus6.model.forward_kinematics`); 0 when Newton
        from the guess converged.
    """

    x: np.ndarray
    iterations: int
    residual: float
    converged: bool
    path_steps: int = 0


class Conditioning(NamedTuple):
    """How close a pose is to a singularity (:meth:`Mechanism.conditioning`).

    Attributes
    ----------
    condition : float
        ``kappa``, the condition number of the homogenised twist Jacobian (-),
        :mod:`pus6.model.conditioning`; NaN for an unreachable pose.
    status : int
        :data:`~pus6.model.conditioning.CONDITION_OK`, ``CONDITION_NEAR_SINGULAR`` (beyond the
        warning threshold) or ``CONDITION_SINGULAR`` (beyond the hard limit).
    weakest_leg : int
        1-based number of the leg with the smallest ``|e_i . s|``.
    transmission : float
        That smallest ``|e_i . s|`` (-).
    """

    condition: float
    status: int
    weakest_leg: int
    transmission: float


class DynamicsTerms(NamedTuple):
    """The terms of ``M x_ddot + C x_dot + G = J^T tau + T^T [f; n]`` at one state.

    Attributes
    ----------
    mass : numpy.ndarray, shape (6, 6)
        ``M(x)``.
    coriolis : numpy.ndarray, shape (6,)
        ``C(x, x_dot) x_dot`` (N, N m).
    gravity : numpy.ndarray, shape (6,)
        ``G(x)`` (N, N m).
    jacobian : numpy.ndarray, shape (6, 6)
        ``J(x)``, ``d_dot = J x_dot``.
    twist_map : numpy.ndarray, shape (6, 6)
        ``T(x)``, ``[v_p; omega] = T x_dot``.
    """

    mass: np.ndarray
    coriolis: np.ndarray
    gravity: np.ndarray
    jacobian: np.ndarray
    twist_map: np.ndarray

    @property
    def bias(self) -> np.ndarray:
        """``C x_dot + G`` (N, N m)."""
        return self.coriolis + self.gravity


class HeldBatch(NamedTuple):
    """Outcome of :meth:`Mechanism.integrate_held_batch`: N states at the end of the interval.

    Attributes
    ----------
    x : numpy.ndarray, shape (N, 6)
        Poses (m, rad); NaN rows where ``ok`` is False.
    x_dot : numpy.ndarray, shape (N, 6)
        Rates (m/s, rad/s); NaN rows where ``ok`` is False.
    ok : numpy.ndarray of bool, shape (N,)
        Whether the state was integrated: False where :meth:`Mechanism.integrate_held` would
        raise for that row (its start pose unreachable or singular, an RK4 stage leaving the
        workspace or meeting a singularity, the end pose singular).
    """

    x: np.ndarray
    x_dot: np.ndarray
    ok: np.ndarray


@dataclasses.dataclass(frozen=True)
class KernelData:
    """What the compiled kernels need of a mechanism: :meth:`Mechanism.kernel_data`.

    The kernels of :mod:`pus6.model`, :mod:`pus6.control.kernels`, :mod:`pus6.safety`,
    :mod:`pus6.hardware` and the compiled loop (:mod:`pus6.sim.compiled`) take these arguments.
    The arrays are the mechanism's own, not copies: read them, never write into them.

    Attributes
    ----------
    packed : numpy.ndarray
        Geometry, masses and inertias packed into one vector (m, kg, kg m^2):
        :func:`pus6.model.kinematics.pack_parameters` of :attr:`Mechanism.params`.
    exact : bool
        The Euler-rate map: True for ``euler_rates = "exact"``, False for the paper's map.
    scale : numpy.ndarray, shape (3,)
        ``[1 + eps_M, 1 + eps_C, 1 + eps_G]`` (-), the modelling error (:attr:`ModelError.scale`).
    length : float
        Characteristic length (m) that homogenises the twist Jacobian for the condition number
        (:func:`pus6.model.conditioning.characteristic_length`).
    """

    packed: np.ndarray
    exact: bool
    scale: np.ndarray
    length: float


class Mechanism:
    """Kinematic and dynamic model of the 6-PUS mechanism (SPEC.md §1–4).

    Parameters
    ----------
    params : MechanismParameters, optional
        Geometry and masses; default :meth:`MechanismParameters.paper`.
    euler_rates : {"exact", "paper"}
        ``"exact"``: ``omega = E(alpha, beta) rates`` (default). ``"paper"``: the paper's
        ``omega = rates`` (Eq. 2), exact only for rotation about one axis.
    model_error : ModelError, optional
        Relative error applied to ``M``, ``C x_dot`` and ``G``; the true plant of
        Section 5.2 uses 5 % on each, the controller's nominal model none.
    condition_warning, condition_limit : float
        Thresholds on the condition number ``kappa`` (-) of :mod:`pus6.model.conditioning`: beyond
        the warning :meth:`jacobian`, :meth:`inverse_dynamics` and :meth:`forward_dynamics`
        emit a :class:`~pus6.errors.NearSingularWarning`, beyond the limit they raise
        :class:`~pus6.errors.SingularConfigurationError`. ``inf`` disables a check.
    """

    def __init__(
        self,
        params: MechanismParameters | None = None,
        euler_rates: EulerRates = "exact",
        model_error: ModelError | None = None,
        condition_warning: float = _cond.CONDITION_WARNING,
        condition_limit: float = _cond.CONDITION_LIMIT,
    ) -> None:
        if euler_rates not in ("exact", "paper"):
            raise ParameterError(f"euler_rates must be 'exact' or 'paper', got {euler_rates!r}")
        condition_warning, condition_limit = float(condition_warning), float(condition_limit)
        if not (1.0 <= condition_warning <= condition_limit):
            raise ParameterError(
                f"condition thresholds must satisfy 1 <= condition_warning <= condition_limit, "
                f"got {condition_warning}, {condition_limit}"
            )
        self.condition_warning = condition_warning
        self.condition_limit = condition_limit
        self.params = params if params is not None else MechanismParameters.paper()
        self.euler_rates: EulerRates = euler_rates
        self.model_error = model_error if model_error is not None else ModelError()
        self._kernel = KernelData(
            _kin.pack_parameters(self.params),
            euler_rates == "exact",
            self.model_error.scale,
            _cond.characteristic_length(self.params),
        )
        # The same objects under short names for this class's own kernel calls.
        kernel = self._kernel
        self._packed, self._exact, self._scale, self._length = kernel.packed, kernel.exact, kernel.scale, kernel.length

    @classmethod
    def paper(cls, euler_rates: EulerRates = "exact", model_error: ModelError | None = None) -> Mechanism:
        """The paper's mechanism (Table 1, Section 5.1 masses and inertias)."""
        return cls(MechanismParameters.paper(), euler_rates=euler_rates, model_error=model_error)

    def with_model_error(self, eps_M: float = 0.0, eps_C: float = 0.0, eps_G: float = 0.0) -> Mechanism:
        """A copy of this mechanism whose dynamics carry the given relative modelling error."""
        return Mechanism(
            self.params, self.euler_rates, ModelError(eps_M, eps_C, eps_G), self.condition_warning, self.condition_limit
        )

    def nominal(self) -> Mechanism:
        """A copy without modelling error (the controller's model)."""
        return Mechanism(
            self.params, self.euler_rates, condition_warning=self.condition_warning, condition_limit=self.condition_limit
        )

    def kernel_data(self) -> KernelData:
        """The arguments the compiled kernels take for this mechanism (:class:`KernelData`): the
        packed parameters, the Euler-rate map, the modelling-error scale and the characteristic
        length, as the mechanism's own objects (no copies)."""
        return self._kernel

    def __repr__(self) -> str:
        return f"Mechanism(euler_rates={self.euler_rates!r}, model_error={self.model_error})"

    # ------------------------------------------------------------------ checks
    def _check_pose(self, x: np.ndarray) -> None:
        """Raise for an unreachable or singular pose (called on every public entry).

        One compiled status check on the fast path; the detailed diagnosis runs only on failure.
        """
        status = _kin.state_status(x, self._packed, self._exact, TRANSMISSION_TOLERANCE, EULER_TOLERANCE)
        if status != _kin.STATUS_OK:
            self._raise_for_pose(x)

    def _raise_for_pose(self, x: np.ndarray) -> None:
        radicand, transmission, cos_beta = _kin.configuration_measures(x, self._packed)
        bad = np.flatnonzero(~(radicand >= 0.0))
        if bad.size:
            raise UnreachablePoseError(
                f"pose {format_values(x)} is unreachable: leg(s) {', '.join(str(i + 1) for i in bad)} "
                f"would need a link longer than {self.params.link_length} m",
                pose=x,
                legs=bad + 1,
            )
        weak = np.flatnonzero(np.abs(transmission) < TRANSMISSION_TOLERANCE)
        if weak.size:
            raise SingularConfigurationError(
                f"pose {format_values(x)} is singular: link(s) {', '.join(str(i + 1) for i in weak)} "
                f"perpendicular to the rail (|e.s| = {np.abs(transmission[weak]).tolist()})",
                pose=x,
                reason="leg",
            )
        if self._exact and abs(cos_beta) < EULER_TOLERANCE:
            raise SingularConfigurationError(
                f"pose {format_values(x)} is at the Euler-angle singularity cos(beta) = {cos_beta:.3g}",
                pose=x,
                reason="euler",
            )

    def _pose(self, x: ArrayLike, name: str = "x") -> np.ndarray:
        arr = check_vector(name, x)
        self._check_pose(arr)
        return arr

    def _check_stroke(self, x: np.ndarray, d: np.ndarray) -> None:
        outside = np.flatnonzero((d < self.params.stroke_min) | (d > self.params.stroke_max))
        if outside.size:
            raise UnreachablePoseError(
                f"pose {format_values(x)} needs slider(s) {', '.join(str(i + 1) for i in outside)} at "
                f"{d[outside].round(6).tolist()} m, outside the stroke "
                f"[{self.params.stroke_min}, {self.params.stroke_max}] m",
                pose=x,
                legs=outside + 1,
            )

    def _check_batch(self, name: str, xs: np.ndarray) -> None:
        """Reach and singularity of every row, one compiled pass; the first bad row is diagnosed."""
        status = _kin.state_status_batch(xs, self._packed, self._exact, TRANSMISSION_TOLERANCE, EULER_TOLERANCE)
        bad_rows = np.flatnonzero(status != _kin.STATUS_OK)
        if bad_rows.size:
            row = int(bad_rows[0])
            try:
                self._raise_for_pose(xs[row])
            except UnreachablePoseError as exc:
                raise UnreachablePoseError(f"{name}[{row}]: {exc}", pose=exc.pose, legs=exc.legs) from None
            except SingularConfigurationError as exc:
                raise SingularConfigurationError(f"{name}[{row}]: {exc}", pose=exc.pose, reason=exc.reason) from None

    def _conditioning(self, x: np.ndarray, kappa: float) -> Conditioning:
        transmission = np.abs(_kin.configuration_measures(x, self._packed)[1])
        leg = int(np.argmin(transmission))
        status = _cond.classify_condition(kappa, self.condition_warning, self.condition_limit)
        return Conditioning(float(kappa), int(status), leg + 1, float(transmission[leg]))

    def _judge(self, x: np.ndarray, report: Conditioning, prefix: str = "", stacklevel: int = 4) -> None:
        """Raise beyond the hard limit, warn beyond the warning threshold."""
        if report.status == _cond.CONDITION_OK:
            return
        where = (
            f"{prefix}pose {np.array2string(x, precision=6, separator=', ')} has condition number "
            f"kappa = {report.condition:.4g}"
        )
        leg = f"leg {report.weakest_leg} has the smallest |e.s| = {report.transmission:.3g}"
        if report.status == _cond.CONDITION_SINGULAR:
            raise SingularConfigurationError(
                f"{where}, beyond the limit {self.condition_limit:g} (near-singular; {leg})",
                pose=x,
                reason="condition",
                condition=report.condition,
            )
        warnings.warn(
            f"{where}, beyond the warning threshold {self.condition_warning:g} ({leg}); "
            f"actuator forces may be large",
            NearSingularWarning,
            stacklevel=stacklevel,
        )

    def _check_conditioning(self, x: np.ndarray) -> None:
        kappa = _cond.pose_condition(x, self._packed, self._length)
        if _cond.classify_condition(kappa, self.condition_warning, self.condition_limit) != _cond.CONDITION_OK:
            self._judge(x, self._conditioning(x, kappa))

    def _check_conditioning_batch(self, xs: np.ndarray) -> None:
        """Raise for the first row beyond the hard limit; one warning for the rows beyond the threshold."""
        kappa = _cond.pose_condition_batch(xs, self._packed, self._length)
        beyond = ~(kappa <= self.condition_limit)
        if beyond.any():
            row = int(np.flatnonzero(beyond)[0])
            self._judge(xs[row], self._conditioning(xs[row], kappa[row]), prefix=f"xs[{row}]: ")
        near = kappa > self.condition_warning
        if near.any():
            row = int(np.argmax(kappa))
            self._judge(
                xs[row], self._conditioning(xs[row], kappa[row]), prefix=f"{int(near.sum())} row(s) near-singular, worst xs[{row}]: "
            )

    def _batch_states(self, xs: ArrayLike, check_poses: bool = True, **others: ArrayLike | None) -> list[np.ndarray]:
        """Validate a batch of poses (their reach and singularity too, with ``check_poses``) and
        the arrays that go with it (same shape (N, 6); None stands for zeros)."""
        xs = check_batch("xs", xs)
        if check_poses:
            self._check_batch("xs", xs)
        out = [xs]
        for name, value in others.items():
            arr = np.zeros_like(xs) if value is None else check_batch(name, value)
            if arr.shape != xs.shape:
                raise InputError(f"{name} must have the same shape as xs {xs.shape}, got {arr.shape}")
            out.append(arr)
        return out

    # ------------------------------------------------------------------ kinematics
    def inverse_kinematics(self, x: ArrayLike) -> np.ndarray:
        """Slider positions ``d`` (m), shape (6,), for pose ``x`` (m, rad).

        Raises
        ------
        UnreachablePoseError
            If a leg cannot reach ``x`` or a slider would leave its stroke.
        """
        x = self._pose(x)
        d = _kin.slider_positions(x, self._packed)
        self._check_stroke(x, d)
        return d

    slider_positions = inverse_kinematics

    def leg_directions(self, x: ArrayLike) -> np.ndarray:
        """Unit link directions ``e_i`` (slider to platform), shape (6, 3), world frame."""
        x = self._pose(x)
        return _kin.leg_geometry(x, self._packed)[3]

    def joint_positions(self, x: ArrayLike) -> dict[str, np.ndarray]:
        """World positions (m) of the joints and centres of mass, e.g. for drawing.

        Returns
        -------
        dict
            ``"rotation"`` (3, 3); ``"platform_joints"`` S-joint centres ``P + a_i`` (6, 3);
            ``"sliders"`` U-joint centres ``B_i + d_i s`` (6, 3); ``"link_centres"`` (6, 3).
        """
        x = self._pose(x)
        R, a, d, e, _ = _kin.leg_geometry(x, self._packed)
        sliders = self.params.rail_points + np.outer(d, self.params.rail_axis)
        return {
            "rotation": R,
            "platform_joints": x[:3] + a,
            "sliders": sliders,
            "link_centres": sliders + 0.5 * self.params.link_length * e,
        }

    def jacobian(self, x: ArrayLike) -> np.ndarray:
        """Jacobian ``J`` (6, 6) with ``d_dot = J @ x_dot`` in the chosen Euler-rate map.

        Raises :class:`~pus6.errors.SingularConfigurationError` beyond :attr:`condition_limit`
        and warns beyond :attr:`condition_warning` (:meth:`conditioning`).
        """
        x = self._pose(x)
        self._check_conditioning(x)
        return _kin.jacobian(x, self._packed, self._exact)

    def twist_jacobian(self, x: ArrayLike) -> np.ndarray:
        """``J_inv`` (6, 6) with ``d_dot = J_inv @ [v_p; omega]`` (Eq. 18)."""
        x = self._pose(x)
        return _kin.twist_jacobian(x, self._packed)

    def slider_velocities(self, x: ArrayLike, x_dot: ArrayLike) -> np.ndarray:
        """Slider rates ``d_dot = J(x) x_dot`` (m/s)."""
        return matvec(self.jacobian(x), check_vector("x_dot", x_dot))  # in index order, not the CPU's BLAS kernel

    def slider_accelerations(self, x: ArrayLike, x_dot: ArrayLike, x_ddot: ArrayLike) -> np.ndarray:
        """Slider accelerations ``d_ddot`` (m/s^2) (Eq. 13 with the velocity-product terms)."""
        x = self._pose(x)
        return _kin.slider_accelerations(
            x, check_vector("x_dot", x_dot), check_vector("x_ddot", x_ddot), self._packed, self._exact
        )

    def forward_kinematics(
        self,
        d: ArrayLike,
        guess: ArrayLike | None = None,
        tol: float = 1e-12,
        max_iter: int = 50,
        full_output: bool = False,
    ) -> np.ndarray | ForwardKinematicsResult:
        """Pose from slider positions: Newton's method on the inverse kinematics, globalised by
        continuation in slider space (:mod:`pus6.model.forward_kinematics`).

        Without a guess, the branch of the home pose is followed along the straight slider
        path from ``IK(home)`` to ``d``: the result is the pose in the home pose's assembly mode.
        With a guess, plain Newton from the guess comes first (2-4 steps from a nearby pose,
        e.g. the last one); if it fails, the guess's branch and then the home pose's are followed.

        Parameters
        ----------
        d : array_like, shape (6,)
            Slider positions (m).
        guess : array_like, shape (6,), optional
            Starting pose (m, rad); default the home pose.
        tol : float
            Tolerance on ``max |IK(x) - d|`` (m).
        max_iter : int
            Maximum Newton steps of one solve (from the guess, or at one continuation step).
        full_output : bool
            Return a :class:`ForwardKinematicsResult` instead of the pose.

        Raises
        ------
        ConvergenceError
            If no pose on those branches has the slider positions ``d``; the message gives the
            reason (the path leaves the workspace or meets a singularity) and how far it got.
        """
        d = check_vector("d", d)
        if not (math.isfinite(tol) and tol > 0):
            raise InputError(f"tol must be a positive finite number (m), got {tol}")
        if int(max_iter) < 1:
            raise InputError(f"max_iter must be at least 1, got {max_iter}")
        starts = [np.array(self.params.home_pose, dtype=float)]
        if guess is not None:
            start = self._pose(guess, "guess")
            x, iterations, residual = _kin.forward_kinematics_newton(
                d, start, self._packed, float(tol), int(max_iter)
            )
            if np.isfinite(residual) and residual <= tol:
                return self._fk_result(d, x, int(iterations), 0, full_output)
            starts.insert(0, start)
        failures = []
        for start in starts:
            x, status, reached, steps, iterations = _fk.continuation(d, start, self._packed, float(tol), int(max_iter))
            if status == _fk.FK_OK:
                return self._fk_result(d, x, int(iterations), int(steps), full_output)
            residual = np.max(np.abs(_kin.slider_positions(x, self._packed) - d))
            failures.append(
                f"from {np.array2string(start, precision=6, separator=', ')}: {_fk.FK_REASONS[status]} "
                f"after {100 * reached:.4g} % of the path (residual {residual:.3g} m there)"
            )
        raise ConvergenceError(
            f"forward kinematics did not converge: no pose for d = {np.array2string(d, precision=6, separator=', ')} m "
            f"(tol {tol:g} m) by continuation in slider space {'; '.join(failures)}; are these slider positions "
            f"reachable in this assembly mode?"
        )

    def _fk_result(self, d: np.ndarray, x: np.ndarray, iterations: int, steps: int, full_output: bool):
        self._check_pose(x)
        if not full_output:
            return x
        residual = float(np.max(np.abs(_kin.slider_positions(x, self._packed) - d)))
        return ForwardKinematicsResult(x=x, iterations=iterations, residual=residual, converged=True, path_steps=steps)

    # ------------------------------------------------------------------ singularity and reach
    def condition_number(self, x: ArrayLike) -> float:
        """2-norm condition number of the twist Jacobian ``J_inv`` (-); large near singularities.

        The twist Jacobian mixes m and rad columns; it is evaluated as it stands (SI units).
        """
        return float(np.linalg.cond(self.twist_jacobian(x)))

    def conditioning(self, x: ArrayLike) -> Conditioning:
        """The condition number ``kappa`` of :mod:`pus6.model.conditioning` at ``x``, its status against
        this mechanism's thresholds and the leg with the smallest ``|e_i . s|`` (no warning, no error
        for a near-singular pose)."""
        x = self._pose(x)
        return self._conditioning(x, _cond.pose_condition(x, self._packed, self._length))

    def check_conditioning(self, x: ArrayLike) -> Conditioning:
        """:meth:`conditioning`, raising :class:`~pus6.errors.SingularConfigurationError` beyond
        :attr:`condition_limit` and warning (:class:`~pus6.errors.NearSingularWarning`) beyond
        :attr:`condition_warning`."""
        x = self._pose(x)
        report = self._conditioning(x, _cond.pose_condition(x, self._packed, self._length))
        self._judge(x, report, stacklevel=3)
        return report

    def conditioning_batch(self, xs: ArrayLike) -> np.ndarray:
        """``kappa`` (-) of every row of ``xs`` (N, 6); NaN for an unreachable pose, no checks."""
        return _cond.pose_condition_batch(check_batch("xs", xs), self._packed, self._length)

    def transmission(self, x: ArrayLike) -> np.ndarray:
        """``e_i . s`` per leg (-): 1 when a link is parallel to its rail, 0 at the leg singularity."""
        x = self._pose(x)
        return _kin.configuration_measures(x, self._packed)[1]

    def reach_margin(self, x: ArrayLike) -> np.ndarray:
        """Per leg, ``l - |r_perp|`` (m): how far the S joint may still move away from the rail
        axis before the link cannot reach it. Negative values mean unreachable (no error raised)."""
        x = check_vector("x", x)
        radicand = _kin.configuration_measures(x, self._packed)[0]
        length = self.params.link_length
        return length - np.sqrt(np.maximum(length**2 - radicand, 0.0))

    # ------------------------------------------------------------------ dynamics
    def _terms(self, x: ArrayLike, x_dot: ArrayLike):
        x = self._pose(x)
        return _dyn.dynamics_terms(x, check_vector("x_dot", x_dot), self._packed, self._exact)

    def dynamics_terms(self, x: ArrayLike, x_dot: ArrayLike) -> DynamicsTerms:
        """All terms of Eq. 28 at one state from one kernel call (model error included).

        Cheaper than calling :meth:`mass_matrix`, :meth:`bias` and :meth:`jacobian` one by one;
        controllers and simulators use it.
        """
        M, c, g, J, T, _ = self._terms(x, x_dot)
        scale = self._scale
        return DynamicsTerms(mass=scale[0] * M, coriolis=scale[1] * c, gravity=scale[2] * g, jacobian=J, twist_map=T)

    def mass_matrix(self, x: ArrayLike) -> np.ndarray:
        """Mass matrix ``M(x)`` (6, 6), symmetric positive definite, model error included."""
        return self._scale[0] * self._terms(x, np.zeros(6))[0]

    def coriolis(self, x: ArrayLike, x_dot: ArrayLike) -> np.ndarray:
        """Velocity-product term ``C(x, x_dot) x_dot`` (N, N m), model error included."""
        return self._scale[1] * self._terms(x, x_dot)[1]

    def gravity(self, x: ArrayLike) -> np.ndarray:
        """Gravity term ``G(x)`` (N, N m), model error included."""
        return self._scale[2] * self._terms(x, np.zeros(6))[2]

    def bias(self, x: ArrayLike, x_dot: ArrayLike) -> np.ndarray:
        """``C(x, x_dot) x_dot + G(x)`` (N, N m), model error included."""
        _, c, g, _, _, _ = self._terms(x, x_dot)
        return self._scale[1] * c + self._scale[2] * g

    def external_force(self, x: ArrayLike, wrench: ArrayLike | None) -> np.ndarray:
        """Generalised force ``F_ext = T(x)^T [f; n]`` of a wrench at P (world frame)."""
        x = self._pose(x)
        w = np.zeros(6) if wrench is None else check_vector("wrench", wrench)
        return matvec_transposed(_kin.twist_map(x, self._exact), w)  # in index order, not the CPU's BLAS kernel

    def inverse_dynamics(
        self, x: ArrayLike, x_dot: ArrayLike, x_ddot: ArrayLike, wrench: ArrayLike | None = None
    ) -> np.ndarray:
        """Actuator forces ``tau`` (N), shape (6,), that produce ``x_ddot`` at state ``(x, x_dot)``.

        Parameters
        ----------
        x, x_dot, x_ddot : array_like, shape (6,)
            Pose (m, rad), rate (m/s, rad/s), acceleration (m/s^2, rad/s^2).
        wrench : array_like, shape (6,), optional
            External force (N) and moment (N m) acting at P, world frame.

        Raises
        ------
        SingularConfigurationError
            Beyond :attr:`condition_limit` (a :class:`~pus6.errors.NearSingularWarning` beyond
            :attr:`condition_warning`), see :meth:`conditioning`.
        """
        x = self._pose(x)
        self._check_conditioning(x)
        w = np.zeros(6) if wrench is None else check_vector("wrench", wrench)
        return _dyn.inverse_dynamics(
            x, check_vector("x_dot", x_dot), check_vector("x_ddot", x_ddot), w, self._packed, self._exact, self._scale
        )

    def forward_dynamics(
        self, x: ArrayLike, x_dot: ArrayLike, tau: ArrayLike, wrench: ArrayLike | None = None
    ) -> np.ndarray:
        """Pose acceleration ``x_ddot`` (m/s^2, rad/s^2) under actuator forces ``tau`` (N).

        Parameters
        ----------
        x, x_dot : array_like, shape (6,)
            Pose (m, rad) and rate (m/s, rad/s).
        tau : array_like, shape (6,)
            Actuator forces along the rails (N).
        wrench : array_like, shape (6,), optional
            External force (N) and moment (N m) acting at P, world frame.

        Raises
        ------
        SingularConfigurationError
            Beyond :attr:`condition_limit` (a :class:`~pus6.errors.NearSingularWarning` beyond
            :attr:`condition_warning`), see :meth:`conditioning`.
        """
        x = self._pose(x)
        self._check_conditioning(x)
        w = np.zeros(6) if wrench is None else check_vector("wrench", wrench)
        return _dyn.forward_dynamics(
            x, check_vector("x_dot", x_dot), check_vector("tau", tau), w, self._packed, self._exact, self._scale
        )

    def integrate_held(
        self,
        x: ArrayLike,
        x_dot: ArrayLike,
        tau: ArrayLike,
        wrench: ArrayLike | None,
        duration: float,
        substeps: int,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance the state by ``duration`` (s) under held forces and wrench (RK4, compiled).

        This is the plant between two samples of a zero-order hold.

        Parameters
        ----------
        x, x_dot : array_like, shape (6,)
            State at the start (m, rad; m/s, rad/s).
        tau : array_like, shape (6,)
            Actuator forces held over the interval (N).
        wrench : array_like, shape (6,), optional
            External wrench held over the interval (N, N m).
        duration : float
            Interval length (s).
        substeps : int
            Number of RK4 steps.

        Raises
        ------
        UnreachablePoseError, SingularConfigurationError
            If an RK4 stage leaves the workspace or meets a singularity (the message gives that pose).

        Notes
        -----
        Arguments that are float arrays of shape (6,) with a float duration and an integer
        ``substeps`` take one compiled call that checks and integrates
        (:func:`pus6.model.dynamics.integrate_held_checked`); when that call reports a problem,
        or for other arguments, every check runs again one by one and words the error. Its RK4
        steps run as the generated C of the batch integrator (the same bits, about twice as fast)
        once that library is at hand in this process (built by the compiled loop or the batch
        integrator, or cached from an earlier process of this pus6 version); this call never
        builds it, so until then numba takes the steps.
        """
        if _plain_held(x, x_dot, tau, wrench, duration, substeps):
            address = _rk4_step_address(self._exact)
            x_end, x_dot_end, ok = _dyn.integrate_held_checked(
                x, x_dot, tau, np.zeros(6) if wrench is None else wrench, self._packed, self._exact, self._scale,
                float(duration), int(substeps), TRANSMISSION_TOLERANCE, EULER_TOLERANCE, address,
                _step_buffers() if address else _NUMBA_STEPS,
            )
            if ok:
                return x_end, x_dot_end
        x = self._pose(x)
        w = np.zeros(6) if wrench is None else check_vector("wrench", wrench)
        if not (math.isfinite(duration) and duration > 0 and int(substeps) >= 1):
            raise InputError(f"duration must be > 0 and substeps >= 1, got {duration}, {substeps}")
        x_end, x_dot_end, failed = _dyn.integrate_held(
            x, check_vector("x_dot", x_dot), check_vector("tau", tau), w, self._packed, self._exact, self._scale,
            float(duration), int(substeps),
        )
        if failed or _kin.state_status(x_end, self._packed, self._exact, TRANSMISSION_TOLERANCE, EULER_TOLERANCE):
            self._raise_for_pose(x_end)
            raise SingularConfigurationError(
                f"the dynamics failed at pose {format_values(x_end)} (mass matrix or Jacobian singular)",
                pose=x_end, reason="mass",
            )
        return x_end, x_dot_end

    def lumped_uncertainty(
        self, model: Mechanism, x: ArrayLike, x_dot: ArrayLike, x_ddot: ArrayLike, wrench: ArrayLike | None = None
    ) -> np.ndarray:
        """True lumped uncertainty ``dq = M0^-1 (F_ext - dM x_ddot - dC x_dot - dG)`` (Eq. 31) of this
        mechanism (the plant) against a controller's ``model`` (m/s^2, rad/s^2).

        ``x_ddot`` is the plant's true acceleration; both must use the same Euler-rate map.
        """
        if model.euler_rates != self.euler_rates:
            raise InputError(f"plant and model use different Euler-rate maps: {self.euler_rates}, {model.euler_rates}")
        x = self._pose(x)
        w = np.zeros(6) if wrench is None else check_vector("wrench", wrench)
        return _dyn.lumped_uncertainty(
            x, check_vector("x_dot", x_dot), check_vector("x_ddot", x_ddot), w, self._packed, self._scale, model._packed,
            model._scale, self._exact,
        )

    def kinetic_energy(self, x: ArrayLike, x_dot: ArrayLike) -> float:
        """Kinetic energy ``0.5 x_dot^T M x_dot`` (J) of the nominal model."""
        x = self._pose(x)
        return float(_dyn.kinetic_energy(x, check_vector("x_dot", x_dot), self._packed, self._exact))

    def potential_energy(self, x: ArrayLike) -> float:
        """Gravitational potential energy of all bodies (J), zero reference at the origin."""
        x = self._pose(x)
        return float(_dyn.potential_energy(x, self._packed))

    # ------------------------------------------------------------------ batches
    def inverse_kinematics_batch(self, xs: ArrayLike) -> np.ndarray:
        """Slider positions for poses ``xs`` (N, 6); returns (N, 6) (m). Checks reach, singularity
        and stroke of every row."""
        (xs,) = self._batch_states(xs)
        d = _kin.slider_positions_batch(xs, self._packed)
        outside = np.flatnonzero(((d < self.params.stroke_min) | (d > self.params.stroke_max)).any(axis=1))
        if outside.size:
            row = int(outside[0])
            try:
                self._check_stroke(xs[row], d[row])
            except UnreachablePoseError as exc:
                raise UnreachablePoseError(f"xs[{row}]: {exc}", pose=exc.pose, legs=exc.legs) from None
        return d

    def jacobian_batch(self, xs: ArrayLike) -> np.ndarray:
        """Jacobians for poses ``xs`` (N, 6); returns (N, 6, 6); conditioning checked as in :meth:`jacobian`."""
        (xs,) = self._batch_states(xs)
        self._check_conditioning_batch(xs)
        return _kin.jacobian_batch(xs, self._packed, self._exact)

    def mass_matrix_batch(self, xs: ArrayLike) -> np.ndarray:
        """Mass matrices for poses ``xs`` (N, 6); returns (N, 6, 6), model error included."""
        (xs,) = self._batch_states(xs)
        return self._scale[0] * _dyn.mass_matrix_batch(xs, self._packed, self._exact)

    def inverse_dynamics_batch(
        self, xs: ArrayLike, x_dots: ArrayLike, x_ddots: ArrayLike, wrenches: ArrayLike | None = None
    ) -> np.ndarray:
        """:meth:`inverse_dynamics` for N states; every argument of shape (N, 6); returns (N, 6)."""
        xs, x_dots, x_ddots, wrenches = self._batch_states(xs, x_dots=x_dots, x_ddots=x_ddots, wrenches=wrenches)
        self._check_conditioning_batch(xs)
        return _dyn.inverse_dynamics_batch(xs, x_dots, x_ddots, wrenches, self._packed, self._exact, self._scale)

    def forward_dynamics_batch(
        self, xs: ArrayLike, x_dots: ArrayLike, taus: ArrayLike, wrenches: ArrayLike | None = None
    ) -> np.ndarray:
        """:meth:`forward_dynamics` for N states; every argument of shape (N, 6); returns (N, 6)."""
        xs, x_dots, taus, wrenches = self._batch_states(xs, x_dots=x_dots, taus=taus, wrenches=wrenches)
        self._check_conditioning_batch(xs)
        return _dyn.forward_dynamics_batch(xs, x_dots, taus, wrenches, self._packed, self._exact, self._scale)

    def integrate_held_batch(
        self,
        xs: ArrayLike,
        x_dots: ArrayLike,
        taus: ArrayLike,
        wrenches: ArrayLike | None,
        duration: float,
        substeps: int,
    ) -> HeldBatch:
        """:meth:`integrate_held` for N states at once (compiled, in parallel over the states), for
        Monte Carlo and model-predictive control.

        Row ``n`` of the result is bit for bit ``integrate_held(xs[n], x_dots[n], taus[n],
        wrenches[n], duration, substeps)``. A row that the single call would refuse or raise for
        does not stop the batch: its ``ok`` is False and its rows of ``x`` and ``x_dot`` are NaN
        (a start pose out of reach or singular, an RK4 stage that leaves the workspace or meets a
        singularity, a singular end pose); the other rows are unaffected. Pass only the rows
        still ``ok`` to a further call: NaN in an argument is an error.

        Parameters
        ----------
        xs, x_dots : array_like, shape (N, 6)
            States at the start (m, rad; m/s, rad/s).
        taus : array_like, shape (N, 6)
            Actuator forces held over the interval (N), one row per state.
        wrenches : array_like, shape (N, 6) or (6,), optional
            External wrench held over the interval (N, N m): one per state, one for all, or none.
        duration : float
            Interval length (s).
        substeps : int
            Number of RK4 steps, 1 to :data:`pus6.model.dynamics.MAX_SUBSTEPS`.

        Returns
        -------
        HeldBatch
            ``x``, ``x_dot`` (N, 6) at the end and ``ok`` (N,).

        Raises
        ------
        InputError
            An array of the wrong shape or with NaN or inf (the message names it and the rows), a
            duration that is not a positive finite number, or substeps not an integer in range.

        Notes
        -----
        The RK4 steps run as the C generated from :func:`pus6.model.dynamics.rk4_step`
        (:mod:`pus6._native.kernels`: the same operations, so the same bits), written and compiled
        with the system's C compiler on the first call of a pus6 version (about a minute, then
        cached) and loaded; where that cannot be had, numba's steps (slower).
        """
        if wrenches is not None and np.ndim(wrenches) == 1:
            wrenches = np.tile(check_vector("wrenches", wrenches), (np.shape(xs)[0] if np.ndim(xs) == 2 else 1, 1))
        xs, x_dots, taus, wrenches = self._batch_states(
            xs, check_poses=False, x_dots=x_dots, taus=taus, wrenches=wrenches
        )
        real = isinstance(duration, (int, float, np.integer, np.floating)) and not isinstance(duration, bool)
        if not (real and math.isfinite(duration) and duration > 0):
            raise InputError(f"duration must be a positive finite number of seconds, got {duration!r}")
        if (
            isinstance(substeps, (bool, np.bool_))
            or not isinstance(substeps, (int, np.integer))
            or not 1 <= substeps <= _dyn.MAX_SUBSTEPS
        ):
            raise InputError(f"substeps must be an integer from 1 to {_dyn.MAX_SUBSTEPS}, got {substeps!r}")
        return HeldBatch(*_dyn.integrate_held_batch(
            xs, x_dots, taus, wrenches, self._packed, self._exact, self._scale, float(duration), int(substeps),
            TRANSMISSION_TOLERANCE, EULER_TOLERANCE, int(kernel_addresses(self._exact)[_RK4_STEP]), get_num_threads(),
        ))
