"""Tests of navreach.hopper: Equation 2 and the LBA goal and obstacle sets of Section 4.

The apex map is checked against a direct simulation of the hybrid model (ballistic flight,
stance of fixed duration, flight back to the apex); G and O are checked point by point
against their definitions, written as tests on the ballistic orbit's parabola.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from navreach.geometry import EXACT, FLOAT, Polytope
from navreach.hopper import (
    apex_map,
    apex_map_between,
    at_height,
    fall_time,
    goal_halfspaces,
    goal_polytope,
    height_transitions,
    obstacle_halfspaces,
    obstacle_polytopes,
)
from navreach.problem import build_problem
from navreach.scenario import HopperModel, parse_scenario
from navreach.tolerances import INTERIOR_TOL

HOPPER_YAML = """\
name: {name}
gravity: {gravity}
hopper: {{apex_height: {apex}, touchdown_height: {touchdown}, stance_time: {stance}, accel_limits: [-0.5, 0.5]}}
task:
  direction: {direction}
  obstacle: {obstacle}
  domain: {{x: [{xlo}, {xhi}], xdot: [-1.5, 1.5]}}
  max_steps: 3
"""


def hopper_text(
    name: str = "h",
    direction: int = 1,
    obstacle: str = "[[[1.0, 0.32], [1.3, 0.32]]]",
    xlo: float = -1.0,
    xhi: float = 2.0,
    apex: float = 0.65,
    touchdown: float = 0.32,
    stance: float = 0.2,
    gravity: float = 9.81,
) -> str:
    return HOPPER_YAML.format(
        name=name,
        gravity=gravity,
        apex=apex,
        touchdown=touchdown,
        stance=stance,
        direction=direction,
        obstacle=obstacle,
        xlo=xlo,
        xhi=xhi,
    )


#: Segments that the scenarios below use; the "mirror" ones are x -> -x images.
GAP = "[[[1.0, 0.32], [1.3, 0.32]]]"
GAP_MIRROR = "[[[-1.3, 0.32], [-1.0, 0.32]]]"
ROOF = "[[[1.0, 0.32], [1.12, 0.5]], [[1.12, 0.5], [1.3, 0.32]]]"  # p = 2, sloped
ROOF_MIRROR = "[[[-1.3, 0.32], [-1.12, 0.5]], [[-1.12, 0.5], [-1.0, 0.32]]]"
STEP_WALL = "[[[0.6, 0.3], [0.7, 0.3]], [[1.0, 0.2], [1.0, 0.4]]]"  # p = 2, one vertical

SCENARIOS = {
    "gap": hopper_text("gap", 1, GAP),
    "gap-mirror": hopper_text("gap-mirror", -1, GAP_MIRROR, -2.0, 1.0),
    "roof": hopper_text("roof", 1, ROOF),
    "roof-mirror": hopper_text("roof-mirror", -1, ROOF_MIRROR, -2.0, 1.0),
    "step-wall": hopper_text("step-wall", 1, STEP_WALL),
    "step-wall-backwards": hopper_text("step-wall-backwards", -1, STEP_WALL),
}


def model_of(text: str) -> HopperModel:
    model = parse_scenario(text).hopper
    assert model is not None
    return model


# -- Equation 2 against the hybrid model ---------------------------------------------------


def simulate_apex_to_apex(model: HopperModel, q: tuple[float, float], u: float) -> tuple[float, float]:
    """One stride of the hybrid model, integrated numerically.

    Flight: ``x'' = 0, y'' = -g`` from the apex ``(x, y, xdot, 0)`` until ``y = y_TD``.
    Stance: ``x'' = u`` for ``u_T`` seconds; the stance controller lifts off at ``y_TD``
    with the vertical speed that reaches the apex height ``y`` again.  Flight until
    ``ydot = 0``: the next apex.
    """
    g, y, y_td, u_t = model.gravity, model.apex_height, model.touchdown_height, model.stance_time

    def flight(t, s):
        return [s[2], s[3], 0.0, -g]

    def touchdown(t, s):
        return s[1] - y_td

    touchdown.terminal, touchdown.direction = True, -1

    def apex(t, s):
        return s[3]

    apex.terminal, apex.direction = True, -1
    opts = dict(rtol=1e-12, atol=1e-13, max_step=0.05)
    down = solve_ivp(flight, (0.0, 10.0), [q[0], y, q[1], 0.0], events=touchdown, **opts)
    assert down.status == 1
    x_td, _, xdot_td, _ = down.y_events[0][0]
    stance = solve_ivp(lambda t, s: [s[1], u], (0.0, u_t), [x_td, xdot_td], **opts)
    x_lo, xdot_lo = stance.y[:, -1]
    up = solve_ivp(flight, (0.0, 10.0), [x_lo, y_td, xdot_lo, math.sqrt(2 * g * (y - y_td))], events=apex, **opts)
    assert up.status == 1
    x_apex, y_apex, xdot_apex, _ = up.y_events[0][0]
    assert y_apex == pytest.approx(y, abs=1e-9)
    return float(x_apex), float(xdot_apex)


@given(
    apex=st.floats(0.4, 1.2),
    drop=st.floats(0.05, 0.35),
    stance=st.floats(0.05, 0.4),
    gravity=st.floats(1.0, 20.0),
    x=st.floats(-2.0, 2.0),
    xdot=st.floats(-2.0, 2.0),
    u=st.floats(-3.0, 3.0),
)
def test_apex_map_is_one_stride_of_the_hybrid_model(apex, drop, stance, gravity, x, xdot, u) -> None:
    text = hopper_text(apex=round(apex, 4), touchdown=round(apex - drop, 4), stance=round(stance, 4), gravity=round(gravity, 3), obstacle="[[[1.0, 0.01], [1.3, 0.01]]]")
    model = model_of(text)
    expected = simulate_apex_to_apex(model, (x, xdot), u)
    got = apex_map(model, FLOAT).step(np.array([x, xdot]), np.array([u]))
    assert got == pytest.approx(expected, abs=1e-8)
    exact = apex_map(model, EXACT).step(EXACT.array([x, xdot]), EXACT.array([u]))
    assert [float(v) for v in exact] == pytest.approx(list(got), abs=1e-12)


def test_apex_map_hand_values_for_the_gap_hopper() -> None:
    model = model_of(SCENARIOS["gap"])
    s = math.sqrt(2 / 9.81 * (0.65 - 0.32))
    assert fall_time(model, 0.32) == pytest.approx(s, rel=1e-15)
    assert fall_time(model, 0.65) == 0.0
    f = apex_map(model, FLOAT)
    # Equation 2 with u = 0: the apex moves by xdot (u_T + 2 s), the speed is kept.
    assert f.step(np.array([0.0, 1.0]), np.array([0.0])) == pytest.approx([0.2 + 2 * s, 1.0], abs=1e-15)
    # from rest: x+ = (u_T s + u_T^2 / 2) u, xdot+ = u_T u
    assert f.step(np.array([0.0, 0.0]), np.array([0.5])) == pytest.approx([0.5 * (0.2 * s + 0.02), 0.1], abs=1e-15)
    assert f.n == 2 and f.m == 1


# -- G and O against their definitions -----------------------------------------------------


def orbit_height(model: HopperModel, x, xdot, xe):
    """``f_q(xe) = y - g/2 ((xe - x) / xdot)^2``: the orbit's height at ``xe``."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return model.apex_height - model.gravity / 2 * ((xe - x) / xdot) ** 2


