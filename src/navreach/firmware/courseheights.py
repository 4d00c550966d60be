"""``navreach export-firmware`` of a course with apex heights: one controller per (stage, height).

A state q of mode (s, h) (stage s of the course, apex height y_h, see
:mod:`navreach.courseheights`) with ``min J = k`` asks for an allowed next height h' and a
control u with ``f_{h,h'}(q, u)`` in ``R^(s,h')_{k-1}``, or in ``R^(s+1,h')_{k-1}`` when q is
a leap state of a stage before the last (:meth:`navreach.result.CourseHeightResult.target`).
Each mode is exported as a one-obstacle controller of a *mode view*
(:mod:`navreach.firmware.modes`) whose sets, in the order the firmware tests them, are D,
the goal (the last stage's ``R^(n-1,h)_0 = L_{n-1,h}``; empty before), ``A_(s,h)`` as its
obstacle, and for k = 1 .. K the pieces of ``R^(s,h)_k``:

- split, as a course's stage is (:mod:`navreach.firmware.course`), into the states outside
  the leap set ``L_(s,h)``, which aim at stage s, and the leap states, which aim at stage
  s+1 (in the last stage every state of ``R^(n-1,h)_k``, k >= 1, is outside L);
- each part grouped, as apex heights are (:mod:`navreach.firmware.heights`), by the pair
  (h', T) it aims at, T a piece of the part's target at height h': only the pieces that
  hold a state of ``P^(s,h)_k`` are kept, and a piece goes whole to the first pair whose
  pre-image ``Pre_{h,h'}(T)`` holds it, the pairs ordered by
  :func:`~navreach.firmware.heights.next_height_order` (h itself first, then the other
  allowed heights, lowest first) and then by T (:func:`~navreach.firmware.modes.split_by_aims`).

Each set aims along ``f_{h,h'}`` at one convex T, and two tables per mode map the set to k
and to the next mode ``(next stage) << 8 | h'``, which the dispatching function splits.

The rule is therefore that of apex heights, stage by stage: **the fewest strides; the next
stage of q's side of L; the next height and target piece of the piece of ``R^(s,h)_k`` that
holds q (the current height whenever one of its target's pieces is reachable from all of
q's piece); and u, the control whose next apex state lies deepest in T**.  It is sound: u
maps q into T, a piece of the right stage's ``R^(t,h')_{k-1}``, under the exact map, with
the float margins of a one-obstacle export.  It is not query's rule
(:func:`navreach.courseheightcontrol.query_course_height_states`, the largest margin to the
boundary of the whole union over every next height), which needs the union search; every
(h', u) it returns lies in query's relation all the same.
"""

from __future__ import annotations

from ..errors import FirmwareError
from ..geometry import AffineSystem, Union, intersect_unions, merge_pieces, subtract
from ..result import CourseHeightResult
from .cost import CYCLES_PER_PAIR_CALL
from .course import MAX_STAGE_SETS
from .ctext import MAX_COURSE_HEIGHT_PREFIX, comment_text
from .heights import next_height_order
from .modes import ModeView, check_mode_prefix, mode_view, render_mode_export, split_by_aims
from .render import c_literal
from .template import COURSE_HEIGHT_HEADER, COURSE_HEIGHT_SOURCE

__all__ = ["course_height_views", "check_course_height_sets", "render_course_heights", "NEXT_SHIFT"]

#: The next mode is stored as ``next_stage << NEXT_SHIFT | next_h`` in 16 bits: at most 255
#: apex heights and 255 stages (the course's end, n, included).
NEXT_SHIFT = 8


