"""Tests of navreach.geometry: polytopes, unions of them and affine pre-images.

Hand-computed reference values, order-insensitive round trips (vertices -> halfspaces ->
vertices) and hypothesis properties of the region difference, in both arithmetic modes.
"""

from __future__ import annotations

import itertools
import json
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.optimize import linprog

from navreach.errors import GeometryError
from navreach.geometry import (
    EXACT,
    FLOAT,
    AffineSystem,
    Polytope,
    Union,
    difference,
    disjoint_union,
    enumeration,
    exact_retries,
    intersect_unions,
    keep_piece,
    linear_image,
    merge_new,
    merge_pieces,
    preimage,
    preimage_union,
    subtract,
    to_rational,
    try_merge,
    union,
)
from navreach.geometry.candidates import PieceTable, clearly_not_convex, facet_not_convex
from navreach.geometry.polytope import reduce_all
from navreach.tolerances import INTERIOR_TOL

MODES = [FLOAT, EXACT]
mode_ids = [m.name for m in MODES]
by_mode = pytest.mark.parametrize("arith", MODES, ids=mode_ids)

#: How close (in state units) a float result must be to a hand value.
CLOSE = 1e-9


# -- helpers -------------------------------------------------------------------------------


def point_set(V: np.ndarray, arith) -> set[tuple]:
    """The rows of *V* as a set: exact Fractions in exact mode, rounded floats otherwise."""
    if arith.exact:
        return {tuple(Fraction(v) for v in row) for row in V}
    return {tuple(round(float(v), 9) + 0.0 for v in row) for row in V}


def expected_set(points, arith) -> set[tuple]:
    return point_set(np.array([[Fraction(str(v)) for v in p] for p in points], dtype=object), arith)


def signed_area(V: np.ndarray) -> float:
    x, y = V[:, 0].astype(float), V[:, 1].astype(float)
    return float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0


def box(lo, hi, arith) -> Polytope:
    return Polytope.from_box(lo, hi, arith)


def unit_rows(P: Polytope) -> set[tuple]:
    """The rows ``a . x <= b`` of *P* scaled to unit ``|a|``, rounded, as a set."""
    A = P.A.astype(float)
    b = P.b.astype(float)
    norms = np.linalg.norm(A, axis=1)
    return {tuple(np.round(np.append(a / n, beta / n), 9) + 0.0) for a, beta, n in zip(A, b, norms)}


def chebyshev_center(P: Polytope) -> tuple[float, np.ndarray]:
    """Largest inscribed ball of *P*, by scipy's LP (independent of the engine's cdd LP)."""
    A = P.A.astype(float)
    b = P.b.astype(float)
    norms = np.linalg.norm(A, axis=1)
    n = A.shape[1]
    res = linprog(
        np.r_[np.zeros(n), -1.0],
        A_ub=np.c_[A, norms],
        b_ub=b,
        bounds=[(None, None)] * n + [(0, None)],
        method="highs",
    )
    assert res.status == 0
    return float(res.x[-1]), res.x[:n]


def min_slack(P: Polytope, x: np.ndarray) -> float:
    """``min_i (b_i - a_i x) / |a_i|``: positive exactly when *x* is in P's interior."""
    A = P.A.astype(float)
    b = P.b.astype(float)
    norms = np.linalg.norm(A, axis=1)
    return float(np.min((b - A @ np.asarray(x, dtype=float)) / norms))


def interior_disjoint(pieces: list[Polytope]) -> bool:
    return all(not P.intersect(Q).has_interior() for P, Q in itertools.combinations(pieces, 2))


def total_volume(pieces) -> float:
    return float(sum(p.volume() for p in pieces))


# -- hand values ---------------------------------------------------------------------------


@by_mode
def test_unit_square_vertices_are_its_corners_counter_clockwise(arith) -> None:
    P = box([0, 0], [1, 1], arith)
    V = P.vertices
    assert point_set(V, arith) == expected_set([(0, 0), (1, 0), (1, 1), (0, 1)], arith)
    assert len(V) == 4
    # A cyclic counter-clockwise order is the only order with signed area +1.
    assert signed_area(V) == pytest.approx(1.0, abs=1e-12)
    if arith.exact:
        assert all(isinstance(v, Fraction) for v in V.ravel())
        assert all(isinstance(v, Fraction) for v in P.A.ravel())


@by_mode
def test_triangle_area_from_vertices_and_from_halfspaces(arith) -> None:
    corners = [(0, 0), (4, 0), (1, 3)]
    from_v = Polytope.from_vertices(corners, arith)
    # By hand: y >= 0, y <= 3x (the edge (0,0)-(1,3)) and x + y <= 4 (the edge (4,0)-(1,3)).
    from_h = Polytope([[0, -1], [-3, 1], [1, 1]], [0, 0, 4], arith)
    for P in (from_v, from_h):
        assert P.volume() == pytest.approx(6.0, abs=1e-12)
        assert point_set(P.vertices, arith) == expected_set(corners, arith)
        assert signed_area(P.vertices) > 0
    assert from_v.same_set(from_h)


@by_mode
def test_simplex_volume_in_three_dimensions(arith) -> None:
    corners = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    P = Polytope.from_vertices(corners, arith)
    assert P.volume() == pytest.approx(1.0 / 6.0, abs=1e-12)
    assert point_set(Polytope(P.A, P.b, arith).vertices, arith) == expected_set(corners, arith)


HULLS = {
    "triangle": ([(0, 0), (4, 0), (1, 3)], []),
    "hexagon": ([(2, 0), (1, 1.5), (-1, 1.5), (-2, 0), (-1, -1.5), (1, -1.5)], [(0, 0), (0.5, 0.5)]),
    "rational-pentagon": ([(0, 0), (0.75, -0.25), (1.5, 0.5), (0.5, 1.25), (-0.25, 0.5)], [(0.5, 0.5)]),
    "thin-quad": ([(0, 0), (3, 0.125), (3, 0.25), (0, 0.125)], [(1.5, 0.125)]),
}


@by_mode
@pytest.mark.parametrize("name", sorted(HULLS))
def test_round_trip_vertices_halfspaces_vertices_is_order_insensitive(arith, name: str) -> None:
    corners, inner = HULLS[name]
    rng = np.random.default_rng(7)
    given_pts = corners + inner + corners[:2]  # interior and repeated points are not vertices
    order = rng.permutation(len(given_pts))
    P = Polytope.from_vertices([given_pts[i] for i in order], arith)
    again = Polytope(P.A, P.b, arith)  # halfspaces only, vertices enumerated afresh
    assert point_set(again.vertices, arith) == expected_set(corners, arith)
    assert len(again.vertices) == len(corners)
    assert signed_area(again.vertices) > 0
    # and back: the facets of the hull are the facets of the re-enumerated polytope
    assert unit_rows(P.reduced()) == unit_rows(Polytope.from_vertices(again.vertices, arith).reduced())
    assert len(P.reduced().b) == len(corners)


@by_mode
def test_round_trip_halfspaces_vertices_halfspaces_keeps_the_facets(arith) -> None:
    # The rational pentagon as halfspaces, rows shuffled and scaled by positive numbers.
    P = Polytope.from_vertices(HULLS["rational-pentagon"][0], arith)
    rows = list(zip(P.A.tolist(), P.b.tolist()))
    rng = np.random.default_rng(3)
    scaled = [([3 * v for v in a], 3 * beta) if i % 2 else (a, beta) for i, (a, beta) in enumerate(rows)]
    shuffled = [scaled[i] for i in rng.permutation(len(scaled))]
    Q = Polytope([a for a, _ in shuffled], [beta for _, beta in shuffled], arith)
    R = Polytope.from_vertices(Q.vertices, arith)
    assert unit_rows(R) == unit_rows(P)


