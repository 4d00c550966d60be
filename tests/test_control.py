"""Tests of navreach.control: Theorem 1's relation (Equation 1) and the robust choice of u.

Membership is decided with the sets themselves (``R[k].contains_points``); the union's
boundary is checked against hand-computed shapes and against an independent disk test;
the robust choice is compared with a dense search over u.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from navreach import boundary_distance, control_relation, robust_control
from navreach.control import ControlChoice, boundary_segments, choose_control, choose_controls, classify_state, classify_states, control_relations
from navreach.errors import QueryError
from navreach.query import query_states
from navreach.result import ReachResult
from navreach.tolerances import ROBUST_TOL

from strategies import state_in_R
from texts import PLANE_YAML, SLIDER_YAML, bundled

#: The slider measured with x in units of 2 (z = (x / 2, y)).
SLIDER_METRIC_YAML = SLIDER_YAML.replace("max_steps: 3\n", "max_steps: 3\nmetric: [2.0, 1.0]\n")

#: Thin goal strips: along u the margin has a plateau at the strips' half-height 0.05.
TIES_YAML = """\
kind: affine
name: ties
system: {A: [[1, 0], [0, 1]], B: [[1], [0]]}
controls: {lower: [-1], upper: [1]}
domain: {lower: [-2, -1], upper: [2, 1]}
goal:
  - {lower: [-0.9, -0.05], upper: [-0.5, 0.05]}
  - {lower: [0.5, -0.05], upper: [0.9, 0.05]}
