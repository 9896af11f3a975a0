"""The limits of the safety supervisor and their defaults (docs/safety.md).

:class:`SupervisorLimits` holds every bound the supervisor checks and the deceleration and
jerk of its stop; :meth:`SupervisorLimits.for_mechanism` fills the mechanism-dependent defaults
(the slider stroke and the conditioning warning threshold of the mechanism) and
:func:`tracking_limits` the tracking-error limits of a clinical tolerance (a scenario's
``[clinical]``, :meth:`pus6.scenario.Scenario.supervisor_limits`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from ..model.mechanism import Mechanism

__all__ = [
    "SupervisorLimits",
    "LimitRule",
    "LIMIT_RULES",
    "check_rules",
    "DEFAULT_POSE_MARGIN",
    "DEFAULT_RATE_MAX",
    "DEFAULT_FORCE_MAX",
    "DEFAULT_DECELERATION",
    "DEFAULT_STROKE_MARGIN",
    "DEFAULT_JERK_MAX",
    "TRACKING_FACTOR",
    "TRACKING_RATE_TIME",
    "DEFAULT_TRACKING_MAX",
    "DEFAULT_TRACKING_RATE_MAX",
    "DEFAULT_SATURATION_TIME",
    "DEFAULT_JUMP_ALLOWANCE",
    "DEFAULT_ESTIMATOR_MAX",
    "DEFAULT_ESTIMATOR_TIME",
    "tracking_limits",
]

#: Allowance kept inside the workspace box for the tracking error while braking: 1 mm, 0.2 deg.
DEFAULT_POSE_MARGIN = (1e-3, 1e-3, 1e-3, math.radians(0.2), math.radians(0.2), math.radians(0.2))
#: Pose-rate limits: 0.5 m/s and 2 rad/s (115 deg/s), about three times the fastest built-in gait scenario (docs/safety.md).
DEFAULT_RATE_MAX = (0.5, 0.5, 0.5, 2.0, 2.0, 2.0)
#: Actuator force limit (N) of runs without drives: the rating of a compact linear actuator
#: (docs/conventions.md); a scenario with ``[actuation]`` takes its drives' ``force_limit``.
DEFAULT_FORCE_MAX = 1000.0
#: Deceleration limits of the stop: 5 m/s^2 and 10 rad/s^2, no more than the accelerations a
#: child's own gait asks (docs/safety.md).
DEFAULT_DECELERATION = (5.0, 5.0, 5.0, 10.0, 10.0, 10.0)
#: Jerk limits of the stop: 50 m/s^3 and 500 rad/s^3, the order of the jerk of a child's own
#: gait (the built-in gait scenarios' desired motion, docs/safety.md).
DEFAULT_JERK_MAX = (50.0, 50.0, 50.0, 500.0, 500.0, 500.0)
#: The tracking-error limit is this many times the clinical tolerance: beyond the tolerance a
#: run is out of tolerance (a verdict, :mod:`pus6.results.verdict`); three times it is an
#: excursion the platform must not continue (a trip).
TRACKING_FACTOR = 3.0
#: The rate-error limit is the pose-error limit over this time (s): a rate error that would
#: build up the whole pose-error limit within 10 ms.
TRACKING_RATE_TIME = 0.01
#: Tracking-error limits without a scenario: TRACKING_FACTOR times the default clinical tolerance
#: (1 mm, 0.2 deg per axis, pus6.scenario.tolerance): 3 mm, 0.6 deg.
DEFAULT_TRACKING_MAX = tuple(TRACKING_FACTOR * m for m in DEFAULT_POSE_MARGIN)
#: Rate-error limits without a scenario: DEFAULT_TRACKING_MAX / TRACKING_RATE_TIME (0.3 m/s, 60 deg/s).
DEFAULT_TRACKING_RATE_MAX = tuple(m / TRACKING_RATE_TIME for m in DEFAULT_TRACKING_MAX)
#: Longest run of saturated force demands (s): 50 ms, a twentieth of a child's stride.
DEFAULT_SATURATION_TIME = 0.05
#: What a measured pose may move between samples beyond ``h rate_max`` (m, rad): the pose margin
#: (1 mm, 0.2 deg), far above encoder quantisation and noise (micrometres) and far below a lost count.
DEFAULT_JUMP_ALLOWANCE = DEFAULT_POSE_MARGIN
#: Largest difference between the measured rate and the finite difference of the measured pose
#: (m/s, rad/s) and how long it may last (s): the filter lag of gait (~0.02 rad/s) and 1 um
#: encoders stay far below, 10 um of encoder noise reaches it now and then for one sample; an
#: estimate that disagrees by this much for more than 5 ms (a delay line filling at the start lasts
#: its delay, up to 3 samples) is implausible.
DEFAULT_ESTIMATOR_MAX = (0.1, 0.1, 0.1, 0.5, 0.5, 0.5)
DEFAULT_ESTIMATOR_TIME = 0.005
#: Allowance kept inside the slider stroke (m).
DEFAULT_STROKE_MARGIN = 1e-3
#: The workspace bound (m, rad) that stands for "no bound" in the controller FMUs' ``supervisor_pose_min``
#: / ``supervisor_pose_max`` parameters (an FMU variable cannot start at inf).
UNBOUNDED_POSE = 1e6


@dataclasses.dataclass(frozen=True)
class LimitRule:
    """The check of one field of :class:`SupervisorLimits` (or of another parameter set's, such as
    :data:`pus6.interaction.assistance.ASSISTANCE_RULES`): every element a number (not NaN),
    ``>= lower`` (``> lower`` when ``strict``), ``<= upper``, finite when ``finite``, and with ``at_most``
    no greater than that field's value (:meth:`check_at_most`).

    Parameters
    ----------
    field : str
        The field's name.
    axes : bool
        A 6-vector (one value per axis ``px .. gamma``; a single number is broadcast) or a scalar.
    lower : float
        The bound (in the field's unit); ``-inf`` for none.
    strict : bool
        The bound itself is refused.
    finite : bool
        Infinite values are refused.
    optional : bool
        None is allowed (and kept).
    upper : float
        The upper bound, itself allowed; ``inf`` for none.
    at_most : str or None
        Another field of the same set whose value (a scalar's) bounds this one from above.
    rows : int
        With ``axes``: a (rows, 6) array (named ``[j, i]`` in messages) instead of a 6-vector.
    """

    field: str
    axes: bool
    lower: float = -math.inf
    strict: bool = False
    finite: bool = True
    optional: bool = False
    upper: float = math.inf
    at_most: str | None = None
    rows: int = 1

    @property
    def need(self) -> str:
        """What the error message says the value must be, e.g. ``"a finite number >= 0"``
        (a scalar's message names its bound even when it is ``-inf``)."""
        if self.upper < math.inf:
            return f"a number in {'(' if self.strict else '['}{self.lower:g}, {self.upper:g}]"
        if self.strict and self.lower == 0.0 and self.finite:
            return "a positive finite number"
        shown = not (self.axes and self.lower == -math.inf)
        bound = f" {'>' if self.strict else '>='} {self.lower:g}" if shown else ""
        return f"a {'finite ' if self.finite else ''}number{bound}"

    def refuses(self, value: float) -> bool:
        """Whether one element ``value`` breaks the rule."""
        within = (value > self.lower if self.strict else value >= self.lower) and value <= self.upper
        return math.isnan(value) or (self.finite and not math.isfinite(value)) or not within

    def check_at_most(self, value: float, bound: float) -> None:
        """Refuse a scalar ``value`` greater than ``bound``, the value of the field ``at_most``.

        Raises
        ------
        ParameterError
            Naming both fields and their values.
        """
        if value > bound:
            raise ParameterError(f"{self.field} must be <= {self.at_most}, got {value} > {bound}")

    def checked(self, value: ArrayLike) -> np.ndarray | float:
        """``value`` as a read-only (6,) float array (``axes``) or a float, checked.

        Raises
        ------
        ParameterError
            Naming the field, the element and the bad value.
        """
        if not self.axes:
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise ParameterError(f"{self.field} must be a number, got {value!r}") from None
            if self.refuses(v):
                raise ParameterError(f"{self.field} must be {self.need}, got {v}")
            return v
        shape = (6,) if self.rows == 1 else (self.rows, 6)
        try:
            arr = np.broadcast_to(np.asarray(value, dtype=float), shape).copy()
        except (TypeError, ValueError):
            raise ParameterError(f"{self.field} must be a number or {' x '.join(map(str, shape))} numbers, "
                                 f"got {value!r}") from None
        for index, v in np.ndenumerate(arr):
            if self.refuses(v):
                raise ParameterError(f"{self.field}[{','.join(str(i + 1) for i in index)}] must be {self.need}, got {v}")
        arr.setflags(write=False)
        return arr


def check_rules(rules: tuple[LimitRule, ...], values: Mapping[str, object]) -> dict[str, object]:
    """``values`` (by field) checked by ``rules``, in their order: each as :meth:`LimitRule.checked` gives it (an
    optional field's None kept), then each ``at_most`` relation.

    Raises
    ------
    ParameterError
        The message of the first rule broken (naming the field, element and value).
    """
    checked = {}
    for rule in rules:
        value = values[rule.field]
        checked[rule.field] = value if rule.optional and value is None else rule.checked(value)
    for rule in rules:
        if rule.at_most is not None:
            rule.check_at_most(checked[rule.field], checked[rule.at_most])
    return checked


#: The rules of the fields of :class:`SupervisorLimits`, in their order;
#: the native controller FMU checks its ``supervisor_<field>`` parameters with them (pus6.codegen.headers).
LIMIT_RULES: tuple[LimitRule, ...] = (
    LimitRule("pose_min", axes=True, finite=False),
    LimitRule("pose_max", axes=True, finite=False),
    LimitRule("pose_margin", axes=True, lower=0.0),
    LimitRule("rate_max", axes=True, lower=0.0, strict=True),
    LimitRule("force_max", axes=True, lower=0.0, strict=True),
    LimitRule("deceleration", axes=True, lower=0.0, strict=True),
    LimitRule("jerk_max", axes=True, lower=0.0, strict=True),
    LimitRule("tracking_max", axes=True, lower=0.0, strict=True),
    LimitRule("tracking_rate_max", axes=True, lower=0.0, strict=True),
    LimitRule("saturation_force", axes=True, lower=0.0, strict=True),
    LimitRule("saturation_time_max", axes=False, lower=0.0),
    LimitRule("jump_allowance", axes=True, lower=0.0),
    LimitRule("estimator_max", axes=True, lower=0.0, strict=True),
    LimitRule("estimator_time_max", axes=False, lower=0.0),
    LimitRule("stroke_min", axes=False, finite=False),
    LimitRule("stroke_max", axes=False, finite=False),
    LimitRule("stroke_margin", axes=False, lower=0.0),
    LimitRule("condition_max", axes=False, lower=1.0),
    LimitRule("estop_time", axes=False, lower=0.0, optional=True),
)


@dataclasses.dataclass(frozen=True, eq=False)
class SupervisorLimits:
    """What the safety supervisor checks, and how it stops (units SI; axes ``px .. gamma``).

    Parameters
    ----------
    pose_min, pose_max : float or array_like, shape (6,)
        Workspace box of the pose (m, rad); ``-inf`` / ``inf`` for no bound (default).
    pose_margin : float or array_like, shape (6,)
        Allowance (m, rad) kept inside the box: the supervisor trips when a checked pose comes
        closer than this to a face, so the tracking error while braking stays inside.
    rate_max : float or array_like, shape (6,)
        Largest pose rate ``|x_dot_i|`` (m/s, rad/s).
    force_max : float or array_like, shape (6,)
        Largest actuator force demand ``|tau_i|`` (N); a scenario with drives takes their rating.
    stroke_min, stroke_max : float
        Slider stroke (m); infinite for none. :meth:`for_mechanism` takes the mechanism's.
    stroke_margin : float
        Allowance kept inside the stroke (m).
    condition_max : float
        Largest homogenised condition number ``kappa`` (-) (:mod:`pus6.model.conditioning`).
    deceleration : float or array_like, shape (6,)
        Deceleration limits of the stop (m/s^2, rad/s^2), > 0.
    jerk_max : float or array_like, shape (6,)
        Jerk limits of the stop (m/s^3, rad/s^3), > 0.
    tracking_max, tracking_rate_max : float or array_like, shape (6,)
        Largest tracking error ``|x_d - x|`` (m, rad) and ``|x_d_dot - x_dot|`` (m/s, rad/s)
        of the measured state against the reference the controller tracks.
    saturation_force : float or array_like, shape (6,)
        Force (N) beyond which a demand saturates the drives (their force limit).
    saturation_time_max : float
        Longest run of saturated demands (s) before a trip.
    jump_allowance : float or array_like, shape (6,)
        Encoder plausibility: a measured pose may move by ``h rate_max`` plus this (m, rad)
        between samples.
    estimator_max : float or array_like, shape (6,)
        Estimator plausibility: largest difference (m/s, rad/s) of the measured rate from the
        finite difference of the measured pose ...
    estimator_time_max : float
        ... for longer than this (s) in a row.
    estop_time : float or None
        Time (s) at which the e-stop is pressed; None: never (an e-stop callable may be given
        to :class:`~pus6.safety.Supervised` instead).

    Raises
    ------
    ParameterError
        Naming the limit and the bad value (also for ``pose_min > pose_max - 2 margin`` on an
        axis: an empty box).
    """

    pose_min: np.ndarray = dataclasses.field(default_factory=lambda: np.full(6, -np.inf))
    pose_max: np.ndarray = dataclasses.field(default_factory=lambda: np.full(6, np.inf))
    pose_margin: np.ndarray = DEFAULT_POSE_MARGIN
    rate_max: np.ndarray = DEFAULT_RATE_MAX
    force_max: np.ndarray = DEFAULT_FORCE_MAX
    stroke_min: float = -math.inf
    stroke_max: float = math.inf
    stroke_margin: float = DEFAULT_STROKE_MARGIN
    condition_max: float = 100.0
    deceleration: np.ndarray = DEFAULT_DECELERATION
    jerk_max: np.ndarray = DEFAULT_JERK_MAX
    tracking_max: np.ndarray = DEFAULT_TRACKING_MAX
    tracking_rate_max: np.ndarray = DEFAULT_TRACKING_RATE_MAX
    saturation_force: np.ndarray = DEFAULT_FORCE_MAX
    saturation_time_max: float = DEFAULT_SATURATION_TIME
    jump_allowance: np.ndarray = DEFAULT_JUMP_ALLOWANCE
    estimator_max: np.ndarray = DEFAULT_ESTIMATOR_MAX
    estimator_time_max: float = DEFAULT_ESTIMATOR_TIME
    estop_time: float | None = None

    def __post_init__(self) -> None:
        for field, value in check_rules(LIMIT_RULES, {r.field: getattr(self, r.field) for r in LIMIT_RULES}).items():
            object.__setattr__(self, field, value)
        inner = self.pose_max - self.pose_margin - (self.pose_min + self.pose_margin)
        for i in np.flatnonzero(~(inner > 0)):
            raise ParameterError(
                f"the workspace box is empty on axis {i + 1}: pose_min[{i + 1}] = {self.pose_min[i]:g}, "
                f"pose_max[{i + 1}] = {self.pose_max[i]:g} with pose_margin[{i + 1}] = {self.pose_margin[i]:g}"
            )
        if not self.stroke_max - self.stroke_margin > self.stroke_min + self.stroke_margin:
            raise ParameterError(
                f"the stroke is empty: stroke_min = {self.stroke_min:g} m, stroke_max = {self.stroke_max:g} m "
                f"with stroke_margin = {self.stroke_margin:g} m"
            )

    @classmethod
    def for_mechanism(cls, mechanism: Mechanism, **values) -> SupervisorLimits:
        """Limits with the defaults that depend on the mechanism: its slider stroke and its
        conditioning warning threshold (``condition_warning``, 100 by default); ``values``
        override any field."""
        if not isinstance(mechanism, Mechanism):
            raise ParameterError(f"mechanism must be a pus6.Mechanism, got {type(mechanism).__name__}")
        defaults = {
            "stroke_min": mechanism.params.stroke_min,
            "stroke_max": mechanism.params.stroke_max,
            "condition_max": mechanism.condition_warning,
        }
        return cls(**{**defaults, **values})

    def as_dict(self) -> dict[str, object]:
        """The fields as plain floats and lists (for records and TOML)."""
        out: dict[str, object] = {}
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            out[field.name] = value.tolist() if isinstance(value, np.ndarray) else value
        return out


def tracking_limits(position: float, angle: float) -> dict[str, np.ndarray]:
    """``tracking_max`` and ``tracking_rate_max`` of a clinical tolerance of ``position`` (m) per
    position axis and ``angle`` (rad) per angle: :data:`TRACKING_FACTOR` times the tolerance,
    and that over :data:`TRACKING_RATE_TIME`."""
    pose = np.array([position] * 3 + [angle] * 3, dtype=float) * TRACKING_FACTOR
    return {"tracking_max": pose, "tracking_rate_max": pose / TRACKING_RATE_TIME}
