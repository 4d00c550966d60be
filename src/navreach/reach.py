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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from . import tolerances
from .geometry import AffineSystem, Arithmetic, Polytope, Union, exact_retries, intersect_unions, merge_pieces, pontryagin_difference, preimage_union, subtract
from .problem import NavigationProblem

__all__ = [
    "ReachSets",
    "StepReport",
    "PreimageCache",
    "RobustModeSets",
    "reach_sets",
    "free_space",
    "robust_mode_sets",
    "merge_unless_kept",
    "first_repeat",
    "fixed_point",
    "stopping_step",
    "largest_first",
    "partition_step",
    "union_of",
]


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


def free_space(domain: Polytope, avoid: Union, goal: Union) -> list[Polytope]:
    """Interior-disjoint pieces of ``D \\ (O u G)``, where R_k for k >= 1 must lie.

    The one construction of every recursion's free space: the paper's ``D \\ (O u G)``, a
    course stage's ``D \\ (A_s u G_{s+1})`` and an apex-height mode's
    ``D \\ (O_h u G_h)`` (*avoid* is O, A_s or O_h), so that a course of one obstacle or
    one apex height has the paper's pieces.
    """
    return merge_pieces(subtract([domain], list(avoid.pieces) + list(goal.pieces)))


def first_repeat(history: Sequence[Sequence[Union]], new: Sequence[Union]) -> int | None:
    """The first j >= 1 with ``history[s][j] = new[s]`` as sets for every s (the one set
    of the paper's recursion, every stage of a course, every mode of apex-height modes).

    A cheap volume screen first.
    """
    volumes = [u.volume() for u in new]
    for j in range(1, len(history[0])):
        olds = [R[j] for R in history]
        if any(abs(old.volume() - v) > tolerances.VOLUME_SCREEN_TOL * (1.0 + v) for old, v in zip(olds, volumes)):
            continue
        if all(old.same_set(u) for old, u in zip(olds, new)):
            return j
    return None


def fixed_point(history: Sequence[Sequence[Union]], new: Sequence[Union]) -> tuple[bool, int | None]:
    """The stopping rule of every nominal recursion: ``(fixed, repeats)`` for the new
    sets of a step (one per stage or mode, each following its *history*).

    The sets of step k depend only on those of step k-1, so when every new set is empty,
    or the tuple of new sets equals the tuple at an earlier step j (the same j for all),
    no new set can appear: ``(True, None)``, or ``(True, j)``.  Else ``(False, None)``.
    """
    if all(Rk.is_empty() for Rk in new):
        return True, None
    repeats = first_repeat(history, new)
    return repeats is not None, repeats


def stopping_step(history: Sequence[Sequence[Union]]) -> tuple[int, bool, int | None]:
    """Where a nominal recursion whose sets are *history* (``history[s][k]``) would have
    stopped: ``(K, fixed, repeats)``, with K the first step at which :func:`fixed_point`
    holds, or the last step computed (``fixed`` false)."""
    steps = len(history[0]) - 1
    for k in range(1, steps + 1):
        fixed, repeats = fixed_point([R[:k] for R in history], [R[k] for R in history])
        if fixed:
            return k, True, repeats
    return steps, False, None


def largest_first(earlier: Sequence[Union]) -> list[Polytope]:
    """The pieces of the sets *earlier*, the larger sets first: subtracting the few
    large R_j pieces largest first fragments less than subtracting the partition built
    so far."""
    return [p for Rj in sorted(earlier, key=Union.volume, reverse=True) for p in Rj.pieces]


def partition_step(Rk: Union, earlier: Sequence[Union]) -> Union:
    """``P_k = R_k \\ (R_0 u ... u R_{k-1})``, with *earlier* the sets ``R_0 .. R_{k-1}``."""
    return Union(merge_pieces(subtract(list(Rk.pieces), largest_first(earlier))), Rk.arith, Rk.dim)


