"""Tests of navreach.courseheights: obstacle courses whose mode is the pair (stage, height)."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from navreach import parse_scenario
from navreach.course import course_sets
from navreach.courseheights import CourseHeightSets, course_height_sets
from navreach.errors import OptionError, ScenarioError
from navreach.geometry import EXACT, FLOAT, Union
from navreach.heights import height_sets
from navreach.precheck import check_scenario_sets
from navreach.problem import CourseHeightProblem, build_course_height_problem, build_course_problem, build_height_problem, missing_leaps
from navreach.result import compute_course_heights

MODES = {"float": FLOAT, "exact": EXACT}

#: The gap, then a low hurdle (0.62 m) that the 0.65 m apex clears only fast, with a
#: second apex height 0.2 m higher; three strides keep the exact runs small.
TWO_YAML = """\
name: gap-then-high-hurdle
hopper: {apex_heights: [0.65, 0.85], touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]}
task:
  domain: {x: [-1.0, 3.0], xdot: [-1.5, 1.5]}
  max_steps: 3
  obstacles:
    - {name: gap, direction: 1, segments: [[[1.0, 0.32], [1.3, 0.32]]]}
    - {name: hurdle, direction: 1, segments: [[[2.0, 0.62], [2.1, 0.62]]]}
"""

#: The same course with the one height 0.65 m as a list, and as the course's apex_height.
ONE_YAML = TWO_YAML.replace("apex_heights: [0.65, 0.85]", "apex_heights: [0.65]")
COURSE_YAML = TWO_YAML.replace("apex_heights: [0.65, 0.85]", "apex_height: 0.65")


@functools.cache
def problem_of(text: str, mode: str) -> CourseHeightProblem:
    return build_course_height_problem(parse_scenario(text), MODES[mode])


@functools.cache
def sets_of(text: str, mode: str, max_steps: int = 3) -> CourseHeightSets:
    return course_height_sets(problem_of(text, mode), max_steps)


def same_sets(a: list[Union], b: list[Union]) -> bool:
    return len(a) == len(b) and all(x.same_set(y) for x, y in zip(a, b))


# -- the combination reads and builds ----------------------------------------------------------


def test_a_course_with_apex_heights_reads_and_builds_per_height() -> None:
    scenario = parse_scenario(TWO_YAML)
    assert scenario.course is not None and scenario.heights == (0.65, 0.85)
    problem = problem_of(TWO_YAML, "float")
    assert problem.heights == (0.65, 0.85) and problem.transitions == ((0, 1), (0, 1))
    assert len(problem.courses) == 2 and len(problem.stages) == 2
    # The 0.85 m orbit clears the hurdle at speeds the 0.65 m one does not: a larger leap set.
    low, high = (course.stages[1].leap.volume() for course in problem.courses)
    assert high > low + 0.1


def test_the_builders_refuse_what_is_not_the_combination() -> None:
    with pytest.raises(OptionError, match="not an obstacle course with apex heights"):
        build_course_height_problem(parse_scenario(COURSE_YAML), FLOAT)
    for build in (build_course_problem, build_height_problem):
        with pytest.raises(OptionError, match="a course with apex heights has a problem per stage and height"):
            build(parse_scenario(TWO_YAML), FLOAT)


def test_a_leap_set_that_misses_the_domain_names_the_obstacle_and_the_height() -> None:
    text = TWO_YAML.replace("x: [-1.0, 3.0]", "x: [-1.0, 1.9]").replace("[[[2.0, 0.62], [2.1, 0.62]]]", "[[[1.7, 0.62], [1.8, 0.62]]]")
    text = text.replace("xdot: [-1.5, 1.5]", "xdot: [-0.05, 0.05]")
    with pytest.raises(ScenarioError) as info:
        build_course_height_problem(parse_scenario(text), FLOAT)
    assert info.value.key.startswith("task.obstacles[") and "at any apex height" in info.value.problem
    with pytest.raises(ScenarioError) as checked:
        check_scenario_sets(parse_scenario(text))
    assert str(checked.value) == str(info.value)


#: TWO_YAML at walking speeds: at 0.65 m no state passes over the hurdle (0.64 m/s needed).
SLOW_YAML = TWO_YAML.replace("xdot: [-1.5, 1.5]", "xdot: [-1.5, 0.6]")


def test_a_leap_set_that_misses_the_domain_at_one_height_leaves_that_height_without_a_leap() -> None:
    """States at that height must change height first; at every height it is an error."""
    problem = build_course_height_problem(parse_scenario(SLOW_YAML), FLOAT)
    low, high = (course.stages[1] for course in problem.courses)
    assert low.goal.is_empty() and low.leap.is_empty() and not high.leap.is_empty()
    assert missing_leaps(problem) == [
        "task.obstacles[1] (hurdle): at apex height 0.65 m its leap set G does not meet the domain D:"
        " no leap over it at that height (states there must change height first)"
    ]
    check_scenario_sets(parse_scenario(SLOW_YAML))  # validate agrees
    sets = course_height_sets(problem, 2)
    before = sets.stages[1][0]
    assert before.R[0].is_empty() and before.R[1].volume() > 0.01
    # Every stride from R^(1,0.65)_1 finishes at 0.85 m: only the higher height's leap set is a target.
    assert sets.target(1, 0, 1, 0, leap=False).is_empty() and not sets.target(1, 0, 1, 1, leap=False).is_empty()
    with pytest.raises(ScenarioError, match=r"task\.obstacles\[1\]: its leap set G does not meet the domain D at any apex height"):
        build_course_height_problem(parse_scenario(SLOW_YAML.replace("apex_heights: [0.65, 0.85]", "apex_heights: [0.65]")), FLOAT)


# -- one height is the course; one obstacle is the modes ---------------------------------------


@pytest.mark.parametrize("mode", MODES)
def test_one_height_gives_the_courses_sets(mode) -> None:
    ours = sets_of(ONE_YAML, mode, 6 if mode == "float" else 3)
    theirs = course_sets(build_course_problem(parse_scenario(COURSE_YAML), MODES[mode]), 6 if mode == "float" else 3)
    assert (ours.K, ours.fixed_point, ours.repeats) == (theirs.K, theirs.fixed_point, theirs.repeats)
    for row, stage in zip(ours.stages, theirs.stages):
        (one,) = row
        assert same_sets(one.R, stage.R) and same_sets(one.P, stage.P)
        assert one.won.same_set(stage.won) and one.alone_won.same_set(stage.alone_won)
        assert one.deadlock.same_set(stage.deadlock)


def test_one_obstacle_gives_the_modes_sets() -> None:
    one = TWO_YAML.split("    - {name: hurdle")[0].replace("x: [-1.0, 3.0]", "x: [-1.0, 2.0]")
    ours = course_height_sets(build_course_height_problem(parse_scenario(one), FLOAT), 3)
    single = one.replace("  obstacles:\n    - {name: gap, direction: 1, segments: ", "  direction: 1\n  obstacle: ").rstrip()[:-1] + "\n"
    theirs = height_sets(build_height_problem(parse_scenario(single), FLOAT), 3)
    for mine, mode in zip(ours.stages[0], theirs.modes):
        assert same_sets(mine.R, mode.R) and same_sets(mine.P, mode.P)
        assert mine.deadlock.is_empty()


def test_float_and_exact_agree() -> None:
    f, e = sets_of(TWO_YAML, "float"), sets_of(TWO_YAML, "exact")
    assert (f.K, f.fixed_point, f.repeats) == (e.K, e.fixed_point, e.repeats)
    for row_f, row_e in zip(f.stages, e.stages):
        for mf, me in zip(row_f, row_e):
            for Rf, Re in zip(mf.R + mf.P + [mf.deadlock], me.R + me.P + [me.deadlock]):
                assert Rf.volume() == pytest.approx(Re.volume(), abs=1e-9)
    rng = np.random.default_rng(5)
    X = np.column_stack([rng.uniform(-1, 3, 2000), rng.uniform(-1.5, 1.5, 2000)])
    for row_f, row_e in zip(f.stages, e.stages):
        for mf, me in zip(row_f, row_e):
            far = distance_to_boundaries(mf.R + me.R, X) > 1e-6
            assert min_steps(mf.R, X[far]).tolist() == min_steps(me.R, X[far]).tolist()


def test_a_second_height_only_adds_states() -> None:
    one, two = sets_of(ONE_YAML, "float"), sets_of(TWO_YAML, "float")
    rng = np.random.default_rng(2)
    for row_one, row_two in zip(one.stages, two.stages):
        X = inside_samples(row_one[0].won, 20, rng)
        X = X[distance_to_boundaries([row_one[0].won, row_two[0].won], X) > 1e-6]
        assert row_two[0].won.contains_points(X).all()
    assert two.stages[0][0].won.volume() > one.stages[0][0].won.volume() + 0.01


def test_targets_follow_the_stage_and_the_next_height() -> None:
    sets = sets_of(TWO_YAML, "float")
    assert sets.target(0, 0, 2, 1, leap=True) is sets.stages[1][1].R[1]
    assert sets.target(0, 1, 2, 0, leap=False) is sets.stages[0][0].R[1]
    assert sets.target(1, 0, 1, 1, leap=True) is sets.stages[1][1].R[0]
    with pytest.raises(ValueError, match="needs no control"):
        sets.target(0, 0, 0, 0, leap=False)


def test_the_recursion_stops_at_max_steps_and_reports_each_step() -> None:
    reports = []
    sets = course_height_sets(problem_of(TWO_YAML, "float"), 2, reports.append)
    assert sets.K == 2 and not sets.fixed_point and [r.k for r in reports] == [1, 2]
    assert all(r.R[s][h] is sets.stages[s][h].R[r.k] for r in reports for s in range(2) for h in range(2))


def test_the_recursion_stops_when_every_mode_is_empty() -> None:
    # A strip of fast states one stride long: every stride leaves D, so R_1 is empty.
    text = TWO_YAML.replace("xdot: [-1.5, 1.5]", "xdot: [1.2, 1.5]").replace("x: [-1.0, 3.0]", "x: [0.0, 1.0]")
    text = text.replace("[[[1.0, 0.32], [1.3, 0.32]]]", "[[[0.5, 0.32], [0.55, 0.32]]]").replace(
        "[[[2.0, 0.62], [2.1, 0.62]]]", "[[[0.9, 0.4], [0.95, 0.4]]]"
    )
    sets = course_height_sets(build_course_height_problem(parse_scenario(text), FLOAT), 10)
    assert (sets.K, sets.fixed_point, sets.repeats) == (1, True, None)
    assert not sets.stages[1][1].R[0].is_empty()


# -- a forward search that never uses the recursion --------------------------------------------


def unit(A, b) -> tuple[np.ndarray, np.ndarray]:
    A, b = np.asarray(A, dtype=float), np.asarray(b, dtype=float)
    norms = np.linalg.norm(A, axis=1)
    return A / norms[:, None], b / norms


def distance_to_boundaries(unions: list[Union], X: np.ndarray) -> np.ndarray:
    d = np.full(len(X), np.inf)
    for u in unions:
        for p in u.pieces:
            A, b = unit(p.A.astype(float), p.b.astype(float))
            d = np.minimum(d, np.min(np.abs(b[:, None] - A @ X.T), axis=0))
    return d


def min_steps(R: list[Union], X: np.ndarray) -> np.ndarray:
    out = np.full(len(X), -1)
    for k in range(len(R) - 1, -1, -1):
        out[R[k].contains_points(X)] = k
    return out


def maps_of(text: str) -> dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]:
    """The apex maps between every pair of heights, from the formulas of the issue."""
    m = parse_scenario(text).hopper
    assert m is not None
    g, y_td, uT = m.gravity, m.touchdown_height, m.stance_time
    maps = {}
    for h, y in enumerate(m.heights):
        for j, y_next in enumerate(m.heights):
            tau_d, tau_u = math.sqrt(2 * (y - y_td) / g), math.sqrt(2 * (y_next - y_td) / g)
            maps[h, j] = (np.array([[1.0, tau_d + uT + tau_u], [0.0, 1.0]]), np.array([uT * uT / 2 + uT * tau_u, uT]))
    return maps


def forward_search(text: str, s: int, h: int, q: np.ndarray, controls: np.ndarray, K: int) -> int | None:
    """The fewest strides (<= K) to finish the course from (s, h, q) along plans of grid
    controls and next heights, from the stage sets L, A and G and the maps alone.

    Breadth first over (stage, height, state): a leap state of stage s (in ``L_{s,h}``)
    lands in stage s+1, a state of the free space ``D \\ (A u G)`` stays in its stage,
    any other state fails; a state of the last stage's L has finished.
    """
    problem = problem_of(text, "float")
    maps, last = maps_of(text), len(problem.stages) - 1
    heights = range(len(problem.heights))
    (xlo, xhi), (vlo, vhi) = [(-1.0, 3.0), (-1.5, 1.5)]

    def sets(s: int, h: int):
        stage = problem.courses[h].stages[s]
        return stage.leap, stage.avoid, stage.goal

    frontier = {(s, h): q[None, :]}
    for k in range(1, K + 1):
        nxt: dict[tuple[int, int], list[np.ndarray]] = {}
        for (stage, here), X in frontier.items():
            leap, avoid, goal = sets(stage, here)
            leaping = leap.contains_points(X) if stage < last else np.zeros(len(X), bool)
            for there in heights:
                A, B = maps[here, there]
                Y = (X[:, None, :] @ A.T + np.multiply.outer(controls, B)[None, :, :]).reshape(-1, 2)
                jumps = np.repeat(leaping, len(controls))
                Y_in = (Y[:, 0] > xlo) & (Y[:, 0] < xhi) & (Y[:, 1] > vlo) & (Y[:, 1] < vhi)
                for to, mask in ((stage + 1, jumps & Y_in), (stage, ~jumps & Y_in)):
                    if to > last or not mask.any():
                        continue
                    Z = Y[mask]
                    l2, a2, g2 = sets(to, there)
                    if to == last and l2.contains_points(Z).any():
                        return k
                    alive = (l2.contains_points(Z) if to < last else np.zeros(len(Z), bool)) | ~(a2.contains_points(Z) | g2.contains_points(Z))
                    if alive.any():
                        nxt.setdefault((to, there), []).append(Z[alive])
        frontier = {key: np.unique(np.round(np.vstack(parts), 9), axis=0) for key, parts in nxt.items()}
        if not frontier:
            return None
    return None


def inside_samples(union: Union, n: int, rng: np.random.Generator) -> np.ndarray:
    parts = [rng.dirichlet(np.ones(len(p.vertices)), size=n) @ p.vertices.astype(float) for p in union.pieces]
    return np.vstack(parts) if parts else np.zeros((0, 2))


def test_a_forward_search_over_controls_and_heights_agrees_with_the_step_counts() -> None:
    """A grid plan of k strides from (s, h, q) puts q in R^(s,h)_k (fewest strides <= k);
    on most sampled states the grid finds a plan of exactly the sets' count."""
    sets = sets_of(TWO_YAML, "float")
    K = 3
    controls = np.linspace(-0.5, 0.5, 9)
    rng = np.random.default_rng(17)
    found = same = 0
    for s, row in enumerate(sets.stages):
        for h, mode in enumerate(row):
            X = np.vstack([inside_samples(mode.P[k], 2, rng) for k in range(1, K + 1)])
            X = X[distance_to_boundaries(mode.R, X) > 1e-4]
            counts = min_steps(mode.R, X)
            for q, count in zip(X, counts):
                k_grid = forward_search(TWO_YAML, s, h, q, controls, K)
                if k_grid is None:
                    continue
                found += 1
                assert mode.R[k_grid].contains_points(q[None, :])[0], (s, h, q, k_grid)
                assert 1 <= count <= k_grid, (s, h, q, count, k_grid)
                same += count == k_grid
    assert found >= 20
    assert same >= 0.8 * found, (same, found)


