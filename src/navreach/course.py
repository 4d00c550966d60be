"""The R^(s)_k recursion of an obstacle course, its minimum-step partition and deadlock sets.

A course has obstacles 1..n in the order they are crossed; stage s (``s = 0 .. n-1``) has
crossed obstacles 1..s, with obstacle s+1 next (see :mod:`navreach.problem` for its sets:
``A_s`` to avoid, ``G_{s+1}`` the leap set of obstacle s+1, ``L_s = G_{s+1} \\ A_s`` the
leap states).  With k counting the strides to the end of the whole course::

    R^(n-1)_0 = L_{n-1},   R^(s)_0 = {} for s < n-1,
    R^(s)_{k+1} = [Pre(R^(s)_k, U) n D \\ (A_s u G_{s+1})]  u  [L_s n Pre(R^(s+1)_k, U)]

(the second part only for s < n-1): a state of stage s either takes a stride within the
stage, or is a leap state whose stride lands in stage s+1.  The goal of the last stage,
``L_{n-1} = G_n \\ A_{n-1}``, is G_n itself unless G_n meets the states that stage must
avoid; a state of G_n whose orbit also meets obstacle n-1 is a failure of the LBA, not a
finish.  For n = 1, ``A_0 = O`` and ``L_0 = G``: this is the paper's recursion of Section 3
(:func:`navreach.reach.reach_sets`), set for set.  The names ``R``, ``P``, ``A``, ``G``
follow the paper and the issue that defined courses.

``P^(s)_k = R^(s)_k \\ (R^(s)_0 u ... u R^(s)_{k-1})``: the states of stage s whose fewest
strides to finish the course are k.  Theorem 1's control relation, per stage, asks for
``f(q, u)`` in ``R^(s)_{k-1}``, or in ``R^(s+1)_{k-1}`` when q is a leap state
(:meth:`CourseSets.target`).

Stopping rule: the stages' sets at step k depend only on the stages' sets at step k-1, so
once the tuple ``(R^(0)_k, ..., R^(n-1)_k)`` equals an earlier tuple (every stage repeats
at the same j) or every stage's R_k is empty, no new set can appear: the recursion stops
there (a fixed point), or at K = ``max_steps``.

The deadlock set of stage s holds the states from which obstacle s+1 alone can be crossed
(the one-obstacle problem ``L_s``, ``A_s`` of :meth:`CourseProblem.stage_problem`, within
K) but the course cannot be finished (within K): ``DL_s = W1_s \\ W_s``, with ``W`` the
union of every R_k of the course's stage s and ``W1`` that of the one-obstacle problem.
The last stage is its own one-obstacle problem, so its deadlock set is empty.

Robust courses (a problem with a disturbance set W, ``q+ = f(q, u) + w``): the same
recursion with the robust pre-image of :mod:`navreach.reach`, on cumulative sets.  With
``E^(s)_k = C^(s)_k (-) W``::

    C^(n-1)_0 = L_{n-1},   C^(s)_0 = {} for s < n-1,
    C^(s)_{k+1} = C^(s)_0 u [Pre(E^(s)_k, U) n D \\ (A_s u G_{s+1})] u [L_s n Pre(E^(s+1)_k, U)]

From a state of ``C^(s)_k`` the course is finished within k strides whatever the
disturbance (the landing apex of a leap, disturbed, lies in ``C^(s+1)_{k-1}``).  The sets
only grow; the recursion stops when every stage's ``C_k = C_{k-1}``.  ``R`` holds the
``C^(s)_k``, ``P^(s)_k = C^(s)_k \\ C^(s)_{k-1}`` and ``E`` the ``E^(s)_k``, where the
controls of a state of ``P^(s)_{k+1}`` must put ``f(q, u)``; the deadlock sets compare
with the robust sets of each obstacle alone.  With ``W = {0}`` they are the cumulative
nominal sets.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from . import tolerances
from .geometry import Polytope, Union, exact_retries, intersect_unions, merge_pieces, preimage_union, subtract
from .problem import CourseProblem
from .reach import (
    ModeRows,
    PreimageCache,
    ReachSets,
    first_repeat,
    fixed_point,
    free_space,
    largest_first,
    partition_step,
    reach_sets,
    robust_mode_sets,
    stopping_step,
    union_of,
)

# first_repeat lived here before the recursions shared it (navreach.reach): kept importable from here.
__all__ = ["StageSets", "CourseSets", "CourseStepReport", "course_sets", "deadlock_set", "first_repeat"]


@dataclass(frozen=True)
class CourseStepReport:
    """What one step of the course recursion produced (passed to the progress callback).

    ``exact_retries`` counts the float cdd operations of the step that were redone in
    exact arithmetic, as :class:`navreach.reach.StepReport` does.
    """

    k: int
    R: tuple[Union, ...]
    P: tuple[Union, ...]
    seconds: float
    exact_retries: int = 0


@dataclass(eq=True)
class StageSets:
    """The sets of one stage of a course up to step K.

    Attributes
    ----------
    R
        ``R[k]`` = ``R^(s)_k`` for ``k = 0 .. K``: the states of the stage from which a
        control sequence first finishes the course in exactly k strides.
    P
        The minimum-step partition ``P^(s)_k``.
    won
        ``W_s``: the union of every ``R^(s)_k``, from where the course can be finished
        (within K), as interior-disjoint pieces.
    alone
        The sets of obstacle s+1 alone (:meth:`CourseProblem.stage_problem`).
    alone_won
        ``W1_s``: the union of every R_k of `alone`.
    deadlock
        ``DL_s = W1_s \\ W_s``: obstacle s+1 can be crossed but the course not finished.
    E
        Robust courses only (None otherwise): ``E[k] = C^(s)_k (-) W``, where the controls
        of a state of ``P^(s)_{k+1}`` must land (``R`` then holds the cumulative C_k).
    """

    R: list[Union]
    P: list[Union]
    won: Union
    alone: ReachSets
    alone_won: Union
    deadlock: Union
    E: list[Union] | None = None


@dataclass(eq=True)
class CourseSets:
    """The sets of every stage of a course up to step K (one K for all stages).

    Attributes
    ----------
    stages
        One :class:`StageSets` per stage, in crossing order.
    fixed_point
        True when the recursion stopped because no new set can appear (see the module
        docstring): every stage's ``R_K`` is empty, or the stages' ``R_K`` equal their
        ``R_j`` for one earlier j.
    repeats
        That j (None when every R_K is empty or no fixed point was reached).
    step_seconds
        Seconds spent on step k of the course recursion (entry 0 is 0).
    """

    stages: list[StageSets]
    fixed_point: bool
    repeats: int | None = None
    step_seconds: list[float] = field(default_factory=list)

    @property
    def K(self) -> int:
        """The number of steps computed (the same in every stage)."""
        return len(self.stages[0].R) - 1

    @property
    def robust(self) -> bool:
        """Whether these are robust sets (every stage then has ``E``)."""
        return self.stages[0].E is not None

    def target(self, s: int, k: int, leap: bool) -> Union:
        """Where ``f(q, u)`` must land from a state q of ``P^(s)_k`` (``k >= 1``).

        Theorem 1's relation per stage: ``U_{(s,q),k} = {u : f(q, u) in R^(s)_{k-1}}``, or
        ``R^(s+1)_{k-1}`` when q is a leap state of stage s (*leap*) and s is not the last.
        Robust sets: ``E^(s)_{k-1}`` (or ``E^(s+1)_{k-1}``), so that ``f(q, u) + w`` lies
        in ``C_{k-1}`` for every w in W.

        Parameters
        ----------
        s
            The stage.
        k
            The fewest strides to finish the course from q, at least 1.
        leap
            Whether q is a leap state (in ``L_s``).
        """
        if k < 1:
            raise ValueError(f"k = {k}: a state of P_0 has finished the course and needs no control")
        stage = self.stages[s + 1] if leap and s + 1 < len(self.stages) else self.stages[s]
        return stage.E[k - 1] if stage.E is not None else stage.R[k - 1]


def _free_space(problem: CourseProblem, s: int) -> list[Polytope]:
    """Interior-disjoint pieces of ``D \\ (A_s u G_{s+1})``, where stage s's strides stay."""
    stage = problem.stages[s]
    return free_space(problem.domain, stage.avoid, stage.goal)


