"""Figures of pus6 as PNG files, drawn with matplotlib's Agg renderer (no display needed).

Figures are built on :class:`matplotlib.figure.Figure` directly, without ``pyplot``: no global
backend is switched and no window can open, so the module is safe in scripts, tests and
notebooks alike. Each figure function returns a ``Figure``; :func:`save_figure` writes it.

Available figures:

* :func:`driving_force_figure`: actuator forces against time, one panel per trajectory;
  :func:`paper_figure3` and :func:`paper_figure4` are the paper's Figures 3 and 4.
* Closed loop (Section 5.2, the paper's Figures 5-8 for case 1 and 9-12 for case 2), from a
  :class:`~pus6.sim.simulation.SimulationResult`: :func:`disturbance_estimate_figure` (true
  lumped uncertainty ``dq`` and the estimate ``dq_hat``), :func:`tracking_figure` (desired
  and actual pose), :func:`tracking_error_figure` (position error in mm, angle error in
  mrad), :func:`controller_force_figure`; :func:`closed_loop_figures` makes all four, and
  :func:`interaction_figure` for a run with the child in the loop (:data:`SIGNAL_FIGURES`).
  Long runs are thinned for drawing only, keeping each bucket's minimum and maximum so
  that peaks survive (:data:`DRAW_POINTS`).

Colours follow the mirror symmetry of the mechanism: the two motors of a mirror pair
(1/2, 3/6, 4/5) share a colour, the first drawn solid and its partner dashed. In Figure 3,
the solid curve of a colour in one panel matches the dashed curve of that colour in the other.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..sim.section51 import MIRROR_MOTOR_PERMUTATION, InverseDynamicsResult
from ..sim.simulation import SimulationResult
from .folders import replace_atomically
from .interaction_metrics import ASSIST_INDEX, phase_error

__all__ = [
    "driving_force_figure",
    "paper_figure3",
    "paper_figure4",
    "save_figure",
    "motor_style",
    "disturbance_estimate_figure",
    "tracking_figure",
    "tracking_error_figure",
    "controller_force_figure",
    "closed_loop_figures",
    "closed_loop_figure_makers",
    "CLOSED_LOOP_FIGURES",
    "SIGNAL_FIGURES",
    "interaction_figure",
]

#: Size of one panel (width, height) in inches.
PANEL_SIZE = (6.0, 4.2)


def motor_style(motor: int) -> dict[str, str]:
    """Line colour and style of ``motor`` (1-6): shared colour within a mirror pair.

    Parameters
    ----------
    motor : int
        Motor number, 1-based.

    Returns
    -------
    dict
        ``color`` and ``linestyle`` keyword arguments for :meth:`matplotlib.axes.Axes.plot`.
    """
    j = motor - 1
    first_of_pairs = sorted({min(k, int(MIRROR_MOTOR_PERMUTATION[k])) for k in range(6)})
    first = min(j, int(MIRROR_MOTOR_PERMUTATION[j]))
    return {"color": f"C{first_of_pairs.index(first)}", "linestyle": "-" if j == first else "--"}


def driving_force_figure(results: Sequence[InverseDynamicsResult], title: str) -> Figure:
    """Actuator forces of motors 1-6 against time, one panel per result, side by side.

    Parameters
    ----------
    results : sequence of InverseDynamicsResult
        The motions to show, left to right.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Time in s on the horizontal axes, driving force in N on the shared vertical axis.
    """
    figure = Figure(figsize=(PANEL_SIZE[0] * len(results), PANEL_SIZE[1] + 0.6), layout="constrained")
    axes = figure.subplots(1, len(results), sharey=True, squeeze=False)[0]
    for ax, result in zip(axes, results, strict=True):
        for j in range(6):
            ax.plot(result.time, result.tau[:, j], linewidth=1.4, **motor_style(j + 1))
        ax.set_title(f"trajectory {result.label}", fontsize=10)
        ax.set_xlabel("time t (s)")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("driving force τ (N)")
    handles = [Line2D([], [], **motor_style(m)) for m in range(1, 7)]
    # One row of six entries needs two panels' width; a single panel gets two rows of three.
    columns = 6 if len(results) > 1 else 3
    figure.legend(handles, [f"motor {m}" for m in range(1, 7)], loc="outside lower center", ncols=columns)
    figure.suptitle(title)
    return figure


def paper_figure3(results: Mapping[int, InverseDynamicsResult]) -> Figure:
    """The paper's Figure 3: driving forces for the rotations (1) and (2) of Section 5.1.

    Parameters
    ----------
    results : mapping of int to InverseDynamicsResult
        Results keyed by trajectory number, as from :func:`pus6.sim.section51.paper_inverse_dynamics`.
    """
    return driving_force_figure([results[1], results[2]], "Figure 3: driving force, rotations (1) and (2)")


def paper_figure4(results: Mapping[int, InverseDynamicsResult]) -> Figure:
    """The paper's Figure 4: driving forces for the translations (3) and (4) of Section 5.1.

    Parameters
    ----------
    results : mapping of int to InverseDynamicsResult
        Results keyed by trajectory number, as from :func:`pus6.sim.section51.paper_inverse_dynamics`.
    """
    return driving_force_figure([results[3], results[4]], "Figure 4: driving force, translations (3) and (4)")


def save_figure(figure: Figure, path: str | Path, dpi: int = 150) -> Path:
    """Write ``figure`` as a PNG file (the format follows the suffix of ``path``).

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        The figure to write.
    path : str or pathlib.Path
        Output file; its folder must exist.
    dpi : int
        Resolution (dots per inch).

    Returns
    -------
    pathlib.Path
        The path written: complete, or (if writing fails or is interrupted) not there or as it was
        before.
    """
    path = Path(path)
    # zlib level 1 instead of Pillow's 6: a fifth less time for the figures of a run, files 14 % larger.
    options = {"pil_kwargs": {"compress_level": 1}} if path.suffix.lower() == ".png" else {}
    # Written beside it and renamed: an interrupted write (a second Ctrl+C) leaves no truncated file.
    file_format = path.suffix.lstrip(".").lower() or "png"
    replace_atomically(path, lambda partial: figure.savefig(partial, dpi=dpi, format=file_format, **options))
    return path


# ---------------------------------------------------------------------- closed loop
#: Most points drawn per curve; longer signals are thinned to bucket minima and maxima.
DRAW_POINTS = 4000

#: Pose axes: symbol and unit of the pose, of its rate and of its acceleration.
_AXES = (
    ("p_x", "m", "m/s²"),
    ("p_y", "m", "m/s²"),
    ("p_z", "m", "m/s²"),
    ("α", "rad", "rad/s²"),
    ("β", "rad", "rad/s²"),
    ("γ", "rad", "rad/s²"),
)


def thin(time: np.ndarray, values: np.ndarray, limit: int = DRAW_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """At most about ``limit`` points of one curve, keeping each bucket's minimum and maximum.

    The samples are cut into ``limit // 2`` buckets of equal length (the last may be shorter);
    each keeps its smallest and largest value (a NaN counts as both), in time order, so that
    every peak and the envelope of a fast oscillation survive. The first and last samples are
    always kept.

    Parameters
    ----------
    time, values : numpy.ndarray, shape (N,)
        The curve.
    limit : int
        Target number of points (>= 2).

    Returns
    -------
    time, values : numpy.ndarray
        The curve itself if ``N <= limit``, else the time-ordered bucket extrema.
    """
    n = time.size
    if n <= limit:
        return time, values
    size = -(-n // max(1, limit // 2))  # bucket length, rounded up
    full = n // size
    starts = np.arange(0, n, size)
    blocks = values[: full * size].reshape(full, size)
    picked = [starts[:full] + np.argmin(blocks, axis=1), starts[:full] + np.argmax(blocks, axis=1), [0, n - 1]]
    if full * size < n:
        tail = values[full * size :]
        picked.append(full * size + np.array([np.argmin(tail), np.argmax(tail)]))
    index = np.unique(np.concatenate(picked))
    return time[index], values[index]


def _plot(ax: Axes, time: np.ndarray, values: np.ndarray, **style) -> None:
    ax.plot(*thin(time, values), linewidth=1.1, **style)


def _mark_steps(ax: Axes, step_times: Sequence[float]) -> None:
    for t in step_times:
        ax.axvline(t, color="0.5", linestyle=":", linewidth=0.9)


#: Margins of the closed-loop figures (inches): left (y tick labels and label), right, bottom
#: (x tick labels and label), top (title and the top panels' offset text), and the gaps between
#: columns (the right column's y tick labels and label) and between rows (offset texts).
_MARGINS = {"left": 0.95, "right": 0.2, "bottom": 0.6, "top": 0.75, "column_gap": 1.05, "row_gap": 0.3}


def _panel_grid(size: tuple[float, float], rows: int, columns: int) -> tuple[Figure, np.ndarray]:
    """A figure of ``rows`` x ``columns`` panels sharing their time axis, placed by the fixed
    :data:`_MARGINS` instead of a layout engine.

    matplotlib's constrained layout measures every label in two extra drawing passes: a third
    of the time of writing a run's figures. Fixed margins in inches fit the labels these figures
    have (``tests/test_plot_layout.py`` checks that nothing is cut off or overlaps).
    """
    width, height = size
    m = _MARGINS
    panel_width = (width - m["left"] - m["right"] - (columns - 1) * m["column_gap"]) / columns
    panel_height = (height - m["bottom"] - m["top"] - (rows - 1) * m["row_gap"]) / rows
    figure = Figure(figsize=size)
    axes = figure.subplots(
        rows, columns, sharex=True, squeeze=False,
        gridspec_kw={
            "left": m["left"] / width, "right": 1.0 - m["right"] / width,
            "bottom": m["bottom"] / height, "top": 1.0 - m["top"] / height,
            "wspace": m["column_gap"] / panel_width, "hspace": m["row_gap"] / panel_height,
        },
    )
    return figure, axes


def _suptitle(figure: Figure, title: str) -> None:
    """The title, centred in the top margin."""
    figure.suptitle(title, y=1.0 - 0.3 * _MARGINS["top"] / figure.get_figheight(), va="center")


def _legend_above(ax: Axes, columns: int) -> None:
    """The panel's legend in one row above its top right corner, clear of the curves (a fixed
    place: matplotlib's ``loc="best"`` tests every candidate place against every point drawn)."""
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=8, ncols=columns, frameon=False,
              borderaxespad=0.1, borderpad=0.1, handlelength=2.5)