# -- the command line --------------------------------------------------------------------------


def test_validate_compute_and_info_go_per_stage_and_height(tmp_path) -> None:
    import json

    from typer.testing import CliRunner

    from navreach.cli import app

    runner = CliRunner()
    scenario = tmp_path / "two.yaml"
    scenario.write_text(TWO_YAML.replace("max_steps: 3", "max_steps: 2"))
    checked = runner.invoke(app, ["validate", "--json", str(scenario)])
    assert checked.exit_code == 0, checked.output
    data = json.loads(checked.stdout)
    assert data["sets"] == "course-heights" and data["obstacles"] == ["gap", "hurdle"]
    out = tmp_path / "out.h5"
    computed = runner.invoke(app, ["compute", "--json", str(scenario), "-o", str(out)])
    assert computed.exit_code == 0, computed.output
    summary = json.loads(computed.stdout)
    assert summary["sets"] == "course-heights" and summary["K"] == 2
    assert [[row["height"] for row in stage["heights"]] for stage in summary["stages"]] == [[0.65, 0.85], [0.65, 0.85]]
    info = runner.invoke(app, ["info", "--json", str(out)])
    assert info.exit_code == 0, info.output
    read_back = json.loads(info.stdout)
    assert read_back["stages"] == summary["stages"] and read_back["summary"] == "info"
    text = runner.invoke(app, ["info", str(out)])
    assert text.exit_code == 0 and "stage 1 at height 1" in text.stdout and "deadlock area" in text.stdout
    queried = runner.invoke(app, ["query", str(out), "1.2", "1.0", "5", "0", "--stage", "0", "--height", "0.85"])
    assert queried.exit_code == 0, queried.output
    inside, outside = (json.loads(line) for line in queried.stdout.splitlines())
    assert set(inside) == {"state", "stage", "height", "region", "steps", "controls", "u", "next_height", "next_stage"}
    assert (inside["stage"], inside["height"], inside["region"], inside["next_stage"]) == (0, 0.85, "reachable", 1)
    assert inside["next_height"] in (0.65, 0.85) and {entry["height"] for entry in inside["controls"]} <= {0.65, 0.85}
    assert outside["region"] == "outside" and outside["controls"] is None
    for bad, fragment in ((["--stage", "2"], "--stage: stage 2 is out of range"), (["--height", "0.7"], "--height: apex height 0.7 is not one")):
        refused = runner.invoke(app, ["query", str(out), "1.2", "1.0", *bad])
        assert refused.exit_code == 1 and fragment in refused.stderr, refused.output
    for command in (
        ["plot", str(out), "-o", str(tmp_path / "fig.png")],
        ["export", str(out), "-o", str(tmp_path / "sets.json")],
    ):
        refused = runner.invoke(app, command)
        assert refused.exit_code == 1, (command, refused.output)
        (line,) = refused.stderr.strip().splitlines()
        assert f"navreach {command[0]} is not yet supported for courses with apex heights" in line, line
        assert not any(p.name != "out.h5" and p.name != "two.yaml" for p in tmp_path.iterdir())
    # A height without a leap over the hurdle: compute and info say so on stderr.
    slow = tmp_path / "slow.yaml"
    slow.write_text(SLOW_YAML.replace("max_steps: 3", "max_steps: 1"))
    slow_out = tmp_path / "slow.h5"
    for command in (["compute", "-q", str(slow), "-o", str(slow_out)], ["info", str(slow_out)]):
        done = runner.invoke(app, command)
        assert done.exit_code == 0, done.output
        (line,) = [line for line in done.stderr.splitlines() if "warning" in line]
        assert line.startswith("navreach: warning: ") and "task.obstacles[1] (hurdle): at apex height 0.65 m its leap set" in line