@by_mode
def test_reduced_drops_a_redundant_a_touching_and_duplicate_rows(arith) -> None:
    A = [
        [1, 0],  # x <= 1
        [-1, 0],  # x >= 0
        [0, 1],  # y <= 1
        [0, -1],  # y >= 0
        [1, 1],  # x + y <= 5: redundant
        [1, 1],  # x + y <= 2: touches the square at the corner (1, 1) only
        [2, 0],  # 2x <= 2: a scaled duplicate of x <= 1
        [0, 1],  # y <= 1 again
    ]
    b = [1, 0, 1, 0, 5, 2, 2, 1]
    P = Polytope(A, b, arith)
    R = P.reduced()
    assert len(R.b) == 4
    assert R.same_set(P) and R.same_set(box([0, 0], [1, 1], arith))
    assert unit_rows(R) == {(1.0, 0.0, 1.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 1.0), (0.0, -1.0, 0.0)}


@by_mode
@pytest.mark.parametrize("where", ["first", "last"])
def test_reduced_drops_a_trivial_zero_row(arith, where: str) -> None:
    """``0 x <= 0`` holds everywhere; it is no facet.  Pre-images under a singular A
    produce such rows (a row of H with ``H A = 0``)."""
    square_A = [[1, 0], [-1, 0], [0, 1], [0, -1]]
    square_b = [1, 0, 1, 0]
    if where == "first":
        A, b = [[0, 0]] + square_A, [0] + square_b
    else:
        A, b = square_A + [[0, 0]], square_b + [0]
    R = Polytope(A, b, arith).reduced()
    assert not R.contains_points([[5.0, 5.0]])[0]
    assert len(R.b) == 4
    assert unit_rows(R) == {(1.0, 0.0, 1.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 1.0), (0.0, -1.0, 0.0)}


@by_mode
def test_has_interior_is_false_for_a_segment_a_point_and_empty_sets(arith) -> None:
    assert not box([0, 0], [1, 0], arith).has_interior()  # the segment [0,1] x [0,0]
    assert not box([0.5, 0.5], [0.5, 0.5], arith).has_interior()  # a point
    assert not Polytope([[1, 0], [-1, 0], [0, 1], [0, -1]], [0, -1, 1, 0], arith).has_interior()  # x<=0, x>=1
    assert not box([0, 0], [1, 1], arith).intersect(box([2, 2], [3, 3], arith)).has_interior()
    assert box([0, 0], [1, 1], arith).has_interior()


@pytest.mark.parametrize("arith", [FLOAT, EXACT], ids=["float", "exact"])
def test_sliver_rule_is_the_same_in_both_modes(arith) -> None:
    """The documented rule: a piece counts when its largest inscribed axis-aligned square has
    a half-side above INTERIOR_TOL, in both modes.  A box 1e-12 wide is no set in either;
    exact mode decides the threshold itself exactly."""
    assert not box([0, 0], [1e-12, 1], arith).has_interior()
    assert keep_piece(box([0, 0], [1e-12, 1], arith)) is None
    exactly_at = Fraction(2) * to_rational(INTERIOR_TOL)
    assert not box([0, 0], [exactly_at, 1], EXACT).has_interior()
    assert box([0, 0], [exactly_at * (1 + Fraction(1, 10**6)), 1], EXACT).has_interior()
    assert keep_piece(box([0, 0], [4 * INTERIOR_TOL, 1], arith)) is not None


def test_has_interior_float_threshold_is_the_inscribed_radius() -> None:
    # radius = width / 2: above INTERIOR_TOL counts, below does not
    assert box([0, 0], [4 * INTERIOR_TOL, 1], FLOAT).has_interior()
    assert not box([0, 0], [INTERIOR_TOL, 1], FLOAT).has_interior()
    # a thin triangle: inradius well below the tolerance although it is 10 long
    assert not Polytope.from_vertices([(0, 0), (10, 0), (5, 1e-10)], EXACT).to(FLOAT).has_interior()


def thin_box(width: float) -> tuple[Polytope, float, float]:
    """[0, width] x [0, 1]: inscribed radius (and largest inscribed square's half-side)
    width / 2, area width."""
    return box([0, 0], [width, 1], FLOAT), width / 2, width


def thin_triangle(h: float) -> tuple[Polytope, float, float]:
    """(0, 0), (1, 0), (1/2, h) by hand: inradius 2A/L = h / (1 + sqrt(1 + 4 h^2)), area h/2."""
    P = Polytope([[0, -1], [-h, 0.5], [h, 0.5]], [0, 0, h], FLOAT)
    return P, h / (1 + math.sqrt(1 + 4 * h * h)), h / 2


TOL = INTERIOR_TOL


@pytest.mark.parametrize(
    "shape",
    [
        pytest.param(thin_box(1.0 * TOL), id="box-radius-0.5tol"),
        pytest.param(thin_box(1.9 * TOL), id="box-radius-0.95tol"),
        pytest.param(thin_box(2.2 * TOL), id="box-radius-1.1tol"),
        pytest.param(thin_box(4.0 * TOL), id="box-radius-2tol"),
        pytest.param(thin_box(100 * TOL), id="box-radius-50tol"),
        # triangles far from the threshold: the inscribed square's half-side is between
        # radius / sqrt(2) and radius, so both ways of measuring agree
        pytest.param(thin_triangle(0.6 * TOL), id="triangle-radius-0.3tol"),
        pytest.param(thin_triangle(40 * TOL), id="triangle-radius-20tol"),
    ],
)
def test_float_sliver_rule_is_the_same_whatever_is_known(shape) -> None:
    """A piece is a set when its inscribed radius exceeds INTERIOR_TOL, whether or not its
    vertices were enumerated before, and keep_piece keeps exactly those, with their area.

    (With INTERIOR_TOL = 1e-9 this failed: cdd's float vertex enumeration merges vertices
    closer than about 1e-7, and its Chebyshev LP returns 0 for inradii of 1e-8.)"""
    P, radius, area = shape
    expected = radius > INTERIOR_TOL
    fresh = Polytope(P.A, P.b, FLOAT)
    assert fresh.has_interior() == expected
    known = Polytope(P.A, P.b, FLOAT)
    known.vertices  # enumerate first
    assert known.has_interior() == expected
    kept = keep_piece(Polytope(P.A, P.b, FLOAT))
    assert (kept is not None) == expected
    if kept is not None:
        assert kept.volume() == pytest.approx(area, rel=1e-6)


def strip_preimage(width: float, arith) -> Polytope | None:
    """q+ = q + (u, 0), u in [-1, 1], target [11 - w, 12 - w] x [-1, 1]: the pre-image
    starts at x = 10 - w, so within D = [-10, 10]^2 it is a strip *width* wide."""
    f = AffineSystem([[1, 0], [0, 1]], [[1], [0]], [0, 0], arith)
    x0 = 11 - width
    return preimage(box([x0, -1], [x0 + 1, 1], arith), f, box([-1], [1], arith), box([-10, -10], [10, 10], arith))


@by_mode
def test_preimage_that_overlaps_the_domain_by_a_thin_strip(arith) -> None:
    width = 20 * INTERIOR_TOL
    pre = strip_preimage(width, arith)
    assert pre is not None
    assert pre.volume() == pytest.approx(2 * width, rel=1e-6)
    assert pre.contains_points([[10 - width / 2, 0.0], [10 - 2 * width, 0.0]]).tolist() == [True, False]


def test_preimage_that_overlaps_the_domain_by_a_sliver_is_none_in_float() -> None:
    assert strip_preimage(INTERIOR_TOL, FLOAT) is None


@by_mode
@pytest.mark.parametrize("M", [[[1, 2], [0, 1]], [[0, 1], [1, 0]], [[2, 1], [1, 1]]], ids=["shear", "swap", "general"])
def test_linear_image_is_the_polytope_of_the_mapped_vertices(arith, M) -> None:
    """The image's rows and vertices agree with the hull of the mapped vertices (cdd), it
    is reduced, counter-clockwise, and a reflection (the swap) keeps it so."""
    P = Polytope([[1, 0], [0, 1], [-1, -1], [1, 1]], [1, 2, 1, 10], arith)  # a redundant last row
    Mq = np.array([[Fraction(v) for v in row] for row in M], dtype=object)
    M_inv = np.array([[Fraction(v) for v in row] for row in np.linalg.inv(np.array(M, dtype=float)).round(12).tolist()], dtype=object)
    if not arith.exact:
        Mq, M_inv = Mq.astype(float), M_inv.astype(float)
    image = linear_image(P, Mq, M_inv)
    mapped = P.vertices.dot(Mq.T)
    hull = Polytope.from_vertices(mapped, arith)
    assert point_set(image.vertices, arith) == point_set(hull.vertices, arith)
    assert image.reduced() is image and len(image.b) == len(P.reduced().b) == 3
    assert signed_area(image.vertices) > 0
    assert image.volume() == pytest.approx(abs(float(np.linalg.det(np.array(M, dtype=float)))) * P.volume(), rel=1e-12)
    # The rows describe the mapped set: the image's vertices enumerated from them alone.
    fresh = Polytope(image.A, image.b, arith)
    assert point_set(fresh.vertices, arith) == point_set(image.vertices, arith)


