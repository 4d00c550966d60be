"""The sagittal-plane figure (Figure 6, right column; Figure 1, left and middle).

The x-y plane of the hopper: the terrain polyline in black, the encoded obstacle segments
in red (of every obstacle of a course, each named), and the mass-center path of each run, rebuilt from its apex states and controls
with the model of Section 4 (Equation 2):

- flight: from an apex ``(x_n, y)`` at speed ``xdot_n`` the mass center falls ballistically
  to the touchdown height ``y_TD`` in ``s = sqrt(2/g (y - y_TD))``, moving ``xdot_n s``;
- stance: for ``u_T`` with the constant horizontal acceleration ``u_n``, moving
  ``xdot_n u_T + u_n u_T^2 / 2`` (so a braking stance can turn the hopper round);
- flight: it lifts off at ``y_TD`` with ``xdot_n + u_n u_T`` and rises to the next apex in s.

The model fixes only the touchdown and lift-off height, not the vertical motion in
stance; the figure draws stance as a shallow dip below ``y_TD`` (a half sine of depth
``STANCE_DIP`` times ``y - y_TD``) so that touchdown and lift-off stay apart where the
hopper reverses.  The last apex state (no control) gets a final ballistic arc down to one
leg length above the terrain, where the foot would meet the ground (to ``y_TD`` where the
scenario has no terrain): a leap into a gap ends in the gap.  The leg length is ``y_TD``
less the ground height under the run's start (:func:`navreach.frame.leg_length`): the
terrain, ``y`` and ``y_TD`` are heights in one frame whatever its origin, so the same
scenario moved up or down draws the same figure, moved.  The touchdowns of the controlled
strides are at ``y_TD`` whatever the terrain, as in Equation 2.

Each flight and stance ends where the recorded states say: the rising flight ends at the
next recorded apex, and stance absorbs any difference from the model (apex noise of
``navreach simulate --noise``).

With apex-height modes (``hopper.apex_heights``) a run records the apex height of each
state (:attr:`navreach.runs.Run.heights`), and each flight goes through its own apex:
the fall from apex n takes ``sqrt(2/g (y_n - y_TD))`` and the rise to apex n+1
``sqrt(2/g (y_{n+1} - y_TD))``, the map between the two heights
(:func:`navreach.hopper.apex_map_between`).  The figure then draws every apex height
dashed, and each run's apex markers at their own heights.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, overload

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..errors import NavreachError
from ..frame import leg_length
from ..hopper import fall_time
from ..result import CourseHeightResult, CourseResult, HeightResult, ReachResult
from ..runs import Run, checked_runs
from ..scenario import HopperModel
from .canvas import new_figure
from .colors import SEGMENT_COLOR, TERRAIN_COLOR, policy_style
from .labels import run_label

__all__ = ["plot_sagittal", "draw_sagittal", "mass_center_path", "timed_mass_center_path", "apex_heights", "apex_times", "stride_time", "check_sagittal", "STANCE_DIP"]

#: Depth of the drawn stance dip below y_TD, as a fraction of ``y - y_TD`` (schematic).
STANCE_DIP = 0.15

#: Points per flight or stance phase of a drawn path.
_SAMPLES = 32


def check_sagittal(result: ReachResult | CourseResult | HeightResult | CourseHeightResult) -> None:
    """Raise NavreachError unless *result* is of a hopper scenario (the figure needs one)."""
    sc = result.scenario
    if sc.hopper is None:
        article = "an" if sc.kind[:1] in "aeiou" else "a"
        raise NavreachError(f"the sagittal figure needs a hopper scenario; {sc.name!r} is {article} {sc.kind} scenario")


def mass_center_path(model: HopperModel, run: Run) -> np.ndarray:
    """The drawn mass-center path of *run*, shape ``(N, 2)`` (see the module docstring).

    The apex states of the run lie on the path, in order, each at its apex height.
    """
    return timed_mass_center_path(model, run)[1]


def apex_heights(model: HopperModel, run: Run) -> np.ndarray:
    """The apex height of each apex state of *run*: those it records with apex-height
    modes, else the model's one apex height."""
    recorded = run.heights
    if recorded is None:
        return np.full(len(run.records), float(model.apex_height))
    return np.asarray(recorded, dtype=np.float64)


