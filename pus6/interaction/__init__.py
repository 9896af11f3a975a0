"""The child in the loop (docs/assistance.md): a walking child's pelvis coupled to the platform
through a harness, the force/torque sensor between them, and the assistance modes that use it.

* :mod:`.child`: the child's pelvis-trunk as a body that follows its own gait with a strength;
* :mod:`.harness`: the 6-DoF spring-damper between child and platform, the interaction wrench;
* :mod:`.force_sensor`: the F/T sensor's reading (noise, bandwidth) that controllers may use;
* :mod:`.phase`: a gait-phase estimate by an adaptive-frequency oscillator;
* :mod:`.assistance`: position, transparent and assist-as-needed modes on top of the inner loop;
* :mod:`.coupled`: one RK4 step of platform and child together.
"""

from .assistance import ASSISTANCE_MODES, Assistance, AssistanceParameters
from .child import ChildParameters
from .coupled import ChildCoupling
from .force_sensor import ForceSensor, ForceSensorParameters
from .harness import HarnessParameters
from .phase import PhaseEstimator

__all__ = [
    "ASSISTANCE_MODES", "Assistance", "AssistanceParameters", "ChildCoupling", "ChildParameters", "ForceSensor",
    "ForceSensorParameters", "HarnessParameters", "PhaseEstimator",
]