def branch(model: HopperModel, x, xdot, ye, side: int):
    """``g_q^-`` (side -1, before the apex) or ``g_q^+`` (side +1): x where the orbit is at ye."""
    return x + side * xdot * np.sqrt(2 / model.gravity * (model.apex_height - ye))


def in_goal_by_definition(model: HopperModel, X: np.ndarray) -> np.ndarray:
    """sign(xdot) = sigma, and the hypograph of f_q holds every endpoint of every segment."""
    x, xdot = X[:, 0], X[:, 1]
    ok = np.sign(xdot) == model.direction
    for seg in model.obstacle:
        for xe, ye in (seg.start, seg.end):
            ok &= orbit_height(model, x, xdot, xe) >= ye
    return ok


def in_obstacle_by_definition(model: HopperModel, X: np.ndarray) -> np.ndarray:
    """Some segment has one endpoint in the hypograph of g_q^- (or g_q^+) and the other in
    its epigraph (the orbit crosses the segment), or the state has already passed an
    endpoint: for sigma = 1 the hypograph of g_q^- holds it, for sigma = -1 the epigraph."""
    x, xdot = X[:, 0], X[:, 1]
    hit = np.zeros(len(X), dtype=bool)
    for seg in model.obstacle:
        (x1, y1), (x2, y2) = seg.start, seg.end
        for side in (-1, 1):
            g1, g2 = branch(model, x, xdot, y1, side), branch(model, x, xdot, y2, side)
            hypo1, epi1 = x1 <= g1, x1 >= g1
            hypo2, epi2 = x2 <= g2, x2 >= g2
            hit |= (hypo1 & epi2) | (epi1 & hypo2)
        for xe, ye in (seg.start, seg.end):
            before = branch(model, x, xdot, ye, -1)
            hit |= (xe <= before) if model.direction == 1 else (xe >= before)
    return hit


