"""What the computed sets say about a state: its region, ``min J_q`` and ``U_{q,k}``.

For a state q (Section 3): ``J_q = {k >= 1 : q in R_k}``; ``steps = min J_q`` is the
minimum number of steps to the goal, and Theorem 1's control relation is
``U_{q,k} = {u in U : f(q, u) in R_{k-1}}`` with ``k = min J_q`` (all of U when J_q is
empty).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .choices import Region, choice_values
from .errors import QueryError
from .geometry import Polytope, to_rational
from .result import ReachResult
from .vectors import Flaw, VectorFlaw, parse_vector

__all__ = ["StateReport", "query_states", "classify_state", "control_relation", "read_points_csv", "REGIONS"]

#: The regions a state can be in, in the order they are decided.
REGIONS = choice_values(Region)


@dataclass(frozen=True)
class StateReport:
    """The answer for one state.

    Attributes
    ----------
    state
        The state as given.
    region
        ``outside`` (not in D), ``goal`` (in G), ``obstacle`` (in O), ``reachable`` (in
        some R_k, k >= 1) or ``lost`` (in D but in none of G, O, R_1 .. R_K).
    steps
        ``min J_q`` for reachable states, 0 in G, None otherwise.
    controls
        ``U_{q,k}`` for reachable states; all of U for goal, obstacle and lost states
        (J_q is empty, Equation 1); None outside D.  For a scalar control: sorted
        disjoint intervals ``(lo, hi)``; for a vector control: polytopes ``{"A", "b"}``.
    u
        For reachable states the robust choice of :func:`navreach.control.robust_control`
        (a float for a scalar control, a list of floats otherwise); None for the others.
    """

    state: tuple[float, ...]
    region: str
    steps: int | None
    controls: list | None
    u: Any = None

    def to_json(self) -> dict:
        """The JSON object ``navreach query`` prints."""
        u = list(self.u) if isinstance(self.u, tuple) else self.u
        return {"state": list(self.state), "region": self.region, "steps": self.steps, "controls": self.controls, "u": u}


def _point(result: ReachResult, q: Sequence[float]) -> np.ndarray:
    arith = result.problem.arith
    if arith.exact:
        out = np.empty(len(q), dtype=object)
        out[:] = [to_rational(v) for v in q]
        return out
    return np.asarray(q, dtype=np.float64)


def classify_state(result: ReachResult, q: Sequence[float]) -> tuple[str, int | None]:
    """``(region, steps)`` of the state *q* (see :class:`StateReport`)."""
    x = _point(result, q)
    pb = result.problem
    if not pb.domain.contains_points(x[None, :])[0]:
        return "outside", None
    if pb.goal.contains_points(x[None, :])[0]:
        return "goal", 0
    if pb.obstacle.contains_points(x[None, :])[0]:
        return "obstacle", None
    for k, Rk in enumerate(result.R[1:], start=1):
        if Rk.contains_points(x[None, :])[0]:
            return "reachable", k
    return "lost", None


def _whole_u(result: ReachResult) -> list:
    U = result.problem.controls
    if U.dim == 1:
        V = U.vertices.astype(np.float64)
        return [[float(V.min()), float(V.max())]]
    return [_polytope_json(U)]


def _polytope_json(p: Polytope) -> dict:
    return {"A": p.A.astype(np.float64).tolist(), "b": p.b.astype(np.float64).tolist()}


def control_relation(result: ReachResult, q: Sequence[float], k: int) -> list:
    """``U_{q,k} = {u in U : f(q, u) in R_{k-1}}`` for ``k >= 1``.

    For each piece ``H x <= h`` of R_{k-1} the admissible controls are
    ``(H B) u <= h - H (A q + c)``: an interval for a scalar u, a polytope otherwise.
    Float mode widens each row by half the containment tolerance, so that every
    reported control, the interval ends included, maps within ``CONTAINS_TOL`` of
    R_{k-1} despite rounding.  A state that is in R_k only within the tolerance can have
    an empty relation at that width; it then gets the relation widened by the full
    tolerance (scaled by the size of the map), the controls that reach R_{k-1} up to
    the tolerance.
    """
    if result.problem.arith.exact:
        return _relation(result, q, k, 0)
    tol = result.problem.arith.contains_tol
    controls = _relation(result, q, k, tol / 2)
    if not controls:
        scale = 1.0 + float(np.abs(result.problem.system.A.astype(np.float64)).sum(axis=1).max())
        controls = _relation(result, q, k, tol * scale)
    return controls


def _relation(result: ReachResult, q: Sequence[float], k: int, widen: float) -> list:
    """U_{q,k} with every row of R_{k-1} widened by *widen*."""
    pb = result.problem
    arith = pb.arith
    x = _point(result, q)
    base = pb.system.A.dot(x) + pb.system.c
    U = pb.controls
    pieces = []
    for piece in result.targets[k - 1].pieces:
        coef = piece.A.dot(pb.system.B)
        rhs = piece.b - piece.A.dot(base) + widen
        pieces.append((coef, rhs))
    if pb.system.m != 1:
        # A vector relation may be flat (a segment of U) on a boundary: kept, unreduced.
        polys = []
        for coef, rhs in pieces:
            p = Polytope(np.vstack([coef, U.A]), np.concatenate([rhs, U.b]), arith)
            if p.has_interior():
                polys.append(_polytope_json(p.reduced()))
            elif p.chebyshev()[0] >= 0:
                polys.append(_polytope_json(p))
        return polys
    Uv = U.vertices
    ulo, uhi = min(Uv[:, 0]), max(Uv[:, 0])
    intervals = []
    for coef, rhs in pieces:
        lo, hi = ulo, uhi
        feasible = True
        for a, r in zip(coef[:, 0], rhs):
            if a > 0:
                hi = min(hi, r / a)
            elif a < 0:
                lo = max(lo, r / a)
            elif r < 0:
                feasible = False
        if feasible and lo <= hi:
            intervals.append((lo, hi))
    return [[float(lo), float(hi)] for lo, hi in _merge_intervals(intervals, widen)]


def _merge_intervals(intervals: list[tuple[Any, Any]], tol: float) -> list[tuple[Any, Any]]:
    """Sorted disjoint intervals covering *intervals* (touching ones are joined)."""
    merged: list[list[Any]] = []
    for lo, hi in sorted(intervals):
        if merged and lo <= merged[-1][1] + tol:
            merged[-1][1] = max(merged[-1][1], hi)
        else:
            merged.append([lo, hi])
    return [(lo, hi) for lo, hi in merged]


def query_states(result: ReachResult, states: Any) -> list[StateReport]:
    """Classify each state (row of *states*) and give its control relation and robust u.

    Raises
    ------
    QueryError
        When a state has the wrong number of components or a non-finite one.
    """
    n = result.problem.system.n
    rows = np.asarray(states, dtype=np.float64)
    if rows.ndim == 1:
        rows = rows[None, :]
    if rows.ndim != 2 or rows.shape[1] != n:
        raise QueryError(f"a state has {n} numbers ({', '.join(result.scenario.state_names)}); got {rows.shape[-1]}")
    if not np.all(np.isfinite(rows)):
        raise QueryError("state components must be finite numbers")
    # control.py builds on this module, so it is imported here, not at the top.
    from .control import choose_control

    reports = []
    for q in rows.tolist():
        region, steps = classify_state(result, q)
        u = None
        if region == "outside":
            controls = None
        elif region == "reachable":
            assert steps is not None
            controls = control_relation(result, q, steps)
            if controls:
                u = choose_control(result, q, steps, controls).u
        else:
            controls = _whole_u(result)
        reports.append(StateReport(tuple(q), region, steps, controls, u))
    return reports


def read_points_csv(path: str | Path, state_names: Sequence[str]) -> np.ndarray:
    """States from a CSV file with a header naming the state components.

    Raises
    ------
    QueryError
        Naming the file and line when the header or a value is wrong.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise QueryError(f"{path}: cannot read points file: {exc.strerror if isinstance(exc, OSError) else exc}") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise QueryError(f"{path}: empty points file; expected a header line {','.join(state_names)}")
    header = [h.strip() for h in rows[0]]
    if header != list(state_names):
        raise QueryError(f"{path}: line 1: header must be {','.join(state_names)}; got {','.join(header)}")
    points = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue

        def bad(flaw: VectorFlaw) -> QueryError:
            if flaw.kind is Flaw.LENGTH:
                return QueryError(f"{path}: line {lineno}: expected {len(state_names)} values, got {len(row)}")
            if flaw.kind is Flaw.NOT_A_NUMBER:
                return QueryError(f"{path}: line {lineno}: not a number: {','.join(row)}")
            return QueryError(f"{path}: line {lineno}: values must be finite")

        points.append(list(parse_vector(row, len(state_names), bad, text=True)))
    return np.array(points, dtype=np.float64).reshape(-1, len(state_names))
