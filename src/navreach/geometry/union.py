"""Finite unions of convex polytopes, and the set operations the recursion needs.

A :class:`Union` holds interior-disjoint pieces (every operation here that returns a union
keeps them so, which makes volumes sums).  Pieces with empty interior are never kept: a
piece is dropped exactly when :meth:`Polytope.has_interior` says so.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from .. import tolerances
from ..errors import GeometryError
from .arithmetic import FLOAT, Arithmetic
from .candidates import PieceTable, clearly_not_convex, facet_not_convex
from .planar import convex_hull, polygon_area
from .polytope import BOX_SLACK, Polytope, boxes_overlap, exact_slack_signs, reduce_all

__all__ = [
    "Union",
    "keep_piece",
    "difference",
    "subtract",
    "disjoint_union",
    "merge_pieces",
    "merge_new",
    "try_merge",
    "intersect_unions",
]


class Union:
    """A finite union of interior-disjoint convex polytopes.

    Parameters
    ----------
    pieces
        The convex pieces (already interior-disjoint, each with non-empty interior).
    arith
        The arithmetic mode of the pieces.
    dim
        The dimension, needed only for an empty union.
    """

    __slots__ = ("pieces", "arith", "dim")

    def __init__(self, pieces: Iterable[Polytope], arith: Arithmetic = FLOAT, dim: int | None = None) -> None:
        self.pieces: tuple[Polytope, ...] = tuple(pieces)
        self.arith = arith
        if dim is None:
            if not self.pieces:
                raise GeometryError("an empty Union needs its dimension")
            dim = self.pieces[0].dim
        self.dim = dim

    def __len__(self) -> int:
        return len(self.pieces)

    def __iter__(self):
        return iter(self.pieces)

    def is_empty(self) -> bool:
        return not self.pieces

    def volume(self) -> float:
        """Total volume (area in 2-D); the pieces are interior-disjoint."""
        return float(sum(p.volume() for p in self.pieces))

    def contains_points(self, X: np.ndarray) -> np.ndarray:
        """Whether each point (row of *X*) lies in some piece (closed sets)."""
        X = np.asarray(X).reshape(-1, self.dim)
        inside = np.zeros(len(X), dtype=bool)
        for p in self.pieces:
            inside |= p.contains_points(X)
        return inside

    def difference(self, other: Union) -> Union:
        """``self \\ other`` (closure), merged."""
        return Union(merge_pieces(subtract(list(self.pieces), other.pieces)), self.arith, self.dim)

    def intersect(self, other: Union) -> Union:
        """``self n other``, merged."""
        return Union(merge_pieces(intersect_unions(self.pieces, other.pieces)), self.arith, self.dim)

    def issubset(self, other: Union) -> bool:
        """Whether every piece lies in *other* (up to sets without interior)."""
        return not subtract(list(self.pieces), other.pieces)

    def same_set(self, other: Union) -> bool:
        """Mutual containment (up to sets without interior)."""
        return self.issubset(other) and other.issubset(self)

    def to(self, arith: Arithmetic) -> Union:
        return Union([p.to(arith) for p in self.pieces], arith, self.dim)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Union):
            return NotImplemented
        return self.arith == other.arith and self.dim == other.dim and self.pieces == other.pieces

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Union(pieces={len(self.pieces)}, dim={self.dim}, arith={self.arith.name})"


def keep_piece(p: Polytope) -> Polytope | None:
    """*p* if it has interior, else None: the sliver rule.

    Every piece an operation produces goes through here, so a set with empty interior
    (see :meth:`Polytope.has_interior`) is never kept, in either arithmetic mode.  The
    piece is not reduced here: fragments are often cut again or merged first, and
    :func:`merge_pieces`, which every result goes through, reduces what is left.
    """
    return p if p.has_interior() else None


def difference(P: Polytope, Q: Polytope) -> list[Polytope]:
    """``P \\ Q`` for convex P and Q, as interior-disjoint pieces (region difference).

    The pieces are ``P n {a_1 x >= b_1}``, ``P n {a_1 x <= b_1, a_2 x >= b_2}``, ... over
    the facets of Q that cut P; pieces without interior are dropped.
    """
    return subtract([P], [Q])


def subtract(pieces: list[Polytope], others: Sequence[Polytope]) -> list[Polytope]:
    """The pieces of ``(u pieces) \\ (u others)``, interior-disjoint if *pieces* are.

    Each piece is tested against all of *others* at once, from the slacks of its vertices
    in every row: a Q that contains it removes it, a Q with a row that leaves all its
    vertices outside is apart from it, and the first remaining Q cuts it (region
    difference); the cut pieces go on with the Q after that one.  Only the Q whose
    bounding boxes meet the piece's take part (every other one misses the piece and all
    its cut pieces, and would be passed over), so the cost follows the neighbours of a
    piece, not the length of *others*.
    """
    others = list(others)
    if not others or not pieces:
        return list(pieces)
    lower, upper = _known_boxes(others)
    return _subtract_boxed(pieces, others, lower, upper)


def _subtract_boxed(pieces: list[Polytope], others: list[Polytope], lower: np.ndarray, upper: np.ndarray) -> list[Polytope]:
    """:func:`subtract` with the boxes of *others* given (:func:`_known_boxes`)."""
    result: list[Polytope] = []
    for P in pieces:
        if len(P.vertices) == 0:
            continue
        lo, hi = P.box
        slack = BOX_SLACK * (1.0 + np.abs(lo) + np.abs(hi) + np.abs(lower) + np.abs(upper))
        near = ~np.any((lo > upper + slack) | (lower > hi + slack), axis=1)
        result.extend(_subtract_near(P, [others[j] for j in np.flatnonzero(near).tolist()]))
    return result


def _known_boxes(polytopes: Sequence[Polytope]) -> tuple[np.ndarray, np.ndarray]:
    """The bounding boxes of those polytopes whose vertices are known; infinite for the rest
    (a box that meets every other), so that no vertex enumeration is spent on a screen."""
    n = polytopes[0].dim
    lower, upper = np.full((len(polytopes), n), -np.inf), np.full((len(polytopes), n), np.inf)
    for i, Q in enumerate(polytopes):
        box = Q.known_box
        if box is not None:
            lower[i], upper[i] = box
    return lower, upper


def _subtract_near(P: Polytope, others: list[Polytope]) -> list[Polytope]:
    """:func:`subtract` for one piece and the *others* near it."""
    if not others:
        return [P]
    arith = P.arith
    A_all = np.concatenate([Q.A for Q in others])
    b_all = np.concatenate([Q.b for Q in others])
    starts = np.cumsum([0] + [len(Q.b) for Q in others[:-1]])
    tol = arith.contains_tol
    if arith.exact:
        A_float, b_float = A_all.astype(np.float64), b_all.astype(np.float64)
    else:
        A_T = np.ascontiguousarray(A_all.T)
    result: list[Polytope] = []
    todo = [(P, 0)]
    while todo:
        P, first = todo.pop()
        V = P.vertices
        if len(V) == 0:
            continue
        # The slacks by vertex (rows of S) and row of the others (columns): reducing over
        # the few vertices of P along axis 0 is many times faster than along a short axis 1.
        if arith.exact:
            S = np.ascontiguousarray(exact_slack_signs(A_all, b_all, V, A_float, b_float).T)
        else:
            S = b_all[None, :] - V @ A_T
        row_in = np.asarray((S >= -tol).all(axis=0), dtype=bool)  # P within the row
        row_out = np.asarray((S <= tol).all(axis=0), dtype=bool)  # P outside the row
        contained = np.logical_and.reduceat(row_in, starts)
        apart = np.logical_or.reduceat(row_out, starts)
        if contained[first:].any():
            continue  # P lies in some Q: nothing of it is left
        for j in range(first, len(others)):
            if apart[j]:
                continue
            Q = others[j]
            rows = np.flatnonzero(~row_in[starts[j] : starts[j] + len(Q.b)]).tolist()
            cut, rest = _cut(P, Q, rows)
            if not rest.has_interior():
                continue  # P n Q is a sliver: Q does not cut P
            todo.extend((piece, j + 1) for piece in reversed(cut))
            break
        else:
            result.append(P)
    return result


def disjoint_union(polytopes: Iterable[Polytope]) -> list[Polytope]:
    """Interior-disjoint pieces whose union is the union of possibly overlapping *polytopes*.

    Each polytope in turn loses what the earlier ones cover.  In the plane it loses the
    pieces kept so far; above, it loses the earlier polytopes themselves, which cover the
    same set with far fewer hyperplanes to cut along: the pieces kept so far are their
    fragments, and every fragment's facets would cut it again (in 3-D, a quarter of the
    fragments and a third of the time).
    """
    polytopes = list(polytopes)
    result: list[Polytope] = []
    if not polytopes or polytopes[0].dim > 2:
        for i, Q in enumerate(polytopes):
            result.extend(subtract([Q], polytopes[:i]))
        return result
    # The boxes of the pieces kept so far grow with them (as _known_boxes finds them: a
    # piece whose vertices are not known yet has an infinite box until they are).
    n = polytopes[0].dim
    lower, upper = np.empty((len(polytopes), n)), np.empty((len(polytopes), n))
    unknown: list[int] = []
    for Q in polytopes:
        for i in [i for i in unknown if result[i].known_box is not None]:
            lower[i], upper[i] = result[i].box
            unknown.remove(i)
        count = len(result)
        pieces = _subtract_boxed([Q], result, lower[:count], upper[:count]) if result else [Q]
        while count + len(pieces) > len(lower):
            lower, upper = (np.concatenate([X, np.empty_like(X)]) for X in (lower, upper))
        for i, piece in enumerate(pieces, start=count):
            box = piece.known_box
            if box is None:
                lower[i], upper[i] = -np.inf, np.inf
                unknown.append(i)
            else:
                lower[i], upper[i] = box
        result.extend(pieces)
    return result


def intersect_unions(first: Sequence[Polytope], second: Sequence[Polytope]) -> list[Polytope]:
    """Pieces of ``(u first) n (u second)``; interior-disjoint if both inputs are."""
    out: list[Polytope] = []
    if not first or not second:
        return out
    # boxes_overlap for each P against every Q at once (the same sums, elementwise).
    lows = np.array([Q.box[0] for Q in second])
    highs = np.array([Q.box[1] for Q in second])
    for P in first:
        a, b = P.box
        with np.errstate(invalid="ignore"):  # the infinite box of an empty piece, as boxes_overlap takes it
            slack = BOX_SLACK * (1.0 + np.abs(a) + np.abs(b) + np.abs(lows) + np.abs(highs))
            meets = ~((a > highs + slack) | (lows > b + slack)).any(axis=1)
        for j in np.flatnonzero(meets).tolist():
            Q = second[j]
            if Q.contains(P):
                out.append(P)
                continue
            if P.contains(Q):
                out.append(Q)
                continue
            piece = keep_piece(P.intersect(Q))
            if piece is not None:
                out.append(piece)
    return out


def _envelope(P: Polytope, Q: Polytope) -> tuple[Polytope, list[int], list[int]] | None:
    """The envelope of P and Q (Bemporad, Fukuda and Torrisi, 2001).

    The rows of P valid for all of Q and the rows of Q valid for all of P.  It contains the
    convex hull of P u Q, and equals P u Q exactly when that union is convex.  Returns the
    envelope and the indices of the rows of P and Q it left out.
    """
    tol = P.arith.contains_tol
    # Rows of P at vertices of Q and back; exact mode needs the signs only.
    sp = P.slack_signs(Q.vertices) if P.arith.exact else P.slack(Q.vertices)
    sq = Q.slack_signs(P.vertices) if P.arith.exact else Q.slack(P.vertices)
    keep_p = np.flatnonzero(np.all(sp >= -tol, axis=1)).tolist()
    keep_q = np.flatnonzero(np.all(sq >= -tol, axis=1)).tolist()
    if len(keep_p) + len(keep_q) <= P.dim:
        return None  # cannot be bounded
    A = np.vstack([P.A[keep_p], Q.A[keep_q]])
    b = np.concatenate([P.b[keep_p], Q.b[keep_q]])
    drop_p = [i for i in range(len(P.b)) if i not in keep_p]
    drop_q = [i for i in range(len(Q.b)) if i not in keep_q]
    return Polytope(A, b, P.arith), drop_p, drop_q


def try_merge(P: Polytope, Q: Polytope, disjoint: bool = False) -> Polytope | None:
    """``P u Q`` as one polytope when that union is convex, else None.

    In general: the envelope of Bemporad, Fukuda and Torrisi minus P minus Q has no
    interior (the sliver rule).  For interior-disjoint polygons (*disjoint*): the convex
    hull of their vertices (monotone chain) exceeds their areas by less than
    ``(2 INTERIOR_TOL)^2``.  A region that small holds no square of half-side
    INTERIOR_TOL, so the hull minus the union is slivers only, and the areas are exact
    sums in exact mode.

    Before any enumeration: boxes apart refuse, :func:`clearly_not_convex` (and above
    the plane :func:`~navreach.geometry.candidates.facet_not_convex`) refuses the pairs
    whose hull holds a ball outside both that is too large for the sliver rule, and a
    piece that contains the other is the union (overlapping pieces only).
    """
    if not boxes_overlap(P, Q) or clearly_not_convex(P, Q) or (P.dim > 2 and facet_not_convex(P, Q)):
        return None
    return _merge_pair(P, Q, disjoint)


def _merge_pair(P: Polytope, Q: Polytope, disjoint: bool) -> Polytope | None:
    """:func:`try_merge` once the cheap tests have let the pair through."""
    if not disjoint:
        if P.contains(Q):
            return P.reduced()
        if Q.contains(P):
            return Q.reduced()
    if disjoint and P.dim == 2:
        return _merge_polygons(P, Q)
    env = _envelope(P, Q)
    if env is None:
        return None
    E, drop_p, drop_q = env
    try:
        if not E.is_bounded():
            return None  # an unbounded envelope exceeds the bounded union
    except GeometryError:
        return None  # cdd failed on it in both modes: no merge, as for an unbounded one
    # E \ P lies in the rows of P that E left out; check E \ P \ Q has no interior.
    for piece in difference_rows(E, P, drop_p):
        if subtract([piece], [Q]):
            return None
    return E.reduced()


def _merge_polygons(P: Polytope, Q: Polytope) -> Polytope | None:
    arith = P.arith
    if arith.exact and _hull_clearly_exceeds(P, Q):
        return None
    hull = convex_hull(np.vstack([P.vertices, Q.vertices]), arith)
    excess = polygon_area(hull, arith) - polygon_area(P.vertices, arith) - polygon_area(Q.vertices, arith)
    if abs(excess) > 4 * arith.interior_tol**2:
        return None  # the hull exceeds the union (a hull below it would be a bug: refused too)
    merged = Polytope.from_arrays(np.vstack([P.A, Q.A]), np.concatenate([P.b, Q.b]), arith, vertices=hull)
    try:
        return merged.reduced()
    except GeometryError:  # a hull edge on no facet of P or Q: not a merge
        return None


def _hull_clearly_exceeds(P: Polytope, Q: Polytope) -> bool:
    """Whether the hull of two exact polygons exceeds them by more than the merge allows.

    Decided in double precision, with a margin of ``EXACT_FILTER`` relative to the areas
    involved, far above the float hull's error (rounded vertices, and points within
    ``CLIP_TOL`` taken as one): a True is certain, a False leaves it to the rationals.
    """
    Vp, Vq = P.vertices.astype(np.float64), Q.vertices.astype(np.float64)
    hull = convex_hull(np.vstack([Vp, Vq]), FLOAT)
    areas = [float(polygon_area(V, FLOAT)) for V in (hull, Vp, Vq)]
    margin = tolerances.EXACT_FILTER * (1.0 + sum(abs(a) for a in areas))
    return areas[0] - areas[1] - areas[2] > 4 * P.arith.interior_tol**2 + margin


def difference_rows(E: Polytope, P: Polytope, rows: Sequence[int]) -> list[Polytope]:
    """``E \\ P`` when E already lies within every row of P except *rows*.

    The pieces ``E n {a_r1 x >= b_r1}``, ``E n {a_r1 x <= b_r1, a_r2 x >= b_r2}``, ...
    are interior-disjoint; pieces without interior are dropped.
    """
    return _cut(E, P, rows)[0]


def _cut(E: Polytope, P: Polytope, rows: Sequence[int]) -> tuple[list[Polytope], Polytope]:
    """The pieces of :func:`difference_rows` and what is left, ``E n {rows of P}``."""
    pieces: list[Polytope] = []
    rest = E
    for i in rows:
        rest, beyond = rest.split(P.A[i : i + 1], P.b[i : i + 1])
        piece = keep_piece(beyond)
        if piece is not None:
            pieces.append(piece)
    return pieces, rest


def _share_facet(P: Polytope, Q: Polytope) -> bool:
    """Whether some facet of P lies on a facet hyperplane of Q, facing the other way.

    Two interior-disjoint convex pieces can have a convex union only if so: the union is
    then split by one hyperplane that carries a facet of each.  Rows are canonical
    (:meth:`Polytope.reduced`), so the test compares rows directly (exactly, by hashing
    the rows, in exact mode).
    """
    tol = P.arith.contains_tol
    P, Q = P.reduced(), Q.reduced()
    if P.arith.exact:
        rows = {(*a, beta) for a, beta in zip(P.A.tolist(), P.b.tolist())}
        return any((*(-v for v in a), -beta) in rows for a, beta in zip(Q.A.tolist(), Q.b.tolist()))
    dA = np.abs(P.A[:, None, :] + Q.A[None, :, :]).max(axis=2)
    db = np.abs(P.b[:, None] + Q.b[None, :])
    return bool(np.any((dA <= tol) & (db <= tol)))


def merge_new(pieces: list[Polytope], merged: Sequence[Polytope]) -> list[Polytope]:
    """``merge_pieces(pieces)``, or *pieces* as they are when every one is a piece of *merged*.

    *merged* is an output of :func:`merge_pieces`, and *pieces* what an intersection or a
    difference left of it: when each piece is one of *merged*, kept whole (the same
    object), every pair of them was tried by that merge as it stands and refused, so a
    merge would find nothing and return them unchanged.  A merge that finds nothing
    still builds its table and screens every pair, which is most of the cost of the
    partition's difference, where most pieces of R_k lie clear of the earlier sets.
    """
    if pieces:
        kept = {id(p) for p in merged}
        if all(id(p) in kept for p in pieces):
            return list(pieces)
    return merge_pieces(pieces)


def merge_pieces(pieces: list[Polytope], disjoint: bool = True) -> list[Polytope]:
    """Greedily merge pairs of pieces whose union is convex, until no pair is left.

    The result covers the same set with at most as many pieces, and no two of its pieces
    have a convex union that :func:`try_merge` finds.  It is a heuristic: three pieces
    with a convex union but no convex pair stay three.

    Each piece is taken in turn and merged with the first candidate that merges, as long
    as one does; the union takes the earlier of the two places and is taken again at
    once.  The candidates of a piece are ruled out for all at once by the float tests of
    :class:`~navreach.geometry.candidates.PieceTable` (boxes that do not meet, with
    *disjoint* (interior-disjoint pieces) no shared facet hyperplane, above the plane
    facets that clearly differ (:func:`~navreach.geometry.candidates.facet_not_convex`),
    and :func:`clearly_not_convex`), and every pair is tried once: a piece taken for the
    first time only meets those not taken yet, which have not met it.  So the cost
    follows the pairs of neighbours, not all pairs again after every merge.
    """
    pieces = reduce_all(pieces)
    count = len(pieces)
    if count < 2:
        return pieces
    if disjoint and count <= FEW_PIECES and pieces[0].dim == 2:
        return _merge_few_polygons(pieces)
    slots: list[Polytope | None] = list(pieces)
    table = PieceTable(pieces)
    alive = np.ones(count, dtype=bool)
    taken = np.zeros(count, dtype=bool)  # met every piece alive since its last change
    exact = pieces[0].arith.exact
    if not disjoint:
        # Overlapping pieces: one that lies in another is dropped first, in one sweep.
        for j in range(count):
            Q = slots[j]
            if any(not exact or P.contains(Q) for P in (slots[i] for i in table.containers(j, alive))):
                slots[j], alive[j] = None, False
    # A piece's first look is at the pieces after it, none of which has changed yet (a
    # merge goes to the earlier place, and every place before the piece has been taken):
    # interior-disjoint pieces take those candidates from the first table, found for all
    # pairs at once (the shared facet leaves few).  Overlapping pieces merge often, and
    # most of their pairs would be tested for pieces that are gone by their turn.
    first = table.pair_candidates(disjoint) if disjoint else None
    for start in np.flatnonzero(alive).tolist():
        if not alive[start]:
            continue  # merged into an earlier piece meanwhile
        i, grown = start, False
        while True:
            if first is not None and not grown:
                J = first[i][alive[first[i]]]
            else:
                J = table.meeting(i, alive if grown else alive & ~taken)
                if disjoint:
                    J = J[table.share_facet(i, J)]
                if table.dim > 2:
                    J = J[~table.facets_differ(i, J)]
                J = J[~table.not_convex(i, J)]
            # The pieces after this one first, then those before, each in their order.
            P, merged = slots[i], None
            assert P is not None
            for j in np.concatenate([J[J > i], J[J < i]]).tolist():
                Q = slots[j]
                assert Q is not None
                if disjoint and exact and not _share_facet(P, Q):
                    continue
                merged = _merge_pair(P, Q, disjoint)
                if merged is not None:
                    break
            if merged is None:
                taken[i] = True
                break
            i, gone = min(i, j), max(i, j)
            slots[i], slots[gone] = merged, None
            alive[gone] = False
            table.put(i, merged)
            grown = True
    return [p for p in slots if p is not None]


#: Up to this many interior-disjoint polygons, :func:`merge_pieces` screens its pairs one by
#: one (:func:`_merge_few_polygons`) rather than through a
#: :class:`~navreach.geometry.candidates.PieceTable`, whose arrays cost more to build than
#: the few pairs cost to screen.  Most merges of the planar recursion are of two to a
#: dozen pieces.
FEW_PIECES = 12


def _facing_rows(P: Polytope, Q: Polytope) -> bool:
    """Whether a row of P and a row of Q may be one hyperplane facing both ways.

    :meth:`PieceTable.share_facet <navreach.geometry.candidates.PieceTable.share_facet>`
    for one pair, on the same rows (a float piece's own unit rows, the unit float rows of
    an exact one) with the same tolerance: exactly the pairwise test for float pieces, a
    pre-test for exact ones.
    """
    FA, Fb = (P.A, P.b) if not P.arith.exact else P.float_rows
    GA, Gb = (Q.A, Q.b) if not Q.arith.exact else Q.float_rows
    tol = tolerances.CONTAINS_TOL
    dA = np.abs(FA[:, None, :] + GA[None, :, :]).max(axis=2)
    db = np.abs(Fb[:, None] + Gb[None, :])
    return bool(((dA <= tol) & (db <= tol)).any())


def _merge_few_polygons(pieces: list[Polytope]) -> list[Polytope]:
    """:func:`merge_pieces` for a few reduced interior-disjoint polygons, pair by pair.

    The same greedy order as there, merge for merge: each piece in turn, first against the
    pieces after it, then, once it has grown, against every piece alive (after it first,
    then before it); the union takes the earlier place.  A pair is tried when the boxes
    meet and a facet is shared (:func:`_facing_rows`, then exactly in exact mode), as
    there; the convexity screen, which only ever refuses pairs the hull test refuses, is
    left to the hull test itself, which in the plane costs no more.
    """
    slots: list[Polytope | None] = list(pieces)
    count = len(slots)
    exact = pieces[0].arith.exact
    for start in range(count):
        if slots[start] is None:
            continue  # merged into an earlier piece meanwhile
        i, grown = start, False
        while True:
            P = slots[i]
            assert P is not None
            order = list(range(i + 1, count)) + (list(range(i)) if grown else [])
            merged, j = None, -1
            for j in order:
                Q = slots[j]
                if Q is None or not boxes_overlap(P, Q) or not _facing_rows(P, Q) or (exact and not _share_facet(P, Q)):
                    continue
                merged = _merge_pair(P, Q, True)
                if merged is not None:
                    break
            if merged is None:
                break
            i, gone = min(i, j), max(i, j)
            slots[i], slots[gone] = merged, None
            grown = True
    return [p for p in slots if p is not None]
