"""Tests of navreach.query: regions, ``min J_q`` and the control relation of Theorem 1.

Section 3 of the paper: for a state q, ``J_q = {k >= 1 : q in R_k}``, ``steps = min J_q``,
and ``U_{q,k} = {u in U : f(q, u) in R_{k-1}}`` with ``f(q, u) = A q + B u + c``.  The
tests decide membership with the sets themselves (``R[k].contains_points``), never with the
query module, so that they check it rather than restate it.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from navreach.control import REGIONS, classify_state, control_relation
from navreach.errors import QueryError
from navreach.geometry import FLOAT, Polytope, to_rational
from navreach.query import StateReport, query_lines, query_states, read_points_csv
from navreach.result import ReachResult
from navreach.tolerances import AGREEMENT_TOL

from texts import PLANE_YAML, SLIDER_YAML

MODES = ("float", "exact")
SCALAR_SCENARIOS = ("tiny", "slider")


@pytest.fixture(scope="module")
def results(tiny_results: dict[str, ReachResult], result_of: Any) -> dict[tuple[str, str], ReachResult]:
    """``results[scenario, mode]`` for the tiny hopper and the slider, in both modes."""
    out = {("tiny", mode): tiny_results[mode] for mode in MODES}
    out.update({("slider", mode): result_of(SLIDER_YAML, mode) for mode in MODES})
    return out


# --------------------------------------------------------------------------------------
# Independent helpers: membership straight from the sets
# --------------------------------------------------------------------------------------


def _exact(result: ReachResult) -> bool:
    return result.problem.arith.exact


def _as_point(result: ReachResult, values: Sequence[float]) -> np.ndarray:
    """A point in the result's number type (floats become rationals as navreach reads them)."""
    if _exact(result):
        out = np.empty(len(values), dtype=object)
        out[:] = [to_rational(v) for v in values]
        return out
    return np.asarray(values, dtype=np.float64)


def _step(result: ReachResult, q: Sequence[float], u: Sequence[float]) -> np.ndarray:
    """``f(q, u) = A q + B u + c`` in the result's arithmetic."""
    system = result.problem.system
    return system.A.dot(_as_point(result, q)) + system.B.dot(_as_point(result, u)) + system.c


def _maps_into(result: ReachResult, q: Sequence[float], u: Sequence[float], k: int) -> bool:
    """Whether ``f(q, u)`` lies in ``R_{k-1}``, as ``R[k-1].contains_points`` decides."""
    return bool(result.R[k - 1].contains_points(_step(result, q, u)[None, :])[0])


def _maps_into_many(result: ReachResult, q: Sequence[float], us: Sequence[float], k: int) -> np.ndarray:
    """``_maps_into`` for many scalar controls *us* at once."""
    system = result.problem.system
    base = system.A.dot(_as_point(result, q)) + system.c
    U = _as_point(result, us)
    Y = base[None, :] + U[:, None] * system.B[:, 0][None, :]
    return result.R[k - 1].contains_points(Y)


def _in(union: Any, result: ReachResult, q: Sequence[float]) -> bool:
    return bool(union.contains_points(_as_point(result, q)[None, :])[0])


def _expected(result: ReachResult, q: Sequence[float]) -> tuple[str, int | None]:
    """``(region, min J_q)`` computed from the sets directly."""
    pb = result.problem
    if not pb.domain.contains_points(_as_point(result, q)[None, :])[0]:
        return "outside", None
    if _in(pb.goal, result, q):
        return "goal", 0
    if _in(pb.obstacle, result, q):
        return "obstacle", None
    J = [k for k in range(1, len(result.R)) if _in(result.R[k], result, q)]
    return ("reachable", min(J)) if J else ("lost", None)


def _u_range(result: ReachResult) -> tuple[float, float]:
    V = result.problem.controls.vertices.astype(np.float64)
    return float(V.min()), float(V.max())


def _center(p: Polytope) -> tuple[float, np.ndarray]:
    radius, center = p.chebyshev()
    assert center is not None
    return float(radius), center.astype(np.float64)


def _all_rows(results: Sequence[ReachResult]) -> tuple[np.ndarray, np.ndarray]:
    """Every halfspace row (unit norm, float) of D, G, O and every R_k of *results*."""
    rows, rhs = [], []
    for r in results:
        pb = r.problem
        polys = [pb.domain, *pb.goal.pieces, *pb.obstacle.pieces]
        polys += [p for Rk in r.R for p in Rk.pieces]
        for p in polys:
            A = p.A.astype(np.float64)
            b = p.b.astype(np.float64)
            norms = np.linalg.norm(A, axis=1)
            rows.append(A / norms[:, None])
            rhs.append(b / norms)
    return np.vstack(rows), np.concatenate(rhs)


