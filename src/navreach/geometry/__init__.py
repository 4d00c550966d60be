"""The geometry engine: convex polytopes, unions of them, and affine pre-images.

This package is the only one that imports cdd (in :mod:`.enumeration`).  Its names are
imported on first use (PEP 562), so that a module that needs only the number types of
:mod:`.arithmetic` or the plane helpers of :mod:`.planar` (``navreach validate`` reading a
scenario) does not load cdd and the polytope engine.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazyload import lazy_exports
from .arithmetic import EXACT, FLOAT, Arithmetic, arithmetic, to_rational

#: Where each name that is not in :mod:`.arithmetic` lives.
_EXPORTS = {
    "exact_retries": "enumeration",
    "Polytope": "polytope",
    "Union": "union",
    "AffineSystem": "affine",
    "preimage": "affine",
    "preimage_union": "affine",
    "linear_image": "affine",
    "keep_piece": "union",
    "difference": "union",
    "subtract": "union",
    "disjoint_union": "union",
    "intersect_unions": "union",
    "merge_pieces": "union",
    "merge_new": "union",
    "try_merge": "union",
    "minkowski_sum": "pontryagin",
    "pontryagin_difference": "pontryagin",
}

__all__ = ["Arithmetic", "FLOAT", "EXACT", "arithmetic", "to_rational", *_EXPORTS]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals(), __all__)


if TYPE_CHECKING:  # the same names, for type checkers and editors (re-exported through __all__)
    from .affine import AffineSystem, linear_image, preimage, preimage_union  # noqa: F401
    from .enumeration import exact_retries  # noqa: F401
    from .polytope import Polytope  # noqa: F401
    from .pontryagin import minkowski_sum, pontryagin_difference  # noqa: F401
    from .union import Union, difference, disjoint_union, intersect_unions, keep_piece, merge_new, merge_pieces, subtract, try_merge  # noqa: F401
