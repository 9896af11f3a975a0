"""The signals the charts can show, computed from a run's recorded columns.

:func:`chart_signals` lists the :class:`ChartSignal` entries a run supports: only those whose
columns are in its results (the position and angle errors and ``|e_p|`` from ``x`` and
``x_d``; the true and estimated disturbance ``Δq`` vs ``Δq̂`` per axis from ``dq`` and
``dq_hat``; the sliding variable ``s``; the actuator forces ``tau`` with the force limit; the
slider stroke ``d`` with the stroke limits and the slider speed (its time derivative) with the
speed limit; the conditioning when a ``condition`` or ``kappa`` column exists; and any other
recorded column as it is). Values are full resolution; the panel decimates them for display.
:func:`display_unit` picks the unit prefix a chart is drawn in.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from .recording import Run

__all__ = ["ChartSignal", "chart_signals", "display_unit", "axis_names"]

POSITION_AXES = ("x", "y", "z")
ANGLE_AXES = ("alpha", "beta", "gamma")
#: Clinical names of the axes for gait runs (docs/conventions.md).
CLINICAL_POSITION_AXES = ("lateral", "vertical", "anteroposterior")
CLINICAL_ANGLE_AXES = ("tilt", "rotation", "obliquity")
_CONDITION_COLUMNS = ("condition", "kappa", "jacobian_condition")
_KNOWN = {"x", "x_dot", "x_d", "x_d_dot", "x_d_ddot", "d", "tau", "dq_hat", "dq", "wrench", "s", *_CONDITION_COLUMNS}


@dataclasses.dataclass(frozen=True)
class ChartSignal:
    """One choice of the charts' signal chooser.

    Attributes
    ----------
    title : str
        Shown in the chooser and as the chart title.
    unit : str
        SI unit of the values (``"m"``, ``"rad"``, ``"N"``, ...).
    labels : tuple of str
        One per series.
    values : callable
        ``values(run)`` -> (N, len(labels)) array, full resolution (SI units).
    limits : tuple of (str, float)
        Horizontal lines (label, value in ``unit``), e.g. a force limit.
    """

    title: str
    unit: str
    labels: tuple[str, ...]
    values: Callable[[Run], np.ndarray]
    limits: tuple[tuple[str, float], ...] = ()


def axis_names(gait: bool) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Names of the position and angle axes: clinical for gait runs, else ``x``... ``gamma``."""
    return (CLINICAL_POSITION_AXES, CLINICAL_ANGLE_AXES) if gait else (POSITION_AXES, ANGLE_AXES)


def _error(run: Run, axes: slice = slice(None)) -> np.ndarray:
    """``x - x_d`` of the pose components ``axes`` (m, rad), (N, k): only those are computed, so a
    chart of the position error of a 600-s run holds 14 MB, not 29 MB."""
    snapshot = run.recording.snapshot()
    return snapshot.x[:, axes] - snapshot.x_d[:, axes]


def _limit_pair(name: str, value: object) -> tuple[tuple[str, float], ...]:
    """``(+limit, -limit)`` lines for a positive number or the largest of a list; none otherwise."""
    values = np.atleast_1d(np.asarray(value if value is not None else [], dtype=float))
    values = values[np.isfinite(values)]
    if not values.size:
        return ()
    limit = float(values.max())
    return ((f"+{name}", limit), (f"-{name}", -limit))


def chart_signals(run: Run, gait: bool = False) -> dict[str, ChartSignal]:
    """The chart signals a run supports, by title, in the chooser's order.

    Parameters
    ----------
    run : Run
        The run (its recording's :attr:`~viewer.recording.Recording.available` columns decide).
    gait : bool
        Name the axes clinically (lateral ... obliquity).
    """
    available = set(run.recording.available)
    positions, angles = axis_names(gait)
    axes = (*positions, *angles)
    params = run.mechanism.params
    out = [
        ChartSignal("position error", "m", positions, lambda r: _error(r, slice(0, 3))),
        ChartSignal("angle error", "rad", angles, lambda r: _error(r, slice(3, 6))),
        ChartSignal("|e_p|", "m", ("|e_p|",), lambda r: np.linalg.norm(_error(r, slice(0, 3)), axis=1)[:, None]),
    ]
    if {"dq", "dq_hat"} <= available:
        for k, axis in enumerate(axes):
            unit = "m/s^2" if k < 3 else "rad/s^2"
            out.append(
                ChartSignal(
                    f"Δq vs Δq̂ {axis}",
                    unit,
                    ("Δq", "Δq̂"),
                    lambda r, k=k: np.column_stack([r.recording.signal(name)[:, k] for name in ("dq", "dq_hat")]),
                )
            )
    if "s" in available:
        out.append(ChartSignal("sliding variable s", "m, rad", axes, lambda r: r.recording.signal("s")))
    force_limit = run.metrics.get("force_limit_N")
    if force_limit is None and run.scenario is not None:
        force_limit = run.scenario.force_limit
    legs = tuple(f"leg {i}" for i in range(1, 7))
    out.append(
        ChartSignal(
            "actuator forces", "N", legs, lambda r: r.recording.snapshot().tau, _limit_pair("limit", force_limit)
        )
    )
    if "d" in available:
        strokes = tuple(
            (label, float(value))
            for label, value in (("stroke min", params.stroke_min), ("stroke max", params.stroke_max))
            if np.isfinite(value)
        )
        out.append(ChartSignal("slider stroke d", "m", legs, lambda r: r.recording.signal("d"), strokes))
        out.append(
            ChartSignal(
                "slider speed",
                "m/s",
                legs,
                lambda r: np.gradient(r.recording.signal("d"), r.recording.snapshot().time, axis=0),
                _limit_pair("limit", run.metrics.get("slider_speed_limit_m_s")),
            )
        )
    for name in _CONDITION_COLUMNS:
        if name in available:
            out.append(ChartSignal("conditioning κ", "", (name,), lambda r, name=name: r.recording.signal(name)))
    for name in sorted(available - _KNOWN):
        out.append(ChartSignal(f"signal {name}", "", (name,), lambda r, name=name: r.recording.signal(name)))
    return {signal.title: signal for signal in out}


_SCALED_UNITS = ("m", "rad", "m/s", "m/s^2", "rad/s^2")
_PREFIX = ((1.0, ""), (1e-3, "m"), (1e-6, "µ"), (1e-9, "n"))


def display_unit(unit: str, largest: float) -> tuple[float, str]:
    """The factor to multiply values by and the unit to show them in, for a chart whose
    largest absolute value is ``largest`` (in ``unit``): e.g. ``("m", 3e-4)`` -> ``(1e6, "µm")``."""
    if unit not in _SCALED_UNITS or not np.isfinite(largest) or largest <= 0:
        return 1.0, unit
    factor, prefix = next(((f, p) for f, p in _PREFIX if largest >= f), _PREFIX[-1])
    return 1.0 / factor, prefix + unit