@by_mode
def test_unbounded_polyhedron_has_no_vertex_list(arith) -> None:
    half_plane = Polytope([[1, 0]], [1], arith)
    assert half_plane.has_interior()
    with pytest.raises(GeometryError):
        half_plane.vertices


@by_mode
def test_intersection_of_two_squares(arith) -> None:
    P, Q = box([0, 0], [2, 2], arith), box([1, 1], [3, 3], arith)
    I = P.intersect(Q)
    assert point_set(I.vertices, arith) == expected_set([(1, 1), (2, 1), (2, 2), (1, 2)], arith)
    assert I.volume() == pytest.approx(1.0, abs=1e-12)
    assert I.same_set(box([1, 1], [2, 2], arith))
    assert P.contains(I) and Q.contains(I) and not I.contains(P)
    touching = box([0, 0], [1, 1], arith).intersect(box([1, 0], [2, 1], arith))
    assert not touching.has_interior()


@by_mode
def test_contains_points_is_closed(arith) -> None:
    P = box([0, 0], [1, 1], arith)
    pts = [[0, 0], [1, 0.5], [0.5, 0.5], [1.5, 0.5], [0.5, -1e-6]]
    assert P.contains_points(pts).tolist() == [True, True, True, False, False]


@by_mode
def test_difference_of_a_square_and_a_concentric_smaller_square(arith) -> None:
    P, Q = box([0, 0], [1, 1], arith), box([0.25, 0.25], [0.75, 0.75], arith)
    pieces = difference(P, Q)
    assert total_volume(pieces) == pytest.approx(1 - 0.25, abs=1e-12)
    assert all(p.has_interior() for p in pieces)
    assert interior_disjoint(pieces)
    assert not any(p.contains_points([[0.5, 0.5]])[0] for p in pieces)
    assert all(P.contains(p) for p in pieces)
    assert all(not p.intersect(Q).has_interior() for p in pieces)
    # the pieces and Q cover P
    g = np.linspace(0.01, 0.99, 15)
    grid = np.array([(x, y) for x in g for y in g])
    covered = Q.contains_points(grid)
    for p in pieces:
        covered |= p.contains_points(grid)
    assert covered.all()


@by_mode
def test_difference_with_a_disjoint_or_touching_set_is_the_set(arith) -> None:
    P = box([0, 0], [1, 1], arith)
    for Q in (box([2, 2], [3, 3], arith), box([1, 0], [2, 1], arith), box([0.5, 1], [0.7, 2], arith)):
        pieces = difference(P, Q)
        assert len(pieces) == 1 and pieces[0].same_set(P)


@by_mode
def test_difference_with_a_superset_is_empty(arith) -> None:
    P = box([0, 0], [1, 1], arith)
    assert difference(P, box([-1, -1], [2, 2], arith)) == []
    assert difference(P, box([0, 0], [1, 1], arith)) == []
    assert subtract([P], [box([0, 0], [0.5, 1], arith), box([0.5, 0], [1, 1], arith)]) == []


@by_mode
def test_two_halves_of_a_square_merge_into_the_square(arith) -> None:
    left, right = box([0, 0], [0.5, 1], arith), box([0.5, 0], [1, 1], arith)
    square = box([0, 0], [1, 1], arith)
    for disjoint in (True, False):
        merged = merge_pieces([left, right], disjoint=disjoint)
        assert len(merged) == 1 and merged[0].same_set(square)
    joined = try_merge(left, right)
    assert joined is not None and joined.same_set(square)
    assert len(joined.b) == 4


@by_mode
def test_try_merge_refuses_non_convex_and_separate_pairs(arith) -> None:
    P = box([0, 0], [1, 1], arith)
    assert try_merge(P, box([1, 0], [2, 2], arith)) is None  # an L: not convex
    assert try_merge(P, box([2, 0], [3, 1], arith)) is None  # apart
    assert try_merge(P, box([1, 1], [2, 2], arith)) is None  # corner to corner


@by_mode
def test_merging_an_l_shape_keeps_at_most_two_pieces_and_the_area(arith) -> None:
    squares = [box([0, 0], [1, 1], arith), box([1, 0], [2, 1], arith), box([0, 1], [1, 2], arith)]
    merged = merge_pieces(list(squares))
    assert 1 <= len(merged) <= 2
    assert total_volume(merged) == pytest.approx(3.0, abs=1e-12)
    assert interior_disjoint(merged)
    assert Union(merged, arith).same_set(Union(squares, arith))
    assert not Union(merged, arith).contains_points([[1.5, 1.5]])[0]


@by_mode
def test_disjoint_union_of_overlapping_squares(arith) -> None:
    P, Q = box([0, 0], [2, 2], arith), box([1, 1], [3, 3], arith)
    pieces = disjoint_union([P, Q])
    assert interior_disjoint(pieces)
    assert total_volume(pieces) == pytest.approx(4 + 4 - 1, abs=1e-12)
    assert Union(pieces, arith).same_set(Union([P, Q], arith))
    both = Union(pieces, arith)
    assert both.contains_points([[0.5, 0.5], [2.5, 2.5], [1.5, 1.5], [0.5, 2.5]]).tolist() == [True, True, True, False]


@by_mode
def test_union_set_operations_by_hand(arith) -> None:
    two = Union([box([0, 0], [1, 1], arith), box([1, 0], [2, 1], arith)], arith)  # [0,2] x [0,1]
    other = Union([box([1, 0], [3, 1], arith)], arith)  # [1,3] x [0,1]
    assert two.volume() == pytest.approx(2.0, abs=1e-12)
    assert two.difference(other).same_set(Union([box([0, 0], [1, 1], arith)], arith))
    assert two.intersect(other).same_set(Union([box([1, 0], [2, 1], arith)], arith))
    assert two.intersect(other).volume() == pytest.approx(1.0, abs=1e-12)
    assert Union([box([0.2, 0.2], [1.8, 0.8], arith)], arith).issubset(two)
    assert not other.issubset(two)
    assert two.same_set(Union([box([0, 0], [2, 1], arith)], arith))
    assert not two.same_set(other)
    empty = Union([], arith, 2)
    assert empty.is_empty() and empty.volume() == 0.0 and empty.issubset(two)
    assert not empty.contains_points([[0.5, 0.5]])[0]
    assert two.difference(Union([box([-1, -1], [4, 4], arith)], arith)).is_empty()
    pieces = intersect_unions(two.pieces, other.pieces)
    assert total_volume(pieces) == pytest.approx(1.0, abs=1e-12)


def test_modes_convert_both_ways() -> None:
    P = Polytope.from_vertices(HULLS["hexagon"][0], FLOAT)
    E = P.to(EXACT)
    assert E.arith == EXACT and all(isinstance(v, Fraction) for v in E.b)
    assert E.volume() == pytest.approx(P.volume(), abs=1e-12)
    assert E.to(FLOAT).same_set(P)
    assert P.to(FLOAT) is P


@by_mode
def test_affine_step_by_hand(arith) -> None:
    f = AffineSystem([[1, 1], [0, 1]], [[0.5], [1]], [0.1, -0.2], arith)
    out = f.step(arith.array([1, 2]), arith.array([3]))
    assert [float(v) for v in out] == pytest.approx([4.6, 4.8], abs=1e-12)
    if arith.exact:
        assert list(out) == [Fraction(23, 5), Fraction(24, 5)]
    rows = f.step(arith.array([[1, 2], [0, 0]]), arith.array([[3], [0]]))
    assert np.asarray(rows, dtype=float) == pytest.approx(np.array([[4.6, 4.8], [0.1, -0.2]]), abs=1e-12)


