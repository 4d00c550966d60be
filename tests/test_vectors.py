"""Tests of navreach.vectors: the one parser of lists of finite numbers."""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from navreach.vectors import Flaw, VectorFlaw, parse_vector


class Refused(Exception):
    """The caller's error: carries what parse_vector reported."""

    def __init__(self, flaw: VectorFlaw) -> None:
        super().__init__(flaw.kind.value)
        self.flaw = flaw


def flaw_of(values: Any, length: int | None = 2, **options: Any) -> VectorFlaw:
    with pytest.raises(Refused) as info:
        parse_vector(values, length, Refused, **options)
    return info.value.flaw


def test_numbers_become_floats() -> None:
    out = parse_vector([1, 2.5, np.float32(0.5), np.int64(3), Fraction(1, 4)], 5, Refused)
    assert out == (1.0, 2.5, 0.5, 3.0, 0.25)
    assert all(type(v) is float for v in out)


def test_keep_int_keeps_integers_as_written() -> None:
    out = parse_vector([1, 2.0, 10**20], 3, Refused, keep_int=True)
    assert out == (1, 2.0, 10**20)
    assert [type(v) for v in out] == [int, float, int]


def test_text_items_are_read_as_numbers() -> None:
    assert parse_vector([" 0.5", "-2", "1e3", "1_000"], 4, Refused, text=True) == (0.5, -2.0, 1000.0, 1000.0)
    assert parse_vector(np.array([1.0, -1.0]), 2, Refused) == (1.0, -1.0)
    assert parse_vector((0.1,), None, Refused) == (0.1,)


@pytest.mark.parametrize("value", ["1,2", b"12", 3.0, None, {"x": 1}, np.zeros((1, 2)), np.float64(1.0)])
def test_what_is_not_a_list(value: Any) -> None:
    bad = flaw_of(value)
    assert bad.kind is Flaw.NOT_A_LIST and bad.index is None and bad.value is value


@pytest.mark.parametrize("values, length", [([1.0], 2), ([1.0, 2.0, 3.0], 2), ([], None), ([], 1)])
def test_wrong_length(values: list[float], length: int | None) -> None:
    bad = flaw_of(values, length)
    assert bad.kind is Flaw.LENGTH and bad.index is None and bad.value is values


@pytest.mark.parametrize("item", [True, np.bool_(False), None, "1.5", [1.0], {"a": 1}, complex(1, 0)])
def test_items_that_are_not_numbers(item: Any) -> None:
    bad = flaw_of([0.0, item])
    assert (bad.kind, bad.index) == (Flaw.NOT_A_NUMBER, 1)
    assert bad.value is item


@pytest.mark.parametrize("item", ["abc", "", "1,5", 1.5])
def test_text_items_that_are_not_numbers(item: Any) -> None:
    bad = flaw_of(["0", item], text=True)
    assert (bad.kind, bad.index, bad.value) == (Flaw.NOT_A_NUMBER, 1, item)


@pytest.mark.parametrize(
    "values, options",
    [
        ([0.0, math.inf], {}),
        ([0.0, -math.inf], {}),
        ([0.0, math.nan], {}),
        (["0", "nan"], {"text": True}),
        (["0", "-inf"], {"text": True}),
        ([0.0, 10**400], {}),  # an integer beyond the double range has no float
        ([0.0, Fraction(10**400)], {}),
        ([0.0, math.inf], {"bound": 1.0}),
    ],
)
def test_items_that_are_not_finite(values: list[Any], options: dict[str, Any]) -> None:
    bad = flaw_of(values, **options)
    assert (bad.kind, bad.index) == (Flaw.NOT_FINITE, 1)


@pytest.mark.parametrize("item", [10.5, -11, 10**400])
def test_items_above_the_bound(item: Any) -> None:
    bad = flaw_of([10, item], bound=10, keep_int=True)
    assert (bad.kind, bad.index, bad.value) == (Flaw.TOO_LARGE, 1, item)
    assert parse_vector([10, -10.0], 2, Refused, bound=10) == (10.0, -10.0)


def test_huge_integer_kept_without_a_bound() -> None:
    assert parse_vector([10**400, 1], 2, Refused, keep_int=True) == (10**400, 1)


def test_every_kind_is_checked_before_any_value() -> None:
    bad = flaw_of([math.inf, "x"])
    assert (bad.kind, bad.index) == (Flaw.NOT_A_NUMBER, 1)
    bad = flaw_of(["nan", "x"], text=True)
    assert (bad.kind, bad.index) == (Flaw.NOT_A_NUMBER, 1)


def test_the_callers_error_is_raised_without_context() -> None:
    with pytest.raises(KeyError) as info:
        parse_vector(["x"], 1, lambda bad: KeyError(bad.index), text=True)
    assert info.value.args == (0,)
    assert info.value.__cause__ is None and info.value.__suppress_context__


@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=8))
def test_finite_numbers_come_back_unchanged(values: list[float]) -> None:
    assert parse_vector(values, len(values), Refused) == tuple(values)
    assert parse_vector([repr(v) for v in values], len(values), Refused, text=True) == tuple(values)