def apex_times(model: HopperModel, run: Run) -> np.ndarray:
    """The time at which *run* reaches each of its apex states, from 0 at the first: as
    in :func:`timed_mass_center_path`, stride n lasts its fall from y_n, the stance and
    its rise to y_{n+1} (``n`` times :func:`stride_time` for one apex height)."""
    S = np.sqrt(2.0 / model.gravity * (apex_heights(model, run) - model.touchdown_height))
    times = [0.0]
    for n in range(run.strides):
        times.append(times[-1] + (float(S[n]) + model.stance_time + float(S[n + 1])))
    return np.asarray(times, dtype=np.float64)


def stride_time(model: HopperModel) -> float:
    """The time from one apex to the next: two flights of ``s`` and the stance ``u_T``."""
    return 2.0 * fall_time(model, model.touchdown_height) + model.stance_time


def timed_mass_center_path(model: HopperModel, run: Run) -> tuple[np.ndarray, np.ndarray]:
    """``(t, path)``: the path of :func:`mass_center_path` and the time of each point.

    ``t`` starts at 0 at the first apex and does not decrease; apex n is reached at
    ``n`` times :func:`stride_time` (with apex-height modes: after the falls, stances and
    rises of the strides before it), and the last entry is when the final fall ends.
    (Where two phases meet the point is repeated, with the same time.)
    """
    g, y_td, uT = model.gravity, model.touchdown_height, model.stance_time
    Y = apex_heights(model, run)
    S = np.sqrt(2.0 / g * (Y - y_td))  # the flight time between apex n and touchdown
    base = np.linspace(0.0, 1.0, _SAMPLES)
    tau = np.linspace(0.0, uT, _SAMPLES)
    X, U = run.apex_array, run.control_array
    parts, times = [], []
    start = 0.0
    for n in range(run.strides):
        (x0, v0), (x1, v1) = X[n], X[n + 1]
        y0, y1, s0, s1 = float(Y[n]), float(Y[n + 1]), float(S[n]), float(S[n + 1])
        u = float(U[n][0])
        t0, t1 = s0 * base, s1 * base
        x_td = x0 + v0 * s0
        x_lo = x1 - v1 * s1
        stance = x_td + v0 * tau + u * tau**2 / 2
        stance += (x_lo - stance[-1]) * tau / uT  # zero for a noise-free run
        dip = y_td - STANCE_DIP * (min(y0, y1) - y_td) * np.sin(np.pi * tau / uT)
        parts.append(np.column_stack([x0 + v0 * t0, y0 - g * t0**2 / 2]))
        parts.append(np.column_stack([stance, dip]))
        parts.append(np.column_stack([x_lo + v1 * t1, (y1 - g * t1**2 / 2)[::-1]]))
        times += [start + t0, start + s0 + tau, start + s0 + uT + t1]
        start += s0 + uT + s1
    t_last, last = _final_fall(model, X[-1], float(Y[-1]), leg_length(model, float(X[0][0])))
    parts.append(last)
    times.append(start + t_last)
    # Where two phases meet, the sums above may differ in the last bit: no step back.
    return np.maximum.accumulate(np.concatenate(times)), np.concatenate(parts)


def _final_fall(model: HopperModel, apex: np.ndarray, y: float, leg: float) -> tuple[np.ndarray, np.ndarray]:
    """The last apex's ballistic arc from apex height *y*, down to *leg* above the terrain
    (or to y_TD), and the time of each of its points after the apex."""
    g = model.gravity
    s = float(np.sqrt(2.0 / g * (y - model.touchdown_height)))
    x0, v0 = float(apex[0]), float(apex[1])
    if not model.terrain:
        t = np.linspace(0.0, s, _SAMPLES)
        return t, np.column_stack([x0 + v0 * t, y - g * t**2 / 2])
    T = np.asarray(model.terrain, dtype=np.float64) + [0.0, leg]  # mass center one leg above ground
    lowest = float(T[:, 1].min())
    end = float(np.sqrt(2.0 / g * (y - lowest))) if lowest < y else s
    t = np.linspace(0.0, max(end, s), 8 * _SAMPLES)
    P = np.column_stack([x0 + v0 * t, y - g * t**2 / 2])
    for i in range(len(P) - 1):
        hit = _first_crossing(P[i], P[i + 1], T)
        if hit is not None:
            r, point = hit
            return np.append(t[: i + 1], t[i] + r * (t[i + 1] - t[i])), np.vstack([P[: i + 1], point])
    # Beyond the terrain's ends: stop at y_TD.
    return t[t <= s], P[t <= s]


