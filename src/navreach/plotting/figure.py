"""Whole figures: the funnel, the sagittal plane or both side by side, and writing them.

A comparison puts the funnels of two results side by side (the nominal and the robust
sets of a scenario, say): the same axes limits, one colour scale of k for both panels, a
title per panel and the runs of each on its own panel.

Figures are plain :class:`matplotlib.figure.Figure` objects on an Agg canvas: no pyplot,
no global backend, nothing shown on screen.
"""

from __future__ import annotations

import os
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from matplotlib import rc_context
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..choices import FigureKind, ImageFormat, choice_values
from ..errors import NavreachError
from ..files import atomic_output, check_output_folder, is_stdout
from ..result import CourseHeightResult, CourseResult, HeightResult, ReachResult
from ..runs import checked_runs
from .canvas import figure_legend, new_figure
from .course import draw_course_comparison, draw_course_figure
from .courseheights import check_course_height_comparison, draw_course_height_comparison, draw_course_height_figure
from .funnel import (
    FunnelScale,
    check_funnel,
    disturbance_text,
    domain_limits,
    draw_band_colorbar,
    draw_funnel,
    lost_label,
    sets_text,
    shown_bands,
)
from .heights import check_height_comparison, draw_height_comparison, draw_height_figure
from .labels import check_same_state, panel_names
from .sagittal import check_sagittal, draw_sagittal

__all__ = ["KINDS", "FORMATS", "new_figure", "draw_figure", "save_figure", "default_kind", "check_same_state", "panel_names"]

#: The figure kinds.
KINDS = choice_values(FigureKind)

#: Output formats, by file suffix.
FORMATS = {f".{fmt.value}": fmt.value for fmt in ImageFormat}

#: Metadata that would change from one run to the next (PDF and SVG record a date).
_NO_DATE = {"pdf": {"CreationDate": None}, "svg": {"Date": None}, "png": {}}


def default_kind(result: ReachResult | CourseResult | HeightResult | CourseHeightResult) -> str:
    """``both`` for a hopper scenario, ``funnel`` otherwise."""
    return "both" if result.scenario.hopper is not None else "funnel"


def _check_options(options: dict[str, Any]) -> None:
    unknown = set(options) - {"max_k", "outlines", "label_bands"}
    if unknown:
        raise TypeError(f"unknown figure options: {', '.join(sorted(unknown))}")


def _check(result: ReachResult, kind: str | None, options: dict[str, Any], compare: ReachResult | None = None) -> str:
    if kind is not None and kind not in KINDS:
        raise NavreachError(f"unknown figure kind {kind!r}; expected one of: {', '.join(KINDS)}")
    _check_options(options)
    if compare is not None:
        if kind not in (None, "funnel"):
            raise NavreachError(f"a comparison draws the two funnels only; kind {kind!r} cannot be compared")
        for one in (result, compare):
            check_funnel(one)
            shown_bands(one, options.get("max_k"))
        check_same_state(result, compare)
        return "funnel"
    kind = default_kind(result) if kind is None else kind
    if kind in ("funnel", "both"):
        check_funnel(result)
        shown_bands(result, options.get("max_k"))
    if kind in ("sagittal", "both"):
        check_sagittal(result)
    return kind


def _panel_title(result: ReachResult, name: str, outlines: bool, max_k: int | None) -> str:
    shown = f", k <= {shown_bands(result, max_k)}" if max_k is not None else ""
    if result.robust:
        second = f"against {disturbance_text(result)}"
    elif result.scenario.disturbance is not None:
        second = "no disturbance (the scenario's W left out)"
    else:
        second = "no disturbance"
    return f"{name}: {sets_text(result, outlines, robust_word=name != 'robust')}{shown}\n{second}"


def _draw_comparison(
    first: ReachResult,
    second: ReachResult,
    runs: Sequence[Any],
    compare_runs: Sequence[Any],
    options: dict[str, Any],
) -> Figure:
    plotted = [checked_runs(first, runs), checked_runs(second, compare_runs)]
    max_k, outlines, label_bands = options.get("max_k"), options.get("outlines", False), options.get("label_bands", True)
    (xlo, xhi, ylo, yhi), (xlo2, xhi2, ylo2, yhi2) = domain_limits(first), domain_limits(second)
    count = max(shown_bands(first, max_k), shown_bands(second, max_k))
    scale = FunnelScale(count, (min(xlo, xlo2), max(xhi, xhi2), min(ylo, ylo2), max(yhi, yhi2)))
    names = panel_names(first, second)
    lost = lost_label([first, second])
    fig = new_figure((13.0, 6.6))
    panels = list(fig.subplots(1, 2))
    shared: dict[str, Any] = {}
    for ax, result, name, drawn, side in zip(panels, (first, second), names, plotted, ("left", "right")):
        title = _panel_title(result, name, outlines, max_k)
        handles = draw_funnel(ax, result, drawn, max_k, outlines, label_bands, scale=scale, title=title, ids=f"navreach-{side}")
        # Each panel's runs are named under it; the sets and the start marker once, below.
        own = [h for h in handles if isinstance(h, Line2D) and h.get_label() != "start"]
        if own:
            ax.legend(handles=own, loc="upper center", bbox_to_anchor=(0.5, -0.1), fontsize=8, frameon=False)
        for handle in handles:
            if handle in own:
                continue
            if handle.get_label().startswith("lost ("):
                handle.set_label(lost)  # white means lost in both panels, each by its own sets
            shared.setdefault(handle.get_label(), handle)
    if count:
        draw_band_colorbar(panels, [first, second], count, outlines)
    figure_legend(fig, list(shared.values()))
    a, b = first.scenario, second.scenario
    if a.name == b.name:
        title = f"{a.name}: {a.description}" if a.description else a.name
    else:
        title = f"{a.name} and {b.name}"
    fig.suptitle(textwrap.fill(title, int(11 * fig.get_figwidth())), fontsize=11)
    return fig


