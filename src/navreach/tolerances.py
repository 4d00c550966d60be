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
    row with unit-norm rows, i.e. if it lies within this distance of every facet.  The
    merge screen (``geometry.union.clearly_not_convex``), which refuses a pair of pieces
    before any enumeration only when the hull of the two holds a ball outside both that
    the sliver rule must keep, takes this much off that ball's radius for rounding: it
    never needs a tolerance of its own.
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
SHARED_FACET_TOL
    The boundary of a union of planar pieces (the robust controller): an edge of one piece
    and an oppositely oriented edge of another are the same shared facet, inside the union,
    where the other edge's ends lie within this distance of the first edge's line; leftover
    bits of boundary shorter than this are dropped.  A gap this thin between two pieces is
    far below the sliver rule (INTERIOR_TOL) and is not part of any set navreach computes,
    yet 1e-7 is above the disagreement of two float pieces about a facet they share.
ROBUST_TOL
    The robust choice of u maximizes the margin of the next state (its distance to the
    boundary of R_{k-1}, in the scenario's metric).  For planar states and a scalar control
    the chosen u has a margin within this distance of the maximum (the maximum is found
    exactly; margins within ROBUST_TOL / 2 of the best are ties, broken towards u = 0, and
    the other half covers floating-point rounding).  In the units of the metric (metres for
    the hopper's default metric).
CANDIDATE_SLACK
    The robust controller collects the controls where the margin can be largest (see
    navreach.control); relative to the numbers involved, it keeps roots up to this far
    outside the range where they apply, treats smaller leading coefficients and negative
    discriminants as zero, and keeps boundary segments up to this much beyond the pruning
    bound.  Each of these can only add candidates, all of which are evaluated, so the
    slack never makes the choice worse; it keeps rounding from losing a real one.
DISC_TOL
    The largest disc inside a convex polygon (where a figure writes a band's k,
    ``geometry.planar.inscribed_disc``) is found among the solutions of every three of
    its edge equations: three edges whose system has a determinant below this are taken
    as having no common solution, a solution may exceed an edge by this much (relative to
    the polygon's size) for rounding, and radii within this of the best are equally
    good.  It places a label; nothing computed depends on it.
EXACT_FILTER
    Not a tolerance of any result: exact mode still decides every sign exactly.  When it
    needs the sign of a slack ``b - a . v`` (the region difference, the facets of
    ``Polytope.reduced``, the envelope of a merge, clipping a polygon) or of a turn of
    three points (the monotone-chain hull), it evaluates it in double precision first and
    recomputes with rationals only those within this much of zero, relative to
    ``|b| + |a| . |v|`` (for a turn, the sum of its products' sizes).  Converting the rationals to doubles
    and summing errs by at most about ``(n + 2) 2^-53`` of that size, far below 1e-10 for
    any dimension n below 10^5, so every other float sign is the exact one.  Merging two
    exact polygons is likewise refused in floats when their hull exceeds them by more than
    the merge allows plus this much of their areas; only closer calls use the rationals.
RELATION_INSET
    ``navreach simulate --policy relation-random`` draws its controls from the relation
    but draws again when the next state would lie within this distance (in the metric) of
    the boundary of R_{k-1}.  Every control of the relation keeps the task on track in
    exact arithmetic; in floating point a state in the rounding layer of the sets (within
    CONTAINS_TOL of a boundary) gets a relation widened by the tolerance, which the map
    amplifies stride after stride until the state falls outside every R_k.  A random
    choice drifts towards the boundary (each stride can cut the margin by a random
    factor), and in the narrowest funnels of the hopper's sets even the best margin then
    halves every stride.  1e-5 (ten micrometres of apex position) leaves room for more
    than a dozen such strides above CONTAINS_TOL; on 5580 random runs of gap.yaml and
    ledge.yaml it lost none, where 1e-7 lost 15.
TERRAIN_LENGTH_TOL
    Obstacles from terrain (navreach.terrain): x-lengths of the height profile are
    compared up to this much, in metres.  A flat run counts as ground when its extent is
    at least the ground run less this, and a run of empty scan bins is a gap when it is
    wider than the dropout limit plus this: bin edges are multiples of the bin width, and
    ``k * w`` rounds, so a run of exactly the limit must not flip on the last bit.  A
    nanometre is far below any bin width a scan can resolve.
TERRAIN_HULL_TOL
    The segments of a terrain feature are the edges of the upper convex hull of its
    profile.  A profile vertex less than this far (in metres) above the chord of its hull
    neighbours is taken to lie on it and is not a hull vertex, so that a flat top or the
    rim-to-rim chord of a gap stays one segment whatever the rounding of measured heights.
HEIGHT_TOL
    Heights of a hopper scenario (metres: the terrain, y_TD, the obstacle segments) that
    differ by no more than this are taken to be equal when ``navreach validate`` checks
    them against one another (``navreach.frame``): a segment lying on the terrain, or a
    terrain exactly at y_TD, is no warning.  Far below any height a scenario gives.
SHEAR_MATCH_TOL
    Apex-height modes (``navreach.heights``): the float maps ``f_{h,h'}`` and ``f_{j,h'}``
    of two modes are taken as one map after a shear of x by xdot (they differ only in the
    fall from the apex) when their entries agree to this, so that the pre-images of both
    modes are computed once.  The entries are the same sums of flight times, rounded in a
    different order (differences of about 1e-16); exact mode compares them exactly.
SWEEP_STEP_TOL
    An axis ``{from, to, step}`` of a study file includes ``to`` when it lies within this
    fraction of a step beyond the last whole step: ``from: 0.1, to: 0.8, step: 0.1``
    has 8 values although 0.7 / 0.1 is 6.999999999999999 in doubles.
"""

from __future__ import annotations

INTERIOR_TOL: float = 1e-6
CONTAINS_TOL: float = 1e-9
CLIP_TOL: float = 1e-12
CDD_ZERO: float = 1e-12
VOLUME_SCREEN_TOL: float = 1e-9
AGREEMENT_TOL: float = 1e-6
SHARED_FACET_TOL: float = 1e-7
ROBUST_TOL: float = 1e-9
RELATION_INSET: float = 1e-5
CANDIDATE_SLACK: float = 1e-9
EXACT_FILTER: float = 1e-10
TERRAIN_LENGTH_TOL: float = 1e-9
TERRAIN_HULL_TOL: float = 1e-9
HEIGHT_TOL: float = 1e-9
SHEAR_MATCH_TOL: float = 1e-12
SWEEP_STEP_TOL: float = 1e-9
DISC_TOL: float = 1e-12

__all__ = [
    "INTERIOR_TOL",
    "CONTAINS_TOL",
    "CLIP_TOL",
    "CDD_ZERO",
    "VOLUME_SCREEN_TOL",
    "AGREEMENT_TOL",
    "SHARED_FACET_TOL",
    "ROBUST_TOL",
    "RELATION_INSET",
    "CANDIDATE_SLACK",
    "EXACT_FILTER",
    "TERRAIN_LENGTH_TOL",
    "TERRAIN_HULL_TOL",
    "HEIGHT_TOL",
    "SHEAR_MATCH_TOL",
    "SWEEP_STEP_TOL",
    "DISC_TOL",
]