def _first_crossing(a: np.ndarray, b: np.ndarray, T: np.ndarray) -> tuple[float, np.ndarray] | None:
    """``(r, point)``: the point ``a + r (b - a)`` nearest *a* where segment a-b crosses
    the polyline *T*, or None."""
    best, point = None, None
    d = b - a
    for p, q in zip(T[:-1], T[1:]):
        e = q - p
        den = d[0] * e[1] - d[1] * e[0]
        if den == 0:
            continue
        w = p - a
        r = (w[0] * e[1] - w[1] * e[0]) / den
        u = (w[0] * d[1] - w[1] * d[0]) / den
        if 0 <= r <= 1 and 0 <= u <= 1 and (best is None or r < best):
            best, point = r, a + r * d
    return None if best is None or point is None else (float(best), point)


@overload
def plot_sagittal(result: ReachResult, runs: Sequence[Any] = (), ax: None = None) -> Figure: ...
@overload
def plot_sagittal(result: ReachResult, runs: Sequence[Any], ax: Axes) -> Axes: ...
@overload
def plot_sagittal(result: ReachResult, runs: Sequence[Any] = (), *, ax: Axes) -> Axes: ...
def plot_sagittal(result: ReachResult, runs: Sequence[Any] = (), ax: Axes | None = None) -> Figure | Axes:
    """Draw the sagittal plane of *result*'s hopper scenario and the mass-center path of
    each run.

    Parameters
    ----------
    result
        A result of a hopper scenario.
    runs
        Runs to draw, as for :func:`~navreach.plotting.plot_funnel`; each policy has its
        colour (the reactive controller's runs blue, max-accel yellow, as in the paper).
    ax
        The axes to draw in; a new figure (Agg canvas) when None.

    Returns
    -------
    Figure or Axes
        The new figure (which a notebook displays: ``fig.axes[0]`` is the sagittal
        plane), or *ax* when given.

    Raises
    ------
    NavreachError
        For a result that is not of a hopper scenario, or a run of another scenario.
    """
    check_sagittal(result)
    plotted = checked_runs(result, runs)
    if ax is None:
        fig = new_figure((8.0, 4.0))
        handles = draw_sagittal(fig.add_subplot(), result, plotted)
        fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8, frameon=False)
        return fig
    handles = draw_sagittal(ax, result, plotted)
    ax.legend(handles=handles, fontsize=8)
    return ax


