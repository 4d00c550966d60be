"""Summaries: what ``navreach info``, ``validate`` and ``compute`` print with ``--json``,
and the short descriptions of ``repr()`` and a notebook's HTML built from them.

Each summary is one JSON object whose keys are listed, with their meaning, in
``docs/summaries.md``; the keys and their types are stable (new keys may be added, none
is removed or changes meaning without a new ``summary_version``).  Areas (volumes in
more than two dimensions) are floats; every other number is an integer or a float as
documented.

>>> from navreach.scenario import parse_scenario
>>> summary = scenario_summary(parse_scenario(TINY))
>>> summary["summary"], summary["kind"], summary["max_steps"], summary["state"]
('scenario', 'hopper', 3, ['x', 'xdot'])
"""

from __future__ import annotations

import os
from html import escape
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .result import CourseHeightResult, CourseResult, HeightResult, ReachResult
    from .scenario import Scenario
    from .store import Verification

__all__ = [
    "SUMMARY_VERSION",
    "scenario_summary",
    "result_summary",
    "verified_summary",
    "stop_kind",
    "describe_scenario",
    "describe_result",
    "scenario_html",
    "result_html",
]

#: The version of the summaries' keys (docs/summaries.md); raised when a key is removed
#: or changes meaning.
SUMMARY_VERSION = 1

# A small hopper scenario for the examples of this module.
TINY = """
name: tiny
hopper: {apex_height: 0.65, touchdown_height: 0.32, stance_time: 0.2, accel_limits: [-0.5, 0.5]}
task:
  direction: 1
  obstacle: [[[1.0, 0.32], [1.3, 0.32]]]
  domain: {x: [-1.0, 2.0], xdot: [-1.5, 1.5]}
  max_steps: 3
"""


def scenario_summary(scenario: Scenario) -> dict[str, Any]:
    """The summary of a validated scenario (``navreach validate --json``).

    Keys: ``summary`` (``"scenario"``), ``summary_version``, ``file``, ``name``,
    ``description``, ``kind`` (``hopper`` or ``affine``), ``sets`` (``nominal``,
    ``robust``, ``course``, ``heights`` or ``course-heights``), ``max_steps`` (K), ``state``, ``units``, ``controls``,
    ``start`` (or null), ``obstacles`` (a course's obstacle names in crossing order, or
    null), ``sha256`` and ``warnings`` (the one-line notices, also printed on stderr; see
    :func:`navreach.frame.scenario_warnings`).
    """
    from .frame import scenario_warnings

    course = scenario.course
    if course is not None and scenario.heights is not None:
        sets = "course-heights"
    elif course is not None:
        sets = "course"
    elif scenario.heights is not None:
        sets = "heights"
    elif scenario.disturbance is not None:
        sets = "robust"
    else:
        sets = "nominal"
    return {
        "summary": "scenario",
        "summary_version": SUMMARY_VERSION,
        "file": scenario.source,
        "name": scenario.name,
        "description": scenario.description,
        "kind": scenario.kind,
        "sets": sets,
        "max_steps": scenario.max_steps,
        "state": list(scenario.state_names),
        "units": list(scenario.units),
        "controls": list(scenario.control_names),
        "start": None if scenario.start is None else [float(v) for v in scenario.start],
        "obstacles": None if course is None else [ob.name if ob.name is not None else f"obstacle {i + 1}" for i, ob in enumerate(course)],
        "sha256": scenario.sha256,
        "warnings": scenario_warnings(scenario),
    }


def stop_kind(result: ReachResult | CourseResult | HeightResult | CourseHeightResult) -> str:
    """Why the recursion stopped: ``empty`` (the last R_k is empty: every later one is),
    ``repeat`` (the last R_k repeats an earlier R_j; robust: C_K = C_{K-1}) or
    ``max-steps`` (K was reached without a fixed point)."""
    sets = result.sets
    if not sets.fixed_point:
        return "max-steps"
    if _is_course(result) or _is_heights(result) or _is_course_heights(result):
        # Robust sets that stopped growing repeat the one before (repeats = K - 1).
        return "empty" if sets.repeats is None else "repeat"
    if not sets.robust and sets.R[-1].is_empty():  # type: ignore[union-attr]  # a ReachSets here
        return "empty"
    return "repeat"


