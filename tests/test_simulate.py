"""Tests of navreach.simulate and ``navreach simulate``: closed-loop runs apex to apex.

Theorem 1: from a state with ``min J_q = k``, any control of the relation at every stride
reaches G in exactly k strides without entering O.  The bundled scenarios reproduce the
paper's experiments: Figure 1 (reversal.yaml) and Figure 6 (gap, ledge, hurdle).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner, Result

from navreach import Run, simulate, write_run
from navreach.cli import app
from navreach.errors import NavreachError, QueryError
from navreach.result import ReachResult
from navreach.simulate import OUTCOMES, POLICIES
from navreach.store import read_result
from strategies import state_in_R
from texts import PLANE_YAML, SCENARIOS, bundled



@pytest.fixture(scope="module")
def results(result_of: Any) -> dict[str, ReachResult]:
    """Float results of the bundled scenarios, each computed once (conftest caches them)."""
    names = ("gap", "ledge", "hurdle", "reversal", "double_integrator")
    return {name: result_of(bundled(name), "float") for name in names}


def _min_J(result: ReachResult, q: Any) -> int | None:
    J = [k for k in range(1, len(result.R)) if result.R[k].contains_points(np.asarray(q, float)[None, :])[0]]
    return min(J) if J else None


def _in(union: Any, q: Any) -> bool:
    return bool(union.contains_points(np.asarray(q, float)[None, :])[0])


def _check_minimum_step_run(result: ReachResult, run: Run, k: int) -> None:
    """G in exactly k strides, never in O, one step nearer to G each stride (checked with the sets)."""
    assert run.outcome == "goal", run
    assert run.strides == k == len(run.controls)
    states = run.apex_states
    assert len(states) == k + 1
    assert _in(result.problem.goal, states[-1])
    for i, q in enumerate(states[:-1]):
        assert not _in(result.problem.obstacle, q), (i, q)
        assert not _in(result.problem.goal, q), (i, q)
        assert _min_J(result, q) == k - i, (i, q)
    assert run.regions == ["reachable"] * k + ["goal"]
    assert run.steps_to_go == list(range(k, -1, -1))


# --------------------------------------------------------------------------------------
# Theorem 1 in closed loop
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["gap", "reversal", "double_integrator"])
@pytest.mark.parametrize("policy", ["navreach", "relation-random"])
@given(data=st.data())
def test_set_policies_reach_G_in_exactly_min_J_q_strides(results: dict, name: str, policy: str, data: st.DataObject) -> None:
    r = results[name]
    q = data.draw(state_in_R(r))
    k = _min_J(r, q)
    if k is None or _in(r.problem.goal, q) or _in(r.problem.obstacle, q):
        return  # on the boundary of G or O: not a reachable state
    if max(float(p.slack(np.asarray(q)[None, :]).min()) for p in r.R[k].pieces) < 1e-6:
        return  # on the boundary of R_k (drawn from another R_j): the relation may be one point
    seed = data.draw(st.integers(0, 2**31 - 1))
    _check_minimum_step_run(r, simulate(r, q, policy, seed=seed), k)


@pytest.mark.parametrize("name", ["gap", "ledge", "hurdle"])
def test_figure_6_scenarios_reach_G_from_their_documented_start(results: dict, name: str) -> None:
    r = results[name]
    start = r.scenario.start
    assert start == (-0.5, 0.3)
    k = _min_J(r, start)
    assert k == 5
    _check_minimum_step_run(r, simulate(r, start), k)
    for seed in range(5):
        _check_minimum_step_run(r, simulate(r, start, "relation-random", seed=seed), k)
    # The comparison of Figure 6: accelerating at the maximum ends in the obstacle.
    assert simulate(r, start, "max-accel").outcome == "obstacle"


def test_figure_1_navreach_backs_up_and_max_accel_falls_in(results: dict) -> None:
    r = results["reversal"]
    assert r.scenario.hopper.accel_limits == (-1.0, 1.0)
    assert r.scenario.hopper.direction == 1
    start = r.scenario.start
    assert start == (0.6, 0.2)
    run = simulate(r, start, "navreach")
    _check_minimum_step_run(r, run, 6)
    xdots = [q[1] for q in run.apex_states]
    assert min(xdots) < -0.1, xdots  # moving backwards: the opposite sign of sigma
    assert run.apex_states[-1][1] > 0.5  # and then forwards over the gap
    assert run.controls[0] == -1.0
    accel = simulate(r, start, "max-accel")
    assert accel.outcome == "obstacle" and accel.strides == 2
    assert accel.regions == ["reachable", "lost", "obstacle"]
    assert all(u == 1.0 for u in accel.controls)
    for seed in range(5):
        _check_minimum_step_run(r, simulate(r, start, "relation-random", seed=seed), 6)


# --------------------------------------------------------------------------------------
# Outcomes
# --------------------------------------------------------------------------------------


def test_outcome_goal_with_zero_strides_from_G(results: dict) -> None:
    run = simulate(results["gap"], [1.15, 0.6])
    assert (run.outcome, run.strides, run.controls, run.regions) == ("goal", 0, [], ["goal"])


def test_outcome_obstacle_and_outside(results: dict) -> None:
    r = results["gap"]
    assert simulate(r, [1.8, 0.0]).outcome == "obstacle"
    assert simulate(r, [1.8, 0.0]).strides == 0
    run = simulate(r, [3.0, 0.0])
    assert (run.outcome, run.strides, run.regions) == ("outside", 0, ["outside"])
    decel = simulate(r, [-0.5, 0.3], "max-decel")
    assert decel.outcome == "outside" and decel.strides > 0
    assert not _in(r.problem.domain, decel.apex_states[-1])


def test_outcome_lost_stops_set_policies_and_not_constant_ones(results: dict) -> None:
    r = results["gap"]
    lost = [0.8, 0.4]  # too fast to stop, too slow to clear the gap
    assert _min_J(r, lost) is None and not _in(r.problem.goal, lost) and not _in(r.problem.obstacle, lost)
    for policy in ("navreach", "relation-random"):
        run = simulate(r, lost, policy)
        assert (run.outcome, run.strides, run.regions) == ("lost", 0, ["lost"])
    run = simulate(r, lost, "max-accel")
    assert run.strides > 0 and run.regions[0] == "lost" and run.outcome in ("goal", "obstacle", "outside")


def test_outcome_max_strides(results: dict) -> None:
    r = results["gap"]
    run = simulate(r, [-0.5, 0.3], steps=2)
    assert (run.outcome, run.strides) == ("max-strides", 2)
    assert len(run.apex_states) == 3 and run.steps_to_go == [5, 4, 3]
    assert simulate(r, [-0.5, 0.3], steps=0).outcome == "max-strides"
    # The default limit is K + 10.
    still = [0.0, 0.0]  # max-decel from rest drifts back; give it no room to leave D
    assert simulate(r, still, "max-decel").strides <= r.sets.K + 10


def test_every_outcome_is_known(results: dict) -> None:
    r = results["gap"]
    seen = {simulate(r, q, p).outcome for q in ([-0.5, 0.3], [1.15, 0.6], [3.0, 0.0], [0.8, 0.4]) for p in POLICIES}
    seen.add(simulate(r, [-0.5, 0.3], steps=1).outcome)
    assert seen == set(OUTCOMES)


# --------------------------------------------------------------------------------------
# Noise, seeds, affine scenarios and bad input
# --------------------------------------------------------------------------------------


def test_noise_is_seeded_and_bounded(results: dict) -> None:
    r = results["gap"]
    a = simulate(r, [-0.5, 0.3], noise=[0.002, 0.002], seed=4)
    b = simulate(r, [-0.5, 0.3], noise=[0.002, 0.002], seed=4)
    c = simulate(r, [-0.5, 0.3], noise=[0.002, 0.002], seed=5)
    assert a == b and a.apex_states != c.apex_states
    assert simulate(r, [-0.5, 0.3], noise=[0.0, 0.0]) == simulate(r, [-0.5, 0.3])
    system = r.problem.system
    for q, u, nxt in zip(a.apex_states, a.controls, a.apex_states[1:]):
        exact = system.step(np.array(q), np.array([u]))
        assert np.all(np.abs(np.array(nxt) - exact) <= [0.002, 0.002])
    # Small noise: the reactive controller still gets over the gap from the Figure 6 start.
    assert sum(simulate(r, [-0.5, 0.3], noise=[0.002, 0.002], seed=s).outcome == "goal" for s in range(10)) >= 8


def test_relation_random_is_seeded(results: dict) -> None:
    r = results["reversal"]
    a = simulate(r, [0.6, 0.2], "relation-random", seed=1)
    assert a == simulate(r, [0.6, 0.2], "relation-random", seed=1)
    assert a.controls != simulate(r, [0.6, 0.2], "relation-random", seed=2).controls


def test_affine_scenario_runs(results: dict) -> None:
    r = results["double_integrator"]
    run = simulate(r, list(r.scenario.start))
    _check_minimum_step_run(r, run, _min_J(r, r.scenario.start))


def test_vector_controls(result_of: Any) -> None:
    r = result_of(PLANE_YAML, "float")
    run = simulate(r, [0.5, -0.3])
    assert run.outcome == "goal" and all(len(u) == 2 for u in run.controls)
    assert simulate(r, [0.5, -0.3], "relation-random", seed=3).outcome == "goal"
    with pytest.raises(QueryError, match="needs a scalar control"):
        simulate(r, [0.5, -0.3], "max-accel")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"start": [0.1]}, "a start state has 2 numbers (x xdot); got 1"),
        ({"start": [0.1, 0.2, 0.3]}, "got 3"),
        ({"start": [float("nan"), 0.2]}, "must be finite"),
        ({"start": [0.1, float("inf")]}, "must be finite"),
        ({"start": ["a", 0.2]}, "must be finite numbers"),
        ({"policy": "sideways"}, "unknown policy 'sideways'"),
        ({"noise": [0.1]}, "the noise has 2 numbers"),
        ({"noise": [-0.1, 0.0]}, "must not be negative"),
        ({"noise": [0.1, float("nan")]}, "must be finite"),
        ({"steps": -1}, "stride limit"),
        ({"seed": -1}, "the seed must be an integer >= 0"),
    ],
)
def test_bad_input(results: dict, kwargs: dict, message: str) -> None:
    args = {"start": [-0.5, 0.3], **kwargs}
    with pytest.raises(QueryError) as info:
        simulate(results["gap"], **args)
    assert message in str(info.value)


# --------------------------------------------------------------------------------------
# The JSON run file
# --------------------------------------------------------------------------------------


def test_write_run(tmp_path: Path, results: dict) -> None:
    run = simulate(results["reversal"], [0.6, 0.2])
    path = tmp_path / "run.json"
    write_run(run, path)
    data = json.loads(path.read_text(encoding="utf-8"))
    assert list(data) == ["policy", "start", "apex_states", "controls", "outcome", "strides"]
    assert data == run.to_json()
    assert data["policy"] == "navreach" and data["start"] == [0.6, 0.2]
    assert data["outcome"] == "goal" and data["strides"] == 6 == len(data["controls"]) == len(data["apex_states"]) - 1
    assert [p.name for p in tmp_path.iterdir()] == ["run.json"]  # no temporary file left


def test_write_run_failures_leave_nothing_behind(tmp_path: Path, results: dict) -> None:
    run = simulate(results["gap"], [1.15, 0.6])
    with pytest.raises(NavreachError, match="does not exist"):
        write_run(run, tmp_path / "missing" / "run.json")
    with pytest.raises(NavreachError, match="it is a folder"):
        write_run(run, tmp_path)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------------------
# navreach simulate
# --------------------------------------------------------------------------------------

runner = CliRunner()


def invoke(*args: Any) -> Result:
    return runner.invoke(app, [str(a) for a in args])


def assert_error(result: Result, *fragments: str) -> str:
    """Exit code 1, nothing on stdout, one line ``navreach: error: ...`` on stderr."""
    assert result.exit_code == 1, (result.stdout, result.stderr, result.exception)
    assert isinstance(result.exception, SystemExit), result.exception
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("navreach: error: "), result.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def h5(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """reversal, gap and the double integrator, computed by ``navreach compute``."""
    folder = tmp_path_factory.mktemp("simulate")
    out = {}
    for name in ("reversal", "gap", "double_integrator"):
        target = folder / f"{name}.h5"
        result = invoke("compute", SCENARIOS / f"{name}.yaml", "-o", target, "-q")
        assert result.exit_code == 0, result.stderr
        out[name] = target
    return out


def _lines(result: Result) -> list[str]:
    assert result.exit_code == 0, (result.stdout, result.stderr, result.exception)
    assert result.stderr == ""
    return result.stdout.splitlines()


def test_cli_simulate_reversal(h5: dict, tmp_path: Path) -> None:
    target = tmp_path / "run.json"
    lines = _lines(invoke("simulate", h5["reversal"], "--start", "0.6,0.2", "-o", target))
    run = simulate(read_result(h5["reversal"]), [0.6, 0.2])
    assert len(lines) == run.strides + 2
    assert lines[0] == "stride 0: x=0.6000 xdot=0.2000 region=reachable steps=6 u=-1.000"
    for i, line in enumerate(lines[:-1]):
        assert line.startswith(f"stride {i}: x=")
    assert lines[-2].endswith("region=goal steps=0 u=-")
    assert lines[-1] == "outcome: goal after 6 strides"
    assert json.loads(target.read_text(encoding="utf-8")) == run.to_json()


@pytest.mark.parametrize(
    "args, outcome",
    [
        (["--start", "0.6,0.2", "--policy", "max-accel"], "outcome: obstacle after 2 strides"),
        (["--start", "1.15,0.6"], "outcome: goal after 0 strides"),
        (["--start", "0.8,0.4"], "outcome: lost after 0 strides"),
        (["--start", "3,0"], "outcome: outside after 0 strides"),
        (["--start", "0.6,0.2", "--steps", "1"], "outcome: max-strides after 1 stride"),
        (["--start", "-0.5,0.3", "--policy", "max-decel"], "outcome: outside after"),
        (["--start", "0.6,0.2", "--policy", "relation-random", "--seed", "7"], "outcome: goal after 6 strides"),
    ],
    ids=["obstacle", "goal", "lost", "outside", "max-strides", "max-decel", "relation-random"],
)
def test_cli_simulate_outcomes(h5: dict, args: list[str], outcome: str) -> None:
    lines = _lines(invoke("simulate", h5["reversal"], *args))
    assert lines[-1].startswith(outcome), lines


@pytest.mark.parametrize("args", [["--start=-0.5,0.3"], ["--start", "-0.5,0.3"], ["--start", " -0.5, 0.3 "]])
def test_cli_simulate_negative_start(h5: dict, args: list[str]) -> None:
    lines = _lines(invoke("simulate", h5["gap"], *args))
    assert lines[0].startswith("stride 0: x=-0.5000 xdot=0.3000 region=reachable steps=5 u=")
    assert lines[-1] == "outcome: goal after 5 strides"


def test_cli_simulate_noise_is_seeded(h5: dict) -> None:
    args = ["simulate", h5["gap"], "--start=-0.5,0.3", "--noise", "0.002,0.002", "--seed", "3"]
    assert _lines(invoke(*args)) == _lines(invoke(*args))
    assert _lines(invoke(*args[:-1], "4")) != _lines(invoke(*args))


@pytest.mark.parametrize(
    "args, message",
    [
        (["--start", "0.6"], "--start needs 2 comma-separated numbers (x,xdot); got 1"),
        (["--start", "0.6,0.2,0.1"], "--start needs 2 comma-separated numbers (x,xdot); got 3"),
        (["--start", "a,0.2"], "--start values must be numbers; got a,0.2"),
        (["--start", "0.6,"], "--start values must be numbers"),
        (["--start", "nan,0.2"], "--start values must be finite numbers"),
        (["--start", "0.6,inf"], "--start values must be finite numbers"),
        (["--start", "0.6,0.2", "--noise", "0.1"], "--noise needs 2 comma-separated numbers"),
        (["--start", "0.6,0.2", "--noise", "-0.1,0"], "noise half-widths must not be negative"),
    ],
)
def test_cli_simulate_bad_values(h5: dict, args: list[str], message: str) -> None:
    assert_error(invoke("simulate", h5["reversal"], *args), message)


def test_cli_simulate_affine_result(h5: dict) -> None:
    lines = _lines(invoke("simulate", h5["double_integrator"], "--start", "4,0"))
    assert lines[0].startswith("stride 0: p=4.0000 v=0.0000 region=reachable steps=")
    assert lines[-1].startswith("outcome: goal after")
    assert_error(invoke("simulate", h5["double_integrator"], "--start", "4,0,1"), "--start needs 2 comma-separated numbers (p,v); got 3")


def test_cli_simulate_usage_and_file_errors(h5: dict, tmp_path: Path) -> None:
    result = invoke("simulate", h5["gap"], "--start", "0,0", "--policy", "sideways")
    assert result.exit_code == 2 and result.stdout == ""
    result = invoke("simulate", h5["gap"])
    assert result.exit_code == 2 and "--start" in result.stderr
    assert invoke("simulate", h5["gap"], "--start", "0,0", "--seed", "-1").exit_code == 2
    missing = tmp_path / "none.h5"
    assert_error(invoke("simulate", missing, "--start", "0,0"), f"{missing}: no such file")
    assert_error(
        invoke("simulate", h5["gap"], "--start", "1.15,0.6", "-o", tmp_path / "no" / "run.json"),
        "does not exist",
    )


def test_cli_simulate_help() -> None:
    result = invoke("simulate", "--help")
    assert result.exit_code == 0, result.stderr
    text = " ".join(result.stdout.split())
    for option in ("--start", "--policy", "--steps", "--noise", "--seed", "--output"):
        assert option in text
    assert "simulate" in invoke("--help").stdout
