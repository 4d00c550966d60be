"""The apex-plane funnel figure (Figure 6, left column; Figure 1, right).

The state plane (x horizontal, xdot vertical for the hopper) over the box around D: the
goal set G, the obstacle set O, the minimum-step partition P_1 .. P_K in shades of blue
that get lighter as k grows, and the rest of D ("as good as lost", no R_k reaches G
within K steps) in white.  Runs are drawn on top as dots joined by lines.

A robust result (a scenario with a ``disturbance`` W, see :mod:`navreach.reach`) is drawn
the same way with its own sets: the bands are the robust partition ``P_k = C_k \\ C_{k-1}``
(from there the task is done within k strides whatever the disturbance), white is "in D
but in no C_k", the title states W's size and W itself is drawn to scale in a framed
corner of the axes, so that the disturbance can be measured against the sets.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import BoundaryNorm, ListedColormap, to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.offsetbox import AnchoredOffsetbox, AuxTransformBox, HPacker, TextArea
from matplotlib.patches import Patch, PathPatch, Polygon
from matplotlib.path import Path

from ..control import boundary_segments, classify_states
from ..errors import NavreachError
from ..geometry.planar import inscribed_disc
from ..result import HeightResult, ReachResult
from ..runs import Run, checked_runs
from .canvas import new_figure
from .colors import (
    BAND_LIGHTEST,
    DEADLOCK_HATCH,
    DISTURBANCE_COLOR,
    GOAL_COLOR,
    LOST_COLOR,
    OBSTACLE_COLOR,
    OUTLINE_LIGHTEST,
    OUTSIDE_COLOR,
    band_colors,
    policy_style,
)
from .labels import axis_label, figure_number, math_name, run_label

__all__ = [
    "plot_funnel",
    "draw_funnel",
    "shown_bands",
    "check_funnel",
    "domain_limits",
    "disturbance_text",
    "draw_band_colorbar",
    "draw_apex_runs",
    "run_legend_handles",
    "FunnelScale",
    "draw_hatched",
]

#: A band is labelled with its k only where a disc of this radius (a fraction of the
#: axes' width and height) fits inside its largest piece, so that labels stay inside.
LABEL_ROOM = 0.018

#: The corner region (a fraction of the axes' width and height) that the framed W box
#: needs; W goes to the corner where this region covers the fewest sets and run states.
W_CORNER = (0.3, 0.12)

#: The width (points) of the stroke in its own colour around each filled set.
#:
#: A PDF or SVG viewer antialiases each fill on its own: where two fills of different
#: colours meet, each covers part of the pixels on the edge and the white beneath shows
#: through both, a light hairline.  Each set is drawn as one path (so its own pieces
#: share no antialiased edge) and stroked with its own colour: the stroke dilates the set
#: by half its width, so that at a shared edge the earlier set reaches under the later
#: one and the later one's antialiased edge lies on the earlier colour instead of white.
#: 0.3 pt is one pixel at 240 dpi, the least overlap that hides the edge at 250 dpi; the
#: joins are round, so the dilation is half the width everywhere (a miter join would add
#: a spike at every sharp corner, at the thin tips of the bands).  The sets are drawn in
#: a fixed order (the bands by k, then G and O), so where they meet the later one's
#: boundary is 0.15 pt beyond its true place, invisible at any resolution a figure is
#: read at.
SEAM_STROKE = 0.3

#: The corners W may go to, in the order they are preferred on a tie.
_CORNERS = (("lower left", (0, 0)), ("upper left", (0, 1)), ("lower right", (1, 0)), ("upper right", (1, 1)))


@dataclass(frozen=True)
class FunnelScale:
    """What the panels of a comparison share.

    Attributes
    ----------
    count
        The largest k coloured: band k has ``band_colors(count)[k - 1]`` in every panel.
    limits
        ``(xlo, xhi, ylo, yhi)``, the same axes limits for every panel.
    """

    count: int
    limits: tuple[float, float, float, float]


def check_funnel(result: ReachResult) -> None:
    """Raise NavreachError unless *result* has a planar state (the funnel needs one)."""
    n = result.problem.system.n
    if n != 2:
        raise NavreachError(
            f"the funnel figure needs a planar state (2 components); scenario {result.scenario.name!r} has {n}"
        )


def shown_bands(result: ReachResult, max_k: int | None = None) -> int:
    """The largest k drawn: the last non-empty P_k with k <= *max_k* (and <= K); 0 for none.

    Raises
    ------
    NavreachError
        For a *max_k* below 1.
    """
    if max_k is not None and (isinstance(max_k, bool) or not isinstance(max_k, (int, np.integer)) or max_k < 1):
        raise NavreachError(f"max_k must be an integer >= 1, got {max_k!r}")
    limit = result.sets.K if max_k is None else min(int(max_k), result.sets.K)
    filled = [k for k in range(1, limit + 1) if not result.P[k].is_empty()]
    return max(filled, default=0)


def domain_limits(result: ReachResult) -> tuple[float, float, float, float]:
    """``(xlo, xhi, ylo, yhi)``: the bounding box of D, the funnel's axes limits."""
    D = _vertices(result.problem.domain)
    (xlo, ylo), (xhi, yhi) = D.min(axis=0), D.max(axis=0)
    return float(xlo), float(xhi), float(ylo), float(yhi)


