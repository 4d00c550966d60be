"""Vertex and halfspace enumeration, redundancy removal and LPs: the only module that calls cdd.

Conventions (cdd's, written here once as pypoman does):

* H-representation: cdd's row ``[b_i, -A_i]`` stands for ``b_i - A_i x >= 0``, i.e. our
  ``A x <= b``.
* V-representation: row ``[1, v]`` is a vertex ``v``, row ``[0, r]`` a ray ``r``.

Float mode uses ``cdd`` (double precision), exact mode ``cdd.gmp`` with Fractions.

Float cdd can give up on badly conditioned input ("Numerical inconsistency is found.  Use
the GMP exact arithmetic."), as it does for some vertex sets in four and five dimensions.
Such an operation is redone here, on the same numbers, with rationals, and its result
rounded back to floats; :func:`exact_retries` counts these, so that a computation can
report them.  Only when the rationals fail too is it a :class:`GeometryError`.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from fractions import Fraction
from typing import Any

import cdd
import cdd.gmp
import numpy as np

from .. import tolerances
from ..errors import GeometryError
from .arithmetic import EXACT, Arithmetic

__all__ = ["h_to_v", "bounded_h_to_v", "v_to_h", "chebyshev_ball", "exact_retries"]


class _Retries(threading.local):
    """How many float operations this thread has redone in exact arithmetic."""

    def __init__(self) -> None:
        self.count = 0


_RETRIES = _Retries()


def exact_retries() -> int:
    """How many float cdd operations of this thread were redone in exact arithmetic so far.

    A running count: a computation reads it before and after and reports the difference.
    """
    return _RETRIES.count


def _rationals(X: np.ndarray) -> np.ndarray:
    """The float array *X* as exact rationals: each double's own value, nothing rounded."""
    out = np.empty(X.shape, dtype=object)
    out.ravel()[:] = [Fraction(float(v)) for v in X.ravel()]
    return out


def _rounded(value: Any) -> Any:
    """An exact result (arrays, Fractions, tuples of them) rounded to floats."""
    if isinstance(value, tuple):
        return tuple(_rounded(v) for v in value)
    if isinstance(value, np.ndarray):
        return value.astype(np.float64)
    if isinstance(value, Fraction):
        return float(value)
    return value


def _message(error: RuntimeError) -> str:
    return " ".join(str(error).lstrip("*").split())


def _guarded(what: str, operation: Callable[..., Any], arith: Arithmetic, *arrays: np.ndarray) -> Any:
    """``operation(arith, *arrays)``; in float mode redone with rationals if float cdd gives up.

    cdd reports its numerical failures as RuntimeError.
    """
    try:
        return operation(arith, *arrays)
    except RuntimeError as error:
        if arith.exact:
            raise GeometryError(f"{what} failed in exact arithmetic: {_message(error)}") from None
    return _exactly(what, operation, *arrays)


def _exactly(what: str, operation: Callable[..., Any], *arrays: np.ndarray) -> Any:
    """A float operation redone with rationals: each double's exact value, ``cdd.gmp``,
    the result rounded to floats; counted (:func:`exact_retries`)."""
    try:
        result = operation(EXACT, *(_rationals(X) for X in arrays))
    except RuntimeError as error:
        raise GeometryError(f"{what} failed in float and in exact arithmetic: {_message(error)}") from None
    _RETRIES.count += 1
    return _rounded(result)


def _module(arith: Arithmetic):
    return cdd.gmp if arith.exact else cdd


def _h_array(A: np.ndarray, b: np.ndarray) -> list[list]:
    # cdd H matrix is [b, -A] for A x <= b.
    return np.hstack([b.reshape(-1, 1), -A]).tolist()


def _as_array(arith: Arithmetic, rows: list[list]) -> np.ndarray:
    if arith.exact:
        out = np.empty((len(rows), len(rows[0]) if rows else 0), dtype=object)
        for i, row in enumerate(rows):
            out[i, :] = [Fraction(v) for v in row]
        return out
    return np.array(rows, dtype=np.float64)


def _nonzero(arith: Arithmetic, normal: list) -> bool:
    """Whether a row's normal is non-zero (cdd adds the trivial row ``1 >= 0``)."""
    if arith.exact:
        return any(v != 0 for v in normal)
    return max(abs(v) for v in normal) > tolerances.CDD_ZERO


#: A test of float vertices against their rows: False sends the enumeration to rationals.
Plausible = Callable[[np.ndarray, np.ndarray, np.ndarray], bool]


