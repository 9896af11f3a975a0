"""Assistance modes on top of the inner position loop (docs/assistance.md, *Modes*).

The inner loop (the digital ADE-NFTSM by default) always tracks a reference pose ``x_r``; the mode says
where that reference comes from, once per sample of period ``h``:

* ``position`` (default): the normative gait ``x_n`` (the scenario's ``[trajectory]``), on its clock or,
  with ``sync``, at the phase the :class:`~pus6.interaction.phase.PhaseEstimator` reads off the child;
* ``transparent``: an admittance. The reference moves as a light virtual body pushed by the interaction
  force ``f`` the child exerts on the platform (generalised, pose coordinates)::

      M_a xr_ddot + D_a xr_dot = f

* ``assist-as-needed``: the same admittance with a force field of gain ``g`` toward the normative gait::

      M_a xr_ddot + D_a xr_dot = f - g (K_f (x_r - x_n) + D_f (xr_dot - xn_dot))

  and ``g`` learned from the child's error with a forgetting factor, in the manner of Emken, Bobrow and
  Reinkensmeyer (IEEE TNSRE 2007, ``u_(i+1) = f u_i + g e_i`` per movement), here per sample::

      g += h / T (-(1 - forgetting) g + learning e),   0 <= g <= gain_max
      e  = rms over the axes of (y_est - x_n) / error_scale

  with ``T`` the stride time, so that ``forgetting`` and ``learning`` are per stride.

The admittance is integrated by semi-implicit Euler (``xr_dot`` first). ``f`` is either the F/T sensor's
reading (``force_source = "sensor"``) or the inner law's disturbance estimate turned into a force,
``M_0(x) dq_hat`` of the previous sample (``"estimate"``: sensorless, and biased by the model's errors).
The child's pose is estimated as ``y_est = x_meas + K_h^-1 f`` (the harness's deflection).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..control import Reference
from ..errors import ParameterError
from ..inputs.gait_ramp import CUBE, ramp_at
from ..safety.limits import LimitRule
from ..safety.limits import check_rules as check_limit_rules
from .assistance_kernels import MODE_CODES, assistance_law, clock_phase, reference_step, synchronised_normative
from .phase import SYNC_ROWS, PhaseEstimator

__all__ = ["ASSISTANCE_MODES", "ASSISTANCE_RULES", "FMU_RULES", "FORCE_SOURCES", "RUN_RULES", "SYNC_RULES", "Assistance", "NormativeCycle",
           "AssistanceParameters", "check_rules"]

#: Values of ``[assistance] mode``.
ASSISTANCE_MODES = ("position", "transparent", "assist-as-needed")
#: Values of ``[assistance] force_source``.
FORCE_SOURCES = ("sensor", "estimate")
_DEG = math.pi / 180
#: The exponent of ``nu**2`` in the synchronised normative acceleration, passed at run time (libm's ``pow``).
SQUARE = 2.0


@dataclasses.dataclass(frozen=True)
class AssistanceParameters:
    """The mode and its parameters (module docstring); pose-axis vectors are (6,) in (m, rad) units.

    Parameters
    ----------
    mode : {"position", "transparent", "assist-as-needed"}
    admittance_mass : array_like, shape (6,)
        ``M_a`` (kg, kg m^2), > 0.
    admittance_damping : array_like, shape (6,)
        ``D_a`` (N s/m, N m s/rad), >= 0.
    field_stiffness, field_damping : array_like, shape (6,)
        ``K_f`` (N/m, N m/rad) and ``D_f`` (N s/m, N m s/rad) at ``g = 1``, >= 0.
    gain_initial, gain_max : float
        ``g`` at the start and its bound (-), ``0 <= gain_initial <= gain_max``.
    forgetting : float
        Share of ``g`` kept per stride without error (-), in [0, 1].
    learning : float
        Gain added per stride per unit of normalised error (-), >= 0.
    error_scale : array_like, shape (6,)
        Error per axis that counts as one unit (m, rad), > 0, or 0 to leave the axis out.
    force_source : {"sensor", "estimate"}
    sync : bool
        Whether the normative gait follows the child's phase (:mod:`pus6.interaction.phase`).
    sync_bandwidth : float
        The phase estimator's bandwidth (Hz), > 0.
    """

    mode: str = "position"
    admittance_mass: tuple[float, ...] = (0.3, 0.3, 0.3, 0.003, 0.003, 0.003)
    admittance_damping: tuple[float, ...] = (3.0, 3.0, 3.0, 0.03, 0.03, 0.03)
    field_stiffness: tuple[float, ...] = (2000.0, 2000.0, 2000.0, 200.0, 200.0, 200.0)
    field_damping: tuple[float, ...] = (40.0, 40.0, 40.0, 2.0, 2.0, 2.0)
    gain_initial: float = 0.0
    gain_max: float = 1.0
    forgetting: float = 0.9
    learning: float = 0.1
    error_scale: tuple[float, ...] = (0.0, 0.0, 0.0, 3 * _DEG, 3 * _DEG, 3 * _DEG)
    force_source: str = "sensor"
    sync: bool = False
    sync_bandwidth: float = 0.5

    def __post_init__(self) -> None:
        if self.mode not in ASSISTANCE_MODES:
            raise ParameterError(f"assistance mode must be one of {', '.join(ASSISTANCE_MODES)}, got {self.mode!r}")
        if self.force_source not in FORCE_SOURCES:
            raise ParameterError(
                f"assistance force_source must be one of {', '.join(FORCE_SOURCES)}, got {self.force_source!r}")
        checked = check_rules(ASSISTANCE_RULES, {rule.field: getattr(self, rule.field) for rule in ASSISTANCE_RULES})
        for name, value in checked.items():
            object.__setattr__(self, name, tuple(float(v) for v in value) if np.ndim(value) else value)


def check_rules(rules: tuple[LimitRule, ...], values: dict) -> dict:
    """:func:`pus6.safety.limits.check_rules` of the assistance's ``rules``.

    Raises
    ------
    ParameterError
        ``assistance `` and the message of the first rule broken (naming the field, element and value).
    """
    try:
        return check_limit_rules(rules, values)
    except ParameterError as error:
        raise ParameterError(f"assistance {error}") from None


#: The rules of :class:`AssistanceParameters`' numbers, in its order; the native controller FMU checks its
#: ``assistance_<field>`` parameters with them (:data:`FMU_RULES`, pus6.codegen.headers).
ASSISTANCE_RULES: tuple[LimitRule, ...] = (
    LimitRule("admittance_mass", axes=True, lower=0.0, strict=True),
    LimitRule("admittance_damping", axes=True, lower=0.0),
    LimitRule("field_stiffness", axes=True, lower=0.0),
    LimitRule("field_damping", axes=True, lower=0.0),
    LimitRule("gain_initial", axes=False, lower=0.0, at_most="gain_max"),
    LimitRule("gain_max", axes=False, lower=0.0),
    LimitRule("forgetting", axes=False, lower=0.0, upper=1.0),
    LimitRule("learning", axes=False, lower=0.0),
    LimitRule("error_scale", axes=True, lower=0.0),
    LimitRule("sync_bandwidth", axes=False, lower=0.0, strict=True),
)
#: What else the assistance takes (:class:`Assistance`): the stride time (s) and the harness's stiffness ``K_h``.
RUN_RULES: tuple[LimitRule, ...] = (
    LimitRule("stride_time", axes=False, lower=0.0, strict=True),
    LimitRule("harness_stiffness", axes=True, lower=0.0, strict=True),
)
#: With ``sync`` and without the normative gait's object (the controller FMUs): the gait's mean (m, rad), its
#: cycle's Fourier coefficients (real and imaginary parts, :data:`pus6.interaction.phase.SYNC_ROWS` rows of the
#: six axes, row 0 zero), how long its ramp-in lasts (s) and the phase estimator's axis weights.
SYNC_RULES: tuple[LimitRule, ...] = (
    LimitRule("gait_mean", axes=True),
    LimitRule("cycle_real", axes=True, rows=SYNC_ROWS),
    LimitRule("cycle_imag", axes=True, rows=SYNC_ROWS),
    LimitRule("ramp_duration", axes=False, lower=0.0),
    LimitRule("sync_weights", axes=True, lower=0.0),
)
#: The rules of the controller FMUs' ``assistance_<field>`` parameters.
FMU_RULES: tuple[LimitRule, ...] = ASSISTANCE_RULES + RUN_RULES + SYNC_RULES


@dataclasses.dataclass(frozen=True)
class NormativeCycle:
    """What the synchronised assistance reads of the normative gait (as of a
    :class:`~pus6.inputs.gait_measured.MeasuredGaitTrajectory`), given by its numbers (the controller FMUs'
    parameters): ``stride_time`` (s), ``mean`` (6,) (m, rad), ``cycle`` (H + 1, 6) complex Fourier coefficients
    about the mean (row 0 zero; m, rad) and ``ramp_duration`` (s)."""

    stride_time: float
    mean: np.ndarray
    cycle: np.ndarray
    ramp_duration: float


class Assistance:
    """One run's assistance (module docstring): :meth:`normative` then :meth:`reference` once per sample.

    Parameters
    ----------
    parameters : AssistanceParameters
    normative : pus6.inputs.gait_measured.MeasuredGaitTrajectory, NormativeCycle or None
        The normative gait ``x_n`` (its cycle is the phase estimator's template); None without ``sync``
        (then ``stride_time`` is needed).
    harness_stiffness : numpy.ndarray, shape (6,)
        ``K_h`` (N/m, N m/rad), for the child's pose estimate.
    step : float
        Sampling period ``h`` (s).
    x0, x_dot0 : numpy.ndarray, shape (6,)
        The reference's start (m, rad; m/s, rad/s).
    stride_time : float, optional
        The stride time (s); the normative gait's by default.
    sync_weights : numpy.ndarray, shape (6,), optional
        With ``sync``: the phase estimator's axis weights; those of the normative cycle by default
        (:func:`pus6.interaction.phase.template_weights`).

    Raises
    ------
    ParameterError
        For a ``stride_time`` or ``harness_stiffness`` not as :data:`RUN_RULES` demands, or ``sync`` without a
        normative gait.
    """

    def __init__(self, parameters: AssistanceParameters, normative, harness_stiffness: np.ndarray, step: float,
                 x0: np.ndarray, x_dot0: np.ndarray, stride_time: float | None = None,
                 sync_weights: np.ndarray | None = None) -> None:
        self.parameters = p = parameters
        self.normative_gait = normative
        self.step = step
        if normative is None and (p.sync or stride_time is None):
            raise ParameterError("the assistance needs its normative gait with sync, or else its stride_time")
        run = check_rules(RUN_RULES, {"stride_time": normative.stride_time if stride_time is None else stride_time,
                                      "harness_stiffness": harness_stiffness})
        self.stride_time = run["stride_time"]
        weights, self.compliance, self.law = assistance_law(np.asarray(p.error_scale), run["harness_stiffness"],
                                                            p.forgetting, p.learning, self.stride_time, p.gain_max,
                                                            float(step))
        #: ``vectors`` and ``law`` of :func:`pus6.interaction.assistance_kernels.reference_step`.
        self.vectors = np.array([p.admittance_mass, p.admittance_damping, p.field_stiffness, p.field_damping,
                                 weights])
        self.mode_code = MODE_CODES[p.mode]
        self.x_r, self.x_r_dot = np.array(x0, dtype=float), np.array(x_dot0, dtype=float)
        self.gain = float(p.gain_initial)
        self.estimator = (PhaseEstimator(normative.cycle, 1.0 / self.stride_time, p.sync_bandwidth, sync_weights)
                          if p.sync else None)

    def start(self, x0: np.ndarray, x_dot0: np.ndarray) -> None:
        """Start the reference at ``x0`` (m, rad) and ``x_dot0`` (m/s, rad/s)."""
        self.x_r, self.x_r_dot = np.array(x0, dtype=float), np.array(x_dot0, dtype=float)

    @property
    def phase(self) -> tuple[float, float]:
        """The robot's gait phase (cycles) and cadence (cycles/s) at the last :meth:`normative`."""
        return self._phase

    def child_pose(self, x_meas: np.ndarray, force: np.ndarray) -> np.ndarray:
        """``y_est = x_meas + K_h^-1 f`` (m, rad)."""
        return x_meas + self.compliance * force

    def normative(self, t: float, clock: Reference, y_est: np.ndarray) -> Reference:
        """``x_n`` at ``t`` (s): ``clock`` (the normative gait on its clock) or, with ``sync``, the gait at
        the phase estimated from ``y_est`` (the oscillator advances by one sample)."""
        gait = self.normative_gait
        if self.estimator is None:
            self._phase = clock_phase(t, self.stride_time)
            return clock
        est = self.estimator
        self._phase = (est.phase, est.frequency)
        *reference, est.phase, est.frequency = synchronised_normative(
            est.phase, est.frequency, np.asarray(y_est, dtype=float), gait.mean, *ramp_at(t, gait.ramp_duration, CUBE),
            *est.series, est.weights, est.k_phase, est.k_frequency, SQUARE, self.step)
        return Reference(*reference)

    def reference(self, x_n: Reference, y_est: np.ndarray, force: np.ndarray) -> Reference:
        """The inner loop's reference for this sample, from the normative ``x_n``, the child's estimated pose
        ``y_est`` and the interaction force ``force`` (generalised, N, N m)."""
        if self.mode_code == MODE_CODES["position"]:
            return x_n
        # the field's centre: x_n (the transparent mode reads none, and may be given None)
        x_d, x_d_dot = ((x_n.x_d, x_n.x_d_dot) if self.mode_code == MODE_CODES["assist-as-needed"]
                        else (self.x_r, self.x_r_dot))
        self.x_r, self.x_r_dot, acceleration, self.gain = reference_step(
            self.mode_code, self.gain, self.x_r, self.x_r_dot, x_d, x_d_dot, y_est,
            np.asarray(force, dtype=float), self.vectors, self.law,
        )
        return Reference(self.x_r.copy(), self.x_r_dot.copy(), acceleration)
