"""Plain reference implementation of the navreach reachable-set recursion.

This module recomputes the k-step reachable sets of a discrete navigation
problem (paper, Sections 2-4) with the ``polytope`` package from PyPI
(tulip-control toolbox, pinned to 0.2.5 in the ``bench`` extra), in floating
point, using the toolbox the way a typical user would.  It exists so that
``make bench`` can time it next to the navreach engine; it is deliberately not
optimised.

The recursion
-------------
For the affine system ``q+ = A q + B u + c`` with ``u`` in
``U = {u : HU u <= hU}`` on the bounded domain ``D = {q : HD q <= hD}``::

    G, O        <- G ∩ D, O ∩ D                (both unions of polytopes)
    R_0         =  G
    R_{k+1}     =  (Pre(R_k) ∩ D) \\ (O ∪ G)
    P_0 = G,  P_k = R_k \\ (R_0 ∪ ... ∪ R_{k-1})

where, for every convex piece ``{x : H x <= h}`` of ``R_k``, ``Pre(piece) ∩ D``
is the projection onto ``q`` of the lifted polytope::

    {(q, u) : H A q + H B u <= h - H c,  HU u <= hU,  HD q <= hD}.

The projection is ``polytope.projection(lifted, dim=[1, ..., n])`` with the
toolbox's own solver choice (``solver=None``): it picks Fourier-Motzkin when at
most two coordinates are eliminated (every problem here has one input), the
vertex-projection "exthull" for small ambient dimensions and "iterhull"
otherwise.  The projected pieces are merged with ``polytope.union(...,
check_convex=True)`` (the ``Region + Polytope`` operator), which keeps the
pieces pairwise disjoint, so summing piece areas gives the area of the union.
Differences are ``Region.diff`` (``polytope.mldivide``).  All tolerances are
the toolbox defaults (``ABS_TOL = 1e-7``).

Toolbox behaviour a user of this module should know about (polytope 0.2.5)
--------------------------------------------------------------------------
* ``Polytope.volume`` / ``Region.volume`` / ``polytope.volume`` are Monte Carlo
  estimates (500 random samples per 2-D piece, unseeded), and so is the
  truthiness of a ``Polytope`` or ``Region`` (``__bool__`` tests
  ``volume > 0``) and ``is_subset`` / ``==``.  Nothing here relies on them;
  :func:`region_volume` computes exact areas from the vertices instead.
* Unbounded polyhedra are silently treated as empty: the Chebyshev-ball LP is
  unbounded, and ``cheby_ball`` reports radius 0.  Hence
  ``D.intersect(halfspace)`` returns an *empty* polytope and
  ``projection`` of an unbounded lifted polytope returns an empty polytope.
  Obstacle and goal pieces (which may be unbounded) are therefore clipped to
  ``D`` by stacking their inequalities with those of ``D`` and calling
  ``polytope.reduce``, and the rows of ``D`` are included in the lifted
  polytope before projecting; both are the same sets as the formulas above.
* ``polytope.projection`` of a ``Region`` raises ``TypeError`` (it starts from
  ``Polytope()`` and uses ``+``, which ``Polytope`` does not define), so the
  pieces are projected one at a time.
* ``polytope.union(a, b)`` returns ``b`` itself (a ``Polytope``) when ``a`` is
  empty; results are wrapped back into a ``Region`` here.
* Without ``cvxopt`` the toolbox logs "failed to import `cvxopt.glpk`" and
  "will use `scipy.optimize.linprog`" on import; every LP then goes through
  ``scipy.optimize.linprog``, which dominates the run time.
* It is slow: the default hopper problem with K = 20 takes roughly 8-9
  minutes, single-threaded, over 90% of it inside ``scipy.optimize.linprog``
  (one small LP per Chebyshev ball, redundancy or bounding-box test; a
  profile of K = 12 counted about 15,000 of them).  R_k stays a single
  convex piece here; nearly all of the time is in ``Region.diff`` for
  P_k = R_k \\ (R_0 ∪ ... ∪ R_{k-1}), because ``mldivide`` merges its output
  with ``union(check_convex=True)``, whose ``is_convex``/``envelope`` tests
  cost many LPs for every pair of pieces.
* ``union(check_convex=True)`` removes pieces from a list with
  ``list.remove``, which compares polytopes with ``Polytope.__eq__``, i.e. a
  Monte Carlo subset test in both directions.  Two different pieces that
  differ only by a thin sliver can compare equal, and then the wrong piece is
  removed.  This did not happen on the bench problems (the areas agree with
  an independent exact polygon computation), but the toolbox itself does not
  guarantee this.
* ``envelope`` of a nonconvex pair of pieces can be unbounded; ``reduce``
  then computes an infinite bounding box and numpy emits
  ``RuntimeWarning: invalid value encountered in dot/subtract``
  (polytope.py, in ``reduce``).  This does no harm here: the pair is just
  reported as not convex.

Run ``python bench/reference_polytope.py`` to compute the default hopper gap
problem for K = 20 and print the time and, per k, the number of pieces and the
area of R_k and P_k.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import polytope as pc
from scipy.spatial import ConvexHull, QhullError

__all__ = ["compute_reference", "region_volume", "hopper_problem", "main"]


# --------------------------------------------------------------------------
# small helpers
# --------------------------------------------------------------------------
def _as_region(obj) -> pc.Region:
    """Wrap the Polytope/Region returned by a polytope operation as a Region."""
    if isinstance(obj, pc.Region):
        return obj
    if pc.is_empty(obj):
        return pc.Region()
    return pc.Region([obj])


def _clip(H, h, HD, hD):
    """The polytope {x : H x <= h, HD x <= hD}, possibly empty.

    Stacks the inequalities instead of calling ``Polytope.intersect``, which
    returns an empty polytope whenever one operand is unbounded.
    """
    H = np.atleast_2d(np.asarray(H, dtype=float))
    h = np.asarray(h, dtype=float).ravel()
    poly = pc.Polytope(np.vstack([H, HD]), np.hstack([h, hD]))
    return pc.reduce(poly)


def _pieces(sets, HD, hD):
    """Clip each (H, h) of a union to D; keep the full-dimensional pieces."""
    out = []
    for H, h in sets:
        poly = _clip(H, h, HD, hD)
        if not pc.is_empty(poly) and pc.is_fulldim(poly):
            out.append(poly)
    return out


def _pre_in_domain(piece, A, B, c, HU, hU, HD, hD):
    """Pre(piece) ∩ D as one polytope, by projecting the lifted polytope."""
    n, m = B.shape
    H, h = piece.A, piece.b
    lifted_A = np.vstack([
        np.hstack([H @ A, H @ B]),
        np.hstack([np.zeros((HU.shape[0], n)), HU]),
        np.hstack([HD, np.zeros((HD.shape[0], m))]),
    ])
    lifted_b = np.hstack([h - H @ c, hU, hD])
    lifted = pc.Polytope(lifted_A, lifted_b)
    return pc.projection(lifted, list(range(1, n + 1)))


# --------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------
def compute_reference(A, B, c, U, D, G, O, K, partition: bool = True) -> dict:
    """R_0..R_K and P_0..P_K of the discrete navigation problem, with polytope.

    ``U`` and ``D`` are ``(H, h)`` pairs, ``G`` and ``O`` are lists of
    ``(H, h)`` pairs (unions; pieces may be unbounded), ``K`` the number of
    steps.  Returns ``{"R": [Region] * (K+1), "P": [Region] * (K+1),
    "seconds": float}``; ``seconds`` is the wall time of the whole
    computation, including clipping G and O to D.  With ``partition=False``
    only the R_k are computed (``"P"`` is then empty): the recursion alone,
    without the minimum-step partition, whose region differences dominate
    the full run.
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(n, -1)
    c = np.asarray(c, dtype=float).reshape(n)
    HU = np.atleast_2d(np.asarray(U[0], dtype=float))
    hU = np.asarray(U[1], dtype=float).ravel()
    HD = np.atleast_2d(np.asarray(D[0], dtype=float))
    hD = np.asarray(D[1], dtype=float).ravel()
    K = int(K)

    t0 = time.perf_counter()

    # Goal: a union, made of disjoint pieces so that areas add up.
    goal = pc.Region()
    for piece in _pieces(G, HD, hD):
        goal = _as_region(pc.union(goal, piece, check_convex=True))
    obstacle = pc.Region(_pieces(O, HD, hD))
    forbidden = obstacle.union(goal)  # O ∪ G (overlaps do not matter here)

    R = [goal]
    P = [goal] if partition else []
    covered = goal  # R_0 ∪ ... ∪ R_{k-1}
    for _ in range(K):
        pre = pc.Region()
        for piece in R[-1]:
            proj = _pre_in_domain(piece, A, B, c, HU, hU, HD, hD)
            if pc.is_empty(proj) or not pc.is_fulldim(proj):
                continue
            pre = _as_region(pc.union(pre, proj, check_convex=True))
        r_next = _as_region(pre.diff(forbidden)) if len(pre) else pc.Region()
        R.append(r_next)
        if not partition:
            continue
        p_next = _as_region(r_next.diff(covered)) if len(r_next) else pc.Region()
        P.append(p_next)
        covered = _as_region(covered.union(r_next))

    seconds = time.perf_counter() - t0
    return {"R": R, "P": P, "seconds": seconds}