def _first_same(Rs: Sequence[Union], new: Union, k: int) -> int:
    """The first j < k with ``Rs[j] = new`` as sets, or k (a volume screen first)."""
    vol = new.volume()
    for j, old in enumerate(Rs):
        if abs(old.volume() - vol) <= tolerances.VOLUME_SCREEN_TOL * (1.0 + vol) and old.same_set(new):
            return j
    return k


def _seen_at(same: Sequence[Sequence[int]], s: int, k: int, last: int) -> int | None:
    """A j <= k with ``R^(s)_j = R^(s)_{k+1}`` known without computing it, or None.

    ``R^(s)_{k+1}`` is a function of ``R^(s)_k`` and ``R^(s+1)_k`` (of ``R^(s)_k`` alone
    in the last stage): when the pair equals the pair at an earlier step i, it is
    ``R^(s)_{i+1}``.
    """
    for i in range(k):
        if same[s][i] == same[s][k] and (s == last or same[s + 1][i] == same[s + 1][k]):
            return i + 1
    return None


def deadlock_set(alone_won: Union, R: Sequence[Union]) -> Union:
    """``DL = W1 \\ W``: the winning set *alone_won* of an obstacle alone less the course's
    ``R_0 .. R_K`` of the same stage (the few large R_k rather than the many pieces of W)."""
    return Union(merge_pieces(subtract(list(alone_won.pieces), largest_first(R))), alone_won.arith, alone_won.dim)


