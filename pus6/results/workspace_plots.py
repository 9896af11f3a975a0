"""Figures of workspace maps (:class:`pus6.sim.workspace.WorkspaceMap`), drawn without ``pyplot``.

Colour is the condition number ``kappa`` on a log scale from 1 to the map's condition limit;
poses outside the workspace get flat colours (grey: unreachable, orange: beyond the stroke,
black: beyond the condition limit); a white contour marks ``kappa`` = the warning threshold
(:data:`pus6.model.conditioning.CONDITION_WARNING`) and a cross the centre pose. Translations are
drawn in mm, angles in degrees (the files keep SI units).
"""

from __future__ import annotations

import numpy as np
from matplotlib.colors import ListedColormap, LogNorm
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ..model.conditioning import CONDITION_WARNING
from ..sim.workspace import (
    AXES,
    BEYOND_CONDITION,
    BEYOND_STROKE,
    INSIDE,
    STATUS_NAMES,
    UNREACHABLE,
    WorkspaceMap,
)

__all__ = ["workspace_figure", "OUTSIDE_COLOURS"]

#: Flat colour of each class outside the workspace.
OUTSIDE_COLOURS = {UNREACHABLE: "0.6", BEYOND_STROKE: "tab:orange", BEYOND_CONDITION: "black"}


def _scaled(axis: str, values: np.ndarray) -> tuple[np.ndarray, str]:
    """Values for drawing and the axis label: mm for translations, degrees for angles."""
    if AXES[axis] < 3:
        return 1e3 * values, f"{axis} (mm)"
    return np.degrees(values), f"{axis} (deg)"


def workspace_figure(workspace_map: WorkspaceMap) -> Figure:
    """One map: ``kappa`` (log colour scale) inside, the classes outside, the warning contour."""
    m = workspace_map.margins
    (xa, label_a), (xb, label_b) = (_scaled(a, v) for a, v in zip(workspace_map.axes, workspace_map.values))
    figure = Figure(figsize=(6.4, 5.2))
    ax = figure.add_subplot()
    inside = m.status == INSIDE
    norm = LogNorm(vmin=1.0, vmax=workspace_map.condition_limit)
    mesh = ax.pcolormesh(xa, xb, np.ma.masked_where(~inside, m.kappa), norm=norm, cmap="viridis", shading="nearest")
    figure.colorbar(mesh, ax=ax, label="condition number kappa (-), log scale")
    codes = sorted(OUTSIDE_COLOURS)
    outside = np.ma.masked_where(inside, m.status)
    ax.pcolormesh(xa, xb, outside, cmap=ListedColormap([OUTSIDE_COLOURS[c] for c in codes]),
                  vmin=codes[0] - 0.5, vmax=codes[-1] + 0.5, shading="nearest")
    kappa = np.where(inside, m.kappa, np.nan)
    if np.nanmin(kappa, initial=np.inf) < CONDITION_WARNING < np.nanmax(kappa, initial=-np.inf):
        ax.contour(xa, xb, kappa, levels=[CONDITION_WARNING], colors="white", linewidths=1.0)
    centre_a, centre_b = (_scaled(a, np.array([workspace_map.centre[AXES[a]]]))[0][0] for a in workspace_map.axes)
    ax.plot([centre_a], [centre_b], marker="+", color="red", markersize=12, linestyle="none")
    handles = [Patch(color=OUTSIDE_COLOURS[c], label=STATUS_NAMES[c]) for c in codes]
    handles.append(Patch(facecolor="none", edgecolor="white", label=f"kappa = {CONDITION_WARNING:g}"))
    ax.legend(handles=handles, loc="upper right", fontsize="small", framealpha=0.8, facecolor="0.85")
    ax.set_xlabel(label_a)
    ax.set_ylabel(label_b)
    ax.set_title(workspace_map.title)
    figure.tight_layout()
    return figure
