"""``navreach export-firmware`` of an obstacle course: one controller per stage.

Stage s of a course (see :mod:`navreach.course`) asks, for a state q of ``P^(s)_k``, for
``f(q, u)`` in ``R^(s)_{k-1}``, or in ``R^(s+1)_{k-1}`` when q is a leap state
(:meth:`navreach.course.CourseSets.target`).  Each stage is exported as a one-obstacle
controller (:func:`navreach.firmware.render.render`) of a *stage view*: a
:class:`~navreach.result.ReachResult` whose sets, in the order the firmware tests them,
are D, the goal (the last stage's ``R^(n-1)_0``; empty before), the avoid set ``A_s`` as
its obstacle, and, for k = 1 .. K, the pieces of ``R^(s)_k`` split by the piece of their
target they can reach:

- ``(R^(s)_k \\ L_s) n Pre(T)`` for each piece T of ``R^(s)_{k-1}``,
- ``(R^(s)_k n L_s) n Pre(T)`` for each piece T of ``R^(s+1)_{k-1}`` (s before the last),

each a set of its own with the one convex target T (its ``targets`` entry).  Their union
over T is ``R^(s)_k`` (a state of ``R^(s)_k`` reaches its target, so some piece of it),
so the first set the firmware finds gives the fewest strides k, and every target being one
convex piece, the controller's choice is the concave search of a one-obstacle export: the
control whose next state lies deepest in T, sound in float by the same margins.  Small
tables map the view's set number back to k and to the stage of the next apex state.  The
machinery is that of every mode export (:mod:`navreach.firmware.modes`).

The choice is not quite query's union rule (the margin to the boundary of the union
``R^(s)_{k-1}``): the two agree where the target is one convex piece, and can differ only
where query's best next state lies across an edge two pieces share.  Query's rule would
take the union search, which costs course-three 1.9 ms in its worst stage by the cycle
model, 38 times the 50 us budget (docs/firmware.md).  Both are sound: u keeps the next
state in the right stage's set.
"""

from __future__ import annotations

from ..errors import FirmwareError
from ..geometry import Union, intersect_unions, subtract
from ..result import CourseResult
from .ctext import comment_text
from .modes import ModeView, check_mode_prefix, mode_view, render_mode_export, split_by_target
from .tables import CSUB_NONE
from .template import COURSE_HEADER, COURSE_SOURCE

__all__ = ["StageView", "stage_views", "render_course", "MAX_STAGE_SETS"]

#: The most sets a stage's controller can test after D, its goal and A_s: set numbers are
#: 16-bit, 0xFFFF excluded (:mod:`navreach.firmware.render`; beyond 253 sets a stage's cell
#: entries take a word more each).
MAX_STAGE_SETS = CSUB_NONE - 3

#: One stage of a course as the firmware exports it: a :class:`~navreach.firmware.modes.ModeView`
#: whose mode is the stage s and whose next mode is s + 1 for the leap states, else s.
StageView = ModeView


def stage_views(result: CourseResult) -> list[ModeView]:
    """The stage views of every stage of *result* (see the module docstring)."""
    pb = result.problem
    n = pb.system.n
    if n != 2 or pb.system.m != 1:
        raise FirmwareError(f"export-firmware supports planar states and one control; {result.scenario.name} has n={n}, m={pb.system.m}")
    count = len(result.stages)
    out = []
    for s, stage in enumerate(result.stages):
        leap = list(stage.leap.pieces)
        sets: list[tuple[Union, Union]] = []
        steps: list[int] = []
        nexts: list[int] = []
        for k in range(1, len(stage.R)):
            pieces = list(stage.R[k].pieces)
            if s + 1 < count:
                parts = [(subtract(pieces, leap), False), (intersect_unions(pieces, leap), True)]
            else:
                parts = [(pieces, False)]  # nothing leaps out of the last stage
            for part, leaps in parts:
                if not part:
                    continue
                for states, T in split_by_target(part, result.target(s, k, leaps), pb.system, pb.controls, pb.domain):
                    sets.append((states, T))
                    steps.append(k)
                    nexts.append(s + 1 if leaps else s)
        view = mode_view(result, pb.system, stage.R[0], stage.avoid, sets)
        title = f"stage {s} of {count} ({stage.name or f'obstacle {s + 1}'} next), its R^(s)_k, each split by the target piece it reaches"
        out.append(ModeView(s, view, steps, nexts, title=title))
    return out


def render_course(result: CourseResult, prefix: str = "navreach", precision: str = "float") -> tuple[str, str, dict]:
    """The header text, the source text and the report of the export of a course.

    Parameters
    ----------
    result
        A course result with planar states and one control.
    prefix
        The prefix of every C symbol (``<prefix>_course_control``) and macro; at most
        :data:`~navreach.firmware.ctext.MAX_COURSE_PREFIX` characters.
    precision
        The arithmetic of the C, ``"float"`` or ``"double"``.

    Raises
    ------
    FirmwareError
        For a result that is not planar with one control, a bad prefix or precision, a
        stage with more than :data:`MAX_STAGE_SETS` sets, or tables too large for their
        16-bit indices.
    """
    check_mode_prefix(prefix, "a course export", "course_control")
    views = stage_views(result)
    for sv in views:
        if len(sv.steps) > MAX_STAGE_SETS:
            name = result.stages[sv.mode].name or f"obstacle {sv.mode + 1}"
            raise FirmwareError(
                f"stage {sv.mode} of {result.scenario.name!r} ({name} next) has {len(sv.steps)} sets to test (its R^(s)_k split by the "
                f"piece of their target), more than the {MAX_STAGE_SETS} a stage's controller holds: use a smaller K"
            )
    subs, report = render_mode_export(result, views, prefix, "s", precision, "*next_stage", "stages", "per_stage")
    subs["stages"] = len(views)
    subs["stage_names"] = comment_text(", ".join(f"{s} before {stage.name or f'obstacle {s + 1}'}" for s, stage in enumerate(result.stages)))
    return COURSE_HEADER.substitute(subs), COURSE_SOURCE.substitute(subs), report
