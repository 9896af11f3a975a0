"""The clinical tolerance of a scenario (``[clinical]``): the tracking error a run may have and still count.

A rehabilitation session is useful only when the platform follows the prescribed pelvis motion
closely: pus6 takes the tracking targets of its clinical scenarios (docs/gait-scenarios.md) as
the default tolerance, 1 mm on every position axis and 0.2° on every angle. A scenario may
declare its own::

    [clinical]
    tolerance_mm = 2.0     # largest |x - x_d| of each position axis over the run (mm)
    tolerance_deg = 0.5    # largest |x - x_d| of each angle (deg)

:meth:`ClinicalTolerance.exceeded` compares a run's largest errors per axis with it;
``metrics.json`` reports the verdict (:func:`pus6.results.verdict.tolerance_verdict`) and
``pus6 run`` exits with 3 when a run completes outside it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from .._config import ConfigTable
from ..errors import InputError
from ..model.kinematics import POSE_AXES as AXIS_LABELS

__all__ = ["ClinicalTolerance", "DEFAULT_TOLERANCE_MM", "DEFAULT_TOLERANCE_DEG", "AXIS_LABELS", "read_clinical"]

#: Default tolerances: the clinical tracking targets (max error <= 1 mm, <= 0.2 deg per axis).
DEFAULT_TOLERANCE_MM = 1.0
DEFAULT_TOLERANCE_DEG = 0.2


@dataclasses.dataclass(frozen=True)
class ClinicalTolerance:
    """Largest tracking error per axis a run may have (``[clinical]``).

    Attributes
    ----------
    position_mm : float
        Per position axis (mm), > 0.
    angle_deg : float
        Per angle (deg), > 0.
    """

    position_mm: float = DEFAULT_TOLERANCE_MM
    angle_deg: float = DEFAULT_TOLERANCE_DEG

    def __post_init__(self) -> None:
        for name, value in (("tolerance_mm", self.position_mm), ("tolerance_deg", self.angle_deg)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InputError(f"{name} must be a finite number > 0, got {value!r}")

    def exceeded(self, max_abs_error_per_axis: Sequence[float]) -> list[str]:
        """The axes whose largest error (m, m, m, rad, rad, rad) is beyond the tolerance, each as
        ``"<axis> <error> <unit>"`` (mm, deg) in axis order; empty when every axis is within it.
        A non-finite error is beyond it."""
        out = []
        for label, error in zip(AXIS_LABELS, max_abs_error_per_axis, strict=True):
            angle = label in AXIS_LABELS[3:]
            value, limit, unit = (math.degrees(error), self.angle_deg, "deg") if angle else (1e3 * error,
                                                                                             self.position_mm, "mm")
            if not value <= limit:
                out.append(f"{label} {value:.3g} {unit}")
        return out

    def describe(self) -> str:
        """``"1 mm, 0.2 deg"``: the tolerance in words."""
        return f"{self.position_mm:g} mm, {self.angle_deg:g} deg"


def read_clinical(table: ConfigTable | None) -> ClinicalTolerance:
    """The ``[clinical]`` table (None: the defaults); unknown keys are refused by the table."""
    if table is None:
        return ClinicalTolerance()
    tolerance = ClinicalTolerance(table.number("tolerance_mm", DEFAULT_TOLERANCE_MM, positive=True),
                                  table.number("tolerance_deg", DEFAULT_TOLERANCE_DEG, positive=True))
    table.finish()
    return tolerance
