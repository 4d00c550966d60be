"""The canvas every figure is drawn on: a plain Figure on its own Agg canvas, no pyplot.

The funnel, the sagittal plane and whole figures all start from :func:`new_figure`; it
lives here, below all three, so that none of them imports another to get it.
"""

from __future__ import annotations

from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["new_figure", "figure_legend"]


def new_figure(size: tuple[float, float]) -> Figure:
    """A figure of *size* inches on its own Agg canvas, with constrained layout."""
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def figure_legend(fig: Figure, handles: list[Any], ncol: int = 4) -> None:
    """The legend below the panels, in as many columns (at most *ncol*) as fit its width."""
    renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]  # the Agg canvas of new_figure
    for columns in range(min(ncol, len(handles)), 0, -1):
        legend = fig.legend(handles=handles, loc="outside lower center", ncol=columns, fontsize=8, frameon=False)
        if columns == 1 or legend.get_window_extent(renderer).width <= fig.bbox.width:
            return
        legend.remove()
