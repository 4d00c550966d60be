"""``navreach export-firmware`` of apex-height modes: one controller per apex height.

A state q of mode h (apex height y_h, see :mod:`navreach.heights`) with ``min J = k`` asks
for an allowed next height h' and a control u with ``f_{h,h'}(q, u)`` in ``R^(h')_{k-1}``
(:meth:`navreach.result.HeightResult.target`).  Each apex height is exported as a
one-obstacle controller of a *mode view* (:mod:`navreach.firmware.modes`) whose sets, in
the order the firmware tests them, are D, ``G_h``, ``O_h`` as its obstacle, and for
k = 1 .. K the pieces of ``R^(h)_k`` grouped by the pair (h', T) they aim at, T a piece of
``R^(h')_{k-1}``:

- only the pieces that hold a state of ``P^(h)_k`` are kept (every state of the others
  has fewer strides and is found in an earlier set);
- a kept piece goes whole to the first pair whose pre-image ``Pre_{h,h'}(T)`` holds all of
  it, the pairs ordered by :func:`next_height_order` (h itself first, then the other
  allowed heights, lowest first) and then by T; a piece that no one pre-image holds is
  split among them in that order, each part keeping the states the ones before it miss;
- the pieces of one pair make one set, which aims along ``f_{h,h'}`` at the one convex T
  (:func:`navreach.firmware.tables.build_tables` writes each set's control rows with its
  own map).

The kept pieces over every k hold every state of every ``P^(h)_k``, so the first set
found gives the fewest strides k.

The rule, then: **the fewest strides; the next height and target piece of the piece of
``R^(h)_k`` that holds q (the first pair, in the order above, that the whole piece
reaches: the current height whenever one of its pieces of ``R^(h)_{k-1}`` is reachable from
all of q's piece); and u, the control whose next apex state lies deepest in T** (the
concave search of a one-obstacle export).  It is sound: u maps q into T, a piece of
``R^(h')_{k-1}``, under the exact map, with the float margins of a one-obstacle export.
It is not the rule of ``navreach query`` (:func:`navreach.heightcontrol.choose_height_control`),
which maximizes the margin to the boundary of the whole union ``R^(h')_{k-1}`` over every
next height: that needs the union search, several times the 50 us budget.  Every (h', u)
it returns is in query's relation all the same.
"""

from __future__ import annotations

from ..errors import FirmwareError
from ..geometry import AffineSystem, Polytope, Union, merge_pieces
from ..result import HeightResult
from .course import MAX_STAGE_SETS
from .ctext import comment_text
from .modes import ModeView, check_mode_prefix, mode_view, render_mode_export, split_by_aims
from .render import c_literal
from .template import HEIGHT_HEADER, HEIGHT_SOURCE

__all__ = ["check_height_sets", "height_views", "next_height_order", "render_heights"]


def next_height_order(h: int, transitions: tuple[int, ...]) -> list[int]:
    """The allowed next heights of mode *h* in the firmware's order of preference: h itself,
    then the others, lowest first.

    >>> next_height_order(1, (0, 1, 2))
    [1, 0, 2]
    """
    return sorted(transitions, key=lambda j: (j != h, j))


def height_views(result: HeightResult) -> list[ModeView]:
    """The mode view of every apex height of *result* (see the module docstring), kept in
    ``result.cache``.

    Raises
    ------
    FirmwareError
        For a result that is not planar with one control.
    """
    key = ("firmware", "height_views")
    if key in result.cache:
        cached: list[ModeView] = result.cache[key]
        return cached
    pb = result.problem
    n, m = pb.domain.dim, pb.controls.dim
    if n != 2 or m != 1:
        raise FirmwareError(f"export-firmware supports planar states and one control; {result.scenario.name} has n={n}, m={m}")
    out = []
    for h, mode in enumerate(pb.modes):
        sets: list[tuple[Union, Union]] = []
        steps: list[int] = []
        nexts: list[int] = []
        maps: list[AffineSystem] = []
        for k in range(1, result.sets.K + 1):
            for (h_next, T), pieces in _split_step(result, h, k):
                sets.append((Union(merge_pieces(pieces), pb.arith, n), Union([T], pb.arith, n)))
                steps.append(k)
                nexts.append(h_next)
                maps.append(mode.system(h_next))
        view = mode_view(result, mode.system(h), mode.goal, mode.obstacle, sets)
        title = f"apex height {result.heights[h]:g} m (h = {h} of {len(pb.modes)}), its R^(h)_k, split by next height and target piece"
        out.append(ModeView(h, view, steps, nexts, maps, title=title))
    result.cache[key] = out
    return out


