"""Theorem 1 for apex-height modes: the relation per next height, the robust choice, query rows.

A state of mode h (apex height y_h) with ``min J = k`` has one relation per allowed next
height h': ``U_{(h,q),k,h'} = {u in U : f_{h,h'}(q, u) in R^{h'}_{k-1}}``
(:meth:`navreach.heights.HeightSets.target`), empty for the heights that cannot keep it on
a minimum-step path.  The robust choice maximizes, over every allowed h' and every u of
its relation, the margin of the next state inside ``R^{h'}_{k-1}`` (robust modes: inside
``E^{h'}_{k-1}``, so that every disturbed next state lies in ``C^{h'}_{k-1}``; the rule of
:func:`navreach.control.choose_control` per h'); margins within ``ROBUST_TOL`` of the best
are ties, broken towards keeping the height, then towards the lower next height.

Each pair (h, h') is answered by the one-height machinery of :mod:`navreach.control` on a
view of the result (:func:`mode_view`): the map ``f_{h,h'}``, mode h's G and O, and the
sets of mode h' as the targets, so the relation and the margin are computed exactly as
for the paper's problem.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .control import Classification, ControlChoice, all_controls, choose_control, classify_states, control_relation
from .errors import QueryError
from .problem import NavigationProblem
from .reach import ReachSets
from .result import HeightResult, ReachResult
from .tolerances import ROBUST_TOL

__all__ = [
    "HeightChoice",
    "HeightReport",
    "mode_view",
    "height_index",
    "classify_height_states",
    "height_relation",
    "best_next_height",
    "choose_height_control",
    "controls_json",
    "query_height_states",
]


@dataclass(frozen=True)
class HeightChoice:
    """The robust choice for one state of a mode.

    Attributes
    ----------
    u
        The control.
    next_height
        h', the index of the next apex height.
    k
        ``min J``: ``f_{h,h'}(q, u)`` lies in ``R^{h'}_{k-1}``.
    margin
        The distance of the next state to the boundary of ``R^{h'}_{k-1}`` (as in
        :class:`navreach.control.ControlChoice`).
    """

    u: float
    next_height: int
    k: int
    margin: float


@dataclass(frozen=True)
class HeightReport:
    """The answer for one state of a mode (``navreach query`` on apex-height modes).

    Attributes
    ----------
    state
        The planar state ``(x, xdot)`` as given.
    height
        Its apex height y_h (m).
    region, steps
        As in :class:`navreach.query.StateReport`, for the sets of mode h.
    controls
        For each allowed next height ``(y_h', intervals)``: the relation for a reachable
        state (only the heights with a non-empty one), all of U for goal, obstacle and
        lost states; None outside D.
    u, next_height
        The robust choice and its next apex height (m), for reachable states; else None.
    margin
        The robust choice's margin, or None.
    """

    state: tuple[float, ...]
    height: float
    region: str
    steps: int | None
    controls: list[tuple[float, list]] | None
    u: float | None = None
    next_height: float | None = None
    margin: float | None = None

    def to_json(self) -> dict:
        """The JSON object ``navreach query`` prints."""
        return {
            "state": list(self.state),
            "height": self.height,
            "region": self.region,
            "steps": self.steps,
            "controls": controls_json(self.controls),
            "u": self.u,
            "next_height": self.next_height,
        }


def controls_json(controls: list[tuple[float, list]] | None) -> list[dict] | None:
    """A query row's relation per next height as JSON: ``{"height": y_h', "controls": [...]}``
    entries (None outside D), for apex-height modes and courses with apex heights alike."""
    return None if controls is None else [{"height": y, "controls": c} for y, c in controls]


def mode_view(result: HeightResult, h: int, h_next: int) -> ReachResult:
    """The one-height result that answers Theorem 1 from mode *h* to mode *h_next*.

    Its map is ``f_{h,h'}``, its G and O are mode h's, and its sets are mode h''s, which
    are the targets of the strides to y_h' (robust modes: with W and the ``E^{h'}_k``, so
    that the relation and the margin are those of the robust one-height result); with
    ``h_next = h`` it classifies the states of mode h.  Views are kept in ``result.cache``, so the boundaries the robust choice
    measures are computed once.
    """
    key = ("mode_view", h, h_next)
    if key not in result.cache:
        mode, target = result.problem.modes[h], result.sets.modes[h_next]
        problem = NavigationProblem(
            mode.system(h_next), result.problem.controls, result.problem.domain, mode.goal, mode.obstacle, result.problem.disturbance
        )
        sets = ReachSets(target.R, target.P, result.sets.fixed_point, result.sets.repeats, E=target.E)
        result.cache[key] = ReachResult(result.scenario, result.arithmetic, problem, sets, result.max_steps, result.seconds, result.navreach_version)
    view: ReachResult = result.cache[key]
    return view


def height_index(result: HeightResult, height: float) -> int:
    """The mode of the apex height *height* (m), one of the result's heights.

    Raises
    ------
    QueryError
        When *height* is not one of them.
    """
    for h, y in enumerate(result.heights):
        if float(y) == float(height):
            return h
    listed = ", ".join(f"{y:g}" for y in result.heights)
    raise QueryError(f"apex height {height:g} is not one of the result's apex heights ({listed} m)")


def classify_height_states(result: HeightResult, h: int, states: Any) -> Classification:
    """Region and steps of each state (row of *states*) at apex height y_h."""
    return classify_states(mode_view(result, h, h), states)


def height_relation(result: HeightResult, h: int, q: Sequence[float], k: int) -> list[tuple[int, list]]:
    """``(h', U_{(h,q),k,h'})`` for every allowed h' whose relation is not empty."""
    out = []
    for h_next in result.sets.transitions[h]:
        _, controls = control_relation(mode_view(result, h, h_next), q, k)
        if controls:
            out.append((h_next, controls))
    return out


