"""The canvas every figure is drawn on: a plain Figure on its own Agg canvas, no pyplot.

The funnel, the sagittal plane and whole figures all start from :func:`new_figure`; it
lives here, below all three, so that none of them imports another to get it.
"""

from __future__ import annotations

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["new_figure"]


def new_figure(size: tuple[float, float]) -> Figure:
    """A figure of *size* inches on its own Agg canvas, with constrained layout."""
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig
