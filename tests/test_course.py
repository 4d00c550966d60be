"""Tests of navreach.course: the R^(s)_k recursion of an obstacle course, its stopping
rule and its deadlock sets.

A course of one obstacle is checked against the paper's recursion (navreach.reach), set
for set; every stride the sets promise is checked on sample states with the apex map of
Equation 2 written down here, not taken from the engine; and the bundled course is
computed in both arithmetic modes.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
import yaml

from conftest import cached_course
from navreach import parse_scenario
from navreach.course import CourseSets, course_sets
from navreach.errors import OptionError, UnsupportedError
from navreach.geometry import EXACT, FLOAT, Union, intersect_unions
from navreach.problem import build_course_problem, build_problem
from navreach.reach import reach_sets
from navreach.result import CourseResult
from navreach.tolerances import AGREEMENT_TOL, INTERIOR_TOL

from texts import SCENARIOS, TINY_YAML, bundled

MODES = {"float": FLOAT, "exact": EXACT}

#: States closer than this to a boundary (in state units) are not classified by the tests
#: (as in test_reach: more than the sliver rule's thickness).
NEAR = max(1e-7, 2 * INTERIOR_TOL)

#: The bundled course: the gap, then the hurdle 0.7 m further on.
COURSE_YAML = bundled("course-gap-hurdle")

#: The paper's hurdle with room for its fixed point (R_18 = R_17).
HURDLE_YAML = bundled("hurdle")

#: The gap of Figure 6(b) crossed backwards, mirrored in x.
MIRROR_YAML = TINY_YAML.replace("direction: 1", "direction: -1").replace(
    "[[[1.0, 0.32], [1.3, 0.32]]]", "[[[-1.3, 0.32], [-1.0, 0.32]]]"
).replace("x: [-1.0, 2.0]", "x: [-2.0, 1.0]")


def as_course(text: str) -> str:
    """A one-obstacle hopper scenario written as a course of that one obstacle."""
    doc = yaml.safe_load(text)
    task = doc["task"]
    task["obstacles"] = [{"direction": task.pop("direction"), "segments": task.pop("obstacle")}]
    return yaml.safe_dump(doc, sort_keys=False)


def course_result(text: str, mode: str, max_steps: int | None = None) -> CourseResult:
    """The course's result, computed once for the whole session (conftest's cache)."""
    result = cached_course(text, mode, max_steps)
    assert isinstance(result, CourseResult)
    return result


# -- a course of one obstacle is the paper's problem ----------------------------------------


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("text", [TINY_YAML, HURDLE_YAML, MIRROR_YAML], ids=["tiny", "hurdle", "mirror"])
def test_a_course_of_one_obstacle_is_the_paper_recursion_piece_for_piece(text, mode) -> None:
    single = parse_scenario(text)
    problem = build_problem(single, MODES[mode])
    sets = reach_sets(problem, single.max_steps)
    course = course_result(as_course(text), mode)
    (stage,) = course.stages
    assert stage.goal == problem.goal and stage.avoid == problem.obstacle and stage.leap == problem.goal
    assert stage.back.is_empty()
    assert course.sets.K == sets.K
    assert (course.sets.fixed_point, course.sets.repeats) == (sets.fixed_point, sets.repeats)
    # The same pieces, row for row, so also the same sets and areas.
    assert stage.R == sets.R
    assert stage.P == sets.P
    assert stage.alone.R == sets.R and stage.deadlock.is_empty()


def test_the_hurdle_course_reaches_the_fixed_point_of_the_hurdle() -> None:
    course = course_result(as_course(HURDLE_YAML), "float")
    assert course.sets.fixed_point and (course.sets.K, course.sets.repeats) == (18, 17)


def test_each_problem_builder_refuses_the_other_kind_of_scenario() -> None:
    with pytest.raises(OptionError, match="build_course_problem"):
        build_problem(parse_scenario(COURSE_YAML), FLOAT)
    with pytest.raises(OptionError, match="not an obstacle course"):
        build_course_problem(parse_scenario(TINY_YAML), FLOAT)


# -- the recursion, stride by stride ---------------------------------------------------------


@functools.cache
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


def reachable(text: str, X: np.ndarray, target: Union, slack: float = 0.0) -> np.ndarray:
    """Whether some u in U takes each state (row of *X*) into *target*: per piece, the
    controls with ``a . (A q + B u) <= b`` for every row form an interval, computed here
    from the piece's rows; it counts when ``lo <= hi + slack``."""
    A, B, u_lo, u_hi = apex_map(text)
    found = np.zeros(len(X), dtype=bool)
    for piece in target.pieces:
        rows, b = piece.A.astype(float), piece.b.astype(float)
        slope, room = rows @ B, b[:, None] - rows @ (A @ X.T)
        lo, hi = np.full(len(X), float(u_lo)), np.full(len(X), float(u_hi))
        for a, r in zip(slope, room):
            if a > 0:
                hi = np.minimum(hi, r / a)
            elif a < 0:
                lo = np.maximum(lo, r / a)
            else:
                hi = np.where(r < 0, -np.inf, hi)
        found |= lo <= hi + slack
    return found