def choose_height_control(result: HeightResult, h: int, q: Sequence[float], k: int, relation: list[tuple[int, list]]) -> HeightChoice:
    """The robust choice over every next height of *relation* (see the module docstring).

    Raises
    ------
    QueryError
        When no next height has a control.
    """
    if not relation:
        raise QueryError(f"no control and next height map {list(q)} into an R_{k - 1}: it lies on the boundary of R_{k} within rounding")
    choices = [(h_next, choose_control(mode_view(result, h, h_next), q, k, controls)) for h_next, controls in relation]
    h_next, choice = best_next_height(choices, h)
    return HeightChoice(float(choice.u), h_next, k, float(choice.margin))


def best_next_height(choices: Sequence[tuple[int, ControlChoice]], h: int) -> tuple[int, ControlChoice]:
    """The robust choice among each allowed next height's own (``(h', choice)`` pairs,
    not empty): the largest margin, margins within ``ROBUST_TOL`` of it being ties, broken
    towards keeping the height h, then towards the lower next height.  The one rule of
    apex-height modes and of courses with apex heights."""
    best = max(choice.margin for _, choice in choices)
    ties = [(h_next, choice) for h_next, choice in choices if choice.margin >= best - ROBUST_TOL]
    return min(ties, key=lambda item: (item[0] != h, item[0]))


def query_height_states(result: HeightResult, states: Any, height: float) -> list[HeightReport]:
    """Classify each state (row of *states*) at apex height *height* and give its relation
    per next height and the robust choice.

    Raises
    ------
    QueryError
        When *height* is not one of the result's, or a state is malformed.
    """
    h = height_index(result, height)
    y = float(result.heights[h])
    rows = np.asarray(states, dtype=np.float64)
    classes = classify_height_states(result, h, rows)
    rows = rows.reshape(len(classes), 2)
    everything = [(float(result.heights[j]), all_controls(mode_view(result, h, j))) for j in result.sets.transitions[h]]
    reports = []
    for i, q in enumerate(rows.tolist()):
        region, steps = classes[i]
        if region == "outside":
            reports.append(HeightReport(tuple(q), y, region, steps, None))
        elif region == "reachable":
            assert steps is not None
            relation = height_relation(result, h, q, steps)
            controls = [(float(result.heights[j]), c) for j, c in relation]
            if relation:
                choice = choose_height_control(result, h, q, steps, relation)
                reports.append(HeightReport(tuple(q), y, region, steps, controls, choice.u, float(result.heights[choice.next_height]), choice.margin))
            else:
                reports.append(HeightReport(tuple(q), y, region, steps, controls))
        else:
            reports.append(HeightReport(tuple(q), y, region, steps, everything))
    return reports
