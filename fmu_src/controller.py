"""Pus6Controller: the pus6 controllers as an FMI 2.0 co-simulation slave.

Inputs: the measured state ``x``, ``x_dot`` and the reference ``x_d``, ``x_d_dot``,
``x_d_ddot``. At each ``doStep(t, h)`` the controller samples its inputs at ``t`` and
publishes the forces to hold on ``[t, t + h)`` (zero-order hold): a master that steps the
controller before the plant (Gauss-Seidel) applies them without delay. Outputs: ``tau``
(N), the estimate ``dq_hat`` and the sliding variable ``s``.

Parameters: ``controller_kind`` (0 digital ADE-NFTSM, 1 ADE-NFTSM as designed in continuous
time, 2 NFTSM, 3 computed-torque PD, 4 boundary-layer SMC), the gains of each kind as
6-vectors named ``<prefix>_<gain>`` (defaults as in :mod:`pus6.control`), ``force_limit``
(N, 0 = none), ``period`` (the sampling period the digital design is made for; doStep must
use it), and the nominal mechanism parameters. All control laws come from ``pus6``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Variability

from pus6 import Mechanism
from pus6.control import (
    AdeNftsmParameters,
    BoundaryLayerSmcParameters,
    ComputedTorqueParameters,
    Controller,
    NftsmParameters,
    Reference,
)
from pus6.control.digital import DEFAULT_BANDWIDTH, DEFAULT_DAMPING
from pus6.scenario import CONTROLLER_KINDS

from common import Pus6Slave, declare_mechanism_parameters, mechanism_parameters_of


def _defaults(cls: type, skip: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Default gains of a parameter dataclass as 6-vectors."""
    return {
        f.name: np.broadcast_to(np.asarray(f.default, dtype=float), (6,)).copy()
        for f in dataclasses.fields(cls)
        if f.name not in skip
    }


#: controller_kind -> (pus6 kind name, FMU parameter prefix, default gains).
KINDS = (
    (
        "digital-ade-nftsm",
        "digital",
        {**_defaults(AdeNftsmParameters, skip=("k2", "k3")), "bandwidth": np.full(6, DEFAULT_BANDWIDTH),
         "damping": np.full(6, DEFAULT_DAMPING)},
    ),
    ("ade-nftsm", "ade", _defaults(AdeNftsmParameters)),
    ("nftsm", "nftsm", _defaults(NftsmParameters)),
    ("computed-torque", "pd", _defaults(ComputedTorqueParameters)),
    ("smc", "smc", _defaults(BoundaryLayerSmcParameters)),
)


class Pus6Controller(Pus6Slave):
    """Sampled controller of the 6-PUS mechanism (nominal model inside)."""

    #: The digital design holds only at its ``period``: any other step is discarded.
    variable_step = False

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.description = "ADE-NFTSM and baseline controllers for the 6-PUS mechanism (pus6), FMI 2.0 CS"
        P, I, O = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output
        fixed, continuous = Fmi2Variability.fixed, Fmi2Variability.continuous
        kinds = ", ".join(f"{i} {name}" for i, (name, _, _) in enumerate(KINDS))
        self.declare_integer("controller_kind", 0, f"controller: {kinds}")
        for name, prefix, gains in KINDS:
            for gain, value in gains.items():
                self.declare(f"{prefix}_{gain}", value, P, fixed, "", f"{name} gain {gain} per axis")
        self.declare("period", 1e-3, P, fixed, "s", "sampling period of the digital design (= communication step)")
        self.declare("force_limit", np.zeros(6), P, fixed, "N", "actuator force limits (0 = no limit)")
        declare_mechanism_parameters(self)
        self.declare_integer("euler_rates", 0, "Euler-rate map: 0 exact omega = E rates, 1 paper omega = rates")
        for name, text in (("x", "measured pose (m, rad)"), ("x_dot", "measured pose rate (m/s, rad/s)"),
                           ("x_d", "desired pose (m, rad)"), ("x_d_dot", "desired pose rate (m/s, rad/s)"),
                           ("x_d_ddot", "desired pose acceleration (m/s2, rad/s2)")):
            self.declare(name, np.zeros(6), I, continuous, "", text)
        self.declare("tau", np.zeros(6), O, continuous, "N", "actuator forces, held until the next step")
        self.declare("dq_hat", np.zeros(6), O, continuous, "", "estimated lumped uncertainty (m/s2, rad/s2)")
        self.declare("s", np.zeros(6), O, continuous, "", "sliding variable (m, rad)")
        self.controller: Controller | None = None
        self.state = np.zeros(0)

    def initialise(self) -> None:
        if not 0 <= self.controller_kind < len(KINDS):
            raise ValueError(f"parameter controller_kind must be 0..{len(KINDS) - 1}, got {self.controller_kind}")
        if self.euler_rates not in (0, 1):
            raise ValueError(f"parameter euler_rates must be 0 (exact) or 1 (paper), got {self.euler_rates}")
        kind, prefix, gains = KINDS[self.controller_kind]
        model = Mechanism(mechanism_parameters_of(self), euler_rates="exact" if self.euler_rates == 0 else "paper")
        values = {gain: np.array(getattr(self, f"{prefix}_{gain}")) for gain in gains}
        controller = CONTROLLER_KINDS[kind].build(model, self.period, values)
        limit = np.array(self.force_limit)
        if np.any(limit < 0) or not np.isfinite(limit).all():
            raise ValueError(f"parameter force_limit must be >= 0 (0 = none), got {limit.tolist()}")
        if np.any(limit > 0):
            controller = controller.with_force_limit(np.where(limit > 0, limit, np.inf))
        self.controller = controller
        self.state = controller.initial_state()

    def step(self, current_time: float, step_size: float) -> None:
        self.check_finite("x", "x_dot", "x_d", "x_d_dot", "x_d_ddot")
        reference = Reference(np.array(self.x_d), np.array(self.x_d_dot), np.array(self.x_d_ddot))
        out, self.state = self.controller.sample(
            current_time, self.state, np.array(self.x), np.array(self.x_dot), reference, step_size
        )
        self.tau[:] = out.tau
        self.dq_hat[:] = out.dq_hat
        self.s[:] = out.s