def inside_samples(union: Union, n: int, rng: np.random.Generator) -> np.ndarray:
    """Random convex combinations of each piece's vertices."""
    parts = []
    for piece in union.pieces:
        V = piece.vertices.astype(float)
        w = rng.dirichlet(np.ones(len(V)), size=n)
        parts.append(w @ V)
    return np.vstack(parts) if parts else np.zeros((0, union.dim))


def distance_to_boundaries(unions: list[Union], X: np.ndarray) -> np.ndarray:
    """A lower bound on each state's distance to the boundary of every piece of *unions*."""
    d = np.full(len(X), np.inf)
    for u in unions:
        for p in u.pieces:
            A, b = p.A.astype(float), p.b.astype(float)
            norms = np.linalg.norm(A, axis=1)
            d = np.minimum(d, np.min(np.abs(b[:, None] - A @ X.T) / norms[:, None], axis=0))
    return d


@pytest.mark.parametrize("mode", MODES)
def test_every_state_of_p_k_has_a_stride_into_its_target_and_none_shorter(mode) -> None:
    """From q in P^(s)_k some u lands in R^(s)_{k-1} (a leap state: in R^(s+1)_{k-1}), and
    no u lands in an R_{j-1} with j < k: Theorem 1's relation per stage, on sample states."""
    course = course_result(COURSE_YAML, mode)
    stages = course.stages
    rng = np.random.default_rng(5)
    checked = {"leap": 0, "stride": 0}
    for stage in stages:
        s = stage.index
        for k in range(1, course.sets.K + 1):
            leaps = Union(intersect_unions(stage.P[k].pieces, stage.leap.pieces), stage.leap.arith, 2)
            X = np.vstack([inside_samples(stage.P[k], 6, rng), inside_samples(leaps, 6, rng)])
            X = X[distance_to_boundaries([stage.P[k], stage.goal, stage.leap, stage.avoid], X) > NEAR]
            leap = stage.leap.contains_points(X)
            # A stride within the stage starts outside A_s and G_{s+1}; in the last stage a
            # leap state is in P_0.
            assert not (stage.avoid.contains_points(X[~leap]).any() or stage.goal.contains_points(X[~leap]).any())
            assert s < len(stages) - 1 or not leap.any()
            for is_leap, Q in ((True, X[leap]), (False, X[~leap])):
                if not len(Q):
                    continue
                target = course.target(s, k, is_leap)
                assert target is (stages[s + 1].R[k - 1] if is_leap else stage.R[k - 1])
                assert reachable(COURSE_YAML, Q, target, slack=1e-12).all(), (s, k, is_leap)
                for j in range(1, k):
                    assert not reachable(COURSE_YAML, Q, course.target(s, j, is_leap)).any(), (s, k, j, is_leap)
                checked["leap" if is_leap else "stride"] += len(Q)
    assert checked["leap"] > 20 and checked["stride"] > 200, checked


