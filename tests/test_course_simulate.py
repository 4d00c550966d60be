"""Tests of closed-loop runs through an obstacle course (navreach.simulate, the run
file's stages, the scenario's start stage and ``navreach simulate`` on a course).

The runs are judged by what the sets promise (steps go down by one each stride, to the
end of the course; the stage moves on after a stride from a leap state) and by what a
course of one obstacle must be: the one-obstacle run, stride for stride.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from navreach import parse_scenario
from navreach.cli import app
from navreach.control import classify_course_state
from navreach.errors import NavreachError, QueryError, ScenarioError
from navreach.runs import check_run, read_run, write_run
from navreach.simulate import simulate, simulate_trials
from navreach.store import write_result

from clicheck import assert_error, assert_usage_error
from texts import TINY_YAML, as_course, bundled

COURSE_YAML = bundled("course-gap-hurdle")

#: A start from which accelerating at the maximum leaps the gap too fast (into the
#: deadlock set) and hits the hurdle, while navreach brakes between the obstacles.
BRAKING_START = (-0.4, 0.6)


def test_navreach_runs_the_course_stage_by_stage(course_of) -> None:
    course = course_of(COURSE_YAML, "float")
    run = simulate(course, BRAKING_START)
    assert (run.outcome, run.strides, run.hit) == ("goal", 5, None)
    assert run.stages == [0, 0, 0, 0, 1, 1]
    # Theorem 1 per stage: the strides to the end of the course go down by one each stride.
    assert run.steps_to_go == [5, 4, 3, 2, 1, 0]
    assert run.regions == ["reachable"] * 5 + ["goal"]
    # The stage moves on after the stride from the leap state over the gap, and only then.
    for record, following in zip(run.records, run.records[1:]):
        state = classify_course_state(course, record.stage, record.state)
        assert following.stage == record.stage + int(state.leap)
    # It brakes before the gap and between the obstacles, where max-accel does not.
    assert min(run.controls[2:]) < 0
    assert all(m is not None and m > 0 for m in (r.margin for r in run.records[:-1]))


def test_max_accel_leaps_the_gap_into_deadlock_and_hits_the_hurdle(course_of) -> None:
    course = course_of(COURSE_YAML, "float")
    run = simulate(course, BRAKING_START, "max-accel")
    assert (run.outcome, run.hit, run.strides) == ("obstacle", "hurdle", 4)
    assert run.regions[3] == "deadlock" and run.stages == [0, 0, 0, 0, 1]
    back = simulate(course, (0.45, 0.9), "max-decel")
    assert (back.outcome, back.hit) == ("obstacle", "gap")
    # navreach stops at once in a deadlock state: J is empty there.
    stuck = simulate(course, (0.45, 0.9))
    assert (stuck.outcome, stuck.strides, stuck.regions) == ("lost", 0, ["deadlock"])


def test_every_choice_of_the_relation_finishes_the_course_in_time(course_of) -> None:
    course = course_of(COURSE_YAML, "float")
    for seed in range(5):
        run = simulate(course, (-0.5, 0.3), "relation-random", seed=seed)
        assert (run.outcome, run.strides) == ("goal", 7)
        assert run.steps_to_go == list(range(7, -1, -1))


def test_a_run_from_a_later_stage(course_of) -> None:
    course = course_of(COURSE_YAML, "float")
    run = simulate(course, (1.6189, 0.6239), stage=1)
    assert run.stages[0] == 1 and run.outcome == "goal" and run.strides == 1
    with pytest.raises(QueryError, match="stage 2 is out of range"):
        simulate(course, (1.6, 0.6), stage=2)


def test_a_course_of_one_obstacle_runs_as_the_one_obstacle_result(result_of, course_of) -> None:
    single = result_of(TINY_YAML, "float")
    course = course_of(as_course(TINY_YAML), "float")
    for policy in ("navreach", "max-accel", "relation-random"):
        a, b = simulate(single, (0.2, 0.6), policy, seed=3), simulate(course, (0.2, 0.6), policy, seed=3)
        assert (a.outcome, a.apex_states, a.controls, a.steps_to_go, a.regions) == (b.outcome, b.apex_states, b.controls, b.steps_to_go, b.regions)
        assert b.stages == [0] * len(b.records)
    with pytest.raises(QueryError, match="its only stage is 0"):
        simulate(single, (0.2, 0.6), stage=1)


def test_trials_through_the_course(course_of) -> None:
    course = course_of(COURSE_YAML, "float")
    summary = simulate_trials(course, BRAKING_START, trials=12, noise=[0.003, 0.003], seed=1)
    assert summary.counts["goal"] == 12 and summary.hit_counts == {}
    baseline = simulate_trials(course, BRAKING_START, "max-accel", trials=6, noise=[0.003, 0.003])
    assert baseline.counts["obstacle"] == 6 and baseline.hit_counts == {"hurdle": 6}
    assert baseline.to_json()["hits"] == {"hurdle": 6}
    # Trial i is simulate with the trial's seed, through the stages too.
    adversary = simulate_trials(course, BRAKING_START, trials=3, noise=[0.003, 0.003], noise_mode="adversarial")
    assert adversary.trials == 3 and all(o in ("goal", "obstacle", "lost") for o in adversary.outcomes)


def test_a_course_run_file_keeps_its_stages_and_what_it_hit(tmp_path: Path, course_of, result_of) -> None:
    course = course_of(COURSE_YAML, "float")
    run = simulate(course, BRAKING_START, "max-accel")
    path = tmp_path / "run.json"
    write_run(run, path)
    data = json.loads(path.read_text(encoding="utf-8"))
    assert data["format"] == 5 and data["heights"] is None and data["stages"] == [0, 0, 0, 0, 1] and data["hit"] == "hurdle"
    again = read_run(path)
    assert (again.stages, again.hit, again.apex_states) == (run.stages, run.hit, run.apex_states)
    check_run(course, again)
    with pytest.raises(NavreachError, match="not a run of scenario 'tiny'"):
        check_run(result_of(TINY_YAML, "float"), again)
    # A run that claims a stage the course does not have.
    data["stages"] = [0, 1, 2, 2, 2]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(NavreachError, match="it reaches stage 2, this course has stages 0 to 1"):
        check_run(course, read_run(bad))


def test_the_start_of_a_course_may_name_its_stage(course_of) -> None:
    assert "start: {x: -0.4, xdot: 0.6}" in COURSE_YAML  # the edits below change the start
    text = COURSE_YAML.replace("start: {x: -0.4, xdot: 0.6}", "start: {x: 1.6189, xdot: 0.6239, stage: 1}")
    scenario = parse_scenario(text)
    assert scenario.start_stage == 1 and parse_scenario(COURSE_YAML).start_stage == 0
    course = course_of(text, "float", 3)
    run = simulate(course, scenario.start)
    assert run.stages == [1, 1] and run.outcome == "goal"
    # Another start than the scenario's is of stage 0 unless told.
    assert simulate(course, (-0.4, 0.6), steps=0).stages == [0]


@pytest.mark.parametrize(
    ("start", "fragment"),
    [
        ("{x: -0.5, xdot: 0.3, stage: 2}", "start.stage: stage 2 is out of range: a course of 2 obstacles has stages 0 to 1"),
        ("{x: -0.5, xdot: 0.3, stage: 0.5}", "start.stage: must be an integer >= 0"),
        ("{x: -0.5, xdot: 0.3, stage: -1}", "start.stage: must be an integer >= 0"),
        ("{x: -0.5, xdot: 0.3, stage: one}", "start.stage: must be an integer >= 0"),
    ],
    ids=["out-of-range", "fraction", "negative", "word"],
)
def test_bad_start_stages_name_the_key(start: str, fragment: str) -> None:
    with pytest.raises(ScenarioError, match=fragment):
        parse_scenario(COURSE_YAML.replace("start: {x: -0.4, xdot: 0.6}", f"start: {start}"))


def test_one_obstacle_has_the_one_start_stage_0() -> None:
    text = TINY_YAML + "start: {x: -0.5, xdot: 0.3, stage: 1}\n"
    with pytest.raises(ScenarioError, match="start.stage: stage 1 is out of range: one obstacle has the one stage 0"):
        parse_scenario(text)


# -- the command -----------------------------------------------------------------------------

runner = CliRunner()


@pytest.fixture(scope="module")
def course_file(tmp_path_factory: pytest.TempPathFactory, course_of) -> Path:
    target = tmp_path_factory.mktemp("course-run") / "course.h5"
    write_result(course_of(COURSE_YAML, "float"), target)
    return target


def test_simulate_prints_the_stage_of_each_stride_and_the_obstacle_hit(tmp_path: Path, course_file: Path) -> None:
    result = runner.invoke(app, ["simulate", str(course_file), "--start", "-0.4,0.6", "--policy", "max-accel", "-o", str(tmp_path / "r.json")])
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].startswith("stride 0: stage=0 x=-0.4000 xdot=0.6000 region=reachable steps=5")
    assert lines[3].startswith("stride 3: stage=0 x=1.2172 xdot=0.9000 region=deadlock steps=-")
    assert lines[4].startswith("stride 4: stage=1 ")
    assert lines[-1] == "outcome: obstacle (hurdle) after 4 strides"
    assert read_run(tmp_path / "r.json").hit == "hurdle"
    trials = runner.invoke(app, ["simulate", str(course_file), "--start", "-0.4,0.6", "--policy", "max-accel", "--trials", "3"])
    assert trials.exit_code == 0, trials.stderr
    assert "obstacles hit: hurdle 3" in trials.stdout.splitlines()


def test_simulate_stage_out_of_range_is_a_usage_error(tmp_path: Path, course_file: Path) -> None:
    assert_usage_error(runner.invoke(app, ["simulate", str(course_file), "--stage", "2"]), "--stage", "stage 2 is out of range")
    out = tmp_path / "r.json"
    assert_usage_error(runner.invoke(app, ["simulate", str(course_file), "--stage", "5", "-o", str(out)]), "--stage")
    assert not out.exists()
    assert_error(runner.invoke(app, ["simulate", str(course_file), "--start", "0.0,0.3", "--noise", "W"]), "has no disturbance key")


def test_braking_start_is_where_max_accel_fails(course_of) -> None:
    """The documented example of the README and make run: a different fate for each policy."""
    course = course_of(COURSE_YAML, "float")
    assert classify_course_state(course, 0, BRAKING_START).steps == 5
    assert np.isclose(simulate(course, BRAKING_START, "max-accel").records[3].state[1], 0.9)
