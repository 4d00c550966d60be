"""Computing a scenario end to end: the :class:`ReachResult` every other command reads.

An obstacle course gets a :class:`CourseResult` instead, with its sets stage by stage
(:attr:`CourseResult.stages`), and a scenario with apex-height modes a
:class:`HeightResult`, with its sets mode by mode (:attr:`HeightResult.modes`); every
command reads both.  A course with apex heights gets a :class:`CourseHeightResult`,
which every command reads too.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Generic, Protocol, TypeVar

from .course import CourseSets, CourseStepReport, StageSets, course_sets
from .courseheights import CourseHeightSets, CourseHeightStepReport, course_height_sets
from .geometry import Union, exact_retries
from .geometry import arithmetic as _arithmetic
from .heights import HeightSets, HeightStepReport, ModeSets, height_sets
from .problem import (
    CourseHeightProblem,
    CourseProblem,
    CourseStage,
    HeightMode,
    HeightProblem,
    NavigationProblem,
    build_course_height_problem,
    build_course_problem,
    build_height_problem,
    build_problem,
    missing_leaps,
)
from .reach import ReachSets, StepReport, reach_sets
from .scenario import Scenario

__all__ = [
    "ReachResult",
    "CourseResult",
    "StageResult",
    "HeightResult",
    "ModeResult",
    "compute_reach",
    "compute_course",
    "compute_heights",
    "CourseHeightResult",
    "compute_course_heights",
    "result_warnings",
]


@dataclass(eq=True)
class ReachResult:
    """Everything computed for one scenario, with its provenance.

    Attributes
    ----------
    scenario
        The validated scenario (its text and SHA-256 are the provenance).
    arithmetic
        ``"float"`` or ``"exact"``.
    problem
        The discrete navigation problem: f, U, D, G and O.
    sets
        ``R_0 .. R_K`` and ``P_0 .. P_K``, and whether a fixed point was reached.
    max_steps
        The K that was asked for (the recursion may have stopped earlier).
    seconds
        Wall-clock time of the computation.
    navreach_version
        The navreach version that computed it.
    exact_retries
        How many float cdd operations of the computation (the problem and the sets) were
        redone in exact arithmetic after float cdd failed; 0 in exact mode, and for a
        result read from a file (not stored).
    cache
        What readers derive from the sets once and reuse (the stacked halfspace rows of
        each set for :func:`navreach.control.classify_states`, the boundary segments of
        :func:`navreach.control.boundary_segments`), keyed by its reader.  Not part of the
        result's identity: it is neither compared nor stored.
    """

    scenario: Scenario
    arithmetic: str
    problem: NavigationProblem
    sets: ReachSets
    max_steps: int
    seconds: float
    navreach_version: str
    exact_retries: int = field(default=0, compare=False)
    cache: dict[Any, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __repr__(self) -> str:
        from .summary import describe_result

        return describe_result(self)

    def _repr_html_(self) -> str:
        from .summary import result_html

        return result_html(self)

    @property
    def R(self):
        return self.sets.R

    @property
    def P(self):
        return self.sets.P

    @property
    def robust(self) -> bool:
        """Whether the sets are robust to the disturbance W of the problem."""
        return self.sets.robust

    @property
    def targets(self):
        """``targets[j]``: the set f(q, u) must land in from a state whose steps are ``j + 1``.

        Nominal: ``R_j`` (Theorem 1's relation ``U_{q,k}`` asks for ``f(q, u) in R_{k-1}``).
        Robust: ``E_j = C_j (-) W``, so that ``f(q, u) + w`` lies in ``C_j`` for every w.
        """
        return self.sets.E if self.sets.E is not None else self.sets.R


class _PartProblem(Protocol):
    """The problem sets a part of a result has: a stage's or an apex-height mode's."""

    @property
    def goal(self) -> Union: ...
    @property
    def obstacle(self) -> Union: ...


class _PartSets(Protocol):
    """The computed sets a part of a result has."""

    @property
    def R(self) -> list[Union]: ...
    @property
    def P(self) -> list[Union]: ...
    @property
    def won(self) -> Union: ...


_ProblemT = TypeVar("_ProblemT", bound=_PartProblem)
_SetsT = TypeVar("_SetsT", bound=_PartSets)


@dataclass(frozen=True)
class _PartResult(Generic[_ProblemT, _SetsT]):
    """One part of a result with several: a stage of a course (:class:`StageResult`) or
    a mode of apex heights (:class:`ModeResult`), as one result's view reads it.

    Attributes
    ----------
    index
        The part's number, from 0.
    problem
        The part's problem sets (its G and O among them).
    sets
        The part's computed sets (its R_k, P_k and winning set among them).
    """

    index: int
    problem: _ProblemT
    sets: _SetsT

    @property
    def R(self) -> list[Union]:
        """The part's ``R_0 .. R_K``."""
        return self.sets.R

    @property
    def P(self) -> list[Union]:
        """The part's minimum-step partition ``P_0 .. P_K``."""
        return self.sets.P

    @property
    def goal(self) -> Union:
        """The part's goal set."""
        return self.problem.goal

    @property
    def obstacle(self) -> Union:
        """The part's obstacle set."""
        return self.problem.obstacle

    @property
    def won(self) -> Union:
        """From where the whole task can be done within K, starting in this part."""
        return self.sets.won


class StageResult(_PartResult[CourseStage, StageSets]):
    """Stage s of a course result: the stage's problem sets and its computed sets.

    Attributes
    ----------
    index
        s: obstacles 1..s are crossed, obstacle s+1 is next.
    problem
        The stage's sets ``G_{s+1}``, ``O_{s+1}``, ``B_s``, ``A_s`` and ``L_s``.
    sets
        The stage's ``R^(s)_k``, ``P^(s)_k``, winning and deadlock sets.

    ``R``, ``P``, ``goal`` (``G_{s+1}``, the leap set of obstacle s+1), ``obstacle``
    (``O_{s+1}``) and ``won`` (``W_s``, from where the course can be finished within K)
    are those of every part of a result.
    """

    @property
    def name(self) -> str:
        """The name of obstacle s+1, the one this stage crosses."""
        return self.problem.name

    @property
    def back(self) -> Union:
        """``B_s``: back over (or into) obstacle s."""
        return self.problem.back

    @property
    def avoid(self) -> Union:
        """``A_s = O_{s+1} u B_s``."""
        return self.problem.avoid

    @property
    def leap(self) -> Union:
        """``L_s = G_{s+1} \\ A_s``, the leap states."""
        return self.problem.leap

    @property
    def alone(self) -> ReachSets:
        """The sets of obstacle s+1 alone."""
        return self.sets.alone

    @property
    def deadlock(self) -> Union:
        """``DL_s``: obstacle s+1 can be crossed from here, the course not finished."""
        return self.sets.deadlock


@dataclass(eq=True)
class CourseResult:
    """Everything computed for an obstacle course, with its provenance.

    Attributes
    ----------
    scenario
        The validated scenario (a course: ``scenario.course`` holds its obstacles).
    arithmetic
        ``"float"`` or ``"exact"``.
    problem
        f, U, D and the sets of every stage.
    sets
        The R^(s)_k recursion of every stage (:func:`navreach.course.course_sets`).
    max_steps
        The K that was asked for.
    seconds
        Wall-clock time of the computation (course recursion and the one-obstacle problems).
    navreach_version
        The navreach version that computed it.
    exact_retries
        As for :class:`ReachResult`: the float cdd operations of the computation (the
        stages, the course recursion and the one-obstacle problems) redone in exact
        arithmetic.  Not compared, and not stored.
    cache
        What readers derive from the sets once and reuse (as :attr:`ReachResult.cache`):
        stacked halfspace rows and boundary segments of the stage sets.  Neither compared
        nor stored.
    """

    scenario: Scenario
    arithmetic: str
    problem: CourseProblem
    sets: CourseSets
    max_steps: int
    seconds: float
    navreach_version: str
    exact_retries: int = field(default=0, compare=False)
    cache: dict[Any, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __repr__(self) -> str:
        from .summary import describe_result

        return describe_result(self)

    def _repr_html_(self) -> str:
        from .summary import result_html

        return result_html(self)

    @property
    def stages(self) -> tuple[StageResult, ...]:
        """Stage s's problem and sets, for ``s = 0 .. n-1``."""
        return tuple(StageResult(s, stage, sets) for s, (stage, sets) in enumerate(zip(self.problem.stages, self.sets.stages)))

    @property
    def robust(self) -> bool:
        """Whether the sets are robust to the disturbance W of the course."""
        return self.sets.robust

    def target(self, s: int, k: int, leap: bool) -> Union:
        """Where ``f(q, u)`` must land from a state of ``P^(s)_k`` (:meth:`CourseSets.target`)."""
        return self.sets.target(s, k, leap)


class _HeightsView:
    """What results with apex heights (:class:`HeightResult`, :class:`CourseHeightResult`)
    read alike from their problem and sets."""

    problem: Any
    sets: Any

    @property
    def heights(self) -> tuple[float, ...]:
        """``y_1 .. y_m``, lowest first."""
        heights: tuple[float, ...] = self.problem.heights
        return heights

    @property
    def robust(self) -> bool:
        """Whether the sets are robust to the disturbance W (:attr:`HeightSets.robust`)."""
        return bool(self.sets.robust)


class ModeResult(_PartResult[HeightMode, ModeSets]):
    """Mode h of a height-mode result: its apex height, problem sets and computed sets.

    Attributes
    ----------
    index
        h, counting from 0 at the lowest apex height.
    problem
        The mode's ``G_h``, ``O_h``, allowed next heights and maps.
    sets
        The mode's ``R^h_k``, ``P^h_k`` and winning set.

    ``R`` (``R^h_0 .. R^h_K``), ``P``, ``goal`` (``G_h``), ``obstacle`` (``O_h``) and
    ``won`` (from where the task can be done within K, starting at this height) are those
    of every part of a result.
    """

    @property
    def height(self) -> float:
        """``y_h``, the apex height of the mode."""
        return self.problem.height

    @property
    def transitions(self) -> tuple[int, ...]:
        """The modes h' the next apex may be in."""
        return self.problem.transitions

    @property
    def E(self) -> list[Union] | None:
        """Robust modes: ``E^h_k = C^h_k (-) W`` (``R`` holds the cumulative C^h_k); else None."""
        return self.sets.E


@dataclass(eq=True)
class HeightResult(_HeightsView):
    """Everything computed for a scenario with apex-height modes, with its provenance.

    Attributes
    ----------
    scenario
        The validated scenario (``scenario.heights`` holds its apex heights).
    arithmetic
        ``"float"`` or ``"exact"``.
    problem
        U, D and the sets and maps of every mode.
    sets
        The R^h_k recursion of every mode (:func:`navreach.heights.height_sets`).
    max_steps
        The K that was asked for.
    seconds
        Wall-clock time of the computation.
    navreach_version
        The navreach version that computed it.
    exact_retries
        As for :class:`ReachResult`.
    cache
        As for :class:`ReachResult`: what readers derive once, not compared nor stored.
    """

    scenario: Scenario
    arithmetic: str
    problem: HeightProblem
    sets: HeightSets
    max_steps: int
    seconds: float
    navreach_version: str
    exact_retries: int = field(default=0, compare=False)
    cache: dict[Any, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def modes(self) -> tuple[ModeResult, ...]:
        """Mode h's problem and sets, for ``h = 0 .. m-1``."""
        return tuple(ModeResult(h, mode, sets) for h, (mode, sets) in enumerate(zip(self.problem.modes, self.sets.modes)))

    def target(self, h: int, k: int, h_next: int) -> Union:
        """Where ``f_{h,h'}(q, u)`` must land from a state of ``P^h_k`` (:meth:`HeightSets.target`)."""
        return self.sets.target(h, k, h_next)


_R = TypeVar("_R")


def _without_disturbance(problem: Any) -> Any:
    """The nominal problem of *problem*: its W left out."""
    return dataclasses.replace(problem, disturbance=None)


def _computed(
    kind: Callable[..., _R],
    scenario: Scenario,
    arithmetic: str,
    max_steps: int | None,
    build: Callable[[Scenario, Any], Any],
    recursion: Callable[[Any, int, Any], Any],
    progress: Any,
    nominal: bool,
    without: Callable[[Any], Any] = _without_disturbance,
) -> _R:
    """What every ``compute_*`` does: K from *max_steps*, the problem *build* gives, its
    nominal problem (*without* W) when *nominal*, the sets of *recursion*, timed, and the
    result *kind* with its provenance."""
    from ._version import __version__

    if max_steps is not None:
        scenario = scenario.with_max_steps(max_steps)
    arith = _arithmetic(arithmetic)
    t0, retries = time.perf_counter(), exact_retries()
    problem = build(scenario, arith)
    if nominal:
        problem = without(problem)
    sets = recursion(problem, scenario.max_steps, progress)
    seconds = time.perf_counter() - t0
    return kind(scenario, arith.name, problem, sets, scenario.max_steps, seconds, __version__, exact_retries() - retries)


def compute_heights(
    scenario: Scenario,
    arithmetic: str = "float",
    max_steps: int | None = None,
    progress: Callable[[HeightStepReport], None] | None = None,
    nominal: bool = False,
) -> HeightResult:
    """Build the apex-height modes of *scenario* and compute their sets.

    A scenario with a ``disturbance`` key gets the robust sets (see
    :mod:`navreach.heights`) unless *nominal*.

    Parameters
    ----------
    scenario
        A scenario with ``hopper.apex_heights``.
    arithmetic, max_steps, nominal
        As for :func:`compute_reach`.
    progress
        Called after each step with a :class:`~navreach.heights.HeightStepReport`.
    """
    return _computed(HeightResult, scenario, arithmetic, max_steps, build_height_problem, height_sets, progress, nominal)


@dataclass(eq=True)
class CourseHeightResult(_HeightsView):
    """Everything computed for an obstacle course with apex heights, with its provenance.

    Attributes
    ----------
    scenario
        The validated scenario (``scenario.course`` and ``scenario.heights`` are both set).
    arithmetic
        ``"float"`` or ``"exact"``.
    problem
        The stages of the course at every apex height, and the maps between heights.
    sets
        The R^(s,h)_k recursion of every mode (:func:`navreach.courseheights.course_height_sets`).
    max_steps, seconds, navreach_version, exact_retries
        As for :class:`CourseResult`.
    """

    scenario: Scenario
    arithmetic: str
    problem: CourseHeightProblem
    sets: CourseHeightSets
    max_steps: int
    seconds: float
    navreach_version: str
    exact_retries: int = field(default=0, compare=False)
    cache: dict[Any, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def target(self, s: int, h: int, k: int, h_next: int, leap: bool) -> Union:
        """Where ``f_{h,h'}(q, u)`` must land (:meth:`CourseHeightSets.target`)."""
        return self.sets.target(s, h, k, h_next, leap)


def compute_course_heights(
    scenario: Scenario,
    arithmetic: str = "float",
    max_steps: int | None = None,
    progress: Callable[[CourseHeightStepReport], None] | None = None,
    nominal: bool = False,
) -> CourseHeightResult:
    """Build the stages of a course at every apex height and compute the sets per mode
    (stage, height).

    A course with a ``disturbance`` key gets the robust sets (see
    :mod:`navreach.courseheights`) unless *nominal*.

    Parameters
    ----------
    scenario
        A course (``task.obstacles``) with ``hopper.apex_heights``.
    arithmetic, max_steps, nominal
        As for :func:`compute_reach`.
    progress
        Called after each step with a :class:`~navreach.courseheights.CourseHeightStepReport`.
    """
    return _computed(CourseHeightResult, scenario, arithmetic, max_steps, build_course_height_problem, course_height_sets, progress, nominal, CourseHeightProblem.without_disturbance)


def result_warnings(result: ReachResult | CourseResult | HeightResult | CourseHeightResult) -> list[str]:
    """The one-line notices about a computed or read result, which ``compute`` and
    ``info`` print as warnings: the apex heights without a leap over an obstacle (its leap
    set misses D there, :func:`navreach.problem.missing_leaps`)."""
    if isinstance(result, (HeightResult, CourseHeightResult)):
        return missing_leaps(result.problem)
    return []


def compute_course(
    scenario: Scenario,
    arithmetic: str = "float",
    max_steps: int | None = None,
    progress: Callable[[CourseStepReport], None] | None = None,
    nominal: bool = False,
) -> CourseResult:
    """Build the stages of the obstacle course *scenario* and compute their sets.

    A course with a ``disturbance`` key gets the robust sets (see :mod:`navreach.course`)
    unless *nominal*.

    Parameters
    ----------
    scenario
        A scenario with ``task.obstacles``.
    arithmetic, max_steps, nominal
        As for :func:`compute_reach`.
    progress
        Called after each step of the course recursion with a
        :class:`~navreach.course.CourseStepReport`.
    """
    return _computed(CourseResult, scenario, arithmetic, max_steps, build_course_problem, course_sets, progress, nominal)


def compute_reach(
    scenario: Scenario,
    arithmetic: str = "float",
    max_steps: int | None = None,
    progress: Callable[[StepReport], None] | None = None,
    nominal: bool = False,
) -> ReachResult | CourseResult | HeightResult | CourseHeightResult:
    """Build the discrete navigation problem of *scenario* and compute its sets.

    An obstacle course is computed by :func:`compute_course` and gives a
    :class:`CourseResult` (*progress* then gets a
    :class:`~navreach.course.CourseStepReport`).  Apex-height modes are computed by
    :func:`compute_heights` and give a :class:`HeightResult` (*progress* gets a
    :class:`~navreach.heights.HeightStepReport`).

    Parameters
    ----------
    scenario
        A scenario from :func:`navreach.load_scenario`.
    arithmetic
        ``"float"`` (double precision with the tolerances of :mod:`navreach.tolerances`)
        or ``"exact"`` (GMP rationals).
    max_steps
        Overrides the scenario's ``max_steps`` (K) when given.
    progress
        Called after each step with a :class:`~navreach.reach.StepReport`.
    nominal
        Ignore the scenario's ``disturbance`` and compute the nominal sets (to compare
        them with the robust ones).  Without a disturbance the sets are nominal anyway.
    """
    if scenario.course is not None and scenario.heights is not None:
        return compute_course_heights(scenario, arithmetic, max_steps, progress, nominal)  # type: ignore[arg-type]
    if scenario.course is not None:
        return compute_course(scenario, arithmetic, max_steps, progress, nominal)  # type: ignore[arg-type]
    if scenario.heights is not None:
        return compute_heights(scenario, arithmetic, max_steps, progress, nominal)  # type: ignore[arg-type]
    return _computed(ReachResult, scenario, arithmetic, max_steps, build_problem, reach_sets, progress, nominal)
