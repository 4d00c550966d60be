"""What the figures of a discrete mode beside the planar state share: a funnel panel per
mode (a course's stages, apex heights, or both) above the sagittal panel, the labels of
their colour bar and lost set, and the runs drawn in the panel of their mode.  Each mode
kind says only what differs: its views, how it draws its funnels, how they are laid out
(a row, or a grid of heights by stages) and the names of its sets."""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..errors import NavreachError
from .canvas import figure_legend, new_figure
from .colors import policy_style
from .funnel import FunnelScale, domain_limits, draw_band_colorbar, shown_bands
from .labels import check_same_state, panel_names
from .sagittal import check_sagittal, draw_sagittal

__all__ = [
    "MODE_KINDS",
    "ModeFigure",
    "figure_options",
    "draw_mode_figure",
    "draw_mode_comparison",
    "draw_mode_runs",
    "band_label_of",
    "lost_label_of",
    "HOP_STYLE",
]

#: The line style of a stride to another apex height in a funnel panel.
HOP_STYLE = (0, (3, 2))

#: The figure kinds of a result with modes.
MODE_KINDS = ("funnel", "sagittal", "both")

@dataclass(frozen=True)
class ModeFigure:
    """How a kind of mode draws its figures: everything that differs between them.

    Attributes
    ----------
    views_of
        The one-obstacle view of each mode of a result, in panel order.
    check_runs
        ``check_runs(result, runs)``: the runs checked against the result.
    draw_funnels
        ``draw_funnels(panels, result, views, runs, max_k, outlines, label_bands, scale=,
        colorbar=, ids=, row=)``: a row of funnel panels, returning the legend handles.
    band_label, lost_label
        The colour bar's and the lost set's labels for a list of results.
    panel_size
        A funnel panel's width and height, in inches.
    sagittal_height
        The sagittal panel's height, in inches.
    comparison_margin
        The height a comparison adds to its two rows of panels, in inches.
    shape
        ``shape(result)``: the rows and columns of its funnel panels, which *views_of*
        lists row by row; None for one row of every view.
    """

    views_of: Callable[[Any], list[Any]]
    check_runs: Callable[[Any, Sequence[Any]], Sequence[Any]]
    draw_funnels: Callable[..., list[Any]]
    band_label: Callable[[Sequence[Any], bool], str]
    lost_label: Callable[[Sequence[Any]], str]
    panel_size: tuple[float, float]
    sagittal_height: float
    comparison_margin: float
    shape: Callable[[Any], tuple[int, int]] | None = None

    def grid_of(self, result: Any, views: Sequence[Any]) -> tuple[int, int]:
        """The rows and columns of *result*'s funnel panels."""
        return (1, len(views)) if self.shape is None else self.shape(result)


def figure_options(kind: str | None, options: dict[str, Any]) -> tuple[str, int | None, bool, bool]:
    """*kind* (default ``both``) and ``max_k``, ``outlines`` and ``label_bands`` of *options*.

    Raises
    ------
    NavreachError
        For an unknown kind.
    TypeError
        For an unknown option.
    """
    kind = "both" if kind is None else kind
    if kind not in MODE_KINDS:
        raise NavreachError(f"unknown figure kind {kind!r}; expected one of: {', '.join(MODE_KINDS)}")
    unknown = set(options) - {"max_k", "outlines", "label_bands"}
    if unknown:
        raise TypeError(f"unknown figure options: {', '.join(sorted(unknown))}")
    return kind, options.get("max_k"), options.get("outlines", False), options.get("label_bands", True)


def draw_mode_figure(result: Any, kind: str | None, runs: Sequence[Any], options: dict[str, Any], how: ModeFigure) -> Figure:
    """A funnel panel per mode (``funnel``), the sagittal panel (``sagittal``) or both,
    the funnels above (``both``, the default), with one legend and the scenario's title.

    Raises
    ------
    NavreachError
        For an unknown kind, a *max_k* below 1 or a run that is not of *result*.
    """
    kind, max_k, outlines, label_bands = figure_options(kind, options)
    views = how.views_of(result)
    for view in views:
        shown_bands(view, max_k)
    if kind in ("sagittal", "both"):
        check_sagittal(result)
    plotted = how.check_runs(result, runs)
    rows, n = how.grid_of(result, views)
    handles: list[Any] = []
    if kind == "sagittal":
        fig = new_figure((9.0, how.sagittal_height + 1.2))
        handles += draw_sagittal(fig.add_subplot(), result, plotted, named=False)
    else:
        width, height = how.panel_size
        if kind == "both":
            fig = new_figure((width * n + 1.2, height * rows + how.sagittal_height + 0.6))
            grid = fig.add_gridspec(rows + 1, n, height_ratios=[height] * rows + [how.sagittal_height])
            panels = [fig.add_subplot(grid[r, i]) for r in range(rows) for i in range(n)]
            sagittal = fig.add_subplot(grid[rows, :])
        else:
            fig = new_figure((width * n + 1.2, height * rows + 0.9))
            panels = list(np.ravel(fig.subplots(rows, n)))
        handles += how.draw_funnels(panels, result, views, plotted, max_k, outlines, label_bands)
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


