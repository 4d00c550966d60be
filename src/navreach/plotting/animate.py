"""Animated runs: the sagittal hops and the apex state stepping down the bands, side by side.

``navreach plot RESULT.h5 --run RUN.json --animate RUN.gif`` draws three panels and moves
the runs through them in the model's time:

- the apex-plane funnel (left), drawn by :func:`~navreach.plotting.funnel.draw_funnel`,
  with each run's apex states appearing one stride after the other, the current one
  ringed, so that the state is seen stepping down the bands P_k towards G;
- the sagittal plane (right, top), drawn by
  :func:`~navreach.plotting.sagittal.draw_sagittal`, with the mass-center path of
  :func:`~navreach.plotting.sagittal.mass_center_path` traced up to the current time and
  the mass center as a dot;
- the mass center's x against time (right, bottom), on the same clock, so that a back-up
  (x falling for a while) reads at a glance; the encoded obstacle's x range is shaded and
  a text per run says which apex it has reached and in which set.

Frames sample the model's time evenly: ``FRAMES_PER_STRIDE`` frames per stride (apex to
apex, :func:`~navreach.plotting.sagittal.stride_time`) for the strides of the longest run,
then the time until every run's last fall has ended in steps of at most the same length,
and the first frame at time 0: :func:`frame_times`.  The last frame is then shown
``HOLD_FRAMES`` more times.  At ``FRAMES_PER_SECOND`` a stride plays in 0.6 s (the gap's
hopper takes 0.72 s), and a run of n strides has ``12 n + ceil(final fall / step) + 1``
distinct frames; a GIF merges the repeated last frame into one frame shown
``HOLD_FRAMES / FRAMES_PER_SECOND`` seconds longer.

An obstacle course is animated the same way with its stage panels in place of the one
funnel (:func:`~navreach.plotting.course.draw_stage_funnels`, a row above the sagittal
plane and x(t)): each apex state appears in the panel of its stage, the current one
ringed there, so that a run is seen stepping down one stage's bands and leaping into the
next panel; the x-t panel shades every obstacle's x range and says in which stage and set
each run is.

Apex-height modes are animated with their height panels in the same place
(:func:`~navreach.plotting.heights.draw_height_funnels`): each apex state appears in the
panel of its apex height, a stride to another height dashed to where it lands (hollow
there; filled in its own panel), and the sagittal plane shows each flight through its
own apex.  The strides then differ in length (a fall and a rise of
``sqrt(2/g (y - y_TD))`` each, :func:`~navreach.plotting.sagittal.apex_times`), so the
frames follow the strides of the run whose last apex comes latest, ``FRAMES_PER_STRIDE``
evenly spread over each of them; the x-t panel marks every run's apex times and says at
which apex height and in which set each run is.

A course with apex heights puts its grid of mode panels (a row per apex height, a
column per stage: :func:`~navreach.plotting.courseheights.draw_course_height_funnels`)
in the same place: each apex state appears in the panel of its mode (stage, height), a
stride to another height within the stage dashed to a hollow marker as for apex-height
modes, a leap into the next stage's column as for a course; the sagittal plane and the
x-t panel are those of apex-height modes, and the text says at which height, in which
stage and set each run is.

The x-t panel's x label is wrapped to the panel's width when it is wider.

GIF files are written by Pillow (always available with matplotlib); MP4 files need
ffmpeg on the ``PATH``.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import textwrap
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter, writers
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ..control import classify_course_states, classify_states
from ..courseheightcontrol import classify_course_height_states
from ..errors import NavreachError
from ..files import atomic_output
from ..heightcontrol import classify_height_states
from ..result import CourseHeightResult, CourseResult, HeightResult, ReachResult
from ..runs import Run, checked_runs
from ..scenario import HopperModel
from .canvas import new_figure
from .colors import SEGMENT_COLOR, policy_style
from .course import draw_stage_funnels, stage_view
from .courseheights import draw_course_height_funnels, mode_panels, mode_views
from .funnel import check_funnel, draw_funnel, run_legend_handles, shown_bands
from .heights import draw_height_funnels, height_panel
from .labels import figure_number
from .modes import HOP_STYLE
from .sagittal import apex_heights, apex_times, check_sagittal, draw_sagittal, stride_time, timed_mass_center_path

__all__ = [
    "ANIMATION_FORMATS",
    "ANIMATION_DPI",
    "ANIMATION_SIZE",
    "FRAMES_PER_STRIDE",
    "FRAMES_PER_SECOND",
    "HOLD_FRAMES",
    "MAX_ANIMATED_STRIDES",
    "AnimationInfo",
    "check_animation",
    "frame_times",
    "draw_animation",
    "save_animation",
]

#: Animation formats by file suffix, and the matplotlib writer of each.
ANIMATION_FORMATS = {".gif": "pillow", ".mp4": "ffmpeg"}

#: Frames per stride (apex to apex): enough to follow flight and stance, few enough that
#: the gap's run of 5 strides renders in a few seconds.
FRAMES_PER_STRIDE = 12

#: The rate the file plays at: a stride lasts FRAMES_PER_STRIDE / FRAMES_PER_SECOND =
#: 0.6 s, near the 0.72 s the gap's hopper takes.  1000 / 20 = 50 ms is a whole number of
#: the GIF format's hundredths of a second.
FRAMES_PER_SECOND = 20

#: How many times the last frame is repeated (one second), so that the outcome can be read.
HOLD_FRAMES = 20

#: The most strides a run may have to be animated: 480 frames, 24 s.  Every frame is kept
#: in memory until the file is written (about 0.8 MB each at ANIMATION_DPI); the
#: bundled scenarios' runs take at most K + 10 = 30 strides.
MAX_ANIMATED_STRIDES = 40

#: The default resolution (dots per inch): 780 x 336 pixels for ANIMATION_SIZE.
ANIMATION_DPI = 60

#: The figure's size in inches: the funnel on the left, the sagittal plane and x(t) on the right.
ANIMATION_SIZE = (13.0, 5.6)

#: The figure's size of a course (or of apex-height modes): the stage (height) panels in a
#: row above the sagittal plane and x(t).
COURSE_ANIMATION_SIZE = (13.0, 8.4)

#: The height (inches) each further row of mode panels adds (a course with apex heights
#: has a row per apex height).
GRID_ROW_HEIGHT = 3.6

#: Resolutions an animation may be drawn at (dots per inch).
_DPI_RANGE = (10, 600)


@dataclass(frozen=True)
class AnimationInfo:
    """What :func:`save_animation` wrote.

    Attributes
    ----------
    path
        The file.
    frames
        The distinct frames (a GIF file holds this many); the last is shown
        ``HOLD_FRAMES`` times more.
    seconds
        How long the file plays.
    model_seconds
        The model time shown: from the first apex until the last fall has ended.
    """

    path: Path
    frames: int
    seconds: float
    model_seconds: float


#: Any result an animation draws.
_Result = ReachResult | CourseResult | HeightResult | CourseHeightResult


def check_animation(result: _Result, runs: Sequence[Any]) -> None:
    """Raise NavreachError unless *result* can be animated with *runs*: a hopper
    scenario, course or apex-height modes (for the sagittal plane) and at least one run."""
    check_sagittal(result)
    for view in _views(result):
        check_funnel(view)
    if not len(runs):
        raise NavreachError("an animation needs at least one run to move")


def _views(result: _Result) -> list[ReachResult]:
    """What the funnel panels draw: the result, each stage of a course, each apex height,
    or each mode (stage, height) of a course with apex heights."""
    if isinstance(result, CourseHeightResult):
        return mode_views(result)
    if isinstance(result, CourseResult):
        return [stage_view(result, s) for s in range(len(result.stages))]
    if isinstance(result, HeightResult):
        return [height_panel(result, h) for h in range(len(result.heights))]
    return [result]


def _check_lengths(runs: Sequence[Run]) -> None:
    for run in runs:
        if run.strides > MAX_ANIMATED_STRIDES:
            raise NavreachError(
                f"cannot animate a run of {run.strides} strides ({run.policy}); an animation shows at most {MAX_ANIMATED_STRIDES}"
                " (simulate fewer with --steps, or draw the run without --animate)"
            )


def frame_times(model: HopperModel, runs: Sequence[Run]) -> np.ndarray:
    """The model time of each distinct frame, from 0 (the first apex) to the end of the
    last run's final fall (see the module docstring).

    ``FRAMES_PER_STRIDE`` frames per stride of the longest run (the one whose last apex
    comes latest), evenly spaced over each stride: by
    ``step = stride_time(model) / FRAMES_PER_STRIDE`` for one apex height, by the stride's
    own length over ``FRAMES_PER_STRIDE`` with apex-height modes; then
    ``ceil(tail / step)`` frames spread evenly over the tail, the time after the longest
    run's last apex until every run has landed; and the frame at 0.  (With apex-height
    modes ``stride_time`` is that of the lowest height, the shortest stride.)
    """
    step = stride_time(model) / FRAMES_PER_STRIDE
    end = max(float(timed_mass_center_path(model, run)[0][-1]) for run in runs)
    if all(run.heights is None for run in runs):
        longest = max(run.strides for run in runs)
        strides = np.arange(longest * FRAMES_PER_STRIDE + 1) * step
    else:
        apexes = max((apex_times(model, run) for run in runs), key=lambda t: float(t[-1]))
        spread = np.arange(FRAMES_PER_STRIDE) / FRAMES_PER_STRIDE
        within = (apexes[:-1, None] + np.diff(apexes)[:, None] * spread).ravel()
        strides = np.append(within, apexes[-1])
    tail = end - float(strides[-1])
    count = max(0, math.ceil(tail / step))
    rest = float(strides[-1]) + np.arange(1, count + 1) * (tail / count) if count else np.empty(0)
    return np.concatenate([strides, rest])


def draw_animation(
    result: _Result,
    runs: Sequence[Any],
    max_k: int | None = None,
    outlines: bool = False,
    label_bands: bool = True,
    dpi: float = ANIMATION_DPI,
) -> FuncAnimation:
    """The animation of *runs* on *result* (see the module docstring), not yet written.

    What does not move (the sets, axes, legends and titles) is drawn once, at *dpi*, into
    an image behind the moving parts, so that a frame costs only what moves; the
    animation must therefore be saved at that *dpi* (:func:`save_animation` does).

    Parameters
    ----------
    result
        A result of a hopper scenario, of an obstacle course (a funnel panel per
        stage) or of apex-height modes (a funnel panel per apex height).
    runs
        At least one run, as for :func:`~navreach.plotting.plot_funnel`.
    max_k, outlines, label_bands
        As for :func:`~navreach.plotting.plot_funnel`, for the funnel panels.
    dpi
        The resolution it will be saved at; the figure's size is rounded to an even
        number of pixels each way (video codecs need it).

    Returns
    -------
    FuncAnimation
        Its figure is an Agg figure; ``animation.save(path, dpi=dpi)`` writes it.

    Raises
    ------
    NavreachError
        For a result that is not of a hopper scenario, no runs, a run of another
        scenario or of more than ``MAX_ANIMATED_STRIDES`` strides, or a *max_k* below 1.
    """
    check_animation(result, runs)
    views = _views(result)
    for view in views:
        shown_bands(view, max_k)
    plotted = checked_runs(result, runs)
    _check_lengths(plotted)
    model = result.scenario.hopper
    assert model is not None
    times = frame_times(model, plotted)

    course = isinstance(result, (CourseResult, HeightResult, CourseHeightResult))
    rows, n = (len(result.heights), len(result.sets.stages)) if isinstance(result, CourseHeightResult) else (1, len(views))
    width, height = COURSE_ANIMATION_SIZE if course else ANIMATION_SIZE
    fig = new_figure(_even_size(dpi, (width, height + GRID_ROW_HEIGHT * (rows - 1))))
    fig.set_dpi(dpi)
    if course:
        # The stage (or height) panels in a row, or a grid of heights by stages; below,
        # the sagittal plane and x(t), half the width each (x(t)'s label needs room).
        cols = 2 * max(n, 2)
        grid = fig.add_gridspec(rows + 1, cols, height_ratios=[1.15] * rows + [1.0])
        step = cols // n
        funnels = [fig.add_subplot(grid[r, s * step:(s + 1) * step]) for r in range(rows) for s in range(n)]
        sagittal, clock = fig.add_subplot(grid[rows, : cols // 2]), fig.add_subplot(grid[rows, cols // 2:])
        if isinstance(result, CourseHeightResult):
            handles = draw_course_height_funnels(funnels, result, views, plotted, max_k, outlines, label_bands, draw_runs=False)
        elif isinstance(result, HeightResult):
            handles = draw_height_funnels(funnels, result, views, plotted, max_k, outlines, label_bands, draw_runs=False)
        else:
            assert isinstance(result, CourseResult)
            handles = draw_stage_funnels(funnels, result, views, [], max_k, outlines, label_bands)
    else:
        grid = fig.add_gridspec(2, 2, width_ratios=[1.0, 1.3], height_ratios=[1.25, 1.0])
        funnel, sagittal, clock = fig.add_subplot(grid[:, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
        funnels = [funnel]
        assert isinstance(result, ReachResult)
        handles = draw_funnel(funnel, result, plotted, max_k, outlines, label_bands, named=False, draw_runs=False)
    handles += draw_sagittal(sagittal, result, plotted, named=False, draw_runs=False)
    handles += run_legend_handles(plotted)
    _draw_clock(clock, model, plotted, float(times[-1]))
    others: list[str] = []
    movers = []
    for i, run in enumerate(plotted):
        color, marker = policy_style(run.policy, others)  # the colours the legend gives the runs
        movers.append(_Mover(result, model, run, (color, marker), i, (funnels, sagittal, clock)))

    unique: dict[str, Any] = {}
    for handle in handles:
        unique.setdefault(handle.get_label(), handle)
    fig.legend(handles=list(unique.values()), loc="outside lower center", ncol=min(6, len(unique)), fontsize=8, frameon=False)
    sc = result.scenario
    fig.suptitle(f"{sc.name}: {sc.description}" if sc.description else sc.name, fontsize=11)
    now = clock.axvline(0.0, color="0.3", linewidth=0.8, zorder=1)
    for mover in movers:
        mover.show(float(times[-1]))  # the longest texts, for the layout
    clock.set_title("mass-center x against time", fontsize=10)
    # The time is a text inside the axes, not a title: an axes title is lined up with
    # the axes' other titles, which are hidden once the still parts are drawn (below).
    timer = clock.text(0.99, 0.96, _clock_text(float(times[-1])), transform=clock.transAxes, ha="right", va="top", fontsize=8,
                       zorder=5, bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.5})
    fig.canvas.draw()
    if _fit_xlabel(clock):
        fig.canvas.draw()  # the layout again, with room for the wrapped label
    # The layout is fixed once: the texts that change from frame to frame must not move
    # the panels (and a figure with a layout engine is drawn twice per frame saved).
    fig.set_layout_engine(None)
    moving = [now, timer, *(artist for mover in movers for artist in mover.show(0.0))]
    _draw_behind(fig, moving)

    def show(t: float) -> list[Any]:
        now.set_xdata([t, t])
        timer.set_text(_clock_text(t))
        return [now, timer, *(artist for mover in movers for artist in mover.show(t))]

    frames = [*times.tolist(), *[float(times[-1])] * HOLD_FRAMES]
    return FuncAnimation(fig, show, frames=frames, blit=False, repeat=False, cache_frame_data=False)


def save_animation(
    result: _Result,
    path: str | os.PathLike[str],
    runs: Sequence[Any],
    dpi: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    **options: Any,
) -> AnimationInfo:
    """Animate *runs* on *result* (:func:`draw_animation`) and write it to *path*.

    The format comes from the suffix: ``.gif`` (Pillow) or ``.mp4`` (ffmpeg, when it is
    installed).  The file is written atomically: on any failure no file appears and a
    file already at *path* is left as it was.

    Parameters
    ----------
    dpi
        Resolution (default ``ANIMATION_DPI``).
    progress
        Called with ``(frame, frames)`` after each frame is drawn.
    **options
        ``max_k``, ``outlines`` and ``label_bands`` of :func:`draw_animation`.

    Raises
    ------
    NavreachError
        For an unknown suffix, an MP4 without ffmpeg, a resolution out of range, and as
        :func:`draw_animation`; all of them before anything is drawn.
    """
    target = Path(path)
    suffix = target.suffix.lower()
    kind = ANIMATION_FORMATS.get(suffix)
    if kind is None:
        given = f"suffix {target.suffix!r}" if target.suffix else "no suffix"
        raise NavreachError(f"{path}: cannot write: {given}; an animation file ends in {', '.join(ANIMATION_FORMATS)}")
    if kind == "ffmpeg" and not writers.is_available("ffmpeg"):
        raise NavreachError(f"{path}: cannot write an MP4: it needs ffmpeg, which is not installed; a .gif works without it")
    dpi = ANIMATION_DPI if dpi is None else dpi
    low, high = _DPI_RANGE
    if not (isinstance(dpi, (int, float)) and not isinstance(dpi, bool) and low <= dpi <= high):
        raise NavreachError(f"the resolution of an animation must be between {low} and {high} dpi, got {dpi!r}")
    unknown = set(options) - {"max_k", "outlines", "label_bands"}
    if unknown:
        raise TypeError(f"unknown animation options: {', '.join(sorted(unknown))}")
    check_animation(result, runs)
    for view in _views(result):
        shown_bands(view, options.get("max_k"))
    model = result.scenario.hopper
    assert model is not None
    plotted = checked_runs(result, runs)
    _check_lengths(plotted)
    times = frame_times(model, plotted)
    count = len(times)
    writer = PillowWriter(fps=FRAMES_PER_SECOND) if kind == "pillow" else FFMpegWriter(fps=FRAMES_PER_SECOND)
    # The output's folder is checked (by atomic_output) before anything is drawn.
    with atomic_output(target) as tmp, tempfile.TemporaryDirectory(prefix="navreach-") as folder:
        animation = draw_animation(result, plotted, dpi=dpi, **options)
        # The writers pick the format from the file's suffix, which the temporary file
        # of atomic_output lacks: draw into a private folder, then copy.
        drawn = Path(folder) / f"animation{suffix}"
        animation.save(drawn, writer=writer, dpi=dpi, progress_callback=progress)
        shutil.copyfile(drawn, tmp)
    return AnimationInfo(target, count, (count + HOLD_FRAMES) / FRAMES_PER_SECOND, float(times[-1]))


def _even_size(dpi: float, size: tuple[float, float] = ANIMATION_SIZE) -> tuple[float, float]:
    """*size* (inches), rounded to an even number of pixels each way at *dpi*."""
    return tuple(2 * round(side * dpi / 2) / dpi for side in size)  # type: ignore[return-value]


class _Backdrop(Artist):
    """The still parts of a figure, drawn once: each draw copies their pixels back into
    the Agg renderer's buffer (as blitting does), under whatever is drawn after it."""

    def __init__(self, region: Any) -> None:
        super().__init__()
        self.region = region
        self.set_zorder(-1)  # before the axes

    def draw(self, renderer: Any) -> None:
        renderer.restore_region(self.region)


