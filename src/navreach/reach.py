"""The R_k recursion of Section 3 and the minimum-step partition.

``R_0 = G`` and ``R_{k+1} = Pre(R_k, U) n D \\ (O u G)``: the states from which a control
sequence first completes the task in exactly ``k`` steps.  ``P_0 = G`` and
``P_k = R_k \\ (R_0 u ... u R_{k-1})``: the states whose minimum number of steps is ``k``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

from . import tolerances
from .geometry import Polytope, Union, intersect_unions, merge_pieces, preimage_union, subtract
from .problem import NavigationProblem

__all__ = ["ReachSets", "StepReport", "reach_sets", "free_space"]


@dataclass(frozen=True)
class StepReport:
    """What one step of the recursion produced (passed to the progress callback)."""

    k: int
    R: Union
    P: Union
    seconds: float


@dataclass(eq=True)
class ReachSets:
    """The sets of the discrete navigation problem up to step K.

    Attributes
    ----------
    R
        ``R[k]`` for ``k = 0 .. K``, with ``R[0] = G``.
    P
        The minimum-step partition, ``P[0] = G``.
    fixed_point
        True when the recursion stopped because no new ``R_k`` can appear: ``R_K`` is empty
        or equals an earlier ``R_j`` (then the sequence repeats with period ``K - j``).
    repeats
        That ``j`` (``None`` when R_K is empty or no fixed point was reached).
    """

    R: list[Union]
    P: list[Union]
    fixed_point: bool
    repeats: int | None = None
    step_seconds: list[float] = field(default_factory=list)

    @property
    def K(self) -> int:
        """The number of steps computed."""
        return len(self.R) - 1


def free_space(problem: NavigationProblem) -> list[Polytope]:
    """Interior-disjoint pieces of ``D \\ (O u G)``, where R_k for k >= 1 must lie."""
    return merge_pieces(subtract([problem.domain], list(problem.obstacle.pieces) + list(problem.goal.pieces)))


def _find_repeat(R: list[Union], new: Union) -> int | None:
    """The first j >= 1 with ``R_j = new`` as sets (cheap volume screen first)."""
    vol = new.volume()
    for j in range(1, len(R)):
        old = R[j]
        if abs(old.volume() - vol) > tolerances.VOLUME_SCREEN_TOL * (1.0 + vol):
            continue
        if old.same_set(new):
            return j
    return None


def reach_sets(
    problem: NavigationProblem,
    max_steps: int,
    progress: Callable[[StepReport], None] | None = None,
) -> ReachSets:
    """Compute ``R_0 .. R_K`` and ``P_0 .. P_K`` for ``K <= max_steps``.

    Stops early, with ``fixed_point=True``, when ``R_k`` is empty or equals an earlier
    ``R_j``: from then on every ``R_k`` repeats one already computed, so the union of
    the R_k has stopped growing and the partition is complete.

    Parameters
    ----------
    problem
        The discrete navigation problem.
    max_steps
        K, the largest number of steps to compute.
    progress
        Called once per step with a :class:`StepReport`.
    """
    arith, n = problem.arith, problem.system.n
    free = free_space(problem)
    R = [problem.goal]
    P = [problem.goal]
    seconds: list[float] = [0.0]
    fixed, repeats = False, None
    for k in range(1, max_steps + 1):
        t0 = time.perf_counter()
        pre = preimage_union(R[-1].pieces, problem.system, problem.controls, problem.domain)
        Rk = Union(merge_pieces(intersect_unions(pre, free)), arith, n)
        # P_k = R_k \ (R_0 u ... u R_{k-1}): subtracting the few large R_j pieces, largest
        # first, fragments less than subtracting the partition built so far.
        earlier = [p for Rj in sorted(R, key=Union.volume, reverse=True) for p in Rj.pieces]
        Pk = Union(merge_pieces(subtract(list(Rk.pieces), earlier)), arith, n)
        if Rk.is_empty():
            fixed = True
        else:
            repeats = _find_repeat(R, Rk)
            fixed = repeats is not None
        R.append(Rk)
        P.append(Pk)
        seconds.append(time.perf_counter() - t0)
        if progress is not None:
            progress(StepReport(k, Rk, Pk, seconds[-1]))
        if fixed:
            break
    return ReachSets(R, P, fixed, repeats, seconds)
