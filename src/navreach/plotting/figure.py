"""Whole figures: the funnel, the sagittal plane or both side by side, and writing them.

Figures are plain :class:`matplotlib.figure.Figure` objects on an Agg canvas: no pyplot,
no global backend, nothing shown on screen.
"""

from __future__ import annotations

import os
import textwrap
from pathlib import Path
from typing import Any, Sequence

from matplotlib import rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..errors import NavreachError
from ..files import atomic_output
from ..result import ReachResult
from .funnel import check_funnel, draw_funnel, shown_bands
from .runs import checked_runs
from .sagittal import check_sagittal, draw_sagittal

__all__ = ["KINDS", "FORMATS", "new_figure", "draw_figure", "save_figure", "default_kind"]

#: The figure kinds.
KINDS = ("funnel", "sagittal", "both")

#: Output formats, by file suffix.
FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}

#: Metadata that would change from one run to the next (PDF and SVG record a date).
_NO_DATE = {"pdf": {"CreationDate": None}, "svg": {"Date": None}, "png": {}}


def new_figure(size: tuple[float, float]) -> Figure:
    """A figure of *size* inches on its own Agg canvas, with constrained layout."""
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def default_kind(result: ReachResult) -> str:
    """``both`` for a hopper scenario, ``funnel`` otherwise."""
    return "both" if result.scenario.hopper is not None else "funnel"


def _check(result: ReachResult, kind: str | None, options: dict[str, Any]) -> str:
    kind = default_kind(result) if kind is None else kind
    if kind not in KINDS:
        raise NavreachError(f"unknown figure kind {kind!r}; expected one of: {', '.join(KINDS)}")
    if kind in ("funnel", "both"):
        check_funnel(result)
        shown_bands(result, options.get("max_k"))
    if kind in ("sagittal", "both"):
        check_sagittal(result)
    unknown = set(options) - {"max_k", "outlines", "label_bands"}
    if unknown:
        raise TypeError(f"unknown figure options: {', '.join(sorted(unknown))}")
    return kind


def draw_figure(result: ReachResult, kind: str | None = None, runs: Sequence[Any] = (), **options: Any) -> Figure:
    """Draw a figure of *result*.

    Parameters
    ----------
    result
        The computed sets.
    kind
        ``funnel`` (apex plane), ``sagittal`` (x-y plane) or ``both`` side by side, as in
        a row of the paper's Figure 6; default :func:`default_kind`.
    runs
        Runs drawn on every panel (see :func:`~navreach.plotting.plot_funnel`).
    **options
        ``max_k``, ``outlines`` and ``label_bands`` of
        :func:`~navreach.plotting.plot_funnel`.

    Raises
    ------
    NavreachError
        For an unknown kind, a funnel of a state that is not planar, a sagittal figure
        of a scenario that is not a hopper, or a run of another scenario.
    """
    kind = _check(result, kind, options)
    plotted = checked_runs(result, runs)
    sc = result.scenario
    max_k, outlines, label_bands = options.get("max_k"), options.get("outlines", False), options.get("label_bands", True)
    if kind == "both":
        fig = new_figure((14.0, 5.6))
        left, right = fig.subplots(1, 2, width_ratios=[1.0, 1.3])
        handles = draw_funnel(left, result, plotted, max_k, outlines, label_bands, named=False)
        handles += draw_sagittal(right, result, plotted, named=False)
    elif kind == "funnel":
        fig = new_figure((7.0, 6.0))
        handles = draw_funnel(fig.add_subplot(), result, plotted, max_k, outlines, label_bands, named=False)
    else:
        fig = new_figure((8.0, 4.2))
        handles = draw_sagittal(fig.add_subplot(), result, plotted, named=False)
    unique: dict[str, Any] = {}
    for handle in handles:
        unique.setdefault(handle.get_label(), handle)  # runs and start appear in both panels
    fig.legend(handles=list(unique.values()), loc="outside lower center", ncol=4, fontsize=8, frameon=False)
    title = f"{sc.name}: {sc.description}" if sc.description else sc.name
    fig.suptitle(textwrap.fill(title, int(11 * fig.get_figwidth())), fontsize=11)
    return fig


def save_figure(
    result: ReachResult,
    path: str | os.PathLike[str],
    kind: str | None = None,
    runs: Sequence[Any] = (),
    dpi: float = 100,
    **options: Any,
) -> Path:
    """Draw a figure of *result* (see :func:`draw_figure`) and write it to *path*.

    The format comes from the suffix (``.png``, ``.pdf`` or ``.svg``).  The file is
    written to a temporary file in the same folder and renamed to *path* when complete:
    on any failure no file appears and a file already at *path* is left as it was.  PDF
    and SVG files record no date, so that the same figure gives the same file.

    Parameters
    ----------
    dpi
        Resolution of a PNG (dots per inch); PDF and SVG are vector files.

    Returns
    -------
    Path
        *path*.

    Raises
    ------
    NavreachError
        For an unknown suffix, a folder that does not exist, and as :func:`draw_figure`;
        all of them before anything is drawn or written.
    """
    target = Path(path)
    fmt = FORMATS.get(target.suffix.lower())
    if fmt is None:
        given = f"suffix {target.suffix!r}" if target.suffix else "no suffix"
        raise NavreachError(f"{path}: cannot write: {given}; a figure file ends in {', '.join(FORMATS)}")
    if not (isinstance(dpi, (int, float)) and not isinstance(dpi, bool) and 10 <= dpi <= 1200):
        raise NavreachError(f"the resolution must be between 10 and 1200 dpi, got {dpi!r}")
    fig = draw_figure(result, kind, runs, **options)
    with atomic_output(target) as tmp:
        # A fixed SVG id salt: the same figure gives the same file.
        with rc_context({"svg.hashsalt": "navreach"}):
            fig.savefig(tmp, format=fmt, dpi=dpi, metadata=_NO_DATE[fmt])
    return target