def _boundary_distance(results: Sequence[ReachResult], X: np.ndarray) -> np.ndarray:
    """A lower bound on each point's distance to a boundary of D, G, O or some R_k."""
    A, b = _all_rows(results)
    return np.min(np.abs(b[None, :] - X @ A.T), axis=1)


def _random_states(result: ReachResult, count: int, seed: int, margin: float = 0.1) -> np.ndarray:
    """*count* states uniform in D's bounding box enlarged by *margin* (some lie outside D)."""
    lo, hi = result.problem.domain.box
    rng = np.random.default_rng(seed)
    return rng.uniform(lo - margin, hi + margin, size=(count, len(lo)))


def _check_intervals(result: ReachResult, intervals: list) -> None:
    """Sorted, disjoint, non-empty closed intervals within U."""
    ulo, uhi = _u_range(result)
    assert intervals, "a reachable state has an empty control relation"
    for lo, hi in intervals:
        assert type(lo) is float and type(hi) is float
        assert ulo <= lo <= hi <= uhi
    for (_, hi), (lo, _) in zip(intervals, intervals[1:]):
        assert hi < lo, f"intervals overlap or are out of order: {intervals}"


def _samples(lo: float, hi: float) -> list[float]:
    """Points strictly inside [lo, hi] (both ends are tested on their own)."""
    return [lo + t * (hi - lo) for t in (0.001, 0.1, 0.5, 0.9, 0.999)]


# --------------------------------------------------------------------------------------
# Regions, by construction
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("mode", MODES)
def test_region_of_constructed_states(results: dict, mode: str) -> None:
    r = results["tiny", mode]
    pb = r.problem
    cases: list[tuple[np.ndarray, str, int | None]] = []
    for piece in pb.goal.pieces:
        radius, c = _center(piece)
        assert radius > 1e-3
        cases.append((c, "goal", 0))
    for piece in pb.obstacle.pieces:
        radius, c = _center(piece)
        if radius > 1e-3:
            cases.append((c, "obstacle", None))
    assert any(region == "obstacle" for _, region, _ in cases)
    # The center of a piece of P_k is in R_k and away from every R_j, j < k: min J_q = k.
    for k in range(1, len(r.P)):
        for piece in r.P[k].pieces:
            radius, c = _center(piece)
            if radius > 1e-3:
                cases.append((c, "reachable", k))
    assert {steps for _, region, steps in cases if region == "reachable"} == set(range(1, len(r.R)))
    # Outside the domain box x in [-1, 2], xdot in [-1.5, 1.5].
    for q in ([2.5, 0.0], [0.0, -1.6], [-1.0 - 1e-6, 0.0], [2.0, 1.5 + 1e-6], [-50.0, 50.0]):
        cases.append((np.array(q), "outside", None))
    # Lost: in D, in none of G, O, R_1 .. R_K, and far from all their boundaries.
    X = _random_states(r, 400, seed=3, margin=-0.01)
    dist = _boundary_distance([r], X)
    lost = [x for x, d in zip(X, dist) if d > 1e-3 and _expected(r, x) == ("lost", None)]
    assert lost, "the tiny scenario should have lost states"
    cases += [(x, "lost", None) for x in lost[:5]]

    reports = query_states(r, np.array([c for c, _, _ in cases]))
    for (q, region, steps), report in zip(cases, reports):
        assert (report.region, report.steps) == (region, steps), q
        assert classify_state(r, q.tolist()) == (region, steps)
        assert report.state == tuple(float(v) for v in q)
        # The robust choice (navreach.control) for reachable states only.
        assert (report.u is None) == (region != "reachable")


@pytest.mark.parametrize("mode", MODES)
def test_goal_obstacle_lost_get_all_of_U_and_outside_gets_none(results: dict, mode: str) -> None:
    for name in SCALAR_SCENARIOS:
        r = results[name, mode]
        ulo, uhi = _u_range(r)
        X = _random_states(r, 300, seed=11)
        seen = set()
        for report in query_states(r, X):
            seen.add(report.region)
            if report.region == "outside":
                assert report.controls is None and report.steps is None
            elif report.region in ("goal", "obstacle", "lost"):
                assert report.controls == [[ulo, uhi]]
            else:
                assert report.region == "reachable"
        assert seen == set(REGIONS), name


# --------------------------------------------------------------------------------------
# steps = min J_q
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SCALAR_SCENARIOS)
@pytest.mark.parametrize("mode", MODES)
def test_steps_is_min_J_q_on_300_random_states(results: dict, name: str, mode: str) -> None:
    r = results[name, mode]
    X = _random_states(r, 300, seed=7)
    reports = query_states(r, X)
    assert len(reports) == 300
    for q, report in zip(X, reports):
        assert (report.region, report.steps) == _expected(r, q), q
    assert sum(report.region == "reachable" for report in reports) >= 10