def result_summary(result: ReachResult | CourseResult | HeightResult | CourseHeightResult, path: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The summary of a computed or read result (``navreach compute --json``, and the
    body of ``navreach info --json``).

    Keys: ``summary`` (``"result"``), ``summary_version``, ``file`` (*path*, or null for
    standard output), ``scenario`` (its ``name``, ``kind``, ``source``, ``sha256``,
    ``description``), ``arithmetic``, ``sets`` (``nominal``, ``robust``, ``course``,
    ``heights`` or ``course-heights``),
    ``max_steps`` (the K asked for), ``K`` (the last k computed), ``stop``
    (:func:`stop_kind`), ``repeats`` (the j with R_K = R_j, or null), ``seconds``,
    ``exact_retries``, ``navreach_version``, ``state``, ``units``, ``controls``, and
    ``steps`` (one row per k, see :func:`_steps`) or, for a course, ``stages`` or, for
    apex-height modes, ``heights`` (a course with apex heights: ``stages``, each with
    one row per height).
    """
    sc = result.scenario
    both = _is_course_heights(result)
    course = _is_course(result)
    heights = _is_heights(result)
    data: dict[str, Any] = {
        "summary": "result",
        "summary_version": SUMMARY_VERSION,
        "file": None if path is None else os.fspath(path),
        "scenario": {"name": sc.name, "kind": sc.kind, "source": sc.source, "sha256": sc.sha256, "description": sc.description},
        "arithmetic": result.arithmetic,
        "sets": "course-heights" if both else "course" if course else "heights" if heights else "robust" if result.robust else "nominal",
        "max_steps": result.max_steps,
        "K": result.sets.K,
        "stop": stop_kind(result),
        "repeats": result.sets.repeats,
        "seconds": float(result.seconds),
        "exact_retries": int(getattr(result, "exact_retries", 0)),
        "navreach_version": result.navreach_version,
        "state": list(sc.state_names),
        "units": list(sc.units),
        "controls": list(sc.control_names),
    }
    if both:
        data["stages"] = _course_height_stages(result)
    elif course:
        data["stages"] = [_stage(stage) for stage in result.stages]  # type: ignore[union-attr]
    elif heights:
        data["heights"] = [_height(mode, result.heights) for mode in result.modes]  # type: ignore[union-attr]
    else:
        targets = result.targets if result.robust else None  # type: ignore[union-attr]
        data["steps"] = _steps(result.R, result.P, targets)  # type: ignore[union-attr]
    return data


def verified_summary(checked: Verification) -> dict[str, Any]:
    """The summary of ``navreach info --json``: :func:`result_summary` of the file's
    result with ``summary`` = ``"info"`` and a ``verified`` object (``format_version``,
    ``groups``, ``datasets``, ``digest``: the ``content_sha256`` that matched, or null for
    a file of format 1 or 2, written before digests)."""
    data = result_summary(checked.result, checked.path)
    data["summary"] = "info"
    data["verified"] = {"format_version": checked.format_version, "groups": checked.groups, "datasets": checked.datasets, "digest": checked.digest}
    return data


def _steps(R: list[Any], P: list[Any], E: list[Any] | None) -> list[dict[str, Any]]:
    """One row per k: ``k``, ``R_pieces``, ``R_measure`` (area; volume beyond two
    dimensions; for a robust result, of C_k), ``P_pieces``, ``P_measure``,
    ``P_vertices`` and, for a robust result, ``E_measure``."""
    rows = []
    for k, (Rk, Pk) in enumerate(zip(R, P)):
        row: dict[str, Any] = {
            "k": k,
            "R_pieces": len(Rk),
            "R_measure": float(Rk.volume()),
            "P_pieces": len(Pk),
            "P_measure": float(Pk.volume()),
            "P_vertices": sum(len(p.vertices) for p in Pk.pieces),
        }
        if E is not None:
            row["E_measure"] = float(E[k].volume())
        rows.append(row)
    return rows


def _stage(stage: Any) -> dict[str, Any]:
    return {
        "index": stage.index,
        "name": stage.name,
        "direction": stage.problem.direction,
        "leap_measure": float(stage.leap.volume()),
        "avoid_measure": float(stage.avoid.volume()),
        "deadlock_measure": float(stage.deadlock.volume()),
        "deadlock_pieces": len(stage.deadlock),
        "steps": _steps(stage.R, stage.P, None),
    }


def _height(mode: Any, heights: tuple[float, ...]) -> dict[str, Any]:
    return {
        "index": mode.index,
        "height": float(mode.height),
        "next_heights": [float(heights[j]) for j in mode.transitions],
        "won_measure": float(mode.won.volume()),
        "steps": _steps(mode.R, mode.P, mode.E),
    }


def _course_height_stages(result: Any) -> list[dict[str, Any]]:
    """The stages of a course with apex heights, each with one row per height."""
    problem, sets = result.problem, result.sets
    heights = problem.heights
    stages = []
    for s, row in enumerate(sets.stages):
        first = problem.courses[0].stages[s]
        modes = []
        for h, mode in enumerate(row):
            stage = problem.courses[h].stages[s]
            modes.append(
                {
                    "index": h,
                    "height": float(heights[h]),
                    "next_heights": [float(heights[j]) for j in problem.transitions[h]],
                    "leap_measure": float(stage.leap.volume()),
                    "avoid_measure": float(stage.avoid.volume()),
                    "won_measure": float(mode.won.volume()),
                    "deadlock_measure": float(mode.deadlock.volume()),
                    "deadlock_pieces": len(mode.deadlock),
                    "steps": _steps(mode.R, mode.P, mode.E),
                }
            )
        stages.append({"index": s, "name": first.name, "direction": first.direction, "heights": modes})
    return stages


def _is_course_heights(result: Any) -> bool:
    """Whether *result* is a CourseHeightResult (by its sets' modes per stage)."""
    return hasattr(result.sets, "alone") and hasattr(result.sets, "transitions")


def _is_heights(result: Any) -> bool:
    """Whether *result* is a HeightResult (by its modes)."""
    return hasattr(result, "modes")


def _is_course(result: Any) -> bool:
    """Whether *result* is a CourseResult (by its stages: result.py imports this module)."""
    return hasattr(result, "stages")


# --------------------------------------------------------------------------------------
# The short descriptions of reprs: ``repr()`` and a notebook's HTML

#: How each stop reads in a description.
_STOPPED = {"empty": "fixed point, R_K empty", "repeat": "fixed point", "max-steps": "max_steps reached, no fixed point"}


def describe_scenario(scenario: Scenario) -> str:
    """``repr(scenario)``: name, kind, K, the sets it asks for and where it came from.

    >>> from navreach.scenario import parse_scenario
    >>> describe_scenario(parse_scenario(TINY))
    "<Scenario 'tiny': hopper, K = 3, nominal sets, from <string>>"
    """
    data = scenario_summary(scenario)
    kind = f"hopper course of {len(data['obstacles'])} obstacles" if data["obstacles"] is not None else data["kind"]
    return f"<Scenario {data['name']!r}: {kind}, K = {data['max_steps']}, {data['sets']} sets, from {data['file']}>"


def describe_result(result: ReachResult | CourseResult) -> str:
    """``repr(result)``: name, kind, K and why it stopped, arithmetic, sets and pieces."""
    kind, sets, count, where = _result_parts(result)
    return (
        f"<{type(result).__name__} {result.scenario.name!r}: {kind}, K = {result.sets.K} ({_STOPPED[stop_kind(result)]}), "
        f"{result.arithmetic}, {sets} sets, {count} pieces in {where}>"
    )


def _result_parts(result: Any) -> tuple[str, str, int, str]:
    """(kind, sets, number of pieces of every R_k, which sets they are) of a result,
    without measuring any set."""
    if _is_course(result):
        count = sum(len(R) for stage in result.stages for R in stage.R)
        return f"hopper course of {len(result.stages)} stages", "course", count, "R^(s)_k"
    name = "C" if result.robust else "R"
    return result.scenario.kind, "robust" if result.robust else "nominal", sum(len(R) for R in result.R), f"{name}_0..{name}_{result.sets.K}"


def scenario_html(scenario: Scenario) -> str:
    """A notebook's view of a scenario: its summary as a small table."""
    data = scenario_summary(scenario)
    rows = [
        ("kind", data["kind"] if data["obstacles"] is None else f"hopper course: {', '.join(data['obstacles'])}"),
        ("K (max_steps)", data["max_steps"]),
        ("sets", data["sets"]),
        ("state", ", ".join(f"{n} [{u}]" if u else n for n, u in zip(data["state"], data["units"]))),
        ("controls", ", ".join(data["controls"])),
        ("start", "-" if data["start"] is None else ", ".join(f"{v:g}" for v in data["start"])),
        ("from", data["file"]),
        ("sha256", data["sha256"][:16] + "..."),
    ]
    rows += [("warning", w) for w in data["warnings"]]
    title = f"Scenario {data['name']!r}" + (f": {data['description']}" if data["description"] else "")
    return _html(title, rows)


def result_html(result: ReachResult | CourseResult) -> str:
    """A notebook's view of a result: what :func:`describe_result` says, and the table of
    pieces and areas per k (per stage for a course)."""
    data = result_summary(result)
    kind, _, count, where = _result_parts(result)
    rows = [
        ("kind", kind),
        ("K", f"{data['K']} of {data['max_steps']} ({_STOPPED[data['stop']]})"),
        ("arithmetic", data["arithmetic"]),
        ("sets", data["sets"]),
        ("pieces", f"{count} in {where}"),
        ("computed", f"in {data['seconds']:.3g} s by navreach {data['navreach_version']}"),
    ]
    tables = [_steps_html(data["steps"])] if "steps" in data else [
        f"<p>stage {st['index']}: {escape(st['name'])}</p>" + _steps_html(st["steps"]) for st in data["stages"]
    ]
    return _html(f"{type(result).__name__} {data['scenario']['name']!r}", rows) + "".join(tables)


def _html(title: str, rows: list[tuple[str, Any]]) -> str:
    body = "".join(f"<tr><th style='text-align:left'>{escape(str(k))}</th><td style='text-align:left'>{escape(str(v))}</td></tr>" for k, v in rows)
    return f"<div><strong>{escape(title)}</strong><table>{body}</table></div>"


def _steps_html(steps: list[dict[str, Any]]) -> str:
    head = "".join(f"<th>{h}</th>" for h in ("k", "R pieces", "R measure", "P pieces", "P measure"))
    body = "".join(
        f"<tr><td>{r['k']}</td><td>{r['R_pieces']}</td><td>{r['R_measure']:.6g}</td><td>{r['P_pieces']}</td><td>{r['P_measure']:.6g}</td></tr>"
        for r in steps
    )
    return f"<table><tr>{head}</tr>{body}</table>"