# -- pre-images against a hand-derived interval --------------------------------------------


def hand_control_interval(x: np.ndarray, v: np.ndarray, c: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """``{u in [-1, 1] : A q + B u + c in [0,1]^2}`` for A = [[1,1],[0,1]], B = [[0.5],[1]].

    With ``x+ = x + v + u/2 + c1`` and ``v+ = v + u + c2`` the four rows of the target read
    ``u <= 2 (1 - x - v - c1)``, ``u >= -2 (x + v + c1)``, ``u <= 1 - v - c2`` and
    ``u >= -v - c2``.  Returns the interval ends (lo, hi); it is empty when lo > hi.
    """
    c1, c2 = c
    lo = np.maximum.reduce([np.full_like(x, -1.0), -2 * (x + v + c1), -v - c2])
    hi = np.minimum.reduce([np.full_like(x, 1.0), 2 * (1 - x - v - c1), 1 - v - c2])
    return lo, hi


DOUBLE_INTEGRATOR = ([[1, 1], [0, 1]], [[0.5], [1]])


@pytest.mark.parametrize("c", [(0.0, 0.0), (0.25, -0.1)], ids=["c=0", "c=(0.25,-0.1)"])
@by_mode
def test_preimage_matches_the_hand_interval_on_a_grid(arith, c) -> None:
    A, B = DOUBLE_INTEGRATOR
    f = AffineSystem(A, B, list(c), arith)
    U = box([-1], [1], arith)
    target = box([0, 0], [1, 1], arith)
    domain = box([-10, -10], [10, 10], arith)
    pre = preimage(target, f, U, domain)
    assert pre is not None
    g1, g2 = np.linspace(-3, 3, 49), np.linspace(-2.5, 2.5, 41)
    X = np.array([(x, v) for x in g1 for v in g2])
    lo, hi = hand_control_interval(X[:, 0], X[:, 1], c)
    far = np.abs(hi - lo) > 1e-7  # the interval length is the distance to the boundary in u
    expected = (lo <= hi)[far]
    assert expected.sum() > 100 and (~expected).sum() > 100
    assert pre.contains_points(X[far]).tolist() == expected.tolist()
    if c == (0.0, 0.0):
        # By hand, in (s, v) = (x + v, v): -1/2 <= s <= 3/2, -1 <= v <= 2, 2s - 2 <= v <= 1 + 2s.
        assert pre.volume() == pytest.approx(4.0, abs=1e-9)


def test_preimage_exact_and_float_agree() -> None:
    A, B = DOUBLE_INTEGRATOR
    pres = {}
    for arith in MODES:
        f = AffineSystem(A, B, [0.25, -0.1], arith)
        pres[arith.name] = preimage(box([0, 0], [1, 1], arith), f, box([-1], [1], arith), box([-10, -10], [10, 10], arith))
    assert pres["float"].same_set(pres["exact"].to(FLOAT))
    assert pres["float"].volume() == pytest.approx(pres["exact"].volume(), abs=1e-9)


@by_mode
def test_preimage_outside_the_domain_is_none(arith) -> None:
    A, B = DOUBLE_INTEGRATOR
    f = AffineSystem(A, B, [0, 0], arith)
    assert preimage(box([0, 0], [1, 1], arith), f, box([-1], [1], arith), box([50, 50], [60, 60], arith)) is None


@by_mode
def test_preimage_under_a_singular_map_matches_the_hand_set(arith) -> None:
    """``x+ = x + u``, ``v+ = 0``: Pre([0,1]^2) = {-1 <= x <= 2} (any v) within D.

    The Minkowski-sum row ``-v+ <= 0`` pulls back to the trivial row ``0 q <= 0``."""
    f = AffineSystem([[1, 0], [0, 0]], [[1], [0]], [0, 0], arith)
    pre = preimage(box([0, 0], [1, 1], arith), f, box([-1], [1], arith), box([-5, -5], [5, 5], arith))
    assert pre is not None
    assert pre.volume() == pytest.approx(3 * 10, abs=1e-9)
    g = np.linspace(-4.9, 4.9, 50)
    X = np.array([(x, v) for x in g for v in g])
    assert pre.contains_points(X).tolist() == ((X[:, 0] >= -1) & (X[:, 0] <= 2)).tolist()




@pytest.mark.parametrize("arith", [FLOAT, EXACT], ids=["float", "exact"])
def test_preimage_under_a_rank_one_map_computed_in_floating_point(arith) -> None:
    """A = [[0.1, 0.7], [3 * 0.1, 3 * 0.7]] (the second row three times the first, in
    floating point) and B = [[0.3], [0.9]]: with s = 0.1 q1 + 0.7 q2 the next state is
    (t, 3 t) with t = s + 0.3 u, which is in [0, 1]^2 iff 0 <= t <= 1/3.  Some u in [-1, 1]
    does it iff -0.3 <= s <= 1/3 + 0.3: a strip of area 40/3 within D = [-5, 5]^2."""
    f = AffineSystem([[0.1, 0.7], [3 * 0.1, 3 * 0.7]], [[0.3], [0.9]], [0, 0], arith)
    pre = preimage(box([0, 0], [1, 1], arith), f, box([-1], [1], arith), box([-5, -5], [5, 5], arith))
    assert pre is not None
    assert pre.volume() == pytest.approx(40 / 3, abs=1e-6)
    g = np.linspace(-4.9, 4.9, 41)
    X = np.array([(x, v) for x in g for v in g])
    s = 0.1 * X[:, 0] + 0.7 * X[:, 1]
    far = (np.abs(s + 0.3) > 1e-6) & (np.abs(s - (1 / 3 + 0.3)) > 1e-6)
    assert pre.contains_points(X[far]).tolist() == ((s >= -0.3) & (s <= 1 / 3 + 0.3))[far].tolist()


@by_mode
def test_preimage_union_of_overlapping_targets(arith) -> None:
    A, B = DOUBLE_INTEGRATOR
    f = AffineSystem(A, B, [0, 0], arith)
    U, D = box([-1], [1], arith), box([-10, -10], [10, 10], arith)
    targets = [box([0, 0], [1, 1], arith), box([0.5, 0.5], [1.5, 1.5], arith)]
    pieces = preimage_union(targets, f, U, D)
    assert interior_disjoint(pieces)
    singles = [preimage(t, f, U, D) for t in targets]
    assert Union(pieces, arith).same_set(Union(disjoint_union(singles), arith))
    g = np.linspace(-3, 3, 31)
    X = np.array([(x, v) for x in g for v in g])
    lo0, hi0 = hand_control_interval(X[:, 0], X[:, 1], (0.0, 0.0))
    lo1, hi1 = hand_control_interval(X[:, 0], X[:, 1], (-0.5, -0.5))  # the shifted target
    far = (np.abs(hi0 - lo0) > 1e-7) & (np.abs(hi1 - lo1) > 1e-7)
    expected = ((lo0 <= hi0) | (lo1 <= hi1))[far]
    assert Union(pieces, arith).contains_points(X[far]).tolist() == expected.tolist()


# -- properties ----------------------------------------------------------------------------

quarter = st.integers(-12, 12).map(lambda i: i / 4)


@st.composite
def boxes(draw) -> list[tuple[float, float]]:
    x0, y0 = draw(quarter), draw(quarter)
    w, h = draw(st.integers(1, 12)) / 4, draw(st.integers(1, 12)) / 4
    return [(x0, y0), (x0 + w, y0), (x0 + w, y0 + h), (x0, y0 + h)]


@st.composite
def triangles(draw) -> list[tuple[float, float]]:
    pts = [(draw(quarter), draw(quarter)) for _ in range(3)]
    (ax, ay), (bx, by), (cx, cy) = pts
    cross = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    if abs(cross) < 0.25:
        pts = [(ax, ay), (ax + 1.5, ay), (ax, ay + 1.0)]
    return pts


def hull_area(pts) -> float:
    """Area of the convex hull of *pts* (monotone chain), 0 when they are collinear."""
    pts = sorted(set(pts))
    if len(pts) < 3:
        return 0.0

    def half(points):
        out: list[tuple[float, float]] = []
        for p in points:
            while len(out) >= 2 and (out[-1][0] - out[-2][0]) * (p[1] - out[-2][1]) - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0]) <= 0:
                out.pop()
            out.append(p)
        return out

    ring = half(pts)[:-1] + half(pts[::-1])[:-1]
    return abs(signed_area(np.array(ring, dtype=float)))


