"""One controller per discrete mode: what the course and the apex-height exports share.

An obstacle course (:mod:`~navreach.firmware.course`, the mode is the stage), apex-height
modes (:mod:`~navreach.firmware.heights`, the mode is the apex height) and a course with
apex heights (:mod:`~navreach.firmware.courseheights`, the mode is the pair) all put a
finite mode beside the planar apex state.  All are exported the same way: each mode as a
one-obstacle controller (:func:`navreach.firmware.render.render`, embedded under the prefix
``<prefix>_<label>``, the label ``<tag><mode>`` unless the view names its own) of a *mode view*: a :class:`~navreach.result.ReachResult` whose
sets, in the order the firmware tests them, are D, the mode's goal, the set it must avoid as
its obstacle, and then the mode's reachable sets split so that each aims at one convex target
piece T (its ``targets`` entry): ``part n Pre_f(T)`` (:func:`split_by_target`).  Two small
tables per mode map the view's set number to k, the fewest strides, and to the mode of the
next apex state.  The first set found gives the fewest strides, and its target being one
convex piece, the control is the concave search of a one-obstacle export (the control whose
next state lies deepest in T), sound in float by the same margins.

A view's sets may aim along different maps (the map of a stride depends on the next apex
height): :attr:`ModeView.maps` gives each set's map, with which the tables write its
target's control rows (:func:`navreach.firmware.tables.build_tables`).  Where a part of a
mode's sets can aim at several next modes, :func:`split_by_preimages` groups its pieces by
the first pre-image, in the order of preference, that holds them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .._version import __version__
from ..errors import FirmwareError
from ..geometry import AffineSystem, Polytope, Union, intersect_unions, merge_pieces, preimage, preimage_union, subtract
from ..problem import NavigationProblem
from ..reach import ReachSets
from ..result import CourseHeightResult, CourseResult, HeightResult, ReachResult
from .cost import CLOCK_HZ, CYCLES_PER_STAGE_CALL, INDEX_BYTES, MICROSECONDS_PER_SECOND
from .ctext import MAX_COURSE_PREFIX, check_prefix, comment_text
from .render import render
from .template import C_NAMES

__all__ = [
    "ModeView", "check_mode_prefix", "split_by_target", "split_by_preimages", "split_by_aims", "mode_view", "render_modes", "render_mode_export", "combine_reports", "common_subs",
    "mode_macro",
]

#: A result whose modes are exported one controller each.
ModeResult = CourseResult | HeightResult | CourseHeightResult

#: The report keys kept per mode (``per_stage``, ``per_height``).
PER_MODE_KEYS = ("table_bytes", "worst_rows", "worst_multiply_adds", "worst_cycles", "worst_microseconds", "stack_bytes", "stage_sets", "class_margin", "control_margin")


@dataclass(frozen=True)
class ModeView:
    """One mode as the firmware exports it (see the module docstring).

    Attributes
    ----------
    mode
        The mode's index (the stage s, or the apex height's h).
    view
        The mode as a one-obstacle result: ``R[j]`` for j >= 1 is the j-th set the
        firmware tests, ``targets[j-1]`` its one convex target.
    steps
        ``steps[j-1]``: the k of set j, the fewest strides to the end of the task.
    next_mode
        ``next_mode[j-1]``: the mode of the next apex state from set j.
    maps
        ``maps[j-1]``: the map from set j to its target, or None when every set aims
        along the view's own map.
    label
        The mode's part of its C names (``<prefix>_<label>_control``); empty for the
        export's tag and the mode's index (``s1``, ``h0``).
    title
        What the mode is, for its embedded header (``stage 1 (hurdle next)``).
    """

    mode: int
    view: ReachResult
    steps: list[int]
    next_mode: list[int]
    maps: list[AffineSystem] | None = None
    label: str = ""
    title: str = ""

    def sub_prefix(self, prefix: str, tag: str) -> str:
        """The prefix of the mode's embedded controller: ``<prefix>_<label>``."""
        return f"{prefix}_{self.label or f'{tag}{self.mode}'}"


def check_mode_prefix(prefix: str, kind: str, function: str, limit: int = MAX_COURSE_PREFIX) -> str:
    """*prefix* if it makes safe C identifiers and ``<prefix>_<function>`` stays within
    C99's 31 significant characters, else a :class:`FirmwareError` naming the *kind* of
    export (at most *limit* characters, by default
    :data:`~navreach.firmware.ctext.MAX_COURSE_PREFIX`)."""
    check_prefix(prefix, C_NAMES)
    if len(prefix) > limit:
        raise FirmwareError(f"prefix of {kind} must be at most {limit} characters (<prefix>_{function} stays within C99's 31); got {len(prefix)}")
    return prefix