@pytest.mark.parametrize("mode", MODES)
@given(x=st.floats(-1.2, 2.2), xdot=st.floats(-1.7, 1.7))
def test_classify_state_is_min_J_q(results: dict, mode: str, x: float, xdot: float) -> None:
    r = results["tiny", mode]
    assert classify_state(r, [x, xdot]) == _expected(r, [x, xdot])


# --------------------------------------------------------------------------------------
# The control relation (Theorem 1)
# --------------------------------------------------------------------------------------


@st.composite
def _state_in_some_R_k(draw: st.DrawFn, result: ReachResult) -> list[float]:
    """A convex combination of the vertices of a piece of some R_k, k >= 1."""
    pieces = [p for Rk in result.R[1:] for p in Rk.pieces]
    piece = pieces[draw(st.integers(0, len(pieces) - 1))]
    V = piece.vertices.astype(np.float64)
    w = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=len(V), max_size=len(V)))) + 1e-3
    return (w / w.sum() @ V).tolist()


@pytest.mark.parametrize("name", SCALAR_SCENARIOS)
@pytest.mark.parametrize("mode", MODES)
@given(data=st.data())
def test_control_relation_is_sound_for_every_k_in_J_q(results: dict, name: str, mode: str, data: st.DataObject) -> None:
    r = results[name, mode]
    q = data.draw(_state_in_some_R_k(r))
    report = query_states(r, [q])[0]
    assume(report.region == "reachable")
    assert report.steps is not None
    _check_intervals(r, report.controls)
    assert report.controls == control_relation(r, q, report.steps)[1]
    J = [k for k in range(1, len(r.R)) if _in(r.R[k], r, q)]
    assert min(J) == report.steps
    for k in J:
        intervals = control_relation(r, q, k)[1]
        _check_intervals(r, intervals)
        for lo, hi in intervals:
            if _exact(r) and hi - lo < 1e-9:
                continue  # the float ends are rounded: no sample is safely inside
            for u in _samples(lo, hi):
                assert _maps_into(r, q, [u], k), (q, k, u, intervals)


@pytest.mark.parametrize("name", SCALAR_SCENARIOS)
@pytest.mark.parametrize("mode", MODES)
def test_controls_just_outside_the_intervals_miss_R_k_minus_1(results: dict, name: str, mode: str) -> None:
    r = results[name, mode]
    ulo, uhi = _u_range(r)
    probes = 0
    X = _random_states(r, 400, seed=5)
    for q, report in zip(X, query_states(r, X)):
        if report.region != "reachable":
            continue
        intervals = report.controls
        for lo, hi in intervals:
            for end, u in ((lo, lo - 1e-6), (hi, hi + 1e-6)):
                if abs(end - ulo) < 1e-12 or abs(end - uhi) < 1e-12:
                    continue  # an end of U: nothing lies beyond it
                if not ulo <= u <= uhi or any(a <= u <= b for a, b in intervals):
                    continue  # beyond U, or across a gap narrower than the probe
                probes += 1
                assert not _maps_into(r, q, [u], report.steps), (q.tolist(), u, intervals)
    assert probes >= 10


@pytest.mark.parametrize("name", SCALAR_SCENARIOS)
@pytest.mark.parametrize("mode", MODES)
def test_control_relation_is_complete_on_a_grid_of_U(results: dict, name: str, mode: str) -> None:
    """Every u of a fine grid of U with f(q, u) in R_{k-1} lies in a reported interval."""
    r = results[name, mode]
    ulo, uhi = _u_range(r)
    grid = np.linspace(ulo, uhi, 101)
    slack = 1e-12 if _exact(r) else 1e-8
    X = _random_states(r, 60, seed=13)
    for q, report in zip(X, query_states(r, X)):
        if report.region != "reachable":
            continue
        inside = _maps_into_many(r, q, grid, report.steps)
        assert inside.any()
        for u in grid[inside]:
            assert any(lo - slack <= u <= hi + slack for lo, hi in report.controls), (q.tolist(), u)


@pytest.mark.parametrize("name", SCALAR_SCENARIOS)
def test_interval_ends_map_into_R_k_minus_1(results: dict, name: str) -> None:
    """The reported intervals are closed: their ends are controls of U_{q,k} too (float mode).

    f(q, end) must pass the same ``contains_points`` test that classified q.
    """
    r = results[name, "float"]
    ends, misses = 0, []
    X = _random_states(r, 400, seed=17)
    for q, report in zip(X, query_states(r, X)):
        if report.region != "reachable":
            continue
        for lo, hi in report.controls:
            for u in (lo, hi):
                ends += 1
                if not _maps_into(r, q, [u], report.steps):
                    misses.append((q.tolist(), u))
    assert ends >= 10
    assert not misses, f"{len(misses)} of {ends} interval ends map outside R_(k-1), e.g. {misses[0]}"


