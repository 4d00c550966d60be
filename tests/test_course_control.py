"""Tests of the course side of navreach.control and navreach.query: classification by
stage, Theorem 1's relation per stage and the robust choice.

A course of one obstacle must answer exactly as the one-obstacle result does.  On the
bundled course (the gap, then the hurdle) two oracles that never use the recursion: from
sampled states of P^(s)_k the controller finishes the course in exactly k strides, judged
with the LBA sets alone and the apex map written down here; and from sampled deadlock
states every control sequence of a grid fails within K (a forward search).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from navreach.control import (
    COURSE_REGIONS,
    REGIONS,
    choose_control,
    choose_course_control,
    classify_course_state,
    classify_course_states,
    classify_states,
    control_relation,
    course_relation,
    robust_course_control,
)
from navreach.errors import QueryError
from navreach.query import query_states

from texts import TINY_YAML, as_course, bundled

COURSE_YAML = bundled("course-gap-hurdle")

#: States this close to a set boundary are not sampled (the float tolerance band).
NEAR = 1e-6


def apex_map(text: str) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Equation 2 from the scenario's numbers: ``q+ = A q + B u`` and ``[u_min, u_max]``."""
    doc = yaml.safe_load(text)
    hop, g = doc["hopper"], doc.get("gravity", 9.81)
    s = math.sqrt(2.0 / g * (hop["apex_height"] - hop["touchdown_height"]))
    uT = hop["stance_time"]
    A = np.array([[1.0, uT + 2 * s], [0.0, 1.0]])
    B = np.array([uT * s + uT * uT / 2, uT])
    lo, hi = hop["accel_limits"]
    return A, B, lo, hi


def samples(union, count: int, rng: np.random.Generator, away: list) -> np.ndarray:
    """Random convex combinations of each piece's vertices, farther than NEAR from every
    facet of the pieces of *away* (unions)."""
    parts = []
    for piece in union.pieces:
        V = piece.vertices.astype(float)
        parts.append(rng.dirichlet(np.ones(len(V)), size=count) @ V)
    if not parts:
        return np.zeros((0, 2))
    X = np.vstack(parts)
    d = np.full(len(X), np.inf)
    for u in away:
        for p in u.pieces:
            A, b = p.A.astype(float), p.b.astype(float)
            d = np.minimum(d, np.min(np.abs(b[:, None] - A @ X.T) / np.linalg.norm(A, axis=1)[:, None], axis=0))
    return X[d > NEAR]


# -- a course of one obstacle answers as the one-obstacle result --------------------------


@pytest.mark.parametrize("mode", ["float", "exact"])
def test_a_course_of_one_obstacle_gives_the_one_obstacle_answers(mode, result_of, course_of) -> None:
    single = result_of(TINY_YAML, mode)
    course = course_of(as_course(TINY_YAML), mode)
    xs, vs = np.meshgrid(np.linspace(-1.2, 2.2, 23), np.linspace(-1.6, 1.6, 17))
    X = np.column_stack([xs.ravel(), vs.ravel()])
    plain = classify_states(single, X)
    staged = classify_course_states(course, 0, X)
    assert staged.regions.tolist() == plain.regions.tolist()
    assert staged.steps.tolist() == plain.steps.tolist()
    assert "deadlock" not in staged.regions.tolist()
    # Only the goal states leap (out of the last stage: the course is done).
    assert (staged.next_stages == np.where(plain.regions == "goal", 1, 0)).all()
    assert (staged.hits[plain.regions == "obstacle"] == 0).all() and (staged.hits[plain.regions != "obstacle"] == -1).all()
    reachable = np.flatnonzero(plain.regions == "reachable")
    assert len(reachable) > 20
    for i in reachable.tolist():
        q, k = X[i].tolist(), int(plain.steps[i])
        _, relation = control_relation(single, q, k)
        course_rel, leap = course_relation(course, 0, q, k, False)
        assert course_rel == relation and leap is False
        assert choose_course_control(course, 0, q, k, False, course_rel) == choose_control(single, q, k, relation)
    # And query's rows, but for the stage keys.
    for plain_row, course_row in zip(query_states(single, X[::7]), query_states(course, X[::7])):
        row = course_row.to_json()
        assert (row.pop("stage"), row.pop("next_stage")) == (0, int(plain_row.region == "goal"))
        assert row == plain_row.to_json()


# -- classification by stage ---------------------------------------------------------------


