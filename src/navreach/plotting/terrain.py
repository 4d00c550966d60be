"""The figure of `navreach terrain --plot`: a profile, its points, its features and the
obstacle segments placed over them.

The measured points are grey dots (a thinned sample when there are many), the height
profile a black line (gaps of no returns shaded grey down the figure), each feature a
light red band from rim to rim with its name, and its segments red, one leg length above
the profile's hull; the apex height is a dashed line, so that a segment reaching it shows.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib import rc_context
from matplotlib.figure import Figure

from ..errors import NavreachError
from ..files import atomic_output
from ..terrain import Detection
from .canvas import new_figure
from .colors import SEGMENT_COLOR, TERRAIN_COLOR

__all__ = ["MAX_DRAWN_POINTS", "draw_terrain", "figure_format", "save_terrain_figure"]

#: At most this many measured points are drawn (an evenly spaced sample of the rest).
MAX_DRAWN_POINTS: int = 20000

_POINT_COLOR = "#9e9e9e"
_FEATURE_COLOR = "#f4c7c3"
_GAP_COLOR = "#e0e0e0"
_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}
_NO_DATE: dict[str, dict[str, None]] = {"pdf": {"CreationDate": None}, "svg": {"Date": None}, "png": {}}


def draw_terrain(detection: Detection, apex_height: float) -> Figure:
    """The figure of *detection* (see the module docstring), on its own canvas."""
    profile = detection.profile
    x, y = profile.x, profile.y
    finite = np.isfinite(y)
    width = max(6.0, min(16.0, 2.0 * (x[-1] - x[0])))
    fig = new_figure((width, 3.6))
    ax = fig.add_subplot()
    if profile.points is not None:
        pts = profile.points
        if len(pts) > MAX_DRAWN_POINTS:
            pts = pts[np.linspace(0, len(pts) - 1, MAX_DRAWN_POINTS).astype(np.int64)]
        ax.scatter(pts[:, 0], pts[:, 1], s=2, color=_POINT_COLOR, linewidths=0, label="points", zorder=1)
    low = float(y[finite].min()) if finite.any() else 0.0
    # The profile, broken at gaps of no returns; the gaps shaded.
    shown = np.where(finite, y, np.nan)
    ax.plot(x, shown, color=TERRAIN_COLOR, linewidth=1.4, label="height profile", zorder=3)
    gap_start = np.flatnonzero(~finite & np.concatenate([[True], finite[:-1]]))
    gap_end = np.flatnonzero(~finite & np.concatenate([finite[1:], [True]]))
    for a, b in zip(gap_start, gap_end):
        ax.axvspan(x[a], x[b], color=_GAP_COLOR, zorder=0, label="no returns" if a == gap_start[0] else None)
    top = apex_height
    for i, f in enumerate(detection.features):
        lo, hi = f.x_range
        ax.axvspan(lo, hi, color=_FEATURE_COLOR, alpha=0.6, zorder=0, label="features" if i == 0 else None)
        for j, ((x1, y1), (x2, y2)) in enumerate(f.segments):
            ax.plot([x1, x2], [y1, y2], color=SEGMENT_COLOR, linewidth=2.2, zorder=4, label="segments" if i == j == 0 else None)
        ax.annotate(f.name, ((lo + hi) / 2, f.top), xytext=(0, 6), textcoords="offset points", ha="center", fontsize=8)
        top = max(top, f.top)
    ax.axhline(apex_height, color="#555555", linestyle="--", linewidth=0.9, label="apex height")
    ax.set_xlim(x[0], x[-1])
    ax.set_ylim(low - 0.1, top + 0.12)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=6, fontsize=8, frameon=False)
    ax.set_title(f"{Path(profile.source).name}: {len(detection.features)} features; {detection.rule()}", fontsize=8, wrap=True)
    return fig


def figure_format(path: str | os.PathLike[str]) -> str:
    """The format of a figure file by its suffix (checked before anything is drawn).

    Raises
    ------
    NavreachError
        For a suffix other than ``.png``, ``.pdf`` or ``.svg``.
    """
    target = Path(path)
    fmt = _FORMATS.get(target.suffix.lower())
    if fmt is None:
        given = f"suffix {target.suffix!r}" if target.suffix else "no suffix"
        raise NavreachError(f"{path}: cannot write: {given}; a figure file ends in {', '.join(_FORMATS)}")
    return fmt


def save_terrain_figure(fig: Figure, path: str | os.PathLike[str], dpi: float = 100) -> Path:
    """Write *fig* to *path* (``.png``, ``.pdf`` or ``.svg``) atomically, with no date.

    Raises
    ------
    NavreachError
        For another suffix, or a file that cannot be written.
    """
    target = Path(path)
    fmt = figure_format(target)
    with atomic_output(target) as tmp, rc_context({"svg.hashsalt": "navreach"}):
        fig.savefig(tmp, format=fmt, dpi=dpi, metadata=_NO_DATE[fmt])
    return target
