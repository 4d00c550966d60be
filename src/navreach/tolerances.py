"""Every numerical tolerance navreach uses, in one place.

Float mode decides geometric predicates up to these tolerances; exact mode (GMP rationals)
decides them exactly, which is the same rule with every tolerance set to zero.  All values
are in the units of the state (metres and metres per second for the hopper) and are
absolute: the bundled scenarios live within a few units of the origin.

INTERIOR_TOL
    A convex piece is a set only if it contains a ball of radius larger than this
    (Euclidean norm in float mode; in exact mode the radius, measured in the 1-norm of the
    constraint rows, must be positive).  Thinner pieces (slivers, facets, points) are
    dropped.  This is the rule that removes the lower-dimensional by-products of set
    differences.
CONTAINS_TOL
    A point is in a closed polytope ``A x <= b`` if ``A x <= b + CONTAINS_TOL`` holds row by
    row with unit-norm rows, i.e. if it lies within this distance of every facet.
CLIP_TOL
    When a polygon is clipped by a halfplane (float mode, in the plane), a vertex within
    this distance of the line is taken to lie on it, so that clipping never creates two
    vertices closer than this.
CDD_ZERO
    A halfspace normal that cdd's float arithmetic returns with every entry below this in
    magnitude is the trivial row ``1 >= 0`` with rounding noise, and is dropped.
MERGE_TOL
    Two pieces are merged when the convex hull of their union exceeds the union by no piece
    whose inscribed radius exceeds INTERIOR_TOL; this is the same threshold, named for the
    documentation.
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

INTERIOR_TOL: float = 1e-9
CONTAINS_TOL: float = 1e-9
CLIP_TOL: float = 1e-12
CDD_ZERO: float = 1e-12
MERGE_TOL: float = INTERIOR_TOL
VOLUME_SCREEN_TOL: float = 1e-9
AGREEMENT_TOL: float = 1e-6

__all__ = ["INTERIOR_TOL", "CONTAINS_TOL", "CLIP_TOL", "CDD_ZERO", "MERGE_TOL", "VOLUME_SCREEN_TOL", "AGREEMENT_TOL"]
