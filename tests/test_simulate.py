"""Tests of navreach.simulate and ``navreach simulate``: closed-loop runs apex to apex.

Theorem 1: from a state with ``min J_q = k``, any control of the relation at every stride
reaches G in exactly k strides without entering O.  The bundled scenarios reproduce the
paper's experiments: Figure 1 (reversal.yaml) and Figure 6 (gap, ledge, hurdle).
"""

from __future__ import annotations

import functools
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from typer.testing import CliRunner, Result

from navreach import FLOAT, Polytope, Run, load_scenario, parse_scenario, simulate
from navreach.cli import app
from navreach.control import boundary_distance, boundary_segments, classify_state
from navreach.errors import QueryError
from navreach.result import ReachResult, compute_reach
from navreach.runs import TrialSummary
from navreach.simulate import NOISE_MODES, OUTCOMES, POLICIES, simulate_trials, trial_seed
from navreach.store import read_result
from navreach.tolerances import INTERIOR_TOL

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
    # Zero half-widths are no noise: the same strides (the run records the noise it was given).
    zero = simulate(r, [-0.5, 0.3], noise=[0.0, 0.0])
    assert zero.records == simulate(r, [-0.5, 0.3]).records and zero.noise == (0.0, 0.0)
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
        ({"start": [10**400, 0.2]}, "must be finite"),
        ({"policy": "sideways"}, "unknown policy 'sideways'"),
        ({"noise": [0.1]}, "the noise has 2 numbers"),
        ({"noise": [-0.1, 0.0]}, "must not be negative"),
        ({"noise": [0.1, float("nan")]}, "must be finite"),
        ({"steps": -1}, "stride limit"),
        ({"steps": 10**6 + 1}, "the stride limit must be at most 1,000,000"),
        ({"seed": -1}, "the seed must be an integer from 0 to 2^64 - 1"),
        ({"seed": 2**64}, "the seed must be an integer from 0 to 2^64 - 1"),
        ({"noise": [1e308, 1e308]}, "noise half-widths must be at most the size of D's box (x 3, xdot 3)"),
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


def test_a_run_records_what_repeats_it(results: dict, gap_robust: dict) -> None:
    """The scenario, the noise, its mode and the seed (and trial) a run records are the
    arguments that make it again."""
    r = gap_robust["nominal"]
    for kwargs in (
        {},
        {"policy": "relation-random", "seed": 4},
        {"noise": [0.01, 0.0], "seed": 9},
        {"noise": "W", "noise_mode": "adversarial"},
        {"noise": "W", "noise_mode": "vertices", "seed": trial_seed(3, 5)},
    ):
        run = simulate(r, [-0.5, 0.3], **kwargs)
        assert (run.scenario, run.scenario_sha256) == ("gap-robust", r.scenario.sha256)
        seed = run.seed if run.trial is None else trial_seed(run.seed, run.trial)
        again = simulate(r, list(run.start), run.policy, noise=run.noise, noise_mode=run.noise_mode, seed=seed)
        assert again == run, kwargs
    assert simulate(r, [-0.5, 0.3], seed=trial_seed(3, 5)).trial == 5
    assert simulate(r, [-0.5, 0.3], seed=np.random.SeedSequence(3)).seed == 3
    # A SeedSequence that two numbers cannot name is not recorded.
    for other in (np.random.SeedSequence([1, 2]), np.random.SeedSequence(3, spawn_key=(1, 2)), np.random.SeedSequence(3, pool_size=8)):
        run = simulate(r, [-0.5, 0.3], noise="W", seed=other)
        assert (run.seed, run.trial) == (None, None)
    # Every trial of simulate_trials records its seed and index.
    runs: list[Run] = []
    simulate_trials(r, [-0.5, 0.3], trials=3, noise="W", seed=6, on_trial=lambda i, run: runs.append(run))
    assert [(run.seed, run.trial, run.noise) for run in runs] == [(6, i, "W") for i in range(3)]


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
    assert lines[0] == "stride 0: x=0.6000 xdot=0.2000 region=reachable steps=6 u=-1.000 margin=0.0201"
    for i, line in enumerate(lines[:-1]):
        assert line.startswith(f"stride {i}: x=")
    assert lines[-2].endswith("region=goal steps=0 u=-")
    assert lines[-1] == "outcome: goal after 6 strides; smallest margin 0.0007412"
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
    assert lines[-1] == "outcome: goal after 5 strides; smallest margin 0.008226"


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
    # Without --start the run starts at the scenario's start (the gap's: -0.5, 0.3).
    assert _lines(invoke("simulate", h5["gap"])) == _lines(invoke("simulate", h5["gap"], "--start=-0.5,0.3"))
    assert invoke("simulate", h5["gap"], "--start", "0,0", "--seed", "-1").exit_code == 2
    missing = tmp_path / "none.h5"
    assert_error(invoke("simulate", missing, "--start", "0,0"), f"{missing}: no such file")
    (tmp_path / "no").write_text("x", encoding="utf-8")
    assert_error(
        invoke("simulate", h5["gap"], "--start", "1.15,0.6", "-o", tmp_path / "no" / "run.json"),
        "is a file, not a folder",
    )


