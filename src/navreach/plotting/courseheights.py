"""The figure of an obstacle course with apex heights: a funnel panel per mode (stage, height).

The mode of a course with apex heights is the pair (stage s, apex height y_h)
(:mod:`navreach.courseheights`).  Its funnel panels are a grid: a row per apex height,
the highest on top (a run that rises for a leap moves up the grid as it moves up in the
sagittal plane), and a column per stage, crossed left to right.  Each panel is drawn as
a course's stage panel is (:func:`~navreach.plotting.course.draw_stage_funnels`, on the
course at that one height, :func:`navreach.courseheightcontrol.course_view`): the mode's
minimum-step partition ``P^(s,h)_k`` in shades of blue, its leap set ``L_{s,h}`` green,
its avoid set ``A_{s,h}`` red and its deadlock set ``DL_(s,h)`` hatched, on one colour
scale of k (strides to the end of the whole course) and the same axes in every panel.

A run's apex states are drawn in the panel of their mode (a run records the stage and
the apex height of each; :func:`navreach.runs.check_run` checks both against the result).  A stride that keeps the mode is a solid line within the
panel; one to another apex height in the same stage is dashed to where the next apex
lies, a hollow marker there (that state is drawn, filled, in the panel of its own
height, as :mod:`navreach.plotting.heights` draws it); a leap into the next stage is not
drawn (the next state appears in the next column).  The sagittal panel shows the whole
course, every obstacle's segments, every apex height and each flight through its own
apex (:mod:`navreach.plotting.sagittal`).

Two results of the same course and apex heights (float and exact, say) are compared
mode by mode (:func:`draw_course_height_comparison`): the grid of one above the grid of
the other, on one colour scale of k and the same axes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ..courseheightcontrol import course_view
from ..errors import NavreachError
from ..result import CourseHeightResult, CourseResult, HeightResult, ReachResult
from ..runs import Run, checked_runs
from .colors import DEADLOCK_COLOR, GOAL_COLOR, LOST_COLOR, OBSTACLE_COLOR
from .course import draw_stage_funnels, stage_view
from .funnel import FunnelScale, domain_limits, draw_band_colorbar, run_legend_handles, shown_bands
from .heights import height_change_handle
from .modes import ModeFigure, band_label_of, draw_mode_comparison, draw_mode_figure, draw_mode_runs, lost_label_of

__all__ = [
    "mode_panels",
    "mode_views",
    "draw_course_height_figure",
    "draw_course_height_funnels",
    "draw_course_height_comparison",
    "check_course_height_comparison",
    "course_height_band_label",
]

#: Width and height (inches) of one mode's funnel panel.
PANEL_SIZE = (4.4, 4.0)


def mode_panels(result: CourseHeightResult) -> list[tuple[int, int]]:
    """The mode ``(s, h)`` of each funnel panel, row by row: a row per apex height (the
    highest first), a column per stage."""
    stages, heights = len(result.sets.stages), len(result.heights)
    return [(s, h) for h in reversed(range(heights)) for s in range(stages)]


def mode_views(result: CourseHeightResult) -> list[ReachResult]:
    """Each panel's mode as a one-obstacle result (:func:`~navreach.plotting.course.stage_view`
    of stage s of the course at height y_h), in the order of :func:`mode_panels`."""
    return [stage_view(course_view(result, h), s) for s, h in mode_panels(result)]


def draw_course_height_figure(result: CourseHeightResult, kind: str | None, runs: Sequence[Any], options: dict[str, Any]) -> Figure:
    """The figure of a course with apex heights: *kind* ``funnel`` (the grid of mode
    panels), ``sagittal`` (the whole course) or ``both`` (the grid above the sagittal
    panel, the default).

    *options* are ``max_k``, ``outlines`` and ``label_bands`` of
    :func:`~navreach.plotting.plot_funnel`, for every panel.

    Raises
    ------
    NavreachError
        For an unknown kind, a *max_k* below 1 or a run that is not of this result.
    """
    return draw_mode_figure(result, kind, runs, options, _FIGURE)


def draw_course_height_funnels(
    panels: list[Axes],
    result: CourseHeightResult,
    views: list[ReachResult],
    runs: Sequence[Run],
    max_k: int | None,
    outlines: bool,
    label_bands: bool,
    scale: FunnelScale | None = None,
    colorbar: bool = True,
    ids: str = "navreach",
    row: str = "",
    draw_runs: bool = True,
) -> list[Any]:
    """The grid of mode panels of *result* in *panels* (in the order of
    :func:`mode_panels`), one colour scale and the same limits; the legend handles.

    *views* are :func:`mode_views`.  Each row of apex height y_h is a course's row of
    stage panels (:func:`~navreach.plotting.course.draw_stage_funnels` on the course at
    y_h), its titles starting with the height (and *row*, which result of a comparison);
    the patches of the panel of (s, h) are named ``<ids>-h<h>-s<s>-...``.  The *runs*
    are drawn in the panels of their modes (see the module docstring; without
    *draw_runs* only named in the handles: an animation moves them itself).  With a *scale*
    (a comparison) the colours and limits are the scale's and, without *colorbar*, the
    caller draws the colour bar.
    """
    count = max(shown_bands(view, max_k) for view in views)
    if scale is None:
        scale = FunnelScale(count, domain_limits(views[0]))
    modes = mode_panels(result)
    n = len(result.sets.stages)
    heights = [float(y) for y in result.heights]
    for r in range(len(heights)):
        h = modes[r * n][1]
        label = f"$y_{{{h + 1}}}$ = {heights[h]:g} m"
        cells = slice(r * n, (r + 1) * n)
        draw_stage_funnels(panels[cells], course_view(result, h), views[cells], [], max_k, outlines, label_bands, scale=scale,
                           colorbar=False, ids=f"{ids}-h{h}", row=f"{row}\n{label}" if row else label)
        if r + 1 < len(heights):
            for ax in panels[cells]:
                ax.set_xlabel("")
    if draw_runs:
        for ax, (s, h) in zip(panels, modes):
            draw_mode_runs(ax, runs, (s, heights[h]), _modes_of, _height_hop)
    if count and colorbar:
        bar = draw_band_colorbar(panels, views, count, outlines)
        bar.set_label(course_height_band_label([result], outlines))
    handles: list[Any] = [
        Patch(facecolor=GOAL_COLOR, label="leap set $L_{s,h}$ (last stage: goal)"),
        Patch(facecolor=OBSTACLE_COLOR, label="avoid set $A_{s,h}$"),
        Patch(facecolor=LOST_COLOR, edgecolor=DEADLOCK_COLOR, hatch="///", linewidth=0.6, label="deadlock set $DL_{s,h}$"),
        Patch(facecolor=LOST_COLOR, edgecolor="0.4", linewidth=0.6, label=_lost_label([result])),
    ]
    handles += run_legend_handles(runs)
    if any(run.heights is not None and len(set(run.heights)) > 1 for run in runs):
        handles.append(height_change_handle())
    return handles


def _modes_of(run: Run) -> list[tuple[int, float]]:
    """The mode (stage, apex height) of each apex state of *run*."""
    return list(zip(run.stages, run.heights or []))


def _height_hop(here: Any, there: Any) -> bool:
    """A stride to another apex height within the stage is drawn dashed; a leap is not."""
    return bool(here[0] == there[0])


def course_height_band_label(results: Sequence[CourseHeightResult], outlines: bool) -> str:
    """The colour bar's label of k for the mode panels of *results*."""
    return band_label_of(
        results,
        outlines,
        _SETS,
        (
            "k: fewest strides to the end of the course, any heights",
            "k: robust steps, the course done within k strides whatever W",
            "k: fewest strides to the end (nominal), robust steps (robust)",
        ),
    )


