"""Controllers for the 6-PUS mechanism (SPEC.md §5, §7).

One contract for all controllers (:class:`Controller`): ``initial_state()``,
``evaluate/output/derivative`` (continuous-time form) and ``sample`` (sampled form with a
zero-order hold at period ``h``). Controllers use the nominal mechanism model.

* :class:`AdeNftsm` – the paper's ADE-NFTSM (continuous-time design).
* :class:`DigitalAdeNftsm` – its digital redesign for a sampling period ``h``.
* Baselines: :class:`ComputedTorquePD`, :class:`BoundaryLayerSmc`, :class:`Nftsm`.
* :class:`ForceLimited` – per-actuator force saturation around any controller.
* :func:`lumped_uncertainty` – the true ``dq`` of Eq. 31 that the estimate tracks.
* :mod:`pus6.control.registry` – the controller kinds (``CONTROLLER_KINDS``): what the scenario
  reader, the compiled loop (:mod:`pus6.control.sampled`), the code generator and the FMUs know of
  each kind.

Examples
--------
>>> import numpy as np
>>> from pus6 import Mechanism
>>> from pus6.control import AdeNftsm, Reference
>>> ctrl = AdeNftsm(Mechanism.paper())
>>> ref = Reference.hold([0, 0.42, 0, 0, 0, 0])
>>> out = ctrl.output(0.0, ctrl.initial_state(), np.array([0, 0.42, 0, 0, 0, 0]), np.zeros(6), ref)
>>> out.tau.shape
(6,)
"""

from .base import Controller, ControllerOutput, ForceLimited, NominalModel, Reference
from .baselines import (
    BoundaryLayerSmc,
    BoundaryLayerSmcParameters,
    ComputedTorqueParameters,
    ComputedTorquePD,
)
from .digital import DigitalAdeNftsm, DigitalAdeNftsmParameters, design_gains, implicit_reaching
from .functions import fal, sat, sig
from .nftsm import AdeNftsm, AdeNftsmParameters, Nftsm, NftsmParameters, surface
from .uncertainty import lumped_uncertainty

__all__ = [
    "AdeNftsm",
    "AdeNftsmParameters",
    "BoundaryLayerSmc",
    "BoundaryLayerSmcParameters",
    "ComputedTorquePD",
    "ComputedTorqueParameters",
    "Controller",
    "ControllerOutput",
    "DigitalAdeNftsm",
    "DigitalAdeNftsmParameters",
    "ForceLimited",
    "Nftsm",
    "NftsmParameters",
    "NominalModel",
    "Reference",
    "design_gains",
    "fal",
    "implicit_reaching",
    "lumped_uncertainty",
    "sat",
    "sig",
    "surface",
]
