"""``navreach plot-sweep``: a measure of a study's table over one or two of its axes.

Two axes give a heat map, one cell per scenario (cell edges halfway between neighbouring
axis values); one axis gives a line.  Rows whose measure is empty (a start state that is
not reachable has no steps) are drawn in :data:`EMPTY_COLOR`, rows that are not ``ok``
(invalid or failed) in :data:`REFUSED_COLOR`.  The *feasibility contour* separates the
scenarios in which the task can be done from the others, drawn on the cells' edges: those whose first start state is
reachable (or already in G) when the study has start states, else those with a non-empty
winning set.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import rc_context
from matplotlib.collections import LineCollection
from matplotlib.colors import ListedColormap
from matplotlib.patches import Patch

from ..errors import NavreachError
from ..files import atomic_output
from ..sweep_table import read_sweep_table
from .canvas import new_figure
from .figure import FORMATS

__all__ = ["EMPTY_COLOR", "REFUSED_COLOR", "FEASIBLE_COLOR", "SweepPlot", "sweep_axes", "save_sweep_plot"]

#: Cells of ok rows whose measure is empty (no steps: the start is not reachable).
EMPTY_COLOR = "#d9d9d9"
#: Cells of rows that are invalid or failed.
REFUSED_COLOR = "#6b6b6b"
#: The feasibility contour (and, for one axis, the feasibility boundaries).
FEASIBLE_COLOR = "#d62728"

_NO_DATE = {"pdf": {"CreationDate": None}, "svg": {"Date": None}, "png": {}}
_COLORMAP = "viridis"


@dataclass(frozen=True)
class SweepPlot:
    """What :func:`save_sweep_plot` drew.

    ``pixels`` maps each drawn ``(x, y)`` axis value pair (``(x, None)`` for one axis) to
    the pixel ``(column, row)`` of its cell centre (or point) in a PNG, row 0 at the top.
    """

    path: Path
    cells: int
    feasible: int
    pixels: Mapping[tuple[float, float | None], tuple[int, int]]


def sweep_axes(columns: Sequence[str]) -> list[str]:
    """The axis columns of a sweep table: those between ``row`` and ``status``."""
    return list(columns[1 : columns.index("status")])


def _number(value: Any) -> float | None:
    if value is None or value == "":
        return None
    if isinstance(value, bool):
        return float(value)
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _feasible(row: Mapping[str, Any], columns: Sequence[str]) -> bool:
    if row.get("status") != "ok":
        return False
    if "start0_region" in columns:
        return row.get("start0_region") in ("reachable", "goal")
    area = _number(row.get("area_winning"))
    return area is not None and area > 0


def save_sweep_plot(
    table: str | os.PathLike[str],
    output: str | os.PathLike[str],
    x: str,
    measure: str,
    y: str | None = None,
    dpi: int = 100,
    title: str | None = None,
    xlabel: str | None = None,
    ylabel: str | None = None,
) -> SweepPlot:
    """Draw *measure* of the sweep table *table* over the axis *x* (and *y*) into *output*.

    The axes are labelled with their key paths and the title names the measure and the
    table, unless *xlabel*, *ylabel* or *title* say otherwise.

    Raises
    ------
    NavreachError
        When the table cannot be read, a column is not in it, the measure is not a number,
        the chosen axes leave several rows per cell (the study has more axes), or the
        figure cannot be written.  One line naming the file and the column.
    """
    target = Path(output)
    fmt = FORMATS.get(target.suffix.lower())
    if fmt is None:
        given = f"suffix {target.suffix!r}" if target.suffix else "no suffix"
        raise NavreachError(f"{output}: cannot write: {given}; a figure file ends in {', '.join(FORMATS)}")
    columns, rows = read_sweep_table(table)
    axes = sweep_axes(columns)
    for option, name in (("--x", x), ("--y", y)):
        if name is not None and name not in axes:
            raise NavreachError(f"{table}: {option} {name}: not an axis of the study (its axes: {', '.join(axes)})")
    if x == y:
        raise NavreachError(f"{table}: --x and --y are both {x}; give two axes, or leave --y out for a line")
    if measure not in columns:
        numeric = [c for c in columns if c.startswith(("area_", "start")) or c in ("K", "fixed_point_k", "seconds")]
        raise NavreachError(f"{table}: --measure {measure}: no such column (measures: {', '.join(numeric[:12])}, ...)")
    if measure in axes or any(rows and r.get(measure) not in (None, "") and _number(r.get(measure)) is None for r in rows):
        raise NavreachError(f"{table}: --measure {measure}: not a numeric measure")
    if not rows:
        raise NavreachError(f"{table}: the table has no rows to draw")
    cells: dict[tuple[float, float | None], Mapping[str, Any]] = {}
    for r in rows:
        cx, cy = _number(r[x]), (_number(r[y]) if y is not None else None)
        if cx is None or (y is not None and cy is None):
            raise NavreachError(f"{table}: row {r['row']}: an axis value is not a number")
        assert cx is not None
        if (cx, cy) in cells:
            others = [a for a in axes if a not in (x, y) and r[a] != cells[(cx, cy)][a]]
            raise NavreachError(
                f"{table}: several rows have {x} = {cx:g}" + (f" and {y} = {cy:g}" if y is not None else "") + f"; the study has more axes ({', '.join(others)}): plot a table of two axes"
            )
        cells[(cx, cy)] = r
    fig = new_figure((7.0, 5.0) if y is not None else (7.0, 4.0))
    fig.set_dpi(dpi)
    ax = fig.add_subplot()
    feasible = sum(1 for r in cells.values() if _feasible(r, columns))
    if y is not None:
        _heat_map(fig, ax, cells, columns, x, y, measure)
    else:
        _line(ax, cells, columns, x, measure)
    ax.set_xlabel(xlabel if xlabel is not None else x)
    ax.set_ylabel(ylabel if ylabel is not None else (y if y is not None else measure))
    ax.set_title(title if title is not None else f"{measure} of {Path(table).name}: {feasible} of {len(cells)} scenarios feasible", fontsize=10)
    fig.canvas.draw()
    height = fig.bbox.height
    pixels = {}
    for key in cells:
        px, py = ax.transData.transform((key[0], key[1] if key[1] is not None else _plotted(cells[key], measure)))
        pixels[key] = (int(round(px)), int(round(height - py)))
    with atomic_output(target) as tmp:
        with rc_context({"svg.hashsalt": "navreach"}):
            fig.savefig(tmp, format=fmt, dpi=dpi, metadata=_NO_DATE[fmt])
    return SweepPlot(target, len(cells), feasible, pixels)


def _plotted(row: Mapping[str, Any], measure: str) -> float:
    value = _number(row.get(measure)) if row.get("status") == "ok" else None
    return value if value is not None else 0.0


def _edges(values: np.ndarray) -> np.ndarray:
    if len(values) == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    mid = (values[1:] + values[:-1]) / 2
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


def _heat_map(fig: Any, ax: Any, cells: Mapping[tuple[float, float | None], Mapping[str, Any]], columns: Sequence[str], x: str, y: str, measure: str) -> None:
    xs = np.array(sorted({k[0] for k in cells}))
    ys = np.array(sorted({k[1] for k in cells if k[1] is not None}))
    value = np.full((len(ys), len(xs)), np.nan)
    state = np.zeros((len(ys), len(xs)))  # 0: no row, 1: empty measure, 2: refused
    feasible = np.zeros((len(ys), len(xs)))
    for (cx, cy), r in cells.items():
        i, j = int(np.searchsorted(xs, cx)), int(np.searchsorted(ys, cy if cy is not None else np.nan))
        if r.get("status") != "ok":
            state[j, i] = 2
        else:
            v = _number(r.get(measure))
            if v is None:
                state[j, i] = 1
            else:
                value[j, i] = v
        feasible[j, i] = 1.0 if _feasible(r, columns) else 0.0
    X, Y = _edges(xs), _edges(ys)
    background = np.ma.masked_where(state == 0, state)
    ax.pcolormesh(X, Y, background, cmap=ListedColormap([EMPTY_COLOR, REFUSED_COLOR]), vmin=1, vmax=2, shading="flat")
    mesh = ax.pcolormesh(X, Y, np.ma.masked_invalid(value), cmap=_COLORMAP, shading="flat")
    fig.colorbar(mesh, ax=ax, label=measure)
    ax.add_collection(LineCollection(_boundary(X, Y, feasible), colors=FEASIBLE_COLOR, linewidths=2.0))
    handles = [Patch(color=FEASIBLE_COLOR, label="feasibility boundary"), Patch(color=EMPTY_COLOR, label=f"{measure} empty"), Patch(color=REFUSED_COLOR, label="invalid or failed")]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8, frameon=False)
    ax.set_xlim(X[0], X[-1])
    ax.set_ylim(Y[0], Y[-1])


def _boundary(X: np.ndarray, Y: np.ndarray, feasible: np.ndarray) -> list[list[tuple[float, float]]]:
    """The feasibility contour on the cells' edges: every edge between a feasible cell
    and an infeasible neighbour (the cells are the scenarios; nothing is interpolated)."""
    segments = []
    rows, cols = feasible.shape
    for j in range(rows):
        for i in range(cols):
            if i + 1 < cols and feasible[j, i] != feasible[j, i + 1]:
                segments.append([(X[i + 1], Y[j]), (X[i + 1], Y[j + 1])])
            if j + 1 < rows and feasible[j, i] != feasible[j + 1, i]:
                segments.append([(X[i], Y[j + 1]), (X[i + 1], Y[j + 1])])
    return segments


def _line(ax: Any, cells: Mapping[tuple[float, float | None], Mapping[str, Any]], columns: Sequence[str], x: str, measure: str) -> None:
    keys = sorted(cells)
    xs = np.array([k[0] for k in keys])
    values = np.array([_number(cells[k].get(measure)) if cells[k].get("status") == "ok" else None for k in keys], dtype=float)
    ok = ~np.isnan(values)
    ax.plot(xs[ok], values[ok], "o-", color="#1f77b4", label=measure, markersize=4)
    empty = [k[0] for k in keys if cells[k].get("status") == "ok" and _number(cells[k].get(measure)) is None]
    refused = [k[0] for k in keys if cells[k].get("status") != "ok"]
    if empty:
        ax.plot(empty, [0.0] * len(empty), "s", color=EMPTY_COLOR, label=f"{measure} empty")
    if refused:
        ax.plot(refused, [0.0] * len(refused), "x", color=REFUSED_COLOR, label="invalid or failed")
    feasible = [_feasible(cells[k], columns) for k in keys]
    for a, b, fa, fb in zip(xs[:-1], xs[1:], feasible[:-1], feasible[1:]):
        if fa != fb:
            ax.axvline((a + b) / 2, color=FEASIBLE_COLOR, linestyle="--", linewidth=2.0, label="feasibility boundary")
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), fontsize=8)
