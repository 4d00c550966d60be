"""What the figures of a discrete mode beside the planar state share: a funnel panel per
mode (a course's stages, apex heights) above the sagittal panel, and the labels of their
colour bar and lost set.  Each mode kind says only what differs: its views, how it draws
its row of funnels and the names of its sets."""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..errors import NavreachError
from .canvas import figure_legend, new_figure
from .funnel import FunnelScale, domain_limits, draw_band_colorbar, shown_bands
from .labels import check_same_state, panel_names
from .sagittal import check_sagittal, draw_sagittal

__all__ = ["MODE_KINDS", "ModeFigure", "figure_options", "draw_mode_figure", "draw_mode_comparison", "band_label_of", "lost_label_of"]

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
    """

    views_of: Callable[[Any], list[Any]]
    check_runs: Callable[[Any, Sequence[Any]], Sequence[Any]]
    draw_funnels: Callable[..., list[Any]]
    band_label: Callable[[Sequence[Any], bool], str]
    lost_label: Callable[[Sequence[Any]], str]
    panel_size: tuple[float, float]
    sagittal_height: float
    comparison_margin: float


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
    n = len(views)
    handles: list[Any] = []
    if kind == "sagittal":
        fig = new_figure((9.0, how.sagittal_height + 1.2))
        handles += draw_sagittal(fig.add_subplot(), result, plotted, named=False)
    else:
        width, height = how.panel_size
        if kind == "both":
            fig = new_figure((width * n + 1.2, height + how.sagittal_height + 0.6))
            grid = fig.add_gridspec(2, n, height_ratios=[height, how.sagittal_height])
            panels = [fig.add_subplot(grid[0, i]) for i in range(n)]
            sagittal = fig.add_subplot(grid[1, :])
        else:
            fig = new_figure((width * n + 1.2, height + 0.9))
            panels = list(np.atleast_1d(fig.subplots(1, n)))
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
    n = len(views[0])
    width, height = how.panel_size
    fig = new_figure((width * n + 1.2, 2 * height + how.comparison_margin))
    grid = np.atleast_2d(fig.subplots(2, n))
    handles: list[Any] = []
    for r, (result, row_views, drawn, name) in enumerate(zip((first, second), views, plotted, names)):
        handles += how.draw_funnels(list(grid[r]), result, row_views, drawn, max_k, outlines, label_bands, scale=scale,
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
