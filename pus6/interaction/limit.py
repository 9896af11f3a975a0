"""The interaction-force limit of the safety supervisor (docs/assistance.md, *Limits*).

The supervisor (:class:`pus6.safety.Supervised`) takes an e-stop callable; :class:`InteractionLimit` is
one: it latches once the magnitude of the F/T sensor's force exceeds ``limit`` (N), and the run's
supervisor event is then worded as an ``interaction`` trip (:meth:`InteractionLimit.explain`) with the
same stop profile as every other trip.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

from ..safety import SupervisorEvent

__all__ = ["InteractionLimit"]


class InteractionLimit:
    """An e-stop that presses itself at the first sample whose measured interaction force exceeds ``limit`` (N).

    ``also`` is another e-stop callable to combine with (or), e.g. the scenario's own.
    """

    def __init__(self, limit: float, also: Callable[[float], bool] | None = None) -> None:
        self.limit = float(limit)
        self.also = also
        self.time = math.nan
        self.value = math.nan
        self._force = 0.0

    def note(self, t: float, force: float) -> None:
        """The measured force magnitude (N) at sample time ``t`` (s), before the supervisor's sample."""
        self._force = force
        if math.isnan(self.time) and force > self.limit:
            self.time, self.value = t, force

    def __call__(self, t: float) -> bool:
        return not math.isnan(self.time) or (self.also is not None and bool(self.also(t)))

    def explain(self, event: SupervisorEvent | None) -> SupervisorEvent | None:
        """``event`` reworded as an ``interaction`` trip if this limit pressed the e-stop at its time."""
        if event is None or event.reason != "estop" or event.time != self.time:
            return event
        message = (f"supervisor tripped at t = {self.time:.6g} s: interaction force {self.value:.6g} N (F/T sensor) "
                   f"beyond the limit {self.limit:.6g} N (interaction_force_max); braking to rest")
        return dataclasses.replace(event, reason="interaction", value=self.value, limit=self.limit, message=message)