def _last_stage_alone(R: list[Union], P: list[Union]) -> ReachSets:
    """The sets of the last obstacle alone, read off the course's last stage.

    The last stage's recursion is that of its one-obstacle problem (nothing leaps out of
    it), so the one-obstacle sets are its first sets, up to where
    :func:`navreach.reach.reach_sets` would stop.  They have no computing time of their own.
    """
    K, fixed, repeats = stopping_step([R])
    return ReachSets(R[: K + 1], P[: K + 1], fixed, repeats, [0.0] * (K + 1))


def course_sets(
    problem: CourseProblem,
    max_steps: int,
    progress: Callable[[CourseStepReport], None] | None = None,
) -> CourseSets:
    """Compute ``R^(s)_0 .. R^(s)_K``, ``P^(s)_k`` and the deadlock set of every stage.

    Stops early, with ``fixed_point=True``, by the stopping rule of the module docstring.
    Then the one-obstacle problem of every stage but the last is computed, with
    :func:`navreach.reach.reach_sets` and the same ``max_steps``, for the deadlock sets.

    Parameters
    ----------
    problem
        The course, from :func:`navreach.problem.build_course_problem`.
    max_steps
        K, the largest number of strides to compute.
    progress
        Called once per step of the course recursion with a :class:`CourseStepReport`.

    Examples
    --------
    The bundled course, the paper's gap and then its hurdle 0.7 m further on:

    >>> from navreach.geometry import FLOAT
    >>> from navreach.problem import build_course_problem
    >>> from navreach.scenario import parse_scenario
    >>> text = ("{hopper: {apex_height: 0.65, touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]},"
    ...         " task: {domain: {x: [-1.0, 4.0], xdot: [-1.5, 1.5]}, max_steps: 30, obstacles: ["
    ...         "{name: gap, direction: 1, segments: [[[1.0, 0.32], [1.3, 0.32]]]},"
    ...         " {name: hurdle, direction: 1, segments: [[[2.0, 0.57], [2.1, 0.57]]]}]}}")
    >>> sets = course_sets(build_course_problem(parse_scenario(text), FLOAT), 30)
    >>> sets.K, sets.fixed_point, sets.repeats
    (24, True, 23)
    >>> [round(stage.deadlock.volume(), 3) for stage in sets.stages]
    [0.206, 0.0]
    """
    if problem.disturbance is not None:
        return _robust_course_sets(problem, max_steps, progress)
    arith, n = problem.arith, problem.system.n
    count = len(problem.stages)
    last = count - 1
    free = [_free_space(problem, s) for s in range(count)]
    empty = Union([], arith, n)
    R: list[list[Union]] = [[empty] for _ in range(last)] + [[problem.stages[last].leap]]
    P: list[list[Union]] = [list(Rs) for Rs in R]
    # One cache of pre-images for every stage and the obstacles alone (same f, U and D).
    preimages = PreimageCache(problem.system, problem.controls, problem.domain)
    # same[s][k]: the first j with R^(s)_j = R^(s)_k as sets (k itself when there is none).
    same: list[list[int]] = [[0] for _ in range(count)]
    seconds: list[float] = [0.0]
    fixed, repeats = False, None
    for k in range(1, max_steps + 1):
        t0, retries = time.perf_counter(), exact_retries()
        # R^(s)_k depends on R^(s)_{k-1} and R^(s+1)_{k-1} only: a stage whose pair of
        # sets was seen at an earlier step j-1 has R^(s)_k = R^(s)_j, and P^(s)_k empty.
        again = [_seen_at(same, s, k - 1, last) for s in range(count)]
        # Pre(R^(s)_{k-1}, U) n D, once per stage: stage s strides into it, and the leap
        # states of stage s-1 land in it.
        pre = [
            None if again[s] is not None and (s == 0 or again[s - 1] is not None) else preimages.preimage(R[s][-1])
            for s in range(count)
        ]
        new = []
        for s in range(count):
            j = again[s]
            if j is not None:
                new.append(R[s][j])
                continue
            pre_s, pre_next = pre[s], pre[s + 1] if s < last else None
            assert pre_s is not None
            pieces = intersect_unions(pre_s, free[s])
            if s < last:
                # L_s lies in G_{s+1}, outside the free space: the two parts are disjoint.
                assert pre_next is not None
                pieces += intersect_unions(problem.stages[s].leap.pieces, pre_next)
            new.append(Union(merge_pieces(pieces), arith, n))
        fixed, repeats = fixed_point(R, new)
        for s in range(count):
            j = again[s]
            P[s].append(Union([], arith, n) if j is not None else partition_step(new[s], R[s]))
            same[s].append(same[s][j] if j is not None else _first_same(R[s], new[s], k))
            R[s].append(new[s])
        seconds.append(time.perf_counter() - t0)
        if progress is not None:
            progress(CourseStepReport(k, tuple(new), tuple(Ps[-1] for Ps in P), seconds[-1], exact_retries() - retries))
        if fixed:
            break
    stages = []
    for s in range(count):
        alone = _last_stage_alone(R[s], P[s]) if s == last else reach_sets(problem.stage_problem(s), max_steps, preimages=preimages)
        won = union_of(P[s], arith, n)
        alone_won = union_of(alone.P, arith, n)
        deadlock = deadlock_set(alone_won, R[s])
        stages.append(StageSets(R[s], P[s], won, alone, alone_won, deadlock))
    return CourseSets(stages, fixed, repeats, seconds)