def draw_figure(
    result: ReachResult | CourseResult | HeightResult | CourseHeightResult,
    kind: str | None = None,
    runs: Sequence[Any] = (),
    compare: ReachResult | CourseResult | HeightResult | CourseHeightResult | None = None,
    compare_runs: Sequence[Any] = (),
    **options: Any,
) -> Figure:
    """Draw a figure of *result*, or the funnels of *result* and *compare* side by side.

    Parameters
    ----------
    result
        The computed sets.  An obstacle course is drawn by
        :func:`~navreach.plotting.course.draw_course_figure`: a funnel panel per stage,
        and the whole course in the sagittal plane; apex-height modes by
        :func:`~navreach.plotting.heights.draw_height_figure`: a funnel panel per apex
        height, and each flight through its own apex in the sagittal plane; a course
        with apex heights by
        :func:`~navreach.plotting.courseheights.draw_course_height_figure`: a grid of
        funnel panels, a row per apex height and a column per stage.
    kind
        ``funnel`` (apex plane), ``sagittal`` (x-y plane) or ``both`` side by side, as in
        a row of the paper's Figure 6; default :func:`default_kind` (``both`` for a
        course: the stages' funnels above the sagittal panel).  A comparison draws
        funnels only (kind None or ``funnel``).
    runs
        Runs drawn on every panel (see :func:`~navreach.plotting.plot_funnel`); in a
        comparison, on the first panel (that of *result*).
    compare
        A second result with the same state space: its funnel is drawn on the right, with
        the same axes limits and the same colour of each k, and each panel is titled by
        what tells the two apart (:func:`panel_names`).  Two courses of as many obstacles
        are compared stage by stage, a row of stage panels each
        (:func:`~navreach.plotting.course.draw_course_comparison`), and two results of
        apex-height modes of the same heights height by height
        (:func:`~navreach.plotting.heights.draw_height_comparison`), and two courses with
        the same apex heights mode by mode
        (:func:`~navreach.plotting.courseheights.draw_course_height_comparison`).
    compare_runs
        Runs drawn on the second panel (checked against *compare*).
    **options
        ``max_k``, ``outlines`` and ``label_bands`` of
        :func:`~navreach.plotting.plot_funnel`, for every panel.

    Raises
    ------
    NavreachError
        For an unknown kind, a funnel of a state that is not planar, a sagittal figure
        of a scenario that is not a hopper, a run of another scenario, a comparison of
        another kind than ``funnel``, of two different state spaces, of a course with
        a one-obstacle result or with a course of another number of obstacles, of
        apex-height modes with anything but apex-height modes of the same heights, of a
        course with apex heights with anything but a course of as many obstacles and
        the same heights, or *compare_runs* without *compare*.
    """
    if compare is None and len(compare_runs):
        raise NavreachError("runs for a second panel need a result to compare with")
    if isinstance(result, CourseHeightResult) and compare is None:
        return draw_course_height_figure(result, kind, runs, options)
    if isinstance(result, CourseHeightResult) or isinstance(compare, CourseHeightResult):
        check_course_height_comparison(result, compare)  # compare is not None here: see above
        assert isinstance(result, CourseHeightResult) and isinstance(compare, CourseHeightResult)
        _check_options(options)
        if kind not in (None, "funnel"):
            raise NavreachError(f"a comparison draws the funnels only; kind {kind!r} cannot be compared")
        return draw_course_height_comparison(result, compare, runs, compare_runs, options)
    if isinstance(result, CourseResult) and compare is None:
        return draw_course_figure(result, kind, runs, options)
    if isinstance(result, HeightResult) and compare is None:
        return draw_height_figure(result, kind, runs, options)
    if isinstance(result, HeightResult) or isinstance(compare, HeightResult):
        check_height_comparison(result, compare)  # compare is not None here: see above
        assert isinstance(result, HeightResult) and isinstance(compare, HeightResult)
        _check_options(options)
        if kind not in (None, "funnel"):
            raise NavreachError(f"a comparison draws the funnels only; kind {kind!r} cannot be compared")
        return draw_height_comparison(result, compare, runs, compare_runs, options)
    if isinstance(result, CourseResult) or isinstance(compare, CourseResult):
        if not (isinstance(result, CourseResult) and isinstance(compare, CourseResult)):
            course, one = (result, compare) if isinstance(result, CourseResult) else (compare, result)
            assert course is not None and one is not None
            raise NavreachError(
                f"cannot compare the course {course.scenario.name!r} with the one-obstacle scenario {one.scenario.name!r}: "
                "a course is compared with a course, stage by stage"
            )
        _check_options(options)
        if kind not in (None, "funnel"):
            raise NavreachError(f"a comparison draws the funnels only; kind {kind!r} cannot be compared")
        return draw_course_comparison(result, compare, runs, compare_runs, options)
    assert isinstance(result, ReachResult) and not isinstance(compare, CourseResult)
    kind = _check(result, kind, options, compare)
    if compare is not None:
        return _draw_comparison(result, compare, runs, compare_runs, options)
    plotted = checked_runs(result, runs)
    sc = result.scenario
    max_k, outlines, label_bands = options.get("max_k"), options.get("outlines", False), options.get("label_bands", True)
    if kind == "both":
        fig = new_figure((14.0, 5.6))
        left, right = fig.subplots(1, 2, width_ratios=[1.0, 1.3])
        handles = draw_funnel(left, result, plotted, max_k, outlines, label_bands, named=False)
        handles += draw_sagittal(right, result, plotted, named=False)
    elif kind == "funnel":
        fig = new_figure((7.0, 6.0))
        handles = draw_funnel(fig.add_subplot(), result, plotted, max_k, outlines, label_bands, named=False)
    else:
        fig = new_figure((8.0, 4.2))
        handles = draw_sagittal(fig.add_subplot(), result, plotted, named=False)
    unique: dict[str, Any] = {}
    for handle in handles:
        unique.setdefault(handle.get_label(), handle)  # runs and start appear in both panels
    figure_legend(fig, list(unique.values()))
    title = f"{sc.name}: {sc.description}" if sc.description else sc.name
    fig.suptitle(textwrap.fill(title, int(11 * fig.get_figwidth())), fontsize=11)
    return fig