max_steps: 2
"""



@pytest.fixture(scope="module")
def results(result_of: Any) -> dict[str, ReachResult]:
    """Float results, each computed once for the whole test run (conftest caches them)."""
    out = {name: result_of(bundled(name), "float") for name in ("gap", "reversal", "double_integrator")}
    out["slider"] = result_of(SLIDER_YAML, "float")
    # Position in metres, speed in units of 0.5 m/s: the margin is measured in z = q / metric.
    out["gap-metric"] = result_of(bundled("gap") + "metric: [1.0, 0.5]\n", "float")
    return out


SCALAR = ("gap", "reversal", "double_integrator", "slider", "gap-metric")


# --------------------------------------------------------------------------------------
# Independent helpers
# --------------------------------------------------------------------------------------


def _f(result: ReachResult, q: Sequence[float], u: Sequence[float]) -> np.ndarray:
    s = result.problem.system
    return s.A.astype(float) @ np.asarray(q, float) + s.B.astype(float) @ np.asarray(u, float) + s.c.astype(float)


def _maps_into(result: ReachResult, q: Sequence[float], u: Sequence[float], k: int) -> bool:
    return bool(result.R[k - 1].contains_points(_f(result, q, u)[None, :])[0])


def _u_range(result: ReachResult) -> tuple[float, float]:
    V = result.problem.controls.vertices.astype(float)
    return float(V.min()), float(V.max())


def _min_J(result: ReachResult, q: Sequence[float]) -> int | None:
    J = [k for k in range(1, len(result.R)) if result.R[k].contains_points(np.asarray(q, float)[None, :])[0]]
    return min(J) if J else None


def _reachable_states(result: ReachResult, count: int, seed: int) -> list[list[float]]:
    """Up to *count* random reachable states (uniform in D, rejected otherwise)."""
    lo, hi = result.problem.domain.box
    rng = np.random.default_rng(seed)
    out = []
    for q in rng.uniform(lo, hi, size=(20 * count, len(lo))):
        if _min_J(result, q) is not None and not result.problem.goal.contains_points(q[None, :])[0]:
            if not result.problem.obstacle.contains_points(q[None, :])[0]:
                out.append(q.tolist())
        if len(out) == count:
            break
    return out


def _disk_inside(result: ReachResult, k: int, p: np.ndarray, radius: float, directions: int = 3600) -> bool:
    """Whether the circle of *radius* (in z = q / metric) around *p* lies in R_k."""
    metric = np.asarray(result.scenario.metric, float)
    theta = np.linspace(0.0, 2 * math.pi, directions, endpoint=False)
    circle = p[None, :] + radius * np.stack([np.cos(theta), np.sin(theta)], axis=1) * metric[None, :]
    return bool(result.R[k].contains_points(circle).all())


def _dense_margin(result: ReachResult, q: Sequence[float], k: int, relation: list, per_interval: int = 2001) -> float:
    """The best margin over a dense grid of each interval of the relation."""
    us = np.concatenate([np.linspace(lo, hi, per_interval) for lo, hi in relation])
    s = result.problem.system
    Y = (s.A.astype(float) @ np.asarray(q, float) + s.c.astype(float))[None, :] + us[:, None] * s.B.astype(float)[:, 0][None, :]
    return float(boundary_distance(result, k - 1, Y).max())


# --------------------------------------------------------------------------------------
# Equation 1
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SCALAR)
def test_control_relation_is_equation_1(results: dict, name: str) -> None:
    r = results[name]
    ulo, uhi = _u_range(r)
    lo, hi = r.problem.domain.box
    rng = np.random.default_rng(1)
    seen = set()
    for q in rng.uniform(lo - 0.1, hi + 0.1, size=(300, 2)).tolist():
        k, relation = control_relation(r, q)
        x = np.asarray(q)[None, :]
        if not r.problem.domain.contains_points(x)[0]:
            assert (k, relation) == (None, None)
            seen.add("outside")
        elif r.problem.goal.contains_points(x)[0] or r.problem.obstacle.contains_points(x)[0] or _min_J(r, q) is None:
            assert (k, relation) == (None, [[ulo, uhi]])  # J_q is empty: all of U
            seen.add("empty J_q")
        else:
            assert k == _min_J(r, q)
            assert (k, relation) == control_relation(r, q, k)
            seen.add("reachable")
    assert seen == {"outside", "empty J_q", "reachable"}


@pytest.mark.parametrize("name", SCALAR)
@given(data=st.data())
def test_relation_maps_into_R_k_minus_1_and_nothing_just_outside_does(results: dict, name: str, data: st.DataObject) -> None:
    """Every control of U_{q,k} maps into R_{k-1}; 1e-6 beyond an interval end (not an end
    of U, not across a narrower gap) it does not."""
    r = results[name]
    q = data.draw(state_in_R(r))
    k, relation = control_relation(r, q)
    assume(k is not None)
    ulo, uhi = _u_range(r)
    assert relation, q
    for lo, hi in relation:
        assert ulo <= lo <= hi <= uhi
        for t in (0.0, 0.001, 0.3, 0.5, 0.7, 0.999, 1.0):
            u = lo + t * (hi - lo)
            assert _maps_into(r, q, [u], k), (q, u, relation)
        for end, u in ((lo, lo - 1e-6), (hi, hi + 1e-6)):
            if abs(end - ulo) < 1e-12 or abs(end - uhi) < 1e-12:
                continue
            if any(a <= u <= b for a, b in relation):
                continue
            assert not _maps_into(r, q, [u], k), (q, u, relation)


def test_slider_relation_is_two_intervals(results: dict) -> None:
    """From (0, 0): u in [-0.8, -0.4] (left box) or [0.4, 0.8] (the two right boxes, joined)."""
    k, relation = control_relation(results["slider"], [0.0, 0.0])
    assert k == 1
    assert np.allclose(relation, [[-0.8, -0.4], [0.4, 0.8]], atol=1e-8)


# --------------------------------------------------------------------------------------
# The boundary of the union and the metric
# --------------------------------------------------------------------------------------


def _total_length(segments: np.ndarray) -> float:
    return float(np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1).sum())


def test_union_boundary_of_touching_boxes_leaves_out_the_shared_facet(results: dict) -> None:
    """G of the slider: perimeters 2.8 (left box) + 2.4 + 0.8 (right boxes) - 2 x 0.2 shared."""
    r = results["slider"]
    segments = boundary_segments(r, 0)
    assert _total_length(segments) == pytest.approx(5.6, abs=1e-9)
    # No boundary point lies on x = 0.6 with |y| < 0.1 (inside the union).
    for a, b in segments:
        for t in np.linspace(0, 1, 11):
            x, y = a + t * (b - a)
            assert not (abs(x - 0.6) < 1e-9 and abs(y) < 0.1 - 1e-9), (a, b)
    # (0.65, 0): 0.1 to y = +-0.1 (the shared facet x = 0.6 is 0.05 away but not boundary).
    # (0.62, 0): 0.1 too; (0.75, 0): 0.05 to x = 0.8; (-0.7, 0.3): 0.1 to x = -0.8.
    d = boundary_distance(r, 0, [[0.65, 0.0], [0.62, 0.0], [0.75, 0.0], [-0.7, 0.3]])
    assert np.allclose(d, [0.1, 0.1, 0.05, 0.1], atol=1e-12)


def test_metric_scales_the_distance(result_of: Any) -> None:
    """With metric [2, 1], z = (x / 2, y): from (0.65, 0) x = 0.8 is 0.075 away, y = 0.1 is 0.1."""
    r = result_of(SLIDER_METRIC_YAML, "float")
    assert r.scenario.metric == (2.0, 1.0)
    d = boundary_distance(r, 0, [[0.65, 0.0], [0.75, 0.0], [-0.7, 0.3]])
    assert np.allclose(d, [0.075, 0.025, 0.05], atol=1e-12)


def test_union_boundary_distance_passes_a_disk_test(results: dict) -> None:
    """The open disk of the reported radius lies in R_k and a slightly larger one does not.

    The double integrator's R_k have several pieces that share facets; the piece that
    contains a point is often nearer to its own boundary than the union is.
    """
    r = results["double_integrator"]
    rng = np.random.default_rng(2)
    checked = farther = 0
    for k in range(1, len(r.R)):
        assert len(r.R[k]) > 1
        for piece in r.R[k].pieces:
            V = piece.vertices.astype(float)
            for w in rng.dirichlet(np.ones(len(V)), size=8):
                p = w @ V
                d = float(boundary_distance(r, k, p[None, :])[0])
                if d < 1e-3:
                    continue
                checked += 1
                assert _disk_inside(r, k, p, 0.999 * d), (k, p, d)
                assert not _disk_inside(r, k, p, 1.01 * d), (k, p, d)
                own = float(piece.slack(p[None, :]).min())
                assert d >= own - 1e-12
                farther += d > own + 1e-3
    assert checked >= 100
    assert farther >= 10, "the union's boundary should be farther than a piece's for some points"


# --------------------------------------------------------------------------------------
# The robust choice
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SCALAR)
def test_robust_margin_is_never_beaten_by_a_dense_search(results: dict, name: str) -> None:
    r = results[name]
    worst = -math.inf
    for q in _reachable_states(r, 60, seed=3):
        choice = robust_control(r, q)
        assert isinstance(choice, ControlChoice)
        assert choice.k == _min_J(r, q)
        assert any(lo <= choice.u <= hi for lo, hi in choice.relation)
        assert _maps_into(r, q, [choice.u], choice.k)
        y = _f(r, q, [choice.u])
        assert choice.margin == pytest.approx(float(boundary_distance(r, choice.k - 1, y[None, :])[0]), abs=1e-12)
        gap = _dense_margin(r, q, choice.k, choice.relation) - choice.margin
        worst = max(worst, gap)
    assert worst <= ROBUST_TOL, worst


def test_robust_margin_on_multi_piece_sets_is_to_the_union_boundary(results: dict) -> None:
    """States whose R_{k-1} has several pieces: the margin is the union's (disk test), and the
    dense search does not beat it."""
    r = results["double_integrator"]
    checked = 0
    for q in _reachable_states(r, 80, seed=4):
        choice = robust_control(r, q)
        if len(r.R[choice.k - 1]) < 2:
            continue
        checked += 1
        assert _dense_margin(r, q, choice.k, choice.relation) - choice.margin <= ROBUST_TOL
        y = _f(r, q, [choice.u])
        if choice.margin > 1e-3:
            assert _disk_inside(r, choice.k - 1, y, 0.999 * choice.margin)
            assert not _disk_inside(r, choice.k - 1, y, 1.01 * choice.margin)
    assert checked >= 20


@given(data=st.data())
def test_robust_choice_property_on_the_gap(results: dict, data: st.DataObject) -> None:
    r = results["gap"]
    q = data.draw(state_in_R(r))
    choice = robust_control(r, q)
    assert _maps_into(r, q, [choice.u], choice.k)
    assert _dense_margin(r, q, choice.k, choice.relation, 501) <= choice.margin + ROBUST_TOL


def test_tie_rule_closest_to_zero_then_smaller(result_of: Any) -> None:
    """The margin has a plateau at 0.05 (half the strips' height) for f(q, u) at least 0.05
    inside a strip: the plateau end nearest 0 wins, and of -0.55 and 0.55 the smaller."""
    r = result_of(TIES_YAML, "float")
    cases = {(0.0, 0.0): -0.55, (-1.2, 0.0): 0.35, (1.2, 0.0): -0.35, (0.1, 0.0): 0.45}
    for q, expected in cases.items():
        choice = robust_control(r, list(q))
        assert choice.k == 1
        assert choice.u == pytest.approx(expected, abs=1e-9), (q, choice)
        assert choice.margin == pytest.approx(0.05, abs=1e-12)


def test_robust_control_of_the_first_apex_of_the_reversal(results: dict) -> None:
    """Figure 1: from the documented start the robust choice brakes at full deceleration."""
    r = results["reversal"]
    choice = robust_control(r, list(r.scenario.start))
    assert choice.k == 6 and choice.u == -1.0 and choice.margin > 0.01


def test_robust_control_needs_a_reachable_state(results: dict) -> None:
    r = results["gap"]
    for q, region in (([3.0, 0.0], "outside"), ([1.15, 0.6], "goal"), ([1.8, 0.0], "obstacle")):
        with pytest.raises(QueryError, match=region):
            robust_control(r, q)


def test_query_fills_u_with_the_robust_choice(results: dict) -> None:
    r = results["gap"]
    states = _reachable_states(r, 10, seed=5) + [[3.0, 0.0], [1.15, 0.6]]
    for q, report in zip(states, query_states(r, states)):
        if report.region == "reachable":
            assert report.u == robust_control(r, q).u
            assert type(report.to_json()["u"]) is float
        else:
            assert report.u is None and report.to_json()["u"] is None


def test_exact_result_gives_the_float_choice_up_to_rounding(tiny_results: dict) -> None:
    rf, rx = tiny_results["float"], tiny_results["exact"]
    for q in _reachable_states(rf, 10, seed=6):
        if _min_J(rf, q) != _min_J(rx, q):
            continue
        a, b = robust_control(rf, q), robust_control(rx, q)
        assert a.k == b.k
        assert a.u == pytest.approx(b.u, abs=1e-6)
        assert a.margin == pytest.approx(b.margin, abs=1e-6)


# --------------------------------------------------------------------------------------
# Vector controls: the documented lower bound (LP)
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def plane(result_of: Any) -> ReachResult:
    return result_of(PLANE_YAML, "float")


def test_vector_robust_control_reference(plane: ReachResult) -> None:
    """q = (0.2, 0): u = (-0.2, 0) puts f(q, u) at the goal box's center, 0.1 from its sides."""
    choice = robust_control(plane, [0.2, 0.0])
    assert choice.k == 1
    assert np.allclose(choice.u, (-0.2, 0.0), atol=1e-7)
    assert choice.margin == pytest.approx(0.1, abs=1e-7)
    report = query_states(plane, [[0.2, 0.0]])[0]
    assert np.allclose(report.to_json()["u"], [-0.2, 0.0], atol=1e-7)


def _piece_margin(result: ReachResult, k: int, Y: np.ndarray) -> np.ndarray:
    """The distance to the boundary of the piece of R_k containing each point (default metric)."""
    best = np.full(len(Y), -np.inf)
    for piece in result.R[k].pieces:
        best = np.maximum(best, piece.slack(Y).min(axis=0))
    return best


def test_vector_robust_control_is_in_the_relation_and_beats_a_grid(plane: ReachResult) -> None:
    """The vector choice maximizes the distance to its piece's boundary, a lower bound on the
    union's: no grid control does better on that bound, and the reported margin (to the
    union's boundary) is at least the bound."""
    grid = np.stack(np.meshgrid(np.linspace(-0.2, 0.2, 41), np.linspace(-0.2, 0.2, 41)), -1).reshape(-1, 2)
    checked = 0
    for q in _reachable_states(plane, 30, seed=7):
        choice = robust_control(plane, q)
        assert len(choice.u) == 2 and all(-0.2 - 1e-9 <= v <= 0.2 + 1e-9 for v in choice.u)
        assert _maps_into(plane, q, choice.u, choice.k)
        Y = np.asarray(q)[None, :] + grid
        best = float(_piece_margin(plane, choice.k - 1, Y).max())
        mine = float(_piece_margin(plane, choice.k - 1, _f(plane, q, choice.u)[None, :])[0])
        assert mine >= best - 1e-6
        assert choice.margin >= mine - 1e-12
        checked += 1
    assert checked >= 10


# --------------------------------------------------------------------------------------
# Batched classification


def _reference_classes(result: ReachResult, X: np.ndarray) -> tuple[list[str], list[int]]:
    """Region and steps of each state from the sets' own ``contains_points``, one state at
    a time, in the order of Equation 1 (D, G, O, R_1 .. R_K)."""
    pb = result.problem
    out_regions, out_steps = [], []
    for q in X:
        x = _as_point(result, q)
        if not pb.domain.contains_points(x)[0]:
            region, steps = "outside", -1
        elif pb.goal.contains_points(x)[0]:
            region, steps = "goal", 0
        elif pb.obstacle.contains_points(x)[0]:
            region, steps = "obstacle", -1
        else:
            region, steps = "lost", -1
            for k, Rk in enumerate(result.R[1:], start=1):
                if Rk.contains_points(x)[0]:
                    region, steps = "reachable", k
                    break
        out_regions.append(region)
        out_steps.append(steps)
    return out_regions, out_steps


def _as_point(result: ReachResult, q: np.ndarray) -> np.ndarray:
    from navreach.geometry import to_rational

    if not result.problem.arith.exact:
        return q[None, :]
    out = np.empty((1, len(q)), dtype=object)
    out[0, :] = [to_rational(float(v)) for v in q]
    return out


def _states_near_the_sets(result: ReachResult, count: int, seed: int) -> np.ndarray:
    """Uniform states in a box around D, and states within 1e-12..1e-3 of piece vertices."""
    rng = np.random.default_rng(seed)
    lo, hi = (np.asarray(v, dtype=np.float64) for v in result.problem.domain.box)
    span = hi - lo
    X = rng.uniform(lo - 0.1 * span, hi + 0.1 * span, size=(count, len(lo)))
    corners = np.vstack([p.vertices.astype(np.float64) for Rk in result.R for p in Rk.pieces])
    pick = corners[rng.integers(len(corners), size=count)]
    near = pick + rng.normal(size=pick.shape) * 10.0 ** rng.uniform(-12, -3, size=(count, 1))
    return np.vstack([X, near, corners])


@pytest.mark.parametrize("name", ["gap", "double_integrator", "slider"])
def test_classify_states_agrees_with_the_sets_state_by_state(results: dict, name: str) -> None:
    r = results[name]
    X = _states_near_the_sets(r, 1500, seed=3)
    classes = classify_states(r, X)
    regions, steps = _reference_classes(r, X)
    assert list(classes.regions) == regions
    assert classes.steps.tolist() == steps
    assert {"outside", "reachable"} <= set(regions)
    for i in range(0, len(X), 211):
        assert classify_state(r, X[i].tolist()) == classes[i]


@pytest.mark.parametrize("name", ["tiny-exact", "gap-robust"])
def test_classify_states_exact_and_robust(result_of: Any, name: str) -> None:
    from texts import TINY_YAML

    r = result_of(TINY_YAML, "exact") if name == "tiny-exact" else result_of(bundled("gap-robust").replace("max_steps: 20", "max_steps: 4"), "float")
    X = _states_near_the_sets(r, 300, seed=5)
    classes = classify_states(r, X)
    regions, steps = _reference_classes(r, X)
    assert list(classes.regions) == regions and classes.steps.tolist() == steps


def test_classify_states_of_nothing_and_bad_batches(results: dict) -> None:
    r = results["gap"]
    empty = classify_states(r, np.empty((0, 2)))
    assert len(empty) == 0 and empty.steps.shape == (0,)
    with pytest.raises(QueryError, match="a state has 2 numbers"):
        classify_states(r, np.zeros((3, 3)))
    with pytest.raises(QueryError, match="finite"):
        classify_states(r, [[0.0, math.nan]])


def test_the_result_caches_what_readers_derive(results: dict) -> None:
    r = results["slider"]
    first = boundary_segments(r, 0)
    assert boundary_segments(r, 0) is first
    assert ("boundary", 0, "targets") in r.cache
    classify_states(r, [[0.0, 0.0]])
    assert ("rows", "D") in r.cache


# --------------------------------------------------------------------------------------
# Batches: the same answers as state by state
# --------------------------------------------------------------------------------------

#: Float and exact, nominal and robust results, scalar controls (the batch's planar path
#: and, for the slider, relations of several pieces).
BATCH = ("gap", "reversal", "double_integrator", "slider", "gap-metric", "gap-exact", "slider-exact", "double_integrator-exact", "gap-robust")


@pytest.fixture(scope="module")
def batch_results(results: dict, result_of: Any) -> dict[str, ReachResult]:
    out = dict(results)
    out["gap-exact"] = result_of(bundled("gap"), "exact")
    out["slider-exact"] = result_of(SLIDER_YAML, "exact")
    out["double_integrator-exact"] = result_of(bundled("double_integrator"), "exact")
    out["gap-robust"] = result_of(bundled("gap-robust").replace("max_steps: 20", "max_steps: 4"), "float")
    return out


@st.composite
def _batch_states(draw: st.DrawFn, result: ReachResult) -> np.ndarray:
    """States anywhere around D, and states within 1e-12 .. 1e-3 of vertices of the sets."""
    lo, hi = (np.asarray(v, dtype=np.float64) for v in result.problem.domain.box)
    span = hi - lo
    box = [st.floats(float(a - 0.1 * s), float(b + 0.1 * s)) for a, b, s in zip(lo, hi, span)]
    spread = draw(st.lists(st.tuples(*box), min_size=1, max_size=12))
    corners = np.vstack([p.vertices.astype(np.float64) for Rk in result.R[1:] for p in Rk.pieces])
    near = []
    for _ in range(draw(st.integers(0, 8))):
        v = corners[draw(st.integers(0, len(corners) - 1))]
        offset = draw(st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)))
        near.append(v + np.array(offset) * 10.0 ** draw(st.floats(-12.0, -3.0)))
    return np.vstack([np.array(spread, dtype=np.float64).reshape(-1, 2), *near])


