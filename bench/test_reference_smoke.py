"""Quick hand-run check of bench/reference_polytope.py (not part of the suite).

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


if __name__ == "__main__":
    test_integrator_with_unbounded_obstacle()
    test_hopper_gap()
    print("ok")