def split_by_target(part: list[Polytope], target: Union, system: AffineSystem, controls: Polytope, domain: Polytope) -> list[tuple[Union, Union]]:
    """``(part n Pre_f(T), T)`` for each piece T of *target* that some state of *part* reaches.

    With f = *system*, ``Pre_f(T) = {q in D : f(q, u) in T for some u in U}``.  The first
    sets cover *part* wherever *part* lies in ``Pre_f(target)``; each aims at one convex T.
    """
    arith, n = domain.arith, domain.dim
    out = []
    for T in target.pieces:
        reach = merge_pieces(intersect_unions(part, preimage_union([T], system, controls, domain)))
        if reach:
            out.append((Union(reach, arith, n), Union([T], arith, n)))
    return out


def split_by_preimages(part: list[Polytope], candidates: list[Polytope]) -> dict[int, list[Polytope]]:
    """The pieces of *part* grouped by the candidate pre-image, in order of preference, that
    takes them: ``{i: pieces}`` for the candidates that take any.

    A piece goes whole to the first candidate that holds all of it; a piece that no one
    candidate holds is split among them in their order: each candidate that holds states
    of it the ones before do not takes its share of the piece (the part they share too,
    found first in the earlier group), and a candidate that adds nothing takes nothing.
    Wherever the candidates cover *part*, the groups cover it too.
    """
    groups: dict[int, list[Polytope]] = {}
    for p in part:
        whole = next((i for i, pre in enumerate(candidates) if pre.contains(p)), None)
        if whole is not None:
            groups.setdefault(whole, []).append(p)
            continue
        held: list[Polytope] = []
        for i, pre in enumerate(candidates):
            share = intersect_unions([p], [pre])
            if share and (not held or subtract(share, held)):
                groups.setdefault(i, []).extend(share)
                held.extend(share)
    return groups


def split_by_aims(part: list[Polytope], new: list[Polytope], aims: list[tuple[Polytope, AffineSystem]], controls: Polytope, domain: Polytope) -> list[tuple[int, list[Polytope]]]:
    """The sets of one step of a mode whose strides can aim at several next modes.

    *part* holds pieces of the mode's ``R_k`` (or of a part of it, such as its leap
    states), *new* the pieces of its ``P_k``, and *aims* the convex targets T it may aim
    at, each with the map f of the stride to it, in the order of preference.  Only the
    pieces of *part* that meet *new* are kept (every state of the others has fewer strides
    and is found in an earlier set); they are grouped by the first aim whose pre-image
    ``Pre_f(T)`` holds them (:func:`split_by_preimages`).  Returns ``(i, pieces)`` for each
    aim i that takes any, in the order of *aims*.
    """
    kept = [p for p in part if any(intersect_unions([p], [q]) for q in new)]
    candidates = [(i, pre) for i, (T, system) in enumerate(aims) if (pre := preimage(T, system, controls, domain)) is not None]
    groups = split_by_preimages(kept, [pre for _, pre in candidates])
    return [(candidates[j][0], groups[j]) for j in sorted(groups)]


def mode_view(result: ModeResult, system: AffineSystem, goal: Union, avoid: Union, sets: list[tuple[Union, Union]]) -> ReachResult:
    """The one-obstacle result of a mode: ``R = [goal, *states]``, the targets beside them.

    The view's problem carries the result's disturbance W (None for nominal sets), so that
    the mode's embedded header says what the sets are.

    Parameters
    ----------
    result
        The course or apex-height result (for the scenario, U, D, W and the provenance).
    system
        The view's own map (the one of its sets' maps it is built with).
    goal, avoid
        The mode's goal and the set it must avoid (its obstacle).
    sets
        ``(states, target)`` per set, in the order the firmware tests them.
    """
    pb = result.problem
    empty = Union([], pb.domain.arith, pb.domain.dim)
    R = [goal] + [states for states, _ in sets]
    targets = [target for _, target in sets]
    W = getattr(pb, "disturbance", None) if result.robust else None
    problem = NavigationProblem(system, pb.controls, pb.domain, goal, avoid, W)
    # E holds the targets: set j aims at E[j - 1] (one convex piece), not at R[j - 1].
    reach = ReachSets(R, R, result.sets.fixed_point, None, [], targets + [empty])
    return ReachResult(result.scenario, result.arithmetic, problem, reach, result.max_steps, 0.0, result.navreach_version)


def _vector(name: str, values: list[int]) -> str:
    """A static const table of small unsigned integers, 16 a line (one zero when empty)."""
    items = [f"{v}u" for v in values] or ["0u"]
    lines = [", ".join(items[i:i + 16]) for i in range(0, len(items), 16)]
    return f"static const unsigned short {name}[{len(items)}] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


