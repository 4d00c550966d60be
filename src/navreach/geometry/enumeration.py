"""Vertex and halfspace enumeration, redundancy removal and LPs: the only module that calls cdd.

Conventions (cdd's, written here once as pypoman does):

* H-representation: cdd's row ``[b_i, -A_i]`` stands for ``b_i - A_i x >= 0``, i.e. our
  ``A x <= b``.
* V-representation: row ``[1, v]`` is a vertex ``v``, row ``[0, r]`` a ray ``r``.

Float mode uses ``cdd`` (double precision), exact mode ``cdd.gmp`` with Fractions.
"""

from __future__ import annotations

from fractions import Fraction

import cdd
import cdd.gmp
import numpy as np

from .. import tolerances
from ..errors import GeometryError
from .arithmetic import Arithmetic

__all__ = ["h_to_v", "v_to_h", "chebyshev_ball"]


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


def h_to_v(arith: Arithmetic, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Vertices of the bounded polytope ``A x <= b`` (vertex enumeration).

    Raises
    ------
    GeometryError
        If the polyhedron is unbounded (has rays or lines).
    """
    mod = _module(arith)
    mat = mod.matrix_from_array(_h_array(A, b), rep_type=cdd.RepType.INEQUALITY)
    gen = mod.copy_generators(mod.polyhedron_from_matrix(mat))
    rows = gen.array
    n = A.shape[1]
    # cdd scales vertex rows to t = 1 and ray rows to t = 0; float mode leaves rounding
    # noise of order 1e-17 in a ray's t, so the test is t > 1/2, not t != 0.
    if gen.lin_set or any(row[0] < 0.5 for row in rows):
        raise GeometryError("the polyhedron is unbounded; intersect it with a bounded domain first")
    if not rows:
        return arith.zeros((0, n))
    return _as_array(arith, [row[1:] for row in rows])


def v_to_h(arith: Arithmetic, V: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """Facets ``A x <= b`` of the convex hull of the points *V* (halfspace enumeration).

    Returns ``(A, b, full_dimensional)``; when the hull is lower-dimensional cdd reports
    equations, and ``full_dimensional`` is False.
    """
    mod = _module(arith)
    # cdd V matrix: [1, v] per vertex.
    rows = np.hstack([np.ones((V.shape[0], 1), dtype=V.dtype), V]).tolist()
    mat = mod.matrix_from_array(rows, rep_type=cdd.RepType.GENERATOR)
    ineq = mod.copy_inequalities(mod.polyhedron_from_matrix(mat))
    full = not ineq.lin_set
    keep = [row for i, row in enumerate(ineq.array) if i not in ineq.lin_set and _nonzero(arith, row[1:])]
    n = V.shape[1]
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
    ``center`` is None then.
    """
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
