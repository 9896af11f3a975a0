"""A toy controller kind for tests/test_controller_registry.py: what CONTRIBUTING.md's "Adding a
controller kind" adds, in one module (the law kernel, its sampled form, its parameters, its
controller and its registry entry).

``toy-p``: feedback linearisation with a proportional gain ``kp`` (1/s^2) and a damping fixed by
the kind (``kd`` = :data:`KD` 1/s, a gain the FMU does not expose):
``tau = J^-T [M0 (x_d_ddot - kp e1 - kd e2) + C0 x_dot + G0]``, published ``s = e1``. Not
registered on import: the tests register :data:`TOY` and remove it again.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from pus6._jit import njit
from pus6.control import Controller, ControllerOutput, kernels
from pus6.control.registry import ContinuousLaw, ControllerKind, GainRule, check_gains

#: The damping the kind holds fixed (1/s).
KD = 40.0


@njit
def toy_p_law(x, x_dot, x_d, x_d_dot, x_d_ddot, kp, kd, packed, exact, scale):
    """The law kernel: ``(tau, parts, s, e1, e2)`` (N, N, m and rad, m and rad, m/s and rad/s)."""
    e1 = x - x_d
    e2 = x_dot - x_d_dot
    columns = np.empty((6, 1))
    for i in range(6):
        columns[i, 0] = x_d_ddot[i] - kp[i] * e1[i] - kd[i] * e2[i]
    parts = kernels.model_forces(x, x_dot, columns, True, packed, exact, scale)
    tau = np.empty(6)
    for i in range(6):
        tau[i] = parts[i, 0]
    return tau, parts, e1, e1, e2


@njit
def toy_p_sample(state, x, x_dot, x_d, x_d_dot, x_d_ddot, h, gains, flag, packed, exact, scale, work):
    """Its sampled form (pus6.control.sampled): the zero-order hold of the law; ``gains``: kp, kd."""
    tau, _, s, _, _ = toy_p_law(x, x_dot, x_d, x_d_dot, x_d_ddot, gains[0], gains[1], packed, exact, scale)
    return tau, s, np.zeros(6), state


@dataclasses.dataclass(frozen=True, eq=False)
class ToyParameters:
    """The gain of ``toy-p``: ``kp`` (1/s^2), > 0, a number or a 6-vector."""

    kp: ArrayLike = 400.0

    RULES: ClassVar[tuple[GainRule, ...]] = (GainRule("kp"),)

    def __post_init__(self) -> None:
        check_gains(self, self.RULES)


class ToyP(Controller):
    """The controller of ``toy-p`` (no internal state)."""

    def __init__(self, model, params: ToyParameters | None = None) -> None:
        super().__init__(model)
        self.params = params if params is not None else ToyParameters()

    def evaluate(self, t, state, x, x_dot, ref):
        state, x, x_dot = self._check(state, x, x_dot, ref)
        x, packed, exact, scale = self.nominal.arguments(x)
        tau, parts, s, e1, e2 = toy_p_law(x, x_dot, ref.x_d, ref.x_d_dot, ref.x_d_ddot, self.params.kp,
                                          np.full(6, KD), packed, exact, scale)
        return ControllerOutput(tau=tau, s=s, dq_hat=np.zeros(6), e1=e1, e2=e2, components={"feedback": parts[:, 0]}), \
            np.zeros(0)


#: The registry entry.
TOY = ControllerKind(
    "toy-p", "toy", ToyP, ToyParameters, lambda model, step, gains: ToyP(model, ToyParameters(**gains)), toy_p_sample,
    ContinuousLaw(toy_p_law, ("kp", "kd"), fixed={"kd": KD}),
)