def union_of(partition: Sequence[Union], arith: Arithmetic, dim: int) -> Union:
    """The union of the interior-disjoint members of a partition, piece by piece.

    Not merged: the pieces are already interior-disjoint, and merging them (pairs that
    share a facet, a quadratic search) would cost more than the whole recursion.
    """
    return Union([p for Pk in partition for p in Pk.pieces], arith, dim)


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
    free = free_space(problem.domain, problem.obstacle, problem.goal)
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
        Rk = Union(merge_pieces(intersect_unions(pre, free)), arith, n)
        Pk = partition_step(Rk, R)
        fixed, repeats = fixed_point([R], [Rk])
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
    """``C_0 .. C_K``, their partition and ``E_k = C_k (-) W`` (see the module docstring):
    :func:`robust_mode_sets` with one stage of one mode."""
    W = problem.disturbance
    assert W is not None
    system, controls, domain = problem.system, problem.controls, problem.domain

    def pre(E: Sequence[Union]) -> list[list[Polytope]]:
        return [preimage_union(E[0].pieces, system, controls, domain, envelope_merge=False)]

    def report(k: int, C: ModeRows, P: ModeRows, seconds: float, retries: int) -> None:
        if progress is not None:
            progress(StepReport(k, C[0][0], P[0][0], seconds, retries))

    sets = robust_mode_sets([[problem.goal]], [[free_space(problem.domain, problem.obstacle, problem.goal)]], [], pre, W, max_steps, report)
    return ReachSets(sets.C[0][0], sets.P[0][0], sets.fixed_point, sets.repeats, sets.step_seconds, sets.E[0][0])


#: The sets of one step per stage s and mode h, ``rows[s][h]`` (what a robust step reports).
ModeRows = tuple[tuple[Union, ...], ...]


@dataclass(eq=True)
class RobustModeSets:
    """The robust sets of a finite mode beside the state, ``C[s][h][k]`` for stage s
    (of a course; one stage otherwise) and mode h (an apex height; one otherwise), up to
    step K (one K for all), with ``P[s][h][k]`` and ``E[s][h][k]`` laid out alike.

    ``fixed_point`` is True when every mode's ``C_K = C_{K-1}``; ``repeats`` is then
    ``K - 1``, as for :class:`ReachSets`.
    """

    C: list[list[list[Union]]]
    P: list[list[list[Union]]]
    E: list[list[list[Union]]]
    fixed_point: bool
    step_seconds: list[float]

    @property
    def repeats(self) -> int | None:
        """``K - 1`` at a fixed point, else None."""
        return len(self.step_seconds) - 2 if self.fixed_point else None


