"""Planar geometry: hulls, clipping, distances to segments, union boundaries, unit rows.

The one home of the two-dimensional helpers that the polytopes (vertex enumeration by
clipping, merging by hull area), the controller (margins to the boundary of a union), the
figures (band labels) and the firmware tables (the exposed boundary, which pieces a path
can meet) share.  Everything takes plain arrays: points are rows ``(x, y)``, a segment
``j`` runs from ``P0[j]`` to ``P1[j]``, and a halfplane is ``a . x <= b``.  Functions that
take an :class:`~navreach.geometry.arithmetic.Arithmetic` are exact with rationals;
the others work in double precision.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import tolerances
from .arithmetic import Arithmetic, slack_sign

__all__ = [
    "clip_polygon",
    "convex_hull",
    "clip_polygon_rows",
    "counter_clockwise",
    "exposed_edges",
    "DISC_ENUMERATION_EDGES",
    "inscribed_disc",
    "polygon_area",
    "polygon_meets",
    "segment_distances",
    "segment_segment_distances",
    "split_polygon",
    "SPLIT_ARRAY_VERTICES",
    "unit_rows",
]


def _cross(o: Any, a: Any, b: Any) -> Any:
    """``(a - o) x (b - o)``: positive when o, a, b turn left."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convex_hull(points: np.ndarray, arith: Arithmetic, merge_tol: float | None = None) -> np.ndarray:
    """Vertices of the convex hull of plane points, counter-clockwise (monotone chain).

    Exact with rationals; points on a hull edge are left out, and a single point has an
    empty hull.  In float mode points within
    *merge_tol* (default ``CLIP_TOL``, as clipping does; 0 keeps every distinct point) of
    each other are first taken as one, so that the hull has no edge shorter than that; the
    turn test itself is exact on the given numbers.

    >>> from navreach.geometry import FLOAT
    >>> convex_hull(np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.2], [1.0, 1.0], [0.0, 1.0]]), FLOAT).tolist()
    [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    """
    pts = sorted(set(map(tuple, points.tolist())))
    tol = tolerances.CLIP_TOL if merge_tol is None else merge_tol
    if not arith.exact and tol > 0:
        kept: list = []
        for p in pts:
            if all(math.hypot(p[0] - q[0], p[1] - q[1]) > tol for q in kept):
                kept.append(p)
        pts = kept
    chain: list = []
    # Exact mode decides each turn in floats first (see _turns_left), points by index.
    floats = _float_points(pts) if arith.exact else None
    order = list(range(len(pts)))
    for seq in (order, order[::-1]):
        part: list = []
        for i in seq:
            while len(part) >= 2 and not _turns_left(pts, floats, part[-2], part[-1], i):
                part.pop()
            part.append(i)
        chain += [pts[i] for i in part[:-1]]
    if arith.exact:
        out = np.empty((len(chain), 2), dtype=object)
        for i, pt in enumerate(chain):
            out[i, :] = pt
        return out
    return np.array(chain, dtype=np.float64).reshape(-1, 2)


def _float_points(pts: list) -> list[tuple[float, float]] | None:
    """The points as float pairs, or None when one does not fit in a double."""
    try:
        return [(float(x), float(y)) for x, y in pts]
    except OverflowError:
        return None


def _turns_left(pts: list, floats: list[tuple[float, float]] | None, o: int, a: int, b: int) -> bool:
    """Whether points o, a, b (indices) turn strictly left, exactly.

    With *floats* (exact mode) the cross product is evaluated in doubles first; only when
    it is within ``EXACT_FILTER`` of zero, relative to the sizes of its terms, is it
    evaluated again with the rationals (the float sign is the exact one elsewhere: each
    term's rounding errs by a few 2^-53 of that size).
    """
    if floats is not None:
        (ox, oy), (ax, ay), (bx, by) = floats[o], floats[a], floats[b]
        approx = (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)
        size = (abs(ax) + abs(ox)) * (abs(by) + abs(oy)) + (abs(ay) + abs(oy)) * (abs(bx) + abs(ox))
        if abs(approx) > tolerances.EXACT_FILTER * size:
            return approx > 0
    return bool(_cross(pts[o], pts[a], pts[b]) > 0)


def polygon_area(V: np.ndarray, arith: Arithmetic) -> Any:
    """Area of the polygon with counter-clockwise vertices *V* (a Fraction in exact mode)."""
    pts = V.tolist()
    if len(pts) < 3:
        return 0
    twice = sum(p[0] * q[1] - q[0] * p[1] for p, q in zip(pts, pts[1:] + pts[:1]))
    return twice / 2