def _draw_behind(fig: Figure, moving: Sequence[Artist]) -> None:
    """Draw everything in *fig* but the *moving* artists once, into a backdrop behind
    them, and hide it: each frame then draws the backdrop and what moves, not every tick
    and text again."""
    keep = {id(artist) for artist in moving}
    for artist in moving:
        artist.set_visible(False)
    canvas: Any = fig.canvas  # the Agg canvas of new_figure
    canvas.draw()
    backdrop = _Backdrop(canvas.copy_from_bbox(fig.bbox))
    for artist in moving:
        artist.set_visible(True)
    for ax in fig.axes:
        for child in ax.get_children():  # the sets, axis, spines, titles, the axes' patch
            if id(child) not in keep:
                child.set_visible(False)
    for child in fig.get_children():
        if child is not fig.patch and not isinstance(child, Axes):  # legends, the title
            child.set_visible(False)
    # The moving parts stay clipped to their axes' (now hidden) patches.
    fig.add_artist(backdrop)


# --------------------------------------------------------------------------------------
# The panels' moving parts


def _clock_text(t: float) -> str:
    return f"t = {t:.2f} s"


def _draw_clock(ax: Axes, model: HopperModel, runs: Sequence[Run], end: float) -> None:
    """The x-t panel: the axes, the apex times and the encoded obstacles' x ranges."""
    xs = np.concatenate([timed_mass_center_path(model, run)[1][:, 0] for run in runs])
    segments = np.array([[seg.start[0], seg.end[0]] for ob in model.obstacles for seg in ob.segments], dtype=np.float64)
    lo, hi = min(xs.min(), segments.min()), max(xs.max(), segments.max())
    pad = 0.08 * max(hi - lo, 1e-3)
    ax.set_xlim(0.0, end)
    ax.set_ylim(lo - pad, hi + pad)
    for a, b in segments:
        ax.axhspan(min(a, b), max(a, b), color=SEGMENT_COLOR, alpha=0.15, linewidth=0, zorder=0)
    bands = "red bands: x of the encoded obstacles" if model.course else "red band: x of the encoded obstacle"
    ax.set_ylabel("x [m]")
    if model.apex_heights:
        # The strides differ in length with the apex heights: each run's own apex times.
        for t in sorted({float(t) for run in runs for t in apex_times(model, run)[1:]}):
            ax.axvline(t, color="0.85", linewidth=0.6, zorder=0)
        ax.set_xlabel(f"t [s] (grey lines: apex times; {bands})")
        return
    T = stride_time(model)
    for n in range(1, int(end // T) + 1):
        ax.axvline(n * T, color="0.85", linewidth=0.6, zorder=0)
    ax.set_xlabel(f"t [s] (grey lines: apex times, every {figure_number(T)} s; {bands})")


def _fit_xlabel(ax: Axes) -> bool:
    """Wrap *ax*'s x label onto as many lines as it needs to be no wider than the axes
    (the figure drawn once already, so that the layout has placed it); whether it changed."""
    renderer = ax.figure.canvas.get_renderer()  # type: ignore[attr-defined]  # the Agg canvas of new_figure
    label = ax.xaxis.label
    wide, room = label.get_window_extent(renderer).width, ax.get_window_extent(renderer).width
    text = label.get_text()
    if wide <= room or not text:
        return False
    label.set_text(textwrap.fill(text, max(12, int(len(text) * room / wide))))
    return True


class _Mover:
    """One run's moving artists in the panels (the funnel, or one per stage of a course
    or per apex height, the sagittal plane and x(t)), and what they show at time t."""

    def __init__(
        self,
        result: _Result,
        model: HopperModel,
        run: Run,
        style: tuple[Any, str],
        index: int,
        panels: tuple[list[Axes], Axes, Axes],
    ) -> None:
        self.run, self.model = run, model
        self.times, self.path = timed_mass_center_path(model, run)
        self.stride = stride_time(model)
        self.apex_times = apex_times(model, run)
        self.heights = apex_heights(model, run)
        self.X = run.apex_array
        # The panel of each apex state: its stage of a course, its apex height's index
        # with apex-height modes, its mode (stage, height) in the grid of a course with
        # apex heights, 0 throughout for one obstacle.  hop[i]: stride i is drawn dashed
        # from its panel to where it lands (to another apex height, within the stage).
        self.hop = np.zeros(run.strides, dtype=bool)
        if isinstance(result, CourseHeightResult):
            levels = [float(y) for y in result.heights]
            stages = np.asarray(run.stages, dtype=np.int64)
            modes = np.asarray([levels.index(float(y)) for y in self.heights], dtype=np.int64)
            self.stages = np.asarray([mode_panels(result).index((s, h)) for s, h in zip(stages.tolist(), modes.tolist())], dtype=np.int64)
            self.hop = (stages[:-1] == stages[1:]) & (modes[:-1] != modes[1:])
            self.places = [""] * len(self.X)
            for h, y in enumerate(levels):
                mine = np.flatnonzero(modes == h)
                if len(mine):
                    cc = classify_course_height_states(result, h, stages[mine], self.X[mine])
                    for i, region, steps in zip(mine.tolist(), cc.regions.tolist(), cc.steps.tolist()):
                        self.places[i] = f"{y:g} m, {_course_place(region, steps, int(stages[i]))}"
        elif isinstance(result, CourseResult):
            self.stages = np.asarray(run.stages, dtype=np.int64)
            cc = classify_course_states(result, self.stages, self.X)
            self.places = [_course_place(r, k, s) for r, k, s in zip(cc.regions.tolist(), cc.steps.tolist(), self.stages.tolist())]
        elif isinstance(result, HeightResult):
            levels = [float(y) for y in result.heights]
            self.stages = np.asarray([levels.index(float(y)) for y in self.heights], dtype=np.int64)
            self.hop = self.stages[:-1] != self.stages[1:]
            self.places = [""] * len(self.X)
            for h, y in enumerate(levels):
                mine = np.flatnonzero(self.stages == h)
                if len(mine):
                    hc = classify_height_states(result, h, self.X[mine])
                    for i, region, steps in zip(mine.tolist(), hc.regions.tolist(), hc.steps.tolist()):
                        self.places[i] = _height_place(region, steps, y)
        else:
            self.stages = np.zeros(len(self.X), dtype=np.int64)
            classes = classify_states(result, self.X)
            self.places = [_place(region, steps) for region, steps in zip(classes.regions.tolist(), classes.steps.tolist())]
        color, marker = style
        funnels, sagittal, clock = panels
        edge: dict[str, Any] = {"markeredgecolor": "black", "markeredgewidth": 0.6}
        self.traces = [funnel.plot([], [], color=color, linewidth=1.4, marker=marker, markersize=4.5,
                                   markeredgecolor="white", markeredgewidth=0.6, zorder=4)[0] for funnel in funnels]
        # With apex-height modes, the strides from a panel's height to another: dashed, to
        # a hollow marker where they land (that state is drawn, filled, in its own panel).
        dashed = isinstance(result, (HeightResult, CourseHeightResult))
        self.hops = [funnel.plot([], [], color=color, linewidth=1.4, linestyle=HOP_STYLE, zorder=4)[0] for funnel in funnels] if dashed else []
        self.landings = [funnel.plot([], [], linestyle="none", marker=marker, markersize=4.5, markerfacecolor="white",
                                     markeredgecolor=color, markeredgewidth=1.0, zorder=4)[0] for funnel in funnels] if dashed else []
        funnels[int(self.stages[0])].plot(*self.X[0], linestyle="none", marker="*", markersize=13, color=color, zorder=5, **edge)
        self.rings = [funnel.plot([], [], linestyle="none", marker="o", markersize=11, markerfacecolor="none",
                                  markeredgecolor="black", markeredgewidth=1.4, zorder=6)[0] for funnel in funnels]
        self.line = sagittal.plot([], [], color=color, linewidth=1.5, zorder=4)[0]
        self.apexes = sagittal.plot([], [], linestyle="none", marker=marker, markersize=4, color=color, zorder=5, **edge)[0]
        sagittal.plot(self.X[0, 0], self.heights[0], linestyle="none", marker="*", markersize=12, color=color, zorder=6, **edge)
        self.body = sagittal.plot([], [], linestyle="none", marker="o", markersize=8, color=color, zorder=7, **edge)[0]
        self.x_line = clock.plot([], [], color=color, linewidth=1.5, zorder=3)[0]
        self.x_now = clock.plot([], [], linestyle="none", marker="o", markersize=6, color=color, zorder=4, **edge)[0]
        self.text = clock.text(0.01, 0.96 - 0.12 * index, "", transform=clock.transAxes, ha="left", va="top", fontsize=8,
                               color=color, zorder=5, bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.5})

    def show(self, t: float) -> list[Any]:
        """Move the artists to time *t*; return them."""
        # The last apex reached (apex n at n strides for one apex height).
        n = int(np.searchsorted(self.apex_times, t + _APEX_SLACK * self.stride, side="right")) - 1
        n = min(max(n, 0), self.run.strides)
        drawn = self._path_until(t)
        X = self.X[: n + 1]
        stages = self.stages[: n + 1]
        for s, (trace, ring) in enumerate(zip(self.traces, self.rings)):
            mine = np.flatnonzero(stages == s)
            trace.set_data(*_broken(X, mine))
            ring.set_data(([X[-1, 0]], [X[-1, 1]]) if stages[-1] == s else ([], []))
        for s, (hop, landing) in enumerate(zip(self.hops, self.landings)):
            away = [i for i in range(n) if stages[i] == s and self.hop[i]]
            pairs = [X[i:i + 2] for i in away]
            hop.set_data(*(np.vstack([np.vstack([p, [np.nan, np.nan]]) for p in pairs]).T if pairs else ([], [])))
            landing.set_data(X[[i + 1 for i in away], 0], X[[i + 1 for i in away], 1])
        self.line.set_data(drawn[:, 0], drawn[:, 1])
        self.apexes.set_data(X[:, 0], self.heights[: n + 1])
        self.body.set_data([drawn[-1, 0]], [drawn[-1, 1]])
        clock_t = np.append(self.times[: len(drawn) - 1], min(t, float(self.times[-1])))
        self.x_line.set_data(clock_t, drawn[:, 0])
        self.x_now.set_data([clock_t[-1]], [drawn[-1, 0]])
        self.text.set_text(f"{self.run.policy}: apex {n} of {self.run.strides}, {self.places[n]}")
        return [*self.traces, *self.hops, *self.landings, *self.rings, self.line, self.apexes, self.body, self.x_line, self.x_now, self.text]

    def _path_until(self, t: float) -> np.ndarray:
        """The drawn path up to time *t*, its last point the mass center at *t*."""
        times, path = self.times, self.path
        if t >= times[-1]:
            return path
        i = int(np.searchsorted(times, t, side="right"))  # times[i - 1] <= t < times[i]
        a, b = times[i - 1], times[i]
        w = 0.0 if b == a else (t - a) / (b - a)
        return np.vstack([path[:i], path[i - 1] + w * (path[i] - path[i - 1])])


#: A frame at apex n's time, up to rounding, shows apex n as reached.
_APEX_SLACK = 1e-9


def _broken(X: np.ndarray, mine: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The states ``X[mine]`` as a line's data, broken (a NaN) where *mine* skips an index:
    a run's states of one apex height need not be consecutive (a course's stage are)."""
    if not len(mine):
        return np.empty(0), np.empty(0)
    parts = np.split(X[mine], np.flatnonzero(np.diff(mine) > 1) + 1)
    joined = np.vstack([np.vstack([part, [np.nan, np.nan]]) for part in parts])[:-1]
    return joined[:, 0], joined[:, 1]


def _height_place(region: str, steps: int, y: float) -> str:
    """Where an apex state of apex-height modes is: ``0.85 m, in P^h_3 (3 to G)``."""
    if region == "reachable":
        return f"{y:g} m, in $P^h_{{{steps}}}$ ({steps} to G)"
    return f"{y:g} m, " + {"goal": "in $G_h$", "obstacle": "in $O_h$", "lost": "lost (in no set)", "outside": "outside D"}.get(region, region)


def _course_place(region: str, steps: int, stage: int) -> str:
    """Where an apex state of a course is: ``stage 1, in P_3 (3 to the end)``, ``done``."""
    if region == "reachable":
        return f"stage {stage}, in $P^{{({stage})}}_{{{steps}}}$ ({steps} to the end)"
    if region == "goal":
        return "past the last obstacle: done"
    return f"stage {stage}, " + {"obstacle": "in the avoid set", "deadlock": "in the deadlock set", "lost": "lost (in no set)",
                                 "outside": "outside D"}.get(region, region)


def _place(region: str, steps: int) -> str:
    """Where an apex state is, for the x-t panel's text: ``in P_3``, ``in G``, ``lost``."""
    if region == "reachable":
        return f"in $P_{{{steps}}}$ ({steps} to G)"
    return {"goal": "in G", "obstacle": "in O", "lost": "lost (in no set)", "outside": "outside D"}.get(region, region)