def _pose_panels(title: str) -> tuple[Figure, np.ndarray]:
    figure, axes = _panel_grid((11.0, 8.0), 3, 2)
    axes = axes.T.ravel()  # left column positions, right column angles
    for ax in axes:
        ax.grid(True, alpha=0.3)
    for ax in axes[[2, 5]]:
        ax.set_xlabel("time t (s)")
    _suptitle(figure, title)
    return figure, axes


def _comparison_panels(
    result: SimulationResult,
    title: str,
    step_times: Sequence[float],
    reference: tuple[str, str, dict[str, str]],
    measured: tuple[str, str, dict[str, str]] | None,
    ylabel: Callable[[str, str, str], str],
) -> Figure:
    """One panel per pose axis with two signals of ``result`` drawn over each other.

    ``reference`` and ``measured`` are ``(signal name, legend label, line style)``
    (``measured`` None: the reference alone);
    ``ylabel(symbol, unit, rate unit)`` gives each panel's axis label from :data:`_AXES`.
    """
    figure, axes = _pose_panels(title)
    for j, ax in enumerate(axes):
        for name, label, style in (reference, measured) if measured is not None else (reference,):
            _plot(ax, result.time, result.signals[name][:, j], label=label, **style)
        _mark_steps(ax, step_times)
        ax.set_ylabel(ylabel(*_AXES[j]))
    _legend_above(axes[0], 2)
    return figure


