"""The discrete navigation problem of Section 2, built from a scenario.

A :class:`NavigationProblem` holds the control system ``f``, the control set ``U``, the
region of operation ``D`` and the goal and obstacle sets ``G`` and ``O`` (both within D),
all in one arithmetic mode.  The hopper kind builds them from Section 4; the affine kind
takes them from the scenario file as given.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import hopper
from .errors import ScenarioError
from .geometry import FLOAT, AffineSystem, Arithmetic, Polytope, Union, disjoint_union, keep_piece, merge_pieces
from .scenario import Halfspaces, Scenario

__all__ = ["NavigationProblem", "build_problem", "check_problem"]


@dataclass(eq=True)
class NavigationProblem:
    """``q+ = f(q, u)`` with ``u in U``, to reach G within D while avoiding O.

    Attributes
    ----------
    system
        The affine map ``f(q, u) = A q + B u + c``.
    controls
        U, a polytope in control space.
    domain
        D, a bounded polytope in state space.
    goal, obstacle
        G and O, unions of interior-disjoint pieces within D.
    disturbance
        W, the bounded set of an additive disturbance ``q+ = f(q, u) + w`` (for the robust
        sets of :mod:`navreach.reach`), or None for the nominal problem of the paper.
    """

    system: AffineSystem
    controls: Polytope
    domain: Polytope
    goal: Union
    obstacle: Union
    disturbance: Polytope | None = None

    @property
    def arith(self) -> Arithmetic:
        return self.domain.arith


def _polytope(h: Halfspaces, arith: Arithmetic) -> Polytope:
    return Polytope(h.A, h.b, arith)


def _within(domain: Polytope, polys: list[Polytope]) -> list[Polytope]:
    """Interior-disjoint pieces of ``(u polys) n D``; *polys* may be unbounded."""
    pieces = [p for p in (keep_piece(domain.intersect(q)) for q in polys) if p is not None]
    return merge_pieces(disjoint_union(merge_pieces(pieces, disjoint=False)))


def build_problem(scenario: Scenario, arith: Arithmetic) -> NavigationProblem:
    """The discrete navigation problem of *scenario* in arithmetic *arith*.

    Raises
    ------
    ScenarioError
        When the goal set does not meet the domain (there is nothing to reach).
    """
    if scenario.hopper is not None:
        model = scenario.hopper
        system = hopper.apex_map(model, arith)
        controls = Polytope.from_box([model.accel_limits[0]], [model.accel_limits[1]], arith)
        (xlo, xhi), (vlo, vhi) = model.domain
        domain = Polytope.from_box([xlo, vlo], [xhi, vhi], arith)
        goals = [hopper.goal_polytope(model, arith)]
        obstacles = hopper.obstacle_polytopes(model, arith)
        goal_key = "task"
    else:
        aff = scenario.affine
        assert aff is not None
        system = AffineSystem(aff.A, aff.B, aff.c, arith)
        controls = _polytope(aff.controls, arith)
        domain = _polytope(aff.domain, arith)
        goals = [_polytope(g, arith) for g in aff.goal]
        obstacles = [_polytope(o, arith) for o in aff.obstacles]
        goal_key = "goal"
    domain = domain.reduced()
    controls = controls.reduced()
    goal = _within(domain, goals)
    if not goal:
        raise ScenarioError(scenario.source, goal_key, "the goal set G does not meet the domain D (nothing to reach)")
    obstacle = _within(domain, obstacles)
    n = system.n
    # W is kept as given: it may have empty interior (a point or a segment), which
    # reduced() is not for.
    disturbance = None if scenario.disturbance is None else _polytope(scenario.disturbance, arith)
    return NavigationProblem(system, controls, domain, Union(goal, arith, n), Union(obstacle, arith, n), disturbance)


def check_problem(scenario: Scenario) -> None:
    """Check what only the geometry can tell (G meets D), without computing any R_k.

    Raises
    ------
    ScenarioError
        As :func:`build_problem` does.
    """
    build_problem(scenario, FLOAT)
