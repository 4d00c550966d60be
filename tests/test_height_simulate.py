"""Closed-loop runs with apex-height modes (navreach.simulate on a HeightResult), their run
files (format 5) and ``navreach simulate`` on such a result.

Every stride of a run is checked against the map between apex heights written out here
from its formula (the fall from y_h, the stance, the rise to y_h'), not taken from the
engine, and every state against the sets of its own height.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from navreach.cli import app
from navreach.errors import NavreachError, QueryError
from navreach.heightcontrol import classify_height_states, height_relation
from navreach.result import HeightResult
from navreach.runs import check_run, parse_run, read_run, write_run
from navreach.simulate import simulate, simulate_trials, trial_seed

#: The documented start of the high hurdle: 4 strides with two apex heights.
START = (-0.5, 0.3)


def stride_by_formula(result: HeightResult, q, u: float, y: float, y_next: float) -> np.ndarray:
    """``(x+, xdot+)`` from apex height *y* to *y_next*: issue 13's map, written out."""
    hop = result.scenario.hopper
    g, y_td, uT = hop.gravity, hop.touchdown_height, hop.stance_time
    tau_d, tau_u = math.sqrt(2 * (y - y_td) / g), math.sqrt(2 * (y_next - y_td) / g)
    x, v = q
    return np.array([x + v * (tau_d + uT + tau_u) + u * (uT**2 / 2 + uT * tau_u), v + u * uT])


def check_strides(result: HeightResult, run) -> None:
    """Each stride is the map between its two apex heights, and each state has the region
    and steps of its own height's sets."""
    heights = run.heights
    assert heights is not None and len(heights) == len(run.records)
    for s, nxt in zip(run.records, run.records[1:]):
        expected = stride_by_formula(result, s.state, s.u, s.height, nxt.height)
        assert np.allclose(nxt.state, expected, atol=1e-12, rtol=0), (s, nxt)
    for s in run.records:
        h = result.heights.index(s.height)
        assert classify_height_states(result, h, [s.state])[0] == (s.region, s.steps)


def test_navreach_rises_for_the_leap_and_clears_the_hurdle(hurdle_high: HeightResult) -> None:
    run = simulate(hurdle_high, START)
    assert run.outcome == "goal" and run.strides == 4
    # The start's height is the scenario's start.height; the run rises to 0.85 m before the
    # leap, which the 0.65 m apex cannot make from here.
    assert run.heights[0] == 0.65 and run.heights[-1] == 0.85
    assert [s.steps for s in run.records] == [4, 3, 2, 1, 0]
    check_strides(hurdle_high, run)
    for s, nxt in zip(run.records, run.records[1:]):
        # The choice is in the relation of its next height.
        h, j = hurdle_high.heights.index(s.height), hurdle_high.heights.index(nxt.height)
        relation = dict(height_relation(hurdle_high, h, list(s.state), s.steps))
        assert any(lo - 1e-12 <= s.u <= hi + 1e-12 for lo, hi in relation[j])
        assert s.margin is not None and s.margin > 0


def test_exact_arithmetic_runs_as_float() -> None:
    """The same heights, steps and outcome, and controls within rounding (K = 4 suffices
    for the documented start)."""
    from conftest import cached_heights

    from texts import bundled

    text = bundled("hurdle-high")
    exact, floating = (simulate(cached_heights(text, mode, 4), START) for mode in ("exact", "float"))
    assert exact.outcome == floating.outcome == "goal"
    assert exact.heights == floating.heights and exact.steps_to_go == floating.steps_to_go
    assert np.allclose(exact.control_array, floating.control_array, atol=1e-9, rtol=0)


def test_the_start_height_is_given_or_the_scenarios_or_the_lowest(hurdle_high: HeightResult) -> None:
    high = simulate(hurdle_high, START, height=0.85)
    assert high.heights[0] == 0.85 and high.outcome == "goal"
    check_strides(hurdle_high, high)
    # Without start.height the lowest apex height is the start's.
    from dataclasses import replace

    hopper = replace(hurdle_high.scenario.hopper, start_height=None)
    bare = replace(hurdle_high, scenario=replace(hurdle_high.scenario, hopper=hopper))
    assert simulate(bare, START).heights[0] == 0.65
    with pytest.raises(QueryError, match=r"apex height 0.7 is not one of the result's apex heights \(0.65, 0.85 m\)"):
        simulate(hurdle_high, START, height=0.7)


def test_a_start_height_needs_apex_height_modes(tiny_results) -> None:
    with pytest.raises(QueryError, match="a start apex height is for results with apex-height modes"):
        simulate(tiny_results["float"], [0.5, 1.0], height=0.65)


def test_the_constant_policies_keep_the_height_and_fail(hurdle_high: HeightResult) -> None:
    for policy, height in (("max-accel", 0.65), ("max-accel", 0.85), ("max-decel", 0.65)):
        run = simulate(hurdle_high, START, policy, height=height)
        assert set(run.heights) == {height}
        assert run.outcome != "goal"
        check_strides(hurdle_high, run)


def test_relation_random_reaches_the_goal_in_the_fewest_strides(hurdle_high: HeightResult) -> None:
    seen = set()
    for seed in range(6):
        run = simulate(hurdle_high, START, "relation-random", seed=seed)
        assert run.outcome == "goal" and run.strides == 4, seed
        check_strides(hurdle_high, run)
        seen.add(tuple(run.heights))
    assert len(seen) > 1  # the next heights are drawn too


