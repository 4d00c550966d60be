"""The R_k recursion of navreach in the plane, with GEOS (shapely): a bench-only reference.

``make bench`` times navreach's float mode next to this on the planar scenarios whose
unions have many pieces (the hump obstacles and goal boxes of ``bench/generated.py``).
It computes the same sets as :func:`reference_polytope.compute_reference`, from the same
inputs, for a planar map ``q+ = A q + B u + c`` with an invertible ``A`` and a scalar
control ``u`` in ``[u_lo, u_hi]``::

    R_0 = G,   R_{k+1} = Pre(R_k) n D \\ (O u G),   P_k = R_k \\ (R_0 u ... u R_{k-1})

GEOS works on polygons with holes in double precision, without a sliver rule, and
merges everything into one (multi)polygon per set; navreach's sets are unions of convex
pieces, so their areas agree to rounding and slivers, not their pieces.

``Pre(T) = A^-1 (T (+) S - c)`` with the segment ``S = -B [u_lo, u_hi]``, and the
Minkowski sum of any polygon with a segment from ``s1`` to ``s2`` is
``(T + s1) u (the parallelograms swept by T's edges)``: a point of ``T + s`` either
lies in ``T + s1`` or crosses the boundary of T on its way from s to s1.
"""

from __future__ import annotations

import time

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Polygon

__all__ = ["compute_reference", "polygon_of"]


def polygon_of(H: np.ndarray, h: np.ndarray, box: Polygon) -> Polygon:
    """``{x : H x <= h}`` within *box*, by clipping the box's corners row by row."""
    pts = np.asarray(box.exterior.coords)[:-1]
    for a, beta in zip(np.atleast_2d(H), np.ravel(h)):
        s = beta - pts @ a
        out = []
        for k in range(len(pts)):
            p, q, sp, sq = pts[k], pts[(k + 1) % len(pts)], s[k], s[(k + 1) % len(pts)]
            if sp >= 0:
                out.append(p)
            if (sp > 0 > sq) or (sp < 0 < sq):
                out.append(p + sp / (sp - sq) * (q - p))
        if len(out) < 3:
            return Polygon()
        pts = np.array(out)
    return Polygon(pts)


def _edges(geom) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for poly in getattr(geom, "geoms", [geom]):
        if poly.is_empty:
            continue
        for ring in [poly.exterior, *poly.interiors]:
            xy = np.asarray(ring.coords)
            out += list(zip(xy[:-1], xy[1:]))
    return out


def _preimage(T, A_inv: np.ndarray, c: np.ndarray, s1: np.ndarray, s2: np.ndarray, D: Polygon):
    step = s2 - s1
    parts = [affinity.translate(T, *s1)]
    for p, q in _edges(T):
        e = q - p
        if e[0] * step[1] - e[1] * step[0] != 0:  # a parallelogram with area
            parts.append(Polygon([p + s1, q + s1, q + s2, p + s2]))
    swept = shapely.unary_union(parts)
    moved = affinity.translate(swept, *(-c))
    pre = affinity.affine_transform(moved, [A_inv[0, 0], A_inv[0, 1], A_inv[1, 0], A_inv[1, 1], 0.0, 0.0])
    return pre.intersection(D)


def compute_reference(A, B, c, U, D, G, O, K: int) -> dict:
    """R_0..R_K and P_0..P_K as shapely geometries (same inputs as reference_polytope).

    ``U`` and ``D`` are ``(H, h)`` pairs, ``G`` and ``O`` lists of them (unions; pieces
    may be unbounded).  Returns ``{"R": [...], "P": [...], "seconds": float}``, the wall
    time of the whole computation, clipping G and O to D included.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(2, -1)
    c = np.asarray(c, dtype=float).reshape(2)
    if A.shape != (2, 2) or B.shape[1] != 1:
        raise ValueError("the GEOS reference takes planar states and a scalar control")
    HU, hU = (np.asarray(x, dtype=float) for x in U)
    ends = [hU[i] / HU[i, 0] for i in range(len(hU))]
    u_lo = max(e for e, a in zip(ends, HU[:, 0]) if a < 0)
    u_hi = min(e for e, a in zip(ends, HU[:, 0]) if a > 0)
    t0 = time.perf_counter()
    HD, hD = (np.asarray(x, dtype=float) for x in D)
    lo, hi = _bounds(HD, hD)
    box = Polygon([(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])])
    domain = polygon_of(HD, hD, box)
    goal = shapely.unary_union([polygon_of(H, h, domain) for H, h in G])
    obstacle = shapely.unary_union([polygon_of(H, h, domain) for H, h in O] or [Polygon()])
    free = domain.difference(obstacle.union(goal))
    A_inv = np.linalg.inv(A)
    s1, s2 = -(B[:, 0] * u_lo), -(B[:, 0] * u_hi)
    R, P = [goal], [goal]
    covered = goal
    for _ in range(int(K)):
        Rk = _preimage(R[-1], A_inv, c, s1, s2, domain).intersection(free) if not R[-1].is_empty else Polygon()
        R.append(Rk)
        P.append(Rk.difference(covered))
        covered = covered.union(Rk)
    return {"R": R, "P": P, "seconds": time.perf_counter() - t0}


def _bounds(H: np.ndarray, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The bounding box of the bounded polygon ``H x <= h`` (from its halfplane pairs)."""
    from scipy.optimize import linprog

    lo, hi = np.zeros(2), np.zeros(2)
    for i in range(2):
        e = np.eye(2)[i]
        lo[i] = linprog(e, A_ub=H, b_ub=h, bounds=[(None, None)] * 2).fun
        hi[i] = -linprog(-e, A_ub=H, b_ub=h, bounds=[(None, None)] * 2).fun
    return lo, hi