def test_the_query_choice_strides_into_its_target_by_the_formulas() -> None:
    """From sampled states of P^(s,h)_k the chosen u and next height, applied with the
    issue's apex map (not the engine's), land in R^(t,h')_{k-1} of the next stage t."""
    from navreach.courseheightcontrol import query_course_height_states
    from navreach.result import compute_course_heights

    result = compute_course_heights(parse_scenario(TWO_YAML), "float")
    maps = maps_of(TWO_YAML)
    rng = np.random.default_rng(23)
    checked = 0
    for s, row in enumerate(result.sets.stages):
        for h, mode in enumerate(row):
            X = np.vstack([inside_samples(mode.P[k], 2, rng) for k in range(1, result.sets.K + 1)])
            X = X[distance_to_boundaries(mode.R + [result.problem.courses[h].stages[s].leap], X) > 1e-4]
            for report in query_course_height_states(result, X, s, result.heights[h]):
                assert report.region == "reachable" and report.u is not None and report.next_height is not None
                j = result.heights.index(report.next_height)
                A, B = maps[h, j]
                after = A @ np.asarray(report.state) + B * report.u
                t = report.next_stage if report.next_stage < len(result.sets.stages) else s
                assert result.sets.stages[t][j].R[report.steps - 1].contains_points(after[None, :])[0], report
                checked += 1
    assert checked >= 20