def counter_clockwise(V: np.ndarray) -> np.ndarray:
    """The vertices of a convex polygon sorted counter-clockwise around their mean."""
    F = V.astype(np.float64)
    c = F.mean(axis=0)
    order = np.argsort(np.arctan2(F[:, 1] - c[1], F[:, 0] - c[0]), kind="stable")
    return V[order]


def _exact_slacks(pts: list, a0: Any, a1: Any, beta: Any) -> list | None:
    """The slacks ``beta - a . p`` of exact points as clipping uses them, or None when
    every one is >= 0 (nothing to cut).

    Decided in floats first, as in :func:`_turns_left`: a slack whose float value is
    farther from zero than ``EXACT_FILTER`` of its terms' size has that sign.  The exact
    value is computed only where the sign is not clear, and at the two ends of each edge
    that the line crosses (their values place the new vertex); elsewhere the list holds
    the sign alone (-1, 0 or 1), which is all that clipping reads there.
    """
    try:
        f0, f1, fb = float(a0), float(a1), float(beta)
        floats = [(float(x), float(y)) for x, y in pts]
    except OverflowError:
        floats = None
    if floats is None:
        s = [beta - (a0 * x + a1 * y) for x, y in pts]
        return None if all(v >= 0 for v in s) else s
    out: list = []
    for (x, y), (fx, fy) in zip(pts, floats):
        approx = fb - (f0 * fx + f1 * fy)
        if abs(approx) > tolerances.EXACT_FILTER * (abs(fb) + abs(f0 * fx) + abs(f1 * fy)):
            out.append(1 if approx > 0 else -1)
        else:
            out.append(slack_sign(beta, (a0, a1), (x, y)))
    if all(v >= 0 for v in out):
        return None
    m = len(out)
    for i in range(m):
        j = (i + 1) % m
        if (out[i] > 0 > out[j]) or (out[i] < 0 < out[j]):
            for k in (i, j):
                if isinstance(out[k], int):
                    x, y = pts[k]
                    out[k] = beta - (a0 * x + a1 * y)
    return out


def _kept_side(pts: list, s: list) -> list:
    """One Sutherland-Hodgman step on the vertex list *pts* with slacks *s*: the vertices
    of slack >= 0, and a new vertex where an edge's slack changes sign."""
    out = []
    m = len(pts)
    for i in range(m):
        p, sp = pts[i], s[i]
        q, sq = pts[(i + 1) % m], s[(i + 1) % m]
        if sp >= 0:
            out.append(p)
        if (sp > 0 > sq) or (sp < 0 < sq):
            t = sp / (sp - sq)
            out.append([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])])
    return out


def clip_polygon(V: np.ndarray, a: Any, beta: Any, arith: Arithmetic, snap: float | None = None) -> np.ndarray:
    """The vertices (counter-clockwise) of the convex polygon *V* cut by ``a . x <= beta``.

    One step of Sutherland-Hodgman.  In float mode a vertex within *snap* (default
    ``CLIP_TOL``) of the line counts as on it, so that no near-duplicate vertex is made;
    ``snap=0`` decides on the signs as computed.
    """
    if len(V) == 0:
        return V
    pts = V.tolist()
    a0, a1 = a.tolist() if hasattr(a, "tolist") else a
    if arith.exact:
        s = _exact_slacks(pts, a0, a1, beta)
        if s is None:
            return V
    else:
        s = [beta - (a0 * x + a1 * y) for x, y in pts]
    if not arith.exact:
        tol = tolerances.CLIP_TOL if snap is None else snap
        s = [0.0 if abs(v) <= tol else float(v) for v in s]
    if all(v >= 0 for v in s):
        return V
    out = _kept_side(pts, s)
    if not out:
        return arith.zeros((0, 2))
    if arith.exact:
        arr = np.empty((len(out), 2), dtype=object)
        arr[:, :] = out
        return arr
    return np.array(out, dtype=np.float64)


def clip_polygon_rows(V: np.ndarray, A: np.ndarray, b: np.ndarray, arith: Arithmetic) -> np.ndarray:
    """:func:`clip_polygon` by each row ``A[i] . x <= b[i]`` in turn, the same arrays.

    Float mode keeps the vertices as Python floats from row to row (the same operations as
    one call per row, which convert to and from arrays each time); intersecting two
    pieces clips by every row of one of them.

    >>> from navreach.geometry import FLOAT
    >>> square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    >>> clip_polygon_rows(square, np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([1.0, 1.0]), FLOAT).tolist()
    [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    """
    if arith.exact:
        for a, beta in zip(A, b):
            V = clip_polygon(V, a, beta, arith)
        return V
    pts, changed = V.tolist(), False
    tol = tolerances.CLIP_TOL
    for (a0, a1), beta in zip(A.tolist(), b.tolist()):
        if not pts:
            break
        s = [beta - (a0 * x + a1 * y) for x, y in pts]
        s = [0.0 if abs(v) <= tol else float(v) for v in s]
        if all(v >= 0 for v in s):
            continue
        pts, changed = _kept_side(pts, s), True
    if not changed:
        return V
    return np.array(pts, dtype=np.float64).reshape(-1, 2)


