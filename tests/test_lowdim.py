"""Tests of navreach.geometry.lowdim: the exact small-polyhedron checks agree with cdd's
exact LP and vertex enumeration, on random polyhedra in one and two dimensions."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from navreach.errors import GeometryError
from navreach.geometry import EXACT
from navreach.geometry.enumeration import chebyshev_ball, h_to_v
from navreach.geometry.lowdim import MAX_ROWS, cube_half_width, is_bounded


def _row(dim: int) -> st.SearchStrategy[list[float]]:
    entry = st.one_of(st.integers(-4, 4).map(float), st.floats(-3.0, 3.0, allow_subnormal=False))
    return st.lists(entry, min_size=dim, max_size=dim).filter(any)


@st.composite
def _polyhedra(draw: st.DrawFn) -> tuple[list[list[float]], list[float]]:
    dim = draw(st.sampled_from([1, 2, 2, 2]))
    A = draw(st.lists(_row(dim), min_size=1, max_size=8))
    b = draw(st.lists(st.one_of(st.integers(-3, 3).map(float), st.floats(-2.0, 2.0)), min_size=len(A), max_size=len(A)))
    return A, b


def _exact(values: list) -> np.ndarray:
    out = np.empty(np.shape(values), dtype=object)
    out[...] = [[Fraction(v) for v in row] for row in values] if np.ndim(values) == 2 else [Fraction(v) for v in values]
    return out


@given(_polyhedra())
def test_cube_half_width_is_the_exact_lp_of_cdd(poly: tuple) -> None:
    A, b = poly
    mine = cube_half_width(A, b)
    radius, _ = chebyshev_ball(EXACT, _exact(A), _exact(b))
    assert mine is not None
    if radius < 0:
        assert mine < 0
    else:
        assert mine == radius


@given(_polyhedra())
def test_is_bounded_is_what_cdd_finds(poly: tuple) -> None:
    A, b = poly
    if cube_half_width(A, b) < 0:  # empty: boundedness is about the cone alone
        b = [10.0 * max(1.0, *map(abs, row)) for row in A]  # contains 0 with room
    try:
        h_to_v(EXACT, _exact(A), _exact(b))
        bounded = True
    except GeometryError:
        bounded = False
    assert is_bounded(A) is bounded


def test_reference_values() -> None:
    # A 2 x 1 box holds a cube of half-width 0.5; a strip (rows along one line) has no cap
    # but its width; a triangle's largest axis-aligned square is known in closed form.
    assert cube_half_width([[1, 0], [-1, 0], [0, 1], [0, -1]], [1, 1, 0.5, 0.5]) == Fraction(1, 2)
    assert cube_half_width([[1, 0], [-2, 0]], [0.25, 0.5]) == Fraction(1, 4)
    assert cube_half_width([[1, 0]], [0.0]) == 1  # a halfplane: the cap
    # x >= 0, y >= 0, x + y <= 1: the square [0, 2t]^2 has its corner on x + y = 1 at t = 1/4.
    assert cube_half_width([[-1, 0], [0, -1], [1, 1]], [0, 0, 1]) == Fraction(1, 4)
    assert cube_half_width([[1, 0], [-1, 0]], [0, -1]) < 0
    assert is_bounded([[1.0], [-1.0]]) and not is_bounded([[1.0], [2.0]])
    assert not is_bounded([[1, 1], [-1, -1]])


def test_other_dimensions_and_many_rows_are_left_to_the_lp() -> None:
    cube = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]]
    assert cube_half_width(cube, [1] * 6) is None and is_bounded(cube) is None
    angles = np.linspace(0, 2 * np.pi, MAX_ROWS + 1, endpoint=False)
    many = np.stack([np.cos(angles), np.sin(angles)], axis=1).tolist()
    assert cube_half_width(many, [1.0] * len(many)) is None
    assert cube_half_width(many[:MAX_ROWS], [1.0] * MAX_ROWS) is not None


@pytest.mark.parametrize("rows", [[], [[1.0, 0.0]]])
def test_degenerate_inputs(rows: list) -> None:
    assert cube_half_width(rows, [1.0] * len(rows)) == 1
    assert is_bounded(rows) is False