def test_cli_simulate_help() -> None:
    result = invoke("simulate", "--help")
    assert result.exit_code == 0, result.stderr
    text = " ".join(result.stdout.split())
    for option in ("--start", "--policy", "--steps", "--noise", "--noise-mode", "--seed", "--trials", "--output"):
        assert option in text
    assert "simulate" in invoke("--help").stdout


# --------------------------------------------------------------------------------------
# Noise sets and noise modes
# --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def gap_robust() -> dict[str, ReachResult]:
    """scenarios/gap-robust.yaml as it ships (K = 20): its robust and its nominal sets."""
    scenario = load_scenario(SCENARIOS / "gap-robust.yaml")
    return {"robust": compute_reach(scenario, "float"), "nominal": compute_reach(scenario, "float", nominal=True)}


DI_TEXT = bundled("double_integrator")

#: The double integrator with a diamond W (a polytope that is not a box): |w_p| + |w_v| <= 0.1.
DI_ROBUST_YAML = DI_TEXT + "disturbance: {A: [[1, 1], [1, -1], [-1, 1], [-1, -1]], b: [0.1, 0.1, 0.1, 0.1]}\n"

#: Disturbance keys for the double integrator, to sample from: a triangle, which is half
#: of its bounding box; a diagonal segment (empty interior, not along an axis); a point.
TRIANGLE_W = "{A: [[-1, 0], [0, -1], [1, 1]], b: [0.05, 0.05, 0]}"
SEGMENT_W = "{A: [[1, -1], [-1, 1], [1, 0], [-1, 0]], b: [0, 0, 0.05, 0.05]}"
POINT_W = "{lower: [0.02, -0.01], upper: [0.02, -0.01]}"

#: Largest rounding error of ``next - f(q, u)`` for the small states of these scenarios:
#: a perturbation recovered from a run is the drawn one up to this.
RECOVERED_TOL = 1e-12


@functools.cache
def _di_nominal(disturbance: str) -> ReachResult:
    """The nominal sets (K = 3) of the double integrator whose scenario has *disturbance* as W."""
    scenario = parse_scenario(DI_TEXT + f"disturbance: {disturbance}\n")
    return compute_reach(scenario, "float", max_steps=3, nominal=True)


def _center_of(result: ReachResult, k: int) -> list[float]:
    """The Chebyshev center of the largest piece of P_k: a state with k steps to go."""
    piece = max(result.P[k].pieces, key=lambda p: p.volume())
    return piece.chebyshev()[1].astype(np.float64).tolist()


def _perturbations(result: ReachResult, runs: list[Run]) -> np.ndarray:
    """``q_{i+1} - f(q_i, u_i)`` for every stride of *runs*: the noise each stride drew."""
    system = result.problem.system.to(FLOAT)
    out = []
    for run in runs:
        for q, u, nxt in zip(run.apex_states, run.controls, run.apex_states[1:]):
            out.append(np.array(nxt) - system.step(np.array(q), np.atleast_1d(np.asarray(u, dtype=float))))
    return np.array(out).reshape(-1, result.problem.system.n)


def _collect(result: ReachResult, start: Any, trials: int, **kwargs: Any) -> tuple[TrialSummary, list[Run]]:
    runs: list[Run] = []
    summary = simulate_trials(result, start, trials=trials, on_trial=lambda i, run: runs.append(run), **kwargs)
    assert len(runs) == trials
    return summary, runs


def _W_of(result: ReachResult) -> Polytope:
    W = result.scenario.disturbance
    return Polytope(W.A, W.b, FLOAT)


