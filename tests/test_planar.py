"""Tests of navreach.geometry.planar against hand-computed shapes and brute force."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from navreach.geometry import EXACT, FLOAT, to_rational
from navreach.geometry.planar import (
    SPLIT_ARRAY_VERTICES,
    clip_polygon,
    clip_polygon_rows,
    convex_hull,
    counter_clockwise,
    exposed_edges,
    inscribed_disc,
    polygon_area,
    polygon_meets,
    segment_distances,
    segment_segment_distances,
    split_polygon,
    unit_rows,
)

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])

coords = st.floats(-10, 10, allow_nan=False, allow_infinity=False)


def test_hull_of_a_square_with_inner_and_edge_points() -> None:
    pts = np.vstack([SQUARE, [[0.5, 0.5], [0.5, 0.0], [0.25, 0.75]]])
    assert convex_hull(pts, FLOAT).tolist() == SQUARE.tolist()
    exact = np.array([[to_rational(v) for v in row] for row in pts], dtype=object)
    assert convex_hull(exact, EXACT).tolist() == exact[:4].tolist()
    assert len(convex_hull(SQUARE[:1], FLOAT)) == 0


def test_hull_merges_near_points_only_when_asked() -> None:
    pts = np.vstack([SQUARE, [[1.0 + 1e-13, 1.0 + 1e-13]]])
    assert [1.0, 1.0] in convex_hull(pts, FLOAT).tolist()
    assert convex_hull(pts, FLOAT, merge_tol=0.0).tolist() == [[0.0, 0.0], [1.0, 0.0], [1.0 + 1e-13, 1.0 + 1e-13], [0.0, 1.0]]


@given(st.lists(st.tuples(coords, coords), min_size=3, max_size=30))
def test_hull_contains_every_point_and_turns_left(points: list) -> None:
    P = np.array(points)
    H = convex_hull(P, FLOAT, merge_tol=0.0)
    if len(H) < 3:
        return
    E = np.roll(H, -1, axis=0) - H
    # Every point is on the left of (or on) every hull edge, up to rounding.
    cross = E[:, None, 0] * (P[None, :, 1] - H[:, None, 1]) - E[:, None, 1] * (P[None, :, 0] - H[:, None, 0])
    scale = np.abs(E).sum(axis=1)[:, None] * (np.abs(P).max() + np.abs(H).max() + 1.0)
    assert np.all(cross >= -1e-12 * scale)
    assert polygon_area(H, FLOAT) >= 0


def test_area_clip_and_meets() -> None:
    assert polygon_area(SQUARE, FLOAT) == 1.0
    half = clip_polygon(SQUARE, np.array([1.0, 0.0]), 0.5, FLOAT)
    assert polygon_area(half, FLOAT) == pytest.approx(0.5)
    assert len(clip_polygon(SQUARE, np.array([1.0, 0.0]), -0.5, FLOAT)) == 0
    assert polygon_meets(SQUARE, np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([0.1, 0.1]))
    assert not polygon_meets(SQUARE, np.array([[-1.0, -1.0]]), np.array([-2.5]))
    shuffled = SQUARE[[2, 0, 3, 1]]
    assert polygon_area(counter_clockwise(shuffled), FLOAT) == 1.0


def test_segment_distances_by_hand() -> None:
    P0, P1 = np.array([[0.0, 0.0], [2.0, 2.0]]), np.array([[1.0, 0.0], [2.0, 2.0]])  # the second is a point
    Z = np.array([[0.5, 1.0], [3.0, 0.0], [2.0, 3.0]])
    D = segment_distances(Z, P0, P1)
    assert D[:, 0].tolist() == pytest.approx([1.0, 2.0, np.hypot(1.0, 3.0)])
    assert D[:, 1].tolist() == pytest.approx([np.hypot(1.5, 1.0), np.hypot(1.0, 2.0), 1.0])
    crossing = segment_segment_distances(np.array([0.5, -1.0]), np.array([0.5, 1.0]), P0, P1)
    assert crossing.tolist() == pytest.approx([0.0, np.hypot(1.5, 1.0)])


def test_exposed_edges_drop_shared_facets() -> None:
    right = SQUARE + [1.0, 0.0]
    segments = exposed_edges([SQUARE, right], 1e-9)
    length = sum(np.linalg.norm(b - a) for a, b in segments)
    assert length == pytest.approx(6.0)
    # A half-overlap: the covered half of the shared edge goes, the rest stays.
    shifted = SQUARE + [1.0, 0.5]
    segments = exposed_edges([SQUARE, shifted], 1e-9)
    assert sum(np.linalg.norm(b - a) for a, b in segments) == pytest.approx(7.0)


def test_unit_rows_scale_and_widen() -> None:
    A, b = unit_rows(np.array([[3.0, 4.0], [0.0, 0.0]]), np.array([10.0, 1.0]), widen=0.5)
    assert A.tolist() == [[0.6, 0.8], [0.0, 0.0]] and b.tolist() == [2.5, 1.5]
    A, b = unit_rows(np.array([[1.0, 1.0]]), np.array([1.0]), scale=np.array([3.0, 4.0]))
    assert A[0].tolist() == pytest.approx([0.6, 0.8]) and b.tolist() == pytest.approx([0.2])


def test_inscribed_disc_of_a_triangle() -> None:
    T = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]])
    centre, radius = inscribed_disc(T)
    assert radius == pytest.approx(1.0) and centre.tolist() == pytest.approx([1.0, 1.0])


@given(st.lists(st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0)), min_size=3, max_size=40))
def test_inscribed_disc_is_the_lp_optimum(points: list) -> None:
    """The enumeration of the LP's vertices finds the radius scipy's LP finds, and its
    disc lies inside the polygon."""
    from scipy.optimize import linprog

    V = convex_hull(np.array(points), FLOAT)
    assume(len(V) >= 3 and polygon_area(V, FLOAT) > 1e-3)
    centre, radius = inscribed_disc(V)
    E = np.roll(V, -1, axis=0) - V
    N = np.column_stack([E[:, 1], -E[:, 0]])
    U = N / np.linalg.norm(N, axis=1)[:, None]
    h = np.einsum("ij,ij->i", U, V)
    lp = linprog([0, 0, -1], A_ub=np.column_stack([U, np.ones(len(U))]), b_ub=h, bounds=[(None, None)] * 2 + [(0, None)], method="highs")
    assert radius == pytest.approx(float(lp.x[2]), abs=1e-9)
    assert np.all(U @ centre + radius <= h + 1e-9)


def test_inscribed_disc_of_a_long_rectangle_is_in_its_middle() -> None:
    centre, radius = inscribed_disc(np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]]))
    assert radius == pytest.approx(0.5) and centre.tolist() == pytest.approx([2.0, 0.5])
# -- the float filter of exact mode: the same answers as rationals throughout ------------

#: Small rationals, so that points fall on lines and slacks are exactly zero often.
rationals = st.builds(Fraction, st.integers(-6, 6), st.integers(1, 4))


def _plain_clip(V: np.ndarray, a: tuple, beta: Fraction) -> list:
    """Sutherland-Hodgman with every slack in rationals: what the filter must reproduce."""
    pts = V.tolist()
    s = [beta - (a[0] * x + a[1] * y) for x, y in pts]
    if all(v >= 0 for v in s):
        return pts
    out = []
    for i in range(len(pts)):
        p, q, sp, sq = pts[i], pts[(i + 1) % len(pts)], s[i], s[(i + 1) % len(pts)]
        if sp >= 0:
            out.append(p)
        if (sp > 0 > sq) or (sp < 0 < sq):
            t = sp / (sp - sq)
            out.append([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])])
    return out


@given(st.lists(st.tuples(rationals, rationals), min_size=3, max_size=12), rationals, rationals, rationals)
def test_filtered_exact_hull_and_clip_match_rationals(points: list, a0: Fraction, a1: Fraction, beta: Fraction) -> None:
    pts = np.empty((len(points), 2), dtype=object)
    pts[:, :] = [list(p) for p in points]
    hull = convex_hull(pts, EXACT)
    # The hull by the plain rational monotone chain.
    plain = sorted(set(points))
    chain: list = []
    for seq in (plain, plain[::-1]):
        part: list = []
        for p in seq:
            while len(part) >= 2 and (part[-1][0] - part[-2][0]) * (p[1] - part[-2][1]) - (part[-1][1] - part[-2][1]) * (p[0] - part[-2][0]) <= 0:
                part.pop()
            part.append(p)
        chain += part[:-1]
    assert [tuple(p) for p in hull.tolist()] == chain
    if len(hull) >= 3:
        clipped = clip_polygon(hull, np.array([a0, a1], dtype=object), beta, EXACT)
        assert clipped.tolist() == _plain_clip(hull, (a0, a1), beta)


def test_filtered_clip_of_a_tiny_offset_decides_in_rationals() -> None:
    """A line 10^-30 inside a vertex: far below any float filter, decided exactly."""
    square = np.empty((4, 2), dtype=object)
    square[:, :] = [[Fraction(x), Fraction(y)] for x, y in SQUARE.tolist()]
    tiny = Fraction(1, 10**30)
    a = np.array([Fraction(1), Fraction(1)], dtype=object)
    cut = clip_polygon(square, a, 2 - tiny, EXACT)
    assert len(cut) == 5 and [Fraction(1), 1 - tiny] in cut.tolist()
    assert clip_polygon(square, a, Fraction(2), EXACT) is square  # touches only: nothing to cut


@given(
    st.integers(3, 2 * SPLIT_ARRAY_VERTICES),
    st.integers(0, 2**32 - 1),
    st.sampled_from(["through a vertex", "through an edge", "anywhere", "along an edge"]),
)
def test_split_gives_both_clips_bit_for_bit(corners: int, seed: int, line: str) -> None:
    """Both sides of one pass are the two clips, for small polygons (lists) and large ones
    (arrays), lines through vertices and along edges (snapped slacks) included."""
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, corners))
    V = convex_hull(np.column_stack([np.cos(angles), np.sin(angles)]) * rng.uniform(0.1, 5.0) + rng.normal(size=2), FLOAT)
    assume(len(V) >= 3)
    a = rng.normal(size=2)
    i, j = rng.integers(0, len(V), 2)
    if line == "along an edge":
        d = V[(i + 1) % len(V)] - V[i]
        a = np.array([-d[1], d[0]])
    if line in ("along an edge", "through a vertex"):
        beta = a @ V[i]
    elif line == "through an edge":
        beta = a @ (V[i] + V[j]) / 2.0
    else:
        beta = a @ rng.normal(size=2)
    below, above = split_polygon(V, a, np.float64(beta), FLOAT)
    for side, clipped in ((below, clip_polygon(V, a, np.float64(beta), FLOAT)), (above, clip_polygon(V, -a, -np.float64(beta), FLOAT))):
        assert side.shape == clipped.shape and side.dtype == clipped.dtype
        assert np.array_equal(side, clipped)


def test_split_of_an_exact_square() -> None:
    square = np.array([[to_rational(v) for v in row] for row in SQUARE], dtype=object)
    a = np.array([Fraction(1), Fraction(0)], dtype=object)
    left, right = split_polygon(square, a, Fraction(1, 3), EXACT)
    assert left.tolist() == [[0, 0], [Fraction(1, 3), 0], [Fraction(1, 3), 1], [0, 1]]
    assert right.tolist() == [[Fraction(1, 3), 0], [1, 0], [1, 1], [Fraction(1, 3), 1]]


@given(st.integers(3, 12), st.integers(0, 2**31), st.integers(1, 8))
def test_clipping_by_rows_is_clipping_row_by_row_bit_for_bit(corners: int, seed: int, rows: int) -> None:
    """One pass over several rows gives the arrays of one clip_polygon per row: rows that
    cut, rows that miss, rows through vertices (snapped slacks) and rows that leave nothing."""
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, corners))
    V = convex_hull(np.column_stack([np.cos(angles), np.sin(angles)]) * rng.uniform(0.1, 5.0) + rng.normal(size=2), FLOAT)
    assume(len(V) >= 3)
    A = rng.normal(size=(rows, 2))
    A /= np.linalg.norm(A, axis=1)[:, None]
    b = A @ V.mean(axis=0) + rng.uniform(-1.0, 3.0, rows)
    b[0] = A[0] @ V[0]  # through a vertex
    expected = V
    for a, beta in zip(A, b):
        expected = clip_polygon(expected, a, beta, FLOAT)
    got = clip_polygon_rows(V, A, b, FLOAT)
    assert got.shape == expected.shape and got.dtype == expected.dtype
    assert np.array_equal(got, expected)