def robust(classify, model: HopperModel, X: np.ndarray, delta: float = 1e-7) -> np.ndarray:
    """States whose classification is the same at every point of a delta-stencil around them."""
    base = classify(model, X)
    keep = np.ones(len(X), dtype=bool)
    for dx in (-delta, 0.0, delta):
        for dv in (-delta, 0.0, delta):
            keep &= classify(model, X + np.array([dx, dv])) == base
    return keep


def in_rows(A, b, X: np.ndarray) -> np.ndarray:
    return np.all(np.asarray(A, dtype=float) @ X.T <= np.asarray(b, dtype=float)[:, None], axis=0)


def in_obstacle_by_halfspaces(model: HopperModel, X: np.ndarray) -> np.ndarray:
    out = np.zeros(len(X), dtype=bool)
    for A, b in obstacle_halfspaces(model):
        out |= in_rows(A, b, X)
    return out


def sample_domain(model: HopperModel, n: int, seed: int, margin: float = 1e-6) -> np.ndarray:
    rng = np.random.default_rng(seed)
    (xlo, xhi), (vlo, vhi) = model.domain
    X = np.column_stack([rng.uniform(xlo + margin, xhi - margin, n), rng.uniform(vlo + margin, vhi - margin, n)])
    return X[np.abs(X[:, 1]) > 1e-6]


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_goal_halfspaces_are_the_lba_goal_definition(name: str) -> None:
    model = model_of(SCENARIOS[name])
    A, b = goal_halfspaces(model)
    assert len(A) == len(b) == 4 * len(model.obstacle)
    X = sample_domain(model, 4000, seed=1)
    keep = robust(in_goal_by_definition, model, X)
    assert keep.mean() > 0.95
    expected = in_goal_by_definition(model, X[keep])
    assert expected.sum() > 20 and (~expected).sum() > 20
    assert in_rows(A, b, X[keep]).tolist() == expected.tolist()
    assert goal_polytope(model, FLOAT).contains_points(X[keep]).tolist() == expected.tolist()


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_obstacle_halfspaces_are_the_lba_obstacle_definition(name: str) -> None:
    model = model_of(SCENARIOS[name])
    polys = obstacle_halfspaces(model)
    assert len(polys) == 6 * len(model.obstacle)
    X = sample_domain(model, 4000, seed=2)
    keep = robust(in_obstacle_by_definition, model, X)
    assert keep.mean() > 0.95
    expected = in_obstacle_by_definition(model, X[keep])
    assert expected.sum() > 20 and (~expected).sum() > 20
    assert in_obstacle_by_halfspaces(model, X[keep]).tolist() == expected.tolist()
    got = np.zeros(int(keep.sum()), dtype=bool)
    for P in obstacle_polytopes(model, FLOAT):
        got |= P.contains_points(X[keep])
    assert got.tolist() == expected.tolist()