def test_uniform_noise_in_W_is_uniform_in_W_not_in_its_box() -> None:
    r = _di_nominal(TRIANGLE_W)
    _, runs = _collect(r, _center_of(r, 3), 120, noise="W", seed=2)
    w = _perturbations(r, runs)
    assert len(w) > 200
    W = _W_of(r)
    assert W.contains_points(w, tol=RECOVERED_TOL).all()
    # The triangle is half of its bounding box [-0.05, 0.05]^2: a box sample would land
    # outside about every other time, and would have mean 0 instead of the centroid.
    centroid = W.vertices.astype(float).mean(axis=0)
    assert np.allclose(centroid, [-1 / 60, -1 / 60])
    assert np.allclose(w.mean(axis=0), centroid, atol=0.008), w.mean(axis=0)
    assert len(np.unique(np.round(w, 6), axis=0)) == len(w)  # not the vertices


def test_uniform_noise_in_a_flat_W_lies_on_it() -> None:
    r = _di_nominal(SEGMENT_W)
    _, runs = _collect(r, _center_of(r, 3), 40, noise="W", seed=1)
    w = _perturbations(r, runs)
    assert len(w) > 40
    assert np.allclose(w[:, 0], w[:, 1], atol=INTERIOR_TOL)  # on the segment w_p = w_v
    assert w.min() >= -0.05 - RECOVERED_TOL and w.max() <= 0.05 + RECOVERED_TOL
    assert w[:, 0].min() < -0.03 and w[:, 0].max() > 0.03  # along all of it
    r = _di_nominal(POINT_W)
    _, runs = _collect(r, _center_of(r, 2), 3, noise="W", noise_mode="uniform")
    w = _perturbations(r, runs)
    assert len(w) > 0 and np.allclose(w, [0.02, -0.01], atol=RECOVERED_TOL)


@pytest.mark.parametrize("noise", ["W", [0.1, 0.1]])
def test_vertices_mode_draws_every_vertex_of_the_noise_set(noise: Any) -> None:
    r = _di_nominal("{A: [[1, 1], [1, -1], [-1, 1], [-1, -1]], b: [0.1, 0.1, 0.1, 0.1]}")
    corners = [[0.0, -0.1], [0.1, 0.0], [0.0, 0.1], [-0.1, 0.0]] if noise == "W" else [[-0.1, -0.1], [-0.1, 0.1], [0.1, -0.1], [0.1, 0.1]]
    _, runs = _collect(r, _center_of(r, 3), 30, noise=noise, noise_mode="vertices")
    w = _perturbations(r, runs)
    nearest = np.abs(w[:, None, :] - np.array(corners)[None, :, :]).max(axis=2).min(axis=1)
    assert np.all(nearest <= RECOVERED_TOL)
    seen = {int(np.argmin(np.abs(v[None, :] - np.array(corners)).max(axis=1))) for v in w}
    assert seen == {0, 1, 2, 3}


def test_vertices_of_a_box_with_a_zero_half_width(results: dict) -> None:
    r = results["gap"]
    _, runs = _collect(r, [-0.5, 0.3], 10, noise=[0.002, 0.0], noise_mode="vertices")
    w = _perturbations(r, runs)
    assert np.allclose(np.abs(w[:, 0]), 0.002, atol=RECOVERED_TOL) and np.allclose(w[:, 1], 0.0, atol=RECOVERED_TOL)
    assert {bool(v > 0) for v in w[:, 0]} == {True, False}


@pytest.mark.parametrize("which", ["nominal", "robust"])
def test_adversarial_mode_takes_the_vertex_nearest_to_leaving_R_k_minus_1(gap_robust: dict, which: str) -> None:
    r = gap_robust[which]
    run = simulate(r, [-0.5, 0.3], noise="W", noise_mode="adversarial")
    assert run.strides > 0
    system = r.problem.system.to(FLOAT)
    V = _W_of(r).vertices.astype(float)
    for q, u, k, nxt in zip(run.apex_states, run.controls, run.steps_to_go, run.apex_states[1:]):
        y = system.step(np.array(q), np.array([u]))
        d = boundary_distance(r, k - 1, y[None, :] + V, sets="R")
        drawn = np.array(nxt) - y
        assert np.abs(V - drawn).max(axis=1).min() <= RECOVERED_TOL
        # The drawn vertex is one of the worst: its distance is the smallest (ties allowed).
        mine = float(boundary_distance(r, k - 1, np.array(nxt)[None, :], sets="R")[0])
        assert mine <= d.min() + RECOVERED_TOL, (mine, d)
    # Deterministic policy, deterministic adversary: every trial is the same run.
    summary = simulate_trials(r, [-0.5, 0.3], trials=3, noise="W", noise_mode="adversarial")
    assert len(set(summary.outcomes)) == 1 and len(set(summary.strides)) == 1
    assert summary.outcomes[0] == run.outcome and summary.strides[0] == run.strides


