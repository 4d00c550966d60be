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

Robust modes (a ``disturbance`` key) are drawn as the robust one-height funnel is: the
bands are each height's robust partition ``C^h_k \\ C^h_{k-1}``, the titles state W's size
and W is drawn to scale in a corner of every panel.  Two results of the same apex heights
(the nominal and the robust sets of a scenario, say) are compared height by height
(:func:`draw_height_comparison`): a row of height panels per result, on one colour scale
of k and the same axes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ..errors import NavreachError
from ..heightcontrol import mode_view
from ..result import CourseResult, HeightResult, ReachResult
from ..runs import Run, checked_runs
from .colors import GOAL_COLOR, LOST_COLOR, OBSTACLE_COLOR
from .funnel import FunnelScale, disturbance_text, domain_limits, draw_band_colorbar, draw_funnel, run_legend_handles, shown_bands
from .modes import HOP_STYLE, MODE_KINDS, ModeFigure, band_label_of, draw_mode_comparison, draw_mode_figure, draw_mode_runs, lost_label_of

__all__ = [
    "height_panel",
    "draw_height_figure",
    "draw_height_funnels",
    "draw_height_comparison",
    "check_height_comparison",
    "height_band_label",
    "height_change_handle",
    "HEIGHT_KINDS",
]

#: The figure kinds of apex-height modes (as for one height; a comparison draws funnels only).
HEIGHT_KINDS = MODE_KINDS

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
    return draw_mode_figure(result, kind, runs, options, _FIGURE)


def draw_height_funnels(
    panels: list[Axes],
    result: HeightResult,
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
    """One funnel per apex height of *result* in *panels*, one colour scale and the same
    limits; the legend handles.

    *views* are the heights' :func:`height_panel`.  The *runs* are drawn in the panels of
    their apex heights (without *draw_runs* only named in the handles: an animation moves
    them itself).  With a *scale* (a comparison) the colours and limits are the scale's
    and, without *colorbar*, the caller draws the colour bar; *ids* names the panels'
    patches (``<ids>-h<height>-...``) and *row*, when given, starts each title (which
    result of a comparison).
    """
    count = max(shown_bands(view, max_k) for view in views)
    if scale is None:
        scale = FunnelScale(count, domain_limits(views[0]))
    heights = [float(y) for y in result.heights]
    for h, (ax, view) in enumerate(zip(panels, views)):
        nexts = ", ".join(f"{heights[j]:g}" for j in result.sets.transitions[h])
        title = f"{row + ': ' if row else ''}apex height $y_{{{h + 1}}}$ = {heights[h]:g} m\nnext apex at {nexts} m"
        if view.robust:
            title += f"\n{'' if row == 'robust' else 'robust, '}against {disturbance_text(view)}"
        draw_funnel(ax, view, [], max_k, outlines, label_bands, named=False, scale=scale, title=title, ids=f"{ids}-h{h}", draw_runs=False)
        if h:
            ax.set_ylabel("")
        if draw_runs:
            draw_mode_runs(ax, runs, heights[h], _heights_of, _any_hop)
    if count and colorbar:
        bar = draw_band_colorbar(panels, views, count, outlines)
        bar.set_label(height_band_label([result], outlines))
    handles: list[Any] = [
        Patch(facecolor=GOAL_COLOR, label="$G_h$ (goal at this apex height)"),
        Patch(facecolor=OBSTACLE_COLOR, label="$O_h$ (obstacle at this apex height)"),
        Patch(facecolor=LOST_COLOR, edgecolor="0.4", linewidth=0.6, label=_lost_label([result])),
    ]
    handles += run_legend_handles(runs)
    if any(run.heights is not None and len(set(run.heights)) > 1 for run in runs):
        handles.append(height_change_handle())
    return handles


def height_change_handle() -> Line2D:
    """The legend entry of a stride to another apex height: dashed, to a hollow marker."""
    return Line2D([], [], color="0.4", linewidth=1.2, linestyle=HOP_STYLE, marker="o", markerfacecolor="white",
                  markersize=4.5, label="stride to another apex height")


def height_band_label(results: Sequence[HeightResult], outlines: bool) -> str:
    """The colour bar's label of k for the height panels of *results* (nominal, robust or both)."""
    return band_label_of(
        results,
        outlines,
        _SETS,
        (
            "k: fewest strides to the goal, any heights",
            "k: robust steps, the goal within k strides whatever W",
            "k: fewest strides to the goal (nominal), robust steps (robust)",
        ),
    )


#: The names of a height's nominal and robust sets in labels.
_SETS = ("$R^h_k$", "$C^h_k$")


def _lost_label(results: Sequence[HeightResult]) -> str:
    return lost_label_of(results, _SETS)


def check_height_comparison(first: ReachResult | CourseResult | HeightResult, second: ReachResult | CourseResult | HeightResult | None) -> None:
    """Raise NavreachError unless *first* and *second* can be compared height by height:
    both of apex-height modes, with the same apex heights (or neither of them, or no
    *second*)."""
    if second is None or not (isinstance(first, HeightResult) or isinstance(second, HeightResult)):
        return
    if isinstance(first, HeightResult) and isinstance(second, HeightResult):
        if tuple(map(float, first.heights)) != tuple(map(float, second.heights)):
            a, b = (", ".join(f"{y:g}" for y in r.heights) for r in (first, second))
            raise NavreachError(
                f"cannot compare {first.scenario.name!r} with {second.scenario.name!r} height by height: "
                f"apex heights {a} m against {b} m"
            )
        return
    modes, other = (first, second) if isinstance(first, HeightResult) else (second, first)
    assert isinstance(modes, HeightResult)
    what = "the course" if isinstance(other, CourseResult) else "the one-height scenario"
    raise NavreachError(
        f"cannot compare the apex-height modes of {modes.scenario.name!r} with {what} {other.scenario.name!r}: "
        "apex-height modes are compared with apex-height modes of the same heights, height by height"
    )


def draw_height_comparison(
    first: HeightResult,
    second: HeightResult,
    runs: Sequence[Any],
    compare_runs: Sequence[Any],
    options: dict[str, Any],
) -> Figure:
    """The height funnels of two results of apex-height modes, a row each: the same apex
    heights one above the other.

    Both rows share the axes (the union of the two domains' boxes) and one colour scale
    of k; each row's runs are drawn in the panels of their apex heights, and the rows are
    told apart as in a one-height comparison (``nominal`` and ``robust``, or the scenario
    and its arithmetic).

    Raises
    ------
    NavreachError
        For results of different apex heights or state spaces, a *max_k* below 1, or a
        run that is not of its row's result.
    """
    check_height_comparison(first, second)
    return draw_mode_comparison(first, second, runs, compare_runs, options, _FIGURE)


def _heights_of(run: Run) -> list[float]:
    return run.heights or []


def _any_hop(here: object, there: object) -> bool:
    return True  # every stride to another apex height is drawn, dashed


#: How apex-height modes draw their figures (a panel per height).
_FIGURE = ModeFigure(
    views_of=lambda result: [height_panel(result, h) for h in range(len(result.heights))],
    check_runs=checked_runs,
    draw_funnels=draw_height_funnels,
    band_label=height_band_label,
    lost_label=_lost_label,
    panel_size=PANEL_SIZE,
    sagittal_height=3.4,
    comparison_margin=1.4,
)
