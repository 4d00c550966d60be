"""Tests of navreach.geometry.pontryagin: Minkowski sums and the difference of a union.

Hand-computed cases (among them a union where eroding piece by piece is wrong), and a
property against an independent statement of the definition: z lies in ``S (-) W``
exactly when the translate ``z + W`` leaves nothing of itself outside S.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from navreach.geometry import EXACT, FLOAT, Polytope, Union, disjoint_union, minkowski_sum, pontryagin_difference, subtract

MODES = [FLOAT, EXACT]
by_mode = pytest.mark.parametrize("arith", MODES, ids=[m.name for m in MODES])

#: How close a float area must be to a hand value.
CLOSE = 1e-9

#: Sample points closer than this to a piece's boundary are not classified by the property.
CLEAR = 1e-6


def box(lo, hi, arith) -> Polytope:
    conv = (lambda v: Fraction(str(v))) if arith.exact else float
    return Polytope.from_box([conv(v) for v in lo], [conv(v) for v in hi], arith)


def area(pieces) -> float:
    return float(sum(p.volume() for p in pieces))


def same(pieces, expected, arith) -> bool:
    return Union(pieces, arith, 2).same_set(Union(expected, arith, 2))


@by_mode
def test_minkowski_sum_of_two_boxes_adds_their_sides(arith) -> None:
    B = box([0, 0], [1, 2], arith)
    W = box([-0.5, 0], [0.5, 0.25], arith)
    S = minkowski_sum(B, W.vertices)
    assert S is not None and S.same_set(box([-0.5, 0], [1.5, 2.25], arith))
    assert S.volume() == pytest.approx(2 * 2.25, abs=CLOSE)


@by_mode
def test_minkowski_sum_with_a_point_translates(arith) -> None:
    B = box([0, 0], [1, 1], arith)
    S = minkowski_sum(B, box([0.25, -1], [0.25, -1], arith).vertices)
    assert S is not None and S.same_set(box([0.25, -1], [1.25, 0], arith))


def test_minkowski_sum_in_three_dimensions_goes_through_cdd() -> None:
    cube = Polytope.from_box([0, 0, 0], [1, 1, 1], FLOAT)
    seg = Polytope.from_box([0, 0, -1], [0, 0, 1], FLOAT)
    S = minkowski_sum(cube, seg.vertices)
    assert S is not None and S.same_set(Polytope.from_box([0, 0, -1], [1, 1, 2], FLOAT))


@by_mode
def test_difference_of_a_box_shrinks_each_side(arith) -> None:
    S = [box([0, 0], [1, 1], arith)]
    W = box([-0.1, -0.2], [0.1, 0.2], arith)
    E = pontryagin_difference(S, W)
    assert same(E, [box([0.1, 0.2], [0.9, 0.8], arith)], arith)
    assert area(E) == pytest.approx(0.8 * 0.6, abs=CLOSE)


@by_mode
def test_difference_of_a_union_is_not_the_union_of_differences(arith) -> None:
    """Two unit squares side by side: piece by piece loses the states over the seam."""
    S = [box([0, 0], [1, 1], arith), box([1, 0], [2, 1], arith)]
    W = box([-0.3, -0.3], [0.3, 0.3], arith)
    E = pontryagin_difference(S, W)
    assert same(E, [box([0.3, 0.3], [1.7, 0.7], arith)], arith)
    assert area(E) == pytest.approx(1.4 * 0.4, abs=CLOSE)
    piecewise = [p for s in S for p in pontryagin_difference([s], W)]
    assert area(piecewise) == pytest.approx(2 * 0.4 * 0.4, abs=CLOSE)
    assert area(E) > area(piecewise) + 0.2


@by_mode
def test_difference_of_an_l_shape_keeps_its_corner(arith) -> None:
    """An L of three unit squares eroded by a box of half-width 0.25: an L of width 0.5."""
    S = [box([0, 0], [1, 1], arith), box([1, 0], [2, 1], arith), box([0, 1], [1, 2], arith)]
    W = box([-0.25, -0.25], [0.25, 0.25], arith)
    E = pontryagin_difference(S, W)
    expected = [box([0.25, 0.25], [1.75, 0.75], arith), box([0.25, 0.75], [0.75, 1.75], arith)]
    assert same(E, expected, arith)
    assert area(E) == pytest.approx(1.5 * 0.5 + 0.5 * 1.0, abs=CLOSE)


@by_mode
def test_difference_by_a_point_translates_backwards(arith) -> None:
    S = [box([0, 0], [1, 1], arith), box([1, 0], [2, 1], arith)]
    E = pontryagin_difference(S, box([0.5, 2], [0.5, 2], arith))
    assert same(E, [box([-0.5, -2], [1.5, -1], arith)], arith)


@by_mode
def test_difference_by_zero_is_the_set(arith) -> None:
    S = [box([0, 0], [1, 1], arith), box([1, 0], [2, 1], arith)]
    E = pontryagin_difference(S, box([0, 0], [0, 0], arith))
    assert same(E, S, arith)


@by_mode
def test_difference_by_a_segment_shrinks_one_axis(arith) -> None:
    S = [box([0, 0], [2, 1], arith)]
    E = pontryagin_difference(S, box([-0.5, 0], [0.5, 0], arith))
    assert same(E, [box([0.5, 0], [1.5, 1], arith)], arith)


@by_mode
def test_difference_by_a_set_wider_than_the_union_is_empty(arith) -> None:
    S = [box([0, 0], [1, 1], arith)]
    assert pontryagin_difference(S, box([-0.5, -0.1], [0.5, 0.1], arith)) == []
    assert pontryagin_difference([], box([0, 0], [0, 0], arith)) == []


def test_difference_of_a_triangle_by_a_triangle() -> None:
    """T (-) W for the triangles T = conv{0, 4e1, 4e2} and W = conv{0, e1, e2}: conv{0, 3e1, 3e2}."""
    T = Polytope.from_vertices([[0, 0], [4, 0], [0, 4]], EXACT)
    W = Polytope.from_vertices([[0, 0], [1, 0], [0, 1]], EXACT)
    E = pontryagin_difference([T], W)
    assert same(E, [Polytope.from_vertices([[0, 0], [3, 0], [0, 3]], EXACT)], EXACT)
    assert area(E) == 4.5


def test_difference_in_three_dimensions() -> None:
    S = [Polytope.from_box([0, 0, 0], [1, 1, 1], FLOAT), Polytope.from_box([1, 0, 0], [2, 1, 1], FLOAT)]
    W = Polytope.from_box([-0.1, -0.1, -0.1], [0.1, 0.1, 0.1], FLOAT)
    E = pontryagin_difference(S, W)
    assert sum(p.volume() for p in E) == pytest.approx(1.8 * 0.8 * 0.8, abs=1e-9)


def _random_union(rng: np.random.Generator, arith) -> list[Polytope]:
    """A union of a few overlapping boxes and a triangle, as interior-disjoint pieces."""
    polys = []
    for _ in range(4):
        lo = rng.uniform(0, 2, size=2).round(2)
        hi = lo + rng.uniform(0.3, 1.2, size=2).round(2)
        polys.append(box(lo, hi, arith))
    V = rng.uniform(0, 3, size=(3, 2)).round(2)
    conv = (lambda v: Fraction(str(v))) if arith.exact else float
    polys.append(Polytope.from_vertices([[conv(v) for v in row] for row in V], arith))
    return disjoint_union(polys)


def _classified(pieces: list[Polytope], X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whether each point is clearly inside some piece, and whether clearly outside all."""
    inside = np.zeros(len(X), dtype=bool)
    outside = np.ones(len(X), dtype=bool)
    for p in pieces:
        A, b = p.A.astype(np.float64), p.b.astype(np.float64)
        A_unit = A / np.linalg.norm(A, axis=1)[:, None]
        slack = ((b / np.linalg.norm(A, axis=1))[None, :] - X @ A_unit.T).min(axis=1)
        inside |= slack > CLEAR
        outside &= slack < -CLEAR
    return inside, outside


@pytest.mark.parametrize("seed", range(4))
@by_mode
def test_difference_matches_the_definition_on_sample_points(seed, arith) -> None:
    rng = np.random.default_rng(seed)
    S = _random_union(rng, arith)
    half = rng.uniform(0.02, 0.15, size=2).round(2)
    shift = rng.uniform(-0.05, 0.05, size=2).round(2)
    W = box(shift - half, shift + half, arith)
    E = pontryagin_difference(S, W)
    assert E, "the sample union is too thin for this W"
    # Half the points near E (where its boundary is), half anywhere around S.
    lo_e = np.min([p.box[0] for p in E], axis=0) - 0.3
    hi_e = np.max([p.box[1] for p in E], axis=0) + 0.3
    X = np.vstack([rng.uniform(lo_e, hi_e, size=(150, 2)), rng.uniform(-0.5, 3.5, size=(100, 2))]).round(3)
    inside, outside = _classified(E, X)
    assert inside.sum() > 10 and outside.sum() > 10
    lo, hi = (shift - half), (shift + half)
    for z, yes, no in zip(X, inside, outside):
        if not (yes or no):
            continue
        translate = box(z + lo, z + hi, arith)
        covered = not subtract([translate], S)
        assert covered == yes, (z, yes)