def _split_step(result: HeightResult, h: int, k: int) -> list[tuple[tuple[int, Polytope], list[Polytope]]]:
    """The sets of step k of mode h: per (h', T), in the firmware's order, its pieces.

    Only the pieces of ``R^(h)_k`` that hold a state of ``P^(h)_k`` are kept: the others'
    states are in sets of fewer strides, which the firmware tests first.  A kept piece goes
    whole to the first (h', T) whose pre-image ``Pre_{h,h'}(T)`` holds it; a piece that no
    one pre-image holds is split among them, each keeping the states the ones before it
    do not hold.
    """
    pb, mode = result.problem, result.problem.modes[h]
    aims = [((h_next, T), mode.system(h_next)) for h_next in next_height_order(h, mode.transitions) for T in result.target(h, k, h_next).pieces]
    sets = result.sets.modes[h]
    groups = split_by_aims(list(sets.R[k].pieces), list(sets.P[k].pieces), [(T, system) for (_, T), system in aims], pb.controls, pb.domain)
    return [(aims[i][0], pieces) for i, pieces in groups]


def check_height_sets(result: HeightResult, views: list[ModeView], limit: int = MAX_STAGE_SETS) -> None:
    """Refuse, in one line naming the apex height, a mode with more than *limit* sets.

    Raises
    ------
    FirmwareError
        When an apex height's controller would test more than *limit* sets after D, G_h
        and O_h (by default the most a mode's controller holds).
    """
    for mv in views:
        if len(mv.steps) > limit:
            raise FirmwareError(
                f"apex height {result.heights[mv.mode]:g} m of {result.scenario.name!r} has {len(mv.steps)} sets to test (its R^(h)_k split by "
                f"next height and target piece), more than the {limit} a mode's controller holds: use a smaller K"
            )


def render_heights(result: HeightResult, prefix: str = "navreach", precision: str = "float") -> tuple[str, str, dict]:
    """The header text, the source text and the report of the export of apex-height modes.

    Parameters
    ----------
    result
        An apex-height result with planar states and one control.
    prefix
        The prefix of every C symbol (``<prefix>_height_control``) and macro; at most
        :data:`~navreach.firmware.ctext.MAX_COURSE_PREFIX` characters.
    precision
        The arithmetic of the C, ``"float"`` or ``"double"``.

    Raises
    ------
    FirmwareError
        For a result that is not planar with one control, a bad prefix or precision, an
        apex height with more sets than a mode's controller holds
        (:data:`~navreach.firmware.course.MAX_STAGE_SETS`), or tables too large for their
        16-bit indices.
    """
    check_mode_prefix(prefix, "an apex-height export", "height_control")
    views = height_views(result)
    check_height_sets(result, views)
    subs, report = render_mode_export(result, views, prefix, "h", precision, "*next_h", "heights", "per_height")
    report["apex_heights"] = [float(y) for y in result.heights]
    subs["heights"] = len(views)
    subs["height_list"] = comment_text(", ".join(f"{h}: {y:g} m" for h, y in enumerate(result.heights)))
    subs["transitions"] = comment_text("; ".join(f"{h} -> {', '.join(map(str, t))}" for h, t in enumerate(result.sets.transitions)))
    subs["height_table"] = ", ".join(c_literal(y, precision) for y in result.heights)
    return HEIGHT_HEADER.substitute(subs), HEIGHT_SOURCE.substitute(subs), report
