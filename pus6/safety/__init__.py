"""Safety layer around any controller: limits, a latched trip and a smooth stop (docs/safety.md).

* :class:`SupervisorLimits` (``limits.py``): the bounds checked and the stop's deceleration;
* :class:`Supervised` (``supervisor.py``): the controller wrapper, :class:`SupervisorEvent`;
* ``kernels.py``: the generic kernels (checks, look-ahead, stopping profile), also compiled
  into the native controller FMU.
"""

from .limits import SupervisorLimits
from .supervisor import REASONS, Supervised, SupervisorEvent, supervisor_metrics

__all__ = ["SupervisorLimits", "Supervised", "SupervisorEvent", "REASONS", "supervisor_metrics"]