#: The names of a mode's nominal and robust sets in labels.
_SETS = ("$R^{(s,h)}_k$", "$C^{(s,h)}_k$")


def _lost_label(results: Sequence[CourseHeightResult]) -> str:
    return lost_label_of(results, _SETS)


def check_course_height_comparison(
    first: ReachResult | CourseResult | HeightResult | CourseHeightResult,
    second: ReachResult | CourseResult | HeightResult | CourseHeightResult | None,
) -> None:
    """Raise NavreachError unless *first* and *second* can be compared mode by mode: both
    courses with apex heights, of as many obstacles and the same apex heights (or neither
    of them, or no *second*)."""
    if second is None or not (isinstance(first, CourseHeightResult) or isinstance(second, CourseHeightResult)):
        return
    if isinstance(first, CourseHeightResult) and isinstance(second, CourseHeightResult):
        a, b = len(first.sets.stages), len(second.sets.stages)
        if a != b:
            raise NavreachError(
                f"cannot compare {first.scenario.name!r} with {second.scenario.name!r} mode by mode: a course of {a} obstacles against one of {b}"
            )
        if tuple(map(float, first.heights)) != tuple(map(float, second.heights)):
            ya, yb = (", ".join(f"{y:g}" for y in r.heights) for r in (first, second))
            raise NavreachError(
                f"cannot compare {first.scenario.name!r} with {second.scenario.name!r} mode by mode: apex heights {ya} m against {yb} m"
            )
        return
    modes, other = (first, second) if isinstance(first, CourseHeightResult) else (second, first)
    what = {CourseResult: "the course", HeightResult: "the apex-height modes"}.get(type(other), "the one-obstacle scenario")
    raise NavreachError(
        f"cannot compare the course with apex heights {modes.scenario.name!r} with {what} {other.scenario.name!r}: "
        "a course with apex heights is compared with one of as many obstacles and the same heights, mode by mode"
    )


def draw_course_height_comparison(
    first: CourseHeightResult,
    second: CourseHeightResult,
    runs: Sequence[Any],
    compare_runs: Sequence[Any],
    options: dict[str, Any],
) -> Figure:
    """The mode grids of two courses with apex heights, one above the other.

    Both grids share the axes (the union of the two domains' boxes) and one colour
    scale of k, and their titles tell them apart as in a one-obstacle comparison (the
    scenario and its arithmetic, say).

    Raises
    ------
    NavreachError
        For courses of different numbers of obstacles, apex heights or state spaces, a
        *max_k* below 1, or a run that is not of its grid's result.
    """
    check_course_height_comparison(first, second)
    return draw_mode_comparison(first, second, runs, compare_runs, options, _FIGURE)


def _shape(result: CourseHeightResult) -> tuple[int, int]:
    return len(result.heights), len(result.sets.stages)


#: How a course with apex heights draws its figures (a grid of heights by stages).
_FIGURE = ModeFigure(
    views_of=mode_views,
    check_runs=checked_runs,
    draw_funnels=draw_course_height_funnels,
    band_label=course_height_band_label,
    lost_label=_lost_label,
    panel_size=PANEL_SIZE,
    sagittal_height=3.4,
    comparison_margin=1.4,
    shape=_shape,
)
