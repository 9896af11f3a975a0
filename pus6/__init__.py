"""pus6: simulation and control toolkit for the 6-PUS pelvis-support parallel mechanism.

The model follows Niu et al., Electronics 2025, 14, 1111, with the conventions of SPEC.md.
Start with :class:`Mechanism`::

    from pus6 import Mechanism
    mech = Mechanism.paper()
    d = mech.inverse_kinematics([0, 0.42, 0, 0, 0, 0])
"""

import importlib

from .errors import (
    ConvergenceError,
    InputError,
    NearSingularWarning,
    ParameterError,
    Pus6Error,
    ScenarioError,
    ScenarioWarning,
    SingularConfigurationError,
    UnreachablePoseError,
)

__version__ = "0.1.0"

#: The modules of the model's classes, imported on first use (:func:`__getattr__`).
_MODEL_CLASSES = {"Mechanism": ".model.mechanism", "ForwardKinematicsResult": ".model.mechanism",
                  "ModelError": ".model.mechanism", "MechanismParameters": ".model.parameters"}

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
    "ScenarioWarning",
]


def __getattr__(name: str) -> type:
    """The model's classes, imported on first use (PEP 562): ``import pus6`` itself loads no
    numpy or numba, so the ``pus6`` command guards its start-up against Ctrl+C from its first
    moment (:mod:`pus6.__main__`)."""
    if name not in _MODEL_CLASSES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_MODEL_CLASSES[name], __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_MODEL_CLASSES})
