"""Affine maps ``q+ = A q + B u + c`` and the pre-image of sets under them."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .. import tolerances
from ..errors import GeometryError
from .arithmetic import FLOAT, Arithmetic
from .enumeration import v_to_h
from .polytope import Polytope
from .union import disjoint_union, keep_piece, merge_pieces

__all__ = ["AffineSystem", "preimage", "preimage_union", "linear_image"]


class AffineSystem:
    """The control system ``q+ = A q + B u + c`` (the paper's ``f``; math names as there).

    Parameters
    ----------
    A, B, c
        System matrices: *A* is n x n, *B* n x m and *c* has n entries.
    arith
        The arithmetic mode of the matrices.
    """

    __slots__ = ("A", "B", "c", "arith")

    def __init__(self, A: Any, B: Any, c: Any, arith: Arithmetic = FLOAT) -> None:
        self.arith = arith
        self.A = arith.array(A)
        self.B = arith.array(B)
        self.c = arith.array(c).reshape(-1)
        n = self.A.shape[0]
        if self.A.shape != (n, n) or self.B.ndim != 2 or self.B.shape[0] != n or self.c.shape != (n,):
            raise GeometryError(f"system shapes do not fit: A {self.A.shape}, B {self.B.shape}, c {self.c.shape}")

    @property
    def n(self) -> int:
        """State dimension."""
        return int(self.A.shape[0])

    @property
    def m(self) -> int:
        """Control dimension."""
        return int(self.B.shape[1])

    def step(self, q: Any, u: Any) -> np.ndarray:
        """``A q + B u + c`` for one state and control (or rows of states and controls)."""
        q = np.asarray(q)
        u = np.asarray(u)
        return (self.A.dot(q.T) + self.B.dot(u.T)).T + self.c

    def to(self, arith: Arithmetic) -> AffineSystem:
        if arith == self.arith:
            return self
        conv = (lambda a: a) if arith.exact else (lambda a: a.astype(np.float64))
        return AffineSystem(conv(self.A), conv(self.B), conv(self.c), arith)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, AffineSystem):
            return NotImplemented
        return self.arith == other.arith and all(
            x.shape == y.shape and bool(np.all(x == y))
            for x, y in ((self.A, other.A), (self.B, other.B), (self.c, other.c))
        )

    __hash__ = None  # type: ignore[assignment]


def preimage(target: Polytope, system: AffineSystem, controls: Polytope, domain: Polytope) -> Polytope | None:
    """``Pre(target, U) n D = {q in D : A q + B u + c in target for some u in U}``.

    Since ``A q + B u + c in T`` exactly when ``A q + c in T + (-B U)`` (Minkowski sum), the
    pre-image is the halfspace description ``H (A q + c) <= h`` of that sum, whose vertices
    are the sums of vertices (halfspace enumeration by cdd).  This holds for any A, also a
    singular one.  Returns None when the pre-image has empty interior within D.

    A later bounded additive disturbance enters here, as a Pontryagin difference of the
    target, without touching the recursion.
    """
    arith = target.arith
    shifts = -(system.B.dot(controls.vertices.T)).T  # -B w for each vertex w of U
    pts = (target.vertices[:, None, :] + shifts[None, :, :]).reshape(-1, system.n)
    H, h, full = v_to_h(arith, pts)
    if not full:
        return None
    HA = H.dot(system.A)
    if not arith.exact:
        # A singular A leaves rows of pure rounding noise; they are 0 q <= h' and are zeroed
        # so that the constructor does not scale the noise up to a unit normal.
        size = float(np.abs(system.A).max()) or 1.0
        HA[np.linalg.norm(HA, axis=1) <= tolerances.CDD_ZERO * size * np.linalg.norm(H, axis=1)] = 0.0
    pre = Polytope(np.vstack([HA, domain.A]), np.concatenate([h - H.dot(system.c), domain.b]), arith)
    if pre.dim == 2:
        # The vertices, which every use of the piece needs, decide the sliver rule in the
        # plane without the interior LP (Polytope.has_interior).
        pre.vertices
    return keep_piece(pre)


def preimage_union(
    targets: Sequence[Polytope], system: AffineSystem, controls: Polytope, domain: Polytope, envelope_merge: bool = True
) -> list[Polytope]:
    """Interior-disjoint pieces of ``Pre(u targets, U) n D``, merged.

    The pre-images of the pieces overlap.  With *envelope_merge* overlapping pre-images
    whose union is convex are first merged by their envelopes, which leaves the fewest
    pieces and pays for a few targets (the nominal R_k have one to three pieces); for many
    targets (the eroded sets of the robust recursion) its test of every pair dominates,
    and the disjoint union of the pre-images, largest first, is faster for the same set.
    """
    pres = [p for p in (preimage(t, system, controls, domain) for t in targets) if p is not None]
    if envelope_merge:
        return merge_pieces(disjoint_union(merge_pieces(pres, disjoint=False)))
    pres.sort(key=Polytope.volume, reverse=True)
    return merge_pieces(disjoint_union(pres))


def linear_image(polytope: Polytope, M: Any, M_inv: Any) -> Polytope:
    """``M P = {M q : q in P}`` for an invertible matrix M, given with its inverse.

    The rows are ``A M^-1 q <= b`` and the vertices ``M v``: no enumeration.  A linear
    bijection maps facets to facets, so the image of the reduced polytope is reduced; its
    rows are scaled as :meth:`Polytope.reduced` scales them (unit length in float, a
    largest entry of 1 in exact mode).  *M* and *M_inv* must be in the polytope's number
    type (exact inverses in exact mode).

    >>> square = Polytope.from_box([0, 0], [1, 1])
    >>> sheared = linear_image(square, [[1.0, 2.0], [0.0, 1.0]], [[1.0, -2.0], [0.0, 1.0]])
    >>> sorted(map(tuple, sheared.vertices.round(6).tolist())), round(sheared.volume(), 6)
    ([(0.0, 0.0), (1.0, 0.0), (2.0, 1.0), (3.0, 1.0)], 1.0)
    """
    arith = polytope.arith
    P = polytope.reduced()
    A, b = P.A.dot(arith.array(M_inv)), P.b
    if arith.exact:
        scale = np.array([max(abs(v) for v in row) for row in A], dtype=object)
    else:
        scale = np.linalg.norm(A, axis=1)
    A, b = A / scale[:, None], b / scale
    M = arith.array(M)
    V = P.vertices.dot(M.T)
    if P.dim == 2 and M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0] < 0:
        V = V[::-1]  # a reflection: the vertices stay counter-clockwise
    return Polytope.from_arrays(A, b, arith, vertices=V, minimal=True)