def region_volume(region) -> float:
    """Exact volume (area in 2-D) of a Region or Polytope: sum over its pieces.

    Uses the vertices from ``polytope.extreme`` and ``scipy.spatial.ConvexHull``
    rather than polytope's Monte Carlo ``volume``.  Assumes the pieces are
    bounded and pairwise disjoint (as produced by :func:`compute_reference`).
    """
    pieces = [region] if isinstance(region, pc.Polytope) else list(region)
    total = 0.0
    for piece in pieces:
        if pc.is_empty(piece) or not pc.is_fulldim(piece):
            continue
        verts = pc.extreme(piece)
        if verts is None:
            continue
        verts = np.asarray(verts, dtype=float)
        dim = verts.shape[1]
        if dim == 1:
            total += float(verts.max() - verts.min())
            continue
        if verts.shape[0] < dim + 1:
            continue
        try:
            total += float(ConvexHull(verts).volume)
        except QhullError:  # degenerate (flat) piece
            continue
    return total


def hopper_problem(apex_height=0.65, touchdown_height=0.32, stance_time=0.2,
                   accel_limits=(-0.5, 0.5), gravity=9.81, direction=1,
                   segments=(((1.0, 0.32), (1.3, 0.32)),),
                   domain=((-1.0, 2.0), (-1.5, 1.5))):
    """The paper's Section 4 leaping problem at constant apex height.

    State ``q = (x, xdot)``, input ``u`` = horizontal stance acceleration.
    Returns ``(A, B, c, U, D, G, O)``: ``U`` and ``D`` as ``(H, h)``, ``G`` a
    one-element list (the goal polytope, the paper's strict inequalities
    closed) and ``O`` the list of the six obstacle polyhedra of every segment.
    """
    y, y_td, u_t, g = (float(apex_height), float(touchdown_height),
                       float(stance_time), float(gravity))
    sigma = float(direction)
    if sigma not in (1.0, -1.0):
        raise ValueError("direction must be +1 or -1")
    if y <= y_td:
        raise ValueError("apex height must exceed the touchdown height")

    # Apex map, Equation (2).
    s = math.sqrt(2.0 / g * (y - y_td))
    A = np.array([[1.0, u_t + 2.0 * s], [0.0, 1.0]])
    B = np.array([[u_t * s + u_t ** 2 / 2.0], [u_t]])
    c = np.zeros(2)

    u_min, u_max = (float(v) for v in accel_limits)
    U = (np.array([[1.0], [-1.0]]), np.array([u_max, -u_min]))

    (x_lo, x_hi), (v_lo, v_hi) = domain
    D = (np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]]),
         np.array([x_hi, -x_lo, v_hi, -v_lo], dtype=float))

    def geq(rows, rhs):
        """{q : rows q >= rhs} as (H, h) with H q <= h."""
        return -np.asarray(rows, dtype=float), -np.asarray(rhs, dtype=float)

    goal_rows, goal_rhs = [], []
    obstacles = []
    for seg in segments:
        (x1, y1), (x2, y2) = sorted(tuple(map(float, p)) for p in seg)
        if y <= max(y1, y2):
            raise ValueError("apex height must exceed the segment endpoints")
        s1 = math.sqrt(2.0 / g * (y - y1))
        s2 = math.sqrt(2.0 / g * (y - y2))
        goal_rows += [[1.0, sigma * s1], [-1.0, sigma * s1],
                      [1.0, sigma * s2], [-1.0, sigma * s2]]
        goal_rhs += [x1, -x1, x2, -x2]
        obstacles += [
            geq([[1.0, s1], [-1.0, -s2]], [x1, -x2]),
            geq([[-1.0, -s1], [1.0, s2]], [-x1, x2]),
            geq([[-1.0, s1], [1.0, -s2]], [-x1, x2]),
            geq([[1.0, -s1], [-1.0, s2]], [x1, -x2]),
            geq([[sigma, -sigma * s1]], [sigma * x1]),
            geq([[sigma, -sigma * s2]], [sigma * x2]),
        ]
    G = [geq(goal_rows, goal_rhs)]
    return A, B, c, U, D, G, obstacles


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(
        description="polytope reference for the default hopper gap problem")
    parser.add_argument("-K", type=int, default=20, help="number of steps")
    args = parser.parse_args(argv)

    A, B, c, U, D, G, O = hopper_problem()
    out = compute_reference(A, B, c, U, D, G, O, args.K)
    print(f"polytope {pc.__version__}: K = {args.K} in {out['seconds']:.3f} s")
    print(f"{'k':>3} {'R pieces':>9} {'R area':>12} {'P pieces':>9} {'P area':>12}")
    for k, (r, p) in enumerate(zip(out["R"], out["P"])):
        print(f"{k:>3} {len(r):>9} {region_volume(r):>12.6f} "
              f"{len(p):>9} {region_volume(p):>12.6f}")


if __name__ == "__main__":
    main()
