"""Tests of navreach.heights: the R^h_k recursion of apex-height modes.

One height is checked against the paper's recursion (navreach.reach), piece for piece, in
both arithmetic modes; every stride the sets promise is checked on sample states with the
map between apex heights written down here from its formula, not taken from the engine;
and a forward search over a grid of controls and heights, which never uses the recursion,
is compared with the step counts.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pytest
import yaml

from navreach import compute_reach, parse_scenario
from navreach.errors import OptionError, ScenarioError
from navreach.geometry import EXACT, FLOAT, Union, disjoint_union, intersect_unions, preimage
from navreach.heights import HeightSets, height_sets
from navreach.hopper import at_height, goal_halfspaces, obstacle_halfspaces
from navreach.precheck import check_scenario_sets
from navreach.problem import build_height_problem, build_problem, missing_leaps
from navreach.reach import free_space, reach_sets
from navreach.result import HeightResult
from navreach.summary import result_summary
from navreach.tolerances import AGREEMENT_TOL, INTERIOR_TOL

from texts import TINY_YAML, bundled

MODES = {"float": FLOAT, "exact": EXACT}

#: States closer than this to a boundary are not classified by the tests (as in test_reach).
NEAR = max(1e-7, 2 * INTERIOR_TOL)

#: The paper's hurdle with its fixed point (R_18 = R_17).
HURDLE_YAML = bundled("hurdle")

#: The tiny gap with a second, higher apex height, and any change allowed.
TWO_YAML = TINY_YAML.replace("apex_height: 0.65", "apex_heights: [0.65, 0.85]")

#: A low hurdle segment (0.62 m) that the 0.65 m apex clears only at 0.64 m/s and more,
#: with three apex heights 0.1 m apart and at most 0.1 m of change per stride.
THREE_YAML = """\
name: three
hopper: {apex_heights: [0.65, 0.75, 0.85], max_height_change: 0.1, touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]}
task:
  direction: 1
  obstacle: [[[1.0, 0.62], [1.1, 0.62]]]
  domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}
  max_steps: 4
"""


def with_heights(text: str, heights: list[float]) -> str:
    """A one-height hopper scenario with ``apex_heights`` instead of its ``apex_height``."""
    doc = yaml.safe_load(text)
    del doc["hopper"]["apex_height"]
    doc["hopper"]["apex_heights"] = heights
    return yaml.safe_dump(doc, sort_keys=False)


@functools.cache
def height_result(text: str, mode: str, max_steps: int | None = None) -> HeightResult:
    result = compute_reach(parse_scenario(text), mode, max_steps=max_steps)
    assert isinstance(result, HeightResult)
    return result


# -- one height is the paper's problem ---------------------------------------------------------


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("text", [TINY_YAML, HURDLE_YAML], ids=["tiny", "hurdle"])
def test_one_height_is_the_paper_recursion_piece_for_piece(text, mode) -> None:
    single = parse_scenario(text)
    problem = build_problem(single, MODES[mode])
    sets = reach_sets(problem, single.max_steps)
    result = height_result(with_heights(text, [single.hopper.apex_height]), mode)
    (only,) = result.modes
    assert only.goal == problem.goal and only.obstacle == problem.obstacle and only.transitions == (0,)
    assert only.problem.system(0) == problem.system
    assert result.sets.K == sets.K
    assert (result.sets.fixed_point, result.sets.repeats) == (sets.fixed_point, sets.repeats)
    assert only.R == sets.R
    assert only.P == sets.P


@pytest.mark.parametrize("mode", MODES)
def test_heights_that_cannot_change_are_separate_paper_problems(mode) -> None:
    """With a bound below every difference of heights, each mode keeps its height: its sets
    are those of the one-height scenario at that height."""
    text = THREE_YAML.replace("max_height_change: 0.1", "max_height_change: 0.05").replace("max_steps: 4", "max_steps: 3")
    result = height_result(text, mode)
    for mode_result in result.modes:
        one = parse_scenario(text.replace("apex_heights: [0.65, 0.75, 0.85], max_height_change: 0.05", f"apex_height: {mode_result.height}"))
        sets = reach_sets(build_problem(one, MODES[mode]), 3)
        assert mode_result.transitions == (mode_result.index,)
        assert [R.same_set(S) for R, S in zip(mode_result.R, sets.R)] == [True] * 4


#: Three heights of which the lower two may go to each other only: they share a pooled
#: pre-image, the highest has its own.
PAIRED_YAML = THREE_YAML.replace("[0.65, 0.75, 0.85], max_height_change: 0.1", "[0.65, 0.7, 0.85], max_height_change: 0.05")


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("text", [TWO_YAML, PAIRED_YAML], ids=["two", "paired"])
def test_the_shared_pre_image_of_the_modes_is_each_modes_own(text, mode) -> None:
    """The modes that may go to the same heights share one pooled pre-image, sheared into
    each mode's frame; every R^h_k is the set of the definition, with each pair's own map
    and D: ``U_{h'} Pre_{h,h'}(R^{h'}_{k-1}, U) n D \\ (O_h u G_h)``."""
    arith = MODES[mode]
    problem = build_height_problem(parse_scenario(text), arith)
    sets = height_sets(problem, 3)
    for k in range(1, sets.K + 1):
        for h, mode_problem in enumerate(problem.modes):
            pres = [
                pre
                for h_next in mode_problem.transitions
                for target in sets.modes[h_next].R[k - 1].pieces
                if (pre := preimage(target, mode_problem.system(h_next), problem.controls, problem.domain)) is not None
            ]
            own = Union(intersect_unions(disjoint_union(pres), free_space(problem.domain, mode_problem.obstacle, mode_problem.goal)), arith, 2)
            assert sets.modes[h].R[k].same_set(own), (k, h)
            assert sets.modes[h].R[k].volume() == pytest.approx(own.volume(), abs=1e-12)


def test_each_problem_builder_refuses_the_other_kind_of_scenario() -> None:
    with pytest.raises(OptionError, match="build_height_problem"):
        build_problem(parse_scenario(TWO_YAML), FLOAT)
    with pytest.raises(OptionError, match="no apex-height modes"):
        build_height_problem(parse_scenario(TINY_YAML), FLOAT)


# -- the recursion, stride by stride ---------------------------------------------------------


@dataclass(frozen=True)
class Modes:
    """The problem of a height scenario written out from its formulas, independent of the
    engine's sets: the maps ``q+ = A q + B u`` per pair of heights, U, D, and the rows of
    G_h and O_h (Section 4 at each height, unit rows)."""

    heights: tuple[float, ...]
    allowed: tuple[tuple[int, ...], ...]
    maps: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]]
    u_lo: float
    u_hi: float
    domain: tuple[tuple[float, float], tuple[float, float]]
    goal: tuple[tuple[np.ndarray, np.ndarray], ...]
    obstacle: tuple[tuple[tuple[np.ndarray, np.ndarray], ...], ...]

    def step(self, h: int, h_next: int, X: np.ndarray, u: np.ndarray) -> np.ndarray:
        A, B = self.maps[h, h_next]
        return X @ A.T + np.multiply.outer(u, B)

    def in_domain(self, X: np.ndarray, delta: float) -> np.ndarray:
        (xlo, xhi), (vlo, vhi) = self.domain
        x, v = X[..., 0], X[..., 1]
        return (x > xlo + delta) & (x < xhi - delta) & (v > vlo + delta) & (v < vhi - delta)

    def in_goal(self, h: int, X: np.ndarray, delta: float) -> np.ndarray:
        A, b = self.goal[h]
        return np.all(X @ A.T - b < -delta, axis=-1)

    def near_goal(self, h: int, X: np.ndarray, delta: float) -> np.ndarray:
        A, b = self.goal[h]
        return np.all(X @ A.T - b < delta, axis=-1)

    def near_obstacle(self, h: int, X: np.ndarray, delta: float) -> np.ndarray:
        hit = np.zeros(X.shape[:-1], dtype=bool)
        for A, b in self.obstacle[h]:
            hit |= np.all(X @ A.T - b < delta, axis=-1)
        return hit


def unit(A, b) -> tuple[np.ndarray, np.ndarray]:
    A, b = np.asarray(A, dtype=float), np.asarray(b, dtype=float)
    norms = np.linalg.norm(A, axis=1)
    return A / norms[:, None], b / norms


@functools.cache
def modes_of(text: str) -> Modes:
    scenario = parse_scenario(text)
    m = scenario.hopper
    g, y_td, uT = m.gravity, m.touchdown_height, m.stance_time
    heights = m.heights
    bound = m.max_height_change
    allowed = tuple(tuple(j for j, other in enumerate(heights) if bound is None or abs(other - y) <= bound + 1e-12) for y in heights)
    maps = {}
    for h, y in enumerate(heights):
        for j, y_next in enumerate(heights):
            tau_d, tau_u = math.sqrt(2 * (y - y_td) / g), math.sqrt(2 * (y_next - y_td) / g)
            A = np.array([[1.0, tau_d + uT + tau_u], [0.0, 1.0]])
            B = np.array([uT * uT / 2 + uT * tau_u, uT])
            maps[h, j] = (A, B)
    goal = tuple(unit(*goal_halfspaces(at_height(m, y))) for y in heights)
    obstacle = tuple(tuple(unit(A, b) for A, b in obstacle_halfspaces(at_height(m, y))) for y in heights)
    return Modes(heights, allowed, maps, m.accel_limits[0], m.accel_limits[1], m.domain, goal, obstacle)


def control_interval(modes: Modes, h: int, h_next: int, X: np.ndarray, target: Union, slack: float = 0.0) -> np.ndarray:
    """Whether some u in U takes each state (row of *X*) from height h into *target* at
    height h': per piece, the controls form an interval computed from the piece's rows."""
    A, B = modes.maps[h, h_next]
    found = np.zeros(len(X), dtype=bool)
    for piece in target.pieces:
        rows, b = piece.A.astype(float), piece.b.astype(float)
        slope, room = rows @ B, b[:, None] - rows @ (A @ X.T)
        lo, hi = np.full(len(X), float(modes.u_lo)), np.full(len(X), float(modes.u_hi))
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
    parts = [rng.dirichlet(np.ones(len(p.vertices)), size=n) @ p.vertices.astype(float) for p in union.pieces]
    return np.vstack(parts) if parts else np.zeros((0, 2))


def distance_to_boundaries(unions: list[Union], X: np.ndarray) -> np.ndarray:
    """A lower bound on each state's distance to the boundary of every piece of *unions*."""
    d = np.full(len(X), np.inf)
    for u in unions:
        for p in u.pieces:
            A, b = unit(p.A.astype(float), p.b.astype(float))
            d = np.minimum(d, np.min(np.abs(b[:, None] - A @ X.T), axis=0))
    return d