def test_regions_of_the_bundled_course(course_of) -> None:
    course = course_of(COURSE_YAML, "float")
    start = classify_course_state(course, 0, [-0.5, 0.3])
    assert (start.region, start.steps, start.next_stage, start.hit) == ("reachable", 7, 0, None)
    # The leap over the gap at 0.9 m/s: the gap alone is crossed, the course is not.
    assert classify_course_state(course, 0, [0.45, 0.9]).region == "deadlock"
    in_gap = classify_course_state(course, 0, [1.15, 0.5])
    assert (in_gap.region, in_gap.hit) == ("obstacle", 0)
    # Between the obstacles, backing into the gap hits obstacle 0 (B_1); the hurdle is 1.
    back = classify_course_state(course, 1, [1.1, -0.3])
    assert (back.region, back.hit) == ("obstacle", 0)
    over = classify_course_state(course, 1, [2.05, 0.5])
    assert (over.region, over.steps, over.next_stage) == ("goal", 0, 2)
    assert classify_course_state(course, 0, [5.0, 0.0]).region == "outside"
    rng = np.random.default_rng(3)
    X = rng.uniform([-1.0, -1.5], [4.0, 1.5], size=(2000, 2))
    classes = classify_course_states(course, rng.integers(0, 2, size=len(X)), X)
    assert set(classes.regions.tolist()) == set(COURSE_REGIONS) - {"outside"}
    assert set(REGIONS) | {"deadlock"} == set(COURSE_REGIONS)
    hurdle = (classes.regions == "obstacle") & (classes.hits == 1)
    assert hurdle.any() and (classes.stages[hurdle] == 1).all()


def test_a_leap_state_names_the_next_stage_and_its_target(course_of) -> None:
    course = course_of(COURSE_YAML, "float")
    first = course.stages[0]
    rng = np.random.default_rng(8)
    X = samples(first.leap, 20, rng, [first.leap, *first.R])
    classes = classify_course_states(course, 0, X)
    assert (classes.next_stages == 1).all()
    reachable = np.flatnonzero(classes.regions == "reachable")
    assert len(reachable) > 5
    A, B, _, _ = apex_map(COURSE_YAML)
    for i in reachable.tolist():
        q, k = X[i], int(classes.steps[i])
        choice = robust_course_control(course, 0, q)
        assert choice.k == k and choice.margin > 0
        nxt = A @ q + B * choice.u
        # The next apex is in stage 1, one stride nearer the end of the course.
        assert classify_course_state(course, 1, nxt).steps == k - 1


def test_stages_out_of_range_are_one_line_errors(course_of) -> None:
    course = course_of(COURSE_YAML, "float")
    with pytest.raises(QueryError, match="stage 2 is out of range.*stages 0 to 1"):
        classify_course_states(course, 2, [[0.0, 0.0]])
    with pytest.raises(QueryError, match="stage -1 is out of range"):
        query_states(course, [[0.0, 0.0]], [-1])
    with pytest.raises(QueryError, match="a stage is an integer"):
        classify_course_states(course, [0.5], [[0.0, 0.0]])
    with pytest.raises(QueryError, match="one stage per state"):
        classify_course_states(course, [0, 1], [[0.0, 0.0]])


# -- oracles that never use the recursion ---------------------------------------------------


def referee(course, text: str, s: int, q: np.ndarray, u: float) -> tuple[str, int, np.ndarray]:
    """One stride judged by the LBA sets alone (A_s, L_s) and Equation 2 written here:
    ``("fail" | "done" | "on", next stage, next state)``."""
    stage = course.stages[s]
    if not course.problem.domain.contains_points(q[None, :])[0] or stage.avoid.contains_points(q[None, :])[0]:
        return "fail", s, q
    A, B, _, _ = apex_map(text)
    nxt = A @ q + B * u
    if stage.leap.contains_points(q[None, :])[0]:
        if s == len(course.stages) - 1:
            return "done", s, q
        return "on", s + 1, nxt
    return "on", s, nxt


def test_from_p_k_the_controller_finishes_the_course_in_exactly_k_strides(course_of) -> None:
    course = course_of(COURSE_YAML, "float")
    rng = np.random.default_rng(11)
    checked = 0
    for stage in course.stages:
        s = stage.index
        for k in range(1, course.sets.K + 1, 3):
            X = samples(stage.P[k], 2, rng, [*stage.R, stage.leap, stage.avoid, stage.goal])
            for q in X[:3]:
                here, strides = s, 0
                while True:
                    state = classify_course_state(course, here, q)
                    u = 0.0
                    if state.region == "reachable":
                        relation, leap = course_relation(course, here, q, state.steps, state.leap)
                        u = choose_course_control(course, here, q, state.steps, leap, relation).u
                    verdict, here_next, nxt = referee(course, COURSE_YAML, here, q, u)
                    if verdict != "on":
                        break
                    here, q, strides = here_next, nxt, strides + 1
                    assert strides <= k
                assert (verdict, strides) == ("done", k), (s, k)
                checked += 1
    assert checked > 30


