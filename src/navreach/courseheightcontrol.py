"""Theorem 1 for courses with apex heights: the relation per next height, the robust choice, query rows.

A state q of mode (s, h) with ``min J = k`` has one relation per allowed next height h':
``{u : f_{h,h'}(q, u) in R^(t,h')_{k-1}}`` with t = s+1 for a leap state of stage s < n-1
and t = s otherwise (:meth:`navreach.courseheights.CourseHeightSets.target`; a robust
result asks for ``E^(t,h')_{k-1}``, so that every disturbed next state lies in
``C^(t,h')_{k-1}``).  The robust choice maximizes the margin over every allowed h' and
next stage, ties (within ``ROBUST_TOL``) broken
towards keeping the height, then towards the lower next height, as
:mod:`navreach.heightcontrol` breaks them.

Each mode is answered by the existing machinery on views of the result: the course at
height h (:func:`course_view`) classifies the states of stage s as
:func:`navreach.control.classify_course_states` does for a course, and a one-height view
per (s, h, h') (:func:`stride_view`) gives the relation and the margin as
:func:`navreach.control.control_relation` and :func:`navreach.control.choose_control` do.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .control import CourseClassification, all_controls, choose_control, classify_course_states, control_relation
from .course import CourseSets, StageSets
from .errors import QueryError
from .heightcontrol import best_next_height, controls_json, height_index
from .problem import NavigationProblem
from .reach import ReachSets
from .result import CourseHeightResult, CourseResult, ReachResult

__all__ = [
    "CourseHeightChoice",
    "CourseHeightReport",
    "course_view",
    "stride_view",
    "next_stage",
    "classify_course_height_states",
    "course_height_relation",
    "choose_course_height_control",
    "query_course_height_states",
]


@dataclass(frozen=True)
class CourseHeightChoice:
    """The robust choice for one state of mode (stage, height).

    Attributes
    ----------
    u
        The control.
    next_height
        h', the index of the next apex height.
    next_stage
        The stage of the next apex (s + 1 after a leap of a stage before the last).
    leap
        Whether the relation's target is the next stage's (the flag of
        :func:`course_height_relation`).
    k
        ``min J``: ``f_{h,h'}(q, u)`` lies in ``R^(t,h')_{k-1}``, t the next stage.
    margin
        The distance of the next state to the boundary of that set.
    """

    u: float
    next_height: int
    next_stage: int
    leap: bool
    k: int
    margin: float


@dataclass(frozen=True)
class CourseHeightReport:
    """The answer for one state of mode (stage, height) (``navreach query``).

    Attributes
    ----------
    state, stage, height
        The planar state as given, its stage s and its apex height y_h (m).
    region, steps
        As for a course (:class:`navreach.control.CourseState`), for the sets of mode (s, h).
    next_stage
        The stage of the next apex (s + 1 from a leap state).
    controls
        For each allowed next height ``(y_h', intervals)``: the relation of a reachable
        state (only the heights with a non-empty one), all of U for the other regions
        inside D; None outside D.
    u, next_height, margin
        The robust choice, its next apex height (m) and margin, for reachable states.
    """

    state: tuple[float, ...]
    stage: int
    height: float
    region: str
    steps: int | None
    next_stage: int
    controls: list[tuple[float, list]] | None
    u: float | None = None
    next_height: float | None = None
    margin: float | None = None

    def to_json(self) -> dict:
        """The JSON object ``navreach query`` prints (the keys of
        :meth:`navreach.heightcontrol.HeightReport.to_json`, with ``stage`` after the
        state and ``next_stage`` last)."""
        return {
            "state": list(self.state),
            "stage": self.stage,
            "height": self.height,
            "region": self.region,
            "steps": self.steps,
            "controls": controls_json(self.controls),
            "u": self.u,
            "next_height": self.next_height,
            "next_stage": self.next_stage,
        }


def course_view(result: CourseHeightResult, h: int) -> CourseResult:
    """The course at the one apex height y_h: its stages' sets are those of the modes
    (s, h), so that it classifies the states of every stage at that height.  Kept in
    ``result.cache``."""
    key = ("course_view", h)
    if key not in result.cache:
        sets = result.sets
        stages = [
            StageSets(
                row[h].R,
                row[h].P,
                row[h].won,
                ReachSets(alone.modes[h].R, alone.modes[h].P, alone.fixed_point, alone.repeats, E=alone.modes[h].E),
                row[h].alone_won,
                row[h].deadlock,
                row[h].E,
            )
            for row, alone in zip(sets.stages, sets.alone)
        ]
        course = CourseSets(stages, sets.fixed_point, sets.repeats, sets.step_seconds)
        result.cache[key] = CourseResult(
            result.scenario, result.arithmetic, result.problem.courses[h], course, result.max_steps, result.seconds, result.navreach_version
        )
    view: CourseResult = result.cache[key]
    return view


def stride_view(result: CourseHeightResult, s: int, h: int, h_next: int, leap: bool) -> ReachResult:
    """The one-height result whose ``R_{k-1}`` are the targets of a stride from mode
    (s, h) to height *h_next*: the map ``f_{h,h'}``, and the sets of mode (t, h') with
    t = s+1 for a leap state (*leap*) of a stage before the last, else t = s.  Robust
    sets: with W and the ``E`` of mode (t, h'), so that the relation and the margin are
    those of the robust one-height result."""
    t = next_stage(result, s, leap)
    key = ("stride_view", s, t, h, h_next)
    if key not in result.cache:
        stage = result.problem.courses[h].stages[s]
        problem = NavigationProblem(
            result.problem.stages[s].modes[h].system(h_next),
            result.problem.controls,
            result.problem.domain,
            stage.leap,
            stage.avoid,
            result.problem.disturbance,
        )
        target = result.sets.stages[t][h_next]
        sets = ReachSets(target.R, target.P, result.sets.fixed_point, result.sets.repeats, E=target.E)
        result.cache[key] = ReachResult(result.scenario, result.arithmetic, problem, sets, result.max_steps, result.seconds, result.navreach_version)
    view: ReachResult = result.cache[key]
    return view


def next_stage(result: CourseHeightResult, s: int, leap: bool) -> int:
    """The stage of the next apex from stage *s*: s + 1 after a leap (*leap*) of a stage
    before the last, else s (the last stage's leap finishes the course)."""
    return s + 1 if leap and s + 1 < len(result.sets.stages) else s


def classify_course_height_states(result: CourseHeightResult, h: int, stages: Any, states: Any) -> CourseClassification:
    """Region, strides to finish and next stage of every (stage, state) pair at apex height
    y_h (:func:`navreach.control.classify_course_states` on the course at that height)."""
    return classify_course_states(course_view(result, h), stages, states)


def course_height_relation(result: CourseHeightResult, s: int, h: int, q: Sequence[float], k: int, leap: bool) -> tuple[list[tuple[int, list]], bool]:
    """``(h', U)`` for every allowed next height h' whose relation from the state q of mode
    (s, h) with ``min J = k >= 1`` is not empty, and whether its target is the next stage's.

    As :func:`navreach.control.course_relation` does for a course: a state within the
    float tolerance of the boundary of ``L_{s,h}`` may be in ``R^(s,h)_k`` by the part of
    the recursion it is not classified by; when no next height has a control into the
    targets of the part it is classified by, the relations into the other part's targets
    are returned (and the flag says which).
    """
    if k < 1:
        raise QueryError(f"k = {k}: a state of P_0 has finished the course and needs no control")
    relation = _relations_per_height(result, s, h, q, k, leap)
    if not relation and s + 1 < len(result.sets.stages) and not result.problem.arith.exact:
        other = _relations_per_height(result, s, h, q, k, not leap)
        if other:
            return other, not leap
    return relation, leap


def _relations_per_height(result: CourseHeightResult, s: int, h: int, q: Sequence[float], k: int, leap: bool) -> list[tuple[int, list]]:
    out = []
    for j in result.sets.transitions[h]:
        _, controls = control_relation(stride_view(result, s, h, j, leap), q, k)
        if controls:
            out.append((j, controls))
    return out


def choose_course_height_control(
    result: CourseHeightResult, s: int, h: int, q: Sequence[float], k: int, leap: bool, relation: list[tuple[int, list]]
) -> CourseHeightChoice:
    """The robust choice over every next height of *relation* (see the module docstring);
    *leap* is the flag :func:`course_height_relation` returned with it.

    Raises
    ------
    QueryError
        When no next height has a control.
    """
    if not relation:
        raise QueryError(f"no control and next height map {list(q)} of stage {s} into an R_{k - 1}: it lies on the boundary of R^({s})_{k} within rounding")
    choices = [(j, choose_control(stride_view(result, s, h, j, leap), q, k, controls)) for j, controls in relation]
    j, choice = best_next_height(choices, h)
    return CourseHeightChoice(float(choice.u), j, next_stage(result, s, leap), leap, k, float(choice.margin))


def query_course_height_states(result: CourseHeightResult, states: Any, stage: int, height: float) -> list[CourseHeightReport]:
    """Classify each state (row of *states*) of mode (*stage*, *height*) and give its
    relation per next height and the robust choice.

    Raises
    ------
    QueryError
        When *height* is not one of the result's, *stage* is out of range, or a state is
        malformed.
    """
    h = height_index(result, height)  # type: ignore[arg-type]  # it reads result.heights only
    y = float(result.heights[h])
    classes = classify_course_height_states(result, h, stage, states)
    rows = np.asarray(states, dtype=np.float64).reshape(len(classes), -1)
    transitions = result.sets.transitions[h]
    reports = []
    for i, q in enumerate(rows.tolist()):
        where = classes[i]
        if where.region == "outside":
            reports.append(CourseHeightReport(tuple(q), stage, y, where.region, where.steps, where.next_stage, None))
            continue
        if where.region != "reachable":
            everything = [(float(result.heights[j]), all_controls(stride_view(result, stage, h, j, False))) for j in transitions]
            reports.append(CourseHeightReport(tuple(q), stage, y, where.region, where.steps, where.next_stage, everything))
            continue
        k = where.steps
        assert k is not None
        relation, leap = course_height_relation(result, stage, h, q, k, where.leap)
        controls = [(float(result.heights[j]), c) for j, c in relation]
        if not relation:
            reports.append(CourseHeightReport(tuple(q), stage, y, where.region, k, where.next_stage, controls))
            continue
        choice = choose_course_height_control(result, stage, h, q, k, leap, relation)
        reports.append(
            CourseHeightReport(
                tuple(q), stage, y, where.region, k, choice.next_stage, controls, choice.u, float(result.heights[choice.next_height]), choice.margin
            )
        )
    return reports


def check_stage(result: CourseHeightResult, stage: int) -> None:
    """Refuse a stage out of range (QueryError)."""
    count = len(result.sets.stages)
    if not 0 <= stage < count:
        raise QueryError(f"stage {stage} is out of range: a course of {count} obstacles has stages 0 to {count - 1}")