def disturbance_estimate_figure(result: SimulationResult, title: str, step_times: Sequence[float] = ()) -> Figure:
    """True lumped uncertainty ``dq`` (Eq. 31) and the controller's estimate ``dq_hat``, per
    pose axis (the paper's Figures 5 and 9). A controller without an estimator (its
    ``dq_hat`` is zero throughout) gets no estimate line, and the legend says so.

    Parameters
    ----------
    result : SimulationResult
        The run.
    title : str
        Figure title.
    step_times : sequence of float
        Disturbance step times (s), drawn as dotted vertical lines.
    """
    has_estimate = bool(np.any(result.signals["dq_hat"]))
    return _comparison_panels(
        result,
        title,
        step_times,
        ("dq", "Δq (true)" if has_estimate else "Δq (true); this controller has no estimate Δq̂", {"color": "C0"}),
        ("dq_hat", "Δq̂ (estimate)", {"color": "C3", "linestyle": "--"}) if has_estimate else None,
        lambda symbol, _, acceleration: f"Δq, {symbol} axis ({acceleration})",
    )


def tracking_figure(result: SimulationResult, title: str, step_times: Sequence[float] = ()) -> Figure:
    """Desired pose ``x_d`` and actual pose ``x`` per axis (the paper's Figures 6 and 10)."""
    return _comparison_panels(
        result,
        title,
        step_times,
        ("x_d", "desired", {"color": "0.2"}),
        ("x", "actual", {"color": "C1", "linestyle": "--"}),
        lambda symbol, unit, _: f"{symbol} ({unit})",
    )


def tracking_error_figure(result: SimulationResult, title: str, step_times: Sequence[float] = ()) -> Figure:
    """Tracking error ``x - x_d``: positions in mm, angles in mrad (the paper's Figures 7 and 11)."""
    figure, axes = _panel_grid((11.0, 6.5), 2, 1)
    axes = axes[:, 0]
    error = result.signals["x"] - result.signals["x_d"]
    for ax, columns, unit, kind in ((axes[0], range(3), "mm", "position"), (axes[1], range(3, 6), "mrad", "angle")):
        for j in columns:
            _plot(ax, result.time, 1e3 * error[:, j], color=f"C{j % 3}", label=f"{_AXES[j][0]}")
        _mark_steps(ax, step_times)
        ax.set_ylabel(f"{kind} error ({unit})")
        ax.grid(True, alpha=0.3)
        _legend_above(ax, 3)
    axes[1].set_xlabel("time t (s)")
    _suptitle(figure, title)
    return figure


def controller_force_figure(result: SimulationResult, title: str, step_times: Sequence[float] = ()) -> Figure:
    """Actuator forces ``tau`` of motors 1-6 (the paper's Figures 8 and 12)."""
    figure, axes = _panel_grid((11.0, 5.0), 1, 1)
    ax = axes[0, 0]
    for j in range(6):
        _plot(ax, result.time, result.signals["tau"][:, j], label=f"motor {j + 1}", **motor_style(j + 1))
    _mark_steps(ax, step_times)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("actuator force τ (N)")
    ax.grid(True, alpha=0.3)
    _legend_above(ax, 6)
    _suptitle(figure, title)
    return figure