@pytest.mark.parametrize("mode", ["float", "exact"])
@pytest.mark.parametrize("name", ["gap", "roof-mirror", "step-wall"])
def test_problem_goal_and_obstacle_are_the_definitions_within_the_domain(problem_of, name: str, mode: str) -> None:
    text = SCENARIOS[name]
    model = model_of(text)
    problem = problem_of(text, mode)
    # G n D and O n D lose the pieces the sliver rule drops: stay clear of those too
    near = max(1e-7, 2 * INTERIOR_TOL)
    X = sample_domain(model, 1500, seed=3, margin=near)
    keep_g = robust(in_goal_by_definition, model, X, near)
    keep_o = robust(in_obstacle_by_definition, model, X, near)
    assert problem.goal.contains_points(X[keep_g]).tolist() == in_goal_by_definition(model, X[keep_g]).tolist()
    assert problem.obstacle.contains_points(X[keep_o]).tolist() == in_obstacle_by_definition(model, X[keep_o]).tolist()
    # G and O are interior-disjoint (Section 2 asks O n G to be empty)
    assert problem.goal.intersect(problem.obstacle).is_empty()


def test_figure_2_apex_states_by_hand() -> None:
    """The four apex states of Figure 2 for the gap: s = sqrt(2/g 0.33) = 0.2594 s."""
    model = model_of(SCENARIOS["gap"])
    states = np.array(
        [
            [1.15, 1.0],  # 1: over the gap, |1.15 - x_e| = 0.15 <= 0.26 xdot for both ends
            [0.9, 0.5],  # 2: after the apex at x = 0.9 + 0.13 = 1.03 between the ends: hits
            [1.8, 0.5],  # 3: before the apex it was at 1.67 > 1.3: already past
            [0.5, 0.3],  # 4: short of the gap, neither
        ]
    )
    A, b = goal_halfspaces(model)
    assert in_rows(A, b, states).tolist() == [True, False, False, False]
    assert in_obstacle_by_halfspaces(model, states).tolist() == [False, True, True, False]
    assert in_goal_by_definition(model, states).tolist() == [True, False, False, False]
    assert in_obstacle_by_definition(model, states).tolist() == [False, True, True, False]


@pytest.mark.parametrize("pair", [("gap", "gap-mirror"), ("roof", "roof-mirror")])
def test_backwards_task_is_the_mirror_image(pair) -> None:
    """sigma = -1 with mirrored segments classifies (x, xdot) as sigma = 1 classifies (-x, -xdot)."""
    forwards, backwards = model_of(SCENARIOS[pair[0]]), model_of(SCENARIOS[pair[1]])
    X = sample_domain(backwards, 3000, seed=4)
    mirrored = -X
    keep = robust(in_goal_by_definition, backwards, X) & robust(in_obstacle_by_definition, backwards, X)
    A_b, b_b = goal_halfspaces(backwards)
    A_f, b_f = goal_halfspaces(forwards)
    assert in_rows(A_b, b_b, X[keep]).tolist() == in_rows(A_f, b_f, mirrored[keep]).tolist()
    assert in_obstacle_by_halfspaces(backwards, X[keep]).tolist() == in_obstacle_by_halfspaces(forwards, mirrored[keep]).tolist()


def test_exact_hopper_sets_round_the_square_roots_only() -> None:
    model = model_of(SCENARIOS["roof"])
    for P_float, P_exact in zip(obstacle_polytopes(model, FLOAT), obstacle_polytopes(model, EXACT)):
        assert np.abs(P_float.A - P_exact.A.astype(float) / np.linalg.norm(P_exact.A.astype(float), axis=1)[:, None]).max() < 1e-12
    G_f, G_e = goal_polytope(model, FLOAT), goal_polytope(model, EXACT)
    X = sample_domain(model, 500, seed=5)
    keep = robust(in_goal_by_definition, model, X)
    assert G_f.contains_points(X[keep]).tolist() == G_e.contains_points(X[keep]).tolist()


def test_build_problem_uses_the_scenario_sets(tiny_scenario) -> None:
    problem = build_problem(tiny_scenario, FLOAT)
    (xlo, xhi), (vlo, vhi) = tiny_scenario.hopper.domain
    assert problem.domain.same_set(Polytope.from_box([xlo, vlo], [xhi, vhi], FLOAT))
    assert problem.controls.volume() == pytest.approx(1.0)
    assert problem.system.step(np.array([0.0, 1.0]), np.array([0.0])) == pytest.approx(
        apex_map(tiny_scenario.hopper, FLOAT).step(np.array([0.0, 1.0]), np.array([0.0]))
    )


