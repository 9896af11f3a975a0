"""Figures: legends inside the figure, and no estimate line for a controller without one."""

from __future__ import annotations

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from pus6 import Mechanism
from pus6.results import plots
from pus6.scenario import load_scenario
from pus6.sim.section51 import paper_inverse_dynamics, time_grid


@pytest.fixture(scope="module")
def runs():
    base = load_scenario("paper-case2").with_overrides(duration=0.05)
    return {kind: base.run(controller=kind) for kind in ("digital-ade-nftsm", "computed-torque")}


def _legends_inside(figure) -> list[bool]:
    FigureCanvasAgg(figure)
    figure.canvas.draw()
    renderer, box = figure.canvas.get_renderer(), figure.bbox
    legends = [*figure.legends, *(ax.get_legend() for ax in figure.axes if ax.get_legend() is not None)]
    assert legends
    inside = []
    for legend in legends:
        extent = legend.get_window_extent(renderer)
        inside.append(extent.x0 >= box.x0 - 0.5 and extent.x1 <= box.x1 + 0.5 and extent.y0 >= box.y0 - 0.5
                      and extent.y1 <= box.y1 + 0.5)
    return inside


def test_no_legend_is_cut_off(runs):
    results = paper_inverse_dynamics(Mechanism.paper(), time_grid(0.2, 0.1))
    figures = {
        "one panel": plots.driving_force_figure([results[1]], "Driving force along my_motion.csv"),
        "figure 3": plots.paper_figure3(results),
        **plots.closed_loop_figures(runs["digital-ade-nftsm"], "paper-case2, digital-ade-nftsm, sampled h = 0.001 s"),
    }
    for name, figure in figures.items():
        assert all(_legends_inside(figure)), name


def _line_labels(figure) -> set[str]:
    return {line.get_label() for ax in figure.axes for line in ax.get_lines()}


def test_a_controller_without_an_estimate_draws_no_estimate_line(runs):
    with_estimate = plots.disturbance_estimate_figure(runs["digital-ade-nftsm"], "t")
    assert "Δq̂ (estimate)" in _line_labels(with_estimate)
    without = plots.disturbance_estimate_figure(runs["computed-torque"], "t")
    labels = _line_labels(without)
    assert "Δq̂ (estimate)" not in labels
    assert "Δq (true); this controller has no estimate Δq̂" in labels
    assert sum(len(ax.get_lines()) for ax in without.axes) == 6  # the true Δq alone, one per axis (no steps inside)


def _text_boxes(figure):
    """Each panel's extent with everything it draws (tick labels, labels, offset text, legend)
    and the title's, in display pixels, after drawing the figure."""
    FigureCanvasAgg(figure)
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    boxes = {f"panel {n}": ax.get_tightbbox(renderer) for n, ax in enumerate(figure.axes)}
    boxes["title"] = figure._suptitle.get_window_extent(renderer)
    return boxes


def _check_layout(name, figure):
    """Every panel's labels and legend and the title inside the figure, none overlapping another."""
    boxes = _text_boxes(figure)
    frame = figure.bbox
    for label, box in boxes.items():
        assert box.x0 >= frame.x0 - 0.5 and box.x1 <= frame.x1 + 0.5, (name, label)
        assert box.y0 >= frame.y0 - 0.5 and box.y1 <= frame.y1 + 0.5, (name, label)
    labels = list(boxes)
    for i, first in enumerate(labels):
        for second in labels[i + 1 :]:
            assert not boxes[first].overlaps(boxes[second]), (name, first, second)


def test_the_interaction_figure_cuts_nothing_off_and_is_made_only_for_child_runs(runs):
    child = load_scenario("gait-cp-7y-aan").run(duration=1.0)
    figures = plots.closed_loop_figures(child, "gait-cp-7y-aan, digital-ade-nftsm, sampled h = 0.001 s")
    assert "interaction.png" in figures and "interaction.png" not in plots.closed_loop_figures(runs["computed-torque"], "t")
    _check_layout("interaction.png", figures["interaction.png"])


@pytest.mark.parametrize("kind", ["digital-ade-nftsm", "computed-torque"])
def test_the_fixed_margins_cut_nothing_off_and_nothing_overlaps(runs, kind):
    """The closed-loop figures are placed by fixed margins (no layout engine): every panel's
    labels, offset text and legend and the title lie inside the figure, and no two of them
    overlap, for short and long runs (labels such as ``-0.00025`` and offsets such as ``1e-5``)."""
    long_run = load_scenario("paper-case1").with_overrides(duration=5.0).run(loop="compiled")
    for result in (runs[kind], long_run):
        for name, figure in plots.closed_loop_figures(result, "paper-case1, digital-ade-nftsm, sampled h = 0.001 s").items():
            _check_layout(name, figure)
