"""Minkowski sums with a bounded set and the Pontryagin difference of a union.

The Pontryagin difference ``S (-) W = {z : z + w in S for every w in W}`` is the set of
points whose whole disturbance neighbourhood lies in S (Kolmanovsky & Gilbert 1998; the
paper's references 15-17 build robust reach sets from it).  For a convex S it is an
intersection of translates, but for a union of pieces it is *not* the union of the pieces'
differences: a point whose neighbourhood ``z + W`` straddles two pieces belongs to the
difference of the union and to neither piece's.  It is computed here through the
complement, which turns the difference into a Minkowski sum, and a sum distributes over a
union piece by piece::

    S (-) W = Z \\ ((X \\ S) (+) (-W))

where Z is a box that contains ``S (-) W`` and X a box that contains ``Z (+) W`` (so that
every ``z + w`` with z in Z lies in X, and ``z + w`` is outside S exactly when it lies in
``X \\ S``).  Both boxes come from the bounding box of S and that of W.  Since the
difference also lies in ``S - w`` for any one w of W, the cuts start from
``(S - w) n Z`` rather than from Z, which leaves fewer fragments to merge.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import GeometryError
from .arithmetic import Arithmetic
from .enumeration import v_to_h
from .planar import convex_hull
from .polytope import Polytope
from .union import keep_piece, merge_pieces, subtract

__all__ = ["minkowski_sum", "pontryagin_difference"]


def minkowski_sum(P: Polytope, points: np.ndarray) -> Polytope | None:
    """``P (+) conv(points)``: the hull of every vertex of P plus every point.

    *points* are the vertices of the second set (one per row), in P's number type.  In
    the plane the hull is found exactly by a monotone chain, elsewhere by cdd's halfspace
    enumeration.  Returns None when the sum has empty interior (then P has none either).
    """
    arith = P.arith
    sums = (P.vertices[:, None, :] + points[None, :, :]).reshape(-1, P.dim)
    if P.dim == 2:
        hull = convex_hull(sums, arith)
        if len(hull) < 3:
            return None
        return keep_piece(_polygon(hull, arith))
    A, b, full = v_to_h(arith, sums)
    if not full:
        return None
    return keep_piece(Polytope(A, b, arith))


def _polygon(hull: np.ndarray, arith: Arithmetic) -> Polytope:
    """The polygon with counter-clockwise vertices *hull*: one row per edge, no cdd call.

    The edge from p to q has the outward normal ``(q_y - p_y, p_x - q_x)``, so its row is
    ``a . x <= a . p``; exact with rationals.
    """
    nxt = np.roll(hull, -1, axis=0)
    A = np.empty((len(hull), 2), dtype=hull.dtype)
    A[:, 0] = nxt[:, 1] - hull[:, 1]
    A[:, 1] = hull[:, 0] - nxt[:, 0]
    b = (A * hull).sum(axis=1)
    p = Polytope(A, b, arith, _minimal=True)
    p._vertices = hull
    return p


def pontryagin_difference(pieces: Sequence[Polytope], W: Polytope) -> list[Polytope]:
    """Interior-disjoint pieces of ``(u pieces) (-) W`` for a bounded, non-empty W.

    *pieces* are interior-disjoint polytopes (a union S); W may have empty interior (a
    point, a segment).  See the module docstring for the method.  Parts of the result
    without interior, and gaps in S thinner than the sliver rule sees (see
    :func:`~navreach.geometry.keep_piece`), are dropped like everywhere else.
    """
    pieces = list(pieces)
    if not pieces:
        return []
    arith = pieces[0].arith
    Wv = W.vertices
    if len(Wv) == 0:
        raise GeometryError("the disturbance set W is empty")
    lo = np.array([min(p.vertices[:, i].min() for p in pieces) for i in range(W.dim)], dtype=object)
    hi = np.array([max(p.vertices[:, i].max() for p in pieces) for i in range(W.dim)], dtype=object)
    wlo = np.array([Wv[:, i].min() for i in range(W.dim)], dtype=object)
    whi = np.array([Wv[:, i].max() for i in range(W.dim)], dtype=object)
    # z + W within S needs z + w in [lo, hi] for every w: so z lies in Z = [lo - wlo, hi - whi]
    # (empty when W is wider than S), and every z + w with z in Z lies in X = [lo, hi].
    zlo, zhi = lo - wlo, hi - whi
    if any(a >= b for a, b in zip(zlo, zhi)):
        return []
    Z = Polytope.from_box(_typed(zlo, arith), _typed(zhi, arith), arith)
    X = Polytope.from_box(_typed(lo, arith), _typed(hi, arith), arith)
    # X \ S in as few pieces as merging allows: each piece costs a sum and a cut below.
    outside = merge_pieces(subtract([X], pieces))
    grown = [g for g in (minkowski_sum(c, -Wv) for c in outside) if g is not None]
    # Cutting by the largest pieces first leaves the fewest fragments.
    grown.sort(key=Polytope.volume, reverse=True)
    # S (-) W lies in S - w for every w of W, so the cuts start from S - w0 within Z
    # (pieces that are mostly the answer already) rather than from all of Z.
    w0 = Wv[0]
    start = [q for q in (keep_piece(_translate(p, -w0).intersect(Z)) for p in pieces) if q is not None]
    return merge_pieces(subtract(start, grown))


def _translate(P: Polytope, shift: np.ndarray) -> Polytope:
    """``P + shift``, its rows and vertices moved exactly (no enumeration)."""
    return Polytope.from_arrays(P.A, P.b + P.A.dot(shift), P.arith, vertices=P.vertices + shift, minimal=P._minimal)


def _typed(values: np.ndarray, arith: Arithmetic) -> list:
    return [v for v in values] if arith.exact else [float(v) for v in values]