def disturbance_text(result: ReachResult) -> str | None:
    """W's size as a figure states it, ``W: x ±0.01 m, xdot ±0.01 m/s``; None when nominal.

    Per component: ``±h`` for an interval symmetric about 0, ``= v`` for a single value,
    ``[lo, hi]`` otherwise (decided at the 3 significant digits shown).  A W that is not
    a box (a point or a segment along an axis counts as one) is described by its
    bounding box: ``W within x ..., ...``.  Names are typeset as on the axes (``xdot``
    with a dot).
    """
    W = result.problem.disturbance
    if not result.robust or W is None:
        return None
    sc = result.scenario
    V = np.asarray(W.vertices).astype(np.float64).reshape(-1, W.dim)
    lo, hi = V.min(axis=0), V.max(axis=0)
    parts = []
    for name, unit, a, b in zip(sc.state_names, sc.units, lo, hi):
        if figure_number(a) == figure_number(b):
            size = f"= {figure_number(a)}"
        elif figure_number(-a) == figure_number(b):
            size = f"±{figure_number(b)}"
        else:
            size = f"[{figure_number(a)}, {figure_number(b)}]"
        parts.append(f"{math_name(name)} {size}" + (f" {unit}" if unit else ""))
    # A box has the corners of its bounding box as vertices, 2^m of them for m
    # components that vary (compared as printed).
    corners = {tuple(figure_number(v) for v in q) for q in V}
    varying = sum(figure_number(a) != figure_number(b) for a, b in zip(lo, hi))
    box = len(corners) == 2**varying and all(figure_number(v) in (figure_number(a), figure_number(b)) for q in V for v, a, b in zip(q, lo, hi))
    return ("W: " if box else "W within ") + ", ".join(parts)