@pytest.mark.parametrize("mode", MODES)
def test_interval_ends_map_into_R_k_minus_1_up_to_rounding(results: dict, mode: str) -> None:
    """In both modes the ends are right up to the float rounding of the reported numbers."""
    for name in SCALAR_SCENARIOS:
        r = results[name, mode]
        X = _random_states(r, 200, seed=19)
        for q, report in zip(X, query_states(r, X)):
            if report.region != "reachable":
                continue
            for lo, hi in report.controls:
                for u in (lo, hi):
                    y = _step(r, q, [u])
                    best = max(float(piece.slack(y[None, :]).min()) for piece in r.R[report.steps - 1].pieces)
                    assert best >= -r.problem.arith.contains_tol - 1e-14, (name, q.tolist(), u, best)


@pytest.mark.parametrize("mode", MODES)
def test_reachable_states_on_the_boundary_get_controls(results: dict, mode: str) -> None:
    """The vertices of the R_k are in R_k (closed sets), so some u must take them on."""
    for name in SCALAR_SCENARIOS:
        r = results[name, mode]
        V = np.array([v.astype(np.float64) for Rk in r.R[1:] for p in Rk.pieces for v in p.vertices])
        reports = [rep for rep in query_states(r, V) if rep.region == "reachable"]
        assert reports
        for report in reports:
            _check_intervals(r, report.controls)


@pytest.mark.parametrize("mode", MODES)
def test_slider_reference_values(results: dict, mode: str) -> None:
    """Hand-computed: f(q, u) = (x + u, xdot) must land in the goal strips (or in R_1)."""
    r = results["slider", mode]
    expected = {
        (0.0, 0.0): ("reachable", 1, [[-0.8, -0.4], [0.4, 0.8]]),  # [0.4, 0.6] and [0.6, 0.8] join
        (0.0, 0.3): ("reachable", 1, [[-0.8, -0.4], [0.4, 0.6]]),  # above the low right box
        (1.2, 0.0): ("reachable", 1, [[-0.8, -0.4]]),
        # R_1 on xdot = 0 is [-1.8, 1.5] minus G; from x = -1.9 only [-1.8, -0.8] is in range.
        (-1.9, 0.0): ("reachable", 2, [[0.1, 1.0]]),
        (0.5, 0.0): ("goal", 0, [[-1.0, 1.0]]),
        (1.7, 0.0): ("obstacle", None, [[-1.0, 1.0]]),
        (0.0, 0.9): ("lost", None, [[-1.0, 1.0]]),  # u moves x only; G has |xdot| <= 0.5
        (2.5, 0.0): ("outside", None, None),
    }
    reports = query_states(r, [list(q) for q in expected])
    for (q, (region, steps, controls)), report in zip(expected.items(), reports):
        assert (report.region, report.steps) == (region, steps), q
        if controls is None:
            assert report.controls is None
        else:
            assert np.allclose(report.controls, controls, rtol=0, atol=1e-8), (q, report.controls)
            assert len(report.controls) == len(controls)


# --------------------------------------------------------------------------------------
# Vector controls: U_{q,k} as polytopes
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module", params=MODES)
def plane(request: pytest.FixtureRequest, result_of: Any) -> ReachResult:
    return result_of(PLANE_YAML, request.param)


def test_vector_control_relation_reference(plane: ReachResult) -> None:
    """q = (0.2, 0): q + u in [-0.1, 0.1]^2 and u in [-0.2, 0.2]^2 give [-0.2, -0.1] x [-0.1, 0.1]."""
    report = query_states(plane, [[0.2, 0.0]])[0]
    assert (report.region, report.steps) == ("reachable", 1)
    assert len(report.controls) == 1
    p = report.controls[0]
    assert set(p) == {"A", "b"}
    V = Polytope(p["A"], p["b"], FLOAT).vertices
    lo, hi = V.min(axis=0), V.max(axis=0)
    assert np.allclose(lo, [-0.2, -0.1], atol=1e-8) and np.allclose(hi, [-0.1, 0.1], atol=1e-8)
    json.dumps(report.to_json())


def test_vector_control_relation_is_sound(plane: ReachResult) -> None:
    X = _random_states(plane, 200, seed=23)
    checked = 0
    for q, report in zip(X, query_states(plane, X)):
        if report.region != "reachable" or not report.controls:
            continue
        for p in report.controls:
            poly = Polytope(p["A"], p["b"], FLOAT)
            _, c = _center(poly)
            for v in poly.vertices:
                u = c + 0.98 * (v - c)
                checked += 1
                assert _maps_into(plane, q, u.tolist(), report.steps), (q.tolist(), u.tolist())
    assert checked >= 20


