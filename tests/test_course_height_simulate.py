"""Closed-loop runs of a course with apex heights (navreach.simulate on a
CourseHeightResult), their run files (format 5) and ``navreach simulate`` on such a result.

Every stride of a run is checked against the map between apex heights written out here
from its formula, and every state against the sets of its own mode (stage, height).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from navreach.cli import app
from navreach.courseheightcontrol import classify_course_height_states, course_height_relation
from navreach.errors import NavreachError
from navreach.result import CourseHeightResult
from navreach.runs import check_run, parse_run, read_run, write_run
from navreach.simulate import simulate, simulate_trials, trial_seed
from test_height_simulate import stride_by_formula

#: The fixture's start: navreach rises to 0.85 m, leaps the gap, then the hurdle.
START = (-0.9, 1.0)

#: A state of the deadlock set of stage 0 at 0.65 m (the centre of one of its pieces):
#: past the gap too fast for the hurdle.
DEADLOCK = (1.1345, 0.8287)


def check_strides(result: CourseHeightResult, run) -> None:
    """Each stride is the map between its two apex heights, and each state has the region
    and steps of its own mode's sets."""
    heights = run.heights
    assert heights is not None and len(heights) == len(run.records)
    for s, nxt in zip(run.records, run.records[1:]):
        expected = stride_by_formula(result, s.state, s.u, s.height, nxt.height)  # type: ignore[arg-type]  # it reads the hopper
        assert np.allclose(nxt.state, expected, atol=1e-12, rtol=0), (s, nxt)
    for s in run.records:
        where = classify_course_height_states(result, result.heights.index(s.height), s.stage, [s.state])[0]
        assert (where.region, where.steps) == (s.region, s.steps), s


def test_navreach_rises_leaps_the_gap_and_then_the_hurdle(course_high: CourseHeightResult) -> None:
    run = simulate(course_high, START)
    assert run.outcome == "goal" and run.strides == 3 and run.hit is None
    # The start's height is start.height (0.65 m); the run rises to 0.85 m and changes
    # stage after the stride from a leap state over the gap.
    assert run.heights == [0.65, 0.85, 0.85, 0.85] and run.stages == [0, 0, 0, 1]
    assert run.steps_to_go == [3, 2, 1, 0] and run.regions == ["reachable"] * 3 + ["goal"]
    check_strides(course_high, run)
    for s, nxt in zip(run.records, run.records[1:]):
        h, j = course_high.heights.index(s.height), course_high.heights.index(nxt.height)
        where = classify_course_height_states(course_high, h, s.stage, [s.state])[0]
        relation, leap = course_height_relation(course_high, s.stage, h, list(s.state), s.steps, where.leap)
        assert nxt.stage == (s.stage + 1 if leap else s.stage)
        assert any(lo - 1e-12 <= s.u <= hi + 1e-12 for lo, hi in dict(relation)[j])
        assert s.margin is not None and s.margin > 0


def test_exact_runs_equal_float_runs(course_high: CourseHeightResult, course_high_exact: CourseHeightResult) -> None:
    for start, height in ((START, 0.65), ((-0.4, 0.6), 0.85)):
        floating, exact = (simulate(r, start, height=height) for r in (course_high, course_high_exact))
        assert exact.outcome == floating.outcome and exact.strides == floating.strides
        assert exact.heights == floating.heights and exact.stages == floating.stages
        assert exact.steps_to_go == floating.steps_to_go and exact.regions == floating.regions
        assert np.allclose(exact.control_array, floating.control_array, atol=1e-9, rtol=0)
        check_strides(course_high_exact, exact)


def test_a_run_from_a_deadlock_state_stops_there_and_says_so(tmp_path: Path, course_high: CourseHeightResult) -> None:
    stuck = simulate(course_high, DEADLOCK)
    # J is empty in a deadlock state: the set policies stop at once.
    assert (stuck.outcome, stuck.strides, stuck.regions, stuck.stages, stuck.heights) == ("lost", 0, ["deadlock"], [0], [0.65])
    path = tmp_path / "stuck.json"
    write_run(stuck, path)
    assert json.loads(path.read_text(encoding="utf-8"))["regions"] == ["deadlock"]
    assert read_run(path).regions == ["deadlock"]
    # Accelerating on leaps the gap into stage 1 and hits the hurdle.
    pushed = simulate(course_high, DEADLOCK, "max-accel")
    assert pushed.outcome == "obstacle" and pushed.hit == "hurdle" and pushed.stages[-1] == 1
    assert pushed.regions[0] == "deadlock" and set(pushed.heights) == {0.65}
    check_strides(course_high, pushed)


def test_the_constant_policies_keep_the_height(course_high: CourseHeightResult) -> None:
    outcomes = {}
    for policy, height in (("max-accel", 0.65), ("max-accel", 0.85), ("max-decel", 0.65)):
        run = simulate(course_high, START, policy, height=height)
        assert set(run.heights) == {height}
        check_strides(course_high, run)
        outcomes[policy, height] = run.outcome
    # At full acceleration the 0.85 m apex clears both obstacles from the start; the
    # 0.65 m one does not, which is why navreach rises.
    assert outcomes["max-accel", 0.85] == "goal" and outcomes["max-accel", 0.65] != "goal"


def test_relation_random_finishes_in_the_fewest_strides(course_high: CourseHeightResult) -> None:
    seen = set()
    for seed in range(5):
        run = simulate(course_high, START, "relation-random", seed=seed)
        assert run.outcome == "goal" and run.strides == 3 and run.stages[-1] == 1, seed
        check_strides(course_high, run)
        seen.add((tuple(run.heights), tuple(run.controls)))
    assert len(seen) > 1


