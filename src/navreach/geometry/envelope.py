"""The search of the robust choice for many lines at once: where the distance to a
polygon union's boundary can be largest along ``z(u) = z0 + u w``.

A batch is a set of *rows*: row r is the line ``z(u) = z0[r] + u w`` (one direction w for
all, as the controls of a linear map move every next state the same way) restricted to
``lo[r] <= u <= hi[r]``, and a boundary of segments ``P0[j] P1[j]`` (shared by all rows),
everything in the scaled coordinates of the margin.  Along a row the distance to segment
j, ``d_j(u)``, is convex, and its square is piecewise quadratic in u (three pieces: nearest
point the start, the foot of the perpendicular, the end); the margin ``min_j d_j(u)`` is
their lower envelope, whose maximum on ``[lo, hi]`` is at an end of the interval or where
two of the pieces cross (see :mod:`navreach.control`).  :func:`envelope_candidates` lists
those u for every row and :func:`envelope_margins` evaluates the signed margin there.

Every operation is elementwise over the rows (no matrix products, whose rounding can
depend on the shape of the batch), so a row gives the same numbers, bit for bit, alone
or in a batch of a million.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..tolerances import CANDIDATE_SLACK

__all__ = ["ENVELOPE_CHUNK", "Candidates", "envelope_candidates", "envelope_distances", "quadratic_roots"]

#: Rows searched together: bounds the (rows, segments, segments) masks to a few MB.
ENVELOPE_CHUNK = 1024


@dataclass(frozen=True)
class Candidates:
    """The candidate controls of a batch of rows.

    Attributes
    ----------
    row
        The row of each candidate (sorted).
    u
        The candidate control.
    near
        ``(rows, segments)``: the segments that can be nearest somewhere on each row's
        interval (every segment for a row whose interval is one point); the margin at a
        candidate is the distance to the nearest of them.
    """

    row: np.ndarray
    u: np.ndarray
    near: np.ndarray


def _dot(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    return a0 * b0 + a1 * b1


def _point_segment_distance(z0: np.ndarray, z1: np.ndarray, P0: np.ndarray, P1: np.ndarray) -> np.ndarray:
    """``dist((z0, z1), segment P0 P1)``, broadcast over the arrays (components given apart)."""
    e0, e1 = P1[..., 0] - P0[..., 0], P1[..., 1] - P0[..., 1]
    ee = _dot(e0, e1, e0, e1)
    r0, r1 = z0 - P0[..., 0], z1 - P0[..., 1]
    # A segment of length 0 (a point) has its start as nearest point.
    t = np.clip(_dot(r0, r1, e0, e1) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
    d0, d1 = r0 - t * e0, r1 - t * e1
    return np.sqrt(_dot(d0, d1, d0, d1))


def _cross(o0, o1, a0, a1, b0, b1):  # type: ignore[no-untyped-def]
    """``(a - o) x (b - o)``, broadcast."""
    return (a0 - o0) * (b1 - o1) - (a1 - o1) * (b0 - o0)


def _near_segments(E0: np.ndarray, E1: np.ndarray, P0: np.ndarray, P1: np.ndarray) -> np.ndarray:
    """``(rows, segments)``: the segments that can be nearest for some u on each row.

    For every u, ``m(u) <= min_j max(d_j(lo), d_j(hi))`` (each d_j is convex); a segment
    whose distance to the whole path ``E0 E1`` exceeds that bound is never nearest.
    """
    a0, a1 = E0[:, 0:1], E0[:, 1:2]
    b0, b1 = E1[:, 0:1], E1[:, 1:2]
    d_lo = _point_segment_distance(a0, a1, P0[None], P1[None])
    d_hi = _point_segment_distance(b0, b1, P0[None], P1[None])
    bound = np.maximum(d_lo, d_hi).min(axis=1)
    # The distance of two segments: of an end of one to the other, or 0 where they cross.
    path0, path1 = E0[:, None, :], E1[:, None, :]
    p00, p01 = P0[None, :, 0], P0[None, :, 1]
    p10, p11 = P1[None, :, 0], P1[None, :, 1]
    d = np.minimum(
        np.minimum(d_lo, d_hi),
        np.minimum(_point_segment_distance(p00, p01, path0, path1), _point_segment_distance(p10, p11, path0, path1)),
    )
    s1, s2 = _cross(a0, a1, b0, b1, p00, p01), _cross(a0, a1, b0, b1, p10, p11)
    s3, s4 = _cross(p00, p01, p10, p11, a0, a1), _cross(p00, p01, p10, p11, b0, b1)
    d = np.where((s1 * s2 <= 0) & (s3 * s4 <= 0), 0.0, d)
    return d <= bound[:, None] * (1 + CANDIDATE_SLACK) + CANDIDATE_SLACK * CANDIDATE_SLACK


def _squared_distance_pieces(Z0: np.ndarray, w: np.ndarray, P0: np.ndarray, P1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``d_j(u)^2`` of every row and segment as three quadratics, with where each holds.

    Returns ``coef`` of shape ``(rows, segments, 3, 3)`` (``a u^2 + b u + c``) and
    ``ranges`` of shape ``(rows, segments, 3, 2)``: piece 0 (nearest point the start P0),
    1 (the foot of the perpendicular) and 2 (the end P1), each with its u-range.
    """
    w0, w1 = float(w[0]), float(w[1])
    e0, e1 = P1[:, 0] - P0[:, 0], P1[:, 1] - P0[:, 1]
    ee = _dot(e0, e1, e0, e1)
    length = np.sqrt(ee)
    r0, r1 = Z0[:, 0:1] - P0[None, :, 0], Z0[:, 1:2] - P0[None, :, 1]  # z(u) - P0 = R0 + w u
    ww = w0 * w0 + w1 * w1
    # t(u) = (R0 . E + (w . E) u) / ee is where the foot of the perpendicular falls.
    t0 = _dot(r0, r1, e0, e1) / ee
    t1 = (e0 * w0 + e1 * w1) / ee

    def to_point(q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
        return np.stack([np.full(q0.shape, ww), 2 * (q0 * w0 + q1 * w1), _dot(q0, q1, q0, q1)], axis=-1)

    c1 = (e0 * w1 - e1 * w0) / length
    c0 = (e0 * r1 - e1 * r0) / length
    c1 = np.broadcast_to(c1, c0.shape)
    perpendicular = np.stack([c1 * c1, 2 * c0 * c1, c0 * c0], axis=-1)
    coef = np.stack([to_point(r0, r1), perpendicular, to_point(r0 - e0, r1 - e1)], axis=2)
    inf = math.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        ua = -t0 / t1  # where t = 0
        ub = (1 - t0) / t1  # where t = 1
    up = np.broadcast_to(t1 > 0, t0.shape)
    ranges = np.stack(
        [
            np.stack([np.where(up, -inf, ua), np.where(up, ua, inf)], axis=-1),  # t <= 0
            np.stack([np.minimum(ua, ub), np.maximum(ua, ub)], axis=-1),  # 0 <= t <= 1
            np.stack([np.where(up, ub, -inf), np.where(up, inf, ub)], axis=-1),  # t >= 1
        ],
        axis=2,
    )
    # t constant in u (w orthogonal to the segment): one piece holds for every u.
    flat = np.flatnonzero(t1 == 0)
    if len(flat):
        which = np.where(t0[:, flat] < 0, 0, np.where(t0[:, flat] > 1, 2, 1))
        ranges[:, flat] = (inf, -inf)
        rows, cols = np.nonzero(np.ones(which.shape, dtype=bool))
        ranges[rows, flat[cols], which[rows, cols]] = (-inf, inf)
    return coef, ranges


def quadratic_roots(coef: np.ndarray) -> np.ndarray:
    """The real roots of ``a u^2 + b u + c`` per row, shape ``(rows, 2)``, NaN where none.

    The coefficients are scaled to a largest magnitude of 1.  A leading coefficient below
    ``CANDIDATE_SLACK`` makes the equation linear (the dropped root is far outside any
    interval of U), and a slightly negative discriminant (rounding, near a tangency)
    counts as zero: a spurious root only adds a candidate, and a missed tangency is never
    a maximum of the envelope (the two functions do not swap order there).
    """
    a, b, c = coef[:, 0], coef[:, 1], coef[:, 2]
    scale = np.maximum.reduce([np.abs(a), np.abs(b), np.abs(c), np.full(len(a), np.finfo(np.float64).tiny)])
    a, b, c = a / scale, b / scale, c / scale
    out = np.full((len(a), 2), np.nan)
    quad = np.abs(a) > CANDIDATE_SLACK
    disc = b * b - 4 * a * c
    disc = np.where((disc < 0) & (disc > -CANDIDATE_SLACK), 0.0, disc)
    real = quad & (disc >= 0)
    sq = np.sqrt(np.where(real, disc, 0.0))
    # The stable form: q = -(b + sign(b) sqrt(disc)) / 2, roots q / a and c / q.
    qq = -0.5 * (b + np.where(b >= 0, sq, -sq))
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = np.where(real, qq / np.where(quad, a, 1.0), np.nan)
        r2 = np.where(real & (qq != 0), c / np.where(qq != 0, qq, 1.0), r1)
    out[:, 0], out[:, 1] = r1, r2
    lin = ~quad & (np.abs(b) > CANDIDATE_SLACK)
    with np.errstate(divide="ignore", invalid="ignore"):
        out[lin, 0] = -c[lin] / b[lin]
    return out


#: The 9 pairs (piece of the first segment, piece of the second) of two segments' pieces.
_PIECE_PAIRS = np.array([(a, b) for a in range(3) for b in range(3)], dtype=np.intp)


def envelope_candidates(Z0: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray, P0: np.ndarray, P1: np.ndarray) -> Candidates:
    """Every u in ``[lo[r], hi[r]]`` where row r's margin can have its maximum.

    The ends of the interval, u = 0 when it lies inside (for the tie rule), the crossings
    ``d_i^2(u) = d_j^2(u)`` of the pieces of two segments that can be nearest (kept up to
    ``CANDIDATE_SLACK`` outside the ranges of both pieces) and the breakpoints of those
    segments' pieces (harmless extra candidates).  A row whose interval is one point, or a
    boundary of fewer than two segments, has only the ends and 0.
    """
    Z0 = np.asarray(Z0, dtype=np.float64).reshape(-1, 2)
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    rows_out, us_out, near_out = [], [], []
    for start in range(0, len(Z0), ENVELOPE_CHUNK):
        part = slice(start, start + ENVELOPE_CHUNK)
        row, u, near = _chunk_candidates(Z0[part], w, lo[part], hi[part], P0, P1)
        rows_out.append(row + start)
        us_out.append(u)
        near_out.append(near)
    if not rows_out:
        return Candidates(np.zeros(0, dtype=np.intp), np.zeros(0), np.zeros((0, len(P0)), dtype=bool))
    row, u = np.concatenate(rows_out), np.concatenate(us_out)
    order = np.argsort(row, kind="stable")
    return Candidates(row[order], u[order], np.concatenate(near_out))


def _chunk_candidates(
    Z0: np.ndarray, w: np.ndarray, lo: np.ndarray, hi: np.ndarray, P0: np.ndarray, P1: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    count, nseg = len(Z0), len(P0)
    index = np.arange(count)
    zero = (lo <= 0.0) & (hi >= 0.0)
    rows = [index, index, index[zero]]
    us = [lo, hi, np.zeros(int(zero.sum()))]
    near = np.ones((count, nseg), dtype=bool)
    active = np.flatnonzero((hi > lo) & (nseg >= 2))
    if len(active):
        Za, la, ha = Z0[active], lo[active], hi[active]
        w0, w1 = float(w[0]), float(w[1])
        E0 = np.stack([Za[:, 0] + la * w0, Za[:, 1] + la * w1], axis=1)
        E1 = np.stack([Za[:, 0] + ha * w0, Za[:, 1] + ha * w1], axis=1)
        mask = _near_segments(E0, E1, P0, P1)
        near[active] = mask
        coef, ranges = _squared_distance_pieces(Za, w, P0, P1)
        slack = CANDIDATE_SLACK * np.maximum(ha - la, 1.0)
        # Crossings of the pieces of two near segments s < t: d_s^2(u) = d_t^2(u).
        pair = mask[:, :, None] & mask[:, None, :] & np.triu(np.ones((nseg, nseg), dtype=bool), k=1)[None]
        r, s, t = np.nonzero(pair)
        if len(r):
            pa, pb = _PIECE_PAIRS[:, 0], _PIECE_PAIRS[:, 1]
            rr = np.repeat(r, 9)
            ss, tt = np.repeat(s, 9), np.repeat(t, 9)
            aa, bb = np.tile(pa, len(r)), np.tile(pb, len(r))
            roots = quadratic_roots(coef[rr, ss, aa] - coef[rr, tt, bb])
            ok = np.isfinite(roots)
            for seg, piece in ((ss, aa), (tt, bb)):
                rng = ranges[rr, seg, piece]
                ok &= (roots >= (rng[:, 0] - slack[rr])[:, None]) & (roots <= (rng[:, 1] + slack[rr])[:, None])
            which, _ = np.nonzero(ok)
            rows.append(active[rr[which]])
            us.append(roots[ok])
        # The breakpoints of each near segment's pieces.
        br, bs = np.nonzero(mask)
        ends = ranges[br, bs].reshape(len(br), 6)
        finite = np.isfinite(ends)
        which, _ = np.nonzero(finite)
        rows.append(active[br[which]])
        us.append(ends[finite])
    row, u = np.concatenate(rows), np.concatenate(us)
    keep = (u >= lo[row]) & (u <= hi[row])
    return row[keep], u[keep], near


def envelope_distances(Z: np.ndarray, near: np.ndarray, P0: np.ndarray, P1: np.ndarray) -> np.ndarray:
    """The distance of each point ``Z[i]`` to the nearest of its segments ``near[i]``.

    For a candidate of :func:`envelope_candidates` (with ``near`` of its row) this is the
    distance to the whole boundary: the segments left out are never the nearest on the
    row's interval.
    """
    d = np.full(len(Z), math.inf)
    if len(Z) and len(P0):
        i, j = np.nonzero(near)
        dist = _point_segment_distance(Z[i, 0], Z[i, 1], P0[j], P1[j])
        # Every point has a segment (i is sorted): the least per point.
        first = np.flatnonzero(np.r_[True, i[1:] != i[:-1]])
        d[i[first]] = np.minimum.reduceat(dist, first)
    return d