def _robust_course_sets(
    problem: CourseProblem,
    max_steps: int,
    progress: Callable[[CourseStepReport], None] | None,
) -> CourseSets:
    """The robust sets of a course: ``C^(s)_k``, their partition and ``E^(s)_k`` (module
    docstring), by :func:`navreach.reach.robust_mode_sets` with one mode per stage."""
    W = problem.disturbance
    assert W is not None
    arith, n = problem.arith, problem.system.n
    count = len(problem.stages)
    last = count - 1
    system, controls, domain = problem.system, problem.controls, problem.domain
    empty = Union([], arith, n)
    start = [[empty] for _ in range(last)] + [[problem.stages[last].leap]]
    free = [[_free_space(problem, s)] for s in range(count)]
    leaps = [[problem.stages[s].leap] for s in range(last)]

    def pre(E: Sequence[Union]) -> list[list[Polytope]]:
        return [preimage_union(E[0].pieces, system, controls, domain, envelope_merge=False)]

    def report(k: int, C: ModeRows, P: ModeRows, seconds: float, retries: int) -> None:
        if progress is not None:
            progress(CourseStepReport(k, tuple(row[0] for row in C), tuple(row[0] for row in P), seconds, retries))

    sets = robust_mode_sets(start, free, leaps, pre, W, max_steps, report)
    stages = []
    for s in range(count):
        C, P, E = sets.C[s][0], sets.P[s][0], sets.E[s][0]
        alone = reach_sets(problem.stage_problem(s), max_steps)
        won = union_of(P, arith, n)
        alone_won = union_of(alone.P, arith, n)
        deadlock = Union(merge_pieces(subtract(list(alone_won.pieces), list(C[-1].pieces))), arith, n)
        stages.append(StageSets(C, P, won, alone, alone_won, deadlock, E))
    return CourseSets(stages, sets.fixed_point, sets.repeats, sets.step_seconds)