def robust_mode_sets(
    start: Sequence[Sequence[Union]],
    free: Sequence[Sequence[list[Polytope]]],
    leaps: Sequence[Sequence[Union]],
    preimage: Callable[[Sequence[Union]], Sequence[list[Polytope]]],
    W: Polytope,
    max_steps: int,
    progress: Callable[[int, ModeRows, ModeRows, float, int], None] | None = None,
) -> RobustModeSets:
    """The robust recursion of every robust result: one obstacle, a course (stages s),
    apex heights (modes h) and a course with apex heights (the pairs (s, h)).

    With ``E^(s,h)_k = C^(s,h)_k (-) W``::

        C^(s,h)_{k+1} = C^(s,h)_0 u [Pre_h(E^(s)_k) n free_{s,h}] u [L_{s,h} n Pre_h(E^(s+1)_k)]

    the last part only for stages s before the last, where ``Pre_h(E^(s)_k)`` is
    ``U_{h'} Pre_{h,h'}(E^(s,h')_k, U) n D`` (*preimage* of the row of E sets of stage s,
    which gives one list of interior-disjoint pieces per mode).  A mode's sets only grow;
    the recursion stops when every mode's ``C_k = C_{k-1}``, or at K = *max_steps*.  For
    one stage of one mode this is :mod:`navreach.reach`'s robust recursion, for one mode
    per stage :mod:`navreach.course`'s, for one stage :mod:`navreach.heights`'.

    Parameters
    ----------
    start
        ``C^(s,h)_0``, per stage and mode: the goal (the last stage's leap states ``L``
        for a course; empty for its other stages).
    free
        Interior-disjoint pieces of the free space of each mode, ``D \\ (O u G)`` (a
        course: ``D \\ (A_s u G_{s+1})``), disjoint from *start* and *leaps*.
    leaps
        ``L_{s,h}`` for every stage but the last: the states whose stride lands in stage
        s+1.
    preimage
        ``Pre_h`` of a row of E sets (see above).
    W
        The disturbance set.
    max_steps
        K, the largest number of steps.
    progress
        Called after each step with k, the rows of C_k and of P_k, the seconds of the
        step and its exact retries.
    """
    arith, n = W.arith, W.dim
    count, modes = len(start), len(start[0])
    last = count - 1
    # With several modes most pieces pass an intersection or a difference whole, and a
    # merge that finds nothing costs a search per mode (merge_unless_kept); one mode
    # merges as the one-obstacle recursion does, merge for merge.
    skip = modes > 1
    C: list[list[list[Union]]] = [[[C0] for C0 in row] for row in start]
    P: list[list[list[Union]]] = [[[C0] for C0 in row] for row in start]
    E: list[list[list[Union]]] = [[[Union(pontryagin_difference(C0.pieces, W), arith, n)] for C0 in row] for row in start]
    seconds: list[float] = [0.0]
    fixed = False
    for k in range(1, max_steps + 1):
        t0, retries = time.perf_counter(), exact_retries()
        # Pre_h(E^(s)_{k-1}) once per stage: stage s strides into it, and the leap states
        # of stage s-1 land in it.
        pre = [preimage([Eh[-1] for Eh in E[s]]) for s in range(count)]
        fixed = True
        for s in range(count):
            for h in range(modes):
                new = intersect_unions(pre[s][h], free[s][h])
                if s < last:
                    # L_{s,h} lies outside the free space: the two parts are disjoint.
                    new = merge_pieces(new + intersect_unions(leaps[s][h].pieces, pre[s + 1][h]))
                else:
                    new = merge_unless_kept(new, pre[s][h], skip)
                # C_0 is added whole: it lies outside the free space, so the pieces stay
                # disjoint.
                Ck = Union(merge_pieces(list(C[s][h][0].pieces) + new), arith, n)
                Pk = Union(merge_unless_kept(subtract(new, list(C[s][h][-1].pieces)), new, skip), arith, n)
                # C_k contains C_{k-1} (by induction from C_1 containing C_0), so nothing
                # new means C_k = C_{k-1}.
                unchanged = Pk.is_empty() or Ck.same_set(C[s][h][-1])
                fixed = fixed and unchanged
                C[s][h].append(C[s][h][-1] if unchanged else Ck)
                P[s][h].append(Pk)
                E[s][h].append(E[s][h][-1] if unchanged else Union(pontryagin_difference(Ck.pieces, W), arith, n))
        seconds.append(time.perf_counter() - t0)
        if progress is not None:
            rows_C = tuple(tuple(Ch[-1] for Ch in Cs) for Cs in C)
            rows_P = tuple(tuple(Ph[-1] for Ph in Ps) for Ps in P)
            progress(k, rows_C, rows_P, seconds[-1], exact_retries() - retries)
        if fixed:
            break
    return RobustModeSets(C, P, E, fixed, seconds)


def merge_unless_kept(pieces: list[Polytope], merged: Sequence[Polytope], skip: bool) -> list[Polytope]:
    """``merge_pieces(pieces)``, or *pieces* as they are when *skip* and every one of them
    is a piece of *merged* (pieces already merged, of which an intersection or a
    difference kept some whole and dropped the others): no two of them can merge then.

    Most pieces of the apex-height modes' sets lie clear of ``O_h`` and ``G_h`` and of
    the earlier sets, and a merge that finds nothing costs a search over all of them per
    mode.  One mode (*skip* false) keeps the paper's recursion, merge for merge.
    """
    if skip:
        kept = {id(p) for p in merged}
        if all(id(p) in kept for p in pieces):
            return list(pieces)
    return merge_pieces(pieces)
