"""What a closed loop records: the signals, the result of a run and the preallocated recorder.

Shared by the three closed loops: the Python loop (:func:`pus6.sim.simulation.simulate`), the
compiled loop (:mod:`pus6.sim.compiled`) and the FMU master (:mod:`pus6.fmi`). Each records one
row per sample into a :class:`Recorder` (which passes each sample to an optional observer and
polls an optional stop request between samples) and ends with its :meth:`Recorder.result`;
:func:`check_divergence` is their common test of a pose error beyond the divergence limit.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Literal

import numpy as np

from ..control import Controller, ControllerOutput, Reference, lumped_uncertainty
from ..errors import Pus6Error
from ..hardware.actuation import ACTUATION_SIGNALS, Drives, sample_uncertainty
from ..interaction.coupled import CHILD_SIGNALS
from ..model.mechanism import Conditioning, Mechanism
from ..safety import SupervisorEvent
from ..tables import indexed_names
from .interrupt import interrupted_reason

__all__ = [
    "SimulationResult", "Recorder", "check_divergence", "Mode", "Loop", "Disturbance", "Progress", "Observer",
    "SIGNALS", "MEASURED_SIGNALS", "DIVERGENCE_LIMIT", "record_sample",
]

Mode = Literal["continuous", "sampled"]
#: Which implementation runs a sampled run (:mod:`pus6.sim.compiled`).
Loop = Literal["auto", "python", "compiled"]
Disturbance = Callable[[float], np.ndarray]
Progress = Callable[[float], None]
#: Called once per recorded sample with its time (s) and its values (each (6,), :data:`SIGNALS`).
Observer = Callable[[float, Mapping[str, np.ndarray]], None]

#: Recorded vector signals (each (N, 6)), in CSV column order, with their units.
SIGNALS: dict[str, str] = {
    "x": "pose (m, rad)",
    "x_dot": "pose rate (m/s, rad/s)",
    "x_d": "desired pose (m, rad)",
    "x_d_dot": "desired pose rate (m/s, rad/s)",
    "x_d_ddot": "desired pose acceleration (m/s^2, rad/s^2)",
    "d": "slider positions (m)",
    "tau": "actuator forces (N)",
    "dq_hat": "estimated lumped uncertainty (m/s^2, rad/s^2)",
    "dq": "true lumped uncertainty, Eq. 31 (m/s^2, rad/s^2)",
    "wrench": "external force (N) and moment (N m) at P, world frame",
    "s": "sliding variable (m, rad)",
}

#: Recorded besides :data:`SIGNALS` when the controller sees encoders (``sensing``, not ideal):
#: what it was given, so that an error splits into tracking (``x_meas - x_d``) and sensing
#: (``x_meas - x``).
MEASURED_SIGNALS: dict[str, str] = {
    "x_meas": "pose the controller used (m, rad)",
    "x_dot_meas": "pose rate the controller used (m/s, rad/s)",
}

#: Default pose-error bound (m or rad) beyond which a run counts as diverged.
DIVERGENCE_LIMIT = 0.1


@dataclasses.dataclass
class SimulationResult:
    """Recorded closed-loop signals, one row per sample.

    Attributes
    ----------
    time : numpy.ndarray, shape (N,)
        Sample times (s).
    signals : dict of str to numpy.ndarray
        Each entry of :data:`SIGNALS`, shape (N, 6); with realistic sensing also those of
        :data:`MEASURED_SIGNALS`.
    mode : str
        ``"continuous"`` or ``"sampled"``.
    step : float
        Sampling period ``h`` (sampled) or recording step (continuous) (s).
    controller : str
        ``repr`` of the controller.
    stable : bool
        False if the run stopped early (see :attr:`failure`).
    failure : str
        Why the run stopped early; empty when it completed.
    max_condition, max_condition_time : float or None
        The largest condition number ``kappa`` (-, :mod:`pus6.model.conditioning`) of the plant's
        pose over the samples (including a pose that stopped the run) and the time (s) of that
        sample (for a pose met between two records in continuous mode, of the last record); None
        when not recorded (e.g. by a co-simulation master).
    near_singular_samples : int or None
        Samples whose ``kappa`` exceeded the plant's warning threshold (``condition_warning``).
    supervised : bool
        Whether the controller ran under the safety supervisor (:mod:`pus6.safety`).
    supervisor_event : SupervisorEvent or None
        Why and when the supervisor tripped and braked to rest; None if it did not (a trip is
        not a failure: the run goes on, tracking the stop). The recorded ``x_d`` signals are
        the reference the controller tracked, the stopping reference after a trip.
    loop : str
        ``"python"`` or ``"compiled"``: the loop that ran (:func:`simulate`'s ``loop``); empty
        when not known (e.g. a co-simulation master or a results folder read back).
    loop_kernels : str
        The compiled loop's dynamics: ``"generated C"`` (:mod:`pus6._native.kernels`) or
        ``"numba"`` (where no C compiler is at hand); empty for the Python loop.
    wall_time_s : float or None
        Wall-clock time (s) of the simulation itself (no writing, no metrics).
    """

    time: np.ndarray
    signals: dict[str, np.ndarray]
    mode: str
    step: float
    controller: str
    stable: bool = True
    failure: str = ""
    max_condition: float | None = None
    max_condition_time: float | None = None
    near_singular_samples: int | None = None
    supervised: bool = False
    supervisor_event: SupervisorEvent | None = None
    loop: str = ""
    loop_kernels: str = ""
    wall_time_s: float | None = None

    def __getattr__(self, name: str) -> np.ndarray:
        signals = self.__dict__.get("signals", {})
        if name in signals:
            return signals[name]
        raise AttributeError(name)

    def columns(self) -> dict[str, np.ndarray]:
        """Columns for a CSV table: ``time``, then ``x[1]`` ... ``s[6]`` (see :mod:`pus6.tables`)."""
        out = {"time": self.time}
        optional = (*MEASURED_SIGNALS, *ACTUATION_SIGNALS, *CHILD_SIGNALS)
        for name in (*SIGNALS, *(name for name in optional if name in self.signals)):
            for j, column in enumerate(indexed_names(name)):
                out[column] = self.signals[name][:, j]
        return out


class Recorder:
    """Preallocated storage for the recorded signals; passes each sample to an optional observer.

    Parameters
    ----------
    n : int
        Samples to hold.
    observer : callable, optional
        Called with each sample added (:data:`Observer`).
    stop : callable, optional
        The stop request polled by :meth:`interrupted` (:mod:`pus6.sim.interrupt`).
    measured, actuated, child : bool
        Hold :data:`MEASURED_SIGNALS`, the drives' signals and the child's
        (:data:`pus6.interaction.coupled.CHILD_SIGNALS`) besides :data:`SIGNALS`.
    storage : mapping of str to numpy.ndarray, optional
        Arrays of shape (n, 6) to record into instead of new ones, by signal name: the FMU
        master's views of the rows its FMUs write in place (:mod:`pus6.fmi.master`). Such a loop
        computes no condition number: :attr:`SimulationResult.near_singular_samples` is None.

    Attributes
    ----------
    signals : dict of str to numpy.ndarray
        The recorded signals, each (n, 6), by name.
    block : numpy.ndarray or None
        Without ``storage``: one array (number of signals, n, 6) of which :attr:`signals` are the
        rows, in their order (what the compiled loop, :mod:`pus6.sim.compiled`, writes into).
    """

    def __init__(
        self,
        n: int,
        observer: Observer | None = None,
        stop: Callable[[], bool] | None = None,
        measured: bool = False,
        actuated: bool = False,
        storage: Mapping[str, np.ndarray] | None = None,
        child: bool = False,
    ) -> None:
        self.time = np.full(n, np.nan)
        if storage is None:
            names = (*SIGNALS, *(MEASURED_SIGNALS if measured else ()), *(ACTUATION_SIGNALS if actuated else ()),
                     *(CHILD_SIGNALS if child else ()))
            self.block: np.ndarray | None = np.full((len(names), n, 6), np.nan)
            self.signals = {name: self.block[i] for i, name in enumerate(names)}
        else:
            self.block = None
            self.signals = dict(storage)
        self.count = 0
        self.observer = observer
        self.stop = stop
        self.max_condition: float | None = None
        self.max_condition_time: float | None = None
        self.near_singular: int | None = 0 if storage is None else None

    def note_condition(self, t: float, report: Conditioning) -> None:
        """Keep the worst condition number and count the near-singular samples."""
        kappa = report.condition
        if self.max_condition is None or not kappa <= self.max_condition:  # NaN (unreachable) counts as worst
            self.max_condition, self.max_condition_time = kappa, t
        self.near_singular += report.status != 0

    def note_stop(self, exc: Pus6Error) -> None:
        """Keep the condition number of a pose beyond the limit met between two records."""
        kappa = getattr(exc, "condition", None)
        if kappa is not None and (self.max_condition is None or not kappa <= self.max_condition):
            self.max_condition = kappa

    def interrupted(self) -> str:
        """The failure text if a stop was requested (:mod:`pus6.sim.interrupt`), else ``""``."""
        if self.stop is None or not self.stop():
            return ""
        return interrupted_reason(float(self.time[self.count - 1]) if self.count else None)

    def add(self, t: float, **values: np.ndarray) -> None:
        k = self.count
        self.time[k] = t
        for name, value in values.items():
            self.signals[name][k] = value
        self.count += 1
        if self.observer is not None:
            self.observer(t, {name: arr[k] for name, arr in self.signals.items()})

    def result(self, mode: str, step: float, controller: Controller, failure: str) -> SimulationResult:
        n = self.count
        return SimulationResult(
            time=self.time[:n].copy(),
            signals={name: arr[:n].copy() for name, arr in self.signals.items()},
            mode=mode,
            step=step,
            controller=repr(controller),
            stable=not failure,
            failure=failure,
            max_condition=self.max_condition,
            max_condition_time=self.max_condition_time,
            near_singular_samples=self.near_singular,
        )



def check_divergence(t: float, x: np.ndarray, x_d: np.ndarray, limit: float) -> str:
    error = np.abs(x - x_d)
    if not np.isfinite(x).all():
        return f"state became non-finite at t = {t:.6g} s"
    if error.max() > limit:
        axis = int(np.argmax(error)) + 1
        return f"pose error {error.max():.3g} on axis {axis} exceeded the divergence limit {limit} at t = {t:.6g} s"
    return ""


def record_sample(
    recorder: Recorder,
    plant: Mechanism,
    controller: Controller,
    t: float,
    x: np.ndarray,
    x_dot: np.ndarray,
    ref: Reference,
    out: ControllerOutput,
    wrench: np.ndarray,
    drives: Drives | None = None,
    **measured: np.ndarray,
) -> None:
    """Record sample ``t`` (s) of a run: the condition number, the plant's acceleration under the held
    forces (through the drives where there are some) and ``wrench``, the lumped uncertainty, and the
    signals; ``measured`` holds further recorded signals by name."""
    recorder.note_condition(t, plant.conditioning(x))
    if drives is None:
        x_ddot = plant.forward_dynamics(x, x_dot, out.tau, wrench)
        dq = lumped_uncertainty(plant, controller.model, x, x_dot, x_ddot, wrench)
    else:  # the plant feels the drives' net force; dq holds what the controller must compensate
        applied, actuation_signals = drives.at_sample(x, x_dot, out.tau, wrench)
        _, dq = sample_uncertainty(plant, controller.model, x, x_dot, applied, out.tau, wrench)
        measured = {**measured, **actuation_signals}
    recorder.add(
        t,
        x=x,
        x_dot=x_dot,
        x_d=ref.x_d,
        x_d_dot=ref.x_d_dot,
        x_d_ddot=ref.x_d_ddot,
        d=plant.inverse_kinematics(x),
        tau=out.tau,
        dq_hat=out.dq_hat,
        dq=dq,
        wrench=wrench,
        s=out.s,
        **measured,
    )
