"""What ``navreach validate`` asks of the geometry, answered without the geometry engine.

:func:`navreach.problem.check_problem` builds the whole problem (G, O and their pieces,
with cdd) to find out whether the goal meets the domain.  That question alone is one
small exact computation per goal polyhedron in one or two dimensions: ``G_i n D`` keeps
a piece exactly when it passes the sliver rule (:func:`navreach.geometry.lowdim.
cube_half_width` above ``INTERIOR_TOL``), as :func:`navreach.geometry.keep_piece`
decides.  Scenarios of higher dimension go to :func:`navreach.problem.check_problem`.
"""

from __future__ import annotations

from collections.abc import Sequence

from .errors import ScenarioError
from .geometry.lowdim import cube_half_width
from .scenario import HopperModel, Obstacle, Scenario
from .tolerances import INTERIOR_TOL

__all__ = ["check_scenario_sets"]


def check_scenario_sets(scenario: Scenario) -> None:
    """Raise what :func:`navreach.problem.check_problem` raises for *scenario*, cheaply.

    Raises
    ------
    ScenarioError
        When the goal set G (of the scenario, or of an obstacle of a course) does not meet
        the domain D, or the hopper's domain is too thin to be a set (where building the
        problem fails on the domain itself).
    """
    if scenario.hopper is not None:
        model = scenario.hopper
        (xlo, xhi), (vlo, vhi) = model.domain
        box = ([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]], [xhi, -xlo, vhi, -vlo])
        width = cube_half_width(*box)
        assert width is not None
        if width <= INTERIOR_TOL:
            raise ScenarioError(scenario.source, "task.domain", f"has empty interior (the sliver rule asks for intervals wider than {2 * INTERIOR_TOL:g})")
        # Apex-height modes: a goal or leap set that misses D at some heights leaves
        # those heights without a leap; only at every height is it an error (as the
        # builders of navreach.problem decide).
        models = [model] if scenario.heights is None else [_at_height(model, y) for y in scenario.heights]
        anywhere = "" if scenario.heights is None else " at any apex height"
        if scenario.course is None:
            met = _meets(box, [_hopper_goal(m, None) for m in models])
            if met is None:
                _check_by_building(scenario)
            elif not met:
                raise ScenarioError(scenario.source, "task", f"the goal set G does not meet the domain D{anywhere} (nothing to reach)")
            return
        for s, ob in enumerate(scenario.course):
            met = _meets(box, [_hopper_goal(m, ob) for m in models])
            if met is None:
                # Too many rows to enumerate here (an obstacle of many segments).
                _check_by_building(scenario)
                return
            if not met:
                raise ScenarioError(
                    scenario.source, f"task.obstacles[{s}]", f"its leap set G does not meet the domain D{anywhere} (no state leaps over it)"
                )
        return
    aff = scenario.affine
    assert aff is not None
    domain = (aff.domain.A, aff.domain.b)
    goals = [(g.A, g.b) for g in aff.goal]
    met = _meets(domain, goals)
    if met is None:
        _check_by_building(scenario)
    elif not met:
        raise ScenarioError(scenario.source, "goal", "the goal set G does not meet the domain D (nothing to reach)")


def _check_by_building(scenario: Scenario) -> None:
    """The full check, with the geometry engine: for what is too big to decide here."""
    from .problem import check_problem

    check_problem(scenario)


def _hopper_goal(model: HopperModel, obstacle: Obstacle | None) -> tuple[list[list[float]], list[float]]:
    from .hopper import goal_halfspaces

    return goal_halfspaces(model, obstacle)


def _at_height(model: HopperModel, height: float) -> HopperModel:
    from .hopper import at_height

    return at_height(model, height)


def _meets(domain: tuple[Sequence, Sequence], goals: Sequence[tuple[Sequence, Sequence]]) -> bool | None:
    """Whether some ``G_i n D`` passes the sliver rule; None when it cannot be decided here."""
    for A, b in goals:
        width = cube_half_width([*domain[0], *A], [*domain[1], *b])
        if width is None:
            return None
        if width > INTERIOR_TOL:
            return True
    return False
