"""The two arithmetic modes of the geometry engine.

``float`` works in IEEE double precision and decides predicates up to the named
tolerances of :mod:`navreach.tolerances`.  ``exact`` works in GMP rationals (cdd's
``cdd.gmp`` module, Python :class:`fractions.Fraction` on our side) and decides every
predicate exactly: it is the same code with the containment tolerances equal to zero.
The one threshold both modes share is the sliver rule (``INTERIOR_TOL``): it defines
which pieces are sets, so it is part of the problem, not of the arithmetic, and keeping
it the same is what makes the two modes compute the same sets.

Input numbers are converted to exact rationals by :func:`to_rational`: a float becomes the
rational with the shortest decimal expansion that rounds to it (``0.65`` becomes
``13/20``, the number the user wrote), so that exact mode computes exactly what the scenario
file says.  Irrational inputs (the square roots of Section 4) are first rounded to the
nearest double, then converted the same way.  The numbers of a scenario file's matrices
and halfspaces are read by :func:`read_rational`, which differs for one kind of number: a
float whose shortest decimal needs more than ``SHORT_DIGITS`` significant digits was
printed by a program, not typed (``0.16666666666666666`` is ``1/6`` written out by
Python), and it becomes the rational of smallest denominator that rounds to it, ``1/6``.
Every decimal of at most 15 digits is read as itself, since no simpler rational lies that
close to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from .. import tolerances
from ..choices import ArithmeticName
from ..errors import GeometryError, OptionError

__all__ = ["Arithmetic", "FLOAT", "EXACT", "arithmetic", "to_rational", "read_rational", "slack_sign"]


def to_rational(value: Any) -> Fraction:
    """Convert a number to an exact rational (shortest decimal that rounds to a float)."""
    if isinstance(value, Fraction):
        return value
    if isinstance(value, (int, np.integer)):
        return Fraction(int(value))
    number = float(value)
    if not np.isfinite(number):
        raise GeometryError(f"cannot convert {value!r} to a rational")
    return Fraction(repr(number))


def read_rational(value: Any) -> Fraction:
    """A number of a scenario file as a rational: :func:`to_rational`, except that a float
    whose shortest decimal needs more than ``SHORT_DIGITS`` digits becomes the simplest
    rational that rounds to it.

    >>> read_rational(0.65), read_rational(1 / 6), read_rational(2.5e-7)
    (Fraction(13, 20), Fraction(1, 6), Fraction(1, 4000000))
    """
    exact = to_rational(value)
    if isinstance(value, (Fraction, int, np.integer)):
        return exact
    text = repr(float(value))
    mantissa = text.split("e")[0].replace("-", "").replace(".", "").strip("0")
    if len(mantissa) <= SHORT_DIGITS:
        return exact
    return _simplest_rounding_to(float(value))


#: Decimals of at most this many significant digits are read as written (every one of
#: them is the shortest decimal of the double it rounds to).
SHORT_DIGITS = 15


def _simplest_rounding_to(number: float) -> Fraction:
    """The rational of smallest denominator that rounds to the double *number* (not 0)."""
    size = abs(number)
    # The doubles' rounding interval: halfway to each neighbour (a tie may round away,
    # so the answer is checked and the double's shortest decimal is the fallback).
    lower = (Fraction(size) + Fraction(math.nextafter(size, 0.0))) / 2
    upper = (Fraction(size) + Fraction(math.nextafter(size, math.inf))) / 2
    simplest = _simplest_between(lower, upper)
    if float(simplest) != size:
        simplest = Fraction(repr(size))
    return simplest if number > 0 else -simplest


def _simplest_between(lower: Fraction, upper: Fraction) -> Fraction:
    """The rational of smallest denominator in ``[lower, upper]``, ``0 < lower <= upper``
    (continued fractions: the integer parts agree until an integer fits in between)."""
    whole = math.floor(lower)
    if whole == lower:
        return Fraction(whole)
    if whole + 1 <= upper:
        return Fraction(whole + 1)
    return whole + 1 / _simplest_between(1 / (upper - whole), 1 / (lower - whole))


def slack_sign(beta: Any, row: Any, point: Any) -> int:
    """The sign (-1, 0 or 1) of ``beta - row . point`` for rationals (or ints), exactly.

    The sum is kept over a common denominator of plain integers, without reducing it
    after each step as :class:`~fractions.Fraction` arithmetic does (its gcds are most of
    the cost); the denominator stays positive, so the numerator's sign is the answer.
    """
    num, den = beta.numerator, beta.denominator
    for a, v in zip(row, point):
        tn, td = a.numerator * v.numerator, a.denominator * v.denominator
        num, den = num * td - tn * den, den * td
    return (num > 0) - (num < 0)


@dataclass(frozen=True)
class Arithmetic:
    """One arithmetic mode: how numbers are stored and how predicates are decided.

    Attributes
    ----------
    name
        ``"float"`` or ``"exact"``.
    exact
        Whether predicates are decided exactly (every tolerance is zero).
    """

    name: str
    exact: bool

    @property
    def interior_tol(self) -> Any:
        """The sliver threshold, the same in both modes (see :mod:`navreach.tolerances`).

        Exact mode compares with the rational the constant is written as (``1/10**6``),
        not with the binary double nearest to it.
        """
        return _INTERIOR_TOL_EXACT if self.exact else tolerances.INTERIOR_TOL

    @property
    def contains_tol(self) -> float:
        # Exact mode compares with the integer 0: a Fraction compared with a float is
        # converted on every comparison.
        return 0 if self.exact else tolerances.CONTAINS_TOL

    @property
    def dtype(self) -> Any:
        return object if self.exact else np.float64

    def array(self, values: Any) -> np.ndarray:
        """An array of this mode's numbers (float64, or object array of Fractions)."""
        if not self.exact:
            return np.array(values, dtype=np.float64)
        raw = np.array(values, dtype=object)
        flat = [to_rational(v) for v in raw.ravel()]
        out = np.empty(raw.shape, dtype=object)
        out.ravel()[:] = flat
        return out

    def read(self, values: Any) -> np.ndarray:
        """Numbers of a scenario file as an array of this mode (exact: :func:`read_rational`)."""
        if not self.exact:
            return np.array(values, dtype=np.float64)
        raw = np.array(values, dtype=object)
        out = np.empty(raw.shape, dtype=object)
        out.ravel()[:] = [read_rational(v) for v in raw.ravel()]
        return out

    def zeros(self, shape: Any) -> np.ndarray:
        if not self.exact:
            return np.zeros(shape)
        out = np.empty(shape, dtype=object)
        out.fill(Fraction(0))
        return out


_INTERIOR_TOL_EXACT = to_rational(tolerances.INTERIOR_TOL)

FLOAT = Arithmetic(ArithmeticName.FLOAT.value, exact=False)
EXACT = Arithmetic(ArithmeticName.EXACT.value, exact=True)


def arithmetic(name: str | Arithmetic) -> Arithmetic:
    """The arithmetic mode called *name* (``"float"`` or ``"exact"``)."""
    if isinstance(name, Arithmetic):
        return name
    if name == ArithmeticName.FLOAT:
        return FLOAT
    if name == ArithmeticName.EXACT:
        return EXACT
    raise OptionError(f"unknown arithmetic {name!r}; expected 'float' or 'exact'")
