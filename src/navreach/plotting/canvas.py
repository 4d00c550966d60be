"""The canvas every figure is drawn on: a Figure on its own Agg canvas, no pyplot.

The funnel, the sagittal plane and whole figures all start from :func:`new_figure`; it
lives here, below all three, so that none of them imports another to get it.  The
figure is a :class:`NotebookFigure`: a plain matplotlib Figure that a notebook shows as
a PNG when it is the value of a cell, without pyplot and whatever the backend.
"""

from __future__ import annotations

import io
from typing import Any

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["NotebookFigure", "new_figure", "figure_legend"]


class NotebookFigure(Figure):
    """A :class:`matplotlib.figure.Figure` that displays itself in Jupyter.

    IPython shows an object by its ``_repr_png_``; a plain Figure has none unless pyplot's
    inline backend registered a formatter for it (which then takes precedence, so a
    figure is never shown twice).
    """

    def _repr_png_(self) -> bytes:
        image = io.BytesIO()
        self.savefig(image, format="png", dpi=self.dpi)
        return image.getvalue()


def new_figure(size: tuple[float, float]) -> NotebookFigure:
    """A figure of *size* inches on its own Agg canvas, with constrained layout."""
    fig = NotebookFigure(figsize=size, layout="constrained")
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