def h_to_v(arith: Arithmetic, A: np.ndarray, b: np.ndarray, plausible: Plausible | None = None) -> np.ndarray:
    """Vertices of the bounded polytope ``A x <= b`` (vertex enumeration).

    Float mode redoes the enumeration with rationals when float cdd gives up, when it
    reports a ray or line (unboundedness is only ever decided exactly), and when it
    returns at most n vertices (a set without interior) for a polytope that the
    interior LP finds a cube of half-width ``INTERIOR_TOL`` in: float cdd can lose
    vertices of a thin polytope with many rows without saying so (seen in five
    dimensions).  With *plausible*, also when ``plausible(A, b, V)`` refuses the float
    vertices *V* (float cdd has lost six of a thin 3-D polytope's twelve vertices, and
    a third of its volume with them).

    Raises
    ------
    GeometryError
        If the polyhedron is unbounded (has rays or lines), or cdd fails in exact arithmetic.
    """
    V = _all_there(arith, A, b, _guarded("vertex enumeration", _h_to_v, arith, A, b))
    return _confirmed(arith, A, b, V, plausible)


def _confirmed(arith: Arithmetic, A: np.ndarray, b: np.ndarray, V: np.ndarray, plausible: Plausible | None) -> np.ndarray:
    """*V*, or the vertices enumerated again exactly when *plausible* refuses them."""
    if arith.exact or plausible is None or len(V) == 0 or plausible(A, b, V):
        return V
    return _exactly("vertex enumeration", _h_to_v, A, b)  # type: ignore[no-any-return]


def bounded_h_to_v(arith: Arithmetic, A: np.ndarray, b: np.ndarray, plausible: Plausible | None = None) -> np.ndarray | None:
    """:func:`h_to_v`, or None when cdd reports a ray or line.

    For callers that only skip work on an unbounded polyhedron (a merge envelope that is
    no merge): a float ray is taken as it is, without the exact confirmation that
    :func:`h_to_v` spends on it, so a wrong float ray only costs a merge.  Vertices go
    through *plausible* as there.
    """
    V = _guarded("vertex enumeration", _h_to_v_or_none, arith, A, b)
    return None if V is None else _confirmed(arith, A, b, _all_there(arith, A, b, V), plausible)


def _all_there(arith: Arithmetic, A: np.ndarray, b: np.ndarray, V: np.ndarray) -> np.ndarray:
    """*V*, or the vertices enumerated again exactly when float cdd lost some."""
    if not arith.exact and 0 < len(V) <= A.shape[1]:
        half_width = float(chebyshev_ball(arith, A, b)[0])  # type: ignore[arg-type]
        if half_width > tolerances.INTERIOR_TOL:
            return _exactly("vertex enumeration", _h_to_v, A, b)  # type: ignore[no-any-return]
    return V