def test_noisy_trials_repeat_one_by_one(course_high: CourseHeightResult) -> None:
    summary = simulate_trials(course_high, START, trials=5, noise=[0.002, 0.002], seed=3, noise_mode="vertices")
    assert summary.start_height == 0.65 and summary.start_stage == 0 and summary.trials == 5
    alone = simulate(course_high, START, noise=[0.002, 0.002], seed=trial_seed(3, 2), noise_mode="vertices")
    assert alone.outcome == summary.outcomes[2] and alone.strides == summary.strides[2]
    adversarial = simulate(course_high, START, noise=[0.002, 0.002], noise_mode="adversarial")
    assert adversarial.outcome in ("goal", "lost", "obstacle") and adversarial.stages[0] == 0


def test_a_start_in_stage_1_and_a_bad_stage(course_high: CourseHeightResult) -> None:
    run = simulate(course_high, (1.6, 0.9), stage=1, height=0.85)
    assert run.stages[0] == 1 and set(run.stages) == {1}
    check_strides(course_high, run)
    with pytest.raises(NavreachError, match="stage 2 is out of range"):
        simulate(course_high, START, stage=2)


def test_a_run_file_keeps_stages_and_heights_and_is_checked(tmp_path: Path, course_high: CourseHeightResult) -> None:
    run = simulate(course_high, START)
    path = tmp_path / "run.json"
    write_run(run, path)
    data = json.loads(path.read_text(encoding="utf-8"))
    assert data["format"] == 5 and data["stages"] == [0, 0, 0, 1] and data["heights"] == [0.65, 0.85, 0.85, 0.85]
    back = read_run(path)
    assert (back.stages, back.heights, back.regions) == (run.stages, run.heights, run.regions)
    check_run(course_high, back)
    bad = [
        ({"stages": [0, 0, 1, 2]}, "it reaches stage 2, this course has stages 0 to 1"),
        ({"heights": [0.65, 0.75, 0.85, 0.85]}, "its apex height 0.75 m at stride 1 is not one of the scenario's"),
        ({"heights": None}, "it records no apex heights"),
        ({"scenario_sha256": None}, "records its scenario's SHA-256"),
    ]
    for edit, fragment in bad:
        with pytest.raises(NavreachError, match="not a run of scenario 'course-high-test'") as info:
            check_run(course_high, parse_run({**data, **edit}, "run.json"))
        assert fragment in str(info.value) and "\n" not in str(info.value)


# -- the command ------------------------------------------------------------------------------


def invoke(*args: object):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_simulate_command_on_a_course_with_apex_heights(tmp_path: Path, course_high_h5: Path) -> None:
    target = tmp_path / "run.json"
    result = invoke("simulate", course_high_h5, "-o", target)
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].startswith("stride 0: stage=0 x=-0.9000 xdot=1.0000 height=0.65 region=reachable steps=3 u=0.500")
    assert lines[3].startswith("stride 3: stage=1 ") and " height=0.85 region=goal " in lines[3]
    assert lines[-1].startswith("outcome: goal after 3 strides")
    assert read_run(target).stages == [0, 0, 0, 1]
    high = invoke("simulate", course_high_h5, "--start=-0.9,1.0,0.85", "--policy", "max-accel")
    assert high.exit_code == 0, high.stderr
    assert high.stdout.splitlines()[0].startswith("stride 0: stage=0 x=-0.9000 xdot=1.0000 height=0.85 ")
    trials = invoke("simulate", course_high_h5, "--trials", "3", "--noise", "0.001,0.001")
    assert trials.exit_code == 0, trials.stderr
    assert trials.stdout.splitlines()[0].startswith("trials: 3 from x=-0.9000 xdot=1.0000 at apex height 0.65 m, policy navreach")
    stuck = invoke("simulate", course_high_h5, f"--start={DEADLOCK[0]},{DEADLOCK[1]}")
    assert stuck.exit_code == 0, stuck.stderr
    assert " region=deadlock " in stuck.stdout.splitlines()[0] and stuck.stdout.splitlines()[-1] == "outcome: lost after 0 strides"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--start=-0.9,1.0,0.7"], "{h5}: --start: apex height 0.7 is not one of the result's apex heights (0.65, 0.85 m)"),
        (["--start=-0.9,1.0,0.65,1"], "--start needs 2 or 3 comma-separated numbers (x,xdot[,height]); got 4: -0.9,1.0,0.65,1"),
    ],
    ids=["not-a-height", "four"],
)
def test_simulate_command_refuses_a_bad_start_in_one_line(tmp_path: Path, course_high_h5: Path, args: list[str], message: str) -> None:
    result = invoke("simulate", course_high_h5, *args, "-o", tmp_path / "run.json")
    assert result.exit_code == 1
    assert result.stderr.splitlines() == [f"navreach: error: {message.format(h5=course_high_h5)}"]
    assert list(tmp_path.iterdir()) == []


def test_simulate_command_refuses_a_stage_out_of_range(tmp_path: Path, course_high_h5: Path) -> None:
    result = invoke("simulate", course_high_h5, "--stage", "2", "-o", tmp_path / "run.json")
    assert result.exit_code == 2 and "stage 2 is out of range: a course of 2 obstacles has stages 0 to 1" in result.stderr
    assert list(tmp_path.iterdir()) == []
