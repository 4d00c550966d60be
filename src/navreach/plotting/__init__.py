"""Figures of computed results: the apex-plane funnel and the sagittal plane (Figure 6).

This is the only part of navreach that imports matplotlib; nothing else imports it, so
``import navreach`` stays free of it and ``navreach plot`` imports it only when run.
Figures are drawn on Agg canvases (:class:`matplotlib.figure.Figure`), never through
pyplot.

Typical use::

    import navreach
    from navreach.plotting import plot_funnel, save_figure
    from navreach.runs import read_run

    result = navreach.read_result("gap.h5")
    run = navreach.simulate(result, [-0.5, 0.3])
    save_figure(result, "gap.png", kind="both", runs=[run, read_run("gap-max-accel.json")])
    fig = plot_funnel(result, [run], max_k=8)    # a Figure (shown in Jupyter); ax= draws into yours

    robust = navreach.read_result("gap-robust.h5")           # compute: the robust sets C_k
    nominal = navreach.read_result("gap-robust-nominal.h5")  # compute --nominal
    save_figure(nominal, "compare.png", compare=robust)      # the two funnels side by side
    save_animation(result, "run.gif", [run])                 # the run hop by hop

See ``docs/figures.md`` for what each figure shows.  Run files are read and checked by
:mod:`navreach.runs`; ``read_run``, ``parse_run``, ``check_run`` and ``RunFile`` (the
:class:`navreach.Run` it reads) are importable from here as well.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazyload import lazy_exports

#: Where each public name lives.  They are imported on first use (PEP 562), so that a
#: module of the package (``navreach.plotting.figure``) can be imported alone: ``navreach
#: plot`` draws a figure without the animation module, and settles how matplotlib builds
#: its artists before any is made (:mod:`navreach.plotting.lean`).
_EXPORTS = {
    "RunFile": ".runs",
    "check_run": ".runs",
    "parse_run": ".runs",
    "read_run": ".runs",
    "ANIMATION_FORMATS": "animate",
    "FRAMES_PER_STRIDE": "animate",
    "HOLD_FRAMES": "animate",
    "AnimationInfo": "animate",
    "draw_animation": "animate",
    "frame_times": "animate",
    "save_animation": "animate",
    "BAND_COLORMAP": "colors",
    "DISTURBANCE_COLOR": "colors",
    "GOAL_COLOR": "colors",
    "LOST_COLOR": "colors",
    "OBSTACLE_COLOR": "colors",
    "OUTSIDE_COLOR": "colors",
    "SEGMENT_COLOR": "colors",
    "TERRAIN_COLOR": "colors",
    "band_colors": "colors",
    "FORMATS": "figure",
    "KINDS": "figure",
    "check_same_state": "figure",
    "default_kind": "figure",
    "draw_figure": "figure",
    "panel_names": "figure",
    "save_figure": "figure",
    "disturbance_text": "funnel",
    "plot_funnel": "funnel",
    "STANCE_DIP": "sagittal",
    "mass_center_path": "sagittal",
    "plot_sagittal": "sagittal",
}


__all__ = [
    "save_animation",
    "draw_animation",
    "frame_times",
    "AnimationInfo",
    "ANIMATION_FORMATS",
    "FRAMES_PER_STRIDE",
    "HOLD_FRAMES",
    "plot_funnel",
    "plot_sagittal",
    "draw_figure",
    "save_figure",
    "default_kind",
    "check_same_state",
    "panel_names",
    "disturbance_text",
    "read_run",
    "parse_run",
    "check_run",
    "RunFile",
    "mass_center_path",
    "band_colors",
    "KINDS",
    "FORMATS",
    "STANCE_DIP",
    "GOAL_COLOR",
    "OBSTACLE_COLOR",
    "LOST_COLOR",
    "OUTSIDE_COLOR",
    "TERRAIN_COLOR",
    "SEGMENT_COLOR",
    "DISTURBANCE_COLOR",
    "BAND_COLORMAP",
]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals(), __all__)


if TYPE_CHECKING:  # the same names, for type checkers and editors (re-exported through __all__)
    from ..runs import RunFile, check_run, parse_run, read_run
    from .animate import ANIMATION_FORMATS, FRAMES_PER_STRIDE, HOLD_FRAMES, AnimationInfo, draw_animation, frame_times, save_animation
    from .colors import (
        BAND_COLORMAP,
        DISTURBANCE_COLOR,
        GOAL_COLOR,
        LOST_COLOR,
        OBSTACLE_COLOR,
        OUTSIDE_COLOR,
        SEGMENT_COLOR,
        TERRAIN_COLOR,
        band_colors,
    )
    from .figure import FORMATS, KINDS, check_same_state, default_kind, draw_figure, panel_names, save_figure
    from .funnel import disturbance_text, plot_funnel
    from .sagittal import STANCE_DIP, mass_center_path, plot_sagittal
