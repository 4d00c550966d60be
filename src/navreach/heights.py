"""The R^h_k recursion of apex-height modes and its minimum-step partition per mode.

The hopper's apex height is a discrete mode h beside the planar state q = (x, xdot): each
stride picks u and an allowed next height h' (see :mod:`navreach.problem`,
:class:`~navreach.problem.HeightProblem`).  Mode h has its LBA goal and obstacle sets
``G_h`` and ``O_h``, and one affine map ``f_{h,h'}`` per allowed h'.  The sets::

    R^h_0 = G_h,
    R^h_{k+1} = U_{h'} Pre_{h,h'}(R^{h'}_k, U) n D \\ (O_h u G_h)

hold the states of mode h from which a sequence of controls and heights first completes
the task in exactly k strides.  For one height this is the paper's recursion of Section 3
(:func:`navreach.reach.reach_sets`), set for set and piece for piece.  The names ``R``,
``P``, ``G``, ``O`` follow the paper.

``P^h_k = R^h_k \\ (R^h_0 u ... u R^h_{k-1})``: the states of mode h whose fewest strides
are k.  Theorem 1's relation becomes one set of controls per next height:
``U_{(h,q),k} = {(h', u) : f_{h,h'}(q, u) in R^{h'}_{k-1}}`` (:meth:`HeightSets.target`).

Stopping rule, as for a course (:mod:`navreach.course`): the modes' sets at step k depend
only on the modes' sets at step k-1, so once the tuple ``(R^1_k, ..., R^m_k)`` equals an
earlier tuple (every mode repeats at the same j) or every mode's R_k is empty, no new set
can appear: the recursion stops there (a fixed point), or at K = ``max_steps``.

Robust modes (a problem with a disturbance set W, ``q+ = f_{h,h'}(q, u) + w``): the same
recursion with the robust pre-image of :mod:`navreach.reach`, on cumulative sets.  With
``E^h_k = C^h_k (-) W``::

    C^h_0 = G_h,
    C^h_{k+1} = G_h u [U_{h'} Pre_{h,h'}(E^{h'}_k, U) n D \\ O_h]

From a state of ``C^h_k`` the task is done within k strides whatever the disturbance,
choosing the next height each stride.  The sets only grow; the recursion stops when every
mode's ``C_k = C_{k-1}``.  ``R`` holds the ``C^h_k``, ``P^h_k = C^h_k \\ C^h_{k-1}`` and
``E`` the ``E^h_k``, where a stride from ``P^h_{k+1}`` to height h' must put
``f_{h,h'}(q, u)``.  For one height these are :func:`navreach.reach.reach_sets`' robust
sets, piece for piece.

The maps of two modes differ only in the fall from the apex: ``f_{h,h'}`` is ``f_{j,h'}``
after a shear of x by xdot (:class:`_Group`).  So the modes that may go to the same next
heights (all of them, without ``max_height_change``) share one pooled pre-image per step,
computed once and sheared into each mode's frame: a step costs one pre-image per piece of
every ``R^{h'}_{k-1}`` and one disjoint union, not m of each.  The sets themselves grow
with m: the union of the pre-images of m maps has a sawtooth boundary (one tooth per plan
of heights, a few tenths of a millimetre each), and each tooth needs a convex piece of its
own (a convex piece meets at most one edge of a reflex chain), so the pieces, and the cost
of a step, grow with the number of height plans until the sets reach the domain's edges.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import tolerances
from .geometry import (
    Arithmetic,
    Polytope,
    Union,
    exact_retries,
    intersect_unions,
    linear_image,
    merge_pieces,
    preimage,
    preimage_union,
    subtract,
)
from .geometry.polytope import BOX_SLACK
from .problem import HeightProblem
from .reach import ModeRows, fixed_point, free_space, largest_first, merge_unless_kept, robust_mode_sets, union_of

__all__ = ["ModeSets", "HeightSets", "HeightStepReport", "ModePreimages", "height_sets"]


@dataclass(frozen=True)
class HeightStepReport:
    """What one step of the mode recursion produced (passed to the progress callback)."""

    k: int
    R: tuple[Union, ...]
    P: tuple[Union, ...]
    seconds: float
    exact_retries: int = 0


@dataclass(eq=True)
class ModeSets:
    """The sets of one apex-height mode up to step K.

    Attributes
    ----------
    R
        ``R[k]`` = ``R^h_k`` for ``k = 0 .. K`` (``R[0] = G_h``).
    P
        The minimum-step partition ``P^h_k``.
    won
        The union of every ``R^h_k``, from where the task can be done (within K), as the
        interior-disjoint pieces of the partition.
    E
        Robust modes only (None otherwise): ``E[k] = C^h_k (-) W``, where a stride from a
        state of ``P^{h''}_{k+1}`` to this height must land (``R`` then holds the
        cumulative ``C^h_k``).
    """

    R: list[Union]
    P: list[Union]
    won: Union
    E: list[Union] | None = None


@dataclass(eq=True)
class HeightSets:
    """The sets of every apex-height mode up to step K (one K for all modes).

    Attributes
    ----------
    modes
        One :class:`ModeSets` per apex height, lowest first.
    transitions
        For each mode h, the allowed next modes h' (as in the problem).
    fixed_point
        True when the recursion stopped because no new set can appear (see the module
        docstring).
    repeats
        The j with ``R^h_K = R^h_j`` for every h (None when every R_K is empty or no fixed
        point was reached).
    step_seconds
        Seconds spent on step k (entry 0 is 0).
    """

    modes: list[ModeSets]
    transitions: tuple[tuple[int, ...], ...]
    fixed_point: bool
    repeats: int | None = None
    step_seconds: list[float] = field(default_factory=list)

    @property
    def K(self) -> int:
        """The number of steps computed (the same in every mode)."""
        return len(self.modes[0].R) - 1

    @property
    def robust(self) -> bool:
        """Whether these are robust sets (every mode then has ``E``)."""
        return self.modes[0].E is not None

    def target(self, h: int, k: int, h_next: int) -> Union:
        """Where ``f_{h,h'}(q, u)`` must land from a state q of ``P^h_k`` (``k >= 1``) that
        goes to height h': ``R^{h'}_{k-1}`` (robust: ``E^{h'}_{k-1}``, so that
        ``f_{h,h'}(q, u) + w`` lies in ``C^{h'}_{k-1}`` for every w in W).

        Parameters
        ----------
        h
            The current mode.
        k
            The fewest strides from q, at least 1.
        h_next
            The next mode, one of ``transitions[h]``.
        """
        if k < 1:
            raise ValueError(f"k = {k}: a state of P_0 has done the task and needs no control")
        if h_next not in self.transitions[h]:
            raise ValueError(f"mode {h_next} cannot follow mode {h} (allowed: {list(self.transitions[h])})")
        target = self.modes[h_next]
        return target.E[k - 1] if target.E is not None else target.R[k - 1]


@dataclass(frozen=True)
class _Group:
    """Modes that may go to the same next heights, and so share one pooled pre-image.

    Mode h's maps are those of a reference mode j of the group after a shear:
    ``f_{h,h'}(q, u) = f_{j,h'}(N_h q, u)`` with ``N_h = [[1, d_h], [0, 1]]`` and
    ``d_h = tau_d(h) - tau_d(j)`` (the maps differ only in the fall from the apex, see
    :func:`navreach.hopper.apex_map_between`).  So
    ``Pre_{h,h'}(S) n D = N_h^-1 (Pre_{j,h'}(S) n N_h D)``: the union over h' is computed
    once, in mode j's frame, within `bound` (a polytope containing every ``N_h D``), and
    mapped to each mode of the group by ``N_h^-1``.  ``shears[i]`` is ``(N_h, N_h^-1)``
    of ``modes[i]``, None for the identity.
    """

    transitions: tuple[int, ...]
    reference: int
    modes: tuple[int, ...]
    shears: tuple[tuple[Any, Any] | None, ...]
    bound: Polytope


def _shear_between(problem: HeightProblem, h: int, j: int) -> Any | None:
    """d with ``f_{h,h'}(q, u) = f_{j,h'}(N q, u)``, ``N = [[1, d], [0, 1]]``, for every
    allowed h' of both modes (which must be the same), or None when the maps are not so
    related."""
    arith = problem.arith
    ours, theirs = problem.modes[h].systems, problem.modes[j].systems
    d = ours[0].A[0, 1] - theirs[0].A[0, 1]
    for f, g in zip(ours, theirs):
        if arith.exact:
            same = bool(np.all(f.B == g.B)) and bool(np.all(f.c == g.c))
            same = same and f.A[0, 0] == g.A[0, 0] == 1 and f.A[1, 0] == g.A[1, 0] == 0 and f.A[1, 1] == g.A[1, 1] == 1
            same = same and f.A[0, 1] - g.A[0, 1] == d
        else:
            close = tolerances.SHEAR_MATCH_TOL
            same = (
                np.allclose(f.B, g.B, rtol=0, atol=close)
                and np.allclose(f.c, g.c, rtol=0, atol=close)
                and np.allclose(f.A - g.A, [[0, d], [0, 0]], rtol=0, atol=close)
                and f.A[0, 0] == 1 and f.A[1, 0] == 0 and f.A[1, 1] == 1
            )
        if not same:
            return None
    return d


def _groups(problem: HeightProblem) -> list[_Group]:
    """The modes grouped by their allowed next heights (see :class:`_Group`).

    A mode whose maps are not a shear of its group's reference mode's forms a group of its
    own; so does every mode when each has its own next heights (a bound on the change of
    height).  A group of one mode has the identity and ``bound = D``: its pre-images are
    computed exactly as for one height.
    """
    arith = problem.arith
    by_transitions: dict[tuple[int, ...], list[int]] = {}
    for h, mode in enumerate(problem.modes):
        by_transitions.setdefault(mode.transitions, []).append(h)
    groups = []
    for transitions, members in by_transitions.items():
        j = members[0]
        shared, alone = [j], []
        shears: list[tuple[Any, Any] | None] = [None]
        for h in members[1:]:
            d = _shear_between(problem, h, j)
            if d is None:
                alone.append(h)
            elif d == 0:
                shared.append(h)
                shears.append(None)
            else:
                shared.append(h)
                shears.append((arith.array([[1, d], [0, 1]]), arith.array([[1, -d], [0, 1]])))
        if len(shared) == 1:
            bound = problem.domain
        else:
            V = problem.domain.vertices
            images = [V] + [V.dot(shear[0].T) for shear in shears if shear is not None]
            bound = Polytope.from_vertices(np.vstack(images), arith)
        groups.append(_Group(transitions, j, tuple(shared), tuple(shears), bound))
        groups.extend(_Group(transitions, h, (h,), (None,), problem.domain) for h in alone)
    return groups


def _pooled_preimage(problem: HeightProblem, group: _Group, previous: Sequence[Union], robust: bool = False) -> list[Polytope]:
    """Interior-disjoint pieces of ``U_{h'} Pre_{j,h'}(R^{h'}_{k-1}, U) n bound``, merged,
    for the reference mode j of *group*.

    The pre-images of every piece of every allowed ``R^{h'}_{k-1}`` are pooled and made
    disjoint in one go, as :func:`navreach.geometry.preimage_union` does for one map: for
    one allowed height these are its pieces exactly (so that one height is the paper's
    recursion piece for piece), and for several the pieces are not cut and merged twice.
    *previous* holds the ``E^{h'}_{k-1}`` of robust modes (*robust*).
    """
    mode = problem.modes[group.reference]
    if len(mode.transitions) == 1:
        # One height: exactly the paper's pre-image (robust: of the eroded set, as
        # navreach.reach computes it).
        (h_next,), (system,) = mode.transitions, mode.systems
        return preimage_union(previous[h_next].pieces, system, problem.controls, group.bound, envelope_merge=not robust)
    pres = [
        pre
        for h_next, system in zip(mode.transitions, mode.systems)
        for target in previous[h_next].pieces
        if (pre := preimage(target, system, problem.controls, group.bound)) is not None
    ]
    # Many overlapping pre-images: merging them pairwise by envelopes before the disjoint
    # union tests every overlapping pair and costs more than it saves (as for the robust
    # sets' many targets); the disjoint union, largest first, then one merge, is faster.
    pres.sort(key=Polytope.volume, reverse=True)
    return merge_pieces(_disjoint_union_near(pres))


class ModePreimages:
    """``U_{h'} Pre_{h,h'}(S_{h'}, U) n D`` for every mode h at once, as one step of
    :func:`height_sets` computes it (one pooled pre-image per :class:`_Group`, sheared into
    each mode's frame), for any sets ``S_{h'}`` per mode.

    Only the maps, U and D of *problem* are used, so that a course with apex heights
    (:mod:`navreach.courseheights`) takes, stage by stage, the pre-images the modes take.
    *robust*: the pre-images of robust sets (of the ``E^{h'}``), as
    :func:`navreach.reach.robust_mode_sets` asks for them.
    """

    def __init__(self, problem: HeightProblem, robust: bool = False) -> None:
        self.problem = problem
        self.robust = robust
        self.groups = _groups(problem)

    def __call__(self, previous: Sequence[Union]) -> list[list[Polytope]]:
        """Interior-disjoint pieces of ``U_{h'} Pre_{h,h'}(previous[h'], U) n D``, per mode h."""
        result: list[list[Polytope]] = [[] for _ in self.problem.modes]
        for group in self.groups:
            pooled = _pooled_preimage(self.problem, group, previous, self.robust)
            for h, shear in zip(group.modes, group.shears):
                result[h] = pooled if shear is None else [linear_image(p, shear[1], shear[0]) for p in pooled]
        return result


def _disjoint_union_near(polytopes: Sequence[Polytope]) -> list[Polytope]:
    """:func:`navreach.geometry.disjoint_union`, each polytope cut only by the pieces
    whose bounding boxes meet its own.

    The same pieces (a piece whose box is apart does not cut it), at a cost that follows
    the neighbours of each piece rather than all pieces so far: the pooled pre-images
    of many heights are many small teeth along the boundary of a few large pieces.
    """
    result: list[Polytope] = []
    lows = np.empty((0, 0))
    highs = np.empty((0, 0))
    for Q in polytopes:
        lo, hi = Q.box
        if result:
            # As boxes_overlap decides it, for all the pieces so far at once.
            slack = BOX_SLACK * (1.0 + np.abs(lo) + np.abs(hi) + np.abs(lows) + np.abs(highs))
            near = np.flatnonzero(np.all(lows <= hi + slack, axis=1) & np.all(highs >= lo - slack, axis=1)).tolist()
            pieces = subtract([Q], [result[i] for i in near])
        else:
            pieces = [Q]
        if pieces:
            result.extend(pieces)
            boxes = [p.box for p in pieces]
            lows = np.vstack([lows.reshape(-1, len(lo))] + [b[0][None, :] for b in boxes])
            highs = np.vstack([highs.reshape(-1, len(lo))] + [b[1][None, :] for b in boxes])
    return result


def height_sets(
    problem: HeightProblem,
    max_steps: int,
    progress: Callable[[HeightStepReport], None] | None = None,
) -> HeightSets:
    """Compute ``R^h_0 .. R^h_K`` and ``P^h_k`` of every apex-height mode.

    Stops early, with ``fixed_point=True``, by the stopping rule of the module docstring.

    Parameters
    ----------
    problem
        The modes, from :func:`navreach.problem.build_height_problem`.
    max_steps
        K, the largest number of strides to compute.
    progress
        Called once per step with a :class:`HeightStepReport`.

    Examples
    --------
    The paper's gap with a second, higher apex height:

    >>> from navreach.geometry import FLOAT
    >>> from navreach.problem import build_height_problem
    >>> from navreach.scenario import parse_scenario
    >>> text = ("{hopper: {apex_heights: [0.65, 0.85], touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]},"
    ...         " task: {direction: 1, obstacle: [[[1.0, 0.32], [1.3, 0.32]]], domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]},"
    ...         " max_steps: 3}}")
    >>> sets = height_sets(build_height_problem(parse_scenario(text), FLOAT), 3)
    >>> sets.K, sets.fixed_point, sets.transitions
    (3, False, ((0, 1), (0, 1)))
    >>> [round(mode.won.volume(), 3) for mode in sets.modes]
    [1.764, 1.838]
    """
    if problem.disturbance is not None:
        return _robust_height_sets(problem, max_steps, progress)
    arith: Arithmetic = problem.arith
    n = problem.domain.dim
    count = len(problem.modes)
    free = [free_space(problem.domain, mode.obstacle, mode.goal) for mode in problem.modes]
    groups = _groups(problem)
    R: list[list[Union]] = [[mode.goal] for mode in problem.modes]
    P: list[list[Union]] = [[mode.goal] for mode in problem.modes]
    seconds: list[float] = [0.0]
    fixed, repeats = False, None
    for k in range(1, max_steps + 1):
        t0, retries = time.perf_counter(), exact_retries()
        previous = [Rh[-1] for Rh in R]
        new: list[Union] = [Union([], arith, n)] * count
        for group in groups:
            pooled = _pooled_preimage(problem, group, previous)
            for h, shear in zip(group.modes, group.shears):
                pre = pooled if shear is None else [linear_image(p, shear[1], shear[0]) for p in pooled]
                new[h] = Union(merge_unless_kept(intersect_unions(pre, free[h]), pre, count > 1), arith, n)
        for h in range(count):
            # P^h_k = R^h_k \ (R^h_0 u ... u R^h_{k-1}), as reach.partition_step builds it.
            P[h].append(Union(merge_unless_kept(subtract(list(new[h].pieces), largest_first(R[h])), new[h].pieces, count > 1), arith, n))
        fixed, repeats = fixed_point(R, new)
        for h in range(count):
            R[h].append(new[h])
        seconds.append(time.perf_counter() - t0)
        if progress is not None:
            progress(HeightStepReport(k, tuple(new), tuple(Ph[-1] for Ph in P), seconds[-1], exact_retries() - retries))
        if fixed:
            break
    # The partition's pieces are interior-disjoint: their union needs no merging.
    modes = [ModeSets(R[h], P[h], union_of(P[h], arith, n)) for h in range(count)]
    transitions = tuple(mode.transitions for mode in problem.modes)
    return HeightSets(modes, transitions, fixed, repeats, seconds)


def _robust_height_sets(
    problem: HeightProblem,
    max_steps: int,
    progress: Callable[[HeightStepReport], None] | None,
) -> HeightSets:
    """``C^h_0 .. C^h_K``, their partition and ``E^h_k = C^h_k (-) W`` (module docstring):
    :func:`navreach.reach.robust_mode_sets` with one stage whose modes are the heights."""
    W = problem.disturbance
    assert W is not None
    arith: Arithmetic = problem.arith
    n = problem.domain.dim
    free = [free_space(problem.domain, mode.obstacle, mode.goal) for mode in problem.modes]

    def report(k: int, C: ModeRows, P: ModeRows, seconds: float, retries: int) -> None:
        if progress is not None:
            progress(HeightStepReport(k, C[0], P[0], seconds, retries))

    start = [[mode.goal for mode in problem.modes]]
    sets = robust_mode_sets(start, [free], [], ModePreimages(problem, robust=True), W, max_steps, report)
    modes = [ModeSets(C, P, union_of(P, arith, n), E) for C, P, E in zip(sets.C[0], sets.P[0], sets.E[0])]
    transitions = tuple(mode.transitions for mode in problem.modes)
    return HeightSets(modes, transitions, sets.fixed_point, sets.repeats, sets.step_seconds)
