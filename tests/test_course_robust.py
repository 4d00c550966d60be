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
        for k in (3, robust.sets.K):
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


# -- robust courses in scenario files, result files and the commands --------------------------

#: The bundled course with the gap-robust apex error, and a short K to keep it quick.
ROBUST_YAML = COURSE_YAML.replace("max_steps: 30 ", "max_steps: 8 ") + "disturbance: {x: [-0.01, 0.01], xdot: [-0.01, 0.01]}\n"


@pytest.fixture(scope="module")
def robust_file(tmp_path_factory: pytest.TempPathFactory):
    """``(result, file)``: the robust course of ROBUST_YAML, computed and written once."""
    from navreach import compute_reach
    from navreach.store import write_result

    assert "max_steps: 8 " in ROBUST_YAML
    result = compute_reach(parse_scenario(ROBUST_YAML), "float")
    path = tmp_path_factory.mktemp("robust-course") / "robust-course.h5"
    write_result(result, path)
    return result, path


def test_a_robust_course_file_round_trips_and_keeps_its_e_sets(tmp_path, robust_file) -> None:
    from navreach import compute_reach
    from navreach.store import FORMAT_VERSION, read_result, verify_result, write_result

    result, path = robust_file
    assert isinstance(result, CourseResult) and result.robust and result.sets.K == 8
    back = read_result(path)
    assert back == result and back.robust
    for a, b in zip(back.stages, result.stages):
        assert a.sets.E == b.sets.E and a.sets.alone.E == b.sets.alone.E
    assert verify_result(path).format_version == FORMAT_VERSION == 5
    nominal = compute_reach(parse_scenario(ROBUST_YAML), "float", nominal=True)
    assert not nominal.robust and nominal.problem.disturbance is None
    write_result(nominal, tmp_path / "nominal.h5")
    assert read_result(tmp_path / "nominal.h5") == nominal


def test_a_format_4_course_file_still_reads() -> None:
    import h5py

    from navreach.store import verify_result

    from texts import SCENARIOS

    path = SCENARIOS.parent / "tests" / "fixtures" / "format-v4-tiny-course-float.h5"
    with h5py.File(path, "r") as f:
        assert f.attrs["navreach-version"] == 4 and f.attrs["stages"] == 1
    checked = verify_result(path)
    assert checked.format_version == 4 and isinstance(checked.result, CourseResult) and not checked.result.robust
    assert classify_course_states(checked.result, 0, [[0.0, 0.3]]).regions[0] in ("reachable", "lost")


def test_the_commands_on_a_robust_course(tmp_path, robust_file) -> None:
    import json

    from typer.testing import CliRunner

    from navreach.cli import app

    runner = CliRunner()
    scenario = tmp_path / "robust-course.yaml"
    scenario.write_text(ROBUST_YAML, encoding="utf-8")
    done = runner.invoke(app, ["compute", str(scenario), "-o", str(tmp_path / "short.h5"), "--max-steps", "2"])
    assert done.exit_code == 0, done.stderr
    lines = done.stdout.splitlines()
    assert " ".join(lines[2].split()) == "k C pieces C area P pieces P area P vertices E area"
    h5 = robust_file[1]
    info = runner.invoke(app, ["info", str(h5)])
    assert "sets: robust course (C^(s)_k and E^(s)_k per stage), W: x in [-0.01, 0.01], xdot in [-0.01, 0.01]" in info.stdout.splitlines()
    q = runner.invoke(app, ["query", str(h5), "--stage", "1", "--", "1.6", "0.6"])
    assert q.exit_code == 0, q.stderr
    assert json.loads(q.stdout)["stage"] == 1
    trials = runner.invoke(app, ["simulate", str(h5), "--start", "1.6,0.6", "--stage", "1", "--noise", "W", "--noise-mode", "adversarial", "--trials", "4"])
    assert trials.exit_code == 0, trials.stderr
    assert "trials: 4 from x=1.6000 xdot=0.6000 (stage 1), policy navreach, robust sets, at most 18 strides" in trials.stdout.splitlines()
    exported = json.loads(runner.invoke(app, ["export", str(h5), "-o", "-"]).stdout)
    assert exported["robust"] and {"C", "E", "P", "DL"} <= {s["set"] for s in exported["sets"]} and "R" not in {s["set"] for s in exported["sets"]}


def test_the_firmware_of_a_robust_course_says_it_is_robust(tmp_path, robust_file) -> None:
    import json

    from navreach.firmware import export_firmware

    result, _ = robust_file
    export_firmware(result, tmp_path)
    report = json.loads((tmp_path / "navreach_report.json").read_text(encoding="utf-8"))
    assert report["robust"] is True and report["stages"] == len(result.stages)
    # Each stage's embedded header says so too.
    source = (tmp_path / "navreach.c").read_text(encoding="utf-8")
    for s in range(len(result.stages)):
        assert f"#define NAVREACH_S{s}_ROBUST 1" in source
    assert source.count("; robust (C_k: done within k strides for every w in W;") == len(result.stages) and "nominal" not in source
