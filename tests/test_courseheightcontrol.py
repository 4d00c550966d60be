"""Tests of navreach.courseheightcontrol: Theorem 1's relation per next height for a
course with apex heights, and its retry at the rounding boundary of the leap set L_s.

A state of stage s is a leap state when it lies in ``L_{s,h}`` within the float
tolerance, and it lies in ``R^(s,h)_k`` by one of two parts of the recursion: the leap
part (its stride lands in stage s+1) or the free part (it stays in stage s).  On the
rounding boundary of ``L_{s,h}`` the two can disagree: the classification says "leap"
while the state is in ``R^(s,h)_k`` by the free part, or the other way round.  Then the
relation of the part it is classified by is empty at every next height, and
:func:`course_height_relation` answers with the other part's, as
:func:`navreach.control.course_relation` does for a course.

For the hopper's LBA sets the obstacle set O_{s+1} lies between ``L_{s,h}`` and the free
space, and a state within the tolerance of both is within it of O, which the
classification tests first; so the tests here give the relation the flag such a
boundary classification would give, on states of each part built from the sets.
"""

from __future__ import annotations

import numpy as np

from conftest import COURSE_HIGH_YAML
from navreach.courseheightcontrol import choose_course_height_control, classify_course_height_states, course_height_relation
from navreach.result import CourseHeightResult
from test_courseheights import maps_of


def part_states(result: CourseHeightResult, h: int, leap: bool, count: int = 6) -> list[tuple[list[float], int]]:
    """``(state, k)`` of stage 0 at height h, reachable, in (or not in) ``L_{0,h}``: near
    the vertices of the pieces of ``P^(0,h)_k``, moved a little inside."""
    found = []
    mode = result.sets.stages[0][h]
    for k in range(1, result.sets.K + 1):
        for piece in mode.P[k].pieces:
            V = piece.vertices.astype(np.float64)
            for v in V:
                q = v + 0.01 * (V.mean(axis=0) - v)
                where = classify_course_height_states(result, h, 0, [q])[0]
                if where.region == "reachable" and where.leap == leap and where.steps == k:
                    found.append((q.tolist(), k))
    assert len(found) >= count, (h, leap, len(found))
    return found[:count]


def stride(h: int, h_next: int, q: list[float], u: float) -> np.ndarray:
    """The apex map from height h to h_next, from the issue's formulas (not the engine's)."""
    A, B = maps_of(COURSE_HIGH_YAML)[h, h_next]
    return A @ np.asarray(q) + B * u


def test_a_free_state_flagged_as_a_leap_takes_the_relation_of_its_stage(course_high: CourseHeightResult) -> None:
    checked = 0
    for h in range(len(course_high.heights)):
        for q, k in part_states(course_high, h, leap=False):
            own, flag = course_height_relation(course_high, 0, h, q, k, False)
            assert own and flag is False
            # As a state on the rounding boundary of L_{0,h} is classified: a leap.
            retried, flag = course_height_relation(course_high, 0, h, q, k, True)
            assert flag is False and retried == own
            choice = choose_course_height_control(course_high, 0, h, q, k, flag, retried)
            assert choice.next_stage == 0 and choice.leap is False
            # The choice strides into R^(0,h')_{k-1}: the stage's own target.
            after = stride(h, choice.next_height, q, choice.u)
            assert course_high.sets.stages[0][choice.next_height].R[k - 1].contains_points(after[None, :])[0]
            checked += 1
    assert checked >= 10


def test_a_leap_state_flagged_as_free_takes_the_relation_into_the_next_stage(course_high: CourseHeightResult) -> None:
    checked = 0
    for h in range(len(course_high.heights)):
        for q, k in part_states(course_high, h, leap=True):
            own, flag = course_height_relation(course_high, 0, h, q, k, True)
            assert own and flag is True
            retried, flag = course_height_relation(course_high, 0, h, q, k, False)
            assert flag is True and retried == own
            choice = choose_course_height_control(course_high, 0, h, q, k, flag, retried)
            assert choice.next_stage == 1
            after = stride(h, choice.next_height, q, choice.u)
            assert course_high.sets.stages[1][choice.next_height].R[k - 1].contains_points(after[None, :])[0]
            checked += 1
    assert checked >= 10


def test_exact_mode_and_the_last_stage_are_not_retried(course_high: CourseHeightResult, course_high_exact: CourseHeightResult) -> None:
    # Exact arithmetic has no rounding boundary: the flag is the classification's.
    (q, k), *_ = part_states(course_high_exact, 0, leap=False, count=1)
    assert course_height_relation(course_high_exact, 0, 0, q, k, True) == ([], True)
    # The last stage's leap set is the goal: one target, whatever the flag.
    mode = course_high.sets.stages[1][0]
    q = mode.P[1].pieces[0].vertices.astype(np.float64).mean(axis=0).tolist()
    assert classify_course_height_states(course_high, 0, 1, [q])[0].steps == 1
    relation, flag = course_height_relation(course_high, 1, 0, q, 1, True)
    assert relation and flag is True and course_height_relation(course_high, 1, 0, q, 1, False) == (relation, False)
