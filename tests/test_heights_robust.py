"""Tests of robust apex-height modes (navreach.heights with a disturbance set W).

One height is the robust one-obstacle problem of navreach.reach, piece for piece; with
W = {0} the robust sets are the cumulative nominal sets; and from sampled states of C^h_k
the robust choice over every next height finishes within k strides under disturbances at
W's corners and inside it, stepped with the maps written out from their formula
(test_heights.modes_of), not with the engine's.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from navreach import compute_reach, parse_scenario
from navreach.geometry import EXACT, FLOAT, Union
from navreach.heightcontrol import choose_height_control, classify_height_states, height_relation, query_height_states
from navreach.problem import build_problem
from navreach.reach import reach_sets
from navreach.result import HeightResult
from navreach.store import read_result, write_result
from test_heights import NEAR, TWO_YAML, distance_to_boundaries, height_result, inside_samples, min_steps, modes_of, with_heights

from texts import TINY_YAML, bundled

#: The apex error of scenarios/gap-robust.yaml: 1 cm and 1 cm/s.
HALF_WIDTH = 0.01


def disturbed(text: str, half_width: float) -> str:
    return text + f"disturbance: {{x: [{-half_width}, {half_width}], xdot: [{-half_width}, {half_width}]}}\n"


#: The tiny gap with two apex heights and the gap-robust apex error, to K = 5.
ROBUST_TWO_YAML = disturbed(TWO_YAML.replace("max_steps: 3", "max_steps: 5"), HALF_WIDTH)


@functools.cache
def robust_result(text: str, mode: str, max_steps: int | None = None) -> HeightResult:
    result = compute_reach(parse_scenario(text), mode, max_steps=max_steps)
    assert isinstance(result, HeightResult) and result.robust
    return result


@pytest.mark.parametrize("mode", ["float", "exact"])
def test_one_robust_height_is_the_robust_paper_problem_piece_for_piece(mode) -> None:
    text = bundled("gap-robust")
    single = parse_scenario(text)
    problem = build_problem(single, {"float": FLOAT, "exact": EXACT}[mode])
    sets = reach_sets(problem, 5)
    result = robust_result(with_heights(text, [single.hopper.apex_height]), mode, 5)
    (only,) = result.modes
    assert result.problem.disturbance == problem.disturbance
    assert (result.sets.K, result.sets.fixed_point, result.sets.repeats) == (sets.K, sets.fixed_point, sets.repeats)
    assert only.R == sets.R and only.P == sets.P and only.E == sets.E


def test_with_no_disturbance_the_robust_sets_are_the_cumulative_nominal_sets() -> None:
    robust = robust_result(disturbed(TWO_YAML, 0.0), "float")
    nominal = height_result(TWO_YAML, "float")
    for r, m in zip(robust.modes, nominal.modes):
        for k in range(min(robust.sets.K, nominal.sets.K) + 1):
            cumulative = Union([p for Pj in m.P[: k + 1] for p in Pj.pieces], FLOAT, 2)
            assert r.R[k].same_set(cumulative), (r.index, k)
            assert r.E[k].same_set(r.R[k]), (r.index, k)


def test_the_robust_modes_are_smaller_and_their_targets_eroded() -> None:
    robust = robust_result(ROBUST_TWO_YAML, "float")
    nominal = compute_reach(parse_scenario(ROBUST_TWO_YAML), "float", nominal=True)
    assert isinstance(nominal, HeightResult) and not nominal.robust and nominal.sets.K == robust.sets.K
    for r, m in zip(robust.modes, nominal.modes):
        assert r.won.issubset(m.won) and r.won.volume() < m.won.volume()
        for k in range(1, robust.sets.K + 1):
            assert r.R[k - 1].issubset(r.R[k])  # cumulative
            assert r.E[k].issubset(r.R[k]) and r.E[k].volume() < r.R[k].volume()
    assert robust.target(0, 3, 1) is robust.modes[1].E[2]
    assert robust.target(1, 4, 0) is robust.modes[0].E[3]
    # The two heights still win more than the low one alone.
    low = reach_sets(build_problem(parse_scenario(disturbed(TINY_YAML.replace("max_steps: 3", "max_steps: 5"), HALF_WIDTH)), FLOAT), 5)
    assert low.R[-1].issubset(robust.modes[0].R[-1]) and robust.modes[0].R[-1].volume() > low.R[-1].volume() + 0.1


def test_float_and_exact_robust_modes_agree() -> None:
    f, e = robust_result(ROBUST_TWO_YAML, "float", 3), robust_result(ROBUST_TWO_YAML, "exact", 3)
    assert (f.sets.K, f.sets.fixed_point) == (e.sets.K, e.sets.fixed_point)
    rng = np.random.default_rng(8)
    X = np.column_stack([rng.uniform(-1, 2, 2000), rng.uniform(-1.5, 1.5, 2000)])
    for mf, me in zip(f.modes, e.modes):
        for Sf, Se in zip(mf.R + mf.P + mf.E, me.R + me.P + me.E):
            assert Sf.volume() == pytest.approx(Se.volume(), abs=1e-9)
        far = distance_to_boundaries(mf.R + me.R, X) > 1e-6
        assert min_steps(mf.R, X[far]).tolist() == min_steps(me.R, X[far]).tolist()


def test_noisy_runs_from_c_k_finish_within_k_strides_choosing_the_height() -> None:
    """From states of C^h_k, the robust choice (u and next height) with any w of W after
    every stride reaches G of the height it is at within k strides."""
    result = robust_result(ROBUST_TWO_YAML, "float")
    modes = modes_of(ROBUST_TWO_YAML)
    rng = np.random.default_rng(12)
    corners = np.array([[sx, sv] for sx in (-1, 1) for sv in (-1, 1)]) * HALF_WIDTH
    runs = changed = 0
    for m in result.modes:
        for k in range(1, result.sets.K + 1):
            X = inside_samples(m.P[k], 2, rng)
            X = X[distance_to_boundaries(m.R + [m.goal, m.obstacle], X) > NEAR][:3]
            for q0 in X:
                for trial in range(3):
                    h, q = m.index, q0.copy()
                    for stride in range(k):
                        region, steps = classify_height_states(result, h, q[None, :])[0]
                        assert region == "reachable" and steps is not None and steps <= k - stride, (m.index, q0, stride)
                        relation = height_relation(result, h, q.tolist(), steps)
                        for h_next, intervals in relation:
                            # Every u of the relation puts f(q, u) in E^{h'}_{steps-1}.
                            u = np.array([v for lo, hi in intervals for v in (lo + 1e-7, (lo + hi) / 2, hi - 1e-7) if hi - lo > 2e-7])
                            ends = modes.step(h, h_next, np.repeat(q[None, :], len(u), 0), u)
                            assert result.modes[h_next].E[steps - 1].contains_points(ends).all(), (m.index, q0, h_next)
                        choice = choose_height_control(result, h, q.tolist(), steps, relation)
                        nxt = modes.step(h, choice.next_height, q[None, :], np.array([choice.u]))[0]
                        # The promise: f(q, u) in E^{h'}_{steps-1}, so every corner of W
                        # keeps the next state in C^{h'}_{steps-1}.
                        C_next = result.modes[choice.next_height].R[steps - 1]
                        assert C_next.contains_points(nxt + corners).all(), (m.index, q0, stride)
                        w = corners[rng.integers(4)] if trial < 2 else rng.uniform(-HALF_WIDTH, HALF_WIDTH, 2)
                        q = nxt + w
                        changed += choice.next_height != h
                        h = choice.next_height
                        if classify_height_states(result, h, q[None, :])[0][0] == "goal":
                            break
                    assert classify_height_states(result, h, q[None, :])[0][0] == "goal", (m.index, q0, k)
                    runs += 1
    assert runs > 40 and changed > 0


def test_robust_modes_round_trip_and_answer_queries(tmp_path) -> None:
    result = robust_result(ROBUST_TWO_YAML, "float")
    path = tmp_path / "robust-heights.h5"
    write_result(result, path)
    back = read_result(path)
    assert isinstance(back, HeightResult) and back.robust
    assert back.sets == result.sets and back.problem == result.problem
    X = np.array([[-0.5, 0.3], [0.4, 0.9], [1.5, 0.5]])
    for y in result.heights:
        assert [r.to_json() for r in query_height_states(back, X, y)] == [r.to_json() for r in query_height_states(result, X, y)]
    (start,) = query_height_states(back, X[:1], 0.65)
    assert start.region == "reachable" and start.next_height in result.heights and start.u is not None


def test_the_commands_say_the_modes_are_robust(tmp_path) -> None:
    from typer.testing import CliRunner

    from navreach.cli import app

    scenario = tmp_path / "robust-two.yaml"
    scenario.write_text(disturbed(TWO_YAML.replace("max_steps: 3", "max_steps: 2"), HALF_WIDTH), encoding="utf-8")
    runner = CliRunner()
    validated = runner.invoke(app, ["validate", str(scenario)])
    assert validated.exit_code == 0 and "with apex heights 0.65, 0.85 m; K = 2, robust to its disturbance W" in validated.output
    out = tmp_path / "robust-two.h5"
    computed = runner.invoke(app, ["compute", str(scenario), "-o", str(out)])
    assert computed.exit_code == 0, computed.output
    assert computed.output.count("C pieces") == 2 and computed.output.count("E area") == 2
    info = runner.invoke(app, ["info", str(out)])
    assert info.exit_code == 0 and "sets: robust (C^h_k and E^h_k per apex height), W: x in [-0.01, 0.01], xdot in [-0.01, 0.01]" in info.output
    nominal = runner.invoke(app, ["compute", str(scenario), "-o", str(out), "--nominal", "-q"])
    assert nominal.exit_code == 0 and read_result(out).robust is False