def test_noisy_trials_repeat_one_by_one(hurdle_high: HeightResult) -> None:
    summary = simulate_trials(hurdle_high, START, trials=6, noise=[0.002, 0.002], seed=3, noise_mode="vertices")
    assert summary.start_height == 0.65 and summary.to_json()["start_height"] == 0.65
    assert summary.counts["goal"] == 6 and summary.worst_margin is not None
    alone = simulate(hurdle_high, START, noise=[0.002, 0.002], seed=trial_seed(3, 4), noise_mode="vertices")
    assert alone.outcome == summary.outcomes[4] and alone.strides == summary.strides[4]
    adversarial = simulate(hurdle_high, START, noise=[0.002, 0.002], noise_mode="adversarial")
    assert adversarial.outcome == "goal"
    with pytest.raises(QueryError, match="has no disturbance key"):
        simulate(hurdle_high, START, noise="W")


def test_a_run_file_keeps_the_heights_and_is_checked_against_them(tmp_path: Path, hurdle_high: HeightResult, tiny_results) -> None:
    run = simulate(hurdle_high, START)
    path = tmp_path / "run.json"
    write_run(run, path)
    data = json.loads(path.read_text(encoding="utf-8"))
    assert data["format"] == 5 and data["heights"] == run.heights == [0.65, 0.85, 0.85, 0.85, 0.85]
    back = read_run(path)
    assert back.heights == run.heights and back.apex_states == run.apex_states
    check_run(hurdle_high, back)
    bad = [
        ({"heights": [0.65, 0.75, 0.85, 0.85, 0.85]}, "its apex height 0.75 m at stride 1 is not one of the scenario's (0.65, 0.85 m)"),
        ({"heights": None}, "it records no apex heights"),
        ({"scenario_sha256": None}, "records its scenario's SHA-256"),
    ]
    for edit, fragment in bad:
        with pytest.raises(NavreachError, match="not a run of scenario 'hurdle-high'") as info:
            check_run(hurdle_high, parse_run({**data, **edit}, "run.json"))
        assert fragment in str(info.value) and "\n" not in str(info.value)
    for edit, fragment in [({"heights": [0.65]}, "'heights' must be null or a list of 5"), ({"heights": [0.65, 0.85, -1, 0.85, 0.85]}, "'heights' must hold apex heights > 0")]:
        with pytest.raises(NavreachError, match="not a navreach run file") as info:
            parse_run({**data, **edit}, "run.json")
        assert fragment in str(info.value)
    # A run of one apex height that claims heights is not a run of it.
    tiny = tiny_results["float"]
    plain = simulate(tiny, [0.5, 1.0]).to_json()
    with pytest.raises(NavreachError, match="it records apex heights, and this scenario has the one apex height"):
        check_run(tiny, parse_run({**plain, "heights": [0.65] * len(plain["apex_states"])}, "run.json"))


def test_a_change_of_height_beyond_the_bound_is_refused(tmp_path: Path) -> None:
    """With max_height_change 0.1 m a run may not jump from the lowest to the highest."""
    from conftest import cached_heights
    from test_heights import THREE_YAML

    result = cached_heights(THREE_YAML, "float", 2)
    run = simulate(result, [0.9, 0.7], "max-accel", steps=1, height=0.65)
    data = {**run.to_json(), "heights": [0.65, 0.85]}
    with pytest.raises(NavreachError, match="its apex height changes from 0.65 to 0.85 m at stride 0, more than the scenario allows"):
        check_run(result, parse_run(data, "run.json"))


# -- the command ------------------------------------------------------------------------------


def invoke(*args: object):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_simulate_command_on_height_modes(tmp_path: Path, hurdle_high_h5: Path) -> None:
    target = tmp_path / "run.json"
    result = invoke("simulate", hurdle_high_h5, "-o", target)
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[0].startswith("stride 0: x=-0.5000 xdot=0.3000 height=0.65 region=reachable steps=4 u=0.500")
    assert lines[1].startswith("stride 1: ") and " height=0.85 " in lines[1]
    assert lines[-1].startswith("outcome: goal after 4 strides")
    assert read_run(target).heights == [0.65, 0.85, 0.85, 0.85, 0.85]
    high = invoke("simulate", hurdle_high_h5, "--start=-0.5,0.3,0.85")
    assert high.exit_code == 0, high.stderr
    assert high.stdout.splitlines()[0].startswith("stride 0: x=-0.5000 xdot=0.3000 height=0.85 ")
    trials = invoke("simulate", hurdle_high_h5, "--trials", "3", "--noise", "0.001,0.001")
    assert trials.exit_code == 0, trials.stderr
    assert trials.stdout.splitlines()[0].startswith("trials: 3 from x=-0.5000 xdot=0.3000 at apex height 0.65 m, policy navreach")


@pytest.mark.parametrize(
    ("start", "message"),
    [
        ("-0.5,0.3,0.7", "{h5}: --start: apex height 0.7 is not one of the result's apex heights (0.65, 0.85 m)"),
        ("-0.5,0.3,0.7,1", "--start needs 2 or 3 comma-separated numbers (x,xdot[,height]); got 4: -0.5,0.3,0.7,1"),
        ("-0.5,0.3,high", "--start values must be numbers; got -0.5,0.3,high"),
    ],
    ids=["not-a-height", "four", "word"],
)
def test_simulate_command_refuses_a_bad_start_height_in_one_line(tmp_path: Path, hurdle_high_h5: Path, start: str, message: str) -> None:
    result = invoke("simulate", hurdle_high_h5, f"--start={start}", "-o", tmp_path / "run.json")
    assert result.exit_code == 1
    assert result.stderr.splitlines() == [f"navreach: error: {message.format(h5=hurdle_high_h5)}"]
    assert list(tmp_path.iterdir()) == []
