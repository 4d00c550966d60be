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
tables map the view's set number back to k and to the stage of the next apex state.

The choice is not quite query's union rule (the margin to the boundary of the union
``R^(s)_{k-1}``): the two agree where the target is one convex piece, and can differ only
where query's best next state lies across an edge two pieces share.  Query's rule would
take the union search, which costs course-three 1.9 ms in its worst stage by the cycle
model, 38 times the 50 us budget (docs/firmware.md).  Both are sound: u keeps the next
state in the right stage's set.
"""

from __future__ import annotations

from dataclasses import dataclass

from .._version import __version__
from ..errors import FirmwareError
from ..geometry import Union, intersect_unions, merge_pieces, preimage_union, subtract
from ..problem import NavigationProblem
from ..reach import ReachSets
from ..result import CourseResult, ReachResult
from .cost import CLOCK_HZ, CYCLES_PER_STAGE_CALL, INDEX_BYTES, MICROSECONDS_PER_SECOND
from .ctext import MAX_COURSE_PREFIX, check_prefix, comment_text
from .render import render
from .tables import CSUB_NONE
from .template import C_NAMES, COURSE_HEADER, COURSE_SOURCE

__all__ = ["StageView", "stage_views", "render_course", "MAX_STAGE_SETS"]

#: The most sets a stage's controller can test after D, its goal and A_s: set numbers are
#: 16-bit, 0xFFFF excluded (:mod:`navreach.firmware.render`; beyond 253 sets a stage's cell
#: entries take a word more each).
MAX_STAGE_SETS = CSUB_NONE - 3


@dataclass(frozen=True)
class StageView:
    """One stage of a course as the firmware exports it (see the module docstring).

    Attributes
    ----------
    stage
        s.
    view
        The stage as a one-obstacle result: ``R[j]`` for j >= 1 is the j-th set the
        firmware tests, ``targets[j-1]`` its one convex target.
    steps
        ``steps[j-1]``: the k of set j, the fewest strides to the end of the course.
    next_stage
        ``next_stage[j-1]``: the stage of the next apex state from set j (s + 1 for the
        leap states, else s).
    """

    stage: int
    view: ReachResult
    steps: list[int]
    next_stage: list[int]


def stage_views(result: CourseResult) -> list[StageView]:
    """The stage views of every stage of *result* (see the module docstring)."""
    pb = result.problem
    arith, n = pb.arith, pb.system.n
    if n != 2 or pb.system.m != 1:
        raise FirmwareError(f"export-firmware supports planar states and one control; {result.scenario.name} has n={n}, m={pb.system.m}")
    empty = Union([], arith, n)
    count = len(result.stages)
    out = []
    for s, stage in enumerate(result.stages):
        leap = list(stage.leap.pieces)
        R: list[Union] = [stage.R[0]]
        targets: list[Union] = []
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
                for T in result.target(s, k, leaps).pieces:
                    reach = merge_pieces(intersect_unions(part, preimage_union([T], pb.system, pb.controls, pb.domain)))
                    if not reach:
                        continue
                    R.append(Union(reach, arith, n))
                    targets.append(Union([T], arith, n))
                    steps.append(k)
                    nexts.append(s + 1 if leaps else s)
        problem = NavigationProblem(pb.system, pb.controls, pb.domain, stage.R[0], stage.avoid)
        # E holds the targets: set j aims at E[j - 1] (one convex piece), not at R[j - 1].
        sets = ReachSets(R, R, result.sets.fixed_point, None, [], targets + [empty])
        view = ReachResult(result.scenario, result.arithmetic, problem, sets, result.max_steps, 0.0, result.navreach_version)
        out.append(StageView(s, view, steps, nexts))
    return out


def _vector(name: str, values: list[int]) -> str:
    """A static const table of small unsigned integers, 16 a line (one zero when empty)."""
    items = [f"{v}u" for v in values] or ["0u"]
    lines = [", ".join(items[i:i + 16]) for i in range(0, len(items), 16)]
    return f"static const unsigned short {name}[{len(items)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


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
    check_prefix(prefix, C_NAMES)
    if len(prefix) > MAX_COURSE_PREFIX:
        raise FirmwareError(f"prefix of a course export must be at most {MAX_COURSE_PREFIX} characters (<prefix>_course_control stays within C99's 31); got {len(prefix)}")
    P, p = prefix.upper(), prefix
    sources, cases, reports = [], [], []
    for sv in stage_views(result):
        if len(sv.steps) > MAX_STAGE_SETS:
            name = result.stages[sv.stage].name or f"obstacle {sv.stage + 1}"
            raise FirmwareError(
                f"stage {sv.stage} of {result.scenario.name!r} ({name} next) has {len(sv.steps)} sets to test (its R^(s)_k split by the "
                f"piece of their target), more than the {MAX_STAGE_SETS} a stage's controller holds: use a smaller K"
            )
        sub = f"{p}_s{sv.stage}"
        _, source, report = render(sv.view, sub, precision, embedded=True)
        report["table_bytes"] += 2 * INDEX_BYTES * len(sv.steps)  # the two maps below
        report["stage_sets"] = len(sv.steps)
        reports.append(report)
        sources.append(source + "\n" + _vector(f"{sub}_k", sv.steps) + _vector(f"{sub}_next", sv.next_stage))
        S = sub.upper()
        cases.append(
            f"    case {sv.stage}:\n"
            f"        status = (int){sub}_control(q, u, &v);\n"
            f"        if (status == (int){S}_REACHABLE) {{\n"
            f"            *next_stage = (int){sub}_next[v - 1];\n"
            f"            v = (int){sub}_k[v - 1];\n"
            f"        }}\n"
            f"        break;"
        )
    first = reports[0]
    cycles = max(r["worst_cycles"] for r in reports) + CYCLES_PER_STAGE_CALL
    worst = max(reports, key=lambda r: r["worst_cycles"])
    sc = result.scenario
    table_bytes = sum(r["table_bytes"] for r in reports)
    report = {
        "scenario": sc.name, "prefix": prefix, "precision": precision, "K": result.sets.K, "stages": len(reports),
        "table_bytes": table_bytes, "worst_rows": worst["worst_rows"], "worst_multiply_adds": worst["worst_multiply_adds"],
        "worst_cycles": cycles, "worst_microseconds": cycles / CLOCK_HZ * MICROSECONDS_PER_SECOND,
        "class_margin": max(r["class_margin"] for r in reports), "control_margin": max(r["control_margin"] for r in reports),
        "choice_tol": max(r["choice_tol"] for r in reports),
        "stack_bytes": max(r["stack_bytes"] for r in reports), "robust": result.robust,
        "per_stage": [
            {key: r[key] for key in ("table_bytes", "worst_rows", "worst_multiply_adds", "worst_cycles", "worst_microseconds", "stack_bytes", "stage_sets", "class_margin", "control_margin")}
            for r in reports
        ],
        "cycle_model": first["cycle_model"] | {"per_stage_call": CYCLES_PER_STAGE_CALL},
    }
    units = ", ".join(f"{name} [{unit}]" for name, unit in zip(sc.state_names, sc.units))
    dom = ", ".join(f"{float(a):g} <= {name} <= {float(b):g}" for name, a, b in zip(sc.state_names, *result.problem.domain.box))
    names = ", ".join(f"{s} before {stage.name or f'obstacle {s + 1}'}" for s, stage in enumerate(result.stages))
    subs = {
        "P": P, "p": p, "real": "float" if precision == "float" else "double", "version": comment_text(__version__),
        "scenario": comment_text(sc.name), "sha": comment_text(sc.sha256), "K": result.sets.K, "stages": len(reports),
        "precision": precision, "units": comment_text(units), "dom": comment_text(dom), "stage_names": comment_text(names),
        "ulo": _stage_macro(sources[0], f"{p}_s0", "U_MIN"), "uhi": _stage_macro(sources[0], f"{p}_s0", "U_MAX"),
        "cm": f"{report['class_margin']:.8e}", "um": f"{report['control_margin']:.8e}",
        "bytes": table_bytes, "rows": report["worst_rows"], "macs": report["worst_multiply_adds"],
        "us": f"{report['worst_microseconds']:.1f}", "stage_sources": "\n".join(sources), "cases": "\n".join(cases),
    }
    return COURSE_HEADER.substitute(subs), COURSE_SOURCE.substitute(subs), report


def _stage_macro(source: str, sub: str, name: str) -> str:
    """The value of ``<SUB>_<name>`` as stage *sub*'s embedded header defines it: the
    course's U limits are the very literals of its stages (every stage has the same U)."""
    key = f"#define {sub.upper()}_{name} ("
    line = next(line for line in source.splitlines() if line.startswith(key))
    return line[len(key):-1]