#: Hulls of a few points on a 1/25 grid: general edge directions, rational vertices.
hulls = st.lists(
    st.tuples(st.integers(-75, 75).map(lambda i: i / 25), st.integers(-75, 75).map(lambda i: i / 25)),
    min_size=3,
    max_size=6,
).filter(lambda pts: hull_area(pts) > 0.05)

polygons = st.one_of(boxes(), triangles())
any_polygons = st.one_of(boxes(), triangles(), hulls)


def intersection_volume(P: Polytope, Q: Polytope) -> float:
    piece = keep_piece(P.intersect(Q))
    return 0.0 if piece is None else piece.volume()


@given(any_polygons, any_polygons, st.sampled_from(MODES))
def test_difference_and_intersection_split_the_volume(p, q, arith) -> None:
    P, Q = Polytope.from_vertices(p, arith), Polytope.from_vertices(q, arith)
    pieces = difference(P, Q)
    assert abs(total_volume(pieces) + intersection_volume(P, Q) - P.volume()) <= 1e-9


@given(any_polygons, any_polygons, st.sampled_from(MODES))
def test_difference_pieces_lie_in_p_and_avoid_q_interior(p, q, arith) -> None:
    P, Q = Polytope.from_vertices(p, arith), Polytope.from_vertices(q, arith)
    pieces = difference(P, Q)
    assert interior_disjoint(pieces)
    rng = np.random.default_rng(0)
    for piece in pieces:
        assert P.contains(piece)
        radius, center = chebyshev_center(piece)
        assert radius > 1e-7  # grid inputs make no slivers
        assert min_slack(Q, center) <= 1e-9  # not in Q's interior
        # random convex combinations of the vertices
        V = piece.vertices.astype(float)
        W = rng.dirichlet(np.ones(len(V)), size=20)
        for x in W @ V:
            assert min_slack(Q, x) <= 1e-9


@given(any_polygons, any_polygons)
def test_exact_and_float_differences_have_the_same_volumes(p, q) -> None:
    vols = {}
    for arith in MODES:
        P, Q = Polytope.from_vertices(p, arith), Polytope.from_vertices(q, arith)
        vols[arith.name] = (total_volume(difference(P, Q)), intersection_volume(P, Q), P.volume())
    assert vols["float"] == pytest.approx(vols["exact"], abs=1e-9)


@given(any_polygons, any_polygons, st.sampled_from(MODES))
def test_disjoint_union_and_merge_follow_inclusion_exclusion(p, q, arith) -> None:
    P, Q = Polytope.from_vertices(p, arith), Polytope.from_vertices(q, arith)
    expected = P.volume() + Q.volume() - intersection_volume(P, Q)
    pieces = disjoint_union([P, Q])
    assert interior_disjoint(pieces)
    assert abs(total_volume(pieces) - expected) <= 1e-9
    merged = merge_pieces(pieces)
    assert len(merged) <= len(pieces)
    assert abs(total_volume(merged) - expected) <= 1e-9
    assert Union(merged, arith).same_set(Union(pieces, arith))
    joined = try_merge(P, Q)
    if joined is not None:  # only when P u Q is convex
        assert abs(joined.volume() - expected) <= 1e-9
        assert joined.contains(P) and joined.contains(Q)


@given(any_polygons, any_polygons, st.sampled_from(MODES))
def test_intersection_is_the_same_with_or_without_known_vertices(p, q, arith) -> None:
    P, Q = Polytope.from_vertices(p, arith), Polytope.from_vertices(q, arith)
    P.vertices  # known vertices: the intersection may clip them
    clipped = P.intersect(Q)
    enumerated = Polytope(np.vstack([P.A, Q.A]), np.concatenate([P.b, Q.b]), arith)
    assert clipped.has_interior() == enumerated.has_interior()
    assert abs(clipped.volume() - enumerated.volume()) <= 1e-9
    if enumerated.has_interior():
        assert point_set(clipped.reduced().vertices, arith) == point_set(enumerated.reduced().vertices, arith)
        assert unit_rows(clipped.reduced()) == unit_rows(enumerated.reduced())


def test_equal_polytopes_hash_alike(arith) -> None:
    p = Polytope.from_box([0, 0], [1, 1], arith)
    q = Polytope(p.A.copy(), p.b.copy(), arith)
    assert p == q and hash(p) == hash(q) and len({p, q}) == 1
    r = Polytope.from_box([0, 0], [2, 2], arith)
    assert r != p and len({p, q, r}) == 2


# -- merging that scales -------------------------------------------------------------------


def cube(lo, hi, arith) -> Polytope:
    return Polytope.from_box(lo, hi, arith)


@by_mode
def test_the_merge_screen_refuses_clear_non_convex_pairs_only(arith) -> None:
    P = box([0, 0], [1, 1], arith)
    assert clearly_not_convex(P, box([1, 0], [2, 2], arith))  # an L
    assert clearly_not_convex(P, box([1, 1], [2, 2], arith))  # corner to corner
    assert not clearly_not_convex(P, box([1, 0], [2, 1], arith))  # two halves of a rectangle
    assert not clearly_not_convex(P, box([0.5, 0], [2, 1], arith))  # overlapping, convex union
    # A step far below the screen's margin: a nearly convex pair is left to try_merge.
    assert not clearly_not_convex(P, box([1, 0], [2, 1 + 10 * INTERIOR_TOL], arith))
    # In three dimensions: two halves of a box, and an L.
    C = cube([0, 0, 0], [1, 1, 1], arith)
    assert not clearly_not_convex(C, cube([1, 0, 0], [2, 1, 1], arith))
    assert clearly_not_convex(C, cube([1, 0, 0], [2, 2, 1], arith))


def _merge_without_screen(P: Polytope, Q: Polytope, disjoint: bool, monkeypatch: pytest.MonkeyPatch) -> Polytope | None:
    with monkeypatch.context() as patch:
        patch.setattr(union, "clearly_not_convex", lambda P, Q: False)
        return try_merge(P, Q, disjoint)


#: Gaps and steps between two halves of a polygon, from none through slivers to clear ones.
offsets = st.sampled_from([0.0, 1e-9, 1e-7, 1e-6, 3e-6, 1e-5, 1e-3, 0.1])


def _unless_cdd_gives_up(check) -> None:
    """Run *check*; an example on which float cdd gives up ("Numerical inconsistency", a
    known failure of the engine that the scaling issue's retry in exact arithmetic is for,
    not of the merge screen these properties test) decides nothing and is discarded."""
    try:
        check()
    except RuntimeError as exc:
        if "Numerical inconsistency" not in str(exc):
            raise
        assume(False)  # this example cannot decide the property


@given(any_polygons, any_polygons, st.sampled_from(MODES))
def test_the_merge_screen_never_refuses_a_pair_that_merges(p, q, arith) -> None:
    def check() -> None:
        P, Q = Polytope.from_vertices(p, arith), Polytope.from_vertices(q, arith)
        if clearly_not_convex(P, Q):
            with pytest.MonkeyPatch.context() as patch:
                assert _merge_without_screen(P, Q, False, patch) is None

    _unless_cdd_gives_up(check)


@given(any_polygons, st.integers(0, 3), offsets, offsets, st.sampled_from(MODES))
def test_the_merge_screen_never_refuses_nearly_convex_halves(p, axis, gap, step, arith) -> None:
    """Two halves of a polygon, moved apart by *gap* and one of them grown by *step*."""
    _unless_cdd_gives_up(lambda: _check_halves(p, axis, gap, step, arith))