def test_adversarial_mode_in_a_lost_state_draws_a_vertex(results: dict) -> None:
    r = results["gap"]
    lost = [0.8, 0.4]
    a = simulate(r, lost, "max-accel", noise=[0.01, 0.01], noise_mode="adversarial", seed=1)
    b = simulate(r, lost, "max-accel", noise=[0.01, 0.01], noise_mode="vertices", seed=1)
    assert a.regions[0] == "lost" and a.apex_states[1] == b.apex_states[1]


def test_boundary_distance_to_R_instead_of_targets(gap_robust: dict) -> None:
    r, nominal = gap_robust["robust"], gap_robust["nominal"]
    k = 3
    lo, hi = r.problem.domain.box
    X = np.random.default_rng(0).uniform(lo, hi, size=(4000, 2))
    # The boundary of C_k is asked for first: a cache keyed by (result, k) alone would
    # then give it for E_k too.
    to_C = boundary_distance(r, k, X, sets="R")
    to_E = boundary_distance(r, k, X)
    in_C, in_E = r.R[k].contains_points(X), r.targets[k].contains_points(X)
    assert in_E.any() and (in_C & ~in_E).any()
    assert np.all((to_C > 0) == in_C) and np.all((to_E > 0) == in_E)
    # E_k = C_k (-) W lies in C_k, farther from the outside by about the size of W.
    assert np.all(to_C[in_E] >= to_E[in_E] - RECOVERED_TOL)
    assert np.median(to_C[in_E] - to_E[in_E]) > 0.005
    assert not np.array_equal(boundary_segments(r, k, "R"), boundary_segments(r, k))
    # A nominal result: targets are R, the two are the same.
    assert np.array_equal(boundary_distance(nominal, k, X, sets="R"), boundary_distance(nominal, k, X))
    with pytest.raises(ValueError, match="sets must be one of"):
        boundary_distance(r, k, X, sets="E")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"noise_mode": "gaussian"}, "unknown noise mode 'gaussian'"),
        ({"noise_mode": "vertices"}, "noise mode vertices needs noise"),
        ({"noise_mode": "adversarial"}, "noise mode adversarial needs noise"),
        ({"noise": "w"}, "noise is half-widths or 'W'"),
        ({"noise": "W"}, "scenario 'gap' has no disturbance key"),
    ],
)
def test_bad_noise(results: dict, kwargs: dict, message: str) -> None:
    with pytest.raises(QueryError, match=re.escape(message)):
        simulate(results["gap"], [-0.5, 0.3], **kwargs)
    with pytest.raises(QueryError, match=re.escape(message)):
        simulate_trials(results["gap"], [-0.5, 0.3], trials=2, **kwargs)


# --------------------------------------------------------------------------------------
# Monte Carlo
# --------------------------------------------------------------------------------------


