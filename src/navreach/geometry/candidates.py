"""The cheap tests that pick which pairs of pieces merging tries, one piece against many.

Merging (:func:`~navreach.geometry.union.merge_pieces`) tries a pair of pieces with a
vertex or hull computation of its own, so it first rules pairs out in floats, for one
piece against all the others at once: bounding boxes that do not meet, no shared facet
hyperplane (for interior-disjoint pieces) and :func:`clearly_not_convex`.  Each test only
ever rules out pairs that merging would refuse, so none changes a result.  A
:class:`PieceTable` holds the float data of the pieces, padded to common sizes, so that
each test is a few array operations.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .. import tolerances
from .polytope import BOX_SLACK, Polytope

__all__ = ["PieceTable", "clearly_not_convex"]

#: The most floats one vectorized test builds at once; the candidates are taken in chunks
#: below it, so that pieces with many vertices (in four or five dimensions) fit in memory.
CHUNK_FLOATS = 1 << 22


class PieceTable:
    """Float data of a list of pieces, by slot: boxes, vertices, rows and inner balls.

    Vertices are padded with copies of a piece's first vertex, rows with ``0 x <= inf``,
    neither of which changes a test.  A slot is overwritten with :meth:`put` when its
    piece changes.

    Parameters
    ----------
    pieces
        Polytopes of one dimension and mode, each with interior.
    """

    def __init__(self, pieces: Sequence[Polytope]) -> None:
        count, n = len(pieces), pieces[0].dim
        self.dim = n
        self.exact = pieces[0].arith.exact
        self.lower = np.zeros((count, n))
        self.upper = np.zeros((count, n))
        self.rows = np.zeros(count, dtype=int)
        self.corners = np.zeros(count, dtype=int)
        self.center = np.zeros((count, n))
        self.radius = np.zeros(count)
        self.V = np.zeros((count, max(len(p.vertices) for p in pieces), n))
        R = max(len(p.b) for p in pieces)
        self.A = np.zeros((count, R, n))
        self.b = np.full((count, R), np.inf)
        # The rows the shared-facet test compares: a float piece's own (unit) rows, as
        # the pairwise test does, and the unit float rows of an exact one.
        self.FA = np.zeros((count, R, n))
        self.Fb = np.full((count, R), np.inf)
        # Per slot: the slacks of its vertices in its rows (-inf in padded rows).
        self.own = np.full((count, R, self.V.shape[1]), -np.inf)
        for i, p in enumerate(pieces):
            self.put(i, p)

    def put(self, i: int, p: Polytope) -> None:
        """Make slot *i* describe *p* (the arrays grow when it has more vertices or rows)."""
        V = p.vertices.astype(np.float64)
        A, b = p.float_rows
        if len(V) > self.V.shape[1]:
            extra = len(V) - self.V.shape[1]
            self.V = np.concatenate([self.V, np.repeat(self.V[:, :1], extra, axis=1)], axis=1)
            # A padded vertex is a copy of the first: its slacks too.
            self.own = np.concatenate([self.own, np.repeat(self.own[:, :, :1], extra, axis=2)], axis=2)
        if len(b) > self.A.shape[1]:
            extra = len(b) - self.A.shape[1]
            self.A, self.FA = (np.concatenate([X, np.zeros((len(X), extra, self.dim))], axis=1) for X in (self.A, self.FA))
            self.b, self.Fb = (np.concatenate([X, np.full((len(X), extra), np.inf)], axis=1) for X in (self.b, self.Fb))
            self.own = np.concatenate([self.own, np.full((len(self.own), extra, self.own.shape[2]), -np.inf)], axis=1)
        self.V[i] = V[0]
        self.V[i, : len(V)] = V
        self.A[i], self.b[i], self.FA[i], self.Fb[i] = 0.0, np.inf, 0.0, np.inf
        self.A[i, : len(b)], self.b[i, : len(b)] = A, b
        if self.exact:
            self.FA[i, : len(b)], self.Fb[i, : len(b)] = A, b
        else:
            self.FA[i, : len(b)], self.Fb[i, : len(b)] = p.A, p.b
        self.rows[i], self.corners[i] = len(b), len(V)
        self.lower[i], self.upper[i] = p.box
        self.center[i], self.radius[i] = p.inner_ball
        self.own[i] = -np.inf
        self.own[i, : len(b)] = A @ self.V[i].T - b[:, None]

    def meeting(self, i: int, among: np.ndarray) -> np.ndarray:
        """The slots of *among* (a mask) other than *i* whose boxes meet the box of slot *i*.

        The same rule as :func:`~navreach.geometry.polytope.boxes_overlap`, for all at once.
        """
        size = np.abs(self.lower) + np.abs(self.upper)
        slack = BOX_SLACK * (1.0 + size + size[i])
        meets = np.all((self.lower <= self.upper[i] + slack) & (self.lower[i] <= self.upper + slack), axis=1)
        meets &= among
        meets[i] = False
        return np.flatnonzero(meets)

    def _chunks(self, J: np.ndarray, per_candidate: int):
        step = max(1, CHUNK_FLOATS // max(1, per_candidate))
        for start in range(0, len(J), step):
            yield J[start : start + step]

    def containers(self, j: int, among: np.ndarray) -> np.ndarray:
        """The slots of *among* (a mask) other than *j* that may contain slot *j*.

        Float pieces: exactly :meth:`Polytope.contains` (every vertex within
        ``CONTAINS_TOL`` of every row).  Exact pieces: a float pre-test that every exact
        container passes; the caller confirms with the rationals.
        """
        I = np.flatnonzero(among)
        I = I[I != j]
        Vj = self.V[j, : self.corners[j]]
        inside = np.zeros(len(I), dtype=bool)
        done = 0
        for chunk in self._chunks(I, self.FA.shape[1] * len(Vj)):
            slack = self.Fb[chunk][:, :, None] - self.FA[chunk] @ Vj.T  # (c, R, m)
            inside[done : done + len(chunk)] = np.all(slack >= -tolerances.CONTAINS_TOL, axis=(1, 2))
            done += len(chunk)
        return I[inside]

    def share_facet(self, i: int, J: np.ndarray) -> np.ndarray:
        """For each slot of *J*: may it share a facet hyperplane with slot *i*, facing the other way?

        Float pieces: exactly the pairwise test (rows within ``CONTAINS_TOL``).  Exact
        pieces: a float pre-test that every exactly equal pair of rows passes (their unit
        float rows differ by rounding only); the caller confirms with the rationals.
        """
        r = self.rows[i]
        FA, Fb = self.FA[i, :r], self.Fb[i, :r]
        tol = tolerances.CONTAINS_TOL
        out = np.zeros(len(J), dtype=bool)
        done = 0
        for chunk in self._chunks(J, r * self.FA.shape[1] * self.dim):
            dA = np.abs(FA[None, :, None, :] + self.FA[chunk][:, None, :, :]).max(axis=3)
            db = np.abs(Fb[None, :, None] + self.Fb[chunk][:, None, :])
            out[done : done + len(chunk)] = ((dA <= tol) & (db <= tol)).any(axis=(1, 2))
            done += len(chunk)
        return out

    def not_convex(self, i: int, J: np.ndarray) -> np.ndarray:
        """For each slot of *J*: is its union with slot *i* certainly not convex?

        :func:`clearly_not_convex` for every pair ``(i, j)`` at once (see there).
        """
        n, r_i, m = self.dim, self.rows[i], self.corners[i]
        Vi, Ai, bi = self.V[i, :m], self.A[i, :r_i], self.b[i, :r_i]
        own_i = self.own[i, :r_i, :m].T  # (m, r_i): the slack of i's vertices in its rows, <= 0
        ci, rho_i = self.center[i], max(self.radius[i], 0.0)
        M, R = self.V.shape[1], self.A.shape[1]
        out = np.zeros(len(J), dtype=bool)
        done = 0
        for chunk in self._chunks(J, m * M * max(R, r_i, n)):
            VJ, AJ, bJ = self.V[chunk], self.A[chunk], self.b[chunk]
            # A row's value at a midpoint (v + w) / 2 is the mean of its values at v and w.
            at_j = VJ @ Ai.T - bi  # (c, M, r_i)
            out_i = (own_i[None, :, None, :] + at_j[:, None, :, :]).max(axis=3)  # (c, m, M), doubled
            on_i = np.einsum("crn,vn->crv", AJ, Vi) - bJ[:, :, None]  # (c, R, m)
            out_j = (on_i[:, :, :, None] + self.own[chunk][:, :, None, :]).max(axis=1)  # (c, m, M), doubled
            outside = np.maximum(np.minimum(out_i, out_j) / 2.0, 0.0)
            mid = (Vi[None, :, None, :] + VJ[:, None, :, :]) / 2.0  # (c, m, M, n)
            cj, rho_j = self.center[chunk], np.maximum(self.radius[chunk], 0.0)[:, None, None]
            to_i = np.linalg.norm(mid - ci, axis=3)
            to_j = np.linalg.norm(mid - cj[:, None, None, :], axis=3)
            witness = np.maximum(outside * rho_i / (rho_i + to_i), outside * rho_j / (rho_j + to_j)).max(axis=(1, 2))
            needed = n**1.5 * r_i * self.rows[chunk] * tolerances.INTERIOR_TOL
            out[done : done + len(chunk)] = witness - tolerances.CONTAINS_TOL > needed
            done += len(chunk)
        return out


def clearly_not_convex(P: Polytope, Q: Polytope) -> bool:
    """Whether ``P u Q`` is certainly not convex, even up to slivers: a test in floats.

    True only when :func:`~navreach.geometry.union.try_merge` is bound to refuse the pair,
    so it only ever skips work.  The midpoint ``m`` of a vertex of P and a vertex of Q
    lies in the hull of ``P u Q``, which the envelope contains; its largest violation
    ``r`` of a row of P, and of Q, bounds its distance to each from below.  With a ball
    ``B(c, rho)`` inside P (or Q, see :attr:`Polytope.inner_ball`) the hull also holds the
    cone from m to that ball, and so a ball of radius ``r' = r rho / (rho + |c - m|)``
    outside both.  The envelope minus P minus Q is cut by the rows of P and of Q into at
    most ``|P| |Q|`` convex cells; the largest part of that ball in one cell has an
    inradius of at least ``r' / (n |P| |Q|)`` (a convex body's inradius is at least its
    volume over its surface), so a cube of half-width ``r' / (n^1.5 |P| |Q|)``, which the
    sliver rule keeps once it exceeds ``INTERIOR_TOL``.  ``r'`` is first lowered by
    ``CONTAINS_TOL``, far more than the rounding of these float sums, and more than the
    float envelope, whose rows may be violated by that much, can lose.  The 2-D hull
    test of interior-disjoint pieces refuses a pair for a far smaller ball.
    """
    if len(P.vertices) == 0 or len(Q.vertices) == 0:
        return False
    return bool(PieceTable([P, Q]).not_convex(0, np.array([1]))[0])
