"""The apex-plane funnel figure (Figure 6, left column; Figure 1, right).

The state plane (x horizontal, xdot vertical for the hopper) over the box around D: the
goal set G, the obstacle set O, the minimum-step partition P_1 .. P_K in shades of blue
that get lighter as k grows, and the rest of D ("as good as lost", no R_k reaches G
within K steps) in white.  Runs are drawn on top as dots joined by lines.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import BoundaryNorm, ListedColormap, to_rgba
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Polygon

from ..control import boundary_segments
from ..errors import NavreachError
from ..result import ReachResult
from .colors import BAND_LIGHTEST, GOAL_COLOR, LOST_COLOR, OBSTACLE_COLOR, OUTLINE_LIGHTEST, OUTSIDE_COLOR, band_colors, policy_style
from .runs import RunFile, checked_runs

__all__ = ["plot_funnel", "draw_funnel", "shown_bands", "check_funnel"]

#: A band is labelled with its k only where a disc of this radius (a fraction of the
#: axes' width and height) fits inside its largest piece, so that labels stay inside.
LABEL_ROOM = 0.018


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


def plot_funnel(
    result: ReachResult,
    runs: Sequence[Any] = (),
    ax: Axes | None = None,
    max_k: int | None = None,
    outlines: bool = False,
    label_bands: bool = True,
) -> Axes:
    """Draw the apex-plane funnel of *result* and the *runs* on top.

    Parameters
    ----------
    result
        A result with a planar state.
    runs
        Runs to draw: :class:`~navreach.plotting.RunFile` objects, run file paths or
        :class:`navreach.simulate.Run` objects.  Each is checked against the scenario
        (:func:`~navreach.plotting.check_run`).
    ax
        The axes to draw in; a new figure (Agg canvas) when None.
    max_k
        Draw the bands only up to this k.  States that need more strides are then drawn
        as lost: the figure is that of the same scenario computed with ``K = max_k``.
    outlines
        Draw the boundaries of the (overlapping) sets ``R_1 .. R_k`` instead of filling
        the partition ``P_k``.
    label_bands
        Write k inside each band (where it fits).

    Returns
    -------
    Axes
        The axes drawn in (``ax.figure`` is the figure).

    Raises
    ------
    NavreachError
        For a state that is not planar, a *max_k* below 1 or a run of another scenario.
    """
    check_funnel(result)
    shown_bands(result, max_k)
    plotted = checked_runs(result, runs)
    own = ax is None
    if ax is None:
        from .figure import new_figure

        ax = new_figure((7.0, 5.8)).add_subplot()
    handles = draw_funnel(ax, result, plotted, max_k, outlines, label_bands)
    if own:
        ax.figure.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=8, frameon=False)
    else:
        ax.legend(handles=handles, fontsize=8)
    return ax


def draw_funnel(
    ax: Axes,
    result: ReachResult,
    runs: Sequence[RunFile],
    max_k: int | None,
    outlines: bool,
    label_bands: bool,
    named: bool = True,
) -> list[Any]:
    """Draw the funnel in *ax* (the arguments checked already); return the legend handles.

    The title names the scenario when *named* (a figure title may name it instead).
    """
    sc, pb = result.scenario, result.problem
    count = shown_bands(result, max_k)
    colors = band_colors(count, OUTLINE_LIGHTEST if outlines else BAND_LIGHTEST)

    D = _vertices(pb.domain)
    (xlo, ylo), (xhi, yhi) = D.min(axis=0), D.max(axis=0)
    ax.set_xlim(xlo, xhi)
    ax.set_ylim(ylo, yhi)
    ax.set_facecolor(OUTSIDE_COLOR)
    # Fills are drawn without antialiasing: adjacent pieces then leave no hairline seams,
    # and every pixel inside a set has exactly the set's colour.
    _fill(ax, [D], LOST_COLOR, 0.5)
    if outlines:
        for k in range(1, count + 1):
            segments = boundary_segments(result, k)
            ax.add_collection(LineCollection(segments, colors=[colors[k - 1]], linewidths=1.3, zorder=2))
    else:
        for k in range(1, count + 1):
            _fill(ax, [_vertices(p) for p in result.P[k].pieces], colors[k - 1], 1)
    _fill(ax, [_vertices(p) for p in pb.goal.pieces], GOAL_COLOR, 1.5)
    _fill(ax, [_vertices(p) for p in pb.obstacle.pieces], OBSTACLE_COLOR, 1.5)
    if label_bands and count:
        _label_bands(ax, result, count, colors, (xlo, xhi, ylo, yhi), filled=not outlines)

    handles: list[Any] = [
        Patch(facecolor=GOAL_COLOR, label="G (goal)"),
        Patch(facecolor=OBSTACLE_COLOR, label="O (obstacle)"),
        Patch(facecolor=LOST_COLOR, edgecolor="0.4", linewidth=0.6, label="lost (in no $R_k$)"),
    ]
    handles += draw_apex_runs(ax, runs)

    if count:
        cmap = ListedColormap(colors)
        norm = BoundaryNorm(np.arange(0.5, count + 1.5), cmap.N)
        step = 1 if count <= 12 else 2
        bar = ax.figure.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, ticks=range(1, count + 1, step), fraction=0.05, pad=0.02)
        bar.set_label("k: boundary of $R_k$" if outlines else "k: fewest strides to G (band $P_k$)")
        bar.ax.tick_params(labelsize=8)
    ax.set_xlabel(axis_label(sc.state_names[0], sc.units[0]))
    ax.set_ylabel(axis_label(sc.state_names[1], sc.units[1]))
    what = "sets $R_k$" if outlines else "minimum-step partition $P_k$"
    shown = f", k <= {count}" if max_k is not None else ""
    ax.set_title(f"{sc.name + ': ' if named else ''}apex plane, {what}{shown}", fontsize=10)
    return handles


def draw_apex_runs(ax: Axes, runs: Sequence[RunFile]) -> list[Any]:
    """Draw *runs* in the state plane as dots joined by lines, the start marked; return
    the legend handles, one per policy and one for the start."""
    handles: list[Any] = []
    seen: dict[str, list[RunFile]] = {}
    for run in runs:
        seen.setdefault(run.policy, []).append(run)
    others: list[str] = []
    for policy, group in seen.items():
        color, marker = policy_style(policy, others)
        for run in group:
            X = run.apex_states
            ax.plot(X[:, 0], X[:, 1], color=color, linewidth=1.4, marker=marker, markersize=4.5,
                    markeredgecolor="white", markeredgewidth=0.6, zorder=4)
            ax.plot(X[0, 0], X[0, 1], linestyle="none", marker="*", markersize=13, color=color,
                    markeredgecolor="black", markeredgewidth=0.7, zorder=5)
        handles.append(Line2D([], [], color=color, marker=marker, markersize=5, markeredgecolor="white",
                              label=run_label(policy, group)))
    if runs:
        handles.append(Line2D([], [], linestyle="none", marker="*", markersize=10, color="0.6",
                              markeredgecolor="black", label="start"))
    return handles


def run_label(policy: str, group: Sequence[RunFile]) -> str:
    """``navreach: goal in 5 strides``, or ``navreach (3 runs)`` for several runs."""
    if len(group) > 1:
        return f"{policy} ({len(group)} runs)"
    run = group[0]
    strides = f"{run.strides} stride" + ("" if run.strides == 1 else "s")
    where = {"goal": "G", "obstacle": "O"}.get(run.outcome, run.outcome)
    if run.outcome in ("goal", "obstacle"):
        return f"{policy}: in {where} after {strides}"
    if run.outcome == "outside":
        return f"{policy}: leaves D after {strides}"
    return f"{policy}: {where} after {strides}"


def axis_label(name: str, unit: str) -> str:
    """``x [m]``; a name ``<letter>dot`` (the hopper's ``xdot``) is typeset with a dot."""
    if len(name) == 4 and name.endswith("dot") and name[0].isalpha():
        name = rf"$\dot{{{name[0]}}}$"
    return f"{name} [{unit}]" if unit else name


def _vertices(p: Any) -> np.ndarray:
    # Exact pieces hold Fraction objects; matplotlib wants floats.
    return np.asarray(p.vertices).astype(np.float64).reshape(-1, 2)


def _fill(ax: Axes, polygons: list[np.ndarray], color: Any, zorder: float) -> None:
    for V in polygons:
        if len(V) >= 3:
            ax.add_patch(Polygon(V, closed=True, facecolor=color, edgecolor="none", linewidth=0, antialiased=False, zorder=zorder))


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
            center, radius = _inscribed_disc(V)
            if best is None or radius > best[1]:
                best = (center, radius)
        if best is None or best[1] < LABEL_ROOM:
            continue
        x, y = best[0] * scale + origin
        r, g, b, _ = to_rgba(colors[k - 1])
        dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.55
        ax.text(x, y, str(k), ha="center", va="center", fontsize=7, color="white" if dark and filled else "black", zorder=3)


def _inscribed_disc(V: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of the largest disc inside the convex polygon *V* (counter-clockwise)."""
    from scipy.optimize import linprog

    E = np.roll(V, -1, axis=0) - V
    normals = np.column_stack([E[:, 1], -E[:, 0]])  # outward for counter-clockwise vertices
    lengths = np.linalg.norm(normals, axis=1)
    keep = lengths > 0
    normals, lengths, V = normals[keep], lengths[keep], V[keep]
    # max r  s.t.  n_i . c + r |n_i| <= n_i . v_i
    A = np.column_stack([normals, lengths])
    b = np.einsum("ij,ij->i", normals, V)
    res = linprog([0, 0, -1], A_ub=A, b_ub=b, bounds=[(None, None), (None, None), (0, None)], method="highs")
    if not res.success:
        return V.mean(axis=0), 0.0
    return res.x[:2], float(res.x[2])