def test_trial_summary(gap_robust: dict) -> None:
    r = gap_robust["nominal"]
    s = simulate_trials(r, [-0.5, 0.3], trials=30, noise="W", seed=5)
    assert s.trials == 30 == len(s.outcomes) == len(s.strides)
    assert list(s.counts) == list(OUTCOMES) and sum(s.counts.values()) == 30
    assert 0 < s.counts["goal"] < 30  # the nominal controller fails some runs
    assert s.success_rate == s.counts["goal"] / 30
    assert sum(n for _, n in s.stride_histogram) == s.counts["goal"] == len(s.goal_strides)
    data = s.to_json()
    assert list(data) == [
        *("format", "trials", "policy", "sets", "start", "steps", "noise", "noise_mode", "seed", "outcomes", "success_rate", "strides"),
        *("worst_margin", "scenario", "scenario_sha256", "start_stage", "hits", "start_height"),
    ]
    assert data["format"] == 4 and data["start_height"] is None and data["scenario"] == "gap-robust" and data["scenario_sha256"] == r.scenario.sha256
    assert data["sets"] == "nominal" and data["noise"] == "W" and data["noise_mode"] == "uniform" and data["seed"] == 5
    assert data["start"] == [-0.5, 0.3] and data["steps"] == r.sets.K + 10 and data["policy"] == "navreach"
    assert data["strides"] == {"min": 5, "median": 5.0, "max": 5, "histogram": [[5, s.counts["goal"]]]}
    assert isinstance(data["worst_margin"], float) and data["worst_margin"] > 0
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    # The worst margin is the smallest margin of the navreach choice over every stride.
    _, runs = _collect(r, [-0.5, 0.3], 30, noise="W", seed=5)
    assert s.worst_margin == min(rec.margin for run in runs for rec in run.records if rec.margin is not None)
    # Policies without margins, and box noise.
    c = simulate_trials(r, [-0.5, 0.3], "max-accel", trials=2, noise=[0.01, 0.0])
    assert c.worst_margin is None and c.to_json()["worst_margin"] is None and c.to_json()["noise"] == [0.01, 0.0]
    assert c.counts["obstacle"] == 2 and c.to_json()["strides"] == {"min": None, "median": None, "max": None, "histogram": []}


def test_trials_repeat_with_the_seed_and_trial_i_does_not_depend_on_N(gap_robust: dict, results: dict) -> None:
    r = gap_robust["nominal"]
    few, few_runs = _collect(r, [-0.5, 0.3], 4, noise="W", seed=7)
    many, many_runs = _collect(r, [-0.5, 0.3], 12, noise="W", seed=7)
    assert few_runs == many_runs[:4]
    assert few.outcomes == many.outcomes[:4] and few.strides == many.strides[:4]
    assert simulate_trials(r, [-0.5, 0.3], trials=12, noise="W", seed=7) == many
    other, other_runs = _collect(r, [-0.5, 0.3], 4, noise="W", seed=8)
    assert all(a.apex_states != b.apex_states for a, b in zip(few_runs, other_runs))
    assert len({tuple(map(tuple, run.apex_states)) for run in many_runs}) == 12  # every trial its own stream
    # trial_seed repeats one trial alone; it is the spawned child of the seed.
    assert simulate(r, [-0.5, 0.3], noise="W", seed=trial_seed(7, 9)) == many_runs[9]
    child = np.random.SeedSequence(7).spawn(12)[9]
    assert np.array_equal(trial_seed(7, 9).generate_state(4), child.generate_state(4))
    # relation-random draws from the trial's stream too.
    _, random_runs = _collect(results["reversal"], [0.6, 0.2], 3, policy="relation-random", seed=1)
    assert len({tuple(run.controls) for run in random_runs}) == 3
    assert random_runs[1] == simulate(results["reversal"], [0.6, 0.2], "relation-random", seed=trial_seed(1, 1))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"trials": 0}, "the number of trials must be an integer from 1 to 10,000,000, got 0"),
        ({"trials": 10**7 + 1}, "got 10000001"),
        ({"trials": 10**30}, "got 1000000000000000000000000000000"),
        ({"trials": -3}, "got -3"),
        ({"trials": 2.5}, "got 2.5"),
        ({"trials": True}, "got True"),
        ({"seed": -1}, "the seed must be an integer from 0 to 2^64 - 1"),
        ({"start": [0.1]}, "a start state has 2 numbers"),
        ({"policy": "sideways"}, "unknown policy"),
    ],
)
def test_trials_bad_input(results: dict, kwargs: dict, message: str) -> None:
    args = {"start": [-0.5, 0.3], "trials": 2, **kwargs}
    with pytest.raises(QueryError, match=re.escape(message)):
        simulate_trials(results["gap"], **args)


#: Trials per noise mode for the nominal-against-robust comparison (adversarial runs are
#: deterministic, so a few do).
COMPARISON_TRIALS = {"uniform": 40, "vertices": 20, "adversarial": 3}


