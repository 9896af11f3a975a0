"""pus6: simulation and control toolkit for the 6-PUS pelvis-support parallel mechanism.

The model follows Niu et al., Electronics 2025, 14, 1111, with the conventions of SPEC.md.
Start with :class:`Mechanism`::

    from pus6 import Mechanism
    mech = Mechanism.paper()
    d = mech.inverse_kinematics([0, 0.42, 0, 0, 0, 0])
"""

from .errors import (
    ConvergenceError,
    InputError,
    NearSingularWarning,
    ParameterError,
    Pus6Error,
    ScenarioError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from .model.mechanism import ForwardKinematicsResult, Mechanism, ModelError
from .model.parameters import MechanismParameters

__version__ = "0.1.0"

__all__ = [
    "Mechanism",
    "MechanismParameters",
    "ModelError",
    "ForwardKinematicsResult",
    "Pus6Error",
    "ParameterError",
    "InputError",
    "UnreachablePoseError",
    "SingularConfigurationError",
    "ConvergenceError",
    "ScenarioError",
    "NearSingularWarning",
]