def min_steps(R: list[Union], X: np.ndarray) -> np.ndarray:
    """The first k with the state in R_k (-1 when in none)."""
    out = np.full(len(X), -1)
    for k in range(len(R) - 1, -1, -1):
        out[R[k].contains_points(X)] = k
    return out


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("text", [TWO_YAML, THREE_YAML], ids=["two", "three"])
def test_every_state_of_p_k_has_a_stride_into_its_target_and_none_shorter(text, mode) -> None:
    """From q in P^h_k some allowed (h', u) lands in R^{h'}_{k-1}, and no (h', u), allowed
    or not, lands in an R^{h'}_{j-1} with j < k while it is allowed: Theorem 1 per mode."""
    result = height_result(text, mode)
    modes = modes_of(text)
    assert tuple(m.transitions for m in result.modes) == modes.allowed
    rng = np.random.default_rng(7)
    checked = 0
    for mode_result in result.modes:
        h = mode_result.index
        every = [m.R[k] for m in result.modes for k in range(len(m.R))]
        for k in range(1, result.sets.K + 1):
            X = inside_samples(mode_result.P[k], 8, rng)
            X = X[distance_to_boundaries([mode_result.P[k], mode_result.goal, mode_result.obstacle], X) > NEAR]
            if not len(X):
                continue
            assert not (mode_result.goal.contains_points(X).any() or mode_result.obstacle.contains_points(X).any())
            some = np.zeros(len(X), dtype=bool)
            for h_next in modes.allowed[h]:
                target = result.target(h, k, h_next)
                assert target is result.modes[h_next].R[k - 1]
                some |= control_interval(modes, h, h_next, X, target, slack=1e-12)
                for j in range(1, k):
                    assert not control_interval(modes, h, h_next, X, result.target(h, j, h_next)).any(), (h, k, j, h_next)
            assert some.all(), (h, k)
            checked += len(X)
        # R^h_k for k >= 1 lies in D \ (O_h u G_h)
        assert all(not R.intersect(mode_result.goal).volume() > 1e-12 for R in mode_result.R[1:])
        assert every
    assert checked > 100


def test_a_height_that_is_not_allowed_has_no_target() -> None:
    result = height_result(THREE_YAML, "float")
    with pytest.raises(ValueError, match="cannot follow"):
        result.target(0, 2, 2)
    with pytest.raises(ValueError, match="needs no control"):
        result.target(0, 0, 0)


def test_a_second_height_only_adds_states() -> None:
    """Every plan at the one lowest height is a plan of the two-height hopper: mode 0's sets
    hold the one-height sets, and some states gain fewer strides."""
    single = reach_sets(build_problem(parse_scenario(TINY_YAML), FLOAT), 3)
    two = height_result(TWO_YAML, "float")
    low = two.modes[0]
    single_won = Union([p for Pk in single.P for p in Pk.pieces], FLOAT, 2)
    assert single_won.issubset(low.won)
    assert low.won.volume() > single_won.volume() + 0.1


# -- float and exact ---------------------------------------------------------------------------


@pytest.mark.parametrize("text", [TWO_YAML, THREE_YAML], ids=["two", "three"])
def test_float_and_exact_agree(text) -> None:
    f, e = height_result(text, "float"), height_result(text, "exact")
    assert (f.sets.K, f.sets.fixed_point, f.sets.repeats) == (e.sets.K, e.sets.fixed_point, e.sets.repeats)
    rng = np.random.default_rng(3)
    X = np.column_stack([rng.uniform(-1, 2, 3000), rng.uniform(-1.5, 1.5, 3000)])
    for mf, me in zip(f.modes, e.modes):
        for Rf, Re in zip(mf.R + mf.P, me.R + me.P):
            assert Rf.volume() == pytest.approx(Re.volume(), abs=1e-9)
        far = distance_to_boundaries(mf.R + me.R + [mf.goal, mf.obstacle], X) > AGREEMENT_TOL
        assert min_steps(mf.R, X[far]).tolist() == min_steps(me.R, X[far]).tolist()


# -- a forward search that never uses the recursion --------------------------------------------


