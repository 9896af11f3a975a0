"""Actuators between the controller's force command and the sliders (docs/actuation.md).

The controller commands a force ``u_i`` (N) per slider, held between samples. The drive and
the rail turn it into the force that acts on the slider:

1. **saturation**: ``u_s = clip(u, -F_max, F_max)`` (the drive's peak-current limit);
2. **current loop**: a first-order lag ``T f' = u_s - f`` with ``T = 1 / (2 pi f_bw)``,
   solved exactly over each sample (``u_s`` is held), ``f(t_k + t) = u_s + (f_k - u_s)
   exp(-t / T)``; no lag when the bandwidth is infinite;
3. **speed limiter**: a proportional speed regulator that overrides the force near the speed
   limit, ``F = clip(f, K_v (-v_max - d_dot), K_v (v_max - d_dot))``, then clipped to
   ``+-F_max`` again (it brakes with at most the peak force);
4. **friction** at the rail: ``F_fric = -(F_c tanh(d_dot / v_s) + b d_dot)``.

The slider feels ``F + F_fric``. Between two samples the state ``(x, x_dot)`` and the two
energy integrals (work of ``F`` and energy dissipated by friction, per actuator) are advanced
by classical RK4 with the drive force, the speed limiter and the friction evaluated at every
stage (:func:`advance`); the lag state is known in closed form at every stage time. The
slider end stops ``stroke_min``, ``stroke_max`` are checked after every substep: reaching one
stops the run (:class:`EndStopError`).

Between samples the integrator uses substeps of at most :data:`pus6.model.dynamics.MAX_RK4_STEP` and at most
the fastest time constant of the friction and speed-limiter terms on the lightest inertia a drive
moves at the sample's pose (:meth:`Actuation.substeps`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike

from ..control._validation import positive_scalar
from ..control.kernels import clip_forces
from ..errors import ParameterError, Pus6Error, SingularConfigurationError, UnreachablePoseError
from ..model.dynamics import MAX_RK4_STEP, rk4_substeps
from ..model.mechanism import Mechanism
from ..validation import check_vector, format_values
from . import actuation_kernels as _kernels
from . import safe_stop as _stop

__all__ = [
    "Actuation", "Drives", "DriveState", "SafeStopState", "EndStopError", "BrakeSlipError", "advance", "at_sample", "sample_target",
    "sample_uncertainty", "ACTUATION_SIGNALS", "NO_CALL_BUFFERS", "RATED_FORCE",
]

#: The call buffers of :func:`~pus6.hardware.actuation_kernels.advance` (and of the child's substeps,
#: :func:`pus6.interaction.kernels.coupled_drive_rk4`) in numba (address 0), which never read them: empty
#: arrays of the types of :func:`pus6._native.call.call_buffers`.
NO_CALL_BUFFERS = (np.zeros(0, dtype=np.int64), np.empty(0), np.empty(0))

#: Peak force (N) of the example drive of docs/actuation.md (a compact ball-screw actuator with a
#: servo drive, the built-in gait scenarios' ``[actuation] force_limit``): the drives' rating a
#: scenario with drives or a payload but no force limit of its own is limited to
#: (:mod:`pus6.scenario.reader`).
RATED_FORCE = 300.0

#: Signals recorded by a simulation with actuation (each (N, 6)), besides
#: :data:`pus6.sim.simulation.SIGNALS`, with their units.
ACTUATION_SIGNALS: dict[str, str] = {
    "tau_applied": "drive force on the slider after saturation, current-loop lag and speed limiter (N)",
    "friction": "rail friction force on the slider, opposing its motion; while the holding brakes clamp the slider "
                "(after a safe stop), the brake's reaction (N)",
    "d_dot": "slider velocities (m/s)",
    "speed_limited": "1 where the speed limiter reduced the drive force at the sample, else 0 (-)",
    "actuator_work": "work of the drive force on the slider since t = 0 (J)",
    "friction_loss": "energy dissipated by rail friction since t = 0 (J)",
}


class EndStopError(UnreachablePoseError):
    """A slider reached one of its end stops (``stroke_min``, ``stroke_max``)."""


class BrakeSlipError(Pus6Error, RuntimeError):
    """A slider held by its brake after a safe stop needs more than the brake's holding force."""


