"""The bundled n-dimensional scenarios (scenarios/nd/): float against exact and against a
forward search, as tests/test_bundled.py does for the planar ones.

The triple integrator (3-D), the integrator pair with a box obstacle (4-D, two controls)
and the 5-D chain, each to a small K so that both modes stay cheap.  The forward search
knows nothing of the recursion: from sample states it tries every sequence of controls of
a grid (the corners and centre of U) and stops at the first that reaches G while staying
in D and out of O u G, with a margin; such a plan is admissible, so ``min J_q`` from the
sets can be no larger (Corollary 1).
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from navreach import load_scenario
from navreach.tolerances import AGREEMENT_TOL
from test_reach import NEAR, boundary_distance, margin, min_steps, sample_states, union_margin, unit

ND = Path(__file__).resolve().parent.parent / "scenarios" / "nd"
#: Each bundled n-D scenario and the K the tests compute it to.
STEPS = {"triple-integrator": 2, "integrator-pair": 2, "chain-5": 1}


def _text(name: str) -> str:
    return (ND / f"{name}.yaml").read_text(encoding="utf-8")


def _domain_of(name: str) -> SimpleNamespace:
    """What ``sample_states`` reads of a task: the domain's unit rows."""
    domain = load_scenario(ND / f"{name}.yaml").affine.domain
    return SimpleNamespace(domain=unit(domain.A, domain.b))


def test_every_nd_scenario_is_tested() -> None:
    assert sorted(p.stem for p in ND.glob("*.yaml")) == sorted(STEPS)
    dims = sorted(load_scenario(ND / f"{name}.yaml").affine.A.__len__() for name in STEPS)
    assert dims == [3, 4, 5]


@pytest.mark.parametrize("name", sorted(STEPS))
def test_float_and_exact_agree_on_the_nd_scenario(name, reach_of, problem_of) -> None:
    text = _text(name)
    f, e = reach_of(text, "float", STEPS[name]), reach_of(text, "exact", STEPS[name])
    assert f.K == e.K == STEPS[name]
    for Rf, Re in zip(f.R + f.P, e.R + e.P):
        assert Rf.volume() == pytest.approx(Re.volume(), rel=1e-9, abs=1e-9)
        assert not Rf.is_empty()
    X = sample_states(_domain_of(name), f.R, 400, seed=5)
    problem = problem_of(text, "float")
    far = boundary_distance(f.R + e.R + [problem.goal, problem.obstacle], X) > AGREEMENT_TOL
    X = X[far]
    assert min_steps(f.R, X).tolist() == min_steps(e.R, X).tolist()
    assert (min_steps(f.R, X) >= 1).sum() > 30


def _forward_search(scenario, q: np.ndarray, K: int) -> int | None:
    """The fewest steps (<= K) to G along sequences of U's corners and centre, or None."""
    a = scenario.affine
    A, B, c = (np.asarray(X, dtype=float) for X in (a.A, a.B, a.c))
    lo, hi = (np.array(v, dtype=float) for v in _control_box(a.controls))
    corners = np.array(np.meshgrid(*zip(lo, hi))).reshape(len(lo), -1).T
    controls = np.vstack([corners, (lo + hi) / 2])
    D = unit(a.domain.A, a.domain.b)
    G = [unit(g.A, g.b) for g in a.goal]
    O = [unit(o.A, o.b) for o in a.obstacles]

    def free(X):
        return np.minimum.reduce([margin(D, X), -union_margin(O, X), -union_margin(G, X)])

    if free(q[None, :])[0] <= NEAR:
        return None
    frontier = q[None, :]
    for k in range(1, K + 1):
        nxt = ((frontier @ A.T + c)[:, None, :] + (controls @ B.T)[None, :, :]).reshape(-1, len(q))
        if np.any(np.minimum(union_margin(G, nxt), margin(D, nxt)) > NEAR):
            return k
        frontier = nxt[free(nxt) > NEAR]
        if len(frontier) == 0:
            return None
    return None


def _control_box(controls) -> tuple[list[float], list[float]]:
    """The box U of a scenario given as ``{lower, upper}`` (its rows are +-e_i)."""
    A, b = np.asarray(controls.A, dtype=float), np.asarray(controls.b, dtype=float)
    m = A.shape[1]
    hi = [next(b[r] / A[r, i] for r in range(len(b)) if A[r, i] > 0) for i in range(m)]
    lo = [next(b[r] / A[r, i] for r in range(len(b)) if A[r, i] < 0) for i in range(m)]
    return lo, hi


@pytest.mark.parametrize("name", sorted(STEPS))
def test_forward_search_never_beats_the_nd_sets(name, reach_of) -> None:
    """A grid plan of k steps from q means q in R_k, and so min J_q <= k."""
    text, K = _text(name), STEPS[name]
    scenario = load_scenario(ND / f"{name}.yaml")
    sets = reach_of(text, "float", K)
    X = sample_states(_domain_of(name), sets.R, 40, seed=13)
    X = X[boundary_distance(sets.R, X) > NEAR]
    found = 0
    for q in X:
        k_grid = _forward_search(scenario, q, K)
        if k_grid is None:
            continue
        found += 1
        assert sets.R[k_grid].contains_points(q[None, :])[0], (q, k_grid)
        assert 1 <= min_steps(sets.R, q[None, :])[0] <= k_grid
    assert found >= 5