def forward_search(modes: Modes, h: int, q: np.ndarray, controls: np.ndarray, K: int, delta: float = NEAR) -> int | None:
    """The fewest strides (<= K) to the goal along plans of grid controls and allowed heights.

    Breadth first over (height, state): a level maps every state of the frontier by every
    control to every allowed next height; a state inside its height's G (with a margin
    *delta*) ends the search, a state inside D and clear of that height's G and O joins the
    next frontier.  A plan found is admissible for the true sets.
    """
    frontier = {h: q[None, :]}
    for k in range(1, K + 1):
        nxt: dict[int, list[np.ndarray]] = {}
        for here, X in frontier.items():
            for there in modes.allowed[here]:
                Y = modes.step(here, there, X[:, None, :].repeat(len(controls), 1), controls[None, :].repeat(len(X), 0)).reshape(-1, 2)
                Y = Y[modes.in_domain(Y, delta)]
                if modes.in_goal(there, Y, delta).any():
                    return k
                free = ~modes.near_goal(there, Y, delta) & ~modes.near_obstacle(there, Y, delta)
                nxt.setdefault(there, []).append(Y[free])
        frontier = {there: np.unique(np.round(np.vstack(parts), 9), axis=0) for there, parts in nxt.items()}
        frontier = {there: X for there, X in frontier.items() if len(X)}
        if not frontier:
            return None
    return None


@pytest.mark.parametrize("text", [TWO_YAML, THREE_YAML], ids=["two", "three"])
def test_a_forward_search_over_controls_and_heights_agrees_with_the_step_counts(text) -> None:
    """A grid plan of k strides from (h, q) means q in R^h_k, so min steps <= k; and on
    most sampled states the grid finds a plan of exactly the sets' count."""
    result = height_result(text, "float")
    modes = modes_of(text)
    K = 3  # the search tree has (controls x heights)^K leaves
    controls = np.linspace(modes.u_lo, modes.u_hi, 9)
    rng = np.random.default_rng(11)
    found = same = 0
    for mode_result in result.modes:
        h = mode_result.index
        X = np.vstack([inside_samples(mode_result.P[k], 5, rng) for k in range(1, K + 1)])
        X = X[distance_to_boundaries(mode_result.R, X) > 1e-4]
        counts = min_steps(mode_result.R, X)
        for q, count in zip(X, counts):
            k_grid = forward_search(modes, h, q, controls, K)
            if k_grid is None:
                continue
            found += 1
            assert mode_result.R[k_grid].contains_points(q[None, :])[0], (h, q, k_grid)
            assert 1 <= count <= k_grid, (h, q, count, k_grid)
            same += count == k_grid
    assert found >= 20
    assert same >= 0.8 * found, (same, found)


# -- the stopping rule -------------------------------------------------------------------------


def test_the_modes_stop_at_max_steps_and_report_each_step() -> None:
    problem = build_height_problem(parse_scenario(TWO_YAML), FLOAT)
    reports = []
    sets = height_sets(problem, 2, progress=reports.append)
    assert isinstance(sets, HeightSets)
    assert (sets.K, sets.fixed_point, sets.repeats) == (2, False, None)
    assert [r.k for r in reports] == [1, 2]
    assert all(len(r.R) == len(r.P) == 2 for r in reports)
    assert len(sets.step_seconds) == 3 and sets.step_seconds[0] == 0.0


def test_the_modes_stop_when_every_mode_repeats_together() -> None:
    result = height_result(THREE_YAML.replace("max_steps: 4", "max_steps: 30"), "float")
    sets = result.sets
    K, j = sets.K, sets.repeats
    assert sets.fixed_point and j is not None and 1 <= j < K < 30
    assert all(m.R[K].same_set(m.R[j]) for m in result.modes)
    # The summary of compute --json and info --json says so (it once read R of the modes'
    # sets, which have none, and failed).
    summary = result_summary(result)
    assert (summary["stop"], summary["repeats"], summary["K"]) == ("repeat", j, K)
    volumes = [[R.volume() for R in m.R] for m in result.modes]
    for k in range(2, K):
        for i in range(1, k):
            if all(abs(v[k] - v[i]) < 1e-9 for v in volumes):
                assert not all(m.R[k].same_set(m.R[i]) for m in result.modes), (k, i)


# -- the bundled scenario --------------------------------------------------------------------

HURDLE_HIGH_YAML = bundled("hurdle-high")


