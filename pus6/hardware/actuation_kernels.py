"""The numerical core of the drives (numba): the force chain and the RK4 interval with the plant.

:mod:`pus6.hardware.actuation` documents the model and calls these functions; every formula of
the force chain lives here once. Per actuator (arrays of 6):

* :func:`lagged`: the current loop's first-order lag, exact for a held target;
* :func:`drive_force`: the speed limiter and the peak force on the lagged force;
* :func:`friction`: the regularised Coulomb plus viscous rail friction;
* :func:`at_end_stop`: whether a slider is at or beyond an end stop;
* :func:`slider_space_mass`, :func:`shortest_time_constant`, :func:`pose_substeps`: how many RK4
  substeps a sample needs at the pose it starts from (docs/actuation.md, *Substeps*);
* :func:`advance`: RK4 substeps of ``(x, x_dot)`` and of the two energy integrals under the
  drives, with the plant's own kernels (:func:`pus6.model.kinematics.jacobian`,
  :func:`pus6.model.dynamics.forward_dynamics`).
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit
from ..model import dynamics as _dyn
from ..model import kinematics as _kin
from ..model.small_linalg import matvec

__all__ = [
    "lagged", "drive_force", "friction", "at_end_stop", "slider_space_mass", "shortest_time_constant", "pose_substeps",
    "advance", "STATUS_OK", "STATUS_POSE", "STATUS_END_STOP", "AUTO_SUBSTEPS",
]

#: :func:`advance` outcomes: completed, a stage met an unreachable or singular pose, a slider
#: reached an end stop.
STATUS_OK, STATUS_POSE, STATUS_END_STOP = 0, 1, 2
#: The ``substeps`` of :func:`advance` that asks for :func:`pose_substeps` at the sample's pose.
AUTO_SUBSTEPS = 0
#: Index of the slider mass ``m_b`` (kg) in the packed parameters (:func:`pus6.model.kinematics.pack_parameters`).
_SLIDER_MASS = _kin._LAYOUT["slider_mass"][0]


@njit
def lagged(start, target, elapsed, time_constant):
    """Current-loop output ``elapsed`` (s) after it was ``start`` (N) under the held ``target``
    (N): ``target + (start - target) exp(-elapsed / T)``; ``target`` for ``T = 0``, ``start``
    at ``elapsed = 0``."""
    if time_constant == 0.0:
        return target.copy()
    if elapsed == 0.0:
        return start.copy()
    return target + (start - target) * math.exp(-elapsed / time_constant)


@njit
def drive_force(force, d_dot, force_limit, speed_limit, gain):
    """The drive force on the slider (N) and, per actuator, 1.0 where the speed limiter acted.

    The limiter keeps the force within ``[K_v (-v_max - d_dot), K_v (v_max - d_dot)]``; the
    result is clipped to the peak force ``+-F_max``. Infinite limits leave the force alone.
    """
    out = np.empty(6)
    limited = np.zeros(6)
    for i in range(6):
        f = force[i]
        if math.isfinite(speed_limit[i]):
            upper = gain * (speed_limit[i] - d_dot[i])
            lower = gain * (-speed_limit[i] - d_dot[i])
            if f > upper:
                f, limited[i] = upper, 1.0
            elif f < lower:
                f, limited[i] = lower, 1.0
        out[i] = min(max(f, -force_limit[i]), force_limit[i])
    return out, limited


@njit
def friction(d_dot, coulomb, viscous, velocity_scale):
    """Rail friction force on the sliders (N): ``-(F_c tanh(d_dot / v_s) + b d_dot)``."""
    return -(coulomb * np.tanh(d_dot / velocity_scale) + viscous * d_dot)


@njit
def _rates(x, x_dot, start, target, elapsed, wrench, drive, packed, exact, scale):
    """Pose acceleration, drive power and friction loss (W) per actuator at one RK4 stage."""
    time_constant, force_limit, speed_limit, gain, coulomb, viscous, velocity_scale = drive
    d_dot = matvec(_kin.jacobian(x, packed, exact), x_dot)
    force = drive_force(lagged(start, target, elapsed, time_constant), d_dot, force_limit, speed_limit, gain)[0]
    rail = friction(d_dot, coulomb, viscous, velocity_scale)
    x_ddot = _dyn.forward_dynamics(x, x_dot, force + rail, wrench, packed, exact, scale)
    return x_ddot, force * d_dot, -rail * d_dot


@njit
def at_end_stop(d, stroke) -> bool:
    """Whether a slider position ``d`` (m, shape (6,)) is at or beyond an end stop ``(stroke_min, stroke_max)`` (m)."""
    for i in range(d.shape[0]):
        if d[i] <= stroke[0] or d[i] >= stroke[1]:
            return True
    return False


@njit
def slider_space_mass(x, packed, exact, scale):
    """The smallest eigenvalue (kg) of the plant's slider-space mass matrix ``J^-T M J^-1`` at the pose
    ``x`` (m, rad): the lightest inertia a drive moves there. Never below the slider mass ``m_b``
    (the slider's own kinetic energy is part of the total); ``m_b`` where the pose is singular."""
    floor = packed[_SLIDER_MASS]
    M, _, _, J, _, _ = _dyn.dynamics_terms(x, np.zeros(6), packed, exact)
    if not (np.isfinite(M).all() and np.isfinite(J).all()):
        return floor
    try:
        J_inv = np.linalg.inv(J)
    except Exception:  # noqa: BLE001 - numba raises a generic error for a singular J
        return floor
    slider_space = scale[0] * (J_inv.T @ M @ J_inv)
    lightest = np.linalg.eigvalsh(0.5 * (slider_space + slider_space.T))[0]
    return lightest if lightest > floor else floor  # noqa: FURB136 - a NaN eigenvalue gives the floor


@njit
def shortest_time_constant(mass, drive, max_step):
    """The longest RK4 substep (s) for a body of ``mass`` (kg) under the drives: at most ``max_step``
    (s) and at most the time constants ``m v_s / F_c``, ``m / b`` and ``m / K_v`` of the friction
    (near zero speed a damper ``F_c / v_s``), the viscous term and the speed limiter (where any
    actuator has a speed limit). ``drive`` as in :func:`advance`."""
    _, _, speed_limit, gain, coulomb, viscous, velocity_scale = drive
    step = max_step
    if coulomb.max() > 0.0:
        step = min(step, mass * velocity_scale / coulomb.max())
    if viscous.max() > 0.0:
        step = min(step, mass / viscous.max())
    if np.isfinite(speed_limit).any():
        step = min(step, mass / gain)
    return step


@njit
def pose_substeps(x, duration, drive, packed, exact, scale):
    """RK4 substeps of a sample period ``duration`` (s) that starts at the pose ``x``: each at most
    :func:`shortest_time_constant` of :func:`slider_space_mass` there (and of 1 ms)."""
    mass = slider_space_mass(x, packed, exact, scale)
    return _dyn.substep_count(duration, shortest_time_constant(mass, drive, _dyn.MAX_RK4_STEP))


@njit
def advance(x, x_dot, work, loss, start, target, wrench, duration, substeps, drive, stroke, packed, exact, scale):
    """RK4 over one sample of the plant under the drives.

    Parameters
    ----------
    x, x_dot : numpy.ndarray, shape (6,)
        State at the sample (m, rad; m/s, rad/s).
    work, loss : numpy.ndarray, shape (6,)
        Drive work and friction loss since ``t = 0`` (J), at the sample.
    start, target : numpy.ndarray, shape (6,)
        Current-loop output at the sample and the held saturated command (N).
    wrench : numpy.ndarray, shape (6,)
        External wrench (N, N m), held.
    duration : float
        The sample period (s).
    substeps : int
        RK4 steps; :data:`AUTO_SUBSTEPS` (0): :func:`pose_substeps` at ``x``.
    drive : tuple
        ``(T, force_limit, speed_limit, K_v, F_c, b, v_s)`` (s, N, m/s, N s/m, N, N s/m, m/s).
    stroke : tuple of float
        ``(stroke_min, stroke_max)`` end stops (m).
    packed, exact, scale
        The plant, as in :func:`pus6.model.dynamics.forward_dynamics`.

    Returns
    -------
    x, x_dot, work, loss : numpy.ndarray
        At the end of the interval, or of the last completed substep.
    status : int
        :data:`STATUS_OK`, :data:`STATUS_POSE` (``x`` is then the stage pose that failed) or
        :data:`STATUS_END_STOP` (``x`` is the pose at or beyond the end stop).
    elapsed : float
        Time (s) from the sample to the end of the last completed substep (the one that reached
        the end stop included).
    """
    if substeps == AUTO_SUBSTEPS:
        substeps = pose_substeps(x, duration, drive, packed, exact, scale)
    dt = duration / substeps
    for n in range(substeps):
        t0 = n * dt
        a1, p1, l1 = _rates(x, x_dot, start, target, t0, wrench, drive, packed, exact, scale)
        x2, v2 = x + 0.5 * dt * x_dot, x_dot + 0.5 * dt * a1
        a2, p2, l2 = _rates(x2, v2, start, target, t0 + 0.5 * dt, wrench, drive, packed, exact, scale)
        x3, v3 = x + 0.5 * dt * v2, x_dot + 0.5 * dt * a2
        a3, p3, l3 = _rates(x3, v3, start, target, t0 + 0.5 * dt, wrench, drive, packed, exact, scale)
        x4, v4 = x + dt * v3, x_dot + dt * a3
        a4, p4, l4 = _rates(x4, v4, start, target, t0 + dt, wrench, drive, packed, exact, scale)
        x_next = x + dt / 6.0 * (x_dot + 2.0 * v2 + 2.0 * v3 + v4)
        v_next = x_dot + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        if not (np.isfinite(x_next).all() and np.isfinite(v_next).all()):
            for stage in (x, x2, x3, x4):
                if not np.isfinite(_kin.slider_positions(stage, packed)).all():
                    return stage.copy(), x_dot, work, loss, STATUS_POSE, n * dt
            return x, x_dot, work, loss, STATUS_POSE, n * dt
        work = work + dt / 6.0 * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
        loss = loss + dt / 6.0 * (l1 + 2.0 * l2 + 2.0 * l3 + l4)
        x, x_dot = x_next, v_next
        if at_end_stop(_kin.slider_positions(x, packed), stroke):
            return x, x_dot, work, loss, STATUS_END_STOP, (n + 1) * dt
    return x, x_dot, work, loss, STATUS_OK, duration