@overload
def plot_funnel(
    result: ReachResult, runs: Sequence[Any] = (), ax: None = None, max_k: int | None = None, outlines: bool = False, label_bands: bool = True
) -> Figure: ...
@overload
def plot_funnel(
    result: ReachResult, runs: Sequence[Any], ax: Axes, max_k: int | None = None, outlines: bool = False, label_bands: bool = True
) -> Axes: ...
@overload
def plot_funnel(
    result: ReachResult, runs: Sequence[Any] = (), *, ax: Axes, max_k: int | None = None, outlines: bool = False, label_bands: bool = True
) -> Axes: ...
def plot_funnel(
    result: ReachResult,
    runs: Sequence[Any] = (),
    ax: Axes | None = None,
    max_k: int | None = None,
    outlines: bool = False,
    label_bands: bool = True,
) -> Figure | Axes:
    """Draw the apex-plane funnel of *result* and the *runs* on top.

    Parameters
    ----------
    result
        A result with a planar state.  A robust result is drawn with its robust sets C_k,
        W's size in the title and W to scale in a corner.
    runs
        Runs to draw: :class:`navreach.Run` objects (from :func:`navreach.simulate` or
        :func:`navreach.runs.read_run`), run file paths or their JSON objects.  Each is
        checked against the scenario (:func:`navreach.runs.check_run`).
    ax
        The axes to draw in; a new figure (Agg canvas) when None.
    max_k
        Draw the bands only up to this k.  States that need more strides are then drawn
        as lost: the figure is that of the same scenario computed with ``K = max_k``.
    outlines
        Draw the boundaries of the (overlapping) sets ``R_1 .. R_k`` (robust: the nested
        ``C_1 .. C_k``) instead of filling the partition ``P_k``.
    label_bands
        Write k inside each band (where it fits).

    Returns
    -------
    Figure or Axes
        The new figure (which a notebook displays: ``fig.axes[0]`` is the funnel), or
        *ax* when given.

    Raises
    ------
    NavreachError
        For a state that is not planar, a *max_k* below 1 or a run of another scenario;
        for apex-height modes, which have a funnel per height (:func:`draw_figure`, or
        one height's panel with :func:`navreach.plotting.heights.height_panel`).
    """
    if isinstance(result, HeightResult):
        raise NavreachError(
            f"{result.scenario.name!r} has a funnel per apex height: draw them with draw_figure(result, 'funnel'), or one with plot_funnel(height_panel(result, h))"
        )
    check_funnel(result)
    shown_bands(result, max_k)
    plotted = checked_runs(result, runs)
    if ax is None:
        fig = new_figure((7.0, 5.8))
        handles = draw_funnel(fig.add_subplot(), result, plotted, max_k, outlines, label_bands)
        fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=8, frameon=False)
        return fig
    handles = draw_funnel(ax, result, plotted, max_k, outlines, label_bands)
    ax.legend(handles=handles, fontsize=8)
    return ax


def draw_funnel(
    ax: Axes,
    result: ReachResult,
    runs: Sequence[Run],
    max_k: int | None,
    outlines: bool,
    label_bands: bool,
    named: bool = True,
    scale: FunnelScale | None = None,
    title: str | None = None,
    ids: str = "navreach",
    draw_runs: bool = True,
) -> list[Any]:
    """Draw the funnel in *ax* (the arguments checked already); return the legend handles.

    The title names the scenario when *named* (a figure title may name it instead);
    *title* replaces it.  Without a *scale* the panel has its own colour bar and the
    axes' limits are D's box; with one (a comparison) the colours and limits are the
    scale's and the caller draws the colour bar (:func:`draw_band_colorbar`).  Each
    filled set is one patch named ``<ids>-D``, ``<ids>-G``, ``<ids>-O`` and ``<ids>-P<k>``
    (the ``id`` of its group in an SVG file; *ids* tells panels apart).  Without
    *draw_runs* the runs only keep W's box clear of their states: an animation draws
    them as they go.
    """
    sc, pb = result.scenario, result.problem
    count = shown_bands(result, max_k)
    shades = scale.count if scale is not None else count
    colors = band_colors(shades, OUTLINE_LIGHTEST if outlines else BAND_LIGHTEST)

    xlo, xhi, ylo, yhi = scale.limits if scale is not None else domain_limits(result)
    ax.set_xlim(xlo, xhi)
    ax.set_ylim(ylo, yhi)
    ax.set_facecolor(OUTSIDE_COLOR)
    # Each set is one patch (_fill), drawn without antialiasing in a PNG: every pixel
    # inside a set has exactly the set's colour, and PDF and SVG show no seams.
    _fill(ax, [_vertices(pb.domain)], LOST_COLOR, 0.5, gid=f"{ids}-D", stroke=False)
    if outlines:
        # The outlines are those of R_k (robust: C_k), not of the sets the controls land
        # in (targets: E_k for a robust result).
        # The C_k are nested and share boundary: drawn from the largest k down, each
        # stretch of boundary shows the k at which it first appears.
        order = range(count, 0, -1) if result.robust else range(1, count + 1)
        for k in order:
            segments = boundary_segments(result, k, sets="R")
            ax.add_collection(LineCollection(list(segments), colors=[colors[k - 1]], linewidths=1.3, zorder=2))
    else:
        for k in range(1, count + 1):
            _fill(ax, [_vertices(p) for p in result.P[k].pieces], colors[k - 1], 1, gid=f"{ids}-P{k}")
    _fill(ax, [_vertices(p) for p in pb.goal.pieces], GOAL_COLOR, 1.5, gid=f"{ids}-G")
    _fill(ax, [_vertices(p) for p in pb.obstacle.pieces], OBSTACLE_COLOR, 1.5, gid=f"{ids}-O")
    if label_bands and count:
        _label_bands(ax, result, count, colors, (xlo, xhi, ylo, yhi), filled=not outlines)
    draw_disturbance(ax, result, runs, count)

    handles: list[Any] = [
        Patch(facecolor=GOAL_COLOR, label="G (goal)"),
        Patch(facecolor=OBSTACLE_COLOR, label="O (obstacle)"),
        Patch(facecolor=LOST_COLOR, edgecolor="0.4", linewidth=0.6, label=lost_label([result])),
    ]
    if draw_runs:
        handles += draw_apex_runs(ax, runs)

    if scale is None and count:
        draw_band_colorbar(ax, [result], count, outlines)
    ax.set_xlabel(axis_label(sc.state_names[0], sc.units[0]))
    ax.set_ylabel(axis_label(sc.state_names[1], sc.units[1]))
    if title is None:
        title = f"{sc.name + ': ' if named else ''}apex plane, {sets_text(result, outlines)}"
        if max_k is not None:
            title += f", k <= {count}"
        if result.robust:
            title += f"\nagainst {disturbance_text(result)}"
    ax.set_title(title, fontsize=10)
    return handles


