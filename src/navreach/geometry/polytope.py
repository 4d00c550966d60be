"""Convex polytopes in H-representation with their vertices (V-representation)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import tolerances
from ..errors import GeometryError
from .arithmetic import FLOAT, Arithmetic, slack_sign
from .enumeration import bounded_h_to_v, chebyshev_ball, h_to_v, v_to_h
from .planar import clip_polygon_rows, counter_clockwise, split_polygon, unit_rows

__all__ = ["Polytope", "boxes_overlap", "reduce_all", "BOX_SLACK"]

#: Relative slack of the bounding-box pre-screens.  A box test only ever skips work when the
#: boxes are apart by more than this, so it never changes a result, in either mode.
BOX_SLACK = 1e-9


class Polytope:
    """A bounded convex polytope ``{x : A x <= b}``.

    Parameters
    ----------
    A, b
        The halfspaces (rows of *A* need not be normalized or irredundant).
    arith
        The arithmetic mode; in exact mode *A* and *b* are converted to Fractions.

    Notes
    -----
    The vertices are computed on first use (vertex enumeration by cdd) and cached, as
    are the float bounding box and the volume.  Equality (``==``) is structural: the same
    mode and the same arrays.  Use :meth:`same_set` to compare the sets.
    """

    __slots__ = ("A", "b", "arith", "_vertices", "_box", "_intervals", "_volume", "_minimal", "_unit", "_ball")

    def __init__(self, A: Any, b: Any, arith: Arithmetic = FLOAT, *, _minimal: bool = False) -> None:
        self.arith = arith
        self.A = arith.array(A)
        self.b = arith.array(b).reshape(-1)
        if self.A.ndim != 2 or self.A.shape[0] != self.b.shape[0]:
            raise GeometryError(f"halfspace shapes do not fit: A is {self.A.shape}, b is {self.b.shape}")
        zero = np.asarray(np.all(self.A == 0, axis=1), dtype=bool)
        if zero.any():
            # 0 x <= b holds everywhere when b >= 0 (up to the tolerance): drop the row.
            trivial = zero & np.asarray(self.b >= -arith.contains_tol, dtype=bool)
            self.A, self.b = self.A[~trivial], self.b[~trivial]
        if not arith.exact and len(self.b):
            # Unit-norm rows, so that slacks are distances and tolerances are lengths.
            norms = np.linalg.norm(self.A, axis=1)
            norms[norms == 0] = 1.0
            self.A = self.A / norms[:, None]
            self.b = self.b / norms
        self._vertices: np.ndarray | None = None
        self._box: tuple[np.ndarray, np.ndarray] | None = None
        self._intervals: list[tuple[float, float]] | None = None
        self._volume: float | None = None
        self._minimal = _minimal
        self._unit: tuple[np.ndarray, np.ndarray] | None = None
        self._ball: tuple[np.ndarray, float] | None = None

    # -- construction ----------------------------------------------------------------
    @classmethod
    def from_box(cls, lower: Sequence[Any], upper: Sequence[Any], arith: Arithmetic = FLOAT) -> Polytope:
        """The box ``lower <= x <= upper``."""
        lo = arith.array(lower).reshape(-1)
        hi = arith.array(upper).reshape(-1)
        n = lo.shape[0]
        eye = arith.array(np.eye(n, dtype=int))
        return cls(np.vstack([eye, -eye]), np.concatenate([hi, -lo]), arith)

    @classmethod
    def from_arrays(
        cls, A: np.ndarray, b: np.ndarray, arith: Arithmetic, vertices: np.ndarray | None = None, minimal: bool = False
    ) -> Polytope:
        """A polytope from arrays taken as they are (no row scaling), e.g. read from a file.

        *A* and *b* must already be in *arith*'s number type; *vertices*, when given, are
        trusted to be the vertices of ``A x <= b``.
        """
        p = cls.__new__(cls)
        p.arith, p.A, p.b = arith, A, b.reshape(-1)
        p._vertices, p._box, p._intervals, p._volume, p._minimal = vertices, None, None, None, minimal
        p._unit, p._ball = None, None
        return p

    @classmethod
    def from_vertices(cls, V: Any, arith: Arithmetic = FLOAT) -> Polytope:
        """The convex hull of the points *V* (one per row)."""
        pts = arith.array(V)
        A, b, full = v_to_h(arith, pts)
        if not full:
            raise GeometryError("the convex hull of these points has empty interior")
        p = cls(A, b, arith, _minimal=True)
        return p

    # -- basic properties ------------------------------------------------------------
    @property
    def dim(self) -> int:
        return int(self.A.shape[1])

    @property
    def vertices(self) -> np.ndarray:
        """The vertices, one per row (2-D: in counter-clockwise order)."""
        if self._vertices is None:
            V = h_to_v(self.arith, self.A, self.b, _vertex_figures_hold)
            if self.dim == 2 and len(V) > 2:
                V = counter_clockwise(V)
            self._vertices = V
        return self._vertices

    def is_bounded(self) -> bool:
        """Whether the vertex enumeration finds no ray or line (the vertices are kept).

        In float mode a ray that float cdd reports is believed without the exact check
        that :attr:`vertices` makes: for callers that only skip work on an unbounded set.
        """
        if self._vertices is None:
            V = bounded_h_to_v(self.arith, self.A, self.b, _vertex_figures_hold)
            if V is None:
                return False
            if self.dim == 2 and len(V) > 2:
                V = counter_clockwise(V)
            self._vertices = V
        return True

    @property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """Float bounding box ``(lower, upper)`` of the vertices."""
        if self._box is None:
            V = self.vertices.astype(np.float64)
            if len(V) == 0:
                self._box = (np.full(self.dim, np.inf), np.full(self.dim, -np.inf))
            else:
                self._box = (V.min(axis=0), V.max(axis=0))
        return self._box

    @property
    def known_box(self) -> tuple[np.ndarray, np.ndarray] | None:
        """:attr:`box` when the vertices are known, else None (no vertex enumeration)."""
        if self._vertices is None or len(self._vertices) == 0:
            return None
        return self.box

    @property
    def box_intervals(self) -> list[tuple[float, float]]:
        """The bounding box as ``(lower, upper)`` per coordinate, Python floats (cached)."""
        if self._intervals is None:
            lo, hi = self.box
            self._intervals = list(zip(lo.tolist(), hi.tolist()))
        return self._intervals

    @property
    def float_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """The halfspaces as float rows ``a . x <= beta`` with unit-norm ``a`` (cached).

        Slacks in these rows are distances to the facet hyperplanes, in either mode (the
        float rows of an exact polytope are rounded).
        """
        if self._unit is None:
            self._unit = unit_rows(self.A, self.b)
        return self._unit

    @property
    def inner_ball(self) -> tuple[np.ndarray, float]:
        """A ball inside the polytope, ``(center, radius)`` in floats (cached).

        The center is the mean of the vertices and the radius its least distance to a
        facet hyperplane: no LP, so not the largest ball, but one that cheap tests can use.
        """
        if self._ball is None:
            center = self.vertices.astype(np.float64).mean(axis=0)
            A, b = self.float_rows
            self._ball = (center, float((b - A @ center).min()) if len(b) else 0.0)
        return self._ball

    def chebyshev(self) -> tuple[Any, np.ndarray | None]:
        """The largest inscribed ball ``(radius, center)``, radius capped at 1."""
        return chebyshev_ball(self.arith, self.A, self.b)

    def has_interior(self) -> bool:
        """Whether the polytope is a set in navreach's sense (see :mod:`navreach.tolerances`).

        A piece counts only if it contains an axis-aligned cube of half-width above
        ``INTERIOR_TOL``, in both modes (exact mode decides it exactly).  Empty sets,
        points, segments and other slivers do not.
        """
        if self.dim == 2 and self._vertices is not None:
            decided = _polygon_has_interior(self._vertices, self.arith)
            if decided is not None:
                return decided
        radius, _ = self.chebyshev()
        return bool(radius > self.arith.interior_tol)

    def reduced(self) -> Polytope:
        """The same set described by its facets only (redundant rows removed).

        A row is a facet when the vertices on its hyperplane span a hyperplane (affine
        rank n - 1); rows with the same such vertices are the same facet, kept once.  Rows
        are then scaled to unit length (float) or to a largest entry of 1 (exact), so that
        equal hyperplanes have equal rows.
        """
        if self._minimal:
            return self
        V = self.vertices
        if len(V) <= self.dim:
            raise GeometryError("the polytope has empty interior")
        # Exact mode needs only which slacks are zero: their signs, filtered in floats.
        S = self.slack_signs(V) if self.arith.exact else self.slack(V)
        keep = _facet_rows(self.A, S, V, self.arith)
        A, b = self.A[keep], self.b[keep]
        if self.arith.exact:
            scale = np.array([max(abs(v) for v in row) for row in A], dtype=object)
            A, b = A / scale[:, None], b / scale
        p = Polytope(A, b, self.arith, _minimal=True)
        p._vertices = V
        p._box = self._box
        return p

    def volume(self) -> float:
        """Volume (area in 2-D), as a float."""
        if self._volume is None:
            self._volume = _volume(self.vertices)
        return self._volume

    # -- predicates ------------------------------------------------------------------
    def slack(self, X: np.ndarray) -> np.ndarray:
        """``b - A x`` for each point (row) of *X*; unit-norm rows in float mode."""
        X = np.asarray(X)
        if self.arith.exact:
            return self.b[:, None] - self.A.dot(X.T)
        return self.b[:, None] - self.A @ X.T.astype(np.float64)

    def slack_signs(self, X: np.ndarray) -> np.ndarray:
        """The signs (-1, 0, 1, int8) of ``b - A x`` for each row and point (row) of *X*.

        Exact mode decides them with the float filter of :func:`exact_slack_signs`
        (rationals only near zero); float mode takes the signs of :meth:`slack` as computed.
        """
        X = np.asarray(X).reshape(-1, self.dim)
        if not self.arith.exact:
            return np.sign(self.slack(X)).astype(np.int8)
        A_float, b_float = self.A.astype(np.float64), self.b.astype(np.float64)
        return exact_slack_signs(self.A, self.b, X, A_float, b_float, self.arith.array)

    def contains_points(self, X: Any, tol: float | None = None) -> np.ndarray:
        """Whether each point (row of *X*) lies in the closed polytope.

        Float mode allows a distance of ``CONTAINS_TOL`` (or *tol*) outside each facet.
        """
        if self.arith.exact:
            pts = np.asarray(X).reshape(-1, self.dim)
            if len(self.b) == 0:
                return np.ones(len(pts), dtype=bool)
            A_float, b_float = self.A.astype(np.float64), self.b.astype(np.float64)
            signs = exact_slack_signs(self.A, self.b, pts, A_float, b_float, self.arith.array)
            return np.all(signs >= 0, axis=0)
        pts = np.asarray(X, dtype=np.float64).reshape(-1, self.dim)
        t = self.arith.contains_tol if tol is None else tol
        return np.all(self.slack(pts) >= -t, axis=0)

    def contains(self, other: Polytope) -> bool:
        """Whether *other* is a subset of this polytope (all its vertices are inside)."""
        if len(other.vertices) == 0:
            return True
        return bool(np.all(self.contains_points(other.vertices)))

    def intersect(self, other: Polytope) -> Polytope:
        """The intersection (rows stacked, not reduced)."""
        return self.clip(other.A, other.b)

    def clip(self, A: np.ndarray, b: np.ndarray) -> Polytope:
        """``self n {x : A x <= b}`` (rows stacked, not reduced).

        *A* and *b* must be in this mode's number type with rows as this mode keeps them
        (unit norm in float mode), e.g. rows of another polytope.  In the plane, when the
        vertices are known, the new vertices come from clipping the polygon by each
        halfplane (Sutherland-Hodgman), which is exact with rationals and spares a vertex
        enumeration.
        """
        p = Polytope.from_arrays(np.vstack([self.A, A]), np.concatenate([self.b, b]), self.arith)
        if self.dim == 2 and self._vertices is not None:
            p._vertices = clip_polygon_rows(self._vertices, A, b, self.arith)
        return p

    def split(self, a: np.ndarray, beta: np.ndarray) -> tuple[Polytope, Polytope]:
        """``(self n {a x <= beta}, self n {a x >= beta})`` for one row *a*, *beta* (1 x n, 1).

        The same polytopes as ``clip(a, beta)`` and ``clip(-a, -beta)``; in the plane, with
        the vertices known, both sides come from one pass over them
        (:func:`~navreach.geometry.planar.split_polygon`).
        """
        if self.dim != 2 or self._vertices is None:
            return self.clip(a, beta), self.clip(-a, -beta)
        inside, outside = split_polygon(self._vertices, a[0], beta[0], self.arith)
        # np.concatenate rather than np.vstack: the same arrays, without vstack's checks,
        # on the hottest path of region difference.
        lo = Polytope.from_arrays(np.concatenate((self.A, a)), np.concatenate((self.b, beta)), self.arith, vertices=inside)
        hi = Polytope.from_arrays(np.concatenate((self.A, -a)), np.concatenate((self.b, -beta)), self.arith, vertices=outside)
        return lo, hi

    def same_set(self, other: Polytope) -> bool:
        """Whether both describe the same set (mutual containment)."""
        return self.contains(other) and other.contains(self)

    def to(self, arith: Arithmetic) -> Polytope:
        """This polytope in another arithmetic mode."""
        if arith == self.arith:
            return self
        if arith.exact:
            return Polytope(self.A, self.b, arith)
        return Polytope(self.A.astype(np.float64), self.b.astype(np.float64), arith)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Polytope):
            return NotImplemented
        return (
            self.arith == other.arith
            and self.A.shape == other.A.shape
            and bool(np.all(self.A == other.A))
            and bool(np.all(self.b == other.b))
        )

    def __hash__(self) -> int:
        # Equal polytopes (same mode, same rows in the same order) hash alike: the numbers
        # hash as Python numbers, so 0.0 and -0.0, or a Fraction and its float, agree as
        # they do under ==.  A polytope's arrays are never written after construction.
        return hash((self.arith.name, self.A.shape, tuple(self.A.ravel().tolist()), tuple(self.b.tolist())))

    def __repr__(self) -> str:
        return f"Polytope(dim={self.dim}, halfspaces={len(self.b)}, arith={self.arith.name})"


def exact_slack_signs(
    A: np.ndarray, b: np.ndarray, V: np.ndarray, A_float: np.ndarray, b_float: np.ndarray, exact_point: Any = None
) -> np.ndarray:
    """The signs (-1, 0, 1) of the slacks ``b - A v`` for every row and point, exactly.

    A filtered predicate: the slack is first evaluated in double precision, and only
    where it is within ``EXACT_FILTER`` (relative to the sizes of the terms) of zero is
    it evaluated again with the rationals.  Elsewhere the float sign is provably the
    exact one, since rounding the inputs and the sum errs by far less than that.  The
    points *V* are rows of rationals, or of floats with *exact_point* converting a row to
    the rationals it stands for (only rows near a boundary are converted).
    """
    V_float = V.astype(np.float64)
    approx = b_float[:, None] - A_float @ V_float.T
    size = np.abs(b_float)[:, None] + np.abs(A_float) @ np.abs(V_float).T
    signs = np.sign(approx).astype(np.int8)
    exact_rows: dict[int, Any] = {}
    for i, j in zip(*np.nonzero(np.abs(approx) <= tolerances.EXACT_FILTER * size)):
        if j not in exact_rows:
            exact_rows[j] = V[j] if exact_point is None else exact_point(V[j])
        signs[i, j] = slack_sign(b[i], A[i], exact_rows[j])
    return signs


def reduce_all(pieces: Sequence[Polytope]) -> list[Polytope]:
    """``[p.reduced() for p in pieces]``, with the float polygons among them done together.

    Merging reduces every piece it is given, and region difference hands it many small
    polygons that carry every row of the piece they were cut from.  Their facets are found
    here for all at once, by the rule of :meth:`Polytope.reduced` (each edge's facet is
    the first row tight at both its ends) on padded arrays, and their rows scaled as the
    constructor scales them; other pieces, and any polygon the rule does not settle (an
    edge on no row: :meth:`Polytope.reduced` raises), are reduced one by one.
    """
    out = list(pieces)
    batch = [i for i, p in enumerate(pieces) if not p._minimal and p.dim == 2 and not p.arith.exact and len(p.vertices) >= 3]
    if len(batch) < 2:
        return [p.reduced() for p in pieces]
    polys = [pieces[i] for i in batch]
    count, M, R = len(polys), max(len(p.vertices) for p in polys), max(len(p.b) for p in polys)
    corners = np.array([len(p.vertices) for p in polys])
    V = np.zeros((count, M, 2))
    A = np.zeros((count, R, 2))
    b = np.full((count, R), np.inf)  # padded rows are tight nowhere
    for k, p in enumerate(polys):
        V[k, : len(p.vertices)] = p.vertices
        V[k, len(p.vertices) :] = p.vertices[0]
        A[k, : len(p.b)], b[k, : len(p.b)] = p.A, p.b
    tol = tolerances.CONTAINS_TOL
    S = b[:, :, None] - A @ np.swapaxes(V, 1, 2)  # (count, R, M)
    tight = (S <= tol) & (S >= -tol)
    tight &= ((A[:, :, 0] != 0) | (A[:, :, 1] != 0))[:, :, None]
    edge = np.arange(M)[None, :]
    nxt = np.where(edge + 1 < corners[:, None], edge + 1, 0)  # (count, M): each edge's end
    on_edge = tight & np.take_along_axis(tight, nxt[:, None, :], axis=2)
    ends = np.take_along_axis(V, nxt[:, :, None], axis=1)
    proper = (np.hypot(ends[:, :, 0] - V[:, :, 0], ends[:, :, 1] - V[:, :, 1]) > tol) & (edge < corners[:, None])
    has = on_edge.any(axis=1)
    first = np.argmax(on_edge, axis=1)  # (count, M)
    settled = np.all(has | ~proper, axis=1)
    keeps: list[list[int]] = []
    for k in range(count):
        if not settled[k]:
            keeps.append([])
            continue
        keeps.append(list(dict.fromkeys(first[k, proper[k]].tolist())))  # once each, in edge order
    # The constructor's scaling to unit rows, for every kept row at once.
    rows = np.concatenate([polys[k].A[keep] for k, keep in enumerate(keeps) if settled[k]] or [np.zeros((0, 2))])
    rhs = np.concatenate([polys[k].b[keep] for k, keep in enumerate(keeps) if settled[k]] or [np.zeros(0)])
    norms = np.linalg.norm(rows, axis=1)
    norms[norms == 0] = 1.0
    rows, rhs = rows / norms[:, None], rhs / norms
    at = 0
    for k, i in enumerate(batch):
        p = polys[k]
        if not settled[k]:
            out[i] = p.reduced()
            continue
        r = len(keeps[k])
        q = Polytope.from_arrays(rows[at : at + r], rhs[at : at + r], p.arith, vertices=p.vertices, minimal=True)
        q._box = p._box
        out[i] = q
        at += r
    done = set(batch)
    return [q if i in done else q.reduced() for i, q in enumerate(out)]


def boxes_overlap(p: Polytope, q: Polytope) -> bool:
    """False only when the bounding boxes are apart (by more than ``BOX_SLACK``)."""
    for (a, b), (c, d) in zip(p.box_intervals, q.box_intervals):
        slack = BOX_SLACK * (1.0 + abs(a) + abs(b) + abs(c) + abs(d))
        if a > d + slack or c > b + slack:
            return False
    return True


def _facet_rows(A: np.ndarray, S: np.ndarray, V: np.ndarray, arith: Arithmetic) -> list[int]:
    """Indices of the rows whose tight vertices (``|S[i]| <= tol``) span a facet, once each."""
    n = V.shape[1]
    tol = arith.contains_tol
    tight_matrix = np.asarray((S <= tol) & (S >= -tol), dtype=bool)
    # A row with a zero normal (0 x <= b, e.g. from a singular map) is no facet.
    tight_matrix &= np.asarray(np.any(A != 0, axis=1), dtype=bool)[:, None]
    if n == 2 and len(V) >= 3:
        # Counter-clockwise polygon: each edge's facet is the first row tight at both ends.
        on_edge = tight_matrix & np.concatenate([tight_matrix[:, 1:], tight_matrix[:, :1]], axis=1)
        F = V.astype(np.float64)
        proper = np.hypot(*(np.roll(F, -1, axis=0) - F).T) > tol  # a near-zero edge has no facet of its own
        on_edge = on_edge[:, proper]
        has = on_edge.any(axis=0)
        if not has.all():
            raise GeometryError("an edge of the polygon lies on none of its halfspaces")
        first = np.argmax(on_edge, axis=0)
        _, where = np.unique(first, return_index=True)
        return first[np.sort(where)].tolist()
    if n > 2:
        return _maximal_rows(tight_matrix, n)
    seen: set[frozenset[int]] = set()
    keep: list[int] = []
    for i, row in enumerate(tight_matrix):
        tight = frozenset(np.flatnonzero(row).tolist())
        if len(tight) < n or tight in seen:
            continue
        # In the plane (and on a line) n distinct vertices always span a facet.
        seen.add(tight)
        keep.append(i)
    return keep


def _maximal_rows(tight: np.ndarray, n: int) -> list[int]:
    """The facet rows of a full-dimensional polytope from its row-by-vertex incidence.

    The vertices on a valid row's hyperplane are those of a face, and a proper face that
    is no facet lies in a facet, whose row (every description has one) is tight at more
    vertices.  So a row is a facet exactly when at least n vertices are tight at it and
    no other row is tight at a strict superset of them: no rank computation, one integer
    matrix product.  Rows with the same tight set are the same facet, kept once (the
    first).
    """
    T = tight.astype(np.float64)  # counts below 2^53 are exact in floats, and BLAS is fast
    counts = T.sum(axis=1)
    inside = (T @ T.T) == counts[:, None]  # inside[i, j]: row i's tight set within row j's
    strictly = inside & (counts[None, :] > counts[:, None])
    facet = (counts >= n) & ~strictly.any(axis=1)
    repeated = np.tril(inside & inside.T, -1).any(axis=1)  # the same set as an earlier row
    return np.flatnonzero(facet & ~repeated).tolist()


def _vertex_figures_hold(A: np.ndarray, b: np.ndarray, V: np.ndarray) -> bool:
    """Whether float vertices *V* can be all the vertices of ``A x <= b`` (unit rows), above the plane.

    Every vertex of a polytope lies on at least n of its facets, and the facets are the
    rows that :func:`_maximal_rows` finds from the incidence of rows and vertices.  A
    vertex set that float cdd returned short of some vertices leaves vertices on fewer
    (the facets through the lost ones are tight at too few vertices to count), and a
    reduction would then drop rows the set needs: a thin fragment of the triple
    integrator was so left with four rows bounding a region 1e14 across.  Up to
    ``CONTAINS_TOL``, as :meth:`Polytope.reduced` decides tightness; in the plane (and on
    a line) the caller decides, so the planar path is unchanged.
    """
    n = V.shape[1]
    if n <= 2 or len(V) <= n:
        return True
    tol = tolerances.CONTAINS_TOL
    S = b[:, None] - A @ V.T
    tight = (np.abs(S) <= tol) & np.any(A != 0, axis=1)[:, None]
    facets = _maximal_rows(tight, n)
    return bool(np.all(tight[facets].sum(axis=0) >= n))


def _polygon_has_interior(V: np.ndarray, arith: Arithmetic) -> bool | None:
    """The sliver rule decided from a polygon's vertices, or None when undecided.

    A convex polygon with area A and perimeter L has an inscribed Euclidean radius r with
    ``A / L <= r <= 2 A / L``, and the half-width t of its largest inscribed square obeys
    ``r / sqrt(2) <= t <= r``.  So ``t > INTERIOR_TOL`` is decided here, with a relative
    margin far above the rounding of these float sums, except in the band between, where
    the caller solves the LP (exactly, in exact mode).
    """
    if len(V) < 3:
        return False
    # Relative to the first vertex: the shoelace terms of a tiny polygon far from the
    # origin would otherwise cancel, and their rounding (1e-16 of the coordinates) pass
    # for the area of a polygon whose sides are 1e-11 long.
    F = np.asarray(V, dtype=np.float64)
    pts = (F - F[0]).tolist()
    nxt = pts[1:] + pts[:1]
    twice = abs(sum(p[0] * q[1] - q[0] * p[1] for p, q in zip(pts, nxt)))
    perimeter = sum(math.hypot(q[0] - p[0], q[1] - p[1]) for p, q in zip(pts, nxt))
    tol = float(arith.interior_tol)
    if twice <= tol * perimeter * (1.0 - _BAND_MARGIN):  # t <= r <= 2A/L <= tol
        return False
    if twice > 2.0 * math.sqrt(2.0) * tol * perimeter * (1.0 + _BAND_MARGIN):  # t >= A/(sqrt(2) L) > tol
        return True
    return None


#: Relative margin that keeps the polygon shortcut of the sliver rule clear of rounding.
_BAND_MARGIN = 1e-6


def _volume(V: np.ndarray) -> float:
    n = V.shape[1] if V.ndim == 2 else 0
    if len(V) <= n:
        return 0.0
    F = V.astype(np.float64)
    if n == 1:
        return float(F.max() - F.min())
    if n == 2:
        x, y = F[:, 0], F[:, 1]
        return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)
    from scipy.spatial import ConvexHull, QhullError

    # Qhull can stop with a topology error ("dupridge") on the many nearly coincident
    # vertices of a piece of the 5-D chain, and the piece would count as empty; Q12
    # allows those merges and QJ joggles the points (an error far below 1e-9 of the
    # volume), each tried only when the one before fails.
    for options in (None, "Q12", "QJ"):
        try:
            return float(ConvexHull(F, qhull_options=options).volume)
        except QhullError:
            continue
    return 0.0

