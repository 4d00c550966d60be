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

from dataclasses import dataclass
from typing import Any

import numpy as np

from .control import all_controls, choose_control, classify_course_states, control_relation
from .course import CourseSets, StageSets
from .errors import QueryError
from .heightcontrol import height_index
from .problem import NavigationProblem
from .reach import ReachSets
from .result import CourseHeightResult, CourseResult, ReachResult
from .tolerances import ROBUST_TOL

__all__ = ["CourseHeightReport", "course_view", "stride_view", "query_course_height_states"]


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
        """The JSON object ``navreach query`` prints."""
        controls = None if self.controls is None else [{"height": y, "controls": c} for y, c in self.controls]
        return {
            "state": list(self.state),
            "stage": self.stage,
            "height": self.height,
            "region": self.region,
            "steps": self.steps,
            "controls": controls,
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
    last = len(result.sets.stages) - 1
    t = s + 1 if leap and s < last else s
    key = ("stride_view", t, h, h_next)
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
    view = course_view(result, h)
    classes = classify_course_states(view, stage, states)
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
        choices = []
        for j in transitions:
            target = stride_view(result, stage, h, j, where.leap)
            _, controls = control_relation(target, q, k)
            if controls:
                choices.append((j, controls, choose_control(target, q, k, controls)))
        relation = [(float(result.heights[j]), controls) for j, controls, _ in choices]
        if not choices:
            reports.append(CourseHeightReport(tuple(q), stage, y, where.region, k, where.next_stage, relation))
            continue
        best = max(choice.margin for _, _, choice in choices)
        ties = [(j, choice) for j, _, choice in choices if choice.margin >= best - ROBUST_TOL]
        j, choice = min(ties, key=lambda item: (item[0] != h, item[0]))
        reports.append(
            CourseHeightReport(
                tuple(q), stage, y, where.region, k, where.next_stage, relation, float(choice.u), float(result.heights[j]), float(choice.margin)
            )
        )
    return reports


def check_stage(result: CourseHeightResult, stage: int) -> None:
    """Refuse a stage out of range (QueryError)."""
    count = len(result.sets.stages)
    if not 0 <= stage < count:
        raise QueryError(f"stage {stage} is out of range: a course of {count} obstacles has stages 0 to {count - 1}")
