"""Tests of robust courses with apex heights (navreach.courseheights with a disturbance W).

One height gives the robust course's sets and one obstacle the robust apex-height modes',
piece for piece; float and exact agree; and from sampled states of C^(s,h)_k the query's
choice (u, next height, next stage), stepped with the maps written out from their formula
(test_courseheights.maps_of) and disturbed at W's corners, keeps every disturbed next state
in the C of the next mode and finishes the course within k strides.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from navreach import parse_scenario
from navreach.course import course_sets
from navreach.courseheightcontrol import query_course_height_states
from navreach.courseheights import course_height_sets
from navreach.geometry import EXACT, FLOAT, Union
from navreach.heights import height_sets
from navreach.problem import build_course_height_problem, build_course_problem, build_height_problem
from navreach.result import CourseHeightResult
from navreach.store import read_result, write_result
from test_courseheights import COURSE_YAML, ONE_YAML, TWO_YAML, distance_to_boundaries, inside_samples, maps_of, min_steps
from test_heights import NEAR

MODES = {"float": FLOAT, "exact": EXACT}

#: The apex error of scenarios/gap-robust.yaml: 1 cm and 1 cm/s.
HALF_WIDTH = 0.01


def disturbed(text: str, half_width: float = HALF_WIDTH) -> str:
    return text + f"disturbance: {{x: [{-half_width}, {half_width}], xdot: [{-half_width}, {half_width}]}}\n"


#: The gap, then the 0.62 m hurdle, with apex heights 0.65 and 0.85 m and the apex error.
ROBUST_TWO_YAML = disturbed(TWO_YAML)


def robust(course_heights_of, text: str, mode: str = "float", max_steps: int | None = None) -> CourseHeightResult:
    result = course_heights_of(text, mode, max_steps)
    assert result.robust and result.sets.robust
    return result


# -- one height is the robust course; one obstacle is the robust modes -------------------------


@pytest.mark.parametrize("mode", MODES)
def test_one_robust_height_gives_the_robust_courses_sets_piece_for_piece(mode) -> None:
    K = 4 if mode == "float" else 2
    ours = course_height_sets(build_course_height_problem(parse_scenario(disturbed(ONE_YAML)), MODES[mode]), K)
    theirs = course_sets(build_course_problem(parse_scenario(disturbed(COURSE_YAML)), MODES[mode]), K)
    assert ours.robust and theirs.robust
    assert (ours.K, ours.fixed_point, ours.repeats) == (theirs.K, theirs.fixed_point, theirs.repeats)
    for row, stage in zip(ours.stages, theirs.stages, strict=True):
        (one,) = row
        assert one.R == stage.R and one.P == stage.P and one.E == stage.E
        assert one.won == stage.won
        # The last stage's obstacle alone is read off the course (the same sets, cut
        # where the robust recursion of the obstacle alone stops).
        assert one.alone_won.same_set(stage.alone_won) and one.deadlock.same_set(stage.deadlock)


def test_one_obstacle_gives_the_robust_modes_sets_piece_for_piece() -> None:
    one = disturbed(TWO_YAML.split("    - {name: hurdle")[0].replace("x: [-1.0, 3.0]", "x: [-1.0, 2.0]"))
    ours = course_height_sets(build_course_height_problem(parse_scenario(one), FLOAT), 4)
    single = one.replace("  obstacles:\n    - {name: gap, direction: 1, segments: ", "  direction: 1\n  obstacle: ").replace("]]]}\n", "]]]\n")
    theirs = height_sets(build_height_problem(parse_scenario(single), FLOAT), 4)
    assert ours.robust and theirs.robust and (ours.K, ours.fixed_point) == (theirs.K, theirs.fixed_point)
    (row,) = ours.stages
    for mine, mode in zip(row, theirs.modes, strict=True):
        assert mine.R == mode.R and mine.P == mode.P and mine.E == mode.E
        assert mine.deadlock.is_empty()
    (alone,) = ours.alone
    assert [m.R for m in alone.modes] == [m.R for m in theirs.modes] and alone.fixed_point == theirs.fixed_point


def test_float_and_exact_robust_sets_agree(course_heights_of) -> None:
    f, e = robust(course_heights_of, ROBUST_TWO_YAML, "float", 2), robust(course_heights_of, ROBUST_TWO_YAML, "exact", 2)
    assert (f.sets.K, f.sets.fixed_point) == (e.sets.K, e.sets.fixed_point)
    rng = np.random.default_rng(31)
    X = np.column_stack([rng.uniform(-1, 3, 2000), rng.uniform(-1.5, 1.5, 2000)])
    for row_f, row_e in zip(f.sets.stages, e.sets.stages, strict=True):
        for mf, me in zip(row_f, row_e, strict=True):
            for Sf, Se in zip(mf.R + mf.P + mf.E + [mf.deadlock], me.R + me.P + me.E + [me.deadlock], strict=True):
                assert Sf.volume() == pytest.approx(Se.volume(), abs=1e-9)
            far = distance_to_boundaries(mf.R + me.R + mf.E + me.E, X) > 1e-6
            assert min_steps(mf.R, X[far]).tolist() == min_steps(me.R, X[far]).tolist()
            assert min_steps(mf.E, X[far]).tolist() == min_steps(me.E, X[far]).tolist()


def test_the_robust_sets_are_smaller_cumulative_and_their_targets_eroded(course_heights_of) -> None:
    result = robust(course_heights_of, ROBUST_TWO_YAML)
    nominal = course_heights_of(TWO_YAML, "float")
    assert not nominal.robust and nominal.sets.K == result.sets.K
    for s, (row_r, row_n) in enumerate(zip(result.sets.stages, nominal.sets.stages)):
        for h, (r, m) in enumerate(zip(row_r, row_n)):
            assert r.won.issubset(m.won) and r.won.volume() < m.won.volume(), (s, h)
            for k in range(1, result.sets.K + 1):
                assert r.R[k - 1].issubset(r.R[k]), (s, h, k)
                assert r.E[k].issubset(r.R[k]) and r.E[k].volume() < r.R[k].volume(), (s, h, k)
    assert result.sets.target(0, 0, 2, 1, leap=True) is result.sets.stages[1][1].E[1]
    assert result.sets.target(0, 1, 3, 0, leap=False) is result.sets.stages[0][0].E[2]


# -- closed loop under the disturbance ---------------------------------------------------------


def test_noisy_strides_from_c_stay_in_the_next_modes_c_and_finish_the_course(course_heights_of) -> None:
    """From sampled states of C^(s,h)_k, the query's choice with every corner of W after
    each stride keeps the next state in C of the mode it goes to, and with the corners
    drawn at random the run finishes the course within k strides."""
    result = robust(course_heights_of, ROBUST_TWO_YAML)
    maps, heights, last = maps_of(ROBUST_TWO_YAML), result.heights, len(result.sets.stages) - 1
    corners = np.array([[sx, sv] for sx in (-1, 1) for sv in (-1, 1)]) * HALF_WIDTH
    rng = np.random.default_rng(41)
    runs = leaps = changed = 0
    for s0, row in enumerate(result.sets.stages):
        for h0, mode in enumerate(row):
            stage = result.problem.courses[h0].stages[s0]
            for k in range(1, result.sets.K + 1):
                X = inside_samples(mode.P[k], 2, rng)
                X = X[distance_to_boundaries(mode.R + [stage.leap, stage.avoid], X) > NEAR][:3]
                for q0 in X:
                    s, h, q = s0, h0, q0
                    for stride in range(k):
                        (report,) = query_course_height_states(result, q[None, :], s, heights[h])
                        assert report.region == "reachable" and report.steps is not None and report.steps <= k - stride, (s0, h0, q0, stride)
                        assert report.u is not None and report.next_height is not None
                        j = heights.index(report.next_height)
                        A, B = maps[h, j]
                        after = A @ q + B * report.u
                        t = min(report.next_stage, last)
                        # The promise: f(q, u) in E^(t,h')_{steps-1}, so that every corner
                        # of W keeps the next state in C^(t,h')_{steps-1}.
                        assert result.sets.stages[t][j].E[report.steps - 1].contains_points(after[None, :])[0], (s0, h0, q0, stride)
                        assert result.sets.stages[t][j].R[report.steps - 1].contains_points(after + corners).all(), (s0, h0, q0, stride)
                        leaps += report.next_stage != s
                        changed += j != h
                        s, h, q = report.next_stage, j, after + corners[rng.integers(4)]
                        if report.steps == 1:
                            break
                    # The course is finished: the disturbed apex is in the last stage's
                    # leap set (its C_0).
                    (ended,) = query_course_height_states(result, q[None, :], s, heights[h])
                    assert (s, ended.region) == (last, "goal"), (s0, h0, q0, ended)
                    runs += 1
    assert runs >= 30 and leaps > 0 and changed > 0, (runs, leaps, changed)


# -- the result file, query and the commands ---------------------------------------------------


def test_robust_courses_with_heights_round_trip_and_answer_queries(course_heights_of, tmp_path) -> None:
    result = robust(course_heights_of, ROBUST_TWO_YAML)
    path = tmp_path / "robust.h5"
    write_result(result, path)
    back = read_result(path)
    assert isinstance(back, CourseHeightResult) and back.robust
    assert back.sets == result.sets and back.problem == result.problem
    assert back.problem.disturbance == result.problem.disturbance
    X = np.array([[0.5, 0.6], [1.2, 1.0], [-0.5, 0.8], [3.5, 0.0]])
    for s in range(2):
        for y in result.heights:
            assert [r.to_json() for r in query_course_height_states(back, X, s, y)] == [r.to_json() for r in query_course_height_states(result, X, s, y)]
    (leap,) = query_course_height_states(back, X[1:2], 0, 0.65)
    assert (leap.region, leap.next_stage) == ("reachable", 1) and leap.next_height in result.heights and leap.margin > 0


def test_the_commands_say_the_course_with_heights_is_robust(tmp_path) -> None:
    from typer.testing import CliRunner

    from navreach.cli import app

    scenario = tmp_path / "robust-two.yaml"
    scenario.write_text(disturbed(TWO_YAML.replace("max_steps: 3", "max_steps: 2")), encoding="utf-8")
    runner = CliRunner()
    validated = runner.invoke(app, ["validate", str(scenario)])
    assert validated.exit_code == 0 and "of 2 obstacles: gap, hurdle; K = 2, robust to its disturbance W" in validated.output
    out = tmp_path / "robust-two.h5"
    computed = runner.invoke(app, ["compute", str(scenario), "-o", str(out)])
    assert computed.exit_code == 0, computed.output
    assert computed.output.count("C pieces") == 4 and computed.output.count("E area") == 4
    info = runner.invoke(app, ["info", str(out)])
    assert info.exit_code == 0, info.output
    assert "sets: robust (C^(s,h)_k and E^(s,h)_k per stage and apex height), W: x in [-0.01, 0.01], xdot in [-0.01, 0.01]" in info.output
    summary = json.loads(runner.invoke(app, ["info", "--json", str(out)]).stdout)
    assert summary["sets"] == "course-heights"
    assert all("E_measure" in step for stage in summary["stages"] for mode in stage["heights"] for step in mode["steps"])
    queried = runner.invoke(app, ["query", str(out), "1.2", "1.0", "--stage", "0", "--height", "0.65"])
    assert queried.exit_code == 0, queried.output
    row = json.loads(queried.stdout)
    assert (row["region"], row["next_stage"]) == ("reachable", 1) and row["u"] is not None
    nominal = runner.invoke(app, ["compute", str(scenario), "-o", str(out), "--nominal", "-q"])
    assert nominal.exit_code == 0, nominal.output
    again = read_result(out)
    assert isinstance(again, CourseHeightResult) and not again.robust and again.problem.disturbance is None
    info = runner.invoke(app, ["info", str(out)])
    assert "the scenario's disturbance was left out with --nominal" in info.output


def test_a_course_with_heights_without_w_gives_the_cumulative_nominal_sets(course_heights_of) -> None:
    zero = robust(course_heights_of, disturbed(TWO_YAML, 0.0), "float", 2)
    nominal = course_heights_of(TWO_YAML, "float", 2)
    for row_r, row_n in zip(zero.sets.stages, nominal.sets.stages):
        for r, m in zip(row_r, row_n):
            for k in range(3):
                assert r.R[k].same_set(Union([p for Rj in m.R[: k + 1] for p in Rj.pieces], FLOAT, 2)), k
                assert r.E[k].same_set(r.R[k]), k


def test_simulated_trials_with_w_at_its_corners_all_finish_the_course(course_heights_of) -> None:
    """simulate takes the robust sets: from a state of C^(0,0)_3, trials disturbed at W's
    corners and the adversary all finish the course within 3 strides."""
    from navreach.simulate import simulate, simulate_trials

    result = robust(course_heights_of, ROBUST_TWO_YAML)
    start = (-0.2, 0.9)
    (report,) = query_course_height_states(result, np.array([start]), 0, 0.65)
    assert (report.region, report.steps) == ("reachable", 3)
    summary = simulate_trials(result, start, trials=6, noise="W", seed=5, noise_mode="vertices", height=0.65)
    assert list(summary.outcomes) == ["goal"] * 6 and max(summary.strides) <= 3, summary
    adversarial = simulate(result, start, noise="W", noise_mode="adversarial", height=0.65)
    assert adversarial.outcome == "goal" and adversarial.strides <= 3 and adversarial.stages[-1] == 1


def test_the_robust_firmware_keeps_every_disturbed_next_apex_in_c(course_heights_of, tmp_path) -> None:
    """export-firmware takes the robust sets: from every state it answers, its (h', u)
    puts f(q, u) in E of the next mode, so every corner of W keeps the next apex in C."""
    from navreach.firmware import export_firmware
    from test_firmware import CC, _compile_library
    from test_firmware_courseheights import CourseHeightFirmware

    if CC is None:
        pytest.skip("no C compiler (gcc or cc) on PATH")
    result = robust(course_heights_of, ROBUST_TWO_YAML)
    exp = export_firmware(result, tmp_path)
    assert exp.report["robust"] is True
    fw = CourseHeightFirmware(_compile_library(tmp_path))
    maps, last = maps_of(ROBUST_TWO_YAML), len(result.sets.stages) - 1
    corners = np.array([[sx, sv] for sx in (-1, 1) for sv in (-1, 1)]) * HALF_WIDTH
    rng = np.random.default_rng(43)
    answered = 0
    for s in range(last + 1):
        for h in range(len(result.heights)):
            X = np.column_stack([rng.uniform(-1, 3, 800), rng.uniform(-1.5, 1.5, 800)]).astype(np.float32).astype(np.float64)
            for q, (status, u, steps, t, j) in zip(X, fw.many(s, h, X).tolist()):
                if status != 0:
                    continue
                A, B = maps[h, int(j)]
                after = A @ q + B * u
                mode = result.sets.stages[min(int(t), last)][int(j)]
                assert mode.E[int(steps) - 1].contains_points(after[None, :])[0], (s, h, q, u, j)
                assert mode.R[int(steps) - 1].contains_points(after + corners).all(), (s, h, q, u, j)
                answered += 1
    assert answered > 100, answered
