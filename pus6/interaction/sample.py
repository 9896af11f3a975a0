"""One sample of a run with the child in the loop, split where the FMUs split it (docs/assistance.md).

The plant's side (:func:`harness_reading`, :func:`child_effort`): the harness's wrench at the sample's
poses and rates, the F/T sensor's reading of it, the child's own effort and the powers. The controller's
side (:func:`assisted_reference`): the interaction force from the reading (or the disturbance estimate)
and the assistance's reference for the inner loop. The Python loop (:mod:`pus6.sim.child_loop`), the plant
FMU and the controller FMU (fmu_src/) call these, in this order, so that every route gives the same bits.
"""

from __future__ import annotations

import numpy as np

from ..control import Reference
from ..model.mechanism import Mechanism
from ..model.small_linalg import inner
from . import kernels
from .assistance import Assistance
from .coupled import ChildCoupling, WantedGait
from .force_sensor import ForceSensor
from .harness import platform_wrench

__all__ = ["assisted_reference", "child_effort", "child_phase", "harness_reading", "interaction_force", "sample_times"]


def sample_times(n_samples: int, h: float) -> np.ndarray:
    """The sample times ``k h`` (s), ``k = 0 .. n_samples``, at which every route of a run with the child (the
    loops, the FMUs, pus6's master) evaluates the normative gait's clock and the child's phase, all at once, so
    that each gets the same values to the bit."""
    return np.arange(n_samples + 1) * h


def child_phase(coupling: ChildCoupling, times: np.ndarray) -> np.ndarray | None:
    """The child's gait phase (cycles) at ``times`` (s); None where its gait has none."""
    return coupling.gait.phase(times)[0] if hasattr(coupling.gait, "phase") else None


def harness_reading(
    coupling: ChildCoupling, sensor: ForceSensor, exact: bool, x: np.ndarray, x_dot: np.ndarray, y: np.ndarray,
    y_dot: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The harness's generalised pull ``phi`` on the platform (N, N m), its world-frame wrench at P and the
    F/T sensor's reading of that wrench (N, N m) at a sample: platform at ``(x, x_dot)``, child at
    ``(y, y_dot)``, ``exact`` the platform's Euler-rate map. Advances ``sensor`` by one sample."""
    phi = coupling.harness.force_on_platform(x, x_dot, y, y_dot)
    wrench = platform_wrench(x, phi, exact)
    return phi, wrench, sensor.measure(wrench)


def child_effort(
    coupling: ChildCoupling, wanted: WantedGait, k: int, y: np.ndarray, y_dot: np.ndarray, phi: np.ndarray,
) -> tuple[np.ndarray, float, float]:
    """The child's own effort (generalised, N, N m) at sample ``k``, the power of the harness on the child and
    that of its own effort (W)."""
    s, yw, yw_dot, yw_ddot = wanted.stage(2 * k)
    own = coupling.child.own_force(s, y, y_dot, yw, yw_dot, yw_ddot)
    return own, -float(inner(phi, y_dot)), float(inner(own, y_dot))  # in index order (interaction_force)


def interaction_force(model: Mechanism, x_meas: np.ndarray, reading: np.ndarray, dq_hat: np.ndarray,
                      estimate: bool) -> np.ndarray:
    """:func:`pus6.interaction.kernels.interaction_force` with ``model``'s parameters and model error."""
    kernel = model.kernel_data()
    return kernels.interaction_force(*(np.asarray(v, dtype=float) for v in (x_meas, reading, dq_hat)), kernel.packed,
                                     kernel.exact, float(kernel.scale[0]), bool(estimate))


def assisted_reference(
    assistance: Assistance, model: Mechanism, t: float, clock: Reference, x_meas: np.ndarray, reading: np.ndarray,
    dq_hat: np.ndarray,
) -> Reference:
    """The inner loop's reference at sample time ``t`` (s): the interaction force from the F/T ``reading``
    (or, with ``force_source = "estimate"``, ``M(x_meas) dq_hat`` of the previous sample), the
    child's pose it implies, the normative gait (``clock``, or at the estimated phase) and the assistance's
    reference from them (:class:`~pus6.interaction.Assistance`, advanced by one sample)."""
    force = interaction_force(model, x_meas, reading, dq_hat, assistance.parameters.force_source == "estimate")
    y_est = assistance.child_pose(x_meas, force)
    normative = assistance.normative(t, clock, y_est)
    return assistance.reference(normative, y_est, force)
