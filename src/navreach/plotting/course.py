"""The figure of an obstacle course: one funnel panel per stage and the whole course.

Stage s (obstacles 1..s crossed, obstacle s+1 next; see :mod:`navreach.course`) gets a
funnel panel in the apex plane like the one-obstacle funnel
(:func:`~navreach.plotting.funnel.draw_funnel`): the stage's minimum-step partition
``P^(s)_k`` in shades of blue, one colour scale of k (strides to the end of the whole
course) and the same axes for every panel; the stage's leap set ``L_s = G_{s+1} \\ A_s``
green (from there the next stride passes over obstacle s+1; in the last stage it is the
goal), its avoid set ``A_s = O_{s+1} u B_s`` red, and its deadlock set ``DL_s`` (obstacle
s+1 alone can be crossed from there, the course cannot be finished) hatched.  Each run's
apex states are drawn in the panel of their stage: a run records the stage of each apex
state in ``stages`` (a run without it is drawn in stage 0).  The sagittal panel shows the
whole course: the terrain, every obstacle's segments with its name, and the runs.

A robust course (a ``disturbance`` key) is drawn as the robust one-obstacle funnel is: the
bands are each stage's robust partition ``P^(s)_k = C^(s)_k \\ C^(s)_{k-1}`` (from there the
course is finished within k strides whatever the disturbance), the titles state W's size
and W is drawn to scale in a corner of every panel.

Two courses (the nominal and the robust sets of one course, say) are compared stage by
stage (:func:`draw_course_comparison`): a row of stage panels per course, on one colour
scale of k and the same axes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ..errors import NavreachError
from ..problem import NavigationProblem
from ..reach import ReachSets
from ..result import CourseResult, ReachResult
from ..runs import Run, as_run, check_run
from .colors import DEADLOCK_COLOR, GOAL_COLOR, LOST_COLOR, OBSTACLE_COLOR
from .funnel import FunnelScale, disturbance_text, domain_limits, draw_band_colorbar, draw_funnel, draw_hatched, run_legend_handles, shown_bands
from .labels import figure_number
from .modes import MODE_KINDS, ModeFigure, band_label_of, draw_mode_comparison, draw_mode_figure, draw_mode_runs, lost_label_of

__all__ = ["stage_view", "checked_course_runs", "draw_course_figure", "draw_course_comparison", "draw_stage_funnels", "COURSE_KINDS"]

#: The figure kinds of a course (as for one obstacle; a comparison draws funnels only).
COURSE_KINDS = MODE_KINDS

#: Width and height (inches) of one stage's funnel panel.
PANEL_SIZE = (4.6, 4.4)


def stage_view(result: CourseResult, s: int) -> ReachResult:
    """Stage *s* of *result* as a one-obstacle result, for the funnel panel.

    Its goal is the stage's leap set ``L_s``, its obstacle the avoid set ``A_s``, its
    ``R_k`` and ``P_k`` the stage's ``R^(s)_k`` and ``P^(s)_k`` (``P^(s)_0`` is empty but
    in the last stage).  A robust course's view is robust too: its R holds the
    ``C^(s)_k``, its targets the stage's ``E^(s)_k`` and its problem the disturbance W, so
    that it is drawn as a robust one-obstacle result is.  Only for drawing: a leap
    state's targets are not those of the course.
    """
    pb, stage = result.problem, result.stages[s]
    problem = NavigationProblem(pb.system, pb.controls, pb.domain, stage.leap, stage.avoid, pb.disturbance if result.robust else None)
    E = list(stage.sets.E) if stage.sets.E is not None else None
    sets = ReachSets(list(stage.R), list(stage.P), result.sets.fixed_point, result.sets.repeats, [], E)
    return ReachResult(result.scenario, result.arithmetic, problem, sets, result.max_steps, 0.0, result.navreach_version)


def checked_course_runs(result: CourseResult, runs: Sequence[Any]) -> list[Run]:
    """Each of *runs* read and checked against the course *result*
    (:func:`navreach.runs.check_run`: its scenario's SHA-256, and stages of the course).

    Raises
    ------
    NavreachError
        One line naming the run and what is wrong.
    """
    out = []
    for given in runs:
        run = as_run(given)
        check_run(result, run)
        out.append(run)
    return out


def draw_course_figure(result: CourseResult, kind: str | None, runs: Sequence[Any], options: dict[str, Any]) -> Figure:
    """The figure of a course: *kind* ``funnel`` (a panel per stage), ``sagittal`` (the
    whole course) or ``both`` (the funnels above the sagittal panel, the default).

    *options* are ``max_k``, ``outlines`` and ``label_bands`` of
    :func:`~navreach.plotting.plot_funnel`, for every stage's panel.

    Raises
    ------
    NavreachError
        For an unknown kind, a *max_k* below 1 or a run that is not of this course.
    """
    return draw_mode_figure(result, kind, runs, options, _FIGURE)


def draw_stage_funnels(
    panels: list[Axes],
    result: CourseResult,
    views: list[ReachResult],
    runs: Sequence[Run],
    max_k: int | None,
    outlines: bool,
    label_bands: bool,
    scale: FunnelScale | None = None,
    colorbar: bool = True,
    ids: str = "navreach",
    row: str = "",
) -> list[Any]:
    """One funnel per stage of *result* in *panels*, one colour scale and the same limits;
    the legend handles.

    *views* are the stages' :func:`stage_view`.  The *runs* are drawn in the panel of
    their stage (none: an animation moves them itself).  With a *scale* (a comparison)
    the colours and limits are the scale's and, without *colorbar*, the caller draws the
    colour bar; *ids* names the panels' patches (``<ids>-s<stage>-...``) and *row*, when
    given, starts each title (which course of a comparison).
    """
    count = max(shown_bands(view, max_k) for view in views)
    if scale is None:
        scale = FunnelScale(count, domain_limits(views[0]))
    n = len(views)
    for s, (ax, view, stage) in enumerate(zip(panels, views, result.stages)):
        name = stage.name or f"obstacle {s + 1}"
        leap = f"green: past {name}, the goal" if s == n - 1 else f"green: the next stride leaps {name}"
        title = f"{row + ': ' if row else ''}stage {s}: {name} next ({s + 1} of {n})\n{leap}"
        if view.robust:
            # A comparison's robust row says so already, on the title's first line.
            said = row.partition("\n")[0] == "robust"
            title += f"\n{'' if said else 'robust, '}against {disturbance_text(view)}"
        draw_funnel(ax, view, [], max_k, outlines, label_bands, named=False, scale=scale, title=title, ids=f"{ids}-s{s}", draw_runs=False)
        draw_hatched(ax, stage.deadlock, DEADLOCK_COLOR, 1.7, gid=f"{ids}-s{s}-DL")
        area = stage.deadlock.volume()
        ax.text(0.98, 0.02, f"deadlock area {figure_number(area)}", transform=ax.transAxes, ha="right", va="bottom", fontsize=7,
                color="0.2", bbox={"facecolor": "white", "edgecolor": "0.6", "linewidth": 0.5, "pad": 2}, zorder=6)
        if s:
            ax.set_ylabel("")
        draw_mode_runs(ax, runs, s, _stages_of, _no_hop)
    if count and colorbar:
        bar = draw_band_colorbar(panels, views, count, outlines)
        bar.set_label(band_label([result], outlines))
    handles: list[Any] = [
        Patch(facecolor=GOAL_COLOR, label="leap set $L_s$ (last stage: goal)"),
        Patch(facecolor=OBSTACLE_COLOR, label="avoid set $A_s$"),
        Patch(facecolor=LOST_COLOR, edgecolor=DEADLOCK_COLOR, hatch="///", linewidth=0.6, label="deadlock set $DL_s$"),
        Patch(facecolor=LOST_COLOR, edgecolor="0.4", linewidth=0.6, label=_lost_label([result])),
    ]
    return handles + run_legend_handles(runs)


def band_label(results: Sequence[CourseResult], outlines: bool) -> str:
    """The colour bar's label of k for the stage panels of *results* (nominal, robust or both)."""
    return band_label_of(
        results,
        outlines,
        _SETS,
        (
            "k: fewest strides to the end of the course",
            "k: robust steps, the course done within k strides whatever W",
            "k: fewest strides to the end (nominal), robust steps (robust)",
        ),
    )


#: The names of a stage's nominal and robust sets in labels.
_SETS = ("$R^{(s)}_k$", "$C^{(s)}_k$")


def _lost_label(results: Sequence[CourseResult]) -> str:
    return lost_label_of(results, _SETS)


def draw_course_comparison(
    first: CourseResult,
    second: CourseResult,
    runs: Sequence[Any],
    compare_runs: Sequence[Any],
    options: dict[str, Any],
) -> Figure:
    """The stage funnels of two courses, a row each: the same stages side by side.

    Both rows share the axes (the union of the two domains' boxes) and one colour scale
    of k; each row's runs are drawn in the panels of their stages, and the rows are told
    apart as in a one-obstacle comparison (``nominal`` and ``robust``, or the scenario
    and its arithmetic).

    Raises
    ------
    NavreachError
        For courses of different numbers of obstacles or state spaces, a *max_k* below 1,
        or a run that is not of its row's course.
    """
    if len(first.stages) != len(second.stages):
        raise NavreachError(
            f"cannot compare {first.scenario.name!r} with {second.scenario.name!r} stage by stage: "
            f"a course of {len(first.stages)} obstacles against one of {len(second.stages)}"
        )
    return draw_mode_comparison(first, second, runs, compare_runs, options, _FIGURE)


def _stages_of(run: Run) -> list[int]:
    return run.stages


def _no_hop(here: object, there: object) -> bool:
    return False  # a leap's next apex state is drawn in the next stage's panel only


#: How a course draws its figures (a panel per stage).
_FIGURE = ModeFigure(
    views_of=lambda result: [stage_view(result, s) for s in range(len(result.stages))],
    check_runs=checked_course_runs,
    draw_funnels=draw_stage_funnels,
    band_label=band_label,
    lost_label=_lost_label,
    panel_size=PANEL_SIZE,
    sagittal_height=3.0,
    comparison_margin=1.2,
)
