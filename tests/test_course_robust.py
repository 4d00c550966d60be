"""Tests of robust obstacle courses (navreach.course with a disturbance set W): the
cumulative C^(s)_k and E^(s)_k = C^(s)_k (-) W, and closed-loop runs through the course
under noise in W.

With W = {0} the robust sets are the cumulative nominal sets; a robust course of one
obstacle is the robust one-obstacle problem, set for set; and from states of C^(s)_k the
controller finishes the course within k strides whatever the noise in W does (uniform
draws and the adversary), which the nominal controller does not promise.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from navreach import __version__, parse_scenario
from navreach.control import classify_course_states
from navreach.course import course_sets
from navreach.geometry import FLOAT, Polytope, Union
from navreach.problem import build_course_problem, build_problem
from navreach.reach import reach_sets
from navreach.result import CourseResult
from navreach.simulate import simulate, simulate_trials

from texts import as_course, bundled

COURSE_YAML = bundled("course-gap-hurdle")

#: The apex error of scenarios/gap-robust.yaml: 1 cm and 1 cm/s.
HALF_WIDTH = 0.01


@functools.cache
def robust_course(text: str, half_width: float, max_steps: int) -> CourseResult:
    """The course of *text* with W the box of *half_width* (m, m/s), computed once."""
    scenario = parse_scenario(text)
    W = Polytope.from_box([-half_width, -half_width], [half_width, half_width], FLOAT)
    problem = dataclasses.replace(build_course_problem(scenario, FLOAT), disturbance=W)
    sets = course_sets(problem, max_steps)
    return CourseResult(scenario, "float", problem, sets, max_steps, 0.0, __version__)


def test_with_no_disturbance_the_robust_sets_are_the_cumulative_nominal_sets(course_of) -> None:
    nominal = course_of(COURSE_YAML, "float")
    robust = robust_course(COURSE_YAML, 0.0, 10)
    assert robust.robust and not nominal.robust
    checked = 0
    for s in range(2):
        for k in range(min(robust.sets.K, nominal.sets.K) + 1):
            cumulative = Union([p for j in range(k + 1) for p in nominal.stages[s].R[j].pieces], FLOAT, 2)
            assert robust.stages[s].R[k].same_set(cumulative), (s, k)
            assert robust.stages[s].sets.E[k].same_set(robust.stages[s].R[k]), (s, k)
            checked += 1
    assert checked == 22


def test_a_robust_course_of_one_obstacle_is_the_robust_one_obstacle_problem() -> None:
    text = bundled("gap-robust")
    single = parse_scenario(text)
    sets = reach_sets(build_problem(single, FLOAT), 8)
    course = robust_course(as_course(text.replace("disturbance: {x: [-0.01, 0.01], xdot: [-0.01, 0.01]}", "")), HALF_WIDTH, 8)
    (stage,) = course.stages
    assert course.sets.K == sets.K == 8
    for k in range(9):
        assert stage.R[k].same_set(sets.R[k]) and stage.sets.E[k].same_set(sets.E[k]) and stage.P[k].same_set(sets.P[k]), k
    assert stage.deadlock.is_empty()


def test_the_robust_course_is_smaller_and_its_targets_are_eroded(course_of) -> None:
    nominal = course_of(COURSE_YAML, "float")
    robust = robust_course(COURSE_YAML, HALF_WIDTH, 30)
    for s in range(2):
        assert robust.stages[s].won.volume() < nominal.stages[s].won.volume()
        assert robust.stages[s].won.issubset(nominal.stages[s].won)
        E, C = robust.stages[s].sets.E, robust.stages[s].R
        for k in range(1, robust.sets.K + 1, 5):
            assert E[k].issubset(C[k]) and (C[k].is_empty() or E[k].volume() < C[k].volume())
    # The target of a leap is the next stage's E; of a stride within the stage, the stage's own.
    assert robust.target(0, 5, True) is robust.stages[1].sets.E[4]
    assert robust.target(0, 5, False) is robust.stages[0].sets.E[4]
    assert robust.stages[0].deadlock.volume() > nominal.stages[0].deadlock.volume()


@pytest.mark.parametrize("mode", ["uniform", "vertices", "adversarial"])
def test_from_c_k_every_noisy_run_finishes_the_course_within_k_strides(mode) -> None:
    robust = robust_course(COURSE_YAML, HALF_WIDTH, 30)
    rng = np.random.default_rng(4)
    first = robust.stages[0]
    starts = []
    for k in (4, 8, 14, 22):
        pieces = first.P[k].pieces
        if pieces:
            V = pieces[0].vertices.astype(float)
            starts.append((k, rng.dirichlet(np.ones(len(V))) @ V))
    assert len(starts) >= 3
    for k, q in starts:
        assert classify_course_states(robust, 0, q[None, :]).steps[0] == k
        summary = simulate_trials(robust, q, trials=8, noise=[HALF_WIDTH, HALF_WIDTH], noise_mode=mode, seed=k)
        assert summary.counts["goal"] == 8, (k, summary.counts)
        assert max(summary.strides) <= k and summary.worst_margin is not None and summary.worst_margin >= 0


def test_the_nominal_course_promises_nothing_under_the_adversary(course_of) -> None:
    nominal = course_of(COURSE_YAML, "float")
    robust = robust_course(COURSE_YAML, HALF_WIDTH, 30)
    start = (-0.5, 0.3)
    # The robust controller backs up for a longer run-up, then finishes whatever W does.
    run = simulate(robust, start, noise=[HALF_WIDTH, HALF_WIDTH], noise_mode="adversarial")
    assert run.outcome == "goal" and run.strides == 22 and min(run.controls) < 0
    lost = simulate_trials(nominal, start, trials=4, noise=[HALF_WIDTH, HALF_WIDTH], noise_mode="adversarial")
    assert lost.counts["goal"] < 4