# -- the bundled course ------------------------------------------------------------------------


def test_the_bundled_course_high_needs_its_second_height_from_its_start(course_high_bundled) -> None:
    """From the documented start, the course at the one apex height 0.65 m is not
    solvable within K (it reaches its fixed point, empty, first), and with 0.85 m too it
    takes 6 strides, rising for the leap over the hurdle."""
    from navreach.courseheightcontrol import query_course_height_states

    from texts import bundled

    scenario = course_high_bundled.scenario
    assert scenario.heights == (0.65, 0.85) and scenario.max_steps == course_high_bundled.sets.K == 6
    assert scenario.hopper.start_height == 0.65
    start = np.array([scenario.start])
    (two,) = query_course_height_states(course_high_bundled, start, 0, 0.65)
    assert (two.region, two.steps, two.next_stage) == ("reachable", 6, 0)
    assert {y for y, _ in two.controls} == {0.65, 0.85}
    one_text = bundled("course-high").replace("apex_heights: [0.65, 0.85]", "apex_heights: [0.65]")
    one = compute_course_heights(parse_scenario(one_text), "float")
    assert one.sets.fixed_point and one.sets.K < 6 and all(row[0].R[-1].is_empty() for row in one.sets.stages)
    (alone,) = query_course_height_states(one, start, 0, 0.65)
    assert alone.region == "deadlock" and alone.steps is None
    # The second height only adds states, and many: the README's areas.
    for row_one, row_two in zip(one.sets.stages, course_high_bundled.sets.stages):
        assert row_two[0].won.volume() > 5 * row_one[0].won.volume()
    # make run's runs: navreach rises on its first stride and finishes in 6; max-accel
    # keeps the low apex and falls into the gap.
    from navreach.simulate import simulate

    run = simulate(course_high_bundled, tuple(scenario.start))
    assert (run.outcome, run.strides) == ("goal", 6) and run.heights[:2] == [0.65, 0.85] and run.stages[-1] == 1
    failed = simulate(course_high_bundled, tuple(scenario.start), policy="max-accel")
    assert failed.outcome == "obstacle" and set(failed.heights) == {0.65}