def draw_mode_comparison(first: Any, second: Any, runs: Sequence[Any], compare_runs: Sequence[Any], options: dict[str, Any], how: ModeFigure) -> Figure:
    """The mode funnels of two results with the same modes, a row each.

    Both rows share the axes (the union of the two domains' boxes) and one colour scale
    of k; each row's runs are drawn in the panels of their modes, and the rows are told
    apart as in a one-obstacle comparison (``nominal`` and ``robust``, or the scenario
    and its arithmetic).  The caller checks that the modes match.

    Raises
    ------
    NavreachError
        For different state spaces, a *max_k* below 1, or a run that is not of its row's
        result.
    """
    max_k, outlines, label_bands = options.get("max_k"), options.get("outlines", False), options.get("label_bands", True)
    views = [how.views_of(result) for result in (first, second)]
    check_same_state(views[0][0], views[1][0])
    for row in views:
        for view in row:
            shown_bands(view, max_k)
    plotted = [how.check_runs(first, runs), how.check_runs(second, compare_runs)]
    count = max(shown_bands(view, max_k) for row in views for view in row)
    (xlo, xhi, ylo, yhi), (xlo2, xhi2, ylo2, yhi2) = domain_limits(views[0][0]), domain_limits(views[1][0])
    scale = FunnelScale(count, (min(xlo, xlo2), max(xhi, xhi2), min(ylo, ylo2), max(yhi, yhi2)))
    names = panel_names(views[0][0], views[1][0])
    rows, n = how.grid_of(first, views[0])
    width, height = how.panel_size
    fig = new_figure((width * n + 1.2, 2 * rows * height + how.comparison_margin))
    grid = np.reshape(fig.subplots(2 * rows, n), (2 * rows, n))
    handles: list[Any] = []
    for r, (result, row_views, drawn, name) in enumerate(zip((first, second), views, plotted, names)):
        panels = list(grid[r * rows:(r + 1) * rows].ravel())
        handles += how.draw_funnels(panels, result, row_views, drawn, max_k, outlines, label_bands, scale=scale,
                                    colorbar=False, ids=f"navreach-{'top' if r == 0 else 'bottom'}", row=name)
    if count:
        bar = draw_band_colorbar(list(grid.ravel()), [v for row in views for v in row], count, outlines)
        bar.set_label(how.band_label([first, second], outlines))
    unique: dict[str, Any] = {}
    for handle in handles:
        if handle.get_label().startswith("lost ("):
            handle.set_label(how.lost_label([first, second]))
        unique.setdefault(handle.get_label(), handle)
    figure_legend(fig, list(unique.values()))
    a, b = first.scenario, second.scenario
    title = (f"{a.name}: {a.description}" if a.description else a.name) if a.name == b.name else f"{a.name} and {b.name}"
    fig.suptitle(textwrap.fill(title, int(11 * fig.get_figwidth())), fontsize=11)
    return fig


def draw_mode_runs(
    ax: Axes,
    runs: Sequence[Any],
    here: Hashable,
    modes_of: Callable[[Any], Sequence[Hashable]],
    hops: Callable[[Hashable, Hashable], bool],
) -> None:
    """The apex states of *runs* whose mode is *here* (the panel's), and the strides from them.

    ``modes_of(run)`` gives the mode of each apex state.  A stride that stays in the
    mode is a solid line; one to another mode for which ``hops(here, there)`` holds (to
    another apex height) is a dashed line to where the next apex lies, a hollow marker
    (that state is drawn, filled, in the panel of its own mode); any other (a leap into
    the next stage of a course) is not drawn here.  The first run is drawn on top (runs
    often share their start).
    """
    others: list[str] = []
    for index, run in enumerate(runs):
        color, marker = policy_style(run.policy, others)
        lift = (len(runs) - index) * 0.01
        X, modes = run.apex_array, list(modes_of(run))
        mine = [i for i, mode in enumerate(modes) if mode == here]
        if not mine:
            continue
        for i in mine:
            if i + 1 >= len(modes):
                continue
            stays = modes[i + 1] == here
            if not stays and not hops(here, modes[i + 1]):
                continue
            ax.plot(X[i:i + 2, 0], X[i:i + 2, 1], color=color, linewidth=1.4, zorder=4 + lift, linestyle="-" if stays else HOP_STYLE)
            if not stays:
                ax.plot(X[i + 1, 0], X[i + 1, 1], linestyle="none", marker=marker, markersize=4.5, markerfacecolor="white",
                        markeredgecolor=color, markeredgewidth=1.0, zorder=4 + lift)
        ax.plot(X[mine, 0], X[mine, 1], linestyle="none", color=color, marker=marker, markersize=4.5,
                markeredgecolor="white", markeredgewidth=0.6, zorder=4 + lift)
        if modes[0] == here:
            ax.plot(X[0, 0], X[0, 1], linestyle="none", marker="*", markersize=13, color=color,
                    markeredgecolor="black", markeredgewidth=0.7, zorder=5 + lift)


def band_label_of(results: Sequence[Any], outlines: bool, sets: tuple[str, str], steps: tuple[str, str, str]) -> str:
    """The colour bar's label of k for *results* (nominal, robust or both): the boundary
    of the nominal or robust set of *sets*, or the *steps* text (nominal, robust, both)."""
    kinds = frozenset(result.robust for result in results)
    nominal, robust = sets
    if outlines:
        return {frozenset([False]): f"k: boundary of {nominal}", frozenset([True]): f"k: boundary of {robust}"}.get(
            kinds, f"k: boundary of {nominal} (nominal) and of {robust} (robust)"
        )
    return {frozenset([False]): steps[0], frozenset([True]): steps[1]}.get(kinds, steps[2])


def lost_label_of(results: Sequence[Any], sets: tuple[str, str]) -> str:
    """The legend's label of the lost states: in none of the sets of *results*."""
    names: list[str] = []
    for result in results:
        name = sets[1] if result.robust else sets[0]
        if name not in names:
            names.append(name)
    return f"lost (in no {' / '.join(names)})"