def _per_actuator(name: str, value: ArrayLike, *, positive: bool, allow_inf: bool) -> np.ndarray:
    """``value`` broadcast to (6,), checked: finite (or +inf if allowed) and > 0 (or >= 0)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"actuation {name} must be a number or 6 numbers, got {value!r}") from None
    if arr.ndim == 0:
        arr = np.full(6, float(arr))
    if arr.shape != (6,):
        raise ParameterError(f"actuation {name} must be a number or 6 numbers, got shape {arr.shape}")
    out_of_range = arr <= 0 if positive else arr < 0
    bad = np.isnan(arr) | out_of_range | (np.isinf(arr) & (not allow_inf))
    if bad.any():
        need = "> 0" if positive else ">= 0"
        raise ParameterError(
            f"actuation {name} must be {need}{' (inf: none)' if allow_inf else ' and finite'} for every actuator, "
            f"got {arr.tolist()}"
        )
    arr.setflags(write=False)
    return arr


@dataclasses.dataclass(frozen=True, eq=False)
class Actuation:
    """Limits, current-loop bandwidth and rail friction of the six linear drives.

    Every field defaults to the ideal actuator in that respect (no limit, no lag, no
    friction); per-actuator fields take one number or six.

    Parameters
    ----------
    force_limit : float or array_like, shape (6,)
        Peak drive force ``F_max`` (N), > 0; ``inf`` for none.
    speed_limit : float or array_like, shape (6,)
        Slider speed limit ``v_max`` (m/s), > 0; ``inf`` for none.
    speed_limit_gain : float
        Gain ``K_v`` (N s/m) of the drive's speed limiter: beyond the limit it brakes with
        ``K_v`` times the excess speed; a load ``F`` pushing the slider beyond the limit holds
        it ``F / K_v`` above it.
    stroke_min, stroke_max : float
        End stops of the slider coordinate ``d_i`` (m); reaching one stops the run.
    current_loop_bandwidth : float
        Bandwidth ``f_bw`` (Hz) of the drive's force (current) loop, > 0; the lag's time constant
        is ``1 / (2 pi f_bw)``. ``inf`` (default): the force follows the command at once.
    coulomb_friction : float or array_like, shape (6,)
        Coulomb friction force ``F_c`` of each rail and screw (N), >= 0.
    viscous_friction : float or array_like, shape (6,)
        Viscous friction coefficient ``b`` (N s/m), >= 0.
    friction_velocity : float
        Velocity scale ``v_s`` (m/s) of the regularised sign ``tanh(d_dot / v_s)`` of the
        Coulomb term, > 0.
    friction_compensation : float
        The share ``c`` (0 to 1) of that rail friction each drive adds to its command as a feed-forward,
        from the slider rate its motor's feedback gives at the sample (``c (F_c tanh(d_dot / v_s) + b d_dot)``,
        held over the sample with the command, clipped to the peak force with it,
        :func:`~pus6.hardware.actuation_kernels.drive_target`); default 0: none.
    safe_stop : {"off", "sensor", "always"}
        When the drives stop on their own, a speed ramp to rest on their own motor feedback and then
        the holding brakes (:mod:`pus6.hardware.safe_stop`): ``"sensor"`` when the safety supervisor
        trips for a sensor fault (reasons ``sensor``, ``encoder``, ``estimator``), ``"always"`` at every
        trip. Default ``"off"``: the supervisor's stop, tracked by the controller on the reading.
    stop_deceleration : float
        Largest deceleration ``a`` (m/s^2) of that ramp on any slider, > 0.
    stop_jerk : float
        Largest jerk ``j`` (m/s^3) of that ramp on any slider, > 0; default 500: the deceleration
        reaches 5 m/s^2 in 10 ms (docs/actuation.md says why not the supervisor's 50).
    stop_stiffness : float
        Stiffness ``K_p`` (N/m) with which each drive holds its slider on the ramp's travel during that
        stop (its rate with the speed-limiter gain ``K_v``), > 0.
    brake_delay : float
        Time ``t_b`` (s) from the end of the ramp until the holding brakes clamp the sliders, >= 0.
    brake_force : float or array_like, shape (6,), optional
        Holding force of each slider's brake (N), > 0 (``inf``: holds any load); default the peak
        force ``force_limit``. A held slider that needs more stops the run.

    Raises
    ------
    ParameterError
        Naming the field and the bad value.
    """

    force_limit: float | np.ndarray = math.inf
    speed_limit: float | np.ndarray = math.inf
    speed_limit_gain: float = 2000.0
    stroke_min: float = -math.inf
    stroke_max: float = math.inf
    current_loop_bandwidth: float = math.inf
    coulomb_friction: float | np.ndarray = 0.0
    viscous_friction: float | np.ndarray = 0.0
    friction_velocity: float = 1e-3
    friction_compensation: float = 0.0
    safe_stop: str = "off"
    stop_deceleration: float = 5.0
    stop_jerk: float = 500.0
    stop_stiffness: float = 2.0e5
    brake_delay: float = 0.03
    brake_force: float | np.ndarray | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "force_limit", _per_actuator("force_limit", self.force_limit, positive=True, allow_inf=True))
        set_(self, "speed_limit", _per_actuator("speed_limit", self.speed_limit, positive=True, allow_inf=True))
        for name in ("coulomb_friction", "viscous_friction"):
            set_(self, name, _per_actuator(name, getattr(self, name), positive=False, allow_inf=False))
        set_(self, "speed_limit_gain", positive_scalar("actuation speed_limit_gain", self.speed_limit_gain))
        set_(self, "friction_velocity", positive_scalar("actuation friction_velocity", self.friction_velocity))
        bandwidth = positive_scalar("actuation current_loop_bandwidth", self.current_loop_bandwidth, allow_inf=True)
        set_(self, "current_loop_bandwidth", bandwidth)
        lo, hi = float(self.stroke_min), float(self.stroke_max)
        if math.isnan(lo) or math.isnan(hi) or not lo < hi:
            raise ParameterError(f"actuation stroke limits must satisfy stroke_min < stroke_max, got {lo}, {hi}")
        set_(self, "stroke_min", lo)
        set_(self, "stroke_max", hi)
        try:
            share = float(self.friction_compensation)
        except (TypeError, ValueError):
            share = math.nan
        if not 0.0 <= share <= 1.0:
            raise ParameterError(f"actuation friction_compensation must be a share from 0 to 1, got "
                                 f"{self.friction_compensation!r}")
        set_(self, "friction_compensation", share)
        if self.safe_stop not in _stop.MODES:
            raise ParameterError(f"actuation safe_stop must be one of {', '.join(_stop.MODES)}, got {self.safe_stop!r}")
        set_(self, "stop_deceleration", positive_scalar("actuation stop_deceleration", self.stop_deceleration))
        set_(self, "stop_jerk", positive_scalar("actuation stop_jerk", self.stop_jerk))
        set_(self, "stop_stiffness", positive_scalar("actuation stop_stiffness", self.stop_stiffness))
        try:
            delay = float(self.brake_delay)
        except (TypeError, ValueError):
            delay = math.nan
        if not (math.isfinite(delay) and delay >= 0.0):
            raise ParameterError(f"actuation brake_delay must be >= 0 and finite (s), got {self.brake_delay!r}")
        set_(self, "brake_delay", delay)
        brake = self.force_limit if self.brake_force is None else self.brake_force
        set_(self, "brake_force", _per_actuator("brake_force", brake, positive=True, allow_inf=True))

    # ------------------------------------------------------------------ derived
    @property
    def time_constant(self) -> float:
        """Current-loop time constant ``T = 1 / (2 pi f_bw)`` (s); 0 without a lag
        (:func:`~pus6.hardware.actuation_kernels.time_constant`)."""
        return float(_kernels.time_constant(self.current_loop_bandwidth))

    @property
    def has_speed_limit(self) -> bool:
        """Whether any actuator has a finite speed limit."""
        return bool(np.isfinite(self.speed_limit).any())

    def substeps(self, plant: Mechanism, h: float, x: ArrayLike | None = None) -> int:
        """RK4 substeps per sample period ``h`` (s): each at most :data:`pus6.model.dynamics.MAX_RK4_STEP`
        (as for ideal actuators) and at most the shortest time constant ``m v_s / F_c``, ``m / b``,
        ``m / K_v`` of the friction and speed-limiter terms on the lightest inertia ``m`` a drive moves
        (:func:`~pus6.hardware.actuation_kernels.shortest_time_constant`). At a pose ``x`` (m, rad),
        ``m`` is the smallest eigenvalue of the plant's slider-space mass matrix there, what a run
        takes at every sample (:func:`~pus6.hardware.actuation_kernels.slider_space_mass`); without one,
        the slider mass ``m_b``, the bound for every pose and payload (every slider-space mass matrix
        is at least ``m_b I``)."""
        if x is None:
            mass = plant.params.slider_mass
        else:
            kernel = plant.kernel_data()
            mass = _kernels.slider_space_mass(check_vector("x", x), kernel.packed, kernel.exact, kernel.scale)
        return rk4_substeps(h, _kernels.shortest_time_constant(float(mass), self.kernel_arguments(), MAX_RK4_STEP))

    # ------------------------------------------------------------------ force chain
    def saturate(self, command: np.ndarray) -> np.ndarray:
        """The command clipped to the peak force (N): :func:`pus6.control.kernels.clip_forces`, as the
        compiled loop clips it."""
        return clip_forces(_array(command), self.force_limit)[0]

    def lagged(self, start: np.ndarray, target: np.ndarray, elapsed: float) -> np.ndarray:
        """Current-loop output ``elapsed`` (s) after a sample where it was ``start`` (N), under
        the held saturated command ``target`` (N): the exact solution of the first-order lag."""
        return _kernels.lagged(_array(start), _array(target), float(elapsed), self.time_constant)

    def drive_force(self, lagged: np.ndarray, d_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Drive force on the slider (N) after the speed limiter, and where the limiter acted."""
        force, limited = _kernels.drive_force(
            _array(lagged), _array(d_dot), self.force_limit, self.speed_limit, self.speed_limit_gain
        )
        return force, limited > 0.0

    def friction(self, d_dot: np.ndarray) -> np.ndarray:
        """Rail friction force on the sliders (N): ``-(F_c tanh(d_dot / v_s) + b d_dot)``."""
        return _kernels.friction(_array(d_dot), self.coulomb_friction, self.viscous_friction, self.friction_velocity)

    def target(self, command: np.ndarray, d_dot: np.ndarray) -> np.ndarray:
        """The current loop's held target (N) for the ``command`` (N) at the slider rates ``d_dot`` (m/s) of the
        sample: with the friction feed-forward, clipped to the peak force
        (:func:`~pus6.hardware.actuation_kernels.drive_target`; :meth:`saturate` without a feed-forward)."""
        return _kernels.drive_target(_array(command), _array(d_dot), self.force_limit, self.coulomb_friction,
                                     self.viscous_friction, self.friction_velocity, self.friction_compensation)

    def kernel_arguments(self) -> tuple:
        """``(T, F_max, v_max, K_v, F_c, b, v_s)`` for :func:`pus6.hardware.actuation_kernels.advance`."""
        return (
            self.time_constant, self.force_limit, self.speed_limit, self.speed_limit_gain, self.coulomb_friction,
            self.viscous_friction, self.friction_velocity,
        )

    @property
    def stop_trigger(self) -> tuple[bool, bool]:
        """``(active, sensor_only)`` of ``safe_stop``: whether the drives stop on their own at a trip, and only
        at a trip for a sensor fault (:func:`pus6.safety.supervisor.drive_stop_due` takes ``sensor_only``)."""
        return self.safe_stop != "off", self.safe_stop == "sensor"

    def stop_arguments(self) -> tuple:
        """``(active, sensor_only, a, t_b, brake_force, K_p, j)``: :attr:`stop_trigger` and the parameters of
        :mod:`pus6.hardware.safe_stop`'s kernels."""
        return (*self.stop_trigger, self.stop_deceleration, self.brake_delay, self.brake_force, self.stop_stiffness,
                self.stop_jerk)

    def check_stroke(self, x: np.ndarray, d: np.ndarray, when: str = "") -> None:
        """Raise :class:`EndStopError` if a slider position ``d`` (m) is at or beyond an end stop."""
        low = np.flatnonzero(d <= self.stroke_min)
        high = np.flatnonzero(d >= self.stroke_max)
        if low.size or high.size:
            legs = np.concatenate((low, high))
            parts = [f"slider {i + 1} reached its lower end stop {self.stroke_min:g} m (d = {d[i]:.7g} m)" for i in low]
            parts += [
                f"slider {i + 1} reached its upper end stop {self.stroke_max:g} m (d = {d[i]:.7g} m)" for i in high
            ]
            raise EndStopError(f"{'; '.join(parts)}{when} at pose {format_values(x)}", pose=x, legs=legs + 1)

    def __repr__(self) -> str:
        fields = []
        for f in dataclasses.fields(self):
            value = _plain(getattr(self, f.name))
            default = _plain(self.force_limit) if f.name == "brake_force" else f.default
            if value != default:
                fields.append(f"{f.name}={value}")
        return f"Actuation({', '.join(fields)})"


@dataclasses.dataclass(frozen=True)
class DriveState:
    """What the drives carry from one sample to the next.

    Attributes
    ----------
    lag : numpy.ndarray, shape (6,)
        Current-loop output at the sample (N), before the speed limiter.
    work : numpy.ndarray, shape (6,)
        Work of the drive force on each slider since ``t = 0`` (J).
    loss : numpy.ndarray, shape (6,)
        Energy dissipated by each rail's friction since ``t = 0`` (J), >= 0.
    """

    lag: np.ndarray
    work: np.ndarray
    loss: np.ndarray

    @classmethod
    def start(cls, actuation: Actuation, command: np.ndarray, d_dot: np.ndarray | None = None) -> DriveState:
        """The state at ``t = 0``: the current loop already delivers the first command's target at the slider
        rates ``d_dot`` (m/s; default at rest; :meth:`Actuation.target`; the drives held the platform before
        the run started)."""
        rates = np.zeros(6) if d_dot is None else d_dot
        return cls(actuation.target(np.asarray(command, dtype=float), rates), np.zeros(6), np.zeros(6))


@dataclasses.dataclass(frozen=True)
class SafeStopState:
    """The drives' own stop under way (:mod:`pus6.hardware.safe_stop`).

    Attributes
    ----------
    start : float
        When it began: the supervisor's trip time (s).
    v0 : numpy.ndarray, shape (6,)
        The slider rates then (m/s), where the speed ramp starts.
    d0 : numpy.ndarray, shape (6,)
        The slider positions then (m), where the ramp's travel is counted from.
    x0 : numpy.ndarray, shape (6,)
        The pose then (m, rad), what a run's divergence check compares with from then on.
    f0 : numpy.ndarray, shape (6,)
        The force the current loop delivered then (N), where the drives' command starts.
    """

    start: float
    v0: np.ndarray
    d0: np.ndarray
    x0: np.ndarray
    f0: np.ndarray


def at_sample(
    plant: Mechanism, actuation: Actuation, x: np.ndarray, x_dot: np.ndarray, drive: DriveState, command: np.ndarray
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The net slider force (N) just after a sample instant, when the new ``command`` (N) is held,
    and the :data:`ACTUATION_SIGNALS` there (the values that start the interval)."""
    d_dot = plant.slider_velocities(x, x_dot)
    lagged = actuation.lagged(drive.lag, actuation.target(np.asarray(command, dtype=float), d_dot), 0.0)
    force, limited = actuation.drive_force(lagged, d_dot)
    friction = actuation.friction(d_dot)
    signals = {
        "tau_applied": force,
        "friction": friction,
        "d_dot": d_dot,
        "speed_limited": limited.astype(float),
        "actuator_work": drive.work,
        "friction_loss": drive.loss,
    }
    return force + friction, signals


def sample_uncertainty(
    plant: Mechanism, model: Mechanism, x: np.ndarray, x_dot: np.ndarray, applied: np.ndarray, command: np.ndarray,
    wrench: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The plant's acceleration under the net slider force ``applied`` (N, :func:`at_sample`) and ``wrench``
    (N, N m), and the lumped uncertainty the controller must compensate, drives included:
    ``x_ddot - model.forward_dynamics(x, x_dot, command)`` with the commanded force (m/s^2, rad/s^2;
    docs/actuation.md, "What the controller must compensate")."""
    x_ddot = plant.forward_dynamics(x, x_dot, applied, wrench)
    return x_ddot, x_ddot - model.forward_dynamics(x, x_dot, command)


def sample_target(
    plant: Mechanism, actuation: Actuation, x: np.ndarray, x_dot: np.ndarray, command: np.ndarray
) -> np.ndarray:
    """The current loop's held target (N) over the sample that starts at ``(x, x_dot)`` under ``command`` (N):
    :meth:`Actuation.target` at the slider rates ``J x_dot`` there, as :func:`at_sample` computes them (not
    computed without a friction feed-forward, which alone reads them)."""
    d_dot = plant.slider_velocities(x, x_dot) if actuation.friction_compensation else np.zeros(6)
    return actuation.target(np.asarray(command, dtype=float), d_dot)


def advance(
    plant: Mechanism,
    actuation: Actuation,
    x: np.ndarray,
    x_dot: np.ndarray,
    drive: DriveState,
    command: np.ndarray,
    wrench: np.ndarray,
    duration: float,
    substeps: int,
) -> tuple[np.ndarray, np.ndarray, DriveState]:
    """Advance the plant and the drives over one sample under a held command (RK4).

    Parameters
    ----------
    plant : Mechanism
        The true mechanism.
    actuation : Actuation
        The drives.
    x, x_dot : numpy.ndarray, shape (6,)
        State at the sample (m, rad; m/s, rad/s).
    drive : DriveState
        Drive state at the sample.
    command : numpy.ndarray, shape (6,)
        The controller's force command held over the interval (N).
    wrench : numpy.ndarray, shape (6,)
        External wrench held over the interval (N, N m).
    duration : float
        The sample period (s).
    substeps : int
        RK4 steps (see :meth:`Actuation.substeps`); :data:`~pus6.hardware.actuation_kernels.AUTO_SUBSTEPS`
        (0): as many as the pose at the sample needs.

    Returns
    -------
    x, x_dot : numpy.ndarray
        State at the end of the interval.
    drive : DriveState
        Drive state at the end of the interval.

    Raises
    ------
    EndStopError
        A slider reached an end stop at the end of a substep.
    UnreachablePoseError, SingularConfigurationError
        From the mechanism, for a stage pose out of reach or beyond the conditioning limit.
    """
    target = _array(sample_target(plant, actuation, x, x_dot, command))
    kernel = plant.kernel_data()
    x_end, x_dot_end, work, loss, status, elapsed = _kernels.advance(
        _array(x), _array(x_dot), drive.work, drive.loss, drive.lag, target, _array(wrench), float(duration),
        int(substeps), actuation.kernel_arguments(), (actuation.stroke_min, actuation.stroke_max),
        kernel.packed, kernel.exact, kernel.scale, 0, NO_CALL_BUFFERS,
    )
    if status == _kernels.STATUS_END_STOP:
        when = f" {elapsed * 1e3:.4g} ms after the sample"
        actuation.check_stroke(x_end, plant.inverse_kinematics(x_end), when)
    if status == _kernels.STATUS_POSE:
        plant.jacobian(x_end)  # raises for an unreachable or singular pose, naming it
        raise SingularConfigurationError(
            f"the dynamics failed at pose {format_values(x_end)} (mass matrix or Jacobian singular)",
            pose=x_end, reason="mass",
        )
    return x_end, x_dot_end, DriveState(actuation.lagged(drive.lag, target, duration), work, loss)


def _plain(value: object) -> object:
    """A per-actuator array as one float where its six values are equal, else as a list (for reprs)."""
    if isinstance(value, np.ndarray):
        return float(value[0]) if np.all(value == value[0]) else value.tolist()
    return value


def _array(value: ArrayLike) -> np.ndarray:
    """A contiguous float array (what the kernels take)."""
    return np.ascontiguousarray(value, dtype=float)


class Drives:
    """The six drives of one simulation run: the actuation, its substeps and its state.

    Parameters
    ----------
    plant : Mechanism
        The true mechanism.
    actuation : Actuation
        The drives' limits, lag and friction.
    h : float
        Sample period (s).
    substeps : int, optional
        RK4 steps per sample, >= 1; default (None): at every sample, as many as its pose needs
        (:meth:`Actuation.substeps` at that pose).

    Notes
    -----
    With ``actuation.safe_stop`` a run's loop calls, at every sample, :meth:`hold` at its start and
    :meth:`command` once the controller has given its forces: from the supervisor's trip on (for a
    sensor fault, or any), the drives take their own command and then their brakes hold
    (:mod:`pus6.hardware.safe_stop`).
    """

    def __init__(self, plant: Mechanism, actuation: Actuation, h: float, substeps: int | None = None) -> None:
        if not isinstance(actuation, Actuation):
            raise ParameterError(f"actuation must be a pus6.hardware.Actuation, got {type(actuation).__name__}")
        self.plant = plant
        self.actuation = actuation
        if substeps is not None and not (isinstance(substeps, (int, np.integer)) and substeps >= 1):
            raise ParameterError(f"substeps must be an integer >= 1 (or None: by the pose), got {substeps!r}")
        self.substeps = _kernels.AUTO_SUBSTEPS if substeps is None else int(substeps)
        self.state: DriveState | None = None
        #: The drives' own stop once it began, else None.
        self.stop: SafeStopState | None = None
        #: Whether the brakes clamp the sliders at the current sample (:meth:`hold`).
        self.held = False

    def hold(self, t: float, x_dot: np.ndarray) -> np.ndarray:
        """At the start of the sample at ``t`` (s): whether the brakes clamp the sliders from now on
        (:func:`~pus6.hardware.safe_stop.brakes_hold`), and the plant's rate then, 0 where they do."""
        stop, actuation = self.stop, self.actuation
        self.held = stop is not None and bool(_stop.brakes_hold(
            float(t) - stop.start, stop.v0, actuation.stop_deceleration, actuation.stop_jerk, actuation.brake_delay))
        return np.zeros(6) if self.held else x_dot

    def command(self, t: float, trip_time: float | None, x: np.ndarray, x_dot: np.ndarray,
                tau: np.ndarray) -> np.ndarray:
        """The command (N) the drives take at ``t`` (s): the controller's ``tau``, or once the supervisor has
        tripped for a reason ``actuation.safe_stop`` stops for (at ``trip_time``, s; None: it has not), their
        own (:func:`~pus6.hardware.safe_stop.stop_command` from the slider positions and rates of the true
        state ``x``, ``x_dot``; 0 while the brakes hold)."""
        actuation = self.actuation
        if not actuation.stop_trigger[0] or trip_time is None:
            return tau
        d, d_dot = self.plant.inverse_kinematics(x), self.plant.slider_velocities(x, x_dot)  # as at_sample's d_dot
        if self.stop is None:  # the current loop's output at the trip (at t = 0 where it starts, DriveState.start)
            delivered = actuation.target(tau, d_dot) if self.state is None else self.state.lag
            self.stop = SafeStopState(float(trip_time), d_dot, d, np.array(x, dtype=float), delivered.copy())
        if self.held:
            return np.zeros(6)
        stop = self.stop
        return _stop.stop_command(float(t) - stop.start, stop.v0, d - stop.d0, d_dot, stop.f0, actuation.stop_stiffness,
                                  actuation.speed_limit_gain, actuation.stop_deceleration, actuation.stop_jerk)

    def divergence_reference(self, x_d: np.ndarray) -> np.ndarray:
        """The pose (m, rad) a run's divergence check compares the plant's with: the reference ``x_d`` the
        controller tracks, or once the drives' own stop began (which tracks no pose) the pose there."""
        return x_d if self.stop is None else self.stop.x0

    def at_sample(
        self, x: np.ndarray, x_dot: np.ndarray, command: np.ndarray, wrench: np.ndarray | None = None
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Net slider force (N) and :data:`ACTUATION_SIGNALS` at a sample with this command
        (the first call starts the drives, :meth:`DriveState.start`); while the brakes hold, their
        reaction to ``wrench`` (N, N m) and gravity (:meth:`holding`)."""
        if self.state is None:
            self.actuation.check_stroke(x, self.plant.inverse_kinematics(x), " at the start")
            self.state = DriveState.start(self.actuation, command, self.plant.slider_velocities(x, x_dot))
        if self.held:
            return self.holding(x, np.zeros(6) if wrench is None else wrench)
        return at_sample(self.plant, self.actuation, x, x_dot, self.state, command)

    def holding(self, x: np.ndarray, wrench: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """The brakes' reaction (N) holding the pose ``x`` at rest against ``wrench`` (N, N m) and gravity
        (:func:`~pus6.hardware.safe_stop.holding_forces`) and the signals of a held sample: no drive force,
        the reaction as ``friction``, no slider rate.

        Raises
        ------
        BrakeSlipError
            Where a slider needs more than its brake's holding force, naming it.
        """
        kernel = self.plant.kernel_data()
        forces = _stop.holding_forces(_array(x), _array(wrench), kernel.packed, kernel.exact, kernel.scale)
        leg = int(_stop.slipping_leg(forces, self.actuation.brake_force))
        if leg:
            raise BrakeSlipError(
                f"the holding brake of slider {leg} slips: it must hold {forces[leg - 1]:.6g} N at pose "
                f"{format_values(x)}, its holding force is {self.actuation.brake_force[leg - 1]:.6g} N"
            )
        state = self.state
        zero = np.zeros(6)
        signals = {
            "tau_applied": zero, "friction": forces, "d_dot": zero, "speed_limited": zero,
            "actuator_work": state.work, "friction_loss": state.loss,
        }
        return forces, signals

    def advance(
        self, x: np.ndarray, x_dot: np.ndarray, command: np.ndarray, wrench: np.ndarray, h: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """The state one sample period ``h`` (s) later under the held command (:func:`advance`); the same
        pose at rest while the brakes hold."""
        if self.state is None:
            raise RuntimeError("Drives.at_sample must be called at a sample before advance")
        if self.held:
            state, target = self.state, self.actuation.saturate(np.asarray(command, dtype=float))
            self.state = DriveState(self.actuation.lagged(state.lag, target, h), state.work, state.loss)
            return x, np.zeros(6)
        x, x_dot, self.state = advance(
            self.plant, self.actuation, x, x_dot, self.state, command, wrench, h, self.substeps
        )
        return x, x_dot