def _check_halves(p, axis, gap, step, arith) -> None:
    P = Polytope.from_vertices(p, arith)
    lo, hi = P.box
    cut = (lo + hi) / 2
    a = np.array([[1.0, 0.0], [0.0, 1.0], [0.6, 0.8], [0.8, -0.6]][axis])  # unit rows
    beta = float(a @ cut)
    first = keep_piece(P.clip(arith.array([a]), arith.array([beta])))
    grown = Polytope(np.vstack([P.A.astype(float), -a]), np.concatenate([P.b.astype(float) + step, [-beta - gap]]), arith)
    second = keep_piece(grown)
    if first is None or second is None:
        return
    for disjoint in (False, True):
        if clearly_not_convex(first, second):
            with pytest.MonkeyPatch.context() as patch:
                assert _merge_without_screen(first, second, disjoint, patch) is None


@by_mode
def test_the_facet_screen_refuses_side_by_side_solids_whose_facets_differ(arith) -> None:
    C = cube([0, 0, 0], [1, 1, 1], arith)
    assert not facet_not_convex(C, cube([1, 0, 0], [2, 1, 1], arith))  # two halves of a box
    assert not facet_not_convex(C, cube([0.5, 0, 0], [2, 1, 1], arith))  # overlapping, convex union
    assert facet_not_convex(C, cube([1, 0, 0], [2, 2, 1], arith))  # an L: the facet on x = 1 differs
    assert facet_not_convex(C, cube([1, 0, 0], [2, 0.5, 0.5], arith))  # a smaller block beside
    # A wedge beside the cube: its facet on x = 1 is a triangle, half of the cube's face.
    wedge = Polytope.from_vertices([[1, 0, 0], [1, 1, 0], [1, 0, 1], [2, 0, 0], [2, 1, 0], [2, 0, 1]], arith)
    assert facet_not_convex(C, wedge) and facet_not_convex(wedge, C)
    # A step far below the screen's margin is left to try_merge: a sliver step merges.
    assert not facet_not_convex(C, cube([1, 0, 0], [2, 1, 1 + 10 * INTERIOR_TOL], arith))
    assert try_merge(C, cube([1, 0, 0], [2, 1, 1 + INTERIOR_TOL], arith), disjoint=True) is not None


def _solid(points, arith) -> Polytope:
    """The hull of *points* in space, or the example is discarded (no interior)."""
    try:
        P = Polytope.from_vertices(np.array(points, dtype=float), arith)
    except GeometryError:
        assume(False)
        raise
    assume(P.volume() > 0.05)
    return P


#: A few points on a 1/25 grid in space: general facet directions, rational vertices.
solid_points = st.lists(st.tuples(*[st.integers(-50, 50).map(lambda i: i / 25)] * 3), min_size=4, max_size=7)


@given(solid_points, st.integers(0, 3), offsets, offsets, offsets, st.sampled_from(MODES))
def test_the_facet_screen_never_refuses_nearly_convex_halves_of_a_solid(points, axis, gap, step, trim, arith) -> None:
    """Two halves of a solid, moved apart by *gap*, one grown by *step* and trimmed by
    *trim* along one of its facets, so that their facets on the cut differ by that much:
    a pair the screen refuses does not merge (overlapping or interior-disjoint)."""
    _unless_cdd_gives_up(lambda: _check_solid_halves(points, axis, gap, step, trim, arith))


def _check_solid_halves(points, axis, gap, step, trim, arith) -> None:
    P = _solid(points, arith)
    lo, hi = P.box
    a = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.6, 0.8, 0.0], [0.0, 0.6, -0.8]][axis])  # unit rows
    beta = float(a @ ((lo + hi) / 2))
    A, b = P.A.astype(float), P.b.astype(float)
    norm = float(np.linalg.norm(A[0]))
    first = keep_piece(P.clip(arith.array([a]), arith.array([beta])))
    grown = Polytope(np.vstack([A, -a, A[:1]]), np.concatenate([b + step, [-beta - gap], b[:1] - trim * norm]), arith)
    second = keep_piece(grown)
    if first is None or second is None:
        return
    if facet_not_convex(first, second):
        for disjoint in (False, True):
            assert union._merge_pair(first.reduced(), second.reduced(), disjoint) is None


@given(solid_points, solid_points, st.sampled_from(MODES))
def test_the_facet_screen_never_refuses_a_pair_of_solids_that_merges(p, q, arith) -> None:
    def check() -> None:
        P, Q = _solid(p, arith), _solid(q, arith)
        if facet_not_convex(P, Q):
            assert union._merge_pair(P, Q, False) is None

    _unless_cdd_gives_up(check)


@by_mode
def test_merge_pieces_tries_each_pair_once_and_keeps_the_set(arith, monkeypatch) -> None:
    """A 6 x 6 grid of squares in scrambled order, and a row of squares with gaps."""
    rng = np.random.default_rng(5)
    cells = [box([i, j], [i + 1, j + 1], arith) for i in range(6) for j in range(6)]
    cells += [box([2 * i, 8], [2 * i + 1, 9], arith) for i in range(6)]
    pieces = [cells[i] for i in rng.permutation(len(cells))]
    tried: list[tuple[Polytope, Polytope]] = []  # kept alive, so that ids stay unique
    original = union._merge_pair

    def counted(P, Q, disjoint):
        tried.append((P, Q))
        return original(P, Q, disjoint)

    monkeypatch.setattr(union, "_merge_pair", counted)
    merged = merge_pieces(pieces)
    pairs = [frozenset((id(P), id(Q))) for P, Q in tried]
    assert len(pairs) == len(set(pairs))
    assert len(merged) <= 6 + 6 and total_volume(merged) == pytest.approx(42.0, abs=1e-12)
    assert interior_disjoint(merged)
    assert Union(merged, arith).same_set(Union(cells, arith))


@by_mode
def test_pair_candidates_are_the_per_piece_tests_for_every_pair(arith) -> None:
    """All pairs at once give, for every piece, the candidates after it that meeting,
    share_facet and not_convex give piece by piece: pieces of different sizes (triangles,
    boxes, a many-sided polygon, so padding shows), touching, apart, and sharing facets."""
    rng = np.random.default_rng(11)
    pieces = [box([i, j], [i + 1, j + 1], arith) for i in range(4) for j in range(3)]
    pieces += [box([0, 3], [2, 4], arith), box([5, 0], [6, 1], arith)]
    angles = np.linspace(0.0, 2.0 * np.pi, 13)[:-1]
    ring = np.column_stack([4.5 + 0.5 * np.cos(angles), 3.5 + 0.5 * np.sin(angles)])
    pieces.append(Polytope.from_vertices([[to_rational(v) for v in row] for row in ring] if arith.exact else ring, arith))
    pieces.append(Polytope.from_vertices([[4, 0], [5, 0], [4, 1]], arith))
    pieces = [pieces[i].reduced() for i in rng.permutation(len(pieces))]
    assert _pair_candidates_match(pieces) >= 12  # the grid's neighbours


@by_mode
def test_pair_candidates_are_the_per_piece_tests_for_every_pair_of_solids(arith) -> None:
    """The same in space, where facets_differ takes part: a grid of cubes, blocks beside
    them whose facets differ, and a wedge."""
    rng = np.random.default_rng(12)
    pieces = [cube([i, j, k], [i + 1, j + 1, k + 1], arith) for i in range(3) for j in range(2) for k in range(2)]
    pieces += [cube([3, 0, 0], [4, 0.5, 0.5], arith), cube([0, 2, 0], [2, 3, 1], arith)]
    pieces.append(Polytope.from_vertices([[3, 1, 0], [3, 2, 0], [3, 1, 1], [4, 1, 0], [4, 2, 0], [4, 1, 1]], arith))
    pieces = [pieces[i].reduced() for i in rng.permutation(len(pieces))]
    table = PieceTable(pieces)
    everyone = np.ones(len(pieces), dtype=bool)
    assert table.facets_differ(0, table.meeting(0, everyone)).any()  # the screen takes part
    assert _pair_candidates_match(pieces) >= 12


def _pair_candidates_match(pieces: list[Polytope]) -> int:
    """Check pair_candidates against the per-piece tests; the number of candidate pairs."""
    table = PieceTable(pieces)
    everyone = np.ones(len(pieces), dtype=bool)
    for disjoint in (True, False):
        first = table.pair_candidates(disjoint)
        for i in range(len(pieces)):
            J = table.meeting(i, everyone)
            J = J[J > i]
            if disjoint:
                J = J[table.share_facet(i, J)]
            if table.dim > 2:
                J = J[~table.facets_differ(i, J)]
            J = J[~table.not_convex(i, J)]
            assert first[i].tolist() == J.tolist()
    return sum(len(J) for J in table.pair_candidates(True))


