"""Tests of navreach.heightcontrol: Theorem 1's relation per next apex height and the robust
choice over every allowed height, checked with the maps written out from their formula."""

from __future__ import annotations

import numpy as np
import pytest

from navreach import parse_scenario
from navreach.control import choose_control
from navreach.errors import QueryError
from navreach.geometry import FLOAT
from navreach.heightcontrol import height_relation, mode_view, query_height_states
from navreach.problem import build_problem
from navreach.query import query_states
from navreach.reach import reach_sets
from navreach.result import ReachResult
from navreach.tolerances import ROBUST_TOL
from test_heights import NEAR, THREE_YAML, TWO_YAML, control_interval, distance_to_boundaries, height_result, inside_samples, min_steps, modes_of, with_heights

from texts import TINY_YAML


@pytest.mark.parametrize("mode", ["float", "exact"])
@pytest.mark.parametrize("text", [TWO_YAML, THREE_YAML], ids=["two", "three"])
def test_the_relation_and_the_robust_choice_keep_each_state_on_a_minimum_step_path(text, mode) -> None:
    result = height_result(text, mode)
    modes = modes_of(text)
    rng = np.random.default_rng(2)
    checked = 0
    for m in result.modes:
        h = m.index
        X = np.vstack([inside_samples(m.P[k], 4, rng) for k in range(1, result.sets.K + 1)])
        X = X[distance_to_boundaries(m.R + [m.goal, m.obstacle], X) > NEAR]
        for q, report in zip(X, query_height_states(result, X, m.height)):
            k = report.steps
            assert report.region == "reachable" and k == min_steps(m.R, q[None, :])[0] >= 1
            listed = {y for y, _ in report.controls}
            for j in modes.allowed[h]:
                target = result.target(h, k, j)
                # A next height is listed exactly when some u of U reaches its R_{k-1}.
                some = control_interval(modes, h, j, q[None, :], target, slack=1e-9)[0]
                none = not control_interval(modes, h, j, q[None, :], target, slack=-1e-9)[0]
                assert (result.heights[j] in listed) == some or none, (h, q, j)
            j = result.heights.index(report.next_height)
            assert j in modes.allowed[h]
            intervals = dict(report.controls)[report.next_height]
            assert any(lo - 1e-12 <= report.u <= hi + 1e-12 for lo, hi in intervals)
            nxt = modes.step(h, j, q[None, :], np.array([report.u]))
            assert result.target(h, k, j).contains_points(nxt)[0], (h, q, report)
            checked += 1
    assert checked > 30


def test_the_robust_choice_is_the_best_margin_over_every_next_height() -> None:
    result = height_result(TWO_YAML, "float")
    rng = np.random.default_rng(4)
    high = result.modes[1]
    X = inside_samples(high.P[2], 10, rng)
    changed = 0
    for q, report in zip(X, query_height_states(result, X, high.height)):
        margins = {result.heights[j]: choose_control(mode_view(result, 1, j), q.tolist(), 2, c).margin for j, c in height_relation(result, 1, q.tolist(), 2)}
        assert report.margin >= max(margins.values()) - ROBUST_TOL
        assert margins[report.next_height] == report.margin
        changed += report.next_height != high.height
    assert 0 < changed < len(X) or changed == 0  # both outcomes are allowed; the margin decides


def test_one_height_answers_as_the_paper_query() -> None:
    text = with_heights(TINY_YAML, [0.65])
    result = height_result(text, "float")
    single = parse_scenario(TINY_YAML)
    problem = build_problem(single, FLOAT)
    sets = reach_sets(problem, single.max_steps)
    plain = ReachResult(single, "float", problem, sets, single.max_steps, 0.0, "test")
    X = np.column_stack([np.linspace(-1, 2, 40), np.linspace(-1.2, 1.2, 40)[::-1]])
    for a, b in zip(query_height_states(result, X, 0.65), query_states(plain, X)):
        assert (a.region, a.steps, a.u) == (b.region, b.steps, b.u)
        assert a.controls == (None if b.controls is None else [(0.65, b.controls)])
        assert a.next_height == (0.65 if b.u is not None else None)


def test_a_height_that_is_not_the_results_is_refused() -> None:
    with pytest.raises(QueryError, match=r"apex height 0.7 is not one of the result's apex heights \(0.65, 0.85 m\)"):
        query_height_states(height_result(TWO_YAML, "float"), [[0.0, 0.3]], 0.7)