def test_a_state_of_the_last_stage_goal_needs_no_control() -> None:
    course = course_result(COURSE_YAML, "float")
    with pytest.raises(ValueError):
        course.target(1, 0, False)
    # Leaping out of the last stage ends the course: its targets stay in the stage.
    assert course.target(1, 3, True) is course.stages[1].R[2]


# -- the stopping rule -------------------------------------------------------------------------


@pytest.mark.parametrize("mode", MODES)
def test_the_course_stops_when_every_stage_repeats_together(mode) -> None:
    course = course_result(COURSE_YAML, mode)
    sets = course.sets
    K, j = sets.K, sets.repeats
    assert sets.fixed_point and j is not None and 1 <= j < K < course.max_steps
    assert all(stage.R[K].same_set(stage.R[j]) for stage in course.stages)
    # It is the first step at which the stages repeat together.
    for k in range(2, K):
        for i in range(1, k):
            assert not all(stage.R[k].same_set(stage.R[i]) for stage in course.stages), (k, i)


def test_the_course_stops_at_max_steps_and_reports_each_step() -> None:
    problem = build_course_problem(parse_scenario(COURSE_YAML), FLOAT)
    reports = []
    sets = course_sets(problem, 5, progress=reports.append)
    assert isinstance(sets, CourseSets)
    assert (sets.K, sets.fixed_point, sets.repeats) == (5, False, None)
    assert [r.k for r in reports] == [1, 2, 3, 4, 5]
    assert all(len(r.R) == len(r.P) == 2 for r in reports)
    assert len(sets.step_seconds) == 6 and sets.step_seconds[0] == 0.0


def test_the_course_stops_when_every_stage_is_empty() -> None:
    """A domain that ends just past the gap's leap window: no state is ever 2 strides away."""
    text = as_course(TINY_YAML.replace("max_steps: 3", "max_steps: 10").replace("x: [-1.0, 2.0]", "x: [0.9, 1.5]"))
    course = course_result(text, "float")
    single = reach_sets(build_problem(parse_scenario(TINY_YAML.replace("max_steps: 3", "max_steps: 10").replace("x: [-1.0, 2.0]", "x: [0.9, 1.5]")), FLOAT), 10)
    assert single.fixed_point and single.R[-1].is_empty()
    assert course.sets.fixed_point and course.sets.repeats is None and course.stages[0].R[-1].is_empty()
    assert course.stages[0].R == single.R


# -- stage sets and deadlock -------------------------------------------------------------------


@pytest.mark.parametrize("mode", MODES)
def test_stage_sets_are_built_from_the_lba_sets(mode) -> None:
    course = course_result(COURSE_YAML, mode)
    first, second = course.stages
    assert (first.name, second.name) == ("gap", "hurdle")
    assert first.back.is_empty() and first.avoid.same_set(first.obstacle)
    # Stage 1 avoids the hurdle's O and what lies back over the gap: A_1 = O_2 u B_1.
    assert second.obstacle.issubset(second.avoid) and second.back.issubset(second.avoid)
    union_area = second.obstacle.volume() + second.back.difference(second.obstacle).volume()
    assert second.avoid.volume() == pytest.approx(union_area, abs=1e-9)
    # B_1 holds the states behind the gap, and leaps back over it.
    X = np.array([[0.0, 0.0], [0.5, 0.3], [1.15, -0.8]])
    assert second.back.contains_points(X).all()
    assert not second.back.contains_points(np.array([[1.6, 0.3]]))[0]
    for stage in course.stages:
        assert stage.leap.issubset(stage.goal)
        assert not intersect_unions(stage.leap.pieces, stage.avoid.pieces)
        # Every R_k with k >= 1 lies in D \ A_s.
        for Rk in stage.R[1:]:
            assert not intersect_unions(Rk.pieces, stage.avoid.pieces)