def render_modes(views: list[ModeView], prefix: str, tag: str, precision: str, next_out: str) -> tuple[list[str], list[str], list[dict]]:
    """Each mode's embedded source, its case of the dispatching ``switch`` and its report.

    Mode i is rendered under the prefix ``<prefix>_<label>`` (:meth:`ModeView.sub_prefix`)
    with its tables ``<prefix>_<label>_k`` and ``_next``; its case (``case i:``) calls its
    controller and, for a reachable state, maps the set number ``v`` to k and stores the
    next mode in the C lvalue *next_out* (``*next_stage``).
    """
    sources, cases, reports = [], [], []
    for mv in views:
        sub = mv.sub_prefix(prefix, tag)
        _, source, report = render(mv.view, sub, precision, embedded=True, maps=mv.maps, mode=mv.title or None)
        report["table_bytes"] += 2 * INDEX_BYTES * len(mv.steps)  # the two maps below
        report["stage_sets"] = len(mv.steps)
        reports.append(report)
        sources.append(source + "\n" + _vector(f"{sub}_k", mv.steps) + _vector(f"{sub}_next", mv.next_mode))
        S = sub.upper()
        cases.append(
            f"    case {mv.mode}:\n"
            f"        status = (int){sub}_control(q, u, &v);\n"
            f"        if (status == (int){S}_REACHABLE) {{\n"
            f"            {next_out} = (int){sub}_next[v - 1];\n"
            f"            v = (int){sub}_k[v - 1];\n"
            f"        }}\n"
            f"        break;"
        )
    return sources, cases, reports


def render_mode_export(
    result: ModeResult,
    views: list[ModeView],
    prefix: str,
    tag: str,
    precision: str,
    next_out: str,
    count_key: str,
    per_key: str,
    dispatch_cycles: int = CYCLES_PER_STAGE_CALL,
) -> tuple[dict[str, Any], dict]:
    """The template substitutions and the report of a mode export (:func:`render_modes`,
    :func:`combine_reports`, :func:`common_subs`); the caller adds its own and fills its
    templates."""
    sources, cases, reports = render_modes(views, prefix, tag, precision, next_out)
    report = combine_reports(result, reports, prefix, precision, count_key, per_key, dispatch_cycles)
    return common_subs(result, report, sources, cases, prefix, views[0].sub_prefix(prefix, tag), precision), report


def combine_reports(
    result: ModeResult, reports: list[dict], prefix: str, precision: str, count_key: str, per_key: str, dispatch_cycles: int = CYCLES_PER_STAGE_CALL
) -> dict:
    """The report of a mode export: the totals over its modes and each mode's numbers.

    The tables are the sum over the modes; the worst case is the dearest mode's plus
    *dispatch_cycles* of the dispatching function (by default
    :data:`~navreach.firmware.cost.CYCLES_PER_STAGE_CALL`); the margins and the stack are
    the largest.  *count_key* holds the number of modes and *per_key* the list of
    :data:`PER_MODE_KEYS` of each.
    """
    cycles = max(r["worst_cycles"] for r in reports) + dispatch_cycles
    worst = max(reports, key=lambda r: r["worst_cycles"])
    return {
        "scenario": result.scenario.name, "prefix": prefix, "precision": precision, "K": result.sets.K, count_key: len(reports),
        "table_bytes": sum(r["table_bytes"] for r in reports), "worst_rows": worst["worst_rows"], "worst_multiply_adds": worst["worst_multiply_adds"],
        "worst_cycles": cycles, "worst_microseconds": cycles / CLOCK_HZ * MICROSECONDS_PER_SECOND,
        "class_margin": max(r["class_margin"] for r in reports), "control_margin": max(r["control_margin"] for r in reports),
        "choice_tol": max(r["choice_tol"] for r in reports),
        "stack_bytes": max(r["stack_bytes"] for r in reports), "robust": result.robust,
        per_key: [{key: r[key] for key in PER_MODE_KEYS} for r in reports],
        "cycle_model": reports[0]["cycle_model"] | {"per_stage_call": dispatch_cycles},
    }


def common_subs(result: ModeResult, report: dict, sources: list[str], cases: list[str], prefix: str, first: str, precision: str) -> dict[str, Any]:
    """The template substitutions every mode export's header and source take.

    The U limits are the very literals of the first mode's embedded header (every mode has
    the same U; *first* is its prefix), read back by :func:`mode_macro`.
    """
    sc = result.scenario
    units = ", ".join(f"{name} [{unit}]" for name, unit in zip(sc.state_names, sc.units))
    dom = ", ".join(f"{float(a):g} <= {name} <= {float(b):g}" for name, a, b in zip(sc.state_names, *result.problem.domain.box))
    return {
        "P": prefix.upper(), "p": prefix, "real": "float" if precision == "float" else "double", "version": comment_text(__version__),
        "scenario": comment_text(sc.name), "sha": comment_text(sc.sha256), "K": result.sets.K,
        "precision": precision, "units": comment_text(units), "dom": comment_text(dom),
        "ulo": mode_macro(sources[0], first, "U_MIN"), "uhi": mode_macro(sources[0], first, "U_MAX"),
        "cm": f"{report['class_margin']:.8e}", "um": f"{report['control_margin']:.8e}",
        "bytes": report["table_bytes"], "rows": report["worst_rows"], "macs": report["worst_multiply_adds"],
        "us": f"{report['worst_microseconds']:.1f}", "mode_sources": "\n".join(sources), "cases": "\n".join(cases),
    }


def mode_macro(source: str, sub: str, name: str) -> str:
    """The value of ``<SUB>_<name>`` as the embedded header of the mode *sub* defines it."""
    key = f"#define {sub.upper()}_{name} ("
    line = next(line for line in source.splitlines() if line.startswith(key))
    return line[len(key):-1]