@pytest.mark.parametrize("mode", list(COMPARISON_TRIALS))
def test_nominal_controller_fails_where_the_robust_one_never_does(gap_robust: dict, mode: str) -> None:
    """The documented start of gap-robust.yaml under its own W: about 65 % against 100 %."""
    N = COMPARISON_TRIALS[mode]
    start = list(gap_robust["robust"].scenario.start)
    assert start == [-0.5, 0.3]
    nominal = simulate_trials(gap_robust["nominal"], start, trials=N, noise="W", noise_mode=mode)
    robust = simulate_trials(gap_robust["robust"], start, trials=N, noise="W", noise_mode=mode)
    assert (nominal.sets, robust.sets) == ("nominal", "robust")
    assert nominal.counts["goal"] < N and nominal.counts["obstacle"] + nominal.counts["lost"] == N - nominal.counts["goal"]
    if mode == "uniform":
        assert 0.4 * N <= nominal.counts["goal"] <= 0.85 * N  # about 65 %
    if mode == "adversarial":
        assert nominal.counts["goal"] == 0
    steps = classify_state(gap_robust["robust"], start)[1]
    assert steps == 20
    assert robust.counts["goal"] == N and max(robust.strides) <= steps
    assert robust.worst_margin is not None and robust.worst_margin > 0


# --------------------------------------------------------------------------------------
# The robust promise: from C_k, within k strides whatever the disturbance in W
# --------------------------------------------------------------------------------------

#: States drawn closer than this to the boundary of C_k (in the metric) are skipped: there
#: the relation can shrink to a point within the float tolerance, as in Theorem 1's test.
BOUNDARY_SKIP = 1e-6


@pytest.fixture(scope="module")
def robust_results() -> dict[str, ReachResult]:
    """Robust results: gap-robust with K = 6, and the double integrator with a diamond W."""
    gap = load_scenario(SCENARIOS / "gap-robust.yaml").with_max_steps(6)
    return {"gap-robust": compute_reach(gap, "float"), "double-integrator": compute_reach(parse_scenario(DI_ROBUST_YAML), "float")}


@st.composite
def state_in_C(draw: st.DrawFn, result: ReachResult) -> tuple[int, list[float]]:
    """``(k, q)``: k in 1..K and q a convex combination of the vertices of a piece of P_k (in C_k)."""
    ks = [k for k in range(1, len(result.P)) if not result.P[k].is_empty()]
    k = draw(st.sampled_from(ks))
    pieces = result.P[k].pieces
    V = pieces[draw(st.integers(0, len(pieces) - 1))].vertices.astype(float)
    w = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=len(V), max_size=len(V)))) + 1e-3
    return k, (w / w.sum() @ V).tolist()


@pytest.mark.parametrize("name", ["gap-robust", "double-integrator"])
@given(data=st.data())
def test_from_C_k_every_disturbance_in_W_reaches_G_within_k_strides(robust_results: dict, name: str, data: st.DataObject) -> None:
    r = robust_results[name]
    assert r.robust
    k, q = data.draw(state_in_C(r))
    assume(float(boundary_distance(r, k, np.array(q)[None, :], sets="R")[0]) >= BOUNDARY_SKIP)
    seed = data.draw(st.integers(0, 2**31 - 1))
    for policy in ("navreach", "relation-random"):
        for mode in NOISE_MODES:
            run = simulate(r, q, policy, noise="W", noise_mode=mode, seed=seed)
            assert run.outcome == "goal" and run.strides <= k, (policy, mode, run)
            for i, state in enumerate(run.apex_states):
                assert not _in(r.problem.obstacle, state), (policy, mode, i, state)
                assert _in(r.problem.domain, state)
            # Each stride lands in C_{j-1} from a state of C_j: one step nearer at least.
            togo = run.steps_to_go
            assert all(b <= a - 1 for a, b in zip(togo, togo[1:])), (policy, mode, togo)


def test_the_robust_promise_fails_for_nominal_sets() -> None:
    """The check above can fail: the nominal sets of the same scenario break it under W."""
    r = compute_reach(parse_scenario(DI_ROBUST_YAML), "float", nominal=True)
    rng = np.random.default_rng(1)
    failed = 0
    for _ in range(40):
        k = int(rng.integers(1, r.sets.K + 1))
        if r.P[k].is_empty():
            continue
        V = r.P[k].pieces[int(rng.integers(len(r.P[k].pieces)))].vertices.astype(float)
        w = rng.uniform(size=len(V)) + 1e-3
        run = simulate(r, (w / w.sum() @ V).tolist(), noise="W", noise_mode="adversarial")
        failed += not (run.outcome == "goal" and run.strides <= k)
    assert failed > 0
