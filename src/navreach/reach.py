"""The R_k recursion of Section 3, the minimum-step partition, and the robust sets.

``R_0 = G`` and ``R_{k+1} = Pre(R_k, U) n D \\ (O u G)``: the states from which a control
sequence first completes the task in exactly ``k`` steps.  ``P_0 = G`` and
``P_k = R_k \\ (R_0 u ... u R_{k-1})``: the states whose minimum number of steps is ``k``.

With a bounded additive disturbance, ``q+ = f(q, u) + w`` with ``w in W``, the robust sets
(the minimum-time sets of Mayne & Schroeder 1997 and Rakovic et al. 2007, the paper's
references 15-17) are cumulative: ``C_0 = G`` and
``C_{k+1} = G u (Pre_W(C_k) n D \\ O)`` with ``Pre_W(S) = Pre(S (-) W)``, the states with
a control whose every disturbed successor lies in S.  From a state of C_k the task is
done within k strides whatever the disturbance.  The robust partition is
``P_k = C_k \\ C_{k-1}`` and the controls of a state in P_k must land in
``E_{k-1} = C_{k-1} (-) W``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from . import tolerances
from .geometry import AffineSystem, Polytope, Union, exact_retries, intersect_unions, merge_new, merge_pieces, pontryagin_difference, preimage_union, subtract
from .problem import NavigationProblem

__all__ = ["ReachSets", "StepReport", "PreimageCache", "reach_sets", "free_space"]


@dataclass(frozen=True)
class StepReport:
    """What one step of the recursion produced (passed to the progress callback).

    ``exact_retries`` counts the float cdd operations of the step that were redone in
    exact arithmetic (see :func:`navreach.geometry.exact_retries`).
    """

    k: int
    R: Union
    P: Union
    seconds: float
    exact_retries: int = 0


@dataclass(eq=True)
class ReachSets:
    """The sets of the discrete navigation problem up to step K.

    Attributes
    ----------
    R
        ``R[k]`` for ``k = 0 .. K``, with ``R[0] = G``.  For robust sets: the cumulative
        ``C_k`` (so the first k with q in ``R[k]`` is the number of steps in both cases).
    P
        The minimum-step partition, ``P[0] = G`` (robust: ``C_k \\ C_{k-1}``).
    fixed_point
        True when the recursion stopped because no new ``R_k`` can appear: ``R_K`` is empty
        or equals an earlier ``R_j`` (then the sequence repeats with period ``K - j``).
        Robust sets only grow, so there ``C_K = C_{K-1}``.
    repeats
        That ``j`` (``None`` when R_K is empty or no fixed point was reached).
    E
        Robust sets only (None otherwise): ``E[k] = C_k (-) W`` for ``k = 0 .. K``, where
        the controls of a state of ``P[k + 1]`` must land.
    """

    R: list[Union]
    P: list[Union]
    fixed_point: bool
    repeats: int | None = None
    step_seconds: list[float] = field(default_factory=list)
    E: list[Union] | None = None

    @property
    def robust(self) -> bool:
        """Whether these are robust sets (with ``E``)."""
        return self.E is not None

    @property
    def K(self) -> int:
        """The number of steps computed."""
        return len(self.R) - 1


def free_space(problem: NavigationProblem) -> list[Polytope]:
    """Interior-disjoint pieces of ``D \\ (O u G)``, where R_k for k >= 1 must lie."""
    return merge_pieces(subtract([problem.domain], list(problem.obstacle.pieces) + list(problem.goal.pieces)))


class PreimageCache:
    """``Pre(X, U) n D`` of every union X asked for, found again by the set X.

    Pre-images depend on f, U and D only, not on the goal or the obstacles, so one cache
    serves every recursion on the same system: the stages of an obstacle course and the
    one-obstacle problems of its deadlock sets, where the same set often comes back (a
    stage that repeats, an obstacle alone whose R_k is a course's R^(s)_j).  A union is
    found again when it is the same set (:meth:`Union.same_set`, a volume screen first) as
    one asked for before, whatever its pieces; its pre-image is then the one computed
    for that earlier union.

    Parameters
    ----------
    system, controls, domain
        f, U and D.
    """

    def __init__(self, system: AffineSystem, controls: Polytope, domain: Polytope) -> None:
        self.system, self.controls, self.domain = system, controls, domain
        self.entries: list[tuple[float, Union, list[Polytope]]] = []
        self.hits = 0

    def find(self, X: Union) -> list[Polytope] | None:
        """The pre-image of a union asked for before that is the same set as *X*, or None."""
        vol = X.volume()
        for old_vol, old, pre in self.entries:
            if abs(old_vol - vol) <= tolerances.VOLUME_SCREEN_TOL * (1.0 + vol) and (old is X or old.same_set(X)):
                return pre
        return None

    def preimage(self, X: Union) -> list[Polytope]:
        """Interior-disjoint pieces of ``Pre(X, U) n D`` (:func:`navreach.geometry.preimage_union`)."""
        pre = self.find(X)
        if pre is not None:
            self.hits += 1
            return pre
        pre = preimage_union(X.pieces, self.system, self.controls, self.domain)
        self.entries.append((X.volume(), X, pre))
        return pre


def _find_repeat(R: list[Union], new: Union) -> int | None:
    """The first j >= 1 with ``R_j = new`` as sets (cheap volume screen first)."""
    vol = new.volume()
    for j in range(1, len(R)):
        old = R[j]
        if abs(old.volume() - vol) > tolerances.VOLUME_SCREEN_TOL * (1.0 + vol):
            continue
        if old.same_set(new):
            return j
    return None


def reach_sets(
    problem: NavigationProblem,
    max_steps: int,
    progress: Callable[[StepReport], None] | None = None,
    preimages: PreimageCache | None = None,
) -> ReachSets:
    """Compute ``R_0 .. R_K`` and ``P_0 .. P_K`` for ``K <= max_steps``.

    Stops early, with ``fixed_point=True``, when ``R_k`` is empty or equals an earlier
    ``R_j``: from then on every ``R_k`` repeats one already computed, so the union of
    the R_k has stopped growing and the partition is complete.

    A problem with a disturbance set W gets the robust sets instead (see the module
    docstring), which stop early when ``C_k = C_{k-1}``.

    Parameters
    ----------
    problem
        The discrete navigation problem.
    max_steps
        K, the largest number of steps to compute.
    progress
        Called once per step with a :class:`StepReport`.
    preimages
        Pre-images already computed on the same f, U and D (nominal sets only): a
        :class:`PreimageCache` that this recursion asks and adds to.  The sets are the
        same with or without it.
    """
    if problem.disturbance is not None:
        return _robust_sets(problem, max_steps, progress)
    arith, n = problem.arith, problem.system.n
    free = free_space(problem)
    R = [problem.goal]
    P = [problem.goal]
    seconds: list[float] = [0.0]
    fixed, repeats = False, None
    for k in range(1, max_steps + 1):
        t0, retries = time.perf_counter(), exact_retries()
        if preimages is None:
            pre = preimage_union(R[-1].pieces, problem.system, problem.controls, problem.domain)
        else:
            pre = preimages.preimage(R[-1])
        # A pre-image that lies clear of O and G keeps its merged pieces whole.
        Rk = Union(merge_new(intersect_unions(pre, free), pre), arith, n)
        # P_k = R_k \ (R_0 u ... u R_{k-1}): subtracting the few large R_j pieces, largest
        # first, fragments less than subtracting the partition built so far.
        earlier = [p for Rj in sorted(R, key=Union.volume, reverse=True) for p in Rj.pieces]
        Pk = Union(merge_new(subtract(list(Rk.pieces), earlier), Rk.pieces), arith, n)
        if Rk.is_empty():
            fixed = True
        else:
            repeats = _find_repeat(R, Rk)
            fixed = repeats is not None
        R.append(Rk)
        P.append(Pk)
        seconds.append(time.perf_counter() - t0)
        if progress is not None:
            progress(StepReport(k, Rk, Pk, seconds[-1], exact_retries() - retries))
        if fixed:
            break
    return ReachSets(R, P, fixed, repeats, seconds)


def _robust_sets(
    problem: NavigationProblem,
    max_steps: int,
    progress: Callable[[StepReport], None] | None,
) -> ReachSets:
    """``C_0 .. C_K``, their partition and ``E_k = C_k (-) W`` (see the module docstring)."""
    arith, n = problem.arith, problem.system.n
    W = problem.disturbance
    assert W is not None
    free = free_space(problem)
    goal = list(problem.goal.pieces)
    C = [problem.goal]
    P = [problem.goal]
    E = [Union(pontryagin_difference(goal, W), arith, n)]
    seconds: list[float] = [0.0]
    fixed = False
    for k in range(1, max_steps + 1):
        t0, retries = time.perf_counter(), exact_retries()
        pre = preimage_union(E[-1].pieces, problem.system, problem.controls, problem.domain, envelope_merge=False)
        # Pre_W(C_{k-1}) n D \ O, without G: G is added whole, so the pieces stay disjoint.
        new = merge_pieces(intersect_unions(pre, free))
        Ck = Union(merge_pieces(goal + new), arith, n)
        Pk = Union(merge_pieces(subtract(new, list(C[-1].pieces))), arith, n)
        # C_k contains C_{k-1} (by induction from C_0 = G within C_1), so nothing new
        # means C_k = C_{k-1}, and every later set repeats it.
        fixed = Pk.is_empty() or Ck.same_set(C[-1])
        C.append(C[-1] if fixed else Ck)
        P.append(Pk)
        E.append(E[-1] if fixed else Union(pontryagin_difference(Ck.pieces, W), arith, n))
        seconds.append(time.perf_counter() - t0)
        if progress is not None:
            progress(StepReport(k, C[-1], Pk, seconds[-1], exact_retries() - retries))
        if fixed:
            break
    return ReachSets(C, P, fixed, (len(C) - 2) if fixed else None, seconds, E)