def test_the_high_hurdle_needs_the_second_height() -> None:
    """From the documented start the one-height problem (0.65 m) is solvable in no number of
    strides, the two-height one in 4, and the plan rises for the leap."""
    scenario = parse_scenario(HURDLE_HIGH_YAML)
    assert scenario.heights == (0.65, 0.85) and scenario.hopper.start_height == 0.65
    start = np.array([scenario.start])
    one = reach_sets(build_problem(parse_scenario(with_one_height(HURDLE_HIGH_YAML)), FLOAT), scenario.max_steps)
    assert one.fixed_point and min_steps(one.R, start)[0] == -1
    two = height_result(HURDLE_HIGH_YAML, "float")
    low, high = two.modes
    assert two.sets.fixed_point and min_steps(low.R, start)[0] == 4
    # The hurdle is leapt only from the high apex: G_0 is a sliver of G_1.
    assert low.goal.volume() < 0.02 * high.goal.volume()
    one_won = Union([p for Pk in one.P for p in Pk.pieces], FLOAT, 2)
    assert one_won.volume() < 0.1 < 2.9 < low.won.volume()


def test_a_goal_set_that_misses_the_domain_at_one_height_is_a_height_without_a_leap() -> None:
    """At walking speeds the 0.65 m apex cannot pass over the high hurdle (1.28 m/s): that
    height has no leap and its states rise first.  validate once refused what compute took."""
    text = bundled("hurdle-high").replace("xdot: [-1.5, 1.5]", "xdot: [-1.2, 1.2]")
    scenario = parse_scenario(text)
    check_scenario_sets(scenario)
    problem = build_height_problem(scenario, FLOAT)
    assert problem.modes[0].goal.is_empty() and not problem.modes[1].goal.is_empty()
    assert missing_leaps(problem) == [
        "task: at apex height 0.65 m the goal set G does not meet the domain D: no leap at that height (states there must change height first)"
    ]
    sets = height_sets(problem, 2)
    assert sets.modes[0].R[0].is_empty() and sets.modes[0].R[1].volume() > 0.01
    nowhere = parse_scenario(text.replace("xdot: [-1.2, 1.2]", "xdot: [-1.0, 1.0]").replace("apex_heights: [0.65, 0.85]", "apex_heights: [0.65, 0.66]"))
    for check in (check_scenario_sets, lambda s: build_height_problem(s, FLOAT)):
        with pytest.raises(ScenarioError, match="the goal set G does not meet the domain D at any apex height"):
            check(nowhere)


def with_one_height(text: str) -> str:
    """The bundled two-height scenario with the one apex height 0.65 m (and no start height)."""
    doc = yaml.safe_load(text)
    del doc["hopper"]["apex_heights"]
    doc["hopper"]["apex_height"] = 0.65
    del doc["start"]["height"]
    return yaml.safe_dump(doc, sort_keys=False)


@pytest.mark.slow
def test_the_high_hurdle_in_exact_arithmetic_agrees_with_float() -> None:
    """Up to k = 10: float cdd once made a pre-image of R_8 seven times too large here."""
    f, e = height_result(HURDLE_HIGH_YAML, "float", 10), height_result(HURDLE_HIGH_YAML, "exact", 10)
    assert f.sets.K == e.sets.K == 10
    for mf, me in zip(f.modes, e.modes):
        assert [R.volume() for R in mf.R] == pytest.approx([R.volume() for R in me.R], abs=1e-9)
    rng = np.random.default_rng(5)
    X = np.column_stack([rng.uniform(-1, 2, 2000), rng.uniform(-1.5, 1.5, 2000)])
    for mf, me in zip(f.modes, e.modes):
        assert mf.won.volume() == pytest.approx(me.won.volume(), abs=1e-9)
        far = distance_to_boundaries(mf.R + me.R, X) > AGREEMENT_TOL
        assert far.mean() > 0.8
        assert min_steps(mf.R, X[far]).tolist() == min_steps(me.R, X[far]).tolist()