def test_the_last_goal_leaves_out_leaps_whose_orbit_meets_the_obstacle_just_crossed() -> None:
    """With the hurdle 0.2 m after the gap, some leaps over the hurdle have an orbit that
    was below the gap's far rim before the apex (in B_1): they fail by the LBA, so the
    last stage's goal R^(1)_0 is L_1 = G_2 \\ A_1, not all of G_2."""
    text = COURSE_YAML.replace("[[[2.0, 0.57], [2.1, 0.57]]]", "[[[1.5, 0.57], [1.6, 0.57]]]")
    course = course_result(text, "float", 4)
    last = course.stages[1]
    assert last.goal.volume() > last.leap.volume() + 0.01
    assert not intersect_unions(last.leap.pieces, last.back.pieces)
    assert last.R[0] is last.leap
    q = np.array([[1.5, 1.0]])  # over the hurdle, but one fall time earlier behind x = 1.3
    assert last.goal.contains_points(q)[0] and last.back.contains_points(q)[0]
    assert not last.R[0].contains_points(q)[0]


@pytest.mark.parametrize("mode", MODES)
def test_deadlock_is_won_alone_but_not_in_the_course(mode) -> None:
    course = course_result(COURSE_YAML, mode)
    for stage in course.stages:
        DL = stage.deadlock
        assert not intersect_unions(DL.pieces, stage.won.pieces)  # disjoint from W_s
        assert DL.issubset(stage.sets.alone_won)  # inside W1_s
        # Finishing the course crosses obstacle s+1 on the way, in fewer strides: W_s lies
        # in W1_s, which is W_s and DL_s.
        assert stage.won.issubset(stage.sets.alone_won)
        assert stage.sets.alone_won.volume() == pytest.approx(stage.won.volume() + DL.volume(), abs=1e-9)
    first, last = course.stages
    # The bundled course's point: clearing the gap too fast makes the hurdle unavoidable.
    assert first.deadlock.volume() > 0.1
    assert last.deadlock.is_empty()
    V = np.vstack([p.vertices.astype(float) for p in first.deadlock.pieces])
    assert V[:, 1].min() > 0.5  # every deadlocked state moves forwards, fast
    leaps = Union(intersect_unions(first.leap.pieces, first.deadlock.pieces), first.leap.arith, 2)
    assert leaps.volume() > 0.05
    # A leap over the gap at 0.9 m/s: the gap alone is crossed, the course cannot be.
    q = np.array([[1.15, 0.9], [0.45, 0.9]])
    assert first.deadlock.contains_points(q).all()
    assert not first.won.contains_points(q).any()


def test_deadlock_areas_of_the_bundled_course() -> None:
    course = course_result(COURSE_YAML, "float")
    assert [round(stage.deadlock.volume(), 6) for stage in course.stages] == [0.205658, 0.0]
    start = np.array([[-0.5, 0.3]])
    first = course.stages[0]
    assert [k for k, R in enumerate(first.R) if R.contains_points(start)[0]][0] == 7
    assert [k for k, R in enumerate(first.alone.R) if R.contains_points(start)[0]][0] == 5


def test_float_and_exact_agree_on_the_bundled_course() -> None:
    f, e = course_result(COURSE_YAML, "float"), course_result(COURSE_YAML, "exact")
    assert (f.sets.K, f.sets.fixed_point, f.sets.repeats) == (e.sets.K, e.sets.fixed_point, e.sets.repeats)
    for sf, se in zip(f.stages, e.stages):
        for uf, ue in zip(sf.R + sf.P, se.R + se.P):
            assert uf.volume() == pytest.approx(ue.volume(), abs=1e-9)
        for name in ("goal", "obstacle", "back", "avoid", "leap", "won", "deadlock"):
            assert getattr(sf, name).volume() == pytest.approx(getattr(se, name).volume(), abs=1e-9), name
        assert sf.sets.alone_won.volume() == pytest.approx(se.sets.alone_won.volume(), abs=1e-9)
    # And state by state, away from the boundaries.
    rng = np.random.default_rng(2)
    X = np.column_stack([rng.uniform(-1.0, 4.0, 4000), rng.uniform(-1.5, 1.5, 4000)])
    for sf, se in zip(f.stages, e.stages):
        unions = sf.R + se.R + [sf.deadlock, se.deadlock]
        far = X[distance_to_boundaries(unions, X) > AGREEMENT_TOL]
        assert len(far) > 3000
        for name in ("won", "deadlock"):
            assert (getattr(sf, name).contains_points(far) == getattr(se, name).contains_points(far)).all()