def test_reduce_all_is_reduced_piece_by_piece() -> None:
    """The polygons reduced together get exactly the rows, vertices and boxes that
    reduced() gives each: fragments of region difference carry every row they were cut
    from (redundant rows, rows repeated, rows through a vertex only), mixed with pieces
    that are already minimal, a triangle and a 3-D box (reduced one by one)."""
    rng = np.random.default_rng(3)
    big = Polytope.from_vertices(np.column_stack([np.cos(np.linspace(0, 6, 9)), np.sin(np.linspace(0, 6, 9))]), FLOAT)
    cutter = Polytope.from_vertices(rng.normal(scale=0.1, size=(7, 2)), FLOAT)  # inside: a hole
    fragments = subtract([big.reduced().clip(big.A[:3], big.b[:3])], [cutter])
    assert len(fragments) >= 3
    pieces = [*fragments, big.reduced(), Polytope.from_vertices([[0, 0], [1, 0], [0, 1]], FLOAT), cube([0, 0, 0], [1, 1, 1], FLOAT)]
    together = reduce_all(pieces)
    for p, q in zip(together, (p.reduced() for p in pieces)):
        assert p.A.tolist() == q.A.tolist() and p.b.tolist() == q.b.tolist()
        assert np.array_equal(p.vertices, q.vertices) and p.reduced() is p


# -- cdd's numerical failures --------------------------------------------------------------

FAILURES = json.loads((Path(__file__).resolve().parent / "fixtures" / "cdd-float-failures.json").read_text(encoding="utf-8"))


def _failing_float_cdd(monkeypatch: pytest.MonkeyPatch, *names: str) -> None:
    """Make float cdd's *names* raise as cdd does on numerical trouble (cdd.gmp untouched)."""

    def fail(*args, **kwargs):
        raise RuntimeError("*Error: Numerical inconsistency is found.  Use the GMP exact arithmetic.")

    for name in names:
        monkeypatch.setattr(enumeration.cdd, name, fail)


def test_a_float_cdd_failure_is_redone_in_exact_arithmetic_and_counted(monkeypatch) -> None:
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    A, b, full = enumeration.v_to_h(FLOAT, square)  # float cdd as it is
    _failing_float_cdd(monkeypatch, "polyhedron_from_matrix", "linprog_solve")
    before = exact_retries()
    A2, b2, full2 = enumeration.v_to_h(FLOAT, square)
    V = enumeration.h_to_v(FLOAT, A2, b2)
    radius, center = enumeration.chebyshev_ball(FLOAT, A2, b2)
    assert exact_retries() - before == 3
    assert A2.dtype == np.float64 and V.dtype == np.float64 and isinstance(radius, float)
    assert full2 and {tuple(r) for r in np.round(np.column_stack([A2, b2]), 12)} == {tuple(r) for r in np.round(np.column_stack([A, b]), 12)}
    assert point_set(V, FLOAT) == point_set(square, FLOAT)
    assert radius == pytest.approx(0.5) and center.tolist() == pytest.approx([0.5, 0.5])


def test_a_failure_in_exact_arithmetic_too_is_a_one_line_geometry_error(monkeypatch) -> None:
    _failing_float_cdd(monkeypatch, "polyhedron_from_matrix")
    monkeypatch.setattr(enumeration.cdd.gmp, "polyhedron_from_matrix", enumeration.cdd.polyhedron_from_matrix)
    with pytest.raises(GeometryError) as caught:
        enumeration.v_to_h(FLOAT, np.eye(3))
    message = str(caught.value)
    assert "\n" not in message and message.startswith("halfspace enumeration failed in float and in exact arithmetic")
    with pytest.raises(GeometryError, match="^vertex enumeration failed in exact arithmetic"):
        enumeration.h_to_v(EXACT, EXACT.array(np.eye(2)), EXACT.array([1, 1]))


@pytest.mark.parametrize("case", ["false_ray_4d", "false_ray_3d", "lost_vertices_5d"])
def test_silent_float_cdd_failures_are_caught_and_redone_exactly(case) -> None:
    """Recorded from the 4-D and 5-D integrator chains: float cdd called a bounded (if
    huge) polytope unbounded, with a "ray" 8e-15 outside it, and returned 3 of a thin
    polytope's 14 vertices.  From the triple integrator at k = 4: a piece of a bounded
    merge envelope called unbounded, with a ray within 1e-15 of every row (the compute
    failed with "the polyhedron is unbounded")."""
    A, b = (np.array(FAILURES[case][key]) for key in ("A", "b"))
    as_is = np.vectorize(Fraction, otypes=[object])  # each double's own value
    exact = enumeration.h_to_v(EXACT, as_is(A), as_is(b)).astype(float)
    before = exact_retries()
    V = enumeration.h_to_v(FLOAT, A, b)
    assert exact_retries() - before == 1
    assert len(V) == len(exact) > A.shape[1]
    assert np.all(np.abs(np.sort(V, axis=0) - np.sort(exact, axis=0)) <= CLOSE * np.maximum(1.0, np.abs(exact).max()))


def test_float_vertices_on_too_few_facets_are_redone_exactly() -> None:
    """Recorded from the triple integrator at k = 5: float cdd returned 6 of a thin
    fragment's 12 vertices, with no error and more than n of them, and the reduction then
    kept four rows that bound a region 1e14 across (a merge of it covered 6.5 units of
    volume outside the union).  Two of the rows the fragment needs were tight at only two
    of the six vertices, which left four vertices on two facets each: the polytope redoes
    such an enumeration exactly."""
    A, b = (np.array(FAILURES["lost_vertices_3d"][key]) for key in ("A", "b"))
    as_is = np.vectorize(Fraction, otypes=[object])
    exact = enumeration.h_to_v(EXACT, as_is(A), as_is(b)).astype(float)
    assert len(enumeration.h_to_v(FLOAT, A, b)) == 6  # float cdd as it is
    before = exact_retries()
    P = Polytope.from_arrays(A, b, FLOAT)
    assert len(P.vertices) == len(exact) == 12 and exact_retries() - before == 1
    assert np.all(np.abs(np.sort(P.vertices, axis=0) - np.sort(exact, axis=0)) <= CLOSE * np.abs(exact).max())
    R = P.reduced()
    again = enumeration.h_to_v(FLOAT, R.A, R.b)
    assert len(again) == 12 and R.volume() == pytest.approx(float(Polytope(as_is(A), as_is(b), EXACT).volume()), rel=1e-9)


@given(st.lists(st.tuples(st.integers(-4, 4), st.integers(-4, 4), st.integers(-8, 8)), min_size=3, max_size=8), st.integers(1, 6))
def test_exact_slack_signs_are_the_signs_of_the_rational_slacks(rows: list, denominator: int) -> None:
    """Polytope.slack_signs (the float filter, rationals near zero) gives the signs of
    b - A x computed in rationals, on points that often lie on the rows exactly."""
    A = [[Fraction(a), Fraction(c)] for a, c, _ in rows]
    b = [Fraction(beta, denominator) for _, _, beta in rows]
    p = Polytope.from_arrays(EXACT.array(A), EXACT.array(b), EXACT)
    X = EXACT.array([[Fraction(i, denominator), Fraction(j, 2)] for i in range(-3, 4) for j in range(-3, 4)])
    exact = np.array([[int(np.sign(beta - (a[0] * x[0] + a[1] * x[1]))) for x in X] for a, beta in zip(A, b)])
    assert np.array_equal(p.slack_signs(X), exact)


@given(st.lists(st.tuples(st.integers(-10**20, 10**20), st.integers(1, 10**20)), min_size=5, max_size=5))
def test_slack_sign_is_the_sign_of_the_rational_slack(numbers: list) -> None:
    from navreach.geometry.arithmetic import slack_sign

    beta, a0, a1, x, y = (Fraction(p, q) for p, q in numbers)
    value = beta - (a0 * x + a1 * y)
    assert slack_sign(beta, (a0, a1), (x, y)) == (value > 0) - (value < 0)
    assert slack_sign(a0 * x + a1 * y, (a0, a1), (x, y)) == 0