def test_vector_control_relation_not_empty_on_the_boundary(plane: ReachResult) -> None:
    """A state of R_k on its boundary may have a single u, or a segment of them: still some.

    q = (0.3, 0.0) needs u = (-0.2, u2) with |u2| <= 0.1 (a segment of U); q = (0.3, 0.3)
    needs u = (-0.2, -0.2) (a corner of U).  Both are in R_1 (closed).
    """
    empty = []
    for q in ([0.3, 0.0], [0.3, 0.3], [0.25, 0.3], [0.2, 0.0]):
        report = query_states(plane, [q])[0]
        assert (report.region, report.steps) == ("reachable", 1), q
        if not report.controls:
            empty.append(q)
    assert not empty, f"reachable states with no control at all: {empty}"


# --------------------------------------------------------------------------------------
# Float and exact agree away from boundaries
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", SCALAR_SCENARIOS)
def test_float_and_exact_agree_away_from_boundaries(results: dict, name: str) -> None:
    rf, re = results[name, "float"], results[name, "exact"]
    X = _random_states(rf, 300, seed=29)
    far = _boundary_distance([rf, re], X) >= AGREEMENT_TOL
    assert far.sum() >= 280
    for q, a, b in zip(X[far], query_states(rf, X[far]), query_states(re, X[far])):
        assert (a.region, a.steps) == (b.region, b.steps), q
        if a.controls is None:
            assert b.controls is None
        elif a.region == "reachable":
            assert len(a.controls) == len(b.controls)
            assert np.allclose(a.controls, b.controls, rtol=0, atol=1e-5), q
        else:
            assert a.controls == b.controls


# --------------------------------------------------------------------------------------
# The report, its JSON form, and bad input
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("mode", MODES)
def test_to_json_is_plain_json_with_floats(results: dict, mode: str) -> None:
    for name in SCALAR_SCENARIOS:
        r = results[name, mode]
        regions = set()
        for report in query_states(r, _random_states(r, 200, seed=31)):
            obj = report.to_json()
            assert set(obj) == {"state", "region", "steps", "controls", "u"}
            assert json.loads(json.dumps(obj, allow_nan=False)) == obj
            assert all(type(v) is float for v in obj["state"])
            assert obj["region"] in REGIONS
            assert obj["steps"] is None or type(obj["steps"]) is int
            if obj["region"] == "reachable":
                assert type(obj["u"]) is float and any(lo <= obj["u"] <= hi for lo, hi in obj["controls"])
            else:
                assert obj["u"] is None
            if obj["controls"] is not None:
                assert all(type(v) is float for interval in obj["controls"] for v in interval)
            regions.add(obj["region"])
        assert regions == set(REGIONS)


@pytest.mark.parametrize("mode", MODES)
def test_query_lines_are_the_reports_as_json(results: dict, result_of: Any, mode: str) -> None:
    """The fast path of navreach query prints, byte for byte, json.dumps of each report."""
    for r in [results[name, mode] for name in SCALAR_SCENARIOS] + [result_of(PLANE_YAML, mode)]:
        X = _random_states(r, 150, seed=37)
        assert query_lines(r, X) == [json.dumps(report.to_json(), allow_nan=False) for report in query_states(r, X)]
    assert query_lines(results["tiny", mode], np.empty((0, 2))) == []


def test_query_states_accepts_one_state_lists_and_arrays(tiny_results: dict) -> None:
    r = tiny_results["float"]
    one = query_states(r, [0.1, 0.7])
    assert len(one) == 1 and isinstance(one[0], StateReport)
    assert one[0].state == (0.1, 0.7)
    rows = [[0.1, 0.7], [-0.5, 0.3], [5.0, 0.0]]
    assert query_states(r, rows) == query_states(r, np.array(rows))
    assert query_states(r, np.empty((0, 2))) == []


@pytest.mark.parametrize(
    "states, message",
    [
        ([[0.1, 0.2, 0.3]], "a state has 2 numbers (x, xdot); got 3"),
        ([[0.1]], "a state has 2 numbers (x, xdot); got 1"),
        ([[0.1, float("nan")]], "finite"),
        ([[float("inf"), 0.0]], "finite"),
        ([[0.0, 0.0], [0.0, float("-inf")]], "finite"),
    ],
)
def test_query_states_rejects_bad_states(tiny_results: dict, states: list, message: str) -> None:
    with pytest.raises(QueryError) as info:
        query_states(tiny_results["float"], states)
    assert message in str(info.value)


# --------------------------------------------------------------------------------------
# read_points_csv
# --------------------------------------------------------------------------------------