def course_height_views(result: CourseHeightResult) -> list[ModeView]:
    """The mode view of every (stage, height) of *result*, stage by stage (see the module
    docstring); mode (s, h) has the index ``s * m + h``.  Kept in ``result.cache``.

    Raises
    ------
    FirmwareError
        For a result that is not planar with one control, or with more stages or heights
        than the next-mode table holds.
    """
    key = ("firmware", "course_height_views")
    if key in result.cache:
        cached: list[ModeView] = result.cache[key]
        return cached
    pb = result.problem
    n, m = pb.domain.dim, pb.controls.dim
    if n != 2 or m != 1:
        raise FirmwareError(f"export-firmware supports planar states and one control; {result.scenario.name} has n={n}, m={m}")
    count, heights = len(result.sets.stages), len(result.heights)
    if count >= 1 << NEXT_SHIFT or heights >= 1 << NEXT_SHIFT:
        raise FirmwareError(f"{result.scenario.name!r} has {count} stages and {heights} apex heights; the firmware holds at most {(1 << NEXT_SHIFT) - 1} of each")
    out = []
    for s, row in enumerate(result.sets.stages):
        for h, sets_sh in enumerate(row):
            stage = pb.courses[h].stages[s]
            modes = pb.stages[s].modes[h]
            leap = list(stage.leap.pieces)
            sets: list[tuple[Union, Union]] = []
            steps: list[int] = []
            nexts: list[int] = []
            maps: list[AffineSystem] = []
            for k in range(1, len(sets_sh.R)):
                pieces = list(sets_sh.R[k].pieces)
                parts = [(subtract(pieces, leap), False), (intersect_unions(pieces, leap), True)] if s + 1 < count else [(pieces, False)]
                for part, leaps in parts:
                    if not part:
                        continue
                    t = s + 1 if leaps else s
                    aims = [(j, T) for j in next_height_order(h, modes.transitions) for T in result.target(s, h, k, j, leaps).pieces]
                    groups = split_by_aims(part, list(sets_sh.P[k].pieces), [(T, modes.system(j)) for j, T in aims], pb.controls, pb.domain)
                    for i, group in groups:
                        j, T = aims[i]
                        sets.append((Union(merge_pieces(group), pb.arith, n), Union([T], pb.arith, n)))
                        steps.append(k)
                        nexts.append(t << NEXT_SHIFT | j)
                        maps.append(modes.system(j))
            view = mode_view(result, modes.system(h), sets_sh.R[0], stage.avoid, sets)
            title = (
                f"stage {s} of {count} ({stage.name or f'obstacle {s + 1}'} next) at apex height {result.heights[h]:g} m (h = {h} of {heights}), "
                "its R^(s,h)_k split by side of the leap set, next height and target piece"
            )
            out.append(ModeView(s * heights + h, view, steps, nexts, maps, label=f"s{s}h{h}", title=title))
    result.cache[key] = out
    return out


def check_course_height_sets(result: CourseHeightResult, views: list[ModeView], limit: int = MAX_STAGE_SETS) -> None:
    """Refuse, in one line naming the stage and the apex height, a mode with more than
    *limit* sets.

    Raises
    ------
    FirmwareError
        When a mode's controller would test more than *limit* sets after D, its goal and
        ``A_(s,h)`` (by default the most a mode's controller holds).
    """
    heights = len(result.heights)
    for mv in views:
        if len(mv.steps) > limit:
            s, h = divmod(mv.mode, heights)
            raise FirmwareError(
                f"stage {s} at apex height {result.heights[h]:g} m of {result.scenario.name!r} has {len(mv.steps)} sets to test (its R^(s,h)_k "
                f"split by leap, next height and target piece), more than the {limit} a mode's controller holds: use a smaller K"
            )


def render_course_heights(result: CourseHeightResult, prefix: str = "navreach", precision: str = "float") -> tuple[str, str, dict]:
    """The header text, the source text and the report of the export of a course with apex heights.

    Parameters
    ----------
    result
        A course result with apex heights, planar states and one control.
    prefix
        The prefix of every C symbol (``<prefix>_course_height_control``) and macro; at most
        :data:`~navreach.firmware.ctext.MAX_COURSE_HEIGHT_PREFIX` characters.
    precision
        The arithmetic of the C, ``"float"`` or ``"double"``.

    Raises
    ------
    FirmwareError
        For a result that is not planar with one control, a bad prefix or precision, a mode
        with more sets than a mode's controller holds
        (:data:`~navreach.firmware.course.MAX_STAGE_SETS`), or tables too large for their
        16-bit indices.
    """
    check_mode_prefix(prefix, "a course export with apex heights", "course_height_control", MAX_COURSE_HEIGHT_PREFIX)
    views = course_height_views(result)
    check_course_height_sets(result, views)
    subs, report = render_mode_export(result, views, prefix, "m", precision, "next", "modes", "per_mode", CYCLES_PER_PAIR_CALL)
    heights = len(result.heights)
    for entry, mv in zip(report["per_mode"], views):
        entry["stage"], entry["height"] = divmod(mv.mode, heights)
    report["stages"], report["heights"] = len(result.sets.stages), heights
    report["apex_heights"] = [float(y) for y in result.heights]
    subs["stages"], subs["heights"] = len(result.sets.stages), heights
    names = [stage.name or f"obstacle {s + 1}" for s, stage in enumerate(result.problem.courses[0].stages)]
    subs["stage_names"] = comment_text(", ".join(f"{s} before {name}" for s, name in enumerate(names)))
    subs["height_list"] = comment_text(", ".join(f"{h}: {y:g} m" for h, y in enumerate(result.heights)))
    subs["transitions"] = comment_text("; ".join(f"{h} -> {', '.join(map(str, t))}" for h, t in enumerate(result.sets.transitions)))
    subs["height_table"] = ", ".join(c_literal(y, precision) for y in result.heights)
    return COURSE_HEIGHT_HEADER.substitute(subs), COURSE_HEIGHT_SOURCE.substitute(subs), report