#: From this many vertices on, :func:`split_polygon` works on numpy arrays; below it a
#: loop over Python floats is faster.  Both give the same numbers (elementwise IEEE
#: operations in the same order), so the threshold only moves time.
SPLIT_ARRAY_VERTICES = 64


def split_polygon(V: np.ndarray, a: Any, beta: Any, arith: Arithmetic) -> tuple[np.ndarray, np.ndarray]:
    """Both sides of the convex polygon *V* cut by the line ``a . x = beta``, in one pass.

    Returns ``(clip_polygon(V, a, beta), clip_polygon(V, -a, -beta))``, the same arrays
    as those two calls: negating a slack is exact in floating point, so the two sides
    share their slacks, snapping and the new vertices on the line.  Region difference
    cuts the rest of a piece this way row after row, and the rest can have many vertices.

    >>> from navreach.geometry import FLOAT
    >>> square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    >>> left, right = split_polygon(square, np.array([1.0, 0.0]), 1.0, FLOAT)
    >>> left.tolist(), right.tolist()
    ([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [0.0, 2.0]], [[1.0, 0.0], [2.0, 0.0], [2.0, 2.0], [1.0, 2.0]])
    """
    if arith.exact or len(V) == 0:
        neg = (-a[0], -a[1]) if not hasattr(a, "tolist") else -a
        return clip_polygon(V, a, beta, arith), clip_polygon(V, neg, -beta, arith)
    a0, a1 = a.tolist() if hasattr(a, "tolist") else a
    tol = tolerances.CLIP_TOL
    if len(V) >= SPLIT_ARRAY_VERTICES:
        return _split_arrays(np.asarray(V, dtype=np.float64), a0, a1, beta, tol)
    pts = V.tolist()
    s = [beta - (a0 * x + a1 * y) for x, y in pts]
    s = [0.0 if abs(v) <= tol else float(v) for v in s]
    if all(v >= 0 for v in s):
        below = [p for p, v in zip(pts, s) if v == 0]
        return V, np.array(below, dtype=np.float64).reshape(-1, 2)
    if all(v <= 0 for v in s):
        above = [p for p, v in zip(pts, s) if v == 0]
        return np.array(above, dtype=np.float64).reshape(-1, 2), V
    inside, outside = [], []
    m = len(pts)
    for i in range(m):
        p, sp = pts[i], s[i]
        q, sq = pts[(i + 1) % m], s[(i + 1) % m]
        if sp >= 0:
            inside.append(p)
        if sp <= 0:
            outside.append(p)
        if (sp > 0 > sq) or (sp < 0 < sq):
            t = sp / (sp - sq)
            new = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]
            inside.append(new)
            outside.append(new)
    return np.array(inside, dtype=np.float64).reshape(-1, 2), np.array(outside, dtype=np.float64).reshape(-1, 2)


