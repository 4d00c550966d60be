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

import math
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


def _integer_row(values: Sequence[Fraction]) -> list[int]:
    """The row scaled by the least common denominator of its entries: the same halfspace
    (a positive scale), in integers, so that the enumeration below needs no fractions."""
    den = 1
    for v in values:
        den = den * v.denominator // math.gcd(den, v.denominator)
    return [int(v * den) for v in values]


def _det(M: list[list[int]]) -> int:
    if len(M) == 2:
        return M[0][0] * M[1][1] - M[0][1] * M[1][0]
    (a, b, c), (d, e, f), (g, h, i) = M
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def _cramer(M: list[list[int]], rhs: list[int]) -> tuple[list[int], int] | None:
    """The solution of ``M y = rhs`` as integer numerators over a positive integer
    denominator (Cramer's rule), or None if M is singular."""
    D = _det(M)
    if D == 0:
        return None
    nums = [_det([row[:j] + [r] + row[j + 1 :] for row, r in zip(M, rhs)]) for j in range(len(M))]
    if D < 0:
        D, nums = -D, [-v for v in nums]
    return nums, D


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
    # The constraints of (y, t), y in R^d: rows[i] . y + weights[i] t <= rhs[i], and t <= cap;
    # each as integers [coefficients..., bound].
    cons = [_integer_row([*row, w, r]) for row, w, r in zip(rows, weights, rhs)]
    cons.append(_integer_row([Fraction(0)] * d + [Fraction(1), Fraction(cap)]))
    best: Fraction | None = None
    for chosen in combinations(cons, d + 1):
        solved = _cramer([c[:-1] for c in chosen], [c[-1] for c in chosen])
        if solved is None:
            continue
        nums, D = solved
        # Feasible: every constraint holds at y = nums / D (D > 0), cleared of D.
        if all(sum(a * v for a, v in zip(c, nums)) <= c[-1] * D for c in cons):
            t = Fraction(nums[-1], D)
            if best is None or t > best:
                best = t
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