def save_figure(
    result: ReachResult | CourseResult | HeightResult | CourseHeightResult,
    path: str | os.PathLike[str],
    kind: str | None = None,
    runs: Sequence[Any] = (),
    dpi: float = 100,
    compare: ReachResult | CourseResult | HeightResult | CourseHeightResult | None = None,
    compare_runs: Sequence[Any] = (),
    fmt: str | None = None,
    **options: Any,
) -> Path:
    """Draw a figure of *result* (see :func:`draw_figure`; with *compare*, the funnels of
    both side by side) and write it to *path*.

    The format is *fmt* (``png``, ``pdf`` or ``svg``), or else comes from the suffix
    (``.png``, ``.pdf`` or ``.svg``); ``-`` writes the bytes to standard output.  The file is
    written to a temporary file in the same folder and renamed to *path* when complete:
    on any failure no file appears and a file already at *path* is left as it was.  PDF
    and SVG files record no date, so that the same figure gives the same file.

    Parameters
    ----------
    dpi
        Resolution of a PNG (dots per inch); PDF and SVG are vector files.
    fmt
        The format, whatever the suffix (a path ``-`` or one without a suffix needs it).

    Returns
    -------
    Path
        *path*.

    Raises
    ------
    NavreachError
        For an unknown format or suffix, a file where a folder of *path* should be, and
        as :func:`draw_figure`; all of them before anything is drawn or written.
    """
    target = Path(path)
    if fmt is not None:
        if fmt not in FORMATS.values():
            raise NavreachError(f"unknown figure format {fmt!r}; expected one of: {', '.join(FORMATS.values())}")
    else:
        fmt = FORMATS.get(target.suffix.lower())
    if fmt is None:
        given = "standard output" if is_stdout(path) else f"suffix {target.suffix!r}" if target.suffix else "no suffix"
        raise NavreachError(f"{path}: cannot write: {given}; a figure file ends in {', '.join(FORMATS)} (or give its format)")
    if not (isinstance(dpi, (int, float)) and not isinstance(dpi, bool) and 10 <= dpi <= 1200):
        raise NavreachError(f"the resolution must be between 10 and 1200 dpi, got {dpi!r}")
    check_output_folder(target)
    fig = draw_figure(result, kind, runs, compare, compare_runs, **options)
    with atomic_output(target) as tmp:
        # A fixed SVG id salt: the same figure gives the same file.
        with rc_context({"svg.hashsalt": "navreach"}):
            fig.savefig(tmp, format=fmt, dpi=dpi, metadata=_NO_DATE[fmt])
    return target
