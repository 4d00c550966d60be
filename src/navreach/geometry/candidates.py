"""The cheap tests that pick which pairs of pieces merging tries, one piece against many.

Merging (:func:`~navreach.geometry.union.merge_pieces`) tries a pair of pieces with a
vertex or hull computation of its own, so it first rules pairs out in floats, for one
piece against all the others at once: bounding boxes that do not meet, no shared facet
hyperplane (for interior-disjoint pieces), above the plane :func:`facet_not_convex` (the
facets on a hyperplane between the two differ), and :func:`clearly_not_convex`.  Each
test only ever rules out pairs that merging would refuse, so none changes a result.  A
:class:`PieceTable` holds the float data of the pieces, padded to common sizes, so that
each test is a few array operations.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .. import tolerances
from .polytope import BOX_SLACK, Polytope

__all__ = ["PieceTable", "clearly_not_convex", "facet_not_convex"]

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
        out = np.zeros(len(J), dtype=bool)
        done = 0
        for chunk in self._chunks(J, r * self.FA.shape[1]):
            out[done : done + len(chunk)] = self._opposite_rows(self.FA[i, :r][None], self.Fb[i, :r][None], chunk)
            done += len(chunk)
        return out

    def _opposite_rows(self, FA: np.ndarray, Fb: np.ndarray, J: np.ndarray) -> np.ndarray:
        """For each slot of *J*: has it a row within ``CONTAINS_TOL`` of minus a row of ``FA[p]``?

        *FA* and *Fb* (the rows of the first pieces, one block per slot of *J* or one for
        all) are compared by their right-hand sides first, which leaves few pairs of rows
        for the normals.
        """
        tol = tolerances.CONTAINS_TOL
        rj = int(self.rows[J].max()) if len(J) else 0
        db = np.abs(Fb[:, :, None] + self.Fb[J, :rj][:, None, :])  # (p, r, rj)
        p, k, l = np.nonzero(db <= tol)
        pk = p if len(FA) == len(J) else np.zeros_like(p)
        close = np.abs(FA[pk, k] + self.FA[J[p], l]).max(axis=1) <= tol
        out = np.zeros(len(J), dtype=bool)
        out[p[close]] = True
        return out

    def not_convex(self, i: int, J: np.ndarray) -> np.ndarray:
        """For each slot of *J*: is its union with slot *i* certainly not convex?

        :func:`clearly_not_convex` for every pair ``(i, j)`` at once (see there).
        """
        return self._by_size(np.full(len(J), i), J, self._not_convex_pairs)

    def facets_differ(self, i: int, J: np.ndarray) -> np.ndarray:
        """For each slot of *J*: is its union with slot *i* certainly not convex, by a facet?

        :func:`facet_not_convex` for every pair ``(i, j)`` at once (see there): the test
        that refuses two pieces on either side of a hyperplane whose facets there differ.
        """
        return self._by_size(np.full(len(J), i), J, self._facets_differ_pairs)

    def _by_size(self, I: np.ndarray, J: np.ndarray, test) -> np.ndarray:
        """*test* of the pairs ``(I[p], J[p])``, in the chunks of :meth:`_where` keyed by
        the larger piece's vertices: a piece with many vertices or rows pads only the
        pairs of its own size (the padded arrays of the table would pad every pair)."""
        corners = np.maximum(self.corners[I], self.corners[J])
        size = corners * corners * np.maximum(np.maximum(self.rows[I], self.rows[J]), self.dim)
        return self._where(I, J, corners, size, test)

    def pair_candidates(self, disjoint: bool) -> list[np.ndarray]:
        """For every slot i, the slots j > i that pass all three tests with it, ascending.

        The tests of :meth:`meeting`, :meth:`share_facet` (with *disjoint*),
        :meth:`facets_differ` (above the plane) and :meth:`not_convex` for every pair of
        slots at once, in a few array operations per
        chunk of pairs rather than a few per slot: the first look of merging at each piece
        (against pieces that have not changed) takes its candidates from here.  Each test
        rules out only pairs that merging refuses, as there.
        """
        count = len(self.rows)
        size = np.abs(self.lower) + np.abs(self.upper)
        I_parts, J_parts = [], []
        step = max(1, CHUNK_FLOATS // max(1, count * self.dim))
        for start in range(0, count, step):
            rows = np.arange(start, min(start + step, count))
            slack = BOX_SLACK * (1.0 + size[None, :, :] + size[rows, None, :])
            meets = np.all(
                (self.lower[None, :, :] <= self.upper[rows, None, :] + slack)
                & (self.lower[rows, None, :] <= self.upper[None, :, :] + slack),
                axis=2,
            )
            meets &= np.arange(count)[None, :] > rows[:, None]
            i, j = np.nonzero(meets)
            I_parts.append(rows[i])
            J_parts.append(j)
        I, J = np.concatenate(I_parts), np.concatenate(J_parts)
        if disjoint and len(I):
            cost = np.maximum(self.rows[I], self.rows[J])
            I, J = self._pairs_where(I, J, cost, cost * cost * self.dim, self._share_facet_pairs)
        if self.dim > 2 and len(I):
            cost = np.maximum(self.corners[I], self.corners[J])
            size = cost * np.maximum(self.rows[I], self.rows[J]) * self.dim
            I, J = self._pairs_where(I, J, cost, size, self._facets_differ_pairs, keep=False)
        if len(I):
            cost = np.maximum(self.corners[I], self.corners[J])
            size = cost * cost * np.maximum(np.maximum(self.rows[I], self.rows[J]), self.dim)
            I, J = self._pairs_where(I, J, cost, size, self._not_convex_pairs, keep=False)
        order = np.lexsort((J, I))
        I, J = I[order], J[order]
        split = np.searchsorted(I, np.arange(count + 1))
        return [J[split[i] : split[i + 1]] for i in range(count)]

    def _pairs_where(self, I: np.ndarray, J: np.ndarray, key: np.ndarray, size: np.ndarray, test, keep: bool = True):
        """The pairs ``(I[p], J[p])`` where *test* is *keep*.

        The pairs are taken in chunks of similar *key* (the padded size they need; *size*
        is the floats one pair costs), so that a piece with many vertices or rows does not
        pad every other pair to its size.
        """
        mask = self._where(I, J, key, size, test)
        if not keep:
            mask = ~mask
        return I[mask], J[mask]

    @staticmethod
    def _where(I: np.ndarray, J: np.ndarray, key: np.ndarray, size: np.ndarray, test) -> np.ndarray:
        """*test* of the pairs ``(I[p], J[p])``, in chunks of similar *key*, in their order."""
        order = np.argsort(key, kind="stable")
        I, J, size = I[order], J[order], size[order]
        mask = np.zeros(len(I), dtype=bool)
        start = 0
        while start < len(I):
            step = max(1, CHUNK_FLOATS // max(1, int(size[min(start + 255, len(I) - 1)])))
            stop = min(start + min(step, 256), len(I))
            mask[start:stop] = test(I[start:stop], J[start:stop])
            start = stop
        out = np.empty_like(mask)
        out[order] = mask
        return out

    def _share_facet_pairs(self, I: np.ndarray, J: np.ndarray) -> np.ndarray:
        """:meth:`share_facet` for the pairs ``(I[p], J[p])`` (padded rows never match)."""
        ri = int(self.rows[I].max())
        return self._opposite_rows(self.FA[I, :ri], self.Fb[I, :ri], J)

    def _not_convex_pairs(self, I: np.ndarray, J: np.ndarray) -> np.ndarray:
        """:meth:`not_convex` for the pairs ``(I[p], J[p])``.

        The same bound on padded arrays: padded rows (``0 x <= inf``) have slack -inf and
        never give the largest violation, padded vertices repeat a piece's first vertex.
        """
        n = self.dim
        ri, rj = int(self.rows[I].max()), int(self.rows[J].max())
        mi, mj = int(self.corners[I].max()), int(self.corners[J].max())
        VI, AI, bI = self.V[I, :mi], self.A[I, :ri], self.b[I, :ri]
        VJ, AJ, bJ = self.V[J, :mj], self.A[J, :rj], self.b[J, :rj]
        own_i = np.swapaxes(self.own[I, :ri, :mi], 1, 2)  # (p, mi, ri): i's vertices in i's rows
        at_j = np.einsum("pvn,prn->pvr", VJ, AI) - bI[:, None, :]  # (p, mj, ri): j's vertices in i's rows
        out_i = (own_i[:, :, None, :] + at_j[:, None, :, :]).max(axis=3)  # (p, mi, mj), doubled
        on_i = np.einsum("prn,pvn->prv", AJ, VI) - bJ[:, :, None]  # (p, rj, mi): i's vertices in j's rows
        out_j = (on_i[:, :, :, None] + self.own[J, :rj, :mj][:, :, None, :]).max(axis=1)  # (p, mi, mj), doubled
        outside = np.maximum(np.minimum(out_i, out_j) / 2.0, 0.0)
        mid = (VI[:, :, None, :] + VJ[:, None, :, :]) / 2.0  # (p, mi, mj, n)
        rho_i = np.maximum(self.radius[I], 0.0)[:, None, None]
        rho_j = np.maximum(self.radius[J], 0.0)[:, None, None]
        to_i = np.linalg.norm(mid - self.center[I][:, None, None, :], axis=3)
        to_j = np.linalg.norm(mid - self.center[J][:, None, None, :], axis=3)
        with np.errstate(divide="ignore", invalid="ignore"):
            witness = np.maximum(outside * rho_i / (rho_i + to_i), outside * rho_j / (rho_j + to_j)).max(axis=(1, 2))
        needed = n**1.5 * self.rows[I] * self.rows[J] * tolerances.INTERIOR_TOL
        return np.asarray(witness - tolerances.CONTAINS_TOL > needed, dtype=bool)


    def _facets_differ_pairs(self, I: np.ndarray, J: np.ndarray) -> np.ndarray:
        """:meth:`facets_differ` for the pairs ``(I[p], J[p])``, both ways round.

        Padded rows (``0 x <= inf``) are tight at no vertex and violated by none, padded
        vertices repeat a piece's first vertex.
        """
        ri, rj = int(self.rows[I].max()), int(self.rows[J].max())
        mi, mj = int(self.corners[I].max()), int(self.corners[J].max())
        first = (self.V[I, :mi], self.own[I, :ri, :mi], self.A[I, :ri], self.b[I, :ri])
        second = (self.V[J, :mj], self.own[J, :rj, :mj], self.A[J, :rj], self.b[J, :rj])
        witness = np.maximum(
            _vertex_beyond(*first, self.center[J], self.radius[J], *second[2:]),
            _vertex_beyond(*second, self.center[I], self.radius[I], *first[2:]),
        )
        needed = self.dim**1.5 * self.rows[I] * self.rows[J] * tolerances.INTERIOR_TOL
        return np.asarray(witness - 2 * tolerances.CONTAINS_TOL > needed, dtype=bool)


def _vertex_beyond(V, own, A, b, center, radius, other_A, other_b) -> np.ndarray:
    """The radius of :func:`facet_not_convex`'s ball from the vertices of one piece and the
    inner ball of another, before the tolerances come off, per pair (arrays stacked by pair
    or, with a leading axis of 1, one piece for all).

    *V*, *own*, *A*, *b*: the first pieces' vertices, their slacks in their own rows and
    those rows; *center*, *radius*: the second pieces' balls; *other_A*, *other_b*: their rows.
    """
    tol = tolerances.CONTAINS_TOL
    # How far the ball lies beyond each row of the first piece (the smaller of that and
    # its radius), kept for the rows each vertex is tight at: the best per vertex.
    depth = np.minimum((A @ center[:, :, None])[:, :, 0] - b, radius[:, None])  # (p, r)
    rho = np.where(own >= -tol, depth[:, :, None], -np.inf).max(axis=1)  # (p, m)
    # How far each vertex lies outside the second piece: its largest violation of a row.
    outside = (other_A @ np.swapaxes(V, 1, 2) - other_b[:, :, None]).max(axis=1)  # (p, m)
    far = np.linalg.norm(V - center[:, None, :], axis=2)  # (p, m)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where((rho > 0) & (outside > 0), rho * outside / (rho + far), 0.0).max(axis=1)


def facet_not_convex(P: Polytope, Q: Polytope) -> bool:
    """Whether ``P u Q`` is certainly not convex, even up to slivers, by a vertex of a facet.

    A test in floats, like :func:`clearly_not_convex`, for pieces that meet at a
    hyperplane.  If ``P u Q`` is convex, each piece is that union cut by any hyperplane
    that carries a facet of one and leaves the other beyond it, so the facets of the two
    there coincide; this test refuses a pair where they clearly do not.  Let v be a vertex
    of P on the hyperplane of a row of P that leaves the inner ball ``B(c, rho)`` of Q
    (:attr:`Polytope.inner_ball`) beyond it by at least ``d`` (take ``rho' = min(rho,
    d)``), and let ``s`` be v's largest violation of a row of Q, which bounds its distance
    to Q from below.  The hull of ``P u Q`` holds the cone from v to that ball, and so
    the ball of radius ``t rho'`` about ``m = v + t (c - v)``; for ``t = s / (rho' + |c -
    v|)`` that ball lies beyond the row of P (outside P) and at least its radius away
    from Q, so the ball of radius ``r' = s rho' / (rho' + |c - v|)`` lies in the hull
    outside both.  From there the argument of :func:`clearly_not_convex` applies: ``r'``,
    lowered by ``CONTAINS_TOL`` for rounding and by another ``CONTAINS_TOL`` (v may lie
    that far inside its row), refuses the pair once it exceeds ``n^1.5 |P| |Q|
    INTERIOR_TOL``.  Both ways round: vertices of P against the ball of Q, and back.

    Where :func:`clearly_not_convex` looks at the midpoints of two vertices, this one
    looks at the vertices of the shared facet itself, which the midpoints can miss: two
    pieces side by side whose facets on their common hyperplane differ.  It costs one
    slack per vertex and row rather than one per pair of vertices and row.
    """
    if len(P.vertices) == 0 or len(Q.vertices) == 0:
        return False
    return bool(PieceTable([P, Q]).facets_differ(0, np.array([1]))[0])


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
