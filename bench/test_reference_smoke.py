"""Quick hand-run check of bench/reference_polytope.py and bench/reference_cdd.py (not part
of the suite).

Run ``python bench/test_reference_smoke.py`` (or point pytest at this file).
"""

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import reference_polytope as ref  # noqa: E402


def _box(lo, hi):
    n = len(lo)
    H = np.vstack([np.eye(n), -np.eye(n)])
    return H, np.hstack([np.asarray(hi, float), -np.asarray(lo, float)])


def _areas(regions):
    return [ref.region_volume(r) for r in regions]


def test_integrator_with_unbounded_obstacle():
    # x+ = x + u, |u| <= 1, y fixed; goal [-1,1]^2, domain [-10,10] x [-1,1].
    A, B, c = np.eye(2), np.array([[1.0], [0.0]]), np.zeros(2)
    U, D, G = _box([-1], [1]), _box([-10, -1], [10, 1]), [_box([-1, -1], [1, 1])]
    out = ref.compute_reference(A, B, c, U, D, G, [], 2)
    assert np.allclose(_areas(out["R"]), [4, 4, 8])
    assert np.allclose(_areas(out["P"]), [4, 4, 4])
    # obstacle: the unbounded halfplane x >= 1.5 (must be clipped, not dropped)
    O = [(np.array([[-1.0, 0.0]]), np.array([-1.5]))]
    out = ref.compute_reference(A, B, c, U, D, G, O, 1)
    assert np.allclose(_areas(out["R"]), [4, 1 * 2 + 0.5 * 2])


def test_hopper_gap():
    A, B, c, U, D, G, O = ref.hopper_problem()
    out = ref.compute_reference(A, B, c, U, D, G, O, 2)
    # goal: s*xdot >= |x - 1.15| + 0.15 with xdot <= 1.5, a triangle
    s = math.sqrt(2 / 9.81 * (0.65 - 0.32))
    w = 1.5 * s - 0.15
    # R_1, R_2 areas cross-checked with an independent shapely computation
    assert np.allclose(_areas(out["R"]), [w * w / s, 0.2861, 0.452794], atol=1e-5)
    assert np.allclose(_areas(out["P"]), _areas(out["R"]), atol=1e-9)


def test_cdd_reference_integrator_and_triple_integrator():
    """bench/reference_cdd.py: hand-computed areas in the plane, navreach's volumes in 3-D."""
    import reference_cdd

    A, B, c = np.eye(2), np.array([[1.0], [0.0]]), np.zeros(2)
    U, D, G = _box([-1], [1]), _box([-10, -1], [10, 1]), [_box([-1, -1], [1, 1])]
    out = reference_cdd.compute_reference(A, B, c, U, D, G, [], 2)
    assert np.allclose([reference_cdd.union_volume(r) for r in out["R"]], [4, 4, 8])
    assert np.allclose([reference_cdd.union_volume(p) for p in out["P"]], [4, 4, 4])

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    import navreach

    scenario = navreach.load_scenario(Path(__file__).resolve().parents[1] / "scenarios" / "nd" / "triple-integrator.yaml")
    ours = navreach.compute_reach(scenario.with_max_steps(2), "float")
    a = scenario.affine
    pair = lambda h: (np.array(h.A, float), np.array(h.b, float))  # noqa: E731
    out = reference_cdd.compute_reference(a.A, a.B, a.c, pair(a.controls), pair(a.domain), [pair(g) for g in a.goal], [], 2)
    for theirs, mine in zip(out["R"] + out["P"], ours.R + ours.P):
        assert abs(reference_cdd.union_volume(theirs) - mine.volume()) < 1e-9 * (1 + mine.volume())



if __name__ == "__main__":
    test_integrator_with_unbounded_obstacle()
    test_hopper_gap()
    test_cdd_reference_integrator_and_triple_integrator()
    print("ok")