def test_from_deadlock_every_control_sequence_of_a_grid_fails_within_k(course_of) -> None:
    course = course_of(COURSE_YAML, "float")
    first = course.stages[0]
    A, B, lo, hi = apex_map(COURSE_YAML)
    grid = np.linspace(lo, hi, 9)
    rng = np.random.default_rng(2)
    starts = samples(first.deadlock, 1, rng, [first.deadlock, *first.R, first.leap, first.avoid])[:8]
    assert len(starts) >= 4
    last = len(course.stages) - 1
    for q0 in starts:
        # Every (stage, state) reached after j strides by some sequence, merged on a fine
        # lattice (the states of a grid of controls repeat: the apex map is linear).
        frontier = {(0, tuple(q0))}
        for _ in range(course.sets.K + 1):
            nxt: dict[tuple[int, tuple[float, float]], None] = {}
            for s, q in frontier:
                Q = np.array(q)
                stage = course.stages[s]
                if not course.problem.domain.contains_points(Q[None, :])[0] or stage.avoid.contains_points(Q[None, :])[0]:
                    continue
                leaps = stage.leap.contains_points(Q[None, :])[0]
                assert not (leaps and s == last), f"a sequence from the deadlock state {q0} finishes the course"
                for u in grid:
                    y = A @ Q + B * u
                    nxt[(s + int(leaps), (round(float(y[0]), 9), round(float(y[1]), 9)))] = None
            frontier = set(nxt)
            if not frontier:
                break


def test_float_and_exact_agree_on_course_states_away_from_boundaries(course_of) -> None:
    fast, exact = course_of(COURSE_YAML, "float"), course_of(COURSE_YAML, "exact")
    rng = np.random.default_rng(21)
    X = rng.uniform([-1.0, -1.5], [4.0, 1.5], size=(3000, 2))
    S = rng.integers(0, 2, size=len(X))
    # Leave out states within the agreement tolerance of any facet of any stage set.
    near = np.zeros(len(X), dtype=bool)
    for stage in fast.stages:
        for union in [stage.leap, stage.obstacle, stage.back, stage.deadlock, *stage.R]:
            for p in union.pieces:
                A, b = p.A.astype(float), p.b.astype(float)
                near |= (np.abs(b[:, None] - A @ X.T) / np.linalg.norm(A, axis=1)[:, None] < 1e-6).any(axis=0)
    X, S = X[~near], S[~near]
    a, b = classify_course_states(fast, S, X), classify_course_states(exact, S, X)
    assert a.regions.tolist() == b.regions.tolist() and a.steps.tolist() == b.steps.tolist()
    assert a.next_stages.tolist() == b.next_stages.tolist() and a.hits.tolist() == b.hits.tolist()
    # And the robust choice of the reachable ones (a sample).
    for i in np.flatnonzero(a.regions == "reachable")[:25].tolist():
        u_fast = robust_course_control(fast, int(S[i]), X[i]).u
        u_exact = robust_course_control(exact, int(S[i]), X[i]).u
        assert u_fast == pytest.approx(u_exact, abs=1e-6)


# -- batches -------------------------------------------------------------------------------


@pytest.mark.parametrize("name, mode", [("course", "float"), ("tiny-course", "exact")])
@settings(max_examples=10)
@given(data=st.data())
def test_course_batches_give_the_per_state_relation_and_choice(course_of, name: str, mode: str, data: st.DataObject) -> None:
    """course_relations and choose_course_controls on a shuffled batch of states of every
    stage give each state exactly what course_relation and choose_course_control give."""
    from navreach import control

    course = course_of(COURSE_YAML if name == "course" else as_course(TINY_YAML), mode)
    lo, hi = (np.asarray(v, dtype=np.float64) for v in course.problem.domain.box)
    n = len(course.problem.stages)
    rows = data.draw(st.lists(st.tuples(st.floats(float(lo[0]), float(hi[0])), st.floats(float(lo[1]), float(hi[1])), st.integers(0, n - 1)), min_size=1, max_size=25))
    X = np.array([r[:2] for r in rows], dtype=np.float64)
    S = np.array([r[2] for r in rows], dtype=np.int64)
    classes = classify_course_states(course, S, X)
    reach = np.flatnonzero(classes.regions == "reachable")
    assume(len(reach) > 0)
    K, leaps = classes.steps[reach], classes.next_stages[reach] > classes.stages[reach]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(control, "BATCH_CHUNK", data.draw(st.sampled_from([1, 2, 4096])))
        relations, flags = control.course_relations(course, S[reach], X[reach], K, leaps)
        choices = control.choose_course_controls(course, S[reach], X[reach], K, flags, relations)
    for j, i in enumerate(reach.tolist()):
        q, s, k = X[i].tolist(), int(S[i]), int(classes.steps[i])
        relation, leap = course_relation(course, s, q, k, bool(leaps[j]))
        assert (relations[j], bool(flags[j])) == (relation, leap)
        if not relation:
            assert choices.u[j] is None
            continue
        one = choose_course_control(course, s, q, k, leap, relation)
        assert (choices.u[j], float(choices.margin[j])) == (one.u, one.margin)