# -- the sets of any obstacle, in either direction (obstacle courses) ---------------------


@pytest.mark.parametrize("name", ["gap", "roof", "step-wall"])
def test_the_sets_of_an_obstacle_in_the_reverse_direction_are_those_of_its_reverse_task(name: str) -> None:
    """``B_s`` of a course is built from an obstacle's sets for ``-sigma``: they are the sets
    of the same obstacle in a scenario that crosses it the other way."""
    forwards = model_of(SCENARIOS[name])
    backwards = model_of(SCENARIOS[name].replace("direction: 1", "direction: -1"))
    (obstacle,) = forwards.obstacles
    assert goal_halfspaces(forwards, obstacle, -1) == goal_halfspaces(backwards)
    assert obstacle_halfspaces(forwards, obstacle, -1) == obstacle_halfspaces(backwards)
    # By default, the obstacle's own direction: the one-obstacle sets.
    assert goal_halfspaces(forwards, obstacle) == goal_halfspaces(forwards)
    assert obstacle_halfspaces(forwards, obstacle) == obstacle_halfspaces(forwards)
    for arith in (FLOAT, EXACT):
        assert goal_polytope(forwards, arith, obstacle, -1) == goal_polytope(backwards, arith)
        assert obstacle_polytopes(forwards, arith, obstacle, -1) == obstacle_polytopes(backwards, arith)


def test_leaping_back_over_an_obstacle_is_leaping_over_it_backwards() -> None:
    """By the definition of G: the reverse leap set holds the orbits over both endpoints
    moving in -x, the mirror image of the forward leap set under (x, xdot) -> (2c - x, -xdot)
    for an obstacle symmetric about x = c."""
    model = model_of(SCENARIOS["gap"])
    (obstacle,) = model.obstacles
    c = 1.15  # the gap spans 1.0 .. 1.3 at one height
    rng = np.random.default_rng(4)
    X = np.column_stack([rng.uniform(-1.0, 2.0, 3000), rng.uniform(-1.5, 1.5, 3000)])
    forward = goal_polytope(model, FLOAT, obstacle)
    reverse = goal_polytope(model, FLOAT, obstacle, -1)
    mirrored = np.column_stack([2 * c - X[:, 0], -X[:, 1]])
    assert (forward.contains_points(X) == reverse.contains_points(mirrored)).mean() > 0.999
    assert forward.contains_points(X).any() and not (forward.contains_points(X) & reverse.contains_points(X)).any()


# -- apex-height modes: the map between heights and the LBA sets per height -----------------

#: The gap hopper with three apex heights, 0.1 m apart, and any change allowed.
HEIGHTS_TEXT = hopper_text().replace("apex_height: 0.65", "apex_heights: [0.65, 0.75, 0.85]")


def simulate_between_heights(model: HopperModel, y_from: float, y_to: float, q: tuple[float, float], u: float) -> tuple[float, float, float]:
    """One stride of the hybrid model from an apex at *y_from* to the next apex, integrated.

    Flight from the apex ``(x, y_from, xdot, 0)`` until ``y = y_TD``; stance of ``u_T``
    seconds with the constant horizontal force ``x'' = u`` and a vertical force linear in
    time, ``y'' = a + b t``, chosen so that the mass center is back at ``y_TD`` at lift-off
    with the upward speed ``sqrt(2 g (y_to - y_TD))``; flight until ``ydot = 0``.  Returns
    the next apex ``(x, xdot, y)``.
    """
    g, y_td, u_t = model.gravity, model.touchdown_height, model.stance_time
    v_down, v_up = -math.sqrt(2 * g * (y_from - y_td)), math.sqrt(2 * g * (y_to - y_td))
    # y(u_T) = y_TD: v_down T + a T^2/2 + b T^3/6 = 0;  ydot(u_T) = v_up: v_down + a T + b T^2/2 = v_up.
    M = np.array([[u_t**2 / 2, u_t**3 / 6], [u_t, u_t**2 / 2]])
    a, b = np.linalg.solve(M, [-v_down * u_t, v_up - v_down])

    def flight(t, s):
        return [s[2], s[3], 0.0, -g]

    def stance(t, s):
        return [s[2], s[3], u, a + b * t]

    def touchdown(t, s):
        return s[1] - y_td

    touchdown.terminal, touchdown.direction = True, -1

    def apex(t, s):
        return s[3]

    apex.terminal, apex.direction = True, -1
    opts = dict(rtol=1e-12, atol=1e-13, max_step=0.05)
    down = solve_ivp(flight, (0.0, 10.0), [q[0], y_from, q[1], 0.0], events=touchdown, **opts)
    assert down.status == 1
    on = solve_ivp(stance, (0.0, u_t), down.y_events[0][0], **opts)
    x_lo, y_lo, xdot_lo, ydot_lo = on.y[:, -1]
    assert (y_lo, ydot_lo) == pytest.approx((y_td, v_up), abs=1e-9)
    up = solve_ivp(flight, (0.0, 10.0), [x_lo, y_lo, xdot_lo, ydot_lo], events=apex, **opts)
    assert up.status == 1
    x_apex, y_apex, xdot_apex, _ = up.y_events[0][0]
    return float(x_apex), float(xdot_apex), float(y_apex)