# -- what is not yet supported ------------------------------------------------------------------


def test_one_obstacle_accessors_refuse_a_course() -> None:
    # A course has one direction and one obstacle per stage: the hopper's single ones are refused.
    course = course_result(COURSE_YAML, "float")
    with pytest.raises(UnsupportedError, match="not yet supported for courses"):
        course.scenario.hopper.direction  # noqa: B018
    with pytest.raises(UnsupportedError, match="not yet supported for courses"):
        course.scenario.hopper.obstacle  # noqa: B018


def test_the_bundled_course_is_bundled() -> None:
    assert (SCENARIOS / "course-gap-hurdle.yaml").is_file()
    assert parse_scenario(COURSE_YAML).course is not None


def test_a_course_counts_its_float_operations_redone_exactly(monkeypatch) -> None:
    """Float cdd made to give up on every halfspace enumeration: each one is redone with
    rationals, and the course result counts them as the one-obstacle result does."""
    from navreach import compute_reach
    from navreach.geometry import enumeration, exact_retries

    text = as_course(TINY_YAML)
    plain = course_result(text, "float")
    single_plain = compute_reach(parse_scenario(TINY_YAML), "float")
    assert plain.exact_retries == 0 and single_plain.exact_retries == 0
    v_to_h = enumeration._v_to_h

    def giving_up(arith, V):
        if not arith.exact:
            raise RuntimeError("Numerical inconsistency is found.  Use the GMP exact arithmetic.")
        return v_to_h(arith, V)

    monkeypatch.setattr(enumeration, "_v_to_h", giving_up)
    reports: list = []
    before = exact_retries()
    course = compute_reach(parse_scenario(text), "float", progress=reports.append)
    single = compute_reach(parse_scenario(TINY_YAML), "float")
    assert course.exact_retries == exact_retries() - before - single.exact_retries
    assert 0 < sum(r.exact_retries for r in reports) <= course.exact_retries
    assert all(r.exact_retries > 0 for r in reports)
    assert single.exact_retries > 0
    for a, b in zip(course.stages[0].R, plain.stages[0].R):
        assert a.volume() == pytest.approx(b.volume(), abs=AGREEMENT_TOL)


def test_the_obstacles_alone_share_the_course_preimages_and_keep_their_sets() -> None:
    """course-three's one-obstacle recursions ask the course's cache of pre-images (some of
    their R_k are R^(s)_j of the course); alone, without it, they give the same sets."""
    from conftest import cached_bundled

    course = cached_bundled("course-three", "float")
    assert isinstance(course, CourseResult)
    for s, stage in enumerate(course.stages):
        alone = reach_sets(course.problem.stage_problem(s), course.max_steps)
        assert (alone.K, alone.fixed_point, alone.repeats) == (stage.alone.K, stage.alone.fixed_point, stage.alone.repeats)
        for a, b in zip(alone.R + alone.P, stage.alone.R + stage.alone.P):
            assert a.same_set(b)
    # A stage whose R^(s)_{k-1} (and R^(s+1)_{k-1}) repeat an earlier step is not computed
    # again: it is the earlier R^(s)_k, with nothing new in P^(s)_k.
    last = course.stages[-1]
    j = next(k for k in range(1, len(last.R)) if last.R[k].same_set(last.R[k - 1]))
    assert all(last.R[k] is last.R[j] and last.P[k].is_empty() for k in range(j + 1, course.sets.K + 1))
