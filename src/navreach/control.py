"""The reactive controller: Theorem 1's control relation and the robust choice of u.

Section 3 of the paper: for a state q, ``J_q = {k >= 1 : q in R_k}`` and the control
relation (Equation 1) is ``U_{q,k} = {u in U : f(q, u) in R_{k-1}}`` with ``k = min J_q``,
or all of U when J_q is empty.  Every control in the relation solves the task in the
minimum number of steps.  Section 5 picks one of them: the forward acceleration "that
maximizes the distance of the next apex state to the boundary of the relevant R_k set".

The margin of a control u is ``m(u) = dist(f(q, u), boundary of R_{k-1})``, measured in the
scaled coordinates ``z = q / metric`` (component-wise; the scenario's ``metric`` key, since
x is in metres and xdot in metres per second).  The boundary is that of the union R_{k-1}:
a facet shared by two of its pieces is inside the set, not on its boundary.  The margin is
signed (negative outside R_{k-1}), which matters only in float mode for a state that is in
R_k within the containment tolerance but not exactly: its relation is widened by the
tolerance (:func:`navreach.control.control_relation`) and may map only just outside R_{k-1};
the choice is then the control that violates a piece of R_{k-1} least.

How the maximum is found:

* Planar states, scalar control (the hopper, and every 2-D affine scenario with one
  control): exactly.  Along the line ``z(u) = z0 + w u`` the squared distance to a boundary
  segment is piecewise quadratic in u (three pieces: before, along and beyond the
  segment), and ``m`` is the lower envelope of these convex functions.  On a stretch of u
  where one function is the lowest, ``m`` is convex, so its maximum there is at an end of
  the stretch: an end of a relation interval or a crossing of two of the functions.
  navreach solves every crossing in closed form (a quadratic equation per pair of pieces)
  and evaluates ``m`` at all of these candidates, so the optimum is among them; the chosen
  u is within ``ROBUST_TOL`` of it (see :mod:`navreach.tolerances`).
* Other dimensions, or vector controls: a documented lower bound.  The margin maximized is
  the distance to the boundary of the *piece* of R_{k-1} that contains f(q, u) (for a
  point in a convex polytope, the smallest facet slack), a lower bound on the distance to
  the union's boundary and equal to it when R_{k-1} is convex.  Per piece this is a linear
  program, solved with scipy's HiGHS; the optimum holds up to the solver's feasibility
  tolerance (about 1e-7), not to ``ROBUST_TOL``.

Obstacle courses (the last section): a state is a pair (s, q) of a stage and an apex
state (:func:`classify_course_states`), its steps count the strides to the end of the
whole course, and Theorem 1's relation per stage asks for ``f(q, u)`` in ``R^(s)_{k-1}``,
or ``R^(s+1)_{k-1}`` from a leap state (:func:`course_relation`).  The robust choice
(:func:`choose_course_control`) is the one below, computed by the same code given that
target union; for a course of one obstacle every answer is the one-obstacle answer.

Ties: of the candidate controls whose margin is within ``ROBUST_TOL / 2`` of the best,
navreach takes the one closest to 0 and, of two as close, the smaller.  The candidates
include u = 0 and both ends of any stretch of u on which the margin stays at its maximum,
so for exact ties this is the maximizer closest to 0.  For vector controls: the smallest
1-norm among the controls within ``ROBUST_TOL / 2`` of the LP optimum, as the solver
returns it.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np

from .choices import Region, choice_values
from .errors import OptionError, QueryError
from .geometry import Polytope, Union, to_rational
from .geometry.envelope import envelope_candidates, envelope_distances
from .geometry.planar import exposed_edges, segment_distances, unit_rows
from .geometry.polytope import exact_slack_signs
from .result import CourseResult, ReachResult
from .tolerances import ROBUST_TOL, SHARED_FACET_TOL

__all__ = [
    "REGIONS",
    "COURSE_REGIONS",
    "Classification",
    "ControlChoice",
    "ControlChoices",
    "CourseClassification",
    "CourseState",
    "all_controls",
    "boundary_distance",
    "boundary_segments",
    "choose_control",
    "choose_controls",
    "choose_course_control",
    "choose_course_controls",
    "classify_course_state",
    "classify_course_states",
    "classify_state",
    "classify_states",
    "control_relation",
    "control_relations",
    "course_boundary_distance",
    "course_boundary_segments",
    "course_relation",
    "course_relations",
    "course_target_distance",
    "course_stages",
    "planar_choices",
    "robust_control",
    "robust_course_control",
]

#: The regions a state of a one-obstacle result can be in, in the order they are decided.
REGIONS = tuple(name for name in choice_values(Region) if name != Region.DEADLOCK)

#: The regions a state of an obstacle course can be in: those of :data:`REGIONS` and
#: ``deadlock`` (a state of ``DL_s``), decided after ``reachable``.
COURSE_REGIONS = choice_values(Region)

#: States classified together by :func:`classify_states`: the memory of one set's rows
#: against a chunk is rows x CLASSIFY_CHUNK floats (a few MB), whatever the batch.
CLASSIFY_CHUNK = 8192


@dataclass(frozen=True)
class ControlChoice:
    """The robust choice of u for one state.

    Attributes
    ----------
    u
        The chosen control: a float for a scalar control, a tuple of floats otherwise.
    k
        ``min J_q``: f(q, u) lies in R_{k-1}.
    margin
        The distance of f(q, u) to the boundary of R_{k-1} in the scaled coordinates
        ``z = q / metric``: to the boundary of the union for planar states, to the boundary
        of the piece containing it otherwise (a lower bound).  Negative only for a state
        in R_k within the float tolerance alone (see the module docstring).
    relation
        ``U_{q,k}`` as :func:`control_relation` gives it.
    """

    u: Any
    k: int
    margin: float
    relation: list


# --------------------------------------------------------------------------------------
# Classification: J_q and min J_q
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Classification:
    """The regions and steps of a batch of states (see :func:`classify_states`).

    Attributes
    ----------
    regions
        One of :data:`REGIONS` per state, as a numpy array of strings.
    steps
        ``min J_q`` for reachable states, 0 in G, -1 where it is not defined.
    """

    regions: np.ndarray
    steps: np.ndarray

    def __len__(self) -> int:
        return len(self.regions)

    def __getitem__(self, i: int) -> tuple[str, int | None]:
        """``(region, steps)`` of state *i*, with None where steps is not defined."""
        steps = int(self.steps[i])
        return str(self.regions[i]), (steps if steps >= 0 else None)


def classify_states(result: ReachResult, states: Any) -> Classification:
    """The region and ``min J_q`` of every state (row of *states*), all at once.

    A state is ``outside`` (not in D), ``goal`` (in G, steps 0), ``obstacle`` (in O),
    ``reachable`` (steps ``= min J_q``, the least k >= 1 with q in R_k) or ``lost``
    (in D, in none of the others), decided in that order.  Each set is tested against
    every undecided state in one product of all its pieces' halfspace rows; in exact mode
    the signs near a boundary are decided in rationals (the float states stand for the
    rationals they are).

    Raises
    ------
    QueryError
        When a state has the wrong number of components or a non-finite one.
    """
    n = result.problem.system.n
    X = np.asarray(states, dtype=np.float64)
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != n:
        raise QueryError(f"a state has {n} numbers ({', '.join(result.scenario.state_names)}); got {X.shape[-1]}")
    if not np.all(np.isfinite(X)):
        raise QueryError("state components must be finite numbers")
    pb = result.problem
    tests = [("G", pb.goal, "goal", 0), ("O", pb.obstacle, "obstacle", -1)] + [
        (f"R{k}", Rk, "reachable", k) for k, Rk in enumerate(result.R[1:], start=1)
    ]
    regions, steps, _ = _classify_in_order(result, X, tests)
    return Classification(regions, steps)


def _distinct(values: np.ndarray) -> list:
    """The distinct entries of *values* (rows, for a 2-D array) in increasing order, as
    Python numbers: ``np.unique(values, axis=0).tolist()`` without the import of numpy.ma
    that np.unique makes (a tenth of a one-state query's start)."""
    rows = values.tolist()
    return sorted(set(map(tuple, rows)) if values.ndim == 2 else set(rows))


def _classify_in_order(result: ReachResult | CourseResult, X: np.ndarray, tests: Sequence[tuple[Hashable, Any, str, int]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(regions, steps, which test)`` of the states *X* (rows): ``outside`` when not in D,
    else the region and steps of the first of *tests* (``(cache name, union, region,
    steps)``) whose union holds the state, else ``lost``; which test is -1 for none."""
    regions = np.full(len(X), "lost", dtype="<U9")
    steps = np.full(len(X), -1, dtype=np.int64)
    which = np.full(len(X), -1, dtype=np.int64)
    XT = np.ascontiguousarray(X.T)  # components in rows: each product below is A @ XT
    inside = _members(result, "D", result.problem.domain, XT)
    regions[~inside] = "outside"
    open_ = np.flatnonzero(inside)
    for index, (name, union, region, k) in enumerate(tests):
        if len(open_) == 0:
            break
        hit = _members(result, name, union, XT[:, open_])
        regions[open_[hit]] = region
        steps[open_[hit]] = k
        which[open_[hit]] = index
        open_ = open_[~hit]
    return regions, steps, which


def classify_state(result: ReachResult, q: Sequence[float]) -> tuple[str, int | None]:
    """``(region, steps)`` of the state *q*: :func:`classify_states` of one state."""
    return classify_states(result, np.asarray(q, dtype=np.float64)[None, :])[0]


def _members(result: ReachResult | CourseResult, name: Hashable, union: Any, XT: np.ndarray) -> np.ndarray:
    """Whether each column of *XT* (a state) lies in the union (closed pieces; float mode:
    within ``CONTAINS_TOL`` of one, as :meth:`Polytope.contains_points` decides).

    The rows of all pieces are stacked once per result and set (*name* keys the cache).
    """
    key = ("rows", name)
    stacked = result.cache.get(key)
    if stacked is None:
        stacked = result.cache[key] = _stack_rows(union)
    A, b, A_float, b_float, starts, whole = stacked
    count = XT.shape[1]
    if whole:
        return np.ones(count, dtype=bool)
    if len(starts) == 0 or count == 0:
        return np.zeros(count, dtype=bool)
    if result.problem.arith.exact:
        signs = exact_slack_signs(A, b, XT.T, A_float, b_float, lambda row: np.array([to_rational(v) for v in row], dtype=object))
        return np.any(np.minimum.reduceat(signs, starts, axis=0) >= 0, axis=0)
    # A x - b <= tol is b - A x >= -tol with the sign flipped, exactly: the same decision.
    # The sum over the components is written out (the same operations for one state or a
    # million, unlike a matrix product); states go in chunks to bound the memory.
    tol = result.problem.arith.contains_tol
    inside = np.zeros(count, dtype=bool)
    ends = [*starts[1:], len(b_float)]
    for lo in range(0, count, CLASSIFY_CHUNK):
        part = XT[:, lo : lo + CLASSIFY_CHUNK]
        excess = A_float[:, :1] * part[0]
        for j in range(1, part.shape[0]):
            excess += A_float[:, j : j + 1] * part[j]
        excess -= b_float[:, None]
        hit = inside[lo : lo + CLASSIFY_CHUNK]
        for first, end in zip(starts, ends):
            hit |= excess[first:end].max(axis=0) <= tol
    return inside


def _stack_rows(union: Any) -> tuple:
    """``(A, b, A as floats, b as floats, first row of each piece, whether a piece is everything)``.

    *union* is a :class:`~navreach.geometry.Union` or a single polytope (the domain D).
    """
    pieces = list(union.pieces) if hasattr(union, "pieces") else [union]
    if any(len(p.b) == 0 for p in pieces):
        return None, None, None, None, np.zeros(0, dtype=np.intp), True
    if not pieces:
        return None, None, None, None, np.zeros(0, dtype=np.intp), False
    A = np.concatenate([p.A for p in pieces])
    b = np.concatenate([p.b for p in pieces])
    starts = np.cumsum([0] + [len(p.b) for p in pieces[:-1]]).astype(np.intp)
    return A, b, A.astype(np.float64), b.astype(np.float64), starts, False


# --------------------------------------------------------------------------------------
# Theorem 1's control relation
# --------------------------------------------------------------------------------------


def all_controls(result: ReachResult | CourseResult) -> list:
    """U itself in the relation's format: ``[[lo, hi]]`` or ``[{"A", "b"}]``."""
    U = result.problem.controls
    if U.dim == 1:
        V = U.vertices.astype(np.float64)
        return [[float(V.min()), float(V.max())]]
    return [_polytope_json(U)]


def _polytope_json(p: Polytope) -> dict:
    return {"A": p.A.astype(np.float64).tolist(), "b": p.b.astype(np.float64).tolist()}


@overload
def control_relation(result: ReachResult, q: Sequence[float], k: int) -> tuple[int, list]: ...
@overload
def control_relation(result: ReachResult, q: Sequence[float], k: None = None) -> tuple[int | None, list | None]: ...


def control_relation(result: ReachResult, q: Sequence[float], k: int | None = None) -> tuple[int | None, list | None]:
    """Equation 1: ``(k, U_{q,k})`` with ``k = min J_q``, or ``(None, U)`` when J_q is empty.

    Parameters
    ----------
    result
        The computed sets.
    q
        The state, one number per component.
    k
        ``min J_q`` when the caller has classified q already (k >= 1); the relation
        ``U_{q,k} = {u in U : f(q, u) in targets[k-1]}`` is then computed without
        classifying q again.

    Returns
    -------
    tuple
        ``k`` (None when J_q is empty) and the relation: sorted disjoint intervals
        ``[lo, hi]`` for a scalar control, polytopes ``{"A", "b"}`` (meaning ``A u <= b``)
        for a vector control.  For a state outside D the relation is None (Theorem 1 is
        about states in D).

    Notes
    -----
    For each piece ``H x <= h`` of R_{k-1} (robust: of E_{k-1}) the admissible controls are
    ``(H B) u <= h - H (A q + c)``: an interval for a scalar u, a polytope otherwise.  Float
    mode widens each row by half the containment tolerance, so that every reported
    control, the interval ends included, maps within ``CONTAINS_TOL`` of R_{k-1} despite
    rounding.  A state that is in R_k only within the tolerance can have an empty relation
    at that width; it then gets the relation widened by the full tolerance (scaled by the
    size of the map), the controls that reach R_{k-1} up to the tolerance.
    """
    if k is None:
        region, k = classify_state(result, q)
        if region == "outside":
            return None, None
        if region != "reachable":
            return None, all_controls(result)
    assert k is not None and k >= 1
    return k, _relation_into(result, q, result.targets[k - 1])


def _relation_into(result: ReachResult | CourseResult, q: Sequence[float], target: Union) -> list:
    """``{u in U : f(q, u) in target}``, widened in float mode as :func:`control_relation`
    says (half the tolerance, then the full tolerance scaled by the map when that is empty)."""
    if result.problem.arith.exact:
        return _relation(result, q, target, 0)
    tol = result.problem.arith.contains_tol
    controls = _relation(result, q, target, tol / 2)
    if not controls:
        scale = 1.0 + float(np.abs(result.problem.system.A.astype(np.float64)).sum(axis=1).max())
        controls = _relation(result, q, target, tol * scale)
    return controls


def _state(result: ReachResult | CourseResult, q: Sequence[float]) -> np.ndarray:
    """*q* in the result's number type (exact: the rationals the floats stand for)."""
    if result.problem.arith.exact:
        out = np.empty(len(q), dtype=object)
        out[:] = [to_rational(v) for v in q]
        return out
    return np.asarray(q, dtype=np.float64)


def _relation(result: ReachResult | CourseResult, q: Sequence[float], target: Union, widen: float) -> list:
    """``{u in U : f(q, u) in target}`` with every row of *target* widened by *widen*."""
    pb = result.problem
    arith = pb.arith
    x = _state(result, q)
    base = _apply_rows(pb.system.A, x)[:, 0] + pb.system.c
    U = pb.controls
    pieces = []
    for piece in target.pieces:
        coef = piece.A.dot(pb.system.B)
        rhs = piece.b - _apply_rows(piece.A, base)[:, 0] + widen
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


# --------------------------------------------------------------------------------------
# The robust choice of Section 5
# --------------------------------------------------------------------------------------


def robust_control(result: ReachResult, q: Sequence[float]) -> ControlChoice:
    """The control of the relation that keeps f(q, u) farthest inside R_{k-1}.

    See the module docstring for the margin, how it is maximized, and the tie rule.

    Raises
    ------
    QueryError
        When q is not a reachable state (the relation is then all of U, or undefined, and
        there is no R_{k-1} to stay inside), or when no control maps q into R_{k-1}.
    """
    region, steps = classify_state(result, q)
    if region != "reachable":
        raise QueryError(f"no robust control for a state in region {region!r}: it needs a reachable state (in some R_k)")
    assert steps is not None
    return choose_control(result, q, steps, control_relation(result, q, steps)[1])


def choose_control(result: ReachResult, q: Sequence[float], k: int, relation: list) -> ControlChoice:
    """The robust choice for a state q with ``min J_q = k``, given its relation ``U_{q,k}``.

    :func:`robust_control` without the classification, for callers that already have
    *k* and the relation (``navreach query``, :func:`navreach.simulate.simulate`).

    Raises
    ------
    QueryError
        When the relation is empty.
    """
    if not relation:
        raise QueryError(f"no control maps {list(q)} into R_{k - 1}: it lies on the boundary of R_{k} within rounding")
    return _choose_into(result, q, k, _family_target(result, k - 1, "targets"), relation)


@dataclass(frozen=True)
class _Target:
    """A set f(q, u) must land in: the union, the key of its boundary in ``result.cache``
    and its name for messages (``R_3``, ``R^(1)_3``)."""

    union: Union
    key: tuple[Hashable, ...]
    label: str


def _family_target(result: ReachResult, k: int, sets: str) -> _Target:
    """Member k of the family *sets* of a one-obstacle result (see :func:`boundary_distance`)."""
    name, unions = _family(result, sets)
    return _Target(unions[k], (k, name), f"R_{k}")


def _choose_into(result: ReachResult | CourseResult, q: Sequence[float], k: int, target: _Target, relation: list) -> ControlChoice:
    """The robust choice of u in *relation* (nonempty) for f(q, u) in *target*: the
    largest distance of f(q, u) to the boundary of the target (module docstring)."""
    pb = result.problem
    if pb.system.m == 1 and pb.system.n == 2:
        u, margin = _planar_choice(result, q, target, relation)
        return ControlChoice(float(u), k, float(margin), relation)
    u_vec = _piece_choice(result, q, target)
    y = _next_state(result, q, u_vec)
    margin = float(_distance_to(result, target, y[None, :])[0])
    chosen: Any = float(u_vec[0]) if pb.system.m == 1 else tuple(float(v) for v in u_vec)
    return ControlChoice(chosen, k, margin, relation)


# --------------------------------------------------------------------------------------
# The boundary of a union of planar pieces
# --------------------------------------------------------------------------------------

#: The families of sets whose boundary :func:`boundary_distance` measures.
_SET_FAMILIES = ("targets", "R")


def _family(result: ReachResult, sets: str) -> tuple[str, list]:
    """``(cache name, list of unions)`` of the family *sets* (see :func:`boundary_distance`).

    For a nominal result the two families are the same list, and share one cache entry.
    """
    if sets not in _SET_FAMILIES:
        raise OptionError(f"sets must be one of {_SET_FAMILIES}, got {sets!r}")
    if sets == "R" and result.robust:
        return "R", result.R
    return "targets", result.targets


def boundary_segments(result: ReachResult, k: int, sets: str = "targets") -> np.ndarray:
    """The boundary of a planar union as segments, shape ``(N, 2, 2)``, in state coordinates.

    The union is ``result.targets[k]`` (where f(q, u) must land from a state whose steps
    are k + 1: R_k, or E_k for a robust result) or, with ``sets="R"``, ``result.R[k]``
    (R_k, or the cumulative C_k for a robust result).

    Each piece's edges minus the parts that coincide with an oppositely oriented edge of
    another piece (the pieces are interior-disjoint and their vertices counter-clockwise,
    so such a part has the set on both sides).  Two edges coincide when the other's ends
    lie within ``SHARED_FACET_TOL`` of the line; leftover bits shorter than that are
    dropped (:func:`navreach.geometry.planar.exposed_edges`).  Only for planar states;
    computed once per result, k and family, and kept in ``result.cache``.
    """
    if result.problem.system.n != 2:
        raise OptionError("boundary_segments is for planar states (n = 2)")
    return _boundary_of(result, _family_target(result, k, sets))


def _boundary_of(result: ReachResult | CourseResult, target: _Target) -> np.ndarray:
    """The boundary segments of a planar target (see :func:`boundary_segments`), cached."""
    key = ("boundary", *target.key)
    segments = result.cache.get(key)
    if segments is None:
        segments = result.cache[key] = exposed_edges([p.vertices.astype(np.float64) for p in target.union.pieces], SHARED_FACET_TOL)
    return segments


def _metric(result: ReachResult | CourseResult) -> np.ndarray:
    return np.asarray(result.scenario.metric, dtype=np.float64)


def boundary_distance(result: ReachResult, k: int, points: Any, sets: str = "targets") -> np.ndarray:
    """The signed distance of each point (row) to the boundary of a set, in ``z = q / metric``.

    The set S is ``result.targets[k]`` by default: R_k, or for a robust result
    ``E_k = C_k (-) W``, where the controller makes f(q, u) land (the margin of the
    robust choice).  With ``sets="R"`` it is ``result.R[k]`` itself: R_k, or the
    cumulative C_k of a robust result, where the disturbed next state must lie (what
    ``navreach simulate --noise-mode adversarial`` measures).  For a nominal result the
    two are the same set.

    Positive inside S, negative outside.  For planar states the boundary is that of the
    union S (see :func:`boundary_segments`) and the value is exact.  Otherwise it is the
    largest over the pieces of S of the smallest facet slack: inside, the distance to the
    boundary of the piece containing the point (a lower bound on the distance to the
    union's boundary); outside, a negative number.
    """
    return _distance_to(result, _family_target(result, k, sets), points)


def _distance_to(result: ReachResult | CourseResult, target: _Target, points: Any) -> np.ndarray:
    """The signed distance of each point to the boundary of *target* (:func:`boundary_distance`)."""
    X = np.asarray(points, dtype=np.float64).reshape(-1, result.problem.system.n)
    metric = _metric(result)
    if result.problem.system.n == 2:
        seg = _boundary_of(result, target) / metric
        d = segment_distances(X / metric, seg[:, 0], seg[:, 1]).min(axis=1, initial=math.inf)
        return np.where(_inside(target.union.pieces, X, d), d, -d)
    best = np.full(len(X), -math.inf)
    for piece in target.union.pieces:
        H, h = unit_rows(piece.A, piece.b, metric)
        slack = (h[None, :] - (X / metric) @ H.T).min(axis=1)
        best = np.maximum(best, slack)
    return best


def _inside(pieces: Sequence[Any], X: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Whether each point lies in the union of *pieces*, without a tolerance at its boundary.

    Near the boundary (within ``SHARED_FACET_TOL``, by *d*) a point must lie in a closed
    piece exactly; elsewhere within ``SHARED_FACET_TOL`` of one, which takes in the
    rounding gaps along facets that two pieces share.
    """
    strict = np.zeros(len(X), dtype=bool)
    loose = np.zeros(len(X), dtype=bool)
    for p in pieces:
        strict |= p.contains_points(X, tol=0.0)
        loose |= p.contains_points(X, tol=SHARED_FACET_TOL)
    return strict | (loose & (d > SHARED_FACET_TOL))


# --------------------------------------------------------------------------------------
# Planar states, scalar control: the exact maximum of the lower envelope
# --------------------------------------------------------------------------------------


def _planar_choice(result: ReachResult | CourseResult, q: Sequence[float], target: _Target, relation: list) -> tuple[Any, float]:
    """The planar robust choice of one state: :func:`planar_choices` of a batch of one."""
    u, margin = _planar_choices_into(result, np.asarray([q], dtype=np.float64), target, [relation])
    return float(u[0]), float(margin[0])


# --------------------------------------------------------------------------------------
# Other dimensions or vector controls: the distance to the boundary of one piece, by LP
# --------------------------------------------------------------------------------------


def _next_state(result: ReachResult | CourseResult, q: Sequence[float], u: Any) -> np.ndarray:
    system = result.problem.system
    A, B, c = (x.astype(np.float64) for x in (system.A, system.B, system.c))
    return A @ np.asarray(q, dtype=np.float64) + B @ np.asarray(u, dtype=np.float64) + c


def _piece_choice(result: ReachResult | CourseResult, q: Sequence[float], target: _Target) -> np.ndarray:
    """The u maximizing the smallest facet slack of f(q, u) in some piece of the target.

    Two LPs per piece of R_{k-1}, in the variables (u, t): maximize t subject to
    ``H' z(u) + t <= h'`` and ``u in U``; then, with ``t >= t* - ROBUST_TOL / 2``,
    minimize the 1-norm of u (the tie rule).  The best piece wins; ties between pieces go
    to the smaller 1-norm, then to the lexicographically smaller u.
    """
    from scipy.optimize import linprog

    pb = result.problem
    system = pb.system
    metric = _metric(result)
    A, B, c = (x.astype(np.float64) for x in (system.A, system.B, system.c))
    z0 = (A @ np.asarray(q, dtype=np.float64) + c) / metric
    W = B / metric[:, None]
    m = system.m
    UA, Ub = pb.controls.A.astype(np.float64), pb.controls.b.astype(np.float64)
    found: list[tuple[float, np.ndarray]] = []
    for piece in target.union.pieces:
        H, h = unit_rows(piece.A, piece.b, metric)
        # Variables (u, t): H W u + t <= h - H z0 and U_A u <= U_b; maximize t.
        G = np.vstack([np.hstack([H @ W, np.ones((len(H), 1))]), np.hstack([UA, np.zeros((len(UA), 1))])])
        g = np.concatenate([h - H @ z0, Ub])
        first = linprog(np.r_[np.zeros(m), -1.0], A_ub=G, b_ub=g, bounds=[(None, None)] * (m + 1), method="highs")
        if first.status != 0:
            continue
        t_star = -float(first.fun)
        # Variables (u, s): minimize sum(s) with -s <= u <= s, keeping t >= t* - ROBUST_TOL / 2.
        G2 = np.vstack(
            [
                np.hstack([H @ W, np.zeros((len(H), m))]),
                np.hstack([UA, np.zeros((len(UA), m))]),
                np.hstack([np.eye(m), -np.eye(m)]),
                np.hstack([-np.eye(m), -np.eye(m)]),
            ]
        )
        g2 = np.concatenate([h - H @ z0 - (t_star - ROBUST_TOL / 2), Ub, np.zeros(2 * m)])
        second = linprog(np.r_[np.zeros(m), np.ones(m)], A_ub=G2, b_ub=g2, bounds=[(None, None)] * (2 * m), method="highs")
        found.append((t_star, second.x[:m] if second.status == 0 else first.x[:m]))
    if not found:
        raise QueryError(f"no control maps {list(q)} into {target.label}")
    top = max(t for t, _ in found)
    ties = [(float(np.abs(u).sum()), tuple(float(v) for v in u)) for t, u in found if t >= top - ROBUST_TOL / 2]
    return np.array(min(ties)[1])


# --------------------------------------------------------------------------------------
# Obstacle courses: classification, relation and robust choice stage by stage
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CourseState:
    """Where one state of stage s of a course lies (see :func:`classify_course_states`).

    Attributes
    ----------
    stage
        s, as given.
    region
        One of :data:`COURSE_REGIONS`.
    steps
        The fewest strides to finish the whole course (``min J``: the least k with q in
        ``R^(s)_k``); 0 in the goal of the last stage; None where it is not defined.
    next_stage
        The stage of the next apex: ``s + 1`` for a leap state (q in ``L_s``; n when the
        leap finishes the course), s otherwise.
    hit
        For an ``obstacle`` state, the index (from 0, in ``task.obstacles``) of the
        obstacle whose set holds it: ``s`` for ``O_{s+1}``, ``s - 1`` for ``B_s`` (back
        over, or into, the obstacle just crossed); None otherwise.
    """

    stage: int
    region: str
    steps: int | None
    next_stage: int
    hit: int | None

    @property
    def leap(self) -> bool:
        """Whether the state is a leap state: its stride crosses obstacle s+1."""
        return self.next_stage > self.stage


@dataclass(frozen=True)
class CourseClassification:
    """The regions, steps and next stages of a batch of states of a course.

    Attributes
    ----------
    stages
        The stage of each state, as given.
    regions
        One of :data:`COURSE_REGIONS` per state.
    steps
        As :attr:`CourseState.steps`, with -1 where it is not defined.
    next_stages
        As :attr:`CourseState.next_stage`.
    hits
        As :attr:`CourseState.hit`, with -1 where it is not defined.
    """

    stages: np.ndarray
    regions: np.ndarray
    steps: np.ndarray
    next_stages: np.ndarray
    hits: np.ndarray

    def __len__(self) -> int:
        return len(self.regions)

    def __getitem__(self, i: int) -> CourseState:
        steps, hit = int(self.steps[i]), int(self.hits[i])
        return CourseState(int(self.stages[i]), str(self.regions[i]), steps if steps >= 0 else None, int(self.next_stages[i]), hit if hit >= 0 else None)


def course_stages(result: CourseResult, stages: Any, count: int) -> np.ndarray:
    """The stage of each of *count* states: one integer for all, or one per state.

    Raises
    ------
    QueryError
        For a stage that is not an integer from 0 to n-1.
    """
    n = len(result.problem.stages)
    S = np.asarray(stages)
    if S.ndim == 0:
        S = np.full(count, S)
    if S.shape != (count,):
        raise QueryError(f"one stage per state: got {S.size} stages for {count} states")
    if S.dtype.kind == "f" and np.all(np.isfinite(S)) and np.all(S == np.round(S)):
        S = S.astype(np.int64)
    if S.dtype.kind not in "iu" or S.dtype == bool:
        raise QueryError(f"a stage is an integer from 0 to {n - 1}")
    bad = np.flatnonzero((S < 0) | (S >= n))
    if len(bad):
        raise QueryError(f"stage {int(S[bad[0]])} is out of range: this course of {n} obstacles has stages 0 to {n - 1}")
    return S.astype(np.int64)


def classify_course_states(result: CourseResult, stages: Any, states: Any) -> CourseClassification:
    """The region, strides to finish and next stage of every (stage, state) pair.

    A state of stage s is ``outside`` (not in D), ``goal`` (last stage only: in its leap
    set ``L_{n-1}``, the course is finished, steps 0), ``obstacle`` (in ``A_s``),
    ``reachable`` (in ``R^(s)_k`` for some k >= 1; steps the least such k), ``deadlock``
    (in ``DL_s``: obstacle s+1 can be crossed, the course not finished) or ``lost``,
    decided in that order as :func:`classify_states` decides them.  Its next stage is
    ``s + 1`` when it lies in ``L_s``, whatever its region.  For a course of one obstacle
    the regions and steps are those of :func:`classify_states` on the same scenario
    without ``task.obstacles``.

    Parameters
    ----------
    result
        The course's sets.
    stages
        The stage of each state: one integer for all, or one per state.
    states
        The states, one per row.

    Raises
    ------
    QueryError
        For a state with the wrong number of components or a non-finite one, or a stage
        out of range.
    """
    n = result.problem.system.n
    X = np.asarray(states, dtype=np.float64)
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != n:
        raise QueryError(f"a state has {n} numbers ({', '.join(result.scenario.state_names)}); got {X.shape[-1]}")
    if not np.all(np.isfinite(X)):
        raise QueryError("state components must be finite numbers")
    S = course_stages(result, stages, len(X))
    last = len(result.problem.stages) - 1
    regions = np.full(len(X), "lost", dtype="<U9")
    steps = np.full(len(X), -1, dtype=np.int64)
    next_stages = S.copy()
    hits = np.full(len(X), -1, dtype=np.int64)
    for s in _distinct(S):
        rows = np.flatnonzero(S == s)
        stage = result.stages[s]
        tests: list[tuple[Hashable, Any, str, int]] = []
        if s == last:
            tests.append((("course", s, "L"), stage.leap, "goal", 0))
        tests += [(("course", s, "O"), stage.obstacle, "obstacle", -1), (("course", s, "B"), stage.back, "obstacle", -1)]
        tests += [(("course", s, "R", k), Rk, "reachable", k) for k, Rk in enumerate(stage.R[1:], start=1)]
        tests.append((("course", s, "DL"), stage.deadlock, "deadlock", -1))
        regions[rows], steps[rows], which = _classify_in_order(result, X[rows], tests)
        first_obstacle = 1 if s == last else 0
        hits[rows[which == first_obstacle]] = s
        hits[rows[which == first_obstacle + 1]] = s - 1
        XT = np.ascontiguousarray(X[rows].T)
        inside = regions[rows] != "outside"
        leap = np.zeros(len(rows), dtype=bool)
        leap[inside] = _members(result, ("course", s, "L"), stage.leap, XT[:, inside])
        next_stages[rows[leap]] = s + 1
    return CourseClassification(S, regions, steps, next_stages, hits)


def classify_course_state(result: CourseResult, stage: int, q: Sequence[float]) -> CourseState:
    """:func:`classify_course_states` of one state of stage *stage*."""
    return classify_course_states(result, stage, np.asarray(q, dtype=np.float64)[None, :])[0]


def _course_target(result: CourseResult, s: int, k: int, leap: bool) -> _Target:
    """Theorem 1's target per stage (:meth:`navreach.result.CourseResult.target`) with its cache key."""
    into = s + 1 if leap and s + 1 < len(result.problem.stages) else s
    if result.robust:
        # E^(into)_{k-1} = C^(into)_{k-1} (-) W: another set than R (the C), another cache key.
        return _Target(result.target(s, k, leap), ("course-E", into, k - 1), f"E^({into})_{k - 1}")
    return _Target(result.target(s, k, leap), ("course", into, k - 1), f"R^({into})_{k - 1}")


def course_relation(result: CourseResult, s: int, q: Sequence[float], k: int, leap: bool) -> tuple[list, bool]:
    """Theorem 1's relation per stage for a state q of stage s with ``min J = k >= 1``.

    ``U_{(s,q),k} = {u in U : f(q, u) in R^(s)_{k-1}}``, or ``R^(s+1)_{k-1}`` when q is a
    leap state (*leap*), in the format of :func:`control_relation` and widened as it is
    in float mode.

    Returns
    -------
    tuple
        The relation and whether its target is the next stage's.  A state within the
        float tolerance of the boundary of ``L_s`` may be in ``R^(s)_k`` by the part of
        the recursion it is not classified by; when the relation of the part it is
        classified by is empty, that of the other part is returned (and the flag says
        which).
    """
    if k < 1:
        raise QueryError(f"k = {k}: a state of P_0 has finished the course and needs no control")
    controls = _relation_into(result, q, _course_target(result, s, k, leap).union)
    if not controls and s + 1 < len(result.problem.stages) and not result.problem.arith.exact:
        other = _relation_into(result, q, _course_target(result, s, k, not leap).union)
        if other:
            return other, not leap
    return controls, leap


def choose_course_control(result: CourseResult, s: int, q: Sequence[float], k: int, leap: bool, relation: list) -> ControlChoice:
    """The robust choice for a state q of stage s with ``min J = k``, given its relation.

    The control of *relation* whose next state ``f(q, u)`` is farthest from the boundary
    of the stage's target (``R^(s)_{k-1}``, or ``R^(s+1)_{k-1}`` for a leap), by the same
    rule and code as :func:`choose_control` for one obstacle.

    Raises
    ------
    QueryError
        When the relation is empty.
    """
    target = _course_target(result, s, k, leap)
    if not relation:
        raise QueryError(f"no control maps {list(q)} of stage {s} into {target.label}: it lies on the boundary of R^({s})_{k} within rounding")
    return _choose_into(result, q, k, target, relation)


def robust_course_control(result: CourseResult, s: int, q: Sequence[float]) -> ControlChoice:
    """The robust control of a state q of stage s (:func:`robust_control` for a course).

    Raises
    ------
    QueryError
        When (s, q) is not a reachable state, or no control maps it into its target.
    """
    state = classify_course_state(result, s, q)
    if state.region != "reachable":
        raise QueryError(f"no robust control for a state in region {state.region!r}: it needs a reachable state (in some R^({s})_k)")
    assert state.steps is not None
    relation, leap = course_relation(result, s, q, state.steps, state.leap)
    return choose_course_control(result, s, q, state.steps, leap, relation)


def course_target_distance(result: CourseResult, s: int, k: int, leap: bool, points: Any) -> np.ndarray:
    """The signed distance of each point to the boundary of the target of a state of
    stage s with ``min J = k`` (``R^(s)_{k-1}``, ``R^(s+1)_{k-1}`` from a leap state;
    robust: the E sets), where the robust choice keeps its margin."""
    return _distance_to(result, _course_target(result, s, k, leap), points)


def course_boundary_distance(result: CourseResult, s: int, j: int, points: Any) -> np.ndarray:
    """The signed distance of each point to the boundary of ``R^(s)_j`` (robust: the
    cumulative ``C^(s)_j``), as :func:`boundary_distance` with ``sets="R"``."""
    return _distance_to(result, _Target(result.stages[s].R[j], ("course", s, j), f"R^({s})_{j}"), points)


def course_boundary_segments(result: CourseResult, s: int, j: int) -> np.ndarray:
    """The boundary of the planar union ``R^(s)_j`` as segments (as :func:`boundary_segments`)."""
    if result.problem.system.n != 2:
        raise OptionError("course_boundary_segments is for planar states (n = 2)")
    return _boundary_of(result, _Target(result.stages[s].R[j], ("course", s, j), f"R^({s})_{j}"))


# --------------------------------------------------------------------------------------
# Batches: the relation and the robust choice of many states at once
#
# The functions above answer one state; these answer a batch with the same numbers, bit
# for bit (the per-state planar choice is the batch of one, and the batch relation does
# the per-state arithmetic element by element).  ``navreach query --points`` uses them.
# --------------------------------------------------------------------------------------

#: States answered together by the batch functions: bounds the memory of the candidate
#: controls (some tens per state) whatever the batch.
BATCH_CHUNK = 4096


def _apply_rows(M: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``M x`` for the columns of *x* (shape ``(n,)`` or ``(n, N)``), shape ``(rows, N)``.

    The sum over the components is written out, in their order: the same operations for
    one state or a million (a matrix product may round differently with the batch's
    shape), in floats or in rationals.
    """
    X = x.reshape(M.shape[1], -1)
    out = M[:, :1] * X[:1]
    for j in range(1, M.shape[1]):
        out = out + M[:, j : j + 1] * X[j : j + 1]
    return out


@dataclass(frozen=True)
class ControlChoices:
    """The robust choices of a batch of states (see :func:`choose_controls`).

    Attributes
    ----------
    u
        Per state: the chosen control (a float for a scalar control, a tuple of floats
        otherwise), or None where the relation is empty.
    margin
        Per state: the margin of the choice as :attr:`ControlChoice.margin`, NaN where
        there is none.
    """

    u: list
    margin: np.ndarray


def control_relations(result: ReachResult, states: Any, steps: Any) -> list[list]:
    """``control_relation(result, q, k)[1]`` of every state (row of *states*), all at once.

    *steps* gives each state's ``k = min J_q >= 1`` (from :func:`classify_states`).  For a
    scalar control every piece ``H x <= h`` of ``targets[k-1]`` gives an interval of u by
    ratio tests over its rows, done for all the states of one k together; the intervals of
    a state are merged as :func:`control_relation` merges them.  Vector controls are
    answered state by state.
    """
    X = np.asarray(states, dtype=np.float64).reshape(-1, result.problem.system.n)
    ks = np.asarray(steps, dtype=np.int64).reshape(-1)
    out: list[list] = [[] for _ in range(len(X))]
    if result.problem.system.m != 1:
        for i, (q, k) in enumerate(zip(X.tolist(), ks.tolist())):
            out[i] = control_relation(result, q, int(k))[1]
        return out
    for k in _distinct(ks):
        group = np.flatnonzero(ks == k)
        for lo in range(0, len(group), BATCH_CHUNK):
            part = group[lo : lo + BATCH_CHUNK]
            for i, relation in zip(part.tolist(), _relations_into(result, X[part], result.targets[int(k) - 1])):
                out[i] = relation
    return out


def _relations_into(result: ReachResult | CourseResult, X: np.ndarray, target: Union) -> list[list]:
    """:func:`_relation_into` of each row of *X* (scalar control): the same widening."""
    if result.problem.arith.exact:
        return _interval_relations(result, X, target, 0)
    tol = result.problem.arith.contains_tol
    relations = _interval_relations(result, X, target, tol / 2)
    empty = [i for i, relation in enumerate(relations) if not relation]
    if empty:
        scale = 1.0 + float(np.abs(result.problem.system.A.astype(np.float64)).sum(axis=1).max())
        for i, relation in zip(empty, _interval_relations(result, X[empty], target, tol * scale)):
            relations[i] = relation
    return relations


def _interval_relations(result: ReachResult | CourseResult, X: np.ndarray, target: Union, widen: float) -> list[list]:
    """:func:`_relation` of each row of *X* (scalar control), the states side by side."""
    pb = result.problem
    if pb.arith.exact:
        XT = np.empty((X.shape[1], len(X)), dtype=object)
        XT[:, :] = [[to_rational(v) for v in column] for column in X.T.tolist()]
    else:
        XT = np.ascontiguousarray(X.T)
    base = _apply_rows(pb.system.A, XT) + pb.system.c[:, None]
    Uv = pb.controls.vertices
    ulo, uhi = min(Uv[:, 0]), max(Uv[:, 0])
    count = len(X)
    found = []  # per piece: (lo, hi, feasible) over the states
    for piece in target.pieces:
        coef = piece.A.dot(pb.system.B)
        rhs = piece.b[:, None] - _apply_rows(piece.A, base) + widen
        lo = np.full(count, ulo, dtype=rhs.dtype)
        hi = np.full(count, uhi, dtype=rhs.dtype)
        feasible = np.ones(count, dtype=bool)
        for a, r in zip(coef[:, 0].tolist(), rhs):
            if a > 0:
                hi = np.minimum(hi, r / a)
            elif a < 0:
                lo = np.maximum(lo, r / a)
            else:
                feasible &= ~(r < 0)
        found.append((lo.tolist(), hi.tolist(), (feasible & (lo <= hi)).tolist()))
    if len(found) == 1:
        lo, hi, ok = found[0]
        return [[[float(lo[i]), float(hi[i])]] if ok[i] else [] for i in range(count)]
    out = []
    for i in range(count):
        intervals = [(lo[i], hi[i]) for lo, hi, ok in found if ok[i]]
        out.append([[float(a), float(b)] for a, b in _merge_intervals(intervals, widen)])
    return out


def choose_controls(result: ReachResult, states: Any, steps: Any, relations: Sequence[list]) -> ControlChoices:
    """:func:`choose_control` of every state (row of *states*), all at once.

    *steps* and *relations* are each state's ``min J_q`` and ``U_{q,k}`` (from
    :func:`classify_states` and :func:`control_relations`).  A state whose relation is
    empty gets no control (None) instead of an error.  Planar states with a scalar
    control are answered together (:func:`planar_choices`), others state by state.
    """
    pb = result.problem
    X = np.asarray(states, dtype=np.float64).reshape(-1, pb.system.n)
    ks = np.asarray(steps, dtype=np.int64).reshape(-1)
    us: list = [None] * len(X)
    margins = np.full(len(X), math.nan)
    todo = np.array([i for i, relation in enumerate(relations) if relation], dtype=np.intp)
    if not (pb.system.m == 1 and pb.system.n == 2):
        for i in todo.tolist():
            choice = choose_control(result, X[i].tolist(), int(ks[i]), relations[i])
            us[i], margins[i] = choice.u, choice.margin
        return ControlChoices(us, margins)
    for k in _distinct(ks[todo]):
        group = todo[ks[todo] == k]
        for lo in range(0, len(group), BATCH_CHUNK):
            part = group[lo : lo + BATCH_CHUNK]
            u, m = planar_choices(result, X[part], int(k), [relations[i] for i in part.tolist()])
            for i, ui in zip(part.tolist(), u.tolist()):
                us[i] = ui
            margins[part] = m
    return ControlChoices(us, margins)


def planar_choices(result: ReachResult, X: np.ndarray, k: int, relations: Sequence[list]) -> tuple[np.ndarray, np.ndarray]:
    """The robust u and its margin for planar states with a scalar control that share k.

    Each state's line ``z(u) = z0 + w u`` (``z = q / metric``) and each interval of its
    non-empty relation make a row of :func:`navreach.geometry.envelope.envelope_candidates`;
    the signed margins at all candidates are evaluated together, and per state the best
    one is kept by the tie rule of the module docstring.  A state whose best candidate is
    not inside R_{k-1} (in R_k within the tolerance only) takes the LP choice of the
    general case, as one state.

    Returns
    -------
    tuple
        ``(u, margin)``, one float per state.
    """
    return _planar_choices_into(result, X, _family_target(result, k - 1, "targets"), relations)


def _planar_choices_into(
    result: ReachResult | CourseResult, X: np.ndarray, target: _Target, relations: Sequence[list]
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`planar_choices` for f(q, u) in *target* (a course stage's set, too)."""
    system = result.problem.system
    A, B, c = (x.astype(np.float64) for x in (system.A, system.B, system.c))
    metric = _metric(result)
    X = np.asarray(X, dtype=np.float64).reshape(-1, 2)
    # z0 = (A q + c) / metric, the products written out (the same for any batch).
    Z0 = np.stack([(A[i, 0] * X[:, 0] + A[i, 1] * X[:, 1] + c[i]) / metric[i] for i in range(2)], axis=1)
    w = B[:, 0] / metric
    seg = _boundary_of(result, target) / metric
    P0, P1 = np.ascontiguousarray(seg[:, 0]), np.ascontiguousarray(seg[:, 1])
    count = [len(relation) for relation in relations]
    state = np.repeat(np.arange(len(X)), count)
    bounds = np.array([iv for relation in relations for iv in relation], dtype=np.float64).reshape(-1, 2)
    cand = envelope_candidates(Z0[state], w, bounds[:, 0], bounds[:, 1], P0, P1)
    owner = state[cand.row]
    Z = np.stack([Z0[owner, 0] + cand.u * w[0], Z0[owner, 1] + cand.u * w[1]], axis=1)
    d = envelope_distances(Z, cand.near[cand.row], P0, P1)
    margins = np.where(_inside_union(result, target.union.pieces, Z * metric, d), d, -d)
    # Per state (candidates are sorted by row, rows by state): the best margin, then the
    # tie rule, the smallest |u| and then u (and margin) among those within ROBUST_TOL / 2.
    first = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
    best = np.maximum.reduceat(margins, first)
    tie = np.flatnonzero(margins >= best[owner] - ROBUST_TOL / 2)
    order = tie[np.lexsort((margins[tie], cand.u[tie], np.abs(cand.u[tie]), owner[tie]))]
    pick = order[np.r_[True, owner[order][1:] != owner[order][:-1]]]
    u, margin = cand.u[pick].copy(), margins[pick].copy()
    for i in np.flatnonzero(best <= 0).tolist():
        # q is in R_k only within the tolerance: no candidate is inside R_{k-1}.  Take the
        # control that violates a piece of R_{k-1} least (the LP of the general case).
        q = X[i].tolist()
        u[i] = float(_piece_choice(result, q, target)[0])
        y = (Z0[i] + u[i] * w) * metric
        margin[i] = float(_distance_to(result, target, y[None, :])[0])
    return u, margin


def _inside_union(result: ReachResult | CourseResult, pieces: Sequence[Any], X: np.ndarray, d: np.ndarray) -> np.ndarray:
    """:func:`_inside` for a batch, with the same result for a point alone or among many.

    Float mode: the slacks of each piece's (unit-norm) rows, written out component by
    component; exact mode: the exact signs (the points stand for their rationals).
    """
    strict = np.zeros(len(X), dtype=bool)
    loose = np.zeros(len(X), dtype=bool)
    for p in pieces:
        if result.problem.arith.exact:
            A_float, b_float = p.A.astype(np.float64), p.b.astype(np.float64)
            signs = exact_slack_signs(p.A, p.b, X, A_float, b_float, lambda row: np.array([to_rational(v) for v in row], dtype=object))
            inside = np.all(signs >= 0, axis=0)
            strict |= inside
            loose |= inside
            continue
        H, h = p.A, p.b
        worst = np.full(len(X), math.inf)
        for r in range(len(h)):
            worst = np.minimum(worst, h[r] - (H[r, 0] * X[:, 0] + H[r, 1] * X[:, 1]))
        strict |= worst >= 0.0
        loose |= worst >= -SHARED_FACET_TOL
    return strict | (loose & (d > SHARED_FACET_TOL))


def course_relations(result: CourseResult, stages: Any, states: Any, steps: Any, leaps: Any) -> tuple[list[list], np.ndarray]:
    """:func:`course_relation` of every state (row of *states*) of a course, all at once.

    *stages*, *steps* and *leaps* give each state's stage s, ``min J = k >= 1`` and
    whether it is a leap state (from :func:`classify_course_states`).  The states that
    share a target (s, k and the leap flag) are answered together, as
    :func:`control_relations` does.

    Returns
    -------
    tuple
        The relations, and per state whether its relation's target is the next stage's
        (the flag :func:`course_relation` returns).
    """
    X = np.asarray(states, dtype=np.float64).reshape(-1, result.problem.system.n)
    S = np.asarray(stages, dtype=np.int64).reshape(-1)
    ks = np.asarray(steps, dtype=np.int64).reshape(-1)
    flags = np.asarray(leaps, dtype=bool).reshape(-1).copy()
    out: list[list] = [[] for _ in range(len(X))]
    if result.problem.system.m != 1:
        for i, (q, s, k, leap) in enumerate(zip(X.tolist(), S.tolist(), ks.tolist(), flags.tolist())):
            out[i], flags[i] = course_relation(result, s, q, k, leap)
        return out, flags
    last = len(result.problem.stages) - 1
    keys = np.stack([S, ks, flags.astype(np.int64)], axis=1)
    for s, k, leap in _distinct(keys):
        group = np.flatnonzero((S == s) & (ks == k) & (flags == bool(leap)))
        for lo in range(0, len(group), BATCH_CHUNK):
            part = group[lo : lo + BATCH_CHUNK]
            relations = _relations_into(result, X[part], _course_target(result, s, k, bool(leap)).union)
            empty = [j for j, relation in enumerate(relations) if not relation]
            if empty and s < last and not result.problem.arith.exact:
                # As course_relation: a state at the rounding boundary of L_s takes the
                # relation into the other part's target when its own is empty.
                other = _relations_into(result, X[part[empty]], _course_target(result, s, k, not leap).union)
                for j, relation in zip(empty, other):
                    if relation:
                        relations[j] = relation
                        flags[part[j]] = not leap
            for i, relation in zip(part.tolist(), relations):
                out[i] = relation
    return out, flags


def choose_course_controls(result: CourseResult, stages: Any, states: Any, steps: Any, leaps: Any, relations: Sequence[list]) -> ControlChoices:
    """:func:`choose_course_control` of every state of a course, all at once.

    The arguments are those of :func:`course_relations` with the flags and relations it
    returns; a state whose relation is empty gets no control (None).
    """
    pb = result.problem
    X = np.asarray(states, dtype=np.float64).reshape(-1, pb.system.n)
    S = np.asarray(stages, dtype=np.int64).reshape(-1)
    ks = np.asarray(steps, dtype=np.int64).reshape(-1)
    flags = np.asarray(leaps, dtype=bool).reshape(-1)
    us: list = [None] * len(X)
    margins = np.full(len(X), math.nan)
    todo = np.array([i for i, relation in enumerate(relations) if relation], dtype=np.intp)
    if not (pb.system.m == 1 and pb.system.n == 2):
        for i in todo.tolist():
            choice = choose_course_control(result, int(S[i]), X[i].tolist(), int(ks[i]), bool(flags[i]), relations[i])
            us[i], margins[i] = choice.u, choice.margin
        return ControlChoices(us, margins)
    if len(todo) == 0:
        return ControlChoices(us, margins)
    keys = np.stack([S[todo], ks[todo], flags[todo].astype(np.int64)], axis=1)
    for s, k, leap in _distinct(keys):
        group = todo[(S[todo] == s) & (ks[todo] == k) & (flags[todo] == bool(leap))]
        target = _course_target(result, s, k, bool(leap))
        for lo in range(0, len(group), BATCH_CHUNK):
            part = group[lo : lo + BATCH_CHUNK]
            u, m = _planar_choices_into(result, X[part], target, [relations[i] for i in part.tolist()])
            for i, ui in zip(part.tolist(), u.tolist()):
                us[i] = ui
            margins[part] = m
    return ControlChoices(us, margins)
