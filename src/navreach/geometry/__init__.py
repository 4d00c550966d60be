"""The geometry engine: convex polytopes, unions of them, and affine pre-images.

This package is the only one that imports cdd (in :mod:`.enumeration`).
"""

from .affine import AffineSystem, preimage, preimage_union
from .arithmetic import EXACT, FLOAT, Arithmetic, arithmetic, to_rational
from .enumeration import exact_retries
from .polytope import Polytope
from .pontryagin import minkowski_sum, pontryagin_difference
from .union import Union, difference, disjoint_union, intersect_unions, keep_piece, merge_pieces, subtract, try_merge

__all__ = [
    "Arithmetic",
    "FLOAT",
    "EXACT",
    "arithmetic",
    "to_rational",
    "exact_retries",
    "Polytope",
    "Union",
    "AffineSystem",
    "preimage",
    "preimage_union",
    "keep_piece",
    "difference",
    "subtract",
    "disjoint_union",
    "intersect_unions",
    "merge_pieces",
    "try_merge",
    "minkowski_sum",
    "pontryagin_difference",
]
