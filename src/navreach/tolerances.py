"""Every numerical tolerance navreach uses, in one place.

Float mode decides geometric predicates up to these tolerances; exact mode (GMP rationals)
decides them exactly, which is the same rule with the containment tolerances set to zero.
The sliver rule (INTERIOR_TOL) is the same in both modes.  All values
are in the units of the state (metres and metres per second for the hopper) and are
absolute: the bundled scenarios live within a few units of the origin.

INTERIOR_TOL
    The sliver rule.  A convex piece is a set only if it contains an axis-aligned cube of
    half-width larger than this (the Chebyshev LP with 1-norm row weights; the largest
    inscribed Euclidean ball then has a radius at least this).  Thinner pieces (empty
    sets, facets, points, slivers) are dropped after every operation, in both modes:
    the sets navreach computes are unions of pieces at least 2 INTERIOR_TOL thick.  The
    rule is part of the problem, not of the arithmetic, so exact mode applies it too
    (and decides it exactly); that is what lets the two modes agree.  1e-6 (a micrometre
    of apex position) sits well above the resolution of cdd's float arithmetic, which
    merges vertices closer than about 1e-7, and well below anything a robot resolves.
CONTAINS_TOL
    A point is in a closed polytope ``A x <= b`` if ``A x <= b + CONTAINS_TOL`` holds row by
    row with unit-norm rows, i.e. if it lies within this distance of every facet.
CLIP_TOL
    When a polygon is clipped by a halfplane (float mode, in the plane), a vertex within
    this distance of the line is taken to lie on it, so that clipping never creates two
    vertices closer than this.
CDD_ZERO
    A halfspace normal that cdd's float arithmetic returns with every entry below this in
    magnitude is the trivial row ``1 >= 0`` with rounding noise, and is dropped.  In a
    pre-image ``H A`` under a singular ``A``, a row shorter than this relative to its
    inputs is rounding noise too, and is taken to be zero.
VOLUME_SCREEN_TOL
    Before two unions are compared as sets (the fixed-point test of the recursion), their
    float volumes are compared; volumes that differ by more than this, relative to
    ``1 + volume``, prove the sets differ.  It only skips work: equal volumes still go
    through the exact (or tolerance-based) set comparison.
AGREEMENT_TOL
    Float and exact results are compared on sample states: a state may be classified
    differently only if it lies within this distance of a boundary of one of the sets.
"""

from __future__ import annotations

INTERIOR_TOL: float = 1e-6
CONTAINS_TOL: float = 1e-9
CLIP_TOL: float = 1e-12
CDD_ZERO: float = 1e-12
VOLUME_SCREEN_TOL: float = 1e-9
AGREEMENT_TOL: float = 1e-6

__all__ = ["INTERIOR_TOL", "CONTAINS_TOL", "CLIP_TOL", "CDD_ZERO", "VOLUME_SCREEN_TOL", "AGREEMENT_TOL"]
