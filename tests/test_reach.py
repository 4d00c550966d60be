"""Tests of navreach.reach: the R_k recursion of Section 3 and the minimum-step partition.

The recursion is checked one step at a time against an independent test of its definition
(``R_{k+1} = f^{-1}(R_k, U) \\ (O u G)`` within D, where the control set reaching each piece
of R_k is an interval computed from the piece's rows), against a forward search over a grid
of controls that never uses the backward recursion, and the two arithmetic modes against
each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.optimize import linprog

from navreach.geometry import Polytope, Union, disjoint_union, intersect_unions, preimage_union, subtract
from navreach.hopper import goal_halfspaces, obstacle_halfspaces
from navreach.reach import free_space, reach_sets
from navreach.result import compute_reach
from navreach.scenario import Scenario, parse_scenario
from navreach.tolerances import AGREEMENT_TOL, INTERIOR_TOL

#: States closer than this to a boundary (in state units) are not classified by the tests:
#: 1e-7, or more when the sliver rule drops thicker pieces (every point of a dropped piece
#: lies within its inscribed radius of that piece's boundary).
NEAR = max(1e-7, 2 * INTERIOR_TOL)

#: The tiny gap with a wider control range: its R_k overlap, so P_k differs from R_k.
WIDE_YAML = """\
name: wide
hopper: {apex_height: 0.65, touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-2.0, 2.0]}
task:
  direction: 1
  obstacle: [[[1.0, 0.32], [1.3, 0.32]]]
  domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}
  max_steps: 5
"""

#: The bundled double integrator: it reaches a fixed point R_7 = R_6.
DOUBLE_INTEGRATOR_YAML = """\
kind: affine
name: double-integrator
system: {A: [[1, 1], [0, 1]], B: [[0.5], [1]], c: [0, 0]}
controls: {lower: [-1], upper: [1]}
domain: {lower: [-5, -2], upper: [5, 2]}
goal: [{lower: [-0.5, -0.5], upper: [0.5, 0.5]}]
obstacles: [{A: [[1, 0]], b: [-3]}]
max_steps: 30
"""

#: A double integrator that must move right: v in [1, 2] within D, so every step advances
#: p by (v + v+) / 2 >= 1.  From p >= -3, three steps reach p >= 0, i.e. G or beyond D, so
#: no state needs four steps: R_4 is empty.
SHORT_DOMAIN_YAML = """\
kind: affine
name: short-domain
system: {A: [[1, 1], [0, 1]], B: [[0.5], [1]], c: [0, 0]}
controls: {lower: [-0.1], upper: [0.1]}
domain: {lower: [-3, 1], upper: [1, 2]}
goal: [{lower: [0, 1], upper: [1, 2]}]
max_steps: 30
"""

#: q+ = q + u on a line: R_1 = [-1.5, -0.5] u [0.5, 1.5], R_2 = R_3 = [-2.5, -0.5] u [0.5, 2.5].
LINE_YAML = """\
kind: affine
name: line
system: {A: [[1]], B: [[1]]}
controls: {lower: [-1], upper: [1]}
domain: {lower: [-2.5], upper: [2.5]}
goal: [{lower: [-0.5], upper: [0.5]}]
max_steps: 10
"""


# -- an independent statement of the recursion ---------------------------------------------


def unit(A, b) -> tuple[np.ndarray, np.ndarray]:
    A = np.asarray(A, dtype=float).reshape(len(b), -1)
    b = np.asarray(b, dtype=float)
    n = np.linalg.norm(A, axis=1)
    return A / n[:, None], b / n


def margin(rows: tuple[np.ndarray, np.ndarray], X: np.ndarray) -> np.ndarray:
    """``min_i (b_i - a_i x)`` with unit rows: the signed distance-like margin of the set."""
    A, b = rows
    return np.min(b[:, None] - A @ X.T, axis=0)


def union_margin(polys: list[tuple[np.ndarray, np.ndarray]], X: np.ndarray) -> np.ndarray:
    if not polys:
        return np.full(len(X), -np.inf)
    return np.max([margin(p, X) for p in polys], axis=0)


@dataclass
class Task:
    """A discrete navigation problem written down from its scenario, not from the engine.

    ``f(q, u) = A q + B u + c`` with a scalar control ``u`` in ``[u_lo, u_hi]``; D, G and O
    as unit-row halfspace lists (O and G may be unions).
    """

    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    u_lo: float
    u_hi: float
    domain: tuple[np.ndarray, np.ndarray]
    goal: list[tuple[np.ndarray, np.ndarray]]
    obstacle: list[tuple[np.ndarray, np.ndarray]]

    def free_margin(self, X: np.ndarray) -> np.ndarray:
        """Positive in D \\ (O u G), negative outside; |value| bounds the distance to its boundary."""
        return np.minimum.reduce([margin(self.domain, X), -union_margin(self.obstacle, X), -union_margin(self.goal, X)])

    def goal_margin(self, X: np.ndarray) -> np.ndarray:
        """Positive in G n D."""
        return np.minimum(union_margin(self.goal, X), margin(self.domain, X))

    def step(self, X: np.ndarray, u: np.ndarray) -> np.ndarray:
        return X @ self.A.T + u[:, None] * self.B[None, :] + self.c

    def reach_margin(self, pieces: list[tuple[np.ndarray, np.ndarray]], X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Whether some u in U maps each state into some piece, and a lower bound on the
        state's distance to the boundary of that pre-image.

        For a piece ``H z <= h`` row ``i`` reads ``(H_i B) u <= h_i - H_i (A q + c)``: an
        upper bound on u when ``H_i B > 0``, a lower bound when it is negative, a condition
        on q alone when it is zero.  The interval ``[lo, hi]`` of u is non-empty when
        ``hi - lo >= 0``; ``hi - lo`` changes with q at a rate of at most
        ``2 max_i |H_i A| / |H_i B|``, so dividing by that rate gives a 1-Lipschitz
        function of q with the sign of the answer.
        """
        best = np.full(len(X), -np.inf)
        for H, h in pieces:
            hb = H @ self.B
            rhs = h[:, None] - H @ (X @ self.A.T + self.c).T  # rows x states
            lo = np.full(len(X), self.u_lo)
            hi = np.full(len(X), self.u_hi)
            rate = 1e-12
            state_rows = np.full(len(X), np.inf)
            for i in range(len(h)):
                slope = np.linalg.norm(H[i] @ self.A)
                if abs(hb[i]) > 1e-12:
                    bound = rhs[i] / hb[i]
                    hi, lo = (np.minimum(hi, bound), lo) if hb[i] > 0 else (hi, np.maximum(lo, bound))
                    rate = max(rate, 2 * slope / abs(hb[i]))
                else:
                    state_rows = np.minimum(state_rows, rhs[i] / max(slope, 1e-12))
            best = np.maximum(best, np.minimum((hi - lo) / rate, state_rows))
        return best >= 0, np.abs(best)


