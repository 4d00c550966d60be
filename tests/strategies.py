"""Hypothesis strategies shared by several test modules."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from navreach.result import ReachResult


@st.composite
def state_in_R(draw: st.DrawFn, result: ReachResult) -> list[float]:
    """A convex combination of the vertices of a piece of some R_k, k >= 1 (interior)."""
    pieces = [p for Rk in result.R[1:] for p in Rk.pieces]
    piece = pieces[draw(st.integers(0, len(pieces) - 1))]
    V = piece.vertices.astype(float)
    w = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=len(V), max_size=len(V)))) + 1e-3
    return (w / w.sum() @ V).tolist()