def sets_text(result: ReachResult, outlines: bool, robust_word: bool = True) -> str:
    """What the bands of *result* are, for a title: ``minimum-step partition $P_k$``.

    A robust result's starts with "robust" unless *robust_word* is False (a panel
    already called robust)."""
    if result.robust:
        text = "robust sets $C_k$" if outlines else r"robust partition $P_k = C_k \setminus C_{k-1}$"
        return text if robust_word else text[len("robust "):]
    return "sets $R_k$" if outlines else "minimum-step partition $P_k$"


def lost_label(results: Sequence[ReachResult]) -> str:
    """The legend label of the white "lost" states: in D but in no R_k (robust: no C_k)."""
    names = []
    for result in results:
        name = "$C_k$" if result.robust else "$R_k$"
        if name not in names:
            names.append(name)
    return f"lost (in no {' / '.join(names)})"


def draw_band_colorbar(ax: Axes | list[Axes], results: Sequence[ReachResult], count: int, outlines: bool) -> Any:
    """The colour bar of k for bands ``1 .. count``, beside *ax* (one axes or several)."""
    colors = band_colors(count, OUTLINE_LIGHTEST if outlines else BAND_LIGHTEST)
    cmap = ListedColormap(colors)
    norm = BoundaryNorm(np.arange(0.5, count + 1.5), cmap.N)
    step = 1 if count <= 12 else 2
    figure = ax[0].figure if isinstance(ax, list) else ax.figure
    bar = figure.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, ticks=range(1, count + 1, step), fraction=0.05, pad=0.02)
    kinds = {result.robust for result in results}
    if outlines:
        label = {frozenset([False]): "k: boundary of $R_k$", frozenset([True]): "k: boundary of $C_k$"}.get(
            frozenset(kinds), "k: boundary of $R_k$ (nominal) and of $C_k$ (robust)"
        )
    else:
        label = {
            frozenset([False]): "k: fewest strides to G (band $P_k$)",
            frozenset([True]): "k: robust steps, done within k strides whatever W (band $P_k$)",
        }.get(frozenset(kinds), "k: fewest strides to G (nominal), robust steps (robust)")
    bar.set_label(label)
    bar.ax.tick_params(labelsize=8)
    return bar


def draw_disturbance(ax: Axes, result: ReachResult, runs: Sequence[Run], count: int) -> AnchoredOffsetbox | None:
    """Draw W of a robust result to scale (in data units) in a framed corner of *ax*.

    The corner is the one whose region (``W_CORNER``) holds the fewest apex states of the
    runs and then the fewest states of G, O and the bands drawn (sampled on a grid).
    W's vertices are drawn where they are relative to each other: a polygon filled with
    ``DISTURBANCE_COLOR``, a line for a segment, a dot for a single point.  Returns the
    box (None for a nominal result).
    """
    W = result.problem.disturbance
    if not result.robust or W is None:
        return None
    V = _vertices(W)
    drawing = AuxTransformBox(ax.transData)  # children in data units, moved into the box
    if len(V) >= 3:
        drawing.add_artist(Polygon(V, closed=True, facecolor=DISTURBANCE_COLOR, edgecolor="none", linewidth=0, antialiased=False))
    else:
        drawing.add_artist(Line2D(V[:, 0], V[:, 1], color=DISTURBANCE_COLOR, linewidth=1.2, marker="o" if len(V) == 1 else "", markersize=2.5))
    text = TextArea("W, to scale", textprops={"fontsize": 7})
    packed = HPacker(children=[drawing, text], align="center", pad=0, sep=5)
    corner = _free_corner(ax, result, runs, count)
    box = AnchoredOffsetbox(loc=corner, child=packed, pad=0.35, borderpad=0.5, frameon=True)
    box.patch.set(facecolor="white", edgecolor="0.4", linewidth=0.6)
    box.set_zorder(6)
    ax.add_artist(box)
    return box


def _free_corner(ax: Axes, result: ReachResult, runs: Sequence[Run], count: int) -> str:
    """The corner of *ax* for W's box (see :func:`draw_disturbance`)."""
    (xlo, xhi), (ylo, yhi) = ax.get_xlim(), ax.get_ylim()
    wide, high = W_CORNER
    states = np.concatenate([run.apex_array for run in runs]) if runs else np.empty((0, 2))
    best, fewest = _CORNERS[0][0], None
    for name, (cx, cy) in _CORNERS:
        fx = np.linspace(0.0, wide, 9) if cx == 0 else np.linspace(1.0 - wide, 1.0, 9)
        fy = np.linspace(0.0, high, 5) if cy == 0 else np.linspace(1.0 - high, 1.0, 5)
        gx, gy = np.meshgrid(xlo + fx * (xhi - xlo), ylo + fy * (yhi - ylo))
        X = np.column_stack([gx.ravel(), gy.ravel()])
        # Covered: in G, in O, or in a band drawn (k <= count).
        classes = classify_states(result, X)
        covered = np.isin(classes.regions, ("goal", "obstacle")) | ((classes.regions == "reachable") & (classes.steps <= count))
        under = (
            (states[:, 0] >= gx.min()) & (states[:, 0] <= gx.max()) & (states[:, 1] >= gy.min()) & (states[:, 1] <= gy.max())
        )
        # A run state under the box would hide the run: fewest of those first.
        score = (int(under.sum()), int(covered.sum()))
        if fewest is None or score < fewest:
            best, fewest = name, score
    return best


def draw_apex_runs(ax: Axes, runs: Sequence[Run]) -> list[Any]:
    """Draw *runs* in the state plane as dots joined by lines, the start marked; return
    the legend handles, one per policy and one for the start."""
    others: list[str] = []
    for policy, group in _by_policy(runs).items():
        color, marker = policy_style(policy, others)
        for run in group:
            X = run.apex_array
            ax.plot(X[:, 0], X[:, 1], color=color, linewidth=1.4, marker=marker, markersize=4.5,
                    markeredgecolor="white", markeredgewidth=0.6, zorder=4)
            ax.plot(X[0, 0], X[0, 1], linestyle="none", marker="*", markersize=13, color=color,
                    markeredgecolor="black", markeredgewidth=0.7, zorder=5)
    return run_legend_handles(runs)


def _by_policy(runs: Sequence[Run]) -> dict[str, list[Run]]:
    """The runs of each policy, policies in the order they first appear."""
    groups: dict[str, list[Run]] = {}
    for run in runs:
        groups.setdefault(run.policy, []).append(run)
    return groups


def run_legend_handles(runs: Sequence[Run]) -> list[Any]:
    """The legend handles of *runs* as the funnel draws them: one per policy, named with
    its outcome (:func:`~navreach.plotting.labels.run_label`), and one for the start."""
    others: list[str] = []
    handles: list[Any] = []
    for policy, group in _by_policy(runs).items():
        color, marker = policy_style(policy, others)
        handles.append(Line2D([], [], color=color, marker=marker, markersize=5, markeredgecolor="white",
                              label=run_label(policy, group)))
    if runs:
        handles.append(Line2D([], [], linestyle="none", marker="*", markersize=10, color="0.6",
                              markeredgecolor="black", label="start"))
    return handles


