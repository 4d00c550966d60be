"""Obstacle courses with apex-height modes: the mode is the pair (stage s, height h).

A course (:mod:`navreach.course`) whose hopper has apex heights ``y_1 .. y_m``
(:mod:`navreach.heights`).  Stage s's sets ``A_{s,h}``, ``G_{s+1,h}`` and
``L_{s,h} = G_{s+1,h} \\ A_{s,h}`` are the course's, built with height h's LBA sets (the
orbit through an apex at y_h, :func:`navreach.hopper.at_height`).  Each stride picks u and
an allowed next height h'; with k counting the strides to the end of the whole course::

    R^(n-1,h)_0 = L_{n-1,h},   R^(s,h)_0 = {} for s < n-1,
    R^(s,h)_{k+1} = [U_{h'} Pre_{h,h'}(R^(s,h')_k) n D \\ (A_{s,h} u G_{s+1,h})]
                    u [L_{s,h} n U_{h'} Pre_{h,h'}(R^(s+1,h')_k)]

(the second part only for s < n-1).  For one height this is the course's recursion; for
one obstacle, that of the apex-height modes.  ``P^(s,h)_k`` is the minimum-step partition
per mode, and Theorem 1's relation asks for ``f_{h,h'}(q, u)`` in ``R^(s,h')_{k-1}``, or
in ``R^(s+1,h')_{k-1}`` from a leap state (:meth:`CourseHeightSets.target`).

Stopping rule, as for courses and for heights: once the tuple of every mode's R_k equals
an earlier tuple (:func:`navreach.reach.fixed_point`) or every R_k is empty, the
recursion stops (a fixed point), or at K = ``max_steps``.

The deadlock set of mode (s, h) holds the states from which obstacle s+1 alone can be
crossed with apex heights (the modes' problem with ``G_h = L_{s,h}`` and
``O_h = A_{s,h}``, within K) but the course cannot be finished (within K):
``DL_(s,h) = W1_(s,h) \\ W_(s,h)``.  The last stage is its own one-obstacle problem, so
its deadlock sets are empty.

Robust courses with apex heights (a problem with a disturbance set W,
``q+ = f_{h,h'}(q, u) + w``): the robust recursion of courses and of heights at once, on
cumulative sets (:func:`navreach.reach.robust_mode_sets`, whose stages are the course's
and whose modes are the heights).  With ``E^(s,h)_k = C^(s,h)_k (-) W``::

    C^(n-1,h)_0 = L_{n-1,h},   C^(s,h)_0 = {} for s < n-1,
    C^(s,h)_{k+1} = C^(s,h)_0 u [U_{h'} Pre_{h,h'}(E^(s,h')_k) n D \\ (A_{s,h} u G_{s+1,h})]
                    u [L_{s,h} n U_{h'} Pre_{h,h'}(E^(s+1,h')_k)]

From a state of ``C^(s,h)_k`` the course is finished within k strides whatever the
disturbance, choosing the next height each stride.  ``R`` holds the ``C^(s,h)_k``,
``P^(s,h)_k = C^(s,h)_k \\ C^(s,h)_{k-1}`` and ``E`` the ``E^(s,h)_k``, where a stride
from ``P^(s,h)_{k+1}`` to height h' must put ``f_{h,h'}(q, u)`` (of stage s+1 from a leap
state).  The deadlock sets compare with the robust sets of each obstacle alone with apex
heights.  For one height these are the robust course's sets; for one obstacle, the robust
apex-height modes'.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from .course import deadlock_set
from .geometry import Polytope, Union, exact_retries, intersect_unions, merge_pieces, subtract
from .heights import HeightSets, ModePreimages, ModeSets, height_sets
from .problem import CourseHeightProblem, HeightProblem
from .reach import ModeRows, RobustModeSets, fixed_point, free_space, partition_step, robust_mode_sets, stopping_step, union_of

__all__ = ["CourseHeightSets", "CourseHeightStepReport", "StageModeSets", "course_height_sets"]


@dataclass(frozen=True)
class CourseHeightStepReport:
    """What one step of the recursion produced: ``R[s][h]`` and ``P[s][h]`` of step k."""

    k: int
    R: tuple[tuple[Union, ...], ...]
    P: tuple[tuple[Union, ...], ...]
    seconds: float
    exact_retries: int = 0


@dataclass(eq=True)
class StageModeSets:
    """The sets of mode (s, h) up to step K.

    Attributes
    ----------
    R, P
        ``R^(s,h)_k`` and ``P^(s,h)_k`` for ``k = 0 .. K``.
    won
        ``W_(s,h)``: the union of every ``R^(s,h)_k`` (interior-disjoint pieces).
    alone_won
        ``W1_(s,h)``: the union of every R_k of obstacle s+1 alone with apex heights.
    deadlock
        ``DL_(s,h) = W1_(s,h) \\ W_(s,h)``.
    E
        Robust courses only (None otherwise): ``E[k] = C^(s,h)_k (-) W``, where a stride
        to this mode from a state of ``P_{k+1}`` must land (``R`` then holds the
        cumulative ``C^(s,h)_k``).
    """

    R: list[Union]
    P: list[Union]
    won: Union
    alone_won: Union
    deadlock: Union
    E: list[Union] | None = None


@dataclass(eq=True)
class CourseHeightSets:
    """The sets of every mode (stage, height) up to step K (one K for all).

    Attributes
    ----------
    stages
        ``stages[s][h]``: a :class:`StageModeSets`.
    alone
        ``alone[s]``: the sets of obstacle s+1 alone with apex heights.
    transitions
        For each height h, the allowed next heights h'.
    fixed_point, repeats, step_seconds
        As in :class:`navreach.course.CourseSets`.
    """

    stages: list[list[StageModeSets]]
    alone: list[HeightSets]
    transitions: tuple[tuple[int, ...], ...]
    fixed_point: bool
    repeats: int | None = None
    step_seconds: list[float] = field(default_factory=list)

    @property
    def K(self) -> int:
        """The number of steps computed."""
        return len(self.stages[0][0].R) - 1

    @property
    def robust(self) -> bool:
        """Whether these are robust sets (every mode then has ``E``)."""
        return self.stages[0][0].E is not None

    def target(self, s: int, h: int, k: int, h_next: int, leap: bool) -> Union:
        """Where ``f_{h,h'}(q, u)`` must land from a state q of ``P^(s,h)_k`` (``k >= 1``)
        that goes to height *h_next*: ``R^(s,h')_{k-1}``, or ``R^(s+1,h')_{k-1}`` when q
        is a leap state of stage s (*leap*) and s is not the last.  Robust sets: the
        ``E`` of that mode, so that ``f_{h,h'}(q, u) + w`` lies in its ``C_{k-1}`` for
        every w in W.
        """
        if k < 1:
            raise ValueError(f"k = {k}: a state of P_0 has finished the course and needs no control")
        if h_next not in self.transitions[h]:
            raise ValueError(f"height {h_next} cannot follow height {h} (allowed: {list(self.transitions[h])})")
        stage = s + 1 if leap and s + 1 < len(self.stages) else s
        mode = self.stages[stage][h_next]
        return mode.E[k - 1] if mode.E is not None else mode.R[k - 1]


def _last_stage_alone(problem: HeightProblem, R: list[list[Union]], P: list[list[Union]]) -> HeightSets:
    """The last obstacle alone with apex heights, read off the course's last stage (its
    recursion is the modes' recursion), up to where :func:`height_sets` would stop."""
    arith, n = problem.arith, problem.domain.dim
    transitions = tuple(mode.transitions for mode in problem.modes)
    K, fixed, repeats = stopping_step(R)
    modes = [ModeSets(Rh[: K + 1], Ph[: K + 1], union_of(Ph[: K + 1], arith, n)) for Rh, Ph in zip(R, P)]
    return HeightSets(modes, transitions, fixed, repeats, [0.0] * (K + 1))


def _free_spaces(problem: CourseHeightProblem) -> list[list[list[Polytope]]]:
    """``D \\ (A_{s,h} u G_{s+1,h})`` per stage and height, where stage s's strides stay
    (built as the course builds it)."""
    return [[free_space(problem.domain, course.stages[s].avoid, course.stages[s].goal) for course in problem.courses] for s in range(len(problem.stages))]


def course_height_sets(
    problem: CourseHeightProblem,
    max_steps: int,
    progress: Callable[[CourseHeightStepReport], None] | None = None,
) -> CourseHeightSets:
    """Compute ``R^(s,h)_0 .. R^(s,h)_K``, ``P^(s,h)_k`` and the deadlock set of every mode.

    Stops early by the stopping rule of the module docstring; then obstacle s+1 alone with
    apex heights is computed (:func:`navreach.heights.height_sets`, the same
    ``max_steps``) for the deadlock sets of every stage but the last.  A problem with a
    disturbance set W gets the robust sets instead (module docstring), which stop when
    every mode's ``C_k = C_{k-1}``.

    Examples
    --------
    The paper's gap and then a hurdle, with a second apex height:

    >>> from navreach.geometry import FLOAT
    >>> from navreach.problem import build_course_height_problem
    >>> from navreach.scenario import parse_scenario
    >>> text = ("{hopper: {apex_heights: [0.65, 0.85], touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]},"
    ...         " task: {domain: {x: [-1.0, 3.0], xdot: [-1.5, 1.5]}, max_steps: 3, obstacles: ["
    ...         "{name: gap, direction: 1, segments: [[[1.0, 0.32], [1.3, 0.32]]]},"
    ...         " {name: hurdle, direction: 1, segments: [[[2.0, 0.57], [2.1, 0.57]]]}]}}")
    >>> sets = course_height_sets(build_course_height_problem(parse_scenario(text), FLOAT), 3)
    >>> sets.K, len(sets.stages), len(sets.stages[0]), sets.transitions
    (3, 2, 2, ((0, 1), (0, 1)))
    """
    if problem.disturbance is not None:
        return _robust_course_height_sets(problem, max_steps, progress)
    arith = problem.arith
    n = problem.domain.dim
    count = len(problem.stages)
    heights = len(problem.heights)
    last = count - 1
    free = _free_spaces(problem)
    pre_of = ModePreimages(problem.stages[0])
    empty = Union([], arith, n)
    R: list[list[list[Union]]] = [[[empty] for _ in range(heights)] for _ in range(last)]
    R.append([[course.stages[last].leap] for course in problem.courses])
    P: list[list[list[Union]]] = [[list(Rh) for Rh in Rs] for Rs in R]
    seconds: list[float] = [0.0]
    fixed, repeats = False, None
    for k in range(1, max_steps + 1):
        t0, retries = time.perf_counter(), exact_retries()
        # U_{h'} Pre_{h,h'}(R^(s,h')_{k-1}) n D, once per stage: stage s strides into it,
        # and the leap states of stage s-1 land in it.
        pre = [pre_of([Rh[-1] for Rh in R[s]]) for s in range(count)]
        new: list[list[Union]] = []
        for s in range(count):
            row = []
            for h in range(heights):
                pieces = intersect_unions(pre[s][h], free[s][h])
                if s < last:
                    # L_{s,h} lies in G_{s+1,h}, outside the free space: the parts are disjoint.
                    pieces += intersect_unions(problem.courses[h].stages[s].leap.pieces, pre[s + 1][h])
                row.append(Union(merge_pieces(pieces), arith, n))
            new.append(row)
        fixed, repeats = fixed_point([Rh for Rs in R for Rh in Rs], [Rk for row in new for Rk in row])
        for s in range(count):
            for h in range(heights):
                P[s][h].append(partition_step(new[s][h], R[s][h]))
                R[s][h].append(new[s][h])
        seconds.append(time.perf_counter() - t0)
        if progress is not None:
            progress(
                CourseHeightStepReport(
                    k, tuple(tuple(row) for row in new), tuple(tuple(Ph[-1] for Ph in Ps) for Ps in P), seconds[-1], exact_retries() - retries
                )
            )
        if fixed:
            break
    alone = [
        _last_stage_alone(problem.stages[s], R[s], P[s]) if s == last else height_sets(problem.stages[s], max_steps) for s in range(count)
    ]
    stages = []
    for s in range(count):
        row_sets = []
        for h in range(heights):
            won = union_of(P[s][h], arith, n)
            alone_won = alone[s].modes[h].won
            deadlock = deadlock_set(alone_won, R[s][h])
            row_sets.append(StageModeSets(R[s][h], P[s][h], won, alone_won, deadlock))
        stages.append(row_sets)
    return CourseHeightSets(stages, alone, problem.transitions, fixed, repeats, seconds)


def _robust_course_height_sets(
    problem: CourseHeightProblem,
    max_steps: int,
    progress: Callable[[CourseHeightStepReport], None] | None,
) -> CourseHeightSets:
    """``C^(s,h)_k``, their partition and ``E^(s,h)_k`` (module docstring): the robust
    recursion of :func:`navreach.reach.robust_mode_sets` with the course's stages and the
    heights' pooled pre-images."""
    W = problem.disturbance
    assert W is not None
    arith, n = problem.arith, problem.domain.dim
    count, last = len(problem.stages), len(problem.stages) - 1
    empty = Union([], arith, n)
    start = [[empty for _ in problem.courses] for _ in range(last)] + [[course.stages[last].leap for course in problem.courses]]
    leaps = [[course.stages[s].leap for course in problem.courses] for s in range(last)]

    def report(k: int, C: ModeRows, P: ModeRows, seconds: float, retries: int) -> None:
        if progress is not None:
            progress(CourseHeightStepReport(k, C, P, seconds, retries))

    sets = robust_mode_sets(start, _free_spaces(problem), leaps, ModePreimages(problem.stages[0], robust=True), W, max_steps, report)
    transitions = problem.transitions
    alone = [_robust_last_stage_alone(sets, transitions) if s == last else height_sets(problem.stages[s], max_steps) for s in range(count)]
    stages = []
    for s in range(count):
        row = []
        for h in range(len(problem.heights)):
            C, P, E = sets.C[s][h], sets.P[s][h], sets.E[s][h]
            won = Union([p for Pk in P for p in Pk.pieces], arith, n)
            alone_won = alone[s].modes[h].won
            deadlock = Union(merge_pieces(subtract(list(alone_won.pieces), list(C[-1].pieces))), arith, n)
            row.append(StageModeSets(C, P, won, alone_won, deadlock, E))
        stages.append(row)
    return CourseHeightSets(stages, alone, transitions, sets.fixed_point, sets.repeats, sets.step_seconds)


def _robust_last_stage_alone(sets: RobustModeSets, transitions: tuple[tuple[int, ...], ...]) -> HeightSets:
    """The last obstacle alone with apex heights, robust, read off the course's last stage.

    Its recursion is the robust modes' recursion of that obstacle (nothing leaps out of
    the last stage), step for step, until every height's ``C_k = C_{k-1}``, where
    :func:`height_sets` would stop (:func:`navreach.reach.robust_mode_sets` keeps the
    very set ``C_{k-1}`` then).
    """
    C, P, E = sets.C[-1], sets.P[-1], sets.E[-1]
    K = len(C[0]) - 1
    stop = next((k for k in range(1, K + 1) if all(Ch[k] is Ch[k - 1] for Ch in C)), None)
    end = K if stop is None else stop
    modes = [
        ModeSets(Ch[: end + 1], Ph[: end + 1], Union([p for Pk in Ph[: end + 1] for p in Pk.pieces], Ch[0].arith, Ch[0].dim), Eh[: end + 1])
        for Ch, Ph, Eh in zip(C, P, E)
    ]
    return HeightSets(modes, transitions, stop is not None, None if stop is None else stop - 1, [0.0] * (end + 1))