def _split_arrays(V: np.ndarray, a0: float, a1: float, beta: Any, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`split_polygon` in float mode on arrays (the same operations elementwise)."""
    s = beta - (a0 * V[:, 0] + a1 * V[:, 1])
    s[np.abs(s) <= tol] = 0.0
    ge, le = s >= 0, s <= 0
    if ge.all():
        return V, V[~(s > 0)]
    if le.all():
        return V[~(s < 0)], V
    s_next = np.concatenate((s[1:], s[:1]))
    # Slacks are snapped away from zero by CLIP_TOL, so their product has no underflow:
    # a negative product is a strict change of sign, as the loop tests it.
    cross = np.flatnonzero(s * s_next < 0)
    p, q = V[cross], V[(cross + 1) % len(V)]
    t = (s[cross] / (s[cross] - s_next[cross]))[:, None]
    new = p + t * (q - p)
    return _with_inserted(V, ge, cross, new), _with_inserted(V, le, cross, new)


def _with_inserted(V: np.ndarray, keep: np.ndarray, cross: np.ndarray, new: np.ndarray) -> np.ndarray:
    """The vertices ``V[keep]`` with ``new[j]`` placed after vertex ``cross[j]``, in order."""
    at = np.cumsum(keep)[cross] + np.arange(len(cross))
    out = np.empty((int(keep.sum()) + len(cross), 2))
    placed = np.zeros(len(out), dtype=bool)
    placed[at] = True
    out[placed] = new
    out[~placed] = V[keep]
    return out


def polygon_meets(V: np.ndarray, A: np.ndarray, b: np.ndarray) -> bool:
    """Whether the convex polygon *V* meets ``{x : A x <= b}`` (float, clipped row by row).

    >>> square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> polygon_meets(square, np.array([[1.0, 0.0]]), np.array([-0.5]))
    False
    """
    from .arithmetic import FLOAT

    P = np.asarray(V, dtype=np.float64)
    for a, beta in zip(np.asarray(A, dtype=np.float64), np.asarray(b, dtype=np.float64)):
        P = clip_polygon(P, a, float(beta), FLOAT, snap=0.0)
        if len(P) == 0:
            return False
    return True


def unit_rows(A: Any, b: Any, scale: np.ndarray | None = None, widen: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The rows of ``A x <= b`` as float rows ``a' . z <= b'`` with unit-norm ``a'``.

    With *scale* the rows are for ``z = x / scale`` (component-wise: ``a' ~ a * scale``);
    *widen* raises every ``b'``, a distance.  A zero row keeps its value (norm taken as 1).
    """
    H = np.asarray(A).astype(np.float64)
    if scale is not None:
        H = H * np.asarray(scale, dtype=np.float64)[None, :]
    h = np.asarray(b).astype(np.float64)
    norms = np.linalg.norm(H, axis=1)
    norms[norms == 0] = 1.0
    return H / norms[:, None], h / norms + widen


def segment_distances(Z: np.ndarray, P0: np.ndarray, P1: np.ndarray) -> np.ndarray:
    """``dist(Z[i], segment P0[j] P1[j])`` as a ``(len(Z), len(P0))`` array.

    >>> segment_distances(np.array([[0.0, 1.0]]), np.array([[-1.0, 0.0]]), np.array([[1.0, 0.0]])).tolist()
    [[1.0]]
    """
    E = P1 - P0
    ee = np.einsum("ij,ij->i", E, E)
    R = Z[:, None, :] - P0[None, :, :]
    # A segment of length 0 (a point) has its start as nearest point.
    safe = np.where(ee > 0, ee, 1.0)
    t = np.clip(np.einsum("pij,ij->pi", R, E) / safe[None, :], 0.0, 1.0)
    D = R - t[:, :, None] * E[None, :, :]
    return np.sqrt(np.einsum("pij,pij->pi", D, D))


def segment_segment_distances(a: np.ndarray, b: np.ndarray, P0: np.ndarray, P1: np.ndarray) -> np.ndarray:
    """``dist(segment a b, segment P0[j] P1[j])`` for every j (0 where they cross)."""
    ends = segment_distances(np.vstack([P0, P1]), a[None, :], b[None, :])[:, 0]
    d = np.minimum(segment_distances(np.array([a, b]), P0, P1).min(axis=0), np.minimum(ends[: len(P0)], ends[len(P0) :]))
    s1, s2 = _cross(a, b, P0.T), _cross(a, b, P1.T)
    s3, s4 = _cross(P0.T, P1.T, a), _cross(P0.T, P1.T, b)
    crossing = (s1 * s2 <= 0) & (s3 * s4 <= 0)
    return np.where(crossing, 0.0, d)


def exposed_edges(polygons: list[np.ndarray], tol: float) -> np.ndarray:
    """The boundary of a union of interior-disjoint convex polygons, as segments ``(N, 2, 2)``.

    Each polygon's edges (vertices counter-clockwise, so the set is on the left) minus the
    parts that coincide with an oppositely oriented edge of another polygon: such a part
    has the set on both sides.  Two edges coincide where the other's ends lie within *tol*
    of the line; leftover bits shorter than *tol* are dropped, and so are edges shorter
    than it.

    >>> left = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> len(exposed_edges([left, left + [1.0, 0.0]], 1e-9))
    6
    """
    edges = []  # (start, end, owner)
    for owner, V in enumerate(polygons):
        if len(V) < 3:
            continue
        for i in range(len(V)):
            a, b = V[i], V[(i + 1) % len(V)]
            if np.linalg.norm(b - a) > tol:
                edges.append((a, b, owner))
    out = []
    for a, b, owner in edges:
        d = b - a
        length = float(np.linalg.norm(d))
        unit = d / length
        normal = np.array([-unit[1], unit[0]])
        covered = []  # parameter intervals along [a, b], in units of length
        for c, e, other in edges:
            if other == owner or np.dot(e - c, d) >= 0:
                continue
            if abs(np.dot(c - a, normal)) > tol or abs(np.dot(e - a, normal)) > tol:
                continue
            t0, t1 = sorted((float(np.dot(c - a, unit)), float(np.dot(e - a, unit))))
            lo, hi = max(t0, 0.0), min(t1, length)
            if hi > lo:
                covered.append((lo, hi))
        t = 0.0
        for lo, hi in sorted(covered):
            if lo > t + tol:
                out.append((a + t * unit, a + lo * unit))
            t = max(t, hi)
        if length > t + tol:
            out.append((a + t * unit, b))
    return np.array(out, dtype=np.float64).reshape(-1, 2, 2)


#: The most edges :func:`inscribed_disc` enumerates the vertices of its LP for (their
#: number grows as the cube of the edges); a polygon with more goes to scipy's LP.
DISC_ENUMERATION_EDGES = 48


def inscribed_disc(V: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre and radius of the largest disc inside the convex polygon *V* (counter-clockwise).

    The LP ``max r`` subject to ``n_i . c + r |n_i| <= n_i . v_i`` (one row per edge) has
    three variables, so its optimum is where three of the rows hold with equality: every
    three edges are solved at once (numpy, no LP solver) and the best feasible solution
    kept; where the optimum is not unique (a rectangle's discs slide along its length) the
    centre is the middle of the optimal centres.  A polygon of more than
    :data:`DISC_ENUMERATION_EDGES` edges is solved by scipy's HiGHS.  The vertex mean and
    radius 0 if there is no disc (a degenerate polygon).

    >>> centre, radius = inscribed_disc(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]))
    >>> round(radius, 9), np.round(centre, 9).tolist()
    (1.0, [1.0, 1.0])
    >>> centre, radius = inscribed_disc(np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]]))
    >>> round(radius, 9), np.round(centre, 9).tolist()
    (0.5, [2.0, 0.5])
    """
    V = np.asarray(V, dtype=np.float64)
    E = np.roll(V, -1, axis=0) - V
    normals = np.column_stack([E[:, 1], -E[:, 0]])  # outward for counter-clockwise vertices
    lengths = np.linalg.norm(normals, axis=1)
    keep = lengths > 0
    normals, lengths, V = normals[keep], lengths[keep], V[keep]
    if len(V) < 3:
        return (V.mean(axis=0) if len(V) else np.zeros(2)), 0.0
    # max r  s.t.  n_i . c + r |n_i| <= n_i . v_i, with unit normals: u_i . c + r <= h_i.
    U = normals / lengths[:, None]
    h = np.einsum("ij,ij->i", U, V)
    if len(U) > DISC_ENUMERATION_EDGES:
        return _inscribed_disc_lp(U, h, V)
    i, j, k = (idx.ravel() for idx in np.meshgrid(*(np.arange(len(U)),) * 3, indexing="ij"))
    pick = (i < j) & (j < k)
    i, j, k = i[pick], j[pick], k[pick]
    M = np.stack([np.column_stack([U[idx], np.ones(len(idx))]) for idx in (i, j, k)], axis=1)
    rhs = np.stack([h[i], h[j], h[k]], axis=1)
    det = np.linalg.det(M)
    ok = np.abs(det) > tolerances.DISC_TOL
    if not ok.any():
        return V.mean(axis=0), 0.0
    sol = np.linalg.solve(M[ok], rhs[ok][:, :, None])[:, :, 0]  # (c_x, c_y, r)
    scale = 1.0 + np.abs(h).max()
    feasible = np.all(sol[:, :2] @ U.T + sol[:, 2:3] <= h[None, :] + tolerances.DISC_TOL * scale, axis=1) & (sol[:, 2] >= 0)
    if not feasible.any():
        return V.mean(axis=0), 0.0
    sol = sol[feasible]
    best = sol[:, 2].max()
    top = sol[sol[:, 2] >= best - tolerances.DISC_TOL * scale]
    return top[:, :2].mean(axis=0), float(best)


def _inscribed_disc_lp(U: np.ndarray, h: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, float]:
    """:func:`inscribed_disc` by scipy's HiGHS, for polygons of many edges."""
    from scipy.optimize import linprog

    A = np.column_stack([U, np.ones(len(U))])
    res = linprog([0, 0, -1], A_ub=A, b_ub=h, bounds=[(None, None), (None, None), (0, None)], method="highs")
    if not res.success:
        return V.mean(axis=0), 0.0
    return res.x[:2], float(res.x[2])