def draw_sagittal(ax: Axes, result: ReachResult | CourseResult | HeightResult | CourseHeightResult, runs: Sequence[Run], named: bool = True, draw_runs: bool = True) -> list[Any]:
    """Draw the sagittal plane in *ax* (the arguments checked already); return the legend
    handles.  The title names the scenario when *named*.

    The view spans the runs and the obstacle segments with some room around them (the
    whole terrain when there are no runs), with equal scales on both axes.  Without
    *draw_runs* the runs set the view but are not drawn (nor named in the handles): an
    animation draws them as they go.
    """
    sc = result.scenario
    model = sc.hopper
    assert model is not None
    handles: list[Any] = []
    if model.terrain:
        T = np.asarray(model.terrain, dtype=np.float64)
        ax.plot(T[:, 0], T[:, 1], color=TERRAIN_COLOR, linewidth=1.8, solid_joinstyle="miter", zorder=2)
        handles.append(Line2D([], [], color=TERRAIN_COLOR, linewidth=1.8, label="terrain"))
    # Every obstacle's segments (a course has several obstacles, each named above its own).
    segments = [np.array([seg.start, seg.end], dtype=np.float64) for ob in model.obstacles for seg in ob.segments]
    for S in segments:
        ax.plot(S[:, 0], S[:, 1], color=SEGMENT_COLOR, linewidth=3.0, solid_capstyle="butt", zorder=3)
    if model.course:
        for i, ob in enumerate(model.obstacles):
            S = np.array([p for seg in ob.segments for p in (seg.start, seg.end)], dtype=np.float64)
            ax.annotate(ob.name or f"obstacle {i + 1}", (float(S[:, 0].mean()), float(S[:, 1].max())), xytext=(0, 4),
                        textcoords="offset points", ha="center", va="bottom", fontsize=7, color=SEGMENT_COLOR, zorder=6)
    handles.append(Line2D([], [], color=SEGMENT_COLOR, linewidth=3.0, label="encoded obstacle"))
    if model.apex_heights:
        levels = [(y, f"apex height $y_{{{h + 1}}}$ = {y:g} m") for h, y in enumerate(model.apex_heights)]
    else:
        levels = [(model.apex_height, "apex height y")]
    for height, name in [*levels, (model.touchdown_height, "touchdown height $y_{TD}$")]:
        ax.axhline(height, color="0.6", linewidth=0.7, linestyle=(0, (2, 3)), zorder=1)
        ax.annotate(name, (1.0, height), xycoords=("axes fraction", "data"), xytext=(-3, 2), textcoords="offset points",
                    ha="right", va="bottom", fontsize=7, color="0.45")

    groups: dict[str, list[Run]] = {}
    for run in runs:
        groups.setdefault(run.policy, []).append(run)
    others: list[str] = []
    paths: list[np.ndarray] = []
    for policy, group in groups.items():
        color, marker = policy_style(policy, others)
        for run in group:
            path = mass_center_path(model, run)
            paths.append(path)
            if not draw_runs:
                continue
            ax.plot(path[:, 0], path[:, 1], color=color, linewidth=1.5, zorder=4)
            _direction_arrows(ax, model, run, color)
            X, Y = run.apex_array, apex_heights(model, run)
            ax.plot(X[:, 0], Y, linestyle="none", marker=marker, markersize=4,
                    color=color, markeredgecolor="black", markeredgewidth=0.5, zorder=5)
            ax.plot(X[0, 0], Y[0], linestyle="none", marker="*", markersize=12, color=color,
                    markeredgecolor="black", markeredgewidth=0.7, zorder=6)
        if draw_runs:
            handles.append(Line2D([], [], color=color, linewidth=1.5, marker=marker, markersize=4,
                                  markeredgecolor="black", markeredgewidth=0.5, label=run_label(policy, group)))
    if runs and draw_runs:
        handles.append(Line2D([], [], linestyle="none", marker="*", markersize=10, color="0.6",
                              markeredgecolor="black", label="start"))

    # x: the runs and segments with room around them, within the terrain; y: everything.
    focus = np.vstack(segments + paths)
    everything = np.vstack(segments + paths + ([np.asarray(model.terrain, dtype=np.float64)] if model.terrain else []))
    xlo, xhi = everything[:, 0].min(), everything[:, 0].max()
    if paths:
        room = VIEW_ROOM * (model.apex_height - model.touchdown_height) + 0.15 * (focus[:, 0].max() - focus[:, 0].min())
        xlo, xhi = max(xlo, focus[:, 0].min() - room), min(xhi, focus[:, 0].max() + room)
    ylo = min(everything[:, 1].min(), model.touchdown_height)
    yhi = max(everything[:, 1].max(), *model.heights)
    pad = 0.05 * max(xhi - xlo, yhi - ylo)
    ax.set_xlim(xlo - pad, xhi + pad)
    ax.set_ylim(ylo - pad, yhi + 1.5 * pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{sc.name + ': ' if named else ''}sagittal plane, mass-center paths", fontsize=10)
    return handles


#: A flight half (apex to touchdown) that moves less than this (m) gets no direction arrow.
STILL = 0.01

#: Room left and right of the runs in the sagittal view, in units of ``y - y_TD``.
VIEW_ROOM = 1.0


def _direction_arrows(ax: Axes, model: HopperModel, run: Run, color: Any) -> None:
    """An arrowhead half way down each flight from an apex, pointing the way the hopper
    moves (so that a reversal shows)."""
    g, y_td = model.gravity, model.touchdown_height
    for (x0, v0), y in zip(run.apex_array, apex_heights(model, run)):
        s = float(np.sqrt(2.0 / g * (y - y_td)))
        if abs(v0) * s < STILL:  # hopping in place: no direction to show
            continue
        t0, t1 = 0.45 * s, 0.55 * s
        a = (x0 + v0 * t0, y - g * t0**2 / 2)
        b = (x0 + v0 * t1, y - g * t1**2 / 2)
        ax.annotate("", xy=b, xytext=a, arrowprops={"arrowstyle": "-|>", "color": color, "lw": 0, "mutation_scale": 11},
                    zorder=5)
