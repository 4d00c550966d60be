"""The figure of apex-height modes: one funnel panel per apex height, and the sagittal plane.

Mode h (apex height y_h; see :mod:`navreach.heights`) gets a funnel panel in the apex
plane like the one-height funnel (:func:`~navreach.plotting.funnel.draw_funnel`): its
minimum-step partition ``P^h_k`` in shades of blue, with one colour scale of k (strides
to the goal) and the same axes in every panel, and its ``G_h`` green and ``O_h`` red (the
LBA sets of the orbit through an apex at y_h).  Each run's apex states are drawn in the
panel of their apex height (:attr:`navreach.runs.Run.heights`): a stride that keeps the
height is a solid line within the panel, one that changes it a dashed line to where the
next apex lies (a hollow marker: that state is drawn, filled, in the panel of its own
height).  The sagittal panel draws every apex height and each flight through its own
apex (:mod:`navreach.plotting.sagittal`).
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ..errors import NavreachError
from ..heightcontrol import mode_view
from ..result import HeightResult, ReachResult
from ..runs import Run, checked_runs
from .canvas import figure_legend, new_figure
from .colors import GOAL_COLOR, LOST_COLOR, OBSTACLE_COLOR, policy_style
from .funnel import FunnelScale, domain_limits, draw_band_colorbar, draw_funnel, run_legend_handles, shown_bands
from .sagittal import check_sagittal, draw_sagittal

__all__ = ["height_panel", "draw_height_figure", "HEIGHT_KINDS"]

#: The figure kinds of apex-height modes (as for one height; there is no comparison).
HEIGHT_KINDS = ("funnel", "sagittal", "both")

#: Width and height (inches) of one apex height's funnel panel.
PANEL_SIZE = (5.2, 4.6)


def height_panel(result: HeightResult, h: int) -> ReachResult:
    """Mode *h* of *result* as a one-height result, for its funnel panel: G_h, O_h and the
    sets ``R^h_k`` and ``P^h_k`` (:func:`navreach.heightcontrol.mode_view` of h to h)."""
    return mode_view(result, h, h)


def draw_height_figure(result: HeightResult, kind: str | None, runs: Sequence[Any], options: dict[str, Any]) -> Figure:
    """The figure of apex-height modes: *kind* ``funnel`` (a panel per apex height),
    ``sagittal`` or ``both`` (the funnels above the sagittal panel, the default).

    *options* are ``max_k``, ``outlines`` and ``label_bands`` of
    :func:`~navreach.plotting.plot_funnel`, for every panel.

    Raises
    ------
    NavreachError
        For an unknown kind, a *max_k* below 1 or a run that is not of this result.
    """
    kind = "both" if kind is None else kind
    if kind not in HEIGHT_KINDS:
        raise NavreachError(f"unknown figure kind {kind!r}; expected one of: {', '.join(HEIGHT_KINDS)}")
    unknown = set(options) - {"max_k", "outlines", "label_bands"}
    if unknown:
        raise TypeError(f"unknown figure options: {', '.join(sorted(unknown))}")
    max_k, outlines, label_bands = options.get("max_k"), options.get("outlines", False), options.get("label_bands", True)
    views = [height_panel(result, h) for h in range(len(result.heights))]
    for view in views:
        shown_bands(view, max_k)
    if kind in ("sagittal", "both"):
        check_sagittal(result)
    plotted = checked_runs(result, runs)
    m = len(views)
    handles: list[Any] = []
    if kind == "sagittal":
        fig = new_figure((9.0, 4.6))
        handles += draw_sagittal(fig.add_subplot(), result, plotted, named=False)
    else:
        width, height = PANEL_SIZE
        if kind == "both":
            fig = new_figure((width * m + 1.2, height + 4.0))
            grid = fig.add_gridspec(2, m, height_ratios=[height, 3.4])
            panels = [fig.add_subplot(grid[0, h]) for h in range(m)]
            sagittal = fig.add_subplot(grid[1, :])
        else:
            fig = new_figure((width * m + 1.2, height + 0.9))
            panels = list(np.atleast_1d(fig.subplots(1, m)))
        handles += _draw_height_funnels(panels, result, views, plotted, max_k, outlines, label_bands)
        if kind == "both":
            handles += draw_sagittal(sagittal, result, plotted, named=False)
    unique: dict[str, Any] = {}
    for handle in handles:
        unique.setdefault(handle.get_label(), handle)  # runs and start appear in several panels
    figure_legend(fig, list(unique.values()))
    sc = result.scenario
    title = f"{sc.name}: {sc.description}" if sc.description else sc.name
    fig.suptitle(textwrap.fill(title, int(11 * fig.get_figwidth())), fontsize=11)
    return fig


def _draw_height_funnels(
    panels: list[Axes],
    result: HeightResult,
    views: list[ReachResult],
    runs: Sequence[Run],
    max_k: int | None,
    outlines: bool,
    label_bands: bool,
) -> list[Any]:
    """One funnel per apex height, one colour scale and the same limits; the legend handles."""
    count = max(shown_bands(view, max_k) for view in views)
    scale = FunnelScale(count, domain_limits(views[0]))
    heights = [float(y) for y in result.heights]
    for h, (ax, view) in enumerate(zip(panels, views)):
        nexts = ", ".join(f"{heights[j]:g}" for j in result.sets.transitions[h])
        title = f"apex height $y_{{{h + 1}}}$ = {heights[h]:g} m\nnext apex at {nexts} m"
        draw_funnel(ax, view, [], max_k, outlines, label_bands, named=False, scale=scale, title=title, ids=f"navreach-h{h}", draw_runs=False)
        if h:
            ax.set_ylabel("")
        _draw_height_runs(ax, runs, heights[h])
    if count:
        bar = draw_band_colorbar(panels, views, count, outlines)
        bar.set_label("k: fewest strides to the goal, any heights" if not outlines else "k: boundary of $R^h_k$")
    handles: list[Any] = [
        Patch(facecolor=GOAL_COLOR, label="$G_h$ (goal at this apex height)"),
        Patch(facecolor=OBSTACLE_COLOR, label="$O_h$ (obstacle at this apex height)"),
        Patch(facecolor=LOST_COLOR, edgecolor="0.4", linewidth=0.6, label="lost (in no $R^h_k$)"),
    ]
    handles += run_legend_handles(runs)
    if any(run.heights is not None and len(set(run.heights)) > 1 for run in runs):
        handles.append(Line2D([], [], color="0.4", linewidth=1.2, linestyle=(0, (3, 2)), marker="o", markerfacecolor="white",
                              markersize=4.5, label="stride to another apex height"))
    return handles


def _draw_height_runs(ax: Axes, runs: Sequence[Run], y: float) -> None:
    """The apex states of *runs* at apex height *y*, and the strides from them (see the
    module docstring).  The first run is drawn on top (runs often share their start)."""
    others: list[str] = []
    for index, run in enumerate(runs):
        color, marker = policy_style(run.policy, others)
        lift = (len(runs) - index) * 0.01
        X, heights = run.apex_array, run.heights or []
        mine = [i for i, here in enumerate(heights) if here == y]
        if not mine:
            continue
        for i in mine:
            if i + 1 >= len(heights):
                continue
            stays = heights[i + 1] == y
            ax.plot(X[i:i + 2, 0], X[i:i + 2, 1], color=color, linewidth=1.4, zorder=4 + lift, linestyle="-" if stays else (0, (3, 2)))
            if not stays:
                ax.plot(X[i + 1, 0], X[i + 1, 1], linestyle="none", marker=marker, markersize=4.5, markerfacecolor="white",
                        markeredgecolor=color, markeredgewidth=1.0, zorder=4 + lift)
        ax.plot(X[mine, 0], X[mine, 1], linestyle="none", color=color, marker=marker, markersize=4.5,
                markeredgecolor="white", markeredgewidth=0.6, zorder=4 + lift)
        if heights[0] == y:
            ax.plot(X[0, 0], X[0, 1], linestyle="none", marker="*", markersize=13, color=color,
                    markeredgecolor="black", markeredgewidth=0.7, zorder=5 + lift)