def test_read_points_csv(tmp_path: Path) -> None:
    path = tmp_path / "points.csv"
    path.write_text(" x , xdot\n0.1,0.7\n\n-0.5, 0.3\n1e-3,-2\n", encoding="utf-8")
    points = read_points_csv(path, ("x", "xdot"))
    assert points.dtype == np.float64
    assert points.tolist() == [[0.1, 0.7], [-0.5, 0.3], [0.001, -2.0]]
    path.write_text("p,v\n", encoding="utf-8")
    assert read_points_csv(path, ("p", "v")).shape == (0, 2)


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "empty points file; expected a header line x,xdot"),
        ("a,b\n0,0\n", "line 1: header must name the columns x,xdot (in any order); got a,b"),
        ("x\n0\n", "line 1: header must name the columns x,xdot (in any order); got x"),
        ("x,xdot\n0,0\n1.0,abc\n", "line 3: not a number: 1.0,abc"),
        ("x,xdot\n0,0,0\n", "line 2: expected 2 values, got 3"),
        ("x,xdot\n0.5\n", "line 2: expected 2 values, got 1"),
        ("x,xdot\n0,0\n\n0,nan\n", "line 4: values must be finite"),
        ("x,xdot\ninf,0\n", "line 2: values must be finite"),
        ("x,xdot\n0,0\n1,x\n2," + "9" * 200_000 + "\n", "line 3: not a number: 1,x"),
        ("x,xdot\n0,0\n1," + "9" * 200_000 + "\n", "line 3: not CSV"),
    ],
)
def test_read_points_csv_names_file_and_line(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "points.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(QueryError) as info:
        read_points_csv(path, ("x", "xdot"))
    assert str(info.value).startswith(f"{path}: {message}")
    assert "\n" not in str(info.value)


def test_read_points_csv_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.csv"
    with pytest.raises(QueryError) as info:
        read_points_csv(path, ("x", "xdot"))
    assert str(info.value).startswith(f"{path}: cannot read points file")


# -- robust results ------------------------------------------------------------------------

from texts import TINY_YAML  # noqa: E402

#: The tiny gap with an apex error box W: its sets are the robust C_k.
TINY_ROBUST_YAML = TINY_YAML.replace("max_steps: 3", "max_steps: 4") + "disturbance: {x: [-0.01, 0.01], xdot: [-0.01, 0.01]}\n"


def _w_grid(W: Polytope, n: int = 5) -> np.ndarray:
    V = W.vertices.astype(np.float64)
    lo, hi = V.min(axis=0), V.max(axis=0)
    axes = [np.linspace(a, b, n) for a, b in zip(lo, hi)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(lo))


@pytest.mark.parametrize("mode", MODES)
def test_robust_query_lands_every_disturbed_successor_in_c_k_minus_1(result_of: Any, mode: str) -> None:
    """For a state of C_k \\ C_{k-1}: steps = k, and f(q, u) + w lies in C_{k-1} for every w in W."""
    result = result_of(TINY_ROBUST_YAML, mode)
    assert result.robust
    rng = np.random.default_rng(17)
    lo, hi = np.array([-1.0, -1.5]), np.array([2.0, 1.5])
    X = lo + (hi - lo) * rng.random((400, 2))
    reports = query_states(result, X)
    ws = _w_grid(result.problem.disturbance)
    system = result.problem.system.to(FLOAT)
    seen = 0
    for q, report in zip(X, reports):
        if report.region != "reachable":
            continue
        k = report.steps
        assert result.R[k].contains_points(q[None, :])[0]
        assert not result.R[k - 1].contains_points(q[None, :])[0]
        nxt = system.step(q, np.array([report.u])) + ws
        assert result.R[k - 1].contains_points(nxt).all(), (q.tolist(), k, report.u)
        seen += 1
    assert seen > 40


def test_robust_and_nominal_steps_of_the_same_state(result_of: Any) -> None:
    """C_k holds only states with a k-step plan, so robust steps are at least min J_q."""
    robust = result_of(TINY_ROBUST_YAML, "float")
    nominal = result_of(TINY_YAML.replace("max_steps: 3", "max_steps: 4"), "float")
    rng = np.random.default_rng(3)
    X = np.array([-1.0, -1.5]) + np.array([3.0, 3.0]) * rng.random((300, 2))
    both = 0
    for r, n in zip(query_states(robust, X), query_states(nominal, X)):
        if r.region == "reachable":
            assert n.region == "reachable" and n.steps <= r.steps
            both += 1
    assert both > 20


def test_points_csv_columns_in_any_order_and_a_byte_order_mark(tmp_path: Path) -> None:
    path = tmp_path / "points.csv"
    path.write_text("\ufeffxdot, x\n0.7,0.1\n0.3,-0.5\n", encoding="utf-8")
    assert read_points_csv(path, ("x", "xdot")).tolist() == [[0.1, 0.7], [-0.5, 0.3]]


def test_points_csv_comes_in_chunks(tmp_path: Path) -> None:
    from navreach.query import iter_points_csv

    path = tmp_path / "points.csv"
    path.write_text("x,xdot\n" + "".join(f"{i},0\n" for i in range(10)), encoding="utf-8")
    chunks = list(iter_points_csv(path, ("x", "xdot"), chunk=4))
    assert [len(c) for c in chunks] == [4, 4, 2]
    assert np.vstack(chunks)[:, 0].tolist() == list(range(10))


def test_points_csv_refuses_devices_and_fifos(tmp_path: Path) -> None:
    import os

    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    for path in (Path("/dev/zero"), fifo):
        with pytest.raises(QueryError, match="not a regular file"):
            read_points_csv(path, ("x", "xdot"))


# --------------------------------------------------------------------------------------
# Apex-height modes: a points file with a height column


def test_each_row_is_answered_at_its_own_apex_height(hurdle_high) -> None:
    from navreach.heightcontrol import query_height_states
    from navreach.query import query_height_rows

    rng = np.random.default_rng(8)
    X = np.column_stack([rng.uniform(-1, 1.5, 40), rng.uniform(-0.5, 1.0, 40)])
    Y = rng.choice(hurdle_high.heights, size=40)
    rows = query_height_rows(hurdle_high, X, Y)
    assert [r.height for r in rows] == Y.tolist() and [r.state for r in rows] == [tuple(q) for q in X.tolist()]
    for y in hurdle_high.heights:
        mine = np.flatnonzero(Y == y)
        assert [rows[i] for i in mine] == query_height_states(hurdle_high, X[mine], y)
    assert {r.region for r in rows} >= {"reachable", "obstacle"}
    assert query_height_rows(hurdle_high, X[:3], 0.85) == query_height_states(hurdle_high, X[:3], 0.85)
    with pytest.raises(QueryError, match=r"apex height 0.7 is not one of the result's apex heights \(0.65, 0.85 m\)"):
        query_height_rows(hurdle_high, X[:2], [0.65, 0.7])


def test_query_points_with_a_height_column(tmp_path: Path, hurdle_high, hurdle_high_h5: Path) -> None:
    from typer.testing import CliRunner

    from navreach.cli import app
    from navreach.heightcontrol import query_height_states

    def invoke(*args: object):
        return CliRunner().invoke(app, [str(a) for a in args])

    points = tmp_path / "points.csv"
    points.write_text("height,xdot,x\n0.85,0.3,-0.5\n0.65,0.3,-0.5\n\n0.65,5,5\n", encoding="utf-8")
    result = invoke("query", hurdle_high_h5, "--points", points)
    assert result.exit_code == 0, result.stderr
    rows = [json.loads(line) for line in result.stdout.splitlines()]
    expected = [query_height_states(hurdle_high, [q], y)[0].to_json() for q, y in (([-0.5, 0.3], 0.85), ([-0.5, 0.3], 0.65), ([5.0, 5.0], 0.65))]
    assert rows == json.loads(json.dumps(expected))
    assert [r["height"] for r in rows] == [0.85, 0.65, 0.65] and rows[2]["region"] == "outside"
    # Without the column every row is at --height (default the lowest).
    plain = tmp_path / "plain.csv"
    plain.write_text("x,xdot\n-0.5,0.3\n", encoding="utf-8")
    high = invoke("query", hurdle_high_h5, "--points", plain, "--height", "0.85")
    assert high.exit_code == 0 and json.loads(high.stdout) == rows[0]
    for text, message in [
        ("x,xdot,height\n-0.5,0.3,0.65\n-0.5,0.3,0.7\n", "line 3: column height: apex height 0.7 is not one of the result's apex heights (0.65, 0.85 m)"),
        ("x,xdot,height\n-0.5,0.3,high\n", "line 2: column height: not a number: 'high'"),
        ("x,xdot,height\n-0.5,0.3\n", "line 2: expected 3 values, got 2"),
        ("x,xdot,stage\n-0.5,0.3,0\n", "line 1: header must name the columns x,xdot and optionally height (in any order)"),
    ]:
        bad = tmp_path / "bad.csv"
        bad.write_text(text, encoding="utf-8")
        answer = invoke("query", hurdle_high_h5, "--points", bad)
        assert answer.exit_code == 1 and answer.stdout == ""
        (line,) = answer.stderr.splitlines()
        assert line.startswith(f"navreach: error: {bad}: {message}"), line
    both = invoke("query", hurdle_high_h5, "--points", points, "--height", "0.65")
    assert both.exit_code == 1 and both.stderr.splitlines() == [f"navreach: error: {points}: line 1: the file has a height column: give --height or the column, not both"]


# --------------------------------------------------------------------------------------
# Courses with apex heights: a points file with stage and height columns


def test_each_row_is_answered_in_its_own_stage_and_height(course_high) -> None:
    from navreach.courseheightcontrol import query_course_height_states
    from navreach.query import query_course_height_rows

    rng = np.random.default_rng(11)
    X = np.column_stack([rng.uniform(-1, 2.5, 40), rng.uniform(-0.5, 1.5, 40)])
    S = rng.integers(0, 2, size=40)
    Y = rng.choice(course_high.heights, size=40)
    rows = query_course_height_rows(course_high, X, S, Y)
    assert [(r.stage, r.height) for r in rows] == list(zip(S.tolist(), Y.tolist()))
    assert [r.state for r in rows] == [tuple(q) for q in X.tolist()]
    for s in (0, 1):
        for y in course_high.heights:
            mine = np.flatnonzero((S == s) & (Y == y))
            assert [rows[i] for i in mine] == query_course_height_states(course_high, X[mine], s, y)
    assert {r.region for r in rows} >= {"reachable", "obstacle"}
    assert query_course_height_rows(course_high, X[:3], 1, 0.85) == query_course_height_states(course_high, X[:3], 1, 0.85)
    with pytest.raises(QueryError, match=r"apex height 0.7 is not one of the result's apex heights \(0.65, 0.85 m\)"):
        query_course_height_rows(course_high, X[:2], 0, [0.65, 0.7])
    with pytest.raises(QueryError, match="stage 2 is out of range"):
        query_course_height_rows(course_high, X[:2], [0, 2], 0.65)


def test_query_points_with_stage_and_height_columns(tmp_path: Path, course_high, course_high_h5: Path) -> None:
    from typer.testing import CliRunner

    from navreach.cli import app
    from navreach.courseheightcontrol import query_course_height_states

    def invoke(*args: object, stdin: str | None = None):
        return CliRunner().invoke(app, [str(a) for a in args], input=stdin)

    def expected(cases) -> list:
        return json.loads(json.dumps([query_course_height_states(course_high, [q], s, y)[0].to_json() for q, s, y in cases]))

    points = tmp_path / "points.csv"
    points.write_text("height,xdot,stage,x\n0.85,0.9,1,1.6\n0.65,1.0,0,-0.9\n\n0.65,5,1,5\n", encoding="utf-8")
    result = invoke("query", course_high_h5, "--points", points)
    assert result.exit_code == 0, result.stderr
    rows = [json.loads(line) for line in result.stdout.splitlines()]
    assert rows == expected([([1.6, 0.9], 1, 0.85), ([-0.9, 1.0], 0, 0.65), ([5.0, 5.0], 1, 0.65)])
    assert [(r["stage"], r["height"]) for r in rows] == [(1, 0.85), (0, 0.65), (1, 0.65)] and rows[2]["region"] == "outside"
    assert rows[1]["region"] == "reachable" and rows[1]["steps"] == 3
    # One column alone: the other comes from its option (default stage 0, the lowest height).
    staged = tmp_path / "staged.csv"
    staged.write_text("stage,x,xdot\n1,1.6,0.9\n", encoding="utf-8")
    high = invoke("query", course_high_h5, "--points", staged, "--height", "0.85")
    assert high.exit_code == 0, high.stderr
    assert [json.loads(line) for line in high.stdout.splitlines()] == expected([([1.6, 0.9], 1, 0.85)])
    heights = "x,height,xdot\n1.6,0.85,0.9\n"
    piped = invoke("query", course_high_h5, "--points", "-", "--stage", "1", stdin=heights)
    assert piped.exit_code == 0, piped.stderr
    assert [json.loads(line) for line in piped.stdout.splitlines()] == expected([([1.6, 0.9], 1, 0.85)])
    for text, message in [
        ("x,xdot,stage,height\n1.6,0.9,1,0.65\n1.6,0.9,1,0.7\n", "line 3: column height: apex height 0.7 is not one of the result's apex heights (0.65, 0.85 m)"),
        ("x,xdot,stage,height\n1.6,0.9,2,0.65\n", "line 2: column stage: stage 2 is out of range (stages 0 to 1)"),
        ("x,xdot,stage,height\n1.6,0.9,1\n", "line 2: expected 4 values, got 3"),
        ("x,xdot,speed\n1.6,0.9,1\n", "line 1: header must name the columns x,xdot and optionally stage and height (in any order)"),
    ]:
        bad = tmp_path / "bad.csv"
        bad.write_text(text, encoding="utf-8")
        answer = invoke("query", course_high_h5, "--points", bad)
        assert answer.exit_code == 1 and answer.stdout == ""
        (line,) = answer.stderr.splitlines()
        assert line.startswith(f"navreach: error: {bad}: {message}"), line
    for option, column in ((["--stage", "0"], "stage"), (["--height", "0.65"], "height")):
        both = invoke("query", course_high_h5, "--points", points, *option)
        assert both.exit_code == 1
        assert both.stderr.splitlines() == [f"navreach: error: {points}: line 1: the file has a {column} column: give --{column} or the column, not both"]