def chebyshev_center(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Center of the largest ball in ``A x <= b`` (unit rows), by scipy's LP."""
    n = A.shape[1]
    res = linprog(np.r_[np.zeros(n), -1.0], A_ub=np.c_[A, np.ones(len(b))], b_ub=b, bounds=[(None, None)] * n + [(0, None)], method="highs")
    assert res.status == 0
    return res.x[:n]


def hopper_task(scenario: Scenario) -> Task:
    """The hopper's problem: Equation 2 written out, U, D, and G, O from Section 4."""
    m = scenario.hopper
    s = math.sqrt(2 / m.gravity * (m.apex_height - m.touchdown_height))
    uT = m.stance_time
    A = np.array([[1.0, uT + 2 * s], [0.0, 1.0]])
    B = np.array([uT * s + uT * uT / 2, uT])
    (xlo, xhi), (vlo, vhi) = m.domain
    domain = unit([[1, 0], [-1, 0], [0, 1], [0, -1]], [xhi, -xlo, vhi, -vlo])
    goal = [unit(*goal_halfspaces(m))]
    obstacle = [unit(Ai, bi) for Ai, bi in obstacle_halfspaces(m)]
    return Task(A, B, np.zeros(2), m.accel_limits[0], m.accel_limits[1], domain, goal, obstacle)


def affine_task(scenario: Scenario) -> Task:
    """An affine scenario's problem, read from the scenario object (scalar control)."""
    a = scenario.affine
    (ua,), ub = np.asarray(a.controls.A, dtype=float).T, np.asarray(a.controls.b, dtype=float)
    u_hi = min(beta / coef for coef, beta in zip(ua, ub) if coef > 0)
    u_lo = max(beta / coef for coef, beta in zip(ua, ub) if coef < 0)
    return Task(
        np.asarray(a.A, dtype=float),
        np.asarray(a.B, dtype=float)[:, 0],
        np.asarray(a.c, dtype=float),
        u_lo,
        u_hi,
        unit(a.domain.A, a.domain.b),
        [unit(g.A, g.b) for g in a.goal],
        [unit(o.A, o.b) for o in a.obstacles],
    )


def task_of(text: str) -> Task:
    scenario = parse_scenario(text)
    return hopper_task(scenario) if scenario.hopper is not None else affine_task(scenario)


def piece_rows(union: Union) -> list[tuple[np.ndarray, np.ndarray]]:
    return [unit(p.A.astype(float), p.b.astype(float)) for p in union.pieces]


def sample_box(lo, hi, n: int, rng: np.random.Generator) -> np.ndarray:
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    return lo + (hi - lo) * rng.random((n, len(lo)))


def domain_box(task: Task) -> tuple[np.ndarray, np.ndarray]:
    A, b = task.domain
    lo = [-b[i] for i in range(len(b)) if A[i].min() < -0.5]
    hi = [b[i] for i in range(len(b)) if A[i].max() > 0.5]
    return np.array(lo), np.array(hi)


def sample_states(task: Task, unions: list[Union], n: int, seed: int) -> np.ndarray:
    """Uniform states of D plus states around each piece of *unions* (so both answers occur)."""
    rng = np.random.default_rng(seed)
    lo, hi = domain_box(task)
    parts = [sample_box(lo, hi, n, rng)]
    for U in unions:
        for p in U.pieces:
            plo, phi = p.vertices.astype(float).min(axis=0), p.vertices.astype(float).max(axis=0)
            pad = 0.1 * (phi - plo)
            parts.append(sample_box(plo - pad, phi + pad, max(20, n // (2 * len(U.pieces))), rng))
    return np.vstack(parts)


def sample_inside(piece, n: int, rng: np.random.Generator) -> np.ndarray:
    """Random convex combinations of a piece's vertices: points inside it."""
    V = piece.vertices.astype(float)
    return rng.dirichlet(np.ones(len(V)), size=n) @ V


def sample_uniform_inside(piece, n: int, rng: np.random.Generator) -> np.ndarray:
    """Uniform points of a piece (rejection from its bounding box)."""
    V = piece.vertices.astype(float)
    rows = unit(piece.A.astype(float), piece.b.astype(float))
    X = sample_box(V.min(axis=0), V.max(axis=0), 20 * n, rng)
    return X[margin(rows, X) > 0][:n]


def boundary_distance(unions: list[Union], X: np.ndarray) -> np.ndarray:
    """A lower bound on each state's distance to the boundary of every piece of *unions*."""
    d = np.full(len(X), np.inf)
    for U in unions:
        for A, b in piece_rows(U):
            d = np.minimum(d, np.min(np.abs(b[:, None] - A @ X.T), axis=0))
    return d


def min_steps(R: list[Union], X: np.ndarray) -> np.ndarray:
    """``min J_q`` (0 when q is in G = R_0, -1 when q is in no R_k computed)."""
    out = np.full(len(X), -1)
    for k in range(len(R) - 1, -1, -1):
        out[R[k].contains_points(X)] = k
    return out


# -- the tests -----------------------------------------------------------------------------

#: The scenarios the recursion tests run on, with the step bound each is computed to
#: ("tiny" is the shared fixture's scenario).
STEP_BOUNDS = {"tiny": 3, "wide": 5, "double-integrator": 30, "short-domain": 30}
TEXTS = {"wide": WIDE_YAML, "double-integrator": DOUBLE_INTEGRATOR_YAML, "short-domain": SHORT_DOMAIN_YAML}


def sets_of(name: str, mode: str, tiny_yaml: str, problem_of, reach_of):
    text = tiny_yaml if name == "tiny" else TEXTS[name]
    return text, problem_of(text, mode), reach_of(text, mode, STEP_BOUNDS[name])


@pytest.mark.parametrize(
    "name,mode",
    [("tiny", "float"), ("tiny", "exact"), ("wide", "float"), ("wide", "exact"), ("double-integrator", "float"), ("short-domain", "exact")],
)
def test_reach_sets_avoid_the_goal_and_the_obstacle(name, mode, tiny_yaml, problem_of, reach_of) -> None:
    text, problem, sets = sets_of(name, mode, tiny_yaml, problem_of, reach_of)
    task = task_of(text)
    rng = np.random.default_rng(11)
    assert sets.R[0].same_set(problem.goal) and sets.P[0].same_set(problem.goal)
    for k in range(1, len(sets.R)):
        Rk = sets.R[k]
        assert Rk.intersect(problem.obstacle).is_empty()
        assert Rk.intersect(problem.goal).is_empty()
        assert Rk.issubset(Union([problem.domain], problem.arith))
        for piece in Rk.pieces:
            V = piece.vertices.astype(float)
            center = chebyshev_center(*unit(piece.A.astype(float), piece.b.astype(float)))
            pts = np.vstack([center[None, :], rng.dirichlet(np.ones(len(V)), size=200) @ V])
            assert np.all(union_margin(task.obstacle, pts) <= NEAR)  # not inside O
            assert np.all(union_margin(task.goal, pts) <= NEAR)  # not inside G
            assert np.all(margin(task.domain, pts) >= -NEAR)  # inside D


@pytest.mark.parametrize(
    "name,mode",
    [("tiny", "float"), ("tiny", "exact"), ("wide", "float"), ("double-integrator", "float"), ("short-domain", "float"), ("short-domain", "exact")],
)
def test_each_step_is_the_definition_of_r_k_plus_one(name, mode, tiny_yaml, problem_of, reach_of) -> None:
    """q is in R_{k+1} exactly when q is in D \\ (O u G) and some u in U maps it into R_k."""
    text, problem, sets = sets_of(name, mode, tiny_yaml, problem_of, reach_of)
    task = task_of(text)
    checked = positives = 0
    for k in range(len(sets.R) - 1):
        X = sample_states(task, [sets.R[k + 1], sets.R[k]], 600, seed=100 + k)
        fm = task.free_margin(X)
        reach, reach_dist = task.reach_margin(piece_rows(sets.R[k]), X)
        free = fm > 0
        expected = free & reach
        sure_free = np.abs(fm) > NEAR
        sure_reach = reach_dist > NEAR
        keep = (sure_free & sure_reach) | (sure_free & ~free) | (sure_reach & ~reach)
        got = sets.R[k + 1].contains_points(X[keep])
        assert got.tolist() == expected[keep].tolist(), f"R_{k + 1}"
        assert keep.mean() > 0.9
        checked += int(keep.sum())
        positives += int(expected[keep].sum())
    assert checked > 1000 and positives > 100


@pytest.mark.parametrize("name,mode", [("wide", "float"), ("wide", "exact"), ("double-integrator", "float"), ("tiny", "float")])
def test_minimum_step_partition(name, mode, tiny_yaml, problem_of, reach_of) -> None:
    """The P_k are interior-disjoint, P_k = R_k minus the earlier R_j, and they tile u R_k."""
    text, problem, sets = sets_of(name, mode, tiny_yaml, problem_of, reach_of)
    task = task_of(text)
    R, P = sets.R, sets.P
    assert len(R) == len(P)
    for U in R + P:  # a Union's pieces are interior-disjoint, so volumes add up
        for i, a in enumerate(U.pieces):
            assert intersect_unions([a], U.pieces[i + 1 :]) == []
    for i in range(len(P)):
        assert P[i].issubset(R[i])
        for j in range(i):
            assert intersect_unions(P[i].pieces, P[j].pieces) == []
            assert intersect_unions(P[i].pieces, R[j].pieces) == []
    all_R = disjoint_union([p for Rk in R for p in Rk.pieces])
    assert sum(Pk.volume() for Pk in P) == pytest.approx(sum(p.volume() for p in all_R), abs=1e-9)
    assert Union(all_R, problem.arith).same_set(Union([p for Pk in P for p in Pk.pieces], problem.arith))
    if name == "wide":
        assert sum(Pk.volume() for Pk in P) < sum(Rk.volume() for Rk in R) - 0.1  # the R_k overlap
    # exact membership of many float states is slow (each becomes a rational): fewer there
    X = sample_states(task, R, 1500 if mode == "float" else 200, seed=7)
    far = boundary_distance(R + P, X) > NEAR
    X = X[far]
    in_some_R = np.zeros(len(X), dtype=bool)
    for Rk in R:
        in_some_R |= Rk.contains_points(X)
    count_P = sum(Pk.contains_points(X).astype(int) for Pk in P)
    assert in_some_R.sum() > (100 if mode == "float" else 30)
    assert (count_P == 1).tolist() == in_some_R.tolist()
    assert count_P.max() <= 1
    # q in P_k exactly when k = min J_q
    first = min_steps(R, X)
    for k, Pk in enumerate(P):
        assert (first[Pk.contains_points(X)] == k).all()


def forward_search(task: Task, q: np.ndarray, controls: np.ndarray, K: int, delta: float = NEAR) -> int | None:
    """The fewest steps (<= K) to G along control sequences from the grid *controls*.

    Breadth first: a level maps every state of the frontier by every control; a state in
    G n D ends the search, a state in D \\ (O u G) joins the next frontier.  Membership is
    required with a margin *delta*, so a path found is admissible for the true sets.
    """
    if task.free_margin(q[None, :])[0] <= delta:
        return None
    frontier = q[None, :]
    for k in range(1, K + 1):
        nxt = (frontier @ task.A.T + task.c)[:, None, :] + controls[None, :, None] * task.B[None, None, :]
        nxt = nxt.reshape(-1, len(q))
        if np.any(task.goal_margin(nxt) > delta):
            return k
        if k == K:
            break
        frontier = nxt[task.free_margin(nxt) > delta]
        if len(frontier) == 0:
            return None
        # states closer than 1e-9 are one state for the search
        frontier = np.unique(np.round(frontier, 9), axis=0)
    return None


def test_forward_grid_search_never_beats_the_recursion(tiny_yaml, reach_of) -> None:
    """A grid path of k_grid steps is an admissible plan, so k_grid is in J_q (Corollary 1)."""
    sets = reach_of(tiny_yaml, "float", 3)
    task = task_of(tiny_yaml)
    K = len(sets.R) - 1
    controls = np.linspace(task.u_lo, task.u_hi, 41)
    rng = np.random.default_rng(21)
    lo, hi = domain_box(task)
    X = np.vstack([sample_box(lo, hi, 40, rng)] + [sample_inside(p, 15, rng) for Rk in sets.R[1:] for p in Rk.pieces])
    X = X[boundary_distance(sets.R, X) > NEAR]
    found = 0
    for q in X:
        k_grid = forward_search(task, q, controls, K)
        if k_grid is None:
            continue
        found += 1
        assert sets.R[k_grid].contains_points(q[None, :])[0], (q, k_grid)
        assert 1 <= min_steps(sets.R, q[None, :])[0] <= k_grid
    assert found > 40


def test_forward_search_finds_the_minimum_step_count_of_p_k(tiny_yaml, reach_of) -> None:
    """From states well inside P_k a fine control grid reaches G in exactly k steps."""
    sets = reach_of(tiny_yaml, "float", 3)
    task = task_of(tiny_yaml)
    controls = np.linspace(task.u_lo, task.u_hi, 81)
    rng = np.random.default_rng(5)
    exact_hits = total = 0
    for k in range(1, len(sets.P)):
        for piece in sets.P[k].pieces:
            Q = sample_uniform_inside(piece, 200, rng)
            Q = Q[boundary_distance(sets.R + sets.P, Q) > 1e-3]
            for q in Q[: 30 // len(sets.P[k].pieces) + 1]:
                k_grid = forward_search(task, q, controls, k)
                assert k_grid is None or k_grid == k  # fewer than min J_q is impossible
                total += 1
                exact_hits += k_grid == k
    assert total >= 60
    assert exact_hits >= 0.9 * total


def test_exact_and_float_agree_on_the_tiny_scenario(tiny_yaml, problem_of, reach_of) -> None:
    f_sets, e_sets = reach_of(tiny_yaml, "float", 3), reach_of(tiny_yaml, "exact", 3)
    assert len(f_sets.R) == len(e_sets.R)
    assert f_sets.fixed_point == e_sets.fixed_point and f_sets.repeats == e_sets.repeats
    for Rf, Re, Pf, Pe in zip(f_sets.R, e_sets.R, f_sets.P, e_sets.P):
        assert Rf.volume() == pytest.approx(Re.volume(), abs=1e-9)
        assert Pf.volume() == pytest.approx(Pe.volume(), abs=1e-9)
        assert Rf.same_set(Re.to(Rf.arith))
    task = task_of(tiny_yaml)
    X = sample_states(task, f_sets.R, 800, seed=9)
    far = boundary_distance(f_sets.R + e_sets.R, X) > AGREEMENT_TOL
    assert far.mean() > 0.9
    assert min_steps(f_sets.R, X[far]).tolist() == min_steps(e_sets.R, X[far]).tolist()
    assert (min_steps(f_sets.R, X[far]) >= 1).sum() > 100


def test_tiny_scenario_runs_to_its_step_bound(tiny_reach, tiny_scenario) -> None:
    problem, sets = tiny_reach
    assert sets.K == tiny_scenario.max_steps == 3
    assert not sets.fixed_point and sets.repeats is None
    assert all(not Rk.is_empty() and Rk.arith == problem.arith for Rk in sets.R)
    assert all(Pk.issubset(Rk) for Pk, Rk in zip(sets.P, sets.R))


MIRROR_YAML = """\
name: tiny-backwards
hopper: {apex_height: 0.65, touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]}
task:
  direction: -1
  obstacle: [[[-1.3, 0.32], [-1.0, 0.32]]]
  domain: {x: [-2.0, 1.0], xdot: [-1.5, 1.5]}
  max_steps: 3
"""


def test_crossing_backwards_gives_the_mirror_image_sets(tiny_yaml, reach_of) -> None:
    """x -> -x maps the backwards task onto the forwards one (Equation 2 is linear and U is
    symmetric), so R_k(backwards) = -R_k(forwards)."""
    forwards, backwards = reach_of(tiny_yaml, "float", 3), reach_of(MIRROR_YAML, "float", 3)
    assert len(forwards.R) == len(backwards.R)
    task = task_of(MIRROR_YAML)
    X = sample_states(task, backwards.R, 600, seed=13)
    far = boundary_distance(backwards.R, X) > NEAR
    for Rf, Rb in zip(forwards.R, backwards.R):
        assert Rb.volume() == pytest.approx(Rf.volume(), abs=1e-9)
        assert Rb.contains_points(X[far]).tolist() == Rf.contains_points(-X[far]).tolist()


def test_free_space_is_the_domain_minus_goal_and_obstacle(tiny_problem) -> None:
    free = free_space(tiny_problem.domain, tiny_problem.obstacle, tiny_problem.goal)
    assert all(not P.intersect(Q).has_interior() for i, P in enumerate(free) for Q in free[i + 1 :])
    expected = tiny_problem.domain.volume() - tiny_problem.obstacle.volume() - tiny_problem.goal.volume()
    assert sum(p.volume() for p in free) == pytest.approx(expected, abs=1e-9)
    assert Union(free, tiny_problem.arith).intersect(tiny_problem.obstacle).is_empty()


def test_max_steps_bounds_the_recursion_and_progress_reports_each_step(tiny_problem) -> None:
    reports = []
    sets = reach_sets(tiny_problem, 2, progress=reports.append)
    assert sets.K == 2 and len(sets.R) == len(sets.P) == 3
    assert not sets.fixed_point and sets.repeats is None
    assert [r.k for r in reports] == [1, 2]
    assert all(r.R.same_set(sets.R[r.k]) and r.P.same_set(sets.P[r.k]) for r in reports)
    assert len(sets.step_seconds) == 3


@pytest.mark.parametrize("mode", ["float", "exact"])
def test_line_reaches_its_fixed_point_by_hand(mode, problem_of, reach_of) -> None:
    problem, sets = problem_of(LINE_YAML, mode), reach_of(LINE_YAML, mode, 10)
    a = problem.arith

    def intervals(*ends) -> Union:
        return Union([Polytope.from_box([lo], [hi], a) for lo, hi in ends], a, 1)

    assert sets.fixed_point and sets.repeats == 2 and sets.K == 3
    assert sets.R[1].same_set(intervals((-1.5, -0.5), (0.5, 1.5)))
    assert sets.R[2].same_set(intervals((-2.5, -0.5), (0.5, 2.5)))
    assert sets.R[3].same_set(sets.R[2])
    assert sets.P[2].same_set(intervals((-2.5, -1.5), (1.5, 2.5)))
    assert sets.P[3].is_empty()
    assert [Pk.volume() for Pk in sets.P] == pytest.approx([1.0, 2.0, 2.0, 0.0], abs=1e-12)


@pytest.mark.parametrize("mode", ["float", "exact"])
def test_recursion_stops_when_r_k_is_empty(mode, reach_of) -> None:
    sets = reach_of(SHORT_DOMAIN_YAML, mode, 30)
    assert sets.fixed_point and sets.repeats is None
    assert sets.K == 4 < 30
    assert sets.R[4].is_empty() and sets.P[4].is_empty()
    assert all(not sets.R[k].is_empty() for k in range(4))
    # A k-step plan has p_{k-1} < 0 and p_{k-1} >= p_0 + (k - 1): R_k lies in p <= 1 - k.
    for k in (1, 2, 3):
        assert max(p.vertices.astype(float)[:, 0].max() for p in sets.R[k].pieces) <= 1 - k + 1e-9


def test_double_integrator_fixed_point_repeats(problem_of, reach_of) -> None:
    problem, sets = problem_of(DOUBLE_INTEGRATOR_YAML, "float"), reach_of(DOUBLE_INTEGRATOR_YAML, "float", 30)
    assert sets.fixed_point and sets.repeats is not None and sets.K < 30
    j, K = sets.repeats, sets.K
    assert 1 <= j < K
    assert sets.R[K].same_set(sets.R[j])
    assert all(not sets.R[i].same_set(sets.R[K]) for i in range(1, j))
    # One more step from R_K gives R_{j+1} again: the sequence repeats, the union is complete.
    free = free_space(problem.domain, problem.obstacle, problem.goal)
    pre = preimage_union(sets.R[K].pieces, problem.system, problem.controls, problem.domain)
    nxt = Union(intersect_unions(pre, free), problem.arith, 2)
    assert nxt.same_set(sets.R[j + 1])
    known = [p for Rk in sets.R for p in Rk.pieces]
    assert subtract(list(nxt.pieces), known) == []
    assert sets.P[K].is_empty()


# -- robust sets: q+ = f(q, u) + w, w in W -------------------------------------------------


def with_disturbance(text: str, key: str) -> str:
    """*text* with a ``disturbance`` key added at the top level."""
    return text + f"disturbance: {key}\n"


#: The tiny gap with an apex error of 1 cm and 1 cm/s per stride.
TINY_ROBUST = "{x: [-0.01, 0.01], xdot: [-0.01, 0.01]}"
#: The double integrator with an error of 0.05 in p and 0.1 in v, not centred on 0 in v.
DI_ROBUST = "{lower: [-0.05, -0.05], upper: [0.05, 0.1]}"


def cumulative(sets, k: int, arith) -> Union:
    return Union(disjoint_union([p for j in range(k + 1) for p in sets.R[j].pieces]), arith)


@pytest.mark.parametrize(
    "text,W,mode",
    [
        ("tiny", "{x: [0, 0], xdot: [0, 0]}", "float"),
        ("tiny", "{x: [0, 0], xdot: [0, 0]}", "exact"),
        ("wide", "{x: [0, 0], xdot: [0, 0]}", "float"),
        ("double-integrator", "{lower: [0, 0], upper: [0, 0]}", "float"),
    ],
)
def test_robust_sets_without_disturbance_are_the_nominal_cumulative_sets(text, W, mode, tiny_yaml, problem_of, reach_of) -> None:
    """With W = {0}: C_k = R_0 u ... u R_k, the partitions agree and E_k = C_k."""
    base = tiny_yaml if text == "tiny" else TEXTS[text]
    K = min(STEP_BOUNDS[text], 8)
    nominal = reach_of(base, mode, K)
    robust = reach_of(with_disturbance(base, W), mode, K)
    arith = problem_of(base, mode).arith
    assert robust.robust and not nominal.robust
    assert robust.K == min(nominal.K, robust.K)
    for k in range(robust.K + 1):
        assert robust.R[k].same_set(cumulative(nominal, k, arith)), f"C_{k}"
        assert robust.P[k].same_set(nominal.P[k]), f"P_{k}"
        assert robust.E[k].same_set(robust.R[k]), f"E_{k}"


def _robust_margins(task: Task, W_lo, W_hi, target: Union, X: np.ndarray, controls: int = 161, grid: int = 9) -> np.ndarray:
    """``max_u min_w union_margin(C, f(q, u) + w)`` over a grid of u and a grid of the box W.

    An independent statement of ``q in Pre_W(C)``: if some u has ``f(q, u) + W`` within C,
    the value is at least ``-|B| du`` (the nearest grid control is that close); if every u
    leaves a point of W outside C, the value is at most half the diagonal of a W cell.
    """
    rows = piece_rows(target)
    us = np.linspace(task.u_lo, task.u_hi, controls)
    axes = [np.linspace(lo, hi, grid) for lo, hi in zip(W_lo, W_hi)]
    ws = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(W_lo))
    best = np.full(len(X), -np.inf)
    for u in us:
        Z = task.step(X, np.full(len(X), u))
        pts = (Z[:, None, :] + ws[None, :, :]).reshape(-1, len(W_lo))
        m = union_margin(rows, pts).reshape(len(X), len(ws)).min(axis=1)
        best = np.maximum(best, m)
    return best


@pytest.mark.parametrize("text,W,lo,hi,mode", [
    ("tiny", TINY_ROBUST, [-0.01, -0.01], [0.01, 0.01], "float"),
    ("tiny", TINY_ROBUST, [-0.01, -0.01], [0.01, 0.01], "exact"),
    ("double-integrator", DI_ROBUST, [-0.05, -0.05], [0.05, 0.1], "float"),
])
def test_each_robust_step_is_its_definition(text, W, lo, hi, mode, tiny_yaml, reach_of) -> None:
    """q is in C_k \\ G exactly when q is in D \\ (O u G) and some u keeps f(q, u) + W in C_{k-1}."""
    base = tiny_yaml if text == "tiny" else TEXTS[text]
    task = task_of(base)
    sets = reach_of(with_disturbance(base, W), mode, 4)
    assert sets.robust and sets.K == 4
    du = (task.u_hi - task.u_lo) / 160
    reach_slack = np.linalg.norm(task.B) * du + NEAR
    cell = 0.5 * np.linalg.norm((np.asarray(hi) - np.asarray(lo)) / 8) + NEAR
    positives = negatives = 0
    for k in range(1, sets.K + 1):
        X = sample_states(task, [sets.R[k], sets.R[k - 1]], 150, seed=300 + k)
        X = X[task.free_margin(X) > NEAR]
        inside = sets.R[k].contains_points(X)
        value = _robust_margins(task, lo, hi, sets.R[k - 1], X)
        assert np.all(value[inside] >= -reach_slack), f"C_{k} holds a state that cannot keep f(q, u) + W in C_{k - 1}"
        assert np.all(value[~inside] <= cell), f"C_{k} misses a state that keeps f(q, u) + W in C_{k - 1}"
        positives += int(inside.sum())
        negatives += int((~inside).sum())
    assert positives > 100 and negatives > 100


@pytest.mark.parametrize("mode", ["float", "exact"])
def test_robust_sets_grow_and_stop_when_nothing_is_added(mode, tiny_yaml, problem_of, reach_of) -> None:
    """C_{k-1} within C_k, E_k within C_k, P_k outside C_{k-1}; C_K = C_{K-1} at the fixed point."""
    text = with_disturbance(tiny_yaml.replace("max_steps: 3", "max_steps: 30"), "{x: [-0.02, 0.02], xdot: [-0.03, 0.03]}")
    problem = problem_of(text, mode)
    sets = reach_of(text, mode, 30)
    assert sets.robust and sets.fixed_point and sets.K < 30 and sets.repeats == sets.K - 1
    assert sets.R[sets.K].same_set(sets.R[sets.K - 1]) and sets.P[sets.K].is_empty()
    assert len(sets.E) == len(sets.R) == len(sets.P) == sets.K + 1
    for k in range(1, sets.K + 1):
        assert sets.R[k - 1].issubset(sets.R[k])
        assert sets.E[k].issubset(sets.R[k])
        assert sets.P[k].intersect(sets.R[k - 1]).is_empty()
        assert sets.R[k].intersect(problem.obstacle).is_empty()
        assert sets.R[k].issubset(Union([problem.domain], problem.arith))
    # Every later set would repeat: one more step from E_K adds nothing.
    pre = preimage_union(sets.E[sets.K].pieces, problem.system, problem.controls, problem.domain)
    more = Union(intersect_unions(pre, free_space(problem.domain, problem.obstacle, problem.goal)), problem.arith, 2)
    assert more.issubset(sets.R[sets.K])


def test_robust_sets_agree_in_both_modes(tiny_yaml, reach_of) -> None:
    text = with_disturbance(tiny_yaml, TINY_ROBUST)
    f, e = reach_of(text, "float", 4), reach_of(text, "exact", 4)
    assert f.K == e.K
    for name in ("R", "P", "E"):
        for Uf, Ue in zip(getattr(f, name), getattr(e, name)):
            assert Uf.volume() == pytest.approx(Ue.volume(), abs=1e-9), name
    task = task_of(tiny_yaml)
    X = sample_states(task, f.R, 300, seed=5)
    far = boundary_distance(f.R + e.R + f.E + e.E, X) > AGREEMENT_TOL
    assert far.mean() > 0.9
    assert min_steps(f.R, X[far]).tolist() == min_steps(e.R, X[far]).tolist()


#: q+ = q + (u + 0.3, 0) with |u| <= 0.01 and W = [-0.05, 0.05]^2; G is an L of two boxes
#: that meet along x = 0.6.  By hand: E_0 = G (-) W = [0.45, 0.55] x [-0.45, 0.45] u
#: [0.55, 0.75] x [-0.05, 0.05], and C_1 \ G = (E_0 - (0.3, 0) (+) [-0.01, 0.01] e_1) \ G
#: = [0.14, 0.26] x [-0.45, 0.45] u [0.26, 0.4] x [-0.05, 0.05].  Eroding G piece by piece
#: would lose the strip 0.55 < x < 0.65 of E_0, and with it the state (0.3, 0).
SEAM_YAML = """\
kind: affine
name: seam
system: {A: [[1, 0], [0, 1]], B: [[1], [0]], c: [0.3, 0]}
controls: {lower: [-0.01], upper: [0.01]}
domain: {lower: [-1, -1], upper: [1, 1]}
goal:
  - {lower: [0.4, -0.5], upper: [0.6, 0.5]}
  - {lower: [0.6, -0.1], upper: [0.8, 0.1]}
max_steps: 1
disturbance: {lower: [-0.05, -0.05], upper: [0.05, 0.05]}
"""


@pytest.mark.parametrize("mode", ["float", "exact"])
def test_robust_step_over_the_seam_of_a_union_by_hand(mode, problem_of, reach_of) -> None:
    problem, sets = problem_of(SEAM_YAML, mode), reach_of(SEAM_YAML, mode, 1)
    a = problem.arith

    def boxes(*corners) -> Union:
        # Exact mode reads the decimals as the rationals they name (0.45 -> 9/20).
        return Union(disjoint_union([Polytope.from_box(lo, hi, a) for lo, hi in corners]), a, 2)

    E0 = boxes(([0.45, -0.45], [0.55, 0.45]), ([0.55, -0.05], [0.75, 0.05]))
    assert sets.E[0].same_set(E0)
    assert sets.P[1].same_set(boxes(([0.14, -0.45], [0.26, 0.45]), ([0.26, -0.05], [0.4, 0.05])))
    assert sets.P[1].volume() == pytest.approx(0.12 * 0.9 + 0.14 * 0.1, abs=1e-12)
    assert sets.R[1].contains_points(np.array([[0.3, 0.0]]))[0]


# -- cdd's numerical failures in higher dimensions ------------------------------------------

#: The triple integrator, discretized exactly with time step 1 (B = (1/6, 1/2, 1)): float
#: cdd gave up on some of its pre-images at k = 3, which were redone exactly (the retry
#: itself is tested in test_geometry.py, on recorded failures).
TRIPLE_INTEGRATOR_YAML = """\
kind: affine
name: triple-integrator
system:
  A: [[1, 1, 0.5], [0, 1, 1], [0, 0, 1]]
  B: [[0.16666666666666666], [0.5], [1]]
  c: [0, 0, 0]
controls: {lower: [-1], upper: [1]}
domain: {lower: [-5, -5, -5], upper: [5, 5, 5]}
goal:
  - {lower: [-0.5, -0.5, -0.5], upper: [0.5, 0.5, 0.5]}
obstacles: []
max_steps: 3
"""


@pytest.mark.slow
def test_the_triple_integrator_sets_agree_with_exact_ones() -> None:
    """About 2 s float and 7 s exact; the float sets have needed exact retries."""
    scenario = parse_scenario(TRIPLE_INTEGRATOR_YAML)
    f, e = compute_reach(scenario, "float"), compute_reach(scenario, "exact")
    assert e.exact_retries == 0
    assert [len(R) for R in f.R] == [len(R) for R in e.R]  # B's 1/6 is read as 1/6
    assert f.sets.K == e.sets.K == 3
    for Rf, Re in zip(f.R + f.P, e.R + e.P):
        assert Rf.volume() == pytest.approx(Re.volume(), abs=1e-9)
    X = np.random.default_rng(7).uniform(-5, 5, size=(2000, 3))
    for Rf, Re in zip(f.R, e.R):
        assert (Rf.contains_points(X) == Re.contains_points(X)).mean() > 0.999