def interaction_figure(result: SimulationResult, title: str, step_times: Sequence[float] = ()) -> Figure:
    """The child in the loop (docs/assistance.md): the interaction force on the child, the child's pelvis
    against the same child alone (mm, deg), the assist-as-needed gain and the robot's phase error."""
    figure, axes = _panel_grid((11.0, 7.0), 2, 2)
    s, t = result.signals, result.time
    force, moved = s["f_int"], s["y"] - s["y_free"]
    ax = axes[0, 0]
    for j, axis in enumerate("xyz"):
        _plot(ax, t, force[:, j], label=f"f_{axis}", color=f"C{j}")
    _plot(ax, t, np.linalg.norm(force[:, :3], axis=1), label="|f|", color="k")
    ax.set_ylabel("interaction force on the child (N)")
    ax = axes[0, 1]
    for j, axis in enumerate(("tilt", "rotation", "obliquity")):
        _plot(ax, t, force[:, 3 + j], label=axis, color=f"C{j}")
    ax.set_ylabel("interaction moment (N m)")
    ax = axes[1, 0]
    for j, axis in enumerate("xyz"):
        _plot(ax, t, 1e3 * moved[:, j], label=f"{axis} mm", color=f"C{j}")
    for j, axis in enumerate(("tilt", "rot.", "obl.")):
        _plot(ax, t, np.degrees(moved[:, 3 + j]), label=f"{axis} °", color=f"C{j}", linestyle="--")
    ax.set_ylabel("pelvis minus the child alone")
    ax = axes[1, 1]
    _plot(ax, t, s["assist"][:, ASSIST_INDEX["gain"]], label="assistance gain g", color="C3")
    _plot(ax, t, 100 * phase_error(s["assist"]), label="robot - child phase (% of cycle)", color="C4")
    ax.set_ylabel("gain (-), phase error (%)")
    for ax in axes.ravel():
        _mark_steps(ax, step_times)
        ax.grid(True, alpha=0.3)
        _legend_above(ax, 6)
    for ax in axes[1]:
        ax.set_xlabel("time t (s)")
    _suptitle(figure, title)
    return figure


#: The closed-loop figures by PNG file name: the function that draws it and what it shows.
CLOSED_LOOP_FIGURES: dict[str, tuple[Callable[..., Figure], str]] = {
    "disturbance-estimate.png": (disturbance_estimate_figure, "lumped uncertainty Δq and estimate Δq̂"),
    "trajectory.png": (tracking_figure, "desired and actual pose"),
    "tracking-error.png": (tracking_error_figure, "tracking error"),
    "forces.png": (controller_force_figure, "actuator forces"),
}
#: Figures of runs that record a signal: PNG file name to (the function, what it shows, the signal).
SIGNAL_FIGURES: dict[str, tuple[Callable[..., Figure], str, str]] = {
    "interaction.png": (interaction_figure, "the child in the loop", "f_int"),
}


def closed_loop_figure_makers(
    result: SimulationResult, title: str, step_times: Sequence[float] = ()
) -> dict[str, Callable[[], Figure]]:
    """The four closed-loop figures (:data:`CLOSED_LOOP_FIGURES`), and those of :data:`SIGNAL_FIGURES` whose
    signal the run recorded, by PNG file name, titled
    ``"<title>: <what>"``, each as a function of no arguments that draws it (so that the
    process that writes a figure draws it, :mod:`pus6.results.figure_writer`): two six-panel figures,
    then the two-panel and the one-panel one, so that every other one makes an even split."""
    makers = {
        name: functools.partial(make, result, f"{title}: {what}", step_times)
        for name, (make, what) in CLOSED_LOOP_FIGURES.items()
    }
    for name, (make, what, signal) in SIGNAL_FIGURES.items():
        if signal in result.signals:
            makers[name] = functools.partial(make, result, f"{title}: {what}", step_times)
    return makers


def closed_loop_figures(result: SimulationResult, title: str, step_times: Sequence[float] = ()) -> dict[str, Figure]:
    """The four closed-loop figures drawn (:func:`closed_loop_figure_makers`)."""
    return {name: make() for name, make in closed_loop_figure_makers(result, title, step_times).items()}