@pytest.mark.parametrize("h", range(3))
@pytest.mark.parametrize("h_next", range(3))
def test_the_map_between_heights_is_one_stride_of_the_hybrid_model(h, h_next) -> None:
    model = model_of(HEIGHTS_TEXT)
    y, y_next = model.heights[h], model.heights[h_next]
    rng = np.random.default_rng(10 * h + h_next)
    f, f_exact = apex_map_between(model, h, h_next, FLOAT), apex_map_between(model, h, h_next, EXACT)
    for x, xdot, u in zip(rng.uniform(-1, 2, 5), rng.uniform(-1.5, 1.5, 5), rng.uniform(-0.5, 0.5, 5)):
        x_next, xdot_next, y_apex = simulate_between_heights(model, y, y_next, (x, xdot), u)
        assert y_apex == pytest.approx(y_next, abs=1e-9)
        got = f.step(np.array([x, xdot]), np.array([u]))
        assert got == pytest.approx([x_next, xdot_next], abs=1e-8)
        exact = f_exact.step(EXACT.array([x, xdot]), EXACT.array([u]))
        assert [float(v) for v in exact] == pytest.approx(list(got), abs=1e-12)


@pytest.mark.parametrize("mode", [FLOAT, EXACT], ids=["float", "exact"])
def test_the_map_that_keeps_the_height_is_equation_2_of_that_height(mode) -> None:
    model = model_of(HEIGHTS_TEXT)
    for h, y in enumerate(model.heights):
        single = model_of(hopper_text(apex=y))
        assert apex_map_between(model, h, h, mode) == apex_map(single, mode)


def test_the_lba_sets_of_a_height_are_those_of_that_constant_apex_height() -> None:
    model = model_of(HEIGHTS_TEXT)
    for y in model.heights:
        single = model_of(hopper_text(apex=y))
        mode = at_height(model, y)
        assert goal_halfspaces(mode) == goal_halfspaces(single)
        assert obstacle_halfspaces(mode) == obstacle_halfspaces(single)
    # Higher apexes stay above the segment longer: the leap window in x widens.
    low, high = (goal_polytope(at_height(model, y), FLOAT) for y in (0.65, 0.85))
    assert low.intersect(Polytope.from_box([-1.0, 0.8], [2.0, 0.8 + 1e-3])).volume() < high.intersect(
        Polytope.from_box([-1.0, 0.8], [2.0, 0.8 + 1e-3])
    ).volume()


def test_height_transitions_follow_the_largest_change() -> None:
    model = model_of(HEIGHTS_TEXT)
    assert height_transitions(model) == ((0, 1, 2),) * 3
    bounded = model_of(HEIGHTS_TEXT.replace("stance_time", "max_height_change: 0.1, stance_time"))
    # 0.75 - 0.65 is 0.09999999999999998 in floats; the numbers as written differ by 0.1.
    assert height_transitions(bounded) == ((0, 1), (0, 1, 2), (1, 2))
    tight = model_of(HEIGHTS_TEXT.replace("stance_time", "max_height_change: 0.05, stance_time"))
    assert height_transitions(tight) == ((0,), (1,), (2,))
    assert height_transitions(model_of(hopper_text())) == ((0,),)