def _h_to_v(arith: Arithmetic, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    V = _h_to_v_or_none(arith, A, b)
    if V is None:
        if not arith.exact:
            # A float "ray" can be no direction of the rows at all: in four dimensions
            # float cdd reported a ray 8e-15 outside a bounded polytope, and in three one
            # that every row's rounding let through (a piece of a bounded merge envelope),
            # so no tolerance on the ray decides it.  The retry with the doubles' own
            # values does.
            raise RuntimeError("float cdd returned a ray or line")
        raise GeometryError("the polyhedron is unbounded; intersect it with a bounded domain first")
    return V


def _h_to_v_or_none(arith: Arithmetic, A: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """The vertices by cdd, or None when it reports a ray or line."""
    mod = _module(arith)
    mat = mod.matrix_from_array(_h_array(A, b), rep_type=cdd.RepType.INEQUALITY)
    gen = mod.copy_generators(mod.polyhedron_from_matrix(mat))
    rows = gen.array
    # cdd scales vertex rows to t = 1 and ray rows to t = 0; float mode leaves rounding
    # noise of order 1e-17 in a ray's t, so the test is t > 1/2, not t != 0.
    if gen.lin_set or any(row[0] < 0.5 for row in rows):
        return None
    if not rows:
        return arith.zeros((0, A.shape[1]))
    return _as_array(arith, [row[1:] for row in rows])


def v_to_h(arith: Arithmetic, V: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """Facets ``A x <= b`` of the convex hull of the points *V* (halfspace enumeration).

    Returns ``(A, b, full_dimensional)``; when the hull is lower-dimensional cdd reports
    equations, and ``full_dimensional`` is False.  Float mode redoes the enumeration with
    rationals when float cdd gives up.

    Raises
    ------
    GeometryError
        If cdd fails in exact arithmetic.
    """
    A, b, full = _guarded("halfspace enumeration", _v_to_h, arith, V)
    if not arith.exact and full and V.shape[1] == 2 and not _polygon_hull_holds(V, A, b):
        return _exactly("halfspace enumeration", _v_to_h, V)  # type: ignore[no-any-return]
    return A, b, full


def _polygon_hull_holds(V: np.ndarray, A: np.ndarray, b: np.ndarray) -> bool:
    """Whether float cdd's facets ``A x <= b`` can be the convex hull of the planar points *V*.

    Every point lies within every row, and each two facets next to each other (by the
    angle of their normals) meet at one of the points: a corner of the hull is a point.
    Float cdd has returned, for eight points of a long thin hexagon, a triangle whose
    every row touches two points but whose third corner is none of them (a pre-image
    seven times too large).  Up to ``CONTAINS_TOL`` in units of the points' size; a
    refusal only costs an exact enumeration.
    """
    if len(b) < 3:
        return False
    norms = np.linalg.norm(A, axis=1)
    tol = tolerances.CONTAINS_TOL * max(1.0, float(np.abs(V).max()))
    slack = (b / norms)[:, None] - (A / norms[:, None]) @ V.T
    if np.any(slack < -tol):
        return False
    tight = slack <= tol
    order = np.argsort(np.arctan2(A[:, 1], A[:, 0]))
    return bool(np.all(np.any(tight[order] & tight[np.roll(order, -1)], axis=1)))


def _v_to_h(arith: Arithmetic, V: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    mod = _module(arith)
    # cdd V matrix: [1, v] per vertex.
    rows = np.hstack([np.ones((V.shape[0], 1), dtype=V.dtype), V]).tolist()
    mat = mod.matrix_from_array(rows, rep_type=cdd.RepType.GENERATOR)
    ineq = mod.copy_inequalities(mod.polyhedron_from_matrix(mat))
    full = not ineq.lin_set
    n = V.shape[1]
    if not arith.exact:
        # _nonzero's test for all rows at once.
        arr = np.array(ineq.array, dtype=np.float64).reshape(-1, n + 1)
        mask = np.abs(arr[:, 1:]).max(axis=1, initial=0.0) > tolerances.CDD_ZERO
        mask[list(ineq.lin_set)] = False
        arr = arr[mask]
        return -arr[:, 1:], arr[:, 0], full
    keep = [row for i, row in enumerate(ineq.array) if i not in ineq.lin_set and _nonzero(arith, row[1:])]
    if not keep:
        return arith.zeros((0, n)), arith.zeros((0,)), full
    arr = _as_array(arith, keep)
    return -arr[:, 1:], arr[:, 0], full


def chebyshev_ball(arith: Arithmetic, A: np.ndarray, b: np.ndarray, cap: float = 1.0) -> tuple[object, np.ndarray | None]:
    """Largest axis-aligned cube inside ``A x <= b``: ``(half_width, center)``, capped at *cap*.

    The LP maximizes ``t`` subject to ``A_i x + w_i t <= b_i`` and ``t <= cap`` with
    ``w_i = ||A_i||_1``: the cube ``center + [-t, t]^n`` lies in the halfspace exactly
    then.  The 1-norm is rational, so both modes solve the same LP and the sliver rule is
    one rule (the largest inscribed Euclidean ball has a radius between ``t`` and
    ``sqrt(n) t``).  ``t`` is negative, or the LP infeasible, when the set is empty;
    ``center`` is None then.  Float mode solves the LP again with rationals when float
    cdd gives up.

    Raises
    ------
    GeometryError
        If the LP fails in exact arithmetic.
    """
    return _guarded("the interior LP", lambda mode, A, b: _chebyshev_ball(mode, A, b, cap), arith, A, b)


def _chebyshev_ball(arith: Arithmetic, A: np.ndarray, b: np.ndarray, cap: float) -> tuple[object, np.ndarray | None]:
    mod = _module(arith)
    m, n = A.shape
    if arith.exact:
        w = [sum((abs(v) for v in row), Fraction(0)) for row in A]
    else:
        w = np.abs(A).sum(axis=1).tolist()
    # LP rows are [b_i, -A_i, -w_i] meaning b_i - A_i x - w_i t >= 0; last row t <= cap.
    rows = [[b[i], *(-A[i]).tolist(), -w[i]] for i in range(m)]
    rows.append([Fraction(cap) if arith.exact else cap] + [0] * n + [-1])
    rows.append([0] * (n + 1) + [1])  # objective: maximize t
    lp = mod.linprog_from_array(rows, obj_type=cdd.LPObjType.MAX)
    mod.linprog_solve(lp)
    if lp.status == cdd.LPStatusType.OPTIMAL:
        sol = lp.primal_solution
        center = _as_array(arith, [list(sol[:n])])[0]
        radius = Fraction(lp.obj_value) if arith.exact else float(lp.obj_value)
        return radius, center
    if lp.status in (cdd.LPStatusType.INCONSISTENT, cdd.LPStatusType.STRUC_INCONSISTENT):
        return (Fraction(-1) if arith.exact else -1.0), None
    raise GeometryError(f"the interior LP ended with status {lp.status.name}")