def test_a_tiny_polygon_far_from_the_origin_is_a_sliver() -> None:
    """Three vertices 1e-11 apart near (-0.94, 0.65): in absolute coordinates the shoelace
    terms cancel and their rounding looks like an area, which once let such a point-like
    piece (met in a pre-image of apex-height modes) pass the sliver rule and reach
    ``reduced`` with no facet left."""
    V = np.array([[-0.9402337971941241, 0.6536486767306384], [-0.940233797205676, 0.6536486767330056], [-0.9402337971940916, 0.6536486767305624]])
    # The rows through the edges, outward: the triangle V.
    rows, rhs = [], []
    for i in range(3):
        p, q, r = V[i], V[(i + 1) % 3], V[(i + 2) % 3]
        normal = np.array([q[1] - p[1], p[0] - q[0]])
        normal /= np.linalg.norm(normal)
        if normal @ r > normal @ p:
            normal = -normal
        rows.append(normal)
        rhs.append(normal @ p)
    piece = Polytope.from_arrays(np.array(rows), np.array(rhs), FLOAT, vertices=V)
    assert not piece.has_interior()
    assert keep_piece(piece) is None


def test_float_halfspace_enumeration_of_a_thin_hexagon_is_checked_and_redone() -> None:
    """Eight points of a long thin hexagon (a target piece moved by -B U) for which float cdd
    returns a triangle: each of its rows touches two points, but one corner is none of
    them.  The check of the planar hull catches it and the enumeration is redone exactly."""
    V = np.array([
        [-0.9986156876737075, -0.20175653030894586], [-0.9267395708329978, -0.00175653030894585],
        [-0.9985833779636688, -0.2017975275491482], [-0.9267072611229592, -0.00179752754914819],
        [0.5922283676239014, -0.43819823564087335], [0.664104484464611, -0.23819823564087336],
        [0.5904045558890969, -0.43312336010510577], [0.6622806727298065, -0.23312336010510573],
    ])
    before = exact_retries()
    A, b, full = enumeration.v_to_h(FLOAT, V)
    assert full and exact_retries() == before + 1
    Ae, be, _ = enumeration.v_to_h(EXACT, EXACT.array(V.tolist()))
    assert len(b) == len(be) == 6
    hull = Polytope(A, b, FLOAT)
    assert hull.volume() == pytest.approx(Polytope(Ae, be, EXACT).volume(), rel=1e-12)
    assert hull.contains_points(V).all()


@given(st.integers(-10**15 + 1, 10**15 - 1), st.integers(-20, 20))
def test_a_decimal_of_at_most_15_digits_is_read_as_written(digits: int, exponent: int) -> None:
    from navreach.geometry.arithmetic import read_rational

    text = f"{digits}e{exponent}"
    assert read_rational(float(text)) == to_rational(float(text)) == Fraction(text)


@given(st.integers(1, 10**6), st.integers(1, 10**6))
def test_a_fraction_printed_to_17_digits_is_read_as_the_fraction(p: int, q: int) -> None:
    """``1/6`` written out by a program is 0.16666666666666666; exact mode reads it in a
    scenario file as 1/6 (the simplest rational that rounds to that double), and every
    answer rounds to its input."""
    from navreach.geometry.arithmetic import read_rational

    value = p / q
    r = read_rational(value)
    assert float(r) == value
    if len(repr(value).split("e")[0].replace(".", "").strip("0")) > 15:
        # Two fractions with denominators up to 10^6 differ by far more than a rounding.
        assert r == Fraction(p, q)
    else:
        assert r == Fraction(repr(value))  # 1/118 prints in 15 digits: read as written


@by_mode
def test_merge_new_skips_only_the_merges_that_find_nothing(arith, monkeypatch) -> None:
    """What a difference leaves of merged pieces: kept whole, merge_new returns them as
    they are, with no merge, and they are what merge_pieces returns; one piece cut, it
    merges as merge_pieces does."""
    rng = np.random.default_rng(3)
    cells = [box([i, j], [i + 1, j + 1], arith) for i in range(4) for j in range(4)]
    cells += [box([2 * i, 5], [2 * i + 1, 6], arith) for i in range(4)]
    merged = merge_pieces([cells[i] for i in rng.permutation(len(cells))])
    assert len(merged) < len(cells)
    calls: list[int] = []
    original = union.merge_pieces
    monkeypatch.setattr(union, "merge_pieces", lambda pieces, disjoint=True: calls.append(len(pieces)) or original(pieces, disjoint))
    apart = box([20, 20], [21, 21], arith)
    whole = subtract(list(merged), [apart])
    assert merge_new(whole, merged) == original(list(whole)) == list(merged) and calls == []
    some = subtract(list(merged), [box([6, 5], [7, 6], arith)])  # drops one square whole
    assert len(some) == len(merged) - 1
    assert merge_new(some, merged) == original(list(some)) and calls == []
    # A cut through every piece of the top row: its fragments go through the merge.
    cut = subtract(list(merged), [box([-1, 5.25], [9, 5.75], arith)])
    assert merge_new(cut, merged) == original(list(cut)) and calls == [len(cut)]


@by_mode
def test_a_few_polygons_merge_pair_by_pair_as_through_the_table(arith, monkeypatch) -> None:
    """Up to FEW_PIECES polygons merge without the candidate table, merge for merge as
    with it: squares of a grid in scrambled orders, triangles that make squares, an L,
    strips that touch without sharing a facet, and a plus, whose centre taken first joins
    the arms it meets first."""
    rng = np.random.default_rng(7)
    half = Fraction(1, 2) if arith.exact else 0.5
    grid = [box([i, j], [i + 1, j + 1], arith) for i in range(3) for j in range(3)]
    triangles = [Polytope.from_vertices(v, arith) for v in ([[0, 0], [1, 0], [0, 1]], [[1, 0], [1, 1], [0, 1]], [[1, 0], [2, 0], [1, 1]])]
    strips = [box([0, 0], [1, 3], arith), box([1, half], [2, 1], arith), box([2, 0], [3, 1], arith), box([1, 2], [3, 3], arith)]
    plus = [box([1, 1], [2, 2], arith), box([0, 1], [1, 2], arith), box([2, 1], [3, 2], arith), box([1, 0], [2, 1], arith), box([1, 2], [2, 3], arith)]
    cases = [grid, triangles, strips, plus, grid[:3] + [box([3, 0], [4, 2], arith)]]
    assert union.FEW_PIECES >= max(len(c) for c in cases)
    merges = []
    for pieces in cases:
        for order in [pieces] + [[pieces[i] for i in rng.permutation(len(pieces))] for _ in range(3)]:
            few = merge_pieces(list(order))
            with monkeypatch.context() as patch:
                patch.setattr(union, "FEW_PIECES", 0)
                table = merge_pieces(list(order))
            assert few == table
            assert Union(few, arith).same_set(Union(pieces, arith))
            merges.append(len(pieces) - len(few))
    assert min(merges) >= 0 and max(merges) >= 6  # the grid merges


@by_mode
def test_planar_disjoint_union_is_each_polytope_minus_the_pieces_before(arith) -> None:
    """The planar disjoint union, which keeps the boxes of its pieces as they grow, gives the
    pieces of subtracting from each polytope the pieces kept so far: overlapping squares
    and triangles, some without their vertices enumerated yet (unknown boxes)."""
    rng = np.random.default_rng(13)
    polytopes = []
    for k in range(40):
        lo = rng.integers(0, 12, 2)
        if k % 3 == 0:
            polytopes.append(Polytope.from_vertices([lo.tolist(), (lo + [3, 0]).tolist(), (lo + [0, 3]).tolist()], arith))
        else:
            polytopes.append(box(lo.tolist(), (lo + rng.integers(1, 4, 2)).tolist(), arith))
    for P in polytopes[::4]:
        P.vertices  # these know their boxes before the union, the others only when cut
    expected: list[Polytope] = []
    for Q in polytopes:
        expected.extend(subtract([Q], list(expected)))
    pieces = disjoint_union(polytopes)
    assert pieces == expected
    assert len(pieces) > len(polytopes) and interior_disjoint(pieces)