def _vertices(p: Any) -> np.ndarray:
    # Exact pieces hold Fraction objects; matplotlib wants floats.
    return np.asarray(p.vertices).astype(np.float64).reshape(-1, 2)


def _fill(ax: Axes, polygons: list[np.ndarray], color: Any, zorder: float, gid: str | None = None, stroke: bool = True) -> None:
    """Fill the pieces *polygons* of one set as ONE patch (see ``SEAM_STROKE``).

    One compound path per set makes the set one fill: a PDF or SVG viewer antialiases
    only its outline, so the edges its pieces share leave no seam.  With *stroke* the
    outline is also stroked in the fill colour, which closes the seam where the set
    meets a set of another colour.  *gid* names the patch (the ``id`` of its group in
    an SVG file).
    """
    rings = [V for V in polygons if len(V) >= 3]
    if not rings:
        return
    edge = color if stroke else "none"
    width = SEAM_STROKE if stroke else 0.0
    ax.add_patch(
        PathPatch(_compound_path(rings), facecolor=color, edgecolor=edge, linewidth=width, joinstyle="round",
                  antialiased=False, zorder=zorder, gid=gid)
    )


def draw_hatched(ax: Axes, union: Any, color: Any, zorder: float, gid: str | None = None) -> None:
    """Hatch the pieces of *union* in *color* (``DEADLOCK_HATCH``), as one patch, over what
    is beneath: the hatching only, no fill, and the outline of every piece."""
    rings = [V for V in (_vertices(p) for p in union.pieces) if len(V) >= 3]
    if not rings:
        return
    ax.add_patch(
        PathPatch(_compound_path(rings), facecolor="none", edgecolor=color, hatch=DEADLOCK_HATCH, hatchcolor=color,
                  linewidth=0.6, antialiased=False, zorder=zorder, gid=gid)
    )


def _compound_path(rings: list[np.ndarray]) -> Path:
    """One path of closed counter-clockwise rings.

    Every piece winds the same way, so under the nonzero winding rule (that of Agg, PDF's
    ``f`` and SVG's default ``fill-rule``) a point in any piece is filled, in two pieces
    (on a shared edge, or in an overlap) too: no piece cancels another, as the even-odd
    rule would let it.
    """
    vertices: list[np.ndarray] = []
    codes: list[np.ndarray] = []
    for V in rings:
        x, y = V[:, 0], V[:, 1]
        if np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)) < 0:
            V = V[::-1]
        ring = np.full(len(V) + 1, Path.LINETO, dtype=Path.code_type)
        ring[0], ring[-1] = Path.MOVETO, Path.CLOSEPOLY
        vertices += [V, V[:1]]
        codes.append(ring)
    return Path(np.vstack(vertices), np.concatenate(codes))


def _label_bands(ax: Axes, result: ReachResult, count: int, colors: list, box: tuple, filled: bool) -> None:
    """Write k at the centre of the largest disc inside the pieces of each band P_k.

    Discs are measured in axes fractions, so that "fits" means the same on both axes.
    With outlines the label sits in P_k too: inside R_k and outside every earlier R_j.
    """
    xlo, xhi, ylo, yhi = box
    scale = np.array([xhi - xlo, yhi - ylo])
    origin = np.array([xlo, ylo])
    for k in range(1, count + 1):
        pieces = result.P[k].pieces
        best = None
        for p in pieces:
            V = (_vertices(p) - origin) / scale
            if len(V) < 3:
                continue
            center, radius = inscribed_disc(V)
            if best is None or radius > best[1]:
                best = (center, radius)
        if best is None or best[1] < LABEL_ROOM:
            continue
        x, y = best[0] * scale + origin
        r, g, b, _ = to_rgba(colors[k - 1])
        dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.55
        ax.text(x, y, str(k), ha="center", va="center", fontsize=7, color="white" if dark and filled else "black", zorder=3)
