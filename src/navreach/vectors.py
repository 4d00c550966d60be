"""Lists of finite numbers: the one parser behind every vector navreach reads.

A scenario's bounds, a ``--start X,XDOT`` option, a line of a points file, the states of a
run file and the start state given to `navreach.simulate.simulate` are all a list of a
given number of finite numbers.  `parse_vector` checks such a list once, the same way for
all of them, and leaves the words to the caller: it describes what is wrong as a
`VectorFlaw` and raises the exception the caller builds from it, so that every message
still says where the numbers came from (a key path, an option, a file and line).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum
from numbers import Real
from typing import Any

__all__ = ["Flaw", "VectorFlaw", "parse_vector"]


class Flaw(Enum):
    """What can be wrong with a list of numbers, in the order `parse_vector` checks."""

    #: The value is not a list (a sequence other than text, or a 1-D array).
    NOT_A_LIST = "not a list"
    #: The list has the wrong number of items (or none, when any number will do).
    LENGTH = "wrong length"
    #: An item is not a number (a boolean is not a number; in text mode: not a number's text).
    NOT_A_NUMBER = "not a number"
    #: An item is infinite or NaN (or an integer too large for a double).
    NOT_FINITE = "not finite"
    #: An item's magnitude is above the caller's bound.
    TOO_LARGE = "too large"


@dataclass(frozen=True)
class VectorFlaw:
    """The first problem `parse_vector` found.

    Attributes
    ----------
    kind
        What is wrong.
    value
        The whole value for `Flaw.NOT_A_LIST` and `Flaw.LENGTH`, else the bad item.
    index
        The position of the bad item, or None for the first two flaws.
    """

    kind: Flaw
    value: Any
    index: int | None = None


def parse_vector(
    values: Any,
    length: int | None,
    error: Callable[[VectorFlaw], Exception],
    *,
    text: bool = False,
    keep_int: bool = False,
    bound: float | None = None,
) -> tuple[Any, ...]:
    """Check that *values* is a list of *length* finite numbers and return them.

    Every item's kind is checked before any item's value, so a list with a word and an
    infinity in it is reported as not all numbers.

    Parameters
    ----------
    values
        A list, tuple or 1-D array.  Text is not a list: a caller with comma-separated
        text splits it first.
    length
        The number of items required, or None for any number of at least one.
    error
        Builds the exception to raise from what is wrong; the caller's message and
        error class.
    text
        Items are the text of numbers (a command-line option, a CSV field), read with
        `float` (surrounding spaces allowed), instead of numbers.
    keep_int
        Keep integers as `int` (so that exact arithmetic sees the number written) instead
        of converting every item to `float`.
    bound
        The largest magnitude accepted, or None for any finite number.

    Returns
    -------
    tuple
        The numbers, as `float` (or `int` and `float` with *keep_int*).

    Raises
    ------
    Exception
        ``error(flaw)`` for the first problem found, with its cause suppressed.

    >>> parse_vector(["0.5", " 2"], 2, lambda f: ValueError(f.kind.value), text=True)
    (0.5, 2.0)
    >>> parse_vector([1, float("inf")], 2, lambda f: ValueError(f"item {f.index}: {f.kind.value}"))
    Traceback (most recent call last):
    ...
    ValueError: item 1: not finite
    """
    np = _numpy()
    is_list = isinstance(values, Sequence) and not isinstance(values, (str, bytes))
    if not (is_list or (np is not None and isinstance(values, np.ndarray) and values.ndim == 1)):
        raise error(VectorFlaw(Flaw.NOT_A_LIST, values)) from None
    if (len(values) != length) if length is not None else not len(values):
        raise error(VectorFlaw(Flaw.LENGTH, values)) from None
    read = _from_text if text else _from_number
    numbers = []
    for index, item in enumerate(values):
        number = read(item)
        if number is None:
            raise error(VectorFlaw(Flaw.NOT_A_NUMBER, item, index)) from None
        numbers.append(number)
    for index, number in enumerate(numbers):
        flaw = _flaw(number, bound, keep_int)
        if flaw is not None:
            raise error(VectorFlaw(flaw, number, index)) from None
    return tuple(number if keep_int and isinstance(number, int) else float(number) for number in numbers)


def _from_text(item: Any) -> float | None:
    if not isinstance(item, str):
        return None
    try:
        return float(item)
    except ValueError:
        return None


def _numpy() -> Any:
    """numpy if something has imported it, else None: a value cannot be a numpy array or
    scalar before numpy is imported, and the command line parses options without it."""
    return sys.modules.get("numpy")


def _from_number(item: Any) -> int | float | None:
    np = _numpy()
    if isinstance(item, bool) or (np is not None and isinstance(item, np.bool_)) or not isinstance(item, Real):
        return None
    if isinstance(item, int) or (np is not None and isinstance(item, np.integer)):
        return int(item)
    try:
        return float(item)
    except OverflowError:  # a Fraction beyond the double range
        return math.inf


def _flaw(number: int | float, bound: float | None, keep_int: bool) -> Flaw | None:
    """What is wrong with the value of one number, or None."""
    if isinstance(number, int):
        # An integer is finite, but one beyond the double range has no float.
        if bound is not None and abs(number) > bound:
            return Flaw.TOO_LARGE
        if not keep_int:
            try:
                float(number)
            except OverflowError:
                return Flaw.NOT_FINITE
        return None
    if not math.isfinite(number):
        return Flaw.NOT_FINITE
    if bound is not None and abs(number) > bound:
        return Flaw.TOO_LARGE
    return None
