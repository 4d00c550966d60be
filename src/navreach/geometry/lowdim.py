"""Exact checks of small polyhedra ``A x <= b`` in one or two dimensions, in pure Python.

``navreach validate`` asks of every polytope of a scenario whether it is empty, bounded
and thick enough for the sliver rule, and whether the goal meets the domain.  In one or
two dimensions these take a few rational operations, so they need neither cdd nor an LP
solver (whose imports cost more than the checks): the numbers are read as the rationals
they are (every float is one) and every decision is exact.

The sliver rule's LP (see :func:`navreach.geometry.enumeration.chebyshev_ball`) maximizes
``t`` subject to ``a_i . x + ||a_i||_1 t <= b_i`` and ``t <= cap``.  Its feasible set in
``(x, t)`` has a vertex when the rows of A span the space (a set of rows that does not is
first reduced to the line they span), and ``t`` is bounded above, so the maximum is at a
vertex: the largest ``t`` over the feasible solutions of every ``d + 1`` of the
constraints taken as equations.  Polyhedra with many rows are left to the LP
(:data:`MAX_ROWS`): the enumeration grows as the cube of the rows.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from itertools import combinations

__all__ = ["MAX_ROWS", "cube_half_width", "is_bounded"]

#: The most rows (besides ``t <= cap``) :func:`cube_half_width` enumerates; beyond that
#: it answers None and the caller solves the LP.
MAX_ROWS = 24

Row = tuple[Fraction, ...]


def _rationals(A: Sequence[Sequence[float]], b: Sequence[float]) -> tuple[list[Row], list[Fraction]]:
    return [tuple(Fraction(v) for v in row) for row in A], [Fraction(v) for v in b]


def _solve(M: list[list[Fraction]], rhs: list[Fraction]) -> list[Fraction] | None:
    """The solution of the square system ``M y = rhs`` (Gauss-Jordan), None if singular."""
    n = len(M)
    aug = [list(row) + [r] for row, r in zip(M, rhs)]
    for col in range(n):
        pivot = next((r for r in range(col, n) if aug[r][col] != 0), None)
        if pivot is None:
            return None
        aug[col], aug[pivot] = aug[pivot], aug[col]
        p = aug[col][col]
        aug[col] = [v / p for v in aug[col]]
        for r in range(n):
            if r != col and aug[r][col] != 0:
                f = aug[r][col]
                aug[r] = [v - f * u for v, u in zip(aug[r], aug[col])]
    return [aug[r][n] for r in range(n)]


def _line_of(rows: list[Row]) -> list[Fraction] | None:
    """For rows that all lie on one line through 0: the factor of each against the first
    non-zero row; None when the rows span the plane."""
    a = next(row for row in rows if any(row))
    factors = []
    for row in rows:
        if row[0] * a[1] - row[1] * a[0] != 0:
            return None
        factors.append(row[0] / a[0] if a[0] != 0 else row[1] / a[1])
    return factors


def cube_half_width(A: Sequence[Sequence[float]], b: Sequence[float], cap: float = 1.0) -> Fraction | None:
    """The half-width of the largest axis-aligned cube in ``A x <= b``, capped at *cap*.

    Exact: the value of the sliver rule's LP for the rationals the numbers are; negative
    when the polyhedron is empty.  None when it is not one or two dimensional or has more
    than :data:`MAX_ROWS` rows (solve the LP then).  Every row must be non-zero.

    >>> float(cube_half_width([[1, 0], [-1, 0], [0, 1], [0, -1]], [1, 1, 0.5, 0.5]))
    0.5
    >>> cube_half_width([[1.0], [-1.0]], [0.0, -1.0]) < 0
    True
    """
    rows, rhs = _rationals(A, b)
    if not rows:
        return Fraction(cap)
    n = len(rows[0])
    if n not in (1, 2) or len(rows) > MAX_ROWS:
        return None
    weights = [sum((abs(v) for v in row), Fraction(0)) for row in rows]
    if n == 2:
        factors = _line_of(rows)
        if factors is not None:
            # Rows along one direction a: only s = a . x matters, a 1-D problem in s.
            rows = [(f,) for f in factors]
    d = len(rows[0])
    # The constraints of (y, t), y in R^d: rows[i] . y + weights[i] t <= rhs[i], and t <= cap.
    cons = [(list(row) + [w], r) for row, w, r in zip(rows, weights, rhs)]
    cons.append(([Fraction(0)] * d + [Fraction(1)], Fraction(cap)))
    best: Fraction | None = None
    for chosen in combinations(cons, d + 1):
        point = _solve([list(c) for c, _ in chosen], [r for _, r in chosen])
        if point is None:
            continue
        if all(sum(c * v for c, v in zip(coef, point)) <= r for coef, r in cons):
            if best is None or point[-1] > best:
                best = point[-1]
    # The rows span the space, so a vertex exists and is the optimum.
    assert best is not None
    return best


def is_bounded(A: Sequence[Sequence[float]]) -> bool | None:
    """Whether a non-empty ``{x : A x <= b}`` is bounded (it is iff only d = 0 has A d <= 0).

    None when the dimension is not one or two.  In the plane, a cone ``A d <= 0`` that
    holds a direction d != 0 holds one on the line of a row (an extreme ray, or a whole
    line when the rows do not span the plane), so the candidates are the two directions
    along each row.

    >>> is_bounded([[1, 0], [-1, 0], [0, 1]]), is_bounded([[1, 0], [-1, 0], [0, 1], [0, -1]])
    (False, True)
    """
    rows, _ = _rationals(A, [0] * len(A))
    if not rows:
        return False
    n = len(rows[0])
    if n == 1:
        return any(row[0] > 0 for row in rows) and any(row[0] < 0 for row in rows)
    if n != 2:
        return None
    for a in rows:
        for d in ((-a[1], a[0]), (a[1], -a[0])):
            if all(row[0] * d[0] + row[1] * d[1] <= 0 for row in rows):
                return False
    return True
