"""What the figures of a discrete mode beside the planar state share: a funnel panel per
mode (a course's stages, apex heights) above the sagittal panel, and the labels of their
colour bar and lost set.  Each mode kind says only what differs: its views, how it draws
its row of funnels and the names of its sets."""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..errors import NavreachError
from .canvas import figure_legend, new_figure
from .funnel import shown_bands
from .sagittal import check_sagittal, draw_sagittal

__all__ = ["MODE_KINDS", "figure_options", "draw_mode_figure", "band_label_of", "lost_label_of"]

#: The figure kinds of a result with modes.
MODE_KINDS = ("funnel", "sagittal", "both")

#: ``draw_funnels(panels, views, runs, max_k, outlines, label_bands)``: the legend handles.
DrawFunnels = Callable[[list[Axes], list[Any], Sequence[Any], int | None, bool, bool], list[Any]]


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


def draw_mode_figure(
    result: Any,
    kind: str | None,
    options: dict[str, Any],
    views: list[Any],
    runs: Sequence[Any],
    check_runs: Callable[[Any, Sequence[Any]], Sequence[Any]],
    draw_funnels: DrawFunnels,
    panel_size: tuple[float, float],
    sagittal_height: float,
) -> Figure:
    """A funnel panel per mode (``funnel``), the sagittal panel (``sagittal``) or both,
    the funnels above (``both``, the default), with one legend and the scenario's title.

    *views* are the modes' one-obstacle views (each checked against ``max_k``), *runs*
    the runs to draw, checked by ``check_runs(result, runs)``; *panel_size* is a funnel panel's and *sagittal_height* the
    sagittal panel's height, in inches.
    """
    kind, max_k, outlines, label_bands = figure_options(kind, options)
    for view in views:
        shown_bands(view, max_k)
    if kind in ("sagittal", "both"):
        check_sagittal(result)
    plotted = check_runs(result, runs)
    n = len(views)
    handles: list[Any] = []
    if kind == "sagittal":
        fig = new_figure((9.0, sagittal_height + 1.2))
        handles += draw_sagittal(fig.add_subplot(), result, plotted, named=False)
    else:
        width, height = panel_size
        if kind == "both":
            fig = new_figure((width * n + 1.2, height + sagittal_height + 0.6))
            grid = fig.add_gridspec(2, n, height_ratios=[height, sagittal_height])
            panels = [fig.add_subplot(grid[0, i]) for i in range(n)]
            sagittal = fig.add_subplot(grid[1, :])
        else:
            fig = new_figure((width * n + 1.2, height + 0.9))
            panels = list(np.atleast_1d(fig.subplots(1, n)))
        handles += draw_funnels(panels, views, plotted, max_k, outlines, label_bands)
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