@pytest.mark.parametrize("name", BATCH)
@settings(max_examples=12)
@given(data=st.data())
def test_batches_give_the_per_state_relation_and_choice(batch_results: dict, name: str, data: st.DataObject) -> None:
    """control_relations and choose_controls on a batch (shuffled, in chunks of a drawn
    size) give each state exactly the numbers of control_relation and choose_control."""
    from navreach import control
    from navreach.geometry import envelope

    r = batch_results[name]
    X = data.draw(_batch_states(r))
    classes = classify_states(r, X)
    reach = np.flatnonzero(classes.regions == "reachable")
    assume(len(reach) > 0)
    reach = np.array(data.draw(st.permutations(reach.tolist())), dtype=np.intp)
    Xr, kr = X[reach], classes.steps[reach]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(control, "BATCH_CHUNK", data.draw(st.sampled_from([1, 3, 4096])))
        mp.setattr(envelope, "ENVELOPE_CHUNK", data.draw(st.sampled_from([1, 2, 1024])))
        relations = control.control_relations(r, Xr, kr)
        choices = control.choose_controls(r, Xr, kr, relations)
    for i, (q, k) in enumerate(zip(Xr.tolist(), kr.tolist())):
        assert (k, relations[i]) == control_relation(r, q, k)
        if not relations[i]:
            assert choices.u[i] is None and math.isnan(choices.margin[i])
            continue
        one = choose_control(r, q, k, relations[i])
        assert (choices.u[i], float(choices.margin[i])) == (one.u, one.margin)
        assert robust_control(r, q) == one


def test_batch_of_vector_controls_is_state_by_state(plane: ReachResult) -> None:
    X = np.array([[0.2, 0.0], [0.15, -0.1], [0.0, 0.25]])
    classes = classify_states(plane, X)
    assert list(classes.regions) == ["reachable"] * 3
    relations = control_relations(plane, X, classes.steps)
    choices = choose_controls(plane, X, classes.steps, relations)
    for i, q in enumerate(X.tolist()):
        one = robust_control(plane, q)
        assert relations[i] == one.relation and choices.u[i] == one.u and choices.margin[i] == one.margin


def test_batches_of_nothing(results: dict) -> None:
    r = results["gap"]
    assert control_relations(r, np.empty((0, 2)), np.empty(0, dtype=int)) == []
    choices = choose_controls(r, np.empty((0, 2)), np.empty(0, dtype=int), [])
    assert choices.u == [] and choices.margin.shape == (0,)
